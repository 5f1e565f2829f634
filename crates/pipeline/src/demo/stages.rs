//! The demo's stages, each a call into the library crates; each returns the typed record that
//! `summary.md` is written from.

use std::path::Path;

use matmap_data::trajectory::read_trajectory;
use matmap_data::tum::{TumOptions, TumSequence};
use matmap_eval::map_folder::{MapEvalOptions, MapEvaluation, evaluate_map_folder};
use matmap_eval::{AteOptions, DeltaUnit, RpeOptions, ate, rpe};
use matmap_mapping::MappingConfig;
use matmap_mapping::pipeline::RunOptions;
use matmap_mapping::ply::read_ply;
use matmap_mapping::topdown::{TopDownOptions, write_topdown_png};
use matmap_slam::SlamConfig;
use matmap_synth::config::TextureSplit;
use matmap_synth::{SynthConfig, SynthOptions, synthesize};
use matmap_train::detector::{DetectorTrainConfig, DetectorTrainOptions, train_detector};
use matmap_train::export::{check_with_onnxruntime_library, export_checkpoint, find_onnxruntime};
use matmap_train::train::EPOCH_CHECKPOINTS;
use matmap_train::train::write_json;
use matmap_train::{TrainConfig, TrainOptions};

use super::Demo;
use super::config::{DemoConfig, DetectionsFrom, MapRunConfig, PosesFrom};
use super::records::*;
use crate::error::{PipelineError, Result};
use crate::map_job::{DetectionInput, MapJob, PoseInput};
use crate::sequence::opening;

/// Where the stages find each other's outputs, relative to the demo folder.
pub const TRAIN_WORLD: &str = "world/train";
pub const TEST_SEQUENCE: &str = "world/test/sequence";
/// The held-out world's crop and YOLO sets: the test seed's layouts (and, with
/// `held_out_textures`, its unseen textures), for the classifier's and the detector's held-out
/// figures.
/// The classifier's confusion matrix on the held-out crops, in the classifier stage's folder.
pub const HELD_OUT_CONFUSION: &str = "held-out-confusion.png";
pub const TEST_CROPS: &str = "world/test/washington";
pub const TEST_YOLO: &str = "world/test/yolo";
pub const DETECTOR: &str = "detector/best";
pub const CLASSIFIER: &str = "classifier/best";

/// The files of a map folder that the demo copies to `<out>/map` (with its manifest, without which
/// the copy is not a complete map folder that `eval map` reads).
const MAP_FILES: [&str; 5] = ["map.ply", "objects.json", "trajectory.txt", "profile.json", "manifest.json"];

fn fresh(dir: &Path) -> Result<()> {
    if dir.exists() {
        std::fs::remove_dir_all(dir).map_err(|e| PipelineError::io(dir, e))?;
    }
    std::fs::create_dir_all(dir).map_err(|e| PipelineError::io(dir, e))
}

/// Stage 1: training rooms (Washington crops, MINC patches, YOLO set) with one seed, the test
/// room's sequence with another.
pub fn world(config: &DemoConfig, demo: &Demo, dir: &Path) -> Result<WorldRecord> {
    fresh(dir)?;
    let cfg = SynthConfig::load(&config.synth)?;
    let mut r = WorldRecord {
        synth_config: config.synth.clone(),
        train_seed: config.train_seed,
        test_seed: config.test_seed,
        ..WorldRecord::default()
    };
    for (part, seed, sequence) in [("train", config.train_seed, false), ("test", config.test_seed, true)] {
        let opts = SynthOptions {
            out: dir.join(part),
            seed,
            trajectory: None,
            sequence,
            crops: true,
            yolo: true,
            bag: None,
        };
        let mut cfg = cfg.clone();
        if config.held_out_textures {
            cfg.textures.split = if sequence { TextureSplit::HeldOut } else { TextureSplit::Train };
        }
        if sequence {
            // Held-out crop and YOLO sets: `held_out_rooms` (half as many rooms by default), every
            // YOLO view scored, and no domain randomisation (it is a training aid; the test world
            // is rendered as is).
            cfg.washington.rooms = config.held_out_rooms.unwrap_or(cfg.washington.rooms.div_ceil(2));
            cfg.yolo.val_fraction = 1.0;
            cfg.randomise = None;
        }
        let s = synthesize(&cfg, &opts, &*demo.progress)?;
        match (&s.crops, sequence) {
            (Some(c), false) => {
                (r.crop_views, r.crop_instances, r.crop_categories) = (c.views, c.instances, c.categories)
            }
            (Some(c), true) => r.test_crop_views = c.views,
            (None, _) => {}
        }
        match (&s.yolo, sequence) {
            (Some(y), false) => {
                (r.yolo_train_images, r.yolo_val_images, r.yolo_boxes) =
                    (y.train_images, y.val_images, y.boxes)
            }
            (Some(y), true) => r.test_yolo_images = y.val_images,
            (None, _) => {}
        }
        if let Some(q) = &s.sequence {
            (r.test_frames, r.test_objects) = (q.frames, q.objects);
            (r.test_width, r.test_height) = (s.camera.width, s.camera.height);
            r.sequence_wall_s = s.sequence_wall_s;
        }
        r.textures_found = s.textures_found.len();
        r.textures_missing = s.textures_missing.len();
    }
    r.textures_dir = cfg.textures.gimp_dir.clone();
    r.textures_enabled = cfg.textures.use_gimp;
    r.held_out_textures = config.held_out_textures;
    demo.progress.note(&format!("textures: {}", r.texture_source()));
    Ok(r)
}

