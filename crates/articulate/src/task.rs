//! The paper's task in closed loop: bring a revolute joint to a target angle between its links
//! (Katz & Brock 2008, §III-D and Fig. 6: "forming a 90° angle between the links").
//!
//! From the learned model the robot knows the two bodies, the pivot, and which body is the root.
//! Each round it measures the current angle from the bodies' features, plans a push on the other
//! body ([`articulate_plan::plan_revolute`]), executes it in the scene, tracks the body features
//! through the push frames, updates the bodies' poses from their tracked features, and stops when
//! the measured angle is within tolerance, or reports why it cannot go on.

use articulate_plan::{
    link_angle, plan_revolute, plan_revolute_shaped, rigid_fit, rotate_about, PlanParams, Push,
    Rigid2,
};
use articulate_sim::{GroundTruth, Scene};
use articulate_track::{GrayImage, Tracker, TrackerParams};
use image::RgbImage;
use serde::Serialize;

use crate::cli::CliError;
use crate::link_area::{link_areas, AreaParams};
use articulate_joints::JointSet;
use articulate_model::Model;

/// Closed-loop parameters.
#[derive(Clone, Debug, Serialize)]
pub struct TaskParams {
    /// Stop when the measured angle is this close to the target (radians).
    pub tolerance_rad: f64,
    /// Most push rounds before giving up.
    pub max_rounds: u32,
    /// Frames rendered per push (the push is tracked through them).
    pub frames_per_push: usize,
    /// Frames in which the manipulator withdraws after each push, so the next measurement sees the
    /// link it occluded.
    pub withdraw_frames: usize,
    /// Fewest tracked features per body to re-estimate its pose.
    pub min_features: usize,
    /// Contacts tried for one push: when the fingertip would miss the link, the next-nearest
    /// feature of the pushed body is tried.
    pub contact_attempts: u32,
    /// A push of at least 4 tolerances stalled when the joint turned, in the commanded direction,
    /// by less than this fraction of the commanded rotation (the push moved the object, or
    /// nothing, without turning the joint); the loop then pushes the other link (and gives up
    /// when both stall in turn).
    pub stall_fraction: f64,
    /// Planner parameters.
    pub plan: PlanParams,
    /// How the links' visible areas are found, for the angle between the links; `None` measures
    /// the angle on the bodies' features alone.
    pub area: Option<AreaParams>,
}

impl Default for TaskParams {
    fn default() -> Self {
        TaskParams {
            tolerance_rad: 0.3f64.to_radians(),
            max_rounds: 10,
            frames_per_push: 12,
            withdraw_frames: 6,
            min_features: 1,
            stall_fraction: 0.25,
            contact_attempts: 3,
            plan: PlanParams::default(),
            area: Some(AreaParams::default()),
        }
    }
}

/// Outcome of the task.
#[derive(Clone, Debug, Serialize)]
pub struct TaskOutcome {
    /// Target angle between the links, degrees.
    pub target_deg: f64,
    /// Angle measured by the robot from its features at the end, degrees.
    pub measured_deg: f64,
    /// The true angle at the end (ground truth, same definition on the links' whole area), degrees.
    pub true_deg: Option<f64>,
    /// The true joint value at the end, degrees (0 = closed for the simulator's tools).
    pub joint_value_deg: Option<f64>,
    /// Angle at the start (measured), degrees.
    pub start_deg: f64,
    /// Pushes executed.
    pub pushes: Vec<Push>,
    /// Whether the robot believes it reached the target.
    pub reached: bool,
    /// Why it stopped, when not reached.
    pub reason: Option<String>,
    /// Pushes whose effect could not be measured (the manipulator covered the pushed body), taken
    /// as commanded.
    pub open_loop_pushes: u32,
    /// Pixels of the visible area found for the root and the pushed link at the end (0: the angle
    /// on that link was measured on its features).
    pub area_pixels: [u32; 2],
    /// Whether the loop ended pushing the model's root-side link (a push of the other one moved
    /// the object without turning the joint).
    pub switched_link: bool,
    /// All frames of the task (for pictures).
    #[serde(skip)]
    pub frames: Vec<RgbImage>,
}

