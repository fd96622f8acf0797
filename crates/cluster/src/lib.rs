//! Rigid bodies from the distance graph: highly connected subgraphs by recursive minimum cut.
//!
//! Takes a [`DistanceGraph`] (a vertex per feature tracked through the whole interaction, an edge
//! between two features whose distance stayed constant) and gives a [`BodySet`]: the rigid bodies,
//! each a set of vertices, and the noise features that belong to none (Katz & Brock 2008, §III-B).
//! Features on one rigid body keep their mutual distances, so a body is a *highly connected
//! subgraph* (HCS, Hartuv & Shamir 2000): a subgraph of `n` vertices whose edge connectivity exceeds
//! `n/2`. HCS splits the graph recursively at global minimum cuts until every part is highly
//! connected, and discards parts of three or fewer features, as the paper does. See [`hcs`](mod@hcs)
//! for the exact stop rule and why it is not the paper's literal wording. Beyond the paper, and off
//! by default, [`HcsParams::partial_bodies`] founds a body on features lost before the end where the
//! complete tracks leave none (the `partial` module; [`Body::observed_frames`]).
//!
//! Algorithms and sources:
//! * HCS — E. Hartuv, R. Shamir, *A clustering algorithm based on graph connectivity*, Information
//!   Processing Letters 76 (2000) 175–181; the stop test on simple graphs uses G. Chartrand, *A
//!   graph-theoretic approach to a communications problem*, SIAM J. Appl. Math. 14 (1966).
//! * Minimum cut — M. Stoer, F. Wagner, *A simple min-cut algorithm*, JACM 44(4) (1997) 585–591
//!   (the reference implementation and the maximum-adjacency scan); H. Nagamochi, T. Ono,
//!   T. Ibaraki, *Implementing an efficient minimum capacity cut algorithm*, Math. Programming 67
//!   (1994) 325–341 (contracting edges certified by the scan); M. Padberg, G. Rinaldi, *An
//!   efficient algorithm for the minimum capacity cut problem*, Math. Programming 47 (1990) 19–36
//!   (contraction tests); with the bounded priority queue of M. Henzinger, A. Noe, C. Schulz,
//!   D. Strash, *Practical minimum cut algorithms*, ACM JEA 23 (2018). See [`mincut`].
//!
//! The same clustering is available outside the pipeline on plain edge lists
//! ([`parse_edge_list`], [`format_clusters`]):
//!
//! ```
//! use articulate_cluster::{format_clusters, parse_edge_list, HcsParams};
//! // Two 4-cliques {1,2,3,4} and {5,6,7,8} joined by the edge 4-5; feature 9 hangs off 8.
//! let text = "\
//! 1 2 # one edge per line: u v
//! 1 3\n1 4\n2 3\n2 4\n3 4
//! 5 6\n5 7\n5 8\n6 7\n6 8\n7 8
//! 4 5
//! 8 9
//! ";
//! let list = parse_edge_list(text).unwrap();
//! let clustering = list.cluster(&HcsParams::default()).unwrap();
//! assert_eq!(format_clusters(&clustering, &list.ids), "1 2 3 4\n5 6 7 8\n");
//! assert_eq!(clustering.noise, vec![8]); // the dense index of feature 9
//! ```

pub mod edgelist;
pub mod hcs;
pub mod mincut;
pub mod testing;

mod csr;
mod partial;
mod rigid;

pub use edgelist::{format_clusters, parse_edge_list, EdgeList};
pub use hcs::{hcs, hcs_weighted, Clustering, HcsParams};
pub use mincut::{min_cut, stoer_wagner_reference, MinCut};
pub use testing::planted_graph;

use articulate_format::{Kind, Payload};
use articulate_graph::{DistanceGraph, Motion};
use serde::{Deserialize, Serialize};

/// Layout version of the bodies file.
pub const BODIES_VERSION: u16 = 5;

