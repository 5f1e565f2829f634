//! The synthetic world's configuration (`configs/synth/*.toml`): camera, sequence, room, sensor,
//! renderer and dataset sizes, plus the catalogue of materials and object classes.
//!
//! Everything that shapes the world is data. A config that omits `[materials]` or `[[classes]]`
//! takes them from `configs/synth/catalogue.toml`, embedded at build time so the binary works
//! from any folder.

use matmap_data::config_file::{self, Overrides};
use std::collections::BTreeMap;
use std::path::Path;

use serde::{Deserialize, Serialize};

use matmap_data::error::{DataError, Result};
use matmap_data::frame::Camera;
use matmap_data::taxonomy::Material;

const DEFAULT_CONFIG: &str = include_str!("../../../configs/synth/default.toml");
const CATALOGUE: &str = include_str!("../../../configs/synth/catalogue.toml");

#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SynthConfig {
    /// Name recorded in `synth.json`.
    pub name: String,
    /// Default seed (overridden by `--seed`).
    #[serde(default)]
    pub seed: u64,
    /// Pinhole intrinsics of the sequence camera (default freiburg2, 640×480, depth scale 5000).
    pub camera: Camera,
    pub sequence: SequenceConfig,
    pub trajectory: TrajectoryConfig,
    pub room: RoomConfig,
    pub render: RenderConfig,
    pub sensor: SensorConfig,
    pub textures: TextureConfig,
    pub washington: WashingtonConfig,
    pub minc: MincConfig,
    pub yolo: YoloConfig,
    /// Domain randomisation of the room views (crop and YOLO sets); none when absent.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub randomise: Option<RandomiseConfig>,
    #[serde(default)]
    pub materials: BTreeMap<String, MaterialLook>,
    #[serde(default)]
    pub classes: Vec<ClassSpec>,
}

#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SequenceConfig {
    /// Length of the sequence in seconds (a replayed trajectory is cut to it).
    pub duration_s: f64,
    /// Frame rate of RGB and depth (TUM cameras: 30 Hz).
    pub fps: f64,
    /// Timestamp of the first frame of a generated trajectory (seconds since the epoch).
    pub start_time: f64,
}

#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TrajectoryConfig {
    /// `handheld` (orbit with hand jitter and roll), `robot` (planar, fixed height, no roll) or
    /// `loop` (hand-held, turning `revolutions` times about the table over the sequence, so the
    /// camera comes back to the views it started with: a place for loop closing to recognise).
    pub kind: String,
    /// Mean camera speed along the path (fr2_desk: about 0.2 m/s); `loop` takes its speed from
    /// `revolutions` instead.
    pub speed_mps: f64,
    /// Full turns about the table over the whole sequence (`loop` only; > 1 to revisit).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub revolutions: Option<f64>,
    /// Camera height range above the floor (m).
    pub height_m: [f64; 2],
    /// Orbit radius range around the focus table (m).
    pub radius_m: [f64; 2],
    /// Amplitude of the hand jitter (m) and its frequency range (Hz).
    pub jitter_m: f64,
    pub jitter_hz: [f64; 2],
    /// Roll jitter amplitude (degrees).
    pub roll_deg: f64,
    /// How far the look-at point wanders around the table centre (m).
    pub look_wander_m: f64,
}

#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RoomConfig {
    /// Room extent ranges (m): x, y and height.
    pub size_x: [f64; 2],
    pub size_y: [f64; 2],
    pub height: [f64; 2],
    /// Number of objects per room besides the tables (inclusive range; 10–30 in the default config).
    pub objects: [usize; 2],
    /// Number of tables/desks (the first stands where the camera looks).
    pub tables: [usize; 2],
    /// Looks of the room structure: floor, walls, ceiling (keys of `[materials]`-like looks).
    pub floor: SurfaceLook,
    pub walls: SurfaceLook,
    pub ceiling: SurfaceLook,
}

/// Appearance of a structural surface (not an object, so labelled 255 / instance 0).
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SurfaceLook {
    /// Procedural texture kind (see `textures::Procedural`).
    pub procedural: String,
    /// GIMP patterns tried first, by file stem.
    #[serde(default)]
    pub patterns: Vec<String>,
    pub colour: [u8; 3],
    pub tile_m: f64,
}

