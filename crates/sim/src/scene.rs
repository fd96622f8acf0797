//! The stateful scene: the exploratory push ([`simulate`]) and the controller's pushes
//! ([`Scene::push`]), with the ground truth of every frame shown so far.

use image::RgbImage;
use rayon::prelude::*;

use crate::geom::{
    add, cross, dot, exit_distance, lerp_point, norm, normalize, scale, sub, Point, Pose2,
};
use crate::object::{JointKind, JointSpec, ObjectSpec};
use crate::render::{render_frame, stream, Assets, FrameGeometry};
use crate::rng::Rng;
use crate::spec::SceneSpec;
use crate::truth::{GroundTruth, JointTruth, LinkTruth, ManipulatorTruth, ObjectTruth};
use crate::SimError;

/// Frames and ground truth of a simulated sequence.
#[derive(Clone, Debug)]
pub struct Recording {
    pub frames: Vec<RgbImage>,
    pub truth: GroundTruth,
}

/// Ease-in/ease-out profile on [0, 1] (peak speed π/2 times the mean).
#[inline]
pub(crate) fn ease(t: f64) -> f64 {
    0.5 - 0.5 * (std::f64::consts::PI * t.clamp(0.0, 1.0)).cos()
}

/// Peak speed of [`ease`] relative to its mean speed.
const EASE_PEAK: f64 = std::f64::consts::FRAC_PI_2;

#[derive(Clone, Debug, PartialEq)]
pub(crate) struct ObjectState {
    /// `world_from_base`.
    pub base: Pose2,
    pub joints: Vec<f64>,
}

#[derive(Clone, Debug, PartialEq)]
pub(crate) struct ArmState {
    /// Fingertip centre, world (table) coordinates.
    pub tip: Point,
    /// Unit vector from the fingertip back along the arm.
    pub direction: Point,
    pub pushed_link: Option<usize>,
}

#[derive(Clone, Debug, PartialEq)]
pub(crate) struct FrameState {
    pub objects: Vec<ObjectState>,
    pub arms: Vec<ArmState>,
}

/// Global numbering of links and joints.
struct Layout {
    link_offset: Vec<usize>,
    joint_offset: Vec<usize>,
    link_owner: Vec<(usize, usize)>,
    joint_owner: Vec<(usize, usize)>,
    draw_order: Vec<usize>,
}

impl Layout {
    fn new(spec: &SceneSpec) -> Layout {
        let (mut link_offset, mut joint_offset, mut link_owner, mut joint_owner) =
            (vec![], vec![], vec![], vec![]);
        let mut keyed = Vec::new();
        for (o, object) in spec.objects.iter().enumerate() {
            link_offset.push(link_owner.len());
            joint_offset.push(joint_owner.len());
            for (l, link) in object.links.iter().enumerate() {
                keyed.push((o, link.layer, l, link_owner.len()));
                link_owner.push((o, l));
            }
            for j in 0..object.joints.len() {
                joint_owner.push((o, j));
            }
        }
        // Objects never overlap by construction, so stack them in scene order; within an object
        // by layer, then by link index.
        keyed.sort();
        let draw_order = keyed.into_iter().map(|k| k.3).collect();
        Layout {
            link_offset,
            joint_offset,
            link_owner,
            joint_owner,
            draw_order,
        }
    }
}

/// The planned exploratory motion of one object.
#[derive(Clone, Debug)]
struct ObjectPlan {
    base0: Pose2,
    q0: Vec<f64>,
    /// World point the base turns about in the first push (object centre at frame 0).
    centre: Point,
    /// The pushes, one after the other (see [`crate::MotionParams::pushes`]).
    pushes: Vec<PushPlan>,
    contact_link: usize,
    contact_local: Point,
    arm_direction: Point,
    withdraw: bool,
}

/// One push of the exploration: how the base and each joint move during it, each in its own
/// window of the push's time.
#[derive(Clone, Debug)]
struct PushPlan {
    base_shift: Point,
    base_turn: f64,
    base_window: [f64; 2],
    dq: Vec<f64>,
    windows: Vec<[f64; 2]>,
}

fn window_progress(t: f64, w: [f64; 2]) -> f64 {
    if w[1] <= w[0] {
        return if t >= w[1] { 1.0 } else { 0.0 };
    }
    ((t - w[0]) / (w[1] - w[0])).clamp(0.0, 1.0)
}

impl ObjectPlan {
    /// The state at push progress `t` in [0, 1]; push `i` of `n` takes `[i/n, (i+1)/n]`.
    fn state(&self, t: f64) -> ObjectState {
        let n = self.pushes.len().max(1) as f64;
        let mut base = self.base0;
        let mut centre = self.centre;
        let mut joints = self.q0.clone();
        for (i, push) in self.pushes.iter().enumerate() {
            let local = (t * n - i as f64).clamp(0.0, 1.0);
            let eb = ease(window_progress(local, push.base_window));
            let moved = |e: f64| {
                Pose2::translation(push.base_shift[0] * e, push.base_shift[1] * e)
                    .compose(&Pose2::rotation_about(centre, push.base_turn * e))
            };
            base = moved(eb).compose(&base);
            // The next push turns the base about where this one left the centre.
            centre = moved(1.0).apply(centre);
            for ((q, d), w) in joints.iter_mut().zip(&push.dq).zip(&push.windows) {
                *q += d * ease(window_progress(local, *w));
            }
        }
        ObjectState { base, joints }
    }

