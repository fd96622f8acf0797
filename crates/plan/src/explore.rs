//! The next exploratory push: where a model still lacks evidence (issue 6).
//!
//! Before a model exists the robot pushes to create evidence (the paper's pre-recorded motion).
//! After that first push, [`adaptive_push`] chooses the next one from what the current model does
//! not explain yet, in this order:
//!
//! 1. **Unexplained motion**: a rigid group of features that moved but belong to no body (HCS
//!    left them as noise, typically a small link cut apart vertex by vertex from the body it is
//!    hinged to). If the largest such group has [`ExploreParams::min_group`] features, the push
//!    turns it about the nearest known body, at the group's point farthest from it: a link hinged
//!    there moves relative to its neighbour, which is the evidence that was missing.
//! 2. **Least evidence**: otherwise, the relation with the least relative motion in units of the
//!    tracking noise, among the pairs a joint joins and the pairs that never moved relative to
//!    each other (unobserved or rigid): its body that moved less relative to the background is
//!    pushed about the joint (perpendicular to the lever arm of a revolute joint, along a
//!    prismatic axis, about the other body when there is no joint).
//!
//! [`fixed_push`] is the comparison: the same kind of push on the object's bodies in a fixed
//! order, whatever the model says. Every push moves its contact away from the other bodies, so the
//! manipulator does not drive one link into another.
//!
//! ```
//! use articulate_plan::explore::*;
//! // Background, and one body along +x from (100, 100); a group of moving noise features beyond
//! // it, along +y from (100, 100): the model is missing a link there.
//! let background = ExploreBody { points: vec![[10.0, 10.0], [300.0, 10.0], [10.0, 300.0]], background: true, relative_motion_px: 0.0 };
//! let body = ExploreBody { points: (1..10).map(|i| [100.0 + 8.0 * i as f64, 100.0]).collect(), background: false, relative_motion_px: 40.0 };
//! let unexplained: Vec<[f64; 2]> = (1..8).map(|i| [100.0, 100.0 + 6.0 * i as f64]).collect();
//! let push = adaptive_push(&[background, body], &[], &[unexplained], &ExploreParams::default()).unwrap();
//! assert!(matches!(push.reason, ExploreReason::Unexplained { features: 7 }));
//! assert_eq!(push.contact, [100.0, 142.0]); // the group's end away from the body
//! assert!(push.direction[0].abs() > 0.95); // turning it about the body's end
//! ```

use serde::{Deserialize, Serialize};

use crate::PlanError;

/// A body as exploration sees it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ExploreBody {
    /// Its features' positions now (image pixels).
    pub points: Vec<[f64; 2]>,
    /// Whether it is the background.
    pub background: bool,
    /// Its largest relative displacement to the background so far (pixels; 0 for the background).
    pub relative_motion_px: f64,
}

/// The geometry of what joins two bodies, as the model has it (current image coordinates).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub enum ExploreJoint {
    /// A revolute joint at this pivot.
    Revolute {
        /// The pivot.
        pivot: [f64; 2],
    },
    /// A prismatic joint along this unit axis.
    Prismatic {
        /// The axis.
        axis: [f64; 2],
    },
    /// No joint (the pair never moved relative to each other, or moved together).
    None,
}

/// A relation the model holds between two bodies, with its evidence.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct ExploreRelation {
    /// Indices into the bodies.
    pub bodies: [usize; 2],
    /// What joins them.
    pub joint: ExploreJoint,
    /// Their largest relative motion so far in units of the tracking noise σ.
    pub evidence: f64,
}

/// Parameters of the exploratory push.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ExploreParams {
    /// Length of a push (pixels).
    pub push_px: f64,
    /// Fewest features of an unexplained group worth a push: as many as a body needs (the
    /// clustering's minimum, 4: the paper drops clusters of 3 or fewer).
    pub min_group: usize,
    /// Where to push along a revolute link, as a fraction of its farthest feature's distance from
    /// the pivot (as [`crate::PlanParams::lever_fraction`]).
    pub lever_fraction: f64,
    /// The manipulator's half-width and the length of arm behind its tip (pixels, as
    /// [`crate::PlanParams`]): of the two directions of a push, the one whose arm covers fewer
    /// features is taken, since a feature the arm passes over is lost to the tracker.
    pub arm_half_width_px: f64,
    /// See `arm_half_width_px`.
    pub arm_length_px: f64,
}

