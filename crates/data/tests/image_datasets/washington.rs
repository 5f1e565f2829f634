use std::path::Path;

use image::{DynamicImage, GrayImage, Luma};
use matmap_data::image_io::{Depth16, write_png};
use matmap_data::inspect::{DatasetFormat, InspectOptions, inspect_with};
use matmap_data::materials;
use matmap_data::taxonomy::Material;
use matmap_data::washington::cloud::DepthToCloud;
use matmap_data::washington::crop::{check_all, check_headers, load_crop};
use matmap_data::washington::{self, WashingtonOptions, read_loc, trials};

use crate::fixtures::{self, Group};

const CATS: [&str; 3] = ["apple", "coffee_mug", "rubber_eraser"];

fn map() -> matmap_data::taxonomy::MaterialMap {
    materials::embedded("washington").unwrap()
}

const TRIALS: &str = "******Trial 1******\napple_1\ncoffee_mug_2\nrubber_eraser_1\n\n\
                      ******TRIAL 2******\r\napple_2\r\ncoffee_mug_1\r\nrubber_eraser_2\r\n";

#[test]
fn loads_groups_skips_incomplete_and_unmapped_and_reads_loc() {
    let dir = tempfile::tempdir().unwrap();
    fixtures::washington(dir.path(), &CATS, 2, 3);
    // One incomplete group: no mask.
    let inst = dir.path().join("rgbd-dataset/coffee_mug/coffee_mug_1");
    std::fs::remove_file(inst.join("coffee_mug_1_2_3_maskcrop.png")).unwrap();
    std::fs::write(inst.join("notes.txt"), "stray").unwrap();
    let w = washington::load(dir.path(), &map(), &WashingtonOptions::default()).unwrap();
    let ds = &w.dataset;
    // 2 mapped categories × 2 instances × 3 videos × 3 frames, minus the incomplete group.
    assert_eq!(ds.samples.len(), 35);
    assert_eq!(ds.material_counts()[&Material::Ceramic], 17);
    assert_eq!(ds.material_counts()[&Material::Rubber], 18);
    assert_eq!(ds.skipped["incomplete frame group (no maskcrop.png)"], 1);
    assert_eq!(ds.skipped["unmapped category: apple"], 18);
    assert_eq!(ds.skipped["unrecognised entry in an instance folder"], 1);
    assert_eq!(ds.skipped_total(), 20);
    assert_eq!(w.category_counts["apple"], 18);
    assert_eq!(w.category_counts["coffee_mug"], 17);
    assert!(w.trials.is_empty() && w.trials_file.is_none());
    let s = &ds.samples[0];
    assert_eq!(s.instance.as_deref(), Some("coffee_mug_1"));
    assert_eq!((s.video, s.frame), (Some(1), Some(1)));
    assert_eq!(s.loc, Some([101, 51]));
    // Sorted by instance, video (1, 2, 4), frame.
    let keys: Vec<_> = ds.samples.iter().map(|s| (s.instance.clone().unwrap(), s.video, s.frame)).collect();
    let mut sorted = keys.clone();
    sorted.sort();
    assert_eq!(keys, sorted);
    assert!(ds.samples.iter().any(|s| s.video == Some(4)));
}

#[test]
fn bell_pepper_style_underscored_names_parse() {
    assert_eq!(
        washington::parse_file_name("bell_pepper_3", "bell_pepper_3_4_117_depthcrop.png"),
        Some((4, 117, 1))
    );
    assert_eq!(
        washington::parse_file_name("bell_pepper_3", "bell_pepper_3_4_117_loc.txt"),
        Some((4, 117, 3))
    );
    assert_eq!(washington::parse_file_name("bell_pepper_3", "bell_pepper_3_4_117_depth.png"), None);
    assert_eq!(washington::parse_file_name("bell_pepper_3", "bell_pepper_31_4_117_crop.png"), None);
    assert_eq!(washington::instance_number("bell_pepper", "bell_pepper_12"), Some(12));
    assert_eq!(washington::instance_number("bell_pepper", "bell_pepper_x"), None);
}

