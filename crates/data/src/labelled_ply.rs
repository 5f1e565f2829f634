//! The labelled point cloud PLY (docs/formats.md, "map.ply"): binary little-endian, per vertex a
//! position, a colour, a material index, an instance id and a class index; header comments name
//! the materials and the classes. `matmap map` writes its maps in it, `matmap synth` its
//! exact-geometry ground truth, and `matmap eval map` reads both.

use std::io::{BufReader, Read};
use std::path::Path;

use crate::error::{DataError, Result};
use crate::ply::{self, Scalar, VertexLayout};
use crate::taxonomy::Material;

/// The vertex record.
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
    (Scalar::Float, "confidence"),
    (Scalar::Uchar, "top1_material"),
    (Scalar::Float, "top1_probability"),
    (Scalar::Uchar, "top2_material"),
    (Scalar::Float, "top2_probability"),
    (Scalar::Uchar, "top3_material"),
    (Scalar::Float, "top3_probability"),
]);

/// The record of files written before the top-3 materials existed: read with each point's own
/// material at its confidence as the first (see [`own_top`]).
pub const LAYOUT_WITHOUT_TOP: VertexLayout = VertexLayout(LAYOUT.0.split_at(10).0);

/// The record of files written before `confidence` existed: read with confidence 1.
pub const LAYOUT_WITHOUT_CONFIDENCE: VertexLayout = VertexLayout(LAYOUT.0.split_at(9).0);

/// How many of a point's most probable materials a record holds.
pub const TOP: usize = 3;

/// A point's most probable materials, most probable first: (material index, probability that
/// the point is an object of that material); 255 with 0 where there are fewer.
pub type TopMaterials = [(u8, f32); TOP];

/// No material at all.
pub const NO_TOP: TopMaterials = [(255, 0.0); TOP];

/// The top materials of a point that knows only its own label: that material at `confidence`
/// (ground truth, and files written before the top-3 existed); none for an unlabelled point.
pub fn own_top(material: u8, confidence: f32) -> TopMaterials {
    let mut top = NO_TOP;
    if material != Material::Unlabeled.index() {
        top[0] = (material, confidence);
    }
    top
}

const CLASSES_COMMENT: &str = "classes: ";

/// Borrowed columns of a labelled cloud, for writing.
#[derive(Debug, Clone, Copy)]
pub struct LabelledView<'a> {
    pub points: &'a [[f32; 3]],
    pub colours: &'a [[u8; 3]],
    /// Material index per point (255 = unlabelled).
    pub material: &'a [u8],
    /// Object id per point (0 = none).
    pub instance: &'a [i32],
    /// Index into `classes` per point (0 = none).
    pub class: &'a [u16],
    pub classes: &'a [String],
    /// Probability of the point's label (its object, or background when it has none), in [0, 1].
    pub confidence: &'a [f32],
    /// Per point its most probable materials; empty: each point's [`own_top`].
    pub top: &'a [TopMaterials],
}

/// Owned columns of a labelled cloud, as read back.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct LabelledVertices {
    pub points: Vec<[f32; 3]>,
    pub colours: Vec<[u8; 3]>,
    pub material: Vec<u8>,
    pub instance: Vec<i32>,
    pub class: Vec<u16>,
    pub classes: Vec<String>,
    pub confidence: Vec<f32>,
    pub top: Vec<TopMaterials>,
}

