//! End to end through the semantic mapper: a ray-cast table-top scene seen from two keyframes,
//! ground-truth detections, and the labelled cloud checked against the scene's geometry.

use image::{Rgb, RgbImage};
use matmap_data::detections::Detection;
use matmap_data::{Camera, Material, RgbdFrame};
use matmap_mapping::ply::{read_ply, write_ply};
use matmap_mapping::{MappingConfig, SemanticMap};
use nalgebra::{Isometry3, Matrix3, Point3, Rotation3, Translation3, UnitQuaternion, Vector3};

struct Cuboid {
    min: [f64; 3],
    max: [f64; 3],
    colour: [u8; 3],
}

fn camera() -> Camera {
    Camera { fx: 150.0, fy: 150.0, cx: 80.0, cy: 60.0, width: 160, height: 120, depth_scale: 5000.0 }
}

/// Camera looking straight down from `centre` (world z up).
fn pose_at(centre: [f64; 3]) -> Isometry3<f64> {
    let r = Matrix3::from_columns(&[Vector3::x(), -Vector3::y(), -Vector3::z()]);
    let q = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(r));
    Isometry3::from_parts(Translation3::new(centre[0], centre[1], centre[2]), q)
}

fn ray_box(o: &Vector3<f64>, d: &Vector3<f64>, b: &Cuboid) -> Option<f64> {
    let (mut t0, mut t1) = (0.0f64, f64::INFINITY);
    for k in 0..3 {
        if d[k].abs() < 1e-12 {
            if o[k] < b.min[k] || o[k] > b.max[k] {
                return None;
            }
            continue;
        }
        let (a, c) = ((b.min[k] - o[k]) / d[k], (b.max[k] - o[k]) / d[k]);
        t0 = t0.max(a.min(c));
        t1 = t1.min(a.max(c));
    }
    (t0 <= t1 && t0 > 0.0).then_some(t0)
}

fn render(cam: &Camera, pose: &Isometry3<f64>, scene: &[Cuboid], ts: f64) -> RgbdFrame {
    let mut rgb = RgbImage::new(cam.width, cam.height);
    let mut depth = vec![0f32; (cam.width * cam.height) as usize];
    let o = pose.translation.vector;
    for v in 0..cam.height {
        for u in 0..cam.width {
            let dc = Vector3::new((u as f64 - cam.cx) / cam.fx, (v as f64 - cam.cy) / cam.fy, 1.0);
            let d = pose.rotation * dc;
            // Floor z = 0, grey.
            let mut best = if d.z < 0.0 { Some((-o.z / d.z, [120u8, 120, 120])) } else { None };
            for b in scene {
                if let Some(t) = ray_box(&o, &d, b)
                    && best.is_none_or(|(bt, _)| t < bt)
                {
                    best = Some((t, b.colour));
                }
            }
            if let Some((t, c)) = best {
                // dc has z = 1, so the ray parameter is the depth along the optical axis.
                depth[(v * cam.width + u) as usize] = t as f32;
                rgb.put_pixel(u, v, Rgb(c));
            }
        }
    }
    RgbdFrame { timestamp: ts, depth_timestamp: ts, rgb, depth }
}

fn project_box(cam: &Camera, pose: &Isometry3<f64>, b: &Cuboid) -> [f32; 4] {
    let inv = pose.inverse();
    let (mut x0, mut y0, mut x1, mut y1) = (f64::MAX, f64::MAX, f64::MIN, f64::MIN);
    for i in 0..8 {
        let p = Point3::new(
            if i & 1 == 0 { b.min[0] } else { b.max[0] },
            if i & 2 == 0 { b.min[1] } else { b.max[1] },
            if i & 4 == 0 { b.min[2] } else { b.max[2] },
        );
        let c = inv * p;
        let [u, v] = cam.project([c.x, c.y, c.z]).unwrap();
        (x0, y0, x1, y1) = (x0.min(u), y0.min(v), x1.max(u), y1.max(v));
    }
    [
        x0.max(0.0) as f32,
        y0.max(0.0) as f32,
        x1.min(cam.width as f64 - 1.0) as f32,
        y1.min(cam.height as f64 - 1.0) as f32,
    ]
}

