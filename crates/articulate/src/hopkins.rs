//! Rigid-body segmentation on the Hopkins 155 benchmark's articulated sequences (Tron & Vidal,
//! CVPR 2007): complete 2-D trajectories with a ground-truth group per point.
//!
//! Each sequence's `<seq>_tracks.csv` (`point,frame,x_px,y_px,label`) goes through the distance
//! graph and the clustering exactly as tracks from `articulate-track` would, with the default
//! parameters. The score is the benchmark's misclassification rate: every cluster takes the label
//! most of its points have, and a point is misclassified when its cluster's label is not its own
//! or it is in no cluster (noise). These are perspective views of 3-D motion, so 2-D distances on
//! one rigid group are only roughly constant: harder than the planar scenes the pipeline is for.

use std::collections::BTreeMap;
use std::path::Path;

use articulate_cluster::{BodySet, HcsParams};
use articulate_graph::GraphParams;
use articulate_traj::{FrameRecord, TrackHeader, TrackPoint, TrackSet, TrackSetBuilder};

use crate::cli::CliError;

/// One sequence's tracks and labels.
pub struct Sequence {
    /// Sequence name (the folder's).
    pub name: String,
    /// Complete tracks, ids `0..points`.
    pub tracks: TrackSet,
    /// Ground-truth group of each point.
    pub labels: Vec<u32>,
}

/// Read `<dir>/<name>_tracks.csv`; the image size is taken as the bounding box of the points
/// rounded up (the CSV does not hold it).
pub fn read_sequence(dir: &Path) -> Result<Sequence, CliError> {
    let name = dir
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let path = dir.join(format!("{name}_tracks.csv"));
    let file = path.display().to_string();
    let text = std::fs::read_to_string(&path).map_err(|e| CliError::io(&file, e))?;
    let bad = |line: usize, what: &str| CliError::Input(format!("{file}:{line}: {what}"));
    // point -> frame -> (x, y); point -> label
    let mut points: BTreeMap<u32, BTreeMap<u32, [f32; 2]>> = BTreeMap::new();
    let mut labels: BTreeMap<u32, u32> = BTreeMap::new();
    let (mut max_x, mut max_y) = (1.0f32, 1.0f32);
    for (i, line) in text.lines().enumerate().skip(1) {
        if line.trim().is_empty() {
            continue;
        }
        let f: Vec<&str> = line.split(',').collect();
        if f.len() != 5 {
            return Err(bad(i + 1, "expected point,frame,x_px,y_px,label"));
        }
        let p: u32 = f[0].trim().parse().map_err(|_| bad(i + 1, "bad point"))?;
        let k: u32 = f[1].trim().parse().map_err(|_| bad(i + 1, "bad frame"))?;
        let x: f32 = f[2].trim().parse().map_err(|_| bad(i + 1, "bad x"))?;
        let y: f32 = f[3].trim().parse().map_err(|_| bad(i + 1, "bad y"))?;
        let l: u32 = f[4].trim().parse().map_err(|_| bad(i + 1, "bad label"))?;
        if !(x.is_finite() && y.is_finite()) {
            return Err(bad(i + 1, "non-finite coordinate"));
        }
        max_x = max_x.max(x);
        max_y = max_y.max(y);
        points.entry(p).or_default().insert(k, [x, y]);
        labels.insert(p, l);
    }
    let frames = points.values().map(|t| t.len()).max().unwrap_or(0) as u32;
    let header = TrackHeader::new(max_x.ceil() as u32 + 1, max_y.ceil() as u32 + 1, &file);
    let mut b = TrackSetBuilder::new(header);
    let ids: Vec<u32> = points.keys().copied().collect();
    for k in 0..frames {
        let mut rec = FrameRecord {
            frame: k,
            points: Vec::new(),
        };
        for (dense, id) in ids.iter().enumerate() {
            let Some(p) = points[id].get(&k) else {
                return Err(CliError::Input(format!(
                    "{file}: point {id} has no position in frame {k} (Hopkins tracks are complete)"
                )));
            };
            rec.points
                .push(TrackPoint::tracked(dense as u32, p[0], p[1]));
        }
        b.push(&rec)
            .map_err(|e| CliError::Input(format!("{file}: {e}")))?;
    }
    let tracks = b
        .finish()
        .map_err(|e| CliError::Input(format!("{file}: {e}")))?;
    Ok(Sequence {
        name,
        tracks,
        labels: ids.iter().map(|id| labels[id]).collect(),
    })
}

