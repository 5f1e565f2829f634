//! A tiny ray caster for a textured box room with a few boxes inside: RGB-D frames with exact
//! depth along a known camera path, the ground truth for SLAM tests.

use image::{Rgb, RgbImage};
use matmap_data::Result;
use matmap_data::frame::{Camera, RgbdFrame, RgbdSource};
use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};

use super::texture;

/// An axis-aligned box, seen from inside (the room) or outside (furniture).
#[derive(Clone, Copy)]
pub struct Aabb {
    pub min: Vector3<f64>,
    pub max: Vector3<f64>,
}

pub struct Room {
    pub walls: Aabb,
    pub boxes: Vec<Aabb>,
    pub seed: u64,
    /// Finest texture cell in metres.
    pub cell: f64,
}

impl Room {
    pub fn standard() -> Room {
        Room {
            walls: Aabb { min: Vector3::new(-2.5, -1.5, -2.5), max: Vector3::new(2.5, 1.2, 2.5) },
            boxes: vec![
                Aabb { min: Vector3::new(-0.9, 0.3, 1.0), max: Vector3::new(-0.2, 1.2, 1.6) },
                Aabb { min: Vector3::new(0.4, -0.2, 0.8), max: Vector3::new(1.0, 1.2, 1.3) },
            ],
            seed: 11,
            cell: 0.05,
        }
    }

    /// The standard room with its texture scaled for `width`-pixel images (the finest cell stays
    /// about 2.6 pixels wide at 2.5 m, as at 160×120).
    pub fn for_width(width: u32) -> Room {
        Room { cell: 0.05 * 160.0 / width as f64, ..Room::standard() }
    }

    /// Nearest hit along the ray: distance and the texture intensity there.
    fn cast(&self, o: &Vector3<f64>, d: &Vector3<f64>) -> Option<(f64, f32)> {
        let mut best: Option<(f64, usize, usize, Vector3<f64>)> = None; // t, axis, surface id
        // Room walls from inside: the exit face.
        let mut t_exit = f64::INFINITY;
        let mut axis = 0;
        for a in 0..3 {
            if d[a].abs() < 1e-12 {
                continue;
            }
            let b = if d[a] > 0.0 { self.walls.max[a] } else { self.walls.min[a] };
            let t = (b - o[a]) / d[a];
            if t < t_exit {
                t_exit = t;
                axis = a;
            }
        }
        if t_exit.is_finite() && t_exit > 0.0 {
            best = Some((t_exit, axis, 0, o + d * t_exit));
        }
        for (k, bx) in self.boxes.iter().enumerate() {
            let (mut t0, mut t1, mut ax) = (0.0f64, f64::INFINITY, 0usize);
            let mut hit = true;
            for a in 0..3 {
                if d[a].abs() < 1e-12 {
                    if o[a] < bx.min[a] || o[a] > bx.max[a] {
                        hit = false;
                    }
                    continue;
                }
                let (mut ta, mut tb) = ((bx.min[a] - o[a]) / d[a], (bx.max[a] - o[a]) / d[a]);
                if ta > tb {
                    std::mem::swap(&mut ta, &mut tb);
                }
                if ta > t0 {
                    t0 = ta;
                    ax = a;
                }
                t1 = t1.min(tb);
            }
            if hit && t0 <= t1 && t0 > 0.0 && best.is_none_or(|b| t0 < b.0) {
                best = Some((t0, ax, k + 1, o + d * t0));
            }
        }
        let (t, axis, surf, p) = best?;
        let (u, v) = match axis {
            0 => (p.z, p.y),
            1 => (p.x, p.z),
            _ => (p.x, p.y),
        };
        let seed = self.seed ^ ((surf as u64) << 8) ^ axis as u64;
        Some((t, texture::intensity(seed, u, v, self.cell)))
    }

