//! The inner loops of the tracker: AVX2 + FMA on x86-64 processors that have them (detected at run
//! time), SSE2 on other x86-64 processors (always available there), plain Rust elsewhere; and, on
//! processors with AVX-512F and AVX-512BW, AVX-512 forms of the window kernels ([`avx512`]: a row
//! of the default window in two vectors instead of three, 4-10 % less time per frame on the
//! photograph of `scripts/compare_opencv.py`). Each checks its bounds once, up front, and gives
//! `None` if a caller ever asks for a window outside the buffers. The paths sum in different
//! orders (and the vector paths fuse multiply-adds), so results may differ in the last bits from
//! one kind of processor to another; on one machine they are the same for any number of threads.
//!
//! Bilinear interpolation is written as two lerps, `h = a + ax (b - a)` along each row and
//! `v = h0 + ay (h1 - h0)` between rows, so that a row's horizontal lerp is computed once and used by
//! the two output rows next to it (the AVX2 kernels walk each 8-column block down the window and
//! keep the previous row's lerp in a register).

/// Lanes of the window kernels (one AVX register of `f32`).
pub(crate) const LANES: usize = 8;

/// Environment variable that, set (to anything), makes the tracker use the SSE2 / plain kernels
/// even where AVX2 runs (to compare the paths' results and times; `tests/tracking.rs` runs a few
/// of its accuracy tests again with it set, and with [`NO_AVX512_ENV`]).
pub(crate) const NO_AVX2_ENV: &str = "ARTICULATE_TRACK_NO_AVX2";

/// Environment variable that, set (to anything), makes the tracker use the AVX2 kernels even where
/// AVX-512 runs (to compare the paths' results and times).
pub(crate) const NO_AVX512_ENV: &str = "ARTICULATE_TRACK_NO_AVX512";

#[cfg(target_arch = "x86_64")]
mod avx512;

/// Whether the AVX-512 kernels ([`avx512`]) can run here: AVX-512F and AVX-512BW besides AVX2 and
/// FMA, and neither [`NO_AVX512_ENV`] nor [`NO_AVX2_ENV`] set.
#[inline]
pub(crate) fn avx512() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        static AVX512: std::sync::OnceLock<bool> = std::sync::OnceLock::new();
        *AVX512.get_or_init(|| {
            avx2()
                && std::is_x86_feature_detected!("avx512f")
                && std::is_x86_feature_detected!("avx512bw")
                && std::env::var_os(NO_AVX512_ENV).is_none()
        })
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}

/// Whether the AVX2 + FMA kernels can run here (and are not turned off by [`NO_AVX2_ENV`]).
#[inline]
pub(crate) fn avx2() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        static AVX2: std::sync::OnceLock<bool> = std::sync::OnceLock::new();
        *AVX2.get_or_init(|| {
            std::is_x86_feature_detected!("avx2")
                && std::is_x86_feature_detected!("fma")
                && std::env::var_os(NO_AVX2_ENV).is_none()
        })
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}

/// Width of the template patch buffer: the window and one pixel on each side, rounded up to lanes.
pub(crate) fn patch_width(wp: usize) -> usize {
    wp + 8
}

/// Bilinear weights `[(1-ax)(1-ay), ax(1-ay), (1-ax)ay, ax ay]` of the fractional offsets.
#[inline]
pub(crate) fn weights(frac: [f32; 2]) -> [f32; 4] {
    let [ax, ay] = frac;
    [
        (1.0 - ax) * (1.0 - ay),
        ax * (1.0 - ay),
        (1.0 - ax) * ay,
        ax * ay,
    ]
}

/// What `fill_template` may assume of the masks.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum UncutMasks {
    /// The window is cut by the image's edge: masks as given.
    No,
    /// The window is inside the image (`rowmask` all ones, `colmask` ones on the window's columns
    /// and zeros on the padding), and `m` already holds that mask (from the last template).
    MaskWritten,
    /// The window is inside the image; `m` must be written.
    WriteMask,
}

/// The last three of [`fill_template`]'s sums, `[sum gx^2, sum gx gy, sum gy^2]`, of a window at a
/// whole pixel (`frac = [0, 0]`) inside the image (`rowmask` all ones, `colmask` the window's
/// columns), without the patch, `t` and `m`: the detector's texture test of a corner, which needs
/// no more. The same values to the last bit as [`fill_template`] gives there, on the same kernel
/// set (its patch holds the image's values, the interpolation's weights being 0 and 1; the sums
/// add in the same order); `None` where no vector kernel runs (the caller builds the template).
#[allow(clippy::too_many_arguments)]
pub(crate) fn gradient_moments(
    img: &[f32],
    start: usize,
    stride: usize,
    win: usize,
    wp: usize,
    colmask: &[f32],
    rowmask: &[f32],
    gx: &mut [f32],
    gy: &mut [f32],
) -> Option<[f32; 3]> {
    let pw = patch_width(wp);
    let n = win * wp;
    if wp % LANES != 0
        || start + (win + 2) * stride + pw + 1 > img.len()
        || colmask.len() < wp
        || rowmask.len() < win
        || gx.len() < n
        || gy.len() < n
    {
        return None;
    }
    #[cfg(target_arch = "x86_64")]
    {
        if avx2() {
            let kernel = if avx512() {
                avx512::gradient_moments
            } else {
                avx::gradient_moments
            };
            // SAFETY: AVX2 and FMA are present (checked at run time). The kernel reads
            // `img[start + r * stride + c]` for r < win + 2, c < wp + 2 <= pw, `colmask[..wp]`,
            // `rowmask[..win]`, and writes `gx`, `gy` `[..win wp]`: within the lengths checked
            // above.
            return Some(unsafe {
                kernel(
                    img.as_ptr().add(start),
                    stride,
                    win,
                    wp,
                    colmask.as_ptr(),
                    rowmask.as_ptr(),
                    gx.as_mut_ptr(),
                    gy.as_mut_ptr(),
                )
            });
        }
    }
    None
}

/// Interpolate the template patch and compute the template window: `patch` gets `(win + 2)` rows
/// of `patch_width(wp)` bilinear samples (fractional offsets `frac`) starting at `img[start]`;
/// then for window pixel `(r, c)` (patch pixel `(r + 1, c + 1)`), `t`, the Scharr gradients `gx`,
/// `gy` (times the mask) and the mask `m = rowmask[r] colmask[c]`. Returns the value `c0` of the
/// window's centre pixel and the template's sums about it, with `u = t - c0`: `[sum m u,
/// sum m u^2, sum gx, sum gy, sum gx u, sum gy u, sum gx^2, sum gx gy, sum gy^2]`.
#[allow(clippy::too_many_arguments)]
pub(crate) fn fill_template(
    img: &[f32],
    start: usize,
    stride: usize,
    win: usize,
    wp: usize,
    frac: [f32; 2],
    colmask: &[f32],
    rowmask: &[f32],
    uncut: UncutMasks,
    patch: &mut [f32],
    scratch: &mut [f32],
    t: &mut [f32],
    gx: &mut [f32],
    gy: &mut [f32],
    m: &mut [f32],
) -> Option<(f32, [f32; 9])> {
    let pw = patch_width(wp);
    let n = win * wp;
    if wp % LANES != 0
        || start + (win + 2) * stride + pw + 1 > img.len()
        || patch.len() < (win + 2) * pw
        || scratch.len() < 2 * (win + 2) * wp
        || colmask.len() < wp
        || rowmask.len() < win
        || t.len() < n
        || gx.len() < n
        || gy.len() < n
        || m.len() < n
    {
        return None;
    }
    let hw = win / 2;
    #[cfg(target_arch = "x86_64")]
    {
        if avx2() {
            let kernel = if avx512() {
                avx512::fill_template
            } else {
                avx::fill_template
            };
            // (Where `avx512()` holds, the AVX-512 kernel reads and writes the same elements: its
            // masked lanes are neither read nor written.)
            // SAFETY: AVX2 and FMA are present (checked at run time). The kernel reads
            // `img[start + r * stride + c]` for r <= win + 2, c <= pw, writes and reads
            // `patch[r * pw + c]` for r < win + 2, c < pw + 2 <= pw + 8, reads `colmask[..wp]`,
            // `rowmask[..win]` and writes `t`, `gx`, `gy`, `m` `[..win wp]`: all within the lengths
            // checked above (wp a multiple of 8).
            return Some(unsafe {
                kernel(
                    img.as_ptr().add(start),
                    stride,
                    win,
                    wp,
                    frac,
                    colmask.as_ptr(),
                    rowmask.as_ptr(),
                    uncut,
                    patch.as_mut_ptr(),
                    t.as_mut_ptr(),
                    gx.as_mut_ptr(),
                    gy.as_mut_ptr(),
                    m.as_mut_ptr(),
                )
            });
        }
    }
    fill_template_body(
        img,
        start,
        stride,
        win,
        wp,
        weights(frac),
        colmask,
        rowmask,
        patch,
        scratch,
        t,
        gx,
        gy,
        m,
    );
    let c0 = t[hw * wp + hw];
    Some((c0, template_sums(&t[..n], &gx[..n], &gy[..n], &m[..n], c0)))
}

