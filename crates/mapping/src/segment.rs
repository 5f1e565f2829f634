//! The object inside a 2D box, separated from the surfaces it touches (docs/mapping.md, "Support
//! separation"): a box also covers the floor under a chair, the wall behind a monitor and the desk
//! top under a mug.
//!
//! 1. **Support.** A plane segment of the keyframe ([`super::planes`]) that continues outside the
//!    box (at least `[support] outside_min` of its samples lie outside it) is a support surface,
//!    and its samples leave the box. When that leaves less than `planar_keep` of the box, the
//!    object is itself a thin planar one on that surface (a poster or a window on a wall, a door in
//!    it), which the box bounds exactly: the box keeps the in-box samples of the support segment
//!    that fills most of it.
//! 2. **Foreground.** What is left splits into 4-connected grid components wherever neighbouring
//!    depths jump by more than `[lift] depth_jump + depth_jump_rel · z`. The object is the component
//!    with the most samples, those in the box's central half counted twice (an object fills the
//!    middle of its box); components at least `join_fraction` of its size whose mean depth lies
//!    within its depth range join it (an object split in two by something in front of it).

use super::config::{LiftConfig, SupportConfig};
use super::planes::{KeyframePlanes, NO_SEGMENT};

/// Grid samples (indices into [`KeyframePlanes::points`]) of `bbox` (`[x_min, y_min, x_max,
/// y_max]`, pixels) shrunk by `shrink` (a share of its size) per side.
pub fn box_samples(grid: &KeyframePlanes, bbox: [f32; 4], shrink: f32) -> Vec<usize> {
    let (bw, bh) = (bbox[2] - bbox[0], bbox[3] - bbox[1]);
    let s = grid.stride as f32;
    let lo = |a: f32, n: u32| ((a / s).ceil().max(0.0) as u32).min(n);
    let hi = |a: f32, n: u32| (((a / s).floor() + 1.0).max(0.0) as u32).min(n);
    let (c0, c1) = (lo(bbox[0] + shrink * bw, grid.cols), hi(bbox[2] - shrink * bw - 1e-3, grid.cols));
    let (r0, r1) = (lo(bbox[1] + shrink * bh, grid.rows), hi(bbox[3] - shrink * bh - 1e-3, grid.rows));
    let mut out = Vec::new();
    for r in r0..r1 {
        for c in c0..c1 {
            let i = (r * grid.cols + c) as usize;
            if grid.points[i].is_some() {
                out.push(i);
            }
        }
    }
    out
}

/// The samples of `inside` (box samples) that are the object, by support removal and depth
/// discontinuities; empty when nothing is left.
/// `room[p]`: plane p of `grid` is one of the room's ([`super::room_planes`]), support for every box.
pub fn segment_object(
    grid: &KeyframePlanes,
    inside: &[usize],
    room: &[bool],
    cfg: &LiftConfig,
    support: &SupportConfig,
) -> Vec<usize> {
    if inside.is_empty() {
        return Vec::new();
    }
    // Support segments: those that continue outside the box.
    let mut in_box: std::collections::BTreeMap<u32, usize> = Default::default();
    for &i in inside {
        let s = grid.segment_of[i];
        if s != NO_SEGMENT {
            *in_box.entry(s).or_default() += 1;
        }
    }
    let is_support = |s: u32| {
        let total = grid.segments[s as usize].samples;
        let inner = in_box.get(&s).copied().unwrap_or(0);
        room.get(grid.segments[s as usize].plane).copied().unwrap_or(false)
            || (total - inner) as f32 >= support.outside_min * total as f32
    };
    let off_support: Vec<usize> = inside
        .iter()
        .copied()
        .filter(|&i| {
            let s = grid.segment_of[i];
            s == NO_SEGMENT || !is_support(s)
        })
        .collect();
    let candidates = if (off_support.len() as f32) < support.planar_keep * inside.len() as f32 {
        // A thin planar object on its support: the support segment filling most of the box.
        let Some((&seg, _)) =
            in_box.iter().filter(|(s, _)| is_support(**s)).max_by_key(|(s, n)| (**n, std::cmp::Reverse(**s)))
        else {
            return off_support;
        };
        inside.iter().copied().filter(|&i| grid.segment_of[i] == seg).collect()
    } else {
        off_support
    };
    foreground(grid, &candidates, inside, cfg)
}

