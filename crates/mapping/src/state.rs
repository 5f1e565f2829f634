//! `map.state`: everything `matmap map --resume` needs to continue a run — keyframes (camera-frame
//! points), objects with their observations, the trajectory so far, per-keyframe timings and how
//! many frames were consumed. Little-endian binary, LZ4-compressed, written atomically after every
//! keyframe, so a killed run resumes from its last keyframe.
//!
//! Layout: the 8-byte magic, a `u64` FNV-1a checksum of everything after it, then the
//! LZ4 block. FNV-1a changes with any single changed byte (each step is a bijection of the hash),
//! so a flipped bit is refused instead of silently changing the map. The body starts with the
//! mapping config's fingerprint and the inputs' fingerprint (sequence, poses, detections), which
//! `--resume` compares with the current run's.

use std::path::Path;

use matmap_data::Material;
use matmap_data::manifest::fnv1a64;
use matmap_data::trajectory::StampedPose;
use nalgebra::{Isometry3, Quaternion, Translation3, UnitQuaternion};

use super::aabb::Aabb;
use super::cloud::{CellVotes, SavedCell};
use super::fusion::{ObjectTrack, Observation};
use super::lift::LiftedDetection;
use super::map::MappedKeyframe;
use super::room_planes::{RoomPlane, RoomPlanes};
use super::voxel::{PointAccumulator, VoxelKey};
use crate::error::{MappingError, Result};
use matmap_data::profile::KeyframeTimes;

/// Format 02 added the `cloud` stage time, 03 the per-point labels, 04 the checksum and the
/// inputs' fingerprint, 05 the room planes, 06 the dense map's cells and the settled keyframes;
/// earlier states are refused with a clear message.
pub const MAGIC: &[u8; 8] = b"MMAPST06";

/// The resumable part of a mapping run.
#[derive(Debug, Clone, Default)]
pub struct MapState {
    /// Frames of the source already consumed.
    pub frames_done: usize,
    pub frames_without_pose: usize,
    pub keyframes: Vec<MappedKeyframe>,
    pub tracks: Vec<ObjectTrack>,
    pub classes: Vec<String>,
    pub trajectory: Vec<StampedPose>,
    pub times: Vec<KeyframeTimes>,
    /// Last keyframe of the motion policy: (pose, frame index).
    pub policy_last: Option<(Isometry3<f64>, usize)>,
    /// The floor and walls found so far.
    pub room_planes: RoomPlanes,
    /// How many of the first keyframes have settled (they hold no points of their own).
    pub settled_keyframes: usize,
    /// The dense map's cells with their votes once keyframes have settled (`points` geometry);
    /// empty otherwise, when the keyframes rebuild the map.
    pub cells: Vec<(VoxelKey, SavedCell)>,
    /// Fingerprint of the mapping config the state was made with.
    pub config_hash: u64,
    /// Fingerprint of the run's inputs (sequence, pose source, detection source).
    pub inputs_hash: u64,
}

struct W(Vec<u8>);

impl W {
    fn u64(&mut self, v: u64) {
        self.0.extend_from_slice(&v.to_le_bytes());
    }
    fn f64(&mut self, v: f64) {
        self.0.extend_from_slice(&v.to_le_bytes());
    }
    fn f32(&mut self, v: f32) {
        self.0.extend_from_slice(&v.to_le_bytes());
    }
    fn str(&mut self, s: &str) {
        self.u64(s.len() as u64);
        self.0.extend_from_slice(s.as_bytes());
    }
    fn pose(&mut self, p: &Isometry3<f64>) {
        let t = p.translation.vector;
        let q = p.rotation.quaternion();
        for v in [t.x, t.y, t.z, q.i, q.j, q.k, q.w] {
            self.f64(v);
        }
    }
    fn points(&mut self, pts: &[[f32; 3]]) {
        self.u64(pts.len() as u64);
        for p in pts {
            p.iter().for_each(|c| self.f32(*c));
        }
    }
}

struct R<'a> {
    b: &'a [u8],
    at: usize,
}

