//! The ROS1 bag reader against bags written by an independent implementation (`rosbags`,
//! `scripts/make_bag_fixtures.py`) and against evo's real bags, plus truncated, corrupt and
//! garbage input.

mod common;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use matmap_data::RgbdSource;
use matmap_data::inspect::{DatasetFormat, inspect};
use matmap_data::rosbag::{Bag, BagRgbdSource, BagTopics, CameraInfo, Pixels, decode_message, walk_bytes};
use serde_json::Value;

fn fixtures() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/bags")
}

fn manifest() -> Value {
    let p = fixtures().join("manifest.json");
    serde_json::from_str(&std::fs::read_to_string(&p).expect("manifest.json")).expect("manifest JSON")
}

fn bag_names() -> Vec<String> {
    manifest()["bags"].as_object().unwrap().keys().cloned().collect()
}

/// A manifest pixel: a number, null (NaN) or "inf".
fn px(v: &Value) -> f64 {
    match v {
        Value::Null => f64::NAN,
        Value::String(s) if s == "inf" => f64::INFINITY,
        v => v.as_f64().expect("numeric pixel"),
    }
}

fn assert_f32_eq(got: &[f32], want: &[Value], what: &str) {
    assert_eq!(got.len(), want.len(), "{what}: pixel count");
    for (i, (g, w)) in got.iter().zip(want).enumerate() {
        let w = px(w) as f32;
        assert!(g.to_bits() == w.to_bits() || (g.is_nan() && w.is_nan()), "{what}: pixel {i}: {g} != {w}");
    }
}

fn assert_int_eq<T: Copy + Into<f64>>(got: &[T], want: &[Value], what: &str) {
    assert_eq!(got.len(), want.len(), "{what}: pixel count");
    for (i, (g, w)) in got.iter().zip(want).enumerate() {
        assert_eq!((*g).into(), px(w), "{what}: pixel {i}");
    }
}

#[test]
fn fixture_bags_report_what_rosbags_wrote() {
    let m = manifest();
    for (name, info) in m["bags"].as_object().unwrap() {
        let bag = Bag::open(&fixtures().join(name)).unwrap();
        let s = &info["summary"];
        assert_eq!(bag.is_indexed(), info["indexed"].as_bool().unwrap(), "{name}");
        let topics: Vec<(String, String, u64)> =
            bag.topics().into_iter().map(|t| (t.topic, t.msg_type, t.messages)).collect();
        let want: Vec<(String, String, u64)> = s["topics"]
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
        assert_eq!(topics, want, "{name}");
        assert_eq!(bag.message_count() as u64, s["messages"].as_u64().unwrap(), "{name}");
        assert_eq!(bag.chunks().len() as u64, s["chunks"].as_u64().unwrap(), "{name}");
        let comp = info["compression"].as_str().unwrap();
        assert_eq!(
            bag.compression_counts(),
            BTreeMap::from([(comp.to_string(), bag.chunks().len())]),
            "{name}"
        );
        assert!(bag.chunks().len() > 1, "{name}: fixtures are meant to span several chunks");
        assert_eq!(bag.start_time().unwrap().as_nanos(), s["start_ns"].as_u64().unwrap(), "{name}");
        assert_eq!(bag.end_time().unwrap().as_nanos(), s["end_ns"].as_u64().unwrap(), "{name}");
        for c in bag.connections() {
            let md5 = match c.msg_type.as_str() {
                "sensor_msgs/Image" => "060021388200f6f0f447d0fcd9c64743",
                "sensor_msgs/CompressedImage" => "8f7a12909da2c9d3332d540a0977563f",
                "sensor_msgs/CameraInfo" => "c9a58c1b0b154e0e6da7578cb991d214",
                other => panic!("unexpected type {other}"),
            };
            assert_eq!(c.md5sum, md5, "{name} {}", c.topic);
        }
    }
}