/// Ground-truth detections of `scene` seen from `pose`: each cuboid's projected box with its class
/// and material.
fn detections(
    cam: &Camera,
    pose: &Isometry3<f64>,
    scene: &[Cuboid],
    labels: &[(&str, Material)],
) -> Vec<Detection> {
    scene
        .iter()
        .zip(labels)
        .map(|(b, (class, m))| Detection {
            bbox: project_box(cam, pose, b),
            class: (*class).into(),
            score: 0.9,
            material: *m,
            material_probs: None,
        })
        .collect()
}

#[test]
fn two_objects_are_labelled_and_the_floor_is_not() {
    let cam = camera();
    let scene = [
        Cuboid { min: [-0.30, -0.10, 0.0], max: [-0.10, 0.10, 0.20], colour: [200, 40, 40] },
        Cuboid { min: [0.10, -0.12, 0.0], max: [0.32, 0.08, 0.15], colour: [40, 60, 210] },
    ];
    let labels = [("box", Material::Wood), ("bin", Material::Metal)];
    let mut map = SemanticMap::new(MappingConfig::default(), cam);
    for (k, c) in [[0.0, 0.0, 1.2], [0.08, 0.05, 1.25]].iter().enumerate() {
        let pose = pose_at(*c);
        let frame = render(&cam, &pose, &scene, k as f64);
        let dets = detections(&cam, &pose, &scene, &labels);
        map.add_keyframe(&frame, pose, &dets);
    }
    let (cloud, _) = map.label();
    assert_eq!(cloud.objects.len(), 2, "{:?}", cloud.objects);
    for (obj, (b, (class, m))) in cloud.objects.iter().zip(scene.iter().zip(labels)) {
        assert_eq!(obj.class, class);
        assert_eq!(obj.material, m);
        assert_eq!(obj.observations, 2);
        let inside =
            |p: &[f32; 3]| (0..3).all(|k| p[k] as f64 >= b.min[k] - 0.03 && p[k] as f64 <= b.max[k] + 0.03);
        let mine: Vec<&[f32; 3]> = (0..cloud.points.len())
            .filter(|&i| cloud.instance[i] == obj.id)
            .map(|i| &cloud.points[i])
            .collect();
        let precision = mine.iter().filter(|p| inside(p)).count() as f32 / mine.len() as f32;
        let truth: Vec<usize> = (0..cloud.points.len())
            .filter(|&i| {
                (0..3).all(|k| {
                    cloud.points[i][k] as f64 >= b.min[k] + 0.01
                        && cloud.points[i][k] as f64 <= b.max[k] + 0.005
                })
            })
            .collect();
        let recall =
            truth.iter().filter(|&&i| cloud.instance[i] == obj.id).count() as f32 / truth.len() as f32;
        assert!(precision > 0.9, "{class}: precision {precision}");
        assert!(recall > 0.8, "{class}: recall {recall} of {} points", truth.len());
        // Seen from above: the top face spans the footprint; sides are barely visible.
        assert!(obj.size[..2].iter().all(|s| *s > 0.15 && *s < 0.26), "{class}: size {:?}", obj.size);
    }
    let floor: Vec<usize> = (0..cloud.points.len())
        .filter(|&i| {
            let p = cloud.points[i];
            p[2].abs() < 0.01
                && scene.iter().all(|b| {
                    (0..2).any(|k| (p[k] as f64) < b.min[k] - 0.08 || (p[k] as f64) > b.max[k] + 0.08)
                })
        })
        .collect();
    let floor_unlabelled =
        floor.iter().filter(|&&i| cloud.instance[i] == 0).count() as f32 / floor.len() as f32;
    assert!(floor_unlabelled > 0.95, "floor unlabelled share {floor_unlabelled}");

    // The map file carries the same labels.
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("map.ply");
    write_ply(&p, &cloud).unwrap();
    let back = read_ply(&p).unwrap();
    assert_eq!(back.instance, cloud.instance);
    assert_eq!(back.classes, vec!["none", "box", "bin"]);
}