#[allow(clippy::too_many_arguments)]
fn fill_template_body(
    img: &[f32],
    start: usize,
    s: usize,
    win: usize,
    wp: usize,
    w: [f32; 4],
    colmask: &[f32],
    rowmask: &[f32],
    patch: &mut [f32],
    scratch: &mut [f32],
    t: &mut [f32],
    gx: &mut [f32],
    gy: &mut [f32],
    m: &mut [f32],
) {
    let [w00, w01, w10, w11] = w;
    let pw = patch_width(wp);
    for r in 0..win + 2 {
        let a = start + r * s;
        let (r0, r1) = (&img[a..a + pw + 1], &img[a + s..a + s + pw + 1]);
        let out = &mut patch[r * pw..(r + 1) * pw];
        for (((v, a), b), (c, d)) in out
            .iter_mut()
            .zip(&r0[..pw])
            .zip(&r0[1..])
            .zip(r1[..pw].iter().zip(&r1[1..]))
        {
            *v = w00 * a + w01 * b + w10 * c + w11 * d;
        }
    }
    // Scharr, separably: per patch row the horizontal difference and the [3 10 3] smoothing, then
    // per window row the vertical [3 10 3] smoothing of the first and difference of the second.
    let (dxb, sxb) = scratch.split_at_mut((win + 2) * wp);
    for r in 0..win + 2 {
        let p = &patch[r * pw..r * pw + wp + 2];
        let (dx, sx) = (
            &mut dxb[r * wp..(r + 1) * wp],
            &mut sxb[r * wp..(r + 1) * wp],
        );
        for ((d, s), (a, (b, c))) in dx
            .iter_mut()
            .zip(sx.iter_mut())
            .zip(p[..wp].iter().zip(p[1..wp + 1].iter().zip(&p[2..wp + 2])))
        {
            *d = c - a;
            *s = 3.0 * (a + c) + 10.0 * b;
        }
    }
    const K: f32 = 1.0 / 32.0;
    let cm = &colmask[..wp];
    for r in 0..win {
        let row_in = rowmask[r];
        let mid = &patch[(r + 1) * pw + 1..(r + 1) * pw + 1 + wp];
        let (d0, d1, d2) = (
            &dxb[r * wp..(r + 1) * wp],
            &dxb[(r + 1) * wp..(r + 2) * wp],
            &dxb[(r + 2) * wp..(r + 3) * wp],
        );
        let (s0, s2) = (&sxb[r * wp..(r + 1) * wp], &sxb[(r + 2) * wp..(r + 3) * wp]);
        let o = r * wp;
        let (t, gx, gy, m) = (
            &mut t[o..o + wp],
            &mut gx[o..o + wp],
            &mut gy[o..o + wp],
            &mut m[o..o + wp],
        );
        t.copy_from_slice(mid);
        for c in 0..wp {
            let mk = row_in * cm[c];
            gx[c] = (mk * K) * (3.0 * (d0[c] + d2[c]) + 10.0 * d1[c]);
            gy[c] = (mk * K) * (s2[c] - s0[c]);
            m[c] = mk;
        }
    }
}

/// Over a `win x wp` window whose top-left sample is `img[base]` (rows `stride` apart), with the
/// bilinear fractional offsets `frac`: `[sum m v, sum m v^2, sum gx v, sum gy v]` of the samples
/// less `c0` (`v = sample - c0`; with `c0` near the mean the sums lose no precision). `wp` is a
/// multiple of 8; `gx`, `gy`, `m` hold `win * wp` values, row-major.
#[allow(clippy::too_many_arguments)]
#[inline]
pub(crate) fn window_sums(
    img: &[f32],
    base: usize,
    stride: usize,
    win: usize,
    wp: usize,
    frac: [f32; 2],
    c0: f32,
    gx: &[f32],
    gy: &[f32],
    m: &[f32],
) -> Option<[f32; 4]> {
    let n = win * wp;
    if wp % LANES != 0
        || gx.len() < n
        || gy.len() < n
        || m.len() < n
        || base + win * stride + wp + 1 > img.len()
    {
        return None;
    }
    #[cfg(target_arch = "x86_64")]
    {
        // SAFETY: every load below reads `img[base + r * stride + c + k]` with r <= win,
        // c + k <= wp, and `gx/gy/m[r * wp + c + k]` with r < win, c + k < wp; both were bounds
        // checked above (the AVX-512 kernel's masked lanes are neither read nor written). SSE2 is part
        // of the x86-64 baseline; AVX2, FMA and AVX-512 are checked at run time.
        unsafe {
            let (p, gx, gy, m) = (img.as_ptr().add(base), gx.as_ptr(), gy.as_ptr(), m.as_ptr());
            if avx512() {
                Some(avx512::window_sums(p, stride, win, wp, frac, c0, gx, gy, m))
            } else if avx2() {
                Some(avx::window_sums(p, stride, win, wp, frac, c0, gx, gy, m))
            } else {
                Some(sse::window_sums(
                    p,
                    stride,
                    win,
                    wp,
                    weights(frac),
                    c0,
                    gx,
                    gy,
                    m,
                ))
            }
        }
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        let w = weights(frac);
        let mut acc = [0f32; 4];
        for r in 0..win {
            let r0 = &img[base + r * stride..base + r * stride + wp + 1];
            let r1 = &img[base + (r + 1) * stride..base + (r + 1) * stride + wp + 1];
            for c in 0..wp {
                let v = w[0] * r0[c] + w[1] * r0[c + 1] + w[2] * r1[c] + w[3] * r1[c + 1] - c0;
                let k = r * wp + c;
                let mv = m[k] * v;
                acc[0] += mv;
                acc[1] += mv * v;
                acc[2] += gx[k] * v;
                acc[3] += gy[k] * v;
            }
        }
        Some(acc)
    }
}

/// The bilinear samples (fractional offsets `frac`) of the `win x wp` window whose top-left sample
/// is `img[base]`, into `out` (row-major, `win * wp`).
#[inline]
pub(crate) fn sample_window(
    img: &[f32],
    base: usize,
    stride: usize,
    win: usize,
    wp: usize,
    frac: [f32; 2],
    out: &mut [f32],
) -> Option<()> {
    if wp % LANES != 0 || out.len() < win * wp || base + win * stride + wp + 1 > img.len() {
        return None;
    }
    #[cfg(target_arch = "x86_64")]
    {
        if avx2() {
            let kernel = if avx512() {
                avx512::sample_window
            } else {
                avx::sample_window
            };
            // (Where `avx512()` holds, the AVX-512 kernel reads and writes the same elements: its
            // masked lanes are neither read nor written.)
            // SAFETY: reads `img[base + r * stride + c]` for r <= win, c <= wp and writes
            // `out[..win wp]`, both checked above; AVX2 and FMA are checked at run time.
            unsafe {
                kernel(
                    img.as_ptr().add(base),
                    stride,
                    win,
                    wp,
                    frac,
                    out.as_mut_ptr(),
                )
            };
            return Some(());
        }
    }
    let [w00, w01, w10, w11] = weights(frac);
    for r in 0..win {
        let a = base + r * stride;
        let (r0, r1) = (&img[a..a + wp + 1], &img[a + stride..a + stride + wp + 1]);
        let o = &mut out[r * wp..(r + 1) * wp];
        for c in 0..wp {
            o[c] = w00 * r0[c] + w01 * r0[c + 1] + w10 * r1[c] + w11 * r1[c + 1];
        }
    }
    Some(())
}

/// With `u = v - c`: `[sum m u, sum m u^2, sum m u (t - c)]` over buffers of one length, a multiple
/// of 8 (the moments of a sampled window and its correlation with the template).
pub(crate) fn window_stats(v: &[f32], t: &[f32], m: &[f32], c: f32) -> [f32; 3] {
    let n = v.len().min(t.len()).min(m.len()) / LANES * LANES;
    #[cfg(target_arch = "x86_64")]
    {
        if avx2() {
            let kernel = if avx512() {
                avx512::window_stats
            } else {
                avx::window_stats
            };
            // (Where `avx512()` holds, the AVX-512 kernel reads and writes the same elements: its
            // masked lanes are neither read nor written.)
            // SAFETY: the three buffers hold at least n values (n a multiple of 8); AVX2 and FMA
            // are checked at run time.
            return unsafe { kernel(v.as_ptr(), t.as_ptr(), m.as_ptr(), n, c) };
        }
    }
    let (mut s, mut ss, mut st) = (0f32, 0f32, 0f32);
    for k in 0..n {
        let u = v[k] - c;
        let mu = m[k] * u;
        s += mu;
        ss += mu * u;
        st += mu * (t[k] - c);
    }
    [s, ss, st]
}

/// `sum m |g (v - bi) - (t - bt)|` over buffers of one length, a multiple of 8 (sampled window `v`,
/// template `t`, mask `m`; `gbb = [g, bi, bt]`).
pub(crate) fn abs_residual(v: &[f32], t: &[f32], m: &[f32], gbb: [f32; 3]) -> f32 {
    let n = v.len().min(t.len()).min(m.len()) / LANES * LANES;
    #[cfg(target_arch = "x86_64")]
    {
        if avx2() {
            let kernel = if avx512() {
                avx512::abs_residual
            } else {
                avx::abs_residual
            };
            // (Where `avx512()` holds, the AVX-512 kernel reads and writes the same elements: its
            // masked lanes are neither read nor written.)
            // SAFETY: as in `window_stats`.
            return unsafe { kernel(v.as_ptr(), t.as_ptr(), m.as_ptr(), n, gbb) };
        }
    }
    let [g, bi, bt] = gbb;
    let mut acc = 0f32;
    for k in 0..n {
        acc += m[k] * (g * (v[k] - bi) - (t[k] - bt)).abs();
    }
    acc
}

/// Sums over the pixels of a window with joint mask `jm` (0 or 1), with `u = t - c`,
/// `v = s - c` (`t` the template, `s` the next frame's samples): `[sum jm, sum jm u, sum jm u^2,
/// sum jm gx, sum jm gy, sum jm gx u, sum jm gy u, sum jm gx^2, sum jm gx gy, sum jm gy^2,
/// sum jm v, sum jm v^2, sum jm gx v, sum jm gy v]` over buffers of one length, a multiple of 8.
pub(crate) fn masked_sums(
    t: &[f32],
    gx: &[f32],
    gy: &[f32],
    s: &[f32],
    jm: &[f32],
    c: f32,
) -> [f32; 14] {
    let n = [t.len(), gx.len(), gy.len(), s.len(), jm.len()]
        .into_iter()
        .min()
        .unwrap_or(0)
        / LANES
        * LANES;
    #[cfg(target_arch = "x86_64")]
    {
        if avx2() {
            // SAFETY: the five buffers hold at least n values (n a multiple of 8); AVX2 and FMA
            // are checked at run time.
            return unsafe {
                avx::masked_sums(
                    t.as_ptr(),
                    gx.as_ptr(),
                    gy.as_ptr(),
                    s.as_ptr(),
                    jm.as_ptr(),
                    n,
                    c,
                )
            };
        }
    }
    let mut o = [0f32; 14];
    for k in 0..n {
        let m = jm[k];
        let (u, x, y, v) = (t[k] - c, m * gx[k], m * gy[k], s[k] - c);
        let (mu, mv) = (m * u, m * v);
        o[0] += m;
        o[1] += mu;
        o[2] += mu * u;
        o[3] += x;
        o[4] += y;
        o[5] += x * u;
        o[6] += y * u;
        o[7] += x * x;
        o[8] += x * y;
        o[9] += y * y;
        o[10] += mv;
        o[11] += mv * v;
        o[12] += x * v;
        o[13] += y * v;
    }
    o
}

