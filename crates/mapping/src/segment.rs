//! The object inside a 2D box, separated from the surfaces it touches (docs/mapping.md, "Support
//! separation"): a box also covers the floor under a chair, the wall behind a monitor and the desk
//! top under a mug.
//!
//! 1. **Support.** A plane segment of the keyframe ([`super::planes`]) that continues outside the
//!    box (at least `[support] outside_min` of its samples lie outside it) is a support surface,
//!    and its samples leave the box. When that leaves less than `planar_keep` of the box, the
//!    object is itself a thin planar one on that surface (a poster or a window on a wall, a door in
//!    it), which the box bounds exactly: the box keeps the in-box samples of the support segment
//!    that fills most of it; so it does when what is left holds no depth-connected piece of that
//!    share (only scraps: other objects' edges, stray samples), as for a towel lying on a desk,
//!    inside the desk's inlier band. A box of a planar class (`[support] planar_classes`: a door,
//!    a poster) is taken that way whatever else its box holds: such an object lies in the wall it hangs on,
//!    so no plane or depth edge parts it from the wall, and a chair in front of a door must not
//!    make the door the chair. Its piece is every sample of the box on the plane of that segment
//!    ([`coplanar`]), whichever segment the plane finder gave it.
//!    Samples on the room's own floor and walls (`on_room`, [`super::room_planes`]) are support
//!    one by one, also where this keyframe's planes missed the surface (the floor between a
//!    desk's legs, in pieces too small to be a plane here).
//! 2. **Foreground.** What is left splits into 4-connected grid components wherever neighbouring
//!    depths jump by more than `[lift] depth_jump + depth_jump_rel · z`. The object is the component
//!    with the most samples, those in the box's central half counted twice (an object fills the
//!    middle of its box); components at least `join_fraction` of its size whose mean depth lies
//!    within its depth range join it (an object split in two by something in front of it).
//!
//! **Transparent objects** (`[lift] transparent_materials`: glass) take another step 2: the
//! sensor sees through them, so their box holds mostly the depth of what is behind, or none, and
//! their own returns are scattered single samples. The object is the nearest surface off support
//! in the box, connected or not ([`nearest_returns`]); the cloud keeps its pixels through the
//! flying-pixel filter, which would drop every one of those isolated returns.

use super::config::{LiftConfig, SupportConfig};
use super::planes::{KeyframePlanes, NO_SEGMENT, Plane};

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

/// What a keyframe knows of the room around one box.
#[derive(Debug, Clone, Copy, Default)]
pub struct BoxContext<'a> {
    /// `room[p]`: plane p of the grid is one of the room's ([`super::room_planes`]), support for
    /// every box.
    pub room: &'a [bool],
    /// `on_room[i]`: grid sample i lies on the room's floor or a wall (empty: none known).
    pub on_room: &'a [bool],
    /// The detection's class is a planar one (`[support] planar_classes`).
    pub planar: bool,
    /// The keyframe's colour image, for telling a planar object from the surface around it.
    pub rgb: Option<&'a image::RgbImage>,
    /// The detection's material is one the sensor sees through (`[lift] transparent_materials`).
    pub transparent: bool,
}

/// The samples of `inside` (box samples) that are the object, by support removal and depth
/// discontinuities; empty when nothing is left.
pub fn segment_object(
    grid: &KeyframePlanes,
    inside: &[usize],
    ctx: BoxContext<'_>,
    cfg: &LiftConfig,
    support: &SupportConfig,
) -> Vec<usize> {
    let room = ctx.room;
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
            !ctx.on_room.get(i).copied().unwrap_or(false) && (s == NO_SEGMENT || !is_support(s))
        })
        .collect();
    if ctx.transparent && !ctx.planar {
        return nearest_returns(grid, &off_support, inside, cfg);
    }
    // A thin object lying in its support (a towel on a desk) is inside the support's inlier band:
    // support removal leaves little of its box, or only scraps (other objects' edges, stray
    // samples) whose largest depth-connected piece is no object.
    let small = |n: usize| (n as f32) < support.planar_keep * inside.len() as f32;
    let object = if ctx.planar {
        None
    } else {
        let fg = foreground(grid, &off_support, inside, cfg);
        if !small(fg.len()) {
            return fg;
        }
        Some(fg)
    };
    let candidates = {
        // A thin planar object on its support: the support segment filling most of the box (for a
        // planar class, the segment filling most of it, support or not).
        let Some((&seg, _)) = in_box
            .iter()
            .filter(|(s, _)| ctx.planar || is_support(**s))
            .max_by_key(|(s, n)| (**n, std::cmp::Reverse(**s)))
        else {
            return object.unwrap_or(off_support);
        };
        let mut piece: Vec<usize> = inside.iter().copied().filter(|&i| grid.segment_of[i] == seg).collect();
        if ctx.planar {
            piece = coplanar(grid, &piece, inside, support);
        }
        match ctx.rgb {
            Some(rgb) if ctx.planar => colour_split(grid, &piece, inside, rgb, support.planar_colour),
            _ => piece,
        }
    };
    foreground(grid, &candidates, inside, cfg)
}

