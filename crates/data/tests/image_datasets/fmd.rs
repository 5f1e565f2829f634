use std::path::Path;

use image::GenericImageView;
use matmap_data::fmd::{self, FmdOptions};
use matmap_data::inspect::{DatasetFormat, InspectOptions, inspect_with};
use matmap_data::materials;
use matmap_data::taxonomy::{Material, MaterialMap};

use crate::fixtures;

const CLASSES: [&str; 4] = ["fabric", "foliage", "metal", "water"];

#[test]
fn globs_names_skips_stray_files_and_drops_unmapped() {
    let dir = tempfile::tempdir().unwrap();
    fixtures::fmd(dir.path(), &CLASSES, 3);
    let f = fmd::load(dir.path(), &materials::embedded("fmd").unwrap(), &FmdOptions::default()).unwrap();
    assert_eq!(f.dataset.samples.len(), 12);
    assert_eq!(f.dataset.material_counts()[&Material::Cloth], 6);
    assert_eq!(f.dataset.material_counts()[&Material::Metal], 6);
    // foliage close-ups are `_final_`: globbed, so all six foliage images are found (then dropped).
    assert_eq!(f.category_counts["foliage"], 6);
    assert_eq!(f.dataset.skipped["unmapped category: foliage"], 6);
    assert_eq!(f.dataset.skipped["unmapped category: water"], 6);
    assert_eq!(f.dataset.skipped["non-image file (*.db)"], 4);
    assert_eq!(f.dataset.skipped["non-image file (*.m)"], 1);
    assert_eq!(f.dataset.skipped["non-image file (*.asv)"], 1);
    assert_eq!(f.dataset.skipped_total(), 18);
    for s in &f.dataset.samples {
        let mask = s.mask.as_ref().unwrap();
        assert_eq!(mask.file_name(), s.rgb.file_name());
        assert!(mask.starts_with(dir.path().join("mask")));
    }
}

#[test]
fn foliage_final_names_load_when_mapped() {
    let dir = tempfile::tempdir().unwrap();
    fixtures::fmd(dir.path(), &CLASSES, 2);
    let map = MaterialMap::from_toml_str("[map]\nfoliage = \"paper\"\n", Path::new("m.toml")).unwrap();
    let f = fmd::load(dir.path(), &map, &FmdOptions::default()).unwrap();
    let names: Vec<String> =
        f.dataset.samples.iter().map(|s| s.rgb.file_name().unwrap().to_string_lossy().into_owned()).collect();
    assert_eq!(
        names,
        [
            "foliage_final_001_new.jpg",
            "foliage_final_002_new.jpg",
            "foliage_object_001_new.jpg",
            "foliage_object_002_new.jpg"
        ]
    );
    assert!(f.dataset.samples.iter().all(|s| s.material == Material::Paper));
}

/// FMD's masks are JPEGs: the decoded values ring around the edges; thresholding restores 0/255.
#[test]
fn jpeg_masks_with_ringing_are_thresholded() {
    let dir = tempfile::tempdir().unwrap();
    fixtures::fmd(dir.path(), &["metal"], 1);
    let f = fmd::load(dir.path(), &materials::embedded("fmd").unwrap(), &FmdOptions::default()).unwrap();
    let s = &f.dataset.samples[0];
    let raw = image::open(s.mask.as_ref().unwrap()).unwrap().to_luma8();
    assert!(raw.pixels().any(|p| p[0] != 0 && p[0] != 255), "fixture JPEG should ring");
    let m = fmd::read_mask(s).unwrap();
    assert_eq!(m.dimensions(), (32, 32));
    let truth = fixtures::block_mask(32, 32);
    assert!(m.pixels().all(|p| p[0] == 0 || p[0] == 255));
    assert_eq!(m, truth);
}