    /// Renders RGB (2×2 supersampled) and exact depth for a camera-to-world pose.
    pub fn render(&self, cam: &Camera, t_wc: &Isometry3<f64>, timestamp: f64) -> RgbdFrame {
        let (w, h) = (cam.width, cam.height);
        let mut rgb = RgbImage::new(w, h);
        let mut depth = vec![0f32; (w * h) as usize];
        let o = t_wc.translation.vector;
        let ray = |u: f64, v: f64| {
            let dc = Vector3::new((u - cam.cx) / cam.fx, (v - cam.cy) / cam.fy, 1.0);
            (t_wc.rotation * dc, dc)
        };
        for y in 0..h {
            for x in 0..w {
                let mut acc = 0.0;
                for (sx, sy) in [(0.25, 0.25), (0.75, 0.25), (0.25, 0.75), (0.75, 0.75)] {
                    let (dw, _) = ray(x as f64 + sx - 0.5, y as f64 + sy - 0.5);
                    acc += self.cast(&o, &dw).map_or(0.0, |h| h.1);
                }
                let g = (acc / 4.0).round() as u8;
                rgb.put_pixel(x, y, Rgb([g, g, g]));
                let (dw, _) = ray(x as f64, y as f64);
                if let Some((t, _)) = self.cast(&o, &dw) {
                    depth[(y * w + x) as usize] = t as f32; // z of the camera ray is 1
                }
            }
        }
        RgbdFrame { timestamp, depth_timestamp: timestamp, rgb, depth }
    }
}

/// 160×120 camera (TUM's intrinsics scaled by ¼).
pub fn small_camera() -> Camera {
    Camera { fx: 130.0, fy: 130.0, cx: 79.5, cy: 59.5, width: 160, height: 120, depth_scale: 5000.0 }
}

/// Smooth hand-held-like path: frame `i` of a 30 Hz sequence, camera-to-world.
pub fn path_pose(i: usize) -> Isometry3<f64> {
    let t = i as f64 / 30.0;
    let pos = Vector3::new(0.5 * t - 0.25, -0.05 * (3.0 * t).sin(), -1.2 + 0.15 * t);
    let yaw = 0.25 * (1.5 * t).sin();
    let pitch = 0.05 * (2.0 * t).cos();
    let rot = UnitQuaternion::from_euler_angles(pitch, yaw, 0.02 * t);
    Isometry3::from_parts(Translation3::from(pos), rot)
}

/// A rendered sequence served through [`RgbdSource`].
pub struct SyntheticSequence {
    pub camera: Camera,
    pub frames: Vec<RgbdFrame>,
    pub truth: Vec<Isometry3<f64>>,
    next: usize,
}

impl SyntheticSequence {
    pub fn new(camera: Camera, frames: Vec<RgbdFrame>, truth: Vec<Isometry3<f64>>) -> Self {
        SyntheticSequence { camera, frames, truth, next: 0 }
    }
    /// `n` frames of [`path_pose`] at the given frame indices.
    pub fn render(room: &Room, camera: Camera, indices: &[usize]) -> Self {
        let truth: Vec<Isometry3<f64>> = indices.iter().map(|&i| path_pose(i)).collect();
        let frames =
            indices.iter().zip(&truth).map(|(&i, p)| room.render(&camera, p, i as f64 / 30.0)).collect();
        SyntheticSequence::new(camera, frames, truth)
    }
}

impl RgbdSource for SyntheticSequence {
    fn camera(&self) -> Camera {
        self.camera
    }
    fn len_hint(&self) -> Option<usize> {
        Some(self.frames.len())
    }
    fn next_frame(&mut self) -> Option<Result<RgbdFrame>> {
        let f = self.frames.get(self.next).cloned()?;
        self.next += 1;
        Some(Ok(f))
    }
}

/// ATE RMSE after a rigid Horn alignment of estimated to true positions (TUM's definition).
pub fn ate_rmse(est: &[Vector3<f64>], truth: &[Vector3<f64>]) -> f64 {
    let t = matmap_slam::geometry::align_rigid(est, truth).expect("non-degenerate trajectory");
    let se: f64 =
        est.iter().zip(truth).map(|(e, g)| ((t * Point3::from(*e)).coords - g).norm_squared()).sum();
    (se / est.len() as f64).sqrt()
}

impl Room {
    /// Distance from a world point to the nearest surface (walls from inside, boxes from outside).
    pub fn surface_distance(&self, p: &Vector3<f64>) -> f64 {
        let mut d = f64::INFINITY;
        for a in 0..3 {
            d = d.min((p[a] - self.walls.min[a]).abs()).min((self.walls.max[a] - p[a]).abs());
        }
        for b in &self.boxes {
            let q = Vector3::from_fn(|a, _| (b.min[a] - p[a]).max(p[a] - b.max[a]).max(0.0));
            let outside = q.norm();
            let inside = (0..3).map(|a| (p[a] - b.min[a]).min(b.max[a] - p[a])).fold(f64::INFINITY, f64::min);
            d = d.min(if outside > 0.0 { outside } else { inside.max(0.0) });
        }
        d
    }
}
