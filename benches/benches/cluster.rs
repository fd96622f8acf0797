//! HCS and one minimum cut on distance-graph-shaped inputs (`articulate_benches::distance_like_graph`:
//! 3 dense bodies, 0.5 cross edges per vertex, 15 % noise vertices), at 250/500/1000/5000 features.
//!
//! `cargo bench -p articulate-benches --bench cluster` measures ours; `--features peers` (or
//! `--features rustworkx`) adds textbook HCS over rustworkx-core's `stoer_wagner_min_cut` and one
//! rustworkx min cut on the same graphs. Before measuring, the setup prints and checks:
//!
//! * with the peer, that textbook HCS over rustworkx-core gives exactly our clusters at 250, 500 and
//!   1000 features (an `assert`), with both min-cut call counts and the wall time of that one
//!   rustworkx run (a plain timer). Criterion measures the rustworkx HCS only where that one run
//!   took under [`RUSTWORKX_CRITERION_MAX`]; above, the one timed run is the measurement.
//!   `RUSTWORKX_MAX_FEATURES=500` leaves out the 1000-feature peer (check and min cut; its one
//!   HCS run takes minutes).
//! * what the HCS options `low_degree_removal` and `singleton_adoption` change in the clusters:
//!   vertices placed differently from the default (both off), and from the planted truth.

use std::time::Duration;
#[cfg(feature = "rustworkx")]
use std::time::Instant;

use articulate_benches::{differing_vertices, distance_like_partition};
use articulate_cluster::{hcs, HcsParams};
use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, SamplingMode};

/// A single rustworkx HCS run longer than this is measured once with a timer, not by criterion.
#[allow(dead_code)]
const RUSTWORKX_CRITERION_MAX: Duration = Duration::from_secs(60);

fn params(low_degree_removal: bool, singleton_adoption: bool) -> HcsParams {
    HcsParams {
        low_degree_removal,
        singleton_adoption,
        ..HcsParams::default()
    }
}

/// Print what the HCS options change on the bench graphs.
fn report_options() {
    eprintln!(
        "\nHCS options on the bench graphs: vertices placed differently from the default \
         (both off) / from the planted truth; clusters, noise vertices, min-cut calls"
    );
    eprintln!(
        "{:>8} {:>8} {:>22} {:>22} {:>22} {:>22}",
        "features", "edges", "default", "low_degree_removal", "singleton_adoption", "both"
    );
    for n in [250u32, 500, 1000, 5000] {
        let p = distance_like_partition(n);
        let base = hcs(p.n, &p.edges, &params(false, false)).expect("valid graph");
        let mut cells = Vec::new();
        for (low, adopt) in [(false, false), (true, false), (false, true), (true, true)] {
            let c = hcs(p.n, &p.edges, &params(low, adopt)).expect("valid graph");
            cells.push(format!(
                "{}/{} {}c {}n {}cut",
                differing_vertices(p.n, &base.clusters, &c.clusters),
                differing_vertices(p.n, &p.bodies, &c.clusters),
                c.clusters.len(),
                c.noise.len(),
                c.min_cut_calls
            ));
        }
        eprintln!(
            "{n:>8} {:>8} {:>22} {:>22} {:>22} {:>22}",
            p.edges.len(),
            cells[0],
            cells[1],
            cells[2],
            cells[3]
        );
    }
}

