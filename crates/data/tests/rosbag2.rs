//! The ROS 2 bag reader (MCAP and SQLite storage, CDR) against bags written by an independent
//! implementation (`rosbags`, `scripts/make_ros2_bag_fixtures.py`) and against evo's real ROS 2
//! and ROS 1 bags, plus cut, foreign and garbage input. Poses from PoseStamped topics and TF
//! chains are compared with what the script computed with numpy and scipy.

mod common;

use std::path::{Path, PathBuf};

use matmap_data::RgbdSource;
use matmap_data::inspect::{DatasetFormat, inspect};
use matmap_data::rosbag::poses::{PoseSource, decode_pose_stamped, read_poses};
use matmap_data::rosbag::{Bag, BagTopics, MessageStore, Pixels, RgbdBag};
use matmap_data::rosbag2::Bag2;
use nalgebra::{Quaternion, UnitQuaternion, Vector3};
use serde_json::Value;

fn fixtures() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/ros2")
}

fn json(name: &str) -> Value {
    let p = fixtures().join(name);
    serde_json::from_str(&std::fs::read_to_string(&p).expect("fixture JSON")).expect("JSON")
}

const BAGS: [&str; 4] = ["mcap", "mcap_zstd", "sqlite3", "single.mcap"];

fn px(v: &Value) -> f64 {
    match v {
        Value::Null => f64::NAN,
        Value::String(s) if s == "inf" => f64::INFINITY,
        v => v.as_f64().expect("numeric pixel"),
    }
}

fn same(got: f64, want: &Value) -> bool {
    let w = px(want);
    got == w || (got.is_nan() && w.is_nan())
}

fn assert_pose(got: &matmap_data::trajectory::StampedPose, want: &Value, tol: f64, what: &str) {
    let t = want["t"].as_f64().or_else(|| want["stamp_ns"].as_u64().map(|n| n as f64 * 1e-9)).unwrap();
    assert!((got.timestamp - t).abs() < 1e-6, "{what}: stamp {} vs {t}", got.timestamp);
    let xyz: Vec<f64> = want["xyz"].as_array().unwrap().iter().map(|v| v.as_f64().unwrap()).collect();
    let q: Vec<f64> = want["xyzw"].as_array().unwrap().iter().map(|v| v.as_f64().unwrap()).collect();
    let dt = (got.world_from_camera.translation.vector - Vector3::new(xyz[0], xyz[1], xyz[2])).norm();
    let rot = UnitQuaternion::from_quaternion(Quaternion::new(q[3], q[0], q[1], q[2]));
    let da = got.world_from_camera.rotation.angle_to(&rot);
    assert!(dt < tol && da < tol, "{what}: off by {dt} m, {da} rad");
}

#[test]
fn every_message_decodes_to_what_rosbags_wrote() {
    let m = json("manifest.json");
    // The manifest is in write order; a bag is read in log-time order (stable for equal times).
    let mut msgs = m["messages"].as_array().unwrap().clone();
    msgs.sort_by_key(|e| e["log_time_ns"].as_u64().unwrap());
    for name in BAGS {
        let path = fixtures().join(name);
        let mut bag = Bag2::open(&path).unwrap();
        let topics: Vec<String> = bag.topic_list().into_iter().map(|t| t.topic).collect();
        let refs: Vec<&str> = topics.iter().map(String::as_str).collect();
        let entries = bag.entries(&refs);
        assert_eq!(entries.len(), msgs.len(), "{name}: message count");
        for ((entry, topic), want) in entries.iter().zip(&msgs) {
            let what = format!("{name} {topic}");
            assert_eq!(topic, want["topic"].as_str().unwrap(), "{what}: log-time order");
            assert_eq!(entry.log_time_ns, want["log_time_ns"].as_u64().unwrap(), "{what}");
            match want["kind"].as_str() {
                Some("camera_info") => {
                    let info = bag.camera_info(entry, topic).unwrap();
                    assert_eq!(
                        (info.k[0], info.k[4], info.k[2], info.k[5]),
                        (517.3, 516.5, 318.6, 255.3),
                        "{what}"
                    );
                    assert_eq!(
                        (info.width, info.height, info.distortion_model.as_str()),
                        (16, 12, "plumb_bob")
                    );
                    assert_eq!(info.d, vec![0.2624, -0.9531, -0.0054, 0.0026, 1.1633], "{what}");
                    assert_eq!(info.header.stamp.as_nanos(), want["stamp_ns"].as_u64().unwrap(), "{what}");
                }
                Some("pose") => {
                    let (t, pose) = bag
                        .with_data(entry, |d| {
                            decode_pose_stamped(matmap_data::rosbag::Serialization::Cdr, d, &path, &what)
                        })
                        .unwrap()
                        .unwrap();
                    let got = matmap_data::trajectory::StampedPose::new(t, pose);
                    assert_pose(&got, want, 1e-12, &what);
                }
                Some("tf") => {}
                _ => {
                    let img = bag.image(entry, topic).unwrap();
                    assert_eq!(img.header.stamp.as_nanos(), want["stamp_ns"].as_u64().unwrap(), "{what}");
                    assert_eq!((img.width, img.height), (16, 12), "{what}");
                    let want_px = want["pixels"].as_array().unwrap();
                    let got: Vec<f64> = match &img.pixels {
                        Pixels::Rgb8(i) => i.as_raw().iter().map(|&v| v as f64).collect(),
                        Pixels::DepthMm(i) => i.as_raw().iter().map(|&v| v as f64).collect(),
                        Pixels::DepthM(d) => d.iter().map(|&v| v as f64).collect(),
                        other => panic!("{what}: unexpected {:?}", std::mem::discriminant(other)),
                    };
                    assert_eq!(got.len(), want_px.len(), "{what}");
                    for (k, (g, w)) in got.iter().zip(want_px).enumerate() {
                        // 32FC1 pixels were written as float32: compare in float32.
                        let g32 = *g as f32 as f64;
                        assert!(
                            same(g32, &Value::from((px(w) as f32) as f64)) || same(*g, w),
                            "{what}: pixel {k}: {g} vs {w}"
                        );
                    }
                }
            }
        }
    }
}

