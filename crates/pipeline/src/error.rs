//! Typed errors of the end-to-end jobs: each wraps the failing crate's own error, or names the
//! file or stage it is about.

use std::path::{Path, PathBuf};

#[derive(Debug, thiserror::Error)]
pub enum PipelineError {
    #[error(transparent)]
    Data(#[from] matmap_data::DataError),
    #[error(transparent)]
    Model(#[from] matmap_model::ModelError),
    #[error(transparent)]
    Train(#[from] matmap_train::TrainError),
    #[error(transparent)]
    Perception(#[from] matmap_perception::PerceptionError),
    #[error(transparent)]
    Slam(#[from] matmap_slam::SlamError),
    #[error(transparent)]
    Mapping(#[from] matmap_mapping::MappingError),
    #[error(transparent)]
    Eval(#[from] matmap_eval::EvalError),
    #[error("{path}: {source}")]
    Io { path: PathBuf, source: std::io::Error },
    #[error("{path}: {message}")]
    Invalid { path: PathBuf, message: String },
    /// A sequence could not be opened (`what` is `bag` or `sequence`).
    #[error("opening {what} {}: {source}", path.display())]
    Open { what: &'static str, path: PathBuf, source: Box<PipelineError> },
    /// A demo stage failed; names the stage and what it was doing.
    #[error("demo stage `{stage}` ({what}): {source}")]
    Stage { stage: &'static str, what: &'static str, source: Box<PipelineError> },
}

impl PipelineError {
    pub fn io(path: impl AsRef<Path>, source: std::io::Error) -> Self {
        PipelineError::Io { path: path.as_ref().to_path_buf(), source }
    }
    pub fn invalid(path: impl AsRef<Path>, message: impl Into<String>) -> Self {
        PipelineError::Invalid { path: path.as_ref().to_path_buf(), message: message.into() }
    }
}

impl From<matmap_data::config_file::ConfigError> for PipelineError {
    fn from(e: matmap_data::config_file::ConfigError) -> Self {
        PipelineError::Invalid { path: e.path, message: e.message }
    }
}

pub type Result<T, E = PipelineError> = std::result::Result<T, E>;
