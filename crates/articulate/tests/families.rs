//! The harder scene families (issue 5, `articulate eval --families`) end to end against ground
//! truth, and the scorer on several objects, chains and branches.
//!
//! Each family is simulated with fixed seeds and goes through the whole pipeline. On seeds where
//! `articulate eval --families all --seeds 30` found the structure right (docs/results.md,
//! "Harder scene families"), the test asserts exactly that, with every pivot within 3 px and every
//! prismatic axis within 3°. Families that are wrong on some seeds also get one such seed, on
//! which the test asserts the weaker facts that hold there (which links have exactly one body,
//! which true joints are found and how accurately, how many bodies the table makes), not the
//! failure itself: a better pipeline must not fail them. Seeds and rates are from that run.

use articulate::eval;
use articulate::pipeline::PipelineParams;
use articulate::score::{score_model, BodyLabel, TrialScore};
use articulate_sim::{family_spec, GroundTruth, JointKind, Scene};
use serde_json::json;

fn run(family: &str, seed: u64) -> TrialScore {
    let t = eval::trial(family, seed, &PipelineParams::default(), None).expect("trial runs");
    assert!(
        t.error.is_none(),
        "{family} seed {seed}: pipeline failed: {:?}",
        t.error
    );
    t.score.expect("scored")
}

/// The structure is right and the joints are accurate.
fn correct(family: &str, seed: u64) {
    is_correct(family, seed, &run(family, seed));
}

/// [`correct`] on a trial's score.
fn is_correct(family: &str, seed: u64, s: &TrialScore) {
    assert!(
        s.structure_correct,
        "{family} seed {seed}: {:?} (labels {:?})",
        s.problems, s.body_labels
    );
    for e in &s.revolute_errors_px {
        assert!(*e < 3.0, "{family} seed {seed}: pivot {e:.2} px off");
    }
    for e in &s.prismatic_axis_errors_deg {
        assert!(*e < 3.0, "{family} seed {seed}: axis {e:.2}° off");
    }
    let truth = truth_of(family, seed);
    let revolute = truth
        .joints
        .iter()
        .filter(|j| j.kind == JointKind::Revolute)
        .count();
    assert_eq!(s.revolute_errors_px.len(), revolute);
    assert_eq!(
        s.prismatic_axis_errors_deg.len(),
        truth.joints.len() - revolute
    );
}

fn truth_of(family: &str, seed: u64) -> GroundTruth {
    let spec = family_spec(family).expect("family");
    Scene::new(&spec, seed)
        .expect("scene")
        .explore_truth()
        .expect("truth")
}

/// Weaker facts of a trial whose structure is not (all) right: each of `links` (global ids) is
/// exactly one body; each of `joints` (global ids) is found, and every true joint found is within
/// `px` pixels (pivot) or 3° (axis); the table is `tables` bodies.
fn partly(
    family: &str,
    seed: u64,
    links: &[usize],
    joints: &[usize],
    px: f64,
    tables: usize,
) -> TrialScore {
    let s = run(family, seed);
    let truth = truth_of(family, seed);
    for &l in links {
        let n = s
            .body_labels
            .iter()
            .filter(|b| **b == BodyLabel::Link(l))
            .count();
        assert_eq!(n, 1, "{family} seed {seed}: link {l}: {:?}", s.problems);
    }
    for &j in joints {
        let t = &truth.joints[j];
        let missed = format!(
            "missed {:?} joint {} between links {} and {}",
            t.kind, t.name, t.parent, t.child
        );
        assert!(
            !s.problems.contains(&missed),
            "{family} seed {seed}: {missed}: {:?}",
            s.problems
        );
    }
    for e in &s.revolute_errors_px {
        assert!(*e < px, "{family} seed {seed}: pivot {e:.2} px off");
    }
    for e in &s.prismatic_axis_errors_deg {
        assert!(*e < 3.0, "{family} seed {seed}: axis {e:.2}° off");
    }
    let t = s
        .body_labels
        .iter()
        .filter(|b| **b == BodyLabel::Table)
        .count();
    assert_eq!(t, tables, "{family} seed {seed}: {:?}", s.problems);
    s
}

