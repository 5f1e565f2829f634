//! `matmap data inspect` on ROS1 bags: one JSON document with the keys docs/formats.md names, and a
//! clear error (non-zero exit, file named) for a truncated bag.

use std::path::Path;
use std::process::Command;

fn fixture(name: &str) -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("crates/data/tests/fixtures/bags").join(name)
}

#[test]
fn inspect_json_of_a_bag() {
    let out = Command::new(env!("CARGO_BIN_EXE_matmap"))
        .args(["data", "inspect", "--json"])
        .arg(fixture("images_bz2.bag"))
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let j: serde_json::Value = serde_json::from_slice(&out.stdout).expect("one JSON document");
    assert_eq!(j["format"], "rosbag");
    assert_eq!(j["indexed"], true);
    assert_eq!(j["compression"]["bz2"], j["chunks"]);
    let topics = j["topics"].as_array().unwrap();
    let rgb = topics.iter().find(|t| t["topic"] == "/camera/rgb/image_color").unwrap();
    assert_eq!((rgb["type"].as_str(), rgb["messages"].as_u64()), (Some("sensor_msgs/Image"), Some(3)));
    assert!(j["start"].as_f64().unwrap() > 1.3e9 && j["end"].as_f64() > j["start"].as_f64());
}

#[test]
fn inspect_of_a_truncated_bag_fails_naming_it() {
    let dir = tempfile::tempdir().unwrap();
    let cut = dir.path().join("cut.bag");
    let bytes = std::fs::read(fixture("images_lz4.bag")).unwrap();
    std::fs::write(&cut, &bytes[..bytes.len() / 2]).unwrap();
    let out =
        Command::new(env!("CARGO_BIN_EXE_matmap")).args(["data", "inspect"]).arg(&cut).output().unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("cut.bag") && err.contains("index_pos"), "{err}");
}
