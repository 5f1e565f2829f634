//! Loader throughput of the crop dataset: images per second through `crop_dataloader` (file
//! decode + resize + augmentation + depth encoding + batching into flex tensors).
//!
//! Run with `scripts/bench-crops.sh [--count N] [--min-side PX] [--workers N] [--batch N]`.
//! Prints one JSON object per (crop size, encoding) on stdout.

use std::time::Instant;

use burn::tensor::Device;
use matmap_data::crops::fixture::write_washington_like;
use matmap_data::crops::{CropConfig, CropDataset, CropMode, DepthEncoding, crop_dataloader};

fn arg(args: &[String], name: &str, default: usize) -> usize {
    match args.iter().position(|a| a == name) {
        Some(i) => match args.get(i + 1).and_then(|v| v.parse().ok()) {
            Some(v) => v,
            None => {
                eprintln!("{name} needs a positive integer");
                std::process::exit(2);
            }
        },
        None => default,
    }
}

/// CPU seconds (user + system, all threads) used by this process so far, from `/proc/self/stat`
/// (Linux; clock ticks of 1/100 s). `None` elsewhere.
fn cpu_seconds() -> Option<f64> {
    let stat = std::fs::read_to_string("/proc/self/stat").ok()?;
    // Fields after the `(comm)`: state is field 3, utime 14, stime 15.
    let rest = &stat[stat.rfind(')')? + 2..];
    let f: Vec<&str> = rest.split_whitespace().collect();
    let ticks: f64 = f.get(11)?.parse::<f64>().ok()? + f.get(12)?.parse::<f64>().ok()?;
    Some(ticks / 100.0)
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let count = arg(&args, "--count", 300);
    let min_side = arg(&args, "--min-side", 120) as u32;
    let workers = arg(&args, "--workers", 2);
    let batch = arg(&args, "--batch", 16);
    let passes = arg(&args, "--passes", 2).max(1);

    let dir = tempfile::tempdir().expect("temporary folder");
    let t = Instant::now();
    let ds = write_washington_like(dir.path(), count, min_side).unwrap_or_else(|e| {
        eprintln!("{e}");
        std::process::exit(1)
    });
    eprintln!(
        "generated {count} crops ({min_side}..{} px) in {:.1} s",
        2 * min_side,
        t.elapsed().as_secs_f64()
    );

    let config_path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../configs/crops.toml");
    let base = CropConfig::load(&config_path).unwrap_or_else(|e| {
        eprintln!("{e}");
        std::process::exit(1)
    });
    let device = Device::flex();
    let indices: Vec<usize> = (0..count).collect();
    for size in [224usize, 64] {
        for encoding in [
            DepthEncoding::Hha { min_depth_m: 0.4, height_range_m: 1.0 },
            DepthEncoding::RawMetric { max_range_m: 4.0 },
        ] {
            let mut cfg = base.clone();
            cfg.crop_size = size;
            cfg.depth = encoding.clone();
            cfg.loader.num_workers = workers;
            cfg.loader.batch_size = batch;
            let t = Instant::now();
            let dataset = CropDataset::new(&ds, &indices, &cfg, CropMode::Train).unwrap_or_else(|e| {
                eprintln!("{e}");
                std::process::exit(1)
            });
            let check_s = t.elapsed().as_secs_f64();
            let loader = crop_dataloader(dataset, &cfg.loader, &device);
            let mut rates = Vec::new();
            let cpu0 = cpu_seconds();
            for _ in 0..passes {
                let t = Instant::now();
                let mut images = 0usize;
                for b in loader.iter() {
                    let b = b.unwrap_or_else(|e| {
                        eprintln!("{e}");
                        std::process::exit(1)
                    });
                    images += b.samples.len();
                }
                rates.push(images as f64 / t.elapsed().as_secs_f64());
            }
            let cpu_ms = match (cpu0, cpu_seconds()) {
                (Some(a), Some(b)) => format!("{:.2}", 1000.0 * (b - a) / (passes * count) as f64),
                _ => "null".into(),
            };
            let name = match encoding {
                DepthEncoding::Hha { .. } => "hha",
                _ => "raw_metric",
            };
            println!(
                "{{\"crop_size\": {size}, \"encoding\": \"{name}\", \"workers\": {workers}, \"batch\": {batch}, \"images\": {count}, \"check_s\": {check_s:.3}, \"cpu_ms_per_image\": {cpu_ms}, \"images_per_s\": [{}]}}",
                rates.iter().map(|r| format!("{r:.1}")).collect::<Vec<_>>().join(", ")
            );
        }
    }
}
