//! A bag-of-binary-words vocabulary (Gálvez-López & Tardós 2012, "Bags of Binary Words for Fast
//! Place Recognition in Image Sequences", §III): a tree of `k` branches and `L` levels built by
//! hierarchical k-means on ORB descriptors, where the centre of a cluster of binary descriptors is
//! their bitwise majority (k-majority) and seeding is k-means++ under the Hamming distance. The
//! leaves are the words, weighted by inverse document frequency over the training images; an
//! image becomes an L1-normalised tf-idf vector, compared with the L1 score
//! `s(v, w) = 1 − ½‖v − w‖₁` (§III, eq. 1). Each feature also records its node at a chosen level
//! (the "direct index", §III-B), which restricts descriptor matching to features under the same
//! node — ORB-SLAM's `SearchByBoW`.
//!
//! File format (`.bin`, little endian): the 8-byte magic `MMBOWV\0\x01`, then `u32` version (1),
//! `u32` k, `u32` levels, `u32` node count N (the root included); then N−1 records, one per
//! non-root node in breadth-first order: `u32` parent index, 4 × `u64` descriptor, `f32` idf
//! weight (0 for inner nodes). Nodes without children are the words, numbered in file order.

use std::collections::BTreeMap;
use std::path::Path;

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::error::SlamError;
use crate::orb::{Descriptor, hamming};
use crate::ransac::XorShift;

const MAGIC: &[u8; 8] = b"MMBOWV\0\x01";
const VERSION: u32 = 1;

/// Word id → tf-idf weight, L1-normalised.
pub type BowVector = BTreeMap<u32, f32>;
/// Node id (at the direct-index level) → indices of the features under it.
pub type FeatureVector = BTreeMap<u32, Vec<usize>>;

/// Training settings (`matmap vocab`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct VocabularyParams {
    /// Branching factor `k` and depth `L` (the tree has up to `k^L` words).
    pub k: usize,
    pub levels: usize,
    /// k-majority iterations per node, at most (stops earlier when assignments settle).
    pub iterations: usize,
    pub seed: u64,
}

impl Default for VocabularyParams {
    fn default() -> Self {
        VocabularyParams { k: 8, levels: 4, iterations: 10, seed: 0 }
    }
}

#[derive(Debug, Clone, PartialEq)]
struct Node {
    descriptor: Descriptor,
    children: Vec<u32>,
    /// Word id for a leaf.
    word: Option<u32>,
}

/// The vocabulary tree with its word weights.
#[derive(Debug, Clone, PartialEq)]
pub struct Vocabulary {
    pub k: usize,
    pub levels: usize,
    nodes: Vec<Node>,
    /// Per word: its node and idf weight.
    word_nodes: Vec<u32>,
    idf: Vec<f32>,
}

impl Vocabulary {
    pub fn n_words(&self) -> usize {
        self.word_nodes.len()
    }

    /// Builds the tree from the descriptors of the training images (one `Vec` per image) and
    /// weights each word by `idf = ln(N / n_i)` (N images, `n_i` of them contain the word).
    pub fn train(images: &[Vec<Descriptor>], params: &VocabularyParams) -> Vocabulary {
        let all: Vec<Descriptor> = images.iter().flatten().copied().collect();
        let mut nodes = vec![Node { descriptor: [0; 4], children: Vec::new(), word: None }];
        // Breadth first, so the file order is the level order and parents precede children.
        let mut frontier: Vec<(u32, Vec<usize>)> = vec![(0, (0..all.len()).collect())];
        for level in 0..params.levels {
            let clustered: Vec<Vec<(Descriptor, Vec<usize>)>> = frontier
                .par_iter()
                .map(|(node, members)| {
                    let seed = params.seed ^ ((level as u64) << 48) ^ u64::from(*node);
                    k_majority(&all, members, params.k, params.iterations, seed)
                })
                .collect();
            let mut next = Vec::new();
            for ((parent, _), clusters) in frontier.iter().zip(clustered) {
                for (centre, members) in clusters {
                    let id = nodes.len() as u32;
                    nodes.push(Node { descriptor: centre, children: Vec::new(), word: None });
                    nodes[*parent as usize].children.push(id);
                    if members.len() > 1 && level + 1 < params.levels {
                        next.push((id, members));
                    }
                }
            }
            frontier = next;
        }
        let mut voc = Vocabulary::from_nodes(params.k, params.levels, nodes, None);
        // Inverse document frequency over the training images.
        let mut docs = vec![0u32; voc.n_words()];
        for img in images {
            let mut seen: Vec<u32> = img.iter().map(|d| voc.word_of(d).0).collect();
            seen.sort_unstable();
            seen.dedup();
            for w in seen {
                docs[w as usize] += 1;
            }
        }
        let n = images.len().max(1) as f32;
        voc.idf = docs.iter().map(|&c| if c == 0 { 0.0 } else { (n / c as f32).ln() }).collect();
        voc
    }

