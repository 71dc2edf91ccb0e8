//! `solve`'s input, read on a second thread: there the bag's records are
//! parsed, its chunks decompressed and every `PulseArrival` decoded in
//! place, in batches, while the engine runs on the caller's thread (record
//! parsing and CDR decoding were a fifth of the engine thread's time).
//!
//! The messages, their order and the first error are exactly those of the
//! [`Messages`] it is given: the worker reads them one after the other and
//! stops at the first error, which it passes on in its place.

use std::collections::VecDeque;
use std::path::{Path, PathBuf};
use std::sync::mpsc::{self, Receiver, Sender, SyncSender};
use std::sync::Arc;
use std::thread::{Scope, ScopedJoinHandle};

use crate::bag::{BagError, BagMessage, ChannelInfo, MessageRef, Messages};
use crate::msg::view::{ArrivalFields, KnownNames, PulseArrivalView, SourceName};
use crate::msg::{ClockReading, PulseArrival, RosMessage};

/// Messages per batch (a batch of arrivals is ~100 kB).
pub const BATCH: usize = 1024;
/// A batch ends once the payloads it copies (messages other than
/// arrivals, such as a robot bag's images) pass this many bytes, so that
/// the batches in flight stay a few MB whatever the bag holds.
pub const BATCH_BYTES: usize = 4 << 20;
/// Batches decoded ahead of the engine.
const AHEAD: usize = 4;

/// One message of the bag, in log-time order.
#[derive(Debug)]
pub enum Input<'a> {
    /// A `PulseArrival` (CDR), decoded.
    Arrival(ArrivalRef<'a>),
    /// Any other message, as read.
    Other(MessageRef<'a>),
}

impl Input<'_> {
    /// The message's log time, ns.
    pub fn log_time_ns(&self) -> u64 {
        match self {
            Input::Arrival(a) => a.log_time_ns,
            Input::Other(m) => m.log_time_ns,
        }
    }
}

/// A decoded `PulseArrival`, its names borrowed from the [`ReadAhead`].
#[derive(Clone, Copy, Debug)]
pub struct ArrivalRef<'a> {
    /// Its log time, ns.
    pub log_time_ns: u64,
    /// Its channel.
    pub channel: &'a Arc<ChannelInfo>,
    /// `source_id`.
    pub source: &'a str,
    /// Reception time on the receiver clock.
    pub clock: ClockReading,
    /// The pulse number, if known.
    pub pulse: Option<i64>,
    /// One-sigma timing uncertainty, s.
    pub sigma_s: f64,
}

enum Item {
    Arrival {
        log_time_ns: u64,
        channel: usize,
        fields: ArrivalFields,
    },
    Other(BagMessage),
    Failed(BagError),
}

/// What the worker sends: messages, with the names and channels they were
/// the first to use (the tables are kept on both sides, in step).
struct Batch {
    items: VecDeque<Item>,
    names: Vec<Box<str>>,
    channels: Vec<Arc<ChannelInfo>>,
    /// The worker stops after this one.
    last: bool,
}

/// The caller's end: the messages in order, then `None`. Dropping it stops
/// the worker and waits for its thread to end.
pub struct ReadAhead<'scope> {
    worker: Option<ScopedJoinHandle<'scope, ()>>,
    /// The bag (for errors).
    path: PathBuf,
    rx: Receiver<Batch>,
    recycle: Sender<VecDeque<Item>>,
    items: VecDeque<Item>,
    names: Vec<Box<str>>,
    channels: Vec<Arc<ChannelInfo>>,
    /// The owned parts of the message yielded last.
    other: Option<BagMessage>,
    text: Option<Box<str>>,
    ended: bool,
}

