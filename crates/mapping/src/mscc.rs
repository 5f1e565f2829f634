//! MSCC, multi-scale connected components, and the label propagation that follows it (paper
//! §III-D, steps 1–4 and `Seg = merge(Seg(s_1), …, Seg(s_n))`).
//!
//! The paper cites an MSCC paper that we could not find, so this is our definition, with every
//! parameter in `[mscc]` of the mapping config:
//!
//! For each scale s_i (block size, coarse to fine), over the live voxels of V:
//! 1. every voxel belongs to the block `floor(voxel centre / s_i)`;
//! 2. inside each block, neighbouring voxels (6/18/26-connectivity) are joined when they are
//!    *similar* — mean colours closer than `colour_threshold` and normals within
//!    `normal_threshold_deg` (sign-free) — and *compatible*: they carry the same VOXM label (the
//!    same object, or both none), so two detected objects never merge; under
//!    `object_similarity = "either"` voxels of the same object need only one of the two
//!    similarities, so textured and curved objects stay whole. The components of a block are its
//!    *pieces*;
//! 3. across adjacent blocks, pieces are merged when their means are similar and the adjacent
//!    voxels' labels compatible (piece statistics are fixed before any merge, so the result does
//!    not depend on visiting order); the segments of Seg(s_i) are the connected components of
//!    this piece graph.
//!
//! `merge` refines the coarsest segmentation by each finer one in turn: every finer segment joins
//! the coarser segment holding the majority of its points, so coarse scales decide the grouping of
//! large surfaces and fine scales move the boundaries.
//!
//! Propagation ("each cluster takes the material of its closest box"): a cluster takes the object
//! holding at least `min_label_fraction` of its points; an object keeps one main cluster — the one
//! holding its anchor voxel M(b), else its largest; other clusters carrying its label are box
//! background (table under a mug, wall behind a monitor) and lose it. Small unlabelled clusters
//! adjacent and similar to an object's main cluster are absorbed into it (the object parts outside
//! a tight box).
//!
//! **Incremental (dirty blocks).** Step 2 is local to a block, so after a keyframe only the blocks
//! holding a voxel VOXM changed are looked at, at every scale; step 3 re-tests only the piece
//! pairs that touch such a block (their edges are the only ones that can change); the piece graph's
//! components, `merge` and propagation are then recomputed over pieces and clusters, which is
//! cheap. Step 2's voxel-pair test is cached (a bit per voxel and neighbour offset): a touched
//! block is segmented again only when one of its internal pairs changed that test or one of its
//! voxels appeared or died; otherwise its pieces are the same voxel sets and only the pieces
//! holding a changed voxel get new statistics (and lose their step-3 edges for re-testing). The
//! scales are independent until `merge` and run in parallel. Every tie is broken by voxel key,
//! never by storage order, so the incremental result is exactly a full recompute's (tested in
//! `crate::map` and at every keyframe of a real sequence by `scripts/bench-mapper.sh`).

use std::collections::BTreeMap;

use rayon::prelude::*;

use super::config::{MsccConfig, ObjectSimilarity};
use super::voxel::{FastMap, VoxelKey, centre_of};
use super::voxm::{VoxelMap, VoxmChange};

const NONE: u32 = u32::MAX;
type Block = [i32; 3];

struct Dsu(Vec<usize>);

impl Dsu {
    /// `n` singletons, reusing the allocation.
    fn reset(&mut self, n: usize) {
        self.0.clear();
        self.0.extend(0..n);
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
            let (lo, hi) = if a < b { (a, b) } else { (b, a) };
            self.0[hi] = lo;
        }
    }
}

#[derive(Debug, Clone, Copy, Default)]
struct Stats {
    colour: [f32; 3],
    normal: [f32; 3],
}

/// The similarity thresholds of `[mscc]`, squared and as a cosine once, not per voxel pair.
struct Similarity {
    colour2: f32,
    cos_normal: f32,
    either: bool,
}

