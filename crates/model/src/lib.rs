//! The kinematic model of the scene's articulated objects.
//!
//! Takes a [`JointSet`] (from `articulate-joints`: bodies, joints, pair evidence) and gives a
//! [`Model`]: the *objects* (connected components of the graph whose vertices are bodies and whose
//! edges are joints — the background, and any body without joints, is an object of one body), for
//! each object a *root* body and a spanning tree of its joints, and the Denavit–Hartenberg
//! parameters of every joint along each root-to-leaf chain, with joint limits from the observed
//! range. This is the model building at the end of §III-C of Katz & Brock, *Manipulating
//! articulated objects with interactive perception*, ICRA 2008, in the parametrisation of
//! Denavit & Hartenberg, *A kinematic notation for lower-pair mechanisms based on matrices*
//! (1955). The joints themselves were chosen by BIC (Schwarz, *Estimating the dimension of a
//! model*, 1978); see `articulate-joints`.
//!
//! Outputs: the model JSON (a contract other programs read; [`Model::to_json_pretty`],
//! [`Model::from_json`]), URDF ([`to_urdf`]) and Graphviz DOT ([`to_dot`]).
//!
//! # Conventions
//!
//! * **Coordinates**: frame-0 image pixels; x right, y down, z into the table (right handed).
//!   Angles are measured from +x toward +y, i.e. right-handed about +z (clockwise on screen).
//! * **Background**: [`ModelParams::background`] if given, else the body with the most features
//!   (ties: the earlier body; `articulate-cluster` orders bodies largest first).
//! * **Root** of an object: the background if the object contains it; otherwise the body that
//!   moved least relative to the background (smallest largest-displacement in the pair evidence);
//!   the object's largest body if there is no background evidence. The root is attached to the
//!   world, so its frame is the object's base.
//! * **Tree**: grown from the root by most confident joint first (Prim); joints that would close a
//!   loop are kept in the object's `joints` and `loop_joints` with `in_tree: false` and get no DH
//!   row. In the model every joint's `bodies` are `[parent, child]` (tree order), and its joint
//!   variable is the motion of the child relative to the parent since frame 0 (prismatic axes are
//!   oriented so that this is positive along `axis`).
//! * **DH (standard, distal)**: the axis of joint `i` is `z_{i−1}`; a row maps frame `i−1` to `i` by
//!   `Rot_z(θ)·Trans_z(d)·Trans_x(a)·Rot_x(α)`. Revolute axes are `+z` (perpendicular to the image)
//!   at the pivot; prismatic axes lie in the image plane through the joint's position. The frame of
//!   a chain's last link takes a virtual tool axis `+z` through that link's frame-0 centroid. The
//!   base frame of a chain has its origin on the first joint's axis, z along it, x the image x axis
//!   (revolute) or `image z × axis` (prismatic); it is given with every chain. Rows are values at
//!   the frame-0 configuration: a revolute joint's variable is `θ`, a prismatic one's `d`, and the
//!   row's `lower`/`upper` are that variable's observed limits. In the plane, consecutive revolute
//!   joints give `α = 0, d = 0, a` = pivot distance; a prismatic joint next to a revolute one gives
//!   `α = ±π/2`. A branching tree has one chain per leaf; a joint shared by several chains takes
//!   its object-level row from the first chain (the rows of a joint before a branch depend on which
//!   branch continues).
//!
//! ```
//! use articulate_joints::synth::{body_set, grid, Pose, SynthBody};
//! use articulate_joints::{find_joints, JointParams};
//! use articulate_model::{build_model, to_dot, to_urdf, Model, ModelParams};
//! // A static background, and a pair of scissors pushed across it (drifting right while turning
//! // ever faster) while its second blade opens by 0.6 rad about (300, 200).
//! let frames = 20;
//! let push = |t: usize| {
//!     let s = t as f64 / (frames - 1) as f64;
//!     Pose::rotation_about([250.0, 200.0], 0.2 * s * s).then(&Pose::translation([30.0 * s, 0.0]))
//! };
//! let bg = SynthBody::new(grid(20.0, 20.0, 12, 3, 40.0), vec![Pose::IDENTITY; frames]);
//! let a = SynthBody::new(grid(210.0, 188.0, 10, 4, 8.0), (0..frames).map(push).collect());
//! let b = SynthBody::new(grid(310.0, 188.0, 10, 4, 8.0), (0..frames)
//!     .map(|t| Pose::rotation_about([300.0, 200.0], 0.6 * t as f64 / 19.0).then(&push(t)))
//!     .collect());
//! let joints = find_joints(body_set(640, 480, &[bg, a, b], 0.3, 1), &JointParams::default()).unwrap();
//! let model = build_model(&joints, &ModelParams::default());
//! assert_eq!(model.objects.len(), 2); // the background, and the scissors
//! assert_eq!(model.joints.len(), 1);
//! assert_eq!(model.objects[1].root, Some(1)); // the blade that moved least on the table
//! let back = Model::from_json(&model.to_json_pretty()).unwrap();
//! assert_eq!(back, model);
//! assert!(to_urdf(&model, 0.001, "scissors").contains("<joint name=\"joint_0\" type=\"revolute\">"));
//! assert!(to_dot(&model).contains("b1 -> b2"));
//! ```

