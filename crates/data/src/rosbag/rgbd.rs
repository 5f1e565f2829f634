//! An [`RgbdSource`] over a bag (ROS 1 or ROS 2): an RGB topic and a depth topic (Image or CompressedImage),
//! paired by header stamp with TUM's association rule (greedy, max 0.02 s), and the camera from
//! a CameraInfo topic. Defaults are the TUM RGB-D bag topics.
//!
//! Streaming: opening reads only the headers of the image messages (their stamps), one chunk
//! at a time; each frame's two images are decoded when the frame is asked for.

use std::fs::File;
use std::io::BufReader;
use std::path::Path;

use crate::associate::associate;
use crate::error::{DataError, Result};
use crate::frame::{Camera, RgbdFrame, RgbdSource};

use super::camera_info::CAMERA_INFO_TYPE;
use super::cdr::CdrReader;
use super::image::{COMPRESSED_IMAGE_TYPE, IMAGE_TYPE};
use super::reader::Bag;
use super::ros1::read_header;
use super::store::{MessageStore, Serialization};
use super::wire::Wire;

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
struct Pair<E> {
    rgb: E,
    rgb_stamp: f64,
    depth: E,
    depth_stamp: f64,
}

/// RGB-D frames from a bag of any container ([`MessageStore`]), in RGB stamp order.
pub struct RgbdBag<S: MessageStore> {
    bag: S,
    topics: BagTopics,
    camera: Camera,
    pairs: Vec<Pair<S::Entry>>,
    next: usize,
}

/// RGB-D frames from a ROS 1 bag.
pub type BagRgbdSource<R = BufReader<File>> = RgbdBag<Bag<R>>;

impl RgbdBag<Bag<BufReader<File>>> {
    /// Opens the ROS 1 bag at `path`; `camera` overrides the bag's CameraInfo.
    pub fn open(path: &Path, topics: &BagTopics, camera: Option<Camera>) -> Result<Self> {
        RgbdBag::new(Bag::open(path)?, topics, camera)
    }
}

impl<S: MessageStore> RgbdBag<S> {
    pub fn new(mut bag: S, topics: &BagTopics, camera: Option<Camera>) -> Result<Self> {
        for (topic, role) in [(&topics.rgb, "RGB"), (&topics.depth, "depth")] {
            bag.require_topic(role, topic, &[IMAGE_TYPE, COMPRESSED_IMAGE_TYPE])?;
        }
        // Header stamps of every image, in one pass over the bag.
        let (mut rgb, mut depth) = (Vec::new(), Vec::new());
        let ser = bag.serialization();
        let origin = bag.origin().to_path_buf();
        for (e, topic) in bag.entries(&[&topics.rgb, &topics.depth]) {
            let what = format!("image on {topic}");
            let stamp = bag.with_data(&e, |data| header_stamp(ser, data, &origin, &what))??;
            if topic == topics.rgb {
                rgb.push((e, stamp));
            }
            if topic == topics.depth {
                depth.push((e, stamp));
            }
        }
        let rgb_t: Vec<f64> = rgb.iter().map(|x| x.1).collect();
        let depth_t: Vec<f64> = depth.iter().map(|x| x.1).collect();
        let pairs: Vec<Pair<S::Entry>> = associate(&rgb_t, &depth_t, 0.0, MAX_DIFFERENCE_S)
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
            None => camera_from_bag(&mut bag, topics, depth.first().map(|d| d.0))?,
        };
        Ok(RgbdBag { bag, topics: topics.clone(), camera, pairs, next: 0 })
    }

    pub fn bag(&self) -> &S {
        &self.bag
    }

    fn frame(&mut self, p: Pair<S::Entry>) -> Result<RgbdFrame> {
        let path = self.bag.origin().to_path_buf();
        let rgb = self.bag.image(&p.rgb, &self.topics.rgb)?;
        let depth = self.bag.image(&p.depth, &self.topics.depth)?;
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

/// The header stamp (seconds) of a stamped message, read without decoding the rest.
pub(crate) fn header_stamp(ser: Serialization, data: &[u8], origin: &Path, what: &str) -> Result<f64> {
    let h = match ser {
        Serialization::Ros1 => read_header(data, origin, what)?,
        Serialization::Cdr => CdrReader::new(data, origin, what)?.header()?,
    };
    Ok(h.stamp.as_secs_f64())
}

/// The first CameraInfo on the camera-info topic; the depth scale follows the depth encoding
/// of the first depth image (1000 for millimetres, 1 for metres).
fn camera_from_bag<S: MessageStore>(
    bag: &mut S,
    topics: &BagTopics,
    first_depth: Option<S::Entry>,
) -> Result<Camera> {
    let path = bag.origin().to_path_buf();
    let Some(topic) = &topics.camera_info else {
        return Err(DataError::format(&path, "no camera-info topic given and no camera: pass --camera"));
    };
    if let Some(t) = bag.types_on(topic).iter().find(|t| t.as_str() != CAMERA_INFO_TYPE) {
        return Err(DataError::format(
            &path,
            format!("camera-info topic `{topic}` carries {t}, not {CAMERA_INFO_TYPE}"),
        ));
    }
    bag.check_definitions(topic)?;
    let Some((entry, _)) = bag.entries(&[topic]).first().cloned() else {
        return Err(DataError::format(
            &path,
            format!("no CameraInfo message on `{topic}`: pass --camera-info-topic or --camera"),
        ));
    };
    let info = bag.camera_info(&entry, topic)?;
    let scale = match first_depth {
        Some(e) => bag.image(&e, &topics.depth)?.depth_scale().unwrap_or(1000.0),
        None => 1000.0,
    };
    info.to_camera(scale, &path)
}

impl<S: MessageStore> RgbdSource for RgbdBag<S> {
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
