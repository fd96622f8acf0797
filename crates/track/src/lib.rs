//! The tracking stage: a pure-Rust KLT tracker.
//!
//! Takes a sequence of frames (grey images, from a folder of PNG/JPEG files or a YUV4MPEG2 stream,
//! see [`source`]) and gives feature tracks, streamed frame by frame into a tracks stream
//! ([`articulate_traj::TrackStreamWriter`]): frame 0 lists every detected feature, each later frame
//! every feature still tracked and every feature that ended in it with the reason
//! ([`Status::OutOfView`], [`Status::Diverged`], [`Status::ForwardBackward`],
//! [`Status::LowTexture`]). A lost feature never comes back; re-detection (off by default) adds new
//! features with new ids. Memory does not depend on the length of the sequence. Detection may be
//! restricted to a rectangle of interest and kept off masked pixels ([`DetectionRegion`]).
//!
//! Algorithms:
//! - Detection: Shi & Tomasi, "Good features to track", CVPR 1994 — minimum eigenvalue of the
//!   structure tensor over a 3x3 block, quality level 0.01 of the best response, 3x3 non-maximum
//!   suppression, minimum distance, as OpenCV's `goodFeaturesToTrack`; plus a per-cell quota
//!   ([`Spread::Grid`]) so every region of the image, and so every moving body, gets features.
//! - Tracking: Lucas & Kanade, "An iterative image registration technique", IJCAI 1981, in
//!   J.-Y. Bouguet's pyramidal form ("Pyramidal implementation of the Lucas Kanade feature
//!   tracker", OpenCV's `calcOpticalFlowPyrLK`: 21x21 window, 4 levels, 30 iterations, 0.01 px),
//!   computed with the inverse compositional algorithm of Baker & Matthews ("Lucas-Kanade 20 years
//!   on", IJCV 2004): the template and its spatial gradient matrix are interpolated once per
//!   feature and level, each iteration only samples the next frame. Optional gain and bias
//!   compensation of the residual handles lighting drift. Each feature starts where its last
//!   motion predicts it, on the finest level alone (kept when it lands within a pixel of the
//!   prediction), then on the two finest levels, and falls back to the full pyramid from no
//!   motion when those attempts fail a test ([`TrackerParams::predict_motion`]).
//! - Failure detection: window out of the image, minimum eigenvalue of the spatial gradient matrix
//!   below OpenCV's `minEigThreshold`, residual too large or correlation too low after convergence
//!   (occlusion; the correlation corrected for the frames' noise, Spearman's correction for
//!   attenuation, with the noise estimated from the first frame by Immerkær's operator, "Fast noise
//!   variance estimation", CVIU 1996), and the forward–backward check of Kalal, Mikolajczyk &
//!   Matas (ICPR 2010). A feature failing them whose window is only partly covered (the arm over
//!   one side of it) is matched again robustly (iteratively reweighted least squares with
//!   Tukey's biweight) and followed that way while the cover lasts
//!   ([`TrackerParams::occlusion_rescue`]). A feature found more than a pixel from its
//!   prediction must match there distinctly better than its texture matches itself the same
//!   shift away (Lowe's ratio test, IJCV 2004), or it has landed on a repeat of its texture: a
//!   knurl's period, further along an edge ([`TrackerParams::reject_repeats`]).
//!
//! The paper this project follows (Katz & Brock, ICRA 2008) tracked the 500 most distinctive
//! features with OpenCV's implementation; [`TrackerParams::default`] has those values.
//!
//! How a feature ends, in the order the tests are made:
//! - [`Status::OutOfView`]: its window left the padded image during the iterations, its position
//!   came within [`TrackerParams::border_margin`] of the edge, or it failed one of the tests below
//!   while its window was cut by the edge (the window, not the feature, went out of view); or,
//!   with a mask ([`TrackerParams::region`], [`DetectionRegion`]), its new position lies on an
//!   ignored pixel.
//! - [`Status::LowTexture`]: the spatial gradient matrix of its window, in the previous frame or
//!   (seen by the backward pass) in the new one, has its minimum eigenvalue below
//!   [`TrackerParams::min_eig_threshold`].
//! - [`Status::Diverged`]: after convergence the mean absolute residual exceeds
//!   [`TrackerParams::max_residual`] or the correlation is below
//!   [`TrackerParams::min_correlation`] (occlusion by the robot's arm, a flat occluder). The
//!   correlation is corrected for what the frames' noise ([`TrackerParams::noise_sigma`]) takes off
//!   it: a faint texture, a few grey levels of contrast in noise of 1–2, correlates at 0.6–0.8 with
//!   itself one frame later however well it is aligned, and is not lost for that (a flat occluder
//!   leaves no correlation to correct; saturated pixels count as noise-free, so a window clipped
//!   by a highlight or the lighting drift gets no allowance). Also Diverged: a feature whose
//!   centre no longer looks as at its detection ([`TrackerParams::min_appearance_correlation`];
//!   with [`TrackerParams::realign`], only when its detection patch is not found again within
//!   1.5 px: `monitor`), and one found away from its prediction on a repeat of its texture
//!   ([`TrackerParams::reject_repeats`], `repeat`).
//! - [`Status::ForwardBackward`]: tracking the new position back to the previous frame misses the
//!   start by more than [`TrackerParams::fb_threshold`].
//!
//! With [`TrackerParams::occlusion_rescue`] (on), a feature ends `Diverged` or `ForwardBackward`
//! only when the rescue's robust match fails too (with the status the frame tests gave), and a
//! feature the robust match follows (its window still partly covered) ends `Diverged` when that
//! match fails.
//!
//! Coordinates are those of the tracks stream: pixel `(i, j)` has its centre at `(i, j)`. Images
//! are grey, `f32`, on the 0–255 scale ([`GrayImage`]). The inner loops use AVX2 and FMA when the
//! processor has them and SSE2 (or plain Rust) otherwise; per-feature work runs on rayon's pool
//! with one scratch per worker thread kept from frame to frame, and results do not depend on the
//! number of threads. Tracking allocates nothing per frame once its buffers have grown.
//!
//! ```
//! use articulate_track::{synth::BlobTexture, GrayImage, Status, Tracker, TrackerParams};
//! // A blob texture and the same texture moved by (1.5, -0.75) pixels.
//! let tex = BlobTexture::new(7, -20.0, -20.0, 100.0, 100.0, 30.0, 60.0);
//! let a = tex.render(80, 80, |x, y| (x, y));
//! let b = tex.render(80, 80, |x, y| (x - 1.5, y + 0.75));
//! let mut tracker = Tracker::new(TrackerParams::default(), &a).unwrap();
//! let first: Vec<_> = tracker.record().points.clone();
//! assert!(first.len() > 10);
//! let next = tracker.step(&b).unwrap();
//! let mut good = 0;
//! for (p0, p1) in first.iter().zip(&next.points) {
//!     assert_eq!(p0.id, p1.id);
//!     if p1.status == Status::Tracked {
//!         assert!((p1.x - p0.x - 1.5).abs() < 0.1 && (p1.y - p0.y + 0.75).abs() < 0.1);
//!         good += 1;
//!     }
//! }
//! assert!(good * 10 >= first.len() * 9);
//! ```

// `is_multiple_of` would need Rust 1.87; the workspace's minimum is 1.80.
#![allow(clippy::manual_is_multiple_of)]

mod detect;
mod error;
mod focus;
mod gray;
mod lk;
mod monitor;
mod noise;
mod occlusion;
mod pyramid;
mod region;
mod repeat;
mod rigid;
mod seeded;
mod simd;
pub mod source;
pub mod synth;

use std::io::Write;
use std::time::{Duration, Instant};

use articulate_traj::{FrameRecord, TrackHeader, TrackPoint, TrackStreamWriter};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

pub use articulate_traj::Status;
pub use error::TrackError;
pub use focus::{track_frames_focused, FocusParams, FocusSummary};
pub use gray::{GrayImage, LUMA_WEIGHTS};
pub use region::{DetectionRegion, Mask, Rect};
pub use source::{FolderSource, Y4mSource};

use detect::{cell_of, DetectConfig, Detector, Quota};
use lk::{Lk, LkConfig, Window};
use pyramid::Pyramid;

