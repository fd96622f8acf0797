//! Appearance monitoring: a feature whose centre no longer looks as it did when it was detected is
//! lost (Shi & Tomasi, "Good features to track", CVPR 1994, §3: feature monitoring against the
//! first frame's window).
//!
//! The frame-to-frame tests (residual, correlation, forward–backward) compare a window with the
//! previous frame's. A feature that a moving outline covers a pixel per frame passes them all: the
//! window slides along with the outline (a table point the sliding board covers follows the
//! board's end; a point beside a turning link follows its edge), and its distances to other such
//! points stay constant enough to make a false body. So each feature keeps the `9 x 9` patch
//! around it at detection and, once it has moved, the patch around its tracked position, turned by
//! the rotation the rigid refinement measured, is correlated with it every frame. The window's
//! centre is the feature's own point: when something else covers it the correlation falls,
//! however well the outer window matched. A window straddling a link's outline, which the
//! 21-pixel test already copes with, keeps a centre on the link.
//!
//! Measured offline on two simulated toy trials (seeds 1 and 17; `docs/results.md`, session 6).
//! Of the features that moved and ended within 1 px of the truth, none fell below 0.7 in any frame
//! (the least was 0.77). Of those more than 3 px off, 58–68 % did
//! ([`crate::TrackerParams::min_appearance_correlation`], 0.7 by default).
//!
//! With [`crate::TrackerParams::realign`] (off by default), a feature that fails the test is
//! looked for by its patch ([`realign`]) within 1.5 px, and stays tracked where the patch matches
//! again well ([`REALIGN_MIN_CORRELATION`]): the frame-to-frame
//! window beside another surface (the scissors' pivot) drifts a tenth of a pixel per frame towards
//! that surface's motion until the centre fails, while the point itself is in view beside it. On
//! the simulated push of `scripts/compare_opencv.sh` this keeps 4 more of the 447 points seen in
//! every frame (398 -> 402 of them within 1 px of the truth), with no more gross errors and none
//! tracked while hidden. It is off because a patch can also match a look-alike of its texture:
//! in the pipeline it split a link of the harsh-light pliers into two bodies
//! (`docs/benchmarks.md`, session 16).

use crate::lk::bilinear_noise_factor;
use crate::pyramid::Level;
use crate::simd;

/// Half-width of the monitored patch (a `9 x 9` patch).
pub(crate) const HW: usize = 4;
/// Pixels of the monitored patch.
pub(crate) const LEN: usize = (2 * HW + 1) * (2 * HW + 1);
/// Row length of the vector sampler's output: the patch's row rounded up to whole AVX lanes.
const ROW: usize = (2 * HW + 1).div_ceil(simd::LANES) * simd::LANES;
/// Values of a patch in rows of [`ROW`] (the lanes beyond the patch's row are padding).
const PADDED_LEN: usize = (2 * HW + 1) * ROW;
/// A feature is monitored once it is this far (pixels) from where it was detected; before, the
/// frame-to-frame tests see all there is.
pub(crate) const MIN_TRAVEL_PX: f32 = 0.5;
/// Mean bilinear noise factor over uniformly distributed sub-pixel offsets: `(2/3)^2`.
const MEAN_BILINEAR_NOISE: f32 = 4.0 / 9.0;

/// A feature's reference appearance.
#[derive(Clone, Debug)]
pub(crate) struct Reference {
    /// Where it was detected.
    pub origin: [f32; 2],
    /// The patch there, less its mean (the correlation needs nothing else of it), in rows of
    /// [`ROW`] values as the vector sampler writes the current patch, 0 in the padding.
    pub centred: [f32; PADDED_LEN],
    /// The patch's mean.
    pub mean: f32,
    /// Sum of squares of `centred`.
    pub energy: f32,
    /// Noise variance of the patch's pixels, relative to a pixel's.
    pub noise_factor: f32,
    /// Rotation of the feature's surface since detection (radians, image frame), summed from the
    /// rigid refinement's frame-to-frame estimates.
    pub turn: f32,
}

impl Reference {
    /// `centred` without the row padding: sample `i` of the patch, row-major.
    fn values(&self) -> [f32; LEN] {
        std::array::from_fn(|i| self.centred[(i / (2 * HW + 1)) * ROW + i % (2 * HW + 1)])
    }
}

