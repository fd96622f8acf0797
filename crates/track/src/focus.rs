//! The focus pass: more features where the interaction moved something.
//!
//! The 500 most distinctive corners of a scene lie mostly on the table: a small object, or one
//! whose texture is as plain as the table's (the paper's wooden toy), keeps a handful of features
//! per link, too few for a highly connected cluster. But the robot watches its own interaction, so
//! after one pass over the frames it knows where the motion happened. The focus pass
//! ([`track_frames_focused`]) uses that:
//!
//! 1. Track the scene's features as usual (the paper's pass), writing each frame as it comes.
//! 2. Survey the motion: a feature moved when its displacement from frame 0, less the frame's
//!    median displacement (the camera's or the table's motion), exceeded the larger of
//!    [`FocusParams::min_motion_px`] and [`FocusParams::noise_multiple`] times the tracks' own
//!    noise (a low quantile of the features' largest residual displacement: most of a scene does
//!    not move).
//! 3. The moving region is every pixel within [`FocusParams::radius_windows`] tracking windows of
//!    a moved feature's frame-0 position. Detect up to [`FocusParams::max_features`] more corners
//!    there, [`FocusParams::min_distance`] apart and from the first pass's features, in frame 0.
//! 4. Track them, with a smaller window ([`FocusParams::window`]), through the frames read again,
//!    and write them as a supplementary pass of the tracks stream
//!    ([`articulate_traj::TrackRecord::Pass`]; the new features get ids after the first pass's).
//!
//! The features of pass 1 are tracked exactly as without the focus pass (a feature's track does
//! not depend on the other features), so the focus pass only adds tracks. It reads the frames
//! twice: the source must be re-readable (a folder or a file, not a pipe). Both passes stream:
//! memory does not grow with the number of frames, and a stream cut off in the second pass still
//! holds the whole first pass.
//!
//! The detection region ([`TrackerParams::region`]) applies to the added features as to the
//! first pass's: they are detected only inside it, and lost on its mask.

use std::io::Write;
use std::time::Instant;

use articulate_traj::{FrameRecord, Status, TrackStreamWriter};
use serde::{Deserialize, Serialize};

use crate::{
    detect_features, read_first, run_pass, track_frames, FrameStats, GrayImage, Spread, TrackError,
    TrackSummary, Tracker, TrackerParams,
};

/// Parameters of the focus pass ([`TrackerParams::focus`]).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct FocusParams {
    /// Run the focus pass: on. Off gives the paper's single pass.
    pub enabled: bool,
    /// Most features added in the moving region: 500, as many again as the scene pass.
    pub max_features: usize,
    /// Least distance between two features in the moving region (and to the first pass's),
    /// pixels: 5, a quarter of the tracking window (windows overlap, points stay distinct).
    pub min_distance: f32,
    /// Side of the tracking window of the added features, pixels, odd: 11, about half the scene's.
    /// The parts that need the focus pass are small or thin, and a window that straddles a
    /// part's edge sees two motions and drifts; measured on the simulator's tools and toy, 11
    /// halves the pivot error's p95 against 21 (and 7 or 9 do no better).
    pub window: usize,
    /// Radius of the moving region around each moved feature, in scene tracking windows: 2. A link
    /// with a few moved features along it is covered from end to end.
    pub radius_windows: f32,
    /// Least displacement that counts as motion, pixels: 1 (the paper: "small displacement of
    /// the object suffice"), whatever the noise.
    pub min_motion_px: f32,
    /// Motion must also exceed this multiple of the tracks' noise: 10.
    pub noise_multiple: f32,
    /// Quantile of the features' largest residual displacement taken as the noise: 0.25 (the
    /// static part of a scene is most of it, and at least a quarter).
    pub noise_quantile: f32,
}

impl Default for FocusParams {
    fn default() -> Self {
        FocusParams {
            enabled: true,
            max_features: 500,
            min_distance: 5.0,
            window: 11,
            radius_windows: 2.0,
            min_motion_px: 1.0,
            noise_multiple: 10.0,
            noise_quantile: 0.25,
        }
    }
}

