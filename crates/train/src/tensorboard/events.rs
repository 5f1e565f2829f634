//! A reader for TensorBoard event files (TFRecord framing around protobuf `Event`s).
//!
//! The writer is a third-party crate (`tensorboard-rs`); this reader is ours so that tests and
//! `matmap` itself can check what was written without Python: every record is
//! `u64 length, u32 masked CRC32C(length), data, u32 masked CRC32C(data)` (little endian), and
//! `data` is an `Event { wall_time = 1 (double), step = 2 (int64), file_version = 3 (string),
//! summary = 5 { value = 1 { tag = 1, simple_value = 2 (float) } } }`. Only the fields the
//! scalar dashboard uses are decoded; every other field is skipped by its wire type.

use std::path::Path;

use crate::error::{Result, TrainError};
use crate::protowire::{Proto, WIRE_I32, WIRE_I64, WIRE_LEN, WIRE_VARINT};

/// One scalar point as TensorBoard's scalar dashboard sees it.
#[derive(Debug, Clone, PartialEq)]
pub struct ScalarEvent {
    pub wall_time: f64,
    pub step: i64,
    pub tag: String,
    pub value: f32,
}

/// The decoded content of one event file.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct EventFile {
    /// The `file_version` of the header event (`brain.Event:2`).
    pub file_version: Option<String>,
    /// Number of records (events) in the file, including the header.
    pub records: usize,
    pub scalars: Vec<ScalarEvent>,
}

/// Reads and verifies (both CRCs) every record of an event file.
pub fn read_event_file(path: &Path) -> Result<EventFile> {
    let bytes = std::fs::read(path).map_err(|e| TrainError::io(path, e))?;
    parse_event_file(&bytes).map_err(|m| TrainError::invalid(path, m))
}

/// The event files (`events.out.tfevents.*`) directly inside `dir`, sorted by name.
pub fn event_files(dir: &Path) -> Result<Vec<std::path::PathBuf>> {
    let mut files = Vec::new();
    for entry in std::fs::read_dir(dir).map_err(|e| TrainError::io(dir, e))? {
        let entry = entry.map_err(|e| TrainError::io(dir, e))?;
        if entry.file_name().to_string_lossy().starts_with("events.out.tfevents.") {
            files.push(entry.path());
        }
    }
    files.sort();
    Ok(files)
}

fn parse_event_file(bytes: &[u8]) -> std::result::Result<EventFile, String> {
    let mut out = EventFile::default();
    let mut pos = 0usize;
    while pos < bytes.len() {
        let header =
            bytes.get(pos..pos + 12).ok_or_else(|| format!("truncated record header at byte {pos}"))?;
        let len_bytes: [u8; 8] = header[..8].try_into().expect("8 bytes");
        let len = u64::from_le_bytes(len_bytes);
        let len_crc = u32::from_le_bytes(header[8..12].try_into().expect("4 bytes"));
        if masked_crc32c(&len_bytes) != len_crc {
            return Err(format!("bad length CRC at byte {pos}"));
        }
        let len =
            usize::try_from(len).map_err(|_| format!("record length {len} at byte {pos} is too large"))?;
        let start = pos + 12;
        let end = start.checked_add(len).filter(|e| e + 4 <= bytes.len());
        let end = end.ok_or_else(|| format!("truncated record of {len} bytes at byte {pos}"))?;
        let data = &bytes[start..end];
        let data_crc = u32::from_le_bytes(bytes[end..end + 4].try_into().expect("4 bytes"));
        if masked_crc32c(data) != data_crc {
            return Err(format!("bad data CRC in record at byte {pos}"));
        }
        decode_event(data, &mut out).map_err(|m| format!("record at byte {pos}: {m}"))?;
        out.records += 1;
        pos = end + 4;
    }
    Ok(out)
}