#[test]
fn labels_follow_a_pose_correction() {
    let cam = camera();
    let scene = [Cuboid { min: [-0.1, -0.1, 0.0], max: [0.1, 0.1, 0.2], colour: [200, 40, 40] }];
    let truth = pose_at([0.0, 0.0, 1.2]);
    let frame = render(&cam, &truth, &scene, 0.0);
    let det = Detection {
        bbox: project_box(&cam, &truth, &scene[0]),
        class: "box".into(),
        score: 0.9,
        material: Material::Cardboard,
        material_probs: None,
    };
    // SLAM first believes the camera was 0.5 m off, then corrects it.
    let wrong = Isometry3::from_parts(Translation3::new(0.5, 0.0, 1.2), truth.rotation);
    let mut map = SemanticMap::new(MappingConfig::default(), cam);
    map.add_keyframe(&frame, wrong, std::slice::from_ref(&det));
    let (before, _) = map.label();
    assert!(before.objects[0].centroid[0] > 0.4);
    map.update_poses(&[truth]);
    let (after, _) = map.label();
    assert!(after.objects[0].centroid[0].abs() < 0.03, "{:?}", after.objects[0].centroid);
    assert_eq!(after.objects[0].material, Material::Cardboard);
}

struct VecSource {
    cam: Camera,
    frames: std::vec::IntoIter<RgbdFrame>,
}

impl matmap_data::RgbdSource for VecSource {
    fn camera(&self) -> Camera {
        self.cam
    }
    fn len_hint(&self) -> Option<usize> {
        Some(self.frames.len())
    }
    fn next_frame(&mut self) -> Option<matmap_data::Result<RgbdFrame>> {
        self.frames.next().map(Ok)
    }
}

#[test]
fn online_loop_writes_the_map_folder() {
    use matmap_data::detections::{FileDetections, FrameDetections};
    use matmap_data::trajectory::StampedPose;
    use matmap_mapping::pipeline::{GroundTruthPoses, RunOptions, run_mapping, write_map_folder};

    let cam = camera();
    let scene = [Cuboid { min: [-0.1, -0.1, 0.0], max: [0.1, 0.1, 0.2], colour: [30, 160, 30] }];
    let (mut frames, mut gt, mut dets) = (Vec::new(), Vec::new(), Vec::new());
    for k in 0..12 {
        let ts = 100.0 + k as f64 / 30.0;
        let pose = pose_at([-0.15 + 0.03 * k as f64, 0.0, 1.2]);
        frames.push(render(&cam, &pose, &scene, ts));
        gt.push(StampedPose::new(ts, pose));
        let bbox = project_box(&cam, &pose, &scene[0]);
        dets.push(FrameDetections {
            timestamp: ts,
            detections: vec![Detection {
                bbox,
                class: "plant_pot".into(),
                score: 0.8,
                material: Material::Ceramic,
                material_probs: None,
            }],
        });
    }
    // Without the last-frame rule the motion rule's four keyframes are all.
    let mut cfg = MappingConfig::default();
    cfg.keyframes.last_frame = false;
    let short = run_mapping(
        &mut VecSource { cam, frames: frames.clone().into_iter() },
        &mut GroundTruthPoses::new(gt.clone(), 0.02),
        &mut FileDetections::new(dets.clone(), 0.005),
        cfg,
        RunOptions::default(),
        |_, _| {},
    )
    .unwrap();
    assert_eq!(short.map.keyframes().len(), 4);
    let mut source = VecSource { cam, frames: frames.into_iter() };
    let mut poses = GroundTruthPoses::new(gt, 0.02);
    let mut detector = FileDetections::new(dets, 0.005);
    let mut seen = 0;
    let run = run_mapping(
        &mut source,
        &mut poses,
        &mut detector,
        MappingConfig::default(),
        RunOptions::default(),
        |i, _| seen = i,
    )
    .unwrap();
    assert_eq!(seen, 12);
    assert_eq!(run.frames, 12);
    assert_eq!(run.trajectory.len(), 12);
    // 0.03 m per frame: the 0.08 m motion rule makes every third frame a keyframe (0, 3, 6, 9),
    // and the last frame (11) is mapped when the input ends.
    assert_eq!(run.map.keyframes().len(), 5);
    assert_eq!(run.profile.keyframes, 5);
    assert_eq!(run.cloud.objects.len(), 1);
    assert_eq!(run.cloud.objects[0].observations, 5);
    let dir = tempfile::tempdir().unwrap();
    write_map_folder(dir.path(), &run).unwrap();
    for f in ["map.ply", "objects.json", "trajectory.txt", "profile.json"] {
        assert!(dir.path().join(f).is_file(), "{f} missing");
    }
    let objects: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("objects.json")).unwrap()).unwrap();
    assert_eq!(objects[0]["material"], "ceramic");
    assert_eq!(objects[0]["class"], "plant_pot");
    let profile: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("profile.json")).unwrap()).unwrap();
    // Nearest-rank p95 of five keyframes is their maximum.
    assert!(profile["voxm"]["p95"].as_f64().unwrap() >= profile["voxm"]["mean"].as_f64().unwrap());
    assert!(profile["total"]["mean"].as_f64().unwrap() > 0.0);
}

