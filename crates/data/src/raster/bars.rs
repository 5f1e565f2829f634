//! A horizontal bar chart of values in [0, 1] with a reference line, for `eval map --plot`'s
//! per-material IoU (each bar the IoU, its tick the ceiling of the same geometry).

use image::RgbImage;

use super::canvas::{draw_line, draw_text, fill_rect, text_height, text_width};

const BAR_H: u32 = 22;
const GAP: u32 = 8;
const PLOT_W: u32 = 400;

/// One bar: its label, its value and an optional tick (a second value drawn as a mark on the
/// bar's row), each in [0, 1] (clamped), with its colour.
pub struct Bar {
    pub label: String,
    pub value: f64,
    pub tick: Option<f64>,
    pub colour: [u8; 3],
}

/// Bars top to bottom, a dashed vertical line at `reference` (the mean), axis ticks at 0, 0.25,
/// 0.5, 0.75 and 1, the value printed after each bar.
pub fn render_bars(title: &str, bars: &[Bar], reference: Option<(f64, &str)>) -> RgbImage {
    let label_w = bars.iter().map(|b| text_width(&b.label, 1)).max().unwrap_or(0) + 12;
    let top = 2 * text_height(2) + 12;
    let left = label_w + 8;
    let rows = bars.len() as u32;
    let w = (left + PLOT_W + 60).max(text_width(title, 2) + 16);
    let h = top + rows * (BAR_H + GAP) + 3 * text_height(1) + 16;
    let mut img = RgbImage::from_pixel(w, h, image::Rgb([255, 255, 255]));
    draw_text(&mut img, 8, 6, title, 2, [0, 0, 0]);
    let x_of = |v: f64| left + (v.clamp(0.0, 1.0) * PLOT_W as f64).round() as u32;
    let bottom = top + rows * (BAR_H + GAP);
    for t in [0.0, 0.25, 0.5, 0.75, 1.0] {
        let x = x_of(t);
        draw_line(&mut img, (x as i64, top as i64 - 4), (x as i64, bottom as i64), [225, 225, 225]);
        let s = format!("{t:.2}");
        draw_text(&mut img, x.saturating_sub(text_width(&s, 1) / 2), bottom + 4, &s, 1, [90, 90, 90]);
    }
    for (i, b) in bars.iter().enumerate() {
        let y = top + i as u32 * (BAR_H + GAP);
        let ty = y + (BAR_H - text_height(1)) / 2;
        draw_text(&mut img, left - text_width(&b.label, 1) - 6, ty, &b.label, 1, [0, 0, 0]);
        let x1 = x_of(b.value);
        fill_rect(&mut img, left, y, x1 - left, BAR_H, b.colour);
        if let Some(t) = b.tick {
            let x = x_of(t);
            fill_rect(&mut img, x.saturating_sub(1), y.saturating_sub(2), 3, BAR_H + 4, [0, 0, 0]);
        }
        draw_text(&mut img, x1 + 4, ty, &format!("{:.3}", b.value), 1, [0, 0, 0]);
    }
    if let Some((r, name)) = reference {
        let x = x_of(r) as i64;
        let mut y = top as i64 - 4;
        while y < bottom as i64 {
            draw_line(&mut img, (x, y), (x, (y + 4).min(bottom as i64)), [200, 30, 30]);
            y += 8;
        }
        let s = format!("{name} {r:.3}");
        draw_text(&mut img, 8, bottom + 6 + text_height(1), &s, 1, [200, 30, 30]);
    }
    img
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_bar_is_as_long_as_its_value() {
        let bars = [
            Bar { label: "wood".into(), value: 0.5, tick: Some(0.75), colour: [10, 200, 10] },
            Bar { label: "glass".into(), value: 0.0, tick: None, colour: [10, 10, 200] },
        ];
        let img = render_bars("IoU", &bars, Some((0.25, "mean")));
        let top = 2 * text_height(2) + 12;
        let left = text_width("glass", 1) + 12 + 8;
        let y = top + BAR_H / 2;
        assert_eq!(img.get_pixel(left + PLOT_W / 2 - 2, y).0, [10, 200, 10]);
        assert_ne!(img.get_pixel(left + PLOT_W / 2 + 2, y).0, [10, 200, 10]);
        // The ceiling tick at 0.75.
        assert_eq!(img.get_pixel(left + 3 * PLOT_W / 4, y).0, [0, 0, 0]);
        // A zero bar draws nothing.
        assert_ne!(img.get_pixel(left + 1, top + BAR_H + GAP + BAR_H / 2).0, [10, 10, 200]);
    }
}
