//! Fused geometry (docs/mapping.md, "Fused geometry"): a truncated signed distance field over
//! hashed blocks of voxels, integrated from the keyframes' points, whose zero-level surface is the
//! map's geometry instead of the raw back-projected points.
//!
//! Interpretation after KinectFusion (Newcombe et al. 2011) and voxblox (Oleynikova et al. 2017):
//! every point `p` seen from camera centre `c` reaches the voxels its ray crosses from
//! `free_space + τ` in front of `p` to `τ` behind it (exact voxel traversal, Amanatides and Woo
//! 1987), with the projective signed distance `d = |p − c| − (x − c)·r̂` of the voxel centre `x`,
//! clamped to `[−τ, τ]` (the part in front clamps to `+τ` and carves free space, so a flying
//! pixel seen once is outvoted by the views that looked through it). A keyframe contributes to a
//! voxel once, the mean `d` (and colour) of its rays through it with weight 1, so weights count
//! the keyframes that saw a voxel (as Open3D's and KinectFusion's per-frame weights do). The
//! voxels within one voxel of `p` along the ray get the point's label vote. A voxel stores the
//! sums `Σw·d`, `Σw` and `Σw·rgb`, so a keyframe can be taken out again exactly (up to rounding)
//! when SLAM corrects its pose and re-integrated at the new one.
//!
//! The surface is extracted where the distance changes sign between two axis neighbours that both
//! have weight of at least `min_weight` and lie within the band: one point per such edge, placed
//! by linear interpolation of the distances, with the interpolated colour and the votes of the
//! voxel nearer the crossing. Blocks touched since the last extraction, and their lower
//! neighbours (whose edges reach into them), are extracted again.

use rayon::prelude::*;

use super::cloud::CellVotes;
use super::config::TsdfConfig;
use super::voxel::{FastMap, FastSet, VoxelKey};

/// Voxels per block side.
const SIDE: i32 = 8;
const VOXELS: usize = (SIDE * SIDE * SIDE) as usize;

/// One block of `SIDE³` voxels.
#[derive(Debug, Clone)]
struct Block {
    /// Σ w·d (metres), Σ w and Σ w·rgb per voxel.
    wd: Vec<f32>,
    w: Vec<f32>,
    wrgb: Vec<[f32; 3]>,
    /// Label votes of the voxels that hold points.
    votes: FastMap<u16, CellVotes>,
}

impl Block {
    fn new() -> Self {
        Block {
            wd: vec![0.0; VOXELS],
            w: vec![0.0; VOXELS],
            wrgb: vec![[0.0; 3]; VOXELS],
            votes: FastMap::default(),
        }
    }
}

/// One keyframe's rays through one voxel.
#[derive(Debug, Default)]
struct Local {
    d: f32,
    n: f32,
    rgb: [f32; 3],
    labels: Vec<u32>,
}

/// A surface point extracted from the field.
#[derive(Debug, Clone, PartialEq)]
pub struct SurfacePoint {
    pub p: [f32; 3],
    pub colour: [u8; 3],
    pub votes: CellVotes,
}

/// The field.
#[derive(Debug, Clone)]
pub struct Tsdf {
    pub voxel: f32,
    pub truncation: f32,
    pub min_weight: f32,
    pub free_space: f32,
    blocks: FastMap<VoxelKey, Block>,
    /// Blocks changed since the last [`Tsdf::extract_dirty`].
    dirty: FastSet<VoxelKey>,
}

fn block_of(v: VoxelKey) -> (VoxelKey, usize) {
    let b = v.map(|x| x.div_euclid(SIDE));
    let l = v.map(|x| x.rem_euclid(SIDE));
    (b, (l[0] + SIDE * (l[1] + SIDE * l[2])) as usize)
}

impl Tsdf {
    pub fn new(cfg: &TsdfConfig) -> Self {
        Tsdf {
            voxel: cfg.voxel,
            truncation: cfg.truncation,
            min_weight: cfg.min_weight,
            free_space: cfg.free_space,
            blocks: FastMap::default(),
            dirty: FastSet::default(),
        }
    }

