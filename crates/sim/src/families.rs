//! Scene families harder than the paper's experiments (issue 5), sized like the paper's objects
//! for a 640×480 overhead view (about 1–1.5 px per mm).
//!
//! Three new mechanisms, each on the white poster board like the paper's tools:
//!
//! * `folding-rule`: a **three-link revolute serial chain**, three segments of a yellow plastic
//!   folding rule (140 px between hinges, 28 px wide) joined by brass rivets; the hinges fold in
//!   a zig-zag, one each way.
//! * `pocket-knife`: a **branching mechanism**, a red handle (150 × 36 px) with a blade hinged at
//!   one end and a saw hinged at the other; both fold toward the handle.
//! * `caliper`: a **prismatic-only slider**, a steel vernier caliper (beam 260 px) whose jaw slides
//!   along the beam.
//!
//! And five scenes of the paper's objects under a harder condition:
//!
//! * `scissors-and-pliers`: **two articulated objects** in one scene, each pushed by its own
//!   manipulator.
//! * `two-pushes`: the scissors and the pliers pushed **twice**, the first push sliding both
//!   bases without turning them ([`crate::MotionParams::straight_first_push`]): after the first
//!   push each object moves against the table as if on a prismatic joint, and only the second
//!   push, which turns them, shows there is none. Cut at the second push
//!   ([`crate::push_starts`]), the frames are two recordings of one scene.
//! * `toy-three-pushes`: the paper's wooden toy scene pushed **three times** in a fixed
//!   sequence (each push moving the base and every joint again), 120 frames: how many pushes the
//!   right model takes when the recordings are combined.
//! * `scissors-moving-camera`: the scissors filmed by a **slowly moving camera**
//!   ([`crate::Nuisances::camera_motion`], default magnitudes).
//! * `toy-on-poster`: the wooden toy on the **white poster board** instead of the wood table.
//! * `pliers-harsh-light`: the pliers under a low lamp: **stronger shadows** (longer and darker
//!   drop shadows, a darker manipulator shadow) and **more, larger and brighter highlights**.
//! * `stapler-reach-over`: the stapler pushed by a manipulator that **reaches across it**
//!   ([`crate::MotionParams::reach_across`]), its arm hiding a band of the base while it comes
//!   in, pushes and leaves.
//!
//! Every family but `two-pushes` and `toy-three-pushes` keeps the default exploration (one
//! push, 60 frames); every family keeps every other default nuisance; the paper's objects and
//! scenes are unchanged.

use std::f64::consts::PI;

use crate::geom::{circle, polygon, rect, Polygon, Pose2};
use crate::object::{JointKind, JointSpec, LinkSpec, Material, ObjectSpec};
use crate::paper::{paper_object, part, revolute, stadium, SCREW, STEEL};
use crate::spec::{Background, SceneSpec};

/// Names accepted by [`family_spec`].
pub const FAMILIES: [&str; 10] = [
    "folding-rule",
    "pocket-knife",
    "caliper",
    "scissors-and-pliers",
    "two-pushes",
    "toy-three-pushes",
    "scissors-moving-camera",
    "toy-on-poster",
    "pliers-harsh-light",
    "stapler-reach-over",
];

/// One line on what a family tests (see [`FAMILIES`]).
pub fn family_description(name: &str) -> Option<&'static str> {
    Some(match name {
        "folding-rule" => "three-link revolute serial chain (folding rule)",
        "pocket-knife" => "branching: a handle with a blade and a saw hinged at its ends",
        "caliper" => "prismatic only: a vernier caliper's sliding jaw",
        "scissors-and-pliers" => "two articulated objects, two manipulators",
        "two-pushes" => "scissors and pliers pushed twice, first without turning (two recordings)",
        "toy-three-pushes" => "the wooden toy pushed three times (a fixed push sequence)",
        "scissors-moving-camera" => "scissors, slowly moving camera",
        "toy-on-poster" => "the wooden toy on the white poster board",
        "pliers-harsh-light" => "pliers, stronger shadows and highlights",
        "stapler-reach-over" => "stapler, the manipulator's arm over the base",
        _ => return None,
    })
}

