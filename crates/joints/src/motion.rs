//! One planar relative motion classified directly, without features: a sequence of poses of the
//! moving part (`x, y, yaw`), or the path of a single point on it (`x, y`).
//!
//! This is the pair analysis of [`find_joints`](crate::find_joints) for data that come as the
//! motion itself rather than as tracked features — a marker's pose or a handle's position logged
//! in a fixed frame. The reference is that fixed frame, so its own motion is known (none) and the
//! models are those of the pipeline without the reference body's per-frame pose:
//!
//! | model     | poses: `(p_t, yaw_t)` predicted as                | k (poses) | point path: `p_t` as   | k (path) |
//! |-----------|---------------------------------------------------|-----------|------------------------|----------|
//! | rigid     | `p_t = m`, `yaw_t = φ`                            | 3         | `p_t = m`              | 2        |
//! | revolute  | `p_t = c + R(ψ_t) v`, `yaw_t = ψ_t`               | F + 4     | on a circle `(c, r)`   | F + 3    |
//! | prismatic | `p_t = a + s_t u(α)`, `yaw_t = φ`                 | F + 3     | on a line `(a, α)`     | F + 2    |
//! | free      | anything                                          | 3F        | anything               | 2F       |
//!
//! The pose models are the pipeline's relative-transform families (`crate::fit`) with the
//! reference's `3F` pose parameters dropped, so the differences between the parameter counts —
//! which are all BIC sees — are the pipeline's: revolute − prismatic = 1, prismatic − rigid = F,
//! free − prismatic = 2F − 3. A point has no orientation, so a point path is a **reduced test**:
//! the relative orientation `φ` and the turn of the moving part are unobservable (one parameter
//! fewer in every joint model, and the straight-arc rule sees no turn: it tests the sagitta only).
//! For poses the straight-arc rule's turn is the fitted revolute's rotation range at the yaw scale
//! ℓ (below), not the observed yaw range, which one pose's noise inflates.
//! "Stationary" (neither part moved) is not a separate model here: with a fixed reference it is
//! the rigid model, whose relation is reported as [`Relation::Rigid`] ("no relative motion").
//!
//! Decision, exactly as in the pipeline (the same code): `BIC = RSS/σ² + k·ln N`
//! ([`MotionParams::penalty`] multiplies `k·ln N`), `N` the number of observed coordinates (3 per
//! pose, 2 per point), plus the pivot prior on the revolute score (a Gaussian about the centroid of
//! what is observed — here the path of the moving part, the only geometry there is — with
//! [`MotionParams::pivot_prior_scale`] times its RMS radius as standard deviation), the
//! straight-arc rule (sagitta `L²/8R` below σ and turn below 3σ: the revolute model is set aside),
//! the smallest score wins, confidence = posterior probability `exp(−BIC/2)/Σ exp(−BIC_j/2)`, and the
//! BIC margin to the runner-up.
//!
//! # Units and noise
//!
//! Positions are in any length unit (the Sturm logs: metres); the results are in the same unit.
//! Every term of the decision is scale free once σ is in that unit, so nothing depends on the unit.
//! The pipeline measures σ as the residual per degree of freedom of its most general fitted model
//! (each body's own rigid motion). Here the most general model (free) fits exactly, so the rule
//! is the next one down: **σ² is the residual per degree of freedom of the best-fitting joint
//! model**, `min over rigid, prismatic, revolute of RSS/(N − k)`. The errors of a real sensor
//! persist over samples (a handle's grip shifts, a calibration bends the path), so a noise
//! measured on sample-to-sample jitter would understate the misfit of even the right model and
//! reject every model for "free"; measured on the best fit, σ includes what no joint explains, and
//! the decision asks whether a model's extra parameter buys more than its price relative to that
//! (an F-test-like comparison). A consequence: "free" (not connected) never wins, so this is a
//! test of which joint, not of whether there is one. A fixed σ can be given instead
//! ([`MotionParams::noise`]). The floor is `1e-9` × the path's RMS radius (exact synthetic data).
//!
//! Poses mix a length and an angle. Their residual is `|Δp|² + ℓ²·Δyaw²`, i.e. the yaw noise is
//! taken as `σ/ℓ`; the **yaw scale ℓ is the ratio of the sample-to-sample jitters** of position
//! (per coordinate) and yaw, each the RMS second difference over √6 (a white noise `σ` gives
//! second differences of RMS `σ√6`; a smooth motion adds little). ℓ is a ratio, so a persistent
//! error common to both channels cancels; ℓ is also the moving part's radius of gyration in the
//! straight-arc rule (a turn of `Δyaw` moves it by `ℓ·Δyaw`) and in the largest relative
//! displacement.
//!
//! ```
//! use articulate_joints::motion::{classify_path, classify_poses, MotionParams};
//! use articulate_joints::Relation;
//! // A handle 0.4 m from a hinge at the origin, turned by 80°, with ±0.5 mm of deterministic noise.
//! let jitter = |i: usize| 5e-4 * ((i * 7919 % 13) as f64 / 6.0 - 1.0);
//! let poses: Vec<[f64; 3]> = (0..60)
//!     .map(|i| {
//!         let a = 1.4 * i as f64 / 59.0;
//!         [0.4 * a.cos() + jitter(i), 0.4 * a.sin() + jitter(i + 3), a + 2.0 * jitter(i + 5)]
//!     })
//!     .collect();
//! let fit = classify_poses(&poses, &MotionParams::default()).unwrap();
//! assert_eq!(fit.relation, Relation::Revolute);
//! assert!((fit.revolute.radius - 0.4).abs() < 0.005);
//! assert!(fit.confidence > 0.99);
//! // The same motion seen as the handle's path only (the reduced test).
//! let path: Vec<[f64; 2]> = poses.iter().map(|p| [p[0], p[1]]).collect();
//! let fit = classify_path(&path, &MotionParams::default()).unwrap();
//! assert_eq!(fit.relation, Relation::Revolute);
//! assert!(fit.revolute.centre[0].abs() < 0.005 && fit.revolute.centre[1].abs() < 0.005);
//! ```

