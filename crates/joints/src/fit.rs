//! Least-squares fits: each body's own rigid motion (which measures the tracking noise), and the
//! four motion models of a pair of bodies, fitted jointly to all features of both bodies.
//!
//! A pair model has, per frame `t`, the pose `(θ_t, m_t)` of the reference body A (free in every
//! model), and a relative transform `S_t` from B's reference shape into A's reference shape drawn
//! from the model's family:
//!
//! | model     | `S_t(q)`                                   | per frame | global            | k (F frames) |
//! |-----------|--------------------------------------------|-----------|-------------------|--------------|
//! | rigid     | `R(φ) q + τ`                               | θ, m      | φ, τ              | 3F + 3       |
//! | revolute  | `R(ψ_t)(q − c) + p`                        | θ, m, ψ   | c, p              | 4F + 4       |
//! | prismatic | `R(φ) q + w n(α) + s_t u(α)`               | θ, m, s   | φ, w, α           | 4F + 3       |
//! | free      | any rigid transform per frame              | θ, m, S   | —                 | 6F           |
//!
//! with `u(α) = (cos α, sin α)`, `n = u` turned by 90°. A feature `q` of A is predicted at
//! `R(θ_t) q + m_t`, a feature `q` of B at `R(θ_t) S_t(q) + m_t`. The revolute and prismatic
//! families are the two planar one-degree-of-freedom joints with their location left free (pivot
//! `c` in B, `p` in A; axis direction, relative orientation and offset), so the reference shapes
//! need not be exact. The fits minimise the sum of squared image residuals over every feature of
//! both bodies in every frame — the maximum-likelihood fit under i.i.d. Gaussian tracking noise —
//! by Levenberg–Marquardt with the per-frame parameters eliminated by a Schur complement.

use crate::geom::*;

/// A body's data and its own rigid fit.
#[derive(Clone, Debug)]
pub(crate) struct BodyData {
    /// Positions `[t][j]` of its features.
    pub pts: Vec<Vec<P2>>,
    /// Reference shape (frame-0 pose, averaged over frames).
    pub reference: Vec<P2>,
    /// Residual sum of squares of the per-frame rigid fit (px²).
    pub rss_free: f64,
    /// Residual sum of squares when the body is taken not to move at all (px²).
    pub rss_static: f64,
    /// Degrees of freedom of `rss_free`: `2nF − 3F − 2n + 3` (poses and shape estimated).
    pub dof: f64,
    /// Per feature, the largest squared distance (px²) over the frames between the fitted motion's
    /// position and the observation.
    pub worst_sq: Vec<f64>,
}

impl BodyData {
    pub fn n(&self) -> usize {
        self.reference.len()
    }
}

/// Fit a body's rigid motion: poses from frame 0, then the reference is replaced by the average of
/// the observations brought back to frame 0 (generalised Procrustes), twice.
pub(crate) fn fit_body(pts: Vec<Vec<P2>>) -> BodyData {
    let frames = pts.len();
    let n = pts.first().map_or(0, |p| p.len());
    let mut reference = pts.first().cloned().unwrap_or_default();
    let mut poses = vec![Rigid::IDENTITY; frames];
    for round in 0..3 {
        for (t, x) in pts.iter().enumerate() {
            poses[t] = kabsch(&reference, x);
        }
        if round == 2 || frames == 0 {
            break;
        }
        let mut acc = vec![[0.0, 0.0]; n];
        for (t, x) in pts.iter().enumerate() {
            let inv = poses[t].inverse();
            for (a, &p) in acc.iter_mut().zip(x) {
                *a = add(*a, inv.apply(p));
            }
        }
        // Keep the frame-0 gauge: the averaged shape is re-posed onto frame 0's observations.
        let avg: Vec<P2> = acc.iter().map(|&a| scale(a, 1.0 / frames as f64)).collect();
        let to0 = kabsch(&avg, &pts[0]);
        reference = avg.iter().map(|&p| to0.apply(p)).collect();
    }
    let mut worst_sq = vec![0.0f64; n];
    let mut rss_free = 0.0;
    for (x, t) in pts.iter().zip(&poses) {
        // Summed per frame, then over frames (the order `rss` sums in).
        let mut frame = 0.0;
        for ((w, &r), &q) in worst_sq.iter_mut().zip(&reference).zip(x) {
            let d2 = norm2(sub(t.apply(r), q));
            frame += d2;
            *w = w.max(d2);
        }
        rss_free += frame;
    }
    let stat = kabsch_pairs(
        pts.iter()
            .flat_map(|x| reference.iter().copied().zip(x.iter().copied())),
    );
    let rss_static = pts.iter().map(|x| rss(&stat, &reference, x)).sum();
    let (nf, ff) = (n as f64, frames as f64);
    let dof = if n >= 2 {
        (2.0 * nf * ff - 3.0 * ff - 2.0 * nf + 3.0).max(0.0)
    } else {
        0.0
    };
    BodyData {
        pts,
        reference,
        rss_free,
        rss_static,
        dof,
        worst_sq,
    }
}

