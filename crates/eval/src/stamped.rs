//! Trajectories as TUM's scripts hold them: sorted by time, one pose per timestamp.

use matmap_data::trajectory::StampedPose;

/// Sorts by timestamp and keeps the last pose of a repeated timestamp, as a Python `dict` built
/// from the file's lines does.
pub(crate) fn unique_sorted(poses: &[StampedPose]) -> Vec<StampedPose> {
    let mut v = poses.to_vec();
    // Stable: equal stamps stay in file order, so the last of each run is the last in the file.
    v.sort_by(|a, b| a.timestamp.total_cmp(&b.timestamp));
    let mut out: Vec<StampedPose> = Vec::with_capacity(v.len());
    for p in v {
        match out.last_mut() {
            Some(last) if last.timestamp == p.timestamp => *last = p,
            _ => out.push(p),
        }
    }
    out
}

/// Index of the element of sorted `list` closest to `t`, found with the bisection of
/// `evaluate_rpe.py`'s `find_closest_index` (so that ties resolve the same way). `list` is not empty.
pub(crate) fn closest_index(list: &[f64], t: f64) -> usize {
    let (mut begin, mut end) = (0usize, list.len());
    let mut best = 0usize;
    let mut difference = (list[0] - t).abs();
    while begin < end {
        let middle = (begin + end) / 2;
        let d = (list[middle] - t).abs();
        if d < difference {
            difference = d;
            best = middle;
        }
        if t == list[middle] {
            return middle;
        } else if list[middle] > t {
            end = middle;
        } else {
            begin = middle + 1;
        }
    }
    best
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Isometry3, Vector3};

    #[test]
    fn closest_index_finds_nearest() {
        let l = [0.0, 1.0, 2.0, 3.0, 10.0];
        assert_eq!(closest_index(&l, -5.0), 0);
        assert_eq!(closest_index(&l, 2.2), 2);
        assert_eq!(closest_index(&l, 2.7), 3);
        assert_eq!(closest_index(&l, 3.0), 3);
        assert_eq!(closest_index(&l, 100.0), 4);
        for k in 0..200 {
            let t = k as f64 * 0.061 - 1.0;
            let brute = (0..l.len()).min_by(|&a, &b| (l[a] - t).abs().total_cmp(&(l[b] - t).abs())).unwrap();
            assert_eq!((l[closest_index(&l, t)] - t).abs(), (l[brute] - t).abs(), "t = {t}");
        }
    }

    #[test]
    fn repeated_stamp_keeps_last() {
        let p = |t: f64, x: f64| StampedPose::new(t, Isometry3::translation(x, 0.0, 0.0));
        let u = unique_sorted(&[p(2.0, 1.0), p(1.0, 2.0), p(2.0, 3.0)]);
        assert_eq!(u.len(), 2);
        assert_eq!(u[0].timestamp, 1.0);
        assert_eq!(u[1].world_from_camera.translation.vector, Vector3::new(3.0, 0.0, 0.0));
    }
}
