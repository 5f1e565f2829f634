//! `summary.md`: one page of tables from the stage records — classifier cross-validation per
//! material, trajectory ATE/RPE, per-material map IoU and mAP, the per-keyframe profile next to
//! the paper's, and the top-down picture of the labelled map.

use std::fmt::Write as _;

use matmap_data::profile::{Profile, StageSummary};

use super::DemoOptions;
use super::config::DemoConfig;
use super::records::{DemoRecords, MapRunRecord, MaterialRecord};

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

/// A figure with `digits` decimals, `–` where there is none.
fn f(x: Option<f64>, digits: usize) -> String {
    x.filter(|x| x.is_finite()).map_or("–".into(), |x| format!("{x:.digits$}"))
}

fn pct(x: Option<f64>) -> String {
    x.filter(|x| x.is_finite()).map_or("–".into(), |x| format!("{:.1} %", 100.0 * x))
}

fn n(x: usize) -> Option<f64> {
    Some(x as f64)
}

fn stage(p: &Profile, name: &str) -> StageSummary {
    match name {
        "obj" => p.obj,
        "mcn" => p.mcn,
        "vslam" => p.vslam,
        "cloud" => p.cloud,
        "voxm" => p.voxm,
        "propagation" => p.propagation,
        _ => p.total,
    }
}

/// The page, from the records of the six stages before it.
pub fn render(config: &DemoConfig, options: &DemoOptions, r: &DemoRecords, wall_s: f64) -> String {
    let mut s = String::new();
    write_page(&mut s, config, options, r, wall_s).expect("writing to a String cannot fail");
    s
}

