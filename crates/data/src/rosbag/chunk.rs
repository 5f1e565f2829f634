//! CHUNK records: a compressed run of CONNECTION and MESSAGE_DATA records. `compression` is
//! `none`, `bz2` (a standard bzip2 stream) or `lz4` (roslz4, which is the LZ4 *frame* format,
//! magic `04 22 4D 18`); `size` is the uncompressed length.
//!
//! One chunk is decompressed at a time, straight from the file reader, so a bag of any size
//! is read with memory bounded by its largest chunk.

use std::collections::BTreeMap;
use std::io::Read;

use crate::error::DataError;

use super::record::{Place, RecordHeader};

/// Chunks larger than this (uncompressed) are refused: a corrupt `size` field must not make
/// the reader allocate gigabytes. rosbag's default chunk threshold is 768 KiB; 1 GiB leaves
/// room for chunks of huge images.
pub const MAX_CHUNK_SIZE: u64 = 1 << 30;

/// How a chunk's data is compressed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Compression {
    None,
    Bz2,
    Lz4,
}

/// The two fields of a CHUNK record's header: compression and uncompressed size.
pub(super) fn chunk_header(
    header: &RecordHeader,
    place: &Place<'_>,
) -> Result<(Compression, u64), DataError> {
    let compression = Compression::parse(
        header
            .get("compression")
            .ok_or_else(|| place.err("CHUNK record header has no `compression` field"))?,
        place,
    )?;
    Ok((compression, header.u32("size", place)? as u64))
}

impl Compression {
    pub fn parse(value: &[u8], place: &Place<'_>) -> Result<Compression, DataError> {
        match value {
            b"none" => Ok(Compression::None),
            b"bz2" => Ok(Compression::Bz2),
            b"lz4" => Ok(Compression::Lz4),
            other => Err(place.err(format!(
                "unknown chunk compression `{}` (expected none, bz2 or lz4)",
                String::from_utf8_lossy(other)
            ))),
        }
    }
    pub fn name(self) -> &'static str {
        match self {
            Compression::None => "none",
            Compression::Bz2 => "bz2",
            Compression::Lz4 => "lz4",
        }
    }
}

/// Chunk count per compression kind, keyed by name (for `data inspect`).
pub fn count_kinds(kinds: impl IntoIterator<Item = Compression>) -> BTreeMap<String, usize> {
    let mut m = BTreeMap::new();
    for k in kinds {
        *m.entry(k.name().to_string()).or_insert(0) += 1;
    }
    m
}

/// Reads `data_len` bytes of chunk data from `src` and returns them uncompressed; the result
/// must be exactly `size` bytes. `data_len` has been checked against the file length.
pub fn decompress<R: Read>(
    src: R,
    compression: Compression,
    data_len: u64,
    size: u64,
    place: &Place<'_>,
) -> Result<Vec<u8>, DataError> {
    if size > MAX_CHUNK_SIZE {
        return Err(place
            .err(format!("chunk claims {size} uncompressed bytes, over the {MAX_CHUNK_SIZE}-byte limit")));
    }
    let mut input = src.take(data_len);
    // Never read more than `size + 1` bytes: one past the promise shows a lying `size`
    // without decompressing a bomb.
    let mut out = Vec::with_capacity(size.min(64 << 20) as usize);
    let result = match compression {
        Compression::None => {
            if data_len != size {
                return Err(place
                    .err(format!("uncompressed chunk has {data_len} bytes of data but `size` says {size}")));
            }
            input.read_to_end(&mut out)
        }
        Compression::Bz2 => bzip2::read::BzDecoder::new(&mut input).take(size + 1).read_to_end(&mut out),
        Compression::Lz4 => {
            lz4_flex::frame::FrameDecoder::new(&mut input).take(size + 1).read_to_end(&mut out)
        }
    };
    if let Err(e) = result {
        return Err(if e.kind() == std::io::ErrorKind::UnexpectedEof && compression == Compression::None {
            place.err(format!("truncated chunk: {data_len} bytes of data expected"))
        } else {
            place.err(format!("corrupt {} chunk data: {e}", compression.name()))
        });
    }
    if compression == Compression::None && out.len() as u64 != size {
        return Err(
            place.err(format!("truncated chunk: {data_len} bytes of data expected, {} found", out.len()))
        );
    }
    if out.len() as u64 != size {
        let got = if out.len() as u64 > size { format!("more than {size}") } else { out.len().to_string() };
        return Err(place.err(format!(
            "{} chunk decompressed to {got} bytes but its `size` field says {size}",
            compression.name()
        )));
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::io::Write;
    use std::path::Path;

    fn place() -> Place<'static> {
        Place { path: Path::new("c.bag"), chunk: None, offset: 4109 }
    }

    #[test]
    fn round_trips_bz2_and_lz4() {
        let payload: Vec<u8> = (0..10_000u32).map(|i| (i * 7 % 251) as u8).collect();
        let mut bz = bzip2::write::BzEncoder::new(Vec::new(), bzip2::Compression::best());
        bz.write_all(&payload).unwrap();
        let bz = bz.finish().unwrap();
        let got =
            decompress(&bz[..], Compression::Bz2, bz.len() as u64, payload.len() as u64, &place()).unwrap();
        assert_eq!(got, payload);
        let mut lz = lz4_flex::frame::FrameEncoder::new(Vec::new());
        lz.write_all(&payload).unwrap();
        let lz = lz.finish().unwrap();
        assert_eq!(&lz[..4], &[0x04, 0x22, 0x4d, 0x18]);
        let got =
            decompress(&lz[..], Compression::Lz4, lz.len() as u64, payload.len() as u64, &place()).unwrap();
        assert_eq!(got, payload);
        // A wrong `size` is caught, both ways.
        let e =
            decompress(&lz[..], Compression::Lz4, lz.len() as u64, 9_999, &place()).unwrap_err().to_string();
        assert!(e.contains("more than 9999"), "{e}");
        let e =
            decompress(&bz[..], Compression::Bz2, bz.len() as u64, 10_001, &place()).unwrap_err().to_string();
        assert!(e.contains("10000 bytes") && e.contains("c.bag"), "{e}");
    }

    #[test]
    fn corrupt_and_oversized_chunks_are_errors() {
        let junk = [0x42u8; 64];
        for c in [Compression::Bz2, Compression::Lz4] {
            let e = decompress(&junk[..], c, 64, 100, &place()).unwrap_err().to_string();
            assert!(e.contains("corrupt") && e.contains(c.name()) && e.contains("offset 4109"), "{e}");
        }
        let e = decompress(&junk[..], Compression::Bz2, 64, u32::MAX as u64 * 4, &place())
            .unwrap_err()
            .to_string();
        assert!(e.contains("limit"), "{e}");
        let e = decompress(&junk[..], Compression::None, 100, 100, &place()).unwrap_err().to_string();
        assert!(e.contains("truncated"), "{e}");
        let e = Compression::parse(b"zstd", &place()).unwrap_err().to_string();
        assert!(e.contains("unknown chunk compression `zstd`"), "{e}");
    }
}
