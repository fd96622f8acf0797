//! Where the tracker may detect features: a rectangle of interest and a mask of ignored pixels.
//!
//! A [`DetectionRegion`] ([`crate::TrackerParams::region`]) restricts detection, in the first
//! frame, at every re-detection and in the focus pass, to the pixels that are inside its
//! rectangle ([`Rect`], when given) and not ignored by its mask ([`Mask`], when given). The
//! quality threshold of detection is then relative to the best corner *inside* the region, as with
//! the mask of OpenCV's `goodFeaturesToTrack`. Coordinates stay those of the whole image.
//!
//! The mask also acts while tracking: a feature whose tracked position falls on an ignored pixel
//! (the pixel `(round(x), round(y))`) is lost in that frame with [`Status::OutOfView`], at its last
//! position outside the mask: the ignored pixels are out of the tracker's view (the robot's own
//! arm or base, a screen, a reflection). The rectangle does not: a feature detected inside it may
//! be followed anywhere in the image.
//!
//! Mask convention: an image of the frames' size; a pixel whose value is not zero (in any channel)
//! is ignored, zero pixels are used. A black image with the robot painted white works.
//!
//! ```
//! use articulate_track::{synth::BlobTexture, DetectionRegion, Mask, Rect, Tracker, TrackerParams};
//! let img = BlobTexture::new(3, 0.0, 0.0, 160.0, 120.0, 30.0, 60.0).render(160, 120, |x, y| (x, y));
//! // Only the left half, and not the 20-pixel band at its top.
//! let region = DetectionRegion::default()
//!     .with_rect(Rect::new(0, 0, 80, 120))
//!     .with_mask(Mask::from_fn(160, 120, "band", |_, y| y < 20));
//! let params = TrackerParams { region, ..TrackerParams::default() };
//! let tracker = Tracker::new(params, &img).unwrap();
//! let points = &tracker.record().points;
//! assert!(!points.is_empty());
//! assert!(points.iter().all(|p| p.x < 80.0 && p.y >= 20.0));
//! ```

use std::sync::Arc;

use articulate_traj::Status;
use serde::{Deserialize, Serialize};

use crate::TrackError;

/// A rectangle of image pixels: columns `x .. x + width`, rows `y .. y + height`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Rect {
    /// First column.
    pub x: u32,
    /// First row.
    pub y: u32,
    /// Columns.
    pub width: u32,
    /// Rows.
    pub height: u32,
}

impl Rect {
    /// The rectangle at `(x, y)` of `width x height` pixels.
    pub fn new(x: u32, y: u32, width: u32, height: u32) -> Rect {
        Rect {
            x,
            y,
            width,
            height,
        }
    }

    /// Whether pixel `(px, py)` is inside.
    pub fn contains(&self, px: u32, py: u32) -> bool {
        px >= self.x
            && py >= self.y
            && u64::from(px) < u64::from(self.x) + u64::from(self.width)
            && u64::from(py) < u64::from(self.y) + u64::from(self.height)
    }

    /// Whether it lies inside an image of `width x height`.
    pub fn fits(&self, width: u32, height: u32) -> bool {
        u64::from(self.x) + u64::from(self.width) <= u64::from(width)
            && u64::from(self.y) + u64::from(self.height) <= u64::from(height)
    }
}

impl std::fmt::Display for Rect {
    /// `x,y,w,h`, the syntax of the command line's `--roi`.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{},{},{},{}", self.x, self.y, self.width, self.height)
    }
}

/// Pixels to ignore, from a mask image: nonzero pixels are ignored.
#[derive(Clone, PartialEq, Eq)]
pub struct Mask {
    name: String,
    width: u32,
    height: u32,
    /// Row-major, `true`: ignored.
    ignored: Vec<bool>,
}

impl std::fmt::Debug for Mask {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Mask")
            .field("name", &self.name)
            .field("size", &(self.width, self.height))
            .field("ignored", &self.ignored_count())
            .finish()
    }
}

impl Mask {
    /// A `width x height` mask named `name` (in messages) whose pixel `(x, y)` is ignored when
    /// `ignored(x, y)`.
    pub fn from_fn(
        width: u32,
        height: u32,
        name: &str,
        mut ignored: impl FnMut(u32, u32) -> bool,
    ) -> Mask {
        let mut v = Vec::with_capacity(width as usize * height as usize);
        for y in 0..height {
            for x in 0..width {
                v.push(ignored(x, y));
            }
        }
        Mask {
            name: name.to_string(),
            width,
            height,
            ignored: v,
        }
    }

