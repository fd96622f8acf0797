//! `articulate`: learn the kinematic model of an articulated object by watching a push.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

use articulate::cli::{self, CliError, FrameRange, RangedFrames};
use articulate::pipeline::{self, PipelineParams};
use articulate::{args::STAGE_BINARIES, eval, render, task};
use articulate_sim::{Scene, SceneSpec, FAMILIES, PAPER_OBJECTS};
use articulate_track::GrayImage;
use clap::{CommandFactory, Parser, Subcommand};
use serde_json::json;

/// Learn the kinematic model of an articulated object (scissors, pliers, a drawer...) from a video
/// of a robot pushing it, after Katz & Brock, ICRA 2008.
#[derive(Parser)]
#[command(name = "articulate", version, about, after_help = EXAMPLES)]
struct Args {
    #[command(subcommand)]
    command: Command,
    #[command(flatten)]
    verbosity: cli::Verbosity,
}

const EXAMPLES: &str = "Examples:
  articulate demo                                  # simulate scissors, learn, open them to 90°
  articulate run frames/ -o model.json --urdf model.urdf
  articulate sim --object pliers --seed 3 --out pliers/
  articulate eval --seeds 30
  source <(articulate completions bash --bin all)  # tab completion of every binary in this shell";

#[derive(Subcommand)]
enum Command {
    /// Simulate a robot pushing scissors, learn their model, and open the blades to 90°.
    #[command(
        after_help = "Examples:\n  articulate demo\n  articulate demo --object pliers --seed 3 --angle 60 --out out/pliers\n  articulate demo --object toy --target 1=120 --target 0=25 --out out/toy\n  articulate demo --json | jq .joints"
    )]
    Demo {
        /// Output folder.
        #[arg(long, default_value = "out/demo")]
        out: PathBuf,
        /// Object to use (one of the paper's five).
        #[arg(long, default_value = "scissors")]
        object: String,
        /// Simulator seed.
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// Target angle between the links, degrees.
        #[arg(long, default_value_t = 90.0)]
        angle: f64,
        /// Target slide of a prismatic joint, pixels: its child's displacement along the axis since
        /// the recording's first frame (the model's joint value); an error if the model has no
        /// prismatic joint. Without it, an object whose model has a prismatic joint (the toy) is
        /// given the slide task to the middle of the range the exploration showed.
        #[arg(long, value_name = "PX")]
        slide: Option<f64>,
        /// A target for one joint of the learned model (its id, and degrees between the links of
        /// a revolute joint or pixels of a prismatic joint's slide), instead of `--angle` and
        /// `--slide`; repeat for several: the closed loop brings them there one after the other,
        /// the joint nearest the object's root first (see `articulate plan --target`).
        #[arg(long = "target", value_name = "JOINT=VALUE", value_parser = parse_joint_target, conflicts_with_all = ["angle", "slide"])]
        targets: Vec<(u32, f64)>,
        /// A target turn for a revolute joint of the learned model: its id, and the child's
        /// rotation relative to its parent since the recording's first frame, degrees (the model's
        /// joint variable; `lower`/`upper` are the range observed). Measured on the bodies'
        /// features, so it holds for a base whose visible area does not stand for it; with
        /// `--target`, repeatable.
        #[arg(long = "turn", value_name = "JOINT=DEG", value_parser = parse_joint_target, conflicts_with_all = ["angle", "slide"])]
        turns: Vec<(u32, f64)>,
        /// Print one JSON object on stdout (what was simulated, learned and done; timings; output
        /// paths) instead of the human summary.
        #[arg(long)]
        json: bool,
    },
    /// Run the whole pipeline on frames (a folder, a pattern, a y4m file or stdin) and write the
    /// model.
    #[command(
        after_help = "Examples:\n  articulate run frames/ -o model.json --urdf model.urdf\n  articulate run frames/ -o model.json --keep stages/ --overlay overlay.png --stats\n  articulate run 'clip/*.jpg' --frames 30..150 --roi 80,40,480,400 --mask robot.png -o model.json --json\n  articulate run push_1/ push_2/ -o model.json   # two recordings of one scene, one after the other"
    )]
    Run {
        /// Frames: a folder of PNG/JPEG files (natural name order), a quoted pattern
        /// (`'frames/*.png'`), a `.y4m` file, or `-` (y4m on stdin, read once: no focus pass).
        /// Several: recordings of one scene that continue one another (each push starting where
        /// the last one left the object, the camera still), learned from as one sequence, so a
        /// joint must explain every push.
        #[arg(required = true, num_args = 1..)]
        frames: Vec<String>,
        /// Use only frames A to B-1 of the source (`A..B`, or `A..` to the end; 0-based), as
        /// `articulate-track --frames`. Frame 0 of the model is frame A of the source (of several
        /// recordings: of their frames one after the other).
        #[arg(long = "frames", value_name = "A..B", value_parser = cli::parse_range)]
        range: Option<FrameRange>,
        #[command(flatten)]
        detection: cli::DetectionArgs,
        /// Model JSON output (`-` for stdout).
        #[arg(short, long, alias = "out", default_value = "-")]
        output: PathBuf,
        /// Keep the intermediate files (tracks, graph, bodies, joints) in this folder.
        #[arg(long)]
        keep: Option<PathBuf>,
        /// Also write URDF here.
        #[arg(long)]
        urdf: Option<PathBuf>,
        /// Also write Graphviz DOT here.
        #[arg(long)]
        dot: Option<PathBuf>,
        /// Also write an overlay PNG of the last frame here.
        #[arg(long)]
        overlay: Option<PathBuf>,
        /// Make this body the root of its object, as `articulate-model --root` (body ids are
        /// those of the joints file `--keep` writes). Repeat for several objects.
        #[arg(long, value_name = "BODY")]
        root: Vec<u32>,
        /// Print time per stage as JSON on stderr.
        #[arg(long)]
        stats: bool,
        /// Print one JSON object on stdout (bodies, joints with positions, axes and confidence,
        /// timings, output paths) instead of the summary on stderr; needs `-o PATH` for the model.
        #[arg(long)]
        json: bool,
    },
    /// Simulate one of the paper's objects, or a scene family, being pushed; write frames and
    /// ground truth.
    #[command(
        after_help = "Examples:\n  articulate sim --object scissors --seed 0 --out scissors/\n  articulate sim --object stapler --frame-count 30 --clean --out stapler/\n  articulate sim --object two-pushes --split-pushes --out two/ && articulate run two/push_1 two/push_2 -o model.json"
    )]
    Sim {
        /// A paper object, or a scene family (as `articulate eval --families`).
        #[arg(long, value_parser = clap::builder::PossibleValuesParser::new(PAPER_OBJECTS.iter().chain(FAMILIES.iter())))]
        object: String,
        /// Seed (initial pose, configuration, motion, noise).
        #[arg(long, default_value_t = 0)]
        seed: u64,
        /// Output folder.
        #[arg(long)]
        out: PathBuf,
        /// Number of frames to simulate (default: the object's push, 60 for the paper's).
        #[arg(long, value_name = "N")]
        frame_count: Option<usize>,
        /// Turn every nuisance off (lighting drift, highlights, noise, blur, shadows).
        #[arg(long)]
        clean: bool,
        /// Write the frames of each push in its own folder, `push_1/`, `push_2/`, ..., as
        /// separate recordings that continue one another (the ground truth, of all of them, in
        /// the output folder).
        #[arg(long)]
        split_pushes: bool,
    },
    /// Run simulator trials and score them against ground truth.
    #[command(
        after_help = "Examples:\n  articulate eval --seeds 30\n  articulate eval --objects scissors,pliers --seeds 5 --task --trials trials.json\n  articulate eval --seeds 5 --json | jq '.objects[] | {object, structure_correct}'"
    )]
    Eval {
        /// Objects (comma separated).
        #[arg(long, value_delimiter = ',', default_values_t = PAPER_OBJECTS.iter().map(|s| s.to_string()).collect::<Vec<_>>())]
        objects: Vec<String>,
        /// Harder scene families instead of the paper's objects (comma separated, `all` for
        /// every one; see docs/results.md).
        #[arg(long, value_delimiter = ',', conflicts_with = "objects", value_parser = clap::builder::PossibleValuesParser::new(std::iter::once("all").chain(articulate_sim::FAMILIES)))]
        families: Vec<String>,
        /// Seeds per object.
        #[arg(long, default_value_t = 30)]
        seeds: u64,
        /// First seed.
        #[arg(long, default_value_t = 0)]
        first_seed: u64,
        /// Also run the closed-loop task: open to `--angle`, or, where the model has a prismatic
        /// joint (the toy), slide it to `--slide`. The table is followed by the trials that
        /// ended beyond 2° or 2 px of the target by the truth, or did not run, and why.
        #[arg(long)]
        task: bool,
        /// Target angle for `--task`, degrees.
        #[arg(long, default_value_t = 90.0)]
        angle: f64,
        /// Target slide for `--task` on objects whose model has a prismatic joint (the toy),
        /// pixels along the axis since the first frame; by default the middle of the range the
        /// exploration showed.
        #[arg(long, value_name = "PX")]
        slide: Option<f64>,
        /// Explore: after the scene's exploratory push, choose further pushes (`adaptive`: where
        /// the model lacks evidence; `fixed`: the object's bodies in turn) and learn again after
        /// each; the table shows how many pushes the right model took.
        #[arg(long, value_name = "POLICY", conflicts_with = "task")]
        explore: Option<articulate::explore::Policy>,
        /// Pushes in all with `--explore`, the scene's own included.
        #[arg(long, default_value_t = 3, value_parser = clap::value_parser!(u32).range(1..=20))]
        pushes: u32,
        /// Write every trial as JSON here.
        #[arg(long, value_name = "PATH")]
        trials: Option<PathBuf>,
        /// Print one JSON object on stdout (the tables' figures per object, timings) instead of
        /// the tables.
        #[arg(long)]
        json: bool,
        /// With `--task`: bring every joint of the learned model to the middle of its observed
        /// range instead (a revolute joint's turn, a prismatic joint's slide), one closed loop per
        /// joint, deepest first; a trial counts when every joint ends within 2° or 2 px.
        #[arg(long, requires = "task")]
        all_joints: bool,
        /// Build the distance graph with bridged partial tracks (`articulate-graph --bridge`;
        /// experimental).
        #[arg(long)]
        bridge: bool,
        /// Found partial bodies on features lost before the last frame (`articulate-graph
        /// --partial | articulate-cluster --partial-bodies`; experimental).
        #[arg(long)]
        partial_bodies: bool,
    },
    /// Plan the push that brings a revolute joint of a learned scene to a target angle, or a
    /// prismatic one to a target slide.
    #[command(
        after_help = "Examples:\n  articulate plan --joints stages/joints.bin --angle 90\n  articulate plan --joints stages/joints.bin --angle 90 --json\n  articulate plan --joints stages/joints.bin --slide 20"
    )]
    #[command(group(clap::ArgGroup::new("target").required(true).args(["angle", "slide", "targets"])))]
    Plan {
        /// Joints file (from articulate-joints or `articulate run --keep`).
        #[arg(long)]
        joints: String,
        /// Target angle between the links of the most confident revolute joint, degrees.
        #[arg(long)]
        angle: Option<f64>,
        /// Target slide of the most confident prismatic joint, pixels: its child's displacement
        /// along the axis since the recording's first frame (the model's joint value; `lower` and
        /// `upper` in the model are the range observed).
        #[arg(long, value_name = "PX")]
        slide: Option<f64>,
        /// A target for one joint of a chain or a branching object: the model's joint id and its
        /// target (degrees between the links of a revolute joint, pixels of a prismatic joint's
        /// slide); repeat for several. The pushes are listed in the order to execute them, the
        /// joint nearest the object's root first.
        #[arg(long = "target", value_name = "JOINT=VALUE", value_parser = parse_joint_target, conflicts_with_all = ["angle", "slide"])]
        targets: Vec<(u32, f64)>,
        /// Print the plan as one JSON object on stdout (joint, angles, push) instead of text.
        #[arg(long)]
        json: bool,
    },
    /// Draw a learned scene on a frame: bodies, joints (Figs. 6–7 of the paper).
    #[command(
        after_help = "Examples:\n  articulate render frames/ --joints stages/joints.bin -o overlay.png\n  articulate render frames/ --joints stages/joints.bin --frame 0 --trails -o trails.png\n  articulate render frames/ --joints stages/joints.bin --gif interaction.gif --sequence interaction/"
    )]
    Render {
        /// Frames the scene was learned from: a folder, a quoted pattern (`'frames/*.png'`), a
        /// `.y4m` file, or `-` (y4m on stdin); several recordings as given to `articulate run`.
        #[arg(required = true, num_args = 1..)]
        frames: Vec<String>,
        /// The scene was learned from frames A to B-1 of the source (`--frames` of
        /// `articulate run` or `articulate-track`): frame K of the scene is frame A+K of the
        /// source.
        #[arg(long = "frames", value_name = "A..B", value_parser = cli::parse_range)]
        range: Option<FrameRange>,
        /// Joints file (from articulate-joints or `articulate run --keep`).
        #[arg(long)]
        joints: String,
        /// Frame of the learned scene to draw on (default: the last).
        #[arg(long)]
        frame: Option<usize>,
        /// Draw feature trails up to the frame.
        #[arg(long)]
        trails: bool,
        /// Output PNG.
        #[cfg_attr(
            feature = "rerun",
            arg(short, long, required_unless_present_any = ["sequence", "gif", "rrd"])
        )]
        #[cfg_attr(
            not(feature = "rerun"),
            arg(short, long, required_unless_present_any = ["sequence", "gif"])
        )]
        output: Option<PathBuf>,
        /// Also draw every frame of the learned scene, with trails up to it, as
        /// DIR/frame_0000.png, frame_0001.png, ... (the whole interaction).
        #[arg(long, value_name = "DIR")]
        sequence: Option<PathBuf>,
        /// Also write the whole interaction, with trails, as an animated GIF (10 frames per
        /// second).
        #[arg(long, value_name = "PATH")]
        gif: Option<PathBuf>,
        /// Also log the whole interaction (frames, features by body, joints) as a Rerun
        /// recording, for `rerun PATH` (built with `--features rerun`).
        #[cfg(feature = "rerun")]
        #[arg(long, value_name = "PATH")]
        rrd: Option<PathBuf>,
    },
    /// Print a shell completion script for `articulate` (or a stage binary, or all) on stdout.
    #[command(after_help = COMPLETIONS_EXAMPLES)]
    Completions {
        /// The shell.
        #[arg(value_enum)]
        shell: clap_complete::Shell,
        /// The binary to complete: `articulate`, a stage binary (`articulate-track`, ...), or
        /// `all` for every binary's script one after the other (to `source`; a zsh `fpath` or a
        /// bash-completion folder wants one file per binary).
        #[arg(long, value_name = "NAME", default_value = "articulate", value_parser = completion_targets())]
        bin: String,
    },
}

