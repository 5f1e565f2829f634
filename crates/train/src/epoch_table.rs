//! `metrics.csv` of a run folder: one row per epoch, one column per epoch scalar that the run logs
//! to TensorBoard (`train/epoch/loss` is the column `train/loss`), so a spreadsheet or pandas
//! reads the learning curves without a TensorBoard reader.
//!
//! The file is rewritten whole (atomically) after every epoch. A resumed run keeps the rows up to
//! the epoch it resumes from and drops later ones, which an interrupted process may have written
//! after its last complete checkpoint. The cells are numbers and the header holds tag names
//! with commas and quotes replaced, so the file needs no quoting; that is why it is written here
//! and not through a CSV crate.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

use crate::error::{Result, TrainError};

/// File name inside a run folder.
pub const METRICS_CSV: &str = "metrics.csv";

/// Per-epoch scalars, keyed by epoch (1-based) and column.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct EpochTable {
    path: PathBuf,
    rows: BTreeMap<usize, BTreeMap<String, f64>>,
}

/// The column of a TensorBoard tag: `<split>/epoch/<metric>` → `<split>/<metric>`.
pub fn column_of(tag: &str) -> String {
    let name = tag.replacen("/epoch/", "/", 1);
    name.chars().map(|c| if matches!(c, ',' | '"' | '\n' | '\r') { '_' } else { c }).collect()
}

impl EpochTable {
    /// A table written to `path`. With `resume_from = Some(k)` the rows of epochs `1..=k` of an
    /// existing file are kept; otherwise the table starts empty.
    pub fn open(path: impl AsRef<Path>, resume_from: Option<usize>) -> Result<Self> {
        let path = path.as_ref().to_path_buf();
        let mut table = EpochTable { path: path.clone(), rows: BTreeMap::new() };
        if let Some(k) = resume_from
            && path.is_file()
        {
            let mut read = Self::read(&path)?;
            read.rows.retain(|&e, _| e <= k);
            table.rows = read.rows;
        }
        Ok(table)
    }

    /// Reads a `metrics.csv`; an error names the file and the line.
    pub fn read(path: impl AsRef<Path>) -> Result<Self> {
        let path = path.as_ref().to_path_buf();
        let text = std::fs::read_to_string(&path).map_err(|e| TrainError::io(&path, e))?;
        let mut lines = text.lines();
        let header: Vec<&str> = lines.next().unwrap_or("").split(',').collect();
        if header.first() != Some(&"epoch") {
            return Err(TrainError::invalid(&path, "line 1: expected a header starting with `epoch`"));
        }
        let mut rows = BTreeMap::new();
        for (i, line) in lines.enumerate().filter(|(_, l)| !l.trim().is_empty()) {
            let bad = |what: String| TrainError::invalid(&path, format!("line {}: {what}", i + 2));
            let cells: Vec<&str> = line.split(',').collect();
            if cells.len() != header.len() {
                return Err(bad(format!("{} cells, the header has {}", cells.len(), header.len())));
            }
            let epoch: usize =
                cells[0].parse().map_err(|_| bad(format!("epoch `{}` is not a number", cells[0])))?;
            let mut row = BTreeMap::new();
            for (name, cell) in header.iter().zip(&cells).skip(1) {
                if cell.is_empty() {
                    continue;
                }
                let value: f64 =
                    cell.parse().map_err(|_| bad(format!("{name}: `{cell}` is not a number")))?;
                row.insert(name.to_string(), value);
            }
            rows.insert(epoch, row);
        }
        Ok(EpochTable { path, rows })
    }

    /// Sets one cell (a TensorBoard tag or a column name). Non-finite values are left out.
    pub fn record(&mut self, epoch: usize, tag: &str, value: f64) {
        if value.is_finite() {
            self.rows.entry(epoch).or_default().insert(column_of(tag), value);
        }
    }

    /// The value of `column` at `epoch`.
    pub fn get(&self, epoch: usize, column: &str) -> Option<f64> {
        self.rows.get(&epoch)?.get(column).copied()
    }

    /// Epochs with a row, ascending.
    pub fn epochs(&self) -> Vec<usize> {
        self.rows.keys().copied().collect()
    }

    /// Every column but `epoch`, sorted.
    pub fn columns(&self) -> Vec<String> {
        let set: BTreeSet<&String> = self.rows.values().flat_map(|r| r.keys()).collect();
        set.into_iter().cloned().collect()
    }

    /// The epoch among `candidates` with the best value of `column` (`higher_is_better` picks the
    /// direction); ties go to the earlier epoch. `None` when no candidate has a value.
    pub fn best(&self, column: &str, higher_is_better: bool, candidates: &[usize]) -> Option<(usize, f64)> {
        let mut best: Option<(usize, f64)> = None;
        for &e in candidates {
            let Some(v) = self.get(e, column) else { continue };
            let better = match best {
                None => true,
                Some((_, b)) => {
                    if higher_is_better {
                        v > b
                    } else {
                        v < b
                    }
                }
            };
            if better {
                best = Some((e, v));
            }
        }
        best
    }

    /// Writes the table atomically.
    pub fn write(&self) -> Result<()> {
        let columns = self.columns();
        let mut text = String::from("epoch");
        for c in &columns {
            text.push(',');
            text.push_str(c);
        }
        text.push('\n');
        for (epoch, row) in &self.rows {
            text.push_str(&epoch.to_string());
            for c in &columns {
                text.push(',');
                if let Some(v) = row.get(c) {
                    text.push_str(&v.to_string());
                }
            }
            text.push('\n');
        }
        matmap_data::fsutil::write_atomic(&self.path, text.as_bytes())?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trips_and_resume_drops_later_rows() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join(METRICS_CSV);
        let mut t = EpochTable::open(&path, None).unwrap();
        t.record(1, "train/epoch/loss", 2.5);
        t.record(1, "valid/epoch/accuracy", 40.0);
        t.record(2, "train/epoch/loss", 1.5);
        t.record(2, "valid/epoch/accuracy", 55.0);
        t.record(3, "train/epoch/loss", f64::NAN);
        t.record(3, "valid/epoch/ap50/a,b", 0.25);
        t.write().unwrap();
        let text = std::fs::read_to_string(&path).unwrap();
        assert_eq!(text.lines().next().unwrap(), "epoch,train/loss,valid/accuracy,valid/ap50/a_b");
        assert_eq!(text.lines().nth(3).unwrap(), "3,,,0.25");
        let back = EpochTable::read(&path).unwrap();
        assert_eq!(back.get(2, "valid/accuracy"), Some(55.0));
        assert_eq!(back.get(3, "train/loss"), None);
        assert_eq!(back.best("valid/accuracy", true, &[1, 2, 3]), Some((2, 55.0)));
        assert_eq!(back.best("train/loss", false, &[1, 2]), Some((2, 1.5)));
        assert_eq!(back.best("train/loss", false, &[3]), None);
        let resumed = EpochTable::open(&path, Some(1)).unwrap();
        assert_eq!(resumed.epochs(), vec![1]);
    }

    #[test]
    fn a_malformed_file_names_the_line() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join(METRICS_CSV);
        std::fs::write(&path, "epoch,train/loss\n1,0.5\n2,x\n").unwrap();
        let err = EpochTable::read(&path).unwrap_err().to_string();
        assert!(err.contains("metrics.csv") && err.contains("line 3") && err.contains("train/loss"), "{err}");
        std::fs::write(&path, "loss\n").unwrap();
        assert!(EpochTable::read(&path).unwrap_err().to_string().contains("line 1"));
    }
}