/// Stage 2: the tiny YOLO detector on the training rooms' YOLO set.
pub fn detector(config: &DemoConfig, demo: &Demo, dir: &Path) -> Result<DetectorRecord> {
    let mut cfg = DetectorTrainConfig::load(&config.detector.config)?;
    if let Some(e) = config.detector.epochs {
        cfg.file.epochs = e;
    }
    let resume = matmap_train::detector::train::last_complete_epoch(&dir.join(EPOCH_CHECKPOINTS)).is_some();
    if !resume {
        fresh(dir)?;
    }
    let opts = DetectorTrainOptions {
        init: None,
        data: Some(demo.out.join(TRAIN_WORLD).join("yolo")),
        out: dir.to_path_buf(),
        resume,
        label: cfg.file.name.clone(),
        progress: demo.progress.clone(),
    };
    let s = train_detector(&cfg, &opts, &demo.backend.autodiff_device()?)?;
    let held_out = matmap_train::detector::evaluate::eval_detect(
        &s.checkpoint,
        &demo.out.join(TEST_YOLO),
        "val",
        &demo.backend.device()?,
    )?;
    write_json(&dir.join("held-out.json"), &held_out)?;
    Ok(DetectorRecord {
        held_out_map50: finite(held_out.map50),
        held_out_map50_95: finite(held_out.map50_95),
        held_out_images: held_out.images,
        name: s.name,
        epochs: s.epochs,
        epochs_completed: s.epochs_completed,
        best_epoch: s.best_epoch,
        train_images: s.train_images,
        map50: finite(s.map50),
        map50_95: finite(s.map50_95),
        images_per_second: finite(s.images_per_second),
        checkpoint: s.checkpoint,
    })
}

/// Loads a material training config with the demo's epoch override.
fn classifier_config(config: &DemoConfig) -> Result<TrainConfig> {
    let mut cfg = TrainConfig::load(&config.classifier.config)?;
    if let Some(e) = config.classifier.epochs {
        cfg.file.epochs = e;
    }
    Ok(cfg)
}

/// Stage 3: the tiny CAFN on the training rooms' Washington-layout crops.
pub fn classifier(config: &DemoConfig, demo: &Demo, dir: &Path) -> Result<ClassifierRecord> {
    let cfg = classifier_config(config)?;
    let resume = matmap_train::checkpointer::last_complete_epoch(&dir.join(EPOCH_CHECKPOINTS)).is_some();
    if !resume {
        fresh(dir)?;
    }
    let opts = TrainOptions {
        init: None,
        data: Some(demo.out.join(TRAIN_WORLD).join("washington")),
        out: dir.to_path_buf(),
        resume,
        split: None,
        label: cfg.file.name.clone(),
        progress: demo.progress.clone(),
    };
    let s = matmap_train::train(&cfg, &opts, &demo.backend.autodiff_device()?)?;
    let held_out = matmap_train::evaluate::eval_classify(
        &s.checkpoint,
        &demo.out.join(TEST_CROPS),
        None,
        &demo.backend.device()?,
    )?;
    write_json(&dir.join("held-out.json"), &held_out)?;
    matmap_train::report::confusion::write_confusion_png(
        &dir.join(HELD_OUT_CONFUSION),
        &held_out.confusion,
        "held-out room, unseen textures",
    )?;
    Ok(ClassifierRecord {
        held_out_accuracy: finite(held_out.accuracy),
        held_out_macro_f1: finite(held_out.macro_f1),
        held_out_samples: held_out.samples as usize,
        held_out_per_class: held_out.per_class.clone().into_iter().collect(),
        name: s.name,
        architecture: s.architecture,
        epochs: s.epochs,
        epochs_completed: s.epochs_completed,
        best_epoch: s.best_epoch,
        best_metric: cfg.file.best_metric,
        train_samples: s.train_samples,
        valid_samples: s.valid_samples,
        valid_accuracy: finite(s.valid_accuracy),
        valid_macro_f1: finite(s.valid_macro_f1),
        images_per_second: finite(s.images_per_second),
        checkpoint: s.checkpoint,
    })
}

