//! Opening a ROS 2 bag and streaming its messages: a rosbag2 directory (`metadata.yaml`
//! naming `.mcap` or `.db3` files), or a single `.mcap` or `.db3` file.
//!
//! MCAP files are walked record by record from disk (one chunk in memory at a time), the
//! `mcap` crate parsing the records' bodies, [`super::records`] framing them and
//! decompressing chunks (zstd, lz4) with every length bounded: by the file's size, and by
//! [`Bag::max_import_bytes`] for a record, a chunk's records decompressed, a message. A
//! chunk that fails to decompress or parse, or whose header or records claim more than
//! that, is skipped whole; its messages are counted as lost from the message indexes that
//! follow it, or, when the file has a summary, from the summary's per-channel message
//! counts. A bag whose topic has channels of two types, or whose channel id is defined
//! twice differently, is refused. SQLite storage (`.db3`) is read with rusqlite, opened
//! read-only and immutable (no journal or lock files are created beside the bag); a
//! message larger than the cap is skipped and counted as lost.

use super::messages::normalize_type;
use super::records;
use serde::Deserialize;
use std::collections::{BTreeMap, HashMap};
use std::io::{Read, Seek, SeekFrom};
use std::path::{Path, PathBuf};
use vlgloc_core::limits::MAX_IMPORT_BYTES;
use vlgloc_core::{Error, Result};

#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Storage {
    Mcap,
    Sqlite3,
}

impl Storage {
    pub fn name(self) -> &'static str {
        match self {
            Storage::Mcap => "mcap",
            Storage::Sqlite3 => "sqlite3",
        }
    }
}

/// One topic of a bag.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct TopicInfo {
    pub name: String,
    /// e.g. `sensor_msgs/msg/LaserScan`.
    pub type_name: String,
    /// e.g. `cdr`.
    pub serialization: String,
    pub count: u64,
}

/// A bag, opened: its files and topics.
#[derive(Clone, Debug)]
pub struct Bag {
    pub path: PathBuf,
    pub storage: Storage,
    pub files: Vec<PathBuf>,
    /// Sorted by name.
    pub topics: Vec<TopicInfo>,
    /// The most bytes one record may hold: an MCAP record, a chunk's records
    /// decompressed, a message, a camera image decoded ([`MAX_IMPORT_BYTES`] unless
    /// opened with [`Bag::open_within`]).
    pub max_import_bytes: u64,
}

/// One message as stored.
#[derive(Clone, Copy, Debug)]
pub struct RawMessage<'a> {
    pub topic: &'a str,
    pub type_name: &'a str,
    /// When the recorder received it, nanoseconds since the epoch.
    pub log_time_ns: u64,
    pub data: &'a [u8],
}

/// What a pass over the messages met besides the messages.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize)]
pub struct ReadReport {
    /// Messages handed to the visitor.
    pub messages: u64,
    /// Damaged chunks or records skipped, each described with the file and byte offset.
    pub damage: Vec<String>,
    /// Messages lost to the damage, per topic (topics not asked for included).
    pub lost: BTreeMap<String, u64>,
    /// Whether some loss could not be counted (no message index and no summary).
    pub lost_uncounted: bool,
}

impl ReadReport {
    pub fn lost_total(&self) -> u64 {
        self.lost.values().sum()
    }
}

#[derive(Deserialize)]
struct MetadataFile {
    rosbag2_bagfile_information: BagInformation,
}

#[derive(Deserialize)]
struct BagInformation {
    storage_identifier: String,
    #[serde(default)]
    relative_file_paths: Vec<String>,
    #[serde(default)]
    compression_format: Option<String>,
    #[serde(default)]
    compression_mode: Option<String>,
}

const METADATA: &str = "metadata.yaml";

impl Bag {
    /// Open a bag directory or a single `.mcap` / `.db3` file and list its topics.
    pub fn open(path: &Path) -> Result<Bag> {
        Bag::open_within(path, MAX_IMPORT_BYTES)
    }