#[test]
fn folding_rule() {
    // 30 of 30 seeds right.
    correct("folding-rule", 0);
    correct("folding-rule", 1);
}

#[test]
fn pocket_knife() {
    // 22 of 30 right (session 15). Seed 1 is one of those where the saw (the pushed link, under
    // the fingertip and the finger) keeps too few features for a body: handle, blade and the
    // blade's pin are still right.
    correct("pocket-knife", 0);
    correct("pocket-knife", 2);
    let s = partly("pocket-knife", 1, &[0, 1], &[0], 3.0, 1);
    assert_eq!(s.revolute_errors_px.len(), 1);
}

/// Partial bodies (experimental, off by default: `--partial-bodies`, docs/results.md "Partial
/// bodies"): the pocket knife's saw (seed 21; seed 10 until session 15, whose saw now keeps enough
/// complete tracks) and a half of the pliers (two-pushes seed 20), which keep too few complete
/// tracks for a body, get one from the features they lost, and the scene is right. (Seed 1, the
/// failing seed of `pocket_knife`, is right with partial bodies too, but its saw's pin 3.9 px
/// off.)
#[test]
fn partial_bodies_give_covered_links_their_body() {
    let mut params = PipelineParams::default();
    params.graph.partial = true;
    params.hcs.partial_bodies = true;
    for (family, seed) in [("pocket-knife", 21), ("two-pushes", 20)] {
        let t = eval::trial(family, seed, &params, None).expect("trial runs");
        assert!(t.error.is_none(), "{family} seed {seed}: {:?}", t.error);
        is_correct(family, seed, &t.score.expect("scored"));
    }
}

#[test]
fn caliper() {
    // 30 of 30 right since session 13 (seed 6 took the slide for a revolute joint about a
    // distant point before the graph's local motions left out neighbours they do not carry).
    correct("caliper", 0);
    correct("caliper", 1);
}

#[test]
fn scissors_and_pliers() {
    // 26 of 30 right (session 15). In seed 12 the scissors' manipulator reaches in over the pliers and hides
    // most of them; the scissors (links 0, 1) are still right.
    correct("scissors-and-pliers", 0);
    let s = partly("scissors-and-pliers", 12, &[0, 1], &[0], 3.0, 1);
    assert!(!s.revolute_errors_px.is_empty());
}

#[test]
fn two_pushes() {
    // 25 of 30 right from both pushes (the 5 others: a pliers or scissors link without a body).
    // From the first push alone, every one of the 30 has a joint that is not there
    // (58 wrong joints in all in session 15, most of them slides of an object against the table);
    // from both, none.
    for seed in [0, 1] {
        let t = eval::trial("two-pushes", seed, &PipelineParams::default(), None).unwrap();
        is_correct("two-pushes", seed, t.score.as_ref().expect("scored"));
        let first = t.earlier_pushes[0].clone().expect("first recording scored");
        assert!(
            first.joints.iter().any(|j| !j.correct),
            "seed {seed}: the first push alone should show a coincidental joint: {:?}",
            first.problems
        );
    }
}

#[test]
fn toy_three_pushes() {
    // Right in 24 of 30 from the first push, 25 from two, 22 from all three (session 15; seeds
    // whose links lose their features over the longer sequence). Seed 3 is wrong from
    // the first push alone (a body mixing links) and right from all three.
    let t = eval::trial("toy-three-pushes", 3, &PipelineParams::default(), None).unwrap();
    is_correct("toy-three-pushes", 3, t.score.as_ref().expect("scored"));
    assert_eq!(t.earlier_pushes.len(), 2);
    let first = t.earlier_pushes[0].clone().expect("first push scored");
    assert!(!first.structure_correct);
}

