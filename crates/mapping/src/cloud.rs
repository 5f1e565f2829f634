//! The dense cloud of the keyframes, the one dense cloud of matmap: every keyframe keeps a
//! sub-sampled set of its pixels with valid depth in its own camera frame, placed in the map by
//! its current `world_from_camera` and averaged into cells of `[cloud] point_voxel`. Because the
//! points live in keyframe frames, the cloud follows every pose correction SLAM makes
//! ([`KeyframeCloud::move_keyframes`]); the semantic map labels it and `matmap slam --cloud`
//! writes it.

use std::collections::HashSet;

use matmap_data::depth_fit::{REFERENCE_FOCAL, fit_depth, step_tolerance};
use matmap_data::{Camera, RgbdFrame};
use nalgebra::Isometry3;

use super::config::{CloudConfig, Geometry, TsdfConfig};
use super::lift::transform_points;
use super::tsdf::{SurfacePoint, Tsdf};
use super::voxel::{FastMap, PointAccumulator, PointGrid, VoxelKey};

/// One keyframe's points, in its camera frame, and its pose.
#[derive(Debug, Clone)]
pub struct MappedKeyframe {
    pub timestamp: f64,
    pub world_from_camera: Isometry3<f64>,
    pub points_cam: Vec<[f32; 3]>,
    pub colours: Vec<[u8; 3]>,
    /// Per point, what this keyframe saw there: [`BACKGROUND`] or an object (track index + 1).
    /// Empty: the keyframe gives no evidence (`matmap slam --cloud`).
    pub labels: Vec<u32>,
}

/// The label of a point seen outside every object's segmented box.
pub const BACKGROUND: u32 = 0;

/// The votes of one dense-map cell: how often a keyframe saw it as background and as each object.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct CellVotes {
    pub background: u32,
    /// (track index + 1, votes), sorted by track.
    pub objects: Vec<(u32, u32)>,
}

impl CellVotes {
    pub(crate) fn add(&mut self, label: u32) {
        if label == BACKGROUND {
            self.background += 1;
            return;
        }
        match self.objects.binary_search_by_key(&label, |o| o.0) {
            Ok(at) => self.objects[at].1 += 1,
            Err(at) => self.objects.insert(at, (label, 1)),
        }
    }
    pub(crate) fn remove(&mut self, label: u32) {
        if label == BACKGROUND {
            self.background = self.background.saturating_sub(1);
        } else if let Ok(at) = self.objects.binary_search_by_key(&label, |o| o.0) {
            self.objects[at].1 -= 1;
            if self.objects[at].1 == 0 {
                self.objects.remove(at);
            }
        }
    }
    pub fn is_empty(&self) -> bool {
        self.background == 0 && self.objects.is_empty()
    }
    pub(crate) fn add_all(&mut self, o: &CellVotes) {
        self.background += o.background;
        for &(l, n) in &o.objects {
            match self.objects.binary_search_by_key(&l, |x| x.0) {
                Ok(at) => self.objects[at].1 += n,
                Err(at) => self.objects.insert(at, (l, n)),
            }
        }
    }
    fn remove_all(&mut self, o: &CellVotes) {
        self.background = self.background.saturating_sub(o.background);
        for &(l, n) in &o.objects {
            if let Ok(at) = self.objects.binary_search_by_key(&l, |x| x.0) {
                self.objects[at].1 = self.objects[at].1.saturating_sub(n);
                if self.objects[at].1 == 0 {
                    self.objects.remove(at);
                }
            }
        }
    }
    /// The object (track index) with the most votes among those `live` says count (ties: the
    /// lower index) when its votes reach `background_weight` × the background votes.
    pub fn winner(&self, background_weight: f32, live: impl Fn(usize) -> bool) -> Option<usize> {
        let (label, votes) = self.objects.iter().filter(|(l, _)| live(*l as usize - 1)).fold(
            None::<(u32, u32)>,
            |best, &(l, v)| match best {
                Some((_, bv)) if bv >= v => best,
                _ => Some((l, v)),
            },
        )?;
        (votes as f32 >= background_weight * self.background as f32).then(|| label as usize - 1)
    }
    /// Share of all votes that went to background.
    pub fn background_share(&self) -> f32 {
        let total = self.background + self.objects.iter().map(|o| o.1).sum::<u32>();
        self.background as f32 / total.max(1) as f32
    }
    /// Share of all votes that went to `track`.
    pub fn share(&self, track: usize) -> f32 {
        let total = self.background + self.objects.iter().map(|o| o.1).sum::<u32>();
        let mine = self.objects.iter().find(|o| o.0 as usize == track + 1).map_or(0, |o| o.1);
        mine as f32 / total.max(1) as f32
    }
}