/// The samples of `inside` on the plane of `piece` (its least-squares plane, within the plane
/// finder's inlier distance `distance + distance_z2 · z²`): a door or poster a few centimetres
/// in front of its wall, seen from metres away, lies in the inlier band of a plane through both,
/// which RANSAC's refit tilts, so bands of it fall to another plane or none. The planar object is
/// all of the box on its own plane, whichever segment the plane finder gave each sample.
fn coplanar(grid: &KeyframePlanes, piece: &[usize], inside: &[usize], support: &SupportConfig) -> Vec<usize> {
    let points: Vec<[f32; 3]> = piece.iter().filter_map(|&i| grid.points[i]).collect();
    let Some(plane) = Plane::fit(&points) else {
        return piece.to_vec();
    };
    inside
        .iter()
        .copied()
        .filter(|&i| grid.points[i].is_some_and(|p| plane.distance(&p) <= support.inlier_distance(p[2])))
        .collect()
}

/// Whether a grid sample lies in the central half (in each direction) of the samples `inside`:
/// where an object is most likely to be in its box.
pub(crate) fn central_half(grid: &KeyframePlanes, inside: &[usize]) -> impl Fn(usize) -> bool {
    let cols = grid.cols as usize;
    let [cmin, cmax, rmin, rmax] = grid_bounds(grid, inside);
    let (qc, qr) = ((cmax.saturating_sub(cmin)) / 4, (rmax.saturating_sub(rmin)) / 4);
    move |i: usize| {
        let (c, r) = (i % cols, i / cols);
        (cmin + qc..=cmax.saturating_sub(qc)).contains(&c)
            && (rmin + qr..=rmax.saturating_sub(qr)).contains(&r)
    }
}

/// A planar object's samples among `piece` (the plane piece filling its box `inside`): no depth
/// edge parts a mat from the floor it lies on, but its colour does. The box's central half is
/// mostly the object and its outer eighth on each side mostly the surface around it (a box bounds
/// its object, and a mat or door seen at an angle leaves floor or wall in its box's corners); when
/// their mean colours differ by at least `min_contrast` (RGB 0–255, Euclidean), a sample stays when
/// it is nearer the centre's colour. Otherwise the object fills the box and all of `piece` stays.
fn colour_split(
    grid: &KeyframePlanes,
    piece: &[usize],
    inside: &[usize],
    rgb: &image::RgbImage,
    min_contrast: f32,
) -> Vec<usize> {
    let cols = grid.cols as usize;
    let colour = |i: usize| {
        let (u, v) = ((i % cols) as u32 * grid.stride, (i / cols) as u32 * grid.stride);
        rgb.get_pixel(u.min(rgb.width() - 1), v.min(rgb.height() - 1)).0.map(|c| c as f32)
    };
    let [cmin, cmax, rmin, rmax] = grid_bounds(grid, inside);
    let (ec, er) = ((cmax - cmin) / 8, (rmax - rmin) / 8);
    let in_ring = |i: usize| {
        let (c, r) = (i % cols, i / cols);
        c < cmin + ec || c > cmax - ec || r < rmin + er || r > rmax - er
    };
    let central = central_half(grid, inside);
    let (mut centre, mut ring) = (([0f32; 3], 0f32), ([0f32; 3], 0f32));
    for &i in piece {
        let target = if central(i) {
            &mut centre
        } else if in_ring(i) {
            &mut ring
        } else {
            continue;
        };
        let c = colour(i);
        (0..3).for_each(|k| target.0[k] += c[k]);
        target.1 += 1.0;
    }
    if centre.1 == 0.0 || ring.1 == 0.0 {
        return piece.to_vec();
    }
    let (a, b) = (centre.0.map(|x| x / centre.1), ring.0.map(|x| x / ring.1));
    let dist = |x: [f32; 3], y: [f32; 3]| (0..3).map(|k| (x[k] - y[k]).powi(2)).sum::<f32>().sqrt();
    if dist(a, b) < min_contrast {
        return piece.to_vec();
    }
    piece.iter().copied().filter(|&i| dist(colour(i), a) <= dist(colour(i), b)).collect()
}

