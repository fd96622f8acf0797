//! Pyramidal Lucas–Kanade, inverse-compositional form, translation only.
//!
//! For each level, coarse to fine, the template (window of the *previous* frame around the feature,
//! its Scharr gradients, and the 2x2 spatial gradient matrix `H = sum grad grad^T`) is interpolated
//! once; each iteration then only samples the window of the *next* frame at the current estimate and
//! accumulates four sums (Baker & Matthews' inverse compositional algorithm: the Hessian does not
//! change within a level). All pixels of a window share one sub-pixel offset, so bilinear
//! interpolation uses constant weights and rows are read as plain slices (AVX2/SSE2 kernels in
//! [`crate::simd`]).
//!
//! With illumination compensation on, the residual is `g (I - mean I) - (T - mean T)` with the gain
//! `g = sd(T) / sd(I)` (clamped), i.e. gain and bias of the next window are matched to the template
//! before comparing; the four sums are enough to compute it in the same single pass.
//!
//! Pixels of the template outside the previous image are masked out. At the finest level, when the
//! window in the next image is cut by that image's edge, the iteration (and the final residual)
//! also masks the pixels that fall outside it, recomputing the template sums for the joint mask, so
//! replicated border pixels do not pull the final estimate.
//!
//! Cost (the tracker's time goes here): a template is one pass of bilinear lerps down each 8-column
//! block of the patch, one fused pass for the Scharr filter, the copy and the masks, and one pass
//! for its nine sums; an iteration is one pass that interpolates and accumulates four sums, two
//! rows at a time into two sets of accumulators. The number of iterations is kept down by the step
//! length control of [`iterate`] and by a looser tolerance on the coarse levels
//! ([`COARSE_EPSILON_PX`]); the finest level still iterates to the tracker's epsilon. The masks of a
//! window inside the image are written once and kept; only windows cut by the image's edge take
//! the masked path.

use crate::pyramid::{Level, Pyramid};
use crate::simd;
use crate::simd::LANES;

/// Iterations on levels above the finest stop when the update is below this many pixels of that
/// level (or below the tracker's epsilon if that is larger). A coarse level only gives the next
/// one its starting point, within a small fraction of that level's reach (a few pixels); iterating
/// it to 0.01 px costs steps and changes nothing at the finest level, which iterates to the
/// tracker's epsilon.
pub(crate) const COARSE_EPSILON_PX: f32 = 0.05;
/// Smallest factor the step length control may apply to a Gauss–Newton step (see [`iterate`]).
const MIN_STEP_SCALE: f32 = 0.5;
/// OpenCV's fixed-point scale of the spatial gradient matrix (its derivatives are 32 x the gradient
/// and its sums are scaled by 2^-20): the minimum eigenvalue is compared as `lambda_min / (1024 area)`.
const OPENCV_EIG_SCALE: f64 = 1024.0;

/// Row length of the window buffers: the window rounded up to whole lanes.
pub(crate) fn padded_width(win: usize) -> usize {
    win.div_ceil(LANES) * LANES
}

/// Border the pyramid needs so every window the tracker reads lies in the padded buffers.
pub(crate) fn pad_for(win: usize) -> usize {
    simd::patch_width(padded_width(win)) + 2
}

/// Settings of one Lucas–Kanade run.
#[derive(Clone, Copy, Debug)]
pub(crate) struct LkConfig {
    pub max_iterations: u32,
    pub epsilon: f32,
    pub min_eig: f32,
    pub gain_bias: bool,
    pub max_gain: f32,
    /// Variance of the frames' pixel noise at the finest level, grey levels squared (0: none), for
    /// the noise allowance of the correlation ([`noise_corrected`]).
    pub noise_var: f32,
    /// The tracker's least correlation: the noise correction (which never lowers a correlation)
    /// is only worked out for correlations below it, where it can change the test's outcome.
    pub min_correlation: f32,
}

/// Scratch buffers of one tracking window (one per thread).
#[derive(Clone, Debug)]
pub(crate) struct Window {
    win: usize,
    hw: usize,
    wp: usize,
    t: Vec<f32>,
    gx: Vec<f32>,
    gy: Vec<f32>,
    m: Vec<f32>,
    colmask: Vec<f32>,
    rowmask: Vec<f32>,
    /// `colmask` and `rowmask` are those of a cut window (else of a window inside the image).
    masks_cut: bool,
    /// `m` holds the mask of a window inside the image.
    m_uncut: bool,
    /// Columns of the next frame's window inside that frame (the masked path).
    colin: Vec<f32>,
    patch: Vec<f32>,
    scratch: Vec<f32>,
    buf: Vec<f32>,
    /// The finest level's template of the last `track_point` (for the rigid refinement).
    level0: Option<Template>,
    /// `simd::window_stats` of `buf` against the template about its mean, when the residual test
    /// sampled `buf` inside the image (the rigid refinement's first iteration needs the same).
    sampled_stats: Option<[f32; 3]>,
}

