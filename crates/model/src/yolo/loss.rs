//! The YOLOv5 loss (`ComputeLoss`): for every scale `i`,
//! `L_box = mean(1 − CIoU(p̂, t))` over the positives of `build_targets`,
//! `L_obj = balance_i · BCE(σ⁻¹ obj, IoU⁺)` over all anchors and cells (positives take the
//! detached, clamped CIoU as their target),
//! `L_cls = BCE(cls logits, one-hot)` over the positives;
//! `L = N · (λ_box ΣL_box + λ_obj ΣL_obj + λ_cls ΣL_cls)` with batch size `N`.
//! The gains are rescaled as YOLOv5's `train.py` does: `λ_box · 3/nl`,
//! `λ_cls · C/80 · 3/nl`, `λ_obj · (S/640)² · 3/nl`.

use burn::config::Config;
use burn::tensor::activation::{relu, sigmoid};
use burn::tensor::{Int, Tensor, TensorData};

use super::anchors::AnchorSet;
use super::batch::TargetBox;
use super::ciou::ciou;
use super::targets::{Assignment, build_targets};

/// Loss hyper-parameters (YOLOv5 `hyp.scratch-low.yaml`).
#[derive(Config, Debug)]
pub struct YoloLossConfig {
    /// Box-loss gain.
    #[config(default = 0.05)]
    pub box_gain: f32,
    /// Objectness-loss gain.
    #[config(default = 1.0)]
    pub obj_gain: f32,
    /// Class-loss gain.
    #[config(default = 0.5)]
    pub cls_gain: f32,
    /// Anchor-matching threshold on the width/height ratio.
    #[config(default = 4.0)]
    pub anchor_t: f32,
    /// Objectness weight per scale P3, P4, P5.
    #[config(default = "[4.0, 1.0, 0.4]")]
    pub balance: [f32; 3],
    /// Label smoothing ε of the class targets (positive 1 − ε/2, negative ε/2).
    #[config(default = 0.0)]
    pub label_smoothing: f32,
}

impl YoloLossConfig {
    /// Checks the ranges; the message names the field.
    pub fn validate(&self) -> Result<(), String> {
        let gains = [self.box_gain, self.obj_gain, self.cls_gain];
        if gains.iter().chain(&self.balance).any(|g| !(g.is_finite() && *g >= 0.0)) {
            return Err("loss gains and balance must be finite and >= 0".into());
        }
        if !(self.anchor_t > 1.0 && self.anchor_t.is_finite()) {
            return Err(format!("loss.anchor_t must be > 1, got {}", self.anchor_t));
        }
        if !(0.0..1.0).contains(&self.label_smoothing) {
            return Err(format!("loss.label_smoothing must be in [0, 1), got {}", self.label_smoothing));
        }
        Ok(())
    }
}

/// The loss and its three parts (the parts detached, for logging).
#[derive(Debug, Clone)]
pub struct YoloLossOutput {
    /// Total loss `N · (box + obj + cls)`, differentiable, shape `[1]`.
    pub loss: Tensor<1>,
    /// Weighted box part.
    pub box_loss: Tensor<1>,
    /// Weighted objectness part.
    pub obj_loss: Tensor<1>,
    /// Weighted class part.
    pub cls_loss: Tensor<1>,
}

/// The YOLOv5 loss for one detector configuration.
#[derive(Debug, Clone)]
pub struct YoloLoss {
    anchors: AnchorSet,
    num_classes: usize,
    anchor_t: f32,
    balance: [f32; 3],
    box_gain: f32,
    obj_gain: f32,
    cls_gain: f32,
    positive: f32,
    negative: f32,
}

/// `mean(BCE(σ(x), t))` computed stably from logits: `max(x, 0) − x·t + ln(1 + e^(−|x|))`.
fn bce_with_logits<const D: usize>(logits: Tensor<D>, targets: Tensor<D>) -> Tensor<1> {
    let softplus = logits.clone().abs().neg().exp().log1p();
    (relu(logits.clone()) - logits * targets + softplus).mean()
}

