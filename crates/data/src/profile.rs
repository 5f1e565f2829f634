//! Per-keyframe stage timings in the paper's profile layout (§IV: OBJ, MCN, VSLAM, VOXM,
//! propagation, total), written as `profile.json` with mean and p95 per stage.
//!
//! What each stage holds: `obj` the detector, `mcn` the material classifier on the boxes' crops,
//! `vslam` the pose (tracking, or the ground-truth lookup), `cloud` adding the keyframe's points to
//! the semantic map's dense cloud and re-placing the points of keyframes SLAM corrected (the paper
//! counts the point cloud as part of VSLAM; it is reported apart here so that `vslam` stays SLAM's
//! own time), `voxm` lifting the keyframe's 2D
//! boxes to 3D and the voxel matching, `propagation` associating the boxes with the map's objects
//! (fusion across frames) and MSCC + label propagation. `total` is their sum.

use serde::{Deserialize, Serialize};

#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct KeyframeTimes {
    pub obj: f64,
    pub mcn: f64,
    pub vslam: f64,
    pub cloud: f64,
    pub voxm: f64,
    pub propagation: f64,
}

impl KeyframeTimes {
    pub fn total(&self) -> f64 {
        self.obj + self.mcn + self.vslam + self.cloud + self.voxm + self.propagation
    }
}

#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct StageSummary {
    pub mean: f64,
    pub p95: f64,
}

#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Profile {
    pub keyframes: usize,
    pub frames: usize,
    pub unit: String,
    pub obj: StageSummary,
    pub mcn: StageSummary,
    pub vslam: StageSummary,
    pub cloud: StageSummary,
    pub voxm: StageSummary,
    pub propagation: StageSummary,
    pub total: StageSummary,
}

fn summary(mut v: Vec<f64>) -> StageSummary {
    if v.is_empty() {
        return StageSummary::default();
    }
    v.sort_by(f64::total_cmp);
    let mean = v.iter().sum::<f64>() / v.len() as f64;
    // Nearest-rank 95th percentile.
    let rank = ((0.95 * v.len() as f64).ceil() as usize).clamp(1, v.len());
    StageSummary { mean, p95: v[rank - 1] }
}

impl Profile {
    pub fn from_keyframes(times: &[KeyframeTimes], frames: usize) -> Profile {
        let col = |f: fn(&KeyframeTimes) -> f64| summary(times.iter().map(f).collect());
        Profile {
            keyframes: times.len(),
            frames,
            unit: "ms per keyframe".into(),
            obj: col(|t| t.obj),
            mcn: col(|t| t.mcn),
            vslam: col(|t| t.vslam),
            cloud: col(|t| t.cloud),
            voxm: col(|t| t.voxm),
            propagation: col(|t| t.propagation),
            total: col(|t| t.total()),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mean_and_nearest_rank_p95() {
        let t: Vec<KeyframeTimes> =
            (1..=20).map(|i| KeyframeTimes { voxm: i as f64, ..Default::default() }).collect();
        let p = Profile::from_keyframes(&t, 100);
        assert_eq!(p.voxm.mean, 10.5);
        assert_eq!(p.voxm.p95, 19.0);
        assert_eq!(p.total.p95, 19.0);
        assert_eq!(p.obj, StageSummary { mean: 0.0, p95: 0.0 });
    }
}
