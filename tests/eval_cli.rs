//! End to end: the `matmap` binary's `eval ate|rpe --json` on the real TUM trajectories of evo
//! 1.38.1's test data, checked against the golden numbers of TUM's own scripts
//! (docs/evaluation.md), and its errors on bad input.

use std::path::PathBuf;
use std::process::Command;

use serde_json::Value;

fn evo_data(file: &str) -> PathBuf {
    let dir = std::env::var_os("MATMAP_EVO_DIR")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(env!("CARGO_MANIFEST_DIR")).join(".cache/evo/evo-1.38.1"));
    let p = dir.join("test/data").join(file);
    assert!(p.is_file(), "{} is missing: run scripts/fetch-evo.sh (or set MATMAP_EVO_DIR)", p.display());
    p
}

fn matmap(args: &[&std::ffi::OsStr]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_matmap")).args(args).output().expect("run matmap")
}

fn json_of(out: &std::process::Output) -> Value {
    assert!(out.status.success(), "stderr: {}", String::from_utf8_lossy(&out.stderr));
    serde_json::from_slice(&out.stdout).expect("stdout is one JSON document")
}

fn close(v: &Value, want: f64) -> bool {
    v.as_f64().is_some_and(|x| (x - want).abs() <= 5e-7)
}

#[test]
fn eval_ate_json_on_fr2_desk() {
    let (gt, est) = (evo_data("fr2_desk_groundtruth.txt"), evo_data("fr2_desk_ORB.txt"));
    let j = json_of(&matmap(&[
        "eval".as_ref(),
        "ate".as_ref(),
        gt.as_os_str(),
        est.as_os_str(),
        "--json".as_ref(),
    ]));
    let keys: Vec<&str> = j.as_object().unwrap().keys().map(String::as_str).collect();
    assert_eq!(keys.len(), 7, "{keys:?}");
    assert_eq!(j["pairs"], 2223);
    for (k, want) in [
        ("rmse", 0.008144),
        ("mean", 0.007514),
        ("median", 0.007432),
        ("std", 0.003140),
        ("min", 0.000332),
        ("max", 0.024329),
    ] {
        assert!(close(&j[k], want), "{k}: {}", j[k]);
    }
    // A tighter association window leaves fewer pairs.
    let j = json_of(&matmap(&[
        "eval".as_ref(),
        "ate".as_ref(),
        gt.as_os_str(),
        est.as_os_str(),
        "--json".as_ref(),
        "--max-difference".as_ref(),
        "0.002".as_ref(),
    ]));
    assert!(j["pairs"].as_u64().unwrap() < 2223);
}

#[test]
fn eval_rpe_json_on_fr1_xyz() {
    let (gt, est) = (evo_data("freiburg1_xyz-groundtruth.txt"), evo_data("freiburg1_xyz-rgbdslam.txt"));
    let j = json_of(&matmap(&[
        "eval".as_ref(),
        "rpe".as_ref(),
        gt.as_os_str(),
        est.as_os_str(),
        "--json".as_ref(),
        "--delta".as_ref(),
        "1".as_ref(),
        "--delta-unit".as_ref(),
        "s".as_ref(),
    ]));
    assert_eq!(j["pairs"], 753);
    assert!(close(&j["translation"]["rmse"], 0.021217), "{j}");
    assert!((j["rotation"]["rmse"].as_f64().unwrap() - 0.9345).abs() < 5e-5, "{j}");
    for k in ["rmse", "mean", "median", "std", "min", "max"] {
        assert!(j["translation"][k].is_f64() && j["rotation"][k].is_f64(), "{k}");
    }
}

#[test]
fn eval_errors_name_the_file_and_exit_non_zero() {
    let gt = evo_data("fr2_desk_groundtruth.txt");
    let out = matmap(&["eval".as_ref(), "ate".as_ref(), gt.as_os_str(), "no_such_estimate.txt".as_ref()]);
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("no_such_estimate.txt"));
    assert!(out.stdout.is_empty());
    // Trajectories of two different sequences do not overlap.
    let other = evo_data("freiburg1_xyz-rgbdslam.txt");
    let out =
        matmap(&["eval".as_ref(), "rpe".as_ref(), gt.as_os_str(), other.as_os_str(), "--json".as_ref()]);
    assert!(!out.status.success() && out.stdout.is_empty());
    assert!(String::from_utf8_lossy(&out.stderr).contains("freiburg1_xyz-rgbdslam.txt"));
}
