//! Rigid-motion consistency of the clusters (see [`crate::HcsParams::rigid_cleanup`]).
//!
//! HCS keeps a vertex in a cluster when it has constant distances to more than half of it. A
//! feature on the neighbouring link close to a hinge passes that test (it hardly moves relative to
//! either link), and so does a feature whose window straddles two links and slides between them.
//! Such a feature bends the body's rigid motion and, with it, every joint estimated from it. So
//! each cluster is fitted, frame by frame, with the least-squares rigid motion of its members
//! (2-D Kabsch), and the member that strays farthest from it is removed while it strays more than
//! the graph's tolerance (the distance change the graph itself calls "constant"), one at a time,
//! since an outlier also pulls the fit. A removed feature, and a noise feature, then joins the
//! body whose fitted motion carries it within the tolerance in every frame, the closest one if
//! several do.

use articulate_graph::FeatureTrack;

/// The per-frame rigid motion of a set of features: rotation (cos, sin) and translation taking
/// frame-0 positions to frame-k positions.
struct RigidMotion {
    frames: Vec<([f64; 2], [f64; 2])>,
}

impl RigidMotion {
    fn fit(features: &[FeatureTrack], members: &[u32]) -> RigidMotion {
        let frames = articulate_graph::rigid_motion(features, members)
            .into_iter()
            .map(|m| ([m[0], m[1]], [m[2], m[3]]))
            .collect();
        RigidMotion { frames }
    }

    /// Largest distance, over frames, between where the motion carries the feature's frame-0
    /// position and where the feature was seen.
    fn stray(&self, f: &FeatureTrack) -> f64 {
        let p0 = [f.positions[0][0] as f64, f.positions[0][1] as f64];
        self.frames
            .iter()
            .zip(&f.positions)
            .map(|(([c, s], t), q)| {
                let x = c * p0[0] - s * p0[1] + t[0];
                let y = s * p0[0] + c * p0[1] + t[1];
                (x - q[0] as f64).hypot(y - q[1] as f64)
            })
            .fold(0.0, f64::max)
    }
}

/// Remove from `members` (into `removed`) the member its fitted rigid motion carries worst while it
/// strays more than `tol`, one at a time (an outlier also pulls the fit); the motion of what is
/// left, or `None` once fewer than `min_size` remain (the rest stays in `members`).
fn make_rigid(
    features: &[FeatureTrack],
    members: &mut Vec<u32>,
    tol: f64,
    min_size: usize,
    removed: &mut Vec<u32>,
) -> Option<RigidMotion> {
    loop {
        if members.len() < min_size {
            return None;
        }
        let motion = RigidMotion::fit(features, members);
        let (worst, stray) = members
            .iter()
            .enumerate()
            .map(|(i, &m)| (i, motion.stray(&features[m as usize])))
            .fold((0, f64::NEG_INFINITY), |a, b| if b.1 > a.1 { b } else { a });
        if stray <= tol {
            return Some(motion);
        }
        removed.push(members.remove(worst));
    }
}

/// Whether `members` hold a rigid core: `min_size` of them that their own fitted motion carries
/// within `core_px` in every frame (strays removed one at a time, as [`rigid_cleanup`] does).
pub(crate) fn has_rigid_core(
    features: &[FeatureTrack],
    members: &[u32],
    core_px: f32,
    min_size: usize,
) -> bool {
    let mut core = members.to_vec();
    make_rigid(
        features,
        &mut core,
        core_px as f64,
        min_size.max(2),
        &mut Vec::new(),
    )
    .is_some()
}

/// Remove from each cluster the members its rigid motion does not carry within `tolerance_px`,
/// drop clusters left smaller than `min_size`, then give every removed or noise feature to the
/// body that carries it best within the tolerance. Clusters stay sorted, largest first (ties by
/// smallest vertex), noise sorted.
pub(crate) fn rigid_cleanup(
    features: &[FeatureTrack],
    tolerance_px: f32,
    min_size: usize,
    clusters: &mut Vec<Vec<u32>>,
    noise: &mut Vec<u32>,
) {
    let tol = tolerance_px as f64;
    let min_size = min_size.max(2);
    let mut loose: Vec<u32> = std::mem::take(noise);
    let mut kept: Vec<(Vec<u32>, RigidMotion)> = Vec::new();
    for mut members in std::mem::take(clusters) {
        match make_rigid(features, &mut members, tol, min_size, &mut loose) {
            Some(m) => kept.push((members, m)),
            None => loose.extend(members),
        }
    }
    loose.sort_unstable();
    for v in loose {
        let f = &features[v as usize];
        let best = kept
            .iter()
            .enumerate()
            .map(|(k, (_, m))| (k, m.stray(f)))
            .filter(|&(_, s)| s <= tol)
            .fold(None, |a: Option<(usize, f64)>, b| match a {
                Some(a) if a.1 <= b.1 => Some(a),
                _ => Some(b),
            });
        match best {
            Some((k, _)) => kept[k].0.push(v),
            None => noise.push(v),
        }
    }
    for (members, _) in &mut kept {
        members.sort_unstable();
    }
    *clusters = kept.into_iter().map(|(m, _)| m).collect();
    clusters.sort_by(|a, b| b.len().cmp(&a.len()).then(a[0].cmp(&b[0])));
    noise.sort_unstable();
}

