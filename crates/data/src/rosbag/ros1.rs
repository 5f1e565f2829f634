//! ROS1 message serialization: little-endian, no padding; `string` and dynamic arrays are a
//! u32 length then the elements, fixed arrays the elements only; `time` is (u32 sec, u32 nsec);
//! `std_msgs/Header` is (u32 seq, time stamp, string frame_id).

use std::path::Path;

use crate::error::DataError;

use super::reader::Connection;
use super::record::Time;

/// MD5 sums of the message definitions this module decodes (ROS1 noetic; verified against
/// rosbags and real bags).
pub const KNOWN_MD5: [(&str, &str); 3] = [
    ("sensor_msgs/Image", "060021388200f6f0f447d0fcd9c64743"),
    ("sensor_msgs/CompressedImage", "8f7a12909da2c9d3332d540a0977563f"),
    ("sensor_msgs/CameraInfo", "c9a58c1b0b154e0e6da7578cb991d214"),
];

/// A connection whose type is one of [`KNOWN_MD5`] but whose md5sum differs was recorded
/// with another definition of that type: decoding it with this layout would give garbage, so
/// it is an error. An empty or `*` md5sum (wildcard) is accepted.
pub fn check_md5(conn: &Connection, origin: &Path) -> Result<(), DataError> {
    let Some((_, want)) = KNOWN_MD5.iter().find(|(t, _)| *t == conn.msg_type) else { return Ok(()) };
    if conn.md5sum.is_empty() || conn.md5sum == "*" || conn.md5sum == *want {
        Ok(())
    } else {
        Err(DataError::format(
            origin,
            format!(
                "topic {} has type {} with md5sum {}, not the standard {want}: its message definition differs",
                conn.topic, conn.msg_type, conn.md5sum
            ),
        ))
    }
}

/// A cursor over one serialized message; errors name the bag, topic and field.
pub struct Ros1Reader<'a> {
    data: &'a [u8],
    pos: usize,
    origin: &'a Path,
    what: &'a str,
}

impl<'a> Ros1Reader<'a> {
    /// `origin` is the bag, `what` says which message (e.g. "sensor_msgs/Image on /camera/rgb").
    pub fn new(data: &'a [u8], origin: &'a Path, what: &'a str) -> Self {
        Ros1Reader { data, pos: 0, origin, what }
    }

    pub fn err(&self, message: impl std::fmt::Display) -> DataError {
        DataError::format(self.origin, format!("{}: {message}", self.what))
    }

    pub fn remaining(&self) -> usize {
        self.data.len() - self.pos
    }

    pub fn bytes(&mut self, n: usize, field: &str) -> Result<&'a [u8], DataError> {
        if n > self.remaining() {
            return Err(self.err(format!(
                "message cut short reading `{field}` ({n} bytes needed at byte {}, {} left)",
                self.pos,
                self.remaining()
            )));
        }
        let s = &self.data[self.pos..self.pos + n];
        self.pos += n;
        Ok(s)
    }

    fn array<const N: usize>(&mut self, field: &str) -> Result<[u8; N], DataError> {
        let b = self.bytes(N, field)?;
        let mut a = [0u8; N];
        a.copy_from_slice(b);
        Ok(a)
    }

    pub fn u8(&mut self, field: &str) -> Result<u8, DataError> {
        Ok(self.array::<1>(field)?[0])
    }
    pub fn u32(&mut self, field: &str) -> Result<u32, DataError> {
        Ok(u32::from_le_bytes(self.array(field)?))
    }
    pub fn i32(&mut self, field: &str) -> Result<i32, DataError> {
        Ok(i32::from_le_bytes(self.array(field)?))
    }
    pub fn f32(&mut self, field: &str) -> Result<f32, DataError> {
        Ok(f32::from_le_bytes(self.array(field)?))
    }
    pub fn f64(&mut self, field: &str) -> Result<f64, DataError> {
        Ok(f64::from_le_bytes(self.array(field)?))
    }
    pub fn time(&mut self, field: &str) -> Result<Time, DataError> {
        Ok(Time::from_le_bytes(self.array(field)?))
    }

    /// A `uint8[]`: u32 count then the bytes; the count is checked against what remains
    /// before anything is allocated.
    pub fn byte_array(&mut self, field: &str) -> Result<&'a [u8], DataError> {
        let n = self.u32(field)? as usize;
        self.bytes(n, field)
    }

    pub fn string(&mut self, field: &str) -> Result<String, DataError> {
        let b = self.byte_array(field)?;
        String::from_utf8(b.to_vec()).map_err(|_| self.err(format!("`{field}` is not UTF-8")))
    }

    /// A `float64[]` (dynamic length).
    pub fn f64_array(&mut self, field: &str) -> Result<Vec<f64>, DataError> {
        let n = self.u32(field)? as usize;
        if n > self.remaining() / 8 {
            return Err(self.err(format!("`{field}` claims {n} float64 values, more than the message holds")));
        }
        (0..n).map(|_| self.f64(field)).collect()
    }

    pub fn header(&mut self) -> Result<RosHeader, DataError> {
        Ok(RosHeader {
            seq: self.u32("header.seq")?,
            stamp: self.time("header.stamp")?,
            frame_id: self.string("header.frame_id")?,
        })
    }
}

