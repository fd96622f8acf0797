//! The distance graph: which features keep a constant distance through the motion.
//!
//! Takes a [`TrackSet`](articulate_traj::TrackSet) and gives a [`DistanceGraph`]: one vertex per feature tracked through the
//! whole interaction (lost features are discarded first, as in Katz & Brock 2008, §IV), and an edge
//! between two vertices iff their image distance stays within a tolerance of constant in every frame
//! (§III-B). The graph carries the vertices' full trajectories forward, since the joint stage needs
//! them. Two experimental options add vertices beyond the paper's: [`bridge`] completes partial
//! tracks that one rigid group carries, and [`GraphParams::partial`] carries the frame-0 features
//! lost before the end as vertices without edges ([`DistanceGraph::partial`]) for the clustering
//! stage's partial bodies.
//!
//! The tolerance is derived from the data, not set per object (see [`derive_tolerance`]).
//!
//! ```
//! use articulate_graph::{build_graph, GraphParams};
//! use articulate_traj::*;
//! // Features 0-3 on one rigid body translating right, 4-7 on another moving down.
//! let mut b = TrackSetBuilder::new(TrackHeader::new(200, 200, "example"));
//! for f in 0..10u32 {
//!     let t = f as f32;
//!     let mut points = Vec::new();
//!     for k in 0..4u32 {
//!         let (dx, dy) = ((k % 2) as f32 * 12.0, (k / 2) as f32 * 9.0);
//!         points.push(TrackPoint::tracked(k, 10.0 + dx + t, 10.0 + dy));
//!         points.push(TrackPoint::tracked(4 + k, 120.0 + dx, 100.0 + dy + 3.0 * t));
//!     }
//!     points.sort_by_key(|p| p.id);
//!     b.push(&FrameRecord { frame: f, points }).unwrap();
//! }
//! let g = build_graph(&b.build(), &GraphParams::default()).unwrap();
//! // Every pair within a body is joined (6 each), no pair across.
//! assert_eq!(g.edges.len(), 12);
//! assert!(g.edges.iter().all(|e| (e[0] < 4) == (e[1] < 4)));
//! ```

pub mod bridge;
mod build;

pub use bridge::{bridge_tracks, BridgedSpan};
pub use build::{
    build_graph, derive_tolerance, distance_ranges, motions, pair_range, rigid_motion, Motion,
    Tolerance, BACKGROUND_HYPOTHESES, MOVING_MIN_PX, RIGID_NEIGHBOURS, STATIC_MOVING_MULTIPLE,
};

use articulate_format::{Kind, Payload};
use serde::{Deserialize, Serialize};

/// Layout version of the graph file.
pub const GRAPH_VERSION: u16 = 3;

/// Errors of the graph stage. Too little data (fewer than two frames or features) is not one: it
/// gives a graph without edges, so that the model can say the scene showed no motion.
#[derive(Debug, thiserror::Error)]
pub enum GraphError {
    /// A parameter is out of range.
    #[error("invalid parameter: {0}")]
    BadParams(String),
}

/// One vertex: a feature tracked in every frame.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FeatureTrack {
    /// The tracker's feature id.
    pub id: u32,
    /// Position in every frame, frame 0 first.
    pub positions: Vec<[f32; 2]>,
}

/// The distance graph with the trajectories of its vertices.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct DistanceGraph {
    /// Image width in pixels.
    pub width: u32,
    /// Image height in pixels.
    pub height: u32,
    /// Number of frames of every trajectory.
    pub frames: u32,
    /// Vertices, in increasing feature id.
    pub features: Vec<FeatureTrack>,
    /// Edges as vertex-index pairs `[i, j]`, `i < j`, sorted.
    pub edges: Vec<[u32; 2]>,
    /// How the distance tolerance was derived, and its value.
    pub tolerance: Tolerance,
    /// Features dropped because they were not tracked through the whole sequence (and not
    /// bridged).
    pub dropped_features: u32,
    /// Vertices completed by bridging (see [`bridge`]), in increasing id, with the frames their
    /// features were tracked in; outside them a vertex moves as the rigid group that carried it.
    pub bridged: Vec<BridgedSpan>,
    /// The *partial vertices*: the last `partial.len()` vertices of [`features`](Self::features)
    /// (in increasing id among themselves) are features detected in frame 0 and lost before the
    /// last frame, and `partial[k]` is the number of frames the `k`-th of them was tracked in
    /// (from frame 0). After that its position is held at the last one tracked. No edge touches
    /// a partial vertex: the paper's graph is that of the complete tracks. They are carried for
    /// the clustering stage's partial bodies (`articulate_cluster`), which found a body only where
    /// the complete tracks left none. Empty when [`GraphParams::partial`] is off.
    pub partial: Vec<u32>,
}

impl Payload for DistanceGraph {
    const KIND: Kind = Kind::Graph;
    const VERSION: u16 = GRAPH_VERSION;
}