#[test]
fn scissors_moving_camera() {
    // 30 of 30 right. Seeds 2 and 27 failed before the graph measured motion from the
    // background's (`articulate_graph::motions`): in seed 2 part of the table moves less than the
    // graph's tolerance and the rest more, and the table was split in two; in seed 27 the whole
    // table moves 1.1-2.8 px and was dropped as a drifting cluster.
    correct("scissors-moving-camera", 0);
    correct("scissors-moving-camera", 2);
    correct("scissors-moving-camera", 27);
}

#[test]
fn toy_on_poster() {
    // 30 of 30 right (session 6; seed 4 split the board in two before). Seed 0 took the slide for a revolute joint
    // before the graph's local motions left out neighbours they do not carry; seed 4 splits the
    // board in two.
    correct("toy-on-poster", 0);
    correct("toy-on-poster", 1);
    partly("toy-on-poster", 4, &[1, 2, 3], &[], 3.0, 1);
}

#[test]
fn pliers_harsh_light() {
    // 29 of 30 right.
    correct("pliers-harsh-light", 0);
    correct("pliers-harsh-light", 1);
}

#[test]
fn stapler_reach_over() {
    // 30 of 30 right.
    correct("stapler-reach-over", 0);
    correct("stapler-reach-over", 1);
}

// The scorer, on models built from the ground truth itself (no rendering, no pipeline).

/// A perfect model of the truth: the table as body 0 (a grid of points carried by the camera's
/// motion), then one body per link (a grid of the points visible on it in frame 0, carried by its
/// true motion), and every true joint at its true place.
fn perfect(truth: &GroundTruth) -> (serde_json::Value, Vec<Vec<Vec<[f32; 2]>>>) {
    let frames = truth.frame_count;
    let mut tracks: Vec<Vec<Vec<[f32; 2]>>> = vec![Vec::new(); truth.links.len() + 1];
    for y in (8..472).step_by(6) {
        for x in (8..632).step_by(6) {
            let p = [x as f64, y as f64];
            let body = match truth.link_at(0, p[0], p[1]) {
                Some(l) => l + 1,
                None if truth.link_under(0, p[0], p[1]).is_none() => 0,
                None => continue,
            };
            let track = (0..frames)
                .map(|k| {
                    let q = if body == 0 {
                        truth.background[k].apply(truth.background[0].inverse().apply(p))
                    } else {
                        truth.link_point(body - 1, 0, p, k).expect("link point")
                    };
                    [q[0] as f32, q[1] as f32]
                })
                .collect();
            tracks[body].push(track);
        }
    }
    let bodies: Vec<serde_json::Value> = tracks
        .iter()
        .map(|b| json!({ "points": b.iter().map(|t| t[0]).collect::<Vec<_>>() }))
        .collect();
    let joints: Vec<serde_json::Value> = truth
        .joints
        .iter()
        .map(|j| {
            json!({
                "kind": match j.kind { JointKind::Revolute => "revolute", JointKind::Prismatic => "prismatic" },
                "bodies": [j.parent + 1, j.child + 1],
                "position": j.position,
                "axis": j.axis,
            })
        })
        .collect();
    (json!({ "bodies": bodies, "joints": joints }), tracks)
}

#[test]
fn scorer_accepts_perfect_models_of_every_family() {
    for family in articulate_sim::FAMILIES {
        let truth = truth_of(family, 3);
        let (model, tracks) = perfect(&truth);
        let s = score_model(&model, &tracks, &truth);
        assert!(s.structure_correct, "{family}: {:?}", s.problems);
        assert_eq!(
            s.revolute_errors_px.len() + s.prismatic_axis_errors_deg.len(),
            truth.joints.len()
        );
        assert!(s.revolute_errors_px.iter().all(|e| *e < 1e-9));
        assert!(s.prismatic_axis_errors_deg.iter().all(|e| *e < 1e-3));
        let mut want = vec![BodyLabel::Table];
        want.extend((0..truth.links.len()).map(BodyLabel::Link));
        assert_eq!(s.body_labels, want, "{family}");
    }
}