impl Similarity {
    fn new(cfg: &MsccConfig) -> Self {
        Similarity {
            colour2: cfg.colour_threshold * cfg.colour_threshold,
            cos_normal: cfg.normal_threshold_deg.to_radians().cos(),
            either: cfg.object_similarity == ObjectSimilarity::Either,
        }
    }

    fn similar(&self, a: &Stats, b: &Stats) -> bool {
        let (colour, normal) = self.similarity(a, b);
        colour && normal
    }

    /// (colour similar, normal similar): colour distance below `colour_threshold`, normal angle
    /// (sign-free) below `normal_threshold_deg`.
    fn similarity(&self, a: &Stats, b: &Stats) -> (bool, bool) {
        let dc2 = (0..3).map(|k| (a.colour[k] - b.colour[k]).powi(2)).sum::<f32>();
        let dot = (0..3).map(|k| a.normal[k] * b.normal[k]).sum::<f32>().abs().min(1.0);
        (dc2 < self.colour2, dot > self.cos_normal)
    }

    /// Voxel-pair test of step 2. Two voxels VOXM gave to the same object join when they agree
    /// in colour *or* in normal under `object_similarity = "either"` (textured objects such as
    /// wood grain and printed boxes, and curved ones such as mugs, would otherwise fall apart),
    /// in both under `"both"`; unlabelled voxels always need both.
    fn joinable(&self, vm: &VoxelMap, i: usize, j: usize) -> bool {
        let (a, b) = (&vm.attrs[i], &vm.attrs[j]);
        if a.label_code() != b.label_code() {
            return false;
        }
        let sa = Stats { colour: a.colour, normal: a.normal };
        let sb = Stats { colour: b.colour, normal: b.normal };
        let (colour, normal) = self.similarity(&sa, &sb);
        if a.label().is_some() && self.either { colour || normal } else { colour && normal }
    }
}

/// A block as one integer with the same identity (21 bits per axis: ±2^20 blocks, ±100 km at
/// 0.1 m blocks), so that grouping by block sorts integers, not arrays.
fn pack(b: Block) -> u64 {
    b.iter().fold(0u64, |acc, &x| (acc << 21) | ((x as i64 + (1 << 20)) as u64 & ((1 << 21) - 1)))
}

/// Largest L1 length of a neighbour offset under `connectivity`.
fn max_l1(connectivity: u8) -> u8 {
    match connectivity {
        6 => 1,
        18 => 2,
        _ => 3,
    }
}

/// Point-weighted mean colour and normal of `voxels`; normals are sign-aligned to the first voxel
/// (callers pass them smallest key first).
fn stats_of(vm: &VoxelMap, voxels: impl Iterator<Item = usize>) -> Stats {
    let (mut c, mut nrm, mut w, mut reference) = ([0f32; 3], [0f32; 3], 0f32, None::<[f32; 3]>);
    for vi in voxels {
        let v = &vm.attrs[vi];
        let wv = v.weight() as f32;
        let r = *reference.get_or_insert(v.normal);
        let sign = if (0..3).map(|k| r[k] * v.normal[k]).sum::<f32>() < 0.0 { -1.0 } else { 1.0 };
        for k in 0..3 {
            c[k] += wv * v.colour[k];
            nrm[k] += wv * sign * v.normal[k];
        }
        w += wv;
    }
    let len = (nrm[0] * nrm[0] + nrm[1] * nrm[1] + nrm[2] * nrm[2]).sqrt().max(1e-9);
    Stats { colour: c.map(|x| x / w.max(1e-9)), normal: nrm.map(|x| x / len) }
}

#[derive(Debug, Clone, Default)]
struct Piece {
    /// Voxels, sorted by key.
    voxels: Vec<u32>,
    stats: Stats,
    /// Pieces of adjacent blocks this one merges with (step 3).
    edges: Vec<u32>,
    alive: bool,
}