impl TaskOutcome {
    /// A task that could not start.
    pub fn failed(target_rad: f64, reason: String) -> Self {
        TaskOutcome {
            target_deg: target_rad.to_degrees(),
            measured_deg: f64::NAN,
            true_deg: None,
            joint_value_deg: None,
            start_deg: f64::NAN,
            pushes: Vec::new(),
            open_loop_pushes: 0,
            area_pixels: [0, 0],
            switched_link: false,
            reached: false,
            reason: Some(reason),
            frames: Vec::new(),
        }
    }
}

/// The revolute joint to act on, and its bodies as (root side, pushed side).
pub fn choose_joint(model: &Model) -> Option<(u32, u32, u32)> {
    let model = serde_json::to_value(model).ok()?;
    let joints = model["joints"].as_array()?;
    let j = joints
        .iter()
        .filter(|j| j["kind"] == "revolute")
        .max_by(|a, b| {
            a["confidence"]
                .as_f64()
                .unwrap_or(0.0)
                .total_cmp(&b["confidence"].as_f64().unwrap_or(0.0))
        })?;
    let id = j["id"].as_u64()? as u32;
    let a = j["bodies"][0].as_u64()? as u32;
    let b = j["bodies"][1].as_u64()? as u32;
    // The root of the object stays; push the other body.
    let root = model["objects"].as_array()?.iter().find_map(|o| {
        let bodies: Vec<u64> = o["bodies"]
            .as_array()?
            .iter()
            .filter_map(|v| v.as_u64())
            .collect();
        if bodies.contains(&(a as u64)) {
            o["root"]
                .as_u64()
                .or_else(|| o["root_body"].as_u64())
                .or(Some(a as u64))
        } else {
            None
        }
    });
    if root == Some(b as u64) {
        Some((id, b, a))
    } else {
        Some((id, a, b))
    }
}

fn body_points(joints: &JointSet, body: u32, frame: usize) -> Vec<[f64; 2]> {
    let g = &joints.bodies.graph;
    joints.bodies.bodies[body as usize]
        .vertices
        .iter()
        .map(|&v| {
            let p = g.features[v as usize].positions[frame];
            [p[0] as f64, p[1] as f64]
        })
        .collect()
}

/// Dense samples of a link's area in `frame` (for the true angle).
pub fn true_link_points(truth: &GroundTruth, link: usize, frame: usize) -> Vec<[f64; 2]> {
    let l = &truth.links[link];
    let Some(pose) = l.poses.get(frame) else {
        return Vec::new();
    };
    let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
    for loops in &l.parts {
        for poly in loops {
            for p in poly {
                for k in 0..2 {
                    lo[k] = lo[k].min(p[k]);
                    hi[k] = hi[k].max(p[k]);
                }
            }
        }
    }
    let step = 1.0;
    let mut out = Vec::new();
    let mut y = lo[1];
    while y <= hi[1] {
        let mut x = lo[0];
        while x <= hi[0] {
            if l.contains_local([x, y]) {
                out.push(pose.apply([x, y]));
            }
            x += step;
        }
        y += step;
    }
    out
}

/// The true angle between two links at a joint in `frame`, by the same definition the robot uses.
pub fn true_angle(truth: &GroundTruth, joint: usize, frame: usize) -> Option<f64> {
    let j = truth.joints.get(joint)?;
    let pivot = *j.positions.get(frame)?;
    let a = true_link_points(truth, j.parent, frame);
    let b = true_link_points(truth, j.child, frame);
    link_angle(&a, &b, pivot).ok()
}

fn gray(img: &RgbImage) -> GrayImage {
    GrayImage::from_rgb8(img)
}

/// Run the closed loop on `scene`, which has just recorded the exploration `out` was learned from.
/// The state of the revolute joint the task acts on, at the last frame of the learned scene: the
/// root body's and the pushed body's feature positions and the pivot.
pub struct JointState {
    /// Root-side body features, image pixels.
    pub root_points: Vec<[f64; 2]>,
    /// Pushed body features.
    pub pushed_points: Vec<[f64; 2]>,
    /// Pivot now.
    pub pivot: [f64; 2],
    /// The root-side body features in the first frame, in the order of `root_points`.
    pub root_points_first: Vec<[f64; 2]>,
    /// The pushed body features in the first frame.
    pub pushed_points_first: Vec<[f64; 2]>,
}

