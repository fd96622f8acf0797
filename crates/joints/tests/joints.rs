//! Synthetic scenes with known answers.

use articulate_joints::synth::{body_set, grid, Noise, Pose, SynthBody};
use articulate_joints::{find_joints, JointKind, JointParams, JointSet, JointsError, Relation};
use proptest::prelude::*;

const W: u32 = 640;
const H: u32 = 480;

/// Fraction of the motion done at frame `t`.
fn progress(t: usize, frames: usize) -> f64 {
    t as f64 / (frames.max(2) - 1) as f64
}

/// A push: the object drifts right, sideways and back, and turns ever faster — a generic motion,
/// not a rotation about a fixed point (which would make the object look hinged to the table).
fn push(t: usize, frames: usize) -> Pose {
    let s = progress(t, frames);
    Pose {
        theta: 0.3 * s * s,
        t: [40.0 * s, 25.0 * (std::f64::consts::PI * s).sin()],
    }
}

/// Motion about `centre`: rotation by `angle` about the point, then the push.
fn rotating(
    points: Vec<[f64; 2]>,
    pivot: [f64; 2],
    max_angle: f64,
    frames: usize,
    pushed: bool,
) -> SynthBody {
    let poses = (0..frames)
        .map(|t| {
            let j = Pose::rotation_about(pivot, max_angle * progress(t, frames));
            if pushed {
                j.then(&push(t, frames))
            } else {
                j
            }
        })
        .collect();
    SynthBody::new(points, poses)
}

fn sliding(
    points: Vec<[f64; 2]>,
    axis: [f64; 2],
    length: f64,
    frames: usize,
    pushed: bool,
) -> SynthBody {
    let poses = (0..frames)
        .map(|t| {
            let s = length * progress(t, frames);
            let j = Pose::translation([axis[0] * s, axis[1] * s]);
            if pushed {
                j.then(&push(t, frames))
            } else {
                j
            }
        })
        .collect();
    SynthBody::new(points, poses)
}

fn still(points: Vec<[f64; 2]>, frames: usize, pushed: bool) -> SynthBody {
    rotating(points, [0.0, 0.0], 0.0, frames, pushed)
}

fn run(bodies: &[SynthBody], noise: f64, seed: u64) -> JointSet {
    let set = body_set(W, H, bodies, noise, seed);
    let j = find_joints(set, &JointParams::default()).expect("find_joints");
    j.validate().expect("valid joint set");
    j
}

fn dist(a: [f64; 2], b: [f64; 2]) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)).sqrt()
}

/// Scissors: two blades (grids) on either side of a pivot.
fn scissors(pivot: [f64; 2], angle: f64, frames: usize, noise: f64, seed: u64) -> JointSet {
    let a = still(
        grid(pivot[0] - 90.0, pivot[1] - 12.0, 10, 4, 8.0),
        frames,
        true,
    );
    let b = rotating(
        grid(pivot[0] + 10.0, pivot[1] - 12.0, 10, 4, 8.0),
        pivot,
        angle,
        frames,
        true,
    );
    run(&[a, b], noise, seed)
}

#[test]
fn revolute_pivot_within_one_pixel() {
    let pivot = [300.0, 200.0];
    let j = scissors(pivot, 0.5, 30, 0.5, 1);
    assert_eq!(j.pairs.len(), 1);
    let p = &j.pairs[0];
    assert_eq!(p.relation, Relation::Revolute, "{p:#?}");
    assert_eq!(j.joints.len(), 1);
    let joint = &j.joints[0];
    assert_eq!(joint.kind, JointKind::Revolute);
    assert!(
        dist(joint.position, pivot) < 1.0,
        "pivot {:?}",
        joint.position
    );
    assert!((joint.range - 0.5).abs() < 0.02, "range {}", joint.range);
    assert!(joint.confidence > 0.99);
    assert!(joint.residual_px < 1.0);
    assert!((j.noise_px - 0.5).abs() < 0.1, "noise {}", j.noise_px);
    // The paper's fixed point agrees.
    assert!(
        dist(p.revolute.fixed_point, pivot) < 2.0,
        "{:?}",
        p.revolute.fixed_point
    );
    assert!(p.revolute.fixed_point_residual_px < 2.0);
    assert_eq!(joint.values.len(), 30);
    assert!(joint.values[0].abs() < 1e-9);
}

