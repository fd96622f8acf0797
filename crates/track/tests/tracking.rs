//! Tracking against ground truth on synthetic textures with known motion.

use articulate_track::synth::{self, BlobTexture};
use articulate_track::*;
use articulate_traj::{read_tracks, FrameRecord, TrackStreamWriter};

const W: u32 = 320;
const H: u32 = 240;

fn texture(seed: u64) -> BlobTexture {
    BlobTexture::new(
        seed,
        -60.0,
        -60.0,
        W as f32 + 60.0,
        H as f32 + 60.0,
        30.0,
        70.0,
    )
}

fn median(mut v: Vec<f32>) -> f32 {
    assert!(!v.is_empty());
    v.sort_by(|a, b| a.total_cmp(b));
    v[v.len() / 2]
}

/// Forward map of an affine motion about the image centre: p -> c + A (p - c) + t.
#[derive(Clone, Copy)]
struct Affine {
    a: [[f32; 2]; 2],
    t: [f32; 2],
}

impl Affine {
    fn translation(dx: f32, dy: f32) -> Self {
        Affine {
            a: [[1.0, 0.0], [0.0, 1.0]],
            t: [dx, dy],
        }
    }
    fn rot_scale(deg: f32, s: f32, dx: f32, dy: f32) -> Self {
        let (sn, cs) = deg.to_radians().sin_cos();
        Affine {
            a: [[s * cs, -s * sn], [s * sn, s * cs]],
            t: [dx, dy],
        }
    }
    fn c() -> [f32; 2] {
        [W as f32 / 2.0, H as f32 / 2.0]
    }
    fn apply(&self, p: [f32; 2]) -> [f32; 2] {
        let c = Self::c();
        let (x, y) = (p[0] - c[0], p[1] - c[1]);
        [
            c[0] + self.a[0][0] * x + self.a[0][1] * y + self.t[0],
            c[1] + self.a[1][0] * x + self.a[1][1] * y + self.t[1],
        ]
    }
    fn inverse(&self, p: [f32; 2]) -> [f32; 2] {
        let c = Self::c();
        let (x, y) = (p[0] - c[0] - self.t[0], p[1] - c[1] - self.t[1]);
        let [[a, b], [cc, d]] = self.a;
        let det = a * d - b * cc;
        [c[0] + (d * x - b * y) / det, c[1] + (-cc * x + a * y) / det]
    }
    fn render(&self, tex: &BlobTexture) -> GrayImage {
        tex.render(W, H, |x, y| {
            let q = self.inverse([x, y]);
            (q[0], q[1])
        })
    }
}

/// Track frame 0 -> frame 1 and return (tracked endpoint errors, records).
fn two_frames(
    params: TrackerParams,
    a: &GrayImage,
    b: &GrayImage,
    truth: impl Fn([f32; 2]) -> [f32; 2],
) -> (Vec<f32>, FrameRecord, FrameRecord) {
    let mut t = Tracker::new(params, a).unwrap();
    let r0 = t.record().clone();
    let r1 = t.step(b).unwrap().clone();
    assert_eq!(r0.points.len(), r1.points.len());
    let mut errs = Vec::new();
    for (p0, p1) in r0.points.iter().zip(&r1.points) {
        assert_eq!(p0.id, p1.id);
        if p1.status == Status::Tracked {
            let g = truth([p0.x, p0.y]);
            errs.push(((p1.x - g[0]).powi(2) + (p1.y - g[1]).powi(2)).sqrt());
        }
    }
    (errs, r0, r1)
}

