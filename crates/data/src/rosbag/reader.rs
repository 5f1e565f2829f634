//! The bag reader: opens a ROS1 v2.0 bag from any `Read + Seek` source, reads its index (or
//! scans it linearly when `index_pos` is 0, as an interrupted recording leaves it), and reads
//! messages one chunk at a time, in time order.
//!
//! Layout (ROS `FORMATS`, wiki Bags/Format/2.0; docs/datasets.md): the 13-byte magic
//! `#ROSBAG V2.0\n`, a BAG_HEADER record padded to 4096 bytes, then per chunk a CHUNK record
//! followed by one INDEX_DATA record per connection in it, and at `index_pos` the CONNECTION
//! records and one CHUNK_INFO record per chunk.

use std::collections::BTreeMap;
use std::fs::File;
use std::io::{BufReader, Read, Seek, SeekFrom};
use std::path::{Path, PathBuf};
use std::sync::Arc;

use crate::error::{DataError, Result};
use crate::inspect::TopicInfo;

use super::chunk::{Compression, chunk_header, count_kinds, decompress};
use super::record::{Op, Place, RecordHeader, Time, read_slice_record};

/// The magic line of bag format 2.0.
pub const MAGIC: &[u8; 13] = b"#ROSBAG V2.0\n";
/// Record headers hold a few short fields; anything longer is corruption.
const MAX_HEADER_LEN: u64 = 1 << 20;
/// Data of records other than CHUNK (message definitions, index entries at 12 bytes per
/// message of a chunk) stays far below this; a longer length is corruption, not allocated.
const MAX_RECORD_DATA: u64 = 64 << 20;
/// Bytes of decompressed chunks kept by default. Time-ordered reading needs every chunk whose
/// time span covers the current time: one or two in a bag recorded live, all of them in a bag
/// written topic by topic (evo's `ROS_example.bag` has five fully overlapping chunks). Past
/// the budget the least recently used chunk is dropped (and decompressed again if needed).
pub const DEFAULT_CACHE_BYTES: usize = 256 << 20;

/// One CONNECTION record: a topic with its message type.
#[derive(Debug, Clone, PartialEq)]
pub struct Connection {
    pub id: u32,
    pub topic: String,
    /// e.g. `sensor_msgs/Image`.
    pub msg_type: String,
    pub md5sum: String,
    pub message_definition: String,
    pub callerid: Option<String>,
    pub latching: bool,
}

/// One chunk: where it is, its time span, compression and message count per connection.
#[derive(Debug, Clone, PartialEq)]
pub struct ChunkInfo {
    pub pos: u64,
    pub start: Time,
    pub end: Time,
    pub compression: Compression,
    /// Uncompressed size in bytes.
    pub size: u64,
    /// `(connection id, message count)`.
    pub message_counts: Vec<(u32, u32)>,
}

/// Where one message is: its record time, connection, chunk and offset inside the chunk's
/// uncompressed data (an INDEX_DATA entry).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct IndexEntry {
    pub time: Time,
    pub conn: u32,
    pub chunk_pos: u64,
    pub offset: u32,
}

/// One message: record time (when the recorder got it; sensor time is in the message's
/// header), its connection and the ROS1-serialized bytes.
#[derive(Debug, Clone)]
pub struct BagMessage {
    pub time: Time,
    pub connection: Arc<Connection>,
    pub data: Vec<u8>,
}

/// An open bag. Opening reads only the index (or, for an unindexed bag, scans the chunks once,
/// one at a time); messages are read on demand.
pub struct Bag<R> {
    pub(super) src: R,
    pub(super) path: PathBuf,
    pub(super) file_len: u64,
    pub(super) indexed: bool,
    pub(super) connections: BTreeMap<u32, Arc<Connection>>,
    pub(super) chunks: Vec<ChunkInfo>,
    /// Every message, sorted by (record time, chunk, offset).
    pub(super) index: Vec<IndexEntry>,
    /// Decompressed chunks, least recently used first.
    pub(super) cache: Vec<(u64, Arc<[u8]>)>,
    pub(super) cache_budget: usize,
}

impl Bag<BufReader<File>> {
    /// Opens the bag at `path`.
    pub fn open(path: &Path) -> Result<Self> {
        let f = File::open(path).map_err(|e| DataError::io(path, e))?;
        Bag::from_reader(BufReader::with_capacity(1 << 16, f), path)
    }
}

impl<'a> Bag<std::io::Cursor<&'a [u8]>> {
    /// Opens a bag held in memory; `name` stands for the file in error messages.
    pub fn from_bytes(bytes: &'a [u8], name: &Path) -> Result<Self> {
        Bag::from_reader(std::io::Cursor::new(bytes), name)
    }
}