    /// Number of allocated blocks (memory: about 10 KiB each).
    pub fn blocks(&self) -> usize {
        self.blocks.len()
    }

    /// Integrates (`sign` = 1) or takes back (`sign` = −1) one keyframe: its points `points`
    /// (map frame) seen from `origin`, with colours and labels (`labels` empty: no votes).
    pub fn integrate(
        &mut self,
        origin: [f32; 3],
        points: &[[f32; 3]],
        colours: &[[u8; 3]],
        labels: &[u32],
        sign: f32,
    ) {
        let (tau, voxel, free) = (self.truncation, self.voxel, self.free_space);
        // The keyframe's own contribution per voxel first: the mean of its rays' distances, so
        // that the field's weight counts keyframes, not rays.
        let mut local: FastMap<VoxelKey, Local> = FastMap::default();
        let mut order: Vec<VoxelKey> = Vec::new();
        for (i, p) in points.iter().enumerate() {
            let ray = [p[0] - origin[0], p[1] - origin[1], p[2] - origin[2]];
            let range = (ray[0] * ray[0] + ray[1] * ray[1] + ray[2] * ray[2]).sqrt();
            if range.is_nan() || range <= tau {
                continue;
            }
            let dir = ray.map(|x| x / range);
            let front = (tau + free).min(range);
            let start: [f32; 3] = std::array::from_fn(|k| p[k] - dir[k] * front);
            let end: [f32; 3] = std::array::from_fn(|k| p[k] + dir[k] * tau);
            let label = labels.get(i).copied();
            let colour = colours[i].map(|c| c as f32);
            traverse(start, end, voxel, |v| {
                let centre: [f32; 3] = std::array::from_fn(|k| (v[k] as f32 + 0.5) * voxel);
                let along: f32 = (0..3).map(|k| (centre[k] - origin[k]) * dir[k]).sum();
                let d = range - along;
                let e = local.entry(v).or_insert_with(|| {
                    order.push(v);
                    Local::default()
                });
                e.d += d.clamp(-tau, tau);
                e.n += 1.0;
                for (acc, c) in e.rgb.iter_mut().zip(colour) {
                    *acc += c;
                }
                // The voxels within one voxel of the point along its ray hold its surface: they
                // get its label vote.
                if let Some(l) = label
                    && d.abs() <= voxel
                {
                    e.labels.push(l);
                }
            });
        }
        let mut touched: Option<VoxelKey> = None;
        for v in order {
            let e = &local[&v];
            let (b, at) = block_of(v);
            if touched != Some(b) {
                self.dirty.insert(b);
                touched = Some(b);
            }
            let block = self.blocks.entry(b).or_insert_with(Block::new);
            block.wd[at] += sign * e.d / e.n;
            block.w[at] += sign;
            for k in 0..3 {
                block.wrgb[at][k] += sign * e.rgb[k] / e.n;
            }
            if !e.labels.is_empty() {
                let votes = block.votes.entry(at as u16).or_default();
                for &l in &e.labels {
                    if sign > 0.0 {
                        votes.add(l);
                    } else {
                        votes.remove(l);
                    }
                }
                if votes.is_empty() {
                    block.votes.remove(&(at as u16));
                }
            }
        }
    }

    /// The blocks to extract again after the changes since the last call, sorted: the changed
    /// ones and their lower neighbours. Clears the change set.
    pub fn take_dirty(&mut self) -> Vec<VoxelKey> {
        let mut out: FastSet<VoxelKey> = FastSet::default();
        for b in self.dirty.drain() {
            for dz in -1..=0 {
                for dy in -1..=0 {
                    for dx in -1..=0 {
                        out.insert([b[0] + dx, b[1] + dy, b[2] + dz]);
                    }
                }
            }
        }
        let mut v: Vec<VoxelKey> = out.into_iter().collect();
        v.sort_unstable();
        v
    }

