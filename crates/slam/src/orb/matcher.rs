//! Descriptor matching as in ORB-SLAM (Mur-Artal et al. 2015, §V): Hamming distance, Lowe's
//! ratio test between the best and second-best candidate, and an orientation-consistency check:
//! the orientation differences of true matches agree (one rigid image rotation), so only matches
//! in the three most populated bins of a 30-bin histogram of Δθ are kept.

use super::descriptor::{Descriptor, hamming};
use super::extractor::KeyPoint;

/// Bins of the Δθ histogram (12° each).
pub const HISTO_LENGTH: usize = 30;
/// ORB-SLAM's thresholds: a match needs distance ≤ TH_LOW (strict searches) or ≤ TH_HIGH.
pub const TH_LOW: u32 = 50;
pub const TH_HIGH: u32 = 100;

/// A match from query index `query` to train index `train` with its Hamming distance.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Match {
    pub query: usize,
    pub train: usize,
    pub distance: u32,
}

/// Histogram of orientation differences, keeping the matches of its three strongest bins.
#[derive(Debug, Clone)]
pub struct RotationHistogram {
    bins: Vec<Vec<usize>>,
}

impl Default for RotationHistogram {
    fn default() -> Self {
        RotationHistogram { bins: vec![Vec::new(); HISTO_LENGTH] }
    }
}

impl RotationHistogram {
    /// Records item `id` whose keypoints have orientations `a1`, `a2` (degrees).
    pub fn add(&mut self, id: usize, a1: f32, a2: f32) {
        let mut rot = a1 - a2;
        if rot < 0.0 {
            rot += 360.0;
        }
        let bin = ((rot / 360.0 * HISTO_LENGTH as f32).round() as usize) % HISTO_LENGTH;
        self.bins[bin].push(id);
    }

    /// Ids outside the three most populated bins (a second or third bin counts only when it
    /// holds at least 10% of the first, as ORB-SLAM's `ComputeThreeMaxima`).
    pub fn rejected(&self) -> Vec<usize> {
        let mut order: Vec<usize> = (0..HISTO_LENGTH).collect();
        order.sort_by_key(|&b| std::cmp::Reverse(self.bins[b].len()));
        let max = self.bins[order[0]].len();
        let keep: Vec<usize> = order
            .iter()
            .take(3)
            .enumerate()
            .filter(|&(rank, &b)| rank == 0 || self.bins[b].len() as f32 >= 0.1 * max as f32)
            .map(|(_, &b)| b)
            .collect();
        (0..HISTO_LENGTH).filter(|b| !keep.contains(b)).flat_map(|b| self.bins[b].iter().copied()).collect()
    }
}

/// Brute-force matching of `query` against `train` descriptors: best match with distance
/// ≤ `max_distance` and `best < ratio · second`, one-to-one (a train descriptor claimed twice keeps
/// the closer query), then the orientation check when `check_orientation`.
pub fn match_brute_force(
    query: (&[KeyPoint], &[Descriptor]),
    train: (&[KeyPoint], &[Descriptor]),
    ratio: f32,
    max_distance: u32,
    check_orientation: bool,
) -> Vec<Match> {
    let mut best_for_train: Vec<Option<Match>> = vec![None; train.1.len()];
    for (qi, qd) in query.1.iter().enumerate() {
        let (mut b1, mut b2, mut bi) = (u32::MAX, u32::MAX, usize::MAX);
        for (ti, td) in train.1.iter().enumerate() {
            let d = hamming(qd, td);
            if d < b1 {
                b2 = b1;
                b1 = d;
                bi = ti;
            } else if d < b2 {
                b2 = d;
            }
        }
        if bi == usize::MAX || b1 > max_distance || (b1 as f32) >= ratio * b2 as f32 {
            continue;
        }
        let m = Match { query: qi, train: bi, distance: b1 };
        match best_for_train[bi] {
            Some(old) if old.distance <= b1 => {}
            _ => best_for_train[bi] = Some(m),
        }
    }
    let mut matches: Vec<Match> = best_for_train.into_iter().flatten().collect();
    matches.sort_by_key(|m| m.query);
    if check_orientation && !matches.is_empty() {
        let mut h = RotationHistogram::default();
        for (i, m) in matches.iter().enumerate() {
            h.add(i, query.0[m.query].angle, train.0[m.train].angle);
        }
        let mut bad = h.rejected();
        bad.sort_unstable();
        let mut i = 0usize;
        matches.retain(|_| {
            let keep = bad.binary_search(&i).is_err();
            i += 1;
            keep
        });
    }
    matches
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn histogram_rejects_inconsistent_rotations() {
        let mut h = RotationHistogram::default();
        for i in 0..20 {
            h.add(i, 100.0, 70.0);
        }
        h.add(20, 10.0, 200.0);
        assert_eq!(h.rejected(), vec![20]);
    }

    #[test]
    fn ratio_test_and_one_to_one() {
        let kp = KeyPoint { x: 0.0, y: 0.0, level: 0, angle: 0.0, response: 1.0 };
        let train = vec![[0u64; 4], [u64::MAX; 4], [0xFFFF, 0, 0, 0]];
        // Query 0 equals train 0; query 1 is ambiguous between 0 and 2 at distances 8 and 8.
        let query = vec![[0u64; 4], [0xFF, 0, 0, 0]];
        let kps = vec![kp; 3];
        let m = match_brute_force((&kps[..2], &query), (&kps, &train), 0.9, TH_HIGH, true);
        assert_eq!(m, vec![Match { query: 0, train: 0, distance: 0 }]);
    }
}
