//! The paper's task in closed loop: bring a revolute joint to a target angle between its links
//! (Katz & Brock 2008, §III-D and Fig. 6: "forming a 90° angle between the links"), or a
//! prismatic joint to a target slide.
//!
//! From the learned model the robot knows the two bodies, the pivot (or the axis), and which body
//! is the root. Each round it measures the current configuration (the angle on the links' visible
//! areas, [`reach_angle`]; the slide on the bodies' features, [`reach_slide`]), plans a push on
//! the other body ([`articulate_plan::plan_revolute_shaped`], [`articulate_plan::plan_prismatic`]),
//! executes it in the scene, tracks the body features through the push frames, updates the bodies'
//! poses from their tracked features, and stops when the measured configuration is within
//! tolerance, or reports why it cannot go on.

use articulate_plan::{
    centroid, link_angle, plan_revolute, plan_revolute_shaped, plan_turn, rigid_fit, rotate_about,
    PlanParams, Push, Rigid2,
};
use articulate_sim::{GroundTruth, Scene};
use articulate_track::{GrayImage, Tracker, TrackerParams};
use image::RgbImage;
use serde::Serialize;

use crate::cli::CliError;
use crate::link_area::{board_like, link_areas, AreaParams};
use articulate_joints::JointSet;
use articulate_model::Model;

/// Closed-loop parameters.
#[derive(Clone, Debug, Serialize)]
pub struct TaskParams {
    /// Stop when the measured angle is this close to the target (radians).
    pub tolerance_rad: f64,
    /// Stop when the measured slide of a prismatic joint is this close to the target (pixels).
    pub tolerance_px: f64,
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
    /// A push with a clear command (at least 4 tolerances for an angle, 2 for a slide, which is
    /// measured to a tenth of a pixel) stalled when the joint turned (or slid), in the commanded
    /// direction, by less than this fraction of the command (the push moved the object, or
    /// nothing, without moving the joint); the loop then pushes the other link (and gives up when
    /// both stall in turn; a slide first tries another contact on the same link).
    pub stall_fraction: f64,
    /// A revolute push is unsafe when it would take at least one in this many of a link's
    /// features out of the view (turning the link out, or, if it stalls, dragging the object
    /// along by the push's length); the loop then pushes the other link, if its push is safe.
    /// `None` (or 0) always pushes the link the model and the stalls choose.
    pub view_fraction: Option<u32>,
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
            tolerance_px: 0.5,
            max_rounds: 10,
            frames_per_push: 12,
            withdraw_frames: 6,
            min_features: 1,
            stall_fraction: 0.25,
            contact_attempts: 3,
            view_fraction: Some(10),
            plan: PlanParams::default(),
            area: Some(AreaParams::default()),
        }
    }
}

/// What the task brings a joint to.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub enum Target {
    /// The angle between the links of the model's most confident revolute joint, radians.
    Angle(f64),
    /// The slide of the model's most confident prismatic joint: the child body's displacement
    /// relative to its parent along the joint's axis, since the first frame of the learned
    /// recording, pixels (the model's joint value, whose observed range is the joint's
    /// `lower..upper`). `None`: the middle of that observed range.
    Slide(Option<f64>),
    /// The turn of a revolute joint: its child's rotation relative to its parent since the first
    /// frame of the learned recording, radians (the model's joint variable, whose observed range
    /// is the joint's `lower..upper`). Measured on the bodies' features alone, so it also holds
    /// for a link whose visible area does not stand for it (a base).
    Turn(f64),
}

impl Target {
    /// `"revolute"` or `"prismatic"`: the kind of joint the target is for.
    pub fn joint_kind(&self) -> &'static str {
        match self {
            Target::Angle(_) | Target::Turn(_) => "revolute",
            Target::Slide(_) => "prismatic",
        }
    }

    /// What the figures measure: `"angle"` (between the links), `"turn"` (of the joint) or
    /// `"slide"`.
    pub fn measure(&self) -> &'static str {
        match self {
            Target::Angle(_) => "angle",
            Target::Turn(_) => "turn",
            Target::Slide(_) => "slide",
        }
    }

    /// The unit of the outcome's figures: `"deg"` or `"px"`.
    pub fn unit(&self) -> &'static str {
        match self {
            Target::Angle(_) | Target::Turn(_) => "deg",
            Target::Slide(_) => "px",
        }
    }
}

/// Outcome of the task. The configuration figures (`target`, `measured`, `true_value`, `start`)
/// are in `unit`: degrees for the angle between the links of a revolute joint, pixels for the
/// slide of a prismatic one.
#[derive(Clone, Debug, Serialize)]
pub struct TaskOutcome {
    /// `"revolute"` or `"prismatic"`.
    pub joint_kind: &'static str,
    /// `"deg"` or `"px"`.
    pub unit: &'static str,
    /// What the configuration is: `"angle"` between the links, the joint's `"turn"` since the
    /// first frame, or its `"slide"` ([`Target::measure`]).
    pub measure: &'static str,
    /// Target configuration.
    pub target: f64,
    /// Configuration measured by the robot at the end.
    pub measured: f64,
    /// The true configuration at the end (ground truth, by the same definition: for an angle, on
    /// the links' whole area).
    pub true_value: Option<f64>,
    /// The true joint value at the end, degrees, for a revolute joint (0 = closed for the
    /// simulator's tools).
    pub joint_value_deg: Option<f64>,
    /// Configuration at the start (measured).
    pub start: f64,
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
    /// on that link was measured on its features; always 0 for a slide).
    pub area_pixels: [u32; 2],
    /// Whether the loop ended pushing the model's root-side link (a push of the other one moved
    /// the object without moving the joint).
    pub switched_link: bool,
    /// Features the manipulator covered during a push and that were found again once it had
    /// left (the slide's loop; 0 for the angle's).
    pub rescued_features: u32,
    /// All frames of the task (for pictures).
    #[serde(skip)]
    pub frames: Vec<RgbImage>,
    /// Where the loop left the object's bodies' features (by model body id; the two it acted on
    /// as measured, the others as they moved with their side of the joint), in the order of
    /// [`Bodies::first`]; empty for a task that could not start.
    #[serde(skip)]
    pub bodies_now: BodyPoints,
    /// The two links' shapes the last angle was measured on (root side, pushed; in the last
    /// frame): the area cells' centres, or a link's features where its area was too small. Empty
    /// for a slide or a turn.
    #[serde(skip)]
    pub link_shapes: [Vec<[f64; 2]>; 2],
}

/// Features per body, by the model's body id.
pub type BodyPoints = std::collections::BTreeMap<u32, Vec<[f64; 2]>>;

/// What the robot knows of the object's bodies: each one's features in the first frame of the
/// learned scene and now, in the same order. The loops start from it and leave it where the
/// object is ([`TaskOutcome::bodies_now`]), so that the next joint of a chain starts from there.
#[derive(Clone, Debug, Default)]
pub struct Bodies {
    /// In the first frame of the learned scene.
    pub first: BodyPoints,
    /// Now.
    pub now: BodyPoints,
}

impl Bodies {
    /// At the end of the learned scene: every body of the model (the background too, which can be
    /// a joint's parent).
    pub fn learned(joints: &JointSet, model: &Model) -> Bodies {
        let last = (joints.bodies.graph.frames as usize).saturating_sub(1);
        let mut out = Bodies::default();
        for b in &model.bodies {
            if (b.id as usize) < joints.bodies.bodies.len() {
                out.first.insert(b.id, body_points(joints, b.id, 0));
                out.now.insert(b.id, body_points(joints, b.id, last));
            }
        }
        out
    }

    /// Body `body`'s features in the first frame and now.
    fn of(&self, body: u32) -> Result<Tracked, CliError> {
        match (self.first.get(&body), self.now.get(&body)) {
            (Some(f), Some(n)) => Ok((f.clone(), n.clone())),
            _ => Err(CliError::Input(format!(
                "body {body} is not one of the object's bodies"
            ))),
        }
    }

    /// The bodies `ids`, each with its features now.
    fn now_of(&self, ids: &[u32]) -> Vec<(u32, Vec<[f64; 2]>)> {
        ids.iter()
            .filter_map(|&b| self.now.get(&b).map(|p| (b, p.clone())))
            .collect()
    }
}

impl TaskOutcome {
    /// A task that could not start.
    pub fn failed(target: Target, reason: String) -> Self {
        let value = match target {
            Target::Angle(a) | Target::Turn(a) => a.to_degrees(),
            Target::Slide(d) => d.unwrap_or(f64::NAN),
        };
        TaskOutcome {
            joint_kind: target.joint_kind(),
            unit: target.unit(),
            measure: target.measure(),
            target: value,
            measured: f64::NAN,
            true_value: None,
            joint_value_deg: None,
            start: f64::NAN,
            pushes: Vec::new(),
            open_loop_pushes: 0,
            area_pixels: [0, 0],
            switched_link: false,
            rescued_features: 0,
            reached: false,
            reason: Some(reason),
            frames: Vec::new(),
            bodies_now: BodyPoints::new(),
            link_shapes: [Vec::new(), Vec::new()],
        }
    }

    /// How far the true end is from the target (degrees or pixels), when the truth scores it.
    pub fn true_error(&self) -> Option<f64> {
        self.true_value.map(|v| (v - self.target).abs())
    }
}

