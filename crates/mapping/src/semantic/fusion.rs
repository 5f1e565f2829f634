//! Objects across keyframes and the fusion of their material observations (paper §III-D: labels
//! propagate per object; voting across views; Bayesian fusion as the ablation switch).
//!
//! A new 3D box joins the existing object of the same class with the highest 3D IoU ≥ `merge_iou`,
//! or, failing that, the nearest one whose centre lies within `merge_distance`; otherwise it starts
//! a new object. The object's box is recomputed from all its observations' inlier points under the
//! current keyframe poses, so it follows SLAM corrections.
//!
//! * `voting` (paper): each observation votes for its classifier label; the fused distribution is
//!   the vote share over the 11 labels.
//! * `bayesian` (Kimera-Semantics style): log-probabilities of the classifier's distribution over
//!   the ten materials are summed (independent views), the posterior is their softmax. Without
//!   `material_probs` an observation counts as 0.9 on its label, the rest spread evenly; an
//!   `other` observation is uninformative.
//!
//! The `other` rule (paper §IV-A) applies to the fused distribution.

use matmap_data::Material;
use nalgebra::Isometry3;

use super::aabb::Aabb;
use super::config::{FusionConfig, FusionMode, LiftConfig};
use super::lift::{LiftedDetection, transform_point};

#[derive(Debug, Clone)]
pub struct Observation {
    pub keyframe: usize,
    pub lifted: LiftedDetection,
    pub score: f32,
    pub material: Material,
    pub probs: Option<Vec<f32>>,
}

#[derive(Debug, Clone)]
pub struct ObjectTrack {
    /// Instance id written to the map (1-based; 0 = no object).
    pub id: i32,
    pub class: String,
    pub observations: Vec<Observation>,
    pub world_box: Aabb,
}

/// The fused material decision of one object.
#[derive(Debug, Clone, PartialEq)]
pub struct FusedMaterial {
    pub material: Material,
    pub confidence: f32,
    /// Distribution over [`Material::WITH_OTHER`].
    pub distribution: [f32; 11],
}

impl ObjectTrack {
    pub fn recompute_box(&mut self, poses: &[Isometry3<f64>], cfg: &LiftConfig) {
        let total: usize = self.observations.iter().map(|o| o.lifted.points_cam.len()).sum();
        let step = total.div_ceil(cfg.max_track_points.max(1)).max(1);
        let mut pts = Vec::with_capacity(total / step + 1);
        let mut index = 0;
        for o in &self.observations {
            let pose = &poses[o.keyframe];
            // Every `step`-th point counted over all observations, in observation order.
            let first = (step - index % step) % step;
            let cam = &o.lifted.points_cam;
            pts.extend((first..cam.len()).step_by(step).map(|i| transform_point(&cam[i], pose)));
            index += cam.len();
        }
        if let Some(b) = Aabb::from_percentiles(&pts, cfg.percentile_low, cfg.percentile_high) {
            self.world_box = b;
        }
    }

    pub fn fuse(&self, cfg: &FusionConfig) -> FusedMaterial {
        let mut dist = [0f32; 11];
        match cfg.mode {
            FusionMode::Voting => {
                for o in &self.observations {
                    let i = (o.material.index() as usize).min(10);
                    dist[i] += 1.0;
                }
                let n = self.observations.len().max(1) as f32;
                dist.iter_mut().for_each(|d| *d /= n);
            }
            FusionMode::Bayesian => {
                let mut logp = [0f64; 10];
                for o in &self.observations {
                    let p = observation_probs(o);
                    for k in 0..10 {
                        logp[k] += (p[k].max(1e-6) as f64).ln();
                    }
                }
                let m = logp.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
                let z: f64 = logp.iter().map(|l| (l - m).exp()).sum();
                for k in 0..10 {
                    dist[k] = ((logp[k] - m).exp() / z) as f32;
                }
            }
        }
        let (best, p) =
            dist[..10].iter().enumerate().fold((0, -1.0f32), |a, (i, &p)| if p > a.1 { (i, p) } else { a });
        let material = if p >= cfg.other_threshold { Material::CLASSES[best] } else { Material::Other };
        FusedMaterial { material, confidence: p.max(0.0), distribution: dist }
    }
}

