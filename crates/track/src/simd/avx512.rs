//! AVX-512 forms of the hottest window kernels of [`super`], on processors that have AVX-512F and
//! AVX-512BW (detected at run time; [`super::NO_AVX512_ENV`] turns them off).
//!
//! Why: the default window is 21 pixels, rows padded to 24 floats. AVX2 takes three 8-lane
//! vectors per row; here a row is one 16-lane vector and one 16-lane vector masked to its last 8
//! lanes, two instructions instead of three. The masks also make every tail exact: masked loads
//! read nothing beyond a row (and cannot fault), masked stores write nothing beyond it, and lanes
//! loaded as zero contribute nothing to any sum (their mask and gradients are zero). A mask of
//! the first 16 or 8 lanes, the blocks of the default window's rows, is a plain 512- or 256-bit
//! load or store (`load`, `store`): on AMD Zen 4 masked stores and loads cost more than plain
//! ones, and the photograph sequence of `scripts/compare_opencv.py` tracked 9 % faster with
//! plain ones (the same elements read and written, the same tracks).
//!
//! The element-wise kernels (interpolation, Scharr filter, central differences, turned sampling)
//! compute each element with the same operations as the AVX2 kernels, so they give the same bits;
//! the sums add in another order, so they may differ from AVX2's in the last bits (as AVX2's do
//! from SSE2's). The sums over a whole window that need no pixel coordinates (statistics,
//! residuals, the rigid fit's normal equations, whose rotation column the central differences
//! precompute) walk the buffers as one run of 16-lane blocks, padding included (its mask is zero):
//! 32 blocks for the default window where rows of two blocks take 42.

use std::arch::x86_64::*;

/// Mask of the first `min(remaining, 16)` lanes.
#[inline(always)]
fn lanes(remaining: usize) -> __mmask16 {
    if remaining >= 16 {
        0xFFFF
    } else {
        ((1u32 << remaining) - 1) as __mmask16
    }
}

/// Horizontal lerp of the masked lanes of a row: `a + ax (b - a)`, `a = p[0..16]`, `b = p[1..17]`.
#[inline(always)]
unsafe fn hlerp(p: *const f32, ax: __m512, k: __mmask16) -> __m512 {
    let a = load(k, p);
    _mm512_fmadd_ps(ax, _mm512_sub_ps(load(k, p.add(1)), a), a)
}

#[inline(always)]
unsafe fn vlerp(h0: __m512, h1: __m512, ay: __m512) -> __m512 {
    _mm512_fmadd_ps(ay, _mm512_sub_ps(h1, h0), h0)
}

/// Load the masked lanes at `p` (the others zero): a plain 16- or 8-lane load when the mask is
/// the first 16 or 8 lanes, which read the same elements (see the module's note on masks).
#[inline(always)]
unsafe fn load(k: __mmask16, p: *const f32) -> __m512 {
    if k == 0xFFFF {
        _mm512_loadu_ps(p)
    } else if k == 0xFF {
        _mm512_zextps256_ps512(_mm256_loadu_ps(p))
    } else {
        _mm512_maskz_loadu_ps(k, p)
    }
}

/// Store the masked lanes of `v` at `p`: a plain store when every lane is (a masked store of a
/// whole vector costs more on some processors).
#[inline(always)]
unsafe fn store(p: *mut f32, k: __mmask16, v: __m512) {
    if k == 0xFFFF {
        _mm512_storeu_ps(p, v)
    } else if k == 0xFF {
        _mm256_storeu_ps(p, _mm512_castps512_ps256(v))
    } else {
        _mm512_mask_storeu_ps(p, k, v)
    }
}

/// `floor` (round toward negative infinity, no exception).
#[inline(always)]
unsafe fn floor(v: __m512) -> __m512 {
    _mm512_roundscale_ps::<{ _MM_FROUND_TO_NEG_INF | _MM_FROUND_NO_EXC }>(v)
}

/// The sums of two sets of accumulators, lane by lane and then across the lanes: `a[j] + b[j]`.
/// (A loop, not `map`: a closure would not be inlined into the AVX-512 functions.)
#[inline(always)]
unsafe fn reduce_pairs<const N: usize>(a: &[__m512; N], b: &[__m512; N]) -> [f32; N] {
    let mut out = [0f32; N];
    for (j, o) in out.iter_mut().enumerate() {
        *o = _mm512_reduce_add_ps(_mm512_add_ps(a[j], b[j]));
    }
    out
}