    fn from_nodes(k: usize, levels: usize, mut nodes: Vec<Node>, idf: Option<Vec<f32>>) -> Vocabulary {
        let mut word_nodes = Vec::new();
        for (i, n) in nodes.iter_mut().enumerate().skip(1) {
            if n.children.is_empty() {
                n.word = Some(word_nodes.len() as u32);
                word_nodes.push(i as u32);
            }
        }
        let idf = idf.unwrap_or_else(|| vec![1.0; word_nodes.len()]);
        Vocabulary { k, levels, nodes, word_nodes, idf }
    }

    /// Descends the tree greedily (nearest child by Hamming distance at each level): the word and
    /// the node passed at depth `direct_level` (1 = children of the root).
    fn word_of_at(&self, d: &Descriptor, direct_level: usize) -> (u32, u32) {
        let (mut node, mut depth, mut at_level) = (0usize, 0usize, 0u32);
        loop {
            let n = &self.nodes[node];
            if let Some(w) = n.word {
                return (w, if depth < direct_level { node as u32 } else { at_level });
            }
            let best = n
                .children
                .iter()
                .min_by_key(|&&c| hamming(d, &self.nodes[c as usize].descriptor))
                .copied()
                .unwrap_or(0);
            if best == 0 {
                // Only a degenerate (childless) root: no words.
                return (0, 0);
            }
            node = best as usize;
            depth += 1;
            if depth == direct_level {
                at_level = node as u32;
            }
        }
    }

    fn word_of(&self, d: &Descriptor) -> (u32, u32) {
        self.word_of_at(d, 1)
    }

    /// The tf-idf BoW vector of an image (L1-normalised) and its direct index at `direct_level`.
    pub fn transform(&self, descriptors: &[Descriptor], direct_level: usize) -> (BowVector, FeatureVector) {
        let mut bow = BowVector::new();
        let mut feat = FeatureVector::new();
        if self.word_nodes.is_empty() {
            return (bow, feat);
        }
        for (i, d) in descriptors.iter().enumerate() {
            let (w, node) = self.word_of_at(d, direct_level);
            let weight = self.idf[w as usize];
            if weight > 0.0 {
                *bow.entry(w).or_default() += weight;
            }
            feat.entry(node).or_default().push(i);
        }
        let sum: f32 = bow.values().sum();
        if sum > 0.0 {
            bow.values_mut().for_each(|v| *v /= sum);
        }
        (bow, feat)
    }

    /// Writes the vocabulary in the format of the module docs, atomically.
    pub fn save(&self, path: &Path) -> Result<(), SlamError> {
        matmap_data::fsutil::write_atomic(path, &self.to_bytes())?;
        Ok(())
    }

    /// The SHA-256 of the vocabulary's file bytes: its identity, which saved SLAM maps record.
    pub fn digest(&self) -> [u8; 32] {
        use sha2::Digest;
        sha2::Sha256::digest(self.to_bytes()).into()
    }

    /// The file format of the module docs.
    pub fn to_bytes(&self) -> Vec<u8> {
        let mut out = Vec::with_capacity(24 + self.nodes.len() * 40);
        out.extend_from_slice(MAGIC);
        for v in [VERSION, self.k as u32, self.levels as u32, self.nodes.len() as u32] {
            out.extend_from_slice(&v.to_le_bytes());
        }
        let mut parent = vec![0u32; self.nodes.len()];
        for (i, n) in self.nodes.iter().enumerate() {
            for &c in &n.children {
                parent[c as usize] = i as u32;
            }
        }
        for (i, n) in self.nodes.iter().enumerate().skip(1) {
            out.extend_from_slice(&parent[i].to_le_bytes());
            for w in n.descriptor {
                out.extend_from_slice(&w.to_le_bytes());
            }
            let idf = n.word.map_or(0.0, |w| self.idf[w as usize]);
            out.extend_from_slice(&idf.to_le_bytes());
        }
        out
    }

    pub fn load(path: &Path) -> Result<Vocabulary, SlamError> {
        let bytes =
            std::fs::read(path).map_err(|e| SlamError::Vocabulary(path.to_path_buf(), e.to_string()))?;
        Self::from_bytes(&bytes).map_err(|m| SlamError::Vocabulary(path.to_path_buf(), m))
    }