#[test]
fn every_fifth_frame_subsampling() {
    let dir = tempfile::tempdir().unwrap();
    fixtures::washington(dir.path(), &["sponge"], 1, 12);
    let w = washington::load(dir.path(), &map(), &WashingtonOptions::protocol()).unwrap();
    let frames: Vec<u32> =
        w.dataset.samples.iter().filter(|s| s.video == Some(2)).map(|s| s.frame.unwrap()).collect();
    assert_eq!(frames, [1, 6, 11]);
    assert_eq!(w.dataset.samples.len(), 9);
    assert_eq!(w.subsampled_out, 27);
    assert_eq!(w.dataset.skipped_total(), 0);
}

#[test]
fn trials_become_splits_and_headers_parse_case_insensitively() {
    let dir = tempfile::tempdir().unwrap();
    fixtures::washington(dir.path(), &CATS, 2, 2);
    fixtures::write(&dir.path().join("testinstance_ids.txt"), TRIALS);
    let w = washington::load(dir.path(), &map(), &WashingtonOptions::default()).unwrap();
    assert_eq!(w.trials.len(), 2);
    assert_eq!(w.trials[0].name, "trial 1");
    assert_eq!(w.trials[1].name, "trial 2");
    let ds = &w.dataset;
    for t in &w.trials {
        let test_inst: std::collections::BTreeSet<_> =
            t.test.iter().map(|&i| ds.samples[i].instance.clone().unwrap()).collect();
        let train_inst: std::collections::BTreeSet<_> =
            t.train.iter().map(|&i| ds.samples[i].instance.clone().unwrap()).collect();
        assert!(test_inst.is_disjoint(&train_inst));
        assert_eq!(t.test.len() + t.train.len(), ds.samples.len());
        assert_eq!(t.test.len(), 12, "{}", t.name);
    }
    let t1: Vec<_> = w.trials[0].test.iter().map(|&i| ds.samples[i].instance.clone().unwrap()).collect();
    assert!(t1.iter().all(|i| i == "coffee_mug_2" || i == "rubber_eraser_1"));
}

#[test]
fn trial_file_errors_name_file_and_line() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("testinstance_ids.txt");
    let case = |text: &str| {
        std::fs::write(&p, text).unwrap();
        trials::parse(&p).unwrap_err().to_string()
    };
    let e = case("apple_1\n******Trial 1******\napple_2\n");
    assert!(
        e.contains("testinstance_ids.txt") && e.contains("line 1") && e.contains("before the first"),
        "{e}"
    );
    let e = case("******Trial 1******\napple_1\n*****Trial 2*****\n");
    assert!(e.contains("line 3") && e.contains("not a trial header"), "{e}");
    let e = case("******Trial 1******\napple\n");
    assert!(e.contains("line 2") && e.contains("instance name"), "{e}");
    let e = case("******Trial 1******\n******Trial 2******\napple_1\n");
    assert!(e.contains("line 2") && e.contains("no instances"), "{e}");
    let e = case("******trial 1******\napple_1\n******Trial 1******\napple_2\n");
    assert!(e.contains("twice"), "{e}");
    let e = case("\n\n");
    assert!(e.contains("no trial headers"), "{e}");

    // A listed instance of a category that is present but has no such folder.
    fixtures::washington(dir.path(), &CATS, 2, 1);
    std::fs::write(&p, "******Trial 1******\napple_1\ncoffee_mug_7\n").unwrap();
    let e = washington::load(dir.path(), &map(), &WashingtonOptions::default()).unwrap_err().to_string();
    assert!(e.contains("testinstance_ids.txt") && e.contains("line 3") && e.contains("coffee_mug_7"), "{e}");
    // An instance of a category absent from the data (a partial download) is ignored.
    std::fs::write(&p, "******Trial 1******\nbanana_1\ncoffee_mug_1\n").unwrap();
    let w = washington::load(dir.path(), &map(), &WashingtonOptions::default()).unwrap();
    assert_eq!(w.trials[0].test.len(), 3);
}

#[test]
fn loc_txt_parsing() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("x_loc.txt");
    std::fs::write(&p, " 243 , 187 \r\n").unwrap();
    assert_eq!(read_loc(&p).unwrap(), [243, 187]);
    std::fs::write(&p, "243;187\n").unwrap();
    let e = read_loc(&p).unwrap_err().to_string();
    assert!(e.contains("x_loc.txt") && e.contains("243;187"), "{e}");
    // A malformed loc.txt fails the whole load, naming it.
    fixtures::washington(dir.path(), &["sponge"], 1, 1);
    let loc = dir.path().join("rgbd-dataset/sponge/sponge_1/sponge_1_2_1_loc.txt");
    std::fs::write(&loc, "").unwrap();
    let e = washington::load(dir.path(), &map(), &WashingtonOptions::default()).unwrap_err().to_string();
    assert!(e.contains("sponge_1_2_1_loc.txt"), "{e}");
}