/// Lane indices 0..16.
#[inline(always)]
unsafe fn lane_index() -> __m512 {
    _mm512_setr_ps(
        0.0, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 9.0, 10.0, 11.0, 12.0, 13.0, 14.0, 15.0,
    )
}

/// The template window's Scharr gradients (times the mask) from `win + 2` rows of `src` (patch
/// pixel `(r, c)` at `src[r * src_stride + c]`, window pixel `(r, c)` its `(r + 1, c + 1)`), and,
/// with `VALUES`, its values `t` and mask `m` (not touched without). `fill_template` and
/// `gradient_moments` share these lines, so that their gradients are the same bits.
#[allow(clippy::too_many_arguments)]
#[inline]
#[target_feature(enable = "avx512f,avx512bw,avx2,fma")]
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
    let (three, ten, k32) = (
        _mm512_set1_ps(3.0),
        _mm512_set1_ps(10.0),
        _mm512_set1_ps(1.0 / 32.0),
    );
    let ds = |r: usize, cb: usize, k: __mmask16| {
        let p = src.add(r * src_stride + cb);
        let (a, b, c) = (load(k, p), load(k, p.add(1)), load(k, p.add(2)));
        (
            _mm512_sub_ps(c, a),
            _mm512_fmadd_ps(three, _mm512_add_ps(a, c), _mm512_mul_ps(ten, b)),
            b,
        )
    };
    let mut cb = 0;
    while cb < wp {
        let k = lanes(wp - cb);
        let (mut d0, mut s0, _) = ds(0, cb, k);
        let (mut d1, mut s1, mut b1) = ds(1, cb, k);
        if uncut != super::UncutMasks::No && cb + 16 <= win {
            let write_m = uncut == super::UncutMasks::WriteMask;
            let ones = _mm512_set1_ps(1.0);
            for r in 0..win {
                let (d2, s2, b2) = ds(r + 2, cb, k);
                let sx = _mm512_fmadd_ps(three, _mm512_add_ps(d0, d2), _mm512_mul_ps(ten, d1));
                let o = r * wp + cb;
                if VALUES {
                    _mm512_storeu_ps(t.add(o), b1);
                }
                _mm512_storeu_ps(gx.add(o), _mm512_mul_ps(k32, sx));
                _mm512_storeu_ps(gy.add(o), _mm512_mul_ps(k32, _mm512_sub_ps(s2, s0)));
                if VALUES && write_m {
                    _mm512_storeu_ps(m.add(o), ones);
                }
                (d0, s0, d1, s1, b1) = (d1, s1, d2, s2, b2);
            }
            cb += 16;
            continue;
        }
        let cm = load(k, colmask.add(cb));
        for r in 0..win {
            let (d2, s2, b2) = ds(r + 2, cb, k);
            let mk = _mm512_mul_ps(cm, _mm512_set1_ps(*rowmask.add(r)));
            let mk32 = _mm512_mul_ps(mk, k32);
            let sx = _mm512_fmadd_ps(three, _mm512_add_ps(d0, d2), _mm512_mul_ps(ten, d1));
            let o = r * wp + cb;
            store(gx.add(o), k, _mm512_mul_ps(mk32, sx));
            store(gy.add(o), k, _mm512_mul_ps(mk32, _mm512_sub_ps(s2, s0)));
            if VALUES {
                store(t.add(o), k, b1);
                store(m.add(o), k, mk);
            }
            (d0, s0, d1, s1, b1) = (d1, s1, d2, s2, b2);
        }
        cb += 16;
    }
}

/// `super::fill_template` (see `super::avx::fill_template` for the layout).
#[allow(clippy::too_many_arguments)]
#[target_feature(enable = "avx512f,avx512bw,avx2,fma")]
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
    let (ax, ay) = (_mm512_set1_ps(frac[0]), _mm512_set1_ps(frac[1]));
    // The same patch columns as the AVX2 kernel are written (whole 8-lane blocks up to
    // `used`), so the columns beyond keep `Window::new`'s zeros here too.
    let used = (win + 2).div_ceil(8) * 8;
    let mut cb = 0;
    while cb < used {
        let k = lanes(used - cb);
        let col = img.add(cb);
        let mut h0 = hlerp(col, ax, k);
        for r in 0..win + 2 {
            let h1 = hlerp(col.add((r + 1) * stride), ax, k);
            store(patch.add(r * pw + cb), k, vlerp(h0, h1, ay));
            h0 = h1;
        }
        cb += 16;
    }
    let hw = win / 2;
    let c0s = *patch.add((hw + 1) * pw + hw + 1);
    scharr::<true>(patch, pw, win, wp, colmask, rowmask, uncut, t, gx, gy, m);
    (c0s, template_sums(t, gx, gy, m, win * wp, c0s))
}

