//! Joints between rigid bodies: revolute, prismatic, or none.
//!
//! Takes a [`BodySet`] (the rigid bodies found by `articulate-cluster`, each a set of features with
//! full trajectories, and the distance graph) and gives a [`JointSet`]: for every pair of bodies the
//! [`Relation`] between them with the evidence behind it ([`PairEvidence`]), and for every pair found
//! connected a [`Joint`] with its pivot (revolute) or axis (prismatic) in frame-0 image pixel
//! coordinates, its observed range, and a confidence in [0, 1]. This is §III-C of Katz & Brock,
//! *Manipulating articulated objects with interactive perception*, ICRA 2008.
//!
//! # Method
//!
//! 1. **Each body's own motion.** The least-squares planar rigid transform (2-D Kabsch/Umeyama,
//!    closed form with `atan2`) from the body's reference shape to every frame; the reference shape
//!    is the frame-0 pose averaged over frames (generalised Procrustes). A feature that strays from
//!    this motion by more than [`JointParams::body_outlier_sigmas`] of the body's own noise in some
//!    frame is left out, the worst first, and the body refitted. The residual of these fits,
//!    pooled over bodies with their degrees of freedom, is the tracking noise σ (px per coordinate).
//! 2. **Four models of a pair's motion** are fitted to the kept features of both bodies in every frame
//!    (the maximum-likelihood fit under i.i.d. Gaussian noise; see the `fit` module): *rigid* (no
//!    relative motion; `3F+3` parameters), *revolute* (B rotates about a point fixed in both;
//!    `4F+4`), *prismatic* (B translates along a direction fixed in A, at a fixed relative
//!    orientation; `4F+3`), *free* (independent motion: not connected; `6F`). A fifth, *stationary*
//!    (neither body moved; 6), tells "never moved" from "moved together".
//! 3. **Decision by BIC** (Schwarz 1978): `BIC = RSS/σ² + k·ln N`, `N` the number of coordinates
//!    observed (`2·(n_A+n_B)·F`); the smallest wins. The revolute score also carries a weak,
//!    scale-free prior on the pivot's location (a Gaussian about the pair's centroid, 4× the pair's
//!    RMS radius wide; [`JointParams::pivot_prior_scale`]): a hinge lies near what it joins. No threshold in pixels appears: a model that
//!    leaves more residual than the noise explains loses to one with more parameters, and a model
//!    with parameters the data does not need loses to a simpler one. A prismatic joint is not a
//!    revolute with a large radius (the revolute model has one more parameter and no better fit), and
//!    a slightly curved path is not a prismatic joint once the curvature exceeds the noise.
//!    Stationary wins → [`Relation::Unobserved`] (no relative motion was seen: nothing can be said);
//!    rigid → [`Relation::Rigid`] (the bodies moved, together); revolute / prismatic → a joint;
//!    free → [`Relation::Disconnected`] (this is how the background separates from objects).
//! 4. **Confidence** is the posterior probability of the chosen model under equal priors, with BIC
//!    as the approximate log marginal likelihood: `exp(−BIC_m/2) / Σ_j exp(−BIC_j/2)` over the five
//!    models, times the probability that both bodies are real ([`body_reality`]). The posterior is
//!    1 to machine precision when the evidence is overwhelming, and near 1/2 when two models
//!    explain the data equally well (it is kept in [`PairEvidence::posterior`]); but it says
//!    nothing of the bodies themselves, and the joints that are wrong are mostly between a body
//!    barely above the clustering's noise size and its neighbour (a fragment of a link, or features
//!    of two links), which the factor accounts for. The BIC margin to the runner-up is reported as
//!    well.
//! 5. **The paper's evidence** is reported beside the decision: for revolute joints the graph
//!    vertices adjacent to more than half of both bodies (Fig. 3) and the least-squares fixed point
//!    `p` of the relative motion (`T_rel(t)·p = p` over all frames); for prismatic joints the test
//!    between the two frames of largest relative displacement (`T: A→A'`, `B̂ = T·B`, residual
//!    motion `B̂→B'` should be a pure translation) and the collinearity of the relative
//!    translations over all frames.
//!
//! The same decision (scores, prior, straight-arc rule, posterior) classifies a relative motion
//! given directly — a sequence of planar poses of the moving part, or the path of one point on it —
//! for data logged as poses or positions rather than tracked features: [`classify_poses`],
//! [`classify_path`] (the [`motion`] module).
//!
//! Conventions: image coordinates, x right, y down, pixels, frame 0. Angles are measured from +x
//! toward +y (clockwise on screen; a right-handed rotation about z pointing into the table). In
//! every pair the first body is the *reference* (the one with more features, ties to the lower
//! id): the joint variable is the motion of the second body relative to it since frame 0.
//!
//! ```
//! use articulate_joints::synth::{body_set, Pose, SynthBody};
//! use articulate_joints::{find_joints, JointKind, JointParams, Relation};
//! // A 7×4 grid link, and a second link rotating by up to 0.6 rad about the pivot (100, 100).
//! let grid = |x0: f64, y0: f64| -> Vec<[f64; 2]> {
//!     (0..28).map(|i| [x0 + 8.0 * (i % 7) as f64, y0 + 6.0 * (i / 7) as f64]).collect()
//! };
//! let frames = 20;
//! let a = SynthBody::new(grid(40.0, 90.0), vec![Pose::IDENTITY; frames]);
//! let b = SynthBody::new(grid(104.0, 90.0),
//!     (0..frames).map(|t| Pose::rotation_about([100.0, 100.0], 0.03 * t as f64)).collect());
//! let set = body_set(320, 240, &[a, b], 0.3, 7);
//! let joints = find_joints(set, &JointParams::default()).unwrap();
//! assert_eq!(joints.pairs[0].relation, Relation::Revolute);
//! let j = &joints.joints[0];
//! assert_eq!(j.kind, JointKind::Revolute);
//! assert!((j.position[0] - 100.0).abs() < 1.0 && (j.position[1] - 100.0).abs() < 1.0);
//! assert!(j.confidence > 0.99);
//! ```

