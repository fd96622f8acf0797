//! The grey-level noise of a frame, for the correlation test (see [`crate::lk`]'s residual).
//!
//! J. Immerkær, "Fast noise variance estimation", CVIU 1996: the operator
//! `N = [1 -2 1; -2 4 -2; 1 -2 1]` (the difference of two Laplacians) cancels the image's
//! intensity up to second order, so what it leaves of a smooth or linearly varying image is noise,
//! with `sd(N * I) = 6 sigma` for independent pixel noise of standard deviation `sigma`
//! (`sum N^2 = 36`). Edges and fine texture leave more, so instead of Immerkær's mean the median
//! of `|N * I|` is taken (`median |X| = 0.6745 sd(X)` for normal `X`): texture covering most of
//! the frame still inflates the estimate, which makes the correlation test more lenient, never
//! stricter than without it.

use crate::GrayImage;

/// `median |X| / sd(X)` for a normal `X`.
const MEDIAN_ABS_TO_SD: f64 = 0.674_489_75;
/// `sd(N * I) / sigma` for Immerkær's operator.
const OPERATOR_GAIN: f64 = 6.0;
/// Histogram bins per grey level of `|N * I|` (the median is exact to a quarter level of the
/// operator's output, 1/24 grey level of `sigma`).
const BINS_PER_LEVEL: f32 = 4.0;
/// Largest `|N * I|` histogrammed (about 20 sigma at sigma 8); larger values are edges and count
/// in the last bin (they are above the median anyway).
const MAX_RESPONSE: f32 = 1024.0;
/// Every how many rows and columns the operator is applied: a quarter of the pixels give the same
/// median to well within the bin width, for a quarter of the time.
const SUBSAMPLE: usize = 2;

/// Standard deviation of the pixel noise of `img`, grey levels; 0 for images smaller than 3x3.
pub(crate) fn estimate_sigma(img: &GrayImage) -> f32 {
    let (w, h) = (img.width() as usize, img.height() as usize);
    if w < 3 || h < 3 {
        return 0.0;
    }
    let bins = (MAX_RESPONSE * BINS_PER_LEVEL) as usize + 1;
    let mut hist = vec![0u32; bins];
    let mut count = 0u64;
    let (data, s) = (img.data(), img.stride());
    for y in (1..h - 1).step_by(SUBSAMPLE) {
        let (r0, r1, r2) = (&data[(y - 1) * s..], &data[y * s..], &data[(y + 1) * s..]);
        for x in (1..w - 1).step_by(SUBSAMPLE) {
            let v = (r0[x - 1] + r0[x + 1] + r2[x - 1] + r2[x + 1])
                - 2.0 * (r0[x] + r2[x] + r1[x - 1] + r1[x + 1])
                + 4.0 * r1[x];
            let b = (v.abs() * BINS_PER_LEVEL).min((bins - 1) as f32);
            // (NaN pixels land in bin 0.)
            hist[b as usize] += 1;
            count += 1;
        }
    }
    let half = count.div_ceil(2);
    let mut acc = 0u64;
    for (b, &c) in hist.iter().enumerate() {
        acc += c as u64;
        if acc >= half {
            // The middle of the bin.
            let median = (b as f64 + 0.5) / BINS_PER_LEVEL as f64;
            return (median / (MEDIAN_ABS_TO_SD * OPERATOR_GAIN)) as f32;
        }
    }
    0.0
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A SplitMix64 stream of normal deviates (Box–Muller).
    fn normals(seed: u64) -> impl FnMut() -> f32 {
        let mut s = seed;
        let mut next = move || {
            s = s.wrapping_add(0x9E37_79B9_7F4A_7C15);
            let mut z = s;
            z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
            z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
            ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
        };
        move || {
            let (u, v) = (next().max(1e-12), next());
            ((-2.0 * u.ln()).sqrt() * (std::f64::consts::TAU * v).cos()) as f32
        }
    }

    #[test]
    fn finds_the_noise_of_a_smooth_image() {
        for sigma in [0.5f32, 1.5, 4.0] {
            let mut n = normals(7);
            // A smooth ramp and a gentle curve: the operator cancels both.
            let img = GrayImage::from_fn(320, 240, |x, y| {
                60.0 + 0.3 * x as f32 + 0.001 * (y as f32).powi(2) + sigma * n()
            });
            let est = estimate_sigma(&img);
            assert!((est - sigma).abs() < 0.06 * sigma + 0.05, "{sigma}: {est}");
        }
        assert_eq!(estimate_sigma(&GrayImage::new(2, 2)), 0.0);
        assert!(estimate_sigma(&GrayImage::new(40, 40)) < 0.2);
    }
}