#[test]
fn every_pixel_decodes_to_what_was_written() {
    let m = manifest();
    let msgs = m["messages"].as_array().unwrap();
    for name in bag_names() {
        let path = fixtures().join(&name);
        let mut bag = Bag::open(&path).unwrap();
        let mut seen = vec![false; msgs.len()];
        let mut last = None;
        for msg in bag.messages(None) {
            let msg = msg.unwrap();
            assert!(last.is_none_or(|t| t <= msg.time), "{name}: messages out of time order");
            last = Some(msg.time);
            let topic = &msg.connection.topic;
            let stamp =
                matmap_data::rosbag::ros1::read_header(&msg.data, &path, topic).unwrap().stamp.as_nanos();
            let k = msgs
                .iter()
                .position(|e| e["topic"] == topic.as_str() && e["stamp_ns"].as_u64() == Some(stamp))
                .unwrap_or_else(|| panic!("{name}: unexpected message on {topic} at {stamp}"));
            assert!(!seen[k], "{name}: {topic} at {stamp} read twice");
            seen[k] = true;
            let e = &msgs[k];
            assert_eq!(
                msg.time.as_nanos(),
                e["record_time_ns"].as_u64().unwrap(),
                "{name} {topic}: record time"
            );
            let what = format!("{name} {topic} {stamp}");
            if e["kind"] == "camera_info" {
                let info = CameraInfo::decode(&msg.data, &path, topic).unwrap();
                let cam = info.to_camera(1.0, &path).unwrap();
                assert_eq!([cam.fx, cam.fy, cam.cx, cam.cy], [517.3, 516.5, 318.6, 255.3], "{what}");
                assert_eq!((cam.width, cam.height), (16, 12), "{what}");
                assert_eq!(info.d.len(), 5);
                continue;
            }
            let img = decode_message(&msg, &path).unwrap();
            assert_eq!(img.header.stamp.as_nanos(), stamp);
            assert_eq!(
                (img.width as u64, img.height as u64),
                (e["width"].as_u64().unwrap(), e["height"].as_u64().unwrap()),
                "{what}"
            );
            let want = e["pixels"].as_array().unwrap();
            match (&img.pixels, e["encoding"].as_str().unwrap()) {
                (Pixels::Rgb8(i), "rgb8" | "bgr8" | "png") => assert_int_eq(i.as_raw(), want, &what),
                // JPEG is lossy and decoders round the YCbCr→RGB conversion differently
                // (zune-jpeg vs libjpeg): flat blocks at quality 100 come back within ±2.
                (Pixels::Rgb8(i), "jpeg") => {
                    assert_eq!(i.as_raw().len(), want.len(), "{what}");
                    for (k, (g, w)) in i.as_raw().iter().zip(want).enumerate() {
                        assert!((*g as f64 - px(w)).abs() <= 2.0, "{what}: pixel {k}: {g} vs {}", px(w));
                    }
                }
                (Pixels::Rgba8(i), "rgba8" | "bgra8") => assert_int_eq(i.as_raw(), want, &what),
                (Pixels::Mono8(i), "mono8") => assert_int_eq(i.as_raw(), want, &what),
                (Pixels::Mono16(i), "mono16") => assert_int_eq(i.as_raw(), want, &what),
                (Pixels::DepthMm(i), "16UC1") => {
                    assert_int_eq(i.as_raw(), want, &what);
                    let m = img.to_depth_m(&path).unwrap();
                    for (d, w) in m.iter().zip(want) {
                        assert_eq!(*d, px(w) as f32 / 1000.0, "{what}");
                    }
                }
                (Pixels::DepthM(d), "32FC1") => {
                    assert_f32_eq(d, want, &what);
                    let m = img.to_depth_m(&path).unwrap();
                    for (d, w) in m.iter().zip(want) {
                        let w = px(w) as f32;
                        assert_eq!(*d, if w.is_finite() && w > 0.0 { w } else { 0.0 }, "{what}");
                    }
                    assert!(m.contains(&0.0) && d.iter().any(|v| v.is_nan()), "{what}: NaN holes expected");
                }
                (p, enc) => panic!("{what}: {enc} decoded as {:?}", std::mem::discriminant(p)),
            }
        }
        assert!(seen.iter().all(|&s| s), "{name}: some messages were never read");
    }
}

#[test]
fn linear_scan_finds_the_same_messages_as_the_index() {
    for comp in ["none", "bz2", "lz4"] {
        let bytes = std::fs::read(fixtures().join(format!("images_{comp}.bag"))).unwrap();
        let name = Path::new("x.bag");
        let indexed = Bag::from_bytes(&bytes, name).unwrap();
        let linear = Bag::from_reader_linear(std::io::Cursor::new(&bytes[..]), name).unwrap();
        assert!(indexed.is_indexed() && !linear.is_indexed());
        assert_eq!(indexed.index(), linear.index(), "{comp}");
        assert_eq!(indexed.chunks().len(), linear.chunks().len());
        for (a, b) in indexed.chunks().iter().zip(linear.chunks()) {
            assert_eq!(
                (a.pos, a.start, a.end, a.compression, a.size),
                (b.pos, b.start, b.end, b.compression, b.size)
            );
            assert_eq!(a.message_counts, b.message_counts);
        }
        assert_eq!(indexed.topics(), linear.topics());
        assert_eq!(walk_bytes(&bytes, false).unwrap(), walk_bytes(&bytes, true).unwrap());
    }
}

