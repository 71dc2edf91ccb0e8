//! `record` and `replay` over DDS, with the crate's rosbag2-compatible
//! [`BagWriter`] and [`BagReader`].
//!
//! ros2-client has no raw-bytes subscription, so both sides are typed: the
//! types are those pulsar-nav knows ([`KNOWN_TYPES`]); topics of other
//! types are skipped with a warning.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use ros2_client::dds::rustdds::mio1::{Events, Interest, Poll, Token};
use ros2_client::qos::{Durability, History, Reliability, WhenFull};
use ros2_client::{
    Context, MessageTypeName, Name, Node, NodeName, NodeOptions, Publisher, QosProfile,
    Subscription,
};
use thiserror::Error;

use crate::bag::{self, BagError, BagReader, BagWriter, Qos, WriterOptions};
use crate::msg::*;

use super::args::RosArgs;
use super::context::{create_context, ContextError, DdsOptions};

/// The message types `record` and `replay` carry.
pub const KNOWN_TYPES: &[&str] = &[
    PulseArrival::TYPE_NAME,
    NavFix::TYPE_NAME,
    SourceSet::TYPE_NAME,
    Truth::TYPE_NAME,
    Odometry::TYPE_NAME,
    PoseWithCovarianceStamped::TYPE_NAME,
    DiagnosticArray::TYPE_NAME,
    Time::TYPE_NAME,
];

/// Why recording or replaying failed.
#[derive(Debug, Error)]
pub enum BagIoError {
    /// DDS set-up.
    #[error(transparent)]
    Context(#[from] ContextError),
    /// The bag.
    #[error(transparent)]
    Bag(#[from] BagError),
    /// ros2-client refused something.
    #[error("creating the ROS {what} failed: {why}")]
    Create {
        /// What.
        what: String,
        /// Why.
        why: String,
    },
    /// A topic's type is not known.
    #[error("topic {topic}: type {type_name:?} is not one pulsar-nav can record (known: {known})")]
    UnknownType {
        /// Topic.
        topic: String,
        /// Its type.
        type_name: String,
        /// The known types.
        known: String,
    },
    /// A topic was not discovered in time.
    #[error("topic {0} was not discovered within {1} s: is its publisher running (same ROS_DOMAIN_ID, same discovery range)? Or give its type as TOPIC@pkg/msg/Type")]
    NotDiscovered(String, f64),
    /// A bad topic name.
    #[error("{0:?} is not a valid ROS topic name")]
    BadName(String),
    /// OS-level failure.
    #[error("{what}: {source}")]
    Io {
        /// What.
        what: &'static str,
        /// The error.
        source: std::io::Error,
    },
    /// Publishing failed.
    #[error("publishing on {topic} failed: {why}")]
    Publish {
        /// Topic.
        topic: String,
        /// Why.
        why: String,
    },
}

pub(crate) fn create_err(
    what: impl Into<String>,
) -> impl FnOnce(ros2_client::CreateError) -> BagIoError {
    let what = what.into();
    move |e| BagIoError::Create {
        what,
        why: format!("{e:?}"),
    }
}

pub(crate) fn mtn(type_name: &str) -> MessageTypeName {
    let mut it = type_name.split('/');
    let pkg = it.next().unwrap_or("");
    let ty = it.next_back().unwrap_or("");
    MessageTypeName::new(pkg, ty)
}

pub(crate) fn absolute(topic: &str) -> String {
    if topic.starts_with('/') {
        topic.to_string()
    } else {
        format!("/{topic}")
    }
}

pub(crate) fn ros_name(t: &str) -> Result<Name, BagIoError> {
    Name::parse(t).map_err(|_| BagIoError::BadName(t.into()))
}

pub(crate) fn new_node(dds: DdsOptions, name: &str) -> Result<(Context, Node), BagIoError> {
    let ctx = create_context(dds)?;
    let node = ctx
        .new_node(
            NodeName::new("/", name).map_err(|_| BagIoError::BadName(name.into()))?,
            NodeOptions::new()
                .enable_rosout(false)
                .start_parameter_services(false),
        )
        .map_err(|e| BagIoError::Create {
            what: "node".into(),
            why: format!("{e:?}"),
        })?;
    Ok((ctx, node))
}

pub(crate) fn stop_flag() -> Result<Arc<AtomicBool>, BagIoError> {
    let stop = Arc::new(AtomicBool::new(false));
    for sig in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
        signal_hook::flag::register(sig, Arc::clone(&stop)).map_err(|source| BagIoError::Io {
            what: "installing the SIGINT/SIGTERM handler",
            source,
        })?;
    }
    Ok(stop)
}

pub(crate) fn spawn_spinner(node: &mut Node) -> Result<std::thread::JoinHandle<()>, BagIoError> {
    let spinner = node.spinner().map_err(create_err("spinner"))?;
    std::thread::Builder::new()
        .name("ros-spinner".into())
        .spawn(move || {
            let _ = futures::executor::block_on(spinner.spin());
        })
        .map_err(|source| BagIoError::Io {
            what: "spawning the spinner",
            source,
        })
}

fn now_ns() -> u64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_nanos() as u64)
        .unwrap_or(0)
}

