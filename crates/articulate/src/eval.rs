//! `articulate eval`: simulator trials scored against ground truth.

use std::time::Instant;

use articulate_sim::{family_spec, push_starts, Scene, SceneSpec, FAMILIES};
use articulate_track::GrayImage;
use rayon::prelude::*;
use serde::Serialize;

use crate::cli::CliError;
use crate::pipeline::{self, PipelineParams};
use crate::score::{median_p95, score_model, TrialScore};
use crate::task::{reach, reach_joints, Target, TaskOutcome, TaskParams};

/// One trial's record.
#[derive(Clone, Debug, Serialize)]
pub struct Trial {
    /// Object name.
    pub object: String,
    /// Simulator seed.
    pub seed: u64,
    /// Score of the learned structure.
    pub score: Option<TrialScore>,
    /// The pipeline's error, if it failed.
    pub error: Option<String>,
    /// Features tracked through the whole sequence.
    pub complete_features: usize,
    /// Pipeline time in seconds (excluding rendering).
    pub pipeline_s: f64,
    /// Closed-loop task outcome (with `--task`).
    pub task: Option<TaskOutcome>,
    /// For a scene of several pushes, the scores of the models learned from its first `k`
    /// recordings alone, `k` = 1 .. pushes − 1 (the frames up to push `k + 1`,
    /// [`articulate_sim::push_starts`]; `None` where the pipeline failed). Empty for one push.
    pub earlier_pushes: Vec<Option<TrialScore>>,
    /// For an exploration trial (`--explore`), the pushes chosen after the scene's own, in order
    /// (`None`: none could be planned). Empty otherwise.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub explored: Vec<Option<articulate_plan::explore::ExplorePush>>,
    /// With [`EvalTask::all_joints`]: every joint's loop, in the order they ran (empty otherwise,
    /// or when the structure was wrong or the loops could not start).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub joint_tasks: Vec<crate::task::JointOutcome>,
}

/// Per body, its features' trajectories over the frames the body was observed in (all of them
/// but for a partial body).
pub fn body_tracks(joints: &articulate_joints::JointSet) -> Vec<Vec<Vec<[f32; 2]>>> {
    let g = &joints.bodies.graph;
    joints
        .bodies
        .bodies
        .iter()
        .map(|b| {
            let observed = (b.observed_frames as usize).max(1);
            b.vertices
                .iter()
                .map(|&v| {
                    let p = &g.features[v as usize].positions;
                    p[..observed.min(p.len())].to_vec()
                })
                .collect()
        })
        .collect()
}

/// The scene of a paper object (on the paper's background) or of a scene family
/// ([`articulate_sim::FAMILIES`]).
pub fn scene_spec(name: &str) -> Option<SceneSpec> {
    SceneSpec::paper(name).or_else(|| family_spec(name))
}

/// The family names of `--families`: `all` stands for every family, in [`FAMILIES`] order.
pub fn expand_families(names: &[String]) -> Result<Vec<String>, CliError> {
    let mut out: Vec<String> = Vec::new();
    for n in names {
        let add: Vec<&str> = if n == "all" {
            FAMILIES.to_vec()
        } else if FAMILIES.contains(&n.as_str()) {
            vec![n.as_str()]
        } else {
            return Err(CliError::Usage(format!(
                "unknown scene family {n:?}; one of {FAMILIES:?} or all"
            )));
        };
        for a in add {
            if !out.iter().any(|o| o == a) {
                out.push(a.to_string());
            }
        }
    }
    Ok(out)
}

/// Learn a model from simulated frames: the pipeline on their grey versions, `source` naming them.
pub fn learn_frames(
    frames: &[image::RgbImage],
    source: &str,
    spec: &SceneSpec,
    params: &PipelineParams,
) -> Result<pipeline::PipelineOutput, CliError> {
    let open = || Ok(frames.iter().map(|f| Ok(GrayImage::from_rgb8(f))));
    pipeline::run(open, source, spec.width, spec.height, params, None)
}

/// The score of a learned scene against the simulator's truth.
pub fn score_output(
    out: &pipeline::PipelineOutput,
    truth: &articulate_sim::GroundTruth,
) -> Result<TrialScore, CliError> {
    let model = serde_json::to_value(&out.model).map_err(CliError::input)?;
    Ok(score_model(&model, &body_tracks(&out.joints), truth))
}

/// The closed-loop task of a trial: the target of each kind of joint. A learned model with a
/// prismatic joint (the wooden toy, the caliper) is given the slide; any other the angle.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EvalTask {
    /// Angle between the links of a revolute joint, radians.
    pub angle_rad: f64,
    /// Slide of a prismatic joint (see [`Target::Slide`]), pixels; `None`: the middle of its
    /// observed range.
    pub slide_px: Option<f64>,
    /// Instead of one joint to `angle_rad` or `slide_px`: every joint of the model to the middle
    /// of its observed range ([`EvalTask::all_targets`]), one loop per joint
    /// ([`crate::task::reach_joints`]).
    pub all_joints: bool,
}

