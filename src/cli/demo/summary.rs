//! `summary.md`: one page of tables from the stage records — classifier cross-validation per
//! material, trajectory ATE/RPE, per-material map IoU and mAP, the per-keyframe profile next to
//! the paper's, and the top-down picture of the labelled map.

use std::fmt::Write as _;
use std::path::Path;

use serde_json::{Value, json};

use super::STAGES;
use super::config::DemoConfig;

/// The paper's per-keyframe profile (§IV, GTX 1050 Ti laptop), in milliseconds; `cloud` (adding the
/// keyframe's points to the map) is not a stage of the paper's table (its VSLAM builds the cloud).
const PAPER_PROFILE_MS: [(&str, Option<f64>); 7] = [
    ("obj", Some(56.0)),
    ("mcn", Some(3.27)),
    ("vslam", Some(6.34)),
    ("cloud", None),
    ("voxm", Some(92.0)),
    ("propagation", Some(8.26)),
    ("total", Some(165.87)),
];

fn num(v: &Value, path: &str) -> Option<f64> {
    path.split('.').try_fold(v, |v, k| v.get(k)).and_then(Value::as_f64)
}

fn f(v: &Value, path: &str, digits: usize) -> String {
    num(v, path).map_or("–".into(), |x| format!("{x:.digits$}"))
}

fn pct(v: &Value, path: &str) -> String {
    num(v, path).map_or("–".into(), |x| format!("{:.1} %", 100.0 * x))
}

