//! `matmap synth` end to end: the binary writes the parts asked for and prints one JSON document.

use std::process::Command;

#[test]
fn synth_writes_a_sequence_and_prints_json() {
    let dir = tempfile::tempdir().unwrap();
    let root = env!("CARGO_MANIFEST_DIR");
    let out = Command::new(env!("CARGO_BIN_EXE_matmap"))
        .args(["synth", "--out"])
        .arg(dir.path())
        .args([
            "--config",
            &format!("{root}/configs/synth/small.toml"),
            "--seed",
            "5",
            "--parts",
            "sequence",
            "--json",
        ])
        .arg("--contact-sheet")
        .arg(dir.path().join("sheet.png"))
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("stdout is one JSON document");
    assert_eq!(v["seed"], 5);
    let frames = v["sequence"]["frames"].as_u64().unwrap();
    assert!(frames > 0 && v["ms_per_frame"].as_f64().unwrap() > 0.0);
    let rgb = std::fs::read_dir(dir.path().join("sequence/rgb")).unwrap().count() as u64;
    assert_eq!(rgb, frames);
    assert!(dir.path().join("sheet.png").is_file() && !dir.path().join("washington").exists());
}

#[test]
fn synth_rejects_bad_arguments_with_one_clear_error() {
    let dir = tempfile::tempdir().unwrap();
    let run = |args: &[&str]| {
        Command::new(env!("CARGO_BIN_EXE_matmap"))
            .arg("synth")
            .arg("--out")
            .arg(dir.path())
            .args(args)
            .output()
            .unwrap()
    };
    let out = run(&["--parts", "sequence,bogus"]);
    assert!(!out.status.success() && String::from_utf8_lossy(&out.stderr).contains("bogus"));
    let out = run(&["--config", "/nonexistent/synth.toml"]);
    assert!(
        !out.status.success() && String::from_utf8_lossy(&out.stderr).contains("/nonexistent/synth.toml")
    );
}
