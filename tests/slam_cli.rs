//! End to end: `matmap slam` fails, with its JSON summary, when it tracked no frame (the 64×48
//! fixture has no ORB features), loads `--vocabulary` files and names a bad one; `matmap vocab`
//! refuses input without features (training and the file format are tested in
//! `crates/slam/src/bow/vocabulary.rs`).

use std::path::{Path, PathBuf};
use std::process::Command;

fn matmap(args: &[&std::ffi::OsStr]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_matmap")).args(args).output().expect("run matmap")
}

fn fixture() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/tum_mini")
}

#[test]
fn slam_that_tracked_nothing_fails_and_bad_vocabulary_is_named() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("traj.txt");
    let o = matmap(&[
        "slam".as_ref(),
        "--sequence".as_ref(),
        fixture().as_os_str(),
        "--out".as_ref(),
        out.as_os_str(),
        "--json".as_ref(),
    ]);
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("tracked 0 of 4 frames") && err.contains("tum_mini"), "{err}");
    assert!(!out.exists(), "no trajectory is written when nothing was tracked");
    let j: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(j["frames"], 4);
    assert_eq!(j["tracked_frames"], 0);
    assert_eq!(j["loops"], 0);

    let bad = dir.path().join("words.bin");
    std::fs::write(&bad, b"not a vocabulary at all, but long enough").unwrap();
    let o = matmap(&[
        "slam".as_ref(),
        "--sequence".as_ref(),
        fixture().as_os_str(),
        "--out".as_ref(),
        out.as_os_str(),
        "--vocabulary".as_ref(),
        bad.as_os_str(),
    ]);
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("words.bin") && err.contains("magic"), "{err}");
}

#[test]
fn vocab_refuses_featureless_input_and_slam_loads_vocabulary_files() {
    let dir = tempfile::tempdir().unwrap();
    // 64×48 frames are inside ORB's 19-pixel border band: no features to train on.
    let voc = dir.path().join("voc.bin");
    let o = matmap(&[
        "vocab".as_ref(),
        "--sequence".as_ref(),
        fixture().as_os_str(),
        "--out".as_ref(),
        voc.as_os_str(),
    ]);
    assert!(!o.status.success());
    assert!(
        String::from_utf8_lossy(&o.stderr).contains("no ORB features"),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    assert!(!voc.exists());

    // The shipped vocabulary loads from its file too.
    let shipped = Path::new(env!("CARGO_MANIFEST_DIR")).join("configs/slam/vocab-synth.bin");
    let traj = dir.path().join("traj.txt");
    let o = matmap(&[
        "slam".as_ref(),
        "--sequence".as_ref(),
        fixture().as_os_str(),
        "--out".as_ref(),
        traj.as_os_str(),
        "--vocabulary".as_ref(),
        shipped.as_os_str(),
        "--json".as_ref(),
    ]);
    // It loads and runs: the run then fails only because the fixture has nothing to track.
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("tracked 0 of 4 frames") && !err.contains("vocab"), "{err}");
    let j: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(j["frames"], 4);
}
