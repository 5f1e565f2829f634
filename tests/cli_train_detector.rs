//! `matmap train` with a `task = "detection"` config, end to end through the binary: one epoch
//! on a few generated YOLO-layout images at 64 px writes a detector checkpoint folder.

use std::path::Path;
use std::process::Command;

/// Two splits of 4 and 2 images, 64×48, one class-0 box each.
fn write_dataset(root: &Path) {
    std::fs::create_dir_all(root).unwrap();
    std::fs::write(root.join("classes.txt"), "thing\nother\n").unwrap();
    for (split, n) in [("train", 4u32), ("val", 2)] {
        std::fs::create_dir_all(root.join("images").join(split)).unwrap();
        std::fs::create_dir_all(root.join("labels").join(split)).unwrap();
        for i in 0..n {
            let x0 = 4 + 6 * i;
            let image = image::RgbImage::from_fn(64, 48, |x, y| {
                let inside = (x0..x0 + 24).contains(&x) && (10..30).contains(&y);
                image::Rgb(if inside { [220, 200, 40] } else { [50, 50, 60] })
            });
            image.save(root.join(format!("images/{split}/f{i}.png"))).unwrap();
            let label =
                format!("0 {} {} {} {}\n", (x0 + 12) as f32 / 64.0, 20.0 / 48.0, 24.0 / 64.0, 20.0 / 48.0);
            std::fs::write(root.join(format!("labels/{split}/f{i}.txt")), label).unwrap();
        }
    }
}

#[test]
fn detection_config_trains_the_detector_and_writes_its_checkpoint() {
    let repo = Path::new(env!("CARGO_MANIFEST_DIR"));
    let tmp = tempfile::tempdir().unwrap();
    let data = tmp.path().join("yolo");
    write_dataset(&data);
    let text = std::fs::read_to_string(repo.join("configs/train/yolo-tiny.toml"))
        .unwrap()
        .replace("\"../", &format!("\"{}/configs/", repo.display()))
        .replace("epochs = 30", "epochs = 1\ninput_size = 64");
    let config = tmp.path().join("yolo-test.toml");
    std::fs::write(&config, text).unwrap();
    let out_dir = tmp.path().join("run");
    let out = Command::new(env!("CARGO_BIN_EXE_matmap"))
        .args(["train", "--json", "--config"])
        .arg(&config)
        .arg("--data")
        .arg(&data)
        .arg("--out")
        .arg(&out_dir)
        // A YOLOv5-layout state dict of the tiny model with 22 classes (scripts/parity_yolo.py):
        // the dataset has 2, so the head starts fresh, as from COCO's 80.
        .arg("--init")
        .arg(repo.join("crates/model/src/yolo/testdata/yolo_tiny_state.pt"))
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let json: serde_json::Value = serde_json::from_slice(&out.stdout).expect("one JSON document");
    assert_eq!((json["train_images"].as_u64(), json["val_images"].as_u64()), (Some(4), Some(2)));
    assert!(json["map50"].as_f64().is_some_and(|m| (0.0..=1.0).contains(&m)), "{json}");
    let meta: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out_dir.join("best/model.json")).unwrap()).unwrap();
    assert_eq!(meta["format"], "matmap-detector-checkpoint/1");
    assert_eq!(meta["input_size"], 64);
    assert!(out_dir.join("report.md").is_file() && out_dir.join("best/model.bpk").is_file());
    assert_eq!(json["init"]["reinitialised"], serde_json::json!(["detect.m"]), "{json}");
    assert_eq!(json["init"]["layout"], "yolov5");
    assert!(out_dir.join("init.json").is_file() && out_dir.join("last/model.json").is_file());
    assert_eq!(json["best_epoch"], 1);

    // `eval detect` on the validation split, given the run folder, reproduces the kept epoch's
    // validation mAP (same images, same mAP thresholds).
    let eval = Command::new(env!("CARGO_BIN_EXE_matmap"))
        .args(["eval", "detect", "--json", "--checkpoint"])
        .arg(&out_dir)
        .arg("--data")
        .arg(&data)
        .output()
        .unwrap();
    assert!(eval.status.success(), "{}", String::from_utf8_lossy(&eval.stderr));
    let scored: serde_json::Value = serde_json::from_slice(&eval.stdout).unwrap();
    assert_eq!(scored["images"], 2);
    assert_eq!(scored["map50"], json["map50"], "{scored}");
    // A dataset of other classes is one error naming both lists.
    std::fs::write(data.join("classes.txt"), "a\nb\nc\n").unwrap();
    let bad = Command::new(env!("CARGO_BIN_EXE_matmap"))
        .args(["eval", "detect", "--checkpoint"])
        .arg(&out_dir)
        .arg("--data")
        .arg(&data)
        .output()
        .unwrap();
    assert!(!bad.status.success());
    let err = String::from_utf8_lossy(&bad.stderr);
    assert!(err.contains("classes") && err.contains("thing"), "{err}");
    std::fs::write(data.join("classes.txt"), "thing\nother\n").unwrap();

    // Again into the same folder without --resume: refused, naming the flag.
    let again = Command::new(env!("CARGO_BIN_EXE_matmap"))
        .args(["train", "--config"])
        .arg(&config)
        .arg("--data")
        .arg(&data)
        .arg("--out")
        .arg(&out_dir)
        .output()
        .unwrap();
    assert!(!again.status.success());
    assert!(String::from_utf8_lossy(&again.stderr).contains("--resume"));
}

/// The paper-size detector config (YOLOv5s at 640 px, the YOLOv5 recipe) runs end to end: one
/// optimiser step on two images, its validation at 640, a checkpoint that `eval detect` scores.
#[test]
fn the_paper_detector_config_trains_one_step_at_640() {
    let repo = Path::new(env!("CARGO_MANIFEST_DIR"));
    let tmp = tempfile::tempdir().unwrap();
    let data = tmp.path().join("yolo");
    write_dataset(&data);
    let out_dir = tmp.path().join("run");
    let out = Command::new(env!("CARGO_BIN_EXE_matmap"))
        .args(["train", "--json", "--config"])
        .arg(repo.join("configs/train/yolo-paper.toml"))
        .arg("--data")
        .arg(&data)
        .arg("--out")
        .arg(&out_dir)
        .args(["--set", "epochs=1", "--set", "batch_size=2", "--set", "data.max_train_images=2"])
        .args(["--set", "data.max_val_images=2", "--set", "validation.batch_size=2"])
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let json: serde_json::Value = serde_json::from_slice(&out.stdout).expect("one JSON document");
    assert_eq!((json["train_images"].as_u64(), json["val_images"].as_u64()), (Some(2), Some(2)), "{json}");
    let meta: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out_dir.join("best/model.json")).unwrap()).unwrap();
    assert_eq!(meta["input_size"], 640, "{meta}");
    let eval = Command::new(env!("CARGO_BIN_EXE_matmap"))
        .args(["eval", "detect", "--json", "--checkpoint"])
        .arg(&out_dir)
        .arg("--data")
        .arg(&data)
        .output()
        .unwrap();
    assert!(eval.status.success(), "{}", String::from_utf8_lossy(&eval.stderr));
    let scored: serde_json::Value = serde_json::from_slice(&eval.stdout).unwrap();
    assert!(scored["map50"].as_f64().is_some_and(|m| (0.0..=1.0).contains(&m)), "{scored}");
}
