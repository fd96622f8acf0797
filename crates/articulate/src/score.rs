//! Scoring a learned model against the simulator's ground truth.
//!
//! The model is read through its JSON contract (the fields other programs rely on), so the score
//! checks what users get. A body is labelled with the true rigid part (a link, or the table) whose
//! motion carries the majority of its features along their tracks: a feature is consistent with a
//! part when the part's true motion takes its frame-0 position to within
//! [`CONSISTENT_PX`] of where it was tracked, in every frame. (Labelling by what lies under a
//! feature in frame 0 would call a feature on a link's outline "table" although it moves with the
//! link.) The structure is correct when every true link has exactly one body, the table has exactly
//! one body, no body is unlabelled, and the joints are exactly the true joints: same pair of
//! links, same kind, nothing extra.

use std::collections::BTreeMap;

use articulate_sim::{GroundTruth, JointKind};
use serde::Serialize;

/// Fraction of a body's features that must agree for the body to take their label.
pub const LABEL_MAJORITY: f64 = 0.6;
/// Largest distance between a feature's track and a part's true motion of its frame-0 position
/// for the feature to count as moving with that part (pixels).
pub const CONSISTENT_PX: f64 = 3.0;

/// The true parts a feature's track is consistent with.
fn consistent_parts(truth: &GroundTruth, track: &[[f32; 2]]) -> Vec<BodyLabel> {
    let p0 = [track[0][0] as f64, track[0][1] as f64];
    let frames: Vec<usize> = (0..track.len())
        .step_by(3)
        .chain(std::iter::once(track.len() - 1))
        .collect();
    let close = |k: usize, q: Option<[f64; 2]>| {
        q.is_some_and(|q| {
            ((q[0] - track[k][0] as f64).powi(2) + (q[1] - track[k][1] as f64).powi(2)).sqrt()
                <= CONSISTENT_PX
        })
    };
    let mut out = Vec::new();
    if frames.iter().all(|&k| {
        let (b0, bk) = (truth.background.first(), truth.background.get(k));
        close(k, b0.zip(bk).map(|(a, b)| b.apply(a.inverse().apply(p0))))
    }) {
        out.push(BodyLabel::Table);
    }
    for l in &truth.links {
        if frames
            .iter()
            .all(|&k| close(k, truth.link_point(l.id, 0, p0, k)))
        {
            out.push(BodyLabel::Link(l.id));
        }
    }
    out
}

/// What a body was matched to.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Serialize)]
pub enum BodyLabel {
    /// A true link (global id).
    Link(usize),
    /// The table.
    Table,
    /// No part carries a majority of its features (they mix parts, or follow none, e.g. the
    /// manipulator).
    Mixed,
}

/// The score of one trial.
#[derive(Clone, Debug, Serialize)]
pub struct TrialScore {
    /// Structure (bodies and joints, nothing extra) is right.
    pub structure_correct: bool,
    /// Why not, when not.
    pub problems: Vec<String>,
    /// Per true revolute joint found: distance from the true pivot, frame-0 pixels.
    pub revolute_errors_px: Vec<f64>,
    /// Per true prismatic joint found: angle between true and found axis, degrees.
    pub prismatic_axis_errors_deg: Vec<f64>,
    /// Label of each model body.
    pub body_labels: Vec<BodyLabel>,
    /// Features per model body.
    pub body_features: Vec<usize>,
    /// Every joint the model reports, in model order: its confidence and whether it is right.
    pub joints: Vec<JointVerdict>,
}

/// One reported joint against the truth (for the reliability of the confidence).
#[derive(Clone, Debug, Serialize)]
pub struct JointVerdict {
    /// `"revolute"` or `"prismatic"`.
    pub kind: String,
    /// The confidence the model gives it.
    pub confidence: f64,
    /// It is a true joint of that type between the two true links its bodies are (the first
    /// model joint matched to a true joint; a second one to the same joint is wrong).
    pub correct: bool,
    /// What the model holds about it, for studying which joints are wrong.
    pub evidence: JointEvidence,
}

