//! TensorBoard logging behind burn-train's `MetricLogger` trait (event files under
//! `runs/<name>/`). The event writer is `tensorboard-rs` 0.5.9, unmaintained since 2022 and on
//! protobuf 2; everything it touches is in this module, so it can be replaced by another writer
//! without changing the training code.
//!
//! Tags: every numeric metric of a batch is logged as `<split>/<metric>` at that split's
//! iteration count; at the end of an epoch the epoch mean goes to `<split>/epoch/<metric>` and
//! the wall-clock duration of the split to `<split>/epoch/time_s`, both at step = epoch.

pub mod events;

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::time::{Instant, SystemTime, UNIX_EPOCH};

use burn::train::logger::{InMemoryMetricLogger, MetricLogger};
use burn::train::metric::store::{EpochSummary, MetricsUpdate, Split};
use burn::train::metric::{MetricDefinition, MetricId, NumericEntry};
use tensorboard_rs::summary_writer::SummaryWriter;

use crate::epoch_table::EpochTable;
use crate::error::{Result, TrainError};

pub use events::{EventFile, ScalarEvent, event_files, read_event_file};

/// A `MetricLogger` that writes TensorBoard event files. It also keeps the values in memory so
/// that burn-train's checkpointing and early-stopping strategies can read them back.
pub struct TensorBoardLogger {
    dir: PathBuf,
    writer: SummaryWriter,
    memory: InMemoryMetricLogger,
    names: HashMap<MetricId, String>,
    /// Iterations logged per split (the x axis of the batch curves).
    steps: HashMap<String, usize>,
    /// Last running (epoch-mean) value of each metric, per split.
    running: HashMap<(String, String), f64>,
    split_started: HashMap<String, Instant>,
    /// `metrics.csv`: every `<split>/epoch/<metric>` scalar, rewritten after each epoch.
    table: Option<EpochTable>,
}

impl TensorBoardLogger {
    /// Creates the folder and a new event file in it. Several loggers (a resumed run, another
    /// fold) may share a folder: TensorBoard merges the files of one folder into one run.
    pub fn new(dir: impl AsRef<Path>) -> Result<Self> {
        let dir = dir.as_ref().to_path_buf();
        std::fs::create_dir_all(&dir).map_err(|e| TrainError::io(&dir, e))?;
        // tensorboard-rs names its file after the second and the process id, and truncates an
        // existing file of that name: wait for the next second rather than lose a file.
        let pid = std::process::id();
        while same_second_file_exists(&dir, pid) {
            std::thread::sleep(std::time::Duration::from_millis(50));
        }
        let writer = SummaryWriter::new(&dir);
        Ok(TensorBoardLogger {
            dir,
            writer,
            memory: InMemoryMetricLogger::new(),
            names: HashMap::new(),
            steps: HashMap::new(),
            running: HashMap::new(),
            split_started: HashMap::new(),
            table: None,
        })
    }

    /// For a resumed run: burn-train numbers the epochs after the checkpoint itself, but the
    /// steps of the batch curves are counted here and would restart at 0.
    pub fn resume_at(mut self, train_steps: usize, valid_steps: usize) -> Self {
        self.steps.insert(Split::Train.to_string(), train_steps);
        self.steps.insert(Split::Valid.to_string(), valid_steps);
        self
    }

    /// Also records every epoch scalar into `table` (the run's `metrics.csv`), written after
    /// each epoch summary and on [`flush`](Self::flush). A failed write leaves the file short;
    /// the training loop checks the rows after the run.
    pub fn with_table(mut self, table: EpochTable) -> Self {
        self.table = Some(table);
        self
    }

    pub fn dir(&self) -> &Path {
        &self.dir
    }

    /// Logs one scalar that is not a burn-train metric (e.g. a per-fold result).
    pub fn scalar(&mut self, tag: &str, value: f64, step: usize) {
        self.writer.add_scalar(tag, value as f32, step);
        if tag.contains("/epoch/")
            && let Some(t) = &mut self.table
        {
            t.record(step, tag, value);
        }
    }

    pub fn flush(&mut self) {
        self.writer.flush();
        if let Some(t) = &self.table {
            // A MetricLogger cannot report errors; the loop checks the file's rows afterwards.
            let _ = t.write();
        }
    }
}

fn same_second_file_exists(dir: &Path, pid: u32) -> bool {
    let secs = SystemTime::now().duration_since(UNIX_EPOCH).map(|d| d.as_secs()).unwrap_or(0);
    let prefix = format!("events.out.tfevents.{secs:010}.");
    let suffix = format!(".{pid}.0");
    std::fs::read_dir(dir).into_iter().flatten().flatten().any(|e| {
        let name = e.file_name();
        let name = name.to_string_lossy();
        name.starts_with(&prefix) && name.ends_with(&suffix)
    })
}

fn split_name(split: &Split) -> String {
    match split {
        Split::Test(Some(tag)) => format!("test-{tag}"),
        other => other.to_string(),
    }
}

/// TensorBoard tags cannot hold spaces usefully; burn's metric names do ("Learning Rate").
fn tag_name(name: &str) -> String {
    name.trim().replace(' ', "_").to_lowercase()
}

impl MetricLogger for TensorBoardLogger {
    fn log(&mut self, update: MetricsUpdate, epoch: usize, split: &Split) {
        let split_key = split_name(split);
        self.split_started.entry(split_key.clone()).or_insert_with(Instant::now);
        let step = *self.steps.get(&split_key).unwrap_or(&0);
        let mut wrote = false;
        for numeric in &update.entries_numeric {
            let Some(name) = self.names.get(&numeric.entry.metric_id).cloned() else { continue };
            if let Some(entry) = &numeric.numeric_entry {
                let value = match entry {
                    NumericEntry::Final(v) => {
                        self.running.insert((split_key.clone(), name.clone()), *v);
                        continue;
                    }
                    other => other.current(),
                };
                if value.is_finite() {
                    self.writer.add_scalar(&format!("{split_key}/{name}"), value as f32, step);
                    wrote = true;
                }
            }
            if let Some(running) = &numeric.running_entry {
                self.running.insert((split_key.clone(), name), running.current());
            }
        }
        if wrote {
            self.steps.insert(split_key, step + 1);
        }
        self.memory.log(update, epoch, split);
    }

    fn read_numeric(&mut self, name: &str, epoch: usize, split: &Split) -> Result<Vec<NumericEntry>, String> {
        self.memory.read_numeric(name, epoch, split)
    }

    fn log_metric_definition(&mut self, definition: MetricDefinition) {
        self.names.insert(definition.metric_id.clone(), tag_name(&definition.name));
        self.memory.log_metric_definition(definition);
    }

    fn log_epoch_summary(&mut self, summary: EpochSummary) {
        let split_key = split_name(&summary.split);
        let epoch = summary.epoch_number;
        let mut values: Vec<_> = self
            .running
            .iter()
            .filter(|((s, _), _)| *s == split_key)
            .map(|((_, n), v)| (n.clone(), *v))
            .collect();
        values.sort_by(|a, b| a.0.cmp(&b.0));
        for (name, value) in values {
            if value.is_finite() {
                self.scalar(&format!("{split_key}/epoch/{name}"), value, epoch);
            }
        }
        if let Some(start) = self.split_started.remove(&split_key) {
            self.scalar(&format!("{split_key}/epoch/time_s"), start.elapsed().as_secs_f64(), epoch);
        }
        self.running.retain(|(s, _), _| *s != split_key);
        self.flush();
        self.memory.log_epoch_summary(summary);
    }
}
