//! `map.ply` (docs/formats.md): binary little-endian PLY 1.0 with per-point position, material colour,
//! material index, instance id and class index; header comments name the indices so that
//! CloudCompare/Open3D users (and `matmap eval map`) can read them back.

use std::io::{BufReader, Read};
use std::path::Path;

use matmap_data::Material;
use matmap_data::ply::{self, Scalar, VertexLayout};

use super::cloud::KeyframeCloud;
use super::map::LabelledCloud;
use crate::error::{MappingError, Result};

/// The vertex record of `map.ply`.
pub const LAYOUT: VertexLayout = VertexLayout(&[
    (Scalar::Float, "x"),
    (Scalar::Float, "y"),
    (Scalar::Float, "z"),
    (Scalar::Uchar, "red"),
    (Scalar::Uchar, "green"),
    (Scalar::Uchar, "blue"),
    (Scalar::Uchar, "material"),
    (Scalar::Int, "instance"),
    (Scalar::Ushort, "class"),
]);

const CLASSES_COMMENT: &str = "classes: ";

/// A class name as it stands in the `comment classes:` list: `%`, `,` and every control
/// character (a line break would end the header line) as `%XX`, so that any name a detector
/// gives round-trips and the header stays one line per comment.
fn encode_class(name: &str) -> String {
    let mut out = String::with_capacity(name.len());
    for c in name.chars() {
        if c == '%' || c == ',' || c.is_control() {
            let mut buf = [0u8; 4];
            for b in c.encode_utf8(&mut buf).bytes() {
                out.push_str(&format!("%{b:02X}"));
            }
        } else {
            out.push(c);
        }
    }
    out
}

/// The inverse of [`encode_class`]; a `%` not followed by two hex digits is kept as it is.
fn decode_class(text: &str) -> String {
    let bytes = text.as_bytes();
    let mut out = Vec::with_capacity(bytes.len());
    let mut i = 0;
    while i < bytes.len() {
        let hex = bytes.get(i + 1..i + 3).and_then(|h| std::str::from_utf8(h).ok());
        match (bytes[i], hex.and_then(|h| u8::from_str_radix(h, 16).ok())) {
            (b'%', Some(b)) => {
                out.push(b);
                i += 3;
            }
            (b, _) => {
                out.push(b);
                i += 1;
            }
        }
    }
    String::from_utf8_lossy(&out).into_owned()
}

/// Serialises the cloud; red/green/blue are the material colour map (unlabelled points keep
/// their camera colour, so the room stays recognisable around the labelled objects).
pub fn encode_ply(cloud: &LabelledCloud) -> Vec<u8> {
    let comments = [
        format!("materials: {} (255 = unlabeled)", Material::header_list()),
        format!(
            "{CLASSES_COMMENT}{}",
            cloud.classes.iter().map(|c| encode_class(c)).collect::<Vec<_>>().join(",")
        ),
    ];
    ply::encode(&comments, cloud.points.len(), &LAYOUT, |i, out| {
        for c in cloud.points[i] {
            out.extend_from_slice(&c.to_le_bytes());
        }
        let m = cloud.material[i];
        let rgb = match Material::from_index(m) {
            Some(Material::Unlabeled) | None => cloud.colours[i],
            Some(mat) => mat.colour(),
        };
        out.extend_from_slice(&rgb);
        out.push(m);
        out.extend_from_slice(&cloud.instance[i].to_le_bytes());
        out.extend_from_slice(&cloud.class[i].to_le_bytes());
    })
}

/// The vertex record of an unlabelled cloud (`matmap slam --cloud`): position and camera colour,
/// the first six properties of [`LAYOUT`].
pub const COLOURED_LAYOUT: VertexLayout = VertexLayout(LAYOUT.0.split_at(6).0);

/// Writes the dense cloud without labels, atomically: one vertex per cell (mean position and
/// colour of the points in it).
pub fn write_cloud_ply(path: &Path, cloud: &KeyframeCloud) -> Result<()> {
    let (points, colours) = cloud.grid.points();
    let comments = ["matmap dense keyframe cloud".to_string()];
    let bytes = ply::encode(&comments, points.len(), &COLOURED_LAYOUT, |i, out| {
        for v in points[i] {
            out.extend_from_slice(&v.to_le_bytes());
        }
        out.extend_from_slice(&colours[i]);
    });
    Ok(matmap_data::fsutil::write_atomic(path, &bytes)?)
}