#[test]
fn a_resumed_run_ends_with_the_same_map() {
    use matmap_data::detections::FileDetections;
    use matmap_data::detections::FrameDetections;
    use matmap_data::trajectory::StampedPose;
    use matmap_mapping::pipeline::{GroundTruthPoses, RunOptions, run_mapping};
    use matmap_mapping::state::MapState;

    let cam = camera();
    let scene = [
        Cuboid { min: [-0.25, -0.1, 0.0], max: [-0.05, 0.1, 0.2], colour: [200, 40, 40] },
        Cuboid { min: [0.05, -0.1, 0.0], max: [0.25, 0.1, 0.12], colour: [40, 40, 200] },
    ];
    let (mut frames, mut gt, mut dets) = (Vec::new(), Vec::new(), Vec::new());
    for k in 0..12 {
        let ts = 10.0 + k as f64 / 30.0;
        let pose = pose_at([-0.15 + 0.03 * k as f64, 0.02 * k as f64, 1.2]);
        frames.push(render(&cam, &pose, &scene, ts));
        gt.push(StampedPose::new(ts, pose));
        let detections = scene
            .iter()
            .zip([("box", Material::Paper), ("tray", Material::Plastic)])
            .map(|(b, (c, m))| Detection {
                bbox: project_box(&cam, &pose, b),
                class: c.into(),
                score: 0.8,
                material: m,
                material_probs: None,
            })
            .collect();
        dets.push(FrameDetections { timestamp: ts, detections });
    }
    // Every keyframe live, and all but the newest two settled (the state then carries the
    // settled layer instead of their points).
    for live in [0, 2] {
        let mut config = MappingConfig::default();
        config.cloud.live_keyframes = live;
        let run = |frames: Vec<RgbdFrame>, options: RunOptions| {
            let mut source = VecSource { cam, frames: frames.into_iter() };
            let mut poses = GroundTruthPoses::new(gt.clone(), 0.02);
            let mut detector = FileDetections::new(dets.clone(), 0.005);
            run_mapping(&mut source, &mut poses, &mut detector, config.clone(), options, |_, _| {}).unwrap()
        };
        let whole = run(frames.clone(), RunOptions::default());
        let dir = tempfile::tempdir().unwrap();
        let state = dir.path().join("map.state");
        // The "killed" run sees only the first 7 frames and checkpoints after every keyframe.
        let _ = run(
            frames[..7].to_vec(),
            RunOptions { resume: None, checkpoint: Some((state.clone(), 1)), inputs_hash: 3, observer: None },
        );
        let saved = MapState::load(&state).unwrap();
        assert_eq!(saved.frames_done, 7);
        assert_eq!(saved.settled_keyframes, if live == 0 { 0 } else { saved.keyframes.len() - live });
        let resumed = run(
            frames.clone(),
            RunOptions { resume: Some(saved), checkpoint: None, inputs_hash: 3, observer: None },
        );
        assert_eq!(resumed.frames_resumed, 7);
        assert_eq!(resumed.map.keyframes().len(), whole.map.keyframes().len());
        assert_eq!(resumed.cloud.points, whole.cloud.points, "live {live}");
        assert_eq!(resumed.cloud.instance, whole.cloud.instance, "live {live}");
        assert_eq!(resumed.cloud.material, whole.cloud.material, "live {live}");
        assert_eq!(resumed.trajectory.len(), whole.trajectory.len());
        assert_eq!(resumed.cloud.objects, whole.cloud.objects, "live {live}");
        if live > 0 {
            let kfs = whole.map.keyframes();
            assert!(kfs.len() > live && kfs[..kfs.len() - live].iter().all(|k| k.points_cam.is_empty()));
        }
    }
}

