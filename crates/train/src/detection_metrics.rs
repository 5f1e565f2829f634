//! Detection accuracy of the OBJ stage (paper §III-A): VOC-style average precision per class at
//! IoU 0.5 and the COCO-style mean over IoU 0.50:0.05:0.95, the figures YOLOv5's `val.py` reports
//! (`mAP@0.5`, `mAP@0.5:0.95`). burn-train has no detection metric, so this is hand-written.
//!
//! Matching follows PASCAL VOC: the detections of one class in one image are taken best score
//! first; each is compared with that class's ground-truth box of highest IoU, and is a true
//! positive when that IoU reaches the threshold and the box is not matched yet, otherwise a false
//! positive. AP is the area under the precision envelope over all recall points (VOC 2010+):
//! `AP = Σ_k (r_k − r_{k−1}) · max_{j ≥ k} p_j`. A class without ground truth in the split has no
//! AP and is left out of the means; a class with ground truth but no detection has AP 0.

use matmap_model::yolo::{DetectedBox, box_iou};
use serde::Serialize;

/// The ten IoU thresholds 0.50, 0.55, …, 0.95 of `mAP@0.5:0.95`; index 0 is `AP@0.5`.
pub const IOU_THRESHOLDS: [f32; 10] = [0.5, 0.55, 0.6, 0.65, 0.7, 0.75, 0.8, 0.85, 0.9, 0.95];

/// One ground-truth box, in the same pixel frame as the detections.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GroundTruth {
    /// `[x_min, y_min, x_max, y_max]`.
    pub bbox: [f32; 4],
    /// Class index.
    pub class: usize,
}

/// Accumulates detections and ground truth image by image.
#[derive(Debug, Clone)]
pub struct DetectionEvaluator {
    /// Per class: (score, true positive at each of [`IOU_THRESHOLDS`]) of every detection.
    scored: Vec<Vec<(f32, [bool; 10])>>,
    /// Per class: number of ground-truth boxes.
    positives: Vec<usize>,
}

/// AP of one class.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ClassAp {
    pub class: String,
    /// Ground-truth boxes of the class.
    pub ground_truth: usize,
    /// Detections of the class.
    pub detections: usize,
    /// AP at IoU 0.5; `None` without ground truth.
    pub ap50: Option<f64>,
    /// Mean AP over IoU 0.50:0.95; `None` without ground truth.
    pub ap50_95: Option<f64>,
}

/// The whole evaluation.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct DetectionMetrics {
    pub per_class: Vec<ClassAp>,
    /// Mean of `ap50` over the classes with ground truth (0 when none has).
    pub map50: f64,
    /// Mean of `ap50_95` over the classes with ground truth.
    pub map50_95: f64,
    pub images: usize,
}

impl DetectionEvaluator {
    pub fn new(num_classes: usize) -> Self {
        DetectionEvaluator { scored: vec![Vec::new(); num_classes], positives: vec![0; num_classes] }
    }

    /// Adds one image. Detections and boxes of a class index outside the evaluator's range are
    /// ignored (they cannot come from a detector of this class list).
    pub fn add_image(&mut self, detections: &[DetectedBox], truths: &[GroundTruth]) {
        let num_classes = self.positives.len();
        for t in truths.iter().filter(|t| t.class < num_classes) {
            self.positives[t.class] += 1;
        }
        for class in 0..num_classes {
            let gts: Vec<[f32; 4]> = truths.iter().filter(|t| t.class == class).map(|t| t.bbox).collect();
            let mut dets: Vec<&DetectedBox> = detections.iter().filter(|d| d.class == class).collect();
            dets.sort_by(|a, b| b.score.total_cmp(&a.score));
            let mut matched = vec![[false; 10]; gts.len()];
            for d in dets {
                let best = gts
                    .iter()
                    .enumerate()
                    .map(|(i, g)| (i, box_iou(d.bbox, *g)))
                    .max_by(|a, b| a.1.total_cmp(&b.1));
                let mut tp = [false; 10];
                if let Some((i, iou)) = best {
                    for (k, thr) in IOU_THRESHOLDS.iter().enumerate() {
                        if iou >= *thr && !matched[i][k] {
                            matched[i][k] = true;
                            tp[k] = true;
                        }
                    }
                }
                self.scored[class].push((d.score, tp));
            }
        }
    }