/// Seg(s_i), kept across keyframes.
#[derive(Debug, Clone)]
struct ScaleState {
    scale: f32,
    block_of: Vec<Block>,
    /// Whether every voxel position adjacent to the voxel lies in its block (step 3 skips it).
    interior: Vec<bool>,
    block_voxels: FastMap<Block, Vec<u32>>,
    piece_of: Vec<u32>,
    pieces: Vec<Piece>,
    free: Vec<u32>,
    /// Scratch: position of a voxel in the block being re-segmented (NONE elsewhere).
    local: Vec<u32>,
    /// Scratch buffers of `rebuild_block`, kept so that re-segmenting thousands of small blocks
    /// per keyframe allocates nothing.
    scratch_voxels: Vec<u32>,
    scratch_dsu: Vec<usize>,
    scratch_piece_at: Vec<u32>,
    scratch_made: Vec<u32>,
    scratch_rejected: Vec<(u32, u32)>,
}

impl ScaleState {
    fn new(scale: f32) -> Self {
        ScaleState {
            scale,
            block_of: Vec::new(),
            interior: Vec::new(),
            block_voxels: FastMap::default(),
            piece_of: Vec::new(),
            pieces: Vec::new(),
            free: Vec::new(),
            local: Vec::new(),
            scratch_voxels: Vec::new(),
            scratch_dsu: Vec::new(),
            scratch_piece_at: Vec::new(),
            scratch_made: Vec::new(),
            scratch_rejected: Vec::new(),
        }
    }

    fn grow(&mut self, vm: &VoxelMap) {
        for vi in self.block_of.len()..vm.voxels.len() {
            let key = vm.voxels[vi].key;
            let block = |k: VoxelKey| centre_of(k, vm.size).map(|x| (x / self.scale).floor() as i32);
            let b = block(key);
            let corners = [-1, 1].into_iter().flat_map(|dx| {
                [-1, 1].into_iter().flat_map(move |dy| [-1, 1].into_iter().map(move |dz| [dx, dy, dz]))
            });
            // Blocks are boxes: the 8 corner neighbours share the block only if all 26 do.
            self.interior
                .push(corners.into_iter().all(|o| block([key[0] + o[0], key[1] + o[1], key[2] + o[2]]) == b));
            self.block_of.push(b);
            // Kept sorted by key, so a block's voxels come out in key order without a sort.
            let list = self.block_voxels.entry(b).or_default();
            let at = list.partition_point(|&v| vm.voxels[v as usize].key < key);
            list.insert(at, vi as u32);
            self.piece_of.push(NONE);
            self.local.push(NONE);
        }
    }

    /// Removes every step-3 edge of piece `p` (on both ends), keeping its edge vector's allocation.
    fn drop_edges(&mut self, p: u32) {
        let mut edges = std::mem::take(&mut self.pieces[p as usize].edges);
        for &e in &edges {
            self.pieces[e as usize].edges.retain(|&x| x != p);
        }
        edges.clear();
        self.pieces[p as usize].edges = edges;
    }

    /// Frees piece `p`, keeping its vectors' allocations for the next piece made.
    fn kill(&mut self, p: u32) {
        self.drop_edges(p);
        let piece = &mut self.pieces[p as usize];
        piece.voxels.clear();
        piece.alive = false;
        self.free.push(p);
    }

    fn new_piece(&mut self) -> u32 {
        match self.free.pop() {
            Some(p) => {
                self.pieces[p as usize].alive = true;
                p
            }
            None => {
                self.pieces.push(Piece { alive: true, ..Default::default() });
                (self.pieces.len() - 1) as u32
            }
        }
    }

