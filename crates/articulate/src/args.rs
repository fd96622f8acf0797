//! The command lines of the stage binaries (`src/bin/articulate-*.rs`), kept in the library so
//! that `articulate completions SHELL --bin NAME` can print their completion scripts too.
//!
//! Each binary parses its own struct here (`TrackArgs` for `articulate-track`, ...) and does its
//! work in its own file.

use std::path::PathBuf;

use articulate_cluster::HcsParams;
use articulate_track::TrackerParams;
use clap::{CommandFactory, Parser, Subcommand, ValueEnum};

use crate::cli::{self, FrameRange};

/// The stage binaries, in the order of the pipeline.
pub const STAGE_BINARIES: [&str; 6] = [
    "articulate-track",
    "articulate-graph",
    "articulate-cluster",
    "articulate-joints",
    "articulate-model",
    "articulate-traj",
];

/// The clap command of a stage binary (`None` for another name).
pub fn stage_command(name: &str) -> Option<clap::Command> {
    Some(match name {
        "articulate-track" => TrackArgs::command(),
        "articulate-graph" => GraphArgs::command(),
        "articulate-cluster" => ClusterArgs::command(),
        "articulate-joints" => JointsArgs::command(),
        "articulate-model" => ModelArgs::command(),
        "articulate-traj" => TrajArgs::command(),
        _ => return None,
    })
}

const TRACK_EXAMPLES: &str = "Examples:
  articulate-track frames/ -o scissors.tracks
  articulate-track 'frames/*.png' --frames 10..70 --roi 100,50,400,300 --mask robot.png -o clip.tracks
  articulate-track push_1/ push_2/ -o scene.tracks   # two recordings that continue one another
  ffmpeg -i clip.mp4 -f yuv4mpegpipe - | articulate-track - -o clip.tracks
  articulate-track frames/ | articulate-graph | articulate-cluster | articulate-joints | articulate-model > model.json";

/// Track the most distinctive features of a frame sequence with pyramidal Lucas–Kanade.
///
/// FRAMES is a folder of PNG/JPEG frames (natural name order), a quoted file-name pattern with `*`
/// or `?` in its last component (`'frames/*.png'`, natural order), a `.y4m` file, or `-` for a y4m
/// stream on stdin (as `ffmpeg -f yuv4mpegpipe -` writes it). Several FRAMES are several
/// recordings of one scene that continue one another (the robot pushed again from where the
/// last push left the object, the camera still): they are tracked as one sequence, so a joint must
/// explain the motion of every push. The tracks stream is written frame
/// by frame; with `-o PATH` it is written to a hidden partial file beside PATH and renamed when
/// complete (a killed run leaves the partial file, which `articulate-traj recover` reads).
#[derive(Parser)]
#[command(name = "articulate-track", version, about, long_about, after_help = TRACK_EXAMPLES)]
pub struct TrackArgs {
    /// Frames: a folder, a quoted pattern (`'frames/*.png'`), a `.y4m` file, or `-` (y4m on
    /// stdin). Several: recordings that continue one another, tracked as one sequence.
    #[arg(required = true, num_args = 1.., value_parser = clap::value_parser!(String))]
    pub frames: Vec<String>,
    /// Output tracks file (default: stdout).
    #[arg(short, long)]
    pub output: Option<PathBuf>,
    /// Number of features to detect.
    #[arg(long, default_value_t = TrackerParams::default().max_features)]
    pub max_features: usize,
    /// Re-detect features where they were lost (new ids), every 10 frames.
    #[arg(long)]
    pub redetect: bool,
    /// Keep a feature whose centre (9x9 px, turned as the surface turned) no longer looks as it
    /// did at detection. By default such a feature is lost once the correlation falls below 0.7:
    /// something else now covers its point, such as a moving outline its window slid along (on
    /// the simulated scissors, 6 points tracked while hidden without the test, 0 with it;
    /// docs/benchmarks.md).
    #[arg(long)]
    pub no_monitor: bool,
    /// Start every feature at no motion on the full pyramid, as OpenCV does. By default a feature
    /// starts where its last motion predicts it, on the finest level (kept within a pixel of the
    /// prediction), then on the two finest levels, and falls back to the full pyramid when those
    /// attempts fail (about a third less time, and on the simulated scissors more points kept
    /// within 5 px: docs/benchmarks.md).
    #[arg(long)]
    pub no_predict: bool,
    /// Lose a feature as soon as it fails the frame tests. By default a feature whose window is
    /// only partly covered (the robot's arm over one side of it, the point itself in view) is
    /// matched again with the changed pixels given no weight, and followed that way while the
    /// cover lasts (on the simulated scissors 4 more of the 447 points seen in every frame kept
    /// within 1 px, no more gross or hidden ones: docs/benchmarks.md).
    #[arg(long)]
    pub no_rescue: bool,
    /// Keep a feature found away from where its motion predicted it even when its window matches
    /// there no better than its own texture matches itself the same shift away (a knurl's
    /// period, further along a bar). By default it is lost: on the simulated pliers such features
    /// slid along a handle under the arm's shadow and made a false body (docs/results.md).
    #[arg(long)]
    pub no_repeat_test: bool,
    /// Track only the scene's features, without the focus pass that adds features where the
    /// first pass saw motion (the focus pass reads the frames twice, so stdin never has it).
    #[arg(long)]
    pub no_focus: bool,
    /// Track only frames A to B-1 of the source (`A..B`, or `A..` to the end; 0-based; of
    /// several recordings, their frames one after the other). Frame 0 of the tracks is frame A of
    /// the source.
    #[arg(long = "frames", value_name = "A..B", value_parser = cli::parse_range)]
    pub range: Option<FrameRange>,
    #[command(flatten)]
    pub detection: cli::DetectionArgs,
    /// Print timings per step as JSON on stderr.
    #[arg(long)]
    pub stats: bool,
    #[command(flatten)]
    pub verbosity: cli::Verbosity,
}