/// Largest size the rustworkx peer runs at: `RUSTWORKX_MAX_FEATURES`, else 1000.
#[cfg(feature = "rustworkx")]
fn rustworkx_max() -> u32 {
    std::env::var("RUSTWORKX_MAX_FEATURES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(1000)
}

/// Sizes at which criterion measures the rustworkx HCS (after checking it against ours at every
/// size and timing it once).
#[cfg(feature = "rustworkx")]
fn check_rustworkx() -> Vec<u32> {
    use articulate_benches::rustworkx_hcs::hcs_rustworkx;
    eprintln!(
        "\nTextbook HCS over rustworkx-core 0.18 stoer_wagner_min_cut against ours (one run each)"
    );
    eprintln!(
        "{:>8} {:>8} {:>9} {:>6} {:>10} {:>10} {:>12} {:>12}",
        "features", "edges", "clusters", "noise", "our cuts", "rwx cuts", "our time", "rwx time"
    );
    let max = rustworkx_max();
    let mut measure = Vec::new();
    for n in [250u32, 500, 1000].into_iter().filter(|&n| n <= max) {
        let p = distance_like_partition(n);
        let t = Instant::now();
        let ours = hcs(p.n, &p.edges, &HcsParams::default()).expect("valid graph");
        let t_ours = t.elapsed();
        let t = Instant::now();
        let theirs = hcs_rustworkx(p.n, &p.edges, HcsParams::default().min_body_features);
        let t_theirs = t.elapsed();
        eprintln!(
            "{n:>8} {:>8} {:>9} {:>6} {:>10} {:>10} {:>12.2?} {:>12.2?}",
            p.edges.len(),
            ours.clusters.len(),
            ours.noise.len(),
            ours.min_cut_calls,
            theirs.min_cut_calls,
            t_ours,
            t_theirs
        );
        assert_eq!(
            theirs.clusters, ours.clusters,
            "{n} features: textbook HCS over rustworkx-core gives other clusters"
        );
        assert_eq!(theirs.noise, ours.noise, "{n} features: other noise");
        if t_theirs < RUSTWORKX_CRITERION_MAX {
            measure.push(n);
        } else {
            eprintln!(
                "{n} features: one rustworkx HCS run took {t_theirs:.1?} (> {:?}): that run is the \
                 measurement, criterion skips it",
                RUSTWORKX_CRITERION_MAX
            );
        }
    }
    measure
}

fn bench(c: &mut Criterion) {
    report_options();
    #[cfg(feature = "rustworkx")]
    let rustworkx_sizes = check_rustworkx();

    let mut g = c.benchmark_group("hcs");
    g.sample_size(10);
    g.sampling_mode(SamplingMode::Flat);
    for n in [250u32, 500, 1000, 5000] {
        let (n, edges) = articulate_benches::distance_like_graph(n);
        g.bench_with_input(BenchmarkId::new("ours", n), &edges, |b, e| {
            b.iter(|| hcs(n, e, &HcsParams::default()).expect("valid graph"))
        });
        // One thread, as the rustworkx peer runs (its Stoer–Wagner is sequential).
        g.bench_with_input(BenchmarkId::new("ours_seq", n), &edges, |b, e| {
            let seq = HcsParams {
                parallel: false,
                ..HcsParams::default()
            };
            b.iter(|| hcs(n, e, &seq).expect("valid graph"))
        });
        g.bench_with_input(BenchmarkId::new("ours_low_degree", n), &edges, |b, e| {
            b.iter(|| hcs(n, e, &params(true, false)).expect("valid graph"))
        });
        #[cfg(feature = "rustworkx")]
        if rustworkx_sizes.contains(&n) {
            g.bench_with_input(BenchmarkId::new("rustworkx", n), &edges, |b, e| {
                b.iter(|| articulate_benches::rustworkx_hcs::hcs_rustworkx(n, e, 4))
            });
        }
    }
    g.finish();

    let mut g = c.benchmark_group("min_cut");
    g.sample_size(10);
    g.sampling_mode(SamplingMode::Flat);
    for n in [250u32, 500, 1000, 5000] {
        let (n, edges) = articulate_benches::distance_like_graph(n);
        let w: Vec<(u32, u32, u32)> = edges.iter().map(|e| (e[0], e[1], 1)).collect();
        g.bench_with_input(BenchmarkId::new("fast", n), &w, |b, w| {
            b.iter(|| articulate_cluster::min_cut(n, w).expect("valid"))
        });
        if n <= 250 {
            g.bench_with_input(BenchmarkId::new("reference", n), &w, |b, w| {
                b.iter(|| articulate_cluster::stoer_wagner_reference(n, w).expect("valid"))
            });
        }
        #[cfg(feature = "rustworkx")]
        if n <= rustworkx_max() {
            let ours = articulate_cluster::min_cut(n, &w).expect("valid").weight;
            let (theirs, _) = articulate_benches::rustworkx_hcs::min_cut_rustworkx(n, &edges);
            assert_eq!(theirs, ours, "{n} features: min-cut weights differ");
            g.bench_with_input(BenchmarkId::new("rustworkx", n), &edges, |b, e| {
                b.iter(|| articulate_benches::rustworkx_hcs::min_cut_rustworkx(n, e))
            });
        }
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