mod dh;
mod export;

pub use export::{to_dot, to_urdf};

use articulate_joints::{JointKind, JointSet, Relation};
use serde::{Deserialize, Serialize};

/// The `format` field of a model file.
pub const MODEL_FORMAT: &str = "articulate-model";
/// The newest `version` this build writes and reads.
pub const MODEL_VERSION: u32 = 1;

/// Errors of the model stage (reading a model file).
#[derive(Debug, thiserror::Error)]
pub enum ModelError {
    /// The text is not JSON of the model's shape.
    #[error("model JSON does not parse: {0}")]
    Json(String),
    /// The `format` field names another format.
    #[error("not an articulate model: format is {0:?}, expected {MODEL_FORMAT:?}")]
    Format(String),
    /// The file is of a newer (or invalid) version.
    #[error("model version {0} is not supported (this build reads versions 1 to {MODEL_VERSION})")]
    Version(u32),
    /// The content is inconsistent.
    #[error("invalid model: {0}")]
    Invalid(String),
}

/// Image size in pixels.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct ImageSize {
    /// Width (px).
    pub width: u32,
    /// Height (px).
    pub height: u32,
}

/// A rigid body.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ModelBody {
    /// Body id (as in the joint stage).
    pub id: u32,
    /// The object it belongs to.
    pub object: u32,
    /// Frame-0 image positions of its features (px).
    pub points: Vec<[f64; 2]>,
    /// Number of features.
    #[serde(default)]
    pub features: u32,
    /// Frame-0 centroid of its features (px).
    #[serde(default)]
    pub centroid: [f64; 2],
    /// Tracker feature ids, parallel to `points`.
    #[serde(default)]
    pub feature_ids: Vec<u32>,
    /// Whether this is the background.
    #[serde(default)]
    pub background: bool,
    /// Frames the body was observed in, from frame 0: all of them, or fewer for a body founded
    /// on features the interaction lost (a partial body; its joints were measured on these
    /// frames). 0 in models written before this field.
    #[serde(default)]
    pub observed_frames: u32,
}

/// A joint.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ModelJoint {
    /// Joint id (index in [`Model::joints`]).
    pub id: u32,
    /// `"revolute"` or `"prismatic"`.
    pub kind: JointKind,
    /// `[parent, child]` body ids.
    pub bodies: [u32; 2],
    /// Pivot (revolute) or a point on the axis (prismatic), frame-0 image px.
    pub position: [f64; 2],
    /// Unit axis in the image for prismatic joints (child moves toward +axis as the variable
    /// grows); `null` for revolute joints (axis +z, into the table).
    pub axis: Option<[f64; 2]>,
    /// Confidence in the joint, in [0, 1]: the posterior probability of its type times the
    /// probability that both bodies are real (`articulate_joints::body_reality`).
    pub confidence: f64,
    /// The object it belongs to.
    #[serde(default)]
    pub object: u32,
    /// Parent body (toward the root).
    #[serde(default)]
    pub parent: u32,
    /// Child body.
    #[serde(default)]
    pub child: u32,
    /// Whether the joint is in the object's spanning tree (false: it closes a loop).
    #[serde(default)]
    pub in_tree: bool,
    /// Observed range of the variable (rad or px).
    #[serde(default)]
    pub range: f64,
    /// Joint limits: observed extremes of the variable relative to frame 0 (rad or px).
    #[serde(default)]
    pub lower: f64,
    /// See `lower`.
    #[serde(default)]
    pub upper: f64,
    /// RMS residual of the joint model fit (px).
    #[serde(default)]
    pub residual_px: f64,
    /// Graph vertices shared by both bodies (the paper's joint features).
    #[serde(default)]
    pub support_features: u32,
    /// Index of the joint in the joint stage's output.
    #[serde(default)]
    pub source: u32,
}

