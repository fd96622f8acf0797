//! Property tests: the fast minimum cut against brute force and the reference, HCS on planted
//! partitions, determinism across thread counts.

use articulate_cluster::mincut::{cut_weight, min_cut, stoer_wagner_reference, MinCut};
use articulate_cluster::testing::planted_partition;
use articulate_cluster::{hcs, hcs_weighted, Clustering, HcsParams};
use proptest::collection::vec;
use proptest::prelude::*;

type Edges = Vec<(u32, u32, u32)>;

fn brute_force(n: u32, edges: &[(u32, u32, u32)]) -> u64 {
    // Every side not containing vertex 0: subsets of 1..n, non-empty.
    let mut best = u64::MAX;
    for mask in 1u32..(1 << (n - 1)) {
        let side: Vec<u32> = (1..n).filter(|&v| mask >> (v - 1) & 1 == 1).collect();
        best = best.min(cut_weight(n, edges, &side));
    }
    best
}

fn check_cut(n: u32, edges: &[(u32, u32, u32)], c: &MinCut) {
    assert!(!c.side.is_empty(), "empty side");
    assert!((c.side.len() as u32) < n, "side is everything");
    assert!(
        c.side.windows(2).all(|w| w[0] < w[1]),
        "side not sorted: {:?}",
        c.side
    );
    assert!(
        c.side[0] != 0 && *c.side.last().unwrap() < n,
        "side {:?}",
        c.side
    );
    assert_eq!(
        cut_weight(n, edges, &c.side),
        c.weight,
        "reported weight is not the side's cut"
    );
}

fn small_graph(max_n: u32, max_w: u32) -> impl Strategy<Value = (u32, Edges)> {
    (2u32..=max_n).prop_flat_map(move |n| {
        let m = (n * n) as usize;
        (Just(n), vec((0..n, 0..n, 0u32..=max_w), 0..m.max(1)))
    })
}

/// A graph that is usually connected: a random spanning tree plus random extra (parallel) edges.
fn connected_graph(max_n: u32, max_w: u32) -> impl Strategy<Value = (u32, Edges)> {
    (2u32..=max_n).prop_flat_map(move |n| {
        let tree = vec((any::<u32>(), 1u32..=max_w), (n - 1) as usize);
        let extra = vec((0..n, 0..n, 1u32..=max_w), 0..(3 * n) as usize);
        (Just(n), tree, extra).prop_map(|(n, tree, extra)| {
            let mut e: Edges = tree
                .iter()
                .enumerate()
                .map(|(i, &(r, w))| (i as u32 + 1, r % (i as u32 + 1), w))
                .collect();
            e.extend(extra);
            (n, e)
        })
    })
}

proptest! {
    #![proptest_config(ProptestConfig { failure_persistence: None, cases: 400, ..ProptestConfig::default() })]

    #[test]
    fn fast_min_cut_is_the_brute_force_minimum_weighted((n, e) in small_graph(13, 6)) {
        let c = min_cut(n, &e).unwrap();
        prop_assert_eq!(c.weight, brute_force(n, &e));
        check_cut(n, &e, &c);
    }

    #[test]
    fn fast_min_cut_is_the_brute_force_minimum_connected((n, e) in connected_graph(14, 4)) {
        let c = min_cut(n, &e).unwrap();
        prop_assert_eq!(c.weight, brute_force(n, &e));
        check_cut(n, &e, &c);
    }

    #[test]
    fn fast_min_cut_is_the_brute_force_minimum_unweighted((n, e) in small_graph(13, 1)) {
        // Weight 0 or 1, and duplicates: an unweighted multigraph with some missing edges.
        let c = min_cut(n, &e).unwrap();
        prop_assert_eq!(c.weight, brute_force(n, &e));
        check_cut(n, &e, &c);
    }

    #[test]
    fn reference_is_the_brute_force_minimum((n, e) in small_graph(12, 5)) {
        let c = stoer_wagner_reference(n, &e).unwrap();
        prop_assert_eq!(c.weight, brute_force(n, &e));
        check_cut(n, &e, &c);
    }
}

