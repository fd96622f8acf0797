//! The analysis of one pair of bodies: model fits, BIC decision, and the paper's evidence.

use crate::fit::{fit_model, BodyData, ModelFit, PairData, PairModel};
use crate::geom::*;
use crate::{
    JointParams, ModelScores, PairEvidence, PrismaticEvidence, Relation, RevoluteEvidence,
};

/// What the pair analysis produces besides the evidence: the joint, if any, before numbering.
#[derive(Clone, Debug)]
pub(crate) struct JointDraft {
    pub revolute: bool,
    pub position: P2,
    pub axis: Option<P2>,
    pub range: f64,
    pub lower: f64,
    pub upper: f64,
    pub residual_px: f64,
    pub values: Vec<f64>,
}

/// Graph facts the pair needs: how many graph vertices are adjacent to more than `fraction` of
/// both bodies, and their frame-0 centroid.
pub(crate) struct Support {
    pub count: u32,
    pub centroid: Option<P2>,
}

/// Analyse bodies `a` (the reference, the larger) and `b`.
pub(crate) fn analyze(
    ids: [u32; 2],
    a: &BodyData,
    b: &BodyData,
    support: Support,
    sigma2: f64,
    params: &JointParams,
) -> (PairEvidence, Option<JointDraft>) {
    let frames = a.pts.len();
    let (na, nb) = (a.n(), b.n());
    // Centre everything on the pair's frame-0 centroid for conditioning.
    let all: Vec<P2> = a.reference.iter().chain(&b.reference).copied().collect();
    let o = centroid(&all);
    let centre = |v: &[P2]| v.iter().map(|&p| sub(p, o)).collect::<Vec<P2>>();
    let qa = centre(&a.reference);
    let qb = centre(&b.reference);
    let xa: Vec<Vec<P2>> = a.pts.iter().map(|x| centre(x)).collect();
    let xb: Vec<Vec<P2>> = b.pts.iter().map(|x| centre(x)).collect();
    let d = PairData {
        qa: &qa,
        xa: &xa,
        qb: &qb,
        xb: &xb,
    };

    // Free fits and the relative motion of B in A's reference frame.
    let ta: Vec<Rigid> = xa.iter().map(|x| kabsch(&qa, x)).collect();
    let tb: Vec<Rigid> = xb.iter().map(|x| kabsch(&qb, x)).collect();
    let rel: Vec<Rigid> = ta
        .iter()
        .zip(&tb)
        .map(|(a, b)| a.inverse().compose(b))
        .collect();
    let rho: Vec<f64> = unwrap(&rel.iter().map(|r| r.theta).collect::<Vec<_>>());
    let cb = centroid(&qb);
    let inertia_b = qb.iter().map(|&q| norm2(sub(q, cb))).sum::<f64>() / nb as f64;

    // Largest relative displacement between two frames (RMS over B's features).
    let mut disp = (0.0f64, 0usize, 0usize);
    for i in 0..frames {
        let ci = rel[i].apply(cb);
        for j in i + 1..frames {
            let dd = norm2(sub(ci, rel[j].apply(cb)))
                + (2.0 - 2.0 * (rho[i] - rho[j]).cos()) * inertia_b;
            if dd > disp.0 {
                disp = (dd, i, j);
            }
        }
    }
    let relative_motion_px = disp.0.sqrt();
    let rotation_range = range_of(&rho);

    // Initial values from the free fits.
    let base_local = |e: &dyn Fn(usize) -> f64| -> Vec<[f64; 4]> {
        ta.iter()
            .enumerate()
            .map(|(t, p)| [p.theta, p.t[0], p.t[1], e(t)])
            .collect()
    };
    // Rigid: B's reference onto its observations brought into A's frame, all frames at once.
    let s0 = kabsch_pairs((0..frames).flat_map(|t| {
        let inv = ta[t].inverse();
        qb.iter()
            .copied()
            .zip(xb[t].iter().map(move |&x| inv.apply(x)))
    }));
    let rigid = fit_model(
        PairModel::Rigid,
        &d,
        base_local(&|_| 0.0),
        [s0.theta, s0.t[0], s0.t[1], 0.0],
        params.max_iterations,
    );
    // Revolute: (c, p) with R(ρ_t) c + τ_t = p by linear least squares, lightly pulled toward B's
    // centroid so that a motion without rotation still gives a defined start.
    let p_b = centroid(&rel.iter().map(|r| r.apply(cb)).collect::<Vec<_>>());
    let cp = pivot_ls(&rel, cb, p_b);
    let rev_init = [cp[0], cp[1], cp[2], cp[3]];
    let revolute = fit_model(
        PairModel::Revolute,
        &d,
        base_local(&|t| rho[t]),
        rev_init,
        params.max_iterations,
    );
    // Prismatic: mean relative rotation, principal direction of the relative translations.
    let phi = circular_mean(&rho);
    let dts: Vec<P2> = rel.iter().map(|r| sub(r.apply(cb), rot(phi, cb))).collect();
    let alpha = principal_angle(&dts);
    let (u0, n0) = ([alpha.cos(), alpha.sin()], perp([alpha.cos(), alpha.sin()]));
    let w = dts.iter().map(|&v| dot(v, n0)).sum::<f64>() / frames as f64;
    let prismatic = fit_model(
        PairModel::Prismatic,
        &d,
        base_local(&|t| dot(dts[t], u0)),
        [phi, w, alpha, 0.0],
        params.max_iterations,
    );

    // Model selection.
    let n_obs = 2.0 * (na + nb) as f64 * frames as f64;
    let rss = ModelScores {
        stationary: a.rss_static + b.rss_static,
        rigid: rigid.rss,
        revolute: revolute.rss,
        prismatic: prismatic.rss,
        free: a.rss_free + b.rss_free,
    };
    let k = ModelScores {
        stationary: 6.0,
        rigid: PairModel::Rigid.params(frames) as f64,
        revolute: PairModel::Revolute.params(frames) as f64,
        prismatic: PairModel::Prismatic.params(frames) as f64,
        free: 6.0 * frames as f64,
    };
    // A hinge lies near the parts it connects: the pivot has a Gaussian prior about the pair's
    // centroid with a standard deviation of `pivot_prior_scale` × the pair's RMS radius (scale
    // free). Its −2·log density (up to a constant) is added to the revolute score, so a prismatic
    // motion is not explained by a revolute joint with a pivot far away.
    let radius = (all.iter().map(|&p| norm2(sub(p, o))).sum::<f64>() / all.len() as f64)
        .sqrt()
        .max(1e-9);
    let pivot_img = {
        let l = revolute.local[0];
        add(
            add(
                rot(l[0], [revolute.global[2], revolute.global[3]]),
                [l[1], l[2]],
            ),
            o,
        )
    };
    let prior_penalty = pivot_prior(pivot_img, o, radius, params.pivot_prior_scale);
    let mut bic = bic_scores(&rss, &k, n_obs, sigma2, params.penalty);
    bic.revolute += prior_penalty;
    let sigma = sigma2.sqrt();
    let (straight_arc, sagitta) = {
        let b_centre = add(cb, o);
        let reach = norm2(sub(pivot_img, b_centre)).sqrt().max(1e-9);
        (
            straight_arc(
                relative_motion_px,
                reach,
                range_of(&rho) * inertia_b.sqrt(),
                sigma,
            ),
            relative_motion_px * relative_motion_px / (8.0 * reach),
        )
    };
    let Decision {
        relation,
        confidence,
        bic_margin,
        posterior,
    } = decide(
        &bic,
        straight_arc.is_some() || far_pivot(prior_penalty, sagitta, sigma),
    );
    let points = ((na + nb) * frames) as f64;
    let rms = rss.map(|r| (r / points).sqrt());

    // Directions in frame-0 image coordinates: A's fitted frame-0 rotation.
    let dir_image = |fit: &ModelFit, v: P2| rot(fit.local[0][0], v);

    // Revolute result and evidence.
    let pivot = pivot_img;
    let psi = unwrap(&revolute.local.iter().map(|l| l[3]).collect::<Vec<_>>());
    let rev_values: Vec<f64> = psi.iter().map(|v| v - psi[0]).collect();
    let (fixed_point, fixed_res) = fixed_point_ls(&rel, p_b);
    let rev_ev = RevoluteEvidence {
        position: pivot,
        fixed_point: add(ta[0].apply(fixed_point), o),
        fixed_point_residual_px: fixed_res,
        rotation_range_rad: range_of(&psi),
        support_features: support.count,
        support_position: support.centroid,
        prior_penalty,
    };

    // Prismatic result and evidence.
    let pa = prismatic.global[2];
    let mut axis = dir_image(&prismatic, [pa.cos(), pa.sin()]);
    let mut s_values: Vec<f64> = prismatic
        .local
        .iter()
        .map(|l| l[3] - prismatic.local[0][3])
        .collect();
    let extreme = s_values
        .iter()
        .fold(0.0f64, |m, &v| if v.abs() > m.abs() { v } else { m });
    if extreme < 0.0 {
        axis = scale(axis, -1.0);
        s_values.iter_mut().for_each(|v| *v = -*v);
    }
    let b0 = centroid(&b.pts[0]);
    let pri_ev = paper_prismatic(
        &a.pts, &b.pts, disp.1, disp.2, &ta, &rel, cb, axis, b0, &s_values, o,
    );

    let joint = match relation {
        Relation::Revolute => Some(JointDraft {
            revolute: true,
            position: pivot,
            axis: None,
            range: range_of(&rev_values),
            lower: min_of(&rev_values),
            upper: max_of(&rev_values),
            residual_px: rms.revolute,
            values: rev_values,
        }),
        Relation::Prismatic => Some(JointDraft {
            revolute: false,
            position: b0,
            axis: Some(axis),
            range: range_of(&s_values),
            lower: min_of(&s_values),
            upper: max_of(&s_values),
            residual_px: rms.prismatic,
            values: s_values.clone(),
        }),
        _ => None,
    };
    let ev = PairEvidence {
        bodies: ids,
        relation,
        confidence,
        bic_margin,
        bic,
        posterior,
        rss_px2: rss,
        rms_px: rms,
        parameters: k.map(|v| v as u32),
        observations: n_obs as u64,
        noise_px: sigma2.sqrt(),
        relative_motion_px,
        relative_rotation_rad: rotation_range,
        max_displacement_frames: [disp.1 as u32, disp.2 as u32],
        revolute: rev_ev,
        prismatic: pri_ev,
        note: straight_arc.map_or(String::new(), |(sagitta, turn)| {
            format!(
                "revolute set aside: its arc is straight at the noise level (sagitta {sagitta:.3} px, \
                 turn {turn:.3} px, noise {sigma:.3} px)"
            )
        }),
    };
    (ev, joint)
}

