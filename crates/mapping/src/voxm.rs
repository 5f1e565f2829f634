//! VOXM, the voxel-based matching component (paper §III-D, Algorithm 1 lines "Divide P into a voxel
//! grid V ... for each voxel find the closest 3D bounding box").
//!
//! Each cell of the dense map (one averaged point per `cloud.point_voxel`) falls in the voxel of
//! size `voxm.voxel` holding the cell's centre, so a cell never changes voxel as points are
//! averaged in. Each voxel takes the closest object box: the smallest box containing its centroid
//! (nested boxes: the more specific object wins), else the nearest box within `max_box_distance`,
//! else none. The paper's mapping M : b → V (the voxel that holds the majority of a box's points)
//! is kept per object as its anchor voxel; MSCC clusters without a majority label fall back to the
//! object whose anchor they contain.
//!
//! **Incremental.** V lives across keyframes ([`VoxelMap::update`]): only voxels whose cells changed
//! (the new keyframe's points, or a corrected keyframe's old and new points) get new statistics;
//! normals are recomputed for those voxels and their 26 neighbours (the PCA neighbourhood); labels
//! for them and for every voxel near a box that appeared, moved or vanished; anchors for boxes that
//! changed or hold a changed voxel. Every statistic is a function of the voxel's sorted cells and
//! its neighbours only, so an incremental update gives exactly what a rebuild from the same dense
//! map gives (tested in `crate::map`). Voxels are never removed from the slab: one whose cells
//! all left (pose correction) is *dead* — no cells — and every consumer skips it.
//!
//! Each voxel keeps copies of its cells' means and colours, so re-summing a changed voxel reads no
//! other memory; statistics, normals and labels of the dirty voxels, and the anchors of the
//! touched boxes, are computed in parallel (rayon), each from read-only inputs, then applied. The
//! voxel data are parallel arrays (cells, moments, what MSCC reads) so that each pass touches
//! only what it needs, and closest-box queries go through a box index rather than every box.

use std::collections::BTreeMap;

use rayon::prelude::*;

use super::aabb::Aabb;
use super::config::VoxmConfig;
use super::voxel::{FastMap, FastSet, Marks, PointGrid, VoxelKey, centre_of, key_of, neighbour_offsets};

/// Voxels are indexed by chunks of 2^CHUNK_BITS voxels per side, so a region query visits the
/// occupied chunks it overlaps instead of every voxel key of its extent (most of a box's volume is
/// empty space).
const CHUNK_BITS: u32 = 3;

fn chunk_of(key: VoxelKey) -> VoxelKey {
    key.map(|k| k >> CHUNK_BITS)
}

/// One voxel of V: its key and centroid; its cells are in [`VoxelMap::cells`], what MSCC reads of
/// it in [`VoxelAttrs`].
#[derive(Debug, Clone)]
pub struct Voxel {
    pub key: VoxelKey,
    pub centroid: [f32; 3],
}

/// The statistics of a voxel that MSCC compares, 32 bytes apart from the rest of the voxel so
/// that MSCC's pair loops read one cache line per voxel, not the whole [`Voxel`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VoxelAttrs {
    pub colour: [f32; 3],
    /// Unit surface normal from the PCA of the voxel's neighbourhood (sign-free).
    pub normal: [f32; 3],
    /// Matched object (index into the map's tracks), [`NO_LABEL`] if none.
    label: u32,
    /// Weight of the voxel in cluster statistics: its number of map points (0: dead voxel).
    weight: u32,
}

/// [`VoxelMap::group_of`] of a voxel not being updated.
const NONE_GROUP: u32 = u32::MAX;

/// [`VoxelAttrs::label`] of a voxel no box matched.
const NO_LABEL: u32 = u32::MAX;

impl VoxelAttrs {
    /// Matched object (index into the map's tracks), if any.
    pub fn label(&self) -> Option<usize> {
        (self.label != NO_LABEL).then_some(self.label as usize)
    }
    /// The raw label, equal for two voxels exactly when [`VoxelAttrs::label`] is.
    pub fn label_code(&self) -> u32 {
        self.label
    }
    pub fn weight(&self) -> usize {
        self.weight as usize
    }
    pub fn alive(&self) -> bool {
        self.weight > 0
    }
}

/// One dense-map cell as its voxel sees it: [`PointAccumulator::mean`] and `colour` of the cell.
///
/// [`PointAccumulator::mean`]: super::voxel::PointAccumulator::mean
#[derive(Debug, Clone, Copy)]
pub struct CellSample {
    pub key: VoxelKey,
    pub mean: [f32; 3],
    pub colour: [u8; 3],
}

/// Running first and second moments of a point set (for its least-squares plane normal).
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct Moments {
    n: f64,
    s: [f64; 3],
    ss: [f64; 6],
}