#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RenderConfig {
    /// Ambient light fraction.
    pub ambient: f64,
    /// Number of ceiling point lights.
    pub lights: usize,
    /// Light intensity (radiance at 1 m).
    pub light_intensity: f64,
    /// Cast shadow rays towards the first light.
    pub shadows: bool,
    /// Exposure multiplier before tone mapping.
    pub exposure: f64,
}

/// Domain randomisation of the room views that feed the crop and YOLO sets: per view, factors
/// drawn uniformly from these ranges scale the lights, the ambient term, the exposure and the
/// colour sensor's noise, and each colour channel gets its own gain (white balance). The
/// sequence is never randomised. Each draw is keyed by (seed, room, view), so the YOLO set and the
/// room-framed crops see the same frames.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RandomiseConfig {
    /// Factor on `render.light_intensity`.
    pub light_intensity: [f64; 2],
    /// Factor on `render.ambient`.
    pub ambient: [f64; 2],
    /// Factor on `render.exposure`.
    pub exposure: [f64; 2],
    /// Each channel's gain is drawn from [1 − w, 1 + w].
    pub white_balance: f64,
    /// Factor on the colour sensor's read and shot noise.
    pub noise: [f64; 2],
}

impl RandomiseConfig {
    /// Checks every range: finite, 0 < low ≤ high, and `white_balance` in [0, 1).
    pub fn validate(&self) -> Result<(), String> {
        for (key, [lo, hi]) in [
            ("light_intensity", self.light_intensity),
            ("ambient", self.ambient),
            ("exposure", self.exposure),
            ("noise", self.noise),
        ] {
            if !(lo.is_finite() && hi.is_finite() && lo > 0.0 && lo <= hi) {
                return Err(format!(
                    "randomise.{key} must be [low, high] with 0 < low <= high, got [{lo}, {hi}]"
                ));
            }
        }
        if !(0.0..1.0).contains(&self.white_balance) {
            return Err(format!("randomise.white_balance must be in [0, 1), got {}", self.white_balance));
        }
        Ok(())
    }
}

/// Depth and colour sensor model (docs/synth.md).
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SensorConfig {
    /// Valid depth range (m); outside it the sensor reports 0.
    pub min_range_m: f64,
    pub max_range_m: f64,
    /// Axial noise σ(z, θ) = a + b (z − z0)² + c / √z · θ² / (π/2 − θ)² (Nguyen et al. 2012).
    pub sigma_a: f64,
    pub sigma_b: f64,
    pub sigma_z0: f64,
    pub sigma_angle: f64,
    /// Kinect disparity quantisation: focal·baseline (px·m) and step (px); 0 disables it.
    pub focal_baseline: f64,
    pub disparity_step: f64,
    /// Depth discontinuity (m) above which an edge pixel may become a flying pixel, and its probability.
    pub flying_edge_m: f64,
    pub flying_prob: f64,
    /// Random speckle holes (probability per pixel).
    pub speckle_prob: f64,
    /// Dropout on dark surfaces: albedo luminance below `dark_albedo` drops with
    /// probability `dark_dropout · z / max_range`.
    pub dark_albedo: f64,
    pub dark_dropout: f64,
    /// Surfaces seen at grazing angles (cos θ below this) drop out.
    pub grazing_cos: f64,
    /// Offset (m) of the IR projector along the camera's +x axis: surfaces it cannot light (the
    /// shadow beside the left edge of every foreground object) have no depth. 0 disables.
    pub projector_baseline_m: f64,
    /// Colour sensor: read noise σ (of full scale), shot-noise gain, vignetting strength.
    pub read_noise: f64,
    pub shot_noise: f64,
    pub vignetting: f64,
}

#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TextureConfig {
    /// Folder of GIMP `.pat` tiles (Debian `gimp-data`, `gimp-data-extras`); read at run time.
    pub gimp_dir: String,
    /// Use the tiles when present (false: procedural only, as on a machine without gimp-data).
    pub use_gimp: bool,
    /// Fraction of objects that take a real tile when one exists for their material.
    pub tile_fraction: f64,
    /// Which of a material's patterns objects wear: `all` (both lists), `train` (`patterns`) or
    /// `held_out` (`held_out_patterns`; procedural where a material has none).
    #[serde(default)]
    pub split: TextureSplit,
}