/// Errors of the cluster stage.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum ClusterError {
    /// An edge-list line could not be read.
    #[error("line {line}: {message}")]
    Parse {
        /// 1-based line number.
        line: usize,
        /// What is wrong with it.
        message: String,
    },
    /// An edge names a vertex that does not exist.
    #[error("edge {index} ({u}, {v}) names a vertex outside 0..{n}")]
    VertexOutOfRange {
        /// Position of the edge in the input.
        index: usize,
        /// Its first endpoint.
        u: u32,
        /// Its second endpoint.
        v: u32,
        /// Number of vertices.
        n: u32,
    },
    /// A minimum cut was asked of a graph with fewer than two vertices.
    #[error("a minimum cut needs at least 2 vertices, the graph has {0}")]
    TooFewVertices(u32),
    /// The distance graph violates its invariants.
    #[error("invalid distance graph: {0}")]
    InvalidGraph(String),
}

/// One rigid body.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Body {
    /// Position in [`BodySet::bodies`].
    pub id: u32,
    /// Indices into [`DistanceGraph::features`], sorted ascending.
    pub vertices: Vec<u32>,
    /// Frames the body was observed in, from frame 0: all of them for a body of complete tracks,
    /// fewer for a partial body (the `partial` module), whose vertices were all tracked through
    /// them.
    pub observed_frames: u32,
}

/// The bodies file: the distance graph it was computed from (the joint stage needs the
/// trajectories and the edges), the rigid bodies, and the features in none.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct BodySet {
    /// The input graph, unchanged.
    pub graph: DistanceGraph,
    /// Bodies, largest first (ties by smallest vertex), ids `0..` in that order.
    pub bodies: Vec<Body>,
    /// Vertices in no body, sorted ascending.
    pub noise: Vec<u32>,
    /// The parameters used.
    pub params: HcsParams,
    /// Minimum cuts HCS computed.
    pub min_cut_calls: u32,
}

impl Payload for BodySet {
    const KIND: Kind = Kind::Bodies;
    const VERSION: u16 = BODIES_VERSION;
}

impl BodySet {
    /// Check invariants after decoding (a file is input, not trusted): the graph is valid; body ids
    /// are `0..`; every body is non-empty, sorted, in range and in order (largest first); bodies and
    /// noise are disjoint and together hold every vertex exactly once.
    pub fn validate(&self) -> Result<(), String> {
        self.graph.validate()?;
        let n = self.graph.features.len();
        let mut seen = vec![false; n];
        let mut claim = |v: u32, what: &str| -> Result<(), String> {
            let i = v as usize;
            if i >= n {
                return Err(format!("{what} names vertex {v}, but the graph has {n}"));
            }
            if seen[i] {
                return Err(format!("vertex {v} appears twice (again in {what})"));
            }
            seen[i] = true;
            Ok(())
        };
        for (k, b) in self.bodies.iter().enumerate() {
            if b.id as usize != k {
                return Err(format!("body at position {k} has id {}", b.id));
            }
            if b.vertices.is_empty() {
                return Err(format!("body {k} is empty"));
            }
            if !b.vertices.windows(2).all(|w| w[0] < w[1]) {
                return Err(format!("vertices of body {k} are not sorted ascending"));
            }
            if k > 0 {
                let a = &self.bodies[k - 1].vertices;
                if (a.len(), std::cmp::Reverse(a[0]))
                    < (b.vertices.len(), std::cmp::Reverse(b.vertices[0]))
                {
                    return Err(format!(
                        "body {k} is out of order (largest first, ties by smallest vertex)"
                    ));
                }
            }
            for &v in &b.vertices {
                claim(v, &format!("body {k}"))?;
            }
            let frames = self.graph.frames;
            if b.observed_frames > frames || (b.observed_frames < frames && b.observed_frames < 2) {
                return Err(format!(
                    "body {k} is observed in {} frames of {frames}",
                    b.observed_frames
                ));
            }
            if let Some(&v) = b
                .vertices
                .iter()
                .find(|&&v| self.graph.observed_frames(v as usize) < b.observed_frames)
            {
                return Err(format!(
                    "vertex {v} of body {k} was tracked in fewer frames than the body's {}",
                    b.observed_frames
                ));
            }
        }
        if !self.noise.windows(2).all(|w| w[0] < w[1]) {
            return Err("noise vertices are not sorted ascending".into());
        }
        for &v in &self.noise {
            claim(v, "noise")?;
        }
        if let Some(v) = seen.iter().position(|&s| !s) {
            return Err(format!("vertex {v} is in no body and not in noise"));
        }
        Ok(())
    }

