//! YOLOv5 box decoding (Detect, inference branch): for raw output `t` of anchor `a` in cell
//! `(gx, gy)` of a scale with stride `s`,
//! `xy = (2σ(t_xy) − 0.5 + (gx, gy))·s`, `wh = (2σ(t_wh))²·anchor_a`,
//! and the score of class `c` is `σ(t_obj)·σ(t_c)`.

use burn::tensor::Tensor;
use burn::tensor::activation::sigmoid;

use super::anchors::AnchorSet;

/// One detected box in input pixels.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DetectedBox {
    /// `[x_min, y_min, x_max, y_max]` in input pixels.
    pub bbox: [f32; 4],
    /// `objectness · class probability`.
    pub score: f32,
    /// Class index.
    pub class: usize,
}

/// Decodes raw head outputs (each `[N, A, H, W, 5 + C]`, in the order of `anchors`' scales) to
/// candidate boxes per image: boxes with objectness and score above `conf_threshold`, best class
/// only or — with `multi_label` — every class above the threshold (YOLOv5 `multi_label`).
pub fn decode(
    outputs: &[Tensor<5>],
    anchors: &AnchorSet,
    conf_threshold: f32,
    multi_label: bool,
) -> Vec<Vec<DetectedBox>> {
    let batch = outputs.first().map(|o| o.dims()[0]).unwrap_or(0);
    let mut per_image = vec![Vec::new(); batch];
    for (level, out) in outputs.iter().enumerate() {
        let dims = out.dims();
        let values = sigmoid(out.clone()).into_data().try_into_vec_as::<f32>().unwrap_or_default();
        decode_level(&values, dims, anchors, level, conf_threshold, multi_label, &mut per_image);
    }
    per_image
}

/// Decodes one scale from its sigmoid-activated values laid out as `dims = [N, A, H, W, 5 + C]`.
fn decode_level(
    values: &[f32],
    dims: [usize; 5],
    anchors: &AnchorSet,
    level: usize,
    conf_threshold: f32,
    multi_label: bool,
    per_image: &mut [Vec<DetectedBox>],
) {
    let [n, na, ny, nx, no] = dims;
    let stride = anchors.stride(level);
    for (cell, v) in values.chunks_exact(no).enumerate().take(n * na * ny * nx) {
        let obj = v[4];
        if obj <= conf_threshold {
            continue;
        }
        let gi = cell % nx;
        let gj = (cell / nx) % ny;
        let a = (cell / (nx * ny)) % na;
        let image = cell / (nx * ny * na);
        let [aw, ah] = anchors.pixels(level, a);
        let cx = (v[0] * 2.0 - 0.5 + gi as f32) * stride;
        let cy = (v[1] * 2.0 - 0.5 + gj as f32) * stride;
        let w = (v[2] * 2.0).powi(2) * aw;
        let h = (v[3] * 2.0).powi(2) * ah;
        let bbox = [cx - w / 2.0, cy - h / 2.0, cx + w / 2.0, cy + h / 2.0];
        let scores = v[5..].iter().map(|c| c * obj).enumerate();
        if multi_label {
            per_image[image].extend(
                scores.filter(|&(_, s)| s > conf_threshold).map(|(class, score)| DetectedBox {
                    bbox,
                    score,
                    class,
                }),
            );
        } else if let Some((class, score)) = scores.reduce(|best, x| if x.1 > best.1 { x } else { best })
            && score > conf_threshold
        {
            per_image[image].push(DetectedBox { bbox, score, class });
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use burn::tensor::{Device, TensorData};

    #[test]
    fn hand_made_prediction_decodes_to_the_expected_box() {
        // One image, 2 classes, scale P4 (stride 16) on a 2×3 grid; every logit strongly
        // negative except anchor 1 at row 1, column 2.
        let anchors = AnchorSet::new(
            [
                [[10.0, 13.0], [16.0, 30.0], [33.0, 23.0]],
                [[30.0, 61.0], [62.0, 45.0], [59.0, 119.0]],
                [[116.0, 90.0], [156.0, 198.0], [373.0, 326.0]],
            ],
            [8.0, 16.0, 32.0],
        );
        let (na, ny, nx, no) = (3, 2, 3, 7);
        let mut v = vec![-20.0f32; na * ny * nx * no];
        let at = ((ny + 1) * nx + 2) * no; // anchor 1, row 1, column 2
        // σ(0) = 0.5: xy offset 2·0.5 − 0.5 = 0.5, wh = (2·0.5)²·anchor = anchor.
        // σ(ln 3) = 0.75: x offset 1.0, w = 1.5²·62 = 139.5.
        v[at..at + no].copy_from_slice(&[3f32.ln(), 0.0, 3f32.ln(), 0.0, 20.0, -20.0, 20.0]);
        let device = Device::flex();
        let t = Tensor::<5>::from_data(TensorData::new(v, [1, na, ny, nx, no]), &device);
        let dets = decode(&[t], &anchors_p4_only(anchors), 0.25, false);
        assert_eq!(dets.len(), 1);
        assert_eq!(dets[0].len(), 1, "{:?}", dets[0]);
        let d = dets[0][0];
        assert_eq!(d.class, 1);
        assert!(d.score > 0.99);
        let (cx, cy) = ((1.0 + 2.0) * 16.0, (0.5 + 1.0) * 16.0);
        let (w, h) = (139.5, 45.0);
        let want = [cx - w / 2.0, cy - h / 2.0, cx + w / 2.0, cy + h / 2.0];
        for (g, e) in d.bbox.iter().zip(want) {
            assert!((g - e).abs() < 1e-3, "{:?} vs {want:?}", d.bbox);
        }
    }

    /// The test feeds a single output tensor, so it must be read as scale P4: put P4's anchors
    /// and stride in slot 0.
    fn anchors_p4_only(a: AnchorSet) -> AnchorSet {
        let p4 = [a.pixels(1, 0), a.pixels(1, 1), a.pixels(1, 2)];
        AnchorSet::new([p4, p4, p4], [16.0, 16.0, 16.0])
    }

    #[test]
    fn multi_label_keeps_every_class_above_threshold() {
        let anchors = AnchorSet::new([[[8.0, 8.0]; 3]; 3], [8.0, 16.0, 32.0]);
        let no = 8;
        let mut v = vec![-20.0f32; 3 * no];
        v[..no].copy_from_slice(&[0.0, 0.0, 0.0, 0.0, 20.0, 20.0, -20.0, 20.0]);
        let values: Vec<f32> = v.iter().map(|x| 1.0 / (1.0 + (-x).exp())).collect();
        let mut single = vec![Vec::new()];
        decode_level(&values, [1, 3, 1, 1, no], &anchors, 0, 0.5, false, &mut single);
        let mut multi = vec![Vec::new()];
        decode_level(&values, [1, 3, 1, 1, no], &anchors, 0, 0.5, true, &mut multi);
        assert_eq!(single[0].len(), 1);
        let classes: Vec<usize> = multi[0].iter().map(|d| d.class).collect();
        assert_eq!(classes, vec![0, 2]);
    }
}
