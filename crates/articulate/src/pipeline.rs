//! The whole pipeline in one process: frames → tracks → graph → bodies → joints → model.
//!
//! Every stage boundary goes through the same container encoding the stage binaries use, so
//! `articulate run` and the shell pipe `articulate-track | articulate-graph | ... | articulate-model`
//! see identical bytes and give identical models; `keep` writes those bytes to files.

use std::path::Path;
use std::time::Instant;

use articulate_cluster::{BodySet, HcsParams};
use articulate_format::Payload;
use articulate_graph::{DistanceGraph, GraphParams};
use articulate_joints::{JointParams, JointSet};
use articulate_model::{Model, ModelParams};
use articulate_track::{
    FocusSummary, FrameStats, GrayImage, TrackError, TrackSummary, TrackerParams,
};
use articulate_traj::{TrackSet, TrackStreamWriter};

use crate::cli::CliError;

/// Parameters of every stage; `Default` is the paper's configuration.
#[derive(Clone, Debug, Default, serde::Serialize)]
pub struct PipelineParams {
    /// Tracker.
    pub track: TrackerParams,
    /// Distance graph.
    pub graph: GraphParams,
    /// Clustering.
    pub hcs: HcsParams,
    /// Joint classification.
    pub joints: JointParams,
    /// Model building.
    pub model: ModelParams,
}

/// Time per stage in seconds.
#[derive(Clone, Debug, Default, serde::Serialize)]
pub struct StageTimes {
    /// Tracking (decode, detect, pyramid, LK).
    pub track_s: f64,
    /// Distance graph.
    pub graph_s: f64,
    /// HCS clustering.
    pub cluster_s: f64,
    /// Joint classification.
    pub joints_s: f64,
    /// Model.
    pub model_s: f64,
}

impl StageTimes {
    /// Sum of the stages.
    pub fn total(&self) -> f64 {
        self.track_s + self.graph_s + self.cluster_s + self.joints_s + self.model_s
    }
}

/// Everything the pipeline produced.
pub struct PipelineOutput {
    /// The tracks (as read back from the stream).
    pub tracks: TrackSet,
    /// Tracker summary (both passes).
    pub track_summary: TrackSummary,
    /// What the tracker's focus pass added.
    pub focus: FocusSummary,
    /// Joints, holding bodies and graph.
    pub joints: JointSet,
    /// The kinematic model.
    pub model: Model,
    /// Stage times.
    pub times: StageTimes,
}

fn encode<T: Payload>(v: &T, what: &str) -> Result<Vec<u8>, CliError> {
    let mut b = Vec::new();
    articulate_format::encode(&mut b, v).map_err(|p| CliError::Input(format!("{what}: {p}")))?;
    Ok(b)
}

fn decode<T: Payload>(b: &[u8], what: &str) -> Result<T, CliError> {
    articulate_format::decode::<T, _>(&mut &b[..], what).map_err(CliError::input)
}

fn keep_file(keep: Option<&Path>, name: &str, bytes: &[u8]) -> Result<(), CliError> {
    if let Some(dir) = keep {
        let p = dir.join(name);
        articulate_format::write_atomic(&p, |w| w.write_all(bytes))
            .map_err(|e| CliError::io(&p.display().to_string(), e))?;
    }
    Ok(())
}

/// Track frames from the source `open` gives (named `source_name`) into an in-memory tracks
/// stream, with the focus pass when `params.focus` enables it (then `open` is called twice, see
/// [`articulate_track::track_frames_focused`]); `on_frame` sees every tracked frame (progress).
pub fn track<F, I>(
    open: F,
    source_name: &str,
    width: u32,
    height: u32,
    params: &TrackerParams,
    on_frame: Option<&mut dyn FnMut(&FrameStats)>,
) -> Result<(Vec<u8>, TrackSummary, FocusSummary), CliError>
where
    F: FnMut() -> Result<I, TrackError>,
    I: IntoIterator<Item = Result<GrayImage, TrackError>>,
{
    let header = articulate_track::tracks_header(width, height, source_name, params);
    let mut w = TrackStreamWriter::new(Vec::new(), &header)
        .map_err(|p| CliError::Input(format!("tracks: {p}")))?;
    let (summary, focus) = articulate_track::track_frames_focused(open, params, &mut w, on_frame)
        .map_err(CliError::input)?;
    let bytes = w
        .finish()
        .map_err(|p| CliError::Input(format!("tracks: {p}")))?;
    Ok((bytes, summary, focus))
}