    /// Marks every block for extraction (a full rebuild).
    pub fn mark_all(&mut self) {
        self.dirty.extend(self.blocks.keys().copied());
    }

    fn sample(&self, v: VoxelKey) -> Option<(f32, f32, &Block, usize)> {
        let (b, at) = block_of(v);
        let block = self.blocks.get(&b)?;
        let w = block.w[at];
        // Taken-back keyframes leave rounding residue, not weight.
        (w >= self.min_weight.max(0.5)).then(|| (block.wd[at] / w, w, block, at))
    }

    /// The surface points of block `b`: one per sign change along +x, +y, +z from its voxels.
    pub fn extract(&self, b: VoxelKey) -> Vec<SurfacePoint> {
        let mut out = Vec::new();
        if !self.blocks.contains_key(&b) {
            return out;
        }
        let tau = self.truncation * 0.999;
        for lz in 0..SIDE {
            for ly in 0..SIDE {
                for lx in 0..SIDE {
                    let v = [b[0] * SIDE + lx, b[1] * SIDE + ly, b[2] * SIDE + lz];
                    let Some((d0, _, b0, a0)) = self.sample(v) else { continue };
                    if d0.abs() >= tau {
                        continue;
                    }
                    for axis in 0..3 {
                        let mut n = v;
                        n[axis] += 1;
                        let Some((d1, _, b1, a1)) = self.sample(n) else { continue };
                        if d1.abs() >= tau || (d0 > 0.0) == (d1 > 0.0) {
                            continue;
                        }
                        let t = d0 / (d0 - d1);
                        let p: [f32; 3] = std::array::from_fn(|k| {
                            let base = (v[k] as f32 + 0.5) * self.voxel;
                            if k == axis { base + t * self.voxel } else { base }
                        });
                        let c0 = b0.wrgb[a0].map(|x| x / b0.w[a0]);
                        let c1 = b1.wrgb[a1].map(|x| x / b1.w[a1]);
                        let colour = std::array::from_fn(|k| {
                            (c0[k] + t * (c1[k] - c0[k])).round().clamp(0.0, 255.0) as u8
                        });
                        let (near, at) = if t <= 0.5 { (b0, a0) } else { (b1, a1) };
                        let votes = near.votes.get(&(at as u16)).cloned().unwrap_or_default();
                        out.push(SurfacePoint { p, colour, votes });
                    }
                }
            }
        }
        out
    }

    /// [`Tsdf::extract`] of every block in `blocks`, in parallel.
    pub fn extract_blocks(&self, blocks: &[VoxelKey]) -> Vec<Vec<SurfacePoint>> {
        blocks.par_iter().map(|b| self.extract(*b)).collect()
    }
}

