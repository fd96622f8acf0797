//! Joint-type decisions on real handle and marker trajectories: the articulation logs of Sturm,
//! Stachniss & Burgard (JAIR 2011; `../shared/data/external/sturm_articulation_logs`, not in the
//! repository).
//!
//! Each log is one opening or closing of a door, drawer, dishwasher, ... in a fixed sensor frame,
//! one sample per line, in metres: `x y z` (a handle's position), `x y z qx qy qz qw` (a marker's
//! full pose) or `x y z qx qy qz qw w h` (pose and marker size; the size is not used). The
//! motion is projected onto its plane — the first two principal axes of the positions, `e1`,
//! `e2`, with normal `n = e1 × e2` — and classified by the joint stage's own model selection
//! ([`articulate_joints::motion`]): a pose log as planar poses (position in the plane, yaw = the
//! rotation about `n` since the first sample, from the in-plane block of `R_t R_0ᵀ`), a position
//! log as the path of one point (the reduced test: no orientation). Pose logs are classified from
//! their positions alone as well, to show what the orientation adds.
//!
//! Ground truth is the joint type implied by the folder name (drawer, sliding → prismatic; door,
//! cabinet, dishwasher, microwave → revolute) or, in a folder that names none, by the file name
//! (`door.txt`, `drawer.txt`); `*-synth` folders are synthetic and other files are unlabelled.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use articulate_joints::motion::{classify_path, classify_poses, MotionFit, MotionParams};
use articulate_joints::Relation;

use crate::cli::CliError;

/// One log file as read.
#[derive(Clone, Debug, PartialEq)]
pub struct Log {
    /// The file's name as given (for messages).
    pub file: String,
    /// Columns per line: 3, 7 or 9.
    pub columns: usize,
    /// Positions `x y z` (metres).
    pub positions: Vec<[f64; 3]>,
    /// Unit quaternions `qx qy qz qw` (7 and 9 columns).
    pub orientations: Option<Vec<[f64; 4]>>,
}

/// Parse a log's text. Blank lines are skipped; a line with another number of columns than 3, 7
/// or 9 (or than the file's first line), a value that is not a finite number, or a zero
/// quaternion is an error naming `file` and the line (1-based).
pub fn parse_log(text: &str, file: &str) -> Result<Log, CliError> {
    let bad = |line: usize, what: String| CliError::Input(format!("{file}:{line}: {what}"));
    let mut columns = 0usize;
    let mut positions = Vec::new();
    let mut orientations = Vec::new();
    for (i, line) in text.lines().enumerate() {
        let fields: Vec<&str> = line.split_whitespace().collect();
        if fields.is_empty() {
            continue;
        }
        if columns == 0 {
            if ![3, 7, 9].contains(&fields.len()) {
                return Err(bad(
                    i + 1,
                    format!(
                        "{} columns: expected 3 (x y z), 7 (x y z qx qy qz qw) or 9 (pose, width, height)",
                        fields.len()
                    ),
                ));
            }
            columns = fields.len();
        } else if fields.len() != columns {
            return Err(bad(
                i + 1,
                format!(
                    "{} columns, the file's first line has {columns}",
                    fields.len()
                ),
            ));
        }
        let mut v = [0.0f64; 9];
        for (k, f) in fields.iter().enumerate() {
            let x: f64 = f
                .parse()
                .map_err(|_| bad(i + 1, format!("column {}: '{f}' is not a number", k + 1)))?;
            if !x.is_finite() {
                return Err(bad(
                    i + 1,
                    format!("column {}: '{f}' is not a finite number", k + 1),
                ));
            }
            v[k] = x;
        }
        positions.push([v[0], v[1], v[2]]);
        if columns >= 7 {
            let q = [v[3], v[4], v[5], v[6]];
            let norm = q.iter().map(|c| c * c).sum::<f64>().sqrt();
            if norm < 1e-9 {
                return Err(bad(i + 1, "the quaternion is zero".into()));
            }
            orientations.push(q.map(|c| c / norm));
        }
    }
    if positions.is_empty() {
        return Err(CliError::Input(format!("{file}: no samples")));
    }
    Ok(Log {
        file: file.to_string(),
        columns,
        positions,
        orientations: (columns >= 7).then_some(orientations),
    })
}

/// Read and parse a log file.
pub fn read_log(path: &Path) -> Result<Log, CliError> {
    let file = path.display().to_string();
    let text = std::fs::read_to_string(path).map_err(|e| CliError::io(&file, e))?;
    parse_log(&text, &file)
}