/// The scene of a family by name (see [`FAMILIES`]).
pub fn family_spec(name: &str) -> Option<SceneSpec> {
    let on_poster = |objects: Vec<ObjectSpec>| SceneSpec {
        background: Background::PosterBoard,
        ..SceneSpec::new(objects)
    };
    Some(match name {
        "folding-rule" => on_poster(vec![folding_rule()]),
        "pocket-knife" => on_poster(vec![pocket_knife()]),
        "caliper" => on_poster(vec![caliper()]),
        "scissors-and-pliers" => {
            on_poster(vec![paper_object("scissors")?, paper_object("pliers")?])
        }
        "two-pushes" => {
            let mut spec = on_poster(vec![paper_object("scissors")?, paper_object("pliers")?]);
            spec.motion.pushes = 2;
            spec.motion.straight_first_push = true;
            // Two pushes: 1.5 times the frames of one, so that each push keeps enough of them.
            spec.frames = crate::DEFAULT_FRAMES * 3 / 2;
            spec
        }
        "toy-three-pushes" => {
            let mut spec = SceneSpec::paper("toy")?;
            spec.motion.pushes = 3;
            // Twice the frames of one push, so that each of the three keeps enough of them.
            spec.frames = crate::DEFAULT_FRAMES * 2;
            spec
        }
        "scissors-moving-camera" => {
            let mut spec = SceneSpec::paper("scissors")?;
            spec.nuisances.camera_motion = true;
            spec
        }
        "toy-on-poster" => SceneSpec {
            background: Background::PosterBoard,
            ..SceneSpec::paper("toy")?
        },
        "pliers-harsh-light" => {
            let mut spec = SceneSpec::paper("pliers")?;
            let r = &mut spec.render;
            // Low lamp to one side: drop shadows about twice as long and nearly twice as dark,
            // with a wider penumbra (defaults 1.5–2.2 px, 0.3, 1.6 px).
            r.object_shadow_offset_px = [3.5, 5.0];
            r.object_shadow_strength = 0.55;
            r.object_shadow_softness_px = 2.2;
            // Glossy surroundings: 4–6 glare spots instead of 2–3, larger and brighter.
            r.highlight_count = [4, 6];
            r.highlight_peak = [150.0, 230.0];
            r.highlight_sigma_px = [12.0, 30.0];
            // The arm's shadow: darker and farther from the arm (defaults 0.42, 9–13 px).
            spec.manipulator.shadow_strength = 0.65;
            spec.manipulator.shadow_offset_px = [14.0, 20.0];
            spec
        }
        "stapler-reach-over" => {
            let mut spec = SceneSpec::paper("stapler")?;
            spec.motion.reach_across = true;
            // A robot reaching over an object keeps its arm close to the straight line over
            // it (the default jitter, 0.6 rad, would often swing the arm off the base).
            spec.motion.arm_angle_jitter_rad = 0.2;
            spec
        }
        _ => return None,
    })
}

/// Folding rule: three segments of 140 px between hinges, 28 px wide, rounded at the hinges
/// (where neighbouring segments overlap), yellow plastic with black printed graduations; each
/// hinge is a brass rivet carried by the upper (child) segment. Joint value 0 is straight; the
/// first hinge folds one way and the second the other (a zig-zag), each up to 2 rad, which
/// keeps the first and third segments clear of each other.
pub fn folding_rule() -> ObjectSpec {
    let (len, hw) = (140.0, 14.0);
    let yellow = [228.0, 186.0, 38.0];
    let paint = Material::Plastic {
        color: yellow,
        speckles: 0.7,
        embossed: None,
    };
    let print = Material::Label {
        background: yellow,
        ink: [30.0, 28.0, 26.0],
    };
    let segment = |hinge: bool| {
        let mut parts = vec![
            part(vec![stadium(0.0, len, hw)], paint.clone()),
            part(
                vec![rect(18.0, -hw + 3.0, len - 18.0, hw - 3.0)],
                print.clone(),
            ),
        ];
        if hinge {
            parts.push(part(
                vec![circle([0.0, 0.0], 5.0, 20)],
                Material::Screw {
                    color: [196.0, 162.0, 88.0],
                },
            ));
        }
        parts
    };
    let thick = 1.3;
    ObjectSpec {
        name: "folding-rule".into(),
        links: vec![
            LinkSpec::new("segment_1", 0, segment(false)).with_thickness(thick),
            LinkSpec::new("segment_2", 1, segment(true)).with_thickness(thick),
            LinkSpec::new("segment_3", 2, segment(true)).with_thickness(thick),
        ],
        joints: vec![
            revolute("hinge_1", 0, 1, Pose2::new(len, 0.0, 0.0), [-2.0, 0.0]),
            revolute("hinge_2", 1, 2, Pose2::new(len, 0.0, 0.0), [0.0, 2.0]),
        ],
        texture_seed: 0xF01D_1A00,
    }
}

