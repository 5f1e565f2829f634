//! ROS1 bag v2.0 records: `<u32 header_len><header><u32 data_len><data>`, little-endian, where
//! the header is a run of `<u32 field_len><name>=<value>` fields (ROS `FORMATS`, wiki
//! Bags/Format/2.0). Values are binary: u32/u64 little-endian, time =
//! u32 sec + u32 nsec.

use std::fmt;
use std::path::Path;

use crate::error::DataError;

/// Record kinds of bag format 2.0 (the `op` header field). 0x01 (MSG_DEF) belongs to v1.2.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Op {
    MessageData,
    BagHeader,
    IndexData,
    Chunk,
    ChunkInfo,
    Connection,
}

impl Op {
    pub fn from_byte(b: u8) -> Option<Op> {
        Some(match b {
            0x02 => Op::MessageData,
            0x03 => Op::BagHeader,
            0x04 => Op::IndexData,
            0x05 => Op::Chunk,
            0x06 => Op::ChunkInfo,
            0x07 => Op::Connection,
            _ => return None,
        })
    }
    pub fn name(self) -> &'static str {
        match self {
            Op::MessageData => "MESSAGE_DATA",
            Op::BagHeader => "BAG_HEADER",
            Op::IndexData => "INDEX_DATA",
            Op::Chunk => "CHUNK",
            Op::ChunkInfo => "CHUNK_INFO",
            Op::Connection => "CONNECTION",
        }
    }
}

/// A ROS time: seconds and nanoseconds since the epoch, as the bag stores it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Default)]
pub struct Time {
    pub sec: u32,
    pub nsec: u32,
}

impl Time {
    pub fn from_le_bytes(b: [u8; 8]) -> Time {
        Time {
            sec: u32::from_le_bytes([b[0], b[1], b[2], b[3]]),
            nsec: u32::from_le_bytes([b[4], b[5], b[6], b[7]]),
        }
    }
    /// Nanoseconds since the epoch (no overflow: at most 2^32·10^9 + 2^32 < 2^64).
    pub fn as_nanos(self) -> u64 {
        self.sec as u64 * 1_000_000_000 + self.nsec as u64
    }
    pub fn as_secs_f64(self) -> f64 {
        self.sec as f64 + self.nsec as f64 * 1e-9
    }
}

impl fmt::Display for Time {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}.{:09}", self.sec, self.nsec)
    }
}

/// Where a record lives, for error messages: the bag file, and the byte offset of the record
/// in the file or inside the uncompressed data of the chunk at `chunk`.
#[derive(Debug, Clone)]
pub struct Place<'a> {
    pub path: &'a Path,
    pub chunk: Option<u64>,
    pub offset: u64,
}

impl Place<'_> {
    pub fn err(&self, message: impl fmt::Display) -> DataError {
        DataError::format(self.path, format!("{self}: {message}"))
    }
}

impl fmt::Display for Place<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.chunk {
            Some(c) => write!(f, "record at offset {} of the chunk at offset {c}", self.offset),
            None => write!(f, "record at offset {}", self.offset),
        }
    }
}

/// One header field: `(name, value)`.
pub type Field = (Vec<u8>, Vec<u8>);

/// The parsed header of one record: its fields in file order (names are unique in valid bags;
/// the first occurrence wins).
#[derive(Debug, Clone)]
pub struct RecordHeader {
    fields: Vec<Field>,
    pub op: Op,
}

impl RecordHeader {
    /// Parses the fields of a header block; `place` names the record in errors.
    pub fn parse(bytes: &[u8], place: &Place<'_>) -> Result<RecordHeader, DataError> {
        let fields = parse_fields(bytes, place)?;
        let op = match fields.iter().find(|(n, _)| n == b"op") {
            None => return Err(place.err("record header has no `op` field")),
            Some((_, v)) if v.len() != 1 => {
                return Err(place.err(format!("`op` field has {} bytes, expected 1", v.len())));
            }
            Some((_, v)) => match Op::from_byte(v[0]) {
                Some(op) => op,
                None if v[0] == 0x01 => {
                    return Err(place.err("MSG_DEF record (op 0x01) belongs to bag format v1.2, not v2.0"));
                }
                None => return Err(place.err(format!("unknown record op 0x{:02x}", v[0]))),
            },
        };
        Ok(RecordHeader { fields, op })
    }