impl<'a> super::wire::Wire<'a> for Ros1Reader<'a> {
    fn err(&self, message: impl std::fmt::Display) -> DataError {
        Ros1Reader::err(self, message)
    }
    fn u8(&mut self, field: &str) -> Result<u8, DataError> {
        Ros1Reader::u8(self, field)
    }
    fn u32(&mut self, field: &str) -> Result<u32, DataError> {
        Ros1Reader::u32(self, field)
    }
    fn f64(&mut self, field: &str) -> Result<f64, DataError> {
        Ros1Reader::f64(self, field)
    }
    fn byte_array(&mut self, field: &str) -> Result<&'a [u8], DataError> {
        Ros1Reader::byte_array(self, field)
    }
    fn string(&mut self, field: &str) -> Result<String, DataError> {
        Ros1Reader::string(self, field)
    }
    fn f64_array(&mut self, field: &str) -> Result<Vec<f64>, DataError> {
        Ros1Reader::f64_array(self, field)
    }
    fn sequence_len(&mut self, field: &str, min_bytes: usize) -> Result<usize, DataError> {
        let n = Ros1Reader::u32(self, field)? as usize;
        if n > self.remaining() / min_bytes.max(1) {
            return Err(self.err(format!("`{field}` claims {n} elements, more than the message holds")));
        }
        Ok(n)
    }
    fn header(&mut self) -> Result<RosHeader, DataError> {
        Ros1Reader::header(self)
    }
}

/// `std_msgs/Header`. `stamp` is the sensor time, which is what pairing and trajectories use
/// (the record time is when the recorder received the message).
#[derive(Debug, Clone, PartialEq)]
pub struct RosHeader {
    pub seq: u32,
    pub stamp: Time,
    pub frame_id: String,
}

/// Reads only the leading `std_msgs/Header` of a stamped message (Image, CompressedImage,
/// CameraInfo, PoseStamped…), without decoding the rest.
pub fn read_header(data: &[u8], origin: &Path, what: &str) -> Result<RosHeader, DataError> {
    Ros1Reader::new(data, origin, what).header()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reads_header_and_bounds_lengths() {
        // seq 0, stamp (1311868164, 5000), frame_id "cam" (the research notes' test vector).
        let mut m = vec![0, 0, 0, 0, 0x04, 0x85, 0x31, 0x4e, 0x88, 0x13, 0, 0, 3, 0, 0, 0];
        m.extend_from_slice(b"cam");
        let h = read_header(&m, Path::new("t.bag"), "Image on /x").unwrap();
        assert_eq!(
            h,
            RosHeader { seq: 0, stamp: Time { sec: 1311868164, nsec: 5000 }, frame_id: "cam".into() }
        );
        m.extend_from_slice(&u32::MAX.to_le_bytes());
        let mut r = Ros1Reader::new(&m, Path::new("t.bag"), "Image on /x");
        r.header().unwrap();
        let e = r.byte_array("data").unwrap_err().to_string();
        assert!(e.contains("t.bag") && e.contains("Image on /x") && e.contains("`data`"), "{e}");
        let e = read_header(&m[..10], Path::new("t.bag"), "m").unwrap_err().to_string();
        assert!(e.contains("cut short"), "{e}");
    }
}