impl Window {
    pub fn new(win: usize) -> Self {
        let wp = padded_width(win);
        let n = wp * win;
        Window {
            win,
            hw: win / 2,
            wp,
            t: vec![0.0; n],
            gx: vec![0.0; n],
            gy: vec![0.0; n],
            m: vec![0.0; n],
            colmask: vec![0.0; wp],
            rowmask: vec![0.0; win],
            // Forces the first template to write the masks.
            masks_cut: true,
            m_uncut: false,
            colin: vec![0.0; wp],
            patch: vec![0.0; simd::patch_width(wp) * (win + 2)],
            scratch: vec![0.0; 2 * wp * (win + 2)],
            buf: vec![0.0; n],
            level0: None,
            sampled_stats: None,
        }
    }

    /// Window side, half side, padded row length.
    pub fn dims(&self) -> (usize, usize, usize) {
        (self.win, self.hw, self.wp)
    }

    /// The finest level's template of the last `track_point`, if it got there.
    pub fn level0(&self) -> Option<&Template> {
        self.level0.as_ref()
    }

    /// Template intensities and mask, and the next frame's window last sampled (each
    /// `win * wp`, row-major).
    pub fn buffers(&self) -> WindowBuffers<'_> {
        WindowBuffers {
            t: &self.t,
            m: &self.m,
            sampled: &self.buf,
        }
    }

    /// [`simd::window_stats`] of the window last sampled into the buffers' `sampled` against the
    /// template, about the template's mean, when the residual test left them.
    pub fn sampled_stats(&self) -> Option<[f32; 3]> {
        self.sampled_stats
    }

    /// The template's interpolated patch (the window and one pixel around it, rows
    /// `simd::patch_width(wp)` apart).
    pub fn patch(&self) -> &[f32] {
        &self.patch
    }
}

/// Views of a [`Window`]'s buffers (see [`Window::buffers`]).
pub(crate) struct WindowBuffers<'a> {
    pub t: &'a [f32],
    pub m: &'a [f32],
    pub sampled: &'a [f32],
}

/// What one level's template gives the iterations.
#[derive(Clone, Copy, Debug, Default)]
pub(crate) struct Template {
    /// Pixels of the window inside the image.
    n: f32,
    mean: f32,
    sd: f32,
    /// Intensity subtracted from the next window's samples before summing (near the template's
    /// mean, so sums of faint textures on a bright background keep their precision).
    offset: f32,
    sgx: f32,
    sgy: f32,
    /// `sum gx (T - mean)`, `sum gy (T - mean)`.
    sgxt: f32,
    sgyt: f32,
    i11: f32,
    i12: f32,
    i22: f32,
    /// Variance of the interpolated window's noise relative to a pixel's
    /// ([`bilinear_noise_factor`] of the window's sub-pixel offset).
    noise_factor: f32,
    /// Minimum eigenvalue of `H`, normalised as OpenCV's `minEigThreshold`.
    pub min_eig: f32,
    /// `H` is invertible.
    pub invertible: bool,
}

impl Template {
    /// Mean intensity over the pixels inside.
    pub fn mean(&self) -> f32 {
        self.mean
    }
    /// Standard deviation of the intensity over the pixels inside.
    pub fn sd(&self) -> f32 {
        self.sd
    }
    /// Pixels inside.
    pub fn count(&self) -> f32 {
        self.n
    }