#[test]
fn subpixel_translation_is_accurate() {
    let tex = texture(1);
    let m = Affine::translation(2.3, -1.7);
    let (a, b) = (Affine::translation(0.0, 0.0).render(&tex), m.render(&tex));
    for illumination in [true, false] {
        let params = TrackerParams {
            illumination,
            ..TrackerParams::default()
        };
        let (errs, r0, _) = two_frames(params, &a, &b, |p| m.apply(p));
        let med = median(errs.clone());
        let p95 = {
            let mut e = errs.clone();
            e.sort_by(|a, b| a.total_cmp(b));
            e[e.len() * 95 / 100]
        };
        println!("translation, illumination {illumination}: {} of {} tracked, median {med:.4} px, p95 {p95:.4} px", errs.len(), r0.points.len());
        assert!(r0.points.len() >= 300, "{} features", r0.points.len());
        assert!(
            errs.len() * 100 >= r0.points.len() * 90,
            "only {} of {} tracked",
            errs.len(),
            r0.points.len()
        );
        assert!(med < 0.1, "median endpoint error {med}");
    }
}

#[test]
fn noisy_frames_still_track() {
    let tex = texture(15);
    let mut rng = synth::Rng::new(5);
    let mut noisy = |img: GrayImage| {
        GrayImage::from_fn(W, H, |x, y| img.get(x, y).unwrap() + rng.range(-4.0, 4.0))
    };
    let a = noisy(tex.render(W, H, |x, y| (x, y)));
    let b = noisy(tex.render(W, H, |x, y| (x - 1.3, y - 0.6)));
    let (errs, r0, _) = two_frames(TrackerParams::default(), &a, &b, |p| {
        [p[0] + 1.3, p[1] + 0.6]
    });
    let med = median(errs.clone());
    println!(
        "noise +-4: {} of {} tracked, median {med:.4} px",
        errs.len(),
        r0.points.len()
    );
    assert!(
        errs.len() * 100 >= r0.points.len() * 90,
        "only {} of {} tracked",
        errs.len(),
        r0.points.len()
    );
    assert!(med < 0.1, "median endpoint error {med}");
}

#[test]
fn subpixel_affine_is_accurate() {
    let tex = texture(2);
    let m = Affine::rot_scale(1.0, 1.01, 1.2, 0.8);
    let (a, b) = (Affine::translation(0.0, 0.0).render(&tex), m.render(&tex));
    let (errs, r0, _) = two_frames(TrackerParams::default(), &a, &b, |p| m.apply(p));
    let med = median(errs.clone());
    println!(
        "affine: {} of {} tracked, median {med:.4} px",
        errs.len(),
        r0.points.len()
    );
    assert!(
        errs.len() * 100 >= r0.points.len() * 85,
        "only {} of {} tracked",
        errs.len(),
        r0.points.len()
    );
    assert!(med < 0.1, "median endpoint error {med}");
}

#[test]
fn large_motion_uses_the_pyramid() {
    let tex = texture(3);
    let m = Affine::translation(-14.6, 9.3);
    let (a, b) = (Affine::translation(0.0, 0.0).render(&tex), m.render(&tex));
    let (errs, r0, _) = two_frames(TrackerParams::default(), &a, &b, |p| m.apply(p));
    let med = median(errs.clone());
    println!(
        "large motion: {} of {} tracked, median {med:.4} px",
        errs.len(),
        r0.points.len()
    );
    assert!(errs.len() * 100 >= r0.points.len() * 70);
    assert!(med < 0.1, "median endpoint error {med}");
}

#[test]
fn sequence_drift_stays_small() {
    let tex = texture(4);
    let frames: Vec<Affine> = (0..12)
        .map(|k| {
            Affine::rot_scale(
                0.3 * k as f32,
                1.0 + 0.002 * k as f32,
                1.3 * k as f32,
                -0.7 * k as f32,
            )
        })
        .collect();
    let mut t = Tracker::new(TrackerParams::default(), &frames[0].render(&tex)).unwrap();
    let start: Vec<(u32, [f32; 2])> = t.alive().collect();
    for f in &frames[1..] {
        t.step(&f.render(&tex)).unwrap();
    }
    let last = frames[frames.len() - 1];
    let mut errs = Vec::new();
    for (id, p) in t.alive() {
        let p0 = start.iter().find(|s| s.0 == id).unwrap().1;
        let g = last.apply(p0);
        errs.push(((p[0] - g[0]).powi(2) + (p[1] - g[1]).powi(2)).sqrt());
    }
    let med = median(errs.clone());
    println!(
        "12-frame sequence: {} of {} kept, median drift {med:.4} px",
        errs.len(),
        start.len()
    );
    assert!(errs.len() * 100 >= start.len() * 70);
    assert!(med < 0.25, "median drift {med}");
}

