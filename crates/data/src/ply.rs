//! Binary little-endian PLY 1.0 point clouds (one `vertex` element of scalar properties): the one
//! PLY writer and header reader of the workspace, used for the SLAM's dense cloud and for
//! `map.ply` (docs/formats.md).
//!
//! Hand-written rather than through a general PLY crate: matmap writes and reads only this one
//! layout, millions of fixed-size records that are packed straight into one buffer, and the
//! header comments (material and class tables) must be written exactly; a general crate's
//! per-vertex property maps would cost a heap map per point for nothing.

use std::io::BufRead;
use std::path::Path;

use crate::error::{DataError, Result};

/// The scalar types matmap writes, with their PLY names and sizes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Scalar {
    Float,
    Uchar,
    Ushort,
    Int,
}

impl Scalar {
    pub fn name(self) -> &'static str {
        match self {
            Scalar::Float => "float",
            Scalar::Uchar => "uchar",
            Scalar::Ushort => "ushort",
            Scalar::Int => "int",
        }
    }

    pub fn size(self) -> usize {
        match self {
            Scalar::Float | Scalar::Int => 4,
            Scalar::Uchar => 1,
            Scalar::Ushort => 2,
        }
    }
}

/// The properties of a vertex record, in file order.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct VertexLayout(pub &'static [(Scalar, &'static str)]);

impl VertexLayout {
    /// Bytes of one vertex record.
    pub fn record_size(&self) -> usize {
        self.0.iter().map(|(s, _)| s.size()).sum()
    }

    /// The `property …` header lines.
    pub fn property_lines(&self) -> Vec<String> {
        self.0.iter().map(|(s, n)| format!("property {} {n}", s.name())).collect()
    }
}

/// The header of a binary little-endian vertex cloud with `comments` (one line each; a comment
/// must not contain a line break).
pub fn encode_header(comments: &[String], vertices: usize, layout: &VertexLayout) -> String {
    let mut h = String::from("ply\nformat binary_little_endian 1.0\n");
    for c in comments {
        h += &format!("comment {c}\n");
    }
    h += &format!("element vertex {vertices}\n");
    for p in layout.property_lines() {
        h += &p;
        h.push('\n');
    }
    h += "end_header\n";
    h
}

/// Header and records in one buffer: `record(i, out)` appends vertex `i`'s bytes.
pub fn encode(
    comments: &[String],
    vertices: usize,
    layout: &VertexLayout,
    mut record: impl FnMut(usize, &mut Vec<u8>),
) -> Vec<u8> {
    let header = encode_header(comments, vertices, layout);
    let mut out = Vec::with_capacity(header.len() + vertices * layout.record_size());
    out.extend_from_slice(header.as_bytes());
    for i in 0..vertices {
        record(i, &mut out);
    }
    debug_assert_eq!(out.len(), header.len() + vertices * layout.record_size());
    out
}

/// What a header says: its comments (without `comment `), the vertex count and the property
/// lines, as written.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Header {
    pub comments: Vec<String>,
    pub vertices: usize,
    pub properties: Vec<String>,
}

/// Reads a header up to and including `end_header`, leaving `r` at the first record. Only the
/// binary little-endian format is accepted; errors name `path`.
pub fn read_header(r: &mut impl BufRead, path: &Path) -> Result<Header> {
    let bad = |m: String| DataError::parse(path, m);
    let mut line = String::new();
    let (mut vertices, mut comments, mut properties, mut first) = (None, Vec::new(), Vec::new(), true);
    loop {
        line.clear();
        if r.read_line(&mut line).map_err(|e| DataError::io(path, e))? == 0 {
            return Err(bad("PLY header has no end_header".into()));
        }
        let l = line.trim_end();
        if first {
            if l != "ply" {
                return Err(bad("not a PLY file".into()));
            }
            first = false;
        } else if l == "end_header" {
            break;
        } else if let Some(rest) = l.strip_prefix("format ") {
            if rest != "binary_little_endian 1.0" {
                return Err(bad(format!("unsupported PLY format `{rest}`")));
            }
        } else if let Some(rest) = l.strip_prefix("comment ") {
            comments.push(rest.to_string());
        } else if let Some(rest) = l.strip_prefix("element vertex ") {
            vertices = Some(rest.parse::<usize>().map_err(|_| bad(format!("bad vertex count `{rest}`")))?);
        } else if l.starts_with("property") {
            properties.push(l.to_string());
        }
    }
    let vertices = vertices.ok_or_else(|| bad("no vertex element".into()))?;
    Ok(Header { comments, vertices, properties })
}

#[cfg(test)]
mod tests {
    use super::*;

    const LAYOUT: VertexLayout =
        VertexLayout(&[(Scalar::Float, "x"), (Scalar::Uchar, "red"), (Scalar::Int, "id")]);

    #[test]
    fn header_round_trip() {
        let bytes = encode(&["hello world".into()], 2, &LAYOUT, |i, out| {
            out.extend_from_slice(&(i as f32).to_le_bytes());
            out.push(7);
            out.extend_from_slice(&(-(i as i32)).to_le_bytes());
        });
        let mut r = std::io::BufReader::new(&bytes[..]);
        let h = read_header(&mut r, Path::new("t.ply")).unwrap();
        assert_eq!(h.comments, vec!["hello world".to_string()]);
        assert_eq!(h.vertices, 2);
        assert_eq!(h.properties, LAYOUT.property_lines());
        let mut rest = Vec::new();
        std::io::Read::read_to_end(&mut r, &mut rest).unwrap();
        assert_eq!(rest.len(), 2 * LAYOUT.record_size());
        assert_eq!(&rest[9..13], &1f32.to_le_bytes());
    }

    #[test]
    fn bad_headers_are_named() {
        for (text, want) in [
            ("plx\n", "not a PLY"),
            ("ply\nformat ascii 1.0\nend_header\n", "unsupported PLY format"),
            ("ply\nformat binary_little_endian 1.0\n", "no end_header"),
            ("ply\nformat binary_little_endian 1.0\nend_header\n", "no vertex element"),
            ("ply\nelement vertex x\nend_header\n", "bad vertex count"),
        ] {
            let e = read_header(&mut text.as_bytes(), Path::new("m.ply")).unwrap_err().to_string();
            assert!(e.contains("m.ply") && e.contains(want), "{text:?}: {e}");
        }
    }
}