    /// [`Bag::open`], with records of at most `max_import_bytes` read.
    pub fn open_within(path: &Path, max_import_bytes: u64) -> Result<Bag> {
        let at = path.display().to_string();
        if !path.exists() {
            return Err(Error::invalid(format!(
                "{at}: no such bag (directory or file)"
            )));
        }
        let (storage, files) = if path.is_dir() {
            let meta_path = path.join(METADATA);
            if meta_path.exists() {
                files_of_metadata(path, &meta_path)?
            } else {
                // No metadata.yaml: the storage files in the directory, by name.
                files_in_directory(path, &at)?
            }
        } else if path.file_name().is_some_and(|n| n == METADATA) {
            return Bag::open_within(path.parent().unwrap_or(Path::new(".")), max_import_bytes);
        } else {
            match storage_of(path) {
                Some(s) => (s, vec![path.to_path_buf()]),
                None => {
                    return Err(Error::invalid(format!(
                        "{at}: not a bag: give a rosbag2 directory, a .mcap or a .db3 file"
                    )));
                }
            }
        };
        let topics = topics_of_files(storage, &files, max_import_bytes)?;
        Ok(Bag {
            path: path.to_path_buf(),
            storage,
            files,
            topics,
            max_import_bytes,
        })
    }

    pub fn topic(&self, name: &str) -> Option<&TopicInfo> {
        self.topics.iter().find(|t| t.name == name)
    }

    /// Hand every message of the topics `wanted` accepts to `visit`, in storage order
    /// (file by file; within a file, as recorded).
    pub fn read(
        &self,
        wanted: &dyn Fn(&str) -> bool,
        visit: &mut dyn FnMut(RawMessage) -> Result<()>,
    ) -> Result<ReadReport> {
        let mut report = ReadReport::default();
        for f in &self.files {
            match self.storage {
                Storage::Mcap => read_mcap(f, self.max_import_bytes, wanted, visit, &mut report)?,
                Storage::Sqlite3 => {
                    read_sqlite(f, self.max_import_bytes, wanted, visit, &mut report)?
                }
            }
        }
        Ok(report)
    }
}

fn storage_of(p: &Path) -> Option<Storage> {
    match p.extension()?.to_str()? {
        "mcap" => Some(Storage::Mcap),
        "db3" => Some(Storage::Sqlite3),
        _ => None,
    }
}

/// The storage and files a bag directory's `metadata.yaml` names (checked: uncompressed,
/// a storage vlgloc reads, files that exist).
fn files_of_metadata(path: &Path, meta_path: &Path) -> Result<(Storage, Vec<PathBuf>)> {
    let text = std::fs::read_to_string(meta_path).map_err(|e| Error::io(meta_path, e))?;
    let meta: MetadataFile = serde_yaml_ng::from_str(&text)
        .map_err(|e| Error::format(meta_path.display().to_string(), e.to_string()))?;
    let info = meta.rosbag2_bagfile_information;
    let compressed = |s: &Option<String>| {
        s.as_deref()
            .is_some_and(|v| !v.is_empty() && !v.eq_ignore_ascii_case("none"))
    };
    if compressed(&info.compression_mode) || compressed(&info.compression_format) {
        return Err(Error::format(
            meta_path.display().to_string(),
            format!(
                "the bag is compressed (mode {:?}, format {:?}): vlgloc reads uncompressed rosbag2 files and MCAP's own chunk compression; convert it first (`ros2 bag convert` with an output without compression, or record with the mcap storage's chunk compression)",
                info.compression_mode.unwrap_or_default(),
                info.compression_format.unwrap_or_default()
            ),
        ));
    }
    let storage = match info.storage_identifier.as_str() {
        "mcap" => Storage::Mcap,
        "sqlite3" => Storage::Sqlite3,
        other => {
            return Err(Error::format(
                meta_path.display().to_string(),
                format!("storage_identifier {other:?}: vlgloc reads \"mcap\" and \"sqlite3\""),
            ));
        }
    };
    let files: Vec<PathBuf> = info
        .relative_file_paths
        .iter()
        .map(|f| path.join(f))
        .collect();
    if files.is_empty() {
        return Err(Error::format(
            meta_path.display().to_string(),
            "relative_file_paths is empty: the bag has no storage file",
        ));
    }
    if let Some(missing) = files.iter().find(|f| !f.exists()) {
        return Err(Error::format(
            meta_path.display().to_string(),
            format!("names {} which does not exist", missing.display()),
        ));
    }
    Ok((storage, files))
}

