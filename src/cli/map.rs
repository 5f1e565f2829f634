//! `matmap map`: the semantic material map of a sequence (paper Algorithm 1; SPEC §5 map folder).

use std::path::PathBuf;

use anyhow::{Context, bail};
use clap::{ArgGroup, Args, ValueEnum};
use matmap_data::detections::read_detections;
use matmap_mapping::semantic::MappingConfig;
use matmap_mapping::semantic::detect::{ClassifiedBoxes, MaterialClassifier};
use matmap_mapping::semantic::pipeline::{
    DetectionProvider, FileDetections, GroundTruthPoses, PoseProvider, RunOptions, SlamPoses, run_mapping,
    write_map_folder,
};
use matmap_mapping::semantic::state::MapState;
use matmap_mapping::slam::{Slam, SlamConfig};
use matmap_model::BackendKind;

use super::progress::Progress;
use super::sequence::{self, SequenceArgs};

#[derive(Args, Debug)]
#[command(group(ArgGroup::new("detection_input").required(true).args(["detections", "detector"])))]
pub struct MapArgs {
    #[command(flatten)]
    pub sequence: SequenceArgs,
    /// Detections per frame (`detections.jsonl`, SPEC §5), from `matmap detect`, the synthetic
    /// world's ground truth or any external detector.
    #[arg(long)]
    pub detections: Option<PathBuf>,
    /// Detector checkpoint folder: detect on every keyframe (with --classifier) instead of
    /// reading --detections.
    #[arg(long, requires = "classifier")]
    pub detector: Option<PathBuf>,
    /// Material classifier checkpoint folder: with --detector the paper's pipeline; with
    /// --detections it re-classifies the file's boxes (materials from the classifier, boxes from
    /// the file).
    #[arg(long)]
    pub classifier: Option<PathBuf>,
    /// Detector confidence threshold, overriding the checkpoint's (with --detector).
    #[arg(long, requires = "detector")]
    pub conf: Option<f32>,
    /// Output folder: map.ply, objects.json, trajectory.txt, profile.json.
    #[arg(long)]
    pub out: PathBuf,
    /// Where camera poses come from.
    #[arg(long, value_enum, default_value = "slam")]
    pub poses: PoseSourceArg,
    /// SLAM settings for `--poses slam` (default: configs/slam.toml).
    #[arg(long)]
    pub slam_config: Option<PathBuf>,
    /// Mapping configuration (default: the shipped configs/mapping/default.toml).
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Continue an interrupted run from `<out>/map.state` (written every few keyframes).
    #[arg(long)]
    pub resume: bool,
    /// Write `map.state` after every n-th keyframe.
    #[arg(long, default_value_t = 5)]
    pub checkpoint_every: usize,
    /// Print the run summary as JSON.
    #[arg(long)]
    pub json: bool,
}

#[derive(Debug, Clone, Copy, ValueEnum)]
pub enum PoseSourceArg {
    /// matmap's RGB-D SLAM (keyframes and bundle-adjusted poses).
    Slam,
    /// The sequence's groundtruth.txt or --groundtruth FILE (nearest pose within 0.02 s).
    Groundtruth,
}

pub fn run(a: MapArgs, backend: BackendKind) -> anyhow::Result<()> {
    let config = match &a.config {
        Some(p) => MappingConfig::load(p)?,
        None => MappingConfig::default(),
    };
    let mut opened = sequence::open(&a.sequence)?;
    let mut poses: Box<dyn PoseProvider> = match a.poses {
        PoseSourceArg::Slam => {
            if a.resume {
                bail!("--resume needs --poses groundtruth: the SLAM state is not saved in map.state");
            }
            let cfg = match &a.slam_config {
                Some(p) => SlamConfig::load(p)?,
                None => SlamConfig::default(),
            };
            Box::new(SlamPoses::new(Slam::new(&cfg, opened.source.camera())))
        }
        PoseSourceArg::Groundtruth => match opened.groundtruth.take() {
            Some(gt) if !gt.is_empty() => Box::new(GroundTruthPoses::new(gt, 0.02)),
            _ => bail!(
                "{}: no groundtruth.txt poses (needed for --poses groundtruth)",
                a.sequence.sequence.display()
            ),
        },
    };
    let mut detector: Box<dyn DetectionProvider> = match (&a.detections, &a.detector, &a.classifier) {
        (Some(file), None, None) => {
            Box::new(FileDetections::new(read_detections(file)?, config.keyframes.detection_time_tolerance))
        }
        (Some(file), None, Some(cls)) => {
            let boxes = Box::new(FileDetections::new(
                read_detections(file)?,
                config.keyframes.detection_time_tolerance,
            ));
            let device = backend.device()?;
            let classifier = MaterialClassifier::open(cls, &device)?;
            Box::new(ClassifiedBoxes::new(boxes, classifier, opened.source.camera(), &device))
        }
        (None, Some(det), Some(cls)) => {
            Box::new(super::detect::open_checkpoints(det, cls, a.conf, opened.source.camera(), backend)?)
        }
        _ => bail!(
            "give --detections FILE (optionally with --classifier DIR) or both --detector DIR and --classifier DIR"
        ),
    };
    let state_path = a.out.join("map.state");
    let resume = if a.resume {
        if !state_path.is_file() {
            bail!("{}: nothing to resume (no map.state; run without --resume first)", a.out.display());
        }
        Some(MapState::load(&state_path)?)
    } else {
        None
    };
    // The folder is only created once the inputs have been read without error.
    std::fs::create_dir_all(&a.out).with_context(|| format!("creating {}", a.out.display()))?;
    let options = RunOptions { resume, checkpoint: Some((state_path, a.checkpoint_every)) };
    let mut progress = Progress::new("map", opened.source.len_hint());
    let run =
        run_mapping(opened.source.as_mut(), poses.as_mut(), detector.as_mut(), config, options, |i, n| {
            progress.set(i, n)
        })?;
    progress.finish();
    write_map_folder(&a.out, &run).with_context(|| format!("writing {}", a.out.display()))?;
    let summary = serde_json::json!({
        "frames": run.frames,
        "frames_without_pose": run.frames_without_pose,
        "frames_resumed": run.frames_resumed,
        "keyframes": run.map.keyframes.len(),
        "points": run.cloud.points.len(),
        "objects": run.cloud.objects.len(),
        "profile": run.profile,
        "out": a.out,
    });
    if a.json {
        super::print_json(&summary)
    } else {
        eprintln!(
            "mapped {} frames ({} keyframes, {} without pose): {} points, {} objects; per keyframe (mean) cloud {:.1} ms, VOXM {:.1} ms, propagation {:.1} ms -> {}",
            run.frames,
            run.map.keyframes.len(),
            run.frames_without_pose,
            run.cloud.points.len(),
            run.cloud.objects.len(),
            run.profile.cloud.mean,
            run.profile.voxm.mean,
            run.profile.propagation.mean,
            a.out.display()
        );
        Ok(())
    }
}