/// One Denavit–Hartenberg row (values at the frame-0 configuration).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct DhRow {
    /// The joint id.
    pub joint: u32,
    /// Rotation about `z_{i−1}` (rad).
    pub theta: f64,
    /// Offset along `z_{i−1}` (px).
    pub d: f64,
    /// Length of the common normal (px).
    pub a: f64,
    /// Twist about `x_i` (rad).
    pub alpha: f64,
    /// The joint variable: `"theta"` (revolute) or `"d"` (prismatic).
    #[serde(default)]
    pub variable: String,
    /// Observed lower limit of the variable (its frame-0 value plus the joint's `lower`).
    #[serde(default)]
    pub lower: f64,
    /// Observed upper limit of the variable.
    #[serde(default)]
    pub upper: f64,
}

/// A DH frame in frame-0 image coordinates (px; 3-D with z into the table).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct DhFrame {
    /// Origin.
    pub origin: [f64; 3],
    /// Unit x axis.
    pub x_axis: [f64; 3],
    /// Unit z axis.
    pub z_axis: [f64; 3],
}

/// A root-to-leaf chain with its own DH table.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct DhChain {
    /// Joint ids from the root outward.
    pub joints: Vec<u32>,
    /// Bodies from the root outward (one more than joints).
    pub bodies: Vec<u32>,
    /// Frame 0 of the chain (z along the first joint's axis).
    pub base: DhFrame,
    /// One row per joint.
    pub dh: Vec<DhRow>,
    /// The frame each row leads to (frame `i` after row `i`), at the frame-0 configuration.
    #[serde(default)]
    pub frames: Vec<DhFrame>,
}

/// An object: bodies connected by joints.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ModelObject {
    /// Object id.
    pub id: u32,
    /// Its bodies.
    pub bodies: Vec<u32>,
    /// Its joints (tree joints first, then loop joints).
    pub joints: Vec<u32>,
    /// DH row of every tree joint.
    pub dh: Vec<DhRow>,
    /// The root body.
    #[serde(default)]
    pub root: Option<u32>,
    /// Whether it contains the background.
    #[serde(default)]
    pub background: bool,
    /// `"single"`, `"serial"` or `"branching"`.
    #[serde(default)]
    pub structure: String,
    /// Joints outside the spanning tree.
    #[serde(default)]
    pub loop_joints: Vec<u32>,
    /// Root-to-leaf chains with full DH tables.
    #[serde(default)]
    pub chains: Vec<DhChain>,
}

/// The joint stage's decision about a pair of bodies (all pairs, including "unobserved").
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ModelRelation {
    /// Body ids `[reference, other]`.
    pub bodies: [u32; 2],
    /// `"rigid"`, `"revolute"`, `"prismatic"`, `"disconnected"` or `"unobserved"`.
    pub relation: Relation,
    /// Confidence in the decision (posterior probability times the bodies' reality).
    pub confidence: f64,
    /// Largest relative displacement between two frames (px).
    pub relative_motion_px: f64,
    /// BIC margin to the runner-up.
    pub bic_margin: f64,
}

/// The kinematic model (the JSON contract; field names are fixed, extra fields are allowed).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Model {
    /// Always `"articulate-model"`.
    pub format: String,
    /// Layout version (1).
    pub version: u32,
    /// Image size.
    pub image: ImageSize,
    /// Number of frames observed.
    pub frames: u32,
    /// Bodies.
    pub bodies: Vec<ModelBody>,
    /// Joints.
    pub joints: Vec<ModelJoint>,
    /// Objects.
    pub objects: Vec<ModelObject>,
    /// The background body, if any.
    #[serde(default)]
    pub background: Option<u32>,
    /// Tracking noise measured by the joint stage (px).
    #[serde(default)]
    pub noise_px: f64,
    /// Every pair's relation.
    #[serde(default)]
    pub relations: Vec<ModelRelation>,
    /// Why the scene held too little evidence to learn any structure, when it did: fewer than two
    /// frames, no feature tracked through the sequence, no rigid body, or no body that moved
    /// relative to another. Such a model is an answer ("nothing to learn here"), not an error;
    /// the field is left out when the model rests on observed motion.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub insufficient_evidence: Option<String>,
}