use serde::{Deserialize, Serialize};

use crate::geom::*;
use crate::pair::{
    bic_scores, decide, pivot_prior, principal_angle, range_of, straight_arc, Decision,
};
use crate::{JointParams, JointsError, ModelScores, Relation};

/// Parameters of the direct classification (the pipeline's conventions, see the module docs).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct MotionParams {
    /// A fixed noise σ per position coordinate, in the input's length unit, instead of the one
    /// derived from the data.
    pub noise: Option<f64>,
    /// Multiplier of the BIC penalty `k·ln N` (1 = BIC); as [`JointParams::penalty`].
    pub penalty: f64,
    /// Standard deviation of the pivot prior in RMS radii of the observed path; as
    /// [`JointParams::pivot_prior_scale`].
    pub pivot_prior_scale: f64,
    /// Iteration limit of each Levenberg–Marquardt fit; as [`JointParams::max_iterations`].
    pub max_iterations: u32,
}

impl Default for MotionParams {
    /// The pipeline's defaults ([`JointParams::default`]), the noise derived from the data.
    fn default() -> Self {
        MotionParams::from_joint_params(&JointParams::default())
    }
}

impl MotionParams {
    /// The pipeline's parameters that apply here (penalty, pivot prior, iterations). Its noise
    /// settings are in pixels and do not carry over: the noise is derived from the data.
    pub fn from_joint_params(p: &JointParams) -> Self {
        MotionParams {
            noise: None,
            penalty: p.penalty,
            pivot_prior_scale: p.pivot_prior_scale,
            max_iterations: p.max_iterations,
        }
    }

    fn check(&self) -> Result<(), JointsError> {
        let bad = |m: String| Err(JointsError::BadParams(m));
        if let Some(n) = self.noise {
            if !(n.is_finite() && n > 0.0) {
                return bad(format!("noise must be a positive number, got {n}"));
            }
        }
        if !(self.penalty.is_finite() && self.penalty > 0.0) {
            return bad(format!("penalty must be positive, got {}", self.penalty));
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
        Ok(())
    }
}

/// What was observed of the moving part.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Observation {
    /// Its pose (position and yaw) in every sample.
    Poses,
    /// The position of one point on it: the reduced test.
    Path,
}

/// The revolute fit (computed whatever the decision).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RevoluteFit {
    /// Pivot (input units and frame).
    pub centre: [f64; 2],
    /// Distance of the observed point (the pose's origin, or the path's point) from the pivot.
    pub radius: f64,
    /// Range of the fitted rotation about the pivot (radians).
    pub angle_range_rad: f64,
    /// RMS position residual per sample (input units).
    pub rms: f64,
    /// The pivot prior's term added to the revolute BIC.
    pub prior_penalty: f64,
}