impl Moments {
    pub(crate) fn add_point(&mut self, p: [f32; 3]) {
        let p = p.map(|x| x as f64);
        self.n += 1.0;
        for (s, x) in self.s.iter_mut().zip(p) {
            *s += x;
        }
        let outer = [p[0] * p[0], p[0] * p[1], p[0] * p[2], p[1] * p[1], p[1] * p[2], p[2] * p[2]];
        for (a, b) in self.ss.iter_mut().zip(outer) {
            *a += b;
        }
    }
    fn add(&mut self, o: &Moments) {
        self.n += o.n;
        for k in 0..3 {
            self.s[k] += o.s[k];
        }
        for k in 0..6 {
            self.ss[k] += o.ss[k];
        }
    }
}

/// The voxel grid V over the map points, matched to the object boxes.
#[derive(Debug, Clone, Default)]
pub struct VoxelMap {
    pub size: f32,
    pub voxels: Vec<Voxel>,
    /// What MSCC reads of each voxel (same index as `voxels`).
    pub attrs: Vec<VoxelAttrs>,
    /// Dense-map cells of each voxel with their current mean and colour, sorted by key (sums run
    /// in key order, so they are reproducible). The copies spare a lookup in the dense map, a
    /// cache miss per cell once the map is large, for every unchanged cell of a changed voxel. A
    /// voxel whose cells all left it (after a pose correction) is dead: it takes no part in
    /// anything.
    pub cells: Vec<Vec<CellSample>>,
    /// Scratch: the update group of each voxel being updated (NONE_GROUP elsewhere).
    group_of: Vec<u32>,
    pub index: FastMap<VoxelKey, usize>,
    /// The 26 neighbours of each voxel that exist: (voxel, L1 length of the offset: 1, 2 or 3,
    /// index of the offset among the 26 in lexicographic order: the opposite offset is
    /// `25 - index`).
    pub neighbours: Vec<Vec<(u32, u8, u8)>>,
    /// How many of each voxel's neighbours have a smaller key: `neighbours[v][lower[v]..]` are
    /// the ones after it (pair loops visit each pair once).
    pub lower: Vec<u8>,
    /// Point count, sum and sum of outer products of each voxel's cell means (PCA of
    /// neighbourhoods), apart from the voxels so that the normal pass reads 27 of them from one
    /// dense array.
    moments: Vec<Moments>,
    /// Voxels of each occupied chunk (see [`CHUNK_BITS`]).
    chunks: FastMap<VoxelKey, Vec<u32>>,
    /// Scratch set for deduplicating dirty voxels.
    marks: Marks,
    /// The 26 neighbour offsets, computed once rather than per new voxel.
    offsets: Vec<[i32; 3]>,
    /// M: object index → voxel holding the majority of the object's points (paper §III-D).
    pub anchors: BTreeMap<usize, usize>,
}

/// What one [`VoxelMap::update`] changed, for MSCC.
#[derive(Debug, Clone, Default)]
pub struct VoxmChange {
    /// Voxels whose colour, normal, label, weight or liveness changed, sorted.
    pub voxels: Vec<usize>,
}

impl VoxelMap {
    pub fn new(size: f32) -> Self {
        VoxelMap { size, ..Default::default() }
    }

    fn voxel_for(&mut self, key: VoxelKey) -> usize {
        if let Some(&i) = self.index.get(&key) {
            return i;
        }
        let i = self.voxels.len();
        self.voxels.push(Voxel { key, centroid: [0.0; 3] });
        self.cells.push(Vec::new());
        self.group_of.push(NONE_GROUP);
        self.attrs.push(VoxelAttrs { colour: [0.0; 3], normal: [0.0, 0.0, 1.0], label: NO_LABEL, weight: 0 });
        self.moments.push(Moments::default());
        self.index.insert(key, i);
        self.chunks.entry(chunk_of(key)).or_default().push(i as u32);
        // Neighbour lists stay sorted by key, so sums over them run in the same order whatever
        // order the voxels were created in (the offsets are in lexicographic order, so `mine` is).
        let mut mine = Vec::new();
        if self.offsets.is_empty() {
            self.offsets = neighbour_offsets(26);
            self.offsets.sort_unstable();
        }
        let mut lower = 0u8;
        for (oi, &o) in self.offsets.iter().enumerate() {
            let k = [key[0] + o[0], key[1] + o[1], key[2] + o[2]];
            if let Some(&j) = self.index.get(&k) {
                let l1 = (o[0].abs() + o[1].abs() + o[2].abs()) as u8;
                mine.push((j as u32, l1, oi as u8));
                let theirs = &self.neighbours[j];
                let at = theirs.partition_point(|&(n, _, _)| self.voxels[n as usize].key < key);
                self.neighbours[j].insert(at, (i as u32, l1, 25 - oi as u8));
                if k < key {
                    lower += 1;
                } else {
                    self.lower[j] += 1;
                }
            }
        }
        self.lower.push(lower);
        self.neighbours.push(mine);
        i
    }

