//! HCS timing on distance-graph-shaped planted partitions (a measurement, not a test: speed belongs
//! in benchmarks). Run with `cargo run --release -p articulate-cluster --example timing`.

use std::time::{Duration, Instant};

use articulate_cluster::testing::planted_partition;
use articulate_cluster::{hcs, HcsParams};

fn best_of(reps: usize, mut f: impl FnMut()) -> Duration {
    (0..reps)
        .map(|_| {
            let t = Instant::now();
            f();
            t.elapsed()
        })
        .min()
        .unwrap_or_default()
}

fn main() {
    eprintln!("features bodies noise   edges  cuts  parallel  sequential  low-degree (cuts)");
    for n in [250u32, 500, 1000, 5000] {
        for (k, noise) in [(2u32, 0.1), (3, 0.15), (5, 0.2)] {
            let p = planted_partition(n, k, 0.5, noise, 42 + n as u64 + k as u64);
            let par = HcsParams::default();
            let seq = HcsParams {
                parallel: false,
                ..HcsParams::default()
            };
            let c = hcs(p.n, &p.edges, &par).unwrap();
            assert_eq!(c.clusters, p.bodies, "n {n} k {k}");
            let reps = if n >= 5000 { 3 } else { 15 };
            let tp = best_of(reps, || {
                hcs(p.n, &p.edges, &par).unwrap();
            });
            let ts = best_of(reps, || {
                hcs(p.n, &p.edges, &seq).unwrap();
            });
            let low = HcsParams {
                low_degree_removal: true,
                ..HcsParams::default()
            };
            let cl = hcs(p.n, &p.edges, &low).unwrap();
            assert_eq!(cl.clusters, p.bodies, "low-degree, n {n} k {k}");
            let tl = best_of(reps, || {
                hcs(p.n, &p.edges, &low).unwrap();
            });
            eprintln!(
                "{n:8} {k:6} {noise:5.2} {:7} {:5} {:9.2?} {:11.2?} {:11.2?} ({})",
                p.edges.len(),
                c.min_cut_calls,
                tp,
                ts,
                tl,
                cl.min_cut_calls
            );
        }
    }
}
