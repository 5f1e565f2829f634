//! A short, deterministic mutation fuzz of the text and binary readers, run with the unit tests:
//! valid files are truncated, bit-flipped, byte-replaced and spliced with a seeded generator, and
//! every reader must answer each with `Ok` or a clear `Err` naming the file, never a panic. The
//! long, coverage-guided runs are the cargo-fuzz targets of `fuzz/` (`scripts/fuzz.sh`).

use std::path::Path;

use crate::mutate::mutations;

/// Runs `read` on every mutation written to `dir/name`; an error must name the file.
fn fuzz_file<T>(dir: &Path, name: &str, valid: &[u8], read: impl Fn(&Path) -> crate::Result<T>) {
    let path = dir.join(name);
    std::fs::write(&path, valid).unwrap();
    assert!(read(&path).is_ok(), "{name}: the unmutated file must read");
    for (k, bytes) in mutations(valid, 300, 0x5EED ^ name.len() as u64).into_iter().enumerate() {
        std::fs::write(&path, &bytes).unwrap();
        if let Err(e) = read(&path) {
            let text = e.to_string();
            assert!(text.contains(name), "{name} case {k}: the error does not name the file: {text}");
        }
    }
}

#[test]
fn readers_answer_mutated_files_without_panicking() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let dets = concat!(
        "{\"timestamp\": 1.5, \"detections\": [{\"bbox\": [1, 2, 30, 40], \"class\": \"box\", \"score\": 0.9, ",
        "\"material\": \"cardboard\"}]}\n",
        "{\"timestamp\": 2.0, \"detections\": []}\n"
    );
    fuzz_file(d, "detections.jsonl", dets.as_bytes(), crate::detections::read_detections);
    let traj =
        "# timestamp tx ty tz qx qy qz qw\n1.0 0 0 0 0 0 0 1\n2.0 0.1 0.2 0.3 0 0 0.7071068 0.7071068\n";
    fuzz_file(d, "groundtruth.txt", traj.as_bytes(), crate::trajectory::read_trajectory);
    let list = "# color images\n1.0 rgb/1.png\n2.0 rgb/2.png\n";
    fuzz_file(d, "rgb.txt", list.as_bytes(), crate::tum_text::read_list);

    let classes = vec!["none".to_string(), "mug, blue".to_string()];
    let view = crate::labelled_ply::LabelledView {
        points: &[[0.0, 1.0, 2.0], [3.0, 4.0, 5.0]],
        colours: &[[1, 2, 3], [4, 5, 6]],
        material: &[1, 255],
        instance: &[1, 0],
        class: &[1, 0],
        classes: &classes,
        confidence: &[0.9, 0.5],
        top: &[[(1, 0.7), (4, 0.2), (255, 0.0)], crate::labelled_ply::NO_TOP],
    };
    fuzz_file(d, "map.ply", &crate::labelled_ply::encode(&view), crate::labelled_ply::read);

    // The manifest of an output set.
    let set = d.join("set");
    std::fs::create_dir_all(&set).unwrap();
    std::fs::write(set.join("a.txt"), "payload").unwrap();
    crate::manifest::commit(&set, "test/1", &["a.txt"]).unwrap();
    let manifest = std::fs::read(set.join(crate::manifest::MANIFEST)).unwrap();
    for bytes in mutations(&manifest, 300, 7) {
        std::fs::write(set.join(crate::manifest::MANIFEST), &bytes).unwrap();
        let _ = crate::manifest::verify(&set, "test/1");
    }
}
