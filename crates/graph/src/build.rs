//! Building the graph: pairwise distance ranges, the data-derived tolerance, the edges.

use articulate_traj::TrackSet;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::{DistanceGraph, FeatureTrack, GraphError, GraphParams};

/// Neighbours per feature used to measure how much a rigid pair's distance wanders.
pub const RIGID_NEIGHBOURS: usize = 6;
/// A feature counts as moving when it travels at least this many times its trajectory's jitter...
pub const MOVING_JITTER_MULTIPLE: f32 = 20.0;
/// ...and at least this many pixels. Tracking error grows with motion (interpolation, appearance
/// change, windows straddling a link's edge), so the rigid-pair range is measured on moving
/// features: static ones would understate it.
pub const MOVING_MIN_PX: f32 = 2.0;

/// How the distance tolerance was chosen, with the measurements behind it (all in pixels).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Tolerance {
    /// The tolerance used: an edge joins two features whose distance range stays at or below it.
    pub tolerance_px: f32,
    /// Per-coordinate frame-to-frame tracking jitter (robust std of trajectory second differences
    /// divided by sqrt(6), median over features).
    pub jitter_px: f32,
    /// Median over features of the median distance range to their nearest neighbours in frame 0
    /// (mostly on the same rigid body, so this is the typical range of a rigid pair).
    pub neighbour_range_px: f32,
    /// `"derived"`, `"fixed"`, or `"none"` (fewer than two frames: no motion to measure, no edges).
    pub method: String,
}

/// The range (max − min over frames) of the distance between every pair of vertices, row-major over
/// the upper triangle (`i < j`), as f32.
pub fn distance_ranges(features: &[FeatureTrack]) -> Vec<f32> {
    let n = features.len();
    (0..n)
        .into_par_iter()
        .flat_map_iter(|i| {
            let a = &features[i].positions;
            (i + 1..n).map(move |j| pair_range(a, &features[j].positions))
        })
        .collect()
}

/// The range (largest less smallest) of the distance between two tracks over the frames both
/// hold: the edge test's measure (an edge when it is within the tolerance).
pub fn pair_range(a: &[[f32; 2]], b: &[[f32; 2]]) -> f32 {
    let mut lo = f32::INFINITY;
    let mut hi = f32::NEG_INFINITY;
    for (p, q) in a.iter().zip(b) {
        let dx = p[0] - q[0];
        let dy = p[1] - q[1];
        let d = (dx * dx + dy * dy).sqrt();
        lo = lo.min(d);
        hi = hi.max(d);
    }
    hi - lo
}

/// Quantile of the per-feature neighbour ranges taken as the typical rigid range. Not the median:
/// on a small moving body many features sit on its outline (their windows straddle the body and
/// what lies behind it) and are tracked badly; they are the noise clustering discards, and must not
/// set the tolerance the well-tracked features are held to.
pub const RIGID_QUANTILE: f32 = 0.2;

fn quantile(v: &mut [f32], q: f32) -> f32 {
    if v.is_empty() {
        return 0.0;
    }
    let m = ((v.len() - 1) as f32 * q).round() as usize;
    v.select_nth_unstable_by(m, |a, b| a.total_cmp(b));
    v[m]
}

fn median(v: &mut [f32]) -> f32 {
    if v.is_empty() {
        return 0.0;
    }
    let m = v.len() / 2;
    v.select_nth_unstable_by(m, |a, b| a.total_cmp(b));
    v[m]
}

/// Robust per-coordinate jitter of one trajectory: 1.4826·MAD of second differences / sqrt(6).
fn jitter(positions: &[[f32; 2]]) -> f32 {
    if positions.len() < 3 {
        return 0.0;
    }
    let mut d2: Vec<f32> = positions
        .windows(3)
        .flat_map(|w| {
            [
                w[2][0] - 2.0 * w[1][0] + w[0][0],
                w[2][1] - 2.0 * w[1][1] + w[0][1],
            ]
        })
        .collect();
    let med = median(&mut d2.clone());
    for x in &mut d2 {
        *x = (*x - med).abs();
    }
    1.4826 * median(&mut d2) / 6f32.sqrt()
}