impl<'scope> ReadAhead<'scope> {
    /// Starts the worker on `messages` in `scope`; the error if no thread
    /// can be started.
    pub fn start<'env>(
        scope: &'scope Scope<'scope, 'env>,
        path: &Path,
        messages: Messages<'env>,
    ) -> std::io::Result<ReadAhead<'scope>> {
        let (tx, rx) = mpsc::sync_channel(AHEAD);
        let (recycle, spare) = mpsc::channel();
        let worker = std::thread::Builder::new()
            .name("solve-read".into())
            .spawn_scoped(scope, move || work(messages, &tx, &spare))?;
        Ok(ReadAhead {
            worker: Some(worker),
            path: path.to_path_buf(),
            rx,
            recycle,
            items: VecDeque::new(),
            names: Vec::new(),
            channels: Vec::new(),
            other: None,
            text: None,
            ended: false,
        })
    }

    /// The tables of the two threads out of step (a bug, not bad data).
    fn broken(&self, why: &str) -> BagError {
        BagError::Io {
            path: self.path.clone(),
            what: "reading on the reader thread",
            source: std::io::Error::other(why.to_string()),
        }
    }

    /// The next message (valid until the next call), then, if the bag is
    /// damaged, its error.
    pub fn next_input(&mut self) -> Option<Result<Input<'_>, BagError>> {
        while self.items.is_empty() {
            if self.ended {
                return None;
            }
            let Ok(b) = self.rx.recv() else {
                // Only a worker that panicked hangs up before its last batch.
                self.ended = true;
                return Some(Err(
                    self.broken("the reader thread stopped before the end of the bag")
                ));
            };
            let spent = std::mem::replace(&mut self.items, b.items);
            let _ = self.recycle.send(spent);
            self.names.extend(b.names);
            self.channels.extend(b.channels);
            self.ended = b.last;
        }
        let item = self.items.pop_front()?;
        Some(match item {
            Item::Arrival {
                log_time_ns,
                channel,
                fields,
            } => {
                let named = match &fields.source {
                    SourceName::Known(k) => *k < self.names.len(),
                    SourceName::Text(_) => true,
                };
                let Some(channel) = self.channels.get(channel).filter(|_| named) else {
                    return Some(Err(self.broken("an arrival of an unknown channel or name")));
                };
                let source: &str = match fields.source {
                    SourceName::Known(k) => &self.names[k],
                    SourceName::Text(t) => self.text.insert(t),
                };
                Ok(Input::Arrival(ArrivalRef {
                    log_time_ns,
                    channel,
                    source,
                    clock: fields.clock,
                    pulse: fields.pulse,
                    sigma_s: fields.sigma_s,
                }))
            }
            Item::Other(m) => Ok(Input::Other(self.other.insert(m).as_ref())),
            Item::Failed(e) => {
                self.items.clear();
                self.ended = true;
                Err(e)
            }
        })
    }
}

impl Drop for ReadAhead<'_> {
    fn drop(&mut self) {
        // A closed channel makes the worker's next send fail: it stops.
        // Joining (not only the scope's end) waits until its thread has
        // exited, thread-local destructors included.
        let (_, closed) = mpsc::sync_channel(0);
        drop(std::mem::replace(&mut self.rx, closed));
        if let Some(w) = self.worker.take() {
            let _ = w.join();
        }
    }
}

/// The worker: batches of decoded messages until the end, the first error
/// or a caller that hung up.
fn work(mut messages: Messages<'_>, tx: &SyncSender<Batch>, spare: &Receiver<VecDeque<Item>>) {
    let mut names = KnownNames::new();
    let mut channels: Vec<Arc<ChannelInfo>> = Vec::new();
    let mut last_channel = usize::MAX;
    loop {
        let mut items = spare
            .try_recv()
            .unwrap_or_else(|_| VecDeque::with_capacity(BATCH));
        items.clear();
        let (names_before, channels_before) = (names.len(), channels.len());
        let mut last = false;
        let mut copied = 0;
        while items.len() < BATCH && copied < BATCH_BYTES {
            let m = match messages.next_ref() {
                None => {
                    last = true;
                    break;
                }
                Some(Err(e)) => {
                    items.push_back(Item::Failed(e));
                    last = true;
                    break;
                }
                Some(Ok(m)) => m,
            };
            if m.channel.message_encoding != "cdr"
                || m.channel.schema_name != PulseArrival::TYPE_NAME
            {
                copied += m.data.len();
                items.push_back(Item::Other(m.to_owned_message()));
                continue;
            }
            match PulseArrivalView::decode_fields(m.data, &mut names) {
                Ok(fields) => {
                    if channels
                        .get(last_channel)
                        .is_none_or(|c| !Arc::ptr_eq(c, m.channel))
                    {
                        last_channel = match channels.iter().position(|c| Arc::ptr_eq(c, m.channel))
                        {
                            Some(k) => k,
                            None => {
                                channels.push(Arc::clone(m.channel));
                                channels.len() - 1
                            }
                        };
                    }
                    items.push_back(Item::Arrival {
                        log_time_ns: m.log_time_ns,
                        channel: last_channel,
                        fields,
                    });
                }
                Err(source) => {
                    items.push_back(Item::Failed(BagError::Decode {
                        topic: m.channel.topic.clone(),
                        log_time_ns: m.log_time_ns,
                        source,
                    }));
                    last = true;
                    break;
                }
            }
        }
        let batch = Batch {
            items,
            names: (names_before..names.len())
                .filter_map(|k| names.get(k).map(Box::from))
                .collect(),
            channels: channels[channels_before..].to_vec(),
            last,
        };
        if tx.send(batch).is_err() || last {
            return;
        }
    }
}

