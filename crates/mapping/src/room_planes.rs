//! The room's own planes (floor, walls), remembered in the map frame across keyframes
//! (docs/mapping.md, "Support separation"). A plane that a keyframe sees mostly outside every
//! detection box is room structure; once known, it is support for every box of later keyframes,
//! also where a box covers all of it that the view shows (the floor between a desk's legs, a
//! desk filling the bottom of the image).

use nalgebra::{Isometry3, Point3, Vector3};

use super::config::{RoomSamples, SupportConfig};
use super::planes::{KeyframePlanes, NO_SEGMENT};

/// A plane `n · p + d = 0` in the map frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RoomPlane {
    pub normal: [f64; 3],
    pub d: f64,
    /// Keyframes that saw it as room structure.
    pub views: u32,
}

/// The room planes found so far.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct RoomPlanes {
    pub planes: Vec<RoomPlane>,
    /// The floor: the lowest plane perpendicular to up seen so far, as (normal, d).
    pub floor: Option<([f64; 3], f64)>,
}

impl RoomPlanes {
    /// Learns the room planes of one keyframe (`boxes`: its detections, pixels; `up`: the map
    /// frame's up, [`super::up::up_from_cameras`]) and says, per plane of `grid`, whether it is
    /// one of the room's.
    pub fn observe(
        &mut self,
        grid: &KeyframePlanes,
        boxes: &[[f32; 4]],
        world_from_camera: &Isometry3<f64>,
        up: Option<Vector3<f64>>,
        cfg: &SupportConfig,
    ) -> Vec<bool> {
        let n = grid.planes.len();
        let (mut total, mut outside) = (vec![0usize; n], vec![0usize; n]);
        let cols = grid.cols as usize;
        for (i, &s) in grid.segment_of.iter().enumerate() {
            if s == NO_SEGMENT {
                continue;
            }
            let p = grid.segments[s as usize].plane;
            total[p] += 1;
            let (u, v) = (((i % cols) as u32 * grid.stride) as f32, ((i / cols) as u32 * grid.stride) as f32);
            if !boxes.iter().any(|b| u >= b[0] && u < b[2] && v >= b[1] && v < b[3]) {
                outside[p] += 1;
            }
        }
        let world: Vec<([f64; 3], f64)> =
            grid.planes.iter().map(|p| to_world(p.normal, p.d, world_from_camera)).collect();
        // The floor is the lowest plane perpendicular to up: seen between a desk's legs or
        // filling the bottom of the image, it is inside boxes more often than not, so the
        // outside rule alone does not find it in a furnished room.
        let cos_max = (cfg.room_angle_deg as f64).to_radians().cos();
        let height = |normal: [f64; 3], d: f64| -> Option<f64> {
            let up = up?;
            let along = Vector3::from(normal).dot(&up);
            (along.abs() >= cos_max).then(|| -d / along)
        };
        // Heights are taken against the current up, which moves a little as poses accrue.
        let mut floor = self.floor.and_then(|(n, d)| height(n, d).map(|h| (n, d, h)));
        for &(normal, d) in &world {
            if let Some(h) = height(normal, d)
                && floor.is_none_or(|(_, _, fh)| h < fh)
            {
                floor = Some((normal, d, h));
            }
        }
        self.floor = floor.map(|(n, d, _)| (n, d));
        for p in 0..n {
            if total[p] > 0 && outside[p] as f32 >= cfg.room_outside * total[p] as f32 {
                let (normal, d) = world[p];
                match self.matching(normal, d, cfg) {
                    Some(k) => self.planes[k].views += 1,
                    None => self.planes.push(RoomPlane { normal, d, views: 1 }),
                }
            }
        }
        let floor_height = floor.map(|(_, _, h)| h);
        world
            .iter()
            .map(|&(normal, d)| {
                self.matching(normal, d, cfg).is_some()
                    || floor_height
                        .zip(height(normal, d))
                        .is_some_and(|(fh, h)| h - fh <= cfg.floor_band as f64)
            })
            .collect()
    }

    /// The learnt surfaces `cfg.room_samples` names, as map-frame planes `(n, d)`.
    pub fn sample_surfaces(&self, cfg: &SupportConfig) -> Vec<([f64; 3], f64)> {
        let mut planes: Vec<([f64; 3], f64)> = Vec::new();
        if cfg.room_samples != RoomSamples::None {
            planes.extend(self.floor);
        }
        if cfg.room_samples == RoomSamples::Room {
            planes.extend(self.planes.iter().map(|p| (p.normal, p.d)));
        }
        planes
    }