/// Derive the distance tolerance from the data.
///
/// A rigid pair's distance is constant up to tracking error, so what the tolerance must admit is
/// the *range* that tracking error gives a rigid pair over this sequence. Two measurements of it,
/// neither depending on the object's size:
/// 1. the typical range between each *moving* feature and its [`RIGID_NEIGHBOURS`] nearest moving
///    neighbours in frame 0: near neighbours lie mostly on the same body, so the median over
///    features of their median range is a rigid pair's range, drift included. Only features that
///    moved are used (see [`MOVING_MIN_PX`]): a static feature is tracked almost perfectly, and
///    the background's many static features would set a tolerance the moving bodies cannot meet;
/// 2. the frame-to-frame jitter σ (second differences), from which a rigid pair's range over T
///    frames is about 2·√2·σ·√(2 ln T).
///
/// The tolerance is `noise_multiple` × the larger of (1) and (2), clamped to
/// `[min_tolerance_px, max_tolerance_fraction × image diagonal]`: a feature pair whose distance
/// wanders several times more than a typical rigid pair is not rigid.
pub fn derive_tolerance(
    features: &[FeatureTrack],
    width: u32,
    height: u32,
    params: &GraphParams,
) -> Tolerance {
    let n = features.len();
    let frames = features.first().map_or(0, |f| f.positions.len());
    let mut jit: Vec<f32> = features.par_iter().map(|f| jitter(&f.positions)).collect();
    let jitter_px = median(&mut jit);
    let moving_threshold = (MOVING_JITTER_MULTIPLE * jitter_px).max(MOVING_MIN_PX);
    let moving: Vec<usize> = (0..n)
        .filter(|&i| {
            let p0 = features[i].positions[0];
            features[i]
                .positions
                .iter()
                .any(|p| (p[0] - p0[0]).hypot(p[1] - p0[1]) >= moving_threshold)
        })
        .collect();
    // Measure on moving features when there are enough of them to have neighbours, else on all.
    let pool: Vec<usize> = if moving.len() > 2 * RIGID_NEIGHBOURS {
        moving
    } else {
        (0..n).collect()
    };
    let k = RIGID_NEIGHBOURS.min(pool.len().saturating_sub(1));
    let mut nn_ranges: Vec<f32> = pool
        .par_iter()
        .map(|&i| {
            if k == 0 {
                return 0.0;
            }
            let p = features[i].positions[0];
            let mut cand: Vec<(f32, usize)> = pool
                .iter()
                .copied()
                .filter(|&j| j != i)
                .map(|j| {
                    let q = features[j].positions[0];
                    ((p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2), j)
                })
                .collect();
            cand.select_nth_unstable_by(k - 1, |a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
            let mut r: Vec<f32> = cand[..k]
                .iter()
                .map(|&(_, j)| pair_range(&features[i].positions, &features[j].positions))
                .collect();
            // The feature's best rigid partners: its second-smallest range (the smallest alone
            // could be a coincidence).
            r.sort_by(|a, b| a.total_cmp(b));
            r[r.len().min(2) - 1]
        })
        .collect();
    let neighbour_range_px = quantile(&mut nn_ranges, RIGID_QUANTILE);
    let diag = ((width as f32).powi(2) + (height as f32).powi(2)).sqrt();
    let typical = rigid_pair_range(neighbour_range_px, jitter_px, frames);
    let tolerance_px = (params.noise_multiple * typical)
        .max(params.min_tolerance_px)
        .min(params.max_tolerance_fraction * diag)
        .max(
            params
                .min_tolerance_px
                .min(params.max_tolerance_fraction * diag),
        );
    Tolerance {
        tolerance_px,
        jitter_px,
        neighbour_range_px,
        method: "derived".into(),
    }
}

/// The typical distance range of a rigid pair over `frames` frames: the larger of the measured
/// neighbour range and what the jitter σ alone gives, 2·√2·σ·√(2 ln T).
fn rigid_pair_range(neighbour_range_px: f32, jitter_px: f32, frames: usize) -> f32 {
    let extreme = (2.0 * (frames.max(2) as f32).ln()).sqrt();
    let jitter_range = 2.0 * std::f32::consts::SQRT_2 * jitter_px * extreme;
    neighbour_range_px.max(jitter_range)
}

impl Tolerance {
    /// The typical distance range of a rigid pair, from which a derived tolerance was set (a
    /// `noise_multiple` of it, before clamping), over `frames` frames; at most the tolerance. A
    /// fixed tolerance measured nothing: the tolerance itself.
    pub fn rigid_pair_range_px(&self, frames: u32) -> f32 {
        if self.method != "derived" {
            return self.tolerance_px;
        }
        let r = rigid_pair_range(self.neighbour_range_px, self.jitter_px, frames as usize);
        if r.is_finite() && r > 0.0 {
            r.min(self.tolerance_px)
        } else {
            self.tolerance_px
        }
    }
}

/// A feature that moves at least this many tolerances from its frame-0 position cannot be rigid
/// with a feature that stayed within one tolerance of its own (see [`Motion`]).
pub const STATIC_MOVING_MULTIPLE: f32 = 3.0;

/// How far a feature travelled in the image, relative to the tolerance.
///
/// The image frame is itself a rigid body (the camera's): a feature that stays within the
/// tolerance of its frame-0 position keeps a constant distance to every fixed image point, so the
/// *static* features form one rigid body whatever else happens. A pair of a static feature and one
/// that travelled farther can only be rigid if the moving one turns about a point near the static
/// one; far more often their constant distance is a coincidence of geometry (the moving feature
/// travelled perpendicular to the line joining them). Such coincidences are frequent when a small
/// object moves a little in front of a large static background, and each is an edge from the
/// object into the background; a body's features near its centre of rotation, which travel little,
/// collect so many that the minimum cut peels the body apart feature by feature instead of cutting
/// it off. So static features are joined only to static features. A body that never moved is,
/// rightly, part of the background. With a moving camera "static" means "moving with the
/// background": [`motions`] measures the travel from the background's motion.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Motion {
    /// Stayed within one tolerance of its frame-0 position.
    Static,
    /// Travelled more than [`STATIC_MOVING_MULTIPLE`] tolerances.
    Moving,
    /// In between.
    Unclear,
}

