//! TUM RGB-D's text files (`rgb.txt`, `depth.txt`, `groundtruth.txt`, trajectories), parsed
//! exactly as TUM's own tools do: `,` and tab count as spaces, empty lines and lines starting
//! with `#` are skipped, the first field is a timestamp in seconds.

use std::fmt::Write as _;
use std::path::Path;

use crate::error::{DataError, Result};

/// One line of a TUM list: its timestamp and the remaining fields.
#[derive(Debug, Clone, PartialEq)]
pub struct ListEntry {
    pub timestamp: f64,
    pub fields: Vec<String>,
    /// 1-based line number in the file, for error messages.
    pub line: usize,
}

/// Parses TUM list text; `origin` names the file in errors.
pub fn parse_list(text: &str, origin: &Path) -> Result<Vec<ListEntry>> {
    let mut out = Vec::new();
    for (i, raw) in text.lines().enumerate() {
        let line = raw.replace([',', '\t'], " ");
        let line = line.trim();
        if line.is_empty() || line.starts_with('#') {
            continue;
        }
        let mut parts = line.split_whitespace();
        let ts_text = parts.next().unwrap_or_default();
        let timestamp: f64 = ts_text.parse().map_err(|_| {
            DataError::parse(origin, format!("line {}: `{ts_text}` is not a timestamp", i + 1))
        })?;
        if !timestamp.is_finite() {
            return Err(DataError::parse(origin, format!("line {}: timestamp is not finite", i + 1)));
        }
        out.push(ListEntry { timestamp, fields: parts.map(str::to_string).collect(), line: i + 1 });
    }
    Ok(out)
}

pub fn read_list(path: &Path) -> Result<Vec<ListEntry>> {
    let text = std::fs::read_to_string(path).map_err(|e| DataError::io(path, e))?;
    parse_list(&text, path)
}

/// Writes a list with TUM's three-line comment header, atomically.
pub fn write_list(path: &Path, header: &[&str], rows: impl IntoIterator<Item = (f64, String)>) -> Result<()> {
    let mut s = String::new();
    for h in header {
        let _ = writeln!(s, "# {h}");
    }
    for (ts, rest) in rows {
        let _ = writeln!(s, "{ts:.6} {rest}");
    }
    crate::fsutil::write_atomic(path, s.as_bytes())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_like_tum_tools() {
        let text = "# comment\n\n1305031102.175304 rgb/1305031102.175304.png\n1305031102.2,a,b\n\t1.5\tx\n";
        let l = parse_list(text, Path::new("rgb.txt")).unwrap();
        assert_eq!(l.len(), 3);
        assert_eq!(l[0].timestamp, 1305031102.175304);
        assert_eq!(l[0].fields, vec!["rgb/1305031102.175304.png"]);
        assert_eq!(l[1].fields, vec!["a", "b"]);
        assert_eq!(l[2].timestamp, 1.5);
        assert_eq!(l[2].line, 5);
    }

    #[test]
    fn bad_timestamp_names_file_and_line() {
        let e = parse_list("# x\nabc def\n", Path::new("depth.txt")).unwrap_err().to_string();
        assert!(e.contains("depth.txt") && e.contains("line 2"), "{e}");
    }
}