    /// Parses the file format; the message says what is wrong.
    pub fn from_bytes(b: &[u8]) -> Result<Vocabulary, String> {
        if b.len() < 24 || &b[..8] != MAGIC {
            return Err("not a matmap vocabulary (bad magic)".into());
        }
        let u32_at = |o: usize| u32::from_le_bytes(b[o..o + 4].try_into().expect("4 bytes"));
        let (version, k, levels, n) = (u32_at(8), u32_at(12), u32_at(16), u32_at(20) as usize);
        if version != VERSION {
            return Err(format!("vocabulary version {version}, this build reads {VERSION}"));
        }
        if n == 0 || b.len() != 24 + (n - 1) * 40 {
            return Err(format!("{} bytes do not hold {n} nodes", b.len()));
        }
        let mut nodes = vec![Node { descriptor: [0; 4], children: Vec::new(), word: None }];
        let mut idf_by_node = vec![0f32];
        for i in 1..n {
            let o = 24 + (i - 1) * 40;
            let parent = u32_at(o) as usize;
            if parent >= i {
                return Err(format!("node {i}: parent {parent} does not precede it"));
            }
            let mut d = [0u64; 4];
            for (j, w) in d.iter_mut().enumerate() {
                *w = u64::from_le_bytes(b[o + 4 + 8 * j..o + 12 + 8 * j].try_into().expect("8 bytes"));
            }
            let idf = f32::from_le_bytes(b[o + 36..o + 40].try_into().expect("4 bytes"));
            if !idf.is_finite() || idf < 0.0 {
                return Err(format!("node {i}: weight {idf}"));
            }
            idf_by_node.push(idf);
            nodes.push(Node { descriptor: d, children: Vec::new(), word: None });
            nodes[parent].children.push(i as u32);
        }
        let mut voc = Vocabulary::from_nodes(k as usize, levels as usize, nodes, None);
        voc.idf = voc.word_nodes.iter().map(|&nd| idf_by_node[nd as usize]).collect();
        Ok(voc)
    }
}

/// The L1 score of two L1-normalised BoW vectors: `1 − ½‖v − w‖₁ = Σ min(v_i, w_i)`, in [0, 1].
pub fn score(a: &BowVector, b: &BowVector) -> f32 {
    let (small, large) = if a.len() <= b.len() { (a, b) } else { (b, a) };
    small.iter().filter_map(|(w, &x)| large.get(w).map(|&y| x.min(y))).sum()
}

/// Bitwise majority of a set of descriptors (the k-majority centre).
fn majority(all: &[Descriptor], members: &[usize]) -> Descriptor {
    let mut counts = [0u32; 256];
    for &m in members {
        let d = &all[m];
        for (bit, c) in counts.iter_mut().enumerate() {
            *c += ((d[bit / 64] >> (bit % 64)) & 1) as u32;
        }
    }
    let mut out = [0u64; 4];
    let half = members.len() as u32;
    for (bit, &c) in counts.iter().enumerate() {
        if 2 * c > half {
            out[bit / 64] |= 1u64 << (bit % 64);
        }
    }
    out
}