    fn contact(&self, object: &ObjectSpec, state: &ObjectState) -> Point {
        object.link_poses(&state.base, &state.joints)[self.contact_link].apply(self.contact_local)
    }
}

struct ExplorationPlan {
    frames: usize,
    approach_end: usize,
    push_end: usize,
    objects: Vec<ObjectPlan>,
}

impl ExplorationPlan {
    fn progress(&self, k: usize) -> f64 {
        if self.push_end <= self.approach_end {
            return 0.0;
        }
        ((k as f64 - self.approach_end as f64) / (self.push_end - self.approach_end) as f64)
            .clamp(0.0, 1.0)
    }

    fn state_at(&self, spec: &SceneSpec, layout: &Layout, k: usize) -> FrameState {
        let t = self.progress(k);
        let (w, h) = (spec.width as f64, spec.height as f64);
        let out = spec.manipulator.tip_radius + spec.manipulator.out_of_view_margin_px;
        let mut objects = Vec::new();
        let mut arms = Vec::new();
        for (o, plan) in self.objects.iter().enumerate() {
            let object = &spec.objects[o];
            let state = plan.state(t);
            let dir = plan.arm_direction;
            let pushed = Some(layout.link_offset[o] + plan.contact_link);
            let tip = if k < self.approach_end {
                let c0 = plan.contact(object, &plan.state(0.0));
                let d = exit_distance(c0, dir, w, h) + out;
                add(
                    c0,
                    scale(dir, d * (1.0 - ease(k as f64 / self.approach_end as f64))),
                )
            } else if k > self.push_end && plan.withdraw {
                let c1 = plan.contact(object, &plan.state(1.0));
                let d = exit_distance(c1, dir, w, h) + out;
                let rest = (self.frames - 1 - self.push_end).max(1) as f64;
                add(c1, scale(dir, d * ease((k - self.push_end) as f64 / rest)))
            } else {
                plan.contact(object, &state)
            };
            arms.push(ArmState {
                tip,
                direction: dir,
                pushed_link: pushed,
            });
            objects.push(state);
        }
        FrameState { objects, arms }
    }
}

/// All outline vertices of an object at a configuration, in the outer frame of `base`.
fn object_vertices(object: &ObjectSpec, state: &ObjectState) -> Vec<Point> {
    let poses = object.link_poses(&state.base, &state.joints);
    object
        .links
        .iter()
        .zip(&poses)
        .flat_map(|(l, p)| l.vertices().map(move |v| p.apply(v)))
        .collect()
}

fn bounds(points: &[Point]) -> [f64; 4] {
    points.iter().fold(
        [
            f64::INFINITY,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::NEG_INFINITY,
        ],
        |b, p| {
            [
                b[0].min(p[0]),
                b[1].min(p[1]),
                b[2].max(p[0]),
                b[3].max(p[1]),
            ]
        },
    )
}

/// A point deep inside `link`, about `fraction` of the way from the link origin to its farthest
/// vertex (where a finger pushing it has a good lever arm).
fn contact_point(object: &ObjectSpec, link: usize, fraction: f64) -> Point {
    let spec = &object.links[link];
    let far = spec.vertices().fold(
        [0.0, 0.0],
        |best, v| if norm(v) > norm(best) { v } else { best },
    );
    let Some(axis) = normalize(far) else {
        return spec.vertices().next().unwrap_or([0.0, 0.0]);
    };
    let perp = [-axis[1], axis[0]];
    let reach = norm(far);
    let mut t = fraction;
    while t > 0.05 {
        let centre = scale(axis, reach * t);
        let mut best = (f64::INFINITY, centre);
        for s in -24..=24 {
            let p = add(centre, scale(perp, s as f64));
            let d = spec.signed_distance(p);
            if d < best.0 {
                best = (d, p);
            }
        }
        if best.0 < -2.5 {
            return best.1;
        }
        t -= 0.05;
    }
    // No deep point along the axis: fall back to the deepest vertex-mean of a part.
    spec.parts
        .iter()
        .map(|p| {
            let vs: Vec<Point> = p.polygons[0].clone();
            let c = scale(
                vs.iter().fold([0.0, 0.0], |s, v| add(s, *v)),
                1.0 / vs.len().max(1) as f64,
            );
            (spec.signed_distance(c), c)
        })
        .fold(
            (f64::INFINITY, [0.0, 0.0]),
            |a, b| if b.0 < a.0 { b } else { a },
        )
        .1
}