/// Sums of a template, with `u = t - c0`: `[sum m u, sum m u^2, sum gx, sum gy, sum gx u,
/// sum gy u, sum gx^2, sum gx gy, sum gy^2]` over slices of one length (`gx`, `gy` already masked).
pub(crate) fn template_sums(t: &[f32], gx: &[f32], gy: &[f32], m: &[f32], c0: f32) -> [f32; 9] {
    let mut s = [0f32; 9];
    for (((&t, &x), &y), &m) in t.iter().zip(gx).zip(gy).zip(m) {
        let u = t - c0;
        let mu = m * u;
        s[0] += mu;
        s[1] += mu * u;
        s[2] += x;
        s[3] += y;
        s[4] += x * u;
        s[5] += y * u;
        s[6] += x * x;
        s[7] += x * y;
        s[8] += y * y;
    }
    s
}

/// Samples of a level's padded buffer under a rigid warp of the window (the rigid refinement).
pub(crate) struct RotSample<'a> {
    pub img: &'a [f32],
    pub stride: usize,
    pub pad: usize,
    pub rows: usize,
    pub hw: usize,
    pub win: usize,
    pub wp: usize,
}

impl RotSample<'_> {
    /// Window pixel `(r, c)` (offsets `ox = c - hw`, `oy = r - hw`, `c < wp`) sampled bilinearly at
    /// `t + R ox`, `R` the rotation `[cs -sn; sn cs]`, into `out[r wp + c]`. `None` when the turned
    /// window would leave the padded buffer (or `t` is not finite).
    pub fn sample(&self, t: [f32; 2], cs: f32, sn: f32, out: &mut [f32]) -> Option<()> {
        let (hw, win, wp) = (self.hw, self.win, self.wp);
        if out.len() < win * wp || !(cs.is_finite() && sn.is_finite()) {
            return None;
        }
        // Buffer coordinates of the centre; every sample lies within `reach` of it.
        let (cx, cy) = (t[0] + self.pad as f32, t[1] + self.pad as f32);
        let reach = ((wp - hw) as f32).hypot(hw as f32) + 1.0;
        let ok = |c: f32, len: usize| c - reach >= 0.0 && c + reach + 1.0 < len as f32;
        let cols = self.img.len() / self.stride.max(1);
        if !(ok(cx, self.stride) && ok(cy, self.rows.min(cols))) {
            return None;
        }
        let tb = [cx, cy];
        #[cfg(target_arch = "x86_64")]
        {
            if avx2() {
                let kernel = if avx512() {
                    avx512::rot_sample
                } else {
                    avx::rot_sample
                };
                // (Where `avx512()` holds, the AVX-512 kernel reads and writes the same elements: its
                // masked lanes are neither read nor written.)
                // SAFETY: every sample reads `img[(y0 + dy) stride + x0 + dx]`, dx, dy in {0, 1},
                // with `(x0, y0)` the floor of a point within `reach` of the centre, which the test
                // above keeps in `[0, stride - 2] x [0, rows - 2]`; `out` holds win wp values.
                unsafe {
                    kernel(
                        self.img.as_ptr(),
                        self.stride,
                        tb,
                        cs,
                        sn,
                        hw,
                        win,
                        wp,
                        out.as_mut_ptr(),
                    )
                };
                return Some(());
            }
        }
        let s = self.stride;
        for r in 0..win {
            let oy = r as f32 - hw as f32;
            let (bx, by) = (tb[0] - sn * oy, tb[1] + cs * oy);
            for c in 0..wp {
                let ox = c as f32 - hw as f32;
                let (x, y) = (bx + cs * ox, by + sn * ox);
                let (fx, fy) = (x.floor(), y.floor());
                let (ax, ay) = (x - fx, y - fy);
                let i = fy as usize * s + fx as usize;
                let d = &self.img;
                let top = d[i] + ax * (d[i + 1] - d[i]);
                let bot = d[i + s] + ax * (d[i + s + 1] - d[i + s]);
                out[r * wp + c] = top + ay * (bot - top);
            }
        }
        Some(())
    }
}

/// Residuals of the rigid fit, `r = m (g (v - im) + tm - t)`, into `r`, and, when `key` is given,
/// the median keys of `|r|` into it (see [`median_key`]; [`MEDIAN_KEY_OUTSIDE`] where `m = 0`, so
/// those sort last) for [`median_of_keys`].
#[allow(clippy::too_many_arguments)]
pub(crate) fn rigid_residual(
    v: &[f32],
    t: &[f32],
    m: &[f32],
    g: f32,
    im: f32,
    tm: f32,
    r: &mut [f32],
    mut key: Option<&mut [i16]>,
) {
    let n = v
        .len()
        .min(t.len())
        .min(m.len())
        .min(r.len())
        .min(key.as_ref().map_or(usize::MAX, |k| k.len()))
        / LANES
        * LANES;
    #[cfg(target_arch = "x86_64")]
    {
        if avx2() {
            let kernel = if avx512() {
                avx512::rigid_residual
            } else {
                avx::rigid_residual
            };
            // (Where `avx512()` holds, the AVX-512 kernel reads and writes the same elements: its
            // masked lanes are neither read nor written.)
            // SAFETY: all five buffers hold at least n values (the keys when given); AVX2 and FMA
            // are checked at run time.
            unsafe {
                kernel(
                    v.as_ptr(),
                    t.as_ptr(),
                    m.as_ptr(),
                    n,
                    g,
                    im,
                    tm,
                    r.as_mut_ptr(),
                    key.map_or(std::ptr::null_mut(), |k| k.as_mut_ptr()),
                )
            };
            return;
        }
    }
    for k in 0..n {
        let res = m[k] * (g * (v[k] - im) + tm - t[k]);
        r[k] = res;
        if let Some(key) = key.as_deref_mut() {
            key[k] = if m[k] == 0.0 {
                MEDIAN_KEY_OUTSIDE
            } else {
                median_key(res)
            };
        }
    }
}

/// Key of `|x|` for [`median_of_keys`]: the top 16 bits of its `f32` (exponent and 7 mantissa
/// bits), less `0x8000` so that signed 16-bit order is the order of the values.
#[inline]
pub(crate) fn median_key(x: f32) -> i16 {
    (((x.abs().to_bits() >> 16) as i32) - 0x8000) as i16
}

/// Key of a pixel outside the window (above every value's key).
pub(crate) const MEDIAN_KEY_OUTSIDE: i16 = i16::MAX;

/// The `k`-th smallest (0-based) of the values whose keys ([`median_key`]) are `key`, rounded down
/// to 7 mantissa bits (0.8 %, plenty for a robust scale): a radix search, one counting pass (16
/// keys per AVX2 instruction) per bit of the key.
pub(crate) fn median_of_keys(key: &[i16], k: usize) -> f32 {
    let n = key.len() / 16 * 16;
    let count = |cand: i16| -> usize {
        #[cfg(target_arch = "x86_64")]
        {
            if avx2() {
                // SAFETY: key holds at least n values, n a multiple of 16; AVX2 is checked.
                return unsafe { avx::count_below(key.as_ptr(), n, cand) } as usize;
            }
        }
        key[..n].iter().filter(|&&x| x < cand).count()
    };
    // `ans` is the unsigned key (the signed key plus 0x8000); the search keeps
    // count(keys < ans) <= k and sets each bit, high to low, that keeps it so.
    let mut ans = 0u32;
    for b in (0..16).rev() {
        let cand = ans | (1 << b);
        if count((cand as i32 - 0x8000) as i16) <= k {
            ans = cand;
        }
    }
    f32::from_bits(ans << 16)
}

/// Central differences `(p(x+1) - p(x-1)) / 2` of a template patch (`(win + 2)` rows of
/// `patch_width(wp)`; window pixel `(r, c)` is patch pixel `(r + 1, c + 1)`), times the mask `m`,
/// into `gx`, `gy` (`win * wp`); and the rigid fit's rotation column of the Jacobian,
/// `gt = ox gy - oy gx` (`ox = c - win / 2`, `oy = r - win / 2`), into `gt`.
pub(crate) fn central_gradients(
    patch: &[f32],
    win: usize,
    wp: usize,
    m: &[f32],
    gx: &mut [f32],
    gy: &mut [f32],
    gt: &mut [f32],
) -> Option<()> {
    let pw = patch_width(wp);
    let n = win * wp;
    if wp % LANES != 0
        || patch.len() < (win + 2) * pw
        || m.len() < n
        || gx.len() < n
        || gy.len() < n
        || gt.len() < n
    {
        return None;
    }
    #[cfg(target_arch = "x86_64")]
    {
        if avx2() {
            let kernel = if avx512() {
                avx512::central_gradients
            } else {
                avx::central_gradients
            };
            // (Where `avx512()` holds, the AVX-512 kernel reads and writes the same elements: its
            // masked lanes are neither read nor written.)
            // SAFETY: reads patch rows r <= win + 1 at columns <= wp + 1 < pw, `m[..n]`, writes
            // `gx`, `gy`, `gt` `[..n]`, all checked above; AVX2 and FMA are checked at run time.
            unsafe {
                kernel(
                    patch.as_ptr(),
                    win,
                    wp,
                    m.as_ptr(),
                    gx.as_mut_ptr(),
                    gy.as_mut_ptr(),
                    gt.as_mut_ptr(),
                )
            };
            return Some(());
        }
    }
    let hw = (win / 2) as f32;
    for r in 0..win {
        let oy = r as f32 - hw;
        for c in 0..wp {
            let k = r * wp + c;
            let mid = (r + 1) * pw + c + 1;
            let ox = c as f32 - hw;
            gx[k] = m[k] * (0.5 * (patch[mid + 1] - patch[mid - 1]));
            gy[k] = m[k] * (0.5 * (patch[mid + pw] - patch[mid - pw]));
            // (Not `mul_add`: without FMA, where this loop runs, that is a library call.)
            gt[k] = ox * gy[k] - oy * gx[k];
        }
    }
    Some(())
}