#[test]
fn features_leaving_the_image_are_out_of_view() {
    let tex = texture(5);
    let params = TrackerParams::default();
    let mut t = Tracker::new(params, &Affine::translation(0.0, 0.0).render(&tex)).unwrap();
    let start: Vec<(u32, [f32; 2])> = t.alive().collect();
    assert!(
        start.iter().any(|s| s.1[0] < 10.0),
        "no feature near the left border"
    );
    let mut ended = std::collections::BTreeMap::new();
    for k in 1..=25 {
        let dx = -3.0 * k as f32;
        let rec = t
            .step(&Affine::translation(dx, 0.0).render(&tex))
            .unwrap()
            .clone();
        for p in &rec.points {
            let x0 = start.iter().find(|s| s.0 == p.id).unwrap().1[0];
            let true_x = x0 + dx;
            if p.status == Status::Tracked {
                assert!(
                    true_x >= 0.0,
                    "feature {} tracked at x {} though its true x is {true_x}",
                    p.id,
                    p.x
                );
                assert!(
                    p.x >= 0.0 && (p.x - true_x).abs() < 0.5,
                    "feature {} at {} (true {true_x})",
                    p.id,
                    p.x
                );
            } else {
                let y = start.iter().find(|s| s.0 == p.id).unwrap().1[1];
                ended.insert(p.id, (p.status, true_x, y));
            }
        }
    }
    let out = ended.values().filter(|e| e.0 == Status::OutOfView).count();
    println!(
        "ended {}: out of view {out}; others {:?}",
        ended.len(),
        ended
            .values()
            .filter(|e| e.0 != Status::OutOfView)
            .collect::<Vec<_>>()
    );
    // Everything that ended did so at an edge (nearly all at the left one), and as out of view.
    assert!(ended.len() > 20);
    assert!(
        ended
            .values()
            .all(|e| e.1 < 12.0 || e.2 < 12.0 || e.2 > H as f32 - 13.0),
        "{ended:?}"
    );
    assert!(
        ended.values().filter(|e| e.1 < 12.0).count() * 10 >= ended.len() * 9,
        "{ended:?}"
    );
    assert!(
        out * 100 >= ended.len() * 95,
        "{out} of {} out of view",
        ended.len()
    );
}

