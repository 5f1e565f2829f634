//! The keyframe database: an inverted file from each word to the keyframes that contain it
//! (Gálvez-López & Tardós 2012, §IV), queried for loop candidates (Mur-Artal et al. 2015, §VII-A)
//! and relocalisation candidates (§V-C). Candidates share enough words with the query (more than
//! 80% of the best), score above a minimum, and are ranked by the score accumulated over their
//! best covisible keyframes, so one keyframe that matches by chance does not win over a whole
//! neighbourhood that matches.

use std::collections::{BTreeMap, HashSet};

use super::vocabulary::{BowVector, score};
use crate::map::{KeyframeId, Map};

/// Covisible keyframes whose scores accumulate into a candidate's group (ORB-SLAM: 10).
const GROUP_SIZE: usize = 10;

#[derive(Debug, Clone, Default)]
pub struct KeyframeDatabase {
    inverted: BTreeMap<u32, Vec<KeyframeId>>,
}

impl KeyframeDatabase {
    pub fn add(&mut self, kf: KeyframeId, bow: &BowVector) {
        for &w in bow.keys() {
            self.inverted.entry(w).or_default().push(kf);
        }
    }

    /// Removes an erased keyframe.
    pub fn erase(&mut self, kf: KeyframeId, bow: &BowVector) {
        for w in bow.keys() {
            if let Some(list) = self.inverted.get_mut(w) {
                list.retain(|&k| k != kf);
            }
        }
    }

    /// Loop candidates for keyframe `kf`: not itself or connected to it in the covisibility
    /// graph, scoring at least `min_score` (the lowest score of `kf` against its covisible
    /// keyframes, §VII-A).
    pub fn loop_candidates(&self, map: &Map, kf: KeyframeId, min_score: f32) -> Vec<KeyframeId> {
        let mut exclude: HashSet<KeyframeId> = map.keyframes[kf].covisible.keys().copied().collect();
        exclude.insert(kf);
        self.candidates(map, &map.keyframes[kf].bow, &exclude, min_score)
    }

    /// Relocalisation candidates for a frame with BoW vector `bow`.
    pub fn relocalisation_candidates(&self, map: &Map, bow: &BowVector) -> Vec<KeyframeId> {
        self.candidates(map, bow, &HashSet::new(), 0.0)
    }

    fn candidates(
        &self,
        map: &Map,
        bow: &BowVector,
        exclude: &HashSet<KeyframeId>,
        min_score: f32,
    ) -> Vec<KeyframeId> {
        let mut common: BTreeMap<KeyframeId, usize> = BTreeMap::new();
        for w in bow.keys() {
            for &k in self.inverted.get(w).into_iter().flatten() {
                if !exclude.contains(&k) && !map.keyframes[k].bad {
                    *common.entry(k).or_default() += 1;
                }
            }
        }
        let Some(&max_common) = common.values().max() else { return Vec::new() };
        let min_common = (0.8 * max_common as f32) as usize;
        let scores: BTreeMap<KeyframeId, f32> = common
            .iter()
            .filter(|&(_, &c)| c > min_common)
            .map(|(&k, _)| (k, score(bow, &map.keyframes[k].bow)))
            .filter(|&(_, s)| s >= min_score)
            .collect();
        if scores.is_empty() {
            return Vec::new();
        }
        // Accumulate over each candidate's best covisibles that are candidates too.
        let mut groups: Vec<(f32, KeyframeId)> = Vec::new();
        for (&k, &s) in &scores {
            let (mut acc, mut best) = (s, (s, k));
            for n in map.best_covisibles(k, GROUP_SIZE) {
                if let Some(&sn) = scores.get(&n) {
                    acc += sn;
                    if sn > best.0 {
                        best = (sn, n);
                    }
                }
            }
            groups.push((acc, best.1));
        }
        let best_acc = groups.iter().map(|g| g.0).fold(0.0, f32::max);
        groups.sort_by(|a, b| b.0.total_cmp(&a.0).then(a.1.cmp(&b.1)));
        let mut out = Vec::new();
        for (acc, k) in groups {
            if acc > 0.75 * best_acc && !out.contains(&k) {
                out.push(k);
            }
        }
        out
    }
}