#[test]
fn rgbd_source_pairs_frames_and_reads_the_camera() {
    let m = json("manifest.json");
    let msgs = m["messages"].as_array().unwrap();
    for name in BAGS {
        let bag = Bag2::open(&fixtures().join(name)).unwrap();
        let mut src = RgbdBag::new(bag, &BagTopics::default(), None).unwrap();
        let cam = src.camera();
        assert_eq!((cam.fx, cam.cy, cam.width, cam.depth_scale), (517.3, 255.3, 16, 1.0), "{name}");
        assert_eq!(src.len_hint(), Some(3), "{name}");
        let mut n = 0;
        while let Some(f) = src.next_frame() {
            let f = f.unwrap();
            assert!((f.depth_timestamp - f.timestamp - 0.007).abs() < 1e-6, "{name}: header stamps pair");
            let rgb = msgs
                .iter()
                .find(|e| {
                    e["topic"] == "/camera/rgb/image_color"
                        && (e["stamp_ns"].as_u64().unwrap() as f64 * 1e-9 - f.timestamp).abs() < 1e-6
                })
                .unwrap();
            let want: Vec<u8> =
                rgb["pixels"].as_array().unwrap().iter().map(|v| v.as_u64().unwrap() as u8).collect();
            assert_eq!(f.rgb.as_raw(), &want, "{name}");
            assert!(f.depth.contains(&0.0) && f.depth.iter().all(|d| d.is_finite()), "{name}: holes are 0");
            n += 1;
        }
        assert_eq!(n, 3, "{name}");
    }
    // Compressed colour and compressedDepth, and a big-endian CDR image, through the same source.
    let topics = BagTopics {
        rgb: "/rgb8_big_endian_cdr".into(),
        depth: "/compressed_depth_m".into(),
        camera_info: Some("/camera/rgb/camera_info".into()),
    };
    let mut src = RgbdBag::new(Bag2::open(&fixtures().join("sqlite3")).unwrap(), &topics, None).unwrap();
    assert_eq!(src.len_hint(), Some(3));
    assert!(src.next_frame().unwrap().is_ok());
    let bad = BagTopics { rgb: "/pose".into(), ..BagTopics::default() };
    let e =
        RgbdBag::new(Bag2::open(&fixtures().join("mcap")).unwrap(), &bad, None).err().unwrap().to_string();
    assert!(e.contains("mcap") && e.contains("`/pose`") && e.contains("geometry_msgs/PoseStamped"), "{e}");
    let bad = BagTopics { depth: "/nope".into(), ..BagTopics::default() };
    let e =
        RgbdBag::new(Bag2::open(&fixtures().join("mcap")).unwrap(), &bad, None).err().unwrap().to_string();
    assert!(
        e.contains("no depth topic `/nope`") && e.contains("/camera/depth/image (sensor_msgs/Image)"),
        "{e}"
    );
}