/// What [`recover_bodies`] asks of a cluster of the noise before it becomes a body.
pub(crate) struct RecoverRule {
    /// The graph's tolerance (px): the unit of `apart`.
    pub tolerance_px: f32,
    /// Its members are carried within this distance by their fitted motion (px): the typical
    /// range of a rigid pair the tolerance was derived from, not the tolerance (a third of it by
    /// default). A body recovered from the noise rests on weaker evidence than HCS's own
    /// clusters, so it must be rigid at the tracks' own precision. Features dragged along a
    /// moving outline (a table feature the sliding board covers, whose window follows the
    /// board's edge) move together within the tolerance, not within this.
    pub rigid_px: f32,
    /// At least this many members are left once the strays are removed.
    pub min_size: usize,
    /// The median of its members' strays from every body's motion exceeds this many tolerances.
    pub apart: f64,
}

/// Bodies HCS peeled apart (see [`crate::HcsParams::recover_peeled`]): clusters of the noise's
/// own subgraph (`noise_clusters`) that stay rigid (members carried within the rule's `rigid_px`
/// by their fitted motion, strays removed as in [`rigid_cleanup`]), whose members have edges, on
/// average, to at most half of every body (HCS's membership rule), and that no body carries (the
/// median of their members' strays from every body's motion exceeds the rule's `apart`
/// tolerances). They become bodies; the rest stays noise.
pub(crate) fn recover_bodies(
    features: &[FeatureTrack],
    edges: &[[u32; 2]],
    rule: &RecoverRule,
    noise_clusters: Vec<Vec<u32>>,
    clusters: &mut Vec<Vec<u32>>,
    noise: &mut Vec<u32>,
) {
    let (tol, apart) = (rule.tolerance_px as f64, rule.apart);
    let rigid = (rule.rigid_px as f64).min(tol);
    let min_size = rule.min_size.max(2);
    let bodies: Vec<RigidMotion> = clusters
        .iter()
        .map(|c| RigidMotion::fit(features, c))
        .collect();
    // The body of every feature (recovered bodies included as they are added).
    let mut label = vec![usize::MAX; features.len()];
    for (k, c) in clusters.iter().enumerate() {
        for &v in c {
            label[v as usize] = k;
        }
    }
    for mut members in noise_clusters {
        if make_rigid(features, &mut members, rigid, min_size, &mut Vec::new()).is_none() {
            continue;
        }
        let apart_from_all = bodies.iter().all(|b| {
            let mut s: Vec<f64> = members
                .iter()
                .map(|&m| b.stray(&features[m as usize]))
                .collect();
            s.sort_by(f64::total_cmp);
            s[s.len() / 2] > apart * tol
        });
        // Edges from the candidate to each body.
        members.sort_unstable();
        let inside = |v: u32| members.binary_search(&v).is_ok();
        let mut to = vec![0usize; clusters.len()];
        for e in edges {
            let (a, b) = (inside(e[0]), inside(e[1]));
            if a != b {
                let o = if a { e[1] } else { e[0] };
                if label[o as usize] != usize::MAX {
                    to[label[o as usize]] += 1;
                }
            }
        }
        // HCS's own membership rule: a vertex belongs with a cluster when it has edges to more
        // than half of it. The candidate belongs with a body when its members have edges, on
        // average, to more than half of that body's features; it is detached when no body is
        // such. (Comparing the edge count with the candidate's internal edges instead fails a
        // link hinged to a body: the few features at the hinge that HCS left in the body each
        // have edges to the whole link. Toy seeds 17, 24, 29: 41 edges to the block against 78
        // inside the arm, 16 against 28, 28 against 55.)
        let detached = to
            .iter()
            .zip(clusters.iter())
            .all(|(&t, c)| 2 * t <= members.len() * c.len());
        if apart_from_all && detached {
            noise.retain(|v| members.binary_search(v).is_err());
            for &v in &members {
                label[v as usize] = clusters.len();
            }
            clusters.push(members);
        }
    }
    clusters.sort_by(|a, b| b.len().cmp(&a.len()).then(a[0].cmp(&b[0])));
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A feature at `p` moved by rotation `theta(k)` about `c` plus translation `t(k)`.
    fn track(
        id: u32,
        p: [f32; 2],
        frames: usize,
        pose: impl Fn(usize) -> (f32, [f32; 2], [f32; 2]),
    ) -> FeatureTrack {
        let positions = (0..frames)
            .map(|k| {
                let (theta, c, t) = pose(k);
                let (s, co) = theta.sin_cos();
                let d = [p[0] - c[0], p[1] - c[1]];
                [
                    c[0] + co * d[0] - s * d[1] + t[0],
                    c[1] + s * d[0] + co * d[1] + t[1],
                ]
            })
            .collect();
        FeatureTrack { id, positions }
    }

    /// Over 20 frames, link A (features 0..8, a row from (40, 100)) stays still; link B
    /// (features 8..16, a row from (110, 100 + b_dy)) turns about (100, 100) by up to 0.5 rad.
    /// Returns the features and B's motion.
    #[allow(clippy::type_complexity)]
    fn two_links(b_dy: f32) -> (Vec<FeatureTrack>, fn(usize) -> (f32, [f32; 2], [f32; 2])) {
        let still = |_k: usize| (0.0f32, [0.0f32, 0.0], [0.0f32, 0.0]);
        let turn: fn(usize) -> (f32, [f32; 2], [f32; 2]) =
            |k| (0.025 * k as f32, [100.0, 100.0], [0.0, 0.0]);
        let mut features = Vec::new();
        for i in 0..8 {
            features.push(track(i, [40.0 + 7.0 * i as f32, 100.0], 20, still));
        }
        for i in 0..8 {
            features.push(track(
                8 + i,
                [110.0 + 7.0 * i as f32, 100.0 + b_dy],
                20,
                turn,
            ));
        }
        (features, turn)
    }

    #[test]
    fn a_feature_of_the_other_link_leaves_and_joins_its_own_body() {
        let (mut features, turn) = two_links(0.0);
        // Feature 16 lies on B 12 px from the hinge, but HCS put it in A's cluster.
        features.push(track(16, [112.0, 100.0], 20, turn));
        let mut clusters = vec![(0..8).chain([16]).collect::<Vec<u32>>(), (8..16).collect()];
        let mut noise = vec![];
        rigid_cleanup(&features, 1.0, 4, &mut clusters, &mut noise);
        assert_eq!(clusters[0], (8..17).collect::<Vec<u32>>());
        assert_eq!(clusters[1], (0..8).collect::<Vec<u32>>());
        assert!(noise.is_empty());
    }

    #[test]
    fn a_drifting_feature_becomes_noise_and_small_clusters_go() {
        let frames = 10;
        let still = |_k: usize| (0.0f32, [0.0f32, 0.0], [0.0f32, 0.0]);
        let mut features: Vec<FeatureTrack> = (0..6)
            .map(|i| track(i, [10.0 * i as f32, 0.0], frames, still))
            .collect();
        // Slides 0.3 px per frame: 2.7 px off by the end.
        features.push(track(6, [30.0, 20.0], frames, |k| {
            (0.0, [0.0, 0.0], [0.3 * k as f32, 0.0])
        }));
        let mut clusters = vec![(0..7).collect::<Vec<u32>>()];
        let mut noise = vec![];
        rigid_cleanup(&features, 1.0, 4, &mut clusters, &mut noise);
        assert_eq!(clusters, vec![(0..6).collect::<Vec<u32>>()]);
        assert_eq!(noise, vec![6]);
        // With 4 required and 3 consistent members left, the cluster dissolves.
        let mut clusters = vec![vec![0, 1, 2, 6]];
        let mut noise = vec![];
        rigid_cleanup(&features, 1.0, 4, &mut clusters, &mut noise);
        assert!(clusters.is_empty());
        assert_eq!(noise, vec![0, 1, 2, 6]);
    }

    /// Every edge among `vs`.
    fn clique(vs: &[u32]) -> Vec<[u32; 2]> {
        let mut e = Vec::new();
        for (k, &a) in vs.iter().enumerate() {
            for &b in &vs[k + 1..] {
                e.push([a.min(b), a.max(b)]);
            }
        }
        e
    }

    /// [`recover_bodies`] of `candidate`, which is all the noise, beside `clusters`: the clusters
    /// and the noise after it.
    fn recover(
        features: &[FeatureTrack],
        edges: &[[u32; 2]],
        rule: &RecoverRule,
        mut clusters: Vec<Vec<u32>>,
        candidate: Vec<u32>,
    ) -> (Vec<Vec<u32>>, Vec<u32>) {
        let mut noise = candidate.clone();
        recover_bodies(
            features,
            edges,
            rule,
            vec![candidate],
            &mut clusters,
            &mut noise,
        );
        (clusters, noise)
    }

    const RULE: RecoverRule = RecoverRule {
        tolerance_px: 1.0,
        rigid_px: 1.0,
        min_size: 4,
        apart: 3.0,
    };

    #[test]
    fn a_peeled_link_is_recovered_but_fragments_and_attached_groups_stay_noise() {
        let (features, _) = two_links(4.0);
        let a: Vec<u32> = (0..8).collect();
        let b: Vec<u32> = (8..16).collect();
        let mut edges = clique(&a);
        edges.extend(clique(&b));
        // HCS left B as noise: it comes back as a body.
        let (clusters, noise) = recover(&features, &edges, &RULE, vec![a.clone()], b.clone());
        assert_eq!(clusters, vec![a.clone(), b.clone()]);
        assert!(noise.is_empty());
        // A group that A's motion carries is a fragment of A, not a body.
        let (clusters, noise) = recover(
            &features,
            &edges,
            &RULE,
            vec![(0..4).collect()],
            (4..8).collect(),
        );
        assert_eq!(clusters.len(), 1);
        assert_eq!(noise, (4..8).collect::<Vec<u32>>());
        // B joined to A by more edges than half of its own (features at a hinge): stays noise.
        let mut attached = edges.clone();
        for &u in &b {
            for &v in &a {
                attached.push([v, u]);
            }
        }
        let (clusters, noise) = recover(&features, &attached, &RULE, vec![a.clone()], b.clone());
        assert_eq!(clusters, vec![a]);
        assert_eq!(noise, b);
    }

    #[test]
    fn a_link_whose_hinge_features_stayed_in_the_body_is_recovered() {
        let (features, _) = two_links(4.0);
        // HCS left B's three features nearest the hinge (8, 9, 10) in A's body, each with edges
        // to all of B: 15 edges from the other five to the body, against 10 among them. They
        // reach 3 of the body's 11 features each, so they are B, not part of A's body.
        let body: Vec<u32> = (0..11).collect();
        let rest: Vec<u32> = (11..16).collect();
        let mut edges = clique(&(0..8).collect::<Vec<u32>>());
        edges.extend(clique(&(8..16).collect::<Vec<u32>>()));
        for u in 8..11 {
            for v in 0..8 {
                edges.push([v, u]);
            }
        }
        let (clusters, noise) = recover(&features, &edges, &RULE, vec![body.clone()], rest.clone());
        assert_eq!(clusters, vec![body, rest]);
        assert!(noise.is_empty());
    }

    #[test]
    fn a_group_rigid_only_within_the_tolerance_is_not_recovered() {
        let (mut features, _) = two_links(4.0);
        // B's features wobble by up to 0.4 px, each its own way: within the tolerance (1 px) of a
        // rigid motion, not within a rigid pair's typical range (0.3 px).
        for (k, f) in features.iter_mut().enumerate().skip(8) {
            for (t, p) in f.positions.iter_mut().enumerate() {
                let phase = (t * (k + 1)) as f32 * 0.7;
                p[0] += 0.4 * phase.sin();
                p[1] += 0.4 * phase.cos();
            }
        }
        let b: Vec<u32> = (8..16).collect();
        let edges = clique(&b);
        let a: Vec<u32> = (0..8).collect();
        let strict = RecoverRule {
            rigid_px: 0.3,
            ..RULE
        };
        let (clusters, noise) = recover(&features, &edges, &strict, vec![a.clone()], b.clone());
        assert_eq!(clusters, vec![a.clone()]);
        assert_eq!(noise, b);
        // At the tolerance it would be a body.
        let (clusters, _) = recover(&features, &edges, &RULE, vec![a.clone()], b.clone());
        assert_eq!(clusters.len(), 2);
    }
}
