//! YOLOv5 target assignment (`build_targets`): which anchor of which grid cell of which scale is
//! responsible for a ground-truth box. A box matches every anchor whose width and height ratios
//! are within `anchor_t` (no IoU threshold), and besides its own cell it is also assigned to the
//! two neighbouring cells nearest to its centre (left/right and up/down), which triples the
//! positives and is why YOLOv5 decodes offsets in (−0.5, 1.5) rather than (0, 1).

use super::anchors::AnchorSet;
use super::batch::TargetBox;

/// The five candidate cell offsets of YOLOv5, scaled by `g = 0.5`: the own cell, then the
/// left, upper, right and lower neighbour (subtracted from the centre).
const OFFSETS: [[f32; 2]; 5] = [[0.0, 0.0], [0.5, 0.0], [0.0, 0.5], [-0.5, 0.0], [0.0, -0.5]];

/// One positive sample: a target box assigned to one anchor in one cell of one scale.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Assignment {
    /// Image index in the batch.
    pub image: usize,
    /// Anchor index within the scale (0..3).
    pub anchor: usize,
    /// Grid row.
    pub gj: usize,
    /// Grid column.
    pub gi: usize,
    /// Target box relative to the cell, in grid units: centre `(x − gi, y − gj)` in
    /// (−0.5, 1.5), then width and height.
    pub tbox: [f32; 4],
    /// The anchor's `[w, h]` in grid units.
    pub anchor_wh: [f32; 2],
    /// Class index.
    pub class: usize,
}