fn sample_window(rng: &mut Rng) -> [f64; 2] {
    let s = rng.range(0.0, 0.3);
    let e = rng.range((s + 0.55).max(0.7), 1.0).min(1.0);
    [s, e]
}

/// The exploration's phases: the frame where the push phase starts (the approach before it) and
/// the one where it ends (the withdrawal or rest after it).
fn push_phase(spec: &SceneSpec) -> (usize, usize) {
    let mp = &spec.motion;
    let frames = spec.frames.max(1);
    let approach_end = (frames as f64 * mp.approach_fraction).round() as usize;
    let withdraw_len = (frames as f64 * mp.withdraw_fraction).round() as usize;
    let push_end = frames.saturating_sub(1 + withdraw_len);
    if push_end <= approach_end + 1 {
        // Too few frames for all phases: push through the whole sequence.
        return (0, frames - 1);
    }
    (approach_end, push_end)
}

/// The frame at which each push of the exploration begins ([`crate::MotionParams::pushes`]; the
/// first one after the approach): the first frame at or past the push's share of the push phase.
/// Frames `push_starts[i]..push_starts[i + 1]` are push `i`, and cutting the frames there gives
/// one recording per push, each starting where the previous one left the scene.
pub fn push_starts(spec: &SceneSpec) -> Vec<usize> {
    let (approach_end, push_end) = push_phase(spec);
    let pushes = spec.motion.pushes.max(1);
    (0..pushes)
        .map(|i| {
            // Exact integer ceiling of (push_end - approach_end) * i / pushes.
            approach_end + ((push_end - approach_end) * i).div_ceil(pushes)
        })
        .collect()
}

