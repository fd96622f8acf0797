//! Manipulation planning from a learned kinematic model (Katz & Brock 2008, §III-D).
//!
//! Takes the current feature positions of the two bodies a joint connects, the joint (pivot or
//! axis), and a target configuration (an angle between the links for a revolute joint, a
//! displacement for a prismatic one), and gives the joint displacement still needed and a push that
//! produces it: a contact point on the link to move, a direction and a length, all in image pixels.
//! "Once the kinematic structure has been identified, manipulation planning becomes a trivial task":
//! the work here is in measuring the configuration robustly from features and in choosing a contact
//! with a long lever arm.
//!
//! Conventions: image coordinates (x right, y down), angles in radians. The angle between two links
//! of a revolute joint is the angle at the pivot between their principal axes, each oriented from
//! the pivot towards the bulk of the link's features, in `[0, π]`.
//!
//! ```
//! use articulate_plan::*;
//! // Two links meeting at (100, 100): one along +x, one along +y (a right angle already).
//! let a: Vec<[f64; 2]> = (1..20).map(|i| [100.0 + 5.0 * i as f64, 100.0]).collect();
//! let b: Vec<[f64; 2]> = (1..20).map(|i| [100.0, 100.0 + 5.0 * i as f64]).collect();
//! let angle = link_angle(&a, &b, [100.0, 100.0]).unwrap();
//! assert!((angle - std::f64::consts::FRAC_PI_2).abs() < 1e-9);
//! // Opening to 120°: push link b about the pivot.
//! let push = plan_revolute(&a, &b, [100.0, 100.0], 120f64.to_radians(), &PlanParams::default()).unwrap();
//! assert!((push.displacement - 30f64.to_radians()).abs() < 1e-9);
//! ```

use serde::{Deserialize, Serialize};

pub mod explore;

/// Errors of the planner.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum PlanError {
    /// A body has too few features to measure its pose.
    #[error("a body has {0} features; at least 2 are needed to plan a push on it")]
    TooFewFeatures(usize),
    /// The target is outside what the joint can reach.
    #[error("target {target} is outside the reachable range [{lo}, {hi}]")]
    Unreachable { target: f64, lo: f64, hi: f64 },
    /// Input contains NaN or infinity.
    #[error("non-finite input: {0}")]
    NonFinite(&'static str),
    /// Input that contradicts itself.
    #[error("invalid input: {0}")]
    Invalid(&'static str),
    /// The link's features are all at the pivot: no lever arm.
    #[error("the link's features lie at the pivot; no lever arm to push with")]
    NoLeverArm,
}

/// Planner parameters.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PlanParams {
    /// Where along the link to push, as a fraction of the farthest feature's distance from the
    /// pivot: far enough for a good lever arm, short of the tip where a push can slip off.
    pub lever_fraction: f64,
    /// Largest joint displacement a single push may command (radians), so the closed loop can
    /// correct the response of the real object before overshooting.
    pub max_step_rad: f64,
    /// Largest single prismatic push in pixels.
    pub max_step_px: f64,
    /// Half-width of the manipulator in the image, pixels. The arm lies behind the fingertip along
    /// the push; a contact is chosen so that this band covers as few of the features the closed
    /// loop must track as possible.
    pub arm_half_width_px: f64,
    /// Length of the arm band considered behind the contact, pixels.
    pub arm_length_px: f64,
}

impl Default for PlanParams {
    fn default() -> Self {
        PlanParams {
            lever_fraction: 0.75,
            max_step_rad: 40f64.to_radians(),
            max_step_px: 40.0,
            arm_half_width_px: 22.0,
            arm_length_px: 400.0,
        }
    }
}

/// A push: where the manipulator touches, which way it moves, how far.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Push {
    /// Contact point in image pixels.
    pub contact: [f64; 2],
    /// Unit direction of the manipulator's motion in the image.
    pub direction: [f64; 2],
    /// Length of the motion in pixels.
    pub length_px: f64,
    /// Lever arm (distance from the pivot to the contact) for a revolute joint, else 0.
    pub lever_px: f64,
    /// Current configuration (radians or pixels).
    pub current: f64,
    /// Target configuration.
    pub target: f64,
    /// Remaining joint displacement `target - current` (radians or pixels).
    pub displacement: f64,
    /// The displacement this push commands (clamped to the step limit).
    pub step: f64,
    /// The rotation of the pushed link this push commands in the image frame (radians, x towards
    /// y; the sign of `step` is that of the angle between the links, not of this); 0 for a
    /// prismatic push.
    pub rotation: f64,
}