const COMPLETIONS_EXAMPLES: &str = "Examples:
  source <(articulate completions bash --bin all)                        # every binary, this bash session
  articulate completions bash > ~/.local/share/bash-completion/completions/articulate
  articulate completions bash --bin articulate-track > ~/.local/share/bash-completion/completions/articulate-track
  articulate completions zsh > ~/.zfunc/_articulate                       # with fpath+=~/.zfunc
  articulate completions fish > ~/.config/fish/completions/articulate.fish";

/// What `articulate completions --bin` accepts.
fn completion_targets() -> clap::builder::PossibleValuesParser {
    let mut names = vec!["articulate"];
    names.extend(STAGE_BINARIES);
    names.push("all");
    clap::builder::PossibleValuesParser::new(names)
}

fn write_png(path: &Path, img: &image::RgbImage) -> Result<(), CliError> {
    let bytes = articulate_sim::encode_png(img, path).map_err(CliError::input)?;
    articulate_format::write_atomic(path, |w| w.write_all(&bytes))
        .map_err(|e| CliError::io(&path.display().to_string(), e))
}

/// Every frame of a learned scene with its overlay and trails: one PNG per frame in `sequence`,
/// and/or one animated GIF.
fn render_interaction(
    frames: &cli::Inputs,
    range: Option<FrameRange>,
    js: &articulate_joints::JointSet,
    to: &Interaction,
) -> Result<(), CliError> {
    draw_interaction(&frames.to_string(), cli::frames_rgb(frames, range)?, js, to)
}