/// Weighted normal equations of the rigid fit over the first `n` values of the window's buffers
/// (a multiple of [`LANES`]; the padding columns have `m = 0`): with the Jacobian
/// `j = [gx, gy, gt]` (`gt` the rotation column, see [`central_gradients`]) and the weight `w = m`
/// (`inv_c = None`) or Tukey's `m (1 - (r / c)^2)^2` (0 beyond `c`), zero where the template or the
/// sample is saturated: `[sum w j0 j0, w j0 j1, w j0 j2, w j1 j1, w j1 j2, w j2 j2, w j0 r,
/// w j1 r, w j2 r, w]`. The buffers are walked as one run of values, not row by row: a row of the
/// default window (24 values) is one and a half AVX-512 vectors.
#[allow(clippy::too_many_arguments)]
pub(crate) fn rigid_normal(
    gx: &[f32],
    gy: &[f32],
    gt: &[f32],
    r: &[f32],
    t: &[f32],
    v: &[f32],
    m: &[f32],
    n: usize,
    inv_c: Option<f32>,
    saturated: f32,
) -> [f32; 10] {
    if n % LANES != 0
        || [
            gx.len(),
            gy.len(),
            gt.len(),
            r.len(),
            t.len(),
            v.len(),
            m.len(),
        ]
        .iter()
        .any(|&l| l < n)
    {
        return [0.0; 10];
    }
    #[cfg(target_arch = "x86_64")]
    {
        if avx2() {
            let kernel = if avx512() {
                avx512::rigid_normal
            } else {
                avx::rigid_normal
            };
            // (Where `avx512()` holds, the AVX-512 kernel reads and writes the same elements: its
            // masked lanes are neither read nor written.)
            // SAFETY: all seven buffers hold at least n values (checked above); AVX2 and FMA
            // are checked at run time.
            return unsafe {
                kernel(
                    gx.as_ptr(),
                    gy.as_ptr(),
                    gt.as_ptr(),
                    r.as_ptr(),
                    t.as_ptr(),
                    v.as_ptr(),
                    m.as_ptr(),
                    n,
                    inv_c,
                    saturated,
                )
            };
        }
    }
    let mut s = [0f32; 10];
    for k in 0..n {
        let mut w = match inv_c {
            Some(ic) => {
                let u = r[k] * ic;
                let a = (1.0 - u * u).max(0.0);
                a * a * m[k]
            }
            None => m[k],
        };
        if t[k] >= saturated || v[k] >= saturated {
            w = 0.0;
        }
        let (x, y, j2) = (gx[k], gy[k], gt[k]);
        let (w0, w1, w2) = (w * x, w * y, w * j2);
        s[0] += w0 * x;
        s[1] += w0 * y;
        s[2] += w0 * j2;
        s[3] += w1 * y;
        s[4] += w1 * j2;
        s[5] += w2 * j2;
        s[6] += w0 * r[k];
        s[7] += w1 * r[k];
        s[8] += w2 * r[k];
        s[9] += w;
    }
    s
}

#[cfg(target_arch = "x86_64")]
mod sse {
    use std::arch::x86_64::*;

    #[inline(always)]
    unsafe fn hsum(v: __m128) -> f32 {
        let mut a = [0f32; 4];
        _mm_storeu_ps(a.as_mut_ptr(), v);
        (a[0] + a[1]) + (a[2] + a[3])
    }

    #[allow(clippy::too_many_arguments)]
    #[inline]
    pub(super) unsafe fn window_sums(
        img: *const f32,
        stride: usize,
        win: usize,
        wp: usize,
        w: [f32; 4],
        c0: f32,
        gx: *const f32,
        gy: *const f32,
        m: *const f32,
    ) -> [f32; 4] {
        let (w0, w1, w2, w3) = (
            _mm_set1_ps(w[0]),
            _mm_set1_ps(w[1]),
            _mm_set1_ps(w[2]),
            _mm_set1_ps(w[3]),
        );
        let c0 = _mm_set1_ps(c0);
        let (mut si, mut sii, mut sx, mut sy) = (
            _mm_setzero_ps(),
            _mm_setzero_ps(),
            _mm_setzero_ps(),
            _mm_setzero_ps(),
        );
        for r in 0..win {
            let p0 = img.add(r * stride);
            let p1 = p0.add(stride);
            let o = r * wp;
            let mut c = 0;
            while c < wp {
                let a = _mm_mul_ps(w0, _mm_loadu_ps(p0.add(c)));
                let b = _mm_mul_ps(w1, _mm_loadu_ps(p0.add(c + 1)));
                let d = _mm_mul_ps(w2, _mm_loadu_ps(p1.add(c)));
                let e = _mm_mul_ps(w3, _mm_loadu_ps(p1.add(c + 1)));
                let v = _mm_sub_ps(_mm_add_ps(_mm_add_ps(a, b), _mm_add_ps(d, e)), c0);
                let mv = _mm_mul_ps(_mm_loadu_ps(m.add(o + c)), v);
                si = _mm_add_ps(si, mv);
                sii = _mm_add_ps(sii, _mm_mul_ps(mv, v));
                sx = _mm_add_ps(sx, _mm_mul_ps(_mm_loadu_ps(gx.add(o + c)), v));
                sy = _mm_add_ps(sy, _mm_mul_ps(_mm_loadu_ps(gy.add(o + c)), v));
                c += 4;
            }
        }
        [hsum(si), hsum(sii), hsum(sx), hsum(sy)]
    }
}

#[cfg(target_arch = "x86_64")]
mod avx {
    use std::arch::x86_64::*;

    /// Horizontal lerp of 8 samples of a row: `a + ax (b - a)` with `a = p[0..8]`, `b = p[1..9]`.
    #[inline(always)]
    unsafe fn hlerp(p: *const f32, ax: __m256) -> __m256 {
        let a = _mm256_loadu_ps(p);
        let b = _mm256_loadu_ps(p.add(1));
        _mm256_fmadd_ps(ax, _mm256_sub_ps(b, a), a)
    }

    #[inline(always)]
    unsafe fn vlerp(h0: __m256, h1: __m256, ay: __m256) -> __m256 {
        _mm256_fmadd_ps(ay, _mm256_sub_ps(h1, h0), h0)
    }

    #[inline(always)]
    unsafe fn hsum(v: __m256) -> f32 {
        let mut a = [0f32; 8];
        _mm256_storeu_ps(a.as_mut_ptr(), v);
        ((a[0] + a[1]) + (a[2] + a[3])) + ((a[4] + a[5]) + (a[6] + a[7]))
    }

    /// The template window's Scharr gradients (times the mask) from `win + 2` rows of `src`
    /// (patch pixel `(r, c)` at `src[r * src_stride + c]`), and, with `VALUES`, its values `t`
    /// and mask `m` (not touched without). `fill_template` and `gradient_moments` share these
    /// lines, so that their gradients are the same bits.
    #[allow(clippy::too_many_arguments)]
    #[inline]
    #[target_feature(enable = "avx2,fma")]
    unsafe fn scharr<const VALUES: bool>(
        src: *const f32,
        src_stride: usize,
        win: usize,
        wp: usize,
        colmask: *const f32,
        rowmask: *const f32,
        uncut: super::UncutMasks,
        t: *mut f32,
        gx: *mut f32,
        gy: *mut f32,
        m: *mut f32,
    ) {
        let (three, ten, k) = (
            _mm256_set1_ps(3.0),
            _mm256_set1_ps(10.0),
            _mm256_set1_ps(1.0 / 32.0),
        );
        // Horizontal difference, [3 10 3] smoothing and centre of patch row `r` at block `cb`.
        let ds = |r: usize, cb: usize| {
            let p = src.add(r * src_stride + cb);
            let (a, b, c) = (
                _mm256_loadu_ps(p),
                _mm256_loadu_ps(p.add(1)),
                _mm256_loadu_ps(p.add(2)),
            );
            (
                _mm256_sub_ps(c, a),
                _mm256_fmadd_ps(three, _mm256_add_ps(a, c), _mm256_mul_ps(ten, b)),
                b,
            )
        };
        let mut cb = 0;
        while cb < wp {
            let (mut d0, mut s0, _) = ds(0, cb);
            let (mut d1, mut s1, mut b1) = ds(1, cb);
            if uncut != super::UncutMasks::No && cb + 8 <= win {
                // Inside the image and the window: the mask is 1 (and already in `m`, or written).
                let write_m = uncut == super::UncutMasks::WriteMask;
                let ones = _mm256_set1_ps(1.0);
                for r in 0..win {
                    let (d2, s2, b2) = ds(r + 2, cb);
                    let sx = _mm256_fmadd_ps(three, _mm256_add_ps(d0, d2), _mm256_mul_ps(ten, d1));
                    let o = r * wp + cb;
                    if VALUES {
                        _mm256_storeu_ps(t.add(o), b1);
                    }
                    _mm256_storeu_ps(gx.add(o), _mm256_mul_ps(k, sx));
                    _mm256_storeu_ps(gy.add(o), _mm256_mul_ps(k, _mm256_sub_ps(s2, s0)));
                    if VALUES && write_m {
                        _mm256_storeu_ps(m.add(o), ones);
                    }
                    (d0, s0, d1, s1, b1) = (d1, s1, d2, s2, b2);
                }
                cb += 8;
                continue;
            }
            let cm = _mm256_loadu_ps(colmask.add(cb));
            for r in 0..win {
                let (d2, s2, b2) = ds(r + 2, cb);
                let mk = _mm256_mul_ps(cm, _mm256_set1_ps(*rowmask.add(r)));
                let mk32 = _mm256_mul_ps(mk, k);
                let sx = _mm256_fmadd_ps(three, _mm256_add_ps(d0, d2), _mm256_mul_ps(ten, d1));
                let o = r * wp + cb;
                _mm256_storeu_ps(gx.add(o), _mm256_mul_ps(mk32, sx));
                _mm256_storeu_ps(gy.add(o), _mm256_mul_ps(mk32, _mm256_sub_ps(s2, s0)));
                if VALUES {
                    _mm256_storeu_ps(t.add(o), b1);
                    _mm256_storeu_ps(m.add(o), mk);
                }
                (d0, s0, d1, s1, b1) = (d1, s1, d2, s2, b2);
            }
            cb += 8;
        }
    }

