//! A match onto a repeat of the window's own texture: a period of a knurled grip, a woven strap
//! or a printed grid, or a place further along an edge or a bar (the aperture problem).
//! Lucas–Kanade finds the nearest place the window matches. On such a texture a feature that
//! loses its way for one frame (an occluder's shadow or edge over part of the window drags the
//! coarse levels) lands where the window matches as well as at the true place, and every later
//! test agrees with it: the forward–backward check returns to the same wrong home, the
//! appearance monitor's patch looks the same there. The track is then off for good, and a few
//! such features make a false body.
//!
//! So a feature found away from where its motion predicted it is kept only when the image says
//! the found place is the better one: the window around the point in the previous frame must
//! match the found window in the next frame distinctly better than it matches the window the same
//! shift away in the previous frame itself (Lowe's ratio test of the best match against the
//! second best, [`DISTINCT_RATIO`], and by more than the frames' noise, [`SIGNIFICANCE`]). Where
//! it does not, the image cannot tell the found motion from the predicted one, and the feature
//! is reported lost ([`articulate_traj::Status::Diverged`]) rather than tracked a period off.
//! Only features found more than a pixel from their prediction are judged (the tracker's
//! `PREDICTED_FINE_REACH_PX`): a still or steadily moving feature costs nothing.
//!
//! Found on the simulated pliers (held-out seeds 60, 62, 65 and 78 of `articulate eval`): the
//! focus pass's features on a blue handle (11-px window) slid 8-10 px along the handle in the
//! frame the arm and its shadow reached them, the handle's end then still; each trial got a
//! false body of 4-6 of them and an extra joint (`docs/results.md`).

use crate::lk::bilinear_noise_factor;
use crate::occlusion::sample_grid;
use crate::pyramid::Level;

/// Most ratio of the found window's residual distance to the repeat's (root mean squared
/// residuals) for the match to count as distinct: 0.8, Lowe's ratio test of a best match against
/// the second best (Lowe, "Distinctive image features from scale-invariant keypoints", IJCV 2004,
/// §7.1: above 0.8, 90 % of the matches were false and 5 % true).
pub(crate) const DISTINCT_RATIO: f64 = 0.8;

/// Standard deviations of the noise in the residuals' difference by which the found window must
/// also match the feature better than the repeat does: 3 (a difference that noise alone leaves in
/// about one case in a thousand). Near the noise floor the ratio alone would judge noise.
pub(crate) const SIGNIFICANCE: f64 = 3.0;

/// Whether a match of the feature at `p` in `prev` found at `pos` in `next`, `shift` away from
/// where it was expected, is a repeat of its texture: the window the shift away from `p` in
/// `prev` itself matches the window around `p` about as well as the window around `pos` in
/// `next` does (`win x win` windows, translation only, gain and bias matched). The found place is
/// then no better evidence than the expected one: a period of a knurl or a grid, a slide along an
/// edge or a bar (the aperture problem). A texture that localises the point keeps its match: a
/// smooth one matches itself well a pixel or two over, but far worse than the true match.
///
/// "About as well": the found window's root mean squared residual is more than
/// [`DISTINCT_RATIO`] times the repeat's, or the repeat's mean squared residual exceeds the
/// match's by less than [`SIGNIFICANCE`] standard deviations of what the frames' noise
/// (`noise_var`, grey levels squared) leaves in such a difference. `false` when a window is not
/// wholly on the image (nothing to compare) or is flat.
#[allow(clippy::too_many_arguments)]
pub(crate) fn repeats(
    prev: &Level,
    next: &Level,
    p: [f32; 2],
    pos: [f32; 2],
    shift: [f32; 2],
    win: usize,
    noise_var: f32,
    scratch: &mut (Vec<f32>, Vec<f32>),
) -> bool {
    let hw = (win / 2) as f32;
    let (a, b) = (&mut scratch.0, &mut scratch.1);
    if sample_grid(prev, p[0] - hw, p[1] - hw, win, win, a).is_none() {
        return false;
    }
    let Some((ma, saa)) = centred_energy(a) else {
        return false;
    };
    let frac = |v: f32| v - v.floor();
    let noise = noise_var as f64;
    let noise_a = noise * bilinear_noise_factor(frac(p[0]), frac(p[1])) as f64;
    let n = a.len() as f64;
    let var_a = saa / n;
    // The mean squared residual of the window around `p` in `prev` against the one around `q` in
    // `level`, the latter's gain and bias matched to it (`2 var_a (1 - ncc)`), and the noise
    // variance of that residual's pixels.
    let mut residual = |level: &Level, q: [f32; 2]| -> Option<(f64, f64)> {
        sample_grid(level, q[0] - hw, q[1] - hw, win, win, b)?;
        let (mb, sbb) = centred_energy(b)?;
        let sab: f64 = a
            .iter()
            .zip(b.iter())
            .map(|(&x, &y)| (x as f64 - ma) * (y as f64 - mb))
            .sum();
        let ncc = sab / (saa * sbb).sqrt();
        let gain2 = saa / sbb;
        let noise_b = noise * bilinear_noise_factor(frac(q[0]), frac(q[1])) as f64;
        Some((2.0 * var_a * (1.0 - ncc), noise_a + gain2 * noise_b))
    };
    let Some((matched, noise_m)) = residual(next, pos) else {
        return false;
    };
    let Some((alias, noise_r)) = residual(prev, [p[0] + shift[0], p[1] + shift[1]]) else {
        return false;
    };
    // A mean of `n` squared Gaussian residuals of variance `v` has the standard deviation
    // `v sqrt(2 / n)`.
    let spread = (2.0 / n).sqrt() * noise_m.hypot(noise_r);
    matched > DISTINCT_RATIO * DISTINCT_RATIO * alias || alias - matched <= SIGNIFICANCE * spread
}