/// The revolute joint to act on (the model's most confident), and its bodies as (root side,
/// pushed side): its parent, toward the object's root, and its child.
pub fn choose_joint(model: &Model) -> Option<(u32, u32, u32)> {
    model
        .joints
        .iter()
        .filter(|j| j.kind == articulate_joints::JointKind::Revolute)
        .max_by(|a, b| a.confidence.total_cmp(&b.confidence))
        .map(|j| (j.id, j.parent, j.child))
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
    /// The model's ids of the root-side and the pushed body.
    pub bodies: [u32; 2],
    /// The object's other bodies (not the background), with their features now, on the root's
    /// side of the joint, which move with the root in a push, and on the pushed body's side
    /// (links beyond it in a chain), which move with it. A link's area is not taken where one of
    /// theirs is nearer.
    pub others: [Vec<(u32, Vec<[f64; 2]>)>; 2],
}

impl JointState {
    /// Exchange the two links' roles: the pushed one is held, the held one pushed.
    fn swap_roles(&mut self) {
        std::mem::swap(&mut self.root_points, &mut self.pushed_points);
        std::mem::swap(&mut self.root_points_first, &mut self.pushed_points_first);
        self.bodies.swap(0, 1);
        self.others.swap(0, 1);
    }

    /// Where the bodies are now, by id.
    fn bodies_now(&self) -> BodyPoints {
        let mut out: BodyPoints = self.others.iter().flatten().cloned().collect();
        out.insert(self.bodies[0], self.root_points.clone());
        out.insert(self.bodies[1], self.pushed_points.clone());
        out
    }
}

/// The links' areas found so far, in the first frame's coordinates: for each cell of
/// [`AREA_CELL_PX`] pixels, in how many comparisons it was found on the link (a measurement
/// compares the current frame with the first and with the last measurement's).
#[derive(Clone, Debug, Default)]
pub struct AreaMemory {
    root: std::collections::BTreeMap<(i32, i32), u32>,
    pushed: std::collections::BTreeMap<(i32, i32), u32>,
    /// Measurements so far.
    rounds: u32,
    /// The last measurement: the second reference of the next one.
    previous: Option<Measured>,
}

/// A measurement's frame and the two bodies' features in it.
#[derive(Clone, Debug)]
struct Measured {
    frame: RgbImage,
    root: Vec<[f64; 2]>,
    pushed: Vec<[f64; 2]>,
}

/// Side of the cells the link areas are remembered in, pixels. Two measurements of one material
/// point land in the same cell although the motions map it to different sub-pixel places.
pub const AREA_CELL_PX: f64 = 2.0;

impl AreaMemory {
    /// Exchange the two links' roles (see [`JointState::swap_roles`]).
    fn swap(&mut self) {
        std::mem::swap(&mut self.root, &mut self.pushed);
        if let Some(m) = &mut self.previous {
            std::mem::swap(&mut m.root, &mut m.pushed);
        }
    }

    /// Add the pixels `area` of `now` (one comparison's), mapped to the first frame by
    /// `now_from_first`'s inverse.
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

    /// The cells' centres in `now`, of the cells found in at least two comparisons once there
    /// were two measurements (a plain surface over a plain board can match a wrong place once, by
    /// chance of where the link was in the reference frame; the link's own area is found again
    /// after the next push, or against the other reference frame of the same measurement).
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

impl LinkShapes {
    /// Exchange the two links' roles (see [`JointState::swap_roles`]).
    fn swap(&mut self) {
        std::mem::swap(&mut self.root, &mut self.pushed);
        self.area_pixels.swap(0, 1);
    }
}

/// Each link's visible area in `now` (see [`crate::link_area`]), found from the bodies' motions
/// since `first`, the first frame of the interaction, and since the last measurement's frame
/// (which `memory` keeps), each comparison added to what `memory` holds from earlier ones; a
/// link whose area is too small to stand for it keeps its features. `state` has the bodies'
/// features in both frames (`*_points_first`, `*_points`, in the same order), from which the
/// motions are fitted.
///
/// Why the second reference: a part of a link that the other link covered in the first frame (a
/// blade's edge beside the pivot, under the other blade) has no first appearance to be matched
/// with, and its link's axis, without it, turns away from it. Once the links have opened it is
/// seen, and the next measurement finds it from that frame. (Every earlier measurement's frame as
/// a reference was tried: fewer trials within 2°, `docs/results.md`.)
///
/// The cells remembered are judged again in `now`: those where the board shows now
/// ([`crate::link_area::board_like`]) are left out of this measurement's areas (a cell of board
/// found twice in earlier measurements, where a link was in their reference frames, moves with
/// the link's other cells and would stay in its area for good).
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
    // The areas against the first frame, and against the last measurement's frame: what the
    // other link hid in the first frame (a blade's edge beside the pivot, under the other blade)
    // was seen there, and has moved since.
    let mut references = vec![(first, ma, mb)];
    if let Some(then) = &memory.previous {
        if let (Some(ra), Some(rb)) = (
            robust_rigid_fit(&then.root, &state.root_points),
            robust_rigid_fit(&then.pushed, &state.pushed_points),
        ) {
            references.push((&then.frame, ra, rb));
        }
    }
    let mut found: Vec<_> = references
        .into_iter()
        .map(|(reference, ra, rb)| {
            let mut areas = link_areas(
                reference,
                now,
                &[ra, rb],
                p,
                params.reach_factor * reach,
                params,
            );
            let pushed_area = areas.pop().unwrap_or_default();
            (areas.pop().unwrap_or_default(), pushed_area)
        })
        .collect();
    memory.previous = Some(Measured {
        frame: now.clone(),
        root: state.root_points.clone(),
        pushed: state.pushed_points.clone(),
    });
    // Not where another link of the object is nearer: in a chain the links beyond the pushed one
    // move with it, and their pixels match its motion too.
    let others: Vec<[f64; 2]> = state
        .others
        .iter()
        .flatten()
        .flat_map(|(_, p)| p)
        .copied()
        .collect();
    if !others.is_empty() {
        let nearest = |pts: &[[f64; 2]], q: [f64; 2]| {
            pts.iter()
                .map(|p| (p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2))
                .fold(f64::INFINITY, f64::min)
        };
        for (root_area, pushed_area) in &mut found {
            root_area.retain(|q| nearest(&state.root_points, *q) <= nearest(&others, *q));
            pushed_area.retain(|q| nearest(&state.pushed_points, *q) <= nearest(&others, *q));
        }
    }
    memory.rounds += 1;
    for (root_area, pushed_area) in &found {
        AreaMemory::add(&mut memory.root, root_area, &ma);
        AreaMemory::add(&mut memory.pushed, pushed_area, &mb);
    }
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
    // What the board shows now was not the link, whenever it was found: a ghost found twice in
    // earlier measurements (board where a link was in their reference frames) moves with the
    // link's cells, and the cells at the outline's rim are board now.
    // One judgement for both links' cells (the frames' survey is the costly part).
    let mut root_cells = memory.shape(&memory.root, &ma);
    let mut pushed_cells = memory.shape(&memory.pushed, &mb);
    let n_root = root_cells.len();
    let all = [root_cells.as_slice(), pushed_cells.as_slice()].concat();
    let board = board_like(first, now, p, params.reach_factor * reach, params, &all);
    let (root_board, pushed_board) = board.split_at(n_root.min(board.len()));
    for (cells, board) in [
        (&mut root_cells, root_board),
        (&mut pushed_cells, pushed_board),
    ] {
        let mut is_board = board.iter();
        cells.retain(|_| !is_board.next().copied().unwrap_or(false));
    }
    let (root, na) = pick(root_cells, features.root);
    let (pushed, nb) = pick(pushed_cells, features.pushed);
    LinkShapes {
        root,
        pushed,
        area_pixels: [na, nb],
    }
}

/// Measure the joint state at the end of the learned scene: the model's most confident revolute
/// joint ([`choose_joint`]).
pub fn joint_state(joints: &JointSet, model: &Model) -> Result<JointState, CliError> {
    let (id, _, _) = choose_joint(model)
        .ok_or_else(|| CliError::Input("the model has no revolute joint to act on".into()))?;
    joint_state_of(joints, model, id)
}

/// The state of the model's revolute joint `id` at the end of the learned scene, its parent body
/// as the root side.
pub fn joint_state_of(joints: &JointSet, model: &Model, id: u32) -> Result<JointState, CliError> {
    let joint = revolute_joint(model, id)?;
    check_bodies_exist(joints, joint.id, [joint.parent, joint.child])?;
    joint_state_in(model, &Bodies::learned(joints, model), id)
}

/// The model's joint `id` if it is of `kind`.
fn joint_of_kind(
    model: &Model,
    id: u32,
    kind: articulate_joints::JointKind,
) -> Result<&articulate_model::ModelJoint, CliError> {
    let name = match kind {
        articulate_joints::JointKind::Revolute => "revolute",
        _ => "prismatic",
    };
    model
        .joints
        .iter()
        .find(|j| j.id == id && j.kind == kind)
        .ok_or_else(|| CliError::Input(format!("the model has no {name} joint {id}")))
}

fn revolute_joint(model: &Model, id: u32) -> Result<&articulate_model::ModelJoint, CliError> {
    joint_of_kind(model, id, articulate_joints::JointKind::Revolute)
}

/// The state of the model's revolute joint `id` with the bodies where `bodies` has them, its
/// parent body as the root side.
pub fn joint_state_in(model: &Model, bodies: &Bodies, id: u32) -> Result<JointState, CliError> {
    let joint = revolute_joint(model, id)?;
    let (root, pushed) = (joint.parent, joint.child);
    let (a_first, a_now) = bodies.of(root)?;
    let (b_first, b_now) = bodies.of(pushed)?;
    // The pivot moves with the root body: map it from frame 0 to now.
    let fit = rigid_fit(&a_first, &a_now).map_err(CliError::input)?;
    let [root_side, pushed_side] = sides_of(model, root, pushed);
    Ok(JointState {
        pivot: fit.apply(joint.position),
        root_points: a_now,
        pushed_points: b_now,
        root_points_first: a_first,
        pushed_points_first: b_first,
        bodies: [root, pushed],
        others: [bodies.now_of(&root_side), bodies.now_of(&pushed_side)],
    })
}

