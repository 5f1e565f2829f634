//! Complete-IoU (Zheng et al., AAAI 2020), YOLOv5's box regression measure:
//! `CIoU = IoU − ρ²(b₁, b₂)/c² − α·v`, `v = 4/π² · (atan(w₂/h₂) − atan(w₁/h₁))²`,
//! `α = v / (v − IoU + 1)` (α held constant in the backward pass, as in YOLOv5).

use burn::tensor::Tensor;

/// Small constant of YOLOv5's `bbox_iou` that keeps divisions finite.
const EPS: f32 = 1e-7;

/// Row-wise CIoU of boxes `b1`, `b2`, both `[n, 4]` as centre-x, centre-y, width, height.
/// Returns `[n]`; differentiable in `b1` and `b2`.
pub fn ciou(b1: Tensor<2>, b2: Tensor<2>) -> Tensor<1> {
    let col = |t: &Tensor<2>, i: usize| t.clone().narrow(1, i, 1);
    let (x1, y1, w1, h1) = (col(&b1, 0), col(&b1, 1), col(&b1, 2), col(&b1, 3));
    let (x2, y2, w2, h2) = (col(&b2, 0), col(&b2, 1), col(&b2, 2), col(&b2, 3));
    let half = |t: &Tensor<2>| t.clone().mul_scalar(0.5);
    let (b1_x1, b1_x2) = (x1.clone() - half(&w1), x1 + half(&w1));
    let (b1_y1, b1_y2) = (y1.clone() - half(&h1), y1 + half(&h1));
    let (b2_x1, b2_x2) = (x2.clone() - half(&w2), x2 + half(&w2));
    let (b2_y1, b2_y2) = (y2.clone() - half(&h2), y2 + half(&h2));

    let inter_w =
        (b1_x2.clone().min_pair(b2_x2.clone()) - b1_x1.clone().max_pair(b2_x1.clone())).clamp_min(0.0);
    let inter_h =
        (b1_y2.clone().min_pair(b2_y2.clone()) - b1_y1.clone().max_pair(b2_y1.clone())).clamp_min(0.0);
    let inter = inter_w * inter_h;
    let h1 = h1.add_scalar(EPS);
    let h2 = h2.add_scalar(EPS);
    let union = w1.clone() * h1.clone() + w2.clone() * h2.clone() - inter.clone();
    let iou = inter / union.add_scalar(EPS);

    // Smallest enclosing box: diagonal² c², centre distance² ρ².
    let cw = b1_x2.clone().max_pair(b2_x2.clone()) - b1_x1.clone().min_pair(b2_x1.clone());
    let ch = b1_y2.clone().max_pair(b2_y2.clone()) - b1_y1.clone().min_pair(b2_y1.clone());
    let c2 = cw.square() + ch.square();
    let rho2 = ((b2_x1 + b2_x2 - b1_x1 - b1_x2).square() + (b2_y1 + b2_y2 - b1_y1 - b1_y2).square())
        .mul_scalar(0.25);
    let v = ((w2 / h2).atan() - (w1 / h1).atan()).square().mul_scalar(4.0 / std::f32::consts::PI.powi(2));
    let alpha = (v.clone() / (v.clone() - iou.clone()).add_scalar(1.0 + EPS)).detach();
    let out = iou - (rho2 / c2.add_scalar(EPS) + v * alpha);
    let [n, _] = out.dims();
    out.reshape([n])
}

#[cfg(test)]
mod tests {
    use super::*;
    use burn::tensor::Device;

    fn run(a: [f32; 4], b: [f32; 4]) -> f32 {
        let device = Device::flex();
        let t = |v: [f32; 4]| Tensor::<2>::from_floats([v], &device);
        ciou(t(a), t(b)).into_data().try_to_vec::<f32>().unwrap()[0]
    }

    #[test]
    fn identical_boxes_give_one() {
        assert!((run([5.0, 5.0, 4.0, 2.0], [5.0, 5.0, 4.0, 2.0]) - 1.0).abs() < 1e-5);
    }

    #[test]
    fn same_aspect_offset_boxes_match_hand_computation() {
        // Two 2×2 squares offset by 1 in x: intersection 1×2 = 2, union 6, IoU 1/3;
        // enclosing box 3×2, c² = 13, ρ² = 1; same aspect so v = 0.
        let expected = 1.0 / 3.0 - 1.0 / 13.0;
        let got = run([1.0, 1.0, 2.0, 2.0], [2.0, 1.0, 2.0, 2.0]);
        assert!((got - expected).abs() < 1e-5, "{got} vs {expected}");
    }

    #[test]
    fn aspect_penalty_matches_hand_computation() {
        // Concentric 2×2 and 4×2: IoU 4/8 = 0.5, ρ = 0,
        // v = 4/π²·(atan 2 − atan 1)², α = v / (v − 0.5 + 1).
        let v = 4.0 / std::f32::consts::PI.powi(2) * (2.0f32.atan() - 1.0f32.atan()).powi(2);
        let expected = 0.5 - v * v / (v + 0.5);
        let got = run([0.0, 0.0, 2.0, 2.0], [0.0, 0.0, 4.0, 2.0]);
        assert!((got - expected).abs() < 1e-5, "{got} vs {expected}");
    }

    #[test]
    fn disjoint_boxes_are_negative() {
        // No overlap: IoU 0, ρ² = 16, enclosing 6×2 so c² = 40 → CIoU = −0.4.
        let got = run([0.0, 0.0, 2.0, 2.0], [4.0, 0.0, 2.0, 2.0]);
        assert!((got + 0.4).abs() < 1e-5, "{got}");
    }

    #[test]
    fn random_boxes_match_torchvision() {
        // testdata/ciou_torchvision.json: torchvision.ops.complete_box_iou_loss on 64 random
        // pairs (scripts/parity_yolo.py), an implementation independent of this one.
        let path =
            std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("src/yolo/testdata/ciou_torchvision.json");
        let rows: Vec<serde_json::Value> =
            serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
        let vec4 = |v: &serde_json::Value| -> [f32; 4] {
            let a = v.as_array().unwrap();
            std::array::from_fn(|i| a[i].as_f64().unwrap() as f32)
        };
        let device = Device::flex();
        let rows4 = |key: &str| -> Tensor<2> {
            let flat: Vec<f32> = rows.iter().flat_map(|r| vec4(&r[key])).collect();
            Tensor::from_data(burn::tensor::TensorData::new(flat, [rows.len(), 4]), &device)
        };
        let got = ciou(rows4("b1"), rows4("b2")).into_data().try_to_vec::<f32>().unwrap();
        for (g, r) in got.iter().zip(&rows) {
            let want = r["ciou"].as_f64().unwrap() as f32;
            assert!((g - want).abs() < 1e-5, "{g} vs {want} for {r}");
        }
    }
}