/// Clusters `members` into at most `k` groups: k-means++ seeds, then k-majority iterations.
/// At most `k` members become one cluster each (DBoW2 does the same).
fn k_majority(
    all: &[Descriptor],
    members: &[usize],
    k: usize,
    iterations: usize,
    seed: u64,
) -> Vec<(Descriptor, Vec<usize>)> {
    if members.len() <= k {
        return members.iter().map(|&m| (all[m], vec![m])).collect();
    }
    let mut rng = XorShift::new(seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) ^ 0x5EED);
    let mut centres = vec![all[members[rng.below(members.len())]]];
    let mut dist: Vec<f64> = members.iter().map(|&m| hamming(&all[m], &centres[0]) as f64).collect();
    while centres.len() < k {
        let total: f64 = dist.iter().map(|d| d * d).sum();
        if total <= 0.0 {
            break;
        }
        let mut r = rng.below(1 << 30) as f64 / (1u64 << 30) as f64 * total;
        let mut pick = members.len() - 1;
        for (i, d) in dist.iter().enumerate() {
            r -= d * d;
            if r <= 0.0 {
                pick = i;
                break;
            }
        }
        let c = all[members[pick]];
        centres.push(c);
        for (d, &m) in dist.iter_mut().zip(members) {
            *d = d.min(hamming(&all[m], &c) as f64);
        }
    }
    let mut assign = vec![usize::MAX; members.len()];
    for _ in 0..iterations.max(1) {
        let mut changed = false;
        for (a, &m) in assign.iter_mut().zip(members) {
            let best = (0..centres.len()).min_by_key(|&c| (hamming(&all[m], &centres[c]), c)).expect("k ≥ 1");
            changed |= *a != best;
            *a = best;
        }
        let mut groups = vec![Vec::new(); centres.len()];
        for (&a, &m) in assign.iter().zip(members) {
            groups[a].push(m);
        }
        for (c, g) in centres.iter_mut().zip(&groups) {
            if !g.is_empty() {
                *c = majority(all, g);
            }
        }
        if !changed {
            break;
        }
    }
    let mut groups = vec![Vec::new(); centres.len()];
    for (&a, &m) in assign.iter().zip(members) {
        groups[a].push(m);
    }
    centres.into_iter().zip(groups).filter(|(_, g)| !g.is_empty()).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Descriptors around `n_centres` random prototypes, each with a few bits flipped.
    fn clustered(n_centres: usize, per: usize, seed: u64) -> Vec<Descriptor> {
        let mut rng = XorShift::new(seed + 1);
        let mut word = || (rng.below(1 << 32) as u64) << 32 | rng.below(1 << 32) as u64;
        let protos: Vec<Descriptor> = (0..n_centres).map(|_| std::array::from_fn(|_| word())).collect();
        let mut rng = XorShift::new(seed + 7);
        let mut out = Vec::new();
        for p in &protos {
            for _ in 0..per {
                let mut d = *p;
                for _ in 0..8 {
                    let bit = rng.below(256);
                    d[bit / 64] ^= 1 << (bit % 64);
                }
                out.push(d);
            }
        }
        out
    }

    #[test]
    fn majority_is_bitwise() {
        let all = vec![[0b011, 0, 0, 0], [0b001, 0, 0, 0], [0b101, 0, 0, u64::MAX]];
        assert_eq!(majority(&all, &[0, 1, 2]), [0b001, 0, 0, 0]);
    }

    #[test]
    fn same_image_scores_one_and_different_images_less() {
        let descs = clustered(64, 20, 1);
        let images: Vec<Vec<Descriptor>> = descs.chunks(40).map(|c| c.to_vec()).collect();
        let voc = Vocabulary::train(&images, &VocabularyParams { k: 4, levels: 3, iterations: 10, seed: 3 });
        assert!(voc.n_words() > 16 && voc.n_words() <= 64, "{} words", voc.n_words());
        let (a, _) = voc.transform(&images[0], 1);
        let (b, _) = voc.transform(&images[10], 1);
        assert!((score(&a, &a) - 1.0).abs() < 1e-5);
        assert!((a.values().sum::<f32>() - 1.0).abs() < 1e-5);
        // Images 0 and 10 hold different prototypes: few shared words.
        assert!(score(&a, &b) < 0.3, "{}", score(&a, &b));
        // A noisy copy of image 0 still maps mostly to its words.
        let noisy: Vec<Descriptor> = images[0].iter().map(|d| [d[0] ^ 1, d[1], d[2] ^ 4, d[3]]).collect();
        let (c, _) = voc.transform(&noisy, 1);
        assert!(score(&a, &c) > 0.7, "{}", score(&a, &c));
    }

    #[test]
    fn direct_index_groups_every_feature() {
        let descs = clustered(30, 10, 2);
        let voc = Vocabulary::train(
            std::slice::from_ref(&descs),
            &VocabularyParams { k: 3, levels: 3, iterations: 5, seed: 0 },
        );
        let (_, feat) = voc.transform(&descs, 2);
        let mut all: Vec<usize> = feat.values().flatten().copied().collect();
        all.sort_unstable();
        assert_eq!(all, (0..descs.len()).collect::<Vec<_>>());
        assert!(feat.len() > 1 && feat.len() <= 9);
    }

    #[test]
    fn file_round_trip_and_bad_files() {
        let descs = clustered(20, 10, 4);
        let images: Vec<Vec<Descriptor>> = descs.chunks(25).map(|c| c.to_vec()).collect();
        let voc = Vocabulary::train(&images, &VocabularyParams { k: 3, levels: 3, iterations: 5, seed: 1 });
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("voc.bin");
        voc.save(&p).unwrap();
        let back = Vocabulary::load(&p).unwrap();
        assert_eq!(back, voc);
        let bytes = std::fs::read(&p).unwrap();
        std::fs::write(&p, &bytes[..bytes.len() - 3]).unwrap();
        let e = Vocabulary::load(&p).unwrap_err().to_string();
        assert!(e.contains("voc.bin") && e.contains("nodes"), "{e}");
        std::fs::write(&p, b"hello").unwrap();
        assert!(Vocabulary::load(&p).unwrap_err().to_string().contains("magic"));
    }
}
