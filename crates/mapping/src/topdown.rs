//! A top-down picture of the labelled map (the demo's `topdown.png`): an orthographic projection
//! of `map.ply`'s points onto the floor plane, each pixel showing the highest point that falls in
//! it, coloured by its material (the colour map of `map.ply`, docs/formats.md), with a legend of the
//! materials present.
//!
//! The map frame of a SLAM run is the first camera's frame, whose "up" is arbitrary; the caller
//! passes the rigid transform into a z-up frame (for the synthetic world: the ATE alignment to
//! the ground truth, whose room frame has z up and the floor at z = 0, `synth/scene.rs`).
//! Unlabelled points (walls, floor) are drawn in grey, darker the lower they are, so the room's
//! outline stays readable around the labelled objects. Each object (a `map.ply` instance) gets the
//! outline of its points' footprint and its class name; the camera path, when given, is drawn as
//! a dark line; a scale bar sits under the map.
//!
//! Without a ground truth to align to, [`super::up`] finds "up" from the camera poses.

use std::path::Path;

use image::{DynamicImage, RgbImage};
use matmap_data::Material;
use matmap_data::raster::canvas::{draw_line, draw_text, fill_rect, text_height, text_width};
use nalgebra::{Isometry3, Point3};
use serde::Serialize;

use super::map::LabelledCloud;
use crate::error::{MappingError, Result};

/// How the picture is laid out.
#[derive(Debug, Clone)]
pub struct TopDownOptions {
    /// Longest side of the map area in pixels (the metric extent is scaled to fit it).
    pub size_px: u32,
    /// Border around the map area, in pixels.
    pub margin_px: u32,
    /// Points above this height (metres, in the z-up frame) are left out, so a ceiling does not
    /// hide the room; `None` keeps every point.
    pub max_height: Option<f32>,
    /// Draw the legend (one swatch and name per material present) to the right of the map.
    pub legend: bool,
    /// Fraction of points cut at each side of the x and y ranges (outliers, see `render_topdown`).
    pub extent_quantile: f32,
    /// Side of the square drawn per point, in pixels (a map cloud is sparse at fine scales).
    pub point_px: u32,
    pub background: [u8; 3],
    /// Outline and name each object.
    pub outlines: bool,
    /// Camera centres in the map's frame (the same frame as the cloud), drawn as a path.
    pub camera_path: Vec<[f64; 3]>,
    /// Draw a scale bar under the map.
    pub scale_bar: bool,
}

impl Default for TopDownOptions {
    fn default() -> Self {
        TopDownOptions {
            size_px: 640,
            margin_px: 16,
            max_height: Some(2.0),
            legend: true,
            point_px: 2,
            extent_quantile: 0.002,
            background: [255; 3],
            outlines: true,
            camera_path: Vec::new(),
            scale_bar: true,
        }
    }
}

/// What the picture shows, for the caption in `summary.md`.
#[derive(Debug, Clone, Serialize)]
pub struct TopDownInfo {
    pub width: u32,
    pub height: u32,
    /// Metres per pixel of the map area.
    pub metres_per_pixel: f32,
    /// Extent of the drawn points in the z-up frame: `[x_min, y_min]`, `[x_max, y_max]`.
    pub extent_min: [f32; 2],
    pub extent_max: [f32; 2],
    pub points_drawn: usize,
    /// Materials present among the drawn points, in taxonomy order, with their point counts.
    pub materials: Vec<(Material, usize)>,
}

