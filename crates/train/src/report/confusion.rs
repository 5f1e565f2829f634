//! `confusion.png`: the row-normalised confusion matrix (truth rows, prediction columns) as a
//! labelled heat map with the percentage in every cell, like the paper's Fig. 5.

use std::path::Path;

use image::{DynamicImage, RgbImage};

use super::canvas::{draw_text, draw_text_vertical, fill_rect, text_height, text_width};
use crate::error::{Result, TrainError};
use crate::metrics::Confusion;

const CELL: u32 = 56;
const SCALE: u32 = 1;

fn heat(v: f64) -> [u8; 3] {
    // White → deep blue.
    let t = v.clamp(0.0, 1.0);
    [(255.0 * (1.0 - 0.85 * t)) as u8, (255.0 * (1.0 - 0.65 * t)) as u8, (255.0 * (1.0 - 0.25 * t)) as u8]
}

pub fn render_confusion(c: &Confusion, title: &str) -> RgbImage {
    let n = c.classes.len() as u32;
    let label_w = c.classes.iter().map(|s| text_width(s, SCALE)).max().unwrap_or(0) + 12;
    let top = 2 * text_height(2) + 8;
    let left = label_w + text_height(SCALE) + 10;
    let (w, h) = (left + n * CELL + 20, top + n * CELL + label_w + text_height(SCALE) + 16);
    let mut img = RgbImage::from_pixel(w, h, image::Rgb([255, 255, 255]));
    draw_text(&mut img, 8, 6, title, 2, [0, 0, 0]);
    for (i, row) in c.counts.iter().enumerate() {
        let support: u64 = row.iter().sum();
        for (j, &k) in row.iter().enumerate() {
            let v = if support > 0 { k as f64 / support as f64 } else { 0.0 };
            let (x, y) = (left + j as u32 * CELL, top + i as u32 * CELL);
            fill_rect(&mut img, x, y, CELL - 1, CELL - 1, heat(v));
            let txt = if support > 0 { format!("{:.0}", 100.0 * v) } else { "-".into() };
            let ink = if v > 0.55 { [255, 255, 255] } else { [0, 0, 0] };
            draw_text(
                &mut img,
                x + (CELL - text_width(&txt, SCALE)) / 2,
                y + (CELL - text_height(SCALE)) / 2,
                &txt,
                SCALE,
                ink,
            );
        }
        let name = &c.classes[i];
        let y = top + i as u32 * CELL + (CELL - text_height(SCALE)) / 2;
        draw_text(&mut img, left - text_width(name, SCALE) - 6, y, name, SCALE, [0, 0, 0]);
        let x = left + i as u32 * CELL + (CELL - text_height(SCALE)) / 2;
        draw_text_vertical(&mut img, x, top + n * CELL + 4 + text_width(name, SCALE), name, SCALE, [0, 0, 0]);
    }
    draw_text_vertical(
        &mut img,
        4,
        top + (n * CELL + text_width("truth", SCALE)) / 2,
        "truth",
        SCALE,
        [90, 90, 90],
    );
    let pl = "predicted";
    draw_text(
        &mut img,
        left + (n * CELL - text_width(pl, SCALE)) / 2,
        h - text_height(SCALE) - 4,
        pl,
        SCALE,
        [90, 90, 90],
    );
    img
}

pub fn write_confusion_png(path: &Path, c: &Confusion, title: &str) -> Result<()> {
    matmap_data::image_io::write_png(path, &DynamicImage::ImageRgb8(render_confusion(c, title)))
        .map_err(TrainError::from)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cells_are_coloured_by_row_share() {
        let mut c = Confusion::new(vec!["wood".into(), "metal".into()]);
        for _ in 0..9 {
            c.add(0, 0);
        }
        c.add(0, 1);
        c.add(1, 1);
        let img = render_confusion(&c, "test");
        let n = 2;
        let label_w = text_width("metal", SCALE) + 12;
        let (left, top) = (label_w + text_height(SCALE) + 10, 2 * text_height(2) + 8);
        let corner = |i: u32, j: u32| img.get_pixel(left + j * CELL + 2, top + i * CELL + 2).0;
        assert_eq!(corner(0, 0), heat(0.9));
        assert_eq!(corner(0, 1), heat(0.1));
        assert_eq!(corner(1, 1), heat(1.0));
        assert!(img.width() > left + n * CELL);
        // Some ink was drawn for the labels.
        assert!(img.pixels().any(|p| p.0 == [0, 0, 0]));
    }
}