fn check_bodies_exist(joints: &JointSet, joint: u32, bodies: [u32; 2]) -> Result<(), CliError> {
    let nb = joints.bodies.bodies.len();
    if bodies.iter().any(|&b| b as usize >= nb) {
        return Err(CliError::Input(format!(
            "the model's joint {joint} names bodies {} and {}; the joints hold {nb}",
            bodies[0], bodies[1]
        )));
    }
    Ok(())
}

/// The object's other bodies (not the background) on each side of the joint between `root` and
/// `pushed`: those reached from the root and from the pushed body without crossing it.
fn sides_of(model: &Model, root: u32, pushed: u32) -> [Vec<u32>; 2] {
    let background = |b: u32| model.bodies.iter().any(|x| x.id == b && x.background);
    let reach = |from: u32, not: u32| -> Vec<u32> {
        let mut seen = vec![from, not];
        let mut stack = vec![from];
        while let Some(b) = stack.pop() {
            for j in &model.joints {
                let [p, c] = j.bodies;
                let next = if p == b {
                    c
                } else if c == b {
                    p
                } else {
                    continue;
                };
                if !seen.contains(&next) && !background(next) {
                    seen.push(next);
                    stack.push(next);
                }
            }
        }
        seen.retain(|&b| b != from && b != not);
        seen
    };
    [reach(root, pushed), reach(pushed, root)]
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

/// Run the closed loop toward `target` (see [`reach_angle`] and [`reach_slide`]).
pub fn reach(
    scene: &mut Scene,
    first_frame: &RgbImage,
    joints: &JointSet,
    model: &Model,
    target: Target,
    params: &TaskParams,
) -> Result<TaskOutcome, CliError> {
    match target {
        Target::Angle(a) => reach_angle(scene, first_frame, joints, model, a, params),
        Target::Turn(t) => {
            let state = joint_state(joints, model)?;
            reach_turn_from(scene, first_frame, state, t, params)
        }
        Target::Slide(d) => reach_slide(scene, joints, model, d, params),
    }
}

/// The features the manipulator must not cover, and the contact it tries for a push: the planned
/// one, then (a contact that misses the link moves nothing, as a robot sees) the push planned on
/// the next-nearest of `candidates`, up to `attempts`. `onto` moves a contact before it is tried
/// (onto the middle of a visible area). Gives the link touched and the push.
fn place_contact(
    truth: &GroundTruth,
    first: Push,
    mut candidates: Vec<[f64; 2]>,
    attempts: u32,
    onto: impl Fn([f64; 2]) -> [f64; 2],
    mut replan: impl FnMut(&[[f64; 2]]) -> Option<Push>,
) -> Option<(usize, Push)> {
    let k = truth.frame_count - 1;
    let mut push = first;
    for attempt in 0..attempts.max(1) {
        if attempt > 0 {
            push = replan(&candidates)?;
        }
        let feature = push.contact;
        push.contact = onto(push.contact);
        // (The fingertip itself may be resting there: look under it.)
        if let Some(link) = link_touched(truth, k, push.contact) {
            return Some((link, push));
        }
        candidates.retain(|p| *p != feature);
        if candidates.len() < 2 {
            return None;
        }
    }
    None
}

/// Push at the first contact of [`place_contact`] that lands on a link, over `frames` frames:
/// the push executed and its frames, or `None` when no contact lands.
fn push_on_a_link(
    scene: &mut Scene,
    first: Push,
    candidates: Vec<[f64; 2]>,
    attempts: u32,
    onto: impl Fn([f64; 2]) -> [f64; 2],
    replan: impl FnMut(&[[f64; 2]]) -> Option<Push>,
    frames: usize,
) -> Result<Option<(Push, Vec<RgbImage>)>, CliError> {
    let truth = scene.truth();
    let Some((link, push)) = place_contact(&truth, first, candidates, attempts, onto, replan)
    else {
        return Ok(None);
    };
    let new_frames = scene
        .push(link, push.contact, push.direction, push.length_px, frames)
        .map_err(CliError::input)?;
    Ok(Some((push, new_frames)))
}

const NO_CONTACT: &str = "the planned contact point is not on a link";

/// Before-and-after positions of the features of one body (still tracked after a push, or in
/// the first frame and now).
type Tracked = (Vec<[f64; 2]>, Vec<[f64; 2]>);

/// Track the features of two bodies from `last_frame` through `frames`. Points out of view are not
/// tracked (the tracker refuses them; they follow their body). With `rescue`, a feature lost on
/// the way (under the manipulator) is tracked once more in one step from `last_frame` to the last
/// of `frames`, which must show the scene clear again (the manipulator has left; the pyramid
/// reaches the motion of a push). Gives the two bodies' tracked pairs and how many features the
/// rescue found again.
fn track_bodies(
    last_frame: &RgbImage,
    frames: &[&RgbImage],
    a: &[[f64; 2]],
    b: &[[f64; 2]],
    rescue: bool,
) -> Result<(Tracked, Tracked, u32), CliError> {
    let all: Vec<[f64; 2]> = a.iter().chain(b).copied().collect();
    let track = |seeds: &[usize], frames: &[&RgbImage]| {
        let points: Vec<[f64; 2]> = seeds.iter().map(|&i| all[i]).collect();
        track_points(last_frame, frames, &points).map(|found| {
            found
                .into_iter()
                .map(|(k, p)| (seeds[k], p))
                .collect::<Vec<_>>()
        })
    };
    let everyone: Vec<usize> = (0..all.len()).collect();
    let mut alive: std::collections::BTreeMap<usize, [f64; 2]> =
        track(&everyone, frames)?.into_iter().collect();
    let mut rescued = 0;
    if let (true, Some(clear)) = (rescue, frames.last()) {
        let lost: Vec<usize> = everyone
            .iter()
            .copied()
            .filter(|i| !alive.contains_key(i))
            .collect();
        let found = track(&lost, &[clear])?;
        rescued = found.len() as u32;
        alive.extend(found);
    }
    let pairs = |pts: &[[f64; 2]], offset: usize| -> Tracked {
        pts.iter()
            .enumerate()
            .filter_map(|(i, p)| alive.get(&(offset + i)).map(|q| (*p, *q)))
            .unzip()
    };
    Ok((pairs(a, 0), pairs(b, a.len()), rescued))
}

/// Track `points` (seen in `start`) through `frames`: for each that survives, its index in
/// `points` and its position in the last frame. Points out of view are not tracked (the tracker
/// refuses them).
fn track_points(
    start: &RgbImage,
    frames: &[&RgbImage],
    points: &[[f64; 2]],
) -> Result<Vec<(usize, [f64; 2])>, CliError> {
    let (seeded, starts): (Vec<usize>, Vec<[f32; 2]>) = points
        .iter()
        .enumerate()
        .filter(|(_, p)| in_view(**p, start))
        .map(|(i, p)| (i, [p[0] as f32, p[1] as f32]))
        .unzip();
    if starts.is_empty() {
        return Ok(Vec::new());
    }
    // No repeat test: a push starts the pushed link from rest, and a feature on a plain bar (a
    // pliers' handle) moving along it is then judged a repeat of its texture and lost, though
    // the pyramid followed it; each body's pose is a robust fit of its features, which sets a
    // wrong one aside, but cannot use a lost one. With the test the held-out pliers 73 and 89
    // ended 6.1° and 3.1° off (`docs/results.md`).
    let params = TrackerParams {
        redetect: false,
        reject_repeats: false,
        ..TrackerParams::default()
    };
    let mut tracker =
        Tracker::with_points(params, &gray(start), &starts).map_err(CliError::input)?;
    for f in frames {
        tracker.step(&gray(f)).map_err(CliError::input)?;
    }
    Ok(tracker
        .alive()
        .map(|(id, p)| (seeded[id as usize], [p[0] as f64, p[1] as f64]))
        .collect())
}

/// The held body's motion over a push from its surviving features: a rigid fit (a translation
/// from one feature, no motion from none: it is held by friction and the joint).
fn held_motion((from, to): &Tracked) -> Rigid2 {
    let still = Rigid2 {
        theta: 0.0,
        t: [0.0, 0.0],
    };
    match from.len() {
        0 => still,
        1 => Rigid2 {
            theta: 0.0,
            t: [to[0][0] - from[0][0], to[0][1] - from[0][1]],
        },
        _ => robust_rigid_fit(from, to).unwrap_or(still),
    }
}

/// How many of `points` now in view, away from the edge, `moved` takes out of the view or to
/// within the tracker's half window of its edge (where it is lost, and the angle can no longer
/// be measured on it).
fn newly_near_edge(
    points: &[[f64; 2]],
    moved: &dyn Fn([f64; 2]) -> [f64; 2],
    img: &RgbImage,
) -> usize {
    let margin = (TrackerParams::default().window / 2) as f64;
    let (w, h) = (img.width() as f64 - 1.0, img.height() as f64 - 1.0);
    let near =
        |q: [f64; 2]| q[0] < margin || q[1] < margin || q[0] > w - margin || q[1] > h - margin;
    points
        .iter()
        .filter(|p| !near(**p) && near(moved(**p)))
        .count()
}

/// Whether the camera no longer sees what the configuration is measured on: `pivot` (if any) out
/// of the image, or most features of either body.
fn leaving_view(pivot: Option<[f64; 2]>, a: &[[f64; 2]], b: &[[f64; 2]], img: &RgbImage) -> bool {
    let mostly_inside =
        |pts: &[[f64; 2]]| 2 * pts.iter().filter(|p| in_view(**p, img)).count() > pts.len();
    pivot.is_some_and(|p| !in_view(p, img)) || !mostly_inside(a) || !mostly_inside(b)
}

/// The joint's motion over a push from its surviving features' measurements (`samples`: a turn
/// each, or a slide each), and whether the push stalled: `None` when fewer than `needed` (or no)
/// features survived (the manipulator covered the body: the push is taken as commanded). The
/// median resists outliers. A push stalled when its command was clear (at least `clear`) and the
/// joint moved, in the commanded direction, by less than `stall_fraction` of it (a motion against
/// the command is no progress either).
fn joint_motion(
    mut samples: Vec<f64>,
    needed: usize,
    commanded: f64,
    clear: f64,
    stall_fraction: f64,
) -> Option<(f64, bool)> {
    if samples.is_empty() || samples.len() < needed {
        return None;
    }
    samples.sort_by(|x, y| x.total_cmp(y));
    let moved = samples[samples.len() / 2];
    let stalled =
        commanded.abs() >= clear && moved * commanded.signum() < stall_fraction * commanded.abs();
    Some((moved, stalled))
}

/// Least distance from the pivot (pixels) of a feature that measures a joint's turn: the
/// half-diagonal of the tracker's window. Nearer, the window holds part of the other link,
/// which turns differently, and its motion is a mix of the two (on the toy the arm's surviving
/// features near the hinge read 0.3-0.7 of the true turn).
fn min_lever_px() -> f64 {
    (TrackerParams::default().window / 2) as f64 * std::f64::consts::SQRT_2
}

const LEAVING_VIEW: &str =
    "the object is leaving the view (the pivot or most of a link is out of the image)";
const BOTH_STALL: &str = "the joint does not move when either link is pushed (joint limit?)";
/// The loop's last push could not be measured, so the end it reports is the commanded one.
const UNMEASURED_END: &str = "the target is where the last push was commanded to bring the joint: \
     the manipulator covered the pushed link, so that push's effect was not measured";

/// Whether a loop whose configuration is `within` the tolerance of its target has reached it, and
/// why not. After an open-loop push the configuration is only the command's prediction (a
/// quasi-static push moves a link by what friction and the lever allow, not by what was
/// commanded: on the pocket knife's blade 3-11 degrees off), which is not reaching the target.
/// (An angle's areas are looked for about the features' predicted positions, so they do not
/// measure that push either.)
fn arrival(within: bool, last_open_loop: bool, max_rounds: u32) -> (bool, Option<String>) {
    match (within, last_open_loop) {
        (true, false) => (true, None),
        (true, true) => (false, Some(UNMEASURED_END.into())),
        (false, _) => (
            false,
            Some(format!(
                "not within tolerance after {max_rounds} pushes (joint limit?)"
            )),
        ),
    }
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
    let state = joint_state(joints, model)?;
    reach_angle_from(scene, first_frame, state, target_rad, params)
}

/// [`reach_angle`] from a given joint state (see [`joint_state_in`]); `first_frame` is the
/// learned scene's, where the state's `*_first` features are.
pub fn reach_angle_from(
    scene: &mut Scene,
    first_frame: &RgbImage,
    state: JointState,
    target_rad: f64,
    params: &TaskParams,
) -> Result<TaskOutcome, CliError> {
    reach_revolute(scene, first_frame, state, target_rad, false, params)
}

/// The closed loop on a revolute joint's turn (see [`Target::Turn`]): as [`reach_angle_from`],
/// the configuration measured on the bodies' features (the pushed body's rotation since the first
/// frame less the held one's) instead of the angle between the links' areas.
pub fn reach_turn_from(
    scene: &mut Scene,
    first_frame: &RgbImage,
    state: JointState,
    target_rad: f64,
    params: &TaskParams,
) -> Result<TaskOutcome, CliError> {
    reach_revolute(scene, first_frame, state, target_rad, true, params)
}

/// The joint's turn (child relative to parent since the first frame, radians): `swapped` says
/// the root side holds the model's child.
fn joint_turn(state: &JointState, swapped: bool) -> Result<f64, CliError> {
    let fit = |first: &[[f64; 2]], now: &[[f64; 2]]| {
        robust_rigid_fit(first, now)
            .map(|m| m.theta)
            .ok_or_else(|| {
                CliError::Input("a link has too few features to measure its turn".into())
            })
    };
    let rel = fit(&state.pushed_points_first, &state.pushed_points)?
        - fit(&state.root_points_first, &state.root_points)?;
    let rel = wrap_angle(rel);
    Ok(if swapped { -rel } else { rel })
}

/// `a` in `(-π, π]`.
fn wrap_angle(a: f64) -> f64 {
    let t = std::f64::consts::TAU;
    let r = a.rem_euclid(t);
    if r > std::f64::consts::PI {
        r - t
    } else {
        r
    }
}

/// The revolute loop; `turn` chooses the configuration (see [`reach_turn_from`]).
fn reach_revolute(
    scene: &mut Scene,
    first_frame: &RgbImage,
    mut state: JointState,
    target_rad: f64,
    turn: bool,
    params: &TaskParams,
) -> Result<TaskOutcome, CliError> {
    let configuration = |state: &JointState, shapes: &LinkShapes, swapped: bool| {
        if turn {
            joint_turn(state, swapped)
        } else {
            link_angle(&shapes.root, &shapes.pushed, state.pivot).map_err(CliError::input)
        }
    };
    let mut pushes = Vec::new();
    let mut open_loop_pushes = 0u32;
    // Whether the last push was open loop (its effect taken as commanded).
    let mut last_open_loop = false;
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
    let start = configuration(&state, &shapes, false)?;
    let mut reached = false;
    // Whether the roles of the two links are exchanged (after a push that did not turn the joint).
    let mut swapped = false;
    let mut stalled_last = false;
    let view_fraction = params.view_fraction.filter(|&f| f > 0);
    for _round in 0..params.max_rounds {
        // (The turn grows with the model's child's rotation and against its parent's.)
        let current_turn = if turn {
            Some(joint_turn(&state, swapped)?)
        } else {
            None
        };
        let pivot = state.pivot;
        let plan_on = |a: &[[f64; 2]],
                       b: &[[f64; 2]],
                       a_shape: &[[f64; 2]],
                       b_shape: &[[f64; 2]],
                       b_is_child: bool| {
            match current_turn {
                Some(current) => plan_turn(
                    a,
                    b,
                    pivot,
                    current,
                    target_rad,
                    if b_is_child { 1.0 } else { -1.0 },
                    &params.plan,
                ),
                None => {
                    plan_revolute_shaped(a, b, a_shape, b_shape, pivot, target_rad, &params.plan)
                }
            }
        };
        // Either link can be turned to set the configuration. Near the image's edge, a push may
        // take the object out of the view, where it can no longer be measured: by turning the
        // pushed link out, or, when the link does not turn (a stall: its joint or the object's
        // friction holds it), by dragging the whole object along. Push the other link when its
        // push is safe and this one's is not.
        let safe = |b: &[[f64; 2]], push: &Push| {
            let Some(fraction) = view_fraction else {
                return true;
            };
            let few = |pts: &[[f64; 2]], moved: &dyn Fn([f64; 2]) -> [f64; 2]| {
                newly_near_edge(pts, moved, &last_frame) * (fraction as usize) < pts.len()
            };
            let (pivot, rotation) = (state.pivot, push.rotation);
            let drag = |p: [f64; 2]| {
                [
                    p[0] + push.length_px * push.direction[0],
                    p[1] + push.length_px * push.direction[1],
                ]
            };
            few(b, &|p| rotate_about(p, pivot, rotation))
                && few(&state.root_points, &drag)
                && few(&state.pushed_points, &drag)
        };
        // (Not back onto a link whose last push stalled.)
        let here = (view_fraction.is_some() && !stalled_last)
            .then(|| {
                plan_on(
                    &state.root_points,
                    &state.pushed_points,
                    &shapes.root,
                    &shapes.pushed,
                    !swapped,
                )
                .ok()
            })
            .flatten();
        if here.is_some_and(|p| !safe(&state.pushed_points, &p)) {
            let there = plan_on(
                &state.pushed_points,
                &state.root_points,
                &shapes.pushed,
                &shapes.root,
                swapped,
            )
            .ok();
            if there.is_some_and(|p| safe(&state.root_points, &p)) {
                state.swap_roles();
                memory.swap();
                shapes.swap();
                swapped = !swapped;
            }
        }
        let plan = |pushed: &[[f64; 2]]| {
            plan_on(
                &state.root_points,
                pushed,
                &shapes.root,
                &shapes.pushed,
                !swapped,
            )
        };
        let push = match plan(&state.pushed_points) {
            Ok(p) => p,
            Err(e) => {
                reason = Some(format!("planning failed: {e}"));
                break;
            }
        };
        if push.displacement.abs() <= params.tolerance_rad {
            (reached, reason) = arrival(true, last_open_loop, params.max_rounds);
            break;
        }
        // The manipulator touches whichever link is under the contact point. A feature is a
        // corner, often on the link's outline (a finger ring's inner rim): the fingertip goes to
        // the middle of the visible area around it.
        let onto = |c: [f64; 2]| {
            if shapes.area_pixels[1] > 0 {
                onto_area(c, &shapes.pushed, AREA_CELL_PX * 2.0)
            } else {
                c
            }
        };
        let Some((push, new_frames)) = push_on_a_link(
            scene,
            push,
            state.pushed_points.clone(),
            params.contact_attempts,
            onto,
            |c| plan(c).ok(),
            params.frames_per_push,
        )?
        else {
            reason = Some(NO_CONTACT.into());
            break;
        };
        let commanded = push.rotation;
        pushes.push(push);
        // Track the two bodies' features through the push.
        let (a_now, b_now, pivot) = (&state.root_points, &state.pushed_points, state.pivot);
        let push_frames: Vec<&RgbImage> = new_frames.iter().collect();
        let (held, (sb, db), _) = track_bodies(&last_frame, &push_frames, a_now, b_now, false)?;
        let ta = held_motion(&held);
        // The pushed body moves relative to the held one about the pivot only (the learned joint),
        // so each surviving feature measures the joint's rotation; the median resists outliers.
        let new_pivot = ta.apply(pivot);
        // A feature whose tracking window reaches the pivot straddles both links, and its
        // window's motion mixes theirs: it does not measure the turn.
        let lever = min_lever_px();
        let turns: Vec<f64> = sb
            .iter()
            .zip(&db)
            .map(|(p, q)| (ta.apply(*p), q))
            .filter(|(c, _)| (c[0] - new_pivot[0]).hypot(c[1] - new_pivot[1]) >= lever)
            .map(|(c, q)| {
                let a0 = (c[1] - new_pivot[1]).atan2(c[0] - new_pivot[0]);
                let a1 = (q[1] - new_pivot[1]).atan2(q[0] - new_pivot[0]);
                (a1 - a0 + std::f64::consts::PI).rem_euclid(2.0 * std::f64::consts::PI)
                    - std::f64::consts::PI
            })
            .collect();
        // Only a clear command (4 tolerances) tells a stall from tracking noise near the target.
        let needed = params.min_features.min(b_now.len());
        let clear = 4.0 * params.tolerance_rad;
        let measured = joint_motion(turns, needed, commanded, clear, params.stall_fraction);
        // None: the manipulator covered the whole pushed body. Take the commanded rotation (open
        // loop for this push); the next push re-measures from freshly seeded features.
        last_open_loop = measured.is_none();
        if last_open_loop {
            open_loop_pushes += 1;
        }
        let (turn, stalled) = measured.unwrap_or((commanded, false));
        let a_new: Vec<[f64; 2]> = a_now.iter().map(|&p| ta.apply(p)).collect();
        let b_new: Vec<[f64; 2]> = b_now
            .iter()
            .map(|&p| rotate_about(ta.apply(p), new_pivot, turn))
            .collect();
        state.root_points = a_new;
        state.pushed_points = b_new;
        state.pivot = new_pivot;
        // The other links move with their side of the joint.
        let [root_side, pushed_side] = &mut state.others;
        for p in root_side.iter_mut().flat_map(|(_, p)| p) {
            *p = ta.apply(*p);
        }
        for p in pushed_side.iter_mut().flat_map(|(_, p)| p) {
            *p = rotate_about(ta.apply(*p), new_pivot, turn);
        }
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
                reason = Some(BOTH_STALL.into());
                break;
            }
            state.swap_roles();
            memory.swap();
            swapped = !swapped;
        }
        stalled_last = stalled;
        shapes = link_shapes(first_frame, &last_frame, &state, area, &mut memory);
        // The angle is measured on what the camera sees: once the pivot or most of a link has
        // left the view, the measurement no longer stands for the links.
        if leaving_view(
            Some(state.pivot),
            &state.root_points,
            &state.pushed_points,
            &last_frame,
        ) {
            reason = Some(LEAVING_VIEW.into());
            break;
        }
    }
    let measured = configuration(&state, &shapes, swapped)?;
    if !reached && reason.is_none() {
        // The last push may have arrived.
        let within = (target_rad - measured).abs() <= params.tolerance_rad;
        (reached, reason) = arrival(within, last_open_loop, params.max_rounds);
    }
    let truth = scene.truth();
    // The true joint: the one whose links lie under the two bodies' features now.
    let k = truth.frame_count - 1;
    let joint = true_joint(&truth, k, &state.root_points, &state.pushed_points);
    // The true angle: the same definition (principal axes about the pivot) on the links' whole
    // area; and the joint value (0 = closed for the simulator's tools).
    let true_deg = if turn {
        joint
            .and_then(|(_, [la, lb])| true_turn(&truth, [la, lb], k))
            .map(|t| if swapped { -t } else { t }.to_degrees())
    } else {
        joint
            .map(|(j, _)| j)
            .and_then(|j| true_angle(&truth, j, k))
            .map(f64::to_degrees)
    };
    let joint_value_deg = joint
        .and_then(|(j, _)| truth.joints[j].values.get(k))
        .map(|v| v.to_degrees());
    let target = if turn {
        Target::Turn(target_rad)
    } else {
        Target::Angle(target_rad)
    };
    Ok(TaskOutcome {
        joint_kind: target.joint_kind(),
        unit: target.unit(),
        measure: target.measure(),
        target: target_rad.to_degrees(),
        measured: measured.to_degrees(),
        true_value: true_deg,
        joint_value_deg,
        start: start.to_degrees(),
        pushes,
        open_loop_pushes,
        area_pixels: shapes.area_pixels,
        switched_link: swapped,
        rescued_features: 0,
        reached,
        reason: if reached { None } else { reason },
        frames: frames_all,
        bodies_now: state.bodies_now(),
        link_shapes: if turn {
            [Vec::new(), Vec::new()]
        } else {
            [shapes.root, shapes.pushed]
        },
    })
}