    /// The template (see `super::fill_template`) in AVX2 + FMA (`wp` a multiple of 8). Patch rows
    /// are `wp + 8` wide: the interpolation writes all of them (reading `img` columns up to
    /// `wp + 8`); the derivatives read patch columns up to `wp + 1`. The Scharr filter, the copy of
    /// the window and the masks are one pass down each 8-column block, with the horizontal
    /// difference and smoothing of the three patch rows involved kept in registers.
    #[allow(clippy::too_many_arguments)]
    #[target_feature(enable = "avx2,fma")]
    pub(super) unsafe fn fill_template(
        img: *const f32,
        stride: usize,
        win: usize,
        wp: usize,
        frac: [f32; 2],
        colmask: *const f32,
        rowmask: *const f32,
        uncut: super::UncutMasks,
        patch: *mut f32,
        t: *mut f32,
        gx: *mut f32,
        gy: *mut f32,
        m: *mut f32,
    ) -> (f32, [f32; 9]) {
        let pw = super::patch_width(wp);
        let (ax, ay) = (_mm256_set1_ps(frac[0]), _mm256_set1_ps(frac[1]));
        // The window's derivatives read patch columns up to win + 1; the columns beyond (read only
        // for the padding lanes, whose mask is 0) are never written, so they keep the zeros of
        // `Window::new` and results do not depend on earlier windows.
        let used = (win + 2).div_ceil(8) * 8;
        let mut cb = 0;
        while cb < used {
            let col = img.add(cb);
            let mut h0 = hlerp(col, ax);
            for r in 0..win + 2 {
                let h1 = hlerp(col.add((r + 1) * stride), ax);
                _mm256_storeu_ps(patch.add(r * pw + cb), vlerp(h0, h1, ay));
                h0 = h1;
            }
            cb += 8;
        }
        let hw = win / 2;
        let c0s = *patch.add((hw + 1) * pw + hw + 1);
        scharr::<true>(patch, pw, win, wp, colmask, rowmask, uncut, t, gx, gy, m);
        // The sums in a second pass over the window just written (in L1): summing in the pass
        // above would need more registers than AVX2 has.
        (c0s, template_sums(t, gx, gy, m, win * wp, c0s))
    }

    /// `super::template_sums` (n a multiple of 8).
    #[target_feature(enable = "avx2,fma")]
    pub(super) unsafe fn template_sums(
        t: *const f32,
        gx: *const f32,
        gy: *const f32,
        m: *const f32,
        n: usize,
        c0: f32,
    ) -> [f32; 9] {
        let mut s = [_mm256_setzero_ps(); 9];
        let c0 = _mm256_set1_ps(c0);
        let mut k = 0;
        while k < n {
            let u = _mm256_sub_ps(_mm256_loadu_ps(t.add(k)), c0);
            let x = _mm256_loadu_ps(gx.add(k));
            let y = _mm256_loadu_ps(gy.add(k));
            let mu = _mm256_mul_ps(_mm256_loadu_ps(m.add(k)), u);
            s[0] = _mm256_add_ps(s[0], mu);
            s[1] = _mm256_fmadd_ps(mu, u, s[1]);
            s[2] = _mm256_add_ps(s[2], x);
            s[3] = _mm256_add_ps(s[3], y);
            s[4] = _mm256_fmadd_ps(x, u, s[4]);
            s[5] = _mm256_fmadd_ps(y, u, s[5]);
            s[6] = _mm256_fmadd_ps(x, x, s[6]);
            s[7] = _mm256_fmadd_ps(x, y, s[7]);
            s[8] = _mm256_fmadd_ps(y, y, s[8]);
            k += 8;
        }
        let mut out = [0f32; 9];
        for (o, v) in out.iter_mut().zip(s) {
            *o = hsum(v);
        }
        out
    }

    /// `super::gradient_moments`: the Scharr filter of [`fill_template`] on the image itself, and
    /// the three sums in `template_sums`' order.
    #[allow(clippy::too_many_arguments)]
    #[target_feature(enable = "avx2,fma")]
    pub(super) unsafe fn gradient_moments(
        img: *const f32,
        stride: usize,
        win: usize,
        wp: usize,
        colmask: *const f32,
        rowmask: *const f32,
        gx: *mut f32,
        gy: *mut f32,
    ) -> [f32; 3] {
        let none = std::ptr::null_mut();
        let uncut = super::UncutMasks::MaskWritten;
        scharr::<false>(
            img, stride, win, wp, colmask, rowmask, uncut, none, gx, gy, none,
        );
        let mut s = [_mm256_setzero_ps(); 3];
        let mut i = 0;
        while i < win * wp {
            let x = _mm256_loadu_ps(gx.add(i));
            let y = _mm256_loadu_ps(gy.add(i));
            s[0] = _mm256_fmadd_ps(x, x, s[0]);
            s[1] = _mm256_fmadd_ps(x, y, s[1]);
            s[2] = _mm256_fmadd_ps(y, y, s[2]);
            i += 8;
        }
        [hsum(s[0]), hsum(s[1]), hsum(s[2])]
    }

    /// `super::window_sums` in AVX2 + FMA: each 8-column block is walked down the window, two rows
    /// at a time into two sets of accumulators (so the additions of one set wait for no other).
    #[allow(clippy::too_many_arguments)]
    #[target_feature(enable = "avx2,fma")]
    pub(super) unsafe fn window_sums(
        img: *const f32,
        stride: usize,
        win: usize,
        wp: usize,
        frac: [f32; 2],
        c0: f32,
        gx: *const f32,
        gy: *const f32,
        m: *const f32,
    ) -> [f32; 4] {
        let (ax, ay) = (_mm256_set1_ps(frac[0]), _mm256_set1_ps(frac[1]));
        let c0 = _mm256_set1_ps(c0);
        let z = _mm256_setzero_ps();
        let (mut a, mut b) = ([z; 4], [z; 4]);
        #[inline(always)]
        unsafe fn acc(s: &mut [__m256; 4], v: __m256, m: __m256, gx: __m256, gy: __m256) {
            let mv = _mm256_mul_ps(m, v);
            s[0] = _mm256_add_ps(s[0], mv);
            s[1] = _mm256_fmadd_ps(mv, v, s[1]);
            s[2] = _mm256_fmadd_ps(gx, v, s[2]);
            s[3] = _mm256_fmadd_ps(gy, v, s[3]);
        }
        let mut cb = 0;
        while cb < wp {
            let col = img.add(cb);
            let mut h0 = hlerp(col, ax);
            let mut r = 0;
            while r + 2 <= win {
                let h1 = hlerp(col.add((r + 1) * stride), ax);
                let h2 = hlerp(col.add((r + 2) * stride), ax);
                let (o1, o2) = (r * wp + cb, (r + 1) * wp + cb);
                let v1 = _mm256_sub_ps(vlerp(h0, h1, ay), c0);
                let v2 = _mm256_sub_ps(vlerp(h1, h2, ay), c0);
                acc(
                    &mut a,
                    v1,
                    _mm256_loadu_ps(m.add(o1)),
                    _mm256_loadu_ps(gx.add(o1)),
                    _mm256_loadu_ps(gy.add(o1)),
                );
                acc(
                    &mut b,
                    v2,
                    _mm256_loadu_ps(m.add(o2)),
                    _mm256_loadu_ps(gx.add(o2)),
                    _mm256_loadu_ps(gy.add(o2)),
                );
                h0 = h2;
                r += 2;
            }
            if r < win {
                let h1 = hlerp(col.add((r + 1) * stride), ax);
                let o = r * wp + cb;
                let v = _mm256_sub_ps(vlerp(h0, h1, ay), c0);
                acc(
                    &mut a,
                    v,
                    _mm256_loadu_ps(m.add(o)),
                    _mm256_loadu_ps(gx.add(o)),
                    _mm256_loadu_ps(gy.add(o)),
                );
            }
            cb += 8;
        }
        [
            hsum(_mm256_add_ps(a[0], b[0])),
            hsum(_mm256_add_ps(a[1], b[1])),
            hsum(_mm256_add_ps(a[2], b[2])),
            hsum(_mm256_add_ps(a[3], b[3])),
        ]
    }

    /// `super::sample_window` in AVX2 + FMA.
    #[target_feature(enable = "avx2,fma")]
    pub(super) unsafe fn sample_window(
        img: *const f32,
        stride: usize,
        win: usize,
        wp: usize,
        frac: [f32; 2],
        out: *mut f32,
    ) {
        let (ax, ay) = (_mm256_set1_ps(frac[0]), _mm256_set1_ps(frac[1]));
        let mut cb = 0;
        while cb < wp {
            let col = img.add(cb);
            let mut h0 = hlerp(col, ax);
            for r in 0..win {
                let h1 = hlerp(col.add((r + 1) * stride), ax);
                _mm256_storeu_ps(out.add(r * wp + cb), vlerp(h0, h1, ay));
                h0 = h1;
            }
            cb += 8;
        }
    }

    /// `super::window_stats` (n a multiple of 8).
    #[target_feature(enable = "avx2,fma")]
    pub(super) unsafe fn window_stats(
        v: *const f32,
        t: *const f32,
        m: *const f32,
        n: usize,
        c: f32,
    ) -> [f32; 3] {
        let cv = _mm256_set1_ps(c);
        let z = _mm256_setzero_ps();
        let (mut s, mut ss, mut st) = (z, z, z);
        let mut k = 0;
        while k < n {
            let u = _mm256_sub_ps(_mm256_loadu_ps(v.add(k)), cv);
            let mu = _mm256_mul_ps(_mm256_loadu_ps(m.add(k)), u);
            s = _mm256_add_ps(s, mu);
            ss = _mm256_fmadd_ps(mu, u, ss);
            st = _mm256_fmadd_ps(mu, _mm256_sub_ps(_mm256_loadu_ps(t.add(k)), cv), st);
            k += 8;
        }
        [hsum(s), hsum(ss), hsum(st)]
    }

