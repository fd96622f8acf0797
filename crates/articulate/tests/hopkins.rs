//! Rigid-body segmentation on real trajectories: the Hopkins 155 articulated sequences in
//! `../shared/data/external/hopkins155_articulated` (not in a fresh clone: the test then skips,
//! saying so). Held to what `cargo run --release -p articulate --example hopkins` measures (see
//! docs/results.md): a clustered point is almost never in the wrong body; on the `articulated`
//! sequences (checkerboards moving mostly in their own plane) nearly every point is clustered.

use std::path::Path;

use articulate::hopkins;
use articulate_cluster::HcsParams;
use articulate_graph::GraphParams;

#[test]
fn hopkins_articulated_sequences() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../../shared/data/external/hopkins155_articulated");
    if !root.is_dir() {
        eprintln!(
            "skipped: {} is absent (real data lives outside the repository)",
            root.display()
        );
        return;
    }
    let dirs = hopkins::sequences(&root).expect("list sequences");
    assert!(dirs.len() >= 10, "{} sequences", dirs.len());
    for d in dirs {
        let seq = hopkins::read_sequence(&d).expect("read");
        let s = hopkins::evaluate(&seq, &GraphParams::default(), &HcsParams::default())
            .expect("evaluate");
        assert!(
            s.misclassification_clustered <= 0.10,
            "{}: {:.1}% of clustered points in the wrong body",
            s.name,
            100.0 * s.misclassification_clustered
        );
        if s.name.starts_with("articulated") {
            // Measured 1.8-12.2% (articulated_g12: 10 of its 82 points unclustered since the
            // graph measures motion from the background's when the camera moves; 11.0% before,
            // while the mean over all sequences went from 50.8% to 45.8%).
            assert!(
                s.misclassification <= 0.13,
                "{}: {:.1}% misclassified",
                s.name,
                100.0 * s.misclassification
            );
            assert!(
                s.clusters >= s.groups,
                "{}: {} clusters",
                s.name,
                s.clusters
            );
        }
    }
}