/// The true turn of link `links[1]` relative to `links[0]` from the first frame to `frame`
/// (radians, image frame), the same definition the robot measures on the bodies' features.
pub fn true_turn(truth: &GroundTruth, links: [usize; 2], frame: usize) -> Option<f64> {
    let turn = |l: usize| {
        let poses = &truth.links.get(l)?.poses;
        Some(poses.get(frame)?.theta - poses.first()?.theta)
    };
    Some(wrap_angle(turn(links[1])? - turn(links[0])?))
}

/// The true joint between the links under two bodies' features in `frame`, and the truth's
/// links in the bodies' order.
fn true_joint(
    truth: &GroundTruth,
    frame: usize,
    a: &[[f64; 2]],
    b: &[[f64; 2]],
) -> Option<(usize, [usize; 2])> {
    let la = majority_link(truth, frame, a)?;
    let lb = majority_link(truth, frame, b)?;
    truth
        .joints
        .iter()
        .position(|j| (j.parent, j.child) == (la, lb) || (j.parent, j.child) == (lb, la))
        .map(|j| (j, [la, lb]))
}

/// A prismatic joint's state at the end of the learned scene: its parent's and child's feature
/// positions in the first frame and now, and the axis in the first frame.
pub struct SlideState {
    /// The joint's id in the model.
    pub joint: u32,
    /// Parent body features in the first frame.
    pub parent_first: Vec<[f64; 2]>,
    /// Child body features in the first frame.
    pub child_first: Vec<[f64; 2]>,
    /// Parent body features now, in the order of `parent_first`.
    pub parent_now: Vec<[f64; 2]>,
    /// Child body features now.
    pub child_now: Vec<[f64; 2]>,
    /// Unit axis of the slide in the first frame (the model's).
    pub axis_first: [f64; 2],
    /// The slide's observed range in the learned scene, pixels (the model's `lower`, `upper`).
    pub range: [f64; 2],
    /// The model's ids of the parent and the child body.
    pub bodies: [u32; 2],
    /// The object's other bodies (not the background) with their features now, on the parent's
    /// side of the joint and on the child's (see [`JointState::others`]).
    pub others: [Vec<(u32, Vec<[f64; 2]>)>; 2],
}

