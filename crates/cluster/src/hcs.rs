//! Highly connected subgraphs (Hartuv & Shamir 2000) by recursive global minimum cut.
//!
//! # The rule
//!
//! A graph `H` with `n` vertices is *highly connected* iff its edge connectivity `λ(H) > n/2`.
//! HCS takes each connected component of the input and, recursively: if the (sub)graph is highly
//! connected it is a cluster; otherwise it is split at a minimum cut and each side, re-split into
//! its connected components, is treated the same way. Clusters with fewer than
//! [`HcsParams::min_body_features`] vertices are discarded as noise, as the paper discards
//! "connected components with three or fewer features".
//!
//! Katz & Brock (2008, §III-B) state the stop rule as "breaking a graph into two sub-graphs requires
//! removing more than half of its edges". Read literally that never holds for four or more
//! vertices (a minimum cut of a connected graph never needs more than half its edges: the lighter of
//! the trivial cuts `{v}` already removes at most `2m/n` of `m` edges), so the recursion would shred
//! every body into singletons. We use the rule of the HCS paper the method is built on, `λ > n/2`
//! (Hartuv & Shamir), which is also what makes the clusters dense: every vertex of a cluster is
//! adjacent to more than half of it, and any two clusters share few edges.
//!
//! **The stop test needs no minimum cut on simple graphs.** For a simple graph `λ ≤ δ` (the
//! minimum degree) and, by Chartrand (1966), `δ ≥ ⌊n/2⌋` implies `λ = δ`; hence `λ > n/2 ⟺
//! δ > n/2`. HCS on an unweighted graph tests the minimum degree and computes a minimum cut only
//! when it has to split. On a weighted graph (see [`hcs_weighted`]) "highly connected" means
//! *weighted* connectivity `> n/2`; `δ_w ≤ n/2` still rules it out without a cut, but otherwise the
//! cut is computed.
//!
//! # Speed
//!
//! Distance graphs are a few dense bodies joined by a few edges, plus unreliable features of low
//! degree. Plain HCS would cut those off one by one, each time with a minimum cut of the whole
//! graph. Instead, a large subgraph `H` is split into a *core* (its `t`-core, `t` a quarter of the
//! average degree, cut into connected *blocks* `B`) and a periphery `P`. Every cut of `H` either
//! splits a block — weight `≥ λ(B)` — or is a cut of `Q`, the small graph with every block
//! contracted to one vertex. So while `λ(Q) ≤ min λ(B)` a minimum cut of `Q` is a minimum cut of
//! `H`: the periphery is peeled with cuts of `Q` (periphery-sized), and each block's own minimum
//! cut, computed once (free by Chartrand when the block is highly connected), is reused when the
//! periphery is gone. Otherwise a minimum cut of the whole remaining graph is taken. Both are exact
//! minimum cuts, so this is HCS, not an approximation of it; like every HCS it picks one minimum
//! cut when several exist (deterministically).
//!
//! Independent subgraphs run in parallel (rayon); outputs are sorted and every choice inside a
//! subgraph is sequential and deterministic, so the result does not depend on the thread count.

use std::sync::atomic::{AtomicU32, Ordering};
use std::sync::Mutex;

use serde::{Deserialize, Serialize};

use crate::csr::{Graph, NONE};
use crate::mincut::min_cut_connected;
use crate::ClusterError;

