//! End-to-end tests of the crop dataset and its Burn loader on generated files.

use std::collections::BTreeSet;

use burn::data::dataset::Dataset;
use burn::tensor::Device;

use super::fixture::write_washington_like;
use super::*;
use crate::sample::MaterialDataset;
use crate::taxonomy::Material;

fn small_config(encoding: DepthEncoding) -> CropConfig {
    let mut cfg = CropConfig { crop_size: 16, depth: encoding, ..CropConfig::default() };
    cfg.datasets.insert(
        "washington".into(),
        DatasetIo {
            depth_units_per_metre: Some(1000.0),
            mask_threshold: 0,
            focal_px: Some(570.3),
            principal_point: Some([320.0, 240.0]),
        },
    );
    cfg.loader = LoaderConfig { batch_size: 4, num_workers: 2, shuffle_seed: 5, augment_seed: 11 };
    cfg
}

fn fixture(count: usize) -> (tempfile::TempDir, MaterialDataset) {
    let dir = tempfile::tempdir().unwrap();
    let ds = write_washington_like(dir.path(), count, 12).unwrap();
    (dir, ds)
}

#[test]
fn loader_yields_every_item_once_with_shapes_and_labels() {
    let (_dir, ds) = fixture(20);
    let cfg = small_config(DepthEncoding::Hha { min_depth_m: 0.4, height_range_m: 1.0 });
    // A split that is not the identity, so positions and sample indices differ.
    let indices: Vec<usize> = (0..20).rev().collect();
    let dataset = CropDataset::new(&ds, &indices, &cfg, CropMode::Train).unwrap();
    let reference = dataset.clone();
    let device = Device::flex();
    let loader = crop_dataloader(dataset, &cfg.loader, &device);
    assert_eq!(loader.num_items(), 20);

    let mut orders = Vec::new();
    for epoch in 0..2u64 {
        let mut seen = Vec::new();
        for batch in loader.iter() {
            let batch = batch.unwrap();
            let n = batch.samples.len();
            assert_eq!(batch.rgb.dims(), [n, 3, 16, 16]);
            assert_eq!(batch.depth.dims(), [n, 3, 16, 16]);
            assert_eq!(batch.targets.dims(), [n]);
            let targets = batch.targets.clone().into_data().convert::<i64>().try_to_vec::<i64>().unwrap();
            let has_depth = batch.has_depth.clone().into_data().try_to_vec::<bool>().unwrap();
            assert!(has_depth.iter().all(|h| *h));
            let rgb = batch.rgb.clone().into_data().try_to_vec::<f32>().unwrap();
            let depth = batch.depth.clone().into_data().try_to_vec::<f32>().unwrap();
            for (row, (&sample, &target)) in batch.samples.iter().zip(&targets).enumerate() {
                assert_eq!(target as usize, sample % Material::NUM_CLASSES, "label of sample {sample}");
                assert_eq!(target as usize, ds.samples[sample].material.index() as usize);
                // The tensor row is exactly the item as augmented in this epoch.
                let position = indices.iter().position(|&i| i == sample).unwrap();
                let item = reference.load(position, epoch).unwrap();
                assert_eq!(&rgb[row * 768..(row + 1) * 768], item.crop.rgb.as_slice());
                assert_eq!(&depth[row * 768..(row + 1) * 768], item.crop.depth.as_slice());
            }
            seen.extend(batch.samples);
        }
        assert_eq!(seen.len(), 20);
        assert_eq!(seen.iter().copied().collect::<BTreeSet<_>>(), (0..20).collect::<BTreeSet<_>>());
        orders.push(seen);
    }
    assert_ne!(orders[0], orders[1], "shuffling should change the order between epochs");
}

#[test]
fn augmentation_epochs_are_reproducible() {
    let (_dir, ds) = fixture(3);
    let cfg = small_config(DepthEncoding::RawMetric { max_range_m: 4.0 });
    let train = CropDataset::new(&ds, &[0, 1, 2], &cfg, CropMode::Train).unwrap();
    let e0 = train.get(1).unwrap();
    let e1 = train.get(1).unwrap();
    assert_ne!(e0, e1, "a new epoch draws new augmentation");
    train.set_epoch(0);
    assert_eq!(train.get(1).unwrap(), e0);
    assert_eq!(train.load(1, 1).unwrap(), e1);
    // A different seed gives different augmentation of the same item and epoch.
    let mut other = cfg.clone();
    other.loader.augment_seed += 1;
    let other = CropDataset::new(&ds, &[0, 1, 2], &other, CropMode::Train).unwrap();
    assert_ne!(other.load(1, 0).unwrap(), e0);
    // Evaluation never augments.
    let eval = CropDataset::new(&ds, &[0, 1, 2], &cfg, CropMode::Eval).unwrap();
    assert_eq!(eval.get(1).unwrap(), eval.get(1).unwrap());
    assert_eq!(eval.load(1, 0).unwrap(), eval.load(1, 5).unwrap());
}