impl EvalTask {
    /// With [`EvalTask::all_joints`], the target of every joint of a learned model: a revolute
    /// joint's turn ([`Target::Turn`], measured on the features, so it holds for a base whose
    /// visible area does not stand for its axis) and a prismatic joint's slide, each to the
    /// middle of the range the exploration showed (it ends at one end of it).
    pub fn all_targets(model: &articulate_model::Model) -> Vec<(u32, Target)> {
        model
            .joints
            .iter()
            .map(|j| match j.kind {
                articulate_joints::JointKind::Revolute => {
                    (j.id, Target::Turn(0.5 * (j.lower + j.upper)))
                }
                _ => (j.id, Target::Slide(None)),
            })
            .collect()
    }

    /// The target for a learned model.
    pub fn target_for(&self, model: &articulate_model::Model) -> Target {
        if model
            .joints
            .iter()
            .any(|j| j.kind == articulate_joints::JointKind::Prismatic)
        {
            Target::Slide(self.slide_px)
        } else {
            Target::Angle(self.angle_rad)
        }
    }
}

/// Run one trial: simulate, learn, score, and optionally do the task. `object` is one of the
/// paper's objects or a scene family ([`scene_spec`]).
pub fn trial(
    object: &str,
    seed: u64,
    params: &PipelineParams,
    task: Option<EvalTask>,
) -> Result<Trial, CliError> {
    let spec =
        scene_spec(object).ok_or_else(|| CliError::Usage(format!("unknown object {object:?}")))?;
    let mut scene = Scene::new(&spec, seed).map_err(CliError::input)?;
    let frames = scene.explore().map_err(CliError::input)?;
    let truth = scene.truth();
    let source = format!("sim:{object}:{seed}");
    let learn = |frames: &[image::RgbImage]| learn_frames(frames, &source, &spec, params);
    // The first recordings of several: what the first pushes alone let the pipeline conclude.
    let mut earlier_pushes = Vec::new();
    for &cut in push_starts(&spec).iter().skip(1) {
        earlier_pushes.push(match learn(&frames[..cut]) {
            Ok(out) => Some(score_output(&out, &truth)?),
            Err(_) => None,
        });
    }
    let t = Instant::now();
    let result = learn(&frames);
    let pipeline_s = t.elapsed().as_secs_f64();
    let out = match result {
        Ok(o) => o,
        Err(e) => {
            return Ok(Trial {
                object: object.into(),
                seed,
                score: None,
                error: Some(e.to_string()),
                complete_features: 0,
                pipeline_s,
                task: None,
                earlier_pushes,
                explored: Vec::new(),
                joint_tasks: Vec::new(),
            })
        }
    };
    let score = score_output(&out, &truth)?;
    let (mut task_outcome, mut joint_tasks) = (None, Vec::new());
    match task {
        Some(task) if score.structure_correct && task.all_joints => {
            let targets = EvalTask::all_targets(&out.model);
            let last = frames.last().unwrap_or(&frames[0]);
            joint_tasks = match reach_joints(
                &mut scene,
                &frames[0],
                last,
                &out.joints,
                &out.model,
                &targets,
                &TaskParams::default(),
            ) {
                Ok(done) => done
                    .into_iter()
                    .map(|mut j| {
                        j.outcome.frames = Vec::new();
                        j
                    })
                    .collect(),
                // The loops could not start (a target the model cannot take, a plan error):
                // every joint fails with the reason, and the row counts the trial as failed.
                Err(e) => targets
                    .iter()
                    .map(|&(joint, target)| crate::task::JointOutcome {
                        joint,
                        outcome: TaskOutcome::failed(target, e.to_string()),
                        final_true: None,
                        predicted_bodies: Vec::new(),
                    })
                    .collect(),
            };
        }
        Some(task) if score.structure_correct => {
            let target = task.target_for(&out.model);
            task_outcome = Some(
                match reach(
                    &mut scene,
                    &frames[0],
                    &out.joints,
                    &out.model,
                    target,
                    &TaskParams::default(),
                ) {
                    // The frames are for pictures; a trial keeps only the figures (150 tasks'
                    // frames would take gigabytes).
                    Ok(t) => TaskOutcome {
                        frames: Vec::new(),
                        ..t
                    },
                    Err(e) => TaskOutcome::failed(target, e.to_string()),
                },
            );
        }
        _ => {}
    }
    Ok(Trial {
        object: object.into(),
        seed,
        complete_features: out.joints.bodies.graph.complete_len(),
        score: Some(score),
        error: None,
        pipeline_s,
        task: task_outcome,
        earlier_pushes,
        explored: Vec::new(),
        joint_tasks,
    })
}

