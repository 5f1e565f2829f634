//! ROS 2 message serialization, OMG CDR as rosbag2 stores it: a 4-byte encapsulation header
//! (`00 00` big-endian, `00 01` little-endian, then two option bytes), then the fields, each
//! primitive aligned to its own size counted from the end of that header. `string` is a u32
//! length that counts a trailing NUL, then the bytes and the NUL; sequences are a u32 count then
//! the elements; `builtin_interfaces/Time` is (i32 sec, u32 nanosec); `std_msgs/Header` is
//! (stamp, frame_id) with no seq.

use std::path::Path;

use crate::error::DataError;

use super::record::Time;
use super::ros1::RosHeader;
use super::wire::Wire;

/// A cursor over one CDR message.
pub struct CdrReader<'a> {
    /// The message after its encapsulation header (alignment counts from here).
    data: &'a [u8],
    pos: usize,
    little: bool,
    origin: &'a Path,
    what: &'a str,
}

impl<'a> CdrReader<'a> {
    /// Reads the encapsulation header; `origin` is the bag and `what` names the message.
    pub fn new(data: &'a [u8], origin: &'a Path, what: &'a str) -> Result<Self, DataError> {
        let err = |m: String| DataError::format(origin, format!("{what}: {m}"));
        if data.len() < 4 {
            return Err(err(format!("{} bytes, too short for a CDR encapsulation header", data.len())));
        }
        let little = match (data[0], data[1]) {
            (0, 0) => false,
            (0, 1) => true,
            (0, 2) | (0, 3) => {
                return Err(err("parameter-list CDR (PL_CDR) is not supported, only plain CDR".into()));
            }
            (a, b) => return Err(err(format!("unknown CDR encapsulation {a:#04x} {b:#04x}"))),
        };
        Ok(CdrReader { data: &data[4..], pos: 0, little, origin, what })
    }

    pub fn remaining(&self) -> usize {
        self.data.len().saturating_sub(self.pos)
    }

    fn align(&mut self, n: usize) {
        self.pos = self.pos.div_ceil(n) * n;
    }

    fn bytes(&mut self, n: usize, field: &str) -> Result<&'a [u8], DataError> {
        if n > self.remaining() {
            return Err(self.err(format!(
                "message cut short reading `{field}` ({n} bytes needed at byte {}, {} left)",
                self.pos + 4,
                self.remaining()
            )));
        }
        let s = &self.data[self.pos..self.pos + n];
        self.pos += n;
        Ok(s)
    }

    fn array<const N: usize>(&mut self, field: &str) -> Result<[u8; N], DataError> {
        self.align(N);
        let b = self.bytes(N, field)?;
        let mut a = [0u8; N];
        a.copy_from_slice(b);
        if !self.little {
            a.reverse();
        }
        Ok(a)
    }

    pub fn i32(&mut self, field: &str) -> Result<i32, DataError> {
        Ok(i32::from_le_bytes(self.array(field)?))
    }
}

