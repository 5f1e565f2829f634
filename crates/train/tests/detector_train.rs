//! `matmap train` for the detector end to end on a handful of generated YOLO-layout images at
//! 64 px: a run writes a detector checkpoint folder that loads and detects, a report and
//! TensorBoard scalars; a run resumed from its epoch-1 checkpoint (what a `kill -9` after epoch
//! 1 leaves) ends with exactly the weights of the uninterrupted run.

use std::path::{Path, PathBuf};

use burn::module::Module;
use burn::tensor::{Device, Distribution, Tensor};
use image::{Rgb, RgbImage};
use matmap_train::detector::train::last_complete_epoch;
use matmap_train::detector::{DetectorTrainConfig, DetectorTrainOptions, train_detector};
use matmap_train::tensorboard::{event_files, read_event_file};
use matmap_train::train::{BEST_DIR, EPOCH_CHECKPOINTS, LAST_DIR, TENSORBOARD_DIR};

fn repo_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// A YOLO folder: `n` 80×60 images per split with one red box (class 0) and one blue box
/// (class 1) at positions that vary with the image index.
fn write_dataset(root: &Path, train: usize, val: usize) {
    std::fs::create_dir_all(root).unwrap();
    std::fs::write(root.join("classes.txt"), "red\nblue\n").unwrap();
    for (split, n) in [("train", train), ("val", val)] {
        std::fs::create_dir_all(root.join("images").join(split)).unwrap();
        std::fs::create_dir_all(root.join("labels").join(split)).unwrap();
        for i in 0..n {
            let k = i as u32 + if split == "val" { 7 } else { 0 };
            let (rx, ry) = (4 + (k * 7) % 30, 6 + (k * 5) % 20);
            let (bx, by) = (44 + (k * 3) % 20, 10 + (k * 11) % 25);
            let mut image = RgbImage::from_pixel(80, 60, Rgb([40, 60, 40]));
            for y in 0..60 {
                for x in 0..80 {
                    if (rx..rx + 20).contains(&x) && (ry..ry + 16).contains(&y) {
                        image.put_pixel(x, y, Rgb([230, 30, 30]));
                    } else if (bx..bx + 14).contains(&x) && (by..by + 22).contains(&y) {
                        image.put_pixel(x, y, Rgb([30, 30, 230]));
                    }
                }
            }
            let name = format!("img{i:02}");
            image.save(root.join("images").join(split).join(format!("{name}.png"))).unwrap();
            let row = |c: u32, x: u32, y: u32, w: u32, h: u32| {
                format!(
                    "{c} {} {} {} {}\n",
                    (x as f32 + w as f32 / 2.0) / 80.0,
                    (y as f32 + h as f32 / 2.0) / 60.0,
                    w as f32 / 80.0,
                    h as f32 / 60.0
                )
            };
            let labels = row(0, rx, ry, 20, 16) + &row(1, bx, by, 14, 22);
            std::fs::write(root.join("labels").join(split).join(format!("{name}.txt")), labels).unwrap();
        }
    }
}

fn tiny_config(epochs: usize) -> DetectorTrainConfig {
    let mut c = DetectorTrainConfig::load(&repo_root().join("configs/train/yolo-tiny.toml")).unwrap();
    c.file.epochs = epochs;
    c.file.batch_size = 3;
    c.file.validation.every = 1;
    c.file.schedule.warmup_epochs = 0.5;
    c.model.input_size = 64;
    c
}

fn options(data: &Path, out: &Path, resume: bool) -> DetectorTrainOptions {
    DetectorTrainOptions {
        init: None,
        data: Some(data.to_path_buf()),
        out: out.to_path_buf(),
        resume,
        label: "test".into(),
        progress: Default::default(),
    }
}

/// Raw outputs of a checkpoint on a fixed input.
fn outputs(dir: &Path, device: &Device) -> Vec<f32> {
    let (model, _) = matmap_model::yolo::checkpoint::load(dir, device).unwrap();
    device.seed(7);
    let x = Tensor::<4>::random([1, 3, 64, 64], Distribution::Default, device);
    model.forward(x).into_iter().flat_map(|t| t.into_data().try_to_vec::<f32>().unwrap()).collect()
}

