//! ROS 2 bags (rosbag2, docs/datasets.md): a bag folder (`metadata.yaml` and its storage files)
//! or one storage file, with MCAP storage ([`mcap_file`]) or SQLite storage ([`sqlite_file`]).
//! Messages are CDR ([`crate::rosbag::cdr`]); the decoders of images, camera info, poses and
//! transforms are the ROS 1 ones over that serialization, so a ROS 2 bag is an
//! [`RgbdSource`](crate::frame::RgbdSource) through [`RgbdBag`](crate::rosbag::RgbdBag).
//!
//! Memory stays bounded: an MCAP file is memory-mapped and one decompressed chunk is kept;
//! SQLite rows are read one message at a time.

pub mod mcap_file;
pub mod metadata;
pub mod sqlite_file;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use crate::error::{DataError, Result};
use crate::inspect::{DatasetFormat, InspectReport, TopicInfo};
use crate::rosbag::store::{MessageStore, Serialization};
use crate::rosbag::wire::ros1_type_name;

use mcap_file::McapFile;
use metadata::{Metadata, Storage};
use sqlite_file::SqliteFile;

/// The first bytes of an MCAP file.
pub const MCAP_MAGIC: &[u8] = b"\x89MCAP0\r\n";
/// The first bytes of an SQLite 3 database.
pub const SQLITE_MAGIC: &[u8] = b"SQLite format 3\0";

/// A topic of a storage file, in the bag's own spelling.
#[derive(Debug, Clone, PartialEq)]
pub struct Topic2 {
    pub name: String,
    /// ROS 2 spelling (`sensor_msgs/msg/Image`).
    pub msg_type: String,
    /// `cdr` for every bag matmap decodes.
    pub serialization: String,
    pub messages: u64,
}

/// Where a message lies in its storage file.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Key {
    /// The `index`-th message of chunk `chunk`.
    Mcap { chunk: u32, index: u32 },
    /// The row id in `messages`.
    Sqlite { id: i64 },
}

/// A storage file's topics and each message as (topic index, entry), in log-time order.
pub type Listing = (Vec<Topic2>, Vec<(u32, Entry2)>);

/// One message of a ROS 2 bag.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Entry2 {
    pub file: u32,
    /// Receive time (ns since the epoch).
    pub log_time_ns: u64,
    pub key: Key,
}

enum File2 {
    Mcap(Box<McapFile>),
    Sqlite(SqliteFile),
}

/// An open ROS 2 bag.
pub struct Bag2 {
    path: PathBuf,
    storage: Storage,
    files: Vec<File2>,
    /// Per file: its topics and each message's (topic index, entry) in log-time order.
    topics: Vec<Vec<Topic2>>,
    messages: Vec<Vec<(u32, Entry2)>>,
}

/// Whether `path` looks like a ROS 2 bag: a folder with `metadata.yaml`, or an MCAP or SQLite file.
pub fn is_rosbag2(path: &Path) -> bool {
    if path.is_dir() {
        return path.join("metadata.yaml").is_file();
    }
    path.is_file() && Storage::sniff(path).is_ok()
}

impl Bag2 {
    /// Opens a bag folder (through its `metadata.yaml`) or a single `.mcap` / `.db3` file.
    pub fn open(path: &Path) -> Result<Bag2> {
        let (storage, paths) = if path.is_dir() {
            let meta = Metadata::read(&path.join("metadata.yaml"))?;
            let paths: Vec<PathBuf> = meta.relative_file_paths.iter().map(|p| path.join(p)).collect();
            (meta.storage, paths)
        } else if path.is_file() {
            (Storage::sniff(path)?, vec![path.to_path_buf()])
        } else {
            return Err(DataError::format(path, "no such file or folder"));
        };
        let mut bag = Bag2 {
            path: path.to_path_buf(),
            storage,
            files: Vec::new(),
            topics: Vec::new(),
            messages: Vec::new(),
        };
        for p in &paths {
            if !p.is_file() {
                return Err(DataError::format(p, "storage file listed in metadata.yaml is missing"));
            }
            let file = match storage {
                Storage::Mcap => File2::Mcap(Box::new(McapFile::open(p)?)),
                Storage::Sqlite3 => File2::Sqlite(SqliteFile::open(p)?),
            };
            let k = bag.files.len() as u32;
            let (topics, messages) = match &file {
                File2::Mcap(f) => f.listing(k),
                File2::Sqlite(f) => f.listing(k)?,
            };
            for t in &topics {
                if t.serialization != "cdr" {
                    return Err(DataError::format(
                        p,
                        format!("topic {} is serialized as `{}`, not cdr", t.name, t.serialization),
                    ));
                }
            }
            bag.files.push(file);
            bag.topics.push(topics);
            bag.messages.push(messages);
        }
        Ok(bag)
    }