    /// Brings V up to date with `grid` after the dense-map cells `changed_cells` were added to,
    /// removed from or created, and with the object `boxes` (object index, box) after the boxes
    /// in `changed_regions` appeared, moved or vanished (old and new extents).
    pub fn update(
        &mut self,
        grid: &PointGrid,
        changed_cells: &[VoxelKey],
        boxes: &[(usize, Aabb)],
        changed_regions: &[Aabb],
        cfg: &VoxmConfig,
    ) -> VoxmChange {
        // Cells → voxels; a cell keeps the voxel of its centre. The dense-map lookups (a cache
        // miss each once the map is large) run in parallel; the changes are then grouped by voxel
        // so that each voxel is found once.
        let samples: Vec<(VoxelKey, Option<CellSample>)> = changed_cells
            .par_iter()
            .map(|&c| {
                let sample = grid.cells.get(&c).map(|acc| CellSample {
                    key: c,
                    mean: acc.mean(),
                    colour: acc.colour(),
                });
                (key_of(centre_of(c, grid.size), self.size), sample)
            })
            .collect();
        let mut order: Vec<(VoxelKey, u32)> =
            samples.iter().enumerate().map(|(i, s)| (s.0, i as u32)).collect();
        order.par_sort_unstable();
        let groups: Vec<&[(VoxelKey, u32)]> = order.chunk_by(|a, b| a.0 == b.0).collect();
        let found: Vec<Option<usize>> = groups.par_iter().map(|g| self.index.get(&g[0].0).copied()).collect();
        // New voxels are made in key order, as a rebuild from the same dense map makes them.
        let mut stats_dirty: Vec<usize> = Vec::with_capacity(groups.len());
        for (g, (group, found)) in groups.iter().zip(found).enumerate() {
            let vi = found.unwrap_or_else(|| self.voxel_for(group[0].0));
            self.group_of[vi] = g as u32;
            stats_dirty.push(vi);
        }
        // Each voxel's cells are updated and summed on their own, in key order, so the results are
        // the sequential ones; one parallel pass over the voxel arrays reaches the updated ones.
        let group_of = std::mem::take(&mut self.group_of);
        self.cells
            .par_iter_mut()
            .zip(self.voxels.par_iter_mut())
            .zip(self.attrs.par_iter_mut())
            .zip(self.moments.par_iter_mut())
            .zip(group_of.par_iter())
            .filter(|(_, g)| **g != NONE_GROUP)
            .for_each(|((((cells, voxel), attrs), moments), &g)| {
                for &(_, i) in groups[g as usize] {
                    let c = changed_cells[i as usize];
                    match (cells.binary_search_by_key(&c, |s| s.key), samples[i as usize].1) {
                        (Err(at), Some(s)) => cells.insert(at, s),
                        (Ok(at), Some(s)) => cells[at] = s,
                        (Ok(at), None) => {
                            cells.remove(at);
                        }
                        (Err(_), None) => {}
                    }
                }
                let (mut centroid, mut colour, mut m) = ([0f64; 3], [0f64; 3], Moments::default());
                for c in cells.iter() {
                    let (p, rgb) = (c.mean, c.colour);
                    for k in 0..3 {
                        centroid[k] += p[k] as f64;
                        colour[k] += rgb[k] as f64;
                    }
                    m.add_point(p);
                }
                let n = cells.len().max(1) as f64;
                voxel.centroid = centroid.map(|x| (x / n) as f32);
                attrs.colour = colour.map(|x| (x / n) as f32);
                attrs.weight = cells.len() as u32;
                *moments = m;
            });
        self.group_of = group_of;
        self.marks.clear(self.voxels.len());
        for &vi in &stats_dirty {
            self.group_of[vi] = NONE_GROUP;
            self.marks.insert(vi);
        }
        // What MSCC must see: new statistics, and below, normals and labels that really changed.
        let mut changed: Vec<usize> = stats_dirty.clone();
        // Normals: the PCA neighbourhood of a voxel is itself and its 26 neighbours.
        let mut normal_dirty: Vec<usize> = stats_dirty.clone();
        for &vi in &stats_dirty {
            for &(j, _, _) in &self.neighbours[vi] {
                if self.marks.insert(j as usize) {
                    normal_dirty.push(j as usize);
                }
            }
        }
        let normals: Vec<[f32; 3]> = normal_dirty
            .par_iter()
            .map(|&vi| {
                let mut m = self.moments[vi];
                for &(j, _, _) in &self.neighbours[vi] {
                    m.add(&self.moments[j as usize]);
                }
                pca_normal(&m)
            })
            .collect();
        for (&vi, normal) in normal_dirty.iter().zip(normals) {
            if normal != self.attrs[vi].normal {
                self.attrs[vi].normal = normal;
                changed.push(vi);
            }
        }
        // Labels: voxels whose centroid moved and voxels near a box that changed.
        let mut label_candidates: Vec<usize> = stats_dirty.clone();
        self.marks.clear(self.voxels.len());
        for &vi in &stats_dirty {
            self.marks.insert(vi);
        }
        for r in changed_regions {
            for vi in self.voxels_near(r, cfg.max_box_distance) {
                if self.marks.insert(vi) {
                    label_candidates.push(vi);
                }
            }
        }
        let index = BoxIndex::new(boxes, cfg.max_box_distance, self.size * (1 << CHUNK_BITS) as f32);
        let labels: Vec<Option<usize>> = label_candidates
            .par_iter()
            .map(|&vi| {
                let v = &self.voxels[vi];
                if !self.attrs[vi].alive() {
                    return None;
                }
                closest_box(v.centroid, boxes, index.candidates(v.centroid), cfg.max_box_distance)
            })
            .collect();
        for (&vi, label) in label_candidates.iter().zip(labels) {
            let code = label.map_or(NO_LABEL, |l| l as u32);
            if code != self.attrs[vi].label {
                self.attrs[vi].label = code;
                changed.push(vi);
            }
        }
        // M : b → V for boxes that changed or hold a changed voxel (one within `reach` of it: the
        // box index finds those without testing every box against every changed voxel).
        let live: FastSet<usize> = boxes.iter().map(|(id, _)| *id).collect();
        self.anchors.retain(|id, _| live.contains(id));
        let reach = 2.0 * self.size;
        let near_index = BoxIndex::new(boxes, reach, self.size * (1 << CHUNK_BITS) as f32);
        let mut near_dirty = vec![false; boxes.len()];
        for &vi in &stats_dirty {
            let c = self.voxels[vi].centroid;
            for &bi in near_index.candidates(c) {
                let bi = bi as usize;
                if !near_dirty[bi] && boxes[bi].1.distance(c) <= reach {
                    near_dirty[bi] = true;
                }
            }
        }
        let anchors: Vec<(usize, Option<usize>)> = boxes
            .par_iter()
            .zip(&near_dirty)
            .filter(|((id, b), near)| {
                **near
                    || !self.anchors.contains_key(id)
                    || changed_regions.iter().any(|r| r.intersection(b) > 0.0 || r == b)
            })
            .map(|((id, b), _)| (*id, self.anchor_voxel(grid, b)))
            .collect();
        for (id, anchor) in anchors {
            match anchor {
                Some(vi) => self.anchors.insert(id, vi),
                None => self.anchors.remove(&id),
            };
        }
        changed.sort_unstable();
        changed.dedup();
        VoxmChange { voxels: changed }
    }

