//! Training options end to end on a tiny CAFN: `[early_stopping]` (a run whose patience runs out
//! stops before its configured epochs) and data-parallel training over two devices (burn-train's
//! multi-device strategy; two handles of the CPU device here, as CI has no second GPU). Its own
//! test binary (process): training seeds Burn's device RNG, which a parallel run in the same
//! process (train_resume.rs's determinism test) would disturb.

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
        init: None,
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
        metric: matmap_train::early_stopping::ValidMetric::ValidLoss,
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
    assert!(out.join(BEST_DIR).join("model.json").is_file());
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
        (matmap_train::early_stopping::ValidMetric::ValidAccuracy, 2, 0.0)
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
    assert!(out.join(BEST_DIR).join("model.json").is_file());
}

#[test]
fn pretrained_init_best_and_last_checkpoints_and_metrics_csv() {
    use burn::module::Module;
    use matmap_model::resnet::ResNetDepth;
    use matmap_train::epoch_table::{EpochTable, METRICS_CSV};
    use matmap_train::train::{EPOCH_CHECKPOINTS, INIT_REPORT, LAST_DIR};

    let tmp = tempfile::tempdir().unwrap();
    let ds = write_washington_like(&tmp.path().join("data"), 30, 16).unwrap();
    let mut config = tiny_config(3);
    // The backbone of the torchvision-layout fixture (written by scripts/parity_resnet.py).
    let mut backbone = config.model.backbone.clone().with_width_multiplier(1.0 / 16.0).with_dilated(false);
    backbone.depth = ResNetDepth::ResNet18;
    config.model.backbone = backbone;
    let weights = repo_root().join("crates/model/tests/fixtures/resnet18_width16th.pth");
    let out = tmp.path().join("run");
    let mut opts = options(&out);
    opts.init = Some(weights.clone());
    let summary = train_on(&config, &ds, &opts, &Device::flex().autodiff()).unwrap();

    // Both CAFN branches took the file's 100 backbone tensors; its ImageNet fc was left out.
    let init = summary.init.as_ref().unwrap();
    let loaded: Vec<(&str, usize)> = init.loaded.iter().map(|p| (p.module.as_str(), p.tensors)).collect();
    assert_eq!(loaded, [("rgb", 100), ("depth", 100)]);
    assert_eq!(init.ignored, ["fc.bias", "fc.weight"]);
    assert!(
        init.reinitialised.iter().any(|m| m == "gates") && init.reinitialised.iter().any(|m| m == "head")
    );
    assert!(init.notes.iter().any(|n| n.starts_with("depth.conv1")), "{:?}", init.notes);
    assert!(out.join(INIT_REPORT).is_file());

    // metrics.csv has every epoch; the kept epoch is the best validation accuracy among them.
    let table = EpochTable::read(out.join(METRICS_CSV)).unwrap();
    assert_eq!(table.epochs(), [1, 2, 3]);
    for c in ["train/loss", "train/accuracy", "valid/loss", "valid/accuracy", "valid/time_s"] {
        assert!(table.columns().iter().any(|x| x == c), "no {c} in {:?}", table.columns());
    }
    let (epoch, value) = table.best("valid/accuracy", true, &[1, 2, 3]).unwrap();
    assert_eq!((summary.best_epoch, summary.best_value), (epoch, value));
    assert_eq!(summary.best_metric, "valid_accuracy");

    // best/ holds that epoch's weights, last/ the third epoch's.
    let device = Device::flex();
    let (best, best_meta) = matmap_model::checkpoint::load(&out.join(BEST_DIR), &device).unwrap();
    let (last, last_meta) = matmap_model::checkpoint::load(&out.join(LAST_DIR), &device).unwrap();
    assert_eq!(best_meta.training["epoch"].as_u64(), Some(epoch as u64));
    assert_eq!(last_meta.training["epoch"].as_u64(), Some(3));
    let record_path = out.join(EPOCH_CHECKPOINTS).join(format!("model-{epoch}.bpk"));
    let record = burn::store::ModuleRecord::load(&record_path).unwrap();
    let fresh = config.model.init(&device).unwrap();
    let from_record = matmap_train::learner::MaterialLearner::new(fresh, 0.5).load_record(record).model;
    assert_eq!(common::logits_of(&best, &device), common::logits_of(&from_record, &device));
    if epoch != 3 {
        assert_ne!(common::logits_of(&best, &device), common::logits_of(&last, &device));
    }
    // A run folder stands for its best/ checkpoint.
    let (by_run, _) = matmap_model::checkpoint::load(&out, &device).unwrap();
    assert_eq!(common::logits_of(&by_run, &device), common::logits_of(&best, &device));

    // A file of another backbone is refused, naming the tensor.
    let mut wide = tiny_config(1);
    let mut b = wide.model.backbone.clone().with_width_multiplier(1.0 / 8.0).with_dilated(false);
    b.depth = ResNetDepth::ResNet18;
    wide.model.backbone = b;
    let mut opts = options(&tmp.path().join("wide"));
    opts.init = Some(weights);
    let err = train_on(&wide, &ds, &opts, &Device::flex().autodiff()).unwrap_err().to_string();
    assert!(err.contains("resnet18_width16th.pth") && err.contains("mis-shaped: conv1.weight"), "{err}");
}

