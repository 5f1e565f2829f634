//! Geometry primitives of the synthetic world and their ray intersections: boxes turned about the
//! vertical axis, vertical cylinders and spheres, plus axis-aligned bounds for culling.
//!
//! The world frame has z up; distances are metres. Every primitive also gives its exact signed
//! distance, which the geometry checks use to prove that back-projected depth lands on surfaces.

use nalgebra::Vector3;

pub type V3 = Vector3<f64>;

/// A ray `o + t d` with unit direction `d`.
#[derive(Debug, Clone, Copy)]
pub struct Ray {
    pub o: V3,
    pub d: V3,
}

/// A surface hit: distance along the ray, outward unit normal and surface coordinates in metres
/// (for texturing and relief).
#[derive(Debug, Clone, Copy)]
pub struct Hit {
    pub t: f64,
    pub n: V3,
    pub uv: [f64; 2],
}

/// An axis-aligned box.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Aabb {
    pub min: V3,
    pub max: V3,
}

impl Aabb {
    pub fn empty() -> Aabb {
        Aabb { min: V3::repeat(f64::INFINITY), max: V3::repeat(f64::NEG_INFINITY) }
    }
    pub fn union(&self, o: &Aabb) -> Aabb {
        Aabb { min: self.min.inf(&o.min), max: self.max.sup(&o.max) }
    }
    pub fn grow(&self, m: f64) -> Aabb {
        Aabb { min: self.min.add_scalar(-m), max: self.max.add_scalar(m) }
    }
    pub fn centre(&self) -> V3 {
        (self.min + self.max) / 2.0
    }
    pub fn contains(&self, p: &V3) -> bool {
        (0..3).all(|k| p[k] >= self.min[k] && p[k] <= self.max[k])
    }
    /// True when the footprints (x, y) of two boxes overlap.
    pub fn overlaps_xy(&self, o: &Aabb) -> bool {
        self.min.x < o.max.x && o.min.x < self.max.x && self.min.y < o.max.y && o.min.y < self.max.y
    }
    /// Slab test: the entry and exit distances of the ray, if it meets the box before `tmax`.
    pub fn slab(&self, ray: &Ray, inv_d: &V3, tmax: f64) -> Option<(f64, f64)> {
        let mut t0 = 0.0f64;
        let mut t1 = tmax;
        for k in 0..3 {
            let a = (self.min[k] - ray.o[k]) * inv_d[k];
            let b = (self.max[k] - ray.o[k]) * inv_d[k];
            let (lo, hi) = if a < b { (a, b) } else { (b, a) };
            // NaN (0 · ∞ for a ray in the slab plane) keeps the current bound.
            if lo > t0 {
                t0 = lo;
            }
            if hi < t1 {
                t1 = hi;
            }
            if t0 > t1 {
                return None;
            }
        }
        Some((t0, t1))
    }
}

/// One primitive.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Shape {
    /// A box of half extents `half` centred at `c`, turned by `yaw` about +z.
    Box {
        c: V3,
        half: V3,
        yaw: f64,
    },
    /// A vertical cylinder with base centre `base`, radius `r` and height `h`.
    Cylinder {
        base: V3,
        r: f64,
        h: f64,
    },
    Sphere {
        c: V3,
        r: f64,
    },
}

fn rot_z(v: &V3, cos: f64, sin: f64) -> V3 {
    V3::new(cos * v.x - sin * v.y, sin * v.x + cos * v.y, v.z)
}

impl Shape {
    pub fn aabb(&self) -> Aabb {
        match *self {
            Shape::Box { c, half, yaw } => {
                let (s, co) = yaw.sin_cos();
                let ex = (co * half.x).abs() + (s * half.y).abs();
                let ey = (s * half.x).abs() + (co * half.y).abs();
                let e = V3::new(ex, ey, half.z);
                Aabb { min: c - e, max: c + e }
            }
            Shape::Cylinder { base, r, h } => {
                Aabb { min: base - V3::new(r, r, 0.0), max: base + V3::new(r, r, h) }
            }
            Shape::Sphere { c, r } => Aabb { min: c.add_scalar(-r), max: c.add_scalar(r) },
        }
    }

