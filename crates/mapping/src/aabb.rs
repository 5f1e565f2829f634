//! Axis-aligned 3D boxes in the map frame: the 3D bounding boxes b_i of paper §III-D.

use serde::{Deserialize, Serialize};

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Aabb {
    pub min: [f32; 3],
    pub max: [f32; 3],
}

impl Aabb {
    pub fn new(min: [f32; 3], max: [f32; 3]) -> Self {
        Aabb { min, max }
    }

    pub fn centre(&self) -> [f32; 3] {
        std::array::from_fn(|k| 0.5 * (self.min[k] + self.max[k]))
    }

    pub fn size(&self) -> [f32; 3] {
        std::array::from_fn(|k| (self.max[k] - self.min[k]).max(0.0))
    }

    pub fn volume(&self) -> f32 {
        let s = self.size();
        s[0] * s[1] * s[2]
    }

    pub fn contains(&self, p: [f32; 3]) -> bool {
        (0..3).all(|k| p[k] >= self.min[k] && p[k] <= self.max[k])
    }

    /// Euclidean distance from `p` to the box (0 inside).
    pub fn distance(&self, p: [f32; 3]) -> f32 {
        (0..3)
            .map(|k| {
                let d = (self.min[k] - p[k]).max(p[k] - self.max[k]).max(0.0);
                d * d
            })
            .sum::<f32>()
            .sqrt()
    }

    pub fn intersection(&self, o: &Aabb) -> f32 {
        (0..3).map(|k| (self.max[k].min(o.max[k]) - self.min[k].max(o.min[k])).max(0.0)).product()
    }

    /// 3D intersection over union.
    pub fn iou(&self, o: &Aabb) -> f32 {
        let i = self.intersection(o);
        let u = self.volume() + o.volume() - i;
        if u > 0.0 { i / u } else { 0.0 }
    }

    /// The box spanning robust percentiles of `points` per axis (outliers from depth edges and
    /// background pixels inside the 2D box stay out).
    pub fn from_percentiles(points: &[[f32; 3]], low: f32, high: f32) -> Option<Aabb> {
        if points.is_empty() {
            return None;
        }
        let mut min = [0f32; 3];
        let mut max = [0f32; 3];
        let mut axis: Vec<f32> = Vec::with_capacity(points.len());
        let rank = |q: f32| ((points.len() - 1) as f32 * q).round() as usize;
        let (lo, hi) = (rank(low).min(rank(high)), rank(low).max(rank(high)));
        for k in 0..3 {
            axis.clear();
            axis.extend(points.iter().map(|p| p[k]));
            // Order statistics by selection (linear time): the values a full sort would give.
            let (_, &mut a, upper) = axis.select_nth_unstable_by(lo, f32::total_cmp);
            let b = if hi == lo { a } else { *upper.select_nth_unstable_by(hi - lo - 1, f32::total_cmp).1 };
            (min[k], max[k]) = if rank(low) <= rank(high) { (a, b) } else { (b, a) };
        }
        Some(Aabb { min, max })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn iou_distance_percentiles() {
        let a = Aabb::new([0.0; 3], [1.0; 3]);
        let b = Aabb::new([0.5, 0.0, 0.0], [1.5, 1.0, 1.0]);
        assert!((a.iou(&b) - 0.5 / 1.5).abs() < 1e-6);
        assert_eq!(a.distance([0.5, 0.5, 0.5]), 0.0);
        assert!((a.distance([2.0, 0.5, 0.5]) - 1.0).abs() < 1e-6);
        let mut pts: Vec<[f32; 3]> = (0..101).map(|i| [i as f32 / 100.0, 0.0, 0.0]).collect();
        pts.push([50.0, 0.0, 0.0]);
        let r = Aabb::from_percentiles(&pts, 0.02, 0.98).unwrap();
        assert!(r.max[0] < 1.01 && r.min[0] > 0.0, "{r:?}");
        // Selection gives exactly the order statistics of a full sort.
        let scattered: Vec<[f32; 3]> = (0..997)
            .map(|i| [((i * 37) % 101) as f32, ((i * 53) % 89) as f32 * -0.5, (i % 7) as f32])
            .collect();
        for (lo, hi) in [(0.03, 0.97), (0.0, 1.0), (0.5, 0.5), (0.9, 0.1)] {
            let got = Aabb::from_percentiles(&scattered, lo, hi).unwrap();
            for k in 0..3 {
                let mut axis: Vec<f32> = scattered.iter().map(|p| p[k]).collect();
                axis.sort_by(f32::total_cmp);
                let at = |q: f32| axis[((axis.len() - 1) as f32 * q).round() as usize];
                assert_eq!((got.min[k], got.max[k]), (at(lo), at(hi)), "axis {k}, {lo}..{hi}");
            }
        }
    }
}