#[test]
fn rgbd_source_pairs_tum_topics_by_header_stamp() {
    let m = manifest();
    let msgs = m["messages"].as_array().unwrap();
    for name in bag_names() {
        let mut src = BagRgbdSource::open(&fixtures().join(&name), &BagTopics::default(), None).unwrap();
        let cam = src.camera();
        assert_eq!((cam.fx, cam.cy, cam.depth_scale), (517.3, 255.3, 1.0), "{name}: float depth has scale 1");
        assert_eq!(src.len_hint(), Some(3));
        let mut n = 0;
        while let Some(f) = src.next_frame() {
            let f = f.unwrap();
            let rgb = msgs
                .iter()
                .find(|e| {
                    e["topic"] == "/camera/rgb/image_color"
                        && (e["stamp_ns"].as_u64().unwrap() as f64 * 1e-9 - f.timestamp).abs() < 1e-6
                })
                .unwrap();
            assert_int_eq(f.rgb.as_raw(), rgb["pixels"].as_array().unwrap(), &name);
            assert!(
                (f.depth_timestamp - f.timestamp - 0.007).abs() < 1e-6,
                "{name}: depth stamp, not record time"
            );
            let depth = msgs
                .iter()
                .find(|e| {
                    e["topic"] == "/camera/depth/image"
                        && (e["stamp_ns"].as_u64().unwrap() as f64 * 1e-9 - f.depth_timestamp).abs() < 1e-6
                })
                .unwrap();
            for (d, w) in f.depth.iter().zip(depth["pixels"].as_array().unwrap()) {
                let w = px(w) as f32;
                assert_eq!(*d, if w.is_finite() && w > 0.0 { w } else { 0.0 });
            }
            n += 1;
        }
        assert_eq!(n, 3, "{name}");
    }
    // Compressed topics and 16UC1 millimetres through the same source.
    let topics = BagTopics {
        rgb: "/compressed/png".into(),
        depth: "/compressed_depth_mm".into(),
        camera_info: Some("/camera/rgb/camera_info".into()),
    };
    let mut src = BagRgbdSource::open(&fixtures().join("images_lz4.bag"), &topics, None).unwrap();
    assert_eq!(src.camera().depth_scale, 1000.0);
    let f = src.next_frame().unwrap().unwrap();
    assert_eq!(f.timestamp, f.depth_timestamp);
    let want = msgs.iter().find(|e| e["topic"] == "/compressed_depth_mm").unwrap()["pixels"]
        .as_array()
        .unwrap()
        .clone();
    for (d, w) in f.depth.iter().zip(&want) {
        assert_eq!(*d, px(w) as f32 / 1000.0);
    }
    // Missing topics and wrong types are clear errors.
    let bad = BagTopics { rgb: "/nope".into(), ..BagTopics::default() };
    let e = BagRgbdSource::open(&fixtures().join("images_none.bag"), &bad, None).err().unwrap().to_string();
    assert!(
        e.contains("images_none.bag") && e.contains("`/nope`") && e.contains("/camera/depth/image"),
        "{e}"
    );
    let bad = BagTopics { rgb: "/camera/rgb/camera_info".into(), ..BagTopics::default() };
    let e = BagRgbdSource::open(&fixtures().join("images_none.bag"), &bad, None).err().unwrap().to_string();
    assert!(e.contains("sensor_msgs/CameraInfo"), "{e}");
    let bad = BagTopics { camera_info: None, ..BagTopics::default() };
    let e = BagRgbdSource::open(&fixtures().join("images_none.bag"), &bad, None).err().unwrap().to_string();
    assert!(e.contains("--camera"), "{e}");
}

#[test]
fn inspect_reports_a_bag() {
    let r = inspect(&fixtures().join("images_lz4_unindexed.bag"), None).unwrap();
    assert_eq!(r.format, Some(DatasetFormat::Rosbag));
    assert_eq!(r.indexed, Some(false));
    assert_eq!(r.topics.as_ref().unwrap().len(), 17);
    assert_eq!(r.compression.as_ref().unwrap().get("lz4"), Some(&r.chunks.unwrap()));
    let j = serde_json::to_value(&r).unwrap();
    assert_eq!(j["format"], "rosbag");
    assert_eq!(j["topics"][0]["type"], "sensor_msgs/Image");
    assert!(j["start"].as_f64().unwrap() < j["end"].as_f64().unwrap());
}