    /// From the sums, about `c` (which becomes the offset), of `u = T - c` over the `n` pixels
    /// inside: `[sum m u, sum m u^2, sum gx, sum gy, sum gx u, sum gy u, sum gx^2, sum gx gy,
    /// sum gy^2]`; `None` when no pixel is inside.
    fn from_sums(n: f64, c: f64, u: [f64; 9], area: f64) -> Option<Template> {
        if n < 1.0 {
            return None;
        }
        let mu = u[0] / n;
        let var = (u[1] / n - mu * mu).max(0.0);
        let (h11, h12, h22) = (u[6], u[7], u[8]);
        let (det, invertible, min_eig) = eigen_test(h11, h12, h22, area);
        let (i11, i12, i22) = if invertible {
            (h22 / det, -h12 / det, h11 / det)
        } else {
            (0.0, 0.0, 0.0)
        };
        Some(Template {
            n: n as f32,
            mean: (c + mu) as f32,
            sd: var.sqrt() as f32,
            offset: c as f32,
            sgx: u[2] as f32,
            sgy: u[3] as f32,
            sgxt: (u[4] - mu * u[2]) as f32,
            sgyt: (u[5] - mu * u[3]) as f32,
            i11: i11 as f32,
            i12: i12 as f32,
            i22: i22 as f32,
            noise_factor: 1.0,
            min_eig,
            invertible,
        })
    }
}

/// The gradient matrix `[h11 h12; h12 h22]` of a window of `area` pixels: its determinant, whether
/// it is invertible as OpenCV decides (D >= FLT_EPSILON in its units, H / 1024), and its smaller
/// eigenvalue normalised as OpenCV's `minEigThreshold` (0 when not finite).
fn eigen_test(h11: f64, h12: f64, h22: f64, area: f64) -> (f64, bool, f32) {
    let lmin = (h11 + h22 - ((h11 - h22) * (h11 - h22) + 4.0 * h12 * h12).sqrt()) * 0.5;
    let det = h11 * h22 - h12 * h12;
    let invertible =
        det.is_finite() && det / (OPENCV_EIG_SCALE * OPENCV_EIG_SCALE) >= f32::EPSILON as f64;
    let min_eig = lmin / (OPENCV_EIG_SCALE * area);
    (
        det,
        invertible,
        if min_eig.is_finite() {
            min_eig as f32
        } else {
            0.0
        },
    )
}

/// Start index of the window around `q` in the padded buffers, and the sub-pixel offsets; `None`
/// when the window, grown by `margin` pixels on the left, top and bottom and `right` on the right,
/// would leave the buffers (or `q` is not finite).
#[inline]
fn origin(
    level: &Level,
    q: [f32; 2],
    hw: usize,
    wp: usize,
    win: usize,
    margin: usize,
    right: usize,
) -> Option<(usize, f32, f32)> {
    if !(q[0].is_finite() && q[1].is_finite()) {
        return None;
    }
    if q[0].abs() > 1e6 || q[1].abs() > 1e6 {
        return None;
    }
    let (fx, fy) = (floor(q[0]), floor(q[1]));
    let bx = fx - hw as f32 + level.pad as f32;
    let by = fy - hw as f32 + level.pad as f32;
    let m = margin as f32;
    if bx < m
        || by < m
        || bx + (wp + 1 + right) as f32 > level.stride as f32
        || by + (win + 1) as f32 + m > level.rows as f32
    {
        return None;
    }
    Some((
        by as usize * level.stride + bx as usize,
        q[0] - fx,
        q[1] - fy,
    ))
}

/// `x.floor()` without a libm call (SSE2 has no rounding instruction); exact for |x| < 2^23, and
/// callers reject anything far outside the image anyway.
#[inline]
fn floor(x: f32) -> f32 {
    let t = (x as i32) as f32;
    if t > x {
        t - 1.0
    } else {
        t
    }
}

/// Whether the window around `q` reaches outside the image of `level`.
#[inline]
fn is_cut(level: &Level, q: [f32; 2], hw: usize) -> bool {
    let h = hw as f32;
    q[0] - h < 0.0
        || q[1] - h < 0.0
        || q[0] + h > (level.w - 1) as f32
        || q[1] + h > (level.h - 1) as f32
}

/// 1 for window columns (rows) whose pixel at `start + c` lies in `[0, max]`.
#[inline]
fn inside(start: f32, c: usize, max: f32) -> f32 {
    let x = start + c as f32;
    if x >= 0.0 && x <= max {
        1.0
    } else {
        0.0
    }
}

impl Window {
    /// The column and row masks of the window around `p` in `level` (`cut`: it reaches outside
    /// the image). The masks of a window inside the image are the same every time: written only
    /// when the last window was cut (most windows are not).
    fn write_masks(&mut self, level: &Level, p: [f32; 2], cut: bool) {
        if !(cut || self.masks_cut) {
            return;
        }
        let (xmax, ymax) = ((level.w - 1) as f32, (level.h - 1) as f32);
        let (x0, y0) = (p[0] - self.hw as f32, p[1] - self.hw as f32);
        let win = self.win;
        for (c, cm) in self.colmask.iter_mut().enumerate() {
            *cm = if c < win && (!cut || inside(x0, c, xmax) > 0.0) {
                1.0
            } else {
                0.0
            };
        }
        for (r, rm) in self.rowmask.iter_mut().enumerate() {
            *rm = if !cut || inside(y0, r, ymax) > 0.0 {
                1.0
            } else {
                0.0
            };
        }
        self.masks_cut = cut;
    }
}

