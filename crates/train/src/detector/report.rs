//! `report.md` of a detector run: the validation AP per class (Markdown table in the layout of
//! YOLOv5 `val.py`'s per-class print-out) and the epoch history.

use std::fmt::Write as _;
use std::path::Path;

use super::train::{DetectorTrainSummary, EpochRecord};
use crate::error::Result;

fn cell(v: Option<f64>) -> String {
    v.map_or_else(|| "–".to_string(), |x| format!("{x:.4}"))
}

/// The report text.
pub fn report_markdown(summary: &DetectorTrainSummary, history: &[EpochRecord]) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "# Detector training: {}\n", summary.name);
    let _ = writeln!(
        s,
        "Model `{}`, data `{}`: {} training and {} validation images, {} epochs{}.\n",
        summary.architecture,
        summary.data.display(),
        summary.train_images,
        summary.val_images,
        summary.epochs,
        if summary.resumed_from > 0 {
            format!(" (resumed after epoch {})", summary.resumed_from)
        } else {
            String::new()
        }
    );
    let _ = writeln!(
        s,
        "**Validation mAP@0.5 {:.4}, mAP@0.5:0.95 {:.4}** (VOC all-point AP; classes without validation boxes are left out). \
         Training {:.2} images/s; wall time {:.1} s.\n",
        summary.map50, summary.map50_95, summary.images_per_second, summary.wall_seconds
    );
    let _ = writeln!(
        s,
        "## Per class\n\n| class | boxes | detections | AP@0.5 | AP@0.5:0.95 |\n|---|---:|---:|---:|---:|"
    );
    for c in &summary.validation.per_class {
        let _ = writeln!(
            s,
            "| {} | {} | {} | {} | {} |",
            c.class,
            c.ground_truth,
            c.detections,
            cell(c.ap50),
            cell(c.ap50_95)
        );
    }
    let _ = writeln!(
        s,
        "\n## Epochs\n\n| epoch | loss | box | obj | cls | lr | images/s | mAP@0.5 | mAP@0.5:0.95 |\n|---:|---:|---:|---:|---:|---:|---:|---:|---:|"
    );
    for r in history {
        let _ = writeln!(
            s,
            "| {} | {:.4} | {:.4} | {:.4} | {:.4} | {:.2e} | {:.2} | {} | {} |",
            r.epoch,
            r.loss,
            r.box_loss,
            r.obj_loss,
            r.cls_loss,
            r.learning_rate,
            r.images_per_second,
            cell(r.map50),
            cell(r.map50_95)
        );
    }
    s
}

/// Writes the report atomically.
pub fn write_report(path: &Path, summary: &DetectorTrainSummary, history: &[EpochRecord]) -> Result<()> {
    matmap_data::fsutil::write_atomic(path, report_markdown(summary, history).as_bytes())?;
    Ok(())
}