/// Parameters of HCS. The defaults are the paper's.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct HcsParams {
    /// Smallest cluster kept; smaller clusters go to noise. The paper discards clusters of three or
    /// fewer features: 4. Values below 2 act as 2 (a single vertex is never a cluster).
    pub min_body_features: u32,
    /// Hartuv–Shamir low-degree removal: before working on a subgraph, repeatedly drop to noise every
    /// vertex whose (weighted) degree `d` has `2d ≤ min_body_features`. Such a vertex can never be in
    /// a kept cluster (a member of a cluster of `s` vertices has degree `> s/2`), but removing it
    /// early can change which minimum cut is taken later, so this is off by default.
    pub low_degree_removal: bool,
    /// Hartuv–Shamir singleton adoption: after HCS, every noise vertex `v` joins the cluster `C` it
    /// has the most (weighted) edges to, if those are more than `(|C| + 1) / 2`, i.e. if `v` would
    /// meet the highly-connected degree bound in `C ∪ {v}`; repeated until nothing changes (noise
    /// vertices in increasing order, ties to the earlier cluster). Off by default.
    pub singleton_adoption: bool,
    /// Work on independent subgraphs in parallel (rayon). The result is the same either way.
    pub parallel: bool,
    /// Cluster the discarded vertices again, on the subgraph they induce, until no new cluster
    /// appears ([`crate::cluster_graph`] only). HCS peels a small body apart vertex by vertex when
    /// its vertices have more edges out of it (features near a joint, coincidental constant
    /// distances) than the whole body has to the rest; among the peeled vertices the body is highly
    /// connected again. Off by default: measured on 4 tools x 10 simulated seeds it rescues as many
    /// links as it splits into two bodies (which the joint stage then joins by a spurious joint).
    pub recluster_noise: bool,
    /// Discard a cluster most of whose features did not clearly move (fewer than half travelled
    /// more than [`articulate_graph::STATIC_MOVING_MULTIPLE`] graph tolerances from their frame-0
    /// positions), while most did not stay still either, unless it holds a rigid core (the
    /// minimum body size of features carried by their own fitted motion within the typical range
    /// of a rigid pair, [`articulate_graph::Tolerance::rigid_pair_range_px`])
    /// ([`crate::cluster_graph`] only): on. Such a cluster is table features dragged a pixel or
    /// two by a shadow or an edge passing over them, which keep their distances within the
    /// tolerance only because they hardly moved. A real body that moved little is rigid at the
    /// tracks' precision and stays (a slowly turning head in Hopkins 155). Until session 6 a
    /// single feature past the bar kept a cluster, and a cluster without one went whatever its
    /// rigidity. A cluster most of whose features stayed still is the background and is kept
    /// (the rigid cleanup may give it features that moved a little more than the tolerance).
    pub drop_drifting: bool,
    /// Make every cluster rigid in fact, not only in its pairwise distances
    /// ([`crate::cluster_graph`] only): remove members the cluster's least-squares rigid motion
    /// does not carry within the graph's tolerance in every frame (a feature of the next link
    /// near a hinge, a window sliding between two links), then give removed and noise features to
    /// the body that carries them within the tolerance: on. See the `rigid` module.
    pub rigid_cleanup: bool,
    /// Recover bodies HCS peeled apart ([`crate::cluster_graph`] only, after the rigid cleanup):
    /// on. A small body joined to a larger one through features with edges to both (features
    /// near the hinge, features that drift along it) can be cut off vertex by vertex, since each
    /// of its vertices has fewer edges than the cut around the whole group. Its features end as
    /// noise, where they are still highly connected among themselves. The noise's own subgraph is
    /// clustered, and a cluster becomes a body if it is rigid at the tracks' own precision (the
    /// cleanup's test with the typical range of a rigid pair,
    /// [`articulate_graph::Tolerance::rigid_pair_range_px`], instead of the tolerance), its
    /// members have edges, on average, to at most half of every body (HCS's membership rule), and
    /// no body carries it: the median of its features' distances from where a body's motion would
    /// put them exceeds
    /// [`articulate_graph::STATIC_MOVING_MULTIPLE`] graph tolerances. Unlike
    /// [`HcsParams::recluster_noise`], a fragment of an existing body (carried by it) or a group
    /// of hinge features (attached to a body) stays noise.
    pub recover_peeled: bool,
    /// Found bodies on the graph's partial vertices (features lost before the last frame) where
    /// the complete tracks leave none (see the `partial` module of this crate): off, the paper's
    /// rule. Experimental: on, it gives the pocket knife's occluded saw its body in 7 more trials
    /// of 30, but the paper's toy loses 8 of 30 to groups of table features that moving outlines
    /// dragged along (`docs/results.md`, "Partial bodies").
    #[serde(default)]
    pub partial_bodies: bool,
}

impl Default for HcsParams {
    fn default() -> Self {
        HcsParams {
            min_body_features: 4,
            recluster_noise: false,
            drop_drifting: true,
            rigid_cleanup: true,
            recover_peeled: true,
            partial_bodies: false,
            low_degree_removal: false,
            singleton_adoption: false,
            parallel: true,
        }
    }
}