/// The prismatic fit (computed whatever the decision).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PrismaticFit {
    /// A point on the axis: the first sample projected onto it.
    pub point: [f64; 2],
    /// Unit axis direction (positive = direction of the largest displacement from the first
    /// sample).
    pub axis: [f64; 2],
    /// Range of the translation along the axis (input units).
    pub range: f64,
    /// RMS position residual per sample (distance off the axis; input units).
    pub rms: f64,
}

/// The decision and the evidence behind it, as the pipeline reports a pair ([`PairEvidence`](crate::PairEvidence)).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct MotionFit {
    /// Poses or a point path.
    pub observation: Observation,
    /// The decision: rigid (no relative motion), revolute, prismatic, or — never in practice with
    /// the derived noise — disconnected.
    pub relation: Relation,
    /// Posterior probability of the decision, in [0, 1].
    pub confidence: f64,
    /// BIC of the runner-up minus BIC of the winner (≥ 0).
    pub bic_margin: f64,
    /// BIC per model (the revolute one with the pivot prior; `stationary` is +∞: not a model
    /// here, see the module docs).
    pub bic: ModelScores,
    /// Posterior model probabilities (sum to 1).
    pub posterior: ModelScores,
    /// Residual sum of squares per model (input units squared; for poses `|Δp|² + ℓ²Δyaw²`).
    pub rss: ModelScores,
    /// Free parameters per model.
    pub parameters: ModelScores<u32>,
    /// Number of observed coordinates `N`.
    pub observations: u64,
    /// Number of samples `F`.
    pub samples: u32,
    /// The noise σ used, per position coordinate (input units).
    pub noise: f64,
    /// Poses: the yaw scale ℓ (input units per radian; the yaw noise is `σ/ℓ`).
    pub yaw_scale: Option<f64>,
    /// Largest displacement of the moving part between two samples (poses: including the turn,
    /// at radius ℓ).
    pub relative_motion: f64,
    /// Poses: range of the observed yaw since the first sample (radians).
    pub yaw_range_rad: Option<f64>,
    /// The revolute fit.
    pub revolute: RevoluteFit,
    /// The prismatic fit.
    pub prismatic: PrismaticFit,
    /// `(sagitta, turn)` when the straight-arc rule set the revolute model aside.
    pub straight_arc: Option<[f64; 2]>,
    /// Why the revolute model was set aside, if it was (empty otherwise).
    pub note: String,
}

/// Classify a sequence of planar poses `[x, y, yaw]` (yaw in radians, any branch: it is
/// unwrapped) of the moving part in a fixed frame. At least 4 samples.
pub fn classify_poses(poses: &[[f64; 3]], params: &MotionParams) -> Result<MotionFit, JointsError> {
    params.check()?;
    check_samples(poses.iter().map(|p| &p[..]), poses.len())?;
    let pts: Vec<P2> = poses.iter().map(|p| [p[0], p[1]]).collect();
    let yaw = unwrap(&poses.iter().map(|p| p[2]).collect::<Vec<_>>());
    Ok(classify(&pts, Some(&yaw), params))
}

/// Classify the planar path `[x, y]` of one point on the moving part in a fixed frame: circle
/// (revolute) versus line (prismatic) versus still (rigid). A point has no orientation, so this
/// is a reduced test (see the module docs). At least 4 samples.
pub fn classify_path(points: &[[f64; 2]], params: &MotionParams) -> Result<MotionFit, JointsError> {
    params.check()?;
    check_samples(points.iter().map(|p| &p[..]), points.len())?;
    Ok(classify(points, None, params))
}

fn check_samples<'a>(
    mut rows: impl Iterator<Item = &'a [f64]>,
    n: usize,
) -> Result<(), JointsError> {
    if n < 4 {
        return Err(JointsError::InvalidInput(format!(
            "a motion needs at least 4 samples, got {n}"
        )));
    }
    if let Some(i) = rows.position(|r| r.iter().any(|v| !v.is_finite())) {
        return Err(JointsError::InvalidInput(format!(
            "sample {i} has a non-finite coordinate"
        )));
    }
    Ok(())
}

