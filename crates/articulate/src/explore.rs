//! Exploration in the simulator (issue 6): the scene's exploratory push, then pushes chosen one at
//! a time, the model learned again from all the frames after each.
//!
//! After every push the pipeline runs on every frame so far, as for several recordings of one
//! scene (`articulate run push_1/ push_2/`), and the model is scored against the ground truth.
//! The next push comes from [`articulate_plan::explore`]: [`Policy::Adaptive`] pushes where the
//! model lacks evidence (moving features no body explains, else the least-evidenced relation);
//! [`Policy::Fixed`] pushes the object's bodies in a fixed order, the comparison. The pushes are
//! the simulator's quasi-static one-link pushes ([`Scene::push`]), as in the closed-loop task;
//! the manipulator withdraws after each so the next push starts from a clear view.

use articulate_graph::Motion;
use articulate_joints::{JointKind, JointSet, Relation};
use articulate_model::Model;
use articulate_plan::explore::{
    adaptive_push, fixed_push, ExploreBody, ExploreJoint, ExploreParams, ExplorePush,
    ExploreRelation,
};
use articulate_plan::rigid_fit;
use articulate_sim::Scene;
use serde::Serialize;

use crate::cli::CliError;
use crate::eval::{learn_frames, scene_spec, score_output, Trial};
use crate::pipeline::{PipelineOutput, PipelineParams};
use crate::task::link_touched;

/// How the next push is chosen.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum Policy {
    /// From the current model's lack of evidence ([`adaptive_push`]).
    Adaptive,
    /// The object's bodies in a fixed order ([`fixed_push`]).
    Fixed,
}

impl Policy {
    /// Lowercase name.
    pub fn name(self) -> &'static str {
        match self {
            Policy::Adaptive => "adaptive",
            Policy::Fixed => "fixed",
        }
    }
}

/// Exploration settings.
#[derive(Clone, Debug, Serialize)]
pub struct ExploreSettings {
    /// How the pushes after the first are chosen.
    pub policy: Policy,
    /// Pushes in all, the scene's exploratory push included.
    pub pushes: u32,
    /// Frames rendered per chosen push.
    pub frames_per_push: usize,
    /// Frames in which the manipulator withdraws after a chosen push.
    pub withdraw_frames: usize,
    /// The push chooser's parameters.
    pub params: ExploreParams,
}

impl Default for ExploreSettings {
    fn default() -> Self {
        ExploreSettings {
            policy: Policy::Adaptive,
            pushes: 3,
            frames_per_push: 20,
            withdraw_frames: 6,
            params: ExploreParams::default(),
        }
    }
}