/// The result of HCS.
#[derive(Clone, Debug, PartialEq, Eq, Default)]
pub struct Clustering {
    /// Clusters, each sorted ascending; largest first, ties by smallest vertex.
    pub clusters: Vec<Vec<u32>>,
    /// Every vertex in no kept cluster, sorted ascending.
    pub noise: Vec<u32>,
    /// Minimum cuts computed (including those of the contracted periphery graphs; see the
    /// [module docs](self)). Subgraphs smaller than `min_body_features` are not cut at all, since no
    /// cluster of theirs could be kept.
    pub min_cut_calls: u32,
}

/// HCS on a simple unweighted graph: `n_vertices` vertices, undirected edges `[u, v]`. Duplicate
/// edges count once and self-loops are ignored.
///
/// ```
/// use articulate_cluster::{hcs, HcsParams};
/// // Two 5-cliques joined by one edge, and a pendant vertex.
/// let mut edges = Vec::new();
/// for base in [0u32, 5] {
///     for u in 0..5 { for v in u + 1..5 { edges.push([base + u, base + v]); } }
/// }
/// edges.push([4, 5]);
/// edges.push([9, 10]);
/// let c = hcs(11, &edges, &HcsParams::default()).unwrap();
/// assert_eq!(c.clusters, vec![vec![0, 1, 2, 3, 4], vec![5, 6, 7, 8, 9]]);
/// assert_eq!(c.noise, vec![10]);
/// ```
pub fn hcs(
    n_vertices: u32,
    edges: &[[u32; 2]],
    params: &HcsParams,
) -> Result<Clustering, ClusterError> {
    for (index, &[u, v]) in edges.iter().enumerate() {
        if u >= n_vertices || v >= n_vertices {
            return Err(ClusterError::VertexOutOfRange {
                index,
                u,
                v,
                n: n_vertices,
            });
        }
    }
    let g = Graph::from_edges(n_vertices as usize, edges, |e| (e[0], e[1], 1), true);
    Ok(hcs_graph(&g, params))
}

/// HCS on a weighted graph: edges `(u, v, w)`; parallel edges are summed, self-loops and zero
/// weights ignored. A subgraph of `n` vertices is highly connected iff its weighted edge
/// connectivity exceeds `n/2`. With every weight 1 and no parallel edges this is [`hcs`].
pub fn hcs_weighted(
    n_vertices: u32,
    edges: &[(u32, u32, u32)],
    params: &HcsParams,
) -> Result<Clustering, ClusterError> {
    for (index, &(u, v, _)) in edges.iter().enumerate() {
        if u >= n_vertices || v >= n_vertices {
            return Err(ClusterError::VertexOutOfRange {
                index,
                u,
                v,
                n: n_vertices,
            });
        }
    }
    let g = Graph::from_edges(
        n_vertices as usize,
        edges,
        |&(u, v, w)| (u, v, w as u64),
        false,
    );
    Ok(hcs_graph(&g, params))
}

/// Subgraphs at least this large try the core/periphery decomposition.
const CORE_MIN: usize = 64;
/// Subgraphs at least this large are handed to another rayon task.
const PAR_MIN: usize = 128;

struct Ctx {
    kmin: usize,
    low_degree: bool,
    parallel: bool,
    calls: AtomicU32,
}

impl Ctx {
    fn cut(&self, g: &Graph) -> (u64, Vec<u32>) {
        self.calls.fetch_add(1, Ordering::Relaxed);
        min_cut_connected(g)
    }
}

/// A connected subgraph: its vertices' ids in the input graph (ascending) and its own CSR.
struct Sub {
    ids: Vec<u32>,
    g: Graph,
}

impl Sub {
    fn n(&self) -> usize {
        self.ids.len()
    }
    fn extract(&self, verts: &[u32], map: &mut [u32]) -> Sub {
        Sub {
            ids: verts.iter().map(|&v| self.ids[v as usize]).collect(),
            g: self.g.induced(verts, map),
        }
    }
    /// Components of the classes of `class` (NONE: left out), as subgraphs; those smaller than
    /// `kmin` are dropped (they can only be noise).
    fn split_by_class(&self, class: &[u32], kmin: usize) -> Vec<Sub> {
        let comps = self.g.components_by(class);
        let mut map = vec![NONE; self.n()];
        comps
            .iter()
            .filter(|c| c.len() >= kmin)
            .map(|c| self.extract(c, &mut map))
            .collect()
    }
    fn split_side(&self, side: &[u32], kmin: usize) -> Vec<Sub> {
        let mut class = vec![0u32; self.n()];
        for &v in side {
            class[v as usize] = 1;
        }
        self.split_by_class(&class, kmin)
    }
}

