//! ROS1 bag v2.0 reading (docs/datasets.md): a streaming record reader over any `Read + Seek` source,
//! chunk decompression (`none`, `bz2`, `lz4` frame), the index or a linear scan for unindexed
//! bags, ROS1 message decoding (`sensor_msgs/Image`, `CompressedImage`, `CameraInfo`), and an
//! [`RgbdSource`](crate::frame::RgbdSource) that pairs RGB and depth topics by header stamp.
//!
//! Memory stays bounded by the largest chunk: opening reads the index only (or scans one chunk
//! at a time), messages are read on demand, and every length read from the file is checked
//! against what remains before anything is allocated.

pub mod camera_info;
pub mod cdr;
pub mod chunk;
pub mod image;
mod index;
pub mod poses;
pub mod reader;
pub mod record;
pub mod rgbd;
pub mod ros1;
pub mod rvl;
pub mod store;
pub mod wire;

pub use camera_info::CameraInfo;
pub use chunk::Compression;
pub use image::{Pixels, RosImage, decode_compressed, decode_image, decode_message};
pub use reader::{Bag, BagMessage, ChunkInfo, Connection, IndexEntry, Messages, WalkSummary, walk_bytes};
pub use record::Time;
pub use rgbd::{BagRgbdSource, BagTopics, RgbdBag};
pub use store::{MessageStore, Serialization};

use std::path::Path;

use crate::error::Result;
use crate::inspect::{DatasetFormat, InspectReport};

/// `matmap data inspect` of a bag: topics with type and message count, chunk count,
/// compression kinds, record-time span, and whether it was read through its index.
pub fn inspect(path: &Path) -> Result<InspectReport> {
    let bag = Bag::open(path)?;
    let mut r = InspectReport::new(DatasetFormat::Rosbag, path);
    r.topics = Some(bag.topics());
    r.chunks = Some(bag.chunks().len());
    r.compression = Some(bag.compression_counts());
    r.start = bag.start_time().map(Time::as_secs_f64);
    r.end = bag.end_time().map(Time::as_secs_f64);
    r.indexed = Some(bag.is_indexed());
    Ok(r)
}