/// A body's features that stray from its rigid motion by more than `k·σ` in some frame, σ the
/// body's own noise (`rss_free / dof`), are left out of its fit, the worst first, one at a time,
/// since an outlier inflates σ and bends the fit (see
/// [`crate::JointParams::body_outlier_sigmas`]). Never below `min_features` features.
pub(crate) fn fit_body_trimmed(pts: Vec<Vec<P2>>, k: f64, min_features: usize) -> BodyData {
    let mut body = fit_body(pts);
    while body.n() > min_features && body.dof > 0.0 && k.is_finite() {
        let sigma2 = body.rss_free / body.dof;
        let (j, d2) = body
            .worst_sq
            .iter()
            .copied()
            .enumerate()
            .fold((0, f64::NEG_INFINITY), |a, b| if b.1 > a.1 { b } else { a });
        // (NaN stops too.)
        if d2.is_nan() || d2 <= k * k * sigma2 {
            break;
        }
        let mut pts = body.pts;
        for x in &mut pts {
            x.remove(j);
        }
        body = fit_body(pts);
    }
    body
}

/// The constrained pair models.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum PairModel {
    Rigid,
    Revolute,
    Prismatic,
}

impl PairModel {
    /// Parameters per frame.
    pub fn per_frame(self) -> usize {
        match self {
            PairModel::Rigid => 3,
            _ => 4,
        }
    }
    /// Global parameters.
    pub fn global(self) -> usize {
        match self {
            PairModel::Revolute => 4,
            _ => 3,
        }
    }
    /// Free parameters for `frames` frames.
    pub fn params(self, frames: usize) -> usize {
        self.per_frame() * frames + self.global()
    }
}

/// `S(q)` of a model, its derivative with respect to the per-frame joint variable `e`, and with
/// respect to the global parameters.
#[inline]
fn map_b(model: PairModel, q: P2, e: f64, g: &[f64; 4]) -> (P2, P2, [P2; 4]) {
    match model {
        PairModel::Rigid => {
            let rq = rot(g[0], q);
            (
                add(rq, [g[1], g[2]]),
                [0.0, 0.0],
                [perp(rq), [1.0, 0.0], [0.0, 1.0], [0.0, 0.0]],
            )
        }
        PairModel::Revolute => {
            let v = rot(e, sub(q, [g[0], g[1]]));
            let c0 = scale(rot(e, [1.0, 0.0]), -1.0);
            let c1 = scale(rot(e, [0.0, 1.0]), -1.0);
            (
                add(v, [g[2], g[3]]),
                perp(v),
                [c0, c1, [1.0, 0.0], [0.0, 1.0]],
            )
        }
        PairModel::Prismatic => {
            let (phi, w, alpha) = (g[0], g[1], g[2]);
            let u = [alpha.cos(), alpha.sin()];
            let n = perp(u);
            let rq = rot(phi, q);
            let z = add(add(rq, scale(n, w)), scale(u, e));
            let dalpha = add(scale(u, -w), scale(n, e));
            (z, u, [perp(rq), n, dalpha, [0.0, 0.0]])
        }
    }
}

