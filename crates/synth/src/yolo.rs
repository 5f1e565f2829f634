//! Detection dataset in the standard YOLO text layout: `images/{train,val}/<name>.png`,
//! `labels/{train,val}/<name>.txt` with one `class cx cy w h` line per box (normalised to the
//! image size), `classes.txt` (line index = class id, the config's class order) and `data.yaml`.
//! Views are full frames of the crop rooms, taken from free camera positions looking at objects
//! (`room_views.rs`).

use std::fmt::Write as _;
use std::path::Path;
use std::sync::atomic::{AtomicUsize, Ordering};

use image::DynamicImage;
use rayon::prelude::*;
use serde::Serialize;

use crate::config::SynthConfig;
use crate::materials::TextureLibrary;
use crate::room_views::{plan_room_views, render_room_view};
use crate::sequence::instance_boxes;
use crate::world::crop_room;
use matmap_data::error::Result;
use matmap_data::fsutil::write_atomic;
use matmap_data::image_io::write_png_nosync as write_png;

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
    let tasks = plan_room_views(cfg, &rooms, seed);
    let class_index = |name: &str| cfg.classes.iter().position(|c| c.name == name).unwrap_or(0);
    let cam = cfg.camera;
    let done = AtomicUsize::new(0);
    let counts: Vec<(bool, usize)> = tasks
        .par_iter()
        .map(|view| {
            let (r, k, val) = (&view.room, &view.index, &view.val);
            let scene = &rooms[*r];
            let (rendered, m) = render_room_view(cfg, scene, view, seed);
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
            matmap_data::fsutil::write_atomic_nosync(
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
