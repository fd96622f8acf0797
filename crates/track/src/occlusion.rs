//! A second chance for a feature whose window is partly covered: robust translational
//! Lucas–Kanade at the finest level.
//!
//! The manipulator's fingertip or arm entering one side of a feature's 21-px window while the
//! point itself stays in view fails the frame tests: a dark occluder over a tenth of a faint
//! texture takes the window's correlation from 0.95 to 0.7, and the least-squares estimate slides
//! towards the occluder's motion, so the forward–backward check fails too. OpenCV keeps such
//! points, dragged; the tracker used to lose them, and with them parts of the links the robot
//! pushes.
//!
//! Here the window is matched again with the pixels that do not follow the point given no weight
//! (iteratively reweighted least squares: Tukey's biweight on the residual, its scale from the
//! median absolute residual, gain and bias matched on the weighted pixels; and no weight within
//! `OUTLIER_MARGIN_PX` of a rejected pixel, so the occluder's blurred outline does not drag the
//! match), from the feature's predicted position, on the finest level. The feature is kept only
//! when most of the window (`MIN_INLIER_SHARE`) and nearly all of its centre
//! (`MIN_CENTRE_INLIER_SHARE`, the appearance monitor's 9x9 patch) still match, the matching
//! pixels correlate as the tracker's correlation test asks, and the same robust match from the
//! new position back to the previous frame returns home (the forward–backward check). A point
//! whose centre is covered has no centre left to match; the appearance monitor still judges every
//! kept feature. The tracker then follows the feature by this match alone while part of its
//! window does not match (`CLEAN_INLIER_SHARE`): the frame-to-frame estimate would follow the
//! occluder as it covers more of the window, and the frame tests, seeing the window match it,
//! would not object.
//!
//! The scalar loops here run only for the few features of a frame whose window is covered.

use crate::lk::{bilinear_noise_factor, noise_corrected};
use crate::pyramid::Level;
use crate::rigid::{MAD_TO_SIGMA, MIN_RESIDUAL_SCALE, ROBUST_C};

/// Least share of the window's pixels that must still match the template (Tukey weight above 0).
/// The robust scale (a median) breaks down at half the window: above 0.5, with a margin.
pub(crate) const MIN_INLIER_SHARE: f32 = 0.6;
/// Share of the window's pixels matching at and above which the window is whole again: a
/// feature is tracked by the robust match until then. (Tukey's weight rejects about 1 pixel in
/// 10^5 of Gaussian noise: a clean window's share is 1 but for a pixel or two.)
pub(crate) const CLEAN_INLIER_SHARE: f32 = 0.98;
/// Least share of the window's centre (`CENTRE_HALF`) that must still match: the point itself is
/// in view.
pub(crate) const MIN_CENTRE_INLIER_SHARE: f32 = 0.9;
/// Pixels within this distance of a pixel that fails the residual test get no weight either
/// (see `dilate_outliers`).
const OUTLIER_MARGIN_PX: usize = 2;
/// Half side of the centre judged by `MIN_CENTRE_INLIER_SHARE`: the appearance monitor's patch.
const CENTRE_HALF: usize = crate::monitor::HW;
/// Farthest the robust match may end from where it started, pixels: the finest level's reach
/// (the start is the feature's predicted position).
const MAX_REACH_PX: f32 = 2.0;
/// Iterations at most; they stop when the update is below the tracker's epsilon.
const ITERATIONS: usize = 20;

/// Buffers reused from feature to feature (one per worker thread).
#[derive(Clone, Debug, Default)]
pub(crate) struct RobustScratch {
    /// Template patch (the window and one pixel around it), its gradients, the next window, the
    /// residuals, the weights and the absolute residuals for the median.
    patch: Vec<f32>,
    t: Vec<f32>,
    gx: Vec<f32>,
    gy: Vec<f32>,
    v: Vec<f32>,
    r: Vec<f32>,
    wt: Vec<f32>,
    abs: Vec<f32>,
    /// The outlier indicator dilated along rows (`dilate_outliers`).
    dilated: Vec<f32>,
}

