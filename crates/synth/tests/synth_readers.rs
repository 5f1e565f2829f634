//! The synthetic world read back by the real readers (every output is read back by the
//! crates/data readers with the expected counts): TUM sequence, Washington crops (with the
//! world's own materials.toml), MINC patches, and `inspect` detecting each layout.

use std::path::{Path, PathBuf};

use matmap_data::inspect::{DatasetFormat, inspect};
use matmap_data::taxonomy::MaterialMap;
use matmap_data::tum::{TumOptions, TumSequence};
use matmap_data::washington::{self, WashingtonOptions};
use matmap_data::{RgbdSource, minc};
use matmap_synth::{SynthConfig, SynthOptions, synthesize};

fn workspace() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

#[test]
fn real_readers_load_every_synthetic_output() {
    let mut cfg = SynthConfig::load(&workspace().join("configs/synth/small.toml")).unwrap();
    cfg.sequence.duration_s = 0.1;
    cfg.washington.rooms = 1;
    cfg.washington.elevations_deg = vec![30.0, 60.0];
    let dir = tempfile::tempdir().unwrap();
    let opts = SynthOptions {
        out: dir.path().to_path_buf(),
        seed: 3,
        trajectory: None,
        sequence: true,
        crops: true,
        yolo: false,
        bag: None,
    };
    let summary = synthesize(&cfg, &opts, &matmap_data::progress::NoProgress).unwrap();

    let seq_dir = dir.path().join("sequence");
    let mut seq = TumSequence::open(&seq_dir, &TumOptions::default()).unwrap();
    let frames = summary.sequence.as_ref().unwrap().frames;
    assert_eq!(seq.len(), frames);
    assert_eq!(seq.groundtruth().unwrap().len(), frames);
    assert_eq!(seq.camera(), cfg.camera);
    let mut read = 0;
    while let Some(f) = seq.next_frame() {
        let f = f.unwrap();
        assert_eq!((f.width(), f.height()), (cfg.camera.width, cfg.camera.height));
        assert!(f.depth.iter().any(|d| *d > 0.0));
        read += 1;
    }
    assert_eq!(read, frames);
    assert_eq!(inspect(&seq_dir, None).unwrap().format, Some(DatasetFormat::Tum));

    let crops = summary.crops.as_ref().unwrap();
    let wash_dir = dir.path().join("washington");
    let map = MaterialMap::load(&wash_dir.join("materials.toml")).unwrap();
    let w = washington::load(&wash_dir, &map, &WashingtonOptions::default()).unwrap();
    assert_eq!(w.dataset.samples.len(), crops.views, "skipped: {:?}", w.dataset.skipped);
    assert_eq!(w.dataset.skipped_total(), 0, "{:?}", w.dataset.skipped);
    let instances: std::collections::BTreeSet<_> =
        w.dataset.samples.iter().filter_map(|s| s.instance.clone()).collect();
    assert_eq!(instances.len(), crops.instances);
    assert!(!w.trials.is_empty(), "testinstance_ids.txt gives trials");

    let minc_dir = dir.path().join("minc");
    let identity = MaterialMap::from_toml_str(
        &format!(
            "[map]\n{}",
            matmap_data::Material::CLASSES.iter().map(|m| format!("{m} = \"{m}\"\n")).collect::<String>()
        ),
        Path::new("identity.toml"),
    )
    .unwrap();
    let m = minc::load(&minc_dir, &identity).unwrap();
    assert_eq!(m.dataset.samples.len(), crops.minc.values().sum::<usize>());
    assert_eq!(m.splits.len(), 5);
    assert_eq!(inspect(&minc_dir, None).unwrap().format, Some(DatasetFormat::Minc));
}

/// `washington.framing = "room"`: the crops are the YOLO frames' ground-truth boxes, cut out of
/// the same frames, and the real Washington and MINC readers load them unchanged.
#[test]
fn room_framed_crops_are_the_yolo_frames_boxes() {
    let mut cfg = SynthConfig::load(&workspace().join("configs/synth/small.toml")).unwrap();
    cfg.washington.rooms = 1;
    cfg.washington.framing = matmap_synth::config::Framing::Room;
    cfg.washington.min_pixels = 40;
    cfg.washington.margin_px = 0;
    cfg.yolo.views_per_room = 4;
    cfg.yolo.val_fraction = 0.0;
    let dir = tempfile::tempdir().unwrap();
    let opts = SynthOptions {
        out: dir.path().to_path_buf(),
        seed: 5,
        trajectory: None,
        sequence: false,
        crops: true,
        yolo: true,
        bag: None,
    };
    let summary = synthesize(&cfg, &opts, &matmap_data::progress::NoProgress).unwrap();
    let crops = summary.crops.as_ref().unwrap();
    assert!(crops.views >= 4, "four frames aimed at objects show some: {}", crops.views);

    let wash_dir = dir.path().join("washington");
    let map = MaterialMap::load(&wash_dir.join("materials.toml")).unwrap();
    let w = washington::load(&wash_dir, &map, &WashingtonOptions::default()).unwrap();
    assert_eq!(w.dataset.samples.len(), crops.views, "skipped: {:?}", w.dataset.skipped);
    assert_eq!(w.dataset.skipped_total(), 0);
    let (fw, fh) = (cfg.camera.width as f64, cfg.camera.height as f64);
    for s in &w.dataset.samples {
        let (cw, ch) = image::image_dimensions(&s.rgb).unwrap();
        let [lx, ly] = s.loc.expect("loc.txt");
        let want = [lx - 1, ly - 1, lx - 1 + cw, ly - 1 + ch];
        let frame = s.frame.expect("frame number") - 1;
        let labels =
            std::fs::read_to_string(dir.path().join(format!("yolo/labels/train/room00_{frame:04}.txt")))
                .unwrap();
        let found = labels.lines().any(|l| {
            let v: Vec<f64> = l.split_whitespace().skip(1).map(|x| x.parse().unwrap()).collect();
            let b = [
                (v[0] - v[2] / 2.0) * fw,
                (v[1] - v[3] / 2.0) * fh,
                (v[0] + v[2] / 2.0) * fw,
                (v[1] + v[3] / 2.0) * fh,
            ];
            b.iter().zip(want).all(|(a, e)| (a - e as f64).abs() < 0.01)
        });
        assert!(found, "{}: crop {want:?} is no box of frame {frame}", s.rgb.display());
    }
    let minc_dir = dir.path().join("minc");
    assert_eq!(inspect(&minc_dir, None).unwrap().format, Some(DatasetFormat::Minc));
}
