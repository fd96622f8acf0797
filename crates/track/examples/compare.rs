//! Our side of `scripts/compare_opencv.py`: simulated sequences and their ground truth, and our
//! tracker and detector timed on frames and points the script gives (the script runs OpenCV on the
//! same ones and compares both against the truth).
//!
//! ```text
//! compare sim    --object NAME --seed N --out DIR          frames (RGB PNG) + truth.json
//! compare truth  --truth DIR/truth.json --points P.json --out T.json [--object NAME]
//! compare track  --frames DIR --points P.json --out R.json [--threads N] [--reps N] [--config C]
//! compare pairs  --frames DIR --truth T.json --out R.json [--threads N]
//! compare detect --frames DIR --out R.json [--reps N] [--threads N]
//! ```
//!
//! `sim` takes a paper object (`scissors`, ...) or a scene family (`stapler-reach-over`, ...).
//! Points files are JSON arrays of `[x, y]`. A truth file (`truth`) gives, for every point and
//! frame, `[x, y, visible]`: where the surface the point is a feature of in frame 0 is, and whether
//! it is seen there (not covered by the manipulator or another link). That surface is the one under
//! the point, except for a corner on the outline of a link in front of it or on a link's drop shadow
//! (`--object`: the simulator's shadows of that scene), which moves with that link (see
//! [`owner`]). `track` tracks the points through all
//! the frames (frames are decoded before timing; the time of a frame is that of
//! `Tracker::step`, pyramid included); `pairs` tracks the truth positions of every frame one step
//! to the next frame (one-step accuracy without accumulated drift); `detect` times
//! `detect_features` on the first frame.

use std::path::{Path, PathBuf};
use std::time::Instant;

use articulate_track::{detect_features, FolderSource, GrayImage, Status, Tracker, TrackerParams};
use serde::Serialize;

type Res<T> = Result<T, String>;

/// CPU time of the calling thread, seconds: unlike wall time, it does not count the time other
/// processes on the machine take the core away (what a shared two-core machine does all the time).
fn thread_cpu() -> f64 {
    let mut ts = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: clock_gettime writes one timespec, which `ts` is.
    let rc = unsafe { libc::clock_gettime(libc::CLOCK_THREAD_CPUTIME_ID, &mut ts) };
    if rc != 0 {
        return f64::NAN;
    }
    ts.tv_sec as f64 + ts.tv_nsec as f64 * 1e-9
}

fn usage() -> String {
    "usage: compare sim|truth|track|pairs|detect [options] (see the source)".into()
}

/// `--name value` options.
struct Opts(Vec<String>);

impl Opts {
    fn get(&self, name: &str) -> Option<&str> {
        let i = self.0.iter().position(|a| a == name)?;
        self.0.get(i + 1).map(|s| s.as_str())
    }
    fn req(&self, name: &str) -> Res<&str> {
        self.get(name)
            .ok_or_else(|| format!("missing {name}; {}", usage()))
    }
    fn num<T: std::str::FromStr>(&self, name: &str, default: T) -> Res<T> {
        match self.get(name) {
            None => Ok(default),
            Some(v) => v
                .parse()
                .map_err(|_| format!("{name} {v:?} is not a number")),
        }
    }
}

fn read_json<T: serde::de::DeserializeOwned>(path: &str) -> Res<T> {
    let bytes = std::fs::read(path).map_err(|e| format!("{path}: {e}"))?;
    serde_json::from_slice(&bytes).map_err(|e| format!("{path}: {e}"))
}

fn write_json<T: Serialize>(path: &str, v: &T) -> Res<()> {
    let bytes = serde_json::to_vec(v).map_err(|e| format!("{path}: {e}"))?;
    std::fs::write(path, bytes).map_err(|e| format!("{path}: {e}"))
}

fn load_frames(dir: &str) -> Res<Vec<GrayImage>> {
    let src = FolderSource::open(dir).map_err(|e| e.to_string())?;
    let frames: Vec<GrayImage> = src.collect::<Result<_, _>>().map_err(|e| e.to_string())?;
    if frames.len() < 2 {
        return Err(format!("{dir}: fewer than two frames"));
    }
    Ok(frames)
}

/// A rayon pool of `threads` threads (0: rayon's default).
fn pool(threads: usize) -> Res<rayon::ThreadPool> {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(|e| e.to_string())
}

