//! `articulate`: learn the kinematic model of an articulated object by watching a push.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

use articulate::cli::{self, CliError};
use articulate::pipeline::{self, PipelineParams};
use articulate::{eval, render, task};
use articulate_sim::{Scene, SceneSpec, PAPER_OBJECTS};
use articulate_track::{FolderSource, GrayImage};
use clap::{CommandFactory, Parser, Subcommand};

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
  articulate run --frames frames/ --out model.json --urdf model.urdf
  articulate sim --object pliers --seed 3 --out pliers/
  articulate eval --seeds 30
  source <(articulate completions bash)            # tab completion in this shell";

#[derive(Subcommand)]
enum Command {
    /// Simulate a robot pushing scissors, learn their model, and open the blades to 90°.
    #[command(
        after_help = "Examples:\n  articulate demo\n  articulate demo --object pliers --seed 3 --angle 60 --out out/pliers"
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
    },
    /// Run the whole pipeline on a frames folder and write the model.
    #[command(
        after_help = "Examples:\n  articulate run --frames frames/ --out model.json --urdf model.urdf\n  articulate run --frames frames/ --out model.json --keep stages/ --overlay overlay.png --stats"
    )]
    Run {
        /// Frames folder (PNG/JPEG in natural name order).
        #[arg(long)]
        frames: PathBuf,
        /// Model JSON output (`-` for stdout).
        #[arg(long, default_value = "-")]
        out: PathBuf,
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
        /// Print time per stage as JSON on stderr.
        #[arg(long)]
        stats: bool,
    },
    /// Simulate one of the paper's objects being pushed; write frames and ground truth.
    #[command(
        after_help = "Examples:\n  articulate sim --object scissors --seed 0 --out scissors/\n  articulate sim --object stapler --frames 30 --clean --out stapler/"
    )]
    Sim {
        /// Object name.
        #[arg(long, value_parser = clap::builder::PossibleValuesParser::new(PAPER_OBJECTS))]
        object: String,
        /// Seed (initial pose, configuration, motion, noise).
        #[arg(long, default_value_t = 0)]
        seed: u64,
        /// Output folder.
        #[arg(long)]
        out: PathBuf,
        /// Number of frames.
        #[arg(long)]
        frames: Option<usize>,
        /// Turn every nuisance off (lighting drift, highlights, noise, blur, shadows).
        #[arg(long)]
        clean: bool,
    },
    /// Run simulator trials and score them against ground truth.
    #[command(
        after_help = "Examples:\n  articulate eval --seeds 30\n  articulate eval --objects scissors,pliers --seeds 5 --task --json trials.json"
    )]
    Eval {
        /// Objects (comma separated).
        #[arg(long, value_delimiter = ',', default_values_t = PAPER_OBJECTS.iter().map(|s| s.to_string()).collect::<Vec<_>>())]
        objects: Vec<String>,
        /// Seeds per object.
        #[arg(long, default_value_t = 30)]
        seeds: u64,
        /// First seed.
        #[arg(long, default_value_t = 0)]
        first_seed: u64,
        /// Also run the closed-loop task (open to `--angle`) on the revolute objects.
        #[arg(long)]
        task: bool,
        /// Target angle for `--task`, degrees.
        #[arg(long, default_value_t = 90.0)]
        angle: f64,
        /// Write every trial as JSON here.
        #[arg(long)]
        json: Option<PathBuf>,
    },
    /// Plan the push that brings a revolute joint of a learned scene to a target angle.
    #[command(after_help = "Example:\n  articulate plan --joints stages/joints.bin --angle 90")]
    Plan {
        /// Joints file (from articulate-joints or `articulate run --keep`).
        #[arg(long)]
        joints: String,
        /// Target angle between the links, degrees.
        #[arg(long)]
        angle: f64,
    },
    /// Draw a learned scene on a frame: bodies, joints (Figs. 6–7 of the paper).
    #[command(
        after_help = "Examples:\n  articulate render --frames frames/ --joints stages/joints.bin -o overlay.png\n  articulate render --frames frames/ --joints stages/joints.bin --frame 0 --trails -o trails.png"
    )]
    Render {
        /// Frames folder the scene was learned from.
        #[arg(long)]
        frames: PathBuf,
        /// Joints file (from articulate-joints or `articulate run --keep`).
        #[arg(long)]
        joints: String,
        /// Frame to draw on (default: the last).
        #[arg(long)]
        frame: Option<usize>,
        /// Draw feature trails up to the frame.
        #[arg(long)]
        trails: bool,
        /// Output PNG.
        #[arg(short, long)]
        output: PathBuf,
    },
    /// Print a shell completion script for `articulate` on stdout.
    #[command(after_help = COMPLETIONS_EXAMPLES)]
    Completions {
        /// The shell.
        #[arg(value_enum)]
        shell: clap_complete::Shell,
    },
}

