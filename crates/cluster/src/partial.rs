//! Partial bodies: a rigid body founded on features lost before the end of the interaction.
//!
//! The paper's graph holds only features tracked in every frame. When the manipulator passes over
//! a link (or another object's manipulator does), most of the link's features are lost on the way
//! and the few left are noise: the link has no body, although its features showed its motion
//! while they were tracked. This step ([`crate::HcsParams::partial_bodies`]) runs after the
//! clustering of the complete tracks and founds a body on the *partial vertices* of the graph
//! (`articulate_graph::DistanceGraph::partial`, features of frame 0 tracked for a prefix of the
//! frames) and the noise, **only where the complete tracks leave no body**:
//!
//! 1. A candidate is a noise vertex (partial or complete) that no body explains and every body
//!    contradicts. Body `B` *explains* it when `B`'s rigid motion (2-D Kabsch of its vertices,
//!    frame 0 to `t`) carries its frame-0 position to within the graph's tolerance of where it was
//!    tracked, in every frame it was tracked in; `B` *contradicts* it from the first frame where
//!    it is more than [`STATIC_MOVING_MULTIPLE`](articulate_graph::STATIC_MOVING_MULTIPLE)
//!    tolerances off (the graph's own margin between still and moving). A feature that some body
//!    explains is already accounted for; one that a body neither explains nor contradicts is
//!    ambiguous, and neither founds anything. Nor does one whose frame-0 neighbourhood (its
//!    8 nearest features) is mostly features of the bodies found.
//! 2. Two candidates are joined when their distance stays within the tolerance over the frames
//!    both were tracked in, and those frames reach past the frame from which every body
//!    contradicts each of them: the pair is rigid over a span in which it moved unlike every body.
//! 3. HCS on that graph, as on the complete one; clusters of
//!    [`min_body_features`](crate::HcsParams::min_body_features) or more are kept.
//! 4. A cluster's body is observed for the longest prefix of frames in which at least
//!    `min_body_features` of its members were tracked and already contradicted by every body;
//!    those members are its vertices ([`crate::Body::observed_frames`]), the rest stay noise.
//!    The body must be *anchored*: one member at least tracked to the last frame, one at least
//!    partial. A moving outline (the manipulator's, a link's) drags the features at its edge
//!    along, rigidly, for many frames before the tracker loses them. On the simulator's toy
//!    pushed three times, 5 of the 7 spurious partial bodies found without this test were such
//!    groups that lost all their features; a link the manipulator covers keeps features on its
//!    uncovered part. A group of complete tracks alone is the complete rules' business, not this
//!    step's.
//!
//! The joint stage drops a partial body jointed to the background (`articulate_joints::find_joints`).
//! These rules still let through groups of table features that the paper's toy drags along on
//! the wood table, which is why the step is off by default (`docs/results.md`, "Partial bodies").
//!
//! The complete tracks' bodies are not touched, so a scene the paper's rule already explains gives
//! the same bodies. The joint stage analyses a pair with a partial body on the frames both bodies
//! were observed in.

use articulate_graph::{pair_range, rigid_motion, FeatureTrack, STATIC_MOVING_MULTIPLE};

use crate::hcs::{hcs, HcsParams};
use crate::ClusterError;

/// Frame-0 neighbours looked at for a candidate's territory (step 1): 8.
const TERRITORY_NEIGHBOURS: usize = 8;

/// A candidate of step 1: its vertex, frames tracked, and the frame count from which every body
/// contradicts it.
struct Candidate {
    vertex: u32,
    observed: usize,
    apart_from: usize,
}