pub(crate) fn hcs_graph(g: &Graph, params: &HcsParams) -> Clustering {
    let n = g.n();
    let ctx = Ctx {
        kmin: (params.min_body_features as usize).max(2),
        low_degree: params.low_degree_removal,
        parallel: params.parallel,
        calls: AtomicU32::new(0),
    };
    let comps = g.components_by(&vec![0; n]);
    let roots: Vec<Sub> = if comps.len() == 1 && n >= ctx.kmin {
        vec![Sub {
            ids: (0..n as u32).collect(),
            g: g.clone(),
        }]
    } else {
        let mut map = vec![NONE; n];
        comps
            .iter()
            .filter(|c| c.len() >= ctx.kmin)
            .map(|c| Sub {
                ids: c.clone(),
                g: g.induced(c, &mut map),
            })
            .collect()
    };
    drop(comps);
    let mut clusters = solve_all(roots, &ctx);
    sort_clusters(&mut clusters);
    if params.singleton_adoption {
        clusters = adopt_singletons(g, clusters);
    }
    let mut in_cluster = vec![false; n];
    for c in &clusters {
        for &v in c {
            in_cluster[v as usize] = true;
        }
    }
    let noise = (0..n as u32).filter(|&v| !in_cluster[v as usize]).collect();
    Clustering {
        clusters,
        noise,
        min_cut_calls: ctx.calls.load(Ordering::Relaxed),
    }
}

fn sort_clusters(clusters: &mut [Vec<u32>]) {
    for c in clusters.iter_mut() {
        c.sort_unstable();
    }
    clusters.sort_unstable_by(|a, b| {
        b.len()
            .cmp(&a.len())
            .then_with(|| a.first().cmp(&b.first()))
    });
}

fn solve_all(roots: Vec<Sub>, ctx: &Ctx) -> Vec<Vec<u32>> {
    if !ctx.parallel {
        let mut found = Vec::new();
        let mut todo = roots;
        while let Some(s) = todo.pop() {
            todo.extend(step(s, ctx, &mut found));
        }
        return found;
    }
    let found = Mutex::new(Vec::new());
    rayon::scope(|scope| {
        for r in roots {
            let (ctx, found) = (ctx, &found);
            scope.spawn(move |s| run(s, r, ctx, found));
        }
    });
    found.into_inner().unwrap_or_else(|e| e.into_inner())
}

/// Work through `sub` and its descendants, handing large siblings to other rayon tasks.
fn run<'s>(scope: &rayon::Scope<'s>, sub: Sub, ctx: &'s Ctx, found: &'s Mutex<Vec<Vec<u32>>>) {
    let mut local = Vec::new();
    let mut todo = vec![sub];
    while let Some(s) = todo.pop() {
        let mut children = step(s, ctx, &mut local);
        // Keep the largest child here; give the other large ones away.
        if let Some(big) =
            (0..children.len()).max_by_key(|&i| (children[i].n(), std::cmp::Reverse(i)))
        {
            let keep = children.swap_remove(big);
            for c in children {
                if c.n() >= PAR_MIN {
                    scope.spawn(move |s| run(s, c, ctx, found));
                } else {
                    todo.push(c);
                }
            }
            todo.push(keep);
        }
    }
    found
        .lock()
        .unwrap_or_else(|e| e.into_inner())
        .extend(local);
}

