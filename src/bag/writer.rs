//! The MCAP bag writer, following the conventions rosbag2's MCAP storage
//! plugin uses (see the module docs of [`crate::bag`]).
//!
//! Durability: [`BagWriter::write`] ends the current chunk and flushes the
//! file whenever a second of log time or of wall time has passed since the
//! last flush ([`WriterOptions::flush_interval_ns`],
//! [`WriterOptions::flush_interval_wall`]), so a writer that is killed loses
//! at most about the last second; [`BagReader`](super::BagReader) reads such
//! a file up to the damage and then reports [`BagError::Truncated`].

use std::collections::BTreeMap;
use std::fs::File;
use std::io::BufWriter;
use std::marker::PhantomData;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use mcap::records::{MessageHeader, Metadata};
use mcap::{Compression, WriteOptions};

use super::{yaml_str, BagError, Qos};
use crate::msg::{schema_text, to_cdr, type_hash, RosMessage};

/// How to write a bag.
#[derive(Clone, Debug)]
pub struct WriterOptions {
    /// Chunk compression (default zstd).
    pub compression: Option<Compression>,
    /// Target uncompressed chunk size, bytes (default 768 KiB, as rosbag2).
    pub chunk_size: u64,
    /// Flush when this much log time has passed since the last flush
    /// (default 1 s).
    pub flush_interval_ns: u64,
    /// Flush when this much wall time has passed since the last flush
    /// (default 1 s).
    pub flush_interval_wall: Duration,
    /// `ros_distro` written into the rosbag2 metadata (default `kilted`).
    pub ros_distro: String,
    /// The file name recorded in the rosbag2 metadata (`relative_file_paths`,
    /// `files[].path`); `None`: the name of the file written. Set it when
    /// writing to a temporary name that is renamed afterwards.
    pub recorded_name: Option<String>,
}

impl WriterOptions {
    /// Options for offline tools, whose output depends only on the messages
    /// written: no periodic flush at all (chunks end by size alone), so the
    /// same messages give the same bytes, and sparse data (one message per
    /// second of log time or less) still fills well-compressed chunks. An
    /// offline tool that dies leaves its `.partial` file, not a bag; a live
    /// recorder wants the periodic flush of the default.
    pub fn deterministic() -> WriterOptions {
        WriterOptions {
            flush_interval_ns: u64::MAX,
            flush_interval_wall: Duration::MAX,
            ..WriterOptions::default()
        }
    }
}

impl Default for WriterOptions {
    fn default() -> Self {
        WriterOptions {
            compression: Some(Compression::Zstd),
            chunk_size: 768 * 1024,
            flush_interval_ns: 1_000_000_000,
            flush_interval_wall: Duration::from_secs(1),
            ros_distro: "kilted".into(),
            recorded_name: None,
        }
    }
}

/// A typed handle to a topic added with [`BagWriter::add_topic`].
#[derive(Debug)]
pub struct Topic<T> {
    index: usize,
    channel_id: u16,
    _t: PhantomData<fn(T)>,
}

impl<T> Clone for Topic<T> {
    fn clone(&self) -> Self {
        *self
    }
}
impl<T> Copy for Topic<T> {}

#[derive(Debug)]
struct TopicInfo {
    name: String,
    type_name: String,
    hash: String,
    /// The `offered_qos_profiles` YAML item, at indent 0.
    qos_yaml: String,
    channel_id: u16,
    count: u64,
    sequence: u32,
}

/// What a finished bag holds.
#[derive(Clone, Debug, PartialEq)]
pub struct BagSummary {
    /// Messages written.
    pub message_count: u64,
    /// Earliest log time, ns (0 for an empty bag).
    pub start_ns: u64,
    /// Latest log time, ns (0 for an empty bag).
    pub end_ns: u64,
    /// (topic, type, count) per topic.
    pub topics: Vec<(String, String, u64)>,
}

/// Writes a rosbag2-compatible `.mcap` file.
pub struct BagWriter {
    path: PathBuf,
    inner: Option<mcap::Writer<BufWriter<File>>>,
    options: WriterOptions,
    schemas: BTreeMap<&'static str, u16>,
    topics: Vec<TopicInfo>,
    start_ns: Option<u64>,
    end_ns: u64,
    last_flush_log: Option<u64>,
    last_flush_wall: Instant,
    flushes: u64,
}

impl BagWriter {
    /// Creates (or truncates) `path` with the default options.
    pub fn create(path: impl AsRef<Path>) -> Result<BagWriter, BagError> {
        Self::create_with(path, WriterOptions::default())
    }