impl YoloLoss {
    /// The loss for a detector with `anchors`, `num_classes` classes and a square input of
    /// `input_size` pixels.
    pub fn new(config: &YoloLossConfig, anchors: AnchorSet, num_classes: usize, input_size: usize) -> Self {
        let nl = anchors.levels() as f32;
        let layers = 3.0 / nl;
        let size = input_size as f32 / 640.0;
        Self {
            anchors,
            num_classes,
            anchor_t: config.anchor_t,
            balance: config.balance,
            box_gain: config.box_gain * layers,
            obj_gain: config.obj_gain * size * size * layers,
            cls_gain: config.cls_gain * num_classes as f32 / 80.0 * layers,
            positive: 1.0 - 0.5 * config.label_smoothing,
            negative: 0.5 * config.label_smoothing,
        }
    }

    /// The loss of raw head outputs (each `[N, A, H, W, 5 + C]`, P3 first) against `targets`.
    /// Targets whose image index or class is outside the batch or the class list take no part
    /// (the dataset reader and the batcher never produce such rows).
    pub fn forward(&self, outputs: &[Tensor<5>], targets: &[TargetBox]) -> YoloLossOutput {
        let device = outputs[0].device();
        let batch = outputs[0].dims()[0];
        let zero = || Tensor::<1>::zeros([1], &device);
        let (mut lbox, mut lobj, mut lcls) = (zero(), zero(), zero());
        for (level, p) in outputs.iter().enumerate() {
            let [n, na, ny, nx, no] = p.dims();
            let cells = n * na * ny * nx;
            let flat = p.clone().reshape([cells, no]);
            let assigned: Vec<Assignment> =
                build_targets(targets, &self.anchors, level, [ny, nx], self.anchor_t)
                    .into_iter()
                    .filter(|a| a.image < n && a.class < self.num_classes)
                    .collect();
            let mut tobj = vec![0.0f32; cells];
            if !assigned.is_empty() {
                let index: Vec<i64> = assigned
                    .iter()
                    .map(|a| (((a.image * na + a.anchor) * ny + a.gj) * nx + a.gi) as i64)
                    .collect();
                let k = assigned.len();
                let picked = flat
                    .clone()
                    .select(0, Tensor::<1, Int>::from_data(TensorData::new(index.clone(), [k]), &device));
                let rows = |f: &dyn Fn(&Assignment) -> [f32; 2]| {
                    let v: Vec<f32> = assigned.iter().flat_map(f).collect();
                    Tensor::<2>::from_data(TensorData::new(v, [k, 2]), &device)
                };
                let pxy = sigmoid(picked.clone().narrow(1, 0, 2)).mul_scalar(2.0).sub_scalar(0.5);
                let pwh =
                    sigmoid(picked.clone().narrow(1, 2, 2)).mul_scalar(2.0).square() * rows(&|a| a.anchor_wh);
                let tbox = Tensor::cat(
                    vec![rows(&|a| [a.tbox[0], a.tbox[1]]), rows(&|a| [a.tbox[2], a.tbox[3]])],
                    1,
                );
                let iou = ciou(Tensor::cat(vec![pxy, pwh], 1), tbox);
                lbox = lbox + iou.clone().neg().add_scalar(1.0).mean();
                // Objectness target: the detached CIoU, clamped at 0; later duplicates win.
                let iou: Vec<f32> =
                    iou.detach().into_data().try_into_vec_as::<f32>().unwrap_or_else(|_| vec![0.0; k]);
                for (&cell, &v) in index.iter().zip(&iou) {
                    tobj[cell as usize] = v.max(0.0);
                }
                if self.num_classes > 1 {
                    let mut t = vec![self.negative; k * self.num_classes];
                    for (row, a) in assigned.iter().enumerate() {
                        t[row * self.num_classes + a.class] = self.positive;
                    }
                    let t = Tensor::<2>::from_data(TensorData::new(t, [k, self.num_classes]), &device);
                    lcls = lcls + bce_with_logits(picked.narrow(1, 5, self.num_classes), t);
                }
            }
            let tobj = Tensor::<1>::from_data(TensorData::new(tobj, [cells]), &device);
            let pobj = flat.narrow(1, 4, 1).reshape([cells]);
            lobj = lobj + bce_with_logits(pobj, tobj).mul_scalar(self.balance[level]);
        }
        let lbox = lbox.mul_scalar(self.box_gain);
        let lobj = lobj.mul_scalar(self.obj_gain);
        let lcls = lcls.mul_scalar(self.cls_gain);
        let loss = (lbox.clone() + lobj.clone() + lcls.clone()).mul_scalar(batch as f32);
        YoloLossOutput { loss, box_loss: lbox.detach(), obj_loss: lobj.detach(), cls_loss: lcls.detach() }
    }
}

