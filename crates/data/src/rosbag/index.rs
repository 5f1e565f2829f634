//! Finding the messages of a bag: through its index (CONNECTION and CHUNK_INFO records at
//! `index_pos`, INDEX_DATA records after each chunk) or, when `index_pos` is 0, by a linear
//! scan that decompresses each chunk once, one at a time.

use std::collections::BTreeMap;
use std::io::{Read, Seek};
use std::sync::Arc;

use crate::error::Result;

use super::chunk::chunk_header;
use super::reader::{Bag, ChunkInfo, Connection, IndexEntry};
use super::record::{Op, Place, RecordHeader, Time, parse_fields, read_slice_record};

impl<R: Read + Seek> Bag<R> {
    /// Records a CONNECTION (header: `conn`, `topic`; data: a header-format block with `type`,
    /// `md5sum`, `message_definition`, optional `callerid` and `latching`). The first record of
    /// an id wins: the copies in chunks and in the index are the same.
    fn add_connection(&mut self, header: &RecordHeader, data: &[u8], place: &Place<'_>) -> Result<()> {
        let id = header.u32("conn", place)?;
        let topic = header.string("topic", place)?;
        let fields = parse_fields(data, place)?;
        let get = |name: &str| -> Option<String> {
            fields
                .iter()
                .find(|(n, _)| n == name.as_bytes())
                .map(|(_, v)| String::from_utf8_lossy(v).into_owned())
        };
        let msg_type =
            get("type").ok_or_else(|| place.err(format!("connection {id} ({topic}) has no `type`")))?;
        let conn = Connection {
            id,
            topic,
            msg_type,
            md5sum: get("md5sum").unwrap_or_default(),
            message_definition: get("message_definition").unwrap_or_default(),
            callerid: get("callerid"),
            latching: get("latching").is_some_and(|v| v == "1"),
        };
        self.connections.entry(id).or_insert_with(|| Arc::new(conn));
        Ok(())
    }

    /// Indexed open: connections and chunk infos at `index_pos`, then the INDEX_DATA records
    /// that follow each chunk (the chunks themselves are not read).
    pub(super) fn read_index(&mut self, index_pos: u64, conn_count: u32, chunk_count: u32) -> Result<()> {
        let path = self.path.clone();
        let at_file = |offset| Place { path: &path, chunk: None, offset };
        let mut pos = index_pos;
        let mut infos = Vec::new();
        while pos < self.file_len {
            let rec = self.read_file_record(pos)?;
            let data = self.read_data(pos, &rec)?;
            let place = at_file(pos);
            match rec.header.op {
                Op::Connection => self.add_connection(&rec.header, &data, &place)?,
                Op::ChunkInfo => infos.push(parse_chunk_info(&rec.header, &data, &place)?),
                other => {
                    return Err(place.err(format!("unexpected {} record in the index section", other.name())));
                }
            }
            pos = rec.data_pos + rec.data_len;
        }
        if self.connections.len() != conn_count as usize || infos.len() != chunk_count as usize {
            return Err(self.place(index_pos).err(format!(
                "index holds {} connections and {} chunk infos but the bag header promises {conn_count} and {chunk_count}: truncated bag?",
                self.connections.len(),
                infos.len()
            )));
        }
        for (pos, start, end, mut counts) in infos {
            counts.sort_unstable();
            if pos >= index_pos {
                return Err(self
                    .place(pos)
                    .err(format!("chunk position {pos} lies past index_pos {index_pos}")));
            }
            let rec = self.read_file_record(pos)?;
            let place = self.place(pos);
            if rec.header.op != Op::Chunk {
                return Err(
                    place.err(format!("chunk info points at a {} record, not a CHUNK", rec.header.op.name()))
                );
            }
            let (compression, size) = chunk_header(&rec.header, &place)?;
            let mut at = rec.data_pos + rec.data_len;
            for _ in 0..counts.len() {
                let idx = self.read_file_record(at)?;
                let place = at_file(at);
                if idx.header.op != Op::IndexData {
                    return Err(place.err(format!(
                        "expected INDEX_DATA after the chunk at {pos}, found {}",
                        idx.header.op.name()
                    )));
                }
                let ver = idx.header.u32("ver", &place)?;
                if ver != 1 {
                    return Err(place.err(format!("INDEX_DATA version {ver} (only 1 exists)")));
                }
                let conn = idx.header.u32("conn", &place)?;
                let count = idx.header.u32("count", &place)? as u64;
                if idx.data_len != count * 12 {
                    return Err(place.err(format!(
                        "INDEX_DATA of {count} entries has {} bytes, expected {}",
                        idx.data_len,
                        count * 12
                    )));
                }
                let data = self.read_data(at, &idx)?;
                for e in data.chunks_exact(12) {
                    let time = Time::from_le_bytes(e[..8].try_into().expect("8-byte slice"));
                    let offset = u32::from_le_bytes(e[8..].try_into().expect("4-byte slice"));
                    if offset as u64 >= size {
                        return Err(place.err(format!(
                            "index entry offset {offset} lies outside the chunk ({size} bytes)"
                        )));
                    }
                    self.index.push(IndexEntry { time, conn, chunk_pos: pos, offset });
                }
                at = idx.data_pos + idx.data_len;
            }
            self.chunks.push(ChunkInfo { pos, start, end, compression, size, message_counts: counts });
        }
        Ok(())
    }

