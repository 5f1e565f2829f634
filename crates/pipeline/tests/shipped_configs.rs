//! Every config file shipped under `configs/` loads through its own typed loader, bases and
//! overlays alike (an overlay that names a missing base, or sets a key its type does not have,
//! fails here), and the overlays hold what they say they change.

use std::path::{Path, PathBuf};

use matmap_data::config_file::{Overrides, read_layered};
use matmap_data::crops::CropConfig;
use matmap_mapping::MappingConfig;
use matmap_model::MaterialModelConfig;
use matmap_model::yolo::YoloConfig;
use matmap_pipeline::demo::DemoConfig;
use matmap_slam::SlamConfig;
use matmap_synth::SynthConfig;
use matmap_train::TrainConfig;
use matmap_train::detector::{DETECTION_TASK, DetectorTrainConfig, task_of};

fn configs() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../configs")
}

fn toml_files(dir: &Path) -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .collect();
    v.sort();
    v
}

#[test]
fn every_shipped_config_loads() {
    let root = configs();
    let mut loaded = 0;
    for p in toml_files(&root.join("synth")) {
        // The catalogue is not a world: it lists materials and classes for every world.
        if !p.ends_with("catalogue.toml") {
            SynthConfig::load(&p).unwrap_or_else(|e| panic!("{e}"));
            loaded += 1;
        }
    }
    for p in [root.join("demo/synth.toml"), root.join("demo/ci-synth.toml")] {
        SynthConfig::load(&p).unwrap_or_else(|e| panic!("{e}"));
        loaded += 1;
    }
    for p in [root.join("demo/default.toml"), root.join("demo/ci.toml")] {
        DemoConfig::load(&p).unwrap_or_else(|e| panic!("{e}"));
        loaded += 1;
    }
    for p in [root.join("slam.toml"), root.join("slam-160x120.toml")] {
        SlamConfig::load(&p).unwrap_or_else(|e| panic!("{e}"));
        loaded += 1;
    }
    for p in toml_files(&root.join("mapping")) {
        MappingConfig::load(&p).unwrap_or_else(|e| panic!("{e}"));
        loaded += 1;
    }
    for p in toml_files(&root) {
        if p.file_name().unwrap().to_string_lossy().starts_with("crops") {
            CropConfig::load(&p).unwrap_or_else(|e| panic!("{e}"));
            loaded += 1;
        }
    }
    for p in toml_files(&root.join("model")) {
        if p.file_name().unwrap().to_string_lossy().starts_with("yolo") {
            YoloConfig::load(&p).unwrap_or_else(|e| panic!("{e}"));
        } else {
            MaterialModelConfig::load_toml(&p).unwrap_or_else(|e| panic!("{e}"));
        }
        loaded += 1;
    }
    for p in toml_files(&root.join("train")) {
        if task_of(&p).unwrap().as_deref() == Some(DETECTION_TASK) {
            DetectorTrainConfig::load(&p).unwrap_or_else(|e| panic!("{e}"));
        } else {
            TrainConfig::load(&p).unwrap_or_else(|e| panic!("{e}"));
        }
        loaded += 1;
    }
    assert!(loaded >= 28, "only {loaded} configs found under {}", root.display());
}

#[test]
fn overlays_change_only_what_they_name() {
    let root = configs();
    let base = SlamConfig::load(&root.join("slam.toml")).unwrap();
    let small = SlamConfig::load(&root.join("slam-160x120.toml")).unwrap();
    assert_eq!((small.orb.n_features, small.orb.n_levels), (400, 5));
    // A key the overlay does not set keeps the base's value.
    assert_eq!(small.orb.scale_factor, base.orb.scale_factor);
    assert_eq!(small.tracking.close_depth(), base.tracking.close_depth());

    let rgb = TrainConfig::load(&root.join("train/rgb-only-tiny.toml")).unwrap();
    let cafn = TrainConfig::load(&root.join("train/cafn-tiny.toml")).unwrap();
    assert_eq!(rgb.file.name, "rgb-only-tiny");
    assert_ne!(rgb.model.arch, cafn.model.arch);
    assert_eq!((rgb.file.epochs, rgb.crops.crop_size), (cafn.file.epochs, cafn.crops.crop_size));

    let (table, chain) = read_layered(&root.join("synth/loop-160x120.toml")).unwrap();
    assert_eq!(chain.len(), 3, "loop-160x120 → loop → default: {chain:?}");
    assert!(!table.contains_key("extends"));
}

#[test]
fn set_overrides_reach_the_files_a_config_names() {
    let root = configs();
    let set = Overrides::parse(&["epochs=2", "optimizer.learning_rate=0.5", "crops.crop_size=32"]).unwrap();
    let c = TrainConfig::load_with(&root.join("train/cafn-tiny.toml"), &set).unwrap();
    assert_eq!((c.file.epochs, c.file.optimizer.learning_rate, c.crops.crop_size), (2, 0.5, 32));
    let bad = Overrides::parse(&["optimizer.learning_rat=0.5"]).unwrap();
    let e = TrainConfig::load_with(&root.join("train/cafn-tiny.toml"), &bad).unwrap_err().to_string();
    assert!(e.contains("cafn-tiny.toml") && e.contains("learning_rat"), "{e}");
}
