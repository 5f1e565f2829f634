//! MSCC, multi-scale connected components, and the label propagation that follows it (paper
//! §III-D, steps 1–4 and `Seg = merge(Seg(s_1), …, Seg(s_n))`).
//!
//! The paper cites an MSCC paper that we could not find, so this is our definition, with every
//! parameter in `[mscc]` of the mapping config:
//!
//! For each scale s_i (block size, coarse to fine), over the occupied voxels of V:
//! 1. every voxel belongs to the block `floor(centre / s_i)`;
//! 2. inside each block, neighbouring voxels (6/18/26-connectivity) are joined when they are
//!    *similar* — mean colours closer than `colour_threshold` and normals within
//!    `normal_threshold_deg` (sign-free) — and *compatible*: they carry the same VOXM label (the
//!    same object, or both none), so two detected objects never merge; voxels of the same object
//!    need only one of the two similarities, so textured and curved objects stay whole;
//! 3. across adjacent blocks, components are merged when their *component* means are similar and
//!    their labels compatible (one pass on the statistics before merging, so the result does not
//!    depend on visiting order);
//! 4. components are numbered.
//!
//! `merge` refines the coarsest segmentation by each finer one in turn: every finer segment joins
//! the coarser segment holding the majority of its voxels, so coarse scales decide the grouping of
//! large surfaces and fine scales move the boundaries.
//!
//! Propagation ("each cluster takes the material of its closest box"): an object keeps one main
//! cluster — the one holding its anchor voxel M(b), else its largest; other clusters carrying its
//! label are box background (table under a mug, wall behind a monitor) and lose it. Small unlabelled
//! clusters adjacent and similar to an object's main cluster are absorbed into it (the object parts
//! outside a tight box).

use std::collections::HashMap;

use super::config::MsccConfig;
use super::voxel::neighbour_offsets;
use super::voxm::VoxelMap;

struct Dsu(Vec<usize>);

impl Dsu {
    fn new(n: usize) -> Self {
        Dsu((0..n).collect())
    }
    fn find(&mut self, mut x: usize) -> usize {
        while self.0[x] != x {
            self.0[x] = self.0[self.0[x]];
            x = self.0[x];
        }
        x
    }
    fn union(&mut self, a: usize, b: usize) {
        let (a, b) = (self.find(a), self.find(b));
        if a != b {
            // The smaller root wins so that results do not depend on union order.
            let (lo, hi) = if a < b { (a, b) } else { (b, a) };
            self.0[hi] = lo;
        }
    }
    /// Dense 0..k labels in order of first appearance.
    fn labels(&mut self) -> Vec<usize> {
        let mut map = HashMap::new();
        (0..self.0.len())
            .map(|i| {
                let r = self.find(i);
                let n = map.len();
                *map.entry(r).or_insert(n)
            })
            .collect()
    }
}

#[derive(Clone, Copy)]
struct Stats {
    colour: [f32; 3],
    normal: [f32; 3],
}

fn similar(a: &Stats, b: &Stats, cfg: &MsccConfig) -> bool {
    let (colour, normal) = similarity(a, b, cfg);
    colour && normal
}

/// (colour similar, normal similar).
fn similarity(a: &Stats, b: &Stats, cfg: &MsccConfig) -> (bool, bool) {
    let dc = (0..3).map(|k| (a.colour[k] - b.colour[k]).powi(2)).sum::<f32>().sqrt();
    let dot = (0..3).map(|k| a.normal[k] * b.normal[k]).sum::<f32>().abs().min(1.0);
    (dc < cfg.colour_threshold, dot.acos().to_degrees() < cfg.normal_threshold_deg)
}

/// Voxel-pair test of step 2. Two voxels VOXM gave to the same object join when they agree in
/// colour *or* in normal: textured objects (wood grain, printed boxes) and curved ones (mugs)
/// would otherwise fall apart; unlabelled voxels need both.
fn joinable(vm: &VoxelMap, stats: &[Stats], i: usize, j: usize, cfg: &MsccConfig) -> bool {
    let (li, lj) = (vm.voxels[i].label, vm.voxels[j].label);
    if li != lj {
        return false;
    }
    let (colour, normal) = similarity(&stats[i], &stats[j], cfg);
    if li.is_some() { colour || normal } else { colour && normal }
}

