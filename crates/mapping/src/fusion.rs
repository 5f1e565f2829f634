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
use super::config::{FusionMode, LabelFusionConfig, LiftConfig};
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

/// A track's inlier points in the map frame, sorted per axis, and the pose each observation's
/// points were placed with ([`ObjectTrack::recompute_box`]).
#[derive(Debug, Clone, Default)]
pub struct BoxCache {
    axes: [Vec<f32>; 3],
    placed: Vec<Isometry3<f64>>,
}

/// Merges the sorted `new` into the sorted `into` (total order of f32), from the back, in place.
fn merge_sorted(into: &mut Vec<f32>, new: &[f32]) {
    let mut i = into.len();
    let mut j = new.len();
    into.resize(i + j, 0.0);
    let mut w = into.len();
    while j > 0 {
        if i > 0 && into[i - 1].total_cmp(&new[j - 1]).is_gt() {
            into[w - 1] = into[i - 1];
            i -= 1;
        } else {
            into[w - 1] = new[j - 1];
            j -= 1;
        }
        w -= 1;
    }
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
    /// The object's box: per-axis percentiles of all its observations' inlier points placed with
    /// the current keyframe `poses`. `cache` holds those points sorted per axis from the last
    /// call, so a new observation is merged in (linear in the points) rather than everything
    /// re-sorted at every keyframe; a pose that changed since rebuilds it. The box is the same
    /// either way.
    pub fn recompute_box(&mut self, poses: &[Isometry3<f64>], cfg: &LiftConfig, cache: &mut BoxCache) {
        let valid = cache.placed.len() <= self.observations.len()
            && cache.placed.iter().zip(&self.observations).all(|(p, o)| *p == poses[o.keyframe]);
        if !valid {
            *cache = BoxCache::default();
        }
        for o in &self.observations[cache.placed.len()..] {
            let pose = poses[o.keyframe];
            let pts: Vec<[f32; 3]> = o.lifted.points_cam.iter().map(|p| transform_point(p, &pose)).collect();
            for (k, axis) in cache.axes.iter_mut().enumerate() {
                let mut new: Vec<f32> = pts.iter().map(|p| p[k]).collect();
                new.sort_unstable_by(f32::total_cmp);
                merge_sorted(axis, &new);
            }
            cache.placed.push(pose);
        }
        let n = cache.axes[0].len();
        if n == 0 {
            return;
        }
        let at = |k: usize, q: f32| cache.axes[k][((n - 1) as f32 * q).round() as usize];
        self.world_box = Aabb {
            min: std::array::from_fn(|k| at(k, cfg.percentile_low)),
            max: std::array::from_fn(|k| at(k, cfg.percentile_high)),
        };
    }

    pub fn fuse(&self, cfg: &LabelFusionConfig) -> FusedMaterial {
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
pub fn associate(tracks: &[ObjectTrack], class: &str, b: &Aabb, cfg: &LabelFusionConfig) -> Option<usize> {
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
    use crate::config::MappingConfig;
    use crate::lift::transform_points;

    fn obs(m: Material, probs: Option<Vec<f32>>) -> Observation {
        Observation {
            keyframe: 0,
            lifted: LiftedDetection { points_cam: vec![] },
            score: 1.0,
            material: m,
            probs,
        }
    }

    fn cfg(mode: FusionMode) -> LabelFusionConfig {
        LabelFusionConfig {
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
    fn object_box_is_the_percentiles_of_all_points_cached_or_not() {
        let lift =
            LiftConfig { percentile_low: 0.03, percentile_high: 0.97, ..MappingConfig::default().lift };
        let mut poses = vec![
            Isometry3::identity(),
            Isometry3::translation(1.0, 0.0, 0.0),
            Isometry3::translation(0.0, 0.3, 0.1),
        ];
        let pts = |n: usize, off: f32| -> Vec<[f32; 3]> {
            (0..n)
                .map(|i| {
                    [
                        off + ((i * 37) % 97) as f32 * 0.01,
                        ((i * 11) % 13) as f32 * 0.02,
                        1.0 + (i % 7) as f32 * 0.03,
                    ]
                })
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
        let mut cache = BoxCache::default();
        let exact = |t: &ObjectTrack, poses: &[Isometry3<f64>]| {
            let all: Vec<[f32; 3]> = t
                .observations
                .iter()
                .flat_map(|o| transform_points(&o.lifted.points_cam, &poses[o.keyframe]))
                .collect();
            Aabb::from_percentiles(&all, 0.03, 0.97).unwrap()
        };
        // Observations arrive one by one; the cached box equals the box of all points each time.
        for (k, (n, off)) in [(200, 0.0), (251, 0.5), (97, -0.2)].into_iter().enumerate() {
            t.observations.push(mk(k, pts(n, off)));
            t.recompute_box(&poses, &lift, &mut cache);
            assert_eq!(t.world_box, exact(&t, &poses), "after observation {k}");
        }
        // A corrected pose invalidates the cache.
        poses[1] = Isometry3::translation(1.2, -0.1, 0.0);
        t.recompute_box(&poses, &lift, &mut cache);
        assert_eq!(t.world_box, exact(&t, &poses));
        let mut v = vec![1.0, 3.0, 5.0];
        merge_sorted(&mut v, &[0.0, 3.0, 4.0, 9.0]);
        assert_eq!(v, [0.0, 1.0, 3.0, 3.0, 4.0, 5.0, 9.0]);
    }
}
