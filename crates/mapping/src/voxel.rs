//! Sparse voxel grids keyed by integer voxel index (hash map, no bounds: rooms grow as the robot
//! explores).

use std::collections::{HashMap, HashSet};
use std::hash::{BuildHasherDefault, Hasher};

pub type VoxelKey = [i32; 3];

/// A fast hasher for the mapper's integer keys (voxel keys, indices): multiply-rotate over 32-bit
/// words, as rustc's Fx hash. The keys come from our own geometry, so hash flooding is no concern,
/// and SipHash dominated the per-keyframe update.
#[derive(Debug, Default, Clone, Copy)]
pub struct KeyHasher(u64);

impl KeyHasher {
    #[inline]
    fn add(&mut self, x: u64) {
        self.0 = (self.0.rotate_left(5) ^ x).wrapping_mul(0x51_7c_c1_b7_27_22_0a_95);
    }
}

impl Hasher for KeyHasher {
    #[inline]
    fn finish(&self) -> u64 {
        self.0
    }
    #[inline]
    fn write(&mut self, bytes: &[u8]) {
        let mut chunks = bytes.chunks_exact(4);
        for c in &mut chunks {
            self.add(u32::from_le_bytes([c[0], c[1], c[2], c[3]]) as u64);
        }
        for &b in chunks.remainder() {
            self.add(b as u64);
        }
    }
    #[inline]
    fn write_u32(&mut self, i: u32) {
        self.add(i as u64);
    }
    #[inline]
    fn write_i32(&mut self, i: i32) {
        self.add(i as u32 as u64);
    }
    #[inline]
    fn write_u64(&mut self, i: u64) {
        self.add(i);
    }
    #[inline]
    fn write_usize(&mut self, i: usize) {
        self.add(i as u64);
    }
}

/// Hash map and set with [`KeyHasher`].
pub type FastMap<K, V> = HashMap<K, V, BuildHasherDefault<KeyHasher>>;
pub type FastSet<K> = HashSet<K, BuildHasherDefault<KeyHasher>>;

/// A set of small indices (voxels) that empties in O(1): each index holds the epoch it was last
/// added in, so deduplicating a dirty region costs the region, not a sort or a pass over the map.
#[derive(Debug, Clone, Default)]
pub struct Marks {
    stamp: Vec<u32>,
    epoch: u32,
}

impl Marks {
    /// Empties the set and makes room for indices below `n`.
    pub fn clear(&mut self, n: usize) {
        self.stamp.resize(n, 0);
        self.epoch = self.epoch.wrapping_add(1);
        if self.epoch == 0 {
            self.stamp.fill(0);
            self.epoch = 1;
        }
    }
    /// Adds `i`; true when it was not in the set.
    pub fn insert(&mut self, i: usize) -> bool {
        let fresh = self.stamp[i] != self.epoch;
        self.stamp[i] = self.epoch;
        fresh
    }
}

pub fn key_of(p: [f32; 3], size: f32) -> VoxelKey {
    std::array::from_fn(|k| (p[k] / size).floor() as i32)
}

pub fn centre_of(key: VoxelKey, size: f32) -> [f32; 3] {
    std::array::from_fn(|k| (key[k] as f32 + 0.5) * size)
}

/// Neighbour offsets for 6-, 18- or 26-connectivity.
pub fn neighbour_offsets(connectivity: u8) -> Vec<[i32; 3]> {
    let mut out = Vec::new();
    for dz in -1i32..=1 {
        for dy in -1i32..=1 {
            for dx in -1i32..=1 {
                let l1 = dx.abs() + dy.abs() + dz.abs();
                let keep = match connectivity {
                    6 => l1 == 1,
                    18 => l1 == 1 || l1 == 2,
                    _ => l1 >= 1,
                };
                if keep {
                    out.push([dx, dy, dz]);
                }
            }
        }
    }
    out
}

/// A running average of points falling in one voxel of the dense map.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct PointAccumulator {
    pub sum: [f64; 3],
    pub rgb: [u64; 3],
    pub count: u32,
}

