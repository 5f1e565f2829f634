//! Typed errors of the model crate. Every variant that is about a file names it.

use std::path::{Path, PathBuf};

#[derive(Debug, thiserror::Error)]
pub enum ModelError {
    #[error("{path}: {source}")]
    Io { path: PathBuf, source: std::io::Error },
    #[error("{path}: {message}")]
    Parse { path: PathBuf, message: String },
    /// Weights that do not fit the model: every missing, unexpected and mis-shaped key is listed.
    #[error("{path}: weights do not match the model:\n{report}")]
    Weights { path: PathBuf, report: String },
    #[error("{path}: checkpoint does not match the requested model: {message}")]
    CheckpointMismatch { path: PathBuf, message: String },
    #[error("invalid model configuration: {0}")]
    Config(String),
    #[error(
        "backend `{name}` is not compiled into this build (compiled: {compiled}); rebuild with `--features {name}`"
    )]
    BackendNotCompiled { name: String, compiled: String },
    #[error("unknown backend `{0}` (expected flex, wgpu, cuda or ndarray)")]
    UnknownBackend(String),
}

impl ModelError {
    pub fn io(path: impl AsRef<Path>, source: std::io::Error) -> Self {
        ModelError::Io { path: path.as_ref().to_path_buf(), source }
    }
    pub fn parse(path: impl AsRef<Path>, message: impl Into<String>) -> Self {
        ModelError::Parse { path: path.as_ref().to_path_buf(), message: message.into() }
    }
}

pub type Result<T, E = ModelError> = std::result::Result<T, E>;

/// Writes `bytes` to `path` through a temporary file in the same folder and a rename, so a crash
/// never leaves a half-written checkpoint.
pub(crate) fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    use std::io::Write;
    let dir = path.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(Path::new("."));
    std::fs::create_dir_all(dir).map_err(|e| ModelError::io(dir, e))?;
    let name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    let tmp = dir.join(format!(".{name}.tmp{}", std::process::id()));
    let mut f = std::fs::File::create(&tmp).map_err(|e| ModelError::io(&tmp, e))?;
    f.write_all(bytes).and_then(|_| f.sync_all()).map_err(|e| ModelError::io(&tmp, e))?;
    drop(f);
    std::fs::rename(&tmp, path).map_err(|e| ModelError::io(path, e))
}
