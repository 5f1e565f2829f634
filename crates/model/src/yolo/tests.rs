//! Whole-detector tests on the tiny CPU config: output shapes, YOLOv5 parameter counts, and a
//! few optimisation steps that must lower the loss.

use std::path::Path;

use burn::optim::{AdamConfig, GradientsParams};
use burn::tensor::{Device, Tensor, TensorData};

use super::*;

fn config(name: &str) -> YoloConfig {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../configs/model");
    YoloConfig::load(root.join(name)).unwrap()
}

#[test]
fn outputs_have_one_tensor_per_scale_with_yolov5_layout() {
    let mut c = config("yolo-tiny.toml");
    c.input_size = 128;
    let device = Device::flex();
    let model = c.init(&device);
    let out = model.forward(Tensor::zeros([2, 3, 128, 128], &device));
    let dims: Vec<[usize; 5]> = out.iter().map(|t| t.dims()).collect();
    let no = 5 + c.num_classes();
    assert_eq!(dims, vec![[2, 3, 16, 16, no], [2, 3, 8, 8, no], [2, 3, 4, 4, no]]);
}

#[test]
fn parameter_counts_match_yolov5n_and_yolov5s() {
    // Ultralytics YOLOv5 v6 model summaries at 80 classes: 1,872,157 (n), 7,235,389 (s).
    let device = Device::flex();
    for (file, want) in [("yolo-s.toml", 7_235_389), ("yolo-n.toml", 1_872_157)] {
        let mut c = config(file);
        c.classes.truncate(80);
        let got = c.init(&device).num_trainable_params();
        eprintln!("{file}: {got} (yolov5 {want})");
        assert_eq!(got, want, "{file}");
    }
}

#[test]
fn detect_returns_boxes_inside_score_limits() {
    let c = config("yolo-tiny.toml");
    let device = Device::flex();
    let model = c.init(&device);
    let nms = NmsConfig::new().with_conf_threshold(0.0).with_max_detections(7);
    let dets = model.detect(
        Tensor::ones([1, 3, c.input_size, c.input_size], &device).mul_scalar(0.5),
        &c.anchor_set(),
        &nms,
    );
    assert_eq!(dets.len(), 1);
    assert_eq!(dets[0].len(), 7);
    assert!(dets[0].windows(2).all(|w| w[0].score >= w[1].score));
    assert!(dets[0].iter().all(|d| d.class < c.num_classes() && d.score <= 1.0));
}

/// A dark 160² image with one bright 48×32 rectangle centred at (60, 90).
fn synthetic_batch(device: &Device, size: usize) -> DetectionBatch {
    let mut pixels = vec![0.1f32; 3 * size * size];
    for c in 0..3 {
        for y in 74..106 {
            for x in 36..84 {
                pixels[(c * size + y) * size + x] = 0.9 - 0.2 * c as f32;
            }
        }
    }
    let s = size as f32;
    DetectionBatch {
        images: Tensor::from_data(TensorData::new(pixels, [1, 3, size, size]), device),
        targets: vec![TargetBox { image: 0, class: 1, cx: 60.0 / s, cy: 90.0 / s, w: 48.0 / s, h: 32.0 / s }],
    }
}

#[test]
fn a_few_adam_steps_on_one_image_reduce_the_loss() {
    let c = config("yolo-tiny.toml");
    let device = Device::flex().autodiff();
    let mut model = c.init(&device);
    let loss_fn = YoloLoss::new(&c.loss, c.anchor_set(), c.num_classes(), c.input_size);
    let batch = synthetic_batch(&device, c.input_size);
    let mut optim = AdamConfig::new().init();
    let mut losses = Vec::new();
    for _ in 0..6 {
        let out = loss_fn.forward(&model.forward(batch.images.clone()), &batch.targets);
        losses.push(loss::scalar(&out.loss));
        let grads = GradientsParams::from_grads(out.loss.backward(), &model);
        model = optim.step(1e-2, model, grads);
    }
    assert!(losses.iter().all(|l| l.is_finite()), "{losses:?}");
    assert!(losses[5] < 0.8 * losses[0], "loss did not decrease: {losses:?}");
}

#[test]
fn dataset_batcher_model_and_loss_fit_together() {
    use burn::data::dataloader::batcher::Batcher;
    // A YOLO-layout folder with one 96×64 image and one box, read, letterboxed, scored.
    let dir = tempfile::tempdir().unwrap();
    let root = dir.path();
    std::fs::write(root.join("classes.txt"), "desk\nchair\n").unwrap();
    std::fs::create_dir_all(root.join("images")).unwrap();
    std::fs::create_dir_all(root.join("labels")).unwrap();
    image::RgbImage::from_fn(96, 64, |x, _| image::Rgb([(x * 2) as u8, 40, 90]))
        .save(root.join("images/f0.png"))
        .unwrap();
    std::fs::write(root.join("labels/f0.txt"), "1 0.5 0.5 0.4 0.5\n").unwrap();
    let ds = YoloDataset::open(root).unwrap();
    let mut c = config("yolo-tiny.toml");
    c.classes = ds.classes().to_vec();
    c.input_size = 96;
    let device = Device::flex().autodiff();
    let batch = DetectionBatcher::new(96).batch(vec![ds.item(0).unwrap()], &device);
    assert_eq!(batch.images.dims(), [1, 3, 96, 96]);
    // 96×64 in 96: no scaling, 16 px bars; box height 0.5·64/96.
    assert!((batch.targets[0].h - 32.0 / 96.0).abs() < 1e-6);
    let model = c.init(&device);
    let loss = YoloLoss::new(&c.loss, c.anchor_set(), c.num_classes(), c.input_size);
    let out = loss.forward(&model.forward(batch.images), &batch.targets);
    assert!(loss::scalar(&out.box_loss) > 0.0 && loss::scalar(&out.cls_loss) > 0.0);
    let grads = out.loss.backward();
    let g = model.detect.m[0].weight.val().grad(&grads).unwrap();
    let norm: f32 = g.abs().sum().into_scalar();
    assert!(norm.is_finite() && norm > 0.0);
}