/// Every message of `messages` as a line of text (log time, topic, and the
/// arrival's fields, or another message's length and CRC), an error as a
/// last line "error …": read on this thread, as `solve` read before it had
/// a [`ReadAhead`]. The reference that tests and the `bag_reader` fuzz
/// target compare [`listing_ahead`] with.
pub fn listing_direct(mut messages: Messages<'_>) -> Vec<String> {
    let mut out = Vec::new();
    let mut names = KnownNames::new();
    while let Some(x) = messages.next_ref() {
        let x = match x {
            Ok(x) => x,
            Err(e) => {
                out.push(format!("error {e}"));
                break;
            }
        };
        if x.channel.message_encoding != "cdr" || x.channel.schema_name != PulseArrival::TYPE_NAME {
            out.push(other_line(&x));
            continue;
        }
        match PulseArrivalView::decode_with(x.data, &mut names) {
            Ok(v) => out.push(arrival_line(
                x.log_time_ns,
                &x.channel.topic,
                &v.source_id,
                (v.clock, v.pulse, v.sigma_s),
            )),
            Err(source) => {
                let e = BagError::Decode {
                    topic: x.channel.topic.clone(),
                    log_time_ns: x.log_time_ns,
                    source,
                };
                out.push(format!("error {e}"));
                break;
            }
        }
    }
    out
}

/// [`listing_direct`]'s lines, read through a [`ReadAhead`].
pub fn listing_ahead(path: &Path, messages: Messages<'_>) -> Vec<String> {
    std::thread::scope(|s| {
        let mut out = Vec::new();
        let mut a = match ReadAhead::start(s, path, messages) {
            Ok(a) => a,
            Err(e) => {
                out.push(format!("error {e}"));
                return out;
            }
        };
        while let Some(x) = a.next_input() {
            match x {
                Ok(Input::Arrival(a)) => out.push(arrival_line(
                    a.log_time_ns,
                    &a.channel.topic,
                    a.source,
                    (a.clock, a.pulse, a.sigma_s),
                )),
                Ok(Input::Other(m)) => out.push(other_line(&m)),
                Err(e) => {
                    out.push(format!("error {e}"));
                    break;
                }
            }
        }
        out
    })
}

fn arrival_line(
    log_time_ns: u64,
    topic: &str,
    source: &str,
    (clock, pulse, sigma_s): (ClockReading, Option<i64>, f64),
) -> String {
    format!("{log_time_ns} {topic} {source} {clock:?} {pulse:?} {sigma_s:e}")
}