/// Whether a grid sample lies in the central half (in each direction) of the samples `inside`:
/// where an object is most likely to be in its box.
pub(crate) fn central_half(grid: &KeyframePlanes, inside: &[usize]) -> impl Fn(usize) -> bool {
    let cols = grid.cols as usize;
    let (mut cmin, mut cmax, mut rmin, mut rmax) = (usize::MAX, 0, usize::MAX, 0);
    for &i in inside {
        let (c, r) = (i % cols, i / cols);
        (cmin, cmax, rmin, rmax) = (cmin.min(c), cmax.max(c), rmin.min(r), rmax.max(r));
    }
    let (qc, qr) = ((cmax.saturating_sub(cmin)) / 4, (rmax.saturating_sub(rmin)) / 4);
    move |i: usize| {
        let (c, r) = (i % cols, i / cols);
        (cmin + qc..=cmax.saturating_sub(qc)).contains(&c)
            && (rmin + qr..=rmax.saturating_sub(qr)).contains(&r)
    }
}

/// Step 2: the depth-connected component that is the object, and the pieces that join it.
fn foreground(grid: &KeyframePlanes, candidates: &[usize], inside: &[usize], cfg: &LiftConfig) -> Vec<usize> {
    if candidates.is_empty() {
        return Vec::new();
    }
    let cols = grid.cols as usize;
    let z = |i: usize| grid.points[i].expect("box samples have depth")[2];
    // Component id per candidate, by flood fill over the candidates' grid neighbours.
    let index: std::collections::HashMap<usize, usize> =
        candidates.iter().enumerate().map(|(k, &i)| (i, k)).collect();
    let mut comp = vec![usize::MAX; candidates.len()];
    let mut sizes: Vec<usize> = Vec::new();
    let mut stack = Vec::new();
    for start in 0..candidates.len() {
        if comp[start] != usize::MAX {
            continue;
        }
        let id = sizes.len();
        sizes.push(0);
        comp[start] = id;
        stack.push(start);
        while let Some(k) = stack.pop() {
            sizes[id] += 1;
            let i = candidates[k];
            let zi = z(i);
            let jump = cfg.depth_jump + cfg.depth_jump_rel * zi;
            let (c, r) = (i % cols, i / cols);
            let neighbours = [
                (c > 0).then(|| i - 1),
                (c + 1 < cols).then(|| i + 1),
                (r > 0).then(|| i - cols),
                (r + 1 < grid.rows as usize).then(|| i + cols),
            ];
            for j in neighbours.into_iter().flatten() {
                if let Some(&kj) = index.get(&j)
                    && comp[kj] == usize::MAX
                    && (z(j) - zi).abs() <= jump
                {
                    comp[kj] = id;
                    stack.push(kj);
                }
            }
        }
    }
    let central = central_half(grid, inside);
    let mut score = sizes.clone();
    for (k, &i) in candidates.iter().enumerate() {
        if central(i) {
            score[comp[k]] += 1;
        }
    }
    let main = (0..sizes.len()).max_by_key(|&c| (score[c], std::cmp::Reverse(c))).expect("one component");
    let (mut zlo, mut zhi) = (f32::INFINITY, f32::NEG_INFINITY);
    let mut zsum = vec![0f64; sizes.len()];
    for (k, &i) in candidates.iter().enumerate() {
        zsum[comp[k]] += z(i) as f64;
        if comp[k] == main {
            zlo = zlo.min(z(i));
            zhi = zhi.max(z(i));
        }
    }
    let joins: Vec<bool> = (0..sizes.len())
        .map(|c| {
            let mean = (zsum[c] / sizes[c] as f64) as f32;
            c == main
                || (sizes[c] as f32 >= cfg.join_fraction * sizes[main] as f32 && (zlo..=zhi).contains(&mean))
        })
        .collect();
    candidates.iter().enumerate().filter(|(k, _)| joins[comp[*k]]).map(|(_, &i)| i).collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::MappingConfig;
    use crate::planes::{Plane, find_planes};
    use image::RgbImage;
    use matmap_data::{Camera, RgbdFrame};

    fn camera() -> Camera {
        Camera { fx: 100.0, fy: 100.0, cx: 40.0, cy: 30.0, width: 80, height: 60, depth_scale: 5000.0 }
    }

    /// A floor 0.3 m below the camera, a wall at 3 m, and a 20×20 px object face at 1.8 m standing
    /// in front of both (its lower edge on the floor's image rows).
    fn frame() -> RgbdFrame {
        let mut depth = vec![0f32; 80 * 60];
        for v in 0..60u32 {
            for u in 0..80u32 {
                let y = (v as f32 - 30.0) / 100.0;
                let mut z = if y > 0.0 { (0.3 / y).min(3.0) } else { 3.0 };
                if (30..50).contains(&u) && (25..45).contains(&v) {
                    z = 1.8;
                }
                depth[(v * 80 + u) as usize] = z;
            }
        }
        RgbdFrame { timestamp: 0.0, depth_timestamp: 0.0, rgb: RgbImage::new(80, 60), depth }
    }

    fn configs() -> (LiftConfig, SupportConfig) {
        let c = MappingConfig::default();
        (LiftConfig { shrink: 0.0, min_points: 5, ..c.lift }, SupportConfig { min_segment: 20, ..c.support })
    }

    #[test]
    fn an_object_box_loses_the_wall_and_floor_it_covers() {
        let (lift, support) = configs();
        let grid = find_planes(&frame(), &camera(), 1, (0.1, 10.0), &support);
        // The box reaches 6 px beyond the object on every side: wall above, floor below.
        let inside = box_samples(&grid, [24.0, 19.0, 56.0, 51.0], lift.shrink);
        assert_eq!(inside.len(), 32 * 32);
        let object = segment_object(&grid, &inside, &[], &lift, &support);
        assert!(object.len() >= 380 && object.len() <= 400, "{} samples", object.len());
        assert!(object.iter().all(|&i| (grid.points[i].unwrap()[2] - 1.8).abs() < 1e-4));
    }

    #[test]
    fn a_planar_object_on_a_wall_keeps_the_wall_inside_its_box() {
        let (lift, support) = configs();
        let grid = find_planes(&frame(), &camera(), 1, (0.1, 10.0), &support);
        // A poster on the wall: every sample of its box is wall.
        let inside = box_samples(&grid, [2.0, 2.0, 20.0, 14.0], lift.shrink);
        let object = segment_object(&grid, &inside, &[], &lift, &support);
        assert_eq!(object.len(), inside.len());
        // With the depth-histogram lift it is the same set; with support separation off (no
        // planes) too. What support separation changes is the object box above.
        let mut no_planes = grid.clone();
        no_planes.segment_of.fill(NO_SEGMENT);
        let whole = segment_object(
            &no_planes,
            &box_samples(&grid, [24.0, 19.0, 56.0, 51.0], lift.shrink),
            &[],
            &lift,
            &support,
        );
        assert!(whole.len() >= 380, "depth discontinuities alone still find the face: {}", whole.len());
    }

    #[test]
    fn a_room_plane_leaves_a_box_that_covers_all_of_it() {
        let (lift, support) = configs();
        // The face fills 12 % of this wide box: below planar_keep it would be taken for a poster.
        let support = SupportConfig { planar_keep: 0.05, ..support };
        let grid = find_planes(&frame(), &camera(), 1, (0.1, 10.0), &support);
        // The box spans the image's width below row 19: every plane piece below the wall's is
        // inside it, so none is support by the outside rule.
        let inside = box_samples(&grid, [0.0, 19.0, 80.0, 60.0], lift.shrink);
        let on_face = |i: &usize| (grid.points[*i].unwrap()[2] - 1.8).abs() < 1e-4;
        let level = |flag: &dyn Fn(&Plane) -> bool| grid.planes.iter().map(flag).collect::<Vec<bool>>();
        let floor = level(&|p| p.normal[1].abs() > 0.9);
        assert_eq!(floor.iter().filter(|f| **f).count(), 1, "one floor plane: {:?}", grid.planes);
        let with = segment_object(&grid, &inside, &floor, &lift, &support);
        assert!(with.len() >= 380 && with.iter().all(on_face), "{} samples", with.len());
        // A room plane's segment leaves even when it lies wholly inside the box: flagging the
        // face's own plane as the room's takes the face out, and nothing of the floor comes back.
        let face = level(&|p| (p.d + 1.8).abs() < 1e-3 && p.normal[2].abs() > 0.9);
        assert_eq!(face.iter().filter(|f| **f).count(), 1, "{:?}", grid.planes);
        let both: Vec<bool> = floor.iter().zip(&face).map(|(a, b)| *a || *b).collect();
        let left = segment_object(&grid, &inside, &both, &lift, &support);
        assert!(!left.iter().any(on_face), "the face left with its plane");
    }
}