/// Interpolate the template window around `p` (level coordinates): intensities, Scharr gradients
/// and a mask of the pixels inside the image; and its sums.
pub(crate) fn build_template(level: &Level, p: [f32; 2], w: &mut Window) -> Option<Template> {
    let (hw, wp, win) = (w.hw, w.wp, w.win);
    // The patch is the window grown by one pixel on every side for the derivatives, and read up to
    // the patch width on the right.
    let (base, ax, ay) = origin(level, p, hw, wp, win, 1, simd::patch_width(wp) - wp)?;
    let s = level.stride;
    let cut = is_cut(level, p, hw);
    w.write_masks(level, p, cut);
    // The mask of a window inside the image stays in `w.m` from one such window to the next.
    let uncut = if cut {
        w.m_uncut = false;
        simd::UncutMasks::No
    } else if w.m_uncut {
        simd::UncutMasks::MaskWritten
    } else {
        w.m_uncut = true;
        simd::UncutMasks::WriteMask
    };
    let (cols_in, rows_in) = if cut {
        (
            w.colmask.iter().filter(|&&v| v > 0.0).count(),
            w.rowmask.iter().filter(|&&v| v > 0.0).count(),
        )
    } else {
        (win, win)
    };
    let (c0, u) = simd::fill_template(
        &level.img,
        base - s - 1,
        s,
        win,
        wp,
        [ax, ay],
        &w.colmask,
        &w.rowmask,
        uncut,
        &mut w.patch,
        &mut w.scratch,
        &mut w.t,
        &mut w.gx,
        &mut w.gy,
        &mut w.m,
    )?;
    // Sums are about the centre pixel's value (no loss of precision for faint textures on a bright
    // background).
    Template::from_sums(
        (cols_in * rows_in) as f64,
        c0 as f64,
        u.map(|v| v as f64),
        (win * win) as f64,
    )
    .map(|t| Template {
        noise_factor: bilinear_noise_factor(ax, ay),
        ..t
    })
}

/// Variance of a bilinear interpolation of independent pixel noise at sub-pixel offset
/// `(ax, ay)`, relative to one pixel's: `((1 - ax)^2 + ax^2) ((1 - ay)^2 + ay^2)`, from 1 (on a
/// pixel) down to 1/4 (halfway between four).
#[inline]
pub(crate) fn bilinear_noise_factor(ax: f32, ay: f32) -> f32 {
    let f = |a: f32| (1.0 - a) * (1.0 - a) + a * a;
    f(ax) * f(ay)
}

/// Pixels of `v` inside the mask `m` at or above [`crate::rigid::SATURATED`].
#[inline]
fn saturated(v: &[f32], m: &[f32]) -> usize {
    v.iter()
        .zip(m)
        .filter(|&(&x, &k)| x >= crate::rigid::SATURATED && k > 0.0)
        .count()
}

/// Noise variance of a window of `n` pixels, `sat` of them saturated (clipped: no noise left),
/// interpolated with [`bilinear_noise_factor`] `factor`, in frames of pixel noise variance `var`.
#[inline]
fn window_noise(var: f32, factor: f32, n: f32, sat: usize) -> f32 {
    if n > 0.0 {
        var * factor * (1.0 - sat as f32 / n).max(0.0)
    } else {
        0.0
    }
}

/// The correlation `ncc` of two windows of variances `var_t` and `var_i`, each holding independent
/// noise of variance `noise_t`, `noise_i`, corrected for what the noise takes off it (Spearman's
/// correction for attenuation): `ncc / sqrt(r_t r_i)` with the reliabilities
/// `r = 1 - noise / var`. Two noisy views of one texture whose contrast is only a few times the
/// noise correlate well below 1 however well they are aligned (at a standard deviation of twice
/// the noise, `r = 3/4`); the corrected figure is that of the textures. A window at or below the
/// noise level (`r <= 0`, no texture to correct) and a negative correlation are returned as they
/// are: the correction never lowers a correlation. (Saturated pixels hold no noise: a window
/// clipped by a highlight or the lighting drift keeps only its smooth unclipped rim, which
/// correlates well from frame to frame with no texture left to track, so callers count a window's
/// noise over its unsaturated pixels, [`window_noise`].)
#[inline]
pub(crate) fn noise_corrected(ncc: f32, var_t: f32, noise_t: f32, var_i: f32, noise_i: f32) -> f32 {
    let r = (1.0 - noise_t / var_t) * (1.0 - noise_i / var_i);
    if ncc > 0.0 && var_t > noise_t && var_i > noise_i && r.is_finite() && r > 0.0 {
        ncc / r.sqrt()
    } else {
        ncc
    }
}

