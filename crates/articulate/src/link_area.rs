//! Each link's visible area, from two frames of the interaction and the links' rigid motions
//! between them.
//!
//! The features of a body cover only part of its link (the scissors' features sit on the rims of
//! the finger rings, few on the plain blades), so an angle between the principal axes of two
//! bodies' features is not the angle between the links: it is off by a constant per link, which
//! the closed loop cannot correct. The link's plain area is seen, though, once the link has moved:
//! a pixel of the link now shows what the link's material point showed in the first frame, at the
//! place the body's motion maps it from, while the static scene (what was there in the first
//! frame) and the other bodies' motions do not explain it.
//!
//! A pixel `q` of the current frame is given to body `b` when five tests agree:
//!
//! 1. the patch around `q` matches the first frame's patch at `M_b⁻¹ q` (bilinear, the offsets
//!    turned with the motion) best, by a clear factor over the larger of the noise level and its
//!    own distance (a texture a motion a fraction of a pixel off cannot match to the noise);
//!    where no motion does, tests 1-3 are made again on the patches' differences up to an offset
//!    per colour channel (a highlight fixed in the image lies on a link's part now and did not
//!    where the motion maps it from: a blade's tip under it was lost, and the tip weighs most in
//!    the link's axis);
//! 2. the static explanation (the first frame at `q`) and every other body's are worse by that
//!    factor;
//! 3. the place `M_b⁻¹ q` it came from changed too (a plain board matches a plain board under any
//!    motion: where the link was and the board is now would pass 1 and 2);
//! 4. the patch does not look like the board around the links, the searched pixels that did not
//!    change between the frames (where the other link was in the first frame and the board is
//!    now, the board can also match the board the motion maps from, with the place it came from
//!    changed by a link moving in; the unchanged pixels among the links, not a ring of the scene
//!    beyond them, because the light is uneven: on a white board the ring was lit 3-6 % less than
//!    the board between the links, and the board there passed for a link);
//! 5. nor does the pixel itself: a pixel of the board just beside the link has the link's edge in
//!    its patch, which moves with the link, and passes 1-4; the link's area would then reach a
//!    pixel beyond its outline all round, which pulls its axis towards its long outlines (the
//!    scissors' finger rings).
//!
//! [`board_like`] makes tests 4 and 5 alone on given points: the closed loop judges the cells of
//! a link's area it remembers from earlier measurements again in each new frame with it.
//!
//! Both frames are compared after a gain and bias per colour channel fitted on a ring of the
//! scene around the object (the exposure drifts over an interaction); the noise level is the
//! data's, the median patch distance of that ring between the frames. Pixels the motion did not
//! uncover (near the pivot of a small turn, where one link hides the other, or where the link
//! lies over a surface of its own colour) stay unassigned, so the area is a part of the link's,
//! weighted, like the link, towards its far end.
//!
//! ```
//! use articulate::link_area::{link_areas, AreaParams};
//! use articulate_plan::Rigid2;
//! use image::{Rgb, RgbImage};
//!
//! // A dark bar on a light board turns by 0.5 rad about (20, 32).
//! let bar = |theta: f64| {
//!     RgbImage::from_fn(64, 64, |x, y| {
//!         let (dx, dy) = (x as f64 - 20.0, y as f64 - 32.0);
//!         let (s, c) = theta.sin_cos();
//!         let (u, v) = (c * dx + s * dy, -s * dx + c * dy);
//!         if (0.0..36.0).contains(&u) && v.abs() < 3.0 { Rgb([60, 60, 60]) } else { Rgb([220, 220, 220]) }
//!     })
//! };
//! let turn = Rigid2::about([20.0, 32.0], 0.5);
//! let areas = link_areas(&bar(0.0), &bar(0.5), &[turn], [20.0, 32.0], 40.0, &AreaParams::default());
//! assert!(areas[0].len() > 60);
//! ```

use articulate_plan::Rigid2;
use image::RgbImage;
use serde::Serialize;