/// Build the distance graph: an edge between two features whose distance stays constant through
/// the motion (tolerance derived from the measured tracking noise unless given).
#[derive(Parser)]
#[command(
    name = "articulate-graph",
    version,
    after_help = "Example:\n  articulate-track frames/ | articulate-graph | articulate-cluster > bodies.bin"
)]
pub struct GraphArgs {
    /// Tracks file from articulate-track, or `-` for stdin.
    #[arg(default_value = "-")]
    pub input: String,
    /// Output graph file (default: stdout).
    #[arg(short, long)]
    pub output: Option<PathBuf>,
    /// Fixed distance tolerance in pixels instead of the derived one.
    #[arg(long)]
    pub tolerance: Option<f32>,
    /// Also make vertices of the partial tracks that one rigid group of complete tracks carries
    /// (experimental, off by default: docs/results.md, "Bridging partial tracks").
    #[arg(long)]
    pub bridge: bool,
    /// Also carry the frame-0 features lost before the last frame, as vertices without edges, for
    /// `articulate-cluster --partial-bodies` (experimental: docs/results.md, "Partial bodies").
    #[arg(long)]
    pub partial: bool,
    /// Print timings and figures as JSON on stderr.
    #[arg(long)]
    pub stats: bool,
    #[command(flatten)]
    pub verbosity: cli::Verbosity,
}

const CLUSTER_EXAMPLES: &str = "Examples:
  articulate-graph scissors.tracks | articulate-cluster -o scissors.bodies
  articulate-cluster scissors.graph -o scissors.bodies --csv bodies.csv
  articulate-cluster --edge-list graph.txt";

/// Split the distance graph into highly connected subgraphs: each is a rigid body; clusters of 3 or
/// fewer features are noise.
///
/// With `--edge-list FILE` it clusters any graph given as lines `u v [w]` (`#` comments) and prints
/// one cluster per line, space-separated vertex ids, largest first.
#[derive(Parser)]
#[command(name = "articulate-cluster", version, about, long_about, after_help = CLUSTER_EXAMPLES)]
pub struct ClusterArgs {
    /// Graph file from articulate-graph, or `-` for stdin.
    #[arg(default_value = "-")]
    pub input: String,
    /// Output bodies file (default: stdout).
    #[arg(short, long)]
    pub output: Option<PathBuf>,
    /// Cluster a plain edge list instead (`-` for stdin) and print clusters as text.
    #[arg(long, value_name = "FILE", conflicts_with = "input")]
    pub edge_list: Option<String>,
    /// Smallest cluster kept (the paper discards 3 or fewer features).
    #[arg(long, default_value_t = HcsParams::default().min_body_features)]
    pub min_size: u32,
    /// Also write the bodies as CSV for spreadsheets and numpy: `feature,body,x,y`, one row per
    /// feature of the graph, `body` -1 for noise, (x, y) its frame-0 position in pixels.
    #[arg(long, value_name = "PATH", conflicts_with = "edge_list")]
    pub csv: Option<PathBuf>,
    /// Found bodies on the graph's partial vertices (`articulate-graph --partial`) where the
    /// complete tracks leave none (experimental: docs/results.md, "Partial bodies").
    #[arg(long, conflicts_with = "edge_list")]
    pub partial_bodies: bool,
    /// Print timings as JSON on stderr.
    #[arg(long)]
    pub stats: bool,
    #[command(flatten)]
    pub verbosity: cli::Verbosity,
}