/// Settings of a robust match.
#[derive(Clone, Copy, Debug)]
pub(crate) struct RobustConfig {
    /// Side of the window (odd).
    pub win: usize,
    /// The finest level's update below which the iterations stop, pixels.
    pub epsilon: f32,
    /// Variance of the frames' pixel noise (0: no correction of the correlation).
    pub noise_var: f32,
}

/// A robust match: where, and how much of the window matched.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct RobustFit {
    /// The point in the next frame (level-0 coordinates).
    pub pos: [f32; 2],
    /// Share of the window's pixels that match (Tukey weight above 0).
    pub inliers: f32,
    /// The same share over the window's centre, counting the margin around a rejected pixel
    /// (`OUTLIER_MARGIN_PX`) as not matching.
    pub centre_inliers: f32,
    /// Correlation of the matching pixels with the template, corrected for the noise.
    pub correlation: f32,
}

impl RobustFit {
    /// Whether the whole window matched (`CLEAN_INLIER_SHARE`): nothing covers it any more.
    pub fn is_clean(&self) -> bool {
        self.inliers >= CLEAN_INLIER_SHARE
    }

    /// Whether the fit passes the tests of a kept feature (correlation at least `min_correlation`).
    pub fn passes(&self, min_correlation: f32) -> bool {
        self.inliers >= MIN_INLIER_SHARE
            && self.centre_inliers >= MIN_CENTRE_INLIER_SHARE
            && self.correlation >= min_correlation
    }
}

/// Bilinear samples of the `cols x rows` grid of `level` whose first sample is at `(x0, y0)`
/// (level coordinates), one pixel apart, into `out`; `None` when a sample would read outside the
/// image itself (not its replicated border).
pub(crate) fn sample_grid(
    level: &Level,
    x0: f32,
    y0: f32,
    cols: usize,
    rows: usize,
    out: &mut Vec<f32>,
) -> Option<()> {
    let (xmax, ymax) = ((level.w - 1) as f32, (level.h - 1) as f32);
    let (x1, y1) = (x0 + (cols - 1) as f32, y0 + (rows - 1) as f32);
    if !(x0 >= 0.0 && y0 >= 0.0 && x1 <= xmax && y1 <= ymax) {
        return None;
    }
    let (fx, fy) = (x0.floor(), y0.floor());
    let (ax, ay) = (x0 - fx, y0 - fy);
    let (bx, by) = (fx as usize + level.pad, fy as usize + level.pad);
    let s = level.stride;
    out.clear();
    for r in 0..rows {
        let row = (by + r) * s + bx;
        for c in 0..cols {
            let i = row + c;
            let img = &level.img;
            let top = img[i] + (img[i + 1] - img[i]) * ax;
            let bottom = img[i + s] + (img[i + s + 1] - img[i + s]) * ax;
            out.push(top + (bottom - top) * ay);
        }
    }
    Some(())
}

/// Tukey weights of the residuals `r` (into `wt`) with the scale from their median absolute
/// value, as the rigid refinement weighs its window (its constants); the scale.
fn tukey_weights(r: &[f32], wt: &mut Vec<f32>, abs: &mut Vec<f32>) -> f32 {
    abs.clear();
    abs.extend(r.iter().map(|x| x.abs()));
    let mid = abs.len() / 2;
    let med = *abs.select_nth_unstable_by(mid, f32::total_cmp).1;
    let c = ROBUST_C * (MAD_TO_SIGMA * med).max(MIN_RESIDUAL_SCALE);
    wt.clear();
    wt.extend(r.iter().map(|&x| {
        let u = x / c;
        if u.abs() < 1.0 {
            let a = 1.0 - u * u;
            a * a
        } else {
            0.0
        }
    }));
    c
}