/// Thresholds of the area test.
#[derive(Clone, Debug, Serialize)]
pub struct AreaParams {
    /// Half-size of the compared patch: 1 compares 3×3 patches.
    pub patch_radius: i32,
    /// The noise bound: this many times the static background's median patch distance (the
    /// noise and lighting drift between the two frames). A pixel goes to the motion that explains
    /// it best when every other explanation is `separation` times worse than the larger of this
    /// bound and the best one's distance (a texture matched a fraction of a pixel off exceeds the
    /// noise bound).
    pub explain_factor: f64,
    /// Every other explanation must be this many times worse than the acceptance bound.
    pub separation: f64,
    /// Fewest assigned pixels for the area to stand for a link.
    pub min_pixels: usize,
    /// The area is searched within this many times the farthest feature's distance from the
    /// pivot (a link's plain end reaches past its last feature).
    pub reach_factor: f64,
}

impl Default for AreaParams {
    fn default() -> Self {
        AreaParams {
            patch_radius: 1,
            explain_factor: 3.0,
            separation: 4.0,
            min_pixels: 40,
            reach_factor: 1.4,
        }
    }
}

/// Mean squared colour difference between the patch of `now` centred on `q` and the patch of
/// `first` around `m(q)`, its offsets turned with `m` (bilinear samples; the identity when `m` is
/// `None`); and the same with each channel's mean difference over the patch taken out (the
/// distance up to a local offset, such as a highlight fixed in the image adds). `None` off
/// either image.
fn patch_distances(
    first: &RgbImage,
    now: &RgbImage,
    light: &Light,
    q: [f64; 2],
    m: Option<&Rigid2>,
    r: i32,
) -> Option<[f64; 2]> {
    let inside = |p: [f64; 2]| {
        p[0] >= 0.0
            && p[1] >= 0.0
            && p[0] <= now.width() as f64 - 1.0
            && p[1] <= now.height() as f64 - 1.0
    };
    let mut sum = 0.0;
    let mut by_channel = [0.0f64; 3];
    let mut n = 0.0;
    for dy in -r..=r {
        for dx in -r..=r {
            let pn = [q[0] + dx as f64, q[1] + dy as f64];
            let pf = match m {
                Some(m) => m.apply(pn),
                None => pn,
            };
            if !inside(pn) || !inside(pf) {
                return None;
            }
            let (a, b) = (bilinear(now, pn), bilinear(first, pf));
            for k in 0..3 {
                let d = a[k] - (light.gain[k] * b[k] + light.bias[k]);
                sum += d * d;
                by_channel[k] += d;
            }
            n += 1.0;
        }
    }
    let offsets: f64 = by_channel.iter().map(|s| (s / n) * (s / n)).sum();
    let plain = sum / (3.0 * n);
    Some([plain, (plain - offsets / 3.0).max(0.0)])
}

fn bilinear(img: &RgbImage, p: [f64; 2]) -> [f64; 3] {
    let (x0, y0) = (p[0].floor(), p[1].floor());
    let (fx, fy) = (p[0] - x0, p[1] - y0);
    let (xi, yi) = (x0 as u32, y0 as u32);
    let x1 = (xi + 1).min(img.width() - 1);
    let y1 = (yi + 1).min(img.height() - 1);
    let px = |x: u32, y: u32| img.get_pixel(x, y).0;
    let (a, b, c, d) = (px(xi, yi), px(x1, yi), px(xi, y1), px(x1, y1));
    let mut out = [0.0; 3];
    for k in 0..3 {
        let top = a[k] as f64 * (1.0 - fx) + b[k] as f64 * fx;
        let bottom = c[k] as f64 * (1.0 - fx) + d[k] as f64 * fx;
        out[k] = top * (1.0 - fy) + bottom * fy;
    }
    out
}

/// How the light changed between the two frames: `now ≈ gain · first + bias` per colour channel
/// (the exposure and the lamps drift over an interaction).
#[derive(Clone, Copy, Debug)]
struct Light {
    gain: [f64; 3],
    bias: [f64; 3],
}

impl Light {
    const SAME: Light = Light {
        gain: [1.0; 3],
        bias: [0.0; 3],
    };
}

/// Grid step of the scene's samples (the ring, the board around the links), pixels.
const RING_STEP: usize = 3;

/// Fewest unchanged samples among the links for them to stand for the board; fewer (a search
/// that the links fill) take the ring's.
const MIN_BOARD_SAMPLES: usize = 16;

