//! Bridging: a partial track that one rigid group of complete tracks carries becomes a vertex.
//!
//! The paper keeps only the features tracked through the whole interaction. A manipulator that
//! passes over a small link (or rests on it) takes most of the link's features out of the graph,
//! and with them the link's body: the commonest failure on the harder scenes (`docs/results.md`).
//! A feature tracked for part of the motion still says which rigid group it moves with, when its
//! span holds motion. Bridging completes such a track with the motion of that group, under tests
//! that make the group the only candidate:
//!
//! 1. The track spans at least [`BRIDGE_MIN_FRAMES`] frames and travels at least
//!    [`BRIDGE_MIN_TRAVEL_TOLERANCES`] tolerances (and [`crate::MOVING_MIN_PX`]) within them: a
//!    span without motion fits any group that stood still with it.
//! 2. Of its [`BRIDGE_NEIGHBOURS`] nearest complete tracks (in its first frame), the *candidates*
//!    keep their distance to it within the tolerance over its span.
//! 3. The *group* is the largest set of candidates that one of them is rigid with over the whole
//!    sequence (the graph's distance test), at least [`BRIDGE_MIN_ANCHORS`] tracks. Its
//!    least-squares rigid motion (2-D Kabsch, [`crate::rigid_motion`]) carries one point, the
//!    mean of the track's observed positions taken back to frame 0, to every frame; every
//!    observed position must lie within the tolerance of the carried point.
//! 4. No *rival* explains the span as well: of the complete tracks anywhere that kept their
//!    distance to the track over its span but are not of the group's body (rigid with the
//!    group's first member over the whole sequence), the largest rigid set must not carry the
//!    track too. Two bodies that moved together through the span (a slide that did not slide
//!    then) fit it equally, however far apart their features; single tracks of other bodies keep
//!    a distance by coincidence (the test constrains one degree of freedom of the relative
//!    motion) and are no rival.
//! 5. The completed track (its own positions where observed, the carried point elsewhere) stays
//!    rigid with at least [`BRIDGE_MIN_BODY_FRACTION`] of the group's body: a few anchors at one
//!    end of a link carry a point at the other end with their rotation's error times the lever.
//!
//! A bridged vertex then faces the graph's edge tests like any other. It adds no evidence of its
//! own outside its span (there it moves exactly as its group), so it can give a link its body but
//! not a joint: the joint stage measures relative motion between bodies, and a bridged feature
//! outside its span has none relative to its group. [`crate::DistanceGraph::bridged`] lists the
//! bridged vertices and the frames they were seen in.

use articulate_traj::TrackSet;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::build::{pair_range, rigid_motion, MOVING_MIN_PX};
use crate::FeatureTrack;

/// Least number of frames a partial track must span to be bridged.
pub const BRIDGE_MIN_FRAMES: usize = 8;
/// Least travel within the span, in graph tolerances.
pub const BRIDGE_MIN_TRAVEL_TOLERANCES: f32 = 3.0;
/// Complete tracks nearest to a partial one among which its group is sought.
pub const BRIDGE_NEIGHBOURS: usize = 12;
/// Least number of complete tracks in the group that carries a bridged track.
pub const BRIDGE_MIN_ANCHORS: usize = 2;
/// Least fraction of the group's body (the complete tracks rigid with its first member) that a
/// carried track must stay rigid with.
pub const BRIDGE_MIN_BODY_FRACTION: f32 = 0.8;

/// A vertex completed by bridging: the frames its feature was tracked in.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct BridgedSpan {
    /// The feature id.
    pub id: u32,
    /// First tracked frame.
    pub first_frame: u32,
    /// Last tracked frame.
    pub last_frame: u32,
}

/// The partial tracks of `tracks` that bridging completes against the complete tracks `complete`,
/// with the spans they were observed in; `tolerance_px` is the graph's distance tolerance.
pub fn bridge_tracks(
    tracks: &TrackSet,
    complete: &[FeatureTrack],
    tolerance_px: f32,
) -> Vec<(FeatureTrack, BridgedSpan)> {
    let frames = tracks.frames as usize;
    if frames < 2 || complete.len() < BRIDGE_MIN_ANCHORS {
        return Vec::new();
    }
    let min_travel = (BRIDGE_MIN_TRAVEL_TOLERANCES * tolerance_px).max(MOVING_MIN_PX);
    tracks
        .tracks
        .par_iter()
        .filter(|t| t.positions.len() >= BRIDGE_MIN_FRAMES && t.positions.len() < frames)
        .filter(|t| (t.first_frame as usize) + t.positions.len() <= frames)
        .filter_map(|t| {
            let first = t.first_frame as usize;
            let span = &t.positions;
            let p0 = span[0];
            let travel = span
                .iter()
                .map(|p| (p[0] - p0[0]).hypot(p[1] - p0[1]))
                .fold(0.0f32, f32::max);
            // (Positions are finite: the tracks reader refuses others.)
            if travel < min_travel {
                return None;
            }
            let positions = bridge_one(complete, first, span, frames, tolerance_px)?;
            let (w, h) = (tracks.header.width, tracks.header.height);
            if !positions
                .iter()
                .all(|p| articulate_traj::plausible_position(w, h, p[0], p[1]))
            {
                return None;
            }
            Some((
                FeatureTrack {
                    id: t.id,
                    positions,
                },
                BridgedSpan {
                    id: t.id,
                    first_frame: t.first_frame,
                    last_frame: t.last_frame(),
                },
            ))
        })
        .collect()
}

