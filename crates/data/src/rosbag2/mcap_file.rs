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
        let mut f =
            McapFile { path: path.to_path_buf(), map, summary, chunks, listed: Vec::new(), cache: None };
        for c in 0..f.chunks.len() {
            let msgs = f
                .summary
                .stream_chunk(&f.map, &f.chunks[c])
                .map_err(|e| err(format!("MCAP chunk {c}: {e}")))?;
            for (i, m) in msgs.enumerate() {
                let m = m.map_err(|e| err(format!("MCAP chunk {c}: {e}")))?;
                f.listed.push((m.channel.id, m.log_time, c as u32, i as u32));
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
            let mut data = Vec::new();
            for m in self
                .summary
                .stream_chunk(&self.map, c)
                .map_err(|e| err(format!("MCAP chunk {chunk}: {e}")))?
            {
                data.push(m.map_err(|e| err(format!("MCAP chunk {chunk}: {e}")))?.data.into_owned());
            }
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