/// Gain applied to the next window so its contrast matches the template's.
#[inline]
fn gain(tpl: &Template, sd_i: f32, max_gain: f32) -> f32 {
    if sd_i > 1e-3 && tpl.sd.is_finite() {
        (tpl.sd / sd_i).clamp(1.0 / max_gain, max_gain)
    } else {
        max_gain
    }
}

/// `[sum m I, sum m I^2, sum gx I, sum gy I]` over the window of the next frame around `q`,
/// with `I` the intensity less `c0`.
#[inline]
fn sample_sums(level: &Level, q: [f32; 2], w: &Window, c0: f32) -> Option<[f32; 4]> {
    let (base, ax, ay) = origin(level, q, w.hw, w.wp, w.win, 0, 0)?;
    simd::window_sums(
        &level.img,
        base,
        level.stride,
        w.win,
        w.wp,
        [ax, ay],
        c0,
        &w.gx,
        &w.gy,
        &w.m,
    )
}

/// The window of the next frame around `q`, interpolated into `w.buf`, and the mask of its pixels
/// inside that frame times the template's mask, into `joint`.
fn sample_window(level: &Level, q: [f32; 2], w: &mut Window, joint: &mut [f32]) -> Option<()> {
    let (hw, wp, win) = (w.hw, w.wp, w.win);
    let (base, ax, ay) = origin(level, q, hw, wp, win, 0, 0)?;
    simd::sample_window(
        &level.img,
        base,
        level.stride,
        win,
        wp,
        [ax, ay],
        &mut w.buf,
    )?;
    let (xmax, ymax) = ((level.w - 1) as f32, (level.h - 1) as f32);
    let (x0, y0) = (q[0] - hw as f32, q[1] - hw as f32);
    // The next frame's mask is separable: columns inside times rows inside.
    for (c, cm) in w.colin.iter_mut().enumerate() {
        *cm = inside(x0, c, xmax);
    }
    for r in 0..win {
        let o = r * wp;
        let row_in = inside(y0, r, ymax);
        for ((j, &m), &cm) in joint[o..o + wp]
            .iter_mut()
            .zip(&w.m[o..o + wp])
            .zip(&w.colin)
        {
            *j = m * (row_in * cm);
        }
    }
    Some(())
}

/// Template and the four sums (about the template's offset) for a window cut by the next image's
/// edge: only pixels inside both images count. (The path of the few windows at the border.)
fn masked_sums(
    level: &Level,
    q: [f32; 2],
    w: &mut Window,
    joint: &mut Vec<f32>,
    c: f32,
) -> Option<(Template, [f32; 4])> {
    let n_px = w.wp * w.win;
    joint.resize(n_px, 0.0);
    sample_window(level, q, w, joint)?;
    let s = simd::masked_sums(
        &w.t[..n_px],
        &w.gx[..n_px],
        &w.gy[..n_px],
        &w.buf[..n_px],
        &joint[..n_px],
        c,
    );
    let u = [s[1], s[2], s[3], s[4], s[5], s[6], s[7], s[8], s[9]].map(|v| v as f64);
    let tpl = Template::from_sums(s[0] as f64, c as f64, u, (w.win * w.win) as f64)?;
    Some((tpl, [s[10], s[11], s[12], s[13]]))
}