/// The centred data of a pair: reference shapes and observations of A and B.
pub(crate) struct PairData<'a> {
    pub qa: &'a [P2],
    pub xa: &'a [Vec<P2>],
    pub qb: &'a [P2],
    pub xb: &'a [Vec<P2>],
}

/// A fitted pair model.
#[derive(Clone, Debug)]
pub(crate) struct ModelFit {
    pub rss: f64,
    /// Per frame `[θ, mx, my, e]` (e unused by the rigid model).
    pub local: Vec<[f64; 4]>,
    pub global: [f64; 4],
}

fn cost(model: PairModel, d: &PairData, local: &[[f64; 4]], g: &[f64; 4]) -> f64 {
    let mut c = 0.0;
    for (t, l) in local.iter().enumerate() {
        let m = [l[1], l[2]];
        for (&q, &x) in d.qa.iter().zip(&d.xa[t]) {
            c += norm2(sub(add(rot(l[0], q), m), x));
        }
        for (&q, &x) in d.qb.iter().zip(&d.xb[t]) {
            let (z, _, _) = map_b(model, q, l[3], g);
            c += norm2(sub(add(rot(l[0], z), m), x));
        }
    }
    c
}

/// Levenberg–Marquardt from `local`, `global`; returns the fit with the lowest cost found.
pub(crate) fn fit_model(
    model: PairModel,
    d: &PairData,
    mut local: Vec<[f64; 4]>,
    mut global: [f64; 4],
    max_iterations: u32,
) -> ModelFit {
    let pf = model.per_frame();
    let gd = model.global();
    let frames = local.len();
    let mut best = cost(model, d, &local, &global);
    let mut lambda = 1e-4;
    let mut hll = vec![[0.0f64; 16]; frames];
    let mut hlg = vec![[0.0f64; 16]; frames];
    let mut bl = vec![[0.0f64; 4]; frames];
    for _ in 0..max_iterations {
        // Normal equations J^T J and -J^T r, block by block.
        let mut hgg = [0.0f64; 16];
        let mut bg = [0.0f64; 4];
        for t in 0..frames {
            let l = local[t];
            let m = [l[1], l[2]];
            let (h, hg, b) = (&mut hll[t], &mut hlg[t], &mut bl[t]);
            *h = [0.0; 16];
            *hg = [0.0; 16];
            *b = [0.0; 4];
            for (&q, &x) in d.qa.iter().zip(&d.xa[t]) {
                let rz = rot(l[0], q);
                let r = sub(add(rz, m), x);
                let jl = [perp(rz), [1.0, 0.0], [0.0, 1.0]];
                for i in 0..3 {
                    b[i] -= dot(jl[i], r);
                    for j in 0..3 {
                        h[i * 4 + j] += dot(jl[i], jl[j]);
                    }
                }
            }
            for (&q, &x) in d.qb.iter().zip(&d.xb[t]) {
                let (z, dze, dzg) = map_b(model, q, l[3], &global);
                let rz = rot(l[0], z);
                let r = sub(add(rz, m), x);
                let jl = [perp(rz), [1.0, 0.0], [0.0, 1.0], rot(l[0], dze)];
                let jg = [
                    rot(l[0], dzg[0]),
                    rot(l[0], dzg[1]),
                    rot(l[0], dzg[2]),
                    rot(l[0], dzg[3]),
                ];
                for i in 0..pf {
                    b[i] -= dot(jl[i], r);
                    for j in 0..pf {
                        h[i * 4 + j] += dot(jl[i], jl[j]);
                    }
                    for j in 0..gd {
                        hg[i * 4 + j] += dot(jl[i], jg[j]);
                    }
                }
                for i in 0..gd {
                    bg[i] -= dot(jg[i], r);
                    for j in 0..gd {
                        hgg[i * 4 + j] += dot(jg[i], jg[j]);
                    }
                }
            }
        }
        let mut accepted = false;
        for _ in 0..12 {
            let Some((dl, dg)) = damped_step(pf, gd, &hll, &hlg, &bl, &hgg, &bg, lambda) else {
                lambda *= 10.0;
                continue;
            };
            let cand_local: Vec<[f64; 4]> = local
                .iter()
                .zip(&dl)
                .map(|(l, s)| [l[0] + s[0], l[1] + s[1], l[2] + s[2], l[3] + s[3]])
                .collect();
            let mut cand_global = global;
            for k in 0..gd {
                cand_global[k] += dg[k];
            }
            let c = cost(model, d, &cand_local, &cand_global);
            if c.is_finite() && c < best {
                let gain = best - c;
                local = cand_local;
                global = cand_global;
                best = c;
                lambda = (lambda / 4.0).max(1e-12);
                accepted = gain > 1e-12 * best.max(1e-300);
                break;
            }
            lambda *= 8.0;
        }
        if !accepted {
            break;
        }
    }
    ModelFit {
        rss: best,
        local,
        global,
    }
}

