//! Epoch checkpoints for `--resume`: burn-train's model, optimiser and LR-scheduler records as
//! Burnpack files, each written atomically (temporary file, then rename), so a run killed at any
//! moment leaves only complete files. The last complete epoch is the highest epoch for which all
//! three records exist.

use std::path::{Path, PathBuf};

use burn::train::checkpoint::{Checkpoint, Checkpointer, CheckpointerError};
use matmap_data::fsutil::write_atomic;

/// The three record kinds burn-train saves per epoch.
pub const RECORDS: [&str; 3] = ["model", "optim", "scheduler"];

/// Like burn-train's `FileCheckpointer` (same `<name>-<epoch>.bpk` names), but atomic.
pub struct AtomicFileCheckpointer {
    directory: PathBuf,
    name: String,
}

impl AtomicFileCheckpointer {
    pub fn new(directory: impl AsRef<Path>, name: &str) -> Self {
        AtomicFileCheckpointer { directory: directory.as_ref().to_path_buf(), name: name.to_string() }
    }

    fn path_for_epoch(&self, epoch: usize) -> PathBuf {
        record_path(&self.directory, &self.name, epoch)
    }
}

pub fn record_path(directory: &Path, name: &str, epoch: usize) -> PathBuf {
    directory.join(format!("{name}-{epoch}.bpk"))
}

impl<R: Checkpoint> Checkpointer<R> for AtomicFileCheckpointer {
    fn save(&self, epoch: usize, record: R) -> Result<(), CheckpointerError> {
        std::fs::create_dir_all(&self.directory).map_err(CheckpointerError::IOError)?;
        let bytes = record.checkpoint_into_bytes().map_err(CheckpointerError::Record)?;
        write_atomic(&self.path_for_epoch(epoch), &bytes)
            .map_err(|e| CheckpointerError::IOError(std::io::Error::other(e.to_string())))
    }

    fn delete(&self, epoch: usize) -> Result<(), CheckpointerError> {
        let path = self.path_for_epoch(epoch);
        if path.exists() {
            std::fs::remove_file(path).map_err(CheckpointerError::IOError)?;
        }
        Ok(())
    }

    fn restore(&self, epoch: usize) -> Result<R, CheckpointerError> {
        let path = self.path_for_epoch(epoch);
        if !path.is_file() {
            return Err(CheckpointerError::IOError(std::io::Error::new(
                std::io::ErrorKind::NotFound,
                format!("{}: no such checkpoint", path.display()),
            )));
        }
        R::load(path)
    }
}

/// The highest epoch whose three records are all present in `directory` (`None` if none is).
pub fn last_complete_epoch(directory: &Path) -> Option<usize> {
    let entries = std::fs::read_dir(directory).ok()?;
    let mut epochs: Vec<usize> = entries
        .flatten()
        .filter_map(|e| {
            let name = e.file_name().to_string_lossy().into_owned();
            name.strip_prefix("model-")?.strip_suffix(".bpk")?.parse().ok()
        })
        .collect();
    epochs.sort_unstable();
    epochs.into_iter().rev().find(|&e| RECORDS.iter().all(|r| record_path(directory, r, e).is_file()))
}

/// Reads back the records of `epoch` that `--resume` will start from (`kinds` of [`RECORDS`]),
/// so that a damaged file (truncated by a full disk, edited, another format) is one error naming
/// it instead of a failure inside the training loop.
pub fn verify_records(directory: &Path, epoch: usize, kinds: &[&str]) -> crate::error::Result<()> {
    use burn::optim::OptimizerRecord;
    use burn::store::ModuleRecord;
    for &kind in kinds {
        let path = record_path(directory, kind, epoch);
        let loaded = match kind {
            "model" => <ModuleRecord as Checkpoint>::load(path.clone()).map(drop),
            "optim" => <OptimizerRecord as Checkpoint>::load(path.clone()).map(drop),
            _ => <burn::lr_scheduler::LrSchedulerRecord as Checkpoint>::load(path.clone()).map(drop),
        };
        loaded.map_err(|e| {
            crate::error::TrainError::invalid(&path, format!("cannot resume from this epoch record: {e}"))
        })?;
    }
    Ok(())
}