    /// AP per class and the means; `classes` names the class indices.
    pub fn summary(&self, classes: &[String], images: usize) -> DetectionMetrics {
        let mut per_class = Vec::with_capacity(self.positives.len());
        for (class, (scored, &npos)) in self.scored.iter().zip(&self.positives).enumerate() {
            let name = classes.get(class).cloned().unwrap_or_else(|| class.to_string());
            let (ap50, ap50_95) = if npos == 0 {
                (None, None)
            } else {
                let mut sorted = scored.clone();
                sorted.sort_by(|a, b| b.0.total_cmp(&a.0));
                let aps: Vec<f64> = (0..IOU_THRESHOLDS.len())
                    .map(|k| {
                        let tp: Vec<bool> = sorted.iter().map(|s| s.1[k]).collect();
                        let (recall, precision) = precision_recall(&tp, npos);
                        average_precision(&recall, &precision)
                    })
                    .collect();
                (Some(aps[0]), Some(aps.iter().sum::<f64>() / aps.len() as f64))
            };
            per_class.push(ClassAp {
                class: name,
                ground_truth: npos,
                detections: scored.len(),
                ap50,
                ap50_95,
            });
        }
        let mean = |f: fn(&ClassAp) -> Option<f64>| {
            let v: Vec<f64> = per_class.iter().filter_map(f).collect();
            if v.is_empty() { 0.0 } else { v.iter().sum::<f64>() / v.len() as f64 }
        };
        let map50 = mean(|c| c.ap50);
        let map50_95 = mean(|c| c.ap50_95);
        DetectionMetrics { per_class, map50, map50_95, images }
    }
}

/// Cumulative recall and precision after each detection of a best-first list whose entries are
/// true (`true`) or false positives, with `positives` ground-truth boxes.
pub fn precision_recall(tp: &[bool], positives: usize) -> (Vec<f64>, Vec<f64>) {
    let (mut recall, mut precision) = (Vec::with_capacity(tp.len()), Vec::with_capacity(tp.len()));
    let mut hits = 0usize;
    for (i, &t) in tp.iter().enumerate() {
        hits += usize::from(t);
        recall.push(hits as f64 / positives.max(1) as f64);
        precision.push(hits as f64 / (i + 1) as f64);
    }
    (recall, precision)
}

/// VOC 2010+ all-point AP: the area under the precision envelope (precision made monotone
/// non-increasing from the right), with recall starting at 0.
pub fn average_precision(recall: &[f64], precision: &[f64]) -> f64 {
    let mut envelope: Vec<f64> = precision.to_vec();
    for i in (0..envelope.len().saturating_sub(1)).rev() {
        envelope[i] = envelope[i].max(envelope[i + 1]);
    }
    let mut ap = 0.0;
    let mut previous = 0.0;
    for (r, p) in recall.iter().zip(&envelope) {
        ap += (r - previous) * p;
        previous = *r;
    }
    ap
}

#[cfg(test)]
mod tests {
    use super::*;

    fn det(bbox: [f32; 4], score: f32, class: usize) -> DetectedBox {
        DetectedBox { bbox, score, class }
    }

    fn gt(bbox: [f32; 4], class: usize) -> GroundTruth {
        GroundTruth { bbox, class }
    }

    #[test]
    fn perfect_detections_score_one() {
        let mut e = DetectionEvaluator::new(2);
        e.add_image(&[det([0.0, 0.0, 10.0, 10.0], 0.9, 0)], &[gt([0.0, 0.0, 10.0, 10.0], 0)]);
        e.add_image(&[det([5.0, 5.0, 25.0, 15.0], 0.8, 1)], &[gt([5.0, 5.0, 25.0, 15.0], 1)]);
        let m = e.summary(&["a".into(), "b".into()], 2);
        assert_eq!((m.map50, m.map50_95), (1.0, 1.0));
        assert_eq!(m.per_class[1].ground_truth, 1);
    }