    /// Unindexed open: every record from `first` to the end of the file, decompressing each
    /// chunk once (one at a time) to find its connections and messages.
    pub(super) fn scan(&mut self, first: u64) -> Result<()> {
        let mut pos = first;
        while pos < self.file_len {
            let rec = self.read_file_record(pos)?;
            match rec.header.op {
                Op::Chunk => {
                    let (data, compression) = self.chunk_data(pos, &rec)?;
                    let path = self.path.clone();
                    let mut counts: BTreeMap<u32, u32> = BTreeMap::new();
                    let (mut start, mut end) = (None::<Time>, None::<Time>);
                    let mut off = 0usize;
                    while off < data.len() {
                        let place = Place { path: &path, chunk: Some(pos), offset: off as u64 };
                        let r = read_slice_record(&data, off, &place)?;
                        match r.header.op {
                            Op::Connection => self.add_connection(&r.header, r.data, &place)?,
                            Op::MessageData => {
                                let conn = r.header.u32("conn", &place)?;
                                let time = r.header.time("time", &place)?;
                                *counts.entry(conn).or_insert(0) += 1;
                                start = Some(start.map_or(time, |s| s.min(time)));
                                end = Some(end.map_or(time, |e| e.max(time)));
                                self.index.push(IndexEntry {
                                    time,
                                    conn,
                                    chunk_pos: pos,
                                    offset: off as u32,
                                });
                            }
                            other => {
                                return Err(
                                    place.err(format!("unexpected {} record inside a chunk", other.name()))
                                );
                            }
                        }
                        off = r.end;
                    }
                    self.chunks.push(ChunkInfo {
                        pos,
                        start: start.unwrap_or_default(),
                        end: end.unwrap_or_default(),
                        compression,
                        size: data.len() as u64,
                        message_counts: counts.into_iter().collect(),
                    });
                }
                Op::Connection => {
                    let data = self.read_data(pos, &rec)?;
                    let path = self.path.clone();
                    self.add_connection(
                        &rec.header,
                        &data,
                        &Place { path: &path, chunk: None, offset: pos },
                    )?;
                }
                Op::IndexData | Op::ChunkInfo => {}
                other => {
                    return Err(self
                        .place(pos)
                        .err(format!("unexpected {} record at the top level of the bag", other.name())));
                }
            }
            pos = rec.data_pos + rec.data_len;
        }
        Ok(())
    }
}

/// A CHUNK_INFO record: `(chunk_pos, start, end, [(conn, count)])`.
type RawChunkInfo = (u64, Time, Time, Vec<(u32, u32)>);

fn parse_chunk_info(h: &RecordHeader, data: &[u8], place: &Place<'_>) -> Result<RawChunkInfo> {
    let ver = h.u32("ver", place)?;
    if ver != 1 {
        return Err(place.err(format!("CHUNK_INFO version {ver} (only 1 exists)")));
    }
    let pos = h.u64("chunk_pos", place)?;
    let start = h.time("start_time", place)?;
    let end = h.time("end_time", place)?;
    let count = h.u32("count", place)? as usize;
    if data.len() != count.saturating_mul(8) {
        return Err(place.err(format!(
            "CHUNK_INFO of {count} connections has {} bytes, expected {}",
            data.len(),
            count * 8
        )));
    }
    let counts = data
        .chunks_exact(8)
        .map(|c| {
            (
                u32::from_le_bytes(c[..4].try_into().expect("4 bytes")),
                u32::from_le_bytes(c[4..].try_into().expect("4 bytes")),
            )
        })
        .collect();
    Ok((pos, start, end, counts))
}