/// The tracker's parameters: `default`, or `opencv` (the work OpenCV's calcOpticalFlowPyrLK does:
/// every point from no motion on the full pyramid, no forward-backward check, no rigid refinement,
/// no occlusion rescue;
/// the residual and correlation tests stay, they cost one pass over the window), `nofb`,
/// `norigid`, `nonoise` (the correlation test without its noise correction), `nomonitor` (the
/// default without appearance monitoring, `TrackerParams::min_appearance_correlation`),
/// `nopredict` (the default without motion prediction, `TrackerParams::predict_motion`),
/// `norescue` (the default without the occlusion rescue, `TrackerParams::occlusion_rescue`),
/// `norepeat` (the default without the repeat test, `TrackerParams::reject_repeats`).
fn config(name: &str) -> Res<TrackerParams> {
    let d = TrackerParams::default();
    Ok(match name {
        "default" => d,
        "opencv" => TrackerParams {
            fb_threshold: None,
            rotation_refinement: false,
            min_appearance_correlation: None,
            predict_motion: false,
            occlusion_rescue: false,
            reject_repeats: false,
            ..d
        },
        "nofb" => TrackerParams {
            fb_threshold: None,
            ..d
        },
        "norigid" => TrackerParams {
            rotation_refinement: false,
            ..d
        },
        "nonoise" => TrackerParams {
            noise_sigma: Some(0.0),
            ..d
        },
        "nomonitor" => TrackerParams {
            min_appearance_correlation: None,
            ..d
        },
        "realign" => TrackerParams {
            realign: true,
            ..d
        },
        "nopredict" => TrackerParams {
            predict_motion: false,
            ..d
        },
        "norescue" => TrackerParams {
            occlusion_rescue: false,
            ..d
        },
        "norepeat" => TrackerParams {
            reject_repeats: false,
            ..d
        },
        _ => {
            return Err(format!(
                "unknown --config {name:?} (default, opencv, nofb, norigid, nonoise, nomonitor, realign, nopredict, norescue, norepeat)"
            ))
        }
    })
}

fn status_code(s: Status) -> u8 {
    match s {
        Status::Tracked => 0,
        Status::OutOfView => 1,
        Status::Diverged => 2,
        Status::ForwardBackward => 3,
        Status::LowTexture => 4,
    }
}

/// The scene of a paper object (`scissors`, ...) or of a harder family (`stapler-reach-over`, ...).
fn scene_spec(name: &str) -> Option<articulate_sim::SceneSpec> {
    articulate_sim::SceneSpec::paper(name).or_else(|| articulate_sim::family_spec(name))
}

fn sim(o: &Opts) -> Res<()> {
    let object = o.req("--object")?;
    let seed: u64 = o.num("--seed", 0)?;
    let out = PathBuf::from(o.req("--out")?);
    let spec = scene_spec(object).ok_or_else(|| format!("unknown object {object:?}"))?;
    let rec = articulate_sim::simulate(&spec, seed).map_err(|e| e.to_string())?;
    articulate_sim::write_recording(&rec, &out).map_err(|e| e.to_string())?;
    println!(
        "{} frames of {object} (seed {seed}) in {}",
        rec.frames.len(),
        out.display()
    );
    Ok(())
}

/// How far a corner's response reaches, pixels: the detector's Sobel derivatives (one pixel) summed
/// over its 3x3 block (one more) reach 2 px along each axis, 2√2 px diagonally, and a rendered
/// outline blends over half a pixel on either side. A link whose outline (or drop shadow) comes
/// this close to a point shapes the corner there: the point is a feature of that link's outline.
const DETECTOR_REACH_PX: f64 = 2.0 * std::f64::consts::SQRT_2 + 0.5;

/// What a frame-0 point is a feature of (see [`owner`]).
#[derive(Clone, Copy, Debug, PartialEq)]
enum Owner {
    /// The surface under the point (a link or the table), away from any other body's outline.
    Plain(articulate_sim::Body),
    /// The outline of a link in front of the surface under the point (or that link's own surface
    /// near its outline); `anchor`: the nearest point on the link.
    Outline { link: usize, anchor: [f64; 2] },
    /// The drop shadow a link casts on the table, displaced by `offset`.
    Shadow { link: usize, offset: [f64; 2] },
}