proptest! {
    #![proptest_config(ProptestConfig { failure_persistence: None, cases: 200, ..ProptestConfig::default() })]

    #[test]
    fn fast_equals_reference_on_larger_graphs((n, e) in connected_graph(60, 9)) {
        let f = min_cut(n, &e).unwrap();
        let r = stoer_wagner_reference(n, &e).unwrap();
        prop_assert_eq!(f.weight, r.weight);
        check_cut(n, &e, &f);
        check_cut(n, &e, &r);
    }

    #[test]
    fn fast_equals_reference_on_unit_graphs((n, e) in connected_graph(60, 1)) {
        let f = min_cut(n, &e).unwrap();
        let r = stoer_wagner_reference(n, &e).unwrap();
        prop_assert_eq!(f.weight, r.weight);
        check_cut(n, &e, &f);
    }
}

proptest! {
    #![proptest_config(ProptestConfig { failure_persistence: None, cases: 24, ..ProptestConfig::default() })]

    #[test]
    fn fast_equals_reference_on_planted_graphs(n in 40u32..160, k in 1u32..5, cross in 0.0f64..3.0, seed in any::<u64>()) {
        let p = planted_partition(n, k, cross, 0.15, seed);
        let e: Edges = p.edges.iter().map(|&[u, v]| (u, v, 1)).collect();
        let f = min_cut(n, &e).unwrap();
        let r = stoer_wagner_reference(n, &e).unwrap();
        prop_assert_eq!(f.weight, r.weight);
        check_cut(n, &e, &f);
    }

    #[test]
    fn hcs_recovers_planted_bodies(n in 200u32..=400, k in 2u32..=4, cross in 0.0f64..=0.3, noise in 0.1f64..=0.2, seed in any::<u64>()) {
        let p = planted_partition(n, k, cross, noise, seed);
        let c = hcs(p.n, &p.edges, &HcsParams::default()).unwrap();
        prop_assert_eq!(&c.clusters, &p.bodies);
        prop_assert_eq!(&c.noise, &p.noise);
    }
}

/// Edge connectivity of the subgraph induced by `verts`, by the reference algorithm.
fn connectivity(edges: &[(u32, u32, u32)], verts: &[u32]) -> u64 {
    let idx = |v: u32| verts.binary_search(&v).ok().map(|i| i as u32);
    let sub: Edges = edges
        .iter()
        .filter_map(|&(u, v, w)| Some((idx(u)?, idx(v)?, w)))
        .collect();
    stoer_wagner_reference(verts.len() as u32, &sub)
        .unwrap()
        .weight
}

fn check_clustering(n: u32, c: &Clustering, kmin: usize) {
    let mut seen = vec![0u8; n as usize];
    for cl in &c.clusters {
        assert!(cl.len() >= kmin);
        assert!(cl.windows(2).all(|w| w[0] < w[1]));
        for &v in cl {
            seen[v as usize] += 1;
        }
    }
    for &v in &c.noise {
        seen[v as usize] += 1;
    }
    assert!(seen.iter().all(|&s| s == 1), "not a partition");
    assert!(c.noise.windows(2).all(|w| w[0] < w[1]));
    assert!(c
        .clusters
        .windows(2)
        .all(|w| (w[0].len(), std::cmp::Reverse(w[0][0]))
            >= (w[1].len(), std::cmp::Reverse(w[1][0]))));
}