/// Pixel centres on a sparse grid of the ring from `radius` to `radius + 64` px around `centre`:
/// the scene around the object, nearly all of it static.
fn ring(now: &RgbImage, centre: [f64; 2], radius: f64) -> Vec<[f64; 2]> {
    let outer = radius + 64.0;
    let step = RING_STEP;
    let y_lo = (centre[1] - outer).max(0.0) as i32;
    let y_hi = (centre[1] + outer).min(now.height() as f64 - 1.0) as i32;
    let x_lo = (centre[0] - outer).max(0.0) as i32;
    let x_hi = (centre[0] + outer).min(now.width() as f64 - 1.0) as i32;
    let mut out = Vec::new();
    for y in (y_lo..=y_hi).step_by(step) {
        for x in (x_lo..=x_hi).step_by(step) {
            let rr = (x as f64 - centre[0]).hypot(y as f64 - centre[1]);
            if rr >= radius && rr <= outer {
                out.push([x as f64, y as f64]);
            }
        }
    }
    out
}

/// A pixel's colour in the first frame and now.
type Sample = ([f64; 3], [f64; 3]);

/// Least-squares `now = gain · first + bias` per channel on the ring's pixels, refitted once on
/// those within three median residuals (what moved there, such as the arm, is left out).
fn fit_light(first: &RgbImage, now: &RgbImage, samples: &[[f64; 2]]) -> Option<Light> {
    let pairs: Vec<Sample> = samples
        .iter()
        .map(|&q| (bilinear(first, q), bilinear(now, q)))
        .collect();
    if pairs.len() < 16 {
        return None;
    }
    let mut light = Light::SAME;
    for k in 0..3 {
        let fit = |keep: &dyn Fn(&Sample) -> bool| -> Option<(f64, f64)> {
            let (mut n, mut sx, mut sy, mut sxx, mut sxy) = (0.0, 0.0, 0.0, 0.0, 0.0);
            for p in pairs.iter().filter(|p| keep(p)) {
                let (x, y) = (p.0[k], p.1[k]);
                n += 1.0;
                sx += x;
                sy += y;
                sxx += x * x;
                sxy += x * y;
            }
            let var = n * sxx - sx * sx;
            if n < 8.0 {
                return None;
            }
            // A flat background (one grey level) fixes no gain: take the offset alone.
            if var <= 1e-9 * n * n || var / (n * n) < 4.0 {
                return Some((1.0, (sy - sx) / n));
            }
            let g = (n * sxy - sx * sy) / var;
            Some((g, (sy - g * sx) / n))
        };
        // First a gain alone, the median ratio (robust to what moved in the ring), then the
        // least-squares gain and bias on the pixels it explains.
        let mut ratios: Vec<f64> = pairs
            .iter()
            .filter(|p| p.0[k] > 16.0)
            .map(|p| p.1[k] / p.0[k])
            .collect();
        if ratios.is_empty() {
            continue;
        }
        ratios.sort_by(|a, b| a.total_cmp(b));
        let (g, b) = (ratios[ratios.len() / 2], 0.0);
        let mut res: Vec<f64> = pairs
            .iter()
            .map(|p| (p.1[k] - g * p.0[k] - b).abs())
            .collect();
        res.sort_by(|a, b| a.total_cmp(b));
        let cut = 3.0 * res[res.len() / 2].max(1.0);
        let (g, b) = match fit(&|p| (p.1[k] - g * p.0[k] - b).abs() <= cut) {
            Some((g2, b2)) if (0.5..=2.0).contains(&g2) => (g2, b2),
            _ => (g, b),
        };
        light.gain[k] = g;
        light.bias[k] = b;
    }
    Some(light)
}

/// The static scene's median patch distance between `first` (relit) and `now` on `samples`.
fn background_level(
    first: &RgbImage,
    now: &RgbImage,
    light: &Light,
    samples: &[[f64; 2]],
    r: i32,
    kind: usize,
) -> f64 {
    let mut d: Vec<f64> = samples
        .iter()
        .filter_map(|&q| patch_distances(first, now, light, q, None, r).map(|d| d[kind]))
        .collect();
    if d.is_empty() {
        return f64::NAN;
    }
    d.sort_by(|a, b| a.total_cmp(b));
    d[d.len() / 2]
}

/// The look of the board now: the median colour of its samples, and how far (patch distance)
/// they typically are from it.
struct Board {
    colour: [f64; 3],
    spread: f64,
}