/// Points on rings around `p` out to `reach`, nearest first (the centre included).
fn rings(p: [f64; 2], reach: f64) -> impl Iterator<Item = [f64; 2]> {
    const STEP: f64 = 0.25;
    const DIRECTIONS: usize = 32;
    let n = (reach / STEP).floor() as usize;
    std::iter::once(p).chain((1..=n).flat_map(move |r| {
        let r = r as f64 * STEP;
        (0..DIRECTIONS).map(move |a| {
            let t = a as f64 * std::f64::consts::TAU / DIRECTIONS as f64;
            [p[0] + r * t.cos(), p[1] + r * t.sin()]
        })
    }))
}

/// Whether link `id` covers image point `q` in frame `k` (ignoring what is in front of it).
fn link_covers(gt: &articulate_sim::GroundTruth, id: usize, k: usize, q: [f64; 2]) -> bool {
    let link = &gt.links[id];
    link.poses
        .get(k)
        .is_some_and(|pose| link.contains_local(pose.inverse().apply(q)))
}

/// Depth of a body in frame 0's drawing (the table at the back, the manipulator in front).
fn depth(gt: &articulate_sim::GroundTruth, b: articulate_sim::Body) -> i64 {
    use articulate_sim::Body;
    match b {
        Body::Table => -1,
        Body::Link(id) => gt
            .draw_order
            .iter()
            .position(|&l| l == id)
            .map_or(-1, |i| i as i64),
        Body::Manipulator => i64::MAX,
    }
}

/// What the corner at frame-0 point `p` is a feature of: the front-most body whose rendering
/// reaches it within [`DETECTOR_REACH_PX`]: the manipulator (`None`: no truth), a link's outline in
/// front of the surface under `p`, a link's drop shadow on the table (`shadows`: each link's shadow
/// offset and penumbra half-width), or else the surface under `p`. A corner on an occluding outline
/// moves with the occluder, and a corner of a drop shadow with the link that casts it; the surface
/// under the corner's pixel is the wrong truth for both.
fn owner(
    gt: &articulate_sim::GroundTruth,
    p: [f64; 2],
    shadows: &[([f64; 2], f64)],
) -> Option<Owner> {
    use articulate_sim::Body;
    let under = gt.body_at(0, p[0], p[1]);
    let arm = |q: [f64; 2]| gt.body_at(0, q[0], q[1]) == Body::Manipulator;
    if rings(p, DETECTOR_REACH_PX).any(arm) {
        return None;
    }
    // Links in front of (or equal to) the surface under p, front first.
    for &id in gt.draw_order.iter().rev() {
        if depth(gt, Body::Link(id)) < depth(gt, under) {
            break;
        }
        if under == Body::Link(id) {
            return Some(Owner::Plain(under));
        }
        if let Some(anchor) = rings(p, DETECTOR_REACH_PX).find(|&q| link_covers(gt, id, 0, q)) {
            return Some(Owner::Outline { link: id, anchor });
        }
    }
    if under == Body::Table {
        for &id in gt.draw_order.iter().rev() {
            let Some(&(offset, soft)) = shadows.get(id) else {
                continue;
            };
            let cast = [p[0] - offset[0], p[1] - offset[1]];
            if rings(cast, DETECTOR_REACH_PX + soft).any(|q| link_covers(gt, id, 0, q)) {
                return Some(Owner::Shadow { link: id, offset });
            }
        }
    }
    Some(Owner::Plain(under))
}

/// Each link's drop-shadow offset and penumbra half-width as the simulator renders `object` (a
/// paper object or a scene family, [`scene_spec`]), in `GroundTruth::links` order; empty for an
/// unknown object.
fn shadow_model(object: Option<&str>) -> Vec<([f64; 2], f64)> {
    let Some(spec) = object.and_then(scene_spec) else {
        return Vec::new();
    };
    let r = &spec.render;
    spec.objects
        .iter()
        .flat_map(|o| o.links.iter())
        .map(|l| {
            let t = l.thickness.clamp(0.0, 3.0);
            (
                [
                    r.object_shadow_offset_px[0] * t,
                    r.object_shadow_offset_px[1] * t,
                ],
                r.object_shadow_softness_px.max(0.1),
            )
        })
        .collect()
}

