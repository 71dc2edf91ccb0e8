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

use std::collections::{BTreeMap, HashMap, VecDeque};
use std::fs::File;
use std::path::{Path, PathBuf};
use std::sync::Arc;

pub use super::prefetch::MAX_CHUNK_BYTES;
use super::prefetch::{decompress_chunk_into, BagBytes, Prefetch};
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

/// One message borrowed from the reader (no copy of the payload): what
/// [`Messages::next_ref`] yields, valid until the next call.
#[derive(Clone, Copy, Debug)]
pub struct MessageRef<'m> {
    /// Its channel.
    pub channel: &'m Arc<ChannelInfo>,
    /// Sequence number from the writer.
    pub sequence: u32,
    /// Receive time, ns.
    pub log_time_ns: u64,
    /// Send time, ns.
    pub publish_time_ns: u64,
    /// The CDR payload, with its encapsulation header.
    pub data: &'m [u8],
}

impl MessageRef<'_> {
    /// An owned copy.
    pub fn to_owned_message(&self) -> BagMessage {
        BagMessage {
            channel: Arc::clone(self.channel),
            sequence: self.sequence,
            log_time_ns: self.log_time_ns,
            publish_time_ns: self.publish_time_ns,
            data: self.data.to_vec(),
        }
    }

    /// Decodes the payload as `T`, checking that the channel's schema is `T`.
    pub fn decode<T: RosMessage>(&self) -> Result<T, BagError> {
        if self.channel.schema_name != T::TYPE_NAME {
            return Err(BagError::WrongType {
                topic: self.channel.topic.clone(),
                schema: self.channel.schema_name.clone(),
                wanted: T::TYPE_NAME,
            });
        }
        T::from_cdr_with_schema(self.data, &self.channel.schema_text).map_err(|source| {
            BagError::Decode {
                topic: self.channel.topic.clone(),
                log_time_ns: self.log_time_ns,
                source,
            }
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

impl BagMessage {
    /// The message as a [`MessageRef`].
    pub fn as_ref(&self) -> MessageRef<'_> {
        MessageRef {
            channel: &self.channel,
            sequence: self.sequence,
            log_time_ns: self.log_time_ns,
            publish_time_ns: self.publish_time_ns,
            data: &self.data,
        }
    }

    /// Decodes the payload as `T`, checking that the channel's schema is `T`.
    pub fn decode<T: RosMessage>(&self) -> Result<T, BagError> {
        self.as_ref().decode()
    }

    /// Decodes the payload by its schema name; [`BagError::UnknownSchema`]
    /// for a type pulsar-nav does not decode (skip those).
    pub fn decode_known(&self) -> Result<KnownMessage, BagError> {
        self.as_ref().decode_known()
    }
}

/// An open bag (a `.mcap` file, or a rosbag2 directory with one).
pub struct BagReader {
    path: PathBuf,
    bytes: Arc<BagBytes>,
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
        let bytes = if len == 0 {
            BagBytes::Owned(Vec::new())
        } else {
            // SAFETY: the map is read-only; a bag being appended to by a live
            // writer only grows, and a shrinking file would at worst raise
            // SIGBUS, as for any mmap reader of a file truncated underneath.
            BagBytes::Map(unsafe { memmap2::Mmap::map(&file) }.map_err(io("cannot map the bag"))?)
        };
        let r = BagReader {
            path,
            bytes: Arc::new(bytes),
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
            bytes: Arc::new(BagBytes::Owned(bytes)),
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
        &self.bytes
    }

    /// All messages in log-time order, then (if the file is damaged) one
    /// error naming the offset.
    pub fn messages(&self) -> Messages<'_> {
        Messages {
            path: &self.path,
            shared: &self.bytes,
            buf: self.bytes(),
            pos: MAGIC.len(),
            schemas: HashMap::new(),
            channel_ids: Vec::new(),
            channels: Vec::new(),
            pending: VecDeque::new(),
            unsorted: false,
            slots: Vec::new(),
            free_slots: Vec::new(),
            lent: None,
            prefetch: None,
            prefetch_allowed: true,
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

/// A message waiting for its turn in log-time order: where its payload is
/// (a chunk's buffer, or the file itself for a top-level message).
struct Pending {
    log_time: u64,
    seq: u64,
    publish_time: u64,
    sequence: u32,
    /// Index into [`Messages::channels`].
    channel: u32,
    /// Index into [`Messages::slots`], or [`IN_FILE`].
    slot: u32,
    start: usize,
    len: usize,
}

impl Pending {
    fn key(&self) -> (u64, u64) {
        (self.log_time, self.seq)
    }
}

/// [`Pending::slot`] of a message outside chunks (its payload is in the file).
const IN_FILE: u32 = u32::MAX;

/// A decompressed chunk and how many of its messages are still pending.
#[derive(Default)]
struct Slot {
    data: Vec<u8>,
    live: usize,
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
    shared: &'a Arc<BagBytes>,
    buf: &'a [u8],
    pos: usize,
    schemas: HashMap<u16, SchemaInfo>,
    /// Channel id → index into `channels` (a redefinition appends), by
    /// id: every message looks its channel up, and a hash per message was
    /// 2 % of a solve.
    channel_ids: Vec<Option<u32>>,
    channels: Vec<Arc<ChannelInfo>>,
    /// Messages read but not yielded, in (log time, file order) order
    /// unless `unsorted` (then sorted before the next one is taken).
    pending: VecDeque<Pending>,
    unsorted: bool,
    slots: Vec<Slot>,
    free_slots: Vec<u32>,
    /// The slot of the message yielded last (released at the next call).
    lent: Option<u32>,
    prefetch: Option<Prefetch>,
    prefetch_allowed: bool,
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

    /// Decompresses every chunk on this thread (no prefetch worker); the
    /// messages, their order and any error are the same either way.
    pub fn single_threaded(mut self) -> Self {
        self.prefetch_allowed = false;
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
    /// A message's payload lies in `container` (the slot `slot`'s chunk, or
    /// the file for [`IN_FILE`]).
    fn take_record(
        &mut self,
        opcode: u8,
        body: &[u8],
        offset: usize,
        slot: u32,
        container: &[u8],
    ) -> Result<(), BagError> {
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
                let slot = usize::from(c.id);
                if self.channel_ids.len() <= slot {
                    // At most 65 536 entries (u16 ids).
                    self.channel_ids.resize(slot + 1, None);
                }
                self.channel_ids[slot] = Some(self.channels.len() as u32);
                self.channels.push(Arc::new(ChannelInfo {
                    id: c.id,
                    topic: c.topic,
                    message_encoding: c.message_encoding,
                    schema_name,
                    schema_encoding,
                    schema_text,
                    metadata: c.metadata,
                }));
            }
            op::MESSAGE => {
                let m = records::message(body).map_err(|e| bad(self, e))?;
                let known = self
                    .channel_ids
                    .get(usize::from(m.channel_id))
                    .copied()
                    .flatten();
                let channel = known.ok_or_else(|| {
                    self.corrupt(
                        offset,
                        format!(
                            "message refers to channel {} that was not defined before it",
                            m.channel_id
                        ),
                    )
                })?;
                self.seq += 1;
                let p = Pending {
                    log_time: m.log_time,
                    seq: self.seq,
                    publish_time: m.publish_time,
                    sequence: m.sequence,
                    channel,
                    slot,
                    start: m.data.as_ptr() as usize - container.as_ptr() as usize,
                    len: m.data.len(),
                };
                if self.pending.back().is_some_and(|b| b.key() > p.key()) {
                    self.unsorted = true;
                }
                if slot != IN_FILE {
                    self.slots[slot as usize].live += 1;
                }
                self.pending.push_back(p);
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
                let slot = self
                    .chunk_content(start, &header)
                    .map_err(|why| self.corrupt(start, format!("chunk is damaged: {why}")))?;
                // The records are read from the slot's buffer, moved out
                // meanwhile (their payloads stay where they are).
                let content = std::mem::take(&mut self.slots[slot as usize].data);
                let walked = self.take_chunk_records(&content, start, slot);
                self.slots[slot as usize].data = content;
                self.release_if_idle(slot);
                walked?;
            }
            op::MESSAGE => {
                if let Ok(m) = records::message(body) {
                    self.horizon = m.log_time;
                }
                let file = self.buf;
                self.take_record(opcode, body, start, IN_FILE, file)?;
            }
            _ => {
                let file = self.buf;
                self.take_record(opcode, body, start, IN_FILE, file)?
            }
        }
        Ok(())
    }
}

impl Messages<'_> {
    /// The decompressed records of the chunk record at `offset` in a slot:
    /// from the prefetch worker when it has them, else decompressed here.
    /// The worker starts at the first chunk (the one after it onwards).
    fn chunk_content(&mut self, offset: usize, h: &records::Chunk<'_>) -> Result<u32, String> {
        let slot = match self.free_slots.pop() {
            Some(s) => s,
            None => {
                self.slots.push(Slot::default());
                (self.slots.len() - 1) as u32
            }
        };
        let from_worker = self.prefetch.as_mut().and_then(|p| p.take(offset));
        let res = match from_worker {
            Some(Ok(data)) => {
                let old = std::mem::replace(&mut self.slots[slot as usize].data, data);
                if let Some(p) = &self.prefetch {
                    p.give_back(old);
                }
                Ok(())
            }
            Some(Err(why)) => Err(why),
            None => {
                if self.prefetch.is_none() && self.prefetch_allowed {
                    self.prefetch_allowed = false;
                    self.prefetch = Prefetch::start(Arc::clone(self.shared), self.pos);
                }
                decompress_chunk_into(h, &mut self.slots[slot as usize].data)
            }
        };
        if let Err(why) = res {
            self.free_slots.push(slot);
            return Err(why);
        }
        Ok(slot)
    }

    fn take_chunk_records(
        &mut self,
        content: &[u8],
        start: usize,
        slot: u32,
    ) -> Result<(), BagError> {
        let mut p = 0usize;
        while p < content.len() {
            let Some(Ok((op, body))) = frame(&content[p..]) else {
                return Err(self.corrupt(
                    start,
                    format!("chunk is damaged: record at chunk byte {p} overruns the chunk"),
                ));
            };
            self.take_record(op, body, start, slot, content)
                .map_err(|e| match e {
                    BagError::Corrupt { detail, .. } => self.corrupt(
                        start,
                        format!("chunk is damaged: at chunk byte {p}: {detail}"),
                    ),
                    e => e,
                })?;
            p += 9 + body.len();
        }
        Ok(())
    }

    /// Frees a slot none of whose messages is pending or lent.
    fn release_if_idle(&mut self, slot: u32) {
        if self.slots[slot as usize].live == 0 && self.lent != Some(slot) {
            self.free_slots.push(slot);
        }
    }

    /// The next message in log-time order, borrowed (valid until the next
    /// call); then, if the file is damaged, one error naming the offset.
    pub fn next_ref(&mut self) -> Option<Result<MessageRef<'_>, BagError>> {
        if let Some(s) = self.lent.take() {
            self.release_if_idle(s);
        }
        loop {
            if self.unsorted {
                self.pending
                    .make_contiguous()
                    .sort_unstable_by_key(Pending::key);
                self.unsorted = false;
            }
            if let Some(top) = self.pending.front() {
                if self.done || top.log_time <= self.horizon {
                    let p = self.pending.pop_front().expect("peeked");
                    let data = if p.slot == IN_FILE {
                        &self.buf[p.start..p.start + p.len]
                    } else {
                        let s = &mut self.slots[p.slot as usize];
                        s.live -= 1;
                        self.lent = Some(p.slot);
                        &s.data[p.start..p.start + p.len]
                    };
                    return Some(Ok(MessageRef {
                        channel: &self.channels[p.channel as usize],
                        sequence: p.sequence,
                        log_time_ns: p.log_time,
                        publish_time_ns: p.publish_time,
                        data,
                    }));
                }
            }
            if self.done {
                return self.error.take().map(Err);
            }
            self.advance();
        }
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
        self.next_ref().map(|r| r.map(|m| m.to_owned_message()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bag::{BagWriter, Qos, WriterOptions};

    /// A bag of many small chunks whose messages are out of log-time order
    /// in pairs (also across chunk boundaries); the `source_id` says which
    /// message it was in file order.
    fn shuffled_bag(path: &Path, n: u64) {
        let opts = WriterOptions {
            chunk_size: 300,
            ..WriterOptions::deterministic()
        };
        let mut w = BagWriter::create_with(path, opts).unwrap();
        let t = w
            .add_topic::<PulseArrival>("/arrivals", Qos::DEFAULT)
            .unwrap();
        for k in 0..n {
            // 20, 10, 40, 30, ...: each pair swapped; every 7th ties with
            // the one before it.
            let log = if k % 7 == 6 {
                10 * (k - 1)
            } else if k % 2 == 0 {
                10 * k + 20
            } else {
                10 * k
            };
            let m = PulseArrival {
                source_id: format!("{k}"),
                ..PulseArrival::default()
            };
            w.write(&t, log, log, &m).unwrap();
        }
        w.finish().unwrap();
    }

    fn read_all(m: Messages<'_>) -> Vec<(u64, String)> {
        m.map(|r| {
            let m = r.unwrap();
            (m.log_time_ns, m.decode::<PulseArrival>().unwrap().source_id)
        })
        .collect()
    }

    #[test]
    fn prefetch_and_single_thread_read_the_same_messages_in_log_time_order() {
        let dir = std::env::temp_dir().join(format!("pn-reader-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("shuffled.mcap");
        let n = 2000;
        shuffled_bag(&path, n);
        let r = BagReader::open(&path).unwrap();
        let a = read_all(r.messages());
        let b = read_all(r.messages().single_threaded());
        std::fs::remove_dir_all(&dir).unwrap();
        assert_eq!(a.len() as u64, n);
        assert_eq!(a, b);
        // Log-time order, ties in file order (the source_id is the index).
        let keys: Vec<(u64, u64)> = a
            .iter()
            .map(|(t, id)| (*t, id.parse::<u64>().unwrap()))
            .collect();
        let mut sorted = keys.clone();
        sorted.sort_unstable();
        assert_eq!(keys, sorted);
        assert!(
            keys.windows(2).any(|w| w[0].1 > w[1].1),
            "the bag was in order"
        );
    }
}