/// Solve the damped normal equations by eliminating the per-frame blocks.
#[allow(clippy::too_many_arguments)]
fn damped_step(
    pf: usize,
    gd: usize,
    hll: &[[f64; 16]],
    hlg: &[[f64; 16]],
    bl: &[[f64; 4]],
    hgg: &[f64; 16],
    bg: &[f64; 4],
    lambda: f64,
) -> Option<(Vec<[f64; 4]>, [f64; 4])> {
    let frames = hll.len();
    // Per frame: X = Hll⁻¹ [Hlg | bl].
    let mut xs = Vec::with_capacity(frames);
    let mut s = vec![0.0; gd * gd];
    let mut rhs = vec![0.0; gd];
    for i in 0..gd {
        rhs[i] = bg[i];
        for j in 0..gd {
            s[i * gd + j] = hgg[i * 4 + j];
        }
        s[i * gd + i] += lambda * hgg[i * 4 + i] + 1e-12 * (1.0 + hgg[i * 4 + i]);
    }
    let m = gd + 1;
    for t in 0..frames {
        let mut a = vec![0.0; pf * pf];
        let mut b = vec![0.0; pf * m];
        for i in 0..pf {
            for j in 0..pf {
                a[i * pf + j] = hll[t][i * 4 + j];
            }
            a[i * pf + i] += lambda * hll[t][i * 4 + i] + 1e-12 * (1.0 + hll[t][i * 4 + i]);
            for j in 0..gd {
                b[i * m + j] = hlg[t][i * 4 + j];
            }
            b[i * m + gd] = bl[t][i];
        }
        if !solve(&mut a, pf, &mut b, m) {
            return None;
        }
        // S -= Hlgᵀ X_g, rhs -= Hlgᵀ y.
        for i in 0..gd {
            for k in 0..pf {
                let h = hlg[t][k * 4 + i];
                if h == 0.0 {
                    continue;
                }
                for j in 0..gd {
                    s[i * gd + j] -= h * b[k * m + j];
                }
                rhs[i] -= h * b[k * m + gd];
            }
        }
        xs.push(b);
    }
    if gd > 0 && !solve(&mut s, gd, &mut rhs, 1) {
        return None;
    }
    let mut dg = [0.0; 4];
    dg[..gd].copy_from_slice(&rhs[..gd]);
    let dl = xs
        .iter()
        .map(|b| {
            let mut out = [0.0; 4];
            for (i, o) in out.iter_mut().enumerate().take(pf) {
                let mut v = b[i * m + gd];
                for j in 0..gd {
                    v -= b[i * m + j] * dg[j];
                }
                *o = v;
            }
            out
        })
        .collect();
    if dg.iter().all(|v| v.is_finite()) {
        Some((dl, dg))
    } else {
        None
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_feature_that_drifts_off_its_body_leaves_the_fit() {
        // Ten features on a turning body with ±0.05 px of deterministic noise; feature 3 slides
        // 1 px off it over the last 20 of 60 frames (a window a sliding part covers).
        let shape: Vec<P2> = (0..10)
            .map(|i| [12.0 * (i % 5) as f64, 9.0 * (i / 5) as f64])
            .collect();
        let noise = |t: usize, i: usize, c: usize| {
            0.05 * (((t * 31 + i * 17 + c * 7) % 11) as f64 / 5.0 - 1.0)
        };
        let pts: Vec<Vec<P2>> = (0..60)
            .map(|t| {
                let r = Rigid {
                    theta: 0.01 * t as f64,
                    t: [0.5 * t as f64, 0.0],
                };
                shape
                    .iter()
                    .enumerate()
                    .map(|(i, &p)| {
                        let q = r.apply(p);
                        let slide = if i == 3 {
                            (t as f64 - 40.0).max(0.0) / 20.0
                        } else {
                            0.0
                        };
                        [q[0] + noise(t, i, 0) + slide, q[1] + noise(t, i, 1)]
                    })
                    .collect()
            })
            .collect();
        let all = fit_body(pts.clone());
        let trimmed = fit_body_trimmed(pts.clone(), 5.0, 2);
        assert_eq!(trimmed.n(), 9);
        let sigma = |b: &BodyData| (b.rss_free / b.dof).sqrt();
        assert!(
            sigma(&trimmed) < 0.5 * sigma(&all),
            "{} {}",
            sigma(&trimmed),
            sigma(&all)
        );
        assert!(sigma(&trimmed) < 0.06);
        // Sound features stay; infinity keeps every feature.
        let sound: Vec<Vec<P2>> = pts
            .iter()
            .map(|x| {
                x.iter()
                    .enumerate()
                    .filter(|(i, _)| *i != 3)
                    .map(|(_, p)| *p)
                    .collect()
            })
            .collect();
        assert_eq!(fit_body_trimmed(sound, 5.0, 2).n(), 9);
        assert_eq!(fit_body_trimmed(pts, f64::INFINITY, 2).n(), 10);
    }

    #[test]
    fn body_fit_is_exact_without_noise() {
        let shape = [[0.0, 0.0], [10.0, 0.0], [0.0, 5.0], [7.0, 7.0]];
        let pts: Vec<Vec<P2>> = (0..6)
            .map(|t| {
                let r = Rigid {
                    theta: 0.1 * t as f64,
                    t: [t as f64, -2.0 * t as f64],
                };
                shape.iter().map(|&p| r.apply(p)).collect()
            })
            .collect();
        let b = fit_body(pts);
        assert!(b.rss_free < 1e-18, "{}", b.rss_free);
        assert!(b.rss_static > 1.0);
        assert_eq!(b.dof, 2.0 * 4.0 * 6.0 - 18.0 - 8.0 + 3.0);
        assert!(norm2(sub(b.reference[1], [10.0, 0.0])) < 1e-18);
    }

    #[test]
    fn revolute_fit_recovers_pivot() {
        let qa: Vec<P2> = vec![[-30.0, 0.0], [-20.0, 5.0], [-25.0, -6.0], [-10.0, 2.0]];
        let qb: Vec<P2> = vec![[10.0, 1.0], [20.0, -4.0], [30.0, 3.0], [15.0, 6.0]];
        let pivot = [0.0, 1.0];
        let frames = 8;
        let mut xa = Vec::new();
        let mut xb = Vec::new();
        for t in 0..frames {
            let ta = Rigid {
                theta: 0.05 * t as f64,
                t: [2.0 * t as f64, 0.0],
            };
            let psi = 0.1 * t as f64;
            xa.push(qa.iter().map(|&q| ta.apply(q)).collect::<Vec<_>>());
            xb.push(
                qb.iter()
                    .map(|&q| ta.apply(add(rot(psi, sub(q, pivot)), pivot)))
                    .collect::<Vec<_>>(),
            );
        }
        let d = PairData {
            qa: &qa,
            xa: &xa,
            qb: &qb,
            xb: &xb,
        };
        let local: Vec<[f64; 4]> = (0..frames)
            .map(|t| [0.05 * t as f64, 2.0 * t as f64, 0.0, 0.1 * t as f64])
            .collect();
        let f = fit_model(PairModel::Revolute, &d, local, [1.0, 0.0, 1.0, 0.0], 100);
        assert!(f.rss < 1e-12, "{}", f.rss);
        assert!(
            (f.global[2] - pivot[0]).abs() < 1e-6 && (f.global[3] - pivot[1]).abs() < 1e-6,
            "{:?}",
            f.global
        );
    }
}