fn one_group(dir: &Path) -> matmap_data::sample::MaterialSample {
    let inst = dir.join("rgbd-dataset/sponge/sponge_1");
    fixtures::mkdir(&inst);
    let g = Group {
        dir: &inst,
        instance: "sponge_1",
        video: 1,
        frame: 1,
        size: (5, 4),
        loc: (300, 200),
        skip: &[],
    };
    fixtures::washington_group(
        &g,
        |x, y| if x == 2 && y == 1 { 0 } else { 1000 + 100 * x as u16 + y as u16 },
    );
    let w = washington::load(dir, &map(), &WashingtonOptions::default()).unwrap();
    w.dataset.samples[0].clone()
}

#[test]
fn crop_reads_16_bit_depth_mask_and_back_projects_like_depth_to_cloud() {
    let dir = tempfile::tempdir().unwrap();
    let s = one_group(dir.path());
    let c = load_crop(&s).unwrap();
    let ds = washington::load(dir.path(), &map(), &WashingtonOptions::default()).unwrap().dataset;
    check_all(&ds).unwrap();
    assert_eq!(c.rgb.dimensions(), (5, 4));
    assert_eq!(c.depth.get_pixel(3, 2)[0], 1302);
    assert_eq!(c.mask.get_pixel(0, 0)[0], 0);
    assert_eq!(c.mask.get_pixel(1, 0)[0], 255);
    assert_eq!(c.loc, [300, 200]);
    assert_eq!(c.depth_metres()[2 * 5 + 3], 1.302);
    assert_eq!(check_headers(&s).unwrap(), (5, 4));
    let cloud = DepthToCloud::default().cloud(&c.depth, c.loc);
    assert_eq!(cloud.len(), 20);
    // Pixel col 3, row 2 → MATLAB (u, v) = (4, 3): X = (4 + 300 − 1 − 320)·1.302/570.3.
    let p = cloud[2 * 5 + 3];
    let z = 1.302f64;
    assert!((p[0] as f64 - (-17.0 * z / 570.3)).abs() < 1e-6, "{p:?}");
    assert!((p[1] as f64 - (-38.0 * z / 570.3)).abs() < 1e-6, "{p:?}");
    assert!((p[2] as f64 - z).abs() < 1e-6);
    // Missing depth → NaN, as depthToCloud.m.
    assert!(cloud[5 + 2].iter().all(|v| v.is_nan()));
    // An uncropped frame (topleft [1 1]) has its principal point at MATLAB pixel (320, 240),
    // i.e. 0-based column 319, row 239; one pixel right is 1 px off-axis.
    let d = Depth16::from_pixel(640, 480, Luma([2000]));
    let full = DepthToCloud::default().cloud(&d, [1, 1]);
    assert_eq!(full[239 * 640 + 319], [0.0, 0.0, 2.0]);
    assert_eq!(full[239 * 640 + 320], [(2.0f64 / 570.3) as f32, 0.0, 2.0]);
}

#[test]
fn bad_crops_are_errors_naming_the_file() {
    let dir = tempfile::tempdir().unwrap();
    let s = one_group(dir.path());
    let depth = s.depth.clone().unwrap();
    // 8-bit depth crop.
    write_png(&depth, &DynamicImage::ImageLuma8(GrayImage::new(5, 4))).unwrap();
    let e = load_crop(&s).unwrap_err().to_string();
    assert!(e.contains("depthcrop.png") && e.contains("16-bit"), "{e}");
    // Depth of another size than the RGB crop.
    write_png(&depth, &DynamicImage::ImageLuma16(Depth16::new(6, 4))).unwrap();
    let e = load_crop(&s).unwrap_err().to_string();
    assert!(e.contains("depthcrop.png") && e.contains("6x4") && e.contains("5x4"), "{e}");
    let e = check_headers(&s).unwrap_err().to_string();
    assert!(e.contains("depthcrop.png") && e.contains("6x4"), "{e}");
    let ds = washington::load(dir.path(), &map(), &WashingtonOptions::default()).unwrap().dataset;
    let e = check_all(&ds).unwrap_err().to_string();
    assert!(e.contains("sponge_1_1_1_depthcrop.png"), "{e}");
    // Truncated RGB PNG.
    write_png(&depth, &DynamicImage::ImageLuma16(Depth16::new(5, 4))).unwrap();
    let bytes = std::fs::read(&s.rgb).unwrap();
    std::fs::write(&s.rgb, &bytes[..bytes.len() - 20]).unwrap();
    let e = load_crop(&s).unwrap_err().to_string();
    assert!(e.contains("sponge_1_1_1_crop.png"), "{e}");
}