/// How detection shares features out over the image.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum Spread {
    /// Plain OpenCV: the best corners of the whole image.
    None,
    /// Divide the image into `cols x rows` cells; every cell first takes up to
    /// `max_features / (cols rows)` of its own best corners, then the remaining budget goes to the
    /// best remaining corners anywhere. A thin or plain body next to a textured table keeps features.
    Grid {
        /// Columns of cells.
        cols: u32,
        /// Rows of cells.
        rows: u32,
    },
}

/// Grid used to decide where re-detection refills when [`TrackerParams::spread`] is `None`.
const REDETECT_GRID: (usize, usize) = (8, 6);

/// Parameters of the tracker. [`Default`] gives the values of the paper (500 features) and of
/// OpenCV's `goodFeaturesToTrack` / `calcOpticalFlowPyrLK`, plus this tracker's failure tests.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct TrackerParams {
    /// Most features detected in the first frame (and alive at once with re-detection): 500, as in
    /// the paper.
    pub max_features: usize,
    /// Corners weaker than this fraction of the image's best corner are not candidates: 0.01.
    pub quality_level: f32,
    /// Least distance between two features, pixels: 7 (a third of the window; lets a small object
    /// hold many features while windows stay distinct).
    pub min_distance: f32,
    /// Side of the square over which the structure tensor is summed for detection: 3.
    pub block_size: usize,
    /// Sharing of features over the image: an 8x6 grid (cells of 80x80 px at 640x480).
    pub spread: Spread,
    /// Fraction of `max_features` the grid shares out equally among its cells; the rest goes to
    /// the strongest remaining corners anywhere: 0.5. All of it to the grid would spend the budget
    /// on the weak corners of plain regions (a poster board's dust) while a small textured object
    /// in one or two cells gets no more than any other cell.
    pub grid_share: f32,
    /// Side of the tracking window, pixels, odd: 21.
    pub window: usize,
    /// Coarsest pyramid level (0 = no pyramid): 3, i.e. 4 levels. Levels smaller than the window
    /// are not built.
    pub max_level: usize,
    /// Most Lucas–Kanade iterations per level: 30.
    pub max_iterations: u32,
    /// Iterations stop when the update is below this, pixels: 0.01.
    pub epsilon: f32,
    /// Least minimum eigenvalue of the window's spatial gradient matrix, normalised as OpenCV's
    /// `minEigThreshold` (eigenvalue of the sum of squared gradients in grey levels per pixel,
    /// divided by 1024 and by the window's area): 1e-4. Below it a feature is [`Status::LowTexture`].
    pub min_eig_threshold: f32,
    /// Most mean absolute residual per pixel after convergence, grey levels (0–255), after the
    /// illumination compensation: 20. Above it a feature is [`Status::Diverged`] (occlusion).
    pub max_residual: f32,
    /// Least normalised cross-correlation of the template and the tracked window after convergence,
    /// corrected for the frames' noise: 0.8. Below it a feature is [`Status::Diverged`] (occlusion,
    /// appearance change; a window partly covered by an occluder often still converges, a little
    /// off, with a lower correlation). The correction (Spearman's, for attenuation) divides the
    /// correlation by `sqrt(r_t r_i)`, `r = 1 - noise variance / window variance` for the
    /// template and the tracked window: a faint texture, whose contrast is only a few times the
    /// noise (`noise_sigma`), cannot correlate near 1 even when perfectly aligned, and is judged by
    /// what its texture, not its noise, does.
    pub min_correlation: f32,
    /// Least correlation of a feature's centre (`9 x 9` pixels, turned by the rotation the rigid
    /// refinement measured) with its appearance at detection, corrected for the frames' noise as
    /// `min_correlation`, once it has moved: `Some(0.7)`; `None` turns the test off (it is also
    /// off without `rotation_refinement`, which measures the turn). Below it the feature is
    /// [`Status::Diverged`] (unless [`TrackerParams::realign`] finds its detection patch again):
    /// something else now lies under its point, typically a moving outline that covered it a pixel
    /// per frame, which the frame-to-frame tests cannot see (see the
    /// `monitor` module; on the simulated scissors no point is then tracked while hidden,
    /// `docs/benchmarks.md`).
    pub min_appearance_correlation: Option<f32>,
    /// A feature failing the appearance test (`min_appearance_correlation`) is looked for by its
    /// detection patch within 1.5 px, and stays tracked where the patch matches again well: off.
    /// The window beside another surface drifts towards that surface's motion until the test
    /// fails while the point itself is in view (see the `monitor` module); on, such a feature is
    /// put back where its patch is. It keeps more points on their surface on the simulated pushes,
    /// but a patch can also match a look-alike of its texture within reach, and in the pipeline it
    /// split a link of the harsh-light pliers (seed 1) into two bodies, with dragged table
    /// features: `docs/benchmarks.md`, session 16.
    pub realign: bool,
    /// A feature failing the residual, correlation or forward–backward test gets a second chance
    /// with the pixels of its window that no longer follow it given no weight (the fingertip or
    /// the arm over part of the window while the point itself is in view), and is kept when most
    /// of the window and nearly all of its centre still match, those pixels correlate as
    /// `min_correlation` asks, and the same robust match back to the previous frame returns
    /// home; it is then followed by that match alone until a later one finds its whole window
    /// matching: on (see the `occlusion` module). On the simulated scissors it keeps 4 more of
    /// the 447 points seen in every frame within 1 px of their truth, with no more gross or
    /// hidden ones; in the pipeline the toy's chain task gains most (`docs/benchmarks.md`,
    /// session 17).
    pub occlusion_rescue: bool,
    /// A feature found away from where its motion predicted it (more than a pixel off) is lost
    /// unless its window matches the found place distinctly better than the window matches its
    /// own texture the same shift away in the previous frame (Lowe's ratio test, 0.8 on RMS
    /// residuals, and by more than the frames' noise): otherwise it has landed on a repeat of
    /// its texture, a knurl's period or further along a bar, and every later test agrees with
    /// it (see the `repeat` module): on. On the simulated pliers such features slid along a
    /// handle under the arm's shadow and made false bodies (`docs/results.md`, session 22). It
    /// also loses a feature on a bar that truly starts to move along the bar, which the
    /// pyramid's coarse levels had followed; the closed loop of `articulate`, which fits poses
    /// robustly and needs every feature of a pushed link, tracks without it.
    pub reject_repeats: bool,
    /// Standard deviation of the frames' pixel noise, grey levels, for the correlation's noise
    /// correction: `None` (the default) estimates it from the first frame (Immerkær's operator,
    /// median of its response; see the `noise` module); `Some(0.0)` turns the correction off.
    pub noise_sigma: Option<f32>,
    /// Forward–backward check: track back to the previous frame and drop the feature when the round
    /// trip misses its start by more than this many pixels: `Some(1.0)`; `None` turns it off.
    pub fb_threshold: Option<f32>,
    /// Start each feature where its last motion predicts it, on the finest pyramid level (kept
    /// within a pixel of the prediction), then on the two finest levels, and fall back to the full
    /// pyramid from no motion when those fail any test: on. Off, every
    /// feature starts at no motion on the full pyramid, as OpenCV's `calcOpticalFlowPyrLK` does
    /// without `OPTFLOW_USE_INITIAL_FLOW`.
    pub predict_motion: bool,
    /// Compensate gain and bias of the window's intensities in the residual (lighting drift): on.
    pub illumination: bool,
    /// After the translational estimate, refine each point with a rigid (rotation + translation)
    /// warp of its window at the finest level: on. Without it a point on a turning link slides
    /// towards its texture's centre every frame (see the `rigid` module); OpenCV has no such step.
    pub rotation_refinement: bool,
    /// Largest gain (and smallest, inverted) the compensation may apply: 2.
    pub max_gain: f32,
    /// A feature whose position comes closer than this to the image's edge (the outermost pixel
    /// centres) is [`Status::OutOfView`]; features are detected from one pixel further in, and no
    /// closer than the detector's support (`block_size / 2 + 1`, within which the response reads
    /// replicated border pixels). Pixels: 0.5, the tracker's own uncertainty there (the 60-frame
    /// p95 endpoint error of `scripts/compare_opencv.sh` is 0.4-0.5 px): a feature reported in
    /// view lies on the image, and one on the outermost pixel's inner half is kept (features are
    /// detected from 2 px of the edge on; a margin of 1 lost such points, one of 0 reported
    /// points up to 0.3 px beyond the edge as tracked: `docs/benchmarks.md`, session 16).
    pub border_margin: f32,
    /// Add new features (new ids) where features were lost, every `redetect_every` frames: off.
    pub redetect: bool,
    /// Frames between two re-detections: 10.
    pub redetect_every: u32,
    /// The focus pass of [`track_frames_focused`]: more features where the first pass saw
    /// motion. [`Tracker`] and [`track_frames`] ignore it.
    pub focus: FocusParams,
    /// Where features are detected (a rectangle, a mask of ignored pixels; see
    /// [`DetectionRegion`]): the whole image. Not part of the JSON provenance.
    #[serde(skip)]
    pub region: DetectionRegion,
}