/// A 2D rigid transform `p' = R(theta) p + t`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Rigid2 {
    /// Rotation in radians.
    pub theta: f64,
    /// Translation in pixels.
    pub t: [f64; 2],
}

impl Rigid2 {
    /// Apply to a point.
    pub fn apply(&self, p: [f64; 2]) -> [f64; 2] {
        let r = self.rotate(p);
        [r[0] + self.t[0], r[1] + self.t[1]]
    }

    /// Turn a vector (a direction: the rotation alone, no translation).
    pub fn rotate(&self, v: [f64; 2]) -> [f64; 2] {
        let (s, c) = self.theta.sin_cos();
        [c * v[0] - s * v[1], s * v[0] + c * v[1]]
    }

    /// The rotation by `theta` (radians) about `centre`.
    pub fn about(centre: [f64; 2], theta: f64) -> Rigid2 {
        let r = Rigid2 {
            theta,
            t: [0.0, 0.0],
        }
        .apply(centre);
        Rigid2 {
            theta,
            t: [centre[0] - r[0], centre[1] - r[1]],
        }
    }

    /// The inverse transform: `p = R(-theta) (p' - t)`.
    pub fn inverse(&self) -> Rigid2 {
        let (s, c) = self.theta.sin_cos();
        Rigid2 {
            theta: -self.theta,
            t: [
                -(c * self.t[0] + s * self.t[1]),
                s * self.t[0] - c * self.t[1],
            ],
        }
    }
}

fn finite(points: &[[f64; 2]]) -> bool {
    points.iter().all(|p| p[0].is_finite() && p[1].is_finite())
}

/// The mean of `p` (NaN when empty).
pub fn centroid(p: &[[f64; 2]]) -> [f64; 2] {
    let n = p.len() as f64;
    let (sx, sy) = p.iter().fold((0.0, 0.0), |a, q| (a.0 + q[0], a.1 + q[1]));
    [sx / n, sy / n]
}

/// Least-squares rigid transform mapping `src[i]` to `dst[i]` (2D Kabsch, closed form).
pub fn rigid_fit(src: &[[f64; 2]], dst: &[[f64; 2]]) -> Result<Rigid2, PlanError> {
    let n = src.len().min(dst.len());
    if n < 2 {
        return Err(PlanError::TooFewFeatures(n));
    }
    if !finite(src) || !finite(dst) {
        return Err(PlanError::NonFinite("feature positions"));
    }
    let (cs, cd) = (centroid(&src[..n]), centroid(&dst[..n]));
    let (mut sxx, mut sxy) = (0.0, 0.0);
    for (a, b) in src.iter().zip(dst) {
        let (ax, ay) = (a[0] - cs[0], a[1] - cs[1]);
        let (bx, by) = (b[0] - cd[0], b[1] - cd[1]);
        sxx += ax * bx + ay * by;
        sxy += ax * by - ay * bx;
    }
    let theta = sxy.atan2(sxx);
    let r = Rigid2 {
        theta,
        t: [0.0, 0.0],
    };
    let rc = r.apply(cs);
    Ok(Rigid2 {
        theta,
        t: [cd[0] - rc[0], cd[1] - rc[1]],
    })
}

/// The principal axis of a link's features, oriented from the pivot towards the link's bulk.
pub fn link_axis(points: &[[f64; 2]], pivot: [f64; 2]) -> Result<[f64; 2], PlanError> {
    if points.len() < 2 {
        return Err(PlanError::TooFewFeatures(points.len()));
    }
    if !finite(points) || !pivot[0].is_finite() || !pivot[1].is_finite() {
        return Err(PlanError::NonFinite("feature positions or pivot"));
    }
    // Second moments about the pivot (not the centroid): a link is a lever from its pivot, and this
    // weights far features, which also fixes the orientation of a link extending on both sides of
    // the pivot (scissors) towards its longer part.
    let (mut sxx, mut sxy, mut syy) = (0.0, 0.0, 0.0);
    let (mut mx, mut my) = (0.0, 0.0);
    for p in points {
        let (x, y) = (p[0] - pivot[0], p[1] - pivot[1]);
        sxx += x * x;
        sxy += x * y;
        syy += y * y;
        mx += x;
        my += y;
    }
    if sxx + syy < 1e-12 {
        return Err(PlanError::NoLeverArm);
    }
    let angle = 0.5 * (2.0 * sxy).atan2(sxx - syy);
    let mut axis = [angle.cos(), angle.sin()];
    // Orient towards the side holding more of the link's extent (third moment sign would be finer;
    // the first moment is robust and enough for levers).
    if axis[0] * mx + axis[1] * my < 0.0 {
        axis = [-axis[0], -axis[1]];
    }
    Ok(axis)
}

