//! `articulate-cluster`: distance graph in, rigid bodies out (HCS on Stoer–Wagner minimum cuts).

use std::io::Write;
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Instant;

use articulate::cli::{self, CliError, Output};
use articulate_cluster::HcsParams;
use articulate_graph::DistanceGraph;
use clap::Parser;

/// Split the distance graph into highly connected subgraphs: each is a rigid body; clusters of 3 or
/// fewer features are noise.
///
/// With `--edge-list FILE` it clusters any graph given as lines `u v [w]` (`#` comments) and prints
/// one cluster per line, space-separated vertex ids, largest first.
#[derive(Parser)]
#[command(name = "articulate-cluster", version, about, long_about, after_help = EXAMPLES)]
struct Args {
    /// Graph file from articulate-graph, or `-` for stdin.
    #[arg(default_value = "-")]
    input: String,
    /// Output bodies file (default: stdout).
    #[arg(short, long)]
    output: Option<PathBuf>,
    /// Cluster a plain edge list instead (`-` for stdin) and print clusters as text.
    #[arg(long, value_name = "FILE", conflicts_with = "input")]
    edge_list: Option<String>,
    /// Smallest cluster kept (the paper discards 3 or fewer features).
    #[arg(long, default_value_t = HcsParams::default().min_body_features)]
    min_size: u32,
    /// Also write the bodies as CSV for spreadsheets and numpy: `feature,body,x,y`, one row per
    /// feature of the graph, `body` -1 for noise, (x, y) its frame-0 position in pixels.
    #[arg(long, value_name = "PATH", conflicts_with = "edge_list")]
    csv: Option<PathBuf>,
    /// Print timings as JSON on stderr.
    #[arg(long)]
    stats: bool,
    #[command(flatten)]
    verbosity: cli::Verbosity,
}

const EXAMPLES: &str = "Examples:
  articulate-graph scissors.tracks | articulate-cluster -o scissors.bodies
  articulate-cluster scissors.graph -o scissors.bodies --csv bodies.csv
  articulate-cluster --edge-list graph.txt";

fn run(args: Args) -> Result<(), CliError> {
    let params = HcsParams {
        min_body_features: args.min_size,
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