/// `super::gradient_moments`: the Scharr filter of `fill_template` on the image itself (its
/// patch's values at a whole pixel), and the three sums in `template_sums`' order.
#[allow(clippy::too_many_arguments)]
#[target_feature(enable = "avx512f,avx512bw,avx2,fma")]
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
    #[inline(always)]
    unsafe fn step(s: &mut [__m512; 3], k: __mmask16, x: *const f32, y: *const f32) {
        let (x, y) = (load(k, x), load(k, y));
        s[0] = _mm512_fmadd_ps(x, x, s[0]);
        s[1] = _mm512_fmadd_ps(x, y, s[1]);
        s[2] = _mm512_fmadd_ps(y, y, s[2]);
    }
    let n = win * wp;
    let (mut a, mut b) = ([_mm512_setzero_ps(); 3], [_mm512_setzero_ps(); 3]);
    let mut i = 0;
    while i + 32 <= n {
        step(&mut a, 0xFFFF, gx.add(i), gy.add(i));
        step(&mut b, 0xFFFF, gx.add(i + 16), gy.add(i + 16));
        i += 32;
    }
    while i < n {
        step(&mut a, lanes(n - i), gx.add(i), gy.add(i));
        i += 16;
    }
    reduce_pairs(&a, &b)
}

/// `super::template_sums`, alternate vectors into two sets of accumulators.
#[target_feature(enable = "avx512f,avx512bw,avx2,fma")]
unsafe fn template_sums(
    t: *const f32,
    gx: *const f32,
    gy: *const f32,
    m: *const f32,
    n: usize,
    c0: f32,
) -> [f32; 9] {
    #[inline(always)]
    unsafe fn step(s: &mut [__m512; 9], k: __mmask16, p: [*const f32; 4], c0: __m512) {
        let u = _mm512_sub_ps(load(k, p[0]), c0);
        let x = load(k, p[1]);
        let y = load(k, p[2]);
        let mu = _mm512_mul_ps(load(k, p[3]), u);
        s[0] = _mm512_add_ps(s[0], mu);
        s[1] = _mm512_fmadd_ps(mu, u, s[1]);
        s[2] = _mm512_add_ps(s[2], x);
        s[3] = _mm512_add_ps(s[3], y);
        s[4] = _mm512_fmadd_ps(x, u, s[4]);
        s[5] = _mm512_fmadd_ps(y, u, s[5]);
        s[6] = _mm512_fmadd_ps(x, x, s[6]);
        s[7] = _mm512_fmadd_ps(x, y, s[7]);
        s[8] = _mm512_fmadd_ps(y, y, s[8]);
    }
    let (mut a, mut b) = ([_mm512_setzero_ps(); 9], [_mm512_setzero_ps(); 9]);
    let c0 = _mm512_set1_ps(c0);
    let at = |i: usize| [t.add(i), gx.add(i), gy.add(i), m.add(i)];
    let mut i = 0;
    while i + 32 <= n {
        step(&mut a, 0xFFFF, at(i), c0);
        step(&mut b, 0xFFFF, at(i + 16), c0);
        i += 32;
    }
    while i < n {
        step(&mut a, lanes(n - i), at(i), c0);
        i += 16;
    }
    reduce_pairs(&a, &b)
}

/// The translational sums' accumulation of one vector: `s += [m v, m v^2, gx v, gy v]`.
#[inline(always)]
unsafe fn acc(s: &mut [__m512; 4], v: __m512, m: __m512, gx: __m512, gy: __m512) {
    let mv = _mm512_mul_ps(m, v);
    s[0] = _mm512_add_ps(s[0], mv);
    s[1] = _mm512_fmadd_ps(mv, v, s[1]);
    s[2] = _mm512_fmadd_ps(gx, v, s[2]);
    s[3] = _mm512_fmadd_ps(gy, v, s[3]);
}