impl R<'_> {
    fn take(&mut self, n: usize) -> std::result::Result<&[u8], String> {
        let end = self.at.checked_add(n).filter(|e| *e <= self.b.len()).ok_or("truncated state")?;
        let s = &self.b[self.at..end];
        self.at = end;
        Ok(s)
    }
    fn u64(&mut self) -> std::result::Result<u64, String> {
        Ok(u64::from_le_bytes(self.take(8)?.try_into().expect("8 bytes")))
    }
    fn len(&mut self, elem: usize) -> std::result::Result<usize, String> {
        let n = self.u64()? as usize;
        // A corrupt length cannot make us allocate more than the bytes that remain.
        if n.saturating_mul(elem.max(1)) > self.b.len() - self.at {
            return Err("corrupt length".into());
        }
        Ok(n)
    }
    fn i32(&mut self) -> std::result::Result<i32, String> {
        Ok(i32::from_le_bytes(self.take(4)?.try_into().expect("4 bytes")))
    }
    // A state never holds NaN or infinity: a non-finite number is corruption.
    fn f64(&mut self) -> std::result::Result<f64, String> {
        let v = f64::from_le_bytes(self.take(8)?.try_into().expect("8 bytes"));
        if v.is_finite() { Ok(v) } else { Err("corrupt state: a non-finite number".into()) }
    }
    fn f32(&mut self) -> std::result::Result<f32, String> {
        let v = f32::from_le_bytes(self.take(4)?.try_into().expect("4 bytes"));
        if v.is_finite() { Ok(v) } else { Err("corrupt state: a non-finite number".into()) }
    }
    fn str(&mut self) -> std::result::Result<String, String> {
        let n = self.len(1)?;
        String::from_utf8(self.take(n)?.to_vec()).map_err(|_| "bad string".into())
    }
    fn pose(&mut self) -> std::result::Result<Isometry3<f64>, String> {
        let mut v = [0f64; 7];
        for x in &mut v {
            *x = self.f64()?;
        }
        let q = Quaternion::new(v[6], v[3], v[4], v[5]);
        if (q.norm() - 1.0).abs() > 1e-6 {
            return Err(format!(
                "corrupt state: a pose rotation of norm {} (not a unit quaternion)",
                q.norm()
            ));
        }
        // Taken as written (already unit), so that a state decodes and re-encodes bit for bit.
        let q = UnitQuaternion::new_unchecked(q);
        Ok(Isometry3::from_parts(Translation3::new(v[0], v[1], v[2]), q))
    }
    fn points(&mut self) -> std::result::Result<Vec<[f32; 3]>, String> {
        let n = self.len(12)?;
        (0..n).map(|_| Ok([self.f32()?, self.f32()?, self.f32()?])).collect()
    }
}

/// Borrowed view of a run, for writing without copying the map.
pub struct StateView<'a> {
    pub frames_done: usize,
    pub frames_without_pose: usize,
    pub keyframes: &'a [MappedKeyframe],
    pub tracks: &'a [ObjectTrack],
    pub classes: &'a [String],
    pub trajectory: &'a [StampedPose],
    pub times: &'a [KeyframeTimes],
    pub policy_last: Option<(Isometry3<f64>, usize)>,
    pub room_planes: &'a RoomPlanes,
    pub settled_keyframes: usize,
    pub cells: &'a [(VoxelKey, SavedCell)],
    pub config_hash: u64,
    pub inputs_hash: u64,
}

