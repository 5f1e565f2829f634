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

/// `--save-map`, then `--load-map --localize` on the same synthetic sequence: every frame is
/// tracked in the saved map and no keyframe is added; a map from another room relocalises
/// nothing and fails saying so; `--localize` needs `--load-map`.
#[test]
fn save_map_then_localize_tracks_every_frame() {
    let dir = tempfile::tempdir().unwrap();
    let os = |s: &str| std::ffi::OsString::from(s);
    let synth = |out: &Path, seed: &str| {
        let o = matmap(&[
            "synth".as_ref(),
            "--out".as_ref(),
            out.as_os_str(),
            "--parts".as_ref(),
            "sequence".as_ref(),
            "--seed".as_ref(),
            seed.as_ref(),
            "--set".as_ref(),
            "sequence.duration_s=2".as_ref(),
            "--set".as_ref(),
            "textures.use_gimp=false".as_ref(),
        ]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        out.join("sequence")
    };
    let seq = synth(&dir.path().join("a"), "3");
    let map = dir.path().join("room.slammap");
    let slam = |seq: &Path, extra: &[std::ffi::OsString]| {
        let mut args = vec![
            os("slam"),
            os("--sequence"),
            seq.as_os_str().to_owned(),
            os("--out"),
            dir.path().join("t.txt").into_os_string(),
            os("--json"),
        ];
        args.extend_from_slice(extra);
        let refs: Vec<&std::ffi::OsStr> = args.iter().map(|a| a.as_os_str()).collect();
        matmap(&refs)
    };
    let o = slam(&seq, &[os("--save-map"), map.clone().into_os_string()]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let built: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert!(map.is_file());
    let o = slam(&seq, &[os("--load-map"), map.clone().into_os_string(), os("--localize")]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let j: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(j["tracked_frames"], j["frames"], "{j}");
    assert_eq!((j["keyframes_created"].as_u64(), j["localize"].as_bool()), (Some(0), Some(true)), "{j}");
    assert_eq!(j["loaded_keyframes"], built["keyframes"]);
    assert!(j["relocalisations"].as_u64() >= Some(1));

    let other = synth(&dir.path().join("b"), "4");
    let o = slam(&other, &[os("--load-map"), map.clone().into_os_string(), os("--localize")]);
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("relocalised in the map") && err.contains("room.slammap"), "{err}");
    let o = slam(&seq, &[os("--localize")]);
    assert!(!o.status.success() && String::from_utf8_lossy(&o.stderr).contains("--load-map"));
}