/// Mean absolute residual (after gain and bias compensation when on) and normalised
/// cross-correlation of the level-0 template `tpl` and the next window around `q`, over the pixels
/// inside both images; the correlation is corrected for the frames' noise ([`noise_corrected`],
/// with `cfg.noise_var` scaled by each window's [`bilinear_noise_factor`] and unsaturated share)
/// when it is below `cfg.min_correlation` (above it, it is returned as it is).
fn residual(
    level: &Level,
    q: [f32; 2],
    w: &mut Window,
    tpl: &Template,
    cfg: &LkConfig,
    joint: &mut Vec<f32>,
) -> Option<(f32, f32)> {
    if is_cut(level, q, w.hw) {
        return residual_masked(level, q, w, tpl, cfg, joint);
    }
    let (hw, wp, win) = (w.hw, w.wp, w.win);
    let (base, ax, ay) = origin(level, q, hw, wp, win, 0, 0)?;
    // The samples stay in `w.buf` for the rigid refinement.
    simd::sample_window(
        &level.img,
        base,
        level.stride,
        win,
        wp,
        [ax, ay],
        &mut w.buf,
    )?;
    let n_px = win * wp;
    let mu_t = tpl.mean;
    // Sums of I - mean T: the correlation's numerator is sum m (T - mean T)(I - mean T).
    let [si, sii, sti] = simd::window_stats(&w.buf[..n_px], &w.t[..n_px], &w.m[..n_px], mu_t);
    w.sampled_stats = Some([si, sii, sti]);
    let n = tpl.n as f64;
    let mu = si as f64 / n;
    let sd_i = (sii as f64 / n - mu * mu).max(0.0).sqrt();
    let denom = n * tpl.sd as f64 * sd_i;
    let ncc = if denom > 1e-9 {
        (sti as f64 / denom) as f32
    } else {
        0.0
    };
    let ncc = if cfg.noise_var > 0.0 && ncc < cfg.min_correlation {
        let (t, v, m) = (&w.t[..n_px], &w.buf[..n_px], &w.m[..n_px]);
        noise_corrected(
            ncc,
            tpl.sd * tpl.sd,
            window_noise(cfg.noise_var, tpl.noise_factor, tpl.n, saturated(t, m)),
            (sd_i * sd_i) as f32,
            window_noise(
                cfg.noise_var,
                bilinear_noise_factor(ax, ay),
                tpl.n,
                saturated(v, m),
            ),
        )
    } else {
        ncc
    };
    let mu_i = mu_t + mu as f32;
    let gbb = if cfg.gain_bias {
        [gain(tpl, sd_i as f32, cfg.max_gain), mu_i, mu_t]
    } else {
        [1.0, 0.0, 0.0]
    };
    let err = simd::abs_residual(&w.buf[..n_px], &w.t[..n_px], &w.m[..n_px], gbb);
    Some((err / tpl.n, ncc))
}

/// [`residual`] for a window cut by the next image's edge (the path of the few windows at the
/// border).
fn residual_masked(
    level: &Level,
    q: [f32; 2],
    w: &mut Window,
    tpl: &Template,
    cfg: &LkConfig,
    joint: &mut Vec<f32>,
) -> Option<(f32, f32)> {
    let n_px = w.wp * w.win;
    joint.resize(n_px, 0.0);
    sample_window(level, q, w, joint)?;
    let c = w.t[w.hw * w.wp + w.hw];
    let (t, v, jm) = (&w.t[..n_px], &w.buf[..n_px], &joint[..n_px]);
    let [si, sii, sti] = simd::window_stats(v, t, jm, c).map(|x| x as f64);
    let [st, stt, _] = simd::window_stats(t, t, jm, c).map(|x| x as f64);
    let n = jm.iter().filter(|&&m| m > 0.0).count() as f64;
    if n < 1.0 {
        return None;
    }
    let (mu_t, mu_i) = (st / n, si / n);
    let sd_t = (stt / n - mu_t * mu_t).max(0.0).sqrt();
    let sd_i = (sii / n - mu_i * mu_i).max(0.0).sqrt();
    let denom = n * sd_t * sd_i;
    let ncc = if denom > 1e-9 {
        ((sti - n * mu_t * mu_i) / denom) as f32
    } else {
        0.0
    };
    let (ax, ay) = (q[0] - floor(q[0]), q[1] - floor(q[1]));
    let ncc = if cfg.noise_var > 0.0 && ncc < cfg.min_correlation {
        let nf = n as f32;
        noise_corrected(
            ncc,
            (sd_t * sd_t) as f32,
            window_noise(cfg.noise_var, tpl.noise_factor, nf, saturated(t, jm)),
            (sd_i * sd_i) as f32,
            window_noise(
                cfg.noise_var,
                bilinear_noise_factor(ax, ay),
                nf,
                saturated(v, jm),
            ),
        )
    } else {
        ncc
    };
    let c = c as f64;
    let gbb = if cfg.gain_bias {
        let g = if sd_i > 1e-3 {
            (sd_t / sd_i).clamp(1.0 / cfg.max_gain as f64, cfg.max_gain as f64)
        } else {
            cfg.max_gain as f64
        };
        [g as f32, (mu_i + c) as f32, (mu_t + c) as f32]
    } else {
        [1.0, 0.0, 0.0]
    };
    let err = simd::abs_residual(v, t, jm, gbb);
    Some((err / n as f32, ncc))
}

