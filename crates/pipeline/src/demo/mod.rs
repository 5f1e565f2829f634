//! `matmap demo`: the main job end to end on the synthetic world — world, detector, classifier,
//! cross-validation, ONNX, maps of a held-out sequence, their evaluation, and a one-page
//! `summary.md`.
//!
//! Each stage ends by writing `<out>/stages/<stage>.json` atomically: its typed record
//! ([`records`]) and wall time. A rerun reuses stages whose record exists, so an interrupted
//! demo goes on where it stopped; a stage without a record is redone from scratch (trainings
//! resume from their last complete epoch). [`DemoOptions::force`] removes the stage outputs first.

pub mod config;
pub mod records;
mod stages;
mod summary;

use std::path::{Path, PathBuf};
use std::time::Instant;

use matmap_data::progress::Progress;
use matmap_model::BackendKind;
use serde::Serialize;
use serde::de::DeserializeOwned;

pub use config::DemoConfig;
use records::{DemoRecords, StageRecord, SummaryRecord};

use crate::error::{PipelineError, Result};

/// The stages in order; their names are the record files' and the folders'.
pub const STAGES: [&str; 7] = ["world", "detector", "classifier", "cv", "export", "maps", "summary"];

/// What one demo run is asked to do beyond its config.
#[derive(Debug, Clone)]
pub struct DemoOptions {
    /// Output folder: world/, detector/, classifier/, cv/, export/, maps/, map/, summary.md.
    pub out: PathBuf,
    /// The config's file, named in `summary.md`.
    pub config_path: PathBuf,
    /// Redo every stage, removing the earlier outputs in `out`.
    pub force: bool,
    pub backend: BackendKind,
    /// Stage lines, training epochs and bars go here.
    pub progress: Progress,
}

/// A running demo: where it writes, what it runs on, where it reports.
pub struct Demo {
    pub out: PathBuf,
    pub backend: BackendKind,
    pub progress: Progress,
    started: Instant,
}

impl Demo {
    fn record_path(&self, stage: &str) -> PathBuf {
        self.out.join("stages").join(format!("{stage}.json"))
    }

    /// Reports a stage the config leaves out; it writes no record.
    fn skip(&self, index: usize, what: &str, why: &str) {
        self.progress.note(&format!("[{}/{}] {what}: skipped ({why})", index + 1, STAGES.len()));
    }

    /// Runs one stage unless its record exists; returns the record.
    fn stage<T: Serialize + DeserializeOwned>(
        &self,
        index: usize,
        stage: &'static str,
        what: &'static str,
        work: impl FnOnce(&Path) -> Result<T>,
    ) -> Result<StageRecord<T>> {
        let record = self.record_path(stage);
        let n = STAGES.len();
        if record.is_file() {
            let text = std::fs::read_to_string(&record).map_err(|e| PipelineError::io(&record, e))?;
            let r: StageRecord<T> = serde_json::from_str(&text).map_err(|e| {
                PipelineError::invalid(
                    &record,
                    format!("not a stage record ({e}); remove it to redo the stage"),
                )
            })?;
            self.progress.note(&format!(
                "[{}/{n}] {what}: done earlier, reused ({})",
                index + 1,
                record.display()
            ));
            return Ok(r);
        }
        self.progress.note(&format!("[{}/{n}] {what} ...", index + 1));
        let t0 = Instant::now();
        let dir = self.out.join(stage);
        let figures = work(&dir).map_err(|e| PipelineError::Stage { stage, what, source: Box::new(e) })?;
        let seconds = t0.elapsed().as_secs_f64();
        let r = StageRecord { seconds, figures };
        let text =
            serde_json::to_string_pretty(&r).map_err(|e| PipelineError::invalid(&record, e.to_string()))?;
        matmap_data::fsutil::write_atomic(&record, text.as_bytes())?;
        self.progress.note(&format!(
            "[{}/{n}] {what}: {seconds:.1} s (demo so far {:.1} s)",
            index + 1,
            self.started.elapsed().as_secs_f64()
        ));
        Ok(r)
    }
}

fn remove(p: &Path) -> std::io::Result<()> {
    if p.is_dir() { std::fs::remove_dir_all(p) } else { std::fs::remove_file(p) }
}

/// Runs (or resumes) the demo; returns the path of `summary.md`.
pub fn run_demo(config: &DemoConfig, options: &DemoOptions) -> Result<PathBuf> {
    let out = &options.out;
    if options.force {
        for stage in STAGES {
            for p in [out.join(stage), out.join("stages").join(format!("{stage}.json"))] {
                if let Err(e) = remove(&p)
                    && e.kind() != std::io::ErrorKind::NotFound
                {
                    return Err(PipelineError::io(&p, e));
                }
            }
        }
        for p in [out.join("map"), out.join("summary.md"), out.join("topdown.png")] {
            let _ = remove(&p);
        }
    }
    let stages_dir = out.join("stages");
    std::fs::create_dir_all(&stages_dir).map_err(|e| PipelineError::io(&stages_dir, e))?;
    let demo = Demo {
        out: out.clone(),
        backend: options.backend,
        progress: options.progress.clone(),
        started: Instant::now(),
    };
    demo.progress.note(&format!(
        "matmap demo: config {} ({}), backend {:?}, out {}",
        options.config_path.display(),
        config.name,
        options.backend,
        out.display()
    ));
    let mut r = DemoRecords::default();
    let mut seconds = Vec::new();
    let world = demo.stage(0, "world", "synthesise the training rooms and the held-out test room", |d| {
        stages::world(config, &demo, d)
    })?;
    seconds.push(("world", world.seconds));
    r.world = world.figures;
    let det = demo.stage(1, "detector", "train the detector", |d| stages::detector(config, &demo, d))?;
    seconds.push(("detector", det.seconds));
    r.detector = det.figures;
    let cls = demo
        .stage(2, "classifier", "train the material classifier", |d| stages::classifier(config, &demo, d))?;
    seconds.push(("classifier", cls.seconds));
    r.classifier = cls.figures;
    if config.classifier.folds == 0 {
        demo.skip(3, "cross-validate the classifier", "classifier.folds = 0");
    } else {
        let cv = demo.stage(3, "cv", "cross-validate the classifier", |d| stages::cv(config, &demo, d))?;
        seconds.push(("cv", cv.seconds));
        r.cv = Some(cv.figures);
    }
    let export = demo.stage(4, "export", "export the classifier to ONNX and check it", |d| {
        stages::export(config, &demo, d)
    })?;
    seconds.push(("export", export.seconds));
    r.export = export.figures;
    let maps =
        demo.stage(5, "maps", "map the held-out sequence and evaluate", |d| stages::maps(config, &demo, d))?;
    seconds.push(("maps", maps.seconds));
    r.maps = maps.figures;
    r.seconds = seconds;
    let summary = demo.stage(6, "summary", "write summary.md", |_| {
        let path = out.join("summary.md");
        let text = summary::render(config, options, &r, demo.started.elapsed().as_secs_f64());
        matmap_data::fsutil::write_atomic(&path, text.as_bytes())?;
        Ok(SummaryRecord { summary: path })
    })?;
    Ok(summary.figures.summary)
}