/// One cell of the dense map as `map.state` saves it: its points' sums and its votes.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct SavedCell {
    pub points: PointAccumulator,
    pub votes: CellVotes,
}

/// The keyframes' points and the cell grid they are averaged into.
#[derive(Debug, Clone)]
pub struct KeyframeCloud {
    /// Every keyframe; the first `settled` have settled and hold no points.
    pub keyframes: Vec<MappedKeyframe>,
    pub grid: PointGrid,
    /// The keyframes' votes per cell of `grid` (cells without votes are absent).
    pub votes: FastMap<VoxelKey, CellVotes>,
    /// `[cloud] geometry = "tsdf"`: the keyframes' points are fused into this field and `grid`
    /// holds its extracted surface instead of the points themselves.
    tsdf: Option<Tsdf>,
    /// The surface points each TSDF block put into `grid`, so they can be taken out again.
    extracted: FastMap<VoxelKey, Vec<SurfacePoint>>,
    /// How many of the first keyframes have settled ([`KeyframeCloud::settle`]).
    settled: usize,
}

/// Points of a frame: camera-frame positions, colours and the pixels they came from.
#[derive(Debug, Clone, Default)]
pub struct FrameSamples {
    pub points: Vec<[f32; 3]>,
    pub colours: Vec<[u8; 3]>,
    pub pixels: Vec<[u32; 2]>,
}

/// Every [`sample_stride`]-th pixel (in both directions) with depth in `[min_depth, max_depth]`
/// that is not a flying pixel ([`is_consistent`]), back-projected into the camera frame, with its
/// colour. Pixels inside one of `unfiltered` (`[x_min, y_min, x_max, y_max]` boxes: transparent
/// objects, whose real returns are isolated among holes and see-through depths) skip the
/// flying-pixel test.
pub fn sample_frame(
    frame: &RgbdFrame,
    camera: &Camera,
    cfg: &CloudConfig,
    unfiltered: &[[f32; 4]],
) -> FrameSamples {
    let mut out = FrameSamples::default();
    let exempt = |u: u32, v: u32| {
        let (x, y) = (u as f32, v as f32);
        unfiltered.iter().any(|b| x >= b[0] && x < b[2] && y >= b[1] && y < b[3])
    };
    let stride = sample_stride(cfg.pixel_stride, camera.fx as f32) as usize;
    for v in (0..frame.height()).step_by(stride) {
        for u in (0..frame.width()).step_by(stride) {
            let Some(z) = frame.depth_at(u, v).filter(|z| *z >= cfg.min_depth && *z <= cfg.max_depth) else {
                continue;
            };
            if !is_consistent(frame, u, v, z, cfg, camera.fx as f32) && !exempt(u, v) {
                continue;
            }
            let z = smooth_depth(frame, u, v, z, cfg, camera.fx as f32);
            let p = camera.back_project(u as f64, v as f64, z as f64);
            out.points.push([p[0] as f32, p[1] as f32, p[2] as f32]);
            out.colours.push(frame.rgb.get_pixel(u, v).0);
            out.pixels.push([u, v]);
        }
    }
    out
}

/// The pixel stride of a camera of focal length `fx` (pixels): `pixel_stride` is stated for the
/// [`REFERENCE_FOCAL`] of a 640×480 Kinect, so that every camera samples the scene at the same
/// angular spacing (a 320×240 camera takes every pixel where a 640×480 one takes every second).
/// Never below 1.
pub fn sample_stride(pixel_stride: u32, fx: f32) -> u32 {
    ((pixel_stride as f32 * fx / REFERENCE_FOCAL).round() as u32).max(1)
}

