//! `matmap map --rerun FILE.rrd`: the run as a rerun recording (docs/rerun.md), one step of the
//! `keyframe` timeline per keyframe, under this entity tree:
//!
//! - `world/camera`: the keyframe's pose (`Transform3D`, world_from_camera) and its pinhole
//!   (`Pinhole`: intrinsics, image size; the viewer draws the frustum);
//! - `world/camera/image/rgb`, `…/depth` (metres), `…/detections` (`Boxes2D`, labelled
//!   "class · material p", coloured by material);
//! - `world/map/points`: the labelled cloud so far (`Points3D`, material colours; unlabelled
//!   points in their own colour, darkened), logged every `every` keyframes and once more after
//!   the last, with the final map;
//! - `world/map/objects`: one `Boxes3D` per object (labelled "id class · material p");
//! - `world/trajectory`: the camera path so far (`LineStrips3D`).

use std::path::Path;

use matmap_data::Material;
use matmap_mapping::SemanticMap;
use matmap_mapping::pipeline::{KeyframeObserver, KeyframeView};

/// A rerun recording written to a file as the run goes.
pub struct RerunLog {
    rec: rerun::RecordingStream,
    every: usize,
}

fn err(e: impl std::fmt::Display) -> String {
    format!("rerun: {e}")
}

impl RerunLog {
    /// Starts the recording `matmap` in `path`; the map cloud is logged every `every` keyframes.
    pub fn save(path: &Path, every: usize) -> Result<RerunLog, String> {
        let rec = rerun::RecordingStreamBuilder::new("matmap")
            .save(path)
            .map_err(|e| format!("{}: {e}", path.display()))?;
        Ok(RerunLog { rec, every: every.max(1) })
    }

    /// Streams to a running viewer or server at `url` (gRPC, e.g.
    /// `rerun+http://127.0.0.1:9876/proxy`, where `rerun` listens by default).
    pub fn connect(url: &str, every: usize) -> Result<RerunLog, String> {
        let rec = rerun::RecordingStreamBuilder::new("matmap")
            .connect_grpc_opts(url)
            .map_err(|e| format!("rerun viewer at {url}: {e}"))?;
        Ok(RerunLog { rec, every: every.max(1) })
    }

    /// Starts the `rerun` viewer found on PATH (or uses one already listening on its default
    /// port) and streams to it.
    pub fn spawn(every: usize) -> Result<RerunLog, String> {
        let rec = rerun::RecordingStreamBuilder::new("matmap").spawn().map_err(|e| {
            format!(
                "starting the rerun viewer (is `rerun` 0.36.3 on PATH? pip install rerun-sdk==0.36.3): {e}"
            )
        })?;
        Ok(RerunLog { rec, every: every.max(1) })
    }

    fn log_map(&self, map: &SemanticMap) -> Result<(), String> {
        let cloud = map.cloud();
        let colours: Vec<rerun::Color> = cloud
            .material
            .iter()
            .zip(&cloud.colours)
            .map(|(&m, c)| match Material::from_index(m) {
                Some(m) => rerun::Color::from_rgb(m.colour()[0], m.colour()[1], m.colour()[2]),
                None => rerun::Color::from_rgb(c[0] / 2, c[1] / 2, c[2] / 2),
            })
            .collect();
        self.rec
            .log(
                "world/map/points",
                &rerun::Points3D::new(cloud.points.iter().copied()).with_colors(colours).with_radii([0.006]),
            )
            .map_err(err)?;
        let objects = &cloud.objects;
        let centres = objects.iter().map(|o| {
            [
                (o.aabb_min[0] + o.aabb_max[0]) / 2.0,
                (o.aabb_min[1] + o.aabb_max[1]) / 2.0,
                (o.aabb_min[2] + o.aabb_max[2]) / 2.0,
            ]
        });
        let halves = objects.iter().map(|o| {
            [
                (o.aabb_max[0] - o.aabb_min[0]) / 2.0,
                (o.aabb_max[1] - o.aabb_min[1]) / 2.0,
                (o.aabb_max[2] - o.aabb_min[2]) / 2.0,
            ]
        });
        let labels = objects
            .iter()
            .map(|o| format!("{} {} · {} {:.2}", o.id, o.class, o.material.name(), o.material_confidence));
        let colours = objects.iter().map(|o| {
            let c = o.material.colour();
            rerun::Color::from_rgb(c[0], c[1], c[2])
        });
        self.rec
            .log(
                "world/map/objects",
                &rerun::Boxes3D::from_centers_and_half_sizes(centres, halves)
                    .with_labels(labels)
                    .with_colors(colours),
            )
            .map_err(err)
    }
}