impl SlideState {
    /// The parent's motion from the first frame to now.
    fn parent_motion(&self) -> Option<Rigid2> {
        robust_rigid_fit(&self.parent_first, &self.parent_now)
    }

    /// The slide now: the child's displacement relative to the parent along the axis since the
    /// first frame (its features' centroid, seen from the parent's first-frame pose), pixels.
    pub fn slide(&self) -> Option<f64> {
        let m = self.parent_motion()?.inverse();
        let (c_now, c_first) = (centroid(&self.child_now), centroid(&self.child_first));
        let c = m.apply(c_now);
        let u = self.axis_first;
        Some((c[0] - c_first[0]) * u[0] + (c[1] - c_first[1]) * u[1])
    }

    /// [`SlideState::slide`], or an error when the parent has too few features to measure it.
    fn slide_now(&self) -> Result<f64, CliError> {
        self.slide()
            .ok_or_else(|| CliError::Input("the slide's parent has too few features".into()))
    }

    /// The push of the child from the slide `current` towards `target` (default planner).
    fn plan_from(&self, current: f64, target: f64) -> Result<Push, CliError> {
        articulate_plan::plan_prismatic(
            &self.child_now,
            &self.parent_now,
            self.axis_now(),
            current,
            target,
            &PlanParams::default(),
        )
        .map_err(CliError::input)
    }

    /// The axis now (turned with the parent).
    fn axis_now(&self) -> [f64; 2] {
        self.parent_motion()
            .map_or(self.axis_first, |m| m.rotate(self.axis_first))
    }

    /// Where the bodies are now, by id.
    fn bodies_now(&self) -> BodyPoints {
        let mut out: BodyPoints = self.others.iter().flatten().cloned().collect();
        out.insert(self.bodies[0], self.parent_now.clone());
        out.insert(self.bodies[1], self.child_now.clone());
        out
    }
}

/// The most confident prismatic joint of the model and its bodies' state at the end of the
/// learned scene.
pub fn slide_state(joints: &JointSet, model: &Model) -> Result<SlideState, CliError> {
    let joint = model
        .joints
        .iter()
        .filter(|j| j.kind == articulate_joints::JointKind::Prismatic)
        .max_by(|a, b| a.confidence.total_cmp(&b.confidence))
        .ok_or_else(|| CliError::Input("the model has no prismatic joint to act on".into()))?;
    slide_state_of(joints, model, joint.id)
}