/// A class name as it stands in the `comment classes:` list: `%`, `,` and every control
/// character (a line break would end the header line) as `%XX`, so that any name a detector
/// gives round-trips and the header stays one line per comment.
pub fn encode_class(name: &str) -> String {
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
pub fn decode_class(text: &str) -> String {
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
pub fn encode(v: &LabelledView) -> Vec<u8> {
    let comments = [
        format!("materials: {} (255 = unlabeled)", Material::header_list()),
        format!(
            "{CLASSES_COMMENT}{}",
            v.classes.iter().map(|c| encode_class(c)).collect::<Vec<_>>().join(",")
        ),
    ];
    ply::encode(&comments, v.points.len(), &LAYOUT, |i, out| {
        for c in v.points[i] {
            out.extend_from_slice(&c.to_le_bytes());
        }
        let m = v.material[i];
        let rgb = match Material::from_index(m) {
            Some(Material::Unlabeled) | None => v.colours[i],
            Some(mat) => mat.colour(),
        };
        out.extend_from_slice(&rgb);
        out.push(m);
        out.extend_from_slice(&v.instance[i].to_le_bytes());
        out.extend_from_slice(&v.class[i].to_le_bytes());
        out.extend_from_slice(&v.confidence[i].to_le_bytes());
        let top = v.top.get(i).copied().unwrap_or_else(|| own_top(m, v.confidence[i]));
        for (material, p) in top {
            out.push(material);
            out.extend_from_slice(&p.to_le_bytes());
        }
    })
}

/// Writes the cloud atomically.
pub fn write(path: &Path, v: &LabelledView) -> Result<()> {
    crate::fsutil::write_atomic(path, &encode(v))
}

/// Reads a labelled cloud (colours come back as written, i.e. the colour map).
pub fn read(path: &Path) -> Result<LabelledVertices> {
    let f = std::fs::File::open(path).map_err(|e| DataError::io(path, e))?;
    let mut r = BufReader::new(f);
    let bad = |m: String| DataError::parse(path, m);
    let header = ply::read_header(&mut r, path)?;
    let layout = if header.properties == LAYOUT.property_lines() {
        LAYOUT
    } else if header.properties == LAYOUT_WITHOUT_TOP.property_lines() {
        LAYOUT_WITHOUT_TOP
    } else if header.properties == LAYOUT_WITHOUT_CONFIDENCE.property_lines() {
        LAYOUT_WITHOUT_CONFIDENCE
    } else {
        return Err(bad(format!(
            "unexpected vertex properties {:?} (not a labelled cloud in map.ply's layout)",
            header.properties
        )));
    };
    let classes = header
        .comments
        .iter()
        .rev()
        .find_map(|c| c.strip_prefix(CLASSES_COMMENT))
        .map(|rest| rest.split(',').map(decode_class).collect())
        .unwrap_or_default();
    let with_confidence = layout != LAYOUT_WITHOUT_CONFIDENCE;
    let with_top = layout == LAYOUT;
    let record = layout.record_size();
    let n = header.vertices;
    let mut body = Vec::new();
    r.read_to_end(&mut body).map_err(|e| DataError::io(path, e))?;
    if body.len() != n * record {
        return Err(bad(format!(
            "expected {} bytes of vertex data, found {} (truncated?)",
            n * record,
            body.len()
        )));
    }
    let mut cloud = LabelledVertices { classes, ..Default::default() };
    for rec in body.chunks_exact(record) {
        let f = |o: usize| f32::from_le_bytes(rec[o..o + 4].try_into().expect("4 bytes"));
        cloud.points.push([f(0), f(4), f(8)]);
        cloud.colours.push([rec[12], rec[13], rec[14]]);
        cloud.material.push(rec[15]);
        cloud.instance.push(i32::from_le_bytes(rec[16..20].try_into().expect("4 bytes")));
        cloud.class.push(u16::from_le_bytes(rec[20..22].try_into().expect("2 bytes")));
        let c =
            if with_confidence { f32::from_le_bytes(rec[22..26].try_into().expect("4 bytes")) } else { 1.0 };
        if !(0.0..=1.0).contains(&c) {
            return Err(bad(format!("vertex {}: confidence {c} is outside [0, 1]", cloud.points.len() - 1)));
        }
        cloud.confidence.push(c);
        let vertex = cloud.points.len() - 1;
        let top = if with_top {
            let mut top = NO_TOP;
            for (k, t) in top.iter_mut().enumerate() {
                let at = 26 + 5 * k;
                let (m, p) = (rec[at], f32::from_le_bytes(rec[at + 1..at + 5].try_into().expect("4 bytes")));
                if m != Material::Unlabeled.index() && Material::from_index(m).is_none() {
                    return Err(bad(format!(
                        "vertex {vertex}: top{} material {m} is no material index",
                        k + 1
                    )));
                }
                if !(0.0..=1.0).contains(&p) {
                    return Err(bad(format!(
                        "vertex {vertex}: top{} probability {p} is outside [0, 1]",
                        k + 1
                    )));
                }
                *t = (m, p);
            }
            top
        } else {
            own_top(rec[15], c)
        };
        cloud.top.push(top);
    }
    Ok(cloud)
}