impl Default for ExploreParams {
    fn default() -> Self {
        ExploreParams {
            push_px: 30.0,
            min_group: 4,
            lever_fraction: 0.75,
            arm_half_width_px: crate::PlanParams::default().arm_half_width_px,
            arm_length_px: crate::PlanParams::default().arm_length_px,
        }
    }
}

/// Why a push was chosen.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ExploreReason {
    /// A group of this many moving features no body explains.
    Unexplained {
        /// The group's size.
        features: usize,
    },
    /// The relation of these two bodies had the least evidence (σ units).
    LeastEvidence {
        /// The pair.
        bodies: [usize; 2],
        /// Its evidence.
        evidence: f64,
    },
    /// The fixed order's turn of this body.
    Order {
        /// The body.
        body: usize,
    },
}

/// An exploratory push.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ExplorePush {
    /// Contact point (image pixels).
    pub contact: [f64; 2],
    /// Unit direction of the manipulator's motion.
    pub direction: [f64; 2],
    /// Length of the motion (pixels).
    pub length_px: f64,
    /// The body pushed, when the push is on a body (not on unexplained features).
    pub body: Option<usize>,
    /// Why.
    pub reason: ExploreReason,
}

fn finite(points: &[[f64; 2]]) -> bool {
    points.iter().all(|p| p[0].is_finite() && p[1].is_finite())
}

fn dist(a: [f64; 2], b: [f64; 2]) -> f64 {
    (a[0] - b[0]).hypot(a[1] - b[1])
}

fn centroid(points: &[[f64; 2]]) -> Option<[f64; 2]> {
    if points.is_empty() {
        return None;
    }
    let n = points.len() as f64;
    let s = points
        .iter()
        .fold([0.0, 0.0], |s, p| [s[0] + p[0], s[1] + p[1]]);
    Some([s[0] / n, s[1] / n])
}

fn nearest(points: &[[f64; 2]], p: [f64; 2]) -> Option<[f64; 2]> {
    points
        .iter()
        .copied()
        .min_by(|a, b| dist(*a, p).total_cmp(&dist(*b, p)))
}

/// The unit vector perpendicular to `from -> contact` (a turn of the contact about `from`), signed
/// so that the contact moves away from `away` (the other bodies' centroid); `None` when the contact
/// is at `from`.
fn turn_direction(from: [f64; 2], contact: [f64; 2], away: Option<[f64; 2]>) -> Option<[f64; 2]> {
    let r = [contact[0] - from[0], contact[1] - from[1]];
    let l = r[0].hypot(r[1]);
    if l < 1e-9 {
        return None;
    }
    let t = [-r[1] / l, r[0] / l];
    Some(signed_away(t, contact, away))
}

fn signed_away(d: [f64; 2], contact: [f64; 2], away: Option<[f64; 2]>) -> [f64; 2] {
    match away {
        Some(c) if d[0] * (contact[0] - c[0]) + d[1] * (contact[1] - c[1]) < 0.0 => [-d[0], -d[1]],
        _ => d,
    }
}

/// Of `d` and `-d`, the push direction at `contact` whose arm covers fewer of `features`; on a tie,
/// `d` (already signed away from the other bodies).
fn fewer_covered(
    d: [f64; 2],
    contact: [f64; 2],
    features: &[[f64; 2]],
    params: &ExploreParams,
) -> [f64; 2] {
    let plan = crate::PlanParams {
        arm_half_width_px: params.arm_half_width_px,
        arm_length_px: params.arm_length_px,
        ..crate::PlanParams::default()
    };
    let covered = |d: [f64; 2]| {
        features
            .iter()
            .filter(|p| crate::under_arm(**p, contact, d, &plan))
            .count()
    };
    let back = [-d[0], -d[1]];
    if covered(back) < covered(d) {
        back
    } else {
        d
    }
}

/// Points of every non-background body but `except`.
fn object_points(bodies: &[ExploreBody], except: Option<usize>) -> Vec<[f64; 2]> {
    bodies
        .iter()
        .enumerate()
        .filter(|(k, b)| !b.background && Some(*k) != except)
        .flat_map(|(_, b)| b.points.iter().copied())
        .collect()
}