mod fit;
mod geom;
pub mod motion;
mod pair;
pub mod synth;

pub use motion::{classify_path, classify_poses, MotionFit, MotionParams};

use articulate_cluster::BodySet;
use articulate_format::{Kind, Payload};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// Layout version of the joints file.
pub const JOINTS_VERSION: u16 = 5;

/// Errors of the joint stage.
#[derive(Debug, thiserror::Error)]
pub enum JointsError {
    /// The input body set is inconsistent.
    #[error("invalid body set: {0}")]
    InvalidInput(String),
    /// A parameter is out of range.
    #[error("invalid parameter: {0}")]
    BadParams(String),
}

/// What two bodies are to each other.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Relation {
    /// They moved, but together: no relative motion beyond noise.
    Rigid,
    /// Connected by a revolute joint.
    Revolute,
    /// Connected by a prismatic joint.
    Prismatic,
    /// Their relative motion is explained by no joint: not connected (different objects).
    Disconnected,
    /// Neither moved beyond noise (or a body has too few features): nothing can be said.
    Unobserved,
}

impl Relation {
    /// The lowercase name used in files and messages.
    pub fn name(self) -> &'static str {
        match self {
            Relation::Rigid => "rigid",
            Relation::Revolute => "revolute",
            Relation::Prismatic => "prismatic",
            Relation::Disconnected => "disconnected",
            Relation::Unobserved => "unobserved",
        }
    }
}

/// The type of a joint.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum JointKind {
    /// One rotational degree of freedom about an axis perpendicular to the image.
    Revolute,
    /// One translational degree of freedom along an axis in the image plane.
    Prismatic,
}

impl JointKind {
    /// `"revolute"` or `"prismatic"`.
    pub fn name(self) -> &'static str {
        match self {
            JointKind::Revolute => "revolute",
            JointKind::Prismatic => "prismatic",
        }
    }
}

/// A joint between two bodies.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Joint {
    /// Index in [`JointSet::joints`].
    pub id: u32,
    /// Revolute or prismatic.
    pub kind: JointKind,
    /// Body ids `[reference, moving]` (the reference has more features).
    pub bodies: [u32; 2],
    /// Revolute: the pivot; prismatic: a point on the axis (the moving body's frame-0 centroid).
    /// Frame-0 image pixels.
    pub position: [f64; 2],
    /// Prismatic: unit axis direction in the image (positive = direction of the largest observed
    /// displacement of the moving body); revolute: `None` (the axis is perpendicular to the image).
    pub axis: Option<[f64; 2]>,
    /// Confidence in the joint: the posterior probability of its type times the probability
    /// that both bodies are real (see the crate docs), in [0, 1].
    pub confidence: f64,
    /// Observed range of the joint variable: radians (revolute) or pixels (prismatic).
    pub range: f64,
    /// Smallest observed joint value relative to frame 0 (≤ 0).
    pub lower: f64,
    /// Largest observed joint value relative to frame 0 (≥ 0).
    pub upper: f64,
    /// RMS residual per feature position of the joint model fit, in pixels.
    pub residual_px: f64,
    /// Graph vertices adjacent to more than half of both bodies (the paper's joint features).
    pub support_features: u32,
    /// The joint value in every frame relative to frame 0 (radians or pixels).
    pub values: Vec<f64>,
}

