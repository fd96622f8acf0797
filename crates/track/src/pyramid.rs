//! Image pyramids, as the Lucas–Kanade tracker reads them.
//!
//! Every level is stored with a border of `pad` replicated pixels on each side, so a tracking window
//! whose centre is anywhere inside the image (and a little outside) can be read with plain row slices
//! and no bounds tests in the inner loops.
//!
//! The coarse levels are made when a feature first reads them ([`Pyramid::level`]): a feature
//! found where its motion predicts it needs the finest level alone (the forward–backward pass of
//! a feature that moved more than two pixels needs the next one), so the coarse levels are often
//! not made at all. Their content does not depend on when they are made.

use std::sync::{Mutex, OnceLock};

use crate::GrayImage;

/// One pyramid level: the image, padded. (Derivatives are computed per window by the tracker:
/// Scharr filtering commutes with the window's bilinear interpolation, so the result is the same as
/// interpolating precomputed derivatives, for a third of the memory traffic.)
#[derive(Clone, Debug, Default)]
pub(crate) struct Level {
    /// Width of the image (without padding).
    pub w: usize,
    /// Height of the image (without padding).
    pub h: usize,
    /// Replicated border width on every side.
    pub pad: usize,
    /// Row length of the padded buffers (`w + 2 pad`).
    pub stride: usize,
    /// Rows of the padded buffers (`h + 2 pad`).
    pub rows: usize,
    /// Intensities.
    pub img: Vec<f32>,
}

impl Level {
    fn resize(&mut self, w: usize, h: usize, pad: usize) {
        self.w = w;
        self.h = h;
        self.pad = pad;
        self.stride = w + 2 * pad;
        self.rows = h + 2 * pad;
        let n = self.stride * self.rows;
        self.img.resize(n, 0.0);
    }

    /// Index of pixel `(x, y)` (image coordinates; `-pad..w+pad`).
    #[inline]
    pub fn idx(&self, x: usize, y: usize) -> usize {
        (y + self.pad) * self.stride + x + self.pad
    }

    /// Fill the border by replicating the edge pixels.
    fn replicate(&mut self) {
        for y in 0..self.h {
            self.replicate_sides(y);
        }
        self.replicate_top_bottom();
    }

    /// Fill the left and right border of image row `y` with its edge pixels.
    #[inline]
    fn replicate_sides(&mut self, y: usize) {
        let (w, p, s) = (self.w, self.pad, self.stride);
        let row = &mut self.img[(y + p) * s..(y + p + 1) * s];
        let (l, r) = (row[p], row[p + w - 1]);
        row[..p].fill(l);
        row[p + w..].fill(r);
    }

    /// Fill the rows above and below the image with its first and last rows (borders included).
    fn replicate_top_bottom(&mut self) {
        let (h, p, s) = (self.h, self.pad, self.stride);
        let (top, bottom) = (p * s, (p + h - 1) * s);
        for y in 0..p {
            self.img.copy_within(top..top + s, y * s);
            self.img.copy_within(bottom..bottom + s, (p + h + y) * s);
        }
    }
}

/// A Gaussian pyramid (5-tap `[1 4 6 4 1] / 16` blur, then every other pixel, as OpenCV's `pyrDown`)
/// Buffers are reused from one build to the next.
#[derive(Debug, Default)]
pub(crate) struct Pyramid {
    /// The finest level: the frame itself.
    base: Level,
    /// Levels 1.. (`coarse[k - 1]` is level `k`), each made when first read.
    coarse: Vec<OnceLock<Level>>,
    /// Buffers of the levels of the last build, for the next (a level's image and the blur's row
    /// buffer), so that no level is allocated per frame.
    spare: Vec<Mutex<(Level, Vec<f32>)>>,
    /// Number of levels in use (`coarse` may hold more, kept for reuse).
    pub n: usize,
}