#[test]
fn prismatic_axis_within_one_degree() {
    let axis = [0.6f64.cos(), 0.6f64.sin()];
    let a = still(grid(100.0, 100.0, 12, 5, 8.0), 30, true);
    let b = sliding(grid(120.0, 150.0, 6, 3, 8.0), axis, 60.0, 30, true);
    let j = run(&[a, b], 0.5, 2);
    let p = &j.pairs[0];
    assert_eq!(p.relation, Relation::Prismatic, "{p:#?}");
    let joint = &j.joints[0];
    assert_eq!(joint.kind, JointKind::Prismatic);
    let ax = joint.axis.expect("axis");
    let err = (ax[0] * axis[0] + ax[1] * axis[1])
        .clamp(-1.0, 1.0)
        .acos()
        .to_degrees();
    assert!(err < 1.0, "axis {ax:?} off by {err}°");
    assert!((joint.range - 60.0).abs() < 1.5, "range {}", joint.range);
    assert!(joint.confidence > 0.99);
    // The paper's two-frame test: B' − B̂ is a translation, along the axis.
    assert!(p.prismatic.paper_rotation_rad.abs() < 0.01);
    let pa = p.prismatic.paper_axis;
    assert!((pa[0] * axis[0] + pa[1] * axis[1]).abs() > 0.999, "{pa:?}");
    assert!(p.prismatic.off_axis_px < 1.0);
}

#[test]
fn independent_motions_are_disconnected() {
    let frames = 30;
    let a = still(grid(100.0, 100.0, 8, 5, 8.0), frames, true);
    // B translates on a curve and turns at a varying rate: no one-dof joint explains it.
    let poses = (0..frames)
        .map(|t| {
            let s = t as f64 / (frames - 1) as f64;
            Pose {
                theta: 0.4 * s * s,
                t: [-30.0 * s, 50.0 * s.sqrt()],
            }
        })
        .collect();
    let b = SynthBody::new(grid(300.0, 250.0, 6, 6, 8.0), poses);
    let j = run(&[a, b], 0.5, 3);
    assert_eq!(
        j.pairs[0].relation,
        Relation::Disconnected,
        "{:#?}",
        j.pairs[0]
    );
    assert!(j.joints.is_empty());
    assert!(j.pairs[0].confidence > 0.99);
}

#[test]
fn background_separates_from_object() {
    let frames = 30;
    let pivot = [300.0, 220.0];
    let bg = still(
        grid(10.0, 10.0, 20, 15, 30.0)
            .into_iter()
            .filter(|p| p[1] < 150.0 || p[1] > 300.0)
            .collect(),
        frames,
        false,
    );
    let a = still(
        grid(pivot[0] - 90.0, pivot[1] - 12.0, 10, 4, 8.0),
        frames,
        true,
    );
    let b = rotating(
        grid(pivot[0] + 10.0, pivot[1] - 12.0, 10, 4, 8.0),
        pivot,
        0.5,
        frames,
        true,
    );
    let j = run(&[bg, a, b], 0.5, 4);
    assert_eq!(j.pairs.len(), 3);
    let rel = |x: u32, y: u32| j.pair(x, y).expect("pair").relation;
    assert_eq!(rel(0, 1), Relation::Disconnected);
    assert_eq!(rel(0, 2), Relation::Disconnected);
    assert_eq!(rel(1, 2), Relation::Revolute);
    assert_eq!(j.joints.len(), 1);
    assert!(dist(j.joints[0].position, pivot) < 1.0);
}

#[test]
fn moving_together_is_rigid_and_standing_still_is_unobserved() {
    let a = still(grid(100.0, 100.0, 8, 5, 8.0), 25, true);
    let b = still(grid(200.0, 100.0, 8, 5, 8.0), 25, true);
    let j = run(&[a, b], 0.5, 5);
    assert_eq!(j.pairs[0].relation, Relation::Rigid, "{:#?}", j.pairs[0]);
    assert!(j.joints.is_empty());

    let a = still(grid(100.0, 100.0, 8, 5, 8.0), 25, false);
    let b = still(grid(200.0, 100.0, 8, 5, 8.0), 25, false);
    let j = run(&[a, b], 0.5, 6);
    assert_eq!(
        j.pairs[0].relation,
        Relation::Unobserved,
        "{:#?}",
        j.pairs[0]
    );
    assert!(j.joints.is_empty());
}

