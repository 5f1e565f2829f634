//! The saved SLAM map (`matmap slam --save-map`, `--load-map`; docs/slam.md): keyframes (pose,
//! camera, keypoints, descriptors, depths, map-point links, covisibility weights, spanning-tree
//! parent), map points (position, distinctive descriptor, viewing direction, distance range,
//! observations), loop edges, and the identity of the vocabulary and ORB pyramid they were built
//! with.
//!
//! File: the 8 bytes `MMSLAMAP`, a u32 little-endian format version, the SHA-256 of the payload
//! (32 bytes), then the payload (postcard, a compact serde encoding). Loading checks all of it and
//! every index inside, so a damaged or foreign file is one error naming it, never a panic. The
//! keypoint grids, BoW vectors and the keyframe database are rebuilt from the descriptors with the
//! loaded vocabulary, which must be the one the map was built with (refused by its digest).

use std::path::Path;

use matmap_data::frame::Camera;
use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};

use super::bow::{KeyframeDatabase, Vocabulary};
use super::error::SlamError;
use super::frame::KeyPointGrid;
use super::map::{Keyframe, KeyframeId, Map, MapPoint};
use super::orb::ScalePyramid;

pub const MAGIC: &[u8; 8] = b"MMSLAMAP";
pub const VERSION: u32 = 1;
const HEADER: usize = 8 + 4 + 32;

#[derive(Serialize, Deserialize)]
struct Payload {
    vocabulary_sha256: [u8; 32],
    vocabulary_words: u32,
    camera: Camera,
    scale_factor: f32,
    n_levels: u32,
    covisibility_min_weight: usize,
    keyframes: Vec<Keyframe>,
    points: Vec<MapPoint>,
    loop_edges: Vec<(KeyframeId, KeyframeId)>,
}

/// A map read back, with the keyframe database rebuilt over its keyframes.
pub struct LoadedMap {
    pub map: Map,
    pub database: KeyframeDatabase,
    /// The camera the map was built with.
    pub camera: Camera,
}

fn hex(d: &[u8]) -> String {
    d.iter().take(6).map(|b| format!("{b:02x}")).collect()
}

/// Writes `map` atomically.
pub fn save_map(path: &Path, map: &Map, camera: &Camera, vocabulary: &Vocabulary) -> Result<(), SlamError> {
    let payload = Payload {
        vocabulary_sha256: vocabulary.digest(),
        vocabulary_words: vocabulary.n_words() as u32,
        camera: *camera,
        scale_factor: map.pyramid.scale_factor,
        n_levels: map.pyramid.n_levels() as u32,
        covisibility_min_weight: map.covisibility_min_weight,
        keyframes: map.keyframes.clone(),
        points: map.points.clone(),
        loop_edges: map.loop_edges.clone(),
    };
    let body =
        postcard::to_stdvec(&payload).map_err(|e| SlamError::MapFile(path.to_path_buf(), e.to_string()))?;
    let mut out = Vec::with_capacity(HEADER + body.len());
    out.extend_from_slice(MAGIC);
    out.extend_from_slice(&VERSION.to_le_bytes());
    out.extend_from_slice(&Sha256::digest(&body));
    out.extend_from_slice(&body);
    matmap_data::fsutil::write_atomic(path, &out)?;
    Ok(())
}