/// The largest set of `among` that one of them is rigid with over the whole sequence (ties to the
/// earliest in `among`; a track whose window straddles an edge and drifts is rigid with few).
fn largest_rigid_set(complete: &[FeatureTrack], among: &[u32], tol: f32) -> Vec<u32> {
    let rigid = |a: u32, b: u32| {
        a == b
            || pair_range(
                &complete[a as usize].positions,
                &complete[b as usize].positions,
            ) <= tol
    };
    among
        .iter()
        .map(|&c| {
            among
                .iter()
                .copied()
                .filter(|&d| rigid(c, d))
                .collect::<Vec<u32>>()
        })
        .fold(
            Vec::new(),
            |best, g| if g.len() > best.len() { g } else { best },
        )
}

/// The point that the rigid motion of `group` carries through the observed `span` (from frame
/// `first`), as `(motion, point in frame-0 coordinates)`, when every observed position lies
/// within `tol` of it.
fn carried_by(
    complete: &[FeatureTrack],
    group: &[u32],
    first: usize,
    span: &[[f32; 2]],
    tol: f32,
) -> Option<(Vec<[f64; 4]>, [f64; 2])> {
    let motion = rigid_motion(complete, group);
    // The mean of the observed positions taken back to frame 0 (R^T (q - t)).
    let mut u = [0.0f64; 2];
    for (k, q) in span.iter().enumerate() {
        let [c, s, tx, ty] = motion[first + k];
        let (dx, dy) = (q[0] as f64 - tx, q[1] as f64 - ty);
        u[0] += c * dx + s * dy;
        u[1] += -s * dx + c * dy;
    }
    let n = span.len() as f64;
    let u = [u[0] / n, u[1] / n];
    let fits = span.iter().enumerate().all(|(k, q)| {
        let p = carry(&motion[first + k], u);
        (p[0] - q[0]).hypot(p[1] - q[1]) <= tol
    });
    fits.then_some((motion, u))
}

fn carry(m: &[f64; 4], u: [f64; 2]) -> [f32; 2] {
    let [c, s, tx, ty] = *m;
    [
        (c * u[0] - s * u[1] + tx) as f32,
        (s * u[0] + c * u[1] + ty) as f32,
    ]
}