/// The links' areas found so far, in the first frame's coordinates: for each cell of
/// [`AREA_CELL_PX`] pixels, in how many measurements it was found on the link.
#[derive(Clone, Debug, Default)]
pub struct AreaMemory {
    root: std::collections::BTreeMap<(i32, i32), u32>,
    pushed: std::collections::BTreeMap<(i32, i32), u32>,
    /// Measurements so far.
    rounds: u32,
}

/// Side of the cells the link areas are remembered in, pixels. Two measurements of one material
/// point land in the same cell although the motions map it to different sub-pixel places.
pub const AREA_CELL_PX: f64 = 2.0;

impl AreaMemory {
    /// Add the pixels `area` of `now`, mapped to the first frame by `now_from_first`'s inverse.
    fn add(
        cells: &mut std::collections::BTreeMap<(i32, i32), u32>,
        area: &[[f64; 2]],
        now_from_first: &Rigid2,
    ) {
        let back = now_from_first.inverse();
        let mut seen = std::collections::BTreeSet::new();
        for q in area {
            let p = back.apply(*q);
            seen.insert((
                (p[0] / AREA_CELL_PX).floor() as i32,
                (p[1] / AREA_CELL_PX).floor() as i32,
            ));
        }
        for c in seen {
            *cells.entry(c).or_insert(0) += 1;
        }
    }

    /// The cells' centres in `now`, of the cells found in at least two measurements once there
    /// were two (a plain surface over a plain board can match a wrong place once, by chance of
    /// where the link was; the link's own area is found again after the next push).
    ///
    /// (Keeping only the connected pieces that hold one of the body's features was tried: a
    /// blade's area is often apart from its features, and the scissors lost 5 trials of 30.)
    fn shape(
        &self,
        cells: &std::collections::BTreeMap<(i32, i32), u32>,
        now_from_first: &Rigid2,
    ) -> Vec<[f64; 2]> {
        let least = self.rounds.min(2);
        cells
            .iter()
            .filter(|&(_, &n)| n >= least)
            .map(|(&(x, y), _)| {
                now_from_first.apply([
                    (x as f64 + 0.5) * AREA_CELL_PX,
                    (y as f64 + 0.5) * AREA_CELL_PX,
                ])
            })
            .collect()
    }
}

/// Points standing for each link's extent, for the angle between the links.
pub struct LinkShapes {
    /// The root link's: its visible area, or its features.
    pub root: Vec<[f64; 2]>,
    /// The pushed link's.
    pub pushed: Vec<[f64; 2]>,
    /// Area pixels found for (root, pushed); 0 where the features stand for the link.
    pub area_pixels: [u32; 2],
}

/// Each link's visible area in `now` (see [`crate::link_area`]), found from the bodies' motions
/// since `first`, the first frame of the interaction, and added to what `memory` holds from
/// earlier measurements; a link whose area is too small to stand for it keeps its features.
/// `state` has the bodies' features in both frames (`*_points_first`, `*_points`, in the same
/// order), from which the motions are fitted.
pub fn link_shapes(
    first: &RgbImage,
    now: &RgbImage,
    state: &JointState,
    params: Option<&AreaParams>,
    memory: &mut AreaMemory,
) -> LinkShapes {
    let features = LinkShapes {
        root: state.root_points.clone(),
        pushed: state.pushed_points.clone(),
        area_pixels: [0, 0],
    };
    let Some(params) = params else {
        return features;
    };
    let (Some(ma), Some(mb)) = (
        robust_rigid_fit(&state.root_points_first, &state.root_points),
        robust_rigid_fit(&state.pushed_points_first, &state.pushed_points),
    ) else {
        return features;
    };
    let p = state.pivot;
    let reach = state
        .root_points
        .iter()
        .chain(&state.pushed_points)
        .map(|q| (q[0] - p[0]).hypot(q[1] - p[1]))
        .fold(0.0f64, f64::max);
    let mut areas = link_areas(
        first,
        now,
        &[ma, mb],
        p,
        params.reach_factor * reach,
        params,
    );
    let pushed_area = areas.pop().unwrap_or_default();
    let root_area = areas.pop().unwrap_or_default();
    memory.rounds += 1;
    AreaMemory::add(&mut memory.root, &root_area, &ma);
    AreaMemory::add(&mut memory.pushed, &pushed_area, &mb);
    // Cells stand for AREA_CELL_PX² pixels each.
    let least_cells = params.min_pixels as f64 / (AREA_CELL_PX * AREA_CELL_PX);
    let pick = |area: Vec<[f64; 2]>, feats: Vec<[f64; 2]>| {
        if area.len() as f64 >= least_cells {
            let n = (area.len() as f64 * AREA_CELL_PX * AREA_CELL_PX) as u32;
            (area, n)
        } else {
            (feats, 0)
        }
    };
    let (root, na) = pick(memory.shape(&memory.root, &ma), features.root);
    let (pushed, nb) = pick(memory.shape(&memory.pushed, &mb), features.pushed);
    LinkShapes {
        root,
        pushed,
        area_pixels: [na, nb],
    }
}