    /// `super::abs_residual` (n a multiple of 8).
    #[target_feature(enable = "avx2,fma")]
    pub(super) unsafe fn abs_residual(
        v: *const f32,
        t: *const f32,
        m: *const f32,
        n: usize,
        gbb: [f32; 3],
    ) -> f32 {
        let (g, bi, bt) = (
            _mm256_set1_ps(gbb[0]),
            _mm256_set1_ps(gbb[1]),
            _mm256_set1_ps(gbb[2]),
        );
        let sign = _mm256_set1_ps(-0.0);
        let (mut a, mut b) = (_mm256_setzero_ps(), _mm256_setzero_ps());
        let mut k = 0;
        while k < n {
            let r = _mm256_sub_ps(
                _mm256_mul_ps(g, _mm256_sub_ps(_mm256_loadu_ps(v.add(k)), bi)),
                _mm256_sub_ps(_mm256_loadu_ps(t.add(k)), bt),
            );
            let e = _mm256_mul_ps(_mm256_loadu_ps(m.add(k)), _mm256_andnot_ps(sign, r));
            // Two accumulators, alternating, halve the chain of dependent additions.
            if (k / 8) % 2 == 0 {
                a = _mm256_add_ps(a, e);
            } else {
                b = _mm256_add_ps(b, e);
            }
            k += 8;
        }
        hsum(_mm256_add_ps(a, b))
    }

    /// Row `r` of a window turned by `(cs, sn)` about `t` (see `rot_sample`): where its first
    /// sample is, and, when its samples read one pair of image columns per lane from one of two
    /// pairs of image rows, the upper of those rows and the image column of window column 0
    /// (`None`: the row must be gathered). The AVX-512 kernel decides with this too, so both
    /// read the same rows the same way. (Deciding on the window's own columns alone, so that the
    /// monitor's 9-pixel rows of 16 lanes are gathered less often, changed no time measurably:
    /// session 15.)
    #[inline]
    #[target_feature(enable = "avx2,fma")]
    pub(super) unsafe fn turned_row(
        t: [f32; 2],
        cs: f32,
        sn: f32,
        hw: usize,
        wp: usize,
        r: usize,
    ) -> ([f32; 2], Option<(f32, usize, bool)>) {
        let (first, last) = (-(hw as f32), (wp - 1) as f32 - hw as f32);
        let oy = r as f32 - hw as f32;
        let (x0, y0) = (t[0] - sn * oy, t[1] + cs * oy);
        // u and y are linear along the row: their extremes are at the first and last lanes,
        // computed with the same multiply-adds as the lanes of the kernels.
        let ext = _mm_floor_ps(_mm_fmadd_ps(
            _mm_setr_ps(cs - 1.0, cs - 1.0, sn, sn),
            _mm_setr_ps(first, last, first, last),
            _mm_setr_ps(x0, x0, y0, y0),
        ));
        let mut e = [0f32; 4];
        _mm_storeu_ps(e.as_mut_ptr(), ext);
        if e[0] != e[1] || (e[2] - e[3]).abs() > 1.0 {
            return ([x0, y0], None);
        }
        // Window column c reads image columns c - hw + kx and the next one. When the floor of y
        // is the same at both ends it is the same along the whole row (y is monotonic in the
        // lane): the row reads two image rows, not three.
        let jx = (e[0] as isize - hw as isize) as usize;
        ([x0, y0], Some((e[2].min(e[3]), jx, e[2] == e[3])))
    }

    /// `super::RotSample::sample`. Along a row of a window turned by a small angle the sample's
    /// column advances by `cos θ` per window column, so `u = x - ox` (`x` the sample's column,
    /// `ox` the window column) barely changes, and its row by `sin θ`, so `y` spans less than a
    /// pixel when `|sin θ| (wp - 1) < 1` (about 2.5° for the 21-pixel window). When the floor of
    /// `u` is the same along the row and `y`'s takes at most two values, every sample of the row
    /// reads columns `c + k`, `c + k + 1` (one `k`) of one of two pairs of image rows: plain
    /// loads of three image rows and a per-lane choice between two of them, no gathers. Other
    /// rows (larger turns, or `u` crossing an integer within the row) are gathered.
    #[allow(clippy::too_many_arguments)]
    #[target_feature(enable = "avx2,fma")]
    pub(super) unsafe fn rot_sample(
        img: *const f32,
        stride: usize,
        t: [f32; 2],
        cs: f32,
        sn: f32,
        hw: usize,
        win: usize,
        wp: usize,
        out: *mut f32,
    ) {
        let lane = _mm256_setr_ps(0.0, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0);
        let (vsn, vcs1) = (_mm256_set1_ps(sn), _mm256_set1_ps(cs - 1.0));
        for r in 0..win {
            let ([x0, y0], plain) = turned_row(t, cs, sn, hw, wp, r);
            let Some((ky, jx, one_row)) = plain else {
                gather_row(img, stride, r, t, cs, sn, hw, wp, out);
                continue;
            };
            let row0 = img.add(ky as usize * stride + jx);
            let (bx, by) = (_mm256_set1_ps(x0), _mm256_set1_ps(y0));
            let kyv = _mm256_set1_ps(ky + 1.0);
            let mut cb = 0;
            if one_row {
                // Every lane's rows are ky and ky + 1: the general form below with `lower` false
                // in every lane, so the same values.
                while cb < wp {
                    let ox = _mm256_add_ps(lane, _mm256_set1_ps(cb as f32 - hw as f32));
                    let u = _mm256_fmadd_ps(vcs1, ox, bx);
                    let y = _mm256_fmadd_ps(vsn, ox, by);
                    let ax = _mm256_sub_ps(u, _mm256_floor_ps(u));
                    let ay = _mm256_sub_ps(y, _mm256_floor_ps(y));
                    let h = |k: usize| {
                        let p = row0.add(k * stride + cb);
                        let a = _mm256_loadu_ps(p);
                        _mm256_fmadd_ps(ax, _mm256_sub_ps(_mm256_loadu_ps(p.add(1)), a), a)
                    };
                    let (top, bot) = (h(0), h(1));
                    _mm256_storeu_ps(
                        out.add(r * wp + cb),
                        _mm256_fmadd_ps(ay, _mm256_sub_ps(bot, top), top),
                    );
                    cb += 8;
                }
                continue;
            }
            while cb < wp {
                let ox = _mm256_add_ps(lane, _mm256_set1_ps(cb as f32 - hw as f32));
                let u = _mm256_fmadd_ps(vcs1, ox, bx);
                let y = _mm256_fmadd_ps(vsn, ox, by);
                let fy = _mm256_floor_ps(y);
                let ax = _mm256_sub_ps(u, _mm256_floor_ps(u));
                let ay = _mm256_sub_ps(y, fy);
                let lower = _mm256_cmp_ps::<_CMP_GE_OQ>(fy, kyv);
                let h = |k: usize| {
                    let p = row0.add(k * stride + cb);
                    let a = _mm256_loadu_ps(p);
                    _mm256_fmadd_ps(ax, _mm256_sub_ps(_mm256_loadu_ps(p.add(1)), a), a)
                };
                let (h0, h1, h2) = (h(0), h(1), h(2));
                let top = _mm256_blendv_ps(h0, h1, lower);
                let bot = _mm256_blendv_ps(h1, h2, lower);
                _mm256_storeu_ps(
                    out.add(r * wp + cb),
                    _mm256_fmadd_ps(ay, _mm256_sub_ps(bot, top), top),
                );
                cb += 8;
            }
        }
    }

    /// `(img[idx], img[idx + 1])` for the eight lanes of `idx`, as two vectors.
    #[inline(always)]
    unsafe fn pairs(img: *const f32, idx: __m256i) -> (__m256, __m256) {
        let base = img as *const i64;
        let lo = _mm256_castsi256_si128(idx);
        let hi = _mm256_extracti128_si256::<1>(idx);
        // [x0 y0 x1 y1 | x2 y2 x3 y3] and [x4 y4 x5 y5 | x6 y6 x7 y7]
        let g0 = _mm256_castsi256_ps(_mm256_i32gather_epi64::<4>(base, lo));
        let g1 = _mm256_castsi256_ps(_mm256_i32gather_epi64::<4>(base, hi));
        // [x0 x1 x4 x5 | x2 x3 x6 x7] -> [x0 .. x7]
        let x = _mm256_shuffle_ps::<0b10_00_10_00>(g0, g1);
        let y = _mm256_shuffle_ps::<0b11_01_11_01>(g0, g1);
        let fix = |v: __m256| {
            _mm256_castpd_ps(_mm256_permute4x64_pd::<0b11_01_10_00>(_mm256_castps_pd(v)))
        };
        (fix(x), fix(y))
    }

    /// One row of `rot_sample`: the sample at window offsets `(ox, oy)` is at `t + R (ox, oy)`.
    #[allow(clippy::too_many_arguments)]
    #[inline]
    #[target_feature(enable = "avx2,fma")]
    pub(super) unsafe fn gather_row(
        img: *const f32,
        stride: usize,
        r: usize,
        t: [f32; 2],
        cs: f32,
        sn: f32,
        hw: usize,
        wp: usize,
        out: *mut f32,
    ) {
        let lane = _mm256_setr_ps(0.0, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0);
        let (vcs, vsn) = (_mm256_set1_ps(cs), _mm256_set1_ps(sn));
        let vstride = _mm256_set1_epi32(stride as i32);
        let oy = r as f32 - hw as f32;
        let bx = _mm256_set1_ps(t[0] - sn * oy);
        let by = _mm256_set1_ps(t[1] + cs * oy);
        let mut cb = 0;
        while cb < wp {
            let ox = _mm256_add_ps(lane, _mm256_set1_ps(cb as f32 - hw as f32));
            let x = _mm256_fmadd_ps(vcs, ox, bx);
            let y = _mm256_fmadd_ps(vsn, ox, by);
            let (fx, fy) = (_mm256_floor_ps(x), _mm256_floor_ps(y));
            let (ax, ay) = (_mm256_sub_ps(x, fx), _mm256_sub_ps(y, fy));
            let idx = _mm256_add_epi32(
                _mm256_mullo_epi32(_mm256_cvttps_epi32(fy), vstride),
                _mm256_cvttps_epi32(fx),
            );
            // Each gather fetches a horizontal pair (I(x), I(x + 1)) per lane as one 64-bit
            // element: four gathers of four elements instead of four of eight.
            let (a, b) = pairs(img, idx);
            let (c, d) = pairs(img, _mm256_add_epi32(idx, vstride));
            let h0 = _mm256_fmadd_ps(ax, _mm256_sub_ps(b, a), a);
            let h1 = _mm256_fmadd_ps(ax, _mm256_sub_ps(d, c), c);
            _mm256_storeu_ps(
                out.add(r * wp + cb),
                _mm256_fmadd_ps(ay, _mm256_sub_ps(h1, h0), h0),
            );
            cb += 8;
        }
    }

