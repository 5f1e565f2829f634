//! Forward and forward+backward throughput (images/s) of single ResNet branches and the CAFN on
//! the chosen backend; run by `scripts/bench-models.sh` in release mode. Timings never go into
//! tests.
//!
//!     cargo build --release --workspace --example bench_models [--features matmap-model/x86-v4]
//!     bench_models [--size 224] [--batch 2] [--iters 3] [--mode both|fwd|train] [--fused] [MODEL...]
//!
//! MODEL: resnet18 resnet50 resnet101 cafn101 cafn-tiny (default: all). One JSON line each.
//! `--fused` also times inference of the BatchNorm-folded model (`fuse_for_inference`) in the
//! same process, right after the unfused one, and reports the largest relative difference of the
//! two outputs. `--mode fwd|train` times only one of the two passes (for `perf record`).

use std::time::Instant;

use burn::tensor::{Device, Distribution, Tensor};
use matmap_model::material::MaterialModelConfig;
use matmap_model::resnet::{ResNetConfig, ResNetDepth};

/// (mean, fastest) seconds per step after one warm-up step (allocator, caches). On a shared
/// box the fastest step is the one least disturbed by other processes.
type Secs = (f64, f64);

fn summary(times: &[f64]) -> Secs {
    let mean = times.iter().sum::<f64>() / times.len().max(1) as f64;
    (mean, times.iter().copied().fold(f64::INFINITY, f64::min))
}

fn time<F: FnMut()>(iters: usize, mut f: F) -> Secs {
    f();
    let times: Vec<f64> = (0..iters.max(1))
        .map(|_| {
            let start = Instant::now();
            f();
            start.elapsed().as_secs_f64()
        })
        .collect();
    summary(&times)
}

/// Two variants alternating step by step, so that both see the same background load.
fn time_pair<F: FnMut(), G: FnMut()>(iters: usize, mut f: F, mut g: G) -> (Secs, Secs) {
    f();
    g();
    let (mut a, mut b) = (Vec::new(), Vec::new());
    for _ in 0..iters.max(1) {
        let start = Instant::now();
        f();
        a.push(start.elapsed().as_secs_f64());
        let start = Instant::now();
        g();
        b.push(start.elapsed().as_secs_f64());
    }
    (summary(&a), summary(&b))
}

fn sync(t: Tensor<2>) {
    let _ = t.into_data();
}

fn values(t: Tensor<2>) -> Vec<f32> {
    t.into_data().convert::<f32>().try_into_vec::<f32>().unwrap_or_default()
}

/// max |a − b| / max |b|: how far the folded model's output is from the unfused one.
fn relative_difference(a: Tensor<2>, b: Tensor<2>) -> f64 {
    let (a, b) = (values(a), values(b));
    let scale = b.iter().fold(0f64, |m, v| m.max(v.abs() as f64)).max(f64::MIN_POSITIVE);
    a.iter().zip(&b).fold(0f64, |m, (x, y)| m.max((x - y).abs() as f64)) / scale
}

