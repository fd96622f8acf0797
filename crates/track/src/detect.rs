//! Shi–Tomasi corner detection ("good features to track"), with an optional per-cell quota.
//!
//! The response of a pixel is the minimum eigenvalue of the structure tensor summed over a
//! `block_size` square of Scharr gradients (of the tracker's finest pyramid level, whose border is
//! replicated, so corners at the border are found). Candidates are the local maxima
//! (3x3) whose response is at least `quality_level` times the best response of the image; they are
//! taken by decreasing response, each one at least `min_distance` from every feature taken before
//! and with a tracking window that passes the tracker's own minimum-eigenvalue test (a feature the
//! tracker would drop at once is not detected). With a grid, every cell first gets its quota of its
//! best candidates; the rest of the budget then goes to the best remaining candidates of the image.

//!
//! Cost: the response is computed one row at a time (Scharr, the three products, their box sums
//! in a ring of `block_size` rows; for the default block of 3 each sum is one pass, the vertical
//! one fused with the eigenvalue), so everything but the response image stays in cache; the loops
//! are plain element-wise code compiled for AVX2 when the processor has it (`vector_method!`);
//! the local maxima are found with whole-row maxima, and candidates are sorted as packed 64-bit
//! keys.

use crate::lk::{window_min_eig, Window};
use crate::pyramid::Level;
use crate::DetectionRegion;

/// A candidate as one sort key: the response's bits inverted (best first: responses are positive,
/// so their bits order like them), then the row, then the column.
#[inline]
fn cand_key(r: f32, x: usize, y: usize) -> u64 {
    ((!r.to_bits() as u64) << 32) | ((y as u64) << 16) | x as u64
}

#[inline]
fn cand_xy(key: u64) -> (u32, u32) {
    ((key & 0xFFFF) as u32, ((key >> 16) & 0xFFFF) as u32)
}

/// Buffers of the detector, reused from one detection to the next.
#[derive(Clone, Debug, Default)]
pub(crate) struct Detector {
    /// One row of the three gradient products, `w + block - 1` wide.
    prod: [Vec<f32>; 3],
    /// Ring of `block` rows of the products' horizontal box sums (`w` wide), per product.
    ring: [Vec<f32>; 3],
    /// The box sums of one output row.
    acc: [Vec<f32>; 3],
    resp: Vec<f32>,
    /// Column maxima of three response rows, and the local-maximum flags of a row.
    colmax: Vec<f32>,
    flags: Vec<u32>,
    cands: Vec<u64>,
    state: Vec<u8>,
    occ: Occupancy,
}

/// Run `$body` (an `#[inline(always)]` method call on `$self`) compiled for AVX-512 (F and BW) or
/// for AVX2 and FMA when the processor has them: LLVM then vectorises its plain element-wise loops
/// with 16 or 8 lanes instead of SSE2's 4 (AVX-512: the first frame's detection 7 % faster on an
/// AMD Zen 4, `docs/benchmarks.md` "Session 20"). The response is element-wise (no sum changes
/// order), so the paths detect the same features. (A closure handed to a `target_feature`
/// function is not reliably inlined into it, so the wrapper is a method of its own.)
macro_rules! vector_method {
    ($name:ident => $body:ident($($arg:ident: $ty:ty),*)) => {
        fn $name(&mut self, $($arg: $ty),*) {
            #[cfg(target_arch = "x86_64")]
            {
                #[target_feature(enable = "avx512f,avx512bw,avx2,fma")]
                unsafe fn avx512(d: &mut Detector, $($arg: $ty),*) {
                    d.$body($($arg),*)
                }
                if crate::simd::avx512() {
                    // SAFETY: AVX-512F/BW, AVX2 and FMA are present (checked at run time); the
                    // body is safe code.
                    unsafe { avx512(self, $($arg),*) };
                    return;
                }
                #[target_feature(enable = "avx2,fma")]
                unsafe fn avx2(d: &mut Detector, $($arg: $ty),*) {
                    d.$body($($arg),*)
                }
                if crate::simd::avx2() {
                    // SAFETY: AVX2 and FMA are present (checked at run time); the body is safe
                    // code.
                    unsafe { avx2(self, $($arg),*) };
                    return;
                }
            }
            self.$body($($arg),*)
        }
    };
}

/// How candidates are shared out.
pub(crate) struct Quota<'a> {
    /// Grid columns.
    pub cols: usize,
    /// Grid rows.
    pub rows: usize,
    /// Features still allowed per cell (row-major); decremented as features are taken.
    pub per_cell: &'a mut [u32],
    /// After the cells' quotas, fill the remaining budget by response anywhere.
    pub global_fill: bool,
    /// Largest number of features to take.
    pub max_new: usize,
}