proptest! {
    #![proptest_config(ProptestConfig { failure_persistence: None, cases: 150, ..ProptestConfig::default() })]

    /// On arbitrary graphs: a partition into clusters and noise, every cluster highly connected.
    #[test]
    fn hcs_clusters_are_highly_connected((n, e) in connected_graph(40, 1), dense in 0usize..3) {
        // Densify: add every pair (u, u + d) to make clusters likely.
        let mut e = e;
        for u in 0..n {
            for d in 1..=(dense as u32 * 3) {
                if u + d < n {
                    e.push((u, u + d, 1));
                }
            }
        }
        let simple: Vec<[u32; 2]> = e.iter().map(|&(u, v, _)| [u, v]).collect();
        let c = hcs(n, &simple, &HcsParams::default()).unwrap();
        let mut dedup: Vec<(u32, u32, u32)> = e.iter().filter(|x| x.0 != x.1).map(|&(u, v, _)| (u.min(v), u.max(v), 1)).collect();
        dedup.sort_unstable();
        dedup.dedup();
        check_clustering(n, &c, 4);
        for cl in &c.clusters {
            prop_assert!(2 * connectivity(&dedup, cl) > cl.len() as u64, "cluster {:?} not highly connected", cl);
        }
        // Weighted HCS with unit weights is the same graph and the same rule.
        let w = hcs_weighted(n, &dedup, &HcsParams::default()).unwrap();
        prop_assert_eq!(&w.clusters, &c.clusters);
        // The options keep the invariants.
        let opts = HcsParams { low_degree_removal: true, singleton_adoption: true, ..HcsParams::default() };
        let o = hcs(n, &simple, &opts).unwrap();
        check_clustering(n, &o, 4);
    }

    #[test]
    fn weighted_hcs_clusters_are_highly_connected((n, e) in connected_graph(30, 4)) {
        let c = hcs_weighted(n, &e, &HcsParams::default()).unwrap();
        check_clustering(n, &c, 4);
        for cl in &c.clusters {
            prop_assert!(2 * connectivity(&e, cl) > cl.len() as u64, "cluster {:?} not highly connected", cl);
        }
    }
}

#[test]
fn recovers_distance_graph_shaped_scenes() {
    for (n, k, seed) in [
        (250, 2, 1u64),
        (500, 2, 2),
        (500, 3, 3),
        (500, 5, 4),
        (1000, 4, 5),
        (800, 5, 6),
    ] {
        for noise in [0.1, 0.2] {
            let p = planted_partition(n, k, 0.5, noise, seed);
            let c = hcs(p.n, &p.edges, &HcsParams::default()).unwrap();
            assert_eq!(
                c.clusters, p.bodies,
                "n {n} k {k} seed {seed} noise {noise}"
            );
            assert_eq!(c.noise, p.noise);
        }
    }
}

#[test]
fn result_does_not_depend_on_thread_count() {
    let pool = |t| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(t)
            .build()
            .unwrap()
    };
    for (n, k, cross, seed) in [
        (600, 3, 0.5, 11u64),
        (400, 5, 2.0, 12),
        (300, 4, 6.0, 13),
        (900, 6, 1.0, 14),
    ] {
        let p = planted_partition(n, k, cross, 0.15, seed);
        let params = HcsParams::default();
        let one = pool(1).install(|| hcs(p.n, &p.edges, &params).unwrap());
        let many = pool(4).install(|| hcs(p.n, &p.edges, &params).unwrap());
        let seq = hcs(
            p.n,
            &p.edges,
            &HcsParams {
                parallel: false,
                ..params.clone()
            },
        )
        .unwrap();
        assert_eq!(one, many, "n {n} k {k} cross {cross}");
        assert_eq!(one, seq);
        let opts = HcsParams {
            low_degree_removal: true,
            singleton_adoption: true,
            ..params
        };
        let a = pool(1).install(|| hcs(p.n, &p.edges, &opts).unwrap());
        let b = pool(3).install(|| hcs(p.n, &p.edges, &opts).unwrap());
        assert_eq!(a, b);
    }
}

