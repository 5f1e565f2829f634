//! The fixed material taxonomy (docs/formats.md; paper §IV-A: ten materials plus `other`).
//!
//! Every file format matmap reads or writes uses these indices; dataset-specific category names
//! are mapped onto them by [`MaterialMap`] tables in `configs/materials/`.

use std::collections::BTreeMap;
use std::fmt;
use std::path::Path;
use std::str::FromStr;

use serde::{Deserialize, Serialize};

use crate::error::DataError;

/// One material class. `Other` is what the classifier says when its top probability is below the
/// configured threshold (0.5 in the paper); `Unlabeled` (index 255) marks pixels/points with no label.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Material {
    Cardboard = 0,
    Ceramic = 1,
    Cloth = 2,
    Glass = 3,
    Metal = 4,
    Paper = 5,
    Plastic = 6,
    Rubber = 7,
    Sponge = 8,
    Wood = 9,
    Other = 10,
    Unlabeled = 255,
}

impl Material {
    /// The ten materials a classifier is trained on, in index order.
    pub const CLASSES: [Material; 10] = [
        Material::Cardboard,
        Material::Ceramic,
        Material::Cloth,
        Material::Glass,
        Material::Metal,
        Material::Paper,
        Material::Plastic,
        Material::Rubber,
        Material::Sponge,
        Material::Wood,
    ];
    /// The ten classes plus `other`: the 11 entries of `material_probs` and of a map's labels.
    pub const WITH_OTHER: [Material; 11] = [
        Material::Cardboard,
        Material::Ceramic,
        Material::Cloth,
        Material::Glass,
        Material::Metal,
        Material::Paper,
        Material::Plastic,
        Material::Rubber,
        Material::Sponge,
        Material::Wood,
        Material::Other,
    ];
    /// Number of trainable classes.
    pub const NUM_CLASSES: usize = 10;

    pub fn index(self) -> u8 {
        self as u8
    }

    pub fn from_index(index: u8) -> Option<Material> {
        match index {
            0..=10 => Some(Material::WITH_OTHER[index as usize]),
            255 => Some(Material::Unlabeled),
            _ => None,
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            Material::Cardboard => "cardboard",
            Material::Ceramic => "ceramic",
            Material::Cloth => "cloth",
            Material::Glass => "glass",
            Material::Metal => "metal",
            Material::Paper => "paper",
            Material::Plastic => "plastic",
            Material::Rubber => "rubber",
            Material::Sponge => "sponge",
            Material::Wood => "wood",
            Material::Other => "other",
            Material::Unlabeled => "unlabeled",
        }
    }

    /// The static colour map L → C of the paper's semantic map (§III-D), used for `map.ply`
    /// colours and label images. Chosen to be distinguishable, not taken from the paper.
    pub fn colour(self) -> [u8; 3] {
        match self {
            Material::Cardboard => [196, 142, 84],
            Material::Ceramic => [230, 230, 210],
            Material::Cloth => [200, 60, 160],
            Material::Glass => [90, 200, 230],
            Material::Metal => [130, 140, 160],
            Material::Paper => [250, 245, 120],
            Material::Plastic => [230, 70, 50],
            Material::Rubber => [40, 40, 40],
            Material::Sponge => [250, 180, 40],
            Material::Wood => [120, 70, 30],
            Material::Other => [160, 160, 160],
            Material::Unlabeled => [0, 0, 0],
        }
    }

    /// Comma-separated names of indices 0..=10, for file headers (`comment materials: ...`).
    pub fn header_list() -> String {
        Material::WITH_OTHER.iter().map(|m| m.name()).collect::<Vec<_>>().join(",")
    }
}

impl fmt::Display for Material {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for Material {
    type Err = DataError;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let lower = s.trim().to_ascii_lowercase();
        Material::WITH_OTHER
            .iter()
            .chain(std::iter::once(&Material::Unlabeled))
            .find(|m| m.name() == lower)
            .copied()
            .ok_or_else(|| DataError::UnknownMaterial(s.to_string()))
    }
}

/// Applies the `other` rule (paper §IV-A) to a probability vector over [`Material::CLASSES`].
pub fn decide(probs: &[f32], other_threshold: f32) -> Material {
    let (best, p) = probs
        .iter()
        .take(Material::NUM_CLASSES)
        .enumerate()
        .fold((0usize, f32::NEG_INFINITY), |acc, (i, &p)| if p > acc.1 { (i, p) } else { acc });
    // NaN probabilities fail this comparison too, so they end up as `other`.
    if p.is_nan() || p < other_threshold { Material::Other } else { Material::CLASSES[best] }
}

/// A dataset's own category names mapped onto the taxonomy (`configs/materials/<dataset>.toml`).
///
/// The file has a `[map]` table `category = "material"`; categories absent from it, or mapped to
/// `"none"`, are dropped by the readers and counted.
#[derive(Debug, Clone, Default, Serialize, Deserialize)]
pub struct MaterialMap {
    /// Dataset name, for messages.
    #[serde(default)]
    pub dataset: String,
    pub map: BTreeMap<String, String>,
}

impl MaterialMap {
    pub fn from_toml_str(text: &str, origin: &Path) -> Result<Self, DataError> {
        let parsed: MaterialMap =
            toml::from_str(text).map_err(|e| DataError::parse(origin, format!("material map: {e}")))?;
        for (cat, mat) in &parsed.map {
            if mat != "none" {
                mat.parse::<Material>().map_err(|_| {
                    DataError::parse(origin, format!("category `{cat}` maps to unknown material `{mat}`"))
                })?;
            }
        }
        Ok(parsed)
    }

    pub fn load(path: &Path) -> Result<Self, DataError> {
        let text = std::fs::read_to_string(path).map_err(|e| DataError::io(path, e))?;
        Self::from_toml_str(&text, path)
    }

    /// The material of a category, or `None` when the category is unmapped or mapped to `none`.
    pub fn material(&self, category: &str) -> Option<Material> {
        self.map.get(category).filter(|m| m.as_str() != "none").and_then(|m| m.parse().ok())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn indices_round_trip_and_match_spec() {
        for (i, m) in Material::WITH_OTHER.iter().enumerate() {
            assert_eq!(m.index() as usize, i);
            assert_eq!(Material::from_index(i as u8), Some(*m));
            assert_eq!(m.name().parse::<Material>().unwrap(), *m);
        }
        assert_eq!(Material::from_index(255), Some(Material::Unlabeled));
        assert_eq!(Material::from_index(11), None);
        assert_eq!(Material::Wood.index(), 9);
        assert!(Material::header_list().starts_with("cardboard,ceramic,cloth"));
    }

    #[test]
    fn other_rule_applies_below_threshold() {
        let mut p = [0.05f32; 10];
        p[3] = 0.55;
        assert_eq!(decide(&p, 0.5), Material::Glass);
        p[3] = 0.45;
        assert_eq!(decide(&p, 0.5), Material::Other);
        assert_eq!(decide(&[f32::NAN; 10], 0.5), Material::Other);
    }

    #[test]
    fn map_rejects_unknown_material() {
        let err =
            MaterialMap::from_toml_str("[map]\nfabric = \"velvet\"\n", Path::new("x.toml")).unwrap_err();
        assert!(err.to_string().contains("velvet"), "{err}");
        let ok =
            MaterialMap::from_toml_str("[map]\nfabric = \"cloth\"\nsky = \"none\"\n", Path::new("x.toml"))
                .unwrap();
        assert_eq!(ok.material("fabric"), Some(Material::Cloth));
        assert_eq!(ok.material("sky"), None);
        assert_eq!(ok.material("brick"), None);
    }
}