    /// `super::rigid_residual` (n a multiple of 8; `key` null: no keys).
    #[allow(clippy::too_many_arguments)]
    #[target_feature(enable = "avx2,fma")]
    pub(super) unsafe fn rigid_residual(
        v: *const f32,
        t: *const f32,
        m: *const f32,
        n: usize,
        g: f32,
        im: f32,
        tm: f32,
        r: *mut f32,
        key: *mut i16,
    ) {
        let (g, im, tm) = (_mm256_set1_ps(g), _mm256_set1_ps(im), _mm256_set1_ps(tm));
        let sign = _mm256_set1_ps(-0.0);
        let z = _mm256_setzero_ps();
        let (bias, outside) = (
            _mm256_set1_epi32(0x8000),
            _mm256_set1_epi32(super::MEDIAN_KEY_OUTSIDE as i32),
        );
        let mut k = 0;
        while k < n {
            let mk = _mm256_loadu_ps(m.add(k));
            let res = _mm256_sub_ps(
                _mm256_fmadd_ps(g, _mm256_sub_ps(_mm256_loadu_ps(v.add(k)), im), tm),
                _mm256_loadu_ps(t.add(k)),
            );
            let res = _mm256_mul_ps(mk, res);
            _mm256_storeu_ps(r.add(k), res);
            if key.is_null() {
                k += 8;
                continue;
            }
            let bits = _mm256_srli_epi32::<16>(_mm256_castps_si256(_mm256_andnot_ps(sign, res)));
            let keys = _mm256_sub_epi32(bits, bias);
            let out = _mm256_castps_si256(_mm256_cmp_ps::<_CMP_EQ_OQ>(mk, z));
            let keys = _mm256_blendv_epi8(keys, outside, out);
            // Keys are within i16: packing with signed saturation keeps them exactly.
            let packed = _mm_packs_epi32(
                _mm256_castsi256_si128(keys),
                _mm256_extracti128_si256::<1>(keys),
            );
            _mm_storeu_si128(key.add(k) as *mut __m128i, packed);
            k += 8;
        }
    }

    /// Number of `key[..n]` below `cand` (n a multiple of 16).
    #[target_feature(enable = "avx2,fma")]
    pub(super) unsafe fn count_below(key: *const i16, n: usize, cand: i16) -> u32 {
        let c = _mm256_set1_epi16(cand);
        let (mut a, mut b) = (_mm256_setzero_si256(), _mm256_setzero_si256());
        let mut k = 0;
        // Per lane at most n / 16 counts, far below i16::MAX for any window.
        while k + 32 <= n {
            let x = _mm256_loadu_si256(key.add(k) as *const __m256i);
            let y = _mm256_loadu_si256(key.add(k + 16) as *const __m256i);
            a = _mm256_sub_epi16(a, _mm256_cmpgt_epi16(c, x));
            b = _mm256_sub_epi16(b, _mm256_cmpgt_epi16(c, y));
            k += 32;
        }
        if k < n {
            let x = _mm256_loadu_si256(key.add(k) as *const __m256i);
            a = _mm256_sub_epi16(a, _mm256_cmpgt_epi16(c, x));
        }
        let s = _mm256_madd_epi16(_mm256_add_epi16(a, b), _mm256_set1_epi16(1));
        let mut l = [0i32; 8];
        _mm256_storeu_si256(l.as_mut_ptr() as *mut __m256i, s);
        l.iter().sum::<i32>() as u32
    }

    /// `super::rigid_normal` (n a multiple of 8).
    #[allow(clippy::too_many_arguments)]
    #[target_feature(enable = "avx2,fma")]
    pub(super) unsafe fn rigid_normal(
        gx: *const f32,
        gy: *const f32,
        gt: *const f32,
        r: *const f32,
        t: *const f32,
        v: *const f32,
        m: *const f32,
        n: usize,
        inv_c: Option<f32>,
        saturated: f32,
    ) -> [f32; 10] {
        let sat = _mm256_set1_ps(saturated);
        let (one, z) = (_mm256_set1_ps(1.0), _mm256_setzero_ps());
        let ic = _mm256_set1_ps(inv_c.unwrap_or(0.0));
        let robust = inv_c.is_some();
        let mut s = [z; 10];
        {
            let mut k = 0;
            while k < n {
                let rr = _mm256_loadu_ps(r.add(k));
                let mk = _mm256_loadu_ps(m.add(k));
                let mut w = if robust {
                    let u = _mm256_mul_ps(rr, ic);
                    let a = _mm256_max_ps(z, _mm256_fnmadd_ps(u, u, one));
                    _mm256_mul_ps(_mm256_mul_ps(a, a), mk)
                } else {
                    mk
                };
                let hot = _mm256_or_ps(
                    _mm256_cmp_ps::<_CMP_GE_OQ>(_mm256_loadu_ps(t.add(k)), sat),
                    _mm256_cmp_ps::<_CMP_GE_OQ>(_mm256_loadu_ps(v.add(k)), sat),
                );
                w = _mm256_andnot_ps(hot, w);
                let (x, y) = (_mm256_loadu_ps(gx.add(k)), _mm256_loadu_ps(gy.add(k)));
                let j2 = _mm256_loadu_ps(gt.add(k));
                let (w0, w1, w2) = (
                    _mm256_mul_ps(w, x),
                    _mm256_mul_ps(w, y),
                    _mm256_mul_ps(w, j2),
                );
                s[0] = _mm256_fmadd_ps(w0, x, s[0]);
                s[1] = _mm256_fmadd_ps(w0, y, s[1]);
                s[2] = _mm256_fmadd_ps(w0, j2, s[2]);
                s[3] = _mm256_fmadd_ps(w1, y, s[3]);
                s[4] = _mm256_fmadd_ps(w1, j2, s[4]);
                s[5] = _mm256_fmadd_ps(w2, j2, s[5]);
                s[6] = _mm256_fmadd_ps(w0, rr, s[6]);
                s[7] = _mm256_fmadd_ps(w1, rr, s[7]);
                s[8] = _mm256_fmadd_ps(w2, rr, s[8]);
                s[9] = _mm256_add_ps(s[9], w);
                k += 8;
            }
        }
        let mut out = [0f32; 10];
        for (o, v) in out.iter_mut().zip(s) {
            *o = hsum(v);
        }
        out
    }

    /// `super::central_gradients`.
    #[target_feature(enable = "avx2,fma")]
    pub(super) unsafe fn central_gradients(
        patch: *const f32,
        win: usize,
        wp: usize,
        m: *const f32,
        gx: *mut f32,
        gy: *mut f32,
        gt: *mut f32,
    ) {
        let pw = super::patch_width(wp);
        let half = _mm256_set1_ps(0.5);
        let lane = _mm256_setr_ps(0.0, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0);
        let hw = (win / 2) as f32;
        for r in 0..win {
            let mid = patch.add((r + 1) * pw + 1);
            let oy = _mm256_set1_ps(r as f32 - hw);
            let mut c = 0;
            while c < wp {
                let k = r * wp + c;
                let mk = _mm256_mul_ps(_mm256_loadu_ps(m.add(k)), half);
                let dx = _mm256_sub_ps(
                    _mm256_loadu_ps(mid.add(c + 1)),
                    _mm256_loadu_ps(mid.add(c).sub(1)),
                );
                let dy = _mm256_sub_ps(
                    _mm256_loadu_ps(mid.add(c + pw)),
                    _mm256_loadu_ps(mid.add(c).sub(pw)),
                );
                let (x, y) = (_mm256_mul_ps(mk, dx), _mm256_mul_ps(mk, dy));
                _mm256_storeu_ps(gx.add(k), x);
                _mm256_storeu_ps(gy.add(k), y);
                let ox = _mm256_add_ps(lane, _mm256_set1_ps(c as f32 - hw));
                _mm256_storeu_ps(gt.add(k), _mm256_fmsub_ps(ox, y, _mm256_mul_ps(oy, x)));
                c += 8;
            }
        }
    }

    /// `super::masked_sums` (n a multiple of 8), in two passes (fourteen accumulators would not fit
    /// AVX2's registers).
    #[target_feature(enable = "avx2,fma")]
    pub(super) unsafe fn masked_sums(
        t: *const f32,
        gx: *const f32,
        gy: *const f32,
        s: *const f32,
        jm: *const f32,
        n: usize,
        c: f32,
    ) -> [f32; 14] {
        let cv = _mm256_set1_ps(c);
        let z = _mm256_setzero_ps();
        let mut a = [z; 10];
        let mut k = 0;
        while k < n {
            let m = _mm256_loadu_ps(jm.add(k));
            let u = _mm256_sub_ps(_mm256_loadu_ps(t.add(k)), cv);
            let x = _mm256_mul_ps(m, _mm256_loadu_ps(gx.add(k)));
            let y = _mm256_mul_ps(m, _mm256_loadu_ps(gy.add(k)));
            let mu = _mm256_mul_ps(m, u);
            a[0] = _mm256_add_ps(a[0], m);
            a[1] = _mm256_add_ps(a[1], mu);
            a[2] = _mm256_fmadd_ps(mu, u, a[2]);
            a[3] = _mm256_add_ps(a[3], x);
            a[4] = _mm256_add_ps(a[4], y);
            a[5] = _mm256_fmadd_ps(x, u, a[5]);
            a[6] = _mm256_fmadd_ps(y, u, a[6]);
            a[7] = _mm256_fmadd_ps(x, x, a[7]);
            a[8] = _mm256_fmadd_ps(x, y, a[8]);
            a[9] = _mm256_fmadd_ps(y, y, a[9]);
            k += 8;
        }
        let mut b = [z; 4];
        let mut k = 0;
        while k < n {
            let m = _mm256_loadu_ps(jm.add(k));
            let v = _mm256_sub_ps(_mm256_loadu_ps(s.add(k)), cv);
            let mv = _mm256_mul_ps(m, v);
            b[0] = _mm256_add_ps(b[0], mv);
            b[1] = _mm256_fmadd_ps(mv, v, b[1]);
            b[2] = _mm256_fmadd_ps(_mm256_mul_ps(m, _mm256_loadu_ps(gx.add(k))), v, b[2]);
            b[3] = _mm256_fmadd_ps(_mm256_mul_ps(m, _mm256_loadu_ps(gy.add(k))), v, b[3]);
            k += 8;
        }
        let mut out = [0f32; 14];
        for (o, v) in out.iter_mut().zip(a.into_iter().chain(b)) {
            *o = hsum(v);
        }
        out
    }
}

