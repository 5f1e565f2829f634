//! The reproduction scripts of the paper's Tables III and IV (`scripts/reproduce/`) in
//! `--dry-run` on a small synthetic TUM-format sequence: the protocol runs on the first frames
//! only, the table comes out in the paper's layout with its figures, and the full protocol's
//! commands and expected time are printed.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn repo() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

/// A 2 s, 64×48 synthetic room (60 frames) with its detections.jsonl and ground_truth.ply.
fn sequence(dir: &Path) -> PathBuf {
    let out = Command::new(env!("CARGO_BIN_EXE_matmap"))
        .args(["synth", "--parts", "sequence", "--set", "sequence.duration_s=2", "--config"])
        .arg(repo().join("configs/synth/small.toml"))
        .arg("--out")
        .arg(dir)
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let seq = dir.join("sequence");
    for f in ["rgb.txt", "detections.jsonl", "ground_truth.ply"] {
        assert!(seq.join(f).is_file(), "{f}");
    }
    seq
}

fn script(name: &str, args: &[&std::ffi::OsStr]) -> Output {
    Command::new(repo().join("scripts/reproduce").join(name))
        .args(args)
        .arg("--matmap")
        .arg(env!("CARGO_BIN_EXE_matmap"))
        .output()
        .unwrap()
}

fn ok(out: &Output) -> String {
    let stdout = String::from_utf8_lossy(&out.stdout).to_string();
    assert!(out.status.success(), "stdout: {stdout}\nstderr: {}", String::from_utf8_lossy(&out.stderr));
    stdout
}

/// The map of the dry run holds only the first `frames` frames.
fn mapped_frames(map_dir: &Path) -> usize {
    let t = std::fs::read_to_string(map_dir.join("trajectory.txt")).unwrap();
    t.lines().filter(|l| !l.starts_with('#') && !l.trim().is_empty()).count()
}

#[test]
fn table3_and_table4_dry_runs_map_the_first_frames_and_print_the_plan() {
    let tmp = tempfile::tempdir().unwrap();
    let seq = sequence(&tmp.path().join("room"));
    let tag = "room-sequence";

    let out3 = tmp.path().join("t3");
    let stdout = ok(&script(
        "table3-tum.sh",
        &[
            out3.as_os_str(),
            seq.as_os_str(),
            "--detections".as_ref(),
            "detections.jsonl".as_ref(),
            "--poses".as_ref(),
            "groundtruth".as_ref(),
            "--dry-run".as_ref(),
            "--frames".as_ref(),
            "12".as_ref(),
        ],
    ));
    assert_eq!(mapped_frames(&out3.join("dry-run").join(tag).join("map")), 12);
    let table = std::fs::read_to_string(out3.join("table3-dry-run.md")).unwrap();
    assert!(table.contains("DRY RUN") && table.contains("the full protocol"), "{table}");
    // Scored against the sequence's exact ground truth; the full command has no --max-frames.
    let row = table.lines().find(|l| l.starts_with(&format!("| {tag}"))).unwrap();
    assert!(!row.contains("| – | – | – | – | – | – | – |"), "{row}");
    let full = stdout.lines().find(|l| l.contains(" map --sequence ")).unwrap();
    assert!(!full.contains("--max-frames"), "{full}");
    let plan = table.lines().find(|l| l.starts_with(&format!("| {tag} | 60 |"))).unwrap();
    assert!(plan.contains("| 12, "), "{plan}");

    let out4 = tmp.path().join("t4");
    ok(&script(
        "table4-rooms.sh",
        &[
            out4.as_os_str(),
            seq.as_os_str(),
            "--poses".as_ref(),
            "groundtruth".as_ref(),
            "--dry-run".as_ref(),
            "--frames".as_ref(),
            "8".as_ref(),
        ],
    ));
    assert_eq!(mapped_frames(&out4.join("dry-run").join(tag).join("map")), 8);
    let table = std::fs::read_to_string(out4.join("table4-dry-run.md")).unwrap();
    assert!(table.contains("| Average |") && table.contains("Conference Room"), "{table}");
    assert!(table.contains(&format!("| {tag} | 60 | 8, ")), "{table}");
}

#[test]
fn max_frames_reads_only_the_start_of_a_sequence() {
    let tmp = tempfile::tempdir().unwrap();
    let seq = sequence(&tmp.path().join("room"));
    let out = tmp.path().join("traj.txt");
    let o = Command::new(env!("CARGO_BIN_EXE_matmap"))
        .args(["map", "--poses", "groundtruth", "--max-frames", "5", "--json", "--sequence"])
        .arg(&seq)
        .arg("--detections")
        .arg(seq.join("detections.jsonl"))
        .arg("--out")
        .arg(tmp.path().join("map"))
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let j: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(j["frames"], 5, "{j}");
    let bad = Command::new(env!("CARGO_BIN_EXE_matmap"))
        .args(["slam", "--max-frames", "0", "--sequence"])
        .arg(&seq)
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    assert!(!bad.status.success() && !out.exists());
}