    /// Nearest intersection with `t` in (ε, tmax).
    pub fn intersect(&self, ray: &Ray, tmax: f64) -> Option<Hit> {
        const EPS: f64 = 1e-9;
        match *self {
            Shape::Box { c, half, yaw } => {
                let (s, co) = yaw.sin_cos();
                // Into the box frame: rotate by −yaw.
                let o = rot_z(&(ray.o - c), co, -s);
                let d = rot_z(&ray.d, co, -s);
                let mut t0 = f64::NEG_INFINITY;
                let mut t1 = f64::INFINITY;
                let mut axis0 = 0usize;
                let mut axis1 = 0usize;
                for k in 0..3 {
                    if d[k].abs() < 1e-300 {
                        if o[k].abs() > half[k] {
                            return None;
                        }
                        continue;
                    }
                    let a = (-half[k] - o[k]) / d[k];
                    let b = (half[k] - o[k]) / d[k];
                    let (lo, hi) = if a < b { (a, b) } else { (b, a) };
                    if lo > t0 {
                        t0 = lo;
                        axis0 = k;
                    }
                    if hi < t1 {
                        t1 = hi;
                        axis1 = k;
                    }
                }
                if t0 > t1 {
                    return None;
                }
                let (t, axis) = if t0 > EPS {
                    (t0, axis0)
                } else if t1 > EPS {
                    (t1, axis1)
                } else {
                    return None;
                };
                if t >= tmax {
                    return None;
                }
                let p = o + d * t;
                let mut nl = V3::zeros();
                nl[axis] = p[axis].signum();
                let uv = match axis {
                    0 => [p.y, p.z],
                    1 => [p.x, p.z],
                    _ => [p.x, p.y],
                };
                Some(Hit { t, n: rot_z(&nl, co, s), uv })
            }
            Shape::Cylinder { base, r, h } => {
                let o = ray.o - base;
                let d = ray.d;
                let mut best: Option<Hit> = None;
                let mut consider = |hit: Hit| {
                    if hit.t > EPS && hit.t < tmax && best.is_none_or(|b| hit.t < b.t) {
                        best = Some(hit);
                    }
                };
                let a = d.x * d.x + d.y * d.y;
                if a > 1e-18 {
                    let b = o.x * d.x + o.y * d.y;
                    let cq = o.x * o.x + o.y * o.y - r * r;
                    let disc = b * b - a * cq;
                    if disc >= 0.0 {
                        let sq = disc.sqrt();
                        for t in [(-b - sq) / a, (-b + sq) / a] {
                            let p = o + d * t;
                            if p.z >= 0.0 && p.z <= h {
                                let n = V3::new(p.x, p.y, 0.0) / r;
                                consider(Hit { t, n, uv: [p.y.atan2(p.x) * r, p.z] });
                            }
                        }
                    }
                }
                if d.z.abs() > 1e-18 {
                    for (zc, nz) in [(0.0, -1.0), (h, 1.0)] {
                        let t = (zc - o.z) / d.z;
                        let p = o + d * t;
                        if p.x * p.x + p.y * p.y <= r * r {
                            consider(Hit { t, n: V3::new(0.0, 0.0, nz), uv: [p.x, p.y] });
                        }
                    }
                }
                best
            }
            Shape::Sphere { c, r } => {
                let o = ray.o - c;
                let b = o.dot(&ray.d);
                let cq = o.norm_squared() - r * r;
                let disc = b * b - cq;
                if disc < 0.0 {
                    return None;
                }
                let sq = disc.sqrt();
                let t = if -b - sq > EPS { -b - sq } else { -b + sq };
                if t <= EPS || t >= tmax {
                    return None;
                }
                let n = (o + ray.d * t) / r;
                Some(Hit { t, n, uv: [n.y.atan2(n.x) * r, n.z.asin() * r] })
            }
        }
    }