fn check(bodies: &[ExploreBody], relations: &[ExploreRelation]) -> Result<(), PlanError> {
    if bodies
        .iter()
        .any(|b| !finite(&b.points) || !b.relative_motion_px.is_finite())
    {
        return Err(PlanError::NonFinite("body features"));
    }
    if relations
        .iter()
        .any(|r| r.bodies.iter().any(|&b| b >= bodies.len()))
    {
        return Err(PlanError::Invalid(
            "a relation names a body that does not exist",
        ));
    }
    Ok(())
}

/// The push on body `b` that moves it relative to body `a` about what joins them, in the direction
/// whose arm covers fewer of the object's features.
fn push_on(
    bodies: &[ExploreBody],
    a: usize,
    b: usize,
    joint: ExploreJoint,
    params: &ExploreParams,
) -> Result<([f64; 2], [f64; 2]), PlanError> {
    let (contact, d) = push_on_either_way(bodies, a, b, joint, params)?;
    let features = object_points(bodies, None);
    Ok((contact, fewer_covered(d, contact, &features, params)))
}

/// [`push_on`] before the arm's cover decides the direction.
fn push_on_either_way(
    bodies: &[ExploreBody],
    a: usize,
    b: usize,
    joint: ExploreJoint,
    params: &ExploreParams,
) -> Result<([f64; 2], [f64; 2]), PlanError> {
    let pts = &bodies[b].points;
    if pts.len() < 2 {
        return Err(PlanError::TooFewFeatures(pts.len()));
    }
    let away = centroid(&object_points(bodies, Some(b)));
    match joint {
        ExploreJoint::Revolute { pivot } => {
            let reach = pts.iter().map(|p| dist(*p, pivot)).fold(0.0, f64::max);
            let want = params.lever_fraction * reach;
            let contact = pts
                .iter()
                .copied()
                .min_by(|p, q| {
                    (dist(*p, pivot) - want)
                        .abs()
                        .total_cmp(&(dist(*q, pivot) - want).abs())
                })
                .ok_or(PlanError::TooFewFeatures(0))?;
            let d = turn_direction(pivot, contact, away).ok_or(PlanError::NoLeverArm)?;
            Ok((contact, d))
        }
        ExploreJoint::Prismatic { axis } => {
            let c = centroid(pts).ok_or(PlanError::TooFewFeatures(0))?;
            let contact = nearest(pts, c).ok_or(PlanError::TooFewFeatures(0))?;
            let l = axis[0].hypot(axis[1]);
            // (NaN fails too.)
            if l.is_nan() || l <= 1e-9 {
                return Err(PlanError::NonFinite("prismatic axis"));
            }
            Ok((
                contact,
                signed_away([axis[0] / l, axis[1] / l], contact, away),
            ))
        }
        ExploreJoint::None => {
            // Turn b about the point of a nearest to it (about its own centre when a is the
            // background, which surrounds it).
            let bc = centroid(pts).ok_or(PlanError::TooFewFeatures(0))?;
            let anchor = if bodies[a].background {
                bc
            } else {
                nearest(&bodies[a].points, bc).unwrap_or(bc)
            };
            let contact = pts
                .iter()
                .copied()
                .max_by(|p, q| dist(*p, anchor).total_cmp(&dist(*q, anchor)))
                .ok_or(PlanError::TooFewFeatures(0))?;
            let d = turn_direction(anchor, contact, away).ok_or(PlanError::NoLeverArm)?;
            Ok((contact, d))
        }
    }
}

/// Of the two bodies of a relation, the one to push: not the background; of two object bodies,
/// the one that moved less relative to the background so far (ties: the second).
fn pushed_of(bodies: &[ExploreBody], pair: [usize; 2]) -> Option<(usize, usize)> {
    let [i, j] = pair;
    match (bodies[i].background, bodies[j].background) {
        (true, true) => None,
        (true, false) => Some((i, j)),
        (false, true) => Some((j, i)),
        (false, false) => Some(
            if bodies[i].relative_motion_px < bodies[j].relative_motion_px {
                (j, i)
            } else {
                (i, j)
            },
        ),
    }
}