/// The partial bodies of a clustered graph: `(vertices sorted, frames observed)` per new body.
/// `clusters` are the bodies of the complete tracks, `candidates` the noise vertices (complete or
/// partial) with `observed(v)` frames tracked each.
pub(crate) fn partial_bodies(
    features: &[FeatureTrack],
    observed: impl Fn(u32) -> usize,
    tolerance_px: f32,
    clusters: &[Vec<u32>],
    noise: &[u32],
    params: &HcsParams,
) -> Result<Vec<(Vec<u32>, u32)>, ClusterError> {
    let min_size = params.min_body_features.max(2) as usize;
    if clusters.is_empty() || noise.len() < min_size {
        return Ok(Vec::new());
    }
    let tol = f64::from(tolerance_px);
    let frames = features[0].positions.len();
    let apart = f64::from(STATIC_MOVING_MULTIPLE) * tol;
    let motions: Vec<Vec<[f64; 4]>> = clusters
        .iter()
        .map(|cl| rigid_motion(features, cl))
        .collect();
    let pos = |v: u32, t: usize| {
        let q = features[v as usize].positions[t];
        [f64::from(q[0]), f64::from(q[1])]
    };
    // Whether a vertex belongs to a body of the complete tracks, and the frame-0 positions.
    let mut in_body = vec![false; features.len()];
    for cl in clusters {
        for &v in cl {
            in_body[v as usize] = true;
        }
    }
    let start: Vec<[f64; 2]> = (0..features.len() as u32).map(|v| pos(v, 0)).collect();
    let in_territory = |v: u32| {
        let p = start[v as usize];
        let mut near: Vec<(f64, bool)> = start
            .iter()
            .enumerate()
            .filter(|&(u, _)| u != v as usize)
            .map(|(u, q)| ((q[0] - p[0]).hypot(q[1] - p[1]), in_body[u]))
            .collect();
        let k = TERRITORY_NEIGHBOURS.min(near.len());
        if k == 0 {
            return false;
        }
        near.select_nth_unstable_by(k - 1, |a, b| a.0.total_cmp(&b.0));
        2 * near[..k].iter().filter(|x| x.1).count() > k
    };
    let candidates: Vec<Candidate> = noise
        .iter()
        .filter_map(|&v| {
            let seen = observed(v);
            if seen < 2 || in_territory(v) {
                return None;
            }
            let p0 = pos(v, 0);
            let mut apart_from = 0;
            for m in &motions {
                let mut first_apart = None;
                for (t, r) in m.iter().enumerate().take(seen) {
                    let q = pos(v, t);
                    let c = [
                        r[0] * p0[0] - r[1] * p0[1] + r[2],
                        r[1] * p0[0] + r[0] * p0[1] + r[3],
                    ];
                    if (q[0] - c[0]).hypot(q[1] - c[1]) > apart {
                        first_apart = Some(t);
                        break;
                    }
                }
                // Never `apart` (also: never off by more than the tolerance, explained): no
                // evidence against this body.
                apart_from = apart_from.max(first_apart? + 1);
            }
            Some(Candidate {
                vertex: v,
                observed: seen,
                apart_from,
            })
        })
        .collect();
    if candidates.len() < min_size {
        return Ok(Vec::new());
    }
    let n = candidates.len();
    let mut edges = Vec::new();
    for i in 0..n {
        for j in i + 1..n {
            let (a, b) = (&candidates[i], &candidates[j]);
            let span = a.observed.min(b.observed);
            if span <= a.apart_from.max(b.apart_from) {
                continue;
            }
            let (pa, pb) = (
                &features[a.vertex as usize].positions,
                &features[b.vertex as usize].positions,
            );
            if pair_range(&pa[..span], &pb[..span]) <= tolerance_px {
                edges.push([i as u32, j as u32]);
            }
        }
    }
    let found = hcs(n as u32, &edges, params)?;
    let mut bodies = Vec::new();
    for cl in found.clusters {
        let members: Vec<&Candidate> = cl.iter().map(|&k| &candidates[k as usize]).collect();
        // The longest prefix with `min_size` members tracked through it and contradicted by
        // every body within it.
        let mut spans: Vec<usize> = members.iter().map(|m| m.observed).collect();
        spans.sort_unstable_by(|a, b| b.cmp(a));
        spans.dedup();
        for f in spans {
            let kept: Vec<u32> = members
                .iter()
                .filter(|m| m.observed >= f && m.apart_from < f)
                .map(|m| m.vertex)
                .collect();
            // Anchored: one member at least was tracked to the end (a group whose every feature
            // was lost may be features the manipulator dragged along until it lost them), and
            // one at least is partial (a group of complete tracks alone is the complete rules'
            // decision, made above).
            let anchored = kept.iter().any(|&v| observed(v) == frames)
                && kept.iter().any(|&v| observed(v) < frames);
            if kept.len() >= min_size && anchored {
                let mut kept = kept;
                kept.sort_unstable();
                bodies.push((kept, f as u32));
                break;
            }
        }
    }
    Ok(bodies)
}