/// The texture split of a world ([`TextureConfig::split`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum TextureSplit {
    #[default]
    All,
    Train,
    HeldOut,
}

impl MaterialLook {
    /// The pattern stems objects of this material may wear under `split`.
    pub fn patterns_for(&self, split: TextureSplit) -> Vec<String> {
        match split {
            TextureSplit::All => self.patterns.iter().chain(&self.held_out_patterns).cloned().collect(),
            TextureSplit::Train => self.patterns.clone(),
            TextureSplit::HeldOut => self.held_out_patterns.clone(),
        }
    }
}

#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WashingtonConfig {
    /// Rooms generated for the crop datasets (instances differ across rooms).
    pub rooms: usize,
    /// Camera of the crop views: Washington's Kinect is focal 570.3 px, centre (320, 240) in
    /// 1-based pixels, 640×480 (depthToCloud.m); the centre is (width/2 − 1, height/2 − 1) 0-based.
    pub focal_px: f64,
    pub width: u32,
    pub height: u32,
    /// Fraction of the image height the object's bounding sphere spans in a view.
    pub object_fill: f64,
    /// Camera elevations (degrees) of the three "videos"; ids 1, 2, 4 as in the real dataset.
    pub elevations_deg: Vec<f64>,
    /// Views per video around the object.
    pub frames_per_video: usize,
    /// Smallest visible object mask (pixels) for a view to be kept.
    pub min_pixels: usize,
    /// Margin (pixels) around the mask's bounding box.
    pub margin_px: u32,
    /// Where the crop views come from: `turntable` (object-centred views at the Washington
    /// camera, as the real dataset) or `room` (objects cut at their ground-truth boxes out of the
    /// YOLO set's full frames at the sequence camera, as the mapper's detector boxes are).
    #[serde(default)]
    pub framing: Framing,
    /// With `room` framing, every `room_view_step`-th YOLO frame gives crops (1 = all).
    #[serde(default = "one")]
    pub room_view_step: usize,
}

fn one() -> usize {
    1
}

/// How the crop datasets frame their objects (`washington.framing`).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Framing {
    #[default]
    Turntable,
    Room,
}

#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MincConfig {
    /// Patch side (MINC-2500: 362).
    pub patch: u32,
    /// Number of random train/validate/test splits (MINC-2500: 5) and their ratios (85:5:10).
    pub splits: usize,
    pub ratios: [f64; 3],
    /// JPEG quality of the patches.
    pub jpeg_quality: u8,
}

#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct YoloConfig {
    /// Full-frame views per crop room.
    pub views_per_room: usize,
    /// Fraction of views in `val`.
    pub val_fraction: f64,
    /// Boxes with fewer visible mask pixels are not labelled (YOLO labels and the sequence's
    /// `detections.jsonl`).
    pub min_pixels: usize,
}

/// How one taxonomy material looks and measures.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MaterialLook {
    /// Procedural texture kind used when no tile is at hand.
    pub procedural: String,
    /// GIMP pattern file stems (searched recursively under `gimp_dir`).
    #[serde(default)]
    pub patterns: Vec<String>,
    /// Patterns kept out of training worlds: used only with `textures.split = "held_out"` (and
    /// with `all`), so a test world shows surfaces no training world had.
    #[serde(default)]
    pub held_out_patterns: Vec<String>,
    /// Palette of base colours (sRGB); each object picks one.
    pub colours: Vec<[u8; 3]>,
    /// Re-colour real tiles to the palette colour (keeping their luminance pattern): for tiles
    /// whose own colour is not the material's (a crumpled-paper tile as brown cardboard).
    #[serde(default)]
    pub tint_tiles: bool,
    /// Texture tile size on the surface (m).
    pub tile_m: f64,
    /// Blinn-Phong specular strength and exponent.
    pub specular: f64,
    pub shininess: f64,
    /// Surface relief amplitude (m) and its period (m): corrugation, weave, pores.
    pub relief_m: f64,
    pub relief_period_m: f64,
    /// Transparency (glass): fraction of light transmitted, and the probability that the depth
    /// sensor sees through the surface (else it drops out or, rarely, returns the surface).
    #[serde(default)]
    pub transmission: f64,
    #[serde(default)]
    pub see_through: f64,
    /// Base dropout probability and dropout at specular highlights.
    #[serde(default)]
    pub dropout: f64,
    #[serde(default)]
    pub specular_dropout: f64,
}

