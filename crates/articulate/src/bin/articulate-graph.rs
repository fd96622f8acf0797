//! `articulate-graph`: tracks in, distance graph out.

use std::process::ExitCode;
use std::time::Instant;

use articulate::args::GraphArgs as Args;
use articulate::cli::{self, CliError, Output};
use articulate_graph::GraphParams;
use clap::Parser;

fn run(args: Args) -> Result<(), CliError> {
    let start = Instant::now();
    let mut r = cli::open_input(&args.input)?;
    let read = articulate_traj::read_tracks(&mut r, &cli::input_name(&args.input))
        .map_err(CliError::input)?;
    if read.truncated {
        eprintln!(
            "articulate-graph: warning: {} was cut off; using its complete frames",
            cli::input_name(&args.input)
        );
    }
    let read_s = start.elapsed().as_secs_f64();
    let params = GraphParams {
        tolerance_px: args.tolerance,
        bridge: args.bridge,
        partial: args.partial,
        ..GraphParams::default()
    };
    let t = Instant::now();
    let graph = articulate_graph::build_graph(&read.tracks, &params)
        .map_err(|e| CliError::Input(format!("{}: {e}", cli::input_name(&args.input))))?;
    let build_s = t.elapsed().as_secs_f64();
    tracing::info!(
        vertices = graph.features.len(),
        partial_vertices = graph.partial.len(),
        edges = graph.edges.len(),
        tolerance = ?graph.tolerance,
        seconds = build_s,
        "distance graph built"
    );
    cli::write_payload(&Output::from_arg(args.output.as_deref()), &graph)?;
    if args.stats {
        cli::print_stats(
            "articulate-graph",
            &serde_json::json!({
                "read_s": read_s, "graph_s": build_s, "vertices": graph.features.len(), "partial_vertices": graph.partial.len(), "edges": graph.edges.len(),
                "tolerance": graph.tolerance, "total_s": start.elapsed().as_secs_f64(),
            }),
        );
    }
    Ok(())
}

fn main() -> ExitCode {
    let args = Args::parse();
    args.verbosity.init_logging();
    cli::finish("articulate-graph", run(args))
}