/// Whether the sample at `(fx, fy)` of the patch around `c`, turned by `(cs, sn)`, lies on the
/// image (within its outermost pixel centres).
#[inline]
fn on_image(level: &Level, c: [f32; 2], cs: f32, sn: f32, fx: f32, fy: f32) -> bool {
    let x = c[0] + cs * fx - sn * fy;
    let y = c[1] + sn * fx + cs * fy;
    x >= 0.0 && y >= 0.0 && x <= (level.w - 1) as f32 && y <= (level.h - 1) as f32
}

/// The `9 x 9` patch of `level` around `c`, turned by `theta`, bilinear; `None` when a sample
/// falls outside the padded image.
pub(crate) fn sample(level: &Level, c: [f32; 2], theta: f32) -> Option<[f32; LEN]> {
    let (sn, cs) = theta.sin_cos();
    let pad = level.pad as f32;
    let (maxx, maxy) = (
        (level.w + 2 * level.pad) as f32 - 2.0,
        (level.h + 2 * level.pad) as f32 - 2.0,
    );
    let h = HW as f32;
    // The patch is a turned square: it is inside when its four corners are.
    for (fx, fy) in [(-h, -h), (h, -h), (-h, h), (h, h)] {
        let x = c[0] + cs * fx - sn * fy + pad;
        let y = c[1] + sn * fx + cs * fy + pad;
        if !(x >= 0.0 && y >= 0.0 && x <= maxx && y <= maxy) {
            return None;
        }
    }
    let mut out = [0.0f32; LEN];
    let img = &level.img;
    let stride = level.stride;
    // Row starts step by (-sin, cos), samples along a row by (cos, sin).
    let (mut rx, mut ry) = (c[0] - cs * h + sn * h + pad, c[1] - sn * h - cs * h + pad);
    for row in out.chunks_exact_mut(2 * HW + 1) {
        let (mut x, mut y) = (rx, ry);
        for v in row.iter_mut() {
            // Inside by the corner test, so the truncation is the floor and the index in range.
            let (x0, y0) = (x as usize, y as usize);
            let (ax, ay) = (x - x0 as f32, y - y0 as f32);
            let i = y0 * stride + x0;
            let top = img[i] + (img[i + 1] - img[i]) * ax;
            let bottom = img[i + stride] + (img[i + stride + 1] - img[i + stride]) * ax;
            *v = top + (bottom - top) * ay;
            x += cs;
            y += sn;
        }
        rx -= sn;
        ry += cs;
    }
    Some(out)
}

/// The reference of a feature detected at `p` in `level`, or `None` at the image's edge (such a
/// feature is not monitored).
pub(crate) fn reference(level: &Level, p: [f32; 2]) -> Option<Reference> {
    let patch = sample(level, p, 0.0)?;
    let mean = patch.iter().sum::<f32>() / LEN as f32;
    let mut energy = 0.0;
    let mut centred = [0.0f32; PADDED_LEN];
    for (row, values) in centred
        .chunks_exact_mut(ROW)
        .zip(patch.chunks_exact(2 * HW + 1))
    {
        for (c, v) in row.iter_mut().zip(values) {
            *c = v - mean;
            energy += *c * *c;
        }
    }
    Some(Reference {
        origin: p,
        centred,
        mean,
        energy,
        noise_factor: bilinear_noise_factor(p[0] - p[0].floor(), p[1] - p[1].floor()),
        turn: 0.0,
    })
}

/// Whether a feature now at `q` in `level` still looks like its reference: its [`appearance`] is
/// at least `min`, or not judged.
#[cfg(test)]
pub(crate) fn still_matches(
    level: &Level,
    q: [f32; 2],
    r: &Reference,
    noise_var: f32,
    min: f32,
) -> bool {
    appearance(level, q, r, noise_var).is_none_or(|c| c >= min)
}

