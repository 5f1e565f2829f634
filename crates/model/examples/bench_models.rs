//! Forward and forward+backward throughput (images/s) of single ResNet branches and the CAFN on
//! the chosen backend; run by `scripts/bench-models.sh` in release mode. Timings never go into
//! tests.
//!
//!     cargo run --release -p matmap-model --example bench_models -- [--size 224] [--batch 2] [--iters 3] [MODEL...]
//!
//! MODEL: resnet18 resnet50 resnet101 cafn101 cafn-tiny (default: all). One JSON line each.

use std::time::Instant;

use burn::tensor::{Device, Distribution, Tensor};
use matmap_model::material::MaterialModelConfig;
use matmap_model::resnet::{ResNetConfig, ResNetDepth};

fn time<F: FnMut()>(iters: usize, mut f: F) -> f64 {
    f(); // warm-up: allocator, caches
    let start = Instant::now();
    for _ in 0..iters {
        f();
    }
    start.elapsed().as_secs_f64() / iters as f64
}

fn sync(t: Tensor<2>) {
    let _ = t.into_data();
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let get = |name: &str, default: usize| {
        args.iter()
            .position(|a| a == name)
            .and_then(|i| args.get(i + 1))
            .and_then(|v| v.parse().ok())
            .unwrap_or(default)
    };
    let (size, batch, iters) = (get("--size", 224), get("--batch", 2), get("--iters", 3));
    let mut models: Vec<&str> = args
        .iter()
        .filter(|a| !a.starts_with("--") && a.parse::<usize>().is_err())
        .map(|s| s.as_str())
        .collect();
    if models.is_empty() {
        models = vec!["resnet18", "resnet50", "resnet101", "cafn101", "cafn-tiny"];
    }
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../configs/model");
    for name in models {
        let device = Device::flex();
        let train = device.clone().autodiff();
        let (fwd, fwd_bwd, size) = match name {
            "resnet18" | "resnet50" | "resnet101" => {
                let depth = match name {
                    "resnet18" => ResNetDepth::ResNet18,
                    "resnet50" => ResNetDepth::ResNet50,
                    _ => ResNetDepth::ResNet101,
                };
                let config = ResNetConfig::new(depth).with_dilated(false).with_fc(1000);
                let m = config.init(&device);
                let x = Tensor::<4>::random([batch, 3, size, size], Distribution::Default, &device);
                let fwd = time(iters, || sync(m.logits(x.clone()).unwrap()));
                let mt = config.init(&train);
                let xt = Tensor::<4>::random([batch, 3, size, size], Distribution::Default, &train);
                let fb = time(iters, || {
                    let _ = mt.logits(xt.clone()).unwrap().powi_scalar(2).mean().backward();
                });
                (fwd, fb, size)
            }
            "cafn101" | "cafn-tiny" => {
                let file = if name == "cafn101" { "cafn-resnet101-224.toml" } else { "cafn-tiny-64.toml" };
                let mut c = MaterialModelConfig::load_toml(&root.join(file)).expect("model config");
                if name == "cafn101" {
                    c.input.crop_size = size;
                }
                let s = c.input.crop_size;
                let dc = c.input.depth_channels;
                let m = c.init(&device).unwrap();
                let (r, d) = (
                    Tensor::<4>::random([batch, 3, s, s], Distribution::Default, &device),
                    Tensor::<4>::random([batch, dc, s, s], Distribution::Default, &device),
                );
                let fwd = time(iters, || sync(m.forward(r.clone(), d.clone()).logits));
                let mt = c.init(&train).unwrap();
                let (rt, dt) = (
                    Tensor::<4>::random([batch, 3, s, s], Distribution::Default, &train),
                    Tensor::<4>::random([batch, dc, s, s], Distribution::Default, &train),
                );
                let fb = time(iters, || {
                    let out = mt.forward(rt.clone(), dt.clone());
                    let mut loss = out.logits.powi_scalar(2).mean();
                    for a in out.aux_logits {
                        loss = loss + a.powi_scalar(2).mean();
                    }
                    let _ = loss.backward();
                });
                (fwd, fb, s)
            }
            other => {
                eprintln!("unknown model {other}");
                std::process::exit(2);
            }
        };
        println!(
            "{{\"impl\":\"burn-flex\",\"model\":\"{name}\",\"size\":{size},\"batch\":{batch},\"forward_img_s\":{:.3},\"train_img_s\":{:.3}}}",
            batch as f64 / fwd,
            batch as f64 / fwd_bwd
        );
    }
}
