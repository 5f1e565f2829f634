//! The CLI on ROS 2 bags written by `rosbags` (scripts/make_ros2_bag_fixtures.py): `data inspect`
//! of a bag folder and of one storage file, `data poses` from a pose topic and a TF chain, `eval
//! ate` with a bag as ground truth, and clear errors (non-zero exit, bag named) for a missing
//! topic or frame. Tracking and mapping bags end to end is `scripts/check-ros2-bags.sh`.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn fixture(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("crates/data/tests/fixtures/ros2").join(name)
}

fn matmap(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_matmap")).args(args).output().unwrap()
}

fn ok(out: &Output) -> String {
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    String::from_utf8_lossy(&out.stdout).into_owned()
}

#[test]
fn inspect_a_bag_folder_and_a_storage_file() {
    for (path, storage) in [(fixture("mcap_zstd"), "mcap"), (fixture("sqlite3/sqlite3.db3"), "sqlite3")] {
        let out = ok(&matmap(&["data", "inspect", "--json", path.to_str().unwrap()]));
        let j: serde_json::Value = serde_json::from_str(&out).expect("one JSON document");
        assert_eq!((j["format"].as_str(), j["storage"].as_str()), (Some("rosbag2"), Some(storage)));
        let pose = j["topics"].as_array().unwrap().iter().find(|t| t["topic"] == "/pose").unwrap();
        assert_eq!(
            (pose["type"].as_str(), pose["messages"].as_u64()),
            (Some("geometry_msgs/PoseStamped"), Some(3))
        );
    }
    let text = ok(&matmap(&["data", "inspect", fixture("mcap").to_str().unwrap()]));
    assert!(text.contains("storage: mcap (1 file)") && text.contains("chunks: 3"), "{text}");
}

#[test]
fn poses_from_a_topic_and_a_chain_and_a_bag_as_ate_ground_truth() {
    let dir = tempfile::tempdir().unwrap();
    let topic = dir.path().join("topic.txt");
    let chain = dir.path().join("chain.txt");
    let bag = fixture("mcap");
    let bag = bag.to_str().unwrap();
    let out = ok(&matmap(&["data", "poses", bag, "--topic", "/pose", "-o", topic.to_str().unwrap()]));
    assert!(out.starts_with("3 poses"), "{out}");
    let out = ok(&matmap(&[
        "data",
        "poses",
        bag,
        "--tf",
        "world:camera_rgb_optical_frame",
        "-o",
        chain.to_str().unwrap(),
    ]));
    let n = std::fs::read_to_string(&chain).unwrap().lines().filter(|l| !l.starts_with('#')).count();
    assert!(out.starts_with(&format!("{n} poses")) && n >= 6, "{out}");
    // The bag against its own poses written out: zero error, through --gt-topic.
    let out = ok(&matmap(&["eval", "ate", bag, topic.to_str().unwrap(), "--gt-topic", "/pose", "--json"]));
    let j: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(j["pairs"], 3);
    assert!(j["rmse"].as_f64().unwrap() < 1e-9, "{out}");
    let out = ok(&matmap(&[
        "eval",
        "ate",
        bag,
        chain.to_str().unwrap(),
        "--gt-tf",
        "/world:camera_rgb_optical_frame",
        "--json",
    ]));
    let j: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert!(j["rmse"].as_f64().unwrap() < 1e-6, "{out}");
}

#[test]
fn a_missing_topic_or_frame_fails_naming_the_bag() {
    let dir = tempfile::tempdir().unwrap();
    let o = dir.path().join("x.txt");
    let bag = fixture("sqlite3");
    for (flag, value, want) in
        [("--topic", "/nope", "no pose topic `/nope`"), ("--tf", "world:lidar", "frame `lidar`")]
    {
        let out = matmap(&["data", "poses", bag.to_str().unwrap(), flag, value, "-o", o.to_str().unwrap()]);
        assert!(!out.status.success());
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains("sqlite3") && err.contains(want), "{err}");
        assert!(!o.exists(), "nothing written on error");
    }
    let out = matmap(&[
        "slam",
        "--sequence",
        bag.to_str().unwrap(),
        "--rgb-topic",
        "/pose",
        "--out",
        o.to_str().unwrap(),
    ]);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("sqlite3") && err.contains("carries geometry_msgs/PoseStamped"), "{err}");
}
