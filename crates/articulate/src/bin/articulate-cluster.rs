//! `articulate-cluster`: distance graph in, rigid bodies out (HCS on Stoer–Wagner minimum cuts).

use std::io::Write;
use std::process::ExitCode;
use std::time::Instant;

use articulate::args::ClusterArgs as Args;
use articulate::cli::{self, CliError, Output};
use articulate_cluster::HcsParams;
use articulate_graph::DistanceGraph;
use clap::Parser;

fn run(args: Args) -> Result<(), CliError> {
    let params = HcsParams {
        min_body_features: args.min_size,
        partial_bodies: args.partial_bodies,
        ..HcsParams::default()
    };
    let start = Instant::now();
    if let Some(path) = &args.edge_list {
        let mut text = String::new();
        std::io::Read::read_to_string(&mut cli::open_input(path)?, &mut text)
            .map_err(|e| CliError::Input(format!("{}: {e}", cli::input_name(path))))?;
        let edges = articulate_cluster::parse_edge_list(&text)
            .map_err(|e| CliError::Input(format!("{}: {e}", cli::input_name(path))))?;
        let clustering = edges
            .cluster(&params)
            .map_err(|e| CliError::Input(format!("{}: {e}", cli::input_name(path))))?;
        let out = articulate_cluster::format_clusters(&clustering, &edges.ids);
        std::io::stdout()
            .write_all(out.as_bytes())
            .map_err(|e| CliError::io("<stdout>", e))?;
        if args.stats {
            cli::print_stats(
                "articulate-cluster",
                &serde_json::json!({"cluster_s": start.elapsed().as_secs_f64(), "clusters": clustering.clusters.len(), "min_cut_calls": clustering.min_cut_calls}),
            );
        }
        return Ok(());
    }
    let graph: DistanceGraph = cli::read_checked(&args.input, "graph", DistanceGraph::validate)?;
    let t = Instant::now();
    let bodies = articulate_cluster::cluster_graph(graph, &params)
        .map_err(|e| CliError::Input(format!("{}: {e}", cli::input_name(&args.input))))?;
    let cluster_s = t.elapsed().as_secs_f64();
    tracing::info!(
        bodies = ?bodies.bodies.iter().map(|b| b.vertices.len()).collect::<Vec<_>>(),
        noise = bodies.noise.len(),
        seconds = cluster_s,
        "clustered"
    );
    if let Some(path) = &args.csv {
        let body_of = bodies.body_of_vertex();
        articulate_format::write_atomic(path, |w| {
            writeln!(w, "feature,body,x,y")?;
            for (v, f) in bodies.graph.features.iter().enumerate() {
                let body = body_of[v].map_or(-1, |b| b as i64);
                let p = f.positions.first().copied().unwrap_or([f32::NAN; 2]);
                writeln!(w, "{},{},{},{}", f.id, body, p[0], p[1])?;
            }
            Ok(())
        })
        .map_err(|e| CliError::io(&path.display().to_string(), e))?;
    }
    cli::write_payload(&Output::from_arg(args.output.as_deref()), &bodies)?;
    if args.stats {
        cli::print_stats(
            "articulate-cluster",
            &serde_json::json!({
                "cluster_s": cluster_s, "bodies": bodies.bodies.iter().map(|b| b.vertices.len()).collect::<Vec<_>>(),
                "noise": bodies.noise.len(), "min_cut_calls": bodies.min_cut_calls, "total_s": start.elapsed().as_secs_f64(),
            }),
        );
    }
    Ok(())
}

fn main() -> ExitCode {
    let args = Args::parse();
    args.verbosity.init_logging();
    cli::finish("articulate-cluster", run(args))
}