    /// Every voxel whose centroid or cells may lie within `margin` of `b` (a cell's mean can sit
    /// up to one dense-map cell outside its voxel: one voxel of slack covers it).
    fn voxels_near(&self, b: &Aabb, margin: f32) -> Vec<usize> {
        let lo = key_of(b.min.map(|x| x - margin - self.size), self.size);
        let hi = key_of(b.max.map(|x| x + margin + self.size), self.size);
        let inside = |k: &VoxelKey| (0..3).all(|a| (lo[a]..=hi[a]).contains(&k[a]));
        let (clo, chi) = (chunk_of(lo), chunk_of(hi));
        let span: i64 = (0..3).map(|k| (chi[k] - clo[k] + 1).max(0) as i64).product();
        let mut out = Vec::new();
        let mut take =
            |vs: &[u32]| out.extend(vs.iter().map(|&i| i as usize).filter(|&i| inside(&self.voxels[i].key)));
        if span > self.chunks.len() as i64 {
            for (c, vs) in &self.chunks {
                if (0..3).all(|a| (clo[a]..=chi[a]).contains(&c[a])) {
                    take(vs);
                }
            }
        } else {
            for x in clo[0]..=chi[0] {
                for y in clo[1]..=chi[1] {
                    for z in clo[2]..=chi[2] {
                        if let Some(vs) = self.chunks.get(&[x, y, z]) {
                            take(vs);
                        }
                    }
                }
            }
        }
        out
    }

    /// The voxel containing most of the map points inside `b` (ties: the smaller key).
    fn anchor_voxel(&self, grid: &PointGrid, b: &Aabb) -> Option<usize> {
        // A voxel well inside the box (by more than one dense-map cell) has all its points inside.
        let slack = grid.size;
        let inner = Aabb::new(b.min.map(|x| x + slack), b.max.map(|x| x - slack));
        self.voxels_near(b, 0.0)
            .into_iter()
            .map(|vi| {
                let v = &self.voxels[vi];
                let lo = centre_of(v.key, self.size).map(|c| c - 0.5 * self.size);
                let hi = lo.map(|c| c + self.size);
                let cells = &self.cells[vi];
                let n = if inner.contains(lo) && inner.contains(hi) {
                    cells.len()
                } else {
                    cells.iter().filter(|c| b.contains(c.mean)).count()
                };
                (vi, n)
            })
            .filter(|(_, n)| *n > 0)
            .max_by(|a, b| a.1.cmp(&b.1).then(self.voxels[b.0].key.cmp(&self.voxels[a.0].key)))
            .map(|(vi, _)| vi)
    }
}

