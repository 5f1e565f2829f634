//! Washington RGB-D Object (cropped) layout writer (docs/datasets.md):
//! `rgbd-dataset/<cat>/<cat>_<i>/<cat>_<i>_<video>_<frame>_{crop.png,depthcrop.png,maskcrop.png,loc.txt}`,
//! depth 16-bit millimetres (0 = missing), mask 0/255, `loc.txt` = `x,y` 1-based top-left of the
//! crop in the full frame; plus `testinstance_ids.txt` (10 trials) and a material map for the
//! synthetic categories (`<material>_<class>`), so the real reader loads it unchanged.

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use image::{DynamicImage, GrayImage, ImageBuffer, Luma, RgbImage};
use rand::RngExt;

use crate::views::ObjectView;
use crate::world::stream;
use matmap_data::error::Result;
use matmap_data::fsutil::write_atomic;
use matmap_data::image_io::write_png_nosync as write_png;
use matmap_data::taxonomy::Material;

/// Category name of a synthetic object: material and class (spaces → `_`), so the category alone
/// fixes the material as in Washington's object categories.
pub fn category(material: Material, class: &str) -> String {
    format!("{}_{}", material.name(), class.replace([' ', '-'], "_").to_ascii_lowercase())
}

/// The four files of one view, written under `root/rgbd-dataset/`.
pub fn write_view(
    root: &Path,
    cat: &str,
    instance: usize,
    video: u32,
    frame: u32,
    view: &ObjectView,
) -> Result<PathBuf> {
    let dir = root.join("rgbd-dataset").join(cat).join(format!("{cat}_{instance}"));
    let stem = format!("{cat}_{instance}_{video}_{frame}_");
    let [cx0, cy0, cx1, cy1] = view.crop;
    let [wx0, wy0, _, _] = view.rendered.window;
    let ww = view.rendered.width();
    let (cw, ch) = (cx1 - cx0, cy1 - cy0);
    let idx = |x: u32, y: u32| ((y - wy0) * ww + (x - wx0)) as usize;
    let rgb = RgbImage::from_fn(cw, ch, |x, y| *view.measured.rgb.get_pixel(cx0 + x - wx0, cy0 + y - wy0));
    let depth = ImageBuffer::<Luma<u16>, Vec<u16>>::from_fn(cw, ch, |x, y| {
        let z = view.measured.depth[idx(cx0 + x, cy0 + y)];
        Luma([if z > 0.0 { (z as f64 * 1000.0).round().min(65535.0) as u16 } else { 0 }])
    });
    let mask =
        GrayImage::from_fn(cw, ch, |x, y| Luma([if view.mask[idx(cx0 + x, cy0 + y)] { 255 } else { 0 }]));
    write_png(&dir.join(format!("{stem}crop.png")), &DynamicImage::ImageRgb8(rgb))?;
    write_png(&dir.join(format!("{stem}depthcrop.png")), &DynamicImage::ImageLuma16(depth))?;
    write_png(&dir.join(format!("{stem}maskcrop.png")), &DynamicImage::ImageLuma8(mask))?;
    matmap_data::fsutil::write_atomic_nosync(
        &dir.join(format!("{stem}loc.txt")),
        format!("{},{}\n", cx0 + 1, cy0 + 1).as_bytes(),
    )?;
    Ok(dir)
}

/// `testinstance_ids.txt`: ten trials, each naming one held-out instance per category.
pub fn write_trials(root: &Path, instances: &BTreeMap<String, Vec<usize>>, seed: u64) -> Result<()> {
    let mut rng = stream(seed, 9000);
    let mut s = String::new();
    for trial in 1..=10 {
        let _ = writeln!(s, "******trial {trial}******");
        for (cat, ids) in instances.iter().filter(|(_, ids)| !ids.is_empty()) {
            let _ = writeln!(s, "{cat}_{}", ids[rng.random_range(0..ids.len())]);
        }
        s.push('\n');
    }
    write_atomic(&root.join("testinstance_ids.txt"), s.as_bytes())
}

/// `materials.toml`: the category → material table (MaterialMap format) for the synthetic categories.
pub fn write_material_map(root: &Path, cats: &BTreeMap<String, Material>) -> Result<()> {
    let mut s = String::from(
        "# Synthetic Washington-layout categories: <material>_<class> → material.\ndataset = \"synth-washington\"\n\n[map]\n",
    );
    for (cat, m) in cats {
        let _ = writeln!(s, "{cat} = \"{}\"", m.name());
    }
    write_atomic(&root.join("materials.toml"), s.as_bytes())
}