fn truth(o: &Opts) -> Res<()> {
    use articulate_sim::Body;
    let gt = articulate_sim::read_truth(Path::new(o.req("--truth")?)).map_err(|e| e.to_string())?;
    let points: Vec<[f32; 2]> = read_json(o.req("--points")?)?;
    let shadows = shadow_model(o.get("--object"));
    let (w, h) = (gt.width as f64, gt.height as f64);
    let inside = |q: [f64; 2]| q[0] >= 0.0 && q[1] >= 0.0 && q[0] <= w - 1.0 && q[1] <= h - 1.0;
    let mut out: Vec<Vec<[f64; 3]>> = Vec::with_capacity(points.len());
    let (mut outline, mut shadow, mut arm) = (0, 0, 0);
    for p in &points {
        let p0 = [p[0] as f64, p[1] as f64];
        let own = owner(&gt, p0, &shadows);
        match own {
            Some(Owner::Outline { .. }) => outline += 1,
            Some(Owner::Shadow { .. }) => shadow += 1,
            None => arm += 1,
            _ => {}
        }
        let mut track = Vec::with_capacity(gt.frame_count);
        for k in 0..gt.frame_count {
            let body_k = |q: [f64; 2]| gt.body_at(k, q[0], q[1]);
            let row = match own {
                None => None,
                Some(Owner::Plain(body)) => gt.track_point(0, p0, k).map(|q| {
                    // Seen in frame k: the same surface is on top there.
                    (q, inside(q) && body_k(q) == body)
                }),
                Some(Owner::Outline { link, anchor }) => {
                    gt.link_point(link, 0, p0, k).map(|q| {
                        let a = gt.link_point(link, 0, anchor, k).unwrap_or(q);
                        // The link is on top at its anchor, and nothing in front of it covers the
                        // point itself.
                        let seen = inside(q)
                            && body_k(a) == Body::Link(link)
                            && depth(&gt, body_k(q)) <= depth(&gt, Body::Link(link));
                        (q, seen)
                    })
                }
                Some(Owner::Shadow { link, offset }) => {
                    let cast = [p0[0] - offset[0], p0[1] - offset[1]];
                    gt.link_point(link, 0, cast, k).map(|c| {
                        let q = [c[0] + offset[0], c[1] + offset[1]];
                        // The table the shadow falls on is seen there.
                        (q, inside(q) && body_k(q) == Body::Table)
                    })
                }
            };
            track.push(match row {
                None => [f64::NAN, f64::NAN, 0.0],
                Some((q, seen)) => [q[0], q[1], if seen { 1.0 } else { 0.0 }],
            });
        }
        out.push(track);
    }
    eprintln!(
        "{} points: {outline} on a link's outline, {shadow} on a drop shadow, {arm} at the \
         manipulator (no truth)",
        points.len()
    );
    write_json(o.req("--out")?, &out)
}

#[derive(Serialize)]
struct TrackOut {
    /// `[frame][point] = [x, y, status]` (status 0 tracked, else the reason it ended; a point that
    /// ended keeps its last tracked position and its reason).
    frames: Vec<Vec<[f32; 3]>>,
    /// Per repetition, per frame after the first: seconds of `Tracker::step` (wall).
    step_s: Vec<Vec<f64>>,
    /// The same, CPU time of the calling thread (meaningful with one thread).
    step_cpu_s: Vec<Vec<f64>>,
    threads: usize,
}

fn track(o: &Opts) -> Res<()> {
    let frames = load_frames(o.req("--frames")?)?;
    let points: Vec<[f32; 2]> = read_json(o.req("--points")?)?;
    let threads: usize = o.num("--threads", 1)?;
    let reps: usize = o.num("--reps", 1)?.max(1);
    let pool = pool(threads)?;
    let params = config(o.get("--config").unwrap_or("default"))?;
    let mut out = TrackOut {
        frames: Vec::new(),
        step_s: Vec::new(),
        step_cpu_s: Vec::new(),
        threads: pool.current_num_threads(),
    };
    for rep in 0..reps {
        let mut times = Vec::with_capacity(frames.len());
        let mut cpu = Vec::with_capacity(frames.len());
        let mut state: Vec<[f32; 3]> = points.iter().map(|p| [p[0], p[1], 0.0]).collect();
        let mut record = vec![state.clone()];
        pool.install(|| -> Res<()> {
            let mut t = Tracker::with_points(params.clone(), &frames[0], &points)
                .map_err(|e| e.to_string())?;
            for f in &frames[1..] {
                let (t0, c0) = (Instant::now(), thread_cpu());
                let rec = t.step(f).map_err(|e| e.to_string())?;
                cpu.push(thread_cpu() - c0);
                times.push(t0.elapsed().as_secs_f64());
                if rep == 0 {
                    for p in &rec.points {
                        if let Some(s) = state.get_mut(p.id as usize) {
                            *s = [p.x, p.y, status_code(p.status) as f32];
                        }
                    }
                    record.push(state.clone());
                }
            }
            Ok(())
        })?;
        if rep == 0 {
            out.frames = record;
        }
        out.step_s.push(times);
        out.step_cpu_s.push(cpu);
    }
    write_json(o.req("--out")?, &out)
}