impl Default for TrackerParams {
    fn default() -> Self {
        TrackerParams {
            max_features: 500,
            quality_level: 0.01,
            min_distance: 7.0,
            block_size: 3,
            spread: Spread::Grid { cols: 8, rows: 6 },
            grid_share: 0.5,
            window: 21,
            max_level: 3,
            max_iterations: 30,
            epsilon: 0.01,
            min_eig_threshold: 1e-4,
            max_residual: 20.0,
            min_correlation: 0.8,
            min_appearance_correlation: Some(0.7),
            realign: false,
            occlusion_rescue: true,
            reject_repeats: true,
            noise_sigma: None,
            fb_threshold: Some(1.0),
            predict_motion: true,
            illumination: true,
            rotation_refinement: true,
            max_gain: 2.0,
            border_margin: 0.5,
            redetect: false,
            redetect_every: 10,
            focus: FocusParams::default(),
            region: DetectionRegion::default(),
        }
    }
}

impl TrackerParams {
    /// Check every field; the message names the field and its allowed range.
    pub fn validate(&self) -> Result<(), TrackError> {
        let bad = |m: String| Err(TrackError::Params(m));
        let fin = |v: f32| v.is_finite();
        if self.max_features > 1_000_000 {
            return bad(format!(
                "max_features {} is above 1000000",
                self.max_features
            ));
        }
        if !(fin(self.grid_share) && (0.0..=1.0).contains(&self.grid_share)) {
            return bad(format!("grid_share {} is not in [0, 1]", self.grid_share));
        }
        if !(fin(self.quality_level) && (0.0..=1.0).contains(&self.quality_level)) {
            return bad(format!(
                "quality_level {} is not in [0, 1]",
                self.quality_level
            ));
        }
        if !(fin(self.min_distance) && self.min_distance >= 0.0 && self.min_distance <= 10_000.0) {
            return bad(format!(
                "min_distance {} is not in [0, 10000]",
                self.min_distance
            ));
        }
        if self.block_size % 2 == 0 || self.block_size > 31 {
            return bad(format!(
                "block_size {} is not odd and at most 31",
                self.block_size
            ));
        }
        if let Spread::Grid { cols, rows } = self.spread {
            if cols == 0 || rows == 0 || cols > 1000 || rows > 1000 {
                return bad(format!(
                    "spread grid {cols}x{rows} must have 1 to 1000 cells per side"
                ));
            }
        }
        if self.window % 2 == 0 || self.window < 3 || self.window > 127 {
            return bad(format!("window {} is not odd and in [3, 127]", self.window));
        }
        if self.max_level > 10 {
            return bad(format!("max_level {} is above 10", self.max_level));
        }
        if self.max_iterations == 0 || self.max_iterations > 10_000 {
            return bad(format!(
                "max_iterations {} is not in [1, 10000]",
                self.max_iterations
            ));
        }
        if !(fin(self.epsilon) && self.epsilon >= 0.0) {
            return bad(format!(
                "epsilon {} is not a non-negative number",
                self.epsilon
            ));
        }
        if !(fin(self.min_eig_threshold) && self.min_eig_threshold >= 0.0) {
            return bad(format!(
                "min_eig_threshold {} is not a non-negative number",
                self.min_eig_threshold
            ));
        }
        if self.max_residual.is_nan() || self.max_residual < 0.0 {
            return bad(format!(
                "max_residual {} is not a non-negative number",
                self.max_residual
            ));
        }
        if !(fin(self.min_correlation) && (-1.0..=1.0).contains(&self.min_correlation)) {
            return bad(format!(
                "min_correlation {} is not in [-1, 1]",
                self.min_correlation
            ));
        }
        if let Some(c) = self.min_appearance_correlation {
            if !(fin(c) && (-1.0..=1.0).contains(&c)) {
                return bad(format!("min_appearance_correlation {c} is not in [-1, 1]"));
            }
        }
        if let Some(s) = self.noise_sigma {
            if !(fin(s) && (0.0..=255.0).contains(&s)) {
                return bad(format!("noise_sigma {s} is not in [0, 255]"));
            }
        }
        if let Some(t) = self.fb_threshold {
            if !(fin(t) && t > 0.0) {
                return bad(format!("fb_threshold {t} is not a positive number"));
            }
        }
        if !(fin(self.max_gain) && (1.0..=100.0).contains(&self.max_gain)) {
            return bad(format!("max_gain {} is not in [1, 100]", self.max_gain));
        }
        if !(fin(self.border_margin) && self.border_margin >= 0.0) {
            return bad(format!(
                "border_margin {} is not a non-negative number",
                self.border_margin
            ));
        }
        if self.redetect_every == 0 {
            return bad("redetect_every must be at least 1".into());
        }
        self.region.validate()?;
        self.focus.validate()
    }

    /// The parameters as JSON text (for the tracks header's provenance).
    pub fn to_json(&self) -> String {
        serde_json::to_string(self).unwrap_or_default()
    }

    /// The least appearance correlation when monitoring applies (it needs the rigid refinement's
    /// turn).
    fn monitoring(&self) -> Option<f32> {
        self.min_appearance_correlation
            .filter(|_| self.rotation_refinement)
    }

    fn lk_config(&self) -> LkConfig {
        LkConfig {
            max_iterations: self.max_iterations,
            epsilon: self.epsilon,
            min_eig: self.min_eig_threshold,
            gain_bias: self.illumination,
            max_gain: self.max_gain,
            noise_var: 0.0,
            min_correlation: self.min_correlation,
        }
    }

    fn detect_config(&self) -> DetectConfig {
        DetectConfig {
            block_size: self.block_size,
            quality_level: self.quality_level,
            min_distance: self.min_distance,
            margin: self.border_margin,
            min_eig: self.min_eig_threshold,
        }
    }
}

/// A tracks-stream header for frames of `width x height` from `source`, with `params` as
/// provenance.
pub fn tracks_header(width: u32, height: u32, source: &str, params: &TrackerParams) -> TrackHeader {
    TrackHeader {
        width,
        height,
        source: source.to_string(),
        params_json: params.to_json(),
    }
}

/// Time spent per step, summed over frames.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct StepTimings {
    /// Reading and decoding frames (measured by [`track_frames`]).
    pub decode: Duration,
    /// Corner detection (first frame, re-detections).
    pub detect: Duration,
    /// Building the frame's finest pyramid level (the coarse levels are made when a feature first
    /// reads them, in `track`).
    pub pyramid: Duration,
    /// Lucas–Kanade and the failure tests (forward and backward), and the coarse pyramid levels
    /// they read.
    pub track: Duration,
    /// Writing the tracks stream (measured by [`track_frames`]).
    pub write: Duration,
}

impl StepTimings {
    /// Sum of all steps.
    pub fn total(&self) -> Duration {
        self.decode + self.detect + self.pyramid + self.track + self.write
    }
    fn add(&mut self, o: &StepTimings) {
        self.decode += o.decode;
        self.detect += o.detect;
        self.pyramid += o.pyramid;
        self.track += o.track;
        self.write += o.write;
    }
}

/// Features lost, by reason.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct LostCounts {
    /// Left the image.
    pub out_of_view: u32,
    /// Residual too large or correlation too low.
    pub diverged: u32,
    /// Failed the forward–backward check.
    pub forward_backward: u32,
    /// Window lost its texture.
    pub low_texture: u32,
}