/// Run trials for every object and seed, in parallel across trials.
pub fn run_trials(
    objects: &[String],
    seeds: std::ops::Range<u64>,
    params: &PipelineParams,
    task: Option<EvalTask>,
    progress: &(dyn Fn(&Trial) + Sync),
) -> Result<Vec<Trial>, CliError> {
    run_each(objects, seeds, |o, s| trial(o, s, params, task), progress)
}

/// `run` for every object and seed, in parallel across trials, in (object, seed) order;
/// `progress` sees each trial as it ends.
pub fn run_each(
    objects: &[String],
    seeds: std::ops::Range<u64>,
    run: impl Fn(&str, u64) -> Result<Trial, CliError> + Sync,
    progress: &(dyn Fn(&Trial) + Sync),
) -> Result<Vec<Trial>, CliError> {
    let jobs: Vec<(String, u64)> = objects
        .iter()
        .flat_map(|o| seeds.clone().map(move |s| (o.clone(), s)))
        .collect();
    let results: Vec<Result<Trial, CliError>> = jobs
        .par_iter()
        .map(|(o, s)| {
            let r = run(o, *s);
            if let Ok(t) = &r {
                progress(t);
            }
            r
        })
        .collect();
    results.into_iter().collect()
}

/// A median and a 95th percentile.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct MedianP95 {
    /// Median.
    pub median: f64,
    /// 95th percentile.
    pub p95: f64,
}

fn median_p95_of(v: &[f64]) -> Option<MedianP95> {
    median_p95(v).map(|(median, p95)| MedianP95 { median, p95 })
}

/// The objects of `trials`, in the order they first appear (consecutive runs merged).
fn objects_of(trials: &[Trial]) -> Vec<&str> {
    let mut objects: Vec<&str> = trials.iter().map(|t| t.object.as_str()).collect();
    objects.dedup();
    objects
}

/// The figures of one row of [`recordings_table`]: the trials of a scene of several pushes,
/// learned from its first `pushes` recordings (one per push, see [`articulate_sim::push_starts`]).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct RecordingsRow {
    /// Scene family.
    pub object: String,
    /// How many of its pushes (recordings) the model was learned from.
    pub pushes: usize,
    /// Of how many.
    pub of: usize,
    /// Trials with a result.
    pub trials: usize,
    /// Trials whose structure was right.
    pub structure_correct: usize,
    /// Reported joints that are wrong (coincidences among them).
    pub wrong_joints: usize,
    /// Trials with at least one wrong joint.
    pub trials_with_wrong_joints: usize,
    /// Trials right from these pushes that were not right (wrong, or the pipeline failed) from
    /// fewer: the pushes the right model took (the trials right from the first push count there).
    pub first_right_here: usize,
}

/// Results of the scenes of several pushes, per scene and number of pushes learned from (the
/// last row of a scene: all of them, the trials' own scores).
pub fn recordings_rows(trials: &[Trial]) -> Vec<RecordingsRow> {
    let wrong = |s: &TrialScore| s.joints.iter().filter(|j| !j.correct).count();
    let mut rows = Vec::new();
    for o in objects_of(trials) {
        let ts: Vec<&Trial> = trials
            .iter()
            .filter(|t| t.object == o && !t.earlier_pushes.is_empty())
            .collect();
        let Some(of) = ts.iter().map(|t| t.earlier_pushes.len() + 1).max() else {
            continue;
        };
        // Per trial, its score after 1, 2, ... pushes, and the first count it was right at.
        let all: Vec<Vec<Option<&TrialScore>>> = ts
            .iter()
            .map(|t| {
                let earlier = t.earlier_pushes.iter().map(Option::as_ref);
                earlier.chain(std::iter::once(t.score.as_ref())).collect()
            })
            .collect();
        let first_right: Vec<Option<usize>> = all
            .iter()
            .map(|v| {
                v.iter()
                    .position(|s| s.is_some_and(|s| s.structure_correct))
            })
            .collect();
        for k in 0..of {
            let at: Vec<&TrialScore> = all.iter().filter_map(|v| *v.get(k)?).collect();
            rows.push(RecordingsRow {
                object: o.to_string(),
                pushes: k + 1,
                of,
                trials: at.len(),
                structure_correct: at.iter().filter(|s| s.structure_correct).count(),
                wrong_joints: at.iter().map(|s| wrong(s)).sum(),
                trials_with_wrong_joints: at.iter().filter(|s| wrong(s) > 0).count(),
                first_right_here: first_right.iter().filter(|&&f| f == Some(k)).count(),
            });
        }
    }
    rows
}