/// Parameters of model building.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ModelParams {
    /// The background body id (default: the body with the most features).
    pub background: Option<u32>,
    /// Joints less confident than this are left out (default 0: keep every joint found).
    pub min_confidence: f64,
    /// Bodies the user names as roots (default none). The object containing one has it as its
    /// root (and its DH chains start there) instead of the body that moved least relative to the
    /// background; the first named body of an object wins. Ids that name no body are ignored
    /// here (callers check them: [`ModelParams::unknown_roots`]).
    pub roots: Vec<u32>,
}

impl ModelParams {
    /// The ids in [`ModelParams::roots`] that name no body of `js`.
    pub fn unknown_roots(&self, js: &JointSet) -> Vec<u32> {
        self.roots
            .iter()
            .copied()
            .filter(|r| !js.bodies.bodies.iter().any(|b| b.id == *r))
            .collect()
    }
}

impl Default for ModelParams {
    fn default() -> Self {
        ModelParams {
            background: None,
            min_confidence: 0.0,
            roots: Vec::new(),
        }
    }
}

/// Build the kinematic model from the joints.
pub fn build_model(js: &JointSet, params: &ModelParams) -> Model {
    let set = &js.bodies;
    let g = &set.graph;
    let nb = set.bodies.len();
    let index_of = |id: u32| set.bodies.iter().position(|b| b.id == id);
    // Bodies.
    let mut bodies: Vec<ModelBody> = set
        .bodies
        .iter()
        .map(|b| {
            let mut points = Vec::with_capacity(b.vertices.len());
            let mut feature_ids = Vec::with_capacity(b.vertices.len());
            for &v in &b.vertices {
                if let Some(f) = g.features.get(v as usize) {
                    let p = f.positions.first().copied().unwrap_or([0.0, 0.0]);
                    points.push([p[0] as f64, p[1] as f64]);
                    feature_ids.push(f.id);
                }
            }
            let n = points.len().max(1) as f64;
            let centroid = points
                .iter()
                .fold([0.0, 0.0], |a, p| [a[0] + p[0] / n, a[1] + p[1] / n]);
            ModelBody {
                id: b.id,
                object: 0,
                features: points.len() as u32,
                points,
                centroid,
                feature_ids,
                background: false,
                observed_frames: b.observed_frames,
            }
        })
        .collect();
    let background = params.background.and_then(index_of).or_else(|| {
        (0..nb).fold(None, |best: Option<usize>, k| match best {
            Some(b) if bodies[b].features >= bodies[k].features => Some(b),
            _ => Some(k),
        })
    });
    if let Some(b) = background {
        bodies[b].background = true;
    }
    // Joints kept, as (source index, parent index, child index) later.
    let kept: Vec<(usize, usize, usize)> = js
        .joints
        .iter()
        .enumerate()
        .filter(|(_, j)| j.confidence >= params.min_confidence && j.confidence.is_finite())
        .filter_map(
            |(k, j)| match (index_of(j.bodies[0]), index_of(j.bodies[1])) {
                (Some(a), Some(b)) if a != b => Some((k, a, b)),
                _ => None,
            },
        )
        .collect();
    // Connected components (union-find over body indices).
    let mut parent: Vec<usize> = (0..nb).collect();
    fn find(p: &mut [usize], mut x: usize) -> usize {
        while p[x] != x {
            p[x] = p[p[x]];
            x = p[x];
        }
        x
    }
    for &(_, a, b) in &kept {
        let (ra, rb) = (find(&mut parent, a), find(&mut parent, b));
        if ra != rb {
            parent[ra.max(rb)] = ra.min(rb);
        }
    }
    let mut comp_of_root: Vec<Option<usize>> = vec![None; nb];
    let mut components: Vec<Vec<usize>> = Vec::new();
    for k in 0..nb {
        let r = find(&mut parent, k);
        let c = *comp_of_root[r].get_or_insert_with(|| {
            components.push(Vec::new());
            components.len() - 1
        });
        components[c].push(k);
    }
    // Motion of each body relative to the background, from the pair evidence.
    let motion_to_bg = |k: usize| -> Option<f64> {
        let bg = background?;
        if k == bg {
            return Some(0.0);
        }
        let p = js.pair(set.bodies[bg].id, set.bodies[k].id)?;
        (p.observations > 0).then_some(p.relative_motion_px)
    };

    let mut joints: Vec<Option<ModelJoint>> = vec![None; kept.len()];
    let mut objects = Vec::with_capacity(components.len());
    for (oid, comp) in components.iter().enumerate() {
        for &k in comp {
            bodies[k].object = oid as u32;
        }
        let contains_bg = background.is_some_and(|b| comp.contains(&b));
        let largest = comp.iter().copied().fold(comp[0], |b, k| {
            if bodies[k].features > bodies[b].features {
                k
            } else {
                b
            }
        });
        let named = params
            .roots
            .iter()
            .filter_map(|&id| index_of(id))
            .find(|k| comp.contains(k));
        let root = if let Some(k) = named {
            k
        } else if let (true, Some(b)) = (contains_bg, background) {
            b
        } else {
            let mut best: Option<(f64, usize)> = None;
            for &k in comp {
                if let Some(m) = motion_to_bg(k) {
                    let better = match best {
                        None => true,
                        Some((bm, bk)) => {
                            m < bm || (m == bm && bodies[k].features > bodies[bk].features)
                        }
                    };
                    if better {
                        best = Some((m, k));
                    }
                }
            }
            best.map_or(largest, |(_, k)| k)
        };
        // Prim: most confident joint from the tree to a new body first.
        let local: Vec<usize> = (0..kept.len())
            .filter(|&i| comp.contains(&kept[i].1))
            .collect();
        let mut in_tree_body = vec![false; nb];
        in_tree_body[root] = true;
        let mut tree: Vec<(usize, usize, usize)> = Vec::new(); // (kept index, parent, child)
        loop {
            let mut best: Option<(f64, usize, usize, usize)> = None;
            for &i in &local {
                if tree.iter().any(|t| t.0 == i) {
                    continue;
                }
                let (src, a, b) = kept[i];
                let edge = match (in_tree_body[a], in_tree_body[b]) {
                    (true, false) => Some((a, b)),
                    (false, true) => Some((b, a)),
                    _ => None,
                };
                if let Some((p, c)) = edge {
                    let conf = js.joints[src].confidence;
                    let better = match best {
                        None => true,
                        Some(bb) => conf > bb.0,
                    };
                    if better {
                        best = Some((conf, i, p, c));
                    }
                }
            }
            let Some((_, i, p, c)) = best else { break };
            in_tree_body[c] = true;
            tree.push((i, p, c));
        }
        let loops: Vec<usize> = local
            .iter()
            .copied()
            .filter(|i| !tree.iter().any(|t| t.0 == *i))
            .collect();
        for &(i, p, c) in &tree {
            joints[i] = Some(model_joint(js, kept[i], i, p, c, oid, true, &set.bodies));
        }
        for &i in &loops {
            let (_, a, b) = kept[i];
            joints[i] = Some(model_joint(js, kept[i], i, a, b, oid, false, &set.bodies));
        }
        // Chains: depth-first from the root, children in joint order.
        let mut children: Vec<Vec<(usize, usize)>> = vec![Vec::new(); nb];
        for &(i, p, c) in &tree {
            children[p].push((i, c));
        }
        for ch in &mut children {
            ch.sort_unstable();
        }
        let mut chains_idx: Vec<(Vec<usize>, Vec<usize>)> = Vec::new();
        let mut stack: Vec<(usize, Vec<usize>, Vec<usize>)> = vec![(root, Vec::new(), vec![root])];
        while let Some((b, path, bpath)) = stack.pop() {
            if children[b].is_empty() {
                if !path.is_empty() {
                    chains_idx.push((path, bpath));
                }
                continue;
            }
            for &(i, c) in children[b].iter().rev() {
                let mut p2 = path.clone();
                p2.push(i);
                let mut b2 = bpath.clone();
                b2.push(c);
                stack.push((c, p2, b2));
            }
        }
        let mut chains = Vec::new();
        let mut dh_rows: Vec<DhRow> = Vec::new();
        for (path, bpath) in &chains_idx {
            let js_: Vec<&ModelJoint> = path.iter().filter_map(|&i| joints[i].as_ref()).collect();
            let axes: Vec<dh::Axis> = js_.iter().map(|j| axis_of(j)).collect();
            let leaf = *bpath.last().unwrap_or(&root);
            let tool = dh::Axis {
                point: [bodies[leaf].centroid[0], bodies[leaf].centroid[1], 0.0],
                dir: [0.0, 0.0, 1.0],
            };
            let mut next: Vec<dh::Axis> = axes.iter().skip(1).copied().collect();
            next.push(tool);
            let Some(first) = axes.first() else { continue };
            let base = dh::base_frame(first);
            let raw = dh::chain(base, &next);
            let frames = raw
                .iter()
                .map(|r| DhFrame {
                    origin: r.frame.origin,
                    x_axis: r.frame.x,
                    z_axis: r.frame.z,
                })
                .collect();
            let rows: Vec<DhRow> = raw
                .iter()
                .zip(&js_)
                .map(|(r, j)| {
                    let (variable, v0) = match j.kind {
                        JointKind::Revolute => ("theta", r.theta),
                        JointKind::Prismatic => ("d", r.d),
                    };
                    DhRow {
                        joint: j.id,
                        theta: r.theta,
                        d: r.d,
                        a: r.a,
                        alpha: r.alpha,
                        variable: variable.into(),
                        lower: v0 + j.lower,
                        upper: v0 + j.upper,
                    }
                })
                .collect();
            for r in &rows {
                if !dh_rows.iter().any(|x| x.joint == r.joint) {
                    dh_rows.push(r.clone());
                }
            }
            chains.push(DhChain {
                joints: js_.iter().map(|j| j.id).collect(),
                bodies: bpath.iter().map(|&k| bodies[k].id).collect(),
                base: DhFrame {
                    origin: base.origin,
                    x_axis: base.x,
                    z_axis: base.z,
                },
                dh: rows,
                frames,
            });
        }
        let structure = if comp.len() == 1 {
            "single"
        } else if children.iter().all(|c| c.len() <= 1) {
            "serial"
        } else {
            "branching"
        };
        let mut joint_ids: Vec<u32> = tree.iter().map(|t| t.0 as u32).collect();
        joint_ids.extend(loops.iter().map(|&i| i as u32));
        objects.push(ModelObject {
            id: oid as u32,
            bodies: comp.iter().map(|&k| bodies[k].id).collect(),
            joints: joint_ids,
            dh: dh_rows,
            root: Some(bodies[root].id),
            background: contains_bg,
            structure: structure.into(),
            loop_joints: loops.iter().map(|&i| i as u32).collect(),
            chains,
        });
    }
    let relations = js
        .pairs
        .iter()
        .map(|p| ModelRelation {
            bodies: p.bodies,
            relation: p.relation,
            confidence: p.confidence,
            relative_motion_px: p.relative_motion_px,
            bic_margin: p.bic_margin,
        })
        .collect();
    Model {
        format: MODEL_FORMAT.into(),
        version: MODEL_VERSION,
        image: ImageSize {
            width: g.width,
            height: g.height,
        },
        frames: g.frames,
        bodies,
        joints: joints.into_iter().flatten().collect(),
        objects,
        background: background.map(|b| set.bodies[b].id),
        noise_px: js.noise_px as f64,
        relations,
        insufficient_evidence: insufficient_evidence(js),
    }
}

