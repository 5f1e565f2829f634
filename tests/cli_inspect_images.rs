//! `matmap data inspect` on image-dataset folders: one JSON document on stdout, `--materials`,
//! and a non-zero exit with one error naming the file on bad input.

use std::path::Path;
use std::process::Command;

use image::{DynamicImage, GrayImage, ImageBuffer, Luma, RgbImage};

fn png(path: &Path, img: DynamicImage) {
    std::fs::create_dir_all(path.parent().unwrap()).unwrap();
    img.save_with_format(path, image::ImageFormat::Png).unwrap();
}

/// Two Washington frame groups per instance, 6×4 crops, in `rgbd-dataset/`.
fn washington(root: &Path, cats: &[&str]) {
    for cat in cats {
        let dir = root.join("rgbd-dataset").join(cat).join(format!("{cat}_1"));
        for frame in 1..=2 {
            let stem = dir.join(format!("{cat}_1_1_{frame}"));
            let f = |k: &str| Path::new(&format!("{}_{k}", stem.display())).to_path_buf();
            png(&f("crop.png"), DynamicImage::ImageRgb8(RgbImage::new(6, 4)));
            png(
                &f("depthcrop.png"),
                DynamicImage::ImageLuma16(ImageBuffer::from_pixel(6, 4, Luma([900u16]))),
            );
            png(&f("maskcrop.png"), DynamicImage::ImageLuma8(GrayImage::from_pixel(6, 4, Luma([255]))));
            std::fs::write(f("loc.txt"), "10,20\n").unwrap();
        }
    }
}

fn matmap(args: &[&str], cwd: &Path) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_matmap")).args(args).current_dir(cwd).output().unwrap()
}

#[test]
fn inspect_json_uses_the_embedded_or_given_material_table() {
    let dir = tempfile::tempdir().unwrap();
    let data = dir.path().join("wash");
    washington(&data, &["sponge", "ball", "apple"]);
    let path = data.to_str().unwrap();
    // Run from an empty folder: the embedded table is used.
    let out = matmap(&["data", "inspect", path, "--json"], dir.path());
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("stdout is one JSON document");
    assert_eq!(v["format"], "washington");
    assert_eq!(v["materials"]["sponge"], 2);
    assert_eq!(v["materials"]["rubber"], 2);
    assert_eq!(v["skipped_reasons"]["unmapped category: apple"], 2);
    assert_eq!(v["depth_stats"]["min_m"], 0.9);

    let table = dir.path().join("high.toml");
    std::fs::write(&table, "[map]\nsponge = \"sponge\"\nball = \"none\"\n").unwrap();
    let out =
        matmap(&["data", "inspect", path, "--json", "--materials", table.to_str().unwrap()], dir.path());
    assert!(out.status.success());
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert!(v["materials"].get("rubber").is_none());
    assert_eq!(v["skipped"], 4);
}

#[test]
fn inspect_of_a_bad_depth_crop_fails_naming_it() {
    let dir = tempfile::tempdir().unwrap();
    let data = dir.path().join("wash");
    washington(&data, &["sponge"]);
    let bad = data.join("rgbd-dataset/sponge/sponge_1/sponge_1_1_2_depthcrop.png");
    png(&bad, DynamicImage::ImageLuma8(GrayImage::new(6, 4)));
    let out = matmap(&["data", "inspect", data.to_str().unwrap(), "--json"], dir.path());
    assert!(!out.status.success());
    assert!(out.stdout.is_empty());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("sponge_1_1_2_depthcrop.png") && err.contains("16-bit"), "{err}");
}