impl LostCounts {
    /// All lost features.
    pub fn total(&self) -> u32 {
        self.out_of_view + self.diverged + self.forward_backward + self.low_texture
    }
    fn count(&mut self, s: Status) {
        match s {
            Status::Tracked => {}
            Status::OutOfView => self.out_of_view += 1,
            Status::Diverged => self.diverged += 1,
            Status::ForwardBackward => self.forward_backward += 1,
            Status::LowTexture => self.low_texture += 1,
        }
    }
}

/// What happened in one frame, for progress reports.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FrameStats {
    /// Frame index.
    pub frame: u32,
    /// Features tracked in this frame (including new ones).
    pub alive: u32,
    /// Features that ended in this frame.
    pub ended: u32,
    /// Features detected in this frame.
    pub detected: u32,
    /// Time spent on this frame.
    pub timings: StepTimings,
}

/// The outcome of a whole run.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TrackSummary {
    /// Frame width.
    pub width: u32,
    /// Frame height.
    pub height: u32,
    /// Frames tracked.
    pub frames: u32,
    /// Features detected (first frame and re-detections).
    pub features_detected: u32,
    /// Features still tracked in the last frame.
    pub kept_to_end: u32,
    /// Features lost, by reason.
    pub lost: LostCounts,
    /// Times a feature failing the appearance test was found again by its detection patch and
    /// kept ([`TrackerParams::realign`]), summed over the frames.
    #[serde(default)]
    pub realigned: u32,
    /// Times a feature was tracked by the occlusion rescue's robust match (its window partly
    /// covered, [`TrackerParams::occlusion_rescue`]), summed over the frames.
    #[serde(default)]
    pub rescued: u32,
    /// Time per step, summed.
    pub timings: StepTimings,
}

impl TrackSummary {
    /// A few lines for a `--stats` report.
    pub fn report(&self) -> String {
        let ms = |d: Duration| d.as_secs_f64() * 1e3;
        let per = |d: Duration| ms(d) / self.frames.max(1) as f64;
        let t = &self.timings;
        format!(
            "frames: {} ({}x{})\nfeatures: {} detected, {} kept to the end, {} lost \
             (out of view {}, diverged {}, forward-backward {}, low texture {}); {} realigned by \
             their detection patch; {} tracked with their window partly covered\n\
             time per frame (ms): decode {:.2}, detect {:.2}, pyramid {:.2}, track {:.2}, write {:.2}, total {:.2}\n",
            self.frames,
            self.width,
            self.height,
            self.features_detected,
            self.kept_to_end,
            self.lost.total(),
            self.lost.out_of_view,
            self.lost.diverged,
            self.lost.forward_backward,
            self.lost.low_texture,
            self.realigned,
            self.rescued,
            per(t.decode),
            per(t.detect),
            per(t.pyramid),
            per(t.track),
            per(t.write),
            per(t.total()),
        )
    }
}

/// The tracker: holds the previous frame's pyramid and the features alive.
///
/// ```
/// # use articulate_track::*;
/// let img = synth::BlobTexture::new(1, 0.0, 0.0, 64.0, 64.0, 30.0, 60.0).render(64, 64, |x, y| (x, y));
/// let mut t = Tracker::new(TrackerParams::default(), &img).unwrap();
/// assert_eq!(t.record().frame, 0);
/// assert_eq!(t.step(&img).unwrap().frame, 1);
/// ```
pub struct Tracker {
    params: TrackerParams,
    lk: LkConfig,
    det: DetectConfig,
    width: u32,
    height: u32,
    levels: usize,
    pad: usize,
    prev: Pyramid,
    next: Pyramid,
    ids: Vec<u32>,
    pos: Vec<[f32; 2]>,
    /// Each alive feature's motion over its last step (pixels; zero for a feature not yet
    /// tracked, and filled with zeros for features added since the last step): the prediction
    /// [`track_feature`] starts from.
    motion: Vec<[f32; 2]>,
    /// Each alive feature's appearance at detection (`None` at the image's edge, or when
    /// monitoring is off: not monitored).
    refs: Vec<Option<monitor::Reference>>,
    /// Each alive feature's window is partly covered: it was last tracked by the robust match of
    /// the occlusion rescue, and is tracked by it until its whole window matches again (filled
    /// with `false` for features added since the last step).
    compromised: Vec<bool>,
    results: Vec<(Status, [f32; 2])>,
    sorted: Vec<(Status, [f32; 2], f32, Matched)>,
    order: Vec<u32>,
    next_id: u32,
    record: FrameRecord,
    scratch: Scratch,
    /// Scratches of the worker threads (index: rayon's thread index).
    pool: Vec<std::sync::Mutex<Scratch>>,
    detector: Detector,
    grid: (usize, usize),
    cell_target: Vec<u32>,
    lost: LostCounts,
    /// Realignments so far ([`TrackSummary::realigned`]).
    realigned: u32,
    /// Features tracked by the occlusion rescue so far ([`TrackSummary::rescued`]).
    rescued: u32,
    timings: StepTimings,
    last: FrameStats,
}

impl std::fmt::Debug for Tracker {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Tracker")
            .field("frame", &self.record.frame)
            .field("size", &(self.width, self.height))
            .field("alive", &self.ids.len())
            .field("next_id", &self.next_id)
            .finish()
    }
}

/// Per-thread buffers of the tracking loop.
struct Scratch {
    window: Window,
    joint: Vec<f32>,
    rigid: rigid::RigidScratch,
    robust: occlusion::RobustScratch,
    /// The two windows of the repeat test.
    repeat: (Vec<f32>, Vec<f32>),
}

impl Scratch {
    fn new(win: usize) -> Self {
        Scratch {
            window: Window::new(win),
            rigid: rigid::RigidScratch::default(),
            robust: occlusion::RobustScratch::default(),
            repeat: Default::default(),
            joint: Vec::new(),
        }
    }
}

/// Motion (pixels of a level) the backward pass of the forward–backward check is trusted to recover
/// on one level from a start at no motion: each further level doubles it. (1 px until session 15:
/// a feature that moved 1-2 px then read the second level too, which made that level of both
/// frames' pyramids in nearly every frame; with 2 px the forward–backward outcome of every point
/// of both sequences of `scripts/compare_opencv.py` is the same, and so are their tracks.)
const FB_LEVEL_REACH_PX: f32 = 2.0;

/// The backward pass's finest level stops when its update is below this fraction of the
/// forward–backward threshold (or the tracker's epsilon if larger): its result is only compared
/// with the threshold, and Gauss–Newton's next steps would move it by a small part of that.
const FB_EPSILON_FRACTION: f32 = 0.1;

/// Pyramid levels the backward pass needs for a forward motion of `moved` pixels: the finest level
/// and as many coarser ones as reach `moved` within [`FB_LEVEL_REACH_PX`] on the coarsest.
fn fb_levels(moved: f32) -> usize {
    let mut levels = 1;
    let mut reach = FB_LEVEL_REACH_PX;
    // NaN and huge motions: every level.
    while (moved.is_nan() || moved > reach) && levels < 16 {
        levels += 1;
        reach *= 2.0;
    }
    levels
}

/// Pyramid levels of the second attempt at a feature the full pyramid lost (see [`track_feature`]),
/// and of the second attempt from the predicted position.
const RETRY_LEVELS: usize = 2;

/// The first attempt from the predicted position, on the finest level alone, stands only when it
/// lands within this many pixels of the prediction: what one level recovers from a start that
/// close (the window's gradients reach about a pixel), and so no evidence of a change of motion
/// the finest level could have followed to a wrong place.
const PREDICTED_FINE_REACH_PX: f32 = 1.0;