/// Choose the next exploratory push from what the model does not explain yet (see the module
/// documentation). `relations` are the pairs a joint joins and the pairs that never moved relative
/// to each other; `unexplained` the current positions of groups of moving features that no body
/// holds and that keep constant distances among themselves (rigid groups, as the clustering's
/// own clusters of its noise).
pub fn adaptive_push(
    bodies: &[ExploreBody],
    relations: &[ExploreRelation],
    unexplained: &[Vec<[f64; 2]>],
    params: &ExploreParams,
) -> Result<ExplorePush, PlanError> {
    check(bodies, relations)?;
    if unexplained.iter().any(|g| !finite(g)) {
        return Err(PlanError::NonFinite("unexplained features"));
    }
    let group = unexplained
        .iter()
        .filter(|g| g.len() >= params.min_group.max(2))
        .max_by_key(|g| g.len());
    if let Some(group) = group {
        let known = object_points(bodies, None);
        let gc = centroid(group).ok_or(PlanError::TooFewFeatures(0))?;
        // The known body the group hangs on (a hinge is where they meet), else its own centre.
        let anchor = nearest(&known, gc).unwrap_or(gc);
        let contact = group
            .iter()
            .copied()
            .max_by(|p, q| {
                let dp = nearest(&known, *p).map_or(dist(*p, gc), |k| dist(*p, k));
                let dq = nearest(&known, *q).map_or(dist(*q, gc), |k| dist(*q, k));
                dp.total_cmp(&dq)
            })
            .ok_or(PlanError::TooFewFeatures(0))?;
        if let Some(d) = turn_direction(anchor, contact, centroid(&known)) {
            let mut features = known.clone();
            features.extend(group.iter().copied());
            let direction = fewer_covered(d, contact, &features, params);
            return Ok(ExplorePush {
                contact,
                direction,
                length_px: params.push_px,
                body: None,
                reason: ExploreReason::Unexplained {
                    features: group.len(),
                },
            });
        }
    }
    let mut order: Vec<&ExploreRelation> = relations
        .iter()
        .filter(|r| pushed_of(bodies, r.bodies).is_some() && r.evidence.is_finite())
        .collect();
    order.sort_by(|x, y| x.evidence.total_cmp(&y.evidence));
    let mut last = PlanError::TooFewFeatures(0);
    for r in order {
        let Some((a, b)) = pushed_of(bodies, r.bodies) else {
            continue;
        };
        match push_on(bodies, a, b, r.joint, params) {
            Ok((contact, direction)) => {
                return Ok(ExplorePush {
                    contact,
                    direction,
                    length_px: params.push_px,
                    body: Some(b),
                    reason: ExploreReason::LeastEvidence {
                        bodies: r.bodies,
                        evidence: r.evidence,
                    },
                })
            }
            Err(e) => last = e,
        }
    }
    Err(last)
}

