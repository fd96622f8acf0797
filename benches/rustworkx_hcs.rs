//! Textbook HCS (Hartuv & Shamir 2000) over rustworkx-core's Stoer–Wagner minimum cut, the peer
//! of `articulate_cluster::hcs` in the clustering bench (feature `rustworkx`, part of `peers`).
//!
//! The rule is ours ([`articulate_cluster::hcs`](mod@articulate_cluster::hcs)): each connected
//! component is a subgraph to work on; a subgraph of `n` vertices is a cluster when its edge
//! connectivity `λ > n/2`, otherwise it is split at a global minimum cut and each side, re-split
//! into its connected components, is worked on the same way; clusters of fewer than
//! `min_body_features` vertices (the paper: three or fewer) are noise. Subgraphs smaller than that
//! are not cut at all (no cluster of theirs could be kept), as in ours. Every subgraph that is
//! worked on costs one `rustworkx_core::connectivity::stoer_wagner_min_cut`, the stop test
//! included: none of our shortcuts (Chartrand's degree test, the core/periphery decomposition,
//! low-degree removal) is used here.

use std::convert::Infallible;

use rustworkx_core::connectivity::stoer_wagner_min_cut;
use rustworkx_core::petgraph::graph::{NodeIndex, UnGraph};

/// Clusters of textbook HCS, in the layout of [`articulate_cluster::Clustering`].
#[derive(Clone, Debug, PartialEq, Eq, Default)]
pub struct TextbookClustering {
    /// Clusters, each sorted ascending; largest first, ties by smallest vertex.
    pub clusters: Vec<Vec<u32>>,
    /// Every vertex in no kept cluster, sorted ascending.
    pub noise: Vec<u32>,
    /// `stoer_wagner_min_cut` calls made.
    pub min_cut_calls: u32,
}

/// Simple undirected adjacency: duplicate edges count once, self-loops are dropped.
fn adjacency(n: u32, edges: &[[u32; 2]]) -> Vec<Vec<u32>> {
    let mut adj = vec![Vec::new(); n as usize];
    for &[u, v] in edges {
        assert!(u < n && v < n, "edge ({u}, {v}) outside 0..{n}");
        if u != v {
            adj[u as usize].push(v);
            adj[v as usize].push(u);
        }
    }
    for a in &mut adj {
        a.sort_unstable();
        a.dedup();
    }
    adj
}

/// Connected components of the subgraph induced by `verts` (`mark[v] == tag` for its members;
/// members are re-tagged as they are visited).
fn components(
    adj: &[Vec<u32>],
    verts: &[u32],
    mark: &mut [u32],
    tag: u32,
    done: u32,
) -> Vec<Vec<u32>> {
    let mut out = Vec::new();
    for &s in verts {
        if mark[s as usize] != tag {
            continue;
        }
        mark[s as usize] = done;
        let mut comp = vec![s];
        let mut i = 0;
        while i < comp.len() {
            let v = comp[i];
            i += 1;
            for &u in &adj[v as usize] {
                if mark[u as usize] == tag {
                    mark[u as usize] = done;
                    comp.push(u);
                }
            }
        }
        out.push(comp);
    }
    out
}