    /// The mask of an image: a pixel is ignored when any of its colour channels is not zero
    /// (alpha does not count).
    pub fn from_image(img: &image::DynamicImage, name: &str) -> Mask {
        // 16 bits per channel: no nonzero value of any depth rounds to zero.
        let rgb = img.to_rgb16();
        Mask::from_fn(img.width(), img.height(), name, |x, y| {
            rgb.get_pixel(x, y).0.iter().any(|&c| c != 0)
        })
    }

    /// Read a mask image (PNG, JPEG); errors name the file.
    pub fn open(path: impl AsRef<std::path::Path>) -> Result<Mask, TrackError> {
        let path = path.as_ref();
        let img = crate::source::decode_image(path)?;
        Ok(Mask::from_image(&img, &path.display().to_string()))
    }

    /// The name given (the file, for [`Mask::open`]).
    pub fn name(&self) -> &str {
        &self.name
    }
    /// Width.
    pub fn width(&self) -> u32 {
        self.width
    }
    /// Height.
    pub fn height(&self) -> u32 {
        self.height
    }
    /// Number of ignored pixels.
    pub fn ignored_count(&self) -> usize {
        self.ignored.iter().filter(|&&b| b).count()
    }
    /// Whether pixel `(x, y)` is ignored (pixels outside the mask are not).
    pub fn is_ignored(&self, x: u32, y: u32) -> bool {
        x < self.width
            && y < self.height
            && self.ignored[y as usize * self.width as usize + x as usize]
    }
}

/// Where features may be detected: inside [`DetectionRegion::rect`] (the whole image when
/// `None`) and not on an ignored pixel of [`DetectionRegion::mask`] (see the module docs).
/// [`Default`] is the whole image.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct DetectionRegion {
    /// Rectangle of interest.
    pub rect: Option<Rect>,
    /// Ignored pixels (shared: cloning the parameters does not copy it).
    pub mask: Option<Arc<Mask>>,
}

impl DetectionRegion {
    /// This region, restricted to `rect`.
    pub fn with_rect(mut self, rect: Rect) -> Self {
        self.rect = Some(rect);
        self
    }

    /// This region, without the ignored pixels of `mask`.
    pub fn with_mask(mut self, mask: Mask) -> Self {
        self.mask = Some(Arc::new(mask));
        self
    }

    /// Whether it is the whole image (no rectangle, no mask).
    pub fn is_everywhere(&self) -> bool {
        self.rect.is_none() && self.mask.is_none()
    }

    /// Check what can be checked without a frame: a rectangle is not empty.
    pub fn validate(&self) -> Result<(), TrackError> {
        if let Some(r) = self.rect {
            if r.width == 0 || r.height == 0 {
                return Err(TrackError::Params(format!(
                    "region of interest {r} (x,y,w,h) is empty"
                )));
            }
        }
        Ok(())
    }

    /// Check the region against frames of `width x height` (named `frames` in the message): the
    /// rectangle lies inside them, the mask has their size, and some pixel is left to detect on.
    pub fn check(&self, width: u32, height: u32, frames: &str) -> Result<(), TrackError> {
        self.validate()?;
        if let Some(r) = self.rect {
            if !r.fits(width, height) {
                return Err(TrackError::Region {
                    file: frames.to_string(),
                    problem: format!(
                        "region of interest {r} (x,y,w,h) does not fit in the {width}x{height} frames"
                    ),
                });
            }
        }
        if let Some(m) = &self.mask {
            if (m.width, m.height) != (width, height) {
                return Err(TrackError::Region {
                    file: m.name.clone(),
                    problem: format!(
                        "the mask is {}x{}, the frames ({frames}) are {width}x{height}",
                        m.width, m.height
                    ),
                });
            }
            let r = self.rect.unwrap_or(Rect::new(0, 0, width, height));
            let open =
                (r.y..r.y + r.height).any(|y| (r.x..r.x + r.width).any(|x| !m.is_ignored(x, y)));
            if !open {
                return Err(TrackError::Region {
                    file: m.name.clone(),
                    problem: if self.rect.is_some() {
                        format!("the mask ignores every pixel of the region of interest {r}")
                    } else {
                        "the mask ignores every pixel (nonzero pixels are ignored)".into()
                    },
                });
            }
        }
        Ok(())
    }