impl PointAccumulator {
    pub fn add(&mut self, p: [f32; 3], c: [u8; 3]) {
        for k in 0..3 {
            self.sum[k] += p[k] as f64;
            self.rgb[k] += c[k] as u64;
        }
        self.count += 1;
    }
    /// Takes back one `add` (a keyframe whose pose SLAM corrected moves its points elsewhere).
    pub fn remove(&mut self, p: [f32; 3], c: [u8; 3]) {
        for k in 0..3 {
            self.sum[k] -= p[k] as f64;
            self.rgb[k] = self.rgb[k].saturating_sub(c[k] as u64);
        }
        self.count = self.count.saturating_sub(1);
    }
    /// Adds every point of `other`.
    pub fn merge(&mut self, other: &PointAccumulator) {
        for k in 0..3 {
            self.sum[k] += other.sum[k];
            self.rgb[k] += other.rgb[k];
        }
        self.count += other.count;
    }
    pub fn mean(&self) -> [f32; 3] {
        std::array::from_fn(|k| (self.sum[k] / self.count.max(1) as f64) as f32)
    }
    pub fn colour(&self) -> [u8; 3] {
        std::array::from_fn(|k| (self.rgb[k] / self.count.max(1) as u64) as u8)
    }
}

/// The dense coloured map: one averaged point per `size` voxel (voxel filter).
#[derive(Debug, Clone, Default)]
pub struct PointGrid {
    pub size: f32,
    pub cells: FastMap<VoxelKey, PointAccumulator>,
}

impl PointGrid {
    pub fn new(size: f32) -> Self {
        PointGrid { size, cells: FastMap::default() }
    }
    /// Adds a point; returns the key of the cell it fell in.
    pub fn insert(&mut self, p: [f32; 3], c: [u8; 3]) -> VoxelKey {
        let key = key_of(p, self.size);
        self.cells.entry(key).or_default().add(p, c);
        key
    }
    /// Removes a point added before with the same position and colour; a cell left without
    /// points disappears. Returns the cell's key.
    pub fn remove(&mut self, p: [f32; 3], c: [u8; 3]) -> VoxelKey {
        let key = key_of(p, self.size);
        if let Some(cell) = self.cells.get_mut(&key) {
            cell.remove(p, c);
            if cell.count == 0 {
                self.cells.remove(&key);
            }
        }
        key
    }
    /// Cell keys in a deterministic (sorted) order: the order of [`PointGrid::points`].
    pub fn sorted_keys(&self) -> Vec<VoxelKey> {
        let mut keys: Vec<VoxelKey> = self.cells.keys().copied().collect();
        keys.sort();
        keys
    }
    pub fn len(&self) -> usize {
        self.cells.len()
    }
    pub fn is_empty(&self) -> bool {
        self.cells.is_empty()
    }
    /// Points and colours in a deterministic order (sorted by voxel key).
    pub fn points(&self) -> (Vec<[f32; 3]>, Vec<[u8; 3]>) {
        self.sorted_keys().iter().map(|k| (self.cells[k].mean(), self.cells[k].colour())).unzip()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn offsets_and_keys() {
        assert_eq!(neighbour_offsets(6).len(), 6);
        assert_eq!(neighbour_offsets(18).len(), 18);
        assert_eq!(neighbour_offsets(26).len(), 26);
        assert_eq!(key_of([-0.01, 0.0, 0.049], 0.05), [-1, 0, 0]);
        let c = centre_of([-1, 0, 2], 0.05);
        assert!((c[0] + 0.025).abs() < 1e-6 && (c[2] - 0.125).abs() < 1e-6);
        let mut g = PointGrid::new(0.1);
        g.insert([0.01, 0.01, 0.01], [10, 20, 30]);
        g.insert([0.03, 0.01, 0.01], [30, 40, 50]);
        g.insert([0.5, 0.0, 0.0], [0, 0, 0]);
        assert_eq!(g.len(), 2);
        let (p, c) = g.points();
        assert!((p[0][0] - 0.02).abs() < 1e-6);
        assert_eq!(c[0], [20, 30, 40]);
    }

    #[test]
    fn marks_deduplicate_and_empty_per_epoch() {
        let mut m = Marks::default();
        m.clear(4);
        assert!(m.insert(2));
        assert!(!m.insert(2));
        assert!(m.insert(3));
        m.clear(6);
        assert!(m.insert(2), "a new epoch starts empty");
        assert!(m.insert(5));
        assert!(!m.insert(5));
    }
}