/// Weighted means and standard deviations of `t` and `v` and their weighted covariance.
fn weighted_stats(t: &[f32], v: &[f32], wt: &[f32]) -> Option<[f64; 5]> {
    let (mut sw, mut st, mut sv) = (0.0f64, 0.0f64, 0.0f64);
    for ((&a, &b), &w) in t.iter().zip(v).zip(wt) {
        sw += w as f64;
        st += (w * a) as f64;
        sv += (w * b) as f64;
    }
    if sw.is_nan() || sw <= 0.0 {
        return None;
    }
    let (mt, mv) = (st / sw, sv / sw);
    let (mut vtt, mut vvv, mut vtv) = (0.0f64, 0.0f64, 0.0f64);
    for ((&a, &b), &w) in t.iter().zip(v).zip(wt) {
        let (da, db, w) = (a as f64 - mt, b as f64 - mv, w as f64);
        vtt += w * da * da;
        vvv += w * db * db;
        vtv += w * da * db;
    }
    Some([mt, mv, (vtt / sw).sqrt(), (vvv / sw).sqrt(), vtv / sw])
}

/// Match the window of `prev` around `p` in `next` from `start` (level-0 coordinates of the
/// finest levels given), robustly; `None` when the window leaves the image, the match has no
/// texture to go by, does not converge within `MAX_REACH_PX` of `start`, or is not finite.
pub(crate) fn robust_match(
    prev: &Level,
    next: &Level,
    p: [f32; 2],
    start: [f32; 2],
    cfg: &RobustConfig,
    s: &mut RobustScratch,
) -> Option<RobustFit> {
    let win = cfg.win;
    let hw = (win / 2) as f32;
    let n = win * win;
    // The template and its central-difference gradients.
    let pw = win + 2;
    sample_grid(prev, p[0] - hw - 1.0, p[1] - hw - 1.0, pw, pw, &mut s.patch)?;
    s.t.clear();
    s.gx.clear();
    s.gy.clear();
    for r in 1..=win {
        for c in 1..=win {
            let i = r * pw + c;
            s.t.push(s.patch[i]);
            s.gx.push(0.5 * (s.patch[i + 1] - s.patch[i - 1]));
            s.gy.push(0.5 * (s.patch[i + pw] - s.patch[i - pw]));
        }
    }
    let mut q = start;
    let mut converged = false;
    for _ in 0..ITERATIONS {
        sample_grid(next, q[0] - hw, q[1] - hw, win, win, &mut s.v)?;
        let (gain, _) = residuals_and_weights(s, win)?;
        // The step: the weighted normal equations of the template's gradients (scaled by the
        // gain) against the residual of the fit.
        let (mut h11, mut h12, mut h22, mut b1, mut b2) = (0.0f64, 0.0f64, 0.0f64, 0.0f64, 0.0f64);
        for i in 0..n {
            let w = s.wt[i] as f64;
            if w <= 0.0 {
                continue;
            }
            let (gx, gy) = (s.gx[i] as f64 * gain, s.gy[i] as f64 * gain);
            let e = s.r[i] as f64;
            h11 += w * gx * gx;
            h12 += w * gx * gy;
            h22 += w * gy * gy;
            b1 += w * gx * e;
            b2 += w * gy * e;
        }
        let det = h11 * h22 - h12 * h12;
        if !(det.is_finite() && det > 1e-9 * (h11 + h22).powi(2).max(1e-30)) {
            return None;
        }
        let dx = ((h22 * b1 - h12 * b2) / det) as f32;
        let dy = ((h11 * b2 - h12 * b1) / det) as f32;
        if !(dx.is_finite() && dy.is_finite()) {
            return None;
        }
        q = [q[0] - dx, q[1] - dy];
        if (q[0] - start[0]).hypot(q[1] - start[1]) > MAX_REACH_PX {
            return None;
        }
        if dx * dx + dy * dy <= cfg.epsilon * cfg.epsilon {
            converged = true;
            break;
        }
    }
    if !converged {
        return None;
    }
    // The tests, at the final position.
    sample_grid(next, q[0] - hw, q[1] - hw, win, win, &mut s.v)?;
    let (_, inliers) = residuals_and_weights(s, win)?;
    let inliers = inliers as f32 / n as f32;
    let h = hw as usize;
    let (lo, hi) = (
        h.saturating_sub(CENTRE_HALF),
        (h + CENTRE_HALF).min(win - 1),
    );
    let mut centre = [0usize; 2];
    for r in lo..=hi {
        for c in lo..=hi {
            centre[0] += 1;
            centre[1] += usize::from(s.wt[r * win + c] > 0.0);
        }
    }
    // The correlation over the matching pixels (each counted once: weighted, the figure would
    // count the residuals' own size).
    for w in s.wt.iter_mut() {
        *w = if *w > 0.0 { 1.0 } else { 0.0 };
    }
    let [_, _, sdt, sdv, cov] = weighted_stats(&s.t, &s.v, &s.wt)?;
    let raw = if sdt * sdv > 1e-9 {
        (cov / (sdt * sdv)) as f32
    } else {
        0.0
    };
    let correlation = if cfg.noise_var > 0.0 {
        let frac = |x: f32| x - x.floor();
        let noise_t = cfg.noise_var * bilinear_noise_factor(frac(p[0]), frac(p[1]));
        let noise_v = cfg.noise_var * bilinear_noise_factor(frac(q[0]), frac(q[1]));
        noise_corrected(
            raw,
            (sdt * sdt) as f32,
            noise_t,
            (sdv * sdv) as f32,
            noise_v,
        )
    } else {
        raw
    };
    Some(RobustFit {
        pos: q,
        inliers,
        centre_inliers: centre[1] as f32 / centre[0].max(1) as f32,
        correlation,
    })
}