#[test]
fn inspect_reports_storage_chunks_and_topics() {
    let m = json("manifest.json");
    for name in BAGS {
        let r = inspect(&fixtures().join(name), None).unwrap();
        let want = &m["bags"][name];
        assert_eq!(r.format, Some(DatasetFormat::Rosbag2), "{name}");
        assert_eq!(r.storage.as_deref(), want["storage"].as_str(), "{name}");
        assert_eq!(r.files, Some(1));
        let topics = r.topics.as_ref().unwrap();
        assert_eq!(topics.len(), 11, "{name}");
        let tf = topics.iter().find(|t| t.topic == "/tf").unwrap();
        assert_eq!((tf.msg_type.as_str(), tf.messages), ("tf2_msgs/TFMessage", 3));
        assert_eq!(r.chunks.map(|c| c as u64), want["chunks"].as_u64(), "{name}");
        if let Some(c) = &r.compression {
            assert_eq!(c.get(want["compression"].as_str().unwrap()).copied(), r.chunks, "{name}");
        }
        let first = m["messages"][0]["log_time_ns"].as_u64().unwrap() as f64 * 1e-9;
        assert!((r.start.unwrap() - first).abs() < 1e-6, "{name}");
    }
}

#[test]
fn poses_from_a_topic_and_from_a_tf_chain() {
    let m = json("manifest.json");
    let want_pose: Vec<&Value> =
        m["messages"].as_array().unwrap().iter().filter(|e| e["kind"] == "pose").collect();
    let chain = m["tf_chain"].as_array().unwrap();
    assert!(chain.len() >= 6, "the script's chain has samples");
    for name in BAGS {
        let mut bag = Bag2::open(&fixtures().join(name)).unwrap();
        let p = read_poses(&mut bag, &PoseSource::Topic("/pose".into())).unwrap();
        assert_eq!(p.len(), want_pose.len());
        for (g, w) in p.iter().zip(&want_pose) {
            assert_pose(g, w, 1e-12, name);
        }
        let src = PoseSource::tf("world:camera_rgb_optical_frame").unwrap();
        let p = read_poses(&mut bag, &src).unwrap();
        assert_eq!(p.len(), chain.len(), "{name}: one pose per odom -> base stamp inside world -> odom");
        // Stamps are f64 seconds since the epoch (2.4e-7 s apart near 1.3e9 s), so interpolated
        // poses agree to about 1e-7, not to the last bit.
        for (g, w) in p.iter().zip(chain) {
            assert_pose(g, w, 1e-6, name);
        }
        let e = read_poses(&mut bag, &PoseSource::tf("world:lidar").unwrap()).unwrap_err().to_string();
        assert!(e.contains(name) && e.contains("`lidar`"), "{e}");
        let e = read_poses(&mut bag, &PoseSource::Topic("/camera/rgb/image_color".into()))
            .unwrap_err()
            .to_string();
        assert!(e.contains("carries sensor_msgs/Image"), "{e}");
    }
}

#[test]
fn evo_real_bags_give_the_poses_rosbags_and_scipy_give() {
    let data = common::evo_data("nav2_turtlebot.mcap");
    let want = json("evo_poses.json");
    for (name, w) in want.as_object().unwrap() {
        let path = data.join(name);
        let source = match (&w["tf"], w["pose_topic"].as_str()) {
            (Value::Object(tf), _) => PoseSource::Tf {
                parent: tf["parent"].as_str().unwrap().into(),
                child: tf["child"].as_str().unwrap().into(),
            },
            (_, Some(t)) => PoseSource::Topic(t.into()),
            _ => panic!("{name}: no pose source"),
        };
        let (topics, poses) = if name.ends_with(".bag") {
            let mut bag = Bag::open(&path).unwrap();
            (bag.topic_list(), read_poses(&mut bag, &source).unwrap())
        } else {
            let mut bag = Bag2::open(&path).unwrap();
            assert_eq!(bag.message_count() as u64, w["messages"].as_u64().unwrap(), "{name}");
            (bag.topic_list(), read_poses(&mut bag, &source).unwrap())
        };
        let want_topics: Vec<(String, String, u64)> = w["topics"]
            .as_array()
            .unwrap()
            .iter()
            .map(|t| {
                (
                    t["topic"].as_str().unwrap().into(),
                    t["type"].as_str().unwrap().into(),
                    t["messages"].as_u64().unwrap(),
                )
            })
            .collect();
        let got_topics: Vec<(String, String, u64)> =
            topics.into_iter().map(|t| (t.topic, t.msg_type, t.messages)).collect();
        assert_eq!(got_topics, want_topics, "{name}");
        assert_eq!(poses.len() as u64, w["pose_count"].as_u64().unwrap(), "{name}");
        for s in w["samples"].as_array().unwrap() {
            let k = s["index"].as_u64().unwrap() as usize;
            assert_pose(&poses[k], s, 1e-6, &format!("{name} pose {k}"));
        }
    }
}

