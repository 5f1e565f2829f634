//! Minimal raster drawing for report figures: filled rectangles and text in the embedded bitmap
//! font (no font file or plotting stack needed at run time).

use image::{Rgb, RgbImage};

use super::font::{GLYPH_H, GLYPH_W, GLYPHS};

pub fn fill_rect(img: &mut RgbImage, x: u32, y: u32, w: u32, h: u32, c: [u8; 3]) {
    for yy in y..(y + h).min(img.height()) {
        for xx in x..(x + w).min(img.width()) {
            img.put_pixel(xx, yy, Rgb(c));
        }
    }
}

/// Width in pixels of `text` at integer `scale`.
pub fn text_width(text: &str, scale: u32) -> u32 {
    text.chars().count() as u32 * GLYPH_W * scale
}

pub fn text_height(scale: u32) -> u32 {
    GLYPH_H * scale
}

/// Draws `text` with its top-left corner at (x, y); characters outside printable ASCII become `?`.
pub fn draw_text(img: &mut RgbImage, x: u32, y: u32, text: &str, scale: u32, c: [u8; 3]) {
    for (i, ch) in text.chars().enumerate() {
        let code = if (' '..='~').contains(&ch) { ch as usize - 32 } else { '?' as usize - 32 };
        let glyph = &GLYPHS[code];
        let ox = x + i as u32 * GLYPH_W * scale;
        for (row, bits) in glyph.iter().enumerate() {
            for col in 0..GLYPH_W {
                if bits & (1 << col) != 0 {
                    fill_rect(img, ox + col * scale, y + row as u32 * scale, scale, scale, c);
                }
            }
        }
    }
}

/// Draws `text` rotated 90° counter-clockwise (reading bottom to top), bottom-left at (x, y).
pub fn draw_text_vertical(img: &mut RgbImage, x: u32, y: u32, text: &str, scale: u32, c: [u8; 3]) {
    let w = text_width(text, scale);
    let h = text_height(scale);
    let mut tmp = RgbImage::from_pixel(w.max(1), h, Rgb([0, 0, 0]));
    draw_text(&mut tmp, 0, 0, text, scale, [255, 255, 255]);
    for ty in 0..h {
        for tx in 0..w {
            if tmp.get_pixel(tx, ty)[0] > 0 {
                let (px, py) = (x + ty, y.saturating_sub(tx));
                if px < img.width() && py < img.height() {
                    img.put_pixel(px, py, Rgb(c));
                }
            }
        }
    }
}
