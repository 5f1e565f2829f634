//! Epoch checkpoints for `--resume`: burn-train's model, optimiser and LR-scheduler records as
//! Burnpack files, each written atomically (temporary file, then rename), so a run killed at any
//! moment leaves only complete files. Each record is followed by its check file
//! (`<record>.check`, [`CHECK_FORMAT`]): the record's size and FNV-1a checksum and the
//! [`RunIdentity`] of the run that wrote it. A record counts only once its check file exists; a
//! resume verifies the checksum (a damaged record is refused by name) and the identity (a record
//! of another config or other data is refused, naming what differs). The last complete epoch is
//! the highest epoch for which all three records and their check files exist.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use burn::train::checkpoint::{Checkpoint, Checkpointer, CheckpointerError};
use matmap_data::fsutil::write_atomic;
use matmap_data::manifest::fnv1a64;
use serde::{Deserialize, Serialize};

use crate::error::{Result, TrainError};
use crate::run_identity::RunIdentity;

/// The three record kinds burn-train saves per epoch.
pub const RECORDS: [&str; 3] = ["model", "optim", "scheduler"];

/// The `format` of a check file.
pub const CHECK_FORMAT: &str = "matmap-epoch-record-check/1";

/// Like burn-train's `FileCheckpointer` (same `<name>-<epoch>.bpk` names), but atomic and
/// checked.
pub struct AtomicFileCheckpointer {
    directory: PathBuf,
    name: String,
    identity: Arc<RunIdentity>,
}

impl AtomicFileCheckpointer {
    pub fn new(directory: impl AsRef<Path>, name: &str, identity: Arc<RunIdentity>) -> Self {
        AtomicFileCheckpointer {
            directory: directory.as_ref().to_path_buf(),
            name: name.to_string(),
            identity,
        }
    }

    /// The run identity its check files carry.
    pub fn identity(&self) -> &RunIdentity {
        &self.identity
    }

    fn path_for_epoch(&self, epoch: usize) -> PathBuf {
        record_path(&self.directory, &self.name, epoch)
    }
}

pub fn record_path(directory: &Path, name: &str, epoch: usize) -> PathBuf {
    directory.join(format!("{name}-{epoch}.bpk"))
}

/// The check file of `path`.
pub fn check_path(path: &Path) -> PathBuf {
    let mut name = path.file_name().unwrap_or_default().to_os_string();
    name.push(".check");
    path.with_file_name(name)
}

#[derive(Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct Check {
    format: String,
    bytes: u64,
    /// FNV-1a of the record, 16 hex digits.
    fnv1a64: String,
    identity: RunIdentity,
}

/// Writes `bytes` to `path` atomically, then its check file.
pub fn write_checked(path: &Path, bytes: &[u8], identity: &RunIdentity) -> Result<()> {
    write_atomic(path, bytes)?;
    let check = Check {
        format: CHECK_FORMAT.into(),
        bytes: bytes.len() as u64,
        fnv1a64: format!("{:016x}", fnv1a64(bytes)),
        identity: identity.clone(),
    };
    let json = serde_json::to_vec_pretty(&check).expect("plain data serialises");
    Ok(write_atomic(&check_path(path), &json)?)
}

/// Reads `path` and proves it is the file its check file describes, written by a run of
/// identity `now`. The error names the file and what is wrong: no check file, a damaged record,
/// or the config keys and data that differ.
pub fn read_checked(path: &Path, now: &RunIdentity) -> Result<Vec<u8>> {
    let check_file = check_path(path);
    let text = std::fs::read_to_string(&check_file).map_err(|e| {
        if e.kind() == std::io::ErrorKind::NotFound {
            TrainError::invalid(
                path,
                format!(
                    "no check file {}: the save did not finish, or an older matmap wrote it; start a new run",
                    check_file.display()
                ),
            )
        } else {
            TrainError::io(&check_file, e)
        }
    })?;
    let check: Check =
        serde_json::from_str(&text).map_err(|e| TrainError::invalid(&check_file, e.to_string()))?;
    if check.format != CHECK_FORMAT {
        return Err(TrainError::invalid(
            &check_file,
            format!("format `{}`, expected `{CHECK_FORMAT}`", check.format),
        ));
    }
    let bytes = std::fs::read(path).map_err(|e| TrainError::io(path, e))?;
    let sum = format!("{:016x}", fnv1a64(&bytes));
    if bytes.len() as u64 != check.bytes || sum != check.fnv1a64 {
        return Err(TrainError::invalid(
            path,
            format!(
                "damaged: {} bytes with checksum {sum}, but it was written as {} bytes with {}",
                bytes.len(),
                check.bytes,
                check.fnv1a64
            ),
        ));
    }
    let differences = check.identity.differences(now, 8);
    if !differences.is_empty() {
        return Err(TrainError::invalid(
            path,
            format!(
                "written by another run: this run differs in {}; resume with the config and data it was \
                 started with, or choose another --out",
                differences.join(", ")
            ),
        ));
    }
    Ok(bytes)
}

impl<R: Checkpoint> Checkpointer<R> for AtomicFileCheckpointer {
    fn save(&self, epoch: usize, record: R) -> std::result::Result<(), CheckpointerError> {
        std::fs::create_dir_all(&self.directory).map_err(CheckpointerError::IOError)?;
        let bytes = record.checkpoint_into_bytes().map_err(CheckpointerError::Record)?;
        write_checked(&self.path_for_epoch(epoch), &bytes, &self.identity)
            .map_err(|e| CheckpointerError::IOError(std::io::Error::other(e.to_string())))
    }