impl Board {
    fn of(now: &RgbImage, samples: &[[f64; 2]], r: i32) -> Board {
        let mut colour = [0.0; 3];
        for (k, c) in colour.iter_mut().enumerate() {
            let mut v: Vec<f64> = samples.iter().map(|&q| bilinear(now, q)[k]).collect();
            v.sort_by(|a, b| a.total_cmp(b));
            *c = v.get(v.len() / 2).copied().unwrap_or(f64::NAN);
        }
        let mut d: Vec<f64> = samples
            .iter()
            .map(|&q| Board::distance(colour, now, q, r))
            .collect();
        d.sort_by(|a, b| a.total_cmp(b));
        let spread = d.get(d.len() / 2).copied().unwrap_or(f64::NAN);
        Board { colour, spread }
    }

    /// Mean squared difference of the patch of `now` around `q` from `colour`.
    fn distance(colour: [f64; 3], now: &RgbImage, q: [f64; 2], r: i32) -> f64 {
        let (mut sum, mut n) = (0.0, 0.0);
        for dy in -r..=r {
            for dx in -r..=r {
                let p = [
                    (q[0] + dx as f64).clamp(0.0, now.width() as f64 - 1.0),
                    (q[1] + dy as f64).clamp(0.0, now.height() as f64 - 1.0),
                ];
                let c = bilinear(now, p);
                for k in 0..3 {
                    sum += (c[k] - colour[k]).powi(2);
                }
                n += 3.0;
            }
        }
        sum / n
    }

    /// Whether the patch around `q` is as close to the board's colour as its samples typically
    /// are (and within the noise bound `accept` of it at least).
    fn looks_like(&self, now: &RgbImage, q: [f64; 2], r: i32, accept: f64) -> bool {
        let bound = (2.0 * self.spread).max(accept);
        self.spread.is_finite() && Board::distance(self.colour, now, q, r) <= bound
    }
}

/// Whether the static explanation of a pixel, its patch distances `still` between the frames,
/// is within the noise bounds `accepts` (times the separation): the pixel did not change.
fn unchanged(accepts: &[f64; 2], still: [f64; 2], params: &AreaParams) -> bool {
    (0..2).all(|kind| still[kind] <= params.separation * accepts[kind])
}

/// The searched disc's pixel bounds.
#[derive(Clone, Copy)]
struct Search {
    centre: [f64; 2],
    radius: f64,
    x_lo: i32,
    x_hi: i32,
    y_lo: i32,
    y_hi: i32,
}

impl Search {
    fn of(now: &RgbImage, centre: [f64; 2], radius: f64) -> Search {
        Search {
            centre,
            radius,
            y_lo: (centre[1] - radius).max(0.0) as i32,
            y_hi: (centre[1] + radius).min(now.height() as f64 - 1.0) as i32,
            x_lo: (centre[0] - radius).max(0.0) as i32,
            x_hi: (centre[0] + radius).min(now.width() as f64 - 1.0) as i32,
        }
    }

    fn within(&self, x: i32, y: i32) -> bool {
        (x as f64 - self.centre[0]).hypot(y as f64 - self.centre[1]) <= self.radius
    }
}

/// What the two frames say about the scene around the links: the light's change, the noise
/// bounds, and the board's look.
struct Survey {
    r: i32,
    light: Light,
    /// The noise bound of each kind of patch distance (plain, up to an offset).
    accepts: [f64; 2],
    /// The board's look, patches and pixels.
    board: Board,
    board_pixel: Board,
    search: Search,
}