/// Track one feature from `prev` to `next`; the status and the new position (the old one when lost).
///
/// The first attempt starts where the feature's last motion (`motion`, pixels per frame; zero for a
/// feature not yet tracked) predicts it, on the finest level alone, and stands when it passes every
/// test of the full attempt and lands within [`PREDICTED_FINE_REACH_PX`] of the prediction: a point
/// moving as it did, or still, is found there with a quarter of the full pyramid's templates and
/// iterations. Otherwise the second attempt starts there on the finest [`RETRY_LEVELS`] levels,
/// and when that fails a test too the feature is tracked as if it had no prediction: the full
/// pyramid from no motion, the result of which stands (a change of motion larger than the two
/// levels reach, a feature that is really lost). The forward–backward check starts from no motion
/// (from the prediction reversed only when the prediction is beyond what the pyramid reaches from
/// no motion), so a prediction does not make the check agree with itself. (The finest level alone
/// took 8-14 % off the photograph of `scripts/compare_opencv.py`; on the toy's chain task in
/// closed loop, 90 seeds, it was even with the two levels alone: 49 against 50 trials with every
/// joint within 2°, 212 of 255 against 211 of 252 joints, with changes scattered over the seeds
/// both ways: `docs/benchmarks.md`, sessions 13-15.)
///
/// A feature whose window no longer matches after the full pyramid (residual or correlation test:
/// `Diverged`) is tried once more on the finest [`RETRY_LEVELS`] levels alone from no motion. At the
/// coarse levels the window spans many times its size, and a strong edge moving nearby -- the
/// manipulator's dark fingertip arriving beside a still link -- can drag the coarse estimate away
/// from a point that barely moved, which the finer levels then cannot recover; the short pyramid
/// starts at the point and sees only its own neighbourhood. The second attempt faces the same
/// residual, correlation and forward–backward tests. A forward–backward failure is not retried:
/// there the two directions disagree about a window that did match, which a shorter pyramid does
/// not resolve (retrying those too kept more points but made more gross and hidden ones:
/// `docs/benchmarks.md`).
///
/// A result more than [`PREDICTED_FINE_REACH_PX`] from the prediction whose window matches no
/// better than the feature's texture matches itself that shift away (a knurl's period, further
/// along a bar: [`TrackerParams::reject_repeats`], the `repeat` module) is `Diverged`: the image
/// cannot tell that motion from the predicted one.
#[allow(clippy::too_many_arguments)]
fn track_feature_lk(
    prev: &Pyramid,
    next: &Pyramid,
    p: [f32; 2],
    motion: [f32; 2],
    params: &TrackerParams,
    cfg: &LkConfig,
    size: (f32, f32),
    scratch: &mut Scratch,
) -> (Status, [f32; 2], f32) {
    let result = track_feature_attempts(prev, next, p, motion, params, cfg, size, scratch);
    if !(params.reject_repeats && result.0 == Status::Tracked) {
        return result;
    }
    let expected = expected_position(p, motion, params);
    let shift = [result.1[0] - expected[0], result.1[1] - expected[1]];
    if shift[0].hypot(shift[1]) > PREDICTED_FINE_REACH_PX
        && repeat::repeats(
            prev.level(0),
            next.level(0),
            p,
            result.1,
            shift,
            params.window,
            cfg.noise_var,
            &mut scratch.repeat,
        )
    {
        return (Status::Diverged, p, 0.0);
    }
    result
}

/// Where a feature at `p` whose last motion was `motion` is expected in the next frame: there
/// with [`TrackerParams::predict_motion`], else where it was.
fn expected_position(p: [f32; 2], motion: [f32; 2], params: &TrackerParams) -> [f32; 2] {
    if params.predict_motion {
        [p[0] + motion[0], p[1] + motion[1]]
    } else {
        p
    }
}

/// The attempts of [`track_feature_lk`], before its repeat test.
#[allow(clippy::too_many_arguments)]
fn track_feature_attempts(
    prev: &Pyramid,
    next: &Pyramid,
    p: [f32; 2],
    motion: [f32; 2],
    params: &TrackerParams,
    cfg: &LkConfig,
    size: (f32, f32),
    scratch: &mut Scratch,
) -> (Status, [f32; 2], f32) {
    let short = prev.n.min(next.n) > RETRY_LEVELS;
    let still = motion == [0.0, 0.0];
    if short && params.predict_motion {
        let start = [p[0] + motion[0], p[1] + motion[1]];
        let fine = track_feature_on(prev, next, p, start, params, cfg, size, scratch, 1);
        if fine.0 == Status::Tracked
            && (fine.1[0] - start[0]).hypot(fine.1[1] - start[1]) <= PREDICTED_FINE_REACH_PX
        {
            return fine;
        }
        let predicted = track_feature_on(
            prev,
            next,
            p,
            start,
            params,
            cfg,
            size,
            scratch,
            RETRY_LEVELS,
        );
        if predicted.0 == Status::Tracked {
            return predicted;
        }
    }
    let first = track_feature_on(prev, next, p, p, params, cfg, size, scratch, usize::MAX);
    // Without a prediction the first attempt was already the short pyramid from no motion.
    if !matches!(first.0, Status::Diverged) || !short || (still && params.predict_motion) {
        return first;
    }
    match track_feature_on(prev, next, p, p, params, cfg, size, scratch, RETRY_LEVELS) {
        retry @ (Status::Tracked, _, _) => retry,
        _ => first,
    }
}

/// How a feature's window was matched in a step.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Matched {
    /// By Lucas–Kanade and the frame tests ([`track_feature_lk`]).
    Lk,
    /// By the occlusion rescue's robust match; `covered`: part of the window still does not
    /// match (the feature stays compromised).
    Robust { covered: bool },
}

/// Track one feature `(position, last motion, window compromised)` from `prev` to `next`: by
/// [`track_feature_lk`], or, for a feature whose window is partly covered (it failed the frame
/// tests and the occlusion rescue kept it), by the rescue's robust match until its whole window
/// matches again. The status, the new position (the old one when lost), the turn the rigid
/// refinement measured, and how the window was matched.
fn track_feature(
    prev: &Pyramid,
    next: &Pyramid,
    (p, motion, compromised): ([f32; 2], [f32; 2], bool),
    params: &TrackerParams,
    cfg: &LkConfig,
    size: (f32, f32),
    scratch: &mut Scratch,
) -> (Status, [f32; 2], f32, Matched) {
    let rescuing = params.occlusion_rescue;
    let result = if compromised && rescuing {
        // The window is still partly covered: the frame-to-frame estimate would follow whatever
        // covers it, which the frame tests, seeing it match, would not object to.
        (Status::Diverged, p, 0.0)
    } else {
        track_feature_lk(prev, next, p, motion, params, cfg, size, scratch)
    };
    if !(rescuing && matches!(result.0, Status::Diverged | Status::ForwardBackward)) {
        return (result.0, result.1, result.2, Matched::Lk);
    }
    let start = expected_position(p, motion, params);
    match rescue(prev, next, p, start, params, cfg, size, scratch) {
        // A feature the rescue kept is compromised: something is entering its window. It is
        // released once a later robust match finds the whole window matching.
        Some((q, clean)) => (
            Status::Tracked,
            q,
            0.0,
            Matched::Robust {
                covered: !(compromised && clean),
            },
        ),
        None => (result.0, result.1, result.2, Matched::Lk),
    }
}

/// The occlusion rescue of a feature the frame tests lost ([`TrackerParams::occlusion_rescue`]):
/// its new position when the robust match from `start` and back passes (see the `occlusion`
/// module), and whether the whole window matched (the feature is no longer compromised).
#[allow(clippy::too_many_arguments)]
fn rescue(
    prev: &Pyramid,
    next: &Pyramid,
    p: [f32; 2],
    start: [f32; 2],
    params: &TrackerParams,
    cfg: &LkConfig,
    size: (f32, f32),
    scratch: &mut Scratch,
) -> Option<([f32; 2], bool)> {
    let rc = occlusion::RobustConfig {
        win: params.window,
        epsilon: cfg.epsilon,
        noise_var: cfg.noise_var,
    };
    let (a, b) = (prev.level(0), next.level(0));
    let fit = occlusion::robust_match(a, b, p, start, &rc, &mut scratch.robust)?;
    let q = fit.pos;
    if !(fit.passes(params.min_correlation) && within_margin(q, size, params.border_margin)) {
        return None;
    }
    if let Some(thr) = params.fb_threshold {
        let back = occlusion::robust_match(b, a, q, p, &rc, &mut scratch.robust)?;
        if (back.pos[0] - p[0]).hypot(back.pos[1] - p[1]) > thr {
            return None;
        }
    }
    Some((q, fit.is_clean()))
}

/// Whether `q` lies at least `margin` pixels inside the outermost pixel centres of a `size`
/// image ([`TrackerParams::border_margin`]).
fn within_margin(q: [f32; 2], (wd, ht): (f32, f32), margin: f32) -> bool {
    q[0] >= margin && q[0] <= wd - 1.0 - margin && q[1] >= margin && q[1] <= ht - 1.0 - margin
}