/// `super::window_sums`: each 16-column block walked down the window, two rows at a time into two
/// sets of accumulators.
#[allow(clippy::too_many_arguments)]
#[target_feature(enable = "avx512f,avx512bw,avx2,fma")]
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
    if wp == 24 {
        return window_sums24(img, stride, win, frac, c0, gx, gy, m);
    }
    let (ax, ay) = (_mm512_set1_ps(frac[0]), _mm512_set1_ps(frac[1]));
    let c0 = _mm512_set1_ps(c0);
    let z = _mm512_setzero_ps();
    let (mut a, mut b) = ([z; 4], [z; 4]);
    let mut cb = 0;
    while cb < wp {
        let k = lanes(wp - cb);
        let col = img.add(cb);
        let mut h0 = hlerp(col, ax, k);
        let mut r = 0;
        while r + 2 <= win {
            let h1 = hlerp(col.add((r + 1) * stride), ax, k);
            let h2 = hlerp(col.add((r + 2) * stride), ax, k);
            let (o1, o2) = (r * wp + cb, (r + 1) * wp + cb);
            let v1 = _mm512_sub_ps(vlerp(h0, h1, ay), c0);
            let v2 = _mm512_sub_ps(vlerp(h1, h2, ay), c0);
            acc(
                &mut a,
                v1,
                load(k, m.add(o1)),
                load(k, gx.add(o1)),
                load(k, gy.add(o1)),
            );
            acc(
                &mut b,
                v2,
                load(k, m.add(o2)),
                load(k, gx.add(o2)),
                load(k, gy.add(o2)),
            );
            h0 = h2;
            r += 2;
        }
        if r < win {
            let h1 = hlerp(col.add((r + 1) * stride), ax, k);
            let o = r * wp + cb;
            let v = _mm512_sub_ps(vlerp(h0, h1, ay), c0);
            acc(
                &mut a,
                v,
                load(k, m.add(o)),
                load(k, gx.add(o)),
                load(k, gy.add(o)),
            );
        }
        cb += 16;
    }
    reduce_pairs(&a, &b)
}

/// Horizontal lerps of a row of 24 window columns, `(columns 0..16, columns 16..24)`, from the
/// row's 25 samples `p[0..25]`: a 16-lane load, two 8-lane ones and a lane shift (for
/// `p[1..17]`) instead of four 16-lane loads, most of them across cache lines.
#[inline(always)]
unsafe fn hlerp24(p: *const f32, ax: __m512) -> (__m512, __m512) {
    let a = _mm512_loadu_ps(p);
    let b = _mm512_zextps256_ps512(_mm256_loadu_ps(p.add(16)));
    let a1 = _mm512_castsi512_ps(_mm512_alignr_epi32::<1>(
        _mm512_castps_si512(b),
        _mm512_castps_si512(a),
    ));
    // (Columns 17..25 as one 8-lane load: a masked load of 9 lanes costs more than two plain
    // ones on some processors. Lanes 8.. of both are zero; their mask is.)
    let b1 = _mm512_zextps256_ps512(_mm256_loadu_ps(p.add(17)));
    (
        _mm512_fmadd_ps(ax, _mm512_sub_ps(a1, a), a),
        _mm512_fmadd_ps(ax, _mm512_sub_ps(b1, b), b),
    )
}

/// `window_sums` for rows of 24 (the default 21-pixel window): both blocks of a row at once.
#[allow(clippy::too_many_arguments)]
#[target_feature(enable = "avx512f,avx512bw,avx2,fma")]
unsafe fn window_sums24(
    img: *const f32,
    stride: usize,
    win: usize,
    frac: [f32; 2],
    c0: f32,
    gx: *const f32,
    gy: *const f32,
    m: *const f32,
) -> [f32; 4] {
    const WP: usize = 24;
    const TAIL: __mmask16 = 0xFF;
    let (ax, ay) = (_mm512_set1_ps(frac[0]), _mm512_set1_ps(frac[1]));
    let c0 = _mm512_set1_ps(c0);
    let z = _mm512_setzero_ps();
    let (mut a, mut b) = ([z; 4], [z; 4]);
    let (mut h0a, mut h0b) = hlerp24(img, ax);
    for r in 0..win {
        let (h1a, h1b) = hlerp24(img.add((r + 1) * stride), ax);
        let o = r * WP;
        let va = _mm512_sub_ps(vlerp(h0a, h1a, ay), c0);
        let vb = _mm512_sub_ps(vlerp(h0b, h1b, ay), c0);
        acc(
            &mut a,
            va,
            _mm512_loadu_ps(m.add(o)),
            _mm512_loadu_ps(gx.add(o)),
            _mm512_loadu_ps(gy.add(o)),
        );
        acc(
            &mut b,
            vb,
            load(TAIL, m.add(o + 16)),
            load(TAIL, gx.add(o + 16)),
            load(TAIL, gy.add(o + 16)),
        );
        (h0a, h0b) = (h1a, h1b);
    }
    reduce_pairs(&a, &b)
}