#[test]
fn a_run_writes_a_loadable_detector_checkpoint_report_and_scalars() {
    let tmp = tempfile::tempdir().unwrap();
    let data = tmp.path().join("data");
    write_dataset(&data, 6, 2);
    let out = tmp.path().join("run");
    let summary =
        train_detector(&tiny_config(1), &options(&data, &out, false), &Device::flex().autodiff()).unwrap();
    assert_eq!((summary.train_images, summary.val_images, summary.epochs), (6, 2, 1));
    assert!(summary.images_per_second > 0.0);
    assert!((0.0..=1.0).contains(&summary.map50) && summary.map50_95 <= summary.map50);

    let device = Device::flex();
    assert!(matmap_model::yolo::is_detector_checkpoint(&out.join(BEST_DIR)));
    let (model, meta) = matmap_model::yolo::checkpoint::load(&out.join(BEST_DIR), &device).unwrap();
    // The head follows the dataset's classes, not the model config's 22.
    assert_eq!(meta.classes, ["red", "blue"]);
    assert_eq!(meta.input_size, 64);
    assert_eq!(meta.training["val_map50"].as_f64(), Some(summary.map50));
    assert_eq!(meta.training["history"].as_array().map(Vec::len), Some(1));
    let image = image::open(data.join("images/val/img00.png")).unwrap().to_rgb8();
    let mut loose = meta.clone();
    loose.config.nms.conf_threshold = 0.0;
    loose.config.nms.max_detections = 4;
    let dets = matmap_model::yolo::detect_image(&model, &loose, &image, &device);
    assert_eq!(dets.len(), 4);
    assert!(dets.iter().all(|d| d.class < 2 && d.bbox[2] <= 80.0 && d.bbox[3] <= 60.0));

    let report = std::fs::read_to_string(out.join("report.md")).unwrap();
    assert!(report.contains("| red |") && report.contains("mAP@0.5"), "{report}");
    let tags: Vec<String> = event_files(&out.join(TENSORBOARD_DIR))
        .unwrap()
        .iter()
        .flat_map(|f| read_event_file(f).unwrap().scalars)
        .map(|s| s.tag)
        .collect();
    for tag in
        ["train/loss", "train/learning_rate", "train/epoch/loss", "valid/epoch/map50", "valid/epoch/ap50/red"]
    {
        assert!(tags.iter().any(|t| t == tag), "no {tag} in {tags:?}");
    }
    // One epoch: it is both the kept and the last; metrics.csv holds its row.
    assert_eq!((summary.best_epoch, summary.best_metric.as_str()), (1, "map50"));
    assert!(out.join(LAST_DIR).join("model.json").is_file());
    let table = matmap_train::epoch_table::EpochTable::read(out.join("metrics.csv")).unwrap();
    assert_eq!(table.epochs(), [1]);
    assert_eq!(table.get(1, "valid/map50"), Some(summary.map50));
    assert!(table.get(1, "train/loss").is_some() && table.get(1, "train/learning_rate").is_some());
    // A material loader refuses the folder, naming both formats.
    let err = matmap_model::checkpoint::load(&out.join(BEST_DIR), &device).unwrap_err().to_string();
    assert!(
        err.contains("matmap-detector-checkpoint/1") && err.contains("matmap-material-checkpoint/1"),
        "{err}"
    );
}

#[test]
fn resumed_run_ends_with_the_weights_of_an_uninterrupted_run() {
    let tmp = tempfile::tempdir().unwrap();
    let data = tmp.path().join("data");
    write_dataset(&data, 5, 1);
    let device = Device::flex().autodiff();
    // No validation after epoch 1: `valid()` would merge the pending BatchNorm statistics and
    // hide a checkpoint that misses them (see `Yolo::sync_running_stats`).
    let config = || {
        let mut c = tiny_config(2);
        c.file.validation.every = 2;
        c
    };
    let full = tmp.path().join("full");
    train_detector(&config(), &options(&data, &full, false), &device).unwrap();
    assert_eq!(last_complete_epoch(&full.join(EPOCH_CHECKPOINTS)), Some(2));

    // What a run killed during epoch 2 leaves: the epoch-1 records with their check files, a
    // half-written epoch-2 model record (no check or state file, so epoch 2 is incomplete), no
    // model folder.
    let parts = tmp.path().join("parts");
    let ckpt = parts.join(EPOCH_CHECKPOINTS);
    std::fs::create_dir_all(&ckpt).unwrap();
    for name in ["model-1.bpk", "optim-1.bpk", "state-1.json"] {
        for file in [name.to_string(), format!("{name}.check")] {
            std::fs::copy(full.join(EPOCH_CHECKPOINTS).join(&file), ckpt.join(&file)).unwrap();
        }
    }
    std::fs::write(ckpt.join("model-2.bpk"), b"truncated").unwrap();
    assert_eq!(last_complete_epoch(&ckpt), Some(1));
    let err = train_detector(&config(), &options(&data, &parts, false), &device).unwrap_err();
    assert!(err.to_string().contains("--resume"), "{err}");
    let resumed = train_detector(&config(), &options(&data, &parts, true), &device).unwrap();
    assert_eq!(resumed.resumed_from, 1);

    let eval = Device::flex();
    let a = outputs(&full.join(BEST_DIR), &eval);
    let b = outputs(&parts.join(BEST_DIR), &eval);
    let diff = a.iter().zip(&b).map(|(x, y)| (x - y).abs()).fold(0.0f32, f32::max);
    assert_eq!(diff, 0.0, "resumed run differs from the uninterrupted one: max |Δ| = {diff}");
    // Epoch 2 moved the weights: the equality is not that of two idle runs.
    let (model, _) = matmap_model::yolo::checkpoint::load(&full.join(BEST_DIR), &eval).unwrap();
    let record = burn::store::ModuleRecord::load(full.join(EPOCH_CHECKPOINTS).join("model-1.bpk")).unwrap();
    let after_one = model.load_record(record);
    eval.seed(7);
    let x = Tensor::<4>::random([1, 3, 64, 64], Distribution::Default, &eval);
    let c: Vec<f32> =
        after_one.forward(x).into_iter().flat_map(|t| t.into_data().try_to_vec::<f32>().unwrap()).collect();
    let moved = a.iter().zip(&c).map(|(x, y)| (x - y).abs()).fold(0.0f32, f32::max);
    assert!(moved > 0.0, "epoch 2 changed nothing");
    let (_, meta) = matmap_model::yolo::checkpoint::load(&parts.join(BEST_DIR), &eval).unwrap();
    assert_eq!(meta.training["history"].as_array().map(Vec::len), Some(2));

    let err = train_detector(&tiny_config(1), &options(&data, &tmp.path().join("none"), true), &device)
        .unwrap_err();
    assert!(err.to_string().contains("no complete epoch checkpoint"), "{err}");
}