/// Classify the relation of every pair of bodies: revolute, prismatic, or not connected (rigid or
/// unobserved when they never moved relative to each other), with position or axis, confidence and
/// the residuals behind each decision.
#[derive(Parser)]
#[command(
    name = "articulate-joints",
    version,
    about,
    long_about,
    after_help = "Example:\n  articulate-cluster scissors.graph | articulate-joints | articulate-model > model.json"
)]
pub struct JointsArgs {
    /// Bodies file from articulate-cluster, or `-` for stdin.
    #[arg(default_value = "-")]
    pub input: String,
    /// Output joints file (default: stdout).
    #[arg(short, long)]
    pub output: Option<PathBuf>,
    /// Print timings as JSON on stderr.
    #[arg(long)]
    pub stats: bool,
    #[command(flatten)]
    pub verbosity: cli::Verbosity,
}

/// Build the kinematic model of every object in the scene (the background is an object with one
/// body): kinematic tree, Denavit–Hartenberg rows, written as the model JSON; optionally URDF and
/// Graphviz DOT.
#[derive(Parser)]
#[command(
    name = "articulate-model",
    version,
    about,
    long_about,
    after_help = "Examples:\n  articulate-joints scissors.bodies | articulate-model > model.json\n  articulate-model scissors.joints -o model.json --urdf scissors.urdf --dot scissors.dot\n  articulate-model toy.joints --root 2 -o model.json          # chains start at body 2"
)]
pub struct ModelArgs {
    /// Joints file from articulate-joints, or `-` for stdin.
    #[arg(default_value = "-")]
    pub input: String,
    /// Output model JSON (default: stdout).
    #[arg(short, long)]
    pub output: Option<PathBuf>,
    /// Also write URDF here.
    #[arg(long)]
    pub urdf: Option<PathBuf>,
    /// Also write Graphviz DOT here.
    #[arg(long)]
    pub dot: Option<PathBuf>,
    /// Metres per pixel for the URDF (the camera is uncalibrated; default 1 mm per pixel).
    #[arg(long, default_value_t = 0.001)]
    pub scale: f64,
    /// Make this body (id, as in the joints file) the root of its object, where the chains and
    /// their Denavit–Hartenberg rows start (default: the body that moved least relative to the
    /// background). Repeat for several objects.
    #[arg(long, value_name = "BODY")]
    pub root: Vec<u32>,
    #[command(flatten)]
    pub verbosity: cli::Verbosity,
}

const TRAJ_EXAMPLES: &str = "Examples:
  articulate-traj info scissors.tracks
  articulate-traj export scissors.tracks --format csv -o tracks.csv
  articulate-traj recover .scissors.tracks.partial-1234 -o scissors.tracks";

/// Inspect, export and recover feature-tracks files.
#[derive(Parser)]
#[command(name = "articulate-traj", version, after_help = TRAJ_EXAMPLES)]
pub struct TrajArgs {
    #[command(subcommand)]
    pub command: TrajCommand,
    #[command(flatten)]
    pub verbosity: cli::Verbosity,
}

/// The subcommands of `articulate-traj`.
#[derive(Subcommand)]
pub enum TrajCommand {
    /// Summarise a tracks file (frames, features, how tracks ended); `--json` for scripts.
    #[command(
        after_help = "Examples:\n  articulate-traj info scissors.tracks\n  articulate-track frames/ | articulate-traj info --json"
    )]
    Info {
        /// Tracks file, or `-` for stdin.
        #[arg(default_value = "-")]
        input: String,
        /// Print the summary as JSON.
        #[arg(long)]
        json: bool,
    },
    /// Export tracks as CSV (`id,frame,x,y,status`) or JSON.
    #[command(
        after_help = "Examples:\n  articulate-traj export scissors.tracks -o tracks.csv\n  articulate-traj export scissors.tracks --format json -o tracks.json"
    )]
    Export {
        /// Tracks file, or `-` for stdin.
        #[arg(default_value = "-")]
        input: String,
        /// Output format.
        #[arg(long, value_enum, default_value_t = ExportFormat::Csv)]
        format: ExportFormat,
        /// Output file (default: stdout).
        #[arg(short, long)]
        output: Option<PathBuf>,
    },
    /// Rewrite a cut-off tracks stream (a killed tracker's partial file) as a complete file holding
    /// every complete frame.
    #[command(
        after_help = "Example:\n  articulate-traj recover .scissors.tracks.partial-1234 -o scissors.tracks"
    )]
    Recover {
        /// The cut-off tracks file.
        input: String,
        /// Output file.
        #[arg(short, long)]
        output: PathBuf,
    },
}

/// Formats of `articulate-traj export`.
#[derive(Clone, Copy, ValueEnum)]
pub enum ExportFormat {
    // `id,frame,x,y,status`, one row per feature and frame (no doc comment: clap would list it).
    Csv,
    // The tracks as JSON.
    Json,
}