fn other_line(m: &MessageRef<'_>) -> String {
    format!(
        "{} {} {} bytes, CRC {:08x}",
        m.log_time_ns,
        m.channel.topic,
        m.data.len(),
        crc32fast::hash(m.data)
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bag::{BagReader, BagWriter, Qos, WriterOptions};
    use crate::msg::{Header, SourceSet, Time};

    fn arrival(source: &str, k: i64) -> PulseArrival {
        PulseArrival {
            header: Header {
                stamp: Time { sec: 0, nanosec: 0 },
                frame_id: "rx".into(),
            },
            source_id: source.into(),
            clock: ClockReading { sec: k, attos: 17 },
            has_pulse_number: k % 3 != 0,
            pulse_number: k,
            sigma_s: 1e-6,
        }
    }

    fn direct(r: &BagReader) -> Vec<String> {
        listing_direct(r.messages())
    }

    fn ahead(r: &BagReader) -> Vec<String> {
        listing_ahead(r.path(), r.messages())
    }

    /// Several batches, two arrival topics, 70 sources (past the names
    /// kept), out-of-order log times, another type between: the same
    /// messages in the same order as read directly.
    #[test]
    fn reads_what_a_direct_read_reads() {
        let dir = std::env::temp_dir().join(format!("pulsar-nav-readahead-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("a.mcap");
        let opts = WriterOptions {
            chunk_size: 4000,
            compression: None,
            ..WriterOptions::deterministic()
        };
        let mut w = BagWriter::create_with(&path, opts).unwrap();
        let a = w.add_topic::<PulseArrival>("/a", Qos::DEFAULT).unwrap();
        let b = w.add_topic::<PulseArrival>("/b", Qos::DEFAULT).unwrap();
        let set = w.add_topic::<SourceSet>("/set", Qos::LATCHED).unwrap();
        let n = 3 * BATCH as i64 + 17;
        for k in 0..n {
            let log = (10 * k + if k % 5 == 0 { 25 } else { 0 }) as u64;
            let topic = if k % 4 == 0 { &b } else { &a };
            let m = arrival(&format!("S{}", k % 70), k);
            w.write(topic, log, log, &m).unwrap();
            if k % 997 == 0 {
                w.write(&set, log, log, &SourceSet::default()).unwrap();
            }
        }
        w.finish().unwrap();
        let r = BagReader::open(&path).unwrap();
        let want = direct(&r);
        assert_eq!(want.len() as i64, n + n / 997 + 1);
        assert_eq!(ahead(&r), want);
        // A damaged arrival: the messages before it, then its error, once.
        let mut bytes = std::fs::read(&path).unwrap();
        let at = bytes.windows(4).rposition(|x| x == b"S17\0").unwrap();
        bytes[at] = 0xff;
        let r = BagReader::from_bytes("damaged", bytes).unwrap();
        let want = direct(&r);
        let last = want.last().unwrap();
        assert!(
            last.starts_with("error ") && last.contains("CRC of its records"),
            "{last}"
        );
        assert!(want.len() > BATCH, "{}", want.len());
        assert_eq!(ahead(&r), want);
        // A payload that is no PulseArrival: its decoding error, once.
        let path = dir.join("b.mcap");
        let mut w = BagWriter::create_with(&path, WriterOptions::deterministic()).unwrap();
        let c = ChannelInfo {
            id: 0,
            topic: "/raw".into(),
            message_encoding: "cdr".into(),
            schema_name: PulseArrival::TYPE_NAME.into(),
            schema_encoding: "ros2msg".into(),
            schema_text: String::new(),
            metadata: Default::default(),
        };
        let id = w.add_raw_channel(&c).unwrap();
        for k in 0..5u32 {
            let bytes = crate::msg::to_cdr(&arrival("S", k.into())).unwrap();
            let data = if k == 3 { &bytes[..9] } else { &bytes[..] };
            w.write_raw(id, k, k.into(), k.into(), data).unwrap();
        }
        w.finish().unwrap();
        let r = BagReader::open(&path).unwrap();
        let want = direct(&r);
        assert_eq!(want.len(), 4);
        assert!(want[3].starts_with("error topic /raw"), "{:?}", want[3]);
        assert_eq!(ahead(&r), want);
        // Large messages of another type between arrivals: batches end by
        // bytes (1 MB each, BATCH_BYTES 4 MB), the same messages in order.
        let path = dir.join("c.mcap");
        let mut w = BagWriter::create_with(&path, WriterOptions::deterministic()).unwrap();
        let a = w.add_topic::<PulseArrival>("/a", Qos::DEFAULT).unwrap();
        let image = ChannelInfo {
            topic: "/camera".into(),
            schema_name: "sensor_msgs/msg/Image".into(),
            ..c.clone()
        };
        let id = w.add_raw_channel(&image).unwrap();
        let big = vec![7u8; 1 << 20];
        for k in 0..40i64 {
            let log = 10 * k as u64;
            w.write(&a, log, log, &arrival("S", k)).unwrap();
            if k % 2 == 0 {
                w.write_raw(id, k as u32, log + 1, log + 1, &big).unwrap();
            }
        }
        w.finish().unwrap();
        let r = BagReader::open(&path).unwrap();
        let want = direct(&r);
        assert_eq!(want.len(), 60);
        assert_eq!(ahead(&r), want);
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