impl FocusParams {
    /// Check every field; the message names the field and its allowed range.
    pub fn validate(&self) -> Result<(), TrackError> {
        let bad = |m: String| Err(TrackError::Params(m));
        if self.max_features > 1_000_000 {
            return bad(format!(
                "focus.max_features {} is above 1000000",
                self.max_features
            ));
        }
        if self.window % 2 == 0 || self.window < 3 || self.window > 127 {
            return bad(format!(
                "focus.window {} is not odd and in [3, 127]",
                self.window
            ));
        }
        for (name, v, hi) in [
            ("min_distance", self.min_distance, 10_000.0),
            ("radius_windows", self.radius_windows, 1_000.0),
            ("min_motion_px", self.min_motion_px, 10_000.0),
            ("noise_multiple", self.noise_multiple, 1_000.0),
        ] {
            if !(v.is_finite() && (0.0..=hi).contains(&v)) {
                return bad(format!("focus.{name} {v} is not in [0, {hi}]"));
            }
        }
        if !(self.noise_quantile.is_finite() && (0.0..=1.0).contains(&self.noise_quantile)) {
            return bad(format!(
                "focus.noise_quantile {} is not in [0, 1]",
                self.noise_quantile
            ));
        }
        Ok(())
    }
}

/// Where the first pass saw motion: each frame-0 feature's largest displacement from its start,
/// less the frame's median displacement, while it was tracked.
#[derive(Debug, Default)]
struct MotionSurvey {
    /// Frame-0 position by id (features of frame 0 only: later ones have no frame-0 position).
    start: Vec<[f32; 2]>,
    /// Largest residual displacement by id.
    largest: Vec<f32>,
    dx: Vec<f32>,
    dy: Vec<f32>,
}

fn median(v: &mut [f32]) -> f32 {
    if v.is_empty() {
        return 0.0;
    }
    let mid = v.len() / 2;
    let (_, m, _) = v.select_nth_unstable_by(mid, f32::total_cmp);
    *m
}

impl MotionSurvey {
    fn first(record: &FrameRecord) -> MotionSurvey {
        // Frame 0 lists features with ids 0..n in order (detection), but do not rely on it.
        let n = record.points.iter().map(|p| p.id + 1).max().unwrap_or(0) as usize;
        let mut start = vec![[f32::NAN; 2]; n];
        for p in &record.points {
            start[p.id as usize] = [p.x, p.y];
        }
        MotionSurvey {
            largest: vec![0.0; n],
            start,
            dx: Vec::new(),
            dy: Vec::new(),
        }
    }

    fn observe(&mut self, record: &FrameRecord) {
        let tracked = || {
            record.points.iter().filter(|p| {
                p.status == Status::Tracked
                    && (p.id as usize) < self.start.len()
                    && self.start[p.id as usize][0].is_finite()
            })
        };
        self.dx.clear();
        self.dy.clear();
        for p in tracked() {
            let s = self.start[p.id as usize];
            self.dx.push(p.x - s[0]);
            self.dy.push(p.y - s[1]);
        }
        let (mx, my) = (median(&mut self.dx), median(&mut self.dy));
        let mut updates = Vec::new();
        for p in tracked() {
            let s = self.start[p.id as usize];
            let r = (p.x - s[0] - mx).hypot(p.y - s[1] - my);
            updates.push((p.id as usize, r));
        }
        for (i, r) in updates {
            if r > self.largest[i] {
                self.largest[i] = r;
            }
        }
    }

    /// Frame-0 positions of the features that moved, and the motion threshold used.
    fn moved(&self, params: &FocusParams) -> (Vec<[f32; 2]>, f32) {
        let mut all: Vec<f32> = (0..self.start.len())
            .filter(|&i| self.start[i][0].is_finite())
            .map(|i| self.largest[i])
            .collect();
        if all.is_empty() {
            return (Vec::new(), params.min_motion_px);
        }
        all.sort_unstable_by(f32::total_cmp);
        let q = ((all.len() - 1) as f32 * params.noise_quantile).round() as usize;
        let threshold = params
            .min_motion_px
            .max(params.noise_multiple * all[q.min(all.len() - 1)]);
        let moved = (0..self.start.len())
            .filter(|&i| self.start[i][0].is_finite() && self.largest[i] > threshold)
            .map(|i| self.start[i])
            .collect();
        (moved, threshold)
    }
}

