//! End to end: `matmap map` on the committed TUM fixture with ground-truth poses and a
//! detections file (and its top-down picture); bad detections give one clear error and no output
//! folder.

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
        .arg("--topdown")
        .arg(dir.path().join("topdown.png"))
        .arg("--json")
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let j: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(j["frames"], 4);
    let png = image::open(dir.path().join("topdown.png")).unwrap().to_rgb8();
    assert!(png.width() > 100 && png.height() > 100, "{}x{}", png.width(), png.height());
    assert!(j["points"].as_u64().unwrap() > 50, "{j}");
    for f in ["map.ply", "objects.json", "trajectory.txt", "profile.json", "manifest.json"] {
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

#[test]
fn resume_refuses_a_state_of_other_inputs_or_a_damaged_one() {
    let dir = tempfile::tempdir().unwrap();
    let first = std::fs::read_to_string(format!("{FIXTURE}/rgb.txt")).unwrap();
    let ts =
        first.lines().find(|l| !l.starts_with('#')).unwrap().split_whitespace().next().unwrap().to_string();
    let write = |name: &str, score: f32| {
        let path = dir.path().join(name);
        std::fs::write(&path, format!("{{\"timestamp\":{ts},\"detections\":[{{\"bbox\":[8,8,40,40],\"class\":\"box\",\"score\":{score},\"material\":\"cardboard\"}}]}}\n")).unwrap();
        path
    };
    let (dets, other) = (write("a.jsonl", 0.9), write("b.jsonl", 0.8));
    let out_dir = dir.path().join("map");
    let map = |dets: &std::path::Path, resume: bool| {
        let mut c = Command::new(env!("CARGO_BIN_EXE_matmap"));
        c.args([
            "map",
            "--poses",
            "groundtruth",
            "--sequence",
            FIXTURE,
            "--checkpoint-every",
            "1",
            "--detections",
        ])
        .arg(dets)
        .arg("--out")
        .arg(&out_dir);
        if resume {
            c.arg("--resume");
        }
        c.output().unwrap()
    };
    assert!(map(&dets, false).status.success());
    let state = out_dir.join("map.state");
    assert!(state.is_file());
    assert!(map(&dets, true).status.success(), "the same inputs resume");
    let out = map(&other, true);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("other inputs"), "{err}");
    let mut bytes = std::fs::read(&state).unwrap();
    let last = bytes.len() - 1;
    bytes[last] ^= 0x10;
    std::fs::write(&state, &bytes).unwrap();
    let out = map(&dets, true);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("map.state") && err.contains("checksum"), "{err}");
}