#[test]
fn detector_configs_parse_and_bad_ones_are_named() {
    let paper = DetectorTrainConfig::load(&repo_root().join("configs/train/yolo-paper.toml")).unwrap();
    assert_eq!((paper.model.input_size, paper.model.name.as_str()), (640, "yolov5s"));
    // The full-resolution tiny detector extends the demo's: its recipe at 320 px.
    let tiny = DetectorTrainConfig::load(&repo_root().join("configs/train/yolo-tiny.toml")).unwrap();
    let full = DetectorTrainConfig::load(&repo_root().join("configs/train/yolo-tiny-320.toml")).unwrap();
    assert_eq!((tiny.model.input_size, full.model.input_size), (160, 320));
    assert_eq!(
        (full.file.name.as_str(), full.file.epochs, full.model.name.as_str()),
        ("yolo-tiny-320", tiny.file.epochs, "yolo-tiny")
    );
    let tmp = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string(repo_root().join("configs/train/yolo-tiny.toml"))
        .unwrap()
        .replace("\"../", &format!("\"{}/configs/", repo_root().display()));
    let bad = tmp.path().join("bad.toml");
    std::fs::write(&bad, text.replace("flip_lr = 0.5", "flip_lr = 1.5")).unwrap();
    let err = DetectorTrainConfig::load(&bad).unwrap_err().to_string();
    assert!(err.contains("bad.toml") && err.contains("flip_lr"), "{err}");
    // A detection config given to the material trainer says what it is.
    std::fs::write(&bad, &text).unwrap();
    let err = matmap_train::TrainConfig::load(&bad).unwrap_err().to_string();
    assert!(err.contains("bad.toml") && err.contains("detection"), "{err}");
    assert_eq!(matmap_train::detector::task_of(&bad).unwrap().as_deref(), Some("detection"));
    assert_eq!(
        matmap_train::detector::task_of(&repo_root().join("configs/train/cafn-tiny.toml")).unwrap(),
        None
    );
}

#[test]
fn early_stopping_ends_a_detector_run_and_best_is_the_best_validated_epoch() {
    let tmp = tempfile::tempdir().unwrap();
    let data = tmp.path().join("data");
    write_dataset(&data, 6, 2);
    let out = tmp.path().join("run");
    let mut config = tiny_config(4);
    // No epoch beats the first by 10: epoch 2 exhausts patience 1.
    config.file.early_stopping = Some(matmap_train::detector::config::DetectorEarlyStopping {
        metric: matmap_train::detector::config::DetectionMetric::Map50_95,
        patience: 1,
        min_delta: 10.0,
    });
    let summary = train_detector(&config, &options(&data, &out, false), &Device::flex().autodiff()).unwrap();
    assert_eq!((summary.epochs, summary.epochs_completed, summary.stopped_early), (4, 2, true));
    let table = matmap_train::epoch_table::EpochTable::read(out.join("metrics.csv")).unwrap();
    assert_eq!(table.epochs(), [1, 2]);
    let (epoch, value) = table.best("valid/map50", true, &[1, 2]).unwrap();
    assert_eq!((summary.best_epoch, summary.best_value), (epoch, value));
    let (_, meta) = matmap_model::yolo::checkpoint::load(&out.join(BEST_DIR), &Device::flex()).unwrap();
    assert_eq!(meta.training["epoch"].as_u64(), Some(epoch as u64));
    assert_eq!(meta.training["val_map50"].as_f64(), Some(summary.map50));
}

#[test]
fn a_diverging_detector_run_is_a_typed_error_before_any_nan_is_saved() {
    let tmp = tempfile::tempdir().unwrap();
    let data = tmp.path().join("data");
    write_dataset(&data, 6, 2);
    let out = tmp.path().join("run");
    let mut config = tiny_config(2);
    config.file.optimizer.learning_rate = 1e30;
    config.file.schedule.warmup_epochs = 0.0;
    let err = train_detector(&config, &options(&data, &out, false), &Device::flex().autodiff()).unwrap_err();
    assert!(matches!(err, matmap_train::TrainError::Diverged { epoch: 1, .. }), "{err}");
    assert!(!out.join(BEST_DIR).exists());
    assert_eq!(last_complete_epoch(&out.join(EPOCH_CHECKPOINTS)), None);
}
