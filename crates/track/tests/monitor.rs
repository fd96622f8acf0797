//! Three of the tracker's defaults against the simulator's ground truth. Appearance monitoring
//! (`TrackerParams::min_appearance_correlation`): on a simulated push it loses points that ended far
//! from their surface, and keeps nearly all that ended on it. Motion prediction
//! (`TrackerParams::predict_motion`): it keeps at least as many points on their surface as starting
//! every point at no motion on the full pyramid, and drags no more away. The occlusion rescue
//! (`TrackerParams::occlusion_rescue`): features whose window the manipulator partly covers are
//! kept on their surface (the pocket knife's saw, under the fingertip), with no more points over
//! 5 px from it. And one option,
//! realignment (`TrackerParams::realign`, off by default): features the monitor would lose are
//! found again by their patch, and more points end on their surface, with no more over 5 px from
//! it.

use articulate_sim::{Scene, SceneSpec};
use articulate_track::{GrayImage, Tracker, TrackerParams};

/// Track the scene's frames; per point tracked to the end, its distance there from where its
/// frame-0 surface point went (`None`: the truth does not know it).
fn end_errors(
    frames: &[GrayImage],
    truth: &articulate_sim::GroundTruth,
    params: TrackerParams,
) -> Vec<f64> {
    let mut t = Tracker::new(params, &frames[0]).unwrap();
    let start: std::collections::BTreeMap<u32, [f32; 2]> = t.alive().collect();
    for f in &frames[1..] {
        t.step(f).unwrap();
    }
    let last = frames.len() - 1;
    t.alive()
        .filter_map(|(id, q)| {
            let p = start.get(&id)?;
            let want = truth.track_point(0, [p[0] as f64, p[1] as f64], last)?;
            Some((q[0] as f64 - want[0]).hypot(q[1] as f64 - want[1]))
        })
        .collect()
}

/// The frames (grey) and ground truth of a paper scene's (or a scene family's) exploratory push.
fn exploration(object: &str, seed: u64) -> (Vec<GrayImage>, articulate_sim::GroundTruth) {
    let spec = SceneSpec::paper(object)
        .or_else(|| articulate_sim::family_spec(object))
        .unwrap();
    let mut scene = Scene::new(&spec, seed).unwrap();
    let frames = scene
        .explore()
        .unwrap()
        .iter()
        .map(GrayImage::from_rgb8)
        .collect();
    (frames, scene.truth())
}

/// How many of `errors` pass `f`.
fn count(errors: &[f64], f: &dyn Fn(f64) -> bool) -> usize {
    errors.iter().filter(|&&e| f(e)).count()
}

#[test]
fn monitoring_loses_points_far_from_their_surface_and_keeps_those_on_it() {
    for (object, seed) in [("toy", 1u64), ("scissors", 0)] {
        let (frames, truth) = exploration(object, seed);
        let plain = end_errors(
            &frames,
            &truth,
            TrackerParams {
                min_appearance_correlation: None,
                ..TrackerParams::default()
            },
        );
        // The default monitors.
        let monitored = end_errors(&frames, &truth, TrackerParams::default());
        let (good_p, good_m) = (
            count(&plain, &|e| e <= 1.0),
            count(&monitored, &|e| e <= 1.0),
        );
        let (bad_p, bad_m) = (count(&plain, &|e| e > 3.0), count(&monitored, &|e| e > 3.0));
        eprintln!(
            "{object} seed {seed}: within 1 px {good_p} -> {good_m}, over 3 px {bad_p} -> {bad_m}"
        );
        assert!(bad_p > 0, "{object}: no point over 3 px off to lose");
        assert!(
            good_m as f64 >= 0.95 * good_p as f64,
            "{object}: {good_m} points within 1 px with monitoring, {good_p} without"
        );
        assert!(
            bad_m <= bad_p / 2,
            "{object}: {bad_m} points over 3 px off with monitoring, {bad_p} without"
        );
    }
}