/// The closest box to `c` (see the module docs) among `candidates`, indices into `boxes`: the
/// smallest containing box, else the nearest within `max_distance`; ties go to the smaller object
/// index, so the answer does not depend on the candidates' order.
fn closest_box(c: [f32; 3], boxes: &[(usize, Aabb)], candidates: &[u32], max_distance: f32) -> Option<usize> {
    let near = candidates.iter().map(|&i| &boxes[i as usize]);
    let containing = near
        .clone()
        .filter(|(_, b)| b.contains(c))
        .min_by(|a, b| a.1.volume().total_cmp(&b.1.volume()).then(a.0.cmp(&b.0)));
    if let Some((id, _)) = containing {
        return Some(*id);
    }
    near.map(|(id, b)| (*id, b.distance(c)))
        .filter(|(_, d)| *d <= max_distance)
        .min_by(|a, b| a.1.total_cmp(&b.1).then(a.0.cmp(&b.0)))
        .map(|(id, _)| id)
}

/// The boxes that may be closest to a point, by region: a coarse grid listing, per cell, every box
/// whose extent grown by the matching distance overlaps the cell. A point's candidates are then
/// the few boxes of its cell instead of every box of the map, with the same answer: a box that
/// contains the point or lies within the distance of it is always listed in the point's cell.
struct BoxIndex {
    cell: f32,
    buckets: FastMap<VoxelKey, Vec<u32>>,
}

impl BoxIndex {
    fn new(boxes: &[(usize, Aabb)], reach: f32, cell: f32) -> Self {
        // A little more than `reach`, so no rounding in `Aabb::distance` can leave a box out.
        let grow = reach * 1.001 + 1e-5;
        let mut buckets: FastMap<VoxelKey, Vec<u32>> = FastMap::default();
        for (i, (_, b)) in boxes.iter().enumerate() {
            let lo = key_of(b.min.map(|x| x - grow), cell);
            let hi = key_of(b.max.map(|x| x + grow), cell);
            for x in lo[0]..=hi[0] {
                for y in lo[1]..=hi[1] {
                    for z in lo[2]..=hi[2] {
                        buckets.entry([x, y, z]).or_default().push(i as u32);
                    }
                }
            }
        }
        BoxIndex { cell, buckets }
    }

    fn candidates(&self, p: [f32; 3]) -> &[u32] {
        self.buckets.get(&key_of(p, self.cell)).map_or(&[], |v| v.as_slice())
    }
}

/// Normal of the best-fit plane through the points summarised by `m`: the eigenvector of the
/// covariance's smallest eigenvalue, in closed form (the normal pass is ~10 000 voxels per
/// keyframe and an iterative eigen-solver was most of its time).
fn pca_normal(m: &Moments) -> [f32; 3] {
    m.normal().unwrap_or([0.0, 0.0, 1.0])
}

impl Moments {
    pub(crate) fn mean(&self) -> [f64; 3] {
        self.s.map(|x| x / self.n)
    }

    /// The unit normal of the points' least-squares plane (the covariance's smallest
    /// eigenvector); `None` for fewer than three points or no direction of least spread.
    pub(crate) fn normal(&self) -> Option<[f32; 3]> {
        if self.n < 3.0 {
            return None;
        }
        let mean = self.mean();
        let e = |v: f64| v / self.n;
        let ss = self.ss;
        let (xx, xy, xz, yy, yz, zz) = (e(ss[0]), e(ss[1]), e(ss[2]), e(ss[3]), e(ss[4]), e(ss[5]));
        let cov = [
            [xx - mean[0] * mean[0], xy - mean[0] * mean[1], xz - mean[0] * mean[2]],
            [xy - mean[0] * mean[1], yy - mean[1] * mean[1], yz - mean[1] * mean[2]],
            [xz - mean[0] * mean[2], yz - mean[1] * mean[2], zz - mean[2] * mean[2]],
        ];
        smallest_eigenvector(&cov).map(|v| v.map(|x| x as f32))
    }
}