    /// Whether a feature may be detected at pixel `(x, y)`.
    pub fn allows(&self, x: u32, y: u32) -> bool {
        let in_rect = match self.rect {
            Some(r) => r.contains(x, y),
            None => true,
        };
        in_rect && !self.mask.as_ref().is_some_and(|m| m.is_ignored(x, y))
    }

    /// Whether the position `(x, y)` lies on an ignored pixel of the mask (a tracked feature there
    /// is lost).
    pub fn masks(&self, x: f32, y: f32) -> bool {
        let Some(m) = &self.mask else {
            return false;
        };
        if !(x.is_finite() && y.is_finite()) {
            return false;
        }
        let (px, py) = (x.round(), y.round());
        px >= 0.0 && py >= 0.0 && m.is_ignored(px as u32, py as u32)
    }

    /// The best detection response inside the region (`resp` is `w x h`, row-major); `None` for
    /// the whole image (the detector takes the image's best).
    pub(crate) fn best_response(&self, resp: &[f32], w: usize, h: usize) -> Option<f32> {
        if self.is_everywhere() {
            return None;
        }
        let r = self.rect.unwrap_or(Rect::new(0, 0, w as u32, h as u32));
        let (x1, y1) = (
            (r.x as usize + r.width as usize).min(w),
            (r.y as usize + r.height as usize).min(h),
        );
        let mut best = 0f32;
        for y in (r.y as usize).min(y1)..y1 {
            for x in (r.x as usize).min(x1)..x1 {
                let v = resp[y * w + x];
                if v > best
                    && !self
                        .mask
                        .as_ref()
                        .is_some_and(|m| m.is_ignored(x as u32, y as u32))
                {
                    best = v;
                }
            }
        }
        Some(best)
    }