    /// Step 2 for one block: its pieces from scratch.
    fn rebuild_block(&mut self, vm: &VoxelMap, b: Block, cfg: &MsccConfig) {
        let mut vs = std::mem::take(&mut self.scratch_voxels);
        vs.clear();
        vs.extend_from_slice(self.block_voxels.get(&b).map_or(&[], |x| x.as_slice()));
        for &v in &vs {
            let p = self.piece_of[v as usize];
            if p != NONE && self.pieces[p as usize].alive {
                self.kill(p);
            }
            self.piece_of[v as usize] = NONE;
        }
        // Block lists are sorted by key (see `grow`): local indices follow key order.
        vs.retain(|&v| vm.attrs[v as usize].alive());
        for (i, &v) in vs.iter().enumerate() {
            self.local[v as usize] = i as u32;
        }
        let l1max = max_l1(cfg.connectivity);
        let sim = Similarity::new(cfg);
        let mut dsu = Dsu(std::mem::take(&mut self.scratch_dsu));
        dsu.reset(vs.len());
        for (li, &v) in vs.iter().enumerate() {
            // Only the neighbours after v in key order: each pair once.
            let v = v as usize;
            for &(j, l1, _) in &vm.neighbours[v][vm.lower[v] as usize..] {
                let lj = self.local[j as usize];
                if l1 <= l1max && lj != NONE && sim.joinable(vm, v, j as usize) {
                    dsu.union(li, lj as usize);
                }
            }
        }
        // Roots are the smallest local index, i.e. the smallest key: pieces come out in key order.
        let mut piece_at = std::mem::take(&mut self.scratch_piece_at);
        piece_at.clear();
        piece_at.resize(vs.len(), NONE);
        let mut made = std::mem::take(&mut self.scratch_made);
        made.clear();
        for (li, &v) in vs.iter().enumerate() {
            let root = dsu.find(li);
            if piece_at[root] == NONE {
                piece_at[root] = self.new_piece();
                made.push(piece_at[root]);
            }
            let p = piece_at[root];
            self.pieces[p as usize].voxels.push(v);
            self.piece_of[v as usize] = p;
        }
        for &v in &vs {
            self.local[v as usize] = NONE;
        }
        for &p in &made {
            let stats = stats_of(vm, self.pieces[p as usize].voxels.iter().map(|&v| v as usize));
            self.pieces[p as usize].stats = stats;
        }
        self.scratch_voxels = vs;
        self.scratch_dsu = dsu.0;
        self.scratch_piece_at = piece_at;
        self.scratch_made = made;
    }

    /// New statistics for the pieces holding `voxels` (whose membership did not change); their
    /// step-3 edges are dropped for `link_block` to test again.
    fn restat(&mut self, vm: &VoxelMap, voxels: impl Iterator<Item = u32>) {
        let mut pieces = std::mem::take(&mut self.scratch_made);
        pieces.clear();
        pieces.extend(voxels.map(|v| self.piece_of[v as usize]).filter(|&p| p != NONE));
        pieces.sort_unstable();
        pieces.dedup();
        for &p in &pieces {
            self.drop_edges(p);
            let piece = &mut self.pieces[p as usize];
            piece.stats = stats_of(vm, piece.voxels.iter().map(|&v| v as usize));
        }
        self.scratch_made = pieces;
    }

    /// Step 3 for the pairs touching one (re-segmented) block.
    fn link_block(&mut self, vm: &VoxelMap, b: Block, cfg: &MsccConfig) {
        let l1max = max_l1(cfg.connectivity);
        let sim = Similarity::new(cfg);
        let ScaleState { block_voxels, piece_of, pieces, interior, block_of, scratch_rejected, .. } = self;
        let Some(vs) = block_voxels.get(&b) else { return };
        // Piece pairs found dissimilar so far: many voxel pairs join the same two pieces.
        scratch_rejected.clear();
        for &v in vs {
            let p = piece_of[v as usize];
            if p == NONE || interior[v as usize] {
                continue;
            }
            let label = vm.attrs[v as usize].label_code();
            for &(j, l1, _) in &vm.neighbours[v as usize] {
                let q = piece_of[j as usize];
                if l1 > l1max
                    || q == NONE
                    || q == p
                    || block_of[j as usize] == b
                    || vm.attrs[j as usize].label_code() != label
                    || pieces[p as usize].edges.contains(&q)
                {
                    continue;
                }
                if scratch_rejected.contains(&(p, q)) {
                    continue;
                }
                if sim.similar(&pieces[p as usize].stats, &pieces[q as usize].stats) {
                    pieces[p as usize].edges.push(q);
                    pieces[q as usize].edges.push(p);
                } else {
                    scratch_rejected.push((p, q));
                }
            }
        }
    }

