//! Rotation-aware refinement of a tracked point at the finest level.
//!
//! Translational Lucas–Kanade estimates the shift of the window's texture as a whole. When the
//! surface turns, that shift is the motion of the texture's gradient-weighted centre, not of the
//! feature point: the point slides by (rotation × its offset from that centre) every frame, and on
//! a link turning 30° over a push this accumulates to pixels (OpenCV shows the same drift). After
//! the pyramidal translational estimate, this module fits a rigid warp `x ↦ R(θ)x + t` of the
//! window (inverse compositional Gauss–Newton, Baker & Matthews 2004, with the template's gain
//! and bias matched each iteration), so the point itself is tracked. The fit is iteratively
//! reweighted (Tukey's biweight; saturated pixels excluded), so the part of a window that does not
//! move with the point -- a specular highlight fixed in the image, the manipulator's edge, the
//! table behind a thin link -- does not drag it.
//!
//! Cost: the template, its Scharr gradients and its statistics are those the translational pass
//! interpolated at the finest level (still in the [`Window`]), and the first iteration, at the
//! translational estimate and no rotation, uses the window the residual test sampled there and
//! that test's sums of it; each further iteration samples the rotated window once (AVX2 gathers),
//! and the passes over the window (statistics, residual, the robust scale's median keys in the
//! first iteration only, weighted normal equations) are vector kernels in [`crate::simd`]. Nothing
//! is allocated per feature.

use crate::lk::Window;
use crate::pyramid::Level;
use crate::simd;

/// A feature whose translational estimate moved less than this (pixels) is not refined.
pub(crate) const STILL_PX: f32 = 0.05;
/// Iterations of the refinement.
pub(crate) const RIGID_ITERATIONS: usize = 6;
/// The refinement may move the translational estimate by at most this many pixels; more means it
/// locked onto something else and is discarded.
pub(crate) const RIGID_MAX_CORRECTION_PX: f32 = 1.5;
/// Largest rotation (radians) the refinement may report between two frames; more means it locked
/// onto something else and is discarded.
const RIGID_MAX_TURN: f32 = 0.5;
/// Tukey's biweight constant (95% efficiency under Gaussian noise), in units of the residual's
/// robust scale.
pub(crate) const ROBUST_C: f32 = 4.685;
/// Median absolute deviation to standard deviation under Gaussian noise.
pub(crate) const MAD_TO_SIGMA: f32 = 1.4826;
/// Floor of the residual scale (grey levels), so a perfect match does not reject sensor noise.
pub(crate) const MIN_RESIDUAL_SCALE: f32 = 1.0;
/// Grey level at or above which a pixel is saturated.
pub(crate) const SATURATED: f32 = 254.0;
/// Stop when the update moves the window's corners by less than this (pixels).
const EPS_PX: f32 = 0.01;
/// Least fraction of the window's pixels that must keep a weight (the rest being outliers or
/// saturated) for the fit to be trusted.
const MIN_INLIER_WEIGHT: f64 = 0.3;
/// Least standard deviation (grey levels) of the template and of the sampled window: below it the
/// gain cannot be matched.
const MIN_SD: f32 = 1e-3;

/// Scratch buffers reused across features.
#[derive(Default, Clone)]
pub(crate) struct RigidScratch {
    /// Samples of the next frame under the current warp.
    v: Vec<f32>,
    /// Residuals (0 outside the window).
    r: Vec<f32>,
    /// Median keys of the absolute residuals (`simd::median_key`).
    key: Vec<i16>,
    /// The template's central-difference gradients, and the Jacobian's rotation column.
    gx: Vec<f32>,
    gy: Vec<f32>,
    gt: Vec<f32>,
}