    /// Mark lost ([`Status::OutOfView`]) the tracked results whose position lies on an ignored
    /// pixel.
    pub(crate) fn mark_masked(&self, results: &mut [(Status, [f32; 2])]) {
        if self.mask.is_none() {
            return;
        }
        for r in results.iter_mut() {
            if r.0 == Status::Tracked && self.masks(r.1[0], r.1[1]) {
                r.0 = Status::OutOfView;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::synth::BlobTexture;
    use crate::{detect_features, GrayImage, Tracker, TrackerParams};

    fn texture(w: u32, h: u32) -> GrayImage {
        BlobTexture::new(5, 0.0, 0.0, w as f32, h as f32, 30.0, 60.0).render(w, h, |x, y| (x, y))
    }

    #[test]
    fn detection_stays_inside_the_rectangle() {
        let img = texture(200, 150);
        let rect = Rect::new(50, 40, 60, 50);
        let params = TrackerParams {
            region: DetectionRegion::default().with_rect(rect),
            ..TrackerParams::default()
        };
        let pts = detect_features(&img, &params).unwrap();
        assert!(pts.len() > 5, "{}", pts.len());
        for p in &pts {
            assert!(rect.contains(p[0] as u32, p[1] as u32), "{p:?}");
        }
        // The region keeps its own corners: more of them than the whole image's budget puts there.
        let all = detect_features(&img, &TrackerParams::default()).unwrap();
        let inside = all
            .iter()
            .filter(|p| rect.contains(p[0] as u32, p[1] as u32))
            .count();
        assert!(pts.len() >= inside, "{} < {inside}", pts.len());
    }

    #[test]
    fn no_feature_on_ignored_pixels_and_masked_features_are_lost() {
        let a = texture(160, 120);
        // The texture moves right by 2 px per frame; the right quarter is masked.
        let mask = Mask::from_fn(160, 120, "m", |x, _| x >= 120);
        let params = TrackerParams {
            region: DetectionRegion::default().with_mask(mask),
            ..TrackerParams::default()
        };
        let mut t = Tracker::new(params, &a).unwrap();
        assert!(t.record().points.iter().all(|p| p.x.round() < 120.0));
        let tex = BlobTexture::new(5, 0.0, 0.0, 160.0, 120.0, 30.0, 60.0);
        let mut lost_on_mask = 0;
        for k in 1..6 {
            let dx = 2.0 * k as f32;
            let next = tex.render(160, 120, |x, y| (x - dx, y));
            let rec = t.step(&next).unwrap().clone();
            for p in &rec.points {
                if p.status == Status::Tracked {
                    assert!(p.x.round() < 120.0, "tracked on the mask: {p:?}");
                } else if p.status == Status::OutOfView && p.x > 110.0 && p.x < 150.0 {
                    lost_on_mask += 1;
                }
            }
        }
        assert!(lost_on_mask > 0);
    }

    #[test]
    fn checks_name_the_problem() {
        let r = DetectionRegion::default().with_rect(Rect::new(100, 0, 100, 10));
        let e = r.check(150, 100, "frames/").unwrap_err().to_string();
        assert!(
            e.starts_with("frames/: ") && e.contains("does not fit"),
            "{e}"
        );
        assert!(r.check(200, 100, "f").is_ok());
        let empty = DetectionRegion::default().with_rect(Rect::new(0, 0, 0, 5));
        assert!(empty.validate().is_err());
        let m = DetectionRegion::default().with_mask(Mask::from_fn(10, 10, "m.png", |_, _| false));
        let e = m.check(20, 10, "f").unwrap_err().to_string();
        assert!(e.starts_with("m.png: ") && e.contains("10x10"), "{e}");
        let full =
            DetectionRegion::default().with_mask(Mask::from_fn(10, 10, "m.png", |_, _| true));
        assert!(full.check(10, 10, "f").is_err());
        // A frame the region does not fit is refused by the tracker.
        let img = texture(64, 48);
        let params = TrackerParams {
            region: DetectionRegion::default().with_rect(Rect::new(40, 0, 40, 10)),
            ..TrackerParams::default()
        };
        assert!(Tracker::new(params, &img).is_err());
    }

    #[test]
    fn the_focus_pass_detects_inside_the_region_too() {
        use crate::track_frames_focused;
        use articulate_traj::{read_tracks, TrackHeader, TrackStreamWriter};
        // A textured table with a square sliding right by 0.5 px per frame.
        let table = BlobTexture::new(11, 0.0, 0.0, 320.0, 240.0, 60.0, 200.0);
        let patch = BlobTexture::new(12, 0.0, 0.0, 320.0, 240.0, 80.0, 200.0);
        let frames: Vec<GrayImage> = (0..10)
            .map(|k| {
                let dx = 0.5 * k as f32;
                GrayImage::from_fn(320, 240, |x, y| {
                    let (x, y) = (x as f32, y as f32);
                    let u = x - dx;
                    if (140.0..190.0).contains(&u) && (100.0..150.0).contains(&y) {
                        patch.sample(u, y)
                    } else {
                        table.sample(x, y)
                    }
                })
            })
            .collect();
        let rect = Rect::new(100, 60, 130, 130);
        let params = TrackerParams {
            max_features: 100,
            region: DetectionRegion::default().with_rect(rect),
            ..TrackerParams::default()
        };
        let mut w = TrackStreamWriter::new(Vec::new(), &TrackHeader::new(320, 240, "t")).unwrap();
        let (summary, focus) =
            track_frames_focused(|| Ok(frames.iter().cloned().map(Ok)), &params, &mut w, None)
                .unwrap();
        assert!(focus.added > 0, "{focus:?}");
        let bytes = w.finish().unwrap();
        let tracks = read_tracks(&mut &bytes[..], "t").unwrap().tracks;
        assert_eq!(tracks.tracks.len() as u32, summary.features_detected);
        for t in &tracks.tracks {
            let p = t.positions[0];
            assert!(rect.contains(p[0] as u32, p[1] as u32), "{} at {p:?}", t.id);
        }
    }

    #[test]
    fn mask_from_an_image() {
        let mut img = image::GrayImage::new(4, 3);
        img.put_pixel(1, 2, image::Luma([1]));
        let m = Mask::from_image(&image::DynamicImage::ImageLuma8(img), "x");
        assert_eq!(m.ignored_count(), 1);
        assert!(m.is_ignored(1, 2) && !m.is_ignored(2, 1) && !m.is_ignored(9, 9));
    }
}
