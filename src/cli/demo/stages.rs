//! The demo's stages, each a call into the library crates; each returns the figures its record
//! keeps for `summary.md`.

use std::path::Path;

use anyhow::Context;
use matmap_data::RgbdSource;
use matmap_data::detections::read_detections;
use matmap_data::synth::{SynthConfig, SynthOptions, synthesize};
use matmap_data::trajectory::read_trajectory;
use matmap_data::tum::{TumOptions, TumSequence};
use matmap_mapping::eval::map_folder::{MapEvalOptions, evaluate_map_folder};
use matmap_mapping::eval::{AteOptions, DeltaUnit, RpeOptions, ate, rpe};
use matmap_mapping::semantic::MappingConfig;
use matmap_mapping::semantic::detect::{
    CheckpointDetections, ClassifiedBoxes, DetectorOptions, MaterialClassifier,
};
use matmap_mapping::semantic::pipeline::{
    DetectionProvider, FileDetections, GroundTruthPoses, PoseProvider, RunOptions, SlamPoses, run_mapping,
    write_map_folder,
};
use matmap_mapping::semantic::ply::read_ply;
use matmap_mapping::semantic::topdown::{TopDownOptions, write_topdown_png};
use matmap_mapping::slam::{Slam, SlamConfig};
use matmap_train::detector::{DetectorTrainConfig, DetectorTrainOptions, train_detector};
use matmap_train::export::{check_with_onnxruntime_library, export_checkpoint, find_onnxruntime};
use matmap_train::train::EPOCH_CHECKPOINTS;
use matmap_train::{TrainConfig, TrainOptions};
use serde_json::{Value, json};

use super::super::progress::Progress;
use super::Runner;
use super::config::{DemoConfig, DetectionSource, PoseSource};

/// Where the stages find each other's outputs, relative to the demo folder.
pub const TRAIN_WORLD: &str = "world/train";
pub const TEST_SEQUENCE: &str = "world/test/sequence";
pub const DETECTOR: &str = "detector/model";
pub const CLASSIFIER: &str = "classifier/model";

fn fresh(dir: &Path) -> anyhow::Result<()> {
    if dir.exists() {
        std::fs::remove_dir_all(dir).with_context(|| format!("removing the unfinished {}", dir.display()))?;
    }
    std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))
}

/// Stage 1: training rooms (Washington crops, MINC patches, YOLO set) with one seed, the test
/// room's sequence with another.
pub fn world(config: &DemoConfig, dir: &Path) -> anyhow::Result<Value> {
    fresh(dir)?;
    let cfg = SynthConfig::load(&config.synth)?;
    let mut figures = json!({ "synth_config": config.synth, "train_seed": config.train_seed, "test_seed": config.test_seed });
    for (part, seed, sequence) in [("train", config.train_seed, false), ("test", config.test_seed, true)] {
        let opts = SynthOptions {
            out: dir.join(part),
            seed,
            trajectory: None,
            sequence,
            crops: !sequence,
            yolo: !sequence,
            bag: None,
        };
        let bar = std::sync::Mutex::new(None::<(String, Progress)>);
        let progress = |stage: &str, done: usize, total: usize| {
            let Ok(mut g) = bar.lock() else { return };
            if g.as_ref().is_none_or(|(s, _)| s != stage) {
                if let Some((_, p)) = g.take() {
                    p.finish();
                }
                *g = Some((stage.to_string(), Progress::new(&format!("synth {stage}"), Some(total))));
            }
            if let Some((_, p)) = g.as_mut() {
                p.set(done, Some(total));
            }
        };
        let summary = synthesize(&cfg, &opts, &progress)?;
        if let Ok(mut g) = bar.lock()
            && let Some((_, p)) = g.take()
        {
            p.finish();
        }
        figures[part] = serde_json::to_value(&summary)?;
        figures[part]["sequence_wall_s"] = json!(summary.sequence_wall_s);
    }
    Ok(figures)
}

/// Stage 2: the tiny YOLO detector on the training rooms' YOLO set.
pub fn detector(config: &DemoConfig, runner: &Runner, dir: &Path) -> anyhow::Result<Value> {
    let mut cfg = DetectorTrainConfig::load(&config.detector.config)?;
    if let Some(e) = config.detector.epochs {
        cfg.file.epochs = e;
    }
    let resume = matmap_train::detector::train::last_complete_epoch(&dir.join(EPOCH_CHECKPOINTS)).is_some();
    if !resume {
        fresh(dir)?;
    }
    let opts = DetectorTrainOptions {
        data: Some(runner.out.join(TRAIN_WORLD).join("yolo")),
        out: dir.to_path_buf(),
        resume,
        label: cfg.file.name.clone(),
    };
    let s = train_detector(&cfg, &opts, &runner.backend.autodiff_device()?)?;
    Ok(serde_json::to_value(&s)?)
}

/// Loads a material training config with the demo's epoch override.
fn classifier_config(config: &DemoConfig) -> anyhow::Result<TrainConfig> {
    let mut cfg = TrainConfig::load(&config.classifier.config)?;
    if let Some(e) = config.classifier.epochs {
        cfg.file.epochs = e;
    }
    Ok(cfg)
}