/// Angle between the two links at the pivot, in `[0, π]`.
pub fn link_angle(a: &[[f64; 2]], b: &[[f64; 2]], pivot: [f64; 2]) -> Result<f64, PlanError> {
    let ua = link_axis(a, pivot)?;
    let ub = link_axis(b, pivot)?;
    let dot = (ua[0] * ub[0] + ua[1] * ub[1]).clamp(-1.0, 1.0);
    Ok(dot.acos())
}

/// `p` rotated by `theta` (radians, image frame: x towards y) about `pivot`.
pub fn rotate_about(p: [f64; 2], pivot: [f64; 2], theta: f64) -> [f64; 2] {
    let (s, c) = theta.sin_cos();
    let (x, y) = (p[0] - pivot[0], p[1] - pivot[1]);
    [pivot[0] + c * x - s * y, pivot[1] + s * x + c * y]
}

/// Plan a push on link `b` that brings the angle between links `a` and `b` to `target` (radians).
/// Link `a` is the one held (the object's root side); `b` is pushed about the pivot.
pub fn plan_revolute(
    a: &[[f64; 2]],
    b: &[[f64; 2]],
    pivot: [f64; 2],
    target: f64,
    params: &PlanParams,
) -> Result<Push, PlanError> {
    plan_revolute_shaped(a, b, a, b, pivot, target, params)
}

/// [`plan_revolute`] with the angle between the links measured on `a_shape` and `b_shape`
/// (points standing for each link's extent, such as its visible area, which a link's features may
/// cover only in part), and the contact chosen among `b`'s features. (Contacts on the visible
/// area were tried: its nearest point to the ideal contact is often at the outline or on the
/// link's shadow, and the fingertip missed the link in 13 of 120 simulated tasks, against 4.)
pub fn plan_revolute_shaped(
    a: &[[f64; 2]],
    b: &[[f64; 2]],
    a_shape: &[[f64; 2]],
    b_shape: &[[f64; 2]],
    pivot: [f64; 2],
    target: f64,
    params: &PlanParams,
) -> Result<Push, PlanError> {
    if !target.is_finite() {
        return Err(PlanError::NonFinite("target"));
    }
    if !(0.0..=std::f64::consts::PI).contains(&target) {
        return Err(PlanError::Unreachable {
            target,
            lo: 0.0,
            hi: std::f64::consts::PI,
        });
    }
    let current = link_angle(a_shape, b_shape, pivot)?;
    // Which way of rotating b opens the angle? Try a small rotation and see.
    let eps = 1e-3;
    let turned: Vec<[f64; 2]> = b_shape
        .iter()
        .map(|&p| rotate_about(p, pivot, eps))
        .collect();
    let opens = link_angle(a_shape, &turned, pivot)? > current;
    plan_turn(
        a,
        b,
        pivot,
        current,
        target,
        if opens { 1.0 } else { -1.0 },
        params,
    )
}