/// One object class: its shape, allowed materials, size and where it stands.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ClassSpec {
    pub name: String,
    /// Shape builder: box, cylinder, sphere, chair, table, monitor, bottle, bin, cupboard, robot, mug.
    pub shape: String,
    pub materials: Vec<Material>,
    /// Size ranges (m): width (x), depth (y), height (z).
    pub size: [[f64; 2]; 3],
    /// floor, table, wall or door.
    pub place: String,
    /// Relative frequency.
    pub weight: f64,
}

impl SynthConfig {
    /// The embedded default config (`configs/synth/default.toml`).
    pub fn default_config() -> Result<SynthConfig> {
        Self::from_toml_str(DEFAULT_CONFIG, Path::new("configs/synth/default.toml"))
    }

    pub fn load(path: &Path) -> Result<SynthConfig> {
        Self::load_with(path, &Overrides::default())
    }

    /// The embedded default config with `--set` overrides.
    pub fn default_with(overrides: &Overrides) -> Result<SynthConfig> {
        let origin = Path::new("configs/synth/default.toml");
        Self::completed(config_file::from_text(DEFAULT_CONFIG, origin, overrides)?, origin)
    }

    /// [`SynthConfig::load`] with its `extends` chain and `--set` overrides.
    pub fn load_with(path: &Path, overrides: &Overrides) -> Result<SynthConfig> {
        Self::completed(config_file::load(path, overrides)?, path)
    }

    pub fn from_toml_str(text: &str, origin: &Path) -> Result<SynthConfig> {
        Self::completed(config_file::from_text(text, origin, &Overrides::default())?, origin)
    }

    /// Fills materials and classes from the catalogue where the file gives none, and validates.
    fn completed(mut cfg: SynthConfig, origin: &Path) -> Result<SynthConfig> {
        if cfg.materials.is_empty() || cfg.classes.is_empty() {
            let cat: Catalogue = toml::from_str(CATALOGUE)
                .map_err(|e| DataError::parse("configs/synth/catalogue.toml", e.to_string()))?;
            if cfg.materials.is_empty() {
                cfg.materials = cat.materials;
            }
            if cfg.classes.is_empty() {
                cfg.classes = cat.classes;
            }
        }
        cfg.validate(origin)?;
        Ok(cfg)
    }

    /// The look of a material (validated to exist for all ten classes).
    pub fn look(&self, m: Material) -> &MaterialLook {
        &self.materials[m.name()]
    }