fn plan_exploration(spec: &SceneSpec, seed: u64) -> ExplorationPlan {
    let mp = &spec.motion;
    let frames = spec.frames.max(1);
    let (approach_end, push_end) = push_phase(spec);
    let pushes = mp.pushes.max(1);
    // Frames of one push: the pushes share the push phase equally.
    let push_frames = ((push_end - approach_end).max(1) as f64 / pushes as f64).max(1.0);
    let mut rng = Rng::derive(seed, stream::MOTION);
    let (w, h) = (spec.width as f64, spec.height as f64);
    let mut placed: Vec<[f64; 4]> = Vec::new();
    let mut plans = Vec::new();
    for object in &spec.objects {
        let n = object.joints.len();
        // Amplitudes, bounded so that the fastest point moves at most max_speed px/frame
        // (unless the minimum amplitude itself is faster).
        let speed_cap = |reach: f64, window: [f64; 2]| {
            mp.max_speed_px_per_frame * push_frames * (window[1] - window[0])
                / (reach.max(1.0) * EASE_PEAK)
        };
        // A joint's amplitude over a push window: from its range, capped by the speed of the
        // child's farthest point (revolute) or the slide itself (prismatic).
        let sample_amplitude = |rng: &mut Rng, joint: &JointSpec, window: [f64; 2]| {
            let (range, reach) = match joint.kind {
                JointKind::Revolute => {
                    let reach = object.links[joint.child]
                        .vertices()
                        .map(norm)
                        .fold(1.0, f64::max);
                    (mp.revolute_rad, reach)
                }
                JointKind::Prismatic => (mp.prismatic_px, 1.0),
            };
            let hi = range[1].min(speed_cap(reach, window).max(range[0]));
            rng.range(range[0], hi.max(range[0]))
        };
        let mut q0 = vec![0.0; n];
        let mut dq = vec![0.0; n];
        let mut windows = vec![[0.0, 1.0]; n];
        for (j, joint) in object.joints.iter().enumerate() {
            windows[j] = sample_window(&mut rng);
            let mut amplitude = sample_amplitude(&mut rng, joint, windows[j]);
            let span = joint.limits[1] - joint.limits[0];
            amplitude = amplitude.min(span * 0.95).max(0.0);
            let sign = rng.sign();
            let (lo, hi) = if sign > 0.0 {
                (joint.limits[0], joint.limits[1] - amplitude)
            } else {
                (joint.limits[0] + amplitude, joint.limits[1])
            };
            q0[j] = rng.range(lo, hi.max(lo));
            dq[j] = sign * amplitude;
        }
        let base_window = sample_window(&mut rng);
        let centre_local = object.centre(&q0);
        let radius = object_vertices(
            object,
            &ObjectState {
                base: Pose2::IDENTITY,
                joints: q0.clone(),
            },
        )
        .iter()
        .map(|v| norm(sub(*v, centre_local)))
        .fold(1.0, f64::max);
        let mut shift_mag = rng.range(mp.base_translation_px[0], mp.base_translation_px[1]);
        let mut turn = rng.range(mp.base_rotation_rad[0], mp.base_rotation_rad[1]);
        let base_speed = (shift_mag + turn * radius) * EASE_PEAK
            / (push_frames * (base_window[1] - base_window[0]));
        if base_speed > mp.max_speed_px_per_frame {
            let f = mp.max_speed_px_per_frame / base_speed;
            shift_mag = (shift_mag * f).max(mp.base_translation_px[0]);
            turn = (turn * f).max(mp.base_rotation_rad[0]);
        }
        turn *= rng.sign();
        if mp.straight_first_push {
            // (Drawn all the same, so that the rest of the plan keeps its random draws.)
            turn = 0.0;
        }
        let contact_link = (0..object.links.len())
            .max_by_key(|&l| (object.depth(l), l))
            .unwrap_or(0);
        let fraction = rng.range(mp.contact_lever_fraction[0], mp.contact_lever_fraction[1]);
        let contact_local = contact_point(object, contact_link, fraction);
        let withdraw = rng.chance(mp.withdraw_probability);
        let jitter = rng.range(-mp.arm_angle_jitter_rad, mp.arm_angle_jitter_rad);
        // Later pushes (none by default, so one-push scenes keep their random draws): new
        // windows, amplitudes and directions, from where the previous push left each joint.
        let mut later: Vec<PushPlan> = Vec::new();
        let mut q_end: Vec<f64> = q0.iter().zip(&dq).map(|(q, d)| q + d).collect();
        for _ in 1..pushes {
            let mut dq_k = vec![0.0; n];
            let mut windows_k = vec![[0.0, 1.0]; n];
            for (j, joint) in object.joints.iter().enumerate() {
                windows_k[j] = sample_window(&mut rng);
                let amplitude = sample_amplitude(&mut rng, joint, windows_k[j]);
                let mut sign = rng.sign();
                let up = (joint.limits[1] - q_end[j]).max(0.0);
                let down = (q_end[j] - joint.limits[0]).max(0.0);
                if (sign > 0.0 && amplitude > up && down > up)
                    || (sign < 0.0 && amplitude > down && up > down)
                {
                    sign = -sign;
                }
                let room = if sign > 0.0 { up } else { down };
                dq_k[j] = sign * amplitude.min(room * 0.95);
                q_end[j] += dq_k[j];
            }
            let window = sample_window(&mut rng);
            let mut shift = rng.range(mp.base_translation_px[0], mp.base_translation_px[1]);
            let mut turn_k = rng.range(mp.base_rotation_rad[0], mp.base_rotation_rad[1]);
            let speed =
                (shift + turn_k * radius) * EASE_PEAK / (push_frames * (window[1] - window[0]));
            if speed > mp.max_speed_px_per_frame {
                let f = mp.max_speed_px_per_frame / speed;
                shift = (shift * f).max(mp.base_translation_px[0]);
                turn_k = (turn_k * f).max(mp.base_rotation_rad[0]);
            }
            turn_k *= rng.sign();
            let angle = rng.range(0.0, std::f64::consts::TAU);
            later.push(PushPlan {
                base_shift: [shift * angle.cos(), shift * angle.sin()],
                base_turn: turn_k,
                base_window: window,
                dq: dq_k,
                windows: windows_k,
            });
        }

        // Placement: random pose anywhere the object stays in view (and clear of the objects
        // already placed) during the whole push; otherwise the least bad of the attempts.
        let m = mp.placement_margin_px;
        let mut best: Option<(f64, ObjectPlan, [f64; 4])> = None;
        for _ in 0..mp.placement_attempts.max(1) {
            let theta = rng.range(-std::f64::consts::PI, std::f64::consts::PI);
            let c = [
                rng.range(m.min(w * 0.5), (w - m).max(w * 0.5)),
                rng.range(m.min(h * 0.5), (h - m).max(h * 0.5)),
            ];
            let base0 = Pose2::new(c[0], c[1], theta)
                .compose(&Pose2::translation(-centre_local[0], -centre_local[1]));
            let shift_angle = rng.range(0.0, std::f64::consts::TAU);
            let mut push_plans = vec![PushPlan {
                base_shift: [shift_mag * shift_angle.cos(), shift_mag * shift_angle.sin()],
                base_turn: turn,
                base_window,
                dq: dq.clone(),
                windows: windows.clone(),
            }];
            push_plans.extend(later.iter().cloned());
            let plan = ObjectPlan {
                base0,
                q0: q0.clone(),
                centre: c,
                pushes: push_plans,
                contact_link,
                contact_local,
                arm_direction: [1.0, 0.0],
                withdraw,
            };
            let mut all = Vec::new();
            let samples = 8 * pushes;
            for i in 0..=samples {
                all.extend(object_vertices(
                    object,
                    &plan.state(i as f64 / samples as f64),
                ));
            }
            let b = bounds(&all);
            let mut score = (m - b[0]).max(0.0)
                + (m - b[1]).max(0.0)
                + (b[2] - (w - m)).max(0.0)
                + (b[3] - (h - m)).max(0.0);
            let g = mp.object_gap_px;
            for o in &placed {
                let ox = (b[2].min(o[2]) - b[0].max(o[0]) + g).max(0.0);
                let oy = (b[3].min(o[3]) - b[1].max(o[1]) + g).max(0.0);
                score += ox.min(oy);
            }
            let better = match &best {
                Some((s, ..)) => score < *s,
                None => true,
            };
            if better {
                best = Some((score, plan, b));
                if score == 0.0 {
                    break;
                }
            }
        }
        let Some((_, mut plan, b)) = best else {
            continue;
        };
        // The arm reaches in from outside, away from the object's centre.
        let c0 = plan.contact(object, &plan.state(0.0));
        let out = normalize(sub(c0, plan.centre)).unwrap_or([0.0, 1.0]);
        // Or over the base link: from the contact toward the base's centre (no random draw
        // either way, so the links move as they would with the arm beside them).
        let out = if mp.reach_across {
            let b = object.links[0].bounds();
            let base_centre = plan.base0.apply([(b[0] + b[2]) * 0.5, (b[1] + b[3]) * 0.5]);
            normalize(sub(base_centre, c0)).unwrap_or(scale(out, -1.0))
        } else {
            out
        };
        plan.arm_direction = Pose2::rotation(jitter).rotate(out);
        placed.push(b);
        plans.push(plan);
    }
    ExplorationPlan {
        frames,
        approach_end,
        push_end,
        objects: plans,
    }
}