/// A log projected onto its plane of motion.
#[derive(Clone, Debug, PartialEq)]
pub struct Planar {
    /// Positions in the plane: coordinates along `e1`, `e2` about the centroid (metres).
    pub positions: Vec<[f64; 2]>,
    /// Rotation about the normal since the first sample (radians), for pose logs.
    pub yaw: Option<Vec<f64>>,
    /// Plane basis `e1`, `e2` and normal `n = e1 × e2` (sensor frame).
    pub basis: [[f64; 3]; 3],
    /// RMS spread of the positions along `e1`, `e2`, `n` (metres); the last is what the
    /// projection drops.
    pub spread: [f64; 3],
}

/// Project onto the plane of the first two principal axes of the positions.
pub fn project(log: &Log) -> Planar {
    let n = log.positions.len() as f64;
    let mut m = [0.0f64; 3];
    for p in &log.positions {
        for k in 0..3 {
            m[k] += p[k] / n;
        }
    }
    let mut c = [[0.0f64; 3]; 3];
    for p in &log.positions {
        let d = [p[0] - m[0], p[1] - m[1], p[2] - m[2]];
        for i in 0..3 {
            for j in 0..3 {
                c[i][j] += d[i] * d[j] / n;
            }
        }
    }
    let (vals, vecs) = sym_eigen3(c);
    let e1 = vecs[0];
    let e2 = vecs[1];
    let normal = cross3(e1, e2);
    let dot3 = |a: [f64; 3], b: [f64; 3]| a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
    let positions = log
        .positions
        .iter()
        .map(|p| {
            let d = [p[0] - m[0], p[1] - m[1], p[2] - m[2]];
            [dot3(d, e1), dot3(d, e2)]
        })
        .collect();
    let yaw = log.orientations.as_ref().map(|qs| {
        let r0 = quat_matrix(qs[0]);
        qs.iter()
            .map(|&q| {
                // Q = R_t R_0ᵀ; its in-plane block's rotation angle (exact for a rotation about n).
                let r = quat_matrix(q);
                let apply = |v: [f64; 3]| {
                    // R_0ᵀ v, then R_t.
                    let w = [
                        r0[0][0] * v[0] + r0[1][0] * v[1] + r0[2][0] * v[2],
                        r0[0][1] * v[0] + r0[1][1] * v[1] + r0[2][1] * v[2],
                        r0[0][2] * v[0] + r0[1][2] * v[1] + r0[2][2] * v[2],
                    ];
                    [
                        r[0][0] * w[0] + r[0][1] * w[1] + r[0][2] * w[2],
                        r[1][0] * w[0] + r[1][1] * w[1] + r[1][2] * w[2],
                        r[2][0] * w[0] + r[2][1] * w[1] + r[2][2] * w[2],
                    ]
                };
                let q1 = apply(e1);
                let q2 = apply(e2);
                (dot3(q1, e2) - dot3(q2, e1)).atan2(dot3(q1, e1) + dot3(q2, e2))
            })
            .collect()
    });
    Planar {
        positions,
        yaw,
        basis: [e1, e2, normal],
        spread: vals.map(|v| v.max(0.0).sqrt()),
    }
}