    fn validate(&self, origin: &Path) -> Result<()> {
        let bad = |m: String| Err(DataError::parse(origin, m));
        self.camera.validate(origin)?;
        let s = &self.sequence;
        if !(s.duration_s > 0.0 && s.fps > 0.0 && s.duration_s.is_finite() && s.fps.is_finite()) {
            return bad(format!(
                "sequence: duration_s and fps must be positive, found {} and {}",
                s.duration_s, s.fps
            ));
        }
        let tr = &self.trajectory;
        if !matches!(tr.kind.as_str(), "handheld" | "robot" | "loop") {
            return bad(format!("trajectory.kind `{}` is not handheld, robot or loop", tr.kind));
        }
        match (tr.kind.as_str(), tr.revolutions) {
            ("loop", Some(n)) if n.is_finite() && n > 0.0 => {}
            ("loop", _) => return bad("trajectory.kind `loop` needs revolutions > 0".into()),
            (_, Some(_)) => return bad("trajectory.revolutions is only for kind `loop`".into()),
            _ => {}
        }
        if let Some(rz) = &self.randomise {
            rz.validate().map_err(|m| DataError::parse(origin, m))?;
        }
        let r = &self.room;
        for (name, v) in [("size_x", r.size_x), ("size_y", r.size_y), ("height", r.height)] {
            if !(v[0] >= 2.0 && v[1] >= v[0]) {
                return bad(format!("room.{name} = {v:?}: need 2 m ≤ min ≤ max"));
            }
        }
        if r.objects[0] > r.objects[1] || r.tables[0] == 0 || r.tables[0] > r.tables[1] {
            return bad("room.objects/tables: need min ≤ max and at least one table".into());
        }
        let sn = &self.sensor;
        if !(sn.min_range_m > 0.0 && sn.max_range_m > sn.min_range_m) {
            return bad("sensor: need 0 < min_range_m < max_range_m".into());
        }
        for m in Material::CLASSES {
            let Some(look) = self.materials.get(m.name()) else {
                return bad(format!("materials: no entry for `{m}`"));
            };
            if look.colours.is_empty()
                || look.tile_m.is_nan()
                || look.tile_m <= 0.0
                || look.relief_period_m.is_nan()
                || look.relief_period_m <= 0.0
            {
                return bad(format!("materials.{m}: needs colours, tile_m > 0 and relief_period_m > 0"));
            }
            crate::textures::Procedural::parse(&look.procedural)
                .map_err(|e| DataError::parse(origin, format!("materials.{m}: {e}")))?;
        }
        for look in [&r.floor, &r.walls, &r.ceiling] {
            crate::textures::Procedural::parse(&look.procedural)
                .map_err(|e| DataError::parse(origin, format!("room: {e}")))?;
        }
        for c in &self.classes {
            crate::scene::ShapeKind::parse(&c.shape)
                .map_err(|e| DataError::parse(origin, format!("class `{}`: {e}", c.name)))?;
            if !matches!(c.place.as_str(), "floor" | "table" | "wall" | "door") {
                return bad(format!(
                    "class `{}`: place `{}` is not floor, table, wall or door",
                    c.name, c.place
                ));
            }
            if c.materials.is_empty() || c.materials.iter().any(|m| m.index() >= 10) {
                return bad(format!("class `{}`: materials must be taxonomy classes", c.name));
            }
            if c.size.iter().any(|s| s[0].is_nan() || s[0] <= 0.0 || s[1].is_nan() || s[1] < s[0])
                || c.weight.is_nan()
                || c.weight <= 0.0
            {
                return bad(format!("class `{}`: sizes need 0 < min ≤ max and weight > 0", c.name));
            }
        }
        if !self.classes.iter().any(|c| c.shape == "table") {
            return bad("classes: need a class with shape `table` (the focus desk)".into());
        }
        let w = &self.washington;
        if w.elevations_deg.is_empty() || w.elevations_deg.len() > 3 {
            return bad("washington.elevations_deg: one to three elevations (videos 1, 2, 4)".into());
        }
        if w.room_view_step == 0 {
            return bad("washington.room_view_step: at least 1".into());
        }
        let m = &self.minc;
        if m.patch == 0
            || m.splits == 0
            || m.ratios.iter().any(|r| *r < 0.0)
            || m.ratios.iter().sum::<f64>() <= 0.0
        {
            return bad("minc: need patch > 0, splits > 0 and non-negative ratios".into());
        }
        self.validate_ranges().map_err(|m| DataError::parse(origin, m))
    }