    /// Segment of every voxel (NONE for dead voxels): components of the piece graph.
    fn segments(&self, n: usize) -> Vec<u32> {
        let mut comp = vec![NONE; self.pieces.len()];
        let mut next = 0u32;
        let mut stack = Vec::new();
        for start in 0..self.pieces.len() {
            if !self.pieces[start].alive || comp[start] != NONE {
                continue;
            }
            comp[start] = next;
            stack.push(start as u32);
            while let Some(p) = stack.pop() {
                for &q in &self.pieces[p as usize].edges {
                    if comp[q as usize] == NONE {
                        comp[q as usize] = next;
                        stack.push(q);
                    }
                }
            }
            next += 1;
        }
        (0..n).map(|v| self.piece_of[v]).map(|p| if p == NONE { NONE } else { comp[p as usize] }).collect()
    }
}

/// MSCC and propagation, kept across keyframes.
#[derive(Debug, Clone)]
pub struct Mscc {
    scales: Vec<ScaleState>,
    /// Step 2's voxel-pair test as it stood after the last update: bit `o` of voxel `v` is set
    /// when `v` and its neighbour at offset `o` (see `VoxelMap::neighbours`) are joinable.
    joinable: Vec<u32>,
    /// Object (index of the matched box) of each voxel after propagation.
    pub voxel_object: Vec<Option<usize>>,
}

impl Mscc {
    pub fn new(cfg: &MsccConfig) -> Self {
        Mscc {
            scales: cfg.scales.iter().map(|&s| ScaleState::new(s)).collect(),
            joinable: Vec::new(),
            voxel_object: Vec::new(),
        }
    }

    /// The voxel pairs whose step-2 test changed since the last update (each at least once);
    /// brings `joinable` up to date. Only a changed voxel's pairs can change.
    fn flipped_pairs(&mut self, vm: &VoxelMap, change: &VoxmChange, cfg: &MsccConfig) -> Vec<(u32, u32)> {
        self.joinable.resize(vm.voxels.len(), 0);
        let l1max = max_l1(cfg.connectivity);
        let sim = Similarity::new(cfg);
        let now: Vec<u32> = change
            .voxels
            .par_iter()
            .map(|&v| {
                let mut bits = 0u32;
                for &(j, l1, o) in &vm.neighbours[v] {
                    if l1 <= l1max && sim.joinable(vm, v, j as usize) {
                        bits |= 1 << o;
                    }
                }
                bits
            })
            .collect();
        let mut flipped = Vec::new();
        for (&v, bits) in change.voxels.iter().zip(now) {
            let diff = self.joinable[v] ^ bits;
            if diff != 0 {
                for &(j, _, o) in &vm.neighbours[v] {
                    if diff & (1 << o) != 0 {
                        flipped.push((v as u32, j));
                        let back = 1u32 << (25 - o);
                        let other = &mut self.joinable[j as usize];
                        *other = if bits & (1 << o) != 0 { *other | back } else { *other & !back };
                    }
                }
                // A neighbour that vanished cannot leave a stale bit: voxels are never removed.
                self.joinable[v] = bits;
            }
        }
        flipped
    }

