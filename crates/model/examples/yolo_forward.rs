//! Forward-pass timing and parameter counts of the YOLO configs on the CPU (flex) backend.
//!
//! `cargo run --release -p matmap-model --example yolo_forward -- configs/model/yolo-s.toml [iters] [batch]`
//! prints one JSON line per config: trainable parameters, input size, and ms per image for the
//! forward pass alone, for forward + decode + NMS, and for a training step (forward, loss,
//! backward on the autodiff device).

use std::time::Instant;

use burn::tensor::{Device, Distribution, Tensor};
use matmap_model::yolo::{TargetBox, YoloConfig, YoloLoss, decode, nms};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let path = args.first().ok_or("usage: yolo_forward CONFIG.toml [iters] [batch] [input_size]")?;
    let iters: usize = args.get(1).map(|s| s.parse()).transpose()?.unwrap_or(5);
    let batch: usize = args.get(2).map(|s| s.parse()).transpose()?.unwrap_or(1);
    let mut config = YoloConfig::load(path)?;
    if let Some(size) = args.get(3) {
        config.input_size = size.parse()?;
        config.validate(path)?;
    }
    let device = Device::flex();
    let model = config.init(&device);
    let s = config.input_size;
    let images = Tensor::<4>::random([batch, 3, s, s], Distribution::Uniform(0.0, 1.0), &device);
    let anchors = config.anchor_set();
    // Warm-up (allocator, im2col buffers).
    let _ = model.forward(images.clone())[0].clone().into_data();
    let (mut forward_ms, mut full_ms) = (Vec::new(), Vec::new());
    for _ in 0..iters {
        let t = Instant::now();
        let out = model.forward(images.clone());
        for o in &out {
            std::hint::black_box(o.clone().into_data());
        }
        forward_ms.push(t.elapsed().as_secs_f64() * 1e3 / batch as f64);
        let t = Instant::now();
        let out = model.forward(images.clone());
        let n: usize = decode(&out, &anchors, config.nms.conf_threshold, false)
            .into_iter()
            .map(|c| nms(c, &config.nms).len())
            .sum();
        full_ms.push(t.elapsed().as_secs_f64() * 1e3 / batch as f64);
        std::hint::black_box(n);
    }
    // One training step (forward + loss + backward) on the autodiff device, one box per image.
    let train_device = Device::flex().autodiff();
    let train_model = config.init(&train_device);
    let loss_fn = YoloLoss::new(&config.loss, anchors, config.num_classes(), s);
    let train_images = images.clone().to_device(&train_device);
    let targets: Vec<TargetBox> =
        (0..batch).map(|image| TargetBox { image, class: 0, cx: 0.5, cy: 0.5, w: 0.3, h: 0.2 }).collect();
    let mut train_ms = Vec::new();
    for _ in 0..iters.min(3) {
        let t = Instant::now();
        let out = loss_fn.forward(&train_model.forward(train_images.clone()), &targets);
        std::hint::black_box(out.loss.backward());
        train_ms.push(t.elapsed().as_secs_f64() * 1e3 / batch as f64);
    }
    let median = |v: &mut Vec<f64>| {
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    };
    println!(
        "{{\"config\":\"{}\",\"params\":{},\"classes\":{},\"input\":{},\"batch\":{},\"iters\":{},\"threads\":{},\"forward_ms_per_image\":{:.1},\"detect_ms_per_image\":{:.1},\"train_step_ms_per_image\":{:.1}}}",
        config.name,
        model.num_trainable_params(),
        config.num_classes(),
        s,
        batch,
        iters,
        std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1),
        median(&mut forward_ms),
        median(&mut full_ms),
        median(&mut train_ms)
    );
    Ok(())
}
