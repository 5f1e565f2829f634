//! What the RGB-D source and the pose reader need from a bag, whatever its container: ROS 1
//! bags ([`Bag`]) and ROS 2 bags ([`Bag2`](crate::rosbag2::Bag2), MCAP or SQLite storage).
//! Types are compared in the ROS 1 spelling (`sensor_msgs/Image`).

use std::io::{Read, Seek};
use std::path::Path;

use crate::error::{DataError, Result};
use crate::inspect::TopicInfo;

use super::camera_info::CameraInfo;
use super::image::{
    COMPRESSED_IMAGE_TYPE, IMAGE_TYPE, RosImage, decode_compressed, decode_compressed_cdr, decode_image,
    decode_image_cdr,
};
use super::reader::{Bag, IndexEntry};
use super::ros1::check_md5;

/// How a container serializes its messages.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Serialization {
    /// ROS 1: packed little-endian.
    Ros1,
    /// ROS 2: CDR (`cdr` in rosbag2 metadata).
    Cdr,
}

/// A bag: topics and random access to its messages.
pub trait MessageStore {
    /// Where one message lies (cheap to copy; the bytes are read on demand).
    type Entry: Copy;
    /// The bag's path, which every error names.
    fn origin(&self) -> &Path;
    fn serialization(&self) -> Serialization;
    /// Topics with their ROS 1-spelled types and message counts, sorted by topic.
    fn topic_list(&self) -> Vec<TopicInfo>;
    /// The messages on `topics`, in log-time order, each with its topic.
    fn entries(&self, topics: &[&str]) -> Vec<(Self::Entry, String)>;
    /// Runs `f` on the serialized bytes of a message.
    fn with_data<T>(&mut self, entry: &Self::Entry, f: impl FnOnce(&[u8]) -> T) -> Result<T>;
    /// Checks that the message definitions on `topic` are the ones matmap decodes (ROS 1's
    /// md5sums; ROS 2 bags name types only).
    fn check_definitions(&self, topic: &str) -> Result<()>;

    /// The types on `topic` (empty when the bag has no such topic).
    fn types_on(&self, topic: &str) -> Vec<String> {
        self.topic_list().into_iter().filter(|t| t.topic == topic).map(|t| t.msg_type).collect()
    }

    /// The error of a missing topic, listing what the bag has.
    fn missing_topic(&self, role: &str, topic: &str) -> DataError {
        let have: Vec<String> =
            self.topic_list().into_iter().map(|t| format!("{} ({})", t.topic, t.msg_type)).collect();
        DataError::format(
            self.origin(),
            format!("no {role} topic `{topic}` in the bag (it has: {}); pass the topic", have.join(", ")),
        )
    }

    /// Checks that `topic` exists and carries one of `types` only.
    fn require_topic(&self, role: &str, topic: &str, types: &[&str]) -> Result<()> {
        let on = self.types_on(topic);
        if on.is_empty() {
            return Err(self.missing_topic(role, topic));
        }
        if let Some(t) = on.iter().find(|t| !types.contains(&t.as_str())) {
            return Err(DataError::format(
                self.origin(),
                format!("{role} topic `{topic}` carries {t}, not {}", types.join(" or ")),
            ));
        }
        self.check_definitions(topic)
    }

    /// Decodes an image message (`Image` or `CompressedImage`) on `topic`.
    fn image(&mut self, entry: &Self::Entry, topic: &str) -> Result<RosImage> {
        let types = self.types_on(topic);
        let compressed = types.iter().any(|t| t == COMPRESSED_IMAGE_TYPE);
        let ty = if compressed { COMPRESSED_IMAGE_TYPE } else { IMAGE_TYPE };
        let ser = self.serialization();
        let origin = self.origin().to_path_buf();
        let what = format!("{ty} on {topic}");
        self.with_data(entry, |data| match (ser, compressed) {
            (Serialization::Ros1, false) => decode_image(data, &origin, &what),
            (Serialization::Ros1, true) => decode_compressed(data, &origin, &what),
            (Serialization::Cdr, false) => decode_image_cdr(data, &origin, &what),
            (Serialization::Cdr, true) => decode_compressed_cdr(data, &origin, &what),
        })?
    }

    /// Decodes a CameraInfo message on `topic`.
    fn camera_info(&mut self, entry: &Self::Entry, topic: &str) -> Result<CameraInfo> {
        let ser = self.serialization();
        let origin = self.origin().to_path_buf();
        let what = format!("{} on {topic}", super::camera_info::CAMERA_INFO_TYPE);
        self.with_data(entry, |data| match ser {
            Serialization::Ros1 => CameraInfo::decode(data, &origin, &what),
            Serialization::Cdr => CameraInfo::decode_cdr(data, &origin, &what),
        })?
    }
}

impl<R: Read + Seek> MessageStore for Bag<R> {
    type Entry = IndexEntry;
    fn origin(&self) -> &Path {
        self.path()
    }
    fn serialization(&self) -> Serialization {
        Serialization::Ros1
    }
    fn topic_list(&self) -> Vec<TopicInfo> {
        self.topics()
    }
    fn entries(&self, topics: &[&str]) -> Vec<(IndexEntry, String)> {
        self.entries_on(topics)
            .into_iter()
            .map(|e| {
                let topic = self.connection(e.conn).map(|c| c.topic.clone()).unwrap_or_default();
                (e, topic)
            })
            .collect()
    }
    fn with_data<T>(&mut self, entry: &IndexEntry, f: impl FnOnce(&[u8]) -> T) -> Result<T> {
        self.with_message(entry, |_, _, data| f(data))
    }
    fn check_definitions(&self, topic: &str) -> Result<()> {
        for c in self.connections_on(topic) {
            check_md5(&c, self.path())?;
        }
        Ok(())
    }
}