/// Why `js` holds too little evidence for a kinematic structure, if it does (see
/// [`Model::insufficient_evidence`]). The checks go from the most basic lack to the least, so the
/// message names the first thing missing.
fn insufficient_evidence(js: &JointSet) -> Option<String> {
    let g = &js.bodies.graph;
    if g.frames < 2 {
        return Some(format!(
            "the scene has {} frame(s): no motion can be observed",
            g.frames
        ));
    }
    if g.features.is_empty() {
        return Some(if g.dropped_features == 0 {
            "no feature was found to track (are the frames blank: all black or all white?)".into()
        } else {
            format!(
                "none of the {} features found was tracked through all {} frames",
                g.dropped_features, g.frames
            )
        });
    }
    if js.bodies.bodies.is_empty() {
        return Some(format!(
            "no rigid body: the {} features tracked through the sequence share no constant distances",
            g.features.len()
        ));
    }
    if js.bodies.bodies.len() == 1 {
        return Some(
            "nothing moved relative to anything else: the whole scene is one rigid body".into(),
        );
    }
    if js.pairs.iter().all(|p| p.relation == Relation::Unobserved) {
        return Some(
            "no body moved relative to another beyond the tracking noise, or the bodies that did \
             hold too few features to tell"
                .into(),
        );
    }
    None
}