/// What the chooser needs from a learned scene, at its last frame: bodies, relations, and the
/// rigid groups of moving features no body holds.
pub fn explore_inputs(
    joints: &JointSet,
    model: &Model,
) -> (Vec<ExploreBody>, Vec<ExploreRelation>, Vec<Vec<[f64; 2]>>) {
    let g = &joints.bodies.graph;
    let last = (g.frames as usize).saturating_sub(1);
    let at = |v: u32, k: usize| {
        let p = g.features[v as usize].positions[k];
        [p[0] as f64, p[1] as f64]
    };
    let background = model.background.map(|b| b as usize);
    let pair = |i: usize, j: usize| {
        let key = [i.min(j) as u32, i.max(j) as u32];
        joints.pairs.iter().find(|p| p.bodies == key)
    };
    let bodies: Vec<ExploreBody> = joints
        .bodies
        .bodies
        .iter()
        .enumerate()
        .map(|(k, b)| ExploreBody {
            points: b.vertices.iter().map(|&v| at(v, last)).collect(),
            background: Some(k) == background,
            relative_motion_px: match background {
                Some(bg) if bg != k => pair(bg, k).map_or(0.0, |p| p.relative_motion_px),
                _ => 0.0,
            },
        })
        .collect();
    // Body `b`'s rigid motion from frame 0 to the last frame.
    let motion = |b: usize| {
        let vs = &joints.bodies.bodies[b].vertices;
        let src: Vec<[f64; 2]> = vs.iter().map(|&v| at(v, 0)).collect();
        let dst: Vec<[f64; 2]> = vs.iter().map(|&v| at(v, last)).collect();
        rigid_fit(&src, &dst).ok()
    };
    let sigma = |p: &articulate_joints::PairEvidence| {
        p.relative_motion_px / p.noise_px.max(f64::from(joints.noise_px)).max(1e-6)
    };
    let mut relations = Vec::new();
    for j in &joints.joints {
        let [a, b] = [j.bodies[0] as usize, j.bodies[1] as usize];
        let Some(p) = pair(a, b) else { continue };
        let Some(m) = motion(a) else { continue };
        let joint = match j.kind {
            JointKind::Revolute => ExploreJoint::Revolute {
                pivot: m.apply(j.position),
            },
            JointKind::Prismatic => {
                let axis = j.axis.unwrap_or([1.0, 0.0]);
                let (s, c) = m.theta.sin_cos();
                ExploreJoint::Prismatic {
                    axis: [c * axis[0] - s * axis[1], s * axis[0] + c * axis[1]],
                }
            }
        };
        relations.push(ExploreRelation {
            bodies: [a, b],
            joint,
            evidence: sigma(p),
        });
    }
    for p in &joints.pairs {
        if matches!(p.relation, Relation::Unobserved | Relation::Rigid) {
            relations.push(ExploreRelation {
                bodies: [p.bodies[0] as usize, p.bodies[1] as usize],
                joint: ExploreJoint::None,
                evidence: sigma(p),
            });
        }
    }
    // Rigid groups of moving features in no body: the clustering's own clusters of them.
    let moving =
        articulate_graph::motions(&g.features[..g.complete_len()], g.tolerance.tolerance_px);
    let loose: Vec<u32> = joints
        .bodies
        .noise
        .iter()
        .copied()
        .filter(|&v| moving.get(v as usize) == Some(&Motion::Moving))
        .collect();
    let local = |v: u32| loose.binary_search(&v).ok().map(|k| k as u32);
    let induced: Vec<[u32; 2]> = g
        .edges
        .iter()
        .filter_map(|e| Some([local(e[0])?, local(e[1])?]))
        .collect();
    let min = joints.bodies.params.min_body_features.max(2) as usize;
    let unexplained = articulate_cluster::hcs(loose.len() as u32, &induced, &joints.bodies.params)
        .map(|c| {
            c.clusters
                .into_iter()
                .filter(|cl| cl.len() >= min)
                .map(|cl| cl.iter().map(|&k| at(loose[k as usize], last)).collect())
                .collect()
        })
        .unwrap_or_default();
    (bodies, relations, unexplained)
}

/// The next push of `policy` (`round`: pushes chosen before this one) on a learned scene.
pub fn next_push(
    out: &PipelineOutput,
    policy: Policy,
    round: usize,
    params: &ExploreParams,
) -> Result<ExplorePush, articulate_plan::PlanError> {
    let (bodies, relations, unexplained) = explore_inputs(&out.joints, &out.model);
    choose(&bodies, &relations, &unexplained, policy, round, params)
}

/// The push of `policy` given the chooser's inputs ([`explore_inputs`]).
fn choose(
    bodies: &[ExploreBody],
    relations: &[ExploreRelation],
    unexplained: &[Vec<[f64; 2]>],
    policy: Policy,
    round: usize,
    params: &ExploreParams,
) -> Result<ExplorePush, articulate_plan::PlanError> {
    match policy {
        Policy::Adaptive => adaptive_push(bodies, relations, unexplained, params),
        Policy::Fixed => fixed_push(bodies, relations, round, params),
    }
}

