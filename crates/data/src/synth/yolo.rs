//! Detection dataset in the standard YOLO text layout: `images/{train,val}/<name>.png`,
//! `labels/{train,val}/<name>.txt` with one `class cx cy w h` line per box (normalised to the
//! image size), `classes.txt` (line index = class id, the config's class order) and `data.yaml`.
//! Views are full frames of the crop rooms, taken from free camera positions looking at objects.

use std::fmt::Write as _;
use std::path::Path;
use std::sync::atomic::{AtomicUsize, Ordering};

use image::DynamicImage;
use nalgebra::Isometry3;
use rand::RngExt;
use rayon::prelude::*;
use serde::Serialize;

use crate::error::Result;
use crate::fsutil::write_atomic;
use crate::image_io::write_png_nosync as write_png;
use crate::synth::config::SynthConfig;
use crate::synth::geometry::V3;
use crate::synth::materials::TextureLibrary;
use crate::synth::noise::measure;
use crate::synth::render::render;
use crate::synth::sequence::instance_boxes;
use crate::synth::world::{camera_free, crop_room, pose_looking_at, stream};

#[derive(Debug, Clone, Default, Serialize)]
pub struct YoloStats {
    pub train_images: usize,
    pub val_images: usize,
    pub boxes: usize,
}

/// One `class cx cy w h` line from a pixel box `[x0, y0, x1, y1)` in a `w`×`h` image.
pub fn label_line(class: usize, b: [u32; 4], w: u32, h: u32) -> String {
    let (w, h) = (w as f64, h as f64);
    let cx = (b[0] + b[2]) as f64 / 2.0 / w;
    let cy = (b[1] + b[3]) as f64 / 2.0 / h;
    format!("{class} {cx:.6} {cy:.6} {:.6} {:.6}", (b[2] - b[0]) as f64 / w, (b[3] - b[1]) as f64 / h)
}

pub fn write_yolo(
    cfg: &SynthConfig,
    lib: &TextureLibrary,
    seed: u64,
    dir: &Path,
    progress: &(dyn Fn(usize, usize) + Sync),
) -> Result<YoloStats> {
    let rooms: Vec<_> = (0..cfg.washington.rooms).map(|r| crop_room(cfg, lib, seed, r)).collect();
    let mut tasks: Vec<(usize, usize, Isometry3<f64>, bool)> = Vec::new();
    for (r, scene) in rooms.iter().enumerate() {
        let mut rng = stream(seed, 7000 + r as u64);
        if scene.objects.is_empty() {
            continue;
        }
        for k in 0..cfg.yolo.views_per_room {
            for _try in 0..30 {
                let target = scene.objects[rng.random_range(0..scene.objects.len())].aabb.centre();
                let a = rng.random::<f64>() * std::f64::consts::TAU;
                let d = rng.random_range(1.2..3.0);
                let h = rng.random_range(cfg.trajectory.height_m[0] * 0.6..=cfg.trajectory.height_m[1]);
                let pos = V3::new(target.x + d * a.cos(), target.y + d * a.sin(), h);
                if camera_free(scene, &pos, 0.2) {
                    let val = rng.random::<f64>() < cfg.yolo.val_fraction;
                    tasks.push((r, k, pose_looking_at(pos, target), val));
                    break;
                }
            }
        }
    }
    let class_index = |name: &str| cfg.classes.iter().position(|c| c.name == name).unwrap_or(0);
    let cam = cfg.camera;
    let done = AtomicUsize::new(0);
    let counts: Vec<(bool, usize)> = tasks
        .par_iter()
        .map(|(r, k, pose, val)| {
            let scene = &rooms[*r];
            let rendered = render(scene, &cfg.render, &cam, pose, [0, 0, cam.width, cam.height]);
            let m = measure(
                &rendered,
                scene,
                &cfg.sensor,
                &cam,
                cfg.render.exposure,
                seed ^ ((*r as u64) << 32 | *k as u64),
            );
            let split = if *val { "val" } else { "train" };
            let name = format!("room{r:02}_{k:04}");
            write_png(&dir.join(format!("images/{split}/{name}.png")), &DynamicImage::ImageRgb8(m.rgb))?;
            let mut text = String::new();
            let boxes = instance_boxes(&rendered, cfg.yolo.min_pixels);
            for (id, b, _) in &boxes {
                let _ = writeln!(
                    text,
                    "{}",
                    label_line(
                        class_index(&scene.objects[*id as usize - 1].class),
                        *b,
                        cam.width,
                        cam.height
                    )
                );
            }
            crate::fsutil::write_atomic_nosync(
                &dir.join(format!("labels/{split}/{name}.txt")),
                text.as_bytes(),
            )?;
            progress(done.fetch_add(1, Ordering::Relaxed) + 1, tasks.len());
            Ok((*val, boxes.len()))
        })
        .collect::<Result<_>>()?;
    let names: String = cfg.classes.iter().map(|c| format!("{}\n", c.name)).collect();
    write_atomic(&dir.join("classes.txt"), names.as_bytes())?;
    let mut yaml = format!(
        "# YOLO detection dataset written by matmap synth\npath: .\ntrain: images/train\nval: images/val\nnc: {}\nnames:\n",
        cfg.classes.len()
    );
    for (i, c) in cfg.classes.iter().enumerate() {
        let _ = writeln!(yaml, "  {i}: \"{}\"", c.name);
    }
    write_atomic(&dir.join("data.yaml"), yaml.as_bytes())?;
    Ok(YoloStats {
        train_images: counts.iter().filter(|c| !c.0).count(),
        val_images: counts.iter().filter(|c| c.0).count(),
        boxes: counts.iter().map(|c| c.1).sum(),
    })
}