#[test]
fn singleton_adoption_and_low_degree_removal() {
    // Two 6-cliques C = 0..6 and D = 6..12 joined by 4 edges; v = 12 adjacent to 0..4; 13 hangs off
    // 11. In the whole graph v's trivial cut (4) is a minimum cut, so HCS cuts v off before it
    // separates C from D; afterwards v has 4 of C's 6 vertices as neighbours (2·4 > 6 + 1), so
    // adoption puts it back.
    let mut e = Vec::new();
    for base in [0u32, 6] {
        for u in 0..6 {
            for v in u + 1..6 {
                e.push([base + u, base + v]);
            }
        }
    }
    for i in 0..4 {
        e.push([i, 6 + i]);
        e.push([i, 12]);
    }
    e.push([11, 13]);
    let d = HcsParams::default();
    let plain = hcs(14, &e, &d).unwrap();
    assert_eq!(
        plain.clusters,
        vec![(0..6).collect::<Vec<u32>>(), (6..12).collect()]
    );
    assert_eq!(plain.noise, vec![12, 13]);
    let adopt = hcs(
        14,
        &e,
        &HcsParams {
            singleton_adoption: true,
            ..d.clone()
        },
    )
    .unwrap();
    assert_eq!(
        adopt.clusters,
        vec![vec![0, 1, 2, 3, 4, 5, 12], (6..12).collect()]
    );
    assert_eq!(adopt.noise, vec![13]);
    // Low-degree removal drops 13 (2·1 ≤ 4) without a cut; the rest is unchanged.
    let low = hcs(
        14,
        &e,
        &HcsParams {
            low_degree_removal: true,
            ..d
        },
    )
    .unwrap();
    assert_eq!(low.clusters, plain.clusters);
    assert_eq!(low.noise, plain.noise);
    assert!(
        low.min_cut_calls < plain.min_cut_calls,
        "{} vs {}",
        low.min_cut_calls,
        plain.min_cut_calls
    );
}

#[test]
fn small_and_degenerate_inputs() {
    let d = HcsParams::default();
    assert_eq!(hcs(0, &[], &d).unwrap(), Clustering::default());
    let c = hcs(3, &[[0, 1], [1, 2], [0, 2], [1, 1], [2, 1]], &d).unwrap();
    assert!(c.clusters.is_empty());
    assert_eq!(c.noise, vec![0, 1, 2]);
    assert_eq!(c.min_cut_calls, 0);
    // A triangle is kept when min_body_features allows it.
    let c = hcs(
        3,
        &[[0, 1], [1, 2], [0, 2]],
        &HcsParams {
            min_body_features: 3,
            ..d.clone()
        },
    )
    .unwrap();
    assert_eq!(c.clusters, vec![vec![0, 1, 2]]);
    // min_body_features 0 or 1 act as 2: a single edge is not highly connected, a single vertex
    // never a cluster.
    let c = hcs(
        2,
        &[[0, 1]],
        &HcsParams {
            min_body_features: 0,
            ..d.clone()
        },
    )
    .unwrap();
    assert!(c.clusters.is_empty());
    assert!(hcs(2, &[[0, 2]], &d).is_err());
    assert!(hcs_weighted(2, &[(0, 1, 1), (0, 3, 1)], &d).is_err());
    // Two vertices with a double edge: weighted connectivity 2 > 1.
    let c = hcs_weighted(
        2,
        &[(0, 1, 1), (1, 0, 1)],
        &HcsParams {
            min_body_features: 2,
            ..d
        },
    )
    .unwrap();
    assert_eq!(c.clusters, vec![vec![0, 1]]);
}

/// Graphs that exercise every path of the core/periphery phase: blocks of random size and density
/// (some below the core threshold), blocks joined only through periphery vertices, chains and
/// stars of noise, random weights.
fn messy_graph(max_w: u32) -> impl Strategy<Value = (u32, Edges)> {
    (
        vec((3u32..70, 0.5f64..1.0), 1..6),
        0u32..60,
        0u32..40,
        any::<u64>(),
    )
        .prop_map(move |(blocks, n_noise, n_cross, seed)| {
            let mut rng = articulate_cluster::testing::SplitMix64(seed);
            let mut e = Edges::new();
            let mut start = 0u32;
            let mut spans = Vec::new();
            for &(size, p) in &blocks {
                for u in 0..size {
                    for v in u + 1..size {
                        if rng.next_f64() < p {
                            e.push((start + u, start + v, 1 + rng.below(max_w)));
                        }
                    }
                }
                spans.push((start, size));
                start += size;
            }
            let n_body = start;
            let n = n_body + n_noise;
            for _ in 0..n_cross {
                let (u, v) = (rng.below(n_body), rng.below(n_body));
                e.push((u, v, 1 + rng.below(max_w)));
            }
            // Noise: chains, stars and random attachments.
            for x in n_body..n {
                match rng.below(4) {
                    0 if x > n_body => e.push((x, x - 1, 1 + rng.below(max_w))),
                    1 => {
                        for _ in 0..1 + rng.below(6) {
                            e.push((x, rng.below(n), 1 + rng.below(max_w)));
                        }
                    }
                    2 => {
                        // A bridge between two blocks through x.
                        let (a, b) = (
                            spans[rng.below(spans.len() as u32) as usize],
                            spans[rng.below(spans.len() as u32) as usize],
                        );
                        for _ in 0..1 + rng.below(3) {
                            e.push((x, a.0 + rng.below(a.1), 1 + rng.below(max_w)));
                            e.push((x, b.0 + rng.below(b.1), 1 + rng.below(max_w)));
                        }
                    }
                    _ => {}
                }
            }
            (n, e)
        })
}