#[test]
fn missing_masks_are_skipped_or_optional_and_size_mismatch_is_an_error() {
    let dir = tempfile::tempdir().unwrap();
    fixtures::fmd(dir.path(), &["metal"], 2);
    std::fs::remove_file(dir.path().join("mask/metal/metal_object_002_new.jpg")).unwrap();
    let map = materials::embedded("fmd").unwrap();
    let f = fmd::load(dir.path(), &map, &FmdOptions::default()).unwrap();
    assert_eq!(f.dataset.samples.len(), 3);
    assert_eq!(f.dataset.skipped["image without mask"], 1);
    let lax = FmdOptions { require_masks: false, ..Default::default() };
    let f = fmd::load(dir.path(), &map, &lax).unwrap();
    assert_eq!(f.dataset.samples.len(), 4);
    assert_eq!(f.dataset.samples.iter().filter(|s| s.mask.is_none()).count(), 1);
    let err = fmd::read_mask(f.dataset.samples.iter().find(|s| s.mask.is_none()).unwrap()).unwrap_err();
    assert!(err.to_string().contains("metal_object_002_new.jpg"), "{err}");

    let bad = dir.path().join("mask/metal/metal_moderate_001_new.jpg");
    fixtures::gray_jpeg(&bad, &fixtures::block_mask(30, 32));
    let err = fmd::load(dir.path(), &map, &FmdOptions::default()).unwrap_err().to_string();
    assert!(err.contains("mask/metal/metal_moderate_001_new.jpg") && err.contains("30x32"), "{err}");
}

#[test]
fn empty_class_folder_is_an_error() {
    let dir = tempfile::tempdir().unwrap();
    fixtures::fmd(dir.path(), &["metal", "glass"], 1);
    for e in std::fs::read_dir(dir.path().join("image/glass")).unwrap() {
        std::fs::remove_file(e.unwrap().path()).unwrap();
    }
    let err = fmd::load(dir.path(), &materials::embedded("fmd").unwrap(), &FmdOptions::default())
        .unwrap_err()
        .to_string();
    assert!(err.contains("image/glass") && err.contains("no images"), "{err}");
}

#[test]
fn half_split_and_kfold_are_per_class_and_seeded() {
    let dir = tempfile::tempdir().unwrap();
    fixtures::fmd(dir.path(), &["fabric", "metal", "glass"], 5);
    let f = fmd::load(dir.path(), &materials::embedded("fmd").unwrap(), &FmdOptions::default()).unwrap();
    let ds = &f.dataset;
    let h = fmd::half_split(ds, 7).unwrap();
    for cat in ["fabric", "metal", "glass"] {
        let n = |idx: &[usize]| idx.iter().filter(|&&i| ds.samples[i].category == cat).count();
        assert_eq!((n(&h.train), n(&h.test)), (5, 5), "{cat}");
    }
    assert_eq!(h, fmd::half_split(ds, 7).unwrap());
    assert_ne!(h.test, fmd::half_split(ds, 8).unwrap().test);
    let folds = fmd::kfold(ds, 10, 3).unwrap();
    assert_eq!(folds.len(), 10);
    assert!(folds.iter().all(|s| s.test.len() == 3 && s.train.len() == 27));
}

#[test]
fn inspect_reports_fmd() {
    let dir = tempfile::tempdir().unwrap();
    fixtures::fmd(dir.path(), &CLASSES, 2);
    let r = inspect_with(dir.path(), None, &InspectOptions::default()).unwrap();
    assert_eq!(r.format, Some(DatasetFormat::Fmd));
    let json = serde_json::to_value(&r).unwrap();
    assert_eq!(json["categories"]["foliage"], 4);
    assert_eq!(json["materials"]["metal"], 4);
    assert_eq!(json["splits"]["half (seed 0)/test"], 4);
    assert_eq!(json["image_sizes"]["32x32"], 8);
    assert_eq!(json["skipped"], 14);
}

#[test]
fn a_truncated_image_is_an_error_naming_it_in_inspect() {
    let dir = tempfile::tempdir().unwrap();
    fixtures::fmd(dir.path(), &["metal"], 1);
    let p = dir.path().join("image/metal/metal_object_001_new.jpg");
    std::fs::write(&p, &std::fs::read(&p).unwrap()[..8]).unwrap();
    let opts = InspectOptions::default();
    let err = inspect_with(dir.path(), Some(DatasetFormat::Fmd), &opts).unwrap_err().to_string();
    assert!(err.contains("metal_object_001_new.jpg"), "{err}");
    // Sanity: the fixture itself decodes when intact.
    let ok = dir.path().join("image/metal/metal_moderate_001_new.jpg");
    assert_eq!(image::open(ok).unwrap().dimensions(), (32, 32));
}