/// The storage files of a directory without `metadata.yaml`: those of the storage of the
/// first by name.
fn files_in_directory(path: &Path, at: &str) -> Result<(Storage, Vec<PathBuf>)> {
    let mut files: Vec<PathBuf> = std::fs::read_dir(path)
        .map_err(|e| Error::io(path, e))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| storage_of(p).is_some())
        .collect();
    files.sort();
    let Some(first) = files.first() else {
        return Err(Error::invalid(format!(
            "{at}: not a rosbag2 directory (no {METADATA} and no .mcap or .db3 file)"
        )));
    };
    let storage = storage_of(first).expect("filtered");
    files.retain(|f| storage_of(f) == Some(storage));
    Ok((storage, files))
}

/// The topics of a bag's files, sorted by name; a topic's counts add up over the files.
fn topics_of_files(
    storage: Storage,
    files: &[PathBuf],
    max_import_bytes: u64,
) -> Result<Vec<TopicInfo>> {
    let mut topics: BTreeMap<String, TopicInfo> = BTreeMap::new();
    for f in files {
        let found = match storage {
            Storage::Mcap => mcap_topics(f, max_import_bytes)?,
            Storage::Sqlite3 => sqlite_topics(f)?,
        };
        for t in found {
            match topics.get_mut(&t.name) {
                Some(have) if normalize_type(&have.type_name) != normalize_type(&t.type_name) => {
                    return Err(Error::format(
                        f.display().to_string(),
                        format!(
                            "topic {} has type {} here and {} in an earlier file",
                            t.name, t.type_name, have.type_name
                        ),
                    ));
                }
                Some(have) => have.count += t.count,
                None => {
                    topics.insert(t.name.clone(), t);
                }
            }
        }
    }
    Ok(topics.into_values().collect())
}

// ---------------------------------------------------------------------------------------
// MCAP

const MCAP_MAGIC: &[u8; 8] = b"\x89MCAP0\r\n";

/// A channel's (topic, type name, message encoding).
type ChannelInfo = (String, String, String);

/// Called with each message's channel, log time and data.
type EachMessage<'a> = dyn FnMut(&ChannelInfo, u64, &[u8]) -> Result<()> + 'a;

#[derive(Clone, Default)]
struct Channels {
    /// schema id → type name
    schemas: HashMap<u16, String>,
    /// channel id → (topic, type name, message encoding)
    channels: HashMap<u16, ChannelInfo>,
}

impl Channels {
    /// Note a schema or a channel; an error when a channel id is defined again as another
    /// topic, type or encoding (a type not yet known matches any).
    fn add(&mut self, record: &mcap::records::Record) -> std::result::Result<(), String> {
        match record {
            mcap::records::Record::Schema { header, .. } => {
                self.schemas.insert(header.id, header.name.clone());
            }
            mcap::records::Record::Channel(c) => {
                let type_name = self.schemas.get(&c.schema_id).cloned().unwrap_or_default();
                let new = (c.topic.clone(), type_name, c.message_encoding.clone());
                if let Some(old) = self.channels.get(&c.id) {
                    let types_agree = old.1 == new.1 || old.1.is_empty() || new.1.is_empty();
                    if old.0 != new.0 || old.2 != new.2 || !types_agree {
                        return Err(format!(
                            "channel {} is defined as {} ({}, {}) and again as {} ({}, {})",
                            c.id, old.0, old.1, old.2, new.0, new.1, new.2
                        ));
                    }
                    if new.1.is_empty() {
                        return Ok(());
                    }
                }
                self.channels.insert(c.id, new);
            }
            _ => {}
        }
        Ok(())
    }

    fn topic(&self, channel: u16) -> Option<&ChannelInfo> {
        self.channels.get(&channel)
    }
}

/// The summary section: channels and per-channel message counts, when the file has one.
struct McapSummary {
    channels: Channels,
    counts: Option<BTreeMap<u16, u64>>,
}