/// Markdown table of [`recordings_rows`] (empty when no trial has several pushes).
pub fn recordings_table(trials: &[Trial]) -> String {
    let rows = recordings_rows(trials);
    if rows.is_empty() {
        return String::new();
    }
    let mut s = String::from(
        "| scene | learned from | trials | structure correct | first right here | wrong joints (trials with any) |\n|---|---|---|---|---|---|\n",
    );
    for r in rows {
        s += &format!(
            "| {} | {} of {} pushes | {} | {} | {} | {} ({}) |\n",
            r.object,
            r.pushes,
            r.of,
            r.trials,
            r.structure_correct,
            r.first_right_here,
            r.wrong_joints,
            r.trials_with_wrong_joints
        );
    }
    s
}

/// The figures of one row of [`structure_table`].
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct StructureRow {
    /// Object name.
    pub object: String,
    /// Trials of it.
    pub trials: usize,
    /// Trials whose learned structure was right.
    pub structure_correct: usize,
    /// The same, percent of the trials.
    pub structure_correct_pct: f64,
    /// Revolute joint position errors, pixels (`None` without revolute joints).
    pub revolute_error_px: Option<MedianP95>,
    /// Prismatic axis errors, degrees (`None` without prismatic joints).
    pub prismatic_axis_error_deg: Option<MedianP95>,
    /// Median number of features tracked through the whole sequence.
    pub features_tracked_through_median: f64,
    /// Median pipeline time, seconds.
    pub pipeline_s_median: f64,
}

/// Structure results per object (the figures of [`structure_table`]).
pub fn structure_rows(trials: &[Trial]) -> Vec<StructureRow> {
    objects_of(trials)
        .into_iter()
        .map(|o| {
            let ts: Vec<&Trial> = trials.iter().filter(|t| t.object == o).collect();
            let ok = ts
                .iter()
                .filter(|t| t.score.as_ref().is_some_and(|s| s.structure_correct))
                .count();
            let rev: Vec<f64> = ts
                .iter()
                .filter_map(|t| t.score.as_ref())
                .flat_map(|s| s.revolute_errors_px.clone())
                .collect();
            let pri: Vec<f64> = ts
                .iter()
                .filter_map(|t| t.score.as_ref())
                .flat_map(|s| s.prismatic_axis_errors_deg.clone())
                .collect();
            let feats: Vec<f64> = ts.iter().map(|t| t.complete_features as f64).collect();
            let times: Vec<f64> = ts.iter().map(|t| t.pipeline_s).collect();
            StructureRow {
                object: o.to_string(),
                trials: ts.len(),
                structure_correct: ok,
                structure_correct_pct: 100.0 * ok as f64 / ts.len().max(1) as f64,
                revolute_error_px: median_p95_of(&rev),
                prismatic_axis_error_deg: median_p95_of(&pri),
                features_tracked_through_median: median_p95(&feats).map_or(0.0, |m| m.0),
                pipeline_s_median: median_p95(&times).map_or(0.0, |m| m.0),
            }
        })
        .collect()
}

fn fmt_median_p95(v: Option<MedianP95>) -> String {
    v.map_or("–".to_string(), |m| {
        format!("{:.2} / {:.2}", m.median, m.p95)
    })
}

/// Markdown table of structure results per object.
pub fn structure_table(trials: &[Trial]) -> String {
    let mut s = String::from("| object | trials | structure correct | revolute error median / p95 (px) | prismatic axis error median / p95 (°) | features tracked through (median) | pipeline time median (s) |\n|---|---|---|---|---|---|---|\n");
    for r in structure_rows(trials) {
        s += &format!(
            "| {} | {} | {} ({:.0}%) | {} | {} | {:.0} | {:.2} |\n",
            r.object,
            r.trials,
            r.structure_correct,
            r.structure_correct_pct,
            fmt_median_p95(r.revolute_error_px),
            fmt_median_p95(r.prismatic_axis_error_deg),
            r.features_tracked_through_median,
            r.pipeline_s_median,
        );
    }
    s
}

/// Lower edges of the confidence bins of [`reliability_rows`].
pub const CONFIDENCE_BINS: [f64; 6] = [0.0, 0.5, 0.7, 0.9, 0.99, 0.999];

/// One confidence bin of [`reliability_table`]: the joints reported with a confidence in
/// `[low, high)` (the last bin includes 1) and how many of them are right.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ReliabilityRow {
    /// Lower edge of the bin.
    pub low: f64,
    /// Upper edge.
    pub high: f64,
    /// Joints reported in it.
    pub joints: usize,
    /// Their mean confidence.
    pub mean_confidence: f64,
    /// How many are right (a true joint of that type between the right links).
    pub correct: usize,
}

