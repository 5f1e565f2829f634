//! Minimal raster drawing for report figures: filled rectangles, lines and text in the embedded bitmap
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

/// A line of 1-pixel width between two pixels (Bresenham), clipped to the image.
pub fn draw_line(img: &mut RgbImage, a: (i64, i64), b: (i64, i64), c: [u8; 3]) {
    let (mut x, mut y) = a;
    let (dx, dy) = ((b.0 - a.0).abs(), -(b.1 - a.1).abs());
    let (sx, sy) = (if a.0 < b.0 { 1 } else { -1 }, if a.1 < b.1 { 1 } else { -1 });
    let mut err = dx + dy;
    loop {
        if x >= 0 && y >= 0 && (x as u32) < img.width() && (y as u32) < img.height() {
            img.put_pixel(x as u32, y as u32, Rgb(c));
        }
        if (x, y) == b {
            break;
        }
        let e2 = 2 * err;
        if e2 >= dy {
            err += dy;
            x += sx;
        }
        if e2 <= dx {
            err += dx;
            y += sy;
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_line_joins_its_ends_one_pixel_per_step_and_is_clipped() {
        let mut img = RgbImage::new(10, 10);
        draw_line(&mut img, (1, 1), (8, 4), [255, 0, 0]);
        let red: Vec<(u32, u32)> =
            img.enumerate_pixels().filter(|(_, _, p)| p.0 == [255, 0, 0]).map(|(x, y, _)| (x, y)).collect();
        assert!(red.contains(&(1, 1)) && red.contains(&(8, 4)));
        // Along the major axis x: exactly one pixel per column.
        assert_eq!(red.len(), 8);
        for x in 1..=8 {
            assert_eq!(red.iter().filter(|p| p.0 == x).count(), 1, "column {x}");
        }
        // A line leaving the image draws its inside part and does not panic.
        draw_line(&mut img, (-5, 9), (20, 9), [0, 255, 0]);
        assert_eq!(img.enumerate_pixels().filter(|(_, _, p)| p.0 == [0, 255, 0]).count(), 10);
    }
}