/// Settings of one detection.
#[derive(Clone, Copy, Debug)]
pub(crate) struct DetectConfig {
    pub block_size: usize,
    pub quality_level: f32,
    pub min_distance: f32,
    pub margin: f32,
    pub min_eig: f32,
}

/// Grid cell of `(x, y)` in an image of `w x h`.
pub(crate) fn cell_of(x: f32, y: f32, w: usize, h: usize, cols: usize, rows: usize) -> usize {
    let cx = ((x.max(0.0) * cols as f32 / w as f32) as usize).min(cols - 1);
    let cy = ((y.max(0.0) * rows as f32 / h as f32) as usize).min(rows - 1);
    cy * cols + cx
}

/// Points already taken, bucketed for the minimum-distance test (cells of `min_distance`; each
/// cell's points are a linked list through `next`, so nothing is allocated per point).
#[derive(Clone, Debug, Default)]
struct Occupancy {
    cell: f32,
    gw: usize,
    gh: usize,
    min_d2: f32,
    head: Vec<u32>,
    next: Vec<u32>,
    pts: Vec<[f32; 2]>,
}

/// End of a cell's list.
const NONE: u32 = u32::MAX;

impl Occupancy {
    fn reset(&mut self, w: usize, h: usize, min_distance: f32) {
        self.cell = min_distance.max(1.0);
        self.gw = (w as f32 / self.cell).ceil() as usize + 1;
        self.gh = (h as f32 / self.cell).ceil() as usize + 1;
        self.min_d2 = if min_distance > 0.0 {
            min_distance * min_distance
        } else {
            0.0
        };
        self.head.clear();
        self.head.resize(self.gw * self.gh, NONE);
        self.next.clear();
        self.pts.clear();
    }
    fn bucket(&self, p: [f32; 2]) -> (usize, usize) {
        let bx = ((p[0].max(0.0) / self.cell) as usize).min(self.gw - 1);
        let by = ((p[1].max(0.0) / self.cell) as usize).min(self.gh - 1);
        (bx, by)
    }
    fn free(&self, p: [f32; 2]) -> bool {
        if self.min_d2 <= 0.0 {
            return true;
        }
        let (bx, by) = self.bucket(p);
        for y in by.saturating_sub(1)..(by + 2).min(self.gh) {
            for x in bx.saturating_sub(1)..(bx + 2).min(self.gw) {
                let mut i = self.head[y * self.gw + x];
                while i != NONE {
                    let q = self.pts[i as usize];
                    let (dx, dy) = (q[0] - p[0], q[1] - p[1]);
                    if dx * dx + dy * dy < self.min_d2 {
                        return false;
                    }
                    i = self.next[i as usize];
                }
            }
        }
        true
    }
    fn insert(&mut self, p: [f32; 2]) {
        let (bx, by) = self.bucket(p);
        let c = by * self.gw + bx;
        self.pts.push(p);
        self.next.push(self.head[c]);
        self.head[c] = (self.pts.len() - 1) as u32;
    }
}

/// The smaller eigenvalue of the structure tensor `[a b; b c]`: non-finite (never for finite
/// images) and rounding below zero both give 0.
#[inline(always)]
fn min_eigenvalue(a: f32, b: f32, c: f32) -> f32 {
    let l = ((a + c) - ((a - c) * (a - c) + 4.0 * b * b).sqrt()) * 0.5;
    if l > 0.0 && l < f32::INFINITY {
        l
    } else {
        0.0
    }
}

impl Detector {
    // Minimum-eigenvalue response of every pixel of `l0` (row-major, `w x h`).
    vector_method!(response => response_body(l0: &Level, block: usize));