/// The depth of pixel `(u, v)`, measured `z`, denoised by the local plane fit of
/// [`matmap_data::depth_fit::fit_depth`] over `cloud.smooth_radius` pixels, its surface the
/// pixels within `cloud.edge_tolerance` per pixel step.
pub fn smooth_depth(frame: &RgbdFrame, u: u32, v: u32, z: f32, cfg: &CloudConfig, fx: f32) -> f32 {
    fit_depth(frame, u, v, z, cfg.smooth_radius, step_tolerance(cfg.edge_tolerance, z, fx))
}

/// Whether pixel `(u, v)` at depth `z` lies on a surface its neighbours share: at least
/// `edge_min_consistent` of its 8 neighbours within `edge_tolerance · (1 + z²) · 525 / fx`. The
/// tolerance grows with z² as depth noise and disparity quantisation do, and with the angle one
/// pixel spans (a neighbour on a slanted surface lies further in depth at a lower resolution). A
/// flying pixel, mixed from the two sides of a depth edge, agrees with neither; a surface pixel at
/// an object's silhouette still has the neighbours on its own side.
pub fn is_consistent(frame: &RgbdFrame, u: u32, v: u32, z: f32, cfg: &CloudConfig, fx: f32) -> bool {
    if cfg.edge_min_consistent == 0 {
        return true;
    }
    let tolerance = step_tolerance(cfg.edge_tolerance, z, fx);
    let mut agree = 0;
    for dv in -1i64..=1 {
        for du in -1i64..=1 {
            let (nu, nv) = (u as i64 + du, v as i64 + dv);
            if (du, dv) == (0, 0)
                || nu < 0
                || nv < 0
                || nu >= frame.width() as i64
                || nv >= frame.height() as i64
            {
                continue;
            }
            if frame.depth_at(nu as u32, nv as u32).is_some_and(|n| (n - z).abs() <= tolerance) {
                agree += 1;
                if agree >= cfg.edge_min_consistent {
                    return true;
                }
            }
        }
    }
    false
}

impl KeyframeCloud {
    pub fn new(point_voxel: f32) -> Self {
        KeyframeCloud {
            keyframes: Vec::new(),
            grid: PointGrid::new(point_voxel),
            votes: FastMap::default(),
            tsdf: None,
            extracted: FastMap::default(),
            settled: 0,
        }
    }

    /// The cloud `[cloud] geometry` asks for: raw points, or the surface of a TSDF.
    pub fn with_config(cloud: &CloudConfig, tsdf: &TsdfConfig) -> Self {
        let mut c = KeyframeCloud::new(cloud.point_voxel);
        if cloud.geometry == Geometry::Tsdf {
            c.tsdf = Some(Tsdf::new(tsdf));
        }
        c
    }

    /// The cloud of a resumed map. Once keyframes have settled, the saved cells are the map (the
    /// live keyframes' points are in them already, the settled ones' only there); otherwise the
    /// map is rebuilt from the keyframes (a TSDF by integrating every keyframe again).
    pub fn restore(
        cloud: &CloudConfig,
        tsdf: &TsdfConfig,
        keyframes: Vec<MappedKeyframe>,
        settled: usize,
        cells: Vec<(VoxelKey, SavedCell)>,
    ) -> Self {
        let mut c = KeyframeCloud::with_config(cloud, tsdf);
        let mut changed = Vec::new();
        if c.tsdf.is_some() || settled == 0 {
            for k in keyframes {
                c.add(k, &mut changed);
            }
            return c;
        }
        for (key, cell) in cells {
            c.grid.cells.insert(key, cell.points);
            if !cell.votes.is_empty() {
                c.votes.insert(key, cell.votes);
            }
        }
        c.keyframes = keyframes;
        c.settled = settled.min(c.keyframes.len());
        c
    }

