//! Configuration of the semantic mapper (`configs/mapping/*.toml`); the defaults are the
//! shipped `configs/mapping/default.toml`, embedded so the binary works from any folder.

use matmap_data::config_file::{self, Overrides};
use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::error::{MappingError, Result};

const DEFAULT_TOML: &str = include_str!("../../../configs/mapping/default.toml");

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MappingConfig {
    pub cloud: CloudConfig,
    pub tsdf: TsdfConfig,
    pub lift: LiftConfig,
    pub support: SupportConfig,
    pub voxm: VoxmConfig,
    pub mscc: MsccConfig,
    pub fusion: LabelFusionConfig,
    pub propagation: PropagationConfig,
    pub keyframes: KeyframeConfig,
}

/// How labels reach the map points: the paper's VOXM + MSCC, or the ablation without clustering.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum PropagationMode {
    /// VOXM + MSCC + propagation to clusters (paper §III-D).
    Mscc,
    /// Plain per-box propagation: a point inside a 3D box takes its label (the smallest box wins).
    PerBox,
    /// Per-point evidence over views: every keyframe votes, in each dense-map cell it sees, for
    /// the object whose segmented box covers the pixel or for background (docs/mapping.md).
    Evidence,
}

/// The map's geometry (`cloud.rs`, `tsdf.rs`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Geometry {
    /// The keyframes' back-projected points, averaged into `point_voxel` cells.
    Points,
    /// The zero-level surface of a truncated signed distance field fused from them.
    Tsdf,
}

/// The TSDF (`tsdf.rs`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TsdfConfig {
    /// Voxel size (m).
    pub voxel: f32,
    /// Truncation distance τ (m): points update the voxels within τ of them along their ray.
    pub truncation: f32,
    /// Surface is extracted only between voxels seen by at least this many keyframes.
    pub min_weight: f32,
    /// Each ray also reaches this far (m) in front of the truncation band, carving free space.
    pub free_space: f32,
}

/// Which of a box's pixels are its object (`lift.rs`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum LiftMethod {
    /// The depth-histogram mode at the box's centre.
    DepthMode,
    /// Support-plane removal and depth-discontinuity segmentation (`segment.rs`).
    Segment,
}

/// Support planes (`planes.rs`) and how a box is separated from them (`segment.rs`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SupportConfig {
    /// RANSAC inlier distance `distance + distance_z2 · z²` (metres, z in metres).
    pub distance: f32,
    pub distance_z2: f32,
    pub max_planes: usize,
    pub iterations: usize,
    /// Hypotheses are scored on at most this many evenly spread samples.
    pub score_samples: usize,
    /// A plane needs at least this share of the keyframe's samples.
    pub min_fraction: f32,
    /// Image-connected pieces of a plane smaller than this (samples) are no segment.
    pub min_segment: usize,
    /// A segment with at least this share of its samples outside a box supports that box.
    pub outside_min: f32,
    /// When support removal leaves less than this share of a box, the object is the planar
    /// segment itself.
    pub planar_keep: f32,
    /// A plane a keyframe sees with at least this share of its samples outside every box is room
    /// structure, remembered in the map frame; a later keyframe's plane within `room_angle_deg`
    /// and `room_distance` (m) of one is support for every box. Above 1: no walls are learnt
    /// (the floor rule below stays).
    pub room_outside: f32,
    pub room_angle_deg: f32,
    pub room_distance: f32,
    /// A plane within `room_angle_deg` of perpendicular to up (found from the camera poses) and
    /// at most this high (m) above the lowest such plane seen is the floor, support for every box.
    pub floor_band: f32,
    /// Which known room surfaces are support sample by sample, not only as planes of the keyframe.
    pub room_samples: RoomSamples,
    /// Detection classes whose objects lie in the surface they hang on (doors, posters): the
    /// object is the plane piece filling most of the box.
    pub planar_classes: Vec<String>,
    /// A planar object's box centre and border differing in mean colour by at least this much
    /// (RGB 0–255) split its plane piece by colour.
    pub planar_colour: f32,
}

impl SupportConfig {
    /// The plane finder's inlier distance at depth `z` (metres): `distance + distance_z2 · z²`,
    /// growing with depth as structured-light noise does.
    pub fn inlier_distance(&self, z: f32) -> f32 {
        self.distance + self.distance_z2 * z * z
    }
}