/// How the iterations at one level ended.
#[derive(Clone, Copy, Debug, PartialEq)]
enum IterEnd {
    Done,
    /// The window left the padded buffers.
    Outside,
    /// The update was not finite.
    NonFinite,
}

/// Iterate at one level; `mask_next`: mask the pixels outside the next image when the window is cut
/// (done at the finest level only: coarse levels only give the starting point, and most of their
/// windows touch the edge of their small images). The finest level stops when the update is below
/// `fine_epsilon` pixels, a coarse one below [`COARSE_EPSILON_PX`].
///
/// Step length: the Scharr gradient of the template underestimates the slope of fine texture (more
/// so on coarse levels, where a blob is a pixel or two across), so the Gauss–Newton step overshoots
/// and the iterations oscillate around the solution, each step about -0.6 times the one before.
/// Two successive steps measure that ratio `rho`; later steps are scaled by `alpha = 1 / (1 - rho)`
/// (kept in `[MIN_STEP_SCALE, 1]`), which lands on the limit of the oscillation. Only the path
/// changes: the iterations still stop where the update vanishes, at the same solution, in fewer
/// steps (OpenCV's "oscillating between two points" rule is the case `rho = -1`).
#[allow(clippy::too_many_arguments)]
fn iterate(
    level: &Level,
    q: &mut [f32; 2],
    tpl: &Template,
    w: &mut Window,
    cfg: &LkConfig,
    joint: &mut Vec<f32>,
    mask_next: bool,
    fine_epsilon: f32,
) -> IterEnd {
    // Coarse levels only have to land within the next level's reach.
    let eps = if mask_next {
        fine_epsilon
    } else {
        cfg.epsilon.max(COARSE_EPSILON_PX)
    };
    let eps2 = eps * eps;
    let mut prev = [0f32; 2];
    let mut prev_raw = [0f32; 2];
    let mut alpha = 1.0f32;
    for it in 0..cfg.max_iterations {
        let (tp, [si, sii, sxi, syi]) = if mask_next && is_cut(level, *q, w.hw) {
            match masked_sums(level, *q, w, joint, tpl.offset) {
                Some((t, s)) if t.invertible => (t, s),
                Some(_) => return IterEnd::Done,
                None => return IterEnd::Outside,
            }
        } else {
            match sample_sums(level, *q, w, tpl.offset) {
                Some(s) => (*tpl, s),
                None => return IterEnd::Outside,
            }
        };
        // Sums are of I - offset: mu is the mean of I less the offset.
        let mu = si / tp.n;
        let (bx, by) = if cfg.gain_bias {
            let sd = (sii / tp.n - mu * mu).max(0.0).sqrt();
            let g = gain(&tp, sd, cfg.max_gain);
            (
                g * (sxi - mu * tp.sgx) - tp.sgxt,
                g * (syi - mu * tp.sgy) - tp.sgyt,
            )
        } else {
            // sum gx (I - T) = sum gx (I - c) - sum gx (T - mean) - (mean - c) sum gx.
            let dc = tp.mean - tp.offset;
            (sxi - tp.sgxt - dc * tp.sgx, syi - tp.sgyt - dc * tp.sgy)
        };
        let rx = tp.i11 * bx + tp.i12 * by;
        let ry = tp.i12 * bx + tp.i22 * by;
        if !(rx.is_finite() && ry.is_finite()) {
            return IterEnd::NonFinite;
        }
        if it > 0 {
            let n2 = prev_raw[0] * prev_raw[0] + prev_raw[1] * prev_raw[1];
            // Steps below the tolerance are too noisy to measure the ratio.
            if n2 > eps2 {
                let rho = (rx * prev_raw[0] + ry * prev_raw[1]) / n2;
                if rho < 0.0 {
                    alpha = (alpha / (1.0 - rho)).clamp(MIN_STEP_SCALE, 1.0);
                }
            }
        }
        prev_raw = [rx, ry];
        let (dx, dy) = (alpha * rx, alpha * ry);
        q[0] -= dx;
        q[1] -= dy;
        if dx * dx + dy * dy <= eps2 {
            break;
        }
        // Oscillating between two points: settle in the middle (as OpenCV does).
        if it > 0 && (dx + prev[0]).abs() < 0.01 && (dy + prev[1]).abs() < 0.01 {
            q[0] += dx * 0.5;
            q[1] += dy * 0.5;
            break;
        }
        prev = [dx, dy];
    }
    IterEnd::Done
}