/// Refine `q` (the translational estimate in `next` of the point `p` of `prev`) with a rigid warp.
/// `w` holds the finest level's template at `p` (and, in `w.buf`, the window of `next` sampled at
/// `q`), as `lk::track_point` leaves it. Returns the refined position and the window's turn
/// (radians, image frame), or `None` when the refinement is not trustworthy (then the caller keeps
/// `q`).
pub(crate) fn refine(
    prev: &Level,
    next: &Level,
    p: [f32; 2],
    q: [f32; 2],
    w: &Window,
    s: &mut RigidScratch,
) -> Option<([f32; 2], f32)> {
    let (win, hw, wp) = w.dims();
    // Windows cut by the image edge would compare replicated border pixels: keep the
    // translational estimate there.
    let m = hw as f32 + 2.0;
    let inside = |l: &Level, c: [f32; 2]| {
        c[0] >= m && c[1] >= m && c[0] <= l.w as f32 - 1.0 - m && c[1] <= l.h as f32 - 1.0 - m
    };
    if !inside(prev, p) || !inside(next, q) {
        return None;
    }
    let tpl = w.level0()?;
    let bufs = w.buffers();
    let (tt, mk, sampled) = (bufs.t, bufs.m, bufs.sampled);
    let np = win * wp;
    // Central differences of the template's patch: the rigid fit's Jacobian. (Scharr's smoothing,
    // right for the translational pass's step, attenuates fine texture and biases this fit a little:
    // endpoint errors on the photograph sequence of scripts/compare_opencv.py are 1-3 % larger.)
    s.gx.resize(np, 0.0);
    s.gy.resize(np, 0.0);
    s.gt.resize(np, 0.0);
    simd::central_gradients(
        w.patch(),
        win,
        wp,
        &mk[..np],
        &mut s.gx,
        &mut s.gy,
        &mut s.gt,
    )?;
    let (gx, gy, gt) = (&s.gx[..], &s.gy[..], &s.gt[..]);
    let (tm, tsd, n) = (tpl.mean(), tpl.sd(), tpl.count());
    // (NaN fails too.)
    if tsd.is_nan() || tsd < MIN_SD || n < 1.0 {
        return None;
    }
    s.v.resize(np, 0.0);
    s.r.resize(np, 0.0);
    // Keys are counted 16 at a time: the padding at the end counts as outside the window.
    s.key.clear();
    s.key.resize(np.div_ceil(16) * 16, simd::MEDIAN_KEY_OUTSIDE);
    let sp = simd::RotSample {
        img: &next.img,
        stride: next.stride,
        pad: next.pad,
        rows: next.rows,
        hw,
        win,
        wp,
    };
    let (mut theta, mut t) = (0.0f32, q);
    let mut scale = None;
    for iteration in 0..RIGID_ITERATIONS {
        // The first iteration is at the translational estimate without rotation: the window the
        // residual test sampled there.
        let v: &[f32] = if iteration == 0 {
            &sampled[..np]
        } else {
            let (sn, cs) = theta.sin_cos();
            sp.sample(t, cs, sn, &mut s.v)?;
            &s.v
        };
        // (The residual test summed the first iteration's window already.)
        let stats = match w.sampled_stats() {
            Some(stats) if iteration == 0 => stats,
            _ => simd::window_stats(v, &tt[..np], &mk[..np], tm),
        };
        let [si, sii, _] = stats;
        let mu = si / n;
        let isd = (sii / n - mu * mu).max(0.0).sqrt();
        if isd.is_nan() || isd < MIN_SD {
            return None;
        }
        let im = tm + mu;
        // Match the window's gain and bias to the template's before comparing.
        let g = tsd / isd;
        // The median keys only for the robust scale, which the first iteration sets.
        let key = scale.is_none().then_some(&mut s.key[..]);
        simd::rigid_residual(v, &tt[..np], &mk[..np], g, im, tm, &mut s.r, key);
        // Robust weights (Tukey's biweight on the residual, its scale from the median absolute
        // residual at the translational estimate, so that the first step is robust already and
        // the second mostly only confirms it): pixels that do not move with the rest of the window
        // -- a highlight fixed in the image, the manipulator's edge, the table behind a link's
        // outline -- stop pulling the estimate. Saturated pixels carry no information at all.
        let c = *scale.get_or_insert_with(|| {
            let med = simd::median_of_keys(&s.key, (n as usize) / 2);
            ROBUST_C * (MAD_TO_SIGMA * med).max(MIN_RESIDUAL_SCALE)
        });
        let inv_c = Some(1.0 / c);
        let sums = simd::rigid_normal(
            &gx[..np],
            &gy[..np],
            &gt[..np],
            &s.r,
            &tt[..np],
            v,
            &mk[..np],
            np,
            inv_c,
            SATURATED,
        );
        let [h00, h01, h02, h11, h12, h22, b0, b1, b2, total] = sums.map(|x| x as f64);
        if total < MIN_INLIER_WEIGHT * n as f64 {
            return None;
        }
        // The normal equations are summed in f32 (a window of a few hundred pixels of 0-255 data)
        // and solved in f64.
        let hm = [[h00, h01, h02], [h01, h11, h12], [h02, h12, h22]];
        let hinv = invert3(hm)?;
        let b = [b0, b1, b2];
        let d = [
            (hinv[0][0] * b[0] + hinv[0][1] * b[1] + hinv[0][2] * b[2]) as f32,
            (hinv[1][0] * b[0] + hinv[1][1] * b[1] + hinv[1][2] * b[2]) as f32,
            (hinv[2][0] * b[0] + hinv[2][1] * b[1] + hinv[2][2] * b[2]) as f32,
        ];
        if !(d[0].is_finite() && d[1].is_finite() && d[2].is_finite()) {
            return None;
        }
        // W <- W ∘ W(d)^-1: θ' = θ - dθ, t' = t - R(θ') dt.
        theta -= d[2];
        let (sn, cs) = theta.sin_cos();
        t = [
            t[0] - (cs * d[0] - sn * d[1]),
            t[1] - (sn * d[0] + cs * d[1]),
        ];
        if iteration > 0 && (d[0] * d[0] + d[1] * d[1]).sqrt() + d[2].abs() * hw as f32 <= EPS_PX {
            break;
        }
    }
    let moved = ((t[0] - q[0]).powi(2) + (t[1] - q[1]).powi(2)).sqrt();
    (moved <= RIGID_MAX_CORRECTION_PX && theta.abs() < RIGID_MAX_TURN).then_some((t, theta))
}

fn invert3(m: [[f64; 3]; 3]) -> Option<[[f64; 3]; 3]> {
    let det = m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1])
        - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0])
        + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0]);
    if !det.is_finite() || det.abs() < 1e-9 {
        return None;
    }
    let inv = 1.0 / det;
    let mut r = [[0.0; 3]; 3];
    r[0][0] = (m[1][1] * m[2][2] - m[1][2] * m[2][1]) * inv;
    r[0][1] = (m[0][2] * m[2][1] - m[0][1] * m[2][2]) * inv;
    r[0][2] = (m[0][1] * m[1][2] - m[0][2] * m[1][1]) * inv;
    r[1][0] = (m[1][2] * m[2][0] - m[1][0] * m[2][2]) * inv;
    r[1][1] = (m[0][0] * m[2][2] - m[0][2] * m[2][0]) * inv;
    r[1][2] = (m[0][2] * m[1][0] - m[0][0] * m[1][2]) * inv;
    r[2][0] = (m[1][0] * m[2][1] - m[1][1] * m[2][0]) * inv;
    r[2][1] = (m[0][1] * m[2][0] - m[0][0] * m[2][1]) * inv;
    r[2][2] = (m[0][0] * m[1][1] - m[0][1] * m[1][0]) * inv;
    Some(r)
}
