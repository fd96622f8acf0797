//! Synthetic body sets with known motion, for tests, examples and benchmarks.
//!
//! Each [`SynthBody`] is a set of frame-0 feature positions and one planar pose per frame; the
//! features are placed at `pose_t(point)` plus Gaussian noise (deterministic for a seed). The
//! distance graph is built as `articulate-graph` builds it (derived tolerance), and the bodies are
//! the ground-truth clusters, so the joint stage can be tested without the tracker or the
//! clustering.

use articulate_cluster::{Body, BodySet, HcsParams};
use articulate_graph::{
    derive_tolerance, distance_ranges, DistanceGraph, FeatureTrack, GraphParams,
};

/// A planar rigid motion `x ↦ R(theta)·x + t` (theta from +x toward +y).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Pose {
    /// Rotation (radians).
    pub theta: f64,
    /// Translation (px).
    pub t: [f64; 2],
}

impl Pose {
    /// No motion.
    pub const IDENTITY: Pose = Pose {
        theta: 0.0,
        t: [0.0, 0.0],
    };
    /// Rotation by `angle` about `centre`.
    pub fn rotation_about(centre: [f64; 2], angle: f64) -> Pose {
        let (s, c) = angle.sin_cos();
        let rc = [c * centre[0] - s * centre[1], s * centre[0] + c * centre[1]];
        Pose {
            theta: angle,
            t: [centre[0] - rc[0], centre[1] - rc[1]],
        }
    }
    /// Translation by `v`.
    pub fn translation(v: [f64; 2]) -> Pose {
        Pose { theta: 0.0, t: v }
    }
    /// The point moved by this pose.
    pub fn apply(&self, p: [f64; 2]) -> [f64; 2] {
        let (s, c) = self.theta.sin_cos();
        [
            c * p[0] - s * p[1] + self.t[0],
            s * p[0] + c * p[1] + self.t[1],
        ]
    }
    /// First `self`, then `next`.
    pub fn then(&self, next: &Pose) -> Pose {
        Pose {
            theta: self.theta + next.theta,
            t: next.apply(self.t),
        }
    }
}

/// One synthetic rigid body.
#[derive(Clone, Debug, PartialEq)]
pub struct SynthBody {
    /// Frame-0 feature positions (px).
    pub points: Vec<[f64; 2]>,
    /// Pose per frame, mapping frame-0 positions to that frame (frame 0 is usually the identity).
    pub poses: Vec<Pose>,
}

impl SynthBody {
    /// A body from its frame-0 points and poses.
    pub fn new(points: Vec<[f64; 2]>, poses: Vec<Pose>) -> Self {
        SynthBody { points, poses }
    }
}

/// `cols × rows` points on a grid with spacing `step` from `(x0, y0)`.
pub fn grid(x0: f64, y0: f64, cols: u32, rows: u32, step: f64) -> Vec<[f64; 2]> {
    (0..rows)
        .flat_map(|r| (0..cols).map(move |c| [x0 + step * c as f64, y0 + step * r as f64]))
        .collect()
}

/// Deterministic Gaussian noise (SplitMix64 + Box–Muller).
pub struct Noise(u64);

impl Noise {
    /// A generator for `seed`.
    pub fn new(seed: u64) -> Self {
        Noise(seed ^ 0x5DEE_CE66_D1CE_4E5B)
    }
    fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    /// Uniform in (0, 1).
    pub fn uniform(&mut self) -> f64 {
        ((self.next_u64() >> 11) as f64 + 0.5) / (1u64 << 53) as f64
    }
    /// Standard normal.
    pub fn gauss(&mut self) -> f64 {
        let (u, v) = (self.uniform(), self.uniform());
        (-2.0 * u.ln()).sqrt() * (std::f64::consts::TAU * v).cos()
    }
}

/// A [`BodySet`] of the given bodies (ids and order as given; every body must have one pose per
/// frame, the same number for all) with Gaussian noise of σ = `noise_px` per coordinate.
///
/// # Panics
/// If the bodies disagree on the number of frames (a programming error in a test).
pub fn body_set(
    width: u32,
    height: u32,
    bodies: &[SynthBody],
    noise_px: f64,
    seed: u64,
) -> BodySet {
    let frames = bodies.first().map_or(0, |b| b.poses.len());
    assert!(
        bodies.iter().all(|b| b.poses.len() == frames),
        "every synthetic body needs one pose per frame"
    );
    let mut rng = Noise::new(seed);
    let mut features = Vec::new();
    let mut out = Vec::new();
    for (k, b) in bodies.iter().enumerate() {
        let mut vertices = Vec::new();
        for &p in &b.points {
            let positions = b
                .poses
                .iter()
                .map(|pose| {
                    let q = pose.apply(p);
                    [
                        (q[0] + noise_px * rng.gauss()) as f32,
                        (q[1] + noise_px * rng.gauss()) as f32,
                    ]
                })
                .collect();
            vertices.push(features.len() as u32);
            features.push(FeatureTrack {
                id: features.len() as u32,
                positions,
            });
        }
        out.push(Body {
            id: k as u32,
            vertices,
            observed_frames: frames as u32,
        });
    }
    let tolerance = derive_tolerance(&features, width, height, &GraphParams::default());
    let ranges = distance_ranges(&features);
    let n = features.len();
    let mut edges = Vec::new();
    let mut k = 0;
    for i in 0..n {
        for j in i + 1..n {
            if ranges[k] <= tolerance.tolerance_px {
                edges.push([i as u32, j as u32]);
            }
            k += 1;
        }
    }
    let graph = DistanceGraph {
        width,
        height,
        frames: frames as u32,
        features,
        edges,
        tolerance,
        dropped_features: 0,
        bridged: Vec::new(),
        partial: Vec::new(),
    };
    BodySet {
        graph,
        bodies: out,
        noise: Vec::new(),
        params: HcsParams::default(),
        min_cut_calls: 0,
    }
}