/// A scene that a controller can act on. Frame 0 is the initial state; every push, wait or
/// withdrawal appends frames. [`Scene::truth`] covers every frame so far.
pub struct Scene {
    spec: SceneSpec,
    seed: u64,
    layout: Layout,
    assets: Assets,
    history: Vec<FrameState>,
    plan: Option<ExplorationPlan>,
    actions: u64,
}

impl Scene {
    /// A scene in the initial configuration of `simulate(spec, seed)`: random placement, initial
    /// joint values, textures and nuisances from the seed; the manipulator out of view.
    pub fn new(spec: &SceneSpec, seed: u64) -> Result<Scene, SimError> {
        spec.validate()?;
        let layout = Layout::new(spec);
        let assets = Assets::build(spec, seed);
        let plan = plan_exploration(spec, seed);
        let first = plan.state_at(spec, &layout, 0);
        Ok(Scene {
            spec: spec.clone(),
            seed,
            layout,
            assets,
            history: vec![first],
            plan: Some(plan),
            actions: 0,
        })
    }

    /// Records the pre-planned exploratory push (frames 1..spec.frames) and returns all its
    /// frames, frame 0 included. Only possible as the first action.
    pub fn explore(&mut self) -> Result<Vec<RgbImage>, SimError> {
        self.advance_exploration()?;
        Ok(self.render_range(0, self.history.len()))
    }

    /// Like [`Scene::explore`] but renders nothing: the ground truth of the exploration, cheaply
    /// (frames can still be rendered one by one with [`Scene::render_frame`]).
    pub fn explore_truth(&mut self) -> Result<GroundTruth, SimError> {
        self.advance_exploration()?;
        Ok(self.truth())
    }

    fn advance_exploration(&mut self) -> Result<(), SimError> {
        if self.history.len() != 1 {
            return Err(SimError::InvalidAction(
                "the exploration must be the first action of a scene".into(),
            ));
        }
        let Some(plan) = self.plan.take() else {
            return Err(SimError::InvalidAction(
                "the exploration was already used".into(),
            ));
        };
        for k in 1..plan.frames {
            self.history
                .push(plan.state_at(&self.spec, &self.layout, k));
        }
        Ok(())
    }

    pub fn spec(&self) -> &SceneSpec {
        &self.spec
    }

    pub fn seed(&self) -> u64 {
        self.seed
    }

    /// Frames shown so far (the current frame is `frame_count() - 1`).
    pub fn frame_count(&self) -> usize {
        self.history.len()
    }

    pub fn link_count(&self) -> usize {
        self.layout.link_owner.len()
    }

    pub fn joint_count(&self) -> usize {
        self.layout.joint_owner.len()
    }

    /// Global link id of `object`'s link `link`.
    pub fn link_id(&self, object: usize, link: usize) -> Option<usize> {
        let first = *self.layout.link_offset.get(object)?;
        (link < self.spec.objects[object].links.len()).then_some(first + link)
    }

    /// Global joint id of `object`'s joint `joint`.
    pub fn joint_id(&self, object: usize, joint: usize) -> Option<usize> {
        let first = *self.layout.joint_offset.get(object)?;
        (joint < self.spec.objects[object].joints.len()).then_some(first + joint)
    }

    fn current(&self) -> &FrameState {
        // The history always holds the initial frame.
        &self.history[self.history.len() - 1]
    }

    /// Current joint values of an object (radians / pixels).
    pub fn joint_values(&self, object: usize) -> Option<&[f64]> {
        self.current()
            .objects
            .get(object)
            .map(|o| o.joints.as_slice())
    }

    /// Current value of a joint by global id.
    pub fn joint_value(&self, joint: usize) -> Option<f64> {
        let &(o, j) = self.layout.joint_owner.get(joint)?;
        Some(self.current().objects[o].joints[j])
    }