/// A texture whose contrast is a few times the frames' noise: well aligned windows still correlate
/// well below 1 (the noise's share), and the correlation test allows for it (`noise_sigma`,
/// estimated from the first frame); a flat patch over part of the texture still ends its features.
#[test]
fn faint_texture_in_noise_is_kept_and_occlusion_still_lost() {
    // Blobs of up to 8 grey levels (a window's contrast about 2-4 levels) in noise of sd 2.
    let tex = BlobTexture::new(
        21,
        -60.0,
        -60.0,
        W as f32 + 60.0,
        H as f32 + 60.0,
        30.0,
        8.0,
    );
    let mut rng = synth::Rng::new(9);
    let sd2 = 2.0 * 3f32.sqrt();
    let mut noisy = |img: GrayImage| {
        GrayImage::from_fn(W, H, |x, y| img.get(x, y).unwrap() + rng.range(-sd2, sd2))
    };
    let a = noisy(tex.render(W, H, |x, y| (x, y)));
    let flat = (200.0, 60.0, 290.0, 180.0);
    let inside = |x: f32, y: f32, m: f32| {
        x >= flat.0 + m && x <= flat.2 - m && y >= flat.1 + m && y <= flat.3 - m
    };
    let b = tex.render(W, H, |x, y| (x - 0.7, y + 0.4));
    let b = noisy(GrayImage::from_fn(W, H, |x, y| {
        if inside(x as f32, y as f32, 0.0) {
            128.0
        } else {
            b.get(x, y).unwrap()
        }
    }));
    let run = |noise_sigma| {
        let params = TrackerParams {
            noise_sigma,
            ..TrackerParams::default()
        };
        let (_, r0, r1) = two_frames(params, &a, &b, |p| [p[0] + 0.7, p[1] - 0.4]);
        let (mut kept, mut visible, mut covered, mut off) = (0, 0, 0, 0);
        for (p0, p1) in r0.points.iter().zip(&r1.points) {
            let (x, y) = (p0.x + 0.7, p0.y - 0.4);
            if inside(x, y, 10.0) {
                covered += 1;
                assert_ne!(p1.status, Status::Tracked, "covered feature {} kept", p1.id);
                continue;
            }
            if inside(x, y, -10.0) {
                continue;
            }
            visible += 1;
            if p1.status == Status::Tracked {
                kept += 1;
                if ((p1.x - x).powi(2) + (p1.y - y).powi(2)).sqrt() > 0.5 {
                    off += 1;
                }
            }
        }
        println!("faint texture, noise_sigma {noise_sigma:?}: {kept} of {visible} visible kept ({off} more than 0.5 px off), {covered} covered lost");
        assert!(covered >= 10, "{covered}");
        (kept, visible, off)
    };
    let (kept, visible, off) = run(None);
    let (kept_raw, _, _) = run(Some(0.0));
    assert!(kept * 100 >= visible * 80, "{kept} of {visible} kept");
    assert!(off * 20 <= kept, "{off} of {kept} off");
    assert!(
        kept > kept_raw,
        "{kept} kept, {kept_raw} without the noise correction"
    );
}

#[test]
fn occluded_features_are_lost() {
    let tex = texture(6);
    let other = BlobTexture::new(99, 0.0, 0.0, W as f32, H as f32, 30.0, 70.0);
    let a = tex.render(W, H, |x, y| (x, y));
    // A flat patch and a differently textured "arm" over two regions, with a small global shift.
    let (flat, arm) = ((60.0, 60.0, 130.0, 140.0), (190.0, 40.0, 280.0, 200.0));
    let inside = |r: (f32, f32, f32, f32), x: f32, y: f32, m: f32| {
        x >= r.0 + m && x <= r.2 - m && y >= r.1 + m && y <= r.3 - m
    };
    let b = tex.render(W, H, |x, y| (x - 0.6, y - 0.4));
    let b = GrayImage::from_fn(W, H, |x, y| {
        let (xf, yf) = (x as f32, y as f32);
        if inside(flat, xf, yf, 0.0) {
            140.0
        } else if inside(arm, xf, yf, 0.0) {
            other.sample(xf, yf)
        } else {
            b.get(x, y).unwrap()
        }
    });
    let (_, r0, r1) = two_frames(TrackerParams::default(), &a, &b, |p| {
        [p[0] + 0.6, p[1] + 0.4]
    });
    let (mut covered, mut tracked, mut off) = (0, 0, 0);
    for (p0, p1) in r0.points.iter().zip(&r1.points) {
        let (x, y) = (p0.x + 0.6, p0.y + 0.4);
        // Window (21 px) entirely inside an occluder: must be lost, and not for lack of texture.
        if inside(flat, x, y, 10.0) || inside(arm, x, y, 10.0) {
            covered += 1;
            assert!(
                matches!(p1.status, Status::Diverged | Status::ForwardBackward),
                "feature {} at ({x}, {y}) is {:?}",
                p1.id,
                p1.status
            );
        }
        // Nearly everything still tracked is where it should be (a partly covered window may
        // drift by up to about the forward-backward threshold).
        if p1.status == Status::Tracked {
            let e = ((p1.x - x).powi(2) + (p1.y - y).powi(2)).sqrt();
            tracked += 1;
            if e > 0.5 {
                off += 1;
            }
            assert!(
                e < 3.0,
                "feature {} at ({x}, {y}) tracked {e} px off",
                p1.id
            );
        }
    }
    println!("occluded: {covered} fully covered features lost; {off} of {tracked} tracked are more than 0.5 px off");
    assert!(
        off * 25 <= tracked,
        "{off} of {tracked} tracked features are off"
    );
    assert!(covered >= 20, "{covered}");
}