fn cross3(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

/// Rotation matrix (row-major) of a unit quaternion `[x, y, z, w]`.
fn quat_matrix(q: [f64; 4]) -> [[f64; 3]; 3] {
    let [x, y, z, w] = q;
    [
        [
            1.0 - 2.0 * (y * y + z * z),
            2.0 * (x * y - z * w),
            2.0 * (x * z + y * w),
        ],
        [
            2.0 * (x * y + z * w),
            1.0 - 2.0 * (x * x + z * z),
            2.0 * (y * z - x * w),
        ],
        [
            2.0 * (x * z - y * w),
            2.0 * (y * z + x * w),
            1.0 - 2.0 * (x * x + y * y),
        ],
    ]
}

/// Eigenvalues (descending) and unit eigenvectors of a symmetric 3×3 matrix (cyclic Jacobi).
fn sym_eigen3(mut a: [[f64; 3]; 3]) -> ([f64; 3], [[f64; 3]; 3]) {
    let mut v = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
    for _ in 0..50 {
        let off = a[0][1].abs() + a[0][2].abs() + a[1][2].abs();
        if off <= 1e-300 {
            break;
        }
        for (p, q) in [(0, 1), (0, 2), (1, 2)] {
            if a[p][q].abs() <= 1e-300 {
                continue;
            }
            let theta = (a[q][q] - a[p][p]) / (2.0 * a[p][q]);
            let t = theta.signum() / (theta.abs() + (theta * theta + 1.0).sqrt());
            let t = if theta == 0.0 { 1.0 } else { t };
            let c = 1.0 / (t * t + 1.0).sqrt();
            let s = t * c;
            // A ← Jᵀ A J with J the rotation in the (p, q) plane.
            for row in a.iter_mut() {
                let (akp, akq) = (row[p], row[q]);
                row[p] = c * akp - s * akq;
                row[q] = s * akp + c * akq;
            }
            let (rp, rq) = (a[p], a[q]);
            for k in 0..3 {
                a[p][k] = c * rp[k] - s * rq[k];
                a[q][k] = s * rp[k] + c * rq[k];
            }
            for row in v.iter_mut() {
                let (vp, vq) = (row[p], row[q]);
                row[p] = c * vp - s * vq;
                row[q] = s * vp + c * vq;
            }
        }
    }
    let mut idx = [0usize, 1, 2];
    idx.sort_by(|&i, &j| a[j][j].total_cmp(&a[i][i]));
    let vals = idx.map(|i| a[i][i]);
    let vecs = idx.map(|i| [v[0][i], v[1][i], v[2][i]]);
    (vals, vecs)
}

/// The joint type a log is labelled with.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Label {
    /// Drawers and sliding cabinets.
    Prismatic,
    /// Doors, cabinets, dishwashers, microwaves.
    Revolute,
    /// The `*-synth` sets (synthetic, no joint type given).
    Synthetic,
    /// No label.
    Unlabelled,
}

impl Label {
    /// Lowercase name.
    pub fn name(self) -> &'static str {
        match self {
            Label::Prismatic => "prismatic",
            Label::Revolute => "revolute",
            Label::Synthetic => "synthetic",
            Label::Unlabelled => "unlabelled",
        }
    }
    /// The relation a correct decision gives, if the label names a joint.
    pub fn relation(self) -> Option<Relation> {
        match self {
            Label::Prismatic => Some(Relation::Prismatic),
            Label::Revolute => Some(Relation::Revolute),
            _ => None,
        }
    }
}

fn label_of_name(name: &str) -> Option<Label> {
    let n = name.to_ascii_lowercase();
    if n.contains("synth") {
        Some(Label::Synthetic)
    } else if n.contains("drawer") || n.contains("sliding") {
        Some(Label::Prismatic)
    } else if ["door", "cabinet", "dishwasher", "microwave"]
        .iter()
        .any(|k| n.contains(k))
    {
        Some(Label::Revolute)
    } else {
        None
    }
}

/// The label of a log and the set it belongs to (its folder relative to `root`, shortened; with
/// the file name when the label comes from the file name).
pub fn label_of(root: &Path, path: &Path) -> (Label, String) {
    let dir = path.parent().unwrap_or(Path::new(""));
    let rel = dir.strip_prefix(root).unwrap_or(dir).to_string_lossy();
    let rel = rel
        .trim_start_matches("articulation_tutorials/demo_fitting/data/")
        .trim_start_matches("articulation_tutorials/demo_fitting/data")
        .to_string();
    let folder = dir
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    if let Some(l) = label_of_name(&folder) {
        return (l, rel);
    }
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    match label_of_name(&name) {
        Some(l) => (l, format!("{rel}/{name}")),
        None => (Label::Unlabelled, rel),
    }
}

/// Every log under `root` (recursively, sorted): files named `*.log` or `*.txt` other than
/// `LICENSE*`. The kitchen set's `.log.zero`, `.downsampled` and `.half` files are preprocessed
/// copies of the `.log` recordings and are not included.
pub fn logs(root: &Path) -> Result<Vec<PathBuf>, CliError> {
    let mut out = Vec::new();
    let mut stack = vec![root.to_path_buf()];
    while let Some(dir) = stack.pop() {
        let name = dir.display().to_string();
        for e in std::fs::read_dir(&dir).map_err(|e| CliError::io(&name, e))? {
            let p = e.map_err(|e| CliError::io(&name, e))?.path();
            if p.is_dir() {
                stack.push(p);
            } else if let Some(n) = p.file_name().map(|n| n.to_string_lossy().into_owned()) {
                if (n.ends_with(".log") || n.ends_with(".txt")) && !n.starts_with("LICENSE") {
                    out.push(p);
                }
            }
        }
    }
    out.sort();
    Ok(out)
}