/// The state of the model's prismatic joint `id` at the end of the learned scene.
pub fn slide_state_of(joints: &JointSet, model: &Model, id: u32) -> Result<SlideState, CliError> {
    let joint = prismatic_joint(model, id)?;
    check_bodies_exist(joints, joint.id, [joint.parent, joint.child])?;
    slide_state_in(model, &Bodies::learned(joints, model), id)
}

fn prismatic_joint(model: &Model, id: u32) -> Result<&articulate_model::ModelJoint, CliError> {
    joint_of_kind(model, id, articulate_joints::JointKind::Prismatic)
}

/// The state of the model's prismatic joint `id` with the bodies where `bodies` has them.
pub fn slide_state_in(model: &Model, bodies: &Bodies, id: u32) -> Result<SlideState, CliError> {
    let joint = prismatic_joint(model, id)?;
    let axis = joint.axis.unwrap_or([f64::NAN; 2]);
    let n = axis[0].hypot(axis[1]);
    if n.is_nan() || n <= 1e-9 {
        return Err(CliError::Input("the prismatic joint has no axis".into()));
    }
    let (parent_first, parent_now) = bodies.of(joint.parent)?;
    let (child_first, child_now) = bodies.of(joint.child)?;
    let [parent_side, child_side] = sides_of(model, joint.parent, joint.child);
    Ok(SlideState {
        joint: joint.id,
        parent_first,
        child_first,
        parent_now,
        child_now,
        axis_first: [axis[0] / n, axis[1] / n],
        range: [joint.lower, joint.upper],
        bodies: [joint.parent, joint.child],
        others: [bodies.now_of(&parent_side), bodies.now_of(&child_side)],
    })
}

/// One joint's part of a plan for several joints ([`plan_joints`]).
#[derive(Clone, Debug, Serialize)]
pub struct JointPlan {
    /// The model's joint id.
    pub joint: u32,
    /// `"revolute"` or `"prismatic"`.
    pub kind: &'static str,
    /// Its parent (held) and child (pushed) bodies.
    pub parent: u32,
    /// See `parent`.
    pub child: u32,
    /// Joints between the object's root and this one (0: at the root).
    pub depth: u32,
    /// `"deg"` or `"px"`: the unit of `current`, `target`, `remaining`.
    pub unit: &'static str,
    /// The configuration now.
    pub current: f64,
    /// The target.
    pub target: f64,
    /// `target - current`.
    pub remaining: f64,
    /// The push (its `current`, `target`, `displacement`, `step` in radians or pixels).
    pub push: Push,
}

/// Plan a push for each `(joint id, target)` of a learned scene (targets in degrees for a revolute
/// joint, the angle between its links; pixels for a prismatic one, its slide), in the order to
/// execute them: the joint nearest the object's root first (a push turns or slides everything
/// beyond the joint, not the joints' own configurations, so the later pushes' contacts are planned
/// where the earlier ones leave them only approximately: re-plan after each, as the closed loop
/// does).
pub fn plan_joints(
    joints: &JointSet,
    model: &Model,
    targets: &[(u32, f64)],
) -> Result<Vec<JointPlan>, CliError> {
    let params = PlanParams::default();
    let mut plans = Vec::new();
    let ids: Vec<u32> = targets.iter().map(|t| t.0).collect();
    for (k, &(id, target)) in targets.iter().enumerate() {
        let joint = targeted_joint(model, &ids, k)?;
        let depth = depth_of(model, joint.parent);
        let plan = if joint.kind == articulate_joints::JointKind::Revolute {
            let s = joint_state_of(joints, model, id)?;
            let push = plan_revolute(
                &s.root_points,
                &s.pushed_points,
                s.pivot,
                target.to_radians(),
                &params,
            )
            .map_err(CliError::input)?;
            JointPlan {
                joint: id,
                kind: "revolute",
                parent: joint.parent,
                child: joint.child,
                depth,
                unit: "deg",
                current: push.current.to_degrees(),
                target,
                remaining: push.displacement.to_degrees(),
                push,
            }
        } else {
            let s = slide_state_of(joints, model, id)?;
            let current = s.slide_now()?;
            let push = s.plan_from(current, target)?;
            JointPlan {
                joint: id,
                kind: "prismatic",
                parent: joint.parent,
                child: joint.child,
                depth,
                unit: "px",
                current,
                target,
                remaining: target - current,
                push,
            }
        };
        plans.push(plan);
    }
    plans.sort_by_key(|p| (p.depth, p.joint));
    Ok(plans)
}

/// The target `value` for the model's joint `id` as `articulate plan --target` reads it: degrees
/// between the links of a revolute joint ([`Target::Angle`]), pixels of a prismatic joint's
/// slide ([`Target::Slide`]); an unknown id is taken as revolute (and reported by the loop).
pub fn joint_target(model: &Model, id: u32, value: f64) -> Target {
    if prismatic_joint(model, id).is_ok() {
        Target::Slide(Some(value))
    } else {
        Target::Angle(value.to_radians())
    }
}

/// One joint's part of [`reach_joints`].
#[derive(Clone, Debug, Serialize)]
pub struct JointOutcome {
    /// The model's joint id.
    pub joint: u32,
    /// Its loop, as [`reach_angle`] or [`reach_slide`] report it (the true value at the end of
    /// that loop).
    pub outcome: TaskOutcome,
    /// The true configuration once every joint's loop has run (a later joint's pushes may move
    /// an earlier one), in `outcome.unit`; `None` when it cannot be scored.
    pub final_true: Option<f64>,
    /// Bodies the loop did not act on that could not be tracked through it (too few features
    /// survived its frames, and too few were found again in one step from its first frame to its
    /// last): their positions after it are the loop's prediction (moved with their side of the
    /// joint; left where they were if not of this object), and a later joint's loop on them
    /// starts from that.
    pub predicted_bodies: Vec<u32>,
}

/// Bring several joints of a learned object to their targets in closed loop, one joint after the
/// other, the joint nearest the object's root first (as [`plan_joints`] lists them); each target
/// is a [`Target`] of the joint's kind (`Slide(None)`: the middle of the observed range). Each
/// joint's loop starts where the previous ones left the bodies: the two it acted on as it
/// measured them ([`TaskOutcome::bodies_now`]), the others tracked through its frames (a push may
/// move more than its joint). A joint whose loop stops short, or cannot start (a target of the
/// other kind), does not stop the others. `first_frame` and `last_frame` are the learned scene's.
pub fn reach_joints(
    scene: &mut Scene,
    first_frame: &RgbImage,
    last_frame: &RgbImage,
    joints: &JointSet,
    model: &Model,
    targets: &[(u32, Target)],
    params: &TaskParams,
) -> Result<Vec<JointOutcome>, CliError> {
    let mut order = Vec::new();
    let ids: Vec<u32> = targets.iter().map(|t| t.0).collect();
    for (k, &(id, target)) in targets.iter().enumerate() {
        let joint = targeted_joint(model, &ids, k)?;
        check_bodies_exist(joints, id, [joint.parent, joint.child])?;
        order.push((depth_of(model, joint.parent), joint, target));
    }
    order.sort_by_key(|(depth, j, _)| (*depth, j.id));
    let mut bodies = Bodies::learned(joints, model);
    let mut image = last_frame.clone();
    let mut done = Vec::new();
    for &(_, joint, target) in &order {
        let id = joint.id;
        let outcome = match target {
            Target::Angle(a) => joint_state_in(model, &bodies, id)
                .and_then(|state| reach_angle_from(scene, first_frame, state, a, params)),
            Target::Turn(t) => joint_state_in(model, &bodies, id)
                .and_then(|state| reach_turn_from(scene, first_frame, state, t, params)),
            Target::Slide(d) => slide_state_in(model, &bodies, id)
                .and_then(|state| reach_slide_from(scene, state, d, params)),
        };
        // A joint that cannot be acted on does not stop the others (the bodies stay where they
        // were: it pushed nothing, or the scene says so in the next loop's tracking).
        let outcome = outcome.unwrap_or_else(|e| TaskOutcome::failed(target, e.to_string()));
        let untouched: BodyPoints = bodies
            .now
            .iter()
            .filter(|(b, _)| **b != joint.parent && **b != joint.child)
            .map(|(b, p)| (*b, p.clone()))
            .collect();
        bodies.now.extend(outcome.bodies_now.clone());
        let seen = retrack(&image, &outcome.frames, &untouched)?;
        let predicted: Vec<u32> = untouched
            .keys()
            .filter(|b| !seen.contains_key(b))
            .copied()
            .collect();
        bodies.now.extend(seen);
        if let Some(f) = outcome.frames.last() {
            image = f.clone();
        }
        done.push((joint, target, outcome, predicted));
    }
    let truth = scene.truth();
    let k = truth.frame_count - 1;
    Ok(done
        .into_iter()
        .map(|(joint, target, outcome, predicted_bodies)| {
            let no_points = Vec::new();
            let at = |b: u32| bodies.now.get(&b).unwrap_or(&no_points);
            let (a, b) = (at(joint.parent), at(joint.child));
            let final_true = true_joint(&truth, k, a, b).and_then(|(j, links)| match target {
                Target::Angle(_) => true_angle(&truth, j, k).map(f64::to_degrees),
                Target::Turn(_) => true_turn(&truth, links, k).map(f64::to_degrees),
                Target::Slide(_) => {
                    let axis = slide_state_in(model, &bodies, joint.id).ok()?.axis_first;
                    (truth.joints[j].kind == articulate_sim::JointKind::Prismatic)
                        .then(|| true_slide(&truth, links, k, axis))
                        .flatten()
                }
            });
            JointOutcome {
                joint: joint.id,
                outcome,
                final_true,
                predicted_bodies,
            }
        })
        .collect())
}