#[test]
fn grid_spread_reaches_a_small_weak_patch() {
    // Strong texture on the left half, a 40x40 weak patch on the otherwise plain right half.
    let strong = BlobTexture::new(7, 0.0, 0.0, W as f32, H as f32, 30.0, 90.0);
    let weak = BlobTexture::new(8, 0.0, 0.0, W as f32, H as f32, 30.0, 25.0);
    let patch = (230.0, 150.0, 270.0, 190.0);
    let img = GrayImage::from_fn(W, H, |x, y| {
        let (x, y) = (x as f32, y as f32);
        if x < 160.0 {
            strong.sample(x, y)
        } else if x >= patch.0 && x < patch.2 && y >= patch.1 && y < patch.3 {
            weak.sample(x, y)
        } else {
            128.0
        }
    });
    let in_patch = |p: &[f32; 2]| {
        p[0] >= patch.0 - 2.0
            && p[0] < patch.2 + 2.0
            && p[1] >= patch.1 - 2.0
            && p[1] < patch.3 + 2.0
    };
    let budget = TrackerParams {
        max_features: 150,
        ..TrackerParams::default()
    };
    let plain = detect_features(
        &img,
        &TrackerParams {
            spread: Spread::None,
            ..budget.clone()
        },
    )
    .unwrap();
    // The whole budget shared by the grid, and the default (half shared, half to the strongest).
    let grid = detect_features(
        &img,
        &TrackerParams {
            grid_share: 1.0,
            ..budget.clone()
        },
    )
    .unwrap();
    let half = detect_features(&img, &budget).unwrap();
    let (np, ng, nh) = (
        plain.iter().filter(|p| in_patch(p)).count(),
        grid.iter().filter(|p| in_patch(p)).count(),
        half.iter().filter(|p| in_patch(p)).count(),
    );
    assert!(nh > np, "default spread gave the patch {nh}, plain {np}");
    println!(
        "patch features: {np} of {} without spread, {ng} of {} with the grid",
        plain.len(),
        grid.len()
    );
    assert!(ng >= 10, "grid gave the patch {ng} features");
    assert!(ng > np + 5, "grid {ng} vs plain {np}");
    // Nothing is detected on the plain background.
    for p in &grid {
        assert!(
            p[0] < 163.0 || in_patch(p),
            "feature on the plain background at {p:?}"
        );
    }
}

#[test]
fn more_features_when_asked_and_at_the_border() {
    let img = texture(9).render(W, H, |x, y| (x, y));
    let many = detect_features(
        &img,
        &TrackerParams {
            max_features: 1500,
            ..TrackerParams::default()
        },
    )
    .unwrap();
    let few = detect_features(
        &img,
        &TrackerParams {
            max_features: 50,
            ..TrackerParams::default()
        },
    )
    .unwrap();
    println!(
        "{} features when 1500 asked, {} when 50",
        many.len(),
        few.len()
    );
    assert!(many.len() > 700);
    assert_eq!(few.len(), 50);
    let near = many
        .iter()
        .filter(|p| p[0] < 10.0 || p[1] < 10.0 || p[0] > W as f32 - 11.0 || p[1] > H as f32 - 11.0)
        .count();
    assert!(
        near >= 20,
        "only {near} features within 10 px of the border"
    );
    // Minimum distance holds.
    for (i, p) in many.iter().enumerate() {
        for q in &many[i + 1..] {
            assert!((p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2) >= 49.0 - 1e-3);
        }
    }
}