    /// Current `image_from_link` of a link by global id.
    pub fn link_pose(&self, link: usize) -> Option<Pose2> {
        let &(o, l) = self.layout.link_owner.get(link)?;
        let k = self.history.len() - 1;
        let st = &self.current().objects[o];
        let world = self.spec.objects[o].link_poses(&st.base, &st.joints)[l];
        Some(self.assets.camera_pose(k).compose(&world))
    }

    /// Current fingertip position of the (first) manipulator, image pixels.
    pub fn manipulator_tip(&self) -> Option<Point> {
        let k = self.history.len() - 1;
        self.current()
            .arms
            .first()
            .map(|a| self.assets.camera_pose(k).apply(a.tip))
    }

    fn geometry(&self, k: usize) -> FrameGeometry {
        let state = &self.history[k];
        let camera = self.assets.camera_pose(k);
        let mut link_poses = Vec::with_capacity(self.link_count());
        for (object, st) in self.spec.objects.iter().zip(&state.objects) {
            link_poses.extend(
                object
                    .link_poses(&st.base, &st.joints)
                    .into_iter()
                    .map(|p| camera.compose(&p)),
            );
        }
        let arms = if self.spec.nuisances.manipulator {
            state
                .arms
                .iter()
                .map(|a| {
                    self.assets
                        .arm_shapes(camera.apply(a.tip), camera.rotate(a.direction))
                })
                .collect()
        } else {
            Vec::new()
        };
        FrameGeometry {
            index: k,
            camera,
            link_poses,
            arms,
        }
    }

    /// Renders frame `k` (any frame shown so far; rendering is deterministic).
    pub fn render_frame(&self, k: usize) -> Option<RgbImage> {
        (k < self.history.len())
            .then(|| render_frame(&self.assets, &self.layout.draw_order, &self.geometry(k)))
    }

    /// Renders the current frame.
    pub fn render_current(&self) -> RgbImage {
        render_frame(
            &self.assets,
            &self.layout.draw_order,
            &self.geometry(self.history.len() - 1),
        )
    }

    fn render_range(&self, from: usize, to: usize) -> Vec<RgbImage> {
        (from..to)
            .into_par_iter()
            .map(|k| render_frame(&self.assets, &self.layout.draw_order, &self.geometry(k)))
            .collect()
    }

    /// Distance the fingertip must travel along `dir` from `p` to be out of view.
    fn out_of_view(&self, p: Point, dir: Point) -> f64 {
        let m = &self.spec.manipulator;
        exit_distance(p, dir, self.spec.width as f64, self.spec.height as f64)
            + m.tip_radius
            + m.out_of_view_margin_px
    }