/// [`track_feature`] from `start` (level-0 coordinates in `next`) on at most `max_levels` pyramid
/// levels; also the turn the rigid refinement measured (0 without it).
#[allow(clippy::too_many_arguments)]
fn track_feature_on(
    prev: &Pyramid,
    next: &Pyramid,
    p: [f32; 2],
    start: [f32; 2],
    params: &TrackerParams,
    cfg: &LkConfig,
    size: (f32, f32),
    scratch: &mut Scratch,
    max_levels: usize,
) -> (Status, [f32; 2], f32) {
    let (w, joint) = (&mut scratch.window, &mut scratch.joint);
    let mut turn = 0.0f32;
    let pos = match lk::track_point(
        prev,
        next,
        p,
        start,
        cfg,
        w,
        joint,
        true,
        max_levels,
        cfg.epsilon,
    ) {
        Lk::Outside => return (Status::OutOfView, p, 0.0),
        Lk::LowTexture => return (Status::LowTexture, p, 0.0),
        Lk::NonFinite => return (Status::Diverged, p, 0.0),
        Lk::Found { pos, residual, ncc } => {
            if !within_margin(pos, size, params.border_margin) {
                return (Status::OutOfView, p, 0.0);
            }
            // A window cut by the image edge compares the template with replicated border pixels:
            // a failure there means the window left the image.
            let cut = !within_margin(pos, size, (params.window / 2) as f32);
            let fail = |s: Status| if cut { Status::OutOfView } else { s };
            if !(residual <= params.max_residual && ncc >= params.min_correlation) {
                return (fail(Status::Diverged), p, 0.0);
            }
            // A point that did not move did not turn either (only a pivot stays put on a turning
            // surface, and there the turn moves nothing): skip the refinement for it, which is
            // most of a scene's background.
            let moved = (pos[0] - p[0]).hypot(pos[1] - p[1]);
            if params.rotation_refinement && moved >= rigid::STILL_PX {
                match rigid::refine(prev.level(0), next.level(0), p, pos, w, &mut scratch.rigid) {
                    Some((q, theta)) => {
                        turn = theta;
                        q
                    }
                    None => pos,
                }
            } else {
                pos
            }
        }
    };
    if let Some(thr) = params.fb_threshold {
        // The backward pass starts from no motion, and needs only the levels that reach the
        // motion the forward pass found (a still feature: the finest level alone).
        let levels = fb_levels((pos[0] - p[0]).hypot(pos[1] - p[1]));
        let home = |r: &Lk| {
            matches!(r, Lk::Found { pos: back, .. }
                if (back[0] - p[0]).powi(2) + (back[1] - p[1]).powi(2) <= thr * thr)
        };
        // It has only to tell whether it lands within the threshold of home: its finest level
        // stops at a fraction of it.
        let eps = cfg.epsilon.max(thr * FB_EPSILON_FRACTION);
        let mut back = lk::track_point(next, prev, pos, pos, cfg, w, joint, false, levels, eps);
        let predicted = [start[0] - p[0], start[1] - p[1]];
        // What the backward pass reaches from no motion on every level.
        let reach = FB_LEVEL_REACH_PX * (1u32 << (prev.n.min(next.n).max(1) - 1)) as f32;
        if !home(&back)
            && !matches!(back, Lk::LowTexture)
            && predicted[0].hypot(predicted[1]) > reach
        {
            // A forward pass that started from a prediction beyond that reach gets a backward
            // pass from the prediction reversed, on as many levels: such a motion (a link turned
            // while hidden, followed from where it was expected) is then checked as a small one
            // is. (Below the reach the backward pass from no motion stands alone: a second
            // chance there made more gross errors on the simulated push.)
            let reverse = [pos[0] - predicted[0], pos[1] - predicted[1]];
            back = lk::track_point(
                next, prev, pos, reverse, cfg, w, joint, false, max_levels, eps,
            );
        }
        match back {
            ref r if home(r) => {}
            // The window has no texture left in the new frame.
            Lk::LowTexture => return (Status::LowTexture, p, 0.0),
            _ => {
                let cut = !within_margin(pos, size, (params.window / 2) as f32);
                return (
                    if cut {
                        Status::OutOfView
                    } else {
                        Status::ForwardBackward
                    },
                    p,
                    0.0,
                );
            }
        }
    }
    (Status::Tracked, pos, turn)
}

impl Tracker {
    /// Detect features in the first frame. Fails on invalid parameters or an image smaller than
    /// 3x3 (or than twice the border margin).
    pub fn new(params: TrackerParams, first_frame: &GrayImage) -> Result<Tracker, TrackError> {
        Tracker::start(params, first_frame, true)
    }

    /// [`Tracker::new`], detecting features or not (`Tracker::with_points` places its own).
    fn start(
        params: TrackerParams,
        first_frame: &GrayImage,
        detect: bool,
    ) -> Result<Tracker, TrackError> {
        params.validate()?;
        check_first_frame(&params, first_frame)?;
        let (width, height) = (first_frame.width(), first_frame.height());
        let levels = pyramid::level_count(
            width as usize,
            height as usize,
            params.max_level,
            params.window,
        );
        let pad = frame_pad(&params);
        let grid = match params.spread {
            Spread::Grid { cols, rows } => (cols as usize, rows as usize),
            Spread::None => REDETECT_GRID,
        };
        let mut t = Tracker {
            lk: params.lk_config(),
            det: params.detect_config(),
            scratch: Scratch::new(params.window),
            pool: Vec::new(),
            params,
            width,
            height,
            levels,
            pad,
            prev: Pyramid::default(),
            next: Pyramid::default(),
            ids: Vec::new(),
            pos: Vec::new(),
            motion: Vec::new(),
            refs: Vec::new(),
            compromised: Vec::new(),
            results: Vec::new(),
            sorted: Vec::new(),
            order: Vec::new(),
            next_id: 0,
            record: FrameRecord {
                frame: 0,
                points: Vec::new(),
            },
            detector: Detector::default(),
            grid,
            cell_target: vec![0; grid.0 * grid.1],
            lost: LostCounts::default(),
            realigned: 0,
            rescued: 0,
            timings: StepTimings::default(),
            last: FrameStats {
                frame: 0,
                alive: 0,
                ended: 0,
                detected: 0,
                timings: StepTimings::default(),
            },
        };
        let t0 = Instant::now();
        let sigma = t
            .params
            .noise_sigma
            .unwrap_or_else(|| noise::estimate_sigma(first_frame));
        t.lk.noise_var = sigma * sigma;
        t.prev.build(first_frame, levels, pad);
        let t1 = Instant::now();
        let found = if detect {
            initial_detection(
                &t.params,
                &t.det,
                t.prev.level(0),
                &mut t.detector,
                &mut t.scratch.window,
            )
        } else {
            Vec::new()
        };
        for p in found {
            let c = cell_of(p[0], p[1], width as usize, height as usize, grid.0, grid.1);
            t.cell_target[c] += 1;
            t.record
                .points
                .push(TrackPoint::tracked(t.next_id, p[0], p[1]));
            t.ids.push(t.next_id);
            t.pos.push(p);
            t.refs.push(t.reference(t.prev.level(0), p));
            t.next_id += 1;
        }
        let t2 = Instant::now();
        t.last.timings.pyramid = t1 - t0;
        t.last.timings.detect = t2 - t1;
        t.last.alive = t.ids.len() as u32;
        t.last.detected = t.ids.len() as u32;
        t.timings.add(&t.last.timings);
        Ok(t)
    }