/// The BIC of every model, `RSS/σ² + k·ln N` with the penalty multiplier on `k·ln N` (Schwarz
/// 1978). Priors (the pivot's) are added by the caller.
pub(crate) fn bic_scores(
    rss: &ModelScores,
    k: &ModelScores,
    n_obs: f64,
    sigma2: f64,
    penalty: f64,
) -> ModelScores {
    let ln_n = n_obs.ln() * penalty;
    rss.zip(k, |r, k| r / sigma2 + k * ln_n)
}

/// The pivot-location prior's term of the revolute score: `|p − o|²/(scale·r)²`, the −2·log
/// density (up to a constant) of a Gaussian about the centre `o` with standard deviation `scale`
/// times the RMS radius `r` of what the joint connects.
pub(crate) fn pivot_prior(pivot: P2, centre: P2, radius: f64, scale: f64) -> f64 {
    norm2(sub(pivot, centre)) / (scale * radius).powi(2)
}

/// The far-pivot rule, the straight-arc rule's companion: a revolute joint whose arc is straight
/// at the noise level (sagitta below σ) and whose pivot lies farther from the pair's centroid
/// than the pivot prior's standard deviation (`pivot_prior_scale` × the pair's RMS radius; the
/// prior's term `prior_penalty` above 1) is set aside, however much the bodies turned. A hinge
/// lies on or near what it joins; a slide's persistent tracking bias (a fraction of a degree of
/// relative rotation between two bodies that only translate against each other) is fitted by a
/// "hinge" thousands of pixels away, with a turn above the straight-arc rule's 3σ but no
/// curvature to see. The BIC alone takes that bias for evidence: it counts every frame of every
/// feature as an independent observation, and the prior's soft penalty does not offset it (toy
/// seed 24 with appearance monitoring: pivot 2900 px away, sagitta 0.03 px against σ 0.11,
/// revolute ahead by 588 before the prior's 233). A far hinge whose arc is curved enough to see
/// stays a hinge (`crates/joints/tests/joints.rs`: a 600-px radius). Only for a pair of bodies,
/// whose features span both parts; a single point's path (the `motion` module, the Sturm logs)
/// keeps the straight-arc rule alone.
pub(crate) fn far_pivot(prior_penalty: f64, sagitta: f64, sigma: f64) -> bool {
    prior_penalty > 1.0 && sagitta < sigma
}