#[test]
fn illumination_change_does_not_break_tracking() {
    let tex = texture(10);
    let a = tex.render(W, H, |x, y| (x, y));
    let shifted = tex.render(W, H, |x, y| (x - 0.8, y - 1.4));
    // Brighter and more contrasted, plus a slow gradient across the image (a window's light).
    let b = GrayImage::from_fn(W, H, |x, y| {
        1.3 * shifted.get(x, y).unwrap() - 30.0 + 0.05 * x as f32
    });
    let (errs, r0, _) = two_frames(TrackerParams::default(), &a, &b, |p| {
        [p[0] + 0.8, p[1] + 1.4]
    });
    let med = median(errs.clone());
    println!(
        "illumination change, compensated: {} of {} tracked, median {med:.4} px",
        errs.len(),
        r0.points.len()
    );
    assert!(
        errs.len() * 100 >= r0.points.len() * 90,
        "only {} of {}",
        errs.len(),
        r0.points.len()
    );
    assert!(med < 0.1, "median {med}");
    let (errs_off, _, _) = two_frames(
        TrackerParams {
            illumination: false,
            ..TrackerParams::default()
        },
        &a,
        &b,
        |p| [p[0] + 0.8, p[1] + 1.4],
    );
    println!(
        "illumination change, not compensated: {} tracked, median {:.4} px",
        errs_off.len(),
        if errs_off.is_empty() {
            f32::NAN
        } else {
            median(errs_off)
        }
    );
}

#[test]
fn fading_texture_ends_as_low_texture() {
    let tex = texture(11);
    let frame = |k: i32| {
        let c = 0.6f32.powi(k);
        GrayImage::from_fn(W, H, |x, y| {
            128.0 + c * (tex.sample(x as f32, y as f32) - 128.0)
        })
    };
    let mut t = Tracker::new(TrackerParams::default(), &frame(0)).unwrap();
    let mut low = 0;
    for k in 1..20 {
        let rec = t.step(&frame(k)).unwrap();
        low += rec
            .points
            .iter()
            .filter(|p| p.status == Status::LowTexture)
            .count();
    }
    println!("fading: {low} low texture, summary {:?}", t.summary().lost);
    assert_eq!(t.alive().count(), 0, "features survive on a flat image");
    assert!(low > 0);
}

fn run_sequence(threads: usize) -> Vec<FrameRecord> {
    let tex = texture(12);
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap();
    pool.install(|| {
        let mut out = Vec::new();
        let mut t = Tracker::new(
            TrackerParams {
                redetect: true,
                redetect_every: 2,
                ..TrackerParams::default()
            },
            &tex.render(W, H, |x, y| (x, y)),
        )
        .unwrap();
        out.push(t.record().clone());
        for k in 1..6 {
            let d = k as f32;
            out.push(
                t.step(&tex.render(W, H, |x, y| (x - 2.1 * d, y + 0.9 * d)))
                    .unwrap()
                    .clone(),
            );
        }
        out
    })
}

#[test]
fn results_do_not_depend_on_threads() {
    assert_eq!(run_sequence(1), run_sequence(2));
}