/// The summary section of an open MCAP file, when it has a readable one of at most
/// `max_bytes` (a damaged or oversized summary is no summary: the data section is read
/// regardless).
fn mcap_summary(
    file: &mut std::fs::File,
    path: &Path,
    max_bytes: u64,
) -> Result<Option<McapSummary>> {
    let len = file.metadata().map_err(|e| Error::io(path, e))?.len();
    // Footer record (1 + 8 + 20 bytes) and the closing magic.
    if len < 8 + 29 + 8 {
        return Ok(None);
    }
    let mut tail = [0u8; 37];
    file.seek(SeekFrom::Start(len - 37))
        .and_then(|_| file.read_exact(&mut tail))
        .map_err(|e| Error::io(path, e))?;
    if &tail[29..] != MCAP_MAGIC || tail[0] != records::OP_FOOTER {
        return Ok(None);
    }
    let summary_start = u64::from_le_bytes(tail[9..17].try_into().expect("8 bytes"));
    let footer_at = len - 37;
    if summary_start < 8 || summary_start >= footer_at || footer_at - summary_start > max_bytes {
        return Ok(None);
    }
    let mut bytes = vec![0u8; (footer_at - summary_start) as usize];
    file.seek(SeekFrom::Start(summary_start))
        .and_then(|_| file.read_exact(&mut bytes))
        .map_err(|e| Error::io(path, e))?;
    let mut channels = Channels::default();
    let mut counts = None;
    for framed in records::frames(&bytes) {
        let Ok((op, _, body)) = framed else {
            return Ok(None);
        };
        if !matches!(
            op,
            records::OP_SCHEMA | records::OP_CHANNEL | records::OP_STATISTICS
        ) {
            continue;
        }
        let Ok(record) = records::parse(op, body) else {
            return Ok(None);
        };
        if let mcap::records::Record::Statistics(s) = &record {
            counts = Some(s.channel_message_counts.clone());
        }
        if channels.add(&record).is_err() {
            return Ok(None);
        }
    }
    Ok(Some(McapSummary { channels, counts }))
}

fn open_mcap(path: &Path) -> Result<std::fs::File> {
    let mut file = std::fs::File::open(path).map_err(|e| Error::io(path, e))?;
    let mut magic = [0u8; 8];
    file.read_exact(&mut magic)
        .map_err(|e| Error::format(path.display().to_string(), format!("not an MCAP file: {e}")))?;
    if &magic != MCAP_MAGIC {
        return Err(Error::format(
            path.display().to_string(),
            "not an MCAP file (bad magic bytes)",
        ));
    }
    Ok(file)
}

fn mcap_topics(path: &Path, max_bytes: u64) -> Result<Vec<TopicInfo>> {
    let mut file = open_mcap(path)?;
    if let Some(s) = mcap_summary(&mut file, path, max_bytes)?
        && let Some(counts) = &s.counts
    {
        let out: Vec<TopicInfo> = s
            .channels
            .channels
            .iter()
            .map(|(id, (topic, ty, enc))| TopicInfo {
                name: topic.clone(),
                type_name: ty.clone(),
                serialization: enc.clone(),
                count: counts.get(id).copied().unwrap_or(0),
            })
            .collect();
        return merge_same_topic(out, path);
    }
    // No summary (e.g. a recording cut short): count by reading the data section.
    let mut counts: BTreeMap<ChannelInfo, u64> = BTreeMap::new();
    let mut report = ReadReport::default();
    walk_mcap(path, None, max_bytes, &mut report, &mut |ch, _, _| {
        *counts.entry(ch.clone()).or_default() += 1;
        Ok(())
    })?;
    let out: Vec<TopicInfo> = counts
        .into_iter()
        .map(|((name, type_name, serialization), count)| TopicInfo {
            name,
            type_name,
            serialization,
            count,
        })
        .collect();
    merge_same_topic(out, path)
}

/// One entry per topic, sorted by name, the counts of its channels added up; an error
/// naming the topic when its channels differ in type or encoding (the import would read
/// one type's messages as the other's).
fn merge_same_topic(mut topics: Vec<TopicInfo>, path: &Path) -> Result<Vec<TopicInfo>> {
    topics.sort_by(|a, b| a.name.cmp(&b.name));
    let mut merged: Vec<TopicInfo> = vec![];
    for t in topics {
        match merged.last_mut() {
            Some(last) if last.name == t.name => {
                let same_type = normalize_type(&last.type_name) == normalize_type(&t.type_name);
                if !same_type || last.serialization != t.serialization {
                    return Err(Error::format(
                        path.display().to_string(),
                        format!(
                            "topic {} has channels of two types: {} ({}) and {} ({}); vlgloc reads one type per topic",
                            t.name,
                            last.type_name,
                            last.serialization,
                            t.type_name,
                            t.serialization
                        ),
                    ));
                }
                last.count += t.count;
            }
            _ => merged.push(t),
        }
    }
    Ok(merged)
}