#[test]
fn evo_real_bags_match_rosbags() {
    let data = common::evo_data("ROS_example.bag");
    let want: Value =
        serde_json::from_str(&std::fs::read_to_string(fixtures().join("evo_bags.json")).unwrap()).unwrap();
    for (name, s) in want.as_object().unwrap() {
        let mut bag = Bag::open(&data.join(name)).unwrap();
        let topics: Vec<Value> = bag.topics().into_iter().map(|t| serde_json::to_value(t).unwrap()).collect();
        assert_eq!(Value::from(topics), s["topics"], "{name}");
        assert_eq!(bag.message_count() as u64, s["messages"].as_u64().unwrap(), "{name}");
        assert_eq!(bag.chunks().len() as u64, s["chunks"].as_u64().unwrap(), "{name}");
        assert_eq!(serde_json::to_value(bag.compression_counts()).unwrap(), s["compression"], "{name}");
        assert_eq!(bag.start_time().unwrap().as_nanos(), s["start_ns"].as_u64().unwrap(), "{name}");
        assert_eq!(bag.end_time().unwrap().as_nanos(), s["end_ns"].as_u64().unwrap(), "{name}");
        let mut n = 0usize;
        for m in bag.messages(None) {
            let m = m.unwrap();
            // Every message is stamped (PoseStamped) or a TFMessage; both start with a u32.
            assert!(m.data.len() >= 4, "{name}");
            n += 1;
        }
        assert_eq!(n as u64, s["messages"].as_u64().unwrap());
    }
    // The figures the research notes give for these files.
    let bag = Bag::open(&data.join("ROS_example.bag")).unwrap();
    assert_eq!(bag.topics().len(), 3);
    assert!(bag.topics().iter().all(|t| t.msg_type == "geometry_msgs/PoseStamped"));
    assert_eq!(bag.message_count(), 26_566);
    assert_eq!(bag.compression_counts(), BTreeMap::from([("none".to_string(), 5)]));
    let bag = Bag::open(&data.join("tf_example.bag")).unwrap();
    assert_eq!(bag.compression_counts(), BTreeMap::from([("lz4".to_string(), 1)]));
    // The linear scan agrees on the real bags too.
    let bytes = std::fs::read(data.join("ROS_example.bag")).unwrap();
    assert_eq!(walk_bytes(&bytes, true).unwrap(), walk_bytes(&bytes, false).unwrap());
}

/// Opens and reads every message; the error, if any, as text.
fn read_all(bytes: &[u8], name: &str) -> Result<usize, String> {
    let mut bag = Bag::from_bytes(bytes, Path::new(name)).map_err(|e| e.to_string())?;
    let mut n = 0;
    for m in bag.messages(None) {
        m.map_err(|e| e.to_string())?;
        n += 1;
    }
    Ok(n)
}

#[test]
fn truncated_bags_are_clear_errors() {
    for name in ["images_none.bag", "images_bz2.bag", "images_lz4_unindexed.bag", "images_none_unindexed.bag"]
    {
        let bytes = std::fs::read(fixtures().join(name)).unwrap();
        let len = bytes.len();
        if name.contains("unindexed") {
            // Cut right after the bag header: a valid unindexed bag with no chunks.
            assert_eq!(read_all(&bytes[..4109], "cut.bag"), Ok(0));
        }
        for cut in [0, 5, 13, 20, 4000, 4108, 4120, len / 2, len - 100, len - 1] {
            let e =
                read_all(&bytes[..cut], "cut.bag").expect_err(&format!("{name} cut at {cut} read as valid"));
            assert!(e.starts_with("cut.bag: "), "{name} at {cut}: {e}");
            assert!(
                e.contains("truncated") || e.contains("does not start with") || e.contains("index_pos"),
                "{name} at {cut}: {e}"
            );
        }
    }
}