    #[inline(always)]
    fn response_body(&mut self, l0: &Level, block: usize) {
        let (w, h) = (l0.w, l0.h);
        let rb = block / 2;
        let ew = w + 2 * rb;
        for k in 0..3 {
            self.prod[k].resize(ew, 0.0);
            self.ring[k].resize(block * w, 0.0);
            self.acc[k].resize(w, 0.0);
        }
        self.resp.resize(w * h, 0.0);
        let s = l0.stride;
        // Gradient row j is image row j - rb, columns -rb .. w + rb (inside the replicated
        // padding, which is at least rb + 2 wide).
        for j in 0..h + 2 * rb {
            let first = (j + l0.pad - rb - 1) * s + (l0.pad - rb - 1);
            let a = &l0.img[first..first + ew + 2];
            let b = &l0.img[first + s..first + s + ew + 2];
            let c = &l0.img[first + 2 * s..first + 2 * s + ew + 2];
            let [pxx, pxy, pyy] = &mut self.prod;
            let (pxx, pxy, pyy) = (&mut pxx[..ew], &mut pxy[..ew], &mut pyy[..ew]);
            for x in 0..ew {
                // Scharr, [-3 0 3; -10 0 10; -3 0 3] / 32 and its transpose.
                let gx = (3.0 * (a[x + 2] - a[x] + c[x + 2] - c[x]) + 10.0 * (b[x + 2] - b[x]))
                    * (1.0 / 32.0);
                let gy = (3.0 * (c[x] - a[x] + c[x + 2] - a[x + 2]) + 10.0 * (c[x + 1] - a[x + 1]))
                    * (1.0 / 32.0);
                pxx[x] = gx * gx;
                pxy[x] = gx * gy;
                pyy[x] = gy * gy;
            }
            let slot = (j % block) * w;
            for k in 0..3 {
                let (p, out) = (&self.prod[k], &mut self.ring[k][slot..slot + w]);
                if block == 3 {
                    // The default block in one pass (the general form below makes three).
                    let (p0, p1, p2) = (&p[..w], &p[1..w + 1], &p[2..w + 2]);
                    for ((o, &x0), (&x1, &x2)) in out.iter_mut().zip(p0).zip(p1.iter().zip(p2)) {
                        *o = x0 + x1 + x2;
                    }
                    continue;
                }
                out.copy_from_slice(&p[..w]);
                for i in 1..block {
                    for (o, &v) in out.iter_mut().zip(&p[i..i + w]) {
                        *o += v;
                    }
                }
            }
            // Output row y covers gradient rows y .. y + block - 1 (image rows y - rb ..= y + rb).
            if j + 1 < block {
                continue;
            }
            let y = j + 1 - block;
            if block == 3 {
                // The ring's three rows summed and the eigenvalue taken in one pass.
                let [r0, r1, r2] = &self.ring;
                let (a0, a1, a2) = (&r0[..w], &r0[w..2 * w], &r0[2 * w..3 * w]);
                let (b0, b1, b2) = (&r1[..w], &r1[w..2 * w], &r1[2 * w..3 * w]);
                let (c0, c1, c2) = (&r2[..w], &r2[w..2 * w], &r2[2 * w..3 * w]);
                let out = &mut self.resp[y * w..(y + 1) * w];
                let rows = a0.iter().zip(a1).zip(a2).zip(b0.iter().zip(b1).zip(b2));
                for ((o, (((&a0, &a1), &a2), ((&b0, &b1), &b2))), ((&c0, &c1), &c2)) in
                    out.iter_mut().zip(rows).zip(c0.iter().zip(c1).zip(c2))
                {
                    *o = min_eigenvalue(a0 + a1 + a2, b0 + b1 + b2, c0 + c1 + c2);
                }
                continue;
            }
            let [sa, sb, sc] = &mut self.acc;
            let (sa, sb, sc) = (&mut sa[..w], &mut sb[..w], &mut sc[..w]);
            sa.copy_from_slice(&self.ring[0][..w]);
            sb.copy_from_slice(&self.ring[1][..w]);
            sc.copy_from_slice(&self.ring[2][..w]);
            for r in 1..block {
                let o = r * w;
                for (a, &v) in sa.iter_mut().zip(&self.ring[0][o..o + w]) {
                    *a += v;
                }
                for (b, &v) in sb.iter_mut().zip(&self.ring[1][o..o + w]) {
                    *b += v;
                }
                for (c, &v) in sc.iter_mut().zip(&self.ring[2][o..o + w]) {
                    *c += v;
                }
            }
            let out = &mut self.resp[y * w..(y + 1) * w];
            for (((o, &a), &b), &c) in out.iter_mut().zip(&*sa).zip(&*sb).zip(&*sc) {
                *o = min_eigenvalue(a, b, c);
            }
        }
    }

    // Local maxima above the quality threshold, best first (ties by row, then column).
    // `best`, when given, replaces the image's best response in the quality threshold.
    vector_method!(candidates => candidates_body(w: usize, h: usize, cfg: &DetectConfig, best: Option<f32>));