    /// Per sample of `grid`, whether it lies on one of [`RoomPlanes::sample_surfaces`] (see
    /// [`on_surfaces`]). Empty when none is known or asked.
    pub fn on_room(
        &self,
        grid: &KeyframePlanes,
        world_from_camera: &Isometry3<f64>,
        cfg: &SupportConfig,
    ) -> Vec<bool> {
        let surfaces = self.sample_surfaces(cfg);
        if surfaces.is_empty() {
            return Vec::new();
        }
        let test = on_surfaces(&surfaces, world_from_camera, cfg);
        grid.points.iter().map(|p| p.is_some_and(|p| test(&p))).collect()
    }

    fn matching(&self, normal: [f64; 3], d: f64, cfg: &SupportConfig) -> Option<usize> {
        self.planes.iter().position(|r| same_plane((r.normal, r.d), (normal, d), cfg))
    }

    /// Whether the surfaces [`RoomPlanes::sample_surfaces`] names now hold one that `before`
    /// (an earlier call's result) did not: the floor found, a wall learnt, or one moved past
    /// `room_distance`. Keyframes taken before may have labelled it as an object.
    pub fn sample_surfaces_moved(&self, before: &[([f64; 3], f64)], cfg: &SupportConfig) -> bool {
        self.sample_surfaces(cfg).iter().any(|&now| !before.iter().any(|&b| same_plane(b, now, cfg)))
    }
}

/// Whether two map-frame planes `(n, d)` are one: normals within `room_angle_deg` (either sign)
/// and offsets within `room_distance`.
fn same_plane(a: ([f64; 3], f64), b: ([f64; 3], f64), cfg: &SupportConfig) -> bool {
    let cos_max = (cfg.room_angle_deg as f64).to_radians().cos();
    let dot: f64 = (0..3).map(|k| a.0[k] * b.0[k]).sum();
    let (dot, d) = if dot < 0.0 { (-dot, -b.1) } else { (dot, b.1) };
    dot >= cos_max && (a.1 - d).abs() <= cfg.room_distance as f64
}

/// Whether a camera-frame point lies on one of the map-frame planes `surfaces`: within the RANSAC
/// inlier distance `distance + distance_z2 · z²` of it, the tolerance the keyframe's own planes use.
pub fn on_surfaces(
    surfaces: &[([f64; 3], f64)],
    world_from_camera: &Isometry3<f64>,
    cfg: &SupportConfig,
) -> impl Fn(&[f32; 3]) -> bool + use<> {
    // n_w · (R p_c + t) + d_w = (Rᵀ n_w) · p_c + (n_w · t + d_w).
    let (r, t) = (world_from_camera.rotation, world_from_camera.translation.vector);
    let in_camera: Vec<([f32; 3], f32)> = surfaces
        .iter()
        .map(|&(n, d)| {
            let nw = Vector3::from(n);
            let nc = r.inverse() * nw;
            ([nc.x as f32, nc.y as f32, nc.z as f32], (nw.dot(&t) + d) as f32)
        })
        .collect();
    let cfg = cfg.clone();
    move |p: &[f32; 3]| {
        let tolerance = cfg.inlier_distance(p[2]);
        in_camera.iter().any(|(n, d)| (n[0] * p[0] + n[1] * p[1] + n[2] * p[2] + d).abs() <= tolerance)
    }
}