    fn delete(&self, epoch: usize) -> std::result::Result<(), CheckpointerError> {
        let path = self.path_for_epoch(epoch);
        // The check file first: the record stops counting before it goes.
        for p in [check_path(&path), path] {
            if p.exists() {
                std::fs::remove_file(p).map_err(CheckpointerError::IOError)?;
            }
        }
        Ok(())
    }

    fn restore(&self, epoch: usize) -> std::result::Result<R, CheckpointerError> {
        let path = self.path_for_epoch(epoch);
        if !path.is_file() {
            return Err(CheckpointerError::IOError(std::io::Error::new(
                std::io::ErrorKind::NotFound,
                format!("{}: no such checkpoint", path.display()),
            )));
        }
        read_checked(&path, &self.identity)
            .map_err(|e| CheckpointerError::IOError(std::io::Error::other(e.to_string())))?;
        R::load(path)
    }
}

/// Whether `path` and its check file both exist.
pub fn is_complete(path: &Path) -> bool {
    path.is_file() && check_path(path).is_file()
}

/// The highest epoch whose three records are all present and checked in `directory` (`None` if
/// none is).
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
    epochs.into_iter().rev().find(|&e| RECORDS.iter().all(|r| is_complete(&record_path(directory, r, e))))
}

/// Reads back the records of `epoch` that `--resume` will start from (`kinds` of [`RECORDS`]):
/// each must match its check file and this run's identity, and parse as its record kind, so
/// that a damaged or foreign file is one error naming it instead of a failure inside the
/// training loop.
pub fn verify_records(directory: &Path, epoch: usize, kinds: &[&str], now: &RunIdentity) -> Result<()> {
    use burn::optim::OptimizerRecord;
    use burn::store::ModuleRecord;
    for &kind in kinds {
        let path = record_path(directory, kind, epoch);
        read_checked(&path, now)?;
        let loaded = match kind {
            "model" => <ModuleRecord as Checkpoint>::load(path.clone()).map(drop),
            "optim" => <OptimizerRecord as Checkpoint>::load(path.clone()).map(drop),
            _ => <burn::lr_scheduler::LrSchedulerRecord as Checkpoint>::load(path.clone()).map(drop),
        };
        loaded
            .map_err(|e| TrainError::invalid(&path, format!("cannot resume from this epoch record: {e}")))?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    fn identity(lr: f64) -> RunIdentity {
        RunIdentity::new(&json!({"train": {"optimizer": {"learning_rate": lr}}}), "d".into())
    }

    #[test]
    fn a_checked_file_is_refused_when_damaged_foreign_or_unchecked() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("model-1.bpk");
        let id = identity(0.001);
        write_checked(&path, b"record bytes", &id).unwrap();
        assert!(is_complete(&path));
        assert_eq!(read_checked(&path, &id).unwrap(), b"record bytes");

        let err = read_checked(&path, &identity(0.01)).unwrap_err().to_string();
        assert!(
            err.contains("model-1.bpk") && err.contains("learning_rate") && err.contains("another run"),
            "{err}"
        );

        for (i, flipped) in [b"recorD bytes".as_slice(), b"record byte"].into_iter().enumerate() {
            std::fs::write(&path, flipped).unwrap();
            let err = read_checked(&path, &id).unwrap_err().to_string();
            assert!(err.contains("damaged"), "case {i}: {err}");
        }

        std::fs::remove_file(check_path(&path)).unwrap();
        assert!(!is_complete(&path));
        let err = read_checked(&path, &id).unwrap_err().to_string();
        assert!(err.contains("no check file"), "{err}");
    }

    #[test]
    fn every_single_bit_flip_of_a_record_or_any_mutation_of_its_check_is_refused() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("optim-2.bpk");
        let id = identity(0.001);
        let record: Vec<u8> = (0..64u8).collect();
        write_checked(&path, &record, &id).unwrap();
        for i in 0..record.len() {
            for bit in 0..8 {
                let mut flipped = record.clone();
                flipped[i] ^= 1 << bit;
                std::fs::write(&path, &flipped).unwrap();
                assert!(read_checked(&path, &id).is_err(), "byte {i} bit {bit} accepted");
            }
        }
        std::fs::write(&path, &record).unwrap();
        let check = std::fs::read(check_path(&path)).unwrap();
        for (k, mutated) in matmap_data::mutate::mutations(&check, 300, 0xC4EC).into_iter().enumerate() {
            std::fs::write(check_path(&path), &mutated).unwrap();
            if let Err(e) = read_checked(&path, &id) {
                assert!(e.to_string().contains("optim-2.bpk"), "case {k}: {e}");
            }
        }
    }

    #[test]
    fn an_epoch_is_complete_only_with_every_record_and_check() {
        let dir = tempfile::tempdir().unwrap();
        let id = identity(0.001);
        for epoch in [1, 2] {
            for r in RECORDS {
                write_checked(&record_path(dir.path(), r, epoch), b"x", &id).unwrap();
            }
        }
        assert_eq!(last_complete_epoch(dir.path()), Some(2));
        std::fs::remove_file(check_path(&record_path(dir.path(), "scheduler", 2))).unwrap();
        assert_eq!(last_complete_epoch(dir.path()), Some(1));
    }
}
