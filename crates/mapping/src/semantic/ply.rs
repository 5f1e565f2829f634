//! `map.ply` (SPEC §5): binary little-endian PLY 1.0 with per-point position, material colour,
//! material index, instance id and class index; header comments name the indices so that
//! CloudCompare/Open3D users (and `matmap eval map`) can read them back.

use std::io::{BufRead, BufReader, Read};
use std::path::Path;

use matmap_data::Material;

use super::map::LabelledCloud;
use crate::error::{MappingError, Result};

const PROPERTIES: [&str; 9] = [
    "property float x",
    "property float y",
    "property float z",
    "property uchar red",
    "property uchar green",
    "property uchar blue",
    "property uchar material",
    "property int instance",
    "property ushort class",
];
const RECORD: usize = 12 + 3 + 1 + 4 + 2;

/// Serialises the cloud; red/green/blue are the material colour map (unlabelled points keep
/// their camera colour, so the room stays recognisable around the labelled objects).
pub fn encode_ply(cloud: &LabelledCloud) -> Vec<u8> {
    let mut out = Vec::with_capacity(512 + cloud.points.len() * RECORD);
    let mut header = String::from("ply\nformat binary_little_endian 1.0\n");
    header += &format!("comment materials: {} (255 = unlabeled)\n", Material::header_list());
    header += &format!("comment classes: {}\n", cloud.classes.join(","));
    header += &format!("element vertex {}\n", cloud.points.len());
    for p in PROPERTIES {
        header += p;
        header.push('\n');
    }
    header += "end_header\n";
    out.extend_from_slice(header.as_bytes());
    for i in 0..cloud.points.len() {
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
    }
    out
}

pub fn write_ply(path: &Path, cloud: &LabelledCloud) -> Result<()> {
    Ok(matmap_data::fsutil::write_atomic(path, &encode_ply(cloud))?)
}

/// Reads a `map.ply` written by matmap (colours come back as written, i.e. the colour map).
pub fn read_ply(path: &Path) -> Result<LabelledCloud> {
    let f = std::fs::File::open(path).map_err(|e| MappingError::io(path, e))?;
    let mut r = BufReader::new(f);
    let bad = |m: String| MappingError::invalid(path, m);
    let mut line = String::new();
    let mut n = None;
    let mut classes = Vec::new();
    let mut props = Vec::new();
    let mut first = true;
    loop {
        line.clear();
        if r.read_line(&mut line).map_err(|e| MappingError::io(path, e))? == 0 {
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
        } else if let Some(rest) = l.strip_prefix("comment classes: ") {
            classes = rest.split(',').map(str::to_string).collect();
        } else if let Some(rest) = l.strip_prefix("element vertex ") {
            n = Some(rest.parse::<usize>().map_err(|_| bad(format!("bad vertex count `{rest}`")))?);
        } else if l.starts_with("property") {
            props.push(l.to_string());
        }
    }
    if props != PROPERTIES {
        return Err(bad(format!("unexpected vertex properties {props:?} (not a matmap map)")));
    }
    let n = n.ok_or_else(|| bad("no vertex element".into()))?;
    let mut body = Vec::new();
    r.read_to_end(&mut body).map_err(|e| MappingError::io(path, e))?;
    if body.len() != n * RECORD {
        return Err(bad(format!(
            "expected {} bytes of vertex data, found {} (truncated?)",
            n * RECORD,
            body.len()
        )));
    }
    let mut cloud = LabelledCloud { classes, ..Default::default() };
    for rec in body.chunks_exact(RECORD) {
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
}