    /// Track the features into the next frame; returns that frame's record (alive features
    /// [`Status::Tracked`] at their new positions, features lost in this frame with their reason at
    /// their last tracked position, then any re-detected features).
    pub fn step(&mut self, frame: &GrayImage) -> Result<&FrameRecord, TrackError> {
        let index = self.record.frame + 1;
        if (frame.width(), frame.height()) != (self.width, self.height) {
            return Err(TrackError::FrameSize {
                file: format!("frame {index}"),
                width: frame.width(),
                height: frame.height(),
                expected_width: self.width,
                expected_height: self.height,
            });
        }
        let mut timings = StepTimings::default();
        let t0 = Instant::now();
        self.next.build(frame, self.levels, self.pad);
        let t1 = Instant::now();
        timings.pyramid = t1 - t0;

        // Work in bands of rows, left to right, so that neighbouring windows (which overlap) are
        // tracked one after the other while their pixels are in cache. Results do not depend on it.
        self.order.clear();
        self.order.extend(0..self.pos.len() as u32);
        self.motion.resize(self.pos.len(), [0.0; 2]);
        self.compromised.resize(self.pos.len(), false);
        let (pos, motion, compromised) = (&self.pos, &self.motion, &self.compromised);
        let key = |i: &u32| {
            let p = pos[*i as usize];
            ((p[1].max(0.0) as u32) / 16, p[0].max(0.0) as u32, *i)
        };
        self.order.sort_unstable_by_key(key);
        let (prev, next) = (&self.prev, &self.next);
        let (params, cfg) = (&self.params, &self.lk);
        let size = (self.width as f32, self.height as f32);
        let threads = rayon::current_num_threads();
        if threads > 1 && self.pos.len() >= 64 {
            // One scratch per worker thread, kept from frame to frame (no allocation per frame);
            // a feature's result does not depend on which scratch it used.
            let win = params.window;
            if self.pool.len() < threads {
                self.pool
                    .resize_with(threads, || std::sync::Mutex::new(Scratch::new(win)));
            }
            let pool = &self.pool;
            self.order
                .par_iter()
                .with_min_len(16)
                .map(|&i| {
                    let slot = rayon::current_thread_index().unwrap_or(0) % pool.len();
                    let mut w = pool[slot].lock().unwrap_or_else(|e| e.into_inner());
                    let i = i as usize;
                    let feature = (pos[i], motion[i], compromised[i]);
                    track_feature(prev, next, feature, params, cfg, size, &mut w)
                })
                .collect_into_vec(&mut self.sorted);
        } else {
            self.sorted.clear();
            for &i in &self.order {
                let i = i as usize;
                self.sorted.push(track_feature(
                    prev,
                    next,
                    (pos[i], motion[i], compromised[i]),
                    params,
                    cfg,
                    size,
                    &mut self.scratch,
                ));
            }
        }
        self.results.clear();
        self.results
            .resize(self.pos.len(), (Status::Tracked, [0.0; 2]));
        for (&i, &(status, pos, turn, matched)) in self.order.iter().zip(&self.sorted) {
            self.results[i as usize] = (status, pos);
            self.compromised[i as usize] = matched == Matched::Robust { covered: true };
            // (The robust match reports only features it kept.)
            if matched != Matched::Lk {
                self.rescued += 1;
            }
            if let Some(r) = &mut self.refs[i as usize] {
                r.turn += turn;
            }
        }
        let t2 = Instant::now();
        timings.track = t2 - t1;

        // A feature that entered an ignored pixel of the region's mask is lost.
        self.params.region.mark_masked(&mut self.results);

        // A feature whose centre no longer looks as at its detection is lost (`monitor`), unless
        // (`realign`) its reference patch is found again near it: then the frame-to-frame
        // estimate had drifted (the window straddled another surface) and the feature is where its
        // patch is.
        if let Some(min) = self.params.monitoring() {
            let level = self.next.level(0);
            let noise_var = self.lk.noise_var;
            for (res, r) in self.results.iter_mut().zip(&self.refs) {
                let (Status::Tracked, Some(r)) = (res.0, r) else {
                    continue;
                };
                if monitor::appearance(level, res.1, r, noise_var).is_some_and(|c| c < min) {
                    // (Realigning features that still pass, below a correlation of 0.8 or 0.9,
                    // made more gross errors on the simulated push: `docs/benchmarks.md`.)
                    let found = if self.params.realign {
                        let accept = min.max(monitor::REALIGN_MIN_CORRELATION);
                        monitor::realign(level, res.1, r, noise_var, accept, self.params.max_gain)
                    } else {
                        None
                    };
                    match found {
                        Some(q) => {
                            res.1 = q;
                            self.realigned += 1;
                        }
                        None => res.0 = Status::Diverged,
                    }
                }
            }
        }

        // Record and compact the alive lists.
        self.record.frame = index;
        self.record.points.clear();
        let mut keep = 0;
        let mut ended = 0;
        for i in 0..self.ids.len() {
            let (status, pos) = self.results[i];
            let id = self.ids[i];
            if status == Status::Tracked {
                self.record
                    .points
                    .push(TrackPoint::tracked(id, pos[0], pos[1]));
                self.ids[keep] = id;
                let old = self.pos[i];
                self.motion[keep] = [pos[0] - old[0], pos[1] - old[1]];
                self.pos[keep] = pos;
                self.compromised[keep] = self.compromised[i];
                self.refs.swap(keep, i);
                keep += 1;
            } else {
                let last = self.pos[i];
                self.record.points.push(TrackPoint {
                    id,
                    x: last[0],
                    y: last[1],
                    status,
                });
                self.lost.count(status);
                ended += 1;
            }
        }
        self.ids.truncate(keep);
        self.pos.truncate(keep);
        self.motion.truncate(keep);
        self.refs.truncate(keep);
        self.compromised.truncate(keep);

        let mut detected = 0;
        if self.params.redetect && index % self.params.redetect_every == 0 {
            let t3 = Instant::now();
            detected = self.redetect();
            timings.detect = t3.elapsed();
        }
        std::mem::swap(&mut self.prev, &mut self.next);
        self.last = FrameStats {
            frame: index,
            alive: self.ids.len() as u32,
            ended,
            detected,
            timings,
        };
        self.timings.add(&timings);
        Ok(&self.record)
    }

    /// Refill the grid cells that hold fewer features than they had at the first detection.
    fn redetect(&mut self) -> u32 {
        let (w, h) = (self.width as usize, self.height as usize);
        let (cols, rows) = self.grid;
        let budget = self.params.max_features.saturating_sub(self.ids.len());
        if budget == 0 {
            return 0;
        }
        let mut quota = self.cell_target.clone();
        for p in &self.pos {
            let c = cell_of(p[0], p[1], w, h, cols, rows);
            quota[c] = quota[c].saturating_sub(1);
        }
        if quota.iter().all(|&q| q == 0) {
            return 0;
        }
        let found = self.detector.detect(
            self.next.level(0),
            &self.det,
            &self.params.region,
            &self.pos,
            Quota {
                cols,
                rows,
                per_cell: &mut quota,
                global_fill: false,
                max_new: budget,
            },
            &mut self.scratch.window,
        );
        let n = found.len() as u32;
        for p in found {
            self.record
                .points
                .push(TrackPoint::tracked(self.next_id, p[0], p[1]));
            self.ids.push(self.next_id);
            self.pos.push(p);
            self.refs.push(self.reference(self.next.level(0), p));
            self.next_id += 1;
        }
        n
    }

    /// The appearance reference of a feature found at `p` in `level`, when monitoring is on.
    fn reference(&self, level: &pyramid::Level, p: [f32; 2]) -> Option<monitor::Reference> {
        self.params
            .monitoring()
            .and_then(|_| monitor::reference(level, p))
    }

    /// The record of the last frame (frame 0 right after [`Tracker::new`]).
    pub fn record(&self) -> &FrameRecord {
        &self.record
    }
    /// The parameters.
    pub fn params(&self) -> &TrackerParams {
        &self.params
    }
    /// Frame size.
    pub fn dimensions(&self) -> (u32, u32) {
        (self.width, self.height)
    }
    /// Pyramid levels in use.
    pub fn levels(&self) -> usize {
        self.levels
    }
    /// Features alive: ids and positions in the last frame.
    pub fn alive(&self) -> impl Iterator<Item = (u32, [f32; 2])> + '_ {
        self.ids.iter().copied().zip(self.pos.iter().copied())
    }
    /// What happened in the last frame.
    pub fn last_stats(&self) -> &FrameStats {
        &self.last
    }
    /// Summary so far (timings of decode and write are left to the caller).
    pub fn summary(&self) -> TrackSummary {
        TrackSummary {
            width: self.width,
            height: self.height,
            frames: self.record.frame + 1,
            features_detected: self.next_id,
            kept_to_end: self.ids.len() as u32,
            lost: self.lost,
            realigned: self.realigned,
            rescued: self.rescued,
            timings: self.timings,
        }
    }
}

