//! The reproduction scripts of the paper's Tables I and II (`scripts/reproduce/`) in `--dry-run`
//! on fixtures in the real MINC-2500, FMD and Washington RGB-D layouts: every fold of each
//! protocol trains the paper-size model (ResNet-101 at 224x224) for one step and is tested, the
//! table comes out in the paper's layout, and the full protocol's commands and time per fold are
//! printed. And a dataset folder in the wrong layout is refused naming the file it lacks.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use serde_json::Value;

#[path = "../crates/data/tests/image_datasets/fixtures.rs"]
#[allow(dead_code)]
mod fixtures;

fn script(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("scripts/reproduce").join(name)
}

fn run(name: &str, args: &[&std::ffi::OsStr]) -> Output {
    Command::new(script(name))
        .args(args)
        .arg("--matmap")
        .arg(env!("CARGO_BIN_EXE_matmap"))
        .output()
        .expect("run the script")
}

fn ok(out: &Output) -> String {
    let stdout = String::from_utf8_lossy(&out.stdout).to_string();
    assert!(out.status.success(), "stdout: {stdout}\nstderr: {}", String::from_utf8_lossy(&out.stderr));
    stdout
}

fn json(path: &Path) -> Value {
    serde_json::from_slice(&std::fs::read(path).unwrap_or_else(|e| panic!("{}: {e}", path.display())))
        .unwrap()
}

/// The dry run's estimate of one method: a five-fold protocol of which `run` folds ran, each with
/// the full fold's sizes and a positive time, and its own test results on two samples per
/// present material.
fn check_estimate(path: &Path, run: usize, classes_present: usize) -> Value {
    let e = json(path);
    let f = e["folds"].as_array().unwrap();
    assert_eq!((f.len(), e["protocol_folds"].as_u64()), (run, Some(5)), "{e}");
    for fold in f {
        assert!(fold["train_samples"].as_u64().unwrap() > 2 * classes_present as u64, "{fold}");
        assert!(fold["steps"].as_u64().unwrap() >= 1, "{fold}");
        assert!(fold["seconds_per_image"].as_f64().unwrap() > 0.0, "{fold}");
        assert!(fold["estimated_seconds"].as_f64().unwrap() > 0.0, "{fold}");
    }
    for r in e["results"].as_array().unwrap() {
        let total: u64 = r["confusion"]["counts"]
            .as_array()
            .map(|rows| {
                rows.iter().flat_map(|row| row.as_array().unwrap()).map(|v| v.as_u64().unwrap()).sum()
            })
            .unwrap_or(0);
        assert_eq!(total, 2 * classes_present as u64, "two test samples per material: {r}");
    }
    assert_eq!(e["epochs"], 50, "the paper's 50 epochs, not the dry run's one");
    let per_fold = f.iter().map(|x| x["estimated_seconds"].as_f64().unwrap()).sum::<f64>() / run as f64;
    assert!((e["estimated_seconds"].as_f64().unwrap() - 5.0 * per_fold).abs() < 1e-6 * per_fold, "{e}");
    e
}

#[test]
fn table1_dry_run_on_minc_and_fmd_layouts() {
    let tmp = tempfile::tempdir().unwrap();
    let (minc, fmd, out) = (tmp.path().join("minc-2500"), tmp.path().join("fmd"), tmp.path().join("out"));
    // The paper's seven materials and two MINC categories that map to none (dropped).
    fixtures::minc(
        &minc,
        &["wood", "brick", "ceramic", "fabric", "glass", "metal", "paper", "plastic", "sky"],
        10,
    );
    fixtures::fmd(&fmd, &["fabric", "foliage", "glass", "metal", "paper", "plastic", "wood"], 5);
    let stdout = ok(&run(
        "table1-minc-fmd.sh",
        &[
            minc.as_os_str(),
            fmd.as_os_str(),
            "--out".as_ref(),
            out.as_os_str(),
            "--dry-run".as_ref(),
            // One fold of each protocol keeps the test short (every fold is the default).
            "--fold".as_ref(),
            "2".as_ref(),
        ],
    ));
    let minc_estimate = check_estimate(&out.join("dry-run/minc/rgb_only/dry-run.json"), 1, 7);
    assert_eq!(minc_estimate["folds"][0]["split"], "2", "MINC's own second split");
    check_estimate(&out.join("dry-run/fmd/rgb_only/dry-run.json"), 1, 6);
    let table = std::fs::read_to_string(out.join("table1-dry-run.md")).unwrap();
    assert!(table.contains("DRY RUN"), "{table}");
    // The paper's figures beside ours, FMD's ceramic N/A.
    let ceramic = table.lines().find(|l| l.starts_with("| Ceramic")).unwrap();
    assert!(ceramic.contains("89.49") && ceramic.contains("N/A"), "{ceramic}");
    assert!(table.contains("| Wood | 92.52 | 86.47 | 86.38 |"), "{table}");
    // The full protocol's commands, without --dry-run, and its time.
    let cmd = stdout.lines().find(|l| l.contains(" cv --config ") && l.contains("cv/fmd")).unwrap();
    assert!(cmd.contains("table1-rgb.toml") && !cmd.contains("--dry-run"), "{cmd}");
    assert!(table.contains("time per fold"), "{table}");
    let csv = std::fs::read_to_string(out.join("table1-dry-run.csv")).unwrap();
    assert_eq!(csv.lines().count(), 1 + 2 * 7, "{csv}");
}