/// Residuals of the next window (`s.v`) against the template, gain and bias matched on the
/// weighted pixels, and their weights (into `s.r`, `s.wt`; no weight near a rejected pixel either,
/// `dilate_outliers`); the gain, and how many pixels the residual test alone accepted. It starts
/// from the residual at gain 1 less the median offset, so that an occluder filling part of the
/// window sets neither the gain nor the weights, and is refitted on the weighted pixels twice.
fn residuals_and_weights(s: &mut RobustScratch, win: usize) -> Option<(f64, usize)> {
    s.r.clear();
    s.r.extend(s.v.iter().zip(&s.t).map(|(&v, &t)| v - t));
    s.abs.clear();
    s.abs.extend(s.r.iter().copied());
    let mid = s.abs.len() / 2;
    let offset = *s.abs.select_nth_unstable_by(mid, f32::total_cmp).1;
    s.r.iter_mut().for_each(|x| *x -= offset);
    tukey_weights(&s.r, &mut s.wt, &mut s.abs);
    let mut gain = 1.0;
    for _ in 0..2 {
        // The weighted least-squares fit v = gain t + bias; a contrast inverted is no match.
        let [mt, mv, sdt, _, cov] = weighted_stats(&s.t, &s.v, &s.wt)?;
        if sdt.is_nan() || sdt <= 1e-3 {
            return None;
        }
        gain = cov / (sdt * sdt);
        if !(gain > 0.0 && gain.is_finite()) {
            return None;
        }
        let bias = mv - gain * mt;
        s.r.clear();
        s.r.extend(
            s.v.iter()
                .zip(&s.t)
                .map(|(&v, &t)| (v as f64 - gain * t as f64 - bias) as f32),
        );
        tukey_weights(&s.r, &mut s.wt, &mut s.abs);
    }
    let inliers = s.wt.iter().filter(|&&w| w > 0.0).count();
    dilate_outliers(
        &mut s.wt,
        &mut s.abs,
        &mut s.dilated,
        win,
        OUTLIER_MARGIN_PX,
    );
    Some((gain, inliers))
}