/// When the kept epoch is not the last, last/ is still the last epoch whole, BatchNorm running
/// statistics included: loading the best epoch's record must not write into the trained model's
/// running statistics, which Burn shares between clones of a module.
#[test]
fn last_checkpoint_keeps_its_own_batchnorm_statistics_when_an_earlier_epoch_is_best() {
    use burn::module::Module;
    use matmap_train::train::{EPOCH_CHECKPOINTS, LAST_DIR};
    let tmp = tempfile::tempdir().unwrap();
    let ds = write_washington_like(&tmp.path().join("data"), 30, 16).unwrap();
    let device = Device::flex();
    // Seeds until one keeps an earlier epoch than the last (deterministic: the same seed each run).
    let found = (1..=12u64).find_map(|seed| {
        let mut config = tiny_config(3);
        config.file.seed = seed;
        let out = tmp.path().join(format!("seed{seed}"));
        let summary = train_on(&config, &ds, &options(&out), &Device::flex().autodiff()).unwrap();
        (summary.best_epoch != 3).then_some((config, out))
    });
    let (config, out) = found.expect("no seed of 1..=12 kept an epoch before the last");
    let (last, _) = matmap_model::checkpoint::load(&out.join(LAST_DIR), &device).unwrap();
    let record = burn::store::ModuleRecord::load(out.join(EPOCH_CHECKPOINTS).join("model-3.bpk")).unwrap();
    let third = matmap_train::learner::MaterialLearner::new(config.model.init(&device).unwrap(), 0.5)
        .load_record(record)
        .model;
    assert_eq!(common::logits_of(&last, &device), common::logits_of(&third, &device));
}

#[test]
fn resuming_from_a_damaged_or_foreign_epoch_record_is_an_error_naming_it() {
    let tmp = tempfile::tempdir().unwrap();
    let ds = write_washington_like(&tmp.path().join("data"), 30, 16).unwrap();
    let out = tmp.path().join("run");
    train_on(&tiny_config(1), &ds, &options(&out), &Device::flex().autodiff()).unwrap();
    let record = out.join(matmap_train::train::EPOCH_CHECKPOINTS).join("model-1.bpk");
    let bytes = std::fs::read(&record).unwrap();

    // Another model: its config differs from the one the records were written by.
    let mut other = tiny_config(2);
    other.model.backbone = other.model.backbone.clone().with_width_multiplier(0.125);
    let mut opts = options(&out);
    opts.resume = true;
    let err = train_on(&other, &ds, &opts, &Device::flex().autodiff()).unwrap_err().to_string();
    assert!(err.contains("another run") && err.contains("`model.backbone."), "{err}");

    // Another learning rate: named with both values.
    let mut other = tiny_config(2);
    other.file.optimizer.learning_rate *= 10.0;
    let err = train_on(&other, &ds, &opts, &Device::flex().autodiff()).unwrap_err().to_string();
    assert!(err.contains("`train.optimizer.learning_rate`"), "{err}");

    // Other data: one sample fewer.
    let mut fewer = ds.clone();
    fewer.samples.pop();
    let err = train_on(&tiny_config(2), &fewer, &opts, &Device::flex().autodiff()).unwrap_err().to_string();
    assert!(err.contains("training data"), "{err}");

    // One bit flipped, and truncated by half: damaged, named.
    let mut flipped = bytes.clone();
    let mid = flipped.len() / 2;
    flipped[mid] ^= 0x10;
    for damaged in [flipped, bytes[..bytes.len() / 2].to_vec()] {
        std::fs::write(&record, &damaged).unwrap();
        let err = train_on(&tiny_config(2), &ds, &opts, &Device::flex().autodiff()).unwrap_err().to_string();
        assert!(err.contains("model-1.bpk") && err.contains("damaged"), "{err}");
    }
}

