//! The MCAP bag reader: streams messages in log-time order with memory
//! bounded by the chunk size, not by the bag's length.
//!
//! The file is memory-mapped (no heap copy) and walked record by record from
//! the start, so a bag without a summary (a killed recorder) reads just as
//! well as a finished one. Each chunk is decompressed on its own; messages
//! wait in a small heap until the next chunk's start time shows that nothing
//! earlier can follow, which gives exact log-time order whenever each chunk
//! starts no earlier than the messages of the chunks before it that are still
//! pending (true for rosbag2, rosbags and [`BagWriter`](super::BagWriter)
//! bags; otherwise the order is file order within that overlap).
//!
//! Damage: a truncated or corrupt record ends the stream with
//! [`BagError::Truncated`] or [`BagError::Corrupt`] naming its byte offset,
//! after every message before it. Nothing panics on bad input.
//!
//! Unknown schemas: messages of every topic are yielded raw;
//! [`BagMessage::decode_known`] returns [`BagError::UnknownSchema`] for a
//! type pulsar-nav does not know, so a caller can skip those (with a warning)
//! and go on.

use std::cmp::{Ordering, Reverse};
use std::collections::{BTreeMap, BinaryHeap, HashMap};
use std::fs::File;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use super::records::{self, frame, op};
use super::BagError;
use crate::msg::*;

const MAGIC: &[u8] = &[0x89, b'M', b'C', b'A', b'P', 0x30, b'\r', b'\n'];

/// A channel (topic) of the bag with its schema.
#[derive(Clone, Debug, PartialEq)]
pub struct ChannelInfo {
    /// MCAP channel id.
    pub id: u16,
    /// Topic name.
    pub topic: String,
    /// Message encoding (`cdr` for ROS 2).
    pub message_encoding: String,
    /// Schema name, e.g. `pulsar_nav_msgs/msg/PulseArrival` (empty: none).
    pub schema_name: String,
    /// Schema encoding (`ros2msg`).
    pub schema_encoding: String,
    /// Schema text.
    pub schema_text: String,
    /// Channel metadata (`offered_qos_profiles`, `topic_type_hash`).
    pub metadata: BTreeMap<String, String>,
}

/// One message read from a bag.
#[derive(Clone, Debug)]
pub struct BagMessage {
    /// Its channel.
    pub channel: Arc<ChannelInfo>,
    /// Sequence number from the writer.
    pub sequence: u32,
    /// Receive time, ns.
    pub log_time_ns: u64,
    /// Send time, ns.
    pub publish_time_ns: u64,
    /// The CDR payload, with its encapsulation header.
    pub data: Vec<u8>,
}

/// A decoded message of one of the types pulsar-nav knows (the large ones
/// boxed).
#[allow(missing_docs)]
#[derive(Clone, Debug, PartialEq)]
pub enum KnownMessage {
    PulseArrival(PulseArrival),
    NavFix(Box<NavFix>),
    SourceSet(SourceSet),
    Truth(Truth),
    Odometry(Box<Odometry>),
    PoseWithCovarianceStamped(Box<PoseWithCovarianceStamped>),
    DiagnosticArray(DiagnosticArray),
}

impl BagMessage {
    /// Decodes the payload as `T`, checking that the channel's schema is `T`.
    pub fn decode<T: RosMessage>(&self) -> Result<T, BagError> {
        if self.channel.schema_name != T::TYPE_NAME {
            return Err(BagError::WrongType {
                topic: self.channel.topic.clone(),
                schema: self.channel.schema_name.clone(),
                wanted: T::TYPE_NAME,
            });
        }
        from_cdr(&self.data).map_err(|source| BagError::Decode {
            topic: self.channel.topic.clone(),
            log_time_ns: self.log_time_ns,
            source,
        })
    }