// ---------------------------------------------------------------- record

trait Recorder {
    fn source(&mut self) -> &mut dyn ros2_client::dds::rustdds::mio1::event::Source;
    fn drain(&mut self, w: &mut BagWriter) -> Result<u64, BagError>;
}

struct Rec<T: RosMessage> {
    sub: Subscription<T>,
    topic: bag::Topic<T>,
}

impl<T: RosMessage + 'static> Recorder for Rec<T> {
    fn source(&mut self) -> &mut dyn ros2_client::dds::rustdds::mio1::event::Source {
        &mut self.sub
    }
    fn drain(&mut self, w: &mut BagWriter) -> Result<u64, BagError> {
        let mut n = 0;
        while let Ok(Some((m, info))) = self.sub.take() {
            let recv = now_ns();
            let sent = info
                .source_timestamp()
                .map(|t| t.to_nanos().max(0) as u64)
                .unwrap_or(recv);
            w.write(&self.topic, recv, sent, &m)?;
            n += 1;
        }
        Ok(n)
    }
}

fn make_rec<T: RosMessage + 'static>(
    node: &mut Node,
    w: &mut BagWriter,
    topic: &str,
    qos: &QosProfile,
) -> Result<Box<dyn Recorder>, BagIoError> {
    let t = node
        .create_topic(&ros_name(topic)?, mtn(T::TYPE_NAME), qos)
        .map_err(create_err(format!("topic {topic}")))?;
    let sub = node
        .create_subscription::<T>(&t, Some(qos.clone()))
        .map_err(create_err(format!("subscription {topic}")))?;
    let bt = w.add_topic::<T>(topic, Qos::DEFAULT)?;
    Ok(Box::new(Rec { sub, topic: bt }))
}

/// What `record` does.
#[derive(Clone, Debug)]
pub struct RecordOptions {
    /// Output `.mcap`.
    pub output: PathBuf,
    /// Topics, each `NAME` or `NAME@pkg/msg/Type`.
    pub topics: Vec<String>,
    /// DDS options.
    pub dds: DdsOptions,
    /// How long to wait for the topics to be discovered, s.
    pub discovery_timeout_s: f64,
    /// Stop after this long, s (None: until SIGINT/SIGTERM).
    pub duration_s: Option<f64>,
}