/// How a feature now at `q` in `level` looks like its reference: the correlation of the two
/// patches, corrected for the frames' pixel noise of variance `noise_var` (as the tracker's own
/// correlation test, [`crate::lk::noise_corrected`]). `None` (not judged: the other tests decide)
/// for a feature near where it was detected, a flat patch, or a patch that leaves the padded image
/// or has less than half its samples on the image.
pub(crate) fn appearance(level: &Level, q: [f32; 2], r: &Reference, noise_var: f32) -> Option<f32> {
    if (q[0] - r.origin[0]).hypot(q[1] - r.origin[1]) < MIN_TRAVEL_PX {
        return None;
    }
    let (sn, cs) = r.turn.sin_cos();
    if patch_is_cut(level, q, cs, sn) {
        return cut_patch_appearance(level, q, r, noise_var);
    }
    // The turned patch, sampled by the rigid refinement's vector kernel in rows of `ROW` values
    // (the first `2 HW + 1` of each are the patch's); the scalar sampler where that kernel's wider
    // reach leaves the padded image.
    let mut rows = [0.0f32; PADDED_LEN];
    let sampler = simd::RotSample {
        img: &level.img,
        stride: level.stride,
        pad: level.pad,
        rows: level.rows,
        hw: HW,
        win: 2 * HW + 1,
        wp: ROW,
    };
    if sampler.sample(q, cs, sn, &mut rows).is_none() {
        let now = sample(level, q, r.turn)?;
        for (row, patch) in rows.chunks_exact_mut(ROW).zip(now.chunks_exact(2 * HW + 1)) {
            row[..2 * HW + 1].copy_from_slice(patch);
        }
    }
    let n = LEN as f32;
    // The reference is centred, so its products with `now` need no mean of `now`; `now` less the
    // reference's mean keeps the sums small (f32 would lose a flat patch's variance in Σb²). The
    // sums are kept per lane of whole rows (the padding lanes masked out), which the compiler
    // turns into vector operations; a single running sum would make each addition wait on the
    // one before.
    let lane_in_patch: [f32; ROW] = std::array::from_fn(|c| if c < 2 * HW + 1 { 1.0 } else { 0.0 });
    let (mut ab, mut b1, mut bb) = ([0.0f32; ROW], [0.0f32; ROW], [0.0f32; ROW]);
    for (a_row, b_row) in r.centred.chunks_exact(ROW).zip(rows.chunks_exact(ROW)) {
        for c in 0..ROW {
            let b = (b_row[c] - r.mean) * lane_in_patch[c];
            ab[c] += a_row[c] * b;
            b1[c] += b;
            bb[c] += b * b;
        }
    }
    let (sab, sb, sbb) = (
        ab.iter().sum::<f32>(),
        b1.iter().sum::<f32>(),
        bb.iter().sum::<f32>(),
    );
    let sbb = sbb - sb * sb / n;
    corrected_correlation(sab, r.energy, sbb, n, r, noise_var)
}

/// The noise-corrected correlation of a reference and a patch from their centred sums over `n`
/// samples (`sab`, `saa`, `sbb`); `None` for a flat patch: nothing to compare (the low-texture
/// test is the tracker's).
fn corrected_correlation(
    sab: f32,
    saa: f32,
    sbb: f32,
    n: f32,
    r: &Reference,
    noise_var: f32,
) -> Option<f32> {
    if !(saa > 0.0 && sbb > 0.0) {
        return None;
    }
    let ncc = sab / (saa * sbb).sqrt();
    Some(crate::lk::noise_corrected(
        ncc,
        saa / n,
        noise_var * r.noise_factor,
        sbb / n,
        noise_var * MEAN_BILINEAR_NOISE,
    ))
}

/// Whether the `9 x 9` patch around `c`, turned by `(cs, sn)`, reaches beyond the image's outermost
/// pixel centres (into the replicated border).
fn patch_is_cut(level: &Level, c: [f32; 2], cs: f32, sn: f32) -> bool {
    let h = HW as f32;
    [(-h, -h), (h, -h), (-h, h), (h, h)]
        .iter()
        .any(|&(fx, fy)| !on_image(level, c, cs, sn, fx, fy))
}