/// [`explore_trial`] for every object and seed, in parallel across trials.
pub fn run_explore_trials(
    objects: &[String],
    seeds: std::ops::Range<u64>,
    params: &PipelineParams,
    settings: &ExploreSettings,
    progress: &(dyn Fn(&Trial) + Sync),
) -> Result<Vec<Trial>, CliError> {
    crate::eval::run_each(
        objects,
        seeds,
        |o, s| explore_trial(o, s, params, settings),
        progress,
    )
}

/// One exploration trial: the scene's exploratory push, then `settings.pushes - 1` chosen pushes,
/// the model learned and scored after each. The trial's `score` is the last model's, its
/// `earlier_pushes` the scores after each earlier push, its `explored` the pushes chosen; its object is named
/// `"OBJECT, POLICY pushes"`. A push that cannot be planned or touches no link ends the trial there
/// (its later scores repeat the last one, so the pushes it took still count).
pub fn explore_trial(
    object: &str,
    seed: u64,
    params: &PipelineParams,
    settings: &ExploreSettings,
) -> Result<Trial, CliError> {
    let spec =
        scene_spec(object).ok_or_else(|| CliError::Usage(format!("unknown object {object:?}")))?;
    let mut scene = Scene::new(&spec, seed).map_err(CliError::input)?;
    let mut frames = scene.explore().map_err(CliError::input)?;
    let mut pipeline_s = 0.0;
    let source = format!("sim:{object}:{seed}");
    let mut learn = |frames: &[image::RgbImage]| {
        let t = std::time::Instant::now();
        let out = learn_frames(frames, &source, &spec, params);
        pipeline_s += t.elapsed().as_secs_f64();
        out
    };
    let mut scores = Vec::new();
    let mut pushes = Vec::new();
    let mut last_out = None;
    let mut stopped = false;
    for round in 0..settings.pushes.max(1) as usize {
        if stopped {
            scores.push(scores.last().cloned().flatten());
            continue;
        }
        let out = learn(&frames);
        let truth = scene.truth();
        let score = match &out {
            Ok(o) => Some(score_output(o, &truth)?),
            Err(_) => None,
        };
        scores.push(score);
        if round + 1 == settings.pushes.max(1) as usize {
            last_out = out.ok();
            break;
        }
        let Ok(out) = out else {
            stopped = true;
            continue;
        };
        let (bodies, relations, unexplained) = explore_inputs(&out.joints, &out.model);
        let chosen = choose(
            &bodies,
            &relations,
            &unexplained,
            settings.policy,
            round,
            &settings.params,
        );
        let push = match chosen {
            Ok(p) => p,
            Err(_) => {
                stopped = true;
                pushes.push(None);
                continue;
            }
        };
        let k = truth.frame_count - 1;
        // Unexplained features off every link (the table dragged at an outline): push where the
        // model's evidence is least instead.
        let (push, link) = match link_touched(&truth, k, push.contact) {
            Some(l) => (push, Some(l)),
            None if push.body.is_none() => {
                match adaptive_push(&bodies, &relations, &[], &settings.params) {
                    Ok(p) => {
                        let l = link_touched(&truth, k, p.contact);
                        (p, l)
                    }
                    Err(_) => (push, None),
                }
            }
            None => (push, None),
        };
        let Some(link) = link else {
            stopped = true;
            pushes.push(Some(push));
            continue;
        };
        let mut new = scene
            .push(
                link,
                push.contact,
                push.direction,
                push.length_px,
                settings.frames_per_push,
            )
            .map_err(CliError::input)?;
        new.extend(scene.withdraw(settings.withdraw_frames));
        frames.extend(new);
        pushes.push(Some(push));
        last_out = Some(out);
    }
    let score = scores.pop().flatten();
    let trial = Trial {
        object: format!("{object}, {} pushes", settings.policy.name()),
        seed,
        complete_features: last_out
            .as_ref()
            .map_or(0, |o| o.joints.bodies.graph.features.len()),
        error: score.is_none().then(|| "the pipeline failed".to_string()),
        score,
        pipeline_s,
        task: None,
        earlier_pushes: scores,
        explored: pushes,
        joint_tasks: Vec::new(),
    };
    Ok(trial)
}