/// Points on a coarse grid of cells, for "is any point within r" queries.
struct PointGrid {
    cell: f32,
    cols: usize,
    rows: usize,
    cells: Vec<Vec<[f32; 2]>>,
}

impl PointGrid {
    fn new(width: u32, height: u32, cell: f32) -> PointGrid {
        let cell = cell.max(1.0);
        let cols = (width as f32 / cell).ceil().max(1.0) as usize;
        let rows = (height as f32 / cell).ceil().max(1.0) as usize;
        PointGrid {
            cell,
            cols,
            rows,
            cells: vec![Vec::new(); cols * rows],
        }
    }

    fn index(&self, x: f32, y: f32) -> (usize, usize) {
        let c = ((x / self.cell).floor().max(0.0) as usize).min(self.cols - 1);
        let r = ((y / self.cell).floor().max(0.0) as usize).min(self.rows - 1);
        (c, r)
    }

    fn insert(&mut self, p: [f32; 2]) {
        let (c, r) = self.index(p[0], p[1]);
        self.cells[r * self.cols + c].push(p);
    }

    /// Whether a point lies within `radius` (at most one cell) of `p`.
    fn near(&self, p: [f32; 2], radius: f32) -> bool {
        let (c, r) = self.index(p[0], p[1]);
        let r2 = radius * radius;
        for rr in r.saturating_sub(1)..(r + 2).min(self.rows) {
            for cc in c.saturating_sub(1)..(c + 2).min(self.cols) {
                for q in &self.cells[rr * self.cols + cc] {
                    if (q[0] - p[0]).powi(2) + (q[1] - p[1]).powi(2) < r2 {
                        return true;
                    }
                }
            }
        }
        false
    }
}

/// The corners of `first_frame` to add: inside the moving region around `moved`, at least
/// `min_distance` from each other and from `existing`, best first, at most `max_features`.
fn focus_points(
    first_frame: &GrayImage,
    params: &TrackerParams,
    moved: &[[f32; 2]],
    existing: &[[f32; 2]],
) -> Result<Vec<[f32; 2]>, TrackError> {
    let focus = &params.focus;
    if moved.is_empty() || focus.max_features == 0 {
        return Ok(Vec::new());
    }
    let (w, h) = (first_frame.width(), first_frame.height());
    let radius = (focus.radius_windows * params.window as f32).max(1.0);
    let mut region = PointGrid::new(w, h, radius);
    for &p in moved {
        region.insert(p);
    }
    let spacing = focus.min_distance.max(1.0);
    let mut taken = PointGrid::new(w, h, spacing);
    for &p in existing {
        taken.insert(p);
    }
    // Every corner of the image at the focus spacing, best first; the region keeps its own.
    let budget = ((w as f32 * h as f32) / (spacing * spacing)).ceil() as usize;
    let detect = TrackerParams {
        max_features: budget.clamp(1, 1_000_000),
        min_distance: focus.min_distance,
        spread: Spread::None,
        redetect: false,
        ..params.clone()
    };
    let mut out = Vec::new();
    for p in detect_features(first_frame, &detect)? {
        if out.len() >= focus.max_features {
            break;
        }
        if region.near(p, radius) && !taken.near(p, focus.min_distance) {
            taken.insert(p);
            out.push(p);
        }
    }
    Ok(out)
}

/// What the focus pass did, for reports.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct FocusSummary {
    /// Features of the first pass that moved.
    pub moved: u32,
    /// The motion threshold, pixels.
    pub motion_threshold_px: f32,
    /// Features added in the moving region.
    pub added: u32,
}

fn add_summary(a: &mut TrackSummary, b: &TrackSummary) {
    a.features_detected += b.features_detected;
    a.kept_to_end += b.kept_to_end;
    a.lost.out_of_view += b.lost.out_of_view;
    a.lost.diverged += b.lost.diverged;
    a.lost.forward_backward += b.lost.forward_backward;
    a.lost.low_texture += b.lost.low_texture;
    a.realigned += b.realigned;
    a.rescued += b.rescued;
    a.timings.add(&b.timings);
}