    /// For every vertex, the id of its body, `None` for noise.
    pub fn body_of_vertex(&self) -> Vec<Option<u32>> {
        let mut of = vec![None; self.graph.features.len()];
        for b in &self.bodies {
            for &v in &b.vertices {
                if let Some(slot) = of.get_mut(v as usize) {
                    *slot = Some(b.id);
                }
            }
        }
        of
    }
}

/// The subgraph the `noise` vertices induce (of `n` vertices' `edges`), in noise-local indices;
/// returns the noise list it is indexed by.
fn noise_subgraph(noise: &[u32], edges: &[[u32; 2]], n: u32) -> (Vec<u32>, Vec<[u32; 2]>) {
    let mut index = vec![u32::MAX; n as usize];
    for (k, &v) in noise.iter().enumerate() {
        index[v as usize] = k as u32;
    }
    let induced = edges
        .iter()
        .filter_map(|e| {
            let (a, b) = (index[e[0] as usize], index[e[1] as usize]);
            (a != u32::MAX && b != u32::MAX).then_some([a.min(b), a.max(b)])
        })
        .collect();
    (noise.to_vec(), induced)
}

/// The cluster stage: HCS on the distance graph. Fails only on an invalid graph.
pub fn cluster_graph(graph: DistanceGraph, params: &HcsParams) -> Result<BodySet, ClusterError> {
    graph.validate().map_err(ClusterError::InvalidGraph)?;
    let n = u32::try_from(graph.features.len()).map_err(|_| {
        ClusterError::InvalidGraph(format!("{} vertices is too many", graph.features.len()))
    })?;
    let mut c = hcs(n, &graph.edges, params)?;
    // Partial vertices have no edges: HCS left them all as noise. The rules below are the
    // complete tracks'; the partial vertices come back for `partial_bodies`, then as noise.
    let complete = graph.complete_len() as u32;
    let partial_noise: Vec<u32> = c.noise.iter().copied().filter(|&v| v >= complete).collect();
    c.noise.retain(|&v| v < complete);
    if params.recluster_noise {
        loop {
            if c.noise.len() < params.min_body_features.max(2) as usize {
                break;
            }
            let (noise, induced) = noise_subgraph(&c.noise, &graph.edges, n);
            let again = hcs(noise.len() as u32, &induced, params)?;
            c.min_cut_calls += again.min_cut_calls;
            if again.clusters.is_empty() {
                break;
            }
            for cl in again.clusters {
                c.clusters
                    .push(cl.into_iter().map(|k| noise[k as usize]).collect());
            }
            c.noise = again.noise.into_iter().map(|k| noise[k as usize]).collect();
        }
        c.clusters
            .sort_by(|a, b| b.len().cmp(&a.len()).then(a[0].cmp(&b[0])));
    }
    if params.rigid_cleanup {
        rigid::rigid_cleanup(
            &graph.features,
            graph.tolerance.tolerance_px,
            params.min_body_features as usize,
            &mut c.clusters,
            &mut c.noise,
        );
    }
    if params.recover_peeled && c.noise.len() >= params.min_body_features.max(2) as usize {
        let (noise, induced) = noise_subgraph(&c.noise, &graph.edges, n);
        let again = hcs(noise.len() as u32, &induced, params)?;
        c.min_cut_calls += again.min_cut_calls;
        let found: Vec<Vec<u32>> = again
            .clusters
            .into_iter()
            .map(|cl| cl.into_iter().map(|k| noise[k as usize]).collect())
            .collect();
        let rule = rigid::RecoverRule {
            tolerance_px: graph.tolerance.tolerance_px,
            rigid_px: graph.tolerance.rigid_pair_range_px(graph.frames),
            min_size: params.min_body_features as usize,
            apart: f64::from(articulate_graph::STATIC_MOVING_MULTIPLE),
        };
        rigid::recover_bodies(
            &graph.features,
            &graph.edges,
            &rule,
            found,
            &mut c.clusters,
            &mut c.noise,
        );
    }
    if params.drop_drifting {
        let tol = graph.tolerance.tolerance_px;
        let core_px = graph.tolerance.rigid_pair_range_px(graph.frames);
        let min_size = params.min_body_features as usize;
        let motion: Vec<Motion> =
            articulate_graph::motions(&graph.features[..complete as usize], tol);
        let (kept, drifting): (Vec<_>, Vec<_>) =
            std::mem::take(&mut c.clusters).into_iter().partition(|cl| {
                let still = cl
                    .iter()
                    .filter(|&&v| motion[v as usize] == Motion::Static)
                    .count();
                let moving = cl
                    .iter()
                    .filter(|&&v| motion[v as usize] == Motion::Moving)
                    .count();
                2 * moving >= cl.len()
                    || 2 * still > cl.len()
                    || rigid::has_rigid_core(&graph.features, cl, core_px, min_size)
            });
        c.clusters = kept;
        c.noise.extend(drifting.into_iter().flatten());
        c.noise.sort_unstable();
    }
    c.noise.extend(partial_noise);
    c.noise.sort_unstable();
    let partial_found = if params.partial_bodies {
        partial::partial_bodies(
            &graph.features,
            |v| graph.observed_frames(v as usize) as usize,
            graph.tolerance.tolerance_px,
            &c.clusters,
            &c.noise,
            params,
        )?
    } else {
        Vec::new()
    };
    for (cl, _) in &partial_found {
        c.noise.retain(|v| cl.binary_search(v).is_err());
    }
    let mut found: Vec<(Vec<u32>, u32)> = std::mem::take(&mut c.clusters)
        .into_iter()
        .map(|cl| (cl, graph.frames))
        .chain(partial_found)
        .collect();
    found.sort_by(|a, b| b.0.len().cmp(&a.0.len()).then(a.0[0].cmp(&b.0[0])));
    let bodies = found
        .into_iter()
        .enumerate()
        .map(|(id, (vertices, observed_frames))| Body {
            id: id as u32,
            vertices,
            observed_frames,
        })
        .collect();
    Ok(BodySet {
        graph,
        bodies,
        noise: c.noise,
        params: params.clone(),
        min_cut_calls: c.min_cut_calls,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use articulate_graph::{FeatureTrack, Tolerance};

    fn graph(n: u32, edges: Vec<[u32; 2]>) -> DistanceGraph {
        DistanceGraph {
            width: 64,
            height: 48,
            frames: 2,
            features: (0..n)
                .map(|id| FeatureTrack {
                    id: id * 10,
                    positions: vec![[1.0, 2.0]; 2],
                })
                .collect(),
            edges,
            tolerance: Tolerance {
                tolerance_px: 1.0,
                jitter_px: 0.1,
                neighbour_range_px: 0.2,
                method: "fixed".into(),
            },
            dropped_features: 0,
            bridged: Vec::new(),
            partial: Vec::new(),
        }
    }

    #[test]
    fn clusters_that_only_drifted_are_noise() {
        // Three groups, each a clique: still features with one that moved 1.5 tolerances (the
        // background), five that all moved 1.5 to 2.5 tolerances (dragged), five that moved 10.
        let frames = 5;
        let moved = |id: u32, x: f32, by: f32| FeatureTrack {
            id,
            positions: (0..frames)
                .map(|k| [x + by * k as f32 / (frames - 1) as f32, 20.0])
                .collect(),
        };
        let mut features = Vec::new();
        for i in 0..6 {
            features.push(moved(i, 5.0 * i as f32, 0.0));
        }
        features.push(moved(6, 31.0, 1.5));
        for i in 0..5 {
            features.push(moved(7 + i, 5.0 * i as f32, 1.5 + 0.25 * i as f32));
        }
        for i in 0..5 {
            features.push(moved(12 + i, 5.0 * i as f32, 10.0));
        }
        let mut edges = Vec::new();
        for group in [0..7u32, 7..12, 12..17] {
            for a in group.clone() {
                for b in a + 1..group.end {
                    edges.push([a, b]);
                }
            }
        }
        let mut g = graph(features.len() as u32, edges);
        g.frames = frames as u32;
        g.features = features;
        // A derived tolerance: a rigid pair's typical range is a third of it (0.33 px), and the
        // dragged group stretches by 1 px.
        g.tolerance.method = "derived".into();
        g.tolerance.neighbour_range_px = 1.0 / 3.0;
        g.tolerance.jitter_px = 0.0;
        let params = HcsParams {
            rigid_cleanup: false,
            recover_peeled: false,
            ..HcsParams::default()
        };
        let set = cluster_graph(g.clone(), &params).unwrap();
        let got: Vec<Vec<u32>> = set.bodies.iter().map(|b| b.vertices.clone()).collect();
        assert_eq!(got, vec![(0..7).collect::<Vec<u32>>(), (12..17).collect()]);
        assert_eq!(set.noise, (7..12).collect::<Vec<u32>>());
        let keep_all = HcsParams {
            drop_drifting: false,
            ..params.clone()
        };
        assert_eq!(cluster_graph(g.clone(), &keep_all).unwrap().bodies.len(), 3);
        // A body that moved as little but rigidly (all five by 2 tolerances) is kept.
        let mut rigid = g;
        for i in 0..5u32 {
            rigid.features[7 + i as usize] = moved(7 + i, 5.0 * i as f32, 2.0);
        }
        assert_eq!(cluster_graph(rigid, &params).unwrap().bodies.len(), 3);
    }

    #[test]
    fn bodies_round_trip_and_validate() {
        let p = testing::planted_partition(120, 2, 0.5, 0.1, 3);
        // The planted graph has no geometry (every feature sits still at one point), so the
        // geometric checks after HCS would take every noise vertex into a body.
        let hcs_only = HcsParams {
            rigid_cleanup: false,
            drop_drifting: false,
            recover_peeled: false,
            ..HcsParams::default()
        };
        let set = cluster_graph(graph(p.n, p.edges.clone()), &hcs_only).unwrap();
        set.validate().unwrap();
        let got: Vec<Vec<u32>> = set.bodies.iter().map(|b| b.vertices.clone()).collect();
        assert_eq!(got, p.bodies);
        assert_eq!(set.noise, p.noise);
        let of = set.body_of_vertex();
        assert_eq!(of[p.bodies[1][0] as usize], Some(1));
        let mut bytes = Vec::new();
        articulate_format::encode(&mut bytes, &set).unwrap();
        let back: BodySet = articulate_format::decode(&mut bytes.as_slice(), "mem").unwrap();
        assert_eq!(back, set);

        let mut bad = set.clone();
        bad.noise.push(bad.bodies[0].vertices[0]);
        bad.noise.sort_unstable();
        assert!(bad.validate().unwrap_err().contains("twice"));
        let mut bad = set.clone();
        bad.bodies.swap(0, 1);
        assert!(bad.validate().is_err());
        let mut bad = set.clone();
        bad.noise.pop();
        assert!(bad.validate().unwrap_err().contains("in no body"));
        let mut bad = set;
        bad.bodies[0].vertices.push(10_000);
        assert!(bad.validate().unwrap_err().contains("10000"));
    }

    #[test]
    fn invalid_graph_is_an_error() {
        let g = graph(3, vec![[0, 5]]);
        assert!(matches!(
            cluster_graph(g, &HcsParams::default()),
            Err(ClusterError::InvalidGraph(_))
        ));
        let empty = cluster_graph(graph(0, vec![]), &HcsParams::default()).unwrap();
        assert!(empty.bodies.is_empty() && empty.noise.is_empty());
        empty.validate().unwrap();
    }
}