impl<'a> Wire<'a> for CdrReader<'a> {
    fn err(&self, message: impl std::fmt::Display) -> DataError {
        DataError::format(self.origin, format!("{}: {message}", self.what))
    }
    fn u8(&mut self, field: &str) -> Result<u8, DataError> {
        Ok(self.array::<1>(field)?[0])
    }
    fn u32(&mut self, field: &str) -> Result<u32, DataError> {
        Ok(u32::from_le_bytes(self.array(field)?))
    }
    fn f64(&mut self, field: &str) -> Result<f64, DataError> {
        Ok(f64::from_le_bytes(self.array(field)?))
    }
    fn byte_array(&mut self, field: &str) -> Result<&'a [u8], DataError> {
        let n = self.u32(field)? as usize;
        self.bytes(n, field)
    }
    fn string(&mut self, field: &str) -> Result<String, DataError> {
        let b = self.byte_array(field)?;
        // The length counts the NUL; writers put at least the NUL even for "".
        let b = match b.split_last() {
            Some((0, s)) => s,
            Some(_) => return Err(self.err(format!("`{field}` is not NUL-terminated"))),
            None => b,
        };
        String::from_utf8(b.to_vec()).map_err(|_| self.err(format!("`{field}` is not UTF-8")))
    }
    fn f64_array(&mut self, field: &str) -> Result<Vec<f64>, DataError> {
        let n = self.u32(field)? as usize;
        if n > self.remaining() / 8 {
            return Err(self.err(format!("`{field}` claims {n} float64 values, more than the message holds")));
        }
        (0..n).map(|_| self.f64(field)).collect()
    }
    fn sequence_len(&mut self, field: &str, min_bytes: usize) -> Result<usize, DataError> {
        let n = self.u32(field)? as usize;
        if n > self.remaining() / min_bytes.max(1) {
            return Err(self.err(format!("`{field}` claims {n} elements, more than the message holds")));
        }
        Ok(n)
    }
    fn header(&mut self) -> Result<RosHeader, DataError> {
        let sec = self.i32("header.stamp.sec")?;
        let nsec = self.u32("header.stamp.nanosec")?;
        if sec < 0 || nsec >= 1_000_000_000 {
            return Err(self.err(format!("header stamp ({sec} s, {nsec} ns) is negative or not normalised")));
        }
        let frame_id = self.string("header.frame_id")?;
        Ok(RosHeader { seq: 0, stamp: Time { sec: sec as u32, nsec }, frame_id })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn aligns_from_the_end_of_the_encapsulation_header_in_both_byte_orders() {
        // Header {stamp (5, 7), frame_id "ab"} then a float64: the string ends at byte 15 of
        // the payload (after the 4-byte header), so the float starts at 16 after 1 padding byte.
        let mut le = vec![0, 1, 0, 0];
        le.extend(5i32.to_le_bytes());
        le.extend(7u32.to_le_bytes());
        le.extend(3u32.to_le_bytes());
        le.extend(b"ab\0");
        le.push(0xEE);
        le.extend(1.5f64.to_le_bytes());
        let mut be = vec![0, 0, 0, 0];
        be.extend(5i32.to_be_bytes());
        be.extend(7u32.to_be_bytes());
        be.extend(3u32.to_be_bytes());
        be.extend(b"ab\0");
        be.push(0xEE);
        be.extend(1.5f64.to_be_bytes());
        for m in [le, be] {
            let mut r = CdrReader::new(&m, Path::new("b.mcap"), "Pose on /p").unwrap();
            let h = r.header().unwrap();
            assert_eq!(h, RosHeader { seq: 0, stamp: Time { sec: 5, nsec: 7 }, frame_id: "ab".into() });
            assert_eq!(r.f64("x").unwrap(), 1.5);
            assert_eq!(r.remaining(), 0);
        }
    }

    #[test]
    fn bad_messages_are_errors_naming_bag_message_and_field() {
        let o = Path::new("b.db3");
        let e = CdrReader::new(&[0, 1], o, "Image on /c").err().unwrap().to_string();
        assert!(e.contains("b.db3") && e.contains("/c") && e.contains("too short"), "{e}");
        let e = CdrReader::new(&[0, 3, 0, 0], o, "m").err().unwrap().to_string();
        assert!(e.contains("PL_CDR"), "{e}");
        let mut m = vec![0, 1, 0, 0];
        m.extend(u32::MAX.to_le_bytes());
        let mut r = CdrReader::new(&m, o, "Image on /c").unwrap();
        let e = r.byte_array("data").unwrap_err().to_string();
        assert!(e.contains("cut short") && e.contains("`data`"), "{e}");
        let mut r = CdrReader::new(&m, o, "TF on /tf").unwrap();
        let e = r.sequence_len("transforms", 64).unwrap_err().to_string();
        assert!(e.contains("claims"), "{e}");
        let mut m = vec![0, 1, 0, 0];
        m.extend(2u32.to_le_bytes());
        m.extend(b"ab");
        let e = CdrReader::new(&m, o, "m").unwrap().string("format").unwrap_err().to_string();
        assert!(e.contains("NUL"), "{e}");
    }
}