/// Track a whole sequence: detect in the first frame, track through the others, and write every
/// frame's record to `writer` as soon as it is known (the caller creates the writer, e.g. with
/// [`tracks_header`], and finishes it). `stats`, when given, is called after every frame.
///
/// Memory does not depend on the number of frames. Per-feature work runs on rayon's current thread
/// pool; results are the same for any number of threads.
pub fn track_frames<I, W>(
    source: I,
    params: &TrackerParams,
    writer: &mut TrackStreamWriter<W>,
    mut stats: Option<&mut dyn FnMut(&FrameStats)>,
) -> Result<TrackSummary, TrackError>
where
    I: IntoIterator<Item = Result<GrayImage, TrackError>>,
    W: Write,
{
    let mut frames = source.into_iter();
    let (first, decode) = read_first(&mut frames, "the frame source")?;
    let mut tracker = Tracker::new(params.clone(), &first)?;
    drop(first);
    let pass = run_pass(
        &mut tracker,
        decode,
        frames,
        0,
        writer,
        &mut stats,
        &mut |_| {},
    )?;
    let mut summary = tracker.summary();
    summary.timings.decode = pass.decode;
    summary.timings.write = pass.write;
    Ok(summary)
}

/// The first frame of a source and the time it took to read; `name` says which source in the
/// error when there is none.
pub(crate) fn read_first<I>(frames: &mut I, name: &str) -> Result<(GrayImage, Duration), TrackError>
where
    I: Iterator<Item = Result<GrayImage, TrackError>>,
{
    let t = Instant::now();
    let first = frames.next().ok_or_else(|| TrackError::NoFrames {
        name: name.to_string(),
    })??;
    Ok((first, t.elapsed()))
}

/// What one pass over the frames took.
pub(crate) struct Pass {
    /// Frames written, the first included.
    pub frames: usize,
    /// Reading and decoding, the first frame included.
    pub decode: Duration,
    /// Writing the records.
    pub write: Duration,
}

/// One pass over a frame source: `tracker` has started on its first frame (read in
/// `first_decode`); track every following frame of `frames`, and for every frame (the first
/// included) show the record to `observe`, write it with its ids shifted by `id_offset`, and
/// report it to `stats`.
pub(crate) fn run_pass<I, W>(
    tracker: &mut Tracker,
    first_decode: Duration,
    frames: I,
    id_offset: u32,
    writer: &mut TrackStreamWriter<W>,
    stats: &mut Option<&mut dyn FnMut(&FrameStats)>,
    observe: &mut dyn FnMut(&FrameRecord),
) -> Result<Pass, TrackError>
where
    I: Iterator<Item = Result<GrayImage, TrackError>>,
    W: Write,
{
    let mut pass = Pass {
        frames: 0,
        decode: Duration::ZERO,
        write: Duration::ZERO,
    };
    let mut shifted = FrameRecord {
        frame: 0,
        points: Vec::new(),
    };
    let mut emit = |tracker: &Tracker, decode: Duration, pass: &mut Pass| {
        let record = tracker.record();
        observe(record);
        let t = Instant::now();
        if id_offset == 0 {
            writer.frame(record)?;
        } else {
            shifted.frame = record.frame;
            shifted.points.clear();
            shifted
                .points
                .extend(record.points.iter().map(|p| TrackPoint {
                    id: p.id + id_offset,
                    ..*p
                }));
            writer.frame(&shifted)?;
        }
        let dt = t.elapsed();
        pass.frames += 1;
        pass.decode += decode;
        pass.write += dt;
        if let Some(f) = stats.as_mut() {
            let mut s = *tracker.last_stats();
            s.timings.decode = decode;
            s.timings.write = dt;
            f(&s);
        }
        Ok::<(), TrackError>(())
    };
    emit(tracker, first_decode, &mut pass)?;
    let mut frames = frames;
    loop {
        let t = Instant::now();
        let Some(frame) = frames.next() else { break };
        let frame = frame?;
        let decode = t.elapsed();
        tracker.step(&frame)?;
        emit(tracker, decode, &mut pass)?;
    }
    Ok(pass)
}

/// Detect features in one image with `params` (as [`Tracker::new`] does), best first.
pub fn detect_features(
    img: &GrayImage,
    params: &TrackerParams,
) -> Result<Vec<[f32; 2]>, TrackError> {
    params.validate()?;
    check_first_frame(params, img)?;
    DETECTION_BUFFERS.with(|cell| {
        let mut guard = cell.borrow_mut();
        let buffers = &mut *guard;
        if buffers
            .window
            .as_ref()
            .is_none_or(|w| w.dims().0 != params.window)
        {
            buffers.window = Some(Window::new(params.window));
        }
        let (pyr, detector) = (&mut buffers.pyramid, &mut buffers.detector);
        let window = buffers.window.as_mut().expect("set above");
        // Only the finest level: detection reads nothing else.
        pyr.build(img, 1, frame_pad(params));
        Ok(initial_detection(
            params,
            &params.detect_config(),
            pyr.level(0),
            detector,
            window,
        ))
    })
}

/// What [`detect_features`] keeps from one call to the next on a thread: its padded copy of the
/// frame, the detector's response and candidate buffers and a tracking window (several MB for a
/// 640x480 frame, which fresh allocations would fault in and zero at every call: a third of the
/// detection's time). Results do not depend on what they held before.
#[derive(Default)]
struct DetectionBuffers {
    pyramid: Pyramid,
    detector: Detector,
    window: Option<Window>,
}

thread_local! {
    static DETECTION_BUFFERS: std::cell::RefCell<DetectionBuffers> =
        std::cell::RefCell::new(DetectionBuffers::default());
}

/// The tracker's pyramid, for benchmarks only (`benches/`): not part of the API.
#[doc(hidden)]
#[derive(Debug, Default)]
pub struct BenchPyramid(Pyramid);

impl BenchPyramid {
    /// Build the pyramid of `img` as [`Tracker::step`] does for each frame (buffers reused).
    #[doc(hidden)]
    pub fn build(&mut self, img: &GrayImage, params: &TrackerParams) -> usize {
        let (w, h) = (img.width() as usize, img.height() as usize);
        let levels = pyramid::level_count(w, h, params.max_level, params.window);
        self.0.build(img, levels, frame_pad(params));
        // Every level, as a feature that needs the full pyramid makes them.
        self.0.make_all();
        self.0.n
    }
}

/// Border of replicated pixels around every pyramid level: what the tracking windows and the
/// detector's gradients read.
fn frame_pad(params: &TrackerParams) -> usize {
    lk::pad_for(params.window).max(params.block_size / 2 + 2)
}

/// A first frame too small to track is an error.
fn check_first_frame(params: &TrackerParams, first_frame: &GrayImage) -> Result<(), TrackError> {
    let (width, height) = (first_frame.width(), first_frame.height());
    let min_side = (2.0 * params.border_margin + 1.0).max(3.0);
    if (width as f32) < min_side || (height as f32) < min_side {
        return Err(TrackError::Image(format!(
            "frame 0 is {width}x{height}, too small to track (at least {min_side}x{min_side})"
        )));
    }
    params.region.check(width, height, "frame 0")
}

/// The detection of a first frame: every grid cell's share of the budget first, then the best
/// remaining corners anywhere (see [`Spread`]).
fn initial_detection(
    params: &TrackerParams,
    det: &DetectConfig,
    l0: &pyramid::Level,
    detector: &mut Detector,
    window: &mut Window,
) -> Vec<[f32; 2]> {
    let (cols, rows, per_cell) = match params.spread {
        Spread::Grid { cols, rows } => {
            let cells = (cols * rows) as usize;
            (
                cols as usize,
                rows as usize,
                ((params.max_features as f32 * params.grid_share) as usize / cells).max(1) as u32,
            )
        }
        Spread::None => (1, 1, params.max_features as u32),
    };
    let mut quota = vec![per_cell; cols * rows];
    detector.detect(
        l0,
        det,
        &params.region,
        &[],
        Quota {
            cols,
            rows,
            per_cell: &mut quota,
            global_fill: true,
            max_new: params.max_features,
        },
        window,
    )
}
