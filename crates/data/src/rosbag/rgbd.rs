//! An [`RgbdSource`] over a bag: an RGB topic and a depth topic (Image or CompressedImage),
//! paired by header stamp with TUM's association rule (greedy, max 0.02 s), and the camera from
//! a CameraInfo topic. Defaults are the TUM RGB-D bag topics.
//!
//! Streaming: opening reads only the headers of the image messages (their stamps), one chunk
//! at a time; each frame's two images are decoded when the frame is asked for.

use std::fs::File;
use std::io::{BufReader, Read, Seek};
use std::path::Path;

use crate::associate::associate;
use crate::error::{DataError, Result};
use crate::frame::{Camera, RgbdFrame, RgbdSource};

use super::camera_info::{CAMERA_INFO_TYPE, CameraInfo};
use super::image::{COMPRESSED_IMAGE_TYPE, IMAGE_TYPE, decode_message};
use super::reader::{Bag, IndexEntry};
use super::ros1::{check_md5, read_header};

/// TUM's association window (`associate.py --max_difference`).
pub const MAX_DIFFERENCE_S: f64 = 0.02;

/// Which topics hold the RGB images, the depth images and the camera intrinsics.
#[derive(Debug, Clone, PartialEq)]
pub struct BagTopics {
    pub rgb: String,
    pub depth: String,
    /// `None`: the camera must be given.
    pub camera_info: Option<String>,
}

impl Default for BagTopics {
    /// The topics of the TUM RGB-D benchmark bags.
    fn default() -> Self {
        BagTopics {
            rgb: "/camera/rgb/image_color".into(),
            depth: "/camera/depth/image".into(),
            camera_info: Some("/camera/rgb/camera_info".into()),
        }
    }
}

/// One RGB/depth pair: the two messages and their header stamps (seconds).
#[derive(Debug, Clone, Copy)]
struct Pair {
    rgb: IndexEntry,
    rgb_stamp: f64,
    depth: IndexEntry,
    depth_stamp: f64,
}

/// RGB-D frames from a bag, in RGB stamp order.
pub struct BagRgbdSource<R = BufReader<File>> {
    bag: Bag<R>,
    camera: Camera,
    pairs: Vec<Pair>,
    next: usize,
}

impl BagRgbdSource<BufReader<File>> {
    /// Opens `path`; `camera` overrides the bag's CameraInfo.
    pub fn open(path: &Path, topics: &BagTopics, camera: Option<Camera>) -> Result<Self> {
        BagRgbdSource::new(Bag::open(path)?, topics, camera)
    }
}

impl<R: Read + Seek> BagRgbdSource<R> {
    pub fn new(mut bag: Bag<R>, topics: &BagTopics, camera: Option<Camera>) -> Result<Self> {
        let path = bag.path().to_path_buf();
        for (topic, role) in [(&topics.rgb, "RGB"), (&topics.depth, "depth")] {
            let conns = bag.connections_on(topic);
            if conns.is_empty() {
                let have: Vec<String> =
                    bag.topics().into_iter().map(|t| format!("{} ({})", t.topic, t.msg_type)).collect();
                return Err(DataError::format(
                    &path,
                    format!(
                        "no {role} topic `{topic}` in the bag (it has: {}); pass the topic",
                        have.join(", ")
                    ),
                ));
            }
            if let Some(c) =
                conns.iter().find(|c| c.msg_type != IMAGE_TYPE && c.msg_type != COMPRESSED_IMAGE_TYPE)
            {
                return Err(DataError::format(
                    &path,
                    format!(
                        "{role} topic `{topic}` carries {}, not {IMAGE_TYPE} or {COMPRESSED_IMAGE_TYPE}",
                        c.msg_type
                    ),
                ));
            }
        }
        // Header stamps of every image, in one pass over the chunks.
        let (mut rgb, mut depth) = (Vec::new(), Vec::new());
        let entries = bag.entries_on(&[&topics.rgb, &topics.depth]);
        for e in entries {
            let (topic, stamp) = bag.with_message(&e, |c, _, data| {
                let what = format!("{} on {}", c.msg_type, c.topic);
                (c.topic.clone(), read_header(data, &path, &what).map(|h| h.stamp.as_secs_f64()))
            })?;
            let stamp = stamp?;
            if topic == topics.rgb {
                rgb.push((e, stamp));
            }
            if topic == topics.depth {
                depth.push((e, stamp));
            }
        }
        let rgb_t: Vec<f64> = rgb.iter().map(|x| x.1).collect();
        let depth_t: Vec<f64> = depth.iter().map(|x| x.1).collect();
        let pairs: Vec<Pair> = associate(&rgb_t, &depth_t, 0.0, MAX_DIFFERENCE_S)
            .into_iter()
            .map(|(i, j)| Pair {
                rgb: rgb[i].0,
                rgb_stamp: rgb[i].1,
                depth: depth[j].0,
                depth_stamp: depth[j].1,
            })
            .collect();
        let camera = match camera {
            Some(c) => c,
            None => Self::camera_from_bag(&mut bag, topics, depth.first().map(|d| d.0))?,
        };
        Ok(BagRgbdSource { bag, camera, pairs, next: 0 })
    }