/// [`appearance`] for a patch cut by the image's edge: the correlation over the samples that lie
/// on the image. The replicated border does not move with the scene, and a feature near the edge
/// would otherwise lose its correlation to pixels it never had (a point moving out of the view is
/// lost when it leaves it, `OutOfView`). With fewer than half the samples on the image there is too
/// little left to judge.
fn cut_patch_appearance(level: &Level, q: [f32; 2], r: &Reference, noise_var: f32) -> Option<f32> {
    let now = sample(level, q, r.turn)?;
    let (sn, cs) = r.turn.sin_cos();
    let h = HW as f32;
    let (mut n, mut sa, mut saa, mut sb, mut sbb, mut sab) = (0.0f32, 0.0, 0.0, 0.0, 0.0, 0.0);
    for (i, (&v, &a)) in now.iter().zip(&r.values()).enumerate() {
        let (fx, fy) = ((i % (2 * HW + 1)) as f32 - h, (i / (2 * HW + 1)) as f32 - h);
        if !on_image(level, q, cs, sn, fx, fy) {
            continue;
        }
        let b = v - r.mean;
        n += 1.0;
        sa += a;
        saa += a * a;
        sb += b;
        sbb += b * b;
        sab += a * b;
    }
    if n < 0.5 * LEN as f32 {
        return None;
    }
    let (saa, sbb) = (saa - sa * sa / n, sbb - sb * sb / n);
    corrected_correlation(sab - sa * sb / n, saa, sbb, n, r, noise_var)
}

/// `v` less its mean.
fn centre(v: &mut [f32; LEN]) {
    let m = v.iter().sum::<f32>() / LEN as f32;
    v.iter_mut().for_each(|x| *x -= m);
}

/// Most iterations of [`realign`].
const REALIGN_ITERATIONS: usize = 20;
/// [`realign`] stops when its update is below this, pixels.
const REALIGN_EPSILON_PX: f32 = 0.01;
/// Farthest [`realign`] moves a feature, pixels. The drifts it corrects on the simulated pushes
/// were 0.6-2 px when the monitor caught them; a feature the monitor catches later is already
/// farther off than a 9x9 patch's gradients lead back, and what the patch finds within reach of
/// it is a look-alike of its texture (the wood table's grain, the board's dust). With 2 px, 5 of
/// the toy's (seed 1) features kept that way went on to more than 5 px off; with 1.5 px and
/// [`REALIGN_MIN_CORRELATION`], none (`docs/benchmarks.md`, session 16).
pub(crate) const REALIGN_REACH_PX: f32 = 1.5;
/// Least noise-corrected correlation at which a realigned patch is accepted: more than the
/// monitor's threshold asks of a feature that was never off. Matches found again on the feature's
/// own surface correlate at 0.85-1 but for a few; look-alikes mostly at 0.7-0.85.
pub(crate) const REALIGN_MIN_CORRELATION: f32 = 0.85;
/// [`realign`] accepts only a patch whose variance is at least this many times its noise's, in
/// the reference and now: a correlation corrected by more than a factor of two is no evidence.
const REALIGN_MIN_SIGNAL_TO_NOISE: f32 = 2.0;