/// One number per pair model.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct ModelScores<T = f64> {
    /// Neither body moves.
    pub stationary: T,
    /// The bodies move together.
    pub rigid: T,
    /// Rotation about a point fixed in both.
    pub revolute: T,
    /// Translation along an axis fixed in the reference.
    pub prismatic: T,
    /// Independent motion.
    pub free: T,
}

impl<T: Copy> ModelScores<T> {
    /// Apply `f` to every score.
    pub fn map<U>(&self, f: impl Fn(T) -> U) -> ModelScores<U> {
        ModelScores {
            stationary: f(self.stationary),
            rigid: f(self.rigid),
            revolute: f(self.revolute),
            prismatic: f(self.prismatic),
            free: f(self.free),
        }
    }
    /// Combine two score sets.
    pub fn zip<U: Copy, V>(&self, o: &ModelScores<U>, f: impl Fn(T, U) -> V) -> ModelScores<V> {
        ModelScores {
            stationary: f(self.stationary, o.stationary),
            rigid: f(self.rigid, o.rigid),
            revolute: f(self.revolute, o.revolute),
            prismatic: f(self.prismatic, o.prismatic),
            free: f(self.free, o.free),
        }
    }
    /// The scores in the order stationary, rigid, revolute, prismatic, free.
    pub fn to_array(&self) -> [T; 5] {
        [
            self.stationary,
            self.rigid,
            self.revolute,
            self.prismatic,
            self.free,
        ]
    }
}

/// Evidence for a revolute joint (computed for every pair).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RevoluteEvidence {
    /// Pivot of the maximum-likelihood revolute fit (frame-0 image px).
    pub position: [f64; 2],
    /// Least-squares fixed point of the relative motion, `T_rel(t)·p = p` (frame-0 image px).
    pub fixed_point: [f64; 2],
    /// RMS of `|T_rel(t)·p − p|` over frames (px).
    pub fixed_point_residual_px: f64,
    /// Range of the relative rotation in the revolute fit (radians).
    pub rotation_range_rad: f64,
    /// Graph vertices adjacent to more than half of both bodies.
    pub support_features: u32,
    /// Their frame-0 centroid, if any.
    pub support_position: Option<[f64; 2]>,
    /// The pivot-location prior's term added to the revolute BIC (see [`JointParams::pivot_prior_scale`]).
    pub prior_penalty: f64,
}

/// Evidence for a prismatic joint (computed for every pair).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PrismaticEvidence {
    /// A point on the axis: the moving body's frame-0 centroid (px).
    pub point: [f64; 2],
    /// Unit axis of the maximum-likelihood prismatic fit (frame-0 image directions).
    pub axis: [f64; 2],
    /// Range of the translation along the axis (px).
    pub range_px: f64,
    /// The two frames of largest relative displacement used by the paper's test.
    pub paper_frames: [u32; 2],
    /// Direction of `B' − B̂` between those frames (frame-0 image directions).
    pub paper_axis: [f64; 2],
    /// Length of `B' − B̂` (px).
    pub paper_translation_px: f64,
    /// Rotation left in `B̂ → B'` (radians; ~0 for a prismatic joint).
    pub paper_rotation_rad: f64,
    /// RMS residual of `B̂ + translation` against `B'` (px).
    pub paper_residual_px: f64,
    /// RMS distance of the relative translations (all frames) from the fitted axis line (px).
    pub off_axis_px: f64,
}

