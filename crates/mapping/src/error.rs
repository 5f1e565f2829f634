//! Typed errors of the mapping crate.

use std::path::{Path, PathBuf};

#[derive(Debug, thiserror::Error)]
pub enum MappingError {
    #[error(transparent)]
    Data(#[from] matmap_data::DataError),
    #[error("{path}: {source}")]
    Io { path: PathBuf, source: std::io::Error },
    #[error("{path}: {message}")]
    Invalid { path: PathBuf, message: String },
    #[error("{0}")]
    Config(String),
    /// The detection source (a file, or networks run on the frames) failed.
    #[error(transparent)]
    Detections(matmap_data::detections::DetectionError),
}

impl MappingError {
    pub fn io(path: impl AsRef<Path>, source: std::io::Error) -> Self {
        MappingError::Io { path: path.as_ref().to_path_buf(), source }
    }
    pub fn invalid(path: impl AsRef<Path>, message: impl Into<String>) -> Self {
        MappingError::Invalid { path: path.as_ref().to_path_buf(), message: message.into() }
    }
}

pub type Result<T, E = MappingError> = std::result::Result<T, E>;