#[test]
fn relative_motion_within_noise_is_not_a_joint() {
    // A 0.1 px relative wobble under 0.8 px noise: no evidence of any joint.
    let frames = 20;
    let a = still(grid(100.0, 100.0, 8, 5, 8.0), frames, false);
    let b = rotating(
        grid(200.0, 100.0, 8, 5, 8.0),
        [180.0, 110.0],
        0.001,
        frames,
        false,
    );
    let j = run(&[a, b], 0.8, 7);
    let r = j.pairs[0].relation;
    assert!(matches!(r, Relation::Unobserved | Relation::Rigid), "{r:?}");
    assert!(j.joints.is_empty());
}

#[test]
fn prismatic_is_not_a_large_radius_revolute() {
    // True prismatic: a straight slide.
    let frames = 30;
    let a = still(grid(100.0, 200.0, 12, 4, 8.0), frames, true);
    let b = sliding(
        grid(110.0, 240.0, 8, 3, 8.0),
        [1.0, 0.0],
        80.0,
        frames,
        true,
    );
    let j = run(&[a, b], 1.0, 8);
    assert_eq!(
        j.pairs[0].relation,
        Relation::Prismatic,
        "{:#?}",
        j.pairs[0]
    );
    assert!(j.pairs[0].bic.revolute > j.pairs[0].bic.prismatic);

    // True revolute with a 600 px radius, the same arc length (0.133 rad): not a prismatic joint.
    let pivot = [150.0, 240.0 - 600.0];
    let b = rotating(
        grid(110.0, 240.0, 8, 3, 8.0),
        pivot,
        -80.0 / 600.0,
        frames,
        true,
    );
    let a = still(grid(100.0, 200.0, 12, 4, 8.0), frames, true);
    let j = run(&[a, b], 1.0, 9);
    assert_eq!(j.pairs[0].relation, Relation::Revolute, "{:#?}", j.pairs[0]);
    let p = j.joints[0].position;
    // A far pivot is poorly localised along the radius, well across it.
    assert!(
        (p[0] - pivot[0]).abs() < 10.0 && (p[1] - pivot[1]).abs() < 60.0,
        "{p:?}"
    );
}

/// A slide whose tracks carry a persistent relative rotation bias (the sliding body's fitted
/// rotation drifts by 0.7° over a 25-px slide, as a body whose outline features straddle its edge
/// can) is not a hinge: the turn moves the body's ends by more than 3σ, but the arc is straight at
/// the noise level and the pivot that would fit it lies some 2000 px away, far beyond the pivot
/// prior's scale (the far-pivot rule). Without the rule the BIC reports that hinge. (With an exact
/// synthetic bias the BIC then prefers "free" to "prismatic"; the toy's real biases, smaller and
/// noisier, give the slide.)
#[test]
fn a_slide_with_a_persistent_rotation_bias_is_not_a_far_hinge() {
    let frames = 60;
    let a = still(grid(100.0, 200.0, 12, 4, 8.0), frames, true);
    let pts = grid(110.0, 240.0, 16, 3, 8.0);
    let c = {
        let n = pts.len() as f64;
        let s = pts
            .iter()
            .fold([0.0, 0.0], |s, p| [s[0] + p[0], s[1] + p[1]]);
        [s[0] / n, s[1] / n]
    };
    let poses = (0..frames)
        .map(|t| {
            let s = progress(t, frames);
            Pose::rotation_about(c, 0.7f64.to_radians() * s)
                .then(&Pose::translation([25.0 * s, 0.0]))
                .then(&push(t, frames))
        })
        .collect();
    let b = SynthBody::new(pts, poses);
    let j = run(&[a, b], 0.1, 11);
    assert_ne!(j.pairs[0].relation, Relation::Revolute, "{:#?}", j.pairs[0]);
    assert!(j.joints.iter().all(|j| j.kind != JointKind::Revolute));
}