/// Number of levels for an image: at most `max_level + 1`, and no level smaller than the window
/// (a coarser level would hold less than one window of image).
pub(crate) fn level_count(width: usize, height: usize, max_level: usize, window: usize) -> usize {
    let (mut w, mut h, mut n) = (width, height, 1);
    while n <= max_level {
        let (w2, h2) = (w.div_ceil(2), h.div_ceil(2));
        if w2 < window || h2 < window {
            break;
        }
        (w, h, n) = (w2, h2, n + 1);
    }
    n
}

impl Pyramid {
    /// Build the pyramid of `img` with `n` levels and `pad` replicated pixels around each level
    /// (`pad >= 2`).
    pub fn build(&mut self, img: &GrayImage, n: usize, pad: usize) {
        let pad = pad.max(2);
        let coarse = n.saturating_sub(1);
        if self.coarse.len() < coarse {
            self.coarse.resize_with(coarse, OnceLock::new);
            self.spare.resize_with(coarse, Mutex::default);
        }
        // The last build's levels become the spare buffers of this one's.
        for (level, spare) in self.coarse.iter_mut().zip(&mut self.spare) {
            if let Some(old) = level.take() {
                spare.get_mut().unwrap_or_else(|e| e.into_inner()).0 = old;
            }
        }
        self.n = n;
        let l0 = &mut self.base;
        l0.resize(img.width() as usize, img.height() as usize, pad);
        // Each row's sides are filled while the row is in cache.
        for y in 0..l0.h {
            let d = l0.idx(0, y);
            l0.img[d..d + l0.w].copy_from_slice(img.row(y as u32));
            l0.replicate_sides(y);
        }
        l0.replicate_top_bottom();
    }

    /// Level `k` (0: the frame; `k < n`), made from level `k - 1` on first use.
    pub fn level(&self, k: usize) -> &Level {
        debug_assert!(k < self.n.max(1), "level {k} of a {}-level pyramid", self.n);
        if k == 0 {
            return &self.base;
        }
        self.coarse[k - 1].get_or_init(|| {
            let src = self.level(k - 1);
            let mut spare = self.spare[k - 1].lock().unwrap_or_else(|e| e.into_inner());
            let (dst, tmp) = &mut *spare;
            let mut dst = std::mem::take(dst);
            dst.resize(src.w.div_ceil(2), src.h.div_ceil(2), src.pad);
            downsample(src, &mut dst, tmp);
            dst.replicate();
            dst
        })
    }

    /// Make every level now (what a build without lazy levels costs: the benchmarks).
    pub fn make_all(&self) {
        for k in 1..self.n {
            self.level(k);
        }
    }
}

/// `dst(x, y) = sum k(i) k(j) src(2x + i, 2y + j)`, `k = [1 4 6 4 1] / 16`, `i, j in -2..=2`.
fn downsample(src: &Level, dst: &mut Level, tmp: &mut Vec<f32>) {
    // Source columns -2 ..= 2 w2 + 2 are read (rounded up to whole lanes below: the padding holds
    // them); tmp[c] holds the vertical pass at column c - 2.
    let cols = 2 * dst.w + 3;
    let lanes = (2 * dst.w).div_ceil(16) * 16 + 8;
    tmp.resize(lanes.max(cols), 0.0);
    let s = src.stride;
    for y in 0..dst.h {
        let base = src.idx(0, 2 * y) - 2; // column -2 of row 2y
        let d = dst.idx(0, y);
        #[cfg(target_arch = "x86_64")]
        {
            // The vertical pass reads `lanes` columns from column -2: within the row as long as
            // the padding is at least that much wider than the image's half (always, as
            // pad >= 2 and 2 w2 <= w + 1; checked).
            if crate::simd::avx2()
                && base + 2 * s + lanes <= src.img.len()
                && base >= 2 * s
                && lanes <= s
            {
                // SAFETY: AVX2 and FMA are present; the kernel reads `src.img[base + dy s + c]`
                // for dy in -2..=2, c < lanes (checked above), reads and writes `tmp[..lanes]`
                // (resized above) and writes `dst.img[d..d + dst.w]` (a row of dst).
                unsafe {
                    avx::downsample_row(
                        src.img.as_ptr().add(base - 2 * s),
                        s,
                        lanes,
                        tmp.as_mut_ptr(),
                        dst.img.as_mut_ptr().add(d),
                        dst.w,
                    )
                };
                continue;
            }
        }
        let r = |dy: isize| {
            let start = (base as isize + dy * s as isize) as usize;
            &src.img[start..start + cols]
        };
        let (r0, r1, r2, r3, r4) = (r(-2), r(-1), r(0), r(1), r(2));
        for c in 0..cols {
            tmp[c] = r0[c] + r4[c] + 4.0 * (r1[c] + r3[c]) + 6.0 * r2[c];
        }
        let out = &mut dst.img[d..d + dst.w];
        for (x, o) in out.iter_mut().enumerate() {
            let t = &tmp[2 * x..2 * x + 5];
            *o = (t[0] + t[4] + 4.0 * (t[1] + t[3]) + 6.0 * t[2]) * (1.0 / 256.0);
        }
    }
}

