//! Where the category → material tables of `configs/materials/` come from (docs/datasets.md).
//!
//! The mappings are data, not code: a user edits `configs/materials/<name>.toml` or passes
//! `--materials FILE`. So that the binary also works from any folder, the committed defaults
//! are embedded with `include_str!` and used when no file is found.

use std::fmt;
use std::path::{Path, PathBuf};

use crate::error::{DataError, Result};
use crate::taxonomy::MaterialMap;

/// The default tables, by name (`<name>.toml` under `configs/materials/`).
const EMBEDDED: [(&str, &str); 4] = [
    ("minc", include_str!("../../../configs/materials/minc.toml")),
    ("fmd", include_str!("../../../configs/materials/fmd.toml")),
    ("washington", include_str!("../../../configs/materials/washington.toml")),
    ("washington-high", include_str!("../../../configs/materials/washington-high.toml")),
];

/// Names of the embedded default tables.
pub fn embedded_names() -> impl Iterator<Item = &'static str> {
    EMBEDDED.iter().map(|(n, _)| *n)
}

/// The embedded copy of `configs/materials/<name>.toml`.
pub fn embedded(name: &str) -> Result<MaterialMap> {
    let (_, text) = EMBEDDED.iter().find(|(n, _)| *n == name).ok_or_else(|| {
        DataError::format(
            Path::new(&format!("configs/materials/{name}.toml")),
            format!(
                "no embedded material map of that name (known: {})",
                embedded_names().collect::<Vec<_>>().join(", ")
            ),
        )
    })?;
    MaterialMap::from_toml_str(text, Path::new(&format!("<embedded configs/materials/{name}.toml>")))
}

/// Where a resolved map was read from, for reports.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum MapSource {
    File(PathBuf),
    Embedded(String),
}

impl fmt::Display for MapSource {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            MapSource::File(p) => write!(f, "{}", p.display()),
            MapSource::Embedded(n) => write!(f, "embedded configs/materials/{n}.toml"),
        }
    }
}

/// The file a dataset may carry as its own material map (`matmap synth` writes one beside its
/// crops).
pub const DATASET_MAP: &str = "materials.toml";

/// The files tried, in order, when no `--materials FILE` is given: the dataset's own
/// `materials.toml`, then `configs/materials/<name>.toml` inside the data root, next to it (in its
/// parent), then under the current directory. Training and `matmap data inspect` both resolve
/// through this list.
pub fn candidate_paths(name: &str, data_root: &Path) -> Vec<PathBuf> {
    let rel = Path::new("configs").join("materials").join(format!("{name}.toml"));
    let mut out = vec![data_root.join(DATASET_MAP), data_root.join(&rel)];
    if let Some(parent) = data_root.parent() {
        out.push(parent.join(&rel));
    }
    if let Ok(cwd) = std::env::current_dir() {
        out.push(cwd.join(&rel));
    }
    out.dedup();
    out
}

/// Resolves the material map for dataset table `name`: the explicit file if one is given (it must
/// exist), else the first [`candidate_paths`] file that exists, else the embedded default.
pub fn resolve(explicit: Option<&Path>, name: &str, data_root: &Path) -> Result<(MaterialMap, MapSource)> {
    if let Some(p) = explicit {
        return Ok((MaterialMap::load(p)?, MapSource::File(p.to_path_buf())));
    }
    for p in candidate_paths(name, data_root) {
        if p.is_file() {
            return Ok((MaterialMap::load(&p)?, MapSource::File(p)));
        }
    }
    Ok((embedded(name)?, MapSource::Embedded(name.to_string())))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::taxonomy::Material;

    #[test]
    fn embedded_tables_parse_and_match_the_notes() {
        let minc = embedded("minc").unwrap();
        assert_eq!(minc.map.len(), 23);
        assert_eq!(minc.material("fabric"), Some(Material::Cloth));
        assert_eq!(minc.material("mirror"), None);
        let fmd = embedded("fmd").unwrap();
        assert_eq!(fmd.map.len(), 10);
        let mapped: Vec<_> = fmd.map.keys().filter(|c| fmd.material(c).is_some()).collect();
        assert_eq!(mapped, ["fabric", "glass", "metal", "paper", "plastic", "wood"]);
        let wash = embedded("washington").unwrap();
        assert_eq!(wash.map.len(), 51);
        assert_eq!(wash.map.values().filter(|m| *m == "none").count(), 14);
        assert_eq!(wash.material("rubber_eraser"), Some(Material::Rubber));
        assert_eq!(wash.material("cereal_box"), Some(Material::Cardboard));
        assert!(embedded("nope").is_err());
    }

    /// washington-high.toml must be exactly washington.toml restricted to `confidence = "high"`.
    #[test]
    fn high_confidence_variant_agrees_with_confidence_column() {
        let text = include_str!("../../../configs/materials/washington.toml");
        let value: toml::Value = toml::from_str(text).unwrap();
        let conf = value["confidence"].as_table().unwrap();
        let full = embedded("washington").unwrap();
        let high = embedded("washington-high").unwrap();
        assert_eq!(conf.len(), 51);
        assert_eq!(high.map.keys().collect::<Vec<_>>(), full.map.keys().collect::<Vec<_>>());
        for (cat, mat) in &full.map {
            let c = conf[cat].as_str().unwrap();
            assert_eq!(c == "produce", mat == "none", "{cat}");
            let expect = if c == "high" { full.material(cat) } else { None };
            assert_eq!(high.material(cat), expect, "{cat}");
        }
    }

    #[test]
    fn resolve_prefers_explicit_then_files_then_embedded() {
        let dir = tempfile::tempdir().unwrap();
        let root = dir.path().join("data");
        std::fs::create_dir_all(&root).unwrap();
        let (m, src) = resolve(None, "fmd", &root).unwrap();
        // The current directory may be the crate folder (no configs/ there) or the workspace.
        assert!(
            matches!(src, MapSource::Embedded(_))
                || matches!(&src, MapSource::File(p) if p.ends_with("configs/materials/fmd.toml"))
        );
        assert_eq!(m.material("fabric"), Some(Material::Cloth));
        let beside = dir.path().join("configs/materials");
        std::fs::create_dir_all(&beside).unwrap();
        std::fs::write(beside.join("fmd.toml"), "[map]\nfabric = \"paper\"\n").unwrap();
        let (m, src) = resolve(None, "fmd", &root).unwrap();
        assert_eq!(src, MapSource::File(beside.join("fmd.toml")));
        assert_eq!(m.material("fabric"), Some(Material::Paper));
        let own = dir.path().join("own.toml");
        std::fs::write(&own, "[map]\nfabric = \"metal\"\n").unwrap();
        let (m, _) = resolve(Some(&own), "fmd", &root).unwrap();
        assert_eq!(m.material("fabric"), Some(Material::Metal));
        let err = resolve(Some(&dir.path().join("missing.toml")), "fmd", &root).unwrap_err().to_string();
        assert!(err.contains("missing.toml"), "{err}");
    }
}