/// `super::sample_window`.
#[target_feature(enable = "avx512f,avx512bw,avx2,fma")]
pub(super) unsafe fn sample_window(
    img: *const f32,
    stride: usize,
    win: usize,
    wp: usize,
    frac: [f32; 2],
    out: *mut f32,
) {
    let (ax, ay) = (_mm512_set1_ps(frac[0]), _mm512_set1_ps(frac[1]));
    let mut cb = 0;
    while cb < wp {
        let k = lanes(wp - cb);
        let col = img.add(cb);
        let mut h0 = hlerp(col, ax, k);
        for r in 0..win {
            let h1 = hlerp(col.add((r + 1) * stride), ax, k);
            store(out.add(r * wp + cb), k, vlerp(h0, h1, ay));
            h0 = h1;
        }
        cb += 16;
    }
}

/// `super::window_stats`, in two sets of accumulators (alternate vectors), so that the additions
/// of one vector do not wait for those of the one before.
#[target_feature(enable = "avx512f,avx512bw,avx2,fma")]
pub(super) unsafe fn window_stats(
    v: *const f32,
    t: *const f32,
    m: *const f32,
    n: usize,
    c: f32,
) -> [f32; 3] {
    let cv = _mm512_set1_ps(c);
    let z = _mm512_setzero_ps();
    let (mut a, mut b) = ([z; 3], [z; 3]);
    #[inline(always)]
    unsafe fn step(
        a: &mut [__m512; 3],
        k: __mmask16,
        v: *const f32,
        t: *const f32,
        m: *const f32,
        cv: __m512,
    ) {
        let u = _mm512_sub_ps(load(k, v), cv);
        let mu = _mm512_mul_ps(load(k, m), u);
        a[0] = _mm512_add_ps(a[0], mu);
        a[1] = _mm512_fmadd_ps(mu, u, a[1]);
        a[2] = _mm512_fmadd_ps(mu, _mm512_sub_ps(load(k, t), cv), a[2]);
    }
    let mut i = 0;
    while i + 32 <= n {
        step(&mut a, 0xFFFF, v.add(i), t.add(i), m.add(i), cv);
        step(
            &mut b,
            0xFFFF,
            v.add(i + 16),
            t.add(i + 16),
            m.add(i + 16),
            cv,
        );
        i += 32;
    }
    while i < n {
        step(&mut a, lanes(n - i), v.add(i), t.add(i), m.add(i), cv);
        i += 16;
    }
    reduce_pairs(&a, &b)
}

/// `super::abs_residual`.
#[target_feature(enable = "avx512f,avx512bw,avx2,fma")]
pub(super) unsafe fn abs_residual(
    v: *const f32,
    t: *const f32,
    m: *const f32,
    n: usize,
    gbb: [f32; 3],
) -> f32 {
    let (g, bi, bt) = (
        _mm512_set1_ps(gbb[0]),
        _mm512_set1_ps(gbb[1]),
        _mm512_set1_ps(gbb[2]),
    );
    let mut a = _mm512_setzero_ps();
    let mut i = 0;
    while i < n {
        let k = lanes(n - i);
        let r = _mm512_sub_ps(
            _mm512_mul_ps(g, _mm512_sub_ps(load(k, v.add(i)), bi)),
            _mm512_sub_ps(load(k, t.add(i)), bt),
        );
        a = _mm512_fmadd_ps(load(k, m.add(i)), _mm512_abs_ps(r), a);
        i += 16;
    }
    _mm512_reduce_add_ps(a)
}

