//! Shared inputs of the criterion benchmarks: distance-graph-shaped graphs and simulated frames,
//! generated deterministically so every run measures the same work.
//!
//! Run with `cargo bench -p articulate-benches` (or `just bench`); `--features peers` adds the
//! peers (for clustering: textbook HCS over rustworkx-core, the `rustworkx_hcs` module).

#[cfg(feature = "rustworkx")]
pub mod rustworkx_hcs;

/// A graph shaped like a distance graph: `k` dense rigid bodies, about 0.5 cross edges per vertex,
/// `noise` fraction of noisy vertices; the same for a given `n`.
pub fn distance_like_graph(n: u32) -> (u32, Vec<[u32; 2]>) {
    let p = distance_like_partition(n);
    (p.n, p.edges)
}

/// The graph of [`distance_like_graph`] with its planted bodies and noise (3 bodies, 0.5 cross
/// edges per vertex, 15 % noise vertices with 1 to 4 random edges each).
pub fn distance_like_partition(n: u32) -> articulate_cluster::testing::Planted {
    articulate_cluster::testing::planted_partition(n, 3, 0.5, 0.15, 0xA57 + n as u64)
}

/// Vertices two clusterings place differently: each cluster of `b` is matched to the cluster of
/// `a` holding more than half of it (if any), and a vertex counts when its cluster in `b` is not
/// matched to its cluster in `a` (noise counts as one more cluster, matched to noise).
pub fn differing_vertices(n: u32, a: &[Vec<u32>], b: &[Vec<u32>]) -> usize {
    const NOISE: u32 = u32::MAX;
    let label = |cs: &[Vec<u32>]| {
        let mut l = vec![NOISE; n as usize];
        for (i, c) in cs.iter().enumerate() {
            for &v in c {
                l[v as usize] = i as u32;
            }
        }
        l
    };
    let (la, lb) = (label(a), label(b));
    let partner: Vec<u32> = b
        .iter()
        .map(|c| {
            let mut count = std::collections::HashMap::<u32, usize>::new();
            for &v in c {
                *count.entry(la[v as usize]).or_default() += 1;
            }
            count
                .into_iter()
                .filter(|&(l, k)| l != NOISE && 2 * k > c.len())
                .map(|(l, _)| l)
                .next()
                .unwrap_or(NOISE - 1)
        })
        .collect();
    (0..n as usize)
        .filter(|&v| {
            let want = match lb[v] {
                NOISE => NOISE,
                c => partner[c as usize],
            };
            la[v] != want
        })
        .count()
}

/// Grey frames of a simulated scissors push (fixed seed).
pub fn scissors_frames(frames: usize) -> Vec<articulate_track::GrayImage> {
    let mut spec = articulate_sim::SceneSpec::paper("scissors").expect("scissors exists");
    spec.frames = frames;
    let rec = articulate_sim::simulate(&spec, 11).expect("simulation runs");
    rec.frames
        .iter()
        .map(articulate_track::GrayImage::from_rgb8)
        .collect()
}