/// The straight-arc rule: a revolute joint whose arc is a straight line at the noise level is a
/// slide. BIC counts every frame of every feature as an independent observation, but tracking
/// errors persist over frames (a window that drifts keeps drifting), so a few features off by a
/// fraction of a pixel make a tiny relative rotation "significant" over thousands of
/// observations. When the arc's sagitta over the relative motion (chord `L` about the pivot at
/// distance `R`: `L²/8R`) is below the noise σ and the rotation moves the moving part's features
/// by less than 3σ (`turn`), no measurement tells the arc from a line: the revolute model is set
/// aside. Returns `(sagitta, turn)` when it applies.
pub(crate) fn straight_arc(
    relative_motion: f64,
    reach: f64,
    turn: f64,
    sigma: f64,
) -> Option<(f64, f64)> {
    let sagitta = relative_motion * relative_motion / (8.0 * reach);
    (sagitta < sigma && turn < 3.0 * sigma).then_some((sagitta, turn))
}

/// The outcome of the model selection.
pub(crate) struct Decision {
    pub relation: Relation,
    /// Posterior probability of the decision.
    pub confidence: f64,
    /// Score of the runner-up minus the winner's (≥ 0).
    pub bic_margin: f64,
    /// Posterior model probabilities (the revolute one is 0 when it was set aside).
    pub posterior: ModelScores,
}

