//! Descriptor matching restricted by the vocabulary's direct index (ORB-SLAM's `SearchByBoW`,
//! Mur-Artal et al. 2015 §V-B, §VII-B): only features under the same vocabulary node are
//! compared, with the ratio test, a distance threshold, one match per feature of the second set
//! and the orientation-consistency histogram.

use std::collections::HashMap;

use super::vocabulary::FeatureVector;
use crate::orb::matcher::RotationHistogram;
use crate::orb::{Descriptor, KeyPoint, hamming};

/// One side of a BoW match: keypoints, descriptors, direct index, and which features take part.
pub struct BowSide<'a, F: Fn(usize) -> bool> {
    pub keypoints: &'a [KeyPoint],
    pub descriptors: &'a [Descriptor],
    pub features: &'a FeatureVector,
    pub usable: F,
}

/// Matches `(index in a, index in b)`.
pub fn search_by_bow<FA: Fn(usize) -> bool, FB: Fn(usize) -> bool>(
    a: &BowSide<FA>,
    b: &BowSide<FB>,
    ratio: f32,
    max_distance: u32,
) -> Vec<(usize, usize)> {
    let mut best_for_b: HashMap<usize, (u32, usize)> = HashMap::new();
    for (node, ia) in a.features {
        let Some(ib) = b.features.get(node) else { continue };
        for &i in ia {
            if !(a.usable)(i) {
                continue;
            }
            let d = &a.descriptors[i];
            let (mut b1, mut b2, mut bj) = (u32::MAX, u32::MAX, usize::MAX);
            for &j in ib {
                if !(b.usable)(j) {
                    continue;
                }
                let h = hamming(d, &b.descriptors[j]);
                if h < b1 {
                    b2 = b1;
                    b1 = h;
                    bj = j;
                } else if h < b2 {
                    b2 = h;
                }
            }
            if bj == usize::MAX || b1 > max_distance || b1 as f32 >= ratio * b2 as f32 {
                continue;
            }
            if best_for_b.get(&bj).is_none_or(|&(d0, _)| b1 < d0) {
                best_for_b.insert(bj, (b1, i));
            }
        }
    }
    let mut matches: Vec<(usize, usize)> = best_for_b.into_iter().map(|(j, (_, i))| (i, j)).collect();
    matches.sort_unstable();
    let mut hist = RotationHistogram::default();
    for (k, &(i, j)) in matches.iter().enumerate() {
        hist.add(k, a.keypoints[i].angle, b.keypoints[j].angle);
    }
    let mut rejected = hist.rejected();
    rejected.sort_unstable();
    matches
        .into_iter()
        .enumerate()
        .filter(|(k, _)| rejected.binary_search(k).is_err())
        .map(|(_, m)| m)
        .collect()
}