/// Everything decided about one pair of bodies.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PairEvidence {
    /// Body ids `[reference, other]`.
    pub bodies: [u32; 2],
    /// The decision.
    pub relation: Relation,
    /// Confidence in the decision: its posterior probability (in `posterior`) times the
    /// probability that both bodies are real ([`body_reality`]), in [0, 1].
    pub confidence: f64,
    /// BIC of the runner-up minus BIC of the winner (≥ 0).
    pub bic_margin: f64,
    /// BIC per model.
    pub bic: ModelScores,
    /// Posterior model probabilities (sum to 1).
    pub posterior: ModelScores,
    /// Residual sum of squares per model (px²).
    pub rss_px2: ModelScores,
    /// RMS residual per feature position per model (px).
    pub rms_px: ModelScores,
    /// Number of free parameters per model.
    pub parameters: ModelScores<u32>,
    /// Number of observed coordinates `N`.
    pub observations: u64,
    /// The noise σ used (px per coordinate).
    pub noise_px: f64,
    /// Largest RMS displacement of the other body's features in the reference's frame between any
    /// two frames (px).
    pub relative_motion_px: f64,
    /// Range of the relative rotation (free fits; radians).
    pub relative_rotation_rad: f64,
    /// The frames of largest relative displacement.
    pub max_displacement_frames: [u32; 2],
    /// Revolute evidence.
    pub revolute: RevoluteEvidence,
    /// Prismatic evidence.
    pub prismatic: PrismaticEvidence,
    /// Why a pair was not analysed, if so (empty otherwise).
    pub note: String,
}

/// Parameters of the joint stage. The defaults need no tuning per scene: the noise is measured.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct JointParams {
    /// A fixed tracking noise σ in px (per coordinate) instead of the measured one.
    pub noise_px: Option<f32>,
    /// Floor of the measured noise (px): no tracker localises better than this, and noise-free
    /// synthetic data would otherwise make every model but the exact one infinitely unlikely.
    pub min_noise_px: f32,
    /// Multiplier of the BIC penalty `k·ln N` (1 = BIC).
    pub penalty: f64,
    /// A vertex supports a revolute joint if adjacent to more than this fraction of both bodies.
    pub support_fraction: f64,
    /// The pivot of a revolute joint has a Gaussian prior centred on the pair's frame-0 centroid
    /// with this many times the pair's RMS radius as standard deviation; `|p − o|²/(scale·r)²` is
    /// added to the revolute BIC. Scale free: hinges lie near the parts they join, so a straight
    /// slide is not explained as a rotation about a point far away.
    pub pivot_prior_scale: f64,
    /// Iteration limit of each Levenberg–Marquardt fit.
    pub max_iterations: u32,
    /// Bodies with fewer features are not analysed (their pairs are unobserved). At least 2.
    pub min_body_features: u32,
    /// A feature that strays from its body's rigid motion by more than this many times the
    /// body's own noise σ (`rss/dof` of its rigid fit) in some frame is left out of the joint
    /// fits, the worst first, one at a time: 5. The clustering keeps a feature that its body's
    /// motion carries within the graph's tolerance (about a pixel), several times the tracking
    /// noise the joint models are scored against, and a window partly covered by a sliding part
    /// drifts by that much in some frames and bends the fit (a slide then turns by a fraction of
    /// a degree, like a hinge far away). Under Gaussian noise a 2-D residual exceeds 5σ with
    /// probability e^-12.5 ≈ 4·10^-6 per frame, so a sound feature of a 60-frame track is left
    /// out about once in 4000. `f64::INFINITY` keeps every feature.
    pub body_outlier_sigmas: f64,
}

impl Default for JointParams {
    fn default() -> Self {
        JointParams {
            noise_px: None,
            min_noise_px: 0.02,
            penalty: 1.0,
            support_fraction: 0.5,
            pivot_prior_scale: 4.0,
            max_iterations: 100,
            min_body_features: 2,
            body_outlier_sigmas: 5.0,
        }
    }
}

impl JointParams {
    fn check(&self) -> Result<(), JointsError> {
        let bad = |m: String| Err(JointsError::BadParams(m));
        if let Some(n) = self.noise_px {
            if !(n.is_finite() && n > 0.0) {
                return bad(format!(
                    "noise_px must be a positive number of pixels, got {n}"
                ));
            }
        }
        if !(self.min_noise_px.is_finite() && self.min_noise_px > 0.0) {
            return bad(format!(
                "min_noise_px must be positive, got {}",
                self.min_noise_px
            ));
        }
        if !(self.penalty.is_finite() && self.penalty > 0.0) {
            return bad(format!("penalty must be positive, got {}", self.penalty));
        }
        if !(self.support_fraction.is_finite() && (0.0..1.0).contains(&self.support_fraction)) {
            return bad(format!(
                "support_fraction must be in [0, 1), got {}",
                self.support_fraction
            ));
        }
        if !(self.pivot_prior_scale.is_finite() && self.pivot_prior_scale > 0.0) {
            return bad(format!(
                "pivot_prior_scale must be positive, got {}",
                self.pivot_prior_scale
            ));
        }
        if self.max_iterations == 0 {
            return bad("max_iterations must be at least 1".into());
        }
        if self.min_body_features < 2 {
            return bad("min_body_features must be at least 2".into());
        }
        if self.body_outlier_sigmas.is_nan() || self.body_outlier_sigmas <= 0.0 {
            return bad(format!(
                "body_outlier_sigmas must be positive (infinity keeps every feature), got {}",
                self.body_outlier_sigmas
            ));
        }
        Ok(())
    }
}