    /// The dense map's cells with their votes, sorted by key: what `map.state` saves once
    /// keyframes have settled (before that, the keyframes rebuild the map and nothing is saved).
    pub fn saved_cells(&self) -> Vec<(VoxelKey, SavedCell)> {
        if self.tsdf.is_some() || self.settled == 0 {
            return Vec::new();
        }
        self.grid
            .sorted_keys()
            .into_iter()
            .map(|k| {
                let votes = self.votes.get(&k).cloned().unwrap_or_default();
                (k, SavedCell { points: self.grid.cells[&k], votes })
            })
            .collect()
    }

    /// How many of the first keyframes have settled.
    pub fn settled(&self) -> usize {
        self.settled
    }

    /// Settles every keyframe but the newest `live` (points geometry only; a TSDF keeps all its
    /// keyframes). A settled keyframe's points stay in the map's cells where its pose put them;
    /// its own copies (points, colours, labels) are dropped, and later pose corrections and
    /// relabelling leave it alone. Returns how many keyframes settled now.
    pub fn settle(&mut self, live: usize) -> usize {
        if self.tsdf.is_some() {
            return 0;
        }
        let mut n = 0;
        while self.keyframes.len() - self.settled > live {
            let k = &mut self.keyframes[self.settled];
            k.points_cam = Vec::new();
            k.colours = Vec::new();
            k.labels = Vec::new();
            self.settled += 1;
            n += 1;
        }
        n
    }

    /// Whether keyframe `i` has settled ([`Self::settle`]).
    pub fn is_settled(&self, i: usize) -> bool {
        i < self.settled
    }

    /// The votes of the cells within `radius` cells (Chebyshev distance) of `cell`, summed: a
    /// keyframe samples a surface more sparsely than the cells are small, so one cell alone holds
    /// the votes of only some of the keyframes that saw its surface.
    pub fn votes_near(&self, cell: &VoxelKey, radius: u32) -> CellVotes {
        let r = radius as i32;
        let mut out = CellVotes::default();
        for dz in -r..=r {
            for dy in -r..=r {
                for dx in -r..=r {
                    if let Some(v) = self.votes.get(&[cell[0] + dx, cell[1] + dy, cell[2] + dz]) {
                        out.add_all(v);
                    }
                }
            }
        }
        out
    }

    /// The fused field, when the geometry is a TSDF.
    pub fn tsdf(&self) -> Option<&Tsdf> {
        self.tsdf.as_ref()
    }

    fn put(&mut self, p: [f32; 3], c: [u8; 3], label: Option<u32>, changed: &mut Vec<VoxelKey>) {
        let key = self.grid.insert(p, c);
        if let Some(l) = label {
            self.votes.entry(key).or_default().add(l);
        }
        changed.push(key);
    }

    fn take(&mut self, p: [f32; 3], c: [u8; 3], label: Option<u32>, changed: &mut Vec<VoxelKey>) {
        let key = self.grid.remove(p, c);
        if let Some(l) = label
            && let Some(v) = self.votes.get_mut(&key)
        {
            v.remove(l);
            if v.is_empty() {
                self.votes.remove(&key);
            }
        }
        changed.push(key);
    }

    /// Puts keyframe `i`'s points into the map at its current pose (`sign` 1) or takes them out
    /// (`sign` −1): into the cells directly, or into the TSDF.
    fn place(&mut self, i: usize, sign: f32, changed: &mut Vec<VoxelKey>) {
        let k = &self.keyframes[i];
        let world = transform_points(&k.points_cam, &k.world_from_camera);
        if let Some(tsdf) = &mut self.tsdf {
            let t = k.world_from_camera.translation.vector;
            tsdf.integrate([t.x as f32, t.y as f32, t.z as f32], &world, &k.colours, &k.labels, sign);
            return;
        }
        let (colours, labels) = (k.colours.clone(), k.labels.clone());
        for (j, (p, c)) in world.into_iter().zip(colours).enumerate() {
            if sign > 0.0 {
                self.put(p, c, labels.get(j).copied(), changed);
            } else {
                self.take(p, c, labels.get(j).copied(), changed);
            }
        }
    }

