//! Training options end to end on a tiny CAFN: `[early_stopping]` (a run whose patience runs out
//! stops before its configured epochs) and data-parallel training over two devices (burn-train's
//! multi-device strategy; two handles of the CPU device here, as CI has no second GPU). Its own
//! test binary (process): training seeds Burn's device RNG, which a parallel run in the same
//! process (train_resume.rs's determinism test) would disturb.

use std::path::{Path, PathBuf};

use burn::tensor::Device;
use matmap_data::crops::fixture::write_washington_like;
use matmap_train::tensorboard::{event_files, read_event_file};
use matmap_train::train::{MODEL_DIR, TENSORBOARD_DIR};
use matmap_train::{TrainConfig, TrainOptions, train_on};

fn repo_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// cafn-tiny at 32×32 with `epochs` epochs of batch 4 (as train_resume.rs).
fn tiny_config(epochs: usize) -> TrainConfig {
    let mut c = TrainConfig::load(&repo_root().join("configs/train/cafn-tiny.toml")).unwrap();
    c.file.epochs = epochs;
    c.file.batch_size = 4;
    c.crops.loader.batch_size = 4;
    c.crops.crop_size = 32;
    c.model.input.crop_size = 32;
    c
}

fn options(out: &Path) -> TrainOptions {
    TrainOptions {
        data: None,
        out: out.to_path_buf(),
        resume: false,
        split: None,
        label: "test".into(),
        progress: Default::default(),
    }
}

#[test]
fn early_stopping_with_patience_one_ends_the_run_before_its_epochs() {
    let tmp = tempfile::tempdir().unwrap();
    let ds = write_washington_like(&tmp.path().join("data"), 30, 16).unwrap();
    let mut config = tiny_config(5);
    // No epoch can beat the first by 1e6: epoch 1 is the best, epoch 2 exhausts patience 1.
    config.file.early_stopping = Some(matmap_train::early_stopping::EarlyStoppingConfig {
        metric: matmap_train::early_stopping::StopMetric::ValidLoss,
        patience: 1,
        min_delta: 1e6,
    });
    let out = tmp.path().join("run");
    let summary = train_on(&config, &ds, &options(&out), &Device::flex().autodiff()).unwrap();
    assert_eq!((summary.epochs, summary.epochs_completed, summary.stopped_early), (5, 2, true));
    let tb = out.join(TENSORBOARD_DIR);
    let mut epochs: Vec<i64> = event_files(&tb)
        .unwrap()
        .iter()
        .flat_map(|f| read_event_file(f).unwrap().scalars)
        .filter(|s| s.tag == "valid/epoch/loss")
        .map(|s| s.step)
        .collect();
    epochs.sort_unstable();
    assert_eq!(epochs, vec![1, 2]);
    assert!(out.join(MODEL_DIR).join("model.json").is_file());
}

#[test]
fn early_stopping_config_section_parses_and_bad_values_name_the_file() {
    let tmp = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string(repo_root().join("configs/train/cafn-tiny.toml"))
        .unwrap()
        .replace("\"../", &format!("\"{}/configs/", repo_root().display()));
    let good = tmp.path().join("good.toml");
    std::fs::write(&good, format!("{text}\n[early_stopping]\nmetric = \"valid_accuracy\"\npatience = 2\n"))
        .unwrap();
    let c = TrainConfig::load(&good).unwrap();
    let e = c.file.early_stopping.unwrap();
    assert_eq!(
        (e.metric, e.patience, e.min_delta),
        (matmap_train::early_stopping::StopMetric::ValidAccuracy, 2, 0.0)
    );
    let bad = tmp.path().join("bad.toml");
    std::fs::write(&bad, format!("{text}\n[early_stopping]\nmetric = \"valid_loss\"\npatience = 0\n"))
        .unwrap();
    let err = TrainConfig::load(&bad).unwrap_err().to_string();
    assert!(err.contains("bad.toml") && err.contains("patience"), "{err}");
}

#[test]
fn two_device_data_parallel_run_trains_and_writes_its_checkpoint() {
    let tmp = tempfile::tempdir().unwrap();
    let ds = write_washington_like(&tmp.path().join("data"), 30, 16).unwrap();
    let out = tmp.path().join("multi");
    let devices = [Device::flex().autodiff(), Device::flex().autodiff()];
    let summary =
        matmap_train::train::train_on_devices(&tiny_config(1), &ds, &options(&out), &devices).unwrap();
    assert_eq!(summary.epochs_completed, 1);
    assert!(summary.valid_accuracy.is_finite());
    assert!(out.join(MODEL_DIR).join("model.json").is_file());
}