    /// Decodes the payload by its schema name; [`BagError::UnknownSchema`]
    /// for a type pulsar-nav does not decode (skip those).
    pub fn decode_known(&self) -> Result<KnownMessage, BagError> {
        if self.channel.message_encoding != "cdr" {
            return Err(self.unknown());
        }
        Ok(match self.channel.schema_name.as_str() {
            PulseArrival::TYPE_NAME => KnownMessage::PulseArrival(self.decode()?),
            NavFix::TYPE_NAME => KnownMessage::NavFix(Box::new(self.decode()?)),
            SourceSet::TYPE_NAME => KnownMessage::SourceSet(self.decode()?),
            Truth::TYPE_NAME => KnownMessage::Truth(self.decode()?),
            Odometry::TYPE_NAME => KnownMessage::Odometry(Box::new(self.decode()?)),
            PoseWithCovarianceStamped::TYPE_NAME => {
                KnownMessage::PoseWithCovarianceStamped(Box::new(self.decode()?))
            }
            DiagnosticArray::TYPE_NAME => KnownMessage::DiagnosticArray(self.decode()?),
            _ => return Err(self.unknown()),
        })
    }

    fn unknown(&self) -> BagError {
        BagError::UnknownSchema {
            topic: self.channel.topic.clone(),
            schema: self.channel.schema_name.clone(),
            encoding: self.channel.message_encoding.clone(),
        }
    }
}

/// An open bag (a `.mcap` file, or a rosbag2 directory with one).
pub struct BagReader {
    path: PathBuf,
    map: Option<memmap2::Mmap>,
    owned: Vec<u8>,
}

impl BagReader {
    /// Opens a `.mcap` file, or a rosbag2 directory holding exactly one.
    pub fn open(path: impl AsRef<Path>) -> Result<BagReader, BagError> {
        let mut path = path.as_ref().to_path_buf();
        if path.is_dir() {
            path = single_mcap_in(&path)?;
        }
        let io = |what| {
            let path = path.clone();
            move |source| BagError::Io { path, what, source }
        };
        let file = File::open(&path).map_err(io("cannot open the bag"))?;
        let len = file.metadata().map_err(io("cannot stat the bag"))?.len();
        // An empty file cannot be mapped; it is simply "not MCAP".
        let map = if len == 0 {
            None
        } else {
            // SAFETY: the map is read-only; a bag being appended to by a live
            // writer only grows, and a shrinking file would at worst raise
            // SIGBUS, as for any mmap reader of a file truncated underneath.
            Some(unsafe { memmap2::Mmap::map(&file) }.map_err(io("cannot map the bag"))?)
        };
        let r = BagReader {
            path,
            map,
            owned: Vec::new(),
        };
        if !r.bytes().starts_with(MAGIC) {
            return Err(BagError::NotMcap { path: r.path });
        }
        Ok(r)
    }

    /// A bag held in memory (`label` names it in errors), e.g. for fuzzing
    /// or for bytes received over a network.
    pub fn from_bytes(label: impl Into<PathBuf>, bytes: Vec<u8>) -> Result<BagReader, BagError> {
        let r = BagReader {
            path: label.into(),
            map: None,
            owned: bytes,
        };
        if !r.bytes().starts_with(MAGIC) {
            return Err(BagError::NotMcap { path: r.path });
        }
        Ok(r)
    }

    /// The `.mcap` file read.
    pub fn path(&self) -> &Path {
        &self.path
    }

    fn bytes(&self) -> &[u8] {
        self.map.as_deref().unwrap_or(&self.owned)
    }

    /// All messages in log-time order, then (if the file is damaged) one
    /// error naming the offset.
    pub fn messages(&self) -> Messages<'_> {
        Messages {
            path: &self.path,
            buf: self.bytes(),
            pos: MAGIC.len(),
            schemas: HashMap::new(),
            channels: HashMap::new(),
            heap: BinaryHeap::new(),
            horizon: 0,
            seq: 0,
            done: false,
            error: None,
            tolerate_unfinished: false,
            end: None,
        }
    }

    /// The rosbag2 `serialized_metadata` YAML, if the bag was finished by a
    /// rosbag2-compatible writer.
    pub fn rosbag2_metadata(&self) -> Option<String> {
        self.metadata("rosbag2")?
            .get("serialized_metadata")
            .cloned()
    }

    /// The entries of the metadata record `name`, if the bag was finished
    /// (metadata records are found through the summary).
    pub fn metadata(&self, name: &str) -> Option<BTreeMap<String, String>> {
        let summary = records::summary(self.bytes(), MAGIC)?;
        let (_, offset, length) = summary.metadata.iter().find(|m| m.0 == name)?;
        records::metadata_at(self.bytes(), *offset, *length)
    }

    /// The message count of the summary's statistics (finished bags only).
    pub fn message_count(&self) -> Option<u64> {
        records::summary(self.bytes(), MAGIC)?.message_count
    }

    /// Whether the file ends with a footer and the closing magic (a writer
    /// that was killed, or is still writing, leaves neither).
    pub fn is_finished(&self) -> bool {
        let b = self.bytes();
        b.len() >= 2 * MAGIC.len() + 29
            && b.ends_with(MAGIC)
            && b[b.len() - MAGIC.len() - 29] == op::FOOTER
    }

    /// The warning for a bag that [`BagReader::is_finished`] says is not,
    /// for tools that read it anyway with [`Messages::tolerate_unfinished`].
    pub fn unfinished_warning(&self) -> Option<String> {
        (!self.is_finished()).then(|| {
            format!(
                "{} is unfinished (no summary or footer: the recorder was killed or is still writing); \
                 reading every complete record. `pulsar-nav recover {} -o FIXED.mcap` makes a finished bag",
                self.path.display(),
                self.path.display()
            )
        })
    }
}

