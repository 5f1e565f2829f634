//! One MCAP storage file of a ROS 2 bag. The file is memory-mapped and read through its summary
//! section (channels, schemas, chunk indexes), so opening touches each chunk once to list its
//! messages and reading a message decompresses only its chunk (the last one is kept). Files
//! without a summary (a recording that was cut off) are refused with the command that repairs them.

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use mcap::records::ChunkIndex;

use crate::error::{DataError, Result};

use super::{Entry2, Key, Listing, Topic2};

pub struct McapFile {
    path: PathBuf,
    map: memmap2::Mmap,
    summary: mcap::read::Summary,
    chunks: Vec<ChunkIndex>,
    /// Per message, in file order: (channel id, log time, chunk, index in the chunk).
    listed: Vec<(u16, u64, u32, u32)>,
    /// The last chunk read: its number and its messages' bytes.
    cache: Option<(u32, Vec<Vec<u8>>)>,
}

/// The largest decompressed chunk accepted, and the largest compression ratio: the mcap crate
/// allocates a chunk's stated uncompressed size before decompressing, so a damaged size field
/// must be refused before it is read (rosbag2 writes chunks of about 1 MiB; images compress a few
/// times, blank ones a few hundred).
const MAX_CHUNK_BYTES: u64 = 1 << 30;
const MAX_CHUNK_RATIO: u64 = 4096;

/// Checks a chunk's sizes, in its index and in the chunk record itself (opcode, u64 record
/// length, u64 start and end times, u64 uncompressed size, u32 crc, string compression, u64
/// records length), against the file and the bounds above.
fn check_chunk(map: &[u8], c: &ChunkIndex) -> std::result::Result<(), String> {
    let start = c.chunk_start_offset as usize;
    let end = c.chunk_start_offset.checked_add(c.chunk_length).filter(|&e| e <= map.len() as u64);
    let Some(end) = end else { return Err("its index points past the end of the file".into()) };
    let rec = &map[start..end as usize];
    let u64_at = |o: usize| rec.get(o..o + 8).map(|b| u64::from_le_bytes(b.try_into().expect("8 bytes")));
    let u32_at = |o: usize| rec.get(o..o + 4).map(|b| u32::from_le_bytes(b.try_into().expect("4 bytes")));
    let short = || "chunk record cut short".to_string();
    if rec.first() != Some(&0x06) {
        return Err("its index does not point at a chunk record".into());
    }
    let uncompressed = u64_at(25).ok_or_else(short)?;
    let name_len = u32_at(37).ok_or_else(short)? as usize;
    let compression = rec.get(41..41 + name_len).ok_or_else(short)?;
    let compressed = u64_at(41 + name_len).ok_or_else(short)?;
    if compressed > rec.len() as u64 {
        return Err(format!("claims {compressed} compressed bytes in a record of {}", rec.len()));
    }
    for (what, size) in [("record", uncompressed), ("index", c.uncompressed_size)] {
        let bound = if compression.is_empty() {
            compressed
        } else {
            MAX_CHUNK_BYTES.min(compressed.saturating_mul(MAX_CHUNK_RATIO) + (1 << 20))
        };
        if size > bound {
            return Err(format!(
                "its {what} claims {size} bytes uncompressed from {compressed} `{}` bytes: the file is damaged",
                String::from_utf8_lossy(compression)
            ));
        }
    }
    Ok(())
}

/// The messages of one chunk as (channel, log time, bytes), through the crate's linear reader with
/// a record-length limit of the chunk's own size, so a damaged length inside the chunk is an
/// error rather than an allocation of that length (the summary's chunk streaming has no limit).
fn chunk_messages(map: &[u8], c: &ChunkIndex) -> std::result::Result<Vec<(u16, u64, Vec<u8>)>, String> {
    use mcap::sans_io::{LinearReadEvent, LinearReader, LinearReaderOptions};
    let start = c.chunk_start_offset as usize;
    let mut buf = &map[start..start + c.chunk_length as usize];
    let limit = c.chunk_length.max(c.uncompressed_size) as usize;
    let mut reader = LinearReader::new_with_options(
        LinearReaderOptions::default()
            .with_skip_start_magic(true)
            .with_skip_end_magic(true)
            .with_emit_chunks(false)
            .with_validate_chunk_crcs(true)
            .with_record_length_limit(limit),
    );
    let mut out = Vec::new();
    while let Some(event) = reader.next_event() {
        match event.map_err(|e| e.to_string())? {
            LinearReadEvent::ReadRequest(need) => {
                let n = need.min(buf.len());
                reader.insert(n).copy_from_slice(&buf[..n]);
                reader.notify_read(n);
                buf = &buf[n..];
            }
            LinearReadEvent::Record { opcode, data } => {
                if let mcap::records::Record::Message { header, data } =
                    mcap::read::parse_record(opcode, data).map_err(|e| e.to_string())?
                {
                    out.push((header.channel_id, header.log_time, data.into_owned()));
                }
            }
        }
    }
    Ok(out)
}