    #[inline(always)]
    fn candidates_body(&mut self, w: usize, h: usize, cfg: &DetectConfig, best: Option<f32>) {
        self.cands.clear();
        // The best response, eight lanes at a time (the selects vectorise; `f32::max` would not).
        let mut lanes = [0f32; 8];
        let chunks = self.resp.chunks_exact(8);
        let rest = chunks.remainder();
        for c in chunks {
            for l in 0..8 {
                lanes[l] = if c[l] > lanes[l] { c[l] } else { lanes[l] };
            }
        }
        let max = lanes
            .iter()
            .chain(rest)
            .fold(0f32, |m, &v| if v > m { v } else { m });
        let max = best.unwrap_or(max);
        if max <= 0.0 {
            return;
        }
        let thr = (cfg.quality_level * max).max(f32::MIN_POSITIVE);
        // One pixel more than the tracker's margin, so that rounding cannot put a new feature out of
        // view at once; and no closer to the edge than the response's support (the Sobel
        // derivatives and the block), within which it reads replicated border pixels, not the
        // scene.
        let m = (cfg.margin.max(0.0).floor() as usize + 1).max(cfg.block_size / 2 + 1);
        if w <= 2 * m || h <= 2 * m {
            return;
        }
        self.colmax.resize(w, 0.0);
        self.flags.resize(w, 0);
        let r = &self.resp;
        for y in m..h - m {
            let (r0, r1, r2) = (
                &r[(y - 1) * w..y * w],
                &r[y * w..(y + 1) * w],
                &r[(y + 1) * w..(y + 2) * w],
            );
            for (((cm, &a), &b), &c) in self.colmax.iter_mut().zip(r0).zip(r1).zip(r2) {
                let ab = if a > b { a } else { b };
                *cm = if ab > c { ab } else { c };
            }
            // A local maximum: no neighbour above it (ties are all maxima), as OpenCV's dilation
            // test.
            let cm = &self.colmax;
            let n = w - 2 * m;
            let fl = &mut self.flags[..n];
            let nb = cm[m - 1..].iter().zip(&cm[m..]).zip(&cm[m + 1..]);
            for ((f, &v), ((&l, &c), &rr)) in fl.iter_mut().zip(&r1[m..w - m]).zip(nb) {
                let lc = if l > c { l } else { c };
                let top = if lc > rr { lc } else { rr };
                *f = ((v >= thr) & (v >= top)) as u32;
            }
            // Flags are sparse: skip eight at a time.
            for (k, f8) in self.flags[..n].chunks(8).enumerate() {
                if f8.iter().fold(0, |a, &f| a | f) == 0 {
                    continue;
                }
                for (i, &f) in f8.iter().enumerate() {
                    if f != 0 {
                        let x = m + 8 * k + i;
                        self.cands.push(cand_key(r1[x], x, y));
                    }
                }
            }
        }
        self.cands.sort_unstable();
    }

