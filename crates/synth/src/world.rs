//! Assembling worlds from the seed: the sequence room with its camera path (generated or
//! replayed), and the further rooms of the crop datasets. Every random choice draws from a
//! ChaCha8 stream derived from (seed, purpose), so the same seed and config give the same world.

use std::path::Path;

use nalgebra::{Isometry3, Point3};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::Serialize;

use crate::config::SynthConfig;
use crate::geometry::V3;
use crate::materials::TextureLibrary;
use crate::path::{focus_of, frame_times, generate, interpolate, room_from_world, up_of};
use crate::scene::{RoomLayout, Scene, generate_scene};
use matmap_data::error::{DataError, Result};
use matmap_data::trajectory::{StampedPose, read_trajectory};

/// An independent random stream for one purpose.
pub fn stream(seed: u64, purpose: u64) -> ChaCha8Rng {
    let mut z = seed ^ purpose.wrapping_mul(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    ChaCha8Rng::seed_from_u64(z ^ (z >> 31))
}

/// Stream purposes.
pub const SEQUENCE_ROOM: u64 = 1;
pub const SEQUENCE_PATH: u64 = 2;
pub const SEQUENCE_NOISE: u64 = 3;
pub const CROP_ROOM_BASE: u64 = 1000;

/// Where the sequence's camera path came from.
#[derive(Debug, Clone, Serialize)]
pub struct PathSource {
    /// `generated:<kind>` or the replayed file.
    pub kind: String,
    /// For a replay: the rigid transform room ← source world as `[tx, ty, tz, qx, qy, qz, qw]`,
    /// and the estimated focus point in the source frame.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub room_from_world: Option<[f64; 7]>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub focus_world: Option<[f64; 3]>,
}

/// The sequence world: room, camera poses at the frame times (camera → room), and the path source.
pub struct SequenceWorld {
    pub scene: Scene,
    pub poses: Vec<StampedPose>,
    pub source: PathSource,
}

fn mean_table_height(cfg: &SynthConfig) -> f64 {
    cfg.classes
        .iter()
        .find(|c| c.shape == "table")
        .map(|c| (c.size[2][0] + c.size[2][1]) / 2.0)
        .unwrap_or(0.75)
}

fn pick(rng: &mut ChaCha8Rng, r: [f64; 2]) -> f64 {
    use rand::RngExt;
    if r[1] > r[0] { rng.random_range(r[0]..r[1]) } else { r[0] }
}

/// Builds the sequence world, replaying `trajectory` when given.
pub fn sequence_world(
    cfg: &SynthConfig,
    lib: &TextureLibrary,
    seed: u64,
    trajectory: Option<&Path>,
) -> Result<SequenceWorld> {
    let mut room_rng = stream(seed, SEQUENCE_ROOM);
    let table_h = mean_table_height(cfg);
    let (layout, poses, source) = match trajectory {
        None => {
            let size = V3::new(
                pick(&mut room_rng, cfg.room.size_x),
                pick(&mut room_rng, cfg.room.size_y),
                pick(&mut room_rng, cfg.room.height),
            );
            let focus = V3::new(
                size.x / 2.0 + pick(&mut room_rng, [-0.1, 0.1]) * size.x,
                size.y / 2.0 + pick(&mut room_rng, [-0.1, 0.1]) * size.y,
                table_h,
            );
            let times = frame_times(cfg.sequence.start_time, cfg.sequence.duration_s, cfg.sequence.fps);
            let poses =
                generate(&cfg.trajectory, &times, [size.x, size.y], focus, &mut stream(seed, SEQUENCE_PATH));
            let layout = RoomLayout {
                size,
                focus_xy: [focus.x, focus.y],
                keep_out: poses.iter().map(|p| p.world_from_camera.translation.vector).collect(),
                keep_out_m: 0.3,
            };
            (
                layout,
                poses,
                PathSource {
                    kind: format!("generated:{}", cfg.trajectory.kind),
                    room_from_world: None,
                    focus_world: None,
                },
            )
        }
        Some(path) => {
            let mut gt = read_trajectory(path)?;
            gt.sort_by(|a, b| a.timestamp.total_cmp(&b.timestamp));
            if gt.len() < 2 {
                return Err(DataError::parse(path, "trajectory needs at least two poses to replay"));
            }
            let start = gt[0].timestamp;
            let span = gt[gt.len() - 1].timestamp - start;
            let times = frame_times(start, cfg.sequence.duration_s.min(span), cfg.sequence.fps);
            let world_poses = interpolate(&gt, &times);
            let (up, focus) = (up_of(&world_poses), focus_of(&world_poses));
            let min_size = V3::new(cfg.room.size_x[0], cfg.room.size_y[0], cfg.room.height[0]);
            let (t, size) = room_from_world(&world_poses, &up, &focus, table_h, min_size, 1.0);
            let poses: Vec<StampedPose> =
                world_poses.iter().map(|p| StampedPose::new(p.timestamp, t * p.world_from_camera)).collect();
            let f = t * Point3::from(focus);
            let layout = RoomLayout {
                size,
                focus_xy: [f.x, f.y],
                keep_out: poses.iter().map(|p| p.world_from_camera.translation.vector).collect(),
                keep_out_m: 0.3,
            };
            let q = t.rotation.quaternion();
            let tv = t.translation.vector;
            let source = PathSource {
                kind: format!("replay:{}", path.display()),
                room_from_world: Some([tv.x, tv.y, tv.z, q.i, q.j, q.k, q.w]),
                focus_world: Some([focus.x, focus.y, focus.z]),
            };
            (layout, poses, source)
        }
    };
    let scene = generate_scene(cfg, lib, &layout, &mut room_rng);
    Ok(SequenceWorld { scene, poses, source })
}

/// Room `r` of the crop datasets: a fresh room (its own size, objects and instances), no camera path.
pub fn crop_room(cfg: &SynthConfig, lib: &TextureLibrary, seed: u64, r: usize) -> Scene {
    let mut rng = stream(seed, CROP_ROOM_BASE + r as u64);
    let size = V3::new(
        pick(&mut rng, cfg.room.size_x),
        pick(&mut rng, cfg.room.size_y),
        pick(&mut rng, cfg.room.height),
    );
    let layout = RoomLayout {
        size,
        focus_xy: [size.x / 2.0 + pick(&mut rng, [-0.5, 0.5]), size.y / 2.0 + pick(&mut rng, [-0.5, 0.5])],
        keep_out: Vec::new(),
        keep_out_m: 0.0,
    };
    generate_scene(cfg, lib, &layout, &mut rng)
}

/// True when `pos` is inside the room (with `margin`) and outside every object's bounds.
pub fn camera_free(scene: &Scene, pos: &V3, margin: f64) -> bool {
    scene.room.grow(-margin).contains(pos) && !scene.objects.iter().any(|o| o.aabb.grow(0.1).contains(pos))
}

/// A camera-to-room pose at `pos` looking at `target`.
pub fn pose_looking_at(pos: V3, target: V3) -> Isometry3<f64> {
    Isometry3::from_parts(
        nalgebra::Translation3::from(pos),
        crate::path::look_at(&pos, &target, &V3::z(), 0.0),
    )
}