/// The axis line of a model joint (its `axis` is already oriented parent → child).
fn axis_of(j: &ModelJoint) -> dh::Axis {
    let point = [j.position[0], j.position[1], 0.0];
    match (j.kind, j.axis) {
        (JointKind::Prismatic, Some(a)) => dh::Axis {
            point,
            dir: [a[0], a[1], 0.0],
        },
        _ => dh::Axis {
            point,
            dir: [0.0, 0.0, 1.0],
        },
    }
}

/// A model joint from a joint-stage joint, oriented parent → child.
#[allow(clippy::too_many_arguments)]
fn model_joint(
    js: &JointSet,
    kept: (usize, usize, usize),
    id: usize,
    parent: usize,
    child: usize,
    object: usize,
    in_tree: bool,
    bodies: &[articulate_cluster::Body],
) -> ModelJoint {
    let (src, a, _) = kept;
    let j = &js.joints[src];
    let flipped = parent != a;
    let (axis, lower, upper) = match (j.kind, flipped) {
        (JointKind::Revolute, true) => (None, -j.upper, -j.lower),
        // The child-relative-to-parent displacement is +s along −axis.
        (JointKind::Prismatic, true) => (j.axis.map(|v| [-v[0], -v[1]]), j.lower, j.upper),
        _ => (j.axis, j.lower, j.upper),
    };
    let (pid, cid) = (bodies[parent].id, bodies[child].id);
    ModelJoint {
        id: id as u32,
        kind: j.kind,
        bodies: [pid, cid],
        position: j.position,
        axis: if j.kind == JointKind::Revolute {
            None
        } else {
            axis
        },
        confidence: j.confidence,
        object: object as u32,
        parent: pid,
        child: cid,
        in_tree,
        range: j.range,
        lower,
        upper,
        residual_px: j.residual_px,
        support_features: j.support_features,
        source: src as u32,
    }
}