/// Reliability of the reported confidences over all trials: per bin of [`CONFIDENCE_BINS`], the
/// joints reported, their mean confidence and the fraction right. A calibrated confidence has
/// the fraction right equal to the mean confidence in every bin.
pub fn reliability_rows(trials: &[Trial]) -> Vec<ReliabilityRow> {
    let verdicts: Vec<&crate::score::JointVerdict> = trials
        .iter()
        .filter_map(|t| t.score.as_ref())
        .flat_map(|s| &s.joints)
        .collect();
    CONFIDENCE_BINS
        .iter()
        .enumerate()
        .map(|(i, &low)| {
            let high = CONFIDENCE_BINS.get(i + 1).copied().unwrap_or(1.0);
            let last = i + 1 == CONFIDENCE_BINS.len();
            let inside: Vec<&&crate::score::JointVerdict> = verdicts
                .iter()
                .filter(|v| v.confidence >= low && (v.confidence < high || last))
                .collect();
            let n = inside.len();
            ReliabilityRow {
                low,
                high,
                joints: n,
                mean_confidence: if n > 0 {
                    inside.iter().map(|v| v.confidence).sum::<f64>() / n as f64
                } else {
                    f64::NAN
                },
                correct: inside.iter().filter(|v| v.correct).count(),
            }
        })
        .collect()
}

/// Markdown reliability table of the reported joints' confidences ([`reliability_rows`]), and
/// the true joints no reported joint matched.
pub fn reliability_table(trials: &[Trial]) -> String {
    let mut s = String::from(
        "| confidence | joints reported | mean confidence | right | fraction right |\n|---|---|---|---|---|\n",
    );
    for r in reliability_rows(trials) {
        if r.joints == 0 {
            s += &format!("| [{:.3}, {:.3}) | 0 | – | – | – |\n", r.low, r.high);
            continue;
        }
        s += &format!(
            "| [{:.3}, {} | {} | {:.4} | {} | {:.3} |\n",
            r.low,
            if r.high >= 1.0 {
                "1]".to_string()
            } else {
                format!("{:.3})", r.high)
            },
            r.joints,
            r.mean_confidence,
            r.correct,
            r.correct as f64 / r.joints as f64
        );
    }
    let missed: usize = trials
        .iter()
        .filter_map(|t| t.score.as_ref())
        .map(|s| {
            s.problems
                .iter()
                .filter(|p| p.starts_with("missed "))
                .count()
        })
        .sum();
    s += &format!("\nTrue joints no reported joint matched: {missed}.\n");
    s
}

/// The figures of one row of [`task_table`].
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct TaskRow {
    /// Object name.
    pub object: String,
    /// Trials of it.
    pub trials: usize,
    /// Trials in which the task ran (the structure was right).
    pub task_run: usize,
    /// The unit of the tolerance and the errors: `"deg"` (angle tasks), `"px"` (slides), or
    /// `"deg/px"` when the object's trials had both.
    pub unit: String,
    /// Tasks that stopped with an error or whose end the truth cannot score (no final figure).
    pub failed: usize,
    /// Tasks whose true final configuration is within `tolerance` of the target.
    pub within_tolerance: usize,
    /// The same, percent of the trials.
    pub within_tolerance_pct: f64,
    /// The tolerance, in `unit`.
    pub tolerance: f64,
    /// Final true errors of the tasks that were not `failed`, in `unit`.
    pub final_error: Option<MedianP95>,
    /// Median number of pushes.
    pub pushes_median: f64,
}

/// The closed-loop task per object (the figures of [`task_table`]): within `tolerance` degrees
/// of the target angle, or pixels of the target slide.
pub fn task_rows(trials: &[Trial], tolerance: f64) -> Vec<TaskRow> {
    objects_of(trials)
        .into_iter()
        .map(|o| {
            let ts: Vec<&Trial> = trials.iter().filter(|t| t.object == o).collect();
            let tasks: Vec<&TaskOutcome> = ts.iter().filter_map(|t| t.task.as_ref()).collect();
            let errs: Vec<f64> = tasks.iter().filter_map(|t| t.true_error()).collect();
            let ok = errs.iter().filter(|&&e| e <= tolerance).count();
            let pushes: Vec<f64> = tasks.iter().map(|t| t.pushes.len() as f64).collect();
            let units: std::collections::BTreeSet<&str> = tasks.iter().map(|t| t.unit).collect();
            let unit = match units.len() {
                0 => "deg".to_string(),
                1 => units.iter().next().map_or("deg", |u| u).to_string(),
                _ => "deg/px".to_string(),
            };
            TaskRow {
                object: o.to_string(),
                trials: ts.len(),
                task_run: tasks.len(),
                unit,
                failed: tasks.len() - errs.len(),
                within_tolerance: ok,
                within_tolerance_pct: 100.0 * ok as f64 / ts.len().max(1) as f64,
                tolerance,
                final_error: median_p95_of(&errs),
                pushes_median: median_p95(&pushes).map_or(0.0, |m| m.0),
            }
        })
        .collect()
}