impl KeyframeObserver for RerunLog {
    fn keyframe(&mut self, v: &KeyframeView) -> Result<(), String> {
        let rec = &self.rec;
        rec.set_time_sequence("keyframe", v.keyframe as i64);
        rec.set_duration_secs("stamp", v.frame.timestamp);
        let t = v.world_from_camera.translation.vector;
        let q = v.world_from_camera.rotation.coords;
        rec.log(
            "world/camera",
            &rerun::Transform3D::from_translation_rotation(
                [t.x as f32, t.y as f32, t.z as f32],
                rerun::Quaternion::from_xyzw([q.x as f32, q.y as f32, q.z as f32, q.w as f32]),
            ),
        )
        .map_err(err)?;
        let c = v.camera;
        rec.log(
            "world/camera/image",
            &rerun::Pinhole::from_focal_length_and_resolution(
                [c.fx as f32, c.fy as f32],
                [c.width as f32, c.height as f32],
            )
            .with_principal_point([c.cx as f32, c.cy as f32]),
        )
        .map_err(err)?;
        rec.log(
            "world/camera/image/rgb",
            &rerun::Image::from_rgb24(v.frame.rgb.as_raw().clone(), [c.width, c.height]),
        )
        .map_err(err)?;
        let depth: Vec<u8> = v.frame.depth.iter().flat_map(|d| d.to_le_bytes()).collect();
        rec.log(
            "world/camera/image/depth",
            &rerun::DepthImage::from_data_type_and_bytes(
                depth,
                [c.width, c.height],
                rerun::ChannelDatatype::F32,
            )
            .with_meter(1.0),
        )
        .map_err(err)?;
        let d = v.detections;
        rec.log(
            "world/camera/image/detections",
            &rerun::Boxes2D::from_mins_and_sizes(
                d.iter().map(|b| [b.bbox[0], b.bbox[1]]),
                d.iter().map(|b| [b.bbox[2] - b.bbox[0], b.bbox[3] - b.bbox[1]]),
            )
            .with_labels(d.iter().map(|b| {
                let p = b.material_probs.as_ref().and_then(|p| p.get(b.material.index() as usize)).copied();
                match p {
                    Some(p) => format!("{} · {} {p:.2}", b.class, b.material.name()),
                    None => format!("{} · {}", b.class, b.material.name()),
                }
            }))
            .with_colors(d.iter().map(|b| {
                let c = b.material.colour();
                rerun::Color::from_rgb(c[0], c[1], c[2])
            })),
        )
        .map_err(err)?;
        let path: Vec<[f32; 3]> = v
            .trajectory
            .iter()
            .map(|p| {
                let t = p.world_from_camera.translation.vector;
                [t.x as f32, t.y as f32, t.z as f32]
            })
            .collect();
        rec.log("world/trajectory", &rerun::LineStrips3D::new([path])).map_err(err)?;
        if v.keyframe.is_multiple_of(self.every) {
            self.log_map(v.map)?;
        }
        Ok(())
    }

    /// Logs the final map one step after the last keyframe, flushes, and closes the sink: a gRPC
    /// sink delivers what it holds only when it is closed (a flush alone left a receiver empty
    /// when the process exited right after), so the recording is swapped off it here.
    fn finish(&mut self, map: &SemanticMap) -> Result<(), String> {
        self.rec.set_time_sequence("keyframe", map.keyframes().len() as i64);
        self.log_map(map)?;
        self.rec.flush_blocking().map_err(err)?;
        self.rec.disconnect();
        Ok(())
    }
}