impl StateView<'_> {
    pub fn encode(&self) -> Vec<u8> {
        let mut w = W(Vec::new());
        w.u64(self.config_hash);
        w.u64(self.inputs_hash);
        w.u64(self.frames_done as u64);
        w.u64(self.frames_without_pose as u64);
        w.u64(self.keyframes.len() as u64);
        for k in self.keyframes {
            w.f64(k.timestamp);
            w.pose(&k.world_from_camera);
            w.points(&k.points_cam);
            w.0.extend(k.colours.iter().flatten());
            w.u64(k.labels.len() as u64);
            k.labels.iter().for_each(|l| w.0.extend(l.to_le_bytes()));
        }
        w.u64(self.classes.len() as u64);
        self.classes.iter().for_each(|c| w.str(c));
        w.u64(self.tracks.len() as u64);
        for t in self.tracks {
            w.u64(t.id as u64);
            w.str(&t.class);
            t.world_box.min.iter().chain(&t.world_box.max).for_each(|c| w.f32(*c));
            w.u64(t.observations.len() as u64);
            for o in &t.observations {
                w.u64(o.keyframe as u64);
                w.f32(o.score);
                w.0.push(o.material.index());
                match &o.probs {
                    Some(p) => {
                        w.u64(p.len() as u64);
                        p.iter().for_each(|x| w.f32(*x));
                    }
                    None => w.u64(u64::MAX),
                }
                w.points(&o.lifted.points_cam);
            }
        }
        w.u64(self.trajectory.len() as u64);
        for p in self.trajectory {
            w.f64(p.timestamp);
            w.pose(&p.world_from_camera);
        }
        w.u64(self.times.len() as u64);
        for t in self.times {
            for v in [t.obj, t.mcn, t.vslam, t.cloud, t.voxm, t.propagation] {
                w.f64(v);
            }
        }
        match &self.policy_last {
            Some((p, i)) => {
                w.u64(*i as u64);
                w.pose(p);
            }
            None => w.u64(u64::MAX),
        }
        w.u64(self.room_planes.planes.len() as u64);
        for p in &self.room_planes.planes {
            p.normal.iter().for_each(|x| w.f64(*x));
            w.f64(p.d);
            w.u64(p.views as u64);
        }
        match &self.room_planes.floor {
            Some((n, d)) => {
                w.u64(1);
                n.iter().for_each(|x| w.f64(*x));
                w.f64(*d);
            }
            None => w.u64(0),
        }
        w.u64(self.settled_keyframes as u64);
        w.u64(self.cells.len() as u64);
        for (key, cell) in self.cells {
            key.iter().for_each(|k| w.0.extend(k.to_le_bytes()));
            cell.points.sum.iter().for_each(|x| w.f64(*x));
            cell.points.rgb.iter().for_each(|x| w.u64(*x));
            w.u64(cell.points.count as u64);
            w.u64(cell.votes.background as u64);
            w.u64(cell.votes.objects.len() as u64);
            for (label, n) in &cell.votes.objects {
                w.u64(*label as u64);
                w.u64(*n as u64);
            }
        }
        let payload = lz4_flex::compress_prepend_size(&w.0);
        let mut out = MAGIC.to_vec();
        out.extend(fnv1a64(&payload).to_le_bytes());
        out.extend(payload);
        out
    }

    pub fn save(&self, path: &Path) -> Result<()> {
        Ok(matmap_data::fsutil::write_atomic(path, &self.encode())?)
    }
}

