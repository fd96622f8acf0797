//! `articulate eval`: simulator trials scored against ground truth.

use std::time::Instant;

use articulate_sim::{Scene, SceneSpec};
use articulate_track::GrayImage;
use rayon::prelude::*;
use serde::Serialize;

use crate::cli::CliError;
use crate::pipeline::{self, PipelineParams};
use crate::score::{median_p95, score_model, TrialScore};
use crate::task::{reach_angle, TaskOutcome, TaskParams};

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
}

/// Per body, its features' trajectories.
pub fn body_tracks(joints: &articulate_joints::JointSet) -> Vec<Vec<Vec<[f32; 2]>>> {
    let g = &joints.bodies.graph;
    joints
        .bodies
        .bodies
        .iter()
        .map(|b| {
            b.vertices
                .iter()
                .map(|&v| g.features[v as usize].positions.clone())
                .collect()
        })
        .collect()
}

/// Run one trial: simulate, learn, score, and optionally do the task.
pub fn trial(
    object: &str,
    seed: u64,
    params: &PipelineParams,
    task: Option<f64>,
) -> Result<Trial, CliError> {
    let spec = SceneSpec::paper(object)
        .ok_or_else(|| CliError::Usage(format!("unknown object {object:?}")))?;
    let mut scene = Scene::new(&spec, seed).map_err(CliError::input)?;
    let frames = scene.explore().map_err(CliError::input)?;
    let truth = scene.truth();
    let t = Instant::now();
    let open = || Ok(frames.iter().map(|f| Ok(GrayImage::from_rgb8(f))));
    let result = pipeline::run(
        open,
        &format!("sim:{object}:{seed}"),
        spec.width,
        spec.height,
        params,
        None,
    );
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
            })
        }
    };
    let model = serde_json::to_value(&out.model).map_err(CliError::input)?;
    let score = score_model(&model, &body_tracks(&out.joints), &truth);
    let task = match task {
        Some(target) if score.structure_correct => Some(
            match reach_angle(
                &mut scene,
                &out.joints,
                &out.model,
                target,
                &TaskParams::default(),
            ) {
                Ok(t) => t,
                Err(e) => TaskOutcome::failed(target, e.to_string()),
            },
        ),
        _ => None,
    };
    Ok(Trial {
        object: object.into(),
        seed,
        complete_features: out.joints.bodies.graph.features.len(),
        score: Some(score),
        error: None,
        pipeline_s,
        task,
    })
}

/// Run trials for every object and seed, in parallel across trials.
pub fn run_trials(
    objects: &[String],
    seeds: std::ops::Range<u64>,
    params: &PipelineParams,
    task: Option<f64>,
    progress: &(dyn Fn(&Trial) + Sync),
) -> Result<Vec<Trial>, CliError> {
    let jobs: Vec<(String, u64)> = objects
        .iter()
        .flat_map(|o| seeds.clone().map(move |s| (o.clone(), s)))
        .collect();
    let results: Vec<Result<Trial, CliError>> = jobs
        .par_iter()
        .map(|(o, s)| {
            let r = trial(o, *s, params, task);
            if let Ok(t) = &r {
                progress(t);
            }
            r
        })
        .collect();
    results.into_iter().collect()
}

/// Markdown table of structure results per object.
pub fn structure_table(trials: &[Trial]) -> String {
    let mut s = String::from("| object | trials | structure correct | revolute error median / p95 (px) | prismatic axis error median / p95 (°) | features tracked through (median) | pipeline time median (s) |\n|---|---|---|---|---|---|---|\n");
    let mut objects: Vec<&str> = trials.iter().map(|t| t.object.as_str()).collect();
    objects.dedup();
    for o in objects {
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
        let fmt = |v: Option<(f64, f64)>| {
            v.map_or("–".to_string(), |(m, p)| format!("{m:.2} / {p:.2}"))
        };
        let feats: Vec<f64> = ts.iter().map(|t| t.complete_features as f64).collect();
        let times: Vec<f64> = ts.iter().map(|t| t.pipeline_s).collect();
        s += &format!(
            "| {o} | {} | {ok} ({:.0}%) | {} | {} | {:.0} | {:.2} |\n",
            ts.len(),
            100.0 * ok as f64 / ts.len().max(1) as f64,
            fmt(median_p95(&rev)),
            fmt(median_p95(&pri)),
            median_p95(&feats).map_or(0.0, |m| m.0),
            median_p95(&times).map_or(0.0, |m| m.0),
        );
    }
    s
}

/// Markdown table of the closed-loop task per object.
pub fn task_table(trials: &[Trial], tolerance_deg: f64) -> String {
    let mut s = format!("| object | trials | task run | within {tolerance_deg}° of target (true angle) | final error median / p95 (°) | pushes median |\n|---|---|---|---|---|---|\n");
    let mut objects: Vec<&str> = trials.iter().map(|t| t.object.as_str()).collect();
    objects.dedup();
    for o in objects {
        let ts: Vec<&Trial> = trials.iter().filter(|t| t.object == o).collect();
        let tasks: Vec<&TaskOutcome> = ts.iter().filter_map(|t| t.task.as_ref()).collect();
        let errs: Vec<f64> = tasks
            .iter()
            .filter_map(|t| t.true_deg.map(|d| (d - t.target_deg).abs()))
            .collect();
        let ok = errs.iter().filter(|&&e| e <= tolerance_deg).count();
        let pushes: Vec<f64> = tasks.iter().map(|t| t.pushes.len() as f64).collect();
        s += &format!(
            "| {o} | {} | {} | {ok} ({:.0}%) | {} | {:.0} |\n",
            ts.len(),
            tasks.len(),
            100.0 * ok as f64 / ts.len().max(1) as f64,
            median_p95(&errs).map_or("–".into(), |(m, p)| format!("{m:.2} / {p:.2}")),
            median_p95(&pushes).map_or(0.0, |m| m.0),
        );
    }
    s
}
