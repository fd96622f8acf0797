//! A learned scene as a Rerun recording (`--features rerun`; `articulate render --rrd PATH`):
//! every frame as an image on the `frame` timeline, with the features coloured by body (the
//! colours of [`crate::render::BODY_COLOURS`]), the noise and lost features, the revolute joints as
//! points and the prismatic axes as lines, all in the image's pixel coordinates, for the Rerun
//! viewer (`rerun scene.rrd`).
//!
//! The recording is kept in memory (JPEG frames: some 60 kB each) and written when complete,
//! atomically like every other output (`articulate_format::write_atomic`), so a failed render
//! leaves nothing behind.

use std::path::{Path, PathBuf};

use image::RgbImage;

use crate::cli::CliError;
use crate::render::{Overlay, BODY_COLOURS, JOINT_COLOUR};

/// Radius of a feature's point in the viewer (pixels; as drawn by [`crate::render::draw`]).
const FEATURE_RADIUS_PX: f32 = 2.5;
/// Quality of the frames' JPEG encoding in the recording.
const JPEG_QUALITY: u8 = 90;
/// Radius of a noise or lost feature's point (pixels; as drawn).
const NOISE_RADIUS_PX: f32 = 1.5;
/// Opacity of a noise or lost feature's point, of 255 (as drawn: 0.35).
const NOISE_ALPHA: u8 = 90;
/// Half width of a prismatic axis line (pixels; as drawn, 3 px wide).
const AXIS_RADIUS_PX: f32 = 1.5;
/// Radius of a revolute joint's point (pixels).
const JOINT_RADIUS_PX: f32 = 7.0;

/// An `.rrd` file being written.
pub struct RrdWriter {
    rec: rerun::RecordingStream,
    storage: rerun::sink::MemorySinkStorage,
    path: PathBuf,
}

fn points(p: &[[f64; 2]]) -> Vec<(f32, f32)> {
    p.iter().map(|q| (q[0] as f32, q[1] as f32)).collect()
}

fn colour(c: [u8; 3]) -> rerun::Color {
    rerun::Color::from_rgb(c[0], c[1], c[2])
}

impl RrdWriter {
    /// Start a recording for `path` (written by [`RrdWriter::finish`]).
    pub fn create(path: &Path) -> Result<RrdWriter, CliError> {
        // Enabled whatever `RERUN` says in the environment (`RERUN=off` would give a stream that
        // logs nothing): the user asked for the file.
        let (rec, storage) = rerun::RecordingStreamBuilder::new("articulate")
            .enabled(true)
            .memory()
            .map_err(|e| CliError::Input(format!("{}: cannot record: {e}", path.display())))?;
        Ok(RrdWriter {
            rec,
            storage,
            path: path.to_path_buf(),
        })
    }

    fn problem(&self, e: impl std::fmt::Display) -> CliError {
        CliError::Input(format!("{}: {e}", self.path.display()))
    }

    /// Log frame `k`: the image and what `overlay` draws on it.
    pub fn frame(&self, k: usize, img: &RgbImage, overlay: &Overlay) -> Result<(), CliError> {
        let rec = &self.rec;
        rec.set_time_sequence("frame", k as i64);
        // JPEG, as a phone clip's frames: raw RGB would make 0.9 MB a frame.
        let mut jpeg = Vec::new();
        image::codecs::jpeg::JpegEncoder::new_with_quality(&mut jpeg, JPEG_QUALITY)
            .encode_image(img)
            .map_err(|e| self.problem(e))?;
        let image = rerun::EncodedImage::new(jpeg).with_media_type(rerun::MediaType::jpeg());
        rec.log("frame", &image).map_err(|e| self.problem(e))?;
        for (b, pts) in overlay.bodies.iter().enumerate() {
            let c = BODY_COLOURS[b % BODY_COLOURS.len()];
            let p = rerun::Points2D::new(points(pts))
                .with_colors([colour(c)])
                .with_radii([FEATURE_RADIUS_PX]);
            rec.log(format!("frame/bodies/{b}"), &p)
                .map_err(|e| self.problem(e))?;
        }
        let noise = rerun::Points2D::new(points(&overlay.faded))
            .with_colors([rerun::Color::from_unmultiplied_rgba(
                255,
                255,
                255,
                NOISE_ALPHA,
            )])
            .with_radii([NOISE_RADIUS_PX]);
        rec.log("frame/noise", &noise)
            .map_err(|e| self.problem(e))?;
        let revolute = rerun::Points2D::new(points(&overlay.revolute))
            .with_colors([colour(JOINT_COLOUR)])
            .with_radii([JOINT_RADIUS_PX]);
        rec.log("frame/joints/revolute", &revolute)
            .map_err(|e| self.problem(e))?;
        let reach = f64::from(img.width()).hypot(f64::from(img.height()));
        let axes: Vec<Vec<(f32, f32)>> = overlay
            .prismatic
            .iter()
            .map(|&(p, u)| {
                points(&[
                    [p[0] - u[0] * reach, p[1] - u[1] * reach],
                    [p[0] + u[0] * reach, p[1] + u[1] * reach],
                ])
            })
            .collect();
        let prismatic = rerun::LineStrips2D::new(axes)
            .with_colors([colour(JOINT_COLOUR)])
            .with_radii([AXIS_RADIUS_PX]);
        rec.log("frame/joints/prismatic", &prismatic)
            .map_err(|e| self.problem(e))?;
        Ok(())
    }

    /// Encode the recording and write it to its path, atomically.
    pub fn finish(self) -> Result<(), CliError> {
        let bytes = self.storage.drain_as_bytes().map_err(|e| self.problem(e))?;
        articulate_format::write_atomic(&self.path, |w| w.write_all(&bytes))
            .map_err(|e| CliError::io(&self.path.display().to_string(), e))
    }
}