    pub fn path(&self) -> &Path {
        &self.path
    }

    /// `mcap` or `sqlite3`.
    pub fn storage(&self) -> Storage {
        self.storage
    }

    pub fn file_count(&self) -> usize {
        self.files.len()
    }

    pub fn message_count(&self) -> usize {
        self.messages.iter().map(Vec::len).sum()
    }

    /// Log time (s) of the first and the last message.
    pub fn time_span(&self) -> Option<(f64, f64)> {
        let times = self.messages.iter().flatten().map(|(_, e)| e.log_time_ns);
        let (lo, hi) = times.fold((u64::MAX, 0), |(lo, hi), t| (lo.min(t), hi.max(t)));
        (lo <= hi).then_some((lo as f64 * 1e-9, hi as f64 * 1e-9))
    }

    /// MCAP chunks per compression (`none` for uncompressed); empty for SQLite storage.
    pub fn compression_counts(&self) -> BTreeMap<String, usize> {
        let mut out = BTreeMap::new();
        for f in &self.files {
            if let File2::Mcap(m) = f {
                for c in m.chunk_compressions() {
                    *out.entry(if c.is_empty() { "none".to_string() } else { c.to_string() }).or_insert(0) +=
                        1;
                }
            }
        }
        out
    }

    pub fn chunk_count(&self) -> usize {
        self.files.iter().map(|f| if let File2::Mcap(m) = f { m.chunk_count() } else { 0 }).sum()
    }
}

impl MessageStore for Bag2 {
    type Entry = Entry2;
    fn origin(&self) -> &Path {
        &self.path
    }
    fn serialization(&self) -> Serialization {
        Serialization::Cdr
    }
    fn topic_list(&self) -> Vec<TopicInfo> {
        let mut rows: BTreeMap<(String, String), u64> = BTreeMap::new();
        for t in self.topics.iter().flatten() {
            *rows.entry((t.name.clone(), ros1_type_name(&t.msg_type))).or_insert(0) += t.messages;
        }
        rows.into_iter()
            .map(|((topic, msg_type), messages)| TopicInfo { topic, msg_type, messages })
            .collect()
    }
    fn entries(&self, topics: &[&str]) -> Vec<(Entry2, String)> {
        let mut out: Vec<(Entry2, String)> = Vec::new();
        for (f, msgs) in self.messages.iter().enumerate() {
            let names = &self.topics[f];
            out.extend(
                msgs.iter()
                    .filter(|(t, _)| topics.contains(&names[*t as usize].name.as_str()))
                    .map(|(t, e)| (*e, names[*t as usize].name.clone())),
            );
        }
        // Stable: a file's own order breaks ties of equal log time.
        out.sort_by_key(|(e, _)| (e.log_time_ns, e.file));
        out
    }
    fn with_data<T>(&mut self, entry: &Entry2, f: impl FnOnce(&[u8]) -> T) -> Result<T> {
        match (self.files.get_mut(entry.file as usize), entry.key) {
            (Some(File2::Mcap(m)), Key::Mcap { chunk, index }) => m.with_message(chunk, index, f),
            (Some(File2::Sqlite(s)), Key::Sqlite { id }) => s.with_message(id, f),
            _ => Err(DataError::format(&self.path, "message entry does not belong to this bag")),
        }
    }
    fn check_definitions(&self, _topic: &str) -> Result<()> {
        Ok(())
    }
}

/// `matmap data inspect` of a ROS 2 bag: storage, files, topics with type and message count,
/// MCAP chunks and their compression, and the log-time span.
pub fn inspect(path: &Path) -> Result<InspectReport> {
    let bag = Bag2::open(path)?;
    let mut r = InspectReport::new(DatasetFormat::Rosbag2, path);
    r.topics = Some(bag.topic_list());
    r.storage = Some(bag.storage().name().to_string());
    r.files = Some(bag.file_count());
    if bag.storage() == Storage::Mcap {
        r.chunks = Some(bag.chunk_count());
        r.compression = Some(bag.compression_counts());
    }
    if let Some((s, e)) = bag.time_span() {
        r.start = Some(s);
        r.end = Some(e);
    }
    Ok(r)
}