    pub fn get(&self, name: &str) -> Option<&[u8]> {
        self.fields.iter().find(|(n, _)| n == name.as_bytes()).map(|(_, v)| v.as_slice())
    }

    fn require<'h>(&'h self, name: &str, place: &Place<'_>) -> Result<&'h [u8], DataError> {
        self.get(name)
            .ok_or_else(|| place.err(format!("{} record header has no `{name}` field", self.op.name())))
    }

    fn fixed<const N: usize>(&self, name: &str, place: &Place<'_>) -> Result<[u8; N], DataError> {
        let v = self.require(name, place)?;
        v.try_into().map_err(|_| {
            place.err(format!(
                "bad header field `{name}` of {}: {} bytes, expected {N}",
                self.op.name(),
                v.len()
            ))
        })
    }

    pub fn u32(&self, name: &str, place: &Place<'_>) -> Result<u32, DataError> {
        Ok(u32::from_le_bytes(self.fixed(name, place)?))
    }
    pub fn u64(&self, name: &str, place: &Place<'_>) -> Result<u64, DataError> {
        Ok(u64::from_le_bytes(self.fixed(name, place)?))
    }
    pub fn time(&self, name: &str, place: &Place<'_>) -> Result<Time, DataError> {
        Ok(Time::from_le_bytes(self.fixed(name, place)?))
    }
    pub fn string(&self, name: &str, place: &Place<'_>) -> Result<String, DataError> {
        let v = self.require(name, place)?;
        String::from_utf8(v.to_vec())
            .map_err(|_| place.err(format!("header field `{name}` of {} is not UTF-8", self.op.name())))
    }
}

/// Splits a header block into `(name, value)` fields. Also used for the data of CONNECTION
/// records, which is a header-format block too.
pub fn parse_fields(bytes: &[u8], place: &Place<'_>) -> Result<Vec<Field>, DataError> {
    let mut fields = Vec::new();
    let mut p = 0usize;
    while p < bytes.len() {
        let Some(len) = bytes.get(p..p + 4) else {
            return Err(place.err(format!("header field at byte {p} is cut short (no room for its length)")));
        };
        let len = u32::from_le_bytes([len[0], len[1], len[2], len[3]]) as usize;
        let start = p + 4;
        let Some(field) = start.checked_add(len).and_then(|end| bytes.get(start..end)) else {
            return Err(place.err(format!(
                "header field at byte {p} claims {len} bytes but only {} remain",
                bytes.len() - start
            )));
        };
        let Some(eq) = field.iter().position(|&b| b == b'=') else {
            return Err(place.err(format!("bad header field at byte {p}: no `=` in `{}`", show(field))));
        };
        fields.push((field[..eq].to_vec(), field[eq + 1..].to_vec()));
        p = start + len;
    }
    Ok(fields)
}

/// A short printable form of a field, for error messages.
fn show(b: &[u8]) -> String {
    let s: String = String::from_utf8_lossy(&b[..b.len().min(40)])
        .chars()
        .map(|c| if c.is_control() { '?' } else { c })
        .collect();
    if b.len() > 40 { format!("{s}…") } else { s }
}

/// A record read from a byte slice (the uncompressed data of a chunk): its header and where
/// its data lies in the slice.
pub struct SliceRecord<'a> {
    pub header: RecordHeader,
    pub data: &'a [u8],
    /// Offset just past the record.
    pub end: usize,
}