/// Where [`draw_interaction`] writes the whole interaction.
#[derive(Default)]
struct Interaction<'a> {
    /// One PNG per frame in this folder.
    sequence: Option<&'a Path>,
    /// An animated GIF.
    gif: Option<&'a Path>,
    /// A Rerun recording (`--features rerun`).
    rrd: Option<&'a Path>,
}

impl Interaction<'_> {
    fn any(&self) -> bool {
        self.sequence.is_some() || self.gif.is_some() || self.rrd.is_some()
    }
}

/// [`render_interaction`] on frames in hand (`source` names them in errors).
fn draw_interaction(
    source: &str,
    frames: impl Iterator<Item = Result<image::RgbImage, CliError>>,
    js: &articulate_joints::JointSet,
    to: &Interaction,
) -> Result<(), CliError> {
    let n = js.bodies.graph.frames as usize;
    let (sequence, gif) = (to.sequence, to.gif);
    if let Some(dir) = sequence {
        mkdir(dir)?;
    }
    // (Without the feature there is no `--rrd`, and `to.rrd` is always `None`.)
    #[cfg(feature = "rerun")]
    let rrd = to.rrd.map(articulate::rrd::RrdWriter::create).transpose()?;
    let mut anim = gif.map(|_| render::GifWriter::new());
    let mut drawn = 0;
    for (k, img) in frames.take(n).enumerate() {
        let (img, overlay) = (img?, render::overlay_from_joints(js, k, true));
        #[cfg(feature = "rerun")]
        if let Some(w) = &rrd {
            w.frame(k, &img, &overlay)?;
        }
        let img = render::draw(&img, &overlay);
        if let Some(dir) = sequence {
            write_png(&dir.join(format!("frame_{k:04}.png")), &img)?;
        }
        if let Some(a) = anim.as_mut() {
            a.push(&img).map_err(CliError::input)?;
        }
        drawn += 1;
    }
    if drawn < n {
        return Err(CliError::Input(format!(
            "{source}: has {drawn} frames, the learned scene {n}"
        )));
    }
    if let (Some(path), Some(a)) = (gif, anim) {
        let bytes = a.finish();
        articulate_format::write_atomic(path, |w| w.write_all(&bytes))
            .map_err(|e| CliError::io(&path.display().to_string(), e))?;
    }
    #[cfg(feature = "rerun")]
    if let Some(w) = rrd {
        w.finish()?;
    }
    Ok(())
}