    /// Signed distance from `p` to the surface (negative inside).
    pub fn signed_distance(&self, p: &V3) -> f64 {
        match *self {
            Shape::Box { c, half, yaw } => {
                let (s, co) = yaw.sin_cos();
                let q = rot_z(&(p - c), co, -s).abs() - half;
                let outside = q.sup(&V3::zeros()).norm();
                outside + q.max().min(0.0)
            }
            Shape::Cylinder { base, r, h } => {
                let q = p - base;
                let dr = (q.x * q.x + q.y * q.y).sqrt() - r;
                let dz = (q.z - h / 2.0).abs() - h / 2.0;
                let outside = (dr.max(0.0).powi(2) + dz.max(0.0).powi(2)).sqrt();
                outside + dr.max(dz).min(0.0)
            }
            Shape::Sphere { c, r } => (p - c).norm() - r,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ray(o: [f64; 3], d: [f64; 3]) -> Ray {
        Ray { o: V3::from(o), d: V3::from(d).normalize() }
    }

    #[test]
    fn box_hits_face_with_normal_and_rotated_box_matches_distance() {
        let b = Shape::Box { c: V3::new(0.0, 0.0, 1.0), half: V3::new(0.5, 0.25, 1.0), yaw: 0.0 };
        let h = b.intersect(&ray([-3.0, 0.0, 1.0], [1.0, 0.0, 0.0]), 100.0).unwrap();
        assert!((h.t - 2.5).abs() < 1e-12);
        assert_eq!(h.n, V3::new(-1.0, 0.0, 0.0));
        let r = Shape::Box { c: V3::new(1.0, 2.0, 0.5), half: V3::new(0.4, 0.1, 0.5), yaw: 0.7 };
        for k in 0..50 {
            let a = k as f64 * 0.125;
            let rr = ray([1.0 + 3.0 * a.cos(), 2.0 + 3.0 * a.sin(), 0.3], [-a.cos(), -a.sin(), 0.05]);
            if let Some(h) = r.intersect(&rr, 100.0) {
                let p = rr.o + rr.d * h.t;
                assert!(r.signed_distance(&p).abs() < 1e-9);
                assert!(h.n.dot(&rr.d) < 0.0);
                assert!(r.aabb().grow(1e-9).contains(&p));
            }
        }
        assert!(b.intersect(&ray([-3.0, 0.0, 1.0], [1.0, 0.0, 0.0]), 2.0).is_none());
    }

    #[test]
    fn cylinder_and_sphere_surfaces() {
        let c = Shape::Cylinder { base: V3::new(0.0, 0.0, 0.0), r: 0.1, h: 0.3 };
        let h = c.intersect(&ray([1.0, 0.0, 0.15], [-1.0, 0.0, 0.0]), 10.0).unwrap();
        assert!((h.t - 0.9).abs() < 1e-12);
        let top = c.intersect(&ray([0.02, 0.0, 2.0], [0.0, 0.0, -1.0]), 10.0).unwrap();
        assert!((top.t - 1.7).abs() < 1e-12 && top.n.z == 1.0);
        assert!(c.intersect(&ray([1.0, 0.0, 0.5], [-1.0, 0.0, 0.0]), 10.0).is_none());
        let s = Shape::Sphere { c: V3::new(0.0, 0.0, 1.0), r: 0.5 };
        let rr = ray([2.0, 0.3, 1.1], [-1.0, 0.0, 0.0]);
        let h = s.intersect(&rr, 10.0).unwrap();
        assert!(s.signed_distance(&(rr.o + rr.d * h.t)).abs() < 1e-12);
        assert!(c.signed_distance(&V3::new(0.0, 0.0, 0.15)) < 0.0);
    }
}