/// Saw blade along +x from its pivot: spine at y = -9, teeth (5 px pitch, 3 px high) along y = +9.
fn saw_blade() -> Polygon {
    let mut pts = vec![
        (-9.0, 0.0),
        (-6.0, -7.0),
        (0.0, -9.0),
        (84.0, -9.0),
        (92.0, -4.0),
    ];
    pts.push((90.0, 6.0));
    let mut x = 86.0;
    while x > 8.0 {
        pts.push((x, 9.0));
        pts.push((x - 2.5, 12.0));
        x -= 5.0;
    }
    pts.push((x, 9.0));
    pts.push((0.0, 9.0));
    pts.push((-7.0, 6.0));
    polygon(&pts)
}

/// Pocket knife, about 150 px closed: a red plastic handle with an embossed logo and a steel
/// rivet at each end; a blade (107 px, etched) hinged at one end and a saw (92 px) at the other,
/// both lying under the handle's scales near their pivots. Value 0 is open (straight out); each
/// folds toward the handle up to 2 rad.
pub fn pocket_knife() -> ObjectSpec {
    let pin = 57.0;
    let handle = vec![
        part(
            vec![stadium(-pin, pin, 18.0)],
            Material::Plastic {
                color: [194.0, 30.0, 36.0],
                speckles: 0.6,
                embossed: Some([-22.0, -7.0, 22.0, 7.0]),
            },
        ),
        part(
            vec![circle([pin, 0.0], 4.5, 18)],
            Material::Screw { color: SCREW },
        ),
        part(
            vec![circle([-pin, 0.0], 4.5, 18)],
            Material::Screw { color: SCREW },
        ),
    ];
    let blade = vec![part(
        vec![polygon(&[
            (-9.0, -4.0),
            (-6.0, -10.0),
            (6.0, -11.0),
            (62.0, -11.0),
            (88.0, -8.0),
            (104.0, -3.0),
            (107.0, 0.0),
            (96.0, 5.0),
            (70.0, 10.0),
            (30.0, 12.0),
            (0.0, 12.0),
            (-8.0, 8.0),
        ])],
        Material::Metal {
            color: STEEL,
            scratches: 0.7,
            spots: 0.5,
            etched: Some([22.0, -8.0, 60.0, 0.0]),
        },
    )];
    let saw = vec![part(
        vec![saw_blade()],
        Material::Metal {
            color: [164.0, 166.0, 171.0],
            scratches: 0.6,
            spots: 0.6,
            etched: None,
        },
    )];
    ObjectSpec {
        name: "pocket-knife".into(),
        links: vec![
            LinkSpec::new("handle", 2, handle).with_thickness(1.5),
            LinkSpec::new("blade", 0, blade),
            LinkSpec::new("saw", 1, saw),
        ],
        joints: vec![
            revolute("blade_pin", 0, 1, Pose2::new(pin, 0.0, 0.0), [0.0, 2.0]),
            revolute("saw_pin", 0, 2, Pose2::new(-pin, 0.0, PI), [0.0, 2.0]),
        ],
        texture_seed: 0x4B01_FE00,
    }
}

