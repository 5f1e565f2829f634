//! Errors of trajectory and map evaluation; each names the file it is about.

use std::path::{Path, PathBuf};

use matmap_data::DataError;

#[derive(Debug, thiserror::Error)]
pub enum EvalError {
    /// A trajectory file could not be read.
    #[error(transparent)]
    Data(#[from] DataError),
    /// The two trajectories do not overlap enough to compute the metric.
    #[error("{what}")]
    TooFewPairs { what: String },
    /// A metric was asked of the wrong pair of files; names both.
    #[error("ground truth {gt}, estimate {est}: {inner}")]
    Inputs { gt: PathBuf, est: PathBuf, inner: Box<EvalError> },
    #[error("invalid option: {0}")]
    Option(String),
    #[error("{path}: {source}")]
    Io { path: PathBuf, source: std::io::Error },
    /// A map folder or ground-truth file that does not hold what it should.
    #[error("{path}: {message}")]
    Invalid { path: PathBuf, message: String },
    /// The map folder's `map.ply` could not be read.
    #[error(transparent)]
    Mapping(#[from] matmap_mapping::MappingError),
}

impl EvalError {
    pub fn io(path: impl AsRef<Path>, source: std::io::Error) -> Self {
        EvalError::Io { path: path.as_ref().to_path_buf(), source }
    }
    pub fn invalid(path: impl AsRef<Path>, message: impl Into<String>) -> Self {
        EvalError::Invalid { path: path.as_ref().to_path_buf(), message: message.into() }
    }

    /// Wraps an error with the two files it is about (errors name the file).
    pub fn with_files(self, gt: impl Into<PathBuf>, est: impl Into<PathBuf>) -> Self {
        match self {
            EvalError::Data(_) => self,
            other => EvalError::Inputs { gt: gt.into(), est: est.into(), inner: Box::new(other) },
        }
    }
}

pub type Result<T, E = EvalError> = std::result::Result<T, E>;