/// Records until SIGINT/SIGTERM (or the duration); returns the summary.
pub fn record(o: &RecordOptions) -> Result<bag::BagSummary, BagIoError> {
    let stop = stop_flag()?;
    let (ctx, mut node) = new_node(o.dds, "pulsar_nav_record")?;
    let spin = spawn_spinner(&mut node)?;
    let mut wanted: BTreeMap<String, Option<String>> = BTreeMap::new();
    for t in &o.topics {
        match t.split_once('@') {
            Some((n, ty)) => wanted.insert(absolute(n), Some(ty.to_string())),
            None => wanted.insert(absolute(t), None),
        };
    }
    discover_types(&ctx, &mut wanted, o.discovery_timeout_s, &stop)?;
    // rosbag2-style: write X.mcap.partial (flushed at least once a second,
    // so a SIGKILL loses at most ~1 s; `pulsar-nav recover` finishes it) and
    // rename it to X.mcap on a clean stop.
    let partial = partial_path(&o.output);
    let mut w = BagWriter::create_with(
        &partial,
        WriterOptions {
            recorded_name: o
                .output
                .file_name()
                .map(|f| f.to_string_lossy().into_owned()),
            ..WriterOptions::default()
        },
    )?;
    let qos = QosProfile::subscription_default()
        .reliability(Reliability::Reliable {
            when_full: WhenFull::DEFAULT,
        })
        .history(History::KeepLast { depth: 100_000 });
    let mut recs: Vec<Box<dyn Recorder>> = Vec::new();
    for (name, ty) in &wanted {
        let ty = ty.clone().unwrap_or_default();
        let r = match ty.as_str() {
            PulseArrival::TYPE_NAME => make_rec::<PulseArrival>(&mut node, &mut w, name, &qos)?,
            NavFix::TYPE_NAME => make_rec::<NavFix>(&mut node, &mut w, name, &qos)?,
            SourceSet::TYPE_NAME => make_rec::<SourceSet>(&mut node, &mut w, name, &qos)?,
            Truth::TYPE_NAME => make_rec::<Truth>(&mut node, &mut w, name, &qos)?,
            Odometry::TYPE_NAME => make_rec::<Odometry>(&mut node, &mut w, name, &qos)?,
            PoseWithCovarianceStamped::TYPE_NAME => {
                make_rec::<PoseWithCovarianceStamped>(&mut node, &mut w, name, &qos)?
            }
            DiagnosticArray::TYPE_NAME => {
                make_rec::<DiagnosticArray>(&mut node, &mut w, name, &qos)?
            }
            Time::TYPE_NAME => make_rec::<Time>(&mut node, &mut w, name, &qos)?,
            _ => {
                return Err(BagIoError::UnknownType {
                    topic: name.clone(),
                    type_name: ty,
                    known: KNOWN_TYPES.join(", "),
                })
            }
        };
        recs.push(r);
    }
    let mut poll = Poll::new().map_err(|source| BagIoError::Io {
        what: "creating the poll set",
        source,
    })?;
    for (i, r) in recs.iter_mut().enumerate() {
        poll.registry()
            .register(r.source(), Token(i), Interest::READABLE)
            .map_err(|source| BagIoError::Io {
                what: "registering a subscription",
                source,
            })?;
    }
    eprintln!(
        "[INFO] [record]: recording {} topic(s) to {} ({}); SIGINT finishes it as {}",
        recs.len(),
        partial.display(),
        o.dds.describe(),
        o.output.display()
    );
    let started = Instant::now();
    let mut events = Events::with_capacity(64);
    let mut last_flush = Instant::now();
    let mut unflushed = 0u64;
    while !stop.load(Ordering::Relaxed) {
        if o.duration_s
            .is_some_and(|d| started.elapsed().as_secs_f64() >= d)
        {
            break;
        }
        let _ = poll.poll(&mut events, Some(Duration::from_millis(50)));
        for r in recs.iter_mut() {
            unflushed += r.drain(&mut w)?;
        }
        if unflushed > 0 && last_flush.elapsed() >= Duration::from_secs(1) {
            w.flush()?;
            last_flush = Instant::now();
            unflushed = 0;
        }
    }
    for r in recs.iter_mut() {
        r.drain(&mut w)?;
    }
    let summary = w.finish()?;
    std::fs::rename(&partial, &o.output).map_err(|source| BagIoError::Io {
        what: "renaming the finished X.mcap.partial to X.mcap",
        source,
    })?;
    node.stop_spinner();
    drop(recs);
    let _ = spin.join();
    drop(node);
    drop(ctx);
    Ok(summary)
}

/// `X.mcap.partial` for `X.mcap`: where `record` writes until it stops
/// cleanly.
pub fn partial_path(output: &Path) -> PathBuf {
    let mut name = output.as_os_str().to_os_string();
    name.push(".partial");
    PathBuf::from(name)
}

/// Fills in the types of `wanted` topics (absolute names) that have none
/// from DDS discovery, waiting at most `timeout_s`.
pub(crate) fn discover_types(
    ctx: &Context,
    wanted: &mut BTreeMap<String, Option<String>>,
    timeout_s: f64,
    stop: &AtomicBool,
) -> Result<(), BagIoError> {
    let deadline = Instant::now() + Duration::from_secs_f64(timeout_s.max(0.0));
    loop {
        let found = ctx.discovered_topics();
        for (name, ty) in wanted.iter_mut() {
            if ty.is_none() {
                if let Some(d) = found
                    .iter()
                    .find(|d| absolute(&d.name) == *name || d.name == format!("rt{name}"))
                {
                    *ty = Some(
                        d.type_name
                            .replace("::msg::dds_::", "/msg/")
                            .trim_end_matches('_')
                            .to_string(),
                    );
                }
            }
        }
        if wanted.values().all(|t| t.is_some()) {
            break;
        }
        if Instant::now() > deadline || stop.load(Ordering::Relaxed) {
            let missing = wanted
                .iter()
                .find(|(_, t)| t.is_none())
                .map(|(n, _)| n.clone())
                .unwrap_or_default();
            return Err(BagIoError::NotDiscovered(missing, timeout_s));
        }
        std::thread::sleep(Duration::from_millis(100));
    }
    Ok(())
}

