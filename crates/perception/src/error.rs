//! Typed errors of network inference; each names the checkpoint, file or frame it is about.

use std::path::{Path, PathBuf};

#[derive(Debug, thiserror::Error)]
pub enum PerceptionError {
    #[error(transparent)]
    Data(#[from] matmap_data::DataError),
    #[error("{path}: {source}")]
    Io { path: PathBuf, source: std::io::Error },
    #[error("{path}: {message}")]
    Invalid { path: PathBuf, message: String },
    #[error("{0}")]
    Config(String),
    /// A detection source driven by [`crate::run_detection`] failed.
    #[error(transparent)]
    Source(matmap_data::detections::DetectionError),
}

impl PerceptionError {
    pub fn io(path: impl AsRef<Path>, source: std::io::Error) -> Self {
        PerceptionError::Io { path: path.as_ref().to_path_buf(), source }
    }
    pub fn invalid(path: impl AsRef<Path>, message: impl Into<String>) -> Self {
        PerceptionError::Invalid { path: path.as_ref().to_path_buf(), message: message.into() }
    }
}

pub type Result<T, E = PerceptionError> = std::result::Result<T, E>;