/// A top-level record: its header and where its data is in the file.
pub(super) struct FileRecord {
    pub(super) header: RecordHeader,
    pub(super) data_pos: u64,
    pub(super) data_len: u64,
}

impl<R: Read + Seek> Bag<R> {
    /// Opens a bag from `src`, using its index when `index_pos` is set and scanning it
    /// linearly otherwise. `path` names the bag in errors.
    pub fn from_reader(src: R, path: impl AsRef<Path>) -> Result<Self> {
        Self::open_with(src, path.as_ref(), false)
    }

    /// Opens a bag by a linear scan of all its records, ignoring any index.
    pub fn from_reader_linear(src: R, path: impl AsRef<Path>) -> Result<Self> {
        Self::open_with(src, path.as_ref(), true)
    }

    fn open_with(mut src: R, path: &Path, force_linear: bool) -> Result<Self> {
        let file_len = src.seek(SeekFrom::End(0)).map_err(|e| DataError::io(path, e))?;
        src.seek(SeekFrom::Start(0)).map_err(|e| DataError::io(path, e))?;
        let mut bag = Bag {
            src,
            path: path.to_path_buf(),
            file_len,
            indexed: false,
            connections: BTreeMap::new(),
            chunks: Vec::new(),
            index: Vec::new(),
            cache: Vec::new(),
            cache_budget: DEFAULT_CACHE_BYTES,
        };
        bag.check_magic()?;
        let header = bag.read_file_record(MAGIC.len() as u64)?;
        let place = bag.place(MAGIC.len() as u64);
        if header.header.op != Op::BagHeader {
            return Err(
                place.err(format!("expected BAG_HEADER after the magic, found {}", header.header.op.name()))
            );
        }
        let index_pos = header.header.u64("index_pos", &place)?;
        let conn_count = header.header.u32("conn_count", &place)?;
        let chunk_count = header.header.u32("chunk_count", &place)?;
        let first = header.data_pos + header.data_len;
        if index_pos == 0 || force_linear {
            bag.scan(first)?;
        } else {
            // An empty bag's index is empty and ends the file.
            let empty = conn_count == 0 && chunk_count == 0;
            if index_pos < first || index_pos > file_len || (index_pos == file_len && !empty) {
                return Err(place.err(format!(
                    "index_pos {index_pos} lies outside the bag's records ({first}..{file_len}): truncated bag?"
                )));
            }
            bag.read_index(index_pos, conn_count, chunk_count)?;
            bag.indexed = true;
        }
        if let Some(e) = bag.index.iter().find(|e| !bag.connections.contains_key(&e.conn)) {
            return Err(bag
                .place(e.chunk_pos)
                .err(format!("message of connection {} that the bag never defines", e.conn)));
        }
        bag.index.sort_by_key(|e| (e.time, e.chunk_pos, e.offset));
        bag.chunks.sort_by_key(|c| c.pos);
        Ok(bag)
    }