    /// A quasi-static push by the manipulator, rendered over `frames` frames.
    ///
    /// The fingertip first travels to `contact` (image pixels, current frame) if it is not there,
    /// then pushes by `length_px` along `direction` (image). The contacted `link` (global id)
    /// moves about the joint to its parent: a revolute link turns by the push component
    /// perpendicular to the lever arm divided by the lever arm, a prismatic link slides by the
    /// component along its axis; a base link slides (and turns a little) with the push. The
    /// response carries a seeded relative error (friction), joint limits clamp, and the base slips
    /// slightly; the rest stays put. The contact point is treated as fixed to the link even if it
    /// is not on its surface. Returns the new frames.
    pub fn push(
        &mut self,
        link: usize,
        contact: Point,
        direction: Point,
        length_px: f64,
        frames: usize,
    ) -> Result<Vec<RgbImage>, SimError> {
        let &(o, l) = self.layout.link_owner.get(link).ok_or_else(|| {
            SimError::InvalidAction(format!(
                "no link {link} (the scene has {})",
                self.link_count()
            ))
        })?;
        let dir_image = normalize(direction).ok_or_else(|| {
            SimError::InvalidAction("push direction is zero or not finite".into())
        })?;
        if !length_px.is_finite()
            || length_px < 0.0
            || !contact[0].is_finite()
            || !contact[1].is_finite()
        {
            return Err(SimError::InvalidAction(
                "push length and contact must be finite (length >= 0)".into(),
            ));
        }
        if frames == 0 {
            return Err(SimError::InvalidAction(
                "a push needs at least one frame".into(),
            ));
        }
        let pp = self.spec.push.clone();
        let k = self.history.len() - 1;
        let camera = self.assets.camera_pose(k);
        let world_from_image = camera.inverse();
        let contact_w = world_from_image.apply(contact);
        let dir = world_from_image.rotate(dir_image);
        let push = scale(dir, length_px);
        let object = &self.spec.objects[o];
        let start = self.current().clone();
        let st = &start.objects[o];
        let poses = object.link_poses(&st.base, &st.joints);
        let contact_local = poses[l].inverse().apply(contact_w);

        let mut rng = Rng::derive(self.seed, stream::PUSH.wrapping_add(self.actions << 8));
        self.actions += 1;
        let error = rng.sign() * rng.range(pp.response_error[0], pp.response_error[1]);
        let mut target = st.clone();
        let centre = poses[0].apply(object.centre(&st.joints));
        match object.parent_joint(l) {
            Some(j) => {
                let joint = &object.joints[j];
                let nominal = match joint.kind {
                    JointKind::Revolute => {
                        let lever = sub(contact_w, poses[l].origin());
                        let r2 = dot(lever, lever);
                        if r2.sqrt() < pp.min_lever_px {
                            0.0
                        } else {
                            cross(lever, push) / r2
                        }
                    }
                    JointKind::Prismatic => {
                        let axis = poses[joint.parent]
                            .compose(&joint.parent_from_joint)
                            .rotate([1.0, 0.0]);
                        dot(push, axis)
                    }
                };
                target.joints[j] = joint.clamp(st.joints[j] + nominal * (1.0 + error));
                // The rest of the object stays put but for a small slip of the base.
                let slip = [rng.gaussian(), rng.gaussian()].map(|g| {
                    (g * pp.slip_translation_per_px * length_px)
                        .clamp(-pp.max_slip_px, pp.max_slip_px)
                });
                let turn = rng.gaussian() * pp.slip_rotation_per_px * length_px;
                target.base = Pose2::translation(slip[0], slip[1])
                    .compose(&Pose2::rotation_about(centre, turn))
                    .compose(&st.base);
            }
            None => {
                // Pushing the base slides the whole object; an off-centre push also turns it.
                let moved = scale(push, 1.0 + error);
                let lever = sub(contact_w, centre);
                let radius2 = object_vertices(object, st)
                    .iter()
                    .map(|v| dot(sub(*v, centre), sub(*v, centre)))
                    .fold(1.0, f64::max);
                let turn =
                    pp.base_rotation_gain * cross(lever, moved) / (dot(lever, lever) + radius2);
                target.base = Pose2::translation(moved[0], moved[1])
                    .compose(&Pose2::rotation_about(centre, turn))
                    .compose(&st.base);
            }
        }

        // Approach: fingertip from where it is (or from out of view, behind the push) to the contact.
        let jitter = rng.range(-pp.arm_angle_jitter_rad, pp.arm_angle_jitter_rad);
        let arm_dir = Pose2::rotation(jitter).rotate(scale(dir, -1.0));
        let (from_tip, from_dir) = match start.arms.first() {
            Some(a) => (a.tip, a.direction),
            None => (
                add(
                    contact_w,
                    scale(arm_dir, self.out_of_view(contact_w, arm_dir)),
                ),
                arm_dir,
            ),
        };
        let needs_approach = norm(sub(from_tip, contact_w)) > 1.0;
        let approach = if needs_approach && frames > 1 {
            ((frames as f64 * pp.approach_fraction).round() as usize).clamp(1, frames - 1)
        } else {
            0
        };
        let from_angle = from_dir[1].atan2(from_dir[0]);
        let mut to_angle = arm_dir[1].atan2(arm_dir[0]);
        while to_angle - from_angle > std::f64::consts::PI {
            to_angle -= std::f64::consts::TAU;
        }
        while to_angle - from_angle < -std::f64::consts::PI {
            to_angle += std::f64::consts::TAU;
        }
        let others: Vec<(ArmState, f64)> = start
            .arms
            .iter()
            .skip(1)
            .map(|a| (a.clone(), self.out_of_view(a.tip, a.direction)))
            .collect();
        let first_new = self.history.len();
        for i in 1..=approach {
            let e = ease(i as f64 / approach as f64);
            let angle = from_angle + (to_angle - from_angle) * e;
            let mut state = start.clone();
            let mut arms = vec![ArmState {
                tip: lerp_point(from_tip, contact_w, e),
                direction: [angle.cos(), angle.sin()],
                pushed_link: None,
            }];
            // Other arms (from a multi-object exploration) leave the view meanwhile.
            if i < approach {
                arms.extend(others.iter().map(|(a, d)| ArmState {
                    tip: add(a.tip, scale(a.direction, d * e)),
                    ..a.clone()
                }));
            }
            state.arms = arms;
            self.history.push(state);
        }
        let pushing = frames - approach;
        for i in 1..=pushing {
            let e = ease(i as f64 / pushing as f64);
            let mut state = start.clone();
            let obj = &mut state.objects[o];
            obj.joints = st
                .joints
                .iter()
                .zip(&target.joints)
                .map(|(a, b)| a + (b - a) * e)
                .collect();
            let b0 = st.base;
            let b1 = target.base;
            obj.base = Pose2::new(
                b0.x + (b1.x - b0.x) * e,
                b0.y + (b1.y - b0.y) * e,
                b0.theta + (b1.theta - b0.theta) * e,
            );
            let tip = object.link_poses(&obj.base, &obj.joints)[l].apply(contact_local);
            state.arms = vec![ArmState {
                tip,
                direction: [to_angle.cos(), to_angle.sin()],
                pushed_link: Some(link),
            }];
            if approach == 0 && i < pushing {
                state.arms.extend(others.iter().map(|(a, d)| ArmState {
                    tip: add(a.tip, scale(a.direction, d * e)),
                    ..a.clone()
                }));
            }
            self.history.push(state);
        }
        Ok(self.render_range(first_new, self.history.len()))
    }