/// RMS second difference over √6 (the noise of a white sequence) of scalar sequences, per
/// component.
fn jitter(values: impl Iterator<Item = [f64; 3]>, dims: usize) -> f64 {
    let v: Vec<[f64; 3]> = values.collect();
    let mut s = 0.0;
    for w in v.windows(3) {
        s += (0..dims)
            .map(|d| (w[2][d] - 2.0 * w[1][d] + w[0][d]).powi(2))
            .sum::<f64>();
    }
    (s / (6.0 * dims as f64 * (v.len() - 2) as f64)).sqrt()
}

fn classify(pts: &[P2], yaw: Option<&[f64]>, params: &MotionParams) -> MotionFit {
    let frames = pts.len();
    let f = frames as f64;
    // Centre on the path's centroid for conditioning; `extent` is its RMS radius.
    let o = centroid(pts);
    let q: Vec<P2> = pts.iter().map(|&p| sub(p, o)).collect();
    let extent = (q.iter().map(|&p| norm2(p)).sum::<f64>() / f).sqrt();
    let tiny = (1e-9 * extent).max(f64::MIN_POSITIVE);
    // The noise floor: exact synthetic data would make every model but the exact one infinitely
    // unlikely. With no motion at all every residual is 0 and any σ will do.
    let noise_floor = if extent > 0.0 { 1e-9 * extent } else { 1.0 };

    // Yaw scale: ratio of the jitters of position (per coordinate) and yaw.
    let ell = yaw.map(|y| {
        let jp = jitter(q.iter().map(|p| [p[0], p[1], 0.0]), 2).max(1e-12 * extent);
        let jy = jitter(y.iter().map(|&a| [a, 0.0, 0.0]), 1).max(1e-12);
        (jp / jy).max(tiny)
    });
    let ell2 = ell.map_or(0.0, |l| l * l);

    // Rigid and prismatic: the least-squares yaw is constant (circular mean, refined).
    let phi = yaw.map(|y| {
        let m = circular_mean(y);
        m + y.iter().map(|&a| wrap(a - m)).sum::<f64>() / f
    });
    let rss_yaw_const = match (yaw, phi) {
        (Some(y), Some(phi)) => ell2 * y.iter().map(|&a| wrap(a - phi).powi(2)).sum::<f64>(),
        _ => 0.0,
    };
    let rss_rigid = q.iter().map(|&p| norm2(p)).sum::<f64>() + rss_yaw_const;
    // Prismatic: total least squares line through the centroid.
    let alpha = principal_angle(&q);
    let u = [alpha.cos(), alpha.sin()];
    let n = perp(u);
    let line_rss: f64 = q.iter().map(|&p| dot(p, n).powi(2)).sum();
    let rss_prismatic = line_rss + rss_yaw_const;

    // Revolute.
    let circle = fit_circle(&q, extent, params.max_iterations);
    let rev = match yaw {
        None => circle.clone(),
        Some(y) => fit_pose_revolute(&q, y, ell2, &circle, extent, params.max_iterations),
    };

    let (n_obs, k) = match yaw {
        Some(_) => (
            3.0 * f,
            ModelScores {
                stationary: 0.0,
                rigid: 3.0,
                revolute: f + 4.0,
                prismatic: f + 3.0,
                free: 3.0 * f,
            },
        ),
        None => (
            2.0 * f,
            ModelScores {
                stationary: 0.0,
                rigid: 2.0,
                revolute: f + 3.0,
                prismatic: f + 2.0,
                free: 2.0 * f,
            },
        ),
    };
    let rss = ModelScores {
        stationary: rss_rigid,
        rigid: rss_rigid,
        revolute: rev.rss,
        prismatic: rss_prismatic,
        free: 0.0,
    };
    let sigma2 = match params.noise {
        Some(s) => s * s,
        None => [
            (rss.rigid, k.rigid),
            (rss.prismatic, k.prismatic),
            (rss.revolute, k.revolute),
        ]
        .iter()
        .filter(|(_, k)| n_obs > *k)
        .map(|(r, k)| r / (n_obs - k))
        .fold(f64::INFINITY, f64::min)
        .max(noise_floor * noise_floor),
    };
    let sigma = sigma2.sqrt();

    let prior_penalty = pivot_prior(
        rev.centre,
        [0.0, 0.0],
        extent.max(noise_floor),
        params.pivot_prior_scale,
    );
    let mut bic = bic_scores(&rss, &k, n_obs, sigma2, params.penalty);
    bic.stationary = f64::INFINITY;
    bic.revolute += prior_penalty;

    // Largest displacement between two samples (poses: the turn moves the part at radius ℓ).
    let mut disp = 0.0f64;
    for i in 0..frames {
        for j in i + 1..frames {
            let mut dd = norm2(sub(q[i], q[j]));
            if let Some(y) = yaw {
                dd += (2.0 - 2.0 * (y[i] - y[j]).cos()) * ell2;
            }
            disp = disp.max(dd);
        }
    }
    let relative_motion = disp.sqrt();
    let yaw_rel: Option<Vec<f64>> = yaw.map(|y| y.iter().map(|a| a - y[0]).collect());
    let yaw_range = yaw_rel.as_ref().map(|y| range_of(y));
    // The turn of the moving part: the fitted revolute's rotation range at radius ℓ. (The
    // pipeline takes the observed relative rotation, which a body's many features average; one
    // pose's yaw carries the full noise, whose range over a few hundred samples alone is 5–6 noise
    // levels, so the observed range would never be "within noise".) A point has no turn.
    let turn = ell.map_or(0.0, |l| rev.angle_range * l);
    let arc = straight_arc(relative_motion, rev.radius.max(tiny), turn, sigma);
    let Decision {
        relation,
        confidence,
        bic_margin,
        posterior,
    } = decide(&bic, arc.is_some());

    // Prismatic result: axis signed toward the largest displacement from the first sample.
    let mut s: Vec<f64> = q.iter().map(|&p| dot(sub(p, q[0]), u)).collect();
    let extreme = s
        .iter()
        .fold(0.0f64, |m, &v| if v.abs() > m.abs() { v } else { m });
    let mut axis = u;
    if extreme < 0.0 {
        axis = scale(axis, -1.0);
        s.iter_mut().for_each(|v| *v = -*v);
    }
    let point = add(scale(u, dot(q[0], u)), o);

    MotionFit {
        observation: if yaw.is_some() {
            Observation::Poses
        } else {
            Observation::Path
        },
        relation,
        confidence,
        bic_margin,
        bic,
        posterior,
        rss,
        parameters: ModelScores {
            stationary: 0,
            rigid: k.rigid as u32,
            revolute: k.revolute as u32,
            prismatic: k.prismatic as u32,
            free: k.free as u32,
        },
        observations: n_obs as u64,
        samples: frames as u32,
        noise: sigma,
        yaw_scale: ell,
        relative_motion,
        yaw_range_rad: yaw_range,
        revolute: RevoluteFit {
            centre: add(rev.centre, o),
            radius: rev.radius,
            angle_range_rad: rev.angle_range,
            rms: (rev.rss_position / f).sqrt(),
            prior_penalty,
        },
        prismatic: PrismaticFit {
            point,
            axis,
            range: range_of(&s),
            rms: (line_rss / f).sqrt(),
        },
        straight_arc: arc.map(|(a, b)| [a, b]),
        note: arc.map_or(String::new(), |(sagitta, turn)| {
            format!(
                "revolute set aside: its arc is straight at the noise level (sagitta {sagitta:.3e}, \
                 turn {turn:.3e}, noise {sigma:.3e})"
            )
        }),
    }
}