/// Result of tracking one point from one pyramid to another.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) enum Lk {
    /// Converged at `pos`, with the level-0 mean absolute residual and correlation (corrected for
    /// the noise, see [`residual`]).
    Found {
        pos: [f32; 2],
        residual: f32,
        ncc: f32,
    },
    /// The window left the image.
    Outside,
    /// The template's spatial gradient matrix is (nearly) singular at the finest level.
    LowTexture,
    /// The iterations produced a non-finite update.
    NonFinite,
}

/// Track `p` (level-0 coordinates in `from`) into `to`, starting from `start` (level-0
/// coordinates in `to`: `p` itself for no motion), on at most `max_levels` levels of the pyramids
/// (at least one), the finest level iterating until its update is below `fine_epsilon` pixels.
/// With `want_residual` the residual and correlation are computed at the end (else reported as 0, 1).
#[allow(clippy::too_many_arguments)]
pub(crate) fn track_point(
    from: &Pyramid,
    to: &Pyramid,
    p: [f32; 2],
    start: [f32; 2],
    cfg: &LkConfig,
    w: &mut Window,
    joint: &mut Vec<f32>,
    want_residual: bool,
    max_levels: usize,
    fine_epsilon: f32,
) -> Lk {
    let n = from.n.min(to.n).min(max_levels).max(1);
    let top = n - 1;
    let scale = 1.0 / (1u32 << top) as f32;
    let mut q = [start[0] * scale, start[1] * scale];
    w.level0 = None;
    w.sampled_stats = None;
    for l in (0..n).rev() {
        if l < top {
            q = [q[0] * 2.0, q[1] * 2.0];
        }
        let s = 1.0 / (1u32 << l) as f32;
        let pl = [p[0] * s, p[1] * s];
        let tpl = match build_template(from.level(l), pl, w) {
            Some(t) if t.invertible && t.min_eig >= cfg.min_eig => t,
            Some(_) if l > 0 => continue,
            Some(_) => return Lk::LowTexture,
            None if l > 0 => continue,
            None => return Lk::Outside,
        };
        match iterate(
            to.level(l),
            &mut q,
            &tpl,
            w,
            cfg,
            joint,
            l == 0,
            fine_epsilon,
        ) {
            IterEnd::Done => {}
            IterEnd::NonFinite => return Lk::NonFinite,
            IterEnd::Outside if l == 0 => return Lk::Outside,
            IterEnd::Outside => {}
        }
        if l == 0 {
            w.level0 = Some(tpl);
            if !want_residual {
                return Lk::Found {
                    pos: q,
                    residual: 0.0,
                    ncc: 1.0,
                };
            }
            return match residual(to.level(0), q, w, &tpl, cfg, joint) {
                Some((residual, ncc)) => Lk::Found {
                    pos: q,
                    residual,
                    ncc,
                },
                None => Lk::Outside,
            };
        }
    }
    Lk::Outside
}

/// Normalised minimum eigenvalue of the window of `level` centred on pixel `(x, y)` (what the
/// tracker will test), or 0 when it cannot be computed.
pub(crate) fn window_min_eig(level: &Level, x: f32, y: f32, w: &mut Window) -> f32 {
    // A window on a pixel inside the image needs only its gradient sums (the detector's case):
    // the same values as the template's (`simd::gradient_moments`), without its patch, values
    // and mask.
    let (hw, wp, win) = (w.hw, w.wp, w.win);
    if let Some((base, 0.0, 0.0)) =
        origin(level, [x, y], hw, wp, win, 1, simd::patch_width(wp) - wp)
    {
        if !is_cut(level, [x, y], hw) {
            w.write_masks(level, [x, y], false);
            let s = level.stride;
            if let Some([h11, h12, h22]) = simd::gradient_moments(
                &level.img,
                base - s - 1,
                s,
                win,
                wp,
                &w.colmask,
                &w.rowmask,
                &mut w.gx,
                &mut w.gy,
            ) {
                let area = (win * win) as f64;
                let (_, invertible, min_eig) = eigen_test(h11 as f64, h12 as f64, h22 as f64, area);
                return if invertible { min_eig } else { 0.0 };
            }
        }
    }
    match build_template(level, [x, y], w) {
        Some(t) if t.invertible => t.min_eig,
        _ => 0.0,
    }
}
