//! `matmap detect`: OBJ + MCN from checkpoints over a sequence, written as `detections.jsonl`
//! (docs/formats.md) for `matmap map --detections` or any other tool.

use std::path::PathBuf;

use anyhow::Context;
use clap::Args;
use matmap_data::detections::write_detections;
use matmap_data::progress::ProgressSink;
use matmap_model::BackendKind;
use matmap_perception::run_detection;
use matmap_pipeline::map_job::open_checkpoints;

use super::progress::Terminal;
use super::sequence::{self, SequenceArgs};

#[derive(Args, Debug)]
pub struct DetectArgs {
    #[command(flatten)]
    pub sequence: SequenceArgs,
    #[command(flatten)]
    pub checkpoints: CheckpointArgs,
    /// Output `detections.jsonl` (one line per detected frame), written atomically.
    #[arg(long)]
    pub out: PathBuf,
    /// Detect on every n-th frame only (the first frame included); other frames get no line.
    #[arg(long, default_value_t = 1)]
    pub every: usize,
    /// Print the run summary as JSON.
    #[arg(long)]
    pub json: bool,
}

/// The two checkpoint folders, as `matmap detect` takes them.
#[derive(Args, Debug, Clone)]
pub struct CheckpointArgs {
    /// Detector checkpoint folder (YOLO model.json + model.bpk).
    #[arg(long)]
    pub detector: PathBuf,
    /// Material classifier checkpoint folder (from `matmap train`).
    #[arg(long)]
    pub classifier: PathBuf,
    /// Detector confidence threshold, overriding the checkpoint's nms.conf_threshold.
    #[arg(long)]
    pub conf: Option<f32>,
}

pub fn run(a: DetectArgs, backend: BackendKind) -> anyhow::Result<()> {
    let mut opened = sequence::open(&a.sequence)?;
    let c = &a.checkpoints;
    let mut provider = open_checkpoints(&c.detector, &c.classifier, c.conf, opened.source.camera(), backend)?;
    let progress = Terminal::new();
    let run = run_detection(opened.source.as_mut(), &mut provider, a.every, |i, n| {
        progress.update("detect", i, n, "")
    })?;
    progress.finish("detect");
    write_detections(&a.out, &run.frames).with_context(|| format!("writing {}", a.out.display()))?;
    let boxes: usize = run.frames.iter().map(|f| f.detections.len()).sum();
    let summary = serde_json::json!({
        "frames": run.frames_read,
        "detected_frames": run.frames.len(),
        "detections": boxes,
        "obj_ms": run.profile.obj,
        "mcn_ms": run.profile.mcn,
        "out": a.out,
    });
    if a.json {
        super::print_json(&summary)
    } else {
        eprintln!(
            "detected {} of {} frames: {boxes} boxes; OBJ {:.1} ms + MCN {:.1} ms per frame (mean) -> {}",
            run.frames.len(),
            run.frames_read,
            run.profile.obj.mean,
            run.profile.mcn.mean,
            a.out.display()
        );
        Ok(())
    }
}