/// Samples within the inlier distance of these learnt room surfaces are support in every box.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum RoomSamples {
    None,
    Floor,
    Room,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PropagationConfig {
    pub mode: PropagationMode,
    /// `evidence`: a cell takes the object with the most votes when they reach this multiple of
    /// its background votes.
    pub background_weight: f32,
    /// `evidence`: a cell's votes are those of the cells within this many cells of it.
    pub evidence_radius: u32,
    /// A pose correction moves a keyframe's points only when it moves the camera at least this
    /// far (metres) or turns it at least `pose_rotation_deg`; smaller corrections leave them.
    pub pose_translation: f64,
    pub pose_rotation_deg: f64,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct KeyframeConfig {
    pub min_translation: f64,
    pub min_rotation_deg: f64,
    pub max_frames: usize,
    pub detection_time_tolerance: f64,
    /// With SLAM poses, also take a mapping keyframe when the motion rule above says so, not only
    /// when SLAM makes a keyframe (SLAM keeps few keyframes on a slow path; the map then misses
    /// views). Such frames follow SLAM's corrections through their reference keyframe.
    pub motion_with_slam: bool,
    /// When the input ends, its last frame becomes a keyframe if it has a pose and is not one: a
    /// path that turns to new surfaces at its end would otherwise leave them unmapped.
    #[serde(default = "default_last_frame")]
    pub last_frame: bool,
}

fn default_last_frame() -> bool {
    true
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CloudConfig {
    /// What the map's geometry is: the keyframes' points averaged into cells, or the surface of a
    /// TSDF they are fused into (`[tsdf]`).
    pub geometry: Geometry,
    /// Pixel stride of the keyframe's back-projection at the 525 px reference focal length
    /// (`cloud::sample_stride` scales it to the camera).
    pub pixel_stride: u32,
    pub min_depth: f32,
    pub max_depth: f32,
    pub point_voxel: f32,
    /// Flying-pixel filter (`cloud::sample_frame`): a pixel is kept only when at least this many of
    /// its 8 neighbours have a depth within `edge_tolerance · (1 + z²) · 525 / fx` metres of its own; 0 keeps
    /// every pixel.
    pub edge_min_consistent: u32,
    pub edge_tolerance: f32,
    /// Depth denoising before back-projection (`cloud::smooth_depth`): each sampled pixel's depth
    /// is replaced by a least-squares plane fit to the inverse depths of the pixels within this
    /// many pixels of it that lie on its surface (within `edge_tolerance` per pixel step); 0
    /// keeps the measured depth.
    #[serde(default = "default_smooth_radius")]
    pub smooth_radius: u32,
    /// With `points` geometry, the newest this many keyframes stay live: they keep their points so
    /// that pose corrections re-place them. Older ones settle ([`crate::cloud::KeyframeCloud::settle`]):
    /// their points stay in the map where they are and their copies are dropped, so the map's
    /// memory grows with the mapped volume, not with the number of keyframes. 0 keeps every
    /// keyframe live; a TSDF keeps every keyframe live.
    pub live_keyframes: usize,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LiftConfig {
    pub method: LiftMethod,
    /// `segment`: neighbouring samples belong together when their depths differ by at most
    /// `depth_jump + depth_jump_rel · z` metres.
    pub depth_jump: f32,
    pub depth_jump_rel: f32,
    /// `segment`: a further component joins the object when it has this share of its samples and
    /// lies within its depth range.
    pub join_fraction: f32,
    pub depth_bin: f32,
    pub mode_keep: f32,
    pub percentile_low: f32,
    pub percentile_high: f32,
    pub stride: u32,
    pub max_points: usize,
    pub shrink: f32,
    pub min_points: usize,
    /// Materials the depth sensor sees through (glass): a box whose material is one of these is
    /// lifted as a transparent object ([`crate::segment`], "Transparent objects"), and its pixels
    /// are exempt from the flying-pixel filter. Empty: every box is lifted alike.
    #[serde(default)]
    pub transparent_materials: Vec<matmap_data::Material>,
    /// A transparent object is lifted from at least this many samples (its few real returns).
    #[serde(default = "default_transparent_min_points")]
    pub transparent_min_points: usize,
}

fn default_smooth_radius() -> u32 {
    3
}

fn default_transparent_min_points() -> usize {
    5
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct VoxmConfig {
    pub voxel: f32,
    pub max_box_distance: f32,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MsccConfig {
    pub scales: Vec<f32>,
    pub connectivity: u8,
    pub colour_threshold: f32,
    pub normal_threshold_deg: f32,
    pub absorb_max_voxels: usize,
    pub min_label_fraction: f32,
    /// Which similarities two voxels of the same object need to join (step 2 of MSCC).
    pub object_similarity: ObjectSimilarity,
}

/// `either` joins same-object voxels that agree in colour *or* normal (textured and curved objects
/// stay whole); `both` asks what unlabelled voxels need (flat objects on walls and floors — doors,
/// posters, cushions — stay apart from the surface behind them).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ObjectSimilarity {
    Either,
    Both,
}

/// How repeated observations of an object are fused (paper: voting; Kimera-style Bayesian as ablation).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum FusionMode {
    Voting,
    Bayesian,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LabelFusionConfig {
    pub mode: FusionMode,
    pub merge_iou: f32,
    pub merge_distance: f32,
    pub other_threshold: f32,
    pub min_observations: usize,
}

impl Default for MappingConfig {
    fn default() -> Self {
        MappingConfig::from_toml_str(DEFAULT_TOML).expect("the shipped configs/mapping/default.toml is valid")
    }
}

impl MappingConfig {
    pub fn from_toml_str(text: &str) -> Result<Self> {
        let c: MappingConfig = toml::from_str(text).map_err(|e| MappingError::Config(e.to_string()))?;
        c.validate()?;
        Ok(c)
    }

    pub fn load(path: &Path) -> Result<Self> {
        Self::load_with(path, &Overrides::default())
    }

    /// The shipped defaults with `--set` overrides.
    pub fn default_with(overrides: &Overrides) -> Result<Self> {
        let origin = Path::new("configs/mapping/default.toml");
        let c: MappingConfig = config_file::from_text(DEFAULT_TOML, origin, overrides)
            .map_err(|e| MappingError::invalid(e.path, e.message))?;
        c.validate().map_err(|e| MappingError::invalid(origin, e.to_string()))?;
        Ok(c)
    }

    /// [`MappingConfig::load`] with its `extends` chain and `--set` overrides.
    pub fn load_with(path: &Path, overrides: &Overrides) -> Result<Self> {
        let c: MappingConfig =
            config_file::load(path, overrides).map_err(|e| MappingError::invalid(e.path, e.message))?;
        c.validate().map_err(|e| MappingError::invalid(path, e.to_string()))?;
        Ok(c)
    }

    /// Every numeric key against its range ([`MappingConfig::checked_values`]), then the relations
    /// between keys. The error names the key, the value and the range.
    fn validate(&self) -> Result<()> {
        let bad = |m: String| Err(MappingError::Config(m));
        for (key, v, lo, hi) in self.checked_values() {
            if !(lo..=hi).contains(&v) {
                return bad(format!("{key} = {v} is outside its range [{lo}, {hi}]"));
            }
        }
        if self.mscc.scales.is_empty() || self.mscc.scales.windows(2).any(|w| w[0] <= w[1]) {
            return bad("mscc.scales must be non-empty and strictly decreasing (coarse to fine)".into());
        }
        if self.mscc.scales.iter().any(|&s| !(s >= self.voxm.voxel && s <= 10.0)) {
            return bad("every mscc.scales entry must be at least voxm.voxel and at most 10 (metres)".into());
        }
        if ![6, 18, 26].contains(&self.mscc.connectivity) {
            return bad(format!("mscc.connectivity = {} must be 6, 18 or 26", self.mscc.connectivity));
        }
        if self.lift.percentile_low >= self.lift.percentile_high {
            return bad(format!(
                "lift.percentile_low = {} must be below lift.percentile_high = {}",
                self.lift.percentile_low, self.lift.percentile_high
            ));
        }
        if self.tsdf.truncation < self.tsdf.voxel {
            return bad(format!(
                "tsdf.truncation = {} must be at least tsdf.voxel = {}",
                self.tsdf.truncation, self.tsdf.voxel
            ));
        }
        if self.cloud.min_depth >= self.cloud.max_depth {
            return bad(format!(
                "cloud.min_depth = {} must be below cloud.max_depth = {}",
                self.cloud.min_depth, self.cloud.max_depth
            ));
        }
        Ok(())
    }

    /// Every numeric key with its value (integers as floats) and its valid range, inclusive, as
    /// docs/mapping.md lists it: metres, degrees, shares (0 to 1), counts. Below a millimetre a
    /// hashed grid would hold billions of cells for one room; above the ranges no room-scale run
    /// has a use for the value.
    fn checked_values(&self) -> Vec<(&'static str, f64, f64, f64)> {
        let (c, t, l, s, v, m, f, p, k) = (
            &self.cloud,
            &self.tsdf,
            &self.lift,
            &self.support,
            &self.voxm,
            &self.mscc,
            &self.fusion,
            &self.propagation,
            &self.keyframes,
        );
        vec![
            ("cloud.pixel_stride", c.pixel_stride as f64, 1.0, 64.0),
            ("cloud.min_depth", c.min_depth as f64, 0.0, 100.0),
            ("cloud.max_depth", c.max_depth as f64, 0.01, 100.0),
            ("cloud.point_voxel", c.point_voxel as f64, 0.001, 1.0),
            ("cloud.edge_min_consistent", c.edge_min_consistent as f64, 0.0, 8.0),
            ("cloud.edge_tolerance", c.edge_tolerance as f64, 0.0, 1.0),
            ("cloud.smooth_radius", c.smooth_radius as f64, 0.0, 16.0),
            ("cloud.live_keyframes", c.live_keyframes as f64, 0.0, 1_000_000.0),
            ("tsdf.voxel", t.voxel as f64, 0.001, 1.0),
            ("tsdf.truncation", t.truncation as f64, 0.001, 1.0),
            ("tsdf.min_weight", t.min_weight as f64, 0.0, 1e6),
            ("tsdf.free_space", t.free_space as f64, 0.0, 2.0),
            ("lift.depth_jump", l.depth_jump as f64, 0.0, 10.0),
            ("lift.depth_jump_rel", l.depth_jump_rel as f64, 0.0, 10.0),
            ("lift.join_fraction", l.join_fraction as f64, 0.0, 1.0),
            ("lift.depth_bin", l.depth_bin as f64, 0.001, 1.0),
            ("lift.mode_keep", l.mode_keep as f64, 0.0, 1.0),
            ("lift.percentile_low", l.percentile_low as f64, 0.0, 1.0),
            ("lift.percentile_high", l.percentile_high as f64, 0.0, 1.0),
            ("lift.stride", l.stride as f64, 1.0, 64.0),
            ("lift.max_points", l.max_points as f64, 1.0, 1e7),
            ("lift.shrink", l.shrink as f64, 0.0, 0.5),
            ("lift.min_points", l.min_points as f64, 0.0, 1e7),
            ("lift.transparent_min_points", l.transparent_min_points as f64, 1.0, 1e7),
            ("support.distance", s.distance as f64, 1e-4, 1.0),
            ("support.distance_z2", s.distance_z2 as f64, 0.0, 1.0),
            ("support.max_planes", s.max_planes as f64, 0.0, 64.0),
            ("support.iterations", s.iterations as f64, 0.0, 1e6),
            ("support.score_samples", s.score_samples as f64, 1.0, 1e7),
            ("support.min_fraction", s.min_fraction as f64, 0.0, 1.0),
            ("support.min_segment", s.min_segment as f64, 0.0, 1e7),
            ("support.outside_min", s.outside_min as f64, 0.0, 1.0),
            ("support.planar_keep", s.planar_keep as f64, 0.0, 1.0),
            ("support.room_outside", s.room_outside as f64, 1e-6, 1000.0),
            ("support.room_angle_deg", s.room_angle_deg as f64, 0.0, 90.0),
            ("support.room_distance", s.room_distance as f64, 0.0, 1.0),
            ("support.floor_band", s.floor_band as f64, 0.0, 1.0),
            ("support.planar_colour", s.planar_colour as f64, 0.0, 1000.0),
            ("voxm.voxel", v.voxel as f64, 0.001, 1.0),
            ("voxm.max_box_distance", v.max_box_distance as f64, 0.0, 1.0),
            ("mscc.connectivity", m.connectivity as f64, 6.0, 26.0),
            ("mscc.colour_threshold", m.colour_threshold as f64, 0.0, 442.0),
            ("mscc.normal_threshold_deg", m.normal_threshold_deg as f64, 0.0, 180.0),
            ("mscc.absorb_max_voxels", m.absorb_max_voxels as f64, 0.0, 1e9),
            ("mscc.min_label_fraction", m.min_label_fraction as f64, 0.0, 1.0),
            ("fusion.merge_iou", f.merge_iou as f64, 0.0, 1.0),
            ("fusion.merge_distance", f.merge_distance as f64, 0.0, 100.0),
            ("fusion.other_threshold", f.other_threshold as f64, 0.0, 1.0),
            ("fusion.min_observations", f.min_observations as f64, 0.0, 1e6),
            ("propagation.background_weight", p.background_weight as f64, 0.0, 1e6),
            ("propagation.evidence_radius", p.evidence_radius as f64, 0.0, 8.0),
            ("propagation.pose_translation", p.pose_translation, 0.0, 10.0),
            ("propagation.pose_rotation_deg", p.pose_rotation_deg, 0.0, 180.0),
            ("keyframes.min_translation", k.min_translation, 0.0, 100.0),
            ("keyframes.min_rotation_deg", k.min_rotation_deg, 0.0, 180.0),
            ("keyframes.max_frames", k.max_frames as f64, 1.0, 1e6),
            ("keyframes.detection_time_tolerance", k.detection_time_tolerance, 0.0, 10.0),
        ]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_numeric_key_of_the_shipped_config_has_a_checked_range() {
        fn leaves(prefix: &str, t: &toml::Table, out: &mut Vec<String>) {
            for (k, v) in t {
                let key = if prefix.is_empty() { k.clone() } else { format!("{prefix}.{k}") };
                match v {
                    toml::Value::Table(t) => leaves(&key, t, out),
                    toml::Value::Integer(_) | toml::Value::Float(_) => out.push(key),
                    _ => {}
                }
            }
        }
        let mut keys = Vec::new();
        leaves("", &toml::from_str(DEFAULT_TOML).unwrap(), &mut keys);
        let checked = MappingConfig::default().checked_values();
        for key in &keys {
            assert!(checked.iter().any(|(k, ..)| k == key), "{key} has no checked range");
        }
        // And each range is enforced: below its low end, NaN and infinity are refused by name.
        for &(key, _, lo, _) in &checked {
            for v in ["nan", "inf", &format!("{}", lo - 1.0)] {
                let o = Overrides::parse(&[format!("{key}={v}")]).unwrap();
                match MappingConfig::default_with(&o) {
                    Err(e) => assert!(e.to_string().contains(key), "{key}={v}: {e}"),
                    Ok(_) => panic!("{key}={v} accepted"),
                }
            }
        }
    }

    #[test]
    fn mutated_configs_load_or_fail_naming_the_file_never_panic() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("mapping.toml");
        for (k, bytes) in
            matmap_data::mutate::mutations(DEFAULT_TOML.as_bytes(), 300, 0xC0F1).into_iter().enumerate()
        {
            std::fs::write(&path, &bytes).unwrap();
            if let Err(e) = MappingConfig::load(&path) {
                assert!(e.to_string().contains("mapping.toml"), "case {k}: {e}");
            }
        }
    }

    #[test]
    fn shipped_default_parses_and_validation_rejects_bad_scales() {
        let c = MappingConfig::default();
        assert_eq!(c.fusion.mode, FusionMode::Voting);
        let text = DEFAULT_TOML.replace("scales = [0.4, 0.1]", "scales = [0.1, 0.2]");
        let e = MappingConfig::from_toml_str(&text).unwrap_err().to_string();
        assert!(e.contains("decreasing"), "{e}");
        let text = DEFAULT_TOML.replace("connectivity = 26", "connectivity = 8");
        assert!(MappingConfig::from_toml_str(&text).is_err());
        for (from, to, key) in [
            ("depth_bin = 0.05", "depth_bin = 0.0", "lift.depth_bin"),
            ("point_voxel = 0.02", "point_voxel = 0.000001", "cloud.point_voxel"),
            ("truncation = 0.06", "truncation = 0.01", "tsdf.truncation"),
            ("outside_min = 0.25", "outside_min = 1.5", "support.outside_min"),
            ("floor_band = 0.1", "floor_band = -0.1", "support.floor_band"),
            ("room_angle_deg = 5.0", "room_angle_deg = 120.0", "support.room_angle_deg"),
            ("room_outside = 0.5", "room_outside = 0.0", "support.room_outside"),
        ] {
            assert!(DEFAULT_TOML.contains(from), "{from}");
            let e = MappingConfig::from_toml_str(&DEFAULT_TOML.replace(from, to)).unwrap_err().to_string();
            assert!(e.contains(key), "{to}: {e}");
        }
    }
}