/// A camera-frame plane in the map frame.
fn to_world(normal: [f32; 3], d: f32, world_from_camera: &Isometry3<f64>) -> ([f64; 3], f64) {
    let nc = Vector3::new(normal[0] as f64, normal[1] as f64, normal[2] as f64);
    let n = world_from_camera.rotation * nc;
    // The plane's point nearest the camera, moved: n_w · p_w + d_w = 0.
    let pw = world_from_camera * Point3::from(-(d as f64) * nc);
    ([n.x, n.y, n.z], -n.dot(&pw.coords))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::MappingConfig;
    use crate::planes::{Plane, Segment};
    use nalgebra::{Matrix3, Translation3, UnitQuaternion};

    /// A 10 × 10 grid (stride 10 px) of a level camera 1.5 m above the floor looking along +y:
    /// rows 0-3 a wall 3 m ahead, rows 4-6 a desk top at 0.75 m, rows 7-9 the floor; `extra` adds
    /// a last plane (normal, d) on row 9's right half.
    fn grid(extra: Option<([f32; 3], f32)>) -> KeyframePlanes {
        let mut planes = vec![
            Plane { normal: [0.0, 0.0, 1.0], d: -3.0 },
            Plane { normal: [0.0, 1.0, 0.0], d: -0.75 },
            Plane { normal: [0.0, 1.0, 0.0], d: -1.5 },
        ];
        let mut segment_of: Vec<u32> = (0..100).map(|i| [0, 0, 0, 0, 1, 1, 1, 2, 2, 2][i / 10]).collect();
        if let Some((normal, d)) = extra {
            planes.push(Plane { normal, d });
            (95..100).for_each(|i| segment_of[i] = 3);
        }
        let segments = (0..planes.len()).map(|p| Segment { plane: p, samples: 0 }).collect();
        KeyframePlanes {
            stride: 10,
            cols: 10,
            rows: 10,
            points: vec![None; 100],
            segment_of,
            planes,
            segments,
        }
    }

    fn pose() -> Isometry3<f64> {
        // Camera x → world x, camera y (down) → −z, camera z (ahead) → +y.
        let r = Matrix3::new(1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, -1.0, 0.0);
        Isometry3::from_parts(Translation3::new(0.0, 0.0, 1.5), UnitQuaternion::from_matrix(&r))
    }

    #[test]
    fn the_wall_outside_the_boxes_and_the_lowest_level_plane_are_the_rooms() {
        let cfg = MappingConfig::default().support;
        let up = Some(Vector3::z());
        // One box over the desk and the floor in front of it: the floor is never outside a box.
        let boxes = [[0.0, 40.0, 100.0, 100.0]];
        let mut room = RoomPlanes::default();
        let flags = room.observe(&grid(None), &boxes, &pose(), up, &cfg);
        assert_eq!(flags, vec![true, false, true], "wall (outside), desk, floor (lowest level)");
        assert_eq!(room.planes.len(), 1);
        let (n, d) = to_world([0.0, 0.0, 1.0], -3.0, &pose());
        assert!((n[1] - 1.0).abs() < 1e-9 && (d + 3.0).abs() < 1e-9, "the wall is y = 3: {n:?} {d}");
        let (n, d) = room.floor.unwrap();
        assert!((n[2].abs() - 1.0).abs() < 1e-9 && d.abs() < 1e-9, "the floor is z = 0: {n:?} {d}");
        // Next keyframe: a mat 2 cm above the floor is floor too (within floor_band); the desk
        // top is not, and without up there is no floor rule at all.
        let flags = room.observe(&grid(Some(([0.0, 1.0, 0.0], -1.48))), &boxes, &pose(), up, &cfg);
        assert_eq!(flags, vec![true, false, true, true]);
        let mut no_up = RoomPlanes::default();
        assert_eq!(no_up.observe(&grid(None), &boxes, &pose(), None, &cfg), vec![true, false, false]);
    }

    #[test]
    fn samples_on_the_learnt_floor_or_walls_are_found_point_by_point() {
        let base = MappingConfig::default().support;
        let mut room = RoomPlanes::default();
        room.observe(&grid(None), &[[0.0, 40.0, 100.0, 100.0]], &pose(), Some(Vector3::z()), &base);
        // Camera 1.5 m above the floor, looking along +y (camera y is down): a point 1.49 m below
        // it is on the floor, one 1.3 m below is not; one 3 m ahead is on the wall.
        let (floor, high, wall) = ([0.0f32, 1.49, 2.0], [0.0f32, 1.3, 2.0], [0.5f32, -0.5, 3.0]);
        let at = |samples: RoomSamples| {
            let cfg = SupportConfig { room_samples: samples, ..base.clone() };
            let test = on_surfaces(&room.sample_surfaces(&cfg), &pose(), &cfg);
            [test(&floor), test(&high), test(&wall)]
        };
        assert_eq!(at(RoomSamples::None), [false, false, false]);
        assert_eq!(at(RoomSamples::Floor), [true, false, false]);
        assert_eq!(at(RoomSamples::Room), [true, false, true]);
        let mut g = grid(None);
        g.points = vec![Some(floor), Some(high), None, Some(wall)];
        let cfg = SupportConfig { room_samples: RoomSamples::Floor, ..base };
        assert_eq!(room.on_room(&g, &pose(), &cfg), vec![true, false, false, false]);
        assert!(RoomPlanes::default().on_room(&g, &pose(), &cfg).is_empty(), "nothing known yet");
    }
}