/// Find the feature again by its reference appearance: align the reference patch, turned by its
/// turn, with `level` near `q` (translation, Gauss–Newton, the patch's gain and bias compensated),
/// and return where it matches with a noise-corrected correlation of at least `min` (a textured
/// patch only, see [`REALIGN_MIN_SIGNAL_TO_NOISE`]; within [`REALIGN_REACH_PX`] of `q`). The gain
/// is kept within `max_gain` and its inverse, as the tracker's ([`crate::TrackerParams::max_gain`]).
///
/// Why: the frame-to-frame window is 21 pixels across, and near a moving outline part of it
/// moves with the other surface. There its estimate drifts a tenth of a pixel per frame towards
/// the other surface's motion (a point beside the scissors' pivot), and near the manipulator
/// the window's tests fail while the point itself is in plain view (a board point with the arm's
/// fingertip at its window's corner). The `9 x 9` patch of the point's own surface is where the
/// point is: the feature stays tracked, at the patch's position, when it is found there (Matthews,
/// Ishikawa & Baker, "The template update problem", PAMI 2004: correct the frame-to-frame estimate
/// by the first template). A point something else now covers has no match and stays lost.
pub(crate) fn realign(
    level: &Level,
    q: [f32; 2],
    r: &Reference,
    noise_var: f32,
    min: f32,
    max_gain: f32,
) -> Option<[f32; 2]> {
    let (sn, cs) = r.turn.sin_cos();
    // The reference is stored centred, with its sum of squares.
    let (a, saa) = (r.values(), r.energy);
    let mut p = q;
    for _ in 0..REALIGN_ITERATIONS {
        if patch_is_cut(level, p, cs, sn) {
            return None;
        }
        let mut b = sample(level, p, r.turn)?;
        let mut gx = sample(level, [p[0] + 0.5, p[1]], r.turn)?;
        let mut gy = sample(level, [p[0], p[1] + 0.5], r.turn)?;
        let xm = sample(level, [p[0] - 0.5, p[1]], r.turn)?;
        let ym = sample(level, [p[0], p[1] - 0.5], r.turn)?;
        for i in 0..LEN {
            gx[i] -= xm[i];
            gy[i] -= ym[i];
        }
        // The mean follows the shift: the Jacobian of the centred patch is the centred gradient.
        centre(&mut b);
        centre(&mut gx);
        centre(&mut gy);
        let sbb: f32 = b.iter().map(|v| v * v).sum();
        let gain = if sbb > 0.0 { (saa / sbb).sqrt() } else { 1.0 };
        let gain = gain.clamp(1.0 / max_gain, max_gain);
        let (mut hxx, mut hxy, mut hyy, mut bx, mut by) = (0.0f32, 0.0, 0.0, 0.0, 0.0);
        for i in 0..LEN {
            let e = a[i] - gain * b[i];
            let (jx, jy) = (gain * gx[i], gain * gy[i]);
            hxx += jx * jx;
            hxy += jx * jy;
            hyy += jy * jy;
            bx += jx * e;
            by += jy * e;
        }
        let det = hxx * hyy - hxy * hxy;
        if !(det > 0.0 && det.is_finite()) {
            return None;
        }
        let d = [(hyy * bx - hxy * by) / det, (hxx * by - hxy * bx) / det];
        p = [p[0] + d[0], p[1] + d[1]];
        let off = (p[0] - q[0]).hypot(p[1] - q[1]);
        if off.is_nan() || off > REALIGN_REACH_PX {
            return None;
        }
        if d[0].hypot(d[1]) < REALIGN_EPSILON_PX {
            break;
        }
    }
    if patch_is_cut(level, p, cs, sn) {
        return None;
    }
    let mut b = sample(level, p, r.turn)?;
    centre(&mut b);
    let (sbb, sab) = b
        .iter()
        .zip(&a)
        .fold((0.0f32, 0.0f32), |(bb, ab), (&x, &y)| {
            (bb + x * x, ab + x * y)
        });
    if !(saa > 0.0 && sbb > 0.0) {
        return None;
    }
    let n = LEN as f32;
    // The mean takes one of the samples' degrees of freedom, and as much of their noise.
    let dof = (n - 1.0) / n;
    let (noise_ref, noise_now) = (
        noise_var * r.noise_factor * dof,
        noise_var * MEAN_BILINEAR_NOISE * dof,
    );
    let (var_ref, var_now) = (saa / n, sbb / n);
    let textured = var_ref >= REALIGN_MIN_SIGNAL_TO_NOISE * noise_ref
        && var_now >= REALIGN_MIN_SIGNAL_TO_NOISE * noise_now;
    let ncc = sab / (saa * sbb).sqrt();
    let corrected = crate::lk::noise_corrected(ncc, var_ref, noise_ref, var_now, noise_now);
    (textured && corrected >= min).then_some(p)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::pyramid::Pyramid;
    use crate::synth::BlobTexture;

    fn level0(img: &crate::GrayImage) -> Pyramid {
        let mut p = Pyramid::default();
        p.build(img, 1, 12);
        p
    }

    /// `tex` turned by `theta` about (64, 64), 128 x 128.
    fn turned(tex: &BlobTexture, theta: f32) -> crate::GrayImage {
        let (s, c) = theta.sin_cos();
        tex.render(128, 128, |x, y| {
            let (dx, dy) = (x - 64.0, y - 64.0);
            (64.0 + c * dx + s * dy, 64.0 - s * dx + c * dy)
        })
    }

    /// Where `p` goes when the texture turns by `theta` about (64, 64).
    fn turned_point(p: [f32; 2], theta: f32) -> [f32; 2] {
        let (s, c) = theta.sin_cos();
        let (dx, dy) = (p[0] - 64.0, p[1] - 64.0);
        [64.0 + c * dx - s * dy, 64.0 + s * dx + c * dy]
    }

    #[test]
    fn a_turned_and_moved_texture_matches_and_another_does_not() {
        let tex = BlobTexture::new(7, 0.0, 0.0, 128.0, 128.0, 40.0, 200.0);
        let a = tex.render(128, 128, |x, y| (x, y));
        let b = turned(&tex, 0.3);
        let other =
            BlobTexture::new(8, 0.0, 0.0, 128.0, 128.0, 40.0, 200.0)
                .render(128, 128, |x, y| (x, y));
        let (pa, pb, po) = (level0(&a), level0(&b), level0(&other));
        let p = [50.0f32, 60.0];
        let mut r = reference(pa.level(0), p).unwrap();
        let q = turned_point(p, 0.3);
        r.turn = 0.3;
        assert!(still_matches(pb.level(0), q, &r, 0.0, 0.9));
        // Without the turn the patch matches less well; another texture not at all.
        assert!(!still_matches(po.level(0), q, &r, 0.0, 0.7));
        // Near its origin a feature is not monitored.
        assert!(still_matches(po.level(0), [50.2, 60.1], &r, 0.0, 0.7));
    }

    #[test]
    fn a_drifted_estimate_is_realigned_on_the_reference_and_a_covered_one_is_not() {
        let tex = BlobTexture::new(5, 0.0, 0.0, 128.0, 128.0, 40.0, 200.0);
        let a = tex.render(128, 128, |x, y| (x, y));
        // The texture turned by 0.2 rad, brighter and with more contrast.
        let b = turned(&tex, 0.2);
        let b = crate::GrayImage::from_fn(128, 128, |x, y| 1.2 * b.get(x, y).unwrap_or(0.0) + 10.0);
        let (pa, pb) = (level0(&a), level0(&b));
        let p = [48.0f32, 70.0];
        let mut r = reference(pa.level(0), p).unwrap();
        r.turn = 0.2;
        let truth = turned_point(p, 0.2);
        // An estimate 1.2 px off, as a window straddling another surface leaves it.
        let drifted = [truth[0] + 0.9, truth[1] - 0.8];
        let q = realign(pb.level(0), drifted, &r, 1.0, 0.7, 2.0).expect("found again");
        let err = (q[0] - truth[0]).hypot(q[1] - truth[1]);
        assert!(err < 0.05, "realigned {err} px from the truth");
        // From beyond the reach, or where a flat occluder now lies, nothing is found.
        let far = [truth[0] + 2.4, truth[1] + 1.8];
        assert!(realign(pb.level(0), far, &r, 1.0, 0.7, 2.0).is_none());
        let covered = crate::GrayImage::from_fn(128, 128, |x, y| {
            if (x as f32 - truth[0]).abs() < 12.0 && (y as f32 - truth[1]).abs() < 12.0 {
                40.0
            } else {
                b.get(x, y).unwrap_or(0.0)
            }
        });
        let pc = level0(&covered);
        assert!(realign(pc.level(0), drifted, &r, 1.0, 0.7, 2.0).is_none());
    }

    #[test]
    fn a_patch_cut_by_the_edge_is_judged_on_the_image() {
        // The texture moved right by 20.5 px: a point detected 21.5 px from the right edge is now
        // a pixel from it, and its patch reaches 3 px into the replicated border.
        let tex = BlobTexture::new(11, 0.0, 0.0, 128.0, 128.0, 40.0, 200.0);
        let a = tex.render(128, 128, |x, y| (x, y));
        let b = tex.render(128, 128, |x, y| (x - 20.5, y));
        let other =
            BlobTexture::new(12, 0.0, 0.0, 128.0, 128.0, 40.0, 200.0)
                .render(128, 128, |x, y| (x, y));
        let (pa, pb, po) = (level0(&a), level0(&b), level0(&other));
        let p = [105.5f32, 64.0];
        let r = reference(pa.level(0), p).unwrap();
        let q = [126.0f32, 64.0];
        assert!(patch_is_cut(pb.level(0), q, 1.0, 0.0));
        assert!(still_matches(pb.level(0), q, &r, 0.0, 0.9));
        assert!(!still_matches(po.level(0), q, &r, 0.0, 0.7));
        // Counted over the whole patch, the border's replicated columns pull it down.
        let now = sample(pb.level(0), q, 0.0).unwrap();
        let (mut sab, mut sbb, mut sb) = (0.0f32, 0.0f32, 0.0f32);
        for (v, a) in now.iter().zip(r.values()) {
            sab += a * (v - r.mean);
            sb += v - r.mean;
            sbb += (v - r.mean) * (v - r.mean);
        }
        let whole = sab / (r.energy * (sbb - sb * sb / LEN as f32)).sqrt();
        assert!(whole < 0.9, "the whole patch correlates at {whole}");
    }
}