#[test]
fn noise_robustness() {
    let pivot = [320.0, 240.0];
    for (k, &noise) in [0.1, 1.0, 2.0].iter().enumerate() {
        let j = scissors(pivot, 0.6, 40, noise, 10 + k as u64);
        assert_eq!(
            j.pairs[0].relation,
            Relation::Revolute,
            "noise {noise}: {:#?}",
            j.pairs[0]
        );
        let e = dist(j.joints[0].position, pivot);
        assert!(e < noise.max(1.0), "noise {noise}: pivot off by {e}");
        assert!(
            (j.noise_px as f64 - noise).abs() < 0.2 * noise + 0.03,
            "noise {noise}: measured {}",
            j.noise_px
        );
    }
}

#[test]
fn feature_at_the_pivot_supports_the_joint() {
    let pivot = [300.0, 200.0];
    let mut pts = grid(pivot[0] - 60.0, pivot[1] - 12.0, 8, 4, 8.0);
    pts.push(pivot);
    let a = still(pts, 30, true);
    let b = rotating(
        grid(pivot[0] + 6.0, pivot[1] - 12.0, 8, 4, 8.0),
        pivot,
        0.5,
        30,
        true,
    );
    let j = run(&[a, b], 0.2, 11);
    assert_eq!(j.pairs[0].relation, Relation::Revolute);
    assert!(
        j.joints[0].support_features >= 1,
        "{:#?}",
        j.pairs[0].revolute
    );
    let sp = j.pairs[0]
        .revolute
        .support_position
        .expect("support position");
    assert!(dist(sp, pivot) < 10.0, "{sp:?}");
}

#[test]
fn wooden_toy_two_revolute_one_prismatic() {
    // Base – (revolute) – arm – (revolute) – forearm; base – (prismatic) – slider.
    let frames = 40;
    let base = still(grid(100.0, 300.0, 14, 4, 8.0), frames, false);
    let p1 = [210.0, 290.0];
    let arm_pts = grid(200.0, 200.0, 3, 10, 8.0);
    // The joints do not move in proportion (the push drives them unevenly).
    let arm_motion = |t: usize| Pose::rotation_about(p1, -0.4 * progress(t, frames));
    let arm = SynthBody::new(arm_pts, (0..frames).map(arm_motion).collect());
    let p2 = [210.0, 190.0];
    let fore_pts = grid(220.0, 180.0, 10, 3, 8.0);
    let fore = SynthBody::new(
        fore_pts,
        (0..frames)
            .map(|t| {
                Pose::rotation_about(p2, 0.7 * progress(t, frames).powi(2)).then(&arm_motion(t))
            })
            .collect(),
    );
    let slider = SynthBody::new(
        grid(120.0, 340.0, 6, 3, 8.0),
        (0..frames)
            .map(|t| Pose::translation([50.0 * progress(t, frames).powi(2), 0.0]))
            .collect(),
    );
    let j = run(&[base, arm, fore, slider], 0.5, 12);
    let rel = |x: u32, y: u32| j.pair(x, y).expect("pair").relation;
    assert_eq!(rel(0, 1), Relation::Revolute);
    assert_eq!(rel(1, 2), Relation::Revolute);
    assert_eq!(rel(0, 3), Relation::Prismatic);
    assert_eq!(rel(0, 2), Relation::Disconnected);
    assert_eq!(rel(1, 3), Relation::Disconnected);
    assert_eq!(rel(2, 3), Relation::Disconnected);
    assert_eq!(j.joints.len(), 3);
    let find = |a: u32, b: u32| {
        j.joints
            .iter()
            .find(|x| x.bodies.contains(&a) && x.bodies.contains(&b))
            .expect("joint")
    };
    assert!(dist(find(0, 1).position, p1) < 1.0);
    assert!(dist(find(1, 2).position, p2) < 1.0);
}

#[test]
fn payload_round_trip_and_determinism() {
    let j = scissors([300.0, 200.0], 0.5, 20, 0.5, 13);
    let mut bytes = Vec::new();
    articulate_format::encode(&mut bytes, &j).expect("encode");
    let back: JointSet = articulate_format::decode(&mut bytes.as_slice(), "mem").expect("decode");
    back.validate().expect("valid");
    assert_eq!(back.joints, j.joints);
    assert_eq!(back.pairs, j.pairs);
    let again = scissors([300.0, 200.0], 0.5, 20, 0.5, 13);
    let mut bytes2 = Vec::new();
    articulate_format::encode(&mut bytes2, &again).expect("encode");
    assert_eq!(bytes, bytes2, "same input, same bytes");
}