/// A revolute fit (centred coordinates).
#[derive(Clone, Debug)]
struct Rev {
    /// Total cost (poses: with the weighted yaw term).
    rss: f64,
    /// The position part of the cost.
    rss_position: f64,
    centre: P2,
    radius: f64,
    angle_range: f64,
}

/// Geometric circle fit, `min Σ (|p − c| − r)²` (the maximum-likelihood revolute path of one
/// point: its per-sample angle is the direction from the centre), by Levenberg–Marquardt from the
/// algebraic (Kåsa) fit and from large circles tangent to the line fit on both sides (a straight
/// path is a circle of infinite radius: the fit must be able to get close to it).
fn fit_circle(q: &[P2], extent: f64, max_iterations: u32) -> Rev {
    let cost = |g: &[f64; 3]| -> f64 {
        q.iter()
            .map(|&p| (norm2(sub(p, [g[0], g[1]])).sqrt() - g[2]).powi(2))
            .sum()
    };
    let mut starts: Vec<[f64; 3]> = Vec::new();
    // Kåsa: x² + y² = 2ax + 2by + c, linear.
    {
        let mut a = [0.0f64; 9];
        let mut b = [0.0f64; 3];
        for &p in q {
            let row = [2.0 * p[0], 2.0 * p[1], 1.0];
            let y = norm2(p);
            for i in 0..3 {
                b[i] += row[i] * y;
                for j in 0..3 {
                    a[i * 3 + j] += row[i] * row[j];
                }
            }
        }
        if solve(&mut a, 3, &mut b, 1) {
            let r2 = b[2] + b[0] * b[0] + b[1] * b[1];
            if r2 > 0.0 && r2.is_finite() {
                starts.push([b[0], b[1], r2.sqrt()]);
            }
        }
    }
    let alpha = principal_angle(q);
    let n = perp([alpha.cos(), alpha.sin()]);
    for d in [10.0, 100.0] {
        for side in [1.0, -1.0] {
            let r = d * extent.max(f64::MIN_POSITIVE);
            let c = scale(n, side * r);
            starts.push([c[0], c[1], r]);
        }
    }
    let mut best: Option<([f64; 3], f64)> = None;
    for s in starts {
        let g = lm(s, &cost, max_iterations, |g, h, rhs| {
            for &p in q {
                let d = sub(p, [g[0], g[1]]);
                let len = norm2(d).sqrt().max(f64::MIN_POSITIVE);
                let r = len - g[2];
                let j = [-d[0] / len, -d[1] / len, -1.0];
                for i in 0..3 {
                    rhs[i] -= j[i] * r;
                    for k in 0..3 {
                        h[i * 3 + k] += j[i] * j[k];
                    }
                }
            }
        });
        let c = cost(&g);
        if c.is_finite() && !matches!(&best, Some(b) if c >= b.1) {
            best = Some((g, c));
        }
    }
    let (g, c) = best.unwrap_or(([0.0, 0.0, 0.0], f64::INFINITY));
    let centre = [g[0], g[1]];
    let angles = unwrap(
        &q.iter()
            .map(|&p| {
                let d = sub(p, centre);
                d[1].atan2(d[0])
            })
            .collect::<Vec<_>>(),
    );
    Rev {
        rss: c,
        rss_position: c,
        centre,
        radius: g[2].abs(),
        angle_range: range_of(&angles.iter().map(|a| a - angles[0]).collect::<Vec<_>>()),
    }
}