    /// Detect corners in `l0` inside `region`, keeping `min_distance` from `existing` and among
    /// themselves, shared out by `quota`. Returns the new features, best first.
    pub fn detect(
        &mut self,
        l0: &Level,
        cfg: &DetectConfig,
        region: &DetectionRegion,
        existing: &[[f32; 2]],
        quota: Quota<'_>,
        window: &mut Window,
    ) -> Vec<[f32; 2]> {
        let (w, h) = (l0.w, l0.h);
        self.response(l0, cfg.block_size);
        // The region's best corner sets the quality threshold, and only its pixels are candidates.
        self.candidates(w, h, cfg, region.best_response(&self.resp, w, h));
        if !region.is_everywhere() {
            self.cands.retain(|&k| {
                let (x, y) = cand_xy(k);
                region.allows(x, y)
            });
        }
        let occ = &mut self.occ;
        occ.reset(w, h, cfg.min_distance);
        for &p in existing {
            occ.insert(p);
        }
        let mut out = Vec::new();
        if quota.max_new == 0 || quota.cols == 0 || quota.rows == 0 {
            return out;
        }
        // 0: untried, 1: taken, 2: refused for good (too close to a taken one, or low texture).
        self.state.clear();
        self.state.resize(self.cands.len(), 0);
        let passes: &[bool] = if quota.global_fill {
            &[true, false]
        } else {
            &[true]
        };
        for &by_cell in passes {
            for (i, &key) in self.cands.iter().enumerate() {
                if out.len() >= quota.max_new {
                    return out;
                }
                if self.state[i] != 0 {
                    continue;
                }
                let (x, y) = cand_xy(key);
                let p = [x as f32, y as f32];
                let cell = cell_of(p[0], p[1], w, h, quota.cols, quota.rows);
                if by_cell && quota.per_cell[cell] == 0 {
                    continue;
                }
                if !occ.free(p) || window_min_eig(l0, p[0], p[1], window) < cfg.min_eig {
                    self.state[i] = 2;
                    continue;
                }
                self.state[i] = 1;
                occ.insert(p);
                quota.per_cell[cell] = quota.per_cell[cell].saturating_sub(1);
                out.push(p);
            }
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::pyramid::Pyramid;
    use crate::GrayImage;

    /// The response by its definition, one pixel at a time in f64: Scharr gradients of the padded
    /// level, their products summed over the block, the smaller eigenvalue.
    fn reference(l0: &Level, x: usize, y: usize, block: usize) -> f64 {
        let at = |x: isize, y: isize| {
            let i = (y + l0.pad as isize) as usize * l0.stride + (x + l0.pad as isize) as usize;
            l0.img[i] as f64
        };
        let rb = (block / 2) as isize;
        let (mut a, mut b, mut c) = (0.0, 0.0, 0.0);
        for dy in -rb..=rb {
            for dx in -rb..=rb {
                let (u, v) = (x as isize + dx, y as isize + dy);
                let gx = (3.0
                    * (at(u + 1, v - 1) - at(u - 1, v - 1) + at(u + 1, v + 1) - at(u - 1, v + 1))
                    + 10.0 * (at(u + 1, v) - at(u - 1, v)))
                    / 32.0;
                let gy = (3.0
                    * (at(u - 1, v + 1) - at(u - 1, v - 1) + at(u + 1, v + 1) - at(u + 1, v - 1))
                    + 10.0 * (at(u, v + 1) - at(u, v - 1)))
                    / 32.0;
                a += gx * gx;
                b += gx * gy;
                c += gy * gy;
            }
        }
        (((a + c) - ((a - c) * (a - c) + 4.0 * b * b).sqrt()) * 0.5).max(0.0)
    }

    #[test]
    fn the_response_is_the_structure_tensors_smaller_eigenvalue_for_every_block() {
        // A texture with corners everywhere, and its image edge (replicated border) included.
        let img = GrayImage::from_fn(53, 41, |x, y| {
            let (x, y) = (x as f32, y as f32);
            128.0 + 60.0 * (0.37 * x).sin() * (0.23 * y + 0.5).cos() + 20.0 * (0.11 * x * y).sin()
        });
        for block in [3usize, 5, 7] {
            let mut pyr = Pyramid::default();
            pyr.build(&img, 1, block / 2 + 2);
            let l0 = pyr.level(0);
            let mut d = Detector::default();
            d.response(l0, block);
            let mut worst = 0.0f64;
            for y in 0..l0.h {
                for x in 0..l0.w {
                    let want = reference(l0, x, y, block);
                    let got = d.resp[y * l0.w + x] as f64;
                    worst = worst.max((got - want).abs() / want.abs().max(1.0));
                }
            }
            assert!(worst < 1e-3, "block {block}: relative error {worst}");
        }
    }

    /// The texture test of a corner (`window_min_eig`) gives the template's smaller eigenvalue to
    /// the last bit, on whole pixels inside the image (its sums only) and at the edge (the whole
    /// template), for the tracker's window sizes.
    #[test]
    fn the_texture_test_is_the_templates_eigenvalue() {
        let img = GrayImage::from_fn(97, 83, |x, y| {
            let (x, y) = (x as f32, y as f32);
            120.0 + 50.0 * (0.41 * x).sin() * (0.29 * y + 0.3).cos() + 25.0 * (0.07 * x * y).sin()
        });
        for win in [9usize, 15, 21, 31] {
            let mut pyr = Pyramid::default();
            pyr.build(&img, 1, win / 2 + 4);
            let l0 = pyr.level(0);
            let (mut fast, mut full) = (Window::new(win), Window::new(win));
            let mut inside = 0;
            for y in (0..l0.h).step_by(3) {
                for x in (0..l0.w).step_by(2) {
                    let p = [x as f32, y as f32];
                    let got = window_min_eig(l0, p[0], p[1], &mut fast);
                    let want = match crate::lk::build_template(l0, p, &mut full) {
                        Some(t) if t.invertible => t.min_eig,
                        _ => 0.0,
                    };
                    assert_eq!(got.to_bits(), want.to_bits(), "window {win} at {p:?}");
                    inside += usize::from(got > 0.0);
                }
            }
            assert!(inside > 100, "window {win}: {inside} textured windows");
        }
    }
}