#[test]
fn rgb_only_datasets_get_zero_depth_and_the_flag() {
    let (_dir, mut ds) = fixture(5);
    ds.format = "minc".into();
    for s in &mut ds.samples {
        s.depth = None;
    }
    let cfg = small_config(DepthEncoding::MinMax);
    let dataset = CropDataset::new(&ds, &[0, 1, 2, 3, 4], &cfg, CropMode::Eval).unwrap();
    let loader =
        crop_dataloader(dataset, &LoaderConfig { num_workers: 0, ..cfg.loader.clone() }, &Device::flex());
    let batch = loader.iter().next().unwrap().unwrap();
    assert_eq!(batch.depth.dims(), [4, 1, 16, 16]);
    assert!(batch.has_depth.into_data().try_to_vec::<bool>().unwrap().iter().all(|h| !h));
    assert!(batch.depth.into_data().try_to_vec::<f32>().unwrap().iter().all(|v| *v == 0.0));
    // Eval keeps the split order.
    assert_eq!(batch.samples, vec![0, 1, 2, 3]);
}

#[test]
fn bad_samples_are_refused_up_front_naming_the_file() {
    let (_dir, ds) = fixture(4);
    let cfg = small_config(DepthEncoding::MinMax);
    let new = |ds: &MaterialDataset, idx: &[usize], cfg: &CropConfig| {
        CropDataset::new(ds, idx, cfg, CropMode::Train).unwrap_err().to_string()
    };

    let mut missing = ds.clone();
    std::fs::remove_file(missing.samples[2].depth.as_ref().unwrap()).unwrap();
    missing.samples[2].depth = Some(ds.samples[2].depth.clone().unwrap());
    let err = new(&missing, &[0, 1, 2, 3], &cfg);
    assert!(err.contains("depthcrop.png") && err.contains("_2_"), "{err}");

    let (_dir2, ds) = fixture(4);
    let mut wrong_size = ds.clone();
    wrong_size.samples[1].mask = ds.samples[0].mask.clone();
    wrong_size.samples[3].mask = ds.samples[0].mask.clone();
    let err = new(&wrong_size, &[0, 1, 2, 3], &cfg);
    assert!(
        err.contains("maskcrop.png") && err.contains("but its RGB crop") && err.contains("1 more"),
        "{err}"
    );

    let mut unlabeled = ds.clone();
    unlabeled.samples[0].material = Material::Unlabeled;
    assert!(new(&unlabeled, &[0], &cfg).contains("unlabeled"));

    assert!(new(&ds, &[], &cfg).contains("empty split"));
    assert!(new(&ds, &[0, 9], &cfg).contains("out of range"));
    let mut no_scale = cfg.clone();
    no_scale.datasets.clear();
    assert!(new(&ds, &[0], &no_scale).contains("depth_units_per_metre"));
}

#[test]
fn a_truncated_file_is_an_error_from_the_loader_not_a_panic() {
    let (_dir, ds) = fixture(8);
    let cfg = small_config(DepthEncoding::MinMax);
    let dataset = CropDataset::new(&ds, &(0..8).collect::<Vec<_>>(), &cfg, CropMode::Eval).unwrap();
    // Truncate after the up-front check: the header survives, the body does not.
    let victim = ds.samples[5].rgb.clone();
    let bytes = std::fs::read(&victim).unwrap();
    std::fs::write(&victim, &bytes[..bytes.len() * 2 / 3]).unwrap();
    let loader = crop_dataloader(dataset, &cfg.loader, &Device::flex());
    let errors: Vec<String> = loader.iter().filter_map(|b| b.err()).map(|e| e.to_string()).collect();
    assert!(!errors.is_empty());
    assert!(errors.iter().any(|e| e.contains("_5_crop.png")), "{errors:?}");
}

#[test]
fn rgb_d_and_rgb_only_datasets_compose_into_one_loader() {
    use burn::data::dataset::transform::ComposedDataset;
    let (_a, washington) = fixture(6);
    let (_b, mut minc) = fixture(6);
    minc.format = "minc".into();
    for s in &mut minc.samples {
        s.depth = None;
    }
    let cfg = small_config(DepthEncoding::Normals);
    let all: Vec<usize> = (0..6).collect();
    let a = CropDataset::new(&washington, &all, &cfg, CropMode::Train).unwrap();
    let b = CropDataset::new(&minc, &all, &cfg, CropMode::Train).unwrap();
    // Same sample index, different dataset: different augmentation streams.
    assert_ne!(a.load(0, 0).unwrap().crop.rgb, b.load(0, 0).unwrap().crop.rgb);
    let loader = crop_loader_over(ComposedDataset::new(vec![a, b]), &cfg.loader, true, &Device::flex());
    let (mut with, mut without) = (0, 0);
    for batch in loader.iter() {
        let batch = batch.unwrap();
        assert_eq!(batch.depth.dims()[1..], [3, 16, 16]);
        for h in batch.has_depth.into_data().try_to_vec::<bool>().unwrap() {
            if h { with += 1 } else { without += 1 }
        }
    }
    assert_eq!((with, without), (6, 6));
}