fn decode_event(data: &[u8], out: &mut EventFile) -> std::result::Result<(), String> {
    let mut wall_time = 0.0;
    let mut step = 0i64;
    let mut values = Vec::new();
    let mut r = Proto::new(data);
    while let Some((field, wire)) = r.key()? {
        match (field, wire) {
            (1, WIRE_I64) => wall_time = f64::from_le_bytes(r.fixed::<8>()?),
            (2, WIRE_VARINT) => step = r.varint()? as i64,
            (3, WIRE_LEN) => out.file_version = Some(String::from_utf8_lossy(r.bytes()?).into_owned()),
            (5, WIRE_LEN) => {
                let mut summary = Proto::new(r.bytes()?);
                while let Some((field, wire)) = summary.key()? {
                    if (field, wire) == (1, WIRE_LEN) {
                        if let Some(v) = decode_value(summary.bytes()?)? {
                            values.push(v);
                        }
                    } else {
                        summary.skip(wire)?;
                    }
                }
            }
            (_, wire) => r.skip(wire)?,
        }
    }
    for (tag, value) in values {
        out.scalars.push(ScalarEvent { wall_time, step, tag, value });
    }
    Ok(())
}

/// `Summary.Value`: tag and `simple_value`; values without a simple value (images, histograms)
/// are not scalars and give `None`.
fn decode_value(data: &[u8]) -> std::result::Result<Option<(String, f32)>, String> {
    let mut r = Proto::new(data);
    let (mut tag, mut value) = (String::new(), None);
    while let Some((field, wire)) = r.key()? {
        match (field, wire) {
            (1, WIRE_LEN) => tag = String::from_utf8_lossy(r.bytes()?).into_owned(),
            (2, WIRE_I32) => value = Some(f32::from_le_bytes(r.fixed::<4>()?)),
            (_, wire) => r.skip(wire)?,
        }
    }
    Ok(value.map(|v| (tag, v)))
}

/// CRC-32C (Castagnoli, reflected polynomial 0x82F63B78), as TFRecord uses.
pub fn crc32c(data: &[u8]) -> u32 {
    static TABLE: std::sync::OnceLock<[u32; 256]> = std::sync::OnceLock::new();
    let table = TABLE.get_or_init(|| {
        let mut t = [0u32; 256];
        for (i, slot) in t.iter_mut().enumerate() {
            let mut c = i as u32;
            for _ in 0..8 {
                c = if c & 1 != 0 { 0x82F6_3B78 ^ (c >> 1) } else { c >> 1 };
            }
            *slot = c;
        }
        t
    });
    !data.iter().fold(!0u32, |c, &b| table[((c ^ u32::from(b)) & 0xff) as usize] ^ (c >> 8))
}

/// TFRecord's masked CRC: rotate right by 15 and add a constant, so CRCs of CRCs stay strong.
pub fn masked_crc32c(data: &[u8]) -> u32 {
    crc32c(data).rotate_right(15).wrapping_add(0xa282_ead8)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn crc32c_matches_the_standard_check_value() {
        assert_eq!(crc32c(b"123456789"), 0xE306_9283);
        assert_eq!(crc32c(b""), 0);
    }

    #[test]
    fn corrupt_and_truncated_files_are_errors() {
        // A record with a valid header and payload "\x18\x07" (step = 7).
        let data = [0x10u8, 0x07];
        let len = (data.len() as u64).to_le_bytes();
        let mut file = Vec::new();
        file.extend_from_slice(&len);
        file.extend_from_slice(&masked_crc32c(&len).to_le_bytes());
        file.extend_from_slice(&data);
        file.extend_from_slice(&masked_crc32c(&data).to_le_bytes());
        let ok = parse_event_file(&file).unwrap();
        assert_eq!(ok.records, 1);
        assert!(ok.scalars.is_empty());

        let mut bad = file.clone();
        bad[12] ^= 1;
        assert!(parse_event_file(&bad).unwrap_err().contains("data CRC"));
        assert!(parse_event_file(&file[..file.len() - 1]).unwrap_err().contains("truncated"));
        let mut bad_len = file.clone();
        bad_len[0] = 9;
        assert!(parse_event_file(&bad_len).unwrap_err().contains("length CRC"));
    }
}