// ---------------------------------------------------------------- replay

/// What `replay` does.
#[derive(Clone, Debug)]
pub struct ReplayOptions {
    /// The bag.
    pub input: PathBuf,
    /// Pace multiplier (ignored with `fast`).
    pub rate: f64,
    /// As fast as the subscribers take them (Reliable, blocking, no loss).
    pub fast: bool,
    /// Publish `/clock` from the bag's log times.
    pub clock: bool,
    /// `-r` remaps.
    pub ros: RosArgs,
    /// DDS options.
    pub dds: DdsOptions,
    /// Topics (after remapping) to wait for a subscriber on before starting;
    /// empty: every PulseArrival topic.
    pub wait_for: Vec<String>,
    /// How long to wait for those subscribers, s.
    pub wait_s: f64,
    /// How long to keep the publishers alive after the last message, s
    /// (reliable retransmissions).
    pub linger_s: f64,
}

trait Player {
    fn publish(&self, data: &bag::BagMessage) -> Result<(), String>;
    fn subscribers(&self, node: &Node) -> usize;
}

struct Play<T: RosMessage> {
    publisher: Publisher<T>,
    topic: String,
}

impl<T: RosMessage + 'static> Player for Play<T> {
    fn publish(&self, m: &bag::BagMessage) -> Result<(), String> {
        let mut msg: T = m.decode().map_err(|e| e.to_string())?;
        // Reliable back-pressure: each try blocks up to 1 s for the
        // subscribers to acknowledge; give up after a minute.
        for _ in 0..60 {
            match self.publisher.publish(msg) {
                Ok(()) => return Ok(()),
                Err(ros2_client::WriteError::WouldBlock { data }) => {
                    msg = data;
                }
                Err(e) => return Err(format!("{}: {e}", self.topic)),
            }
        }
        Err(format!(
            "{}: the subscribers acknowledged nothing for 60 s (stopped or stuck?)",
            self.topic
        ))
    }
    fn subscribers(&self, node: &Node) -> usize {
        self.publisher.get_subscription_count(node)
    }
}

fn make_play<T: RosMessage + 'static>(
    node: &mut Node,
    topic: &str,
    qos: &QosProfile,
) -> Result<Box<dyn Player>, BagIoError> {
    let t = node
        .create_topic(&ros_name(topic)?, mtn(T::TYPE_NAME), qos)
        .map_err(create_err(format!("topic {topic}")))?;
    let publisher = node
        .create_publisher::<T>(&t, Some(qos.clone()))
        .map_err(create_err(format!("publisher {topic}")))?;
    Ok(Box::new(Play {
        publisher,
        topic: topic.to_string(),
    }))
}

