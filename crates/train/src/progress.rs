//! Training progress: burn-train's renderer traits turned into [`ProgressSink`] reports (one task
//! per epoch split, a note with each split's figures), so the caller decides how they are shown.
//!
//! [`ProgressSink`]: matmap_data::progress::ProgressSink

use std::collections::BTreeMap;
use std::time::Instant;

use burn::train::LearnerSummary;
use burn::train::logger::{EvaluationProgressLogger, TrainingProgressLogger};
use burn::train::metric::MetricDefinition;
use burn::train::renderer::{
    EvaluationName, MetricState, MetricsRenderer, MetricsRendererEvaluation, MetricsRendererTraining,
};
use matmap_data::progress::Progress;

/// Reports training progress to a sink.
pub struct ProgressRenderer {
    label: String,
    sink: Progress,
    task: Option<String>,
    epoch: usize,
    epochs: usize,
    split: String,
    split_items: usize,
    split_start: Instant,
    names: BTreeMap<String, String>,
    /// Latest formatted value per metric for the current split.
    latest: BTreeMap<String, String>,
}

impl ProgressRenderer {
    /// `label` prefixes every line (e.g. the run or fold name).
    pub fn new(label: impl Into<String>, sink: Progress) -> Self {
        ProgressRenderer {
            label: label.into(),
            sink,
            task: None,
            epoch: 1,
            epochs: 0,
            split: String::new(),
            split_items: 0,
            split_start: Instant::now(),
            names: BTreeMap::new(),
            latest: BTreeMap::new(),
        }
    }

    fn record(&mut self, state: MetricState) {
        let (MetricState::Numeric(entry, _) | MetricState::Generic(entry)) = state;
        let id = format!("{:?}", entry.metric_id);
        let name = self.names.get(&id).cloned().unwrap_or(id);
        self.latest.insert(name, entry.serialized_entry.formatted);
    }
}

impl MetricsRendererTraining for ProgressRenderer {
    fn update_train(&mut self, state: MetricState) {
        self.record(state);
    }

    fn update_valid(&mut self, state: MetricState) {
        self.record(state);
    }

    fn on_train_end(&mut self, _summary: Option<LearnerSummary>) -> Result<(), Box<dyn core::error::Error>> {
        Ok(())
    }
}

impl TrainingProgressLogger for ProgressRenderer {
    fn start(
        &mut self,
        total_epochs: usize,
        starting_epoch: usize,
        _items: Option<usize>,
        _label: Option<&str>,
    ) {
        self.epochs = total_epochs;
        self.epoch = starting_epoch.max(1);
        self.sink.note(&format!("{}: training epochs {}..={}", self.label, self.epoch, total_epochs));
    }

    fn update_epoch(&mut self, epoch: usize) {
        self.epoch = epoch + 1;
    }

    fn start_split(&mut self, split: &str, total_items: usize) {
        self.split = split.to_string();
        self.split_items = total_items;
        self.split_start = Instant::now();
        self.latest.clear();
        self.task = Some(format!("{} epoch {}/{} {}", self.label, self.epoch, self.epochs, split));
    }

    fn update_split(&mut self, items_processed: usize) {
        if let Some(task) = &self.task {
            let loss = self.latest.get("Loss").map_or("", String::as_str);
            self.sink.update(task, items_processed, Some(self.split_items), loss);
        }
    }

    fn end_split(&mut self) {
        if let Some(task) = self.task.take() {
            self.sink.finish(&task);
        }
        let secs = self.split_start.elapsed().as_secs_f64();
        let metrics: Vec<String> = self.latest.iter().map(|(k, v)| format!("{k}: {v}")).collect();
        let metrics = if metrics.is_empty() { String::new() } else { format!("; {}", metrics.join(", ")) };
        self.sink.note(&format!(
            "{} epoch {}/{} {}: {} items in {:.1} s ({:.1} items/s){metrics}",
            self.label,
            self.epoch,
            self.epochs,
            self.split,
            self.split_items,
            secs,
            self.split_items as f64 / secs.max(1e-9),
        ));
    }

    fn end(&mut self) {
        if let Some(task) = self.task.take() {
            self.sink.finish(&task);
        }
    }

    fn log_event_training(&mut self, event: String) {
        // burn-train reports every iteration as an event; the bar and split lines cover those.
        if event != "Iteration" {
            self.sink.note(&format!("{}: {event}", self.label));
        }
    }
}

impl EvaluationProgressLogger for ProgressRenderer {
    fn start_global_progress(&mut self, _total_tests: usize) {}
    fn start_test(&mut self, name: &str, total_items: usize) {
        self.start_split(name, total_items);
    }
    fn update_test_progress(&mut self, items_processed: usize) {
        self.update_split(items_processed);
    }
    fn end_test(&mut self) {
        self.end_split();
    }
    fn end_global_progress(&mut self) {}
    fn log_event_evaluation(&mut self, event: String) {
        self.sink.note(&format!("{}: {event}", self.label));
    }
}

impl MetricsRendererEvaluation for ProgressRenderer {
    fn update_test(&mut self, _name: EvaluationName, state: MetricState) {
        self.record(state);
    }

    fn on_test_end(&mut self, _summary: Option<LearnerSummary>) -> Result<(), Box<dyn core::error::Error>> {
        Ok(())
    }
}

impl MetricsRenderer for ProgressRenderer {
    fn manual_close(&mut self) {}

    fn register_metric(&mut self, definition: MetricDefinition) {
        self.names.insert(format!("{:?}", definition.metric_id), definition.name.to_string());
    }
}