/// Assigns `targets` (normalised boxes) on a scale with grid `ny × nx`, in YOLOv5's order
/// (offset-major, then anchor, then target), so that later duplicates win like YOLOv5's
/// index-put of the objectness targets.
pub fn build_targets(
    targets: &[TargetBox],
    anchors: &AnchorSet,
    level: usize,
    grid: [usize; 2],
    anchor_t: f32,
) -> Vec<Assignment> {
    let [ny, nx] = grid;
    let (fx, fy) = (nx as f32, ny as f32);
    // Anchor-shape filter: max(r, 1/r) < anchor_t for both sides.
    let mut matched = Vec::new();
    for a in 0..anchors.per_level() {
        let anchor_wh = anchors.grid_units(level, a);
        for t in targets {
            let (gw, gh) = (t.w * fx, t.h * fy);
            let rw = gw / anchor_wh[0];
            let rh = gh / anchor_wh[1];
            let worst = rw.max(1.0 / rw).max(rh.max(1.0 / rh));
            if worst < anchor_t {
                matched.push((a, anchor_wh, t));
            }
        }
    }
    let mut out = Vec::new();
    for (k, off) in OFFSETS.iter().enumerate() {
        for &(a, anchor_wh, t) in &matched {
            let (gx, gy) = (t.cx * fx, t.cy * fy);
            let (gxi, gyi) = (fx - gx, fy - gy);
            let use_it = match k {
                0 => true,
                1 => gx % 1.0 < 0.5 && gx > 1.0,
                2 => gy % 1.0 < 0.5 && gy > 1.0,
                3 => gxi % 1.0 < 0.5 && gxi > 1.0,
                _ => gyi % 1.0 < 0.5 && gyi > 1.0,
            };
            if !use_it {
                continue;
            }
            let gi = ((gx - off[0]).floor().max(0.0) as usize).min(nx - 1);
            let gj = ((gy - off[1]).floor().max(0.0) as usize).min(ny - 1);
            out.push(Assignment {
                image: t.image,
                anchor: a,
                gj,
                gi,
                tbox: [gx - gi as f32, gy - gj as f32, t.w * fx, t.h * fy],
                anchor_wh,
                class: t.class,
            });
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// YOLOv5 default anchors at 640: P3 (10,13) (16,30) (33,23), stride 8.
    fn anchors() -> AnchorSet {
        AnchorSet::new(
            [
                [[10.0, 13.0], [16.0, 30.0], [33.0, 23.0]],
                [[30.0, 61.0], [62.0, 45.0], [59.0, 119.0]],
                [[116.0, 90.0], [156.0, 198.0], [373.0, 326.0]],
            ],
            [8.0, 16.0, 32.0],
        )
    }

    #[test]
    fn box_goes_to_matching_anchors_and_two_neighbour_cells() {
        // 640 input, P3 grid 80×80. Box centre (0.1, 0.2)·80 = (8.2, 16.3) cells: x fraction 0.2
        // < 0.5 → left neighbour (gi 7); y fraction 0.3 → upper neighbour (gj 15).
        // Size 32×24 px = 4×3 cells; anchors in cells (1.25,1.625) (2,3.75) (4.125,2.875):
        // ratios max 3.2, 2, 1.04 → all three anchors match (< 4).
        let t = TargetBox { image: 1, class: 2, cx: 0.1025, cy: 0.20375, w: 0.05, h: 0.0375 };
        let a = build_targets(&[t], &anchors(), 0, [80, 80], 4.0);
        let cells: Vec<(usize, usize, usize)> = a.iter().map(|x| (x.anchor, x.gj, x.gi)).collect();
        assert_eq!(
            cells,
            vec![
                (0, 16, 8),
                (1, 16, 8),
                (2, 16, 8),
                (0, 16, 7),
                (1, 16, 7),
                (2, 16, 7),
                (0, 15, 8),
                (1, 15, 8),
                (2, 15, 8),
            ]
        );
        assert!(a.iter().all(|x| x.image == 1 && x.class == 2));
        // Own cell offset (0.2, 0.3); left neighbour sees x offset 1.2; upper sees y 1.3.
        let close = |u: f32, v: f32| (u - v).abs() < 1e-4;
        assert!(close(a[0].tbox[0], 0.2) && close(a[0].tbox[1], 0.3));
        assert!(close(a[3].tbox[0], 1.2) && close(a[6].tbox[1], 1.3));
        assert!(close(a[0].tbox[2], 4.0) && close(a[0].tbox[3], 3.0));
        assert_eq!(a[2].anchor_wh, [4.125, 2.875]);
    }

    #[test]
    fn anchor_ratio_filter_and_far_side_neighbours() {
        // On P5 (20×20 at 640), a 48×48 px box (1.5 cells) against anchors 3.6×2.8, 4.9×6.2,
        // 11.7×10.2 cells: ratios 2.4, 4.1, 7.8 → only anchor 0 matches.
        // Centre at (10.7, 5.9) cells: x fraction 0.7 → right neighbour (gi 11), y 0.9 →
        // lower neighbour (gj 6).
        let t = TargetBox {
            image: 0,
            class: 0,
            cx: 10.7 / 20.0,
            cy: 5.9 / 20.0,
            w: 48.0 / 640.0,
            h: 48.0 / 640.0,
        };
        let a = build_targets(&[t], &anchors(), 2, [20, 20], 4.0);
        let cells: Vec<(usize, usize, usize)> = a.iter().map(|x| (x.anchor, x.gj, x.gi)).collect();
        assert_eq!(cells, vec![(0, 5, 10), (0, 5, 11), (0, 6, 10)]);
        assert!((a[1].tbox[0] + 0.3).abs() < 1e-4, "{:?}", a[1].tbox);
    }

    #[test]
    fn boxes_near_the_border_get_no_outside_neighbour() {
        // Centre (0.3, 0.3) cells: fractions < 0.5 but gx, gy ≤ 1, so no left/up neighbour.
        let t = TargetBox {
            image: 0,
            class: 0,
            cx: 0.3 / 80.0,
            cy: 0.3 / 80.0,
            w: 10.0 / 640.0,
            h: 13.0 / 640.0,
        };
        let a = build_targets(&[t], &anchors(), 0, [80, 80], 4.0);
        assert!(a.iter().all(|x| x.gi == 0 && x.gj == 0));
        assert_eq!(a.len(), 3, "all three anchors match (worst ratios 1, 2.3, 3.3)");
    }
}