#[test]
fn stream_is_valid_and_summary_matches() {
    let tex = texture(13);
    let flat = (100.0, 80.0, 180.0, 160.0);
    let frames: Vec<Result<GrayImage, TrackError>> = (0..8)
        .map(|k| {
            let d = k as f32;
            let img = tex.render(W, H, |x, y| (x + 3.0 * d, y - 0.5 * d));
            // Frames 2 and 3 are occluded in the middle; re-detection refills afterwards.
            Ok(GrayImage::from_fn(W, H, |x, y| {
                let (xf, yf) = (x as f32, y as f32);
                if (2..=3).contains(&k)
                    && xf >= flat.0
                    && xf < flat.2
                    && yf >= flat.1
                    && yf < flat.3
                {
                    150.0
                } else {
                    img.get(x, y).unwrap()
                }
            }))
        })
        .collect();
    let params = TrackerParams {
        redetect: true,
        redetect_every: 5,
        ..TrackerParams::default()
    };
    let header = tracks_header(W, H, "synthetic", &params);
    let mut writer = TrackStreamWriter::new(Vec::new(), &header).unwrap();
    let mut seen = Vec::new();
    let mut cb = |s: &FrameStats| seen.push(*s);
    let summary = track_frames(frames, &params, &mut writer, Some(&mut cb)).unwrap();
    let bytes = writer.finish().unwrap();
    let read = read_tracks(&mut bytes.as_slice(), "mem").unwrap();
    assert!(!read.truncated);
    let set = read.tracks;
    assert_eq!(set.frames, 8);
    assert_eq!(summary.frames, 8);
    assert_eq!(seen.len(), 8);
    assert_eq!(set.tracks.len() as u32, summary.features_detected);
    assert_eq!(
        set.tracks.iter().filter(|t| t.end.is_none()).count() as u32,
        summary.kept_to_end
    );
    let counts = set.end_counts();
    assert_eq!(
        counts.get("tracked").copied().unwrap_or(0) as u32,
        summary.kept_to_end
    );
    assert_eq!(
        counts.get("out_of_view").copied().unwrap_or(0) as u32,
        summary.lost.out_of_view
    );
    assert_eq!(
        counts.get("diverged").copied().unwrap_or(0) as u32
            + counts.get("forward_backward").copied().unwrap_or(0) as u32,
        summary.lost.diverged + summary.lost.forward_backward
    );
    assert!(
        summary.lost.diverged + summary.lost.forward_backward > 10,
        "{:?}",
        summary.lost
    );
    let redetected: u32 = seen.iter().map(|s| s.detected).sum::<u32>() - seen[0].detected;
    assert!(redetected > 0, "no re-detection");
    // New features start at frame 5 with ids above every first-frame id.
    let first_max = set
        .tracks
        .iter()
        .filter(|t| t.first_frame == 0)
        .map(|t| t.id)
        .max()
        .unwrap();
    for t in set.tracks.iter().filter(|t| t.first_frame > 0) {
        assert_eq!(t.first_frame, 5);
        assert!(t.id > first_max);
    }
    assert!(summary.report().contains("frames: 8"));
    println!("{}", summary.report());
}

#[test]
fn errors_are_reported() {
    let img = texture(14).render(W, H, |x, y| (x, y));
    let e = Tracker::new(
        TrackerParams {
            window: 20,
            ..TrackerParams::default()
        },
        &img,
    )
    .unwrap_err();
    assert!(e.to_string().contains("window 20"), "{e}");
    let mut t = Tracker::new(TrackerParams::default(), &img).unwrap();
    let e = t.step(&GrayImage::new(100, 100)).unwrap_err();
    assert_eq!(
        e.to_string(),
        "frame 1 is 100x100, earlier frames are 320x240"
    );
    let e = Tracker::new(TrackerParams::default(), &GrayImage::new(2, 2)).unwrap_err();
    assert!(e.to_string().contains("too small"), "{e}");
    let mut w = TrackStreamWriter::new(
        Vec::new(),
        &tracks_header(1, 1, "x", &TrackerParams::default()),
    )
    .unwrap();
    let e = track_frames(Vec::new(), &TrackerParams::default(), &mut w, None).unwrap_err();
    assert!(e.to_string().contains("no frames"), "{e}");
    // NaN pixels are taken as 0, never propagated.
    let nan = GrayImage::from_f32(4, 4, vec![f32::NAN; 16]).unwrap();
    assert!(nan.data().iter().all(|v| *v == 0.0));
    let blank = Tracker::new(TrackerParams::default(), &GrayImage::new(64, 64)).unwrap();
    assert_eq!(blank.alive().count(), 0);
}