/// Track the features of `bodies` (seen in `start`) through `frames` and move each body by the
/// rigid fit of its surviving features. A body with fewer than two survivors (the manipulator
/// passed over it) is tracked again in one step from `start` to the last frame, which shows the
/// scene clear; bodies that still have fewer are left out.
fn retrack(
    start: &RgbImage,
    frames: &[RgbImage],
    bodies: &BodyPoints,
) -> Result<BodyPoints, CliError> {
    let mut found = retrack_through(start, frames, bodies, |_| 2)?;
    let lost: BodyPoints = bodies
        .iter()
        .filter(|(b, _)| !found.contains_key(b))
        .map(|(b, p)| (*b, p.clone()))
        .collect();
    if let Some(clear) = frames.last() {
        // One step spans the whole loop's motion: a wrong match is likelier than frame to frame,
        // so half of the body's features must be found again (and three at least).
        let half = |n: usize| n.div_ceil(2).max(3);
        found.extend(retrack_through(
            start,
            std::slice::from_ref(clear),
            &lost,
            half,
        )?);
    }
    Ok(found)
}

/// [`retrack`] through all of `frames`, without the second attempt: a body counts when at least
/// `least(seeded)` of its `seeded` features in view survive.
fn retrack_through(
    start: &RgbImage,
    frames: &[RgbImage],
    bodies: &BodyPoints,
    least: impl Fn(usize) -> usize,
) -> Result<BodyPoints, CliError> {
    let seeds: Vec<(u32, [f64; 2])> = bodies
        .iter()
        .flat_map(|(b, pts)| pts.iter().map(move |p| (*b, *p)))
        .filter(|(_, p)| in_view(*p, start))
        .collect();
    if seeds.is_empty() || frames.is_empty() {
        return Ok(BodyPoints::new());
    }
    let mut seeded: std::collections::BTreeMap<u32, usize> = Default::default();
    for (b, _) in &seeds {
        *seeded.entry(*b).or_insert(0) += 1;
    }
    let points: Vec<[f64; 2]> = seeds.iter().map(|s| s.1).collect();
    let frames: Vec<&RgbImage> = frames.iter().collect();
    let mut pairs: std::collections::BTreeMap<u32, Tracked> = Default::default();
    for (k, q) in track_points(start, &frames, &points)? {
        let (b, p) = seeds[k];
        let e = pairs.entry(b).or_default();
        e.0.push(p);
        e.1.push(q);
    }
    Ok(pairs
        .into_iter()
        .filter(|(b, (from, _))| from.len() >= least(seeded[b]).max(2))
        .filter_map(|(b, (from, to))| {
            let m = robust_rigid_fit(&from, &to)?;
            Some((b, bodies[&b].iter().map(|p| m.apply(*p)).collect()))
        })
        .collect())
}

/// The model's joint `ids[k]` of a list of targets: an error if the model has none, or if an
/// earlier target names it too.
fn targeted_joint<'m>(
    model: &'m Model,
    ids: &[u32],
    k: usize,
) -> Result<&'m articulate_model::ModelJoint, CliError> {
    let id = ids[k];
    if ids[..k].contains(&id) {
        return Err(CliError::Input(format!("joint {id} is given two targets")));
    }
    model
        .joints
        .iter()
        .find(|j| j.id == id)
        .ok_or_else(|| CliError::Input(format!("the model has no joint {id}")))
}

/// Joints from the object's root to `body` along the model's tree.
fn depth_of(model: &Model, body: u32) -> u32 {
    let mut depth = 0;
    let mut b = body;
    // (At most one tree joint has a given child; the bound guards a malformed model.)
    while let Some(j) = model.joints.iter().find(|j| j.in_tree && j.child == b) {
        depth += 1;
        b = j.parent;
        if depth as usize > model.joints.len() {
            break;
        }
    }
    depth
}

/// Plan the first push of a slide toward `target_px` (`None`: the middle of the observed range)
/// from a learned scene (no execution).
pub fn plan_slide_from_learned(
    joints: &JointSet,
    model: &Model,
    target_px: Option<f64>,
) -> Result<(SlideState, Push), CliError> {
    let s = slide_state(joints, model)?;
    let target = target_px.unwrap_or(0.5 * (s.range[0] + s.range[1]));
    let push = s.plan_from(s.slide_now()?, target)?;
    Ok((s, push))
}

/// Run the closed loop on a prismatic joint: bring the slide (see [`Target::Slide`]) to
/// `target_px`, or to the middle of its observed range. As [`reach_angle`]: each round measures
/// the slide from the bodies' features, pushes the child along the axis
/// ([`articulate_plan::plan_prismatic`]), tracks both bodies through the push, and updates their
/// features: the parent by its rigid fit, the child by the median slide of its features along the
/// axis (the learned joint allows nothing else). A push that does not move the joint (it slid the
/// whole object) hands over to the parent, pushed the other way.
pub fn reach_slide(
    scene: &mut Scene,
    joints: &JointSet,
    model: &Model,
    target_px: Option<f64>,
    params: &TaskParams,
) -> Result<TaskOutcome, CliError> {
    let state = slide_state(joints, model)?;
    reach_slide_from(scene, state, target_px, params)
}

/// [`reach_slide`] from a given state (see [`slide_state_in`]).
pub fn reach_slide_from(
    scene: &mut Scene,
    mut state: SlideState,
    target_px: Option<f64>,
    params: &TaskParams,
) -> Result<TaskOutcome, CliError> {
    let target = target_px.unwrap_or(0.5 * (state.range[0] + state.range[1]));
    if !target.is_finite() {
        return Err(CliError::Input(
            "the slide target is not finite (no observed range?)".into(),
        ));
    }
    let mut pushes = Vec::new();
    let mut open_loop_pushes = 0u32;
    let mut reason = None;
    let mut frames_all = scene.withdraw(params.withdraw_frames);
    let mut last_frame = frames_all
        .last()
        .cloned()
        .unwrap_or_else(|| scene.render_current());
    let start = state.slide_now()?;
    let mut reached = false;
    // Whether the parent is pushed (after pushes of the child that did not move the joint).
    let mut swapped = false;
    // Contacts on the pushed body whose push did not move the joint, and the bodies given up on
    // since the joint last moved.
    let mut stalled_at: Vec<[f64; 2]> = Vec::new();
    let mut given_up = 0;
    // Whether the last push was open loop (its effect taken as commanded).
    let mut last_open_loop = false;
    let mut rescued = 0u32;
    for _round in 0..params.max_rounds {
        let current = state.slide_now()?;
        if (target - current).abs() <= params.tolerance_px {
            (reached, reason) = arrival(true, last_open_loop, params.max_rounds);
            break;
        }
        // The slide is the child's displacement relative to the parent along u, which is also
        // the parent's relative to the child along -u: pushing the parent along -u slides it on.
        let sign = if swapped { -1.0 } else { 1.0 };
        let u = state.axis_now();
        let axis = [sign * u[0], sign * u[1]];
        let (pushed, held) = if swapped {
            (&state.parent_now, &state.child_now)
        } else {
            (&state.child_now, &state.parent_now)
        };
        let plan = |pts: &[[f64; 2]]| {
            articulate_plan::plan_prismatic(pts, held, axis, current, target, &params.plan)
        };
        // Away from a contact that stalled (it may have landed on another part lying over the
        // body, a link hinged to it): the fingertip's reach, the arm's half-width.
        let away: Vec<[f64; 2]> = pushed
            .iter()
            .filter(|p| {
                stalled_at
                    .iter()
                    .all(|c| (p[0] - c[0]).hypot(p[1] - c[1]) > params.plan.arm_half_width_px)
            })
            .copied()
            .collect();
        let pushed = if away.len() >= 2 { &away } else { pushed };
        let push = match plan(pushed) {
            Ok(p) => p,
            Err(e) => {
                reason = Some(format!("planning failed: {e}"));
                break;
            }
        };
        let Some((push, new_frames)) = push_on_a_link(
            scene,
            push,
            pushed.clone(),
            params.contact_attempts,
            |c| c,
            |c| plan(c).ok(),
            params.frames_per_push,
        )?
        else {
            reason = Some(NO_CONTACT.into());
            break;
        };
        // The pushed body's motion this push commands, along u.
        let moved_command = sign * push.step;
        pushes.push(push);
        let (held, moved) = if swapped {
            (&state.child_now, &state.parent_now)
        } else {
            (&state.parent_now, &state.child_now)
        };
        // The manipulator leaves before the features are tracked to the end: those it covered
        // are found again in the clear frame.
        let back = scene.withdraw(params.withdraw_frames);
        let through: Vec<&RgbImage> = new_frames.iter().chain(&back).collect();
        // (Without a withdrawal the last frame still shows the manipulator: nothing to rescue.)
        let (held_pairs, (sm, dm), found_again) =
            track_bodies(&last_frame, &through, held, moved, !back.is_empty())?;
        rescued += found_again;
        let th = held_motion(&held_pairs);
        let u_new = th.rotate(u);
        // The moved body slides along the axis relative to the held one: each surviving feature
        // measures the slide; the median resists outliers.
        let slides: Vec<f64> = sm
            .iter()
            .zip(&dm)
            .map(|(p, q)| {
                let h = th.apply(*p);
                (q[0] - h[0]) * u_new[0] + (q[1] - h[1]) * u_new[1]
            })
            .collect();
        // Slides are measured to a tenth of a pixel: a command of two tolerances is clear.
        let needed = params.min_features.min(moved.len());
        let clear = 2.0 * params.tolerance_px;
        let measured = joint_motion(slides, needed, moved_command, clear, params.stall_fraction);
        let open_loop = measured.is_none();
        last_open_loop = open_loop;
        if open_loop {
            open_loop_pushes += 1;
        }
        let (slide, stalled) = measured.unwrap_or((moved_command, false));
        let held_new: Vec<[f64; 2]> = held.iter().map(|&p| th.apply(p)).collect();
        let moved_new: Vec<[f64; 2]> = moved
            .iter()
            .map(|&p| {
                let h = th.apply(p);
                [h[0] + slide * u_new[0], h[1] + slide * u_new[1]]
            })
            .collect();
        if swapped {
            state.child_now = held_new;
            state.parent_now = moved_new;
        } else {
            state.parent_now = held_new;
            state.child_now = moved_new;
        }
        // The other links move with their side of the joint.
        let (held_side, moved_side) = if swapped { (1, 0) } else { (0, 1) };
        for p in state.others[held_side].iter_mut().flat_map(|(_, p)| p) {
            *p = th.apply(*p);
        }
        for p in state.others[moved_side].iter_mut().flat_map(|(_, p)| p) {
            let h = th.apply(*p);
            *p = [h[0] + slide * u_new[0], h[1] + slide * u_new[1]];
        }
        // Contacts that stalled move with the bodies (a stall is often the whole object sliding).
        for c in &mut stalled_at {
            *c = th.apply(*c);
        }
        frames_all.extend(new_frames);
        if let Some(f) = back.last().or(frames_all.last()) {
            last_frame = f.clone();
        }
        frames_all.extend(back);
        if stalled {
            // Another contact on the same body first; then the other body (this one slid the
            // whole object: it is held by more than the joint); then give up.
            if stalled_at.is_empty() {
                stalled_at.push(pushes.last().map_or([f64::NAN; 2], |p: &Push| p.contact));
            } else {
                given_up += 1;
                if given_up >= 2 {
                    reason = Some(BOTH_STALL.into());
                    break;
                }
                stalled_at.clear();
                swapped = !swapped;
            }
        } else if !open_loop {
            // (An open-loop push showed nothing about the joint: the counts stand.)
            stalled_at.clear();
            given_up = 0;
        }
        if leaving_view(None, &state.parent_now, &state.child_now, &last_frame) {
            reason = Some(LEAVING_VIEW.into());
            break;
        }
    }
    let measured = state.slide_now()?;
    if !reached && reason.is_none() {
        // The last push may have arrived.
        let within = (target - measured).abs() <= params.tolerance_px;
        (reached, reason) = arrival(within, last_open_loop, params.max_rounds);
    }
    let truth = scene.truth();
    let k = truth.frame_count - 1;
    let true_value = true_joint(&truth, k, &state.parent_now, &state.child_now)
        .filter(|&(j, _)| truth.joints[j].kind == articulate_sim::JointKind::Prismatic)
        .and_then(|(_, links)| true_slide(&truth, links, k, state.axis_first));
    let t = Target::Slide(Some(target));
    Ok(TaskOutcome {
        joint_kind: t.joint_kind(),
        unit: t.unit(),
        measure: t.measure(),
        target,
        measured,
        true_value,
        joint_value_deg: None,
        start,
        pushes,
        open_loop_pushes,
        area_pixels: [0, 0],
        switched_link: swapped,
        rescued_features: rescued,
        reached,
        reason: if reached { None } else { reason },
        frames: frames_all,
        bodies_now: state.bodies_now(),
        link_shapes: [Vec::new(), Vec::new()],
    })
}