fn write_page(
    w: &mut String,
    config: &DemoConfig,
    options: &DemoOptions,
    r: &DemoRecords,
    wall_s: f64,
) -> std::fmt::Result {
    let (out, config_path) = (&options.out, &options.config_path);
    let backend = format!("{:?}", options.backend);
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
    for (stage, secs) in &r.seconds {
        total += secs;
        writeln!(w, "| {stage} | {secs:.1} |")?;
    }
    writeln!(w, "| **all stages** | **{total:.1}** |\n")?;
    writeln!(
        w,
        "(this process: {wall_s:.1} s; stages reused from an earlier run count their original time)\n"
    )?;

    let world = &r.world;
    writeln!(w, "## World\n")?;
    writeln!(
        w,
        "Training rooms (seed {}): {} Washington-layout views of {} object instances in {} categories; YOLO set {} + {} images, {} boxes. \
         Held-out test room (seed {}): {} frames {}×{}, {} objects. Textures: {}.\n",
        config.train_seed,
        world.crop_views,
        world.crop_instances,
        world.crop_categories,
        world.yolo_train_images,
        world.yolo_val_images,
        world.yolo_boxes,
        config.test_seed,
        world.test_frames,
        world.test_width,
        world.test_height,
        world.test_objects,
        world.texture_source(),
    )?;

    let det = &r.detector;
    writeln!(w, "## Detector\n")?;
    writeln!(
        w,
        "`{}`: {} epochs on {} images, kept epoch {} (best validation mAP@0.5): mAP@0.5 {} (mAP@0.5:0.95 {}), {} images/s. Checkpoint `detector/best`, report `detector/report.md`, curves `detector/metrics.csv`.\n",
        det.name,
        det.epochs_completed,
        det.train_images,
        det.best_epoch,
        f(det.map50, 3),
        f(det.map50_95, 3),
        f(det.images_per_second, 1),
    )?;

    let unseen = if r.world.held_out_textures && r.world.textures_found > 0 {
        "its layouts and textures unseen in training"
    } else {
        "its layouts unseen in training"
    };
    writeln!(
        w,
        "On the held-out world (seed {}, {unseen}): mAP@0.5 **{}** (mAP@0.5:0.95 {}) on {} images (`detector/held-out.json`; target ≥ 0.60).\n",
        config.test_seed,
        f(det.held_out_map50, 3),
        f(det.held_out_map50_95, 3),
        det.held_out_images,
    )?;

    let cls = &r.classifier;
    writeln!(w, "## Material classifier\n")?;
    writeln!(
        w,
        "`{}` ({}): {} epochs on {} crops, kept epoch {} (best {}): accuracy {} on {}, macro F1 {}, {} images/s. Checkpoint `classifier/best`, curves `classifier/metrics.csv`.\n",
        cls.name,
        cls.architecture,
        cls.epochs_completed,
        cls.train_samples,
        cls.best_epoch,
        cls.best_metric.label(),
        pct(cls.valid_accuracy),
        cls.valid_samples,
        f(cls.valid_macro_f1, 3),
        f(cls.images_per_second, 1),
    )?;
    writeln!(
        w,
        "On the held-out world's crops ({unseen}): accuracy **{}**, macro F1 {} on {} crops (`classifier/held-out.json`; target ≥ 85 %, no material below 60 %).\n",
        pct(cls.held_out_accuracy),
        f(cls.held_out_macro_f1, 3),
        cls.held_out_samples,
    )?;
    if !cls.held_out_per_class.is_empty() {
        writeln!(w, "| material | held-out accuracy |\n|---|---|")?;
        for (material, acc) in &cls.held_out_per_class {
            writeln!(w, "| {material} | {} |", pct(Some(*acc)))?;
        }
        writeln!(w, "\n![held-out confusion matrix](classifier/held-out-confusion.png)\n")?;
    }
    match &r.cv {
        Some(cv) => {
            writeln!(
                w,
                "Cross-validation, {} instance-disjoint folds (`cv/report.md`, `cv/confusion.png`):\n",
                config.classifier.folds
            )?;
            // The report's own title is replaced by this section's.
            for line in cv.report_md.lines().filter(|l| !l.starts_with('#')) {
                writeln!(w, "{line}")?;
            }
            writeln!(w, "\n![confusion matrix](cv/confusion.png)\n")?;
        }
        None => writeln!(
            w,
            "Cross-validation not run (`classifier.folds = 0`; `--set classifier.folds=2` adds it, at the cost of one more training of the classifier).\n"
        )?,
    }

    let export = &r.export;
    writeln!(w, "## ONNX export\n")?;
    write!(
        w,
        "`export/classifier.onnx`: {} bytes, opset {}, {} nodes, batch {}. ",
        export.bytes,
        f(export.opset.map(|o| o as f64), 0),
        export.nodes,
        export.batch
    )?;
    match (&export.check, &export.check_skipped) {
        (Some(c), _) => writeln!(
            w,
            "ONNX Runtime check: max abs diff {:.2e} against Burn (tolerance {:.0e}).\n",
            c.max_abs_diff, c.tolerance
        )?,
        (None, Some(why)) => writeln!(w, "ONNX Runtime check skipped: {why}.\n")?,
        _ => writeln!(w)?,
    }

    let runs = &r.maps.runs;
    writeln!(w, "## Trajectory (held-out sequence)\n")?;
    writeln!(
        w,
        "| map | poses | detections | keyframes | frames without pose | ATE RMSE m | RPE trans. RMSE m ({} s) | RPE rot. RMSE ° |\n|---|---|---|---|---|---|---|---|",
        config.eval.rpe_delta_s
    )?;
    for run in runs {
        let t = run.trajectory.clone().unwrap_or_default();
        writeln!(
            w,
            "| {} | {:?} | {:?} | {} | {} | {} | {} | {} |",
            run.name,
            run.poses,
            run.detections,
            run.keyframes,
            run.frames_without_pose,
            f(t.ate_rmse, 4),
            f(t.rpe_translation_rmse, 4),
            f(t.rpe_rotation_rmse_deg, 3),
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
        "| map | points | objects (gt) | mean IoU | ceiling | coverage | material accuracy | geometric agreement | mAP@0.25 | mAP@0.5 |\n|---|---|---|---|---|---|---|---|---|---|"
    )?;
    for run in runs {
        let m = run.map.as_ref();
        writeln!(
            w,
            "| {} | {} | {} ({}) | {} | {} | {} | {} | {} | {} | {} |",
            run.name,
            run.points,
            f(m.and_then(|m| n(m.detected_objects)), 0),
            f(m.and_then(|m| n(m.gt_objects)), 0),
            f(m.and_then(|m| m.mean_iou), 3),
            f(m.and_then(|m| m.ceiling_mean_iou), 3),
            f(m.and_then(|m| m.coverage), 3),
            f(m.and_then(|m| m.material_accuracy), 3),
            f(m.and_then(|m| m.geometric_agreement), 3),
            f(m.and_then(|m| m.map25_material), 3),
            f(m.and_then(|m| m.map50_material), 3),
        )?;
    }
    if let Some(first) = runs.first() {
        write_per_material(w, first, runs)?;
        writeln!(w, "\n## Per-keyframe profile, map `{}` (ms)\n", first.name)?;
        writeln!(w, "| stage | mean | p95 | paper |\n|---|---|---|---|")?;
        for (name, paper) in PAPER_PROFILE_MS {
            let paper = paper.map_or("–".into(), |p| p.to_string());
            let st = stage(&first.profile, name);
            writeln!(w, "| {name} | {} | {} | {paper} |", f(Some(st.mean), 2), f(Some(st.p95), 2))?;
        }
        writeln!(
            w,
            "\nOurs: {} keyframes on this machine, backend {backend}; the paper's: GTX 1050 Ti laptop.\n",
            first.profile.keyframes,
        )?;
    }

    for run in runs {
        if let Some(e) = &run.eval_error {
            writeln!(w, "Map `{}` was not evaluated: {e}\n", run.name)?;
        }
    }
    writeln!(w, "## Top-down view of the labelled map `map/map.ply`\n")?;
    writeln!(w, "![top-down map](topdown.png)\n")?;
    let td = &r.maps.topdown;
    let names: Vec<String> = td.materials.iter().map(|(m, count)| format!("{m} ({count} points)")).collect();
    writeln!(
        w,
        "Orthographic, from above in the {} frame, {} m per pixel, {} points; materials: {}; grey: unlabelled structure.\n",
        td.frame,
        f(Some(td.metres_per_pixel), 4),
        td.points_drawn,
        if names.is_empty() { "none".to_string() } else { names.join(", ") }
    )?;

    writeln!(w, "## Files\n")?;
    writeln!(
        w,
        "- `map/`: `map.ply` (opens in CloudCompare, MeshLab, Open3D), `objects.json`, `trajectory.txt`, `profile.json`; every map in `maps/<name>/`"
    )?;
    let cv_runs = if r.cv.is_some() { ", `cv/<method>/fold-<k>/tensorboard`" } else { "" };
    writeln!(
        w,
        "- TensorBoard: `tensorboard --logdir {}` (runs `detector/tensorboard`, `classifier/tensorboard`{cv_runs})",
        out.display()
    )?;
    writeln!(
        w,
        "- `world/train/` (crops, YOLO set), `world/test/sequence/` (TUM layout + ground truth), `stages/*.json` (each stage's figures)"
    )
}

/// The paper's Table IV layout: per material of the first map, IoU and AP@0.25 of every map.
fn write_per_material(w: &mut String, first: &MapRunRecord, runs: &[MapRunRecord]) -> std::fmt::Result {
    writeln!(w, "\nPer material, map `{}` (the paper's Table IV layout; `map/`):\n", first.name)?;
    write!(w, "| material | #objects |")?;
    for run in runs {
        write!(w, " IoU {} | AP@0.25 {} |", run.name, run.name)?;
    }
    write!(w, "\n|---|---|")?;
    for _ in runs {
        write!(w, "---|---|")?;
    }
    writeln!(w)?;
    let per = |r: &MapRunRecord| r.map.as_ref().map(|m| m.per_material.clone()).unwrap_or_default();
    for m in per(first) {
        write!(w, "| {} | {} |", m.material, m.gt_objects)?;
        for run in runs {
            let row: Option<MaterialRecord> = per(run).into_iter().find(|x| x.material == m.material);
            write!(
                w,
                " {} | {} |",
                f(row.as_ref().and_then(|x| x.iou), 3),
                f(row.as_ref().and_then(|x| x.ap25), 3)
            )?;
        }
        writeln!(w)?;
    }
    Ok(())
}