#[test]
fn validate_catches_tampering() {
    let mut j = scissors([300.0, 200.0], 0.5, 20, 0.5, 14);
    j.joints[0].confidence = 1.5;
    assert!(j.validate().is_err());
    let mut j = scissors([300.0, 200.0], 0.5, 20, 0.5, 14);
    j.joints[0].bodies = [0, 9];
    assert!(j.validate().is_err());
    let mut j = scissors([300.0, 200.0], 0.5, 20, 0.5, 14);
    j.joints[0].position[0] = f64::NAN;
    assert!(j.validate().is_err());
}

#[test]
fn bad_inputs_are_errors() {
    // One frame shows no motion: every pair is unobserved, which is an answer, not an error.
    let set = body_set(
        W,
        H,
        &[
            still(grid(0.0, 0.0, 3, 3, 5.0), 1, false),
            still(grid(100.0, 100.0, 3, 3, 5.0), 1, false),
        ],
        0.1,
        1,
    );
    let j = find_joints(set, &JointParams::default()).expect("one frame");
    j.validate().expect("valid joint set");
    assert!(j.joints.is_empty());
    assert!(!j.pairs.is_empty());
    assert!(j
        .pairs
        .iter()
        .all(|p| p.relation == Relation::Unobserved && p.note.contains("1 frame")));
    let set = body_set(W, H, &[still(grid(0.0, 0.0, 3, 3, 5.0), 5, false)], 0.1, 1);
    let p = JointParams {
        penalty: -1.0,
        ..JointParams::default()
    };
    assert!(matches!(
        find_joints(set.clone(), &p),
        Err(JointsError::BadParams(_))
    ));
    let mut bad = set.clone();
    bad.bodies[0].vertices.push(999);
    assert!(matches!(
        find_joints(bad, &JointParams::default()),
        Err(JointsError::InvalidInput(_))
    ));
    // One body: no pairs, no joints, not an error.
    let j = find_joints(set, &JointParams::default()).expect("one body");
    assert!(j.pairs.is_empty() && j.joints.is_empty());
}

#[test]
fn a_joint_on_a_body_of_the_smallest_size_kept_is_reported_with_half_the_confidence() {
    // The same clear hinge, once on a link of 4 features (the clustering's smallest body: as
    // often a fragment of a link as a link) and once on 40.
    let pivot = [300.0, 200.0];
    let a = still(grid(pivot[0] - 90.0, pivot[1] - 12.0, 10, 4, 8.0), 30, true);
    let small = rotating(
        grid(pivot[0] + 40.0, pivot[1] - 4.0, 2, 2, 8.0),
        pivot,
        0.5,
        30,
        true,
    );
    let j = run(&[a, small], 0.3, 3);
    assert_eq!(j.pairs[0].relation, Relation::Revolute);
    let p = &j.pairs[0];
    assert!(p.posterior.revolute > 0.999, "{:?}", p.posterior);
    assert!((j.joints[0].confidence - 0.5 * p.posterior.revolute).abs() < 1e-9);
    assert!((p.confidence - j.joints[0].confidence).abs() < 1e-12);
    let big = scissors(pivot, 0.5, 30, 0.3, 3);
    assert!(big.joints[0].confidence > 0.999);
    // The factor itself: 1/2, 15/16, 1 - 2^-9 for bodies 0, 1, 2 features above the smallest kept.
    assert_eq!(articulate_joints::body_reality(4, 4), 0.5);
    assert!((articulate_joints::body_reality(5, 4) - 0.9375).abs() < 1e-12);
    assert!((articulate_joints::body_reality(6, 4) - (1.0 - 1.0 / 512.0)).abs() < 1e-12);
    assert_eq!(articulate_joints::body_reality(3, 4), 0.0);
}