/// Dirty-region VOXM + MSCC after every keyframe and after a pose correction gives exactly the
/// labels of a recompute from scratch over the same dense map.
#[test]
fn incremental_labels_equal_a_full_recompute() {
    let cam = camera();
    let scene = [
        Cuboid { min: [-0.35, -0.15, 0.0], max: [-0.12, 0.08, 0.22], colour: [200, 40, 40] },
        Cuboid { min: [0.05, -0.1, 0.0], max: [0.3, 0.12, 0.12], colour: [40, 60, 210] },
        Cuboid { min: [0.35, 0.2, 0.0], max: [0.5, 0.35, 0.3], colour: [190, 190, 60] },
    ];
    let labels = [("box", Material::Wood), ("tray", Material::Plastic), ("bin", Material::Metal)];
    use matmap_mapping::config::{Geometry, PropagationMode};
    for (mode, geometry) in [
        (PropagationMode::Mscc, Geometry::Points),
        (PropagationMode::Evidence, Geometry::Points),
        (PropagationMode::Evidence, Geometry::Tsdf),
    ] {
        let mut config = MappingConfig::default();
        config.propagation.mode = mode;
        config.cloud.geometry = geometry;
        config.tsdf.min_weight = 1.0;
        let mut map = SemanticMap::new(config, cam);
        let check = |map: &SemanticMap, when: &str| {
            let mut full = map.clone();
            full.reset_labels();
            full.update();
            assert_eq!(map.voxel_objects(), full.voxel_objects(), "{when}: per-voxel objects differ");
            let (a, b) = (map.cloud(), full.cloud());
            assert_eq!(a.instance, b.instance, "{when}");
            assert_eq!(a.objects, b.objects, "{when}");
        };
        let mut poses = Vec::new();
        for k in 0..6 {
            let pose = pose_at([-0.3 + 0.12 * k as f64, 0.04 * (k % 3) as f64, 1.1 + 0.03 * k as f64]);
            let frame = render(&cam, &pose, &scene, k as f64);
            let dets = detections(&cam, &pose, &scene, &labels);
            map.add_keyframe(&frame, pose, &dets);
            map.update();
            check(&map, &format!("keyframe {k}"));
            poses.push(pose);
        }
        let labelled: std::collections::HashSet<i32> =
            map.cloud().instance.into_iter().filter(|&i| i != 0).collect();
        assert_eq!(labelled.len(), 3, "{mode:?} {geometry:?}: every object keeps points");
        if mode == PropagationMode::Mscc {
            assert!(map.voxel_objects().values().collect::<std::collections::HashSet<_>>().len() >= 3);
        }
        // SLAM corrects one keyframe by 3 cm; a second correction below the threshold is ignored.
        poses[2].translation.vector.x += 0.03;
        map.update_poses(&poses);
        map.update();
        check(&map, "after a pose correction");
        let before = map.cloud();
        poses[4].translation.vector.y += 0.001;
        map.update_poses(&poses);
        assert!(!map.has_pending_changes());
        assert_eq!(
            map.keyframes()[4].world_from_camera.translation.vector.y + 0.001,
            poses[4].translation.vector.y
        );
        map.update();
        assert_eq!(map.cloud().points, before.points);
    }
}

