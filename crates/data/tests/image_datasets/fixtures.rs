//! Tiny on-disk datasets in the exact published layouts, written with `image` into a tempdir.

use std::path::{Path, PathBuf};

use image::{DynamicImage, GrayImage, ImageBuffer, Luma, Rgb, RgbImage};
use matmap_data::image_io::Depth16;

pub fn mkdir(p: &Path) {
    std::fs::create_dir_all(p).unwrap();
}

pub fn write(p: &Path, text: &str) {
    mkdir(p.parent().unwrap());
    std::fs::write(p, text).unwrap();
}

/// A small RGB picture whose pixels depend on `seed`.
pub fn rgb(w: u32, h: u32, seed: u32) -> RgbImage {
    RgbImage::from_fn(w, h, |x, y| Rgb([(x * 20 + seed) as u8, (y * 30 + seed * 7) as u8, (seed * 13) as u8]))
}

pub fn jpeg(p: &Path, img: &RgbImage) {
    mkdir(p.parent().unwrap());
    img.save_with_format(p, image::ImageFormat::Jpeg).unwrap();
}

pub fn gray_jpeg(p: &Path, img: &GrayImage) {
    mkdir(p.parent().unwrap());
    img.save_with_format(p, image::ImageFormat::Jpeg).unwrap();
}

/// Plain PNG write (no fsync: fixtures are many tiny files).
fn png(p: &Path, img: DynamicImage) {
    mkdir(p.parent().unwrap());
    img.save_with_format(p, image::ImageFormat::Png).unwrap();
}

pub fn png_rgb(p: &Path, img: &RgbImage) {
    png(p, DynamicImage::ImageRgb8(img.clone()));
}

pub fn png_depth(p: &Path, d: &Depth16) {
    png(p, DynamicImage::ImageLuma16(d.clone()));
}

pub fn png_gray(p: &Path, g: &GrayImage) {
    png(p, DynamicImage::ImageLuma8(g.clone()));
}

/// Writes a MINC-2500 folder: `categories.txt` in the given (non-alphabetical) order, `n` images
/// per category, and five split triples in which image j of a category goes to test if
/// `(j + k) % 5 == 0`, validate if `(j + k) % 5 == 1`, train otherwise.
pub fn minc(root: &Path, categories: &[&str], n: usize) {
    write(&root.join("categories.txt"), &(categories.join("\n") + "\n"));
    for (ci, cat) in categories.iter().enumerate() {
        for j in 0..n {
            jpeg(
                &root.join(format!("images/{cat}/{cat}_{:06}.jpg", j + 1)),
                &rgb(12, 12, (ci * 10 + j) as u32),
            );
        }
    }
    for k in 1..=5 {
        let mut parts = [String::new(), String::new(), String::new()];
        for cat in categories {
            for j in 0..n {
                let p = match (j + k) % 5 {
                    0 => 2,
                    1 => 1,
                    _ => 0,
                };
                parts[p] += &format!("images/{cat}/{cat}_{:06}.jpg\n", j + 1);
            }
        }
        for (name, text) in ["train", "validate", "test"].iter().zip(&parts) {
            write(&root.join(format!("labels/{name}{k}.txt")), text);
        }
    }
}

/// A binary mask: a rectangle of foreground in the middle (the FMD masks are material regions).
pub fn block_mask(w: u32, h: u32) -> GrayImage {
    ImageBuffer::from_fn(w, h, |x, y| {
        Luma([if (5..21).contains(&x) && (6..23).contains(&y) { 255 } else { 0 }])
    })
}

/// Writes an FMD folder: per class, `n` close-ups named `<cat>_moderate_NNN_new.jpg` (foliage:
/// `foliage_final_NNN_new.jpg`) and `n` `<cat>_object_NNN_new.jpg`, 32×32, each with a JPEG mask,
/// plus the stray files of the real zip (Thumbs.db, a MATLAB `.m` and `.asv`).
pub fn fmd(root: &Path, classes: &[&str], n: usize) {
    for (ci, cat) in classes.iter().enumerate() {
        let close = if *cat == "foliage" { "final" } else { "moderate" };
        for kind in [close, "object"] {
            for j in 1..=n {
                let name = format!("{cat}_{kind}_{j:03}_new.jpg");
                jpeg(&root.join(format!("image/{cat}/{name}")), &rgb(32, 32, (ci * 31 + j) as u32));
                gray_jpeg(&root.join(format!("mask/{cat}/{name}")), &block_mask(32, 32));
            }
        }
        write(&root.join(format!("image/{cat}/Thumbs.db")), "\u{0}thumbs");
    }
    write(&root.join(format!("image/{}/setup.m", classes[0])), "% matlab\n");
    write(&root.join(format!("image/{}/setup.asv", classes[0])), "% autosave\n");
}

/// One Washington frame group of size `w`×`h`; `depth_mm(x, y)` gives the depth; `skip` names the
/// kinds not to write (an incomplete group).
pub struct Group<'a> {
    pub dir: &'a Path,
    pub instance: &'a str,
    pub video: u32,
    pub frame: u32,
    pub size: (u32, u32),
    pub loc: (u32, u32),
    pub skip: &'a [&'a str],
}

pub fn washington_group(g: &Group, depth_mm: impl Fn(u32, u32) -> u16) -> PathBuf {
    let stem = g.dir.join(format!("{}_{}_{}", g.instance, g.video, g.frame));
    let path = |kind: &str| PathBuf::from(format!("{}_{kind}", stem.display()));
    let (w, h) = g.size;
    if !g.skip.contains(&"crop.png") {
        png_rgb(&path("crop.png"), &rgb(w, h, g.frame));
    }
    if !g.skip.contains(&"depthcrop.png") {
        png_depth(&path("depthcrop.png"), &Depth16::from_fn(w, h, |x, y| Luma([depth_mm(x, y)])));
    }
    if !g.skip.contains(&"maskcrop.png") {
        png_gray(
            &path("maskcrop.png"),
            &GrayImage::from_fn(w, h, |x, _| Luma([if x > 0 { 255 } else { 0 }])),
        );
    }
    if !g.skip.contains(&"loc.txt") {
        write(&path("loc.txt"), &format!("{},{}\n", g.loc.0, g.loc.1));
    }
    stem
}

/// Writes `rgbd-dataset/<cat>/<cat>_<i>/…` with `instances` instances per category, videos 1, 2
/// and 4, frames `1..=frames` each; all groups complete, 4×3 crops, depth 800 + x + 10·y mm with
/// pixel (0, 0) missing, loc `(100 + frame, 50 + video)`.
pub fn washington(root: &Path, categories: &[&str], instances: u32, frames: u32) {
    for cat in categories {
        for i in 1..=instances {
            let inst = format!("{cat}_{i}");
            let dir = root.join("rgbd-dataset").join(cat).join(&inst);
            mkdir(&dir);
            for video in [1, 2, 4] {
                for frame in 1..=frames {
                    let g = Group {
                        dir: &dir,
                        instance: &inst,
                        video,
                        frame,
                        size: (4, 3),
                        loc: (100 + frame, 50 + video),
                        skip: &[],
                    };
                    washington_group(&g, |x, y| if x == 0 && y == 0 { 0 } else { (800 + x + 10 * y) as u16 });
                }
            }
        }
    }
}