#[test]
fn tiny_and_odd_inputs_do_not_panic() {
    let mut rng = synth::Rng::new(1);
    for (w, h) in [(3, 3), (5, 40), (40, 5), (12, 12), (23, 17)] {
        let mut img = || GrayImage::from_fn(w, h, |_, _| rng.range(0.0, 255.0));
        let (a, b) = (img(), img());
        for params in [
            TrackerParams::default(),
            TrackerParams {
                window: 3,
                max_level: 0,
                block_size: 1,
                ..TrackerParams::default()
            },
            TrackerParams {
                max_features: 0,
                ..TrackerParams::default()
            },
            TrackerParams {
                illumination: false,
                fb_threshold: None,
                redetect: true,
                redetect_every: 1,
                ..TrackerParams::default()
            },
        ] {
            let mut t = Tracker::new(params, &a).unwrap();
            for _ in 0..3 {
                let rec = t.step(&b).unwrap();
                assert!(rec
                    .points
                    .iter()
                    .all(|p| p.status != Status::Tracked || (p.x.is_finite() && p.y.is_finite())));
            }
        }
    }
}

/// Median drift after a 30° turn in 1° steps (what a pushed link does), with and without the
/// rigid refinement.
fn turning_drift(refine: bool) -> (f32, usize) {
    let tex = texture(9);
    let frames: Vec<Affine> = (0..31)
        .map(|k| Affine::rot_scale(k as f32, 1.0, 0.5 * k as f32, 0.0))
        .collect();
    let params = TrackerParams {
        rotation_refinement: refine,
        ..TrackerParams::default()
    };
    let mut t = Tracker::new(params, &frames[0].render(&tex)).unwrap();
    let start: Vec<(u32, [f32; 2])> = t.alive().collect();
    for f in &frames[1..] {
        t.step(&f.render(&tex)).unwrap();
    }
    let last = frames[frames.len() - 1];
    let errs: Vec<f32> = t
        .alive()
        .map(|(id, p)| {
            let g = last.apply(start.iter().find(|s| s.0 == id).unwrap().1);
            ((p[0] - g[0]).powi(2) + (p[1] - g[1]).powi(2)).sqrt()
        })
        .collect();
    (median(errs.clone()), errs.len())
}

#[test]
fn rotation_refinement_removes_turning_drift() {
    let (with, kept) = turning_drift(true);
    let (without, _) = turning_drift(false);
    println!("30° turn: median drift {with:.3} px with refinement ({kept} kept), {without:.3} px without");
    assert!(kept > 100, "{kept} features kept");
    assert!(with < 0.3, "median drift with refinement {with}");
    assert!(
        with * 2.0 < without,
        "refinement {with} vs translational only {without}"
    );
}

/// The tests above run on the widest kernels this processor has (`simd`: AVX-512, AVX2 + FMA,
/// SSE2 or plain Rust); this runs a few of them again in child processes with the wider kernels
/// turned off, so the other paths meet the same accuracy against the known motion.
#[test]
fn narrower_kernels_track_alike() {
    const CHILD: &str = "ARTICULATE_TRACK_TEST_CHILD";
    if std::env::var_os(CHILD).is_some() {
        return;
    }
    let exe = std::env::current_exe().expect("the test binary's path");
    let tests = [
        "subpixel_translation_is_accurate",
        "subpixel_affine_is_accurate",
        "occluded_features_are_lost",
        "rotation_refinement_removes_turning_drift",
    ];
    for off in ["ARTICULATE_TRACK_NO_AVX512", "ARTICULATE_TRACK_NO_AVX2"] {
        let out = std::process::Command::new(&exe)
            .args(["--exact", "--test-threads", "1"])
            .args(tests)
            .env(off, "1")
            .env(CHILD, "1")
            .output()
            .expect("the test binary runs");
        let text = String::from_utf8_lossy(&out.stdout);
        assert!(
            out.status.success() && text.contains(&format!("{} passed", tests.len())),
            "with {off} set:\n{text}\n{}",
            String::from_utf8_lossy(&out.stderr)
        );
    }
}
