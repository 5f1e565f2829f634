//! The primitives a ROS message decoder reads, independent of the serialization: ROS 1's packed
//! little-endian layout ([`Ros1Reader`](super::ros1::Ros1Reader)) or ROS 2's CDR
//! ([`CdrReader`](super::cdr::CdrReader)). The message decoders (images, camera info, poses,
//! transforms) are written once against this trait.

use std::fmt::Display;

use crate::error::DataError;

use super::ros1::RosHeader;

/// A cursor over one serialized message; every error names the bag, the message and the field.
pub trait Wire<'a> {
    /// An error about this message.
    fn err(&self, message: impl Display) -> DataError;
    fn u8(&mut self, field: &str) -> Result<u8, DataError>;
    fn u32(&mut self, field: &str) -> Result<u32, DataError>;
    fn f64(&mut self, field: &str) -> Result<f64, DataError>;
    /// A `uint8[]`, borrowed from the message.
    fn byte_array(&mut self, field: &str) -> Result<&'a [u8], DataError>;
    fn string(&mut self, field: &str) -> Result<String, DataError>;
    /// A `float64[]` (dynamic length).
    fn f64_array(&mut self, field: &str) -> Result<Vec<f64>, DataError>;
    /// The element count of a dynamic array of messages, checked against what remains: each
    /// element takes at least `min_bytes`.
    fn sequence_len(&mut self, field: &str, min_bytes: usize) -> Result<usize, DataError>;
    /// `std_msgs/Header` (ROS 1: seq, stamp, frame_id; ROS 2: stamp, frame_id, seq 0).
    fn header(&mut self) -> Result<RosHeader, DataError>;

    /// A `float64[N]` (fixed length, no count).
    fn f64_fixed<const N: usize>(&mut self, field: &str) -> Result<[f64; N], DataError> {
        let mut a = [0.0; N];
        for v in a.iter_mut() {
            *v = self.f64(field)?;
        }
        Ok(a)
    }
}

/// The ROS 1 spelling of a message type (`sensor_msgs/Image`): ROS 2 names it
/// `sensor_msgs/msg/Image`, and matmap compares types in the ROS 1 spelling.
pub fn ros1_type_name(msg_type: &str) -> String {
    msg_type.replacen("/msg/", "/", 1)
}