/// Calls `visit` for every voxel (of size `voxel`) the segment `a → b` crosses, in order
/// (Amanatides and Woo's traversal).
pub fn traverse(a: [f32; 3], b: [f32; 3], voxel: f32, mut visit: impl FnMut(VoxelKey)) {
    let mut v: VoxelKey = a.map(|x| (x / voxel).floor() as i32);
    let end: VoxelKey = b.map(|x| (x / voxel).floor() as i32);
    let d: [f32; 3] = std::array::from_fn(|k| b[k] - a[k]);
    let mut step = [0i32; 3];
    let mut t_max = [f32::INFINITY; 3];
    let mut t_delta = [f32::INFINITY; 3];
    for k in 0..3 {
        if d[k] > 0.0 {
            step[k] = 1;
            t_max[k] = (((v[k] + 1) as f32) * voxel - a[k]) / d[k];
            t_delta[k] = voxel / d[k];
        } else if d[k] < 0.0 {
            step[k] = -1;
            t_max[k] = ((v[k] as f32) * voxel - a[k]) / d[k];
            t_delta[k] = -voxel / d[k];
        }
    }
    let limit: i32 = (0..3).map(|k| (end[k] - v[k]).abs()).sum::<i32>() + 1;
    for _ in 0..limit {
        visit(v);
        if v == end {
            return;
        }
        let k = if t_max[0] < t_max[1] {
            if t_max[0] < t_max[2] { 0 } else { 2 }
        } else if t_max[1] < t_max[2] {
            1
        } else {
            2
        };
        if t_max[k] > 1.0 {
            return;
        }
        v[k] += step[k];
        t_max[k] += t_delta[k];
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cfg() -> TsdfConfig {
        TsdfConfig { voxel: 0.02, truncation: 0.06, min_weight: 0.0, free_space: 0.06 }
    }

    #[test]
    fn traversal_visits_each_crossed_voxel_once_in_order() {
        let mut seen = Vec::new();
        traverse([0.01, 0.01, 0.01], [0.09, 0.03, 0.01], 0.02, |v| seen.push(v));
        assert_eq!(seen.first(), Some(&[0, 0, 0]));
        assert_eq!(seen.last(), Some(&[4, 1, 0]));
        for w in seen.windows(2) {
            let l1: i32 = (0..3).map(|k| (w[1][k] - w[0][k]).abs()).sum();
            assert_eq!(l1, 1, "{seen:?}");
        }
        let mut back = Vec::new();
        traverse([0.09, 0.03, 0.01], [0.01, 0.01, 0.01], 0.02, |v| back.push(v));
        assert_eq!(back.first(), Some(&[4, 1, 0]));
        assert_eq!(back.last(), Some(&[0, 0, 0]));
    }

    /// A noisy wall at z = 1 seen from the origin: the fused surface is thinner and closer to the
    /// true plane than the raw points, and taking the points out again empties the field.
    #[test]
    fn fuses_a_noisy_plane_onto_its_true_depth_and_takes_it_back() {
        let mut tsdf = Tsdf::new(&cfg());
        let mut state = 12345u64;
        let mut noise = || {
            state = state.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            ((state >> 33) as f32 / (1u64 << 31) as f32 - 0.5) * 0.03
        };
        let mut points = Vec::new();
        for i in 0..60 {
            for j in 0..60 {
                let (x, y) = (-0.3 + i as f32 * 0.01, -0.3 + j as f32 * 0.01);
                for _ in 0..3 {
                    let z = 1.0 + noise();
                    points.push([x * z, y * z, z]);
                }
            }
        }
        let colours = vec![[100, 150, 200]; points.len()];
        let labels = vec![3u32; points.len()];
        tsdf.integrate([0.0; 3], &points, &colours, &labels, 1.0);
        let dirty = tsdf.take_dirty();
        let surface: Vec<SurfacePoint> = tsdf.extract_blocks(&dirty).into_iter().flatten().collect();
        assert!(surface.len() > 500, "{} surface points", surface.len());
        let central: Vec<&SurfacePoint> =
            surface.iter().filter(|s| s.p[0].abs() < 0.2 && s.p[1].abs() < 0.2).collect();
        let mean_err = central.iter().map(|s| (s.p[2] - 1.0).abs()).sum::<f32>() / central.len() as f32;
        let raw_err = points.iter().map(|p| (p[2] - 1.0).abs()).sum::<f32>() / points.len() as f32;
        assert!(mean_err < 0.5 * raw_err, "fused {mean_err} m vs raw {raw_err} m");
        assert!(central.iter().all(|s| s.colour == [100, 150, 200]));
        assert!(central.iter().any(|s| s.votes.objects == vec![(3, s.votes.objects[0].1)]));
        tsdf.integrate([0.0; 3], &points, &colours, &labels, -1.0);
        let dirty = tsdf.take_dirty();
        assert!(tsdf.extract_blocks(&dirty).iter().all(|b| b.is_empty()));
        assert!(tsdf.blocks.values().all(|b| b.w.iter().all(|w| w.abs() < 1e-2) && b.votes.is_empty()));
    }
}
