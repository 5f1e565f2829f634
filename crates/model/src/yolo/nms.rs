//! Class-aware non-maximum suppression (YOLOv5 `non_max_suppression`): greedy, highest score
//! first; a box suppresses only boxes of its own class whose IoU with it exceeds the threshold,
//! so a chair and a table that overlap are both kept.

use burn::config::Config;

use super::decode::DetectedBox;

/// Inference thresholds (YOLOv5 `detect.py` defaults: conf 0.25, IoU 0.45, 1000 detections;
/// `val.py` uses 300 and multi-label).
#[derive(Config, Debug)]
pub struct NmsConfig {
    /// Minimum objectness and minimum `obj · cls` score.
    #[config(default = 0.25)]
    pub conf_threshold: f32,
    /// Same-class boxes overlapping a kept box by more than this IoU are dropped.
    #[config(default = 0.45)]
    pub iou_threshold: f32,
    /// Detections kept per image.
    #[config(default = 300)]
    pub max_detections: usize,
    /// Candidates entering NMS per image, highest scores first (YOLOv5 `max_nms`).
    #[config(default = 30000)]
    pub max_candidates: usize,
    /// One candidate per class above the threshold instead of the best class only.
    #[config(default = false)]
    pub multi_label: bool,
}

impl NmsConfig {
    /// Checks the ranges; the message names the field.
    pub fn validate(&self) -> Result<(), String> {
        if !(0.0..=1.0).contains(&self.conf_threshold) {
            return Err(format!("nms.conf_threshold must be in [0, 1], got {}", self.conf_threshold));
        }
        if !(0.0..=1.0).contains(&self.iou_threshold) {
            return Err(format!("nms.iou_threshold must be in [0, 1], got {}", self.iou_threshold));
        }
        if self.max_detections == 0 || self.max_candidates == 0 {
            return Err("nms.max_detections and nms.max_candidates must be > 0".into());
        }
        Ok(())
    }
}

/// IoU of two `[x_min, y_min, x_max, y_max]` boxes (0 for empty boxes).
pub fn box_iou(a: [f32; 4], b: [f32; 4]) -> f32 {
    let iw = (a[2].min(b[2]) - a[0].max(b[0])).max(0.0);
    let ih = (a[3].min(b[3]) - a[1].max(b[1])).max(0.0);
    let inter = iw * ih;
    let area = |r: [f32; 4]| (r[2] - r[0]).max(0.0) * (r[3] - r[1]).max(0.0);
    let union = area(a) + area(b) - inter;
    if union > 0.0 { inter / union } else { 0.0 }
}

/// Class-aware greedy NMS on one image's candidates; returns at most `max_detections` boxes,
/// highest score first.
pub fn nms(mut candidates: Vec<DetectedBox>, config: &NmsConfig) -> Vec<DetectedBox> {
    candidates.retain(|d| d.score.is_finite() && d.bbox.iter().all(|v| v.is_finite()));
    candidates.sort_by(|a, b| b.score.total_cmp(&a.score));
    candidates.truncate(config.max_candidates);
    let mut kept: Vec<DetectedBox> = Vec::new();
    for d in candidates {
        if kept.len() == config.max_detections {
            break;
        }
        let suppressed =
            kept.iter().any(|k| k.class == d.class && box_iou(k.bbox, d.bbox) > config.iou_threshold);
        if !suppressed {
            kept.push(d);
        }
    }
    kept
}

#[cfg(test)]
mod tests {
    use super::*;

    fn det(bbox: [f32; 4], score: f32, class: usize) -> DetectedBox {
        DetectedBox { bbox, score, class }
    }

    #[test]
    fn iou_of_hand_made_boxes() {
        assert!((box_iou([0.0, 0.0, 2.0, 2.0], [1.0, 0.0, 3.0, 2.0]) - 1.0 / 3.0).abs() < 1e-6);
        assert_eq!(box_iou([0.0, 0.0, 1.0, 1.0], [2.0, 2.0, 3.0, 3.0]), 0.0);
    }

    #[test]
    fn overlapping_boxes_of_different_classes_are_both_kept() {
        let a = det([0.0, 0.0, 10.0, 10.0], 0.9, 0);
        let b = det([1.0, 1.0, 11.0, 11.0], 0.8, 1);
        let kept = nms(vec![b, a], &NmsConfig::new());
        assert_eq!(kept, vec![a, b]);
    }

    #[test]
    fn overlapping_boxes_of_the_same_class_keep_the_best() {
        let a = det([0.0, 0.0, 10.0, 10.0], 0.9, 0);
        let b = det([1.0, 1.0, 11.0, 11.0], 0.8, 0); // IoU 81/119 = 0.68 > 0.45
        let c = det([20.0, 20.0, 30.0, 30.0], 0.7, 0); // disjoint: kept
        let kept = nms(vec![c, b, a], &NmsConfig::new());
        assert_eq!(kept, vec![a, c]);
        // With a looser threshold the second box survives.
        let kept = nms(vec![c, b, a], &NmsConfig::new().with_iou_threshold(0.7));
        assert_eq!(kept, vec![a, b, c]);
    }

    #[test]
    fn max_detections_caps_the_output() {
        let boxes: Vec<DetectedBox> =
            (0..10).map(|i| det([i as f32 * 20.0, 0.0, i as f32 * 20.0 + 10.0, 10.0], 0.5, 0)).collect();
        assert_eq!(nms(boxes, &NmsConfig::new().with_max_detections(4)).len(), 4);
    }

    #[test]
    fn random_boxes_match_torchvision_batched_nms() {
        // testdata/nms_torchvision.json: torchvision.ops.batched_nms (class-aware) on 200 random
        // boxes of 4 classes (scripts/parity_yolo.py).
        let path =
            std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("src/yolo/testdata/nms_torchvision.json");
        let data: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
        let f = |v: &serde_json::Value| v.as_f64().unwrap() as f32;
        let candidates: Vec<DetectedBox> = data["boxes"]
            .as_array()
            .unwrap()
            .iter()
            .zip(data["scores"].as_array().unwrap())
            .zip(data["classes"].as_array().unwrap())
            .map(|((b, s), c)| {
                let b = b.as_array().unwrap();
                det([f(&b[0]), f(&b[1]), f(&b[2]), f(&b[3])], f(s), c.as_u64().unwrap() as usize)
            })
            .collect();
        let config = NmsConfig::new().with_iou_threshold(f(&data["iou_threshold"])).with_max_detections(1000);
        let kept = nms(candidates.clone(), &config);
        let want: Vec<DetectedBox> = data["keep"]
            .as_array()
            .unwrap()
            .iter()
            .map(|i| candidates[i.as_u64().unwrap() as usize])
            .collect();
        assert_eq!(kept.len(), want.len());
        assert_eq!(kept, want);
    }
}