fn read_mcap(
    path: &Path,
    max_bytes: u64,
    wanted: &dyn Fn(&str) -> bool,
    visit: &mut dyn FnMut(RawMessage) -> Result<()>,
    report: &mut ReadReport,
) -> Result<()> {
    let mut file = open_mcap(path)?;
    let summary = mcap_summary(&mut file, path, max_bytes)?;
    let mut file_report = ReadReport::default();
    let mut read_per_channel: BTreeMap<ChannelInfo, u64> = BTreeMap::new();
    let known = summary.as_ref().map(|s| &s.channels);
    walk_mcap(
        path,
        known,
        max_bytes,
        &mut file_report,
        &mut |ch, log_time, data| {
            *read_per_channel.entry(ch.clone()).or_default() += 1;
            if wanted(&ch.0) {
                visit(RawMessage {
                    topic: &ch.0,
                    type_name: &ch.1,
                    log_time_ns: log_time,
                    data,
                })?;
            }
            Ok(())
        },
    )?;
    // With a summary, the loss is exact: what the summary counted minus what was read.
    if !file_report.damage.is_empty()
        && let Some(s) = &summary
        && let Some(counts) = &s.counts
    {
        let mut lost: BTreeMap<String, u64> = BTreeMap::new();
        for (id, n) in counts {
            if let Some(ch) = s.channels.topic(*id) {
                let read = read_per_channel.get(ch).copied().unwrap_or(0);
                let l = n.saturating_sub(read);
                if l > 0 {
                    *lost.entry(ch.0.clone()).or_default() += l;
                }
            }
        }
        file_report.lost = lost;
        file_report.lost_uncounted = false;
    }
    report.messages += read_per_channel
        .iter()
        .filter(|(ch, _)| wanted(&ch.0))
        .map(|(_, n)| n)
        .sum::<u64>();
    report.damage.extend(file_report.damage);
    for (t, n) in file_report.lost {
        *report.lost.entry(t).or_default() += n;
    }
    report.lost_uncounted |= file_report.lost_uncounted;
    Ok(())
}

/// Walk the data section of an MCAP file, calling `each((topic, type, encoding), log_time,
/// data)` for every message readable. `known`: the summary's channels, so that messages
/// stay attributed when the chunk that defined their channel is the damaged one. A record
/// or a chunk's records of more than `max_bytes` are skipped as damage.
fn walk_mcap(
    path: &Path,
    known: Option<&Channels>,
    max_bytes: u64,
    report: &mut ReadReport,
    each: &mut EachMessage,
) -> Result<()> {
    let at = path.display().to_string();
    let mut file = open_mcap(path)?;
    let len = file.metadata().map_err(|e| Error::io(path, e))?.len();
    let mut reader = std::io::BufReader::with_capacity(1 << 20, &mut file);
    let mut walk = Walk {
        at: at.clone(),
        max_bytes,
        channels: known.cloned().unwrap_or_default(),
        report,
        each,
        after_damaged_chunk: false,
        damaged_chunk_counted: false,
    };
    let mut pos = 8u64;
    let framing = Framing {
        path,
        at: &at,
        len,
        max_bytes,
    };
    while let Some((op, record_at, body)) =
        framing.next_record(&mut reader, &mut pos, walk.report)?
    {
        walk.record(op, record_at, body.as_deref())?;
    }
    walk.close_damaged_chunk();
    Ok(())
}

/// A pass over a data section: the channels so far and the damage met.
struct Walk<'w, 'e> {
    at: String,
    max_bytes: u64,
    channels: Channels,
    report: &'w mut ReadReport,
    each: &'w mut EachMessage<'e>,
    /// The last chunk was damaged: the message indexes after it count its messages.
    after_damaged_chunk: bool,
    damaged_chunk_counted: bool,
}