/// Stage 4: k-fold cross-validation of the same config; report.md/csv + confusion.png.
pub fn cv(config: &DemoConfig, demo: &Demo, dir: &Path) -> Result<CvRecord> {
    let cfg = classifier_config(config)?;
    std::fs::create_dir_all(dir).map_err(|e| PipelineError::io(dir, e))?;
    let data = demo.out.join(TRAIN_WORLD).join("washington");
    // Finished folds of an interrupted run are kept; the others resume or restart.
    let folds = matmap_train::cv::cross_validate(
        &cfg,
        Some(&data),
        config.classifier.folds,
        None,
        &matmap_train::cv::CvRun { out: dir.to_path_buf(), resume: true, progress: demo.progress.clone() },
        &demo.backend.autodiff_device()?,
    )?;
    let report = matmap_train::cv::merge(dir, "Material classification, demo cross-validation (synthetic)")?;
    Ok(CvRecord {
        method: cfg.model.arch.name().to_string(),
        folds: folds
            .iter()
            .map(|r| FoldRecord {
                fold: r.fold,
                accuracy: finite(r.confusion.accuracy()),
                macro_f1: finite(r.confusion.macro_f1()),
                samples: r.confusion.total() as usize,
            })
            .collect(),
        report_md: report.markdown(),
    })
}

/// Stage 5: ONNX export of the classifier, checked with ONNX Runtime when its library is found.
pub fn export(config: &DemoConfig, demo: &Demo, dir: &Path) -> Result<ExportRecord> {
    fresh(dir)?;
    let device = demo.backend.device()?;
    let checkpoint = demo.out.join(CLASSIFIER);
    let onnx = dir.join("classifier.onnx");
    let e = export_checkpoint(&checkpoint, &onnx, config.export.batch, &device)?;
    let mut r = ExportRecord {
        onnx: onnx.clone(),
        bytes: e.bytes,
        opset: e.graph.opset,
        batch: e.batch,
        nodes: e.graph.ops.values().sum(),
        architecture: e.architecture,
        check: None,
        check_skipped: None,
    };
    match find_onnxruntime(&config.export.ort_cache) {
        Some(lib) => {
            let c = check_with_onnxruntime_library(&lib, &checkpoint, &onnx, config.export.batch, &device)?;
            demo.progress.note(&format!(
                "  onnxruntime check: max abs diff {:.3e} (tolerance {:.0e}) OK",
                c.max_abs_diff, c.tolerance
            ));
            r.check = Some(OrtCheck { max_abs_diff: c.max_abs_diff as f64, tolerance: c.tolerance as f64 });
        }
        None => {
            let how = format!(
                "ONNX Runtime not found (ORT_DYLIB_PATH unset, nothing under {}): run scripts/setup.sh, \
                 then export the ORT_DYLIB_PATH it prints, or rerun the demo from the repository root",
                config.export.ort_cache.display()
            );
            demo.progress.note(&format!("  check skipped: {how}"));
            r.check_skipped = Some(how);
        }
    }
    Ok(r)
}

/// The map job of one `[[maps]]` entry.
fn map_job(
    config: &DemoConfig,
    demo: &Demo,
    m: &MapRunConfig,
    mapping: &MappingConfig,
    sequence: &Path,
) -> Result<MapJob> {
    let poses = match m.poses {
        PosesFrom::Slam => PoseInput::Slam(Box::new(SlamConfig::load(&config.mapping.slam)?)),
        PosesFrom::GroundTruth => PoseInput::GroundTruth(read_trajectory(&sequence.join("groundtruth.txt"))?),
    };
    let file = sequence.join("detections.jsonl");
    let detections = match m.detections {
        DetectionsFrom::GroundTruth => DetectionInput::File(file),
        DetectionsFrom::GroundTruthBoxes => {
            DetectionInput::FileClassified { file, classifier: demo.out.join(CLASSIFIER) }
        }
        DetectionsFrom::Checkpoints => DetectionInput::Checkpoints {
            detector: demo.out.join(DETECTOR),
            classifier: demo.out.join(CLASSIFIER),
            conf: config.mapping.detector_conf,
        },
    };
    Ok(MapJob { mapping: mapping.clone(), poses, detections, backend: demo.backend })
}