/// Textbook HCS over `stoer_wagner_min_cut` on a simple unweighted graph (`n` vertices, edges
/// `[u, v]`), keeping clusters of at least `min_body_features` vertices (values below 2 act as 2).
pub fn hcs_rustworkx(n: u32, edges: &[[u32; 2]], min_body_features: u32) -> TextbookClustering {
    let kmin = (min_body_features as usize).max(2);
    let adj = adjacency(n, edges);
    // mark: 0 = not in the current subgraph; tags are handed out fresh for every subgraph.
    let mut mark = vec![0u32; n as usize];
    let mut local = vec![u32::MAX; n as usize];
    let mut next_tag = 1u32;
    let mut fresh = || {
        next_tag += 1;
        next_tag
    };
    let all: Vec<u32> = (0..n).collect();
    let t = fresh();
    mark.fill(t);
    let done = fresh();
    let mut todo: Vec<Vec<u32>> = components(&adj, &all, &mut mark, t, done);
    let mut clusters = Vec::new();
    let mut calls = 0u32;
    while let Some(sub) = todo.pop() {
        if sub.len() < kmin {
            continue;
        }
        // The induced subgraph as a petgraph `UnGraph`, vertices in `sub` order.
        let tag = fresh();
        for (i, &v) in sub.iter().enumerate() {
            mark[v as usize] = tag;
            local[v as usize] = i as u32;
        }
        let mut g = UnGraph::<(), u64>::with_capacity(sub.len(), 0);
        for _ in &sub {
            g.add_node(());
        }
        for &v in &sub {
            for &u in &adj[v as usize] {
                if u > v && mark[u as usize] == tag {
                    g.add_edge(
                        NodeIndex::new(local[v as usize] as usize),
                        NodeIndex::new(local[u as usize] as usize),
                        1,
                    );
                }
            }
        }
        calls += 1;
        let (lambda, side) = stoer_wagner_min_cut(&g, |e| Ok::<u64, Infallible>(*e.weight()))
            .unwrap_or_else(|e| match e {})
            .expect("a subgraph with at least 2 vertices has a cut");
        if 2 * lambda > sub.len() as u64 {
            let mut c = sub;
            c.sort_unstable();
            clusters.push(c);
            continue;
        }
        // Split: the side gets one tag, the rest another, then each into components.
        let side_tag = fresh();
        let side_verts: Vec<u32> = side.iter().map(|x| sub[x.index()]).collect();
        for &v in &side_verts {
            mark[v as usize] = side_tag;
        }
        let rest: Vec<u32> = sub
            .iter()
            .copied()
            .filter(|&v| mark[v as usize] == tag)
            .collect();
        let done = fresh();
        todo.extend(components(&adj, &side_verts, &mut mark, side_tag, done));
        todo.extend(components(&adj, &rest, &mut mark, tag, done));
        for &v in &sub {
            mark[v as usize] = 0;
        }
    }
    clusters.sort_unstable_by(|a, b| b.len().cmp(&a.len()).then_with(|| a[0].cmp(&b[0])));
    let mut in_cluster = vec![false; n as usize];
    for c in &clusters {
        for &v in c {
            in_cluster[v as usize] = true;
        }
    }
    TextbookClustering {
        clusters,
        noise: (0..n).filter(|&v| !in_cluster[v as usize]).collect(),
        min_cut_calls: calls,
    }
}

/// One `stoer_wagner_min_cut` of the whole graph (unit weights): its weight and side size.
pub fn min_cut_rustworkx(n: u32, edges: &[[u32; 2]]) -> (u64, usize) {
    let mut g = UnGraph::<(), u64>::with_capacity(n as usize, edges.len());
    for _ in 0..n {
        g.add_node(());
    }
    for &[u, v] in edges {
        g.add_edge(NodeIndex::new(u as usize), NodeIndex::new(v as usize), 1);
    }
    let (w, side) = stoer_wagner_min_cut(&g, |e| Ok::<u64, Infallible>(*e.weight()))
        .unwrap_or_else(|e| match e {})
        .expect("at least 2 vertices");
    (w, side.len())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn agrees_with_ours_on_small_planted_graphs() {
        for seed in 0..5 {
            let (n, e) = articulate_cluster::planted_graph(80, 2, 0.5, 0.15, seed);
            let ours =
                articulate_cluster::hcs(n, &e, &articulate_cluster::HcsParams::default()).unwrap();
            let theirs = hcs_rustworkx(n, &e, 4);
            assert_eq!(theirs.clusters, ours.clusters, "seed {seed}");
            assert_eq!(theirs.noise, ours.noise, "seed {seed}");
        }
    }
}
