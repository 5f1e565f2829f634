//! `matmap map`: the semantic material map of a sequence (paper Algorithm 1; map folder: docs/formats.md).

use std::path::PathBuf;

use anyhow::bail;
use clap::{ArgGroup, Args, ValueEnum};
use matmap_data::config_file::Overrides;
use matmap_data::progress::ProgressSink;
use matmap_mapping::MappingConfig;
use matmap_mapping::pipeline::RunOptions;
use matmap_mapping::state::MapState;
use matmap_mapping::topdown::{TopDownOptions, write_topdown_png};
use matmap_mapping::up::{up_from_cameras, z_up_from};
use matmap_model::BackendKind;
use matmap_pipeline::{DetectionInput, MapJob, PoseInput};
use matmap_slam::SlamConfig;

use super::progress::Terminal;
use super::sequence::{self, SequenceArgs};

#[derive(Args, Debug)]
#[command(group(ArgGroup::new("detection_input").required(true).args(["detections", "detector"])))]
pub struct MapArgs {
    #[command(flatten)]
    pub sequence: SequenceArgs,
    /// Detections per frame (`detections.jsonl`), from `matmap detect`, the synthetic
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
    /// Override a mapping config value, `section.key=value` (TOML value; repeatable), after
    /// --config and its `extends` chain.
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
    /// Also draw the labelled map from above into this PNG: material colours, object outlines
    /// and names, the camera path, a legend and a scale bar ("up" found from the camera poses).
    #[arg(long, value_name = "FILE.png")]
    pub topdown: Option<PathBuf>,
    /// Also record the run for the rerun viewer (rerun 0.36.3): per keyframe the RGB and depth
    /// images, the boxes with class and material, the camera pose and frustum, the labelled
    /// cloud and the objects' 3D boxes (docs/rerun.md). Needs a build with `--features rerun`.
    #[arg(long, value_name = "FILE.rrd", group = "rerun_sink")]
    pub rerun: Option<PathBuf>,
    /// Stream the same to a running rerun viewer or server (gRPC URL, e.g.
    /// rerun+http://127.0.0.1:9876/proxy). Needs `--features rerun`.
    #[arg(long, value_name = "URL", group = "rerun_sink")]
    pub rerun_connect: Option<String>,
    /// Start the rerun viewer (`rerun` on PATH) and stream to it. Needs `--features rerun`.
    #[arg(long, group = "rerun_sink")]
    pub rerun_spawn: bool,
    /// With a rerun output: log the labelled cloud every n-th keyframe (and after the last);
    /// larger n gives a smaller recording of a long run.
    #[arg(long, default_value_t = 1)]
    pub rerun_every: usize,
    /// Print the run summary as JSON.
    #[arg(long)]
    pub json: bool,
}

/// The `--rerun` recorder, when this build has it.
#[cfg(feature = "rerun")]
fn rerun_observer(
    a: &MapArgs,
) -> anyhow::Result<Option<Box<dyn matmap_mapping::pipeline::KeyframeObserver>>> {
    use matmap_pipeline::rerun_log::RerunLog;
    let log = match (&a.rerun, &a.rerun_connect, a.rerun_spawn) {
        (Some(p), _, _) => RerunLog::save(p, a.rerun_every),
        (_, Some(url), _) => RerunLog::connect(url, a.rerun_every),
        (_, _, true) => RerunLog::spawn(a.rerun_every),
        _ => return Ok(None),
    };
    Ok(Some(Box::new(log.map_err(anyhow::Error::msg)?)))
}

#[cfg(not(feature = "rerun"))]
fn rerun_observer(
    a: &MapArgs,
) -> anyhow::Result<Option<Box<dyn matmap_mapping::pipeline::KeyframeObserver>>> {
    if a.rerun.is_some() || a.rerun_connect.is_some() || a.rerun_spawn {
        bail!(
            "--rerun, --rerun-connect and --rerun-spawn need a matmap built with rerun output: \
             `cargo build --release --features rerun` (about 4 more minutes of cold build)"
        );
    }
    Ok(None)
}