/// `super::RotSample::sample` (see `super::avx::rot_sample`: rows whose samples read one pair of
/// image columns per lane from one of two pairs of rows are interpolated from plain loads, the
/// others gathered by the AVX2 kernel's row).
#[allow(clippy::too_many_arguments)]
#[target_feature(enable = "avx512f,avx512bw,avx2,fma")]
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
    let lane = lane_index();
    let (vsn, vcs1) = (_mm512_set1_ps(sn), _mm512_set1_ps(cs - 1.0));
    for r in 0..win {
        let ([x0, y0], plain) = super::avx::turned_row(t, cs, sn, hw, wp, r);
        let Some((ky, jx, one_row)) = plain else {
            super::avx::gather_row(img, stride, r, t, cs, sn, hw, wp, out);
            continue;
        };
        let row0 = img.add(ky as usize * stride + jx);
        let (bx, by) = (_mm512_set1_ps(x0), _mm512_set1_ps(y0));
        let kyv = _mm512_set1_ps(ky + 1.0);
        let mut cb = 0;
        if one_row {
            // Rows ky and ky + 1 in every lane: the general form below with `lower` false.
            while cb < wp {
                let k = lanes(wp - cb);
                let ox = _mm512_add_ps(lane, _mm512_set1_ps(cb as f32 - hw as f32));
                let u = _mm512_fmadd_ps(vcs1, ox, bx);
                let y = _mm512_fmadd_ps(vsn, ox, by);
                let ax = _mm512_sub_ps(u, floor(u));
                let ay = _mm512_sub_ps(y, floor(y));
                let h = |i: usize| {
                    let p = row0.add(i * stride + cb);
                    let a = load(k, p);
                    _mm512_fmadd_ps(ax, _mm512_sub_ps(load(k, p.add(1)), a), a)
                };
                let (top, bot) = (h(0), h(1));
                store(
                    out.add(r * wp + cb),
                    k,
                    _mm512_fmadd_ps(ay, _mm512_sub_ps(bot, top), top),
                );
                cb += 16;
            }
            continue;
        }
        while cb < wp {
            let k = lanes(wp - cb);
            let ox = _mm512_add_ps(lane, _mm512_set1_ps(cb as f32 - hw as f32));
            let u = _mm512_fmadd_ps(vcs1, ox, bx);
            let y = _mm512_fmadd_ps(vsn, ox, by);
            let fy = floor(y);
            let ax = _mm512_sub_ps(u, floor(u));
            let ay = _mm512_sub_ps(y, fy);
            let lower = _mm512_cmp_ps_mask::<_CMP_GE_OQ>(fy, kyv);
            let h = |i: usize| {
                let p = row0.add(i * stride + cb);
                let a = load(k, p);
                _mm512_fmadd_ps(ax, _mm512_sub_ps(load(k, p.add(1)), a), a)
            };
            let (h0, h1, h2) = (h(0), h(1), h(2));
            let top = _mm512_mask_blend_ps(lower, h0, h1);
            let bot = _mm512_mask_blend_ps(lower, h1, h2);
            store(
                out.add(r * wp + cb),
                k,
                _mm512_fmadd_ps(ay, _mm512_sub_ps(bot, top), top),
            );
            cb += 16;
        }
    }
}

/// `super::rigid_residual` (`key` null: no keys).
#[allow(clippy::too_many_arguments)]
#[target_feature(enable = "avx512f,avx512bw,avx2,fma")]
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
    let (g, im, tm) = (_mm512_set1_ps(g), _mm512_set1_ps(im), _mm512_set1_ps(tm));
    let z = _mm512_setzero_ps();
    let (bias, outside) = (
        _mm512_set1_epi32(0x8000),
        _mm512_set1_epi32(super::MEDIAN_KEY_OUTSIDE as i32),
    );
    let mut i = 0;
    while i < n {
        let k = lanes(n - i);
        let mk = load(k, m.add(i));
        let res = _mm512_sub_ps(
            _mm512_fmadd_ps(g, _mm512_sub_ps(load(k, v.add(i)), im), tm),
            load(k, t.add(i)),
        );
        let res = _mm512_mul_ps(mk, res);
        store(r.add(i), k, res);
        if !key.is_null() {
            let bits = _mm512_srli_epi32::<16>(_mm512_castps_si512(_mm512_abs_ps(res)));
            let keys = _mm512_sub_epi32(bits, bias);
            let out = _mm512_cmp_ps_mask::<_CMP_EQ_OQ>(mk, z);
            let keys = _mm512_mask_blend_epi32(out, keys, outside);
            // Keys are within i16: the saturating narrowing keeps them exactly.
            _mm512_mask_cvtsepi32_storeu_epi16(key.add(i), k, keys);
        }
        i += 16;
    }
}

