//! End to end: `matmap demo` on the micro config `configs/demo/ci.toml` (two crop rooms, a 1 s
//! test sequence, one epoch, two folds): summary.md with its tables, the top-down PNG and the map
//! folder exist and parse; a rerun reuses every finished stage and redoes only the missing ones.

use std::path::Path;
use std::process::{Command, Output};

use matmap_data::trajectory::read_trajectory;
use matmap_mapping::ply::read_ply;

const CI_CONFIG: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/configs/demo/ci.toml");

/// Runs in `cwd` without `ORT_DYLIB_PATH`, so the ONNX check is skipped deterministically.
fn demo(cwd: &Path, out: &Path, config: &str) -> Output {
    demo_with(cwd, out, config, &[])
}

fn demo_with(cwd: &Path, out: &Path, config: &str, extra: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_matmap"))
        .current_dir(cwd)
        .env_remove("ORT_DYLIB_PATH")
        .args(["demo", "--config", config, "--out"])
        .arg(out)
        .args(extra)
        .output()
        .unwrap()
}

#[test]
fn demo_runs_every_stage_writes_summary_png_and_map_and_resumes() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("demo");
    let o = demo(dir.path(), &out, CI_CONFIG);
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{stderr}");
    for n in 1..=7 {
        assert!(stderr.contains(&format!("[{n}/7]")), "stage {n} reported: {stderr}");
    }

    let summary = std::fs::read_to_string(out.join("summary.md")).unwrap();
    for needle in [
        "## Material classifier",
        // The micro config's classifier (cafn-tiny.toml) keeps its epoch by validation accuracy.
        "(best validation accuracy)",
        "| Material |",
        "| Overall accuracy |",
        "## Trajectory",
        "| pipeline | Slam | Checkpoints |",
        "| gt-poses-gt-boxes | GroundTruth | GroundTruth |",
        "mean IoU",
        "## Per-keyframe profile",
        "| voxm |",
        "165.87",
        "ONNX Runtime check skipped",
        "![top-down map](topdown.png)",
        // The copy in map/ is a complete map folder: the picture is drawn aligned to the room.
        "from above in the ground truth (z up) frame",
    ] {
        assert!(summary.contains(needle), "summary.md lacks `{needle}`:\n{summary}");
    }
    // Ground-truth poses give a zero trajectory error: the ATE cell of that row is 0.0000.
    let gt_row = summary.lines().find(|l| l.starts_with("| gt-poses-gt-boxes | GroundTruth")).unwrap();
    assert!(gt_row.contains("| 0.0000 |"), "{gt_row}");

    let png = image::open(out.join("topdown.png")).unwrap().to_rgb8();
    assert!(png.width() >= 200 && png.height() > 16, "{}x{}", png.width(), png.height());
    let white = png.pixels().filter(|p| p.0 == [255, 255, 255]).count();
    assert!(white < png.pixels().len(), "the picture has drawn points");

    let map = out.join("map");
    let cloud = read_ply(&map.join("map.ply")).unwrap();
    assert!(!cloud.points.is_empty());
    let objects: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(map.join("objects.json")).unwrap()).unwrap();
    assert!(objects.is_array());
    assert!(!read_trajectory(&map.join("trajectory.txt")).unwrap().is_empty());
    let profile: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(map.join("profile.json")).unwrap()).unwrap();
    assert!(profile["total"]["mean"].as_f64().is_some(), "{profile}");
    assert!(out.join("cv/report.md").is_file() && out.join("cv/confusion.png").is_file());
    assert!(out.join("export/classifier.onnx").is_file());
    assert!(out.join("classifier/tensorboard").is_dir() && out.join("detector/tensorboard").is_dir());

    // An interrupted demo: the maps and summary records are gone; the rerun reuses the rest.
    let record = out.join("stages/world.json");
    let before = std::fs::read_to_string(&record).unwrap();
    std::fs::remove_file(out.join("stages/maps.json")).unwrap();
    std::fs::remove_file(out.join("stages/summary.json")).unwrap();
    let o = demo(dir.path(), &out, CI_CONFIG);
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{stderr}");
    assert_eq!(stderr.matches("done earlier, reused").count(), 5, "{stderr}");
    assert!(stderr.contains("[6/7] map the held-out sequence and evaluate ..."), "{stderr}");
    assert_eq!(std::fs::read_to_string(&record).unwrap(), before);
    assert!(out.join("summary.md").is_file());
    assert!(std::fs::read_to_string(out.join("summary.md")).unwrap().contains("instance-disjoint folds"));

    // Without cross-validation the stage is skipped and the summary says so.
    std::fs::remove_file(out.join("stages/summary.json")).unwrap();
    let o = demo_with(dir.path(), &out, CI_CONFIG, &["--set", "classifier.folds=0"]);
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{stderr}");
    assert!(stderr.contains("[4/7] cross-validate the classifier: skipped"), "{stderr}");
    let summary = std::fs::read_to_string(out.join("summary.md")).unwrap();
    assert!(
        summary.contains("Cross-validation not run") && !summary.contains("instance-disjoint folds"),
        "{summary}"
    );
}

#[test]
fn demo_refuses_a_single_fold_naming_the_config() {
    let dir = tempfile::tempdir().unwrap();
    let o = demo_with(dir.path(), &dir.path().join("demo"), CI_CONFIG, &["--set", "classifier.folds=1"]);
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success());
    assert!(stderr.contains("ci.toml") && stderr.contains("classifier.folds must be 0"), "{stderr}");
    assert!(!dir.path().join("demo").exists(), "nothing written");
}

#[test]
fn a_bad_demo_config_is_one_error_naming_the_file() {
    let dir = tempfile::tempdir().unwrap();
    let bad = dir.path().join("bad.toml");
    // An overlay of the micro config that breaks one of its values.
    std::fs::write(&bad, format!("extends = {CI_CONFIG:?}\ntest_seed = 0\n")).unwrap();
    let o = demo(dir.path(), &dir.path().join("out"), bad.to_str().unwrap());
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success());
    assert!(stderr.contains("bad.toml") && stderr.contains("must differ"), "{stderr}");
    assert!(!dir.path().join("out").exists(), "nothing written for a bad config");

    std::fs::write(&bad, format!("extends = {CI_CONFIG:?}\nheld_out_rooms = 0\n")).unwrap();
    let o = demo(dir.path(), &dir.path().join("out"), bad.to_str().unwrap());
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success());
    assert!(stderr.contains("bad.toml") && stderr.contains("held_out_rooms"), "{stderr}");
    assert!(!dir.path().join("out").exists(), "nothing written for a bad config");

    let o = demo(dir.path(), &dir.path().join("out"), "no-such-demo.toml");
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success() && stderr.contains("no-such-demo.toml"), "{stderr}");
}