fn simple_of(e: &[(u32, u32, u32)]) -> Edges {
    let mut s: Edges = e
        .iter()
        .filter(|x| x.0 != x.1)
        .map(|&(u, v, _)| (u.min(v), u.max(v), 1))
        .collect();
    s.sort_unstable();
    s.dedup();
    s
}

proptest! {
    #![proptest_config(ProptestConfig { failure_persistence: None, cases: 120, ..ProptestConfig::default() })]

    #[test]
    fn hcs_on_messy_graphs_gives_highly_connected_clusters((n, e) in messy_graph(1)) {
        let s = simple_of(&e);
        let pairs: Vec<[u32; 2]> = s.iter().map(|&(u, v, _)| [u, v]).collect();
        let c = hcs(n, &pairs, &HcsParams::default()).unwrap();
        check_clustering(n, &c, 4);
        for cl in &c.clusters {
            prop_assert!(2 * connectivity(&s, cl) > cl.len() as u64, "cluster {:?} not highly connected", cl);
        }
        let seq = hcs(n, &pairs, &HcsParams { parallel: false, ..HcsParams::default() }).unwrap();
        prop_assert_eq!(&seq, &c);
        let opts = HcsParams { low_degree_removal: true, singleton_adoption: true, ..HcsParams::default() };
        check_clustering(n, &hcs(n, &pairs, &opts).unwrap(), 4);
    }

    #[test]
    fn weighted_hcs_on_messy_graphs_gives_highly_connected_clusters((n, e) in messy_graph(3)) {
        let c = hcs_weighted(n, &e, &HcsParams::default()).unwrap();
        check_clustering(n, &c, 4);
        for cl in &c.clusters {
            prop_assert!(2 * connectivity(&e, cl) > cl.len() as u64, "cluster {:?} not highly connected", cl);
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig { failure_persistence: None, cases: 300, ..ProptestConfig::default() })]

    /// Any text: the parser answers (never panics), and errors name a line that exists.
    #[test]
    fn edge_list_parser_never_panics(text in "([0-9 #x\\-\t]{0,12}\n){0,8}") {
        match articulate_cluster::parse_edge_list(&text) {
            Ok(list) => {
                prop_assert!(list.edges.iter().all(|&(u, v, w)| u < list.n() && v < list.n() && u != v && w > 0));
                list.cluster(&HcsParams::default()).unwrap();
            }
            Err(articulate_cluster::ClusterError::Parse { line, .. }) => {
                prop_assert!(line >= 1 && line <= text.lines().count());
            }
            Err(e) => prop_assert!(false, "unexpected error {e}"),
        }
    }

    /// Written edge lists parse back to the same graph, with ids mapped densely in order.
    #[test]
    fn edge_list_round_trip(edges in vec((0u32..1000, 0u32..1000, proptest::option::of(1u32..9)), 0..30)) {
        let text: String = edges.iter().map(|&(u, v, w)| match w {
            Some(w) => format!("{u}\t{v} {w}  # c\n"),
            None => format!("{u} {v}\n"),
        }).collect();
        let list = articulate_cluster::parse_edge_list(&text).unwrap();
        prop_assert_eq!(list.weighted, edges.iter().any(|e| e.2.is_some()));
        let back: Vec<(u32, u32, u32)> = list.edges.iter().map(|&(u, v, w)| (list.ids[u as usize], list.ids[v as usize], w)).collect();
        let want: Vec<(u32, u32, u32)> = edges.iter().filter(|e| e.0 != e.1).map(|&(u, v, w)| (u, v, w.unwrap_or(1))).collect();
        prop_assert_eq!(back, want);
        prop_assert!(list.ids.windows(2).all(|w| w[0] < w[1]));
    }
}