/// A `[1]` tensor's value, for logging and tests.
pub fn scalar(t: &Tensor<1>) -> f32 {
    t.to_data().try_into_vec_as::<f32>().ok().and_then(|v| v.first().copied()).unwrap_or(f32::NAN)
}

#[cfg(test)]
mod tests {
    use super::*;
    use burn::tensor::Device;

    fn anchors() -> AnchorSet {
        AnchorSet::new(
            [
                [[10.0, 13.0], [16.0, 30.0], [33.0, 23.0]],
                [[30.0, 61.0], [62.0, 45.0], [59.0, 119.0]],
                [[116.0, 90.0], [156.0, 198.0], [373.0, 326.0]],
            ],
            [8.0, 16.0, 32.0],
        )
    }

    fn outputs(device: &Device, fill: f32, nc: usize) -> Vec<Tensor<5>> {
        [8, 4, 2].map(|g| Tensor::<5>::full([1, 3, g, g, 5 + nc], fill, device)).to_vec()
    }

    #[test]
    fn bce_with_logits_matches_the_formula() {
        let device = Device::flex();
        let x = Tensor::<1>::from_floats([2.0, -1.0], &device);
        let t = Tensor::<1>::from_floats([1.0, 0.25], &device);
        let s = |v: f32| 1.0 / (1.0 + (-v).exp());
        let want = -(s(2.0).ln() + 0.25 * s(-1.0).ln() + 0.75 * (1.0 - s(-1.0)).ln()) / 2.0;
        assert!((scalar(&bce_with_logits(x, t)) - want).abs() < 1e-6);
    }

    #[test]
    fn without_targets_only_objectness_remains_with_yolov5_balance() {
        // All logits 0: per-cell BCE = ln 2 on every scale, balance 4 + 1 + 0.4, obj gain
        // (64/640)² · 1.0, batch 1.
        let device = Device::flex();
        let loss = YoloLoss::new(&YoloLossConfig::new(), anchors(), 3, 64);
        let out = loss.forward(&outputs(&device, 0.0, 3), &[]);
        assert_eq!(scalar(&out.box_loss), 0.0);
        assert_eq!(scalar(&out.cls_loss), 0.0);
        let want = 2f32.ln() * 5.4 * 0.01;
        assert!((scalar(&out.obj_loss) - want).abs() < 1e-6);
        assert!((scalar(&out.loss) - want).abs() < 1e-6);
    }

    #[test]
    fn a_target_adds_box_and_class_terms() {
        // A 16×16 px box at the centre of a 64 px input matches P3 and P4 anchors; with all
        // logits 0 each positive predicts a box of its anchor's size at offset 0.5, so
        // CIoU < 1 and the class BCE is ln 2.
        let device = Device::flex();
        let loss = YoloLoss::new(&YoloLossConfig::new(), anchors(), 3, 64);
        let t = TargetBox { image: 0, class: 1, cx: 0.5, cy: 0.5, w: 0.25, h: 0.25 };
        let out = loss.forward(&outputs(&device, 0.0, 3), &[t]);
        let lbox = scalar(&out.box_loss);
        assert!(lbox > 0.0 && lbox < 2.0 * 0.05 * 2.0, "{lbox}");
        // ln 2 per scale with positives (P3 and P4; P5's anchors are > 4× the box), gain
        // 0.5 · 3/80.
        let lcls = scalar(&out.cls_loss);
        let want = 2.0 * 2f32.ln() * 0.5 * 3.0 / 80.0;
        assert!((lcls - want).abs() < 1e-6, "{lcls} vs {want}");
        let total = scalar(&out.box_loss) + scalar(&out.obj_loss) + lcls;
        assert!((scalar(&out.loss) - total).abs() < 1e-6);
    }
}