impl Walk<'_, '_> {
    /// A record of the data section at byte `record_at`; `body` `None`: one too large to
    /// read (already reported as damage).
    fn record(&mut self, op: u8, record_at: u64, body: Option<&[u8]>) -> Result<()> {
        if op != records::OP_MESSAGE_INDEX {
            self.close_damaged_chunk();
        }
        let Some(body) = body else {
            match op {
                records::OP_CHUNK => self.chunk_lost(),
                records::OP_MESSAGE => self.report.lost_uncounted = true,
                _ => {}
            }
            return Ok(());
        };
        let record = match records::parse(op, body) {
            Ok(r) => r,
            Err(e) => {
                self.report.damage.push(format!(
                    "{}: byte {record_at}: an unreadable record (opcode 0x{op:02x}): {e}",
                    self.at
                ));
                match op {
                    records::OP_CHUNK => self.chunk_lost(),
                    records::OP_MESSAGE => self.report.lost_uncounted = true,
                    _ => {}
                }
                return Ok(());
            }
        };
        match record {
            mcap::records::Record::Message { header, data } => {
                self.message(header.channel_id, header.log_time, &data)
            }
            mcap::records::Record::Chunk { header, data } => {
                self.chunk(record_at, body.len(), &header, &data)
            }
            mcap::records::Record::MessageIndex(index) => {
                if self.after_damaged_chunk {
                    let topic = self
                        .channels
                        .topic(index.channel_id)
                        .map(|c| c.0.clone())
                        .unwrap_or_else(|| format!("channel {}", index.channel_id));
                    *self.report.lost.entry(topic).or_default() += index.records.len() as u64;
                    self.damaged_chunk_counted = true;
                }
                Ok(())
            }
            other => self.define(record_at, &other),
        }
    }

    fn message(&mut self, channel: u16, log_time: u64, data: &[u8]) -> Result<()> {
        match self.channels.topic(channel) {
            Some(ch) => (self.each)(ch, log_time, data),
            None => Ok(()),
        }
    }

    fn define(&mut self, record_at: u64, record: &mcap::records::Record) -> Result<()> {
        self.channels
            .add(record)
            .map_err(|e| Error::format(format!("{}: byte {record_at}", self.at), e))
    }

    /// A chunk: its records decompressed and parsed, then handed on; a chunk that cannot
    /// be read whole is skipped.
    fn chunk(
        &mut self,
        record_at: u64,
        body_len: usize,
        header: &mcap::records::ChunkHeader,
        data: &[u8],
    ) -> Result<()> {
        let skip = |walk: &mut Self, why: String| {
            walk.report.damage.push(format!(
                "{}: byte {record_at}: a damaged chunk of {body_len} bytes skipped ({why})",
                walk.at
            ));
            walk.chunk_lost();
        };
        let bytes = match records::chunk_data(header, data, self.max_bytes) {
            Ok(b) => b,
            Err(why) => {
                skip(self, why);
                return Ok(());
            }
        };
        let mut inner = vec![];
        for framed in records::frames(&bytes) {
            let (op, offset, body) = match framed {
                Ok(f) => f,
                Err(why) => {
                    skip(self, format!("its records: {why}"));
                    return Ok(());
                }
            };
            if !matches!(
                op,
                records::OP_SCHEMA | records::OP_CHANNEL | records::OP_MESSAGE
            ) {
                continue;
            }
            match records::parse(op, body) {
                Ok(r) => inner.push(r),
                Err(why) => {
                    skip(
                        self,
                        format!("its records: byte {offset}: opcode 0x{op:02x}: {why}"),
                    );
                    return Ok(());
                }
            }
        }
        for r in inner {
            match r {
                mcap::records::Record::Message { header, data } => {
                    self.message(header.channel_id, header.log_time, &data)?
                }
                other => self.define(record_at, &other)?,
            }
        }
        Ok(())
    }

    /// A chunk was lost: the message indexes that follow it count its messages.
    fn chunk_lost(&mut self) {
        self.after_damaged_chunk = true;
        self.damaged_chunk_counted = false;
    }

    /// The records after a damaged chunk are no longer its message indexes.
    fn close_damaged_chunk(&mut self) {
        if self.after_damaged_chunk && !self.damaged_chunk_counted {
            self.report.lost_uncounted = true;
        }
        self.after_damaged_chunk = false;
    }
}