/// Measure the joint state at the end of the learned scene.
pub fn joint_state(joints: &JointSet, model: &Model) -> Result<JointState, CliError> {
    let (_, root, pushed) = choose_joint(model)
        .ok_or_else(|| CliError::Input("the model has no revolute joint to act on".into()))?;
    let model = serde_json::to_value(model).map_err(CliError::input)?;
    let joint = model["joints"]
        .as_array()
        .and_then(|js| {
            js.iter().find(|j| {
                let b = [j["bodies"][0].as_u64(), j["bodies"][1].as_u64()];
                b == [Some(root as u64), Some(pushed as u64)]
                    || b == [Some(pushed as u64), Some(root as u64)]
            })
        })
        .cloned()
        .ok_or_else(|| CliError::Input("joint vanished from the model".into()))?;
    let pivot0 = [
        joint["position"][0].as_f64().unwrap_or(f64::NAN),
        joint["position"][1].as_f64().unwrap_or(f64::NAN),
    ];
    let last = joints.bodies.graph.frames as usize - 1;
    let a_now = body_points(joints, root, last);
    let b_now = body_points(joints, pushed, last);
    // The pivot moves with the root body: map it from frame 0 to now.
    let a_first = body_points(joints, root, 0);
    let fit = rigid_fit(&a_first, &a_now).map_err(CliError::input)?;
    Ok(JointState {
        pivot: fit.apply(pivot0),
        root_points: a_now,
        pushed_points: b_now,
        root_points_first: a_first,
        pushed_points_first: body_points(joints, pushed, 0),
    })
}

/// Plan the first push toward `target_rad` from a learned scene (no execution).
pub fn plan_from_learned(
    joints: &JointSet,
    model: &Model,
    target_rad: f64,
) -> Result<Push, CliError> {
    let s = joint_state(joints, model)?;
    plan_revolute(
        &s.root_points,
        &s.pushed_points,
        s.pivot,
        target_rad,
        &PlanParams::default(),
    )
    .map_err(CliError::input)
}

/// The link the manipulator touches at `contact` in frame `k`: the one under it, or, since the
/// fingertip has a radius and a contact on a feature at the link's outline may fall just off it,
/// one within 3 px.
pub fn link_touched(truth: &GroundTruth, k: usize, contact: [f64; 2]) -> Option<usize> {
    let near = [[0.0, 0.0], [3.0, 0.0], [-3.0, 0.0], [0.0, 3.0], [0.0, -3.0]];
    near.iter()
        .find_map(|d| truth.link_under(k, contact[0] + d[0], contact[1] + d[1]))
}