#[cfg(target_arch = "x86_64")]
mod avx {
    use std::arch::x86_64::*;

    /// One row of `downsample`: `src` points at column -2 of source row `2y - 2`; the vertical
    /// 5-tap pass over `lanes` columns (a multiple of 8, at least `2 w + 8`) into `tmp`, then the
    /// horizontal pass at every column and the even ones kept, `w` outputs into `out`.
    #[target_feature(enable = "avx2,fma")]
    pub(super) unsafe fn downsample_row(
        src: *const f32,
        stride: usize,
        lanes: usize,
        tmp: *mut f32,
        out: *mut f32,
        w: usize,
    ) {
        let (four, six, k) = (
            _mm256_set1_ps(4.0),
            _mm256_set1_ps(6.0),
            _mm256_set1_ps(1.0 / 256.0),
        );
        let mut c = 0;
        while c < lanes {
            let p = src.add(c);
            let r0 = _mm256_loadu_ps(p);
            let r1 = _mm256_loadu_ps(p.add(stride));
            let r2 = _mm256_loadu_ps(p.add(2 * stride));
            let r3 = _mm256_loadu_ps(p.add(3 * stride));
            let r4 = _mm256_loadu_ps(p.add(4 * stride));
            let v = _mm256_fmadd_ps(
                six,
                r2,
                _mm256_fmadd_ps(four, _mm256_add_ps(r1, r3), _mm256_add_ps(r0, r4)),
            );
            _mm256_storeu_ps(tmp.add(c), v);
            c += 8;
        }
        // Horizontal pass at columns 2x .. 2x + 16, then the even lanes: 8 outputs.
        let h = |i: usize| {
            let t = tmp.add(i);
            _mm256_fmadd_ps(
                six,
                _mm256_loadu_ps(t.add(2)),
                _mm256_fmadd_ps(
                    four,
                    _mm256_add_ps(_mm256_loadu_ps(t.add(1)), _mm256_loadu_ps(t.add(3))),
                    _mm256_add_ps(_mm256_loadu_ps(t), _mm256_loadu_ps(t.add(4))),
                ),
            )
        };
        let mut x = 0;
        while x + 8 <= w {
            let (a, b) = (h(2 * x), h(2 * x + 8));
            // [a0 a2 b0 b2 | a4 a6 b4 b6] -> [a0 a2 a4 a6 b0 b2 b4 b6]
            let e = _mm256_shuffle_ps::<0b10_00_10_00>(a, b);
            let e = _mm256_castpd_ps(_mm256_permute4x64_pd::<0b11_01_10_00>(_mm256_castps_pd(e)));
            _mm256_storeu_ps(out.add(x), _mm256_mul_ps(e, k));
            x += 8;
        }
        while x < w {
            let t = tmp.add(2 * x);
            *out.add(x) =
                (*t + *t.add(4) + 4.0 * (*t.add(1) + *t.add(3)) + 6.0 * *t.add(2)) * (1.0 / 256.0);
            x += 1;
        }
    }
}