/// One HCS step on a connected subgraph: report it as a cluster, or return the subgraphs to work on
/// next (subgraphs smaller than `kmin` are dropped as noise).
fn step(sub: Sub, ctx: &Ctx, clusters: &mut Vec<Vec<u32>>) -> Vec<Sub> {
    let n = sub.n();
    if n < ctx.kmin {
        return Vec::new();
    }
    let deg = sub.g.degrees();
    if ctx.low_degree {
        if let Some(children) = strip_low_degree(&sub, &deg, ctx.kmin) {
            return children;
        }
    }
    let dmin = deg.iter().copied().min().unwrap_or(0);
    if 2 * dmin > n as u64 {
        if sub.g.is_unit() {
            clusters.push(sub.ids);
            return Vec::new();
        }
        let (lambda, side) = ctx.cut(&sub.g);
        if 2 * lambda > n as u64 {
            clusters.push(sub.ids);
            return Vec::new();
        }
        return sub.split_side(&side, ctx.kmin);
    }
    let mut children = Vec::new();
    let sub = if n >= CORE_MIN {
        match core_phase(sub, &deg, ctx, clusters, &mut children) {
            None => return children,
            Some(rest) => rest,
        }
    } else {
        sub
    };
    let (lambda, side) = ctx.cut(&sub.g);
    if 2 * lambda > sub.n() as u64 {
        clusters.push(sub.ids);
    } else {
        children.extend(sub.split_side(&side, ctx.kmin));
    }
    children
}

/// Low-degree removal (see [`HcsParams::low_degree_removal`]); `None` when nothing is removed.
fn strip_low_degree(sub: &Sub, deg: &[u64], kmin: usize) -> Option<Vec<Sub>> {
    let g = &sub.g;
    let low = |d: u64| 2 * d <= kmin as u64;
    let mut d = deg.to_vec();
    let mut class = vec![0u32; sub.n()];
    let mut stack: Vec<usize> = (0..sub.n()).filter(|&v| low(d[v])).collect();
    if stack.is_empty() {
        return None;
    }
    for &v in &stack {
        class[v] = NONE;
    }
    while let Some(v) = stack.pop() {
        for i in g.range(v) {
            let u = g.target(i);
            if class[u] != NONE {
                d[u] -= g.weight(i);
                if low(d[u]) {
                    class[u] = NONE;
                    stack.push(u);
                }
            }
        }
    }
    Some(sub.split_by_class(&class, kmin))
}

struct Block {
    sub: Sub,
    lambda: u64,
    side: Vec<u32>,
}