#[test]
fn empty_category_folder_is_an_error() {
    let dir = tempfile::tempdir().unwrap();
    fixtures::washington(dir.path(), &["sponge"], 1, 1);
    fixtures::mkdir(&dir.path().join("rgbd-dataset/comb"));
    let e = washington::load(dir.path(), &map(), &WashingtonOptions::default()).unwrap_err().to_string();
    assert!(e.contains("rgbd-dataset/comb") && e.contains("no `comb_<n>`"), "{e}");
}

#[test]
fn inspect_reports_trials_sizes_and_depth_statistics() {
    let dir = tempfile::tempdir().unwrap();
    fixtures::washington(dir.path(), &CATS, 2, 2);
    fixtures::write(&dir.path().join("testinstance_ids.txt"), TRIALS);
    let high = dir.path().join("high.toml");
    std::fs::write(&high, include_str!("../../../../configs/materials/washington-high.toml")).unwrap();
    let opts = InspectOptions { materials: Some(high), ..Default::default() };
    let r = inspect_with(dir.path(), None, &opts).unwrap();
    assert_eq!(r.format, Some(DatasetFormat::Washington));
    let json = serde_json::to_value(&r).unwrap();
    assert_eq!(json["categories"]["apple"], 12);
    assert_eq!(json["materials"]["ceramic"], 12);
    assert_eq!(json["splits"]["trial 2/test"], 12);
    assert_eq!(json["splits"]["trial 2/train"], 12);
    assert_eq!(json["image_sizes"]["4x3"], 24);
    let d = &r.depth_stats.as_ref().unwrap();
    // Fixture depth 800 + x + 10·y mm on 4×3 crops with (0, 0) missing.
    assert_eq!((d.min_m, d.max_m), (0.801, 0.823));
    assert!((d.invalid_fraction - 1.0 / 12.0).abs() < 1e-12);
    assert_eq!(d.frames_read, 24);
    assert!(json["materials_source"].as_str().unwrap().ends_with("high.toml"));

    // Without --materials the dataset's own materials.toml applies, as it does for training.
    std::fs::rename(dir.path().join("high.toml"), dir.path().join("materials.toml")).unwrap();
    let own =
        serde_json::to_value(inspect_with(dir.path(), None, &InspectOptions::default()).unwrap()).unwrap();
    assert_eq!(own["materials"], json["materials"]);
    assert!(
        own["materials_source"].as_str().unwrap().ends_with("materials.toml"),
        "{}",
        own["materials_source"]
    );
}

#[test]
fn inspect_detects_the_rgbd_dataset_folder_itself_and_finds_trials_beside_it() {
    let dir = tempfile::tempdir().unwrap();
    fixtures::washington(dir.path(), &["sponge", "comb"], 2, 1);
    fixtures::write(&dir.path().join("testinstance_ids.txt"), "******Trial 1******\nsponge_2\ncomb_1\n");
    let inner = dir.path().join("rgbd-dataset");
    // A material table inside the data folder is used, and is not taken for a category.
    fixtures::write(&inner.join("configs/materials/washington.toml"), "[map]\nsponge = \"sponge\"\n");
    let r = inspect_with(&inner, None, &InspectOptions::default()).unwrap();
    assert!(
        r.materials_source.as_deref().unwrap().ends_with("rgbd-dataset/configs/materials/washington.toml")
    );
    assert_eq!(r.materials.as_ref().unwrap().len(), 1, "comb is unmapped by that table");
    assert_eq!(r.skipped_reasons.as_ref().unwrap()["unmapped category: comb"], 6);
    assert_eq!(r.format, Some(DatasetFormat::Washington));
    let splits = r.splits.unwrap();
    assert_eq!(splits["trial 1/test"], 3);
    assert_eq!(splits["trial 1/train"], 3);
    assert_eq!(r.categories.unwrap()["comb"], 6);
}