    /// Re-extracts the TSDF surface where the field changed; the cells it leaves and enters are
    /// appended to `changed`.
    fn refresh_surface(&mut self, changed: &mut Vec<VoxelKey>) {
        let Some(tsdf) = &mut self.tsdf else { return };
        let dirty = tsdf.take_dirty();
        let fresh = tsdf.extract_blocks(&dirty);
        for (b, points) in dirty.into_iter().zip(fresh) {
            for s in self.extracted.remove(&b).unwrap_or_default() {
                let key = self.grid.remove(s.p, s.colour);
                if !s.votes.is_empty()
                    && let Some(v) = self.votes.get_mut(&key)
                {
                    v.remove_all(&s.votes);
                    if v.is_empty() {
                        self.votes.remove(&key);
                    }
                }
                changed.push(key);
            }
            for s in &points {
                let key = self.grid.insert(s.p, s.colour);
                if !s.votes.is_empty() {
                    self.votes.entry(key).or_default().add_all(&s.votes);
                }
                changed.push(key);
            }
            if !points.is_empty() {
                self.extracted.insert(b, points);
            }
        }
    }

    /// Gives keyframe `i` new point labels: its points leave the map with their old votes and
    /// come back with the new ones (cells appended to `changed`).
    pub fn relabel(&mut self, i: usize, labels: Vec<u32>, changed: &mut Vec<VoxelKey>) {
        if self.is_settled(i) {
            return;
        }
        self.place(i, -1.0, changed);
        self.keyframes[i].labels = labels;
        self.place(i, 1.0, changed);
        self.refresh_surface(changed);
    }

    /// Adds a keyframe; the cells its points fall into are appended to `changed`. Returns its
    /// index.
    pub fn add(&mut self, keyframe: MappedKeyframe, changed: &mut Vec<VoxelKey>) -> usize {
        changed.reserve(keyframe.points_cam.len());
        self.keyframes.push(keyframe);
        let i = self.keyframes.len() - 1;
        self.place(i, 1.0, changed);
        self.refresh_surface(changed);
        i
    }

    /// Gives the keyframes the poses `poses` (one per keyframe, in order): the points of every
    /// keyframe whose pose moved by at least `min_translation` metres or `min_rotation_deg`
    /// degrees leave their old cells for new ones (both appended to `changed`). Returns the
    /// indices of the keyframes that moved.
    pub fn move_keyframes(
        &mut self,
        poses: &[Isometry3<f64>],
        min_translation: f64,
        min_rotation_deg: f64,
        changed: &mut Vec<VoxelKey>,
    ) -> HashSet<usize> {
        let mut moved = HashSet::new();
        for (i, p) in poses.iter().enumerate().take(self.keyframes.len()).skip(self.settled) {
            let d = self.keyframes[i].world_from_camera.inverse() * p;
            if d.translation.vector.norm() < min_translation
                && d.rotation.angle().to_degrees() < min_rotation_deg
            {
                continue;
            }
            self.place(i, -1.0, changed);
            self.keyframes[i].world_from_camera = *p;
            self.place(i, 1.0, changed);
            moved.insert(i);
        }
        self.refresh_surface(changed);
        moved
    }

    /// Each keyframe's current pose.
    pub fn poses(&self) -> Vec<Isometry3<f64>> {
        self.keyframes.iter().map(|k| k.world_from_camera).collect()
    }

    /// Number of occupied cells (points of the written cloud).
    pub fn len(&self) -> usize {
        self.grid.len()
    }