/// Fewest frames of a recording `articulate sim --split-pushes` writes: one frame shows no motion.
const MIN_FRAMES_PER_RECORDING: usize = 2;

fn mkdir(p: &Path) -> Result<(), CliError> {
    std::fs::create_dir_all(p).map_err(|e| CliError::io(&p.display().to_string(), e))
}

fn write_model_files(
    model: &articulate_model::Model,
    json: &Path,
    urdf: Option<&Path>,
    dot: Option<&Path>,
) -> Result<(), CliError> {
    let text = model.to_json_pretty();
    cli::Output::from_arg(Some(json)).write_with(|w| {
        w.write_all(text.as_bytes())
            .map_err(|e| CliError::io(&json.display().to_string(), e))
    })?;
    if let Some(p) = urdf {
        cli::write_text_file(p, &articulate_model::to_urdf(model, 0.001, "articulate"))?;
    }
    if let Some(p) = dot {
        cli::write_text_file(p, &articulate_model::to_dot(model))?;
    }
    Ok(())
}

fn summary_lines(out: &pipeline::PipelineOutput) -> String {
    let mut s = String::new();
    let js = &out.joints;
    let focus = if out.focus.added > 0 {
        format!(
            " ({} in the scene, {} more where {} of them moved)",
            out.track_summary.features_detected - out.focus.added,
            out.focus.added,
            out.focus.moved
        )
    } else {
        String::new()
    };
    // With partial bodies on, the graph also holds the features lost before the end.
    let complete = js.bodies.graph.complete_len() as u32;
    let partial = match js.bodies.noise.iter().filter(|&&v| v >= complete).count() {
        0 => String::new(),
        n => format!(" ({n} of them lost before the end)"),
    };
    s += &format!(
        "features: {} detected{focus}, {} tracked through all {} frames, {} in bodies, {} discarded as noise{partial}\n",
        out.track_summary.features_detected,
        complete,
        js.bodies.graph.frames,
        js.bodies.bodies.iter().map(|b| b.vertices.len()).sum::<usize>(),
        js.bodies.noise.len()
    );
    s += &format!(
        "bodies: {}\n",
        js.bodies
            .bodies
            .iter()
            .map(|b| format!("#{} ({} features)", b.id, b.vertices.len()))
            .collect::<Vec<_>>()
            .join(", ")
    );
    if js.joints.is_empty() {
        s += "joints: none\n";
    }
    for j in &js.joints {
        match j.axis {
            None => s += &format!("joint {}: revolute between bodies {} and {} at ({:.1}, {:.1}) px, confidence {:.2}\n", j.id, j.bodies[0], j.bodies[1], j.position[0], j.position[1], j.confidence),
            Some(u) => s += &format!("joint {}: prismatic between bodies {} and {}, axis ({:.3}, {:.3}) through ({:.1}, {:.1}) px, confidence {:.2}\n", j.id, j.bodies[0], j.bodies[1], u[0], u[1], j.position[0], j.position[1], j.confidence),
        }
    }
    let t = &out.times;
    s += &format!(
        "time: track {:.2} s, graph {:.3} s, cluster {:.3} s, joints {:.3} s, model {:.3} s\n",
        t.track_s, t.graph_s, t.cluster_s, t.joints_s, t.model_s
    );
    s
}

/// The `--json` summary of a pipeline run on `input`: what was tracked, the bodies and joints
/// (the model's, as in the model JSON), the stage times and `outputs` (the files written).
fn summary_json(
    input: &str,
    out: &pipeline::PipelineOutput,
    outputs: serde_json::Value,
) -> serde_json::Value {
    let (m, js) = (&out.model, &out.joints);
    let t = &out.times;
    json!({
        "input": input,
        "frames": m.frames,
        "image": m.image,
        "features": {
            "detected": out.track_summary.features_detected,
            "focus_added": out.focus.added,
            "tracked_through_all_frames": js.bodies.graph.complete_len(),
            "partial_tracks": js.bodies.graph.partial.len(),
            "in_bodies": js.bodies.bodies.iter().map(|b| b.vertices.len()).sum::<usize>(),
            "noise": js.bodies.noise.len(),
        },
        "bodies": m.bodies.iter().map(|b| json!({
            "id": b.id,
            "object": b.object,
            "features": b.features,
            "centroid": b.centroid,
            "background": b.background,
        })).collect::<Vec<_>>(),
        "joints": m.joints,
        "insufficient_evidence": m.insufficient_evidence,
        "times": {
            "track_s": t.track_s,
            "graph_s": t.graph_s,
            "cluster_s": t.cluster_s,
            "joints_s": t.joints_s,
            "model_s": t.model_s,
            "total_s": t.total(),
        },
        "outputs": outputs,
    })
}

/// Print a `--json` summary: one object, one line, on stdout.
fn print_json(v: &serde_json::Value) -> Result<(), CliError> {
    let mut stdout = std::io::stdout().lock();
    writeln!(stdout, "{v}")
        .and_then(|()| stdout.flush())
        .map_err(|e| CliError::io("<stdout>", e))
}

/// A path for a `--json` summary (`null` when absent).
fn path_json(p: Option<&Path>) -> serde_json::Value {
    p.map_or(serde_json::Value::Null, |p| json!(p.display().to_string()))
}

/// `articulate demo --target` and `--turn`: `(joint id, value)` each.
struct JointTargets<'a> {
    /// Degrees between the links of a revolute joint, pixels of a prismatic one's slide.
    angles_or_slides: &'a [(u32, f64)],
    /// Degrees of a revolute joint's turn.
    turns: &'a [(u32, f64)],
}