/// The grid columns and rows `[c_min, c_max, r_min, r_max]` that the samples `inside` span.
fn grid_bounds(grid: &KeyframePlanes, inside: &[usize]) -> [usize; 4] {
    let cols = grid.cols as usize;
    let (mut cmin, mut cmax, mut rmin, mut rmax) = (usize::MAX, 0, usize::MAX, 0);
    for &i in inside {
        let (c, r) = (i % cols, i / cols);
        (cmin, cmax, rmin, rmax) = (cmin.min(c), cmax.max(c), rmin.min(r), rmax.max(r));
    }
    [cmin, cmax, rmin, rmax]
}

/// Step 2 for a transparent object: the sensor sees through it, so most of its box holds the depth
/// of what is behind it, or none, and its own returns are few and scattered, no depth-connected
/// piece. The object is the nearest surface among `candidates` (the box off support): the samples
/// from one depth jump before the third-nearest depth (so that one stray sample does not decide)
/// to the box's width behind it (an object about as deep as it is wide).
fn nearest_returns(
    grid: &KeyframePlanes,
    candidates: &[usize],
    inside: &[usize],
    cfg: &LiftConfig,
) -> Vec<usize> {
    let z = |i: usize| grid.points[i].expect("box samples have depth")[2];
    let mut depths: Vec<f32> = candidates.iter().map(|&i| z(i)).collect();
    if depths.is_empty() {
        return Vec::new();
    }
    depths.sort_by(f32::total_cmp);
    let near = depths[2.min(depths.len() - 1)];
    // The box's angular width from its samples' camera-frame directions, in metres at `near`.
    let (lo, hi) = inside
        .iter()
        .filter_map(|&i| grid.points[i])
        .fold((f32::INFINITY, f32::NEG_INFINITY), |(lo, hi), p| (lo.min(p[0] / p[2]), hi.max(p[0] / p[2])));
    let jump = cfg.depth_jump + cfg.depth_jump_rel * near;
    let depth = ((hi - lo) * near).max(jump);
    candidates.iter().copied().filter(|&i| (near - jump..=near + depth).contains(&z(i))).collect()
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

    /// The face of [`frame`] made of glass: of its pixels every 7th returns the glass at 1.8 m, one
    /// in three has no depth, the rest see the wall behind it at 3 m.
    fn glass_frame() -> RgbdFrame {
        let mut f = frame();
        for v in 25..45u32 {
            for u in 30..50u32 {
                let k = (v * 80 + u) as usize;
                f.depth[k] = if k.is_multiple_of(7) {
                    1.8
                } else if k.is_multiple_of(3) {
                    0.0
                } else {
                    3.0
                };
            }
        }
        f
    }

    #[test]
    fn a_transparent_object_is_its_scattered_real_returns_not_what_it_shows_behind() {
        let (lift, support) = configs();
        let grid = find_planes(&glass_frame(), &camera(), 1, (0.1, 10.0), &support);
        let inside = box_samples(&grid, [24.0, 19.0, 56.0, 51.0], lift.shrink);
        let returns = (25..45u32)
            .flat_map(|v| (30..50u32).map(move |u| (v * 80 + u) as usize))
            .filter(|k| k.is_multiple_of(7))
            .count();
        let glass = BoxContext { transparent: true, ..Default::default() };
        let object = segment_object(&grid, &inside, glass, &lift, &support);
        assert_eq!(object.len(), returns, "every real return and nothing else");
        assert!(object.iter().all(|&i| (grid.points[i].unwrap()[2] - 1.8).abs() < 1e-4));
        // Lifted as an opaque object, the box's object is one isolated return or a piece of what
        // it shows behind it, never the glass.
        let opaque = segment_object(&grid, &inside, BoxContext::default(), &lift, &support);
        let on_glass = opaque.iter().filter(|&&i| (grid.points[i].unwrap()[2] - 1.8).abs() < 1e-4).count();
        assert!(on_glass <= 1, "{on_glass} of {returns} returns");
    }

    #[test]
    fn a_box_left_with_scraps_off_its_support_is_a_thin_object_in_it() {
        let (lift, support) = configs();
        // A towel on the wall (at the wall's depth, so inside its inlier band), and in its box every
        // third sample a stray return at one of nine depths in front of it: a third of the box off
        // support, in isolated samples.
        let mut f = frame();
        for v in 2..14u32 {
            for u in 2..20u32 {
                if (u + v) % 3 == 0 {
                    f.depth[(v * 80 + u) as usize] = 2.0 + ((u * 7 + v * 13) % 9) as f32 * 0.1;
                }
            }
        }
        let grid = find_planes(&f, &camera(), 1, (0.1, 10.0), &support);
        let inside = box_samples(&grid, [2.0, 2.0, 20.0, 14.0], lift.shrink);
        let object = segment_object(&grid, &inside, BoxContext::default(), &lift, &support);
        let on_wall = |i: &usize| (grid.points[*i].unwrap()[2] - 3.0).abs() < 1e-3;
        assert!(object.iter().all(on_wall), "the towel is the wall piece, not the scraps");
        assert!(object.len() * 2 >= inside.len(), "{} of {}", object.len(), inside.len());
    }

    #[test]
    fn an_object_box_loses_the_wall_and_floor_it_covers() {
        let (lift, support) = configs();
        let grid = find_planes(&frame(), &camera(), 1, (0.1, 10.0), &support);
        // The box reaches 6 px beyond the object on every side: wall above, floor below.
        let inside = box_samples(&grid, [24.0, 19.0, 56.0, 51.0], lift.shrink);
        assert_eq!(inside.len(), 32 * 32);
        let object = segment_object(&grid, &inside, BoxContext::default(), &lift, &support);
        assert!(object.len() >= 380 && object.len() <= 400, "{} samples", object.len());
        assert!(object.iter().all(|&i| (grid.points[i].unwrap()[2] - 1.8).abs() < 1e-4));
    }

    #[test]
    fn a_planar_object_on_a_wall_keeps_the_wall_inside_its_box() {
        let (lift, support) = configs();
        let grid = find_planes(&frame(), &camera(), 1, (0.1, 10.0), &support);
        // A poster on the wall: every sample of its box is wall.
        let inside = box_samples(&grid, [2.0, 2.0, 20.0, 14.0], lift.shrink);
        let object = segment_object(&grid, &inside, BoxContext::default(), &lift, &support);
        assert_eq!(object.len(), inside.len());
        // With the depth-histogram lift it is the same set; with support separation off (no
        // planes) too. What support separation changes is the object box above.
        let mut no_planes = grid.clone();
        no_planes.segment_of.fill(NO_SEGMENT);
        let whole = segment_object(
            &no_planes,
            &box_samples(&grid, [24.0, 19.0, 56.0, 51.0], lift.shrink),
            BoxContext::default(),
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
        let with = segment_object(
            &grid,
            &inside,
            BoxContext { room: &floor, ..Default::default() },
            &lift,
            &support,
        );
        assert!(with.len() >= 380 && with.iter().all(on_face), "{} samples", with.len());
        // A room plane's segment leaves even when it lies wholly inside the box: flagging the
        // face's own plane as the room's takes the face out, and nothing of the floor comes back.
        let face = level(&|p| (p.d + 1.8).abs() < 1e-3 && p.normal[2].abs() > 0.9);
        assert_eq!(face.iter().filter(|f| **f).count(), 1, "{:?}", grid.planes);
        let both: Vec<bool> = floor.iter().zip(&face).map(|(a, b)| *a || *b).collect();
        let left =
            segment_object(&grid, &inside, BoxContext { room: &both, ..Default::default() }, &lift, &support);
        assert!(!left.iter().any(on_face), "the face left with its plane");
    }

    /// The wall at 3 m (rows above the horizon) holding a red poster (u 6..20, v 4..14) on grey,
    /// and, in front of the poster, a near object (u 9..17, v 6..16) at 1 m.
    fn poster_frame() -> RgbdFrame {
        let mut f = frame();
        for v in 0..60u32 {
            for u in 0..80u32 {
                let i = (v * 80 + u) as usize;
                if v < 25 {
                    f.depth[i] = 3.0;
                }
                let poster = (6..20).contains(&u) && (4..14).contains(&v);
                f.rgb.put_pixel(u, v, image::Rgb(if poster { [200, 30, 30] } else { [120, 120, 120] }));
                if (9..17).contains(&u) && (6..16).contains(&v) {
                    f.depth[i] = 1.0;
                }
            }
        }
        f
    }

    #[test]
    fn a_planar_class_is_all_of_its_plane_in_the_box_whichever_segment_holds_it() {
        let (lift, support) = configs();
        // A door 4 cm in front of the wall at 3 m, a chair leg at 1.5 m in front of the door.
        let mut f = frame();
        for v in 0..25u32 {
            for u in 0..80u32 {
                let i = (v * 80 + u) as usize;
                f.depth[i] = if (55..58).contains(&u) && v >= 15 {
                    1.5
                } else if (50..70).contains(&u) && (2..22).contains(&v) {
                    2.96
                } else {
                    3.0
                };
            }
        }
        let mut grid = find_planes(&f, &camera(), 1, (0.1, 10.0), &support);
        let door = |i: usize| {
            let (u, v) = (i % 80, i / 80);
            (50..70).contains(&u) && (2..22).contains(&v) && !((55..58).contains(&u) && v >= 15)
        };
        // The plane finder gives the door's lower half to no plane, as RANSAC's tilted refit does
        // to bands of a door seen from metres away.
        for i in 0..grid.points.len() {
            if door(i) && i / 80 >= 12 {
                grid.segment_of[i] = NO_SEGMENT;
            }
        }
        let inside = box_samples(&grid, [50.0, 2.0, 70.0, 22.0], lift.shrink);
        let planar = BoxContext { planar: true, ..Default::default() };
        let object = segment_object(&grid, &inside, planar, &lift, &support);
        let expected = inside.iter().filter(|&&i| door(i)).count();
        assert_eq!(object.len(), expected, "the door's samples, both halves");
        assert!(object.iter().all(|&i| door(i)), "the chair leg is not the door");
    }

    #[test]
    fn a_planar_class_keeps_its_plane_piece_split_from_the_wall_by_colour() {
        let (lift, support) = configs();
        let f = poster_frame();
        let grid = find_planes(&f, &camera(), 1, (0.1, 10.0), &support);
        // The poster's box with two pixels of wall around it; the near object fills 8 × 8 of it.
        let inside = box_samples(&grid, [4.0, 2.0, 22.0, 16.0], lift.shrink);
        let pixel = |i: usize| ((i % grid.cols as usize) as u32, (i / grid.cols as usize) as u32);
        let is_poster = |i: &usize| {
            let (u, v) = pixel(*i);
            (6..20).contains(&u) && (4..14).contains(&v)
        };
        let near = |i: &usize| (grid.points[*i].unwrap()[2] - 1.0).abs() < 1e-4;
        // As any object, the box is what stands in front of the wall.
        let object = segment_object(&grid, &inside, BoxContext::default(), &lift, &support);
        assert!(!object.is_empty() && object.iter().all(near), "{} samples", object.len());
        // As a planar class it is the wall piece, and by colour only its poster part.
        let planar = BoxContext { planar: true, rgb: Some(&f.rgb), ..Default::default() };
        let poster = segment_object(&grid, &inside, planar, &lift, &support);
        let expected = inside.iter().filter(|i| is_poster(i) && !near(i)).count();
        assert_eq!(poster.len(), expected, "the poster's wall samples");
        assert!(poster.iter().all(|i| is_poster(i) && !near(i)));
        // Without the colour image, the whole wall piece of the box.
        let whole = segment_object(
            &grid,
            &inside,
            BoxContext { planar: true, ..Default::default() },
            &lift,
            &support,
        );
        assert!(whole.len() > expected && whole.iter().all(|i| !near(i)), "{} samples", whole.len());
        // Samples known to lie on the room's surfaces are support one by one.
        let on_room: Vec<bool> =
            (0..grid.points.len()).map(|i| grid.points[i].is_some_and(|p| p[2] > 2.0)).collect();
        let ctx = BoxContext { on_room: &on_room, ..Default::default() };
        let left = segment_object(&grid, &inside, ctx, &lift, &support);
        assert!(!left.is_empty() && left.iter().all(near));
    }
}