/// Neighbouring voxel pairs (i < j), each listed once.
fn adjacency(vm: &VoxelMap, connectivity: u8) -> Vec<(usize, usize)> {
    let offsets = neighbour_offsets(connectivity);
    let mut pairs = Vec::new();
    for (i, v) in vm.voxels.iter().enumerate() {
        for o in &offsets {
            let k = [v.key[0] + o[0], v.key[1] + o[1], v.key[2] + o[2]];
            if let Some(&j) = vm.index.get(&k)
                && i < j
            {
                pairs.push((i, j));
            }
        }
    }
    pairs
}

/// Weighted mean statistics of each segment; normals are sign-aligned to the segment's first voxel.
fn segment_stats(vm: &VoxelMap, seg: &[usize], n: usize) -> Vec<Stats> {
    let mut acc = vec![([0f32; 3], [0f32; 3], 0f32, None::<[f32; 3]>); n];
    for (v, &s) in vm.voxels.iter().zip(seg) {
        let w = v.points.len() as f32;
        let a = &mut acc[s];
        let reference = *a.3.get_or_insert(v.normal);
        let sign = if (0..3).map(|k| reference[k] * v.normal[k]).sum::<f32>() < 0.0 { -1.0 } else { 1.0 };
        for k in 0..3 {
            a.0[k] += w * v.colour[k];
            a.1[k] += w * sign * v.normal[k];
        }
        a.2 += w;
    }
    acc.into_iter()
        .map(|(c, nrm, w, _)| {
            let len = (nrm[0] * nrm[0] + nrm[1] * nrm[1] + nrm[2] * nrm[2]).sqrt().max(1e-9);
            Stats { colour: c.map(|x| x / w.max(1e-9)), normal: nrm.map(|x| x / len) }
        })
        .collect()
}

/// Seg(s_i): the segmentation of V at one block size.
fn segment_at_scale(vm: &VoxelMap, pairs: &[(usize, usize)], scale: f32, cfg: &MsccConfig) -> Vec<usize> {
    let n = vm.voxels.len();
    let block = |i: usize| -> [i32; 3] { vm.voxels[i].centroid.map(|c| (c / scale).floor() as i32) };
    let vstats: Vec<Stats> = vm.voxels.iter().map(|v| Stats { colour: v.colour, normal: v.normal }).collect();
    let mut dsu = Dsu::new(n);
    for &(i, j) in pairs {
        if block(i) == block(j) && joinable(vm, &vstats, i, j, cfg) {
            dsu.union(i, j);
        }
    }
    let seg = dsu.labels();
    let nseg = seg.iter().max().map_or(0, |m| m + 1);
    let stats = segment_stats(vm, &seg, nseg);
    let mut merges = Vec::new();
    for &(i, j) in pairs {
        let (a, b) = (seg[i], seg[j]);
        if a != b
            && block(i) != block(j)
            && vm.voxels[i].label == vm.voxels[j].label
            && similar(&stats[a], &stats[b], cfg)
        {
            merges.push((a, b));
        }
    }
    let mut seg_dsu = Dsu::new(nseg);
    for (a, b) in merges {
        seg_dsu.union(a, b);
    }
    let relabel = seg_dsu.labels();
    seg.iter().map(|&s| relabel[s]).collect()
}

/// merge(Seg(s_1), …, Seg(s_n)): each finer segment joins the coarser segment holding most of it.
fn merge_scales(segs: &[Vec<usize>], weights: &[usize]) -> Vec<usize> {
    let mut result = segs[0].clone();
    for fine in &segs[1..] {
        let mut votes: HashMap<(usize, usize), usize> = HashMap::new();
        for (v, (&f, &c)) in fine.iter().zip(&result).enumerate() {
            *votes.entry((f, c)).or_insert(0) += weights[v];
        }
        let mut best: HashMap<usize, (usize, usize)> = HashMap::new();
        for ((f, c), w) in votes {
            let e = best.entry(f).or_insert((c, 0));
            if w > e.1 || (w == e.1 && c < e.0) {
                *e = (c, w);
            }
        }
        result = fine.iter().map(|f| best[f].0).collect();
    }
    result
}

