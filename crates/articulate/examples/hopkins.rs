//! Rigid-body segmentation on the Hopkins 155 articulated sequences (see `articulate::hopkins`).
//! `cargo run --release -p articulate --example hopkins -- [DIR]` (default
//! `../shared/data/external/hopkins155_articulated`). With `TOL=px` a fixed graph tolerance.

use articulate::hopkins;
use articulate_cluster::HcsParams;
use articulate_graph::GraphParams;

fn main() {
    let root = std::env::args()
        .nth(1)
        .unwrap_or_else(|| "../shared/data/external/hopkins155_articulated".into());
    let mut graph = GraphParams::default();
    if let Ok(v) = std::env::var("TOL") {
        graph.tolerance_px = Some(v.parse().expect("TOL in pixels"));
    }
    let dirs = match hopkins::sequences(std::path::Path::new(&root)) {
        Ok(d) => d,
        Err(e) => {
            eprintln!("{e}");
            std::process::exit(1);
        }
    };
    let mut scores = Vec::new();
    for d in dirs {
        let seq = hopkins::read_sequence(&d).expect("sequence");
        scores.push(hopkins::evaluate(&seq, &graph, &HcsParams::default()).expect("evaluate"));
    }
    print!("{}", hopkins::table(&scores));
}