/// The joint stage's output: the bodies it was given, the joints, and the evidence for every pair.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct JointSet {
    /// The input bodies (with the graph and trajectories).
    pub bodies: BodySet,
    /// The joints, in pair order.
    pub joints: Vec<Joint>,
    /// One entry per pair of bodies, ordered by body index `(i, j)`, `i < j`.
    pub pairs: Vec<PairEvidence>,
    /// The tracking noise σ used (px per coordinate).
    pub noise_px: f32,
    /// The parameters used.
    pub params: JointParams,
}

impl Payload for JointSet {
    const KIND: Kind = Kind::Joints;
    const VERSION: u16 = JOINTS_VERSION;
}

fn finite(v: &[f64]) -> bool {
    v.iter().all(|x| x.is_finite())
}

impl JointSet {
    /// Check invariants after decoding (a file is input, not trusted).
    pub fn validate(&self) -> Result<(), String> {
        self.bodies.graph.validate()?;
        let ids = check_bodies(&self.bodies)?;
        let known = |id: u32| ids.binary_search(&id).is_ok();
        let nb = self.bodies.bodies.len();
        if self.pairs.len() != nb * nb.saturating_sub(1) / 2 {
            return Err(format!("{} pair entries for {nb} bodies", self.pairs.len()));
        }
        if !(self.noise_px.is_finite() && self.noise_px > 0.0) {
            return Err("noise_px is not a positive number".into());
        }
        for (k, p) in self.pairs.iter().enumerate() {
            if !known(p.bodies[0]) || !known(p.bodies[1]) || p.bodies[0] == p.bodies[1] {
                return Err(format!("pair {k} names bodies {:?}", p.bodies));
            }
            if !(0.0..=1.0).contains(&p.confidence) {
                return Err(format!("pair {k} has confidence {}", p.confidence));
            }
            let mut nums = vec![
                p.confidence,
                p.bic_margin,
                p.noise_px,
                p.relative_motion_px,
                p.relative_rotation_rad,
            ];
            for s in [&p.bic, &p.posterior, &p.rss_px2, &p.rms_px] {
                nums.extend(s.to_array());
            }
            let r = &p.revolute;
            nums.extend([
                r.position[0],
                r.position[1],
                r.fixed_point[0],
                r.fixed_point[1],
            ]);
            nums.extend([
                r.fixed_point_residual_px,
                r.rotation_range_rad,
                r.prior_penalty,
            ]);
            let q = &p.prismatic;
            nums.extend([
                q.point[0],
                q.point[1],
                q.axis[0],
                q.axis[1],
                q.range_px,
                q.paper_axis[0],
                q.paper_axis[1],
            ]);
            nums.extend([
                q.paper_translation_px,
                q.paper_rotation_rad,
                q.paper_residual_px,
                q.off_axis_px,
            ]);
            if !finite(&nums) {
                return Err(format!("pair {k} has a non-finite number"));
            }
        }
        for (k, j) in self.joints.iter().enumerate() {
            if j.id as usize != k {
                return Err(format!("joint {k} has id {}", j.id));
            }
            if !known(j.bodies[0]) || !known(j.bodies[1]) || j.bodies[0] == j.bodies[1] {
                return Err(format!("joint {k} names bodies {:?}", j.bodies));
            }
            if !(0.0..=1.0).contains(&j.confidence) {
                return Err(format!("joint {k} has confidence {}", j.confidence));
            }
            let mut nums = vec![
                j.position[0],
                j.position[1],
                j.confidence,
                j.range,
                j.lower,
                j.upper,
                j.residual_px,
            ];
            nums.extend(&j.values);
            if !finite(&nums) {
                return Err(format!("joint {k} has a non-finite number"));
            }
            match (j.kind, j.axis) {
                (JointKind::Revolute, None) => {}
                (JointKind::Prismatic, Some(a)) => {
                    let n = (a[0] * a[0] + a[1] * a[1]).sqrt();
                    if !n.is_finite() || (n - 1.0).abs() > 1e-6 {
                        return Err(format!("joint {k} axis is not a unit vector"));
                    }
                }
                _ => {
                    return Err(format!(
                        "joint {k}: a revolute joint has no axis, a prismatic one has"
                    ))
                }
            }
            if j.values.len() != self.bodies.graph.frames as usize {
                return Err(format!(
                    "joint {k} has {} values for {} frames",
                    j.values.len(),
                    self.bodies.graph.frames
                ));
            }
            let rel = match j.kind {
                JointKind::Revolute => Relation::Revolute,
                JointKind::Prismatic => Relation::Prismatic,
            };
            if !self
                .pairs
                .iter()
                .any(|p| p.bodies == j.bodies && p.relation == rel)
            {
                return Err(format!("joint {k} has no pair evidence of its kind"));
            }
        }
        Ok(())
    }