    pub(super) fn place(&self, offset: u64) -> Place<'_> {
        Place { path: &self.path, chunk: None, offset }
    }

    fn io_err(&self, offset: u64, what: &str, e: std::io::Error) -> DataError {
        if e.kind() == std::io::ErrorKind::UnexpectedEof {
            self.place(offset).err(format!("truncated record: the file ends inside its {what}"))
        } else {
            DataError::io(&self.path, e)
        }
    }

    fn check_magic(&mut self) -> Result<()> {
        let mut magic = [0u8; 13];
        let n = read_up_to(&mut self.src, &mut magic).map_err(|e| DataError::io(&self.path, e))?;
        let magic = &magic[..n];
        if magic == MAGIC {
            Ok(())
        } else if magic.starts_with(b"#ROSBAG V") {
            let version = String::from_utf8_lossy(&magic[9..]).trim().to_string();
            Err(DataError::format(
                &self.path,
                format!(
                    "ROS bag format version {version} is not supported (only 2.0); migrate it with `rosbag fix`"
                ),
            ))
        } else {
            Err(DataError::format(&self.path, "not a ROS1 bag: the file does not start with `#ROSBAG V2.0`"))
        }
    }

    fn read_u32_at(&mut self, pos: u64, what: &str) -> Result<u32> {
        let mut b = [0u8; 4];
        self.src.read_exact(&mut b).map_err(|e| self.io_err(pos, what, e))?;
        Ok(u32::from_le_bytes(b))
    }

    /// Reads the header of the top-level record at `pos` and checks its data length against
    /// the file, leaving the source positioned at the start of the data.
    pub(super) fn read_file_record(&mut self, pos: u64) -> Result<FileRecord> {
        self.src.seek(SeekFrom::Start(pos)).map_err(|e| DataError::io(&self.path, e))?;
        let header_len = self.read_u32_at(pos, "header length")? as u64;
        let left = self.file_len.saturating_sub(pos + 4);
        if header_len > left {
            return Err(self.place(pos).err(format!(
                "truncated record: header of {header_len} bytes but the file has only {left} more"
            )));
        }
        if header_len > MAX_HEADER_LEN {
            return Err(self
                .place(pos)
                .err(format!("record header of {header_len} bytes is implausibly long")));
        }
        let mut hbuf = vec![0u8; header_len as usize];
        self.src.read_exact(&mut hbuf).map_err(|e| self.io_err(pos, "header", e))?;
        let header = RecordHeader::parse(&hbuf, &self.place(pos))?;
        let data_len = self.read_u32_at(pos, "data length")? as u64;
        let data_pos = pos + 4 + header_len + 4;
        let left = self.file_len.saturating_sub(data_pos);
        if data_len > left {
            return Err(self.place(pos).err(format!(
                "truncated record: {} data of {data_len} bytes but the file has only {left} more",
                header.op.name()
            )));
        }
        Ok(FileRecord { header, data_pos, data_len })
    }

    /// Reads the data of a non-chunk record (bounded by the file length, already checked).
    pub(super) fn read_data(&mut self, pos: u64, rec: &FileRecord) -> Result<Vec<u8>> {
        if rec.data_len > MAX_RECORD_DATA {
            return Err(self.place(pos).err(format!(
                "{} data of {} bytes is implausibly long",
                rec.header.op.name(),
                rec.data_len
            )));
        }
        let mut data = vec![0u8; rec.data_len as usize];
        self.src.read_exact(&mut data).map_err(|e| self.io_err(pos, "data", e))?;
        Ok(data)
    }

    pub(super) fn chunk_data(&mut self, pos: u64, rec: &FileRecord) -> Result<(Vec<u8>, Compression)> {
        let place = self.place(pos);
        let (compression, size) = chunk_header(&rec.header, &place)?;
        let data = decompress(
            &mut self.src,
            compression,
            rec.data_len,
            size,
            &Place { path: &self.path, chunk: None, offset: pos },
        )?;
        Ok((data, compression))
    }

    pub fn path(&self) -> &Path {
        &self.path
    }
    /// Sets how many bytes of decompressed chunks are kept (at least one chunk always is).
    pub fn set_cache_budget(&mut self, bytes: usize) {
        self.cache_budget = bytes;
    }
    /// Whether the bag was read through its index (false: linear scan).
    pub fn is_indexed(&self) -> bool {
        self.indexed
    }
    pub fn connections(&self) -> impl Iterator<Item = &Arc<Connection>> {
        self.connections.values()
    }
    pub fn connection(&self, id: u32) -> Option<&Arc<Connection>> {
        self.connections.get(&id)
    }
    /// Connections on `topic` (a topic may have several, one per publisher).
    pub fn connections_on(&self, topic: &str) -> Vec<Arc<Connection>> {
        self.connections.values().filter(|c| c.topic == topic).cloned().collect()
    }
    pub fn chunks(&self) -> &[ChunkInfo] {
        &self.chunks
    }
    /// Every message's index entry, in time order.
    pub fn index(&self) -> &[IndexEntry] {
        &self.index
    }
    pub fn message_count(&self) -> usize {
        self.index.len()
    }
    /// Record time of the first message.
    pub fn start_time(&self) -> Option<Time> {
        self.index.first().map(|e| e.time)
    }
    /// Record time of the last message.
    pub fn end_time(&self) -> Option<Time> {
        self.index.last().map(|e| e.time)
    }
    /// Chunk count per compression kind.
    pub fn compression_counts(&self) -> BTreeMap<String, usize> {
        count_kinds(self.chunks.iter().map(|c| c.compression))
    }

    /// Topics with type and message count, sorted by topic (one row per topic and type).
    pub fn topics(&self) -> Vec<TopicInfo> {
        let mut per_conn: BTreeMap<u32, u64> = BTreeMap::new();
        for e in &self.index {
            *per_conn.entry(e.conn).or_insert(0) += 1;
        }
        let mut rows: BTreeMap<(String, String), u64> = BTreeMap::new();
        for c in self.connections.values() {
            *rows.entry((c.topic.clone(), c.msg_type.clone())).or_insert(0) +=
                per_conn.get(&c.id).copied().unwrap_or(0);
        }
        rows.into_iter()
            .map(|((topic, msg_type), messages)| TopicInfo { topic, msg_type, messages })
            .collect()
    }

    /// Index entries of the messages on `topics`, in time order.
    pub fn entries_on(&self, topics: &[&str]) -> Vec<IndexEntry> {
        let conns: Vec<u32> =
            self.connections.values().filter(|c| topics.contains(&c.topic.as_str())).map(|c| c.id).collect();
        self.index.iter().filter(|e| conns.contains(&e.conn)).copied().collect()
    }

    /// The uncompressed data of the chunk at `pos`, from a small cache.
    fn chunk(&mut self, pos: u64) -> Result<Arc<[u8]>> {
        if let Some(i) = self.cache.iter().position(|(p, _)| *p == pos) {
            let hit = self.cache.remove(i);
            let data = hit.1.clone();
            self.cache.push(hit);
            return Ok(data);
        }
        let rec = self.read_file_record(pos)?;
        if rec.header.op != Op::Chunk {
            return Err(self
                .place(pos)
                .err(format!("expected a CHUNK record, found {}", rec.header.op.name())));
        }
        let (data, _) = self.chunk_data(pos, &rec)?;
        let data: Arc<[u8]> = data.into();
        let mut held: usize = self.cache.iter().map(|(_, d)| d.len()).sum();
        while !self.cache.is_empty() && held + data.len() > self.cache_budget {
            held -= self.cache.remove(0).1.len();
        }
        self.cache.push((pos, data.clone()));
        Ok(data)
    }

    /// Runs `f` on the connection, record time and serialized bytes of the message an index
    /// entry points at, without copying them out of the chunk.
    pub fn with_message<T>(
        &mut self,
        entry: &IndexEntry,
        f: impl FnOnce(&Arc<Connection>, Time, &[u8]) -> T,
    ) -> Result<T> {
        let chunk = self.chunk(entry.chunk_pos)?;
        let place = Place { path: &self.path, chunk: Some(entry.chunk_pos), offset: entry.offset as u64 };
        let r = read_slice_record(&chunk, entry.offset as usize, &place)?;
        if r.header.op != Op::MessageData {
            return Err(
                place.err(format!("index points at a {} record, not MESSAGE_DATA", r.header.op.name()))
            );
        }
        let conn = r.header.u32("conn", &place)?;
        if conn != entry.conn {
            return Err(
                place.err(format!("message of connection {conn} where the index says {}", entry.conn))
            );
        }
        let time = r.header.time("time", &place)?;
        let connection =
            self.connections.get(&conn).ok_or_else(|| place.err(format!("unknown connection {conn}")))?;
        Ok(f(connection, time, r.data))
    }

    /// Reads the message an index entry points at.
    pub fn read(&mut self, entry: &IndexEntry) -> Result<BagMessage> {
        self.with_message(entry, |c, time, data| BagMessage {
            time,
            connection: c.clone(),
            data: data.to_vec(),
        })
    }

    /// Messages in time order, all of them or those on `topics`.
    pub fn messages(&mut self, topics: Option<&[&str]>) -> Messages<'_, R> {
        let entries = match topics {
            Some(t) => self.entries_on(t),
            None => self.index.clone(),
        };
        Messages { bag: self, entries: entries.into_iter() }
    }
}