    /// Creates (or truncates) `path`.
    pub fn create_with(
        path: impl AsRef<Path>,
        options: WriterOptions,
    ) -> Result<BagWriter, BagError> {
        let path = path.as_ref().to_path_buf();
        let file = File::create(&path).map_err(|source| BagError::Io {
            path: path.clone(),
            what: "cannot create the bag file (does the directory exist and is it writable?)",
            source,
        })?;
        let inner = WriteOptions::new()
            .profile("ros2")
            .library(concat!("pulsar-nav ", env!("CARGO_PKG_VERSION")))
            .compression(options.compression)
            .chunk_size(Some(options.chunk_size))
            .create(BufWriter::new(file))
            .map_err(|source| BagError::Write {
                path: path.clone(),
                what: "header",
                source,
            })?;
        Ok(BagWriter {
            path,
            inner: Some(inner),
            options,
            schemas: BTreeMap::new(),
            topics: Vec::new(),
            start_ns: None,
            end_ns: 0,
            last_flush_log: None,
            last_flush_wall: Instant::now(),
            flushes: 0,
        })
    }

    /// The file being written.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// How many times the writer has flushed so far.
    pub fn flush_count(&self) -> u64 {
        self.flushes
    }

    fn writer(&mut self) -> &mut mcap::Writer<BufWriter<File>> {
        self.inner.as_mut().expect("BagWriter used after finish")
    }