/// The model's figures about one joint (from its JSON: the joint, its pair's relation, its
/// bodies, the noise).
#[derive(Clone, Debug, Default, Serialize)]
pub struct JointEvidence {
    /// Largest relative displacement of the pair between two frames, px.
    pub relative_motion_px: f64,
    /// The tracking noise σ the joint stage measured, px.
    pub noise_px: f64,
    /// RMS residual of the joint's fit, px.
    pub residual_px: f64,
    /// Observed range of the joint value (radians or px).
    pub range: f64,
    /// BIC margin of the decision to the runner-up.
    pub bic_margin: f64,
    /// Features of the smaller and the larger body.
    pub body_features: [u32; 2],
}

fn f64s(v: &serde_json::Value) -> Option<[f64; 2]> {
    Some([v.get(0)?.as_f64()?, v.get(1)?.as_f64()?])
}

/// Score a model (as its JSON value) against the truth; `tracks[b]` holds the trajectories of
/// model body `b`'s features (every frame).
pub fn score_model(
    model: &serde_json::Value,
    tracks: &[Vec<Vec<[f32; 2]>>],
    truth: &GroundTruth,
) -> TrialScore {
    let mut problems = Vec::new();
    let empty = Vec::new();
    let bodies = model["bodies"].as_array().unwrap_or(&empty);
    let mut labels = Vec::new();
    let mut body_features = Vec::new();
    for (b, body) in bodies.iter().enumerate() {
        let n = body["points"].as_array().map_or(0, |p| p.len());
        let mut count: BTreeMap<BodyLabel, usize> = BTreeMap::new();
        for t in tracks.get(b).map(|v| v.as_slice()).unwrap_or(&[]) {
            for l in consistent_parts(truth, t) {
                *count.entry(l).or_insert(0) += 1;
            }
        }
        let best = count
            .iter()
            .max_by_key(|(l, n)| (**n, std::cmp::Reverse(**l)))
            .map(|(l, n)| (*l, *n));
        let label = match best {
            Some((l, k)) if k as f64 >= LABEL_MAJORITY * n as f64 => l,
            _ => BodyLabel::Mixed,
        };
        labels.push(label);
        body_features.push(n);
    }
    // Bodies per label.
    let mut per_label: BTreeMap<BodyLabel, usize> = BTreeMap::new();
    for l in &labels {
        *per_label.entry(*l).or_insert(0) += 1;
    }
    for link in &truth.links {
        match per_label
            .get(&BodyLabel::Link(link.id))
            .copied()
            .unwrap_or(0)
        {
            1 => {}
            0 => problems.push(format!("link {} ({}) has no body", link.id, link.name)),
            n => problems.push(format!(
                "link {} ({}) is split into {n} bodies",
                link.id, link.name
            )),
        }
    }
    match per_label.get(&BodyLabel::Table).copied().unwrap_or(0) {
        1 => {}
        n => problems.push(format!("the table makes {n} bodies, expected 1")),
    }
    if let Some(n) = per_label.get(&BodyLabel::Mixed) {
        problems.push(format!("{n} body(ies) mix features of several links"));
    }
    // Joints.
    let mut matched = vec![false; truth.joints.len()];
    let mut verdicts = Vec::new();
    let mut revolute_errors_px = Vec::new();
    let mut prismatic_axis_errors_deg = Vec::new();
    for j in model["joints"].as_array().unwrap_or(&empty) {
        let kind = j["kind"].as_str().unwrap_or("?");
        let pair = j["bodies"]
            .as_array()
            .and_then(|b| Some((b.first()?.as_u64()? as usize, b.get(1)?.as_u64()? as usize)));
        let mut verdict = JointVerdict {
            kind: kind.to_string(),
            confidence: j["confidence"].as_f64().unwrap_or(f64::NAN),
            correct: false,
            evidence: joint_evidence(model, j),
        };
        let Some((a, b)) = pair else {
            problems.push("a joint without two bodies".into());
            verdicts.push(verdict);
            continue;
        };
        let (la, lb) = (
            labels.get(a).copied().unwrap_or(BodyLabel::Mixed),
            labels.get(b).copied().unwrap_or(BodyLabel::Mixed),
        );
        let found = truth.joints.iter().position(|t| {
            let links = (BodyLabel::Link(t.parent), BodyLabel::Link(t.child));
            (links == (la, lb) || links == (lb, la))
                && matches!(
                    (kind, t.kind),
                    ("revolute", JointKind::Revolute) | ("prismatic", JointKind::Prismatic)
                )
        });
        match found {
            Some(k) if !matched[k] => {
                matched[k] = true;
                verdict.correct = true;
                let t = &truth.joints[k];
                match t.kind {
                    JointKind::Revolute => {
                        if let Some(p) = f64s(&j["position"]) {
                            revolute_errors_px.push(
                                ((p[0] - t.position[0]).powi(2) + (p[1] - t.position[1]).powi(2))
                                    .sqrt(),
                            );
                        }
                    }
                    JointKind::Prismatic => {
                        if let (Some(u), Some(v)) = (f64s(&j["axis"]), t.axis) {
                            let c = (u[0] * v[0] + u[1] * v[1]).abs()
                                / ((u[0].hypot(u[1])) * v[0].hypot(v[1])).max(1e-12);
                            prismatic_axis_errors_deg.push(c.min(1.0).acos().to_degrees());
                        }
                    }
                }
            }
            Some(k) => problems.push(format!("joint {} found twice", truth.joints[k].name)),
            None => problems.push(format!(
                "extra {kind} joint between bodies {a} ({la:?}) and {b} ({lb:?})"
            )),
        }
        verdicts.push(verdict);
    }
    for (k, m) in matched.iter().enumerate() {
        if !m {
            let t = &truth.joints[k];
            problems.push(format!(
                "missed {:?} joint {} between links {} and {}",
                t.kind, t.name, t.parent, t.child
            ));
        }
    }
    TrialScore {
        structure_correct: problems.is_empty(),
        problems,
        revolute_errors_px,
        prismatic_axis_errors_deg,
        body_labels: labels,
        body_features,
        joints: verdicts,
    }
}

