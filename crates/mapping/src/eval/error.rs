//! Errors of trajectory evaluation.

use std::path::PathBuf;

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
}

impl EvalError {
    /// Wraps an error with the two files it is about (SPEC §8: errors name the file).
    pub fn with_files(self, gt: impl Into<PathBuf>, est: impl Into<PathBuf>) -> Self {
        match self {
            EvalError::Data(_) => self,
            other => EvalError::Inputs { gt: gt.into(), est: est.into(), inner: Box::new(other) },
        }
    }
}