#[test]
fn table2_dry_run_on_the_washington_layout() {
    let tmp = tempfile::tempdir().unwrap();
    let (root, out) = (tmp.path().join("washington"), tmp.path().join("out"));
    // One category per material Washington has, five instances each (five instance-disjoint
    // folds), frames 1..6 of three videos (every 5th frame kept: 1 and 6).
    let cats = [
        "cereal_box",
        "coffee_mug",
        "cap",
        "lightbulb",
        "soda_can",
        "notebook",
        "marker",
        "rubber_eraser",
        "sponge",
        "apple",
    ];
    fixtures::washington(&root, &cats, 5, 6);
    let stdout = ok(&run(
        "table2-washington.sh",
        &[
            root.as_os_str(),
            "--out".as_ref(),
            out.as_os_str(),
            "--dry-run".as_ref(),
            "--fold".as_ref(),
            "1".as_ref(),
        ],
    ));
    for method in ["rgb_only", "depth_only", "late_fusion_scores", "cafn"] {
        let e = check_estimate(&out.join("dry-run").join(method).join("dry-run.json"), 1, 9);
        // Every 5th frame, produce (apple) dropped: 9 materials x 5 instances x 3 videos x 2.
        let f0 = &e["folds"][0];
        let full = f0["train_samples"].as_u64().unwrap()
            + f0["valid_samples"].as_u64().unwrap()
            + f0["test_samples"].as_u64().unwrap();
        assert_eq!(full, 270, "{f0}");
    }
    let table = std::fs::read_to_string(out.join("table2-dry-run.md")).unwrap();
    assert!(table.contains("| Cardboard | 77.40 |"), "{table}");
    let wood = table.lines().find(|l| l.starts_with("| Wood")).unwrap();
    assert!(wood.contains("88.70") && wood.contains("N/A"), "no wooden category: {wood}");
    assert!(
        table.contains("Ordering test") && (table.contains("**passed**") || table.contains("**failed**"))
    );
    // The full protocol: one command per method, into OUT/cv, without --dry-run.
    let full: Vec<&str> =
        stdout.lines().filter(|l| l.contains("cafn-paper.toml") && l.contains("out/cv")).collect();
    assert_eq!(full.len(), 4, "{stdout}");
    assert!(full.iter().all(|l| !l.contains("--dry-run")), "{full:?}");
}

#[test]
fn a_dataset_in_the_wrong_layout_is_refused_by_name() {
    let tmp = tempfile::tempdir().unwrap();
    let (minc, fmd, out) = (tmp.path().join("minc"), tmp.path().join("fmd"), tmp.path().join("out"));
    fixtures::minc(&minc, &["wood", "glass"], 5);
    fixtures::fmd(&fmd, &["glass", "wood"], 3);
    std::fs::remove_file(minc.join("labels/test3.txt")).unwrap();
    let o = run(
        "table1-minc-fmd.sh",
        &[minc.as_os_str(), fmd.as_os_str(), "--out".as_ref(), out.as_os_str(), "--dry-run".as_ref()],
    );
    assert!(!o.status.success());
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(stderr.contains("test3.txt"), "names the missing split file: {stderr}");
}