/// Clusters V and propagates object labels to clusters: returns each voxel's cluster and each
/// cluster's object (index into the boxes VOXM matched).
pub fn mscc(vm: &VoxelMap, cfg: &MsccConfig) -> (Vec<usize>, Vec<Option<usize>>) {
    let n = vm.voxels.len();
    if n == 0 {
        return (Vec::new(), Vec::new());
    }
    let pairs = adjacency(vm, cfg.connectivity);
    let segs: Vec<Vec<usize>> = cfg.scales.iter().map(|&s| segment_at_scale(vm, &pairs, s, cfg)).collect();
    let weights: Vec<usize> = vm.voxels.iter().map(|v| v.points.len()).collect();
    let mut cluster = merge_scales(&segs, &weights);
    // Renumber densely.
    let mut dense = HashMap::new();
    for c in cluster.iter_mut() {
        let k = dense.len();
        *c = *dense.entry(*c).or_insert(k);
    }
    let k = dense.len();
    let object = propagate(vm, &mut cluster, k, &pairs, cfg);
    (cluster, object)
}

fn propagate(
    vm: &VoxelMap,
    cluster: &mut [usize],
    k: usize,
    pairs: &[(usize, usize)],
    cfg: &MsccConfig,
) -> Vec<Option<usize>> {
    // Label share per cluster.
    let mut size = vec![0usize; k];
    let mut label_votes: Vec<HashMap<usize, usize>> = vec![HashMap::new(); k];
    for (v, &c) in vm.voxels.iter().zip(cluster.iter()) {
        size[c] += v.points.len();
        if let Some(l) = v.label {
            *label_votes[c].entry(l).or_insert(0) += v.points.len();
        }
    }
    let mut object: Vec<Option<usize>> = (0..k)
        .map(|c| {
            label_votes[c]
                .iter()
                .max_by(|a, b| a.1.cmp(b.1).then(b.0.cmp(a.0)))
                .filter(|(_, w)| **w as f32 >= cfg.min_label_fraction * size[c] as f32)
                .map(|(l, _)| *l)
        })
        .collect();
    // One main cluster per object: the anchor's cluster, else the largest.
    let mut by_object: HashMap<usize, Vec<usize>> = HashMap::new();
    for (c, o) in object.iter().enumerate() {
        if let Some(o) = o {
            by_object.entry(*o).or_default().push(c);
        }
    }
    for (o, cs) in by_object {
        let anchor_cluster = vm.anchors.get(&o).map(|&v| cluster[v]).filter(|c| cs.contains(c));
        let main = anchor_cluster.unwrap_or_else(|| {
            *cs.iter().max_by_key(|&&c| (size[c], std::cmp::Reverse(c))).expect("non-empty")
        });
        for c in cs {
            if c != main {
                object[c] = None;
            }
        }
    }
    // Clusters that hold an object's anchor voxel but no majority label take that object.
    for (&o, &v) in &vm.anchors {
        let c = cluster[v];
        if object[c].is_none() && !object.contains(&Some(o)) {
            object[c] = Some(o);
        }
    }
    // Absorb small unlabelled clusters adjacent and similar to an object cluster.
    let seg: Vec<usize> = cluster.to_vec();
    let stats = segment_stats(vm, &seg, k);
    let mut voxel_count = vec![0usize; k];
    for &c in &seg {
        voxel_count[c] += 1;
    }
    let mut absorbed: HashMap<usize, usize> = HashMap::new();
    for &(i, j) in pairs {
        for (a, b) in [(seg[i], seg[j]), (seg[j], seg[i])] {
            if a != b
                && object[a].is_none()
                && object[b].is_some()
                && voxel_count[a] <= cfg.absorb_max_voxels
                && similar(&stats[a], &stats[b], cfg)
            {
                absorbed.entry(a).or_insert(b);
            }
        }
    }
    for c in cluster.iter_mut() {
        if let Some(&into) = absorbed.get(c) {
            *c = into;
        }
    }
    object
}