/// Choose the model of smallest score (a model scored `+∞` is not a candidate), with its
/// posterior probability under equal priors and the margin to the runner-up.
/// `revolute_set_aside` removes the revolute model (the straight-arc rule).
pub(crate) fn decide(bic: &ModelScores, revolute_set_aside: bool) -> Decision {
    let mut choice = *bic;
    if revolute_set_aside {
        choice.revolute = f64::INFINITY;
    }
    let posterior = softmax(&choice);
    let order = [
        (Relation::Unobserved, choice.stationary),
        (Relation::Rigid, choice.rigid),
        (Relation::Revolute, choice.revolute),
        (Relation::Prismatic, choice.prismatic),
        (Relation::Disconnected, choice.free),
    ];
    let (relation, _) = order
        .iter()
        .fold(order[0], |best, &c| if c.1 < best.1 { c } else { best });
    let confidence = match relation {
        Relation::Unobserved => posterior.stationary,
        Relation::Rigid => posterior.rigid,
        Relation::Revolute => posterior.revolute,
        Relation::Prismatic => posterior.prismatic,
        Relation::Disconnected => posterior.free,
    };
    let mut sorted: Vec<f64> = order.iter().map(|c| c.1).collect();
    sorted.sort_by(f64::total_cmp);
    let bic_margin = sorted[1] - sorted[0];
    Decision {
        relation,
        confidence,
        bic_margin,
        posterior,
    }
}

pub(crate) fn range_of(v: &[f64]) -> f64 {
    max_of(v) - min_of(v)
}
fn min_of(v: &[f64]) -> f64 {
    v.iter().copied().fold(f64::INFINITY, f64::min).min(0.0)
}
fn max_of(v: &[f64]) -> f64 {
    v.iter().copied().fold(f64::NEG_INFINITY, f64::max).max(0.0)
}

/// Posterior model probabilities under equal priors, `exp(−BIC/2)` normalised (log-sum-exp).
fn softmax(b: &ModelScores) -> ModelScores {
    let all = [b.stationary, b.rigid, b.revolute, b.prismatic, b.free];
    let m = all.iter().copied().fold(f64::INFINITY, f64::min);
    let z: f64 = all.iter().map(|v| (-(v - m) / 2.0).exp()).sum();
    b.map(|v| (-(v - m) / 2.0).exp() / z)
}

/// Direction (angle) of largest spread of a set of vectors about their mean.
pub(crate) fn principal_angle(v: &[P2]) -> f64 {
    let c = centroid(v);
    let (mut sxx, mut sxy, mut syy) = (0.0, 0.0, 0.0);
    for &p in v {
        let d = sub(p, c);
        sxx += d[0] * d[0];
        sxy += d[0] * d[1];
        syy += d[1] * d[1];
    }
    if sxx == 0.0 && syy == 0.0 && sxy == 0.0 {
        return 0.0;
    }
    0.5 * (2.0 * sxy).atan2(sxx - syy)
}