/// Unit eigenvector of the smallest eigenvalue of the symmetric 3×3 matrix `a`; `None` when `a`
/// is not finite or has no direction of least spread (isotropic).
///
/// Eigenvalues by the trigonometric solution of the characteristic cubic (Smith, "Eigenvalues of
/// a symmetric 3×3 matrix", CACM 1961); the eigenvector is the longest cross product of two rows
/// of `a − λI`, which spans its null space. When the smallest eigenvalue is (nearly) double, every
/// direction of that eigenspace is a valid answer: the one orthogonal to the largest eigenvalue's
/// eigenvector and to a fixed axis is returned.
fn smallest_eigenvector(a: &[[f64; 3]; 3]) -> Option<[f64; 3]> {
    if a.iter().flatten().any(|x| !x.is_finite()) {
        return None;
    }
    let off = a[0][1] * a[0][1] + a[0][2] * a[0][2] + a[1][2] * a[1][2];
    let q = (a[0][0] + a[1][1] + a[2][2]) / 3.0;
    let p2 = (a[0][0] - q).powi(2) + (a[1][1] - q).powi(2) + (a[2][2] - q).powi(2) + 2.0 * off;
    let p = (p2 / 6.0).sqrt();
    if p <= f64::EPSILON * q.abs().max(f64::MIN_POSITIVE) {
        return None;
    }
    let b = |i: usize, j: usize| (a[i][j] - if i == j { q } else { 0.0 }) / p;
    let det = b(0, 0) * (b(1, 1) * b(2, 2) - b(1, 2) * b(2, 1))
        - b(0, 1) * (b(1, 0) * b(2, 2) - b(1, 2) * b(2, 0))
        + b(0, 2) * (b(1, 0) * b(2, 1) - b(1, 1) * b(2, 0));
    let phi = (det / 2.0).clamp(-1.0, 1.0).acos() / 3.0;
    let largest = q + 2.0 * p * phi.cos();
    let smallest = q + 2.0 * p * (phi + 2.0 * std::f64::consts::FRAC_PI_3).cos();
    let null_vector = |lambda: f64| {
        let r: [[f64; 3]; 3] =
            std::array::from_fn(|i| std::array::from_fn(|j| a[i][j] - if i == j { lambda } else { 0.0 }));
        [cross(r[0], r[1]), cross(r[0], r[2]), cross(r[1], r[2])]
            .into_iter()
            .map(|c| (dot(c, c), c))
            .fold((0.0, [0.0; 3]), |best, c| if c.0 > best.0 { c } else { best })
    };
    // Rows of a − λI have length ~p; their cross product has length ~p² × (gap between λ and the
    // other eigenvalues)/p, so a tiny one means the other two eigenvalues are close to λ too.
    let (n2, v) = null_vector(smallest);
    let scale = p * p;
    if n2 > (1e-12 * scale).powi(2) {
        return Some(v.map(|x| x / n2.sqrt()));
    }
    let (l2, u) = null_vector(largest);
    if l2 <= (1e-12 * scale).powi(2) {
        return None;
    }
    let u = u.map(|x| x / l2.sqrt());
    let axis = if u[0].abs() < 0.9 { [1.0, 0.0, 0.0] } else { [0.0, 1.0, 0.0] };
    let w = cross(u, axis);
    let n = dot(w, w).sqrt();
    Some(w.map(|x| x / n))
}

fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
}

fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

#[cfg(test)]
mod tests {
    use super::*;

    fn build(pts: &[[f32; 3]], boxes: &[(usize, Aabb)], cfg: &VoxmConfig) -> (PointGrid, VoxelMap) {
        let mut grid = PointGrid::new(0.02);
        let cells: Vec<VoxelKey> = pts.iter().map(|p| grid.insert(*p, [100, 100, 100])).collect();
        let mut vm = VoxelMap::new(cfg.voxel);
        let regions: Vec<Aabb> = boxes.iter().map(|b| b.1).collect();
        vm.update(&grid, &cells, boxes, &regions, cfg);
        (grid, vm)
    }