impl Model {
    /// The model as pretty-printed JSON.
    pub fn to_json_pretty(&self) -> String {
        // A model holds only strings, numbers, arrays and structs: serialising it cannot fail.
        serde_json::to_string_pretty(self).unwrap_or_else(|e| format!("{{\"error\":\"{e}\"}}"))
    }

    /// Read a model from JSON, checking format, version, references and numbers.
    pub fn from_json(text: &str) -> Result<Model, ModelError> {
        // Check the format and version before the shape, for a clearer message.
        let v: serde_json::Value =
            serde_json::from_str(text).map_err(|e| ModelError::Json(e.to_string()))?;
        match v.get("format").and_then(|f| f.as_str()) {
            Some(MODEL_FORMAT) => {}
            Some(other) => return Err(ModelError::Format(other.into())),
            None => return Err(ModelError::Format(String::new())),
        }
        let version = v.get("version").and_then(|x| x.as_u64()).unwrap_or(0);
        if version == 0 || version > MODEL_VERSION as u64 {
            return Err(ModelError::Version(version.min(u32::MAX as u64) as u32));
        }
        let m: Model = serde_json::from_value(v).map_err(|e| ModelError::Json(e.to_string()))?;
        m.validate()?;
        Ok(m)
    }

    /// Check references between bodies, joints and objects, and that every number is finite.
    pub fn validate(&self) -> Result<(), ModelError> {
        let bad = |m: String| Err(ModelError::Invalid(m));
        if self.format != MODEL_FORMAT {
            return Err(ModelError::Format(self.format.clone()));
        }
        if self.version == 0 || self.version > MODEL_VERSION {
            return Err(ModelError::Version(self.version));
        }
        let unique = |ids: Vec<u32>| {
            let mut s = ids.clone();
            s.sort_unstable();
            s.windows(2).all(|w| w[0] != w[1])
        };
        let body_ids: Vec<u32> = self.bodies.iter().map(|b| b.id).collect();
        let joint_ids: Vec<u32> = self.joints.iter().map(|j| j.id).collect();
        let object_ids: Vec<u32> = self.objects.iter().map(|o| o.id).collect();
        if !unique(body_ids.clone()) || !unique(joint_ids.clone()) || !unique(object_ids.clone()) {
            return bad("duplicate body, joint or object id".into());
        }
        let finite = |v: &[f64]| v.iter().all(|x| x.is_finite());
        for b in &self.bodies {
            if !object_ids.contains(&b.object) {
                return bad(format!(
                    "body {} names object {} which does not exist",
                    b.id, b.object
                ));
            }
            if !b.points.iter().all(|p| finite(p)) || !finite(&b.centroid) {
                return bad(format!("body {} has a non-finite coordinate", b.id));
            }
        }
        for j in &self.joints {
            for b in j.bodies {
                if !body_ids.contains(&b) {
                    return bad(format!(
                        "joint {} names body {b} which does not exist",
                        j.id
                    ));
                }
            }
            if j.bodies[0] == j.bodies[1] {
                return bad(format!(
                    "joint {} joins body {} to itself",
                    j.id, j.bodies[0]
                ));
            }
            let mut nums = vec![
                j.position[0],
                j.position[1],
                j.confidence,
                j.range,
                j.lower,
                j.upper,
                j.residual_px,
            ];
            if let Some(a) = j.axis {
                nums.extend(a);
            }
            if !finite(&nums) {
                return bad(format!("joint {} has a non-finite number", j.id));
            }
            if !(0.0..=1.0).contains(&j.confidence) {
                return bad(format!(
                    "joint {} has confidence {} outside [0, 1]",
                    j.id, j.confidence
                ));
            }
            if j.kind == JointKind::Prismatic {
                match j.axis {
                    Some(a) if (a[0] * a[0] + a[1] * a[1]).sqrt() > 1e-9 => {}
                    _ => return bad(format!("prismatic joint {} has no axis", j.id)),
                }
            }
        }
        for o in &self.objects {
            for b in &o.bodies {
                if !body_ids.contains(b) {
                    return bad(format!(
                        "object {} names body {b} which does not exist",
                        o.id
                    ));
                }
            }
            if let Some(r) = o.root {
                if !o.bodies.contains(&r) {
                    return bad(format!("object {} has root {r} outside its bodies", o.id));
                }
            }
            for jj in o.joints.iter().chain(&o.loop_joints) {
                if !joint_ids.contains(jj) {
                    return bad(format!(
                        "object {} names joint {jj} which does not exist",
                        o.id
                    ));
                }
            }
            let rows = o.dh.iter().chain(o.chains.iter().flat_map(|c| c.dh.iter()));
            for r in rows {
                if !joint_ids.contains(&r.joint) {
                    return bad(format!(
                        "object {} has a DH row for joint {} which does not exist",
                        o.id, r.joint
                    ));
                }
                if !finite(&[r.theta, r.d, r.a, r.alpha, r.lower, r.upper]) {
                    return bad(format!("object {} has a non-finite DH value", o.id));
                }
            }
            for c in &o.chains {
                if c.joints.iter().any(|j| !joint_ids.contains(j))
                    || c.bodies.iter().any(|b| !body_ids.contains(b))
                {
                    return bad(format!(
                        "object {} has a chain naming a missing joint or body",
                        o.id
                    ));
                }
                let frames_ok = std::iter::once(&c.base)
                    .chain(&c.frames)
                    .all(|f| finite(&f.origin) && finite(&f.x_axis) && finite(&f.z_axis));
                if !frames_ok {
                    return bad(format!("object {} has a non-finite chain base", o.id));
                }
            }
        }
        if let Some(b) = self.background {
            if !body_ids.contains(&b) {
                return bad(format!("background body {b} does not exist"));
            }
        }
        for r in &self.relations {
            if r.bodies.iter().any(|b| !body_ids.contains(b)) {
                return bad(format!("relation names bodies {:?}", r.bodies));
            }
            if !finite(&[r.confidence, r.relative_motion_px, r.bic_margin]) {
                return bad("relation has a non-finite number".into());
            }
        }
        if !self.noise_px.is_finite() {
            return bad("noise_px is not finite".into());
        }
        Ok(())
    }

    /// The body with this id.
    pub fn body(&self, id: u32) -> Option<&ModelBody> {
        self.bodies.iter().find(|b| b.id == id)
    }
    /// The joint with this id.
    pub fn joint(&self, id: u32) -> Option<&ModelJoint> {
        self.joints.iter().find(|j| j.id == id)
    }
}