    /// Re-segments the blocks `change` touched and propagates object labels to clusters again.
    pub fn update(&mut self, vm: &VoxelMap, change: &VoxmChange, cfg: &MsccConfig) {
        let n = vm.voxels.len();
        let flipped = self.flipped_pairs(vm, change, cfg);
        // The scales are independent until `merge`: one task each (rayon).
        let segs: Vec<Vec<u32>> = self
            .scales
            .par_iter_mut()
            .map(|st| {
                st.grow(vm);
                // Changed voxels by block. A block is segmented again only when a pair inside it
                // changed its step-2 test or a voxel in it appeared or died; otherwise its pieces
                // are the same voxel sets and only those holding a changed voxel get new
                // statistics (and lose their step-3 edges, which `link_block` tests again).
                // (block as one sortable integer, whether the block must be segmented again, voxel)
                let mut touched: Vec<(u64, bool, u32)> = change
                    .voxels
                    .iter()
                    .map(|&v| {
                        let membership = (st.piece_of[v] == NONE) == vm.attrs[v].alive();
                        (pack(st.block_of[v]), membership, v as u32)
                    })
                    .chain(
                        flipped
                            .iter()
                            .filter(|&&(a, b)| st.block_of[a as usize] == st.block_of[b as usize])
                            .map(|&(a, _)| (pack(st.block_of[a as usize]), true, a)),
                    )
                    .collect();
                touched.sort_unstable_by_key(|t| t.0);
                let mut dirty = Vec::new();
                for group in touched.chunk_by(|a, b| a.0 == b.0) {
                    let b = st.block_of[group[0].2 as usize];
                    if group.iter().any(|t| t.1) {
                        st.rebuild_block(vm, b, cfg);
                    } else {
                        st.restat(vm, group.iter().map(|t| t.2));
                    }
                    dirty.push(b);
                }
                for &b in &dirty {
                    st.link_block(vm, b, cfg);
                }
                st.segments(n)
            })
            .collect();
        let cluster = merge_scales(vm, &segs);
        self.voxel_object = propagate(vm, &cluster, cfg);
    }
}

/// Dense renumbering of segment ids; returns the ids and each segment's smallest voxel key.
fn dense(vm: &VoxelMap, seg: &[u32]) -> (Vec<u32>, Vec<VoxelKey>) {
    // Segment ids are small (at most the number of pieces): a table beats a hash map.
    let bound = seg.iter().filter(|&&s| s != NONE).max().map_or(0, |&m| m as usize + 1);
    let mut map = vec![NONE; bound];
    let mut keys: Vec<VoxelKey> = Vec::new();
    let out = seg
        .iter()
        .enumerate()
        .map(|(v, &s)| {
            if s == NONE {
                return NONE;
            }
            let key = vm.voxels[v].key;
            if map[s as usize] == NONE {
                keys.push(key);
                map[s as usize] = (keys.len() - 1) as u32;
            }
            let d = map[s as usize];
            if key < keys[d as usize] {
                keys[d as usize] = key;
            }
            d
        })
        .collect();
    (out, keys)
}

/// merge(Seg(s_1), …, Seg(s_n)): each finer segment joins the coarser segment holding most of its
/// points (ties: the coarser segment with the smaller key).
fn merge_scales(vm: &VoxelMap, segs: &[Vec<u32>]) -> Vec<u32> {
    let mut result = segs[0].clone();
    for fine in &segs[1..] {
        let (r, rkey) = dense(vm, &result);
        let mut votes: FastMap<u64, usize> = FastMap::default();
        for (v, (&f, &c)) in fine.iter().zip(&r).enumerate() {
            if f != NONE {
                *votes.entry(((f as u64) << 32) | c as u64).or_insert(0) += vm.attrs[v].weight();
            }
        }
        let nf = fine.iter().filter(|&&f| f != NONE).max().map_or(0, |&m| m as usize + 1);
        let mut best: Vec<(u32, usize)> = vec![(NONE, 0); nf];
        for (fc, w) in votes {
            let (f, c) = ((fc >> 32) as usize, fc as u32);
            let e = &mut best[f];
            if e.0 == NONE || w > e.1 || (w == e.1 && rkey[c as usize] < rkey[e.0 as usize]) {
                *e = (c, w);
            }
        }
        result = fine.iter().map(|&f| if f == NONE { NONE } else { best[f as usize].0 }).collect();
    }
    result
}