/// Levenberg–Marquardt on three global parameters; `normal(g, h, rhs)` accumulates `JᵀJ` and
/// `−Jᵀr` at `g`. Returns the best parameters found.
fn lm(
    mut g: [f64; 3],
    cost: &dyn Fn(&[f64; 3]) -> f64,
    max_iterations: u32,
    normal: impl Fn(&[f64; 3], &mut [f64; 9], &mut [f64; 3]),
) -> [f64; 3] {
    let mut best = cost(&g);
    let mut lambda = 1e-4;
    for _ in 0..max_iterations {
        let mut h = [0.0f64; 9];
        let mut rhs = [0.0f64; 3];
        normal(&g, &mut h, &mut rhs);
        let mut accepted = false;
        for _ in 0..12 {
            let mut a = h;
            let mut b = rhs;
            for i in 0..3 {
                a[i * 3 + i] += lambda * h[i * 3 + i] + 1e-12 * (1.0 + h[i * 3 + i]);
            }
            if !solve(&mut a, 3, &mut b, 1) {
                lambda *= 10.0;
                continue;
            }
            let cand = [g[0] + b[0], g[1] + b[1], g[2] + b[2]];
            let c = cost(&cand);
            if c.is_finite() && c < best {
                let gain = best - c;
                g = cand;
                best = c;
                lambda = (lambda / 4.0).max(1e-12);
                accepted = gain > 1e-12 * best.max(1e-300);
                break;
            }
            lambda *= 8.0;
        }
        if !accepted {
            break;
        }
    }
    g
}