/// Tracks stream bytes → graph → bodies → joints, each through the container.
pub fn analyse(
    tracks_bytes: &[u8],
    params: &PipelineParams,
    keep: Option<&Path>,
    times: &mut StageTimes,
) -> Result<(TrackSet, JointSet), CliError> {
    let read =
        articulate_traj::read_tracks(&mut &tracks_bytes[..], "tracks").map_err(CliError::input)?;
    let t = Instant::now();
    let graph = articulate_graph::build_graph(&read.tracks, &params.graph)
        .map_err(|e| CliError::Input(format!("graph: {e}")))?;
    let gb = encode(&graph, "graph")?;
    times.graph_s = t.elapsed().as_secs_f64();
    keep_file(keep, "graph.bin", &gb)?;
    let t = Instant::now();
    let graph: DistanceGraph = decode(&gb, "graph")?;
    let bodies = articulate_cluster::cluster_graph(graph, &params.hcs)
        .map_err(|e| CliError::Input(format!("cluster: {e}")))?;
    let bb = encode(&bodies, "bodies")?;
    times.cluster_s = t.elapsed().as_secs_f64();
    keep_file(keep, "bodies.bin", &bb)?;
    let t = Instant::now();
    let bodies: BodySet = decode(&bb, "bodies")?;
    let joints = articulate_joints::find_joints(bodies, &params.joints)
        .map_err(|e| CliError::Input(format!("joints: {e}")))?;
    let jb = encode(&joints, "joints")?;
    times.joints_s = t.elapsed().as_secs_f64();
    keep_file(keep, "joints.bin", &jb)?;
    let joints: JointSet = decode(&jb, "joints")?;
    Ok((read.tracks, joints))
}

/// The full pipeline on the frame source `open` gives (called twice for the focus pass).
pub fn run<F, I>(
    open: F,
    source_name: &str,
    width: u32,
    height: u32,
    params: &PipelineParams,
    keep: Option<&Path>,
) -> Result<PipelineOutput, CliError>
where
    F: FnMut() -> Result<I, TrackError>,
    I: IntoIterator<Item = Result<GrayImage, TrackError>>,
{
    run_observed(open, source_name, width, height, params, keep, None)
}

/// [`run`], with `on_frame` called for every tracked frame (both tracking passes), e.g. to
/// drive a progress bar.
pub fn run_observed<F, I>(
    open: F,
    source_name: &str,
    width: u32,
    height: u32,
    params: &PipelineParams,
    keep: Option<&Path>,
    on_frame: Option<&mut dyn FnMut(&FrameStats)>,
) -> Result<PipelineOutput, CliError>
where
    F: FnMut() -> Result<I, TrackError>,
    I: IntoIterator<Item = Result<GrayImage, TrackError>>,
{
    if let Some(dir) = keep {
        std::fs::create_dir_all(dir).map_err(|e| CliError::io(&dir.display().to_string(), e))?;
    }
    let mut times = StageTimes::default();
    let t = Instant::now();
    let (tb, track_summary, focus) =
        track(open, source_name, width, height, &params.track, on_frame)?;
    times.track_s = t.elapsed().as_secs_f64();
    keep_file(keep, "tracks.bin", &tb)?;
    let (tracks, joints) = analyse(&tb, params, keep, &mut times)?;
    crate::cli::check_roots(source_name, &params.model, &joints)?;
    let t = Instant::now();
    let model = articulate_model::build_model(&joints, &params.model);
    times.model_s = t.elapsed().as_secs_f64();
    tracing::debug!(source = source_name, times = ?times, "pipeline done");
    Ok(PipelineOutput {
        tracks,
        track_summary,
        focus,
        joints,
        model,
        times,
    })
}