impl Motion {
    /// Classify a trajectory.
    pub fn of(positions: &[[f32; 2]], tolerance_px: f32) -> Motion {
        let p0 = positions.first().copied().unwrap_or([0.0; 2]);
        let travel = positions
            .iter()
            .map(|p| (p[0] - p0[0]).hypot(p[1] - p0[1]))
            .fold(0.0f32, f32::max);
        Motion::from_travel(travel, tolerance_px)
    }

    /// The class of a feature that travelled at most `travel` pixels from where it would be had
    /// it not moved.
    pub fn from_travel(travel: f32, tolerance_px: f32) -> Motion {
        if travel <= tolerance_px {
            Motion::Static
        } else if travel > STATIC_MOVING_MULTIPLE * tolerance_px {
            Motion::Moving
        } else {
            Motion::Unclear
        }
    }
    /// Whether two features with these motions may be joined.
    pub fn compatible(self, other: Motion) -> bool {
        (self == Motion::Static) == (other == Motion::Static)
    }
}

/// Feature pairs tried as hypotheses of the background's motion by [`motions`].
pub const BACKGROUND_HYPOTHESES: usize = 64;

/// The motion class of every feature ([`Motion::of`]), measured against the background's motion
/// when the camera moved.
///
/// [`Motion`]'s rule rests on "static" meaning "moves with the image frame". A camera that
/// drifts by about the tolerance breaks it: part of the table stays within the tolerance of its
/// frame-0 position and part does not, and the rule would cut the table in two. So the
/// background's motion is estimated first — the rigid motion, frame by frame, carrying the most
/// features within the tolerance in every frame (hypotheses from [`BACKGROUND_HYPOTHESES`] rigid
/// feature pairs far apart, taken in a fixed order; refitted by least squares on its inliers; the
/// background is the largest rigid body in view) — and a feature's travel is measured from where
/// that motion carries its frame-0 position. When the background's motion moves no point of the
/// features' extent by more than half the tolerance, the camera is taken as still and the classes
/// are exactly [`Motion::of`]'s.
pub fn motions(features: &[FeatureTrack], tolerance_px: f32) -> Vec<Motion> {
    let plain = || {
        features
            .iter()
            .map(|f| Motion::of(&f.positions, tolerance_px))
            .collect()
    };
    let n = features.len();
    let frames = features.first().map_or(0, |f| f.positions.len());
    if n < 3 || frames < 2 || tolerance_px.is_nan() || tolerance_px <= 0.0 {
        return plain();
    }
    let tol = tolerance_px as f64;
    let p = |i: usize, k: usize| {
        let q = features[i].positions[k];
        [q[0] as f64, q[1] as f64]
    };
    // Rigid motion per frame from frame 0: (cos, sin, tx, ty).
    type Motion2 = Vec<[f64; 4]>;
    let carry = |m: &[f64; 4], q: [f64; 2]| {
        [
            m[0] * q[0] - m[1] * q[1] + m[2],
            m[1] * q[0] + m[0] * q[1] + m[3],
        ]
    };
    let inliers = |m: &Motion2| -> Vec<u32> {
        (0..n as u32)
            .filter(|&i| {
                let i = i as usize;
                let q0 = p(i, 0);
                (1..frames).all(|k| {
                    let c = carry(&m[k], q0);
                    let q = p(i, k);
                    (c[0] - q[0]).hypot(c[1] - q[1]) <= tol
                })
            })
            .collect()
    };
    let from_pair = |a: usize, b: usize| -> Motion2 {
        let (a0, b0) = (p(a, 0), p(b, 0));
        let v0 = [b0[0] - a0[0], b0[1] - a0[1]];
        (0..frames)
            .map(|k| {
                let (ak, bk) = (p(a, k), p(b, k));
                let vk = [bk[0] - ak[0], bk[1] - ak[1]];
                let th = (v0[0] * vk[1] - v0[1] * vk[0]).atan2(v0[0] * vk[0] + v0[1] * vk[1]);
                let (sn, cs) = th.sin_cos();
                [
                    cs,
                    sn,
                    ak[0] - (cs * a0[0] - sn * a0[1]),
                    ak[1] - (sn * a0[0] + cs * a0[1]),
                ]
            })
            .collect()
    };
    // Hypotheses: feature i with the one half the list away, for evenly spaced i.
    let mut best: Vec<u32> = Vec::new();
    let step = (n / BACKGROUND_HYPOTHESES).max(1);
    for i in (0..n).step_by(step).take(BACKGROUND_HYPOTHESES) {
        let j = (i + n / 2) % n;
        if i == j || pair_range(&features[i].positions, &features[j].positions) > tolerance_px {
            continue;
        }
        let inl = inliers(&from_pair(i, j));
        if inl.len() > best.len() {
            best = inl;
        }
    }
    if best.len() < 3 {
        return plain();
    }
    let background = rigid_motion(features, &best);
    // Still camera: the motion moves no corner of the features' extent by half the tolerance.
    let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
    for i in 0..n {
        let q = p(i, 0);
        lo = [lo[0].min(q[0]), lo[1].min(q[1])];
        hi = [hi[0].max(q[0]), hi[1].max(q[1])];
    }
    let corners = [lo, hi, [lo[0], hi[1]], [hi[0], lo[1]]];
    let still = background.iter().all(|m| {
        corners.iter().all(|&c| {
            let q = carry(m, c);
            (q[0] - c[0]).hypot(q[1] - c[1]) <= 0.5 * tol
        })
    });
    if still {
        return plain();
    }
    (0..n)
        .map(|i| {
            let q0 = p(i, 0);
            let travel = (0..frames)
                .map(|k| {
                    let c = carry(&background[k], q0);
                    let q = p(i, k);
                    (c[0] - q[0]).hypot(c[1] - q[1])
                })
                .fold(0.0f64, f64::max) as f32;
            Motion::from_travel(travel, tolerance_px)
        })
        .collect()
}