/// The core/periphery phase (see the [module docs](self)) on a connected subgraph that is not
/// highly connected. Pushes clusters and subgraphs still to do; returns the remaining subgraph when
/// a minimum cut of all of it is needed (also when there is no useful core), `None` when done.
fn core_phase(
    sub: Sub,
    deg: &[u64],
    ctx: &Ctx,
    clusters: &mut Vec<Vec<u32>>,
    children: &mut Vec<Sub>,
) -> Option<Sub> {
    let g = &sub.g;
    let n = sub.n();
    let unit = g.is_unit();
    let total: u64 = deg.iter().sum();
    let t = total.div_ceil(4 * n as u64).max(2);
    // The t-core: peel vertices of degree < t until none is left.
    let mut cd = deg.to_vec();
    let mut in_core = vec![true; n];
    let mut stack: Vec<usize> = (0..n).filter(|&v| cd[v] < t).collect();
    for &v in &stack {
        in_core[v] = false;
    }
    while let Some(v) = stack.pop() {
        for i in g.range(v) {
            let u = g.target(i);
            if in_core[u] {
                cd[u] -= g.weight(i);
                if cd[u] < t {
                    in_core[u] = false;
                    stack.push(u);
                }
            }
        }
    }
    drop(cd);
    let n_core = in_core.iter().filter(|&&c| c).count();
    if n_core == 0 || n_core == n {
        return Some(sub);
    }
    let core_class: Vec<u32> = in_core.iter().map(|&c| if c { 0 } else { NONE }).collect();
    let block_verts = g.components_by(&core_class);
    drop(core_class);
    let nb = block_verts.len();
    let mut block_of = vec![NONE; n];
    let mut map = vec![NONE; n];
    let mut blocks = Vec::with_capacity(nb);
    for (b, verts) in block_verts.iter().enumerate() {
        for &v in verts {
            block_of[v as usize] = b as u32;
        }
        let bsub = sub.extract(verts, &mut map);
        let bdeg = bsub.g.degrees();
        let (mut dmin, mut arg) = (u64::MAX, 0u32);
        for (v, &d) in bdeg.iter().enumerate() {
            if d < dmin {
                dmin = d;
                arg = v as u32;
            }
        }
        let (lambda, side) = if verts.len() < 2 {
            (u64::MAX, Vec::new())
        } else if bsub.g.is_unit() && dmin >= (verts.len() / 2) as u64 {
            // Chartrand: a simple graph with δ ≥ ⌊n/2⌋ has λ = δ, and {arg} is a minimum cut.
            (dmin, vec![arg])
        } else {
            ctx.cut(&bsub.g)
        };
        blocks.push(Block {
            sub: bsub,
            lambda,
            side,
        });
    }
    drop(block_verts);
    let min_lambda = blocks.iter().map(|b| b.lambda).min().unwrap_or(u64::MAX);

    let mut alive = vec![true; n];
    let mut n_alive = n;
    let mut d = deg.to_vec();
    let mut periphery: Vec<u32> = (0..n as u32).filter(|&v| !in_core[v as usize]).collect();
    let mut qidx = vec![NONE; n];
    let alive_class =
        |alive: &[bool]| -> Vec<u32> { alive.iter().map(|&a| if a { 0 } else { NONE }).collect() };
    loop {
        periphery.retain(|&p| alive[p as usize]);
        if n_alive < ctx.kmin {
            return None;
        }
        let dmin = (0..n)
            .filter(|&v| alive[v])
            .map(|v| d[v])
            .min()
            .unwrap_or(0);
        if unit && 2 * dmin > n_alive as u64 {
            clusters.push((0..n).filter(|&v| alive[v]).map(|v| sub.ids[v]).collect());
            return None;
        }
        if ctx.low_degree && (0..n).any(|v| alive[v] && 2 * d[v] <= ctx.kmin as u64) {
            // Drop the low-degree vertices here, cascading, when they are all periphery: the
            // blocks and their cuts stay valid, and the phase goes on (handing the whole rest to
            // a fresh step instead rebuilt it, and redid every block's cut, once per peeled
            // noise vertex). Only when a block vertex would go does a fresh step redo the phase.
            let low = |x: u64| 2 * x <= ctx.kmin as u64;
            let mut dd = d.clone();
            let mut gone = vec![false; n];
            let mut stack: Vec<usize> = (0..n).filter(|&v| alive[v] && low(d[v])).collect();
            for &v in &stack {
                gone[v] = true;
            }
            let mut removed = Vec::new();
            while let Some(v) = stack.pop() {
                removed.push(v);
                for i in g.range(v) {
                    let u = g.target(i);
                    if alive[u] && !gone[u] {
                        dd[u] -= g.weight(i);
                        if low(dd[u]) {
                            gone[u] = true;
                            stack.push(u);
                        }
                    }
                }
            }
            if removed.iter().any(|&v| block_of[v] != NONE) {
                children.extend(sub.split_by_class(&alive_class(&alive), ctx.kmin));
                return None;
            }
            for &v in &removed {
                alive[v] = false;
            }
            d = dd;
            n_alive -= removed.len();
            // What is left may now be in pieces; a minimum cut of weight 0 below separates
            // them like any other cut.
            continue;
        }
        if periphery.is_empty() {
            // Only one block can be left (blocks touch only through the periphery and the remaining
            // graph is kept connected): its own minimum cut is the one.
            if blocks.len() != 1 {
                children.extend(sub.split_by_class(&alive_class(&alive), ctx.kmin));
                return None;
            }
            let b = blocks.swap_remove(0);
            if b.lambda != u64::MAX && 2 * b.lambda > n_alive as u64 {
                clusters.push(b.sub.ids);
            } else {
                children.extend(b.sub.split_side(&b.side, ctx.kmin));
            }
            return None;
        }
        // Q: the alive periphery plus one vertex per block.
        let np = periphery.len();
        for (k, &p) in periphery.iter().enumerate() {
            qidx[p as usize] = k as u32;
        }
        let mut qe: Vec<(u32, u32, u64)> = Vec::new();
        for (k, &p) in periphery.iter().enumerate() {
            for i in g.range(p as usize) {
                let u = g.target(i);
                if !alive[u] {
                    continue;
                }
                if block_of[u] != NONE {
                    qe.push((k as u32, (np as u32) + block_of[u], g.weight(i)));
                } else if u > p as usize {
                    qe.push((k as u32, qidx[u], g.weight(i)));
                }
            }
        }
        let q = Graph::from_edges(np + nb, &qe, |&e| e, false);
        drop(qe);
        let (lq, qside) = ctx.cut(&q);
        if lq > min_lambda {
            // A cut through a block may be lighter: cut the whole remaining graph.
            let mut rest = sub.split_by_class(&alive_class(&alive), 1);
            debug_assert_eq!(rest.len(), 1);
            return rest.pop();
        }
        if !unit && 2 * lq > n_alive as u64 {
            clusters.push((0..n).filter(|&v| alive[v]).map(|v| sub.ids[v]).collect());
            return None;
        }
        let mut in_side = vec![false; np + nb];
        for &x in &qside {
            in_side[x as usize] = true;
        }
        let blocks_in = (np..np + nb).filter(|&x| in_side[x]).count();
        // Class of every alive vertex by its Q vertex's side.
        let side_class = |alive: &[bool], in_side: &[bool]| -> Vec<u32> {
            (0..n)
                .map(|v| {
                    if !alive[v] {
                        NONE
                    } else if block_of[v] != NONE {
                        in_side[np + block_of[v] as usize] as u32
                    } else {
                        in_side[qidx[v] as usize] as u32
                    }
                })
                .collect()
        };
        if blocks_in != 0 && blocks_in != nb {
            // The cut separates blocks: split for good.
            children.extend(sub.split_by_class(&side_class(&alive, &in_side), ctx.kmin));
            return None;
        }
        // The side without blocks is pure periphery: split it off and go on with the rest.
        let s_side = blocks_in == 0;
        let gone: Vec<u32> = periphery
            .iter()
            .copied()
            .filter(|&p| in_side[qidx[p as usize] as usize] == s_side)
            .collect();
        let mut gone_class = vec![NONE; n];
        for &v in &gone {
            gone_class[v as usize] = 0;
        }
        children.extend(sub.split_by_class(&gone_class, ctx.kmin));
        for &v in &gone {
            alive[v as usize] = false;
        }
        for &v in &gone {
            for i in g.range(v as usize) {
                let u = g.target(i);
                if alive[u] {
                    d[u] -= g.weight(i);
                }
            }
        }
        n_alive -= gone.len();
        // Both sides of a minimum cut of a connected graph are connected (were a side in two
        // pieces, the lighter piece alone would be a lighter cut), so the rest stays connected.
    }
}