#[derive(Serialize)]
struct PairsOut {
    /// `[frame k >= 1][point] = [x, y, status]`: the point tracked from its truth position in frame
    /// `k - 1` (status 5: not tracked, as it is not seen in frame k - 1).
    frames: Vec<Vec<[f32; 3]>>,
}

fn pairs(o: &Opts) -> Res<()> {
    let frames = load_frames(o.req("--frames")?)?;
    let gt: Vec<Vec<[f64; 3]>> = read_json(o.req("--truth")?)?;
    let threads: usize = o.num("--threads", 1)?;
    let pool = pool(threads)?;
    let params = TrackerParams::default();
    let (w, h) = (frames[0].width() as f64, frames[0].height() as f64);
    let mut out = PairsOut { frames: Vec::new() };
    for k in 1..frames.len() {
        // The points seen in frame k - 1, at their true positions.
        let idx: Vec<usize> = (0..gt.len())
            .filter(|&i| {
                gt[i].get(k - 1).is_some_and(|r| {
                    r[2] > 0.5 && r[0] >= 0.0 && r[1] >= 0.0 && r[0] <= w - 1.0 && r[1] <= h - 1.0
                })
            })
            .collect();
        let seeds: Vec<[f32; 2]> = idx
            .iter()
            .map(|&i| [gt[i][k - 1][0] as f32, gt[i][k - 1][1] as f32])
            .collect();
        let mut row = vec![[f32::NAN, f32::NAN, 5.0]; gt.len()];
        if !seeds.is_empty() {
            pool.install(|| -> Res<()> {
                let mut t = Tracker::with_points(params.clone(), &frames[k - 1], &seeds)
                    .map_err(|e| e.to_string())?;
                let rec = t.step(&frames[k]).map_err(|e| e.to_string())?;
                for p in &rec.points {
                    if let Some(&i) = idx.get(p.id as usize) {
                        row[i] = [p.x, p.y, status_code(p.status) as f32];
                    }
                }
                Ok(())
            })?;
        }
        out.frames.push(row);
    }
    write_json(o.req("--out")?, &out)
}

#[derive(Serialize)]
struct DetectOut {
    points: Vec<[f32; 2]>,
    /// Seconds of each `detect_features` call (wall).
    detect_s: Vec<f64>,
    /// The same, CPU time of the calling thread.
    detect_cpu_s: Vec<f64>,
    threads: usize,
}

fn detect(o: &Opts) -> Res<()> {
    let frames = load_frames(o.req("--frames")?)?;
    let reps: usize = o.num("--reps", 10)?.max(1);
    let threads: usize = o.num("--threads", 1)?;
    let pool = pool(threads)?;
    let params = TrackerParams::default();
    let mut out = DetectOut {
        points: Vec::new(),
        detect_s: Vec::new(),
        detect_cpu_s: Vec::new(),
        threads: pool.current_num_threads(),
    };
    pool.install(|| -> Res<()> {
        for _ in 0..reps {
            let (t0, c0) = (Instant::now(), thread_cpu());
            let pts = detect_features(&frames[0], &params).map_err(|e| e.to_string())?;
            out.detect_cpu_s.push(thread_cpu() - c0);
            out.detect_s.push(t0.elapsed().as_secs_f64());
            out.points = pts;
        }
        Ok(())
    })?;
    write_json(o.req("--out")?, &out)
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let Some(cmd) = args.first().cloned() else {
        eprintln!("{}", usage());
        std::process::exit(2);
    };
    let o = Opts(args[1..].to_vec());
    let r = match cmd.as_str() {
        "sim" => sim(&o),
        "truth" => truth(&o),
        "track" => track(&o),
        "pairs" => pairs(&o),
        "detect" => detect(&o),
        _ => Err(usage()),
    };
    if let Err(e) = r {
        eprintln!("compare: {e}");
        std::process::exit(1);
    }
}
