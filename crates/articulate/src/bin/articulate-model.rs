//! `articulate-model`: joints in, kinematic model out (JSON, URDF, DOT).

use std::process::ExitCode;

use articulate::args::ModelArgs as Args;
use articulate::cli::{self, CliError, Output};
use articulate_joints::JointSet;
use articulate_model::ModelParams;
use clap::Parser;

fn run(args: Args) -> Result<(), CliError> {
    let joints: JointSet = cli::read_checked(&args.input, "joints", JointSet::validate)?;
    let params = ModelParams {
        roots: args.root.clone(),
        ..ModelParams::default()
    };
    cli::check_roots(&cli::input_name(&args.input), &params, &joints)?;
    let model = articulate_model::build_model(&joints, &params);
    tracing::info!(
        bodies = model.bodies.len(),
        joints = model.joints.len(),
        objects = model.objects.len(),
        "model built"
    );
    // Not an error (the model is the answer), but a pipe's user should not have to read the JSON
    // to learn that nothing could be learned.
    if let Some(why) = &model.insufficient_evidence {
        eprintln!(
            "articulate-model: note: {}: too little evidence: {why}",
            cli::input_name(&args.input)
        );
    }
    let json = model.to_json_pretty();
    Output::from_arg(args.output.as_deref()).write_with(|w| {
        w.write_all(json.as_bytes())
            .map_err(|e| CliError::io("model", e))
    })?;
    if let Some(p) = &args.urdf {
        cli::write_text_file(
            p,
            &articulate_model::to_urdf(&model, args.scale, "articulate"),
        )?;
    }
    if let Some(p) = &args.dot {
        cli::write_text_file(p, &articulate_model::to_dot(&model))?;
    }
    Ok(())
}

fn main() -> ExitCode {
    let args = Args::parse();
    args.verbosity.init_logging();
    cli::finish("articulate-model", run(args))
}
