//! Saving a SLAM map and localising in it later: a map built on a rendered room is saved, loaded,
//! and the same room walked backwards in localisation mode tracks every frame in the saved map's
//! frame without adding keyframes; damaged, foreign and mismatched map files are refused by name.

mod support;

use std::sync::Arc;

use matmap_slam::bow::{Vocabulary, VocabularyParams, shipped};
use matmap_slam::{Slam, SlamConfig, SlamError, TrackingState};
use support::room::{Room, SyntheticSequence, small_camera};
use support::small_config;

fn mapped(
    dir: &std::path::Path,
) -> (SyntheticSequence, Vec<nalgebra::Isometry3<f64>>, std::path::PathBuf, usize) {
    let indices: Vec<usize> = (0..45).collect();
    let mut seq = SyntheticSequence::render(&Room::standard(), small_camera(), &indices);
    let mut slam = Slam::new(&small_config(), seq.camera);
    let summary = slam.run(&mut seq, |_, _, _| {}).unwrap();
    assert_eq!(summary.lost_frames, 0, "{summary:?}");
    let poses: Vec<_> = (0..45).map(|i| slam.frame_pose(i).expect("tracked")).collect();
    let path = dir.join("room.slammap");
    slam.save_map(&path).unwrap();
    (seq, poses, path, summary.keyframes)
}

#[test]
fn localisation_tracks_the_room_backwards_in_the_saved_map() {
    let dir = tempfile::tempdir().unwrap();
    let (seq, mapped_poses, path, keyframes) = mapped(dir.path());
    for threaded in [false, true] {
        let mut cfg = small_config();
        cfg.local_mapping.threaded = threaded;
        let mut slam = Slam::from_saved_map(&cfg, seq.camera, shipped(), &path).unwrap();
        slam.set_localize(true);
        // Backwards from the last frame: the first view is not where mapping started.
        for k in (0..45).rev() {
            let out = slam.process(&seq.frames[k]).unwrap();
            assert_eq!(out.state, TrackingState::Ok, "threaded {threaded}: frame {k} not tracked");
            assert!(out.new_keyframe.is_none());
            // The pose is in the saved map's frame: it agrees with the mapping run's pose to the
            // few pixels both carry at 160×120 (one pixel is about 2 cm on the walls), while a
            // pose in any other frame would be off by the whole path.
            let here = out.camera_from_world.unwrap().inverse();
            let d = (here.translation.vector - mapped_poses[k].translation.vector).norm();
            assert!(d < 0.06, "threaded {threaded}: frame {k} is {d} m from where mapping put it");
        }
        slam.flush().unwrap();
        let s = slam.summary();
        assert_eq!((s.tracked_frames, s.keyframes_created, s.relocalisations), (45, 0, 1), "{s:?}");
        assert_eq!((s.keyframes, s.loaded_keyframes, s.localize), (keyframes, Some(keyframes), true));
    }
    // Without --localize the loaded map grows: tracking continues and adds keyframes.
    let mut slam = Slam::from_saved_map(&small_config(), seq.camera, shipped(), &path).unwrap();
    for k in (0..45).rev() {
        slam.process(&seq.frames[k]).unwrap();
    }
    assert!(slam.summary().keyframes >= keyframes);
}

#[test]
fn damaged_foreign_and_mismatched_maps_are_refused_by_name() {
    let dir = tempfile::tempdir().unwrap();
    let (seq, _, path, _) = mapped(dir.path());
    let cfg = small_config();
    let load = |p: &std::path::Path, cam, voc: Arc<Vocabulary>, cfg: &SlamConfig| {
        Slam::from_saved_map(cfg, cam, voc, p).err().expect("refused").to_string()
    };
    let bytes = std::fs::read(&path).unwrap();
    let mut flipped = bytes.clone();
    let n = flipped.len();
    flipped[n / 2] ^= 0x40;
    let cases: Vec<(&str, Vec<u8>, &str)> = vec![
        ("flipped.slammap", flipped, "checksum"),
        ("cut.slammap", bytes[..n - 100].to_vec(), "checksum"),
        ("magic.slammap", b"not a map at all, not at all".to_vec(), "MMSLAMAP"),
        ("version.slammap", [&bytes[..8], &99u32.to_le_bytes()[..], &bytes[12..]].concat(), "version 99"),
    ];
    for (name, b, want) in cases {
        let p = dir.path().join(name);
        std::fs::write(&p, b).unwrap();
        let e = load(&p, seq.camera, shipped(), &cfg);
        assert!(e.contains(name) && e.contains(want), "{e}");
    }
    let e = load(&dir.path().join("missing.slammap"), seq.camera, shipped(), &cfg);
    assert!(e.contains("missing.slammap"), "{e}");
    // Another vocabulary, camera or ORB pyramid than the map was built with.
    let descs: Vec<Vec<[u64; 4]>> =
        (0..4u64).map(|i| (0..64u64).map(|j| [i * 977 + j, j, i, !j]).collect()).collect();
    let other =
        Arc::new(Vocabulary::train(&descs, &VocabularyParams { k: 4, levels: 2, ..Default::default() }));
    let e = load(&path, seq.camera, other, &cfg);
    assert!(
        e.contains("room.slammap") && e.contains("another BoW vocabulary") && e.contains("--vocabulary"),
        "{e}"
    );
    let mut cam = seq.camera;
    cam.fx += 5.0;
    let e = load(&path, cam, shipped(), &cfg);
    assert!(e.contains("camera fx 130"), "{e}");
    let mut levels = small_config();
    levels.orb.n_levels = 6;
    let e = load(&path, seq.camera, shipped(), &levels);
    assert!(e.contains("ORB pyramid of 5 levels"), "{e}");
    assert!(matches!(
        Slam::from_saved_map(&cfg, seq.camera, shipped(), &dir.path().join("magic.slammap")),
        Err(SlamError::MapFile(..))
    ));
}