/// `super::rigid_normal`: the buffers as one run of 16-lane blocks (the last masked), the blocks
/// alternating between two sets of accumulators.
#[allow(clippy::too_many_arguments)]
#[target_feature(enable = "avx512f,avx512bw,avx2,fma")]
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
    let sat = _mm512_set1_ps(saturated);
    let ic = _mm512_set1_ps(inv_c.unwrap_or(0.0));
    let robust = inv_c.is_some();
    let z = _mm512_setzero_ps();
    #[inline(always)]
    unsafe fn step(
        s: &mut [__m512; 10],
        k: __mmask16,
        i: usize,
        p: [*const f32; 7],
        ic: Option<__m512>,
        sat: __m512,
    ) {
        let [gx, gy, gt, r, t, v, m] = p;
        let z = _mm512_setzero_ps();
        let rr = load(k, r.add(i));
        let mk = load(k, m.add(i));
        let w = match ic {
            Some(ic) => {
                let u = _mm512_mul_ps(rr, ic);
                let a = _mm512_max_ps(z, _mm512_fnmadd_ps(u, u, _mm512_set1_ps(1.0)));
                _mm512_mul_ps(_mm512_mul_ps(a, a), mk)
            }
            None => mk,
        };
        let hot = _mm512_cmp_ps_mask::<_CMP_GE_OQ>(load(k, t.add(i)), sat)
            | _mm512_cmp_ps_mask::<_CMP_GE_OQ>(load(k, v.add(i)), sat);
        let w = _mm512_mask_blend_ps(hot, w, z);
        let (x, y, j2) = (load(k, gx.add(i)), load(k, gy.add(i)), load(k, gt.add(i)));
        let (w0, w1, w2) = (
            _mm512_mul_ps(w, x),
            _mm512_mul_ps(w, y),
            _mm512_mul_ps(w, j2),
        );
        s[0] = _mm512_fmadd_ps(w0, x, s[0]);
        s[1] = _mm512_fmadd_ps(w0, y, s[1]);
        s[2] = _mm512_fmadd_ps(w0, j2, s[2]);
        s[3] = _mm512_fmadd_ps(w1, y, s[3]);
        s[4] = _mm512_fmadd_ps(w1, j2, s[4]);
        s[5] = _mm512_fmadd_ps(w2, j2, s[5]);
        s[6] = _mm512_fmadd_ps(w0, rr, s[6]);
        s[7] = _mm512_fmadd_ps(w1, rr, s[7]);
        s[8] = _mm512_fmadd_ps(w2, rr, s[8]);
        s[9] = _mm512_add_ps(s[9], w);
    }
    let p = [gx, gy, gt, r, t, v, m];
    let (mut a, mut b) = ([z; 10], [z; 10]);
    let ic = robust.then_some(ic);
    let mut i = 0;
    while i < n {
        step(&mut a, lanes(n - i), i, p, ic, sat);
        i += 16;
        if i < n {
            step(&mut b, lanes(n - i), i, p, ic, sat);
            i += 16;
        }
    }
    reduce_pairs(&a, &b)
}

/// `super::central_gradients`: a row of the window is one 16-lane block and one masked to the
/// rest; each element as `super::avx::central_gradients` makes it.
#[target_feature(enable = "avx512f,avx512bw,avx2,fma")]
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
    let half = _mm512_set1_ps(0.5);
    let lane = lane_index();
    let hw = (win / 2) as f32;
    for r in 0..win {
        let mid = patch.add((r + 1) * pw + 1);
        let oy = _mm512_set1_ps(r as f32 - hw);
        let mut c = 0;
        while c < wp {
            let k = lanes(wp - c);
            let i = r * wp + c;
            let mk = _mm512_mul_ps(load(k, m.add(i)), half);
            let dx = _mm512_sub_ps(load(k, mid.add(c + 1)), load(k, mid.add(c).sub(1)));
            let dy = _mm512_sub_ps(load(k, mid.add(c + pw)), load(k, mid.add(c).sub(pw)));
            let (x, y) = (_mm512_mul_ps(mk, dx), _mm512_mul_ps(mk, dy));
            store(gx.add(i), k, x);
            store(gy.add(i), k, y);
            let ox = _mm512_add_ps(lane, _mm512_set1_ps(c as f32 - hw));
            store(gt.add(i), k, _mm512_fmsub_ps(ox, y, _mm512_mul_ps(oy, x)));
            c += 16;
        }
    }
}