    #[test]
    fn voxels_match_containing_then_nearest_box_and_anchor() {
        // A floor plane (z = 0) and a small cube of points on it.
        let mut pts = Vec::new();
        for i in 0..40 {
            for j in 0..40 {
                pts.push([i as f32 * 0.02 + 0.01, j as f32 * 0.02 + 0.01, 0.001]);
            }
        }
        for i in 0..8 {
            for j in 0..8 {
                pts.push([0.3 + i as f32 * 0.02 + 0.01, 0.3 + j as f32 * 0.02 + 0.01, 0.16]);
            }
        }
        let boxes = vec![(7usize, Aabb::new([0.29, 0.29, 0.1], [0.47, 0.47, 0.2]))];
        let cfg = VoxmConfig { voxel: 0.05, max_box_distance: 0.0 };
        let (_, vm) = build(&pts, &boxes, &cfg);
        let labelled: Vec<&Voxel> =
            vm.voxels.iter().zip(&vm.attrs).filter(|(_, a)| a.label() == Some(7)).map(|(v, _)| v).collect();
        assert!(!labelled.is_empty());
        assert!(labelled.iter().all(|v| v.centroid[2] > 0.1), "floor voxels must stay unlabelled");
        let anchor = &vm.voxels[vm.anchors[&7]];
        assert!(anchor.centroid[2] > 0.1);
        // Floor normals are vertical.
        let floor = vm.voxels.iter().position(|v| v.centroid[2] < 0.01 && v.centroid[0] > 0.6).unwrap();
        let floor = vm.attrs[floor].normal;
        assert!(floor[2].abs() > 0.99, "{floor:?}");
        // Neighbour lists are symmetric and sorted by key, `lower` splits them at the voxel's key.
        for (i, ns) in vm.neighbours.iter().enumerate() {
            for &(j, l1, o) in ns {
                assert!(vm.neighbours[j as usize].contains(&(i as u32, l1, 25 - o)));
                let (a, b) = (vm.voxels[i].key, vm.voxels[j as usize].key);
                let mut offsets = neighbour_offsets(26);
                offsets.sort_unstable();
                assert_eq!(offsets[o as usize], [b[0] - a[0], b[1] - a[1], b[2] - a[2]]);
            }
            assert!(ns.windows(2).all(|w| vm.voxels[w[0].0 as usize].key < vm.voxels[w[1].0 as usize].key));
            let lower = ns.iter().filter(|(j, _, _)| vm.voxels[*j as usize].key < vm.voxels[i].key).count();
            assert_eq!(vm.lower[i] as usize, lower);
        }
    }

    #[test]
    fn region_queries_find_exactly_the_voxels_in_range() {
        // Voxels scattered over chunks of both signs; small regions visit the chunks they
        // overlap, a huge one scans the occupied chunks: both must equal a brute-force filter.
        let pts: Vec<[f32; 3]> = (0..400)
            .map(|i| {
                let t = i as f32;
                [(t * 0.37).sin() * 1.3, (t * 0.61).cos() * 0.9, (t * 0.13).sin() * 0.7]
            })
            .collect();
        let cfg = VoxmConfig { voxel: 0.05, max_box_distance: 0.0 };
        let (_, vm) = build(&pts, &[], &cfg);
        let regions = [
            (Aabb::new([-0.3, -0.2, -0.1], [0.4, 0.1, 0.3]), 0.0),
            (Aabb::new([0.5, 0.5, 0.5], [0.52, 0.51, 0.5]), 0.03),
            (Aabb::new([-1e4, -1e4, -1e4], [1e4, 1e4, 1e4]), 0.0),
        ];
        for (b, margin) in regions {
            let lo = key_of(b.min.map(|x| x - margin - vm.size), vm.size);
            let hi = key_of(b.max.map(|x| x + margin + vm.size), vm.size);
            let mut want: Vec<usize> = (0..vm.voxels.len())
                .filter(|&i| (0..3).all(|k| (lo[k]..=hi[k]).contains(&vm.voxels[i].key[k])))
                .collect();
            let mut got = vm.voxels_near(&b, margin);
            got.sort_unstable();
            want.sort_unstable();
            assert_eq!(got, want, "{b:?}");
        }
        assert_eq!(vm.voxels_near(&regions[2].0, 0.0).len(), vm.voxels.len());
    }

