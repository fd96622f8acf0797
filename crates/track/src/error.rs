//! The one error type of the tracker.

use std::io;

/// Everything that can go wrong while reading frames, tracking or writing the tracks stream.
///
/// Messages name the file (or stream) and the problem, so they can be shown to a user as they are.
#[derive(Debug, thiserror::Error)]
pub enum TrackError {
    /// A file or folder could not be read.
    #[error("{file}: {source}")]
    Io {
        /// The file or folder, as given.
        file: String,
        /// The underlying error.
        #[source]
        source: io::Error,
    },
    /// An image file could not be decoded (corrupt, truncated, unsupported).
    #[error("{file}: cannot decode image: {message}")]
    Decode {
        /// The image file.
        file: String,
        /// What the decoder said.
        message: String,
    },
    /// A frame's size differs from the first frame's.
    #[error("{file} is {width}x{height}, earlier frames are {expected_width}x{expected_height}")]
    FrameSize {
        /// The frame (file name, or `frame N` when frames come from memory).
        file: String,
        /// Its width.
        width: u32,
        /// Its height.
        height: u32,
        /// Width of the earlier frames.
        expected_width: u32,
        /// Height of the earlier frames.
        expected_height: u32,
    },
    /// A folder holds no image the tracker reads.
    #[error("no PNG or JPEG frames in {dir}")]
    EmptyFolder {
        /// The folder.
        dir: String,
    },
    /// A YUV4MPEG2 stream is malformed, truncated or unsupported.
    #[error("{file}: {problem}")]
    Y4m {
        /// The stream (`<stdin>` for standard input).
        file: String,
        /// What is wrong.
        problem: String,
    },
    /// A file-name pattern (`frames/*.png`) is malformed or matches no frame.
    #[error("{pattern}: {problem}")]
    Pattern {
        /// The pattern, as given.
        pattern: String,
        /// What is wrong.
        problem: String,
    },
    /// The frame source gave no frame at all.
    #[error("{name}: no frames to track")]
    NoFrames {
        /// The source.
        name: String,
    },
    /// An image is unusable (too small, inconsistent buffer).
    #[error("{0}")]
    Image(String),
    /// A tracker parameter is out of range.
    #[error("invalid tracker parameters: {0}")]
    Params(String),
    /// The detection region does not suit the frames (a rectangle outside them, a mask of
    /// another size, nothing left to detect on).
    #[error("{file}: {problem}")]
    Region {
        /// The mask file, or the frames the rectangle does not fit.
        file: String,
        /// What is wrong.
        problem: String,
    },
    /// Writing the tracks stream failed.
    #[error("writing the tracks stream: {0}")]
    Write(#[from] articulate_format::Problem),
}

impl TrackError {
    pub(crate) fn io(file: impl std::fmt::Display, source: io::Error) -> Self {
        TrackError::Io {
            file: file.to_string(),
            source,
        }
    }
    pub(crate) fn y4m(file: &str, problem: impl Into<String>) -> Self {
        TrackError::Y4m {
            file: file.to_string(),
            problem: problem.into(),
        }
    }
}