/// The least-squares rigid motion (2-D Kabsch) of the features `members` from frame 0 to every
/// frame: per frame `[cos θ, sin θ, tx, ty]`, taking a frame-0 position `p` to `R(θ) p + t`.
/// Empty when `members` is.
pub fn rigid_motion(features: &[FeatureTrack], members: &[u32]) -> Vec<[f64; 4]> {
    let Some(&first) = members.first() else {
        return Vec::new();
    };
    let frames = features[first as usize].positions.len();
    let p = |i: u32, k: usize| {
        let q = features[i as usize].positions[k];
        [q[0] as f64, q[1] as f64]
    };
    let m = members.len() as f64;
    (0..frames)
        .map(|k| {
            let (mut c0, mut ck) = ([0.0f64; 2], [0.0f64; 2]);
            for &i in members {
                let (a, b) = (p(i, 0), p(i, k));
                c0 = [c0[0] + a[0] / m, c0[1] + a[1] / m];
                ck = [ck[0] + b[0] / m, ck[1] + b[1] / m];
            }
            let (mut dt, mut cr) = (0.0, 0.0);
            for &i in members {
                let (a, b) = (p(i, 0), p(i, k));
                let (x, y) = ([a[0] - c0[0], a[1] - c0[1]], [b[0] - ck[0], b[1] - ck[1]]);
                dt += x[0] * y[0] + x[1] * y[1];
                cr += x[0] * y[1] - x[1] * y[0];
            }
            let (sn, cs) = cr.atan2(dt).sin_cos();
            [
                cs,
                sn,
                ck[0] - (cs * c0[0] - sn * c0[1]),
                ck[1] - (sn * c0[0] + cs * c0[1]),
            ]
        })
        .collect()
}

/// Features whose motion is fitted around each feature (see [`LocalMotion`]).
pub const LOCAL_NEIGHBOURS: usize = 8;

/// The rigid motion of a feature's neighbourhood: the least-squares rotation and translation, per
/// frame, of the feature and its nearest neighbours that keep a constant distance to it.
///
/// The distance test constrains one degree of freedom of a pair's relative motion; a coincidence
/// (one feature moving on a circle about the other, a feature near a hinge and one on the other
/// link) passes it. A rigid pair also moves *with* each other's neighbourhood: the motion fitted
/// around `i` carries `j` to where `j` is seen, in every frame. The allowance grows with the
/// lever `d / r` (distance to `j` over the neighbourhood's radius), since a rotation measured on a
/// small patch is extrapolated to `j`. A feature with fewer than two constant-distance neighbours
/// has no local motion and no edges: it is noise.
#[derive(Clone, Debug)]
pub struct LocalMotion {
    /// Neighbourhood centroid per frame.
    centroid: Vec<[f32; 2]>,
    /// (cos, sin) of the rotation from frame 0, per frame.
    rotation: Vec<[f32; 2]>,
    /// RMS radius of the neighbourhood in frame 0.
    radius: f32,
}

impl LocalMotion {
    fn of(features: &[FeatureTrack], i: usize, tol: f32) -> Option<LocalMotion> {
        let p = features[i].positions[0];
        let mut cand: Vec<(f32, usize)> = (0..features.len())
            .filter(|&j| j != i)
            .map(|j| {
                let q = features[j].positions[0];
                ((p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2), j)
            })
            .collect();
        cand.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
        let mut members = vec![i];
        for &(_, j) in &cand {
            if members.len() > LOCAL_NEIGHBOURS {
                break;
            }
            if pair_range(&features[i].positions, &features[j].positions) <= tol {
                members.push(j);
            }
        }
        // A neighbour may keep its distance to `i` and still not move with it (a feature drifting
        // along the circle about `i`, one across a hinge close to it): least squares would follow
        // it. Refit without the member the fit carries worst until every member is carried within
        // the tolerance.
        loop {
            if members.len() < 3 {
                return None;
            }
            let fit = LocalMotion::fit(features, &members);
            let worst = members
                .iter()
                .enumerate()
                .skip(1)
                .map(|(k, &j)| (fit.carry_error(&features[j].positions), k))
                .max_by(|a, b| a.0.total_cmp(&b.0).then(b.1.cmp(&a.1)));
            match worst {
                Some((e, k)) if e > tol => {
                    members.remove(k);
                }
                _ => return Some(fit),
            }
        }
    }