fn single_mcap_in(dir: &Path) -> Result<PathBuf, BagError> {
    let entries = std::fs::read_dir(dir).map_err(|source| BagError::Io {
        path: dir.to_path_buf(),
        what: "cannot list the bag directory",
        source,
    })?;
    let mut found: Vec<PathBuf> = entries
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "mcap"))
        .collect();
    found.sort();
    match found.len() {
        1 => Ok(found.remove(0)),
        0 => Err(BagError::BagDirectory {
            path: dir.to_path_buf(),
            why: "holds no .mcap file; give the .mcap file or a rosbag2 MCAP bag directory".into(),
        }),
        n => Err(BagError::BagDirectory {
            path: dir.to_path_buf(),
            why: format!("holds {n} .mcap files (a split bag); give one file at a time"),
        }),
    }
}

/// Largest uncompressed chunk accepted (rosbag2 writes 768 KiB chunks, the
/// `mcap` CLI 4 MiB); a larger size is taken for damage.
pub const MAX_CHUNK_BYTES: u64 = 256 << 20;

/// Decompresses a chunk's records and checks their length and CRC.
fn decompress_chunk(h: &records::Chunk<'_>) -> Result<Vec<u8>, String> {
    use std::io::Read;
    if h.uncompressed_size > MAX_CHUNK_BYTES {
        return Err(format!(
            "it claims {} bytes uncompressed (more than the {MAX_CHUNK_BYTES} accepted)",
            h.uncompressed_size
        ));
    }
    let size = h.uncompressed_size as usize;
    let data = h.data;
    // Streaming decoders capped at the declared size + 1: memory grows with
    // the bytes really decompressed, never with a size read from the file.
    let mut out = Vec::new();
    match h.compression.as_str() {
        "" => out = data.to_vec(),
        "zstd" => {
            zstd::stream::read::Decoder::new(data)
                .and_then(|d| d.take(size as u64 + 1).read_to_end(&mut out))
                .map_err(|e| format!("zstd: {e}"))?;
        }
        "lz4" => {
            lz4::Decoder::new(data)
                .and_then(|d| d.take(size as u64 + 1).read_to_end(&mut out))
                .map_err(|e| format!("lz4: {e}"))?;
        }
        other => {
            return Err(format!(
                "unsupported compression {other:?} (zstd, lz4 or none)"
            ))
        }
    }
    if out.len() != size {
        return Err(format!(
            "it decompresses to {} bytes, not the {size} its header says",
            out.len()
        ));
    }
    if h.uncompressed_crc != 0 {
        let crc = crc32fast::hash(&out);
        if crc != h.uncompressed_crc {
            return Err(format!(
                "CRC of its records is {crc:08x}, not the {:08x} its header says",
                h.uncompressed_crc
            ));
        }
    }
    Ok(out)
}

struct Pending {
    log_time: u64,
    seq: u64,
    msg: BagMessage,
}

impl PartialEq for Pending {
    fn eq(&self, o: &Self) -> bool {
        (self.log_time, self.seq) == (o.log_time, o.seq)
    }
}
impl Eq for Pending {}
impl PartialOrd for Pending {
    fn partial_cmp(&self, o: &Self) -> Option<Ordering> {
        Some(self.cmp(o))
    }
}
impl Ord for Pending {
    fn cmp(&self, o: &Self) -> Ordering {
        (self.log_time, self.seq).cmp(&(o.log_time, o.seq))
    }
}