fn joint_evidence(model: &serde_json::Value, j: &serde_json::Value) -> JointEvidence {
    let num = |v: &serde_json::Value| v.as_f64().unwrap_or(f64::NAN);
    let bodies: Vec<u64> = j["bodies"]
        .as_array()
        .map(|b| b.iter().filter_map(|v| v.as_u64()).collect())
        .unwrap_or_default();
    let relation = model["relations"].as_array().and_then(|rs| {
        rs.iter().find(|r| {
            let rb: Vec<u64> = r["bodies"]
                .as_array()
                .map(|b| b.iter().filter_map(|v| v.as_u64()).collect())
                .unwrap_or_default();
            rb.len() == 2
                && bodies.len() == 2
                && (rb == bodies || (rb[0] == bodies[1] && rb[1] == bodies[0]))
        })
    });
    let features = |b: u64| {
        model["bodies"]
            .as_array()
            .and_then(|bs| bs.iter().find(|x| x["id"].as_u64() == Some(b)))
            .and_then(|x| x["features"].as_u64())
            .unwrap_or(0) as u32
    };
    let mut fs: Vec<u32> = bodies.iter().map(|&b| features(b)).collect();
    fs.sort_unstable();
    JointEvidence {
        relative_motion_px: relation.map_or(f64::NAN, |r| num(&r["relative_motion_px"])),
        noise_px: num(&model["noise_px"]),
        residual_px: num(&j["residual_px"]),
        range: num(&j["range"]),
        bic_margin: relation.map_or(f64::NAN, |r| num(&r["bic_margin"])),
        body_features: [
            fs.first().copied().unwrap_or(0),
            fs.last().copied().unwrap_or(0),
        ],
    }
}

/// Median and 95th percentile (nearest rank) of a sample; `None` when empty.
pub fn median_p95(v: &[f64]) -> Option<(f64, f64)> {
    if v.is_empty() {
        return None;
    }
    let mut s = v.to_vec();
    s.sort_by(|a, b| a.total_cmp(b));
    let q = |f: f64| s[((f * s.len() as f64).ceil() as usize).clamp(1, s.len()) - 1];
    Some((q(0.5), q(0.95)))
}