pub fn write(
    config: &DemoConfig,
    config_path: &Path,
    out: &Path,
    records: &[Value],
    wall_s: f64,
    backend: &str,
) -> anyhow::Result<Value> {
    let rec = |stage: &str| STAGES.iter().position(|s| *s == stage).and_then(|i| records.get(i)).cloned();
    let (world, det, cls, cv, export, maps) = (
        rec("world").unwrap_or_default(),
        rec("detector").unwrap_or_default(),
        rec("classifier").unwrap_or_default(),
        rec("cv").unwrap_or_default(),
        rec("export").unwrap_or_default(),
        rec("maps").unwrap_or_default(),
    );
    let mut s = String::new();
    let w = &mut s;
    writeln!(w, "# matmap demo — {}\n", config.name)?;
    writeln!(
        w,
        "Config `{}`, everything synthetic (`matmap synth`): **not comparable to the paper's real-robot numbers.** \
         Regenerate with `matmap demo --out {} --config {} --force`.\n",
        config_path.display(),
        out.display(),
        config_path.display()
    )?;

    writeln!(w, "## Stages\n\n| stage | wall s |\n|---|---|")?;
    let mut total = 0.0;
    for (stage, r) in STAGES.iter().zip(records) {
        let secs = num(r, "seconds").unwrap_or(0.0);
        total += secs;
        writeln!(w, "| {stage} | {secs:.1} |")?;
    }
    writeln!(w, "| **all stages** | **{total:.1}** |\n")?;
    writeln!(
        w,
        "(this process: {wall_s:.1} s; stages reused from an earlier run count their original time)\n"
    )?;

    writeln!(w, "## World\n")?;
    writeln!(
        w,
        "Training rooms (seed {}): {} Washington-layout views of {} object instances in {} categories; YOLO set {} + {} images, {} boxes. \
         Held-out test room (seed {}): {} frames {}×{}, {} objects.\n",
        config.train_seed,
        f(&world, "train.crops.views", 0),
        f(&world, "train.crops.instances", 0),
        f(&world, "train.crops.categories", 0),
        f(&world, "train.yolo.train_images", 0),
        f(&world, "train.yolo.val_images", 0),
        f(&world, "train.yolo.boxes", 0),
        config.test_seed,
        f(&world, "test.sequence.frames", 0),
        f(&world, "test.camera.width", 0),
        f(&world, "test.camera.height", 0),
        f(&world, "test.sequence.objects", 0),
    )?;

    writeln!(w, "## Detector\n")?;
    writeln!(
        w,
        "`{}`: {} epochs on {} images, validation mAP@0.5 {} (mAP@0.5:0.95 {}), {} images/s. Checkpoint `detector/model`, report `detector/report.md`.\n",
        det.get("name").and_then(Value::as_str).unwrap_or("?"),
        f(&det, "epochs", 0),
        f(&det, "train_images", 0),
        f(&det, "map50", 3),
        f(&det, "map50_95", 3),
        f(&det, "images_per_second", 1),
    )?;

    writeln!(w, "## Material classifier\n")?;
    writeln!(
        w,
        "`{}` ({}): {} epochs on {} crops, validation accuracy {} on {}, macro F1 {}, {} images/s. Checkpoint `classifier/model`.\n",
        cls.get("name").and_then(Value::as_str).unwrap_or("?"),
        cls.get("architecture").and_then(Value::as_str).unwrap_or("?"),
        f(&cls, "epochs", 0),
        f(&cls, "train_samples", 0),
        pct(&cls, "valid_accuracy"),
        f(&cls, "valid_samples", 0),
        f(&cls, "valid_macro_f1", 3),
        f(&cls, "images_per_second", 1),
    )?;
    writeln!(
        w,
        "Cross-validation, {} instance-disjoint folds (`cv/report.md`, `cv/confusion.png`):\n",
        config.classifier.folds
    )?;
    let table = cv.get("report_md").and_then(Value::as_str).unwrap_or("");
    // The report's own title is replaced by this section's.
    for line in table.lines().filter(|l| !l.starts_with('#')) {
        writeln!(w, "{line}")?;
    }
    writeln!(w, "\n![confusion matrix](cv/confusion.png)\n")?;

    writeln!(w, "## ONNX export\n")?;
    write!(
        w,
        "`export/classifier.onnx`: {} bytes, opset {}, {} nodes, batch {}. ",
        f(&export, "bytes", 0),
        f(&export, "opset", 0),
        f(&export, "nodes", 0),
        f(&export, "batch", 0)
    )?;
    match (export.get("check"), export.get("check_skipped").and_then(Value::as_str)) {
        (Some(c), _) => writeln!(
            w,
            "ONNX Runtime check: max abs diff {:.2e} against Burn (tolerance {:.0e}).\n",
            num(c, "max_abs_diff").unwrap_or(f64::NAN),
            num(c, "tolerance").unwrap_or(f64::NAN)
        )?,
        (None, Some(why)) => writeln!(w, "ONNX Runtime check skipped: {why}.\n")?,
        _ => writeln!(w)?,
    }

    let empty = vec![];
    let runs = maps.get("runs").and_then(Value::as_array).unwrap_or(&empty);
    writeln!(w, "## Trajectory (held-out sequence)\n")?;
    writeln!(
        w,
        "| map | poses | detections | keyframes | frames without pose | ATE RMSE m | RPE trans. RMSE m ({} s) | RPE rot. RMSE ° |\n|---|---|---|---|---|---|---|---|",
        config.eval.rpe_delta_s
    )?;
    for r in runs {
        writeln!(
            w,
            "| {} | {} | {} | {} | {} | {} | {} | {} |",
            r["name"].as_str().unwrap_or("?"),
            r["poses"].as_str().unwrap_or("?"),
            r["detections"].as_str().unwrap_or("?"),
            f(r, "keyframes", 0),
            f(r, "frames_without_pose", 0),
            f(r, "ate.rmse", 4),
            f(r, "rpe.translation.rmse", 4),
            f(r, "rpe.rotation.rmse", 3),
        )?;
    }

    writeln!(w, "\n## Semantic map\n")?;
    writeln!(
        w,
        "Voxels of {} m, maps aligned to the ground truth by {:?} (see `matmap eval map --align`).\n",
        config.eval.voxel, config.eval.align
    )?;
    writeln!(
        w,
        "| map | points | objects (gt) | mean IoU | coverage | mAP@0.25 | mAP@0.5 |\n|---|---|---|---|---|---|---|"
    )?;
    for r in runs {
        writeln!(
            w,
            "| {} | {} | {} ({}) | {} | {} | {} | {} |",
            r["name"].as_str().unwrap_or("?"),
            f(r, "points", 0),
            f(r, "map.detected_objects", 0),
            f(r, "map.gt_objects", 0),
            f(r, "map.mean_iou", 3),
            f(r, "map.coverage", 3),
            f(r, "map.map25_material", 3),
            f(r, "map.map50_material", 3),
        )?;
    }
    if let Some(first) = runs.first() {
        let name = first["name"].as_str().unwrap_or("?");
        writeln!(w, "\nPer material, map `{name}` (the paper's Table IV layout; `map/`):\n")?;
        write!(w, "| material | #objects |")?;
        for r in runs {
            write!(
                w,
                " IoU {} | AP@0.25 {} |",
                r["name"].as_str().unwrap_or("?"),
                r["name"].as_str().unwrap_or("?")
            )?;
        }
        write!(w, "\n|---|---|")?;
        for _ in runs {
            write!(w, "---|---|")?;
        }
        writeln!(w)?;
        let per = |r: &Value| r["map"]["per_material"].as_array().cloned().unwrap_or_default();
        for m in per(first) {
            let material = m["material"].as_str().unwrap_or("?").to_string();
            write!(w, "| {material} | {} |", f(&m, "gt_objects", 0))?;
            for r in runs {
                let row = per(r).into_iter().find(|x| x["material"].as_str() == Some(material.as_str()));
                let row = row.unwrap_or(json!({}));
                write!(w, " {} | {} |", f(&row, "iou", 3), f(&row, "ap25", 3))?;
            }
            writeln!(w)?;
        }
        writeln!(w, "\n## Per-keyframe profile, map `{name}` (ms)\n")?;
        writeln!(w, "| stage | mean | p95 | paper |\n|---|---|---|---|")?;
        for (stage, paper) in PAPER_PROFILE_MS {
            let paper = paper.map_or("–".into(), |p| p.to_string());
            writeln!(
                w,
                "| {stage} | {} | {} | {paper} |",
                f(first, &format!("profile.{stage}.mean"), 2),
                f(first, &format!("profile.{stage}.p95"), 2)
            )?;
        }
        writeln!(
            w,
            "\nOurs: {} keyframes on this machine, backend {backend}; the paper's: GTX 1050 Ti laptop.\n",
            f(first, "profile.keyframes", 0),
        )?;
    }

    for r in runs.iter().filter(|r| r.get("eval_error").is_some()) {
        writeln!(
            w,
            "Map `{}` was not evaluated: {}\n",
            r["name"].as_str().unwrap_or("?"),
            r["eval_error"].as_str().unwrap_or("?")
        )?;
    }
    writeln!(w, "## Top-down view of the labelled map `map/map.ply`\n")?;
    writeln!(w, "![top-down map](topdown.png)\n")?;
    let td = &maps["topdown"];
    if let Some(ms) = td["materials"].as_array() {
        let names: Vec<String> = ms
            .iter()
            .filter_map(|m| Some(format!("{} ({} points)", m.get(0)?.as_str()?, m.get(1)?.as_u64()?)))
            .collect();
        writeln!(
            w,
            "Orthographic, from above in the {} frame, {} m per pixel, {} points; materials: {}; grey: unlabelled structure.\n",
            maps["topdown_frame"].as_str().unwrap_or("?"),
            f(td, "metres_per_pixel", 4),
            f(td, "points_drawn", 0),
            if names.is_empty() { "none".to_string() } else { names.join(", ") }
        )?;
    }

    writeln!(w, "## Files\n")?;
    writeln!(
        w,
        "- `map/`: `map.ply` (opens in CloudCompare, MeshLab, Open3D), `objects.json`, `trajectory.txt`, `profile.json`; every map in `maps/<name>/`"
    )?;
    writeln!(
        w,
        "- TensorBoard: `tensorboard --logdir {}` (runs `detector/tensorboard`, `classifier/tensorboard`, `cv/<method>/fold-<k>/tensorboard`)",
        out.display()
    )?;
    writeln!(
        w,
        "- `world/train/` (crops, YOLO set), `world/test/sequence/` (TUM layout + ground truth), `stages/*.json` (each stage's figures)"
    )?;
    matmap_data::fsutil::write_atomic(&out.join("summary.md"), s.as_bytes())?;
    Ok(json!({ "summary": out.join("summary.md") }))
}