/// Singleton adoption (see [`HcsParams::singleton_adoption`]) on sorted clusters; returns them
/// re-sorted.
fn adopt_singletons(g: &Graph, clusters: Vec<Vec<u32>>) -> Vec<Vec<u32>> {
    let n = g.n();
    let k = clusters.len();
    if k == 0 {
        return clusters;
    }
    let mut cluster_of = vec![NONE; n];
    let mut size: Vec<u64> = clusters.iter().map(|c| c.len() as u64).collect();
    for (i, c) in clusters.iter().enumerate() {
        for &v in c {
            cluster_of[v as usize] = i as u32;
        }
    }
    let mut acc = vec![0u64; k];
    let mut touched: Vec<u32> = Vec::new();
    loop {
        let mut changed = false;
        for v in 0..n {
            if cluster_of[v] != NONE {
                continue;
            }
            for i in g.range(v) {
                let c = cluster_of[g.target(i)];
                if c != NONE {
                    if acc[c as usize] == 0 {
                        touched.push(c);
                    }
                    acc[c as usize] += g.weight(i);
                }
            }
            let mut best: Option<(u64, u32)> = None;
            for &c in &touched {
                let w = acc[c as usize];
                let better = match best {
                    None => true,
                    Some((bw, bc)) => w > bw || (w == bw && c < bc),
                };
                if better {
                    best = Some((w, c));
                }
            }
            for &c in &touched {
                acc[c as usize] = 0;
            }
            touched.clear();
            if let Some((w, c)) = best {
                if 2 * w > size[c as usize] + 1 {
                    cluster_of[v] = c;
                    size[c as usize] += 1;
                    changed = true;
                }
            }
        }
        if !changed {
            break;
        }
    }
    let mut out = vec![Vec::new(); k];
    for v in 0..n {
        if cluster_of[v] != NONE {
            out[cluster_of[v] as usize].push(v as u32);
        }
    }
    sort_clusters(&mut out);
    out
}