/// Renders the cloud seen from above: x to the right, y up the picture.
pub fn render_topdown(
    cloud: &LabelledCloud,
    to_z_up: &Isometry3<f64>,
    opts: &TopDownOptions,
) -> Result<(RgbImage, TopDownInfo)> {
    let origin = Path::new("top-down map");
    if opts.size_px < 8 {
        return Err(MappingError::invalid(
            origin,
            format!("size_px must be at least 8, got {}", opts.size_px),
        ));
    }
    let mut pts: Vec<([f32; 3], u8)> = Vec::with_capacity(cloud.points.len());
    // Per object (instance id): its class index and the footprint of its points.
    let mut footprints: std::collections::BTreeMap<i32, (u16, [f32; 2], [f32; 2])> = Default::default();
    for (i, (p, m)) in cloud.points.iter().zip(&cloud.material).enumerate() {
        let q = to_z_up * Point3::new(p[0] as f64, p[1] as f64, p[2] as f64);
        let q = [q.x as f32, q.y as f32, q.z as f32];
        if !(q.iter().all(|v| v.is_finite()) && opts.max_height.is_none_or(|h| q[2] <= h)) {
            continue;
        }
        pts.push((q, *m));
        let id = cloud.instance.get(i).copied().unwrap_or(0);
        if id != 0 {
            let class = cloud.class.get(i).copied().unwrap_or(0);
            let e = footprints.entry(id).or_insert((class, [q[0], q[1]], [q[0], q[1]]));
            e.1 = [e.1[0].min(q[0]), e.1[1].min(q[1])];
            e.2 = [e.2[0].max(q[0]), e.2[1].max(q[1])];
        }
    }
    if pts.is_empty() {
        return Err(MappingError::invalid(origin, "the map has no points to draw".to_string()));
    }
    // The picture spans the `extent_quantile` .. 1 - `extent_quantile` range of x and y, so a few
    // stray depth points far outside the room do not shrink it; points outside are left out.
    let (mut lo, mut hi) = ([f32::MAX; 3], [f32::MIN; 3]);
    for k in 0..3 {
        let mut v: Vec<f32> = pts.iter().map(|(q, _)| q[k]).collect();
        v.sort_by(f32::total_cmp);
        let cut = if k < 2 { (opts.extent_quantile.clamp(0.0, 0.49) * v.len() as f32) as usize } else { 0 };
        lo[k] = v[cut];
        hi[k] = v[v.len() - 1 - cut];
    }
    pts.retain(|(q, _)| (0..2).all(|k| q[k] >= lo[k] && q[k] <= hi[k]));
    let span = (hi[0] - lo[0]).max(hi[1] - lo[1]).max(1e-3);
    let mpp = span / opts.size_px as f32;
    let map_w = (((hi[0] - lo[0]) / mpp).ceil() as u32).clamp(1, opts.size_px);
    let map_h = (((hi[1] - lo[1]) / mpp).ceil() as u32).clamp(1, opts.size_px);

    let mut counts = [0usize; 11];
    for (_, m) in &pts {
        if let Some(c) = counts.get_mut(*m as usize) {
            *c += 1;
        }
    }
    let present: Vec<(Material, usize)> = Material::WITH_OTHER
        .iter()
        .filter_map(|m| counts.get(m.index() as usize).filter(|c| **c > 0).map(|c| (*m, *c)))
        .collect();

    let scale = 1;
    let row_h = text_height(scale) + 6;
    let legend_w = if opts.legend {
        let names = present.iter().map(|(m, _)| text_width(m.name(), scale)).max().unwrap_or(0);
        let title = text_width("unlabelled", scale);
        24 + names.max(title) + opts.margin_px
    } else {
        0
    };
    let legend_h = if opts.legend { (present.len() as u32 + 1) * row_h } else { 0 };
    let bar_h = if opts.scale_bar { row_h + 6 } else { 0 };
    let width = map_w + 2 * opts.margin_px + legend_w;
    let height = (map_h + bar_h).max(legend_h) + 2 * opts.margin_px;
    let mut img = RgbImage::from_pixel(width, height, image::Rgb(opts.background));

    // Map-area pixel of a z-up point (clamped into the area).
    let to_px = |x: f32, y: f32| -> (i64, i64) {
        let px = ((x - lo[0]) / mpp).floor().clamp(0.0, (map_w - 1) as f32) as i64 + opts.margin_px as i64;
        let py = (map_h - 1) as i64 - ((y - lo[1]) / mpp).floor().clamp(0.0, (map_h - 1) as f32) as i64
            + opts.margin_px as i64;
        (px, py)
    };
    // Painter's order: low points first, so each pixel ends with the highest point above it.
    pts.sort_by(|a, b| a.0[2].total_cmp(&b.0[2]));
    let height_span = (hi[2] - lo[2]).max(1e-3);
    for (q, m) in &pts {
        let (px, py) = to_px(q[0], q[1]);
        let (px, py) = (px as u32, py as u32);
        let colour = match Material::from_index(*m) {
            Some(Material::Unlabeled) | None => {
                let t = (q[2] - lo[2]) / height_span;
                let g = (170.0 + 50.0 * t).clamp(0.0, 255.0) as u8;
                [g, g, g]
            }
            Some(mat) => mat.colour(),
        };
        fill_rect(&mut img, px, py, opts.point_px.max(1), opts.point_px.max(1), colour);
    }
    if !opts.camera_path.is_empty() {
        let path: Vec<(i64, i64)> = opts
            .camera_path
            .iter()
            .map(|c| to_z_up * Point3::new(c[0], c[1], c[2]))
            .filter(|q| q.x.is_finite() && q.y.is_finite())
            .map(|q| to_px(q.x as f32, q.y as f32))
            .collect();
        for w in path.windows(2) {
            draw_line(&mut img, w[0], w[1], [40, 40, 40]);
        }
        if let Some(&(x, y)) = path.first() {
            fill_rect(&mut img, (x - 2).max(0) as u32, (y - 2).max(0) as u32, 5, 5, [0, 150, 0]);
        }
    }
    if opts.outlines {
        for (class, min, max) in footprints.values() {
            let (x0, y1) = to_px(min[0], min[1]);
            let (x1, y0) = to_px(max[0], max[1]);
            let c = [60, 60, 60];
            for (a, b) in
                [((x0, y0), (x1, y0)), ((x1, y0), (x1, y1)), ((x1, y1), (x0, y1)), ((x0, y1), (x0, y0))]
            {
                draw_line(&mut img, a, b, c);
            }
            let name = cloud.classes.get(*class as usize).map_or("object", String::as_str);
            let ty = (y0 - text_height(scale) as i64 - 1).max(0) as u32;
            draw_text(&mut img, x0.max(0) as u32, ty, name, scale, [20, 20, 20]);
        }
    }
    if opts.scale_bar {
        // The longest of 1-2-5 steps that fits a quarter of the map's width.
        let quarter = map_w as f32 * mpp / 4.0;
        let metres = [0.05f32, 0.1, 0.2, 0.5, 1.0, 2.0, 5.0, 10.0, 20.0, 50.0]
            .into_iter()
            .rfind(|m| *m <= quarter)
            .unwrap_or(0.05);
        let len = ((metres / mpp).round() as u32).max(1);
        let (x, y) = (opts.margin_px, opts.margin_px + map_h + 6);
        fill_rect(&mut img, x, y, len, 3, [20, 20, 20]);
        fill_rect(&mut img, x, y.saturating_sub(3), 1, 9, [20, 20, 20]);
        fill_rect(&mut img, x + len - 1, y.saturating_sub(3), 1, 9, [20, 20, 20]);
        let label =
            if metres >= 1.0 { format!("{metres} m") } else { format!("{} cm", (metres * 100.0).round()) };
        draw_text(&mut img, x + len + 6, y.saturating_sub(2), &label, scale, [20, 20, 20]);
    }
    if opts.legend {
        let x0 = opts.margin_px * 2 + map_w;
        let mut y = opts.margin_px;
        let entries = std::iter::once(("unlabelled", [195, 195, 195]))
            .chain(present.iter().map(|(m, _)| (m.name(), m.colour())));
        for (name, colour) in entries {
            fill_rect(&mut img, x0, y, 14, text_height(scale), [60, 60, 60]);
            fill_rect(&mut img, x0 + 1, y + 1, 12, text_height(scale) - 2, colour);
            draw_text(&mut img, x0 + 20, y, name, scale, [20, 20, 20]);
            y += row_h;
        }
    }
    let info = TopDownInfo {
        width,
        height,
        metres_per_pixel: mpp,
        extent_min: [lo[0], lo[1]],
        extent_max: [hi[0], hi[1]],
        points_drawn: pts.len(),
        materials: present,
    };
    Ok((img, info))
}