    #[test]
    fn closed_form_normals_match_an_iterative_eigen_solver() {
        use nalgebra::{Matrix3, SymmetricEigen};
        // Covariances of noisy planar patches in every orientation, of lines and of blobs,
        // against nalgebra's iterative solver: same eigenvector up to sign wherever the smallest
        // eigenvalue is well separated.
        let mut seed = 0x2545_f491_4f6c_dd1du64;
        let mut rnd = move || {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            (seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        };
        let mut checked = 0;
        for case in 0..2000 {
            let spread = match case % 3 {
                0 => [0.1, 0.08, 0.001],
                1 => [0.2, 0.01, 0.002],
                _ => [0.05, 0.04, 0.03],
            };
            let (ax, ay, az) = (rnd() * 6.0, rnd() * 6.0, rnd() * 6.0);
            let rot = nalgebra::Rotation3::from_euler_angles(ax, ay, az);
            let offset = nalgebra::Vector3::new(rnd() * 8.0, rnd() * 8.0, rnd() * 3.0);
            let mut m = Moments::default();
            for _ in 0..60 {
                let p = rot * nalgebra::Vector3::new(rnd() * spread[0], rnd() * spread[1], rnd() * spread[2])
                    + offset;
                m.add_point([p[0] as f32, p[1] as f32, p[2] as f32]);
            }
            let mean = nalgebra::Vector3::new(m.s[0], m.s[1], m.s[2]) / m.n;
            let e = |k: usize| m.ss[k] / m.n;
            let cov =
                Matrix3::new(e(0), e(1), e(2), e(1), e(3), e(4), e(2), e(4), e(5)) - mean * mean.transpose();
            let eig = SymmetricEigen::new(cov);
            let mut order: Vec<usize> = (0..3).collect();
            order.sort_by(|&i, &j| eig.eigenvalues[i].total_cmp(&eig.eigenvalues[j]));
            let (l0, l1) = (eig.eigenvalues[order[0]], eig.eigenvalues[order[1]]);
            let want = eig.eigenvectors.column(order[0]);
            let got = pca_normal(&m);
            let n = (got.iter().map(|x| x * x).sum::<f32>()).sqrt();
            assert!((n - 1.0).abs() < 1e-5, "not unit: {got:?}");
            if l1 - l0 > 0.05 * l1 {
                let c = (0..3).map(|k| got[k] as f64 * want[k]).sum::<f64>().abs();
                assert!(
                    c > 1.0 - 1e-6,
                    "case {case}: {got:?} vs {want:?} (eigenvalues {:?})",
                    eig.eigenvalues
                );
                checked += 1;
            }
        }
        assert!(checked > 1000, "{checked}");
        // Degenerate inputs: isotropic, a single repeated point, an exact line.
        let mut m = Moments::default();
        for p in [
            [1.0, 0.0, 0.0],
            [-1.0, 0.0, 0.0],
            [0.0, 1.0, 0.0],
            [0.0, -1.0, 0.0],
            [0.0, 0.0, 1.0],
            [0.0, 0.0, -1.0],
        ] {
            m.add_point(p);
        }
        assert_eq!(pca_normal(&m), [0.0, 0.0, 1.0]);
        let mut m = Moments::default();
        (0..5).for_each(|_| m.add_point([0.3, 0.2, 0.1]));
        assert_eq!(pca_normal(&m), [0.0, 0.0, 1.0]);
        let mut m = Moments::default();
        (0..5).for_each(|i| m.add_point([i as f32 * 0.01, 0.0, 0.0]));
        let n = pca_normal(&m);
        assert!(n[0].abs() < 1e-6 && ((n[1] * n[1] + n[2] * n[2]).sqrt() - 1.0).abs() < 1e-5, "{n:?}");
    }

    #[test]
    fn box_index_gives_the_closest_box_of_all_boxes() {
        // Nested, overlapping, touching and far boxes; points inside, near and between them.
        let boxes: Vec<(usize, Aabb)> = (0..40)
            .map(|i| {
                let t = i as f32;
                let c = [(t * 0.71).sin() * 1.5, (t * 0.37).cos() * 1.2, (t * 0.13).sin() * 0.6];
                let h =
                    [0.05 + (i % 5) as f32 * 0.1, 0.04 + (i % 3) as f32 * 0.2, 0.1 + (i % 4) as f32 * 0.05];
                (
                    i * 3 % 41,
                    Aabb::new(std::array::from_fn(|k| c[k] - h[k]), std::array::from_fn(|k| c[k] + h[k])),
                )
            })
            .collect();
        let all: Vec<u32> = (0..boxes.len() as u32).collect();
        for reach in [0.0, 0.025, 0.3] {
            let index = BoxIndex::new(&boxes, reach, 0.4);
            let mut labelled = 0;
            for i in 0..5000 {
                let t = i as f32;
                let p = [(t * 0.0137).sin() * 2.2, (t * 0.0291).cos() * 1.8, (t * 0.0071).sin() * 1.0];
                let want = closest_box(p, &boxes, &all, reach);
                assert_eq!(closest_box(p, &boxes, index.candidates(p), reach), want, "{p:?} reach {reach}");
                labelled += want.is_some() as usize;
            }
            assert!(labelled > 100, "{labelled}");
        }
    }

    #[test]
    fn a_moved_box_relabels_only_around_it() {
        let pts: Vec<[f32; 3]> =
            (0..50).flat_map(|i| (0..50).map(move |j| [i as f32 * 0.02, j as f32 * 0.02, 0.0])).collect();
        let cfg = VoxmConfig { voxel: 0.05, max_box_distance: 0.0 };
        let first = Aabb::new([0.0, 0.0, -0.1], [0.2, 0.2, 0.1]);
        let (grid, mut vm) = build(&pts, &[(0, first)], &cfg);
        let moved = Aabb::new([0.6, 0.6, -0.1], [0.8, 0.8, 0.1]);
        let change = vm.update(&grid, &[], &[(0, moved)], &[first, moved], &cfg);
        assert!(change.voxels.len() < vm.voxels.len() / 4, "{} of {}", change.voxels.len(), vm.voxels.len());
        for (v, a) in vm.voxels.iter().zip(&vm.attrs) {
            assert_eq!(a.label() == Some(0), moved.contains(v.centroid), "{:?}", v.centroid);
        }
        assert!(moved.contains(vm.voxels[vm.anchors[&0]].centroid));
    }
}