/// The `per-box` ablation labels exactly the points inside the lifted 3D boxes, without MSCC.
#[test]
fn per_box_propagation_labels_the_points_inside_each_box() {
    use matmap_mapping::config::PropagationMode;
    let cam = camera();
    let scene = [Cuboid { min: [-0.1, -0.1, 0.0], max: [0.1, 0.1, 0.2], colour: [200, 40, 40] }];
    let mut config = MappingConfig::default();
    config.propagation.mode = PropagationMode::PerBox;
    // The raw points: their cells lie exactly on the noise-free surfaces the box was lifted from.
    config.cloud.geometry = matmap_mapping::config::Geometry::Points;
    let mut map = SemanticMap::new(config, cam);
    let pose = pose_at([0.02, 0.0, 1.2]);
    let frame = render(&cam, &pose, &scene, 0.0);
    let det = Detection {
        bbox: project_box(&cam, &pose, &scene[0]),
        class: "box".into(),
        score: 0.9,
        material: Material::Paper,
        material_probs: None,
    };
    map.add_keyframe(&frame, pose, &[det]);
    let (cloud, _) = map.label();
    let b = map.tracks[0].world_box;
    let inside = cloud.points.iter().filter(|p| b.contains(**p)).count();
    assert!(inside > 20, "{inside}");
    for (p, id) in cloud.points.iter().zip(&cloud.instance) {
        assert_eq!(*id == 1, b.contains(*p), "{p:?}");
    }
    assert_eq!(cloud.objects[0].material, Material::Paper);
}

/// Per-point evidence: a wrong box seen in one keyframe (a "ghost" on the bare floor) is outvoted
/// by the two keyframes that saw the same floor as background, while the real object, inside its
/// box in every view, keeps its points. The per-box ablation, which has no background votes,
/// keeps the ghost.
#[test]
fn evidence_outvotes_a_box_seen_in_one_view_only() {
    use matmap_mapping::config::{Geometry, PropagationMode};
    let cam = camera();
    let scene = [Cuboid { min: [-0.25, -0.1, 0.0], max: [-0.05, 0.1, 0.2], colour: [200, 40, 40] }];
    let ghost_region = Cuboid { min: [0.1, -0.15, 0.0], max: [0.3, 0.1, 0.0], colour: [0, 0, 0] };
    let run = |mode: PropagationMode| {
        let mut config = MappingConfig::default();
        config.propagation.mode = mode;
        config.cloud.geometry = Geometry::Points;
        let mut map = SemanticMap::new(config, cam);
        for (k, c) in [[0.0, 0.0, 1.2], [0.05, 0.04, 1.22], [-0.04, 0.03, 1.18]].iter().enumerate() {
            let pose = pose_at(*c);
            let frame = render(&cam, &pose, &scene, k as f64);
            let mut dets = detections(&cam, &pose, &scene, &[("box", Material::Wood)]);
            if k == 2 {
                dets.extend(detections(
                    &cam,
                    &pose,
                    std::slice::from_ref(&ghost_region),
                    &[("ghost", Material::Metal)],
                ));
            }
            map.add_keyframe(&frame, pose, &dets);
        }
        map.label().0
    };
    let evidence = run(PropagationMode::Evidence);
    let points_of = |cloud: &matmap_mapping::LabelledCloud, class: &str| {
        cloud.objects.iter().find(|o| o.class == class).map_or(0, |o| o.points)
    };
    // Cells seen by the ghost's view and by only one other (at a tie the object wins) may keep
    // it; the floor seen by all three views does not.
    let per_box = run(PropagationMode::PerBox);
    assert!(points_of(&per_box, "ghost") > 30, "{:?}", per_box.objects);
    assert!(points_of(&evidence, "ghost") * 10 < points_of(&per_box, "ghost"), "{:?}", evidence.objects);
    assert!(points_of(&evidence, "box") > 20, "{:?}", evidence.objects);
    let b = &scene[0];
    let on_box =
        |p: &[f32; 3]| (0..3).all(|k| p[k] as f64 >= b.min[k] - 0.03 && p[k] as f64 <= b.max[k] + 0.03);
    let labelled: Vec<usize> = (0..evidence.points.len()).filter(|&i| evidence.instance[i] == 1).collect();
    let precision =
        labelled.iter().filter(|&&i| on_box(&evidence.points[i])).count() as f32 / labelled.len() as f32;
    assert!(precision > 0.95, "precision {precision}");
    // The top materials: a box point's first is wood at its share of the votes (the box's
    // material is certain), and floor the ghost lost keeps the ghost's metal with the minority of
    // its votes, so a planner sees the doubt.
    for &i in &labelled {
        let (m, p) = evidence.top[i][0];
        assert_eq!(m, Material::Wood.index());
        assert!((p - evidence.confidence[i]).abs() < 1e-6, "{p} vs {}", evidence.confidence[i]);
    }
    let doubted: Vec<f32> = (0..evidence.points.len())
        .filter(|&i| evidence.instance[i] == 0 && evidence.top[i][0].0 == Material::Metal.index())
        .map(|i| evidence.top[i][0].1)
        .collect();
    assert!(!doubted.is_empty() && doubted.iter().all(|&p| p > 0.0 && p < 0.5), "{doubted:?}");
    let unseen =
        (0..evidence.points.len()).filter(|&i| evidence.top[i] == matmap_data::labelled_ply::NO_TOP).count();
    assert!(unseen > 0, "floor no box covered has no material at all");
}