    /// The numeric keys that scale the rendering, the sensor and the sets, each against its
    /// range; the message names the key, the value and the range.
    fn validate_ranges(&self) -> std::result::Result<(), String> {
        let check = |key: &str, v: f64, lo: f64, hi: f64| -> std::result::Result<(), String> {
            if v.is_finite() && (lo..=hi).contains(&v) {
                Ok(())
            } else {
                Err(format!("{key} = {v} is outside [{lo}, {hi}]"))
            }
        };
        let (r, sn) = (&self.render, &self.sensor);
        check("render.ambient", r.ambient, 0.0, 1.0)?;
        check("render.light_intensity", r.light_intensity, 0.0, 1e6)?;
        check("render.exposure", r.exposure, 1e-3, 1e3)?;
        check("render.lights", r.lights as f64, 1.0, 64.0)?;
        for (key, v) in [
            ("sensor.sigma_a", sn.sigma_a),
            ("sensor.sigma_b", sn.sigma_b),
            ("sensor.sigma_angle", sn.sigma_angle),
            ("sensor.focal_baseline", sn.focal_baseline),
            ("sensor.disparity_step", sn.disparity_step),
            ("sensor.flying_edge_m", sn.flying_edge_m),
            ("sensor.read_noise", sn.read_noise),
            ("sensor.shot_noise", sn.shot_noise),
            ("sensor.projector_baseline_m", sn.projector_baseline_m),
        ] {
            check(key, v, 0.0, 1e3)?;
        }
        for (key, v) in [
            ("sensor.flying_prob", sn.flying_prob),
            ("sensor.speckle_prob", sn.speckle_prob),
            ("sensor.dark_albedo", sn.dark_albedo),
            ("sensor.dark_dropout", sn.dark_dropout),
            ("sensor.grazing_cos", sn.grazing_cos),
            ("sensor.vignetting", sn.vignetting),
            ("textures.tile_fraction", self.textures.tile_fraction),
            ("yolo.val_fraction", self.yolo.val_fraction),
        ] {
            check(key, v, 0.0, 1.0)?;
        }
        let w = &self.washington;
        check("washington.focal_px", w.focal_px, 1.0, 1e5)?;
        check("washington.width", w.width as f64, 8.0, 8192.0)?;
        check("washington.height", w.height as f64, 8.0, 8192.0)?;
        check("washington.object_fill", w.object_fill, 0.01, 1.0)?;
        check("sequence.fps", self.sequence.fps, 0.1, 1000.0)?;
        Ok(())
    }
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct Catalogue {
    materials: BTreeMap<String, MaterialLook>,
    classes: Vec<ClassSpec>,
}

/// The shipped `configs/synth/small.toml`, for the unit tests of the synth modules.
#[cfg(test)]
pub(crate) fn small_for_tests() -> SynthConfig {
    SynthConfig::load(
        &std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../configs/synth/small.toml"),
    )
    .expect("configs/synth/small.toml loads")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numeric_ranges_are_checked_by_key() {
        let base = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../configs/synth/small.toml");
        for (set, key) in [
            ("render.ambient=1.5", "render.ambient"),
            ("sensor.speckle_prob=-0.1", "sensor.speckle_prob"),
            ("textures.tile_fraction=2.0", "textures.tile_fraction"),
            ("washington.focal_px=0.0", "washington.focal_px"),
            (
                "randomise={light_intensity=[1.0,0.5],ambient=[1.0,1.0],exposure=[1.0,1.0],white_balance=0.0,noise=[1.0,1.0]}",
                "randomise.light_intensity",
            ),
        ] {
            let overrides = Overrides::parse(&[set]).unwrap();
            let err = SynthConfig::load_with(&base, &overrides).unwrap_err().to_string();
            assert!(err.contains("small.toml") && err.contains(key), "{set}: {err}");
        }
    }

    #[test]
    fn loop_configs_load_and_revolutions_belong_to_loops() {
        let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../configs/synth");
        for name in ["loop.toml", "loop-160x120.toml"] {
            let c = SynthConfig::load(&root.join(name)).unwrap();
            assert_eq!((c.trajectory.kind.as_str(), c.trajectory.revolutions), ("loop", Some(1.3)), "{name}");
        }
        let text = std::fs::read_to_string(root.join("default.toml")).unwrap();
        let no_turns = text.replace("kind = \"handheld\"", "kind = \"loop\"");
        let e = SynthConfig::from_toml_str(&no_turns, Path::new("x.toml")).unwrap_err().to_string();
        assert!(e.contains("revolutions"), "{e}");
        let stray = text.replace("kind = \"handheld\"", "kind = \"handheld\"\nrevolutions = 2.0");
        let e = SynthConfig::from_toml_str(&stray, Path::new("x.toml")).unwrap_err().to_string();
        assert!(e.contains("only for kind `loop`"), "{e}");
    }
}
