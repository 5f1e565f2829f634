//! Shared by the bag tests: where evo's real test data is.

use std::path::{Path, PathBuf};

/// evo 1.38.1's `test/data` (`MATMAP_EVO_DIR`, else `.cache/evo/evo-1.38.1`), checked to hold `file`.
pub fn evo_data(file: &str) -> PathBuf {
    let dir = std::env::var_os("MATMAP_EVO_DIR")
        .map(PathBuf::from)
        .unwrap_or_else(|| Path::new(env!("CARGO_MANIFEST_DIR")).join("../../.cache/evo/evo-1.38.1"));
    let data = dir.join("test/data");
    assert!(
        data.join(file).is_file(),
        "evo test data not found in {}: run scripts/fetch-evo.sh",
        dir.display()
    );
    data
}