/// Iterator over a bag's messages in time order; decompresses one chunk at a time.
pub struct Messages<'b, R> {
    bag: &'b mut Bag<R>,
    entries: std::vec::IntoIter<IndexEntry>,
}

impl<R: Read + Seek> Iterator for Messages<'_, R> {
    type Item = Result<BagMessage>;
    fn next(&mut self) -> Option<Self::Item> {
        let e = self.entries.next()?;
        Some(self.bag.read(&e))
    }
    fn size_hint(&self) -> (usize, Option<usize>) {
        self.entries.size_hint()
    }
}

/// Like `read_exact` but returns how much was read when the source ends early.
fn read_up_to<R: Read>(src: &mut R, buf: &mut [u8]) -> std::io::Result<usize> {
    let mut n = 0;
    while n < buf.len() {
        match src.read(&mut buf[n..]) {
            Ok(0) => break,
            Ok(k) => n += k,
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
            Err(e) => return Err(e),
        }
    }
    Ok(n)
}

/// What [`walk_bytes`] found.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct WalkSummary {
    pub connections: usize,
    pub chunks: usize,
    pub messages: usize,
    pub message_bytes: u64,
}

/// Parses a whole bag held in memory and reads every message: the entry point for fuzzing
/// the record parser. `linear` forces the linear scan instead of the index.
pub fn walk_bytes(bytes: &[u8], linear: bool) -> Result<WalkSummary> {
    let name = Path::new("<memory>");
    let cursor = std::io::Cursor::new(bytes);
    let mut bag =
        if linear { Bag::from_reader_linear(cursor, name)? } else { Bag::from_reader(cursor, name)? };
    let mut s =
        WalkSummary { connections: bag.connections.len(), chunks: bag.chunks.len(), ..Default::default() };
    for m in bag.messages(None) {
        let m = m?;
        s.messages += 1;
        s.message_bytes += m.data.len() as u64;
    }
    Ok(s)
}