/// Run the closed loop on `scene`, which has just recorded the exploration the model was learned
/// from; `first_frame` is that exploration's first frame (the links' areas are found from their
/// motion since).
pub fn reach_angle(
    scene: &mut Scene,
    first_frame: &RgbImage,
    joints: &JointSet,
    model: &Model,
    target_rad: f64,
    params: &TaskParams,
) -> Result<TaskOutcome, CliError> {
    let mut state = joint_state(joints, model)?;
    let mut pushes = Vec::new();
    let mut open_loop_pushes = 0u32;
    let mut reason = None;
    // Clear the view before measuring and pushing.
    let mut frames_all = scene.withdraw(params.withdraw_frames);
    let mut last_frame = frames_all
        .last()
        .cloned()
        .unwrap_or_else(|| scene.render_current());
    let area = params.area.as_ref();
    let mut memory = AreaMemory::default();
    let mut shapes = link_shapes(first_frame, &last_frame, &state, area, &mut memory);
    let start = link_angle(&shapes.root, &shapes.pushed, state.pivot).map_err(CliError::input)?;
    let track_params = TrackerParams {
        redetect: false,
        ..TrackerParams::default()
    };
    let mut reached = false;
    // Whether the roles of the two links are exchanged (after a push that did not turn the joint).
    let mut swapped = false;
    let mut stalled_last = false;
    for _round in 0..params.max_rounds {
        let push = match plan_revolute_shaped(
            &state.root_points,
            &state.pushed_points,
            &shapes.root,
            &shapes.pushed,
            state.pivot,
            target_rad,
            &params.plan,
        ) {
            Ok(p) => p,
            Err(e) => {
                reason = Some(format!("planning failed: {e}"));
                break;
            }
        };
        if push.displacement.abs() <= params.tolerance_rad {
            // Measured, or predicted after an open-loop push (`open_loop_pushes` says which).
            reached = true;
            break;
        }
        // The manipulator touches whichever link is under the contact point. A contact that
        // misses the link (a feature at the outline, or one whose predicted place drifted off the
        // link) would move nothing: the next-nearest feature is tried instead.
        let truth = scene.truth();
        let k = truth.frame_count - 1;
        let mut push = push;
        let mut candidates = state.pushed_points.clone();
        let mut touched = None;
        for attempt in 0..params.contact_attempts.max(1) {
            if attempt > 0 {
                match plan_revolute_shaped(
                    &state.root_points,
                    &candidates,
                    &shapes.root,
                    &shapes.pushed,
                    state.pivot,
                    target_rad,
                    &params.plan,
                ) {
                    Ok(p) => push = p,
                    Err(_) => break,
                }
            }
            let feature = push.contact;
            // A feature is a corner, often on the link's outline (a finger ring's inner rim):
            // the fingertip goes to the middle of the visible area around it.
            if shapes.area_pixels[1] > 0 {
                push.contact = onto_area(push.contact, &shapes.pushed, AREA_CELL_PX * 2.0);
            }
            // (The fingertip itself may be resting there: look under it.)
            touched = link_touched(&truth, k, push.contact);
            if touched.is_some() {
                break;
            }
            candidates.retain(|p| *p != feature);
            if candidates.len() < 2 {
                break;
            }
        }
        let Some(link) = touched else {
            reason = Some("the planned contact point is not on a link".into());
            break;
        };
        let new_frames = scene
            .push(
                link,
                push.contact,
                push.direction,
                push.length_px,
                params.frames_per_push,
            )
            .map_err(CliError::input)?;
        pushes.push(push);
        // Track the two bodies' features through the push.
        let (a_now, b_now, pivot) = (&state.root_points, &state.pushed_points, state.pivot);
        // Points the rigid prediction puts out of view are not tracked; they follow their body.
        let (seeded, starts): (Vec<u32>, Vec<[f32; 2]>) = a_now
            .iter()
            .chain(b_now)
            .map(|p| [p[0] as f32, p[1] as f32])
            .enumerate()
            .filter(|(_, p)| in_view([p[0] as f64, p[1] as f64], &last_frame))
            .map(|(i, p)| (i as u32, p))
            .unzip();
        let mut tracker = Tracker::with_points(track_params.clone(), &gray(&last_frame), &starts)
            .map_err(CliError::input)?;
        for f in &new_frames {
            tracker.step(&gray(f)).map_err(CliError::input)?;
        }
        let alive: std::collections::BTreeMap<u32, [f32; 2]> = tracker
            .alive()
            .map(|(id, p)| (seeded[id as usize], p))
            .collect();
        let na = a_now.len();
        let pairs = |pts: &[[f64; 2]], offset: usize| -> (Vec<[f64; 2]>, Vec<[f64; 2]>) {
            pts.iter()
                .enumerate()
                .filter_map(|(i, p)| {
                    alive
                        .get(&((offset + i) as u32))
                        .map(|q| (*p, [q[0] as f64, q[1] as f64]))
                })
                .unzip()
        };
        // The held body: a rigid fit from its surviving features (a translation from one, no
        // motion from none: it is held by friction and the joint).
        let (sa, da) = pairs(a_now, 0);
        let ta = match sa.len() {
            0 => articulate_plan::Rigid2 {
                theta: 0.0,
                t: [0.0, 0.0],
            },
            1 => articulate_plan::Rigid2 {
                theta: 0.0,
                t: [da[0][0] - sa[0][0], da[0][1] - sa[0][1]],
            },
            _ => robust_rigid_fit(&sa, &da).unwrap_or(articulate_plan::Rigid2 {
                theta: 0.0,
                t: [0.0, 0.0],
            }),
        };
        // The pushed body moves relative to the held one about the pivot only (the learned joint),
        // so each surviving feature measures the joint's rotation; the median resists outliers.
        let (sb, db) = pairs(b_now, na);
        let new_pivot = ta.apply(pivot);
        let mut turns: Vec<f64> = sb
            .iter()
            .zip(&db)
            .map(|(p, q)| {
                let c = ta.apply(*p);
                let a0 = (c[1] - new_pivot[1]).atan2(c[0] - new_pivot[0]);
                let a1 = (q[1] - new_pivot[1]).atan2(q[0] - new_pivot[0]);
                (a1 - a0 + std::f64::consts::PI).rem_euclid(2.0 * std::f64::consts::PI)
                    - std::f64::consts::PI
            })
            .collect();
        let commanded = pushes.last().map_or(0.0, |p: &Push| p.rotation);
        let (turn, stalled) = if turns.len() < params.min_features.min(b_now.len()) {
            // The manipulator covered the whole pushed body: take the commanded rotation (open
            // loop for this push); the next push re-measures from freshly seeded features.
            open_loop_pushes += 1;
            (commanded, false)
        } else {
            turns.sort_by(|x, y| x.total_cmp(y));
            let turn = turns[turns.len() / 2];
            // Only a clear command tells a stall from tracking noise near the target (4
            // tolerances); a turn against the command is no progress either.
            let clear = commanded.abs() >= 4.0 * params.tolerance_rad;
            (
                turn,
                clear && turn * commanded.signum() < params.stall_fraction * commanded.abs(),
            )
        };
        let a_new: Vec<[f64; 2]> = a_now.iter().map(|&p| ta.apply(p)).collect();
        let b_new: Vec<[f64; 2]> = b_now
            .iter()
            .map(|&p| rotate_about(ta.apply(p), new_pivot, turn))
            .collect();
        state.root_points = a_new;
        state.pushed_points = b_new;
        state.pivot = new_pivot;
        frames_all.extend(new_frames);
        // Every body point (also those the manipulator covered) is predicted by its body's rigid
        // motion and tracked afresh from the next clear frame.
        let back = scene.withdraw(params.withdraw_frames);
        if let Some(f) = back.last().or(frames_all.last()) {
            last_frame = f.clone();
        }
        frames_all.extend(back);
        if stalled {
            // The push moved the object without turning the joint: that link is held by more
            // than the joint (the object's heavy part, or a joint limit). Push the other side.
            if stalled_last {
                reason = Some(
                    "the joint does not turn when either link is pushed (joint limit?)".into(),
                );
                break;
            }
            std::mem::swap(&mut state.root_points, &mut state.pushed_points);
            std::mem::swap(&mut state.root_points_first, &mut state.pushed_points_first);
            std::mem::swap(&mut memory.root, &mut memory.pushed);
            swapped = !swapped;
        }
        stalled_last = stalled;
        shapes = link_shapes(first_frame, &last_frame, &state, area, &mut memory);
        // The angle is measured on what the camera sees: once the pivot or most of a link has
        // left the view, the measurement no longer stands for the links.
        let mostly_inside = |pts: &[[f64; 2]]| {
            2 * pts.iter().filter(|p| in_view(**p, &last_frame)).count() > pts.len()
        };
        if !in_view(state.pivot, &last_frame)
            || !mostly_inside(&state.root_points)
            || !mostly_inside(&state.pushed_points)
        {
            reason = Some(
                "the object is leaving the view (the pivot or most of a link is out of the image)"
                    .into(),
            );
            break;
        }
    }
    if !reached && reason.is_none() {
        reason = Some(format!(
            "not within tolerance after {} pushes (joint limit?)",
            params.max_rounds
        ));
    }
    let measured =
        link_angle(&shapes.root, &shapes.pushed, state.pivot).map_err(CliError::input)?;
    let truth = scene.truth();
    // The true joint: the one whose links lie under the two bodies' features now.
    let k = truth.frame_count - 1;
    let la = majority_link(&truth, k, &state.root_points);
    let lb = majority_link(&truth, k, &state.pushed_points);
    // The true angle: the same definition (principal axes about the pivot) on the links' whole
    // area; and the joint value (0 = closed for the simulator's tools).
    let joint = truth.joints.iter().position(|j| {
        (Some(j.parent), Some(j.child)) == (la, lb) || (Some(j.parent), Some(j.child)) == (lb, la)
    });
    let true_deg = joint
        .and_then(|j| true_angle(&truth, j, k))
        .map(f64::to_degrees);
    let joint_value_deg = joint
        .and_then(|j| truth.joints[j].values.get(k))
        .map(|v| v.to_degrees());
    Ok(TaskOutcome {
        target_deg: target_rad.to_degrees(),
        measured_deg: measured.to_degrees(),
        true_deg,
        joint_value_deg,
        start_deg: start.to_degrees(),
        pushes,
        open_loop_pushes,
        area_pixels: shapes.area_pixels,
        switched_link: swapped,
        reached,
        reason: if reached { None } else { reason },
        frames: frames_all,
    })
}