/// Revolute fit to poses: `p_t = c + R(ψ_t) v`, `yaw_t = ψ_t`, cost
/// `Σ |p_t − c − R(ψ_t) v|² + ℓ² (yaw_t − ψ_t)²`, by Levenberg–Marquardt with the per-sample
/// angles eliminated by a Schur complement (as the pipeline's pair fits). Started from the path's
/// circle fit and from the pipeline's linear pivot estimate (`ψ_t = yaw_t`, `(c, v)` by linear
/// least squares, weakly pulled toward the centroid so a motion without rotation still gives a
/// defined start); the better result is kept.
fn fit_pose_revolute(
    q: &[P2],
    yaw: &[f64],
    ell2: f64,
    circle: &Rev,
    extent: f64,
    max_iterations: u32,
) -> Rev {
    let frames = q.len();
    let cost = |g: &[f64; 4], psi: &[f64]| -> (f64, f64) {
        let (c, v) = ([g[0], g[1]], [g[2], g[3]]);
        let mut pos = 0.0;
        let mut ang = 0.0;
        for t in 0..frames {
            pos += norm2(sub(q[t], add(c, rot(psi[t], v))));
            ang += (yaw[t] - psi[t]).powi(2);
        }
        (pos + ell2 * ang, pos)
    };
    let mut starts: Vec<[f64; 4]> = Vec::new();
    // From the circle: v in the moving frame, averaged over samples.
    {
        let c = circle.centre;
        let v = scale(
            q.iter()
                .zip(yaw)
                .fold([0.0, 0.0], |s, (&p, &a)| add(s, rot(-a, sub(p, c)))),
            1.0 / frames as f64,
        );
        starts.push([c[0], c[1], v[0], v[1]]);
    }
    // Linear: p_t = c + R(yaw_t) v.
    {
        let eps = 1e-6 * frames as f64;
        let mut a = [0.0f64; 16];
        let mut b = [0.0f64; 4];
        for (&p, &y) in q.iter().zip(yaw) {
            let (s, co) = y.sin_cos();
            let rows = [[1.0, 0.0, co, -s], [0.0, 1.0, s, co]];
            for (row, &rhs) in rows.iter().zip(&p) {
                for i in 0..4 {
                    b[i] += row[i] * rhs;
                    for j in 0..4 {
                        a[i * 4 + j] += row[i] * row[j];
                    }
                }
            }
        }
        let scale2 = extent.max(f64::MIN_POSITIVE);
        for i in 0..4 {
            a[i * 4 + i] += eps;
        }
        if solve(&mut a, 4, &mut b, 1) && b.iter().all(|v| v.is_finite()) {
            starts.push(b);
        } else {
            starts.push([0.0, 0.0, scale2, 0.0]);
        }
    }
    let mut best: Option<([f64; 4], Vec<f64>, f64, f64)> = None;
    for g0 in starts {
        let (g, psi) = lm_pose(g0, yaw.to_vec(), q, yaw, ell2, &cost, max_iterations);
        let (c, pos) = cost(&g, &psi);
        if c.is_finite() && !matches!(&best, Some(b) if c >= b.2) {
            best = Some((g, psi, c, pos));
        }
    }
    let (g, psi, c, pos) = best.unwrap_or(([0.0; 4], yaw.to_vec(), f64::INFINITY, f64::INFINITY));
    let rel: Vec<f64> = psi.iter().map(|a| a - psi[0]).collect();
    Rev {
        rss: c,
        rss_position: pos,
        centre: [g[0], g[1]],
        radius: (g[2] * g[2] + g[3] * g[3]).sqrt(),
        angle_range: range_of(&rel),
    }
}

/// Total and position cost of a pose revolute fit `(c, v)`, `ψ`.
type PoseCost<'a> = dyn Fn(&[f64; 4], &[f64]) -> (f64, f64) + 'a;

