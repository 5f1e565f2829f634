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
use super::lift::{LiftedDetection, transform_points};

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
        let mut pts = Vec::new();
        for o in &self.observations {
            pts.extend(transform_points(&o.lifted.points_cam, &poses[o.keyframe]));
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
}