    /// The evidence for the pair of bodies `a`, `b` (either order).
    pub fn pair(&self, a: u32, b: u32) -> Option<&PairEvidence> {
        self.pairs
            .iter()
            .find(|p| p.bodies == [a, b] || p.bodies == [b, a])
    }
}

/// Body ids sorted, after checking vertices and ids.
fn check_bodies(set: &BodySet) -> Result<Vec<u32>, String> {
    let nv = set.graph.features.len();
    let mut ids: Vec<u32> = set.bodies.iter().map(|b| b.id).collect();
    ids.sort_unstable();
    if ids.windows(2).any(|w| w[0] == w[1]) {
        return Err("two bodies share an id".into());
    }
    let mut seen = vec![false; nv];
    for b in &set.bodies {
        for &v in &b.vertices {
            let Some(s) = seen.get_mut(v as usize) else {
                return Err(format!("body {} names vertex {v} of {nv}", b.id));
            };
            if *s {
                return Err(format!("vertex {v} belongs to two bodies"));
            }
            *s = true;
        }
    }
    Ok(ids)
}

/// Probability that a body of `features` features is one real part, when the clustering leaves
/// clusters of fewer than `min_body_features` (at least 2) as noise: `1 - 2^-(k²)` with `k` the
/// features above the noise size (`features - min_body_features + 1`): ½ for a body of the
/// smallest size kept,
/// 0.94 one feature larger, 1 - 2⁻⁹ two larger.
///
/// Calibrated on simulated trials (`articulate eval --seeds 30` and `--families all --seeds 30`,
/// seeds 0-29, 724 reported joints): 4 of the 8 joints with a body of the smallest size kept (4
/// features) were wrong, none of the 24 with a smallest body of 5-7 features, and 1 of the 692
/// with larger bodies; checked on seeds 30-59 (`docs/results.md`, "Reliability of the joints'
/// confidence").
pub fn body_reality(features: usize, min_body_features: u32) -> f64 {
    // (The clustering treats a smallest size below 2 as 2.)
    let k = features as f64 - min_body_features.max(2) as f64 + 1.0;
    if k <= 0.0 {
        return 0.0;
    }
    1.0 - (-(k * k)).exp2()
}

/// Find the relation between every pair of bodies, and the joints.
///
/// A *partial body* (one the clustering founded on features lost before the last frame, see
/// `articulate_cluster::Body::observed_frames`) whose relation with the background (the largest
/// body, the model's default background) comes out as a joint is not kept: its features go back
/// to the noise and the pairs are analysed again without it. Such a body fills a link of an
/// object whose features the manipulator covered, and an object on the table is not jointed to
/// it; the features the manipulator drags along at its edge move as a jointed part would (a
/// straight push is a prismatic motion, a turn about the contact a revolute one). Measured on the
/// simulator's toy: every partial body jointed to the background was such a group, no link.
pub fn find_joints(bodies: BodySet, params: &JointParams) -> Result<JointSet, JointsError> {
    let set = find_joints_once(bodies, params)?;
    let frames = set.bodies.graph.frames;
    let jointed_to_background = |k: usize| {
        let b = &set.bodies.bodies[k];
        k > 0
            && b.observed_frames < frames
            && set.pairs.iter().any(|p| {
                p.bodies.contains(&0)
                    && p.bodies.contains(&b.id)
                    && matches!(p.relation, Relation::Revolute | Relation::Prismatic)
            })
    };
    let rejected: Vec<usize> = (0..set.bodies.bodies.len())
        .filter(|&k| jointed_to_background(k))
        .collect();
    if rejected.is_empty() {
        return Ok(set);
    }
    let JointSet { mut bodies, .. } = set;
    let mut kept = Vec::new();
    for (k, b) in std::mem::take(&mut bodies.bodies).into_iter().enumerate() {
        if rejected.contains(&k) {
            bodies.noise.extend(b.vertices);
        } else {
            kept.push(b);
        }
    }
    for (id, b) in kept.iter_mut().enumerate() {
        b.id = id as u32;
    }
    bodies.bodies = kept;
    bodies.noise.sort_unstable();
    find_joints_once(bodies, params)
}