const COMPLETIONS_EXAMPLES: &str = "Examples:
  source <(articulate completions bash)                                  # this bash session
  articulate completions bash > ~/.local/share/bash-completion/completions/articulate
  articulate completions zsh > ~/.zfunc/_articulate                       # with fpath+=~/.zfunc
  articulate completions fish > ~/.config/fish/completions/articulate.fish";

fn write_png(path: &Path, img: &image::RgbImage) -> Result<(), CliError> {
    let bytes = articulate_sim::encode_png(img, path).map_err(CliError::input)?;
    articulate_format::write_atomic(path, |w| w.write_all(&bytes))
        .map_err(|e| CliError::io(&path.display().to_string(), e))
}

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
    s += &format!(
        "features: {} detected{focus}, {} tracked through all {} frames, {} in bodies, {} discarded as noise\n",
        out.track_summary.features_detected,
        js.bodies.graph.features.len(),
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

fn demo(
    out_dir: &Path,
    object: &str,
    seed: u64,
    angle: f64,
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
    println!(
        "simulated {} frames of {object} (seed {seed}) in {sim_s:.2} s -> {}",
        recording.frames.len(),
        frames_dir.display()
    );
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
    print!("{}", summary_lines(&out));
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
    // The task.
    let outcome = task::reach_angle(
        &mut scene,
        &out.joints,
        &out.model,
        angle.to_radians(),
        &task::TaskParams::default(),
    )?;
    if let Some(first) = outcome.pushes.first() {
        let mut o = render::overlay_from_joints(&out.joints, last, false);
        o.pushes
            .push((first.contact, first.direction, first.length_px));
        write_png(
            &out_dir.join("plan.png"),
            &render::draw(&recording.frames[last], &o),
        )?;
    }
    if let Some(f) = outcome.frames.last() {
        write_png(&out_dir.join("final.png"), f)?;
        let task_dir = out_dir.join("task_frames");
        mkdir(&task_dir)?;
        for (k, f) in outcome.frames.iter().enumerate() {
            write_png(&task_dir.join(articulate_sim::frame_file_name(k)), f)?;
        }
    }
    let truth_txt = outcome
        .true_deg
        .map_or("unknown".into(), |d| format!("{d:.1}°"));
    println!(
        "task: angle between the links {:.1}° -> {:.1}° measured, {truth_txt} true; target {:.1}° ({} pushes{})",
        outcome.start_deg,
        outcome.measured_deg,
        outcome.target_deg,
        outcome.pushes.len(),
        outcome.reason.as_ref().map_or(String::new(), |r| format!("; stopped: {r}"))
    );
    println!("outputs: {} (model.json, model.urdf, model.dot, overlay.png, plan.png, final.png, frames/, task_frames/, intermediate/)", out_dir.display());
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
        } => demo(&out, &object, seed, angle, &verbosity),
        Command::Run {
            frames,
            out,
            keep,
            urdf,
            dot,
            overlay,
            stats,
        } => {
            let source = FolderSource::open(&frames).map_err(CliError::input)?;
            let (w, h) = source.dimensions().map_err(CliError::input)?;
            tracing::info!(frames = %frames.display(), count = source.len(), width = w, height = h, "run");
            let mut progress = cli::TrackProgress::new(&verbosity, Some(source.len()));
            let result = pipeline::run_observed(
                || FolderSource::open(&frames),
                &frames.display().to_string(),
                w,
                h,
                &PipelineParams::default(),
                keep.as_deref(),
                Some(&mut |s| progress.frame(s)),
            )?;
            drop(progress);
            write_model_files(&result.model, &out, urdf.as_deref(), dot.as_deref())?;
            if let Some(p) = overlay {
                let src = FolderSource::open(&frames).map_err(CliError::input)?;
                let last_file = src.files().last().cloned();
                if let Some(f) = last_file {
                    let img = image::open(&f)
                        .map_err(|e| CliError::Input(format!("{}: {e}", f.display())))?
                        .to_rgb8();
                    let k = result.joints.bodies.graph.frames as usize - 1;
                    write_png(
                        &p,
                        &render::draw(&img, &render::overlay_from_joints(&result.joints, k, false)),
                    )?;
                }
            }
            if stats {
                cli::print_stats(
                    "articulate run",
                    &serde_json::json!({"times": result.times, "track": result.track_summary}),
                );
            }
            if out != Path::new("-") && !verbosity.quiet {
                eprint!("{}", summary_lines(&result));
            }
            Ok(())
        }
        Command::Sim {
            object,
            seed,
            out,
            frames,
            clean,
        } => {
            let mut spec = SceneSpec::paper(&object)
                .ok_or_else(|| CliError::Usage(format!("unknown object {object:?}")))?;
            if let Some(n) = frames {
                spec.frames = n;
            }
            if clean {
                spec.nuisances = articulate_sim::Nuisances::none();
            }
            let rec = articulate_sim::simulate(&spec, seed).map_err(CliError::input)?;
            articulate_sim::write_recording(&rec, &out).map_err(CliError::input)?;
            println!(
                "{} frames and {} written to {}",
                rec.frames.len(),
                articulate_sim::TRUTH_FILE,
                out.display()
            );
            Ok(())
        }
        Command::Eval {
            objects,
            seeds,
            first_seed,
            task,
            angle,
            json,
        } => {
            for o in &objects {
                if !PAPER_OBJECTS.contains(&o.as_str()) {
                    return Err(CliError::Usage(format!(
                        "unknown object {o:?}; one of {PAPER_OBJECTS:?}"
                    )));
                }
            }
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
            let target = task.then_some(angle.to_radians());
            let trials = eval::run_trials(
                &objects,
                first_seed..first_seed + seeds,
                &PipelineParams::default(),
                target,
                &progress,
            );
            bar.finish_and_clear();
            let trials = trials?;
            let mut text = format!("\n{}", eval::structure_table(&trials));
            if task {
                text += &format!("\n{}", eval::task_table(&trials, 2.0));
            }
            text += &format!(
                "\n{} trials in {:.1} s\n",
                trials.len(),
                start.elapsed().as_secs_f64()
            );
            std::io::stdout()
                .write_all(text.as_bytes())
                .map_err(|e| CliError::io("<stdout>", e))?;
            if let Some(p) = json {
                let v = serde_json::to_string_pretty(&trials).map_err(CliError::input)?;
                cli::write_text_file(&p, &v)?;
            }
            Ok(())
        }
        Command::Plan { joints, angle } => {
            let js: articulate_joints::JointSet =
                cli::read_checked(&joints, "joints", articulate_joints::JointSet::validate)?;
            let model =
                articulate_model::build_model(&js, &articulate_model::ModelParams::default());
            // The planner's errors ("no revolute joint") are about this file: name it.
            let plan =
                task::plan_from_learned(&js, &model, angle.to_radians()).map_err(|e| match e {
                    CliError::Input(m) => {
                        CliError::Input(format!("{}: {m}", cli::input_name(&joints)))
                    }
                    other => other,
                })?;
            let text = serde_json::to_string_pretty(&plan).map_err(CliError::input)?;
            println!("{text}");
            Ok(())
        }
        Command::Render {
            frames,
            joints,
            frame,
            trails,
            output,
        } => {
            let js: articulate_joints::JointSet =
                cli::read_checked(&joints, "joints", articulate_joints::JointSet::validate)?;
            let src = FolderSource::open(&frames).map_err(CliError::input)?;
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
            let file = src.files().get(k).cloned().ok_or_else(|| {
                CliError::Input(format!("{}: has no frame {k}", frames.display()))
            })?;
            let img = image::open(&file)
                .map_err(|e| CliError::Input(format!("{}: {e}", file.display())))?
                .to_rgb8();
            write_png(
                &output,
                &render::draw(&img, &render::overlay_from_joints(&js, k, trails)),
            )
        }
        Command::Completions { shell } => {
            let mut script = Vec::new();
            clap_complete::generate(shell, &mut Args::command(), "articulate", &mut script);
            let mut stdout = std::io::stdout().lock();
            stdout
                .write_all(&script)
                .and_then(|()| stdout.flush())
                .map_err(|e| CliError::io("<stdout>", e))
        }
    }
}

fn main() -> ExitCode {
    let args = Args::parse();
    args.verbosity.init_logging();
    cli::finish("articulate", run(args))
}