/// The true slide of link `links[1]` relative to `links[0]` along `axis_first` (first-frame
/// image coordinates) from the first frame to `frame`: the child's origin seen from the parent,
/// the same definition the robot measures on the features' centroid (on a slide every point of
/// the child moves alike). `None` for links or frames the truth does not have.
pub fn true_slide(
    truth: &GroundTruth,
    links: [usize; 2],
    frame: usize,
    axis_first: [f64; 2],
) -> Option<f64> {
    let (pa, pb) = (
        &truth.links.get(links[0])?.poses,
        &truth.links.get(links[1])?.poses,
    );
    let seen = |f: usize| -> Option<[f64; 2]> {
        Some(pa.get(f)?.inverse().apply(pb.get(f)?.apply([0.0, 0.0])))
    };
    let (x0, xk) = (seen(0)?, seen(frame)?);
    let d = pa[0].rotate([xk[0] - x0[0], xk[1] - x0[1]]);
    Some(d[0] * axis_first[0] + d[1] * axis_first[1])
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

#[cfg(test)]
mod tests {
    use super::*;
    use image::Rgb;

    const PIVOT: [f64; 2] = [70.0, 70.0];

    /// Coordinates along and across a bar from `PIVOT` at angle `theta`.
    fn bar_coords(theta: f64, x: f64, y: f64) -> (f64, f64) {
        let (dx, dy) = (x - PIVOT[0], y - PIVOT[1]);
        let (s, c) = theta.sin_cos();
        (c * dx + s * dy, -s * dx + c * dy)
    }

    fn on_bar(theta: f64, x: f64, y: f64) -> bool {
        let (u, v) = bar_coords(theta, x, y);
        (0.0..60.0).contains(&u) && v.abs() < 6.0
    }

    /// Two textured bars (60 x 12 px) hinged at `PIVOT` on a dusty board: the held one (grey) at
    /// angle 0 on top, the pushed one (red) at `theta`.
    fn hinge(theta: f64) -> RgbImage {
        RgbImage::from_fn(150, 150, |x, y| {
            let (xf, yf) = (x as f64, y as f64);
            if on_bar(0.0, xf, yf) {
                let (u, w) = bar_coords(0.0, xf, yf);
                let v = (80.0 + 25.0 * (1.2 * u + 0.7 * w).sin()) as u8;
                Rgb([v, v, v])
            } else if on_bar(theta, xf, yf) {
                let (u, w) = bar_coords(theta, xf, yf);
                let r = (150.0 + 30.0 * (0.9 * u).sin() * (1.5 * w).cos()) as u8;
                Rgb([r, 40, 40])
            } else {
                let v = 200 + ((x * 7 + y * 13) % 11) as u8;
                Rgb([v, v, v])
            }
        })
    }

    fn bar_points(theta: f64) -> Vec<[f64; 2]> {
        let (s, c) = theta.sin_cos();
        [10.0, 20.0, 30.0, 40.0, 50.0]
            .iter()
            .flat_map(|&u| {
                [-2.0, 2.0].map(|v| [PIVOT[0] + c * u - s * v, PIVOT[1] + s * u + c * v])
            })
            .collect()
    }

    /// A part of a link the other covered in the first frame is found once it has been seen
    /// (from the last measurement's frame), and stays unfound from the first frame alone.
    #[test]
    fn a_part_hidden_in_the_first_frame_is_found_from_a_later_one() {
        let angles = [0.15, 0.6, 1.0, 1.4];
        let first = hinge(angles[0]);
        let state = |theta: f64| JointState {
            root_points: bar_points(0.0),
            pushed_points: bar_points(theta),
            pivot: PIVOT,
            root_points_first: bar_points(0.0),
            pushed_points_first: bar_points(angles[0]),
            bodies: [0, 1],
            others: [Vec::new(), Vec::new()],
        };
        let params = AreaParams::default();
        // The pushed bar's part under the held one in the first frame, away from the pivot.
        let hidden = |q: &[f64; 2]| {
            let (u, _) = bar_coords(angles[3], q[0], q[1]);
            let back = angles[0] - angles[3];
            let (s, c) = back.sin_cos();
            let (dx, dy) = (q[0] - PIVOT[0], q[1] - PIVOT[1]);
            let p0 = [PIVOT[0] + c * dx - s * dy, PIVOT[1] + s * dx + c * dy];
            // (Two pixels inside the held bar's outline: the cells along it also hold pixels
            // that were in view.)
            let (u0, v0) = bar_coords(0.0, p0[0], p0[1]);
            u > 16.0 && (2.0..58.0).contains(&u0) && v0.abs() < 4.0
        };
        let measure = |forget: bool| {
            let mut memory = AreaMemory::default();
            let mut shapes = None;
            for &theta in &angles[1..] {
                if forget {
                    memory.previous = None;
                }
                shapes = Some(link_shapes(
                    &first,
                    &hinge(theta),
                    &state(theta),
                    Some(&params),
                    &mut memory,
                ));
            }
            shapes.map_or(0, |s| s.pushed.iter().filter(|q| hidden(q)).count())
        };
        let truly = (0..150)
            .flat_map(|y| (0..150).map(move |x| [x as f64, y as f64]))
            .filter(|q| on_bar(angles[3], q[0], q[1]) && hidden(q))
            .count() as f64
            / (AREA_CELL_PX * AREA_CELL_PX);
        let (with, without) = (measure(false), measure(true));
        assert!(truly > 20.0, "{truly} cells hidden");
        assert!(with as f64 > 0.5 * truly, "{with} of {truly} cells found");
        assert!(
            (without as f64) < 0.1 * truly,
            "{without} found from the first frame alone"
        );
    }

    /// A loop within tolerance after an unmeasured push has not reached its target: the
    /// configuration is only the command's prediction (the tests in `tests/task.rs` run it).
    #[test]
    fn an_unmeasured_last_push_does_not_reach_the_target() {
        assert_eq!(arrival(true, false, 8), (true, None));
        let (reached, reason) = arrival(true, true, 8);
        assert!(!reached && reason.as_deref() == Some(UNMEASURED_END));
        let (reached, reason) = arrival(false, false, 8);
        assert!(!reached && reason.is_some_and(|r| r.contains("after 8 pushes")));
    }
}
