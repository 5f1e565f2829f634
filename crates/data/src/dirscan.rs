//! Sorted folder listings for the image-dataset readers: the readers never depend on the order
//! `read_dir` happens to return, so samples, splits and folds are the same on every machine.

use std::path::{Path, PathBuf};

use crate::error::{DataError, Result};

/// One folder entry.
#[derive(Debug, Clone)]
pub struct Entry {
    pub name: String,
    pub path: PathBuf,
    pub is_dir: bool,
}

impl Entry {
    /// Lower-case extension (`"jpg"`), empty when there is none.
    pub fn extension(&self) -> String {
        Path::new(&self.name)
            .extension()
            .map(|e| e.to_string_lossy().to_ascii_lowercase())
            .unwrap_or_default()
    }
}

/// The entries of `dir`, sorted by name (symbolic links followed). An error names the folder.
pub fn list(dir: &Path) -> Result<Vec<Entry>> {
    let rd = std::fs::read_dir(dir).map_err(|e| DataError::io(dir, e))?;
    let mut out = Vec::new();
    for e in rd {
        let e = e.map_err(|err| DataError::io(dir, err))?;
        let path = e.path();
        // The entry's own type needs no extra system call on Linux; only links are followed.
        let ft = e.file_type().map_err(|err| DataError::io(&path, err))?;
        let is_dir = if ft.is_symlink() { path.is_dir() } else { ft.is_dir() };
        out.push(Entry { name: e.file_name().to_string_lossy().into_owned(), path, is_dir });
    }
    out.sort_by(|a, b| a.name.cmp(&b.name));
    Ok(out)
}

/// Image files the readers accept as RGB photographs.
pub fn is_image_ext(ext: &str) -> bool {
    matches!(ext, "jpg" | "jpeg" | "png")
}

/// `*.ext` for a file with an extension, else its name: a skip-reason key that stays one key per
/// kind of stray file (`*.m`, `*.asv`, `*.db`), not one per file.
pub fn kind(entry: &Entry) -> String {
    match entry.extension().as_str() {
        "" => entry.name.clone(),
        ext => format!("*.{ext}"),
    }
}

/// A stable skip reason for a stray (non-image) file: `Thumbs.db`, MATLAB `.m` / `.asv`, ...
pub fn stray_reason(entry: &Entry) -> String {
    format!("non-image file ({})", kind(entry))
}