#[test]
fn tiny_body_is_unobserved() {
    let a = still(grid(100.0, 100.0, 8, 5, 8.0), 10, true);
    let b = rotating(vec![[200.0, 100.0]], [150.0, 100.0], 0.3, 10, true);
    let j = run(&[a, b], 0.3, 15);
    assert_eq!(j.pairs[0].relation, Relation::Unobserved);
    assert!(!j.pairs[0].note.is_empty());
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 12, failure_persistence: None, .. ProptestConfig::default() })]

    #[test]
    fn random_revolute(px in 150.0f64..450.0, py in 120.0f64..350.0, angle in 0.4f64..1.0, sign in prop::bool::ANY, seed in 0u64..1000) {
        // The pivot's standard error grows as the noise over the rotation range (about 0.3 px at
        // 0.3 px noise, 0.4 rad, 40 frames, with these blades): 1 px is a >3σ bound.
        let angle = if sign { angle } else { -angle };
        let pivot = [px, py];
        let j = scissors(pivot, angle, 40, 0.3, seed);
        prop_assert_eq!(j.pairs[0].relation, Relation::Revolute);
        let e = dist(j.joints[0].position, pivot);
        prop_assert!(e < 1.0, "pivot off by {} px", e);
        prop_assert!((j.joints[0].range - angle.abs()).abs() < 0.03);
    }

    #[test]
    fn random_prismatic(dir in 0.0f64..std::f64::consts::TAU, length in 25.0f64..80.0, seed in 0u64..1000) {
        let axis = [dir.cos(), dir.sin()];
        let a = still(grid(250.0, 200.0, 10, 5, 8.0), 25, true);
        let b = sliding(grid(270.0, 250.0, 6, 3, 8.0), axis, length, 25, true);
        let j = run(&[a, b], 0.5, seed);
        prop_assert_eq!(j.pairs[0].relation, Relation::Prismatic);
        let ax = j.joints[0].axis.expect("axis");
        let err = (ax[0] * axis[0] + ax[1] * axis[1]).clamp(-1.0, 1.0).acos().to_degrees();
        prop_assert!(err < 1.0, "axis off by {}°", err);
    }

    #[test]
    fn noise_generator_is_standard(seed in 0u64..10_000) {
        let mut n = Noise::new(seed);
        let v: Vec<f64> = (0..4000).map(|_| n.gauss()).collect();
        let mean = v.iter().sum::<f64>() / v.len() as f64;
        let var = v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / v.len() as f64;
        prop_assert!(mean.abs() < 0.1 && (var - 1.0).abs() < 0.1);
    }
}

#[test]
fn end_to_end_with_the_clustering_stage() {
    // The synthetic graph clustered by articulate-cluster (not the ground-truth bodies).
    let frames = 30;
    let pivot = [320.0, 240.0];
    let bg = still(
        grid(10.0, 10.0, 16, 12, 40.0)
            .into_iter()
            .filter(|p| !(170.0..310.0).contains(&p[1]))
            .collect(),
        frames,
        false,
    );
    // A stapler: both links extend to the same side of the hinge, so the distances between them
    // change at first order as it opens. (Scissors' blades on opposite sides change their mutual
    // distances only at second order, 1 − cos φ, which the graph tolerance may not resolve.)
    let a = still(
        grid(pivot[0] + 20.0, pivot[1] - 30.0, 10, 4, 8.0),
        frames,
        true,
    );
    let b = rotating(
        grid(pivot[0] + 20.0, pivot[1] + 6.0, 10, 4, 8.0),
        pivot,
        0.6,
        frames,
        true,
    );
    let truth = body_set(W, H, &[bg, a, b], 0.3, 21);
    let clustered = articulate_cluster::cluster_graph(
        truth.graph.clone(),
        &articulate_cluster::HcsParams::default(),
    )
    .expect("clustering");
    assert_eq!(
        clustered.bodies.len(),
        3,
        "{:?}",
        clustered
            .bodies
            .iter()
            .map(|b| b.vertices.len())
            .collect::<Vec<_>>()
    );
    let j = find_joints(clustered, &JointParams::default()).expect("joints");
    j.validate().expect("valid");
    assert_eq!(j.joints.len(), 1, "{:#?}", j.pairs);
    assert_eq!(j.joints[0].kind, JointKind::Revolute);
    assert!(dist(j.joints[0].position, pivot) < 1.0);
    assert_eq!(
        j.pairs
            .iter()
            .filter(|p| p.relation == Relation::Disconnected)
            .count(),
        2
    );
}