    pub fn is_empty(&self) -> bool {
        self.grid.is_empty()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::MappingConfig;

    #[test]
    fn the_stride_keeps_the_angular_spacing_of_the_reference_camera() {
        // A 640×480 Kinect (fx 520.9) keeps the stated stride, a 320×240 camera halves it, and a
        // stride never falls to 0.
        assert_eq!(sample_stride(2, 520.9), 2);
        assert_eq!(sample_stride(2, 260.5), 1);
        assert_eq!(sample_stride(4, 260.5), 2);
        assert_eq!(sample_stride(1, 10.0), 1);
        assert_eq!(sample_stride(2, 1050.0), 4);
    }

    #[test]
    fn smoothing_follows_the_cloud_config() {
        // A 9×9 patch at 2 m with one pixel 1 cm deep: the fit pulls it back, radius 0 leaves it.
        let (w, h) = (9u32, 9u32);
        let mut depth = vec![2.0f32; (w * h) as usize];
        depth[(4 * w + 4) as usize] = 2.01;
        let frame =
            RgbdFrame { timestamp: 0.0, depth_timestamp: 0.0, rgb: image::RgbImage::new(w, h), depth };
        let cfg = MappingConfig::default().cloud;
        assert!(cfg.smooth_radius > 0);
        let s = smooth_depth(&frame, 4, 4, 2.01, &cfg, REFERENCE_FOCAL);
        assert!((s - 2.0).abs() < 0.001, "{s}");
        let off = CloudConfig { smooth_radius: 0, ..cfg };
        assert_eq!(smooth_depth(&frame, 4, 4, 2.01, &off, REFERENCE_FOCAL), 2.01);
    }

    #[test]
    fn flying_pixels_between_two_surfaces_are_dropped_and_both_surfaces_kept() {
        // 20×10 pixels: a wall at 2 m (columns 10..), an object at 1 m (columns ..9) and, in
        // column 9, flying pixels at 1.5 m mixed from the two.
        let (w, h) = (20u32, 10u32);
        let mut depth = vec![2.0f32; (w * h) as usize];
        for v in 0..h {
            for u in 0..9 {
                depth[(v * w + u) as usize] = 1.0;
            }
            depth[(v * w + 9) as usize] = 1.5;
        }
        let frame =
            RgbdFrame { timestamp: 0.0, depth_timestamp: 0.0, rgb: image::RgbImage::new(w, h), depth };
        let cfg = MappingConfig::default().cloud;
        assert!(cfg.edge_min_consistent > 0);
        for v in 0..h {
            assert!(!is_consistent(&frame, 9, v, 1.5, &cfg, REFERENCE_FOCAL), "flying pixel at row {v} kept");
            // The object's silhouette column and the wall's first column keep their own side.
            assert!(
                is_consistent(&frame, 8, v, 1.0, &cfg, REFERENCE_FOCAL),
                "object edge at row {v} dropped"
            );
            assert!(is_consistent(&frame, 10, v, 2.0, &cfg, REFERENCE_FOCAL), "wall edge at row {v} dropped");
        }
        let off = CloudConfig { edge_min_consistent: 0, ..cfg.clone() };
        assert!(is_consistent(&frame, 9, 5, 1.5, &off, REFERENCE_FOCAL));
        // At a hundredth of the focal length the tolerance is a hundred times wider (0.8 m at
        // 1.5 m): the mix agrees with both sides.
        assert!(is_consistent(&frame, 9, 5, 1.5, &cfg, REFERENCE_FOCAL / 100.0));
        let camera =
            Camera { fx: 10.0, fy: 10.0, cx: 10.0, cy: 5.0, width: w, height: h, depth_scale: 1000.0 };
        let kept = sample_frame(&frame, &camera, &CloudConfig { pixel_stride: 1, ..cfg.clone() }, &[]);
        assert_eq!(kept.points.len(), ((w - 1) * h) as usize);
        assert!(kept.pixels.iter().all(|p| p[0] != 9));
        // Inside a transparent object's box the mixed column stays.
        let glass = [9.0, 0.0, 10.0, h as f32];
        let kept = sample_frame(&frame, &camera, &CloudConfig { pixel_stride: 1, ..cfg }, &[glass]);
        assert_eq!(kept.points.len(), (w * h) as usize);
    }

    /// Settling keeps the map's cells and votes exactly, frees the keyframe's points, leaves it
    /// out of later pose corrections, and a cloud restored from the settled layer and the live
    /// keyframes is the same cloud.
    #[test]
    fn settled_keyframes_keep_their_cells_and_drop_their_points() {
        let keyframe = |x: f32, label: u32| MappedKeyframe {
            timestamp: x as f64,
            world_from_camera: Isometry3::translation(x as f64, 0.0, 0.0),
            points_cam: vec![[0.01, 0.01, 1.01], [0.2, 0.01, 1.01], [0.5, 0.3, 2.0]],
            colours: vec![[10, 20, 30], [40, 50, 60], [70, 80, 90]],
            labels: vec![label, BACKGROUND, label],
        };
        let mut cloud = KeyframeCloud::new(0.02);
        let mut changed = Vec::new();
        for (i, x) in [0.0f32, 0.1, 0.3, 0.7].iter().enumerate() {
            cloud.add(keyframe(*x, i as u32 % 2 + 1), &mut changed);
        }
        let (grid, votes) = (cloud.grid.clone(), cloud.votes.clone());
        assert_eq!(cloud.settle(2), 2);
        assert_eq!(cloud.settle(2), 0, "nothing more to settle");
        assert!(cloud.is_settled(1) && !cloud.is_settled(2));
        assert!(cloud.keyframes[0].points_cam.is_empty() && cloud.keyframes[1].labels.is_empty());
        assert_eq!(cloud.grid.points(), grid.points());
        assert_eq!(cloud.votes, votes);
        // A pose correction moves only the live keyframes; relabelling a settled one does nothing.
        let mut poses = cloud.poses();
        for p in &mut poses {
            p.translation.vector.y += 1.0;
        }
        let moved = cloud.move_keyframes(&poses, 0.001, 0.1, &mut changed);
        assert_eq!(moved, [2, 3].into_iter().collect());
        assert_eq!(cloud.keyframes[0].world_from_camera.translation.vector.y, 0.0);
        cloud.relabel(0, vec![], &mut changed);
        // Restoring from the settled layer and the keyframes gives the same cells and votes.
        let cfg = crate::config::MappingConfig::default();
        let mut restored = KeyframeCloud::restore(
            &cfg.cloud,
            &cfg.tsdf,
            cloud.keyframes.clone(),
            cloud.settled(),
            cloud.saved_cells(),
        );
        assert_eq!(restored.grid.points(), cloud.grid.points());
        assert_eq!(restored.votes, cloud.votes);
        assert_eq!(restored.settled(), 2);
        // The restored live keyframes are in place: moving them back leaves the original cells.
        let back: Vec<_> =
            restored.poses().iter().map(|p| p * Isometry3::translation(0.0, -1.0, 0.0)).collect();
        restored.move_keyframes(&back, 0.001, 0.1, &mut changed);
        let ((a, _), (b, _)) = (restored.grid.points(), grid.points());
        assert_eq!(a.len(), b.len());
        assert!(a.iter().zip(&b).all(|(p, q)| (0..3).all(|k| (p[k] - q[k]).abs() < 1e-5)));
    }

    #[test]
    fn relabelled_keyframes_move_their_votes() {
        let keyframe = |labels: Vec<u32>| MappedKeyframe {
            timestamp: 0.0,
            world_from_camera: Isometry3::identity(),
            points_cam: vec![[0.01, 0.01, 1.01], [0.01, 0.01, 1.01], [0.5, 0.01, 1.01]],
            colours: vec![[10, 10, 10]; 3],
            labels,
        };
        let mut cloud = KeyframeCloud::new(0.02);
        let mut changed = Vec::new();
        cloud.add(keyframe(vec![3, 3, 3]), &mut changed);
        cloud.add(keyframe(vec![BACKGROUND, 3, 3]), &mut changed);
        let cell = crate::voxel::key_of([0.01, 0.01, 1.01], 0.02);
        assert_eq!(cloud.votes[&cell], CellVotes { background: 1, objects: vec![(3, 3)] });
        changed.clear();
        cloud.relabel(0, vec![BACKGROUND, BACKGROUND, 3], &mut changed);
        assert_eq!(cloud.votes[&cell], CellVotes { background: 3, objects: vec![(3, 1)] });
        assert_eq!(cloud.keyframes[0].labels, vec![BACKGROUND, BACKGROUND, 3]);
        assert!(changed.contains(&cell));
        assert_eq!(cloud.len(), 2, "the points stay: two cells");
    }
}