/// Least-squares `(c, p)` with `R(ρ_t) c + τ_t = p` for every frame (a weak pull toward `(cb, pb)`
/// resolves the degenerate no-rotation case).
fn pivot_ls(rel: &[Rigid], cb: P2, pb: P2) -> [f64; 4] {
    let eps = 1e-6 * rel.len() as f64;
    let mut a = [0.0f64; 16];
    let mut b = [0.0f64; 4];
    for r in rel {
        let (s, c) = r.theta.sin_cos();
        // Row block J = [R, −I], rhs −τ.
        let rows = [[c, -s, -1.0, 0.0], [s, c, 0.0, -1.0]];
        let rhs = [-r.t[0], -r.t[1]];
        for (row, &y) in rows.iter().zip(&rhs) {
            for i in 0..4 {
                b[i] += row[i] * y;
                for j in 0..4 {
                    a[i * 4 + j] += row[i] * row[j];
                }
            }
        }
    }
    let prior = [cb[0], cb[1], pb[0], pb[1]];
    for i in 0..4 {
        a[i * 4 + i] += eps;
        b[i] += eps * prior[i];
    }
    if solve(&mut a, 4, &mut b, 1) {
        b
    } else {
        prior
    }
}

/// The paper's fixed point: `p` with `T_rel(t)·p = p` over all frames, `T_rel(t)` the motion of B
/// relative to A from frame 0 to frame t. Returns `p` (A's centred reference coordinates) and the
/// RMS of `|T_rel(t)·p − p|` (px).
fn fixed_point_ls(rel: &[Rigid], prior: P2) -> (P2, f64) {
    let inv0 = rel[0].inverse();
    let trel: Vec<Rigid> = rel.iter().map(|r| r.compose(&inv0)).collect();
    let eps = 1e-6 * rel.len() as f64;
    let mut a = [eps, 0.0, 0.0, eps];
    let mut b = [eps * prior[0], eps * prior[1]];
    for r in &trel {
        let (s, c) = r.theta.sin_cos();
        let m = [[c - 1.0, -s], [s, c - 1.0]];
        // Normal equations of (M p = −t): MᵀM p = −Mᵀt.
        for (row, &tk) in m.iter().zip(&r.t) {
            for i in 0..2 {
                b[i] -= row[i] * tk;
                for j in 0..2 {
                    a[i * 2 + j] += row[i] * row[j];
                }
            }
        }
    }
    let p = if solve(&mut a, 2, &mut b, 1) {
        [b[0], b[1]]
    } else {
        prior
    };
    let res = trel.iter().map(|r| norm2(sub(r.apply(p), p))).sum::<f64>() / trel.len() as f64;
    (p, res.sqrt())
}

/// The paper's prismatic test between the frames of largest relative displacement, plus the
/// collinearity of the relative translations over all frames.
#[allow(clippy::too_many_arguments)]
fn paper_prismatic(
    apts: &[Vec<P2>],
    bpts: &[Vec<P2>],
    t0: usize,
    t1: usize,
    ta: &[Rigid],
    rel: &[Rigid],
    cb: P2,
    axis: P2,
    b0: P2,
    values: &[f64],
    _o: P2,
) -> PrismaticEvidence {
    // T maps A to A'; B̂ = T·B; the residual motion B̂ → B' should be a pure translation.
    let t = kabsch(&apts[t0], &apts[t1]);
    let bhat: Vec<P2> = bpts[t0].iter().map(|&p| t.apply(p)).collect();
    let res = kabsch(&bhat, &bpts[t1]);
    let shift = sub(centroid(&bpts[t1]), centroid(&bhat));
    let pure = bhat
        .iter()
        .zip(&bpts[t1])
        .map(|(&h, &x)| norm2(sub(add(h, shift), x)))
        .sum::<f64>()
        / bhat.len().max(1) as f64;
    // Back into frame-0 image directions (undo A's rotation at t1).
    let shift0 = rot(-(ta[t1].theta - ta[0].theta), shift);
    let len = norm2(shift0).sqrt();
    let paper_axis = if len > 0.0 {
        scale(shift0, 1.0 / len)
    } else {
        [0.0, 0.0]
    };
    // Collinearity: relative translations of B's centroid since frame 0, distance off the axis.
    let axis_ref = rot(-ta[0].theta, axis);
    let start = rel[0].apply(cb);
    let off = rel
        .iter()
        .map(|r| cross(axis_ref, sub(r.apply(cb), start)).powi(2))
        .sum::<f64>()
        / rel.len() as f64;
    PrismaticEvidence {
        point: b0,
        axis,
        range_px: range_of(values),
        paper_frames: [t0 as u32, t1 as u32],
        paper_axis,
        paper_translation_px: len,
        paper_rotation_rad: res.theta,
        paper_residual_px: pure.sqrt(),
        off_axis_px: off.sqrt(),
    }
}
