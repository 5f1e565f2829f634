//! Errors of the SLAM system; each names the file or frame it is about.

use std::path::PathBuf;

#[derive(Debug, thiserror::Error)]
pub enum SlamError {
    #[error("{0}: invalid SLAM settings: {1}")]
    Config(PathBuf, String),
    #[error("{0}: invalid BoW vocabulary: {1}")]
    Vocabulary(PathBuf, String),
    #[error("{0}: SLAM map file: {1}")]
    MapFile(PathBuf, String),
    #[error("frame at t={timestamp}: {message}")]
    Frame { timestamp: f64, message: String },
    #[error("local mapping: {0}")]
    MappingThread(String),
    #[error(transparent)]
    Data(#[from] matmap_data::DataError),
}