/// The classifier's distribution over the ten materials for one observation.
fn observation_probs(o: &Observation) -> [f32; 10] {
    if let Some(p) = &o.probs {
        let mut out = [0f32; 10];
        out.copy_from_slice(&p[..10]);
        let s: f32 = out.iter().sum();
        if s > 0.0 {
            out.iter_mut().for_each(|x| *x /= s);
            return out;
        }
    }
    match Material::CLASSES.iter().position(|m| *m == o.material) {
        Some(i) => {
            let mut out = [0.1 / 9.0; 10];
            out[i] = 0.9;
            out
        }
        None => [0.1; 10],
    }
}

/// Finds the object a new box of `class` belongs to, if any.
pub fn associate(tracks: &[ObjectTrack], class: &str, b: &Aabb, cfg: &FusionConfig) -> Option<usize> {
    let same: Vec<(usize, &ObjectTrack)> =
        tracks.iter().enumerate().filter(|(_, t)| t.class == class).collect();
    let by_iou = same
        .iter()
        .map(|(i, t)| (*i, t.world_box.iou(b)))
        .filter(|(_, iou)| *iou >= cfg.merge_iou)
        .max_by(|a, b| a.1.total_cmp(&b.1));
    if let Some((i, _)) = by_iou {
        return Some(i);
    }
    let c = b.centre();
    same.iter()
        .map(|(i, t)| {
            let d = t.world_box.centre();
            (*i, ((d[0] - c[0]).powi(2) + (d[1] - c[1]).powi(2) + (d[2] - c[2]).powi(2)).sqrt())
        })
        .filter(|(_, d)| *d <= cfg.merge_distance)
        .min_by(|a, b| a.1.total_cmp(&b.1))
        .map(|(i, _)| i)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::semantic::lift::transform_points;

    fn obs(m: Material, probs: Option<Vec<f32>>) -> Observation {
        Observation {
            keyframe: 0,
            lifted: LiftedDetection { points_cam: vec![] },
            score: 1.0,
            material: m,
            probs,
        }
    }

    fn cfg(mode: FusionMode) -> FusionConfig {
        FusionConfig {
            mode,
            merge_iou: 0.15,
            merge_distance: 0.25,
            other_threshold: 0.5,
            min_observations: 1,
        }
    }

    #[test]
    fn voting_and_bayesian_fusion() {
        let mut t = ObjectTrack {
            id: 1,
            class: "chair".into(),
            observations: vec![],
            world_box: Aabb::new([0.0; 3], [1.0; 3]),
        };
        t.observations =
            vec![obs(Material::Wood, None), obs(Material::Wood, None), obs(Material::Plastic, None)];
        let f = t.fuse(&cfg(FusionMode::Voting));
        assert_eq!(f.material, Material::Wood);
        assert!((f.confidence - 2.0 / 3.0).abs() < 1e-6);
        // Three-way split: no label reaches 0.5 → other.
        t.observations.push(obs(Material::Metal, None));
        t.observations.push(obs(Material::Metal, None));
        assert_eq!(t.fuse(&cfg(FusionMode::Voting)).material, Material::Other);
        // Bayesian: two confident wood views outweigh one weak plastic view, and confidence grows.
        let mut p_wood = vec![0.02f32; 11];
        p_wood[9] = 0.8;
        let mut p_plastic = vec![0.05f32; 11];
        p_plastic[6] = 0.55;
        t.observations = vec![obs(Material::Wood, Some(p_wood.clone()))];
        let one = t.fuse(&cfg(FusionMode::Bayesian));
        t.observations.push(obs(Material::Wood, Some(p_wood)));
        t.observations.push(obs(Material::Plastic, Some(p_plastic)));
        let three = t.fuse(&cfg(FusionMode::Bayesian));
        assert_eq!(three.material, Material::Wood);
        assert!(three.confidence > one.confidence, "{} vs {}", three.confidence, one.confidence);
        assert!((three.distribution.iter().sum::<f32>() - 1.0).abs() < 1e-4);
    }

    #[test]
    fn association_by_iou_then_distance_same_class_only() {
        let mk = |id, class: &str, min: [f32; 3], max: [f32; 3]| ObjectTrack {
            id,
            class: class.into(),
            observations: vec![],
            world_box: Aabb::new(min, max),
        };
        let tracks = vec![mk(1, "mug", [0.0; 3], [0.1; 3]), mk(2, "chair", [0.0; 3], [0.5; 3])];
        let c = cfg(FusionMode::Voting);
        assert_eq!(associate(&tracks, "mug", &Aabb::new([0.02; 3], [0.12; 3]), &c), Some(0));
        assert_eq!(associate(&tracks, "chair", &Aabb::new([0.6; 3], [0.9; 3]), &c), None);
        assert_eq!(associate(&tracks, "mug", &Aabb::new([0.2, 0.0, 0.0], [0.3, 0.1, 0.1]), &c), Some(0));
        assert_eq!(associate(&tracks, "bottle", &Aabb::new([0.0; 3], [0.1; 3]), &c), None);
    }

    #[test]
    fn object_box_uses_every_kth_point_past_the_cap() {
        let lift = LiftConfig {
            depth_bin: 0.05,
            mode_keep: 0.3,
            percentile_low: 0.03,
            percentile_high: 0.97,
            stride: 2,
            max_points: 600,
            shrink: 0.05,
            min_points: 20,
            max_track_points: 500,
        };
        // Observations from two keyframes; the second camera is moved 1 m along x.
        let poses = [Isometry3::identity(), Isometry3::translation(1.0, 0.0, 0.0)];
        let pts = |n: usize, off: f32| -> Vec<[f32; 3]> {
            (0..n)
                .map(|i| [off + (i % 97) as f32 * 0.01, (i % 13) as f32 * 0.02, 1.0 + (i % 7) as f32 * 0.03])
                .collect()
        };
        let mk = |k: usize, p: Vec<[f32; 3]>| Observation {
            keyframe: k,
            lifted: LiftedDetection { points_cam: p },
            ..obs(Material::Wood, None)
        };
        let mut t = ObjectTrack {
            id: 1,
            class: "desk".into(),
            observations: vec![],
            world_box: Aabb::new([0.0; 3], [1.0; 3]),
        };
        // Under the cap: the exact percentiles of all points, in the map frame.
        t.observations = vec![mk(0, pts(200, 0.0)), mk(1, pts(250, 0.5))];
        t.recompute_box(&poses, &lift);
        let mut all: Vec<[f32; 3]> = transform_points(&t.observations[0].lifted.points_cam, &poses[0]);
        all.extend(transform_points(&t.observations[1].lifted.points_cam, &poses[1]));
        assert_eq!(t.world_box, Aabb::from_percentiles(&all, 0.03, 0.97).unwrap());
        // Past the cap: every k-th point over both observations (k = ceil(1700 / 500) = 4).
        t.observations = vec![mk(0, pts(701, 0.0)), mk(1, pts(999, 0.5))];
        t.recompute_box(&poses, &lift);
        let mut all: Vec<[f32; 3]> = transform_points(&t.observations[0].lifted.points_cam, &poses[0]);
        all.extend(transform_points(&t.observations[1].lifted.points_cam, &poses[1]));
        let every4: Vec<[f32; 3]> = all.iter().step_by(4).copied().collect();
        assert_eq!(every4.len(), 425);
        assert_eq!(t.world_box, Aabb::from_percentiles(&every4, 0.03, 0.97).unwrap());
        // ... which is close to the box of all points.
        let full = Aabb::from_percentiles(&all, 0.03, 0.97).unwrap();
        assert!((0..3).all(|k| (t.world_box.min[k] - full.min[k]).abs() < 0.03
            && (t.world_box.max[k] - full.max[k]).abs() < 0.03));
    }
}