impl MapState {
    pub fn view(&self) -> StateView<'_> {
        StateView {
            frames_done: self.frames_done,
            frames_without_pose: self.frames_without_pose,
            keyframes: &self.keyframes,
            tracks: &self.tracks,
            classes: &self.classes,
            trajectory: &self.trajectory,
            times: &self.times,
            policy_last: self.policy_last,
            room_planes: &self.room_planes,
            settled_keyframes: self.settled_keyframes,
            cells: &self.cells,
            config_hash: self.config_hash,
            inputs_hash: self.inputs_hash,
        }
    }

    pub fn decode(bytes: &[u8]) -> std::result::Result<MapState, String> {
        let body = match bytes.strip_prefix(MAGIC.as_slice()) {
            Some(body) => body,
            None if bytes.starts_with(b"MMAPST") => {
                return Err(format!(
                    "map state format {} is not this matmap's ({}): map the sequence again without --resume",
                    String::from_utf8_lossy(&bytes[..8.min(bytes.len())]),
                    String::from_utf8_lossy(MAGIC)
                ));
            }
            None => return Err("not a matmap map state (bad magic)".into()),
        };
        let (sum, payload) = body.split_at_checked(8).ok_or("truncated state")?;
        let sum = u64::from_le_bytes(sum.try_into().expect("8 bytes"));
        if fnv1a64(payload) != sum {
            return Err(
                "corrupt state: the checksum does not match (the file was damaged after it was written)"
                    .into(),
            );
        }
        // LZ4 expands at most ~255× (one byte can stand for 255 copies), so a larger declared size
        // is corrupt: refused before it is allocated.
        let declared =
            payload.get(..4).map_or(0, |b| u32::from_le_bytes(b.try_into().expect("4 bytes")) as usize);
        if declared > payload.len().saturating_mul(255) + 64 {
            return Err(format!("corrupt state: {declared} bytes declared for {} compressed", payload.len()));
        }
        let raw = lz4_flex::decompress_size_prepended(payload).map_err(|e| format!("corrupt state: {e}"))?;
        let mut r = R { b: &raw, at: 0 };
        let mut s = MapState {
            config_hash: r.u64()?,
            inputs_hash: r.u64()?,
            frames_done: r.u64()? as usize,
            frames_without_pose: r.u64()? as usize,
            ..Default::default()
        };
        for _ in 0..r.len(8)? {
            let timestamp = r.f64()?;
            let pose = r.pose()?;
            let points_cam = r.points()?;
            let colours = r.take(points_cam.len() * 3)?.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect();
            let n = r.len(4)?;
            if n != 0 && n != points_cam.len() {
                return Err("keyframe labels do not match its points".into());
            }
            let labels = r
                .take(n * 4)?
                .chunks_exact(4)
                .map(|c| u32::from_le_bytes([c[0], c[1], c[2], c[3]]))
                .collect();
            s.keyframes.push(MappedKeyframe {
                timestamp,
                world_from_camera: pose,
                points_cam,
                colours,
                labels,
            });
        }
        for _ in 0..r.len(8)? {
            s.classes.push(r.str()?);
        }
        for _ in 0..r.len(8)? {
            let id = r.u64()? as i32;
            let class = r.str()?;
            let mut b = [0f32; 6];
            for x in &mut b {
                *x = r.f32()?;
            }
            let mut observations = Vec::new();
            for _ in 0..r.len(8)? {
                let keyframe = r.u64()? as usize;
                if keyframe >= s.keyframes.len() {
                    return Err("observation of an unknown keyframe".into());
                }
                let score = r.f32()?;
                let material = Material::from_index(r.take(1)?[0]).ok_or("bad material index")?;
                let n = r.u64()?;
                let probs = if n == u64::MAX {
                    None
                } else {
                    if n > 64 {
                        return Err("corrupt probability vector".into());
                    }
                    Some((0..n).map(|_| r.f32()).collect::<std::result::Result<Vec<_>, _>>()?)
                };
                let lifted = LiftedDetection { points_cam: r.points()? };
                observations.push(Observation { keyframe, lifted, score, material, probs });
            }
            let world_box = Aabb::new([b[0], b[1], b[2]], [b[3], b[4], b[5]]);
            s.tracks.push(ObjectTrack { id, class, observations, world_box });
        }
        if s.keyframes.iter().flat_map(|k| &k.labels).any(|&l| l as usize > s.tracks.len()) {
            return Err("a keyframe label names an unknown object".into());
        }
        for _ in 0..r.len(64)? {
            let t = r.f64()?;
            s.trajectory.push(StampedPose::new(t, r.pose()?));
        }
        for _ in 0..r.len(48)? {
            s.times.push(KeyframeTimes {
                obj: r.f64()?,
                mcn: r.f64()?,
                vslam: r.f64()?,
                cloud: r.f64()?,
                voxm: r.f64()?,
                propagation: r.f64()?,
            });
        }
        let i = r.u64()?;
        if i != u64::MAX {
            s.policy_last = Some((r.pose()?, i as usize));
        }
        for _ in 0..r.len(40)? {
            let normal = [r.f64()?, r.f64()?, r.f64()?];
            let d = r.f64()?;
            let views = r.u64()? as u32;
            s.room_planes.planes.push(RoomPlane { normal, d, views });
        }
        match r.u64()? {
            0 => {}
            1 => s.room_planes.floor = Some(([r.f64()?, r.f64()?, r.f64()?], r.f64()?)),
            _ => return Err("corrupt floor record".into()),
        }
        s.settled_keyframes = r.u64()? as usize;
        if s.settled_keyframes > s.keyframes.len()
            || s.keyframes[..s.settled_keyframes].iter().any(|k| !k.points_cam.is_empty())
        {
            return Err("corrupt state: the settled keyframes are not the first ones, without points".into());
        }
        for _ in 0..r.len(80)? {
            let key = [r.i32()?, r.i32()?, r.i32()?];
            let mut points = PointAccumulator::default();
            for x in &mut points.sum {
                *x = r.f64()?;
            }
            for x in &mut points.rgb {
                *x = r.u64()?;
            }
            points.count = u32::try_from(r.u64()?).map_err(|_| "corrupt cell count")?;
            let mut votes = CellVotes {
                background: u32::try_from(r.u64()?).map_err(|_| "corrupt cell votes")?,
                objects: Vec::new(),
            };
            for _ in 0..r.len(16)? {
                let label = r.u64()?;
                let n = r.u64()?;
                if label == 0 || label as usize > s.tracks.len() || n > u32::MAX as u64 {
                    return Err("a cell votes for an unknown object".into());
                }
                votes.objects.push((label as u32, n as u32));
            }
            if !points.sum.iter().all(|x| x.is_finite()) || points.count == 0 {
                return Err("corrupt cell".into());
            }
            if s.cells.last().is_some_and(|(k, _)| *k >= key) {
                return Err("corrupt state: the cells are not in key order".into());
            }
            s.cells.push((key, SavedCell { points, votes }));
        }
        if r.at != raw.len() {
            return Err("trailing bytes after the state".into());
        }
        Ok(s)
    }

    pub fn load(path: &Path) -> Result<MapState> {
        let bytes = std::fs::read(path).map_err(|e| MappingError::io(path, e))?;
        MapState::decode(&bytes).map_err(|m| MappingError::invalid(path, m))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trip_and_corruption() {
        let pose = Isometry3::from_parts(
            Translation3::new(1.0, 2.0, 3.0),
            UnitQuaternion::from_euler_angles(0.1, 0.2, 0.3),
        );
        let kf = MappedKeyframe {
            timestamp: 5.5,
            world_from_camera: pose,
            points_cam: vec![[1.0, 2.0, 3.0], [4.0, 5.0, 6.0]],
            colours: vec![[1, 2, 3], [4, 5, 6]],
            labels: vec![0, 1],
        };
        let obs = Observation {
            keyframe: 0,
            lifted: LiftedDetection { points_cam: vec![[0.5, 0.5, 1.0]] },
            score: 0.7,
            material: Material::Glass,
            probs: Some(vec![0.1; 11]),
        };
        let track = ObjectTrack {
            id: 1,
            class: "bottle".into(),
            observations: vec![obs],
            world_box: Aabb::new([0.0; 3], [1.0; 3]),
        };
        // A settled first keyframe (no points of its own), and two cells of the dense map.
        let settled_kf = MappedKeyframe { points_cam: vec![], colours: vec![], labels: vec![], ..kf.clone() };
        let cells = vec![
            (
                [-3, 0, 7],
                SavedCell {
                    points: PointAccumulator { sum: [0.5, -1.0, 2.25], rgb: [20, 30, 40], count: 2 },
                    votes: CellVotes { background: 1, objects: vec![(1, 1)] },
                },
            ),
            (
                [-3, 1, 0],
                SavedCell {
                    points: PointAccumulator { sum: [1.0; 3], rgb: [9; 3], count: 1 },
                    votes: CellVotes::default(),
                },
            ),
        ];
        let s = MapState {
            frames_done: 17,
            frames_without_pose: 2,
            keyframes: vec![settled_kf, kf],
            settled_keyframes: 1,
            cells,
            tracks: vec![track],
            classes: vec!["none".into(), "bottle".into()],
            trajectory: vec![StampedPose::new(5.5, pose)],
            times: vec![KeyframeTimes { voxm: 3.0, ..Default::default() }],
            policy_last: Some((pose, 16)),
            room_planes: RoomPlanes {
                planes: vec![RoomPlane { normal: [0.0, 0.6, 0.8], d: -2.5, views: 3 }],
                floor: Some(([0.0, 0.0, 1.0], 0.01)),
            },
            config_hash: 42,
            inputs_hash: 7,
        };
        let bytes = s.view().encode();
        let back = MapState::decode(&bytes).unwrap();
        assert_eq!(back.frames_done, 17);
        assert_eq!(back.keyframes[1].points_cam, s.keyframes[1].points_cam);
        assert_eq!(back.keyframes[1].colours, s.keyframes[1].colours);
        assert_eq!(back.keyframes[1].labels, s.keyframes[1].labels);
        assert!(back.keyframes[0].points_cam.is_empty());
        assert_eq!((back.settled_keyframes, &back.cells), (1, &s.cells));
        assert!(
            (back.keyframes[1].world_from_camera.translation.vector - pose.translation.vector).norm() < 1e-12
        );
        assert_eq!(back.tracks[0].observations[0].material, Material::Glass);
        assert_eq!(back.tracks[0].observations[0].probs.as_ref().unwrap().len(), 11);
        assert_eq!(back.classes, s.classes);
        assert_eq!(back.room_planes, s.room_planes);
        assert_eq!(back.policy_last.unwrap().1, 16);
        assert_eq!(back.times[0].voxm, 3.0);
        assert_eq!(back.inputs_hash, 7);
        assert!(MapState::decode(&bytes[..bytes.len() - 3]).is_err());
        // Every single bit flip after the magic is refused.
        for i in 8..bytes.len() {
            for bit in 0..8 {
                let mut flipped = bytes.clone();
                flipped[i] ^= 1 << bit;
                assert!(MapState::decode(&flipped).is_err(), "byte {i} bit {bit} accepted");
            }
        }
        assert!(MapState::decode(b"garbage").is_err());
        // A state of the earlier format (no `cloud` stage) is refused by name, not misread.
        let mut old = bytes.clone();
        old[..8].copy_from_slice(b"MMAPST01");
        let err = MapState::decode(&old).unwrap_err();
        assert!(err.contains("MMAPST01") && err.contains("without --resume"), "{err}");

        // Payloads mutated behind a valid checksum (what a fuzzer or a bug in the writer, not a
        // damaged disk, would produce) reach the decoder: it answers each without panicking.
        let raw = lz4_flex::decompress_size_prepended(&bytes[16..]).unwrap();
        for mutated in matmap_data::mutate::mutations(&raw, 400, 0x57A7) {
            let payload = lz4_flex::compress_prepend_size(&mutated);
            let mut framed = MAGIC.to_vec();
            framed.extend(fnv1a64(&payload).to_le_bytes());
            framed.extend(&payload);
            if let Ok(state) = MapState::decode(&framed) {
                assert!(MapState::decode(&state.view().encode()).is_ok());
            }
        }
        // A declared size no LZ4 payload of this length can have is refused before allocating.
        let mut huge = vec![0xff, 0xff, 0xff, 0x7f];
        huge.extend([0u8; 8]);
        let mut framed = MAGIC.to_vec();
        framed.extend(fnv1a64(&huge).to_le_bytes());
        framed.extend(&huge);
        assert!(MapState::decode(&framed).unwrap_err().contains("declared"));
    }
    #[test]
    fn a_state_with_a_degenerate_pose_is_refused() {
        // Found by the map_states fuzz target (a decoded state must re-encode to itself).
        const FOUND: &[u8] = &[
            104, 0, 0, 0, 0, 0, 0, 0, 152, 104, 199, 199, 199, 199, 104, 104, 94, 104, 61, 33, 250, 0, 197,
            255, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0,
            0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0,
            0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0,
            0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 10, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 1, 0, 0, 0, 0, 0, 0,
            0, 0, 0, 0, 0, 234, 234, 234, 65, 48, 0, 0, 0, 0, 0, 61, 197, 61, 61, 104, 14, 33, 10, 255, 255,
            255, 255, 255, 255, 255, 46, 255, 255,
        ];
        let payload = lz4_flex::compress_prepend_size(FOUND);
        let mut framed = MAGIC.to_vec();
        framed.extend(fnv1a64(&payload).to_le_bytes());
        framed.extend(&payload);
        // Its poses had a zero quaternion, which decoding normalised into NaN, so the state did
        // not re-encode to itself; such a state is corrupt and refused.
        let err = MapState::decode(&framed).unwrap_err();
        assert!(err.contains("unit quaternion"), "{err}");
    }
}
