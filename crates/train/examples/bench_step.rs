//! One CAFN training step or inference batch, timed: what `matmap train` and the mapper's MCN
//! stage do per batch, without data loading. Run by `scripts/bench-train.sh` and
//! `scripts/bench-infer.sh` beside `scripts/bench_step_torch.py` (the same models in PyTorch);
//! timings never go into tests.
//!
//!     bench_step --model cafn-tiny|cafn18|cafn101 --mode train|infer [--batch 8] [--iters 5]
//!
//! train: forward, `CE + aux_weight·Σ CE(aux)` (aux_weight 0.5, as configs/train/cafn-tiny.toml),
//! backward, one Adam step (weight decay 5e-4), on the autodiff flex device. infer: forward of
//! the BatchNorm-folded model (as the classifier stage runs it). One warm-up step, then `iters`
//! timed steps; one JSON line with the median images/s.

use std::path::Path;
use std::time::Instant;

use burn::optim::{AdamConfig, GradientsParams, decay::WeightDecayConfig};
use burn::tensor::{Device, Distribution, Int, Tensor};
use matmap_model::material::MaterialModelConfig;
use matmap_model::resnet::ResNetDepth;
use matmap_train::learner::deep_supervision_loss;

fn arg<'a>(args: &'a [String], name: &str, default: &'a str) -> &'a str {
    args.iter().position(|a| a == name).and_then(|i| args.get(i + 1)).map_or(default, |s| s.as_str())
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let model = arg(&args, "--model", "cafn-tiny");
    let mode = arg(&args, "--mode", "train");
    let batch: usize = arg(&args, "--batch", "8").parse().expect("--batch N");
    let iters: usize = arg(&args, "--iters", "5").parse().expect("--iters N");
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../configs/model");
    let file = if model == "cafn-tiny" { "cafn-tiny-64.toml" } else { "cafn-resnet101-224.toml" };
    let mut config = MaterialModelConfig::load_toml(&root.join(file)).expect("model config");
    match model {
        "cafn-tiny" | "cafn101" => {}
        "cafn18" => config.backbone.depth = ResNetDepth::ResNet18,
        other => panic!("--model cafn-tiny|cafn18|cafn101, got {other}"),
    }
    let (s, dc, classes) = (config.input.crop_size, config.input.depth_channels, config.classes.len());
    let device = Device::flex();
    let mut times = Vec::with_capacity(iters);
    match mode {
        "train" => {
            let device = device.autodiff();
            let mut net = config.init(&device).expect("model");
            let mut optim = AdamConfig::new().with_weight_decay(Some(WeightDecayConfig::new(5e-4))).init();
            let rgb = Tensor::<4>::random([batch, 3, s, s], Distribution::Default, &device);
            let depth = Tensor::<4>::random([batch, dc, s, s], Distribution::Default, &device);
            let labels: Vec<i64> = (0..batch as i64).map(|i| i % classes as i64).collect();
            let y = Tensor::<1, Int>::from_ints(labels.as_slice(), &device);
            for i in 0..=iters {
                let start = Instant::now();
                let out = net.forward(rgb.clone(), depth.clone());
                let loss = deep_supervision_loss(&out.logits, &out.aux_logits, &y, 0.5, None);
                let grads = GradientsParams::from_grads(loss.backward(), &net);
                net = optim.step(1e-4, net, grads);
                if i > 0 {
                    times.push(start.elapsed().as_secs_f64());
                }
            }
        }
        "infer" => {
            let net = config.init(&device).expect("model").fuse_for_inference();
            let rgb = Tensor::<4>::random([batch, 3, s, s], Distribution::Default, &device);
            let depth = Tensor::<4>::random([batch, dc, s, s], Distribution::Default, &device);
            for i in 0..=iters {
                let start = Instant::now();
                let _ = net.forward(rgb.clone(), depth.clone()).logits.into_data();
                if i > 0 {
                    times.push(start.elapsed().as_secs_f64());
                }
            }
        }
        other => panic!("--mode train|infer, got {other}"),
    }
    let threads = std::env::var("RAYON_NUM_THREADS").unwrap_or_else(|_| "all".into());
    let secs = median(times.clone());
    println!(
        "{{\"impl\":\"matmap-flex\",\"model\":\"{model}\",\"mode\":\"{mode}\",\"size\":{s},\"batch\":{batch},\"threads\":\"{threads}\",\"img_s\":{:.3},\"step_s\":{secs:.5}}}",
        batch as f64 / secs
    );
}