/// Whether `p` lies in `img` (pixel centres from 0 to size - 1), as the tracker accepts seeds.
fn in_view(p: [f64; 2], img: &RgbImage) -> bool {
    p[0] >= 0.0
        && p[1] >= 0.0
        && p[0] <= img.width() as f64 - 1.0
        && p[1] <= img.height() as f64 - 1.0
}

/// The centroid of the points of `area` within `radius` of `p` (`p` itself when none is).
fn onto_area(p: [f64; 2], area: &[[f64; 2]], radius: f64) -> [f64; 2] {
    let near: Vec<&[f64; 2]> = area
        .iter()
        .filter(|q| (q[0] - p[0]).hypot(q[1] - p[1]) <= radius)
        .collect();
    if near.is_empty() {
        return p;
    }
    let n = near.len() as f64;
    [
        near.iter().map(|q| q[0]).sum::<f64>() / n,
        near.iter().map(|q| q[1]).sum::<f64>() / n,
    ]
}

fn majority_link(truth: &GroundTruth, frame: usize, pts: &[[f64; 2]]) -> Option<usize> {
    let mut count = std::collections::BTreeMap::new();
    for p in pts {
        if let Some(l) = truth.link_at(frame, p[0], p[1]) {
            *count.entry(l).or_insert(0usize) += 1;
        }
    }
    count
        .into_iter()
        .max_by_key(|&(l, n)| (n, std::cmp::Reverse(l)))
        .map(|(l, _)| l)
}

/// Rigid fit that drops features whose residual is far above the median (features that slid onto
/// the manipulator or the other link), then refits.
pub fn robust_rigid_fit(src: &[[f64; 2]], dst: &[[f64; 2]]) -> Option<articulate_plan::Rigid2> {
    let t = rigid_fit(src, dst).ok()?;
    let res: Vec<f64> = src
        .iter()
        .zip(dst)
        .map(|(p, q)| {
            let r = t.apply(*p);
            (r[0] - q[0]).hypot(r[1] - q[1])
        })
        .collect();
    let mut sorted = res.clone();
    sorted.sort_by(|a, b| a.total_cmp(b));
    let med = sorted[sorted.len() / 2];
    let cut = (3.0 * med).max(0.5);
    let (s2, d2): (Vec<_>, Vec<_>) = src
        .iter()
        .zip(dst)
        .zip(&res)
        .filter(|(_, &r)| r <= cut)
        .map(|((p, q), _)| (*p, *q))
        .unzip();
    if s2.len() < 2 {
        return Some(t);
    }
    rigid_fit(&s2, &d2).ok()
}