/// How the records of a data section are found: the file, its length, the cap on a record.
struct Framing<'a> {
    path: &'a Path,
    at: &'a str,
    len: u64,
    max_bytes: u64,
}

/// A record of the data section: (opcode, offset, body — `None` when too large to read).
type DataRecord = (u8, u64, Option<Vec<u8>>);

impl Framing<'_> {
    /// The next record of the data section that [`walk_mcap`] parses, from byte `*pos` on
    /// (which it advances past the records read); `None` at the end of the data section, or
    /// where a record runs past the end of the file (reported as damage). A record of more
    /// than `max_bytes` is reported and skipped, its body `None`.
    fn next_record(
        &self,
        reader: &mut std::io::BufReader<&mut std::fs::File>,
        pos: &mut u64,
        report: &mut ReadReport,
    ) -> Result<Option<DataRecord>> {
        let (path, at, len, max_bytes) = (self.path, self.at, self.len, self.max_bytes);
        loop {
            let mut head = [0u8; records::RECORD_HEAD];
            if *pos + 9 > len {
                return Ok(None);
            }
            reader
                .read_exact(&mut head)
                .map_err(|e| Error::io(path, e))?;
            let op = head[0];
            let body_len = u64::from_le_bytes(head[1..].try_into().expect("8 bytes"));
            if op == records::OP_DATA_END || op == records::OP_FOOTER {
                return Ok(None);
            }
            if body_len > len - *pos - 9 {
                report.damage.push(format!(
                    "{at}: byte {pos}: a record (opcode 0x{op:02x}) claims {body_len} bytes, past the end of the file; the rest of the file is unreadable"
                ));
                report.lost_uncounted = true;
                return Ok(None);
            }
            let record_at = *pos;
            *pos += 9 + body_len;
            let parsed = matches!(
                op,
                records::OP_SCHEMA
                    | records::OP_CHANNEL
                    | records::OP_MESSAGE
                    | records::OP_CHUNK
                    | records::OP_MESSAGE_INDEX
            );
            if !parsed || body_len > max_bytes {
                reader
                    .seek_relative(body_len as i64)
                    .map_err(|e| Error::io(path, e))?;
                if !parsed {
                    continue;
                }
                report.damage.push(format!(
                    "{at}: byte {record_at}: a record (opcode 0x{op:02x}) of {body_len} bytes skipped: more than the {max_bytes} bytes one record may hold (--max-import-bytes)"
                ));
                return Ok(Some((op, record_at, None)));
            }
            let mut body = vec![0u8; body_len as usize];
            reader
                .read_exact(&mut body)
                .map_err(|e| Error::io(path, e))?;
            return Ok(Some((op, record_at, Some(body))));
        }
    }
}

// ---------------------------------------------------------------------------------------
// SQLite

fn open_sqlite(path: &Path) -> Result<rusqlite::Connection> {
    let abs = std::path::absolute(path).map_err(|e| Error::io(path, e))?;
    // immutable=1: no locking, no journal or WAL files beside the bag (it may be read-only).
    let mut uri = String::from("file:");
    for b in abs.to_string_lossy().bytes() {
        match b {
            b'A'..=b'Z' | b'a'..=b'z' | b'0'..=b'9' | b'/' | b'-' | b'_' | b'.' | b'~' => {
                uri.push(b as char)
            }
            _ => uri.push_str(&format!("%{b:02X}")),
        }
    }
    uri.push_str("?immutable=1");
    rusqlite::Connection::open_with_flags(
        &uri,
        rusqlite::OpenFlags::SQLITE_OPEN_READ_ONLY
            | rusqlite::OpenFlags::SQLITE_OPEN_URI
            | rusqlite::OpenFlags::SQLITE_OPEN_NO_MUTEX,
    )
    .map_err(|e| sqlite_error(path, e))
}

fn sqlite_error(path: &Path, e: rusqlite::Error) -> Error {
    Error::format(path.display().to_string(), format!("SQLite: {e}"))
}

/// A row of `topics`: id, name, type, serialization format.
type TopicRow = (i64, String, String, String);

