//! `articulate-track`: frames in, feature tracks out (streamed as frames arrive).

use std::io::{self, IsTerminal, Write};
use std::path::Path;
use std::process::ExitCode;

use articulate::args::TrackArgs as Args;
use articulate::cli::{self, CliError, RangedFrames};
use articulate_format::AtomicFile;
use articulate_track::{FocusSummary, TrackError, TrackSummary, TrackerParams};
use articulate_traj::TrackStreamWriter;
use clap::Parser;

/// Track `source` into a tracks stream on `w` (reopening `args.frames` for the focus pass); a failure
/// to write names the output (a closed pipe is success, see `cli`), any other failure is the
/// input's.
fn track_into<W: Write>(
    w: W,
    source: RangedFrames,
    args: &Args,
    params: &TrackerParams,
    header: &articulate_traj::TrackHeader,
    out_name: &str,
) -> Result<(W, TrackSummary, FocusSummary), CliError> {
    let problem = |p| cli::write_problem(out_name, p);
    let mut progress = cli::TrackProgress::new(&args.verbosity, source.len());
    let mut on_frame = |s: &articulate_track::FrameStats| progress.frame(s);
    let mut stream = TrackStreamWriter::new(w, header).map_err(problem)?;
    let inputs = cli::Inputs(args.frames.clone());
    // (The same inputs `run` opened `source` from, for the focus pass to read again.)
    let open = cli::reopener(&inputs, args.range, source);
    let (summary, focus) =
        articulate_track::track_frames_focused(open, params, &mut stream, Some(&mut on_frame))
            .map_err(|e| match e {
                TrackError::Write(p) => cli::write_problem(out_name, p),
                other => CliError::input(other),
            })?;
    Ok((stream.finish().map_err(problem)?, summary, focus))
}

fn run(args: Args) -> Result<(), CliError> {
    let mut params = TrackerParams {
        max_features: args.max_features,
        redetect: args.redetect,
        predict_motion: !args.no_predict,
        occlusion_rescue: !args.no_rescue,
        reject_repeats: !args.no_repeat_test,
        ..TrackerParams::default()
    };
    if args.no_monitor {
        params.min_appearance_correlation = None;
    }
    // A stream on stdin can be read once only.
    let inputs = cli::Inputs(args.frames.clone());
    params.focus.enabled = !args.no_focus && !inputs.is_stdin();
    params
        .validate()
        .map_err(|e| CliError::Usage(e.to_string()))?;
    let (source, w, h) = cli::open_frames(&inputs)?;
    params.region = args.detection.region(&inputs.to_string(), w, h)?;
    let source = RangedFrames::new(source, args.range);
    if source.is_empty() {
        return Err(CliError::Input(format!(
            "{inputs}: --frames selects none of its frames"
        )));
    }
    tracing::info!(
        source = %inputs,
        width = w,
        height = h,
        frames = ?source.len(),
        focus = params.focus.enabled,
        roi = ?args.detection.roi,
        mask = ?args.detection.mask,
        "tracking"
    );
    let source_name = cli::frames_name(&inputs, args.range);
    let header = articulate_track::tracks_header(w, h, &source_name, &params);
    let out_name = args
        .output
        .as_ref()
        .map_or("<stdout>".to_string(), |p| p.display().to_string());
    let (summary, focus) = match args.output.as_deref().filter(|p| *p != Path::new("-")) {
        Some(path) => {
            let file = AtomicFile::create(path).map_err(|e| CliError::io(&out_name, e))?;
            let (file, s, f) = track_into(file, source, &args, &params, &header, &out_name)?;
            file.commit().map_err(|e| CliError::io(&out_name, e))?;
            (s, f)
        }
        None => {
            if io::stdout().is_terminal() {
                return Err(CliError::Usage("refusing to write binary tracks to the terminal: give -o PATH or pipe into articulate-graph".into()));
            }
            let stdout = io::stdout();
            let (mut w, s, f) = track_into(
                io::BufWriter::new(stdout.lock()),
                source,
                &args,
                &params,
                &header,
                &out_name,
            )?;
            w.flush().map_err(|e| CliError::io(&out_name, e))?;
            (s, f)
        }
    };
    tracing::info!(
        frames = summary.frames,
        detected = summary.features_detected,
        kept_to_end = summary.kept_to_end,
        focus_added = focus.added,
        "tracked"
    );
    if args.stats {
        cli::print_stats(
            "articulate-track",
            &serde_json::json!({ "tracking": summary, "focus": focus }),
        );
    }
    Ok(())
}

fn main() -> ExitCode {
    let args = Args::parse();
    args.verbosity.init_logging();
    cli::finish("articulate-track", run(args))
}