/// The decision on one log.
#[derive(Clone, Debug, serde::Serialize)]
pub struct LogResult {
    /// The set (see [`label_of`]).
    pub set: String,
    /// File path.
    pub file: String,
    /// Label.
    pub label: Label,
    /// Columns per line.
    pub columns: usize,
    /// The RMS spread the projection dropped (metres).
    pub off_plane: f64,
    /// The decision of the full test: poses for pose logs, the point path otherwise.
    pub fit: MotionFit,
    /// Pose logs: the decision from the positions alone.
    pub path_fit: Option<MotionFit>,
    /// An earlier log with byte-identical content, if any.
    pub copy_of: Option<String>,
}

/// How the noise σ of a log is set.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum NoiseRule {
    /// The joint stage's own rule for a motion given directly: the residual per degree of freedom
    /// of the best-fitting joint model ([`articulate_joints::motion`]). The default.
    BestFit,
    /// For comparison: the sample-to-sample jitter of the positions ([`jitter`]), given to the
    /// classifier as a fixed σ.
    Jitter,
}

/// RMS second difference of the planar positions over √6, per coordinate: the noise of a white
/// sequence, which a smooth motion barely changes (metres).
pub fn jitter(positions: &[[f64; 2]]) -> f64 {
    let mut s = 0.0;
    for w in positions.windows(3) {
        s += (0..2)
            .map(|k| (w[2][k] - 2.0 * w[1][k] + w[0][k]).powi(2))
            .sum::<f64>();
    }
    (s / (12.0 * positions.len().saturating_sub(2).max(1) as f64)).sqrt()
}

/// Read, project and classify one log.
pub fn evaluate(
    root: &Path,
    path: &Path,
    params: &MotionParams,
    rule: NoiseRule,
) -> Result<LogResult, CliError> {
    let log = read_log(path)?;
    let (label, set) = label_of(root, path);
    let planar = project(&log);
    let mut params = params.clone();
    if rule == NoiseRule::Jitter {
        params.noise = Some(jitter(&planar.positions).max(1e-12));
    }
    let params = &params;
    let err = |e: articulate_joints::JointsError| CliError::Input(format!("{}: {e}", log.file));
    let path_fit = classify_path(&planar.positions, params).map_err(err)?;
    let (fit, path_fit) = match &planar.yaw {
        Some(yaw) => {
            let poses: Vec<[f64; 3]> = planar
                .positions
                .iter()
                .zip(yaw)
                .map(|(p, &a)| [p[0], p[1], a])
                .collect();
            (classify_poses(&poses, params).map_err(err)?, Some(path_fit))
        }
        None => (path_fit, None),
    };
    Ok(LogResult {
        set,
        file: log.file.clone(),
        label,
        columns: log.columns,
        off_plane: planar.spread[2],
        fit,
        path_fit,
        copy_of: None,
    })
}

/// Classify every log under `root` ([`logs`]); byte-identical copies are marked.
pub fn evaluate_all(
    root: &Path,
    params: &MotionParams,
    rule: NoiseRule,
) -> Result<Vec<LogResult>, CliError> {
    let mut seen: BTreeMap<Vec<u8>, String> = BTreeMap::new();
    let mut out = Vec::new();
    for p in logs(root)? {
        let mut r = evaluate(root, &p, params, rule)?;
        let bytes = std::fs::read(&p).map_err(|e| CliError::io(&r.file, e))?;
        match seen.get(&bytes) {
            Some(first) => r.copy_of = Some(first.clone()),
            None => {
                seen.insert(bytes, r.file.clone());
            }
        }
        out.push(r);
    }
    Ok(out)
}

/// One row of the summary: a set of logs with one label.
#[derive(Clone, Debug, serde::Serialize)]
pub struct SetSummary {
    /// The set.
    pub set: String,
    /// Its label.
    pub label: Label,
    /// Files.
    pub files: usize,
    /// Files that are byte-identical copies of files of an earlier set.
    pub copies: usize,
    /// Median samples per file.
    pub samples: u32,
    /// "poses", "path" or "mixed".
    pub test: &'static str,
    /// Decided prismatic.
    pub prismatic: usize,
    /// Decided revolute.
    pub revolute: usize,
    /// Decided rigid (no motion).
    pub rigid: usize,
    /// Decided anything else.
    pub other: usize,
    /// Decisions equal to the label (labelled sets).
    pub correct: Option<usize>,
    /// Median fitted radius of the logs decided revolute (metres).
    pub median_radius: Option<f64>,
    /// Pose logs: positions-only decisions equal to the pose decision.
    pub path_agrees: Option<usize>,
}