/// [`track_frames`] with the focus pass when [`TrackerParams::focus`] is enabled (see the module
/// docs): `open` gives the frame source, and is called twice when the first pass saw motion.
/// Without the focus pass this is exactly [`track_frames`] on `open()`.
///
/// Returns the summary of both passes and what the focus pass did. `stats`, when given, is
/// called for every frame as it is written.
pub fn track_frames_focused<I, F, W>(
    mut open: F,
    params: &TrackerParams,
    writer: &mut TrackStreamWriter<W>,
    mut stats: Option<&mut dyn FnMut(&FrameStats)>,
) -> Result<(TrackSummary, FocusSummary), TrackError>
where
    F: FnMut() -> Result<I, TrackError>,
    I: IntoIterator<Item = Result<GrayImage, TrackError>>,
    W: Write,
{
    if !params.focus.enabled {
        let s = track_frames(open()?, params, writer, stats)?;
        return Ok((s, FocusSummary::default()));
    }
    params.focus.validate()?;
    // Pass 1: the scene's features, surveying the motion as the frames go by.
    let mut frames = open()?.into_iter();
    let (first, decode) = read_first(&mut frames, "the frame source")?;
    let mut tracker = Tracker::new(params.clone(), &first)?;
    let existing: Vec<[f32; 2]> = tracker.record().points.iter().map(|p| [p.x, p.y]).collect();
    let mut survey = MotionSurvey::first(tracker.record());
    let first_pass = run_pass(
        &mut tracker,
        decode,
        frames,
        0,
        writer,
        &mut stats,
        &mut |r| survey.observe(r),
    )?;
    let mut summary = tracker.summary();
    summary.timings.decode += first_pass.decode;
    summary.timings.write += first_pass.write;
    let (moved, threshold) = survey.moved(&params.focus);
    let t = Instant::now();
    let added = focus_points(&first, params, &moved, &existing)?;
    summary.timings.detect += t.elapsed();
    drop(first);
    let focus = FocusSummary {
        moved: moved.len() as u32,
        motion_threshold_px: threshold,
        added: added.len() as u32,
    };
    if added.is_empty() {
        return Ok((summary, focus));
    }
    // Pass 2: the added features, through the frames read again, written as a supplementary
    // pass of the stream; new ids after pass 1's.
    let offset = summary.features_detected;
    let second = TrackerParams {
        redetect: false,
        window: params.focus.window,
        ..params.clone()
    };
    let mut frames = open()?.into_iter();
    let (first, decode) = read_first(
        &mut frames,
        "the frame source (read again for the focus pass)",
    )?;
    let mut extra = Tracker::with_points(second, &first, &added)?;
    drop(first);
    let t = Instant::now();
    writer.begin_pass(offset)?;
    summary.timings.write += t.elapsed();
    let second_pass = run_pass(
        &mut extra,
        decode,
        frames,
        offset,
        writer,
        &mut stats,
        &mut |_| {},
    )?;
    if second_pass.frames != first_pass.frames {
        return Err(TrackError::Image(format!(
            "the frame source gave {} frames when read again for the focus pass, {} the first time",
            second_pass.frames, first_pass.frames
        )));
    }
    let mut s2 = extra.summary();
    s2.timings.decode += second_pass.decode;
    s2.timings.write += second_pass.write;
    add_summary(&mut summary, &s2);
    Ok((summary, focus))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::synth::BlobTexture;
    use articulate_traj::{read_tracks, TrackHeader};

    /// A textured table with a small plain-ish square that slides right by 0.5 px per frame.
    fn scene(frames: usize) -> Vec<GrayImage> {
        let table = BlobTexture::new(11, 0.0, 0.0, 320.0, 240.0, 60.0, 200.0);
        let patch = BlobTexture::new(12, 0.0, 0.0, 320.0, 240.0, 80.0, 200.0);
        (0..frames)
            .map(|k| {
                let dx = 0.5 * k as f32;
                GrayImage::from_fn(320, 240, |x, y| {
                    let (x, y) = (x as f32, y as f32);
                    let u = x - dx;
                    if (140.0..190.0).contains(&u) && (100.0..150.0).contains(&y) {
                        patch.sample(u, y)
                    } else {
                        table.sample(x, y)
                    }
                })
            })
            .collect()
    }

    fn run(frames: &[GrayImage], params: &TrackerParams) -> (Vec<u8>, TrackSummary, FocusSummary) {
        let mut w = TrackStreamWriter::new(Vec::new(), &TrackHeader::new(320, 240, "t")).unwrap();
        let (s, f) =
            track_frames_focused(|| Ok(frames.iter().cloned().map(Ok)), params, &mut w, None)
                .unwrap();
        (w.finish().unwrap(), s, f)
    }

    #[test]
    fn adds_features_where_things_moved_and_keeps_the_first_pass() {
        let frames = scene(12);
        let params = TrackerParams {
            max_features: 100,
            ..TrackerParams::default()
        };
        let (bytes, summary, focus) = run(&frames, &params);
        assert!(focus.moved > 0, "{focus:?}");
        assert!(focus.added > 10, "{focus:?}");
        let tracks = read_tracks(&mut &bytes[..], "t").unwrap().tracks;
        // Every added feature starts near the moving square (within the region radius).
        let radius = params.focus.radius_windows * params.window as f32;
        let first_pass = summary.features_detected - focus.added;
        for t in tracks.tracks.iter().filter(|t| t.id >= first_pass) {
            let p = t.positions[0];
            assert!(
                p[0] > 140.0 - radius && p[0] < 190.0 + radius,
                "added feature {} at {p:?}",
                t.id
            );
            assert!(p[1] > 100.0 - radius && p[1] < 150.0 + radius);
        }
        // The first pass's tracks are those of the plain tracker.
        let off = TrackerParams {
            focus: FocusParams {
                enabled: false,
                ..FocusParams::default()
            },
            ..params.clone()
        };
        let (plain, _, none) = run(&frames, &off);
        assert_eq!(none, FocusSummary::default());
        let plain = read_tracks(&mut &plain[..], "t").unwrap().tracks;
        for t in &plain.tracks {
            let same = tracks.tracks.iter().find(|u| u.id == t.id).unwrap();
            assert_eq!(same, t);
        }
        // Added features whose window lies on the square follow it (0.5 px per frame to the
        // right).
        let mut on_square = 0;
        for t in tracks.tracks.iter().filter(|t| t.id >= first_pass) {
            let p = t.positions[0];
            if (150.0..180.0).contains(&p[0]) && (110.0..140.0).contains(&p[1]) && t.end.is_none() {
                let q = t.positions[t.positions.len() - 1];
                assert!(
                    (q[0] - p[0] - 5.5).abs() < 0.3 && (q[1] - p[1]).abs() < 0.3,
                    "feature {} from {p:?} to {q:?}",
                    t.id
                );
                on_square += 1;
            }
        }
        assert!(on_square >= 5, "{on_square}");
    }

    #[test]
    fn nothing_moved_nothing_added() {
        let frames: Vec<GrayImage> = (0..5).map(|_| scene(1)[0].clone()).collect();
        let (_, _, focus) = run(&frames, &TrackerParams::default());
        assert_eq!(focus.moved, 0);
        assert_eq!(focus.added, 0);
    }

    #[test]
    fn a_source_that_changes_length_is_an_error() {
        let frames = scene(8);
        let mut calls = 0;
        let mut w = TrackStreamWriter::new(Vec::new(), &TrackHeader::new(320, 240, "t")).unwrap();
        let r = track_frames_focused(
            || {
                calls += 1;
                let n = if calls == 1 { 8 } else { 6 };
                Ok(frames[..n].iter().cloned().map(Ok))
            },
            &TrackerParams::default(),
            &mut w,
            None,
        );
        assert!(r.is_err());
    }

    #[test]
    fn invalid_focus_parameters_are_refused() {
        let p = FocusParams {
            radius_windows: f32::NAN,
            ..FocusParams::default()
        };
        assert!(p.validate().is_err());
        assert!(FocusParams::default().validate().is_ok());
    }
}