/// Scharr derivatives `[-3 0 3; -10 0 10; -3 0 3] / 32` (grey levels per pixel) of the `w x h`
/// region of `level` whose top-left pixel is `(x0, y0)` (may start in the padding, at least one
/// pixel inside it), written row-major into `gx` and `gy`. (The detector computes the same per row;
/// this is the reference its test checks against.)
#[cfg(test)]
pub(crate) fn scharr(
    level: &Level,
    x0: isize,
    y0: isize,
    w: usize,
    h: usize,
    gx: &mut Vec<f32>,
    gy: &mut Vec<f32>,
) {
    gx.resize(w * h, 0.0);
    gy.resize(w * h, 0.0);
    let s = level.stride;
    let first =
        ((y0 + level.pad as isize - 1) as usize) * s + (x0 + level.pad as isize - 1) as usize;
    for y in 0..h {
        let a = &level.img[first + y * s..first + y * s + w + 2];
        let b = &level.img[first + (y + 1) * s..first + (y + 1) * s + w + 2];
        let c = &level.img[first + (y + 2) * s..first + (y + 2) * s + w + 2];
        let (ox, oy) = (&mut gx[y * w..(y + 1) * w], &mut gy[y * w..(y + 1) * w]);
        for x in 0..w {
            ox[x] = (3.0 * (a[x + 2] - a[x] + c[x + 2] - c[x]) + 10.0 * (b[x + 2] - b[x]))
                * (1.0 / 32.0);
            oy[x] = (3.0 * (c[x] - a[x] + c[x + 2] - a[x + 2]) + 10.0 * (c[x + 1] - a[x + 1]))
                * (1.0 / 32.0);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn levels_and_gradients() {
        let img = GrayImage::from_fn(100, 60, |x, y| 2.0 * x as f32 + 0.5 * y as f32);
        assert_eq!(level_count(100, 60, 3, 21), 2);
        assert_eq!(level_count(640, 480, 3, 21), 4);
        let mut p = Pyramid::default();
        p.build(&img, 2, 8);
        let (mut gx, mut gy) = (Vec::new(), Vec::new());
        scharr(p.level(0), 50, 30, 1, 1, &mut gx, &mut gy);
        assert!((gx[0] - 2.0).abs() < 1e-4 && (gy[0] - 0.5).abs() < 1e-4);
        let l1 = p.level(1);
        assert_eq!((l1.w, l1.h), (50, 30));
        // A linear ramp stays linear: level-1 pixel x is level-0 pixel 2x.
        let v = l1.img[l1.idx(10, 10)];
        assert!((v - (2.0 * 20.0 + 0.5 * 20.0)).abs() < 1e-3, "{v}");
        scharr(l1, 10, 10, 1, 1, &mut gx, &mut gy);
        assert!((gx[0] - 4.0).abs() < 1e-3);
    }

    #[test]
    fn lazy_levels_are_those_of_the_frame_built_last() {
        // A coarse level made for one frame, its buffer reused for the next, or not read at all
        // for a frame: each level read is the blur of the frame last built, as a fresh pyramid
        // makes it, bit for bit.
        let a = GrayImage::from_fn(160, 120, |x, y| ((x * 7 + y * 13) % 29) as f32);
        let b = GrayImage::from_fn(160, 120, |x, y| ((x * 3 + y * 5) % 17) as f32 * 9.0);
        let fresh = |img: &GrayImage| {
            let mut p = Pyramid::default();
            p.build(img, 3, 8);
            p.make_all();
            (1..3).map(|k| p.level(k).img.clone()).collect::<Vec<_>>()
        };
        let (want_a, want_b) = (fresh(&a), fresh(&b));
        assert_ne!(want_a, want_b);
        let mut p = Pyramid::default();
        p.build(&a, 3, 8);
        assert_eq!(p.level(2).img, want_a[1]);
        p.build(&b, 3, 8);
        assert_eq!(p.level(1).img, want_b[0]);
        p.build(&a, 3, 8);
        p.build(&b, 3, 8);
        assert_eq!(p.level(2).img, want_b[1]);
        assert_eq!(p.level(1).img, want_b[0]);
    }
}