fn find_joints_once(bodies: BodySet, params: &JointParams) -> Result<JointSet, JointsError> {
    params.check()?;
    bodies.graph.validate().map_err(JointsError::InvalidInput)?;
    check_bodies(&bodies).map_err(JointsError::InvalidInput)?;
    let frames = bodies.graph.frames;
    let g = &bodies.graph;
    // Fewer than two frames show no motion: every pair is unobserved. That is an answer (the
    // model says the scene held too little evidence), not an error.
    let no_motion = frames < 2;
    // A body's rigid fit on its first `observed` frames (all of them but for a partial body).
    let body_data = |b: &articulate_cluster::Body, observed: usize| -> Option<fit::BodyData> {
        if no_motion || observed < 2 || (b.vertices.len() as u32) < params.min_body_features {
            return None;
        }
        let pts: Vec<Vec<[f64; 2]>> = (0..observed)
            .map(|t| {
                b.vertices
                    .iter()
                    .map(|&v| {
                        let p = g.features[v as usize].positions[t];
                        [p[0] as f64, p[1] as f64]
                    })
                    .collect()
            })
            .collect();
        Some(fit::fit_body_trimmed(
            pts,
            params.body_outlier_sigmas,
            params.min_body_features as usize,
        ))
    };
    let data: Vec<Option<fit::BodyData>> = bodies
        .bodies
        .par_iter()
        .map(|b| body_data(b, b.observed_frames.min(frames) as usize))
        .collect();
    let sigma = match params.noise_px {
        Some(n) => n as f64,
        None => {
            let (rss, dof) = data
                .iter()
                .flatten()
                .fold((0.0, 0.0), |(r, d), b| (r + b.rss_free, d + b.dof));
            if dof > 0.0 {
                (rss / dof).sqrt()
            } else {
                0.0
            }
        }
    }
    .max(params.min_noise_px as f64);
    let sigma2 = sigma * sigma;

    // Body membership of every vertex and the adjacency, for the support features.
    let mut member = vec![u32::MAX; g.features.len()];
    for (k, b) in bodies.bodies.iter().enumerate() {
        for &v in &b.vertices {
            member[v as usize] = k as u32;
        }
    }
    let adj = g.adjacency();

    let nb = bodies.bodies.len();
    let pairs: Vec<(usize, usize)> = (0..nb)
        .flat_map(|i| (i + 1..nb).map(move |j| (i, j)))
        .collect();
    let results: Vec<(PairEvidence, Option<pair::JointDraft>)> = pairs
        .par_iter()
        .map(|&(i, j)| {
            let (bi, bj) = (&bodies.bodies[i], &bodies.bodies[j]);
            // The reference is the body with more features (ties: the earlier one).
            let (ra, rb) = if bj.vertices.len() > bi.vertices.len() {
                (j, i)
            } else {
                (i, j)
            };
            let ids = [bodies.bodies[ra].id, bodies.bodies[rb].id];
            // A pair with a partial body is analysed on the frames both were observed in.
            let observed = bodies.bodies[ra]
                .observed_frames
                .min(bodies.bodies[rb].observed_frames)
                .min(frames) as usize;
            let refit = |k: usize| -> Option<std::borrow::Cow<'_, fit::BodyData>> {
                if bodies.bodies[k].observed_frames.min(frames) as usize == observed {
                    data[k].as_ref().map(std::borrow::Cow::Borrowed)
                } else {
                    body_data(&bodies.bodies[k], observed).map(std::borrow::Cow::Owned)
                }
            };
            match (refit(ra), refit(rb)) {
                (Some(a), Some(b)) => {
                    let (a, b) = (a.as_ref(), b.as_ref());
                    let support =
                        support_of(&adj, &member, g, ra, rb, &bodies, params.support_fraction);
                    // The noise of this pair's own bodies: tracking error differs between a
                    // static background and a turning link (several times larger), and a
                    // background-dominated σ would make every model but "free" look wrong on
                    // a pair of moving links.
                    let pair_sigma2 = match params.noise_px {
                        Some(_) => sigma2,
                        None if a.dof + b.dof > 0.0 => ((a.rss_free + b.rss_free)
                            / (a.dof + b.dof))
                            .max((params.min_noise_px as f64).powi(2)),
                        None => sigma2,
                    };
                    let (mut ev, mut draft) =
                        pair::analyze(ids, a, b, support, pair_sigma2, params);
                    // The joint's value after the frames observed is not known; it is held at
                    // the last one (the range is that of the frames observed).
                    if let Some(d) = draft.as_mut() {
                        if let Some(&last) = d.values.last() {
                            d.values.resize(frames as usize, last);
                        }
                    }
                    let noise_size = bodies.params.min_body_features;
                    ev.confidence *= body_reality(bi.vertices.len(), noise_size)
                        * body_reality(bj.vertices.len(), noise_size);
                    (ev, draft)
                }
                _ => {
                    let note = if no_motion {
                        format!("the trajectories hold {frames} frame(s): no motion observed")
                    } else {
                        format!(
                            "a body has fewer than {} features: not analysed",
                            params.min_body_features
                        )
                    };
                    (unobserved(ids, sigma, note), None)
                }
            }
        })
        .collect();
    let mut joints = Vec::new();
    let mut evidence = Vec::with_capacity(results.len());
    for (ev, draft) in results {
        if let Some(d) = draft {
            joints.push(Joint {
                id: joints.len() as u32,
                kind: if d.revolute {
                    JointKind::Revolute
                } else {
                    JointKind::Prismatic
                },
                bodies: ev.bodies,
                position: d.position,
                axis: d.axis,
                confidence: ev.confidence,
                range: d.range,
                lower: d.lower,
                upper: d.upper,
                residual_px: d.residual_px,
                support_features: ev.revolute.support_features,
                values: d.values,
            });
        }
        evidence.push(ev);
    }
    Ok(JointSet {
        bodies,
        joints,
        pairs: evidence,
        noise_px: sigma as f32,
        params: params.clone(),
    })
}