/// Stage 3: the tiny CAFN on the training rooms' Washington-layout crops.
pub fn classifier(config: &DemoConfig, runner: &Runner, dir: &Path) -> anyhow::Result<Value> {
    let cfg = classifier_config(config)?;
    let resume = matmap_train::checkpointer::last_complete_epoch(&dir.join(EPOCH_CHECKPOINTS)).is_some();
    if !resume {
        fresh(dir)?;
    }
    let opts = TrainOptions {
        data: Some(runner.out.join(TRAIN_WORLD).join("washington")),
        out: dir.to_path_buf(),
        resume,
        split: None,
        label: cfg.file.name.clone(),
    };
    let s = matmap_train::train(&cfg, &opts, &runner.backend.autodiff_device()?)?;
    Ok(serde_json::to_value(&s)?)
}

/// Stage 4: k-fold cross-validation of the same config; report.md/csv + confusion.png.
pub fn cv(config: &DemoConfig, runner: &Runner, dir: &Path) -> anyhow::Result<Value> {
    let cfg = classifier_config(config)?;
    std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    let data = runner.out.join(TRAIN_WORLD).join("washington");
    // Finished folds of an interrupted run are kept; the others resume or restart.
    let folds = matmap_train::cv::cross_validate(
        &cfg,
        Some(&data),
        config.classifier.folds,
        None,
        dir,
        true,
        &runner.backend.autodiff_device()?,
    )?;
    let report = matmap_train::cv::merge(dir, "Material classification, demo cross-validation (synthetic)")?;
    let per_fold: Vec<Value> = folds
        .iter()
        .map(|r| json!({ "fold": r.fold, "accuracy": r.confusion.accuracy(), "macro_f1": r.confusion.macro_f1(), "samples": r.confusion.total() }))
        .collect();
    Ok(json!({ "method": cfg.model.arch, "folds": per_fold, "report_md": report.markdown() }))
}

/// Stage 5: ONNX export of the classifier, checked with ONNX Runtime when its library is found.
pub fn export(config: &DemoConfig, runner: &Runner, dir: &Path) -> anyhow::Result<Value> {
    fresh(dir)?;
    let device = runner.backend.device()?;
    let checkpoint = runner.out.join(CLASSIFIER);
    let onnx = dir.join("classifier.onnx");
    let e = export_checkpoint(&checkpoint, &onnx, config.export.batch, &device)?;
    let nodes: usize = e.graph.ops.values().sum();
    let mut v = json!({ "onnx": onnx, "bytes": e.bytes, "opset": e.graph.opset, "batch": e.batch, "nodes": nodes, "architecture": e.architecture });
    match find_onnxruntime(&config.export.ort_cache) {
        Some(lib) => {
            let c = check_with_onnxruntime_library(&lib, &checkpoint, &onnx, config.export.batch, &device)?;
            eprintln!(
                "  onnxruntime check: max abs diff {:.3e} (tolerance {:.0e}) OK",
                c.max_abs_diff, c.tolerance
            );
            v["check"] = serde_json::to_value(&c)?;
        }
        None => {
            let how = format!(
                "ONNX Runtime not found (ORT_DYLIB_PATH unset, nothing under {}): run scripts/setup.sh, \
                 then export the ORT_DYLIB_PATH it prints, or rerun the demo from the repository root",
                config.export.ort_cache.display()
            );
            eprintln!("  check skipped: {how}");
            v["check_skipped"] = json!(how);
        }
    }
    Ok(v)
}