/// Markdown table of the closed-loop task per object.
pub fn task_table(trials: &[Trial], tolerance: f64) -> String {
    let mut s = format!("| object | trials | task run | failed (no final figure) | within {tolerance}° or {tolerance} px of target (truth) | final error median / p95 | pushes median |\n|---|---|---|---|---|---|---|\n");
    for r in task_rows(trials, tolerance) {
        let unit = match r.unit.as_str() {
            "deg" => "°",
            "px" => " px",
            _ => " (° / px)",
        };
        s += &format!(
            "| {} | {} | {} | {} | {} ({:.0}%) | {}{} | {:.0} |\n",
            r.object,
            r.trials,
            r.task_run,
            r.failed,
            r.within_tolerance,
            r.within_tolerance_pct,
            fmt_median_p95(r.final_error),
            if r.final_error.is_some() { unit } else { "" },
            r.pushes_median,
        );
    }
    s
}

/// The trials of [`task_table`] that missed, one phrase each in the trials' order: the task ended
/// beyond `tolerance` of its target by the truth (with the true and the measured end), had no
/// final figure (with the loop's reason), or did not run (the structure was wrong, or the
/// pipeline failed).
pub fn task_misses(trials: &[Trial], tolerance: f64) -> Vec<String> {
    trials
        .iter()
        .filter_map(|t| {
            let name = format!("{} {}", t.object, t.seed);
            let Some(task) = &t.task else {
                let why = match (&t.error, &t.score) {
                    (Some(e), _) => format!("the pipeline failed: {e}"),
                    (None, Some(s)) if !s.structure_correct => "the structure was wrong".into(),
                    _ => "no task".into(),
                };
                return Some(format!("{name} (not run: {why})"));
            };
            let unit = if task.unit == "px" { " px" } else { "°" };
            match task.true_error() {
                Some(e) if e <= tolerance => None,
                Some(_) => Some(format!(
                    "{name} ({:.2}{unit} true, {:.2}{unit} measured)",
                    task.true_value.unwrap_or(f64::NAN),
                    task.measured
                )),
                None => Some(format!(
                    "{name} (no final figure: {})",
                    task.reason
                        .as_deref()
                        .unwrap_or("the truth cannot score the end")
                )),
            }
        })
        .collect()
}

/// One row of [`joints_task_table`]: every joint of an object brought to a target, per object.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct JointsTaskRow {
    /// Object name.
    pub object: String,
    /// Trials of it.
    pub trials: usize,
    /// Trials in which the loops ran (the structure was right and the targets could be planned).
    pub task_run: usize,
    /// Trials in which some joint has no final figure (its loop stopped with an error, or the
    /// truth cannot score its end).
    pub failed: usize,
    /// Trials in which every joint ends within the tolerance of its target (the truth once every
    /// loop has run: a later loop may move an earlier joint).
    pub all_within_tolerance: usize,
    /// Joints scored, and those within the tolerance.
    pub joints: usize,
    /// Of `joints`.
    pub joints_within_tolerance: usize,
    /// Joints whose loop reported its target reached but that end beyond the tolerance by the
    /// truth (the robot's own measure was wrong).
    pub reached_but_off: usize,
    /// Revolute joints' final true errors, degrees.
    pub turn_error_deg: Option<MedianP95>,
    /// Prismatic joints' final true errors, pixels.
    pub slide_error_px: Option<MedianP95>,
    /// Median number of pushes per trial, all loops together.
    pub pushes_median: f64,
}