#[test]
fn corrupt_chunks_and_garbage_are_clear_errors() {
    for comp in ["bz2", "lz4"] {
        let mut bytes = std::fs::read(fixtures().join(format!("images_{comp}.bag"))).unwrap();
        let chunk = 4109;
        // Overwrite the compressed stream past the chunk's header.
        for b in &mut bytes[chunk + 120..chunk + 400] {
            *b ^= 0x5a;
        }
        let e = read_all(&bytes, "bad.bag").unwrap_err();
        assert!(e.starts_with("bad.bag: ") && e.contains("offset 4109") && e.contains(comp), "{comp}: {e}");
    }
    // A huge header length must not allocate; a lying chunk size is caught.
    let mut bytes = std::fs::read(fixtures().join("images_none.bag")).unwrap();
    bytes[4109..4113].copy_from_slice(&0x7fff_fff0u32.to_le_bytes());
    let e = read_all(&bytes, "len.bag").unwrap_err();
    assert!(e.contains("len.bag") && e.contains("truncated"), "{e}");
    // Wrong magic, another version, empty file, garbage after the magic.
    let e = read_all(b"#ROSBAG V1.2\n\0\0\0\0", "old.bag").unwrap_err();
    assert!(e.contains("old.bag") && e.contains("1.2") && e.contains("not supported"), "{e}");
    let e = read_all(b"\x89PNG\r\n\x1a\n", "img.bag").unwrap_err();
    assert!(e.contains("img.bag: not a ROS1 bag"), "{e}");
    assert!(read_all(b"", "empty.bag").unwrap_err().contains("not a ROS1 bag"));
    let mut g = b"#ROSBAG V2.0\n".to_vec();
    g.extend((0..5000u32).map(|i| (i.wrapping_mul(2654435761) >> 13) as u8));
    let e = read_all(&g, "garbage.bag").unwrap_err();
    assert!(e.starts_with("garbage.bag: record at offset 13"), "{e}");
    let e = matmap_data::rosbag::Bag::open(Path::new("/nonexistent/x.bag")).err().unwrap().to_string();
    assert!(e.contains("/nonexistent/x.bag"), "{e}");
}

#[test]
fn cut_and_flipped_bags_never_panic() {
    // A small deterministic fuzz over the record parser: every 173rd cut and byte flip of an
    // lz4 and an unindexed bag either reads or fails with an error, never panics.
    for name in ["images_lz4.bag", "images_none_unindexed.bag"] {
        let bytes = std::fs::read(fixtures().join(name)).unwrap();
        for cut in (0..bytes.len()).step_by(173) {
            let _ = walk_bytes(&bytes[..cut], false);
            let _ = walk_bytes(&bytes[..cut], true);
        }
        let mut b = bytes.clone();
        for at in (0..bytes.len()).step_by(173) {
            b[at] ^= 0xff;
            let _ = walk_bytes(&b, false);
            b[at] = bytes[at];
        }
    }
}

#[test]
fn a_different_message_definition_is_refused() {
    // Same length md5 text, other value: patch the Image md5 in the CONNECTION records.
    let mut bytes = std::fs::read(fixtures().join("images_none.bag")).unwrap();
    let md5 = b"060021388200f6f0f447d0fcd9c64743";
    let mut n = 0;
    let mut i = 0;
    while i + md5.len() <= bytes.len() {
        if &bytes[i..i + md5.len()] == md5 {
            bytes[i..i + md5.len()].copy_from_slice(b"ffffffffffffffffffffffffffffffff");
            n += 1;
        }
        i += 1;
    }
    assert!(n > 0);
    let mut bag = Bag::from_bytes(&bytes, Path::new("md5.bag")).unwrap();
    let msg = bag.messages(Some(&["/camera/rgb/image_color"])).next().unwrap().unwrap();
    let e = decode_message(&msg, Path::new("md5.bag")).unwrap_err().to_string();
    assert!(
        e.contains("md5.bag") && e.contains("/camera/rgb/image_color") && e.contains("definition differs"),
        "{e}"
    );
}

#[test]
fn an_empty_indexed_bag_opens() {
    // The bag header of a bag with no connections: index_pos = end of file, counts 0.
    let mut bytes = std::fs::read(fixtures().join("images_none_unindexed.bag")).unwrap()[..4109].to_vec();
    let at = bytes.windows(10).position(|w| w == b"index_pos=").unwrap() + 10;
    bytes[at..at + 8].copy_from_slice(&4109u64.to_le_bytes());
    let cc = bytes.windows(12).position(|w| w == b"chunk_count=").unwrap() + 12;
    let nc = bytes.windows(11).position(|w| w == b"conn_count=").unwrap() + 11;
    bytes[cc..cc + 4].copy_from_slice(&0u32.to_le_bytes());
    bytes[nc..nc + 4].copy_from_slice(&0u32.to_le_bytes());
    let bag = Bag::from_bytes(&bytes, Path::new("empty.bag")).unwrap();
    assert!(bag.is_indexed());
    assert_eq!((bag.message_count(), bag.chunks().len(), bag.start_time()), (0, 0, None));
    // The same header promising one chunk is a truncated bag.
    bytes[cc..cc + 4].copy_from_slice(&1u32.to_le_bytes());
    let e = Bag::from_bytes(&bytes, Path::new("empty.bag")).err().unwrap().to_string();
    assert!(e.contains("index_pos 4109") && e.contains("truncated"), "{e}");
}
