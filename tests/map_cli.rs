//! End to end: `matmap map` on the committed TUM fixture with ground-truth poses and a
//! detections file; bad detections give one clear error and no output folder.

use std::process::Command;

const FIXTURE: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/fixtures/tum_mini");

#[test]
fn map_writes_the_map_folder() {
    let dir = tempfile::tempdir().unwrap();
    let dets = dir.path().join("detections.jsonl");
    let first = std::fs::read_to_string(format!("{FIXTURE}/rgb.txt")).unwrap();
    let ts =
        first.lines().find(|l| !l.starts_with('#')).unwrap().split_whitespace().next().unwrap().to_string();
    std::fs::write(&dets, format!("{{\"timestamp\":{ts},\"detections\":[{{\"bbox\":[8,8,40,40],\"class\":\"box\",\"score\":0.9,\"material\":\"cardboard\"}}]}}\n")).unwrap();
    let out_dir = dir.path().join("map");
    let out = Command::new(env!("CARGO_BIN_EXE_matmap"))
        .args(["map", "--poses", "groundtruth", "--sequence", FIXTURE, "--detections"])
        .arg(&dets)
        .arg("--out")
        .arg(&out_dir)
        .arg("--json")
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let j: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(j["frames"], 4);
    assert!(j["points"].as_u64().unwrap() > 50, "{j}");
    for f in ["map.ply", "objects.json", "trajectory.txt", "profile.json"] {
        assert!(out_dir.join(f).is_file(), "{f}");
    }
    let traj = std::fs::read_to_string(out_dir.join("trajectory.txt")).unwrap();
    assert_eq!(traj.lines().filter(|l| !l.starts_with('#')).count(), 4);
}

#[test]
fn bad_detections_file_is_one_clear_error() {
    let dir = tempfile::tempdir().unwrap();
    let dets = dir.path().join("broken.jsonl");
    std::fs::write(&dets, "{\"timestamp\": 1.0, \"detections\": [{\"bbox\": [1,2]}]}\n").unwrap();
    let out_dir = dir.path().join("map");
    let out = Command::new(env!("CARGO_BIN_EXE_matmap"))
        .args(["map", "--poses", "groundtruth", "--sequence", FIXTURE, "--detections"])
        .arg(&dets)
        .arg("--out")
        .arg(&out_dir)
        .output()
        .unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("broken.jsonl") && err.contains("line 1"), "{err}");
    assert!(!out_dir.exists());
}
