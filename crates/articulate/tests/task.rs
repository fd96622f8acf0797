//! The closed-loop task against ground truth: after learning a simulated push, the robot brings
//! the angle between the links to 90° and the simulator's true angle (principal axes of the links'
//! whole area about the pivot, `articulate::task::true_angle`) must end within 2° of it.
//!
//! Seeds: the demo's (scissors 1); stapler 8, where the link the model calls pushed is the
//! object's heavy part, so pushing it slides the whole stapler and the loop must push the other
//! link; scissors 23, where the exposure changes between the first frame and the task, so the
//! links' areas are found only with the light compensated. On the demo's scissors the features
//! sit on the finger rings' rims, off the links' axes: the angle on them alone ends 4° off.

use articulate::eval::{learn_frames, scene_spec};
use articulate::pipeline::PipelineParams;
use articulate::task::{reach_angle, TaskOutcome, TaskParams};
use articulate_sim::Scene;

fn task(object: &str, seed: u64, params: &TaskParams) -> TaskOutcome {
    let spec = scene_spec(object).expect("known object");
    let mut scene = Scene::new(&spec, seed).expect("scene");
    let frames = scene.explore().expect("exploration");
    let out = learn_frames(
        &frames,
        &format!("sim:{object}:{seed}"),
        &spec,
        &PipelineParams::default(),
    )
    .expect("pipeline");
    reach_angle(
        &mut scene,
        &frames[0],
        &out.joints,
        &out.model,
        90f64.to_radians(),
        params,
    )
    .expect("task runs")
}

fn error_from_truth_deg(t: &TaskOutcome) -> f64 {
    (t.true_deg.expect("the truth scores the end") - t.target_deg).abs()
}

#[test]
fn the_demo_scissors_open_to_90_degrees() {
    let t = task("scissors", 1, &TaskParams::default());
    assert!(t.reached, "{:?}", t.reason);
    assert!(error_from_truth_deg(&t) <= 2.0, "true {:?}", t.true_deg);
    // Both links' angles came from their visible areas.
    assert!(
        t.area_pixels.iter().all(|&n| n > 500),
        "{:?}",
        t.area_pixels
    );
}

#[test]
fn a_push_that_slides_the_object_makes_the_loop_push_the_other_link() {
    let t = task("stapler", 8, &TaskParams::default());
    assert!(t.switched_link);
    assert!(t.reached, "{:?}", t.reason);
    assert!(error_from_truth_deg(&t) <= 2.0, "true {:?}", t.true_deg);
}

#[test]
fn a_change_of_exposure_does_not_hide_the_links_areas() {
    let t = task("scissors", 23, &TaskParams::default());
    assert!(
        t.area_pixels.iter().all(|&n| n > 500),
        "{:?}",
        t.area_pixels
    );
    assert!(error_from_truth_deg(&t) <= 2.0, "true {:?}", t.true_deg);
}

#[test]
fn an_object_pushed_out_of_view_is_reported_not_reached() {
    // Stapler 25 lies at the image's corner; after the first push most of one link and the pivot
    // are out of view. Measured on what is left, the angle would read 90° while the truth is 85°.
    let t = task("stapler", 25, &TaskParams::default());
    assert!(!t.reached);
    let reason = t.reason.unwrap_or_default();
    assert!(reason.contains("leaving the view"), "{reason}");
}