/// The AVX-512 kernels against the AVX2 ones, on the same inputs (where the processor runs both):
/// the element-wise ones give the same bits, the sums agree to rounding.
#[cfg(all(test, target_arch = "x86_64"))]
mod avx512_tests {
    use super::*;

    /// A deterministic texture of 0-255 values.
    fn texture(n: usize, seed: usize) -> Vec<f32> {
        (0..n)
            .map(|i| ((i * 7919 + seed * 104_729) % 251) as f32 + ((i * 31) % 7) as f32 * 0.125)
            .collect()
    }

    fn close(a: &[f32], b: &[f32], what: &str) {
        for (i, (x, y)) in a.iter().zip(b).enumerate() {
            let tol = 1e-4 * (1.0 + x.abs().max(y.abs()));
            assert!((x - y).abs() <= tol, "{what}[{i}]: {x} vs {y}");
        }
    }

    fn both() -> bool {
        let ok = avx512();
        if !ok {
            eprintln!("skipped: this processor does not run the AVX-512 kernels");
        }
        ok
    }

    #[test]
    fn window_kernels_match_avx2() {
        if !both() {
            return;
        }
        let stride = 90;
        let img = texture(stride * 60, 1);
        for win in [9usize, 15, 21, 31] {
            let wp = win.div_ceil(8) * 8;
            let n = win * wp;
            let pw = patch_width(wp);
            let colmask: Vec<f32> = (0..wp).map(|c| (c < win) as u8 as f32).collect();
            let mut rowmask = vec![1f32; win];
            for (uncut, cut_row) in [
                (UncutMasks::WriteMask, None),
                (UncutMasks::No, None),
                (UncutMasks::No, Some(2)),
            ] {
                if let Some(r) = cut_row {
                    rowmask[r] = 0.0;
                }
                let frac = [0.3, 0.7];
                let run = |wide: bool| {
                    let (mut patch, mut t, mut gx, mut gy, mut m) = (
                        vec![0f32; (win + 2) * pw],
                        vec![0f32; n],
                        vec![0f32; n],
                        vec![0f32; n],
                        vec![0f32; n],
                    );
                    let kernel = if wide {
                        avx512::fill_template
                    } else {
                        avx::fill_template
                    };
                    // SAFETY: the window and its border lie inside `img`; the buffers have the
                    // kernels' sizes; both instruction sets are present (`both`).
                    let (c0, sums) = unsafe {
                        kernel(
                            img.as_ptr().add(3 * stride + 5),
                            stride,
                            win,
                            wp,
                            frac,
                            colmask.as_ptr(),
                            rowmask.as_ptr(),
                            uncut,
                            patch.as_mut_ptr(),
                            t.as_mut_ptr(),
                            gx.as_mut_ptr(),
                            gy.as_mut_ptr(),
                            m.as_mut_ptr(),
                        )
                    };
                    (c0, sums, patch, t, gx, gy, m)
                };
                let (a, b) = (run(false), run(true));
                assert_eq!(a.0, b.0);
                close(&a.1, &b.1, "template sums");
                assert_eq!(
                    (&a.2, &a.3, &a.4, &a.5, &a.6),
                    (&b.2, &b.3, &b.4, &b.5, &b.6)
                );
                let (gx, gy, m) = (&a.4, &a.5, &a.6);
                // The rigid fit's central differences and rotation column of the template's
                // patch: element-wise, the same bits.
                let [c2, c5] = [avx::central_gradients, avx512::central_gradients].map(|kernel| {
                    let (mut cx, mut cy, mut ct) = (vec![0f32; n], vec![0f32; n], vec![0f32; n]);
                    // SAFETY: the patch holds win + 2 rows of pw values; the buffers hold n.
                    unsafe {
                        kernel(
                            a.2.as_ptr(),
                            win,
                            wp,
                            m.as_ptr(),
                            cx.as_mut_ptr(),
                            cy.as_mut_ptr(),
                            ct.as_mut_ptr(),
                        )
                    };
                    (cx, cy, ct)
                });
                assert_eq!(c2, c5);
                let gt = c2.2;
                let base = 7 * stride + 11;
                // SAFETY: as above.
                let [s2, s5] = [avx::window_sums, avx512::window_sums].map(|kernel| unsafe {
                    kernel(
                        img.as_ptr().add(base),
                        stride,
                        win,
                        wp,
                        frac,
                        a.0,
                        gx.as_ptr(),
                        gy.as_ptr(),
                        m.as_ptr(),
                    )
                });
                close(&s2, &s5, "window sums");
                let (mut v2, mut v5) = (vec![0f32; n], vec![0f32; n]);
                // SAFETY: as above.
                unsafe {
                    avx::sample_window(
                        img.as_ptr().add(base),
                        stride,
                        win,
                        wp,
                        frac,
                        v2.as_mut_ptr(),
                    );
                    avx512::sample_window(
                        img.as_ptr().add(base),
                        stride,
                        win,
                        wp,
                        frac,
                        v5.as_mut_ptr(),
                    );
                }
                assert_eq!(v2, v5);
                let t = &a.3;
                // SAFETY: every buffer holds n values.
                unsafe {
                    close(
                        &avx::window_stats(v2.as_ptr(), t.as_ptr(), m.as_ptr(), n, 90.0),
                        &avx512::window_stats(v2.as_ptr(), t.as_ptr(), m.as_ptr(), n, 90.0),
                        "window stats",
                    );
                    let gbb = [1.1, 120.0, 118.0];
                    close(
                        &[avx::abs_residual(
                            v2.as_ptr(),
                            t.as_ptr(),
                            m.as_ptr(),
                            n,
                            gbb,
                        )],
                        &[avx512::abs_residual(
                            v2.as_ptr(),
                            t.as_ptr(),
                            m.as_ptr(),
                            n,
                            gbb,
                        )],
                        "abs residual",
                    );
                    let (mut r2, mut r5) = (vec![0f32; n], vec![0f32; n]);
                    let (mut k2, mut k5) = (vec![0i16; n], vec![0i16; n]);
                    avx::rigid_residual(
                        v2.as_ptr(),
                        t.as_ptr(),
                        m.as_ptr(),
                        n,
                        1.05,
                        121.0,
                        119.0,
                        r2.as_mut_ptr(),
                        k2.as_mut_ptr(),
                    );
                    avx512::rigid_residual(
                        v2.as_ptr(),
                        t.as_ptr(),
                        m.as_ptr(),
                        n,
                        1.05,
                        121.0,
                        119.0,
                        r5.as_mut_ptr(),
                        k5.as_mut_ptr(),
                    );
                    assert_eq!((&r2, &k2), (&r5, &k5));
                    for inv_c in [None, Some(1.0 / 40.0)] {
                        close(
                            &avx::rigid_normal(
                                gx.as_ptr(),
                                gy.as_ptr(),
                                gt.as_ptr(),
                                r2.as_ptr(),
                                t.as_ptr(),
                                v2.as_ptr(),
                                m.as_ptr(),
                                n,
                                inv_c,
                                200.0,
                            ),
                            &avx512::rigid_normal(
                                gx.as_ptr(),
                                gy.as_ptr(),
                                gt.as_ptr(),
                                r2.as_ptr(),
                                t.as_ptr(),
                                v2.as_ptr(),
                                m.as_ptr(),
                                n,
                                inv_c,
                                200.0,
                            ),
                            "rigid normal equations",
                        );
                    }
                }
            }
        }
    }

    #[test]
    fn turned_sampling_matches_avx2() {
        if !both() {
            return;
        }
        let (stride, rows) = (120, 120);
        let img = texture(stride * rows, 2);
        for (win, wp) in [(9usize, 16usize), (21, 24)] {
            // Small turns (plain loads), larger ones (gathers), and both directions.
            for theta in [0.0f32, 0.004, -0.02, 0.3, -1.1] {
                let (sn, cs) = theta.sin_cos();
                let t = [60.37, 59.81];
                let (mut a, mut b) = (vec![0f32; win * wp], vec![0f32; win * wp]);
                // SAFETY: every sample lies within 30 px of the centre, inside the image.
                unsafe {
                    avx::rot_sample(
                        img.as_ptr(),
                        stride,
                        t,
                        cs,
                        sn,
                        win / 2,
                        win,
                        wp,
                        a.as_mut_ptr(),
                    );
                    avx512::rot_sample(
                        img.as_ptr(),
                        stride,
                        t,
                        cs,
                        sn,
                        win / 2,
                        win,
                        wp,
                        b.as_mut_ptr(),
                    );
                }
                assert_eq!(a, b, "window {win}, turn {theta}");
                // Every column is the turned bilinear sample (to rounding), plain rows and
                // gathered ones.
                let hw = (win / 2) as f32;
                for r in 0..win {
                    for c in 0..wp {
                        let (ox, oy) = (c as f32 - hw, r as f32 - hw);
                        let (x, y) = (t[0] + cs * ox - sn * oy, t[1] + sn * ox + cs * oy);
                        let (fx, fy) = (x.floor(), y.floor());
                        let (ax, ay) = (x - fx, y - fy);
                        let i = fy as usize * stride + fx as usize;
                        let top = img[i] + ax * (img[i + 1] - img[i]);
                        let bot = img[i + stride] + ax * (img[i + stride + 1] - img[i + stride]);
                        let want = top + ay * (bot - top);
                        let got = a[r * wp + c];
                        assert!(
                            (got - want).abs() <= 1e-3 * want.abs().max(1.0),
                            "window {win}, turn {theta}, ({r}, {c}): {got} against {want}"
                        );
                    }
                }
            }
        }
    }
}
