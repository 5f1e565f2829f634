//! Load throughput of Washington RGB-D crops (RGB + 16-bit depth + mask + loc.txt per frame group).
//!
//! ```text
//! cargo run --release -p matmap-data --example washington_load -- /tmp/wash [GROUPS] [W] [H]
//! ```
//! If `DIR` holds no `rgbd-dataset/`, GROUPS synthetic frame groups of W×H crops (default 3000,
//! 96×80) are written there first, in the exact release layout. It then times the folder scan
//! (`washington::load`), a serial decode of every group (`crop::load_crop`) and a parallel one
//! (rayon, all cores), and prints groups/s and images/s (3 images per group).

use std::path::{Path, PathBuf};
use std::time::Instant;

use image::{DynamicImage, GrayImage, Luma, Rgb, RgbImage};
use matmap_data::image_io::{Depth16, write_png};
use matmap_data::materials;
use matmap_data::washington::{self, WashingtonOptions, crop};
use rayon::prelude::*;

const CATEGORIES: [&str; 4] = ["coffee_mug", "soda_can", "sponge", "cereal_box"];

fn generate(root: &Path, groups: usize, w: u32, h: u32) -> Result<(), Box<dyn std::error::Error>> {
    let per_instance = 100;
    let jobs: Vec<usize> = (0..groups.div_ceil(per_instance)).collect();
    jobs.par_iter().try_for_each(|&j| -> Result<(), String> {
        let cat = CATEGORIES[j % CATEGORIES.len()];
        let inst = format!("{cat}_{}", j / CATEGORIES.len() + 1);
        let dir = root.join("rgbd-dataset").join(cat).join(&inst);
        std::fs::create_dir_all(&dir).map_err(|e| e.to_string())?;
        for g in 0..per_instance.min(groups - j * per_instance) {
            let (video, frame) = ([1, 2, 4][g % 3], g / 3 + 1);
            let stem = dir.join(format!("{inst}_{video}_{frame}"));
            let file = |k: &str| PathBuf::from(format!("{}_{k}", stem.display()));
            let seed = (j * 131 + g) as u32;
            let rgb = RgbImage::from_fn(w, h, |x, y| {
                Rgb([(x + seed) as u8, (y * 2 + seed) as u8, ((x ^ y) + seed) as u8])
            });
            let depth = Depth16::from_fn(w, h, |x, y| {
                Luma([if (x + y + seed).is_multiple_of(17) {
                    0
                } else {
                    (700 + x * 3 + y * 2 + seed % 50) as u16
                }])
            });
            let mask = GrayImage::from_fn(w, h, |x, y| {
                Luma([if x > w / 8 && y > h / 8 && x < w - w / 8 && y < h - h / 8 { 255 } else { 0 }])
            });
            write_png(&file("crop.png"), &DynamicImage::ImageRgb8(rgb)).map_err(|e| e.to_string())?;
            write_png(&file("depthcrop.png"), &DynamicImage::ImageLuma16(depth))
                .map_err(|e| e.to_string())?;
            write_png(&file("maskcrop.png"), &DynamicImage::ImageLuma8(mask)).map_err(|e| e.to_string())?;
            std::fs::write(file("loc.txt"), format!("{},{}\n", 200 + g % 50, 150 + g % 30))
                .map_err(|e| e.to_string())?;
        }
        Ok(())
    })?;
    Ok(())
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let root = PathBuf::from(args.first().ok_or("usage: washington_load DIR [GROUPS] [W] [H]")?);
    let num =
        |i: usize, d: usize| args.get(i).map(|s| s.parse::<usize>()).transpose().map(|v| v.unwrap_or(d));
    let (groups, w, h) = (num(1, 3000)?, num(2, 96)? as u32, num(3, 80)? as u32);
    if !root.join("rgbd-dataset").is_dir() {
        let t = Instant::now();
        generate(&root, groups, w, h)?;
        println!("generated {groups} groups of {w}x{h} crops in {:.2} s", t.elapsed().as_secs_f64());
    }
    let map = materials::embedded("washington")?;
    let t = Instant::now();
    let data = washington::load(&root, &map, &WashingtonOptions::default())?;
    let n = data.dataset.samples.len();
    let scan = t.elapsed().as_secs_f64();
    println!("scan: {n} complete groups in {scan:.3} s ({:.0} groups/s)", n as f64 / scan);
    let t = Instant::now();
    let mut pixels = 0usize;
    for s in &data.dataset.samples {
        pixels += crop::load_crop(s)?.depth.len();
    }
    let serial = t.elapsed().as_secs_f64();
    println!(
        "decode, 1 thread: {:.0} groups/s = {:.0} images/s ({pixels} depth pixels)",
        n as f64 / serial,
        3.0 * n as f64 / serial
    );
    let t = Instant::now();
    let crops: Vec<usize> = data
        .dataset
        .samples
        .par_iter()
        .map(|s| crop::load_crop(s).map(|c| c.depth.len()))
        .collect::<Result<_, _>>()?;
    let par = t.elapsed().as_secs_f64();
    println!(
        "decode, {} threads: {:.0} groups/s = {:.0} images/s ({} crops)",
        rayon::current_num_threads(),
        n as f64 / par,
        3.0 * n as f64 / par,
        crops.len()
    );
    Ok(())
}