impl DistanceGraph {
    /// Number of complete (or bridged) vertices: `0..complete_len()`; the partial vertices follow.
    pub fn complete_len(&self) -> usize {
        self.features.len().saturating_sub(self.partial.len())
    }

    /// Frames vertex `v` was observed in, from frame 0: all of them for a complete vertex.
    pub fn observed_frames(&self, v: usize) -> u32 {
        let c = self.complete_len();
        if v < c {
            self.frames
        } else {
            self.partial.get(v - c).copied().unwrap_or(0)
        }
    }

    /// Check invariants after decoding (a file is input, not trusted).
    pub fn validate(&self) -> Result<(), String> {
        let n = self.features.len();
        if self.partial.len() > n {
            return Err(format!(
                "{} partial vertices among {n} vertices",
                self.partial.len()
            ));
        }
        let complete = n - self.partial.len();
        for (k, &o) in self.partial.iter().enumerate() {
            if o < 2 || o >= self.frames {
                return Err(format!(
                    "partial vertex {} is observed in {o} frames of {}: a partial vertex has at \
                     least 2 and fewer than all",
                    complete + k,
                    self.frames
                ));
            }
        }
        for (k, f) in self.features.iter().enumerate() {
            if f.positions.len() != self.frames as usize {
                return Err(format!(
                    "vertex {k} has {} positions for {} frames",
                    f.positions.len(),
                    self.frames
                ));
            }
            if f.positions
                .iter()
                .any(|p| !p[0].is_finite() || !p[1].is_finite())
            {
                return Err(format!(
                    "vertex {k} (feature {}) has a non-finite position",
                    f.id
                ));
            }
            // Finite is not enough: the joint fits square coordinates, and 1e30 squared is not.
            if let Some(p) = f
                .positions
                .iter()
                .find(|p| !articulate_traj::plausible_position(self.width, self.height, p[0], p[1]))
            {
                return Err(format!(
                    "vertex {k} (feature {}) is at ({:?}, {:?}), far outside the {}x{} image",
                    f.id, p[0], p[1], self.width, self.height
                ));
            }
        }
        for e in &self.edges {
            if e[0] >= e[1] || e[1] as usize >= n {
                return Err(format!("edge {:?} is invalid for {n} vertices", e));
            }
            if e[1] as usize >= complete {
                return Err(format!("edge {:?} touches a partial vertex", e));
            }
        }
        if !self.tolerance.tolerance_px.is_finite() || self.tolerance.tolerance_px < 0.0 {
            return Err("tolerance is not a finite non-negative number".into());
        }
        Ok(())
    }
    /// Adjacency lists, one per vertex, sorted.
    pub fn adjacency(&self) -> Vec<Vec<u32>> {
        let mut adj = vec![Vec::new(); self.features.len()];
        for &[a, b] in &self.edges {
            adj[a as usize].push(b);
            adj[b as usize].push(a);
        }
        for a in &mut adj {
            a.sort_unstable();
        }
        adj
    }
}

/// Parameters of the distance graph. The defaults need no tuning per object: the tolerance comes
/// from the measured tracking noise (see [`derive_tolerance`]).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct GraphParams {
    /// A fixed tolerance in pixels instead of the derived one.
    pub tolerance_px: Option<f32>,
    /// Multiple of the measured per-pair distance noise that a rigid pair's distance may wander.
    pub noise_multiple: f32,
    /// Lower bound of the derived tolerance in pixels (below this, subpixel interpolation error of
    /// any tracker dominates the measured noise).
    pub min_tolerance_px: f32,
    /// Upper bound of the derived tolerance as a fraction of the image diagonal.
    pub max_tolerance_fraction: f32,
    /// Complete the partial tracks that one rigid group of complete tracks carries (see
    /// [`bridge`]): off, the paper's rule (complete tracks only). On, it gives the pocket knife's
    /// occluded saw its body in 5 more trials of 30 (and loses one), but costs 7 of the paper's
    /// 150 trials: a drifting group of a link's features gains bridged members and becomes a
    /// body of its own (`docs/results.md`, "Bridging partial tracks").
    #[serde(default)]
    pub bridge: bool,
    /// Carry the frame-0 features lost before the last frame (tracked in at least
    /// [`MIN_PARTIAL_FRAMES`] frames, not bridged) as partial vertices without edges (see
    /// [`DistanceGraph::partial`]): off (experimental, with the clustering's partial bodies:
    /// `docs/results.md`, "Partial bodies"). They change nothing in the graph; the clustering
    /// stage may found bodies on them.
    #[serde(default)]
    pub partial: bool,
}

/// Least number of frames a partial vertex was tracked in (from frame 0).
pub const MIN_PARTIAL_FRAMES: u32 = 3;

impl Default for GraphParams {
    fn default() -> Self {
        GraphParams {
            tolerance_px: None,
            noise_multiple: 3.0,
            min_tolerance_px: 1.0,
            max_tolerance_fraction: 0.01,
            bridge: false,
            partial: false,
        }
    }
}