fn sqlite_topic_rows(conn: &rusqlite::Connection, path: &Path) -> Result<Vec<TopicRow>> {
    let mut stmt = conn
        .prepare("SELECT id, name, type, serialization_format FROM topics ORDER BY id")
        .map_err(|e| sqlite_error(path, e))?;
    let rows = stmt
        .query_map([], |r| Ok((r.get(0)?, r.get(1)?, r.get(2)?, r.get(3)?)))
        .map_err(|e| sqlite_error(path, e))?;
    rows.collect::<std::result::Result<_, _>>()
        .map_err(|e| sqlite_error(path, e))
}

fn sqlite_topics(path: &Path) -> Result<Vec<TopicInfo>> {
    let conn = open_sqlite(path)?;
    let rows = sqlite_topic_rows(&conn, path)?;
    let mut counts: HashMap<i64, u64> = HashMap::new();
    {
        let mut stmt = conn
            .prepare("SELECT topic_id, COUNT(*) FROM messages GROUP BY topic_id")
            .map_err(|e| sqlite_error(path, e))?;
        let mut q = stmt.query([]).map_err(|e| sqlite_error(path, e))?;
        while let Some(r) = q.next().map_err(|e| sqlite_error(path, e))? {
            let id: i64 = r.get(0).map_err(|e| sqlite_error(path, e))?;
            let n: i64 = r.get(1).map_err(|e| sqlite_error(path, e))?;
            counts.insert(id, n.max(0) as u64);
        }
    }
    let out: Vec<TopicInfo> = rows
        .into_iter()
        .map(|(id, name, type_name, serialization)| TopicInfo {
            name,
            type_name,
            serialization,
            count: counts.get(&id).copied().unwrap_or(0),
        })
        .collect();
    merge_same_topic(out, path)
}

fn read_sqlite(
    path: &Path,
    max_bytes: u64,
    wanted: &dyn Fn(&str) -> bool,
    visit: &mut dyn FnMut(RawMessage) -> Result<()>,
    report: &mut ReadReport,
) -> Result<()> {
    let conn = open_sqlite(path)?;
    let topics: HashMap<i64, (String, String)> = sqlite_topic_rows(&conn, path)?
        .into_iter()
        .filter(|(_, name, _, _)| wanted(name))
        .map(|(id, name, ty, _)| (id, (name, ty)))
        .collect();
    if topics.is_empty() {
        return Ok(());
    }
    let ids: Vec<String> = topics.keys().map(|id| id.to_string()).collect();
    // A message over the cap is not loaded: its data comes back NULL, its length says why.
    let sql = format!(
        "SELECT topic_id, timestamp, CASE WHEN length(data) <= ?1 THEN data END, length(data), id FROM messages WHERE topic_id IN ({}) ORDER BY timestamp, id",
        ids.join(",")
    );
    let mut stmt = conn.prepare(&sql).map_err(|e| sqlite_error(path, e))?;
    let cap = i64::try_from(max_bytes).unwrap_or(i64::MAX);
    let mut q = stmt.query([cap]).map_err(|e| sqlite_error(path, e))?;
    while let Some(r) = q.next().map_err(|e| sqlite_error(path, e))? {
        let id: i64 = r.get(0).map_err(|e| sqlite_error(path, e))?;
        let t: i64 = r.get(1).map_err(|e| sqlite_error(path, e))?;
        let (topic, type_name) = &topics[&id];
        let data = r.get_ref(2).map_err(|e| sqlite_error(path, e))?;
        let length: Option<i64> = r.get(3).map_err(|e| sqlite_error(path, e))?;
        if let (rusqlite::types::ValueRef::Null, Some(n)) = (data, length)
            && n > cap
        {
            let row: i64 = r.get(4).map_err(|e| sqlite_error(path, e))?;
            report.damage.push(format!(
                "{}: message {row} of {topic}: {n} bytes, more than the {max_bytes} bytes one message may hold (--max-import-bytes); skipped",
                path.display()
            ));
            *report.lost.entry(topic.clone()).or_default() += 1;
            continue;
        }
        let data = data
            .as_blob()
            .map_err(|e| sqlite_error(path, rusqlite::Error::from(e)))?;
        visit(RawMessage {
            topic,
            type_name,
            log_time_ns: t.max(0) as u64,
            data,
        })?;
        report.messages += 1;
    }
    Ok(())
}
