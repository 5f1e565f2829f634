//! `manifest.json`: how a folder of outputs is committed as one set. Every file of the set is
//! written atomically first, the manifest last, naming each file with its size and 64-bit FNV-1a
//! checksum; a writer that starts over removes the manifest before its first file. A reader that
//! finds no manifest, or a file that disagrees with it, knows the folder is not one complete set
//! (a run killed halfway, a file replaced by hand) and says so instead of mixing two runs.

use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::error::{DataError, Result};
use crate::fsutil::write_atomic;

/// File name of the manifest inside the folder.
pub const MANIFEST: &str = "manifest.json";

/// 64-bit FNV-1a: any single changed byte changes it (each step is a bijection of the state).
pub fn fnv1a64(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325u64, |h, b| (h ^ *b as u64).wrapping_mul(0x0100_0000_01b3))
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct Manifest {
    /// What the folder is (`matmap-map-folder/1`, ...).
    format: String,
    files: Vec<Entry>,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct Entry {
    name: String,
    bytes: u64,
    /// FNV-1a of the content, 16 hex digits.
    fnv1a64: String,
}

/// Removes the folder's manifest (before a set is rewritten); no manifest is not an error.
pub fn retract(dir: &Path) -> Result<()> {
    let path = dir.join(MANIFEST);
    match std::fs::remove_file(&path) {
        Err(e) if e.kind() != std::io::ErrorKind::NotFound => Err(DataError::io(&path, e)),
        _ => Ok(()),
    }
}

/// Writes the manifest of `files` (names inside `dir`, already written) for a set of kind
/// `format`.
pub fn commit(dir: &Path, format: &str, files: &[&str]) -> Result<()> {
    let mut entries = Vec::with_capacity(files.len());
    for name in files {
        let path = dir.join(name);
        let content = std::fs::read(&path).map_err(|e| DataError::io(&path, e))?;
        entries.push(Entry {
            name: name.to_string(),
            bytes: content.len() as u64,
            fnv1a64: format!("{:016x}", fnv1a64(&content)),
        });
    }
    let manifest = Manifest { format: format.to_string(), files: entries };
    let json = serde_json::to_vec_pretty(&manifest).expect("plain data serialises");
    write_atomic(&dir.join(MANIFEST), &json)
}

/// Checks that `dir` holds one complete set of kind `format`: the manifest exists and every file
/// it names has its size and checksum. The error names the folder or the file and what differs.
pub fn verify(dir: &Path, format: &str) -> Result<()> {
    let path = dir.join(MANIFEST);
    let text = match std::fs::read_to_string(&path) {
        Ok(t) => t,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
            return Err(DataError::format(
                dir,
                format!(
                    "no {MANIFEST}: not a complete output set (the run that wrote it did not finish, or an \
                     older matmap wrote it): write it again"
                ),
            ));
        }
        Err(e) => return Err(DataError::io(&path, e)),
    };
    let manifest: Manifest =
        serde_json::from_str(&text).map_err(|e| DataError::format(&path, e.to_string()))?;
    if manifest.format != format {
        return Err(DataError::format(&path, format!("format `{}`, expected `{format}`", manifest.format)));
    }
    for entry in &manifest.files {
        let file = dir.join(&entry.name);
        let content = std::fs::read(&file).map_err(|e| {
            DataError::format(&path, format!("names `{}`, which cannot be read: {e}", entry.name))
        })?;
        let sum = format!("{:016x}", fnv1a64(&content));
        if content.len() as u64 != entry.bytes || sum != entry.fnv1a64 {
            return Err(DataError::format(
                &file,
                format!(
                    "differs from {MANIFEST} ({} bytes, checksum {sum}; the manifest says {} bytes, {}): \
                     the folder mixes files of different runs",
                    content.len(),
                    entry.bytes,
                    entry.fnv1a64
                ),
            ));
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_committed_set_verifies_and_a_mixed_or_unfinished_one_does_not() {
        let dir = tempfile::tempdir().unwrap();
        let d = dir.path();
        std::fs::write(d.join("a.txt"), "one").unwrap();
        std::fs::write(d.join("b.txt"), "two").unwrap();
        let err = verify(d, "test/1").unwrap_err().to_string();
        assert!(err.contains("no manifest.json"), "{err}");
        commit(d, "test/1", &["a.txt", "b.txt"]).unwrap();
        verify(d, "test/1").unwrap();
        assert!(verify(d, "other/1").unwrap_err().to_string().contains("expected `other/1`"));
        // A file of another run (same size, other bytes).
        std::fs::write(d.join("b.txt"), "twp").unwrap();
        let err = verify(d, "test/1").unwrap_err().to_string();
        assert!(err.contains("b.txt") && err.contains("mixes"), "{err}");
        retract(d).unwrap();
        retract(d).unwrap();
        assert!(verify(d, "test/1").is_err());
    }

    #[test]
    fn fnv1a64_known_values() {
        // The published FNV-1a 64 test vectors.
        assert_eq!(fnv1a64(b""), 0xcbf2_9ce4_8422_2325);
        assert_eq!(fnv1a64(b"a"), 0xaf63_dc4c_8601_ec8c);
        assert_eq!(fnv1a64(b"foobar"), 0x8594_4171_f739_67e8);
    }
}