#[test]
fn scorer_catches_wrong_chains_branches_and_objects() {
    let score = |truth: &GroundTruth, model: &serde_json::Value, tracks: &[Vec<Vec<[f32; 2]>>]| {
        score_model(model, tracks, truth)
    };
    // Chain: a joint between the first and the third segment is extra; a chain missing its
    // second hinge is wrong.
    let chain = truth_of("folding-rule", 1);
    let (mut model, tracks) = perfect(&chain);
    model["joints"]
        .as_array_mut()
        .unwrap()
        .push(json!({"kind": "revolute", "bodies": [1, 3], "position": [0.0, 0.0]}));
    let s = score(&chain, &model, &tracks);
    assert!(!s.structure_correct);
    assert!(
        s.problems
            .iter()
            .any(|p| p.contains("extra revolute joint")),
        "{:?}",
        s.problems
    );
    let (mut model, tracks) = perfect(&chain);
    model["joints"].as_array_mut().unwrap().remove(1);
    let s = score(&chain, &model, &tracks);
    assert!(s
        .problems
        .iter()
        .any(|p| p.contains("missed Revolute joint hinge_2")));
    // Branch: both joints reported on the same child is one joint found twice and one missed;
    // a prismatic joint where a revolute one is, is extra.
    let knife = truth_of("pocket-knife", 1);
    let (mut model, tracks) = perfect(&knife);
    model["joints"][1]["bodies"] = json!([1, 2]);
    let s = score(&knife, &model, &tracks);
    assert!(s.problems.iter().any(|p| p.contains("found twice")));
    assert!(s
        .problems
        .iter()
        .any(|p| p.contains("missed Revolute joint saw_pin")));
    let (mut model, tracks) = perfect(&knife);
    model["joints"][0]["kind"] = json!("prismatic");
    let s = score(&knife, &model, &tracks);
    assert!(s
        .problems
        .iter()
        .any(|p| p.contains("extra prismatic joint")));
    // Two objects: a joint across them is extra; one body holding both halves of the pliers
    // mixes links.
    let two = truth_of("scissors-and-pliers", 2);
    let (mut model, tracks) = perfect(&two);
    model["joints"]
        .as_array_mut()
        .unwrap()
        .push(json!({"kind": "revolute", "bodies": [1, 3], "position": [0.0, 0.0]}));
    let s = score(&two, &model, &tracks);
    assert!(s
        .problems
        .iter()
        .any(|p| p.contains("extra revolute joint")));
    let (mut model, mut tracks) = perfect(&two);
    let n = tracks[3].len().min(tracks[4].len());
    let half: Vec<Vec<[f32; 2]>> = tracks[3][..n]
        .iter()
        .chain(&tracks[4][..n])
        .cloned()
        .collect();
    model["bodies"][3]["points"] = json!(half.iter().map(|t| t[0]).collect::<Vec<_>>());
    tracks[3] = half;
    let s = score(&two, &model, &tracks);
    assert!(!s.structure_correct);
    assert_eq!(s.body_labels[3], BodyLabel::Mixed);
    assert!(s.problems.iter().any(|p| p.contains("mix features")));
    assert!(s
        .problems
        .iter()
        .any(|p| p.contains("link 2 (lower_half) has no body")));
    // Moving camera: the table is labelled by the camera's motion; table points that stay put
    // in the image (not carried by the camera) are no table.
    let cam = truth_of("scissors-moving-camera", 7);
    let (model, mut tracks) = perfect(&cam);
    for t in &mut tracks[0] {
        let p0 = t[0];
        t.iter_mut().for_each(|q| *q = p0);
    }
    let s = score(&cam, &model, &tracks);
    assert!(
        s.problems
            .iter()
            .any(|p| p.contains("the table makes 0 bodies")),
        "{:?}",
        s.problems
    );
}