/// Seconds per step of what was asked for; `None` when the mode skips it.
struct Timing {
    fwd: Option<Secs>,
    /// Folded inference and its relative difference to the unfused output.
    fused: Option<(Secs, f64)>,
    train: Option<Secs>,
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
    let mode =
        args.iter().position(|a| a == "--mode").and_then(|i| args.get(i + 1)).map_or("both", |s| s.as_str());
    if !matches!(mode, "both" | "fwd" | "train") {
        eprintln!("--mode must be both, fwd or train, got {mode}");
        std::process::exit(2);
    }
    let (do_fwd, do_train) = (mode != "train", mode != "fwd");
    let fused = do_fwd && args.iter().any(|a| a == "--fused");
    let mut models: Vec<&str> = args
        .iter()
        .filter(|a| {
            !a.starts_with("--")
                && a.parse::<usize>().is_err()
                && !matches!(a.as_str(), "both" | "fwd" | "train")
        })
        .map(|s| s.as_str())
        .collect();
    if models.is_empty() {
        models = vec!["resnet18", "resnet50", "resnet101", "cafn101", "cafn-tiny"];
    }
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../configs/model");
    for name in models {
        let device = Device::flex();
        let ad_device = device.clone().autodiff();
        let (timing, size) = match name {
            "resnet18" | "resnet50" | "resnet101" => {
                let depth = match name {
                    "resnet18" => ResNetDepth::ResNet18,
                    "resnet50" => ResNetDepth::ResNet50,
                    _ => ResNetDepth::ResNet101,
                };
                let config = ResNetConfig::new(depth).with_dilated(false).with_fc(1000);
                let m = config.init(&device);
                let x = Tensor::<4>::random([batch, 3, size, size], Distribution::Default, &device);
                let (fwd, fused) = if fused {
                    let mf = m.clone().fuse_for_inference();
                    let (a, b) = time_pair(
                        iters,
                        || sync(m.logits(x.clone()).unwrap()),
                        || sync(mf.logits(x.clone()).unwrap()),
                    );
                    let diff =
                        relative_difference(mf.logits(x.clone()).unwrap(), m.logits(x.clone()).unwrap());
                    (Some(a), Some((b, diff)))
                } else {
                    (do_fwd.then(|| time(iters, || sync(m.logits(x.clone()).unwrap()))), None)
                };
                let train = do_train.then(|| {
                    let mt = config.init(&ad_device);
                    let xt = Tensor::<4>::random([batch, 3, size, size], Distribution::Default, &ad_device);
                    time(iters, || {
                        let _ = mt.logits(xt.clone()).unwrap().powi_scalar(2).mean().backward();
                    })
                });
                (Timing { fwd, fused, train }, size)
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
                let (fwd, fused) = if fused {
                    let mf = m.clone().fuse_for_inference();
                    let (a, b) = time_pair(
                        iters,
                        || sync(m.forward(r.clone(), d.clone()).logits),
                        || sync(mf.forward(r.clone(), d.clone()).logits),
                    );
                    let diff = relative_difference(
                        mf.forward(r.clone(), d.clone()).logits,
                        m.forward(r.clone(), d.clone()).logits,
                    );
                    (Some(a), Some((b, diff)))
                } else {
                    (do_fwd.then(|| time(iters, || sync(m.forward(r.clone(), d.clone()).logits))), None)
                };
                let train = do_train.then(|| {
                    let mt = c.init(&ad_device).unwrap();
                    let (rt, dt) = (
                        Tensor::<4>::random([batch, 3, s, s], Distribution::Default, &ad_device),
                        Tensor::<4>::random([batch, dc, s, s], Distribution::Default, &ad_device),
                    );
                    time(iters, || {
                        let out = mt.forward(rt.clone(), dt.clone());
                        let mut loss = out.logits.powi_scalar(2).mean();
                        for a in out.aux_logits {
                            loss = loss + a.powi_scalar(2).mean();
                        }
                        let _ = loss.backward();
                    })
                });
                (Timing { fwd, fused, train }, s)
            }
            other => {
                eprintln!("unknown model {other}");
                std::process::exit(2);
            }
        };
        // images/s from the mean step and from the fastest step; null where not timed
        let rate = |t: Option<Secs>| match t {
            Some((mean, best)) => {
                (format!("{:.3}", batch as f64 / mean), format!("{:.3}", batch as f64 / best))
            }
            None => ("null".into(), "null".into()),
        };
        let (fwd, fwd_best) = rate(timing.fwd);
        let (fused_rate, fused_best) = rate(timing.fused.map(|f| f.0));
        let fused_diff = timing.fused.map_or("null".into(), |f| format!("{:.2e}", f.1));
        let (train, train_best) = rate(timing.train);
        let threads = std::env::var("RAYON_NUM_THREADS").unwrap_or_else(|_| "all".into());
        println!(
            "{{\"impl\":\"burn-flex\",\"model\":\"{name}\",\"size\":{size},\"batch\":{batch},\"threads\":\"{threads}\",\"x86_v4\":{},\"forward_img_s\":{fwd},\"forward_best_img_s\":{fwd_best},\"forward_fused_img_s\":{fused_rate},\"forward_fused_best_img_s\":{fused_best},\"fused_rel_diff\":{fused_diff},\"train_img_s\":{train},\"train_best_img_s\":{train_best}}}",
            cfg!(feature = "x86-v4"),
        );
    }
}
