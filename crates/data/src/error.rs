//! Typed errors of the data crate. Every variant names the file it is about .

use std::path::{Path, PathBuf};

#[derive(Debug, thiserror::Error)]
pub enum DataError {
    #[error("{path}: {source}")]
    Io { path: PathBuf, source: std::io::Error },
    #[error("{path}: {message}")]
    Parse { path: PathBuf, message: String },
    #[error("{path}: cannot decode image: {message}")]
    Image { path: PathBuf, message: String },
    #[error("{path}: {message}")]
    Format { path: PathBuf, message: String },
    #[error("unknown material `{0}` (expected one of {list})", list = crate::taxonomy::Material::header_list())]
    UnknownMaterial(String),
    /// A split or fold that cannot be made from the given samples (too few samples or groups).
    #[error("cannot make split: {0}")]
    Split(String),
    #[error(transparent)]
    Config(#[from] crate::config_file::ConfigError),
}

impl DataError {
    pub fn io(path: impl AsRef<Path>, source: std::io::Error) -> Self {
        DataError::Io { path: path.as_ref().to_path_buf(), source }
    }
    pub fn parse(path: impl AsRef<Path>, message: impl Into<String>) -> Self {
        DataError::Parse { path: path.as_ref().to_path_buf(), message: message.into() }
    }
    pub fn image(path: impl AsRef<Path>, message: impl Into<String>) -> Self {
        DataError::Image { path: path.as_ref().to_path_buf(), message: message.into() }
    }
    pub fn format(path: impl AsRef<Path>, message: impl Into<String>) -> Self {
        DataError::Format { path: path.as_ref().to_path_buf(), message: message.into() }
    }
}

pub type Result<T, E = DataError> = std::result::Result<T, E>;