    #[test]
    fn hand_computed_voc_ap() {
        // One class, 3 ground-truth boxes; detections best first: TP, FP, TP, FP (a duplicate of
        // the first box), and one box never found.
        // Recall 1/3, 1/3, 2/3, 2/3; precision 1, 1/2, 2/3, 1/2; envelope 1, 2/3, 2/3, 1/2.
        // AP = 1/3·1 + 0·2/3 + 1/3·2/3 + 0 = 5/9.
        let truths =
            [gt([0.0, 0.0, 10.0, 10.0], 0), gt([20.0, 0.0, 30.0, 10.0], 0), gt([40.0, 0.0, 50.0, 10.0], 0)];
        let dets = [
            det([0.0, 0.0, 10.0, 10.0], 0.9, 0),
            det([60.0, 60.0, 70.0, 70.0], 0.8, 0),
            det([20.0, 0.0, 30.0, 10.0], 0.7, 0),
            det([0.5, 0.0, 10.0, 10.0], 0.6, 0),
        ];
        let mut e = DetectionEvaluator::new(1);
        e.add_image(&dets, &truths);
        let m = e.summary(&["x".into()], 1);
        assert!((m.per_class[0].ap50.unwrap() - 5.0 / 9.0).abs() < 1e-12, "{m:?}");
        let (r, p) = precision_recall(&[true, false, true, false], 3);
        assert_eq!(p, vec![1.0, 0.5, 2.0 / 3.0, 0.5]);
        assert!((r[3] - 2.0 / 3.0).abs() < 1e-12);
    }

    #[test]
    fn iou_thresholds_split_ap50_from_ap50_95() {
        // IoU of [0,0,10,10] with [0,0,10,8] is 0.8: a TP at 0.50..0.80 (7 of 10 thresholds).
        let mut e = DetectionEvaluator::new(1);
        e.add_image(&[det([0.0, 0.0, 10.0, 8.0], 0.5, 0)], &[gt([0.0, 0.0, 10.0, 10.0], 0)]);
        let m = e.summary(&["x".into()], 1);
        assert_eq!(m.map50, 1.0);
        assert!((m.map50_95 - 0.7).abs() < 1e-12, "{m:?}");
    }

    #[test]
    fn wrong_class_missing_and_empty_classes() {
        // Class 0: the box is found but labelled class 1 → AP(0) = 0, class 1 has no ground truth
        // (excluded from the mean), class 2 has a perfect hit: mAP = (0 + 1) / 2.
        let mut e = DetectionEvaluator::new(3);
        e.add_image(
            &[det([0.0, 0.0, 10.0, 10.0], 0.9, 1), det([20.0, 20.0, 30.0, 30.0], 0.4, 2)],
            &[gt([0.0, 0.0, 10.0, 10.0], 0), gt([20.0, 20.0, 30.0, 30.0], 2)],
        );
        let m = e.summary(&["a".into(), "b".into(), "c".into()], 1);
        assert_eq!(m.per_class[0].ap50, Some(0.0));
        assert_eq!(m.per_class[1].ap50, None);
        assert_eq!(m.per_class[1].detections, 1);
        assert!((m.map50 - 0.5).abs() < 1e-12);
        assert_eq!(DetectionEvaluator::new(2).summary(&[], 0).map50, 0.0);
    }

    #[test]
    fn ranking_across_images_matters() {
        // Image 1: a confident FP; image 2: a less confident TP. Best first: FP, TP →
        // recall 0, 1; precision 0, 1/2; AP = 1 · 1/2.
        let mut e = DetectionEvaluator::new(1);
        e.add_image(&[det([0.0, 0.0, 5.0, 5.0], 0.9, 0)], &[]);
        e.add_image(&[det([0.0, 0.0, 5.0, 5.0], 0.3, 0)], &[gt([0.0, 0.0, 5.0, 5.0], 0)]);
        assert!((e.summary(&["x".into()], 2).map50 - 0.5).abs() < 1e-12);
    }
}