impl Survey {
    /// `None` when the frames differ in size or the noise cannot be measured.
    fn of(
        first: &RgbImage,
        now: &RgbImage,
        centre: [f64; 2],
        radius: f64,
        params: &AreaParams,
    ) -> Option<Survey> {
        if first.dimensions() != now.dimensions()
            || !centre[0].is_finite()
            || !centre[1].is_finite()
            || !radius.is_finite()
        {
            return None;
        }
        let r = params.patch_radius.max(0);
        let samples = ring(now, centre, radius);
        let light = fit_light(first, now, &samples).unwrap_or(Light::SAME);
        let levels = [0, 1].map(|kind| background_level(first, now, &light, &samples, r, kind));
        if !levels[0].is_finite() || !levels[1].is_finite() {
            return None;
        }
        // Noise-free synthetic frames would give 0; one grey level² keeps the bound meaningful.
        let accepts = levels.map(|level| params.explain_factor * level.max(1.0));
        let search = Search::of(now, centre, radius);
        // The board around the links: the unchanged pixels of the search, on the ring's grid
        // step (the ring's where the links fill the search).
        let mut around: Vec<[f64; 2]> = Vec::new();
        for y in (search.y_lo..=search.y_hi).step_by(RING_STEP) {
            for x in (search.x_lo..=search.x_hi).step_by(RING_STEP) {
                let q = [x as f64, y as f64];
                if search.within(x, y)
                    && patch_distances(first, now, &light, q, None, r)
                        .is_some_and(|still| unchanged(&accepts, still, params))
                {
                    around.push(q);
                }
            }
        }
        let board_samples = if around.len() >= MIN_BOARD_SAMPLES {
            &around
        } else {
            &samples
        };
        Some(Survey {
            r,
            light,
            accepts,
            board: Board::of(now, board_samples, r),
            board_pixel: Board::of(now, board_samples, 0),
            search,
        })
    }

    /// Whether the pixel `q` of `now`, or its patch, looks like the board.
    fn board_like(&self, now: &RgbImage, q: [f64; 2]) -> bool {
        self.board.looks_like(now, q, self.r, self.accepts[0])
            || self.board_pixel.looks_like(now, q, 0, self.accepts[0])
    }
}

/// Whether each of `points` of `now` (image coordinates), or the patch around it, looks like the
/// board between the links, judged as [`link_areas`] judges its pixels (test 4 and 5), with the
/// same arguments: a part of a link's area remembered from an earlier measurement that the board
/// now shows was not the link. All `false` when the frames cannot be compared.
pub fn board_like(
    first: &RgbImage,
    now: &RgbImage,
    centre: [f64; 2],
    radius: f64,
    params: &AreaParams,
    points: &[[f64; 2]],
) -> Vec<bool> {
    match Survey::of(first, now, centre, radius, params) {
        Some(survey) => points
            .iter()
            .map(|&q| {
                let inside = q[0] >= 0.0
                    && q[1] >= 0.0
                    && q[0] <= now.width() as f64 - 1.0
                    && q[1] <= now.height() as f64 - 1.0;
                inside && survey.board_like(now, q)
            })
            .collect(),
        None => vec![false; points.len()],
    }
}