    /// The first CameraInfo on the camera-info topic; the depth scale follows the depth
    /// encoding of the first depth image (1000 for millimetres, 1 for metres).
    fn camera_from_bag(
        bag: &mut Bag<R>,
        topics: &BagTopics,
        first_depth: Option<IndexEntry>,
    ) -> Result<Camera> {
        let path = bag.path().to_path_buf();
        let Some(topic) = &topics.camera_info else {
            return Err(DataError::format(&path, "no camera-info topic given and no camera: pass --camera"));
        };
        if let Some(c) = bag.connections_on(topic).iter().find(|c| c.msg_type != CAMERA_INFO_TYPE) {
            return Err(DataError::format(
                &path,
                format!("camera-info topic `{topic}` carries {}, not {CAMERA_INFO_TYPE}", c.msg_type),
            ));
        }
        let Some(entry) = bag.entries_on(&[topic]).first().copied() else {
            return Err(DataError::format(
                &path,
                format!("no CameraInfo message on `{topic}`: pass --camera-info-topic or --camera"),
            ));
        };
        let m = bag.read(&entry)?;
        check_md5(&m.connection, &path)?;
        let info = CameraInfo::decode(&m.data, &path, &format!("{CAMERA_INFO_TYPE} on {topic}"))?;
        let scale = match first_depth {
            Some(e) => {
                let m = bag.read(&e)?;
                decode_message(&m, &path)?.depth_scale().unwrap_or(1000.0)
            }
            None => 1000.0,
        };
        info.to_camera(scale, &path)
    }

    pub fn bag(&self) -> &Bag<R> {
        &self.bag
    }

    fn frame(&mut self, p: Pair) -> Result<RgbdFrame> {
        let path = self.bag.path().to_path_buf();
        let rgb_msg = self.bag.read(&p.rgb)?;
        let rgb = decode_message(&rgb_msg, &path)?;
        let depth_msg = self.bag.read(&p.depth)?;
        let depth = decode_message(&depth_msg, &path)?;
        if (rgb.width, rgb.height) != (depth.width, depth.height) {
            return Err(DataError::format(
                &path,
                format!(
                    "RGB {}x{} at {:.6} and depth {}x{} at {:.6} differ in size",
                    rgb.width, rgb.height, p.rgb_stamp, depth.width, depth.height, p.depth_stamp
                ),
            ));
        }
        if (rgb.width, rgb.height) != (self.camera.width, self.camera.height) {
            return Err(DataError::format(
                &path,
                format!(
                    "images are {}x{} but the camera is {}x{}",
                    rgb.width, rgb.height, self.camera.width, self.camera.height
                ),
            ));
        }
        Ok(RgbdFrame {
            timestamp: p.rgb_stamp,
            depth_timestamp: p.depth_stamp,
            rgb: rgb.to_rgb(&path)?,
            depth: depth.to_depth_m(&path)?,
        })
    }
}

impl<R: Read + Seek> RgbdSource for BagRgbdSource<R> {
    fn camera(&self) -> Camera {
        self.camera
    }
    fn len_hint(&self) -> Option<usize> {
        Some(self.pairs.len())
    }
    fn next_frame(&mut self) -> Option<Result<RgbdFrame>> {
        let p = *self.pairs.get(self.next)?;
        self.next += 1;
        Some(self.frame(p))
    }
}