/// The all-joints task per object ([`EvalTask::all_joints`]): within `tolerance` degrees of a
/// revolute joint's target turn, or pixels of a prismatic joint's target slide.
pub fn joints_task_rows(trials: &[Trial], tolerance: f64) -> Vec<JointsTaskRow> {
    let error = |j: &crate::task::JointOutcome| j.final_true.map(|v| (v - j.outcome.target).abs());
    objects_of(trials)
        .into_iter()
        .map(|o| {
            let ts: Vec<&Trial> = trials.iter().filter(|t| t.object == o).collect();
            let run: Vec<&Trial> = ts
                .iter()
                .copied()
                .filter(|t| !t.joint_tasks.is_empty())
                .collect();
            let failed = run
                .iter()
                .filter(|t| t.joint_tasks.iter().any(|j| error(j).is_none()))
                .count();
            let all_ok = run
                .iter()
                .filter(|t| {
                    t.joint_tasks
                        .iter()
                        .all(|j| error(j).is_some_and(|e| e <= tolerance))
                })
                .count();
            let scored: Vec<(&str, f64)> = run
                .iter()
                .flat_map(|t| t.joint_tasks.iter())
                .filter_map(|j| Some((j.outcome.unit, error(j)?)))
                .collect();
            let of = |unit: &str| -> Vec<f64> {
                scored.iter().filter(|s| s.0 == unit).map(|s| s.1).collect()
            };
            let pushes: Vec<f64> = run
                .iter()
                .map(|t| {
                    t.joint_tasks
                        .iter()
                        .map(|j| j.outcome.pushes.len())
                        .sum::<usize>() as f64
                })
                .collect();
            JointsTaskRow {
                object: o.to_string(),
                trials: ts.len(),
                task_run: run.len(),
                failed,
                all_within_tolerance: all_ok,
                joints: scored.len(),
                joints_within_tolerance: scored.iter().filter(|s| s.1 <= tolerance).count(),
                reached_but_off: run
                    .iter()
                    .flat_map(|t| t.joint_tasks.iter())
                    .filter(|j| j.outcome.reached && error(j).is_some_and(|e| e > tolerance))
                    .count(),
                turn_error_deg: median_p95_of(&of("deg")),
                slide_error_px: median_p95_of(&of("px")),
                pushes_median: median_p95(&pushes).map_or(0.0, |m| m.0),
            }
        })
        .collect()
}

