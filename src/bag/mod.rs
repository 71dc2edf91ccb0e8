//! rosbag2-compatible MCAP bags: a [`writer::BagWriter`] that files what
//! `ros2 bag` and rosbags accept (profile `ros2`, `ros2msg` schemas, `cdr`
//! channels with QoS and RIHS01 metadata, the `rosbag2` metadata record,
//! zstd chunks, a flush at least once a second), and a streaming
//! [`reader::BagReader`] that survives truncated and damaged files.

mod prefetch;
pub mod reader;
mod records;
pub mod writer;

use std::path::PathBuf;

use thiserror::Error;

use crate::msg::MsgError;

pub use reader::{
    BagMessage, BagReader, ChannelInfo, KnownMessage, MessageRef, Messages, UnfinishedEnd,
};
pub use writer::{BagSummary, BagWriter, Topic, WriterOptions};

/// Why a bag could not be written or read.
#[derive(Debug, Error)]
pub enum BagError {
    /// Opening, creating, mapping or writing the file failed.
    #[error("{path}: {what}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// What was being done.
        what: &'static str,
        /// The OS error.
        source: std::io::Error,
    },
    /// The MCAP library refused a write.
    #[error("{path}: writing the MCAP {what} failed: {source}")]
    Write {
        /// The file.
        path: PathBuf,
        /// Which part.
        what: &'static str,
        /// The library's error.
        source: mcap::McapError,
    },
    /// A topic name is not a ROS 2 topic name.
    #[error("topic name {topic:?} is not valid: {why}")]
    BadTopic {
        /// The name.
        topic: String,
        /// What is wrong.
        why: &'static str,
    },
    /// A message could not be encoded for writing.
    #[error("encoding a message for topic {topic}: {source}")]
    Encode {
        /// The topic.
        topic: String,
        /// The CDR error.
        source: MsgError,
    },
    /// The file does not start with the MCAP magic.
    #[error("{path} is not an MCAP file (no MCAP magic at byte 0); give a .mcap file or a rosbag2 directory holding one")]
    NotMcap {
        /// The file.
        path: PathBuf,
    },
    /// The file ends early (a killed recorder, a partial copy).
    #[error("{path} is truncated at byte {offset}: {detail}; the messages before that offset were read (was the recorder killed? re-record, or use what was read)")]
    Truncated {
        /// The file.
        path: PathBuf,
        /// Byte offset of the first record that is not complete.
        offset: u64,
        /// What was found there.
        detail: String,
    },
    /// A record cannot be parsed or decompressed, or fails its CRC.
    #[error(
        "{path} is damaged at byte {offset}: {detail}; the messages before that offset were read"
    )]
    Corrupt {
        /// The file.
        path: PathBuf,
        /// Byte offset of the damaged record (for a chunk: the chunk record).
        offset: u64,
        /// What is wrong.
        detail: String,
    },
    /// A rosbag2 directory holds no `.mcap` file, or several.
    #[error("{path}: {why}")]
    BagDirectory {
        /// The directory.
        path: PathBuf,
        /// What is wrong.
        why: String,
    },
    /// A message's schema is not one pulsar-nav knows.
    #[error("topic {topic}: schema {schema:?} (encoding {encoding:?}) is not a type pulsar-nav decodes; skip this topic or decode its raw payload yourself")]
    UnknownSchema {
        /// The topic.
        topic: String,
        /// The schema name (empty when the channel has none).
        schema: String,
        /// The message encoding.
        encoding: String,
    },
    /// A message was asked for as the wrong type.
    #[error("topic {topic} carries {schema}, not {wanted}")]
    WrongType {
        /// The topic.
        topic: String,
        /// Its schema.
        schema: String,
        /// The type asked for.
        wanted: &'static str,
    },
    /// A payload could not be decoded as its schema.
    #[error("topic {topic}, message at log time {log_time_ns} ns: {source}")]
    Decode {
        /// The topic.
        topic: String,
        /// Log time of the message.
        log_time_ns: u64,
        /// The CDR error.
        source: MsgError,
    },
}

/// The reliability QoS policy.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Reliability {
    /// Reliable.
    Reliable,
    /// Best effort.
    BestEffort,
}

/// The durability QoS policy.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Durability {
    /// Volatile.
    Volatile,
    /// Transient local (latched).
    TransientLocal,
}

/// The QoS a topic was offered with, as recorded in the bag (history is
/// always keep-last; deadline, lifespan and lease are infinite, liveliness
/// automatic).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Qos {
    /// Keep-last depth.
    pub depth: u32,
    /// Reliability.
    pub reliability: Reliability,
    /// Durability.
    pub durability: Durability,
}

impl Qos {
    /// Reliable, volatile, depth 10: the ROS 2 default.
    pub const DEFAULT: Qos = Qos {
        depth: 10,
        reliability: Reliability::Reliable,
        durability: Durability::Volatile,
    };
    /// Reliable, transient local, depth 1: for latched topics like the
    /// source set.
    pub const LATCHED: Qos = Qos {
        depth: 1,
        reliability: Reliability::Reliable,
        durability: Durability::TransientLocal,
    };

    /// The YAML dict rosbag2 (metadata version 9) writes, each line indented
    /// by `indent` spaces, the first prefixed by `- `.
    pub fn to_yaml_item(&self, indent: usize) -> String {
        let pad = " ".repeat(indent);
        let inf = format!("\n{pad}    sec: 9223372036\n{pad}    nsec: 854775807");
        format!(
            "{pad}- history: keep_last\n{pad}  depth: {}\n{pad}  reliability: {}\n{pad}  durability: {}\n\
             {pad}  deadline:{inf}\n{pad}  lifespan:{inf}\n{pad}  liveliness: automatic\n\
             {pad}  liveliness_lease_duration:{inf}\n{pad}  avoid_ros_namespace_conventions: false\n",
            self.depth,
            match self.reliability {
                Reliability::Reliable => "reliable",
                Reliability::BestEffort => "best_effort",
            },
            match self.durability {
                Durability::Volatile => "volatile",
                Durability::TransientLocal => "transient_local",
            },
        )
    }
}

impl Default for Qos {
    fn default() -> Self {
        Qos::DEFAULT
    }
}

/// A YAML double-quoted scalar.
pub(crate) fn yaml_str(s: &str) -> String {
    let mut out = String::from("\"");
    for c in s.chars() {
        match c {
            '"' => out.push_str("\\\""),
            '\\' => out.push_str("\\\\"),
            '\n' => out.push_str("\\n"),
            c if (c as u32) < 0x20 => out.push_str(&format!("\\x{:02x}", c as u32)),
            c => out.push(c),
        }
    }
    out.push('"');
    out
}