#[derive(Debug, Clone, Copy, ValueEnum)]
pub enum PoseSourceArg {
    /// matmap's RGB-D SLAM (keyframes and bundle-adjusted poses).
    Slam,
    /// The sequence's groundtruth.txt, --groundtruth FILE, or a bag's --groundtruth-topic /
    /// --groundtruth-tf (nearest pose within 0.02 s).
    Groundtruth,
}

pub fn run(a: MapArgs, backend: BackendKind) -> anyhow::Result<()> {
    let overrides = Overrides::parse(&a.set)?;
    let mapping = match &a.config {
        Some(p) => MappingConfig::load_with(p, &overrides)?,
        None => MappingConfig::default_with(&overrides)?,
    };
    let mut opened = sequence::open(&a.sequence)?;
    let poses = match a.poses {
        PoseSourceArg::Slam => {
            if a.resume {
                bail!("--resume needs --poses groundtruth: the SLAM state is not saved in map.state");
            }
            PoseInput::Slam(Box::new(match &a.slam_config {
                Some(p) => SlamConfig::load(p)?,
                None => SlamConfig::default(),
            }))
        }
        PoseSourceArg::Groundtruth => match opened.groundtruth.take() {
            Some(gt) if !gt.is_empty() => PoseInput::GroundTruth(gt),
            _ => bail!(
                "{}: no ground-truth poses (needed for --poses groundtruth): give --groundtruth FILE, \
                 or for a bag --groundtruth-topic TOPIC or --groundtruth-tf PARENT:CHILD",
                a.sequence.sequence.display()
            ),
        },
    };
    let detections = match (&a.detections, &a.detector, &a.classifier) {
        (Some(file), None, None) => DetectionInput::File(file.clone()),
        (Some(file), None, Some(cls)) => {
            DetectionInput::FileClassified { file: file.clone(), classifier: cls.clone() }
        }
        (None, Some(det), Some(cls)) => {
            DetectionInput::Checkpoints { detector: det.clone(), classifier: cls.clone(), conf: a.conf }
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
    let observer = rerun_observer(&a)?;
    let job = MapJob { mapping, poses, detections, backend };
    let options = RunOptions {
        resume,
        checkpoint: Some((state_path, a.checkpoint_every)),
        observer,
        ..Default::default()
    };
    let progress = Terminal::new();
    let run =
        job.run_into(opened.source.as_mut(), options, &a.out, |i, n| progress.update("map", i, n, ""))?;
    progress.finish("map");
    if let Some(png) = &a.topdown {
        let keyframe_poses: Vec<_> = run.map.keyframes().iter().map(|k| k.world_from_camera).collect();
        let Some(up) = up_from_cameras(&keyframe_poses) else {
            bail!("{}: no keyframes, so no top-down map", png.display());
        };
        let to_z_up = z_up_from(&up);
        let opts = TopDownOptions {
            camera_path: run
                .trajectory
                .iter()
                .map(|p| p.world_from_camera.translation.vector.into())
                .collect(),
            ..TopDownOptions::default()
        };
        let info = write_topdown_png(png, &run.cloud, &to_z_up, &opts)?;
        eprintln!(
            "top-down map: {} points at {:.1} cm per pixel -> {}",
            info.points_drawn,
            info.metres_per_pixel * 100.0,
            png.display()
        );
    }
    let summary = serde_json::json!({
        "frames": run.frames,
        "frames_without_pose": run.frames_without_pose,
        "frames_resumed": run.frames_resumed,
        "keyframes": run.map.keyframes().len(),
        "points": run.cloud.points.len(),
        "objects": run.cloud.objects.len(),
        "profile": run.profile,
        "out": a.out,
    });
    if run.cloud.objects.is_empty() {
        if a.json {
            super::print_json(&summary)?;
        }
        bail!(
            "{}: the map holds no object: no detection matched a keyframe ({} keyframes of {} frames; \
             check the detections' timestamps and boxes, or the detector's --conf); the unlabelled map \
             was written",
            a.out.display(),
            run.map.keyframes().len(),
            run.frames
        );
    }
    if a.json {
        super::print_json(&summary)
    } else {
        eprintln!(
            "mapped {} frames ({} keyframes, {} without pose): {} points, {} objects; per keyframe (mean) cloud {:.1} ms, VOXM {:.1} ms, propagation {:.1} ms -> {}",
            run.frames,
            run.map.keyframes().len(),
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