/// Textbook HCS (Hartuv & Shamir 2000) on the reference Stoer–Wagner cut: split every connected
/// subgraph of 4 or more vertices at a global minimum cut until its edge connectivity exceeds n/2.
fn textbook_hcs(vertices: Vec<u32>, edges: &[[u32; 2]], clusters: &mut Vec<Vec<u32>>) {
    // Connected components of the induced subgraph.
    let mut index = std::collections::BTreeMap::new();
    for (i, &v) in vertices.iter().enumerate() {
        index.insert(v, i);
    }
    let local: Vec<(u32, u32, u32)> = edges
        .iter()
        .filter_map(|e| Some((*index.get(&e[0])? as u32, *index.get(&e[1])? as u32, 1)))
        .collect();
    let n = vertices.len();
    let mut comp = vec![usize::MAX; n];
    let mut adj = vec![Vec::new(); n];
    for &(a, b, _) in &local {
        adj[a as usize].push(b as usize);
        adj[b as usize].push(a as usize);
    }
    let mut parts = Vec::new();
    for s in 0..n {
        if comp[s] != usize::MAX {
            continue;
        }
        let id = parts.len();
        let mut part = vec![s];
        comp[s] = id;
        let mut i = 0;
        while i < part.len() {
            for &u in &adj[part[i]] {
                if comp[u] == usize::MAX {
                    comp[u] = id;
                    part.push(u);
                }
            }
            i += 1;
        }
        parts.push(part);
    }
    if parts.len() > 1 {
        for p in parts {
            textbook_hcs(p.iter().map(|&i| vertices[i]).collect(), edges, clusters);
        }
        return;
    }
    if n < 4 {
        return;
    }
    let cut = stoer_wagner_reference(n as u32, &local).unwrap();
    if 2 * cut.weight > n as u64 {
        let mut c = vertices;
        c.sort_unstable();
        clusters.push(c);
        return;
    }
    let side: std::collections::BTreeSet<u32> = cut.side.iter().copied().collect();
    let (a, b): (Vec<u32>, Vec<u32>) = (0..n as u32).partition(|i| side.contains(i));
    textbook_hcs(
        a.iter().map(|&i| vertices[i as usize]).collect(),
        edges,
        clusters,
    );
    textbook_hcs(
        b.iter().map(|&i| vertices[i as usize]).collect(),
        edges,
        clusters,
    );
}

/// On distance-graph-shaped graphs (about 0.5 cross edges per vertex) our HCS, with its core
/// phase and degree tests, gives the clusters of the textbook recursion. Where a graph has several
/// minimum cuts the two may split in a different order and end with different (each highly
/// connected) clusters: with 1 cross edge per vertex, seed 3 at 120 vertices, each keeps a
/// different two of the three planted bodies.
#[test]
fn exact_hcs_equals_the_textbook_recursion() {
    for (n, k, cross, noise, seed) in [
        (60u32, 2u32, 0.5, 0.1, 1u64),
        (90, 3, 0.5, 0.15, 2),
        (120, 3, 0.5, 0.2, 3),
        (150, 4, 0.5, 0.2, 4),
        (200, 5, 0.5, 0.2, 5),
    ] {
        let p = articulate_cluster::testing::planted_partition(n, k, cross, noise, seed);
        let mut want = Vec::new();
        textbook_hcs((0..p.n).collect(), &p.edges, &mut want);
        want.sort_by(|a, b| b.len().cmp(&a.len()).then(a[0].cmp(&b[0])));
        let got = hcs(p.n, &p.edges, &HcsParams::default()).unwrap();
        assert_eq!(
            got.clusters, want,
            "n {n} k {k} cross {cross} noise {noise}"
        );
    }
}