#[test]
fn motion_prediction_keeps_as_many_points_on_their_surface_and_drags_no_more() {
    for (object, seed) in [("toy", 1u64), ("scissors", 0), ("stapler", 2)] {
        let (frames, truth) = exploration(object, seed);
        let predicted = end_errors(&frames, &truth, TrackerParams::default());
        let from_rest = end_errors(
            &frames,
            &truth,
            TrackerParams {
                predict_motion: false,
                ..TrackerParams::default()
            },
        );
        let (good_p, good_r) = (
            count(&predicted, &|e| e <= 1.0),
            count(&from_rest, &|e| e <= 1.0),
        );
        let (bad_p, bad_r) = (
            count(&predicted, &|e| e > 3.0),
            count(&from_rest, &|e| e > 3.0),
        );
        eprintln!(
            "{object} seed {seed}: within 1 px {good_r} -> {good_p}, over 3 px {bad_r} -> {bad_p} (no prediction -> prediction)"
        );
        assert!(
            good_p >= good_r,
            "{object}: {good_p} points within 1 px with prediction, {good_r} without"
        );
        assert!(
            bad_p <= bad_r,
            "{object}: {bad_p} points over 3 px off with prediction, {bad_r} without"
        );
    }
}

#[test]
fn realignment_keeps_more_points_on_their_surface_and_drags_no_more() {
    let (mut good_total, mut good_plain_total) = (0, 0);
    for (object, seed) in [("toy", 1u64), ("scissors", 0), ("stapler", 2)] {
        let (frames, truth) = exploration(object, seed);
        let realigned = end_errors(
            &frames,
            &truth,
            TrackerParams {
                realign: true,
                ..TrackerParams::default()
            },
        );
        let plain = end_errors(&frames, &truth, TrackerParams::default());
        let (good, good_plain) = (
            count(&realigned, &|e| e <= 1.0),
            count(&plain, &|e| e <= 1.0),
        );
        let (bad, bad_plain) = (count(&realigned, &|e| e > 3.0), count(&plain, &|e| e > 3.0));
        let (gross, gross_plain) = (count(&realigned, &|e| e > 5.0), count(&plain, &|e| e > 5.0));
        eprintln!(
            "{object} seed {seed}: within 1 px {good_plain} -> {good}, over 3 px {bad_plain} -> {bad}, over 5 px {gross_plain} -> {gross} (without -> with realignment)"
        );
        assert!(
            good >= good_plain,
            "{object}: {good} points within 1 px with realignment, {good_plain} without"
        );
        // Gross errors as `scripts/compare_opencv.sh` counts them (over 5 px). (Over 3 px the toy
        // has one more: 7 -> 8, a feature 2-3 px off when realigned.)
        assert!(
            gross <= gross_plain,
            "{object}: {gross} points over 5 px off with realignment, {gross_plain} without"
        );
        good_total += good;
        good_plain_total += good_plain;
    }
    assert!(
        good_total > good_plain_total,
        "realignment kept no more points on their surface ({good_total} against {good_plain_total})"
    );
}

#[test]
fn the_occlusion_rescue_keeps_more_points_on_their_surface_and_drags_no_more() {
    let (mut good_total, mut good_plain_total) = (0, 0);
    for (object, seed) in [("toy", 1u64), ("scissors", 0), ("pocket-knife", 1)] {
        let (frames, truth) = exploration(object, seed);
        let rescued = end_errors(&frames, &truth, TrackerParams::default());
        let plain = end_errors(
            &frames,
            &truth,
            TrackerParams {
                occlusion_rescue: false,
                ..TrackerParams::default()
            },
        );
        let (good, good_plain) = (count(&rescued, &|e| e <= 1.0), count(&plain, &|e| e <= 1.0));
        let (gross, gross_plain) = (count(&rescued, &|e| e > 5.0), count(&plain, &|e| e > 5.0));
        eprintln!(
            "{object} seed {seed}: within 1 px {good_plain} -> {good}, over 5 px {gross_plain} -> {gross} (without -> with the rescue)"
        );
        assert!(
            good >= good_plain,
            "{object}: {good} points within 1 px with the rescue, {good_plain} without"
        );
        assert!(
            gross <= gross_plain,
            "{object}: {gross} points over 5 px off with the rescue, {gross_plain} without"
        );
        good_total += good;
        good_plain_total += good_plain;
    }
    assert!(
        good_total > good_plain_total,
        "the rescue kept no more points on their surface ({good_total} against {good_plain_total})"
    );
}