pub fn write_ply(path: &Path, cloud: &LabelledCloud) -> Result<()> {
    Ok(matmap_data::fsutil::write_atomic(path, &encode_ply(cloud))?)
}

/// Reads a `map.ply` written by matmap (colours come back as written, i.e. the colour map).
pub fn read_ply(path: &Path) -> Result<LabelledCloud> {
    let f = std::fs::File::open(path).map_err(|e| MappingError::io(path, e))?;
    let mut r = BufReader::new(f);
    let bad = |m: String| MappingError::invalid(path, m);
    let header = ply::read_header(&mut r, path)?;
    if header.properties != LAYOUT.property_lines() {
        return Err(bad(format!("unexpected vertex properties {:?} (not a matmap map)", header.properties)));
    }
    let classes = header
        .comments
        .iter()
        .rev()
        .find_map(|c| c.strip_prefix(CLASSES_COMMENT))
        .map(|rest| rest.split(',').map(decode_class).collect())
        .unwrap_or_default();
    let (n, record) = (header.vertices, LAYOUT.record_size());
    let mut body = Vec::new();
    r.read_to_end(&mut body).map_err(|e| MappingError::io(path, e))?;
    if body.len() != n * record {
        return Err(bad(format!(
            "expected {} bytes of vertex data, found {} (truncated?)",
            n * record,
            body.len()
        )));
    }
    let mut cloud = LabelledCloud { classes, ..Default::default() };
    for rec in body.chunks_exact(record) {
        let f = |o: usize| f32::from_le_bytes(rec[o..o + 4].try_into().expect("4 bytes"));
        cloud.points.push([f(0), f(4), f(8)]);
        cloud.colours.push([rec[12], rec[13], rec[14]]);
        cloud.material.push(rec[15]);
        cloud.instance.push(i32::from_le_bytes(rec[16..20].try_into().expect("4 bytes")));
        cloud.class.push(u16::from_le_bytes(rec[20..22].try_into().expect("2 bytes")));
    }
    Ok(cloud)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trip_and_truncation() {
        let cloud = LabelledCloud {
            points: vec![[1.0, 2.0, 3.0], [-1.5, 0.25, 9.0]],
            colours: vec![[1, 2, 3], [4, 5, 6]],
            material: vec![Material::Wood.index(), 255],
            instance: vec![3, 0],
            class: vec![1, 0],
            classes: vec!["none".into(), "chair".into()],
            objects: vec![],
        };
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("map.ply");
        write_ply(&p, &cloud).unwrap();
        let back = read_ply(&p).unwrap();
        assert_eq!(back.points, cloud.points);
        assert_eq!(back.material, cloud.material);
        assert_eq!(back.instance, cloud.instance);
        assert_eq!(back.classes, cloud.classes);
        assert_eq!(back.colours[0], Material::Wood.colour());
        assert_eq!(back.colours[1], [4, 5, 6]);
        let bytes = std::fs::read(&p).unwrap();
        std::fs::write(&p, &bytes[..bytes.len() - 5]).unwrap();
        let e = read_ply(&p).unwrap_err().to_string();
        assert!(e.contains("map.ply") && e.contains("truncated"), "{e}");
    }

    #[test]
    fn any_class_name_round_trips_and_keeps_the_header_one_line_per_comment() {
        let names = ["none", "desk, wooden", "line\nbreak", "50% cotton", "tab\there", "mug ☕", "%2C"];
        let cloud = LabelledCloud {
            points: vec![[0.0, 0.0, 0.0]],
            colours: vec![[1, 2, 3]],
            material: vec![255],
            instance: vec![0],
            class: vec![1],
            classes: names.iter().map(|s| s.to_string()).collect(),
            objects: vec![],
        };
        let bytes = encode_ply(&cloud);
        let end = bytes.windows(11).position(|w| w == b"end_header\n").unwrap();
        let header = std::str::from_utf8(&bytes[..end]).unwrap();
        assert_eq!(header.lines().filter(|l| l.starts_with("comment classes: ")).count(), 1, "{header}");
        assert!(
            header.lines().all(|l| ["ply", "format", "comment", "element", "property"]
                .iter()
                .any(|k| l.starts_with(k))),
            "{header}"
        );
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("map.ply");
        write_ply(&p, &cloud).unwrap();
        assert_eq!(read_ply(&p).unwrap().classes, cloud.classes);
    }
}
