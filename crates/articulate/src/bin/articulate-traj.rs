//! `articulate-traj`: inspect, export and recover tracks files written by `articulate-track`.

use std::io::Write;
use std::process::ExitCode;

use articulate::args::{ExportFormat, TrajArgs as Args, TrajCommand as Command};
use articulate::cli::{self, CliError, Output};
use clap::Parser;

fn read(input: &str) -> Result<articulate_traj::ReadTracks, CliError> {
    let mut r = cli::open_input(input)?;
    articulate_traj::read_tracks(&mut r, &cli::input_name(input)).map_err(CliError::input)
}

fn run(args: Args) -> Result<(), CliError> {
    match args.command {
        Command::Info { input, json } => {
            let r = read(&input)?;
            let s = &r.tracks;
            let complete = s.complete().len();
            let summary = serde_json::json!({
                "file": cli::input_name(&input),
                "width": s.header.width, "height": s.header.height, "source": s.header.source,
                "frames": s.frames, "features": s.tracks.len(), "tracked_through_all_frames": complete,
                "ended": s.end_counts(), "truncated": r.truncated, "truncation": r.truncation,
            });
            let text = if json {
                format!("{summary}\n")
            } else {
                let mut t = format!(
                    "{}: {}x{} px, {} frames, {} features, {} tracked through every frame\n",
                    cli::input_name(&input),
                    s.header.width,
                    s.header.height,
                    s.frames,
                    s.tracks.len(),
                    complete
                );
                for (k, v) in s.end_counts() {
                    t += &format!("  {k:>16}: {v}\n");
                }
                if let Some(m) = &r.truncation {
                    t += &format!("  CUT OFF: {m} (complete frames shown; `articulate-traj recover` rewrites them)\n");
                }
                t
            };
            std::io::stdout()
                .write_all(text.as_bytes())
                .map_err(|e| CliError::io("<stdout>", e))
        }
        Command::Export {
            input,
            format,
            output,
        } => {
            let r = read(&input)?;
            if r.truncated {
                eprintln!(
                    "articulate-traj: warning: {} was cut off; exporting its complete frames",
                    cli::input_name(&input)
                );
            }
            let out = Output::from_arg(output.as_deref());
            let name = out.name();
            out.write_with(|w| {
                match format {
                    ExportFormat::Csv => articulate_traj::export_csv(&r.tracks, w),
                    ExportFormat::Json => articulate_traj::export_json(&r.tracks, w),
                }
                .map_err(|e| CliError::io(&name, e))
            })
        }
        Command::Recover { input, output } => {
            let r = read(&input)?;
            let out = Output::File(output);
            let name = out.name();
            out.write_with(|w| {
                r.tracks
                    .write(w)
                    .map(|_| ())
                    .map_err(|p| cli::write_problem(&name, p))
            })?;
            // Say what was lost as well as what was kept: a user recovering a killed run needs
            // to know where the stream stopped.
            let how = match &r.truncation {
                Some(m) => format!("was cut off ({m})"),
                None => "was already complete".into(),
            };
            eprintln!(
                "articulate-traj: {} {how}; recovered {} complete frames of {} features into {name}",
                cli::input_name(&input),
                r.tracks.frames,
                r.tracks.tracks.len(),
            );
            Ok(())
        }
    }
}

fn main() -> ExitCode {
    let args = Args::parse();
    args.verbosity.init_logging();
    cli::finish("articulate-traj", run(args))
}
