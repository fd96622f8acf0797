//! The URDF we write, read back by a URDF library (`urdf-rs`, what Rust robot software uses), says
//! what the model says, and its forward kinematics reproduce what the camera saw.
//!
//! For simulated pushes of the paper's objects (fixed seeds), the learned model is exported with
//! [`articulate_model::to_urdf`] and parsed by `urdf_rs::read_from_string`. Then:
//! - every model joint in the spanning tree is a URDF joint of the same type between the same two
//!   links, and every loop-closing one is absent; each object's root hangs from `world` by a
//!   `fixed` joint (the background) or a `floating` one (a loose object);
//! - composing the parsed origins from `world` puts each joint where the model says its pivot or
//!   axis point is, the prismatic axes are the model's, the limits its observed range;
//! - forward kinematics: with each root's pose and each joint's value taken from the observed
//!   feature motion (root: its body's rigid motion; revolute: the child's rotation relative to the
//!   parent; prismatic: the child's displacement along the parsed axis), the URDF chain carries
//!   every body's frame-0 features to where they were seen in every frame. A wrong origin (a
//!   pivot off by a few pixels) breaks this once the joint turns.

use std::collections::BTreeMap;

use articulate::pipeline::{self, PipelineOutput, PipelineParams};
use articulate_joints::JointKind;
use articulate_model::Model;
use articulate_sim::{Scene, SceneSpec};
use articulate_track::GrayImage;
use urdf_rs::JointType;

/// Metres per pixel of the export (what `articulate run` uses).
const SCALE: f64 = 0.001;

fn learn(object: &str, seed: u64) -> PipelineOutput {
    let spec = SceneSpec::paper(object).unwrap();
    let mut scene = Scene::new(&spec, seed).unwrap();
    let frames = scene.explore().unwrap();
    pipeline::run(
        || Ok(frames.iter().map(|f| Ok(GrayImage::from_rgb8(f)))),
        "sim",
        spec.width,
        spec.height,
        &PipelineParams::default(),
        None,
    )
    .unwrap()
}

/// A planar rigid transform: rotation `theta` then translation `t` (pixels).
#[derive(Clone, Copy, Debug)]
struct Pose {
    theta: f64,
    t: [f64; 2],
}

impl Pose {
    const IDENTITY: Pose = Pose {
        theta: 0.0,
        t: [0.0, 0.0],
    };
    fn apply(&self, p: [f64; 2]) -> [f64; 2] {
        let (s, c) = self.theta.sin_cos();
        [
            c * p[0] - s * p[1] + self.t[0],
            s * p[0] + c * p[1] + self.t[1],
        ]
    }
    fn then(&self, inner: &Pose) -> Pose {
        // self ∘ inner
        Pose {
            theta: self.theta + inner.theta,
            t: self.apply(inner.t),
        }
    }
    fn inverse(&self) -> Pose {
        let (s, c) = self.theta.sin_cos();
        let t = [
            -(c * self.t[0] + s * self.t[1]),
            -(-s * self.t[0] + c * self.t[1]),
        ];
        Pose {
            theta: -self.theta,
            t,
        }
    }
}

fn rigid_fit(src: &[[f64; 2]], dst: &[[f64; 2]]) -> Pose {
    let r = articulate_plan::rigid_fit(src, dst).unwrap();
    Pose {
        theta: r.theta,
        t: r.t,
    }
}

/// Per model body, its features' positions in every frame (pixels).
fn body_tracks(out: &PipelineOutput, model: &Model) -> BTreeMap<u32, Vec<Vec<[f64; 2]>>> {
    let by_id: BTreeMap<u32, &Vec<[f32; 2]>> = out
        .joints
        .bodies
        .graph
        .features
        .iter()
        .map(|f| (f.id, &f.positions))
        .collect();
    model
        .bodies
        .iter()
        .map(|b| {
            let tracks = b
                .feature_ids
                .iter()
                .map(|id| {
                    by_id[id]
                        .iter()
                        .map(|p| [p[0] as f64, p[1] as f64])
                        .collect()
                })
                .collect();
            (b.id, tracks)
        })
        .collect()
}

fn link_body(name: &str) -> u32 {
    name.strip_prefix("body_")
        .and_then(|s| s.parse().ok())
        .unwrap_or_else(|| panic!("link {name:?} is not a body link"))
}