/// Vernier caliper, about 260 × 100 px: a stainless beam with an etched scale and the fixed
/// jaws, and a slider (the moving jaws, an etched vernier plate, a thumb wheel and a locking
/// screw) that slides along the beam. Joint value 0 closes the jaws; the slider travels 150 px.
pub fn caliper() -> ObjectSpec {
    let stainless = |etched: Option<[f64; 4]>| Material::Metal {
        color: [190.0, 192.0, 197.0],
        scratches: 0.6,
        spots: 0.45,
        etched,
    };
    let beam_metal = stainless(Some([6.0, -9.0, 232.0, -2.0]));
    let beam = vec![
        part(vec![rect(-24.0, -11.0, 236.0, 11.0)], beam_metal.clone()),
        // Outside jaw (down), inside jaw (up); the measuring faces at x = 0.
        part(
            vec![polygon(&[
                (-24.0, 10.0),
                (0.0, 10.0),
                (0.0, 64.0),
                (-6.0, 58.0),
                (-24.0, 24.0),
            ])],
            beam_metal.clone(),
        ),
        part(
            vec![polygon(&[
                (-12.0, -10.0),
                (0.0, -10.0),
                (0.0, -34.0),
                (-5.0, -30.0),
                (-12.0, -18.0),
            ])],
            beam_metal,
        ),
    ];
    let slider_metal = stainless(Some([8.0, 4.0, 62.0, 13.0]));
    let slider = vec![
        part(vec![rect(0.0, -16.0, 78.0, 15.0)], slider_metal.clone()),
        part(
            vec![polygon(&[
                (0.0, 14.0),
                (24.0, 14.0),
                (24.0, 22.0),
                (6.0, 58.0),
                (0.0, 64.0),
            ])],
            slider_metal.clone(),
        ),
        part(
            vec![polygon(&[
                (0.0, -15.0),
                (12.0, -15.0),
                (12.0, -20.0),
                (5.0, -30.0),
                (0.0, -34.0),
            ])],
            slider_metal,
        ),
        // Knurled thumb wheel under the slider, locking screw on top.
        part(
            vec![circle([64.0, 21.0], 6.5, 24)],
            Material::Screw {
                color: [128.0, 128.0, 133.0],
            },
        ),
        part(
            vec![circle([42.0, -19.0], 4.5, 18)],
            Material::Screw { color: SCREW },
        ),
    ];
    ObjectSpec {
        name: "caliper".into(),
        links: vec![
            LinkSpec::new("beam", 0, beam),
            LinkSpec::new("slider", 1, slider).with_thickness(1.6),
        ],
        joints: vec![JointSpec {
            name: "slide".into(),
            kind: JointKind::Prismatic,
            parent: 0,
            child: 1,
            parent_from_joint: Pose2::IDENTITY,
            limits: [0.0, 150.0],
        }],
        texture_seed: 0xCA11_9E85,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{Nuisances, Scene, DEFAULT_FRAMES};

    /// Links and joints of every object of a family.
    fn family_shapes(name: &str) -> Vec<(usize, usize)> {
        family_spec(name)
            .map(|s| {
                s.objects
                    .iter()
                    .map(|o| (o.links.len(), o.joints.len()))
                    .collect()
            })
            .unwrap_or_default()
    }

    #[test]
    fn every_family_is_valid_and_named() {
        for name in FAMILIES {
            let spec = family_spec(name).unwrap();
            spec.validate().unwrap();
            assert!(family_description(name).is_some());
            assert!(
                crate::paper_object(name).is_none(),
                "{name} shadows a paper object"
            );
            let frames = match name {
                "two-pushes" => DEFAULT_FRAMES * 3 / 2,
                "toy-three-pushes" => DEFAULT_FRAMES * 2,
                _ => DEFAULT_FRAMES,
            };
            assert_eq!(spec.frames, frames, "{name}");
        }
        assert!(family_spec("hammer").is_none());
        assert!(family_description("hammer").is_none());
        assert_eq!(family_shapes("folding-rule"), vec![(3, 2)]);
        assert_eq!(family_shapes("pocket-knife"), vec![(3, 2)]);
        assert_eq!(family_shapes("caliper"), vec![(2, 1)]);
        assert_eq!(family_shapes("scissors-and-pliers"), vec![(2, 1), (2, 1)]);
        assert_eq!(family_shapes("two-pushes"), vec![(2, 1), (2, 1)]);
        assert_eq!(family_shapes("toy-on-poster"), vec![(4, 3)]);
        assert_eq!(family_shapes("toy-three-pushes"), vec![(4, 3)]);
        for v in [
            "scissors-moving-camera",
            "pliers-harsh-light",
            "stapler-reach-over",
        ] {
            assert_eq!(family_shapes(v), vec![(2, 1)]);
        }
    }

    #[test]
    fn mechanisms_have_the_stated_structure() {
        // The chain: 0 -> 1 -> 2, both revolute; the branch: 0 -> 1 and 0 -> 2.
        let rule = folding_rule();
        let pairs = |o: &ObjectSpec| -> Vec<(usize, usize, JointKind)> {
            o.joints
                .iter()
                .map(|j| (j.parent, j.child, j.kind))
                .collect()
        };
        assert_eq!(
            pairs(&rule),
            vec![(0, 1, JointKind::Revolute), (1, 2, JointKind::Revolute)]
        );
        assert_eq!(rule.depth(2), 2);
        let knife = pocket_knife();
        assert_eq!(
            pairs(&knife),
            vec![(0, 1, JointKind::Revolute), (0, 2, JointKind::Revolute)]
        );
        assert_eq!((knife.depth(1), knife.depth(2)), (1, 1));
        let cal = caliper();
        assert_eq!(pairs(&cal), vec![(0, 1, JointKind::Prismatic)]);
    }

    /// Extent along the object's x axis at the zero configuration.
    fn extent(o: &ObjectSpec) -> [f64; 2] {
        let poses = o.link_poses(&Pose2::IDENTITY, &vec![0.0; o.joints.len()]);
        let mut b = [
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::INFINITY,
            f64::NEG_INFINITY,
        ];
        for (l, p) in o.links.iter().zip(&poses) {
            for v in l.vertices() {
                let q = p.apply(v);
                b = [
                    b[0].min(q[0]),
                    b[1].max(q[0]),
                    b[2].min(q[1]),
                    b[3].max(q[1]),
                ];
            }
        }
        [b[1] - b[0], b[3] - b[2]]
    }

    #[test]
    fn sizes_are_plausible() {
        let rule = extent(&folding_rule());
        assert!(
            (440.0..460.0).contains(&rule[0]) && (27.0..30.0).contains(&rule[1]),
            "{rule:?}"
        );
        let knife = extent(&pocket_knife());
        assert!(
            (300.0..330.0).contains(&knife[0]) && (36.0..40.0).contains(&knife[1]),
            "{knife:?}"
        );
        let cal = extent(&caliper());
        assert!(
            (255.0..265.0).contains(&cal[0]) && (95.0..105.0).contains(&cal[1]),
            "{cal:?}"
        );
    }

    /// Whether link `a`'s and link `b`'s outlines overlap at these poses (sampled on a 2-px grid).
    fn links_overlap(o: &ObjectSpec, q: &[f64], a: usize, b: usize) -> bool {
        let poses = o.link_poses(&Pose2::IDENTITY, q);
        let bb = o.links[a].bounds();
        let mut y = bb[1];
        while y <= bb[3] {
            let mut x = bb[0];
            while x <= bb[2] {
                if o.links[a].contains([x, y]) {
                    let w = poses[a].apply([x, y]);
                    if o.links[b].contains(poses[b].inverse().apply(w)) {
                        return true;
                    }
                }
                x += 2.0;
            }
            y += 2.0;
        }
        false
    }

    #[test]
    fn limits_keep_unjoined_links_apart() {
        // Over the corners of the joint range, the links that share no joint never overlap
        // (joined links do overlap, at their hinge).
        let rule = folding_rule();
        for q in [
            [-2.0, 0.0],
            [-2.0, 2.0],
            [0.0, 2.0],
            [0.0, 0.0],
            [-1.0, 1.0],
        ] {
            assert!(!links_overlap(&rule, &q, 0, 2), "folding rule at {q:?}");
            assert!(links_overlap(&rule, &q, 0, 1) && links_overlap(&rule, &q, 1, 2));
        }
        let knife = pocket_knife();
        for q in [[0.0, 0.0], [2.0, 2.0], [0.0, 2.0], [2.0, 0.0]] {
            assert!(!links_overlap(&knife, &q, 1, 2), "knife at {q:?}");
        }
        // The caliper's jaws close at 0 and the slider stays on the beam at full travel.
        let cal = caliper();
        for d in [0.0, 150.0] {
            let poses = cal.link_poses(&Pose2::IDENTITY, &[d]);
            let end = poses[1].apply([78.0, 0.0]);
            assert!(end[0] <= 236.0 && poses[1].origin()[0] == d);
        }
    }

    #[test]
    fn the_first_of_two_pushes_slides_the_bases_and_the_second_turns_them() {
        let spec = family_spec("two-pushes").unwrap();
        let starts = crate::push_starts(&spec);
        assert_eq!(starts.len(), 2);
        assert!(starts[0] > 0 && starts[1] > starts[0] + 20 && starts[1] < spec.frames - 20);
        for seed in 0..3 {
            let truth = Scene::new(&spec, seed).unwrap().explore_truth().unwrap();
            for o in &truth.objects {
                // The base is the link without a parent joint.
                let base = o
                    .links
                    .iter()
                    .map(|&l| &truth.links[l])
                    .find(|l| l.parent_joint.is_none())
                    .unwrap();
                let theta = |k: usize| base.poses[k].theta;
                let moved = |k: usize| {
                    let (a, b) = (base.poses[0], base.poses[k]);
                    (b.x - a.x).hypot(b.y - a.y)
                };
                // Up to the second push: moved, never turned.
                assert!(moved(starts[1]) > 20.0, "seed {seed}");
                for k in 0..starts[1] {
                    assert!((theta(k) - theta(0)).abs() < 1e-9, "seed {seed} frame {k}");
                }
                // The second push turns it by at least the smallest base turn.
                let min = spec.motion.base_rotation_rad[0] - 1e-9;
                assert!(
                    (theta(spec.frames - 1) - theta(0)).abs() >= min,
                    "seed {seed}"
                );
            }
        }
    }

    #[test]
    fn explorations_respect_limits_and_move_every_link() {
        for name in FAMILIES {
            let spec = family_spec(name).unwrap();
            for seed in 0..3 {
                let mut scene = Scene::new(&spec, seed).unwrap();
                let truth = scene.explore_truth().unwrap();
                let shapes = family_shapes(name);
                let links: usize = shapes.iter().map(|s| s.0).sum();
                let joints: usize = shapes.iter().map(|s| s.1).sum();
                assert_eq!((truth.links.len(), truth.joints.len()), (links, joints));
                assert_eq!(truth.objects.len(), shapes.len());
                assert_eq!(
                    truth.manipulators[truth.frame_count / 2].len(),
                    shapes.len()
                );
                for j in &truth.joints {
                    assert!(
                        j.values
                            .iter()
                            .all(|v| *v >= j.limits[0] - 1e-9 && *v <= j.limits[1] + 1e-9),
                        "{name} seed {seed}: joint {} leaves its limits",
                        j.name
                    );
                    let travel = j
                        .values
                        .iter()
                        .fold(0.0f64, |m, v| m.max((v - j.values[0]).abs()));
                    let min = match j.kind {
                        JointKind::Revolute => 20f64.to_radians() - 1e-9,
                        JointKind::Prismatic => 25.0 - 1e-9,
                    };
                    assert!(
                        travel >= min,
                        "{name} seed {seed}: {} moves {travel}",
                        j.name
                    );
                    // The truth is consistent with the kinematics: the child's pose is the
                    // parent's, composed with the joint frame and the joint's value.
                    let (parent, child) = (&truth.links[j.parent], &truth.links[j.child]);
                    let obj = &spec.objects[j.object];
                    let js = obj
                        .joints
                        .iter()
                        .find(|s| s.name == j.name)
                        .expect("joint spec");
                    for k in [0, truth.frame_count / 2, truth.frame_count - 1] {
                        let want = parent.poses[k]
                            .compose(&js.parent_from_joint)
                            .compose(&js.joint_from_child(j.values[k]));
                        let got = child.poses[k];
                        assert!(
                            (want.x - got.x).abs() < 1e-6
                                && (want.y - got.y).abs() < 1e-6
                                && (want.theta - got.theta).abs() < 1e-9,
                            "{name} seed {seed}: {} frame {k}",
                            j.name
                        );
                        let p = parent.poses[k].compose(&js.parent_from_joint).origin();
                        assert!((p[0] - j.positions[k][0]).abs() < 1e-6);
                        assert!((p[1] - j.positions[k][1]).abs() < 1e-6);
                    }
                }
                // In view throughout (the camera family may drift a few pixels).
                for l in &truth.links {
                    for k in (0..truth.frame_count).step_by(5) {
                        for v in l.parts.iter().flatten().flatten() {
                            let b = l.poses[k].apply(*v);
                            assert!(
                                b[0] >= -8.0 && b[1] >= -8.0 && b[0] <= 648.0 && b[1] <= 488.0,
                                "{name} seed {seed}: link {} leaves the view",
                                l.name
                            );
                        }
                    }
                }
            }
        }
    }

    #[test]
    fn two_objects_do_not_overlap() {
        let spec = family_spec("scissors-and-pliers").unwrap();
        for seed in 0..4 {
            let mut scene = Scene::new(&spec, seed).unwrap();
            let truth = scene.explore_truth().unwrap();
            let obj_of = |l: usize| truth.links[l].object;
            for k in [0, truth.frame_count - 1] {
                let mut seen = [false; 2];
                for y in (0..480).step_by(3) {
                    for x in (0..640).step_by(3) {
                        let (xf, yf) = (x as f64, y as f64);
                        // No pixel lies on links of both objects.
                        let on: Vec<usize> = truth
                            .links
                            .iter()
                            .filter(|l| l.contains_local(l.poses[k].inverse().apply([xf, yf])))
                            .map(|l| l.object)
                            .collect();
                        assert!(
                            on.iter().all(|&o| o == on[0]),
                            "seed {seed} frame {k}: objects overlap at ({x}, {y})"
                        );
                        if let Some(l) = truth.link_under(k, xf, yf) {
                            seen[obj_of(l)] = true;
                        }
                    }
                }
                assert!(seen[0] && seen[1], "seed {seed}: {seen:?}");
            }
        }
    }

    #[test]
    fn variants_differ_from_their_paper_scene_only_as_stated() {
        let paper = |n: &str| SceneSpec::paper(n).unwrap();
        let cam = family_spec("scissors-moving-camera").unwrap();
        assert!(cam.nuisances.camera_motion);
        assert_eq!(
            SceneSpec {
                nuisances: paper("scissors").nuisances,
                ..cam.clone()
            },
            paper("scissors")
        );
        let toy = family_spec("toy-on-poster").unwrap();
        assert_eq!(toy.background, Background::PosterBoard);
        assert_eq!(paper("toy").background, Background::WoodTable);
        assert_eq!(
            SceneSpec {
                background: Background::WoodTable,
                ..toy
            },
            paper("toy")
        );
        let reach = family_spec("stapler-reach-over").unwrap();
        assert!(reach.motion.reach_across && !paper("stapler").motion.reach_across);
        assert_eq!(
            SceneSpec {
                motion: paper("stapler").motion,
                ..reach
            },
            paper("stapler")
        );
        let harsh = family_spec("pliers-harsh-light").unwrap();
        let p = paper("pliers");
        assert!(harsh.render.object_shadow_strength > p.render.object_shadow_strength);
        assert!(harsh.render.highlight_count[0] > p.render.highlight_count[1]);
        assert!(harsh.manipulator.shadow_strength > p.manipulator.shadow_strength);
        assert_eq!(harsh.objects, p.objects);
        // The camera really moves, a few pixels, and frame 0 is the table's frame.
        let mut scene = Scene::new(&cam, 2).unwrap();
        let truth = scene.explore_truth().unwrap();
        assert_eq!(truth.background[0], Pose2::IDENTITY);
        let corner = truth
            .track_point(0, [20.0, 20.0], truth.frame_count - 1)
            .unwrap();
        let moved = (corner[0] - 20.0).hypot(corner[1] - 20.0);
        assert!(
            moved > 0.3 && moved < 12.0,
            "camera moved the corner {moved:.2} px"
        );
    }

    /// Fraction of a link's frame-`k` outline area covered by the manipulator.
    fn covered(truth: &crate::GroundTruth, link: usize, k: usize) -> f64 {
        let (mut on, mut hidden) = (0usize, 0usize);
        for y in (0..480).step_by(2) {
            for x in (0..640).step_by(2) {
                let (xf, yf) = (x as f64, y as f64);
                if truth.link_under(k, xf, yf) != Some(link) {
                    continue;
                }
                on += 1;
                if truth.body_at(k, xf, yf) == crate::Body::Manipulator {
                    hidden += 1;
                }
            }
        }
        hidden as f64 / on.max(1) as f64
    }

    #[test]
    fn reaching_across_hides_part_of_the_base_for_part_of_the_push() {
        let spec = family_spec("stapler-reach-over").unwrap();
        let side = SceneSpec::paper("stapler").unwrap();
        for seed in 0..4 {
            let truth = Scene::new(&spec, seed).unwrap().explore_truth().unwrap();
            let usual = Scene::new(&side, seed).unwrap().explore_truth().unwrap();
            // Same motion of the links as the paper scene (no random draw changes).
            assert_eq!(truth.links[1].poses, usual.links[1].poses);
            let n = truth.frame_count;
            let over: Vec<f64> = (0..n).map(|k| covered(&truth, 0, k)).collect();
            let beside: f64 = (0..n).map(|k| covered(&usual, 0, k)).fold(0.0, f64::max);
            let most = over.iter().cloned().fold(0.0, f64::max);
            assert_eq!(over[0], 0.0, "seed {seed}: the arm is in view at frame 0");
            assert!(
                most > 0.05 && most > 3.0 * beside,
                "seed {seed}: the arm hides at most {most:.3} of the base (beside: {beside:.3})"
            );
            // The hidden band moves over the base: some of the base is covered in some frames
            // and not in others.
            let mut ever = 0usize;
            let mut always = 0usize;
            for y in (0..480).step_by(3) {
                for x in (0..640).step_by(3) {
                    let p0 = [x as f64, y as f64];
                    if truth.link_at(0, p0[0], p0[1]) != Some(0) {
                        continue;
                    }
                    let hidden: Vec<bool> = (n / 4..3 * n / 4)
                        .map(|k| !truth.visible_in(0, 0, p0, k))
                        .collect();
                    if hidden.iter().any(|&h| h) {
                        ever += 1;
                    }
                    if hidden.iter().all(|&h| h) {
                        always += 1;
                    }
                }
            }
            assert!(
                ever > 2 * always.max(1),
                "seed {seed}: {ever} ever, {always} always"
            );
        }
    }

    #[test]
    fn harsh_light_is_harsher() {
        // Count saturated pixels and deep shadow pixels in frame 0 (manipulator out of view).
        let harsh = family_spec("pliers-harsh-light").unwrap();
        let paper = SceneSpec::paper("pliers").unwrap();
        let count = |spec: &SceneSpec| {
            let mut s = spec.clone();
            s.nuisances = Nuisances {
                sensor_noise: false,
                ..s.nuisances
            };
            let img = Scene::new(&s, 5).unwrap().render_current();
            img.pixels()
                .filter(|p| p[0] == 255 && p[1] == 255 && p[2] == 255)
                .count()
        };
        let (h, p) = (count(&harsh), count(&paper));
        assert!(h > 2 * p, "saturated pixels: harsh {h}, paper {p}");
    }
}