/// Stage 6: every configured map of the held-out sequence, its trajectory and map scores, and
/// the top-down picture of the first.
pub fn maps(config: &DemoConfig, demo: &Demo, dir: &Path) -> Result<MapsRecord> {
    fresh(dir)?;
    let sequence = demo.out.join(TEST_SEQUENCE);
    let mapping = MappingConfig::load(&config.mapping.config)?;
    let mut runs = Vec::new();
    for m in &config.maps {
        demo.progress
            .note(&format!("  map `{}`: poses {:?}, detections {:?}", m.name, m.poses, m.detections));
        let out = dir.join(&m.name);
        let mut source = TumSequence::open(&sequence, &TumOptions::default())
            .map_err(|e| opening("sequence", &sequence, e.into()))?;
        let job = map_job(config, demo, m, &mapping, &sequence)?;
        let task = format!("map {}", m.name);
        let run = job.run_into(&mut source, RunOptions::default(), &out, |i, n| {
            demo.progress.update(&task, i, n, "")
        })?;
        demo.progress.finish(&task);
        let mut record = MapRunRecord {
            name: m.name.clone(),
            poses: m.poses,
            detections: m.detections,
            frames: run.frames,
            frames_without_pose: run.frames_without_pose,
            keyframes: run.map.keyframes().len(),
            points: run.cloud.points.len(),
            objects: run.cloud.objects.len(),
            profile: run.profile.clone(),
            trajectory: None,
            map: None,
            eval_error: None,
        };
        // A map that cannot be scored (SLAM lost track, too few poses to align) is a result to
        // report, not a reason to stop the demo.
        match evaluate(config, &sequence, &out) {
            Ok((trajectory, map)) => {
                record.trajectory = Some(trajectory);
                record.map = Some(map);
            }
            Err(e) => {
                demo.progress.note(&format!("  map `{}` not evaluated: {e}", m.name));
                record.eval_error = Some(e.to_string());
            }
        }
        runs.push(record);
    }
    // The first map is the demo's result: copied to <out>/map and drawn from above.
    let first = dir.join(&config.maps[0].name);
    let main = demo.out.join("map");
    if main.exists() {
        std::fs::remove_dir_all(&main).map_err(|e| PipelineError::io(&main, e))?;
    }
    std::fs::create_dir_all(&main).map_err(|e| PipelineError::io(&main, e))?;
    for f in MAP_FILES {
        std::fs::copy(first.join(f), main.join(f)).map_err(|e| PipelineError::io(main.join(f), e))?;
    }
    // Drawn in the ground truth's z-up room frame when the map could be aligned to it.
    let (transform, frame) = match evaluate_map_folder(&main, &sequence, &eval_options(config)) {
        Ok(e) => (e.transform, "ground truth (z up)"),
        Err(_) => (nalgebra::Isometry3::identity(), "map's own (not aligned)"),
    };
    let cloud = read_ply(&main.join("map.ply"))?;
    let opts = TopDownOptions {
        size_px: config.topdown.size_px,
        max_height: config.topdown.max_height_m,
        ..TopDownOptions::default()
    };
    let td = write_topdown_png(&demo.out.join("topdown.png"), &cloud, &transform, &opts)?;
    let topdown = TopDownRecord {
        metres_per_pixel: td.metres_per_pixel as f64,
        points_drawn: td.points_drawn,
        materials: td.materials.iter().map(|(m, n)| (m.name().to_string(), *n)).collect(),
        frame: frame.to_string(),
    };
    Ok(MapsRecord { runs, topdown })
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
fn evaluate(config: &DemoConfig, sequence: &Path, out: &Path) -> Result<(TrajectoryRecord, MapScoresRecord)> {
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
    .ok();
    let trajectory = TrajectoryRecord {
        ate_rmse: finite(a.stats.rmse),
        rpe_translation_rmse: r.as_ref().and_then(|r| finite(r.translation.rmse)),
        rpe_rotation_rmse_deg: r.as_ref().and_then(|r| finite(r.rotation.rmse)),
    };
    Ok((trajectory, map_scores(&evaluate_map_folder(out, sequence, &eval_options(config))?)))
}

fn map_scores(e: &MapEvaluation) -> MapScoresRecord {
    let s = &e.scores;
    MapScoresRecord {
        detected_objects: s.detected_objects,
        gt_objects: s.gt_objects,
        mean_iou: finite(s.mean_iou),
        coverage: finite(s.coverage),
        map25_material: finite(s.map25_material),
        map50_material: finite(s.map50_material),
        material_accuracy: finite(s.material_accuracy),
        ceiling_mean_iou: finite(s.ceiling_mean_iou),
        geometric_agreement: finite(s.geometric_agreement),
        per_material: s
            .per_material
            .iter()
            .map(|m| MaterialRecord {
                material: m.material.name().to_string(),
                gt_objects: m.gt_objects,
                iou: finite(m.iou),
                ap25: m.ap25.and_then(finite),
            })
            .collect(),
    }
}