/// The URDF joint whose child is `body`'s link.
fn joint_to(robot: &urdf_rs::Robot, body: u32) -> &urdf_rs::Joint {
    robot
        .joints
        .iter()
        .find(|u| link_body(&u.child.link) == body)
        .expect("every body hangs from a joint")
}

fn check(object: &str, seed: u64) {
    let out = learn(object, seed);
    let model = &out.model;
    assert!(
        model.joints.iter().any(|j| j.in_tree),
        "{object} seed {seed}: no joint learned"
    );
    let text = articulate_model::to_urdf(model, SCALE, "articulate");
    let robot = urdf_rs::read_from_string(&text)
        .unwrap_or_else(|e| panic!("{object} seed {seed}: urdf-rs rejects our URDF: {e}\n{text}"));

    // Links: world and one per body.
    assert_eq!(robot.links.len(), model.bodies.len() + 1);
    assert!(robot.links.iter().any(|l| l.name == "world"));

    // Joints: one per tree joint, one per object root.
    let tree: Vec<_> = model.joints.iter().filter(|j| j.in_tree).collect();
    assert_eq!(robot.joints.len(), tree.len() + model.objects.len());
    for obj in &model.objects {
        let root = obj.root.unwrap_or(obj.bodies[0]);
        let base = robot
            .joints
            .iter()
            .find(|j| j.child.link == format!("body_{root}"))
            .expect("root joint");
        assert_eq!(base.parent.link, "world");
        let want = if obj.background {
            JointType::Fixed
        } else {
            JointType::Floating
        };
        assert_eq!(base.joint_type, want, "object {} root joint", obj.id);
    }
    for j in &tree {
        let u = robot
            .joints
            .iter()
            .find(|u| u.name == format!("joint_{}", j.id))
            .unwrap_or_else(|| panic!("joint_{} missing from the URDF", j.id));
        let want = match j.kind {
            JointKind::Revolute => JointType::Revolute,
            JointKind::Prismatic => JointType::Prismatic,
        };
        assert_eq!(u.joint_type, want, "joint {}", j.id);
        assert_eq!(link_body(&u.parent.link), j.parent);
        assert_eq!(link_body(&u.child.link), j.child);
    }

    // Frame-0 link frames in the image, from the parsed origins alone (every rpy is 0: frames are
    // axis-aligned with the image at frame 0, so a frame is its origin).
    fn frame0(robot: &urdf_rs::Robot, body: u32, depth: usize) -> [f64; 2] {
        assert!(depth < 64, "the URDF tree has a cycle");
        let u = joint_to(robot, body);
        assert_eq!(*u.origin.rpy, [0.0, 0.0, 0.0]);
        let o = [u.origin.xyz[0] / SCALE, u.origin.xyz[1] / SCALE];
        if u.parent.link == "world" {
            o
        } else {
            let p = frame0(robot, link_body(&u.parent.link), depth + 1);
            [p[0] + o[0], p[1] + o[1]]
        }
    }
    for j in &tree {
        let f = frame0(&robot, j.child, 0);
        let d = (f[0] - j.position[0]).hypot(f[1] - j.position[1]);
        assert!(
            d < 1e-3,
            "joint {}: the URDF puts it at {f:?}, the model at {:?}",
            j.id,
            j.position
        );
        let u = joint_to(&robot, j.child);
        let axis = *u.axis.xyz;
        match j.kind {
            JointKind::Revolute => {
                assert_eq!(axis, [0.0, 0.0, 1.0]);
                assert!((u.limit.lower - j.lower).abs() < 1e-5);
                assert!((u.limit.upper - j.upper).abs() < 1e-5);
            }
            JointKind::Prismatic => {
                let a = j.axis.unwrap();
                assert!((axis[0] - a[0]).abs() < 1e-5 && (axis[1] - a[1]).abs() < 1e-5);
                assert!(axis[2] == 0.0);
                assert!((u.limit.lower - j.lower * SCALE).abs() < 1e-6);
                assert!((u.limit.upper - j.upper * SCALE).abs() < 1e-6);
            }
        }
    }

    // Forward kinematics against the observation.
    let tracks = body_tracks(&out, model);
    let frames = out.joints.bodies.graph.frames as usize;
    let at =
        |body: u32, k: usize| -> Vec<[f64; 2]> { tracks[&body].iter().map(|t| t[k]).collect() };
    // Observed motion of a body from frame 0 to frame k.
    let motion = |body: u32, k: usize| rigid_fit(&at(body, 0), &at(body, k));
    // Per body: sum of squared misses, count, worst miss.
    let mut miss: BTreeMap<u32, (f64, usize, f64)> = BTreeMap::new();
    for k in (0..frames).step_by(3).chain([frames - 1]) {
        // World pose of every link frame at frame k, root first.
        fn link_pose(
            robot: &urdf_rs::Robot,
            body: u32,
            k: usize,
            joint_value: &dyn Fn(&urdf_rs::Joint, u32, usize) -> Pose,
            depth: usize,
        ) -> Pose {
            assert!(depth < 64);
            let u = joint_to(robot, body);
            let origin = Pose {
                theta: 0.0,
                t: [u.origin.xyz[0] / SCALE, u.origin.xyz[1] / SCALE],
            };
            let parent = if u.parent.link == "world" {
                Pose::IDENTITY
            } else {
                link_pose(robot, link_body(&u.parent.link), k, joint_value, depth + 1)
            };
            parent.then(&origin).then(&joint_value(u, body, k))
        }
        // The joint values the camera saw. Root: the floating joint's pose is the root body's
        // motion, expressed at its frame (motion ∘ origin = origin ∘ value).
        let value = |u: &urdf_rs::Joint, child: u32, k: usize| -> Pose {
            let origin = Pose {
                theta: 0.0,
                t: [u.origin.xyz[0] / SCALE, u.origin.xyz[1] / SCALE],
            };
            match &u.joint_type {
                JointType::Fixed => Pose::IDENTITY,
                JointType::Floating => origin.inverse().then(&motion(child, k)).then(&origin),
                JointType::Revolute => {
                    let parent = link_body(&u.parent.link);
                    let rel = motion(parent, k).inverse().then(&motion(child, k));
                    Pose {
                        theta: rel.theta,
                        t: [0.0, 0.0],
                    }
                }
                JointType::Prismatic => {
                    let parent = link_body(&u.parent.link);
                    let rel = motion(parent, k).inverse().then(&motion(child, k));
                    // The child's frame origin moved by rel; its displacement along the axis.
                    let f = frame0(&robot, child, 0);
                    let moved = rel.apply(f);
                    let a = [u.axis.xyz[0], u.axis.xyz[1]];
                    let q = (moved[0] - f[0]) * a[0] + (moved[1] - f[1]) * a[1];
                    Pose {
                        theta: 0.0,
                        t: [q * a[0], q * a[1]],
                    }
                }
                other => panic!("unexpected joint type {other:?}"),
            }
        };
        for b in &model.bodies {
            let pose_k = link_pose(&robot, b.id, k, &value, 0);
            let pose_0 = link_pose(&robot, b.id, 0, &value, 0);
            let carry = pose_k.then(&pose_0.inverse());
            let m = miss.entry(b.id).or_insert((0.0, 0, 0.0));
            for (p0, pk) in at(b.id, 0).iter().zip(at(b.id, k)) {
                let q = carry.apply(*p0);
                let e = (q[0] - pk[0]).hypot(q[1] - pk[1]);
                m.0 += e * e;
                m.1 += 1;
                m.2 = m.2.max(e);
            }
        }
    }
    // Bodies are rigid within the graph tolerance (about 1 px) and a joint model fits the
    // relative motion to its residual, so every body's features are carried to within a pixel on
    // average; a pivot 5 px off misses the child's features by 1.5-3 px once the joint has turned.
    for (body, (sum2, count, worst)) in miss {
        let rms = (sum2 / count as f64).sqrt();
        if std::env::var_os("URDF_TEST_VERBOSE").is_some() {
            eprintln!("{object} seed {seed} body {body}: {rms:.2} px RMS, {worst:.2} px worst");
        }
        assert!(
            rms < 0.8,
            "{object} seed {seed}: URDF forward kinematics miss body {body}'s features by \
             {rms:.2} px RMS ({worst:.2} px at worst)"
        );
    }
}

#[test]
fn scissors_urdf_round_trips_and_reproduces_the_motion() {
    check("scissors", 1);
}

#[test]
fn stapler_urdf_round_trips_and_reproduces_the_motion() {
    check("stapler", 0);
}

#[test]
fn toy_chain_urdf_round_trips_and_reproduces_the_motion() {
    // Seed 1: the toy's four links and three joints (a prismatic and two revolute) are learned.
    check("toy", 1);
}