fn support_of(
    adj: &[Vec<u32>],
    member: &[u32],
    g: &articulate_graph::DistanceGraph,
    a: usize,
    b: usize,
    set: &BodySet,
    fraction: f64,
) -> pair::Support {
    let (na, nb) = (
        set.bodies[a].vertices.len() as f64,
        set.bodies[b].vertices.len() as f64,
    );
    let mut count = 0u32;
    let mut sum = [0.0f64; 2];
    for (v, nbrs) in adj.iter().enumerate() {
        let (mut ca, mut cb) = (0.0, 0.0);
        for &w in nbrs {
            let m = member[w as usize];
            if m == a as u32 {
                ca += 1.0;
            } else if m == b as u32 {
                cb += 1.0;
            }
        }
        let own = member[v];
        let need_a = fraction * (na - if own == a as u32 { 1.0 } else { 0.0 });
        let need_b = fraction * (nb - if own == b as u32 { 1.0 } else { 0.0 });
        if ca > need_a && cb > need_b {
            count += 1;
            let p = g.features[v].positions[0];
            sum[0] += p[0] as f64;
            sum[1] += p[1] as f64;
        }
    }
    let centroid = (count > 0).then(|| [sum[0] / count as f64, sum[1] / count as f64]);
    pair::Support { count, centroid }
}

fn unobserved(ids: [u32; 2], sigma: f64, note: String) -> PairEvidence {
    let zero = ModelScores {
        stationary: 0.0,
        rigid: 0.0,
        revolute: 0.0,
        prismatic: 0.0,
        free: 0.0,
    };
    PairEvidence {
        bodies: ids,
        relation: Relation::Unobserved,
        confidence: 0.0,
        bic_margin: 0.0,
        bic: zero,
        posterior: zero,
        rss_px2: zero,
        rms_px: zero,
        parameters: zero.map(|_| 0u32),
        observations: 0,
        noise_px: sigma,
        relative_motion_px: 0.0,
        relative_rotation_rad: 0.0,
        max_displacement_frames: [0, 0],
        revolute: RevoluteEvidence {
            position: [0.0; 2],
            fixed_point: [0.0; 2],
            fixed_point_residual_px: 0.0,
            rotation_range_rad: 0.0,
            support_features: 0,
            support_position: None,
            prior_penalty: 0.0,
        },
        prismatic: PrismaticEvidence {
            point: [0.0; 2],
            axis: [1.0, 0.0],
            range_px: 0.0,
            paper_frames: [0, 0],
            paper_axis: [0.0; 2],
            paper_translation_px: 0.0,
            paper_rotation_rad: 0.0,
            paper_residual_px: 0.0,
            off_axis_px: 0.0,
        },
        note,
    }
}
