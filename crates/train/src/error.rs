//! Typed errors of the training crate.

use std::path::{Path, PathBuf};

#[derive(Debug, thiserror::Error)]
pub enum TrainError {
    #[error(transparent)]
    Data(#[from] matmap_data::DataError),
    #[error("{path}: {source}")]
    Io { path: PathBuf, source: std::io::Error },
    #[error("{path}: {message}")]
    Invalid { path: PathBuf, message: String },
    #[error("{0}")]
    Config(String),
    /// Training produced a non-finite loss; nothing of that epoch was saved.
    #[error("{path}: training diverged at epoch {epoch}: {message}")]
    Diverged { path: PathBuf, epoch: usize, message: String },
}

impl TrainError {
    pub fn io(path: impl AsRef<Path>, source: std::io::Error) -> Self {
        TrainError::Io { path: path.as_ref().to_path_buf(), source }
    }
    pub fn invalid(path: impl AsRef<Path>, message: impl Into<String>) -> Self {
        TrainError::Invalid { path: path.as_ref().to_path_buf(), message: message.into() }
    }
}

pub type Result<T, E = TrainError> = std::result::Result<T, E>;
