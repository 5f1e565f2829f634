//! One SQLite storage file (`.db3`) of a ROS 2 bag: the `topics` table (id, name, type,
//! serialization_format, …) and the `messages` table (id, topic_id, timestamp in ns, data).
//! Opened read-only; messages are fetched one row at a time by id.

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use rusqlite::{Connection, OpenFlags};

use crate::error::{DataError, Result};

use super::{Entry2, Key, Listing, Topic2};

pub struct SqliteFile {
    path: PathBuf,
    db: Connection,
}

impl SqliteFile {
    pub fn open(path: &Path) -> Result<SqliteFile> {
        let err = |e: rusqlite::Error| DataError::format(path, format!("SQLite: {e}"));
        let db = Connection::open_with_flags(
            path,
            OpenFlags::SQLITE_OPEN_READ_ONLY | OpenFlags::SQLITE_OPEN_NO_MUTEX,
        )
        .map_err(err)?;
        let mut tables = Vec::new();
        {
            let mut q = db.prepare("SELECT name FROM sqlite_master WHERE type = 'table'").map_err(err)?;
            let rows = q.query_map([], |r| r.get::<_, String>(0)).map_err(err)?;
            for r in rows {
                tables.push(r.map_err(err)?);
            }
        }
        for t in ["topics", "messages"] {
            if !tables.iter().any(|n| n == t) {
                return Err(DataError::format(
                    path,
                    format!("no `{t}` table: not a rosbag2 SQLite file (tables: {})", tables.join(", ")),
                ));
            }
        }
        Ok(SqliteFile { path: path.to_path_buf(), db })
    }

    fn err(&self, e: rusqlite::Error) -> DataError {
        DataError::format(&self.path, format!("SQLite: {e}"))
    }

    /// The topics and each message as (topic index, entry), in timestamp order.
    pub fn listing(&self, file: u32) -> Result<Listing> {
        let mut topics = Vec::new();
        let mut place: HashMap<i64, u32> = HashMap::new();
        let mut q = self
            .db
            .prepare("SELECT id, name, type, serialization_format FROM topics ORDER BY id")
            .map_err(|e| self.err(e))?;
        let rows = q
            .query_map([], |r| {
                Ok((
                    r.get::<_, i64>(0)?,
                    r.get::<_, String>(1)?,
                    r.get::<_, String>(2)?,
                    r.get::<_, String>(3)?,
                ))
            })
            .map_err(|e| self.err(e))?;
        for r in rows {
            let (id, name, msg_type, serialization) = r.map_err(|e| self.err(e))?;
            place.insert(id, topics.len() as u32);
            topics.push(Topic2 { name, msg_type, serialization, messages: 0 });
        }
        let mut messages = Vec::new();
        let mut q = self
            .db
            .prepare("SELECT id, topic_id, timestamp FROM messages ORDER BY timestamp, id")
            .map_err(|e| self.err(e))?;
        let rows = q
            .query_map([], |r| Ok((r.get::<_, i64>(0)?, r.get::<_, i64>(1)?, r.get::<_, i64>(2)?)))
            .map_err(|e| self.err(e))?;
        for r in rows {
            let (id, topic, t) = r.map_err(|e| self.err(e))?;
            let k = *place.get(&topic).ok_or_else(|| {
                DataError::format(
                    &self.path,
                    format!("message {id} names topic id {topic}, which is not in `topics`"),
                )
            })?;
            if t < 0 {
                return Err(DataError::format(
                    &self.path,
                    format!("message {id} has a negative timestamp {t}"),
                ));
            }
            topics[k as usize].messages += 1;
            messages.push((k, Entry2 { file, log_time_ns: t as u64, key: Key::Sqlite { id } }));
        }
        Ok((topics, messages))
    }

    pub fn with_message<T>(&mut self, id: i64, f: impl FnOnce(&[u8]) -> T) -> Result<T> {
        let mut q = self.db.prepare("SELECT data FROM messages WHERE id = ?1").map_err(|e| self.err(e))?;
        let mut rows = q.query([id]).map_err(|e| self.err(e))?;
        let row = rows
            .next()
            .map_err(|e| self.err(e))?
            .ok_or_else(|| DataError::format(&self.path, format!("no message with id {id}")))?;
        let data = row.get_ref(0).map_err(|e| self.err(e))?;
        let blob = data
            .as_blob()
            .map_err(|e| DataError::format(&self.path, format!("message {id}: data is not a blob ({e})")))?;
        Ok(f(blob))
    }
}