/// The whole trajectory of a track seen over `span` from frame `first`, carried by its group
/// (steps 2–5 of the module's rule), or `None`.
fn bridge_one(
    complete: &[FeatureTrack],
    first: usize,
    span: &[[f32; 2]],
    frames: usize,
    tol: f32,
) -> Option<Vec<[f32; 2]>> {
    let at = span[0];
    let mut near: Vec<(f32, u32)> = complete
        .iter()
        .enumerate()
        .map(|(j, f)| {
            let q = f.positions[first];
            ((q[0] - at[0]).hypot(q[1] - at[1]), j as u32)
        })
        .collect();
    let k = BRIDGE_NEIGHBOURS.min(near.len());
    near.select_nth_unstable_by(k - 1, |a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
    near.truncate(k);
    near.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
    let last = first + span.len();
    let steady = |j: u32| pair_range(&complete[j as usize].positions[first..last], span) <= tol;
    let candidates: Vec<u32> = near
        .iter()
        .map(|&(_, j)| j)
        .filter(|&j| steady(j))
        .collect();
    let group = largest_rigid_set(complete, &candidates, tol);
    if group.len() < BRIDGE_MIN_ANCHORS {
        return None;
    }
    let (motion, u) = carried_by(complete, &group, first, span, tol)?;
    // The group's body: the complete tracks rigid with its first member over the whole sequence.
    let in_body: Vec<bool> = complete
        .iter()
        .map(|f| pair_range(&complete[group[0] as usize].positions, &f.positions) <= tol)
        .collect();
    // No other body may explain the span as well: two bodies that moved together through it (a
    // slide that did not slide then) fit it equally, however far apart their features. Single
    // tracks of other bodies keep a distance by coincidence (the test constrains one degree of
    // freedom); a rival is a rigid group of them whose motion also carries the track.
    let others: Vec<u32> = (0..complete.len() as u32)
        .filter(|&j| !in_body[j as usize] && steady(j))
        .collect();
    let rival = largest_rigid_set(complete, &others, tol);
    if rival.len() >= BRIDGE_MIN_ANCHORS && carried_by(complete, &rival, first, span, tol).is_some()
    {
        return None;
    }
    let whole: Vec<[f32; 2]> = (0..frames)
        .map(|k| {
            if (first..last).contains(&k) {
                span[k - first]
            } else {
                carry(&motion[k], u)
            }
        })
        .collect();
    // A few anchors at one end of a link carry a point at the other end with their rotation's
    // error times the lever: the carried track must stay rigid with most of the body.
    let body = in_body.iter().filter(|&&b| b).count();
    let rigid_with = complete
        .iter()
        .zip(&in_body)
        .filter(|(f, &b)| b && pair_range(&f.positions, &whole) <= tol)
        .count();
    if (rigid_with as f32) < BRIDGE_MIN_BODY_FRACTION * body as f32 {
        return None;
    }
    Some(whole)
}

#[cfg(test)]
mod tests {
    use crate::{build_graph, GraphParams};
    use articulate_traj::{FrameRecord, Status, TrackHeader, TrackPoint, TrackSetBuilder};

    const FRAMES: u32 = 40;
    /// Frame from which body 1 moves.
    const START: u32 = 10;
    /// Frame from which body 2 moves with body 1.
    const JOIN: u32 = 25;

    /// Deterministic noise in [-0.05, 0.05] px.
    fn noise(i: u32, f: u32, c: u32) -> f32 {
        let x = (i.wrapping_mul(2_654_435_761) ^ f.wrapping_mul(40_503) ^ c.wrapping_mul(97))
            .wrapping_mul(2_246_822_519);
        ((x >> 8) % 1001) as f32 / 10_000.0 - 0.05
    }

    /// Body 1 turns about (300, 240) by 0.01 rad and moves 1 px right per frame from `START`.
    fn body1(p: [f32; 2], f: u32) -> [f32; 2] {
        let t = f.saturating_sub(START) as f32;
        let (s, c) = (0.01 * t).sin_cos();
        let (dx, dy) = (p[0] - 300.0, p[1] - 240.0);
        [300.0 + c * dx - s * dy + t, 240.0 + s * dx + c * dy]
    }

    /// Body 2 stands still until `JOIN`, then moves as body 1 does from there.
    fn body2(p: [f32; 2], f: u32) -> [f32; 2] {
        if f <= JOIN {
            return p;
        }
        // Body 1's motion from frame JOIN to f, applied to p.
        let (a, b) = (body1([0.0, 0.0], JOIN), body1([1.0, 0.0], JOIN));
        let th0 = (b[1] - a[1]).atan2(b[0] - a[0]);
        let (a1, b1) = (body1([0.0, 0.0], f), body1([1.0, 0.0], f));
        let th = (b1[1] - a1[1]).atan2(b1[0] - a1[0]) - th0;
        let (s, c) = th.sin_cos();
        let pivot = body1([300.0, 240.0], JOIN);
        let moved = body1([300.0, 240.0], f);
        let (dx, dy) = (p[0] - pivot[0], p[1] - pivot[1]);
        [moved[0] + c * dx - s * dy, moved[1] + s * dx + c * dy]
    }

    /// A feature: id, frame-0 position, body (0 background, 1, 2), tracked frames.
    struct Feature {
        id: u32,
        at: [f32; 2],
        body: u8,
        frames: std::ops::Range<u32>,
    }

    fn position(f: &Feature, frame: u32) -> [f32; 2] {
        let p = match f.body {
            0 => f.at,
            1 => body1(f.at, frame),
            _ => body2(f.at, frame),
        };
        [p[0] + noise(f.id, frame, 0), p[1] + noise(f.id, frame, 1)]
    }

    /// The scene's complete features (a background grid, a 5x4 grid on body 1, a 5x3 grid on
    /// body 2 just below it) and `extra` partial ones.
    fn scene(extra: Vec<Feature>) -> (articulate_traj::TrackSet, Vec<Feature>) {
        // (count, columns, first point, spacing, body) of each grid.
        let grids = [
            (48u32, 8u32, [30.0f32, 30.0f32], [80.0f32, 80.0f32], 0u8),
            (20, 5, [300.0, 200.0], [9.0, 8.0], 1),
            (15, 5, [300.0, 236.0], [9.0, 8.0], 2),
        ];
        let mut fs = Vec::new();
        for (count, cols, origin, step, body) in grids {
            for k in 0..count {
                let at = [
                    origin[0] + step[0] * (k % cols) as f32,
                    origin[1] + step[1] * (k / cols) as f32,
                ];
                let id = fs.len() as u32;
                fs.push(partial(id, at, body, 0..FRAMES));
            }
        }
        fs.extend(extra);
        let mut b = TrackSetBuilder::new(TrackHeader::new(640, 480, "bridge"));
        for frame in 0..FRAMES {
            let mut points = Vec::new();
            for f in &fs {
                if f.frames.contains(&frame) {
                    let p = position(f, frame);
                    points.push(TrackPoint::tracked(f.id, p[0], p[1]));
                } else if frame == f.frames.end {
                    let p = position(f, frame - 1);
                    points.push(TrackPoint {
                        id: f.id,
                        x: p[0],
                        y: p[1],
                        status: Status::Diverged,
                    });
                }
            }
            points.sort_by_key(|p| p.id);
            b.push(&FrameRecord { frame, points }).unwrap();
        }
        (b.build(), fs)
    }

    fn on() -> GraphParams {
        GraphParams {
            bridge: true,
            ..GraphParams::default()
        }
    }

    fn partial(id: u32, at: [f32; 2], body: u8, frames: std::ops::Range<u32>) -> Feature {
        Feature {
            id,
            at,
            body,
            frames,
        }
    }

    #[test]
    fn a_track_seen_for_part_of_the_motion_is_carried_by_its_body_and_joins_it() {
        let extra = vec![
            // Starts late (re-detected), and ends early (covered), on body 1.
            partial(1000, [318.0, 204.0], 1, 15..FRAMES),
            partial(1001, [322.0, 212.0], 1, 0..22),
        ];
        let (tracks, fs) = scene(extra);
        let g = build_graph(&tracks, &on()).unwrap();
        g.validate().unwrap();
        let ids: Vec<u32> = g.bridged.iter().map(|b| b.id).collect();
        assert_eq!(ids, vec![1000, 1001]);
        assert_eq!(
            (g.bridged[0].first_frame, g.bridged[0].last_frame),
            (15, FRAMES - 1)
        );
        assert_eq!((g.bridged[1].first_frame, g.bridged[1].last_frame), (0, 21));
        assert_eq!(g.features.len(), fs.len());
        assert_eq!(g.dropped_features, 0);
        for id in [1000u32, 1001] {
            let v = g.features.iter().position(|f| f.id == id).unwrap();
            let f = fs.iter().find(|f| f.id == id).unwrap();
            for (frame, p) in g.features[v].positions.iter().enumerate() {
                let q = body1(f.at, frame as u32);
                let err = (p[0] - q[0]).hypot(p[1] - q[1]);
                assert!(
                    err < 0.15,
                    "feature {id} frame {frame}: {err} px from its truth"
                );
            }
            // Joined to body 1's features, and to nothing else.
            for e in &g.edges {
                let (a, b) = (e[0] as usize, e[1] as usize);
                if a == v || b == v {
                    let other = g.features[if a == v { b } else { a }].id;
                    let body = fs.iter().find(|f| f.id == other).unwrap().body;
                    assert_eq!(body, 1, "feature {id} joined to {other} of body {body}");
                }
            }
            let degree = g
                .edges
                .iter()
                .filter(|e| e[0] as usize == v || e[1] as usize == v);
            assert!(degree.count() >= 15);
        }
    }

    #[test]
    fn a_span_without_motion_or_one_that_two_bodies_explain_is_not_bridged() {
        let extra = vec![
            // Body 1 before it moves: every still neighbour fits.
            partial(1000, [318.0, 204.0], 1, 0..START),
            // Body 2 while it moves with body 1, between the two: both groups fit its span.
            partial(1001, [318.0, 232.0], 2, JOIN + 2..FRAMES),
            // Too short a span.
            partial(1002, [322.0, 212.0], 1, 20..26),
        ];
        let (tracks, _) = scene(extra);
        let g = build_graph(&tracks, &on()).unwrap();
        assert!(g.bridged.is_empty(), "{:?}", g.bridged);
        assert_eq!(g.dropped_features, 3);
        // Off (the default), nothing is bridged.
        let extra = vec![partial(1000, [318.0, 204.0], 1, 15..FRAMES)];
        let (tracks, _) = scene(extra);
        let g = build_graph(&tracks, &GraphParams::default()).unwrap();
        assert!(g.bridged.is_empty());
        assert_eq!(g.dropped_features, 1);
    }
}
