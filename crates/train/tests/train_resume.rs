//! `matmap train` end to end on a tiny CAFN and a handful of generated Washington-like crops:
//! a run stopped after epoch 1 and resumed ends with exactly the weights of an uninterrupted
//! run on the same seed; the checkpoint folder alone is enough for evaluation.

mod common;

use std::path::{Path, PathBuf};

use burn::tensor::Device;
use matmap_data::crops::fixture::write_washington_like;
use matmap_train::tensorboard::{event_files, read_event_file};
use matmap_train::train::{BEST_DIR, TENSORBOARD_DIR};
use matmap_train::{TrainConfig, TrainOptions, train_on};

fn repo_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// cafn-tiny at 32×32 with `epochs` epochs of batch 4.
fn tiny_config(epochs: usize) -> TrainConfig {
    let mut c = TrainConfig::load(&repo_root().join("configs/train/cafn-tiny.toml")).unwrap();
    c.file.epochs = epochs;
    c.file.batch_size = 4;
    c.crops.loader.batch_size = 4;
    c.crops.crop_size = 32;
    c.model.input.crop_size = 32;
    c
}

fn options(out: &Path, resume: bool) -> TrainOptions {
    TrainOptions {
        init: None,
        data: None,
        out: out.to_path_buf(),
        resume,
        split: None,
        label: "test".into(),
        progress: Default::default(),
    }
}

/// Logits of a checkpoint on a fixed input.
fn logits(dir: &Path, device: &Device) -> Vec<f32> {
    let (model, _) = matmap_model::checkpoint::load(dir, device).unwrap();
    common::logits_of(&model, device)
}

#[test]
fn stopped_and_resumed_run_ends_with_the_weights_of_an_uninterrupted_run() {
    let tmp = tempfile::tempdir().unwrap();
    let ds = write_washington_like(&tmp.path().join("data"), 30, 16).unwrap();
    let device = Device::flex().autodiff();
    let eval_device = Device::flex();

    let full = tmp.path().join("full");
    let summary = train_on(&tiny_config(2), &ds, &options(&full, false), &device).unwrap();
    assert_eq!(summary.epochs, 2);
    assert!(summary.train_samples > 0 && summary.valid_samples > 0);
    assert_eq!(summary.train_samples + summary.valid_samples, 30);

    let parts = tmp.path().join("parts");
    train_on(&tiny_config(1), &ds, &options(&parts, false), &device).unwrap();
    let after_one = logits(&parts.join(BEST_DIR), &eval_device);
    // A second fresh run into the same folder is refused: it would mix two runs.
    let err = train_on(&tiny_config(2), &ds, &options(&parts, false), &device).unwrap_err();
    assert!(err.to_string().contains("--resume"), "{err}");
    let resumed = train_on(&tiny_config(2), &ds, &options(&parts, true), &device).unwrap();
    assert_eq!(resumed.resumed_from, 1);

    let a = logits(&full.join(BEST_DIR), &eval_device);
    let b = logits(&parts.join(BEST_DIR), &eval_device);
    let diff = a.iter().zip(&b).map(|(x, y)| (x - y).abs()).fold(0.0f32, f32::max);
    assert_eq!(diff, 0.0, "resumed run differs from the uninterrupted one: max |Δlogit| = {diff}");
    let moved = a.iter().zip(&after_one).map(|(x, y)| (x - y).abs()).fold(0.0f32, f32::max);
    assert!(moved > 0.0, "epoch 2 changed nothing");

    // TensorBoard files of both processes of the resumed run, with epoch curves 1 and 2.
    let tb = parts.join(TENSORBOARD_DIR);
    let scalars: Vec<_> =
        event_files(&tb).unwrap().iter().flat_map(|f| read_event_file(f).unwrap().scalars).collect();
    let mut epochs: Vec<i64> =
        scalars.iter().filter(|s| s.tag == "train/epoch/loss").map(|s| s.step).collect();
    epochs.sort_unstable();
    assert_eq!(epochs, vec![1, 2]);
    assert!(scalars.iter().any(|s| s.tag == "train/learning_rate"));
    assert!(scalars.iter().any(|s| s.tag.starts_with("valid/final/accuracy/")));
}

#[test]
fn resume_without_checkpoints_and_bad_configs_are_clear_errors() {
    let tmp = tempfile::tempdir().unwrap();
    let ds = write_washington_like(&tmp.path().join("data"), 10, 20).unwrap();
    let err =
        train_on(&tiny_config(1), &ds, &options(&tmp.path().join("none"), true), &Device::flex().autodiff())
            .unwrap_err();
    assert!(err.to_string().contains("no complete epoch checkpoint"), "{err}");

    let bad = tmp.path().join("bad.toml");
    let text = std::fs::read_to_string(repo_root().join("configs/train/cafn-tiny.toml")).unwrap();
    std::fs::write(
        &bad,
        text.replace("epochs = 4", "epochs = 0")
            .replace("\"../", &format!("\"{}/configs/", repo_root().display())),
    )
    .unwrap();
    let err = TrainConfig::load(&bad).unwrap_err().to_string();
    assert!(err.contains("bad.toml") && err.contains("epochs"), "{err}");
}