/// Give no weight to the pixels within `radius` of a pixel of weight 0 (`scratch` and `rows` are
/// reused buffers). An occluder's outline only partly fails the residual test (its pixels'
/// residuals shrink towards the outline's ends of the blur), and a sliver of it moving a tenth of
/// a pixel per frame, strongly textured as an outline is, would drag the match along.
fn dilate_outliers(
    wt: &mut [f32],
    scratch: &mut Vec<f32>,
    rows: &mut Vec<f32>,
    win: usize,
    radius: usize,
) {
    if radius == 0 {
        return;
    }
    // Separable: rows, then columns, of the outlier indicator.
    scratch.clear();
    scratch.extend(wt.iter().map(|&w| if w > 0.0 { 0.0 } else { 1.0 }));
    rows.clear();
    rows.resize(wt.len(), 0.0);
    for r in 0..win {
        for c in 0..win {
            let (lo, hi) = (c.saturating_sub(radius), (c + radius).min(win - 1));
            rows[r * win + c] = (lo..=hi).map(|k| scratch[r * win + k]).fold(0.0, f32::max);
        }
    }
    for r in 0..win {
        let (lo, hi) = (r.saturating_sub(radius), (r + radius).min(win - 1));
        for c in 0..win {
            if (lo..=hi).any(|k| rows[k * win + c] > 0.0) {
                wt[r * win + c] = 0.0;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::pyramid::Pyramid;
    use crate::synth::BlobTexture;
    use crate::GrayImage;

    fn level(img: &GrayImage) -> Pyramid {
        let mut p = Pyramid::default();
        p.build(img, 0, 32);
        p
    }

    /// `img` with a dark disc of radius `r` about `(cx, cy)`.
    fn with_disc(mut img: GrayImage, cx: f32, cy: f32, r: f32) -> GrayImage {
        for y in 0..img.height() {
            for x in 0..img.width() {
                if (x as f32 - cx).hypot(y as f32 - cy) < r {
                    img.set(x, y, 20.0);
                }
            }
        }
        img
    }

    /// The robust match of the point (50, 50) of `a` in `b`, from no motion.
    fn match_centre(a: &GrayImage, b: &GrayImage) -> Option<RobustFit> {
        let (pa, pb) = (level(a), level(b));
        let cfg = RobustConfig {
            win: 21,
            epsilon: 0.01,
            noise_var: 0.0,
        };
        let mut s = RobustScratch::default();
        robust_match(
            pa.level(0),
            pb.level(0),
            [50.0, 50.0],
            [50.0, 50.0],
            &cfg,
            &mut s,
        )
    }

    /// A textured board moved by (0.6, -0.4) px, a dark disc covering the right side of one
    /// feature's window but not its centre: the robust match finds the motion and keeps the
    /// point.
    #[test]
    fn a_window_partly_covered_by_a_dark_disc_is_matched_on_the_rest() {
        let tex = BlobTexture::new(3, -20.0, -20.0, 140.0, 140.0, 40.0, 90.0);
        let (dx, dy) = (0.6f32, -0.4f32);
        let a = tex.render(100, 100, |x, y| (x, y));
        // The disc: centre 15 px right of the point (50, 50), radius 8 (covers the window's
        // right side, x in 57..60, and, with its margin, none of the centre 9x9).
        let b = with_disc(
            tex.render(100, 100, |x, y| (x - dx, y - dy)),
            65.0,
            50.0,
            8.0,
        );
        let fit = match_centre(&a, &b).expect("a match");
        assert!(
            (fit.pos[0] - 50.0 - dx).abs() < 0.05 && (fit.pos[1] - 50.0 - dy).abs() < 0.05,
            "{fit:?}"
        );
        assert!(fit.passes(0.8), "{fit:?}");
        assert!(
            fit.inliers < 0.95,
            "the disc's pixels are outliers: {fit:?}"
        );
    }

    /// A disc over the point's centre: the match is refused.
    #[test]
    fn a_covered_centre_is_refused() {
        let tex = BlobTexture::new(3, -20.0, -20.0, 140.0, 140.0, 40.0, 90.0);
        let a = tex.render(100, 100, |x, y| (x, y));
        let b = with_disc(a.clone(), 52.0, 50.0, 6.0);
        let fit = match_centre(&a, &b);
        assert!(!fit.is_some_and(|f| f.passes(0.8)), "{fit:?}");
    }
}