#[test]
fn cut_foreign_and_garbage_bags_are_errors_naming_the_file() {
    let dir = tempfile::tempdir().unwrap();
    let full = std::fs::read(fixtures().join("single.mcap")).unwrap();
    let cut = dir.path().join("cut.mcap");
    std::fs::write(&cut, &full[..full.len() / 2]).unwrap();
    let e = Bag2::open(&cut).err().unwrap().to_string();
    assert!(
        e.contains("cut.mcap") && (e.contains("mcap recover") || e.contains("not a readable MCAP")),
        "{e}"
    );
    let junk = dir.path().join("junk.mcap");
    std::fs::write(&junk, b"\x89MCAP0\r\nnothing else").unwrap();
    let e = Bag2::open(&junk).err().unwrap().to_string();
    assert!(e.contains("junk.mcap"), "{e}");
    // An SQLite file that is not a bag.
    let db = dir.path().join("other.db3");
    rusqlite::Connection::open(&db).unwrap().execute_batch("CREATE TABLE t (x INTEGER);").unwrap();
    let e = Bag2::open(&db).err().unwrap().to_string();
    assert!(e.contains("other.db3") && e.contains("no `topics` table"), "{e}");
    // A folder whose metadata.yaml names a missing file.
    let folder = dir.path().join("bag");
    std::fs::create_dir(&folder).unwrap();
    let meta = std::fs::read_to_string(fixtures().join("mcap/metadata.yaml")).unwrap();
    std::fs::write(folder.join("metadata.yaml"), meta).unwrap();
    let e = Bag2::open(&folder).err().unwrap().to_string();
    assert!(e.contains("mcap.mcap") && e.contains("missing"), "{e}");
    assert_eq!(DatasetFormat::detect(&folder).unwrap(), DatasetFormat::Rosbag2);
    // A corrupt message inside a valid bag: the CDR reader names the topic.
    let mut bytes = std::fs::read(fixtures().join("sqlite3/sqlite3.db3")).unwrap();
    let copy = dir.path().join("copy.db3");
    std::fs::write(&copy, &bytes).unwrap();
    {
        let c = rusqlite::Connection::open(&copy).unwrap();
        c.execute("UPDATE messages SET data = x'00010000ffff' WHERE topic_id = (SELECT id FROM topics WHERE name = '/pose')", [])
            .unwrap();
    }
    let mut bag = Bag2::open(&copy).unwrap();
    let e = read_poses(&mut bag, &PoseSource::Topic("/pose".into())).unwrap_err().to_string();
    assert!(e.contains("copy.db3") && e.contains("/pose") && e.contains("cut short"), "{e}");
    bytes.clear();
}

/// Reads everything a bag offers through every reader: topics, images, camera info, poses.
fn read_all(path: &Path) -> Result<usize, String> {
    let mut bag = Bag2::open(path).map_err(|e| e.to_string())?;
    let topics: Vec<String> = bag.topic_list().into_iter().map(|t| t.topic).collect();
    let refs: Vec<&str> = topics.iter().map(String::as_str).collect();
    let mut n = 0;
    for (e, topic) in bag.entries(&refs) {
        let ok = match topic.as_str() {
            "/camera/rgb/camera_info" => bag.camera_info(&e, &topic).is_ok(),
            "/pose" | "/tf" | "/tf_static" => true,
            _ => bag.image(&e, &topic).is_ok(),
        };
        n += usize::from(ok);
    }
    let _ = read_poses(&mut bag, &PoseSource::Topic("/pose".into()));
    let _ = read_poses(&mut bag, &PoseSource::tf("world:camera_rgb_optical_frame").unwrap());
    if let Ok(bag) = Bag2::open(path)
        && let Ok(mut src) = RgbdBag::new(bag, &BagTopics::default(), None)
    {
        while let Some(f) = src.next_frame() {
            n += usize::from(f.is_ok());
        }
    }
    Ok(n)
}

#[test]
fn cut_and_flipped_bags_never_panic() {
    // A small deterministic fuzz: every 97th cut and byte flip of an MCAP file (plain and zstd)
    // and of an SQLite file either reads or fails with an error, never panics.
    let dir = tempfile::tempdir().unwrap();
    for name in ["single.mcap", "mcap_zstd/mcap_zstd.mcap", "sqlite3/sqlite3.db3"] {
        let bytes = std::fs::read(fixtures().join(name)).unwrap();
        let ext = if name.ends_with(".db3") { "db3" } else { "mcap" };
        let p = dir.path().join(format!("m.{ext}"));
        let whole = {
            std::fs::write(&p, &bytes).unwrap();
            read_all(&p).unwrap()
        };
        assert!(whole > 30, "{name}: {whole} messages read from the intact file");
        for cut in (0..bytes.len()).step_by(bytes.len() / 40) {
            std::fs::write(&p, &bytes[..cut]).unwrap();
            let _ = read_all(&p);
        }
        let mut b = bytes.clone();
        for at in (0..bytes.len()).step_by(97) {
            b[at] ^= 0xff;
            std::fs::write(&p, &b).unwrap();
            let _ = read_all(&p);
            b[at] = bytes[at];
        }
    }
}