    /// The manipulator leaves the view over `frames` frames (static frames if none is present).
    pub fn withdraw(&mut self, frames: usize) -> Vec<RgbImage> {
        self.actions += 1;
        let start = self.current().clone();
        let dists: Vec<f64> = start
            .arms
            .iter()
            .map(|a| self.out_of_view(a.tip, a.direction))
            .collect();
        let first_new = self.history.len();
        for i in 1..=frames {
            let e = ease(i as f64 / frames as f64);
            let mut state = start.clone();
            state.arms = if i == frames {
                Vec::new()
            } else {
                start
                    .arms
                    .iter()
                    .zip(&dists)
                    .map(|(a, d)| ArmState {
                        tip: add(a.tip, scale(a.direction, d * e)),
                        direction: a.direction,
                        pushed_link: None,
                    })
                    .collect()
            };
            self.history.push(state);
        }
        self.render_range(first_new, self.history.len())
    }

    /// Nothing moves for `frames` frames (lighting still drifts, noise changes).
    pub fn wait(&mut self, frames: usize) -> Vec<RgbImage> {
        self.actions += 1;
        let first_new = self.history.len();
        let state = self.current().clone();
        for _ in 0..frames {
            self.history.push(state.clone());
        }
        self.render_range(first_new, self.history.len())
    }

    /// Ground truth of every frame shown so far.
    pub fn truth(&self) -> GroundTruth {
        let n = self.history.len();
        let geoms: Vec<FrameGeometry> = (0..n).map(|k| self.geometry(k)).collect();
        let mut objects = Vec::new();
        let mut links = Vec::new();
        let mut joints = Vec::new();
        for (o, object) in self.spec.objects.iter().enumerate() {
            let (lo, jo) = (self.layout.link_offset[o], self.layout.joint_offset[o]);
            objects.push(ObjectTruth {
                id: o,
                name: object.name.clone(),
                links: (lo..lo + object.links.len()).collect(),
                joints: (jo..jo + object.joints.len()).collect(),
            });
            for (l, link) in object.links.iter().enumerate() {
                links.push(LinkTruth {
                    id: lo + l,
                    object: o,
                    name: link.name.clone(),
                    parent_joint: object.parent_joint(l).map(|j| jo + j),
                    parts: link.parts.iter().map(|p| p.polygons.clone()).collect(),
                    poses: geoms.iter().map(|g| g.link_poses[lo + l]).collect(),
                });
            }
            for (j, joint) in object.joints.iter().enumerate() {
                let frames: Vec<Pose2> = geoms
                    .iter()
                    .map(|g| g.link_poses[lo + joint.parent].compose(&joint.parent_from_joint))
                    .collect();
                let positions: Vec<Point> = frames.iter().map(|f| f.origin()).collect();
                let axes: Vec<Point> = match joint.kind {
                    JointKind::Prismatic => frames.iter().map(|f| f.rotate([1.0, 0.0])).collect(),
                    JointKind::Revolute => Vec::new(),
                };
                joints.push(JointTruth {
                    id: jo + j,
                    object: o,
                    name: joint.name.clone(),
                    kind: joint.kind,
                    parent: lo + joint.parent,
                    child: lo + joint.child,
                    position: positions[0],
                    axis: axes.first().copied(),
                    limits: joint.limits,
                    values: self
                        .history
                        .iter()
                        .map(|s| s.objects[o].joints[j])
                        .collect(),
                    positions,
                    axes,
                });
            }
        }
        let manipulators = (0..n)
            .map(|k| {
                let cam = geoms[k].camera;
                self.history[k]
                    .arms
                    .iter()
                    .enumerate()
                    .map(|(i, a)| ManipulatorTruth {
                        tip: cam.apply(a.tip),
                        direction: cam.rotate(a.direction),
                        pushed_link: a.pushed_link,
                        shapes: geoms[k].arms.get(i).map(|s| s.to_vec()).unwrap_or_default(),
                    })
                    .collect()
            })
            .collect();
        GroundTruth {
            width: self.spec.width,
            height: self.spec.height,
            frame_count: n,
            objects,
            links,
            joints,
            draw_order: self.layout.draw_order.clone(),
            background: geoms.iter().map(|g| g.camera).collect(),
            manipulators,
        }
    }
}

/// Records the exploratory push of `spec.frames` frames for this seed: random initial pose and
/// configuration, the manipulator comes in, pushes (every link moves relative to the table and to
/// its neighbours), and perhaps withdraws.
pub fn simulate(spec: &SceneSpec, seed: u64) -> Result<Recording, SimError> {
    let mut scene = Scene::new(spec, seed)?;
    let frames = scene.explore()?;
    Ok(Recording {
        frames,
        truth: scene.truth(),
    })
}