/// Propagation over the clusters of `cluster` (see the module docs); returns each voxel's object.
fn propagate(vm: &VoxelMap, cluster: &[u32], cfg: &MsccConfig) -> Vec<Option<usize>> {
    let (cluster, key) = dense(vm, cluster);
    let k = key.len();
    let mut size = vec![0usize; k];
    let mut voxel_count = vec![0usize; k];
    let mut label_votes: Vec<BTreeMap<usize, usize>> = vec![BTreeMap::new(); k];
    for (v, &c) in cluster.iter().enumerate() {
        if c == NONE {
            continue;
        }
        let (c, vx) = (c as usize, &vm.attrs[v]);
        size[c] += vx.weight();
        voxel_count[c] += 1;
        if let Some(l) = vx.label() {
            *label_votes[c].entry(l).or_insert(0) += vx.weight();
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
    let mut by_object: BTreeMap<usize, Vec<usize>> = BTreeMap::new();
    for (c, o) in object.iter().enumerate() {
        if let Some(o) = o {
            by_object.entry(*o).or_default().push(c);
        }
    }
    for (o, cs) in by_object {
        let anchor_cluster = vm
            .anchors
            .get(&o)
            .map(|&v| cluster[v])
            .filter(|&c| c != NONE && cs.contains(&(c as usize)))
            .map(|c| c as usize);
        let main = anchor_cluster.unwrap_or_else(|| {
            *cs.iter().max_by(|&&a, &&b| size[a].cmp(&size[b]).then(key[b].cmp(&key[a]))).expect("non-empty")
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
        if c != NONE && object[c as usize].is_none() && !object.contains(&Some(o)) {
            object[c as usize] = Some(o);
        }
    }
    // Absorb small unlabelled clusters adjacent and similar to an object cluster (the one with the
    // smallest key when several qualify).
    let mut members: Vec<Vec<usize>> = vec![Vec::new(); k];
    for (v, &c) in cluster.iter().enumerate() {
        if c != NONE {
            members[c as usize].push(v);
        }
    }
    // Statistics only of the clusters absorption compares (small unlabelled ones and object
    // clusters), summed in key order so that they do not depend on storage order.
    let mut stats: Vec<Option<Stats>> = vec![None; k];
    for c in 0..k {
        if object[c].is_some() || voxel_count[c] <= cfg.absorb_max_voxels {
            members[c].sort_unstable_by_key(|&v| vm.voxels[v].key);
            stats[c] = Some(stats_of(vm, members[c].iter().copied()));
        }
    }
    let l1max = max_l1(cfg.connectivity);
    let sim = Similarity::new(cfg);
    let mut absorbed: Vec<Option<usize>> = vec![None; k];
    for a in 0..k {
        if object[a].is_some() || voxel_count[a] > cfg.absorb_max_voxels {
            continue;
        }
        for &v in &members[a] {
            for &(j, l1, _) in &vm.neighbours[v] {
                let b = cluster[j as usize];
                if l1 > l1max || b == NONE || b as usize == a {
                    continue;
                }
                let b = b as usize;
                if object[b].is_some()
                    && absorbed[a].is_none_or(|x| key[b] < key[x])
                    && let (Some(sa), Some(sb)) = (&stats[a], &stats[b])
                    && sim.similar(sa, sb)
                {
                    absorbed[a] = Some(b);
                }
            }
        }
    }
    cluster
        .iter()
        .map(|&c| {
            if c == NONE {
                return None;
            }
            let c = c as usize;
            object[absorbed[c].unwrap_or(c)]
        })
        .collect()
}
