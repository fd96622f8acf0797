//! Writing recordings to disk: `frame_0000.png`, ... and `truth.json`, each written to a
//! temporary name and renamed, so a reader never sees a half-written file.

use std::fs;
use std::path::{Path, PathBuf};

use image::ImageEncoder;
use rayon::prelude::*;

use crate::scene::Recording;
use crate::truth::GroundTruth;

/// Name of the ground-truth file in a recording directory.
pub const TRUTH_FILE: &str = "truth.json";

/// Errors of the simulator.
#[derive(Debug, thiserror::Error)]
pub enum SimError {
    /// The scene or object description is unusable.
    #[error("invalid scene: {0}")]
    InvalidSpec(String),
    /// A controller action that cannot be carried out.
    #[error("invalid action: {0}")]
    InvalidAction(String),
    #[error("cannot create directory {path}: {source}")]
    CreateDir {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("cannot write {path}: {source}")]
    Write {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("cannot read {path}: {source}")]
    Read {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("cannot encode PNG {path}: {source}")]
    Png {
        path: PathBuf,
        source: image::ImageError,
    },
    #[error("cannot encode or decode JSON {path}: {source}")]
    Json {
        path: PathBuf,
        source: serde_json::Error,
    },
}

/// File name of frame `k`.
pub fn frame_file_name(k: usize) -> String {
    format!("frame_{k:04}.png")
}

/// Writes `bytes` to `path` through a temporary file in the same directory and a rename.
pub(crate) fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), SimError> {
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let tmp = path.with_file_name(format!(".{name}.tmp"));
    fs::write(&tmp, bytes).map_err(|source| SimError::Write {
        path: tmp.clone(),
        source,
    })?;
    fs::rename(&tmp, path).map_err(|source| {
        let _ = fs::remove_file(&tmp);
        SimError::Write {
            path: path.to_path_buf(),
            source,
        }
    })
}

/// Encodes an image as PNG in memory.
pub fn encode_png(image: &image::RgbImage, path_for_errors: &Path) -> Result<Vec<u8>, SimError> {
    let mut bytes = Vec::new();
    image::codecs::png::PngEncoder::new(&mut bytes)
        .write_image(
            image.as_raw(),
            image.width(),
            image.height(),
            image::ExtendedColorType::Rgb8,
        )
        .map_err(|source| SimError::Png {
            path: path_for_errors.to_path_buf(),
            source,
        })?;
    Ok(bytes)
}

/// Writes the frames as `frame_0000.png`, ... and the ground truth as `truth.json` into `dir`
/// (created if needed).
pub fn write_recording(recording: &Recording, dir: &Path) -> Result<(), SimError> {
    write_frames(&recording.frames, dir)?;
    write_truth(&recording.truth, &dir.join(TRUTH_FILE))
}

/// Writes frames as `frame_0000.png`, `frame_0001.png`, ... into `dir` (created if needed), each
/// atomically.
pub fn write_frames(frames: &[image::RgbImage], dir: &Path) -> Result<(), SimError> {
    fs::create_dir_all(dir).map_err(|source| SimError::CreateDir {
        path: dir.to_path_buf(),
        source,
    })?;
    frames.par_iter().enumerate().try_for_each(|(k, frame)| {
        let path = dir.join(frame_file_name(k));
        let bytes = encode_png(frame, &path)?;
        write_atomic(&path, &bytes)
    })
}

/// Writes ground truth as pretty JSON.
pub fn write_truth(truth: &GroundTruth, path: &Path) -> Result<(), SimError> {
    let json = serde_json::to_vec_pretty(truth).map_err(|source| SimError::Json {
        path: path.to_path_buf(),
        source,
    })?;
    write_atomic(path, &json)
}

/// Reads `truth.json` (or any ground-truth file).
pub fn read_truth(path: &Path) -> Result<GroundTruth, SimError> {
    let bytes = fs::read(path).map_err(|source| SimError::Read {
        path: path.to_path_buf(),
        source,
    })?;
    serde_json::from_slice(&bytes).map_err(|source| SimError::Json {
        path: path.to_path_buf(),
        source,
    })
}