/// Replays a bag; returns the number of messages published.
pub fn replay(o: &ReplayOptions) -> Result<u64, BagIoError> {
    let stop = stop_flag()?;
    let reader = BagReader::open(&o.input)?;
    let mut channels: BTreeMap<String, (String, bool)> = BTreeMap::new();
    for m in reader.messages() {
        let m = m?;
        let latched = m
            .channel
            .metadata
            .get("offered_qos_profiles")
            .is_some_and(|q| q.contains("transient_local"));
        channels
            .entry(m.channel.topic.clone())
            .or_insert((m.channel.schema_name.clone(), latched));
    }
    let (ctx, mut node) = new_node(o.dds, "pulsar_nav_replay")?;
    let spin = spawn_spinner(&mut node)?;
    let when_full = WhenFull::Wait(Duration::from_secs(1));
    let base = QosProfile::publisher_default()
        .reliability(Reliability::Reliable { when_full })
        .history(History::KeepAll);
    let mut players: BTreeMap<String, (String, Box<dyn Player>)> = BTreeMap::new();
    for (topic, (ty, latched)) in &channels {
        let out = absolute(&o.ros.remap(topic, "pulsar_nav_replay"));
        let qos = if *latched {
            base.clone()
                .durability(Durability::TransientLocal)
                .history(History::KeepLast { depth: 1 })
        } else {
            base.clone()
        };
        let p = match ty.as_str() {
            PulseArrival::TYPE_NAME => make_play::<PulseArrival>(&mut node, &out, &qos)?,
            NavFix::TYPE_NAME => make_play::<NavFix>(&mut node, &out, &qos)?,
            SourceSet::TYPE_NAME => make_play::<SourceSet>(&mut node, &out, &qos)?,
            Truth::TYPE_NAME => make_play::<Truth>(&mut node, &out, &qos)?,
            Odometry::TYPE_NAME => make_play::<Odometry>(&mut node, &out, &qos)?,
            PoseWithCovarianceStamped::TYPE_NAME => {
                make_play::<PoseWithCovarianceStamped>(&mut node, &out, &qos)?
            }
            DiagnosticArray::TYPE_NAME => make_play::<DiagnosticArray>(&mut node, &out, &qos)?,
            _ => {
                eprintln!("[WARN] [replay]: skipping topic {topic}: type {ty:?} is not one pulsar-nav replays");
                continue;
            }
        };
        players.insert(topic.clone(), (out, p));
    }
    let clock_pub: Option<Publisher<Time>> = if o.clock {
        let q = QosProfile::publisher_default().history(History::KeepLast { depth: 1 });
        let t = node
            .create_topic(&ros_name("/clock")?, mtn(Time::TYPE_NAME), &q)
            .map_err(create_err("topic /clock"))?;
        Some(
            node.create_publisher(&t, None)
                .map_err(create_err("publisher /clock"))?,
        )
    } else {
        None
    };
    let wait_for: Vec<&String> = players
        .iter()
        .filter(|(k, (out, _))| {
            if o.wait_for.is_empty() {
                channels[*k].0 == PulseArrival::TYPE_NAME
            } else {
                o.wait_for.iter().any(|w| absolute(w) == *out)
            }
        })
        .map(|(k, _)| k)
        .collect();
    let deadline = Instant::now() + Duration::from_secs_f64(o.wait_s.max(0.0));
    for k in &wait_for {
        let (out, p) = &players[*k];
        while p.subscribers(&node) == 0
            && Instant::now() < deadline
            && !stop.load(Ordering::Relaxed)
        {
            std::thread::sleep(Duration::from_millis(50));
        }
        if p.subscribers(&node) == 0 {
            eprintln!(
                "[WARN] [replay]: no subscriber on {out} after {} s; publishing anyway",
                o.wait_s
            );
        }
    }
    // Give the matched readers a moment to finish their side of discovery.
    std::thread::sleep(Duration::from_millis(300));
    eprintln!(
        "[INFO] [replay]: replaying {} topic(s) from {} ({}, {})",
        players.len(),
        o.input.display(),
        if o.fast {
            "as fast as the subscribers take them".to_string()
        } else {
            format!("rate {}", o.rate)
        },
        o.dds.describe()
    );
    let start_wall = Instant::now();
    let mut first_log: Option<u64> = None;
    let mut last_clock: Option<u64> = None;
    let mut n = 0u64;
    for m in reader.messages() {
        if stop.load(Ordering::Relaxed) {
            break;
        }
        let m = m?;
        let Some((out, p)) = players.get(&m.channel.topic) else {
            continue;
        };
        let t0 = *first_log.get_or_insert(m.log_time_ns);
        if !o.fast && o.rate > 0.0 {
            let due =
                Duration::from_secs_f64((m.log_time_ns.saturating_sub(t0)) as f64 * 1e-9 / o.rate);
            let el = start_wall.elapsed();
            if due > el {
                std::thread::sleep(due - el);
            }
        }
        if let Some(c) = &clock_pub {
            if last_clock.is_none_or(|l| m.log_time_ns >= l + 10_000_000) {
                let _ = c.publish(Time::from_nanos(m.log_time_ns as i64));
                last_clock = Some(m.log_time_ns);
            }
        }
        p.publish(&m).map_err(|why| BagIoError::Publish {
            topic: out.clone(),
            why,
        })?;
        n += 1;
    }
    let linger = Instant::now() + Duration::from_secs_f64(o.linger_s.max(0.0));
    while Instant::now() < linger && !stop.load(Ordering::Relaxed) {
        std::thread::sleep(Duration::from_millis(50));
    }
    node.stop_spinner();
    drop(players);
    drop(clock_pub);
    let _ = spin.join();
    drop(node);
    drop(ctx);
    Ok(n)
}

/// Whether `path` looks like something `replay` can open.
pub fn check_input(path: &Path) -> Result<(), BagIoError> {
    BagReader::open(path)?;
    Ok(())
}
