//! `articulate-joints`: rigid bodies in, joints out.

use std::process::ExitCode;
use std::time::Instant;

use articulate::args::JointsArgs as Args;
use articulate::cli::{self, CliError, Output};
use articulate_cluster::BodySet;
use articulate_joints::JointParams;
use clap::Parser;

fn run(args: Args) -> Result<(), CliError> {
    let bodies: BodySet = cli::read_checked(&args.input, "bodies", BodySet::validate)?;
    let t = Instant::now();
    let joints = articulate_joints::find_joints(bodies, &JointParams::default())
        .map_err(|e| CliError::Input(format!("{}: {e}", cli::input_name(&args.input))))?;
    let joints_s = t.elapsed().as_secs_f64();
    tracing::info!(
        joints = joints.joints.len(),
        pairs = joints.pairs.len(),
        seconds = joints_s,
        "joints classified"
    );
    cli::write_payload(&Output::from_arg(args.output.as_deref()), &joints)?;
    if args.stats {
        cli::print_stats(
            "articulate-joints",
            &serde_json::json!({"joints_s": joints_s, "joints": joints.joints.len(), "pairs": joints.pairs.len()}),
        );
    }
    Ok(())
}

fn main() -> ExitCode {
    let args = Args::parse();
    args.verbosity.init_logging();
    cli::finish("articulate-joints", run(args))
}