    /// The least-squares rigid motion (rotation and translation per frame) of `members`.
    fn fit(features: &[FeatureTrack], members: &[usize]) -> LocalMotion {
        let frames = features[members[0]].positions.len();
        let m = members.len() as f32;
        let centre = |t: usize| {
            let (sx, sy) = members.iter().fold((0.0, 0.0), |a, &k| {
                (
                    a.0 + features[k].positions[t][0],
                    a.1 + features[k].positions[t][1],
                )
            });
            [sx / m, sy / m]
        };
        let c0 = centre(0);
        let radius = (members
            .iter()
            .map(|&k| {
                let q = features[k].positions[0];
                (q[0] - c0[0]).powi(2) + (q[1] - c0[1]).powi(2)
            })
            .sum::<f32>()
            / m)
            .sqrt();
        let mut centroid = Vec::with_capacity(frames);
        let mut rotation = Vec::with_capacity(frames);
        for t in 0..frames {
            let ct = centre(t);
            let (mut sxx, mut sxy) = (0.0f32, 0.0f32);
            for &k in members {
                let a = features[k].positions[0];
                let b = features[k].positions[t];
                let (ax, ay) = (a[0] - c0[0], a[1] - c0[1]);
                let (bx, by) = (b[0] - ct[0], b[1] - ct[1]);
                sxx += ax * bx + ay * by;
                sxy += ax * by - ay * bx;
            }
            let norm = (sxx * sxx + sxy * sxy).sqrt();
            rotation.push(if norm > 0.0 {
                [sxx / norm, sxy / norm]
            } else {
                [1.0, 0.0]
            });
            centroid.push(ct);
        }
        LocalMotion {
            centroid,
            rotation,
            radius,
        }
    }

    /// Largest distance, over frames, between where this motion carries `q`'s frame-0 position
    /// and where `q` is seen.
    fn carry_error(&self, q: &[[f32; 2]]) -> f32 {
        let c0 = self.centroid[0];
        let (dx, dy) = (q[0][0] - c0[0], q[0][1] - c0[1]);
        let mut worst = 0.0f32;
        for (t, qt) in q.iter().enumerate() {
            let [c, s] = self.rotation[t];
            let ct = self.centroid[t];
            let px = ct[0] + c * dx - s * dy;
            let py = ct[1] + s * dx + c * dy;
            worst = worst.max((px - qt[0]).hypot(py - qt[1]));
        }
        worst
    }

    fn agree(
        local: &[Option<LocalMotion>],
        features: &[FeatureTrack],
        i: usize,
        j: usize,
        tol: f32,
    ) -> bool {
        let (Some(li), Some(lj)) = (&local[i], &local[j]) else {
            return false;
        };
        let (pi, pj) = (&features[i].positions, &features[j].positions);
        let d = (pi[0][0] - pj[0][0]).hypot(pi[0][1] - pj[0][1]);
        let allow = |l: &LocalMotion| tol * (1.0 + d / l.radius.max(tol));
        li.carry_error(pj) <= allow(li) && lj.carry_error(pi) <= allow(lj)
    }
}