/// The fused geometry follows a pose correction: the keyframe is taken out of the TSDF at its old
/// pose and put back at the new one, and the surface equals that of a map built at the corrected
/// poses from the start (up to the rounding of adding and subtracting).
#[test]
fn fused_surface_after_a_pose_correction_equals_a_rebuild() {
    use matmap_mapping::config::Geometry;
    let cam = camera();
    let scene = [Cuboid { min: [-0.2, -0.1, 0.0], max: [0.05, 0.12, 0.18], colour: [200, 40, 40] }];
    let mut config = MappingConfig::default();
    config.cloud.geometry = Geometry::Tsdf;
    config.tsdf.min_weight = 1.0;
    let poses: Vec<Isometry3<f64>> =
        (0..4).map(|k| pose_at([-0.1 + 0.07 * k as f64, 0.03 * (k % 2) as f64, 1.15])).collect();
    let mut corrected = poses.clone();
    corrected[1].translation.vector.x += 0.03;
    let build = |placed: &[Isometry3<f64>]| {
        let mut map = SemanticMap::new(config.clone(), cam);
        for (k, pose) in placed.iter().enumerate() {
            // The frame is what the camera saw at its true pose.
            let frame = render(&cam, &poses[k], &scene, k as f64);
            map.add_keyframe(&frame, *pose, &[]);
        }
        map
    };
    let mut moved = build(&poses);
    let before = moved.cloud().points.len();
    moved.update_poses(&corrected);
    let a = moved.cloud().points;
    let b = build(&corrected).cloud().points;
    assert!(before > 300 && a.len() > 300, "{before} / {} surface points", a.len());
    assert!((a.len() as f64 - b.len() as f64).abs() <= 0.01 * b.len() as f64, "{} vs {}", a.len(), b.len());
    let near = a
        .iter()
        .filter(|p| b.iter().any(|q| (0..3).map(|k| (p[k] - q[k]).powi(2)).sum::<f32>() < 1e-6))
        .count();
    assert!(near as f64 >= 0.99 * a.len() as f64, "{near} of {} points match the rebuild", a.len());
}
