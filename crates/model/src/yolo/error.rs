//! Typed errors of the detector crate part: every one names the file (or the config) and what is
//! wrong with it, so the CLI can print one clear line.

use std::path::PathBuf;

/// What can go wrong when loading a detector config or a YOLO-layout detection dataset.
#[derive(Debug, thiserror::Error)]
pub enum YoloError {
    /// A file could not be read or listed.
    #[error("{path}: {source}")]
    Io {
        /// The file or folder.
        path: PathBuf,
        /// The underlying error.
        source: std::io::Error,
    },
    /// A text file (config TOML, label file, class list) does not parse.
    #[error("{path}: {message}")]
    Parse {
        /// The file.
        path: PathBuf,
        /// What is wrong, with the line number where there is one.
        message: String,
    },
    /// An image could not be decoded.
    #[error("{path}: cannot decode image: {message}")]
    Image {
        /// The image file.
        path: PathBuf,
        /// The decoder's message.
        message: String,
    },
    /// A config parses but its values cannot make a detector.
    #[error("{origin}: invalid YOLO config: {message}")]
    Config {
        /// The config file, or `<in-memory>`.
        origin: String,
        /// What is wrong.
        message: String,
    },
    /// A weight file cannot be read or does not fit the detector.
    #[error("{path}: {message}")]
    Weights {
        /// The weight file.
        path: PathBuf,
        /// What is wrong (missing, unexpected or mis-shaped tensors).
        message: String,
    },
    /// A dataset folder does not have the YOLO text layout.
    #[error("{path}: {message}")]
    Layout {
        /// The dataset folder.
        path: PathBuf,
        /// What is missing or inconsistent.
        message: String,
    },
}

impl YoloError {
    pub(crate) fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        Self::Io { path: path.into(), source }
    }

    pub(crate) fn parse(path: impl Into<PathBuf>, message: impl Into<String>) -> Self {
        Self::Parse { path: path.into(), message: message.into() }
    }
}