/// Build the distance graph of a track set.
pub fn build_graph(tracks: &TrackSet, params: &GraphParams) -> Result<DistanceGraph, GraphError> {
    if !(params.noise_multiple.is_finite() && params.noise_multiple > 0.0) {
        return Err(GraphError::BadParams(format!(
            "noise_multiple must be positive, got {}",
            params.noise_multiple
        )));
    }
    if let Some(t) = params.tolerance_px {
        if !(t.is_finite() && t >= 0.0) {
            return Err(GraphError::BadParams(format!(
                "tolerance must be a non-negative number of pixels, got {t}"
            )));
        }
    }
    let complete = tracks.complete();
    let features: Vec<FeatureTrack> = complete
        .iter()
        .map(|t| FeatureTrack {
            id: t.id,
            positions: t.positions.clone(),
        })
        .collect();
    let dropped_features = (tracks.tracks.len() - complete.len()) as u32;
    // Too little evidence is an answer, not an error: a scene of one frame (or none) shows no
    // motion, so no distance is known to stay constant and there is no edge (every pair would
    // pass the distance test over a single frame). The later stages carry the empty result
    // through, and the model says why it has no structure.
    if tracks.frames < 2 {
        return Ok(DistanceGraph {
            width: tracks.header.width,
            height: tracks.header.height,
            frames: tracks.frames,
            features,
            edges: Vec::new(),
            tolerance: Tolerance {
                tolerance_px: params.tolerance_px.unwrap_or(params.min_tolerance_px),
                jitter_px: 0.0,
                neighbour_range_px: 0.0,
                method: "none".into(),
            },
            dropped_features,
            bridged: Vec::new(),
            partial: Vec::new(),
        });
    }
    // Fewer than two features need no special case: they have no pair, hence no edge.
    let tolerance = match params.tolerance_px {
        Some(t) => Tolerance {
            tolerance_px: t,
            jitter_px: f32::NAN,
            neighbour_range_px: f32::NAN,
            method: "fixed".into(),
        },
        None => derive_tolerance(&features, tracks.header.width, tracks.header.height, params),
    };
    // NaN is not serialisable as a meaningful measurement; keep files finite.
    let tolerance = Tolerance {
        jitter_px: if tolerance.jitter_px.is_finite() {
            tolerance.jitter_px
        } else {
            0.0
        },
        neighbour_range_px: if tolerance.neighbour_range_px.is_finite() {
            tolerance.neighbour_range_px
        } else {
            0.0
        },
        ..tolerance
    };
    let tol = tolerance.tolerance_px;
    // Partial tracks that one rigid group of complete ones carries join them (`bridge`); the
    // tolerance above comes from the complete tracks alone.
    let mut bridged = Vec::new();
    let mut features = features;
    if params.bridge {
        let found = crate::bridge::bridge_tracks(tracks, &features, tol);
        for (f, span) in found {
            features.push(f);
            bridged.push(span);
        }
        features.sort_by_key(|f| f.id);
        bridged.sort_by_key(|b| b.id);
    }
    let dropped_features = dropped_features - bridged.len() as u32;
    let n = features.len();
    let motion: Vec<Motion> = motions(&features, tol);
    let local: Vec<Option<LocalMotion>> = (0..n)
        .into_par_iter()
        .map(|i| LocalMotion::of(&features, i, tol))
        .collect();
    let edges: Vec<[u32; 2]> = (0..n)
        .into_par_iter()
        .flat_map_iter(|i| {
            let a = &features[i].positions;
            let (features, motion, local) = (&features, &motion, &local);
            (i + 1..n)
                .filter(move |&j| {
                    motion[i].compatible(motion[j])
                        && pair_range(a, &features[j].positions) <= tol
                        && LocalMotion::agree(local, features, i, j, tol)
                })
                .map(move |j| [i as u32, j as u32])
        })
        .collect();
    // The partial vertices follow, without edges (`DistanceGraph::partial`).
    let mut partial = Vec::new();
    if params.partial {
        let last = tracks.frames as usize;
        for t in &tracks.tracks {
            let seen = t.positions.len();
            if t.first_frame != 0
                || seen >= last
                || seen < crate::MIN_PARTIAL_FRAMES as usize
                || bridged.iter().any(|b| b.id == t.id)
            {
                continue;
            }
            let mut positions = t.positions.clone();
            positions.resize(last, t.positions[seen - 1]);
            features.push(FeatureTrack {
                id: t.id,
                positions,
            });
            partial.push(seen as u32);
        }
    }
    Ok(DistanceGraph {
        width: tracks.header.width,
        height: tracks.header.height,
        frames: tracks.frames,
        features,
        edges,
        tolerance,
        dropped_features,
        bridged,
        partial,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use articulate_traj::{FrameRecord, TrackHeader, TrackPoint, TrackSetBuilder};

    /// Deterministic pseudo-noise in [-1, 1].
    fn noise(i: u32, f: u32, c: u32) -> f32 {
        let mut x = (i as u64) << 40 ^ (f as u64) << 20 ^ c as u64;
        x = x.wrapping_mul(0x9E37_79B9_7F4A_7C15);
        x ^= x >> 31;
        x = x.wrapping_mul(0xBF58_476D_1CE4_E5B9);
        x ^= x >> 29;
        (x % 20001) as f32 / 10000.0 - 1.0
    }

    /// Two bodies: a static background grid and a rotating "blade", `scale` sizes the blade.
    fn scene(scale: f32, amp: f32) -> (TrackSet, Vec<usize>) {
        let mut b = TrackSetBuilder::new(TrackHeader::new(640, 480, "t"));
        let mut labels = Vec::new();
        let mut base = Vec::new();
        for gx in 0..10 {
            for gy in 0..6 {
                base.push(([20.0 + 60.0 * gx as f32, 20.0 + 70.0 * gy as f32], 0));
            }
        }
        for k in 0..30 {
            let r = scale * (0.2 + 0.8 * k as f32 / 30.0);
            let a = k as f32 * 0.7;
            base.push((
                [
                    320.0 + r * a.cos() * 0.3,
                    240.0 + r * a.sin() * 0.3 + r * 0.5,
                ],
                1,
            ));
        }
        for (_, l) in &base {
            labels.push(*l);
        }
        for f in 0..40u32 {
            let th = 0.01 * f as f32;
            let pts = base
                .iter()
                .enumerate()
                .map(|(i, (p, l))| {
                    let (x, y) = if *l == 0 {
                        (p[0], p[1])
                    } else {
                        let (dx, dy) = (p[0] - 320.0, p[1] - 240.0);
                        (
                            320.0 + th.cos() * dx - th.sin() * dy + f as f32,
                            240.0 + th.sin() * dx + th.cos() * dy,
                        )
                    };
                    TrackPoint::tracked(
                        i as u32,
                        x + amp * noise(i as u32, f, 0),
                        y + amp * noise(i as u32, f, 1),
                    )
                })
                .collect();
            b.push(&FrameRecord {
                frame: f,
                points: pts,
            })
            .unwrap();
        }
        (b.build(), labels)
    }

    #[test]
    fn a_derived_tolerance_is_a_multiple_of_its_rigid_pair_range_and_a_fixed_one_is_its_own() {
        let (tracks, _) = scene(100.0, 0.1);
        let params = GraphParams::default();
        let g = build_graph(&tracks, &params).unwrap();
        let r = g.tolerance.rigid_pair_range_px(g.frames);
        assert!(
            r > 0.0 && r <= g.tolerance.tolerance_px,
            "{r} {:?}",
            g.tolerance
        );
        // Unclamped, the tolerance is `noise_multiple` of it.
        if g.tolerance.tolerance_px > params.min_tolerance_px {
            assert!((params.noise_multiple * r - g.tolerance.tolerance_px).abs() < 1e-4);
        }
        let fixed = GraphParams {
            tolerance_px: Some(2.5),
            ..GraphParams::default()
        };
        let g = build_graph(&tracks, &fixed).unwrap();
        assert_eq!(g.tolerance.rigid_pair_range_px(g.frames), 2.5);
    }

    #[test]
    fn edges_join_exactly_rigid_pairs_at_any_scale() {
        for &(scale, amp) in &[(100.0, 0.1), (300.0, 0.1), (100.0, 0.25), (300.0, 0.25)] {
            let (tracks, labels) = scene(scale, amp);
            let g = build_graph(&tracks, &GraphParams::default()).unwrap();
            g.validate().unwrap();
            let n = labels.len();
            let mut same = 0;
            let mut cross = 0;
            for &[a, b] in &g.edges {
                if labels[a as usize] == labels[b as usize] {
                    same += 1
                } else {
                    cross += 1
                }
            }
            let same_pairs: usize = (0..n)
                .flat_map(|i| (i + 1..n).map(move |j| (i, j)))
                .filter(|&(i, j)| labels[i] == labels[j])
                .count();
            assert!(
                same as f64 >= 0.9 * same_pairs as f64,
                "scale {scale} amp {amp}: {same}/{same_pairs} rigid pairs joined, tol {:?}",
                g.tolerance
            );
            // Coincidentally constant distances between bodies exist (a point moving on a circle
            // about another); they must stay rare, and clustering cuts them.
            let cross_pairs = n * (n - 1) / 2 - same_pairs;
            assert!(
                (cross as f64) <= 0.10 * cross_pairs as f64,
                "scale {scale} amp {amp}: {cross}/{cross_pairs} cross edges, tol {:?}",
                g.tolerance
            );
        }
    }

    #[test]
    fn a_neighbour_that_keeps_its_distance_but_not_the_motion_does_not_cut_edges() {
        // A thin link turning 0.6 rad about (100, 240) while sliding right: a compact group of
        // features at its root and a row out to its tip 110 px away. Three features next to the
        // root feature 0 follow it without turning (texture of the table at the link's outline,
        // dragged along): their distance to feature 0 stays constant, so they are among its
        // nearest constant-distance neighbours, but they do not move with the link.
        let pivot = [100.0f32, 240.0];
        let mut local: Vec<[f32; 2]> = Vec::new();
        for k in 0..6 {
            local.push([10.0 + 7.0 * (k / 2) as f32, -4.0 + 8.0 * (k % 2) as f32]);
        }
        for k in 0..8 {
            local.push([40.0 + 10.0 * k as f32, (k % 3) as f32 - 1.0]);
        }
        let pose = |f: usize, q: [f32; 2]| {
            let th = 0.6 * f as f32 / 39.0;
            let (sn, cs) = th.sin_cos();
            [
                pivot[0] + cs * q[0] - sn * q[1] + 0.5 * f as f32,
                pivot[1] + sn * q[0] + cs * q[1],
            ]
        };
        let mut features: Vec<FeatureTrack> = local
            .iter()
            .enumerate()
            .map(|(i, &q)| FeatureTrack {
                id: i as u32,
                positions: (0..40).map(|f| pose(f, q)).collect(),
            })
            .collect();
        for (k, off) in [[-3.0f32, -5.0], [-5.0, 3.0], [2.0, -6.0]]
            .into_iter()
            .enumerate()
        {
            let positions = (0..40)
                .map(|f| {
                    let p = features[0].positions[f];
                    [p[0] + off[0], p[1] + off[1]]
                })
                .collect();
            features.push(FeatureTrack {
                id: 100 + k as u32,
                positions,
            });
        }
        let mut b = TrackSetBuilder::new(TrackHeader::new(640, 480, "t"));
        for f in 0..40u32 {
            b.push(&FrameRecord {
                frame: f,
                points: features
                    .iter()
                    .map(|t| {
                        let p = t.positions[f as usize];
                        TrackPoint::tracked(t.id, p[0], p[1])
                    })
                    .collect(),
            })
            .unwrap();
        }
        let params = GraphParams {
            tolerance_px: Some(1.0),
            ..GraphParams::default()
        };
        let g = build_graph(&b.build(), &params).unwrap();
        let n = local.len() as u32;
        let missing: Vec<[u32; 2]> = (0..n)
            .flat_map(|i| (i + 1..n).map(move |j| [i, j]))
            .filter(|e| !g.edges.contains(e))
            .collect();
        assert!(
            missing.is_empty(),
            "link pairs without an edge: {missing:?}"
        );
    }

    #[test]
    fn too_little_data_gives_an_empty_graph() {
        // One frame: the features are kept, but no distance was seen to stay constant.
        let mut b = TrackSetBuilder::new(TrackHeader::new(10, 10, "t"));
        b.push(&FrameRecord {
            frame: 0,
            points: vec![
                TrackPoint::tracked(0, 1.0, 1.0),
                TrackPoint::tracked(1, 5.0, 1.0),
            ],
        })
        .unwrap();
        let g = build_graph(&b.build(), &GraphParams::default()).unwrap();
        g.validate().unwrap();
        assert_eq!((g.frames, g.features.len(), g.edges.len()), (1, 2, 0));
        assert_eq!(g.tolerance.method, "none");
        // No frame and no feature at all.
        let g = build_graph(
            &TrackSetBuilder::new(TrackHeader::new(10, 10, "t")).build(),
            &GraphParams::default(),
        )
        .unwrap();
        g.validate().unwrap();
        assert!(g.features.is_empty() && g.edges.is_empty());
        // Two frames, one feature: no pair, no edge.
        let mut b = TrackSetBuilder::new(TrackHeader::new(10, 10, "t"));
        for f in 0..2 {
            b.push(&FrameRecord {
                frame: f,
                points: vec![TrackPoint::tracked(0, 1.0, 1.0)],
            })
            .unwrap();
        }
        let g = build_graph(&b.build(), &GraphParams::default()).unwrap();
        assert_eq!((g.features.len(), g.edges.len()), (1, 0));
    }

    /// A background grid seen by a camera that drifts `drift` px (and turns a little) over 40
    /// frames, and a small body sliding across it.
    fn drifting(drift: f32) -> Vec<FeatureTrack> {
        let mut out = Vec::new();
        let mut id = 0;
        for gx in 0..12 {
            for gy in 0..8 {
                let p0 = [20.0 + 50.0 * gx as f32, 20.0 + 55.0 * gy as f32];
                let positions = (0..40)
                    .map(|f| {
                        let e = f as f32 / 39.0;
                        let th = 0.0008 * drift * e;
                        let (sn, cs) = th.sin_cos();
                        [
                            cs * p0[0] - sn * p0[1] + drift * e,
                            sn * p0[0] + cs * p0[1] + 0.5 * drift * e,
                        ]
                    })
                    .collect();
                out.push(FeatureTrack { id, positions });
                id += 1;
            }
        }
        for k in 0..6 {
            let p0 = [300.0 + 6.0 * k as f32, 200.0 + 4.0 * (k % 2) as f32];
            let positions = (0..40).map(|f| [p0[0] + f as f32, p0[1]]).collect();
            out.push(FeatureTrack { id, positions });
            id += 1;
        }
        out
    }

    #[test]
    fn a_drifting_camera_leaves_the_background_one_static_class() {
        // Drift of 2.5 px against a 1 px tolerance: measured from frame 0, the grid's features
        // travel 2.5-3.3 px (none static); measured from the background's motion, all are still.
        let f = drifting(2.5);
        let plain: Vec<Motion> = f.iter().map(|t| Motion::of(&t.positions, 1.0)).collect();
        assert!(plain[..96].iter().all(|m| *m != Motion::Static));
        let m = motions(&f, 1.0);
        assert!(m[..96].iter().all(|m| *m == Motion::Static), "{m:?}");
        assert!(m[96..].iter().all(|m| *m == Motion::Moving));
        // A drift of about the tolerance splits the grid when measured from frame 0 (the case the
        // compensation exists for) ...
        let f = drifting(0.8);
        let plain: Vec<Motion> = f.iter().map(|t| Motion::of(&t.positions, 1.0)).collect();
        let still = plain[..96].iter().filter(|m| **m == Motion::Static).count();
        assert!(still > 0 && still < 96, "{still}");
        assert!(motions(&f, 1.0)[..96].iter().all(|m| *m == Motion::Static));
        // ... and a still camera gives exactly the plain classes.
        let f = drifting(0.0);
        let plain: Vec<Motion> = f.iter().map(|t| Motion::of(&t.positions, 1.0)).collect();
        assert_eq!(motions(&f, 1.0), plain);
    }
}