#[test]
fn a_finished_run_folder_is_one_verified_set() {
    use matmap_model::checkpoint;
    let tmp = tempfile::tempdir().unwrap();
    let ds = write_washington_like(&tmp.path().join("data"), 30, 16).unwrap();
    let out = tmp.path().join("run");
    train_on(&tiny_config(1), &ds, &options(&out), &Device::flex().autodiff()).unwrap();
    let device = Device::flex();
    checkpoint::load(&out, &device).unwrap();

    // A file of the set replaced: the run folder is refused, naming the file.
    let csv = out.join("metrics.csv");
    let mut text = std::fs::read_to_string(&csv).unwrap();
    text.push('\n');
    std::fs::write(&csv, text).unwrap();
    let err = checkpoint::load(&out, &device).unwrap_err().to_string();
    assert!(err.contains("metrics.csv") && err.contains("mixes"), "{err}");

    // Mutated `model.json`s: each read or refused naming the file, never a panic.
    let meta = out.join(BEST_DIR).join(checkpoint::META_FILE);
    let valid = std::fs::read(&meta).unwrap();
    for (k, bytes) in matmap_data::mutate::mutations(&valid, 200, 0x3E7A).into_iter().enumerate() {
        std::fs::write(&meta, &bytes).unwrap();
        if let Err(e) = checkpoint::load(&out.join(BEST_DIR), &device) {
            assert!(e.to_string().contains("model."), "case {k}: {e}");
        }
    }
    std::fs::write(&meta, &valid).unwrap();

    // The checkpoint folder itself still loads; with one bit of its weights flipped it does not.
    checkpoint::load(&out.join(BEST_DIR), &device).unwrap();
    let weights = out.join(BEST_DIR).join(checkpoint::WEIGHTS_FILE);
    let mut bytes = std::fs::read(&weights).unwrap();
    let last = bytes.len() - 1;
    bytes[last] ^= 1;
    std::fs::write(&weights, bytes).unwrap();
    let err = checkpoint::load(&out.join(BEST_DIR), &device).unwrap_err().to_string();
    assert!(err.contains("model.bpk") && err.contains("damaged"), "{err}");
}

#[test]
fn a_diverging_run_fails_and_keeps_nothing_of_the_diverged_epoch() {
    let tmp = tempfile::tempdir().unwrap();
    let ds = write_washington_like(&tmp.path().join("data"), 30, 16).unwrap();
    let mut config = tiny_config(2);
    config.file.optimizer.learning_rate = 1e30;
    let out = tmp.path().join("run");
    let err = train_on(&config, &ds, &options(&out), &Device::flex().autodiff()).unwrap_err();
    let text = err.to_string();
    assert!(matches!(err, matmap_train::TrainError::Diverged { epoch: 1, .. }), "{text}");
    assert!(text.contains("cafn-tiny.toml") && text.contains("epoch 1"), "{text}");
    assert!(!out.join(BEST_DIR).exists() && !out.join(matmap_train::train::LAST_DIR).exists());
    let ckpt = out.join(matmap_train::train::EPOCH_CHECKPOINTS);
    assert_eq!(matmap_train::checkpointer::last_complete_epoch(&ckpt), None);
}

#[test]
fn a_damaged_crop_in_the_middle_of_a_run_fails_it_naming_the_file() {
    let tmp = tempfile::tempdir().unwrap();
    let ds = write_washington_like(&tmp.path().join("data"), 30, 16).unwrap();
    let victim = ds.samples[7].rgb.clone();
    let bytes = std::fs::read(&victim).unwrap();
    std::fs::write(&victim, &bytes[..bytes.len() / 3]).unwrap();
    let out = tmp.path().join("run");
    let err =
        train_on(&tiny_config(1), &ds, &options(&out), &Device::flex().autodiff()).unwrap_err().to_string();
    let name = victim.file_name().unwrap().to_string_lossy().into_owned();
    assert!(err.contains(&name), "{err}");
    assert!(!out.join(BEST_DIR).exists() && !out.join("manifest.json").exists());
    // Nothing of the interrupted epoch counts as trained.
    let ckpt = out.join(matmap_train::train::EPOCH_CHECKPOINTS);
    assert_eq!(matmap_train::checkpointer::last_complete_epoch(&ckpt), None);
}
