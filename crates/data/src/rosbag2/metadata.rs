//! A rosbag2 folder's `metadata.yaml`: under `rosbag2_bagfile_information`, the
//! `storage_identifier` (`mcap` or `sqlite3`), the `relative_file_paths` of the storage files,
//! and the compression settings. Bags compressed by rosbag2 (whole files or each message, zstd)
//! are refused with the command that decompresses them.

use std::path::Path;

use yaml_rust2::{Yaml, YamlLoader};

use crate::error::{DataError, Result};

use super::{MCAP_MAGIC, SQLITE_MAGIC};

/// The storage plugin of a bag.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Storage {
    Mcap,
    Sqlite3,
}

impl Storage {
    pub fn name(self) -> &'static str {
        match self {
            Storage::Mcap => "mcap",
            Storage::Sqlite3 => "sqlite3",
        }
    }

    /// The storage of a single file, from its first bytes.
    pub fn sniff(path: &Path) -> Result<Storage> {
        let mut head = [0u8; 16];
        use std::io::Read;
        let n = std::fs::File::open(path)
            .and_then(|mut f| f.read(&mut head))
            .map_err(|e| DataError::io(path, e))?;
        if head[..n].starts_with(MCAP_MAGIC) {
            Ok(Storage::Mcap)
        } else if head[..n].starts_with(SQLITE_MAGIC) {
            Ok(Storage::Sqlite3)
        } else {
            Err(DataError::format(path, "neither an MCAP file nor an SQLite database (no magic bytes)"))
        }
    }
}

#[derive(Debug, Clone, PartialEq)]
pub struct Metadata {
    pub storage: Storage,
    pub relative_file_paths: Vec<String>,
}

impl Metadata {
    pub fn read(path: &Path) -> Result<Metadata> {
        let text = std::fs::read_to_string(path).map_err(|e| DataError::io(path, e))?;
        Metadata::parse(&text, path)
    }

    pub fn parse(text: &str, origin: &Path) -> Result<Metadata> {
        let err = |m: String| DataError::format(origin, m);
        let docs = YamlLoader::load_from_str(text).map_err(|e| err(format!("not YAML: {e}")))?;
        let info = docs
            .first()
            .map(|d| &d["rosbag2_bagfile_information"])
            .filter(|i| !i.is_badvalue())
            .ok_or_else(|| err("no `rosbag2_bagfile_information`: not a rosbag2 metadata.yaml".into()))?;
        let storage = match info["storage_identifier"].as_str() {
            Some("mcap") => Storage::Mcap,
            Some("sqlite3") => Storage::Sqlite3,
            Some(other) => return Err(err(format!("storage `{other}` is not supported (mcap or sqlite3)"))),
            None => return Err(err("no `storage_identifier`".into())),
        };
        let mode = info["compression_mode"].as_str().unwrap_or("");
        if !mode.is_empty() && !mode.eq_ignore_ascii_case("none") {
            let format = info["compression_format"].as_str().unwrap_or("?");
            return Err(err(format!(
                "the bag is compressed by rosbag2 ({format}, mode {mode}); decompress it first: \
                 `ros2 bag convert` with an output that has no compression"
            )));
        }
        let files = match &info["relative_file_paths"] {
            Yaml::Array(a) => a
                .iter()
                .map(|y| {
                    y.as_str()
                        .map(str::to_string)
                        .ok_or_else(|| err("a relative_file_paths entry is not a string".into()))
                })
                .collect::<Result<Vec<_>>>()?,
            _ => return Err(err("no `relative_file_paths` list".into())),
        };
        if files.is_empty() {
            return Err(err("`relative_file_paths` is empty".into()));
        }
        for f in &files {
            if Path::new(f).is_absolute()
                || Path::new(f).components().any(|c| matches!(c, std::path::Component::ParentDir))
            {
                return Err(err(format!("storage file `{f}` is not inside the bag folder")));
            }
        }
        Ok(Metadata { storage, relative_file_paths: files })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reads_storage_and_files_and_refuses_compressed_or_foreign_bags() {
        let o = Path::new("bag/metadata.yaml");
        let ok = "rosbag2_bagfile_information:\n  version: 8\n  storage_identifier: mcap\n  relative_file_paths:\n  - b_0.mcap\n  - b_1.mcap\n  compression_format: ''\n  compression_mode: ''\n";
        let m = Metadata::parse(ok, o).unwrap();
        assert_eq!(
            m,
            Metadata {
                storage: Storage::Mcap,
                relative_file_paths: vec!["b_0.mcap".into(), "b_1.mcap".into()]
            }
        );
        for (text, want) in [
            (ok.replace("mcap\n  relative", "rosbag_v1\n  relative"), "`rosbag_v1` is not supported"),
            (
                ok.replace("compression_mode: ''", "compression_mode: FILE")
                    .replace("format: ''", "format: zstd"),
                "decompress",
            ),
            (ok.replace("rosbag2_bagfile_information", "other"), "not a rosbag2"),
            (ok.replace("- b_0.mcap", "- ../x.mcap"), "not inside"),
            ("a: [".to_string(), "not YAML"),
        ] {
            let e = Metadata::parse(&text, o).unwrap_err().to_string();
            assert!(e.contains("metadata.yaml") && e.contains(want), "{e}");
        }
    }
}