/// Reads a map saved by [`save_map`] for a run with `vocabulary`, the ORB `pyramid` and `camera`;
/// `direct_level` is the BoW level of the feature vectors (the loop-closing setting).
pub fn load_map(
    path: &Path,
    vocabulary: &Vocabulary,
    pyramid: &ScalePyramid,
    camera: &Camera,
    direct_level: usize,
) -> Result<LoadedMap, SlamError> {
    let err = |m: String| SlamError::MapFile(path.to_path_buf(), m);
    let bytes = std::fs::read(path).map_err(|e| err(e.to_string()))?;
    if bytes.len() < HEADER || &bytes[..8] != MAGIC {
        return Err(err("not a matmap SLAM map (no MMSLAMAP magic)".into()));
    }
    let version = u32::from_le_bytes(bytes[8..12].try_into().expect("4 bytes"));
    if version != VERSION {
        return Err(err(format!("format version {version}, this build reads version {VERSION}")));
    }
    let body = &bytes[HEADER..];
    if Sha256::digest(body)[..] != bytes[12..44] {
        return Err(err("checksum mismatch: the file is damaged or was cut short".into()));
    }
    let p: Payload = postcard::from_bytes(body).map_err(|e| err(format!("cannot decode: {e}")))?;
    let digest = vocabulary.digest();
    if p.vocabulary_sha256 != digest {
        return Err(err(format!(
            "built with another BoW vocabulary (sha256 {}…, {} words); this run's has sha256 {}… ({} words): \
             pass the map's vocabulary with --vocabulary",
            hex(&p.vocabulary_sha256),
            p.vocabulary_words,
            hex(&digest),
            vocabulary.n_words()
        )));
    }
    if p.n_levels as usize != pyramid.n_levels() || p.scale_factor != pyramid.scale_factor {
        return Err(err(format!(
            "built with an ORB pyramid of {} levels × {}, this run extracts {} levels × {} ([orb] settings)",
            p.n_levels,
            p.scale_factor,
            pyramid.n_levels(),
            pyramid.scale_factor
        )));
    }
    let c = &p.camera;
    let same = |a: f64, b: f64| (a - b).abs() <= 1e-6 * a.abs().max(1.0);
    if !(same(c.fx, camera.fx) && same(c.fy, camera.fy) && same(c.cx, camera.cx) && same(c.cy, camera.cy))
        || (c.width, c.height) != (camera.width, camera.height)
    {
        return Err(err(format!(
            "built with camera fx {} fy {} cx {} cy {} {}x{}, but this sequence's is fx {} fy {} cx {} cy {} {}x{}",
            c.fx,
            c.fy,
            c.cx,
            c.cy,
            c.width,
            c.height,
            camera.fx,
            camera.fy,
            camera.cx,
            camera.cy,
            camera.width,
            camera.height
        )));
    }
    check_indices(&p).map_err(err)?;
    let mut map = Map::new(pyramid.clone(), p.covisibility_min_weight);
    map.keyframes = p.keyframes;
    map.points = p.points;
    map.loop_edges = p.loop_edges;
    let mut database = KeyframeDatabase::default();
    for k in &mut map.keyframes {
        k.grid = KeyPointGrid::new(&k.keypoints, k.camera.width, k.camera.height);
        (k.bow, k.features) = vocabulary.transform(&k.descriptors, direct_level);
        if !k.bad {
            database.add(k.id, &k.bow);
        }
    }
    Ok(LoadedMap { map, database, camera: p.camera })
}

/// Every id and index in range, every array of a keyframe as long as its keypoints, every pose
/// and position finite: what the tracker indexes without checking.
fn check_indices(p: &Payload) -> Result<(), String> {
    let (nk, np) = (p.keyframes.len(), p.points.len());
    if nk == 0 {
        return Err("the map has no keyframes".into());
    }
    for (i, k) in p.keyframes.iter().enumerate() {
        let n = k.keypoints.len();
        let bad = |m: &str| Err(format!("keyframe {i}: {m}"));
        if k.id != i {
            return bad(&format!("id {} out of place", k.id));
        }
        if [k.descriptors.len(), k.depth.len(), k.u_right.len(), k.map_points.len()].iter().any(|&l| l != n) {
            return bad("keypoints, descriptors, depths and map-point links differ in length");
        }
        if k.keypoints
            .iter()
            .any(|kp| kp.level >= p.n_levels as usize || !kp.x.is_finite() || !kp.y.is_finite())
        {
            return bad("a keypoint has an unknown pyramid level or a non-finite position");
        }
        if k.map_points.iter().flatten().any(|&m| m >= np) {
            return bad("links a map point that does not exist");
        }
        if k.parent.is_some_and(|q| q >= nk) || k.covisible.keys().any(|&q| q >= nk) {
            return bad("names a keyframe that does not exist");
        }
        let finite = |t: &nalgebra::Isometry3<f64>| {
            t.translation.vector.iter().chain(t.rotation.coords.iter()).all(|v| v.is_finite())
        };
        if !finite(&k.camera_from_world) || k.t_cp.as_ref().is_some_and(|t| !finite(t)) {
            return bad("non-finite pose");
        }
        if k.bad && k.t_cp.is_none() {
            return bad("erased without a pose relative to its parent");
        }
    }
    for (i, m) in p.points.iter().enumerate() {
        let bad = |s: &str| Err(format!("map point {i}: {s}"));
        if m.id != i {
            return bad(&format!("id {} out of place", m.id));
        }
        if m.ref_kf >= nk || m.first_kf >= nk {
            return bad("names a keyframe that does not exist");
        }
        if m.observations.iter().any(|(&k, &j)| k >= nk || j >= p.keyframes[k].keypoints.len()) {
            return bad("observed by a keyframe or keypoint that does not exist");
        }
        if !m.position.iter().chain(m.normal.iter()).all(|v| v.is_finite()) {
            return bad("non-finite position");
        }
    }
    if p.loop_edges.iter().any(|&(a, b)| a >= nk || b >= nk) {
        return Err("a loop edge names a keyframe that does not exist".into());
    }
    Ok(())
}
