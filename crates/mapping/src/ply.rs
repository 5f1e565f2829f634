//! `map.ply` (docs/formats.md): binary little-endian PLY 1.0 with per-point position, material colour,
//! material index, instance id and class index; header comments name the indices so that
//! CloudCompare/Open3D users (and `matmap eval map`) can read them back.

use std::path::Path;

use matmap_data::labelled_ply::{self, LabelledView};
use matmap_data::ply::{self, VertexLayout};

use super::cloud::KeyframeCloud;
use super::map::LabelledCloud;
use crate::error::Result;

pub use matmap_data::labelled_ply::LAYOUT;

fn view(cloud: &LabelledCloud) -> LabelledView<'_> {
    LabelledView {
        points: &cloud.points,
        colours: &cloud.colours,
        material: &cloud.material,
        instance: &cloud.instance,
        class: &cloud.class,
        classes: &cloud.classes,
        confidence: &cloud.confidence,
        top: &cloud.top,
    }
}

/// Serialises the cloud (see [`matmap_data::labelled_ply::encode`]).
pub fn encode_ply(cloud: &LabelledCloud) -> Vec<u8> {
    labelled_ply::encode(&view(cloud))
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
    Ok(labelled_ply::write(path, &view(cloud))?)
}

/// Reads a `map.ply` written by matmap (colours come back as written, i.e. the colour map).
pub fn read_ply(path: &Path) -> Result<LabelledCloud> {
    let v = labelled_ply::read(path)?;
    Ok(LabelledCloud {
        points: v.points,
        colours: v.colours,
        material: v.material,
        instance: v.instance,
        class: v.class,
        classes: v.classes,
        confidence: v.confidence,
        top: v.top,
        objects: Vec::new(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use matmap_data::Material;
    use matmap_data::labelled_ply::NO_TOP;

    #[test]
    fn round_trip_and_truncation() {
        let cloud = LabelledCloud {
            points: vec![[1.0, 2.0, 3.0], [-1.5, 0.25, 9.0]],
            colours: vec![[1, 2, 3], [4, 5, 6]],
            material: vec![Material::Wood.index(), 255],
            instance: vec![3, 0],
            class: vec![1, 0],
            classes: vec!["none".into(), "chair".into()],
            confidence: vec![0.75, 1.0],
            top: vec![[(Material::Wood.index(), 0.6), (Material::Paper.index(), 0.1), (255, 0.0)], NO_TOP],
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
        assert_eq!(back.confidence, cloud.confidence);
        assert_eq!(back.top, cloud.top);
        assert_eq!(back.colours[0], Material::Wood.colour());
        assert_eq!(back.colours[1], [4, 5, 6]);
        let bytes = std::fs::read(&p).unwrap();
        std::fs::write(&p, &bytes[..bytes.len() - 5]).unwrap();
        let e = read_ply(&p).unwrap_err().to_string();
        assert!(e.contains("map.ply") && e.contains("truncated"), "{e}");
    }

    #[test]
    fn older_layouts_read_with_their_own_material_on_top_and_bad_probabilities_are_refused() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("map.ply");
        // A file from before the top-3: the point's own material at its confidence.
        let layout = matmap_data::labelled_ply::LAYOUT_WITHOUT_TOP;
        let bytes = matmap_data::ply::encode(&[], 2, &layout, |i, out| {
            [0f32, 1.0, 2.0].iter().for_each(|c| out.extend_from_slice(&c.to_le_bytes()));
            out.extend_from_slice(&[9, 9, 9]);
            out.push([Material::Glass.index(), 255][i]);
            out.extend_from_slice(&1i32.to_le_bytes());
            out.extend_from_slice(&0u16.to_le_bytes());
            out.extend_from_slice(&0.5f32.to_le_bytes());
        });
        std::fs::write(&p, &bytes).unwrap();
        let back = read_ply(&p).unwrap();
        assert_eq!(back.top, vec![matmap_data::labelled_ply::own_top(Material::Glass.index(), 0.5), NO_TOP]);
        assert_eq!(back.top[0][0], (Material::Glass.index(), 0.5));
        // A top probability above 1 is refused, naming the vertex.
        let mut cloud = read_ply(&p).unwrap();
        cloud.top[1][0] = (Material::Metal.index(), 1.5);
        write_ply(&p, &cloud).unwrap();
        let e = read_ply(&p).unwrap_err().to_string();
        assert!(e.contains("map.ply") && e.contains("vertex 1") && e.contains("top1 probability"), "{e}");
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
            confidence: vec![1.0],
            top: vec![],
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