fn median(mut v: Vec<f64>) -> Option<f64> {
    if v.is_empty() {
        return None;
    }
    v.sort_by(f64::total_cmp);
    let n = v.len();
    Some(if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    })
}

/// Group results by set (in order of appearance).
pub fn summarize(results: &[LogResult]) -> Vec<SetSummary> {
    let mut order: Vec<(String, Label)> = Vec::new();
    for r in results {
        let key = (r.set.clone(), r.label);
        if !order.contains(&key) {
            order.push(key);
        }
    }
    order
        .into_iter()
        .map(|(set, label)| {
            let rs: Vec<&LogResult> = results
                .iter()
                .filter(|r| r.set == set && r.label == label)
                .collect();
            let count = |rel: Relation| rs.iter().filter(|r| r.fit.relation == rel).count();
            let poses = rs.iter().filter(|r| r.path_fit.is_some()).count();
            let samples =
                median(rs.iter().map(|r| r.fit.samples as f64).collect()).unwrap_or(0.0) as u32;
            SetSummary {
                files: rs.len(),
                copies: rs.iter().filter(|r| r.copy_of.is_some()).count(),
                samples,
                test: if poses == rs.len() {
                    "poses"
                } else if poses == 0 {
                    "path"
                } else {
                    "mixed"
                },
                prismatic: count(Relation::Prismatic),
                revolute: count(Relation::Revolute),
                rigid: count(Relation::Rigid),
                other: rs.len()
                    - count(Relation::Prismatic)
                    - count(Relation::Revolute)
                    - count(Relation::Rigid),
                correct: label.relation().map(count),
                median_radius: median(
                    rs.iter()
                        .filter(|r| r.fit.relation == Relation::Revolute)
                        .map(|r| r.fit.revolute.radius)
                        .collect(),
                ),
                path_agrees: (poses > 0).then(|| {
                    rs.iter()
                        .filter(|r| {
                            r.path_fit
                                .as_ref()
                                .is_some_and(|p| p.relation == r.fit.relation)
                        })
                        .count()
                }),
                set,
                label,
            }
        })
        .collect()
}

/// A markdown table of the summary, with totals over the real labelled logs (copies counted
/// once).
pub fn table(rows: &[SetSummary], results: &[LogResult]) -> String {
    let mut s = String::from(
        "| set | label | files | samples (median) | test | prismatic | revolute | rigid | other | agrees with label | median radius, revolute (m) | positions-only gives the same |\n|---|---|---|---|---|---|---|---|---|---|---|---|\n",
    );
    for r in rows {
        let files = if r.copies == r.files && r.files > 0 {
            format!("{} (copies)", r.files)
        } else if r.copies > 0 {
            format!("{} ({} copies)", r.files, r.copies)
        } else {
            r.files.to_string()
        };
        s.push_str(&format!(
            "| {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} |\n",
            r.set,
            r.label.name(),
            files,
            r.samples,
            r.test,
            r.prismatic,
            r.revolute,
            r.rigid,
            r.other,
            r.correct.map_or("–".into(), |c| format!(
                "{c}/{} ({:.0}%)",
                r.files,
                100.0 * c as f64 / r.files.max(1) as f64
            )),
            r.median_radius.map_or("–".into(), |m| format!("{m:.3}")),
            r.path_agrees
                .map_or("–".into(), |a| format!("{a}/{}", r.files)),
        ));
    }
    for (what, label) in [
        ("prismatic", Some(Label::Prismatic)),
        ("revolute", Some(Label::Revolute)),
        ("all labelled", None),
    ] {
        let rs: Vec<&LogResult> = results
            .iter()
            .filter(|r| r.copy_of.is_none() && r.label.relation().is_some())
            .filter(|r| !matches!(label, Some(l) if r.label != l))
            .collect();
        let ok = rs
            .iter()
            .filter(|r| r.label.relation() == Some(r.fit.relation))
            .count();
        s.push_str(&format!(
            "| **{what}, real, distinct files** | | {} | | | | | | | {ok}/{} ({:.0}%) | | |\n",
            rs.len(),
            rs.len(),
            100.0 * ok as f64 / rs.len().max(1) as f64
        ));
    }
    s
}