/// The score of one sequence.
#[derive(Clone, Debug, serde::Serialize)]
pub struct HopkinsScore {
    /// Sequence name.
    pub name: String,
    /// Points.
    pub points: usize,
    /// Ground-truth groups.
    pub groups: usize,
    /// Clusters found.
    pub clusters: usize,
    /// Points in no cluster.
    pub noise: usize,
    /// Misclassified points (noise included) over all points.
    pub misclassification: f64,
    /// Misclassified points among the clustered ones only.
    pub misclassification_clustered: f64,
    /// The graph's tolerance, pixels.
    pub tolerance_px: f32,
}

/// Score a clustering of the sequence (vertices are the sequence's dense point ids).
pub fn score(seq: &Sequence, bodies: &BodySet) -> HopkinsScore {
    let g = &bodies.graph;
    let label_of = |v: u32| seq.labels[g.features[v as usize].id as usize];
    let mut wrong = 0usize;
    let mut clustered = 0usize;
    for b in &bodies.bodies {
        let mut count: BTreeMap<u32, usize> = BTreeMap::new();
        for &v in &b.vertices {
            *count.entry(label_of(v)).or_insert(0) += 1;
        }
        let majority = count.values().copied().max().unwrap_or(0);
        wrong += b.vertices.len() - majority;
        clustered += b.vertices.len();
    }
    let points = seq.labels.len();
    let noise = points - clustered;
    let groups = seq
        .labels
        .iter()
        .collect::<std::collections::BTreeSet<_>>()
        .len();
    HopkinsScore {
        name: seq.name.clone(),
        points,
        groups,
        clusters: bodies.bodies.len(),
        noise,
        misclassification: (wrong + noise) as f64 / points.max(1) as f64,
        misclassification_clustered: wrong as f64 / clustered.max(1) as f64,
        tolerance_px: g.tolerance.tolerance_px,
    }
}

/// Graph and clusters of one sequence with the given parameters, and its score.
pub fn evaluate(
    seq: &Sequence,
    graph: &GraphParams,
    hcs: &HcsParams,
) -> Result<HopkinsScore, CliError> {
    let g = articulate_graph::build_graph(&seq.tracks, graph)
        .map_err(|e| CliError::Input(format!("{}: graph: {e}", seq.name)))?;
    let bodies = articulate_cluster::cluster_graph(g, hcs)
        .map_err(|e| CliError::Input(format!("{}: cluster: {e}", seq.name)))?;
    Ok(score(seq, &bodies))
}

/// Every sequence folder under `root` (sorted by name) that holds a tracks CSV.
pub fn sequences(root: &Path) -> Result<Vec<std::path::PathBuf>, CliError> {
    let file = root.display().to_string();
    let mut out: Vec<std::path::PathBuf> = std::fs::read_dir(root)
        .map_err(|e| CliError::io(&file, e))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| {
            p.is_dir()
                && p.file_name().is_some_and(|n| {
                    p.join(format!("{}_tracks.csv", n.to_string_lossy()))
                        .is_file()
                })
        })
        .collect();
    out.sort();
    Ok(out)
}

/// A markdown table of scores, with the mean misclassification.
pub fn table(scores: &[HopkinsScore]) -> String {
    let mut s = String::from(
        "| sequence | points | groups | clusters | noise | misclassified (noise counted) | misclassified among clustered | tolerance (px) |\n|---|---|---|---|---|---|---|---|\n",
    );
    for r in scores {
        s.push_str(&format!(
            "| {} | {} | {} | {} | {} | {:.1}% | {:.1}% | {:.2} |\n",
            r.name,
            r.points,
            r.groups,
            r.clusters,
            r.noise,
            100.0 * r.misclassification,
            100.0 * r.misclassification_clustered,
            r.tolerance_px
        ));
    }
    if !scores.is_empty() {
        let n = scores.len() as f64;
        s.push_str(&format!(
            "| mean | | | | | {:.1}% | {:.1}% | |\n",
            100.0 * scores.iter().map(|r| r.misclassification).sum::<f64>() / n,
            100.0
                * scores
                    .iter()
                    .map(|r| r.misclassification_clustered)
                    .sum::<f64>()
                / n
        ));
    }
    s
}
