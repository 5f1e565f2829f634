//! A labelled count matrix as a row-normalised heat map with the percentage in every cell (the
//! layout of the paper's Fig. 5): truth rows, prediction columns. Used for the classifiers'
//! `confusion.png` and the map's voxel confusion of `eval map --plot`.

use image::RgbImage;

use super::canvas::{draw_text, draw_text_vertical, fill_rect, text_height, text_width};

const CELL: u32 = 56;
const SCALE: u32 = 1;

fn heat(v: f64) -> [u8; 3] {
    // White → deep blue.
    let t = v.clamp(0.0, 1.0);
    [(255.0 * (1.0 - 0.85 * t)) as u8, (255.0 * (1.0 - 0.65 * t)) as u8, (255.0 * (1.0 - 0.25 * t)) as u8]
}

/// `counts[i][j]`: how often truth `rows[i]` was predicted as `columns[j]`. Each row is
/// normalised by its own total; an empty row shows dashes.
pub fn render_heatmap(rows: &[String], columns: &[String], counts: &[Vec<u64>], title: &str) -> RgbImage {
    let (nr, nc) = (rows.len() as u32, columns.len() as u32);
    let row_w = rows.iter().map(|s| text_width(s, SCALE)).max().unwrap_or(0) + 12;
    let col_h = columns.iter().map(|s| text_width(s, SCALE)).max().unwrap_or(0) + 12;
    let top = 2 * text_height(2) + 8;
    let left = row_w + text_height(SCALE) + 10;
    let w = (left + nc * CELL + 20).max(text_width(title, 2) + 16);
    let h = top + nr * CELL + col_h + text_height(SCALE) + 16;
    let mut img = RgbImage::from_pixel(w, h, image::Rgb([255, 255, 255]));
    draw_text(&mut img, 8, 6, title, 2, [0, 0, 0]);
    for (i, name) in rows.iter().enumerate() {
        let row = counts.get(i).map(Vec::as_slice).unwrap_or(&[]);
        let support: u64 = row.iter().sum();
        for j in 0..columns.len() {
            let k = row.get(j).copied().unwrap_or(0);
            let v = if support > 0 { k as f64 / support as f64 } else { 0.0 };
            let (x, y) = (left + j as u32 * CELL, top + i as u32 * CELL);
            fill_rect(&mut img, x, y, CELL - 1, CELL - 1, heat(v));
            let txt = if support > 0 { format!("{:.0}", 100.0 * v) } else { "-".into() };
            let ink = if v > 0.55 { [255, 255, 255] } else { [0, 0, 0] };
            let tx = x + CELL.saturating_sub(text_width(&txt, SCALE)) / 2;
            draw_text(&mut img, tx, y + (CELL - text_height(SCALE)) / 2, &txt, SCALE, ink);
        }
        let y = top + i as u32 * CELL + (CELL - text_height(SCALE)) / 2;
        draw_text(&mut img, left - text_width(name, SCALE) - 6, y, name, SCALE, [0, 0, 0]);
    }
    for (j, name) in columns.iter().enumerate() {
        let x = left + j as u32 * CELL + (CELL - text_height(SCALE)) / 2;
        draw_text_vertical(
            &mut img,
            x,
            top + nr * CELL + 4 + text_width(name, SCALE),
            name,
            SCALE,
            [0, 0, 0],
        );
    }
    let truth = "truth";
    draw_text_vertical(
        &mut img,
        4,
        top + (nr * CELL + text_width(truth, SCALE)) / 2,
        truth,
        SCALE,
        [90, 90, 90],
    );
    let pl = "predicted";
    let px = left + (nc * CELL).saturating_sub(text_width(pl, SCALE)) / 2;
    draw_text(&mut img, px, h - text_height(SCALE) - 4, pl, SCALE, [90, 90, 90]);
    img
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cells_are_shaded_by_their_row_share() {
        let names = |v: &[&str]| v.iter().map(|s| s.to_string()).collect::<Vec<_>>();
        let img = render_heatmap(
            &names(&["a", "b"]),
            &names(&["a", "b", "none"]),
            &[vec![9, 1, 0], vec![0, 0, 0]],
            "t",
        );
        let top = 2 * text_height(2) + 8;
        let left = text_width("a", SCALE) + 12 + text_height(SCALE) + 10;
        // Top-left corner pixel of each cell: row a's 90 % cell is darker than its 10 % cell;
        // row b (no support) is white.
        let px = |i: u32, j: u32| img.get_pixel(left + j * CELL + 1, top + i * CELL + 1).0;
        assert!(px(0, 0)[0] < px(0, 1)[0], "{:?} {:?}", px(0, 0), px(0, 1));
        assert_eq!(px(1, 0), [255, 255, 255]);
        assert_eq!(px(0, 2), [255, 255, 255]);
        assert_eq!(img.width(), left + 3 * CELL + 20);
    }
}