/// Plan a push on link `b` about `pivot` that takes a configuration of the joint from `current`
/// to `target` (radians), where the configuration grows by `sign` (±1) times `b`'s rotation in
/// the image (x towards y): the joint's own variable (the child's turn relative to its parent)
/// grows with the child's rotation (`sign` 1) and against the parent's (-1). `a` is the held
/// link; the contact is chosen as in [`plan_revolute_shaped`].
pub fn plan_turn(
    a: &[[f64; 2]],
    b: &[[f64; 2]],
    pivot: [f64; 2],
    current: f64,
    target: f64,
    sign: f64,
    params: &PlanParams,
) -> Result<Push, PlanError> {
    if !target.is_finite() || !current.is_finite() || !sign.is_finite() || sign == 0.0 {
        return Err(PlanError::NonFinite("target, current or sign"));
    }
    let displacement = target - current;
    let step = displacement.clamp(-params.max_step_rad, params.max_step_rad);
    // Rotation of b in image coordinates (positive = x towards y).
    let rotation = sign.signum() * step;
    let axis = link_axis(b, pivot)?;
    // Candidate contacts: on either side of the pivot where the link extends (scissors, pliers),
    // at `lever_fraction` of its reach on that side; each is the feature of b nearest that point,
    // so the manipulator touches the link itself and not the table beside a thin link.
    let mut candidates: Vec<(usize, f64, [f64; 2], [f64; 2])> = Vec::new();
    for side in [1.0f64, -1.0] {
        let u = [axis[0] * side, axis[1] * side];
        let reach = b
            .iter()
            .map(|p| ((p[0] - pivot[0]) * u[0] + (p[1] - pivot[1]) * u[1]).max(0.0))
            .fold(0.0f64, f64::max);
        if reach < 1e-6 {
            continue;
        }
        let ideal = [
            pivot[0] + params.lever_fraction * reach * u[0],
            pivot[1] + params.lever_fraction * reach * u[1],
        ];
        let Some(contact) = b.iter().copied().min_by(|p, q| {
            let dp = (p[0] - ideal[0]).powi(2) + (p[1] - ideal[1]).powi(2);
            let dq = (q[0] - ideal[0]).powi(2) + (q[1] - ideal[1]).powi(2);
            dp.total_cmp(&dq)
        }) else {
            continue;
        };
        let r = [contact[0] - pivot[0], contact[1] - pivot[1]];
        let lever_px = (r[0] * r[0] + r[1] * r[1]).sqrt();
        if lever_px < 1e-6 {
            continue;
        }
        // Tangent of the image-frame rotation at the contact.
        let sign = rotation.signum();
        let direction = [-r[1] / lever_px * sign, r[0] / lever_px * sign];
        let covered = a
            .iter()
            .chain(b)
            .filter(|p| under_arm(**p, contact, direction, params))
            .count();
        candidates.push((covered, lever_px, contact, direction));
    }
    // A side qualifies with a lever of at least half the longest (a stub past the pivot does not);
    // among those, the one whose arm covers the fewest features, then the longer lever.
    let longest = candidates.iter().map(|c| c.1).fold(0.0f64, f64::max);
    let Some(&(_, lever_px, contact, direction)) = candidates
        .iter()
        .filter(|c| c.1 >= 0.5 * longest)
        .min_by(|x, y| x.0.cmp(&y.0).then(y.1.total_cmp(&x.1)))
    else {
        return Err(PlanError::NoLeverArm);
    };
    Ok(Push {
        contact,
        direction,
        length_px: rotation.abs() * lever_px,
        lever_px,
        current,
        target,
        displacement,
        step,
        rotation,
    })
}

/// Whether `p` lies under the manipulator's arm for a push at `contact` along `direction`: within
/// the arm's half-width of the segment from the contact back along the push.
pub(crate) fn under_arm(
    p: [f64; 2],
    contact: [f64; 2],
    direction: [f64; 2],
    params: &PlanParams,
) -> bool {
    let (dx, dy) = (p[0] - contact[0], p[1] - contact[1]);
    let along = -(dx * direction[0] + dy * direction[1]);
    let across = (dx * direction[1] - dy * direction[0]).abs();
    let near_tip = (dx * dx + dy * dy).sqrt() <= params.arm_half_width_px;
    near_tip
        || (along >= 0.0 && along <= params.arm_length_px && across <= params.arm_half_width_px)
}