/// For each body, the pixels of `now` (centres, image coordinates) within `radius` of `centre`
/// that its motion `first_to_now[b]` explains and nothing else does (see the module docs).
/// Empty lists when the frames differ in size or the background level cannot be measured.
pub fn link_areas(
    first: &RgbImage,
    now: &RgbImage,
    first_to_now: &[Rigid2],
    centre: [f64; 2],
    radius: f64,
    params: &AreaParams,
) -> Vec<Vec<[f64; 2]>> {
    let mut out = vec![Vec::new(); first_to_now.len()];
    let Some(survey) = Survey::of(first, now, centre, radius, params) else {
        return out;
    };
    let (r, light, accepts) = (survey.r, survey.light, survey.accepts);
    let Search {
        x_lo,
        x_hi,
        y_lo,
        y_hi,
        ..
    } = survey.search;
    let within = |x: i32, y: i32| survey.search.within(x, y);
    let unchanged = |still: [f64; 2]| unchanged(&accepts, still, params);
    let back: Vec<Rigid2> = first_to_now.iter().map(Rigid2::inverse).collect();
    // Each pixel's distances under each body's motion (one buffer for the whole search).
    let mut d: Vec<[f64; 2]> = Vec::with_capacity(back.len());
    for y in y_lo..=y_hi {
        for x in x_lo..=x_hi {
            if !within(x, y) {
                continue;
            }
            let q = [x as f64, y as f64];
            let Some(still) = patch_distances(first, now, &light, q, None, r) else {
                continue;
            };
            if unchanged(still) {
                continue;
            }
            d.clear();
            d.extend(back.iter().map(|m| {
                patch_distances(first, now, &light, q, Some(m), r).unwrap_or([f64::INFINITY; 2])
            }));
            // The plain distances first; then, up to a local offset, what they leave (a link's
            // textured part under a highlight fixed in the image: the pixel carries it now, the
            // place the motion maps it from did not).
            let explained = (0..2).find_map(|kind| {
                let accept = accepts[kind];
                let still = still[kind];
                if still <= params.separation * accept {
                    return None;
                }
                let (best, db) = d
                    .iter()
                    .enumerate()
                    .map(|(k, v)| (k, v[kind]))
                    .min_by(|a, b| a.1.total_cmp(&b.1))?;
                // A textured surface matched with a motion a fraction of a pixel off differs by
                // more than the noise, so the bound is relative: the best explanation must beat
                // every other one clearly.
                let bound = params.separation * db.max(accept);
                if still <= bound {
                    return None;
                }
                let second = d
                    .iter()
                    .enumerate()
                    .filter(|&(k, _)| k != best)
                    .map(|(_, v)| v[kind])
                    .fold(f64::INFINITY, f64::min);
                if second <= bound {
                    return None;
                }
                // A plain surface is explained by any motion: where the link was in the first
                // frame and the board is now, the board now matches the board the motion maps
                // from. The link's own pixel came from where the link was, so that place changed
                // too.
                let from = back[best].apply(q);
                let left =
                    patch_distances(first, now, &light, from, None, r).map_or(0.0, |v| v[kind]);
                (left > bound).then_some(best)
            });
            // Where the other link was in the first frame and the board is now, the board can
            // also match the board the motion maps from, with the place it came from changed
            // by a link moving in: a pixel that looks like the board around the object is not
            // taken for a link. Nor one whose own colour is the board's: beside the outline the
            // patch holds the link's edge and follows its motion while the pixel is the board.
            if let Some(best) = explained {
                if !survey.board_like(now, q) {
                    out[best].push(q);
                }
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use image::Rgb;

    const PIVOT: [f64; 2] = [60.0, 60.0];
    const STILL: Rigid2 = Rigid2 {
        theta: 0.0,
        t: [0.0, 0.0],
    };

    /// Whether `(x, y)` lies on a bar 50 px long and 8 px wide from `PIVOT` at angle `theta`.
    fn on_bar(theta: f64, x: f64, y: f64) -> bool {
        within_bar(theta, x, y, 0.0)
    }

    /// Whether `(x, y)` is within `margin` px of that bar: a pixel at the outline, whose patch
    /// holds some of the bar, moves with it.
    fn within_bar(theta: f64, x: f64, y: f64, margin: f64) -> bool {
        let (dx, dy) = (x - PIVOT[0], y - PIVOT[1]);
        let (s, c) = theta.sin_cos();
        let (u, v) = (c * dx + s * dy, -s * dx + c * dy);
        (-margin..50.0 + margin).contains(&u) && v.abs() < 4.0 + margin
    }

    /// A plain dark bar on a board with a faint texture (the board's dust), lit by `gain`.
    fn scene(theta: f64, gain: f64) -> RgbImage {
        RgbImage::from_fn(128, 128, |x, y| {
            let dust = ((x * 7 + y * 13) % 11) as f64;
            let v = if on_bar(theta, x as f64, y as f64) {
                70.0
            } else {
                200.0 + dust
            };
            let v = (v * gain).round().clamp(0.0, 255.0) as u8;
            Rgb([v, v, v])
        })
    }

    /// The areas of the bar turned by `turn` about the pivot, the second frame lit by `gain`.
    fn turned_bar_areas(turn: f64, gain: f64) -> Vec<Vec<[f64; 2]>> {
        link_areas(
            &scene(0.0, 1.0),
            &scene(turn, gain),
            &[Rigid2::about(PIVOT, turn)],
            PIVOT,
            60.0,
            &AreaParams::default(),
        )
    }

    #[test]
    fn a_turned_bar_is_found_where_it_is_and_not_where_it_was() {
        let turn = 0.6;
        let areas = turned_bar_areas(turn, 1.0);
        let found = &areas[0];
        // Every pixel found is on the bar now (or at its outline); none where the bar was and the
        // board is now.
        assert!(found.iter().all(|q| within_bar(turn, q[0], q[1], 1.5)));
        // The part that left its old place (beyond the overlap near the pivot) is nearly all found.
        let uncovered = (0..128)
            .flat_map(|y| (0..128).map(move |x| (x as f64, y as f64)))
            .filter(|&(x, y)| on_bar(turn, x, y) && !on_bar(0.0, x, y))
            .filter(|&(x, y)| (x - PIVOT[0]).hypot(y - PIVOT[1]) > 12.0)
            .count();
        assert!(
            found.len() as f64 > 0.8 * uncovered as f64,
            "{} of {uncovered}",
            found.len()
        );
    }

    #[test]
    fn the_board_beside_the_outline_is_not_the_link() {
        // A pixel just off the bar has the bar's edge in its patch, which moves with the bar, but
        // its own colour is the board's: the area stops at the outline instead of a pixel beyond
        // it all round (which pulls a link's axis towards its long outlines).
        let turn = 0.6;
        let areas = turned_bar_areas(turn, 1.0);
        let off = areas[0]
            .iter()
            .filter(|q| !on_bar(turn, q[0], q[1]))
            .count();
        assert!(areas[0].len() > 200, "{}", areas[0].len());
        assert!(off == 0, "{off} of {} pixels off the bar", areas[0].len());
    }

    #[test]
    fn a_part_under_a_highlight_fixed_in_the_image_is_found() {
        // A bar with a grain along it, and a highlight that stays where it is in the image over
        // its far end once turned (110 grey levels at its peak, 10 px wide): that end carries the
        // highlight now and did not in the first frame, so no motion explains its pixels'
        // colours, only their texture.
        let turn: f64 = 0.6;
        let tip = {
            let (s, c) = turn.sin_cos();
            [PIVOT[0] + 42.0 * c, PIVOT[1] + 42.0 * s]
        };
        let lit = |theta: f64| {
            RgbImage::from_fn(128, 128, |x, y| {
                let (xf, yf) = (x as f64, y as f64);
                let (dx, dy) = (xf - PIVOT[0], yf - PIVOT[1]);
                let (s, c) = theta.sin_cos();
                let u = c * dx + s * dy;
                let dust = ((x * 7 + y * 13) % 11) as f64;
                let v = if on_bar(theta, xf, yf) {
                    70.0 + 25.0 * (u * 1.3).sin()
                } else {
                    200.0 + dust
                };
                let h = 110.0 * (-((xf - tip[0]).powi(2) + (yf - tip[1]).powi(2)) / 200.0).exp();
                let v = (v + h).round().clamp(0.0, 255.0) as u8;
                Rgb([v, v, v])
            })
        };
        let areas = link_areas(
            &lit(0.0),
            &lit(turn),
            &[Rigid2::about(PIVOT, turn)],
            PIVOT,
            60.0,
            &AreaParams::default(),
        );
        let near_tip = |q: &&[f64; 2]| (q[0] - tip[0]).hypot(q[1] - tip[1]) <= 5.0;
        let bar_near_tip = (0..128)
            .flat_map(|y| (0..128).map(move |x| [x as f64, y as f64]))
            .filter(|q| on_bar(turn, q[0], q[1]))
            .filter(|q| near_tip(&q))
            .count();
        let found = areas[0].iter().filter(near_tip).count();
        // (Without the test up to an offset, none; with it 30 of 72: where the grain is faint
        // the patch is plain up to the offset, and a plain patch matches a plain board too.)
        assert!(
            found * 3 > bar_near_tip,
            "{found} of the bar's {bar_near_tip} pixels under the highlight"
        );
        assert!(areas[0].iter().all(|q| within_bar(turn, q[0], q[1], 1.5)));
    }

    #[test]
    fn a_change_of_exposure_is_compensated() {
        let turn = 0.6;
        let areas = turned_bar_areas(turn, 0.8);
        assert!(areas[0].len() > 200, "{}", areas[0].len());
        assert!(areas[0].iter().all(|q| within_bar(turn, q[0], q[1], 1.5)));
    }

    #[test]
    fn a_pixel_two_motions_explain_goes_to_neither() {
        // Two bodies given the same motion: nothing tells them apart.
        let turn = 0.6;
        let m = Rigid2::about(PIVOT, turn);
        let areas = link_areas(
            &scene(0.0, 1.0),
            &scene(turn, 1.0),
            &[m, m],
            PIVOT,
            60.0,
            &AreaParams::default(),
        );
        assert!(areas.iter().all(|a| a.is_empty()));
    }

    #[test]
    fn the_board_lit_brighter_among_the_links_than_around_them_is_not_a_link() {
        // A bar through its pivot (a shears' link: blade and handle) turns a quarter turn, on a
        // board lit 6 % brighter within 45 px of the pivot than in the ring beyond the search.
        // Where the bar was, the board now matches the board the motion maps from, and that place
        // changed (the bar's other half lies there now): tests 1-3 pass there, and only the board's
        // colour tells the board.
        let (pivot, half_length, turn) = ([80.0, 80.0], 40.0, std::f64::consts::FRAC_PI_2);
        let on = |theta: f64, x: f64, y: f64, margin: f64| {
            let (dx, dy) = (x - pivot[0], y - pivot[1]);
            let (s, c) = theta.sin_cos();
            let (u, v) = (c * dx + s * dy, -s * dx + c * dy);
            u.abs() < half_length + margin && v.abs() < 4.0 + margin
        };
        let scene = |theta: f64| {
            RgbImage::from_fn(176, 176, |x, y| {
                let (xf, yf) = (x as f64, y as f64);
                let v = if on(theta, xf, yf, 0.0) {
                    70.0
                } else {
                    let dust = ((x * 7 + y * 13) % 11) as f64;
                    let r = (xf - pivot[0]).hypot(yf - pivot[1]);
                    // 1.06 to 45 px, 1 from 55 px.
                    let light = 1.0 + 0.06 * ((55.0 - r) / 10.0).clamp(0.0, 1.0);
                    (200.0 + dust) * light
                };
                let v = v.round().clamp(0.0, 255.0) as u8;
                Rgb([v, v, v])
            })
        };
        let areas = link_areas(
            &scene(0.0),
            &scene(turn),
            &[Rigid2::about(pivot, turn)],
            pivot,
            50.0,
            &AreaParams::default(),
        );
        let found = &areas[0];
        let ghosts = found.iter().filter(|q| !on(turn, q[0], q[1], 1.5)).count();
        assert_eq!(ghosts, 0, "{ghosts} of {} pixels off the bar", found.len());
        assert!(found.len() > 300, "{}", found.len());
    }

    #[test]
    fn where_the_bar_was_is_board_now_and_where_it_is_is_not() {
        let turn = 0.6;
        // Points along the bar's axis, 20-45 px from the pivot, where it was and where it is.
        let along = |theta: f64| -> Vec<[f64; 2]> {
            (20..=45)
                .map(|u| {
                    let (s, c) = theta.sin_cos();
                    [PIVOT[0] + c * u as f64, PIVOT[1] + s * u as f64]
                })
                .collect()
        };
        let judge = |points: &[[f64; 2]]| {
            board_like(
                &scene(0.0, 1.0),
                &scene(turn, 1.0),
                PIVOT,
                60.0,
                &AreaParams::default(),
                points,
            )
        };
        assert!(judge(&along(0.0)).iter().all(|&b| b));
        assert!(judge(&along(turn)).iter().all(|&b| !b));
        // Off the image: not the board (nothing is known there).
        assert_eq!(judge(&[[-5.0, 10.0]]), vec![false]);
    }

    #[test]
    fn the_board_around_the_object_is_told_from_a_link() {
        let img = scene(0.0, 1.0);
        let samples = ring(&img, PIVOT, 55.0);
        let board = Board::of(&img, &samples, 1);
        // A bare patch of the dusty board, inside the ring, and a patch of the bar.
        assert!(board.looks_like(&img, [60.0, 30.0], 1, 3.0));
        assert!(!board.looks_like(&img, [90.0, 60.0], 1, 3.0));
    }

    #[test]
    fn an_unmoved_scene_gives_no_area() {
        let img = RgbImage::from_fn(40, 40, |x, y| Rgb([(x * 5) as u8, (y * 5) as u8, 100]));
        let a = link_areas(
            &img,
            &img,
            &[STILL],
            [20.0, 20.0],
            15.0,
            &AreaParams::default(),
        );
        assert!(a[0].is_empty());
    }

    #[test]
    fn frames_of_different_sizes_give_no_area() {
        let a = link_areas(
            &RgbImage::new(40, 40),
            &RgbImage::new(40, 30),
            &[STILL],
            [20.0, 20.0],
            15.0,
            &AreaParams::default(),
        );
        assert!(a[0].is_empty());
    }
}
