//! End to end: `matmap map` on the committed TUM fixture with ground-truth poses and a
//! detections file (and its top-down picture, and `eval map --plot` of it); bad detections give
//! one clear error and no output folder.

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

    // The map scored against its own labelled cloud: every object voxel right, and the figures.
    let plots = dir.path().join("plots");
    let out = Command::new(env!("CARGO_BIN_EXE_matmap"))
        .args(["eval", "map"])
        .arg(&out_dir)
        .arg("--ground-truth")
        .arg(out_dir.join("map.ply"))
        .arg("--plot")
        .arg(&plots)
        .arg("--json")
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let j: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(j["mean_iou"], 1.0, "{j}");
    let confusion = &j["confusion"];
    assert_eq!(confusion["truth"], serde_json::json!(["cardboard", "background"]), "{confusion}");
    for f in ["iou.png", "confusion.png"] {
        let png = image::open(plots.join(f)).unwrap().to_rgb8();
        assert!(png.width() > 100, "{f}");
    }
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

#[test]
fn detections_that_label_nothing_fail_saying_so() {
    let dir = tempfile::tempdir().unwrap();
    let out_dir = dir.path().join("map");
    let map = |dets: &std::path::Path| {
        Command::new(env!("CARGO_BIN_EXE_matmap"))
            .args(["map", "--poses", "groundtruth", "--sequence", FIXTURE, "--detections"])
            .arg(dets)
            .arg("--out")
            .arg(&out_dir)
            .output()
            .unwrap()
    };
    // No detection at all: refused before the run, naming the file.
    let empty = dir.path().join("empty.jsonl");
    std::fs::write(&empty, "{\"timestamp\": 1.0, \"detections\": []}\n").unwrap();
    let out = map(&empty);
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("empty.jsonl") && err.contains("holds no detection"), "{err}");
    assert!(!out_dir.exists());
    // Detections at a time no frame has: the unlabelled map is written, and the run fails.
    let elsewhere = dir.path().join("elsewhere.jsonl");
    std::fs::write(&elsewhere, "{\"timestamp\": 1.0, \"detections\": [{\"bbox\": [8, 8, 40, 40], \"class\": \"box\", \"score\": 0.9, \"material\": \"cardboard\"}]}\n").unwrap();
    let out = map(&elsewhere);
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("no object") && err.contains("no detection matched"), "{err}");
    assert!(out_dir.join("manifest.json").is_file(), "the unlabelled map is still one complete set");
}

/// A build without the `rerun` feature refuses the rerun outputs, saying how to build them, before
/// it maps anything.
#[cfg(not(feature = "rerun"))]
#[test]
fn rerun_outputs_need_the_feature() {
    let dir = tempfile::tempdir().unwrap();
    for extra in [
        vec!["--rerun", "x.rrd"],
        vec!["--rerun-spawn"],
        vec!["--rerun-connect", "rerun+http://127.0.0.1:9/proxy"],
    ] {
        let out = Command::new(env!("CARGO_BIN_EXE_matmap"))
            .args([
                "map",
                "--poses",
                "groundtruth",
                "--sequence",
                FIXTURE,
                "--detections",
                "none.jsonl",
                "--out",
            ])
            .arg(dir.path().join("m"))
            .args(&extra)
            .output()
            .unwrap();
        assert!(!out.status.success());
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains("--features rerun"), "{extra:?}: {err}");
        assert!(!dir.path().join("m").exists(), "nothing written");
    }
    let out = Command::new(env!("CARGO_BIN_EXE_matmap"))
        .args([
            "map",
            "--sequence",
            FIXTURE,
            "--detections",
            "d",
            "--out",
            "o",
            "--rerun",
            "a.rrd",
            "--rerun-spawn",
        ])
        .output()
        .unwrap();
    assert!(!out.status.success() && String::from_utf8_lossy(&out.stderr).contains("cannot be used with"));
}
