//! Exploration (issue 6, `articulate eval --explore`): the pushes chosen from a learned model act on
//! the object where the model says, against the simulator's ground truth.

use articulate::eval::learn_frames;
use articulate::explore::{explore_trial, next_push, ExploreSettings, Policy};
use articulate::pipeline::PipelineParams;
use articulate_plan::explore::ExploreParams;
use articulate_sim::{Scene, SceneSpec};

/// On the wooden toy after its exploratory push (a model that is right there, seed 0), both
/// policies choose a push whose contact lies on a link of the toy, on the link of the body they
/// name, and executing it moves that link relative to the table.
#[test]
fn chosen_pushes_touch_the_link_of_the_body_they_name_and_move_it() {
    let spec = SceneSpec::paper("toy").unwrap();
    for policy in [Policy::Adaptive, Policy::Fixed] {
        let mut scene = Scene::new(&spec, 0).unwrap();
        let frames = scene.explore().unwrap();
        let out = learn_frames(&frames, "sim:toy:0", &spec, &PipelineParams::default()).unwrap();
        let push = next_push(&out, policy, 0, &ExploreParams::default()).unwrap();
        let truth = scene.truth();
        let k = truth.frame_count - 1;
        let link = truth
            .link_under(k, push.contact[0], push.contact[1])
            .unwrap_or_else(|| panic!("{policy:?}: contact {:?} on no link", push.contact));
        if let Some(b) = push.body {
            // Most of the named body's features lie on the contacted link at the last frame.
            let g = &out.joints.bodies.graph;
            let vs = &out.joints.bodies.bodies[b].vertices;
            let on = vs
                .iter()
                .filter(|&&v| {
                    let p = g.features[v as usize].positions[k];
                    truth.link_under(k, p[0] as f64, p[1] as f64) == Some(link)
                })
                .count();
            assert!(
                2 * on > vs.len(),
                "{policy:?}: {on} of body {b}'s {} features on link {link}",
                vs.len()
            );
        }
        let before = scene.link_pose(link).unwrap();
        scene
            .push(link, push.contact, push.direction, push.length_px, 20)
            .unwrap();
        let after = scene.link_pose(link).unwrap();
        let moved = (after.x - before.x).hypot(after.y - before.y)
            + 50.0 * (after.theta - before.theta).abs();
        assert!(
            moved > 2.0,
            "{policy:?}: link {link} hardly moved ({moved:.2})"
        );
        // The directions are unit vectors and the length the chooser's.
        assert!((push.direction[0].hypot(push.direction[1]) - 1.0).abs() < 1e-9);
        assert_eq!(push.length_px, ExploreParams::default().push_px);
    }
}

/// A whole exploration trial records a score after every push and the pushes it chose, and the
/// model after the exploratory push alone is the right one (as `articulate eval` finds on seed 0).
#[test]
fn an_exploration_trial_scores_every_push() {
    let settings = ExploreSettings {
        pushes: 2,
        ..Default::default()
    };
    let t = explore_trial("toy", 0, &PipelineParams::default(), &settings).unwrap();
    assert_eq!(t.object, "toy, adaptive pushes");
    assert_eq!(t.earlier_pushes.len(), 1);
    assert!(t.earlier_pushes[0]
        .as_ref()
        .is_some_and(|s| s.structure_correct));
    assert_eq!(t.explored.len(), 1);
    assert!(t.score.is_some());
}