/// Levenberg–Marquardt for [`fit_pose_revolute`]: global `(c, v)`, one angle per sample.
fn lm_pose(
    mut g: [f64; 4],
    mut psi: Vec<f64>,
    q: &[P2],
    yaw: &[f64],
    ell2: f64,
    cost: &PoseCost,
    max_iterations: u32,
) -> ([f64; 4], Vec<f64>) {
    let frames = q.len();
    let mut best = cost(&g, &psi).0;
    let mut lambda = 1e-4;
    let mut hll = vec![0.0f64; frames];
    let mut hlg = vec![[0.0f64; 4]; frames];
    let mut bl = vec![0.0f64; frames];
    for _ in 0..max_iterations {
        let mut hgg = [0.0f64; 16];
        let mut bg = [0.0f64; 4];
        let (c, v) = ([g[0], g[1]], [g[2], g[3]]);
        for t in 0..frames {
            let rv = rot(psi[t], v);
            // Residual = prediction − observation; Jacobians of the prediction.
            let r = sub(add(c, rv), q[t]);
            let ry = psi[t] - yaw[t];
            let jl = perp(rv);
            let jg = [
                [1.0, 0.0],
                [0.0, 1.0],
                rot(psi[t], [1.0, 0.0]),
                rot(psi[t], [0.0, 1.0]),
            ];
            hll[t] = norm2(jl) + ell2;
            bl[t] = -(dot(jl, r) + ell2 * ry);
            for i in 0..4 {
                hlg[t][i] = dot(jl, jg[i]);
                bg[i] -= dot(jg[i], r);
                for j in 0..4 {
                    hgg[i * 4 + j] += dot(jg[i], jg[j]);
                }
            }
        }
        let mut accepted = false;
        for _ in 0..12 {
            // Schur complement of the per-sample blocks (1×1 each).
            let mut s = [0.0f64; 16];
            let mut rhs = bg;
            for i in 0..4 {
                for j in 0..4 {
                    s[i * 4 + j] = hgg[i * 4 + j];
                }
                s[i * 4 + i] += lambda * hgg[i * 4 + i] + 1e-12 * (1.0 + hgg[i * 4 + i]);
            }
            let d: Vec<f64> = hll
                .iter()
                .map(|h| h + lambda * h + 1e-12 * (1.0 + h))
                .collect();
            for t in 0..frames {
                for i in 0..4 {
                    let hi = hlg[t][i] / d[t];
                    rhs[i] -= hi * bl[t];
                    for j in 0..4 {
                        s[i * 4 + j] -= hi * hlg[t][j];
                    }
                }
            }
            if !solve(&mut s, 4, &mut rhs, 1) || rhs.iter().any(|v| !v.is_finite()) {
                lambda *= 10.0;
                continue;
            }
            let cand_g = [g[0] + rhs[0], g[1] + rhs[1], g[2] + rhs[2], g[3] + rhs[3]];
            let cand_psi: Vec<f64> = (0..frames)
                .map(|t| {
                    let dl = (bl[t] - (0..4).map(|i| hlg[t][i] * rhs[i]).sum::<f64>()) / d[t];
                    psi[t] + dl
                })
                .collect();
            let c = cost(&cand_g, &cand_psi).0;
            if c.is_finite() && c < best {
                let gain = best - c;
                g = cand_g;
                psi = cand_psi;
                best = c;
                lambda = (lambda / 4.0).max(1e-12);
                accepted = gain > 1e-12 * best.max(1e-300);
                break;
            }
            lambda *= 8.0;
        }
        if !accepted {
            break;
        }
    }
    (g, psi)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn noise(i: usize) -> f64 {
        // Deterministic, zero-mean-ish, |x| ≤ 1.
        let x = ((i as u64)
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407)
            >> 33) as f64
            / (1u64 << 31) as f64;
        2.0 * x - 1.0
    }

    #[test]
    fn circle_fit_recovers_circle_and_approaches_a_line() {
        let q: Vec<P2> = (0..50)
            .map(|i| {
                let a = 0.02 * i as f64;
                [3.0 + 2.0 * a.cos(), -1.0 + 2.0 * a.sin()]
            })
            .collect();
        let c = fit_circle(&q, 1.0, 100);
        assert!(c.rss < 1e-18, "{}", c.rss);
        assert!((c.radius - 2.0).abs() < 1e-9 && (c.centre[0] - 3.0).abs() < 1e-9);
        assert!((c.angle_range - 0.98).abs() < 1e-9);
        // A straight noisy line: the circle fits no worse than the line, at a large radius.
        let q: Vec<P2> = (0..50)
            .map(|i| [i as f64 * 0.01 - 0.25, 1e-3 * noise(i)])
            .collect();
        let line: f64 = q.iter().map(|p| p[1] * p[1]).sum();
        let c = fit_circle(&q, 0.14, 100);
        assert!(c.rss <= line * 1.0001, "{} > {line}", c.rss);
    }

    #[test]
    fn pose_revolute_fit_recovers_pivot() {
        let q: Vec<P2> = (0..30)
            .map(|i| {
                let a = 0.05 * i as f64;
                add([0.5, 0.2], rot(a, [0.3, 0.1]))
            })
            .collect();
        let yaw: Vec<f64> = (0..30).map(|i| 0.05 * i as f64).collect();
        let circle = fit_circle(&q, 0.2, 100);
        let r = fit_pose_revolute(&q, &yaw, 0.01, &circle, 0.2, 100);
        assert!(r.rss < 1e-16, "{}", r.rss);
        assert!((r.centre[0] - 0.5).abs() < 1e-7 && (r.centre[1] - 0.2).abs() < 1e-7);
        assert!((r.radius - 0.1f64.hypot(0.3)).abs() < 1e-7);
    }
}