fn demo(
    out_dir: &Path,
    object: &str,
    seed: u64,
    task_target: eval::EvalTask,
    joint_targets: &JointTargets,
    json_summary: bool,
    verbosity: &cli::Verbosity,
) -> Result<(), CliError> {
    let start = Instant::now();
    let spec = SceneSpec::paper(object).ok_or_else(|| {
        CliError::Usage(format!(
            "unknown object {object:?}; one of {PAPER_OBJECTS:?}"
        ))
    })?;
    mkdir(out_dir)?;
    let mut scene = Scene::new(&spec, seed).map_err(CliError::input)?;
    let t = Instant::now();
    let frames = scene.explore().map_err(CliError::input)?;
    let sim_s = t.elapsed().as_secs_f64();
    let recording = articulate_sim::Recording {
        frames,
        truth: scene.truth(),
    };
    let frames_dir = out_dir.join("frames");
    articulate_sim::write_recording(&recording, &frames_dir).map_err(CliError::input)?;
    if !json_summary {
        println!(
            "simulated {} frames of {object} (seed {seed}) in {sim_s:.2} s -> {}",
            recording.frames.len(),
            frames_dir.display()
        );
    }
    let params = PipelineParams::default();
    let open = || Ok(recording.frames.iter().map(|f| Ok(GrayImage::from_rgb8(f))));
    let mut progress = cli::TrackProgress::new(verbosity, Some(recording.frames.len()));
    let out = pipeline::run_observed(
        open,
        &frames_dir.display().to_string(),
        spec.width,
        spec.height,
        &params,
        Some(&out_dir.join("intermediate")),
        Some(&mut |s| progress.frame(s)),
    )?;
    drop(progress);
    if !json_summary {
        print!("{}", summary_lines(&out));
    }
    write_model_files(
        &out.model,
        &out_dir.join("model.json"),
        Some(&out_dir.join("model.urdf")),
        Some(&out_dir.join("model.dot")),
    )?;
    let last = recording.frames.len() - 1;
    write_png(
        &out_dir.join("overlay.png"),
        &render::draw(
            &recording.frames[last],
            &render::overlay_from_joints(&out.joints, last, false),
        ),
    )?;
    write_png(
        &out_dir.join("trails.png"),
        &render::draw(
            &recording.frames[last],
            &render::overlay_from_joints(&out.joints, last, true),
        ),
    )?;
    draw_interaction(
        &frames_dir.display().to_string(),
        recording.frames.iter().cloned().map(Ok),
        &out.joints,
        &Interaction {
            gif: Some(&out_dir.join("exploration.gif")),
            ..Interaction::default()
        },
    )?;
    // The task: one joint, or each of `joint_targets` in turn.
    let JointTargets {
        angles_or_slides,
        turns,
    } = joint_targets;
    let mut chain = if angles_or_slides.is_empty() && turns.is_empty() {
        Vec::new()
    } else {
        let targets: Vec<(u32, task::Target)> = angles_or_slides
            .iter()
            .map(|&(id, v)| (id, task::joint_target(&out.model, id, v)))
            .chain(
                turns
                    .iter()
                    .map(|&(id, v)| (id, task::Target::Turn(v.to_radians()))),
            )
            .collect();
        task::reach_joints(
            &mut scene,
            &recording.frames[0],
            &recording.frames[last],
            &out.joints,
            &out.model,
            &targets,
            &task::TaskParams::default(),
        )?
    };
    // The pictures of several joints: the first push's plan, every joint's frames.
    let frames: Vec<_> = chain
        .iter_mut()
        .flat_map(|j| std::mem::take(&mut j.outcome.frames))
        .collect();
    let first_pushed = chain
        .iter()
        .find(|j| !j.outcome.pushes.is_empty())
        .or(chain.first());
    let outcome = match first_pushed {
        Some(first) => task::TaskOutcome {
            frames,
            ..first.outcome.clone()
        },
        None => task::reach(
            &mut scene,
            &recording.frames[0],
            &out.joints,
            &out.model,
            // An explicit slide is for a prismatic joint even if the model has none (then it
            // says so).
            match task_target.slide_px {
                Some(d) => task::Target::Slide(Some(d)),
                None => task_target.target_for(&out.model),
            },
            &task::TaskParams::default(),
        )?,
    };
    let mut written = vec![
        "model.json",
        "model.urdf",
        "model.dot",
        "overlay.png",
        "trails.png",
        "exploration.gif",
    ];
    if let Some(first) = outcome.pushes.first() {
        written.push("plan.png");
        let mut o = render::overlay_from_joints(&out.joints, last, false);
        o.pushes
            .push((first.contact, first.direction, first.length_px));
        write_png(
            &out_dir.join("plan.png"),
            &render::draw(&recording.frames[last], &o),
        )?;
    }
    if let Some(f) = outcome.frames.last() {
        written.push("final.png");
        write_png(&out_dir.join("final.png"), f)?;
        let task_dir = out_dir.join("task_frames");
        mkdir(&task_dir)?;
        for (k, f) in outcome.frames.iter().enumerate() {
            write_png(&task_dir.join(articulate_sim::frame_file_name(k)), f)?;
        }
    }
    if json_summary {
        let file = |n: &str| json!(out_dir.join(n).display().to_string());
        let mut outputs = serde_json::Map::new();
        outputs.insert("dir".into(), file(""));
        for n in &written {
            outputs.insert(n.to_string(), file(n));
        }
        outputs.insert("frames".into(), file("frames"));
        outputs.insert(
            "truth".into(),
            file(&format!("frames/{}", articulate_sim::TRUTH_FILE)),
        );
        outputs.insert("intermediate".into(), file("intermediate"));
        if !outcome.frames.is_empty() {
            outputs.insert("task_frames".into(), file("task_frames"));
        }
        let mut v = summary_json(
            &frames_dir.display().to_string(),
            &out,
            serde_json::Value::Object(outputs),
        );
        v["object"] = json!(object);
        v["seed"] = json!(seed);
        v["times"]["simulate_s"] = json!(sim_s);
        if chain.is_empty() {
            v["task"] = serde_json::to_value(&outcome).map_err(CliError::input)?;
        } else {
            v["joint_tasks"] = serde_json::to_value(&chain).map_err(CliError::input)?;
        }
        v["total_s"] = json!(start.elapsed().as_secs_f64());
        return print_json(&v);
    }
    let line = |o: &task::TaskOutcome, true_end: Option<f64>, when: &str| {
        let (unit, what) = match o.measure {
            "slide" => (" px", "slide of the prismatic joint"),
            "turn" => ("°", "turn of the joint"),
            _ => ("°", "angle between the links"),
        };
        let truth_txt = true_end.map_or("unknown".into(), |d| format!("{d:.1}{unit}"));
        format!(
            "{what} {:.1}{unit} -> {:.1}{unit} measured, {truth_txt} true{when}; target {:.1}{unit} ({} pushes{})",
            o.start,
            o.measured,
            o.target,
            o.pushes.len(),
            o.reason.as_ref().map_or(String::new(), |r| format!("; stopped: {r}"))
        )
    };
    if chain.is_empty() {
        println!("task: {}", line(&outcome, outcome.true_value, ""));
    } else {
        // The truth once every joint's loop has run (a later push may move an earlier joint).
        for j in &chain {
            println!(
                "task, joint {}: {}",
                j.joint,
                line(&j.outcome, j.final_true, " after every joint's loop")
            );
        }
    }
    println!("outputs: {} (model.json, model.urdf, model.dot, overlay.png, trails.png, exploration.gif, plan.png, final.png, frames/, task_frames/, intermediate/)", out_dir.display());
    println!("total {:.1} s", start.elapsed().as_secs_f64());
    Ok(())
}