    fn write_err(&self, what: &'static str) -> impl FnOnce(mcap::McapError) -> BagError + '_ {
        move |source| BagError::Write {
            path: self.path.clone(),
            what,
            source,
        }
    }

    /// Adds a topic of type `T` offered with `qos`. Adding the same topic
    /// twice with the same type returns the same handle.
    pub fn add_topic<T: RosMessage>(
        &mut self,
        topic: &str,
        qos: Qos,
    ) -> Result<Topic<T>, BagError> {
        validate_topic(topic)?;
        if let Some((index, t)) = self
            .topics
            .iter()
            .enumerate()
            .find(|(_, t)| t.name == topic)
        {
            if t.type_name != T::TYPE_NAME {
                return Err(BagError::BadTopic {
                    topic: topic.into(),
                    why: "already added with another type",
                });
            }
            return Ok(Topic {
                index,
                channel_id: t.channel_id,
                _t: PhantomData,
            });
        }
        let enc = |source| BagError::Encode {
            topic: topic.to_string(),
            source,
        };
        let hash = type_hash(T::TYPE_NAME).map_err(enc)?;
        let schema_id = match self.schemas.get(T::TYPE_NAME) {
            Some(id) => *id,
            None => {
                let text = schema_text(T::TYPE_NAME).map_err(enc)?;
                let id = self
                    .inner
                    .as_mut()
                    .expect("BagWriter used after finish")
                    .add_schema(T::TYPE_NAME, "ros2msg", text.as_bytes())
                    .map_err(self.write_err("schema"))?;
                self.schemas.insert(T::TYPE_NAME, id);
                id
            }
        };
        let mut meta = BTreeMap::new();
        meta.insert("offered_qos_profiles".to_string(), qos.to_yaml_item(0));
        meta.insert("topic_type_hash".to_string(), hash.clone());
        let channel_id = self
            .inner
            .as_mut()
            .expect("BagWriter used after finish")
            .add_channel(schema_id, topic, "cdr", &meta)
            .map_err(self.write_err("channel"))?;
        self.topics.push(TopicInfo {
            name: topic.to_string(),
            type_name: T::TYPE_NAME.to_string(),
            hash,
            qos_yaml: qos.to_yaml_item(0),
            channel_id,
            count: 0,
            sequence: 0,
        });
        Ok(Topic {
            index: self.topics.len() - 1,
            channel_id,
            _t: PhantomData,
        })
    }

    /// Writes one message. `log_time_ns` is the receive time (it orders
    /// playback), `publish_time_ns` the send time; both ns since the Unix
    /// epoch (or any epoch, consistently). Flushes when due.
    pub fn write<T: RosMessage>(
        &mut self,
        topic: &Topic<T>,
        log_time_ns: u64,
        publish_time_ns: u64,
        msg: &T,
    ) -> Result<(), BagError> {
        let data = to_cdr(msg).map_err(|source| BagError::Encode {
            topic: self.topics[topic.index].name.clone(),
            source,
        })?;
        let info = &mut self.topics[topic.index];
        info.count += 1;
        info.sequence = info.sequence.wrapping_add(1);
        let header = MessageHeader {
            channel_id: topic.channel_id,
            sequence: info.sequence,
            log_time: log_time_ns,
            publish_time: publish_time_ns,
        };
        self.inner
            .as_mut()
            .expect("BagWriter used after finish")
            .write_to_known_channel(&header, &data)
            .map_err(self.write_err("message"))?;
        self.after_write(log_time_ns)
    }

    /// Adds a channel copied from another bag (schema text, encoding and
    /// metadata as they were), for tools that copy messages without
    /// decoding them (`recover`). Returns the new channel id for
    /// [`BagWriter::write_raw`].
    pub fn add_raw_channel(&mut self, c: &super::ChannelInfo) -> Result<u16, BagError> {
        let schema_id = if c.schema_name.is_empty() {
            0
        } else {
            let path = self.path.clone();
            self.inner
                .as_mut()
                .expect("BagWriter used after finish")
                .add_schema(&c.schema_name, &c.schema_encoding, c.schema_text.as_bytes())
                .map_err(|source| BagError::Write {
                    path,
                    what: "schema",
                    source,
                })?
        };
        let channel_id = self
            .inner
            .as_mut()
            .expect("BagWriter used after finish")
            .add_channel(schema_id, &c.topic, &c.message_encoding, &c.metadata)
            .map_err(self.write_err("channel"))?;
        let qos_yaml = c
            .metadata
            .get("offered_qos_profiles")
            .cloned()
            .unwrap_or_else(|| Qos::DEFAULT.to_yaml_item(0));
        self.topics.push(TopicInfo {
            name: c.topic.clone(),
            type_name: c.schema_name.clone(),
            hash: c
                .metadata
                .get("topic_type_hash")
                .cloned()
                .unwrap_or_default(),
            qos_yaml,
            channel_id,
            count: 0,
            sequence: 0,
        });
        Ok(channel_id)
    }

    /// Writes one already-encoded message on a channel of
    /// [`BagWriter::add_raw_channel`], keeping its sequence number. Flushes
    /// when due, as [`BagWriter::write`].
    pub fn write_raw(
        &mut self,
        channel_id: u16,
        sequence: u32,
        log_time_ns: u64,
        publish_time_ns: u64,
        data: &[u8],
    ) -> Result<(), BagError> {
        let Some(info) = self.topics.iter_mut().find(|t| t.channel_id == channel_id) else {
            return Err(BagError::BadTopic {
                topic: format!("channel {channel_id}"),
                why: "not added to this writer",
            });
        };
        info.count += 1;
        info.sequence = sequence;
        let header = MessageHeader {
            channel_id,
            sequence,
            log_time: log_time_ns,
            publish_time: publish_time_ns,
        };
        self.inner
            .as_mut()
            .expect("BagWriter used after finish")
            .write_to_known_channel(&header, data)
            .map_err(self.write_err("message"))?;
        self.after_write(log_time_ns)
    }

    fn after_write(&mut self, log_time_ns: u64) -> Result<(), BagError> {
        self.start_ns = Some(self.start_ns.map_or(log_time_ns, |s| s.min(log_time_ns)));
        self.end_ns = self.end_ns.max(log_time_ns);
        let last = *self.last_flush_log.get_or_insert(log_time_ns);
        if log_time_ns.saturating_sub(last) >= self.options.flush_interval_ns
            || self.last_flush_wall.elapsed() >= self.options.flush_interval_wall
        {
            self.flush()?;
            self.last_flush_log = Some(log_time_ns);
        }
        Ok(())
    }

    /// Ends the current chunk and flushes it to the file, so that a reader
    /// can read every message written so far even if the writer dies.
    pub fn flush(&mut self) -> Result<(), BagError> {
        self.writer()
            .flush()
            .map_err(self.write_err("chunk (flush)"))?;
        self.last_flush_wall = Instant::now();
        self.flushes += 1;
        Ok(())
    }

    /// Writes an MCAP metadata record `name` with string entries (e.g. the
    /// settings a tool ran with). Readers find it with
    /// [`BagReader::metadata`](super::BagReader::metadata).
    pub fn write_metadata(
        &mut self,
        name: &str,
        entries: BTreeMap<String, String>,
    ) -> Result<(), BagError> {
        let md = Metadata {
            name: name.to_string(),
            metadata: entries,
        };
        self.inner
            .as_mut()
            .expect("BagWriter used after finish")
            .write_metadata(&md)
            .map_err(self.write_err("metadata"))
    }

    /// The rosbag2 `metadata.yaml` text (version 9) for what was written so
    /// far, as stored in the bag's `rosbag2` metadata record.
    pub fn metadata_yaml(&self) -> String {
        let start = self.start_ns.unwrap_or(0);
        let duration = self.end_ns.saturating_sub(start);
        let count: u64 = self.topics.iter().map(|t| t.count).sum();
        let file = self.options.recorded_name.clone().unwrap_or_else(|| {
            self.path
                .file_name()
                .map(|f| f.to_string_lossy().into_owned())
                .unwrap_or_default()
        });
        let mut y = String::new();
        y.push_str("rosbag2_bagfile_information:\n");
        y.push_str("  version: 9\n");
        y.push_str("  storage_identifier: mcap\n");
        y.push_str(&format!("  duration:\n    nanoseconds: {duration}\n"));
        y.push_str(&format!(
            "  starting_time:\n    nanoseconds_since_epoch: {start}\n"
        ));
        y.push_str(&format!("  message_count: {count}\n"));
        if self.topics.is_empty() {
            y.push_str("  topics_with_message_count: []\n");
        } else {
            y.push_str("  topics_with_message_count:\n");
            for t in &self.topics {
                y.push_str("    - topic_metadata:\n");
                y.push_str(&format!("        name: {}\n", yaml_str(&t.name)));
                y.push_str(&format!("        type: {}\n", yaml_str(&t.type_name)));
                y.push_str("        serialization_format: cdr\n");
                y.push_str("        offered_qos_profiles:\n");
                for line in t.qos_yaml.lines() {
                    y.push_str(&format!("          {line}\n"));
                }
                y.push_str(&format!("        type_description_hash: {}\n", t.hash));
                y.push_str(&format!("      message_count: {}\n", t.count));
            }
        }
        y.push_str("  compression_format: \"\"\n");
        y.push_str("  compression_mode: \"\"\n");
        y.push_str(&format!(
            "  relative_file_paths:\n    - {}\n",
            yaml_str(&file)
        ));
        y.push_str("  files:\n");
        y.push_str(&format!("    - path: {}\n", yaml_str(&file)));
        y.push_str(&format!(
            "      starting_time:\n        nanoseconds_since_epoch: {start}\n"
        ));
        y.push_str(&format!(
            "      duration:\n        nanoseconds: {duration}\n"
        ));
        y.push_str(&format!("      message_count: {count}\n"));
        y.push_str("  custom_data: {}\n");
        y.push_str(&format!(
            "  ros_distro: {}\n",
            yaml_str(&self.options.ros_distro)
        ));
        y
    }

    fn summary(&self) -> BagSummary {
        BagSummary {
            message_count: self.topics.iter().map(|t| t.count).sum(),
            start_ns: self.start_ns.unwrap_or(0),
            end_ns: self.end_ns,
            topics: self
                .topics
                .iter()
                .map(|t| (t.name.clone(), t.type_name.clone(), t.count))
                .collect(),
        }
    }

    fn finish_inner(&mut self) -> Result<BagSummary, BagError> {
        let summary = self.summary();
        let Some(mut inner) = self.inner.take() else {
            return Ok(summary);
        };
        let mut md = BTreeMap::new();
        md.insert("serialized_metadata".to_string(), self.metadata_yaml());
        let path = self.path.clone();
        let werr = |what| {
            let path = path.clone();
            move |source| BagError::Write { path, what, source }
        };
        inner
            .write_metadata(&Metadata {
                name: "rosbag2".into(),
                metadata: md,
            })
            .map_err(werr("rosbag2 metadata"))?;
        inner.finish().map_err(werr("summary"))?;
        let mut buf = inner.into_inner();
        std::io::Write::flush(&mut buf).map_err(|source| BagError::Io {
            path: self.path.clone(),
            what: "flushing the finished bag",
            source,
        })?;
        Ok(summary)
    }

    /// Writes the rosbag2 metadata record, the summary (schemas, channels,
    /// statistics, indexes) and the footer, and closes the file.
    pub fn finish(mut self) -> Result<BagSummary, BagError> {
        self.finish_inner()
    }
}

impl Drop for BagWriter {
    /// Finishes the file when the writer goes out of scope (also on unwind);
    /// errors are lost then, so call [`BagWriter::finish`] to see them.
    fn drop(&mut self) {
        let _ = self.finish_inner();
    }
}

/// A topic must be absolute, non-empty, without whitespace.
fn validate_topic(topic: &str) -> Result<(), BagError> {
    let bad = |why| {
        Err(BagError::BadTopic {
            topic: topic.to_string(),
            why,
        })
    };
    if !topic.starts_with('/') || topic.len() < 2 {
        return bad("it must start with '/' and have a name, e.g. /pulsar_nav/arrivals");
    }
    if topic.ends_with('/') || topic.contains("//") {
        return bad("it must not end with '/' or contain '//'");
    }
    if !topic.bytes().all(|b| {
        b.is_ascii_alphanumeric() || b == b'_' || b == b'/' || b == b'~' || b == b'{' || b == b'}'
    }) {
        return bad("only letters, digits, '_' and '/' are allowed");
    }
    Ok(())
}