/// Reads the record starting at `offset` of `bytes`; every length is checked against what
/// remains, so a corrupt length is an error, never an allocation.
pub fn read_slice_record<'a>(
    bytes: &'a [u8],
    offset: usize,
    place: &Place<'_>,
) -> Result<SliceRecord<'a>, DataError> {
    let take = |at: usize, what: &str| -> Result<(usize, usize), DataError> {
        let Some(len) = at.checked_add(4).and_then(|e| bytes.get(at..e)) else {
            return Err(place.err(format!("truncated record: no room for its {what} length")));
        };
        let len = u32::from_le_bytes([len[0], len[1], len[2], len[3]]) as usize;
        let start = at + 4;
        if len > bytes.len() - start {
            return Err(place.err(format!(
                "truncated record: {what} of {len} bytes but only {} remain",
                bytes.len() - start
            )));
        }
        Ok((start, len))
    };
    let (hs, hl) = take(offset, "header")?;
    let header = RecordHeader::parse(&bytes[hs..hs + hl], place)?;
    let (ds, dl) = take(hs + hl, "data")?;
    Ok(SliceRecord { header, data: &bytes[ds..ds + dl], end: ds + dl })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn field(name: &str, value: &[u8]) -> Vec<u8> {
        let mut f = ((name.len() + 1 + value.len()) as u32).to_le_bytes().to_vec();
        f.extend_from_slice(name.as_bytes());
        f.push(b'=');
        f.extend_from_slice(value);
        f
    }

    #[test]
    fn parses_fields_in_any_order_and_binary_values() {
        let p = Path::new("x.bag");
        let place = Place { path: p, chunk: None, offset: 13 };
        let mut h = field("conn", &7u32.to_le_bytes());
        h.extend(field("time", &[1, 0, 0, 0, 2, 0, 0, 0]));
        h.extend(field("op", &[0x02]));
        let r = RecordHeader::parse(&h, &place).unwrap();
        assert_eq!(r.op, Op::MessageData);
        assert_eq!(r.u32("conn", &place).unwrap(), 7);
        assert_eq!(r.time("time", &place).unwrap(), Time { sec: 1, nsec: 2 });
        let e = r.u64("conn", &place).unwrap_err().to_string();
        assert!(e.contains("x.bag") && e.contains("`conn`") && e.contains("offset 13"), "{e}");
    }

    #[test]
    fn rejects_bad_fields() {
        let p = Path::new("y.bag");
        let place = Place { path: p, chunk: Some(4109), offset: 0 };
        let mut h = field("op", &[0x02]);
        h.extend_from_slice(&100u32.to_le_bytes());
        h.extend_from_slice(b"abc");
        let e = RecordHeader::parse(&h, &place).unwrap_err().to_string();
        assert!(e.contains("claims 100 bytes") && e.contains("chunk at offset 4109"), "{e}");
        let e = RecordHeader::parse(&field("op", &[0x01]), &place).unwrap_err().to_string();
        assert!(e.contains("v1.2"), "{e}");
        let e = RecordHeader::parse(&field("op", &[0x09]), &place).unwrap_err().to_string();
        assert!(e.contains("unknown record op 0x09"), "{e}");
        let mut bad = 3u32.to_le_bytes().to_vec();
        bad.extend_from_slice(b"abc");
        let e = RecordHeader::parse(&bad, &place).unwrap_err().to_string();
        assert!(e.contains("no `=`"), "{e}");
    }

    #[test]
    fn slice_record_bounds_lengths() {
        let p = Path::new("z.bag");
        let place = Place { path: p, chunk: None, offset: 0 };
        let h = field("op", &[0x02]);
        let mut rec = (h.len() as u32).to_le_bytes().to_vec();
        rec.extend(&h);
        rec.extend_from_slice(&u32::MAX.to_le_bytes());
        let e = read_slice_record(&rec, 0, &place).err().unwrap().to_string();
        assert!(e.contains("truncated record") && e.contains("4294967295"), "{e}");
    }
}
