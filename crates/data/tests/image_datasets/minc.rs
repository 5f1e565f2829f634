use std::path::Path;

use matmap_data::inspect::{DatasetFormat, InspectOptions, inspect_with};
use matmap_data::materials;
use matmap_data::minc;
use matmap_data::taxonomy::{Material, MaterialMap};

use crate::fixtures;

/// Category order deliberately not alphabetical: one public loader lists wallpaper after wood.
const CATS: [&str; 5] = ["wood", "fabric", "wallpaper", "brick", "glass"];

fn map() -> MaterialMap {
    materials::embedded("minc").unwrap()
}

#[test]
fn reads_categories_in_file_order_maps_and_counts_dropped() {
    let dir = tempfile::tempdir().unwrap();
    fixtures::minc(dir.path(), &CATS, 10);
    std::fs::write(dir.path().join("images/wood/.DS_Store"), b"x").unwrap();
    let m = minc::load(dir.path(), &map()).unwrap();
    assert_eq!(m.categories, CATS);
    // Samples follow categories.txt order: wood first, then fabric, then glass.
    let order: Vec<&str> = m.dataset.samples.iter().map(|s| s.category.as_str()).collect();
    assert_eq!(order.first(), Some(&"wood"));
    assert_eq!(order.last(), Some(&"glass"));
    assert_eq!(m.dataset.samples.len(), 30);
    let counts = m.dataset.material_counts();
    assert_eq!(counts[&Material::Wood], 10);
    assert_eq!(counts[&Material::Cloth], 10);
    assert_eq!(counts[&Material::Glass], 10);
    assert_eq!(m.dataset.skipped["unmapped category: brick"], 10);
    assert_eq!(m.dataset.skipped["unmapped category: wallpaper"], 10);
    assert_eq!(m.dataset.skipped["not a JPEG in images/<category>/ (.DS_Store)"], 1);
    assert_eq!(m.dataset.skipped_total(), 21);
    assert_eq!(m.category_counts["brick"], 10);
    assert_eq!(m.splits.len(), 5);
    for (k, s) in m.splits.iter().enumerate() {
        // 10 per category: 2 test, 2 validate, 6 train; 3 mapped categories.
        assert_eq!((s.train.len(), s.validate.len(), s.test.len()), (18, 6, 6), "split {}", k + 1);
        for &i in &s.test {
            let name = m.dataset.samples[i].rgb.file_name().unwrap().to_string_lossy().into_owned();
            let j: usize = name[name.len() - 10..name.len() - 4].parse().unwrap();
            assert_eq!((j - 1 + k + 1) % 5, 0, "{name} in test{}", k + 1);
        }
    }
}

#[test]
fn missing_split_file_is_an_error_naming_it() {
    let dir = tempfile::tempdir().unwrap();
    fixtures::minc(dir.path(), &CATS, 5);
    std::fs::remove_file(dir.path().join("labels/validate3.txt")).unwrap();
    let err = minc::load(dir.path(), &map()).unwrap_err().to_string();
    assert!(err.contains("labels/validate3.txt"), "{err}");
}

fn append(p: &Path, line: &str) {
    let mut t = std::fs::read_to_string(p).unwrap();
    t += line;
    std::fs::write(p, t).unwrap();
}

#[test]
fn bad_split_lines_name_file_and_line() {
    let dir = tempfile::tempdir().unwrap();
    fixtures::minc(dir.path(), &CATS, 5);
    let test2 = dir.path().join("labels/test2.txt");
    let lines = std::fs::read_to_string(&test2).unwrap().lines().count();
    append(&test2, "images/glass/glass_000099.jpg\n");
    let err = minc::load(dir.path(), &map()).unwrap_err().to_string();
    assert!(err.contains("test2.txt") && err.contains(&format!("line {}", lines + 1)), "{err}");
    assert!(err.contains("does not exist"), "{err}");

    fixtures::minc(dir.path(), &CATS, 5);
    append(&dir.path().join("labels/train4.txt"), "images/sky/sky_000001.jpg\n");
    let err = minc::load(dir.path(), &map()).unwrap_err().to_string();
    assert!(err.contains("train4.txt") && err.contains("`sky`") && err.contains("categories.txt"), "{err}");

    fixtures::minc(dir.path(), &CATS, 5);
    append(&dir.path().join("labels/test1.txt"), "images/wood/wood_000002.jpg\n");
    let err = minc::load(dir.path(), &map()).unwrap_err().to_string();
    assert!(err.contains("test1.txt") && err.contains("already listed"), "{err}");
}

#[test]
fn empty_category_folder_and_bad_categories_file_are_errors() {
    let dir = tempfile::tempdir().unwrap();
    fixtures::minc(dir.path(), &CATS, 5);
    let glass = dir.path().join("images/glass");
    std::fs::remove_dir_all(&glass).unwrap();
    std::fs::create_dir(&glass).unwrap();
    let err = minc::load(dir.path(), &map()).unwrap_err().to_string();
    assert!(err.contains("images/glass") && err.contains("no .jpg"), "{err}");

    std::fs::write(dir.path().join("categories.txt"), "wood\nfabric\nwood\n").unwrap();
    let err = minc::load(dir.path(), &map()).unwrap_err().to_string();
    assert!(err.contains("categories.txt") && err.contains("line 3"), "{err}");
    std::fs::write(dir.path().join("categories.txt"), "\n\n").unwrap();
    let err = minc::load(dir.path(), &map()).unwrap_err().to_string();
    assert!(err.contains("categories.txt") && err.contains("no categories"), "{err}");
}

#[test]
fn a_map_that_maps_nothing_is_an_error() {
    let dir = tempfile::tempdir().unwrap();
    fixtures::minc(dir.path(), &CATS, 5);
    let none =
        MaterialMap::from_toml_str("dataset = \"x\"\n[map]\nwood = \"none\"\n", Path::new("x.toml")).unwrap();
    let err = minc::load(dir.path(), &none).unwrap_err().to_string();
    assert!(err.contains("maps none"), "{err}");
}

#[test]
fn inspect_reports_categories_materials_splits_and_sizes() {
    let dir = tempfile::tempdir().unwrap();
    fixtures::minc(dir.path(), &CATS, 10);
    let opts = InspectOptions { max_headers: 7, ..Default::default() };
    let r = inspect_with(dir.path(), None, &opts).unwrap();
    assert_eq!(r.format, Some(DatasetFormat::Minc));
    let json = serde_json::to_value(&r).unwrap();
    assert_eq!(json["categories"]["brick"], 10);
    assert_eq!(json["materials"]["cloth"], 10);
    assert!(json["materials"].get("cardboard").is_none());
    assert_eq!(json["splits"]["train1"], 18);
    assert_eq!(json["splits"]["validate5"], 6);
    assert_eq!(json["splits"]["test3"], 6);
    assert_eq!(json["skipped"], 20);
    assert_eq!(json["skipped_reasons"]["unmapped category: wallpaper"], 10);
    assert_eq!(json["image_sizes"]["12x12"], 7);
    // The text form names the map it used.
    assert!(r.to_string().contains("materials (map: "), "{r}");
}