impl McapFile {
    pub fn open(path: &Path) -> Result<McapFile> {
        let file = std::fs::File::open(path).map_err(|e| DataError::io(path, e))?;
        // SAFETY: the map is read-only and private to this reader; a bag rewritten by another
        // process while it is being read is outside what any bag reader can guard against.
        let map = unsafe { memmap2::Mmap::map(&file) }.map_err(|e| DataError::io(path, e))?;
        let err = |m: String| DataError::format(path, m);
        let summary = mcap::read::Summary::read(&map)
            .map_err(|e| err(format!("not a readable MCAP file: {e}")))?
            .ok_or_else(|| {
                err("MCAP file has no summary section (a recording that was cut off?): repair it with \
                     `mcap recover FILE -o FIXED.mcap` and read the repaired file"
                    .into())
            })?;
        let mut chunks = summary.chunk_indexes.clone();
        let expected = summary.stats.as_ref().map(|s| s.message_count).unwrap_or(0);
        if chunks.is_empty() && expected > 0 {
            return Err(err(format!(
                "{expected} messages outside chunks: only chunked MCAP files are read (rosbag2 and \
                 rosbags write chunks); rewrite it with `mcap convert`"
            )));
        }
        chunks.sort_by_key(|c| c.chunk_start_offset);
        for (k, c) in chunks.iter().enumerate() {
            check_chunk(&map, c).map_err(|m| err(format!("MCAP chunk {k}: {m}")))?;
        }
        let mut f =
            McapFile { path: path.to_path_buf(), map, summary, chunks, listed: Vec::new(), cache: None };
        for c in 0..f.chunks.len() {
            let msgs =
                chunk_messages(&f.map, &f.chunks[c]).map_err(|m| err(format!("MCAP chunk {c}: {m}")))?;
            for (i, (channel, log_time, _)) in msgs.into_iter().enumerate() {
                if !f.summary.channels.contains_key(&channel) {
                    return Err(err(format!(
                        "MCAP chunk {c}: a message of channel {channel}, which the summary lacks"
                    )));
                }
                f.listed.push((channel, log_time, c as u32, i as u32));
            }
        }
        Ok(f)
    }

    /// The topics (one per channel) and each message as (topic index, entry), in log-time order.
    pub fn listing(&self, file: u32) -> Listing {
        let mut ids: Vec<u16> = self.summary.channels.keys().copied().collect();
        ids.sort_unstable();
        let place: HashMap<u16, u32> = ids.iter().enumerate().map(|(i, id)| (*id, i as u32)).collect();
        let mut topics: Vec<Topic2> = ids
            .iter()
            .map(|id| {
                let c = &self.summary.channels[id];
                Topic2 {
                    name: c.topic.clone(),
                    msg_type: c.schema.as_ref().map(|s| s.name.clone()).unwrap_or_default(),
                    serialization: c.message_encoding.clone(),
                    messages: 0,
                }
            })
            .collect();
        let mut messages: Vec<(u32, Entry2)> = self
            .listed
            .iter()
            .map(|&(ch, t, chunk, index)| {
                let k = place[&ch];
                topics[k as usize].messages += 1;
                (k, Entry2 { file, log_time_ns: t, key: Key::Mcap { chunk, index } })
            })
            .collect();
        messages.sort_by_key(|(_, e)| e.log_time_ns);
        (topics, messages)
    }

    pub fn chunk_count(&self) -> usize {
        self.chunks.len()
    }

    /// Each chunk's compression (`""` when uncompressed).
    pub fn chunk_compressions(&self) -> impl Iterator<Item = &str> {
        self.chunks.iter().map(|c| c.compression.as_str())
    }

    pub fn with_message<T>(&mut self, chunk: u32, index: u32, f: impl FnOnce(&[u8]) -> T) -> Result<T> {
        let err = |m: String| DataError::format(&self.path, m);
        if self.cache.as_ref().map(|c| c.0) != Some(chunk) {
            let c = self.chunks.get(chunk as usize).ok_or_else(|| err(format!("no chunk {chunk}")))?;
            let data = chunk_messages(&self.map, c)
                .map_err(|m| err(format!("MCAP chunk {chunk}: {m}")))?
                .into_iter()
                .map(|(_, _, d)| d)
                .collect();
            self.cache = Some((chunk, data));
        }
        let msgs = &self.cache.as_ref().expect("filled above").1;
        let m = msgs.get(index as usize).ok_or_else(|| {
            DataError::format(
                &self.path,
                format!("chunk {chunk} has {} messages, not {}", msgs.len(), index + 1),
            )
        })?;
        Ok(f(m))
    }
}