/// The mean and the sum of squared deviations of `v`; `None` for a flat window.
fn centred_energy(v: &[f32]) -> Option<(f64, f64)> {
    let n = v.len() as f64;
    let m = v.iter().map(|&x| x as f64).sum::<f64>() / n;
    let e: f64 = v.iter().map(|&x| (x as f64 - m) * (x as f64 - m)).sum();
    (e > 0.0).then_some((m, e))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::pyramid::Pyramid;
    use crate::GrayImage;

    fn pyramid(img: &GrayImage) -> Pyramid {
        let mut pyr = Pyramid::default();
        pyr.build(img, 1, 21);
        pyr
    }

    /// Frames `texture` and `texture` moved by `motion`, 96 x 96.
    fn frames(texture: impl Fn(f32, f32) -> f32, motion: [f32; 2]) -> (Pyramid, Pyramid) {
        let prev = GrayImage::from_fn(96, 96, |x, y| texture(x as f32, y as f32));
        let next = GrayImage::from_fn(96, 96, |x, y| {
            texture(x as f32 - motion[0], y as f32 - motion[1])
        });
        (pyramid(&prev), pyramid(&next))
    }

    /// A knurl-like grid of bumps, period `period` px along x and y.
    fn knurl(period: f32) -> impl Fn(f32, f32) -> f32 {
        let k = std::f32::consts::TAU / period;
        move |x, y| 128.0 + 60.0 * (x * k).sin() * (y * k).sin()
    }

    /// A texture with no period within the window: incommensurate waves.
    fn irregular(x: f32, y: f32) -> f32 {
        128.0
            + 30.0 * (0.91 * x + 0.37 * y).sin()
            + 25.0 * (-0.53 * x + 1.13 * y).sin()
            + 20.0 * (1.41 * x - 0.77 * y + 1.0).cos()
            + 15.0 * (0.29 * x + 0.61 * y + 2.0).sin()
    }

    fn judge(
        prev: &Pyramid,
        next: &Pyramid,
        p: [f32; 2],
        pos: [f32; 2],
        expected: [f32; 2],
    ) -> bool {
        let shift = [pos[0] - expected[0], pos[1] - expected[1]];
        repeats(
            prev.level(0),
            next.level(0),
            p,
            pos,
            shift,
            11,
            0.0,
            &mut Default::default(),
        )
    }

    #[test]
    fn a_still_feature_found_a_period_over_is_a_repeat() {
        let (prev, next) = frames(knurl(9.5), [0.0, 0.0]);
        let p = [48.3, 47.6];
        assert!(judge(&prev, &next, p, [p[0] + 9.5, p[1]], p));
        assert!(judge(&prev, &next, p, [p[0] - 9.5, p[1] + 9.5], p));
    }

    #[test]
    fn a_feature_slid_along_a_bar_is_a_repeat() {
        // Stripes across x: nothing tells a place from one further along y (the aperture).
        let (prev, next) = frames(|x, _| 128.0 + 80.0 * (x * 0.7).sin(), [0.0, 0.0]);
        let p = [40.0, 40.0];
        assert!(judge(&prev, &next, p, [p[0], p[1] + 6.0], p));
    }

    #[test]
    fn a_real_change_of_motion_is_not_a_repeat() {
        // The feature was still and now moves: found where it went, not where it was expected.
        for motion in [[2.3, -1.1], [6.0, 4.0], [-9.5, 0.0]] {
            let (prev, next) = frames(irregular, motion);
            let p = [47.2, 48.6];
            let pos = [p[0] + motion[0], p[1] + motion[1]];
            assert!(!judge(&prev, &next, p, pos, p), "{motion:?}");
        }
        // A smooth texture correlates well with itself a pixel or two over, but less well than
        // with the place it moved to.
        let smooth = |x: f32, y: f32| 128.0 + 60.0 * (x * 0.157).sin() + 40.0 * (y * 0.204).cos();
        let (prev, next) = frames(smooth, [1.5, 1.0]);
        let p = [47.0, 45.0];
        assert!(!judge(&prev, &next, p, [48.5, 46.0], p));
    }

    #[test]
    fn a_window_off_the_image_is_not_judged() {
        let (prev, next) = frames(knurl(8.0), [0.0, 0.0]);
        assert!(!judge(
            &prev,
            &next,
            [84.0, 32.0],
            [92.0, 32.0],
            [84.0, 32.0]
        ));
    }
}