/// Stage 6: every configured map of the held-out sequence, its trajectory and map scores, and
/// the top-down picture of the first.
pub fn maps(config: &DemoConfig, runner: &Runner, dir: &Path) -> anyhow::Result<Value> {
    fresh(dir)?;
    let sequence = runner.out.join(TEST_SEQUENCE);
    let mapping = MappingConfig::load(&config.mapping.config)?;
    let slam_cfg = SlamConfig::load(&config.mapping.slam)?;
    let mut runs = Vec::new();
    for m in &config.maps {
        eprintln!("  map `{}`: poses {:?}, detections {:?}", m.name, m.poses, m.detections);
        let out = dir.join(&m.name);
        let mut source = TumSequence::open(&sequence, &TumOptions::default())
            .with_context(|| format!("opening {}", sequence.display()))?;
        let camera = source.camera();
        let mut poses: Box<dyn PoseProvider> = match m.poses {
            PoseSource::Slam => Box::new(SlamPoses::new(Slam::new(&slam_cfg, camera))),
            PoseSource::GroundTruth => {
                let gt = read_trajectory(&sequence.join("groundtruth.txt"))?;
                Box::new(GroundTruthPoses::new(gt, 0.02))
            }
        };
        let mut detections: Box<dyn DetectionProvider> = match m.detections {
            DetectionSource::GroundTruth => Box::new(FileDetections::new(
                read_detections(&sequence.join("detections.jsonl"))?,
                mapping.keyframes.detection_time_tolerance,
            )),
            DetectionSource::GroundTruthBoxes => {
                let device = runner.backend.device()?;
                Box::new(ClassifiedBoxes::new(
                    Box::new(FileDetections::new(
                        read_detections(&sequence.join("detections.jsonl"))?,
                        mapping.keyframes.detection_time_tolerance,
                    )),
                    MaterialClassifier::open(&runner.out.join(CLASSIFIER), &device)?,
                    camera,
                    &device,
                ))
            }
            DetectionSource::Checkpoints => Box::new(CheckpointDetections::open(
                &runner.out.join(DETECTOR),
                &runner.out.join(CLASSIFIER),
                &DetectorOptions { conf_threshold: config.mapping.detector_conf },
                camera,
                &runner.backend.device()?,
            )?),
        };
        let mut progress = Progress::new(&format!("map {}", m.name), source.len_hint());
        let run = run_mapping(
            &mut source,
            poses.as_mut(),
            detections.as_mut(),
            mapping.clone(),
            RunOptions::default(),
            |i, n| progress.set(i, n),
        )?;
        progress.finish();
        std::fs::create_dir_all(&out).with_context(|| format!("creating {}", out.display()))?;
        write_map_folder(&out, &run).with_context(|| format!("writing {}", out.display()))?;
        let mut figures = json!({
            "name": m.name,
            "poses": format!("{:?}", m.poses),
            "detections": format!("{:?}", m.detections),
            "frames": run.frames,
            "frames_without_pose": run.frames_without_pose,
            "keyframes": run.map.keyframes.len(),
            "points": run.cloud.points.len(),
            "objects": run.cloud.objects.len(),
            "profile": run.profile,
        });
        // A map that cannot be scored (SLAM lost track, too few poses to align) is a result to
        // report, not a reason to stop the demo.
        match evaluate(config, &sequence, &out) {
            Ok((ate, rpe, map)) => {
                figures["ate"] = ate;
                figures["rpe"] = rpe;
                figures["map"] = map;
            }
            Err(e) => {
                eprintln!("  map `{}` not evaluated: {e:#}", m.name);
                figures["eval_error"] = json!(format!("{e:#}"));
            }
        }
        runs.push(figures);
    }
    // The first map is the demo's result: copied to <out>/map and drawn from above.
    let first = dir.join(&config.maps[0].name);
    let main = runner.out.join("map");
    if main.exists() {
        std::fs::remove_dir_all(&main).with_context(|| format!("removing {}", main.display()))?;
    }
    std::fs::create_dir_all(&main).with_context(|| format!("creating {}", main.display()))?;
    for f in ["map.ply", "objects.json", "trajectory.txt", "profile.json"] {
        std::fs::copy(first.join(f), main.join(f))
            .with_context(|| format!("copying {f} to {}", main.display()))?;
    }
    // Drawn in the ground truth's z-up room frame when the map could be aligned to it.
    let (transform, frame) = match evaluate_map_folder(&main, &sequence, &eval_options(config)) {
        Ok(e) => (e.transform, "ground truth (z up)"),
        Err(_) => (nalgebra::Isometry3::identity(), "the map's own (not aligned)"),
    };
    let cloud = read_ply(&main.join("map.ply"))?;
    let opts = TopDownOptions {
        size_px: config.topdown.size_px,
        max_height: config.topdown.max_height_m,
        ..TopDownOptions::default()
    };
    let topdown = write_topdown_png(&runner.out.join("topdown.png"), &cloud, &transform, &opts)?;
    Ok(json!({ "runs": runs, "topdown": topdown, "topdown_frame": frame }))
}

fn eval_options(config: &DemoConfig) -> MapEvalOptions {
    MapEvalOptions {
        voxel: config.eval.voxel,
        frame_stride: config.eval.frame_stride,
        align: config.eval.align,
        ..MapEvalOptions::default()
    }
}

/// Trajectory (ATE, RPE when the sequence is long enough) and map scores of one map folder.
fn evaluate(config: &DemoConfig, sequence: &Path, out: &Path) -> anyhow::Result<(Value, Value, Value)> {
    let gt_path = sequence.join("groundtruth.txt");
    let est_path = out.join("trajectory.txt");
    let gt = read_trajectory(&gt_path)?;
    let est = read_trajectory(&est_path)?;
    let a = ate(&gt, &est, &AteOptions::default()).map_err(|e| e.with_files(&gt_path, &est_path))?;
    let r = rpe(
        &gt,
        &est,
        &RpeOptions {
            fixed_delta: true,
            delta: config.eval.rpe_delta_s,
            delta_unit: DeltaUnit::Seconds,
            offset: 0.0,
            max_pairs: 10_000,
        },
    )
    .map_err(|e| e.with_files(&gt_path, &est_path))
    .map(|r| serde_json::to_value(&r))
    .ok()
    .transpose()?;
    let eval = evaluate_map_folder(out, sequence, &eval_options(config))?;
    Ok((serde_json::to_value(&a)?, serde_json::to_value(&r)?, serde_json::to_value(&eval)?))
}