/// Plan a push along a prismatic axis that brings the displacement of body `b` relative to the
/// body it slides on from `current` to `target` pixels (positive along `axis`).
///
/// The contact is one of `b`'s features in the inner half of the body (those nearest its
/// centroid): on the link (a point between features may not be), near its middle (a push
/// off-centre turns the link against its joint), and away from its ends, where a feature often
/// sits on the outline and a fingertip there can land on the part it slides in. Among those, the
/// one whose push leaves the fewest features of `b` and of `others` (the body it slides on) under
/// the manipulator's arm, which lies behind the contact along the push; then the nearest the
/// centroid.
pub fn plan_prismatic(
    b: &[[f64; 2]],
    others: &[[f64; 2]],
    axis: [f64; 2],
    current: f64,
    target: f64,
    params: &PlanParams,
) -> Result<Push, PlanError> {
    if b.is_empty() {
        return Err(PlanError::TooFewFeatures(0));
    }
    if !finite(b)
        || !axis[0].is_finite()
        || !axis[1].is_finite()
        || !current.is_finite()
        || !target.is_finite()
    {
        return Err(PlanError::NonFinite("features, axis or target"));
    }
    let norm = (axis[0] * axis[0] + axis[1] * axis[1]).sqrt();
    if norm < 1e-9 {
        return Err(PlanError::NonFinite("axis"));
    }
    let u = [axis[0] / norm, axis[1] / norm];
    let displacement = target - current;
    let step = displacement.clamp(-params.max_step_px, params.max_step_px);
    let s = if step < 0.0 { -1.0 } else { 1.0 };
    let direction = [u[0] * s, u[1] * s];
    if !finite(others) {
        return Err(PlanError::NonFinite("features, axis or target"));
    }
    let c = centroid(b);
    let from_centre = |r: &[f64; 2]| (r[0] - c[0]).hypot(r[1] - c[1]);
    let mut radii: Vec<f64> = b.iter().map(from_centre).collect();
    radii.sort_by(|x, y| x.total_cmp(y));
    let inner = radii[radii.len() / 2];
    let covered = |contact: [f64; 2]| {
        b.iter()
            .chain(others)
            .filter(|q| **q != contact && under_arm(**q, contact, direction, params))
            .count()
    };
    let contact = b
        .iter()
        .filter(|p| from_centre(p) <= inner)
        .map(|p| (covered(*p), from_centre(p), *p))
        .min_by(|x, y| x.0.cmp(&y.0).then(x.1.total_cmp(&y.1)))
        .map_or(c, |(_, _, p)| p);
    Ok(Push {
        contact,
        direction,
        length_px: step.abs(),
        lever_px: 0.0,
        current,
        target,
        displacement,
        step,
        rotation: 0.0,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    #[test]
    fn a_rotation_about_a_point_keeps_it_and_its_inverse_undoes_it() {
        let m = Rigid2::about([40.0, -7.0], 0.7);
        let c = m.apply([40.0, -7.0]);
        assert!((c[0] - 40.0).abs() < 1e-12 && (c[1] + 7.0).abs() < 1e-12);
        let p = [3.0, 8.0];
        let q = rotate_about(p, [40.0, -7.0], 0.7);
        let mp = m.apply(p);
        assert!((mp[0] - q[0]).abs() < 1e-12 && (mp[1] - q[1]).abs() < 1e-12);
        let back = m.inverse().apply(mp);
        assert!((back[0] - p[0]).abs() < 1e-12 && (back[1] - p[1]).abs() < 1e-12);
    }

    fn link(pivot: [f64; 2], angle: f64, from: f64, to: f64) -> Vec<[f64; 2]> {
        (0..30)
            .map(|i| {
                let r = from + (to - from) * i as f64 / 29.0;
                let w = if i % 2 == 0 { 3.0 } else { -3.0 };
                [
                    pivot[0] + r * angle.cos() - w * angle.sin(),
                    pivot[1] + r * angle.sin() + w * angle.cos(),
                ]
            })
            .collect()
    }

    #[test]
    fn angle_of_links_including_scissors_like_ones() {
        let p = [200.0, 150.0];
        for &(aa, ab) in &[(0.0, 0.5), (1.0, 2.5), (-2.0, 0.3), (3.0, -3.0)] {
            let a = link(p, aa, -30.0, 100.0); // extends past the pivot, longer side at +axis
            let b = link(p, ab, -30.0, 100.0);
            let want = {
                let d = ab - aa;
                let d = (d + PI).rem_euclid(2.0 * PI) - PI;
                d.abs()
            };
            let got = link_angle(&a, &b, p).unwrap();
            assert!((got - want).abs() < 0.02, "{aa} {ab}: {got} vs {want}");
        }
    }

    #[test]
    fn a_slide_is_pushed_at_its_middle_along_the_axis() {
        // A bar along +x from x = 100 to 190 (two rows of features), sliding along +x.
        let b: Vec<[f64; 2]> = (0..10)
            .flat_map(|i| {
                [
                    [100.0 + 10.0 * i as f64, 95.0],
                    [100.0 + 10.0 * i as f64, 105.0],
                ]
            })
            .collect();
        let params = PlanParams::default();
        let push = plan_prismatic(&b, &[], [2.0, 0.0], 5.0, 25.0, &params).unwrap();
        assert_eq!(push.direction, [1.0, 0.0]);
        assert!((push.length_px - 20.0).abs() < 1e-12 && (push.displacement - 20.0).abs() < 1e-12);
        // On a feature of the bar's inner half (the centroid is (145, 100)).
        assert!(b.contains(&push.contact));
        assert!((push.contact[0] - 145.0).abs() <= 25.0);
        // Not where the arm, behind the contact, would cover the other body: a wide bar (rows
        // 40 px apart, wider than the arm), and the other body's features behind its upper row.
        let wide: Vec<[f64; 2]> = (0..10)
            .flat_map(|i| {
                [
                    [100.0 + 10.0 * i as f64, 80.0],
                    [100.0 + 10.0 * i as f64, 120.0],
                ]
            })
            .collect();
        let other: Vec<[f64; 2]> = (0..5).map(|i| [20.0 + 10.0 * i as f64, 75.0]).collect();
        let clear = plan_prismatic(&wide, &other, [1.0, 0.0], 5.0, 25.0, &params).unwrap();
        assert_eq!(clear.contact[1], 120.0, "{:?}", clear.contact);
        let free = plan_prismatic(&wide, &[], [1.0, 0.0], 5.0, 25.0, &params).unwrap();
        assert!(wide.contains(&free.contact));
        // The other way, and a step no longer than the limit.
        let back = plan_prismatic(&b, &[], [1.0, 0.0], 50.0, -50.0, &params).unwrap();
        assert_eq!(back.direction, [-1.0, 0.0]);
        assert!((back.step + params.max_step_px).abs() < 1e-12);
        assert!(plan_prismatic(&b, &[], [0.0, 0.0], 0.0, 1.0, &params).is_err());
        assert!(plan_prismatic(&b, &[], [1.0, 0.0], f64::NAN, 1.0, &params).is_err());
    }

    #[test]
    fn push_rotates_the_right_way() {
        let p = [300.0, 200.0];
        for &(aa, ab, target) in &[
            (0.0, 0.3, 1.5),
            (0.0, -0.3, 1.5),
            (2.0, 2.0 + 2.0, 1.0),
            (0.0, 2.5, 0.5),
        ] {
            let a = link(p, aa, 0.0, 120.0);
            let b = link(p, ab, 0.0, 120.0);
            let push = plan_revolute(
                &a,
                &b,
                p,
                target,
                &PlanParams {
                    max_step_rad: 10.0,
                    ..Default::default()
                },
            )
            .unwrap();
            // Simulate the quasi-static response: rotation = tangential push / lever.
            let r = [push.contact[0] - p[0], push.contact[1] - p[1]];
            let tang = r[0] * push.direction[1] - r[1] * push.direction[0];
            let rot = push.length_px * tang / (push.lever_px * push.lever_px);
            assert!(
                (rot - push.rotation).abs() < 1e-9,
                "commanded rotation {} vs {rot}",
                push.rotation
            );
            let moved: Vec<[f64; 2]> = b.iter().map(|&q| rotate_about(q, p, rot)).collect();
            let after = link_angle(&a, &moved, p).unwrap();
            assert!(
                (after - target).abs() < 1e-6,
                "{aa} {ab} -> {after} want {target}"
            );
            assert!(push.lever_px > 60.0);
        }
    }

    #[test]
    fn rigid_fit_recovers_transform() {
        let src: Vec<[f64; 2]> = (0..10).map(|i| [i as f64 * 3.0, (i * i) as f64]).collect();
        let t = Rigid2 {
            theta: 0.4,
            t: [5.0, -2.0],
        };
        let dst: Vec<_> = src.iter().map(|&p| t.apply(p)).collect();
        let f = rigid_fit(&src, &dst).unwrap();
        assert!((f.theta - 0.4).abs() < 1e-9 && (f.t[0] - 5.0).abs() < 1e-9);
    }

    #[test]
    fn bad_input() {
        assert_eq!(
            link_axis(&[[1.0, 1.0]], [0.0, 0.0]),
            Err(PlanError::TooFewFeatures(1))
        );
        assert!(matches!(
            link_axis(&[[f64::NAN, 1.0], [1.0, 1.0]], [0.0, 0.0]),
            Err(PlanError::NonFinite(_))
        ));
        let a = link([0.0, 0.0], 0.0, 0.0, 50.0);
        assert!(matches!(
            plan_revolute(&a, &a, [0.0, 0.0], 4.0, &PlanParams::default()),
            Err(PlanError::Unreachable { .. })
        ));
    }
}