/// The fixed sequence's push number `round` (0-based): the object bodies (not the background) in
/// index order, one per push, cyclically, each pushed about its first relation in `relations`
/// (about the background when it has none), whatever the evidence.
pub fn fixed_push(
    bodies: &[ExploreBody],
    relations: &[ExploreRelation],
    round: usize,
    params: &ExploreParams,
) -> Result<ExplorePush, PlanError> {
    check(bodies, relations)?;
    let objects: Vec<usize> = (0..bodies.len())
        .filter(|&k| !bodies[k].background)
        .collect();
    if objects.is_empty() {
        return Err(PlanError::TooFewFeatures(0));
    }
    let b = objects[round % objects.len()];
    let (a, joint) = relations
        .iter()
        .find_map(|r| match r.bodies {
            [x, y] if y == b => Some((x, r.joint)),
            [x, y] if x == b => Some((y, r.joint)),
            _ => None,
        })
        .or_else(|| {
            (0..bodies.len())
                .find(|&k| bodies[k].background)
                .map(|k| (k, ExploreJoint::None))
        })
        .unwrap_or((b, ExploreJoint::None));
    let (contact, direction) = push_on(bodies, a, b, joint, params)?;
    Ok(ExplorePush {
        contact,
        direction,
        length_px: params.push_px,
        body: Some(b),
        reason: ExploreReason::Order { body: b },
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn body(points: Vec<[f64; 2]>, motion: f64) -> ExploreBody {
        ExploreBody {
            points,
            background: false,
            relative_motion_px: motion,
        }
    }

    fn scene() -> Vec<ExploreBody> {
        vec![
            ExploreBody {
                points: vec![[0.0, 0.0], [400.0, 0.0], [0.0, 400.0], [400.0, 400.0]],
                background: true,
                relative_motion_px: 0.0,
            },
            // A base along +x from (100, 100), and an arm along +y from its end, hinged at
            // (200, 100).
            body(
                (0..10).map(|i| [100.0 + 10.0 * i as f64, 100.0]).collect(),
                50.0,
            ),
            body(
                (1..8).map(|i| [200.0, 100.0 + 10.0 * i as f64]).collect(),
                30.0,
            ),
        ]
    }

    #[test]
    fn the_least_evidenced_joint_is_pushed_perpendicular_to_its_lever() {
        let bodies = scene();
        let relations = [
            ExploreRelation {
                bodies: [0, 1],
                joint: ExploreJoint::None,
                evidence: 200.0,
            },
            ExploreRelation {
                bodies: [1, 2],
                joint: ExploreJoint::Revolute {
                    pivot: [200.0, 100.0],
                },
                evidence: 5.0,
            },
        ];
        let p = adaptive_push(&bodies, &relations, &[], &ExploreParams::default()).unwrap();
        assert_eq!(p.body, Some(2));
        // 0.75 of the arm's 70 px reach: the feature at 50 px.
        assert_eq!(p.contact, [200.0, 150.0]);
        // Perpendicular to the lever, away from the base (which lies at x < 200).
        assert_eq!(p.direction, [1.0, 0.0]);
        assert!(matches!(
            p.reason,
            ExploreReason::LeastEvidence { bodies: [1, 2], .. }
        ));
    }

    #[test]
    fn too_few_unexplained_features_make_no_group() {
        let bodies = scene();
        let relations = [ExploreRelation {
            bodies: [0, 1],
            joint: ExploreJoint::None,
            evidence: 200.0,
        }];
        let few = vec![vec![[300.0, 300.0], [305.0, 300.0], [300.0, 305.0]]];
        let p = adaptive_push(&bodies, &relations, &few, &ExploreParams::default()).unwrap();
        assert_eq!(p.body, Some(1));
        // Of two groups, the larger.
        let two = vec![
            few[0].clone(),
            (0..5).map(|i| [300.0, 200.0 + 8.0 * i as f64]).collect(),
        ];
        let p = adaptive_push(&bodies, &relations, &two, &ExploreParams::default()).unwrap();
        assert_eq!(p.body, None);
        assert_eq!(p.reason, ExploreReason::Unexplained { features: 5 });
    }

    #[test]
    fn a_prismatic_body_is_pushed_along_its_axis_and_the_fixed_order_cycles() {
        let bodies = scene();
        let relations = [ExploreRelation {
            bodies: [1, 2],
            joint: ExploreJoint::Prismatic { axis: [0.0, 2.0] },
            evidence: 1.0,
        }];
        let p = adaptive_push(&bodies, &relations, &[], &ExploreParams::default()).unwrap();
        assert_eq!(p.body, Some(2));
        // Along the axis; of the two ways, the one whose arm (behind the tip, up the link towards
        // the base) covers fewer features: pushing up, the arm lies over the link's lower end only.
        assert_eq!(p.direction, [0.0, -1.0]);
        let firsts: Vec<Option<usize>> = (0..4)
            .map(|k| {
                fixed_push(&bodies, &relations, k, &ExploreParams::default())
                    .unwrap()
                    .body
            })
            .collect();
        assert_eq!(firsts, vec![Some(1), Some(2), Some(1), Some(2)]);
    }

    #[test]
    fn bad_input_is_an_error() {
        let mut bodies = scene();
        bodies[1].points[0][0] = f64::NAN;
        assert!(adaptive_push(&bodies, &[], &[], &ExploreParams::default()).is_err());
        let bodies = scene();
        let relations = [ExploreRelation {
            bodies: [1, 7],
            joint: ExploreJoint::None,
            evidence: 1.0,
        }];
        assert!(adaptive_push(&bodies, &relations, &[], &ExploreParams::default()).is_err());
        let bad = vec![vec![[f64::INFINITY, 0.0]]];
        assert!(adaptive_push(&bodies, &[], &bad, &ExploreParams::default()).is_err());
        // Only the background: nothing to push.
        assert!(fixed_push(&bodies[..1], &[], 0, &ExploreParams::default()).is_err());
    }
}