struct SchemaInfo {
    name: String,
    encoding: String,
    text: String,
}

/// How a message stream ended early without damage: the file stops at a
/// record boundary, or inside the chunk a writer had open (its length still
/// the placeholder `u64::MAX`), as a killed recorder leaves it.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct UnfinishedEnd {
    /// Byte offset where the complete records end.
    pub offset: u64,
    /// What was found there.
    pub detail: String,
}

/// The message stream of a [`BagReader`].
pub struct Messages<'a> {
    path: &'a Path,
    buf: &'a [u8],
    pos: usize,
    schemas: HashMap<u16, SchemaInfo>,
    channels: HashMap<u16, Arc<ChannelInfo>>,
    heap: BinaryHeap<Reverse<Pending>>,
    horizon: u64,
    seq: u64,
    done: bool,
    error: Option<BagError>,
    tolerate_unfinished: bool,
    end: Option<UnfinishedEnd>,
}

impl Messages<'_> {
    /// Ends the stream without an error where an unfinished bag ends (see
    /// [`UnfinishedEnd`]); [`Messages::unfinished_end`] then says where.
    /// Damage, and a record cut short that is not the writer's open chunk
    /// (a partial copy), are still errors.
    pub fn tolerate_unfinished(mut self) -> Self {
        self.tolerate_unfinished = true;
        self
    }

    /// Where an unfinished bag ended, once the stream has ended there.
    pub fn unfinished_end(&self) -> Option<&UnfinishedEnd> {
        self.end.as_ref()
    }

    /// Byte offset just past the last complete top-level record read.
    pub fn complete_until(&self) -> u64 {
        self.pos as u64
    }

    fn truncated(&self, offset: usize, detail: String) -> BagError {
        BagError::Truncated {
            path: self.path.to_path_buf(),
            offset: offset as u64,
            detail,
        }
    }

    fn corrupt(&self, offset: usize, detail: String) -> BagError {
        BagError::Corrupt {
            path: self.path.to_path_buf(),
            offset: offset as u64,
            detail,
        }
    }

    /// Handles one record from the top level or from a chunk.
    fn take_record(&mut self, opcode: u8, body: &[u8], offset: usize) -> Result<(), BagError> {
        let bad = |s: &Self, e: String| {
            s.corrupt(
                offset,
                format!("record opcode 0x{opcode:02x} does not parse: {e}"),
            )
        };
        match opcode {
            op::SCHEMA => {
                let h = records::schema(body).map_err(|e| bad(self, e))?;
                self.schemas.insert(
                    h.id,
                    SchemaInfo {
                        name: h.name,
                        encoding: h.encoding,
                        text: String::from_utf8_lossy(&h.data).into_owned(),
                    },
                );
            }
            op::CHANNEL => {
                let c = records::channel(body).map_err(|e| bad(self, e))?;
                let (schema_name, schema_encoding, schema_text) = if c.schema_id == 0 {
                    Default::default()
                } else {
                    let s = self.schemas.get(&c.schema_id).ok_or_else(|| {
                        self.corrupt(
                            offset,
                            format!(
                                "channel {} ({}) refers to schema {} that was not defined before it",
                                c.id, c.topic, c.schema_id
                            ),
                        )
                    })?;
                    (s.name.clone(), s.encoding.clone(), s.text.clone())
                };
                self.channels.insert(
                    c.id,
                    Arc::new(ChannelInfo {
                        id: c.id,
                        topic: c.topic,
                        message_encoding: c.message_encoding,
                        schema_name,
                        schema_encoding,
                        schema_text,
                        metadata: c.metadata,
                    }),
                );
            }
            op::MESSAGE => {
                let m = records::message(body).map_err(|e| bad(self, e))?;
                let channel = self.channels.get(&m.channel_id).cloned().ok_or_else(|| {
                    self.corrupt(
                        offset,
                        format!(
                            "message refers to channel {} that was not defined before it",
                            m.channel_id
                        ),
                    )
                })?;
                self.seq += 1;
                self.heap.push(Reverse(Pending {
                    log_time: m.log_time,
                    seq: self.seq,
                    msg: BagMessage {
                        channel,
                        sequence: m.sequence,
                        log_time_ns: m.log_time,
                        publish_time_ns: m.publish_time,
                        data: m.data.to_vec(),
                    },
                }));
            }
            _ => {}
        }
        Ok(())
    }

    /// Reads the next top-level record. Sets `done` at the data end, at the
    /// footer, at an unfinished end (when tolerated) or on damage (with
    /// `error`).
    fn advance(&mut self) {
        if let Err(e) = self.advance_inner() {
            self.done = true;
            if self.tolerate_unfinished {
                if let BagError::Truncated {
                    offset, ref detail, ..
                } = e
                {
                    if unfinished_detail(detail) {
                        self.end = Some(UnfinishedEnd {
                            offset,
                            detail: detail.clone(),
                        });
                        return;
                    }
                }
            }
            self.error = Some(e);
        }
    }

    fn advance_inner(&mut self) -> Result<(), BagError> {
        let start = self.pos;
        let rest = &self.buf[start..];
        if rest.is_empty() {
            return Err(self.truncated(start, AT_BOUNDARY.into()));
        }
        let (opcode, body) = match frame(rest) {
            None => {
                return Err(self.truncated(start, format!("{HEADER_CUT}, {} remain", rest.len())))
            }
            Some(Err(len)) => {
                let avail = rest.len() - 9;
                let what = if len == u64::MAX && rest[0] == op::CHUNK {
                    format!("{OPEN_CHUNK} ({avail} bytes of it were written)")
                } else {
                    format!(
                        "record opcode 0x{:02x} declares {len} bytes but only {avail} remain",
                        rest[0]
                    )
                };
                return Err(self.truncated(start, what));
            }
            Some(Ok(fb)) => fb,
        };
        self.pos = start + 9 + body.len();
        if opcode == op::DATA_END || opcode == op::FOOTER {
            self.done = true;
            return Ok(());
        }
        match opcode {
            op::CHUNK => {
                let header = records::chunk(body)
                    .map_err(|e| self.corrupt(start, format!("chunk is damaged: {e}")))?;
                self.horizon = header.message_start_time;
                let content = decompress_chunk(&header)
                    .map_err(|why| self.corrupt(start, format!("chunk is damaged: {why}")))?;
                let mut p = 0usize;
                while p < content.len() {
                    let Some(Ok((op, body))) = frame(&content[p..]) else {
                        return Err(self.corrupt(
                            start,
                            format!(
                                "chunk is damaged: record at chunk byte {p} overruns the chunk"
                            ),
                        ));
                    };
                    self.take_record(op, body, start).map_err(|e| match e {
                        BagError::Corrupt { detail, .. } => self.corrupt(
                            start,
                            format!("chunk is damaged: at chunk byte {p}: {detail}"),
                        ),
                        e => e,
                    })?;
                    p += 9 + body.len();
                }
            }
            op::MESSAGE => {
                if let Ok(m) = records::message(body) {
                    self.horizon = m.log_time;
                }
                self.take_record(opcode, body, start)?;
            }
            _ => self.take_record(opcode, body, start)?,
        }
        Ok(())
    }
}

const AT_BOUNDARY: &str = "the file ends without a data-end record or footer";
const HEADER_CUT: &str = "a record header needs 9 bytes";
const OPEN_CHUNK: &str = "the file ends inside the chunk the writer had open";

/// Whether a [`BagError::Truncated`] detail is how an unfinished (killed)
/// writer leaves a file, rather than a partial copy.
fn unfinished_detail(detail: &str) -> bool {
    detail == AT_BOUNDARY || detail.starts_with(HEADER_CUT) || detail.starts_with(OPEN_CHUNK)
}

impl Iterator for Messages<'_> {
    type Item = Result<BagMessage, BagError>;

    fn next(&mut self) -> Option<Self::Item> {
        loop {
            if let Some(Reverse(top)) = self.heap.peek() {
                if self.done || top.log_time <= self.horizon {
                    let Reverse(p) = self.heap.pop().expect("peeked");
                    return Some(Ok(p.msg));
                }
            }
            if self.done {
                return self.error.take().map(Err);
            }
            self.advance();
        }
    }
}
