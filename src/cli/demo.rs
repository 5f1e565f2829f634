//! `matmap demo`: the main job end to end on the synthetic world (issue 8) — world, detector,
//! classifier, cross-validation, ONNX, maps of a held-out sequence, their evaluation, and a
//! one-page `summary.md`. Wiring only: every stage calls the library crates.
//!
//! Each stage ends by writing `<out>/stages/<stage>.json` atomically (its figures and wall time).
//! A rerun skips stages whose record exists, so an interrupted demo goes on where it stopped;
//! a stage without a record is redone from scratch (trainings resume from their last complete
//! epoch). `--force` removes the folder's stage outputs first.

mod config;
mod stages;
mod summary;

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{Context, bail};
use clap::Args;
use matmap_model::BackendKind;
use serde_json::Value;

use config::DemoConfig;

#[derive(Args, Debug)]
pub struct DemoArgs {
    /// Output folder: world/, detector/, classifier/, cv/, export/, maps/, map/, summary.md.
    #[arg(long, default_value = "demo")]
    pub out: PathBuf,
    /// Demo config (TOML).
    #[arg(long, default_value = "configs/demo/default.toml")]
    pub config: PathBuf,
    /// Reuse the completed stages of an earlier run in --out (the default behaviour, stated).
    #[arg(long, conflicts_with = "force")]
    pub resume: bool,
    /// Redo every stage, removing the earlier outputs in --out.
    #[arg(long)]
    pub force: bool,
}

/// The stages in order; their names are the record files' and the folders'.
pub const STAGES: [&str; 7] = ["world", "detector", "classifier", "cv", "export", "maps", "summary"];

/// Runs one stage unless its record exists; returns the record.
pub struct Runner {
    pub out: PathBuf,
    pub backend: BackendKind,
    started: Instant,
}

impl Runner {
    fn record_path(&self, stage: &str) -> PathBuf {
        self.out.join("stages").join(format!("{stage}.json"))
    }

    pub fn stage(
        &self,
        index: usize,
        stage: &str,
        what: &str,
        work: impl FnOnce(&Path) -> anyhow::Result<Value>,
    ) -> anyhow::Result<Value> {
        let record = self.record_path(stage);
        let n = STAGES.len();
        if record.is_file() {
            let text =
                std::fs::read_to_string(&record).with_context(|| format!("reading {}", record.display()))?;
            let v: Value = serde_json::from_str(&text).with_context(|| {
                format!("{}: not a stage record (remove it to redo the stage)", record.display())
            })?;
            eprintln!("[{}/{n}] {what}: done earlier, reused ({})", index + 1, record.display());
            return Ok(v);
        }
        eprintln!("[{}/{n}] {what} ...", index + 1);
        let t0 = Instant::now();
        let dir = self.out.join(stage);
        let mut v = work(&dir).with_context(|| format!("demo stage `{stage}` ({what})"))?;
        let seconds = t0.elapsed().as_secs_f64();
        v["seconds"] = serde_json::json!(seconds);
        matmap_data::fsutil::write_atomic(&record, serde_json::to_string_pretty(&v)?.as_bytes())?;
        eprintln!(
            "[{}/{n}] {what}: {seconds:.1} s (demo so far {:.1} s)",
            index + 1,
            self.started.elapsed().as_secs_f64()
        );
        Ok(v)
    }
}

pub fn run(a: DemoArgs, backend: BackendKind) -> anyhow::Result<()> {
    let config = DemoConfig::load(&a.config)?;
    if a.force {
        for stage in STAGES {
            for p in [a.out.join(stage), a.out.join("stages").join(format!("{stage}.json"))] {
                let removed = if p.is_dir() { std::fs::remove_dir_all(&p) } else { std::fs::remove_file(&p) };
                if let Err(e) = removed
                    && e.kind() != std::io::ErrorKind::NotFound
                {
                    bail!("--force: removing {}: {e}", p.display());
                }
            }
        }
        for p in [a.out.join("map"), a.out.join("summary.md"), a.out.join("topdown.png")] {
            let _ = if p.is_dir() { std::fs::remove_dir_all(&p) } else { std::fs::remove_file(&p) };
        }
    }
    std::fs::create_dir_all(a.out.join("stages")).with_context(|| format!("creating {}", a.out.display()))?;
    let runner = Runner { out: a.out.clone(), backend, started: Instant::now() };
    eprintln!(
        "matmap demo: config {} ({}), backend {backend:?}, out {}",
        a.config.display(),
        config.name,
        a.out.display()
    );
    let mut records = Vec::new();
    for (i, stage) in STAGES.iter().enumerate() {
        let v = match *stage {
            "world" => {
                runner.stage(i, stage, "synthesise the training rooms and the held-out test room", |d| {
                    stages::world(&config, d)
                })?
            }
            "detector" => {
                runner.stage(i, stage, "train the detector", |d| stages::detector(&config, &runner, d))?
            }
            "classifier" => runner.stage(i, stage, "train the material classifier", |d| {
                stages::classifier(&config, &runner, d)
            })?,
            "cv" => runner
                .stage(i, stage, "cross-validate the classifier", |d| stages::cv(&config, &runner, d))?,
            "export" => runner.stage(i, stage, "export the classifier to ONNX and check it", |d| {
                stages::export(&config, &runner, d)
            })?,
            "maps" => runner.stage(i, stage, "map the held-out sequence and evaluate", |d| {
                stages::maps(&config, &runner, d)
            })?,
            _ => runner.stage(i, stage, "write summary.md", |_| {
                summary::write(
                    &config,
                    &a.config,
                    &runner.out,
                    &records,
                    runner.started.elapsed().as_secs_f64(),
                    &format!("{backend:?}"),
                )
            })?,
        };
        records.push(v);
    }
    println!("{}", runner.out.join("summary.md").display());
    Ok(())
}