/// Renders and writes the picture as a PNG, atomically.
pub fn write_topdown_png(
    path: &Path,
    cloud: &LabelledCloud,
    to_z_up: &Isometry3<f64>,
    opts: &TopDownOptions,
) -> Result<TopDownInfo> {
    let (img, info) = render_topdown(cloud, to_z_up, opts)?;
    matmap_data::image_io::write_png(path, &DynamicImage::ImageRgb8(img))?;
    Ok(info)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cloud(points: Vec<([f32; 3], u8)>) -> LabelledCloud {
        let n = points.len();
        LabelledCloud {
            points: points.iter().map(|p| p.0).collect(),
            colours: vec![[0, 0, 0]; n],
            material: points.iter().map(|p| p.1).collect(),
            instance: vec![0; n],
            class: vec![0; n],
            classes: vec![],
            confidence: vec![1.0; n],
            top: vec![],
            objects: vec![],
        }
    }

    fn pixel_of(info: &TopDownInfo, opts: &TopDownOptions, x: f32, y: f32) -> (u32, u32) {
        let map_h = ((info.extent_max[1] - info.extent_min[1]) / info.metres_per_pixel).ceil() as u32;
        let px = ((x - info.extent_min[0]) / info.metres_per_pixel) as u32;
        let py = ((y - info.extent_min[1]) / info.metres_per_pixel) as u32;
        (px.min(opts.size_px - 1) + opts.margin_px, map_h - 1 - py.min(map_h - 1) + opts.margin_px)
    }

    #[test]
    fn the_highest_point_wins_and_the_legend_lists_present_materials() {
        let wood = Material::Wood.index();
        let glass = Material::Glass.index();
        // A 2 m x 1 m floor of unlabelled points, a wooden box at (0.5, 0.5) and a glass one
        // on top of part of it.
        let mut pts = Vec::new();
        for i in 0..=40 {
            for j in 0..=20 {
                pts.push(([i as f32 * 0.05, j as f32 * 0.05, 0.0], 255));
            }
        }
        pts.push(([0.5, 0.5, 0.4], wood));
        pts.push(([1.5, 0.5, 0.9], glass));
        pts.push(([1.5, 0.5, 0.3], wood)); // below the glass point: hidden
        pts.push(([1.0, 0.5, 2.5], glass)); // above max_height: left out
        let opts =
            TopDownOptions { size_px: 100, point_px: 1, extent_quantile: 0.0, ..TopDownOptions::default() };
        let (img, info) = render_topdown(&cloud(pts), &Isometry3::identity(), &opts).unwrap();
        assert_eq!(info.points_drawn, 41 * 21 + 3);
        assert!((info.metres_per_pixel - 0.02).abs() < 1e-6, "{}", info.metres_per_pixel);
        assert_eq!(info.materials, vec![(Material::Glass, 1), (Material::Wood, 2)]);
        let (x, y) = pixel_of(&info, &opts, 0.5, 0.5);
        assert_eq!(img.get_pixel(x, y).0, Material::Wood.colour());
        let (x, y) = pixel_of(&info, &opts, 1.5, 0.5);
        assert_eq!(img.get_pixel(x, y).0, Material::Glass.colour());
        // y grows up the picture: the top-left map pixel is the floor's (0, 1) corner, grey.
        let (x, y) = pixel_of(&info, &opts, 0.0, 1.0);
        assert_eq!((x, y), (opts.margin_px, opts.margin_px));
        let g = img.get_pixel(x, y).0;
        assert!(g[0] == g[1] && g[1] == g[2] && g[0] > 150, "{g:?}");
        // Legend to the right of a 100 x 50 map area: its swatches carry the material colours.
        assert!(img.width() > 100 + 2 * opts.margin_px + 40);
        let legend: Vec<[u8; 3]> =
            img.pixels().map(|p| p.0).filter(|c| *c == Material::Glass.colour()).collect();
        assert!(legend.len() > 10, "the legend swatch of glass is drawn");
    }

    #[test]
    fn the_transform_puts_the_floor_below_and_an_empty_map_is_an_error() {
        // A cloud in a y-down camera-like frame: rotating it by -90 degrees about x makes z up.
        let to_z_up = Isometry3::rotation(nalgebra::Vector3::x() * (-std::f64::consts::FRAC_PI_2));
        let pts = vec![([0.0, 0.0, 0.0], 255), ([1.0, 0.0, 1.0], Material::Metal.index())];
        let opts = TopDownOptions {
            size_px: 50,
            max_height: None,
            extent_quantile: 0.0,
            ..TopDownOptions::default()
        };
        let (_, info) = render_topdown(&cloud(pts), &to_z_up, &opts).unwrap();
        assert!((info.extent_max[1] - info.extent_min[1] - 1.0).abs() < 1e-5, "{info:?}");
        // A stray point 50 m away does not stretch the picture (0.2 % cut per side).
        let mut pts: Vec<([f32; 3], u8)> =
            (0..1000).map(|i| ([(i % 32) as f32 / 31.0, (i / 32) as f32 / 31.0, 0.0], 255)).collect();
        pts.push(([50.0, 0.5, 0.0], 255));
        let (_, info) =
            render_topdown(&cloud(pts), &Isometry3::identity(), &TopDownOptions::default()).unwrap();
        assert!(info.extent_max[0] <= 1.0 + 1e-6 && info.points_drawn < 1001, "{info:?}");
        let err = render_topdown(&cloud(vec![]), &Isometry3::identity(), &opts).unwrap_err().to_string();
        assert!(err.contains("no points"), "{err}");
    }

    #[test]
    fn objects_are_outlined_and_named_and_the_path_and_scale_are_drawn() {
        // A 2 m x 2 m floor, a wooden object (instance 7, class "desk") over [0.5, 1.0]².
        let mut pts: Vec<([f32; 3], u8)> = Vec::new();
        for i in 0..=40 {
            for j in 0..=40 {
                pts.push(([i as f32 * 0.05, j as f32 * 0.05, 0.0], 255));
            }
        }
        let n_floor = pts.len();
        for i in 0..=10 {
            for j in 0..=10 {
                pts.push(([0.5 + i as f32 * 0.05, 0.5 + j as f32 * 0.05, 0.7], Material::Wood.index()));
            }
        }
        let mut c = cloud(pts);
        c.classes = vec!["none".into(), "desk".into()];
        for i in n_floor..c.points.len() {
            c.instance[i] = 7;
            c.class[i] = 1;
        }
        let opts = TopDownOptions {
            size_px: 200,
            point_px: 1,
            extent_quantile: 0.0,
            camera_path: vec![[0.1, 0.1, 1.5], [1.9, 0.1, 1.5], [1.9, 1.9, 1.5]],
            ..TopDownOptions::default()
        };
        let (img, info) = render_topdown(&c, &Isometry3::identity(), &opts).unwrap();
        let outline = [60, 60, 60];
        // The footprint's corners are outline pixels; its inside keeps the material colour.
        for (x, y) in [(0.5, 0.5), (1.0, 1.0), (0.5, 1.0), (1.0, 0.5)] {
            let (px, py) = pixel_of(&info, &opts, x, y);
            assert_eq!(img.get_pixel(px, py).0, outline, "corner ({x}, {y})");
        }
        let (px, py) = pixel_of(&info, &opts, 0.75, 0.75);
        assert_eq!(img.get_pixel(px, py).0, Material::Wood.colour());
        // The path's middle vertex and a point on its first leg are path pixels.
        let path = [40, 40, 40];
        for (x, y) in [(1.0, 0.1), (1.9, 1.0)] {
            let (px, py) = pixel_of(&info, &opts, x, y);
            assert_eq!(img.get_pixel(px, py).0, path, "path at ({x}, {y})");
        }
        // The scale bar under the map: 2 m wide map, a quarter is 0.5 m -> a 50 px bar.
        let bar_y = opts.margin_px + 200 + 6;
        let dark: u32 =
            (0..img.width()).filter(|&x| img.get_pixel(x, bar_y + 1).0 == [20, 20, 20]).count() as u32;
        assert!((50..60).contains(&dark), "{dark} dark pixels on the scale bar's row");
    }
}