/// Markdown table of the all-joints task per object.
pub fn joints_task_table(trials: &[Trial], tolerance: f64) -> String {
    let mut s = format!("| object | trials | task run | failed (a joint without final figure) | every joint within {tolerance}° / {tolerance} px (truth) | joints within | reported reached but off | turn error median / p95 (°) | slide error median / p95 (px) | pushes median |\n|---|---|---|---|---|---|---|---|---|---|\n");
    for r in joints_task_rows(trials, tolerance) {
        s += &format!(
            "| {} | {} | {} | {} | {} ({:.0}%) | {} of {} | {} | {} | {} | {:.0} |\n",
            r.object,
            r.trials,
            r.task_run,
            r.failed,
            r.all_within_tolerance,
            100.0 * r.all_within_tolerance as f64 / r.trials.max(1) as f64,
            r.joints_within_tolerance,
            r.joints,
            r.reached_but_off,
            fmt_median_p95(r.turn_error_deg),
            fmt_median_p95(r.slide_error_px),
            r.pushes_median,
        );
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::score::{JointVerdict, TrialScore};

    /// A trial whose joints' loops ended at `ends`: (target, final truth) in degrees for turns,
    /// pixels for slides (`slide`), `None` where the truth cannot score it.
    fn joint_trial(ends: &[(f64, Option<f64>, bool)]) -> Trial {
        let mut t = trial(&[(1.0, true)], 0);
        // Every loop says it reached its target.
        t.joint_tasks = ends
            .iter()
            .enumerate()
            .map(|(k, &(target, end, slide))| {
                let goal = if slide {
                    Target::Slide(Some(target))
                } else {
                    Target::Turn(target.to_radians())
                };
                let mut outcome = TaskOutcome::failed(goal, String::new());
                outcome.reached = true;
                let push = articulate_plan::Push {
                    contact: [0.0; 2],
                    direction: [1.0, 0.0],
                    length_px: 1.0,
                    lever_px: 0.0,
                    current: 0.0,
                    target: 0.0,
                    displacement: 0.0,
                    step: 0.0,
                    rotation: 0.0,
                };
                outcome.pushes = vec![push; 2];
                crate::task::JointOutcome {
                    joint: k as u32,
                    outcome,
                    final_true: end,
                    predicted_bodies: Vec::new(),
                }
            })
            .collect();
        t
    }

    #[test]
    fn the_joints_task_counts_a_trial_when_every_joint_ends_within_tolerance() {
        let trials = vec![
            joint_trial(&[(10.0, Some(11.0), false), (20.0, Some(21.5), true)]),
            // One joint 3° off: the trial misses, its other joint still counts.
            joint_trial(&[(10.0, Some(13.0), false), (-5.0, Some(-5.5), false)]),
            // A joint the truth cannot score: failed, and not within.
            joint_trial(&[(10.0, None, false), (30.0, Some(30.0), false)]),
            // The structure was wrong: no loops.
            trial(&[(1.0, false)], 1),
        ];
        let rows = joints_task_rows(&trials, 2.0);
        assert_eq!(rows.len(), 1);
        let r = &rows[0];
        assert_eq!(
            (r.trials, r.task_run, r.failed, r.all_within_tolerance),
            (4, 3, 1, 1)
        );
        assert_eq!((r.joints, r.joints_within_tolerance), (5, 4));
        assert_eq!(r.reached_but_off, 1);
        let turn = r.turn_error_deg.unwrap();
        assert!((turn.median - 0.5).abs() < 1e-9, "{turn:?}");
        assert!((r.slide_error_px.unwrap().median - 1.5).abs() < 1e-9);
        assert_eq!(r.pushes_median, 4.0);
        let table = joints_task_table(&trials, 2.0);
        assert!(
            table.contains("| x | 4 | 3 | 1 | 1 (25%) | 4 of 5 |"),
            "{table}"
        );
    }

    #[test]
    fn the_task_misses_name_each_trial_and_why() {
        let target = Target::Angle(90f64.to_radians());
        let ended = |seed: u64, truth: Option<f64>| {
            let mut t = trial(&[(1.0, true)], 0);
            t.seed = seed;
            let mut task = TaskOutcome::failed(target, "a joint limit".into());
            task.true_value = truth;
            task.measured = 90.1;
            t.task = Some(task);
            t
        };
        let mut not_run = trial(&[(1.0, false)], 1);
        not_run.seed = 7;
        let trials = vec![
            ended(1, Some(91.5)),
            ended(2, Some(87.5)),
            ended(3, None),
            not_run,
        ];
        assert_eq!(
            task_misses(&trials, 2.0),
            vec![
                "x 2 (87.50° true, 90.10° measured)".to_string(),
                "x 3 (no final figure: a joint limit)".to_string(),
                "x 7 (not run: the structure was wrong)".to_string(),
            ]
        );
    }

    fn trial(joints: &[(f64, bool)], missed: usize) -> Trial {
        Trial {
            object: "x".into(),
            seed: 0,
            score: Some(TrialScore {
                structure_correct: missed == 0 && joints.iter().all(|j| j.1),
                problems: (0..missed).map(|k| format!("missed joint {k}")).collect(),
                revolute_errors_px: Vec::new(),
                prismatic_axis_errors_deg: Vec::new(),
                body_labels: Vec::new(),
                body_features: Vec::new(),
                joints: joints
                    .iter()
                    .map(|&(confidence, correct)| JointVerdict {
                        kind: "revolute".into(),
                        confidence,
                        correct,
                        evidence: Default::default(),
                    })
                    .collect(),
            }),
            error: None,
            complete_features: 0,
            pipeline_s: 0.0,
            task: None,
            explored: Vec::new(),
            joint_tasks: Vec::new(),
            earlier_pushes: Vec::new(),
        }
    }

    #[test]
    fn recording_rows_count_per_number_of_pushes() {
        // Three pushes: wrong, right, right; and right, wrong (a coincidence), right.
        let score = |ok: bool| trial(&[(1.0, ok)], 0).score;
        let mut a = trial(&[(1.0, true)], 0);
        a.earlier_pushes = vec![score(false), score(true)];
        let mut b = trial(&[(1.0, true)], 0);
        b.earlier_pushes = vec![score(true), score(false)];
        let rows = recordings_rows(&[a, b, trial(&[], 0)]);
        let got: Vec<(usize, usize, usize, usize, usize)> = rows
            .iter()
            .map(|r| {
                assert_eq!((r.of, r.trials), (3, 2));
                (
                    r.pushes,
                    r.structure_correct,
                    r.first_right_here,
                    r.wrong_joints,
                    r.trials_with_wrong_joints,
                )
            })
            .collect();
        assert_eq!(got, vec![(1, 1, 1, 1, 1), (2, 1, 1, 1, 1), (3, 2, 0, 0, 0)]);
        // One push only: no table.
        assert!(recordings_table(&[trial(&[(1.0, true)], 0)]).is_empty());
    }

    #[test]
    fn reliability_bins_count_joints_and_the_right_ones() {
        let trials = [
            trial(&[(1.0, true), (0.95, false), (0.6, true)], 1),
            trial(&[(0.9995, true), (0.95, true), (0.2, false)], 2),
        ];
        let rows = reliability_rows(&trials);
        let by_low = |low: f64| rows.iter().find(|r| r.low == low).unwrap();
        assert_eq!((by_low(0.0).joints, by_low(0.0).correct), (1, 0));
        assert_eq!((by_low(0.5).joints, by_low(0.5).correct), (1, 1));
        assert_eq!((by_low(0.7).joints, by_low(0.7).correct), (0, 0));
        assert_eq!((by_low(0.9).joints, by_low(0.9).correct), (2, 1));
        assert!((by_low(0.9).mean_confidence - 0.95).abs() < 1e-12);
        // The last bin holds confidence 1 exactly.
        assert_eq!((by_low(0.999).joints, by_low(0.999).correct), (2, 2));
        let table = reliability_table(&trials);
        assert!(table.contains("True joints no reported joint matched: 3."));
        assert!(
            table.contains("| [0.999, 1] | 2 | 0.9998 | 2 | 1.000 |"),
            "{table}"
        );
    }
}