fn run(args: Args) -> Result<(), CliError> {
    let verbosity = args.verbosity;
    match args.command {
        Command::Demo {
            out,
            object,
            seed,
            angle,
            slide,
            targets,
            turns,
            json,
        } => demo(
            &out,
            &object,
            seed,
            eval::EvalTask {
                angle_rad: angle.to_radians(),
                slide_px: slide,
                all_joints: false,
            },
            &JointTargets {
                angles_or_slides: &targets,
                turns: &turns,
            },
            json,
            &verbosity,
        ),
        Command::Run {
            frames,
            range,
            detection,
            output,
            keep,
            urdf,
            dot,
            overlay,
            root,
            stats,
            json,
        } => {
            if json && output == Path::new("-") {
                return Err(CliError::Usage(
                    "--json prints the summary on stdout: write the model to a file with -o PATH"
                        .into(),
                ));
            }
            let frames = cli::Inputs(frames);
            let (source, w, h) = cli::open_frames(&frames)?;
            let mut params = PipelineParams::default();
            // A stream on stdin can be read once only.
            params.track.focus.enabled = !frames.is_stdin();
            params.track.region = detection.region(&frames.to_string(), w, h)?;
            params.model.roots = root;
            let mut source = RangedFrames::new(source, range);
            if source.is_empty() {
                return Err(CliError::Input(format!(
                    "{frames}: --frames selects none of its frames"
                )));
            }
            // A stream read once keeps its last frame for the overlay.
            let last = std::rc::Rc::new(std::cell::RefCell::new(None));
            if frames.is_stdin() && overlay.is_some() {
                source = source.keep_last(last.clone());
            }
            tracing::info!(frames = %frames, count = ?source.len(), width = w, height = h, "run");
            let mut progress = cli::TrackProgress::new(&verbosity, source.len());
            let result = pipeline::run_observed(
                cli::reopener(&frames, range, source),
                &cli::frames_name(&frames, range),
                w,
                h,
                &params,
                keep.as_deref(),
                Some(&mut |s| progress.frame(s)),
            )?;
            drop(progress);
            write_model_files(&result.model, &output, urdf.as_deref(), dot.as_deref())?;
            if let Some(p) = &overlay {
                let k = (result.joints.bodies.graph.frames as usize).saturating_sub(1);
                let img = match last.borrow_mut().take() {
                    Some(grey) => cli::grey_to_rgb(&grey),
                    None => cli::frame_rgb(&frames, range, k)?,
                };
                write_png(
                    p,
                    &render::draw(&img, &render::overlay_from_joints(&result.joints, k, false)),
                )?;
            }
            if stats {
                cli::print_stats(
                    "articulate run",
                    &serde_json::json!({"times": result.times, "track": result.track_summary}),
                );
            }
            if json {
                let outputs = json!({
                    "model": output.display().to_string(),
                    "urdf": path_json(urdf.as_deref()),
                    "dot": path_json(dot.as_deref()),
                    "overlay": path_json(overlay.as_deref()),
                    "keep": path_json(keep.as_deref()),
                });
                print_json(&summary_json(&frames.to_string(), &result, outputs))?;
            } else if output != Path::new("-") && !verbosity.quiet {
                eprint!("{}", summary_lines(&result));
            }
            Ok(())
        }
        Command::Sim {
            object,
            seed,
            out,
            frame_count,
            clean,
            split_pushes,
        } => {
            let mut spec = eval::scene_spec(&object)
                .ok_or_else(|| CliError::Usage(format!("unknown object {object:?}")))?;
            if let Some(n) = frame_count {
                spec.frames = n;
            }
            if clean {
                spec.nuisances = articulate_sim::Nuisances::none();
            }
            let rec = articulate_sim::simulate(&spec, seed).map_err(CliError::input)?;
            if !split_pushes {
                articulate_sim::write_recording(&rec, &out).map_err(CliError::input)?;
                println!(
                    "{} frames and {} written to {}",
                    rec.frames.len(),
                    articulate_sim::TRUTH_FILE,
                    out.display()
                );
                return Ok(());
            }
            // Push i is frames starts[i]..starts[i + 1]; the first recording has the approach too.
            let mut cuts = articulate_sim::push_starts(&spec);
            if cuts.len() < 2 {
                return Err(CliError::Usage(format!(
                    "--split-pushes: {object} is pushed once; nothing to split"
                )));
            }
            cuts[0] = 0;
            cuts.push(rec.frames.len());
            if cuts
                .windows(2)
                .any(|w| w[1] < w[0] + MIN_FRAMES_PER_RECORDING)
            {
                return Err(CliError::Usage(format!(
                    "--split-pushes: {} frames are too few for {} recordings of at least \
                     {MIN_FRAMES_PER_RECORDING} frames each",
                    rec.frames.len(),
                    cuts.len() - 1
                )));
            }
            let mut folders = Vec::new();
            for (i, w) in cuts.windows(2).enumerate() {
                let dir = out.join(format!("push_{}", i + 1));
                articulate_sim::write_frames(&rec.frames[w[0]..w[1]], &dir)
                    .map_err(CliError::input)?;
                folders.push(format!("{} ({} frames)", dir.display(), w[1] - w[0]));
            }
            articulate_sim::write_truth(&rec.truth, &out.join(articulate_sim::TRUTH_FILE))
                .map_err(CliError::input)?;
            println!(
                "{} frames written as {} recordings: {}; {} in {}",
                rec.frames.len(),
                folders.len(),
                folders.join(", "),
                articulate_sim::TRUTH_FILE,
                out.display()
            );
            Ok(())
        }
        Command::Eval {
            objects,
            families,
            seeds,
            first_seed,
            task,
            angle,
            slide,
            explore,
            pushes,
            trials: trials_file,
            json,
            all_joints,
            bridge,
            partial_bodies,
        } => {
            let mut params = PipelineParams::default();
            params.graph.bridge = bridge;
            params.graph.partial = partial_bodies;
            params.hcs.partial_bodies = partial_bodies;
            for o in &objects {
                if !PAPER_OBJECTS.contains(&o.as_str()) {
                    return Err(CliError::Usage(format!(
                        "unknown object {o:?}; one of {PAPER_OBJECTS:?}"
                    )));
                }
            }
            let objects = if families.is_empty() {
                objects
            } else {
                eval::expand_families(&families)?
            };
            let start = Instant::now();
            let done = std::sync::atomic::AtomicUsize::new(0);
            let total = objects.len() as u64 * seeds;
            let bar = verbosity.progress(total, "trials");
            let progress = |t: &eval::Trial| {
                let n = done.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1;
                bar.inc(1);
                let ok = t.score.as_ref().is_some_and(|s| s.structure_correct);
                tracing::info!(object = %t.object, seed = t.seed, ok, seconds = t.pipeline_s, "trial");
                if !ok && !verbosity.quiet {
                    let why = t.error.clone().unwrap_or_else(|| {
                        t.score
                            .as_ref()
                            .map(|s| s.problems.join("; "))
                            .unwrap_or_default()
                    });
                    let line = format!("[{n}/{total}] {} seed {}: WRONG: {why}", t.object, t.seed);
                    if bar.is_hidden() {
                        eprintln!("{line}");
                    } else {
                        bar.println(line);
                    }
                }
            };
            let target = task.then_some(eval::EvalTask {
                angle_rad: angle.to_radians(),
                slide_px: slide,
                all_joints,
            });
            let trials = match explore {
                Some(policy) => articulate::explore::run_explore_trials(
                    &objects,
                    first_seed..first_seed + seeds,
                    &params,
                    &articulate::explore::ExploreSettings {
                        policy,
                        pushes,
                        ..Default::default()
                    },
                    &progress,
                ),
                None => eval::run_trials(
                    &objects,
                    first_seed..first_seed + seeds,
                    &params,
                    target,
                    &progress,
                ),
            };
            bar.finish_and_clear();
            let trials = trials?;
            if let Some(p) = &trials_file {
                let v = serde_json::to_string_pretty(&trials).map_err(CliError::input)?;
                cli::write_text_file(p, &v)?;
            }
            if json {
                return print_json(&json!({
                    "trials": trials.len(),
                    "seeds": {"first": first_seed, "per_object": seeds},
                    "objects": eval::structure_rows(&trials),
                    "reliability": eval::reliability_rows(&trials),
                    "recordings": eval::recordings_rows(&trials),
                    "task": (task && !all_joints).then(|| eval::task_rows(&trials, TASK_TOLERANCE)),
                    "joints_task": all_joints.then(|| eval::joints_task_rows(&trials, TASK_TOLERANCE)),
                    "target_deg": task.then_some(angle),
                    "target_slide_px": if task { json!(slide) } else { serde_json::Value::Null },
                    "seconds": start.elapsed().as_secs_f64(),
                    "trials_file": path_json(trials_file.as_deref()),
                }));
            }
            let mut text = format!(
                "\n{}\nReliability of the joints' confidence:\n\n{}",
                eval::structure_table(&trials),
                eval::reliability_table(&trials)
            );
            let recordings = eval::recordings_table(&trials);
            if !recordings.is_empty() {
                text += &format!(
                    "\nScenes of several pushes, learned from the first pushes alone and from all:\n\n{recordings}"
                );
            }
            if all_joints {
                text += &format!("\n{}", eval::joints_task_table(&trials, TASK_TOLERANCE));
            } else if task {
                text += &format!("\n{}", eval::task_table(&trials, TASK_TOLERANCE));
                let misses = eval::task_misses(&trials, TASK_TOLERANCE);
                if !misses.is_empty() {
                    text += &format!(
                        "\nBeyond {TASK_TOLERANCE}° or {TASK_TOLERANCE} px of the target, or not run: {}.\n",
                        misses.join(", ")
                    );
                }
            }
            text += &format!(
                "\n{} trials in {:.1} s\n",
                trials.len(),
                start.elapsed().as_secs_f64()
            );
            std::io::stdout()
                .write_all(text.as_bytes())
                .map_err(|e| CliError::io("<stdout>", e))
        }
        Command::Plan {
            joints,
            angle,
            slide,
            targets,
            json,
        } => {
            let js: articulate_joints::JointSet =
                cli::read_checked(&joints, "joints", articulate_joints::JointSet::validate)?;
            let model =
                articulate_model::build_model(&js, &articulate_model::ModelParams::default());
            // The planner's errors ("no revolute joint") are about this file: name it.
            let name = |e| match e {
                CliError::Input(m) => CliError::Input(format!("{}: {m}", cli::input_name(&joints))),
                other => other,
            };
            if !targets.is_empty() {
                let plans = task::plan_joints(&js, &model, &targets).map_err(name)?;
                if json {
                    return print_json(&json!({
                        "joints": cli::input_name(&joints),
                        "plans": plans,
                    }));
                }
                for (k, p) in plans.iter().enumerate() {
                    let u = if p.unit == "deg" { "°" } else { " px" };
                    println!(
                        "{}. joint {} ({}; body {} about body {}, depth {}): {:.1}{u} now, target {:.1}{u}, {:.1}{u} to go; push at ({:.1}, {:.1}) px towards ({:.3}, {:.3}) for {:.1} px",
                        k + 1, p.joint, p.kind, p.child, p.parent, p.depth, p.current, p.target, p.remaining,
                        p.push.contact[0], p.push.contact[1], p.push.direction[0], p.push.direction[1], p.push.length_px
                    );
                }
                return Ok(());
            }
            let Some(angle) = angle else {
                let (state, plan) =
                    task::plan_slide_from_learned(&js, &model, slide).map_err(name)?;
                let v = serde_json::to_value(&model).map_err(CliError::input)?;
                let joint = &v["joints"][state.joint as usize];
                let (parent, child) = (&joint["parent"], &joint["child"]);
                if json {
                    return print_json(&json!({
                        "joints": cli::input_name(&joints),
                        "joint": {"id": state.joint, "kind": "prismatic", "parent": parent, "child": child},
                        "current_px": plan.current,
                        "target_px": plan.target,
                        "remaining_px": plan.displacement,
                        "push": plan,
                    }));
                }
                println!(
                    "joint {} (prismatic; body {child} slides on body {parent}): the slide is at {:.1} px, target {:.1} px, {:.1} px to go",
                    state.joint, plan.current, plan.target, plan.displacement
                );
                println!(
                    "push body {child} at ({:.1}, {:.1}) px towards ({:.3}, {:.3}) for {:.1} px",
                    plan.contact[0],
                    plan.contact[1],
                    plan.direction[0],
                    plan.direction[1],
                    plan.length_px
                );
                return Ok(());
            };
            let plan = task::plan_from_learned(&js, &model, angle.to_radians()).map_err(name)?;
            let (joint, root, pushed) = task::choose_joint(&model).ok_or_else(|| {
                name(CliError::Input(
                    "the model has no revolute joint to act on".into(),
                ))
            })?;
            if json {
                return print_json(&json!({
                    "joints": cli::input_name(&joints),
                    "joint": {"id": joint, "kind": "revolute", "root": root, "pushed": pushed},
                    "current_deg": plan.current.to_degrees(),
                    "target_deg": plan.target.to_degrees(),
                    "remaining_deg": plan.displacement.to_degrees(),
                    "push": plan,
                }));
            }
            println!(
                "joint {joint} (revolute; body {pushed} turns about body {root}): the links are at {:.1}°, target {:.1}°, {:.1}° to go",
                plan.current.to_degrees(),
                plan.target.to_degrees(),
                plan.displacement.to_degrees()
            );
            println!(
                "push body {pushed} at ({:.1}, {:.1}) px towards ({:.3}, {:.3}) for {:.1} px (lever {:.1} px; this push turns it {:.1}°)",
                plan.contact[0],
                plan.contact[1],
                plan.direction[0],
                plan.direction[1],
                plan.length_px,
                plan.lever_px,
                plan.step.to_degrees()
            );
            Ok(())
        }
        Command::Render {
            frames,
            range,
            joints,
            frame,
            trails,
            output,
            sequence,
            gif,
            #[cfg(feature = "rerun")]
            rrd,
        } => {
            #[cfg(not(feature = "rerun"))]
            let rrd: Option<PathBuf> = None;
            let frames = cli::Inputs(frames);
            let js: articulate_joints::JointSet =
                cli::read_checked(&joints, "joints", articulate_joints::JointSet::validate)?;
            let n = js.bodies.graph.frames as usize;
            // A scene cut off before its first frame is a valid (empty) joints file; `n - 1`
            // below must not underflow on it.
            if n == 0 {
                return Err(CliError::Input(format!(
                    "{}: the learned scene has no frame to draw on",
                    cli::input_name(&joints)
                )));
            }
            let k = frame.unwrap_or(n.saturating_sub(1));
            if k >= n {
                return Err(CliError::Usage(format!(
                    "frame {k} is past the last frame {} of the learned scene",
                    n - 1
                )));
            }
            if let Some(output) = &output {
                let img = cli::frame_rgb(&frames, range, k)?;
                write_png(
                    output,
                    &render::draw(&img, &render::overlay_from_joints(&js, k, trails)),
                )?;
            }
            let to = Interaction {
                sequence: sequence.as_deref(),
                gif: gif.as_deref(),
                rrd: rrd.as_deref(),
            };
            if to.any() {
                render_interaction(&frames, range, &js, &to)?;
            }
            Ok(())
        }
        Command::Completions { shell, bin } => {
            let names: Vec<&str> = if bin == "all" {
                std::iter::once("articulate")
                    .chain(STAGE_BINARIES)
                    .collect()
            } else {
                vec![bin.as_str()]
            };
            let mut script = Vec::new();
            for name in names {
                let mut cmd = match articulate::args::stage_command(name) {
                    Some(c) => c,
                    None => Args::command(),
                };
                clap_complete::generate(shell, &mut cmd, name, &mut script);
            }
            let mut stdout = std::io::stdout().lock();
            stdout
                .write_all(&script)
                .and_then(|()| stdout.flush())
                .map_err(|e| CliError::io("<stdout>", e))
        }
    }
}

/// `ID=VALUE` of `articulate plan --target`.
fn parse_joint_target(s: &str) -> Result<(u32, f64), String> {
    let (id, value) = s
        .split_once('=')
        .ok_or_else(|| format!("{s:?}: expected JOINT=VALUE, e.g. 0=90"))?;
    let id: u32 = id
        .trim()
        .parse()
        .map_err(|_| format!("{s:?}: the joint id must be a non-negative integer"))?;
    let value: f64 = value
        .trim()
        .parse()
        .map_err(|_| format!("{s:?}: the target must be a number"))?;
    if !value.is_finite() {
        return Err(format!("{s:?}: the target must be finite"));
    }
    Ok((id, value))
}

/// `articulate eval --task`: a task succeeds when the true end is within this of the target:
/// degrees of an angle, pixels of a slide (issue 6: 2° and 2 px).
const TASK_TOLERANCE: f64 = 2.0;

fn main() -> ExitCode {
    let args = Args::parse();
    args.verbosity.init_logging();
    cli::finish("articulate", run(args))
}
