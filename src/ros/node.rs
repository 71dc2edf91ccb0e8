//! The navigator node: `pulse_arrivals` (and `source_set`) in; `~/fix`,
//! `~/odom`, `~/fix_detail` and `/diagnostics` out; parameters served with
//! descriptors and applied atomically. The same parameters
//! ([`crate::params`]), the same [`Navigator`] and the same message
//! conversions ([`crate::msg::convert`]) as the offline `solve`.
//!
//! The null frame is the `sources.*` parameters' or, when they give none,
//! the first `SourceSet` received on `source_set` (latched), exactly as
//! `solve` takes a bag's; arrivals that come before it are held back (up to
//! `input.queue_depth`) and pushed in order once it is known.
//!
//! One thread runs the ros2-client Spinner (discovery, `/clock`); the main
//! thread polls the subscription and the six parameter services with mio
//! and publishes diagnostics every `diagnostics.period_s`. SIGINT and
//! SIGTERM end the loop; the node is dropped cleanly.

use std::collections::HashMap;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use ros2_client::dds::rustdds::mio1::{Events, Interest, Poll, Token};
use ros2_client::parameters::raw;
use ros2_client::qos::{Durability, History, Reliability, WhenFull};
use ros2_client::rcl_interfaces::*;
use ros2_client::service::{Server, ServiceMapping};
use ros2_client::{
    Context, MessageTypeName, Name, Node, NodeName, NodeOptions, ParameterValue as RclValue,
    Publisher, QosProfile, ServiceTypeName, Subscription,
};
use thiserror::Error;

use crate::engine::{ArrivalError, FixAttempt, Method, Navigator};
use crate::frame::NullFrame;
use crate::msg::convert::{
    nav_fix_with_header, odometry, pose_with_covariance_with_header, ros_stamp_at, sources_from_set,
};
use crate::msg::{
    DiagnosticArray, Header, NavFix, Odometry, PoseWithCovarianceStamped, PulseArrival, RosMessage,
    SourceSet, Time,
};
use crate::params::{nav_setup, NavSetup, ParamMap};
use crate::solver::{Fix, FixStatus};
use crate::source::{Source, SourceId};
use crate::tracker::{RejectReason, SlipReason, TrackOutcome};

use super::args::{fully_qualified, ArgsError, RosArgs};
use super::context::{create_context, ContextError, DdsOptions};
use super::diagnostics::{self, DiagInput, InputCounters};
use super::params::ParamStore;

/// Why the node could not start.
#[derive(Debug, Error)]
pub enum NodeError {
    /// Bad `--ros-args`.
    #[error(transparent)]
    Args(#[from] ArgsError),
    /// DDS setup.
    #[error(transparent)]
    Context(#[from] ContextError),
    /// The start-up parameters do not make a navigator.
    #[error("the parameters do not define a usable navigator: {0}")]
    Params(String),
    /// ros2-client refused to create something.
    #[error("creating the ROS {what} failed: {why}")]
    Create {
        /// What.
        what: String,
        /// Why.
        why: String,
    },
    /// A name is not a ROS name.
    #[error("{0:?} is not a valid ROS topic or node name (letters, digits, '_' and '/', no '__')")]
    BadName(String),
    /// Signal handler or poll set-up.
    #[error("{what}: {source}")]
    Io {
        /// What.
        what: &'static str,
        /// The OS error.
        source: std::io::Error,
    },
}

fn create_err(what: impl Into<String>) -> impl FnOnce(ros2_client::CreateError) -> NodeError {
    let what = what.into();
    move |e| NodeError::Create {
        what,
        why: format!("{e:?}"),
    }
}

/// How to start the node.
#[derive(Clone, Debug, Default)]
pub struct NodeConfig {
    /// The ROS arguments.
    pub ros: RosArgs,
    /// `--localhost-only`: loopback only regardless of the environment.
    pub localhost_only: bool,
    /// `--domain-id` (overrides `ROS_DOMAIN_ID`).
    pub domain_id: Option<u16>,
}

/// Default node name.
pub const DEFAULT_NODE_NAME: &str = "pulsar_nav";

/// A topic name resolved against the node's namespace and name: `~/x` is
/// `<ns>/<node>/x`, `x` is `<ns>/x`, `/x` stays.
pub fn resolve_topic(name: &str, ns: &str, node: &str) -> String {
    if let Some(rest) = name.strip_prefix("~/") {
        format!("{}/{rest}", fully_qualified(ns, node))
    } else if name.starts_with('/') {
        name.to_string()
    } else if ns == "/" || ns.is_empty() {
        format!("/{name}")
    } else {
        format!("{}/{name}", ns.trim_end_matches('/'))
    }
}

fn ros_name(full: &str) -> Result<Name, NodeError> {
    Name::parse(full).map_err(|_| NodeError::BadName(full.into()))
}

fn type_name<T: RosMessage>() -> MessageTypeName {
    let mut it = T::TYPE_NAME.split('/');
    let pkg = it.next().unwrap_or("");
    let ty = it.next_back().unwrap_or("");
    MessageTypeName::new(pkg, ty)
}

/// The setup a parameter map gives ([`nav_setup`]) and its null frame:
/// the parameters' sources, else `input` (a SourceSet's), less
/// `sources.exclude` ([`NavSetup::frame_sources`]); `None` while neither
/// gives any source.
pub fn build_setup(
    m: &ParamMap,
    input: &[Source],
) -> Result<(NavSetup, Option<NullFrame>), String> {
    let setup = nav_setup(m).map_err(|e| e.to_string())?;
    if setup.sources.is_empty() && input.is_empty() {
        return Ok((setup, None));
    }
    let sources = setup.frame_sources(input).map_err(|e| e.to_string())?;
    let frame = NullFrame::new(sources).map_err(|e| e.to_string())?;
    Ok((setup, Some(frame)))
}

/// Rate-limited logging to stderr (one line per key per 5 s, with the
/// number suppressed).
struct Log {
    node: String,
    last: HashMap<&'static str, (Instant, u64)>,
}

impl Log {
    fn info(&self, msg: &str) {
        eprintln!("[INFO] [{}]: {msg}", self.node);
    }
    fn warn(&self, msg: &str) {
        eprintln!("[WARN] [{}]: {msg}", self.node);
    }
    fn limited(&mut self, key: &'static str, msg: impl FnOnce() -> String) {
        let now = Instant::now();
        let e = self
            .last
            .entry(key)
            .or_insert((now - Duration::from_secs(3600), 0));
        if now.duration_since(e.0) >= Duration::from_secs(5) {
            let suppressed = e.1;
            *e = (now, 0);
            let extra = if suppressed > 0 {
                format!(" ({suppressed} similar suppressed)")
            } else {
                String::new()
            };
            eprintln!("[WARN] [{}]: {}{extra}", self.node, msg());
        } else {
            e.1 += 1;
        }
    }
}

struct ParamServers {
    get: Server<GetParametersRequest, GetParametersResponse>,
    types: Server<GetParameterTypesRequest, GetParameterTypesResponse>,
    set: Server<SetParametersRequest, SetParametersResponse>,
    set_atomic: Server<SetParametersRequest, SetParametersAtomicallyResponse>,
    list: Server<ListParametersRequest, ListParametersResponse>,
    describe: Server<DescribeParametersRequest, DescribeParametersResponse>,
}

struct Outputs {
    fix: Publisher<PoseWithCovarianceStamped>,
    odom: Publisher<Odometry>,
    detail: Publisher<NavFix>,
    diag: Publisher<DiagnosticArray>,
}

struct State {
    name: String,
    input_topic: String,
    source_set_topic: String,
    store: ParamStore,
    setup: NavSetup,
    /// `None` until a frame is known (parameters or SourceSet).
    nav: Option<Navigator>,
    /// The sources of the first SourceSet received (empty: none yet).
    input_sources: Vec<Source>,
    /// Arrivals received before the frame was known, in order.
    held: Vec<PulseArrival>,
    /// Whether `held` is being pushed (not counted again).
    replaying: bool,
    generation: u64,
    last_change: String,
    last_rejected: String,
    clock_zero_ns: Option<i64>,
    counters: InputCounters,
    counters_at_diag: InputCounters,
    arrivals_total: u64,
    period_counts: Vec<u64>,
    last_arrival: Option<Instant>,
    last_attempt: Option<Instant>,
    last_fix: Option<Fix>,
    last_error: Option<String>,
    fixes_published: u64,
    fix_errors: u64,
    log: Log,
}

const T_SUB: Token = Token(0);
const T_GET: Token = Token(1);
const T_TYPES: Token = Token(2);
const T_SET: Token = Token(3);
const T_SET_ATOMIC: Token = Token(4);
const T_LIST: Token = Token(5);
const T_DESCRIBE: Token = Token(6);
const T_SOURCE_SET: Token = Token(7);

/// Runs the node until SIGINT or SIGTERM.
pub fn run(cfg: NodeConfig) -> Result<(), NodeError> {
    let node_name = cfg
        .ros
        .node_name
        .clone()
        .unwrap_or_else(|| DEFAULT_NODE_NAME.to_string());
    let ns = cfg.ros.namespace.clone().unwrap_or_else(|| "/".to_string());
    let fqn = fully_qualified(&ns, &node_name);
    let initial = cfg.ros.parameters_for(&fqn)?;
    let store = ParamStore::new(&initial).map_err(NodeError::Params)?;
    let (setup, frame) = build_setup(store.given(), &[]).map_err(NodeError::Params)?;
    let nav = frame
        .map(|f| Navigator::new(f, setup.cfg.clone()))
        .transpose()
        .map_err(|e| NodeError::Params(e.to_string()))?;

    let mut dds = DdsOptions::from_env()?;
    if cfg.localhost_only {
        dds.localhost_only = true;
    }
    if let Some(d) = cfg.domain_id {
        dds.domain_id = d;
    }
    let log = Log {
        node: fqn.clone(),
        last: HashMap::new(),
    };
    log.info(&format!("{}; node {fqn}", dds.describe()));
    let context: Context = create_context(dds)?;
    let use_sim_time = setup.node.use_sim_time;
    let mut node: Node = context
        .new_node(
            NodeName::new(&ns, &node_name).map_err(|_| NodeError::BadName(fqn.clone()))?,
            NodeOptions::new()
                .enable_rosout(true)
                .start_parameter_services(false)
                .declare_parameter("use_sim_time", RclValue::Boolean(use_sim_time)),
        )
        .map_err(|e| NodeError::Create {
            what: "node".into(),
            why: format!("{e:?}"),
        })?;

    let remap = |n: &str| resolve_topic(&cfg.ros.remap(n, &node_name), &ns, &node_name);
    let input_topic = remap("pulse_arrivals");
    let depth = setup.node.queue_depth.max(1);
    let in_qos = QosProfile::subscription_default()
        .reliability(Reliability::Reliable {
            when_full: WhenFull::DEFAULT,
        })
        .history(History::KeepLast { depth });
    let out_qos = QosProfile::publisher_default()
        .reliability(Reliability::Reliable {
            when_full: WhenFull::Wait(Duration::from_millis(200)),
        })
        .history(History::KeepLast { depth: 1000 })
        .durability(Durability::Volatile);
    let t_in = node
        .create_topic(
            &ros_name(&input_topic)?,
            type_name::<PulseArrival>(),
            &in_qos,
        )
        .map_err(create_err("topic pulse_arrivals"))?;
    let mut sub: Subscription<PulseArrival> = node
        .create_subscription(&t_in, Some(in_qos.clone()))
        .map_err(create_err("subscription"))?;
    let source_set_topic = remap("source_set");
    let set_qos = QosProfile::subscription_default()
        .reliability(Reliability::Reliable {
            when_full: WhenFull::DEFAULT,
        })
        .durability(Durability::TransientLocal)
        .history(History::KeepLast { depth: 1 });
    let t_set = node
        .create_topic(
            &ros_name(&source_set_topic)?,
            type_name::<SourceSet>(),
            &set_qos,
        )
        .map_err(create_err("topic source_set"))?;
    let mut set_sub: Subscription<SourceSet> = node
        .create_subscription(&t_set, Some(set_qos.clone()))
        .map_err(create_err("subscription source_set"))?;
    let publisher =
        |n: &str, t: MessageTypeName| -> Result<ros2_client::dds::rustdds::Topic, NodeError> {
            node.create_topic(&ros_name(&remap(n))?, t, &out_qos)
                .map_err(create_err(format!("topic {n}")))
        };
    let t_fix = publisher("~/fix", type_name::<PoseWithCovarianceStamped>())?;
    let t_odom = publisher("~/odom", type_name::<Odometry>())?;
    let t_detail = publisher("~/fix_detail", type_name::<NavFix>())?;
    let t_diag = publisher("/diagnostics", type_name::<DiagnosticArray>())?;
    let out = Outputs {
        fix: node
            .create_publisher(&t_fix, None)
            .map_err(create_err("publisher ~/fix"))?,
        odom: node
            .create_publisher(&t_odom, None)
            .map_err(create_err("publisher ~/odom"))?,
        detail: node
            .create_publisher(&t_detail, None)
            .map_err(create_err("publisher ~/fix_detail"))?,
        diag: node
            .create_publisher(&t_diag, None)
            .map_err(create_err("publisher /diagnostics"))?,
    };

    let svc_qos = QosProfile::publisher_default().history(History::KeepLast { depth: 10 });
    let server = |svc: &str, ty: &str| -> Result<(Name, ServiceTypeName), NodeError> {
        let n = Name::new(&fqn, svc).map_err(|_| NodeError::BadName(format!("{fqn}/{svc}")))?;
        Ok((n, ServiceTypeName::new("rcl_interfaces", ty)))
    };
    macro_rules! srv {
        ($svc:literal, $ty:literal) => {{
            let (n, t) = server($svc, $ty)?;
            node.create_server(
                ServiceMapping::Enhanced,
                &n,
                &t,
                svc_qos.clone(),
                svc_qos.clone(),
            )
            .map_err(create_err(concat!("service ", $svc)))?
        }};
    }
    let mut ps = ParamServers {
        get: srv!("get_parameters", "GetParameters"),
        types: srv!("get_parameter_types", "GetParameterTypes"),
        set: srv!("set_parameters", "SetParameters"),
        set_atomic: srv!("set_parameters_atomically", "SetParametersAtomically"),
        list: srv!("list_parameters", "ListParameters"),
        describe: srv!("describe_parameters", "DescribeParameters"),
    };

    let spinner = node.spinner().map_err(create_err("spinner"))?;
    let spin_thread = std::thread::Builder::new()
        .name("ros-spinner".into())
        .spawn(move || {
            if let Err(e) = futures::executor::block_on(spinner.spin()) {
                eprintln!("[WARN] spinner stopped: {e:?}");
            }
        })
        .map_err(|source| NodeError::Io {
            what: "spawning the spinner thread",
            source,
        })?;

    let stop = Arc::new(AtomicBool::new(false));
    for sig in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
        signal_hook::flag::register(sig, Arc::clone(&stop)).map_err(|source| NodeError::Io {
            what: "installing the SIGINT/SIGTERM handler",
            source,
        })?;
    }

    let mut poll = Poll::new().map_err(|source| NodeError::Io {
        what: "creating the poll set",
        source,
    })?;
    let io = |source| NodeError::Io {
        what: "registering with the poll set",
        source,
    };
    let r = poll.registry();
    r.register(&mut sub, T_SUB, Interest::READABLE)
        .map_err(io)?;
    r.register(&mut set_sub, T_SOURCE_SET, Interest::READABLE)
        .map_err(io)?;
    r.register(&mut ps.get, T_GET, Interest::READABLE)
        .map_err(io)?;
    r.register(&mut ps.types, T_TYPES, Interest::READABLE)
        .map_err(io)?;
    r.register(&mut ps.set, T_SET, Interest::READABLE)
        .map_err(io)?;
    r.register(&mut ps.set_atomic, T_SET_ATOMIC, Interest::READABLE)
        .map_err(io)?;
    r.register(&mut ps.list, T_LIST, Interest::READABLE)
        .map_err(io)?;
    r.register(&mut ps.describe, T_DESCRIBE, Interest::READABLE)
        .map_err(io)?;

    let n_src = nav.as_ref().map_or(0, |n| n.frame().len());
    let clock_zero = setup.node.clock_zero_ns;
    let mut st = State {
        name: node_name.clone(),
        input_topic: input_topic.clone(),
        source_set_topic: source_set_topic.clone(),
        store,
        setup,
        nav,
        input_sources: Vec::new(),
        held: Vec::new(),
        replaying: false,
        generation: 0,
        last_change: String::new(),
        last_rejected: String::new(),
        clock_zero_ns: clock_zero,
        counters: InputCounters::default(),
        counters_at_diag: InputCounters::default(),
        arrivals_total: 0,
        period_counts: vec![0; n_src],
        last_arrival: None,
        last_attempt: None,
        last_fix: None,
        last_error: None,
        fixes_published: 0,
        fix_errors: 0,
        log,
    };
    st.log.info(&format!(
        "subscribing {input_topic} (Reliable, depth {depth}) and {source_set_topic}; publishing {}, {}, {}, /diagnostics; {}",
        remap("~/fix"),
        remap("~/odom"),
        remap("~/fix_detail"),
        if n_src > 0 {
            format!("frame of {n_src} sources from the parameters")
        } else {
            format!("no sources.* parameters: the frame comes from the first SourceSet on {source_set_topic}")
        }
    ));

    let mut events = Events::with_capacity(64);
    let mut next_diag = Instant::now();
    let mut last_diag = Instant::now();
    while !stop.load(Ordering::Relaxed) {
        let timeout = next_diag
            .saturating_duration_since(Instant::now())
            .min(Duration::from_millis(100));
        if let Err(e) = poll.poll(&mut events, Some(timeout)) {
            if e.kind() != std::io::ErrorKind::Interrupted {
                st.log.warn(&format!("poll failed: {e}"));
            }
        }
        // Edge-triggered: drain everything each wake-up, whatever woke us.
        // The source set first: arrivals may wait for it.
        loop {
            match set_sub.take() {
                Ok(Some((m, _info))) => st.on_source_set(&node, &out, m),
                Ok(None) => break,
                Err(e) => {
                    st.counters.decode_errors += 1;
                    st.log.limited("decode_set", || {
                        format!("a SourceSet did not decode: {e:?}")
                    });
                    break;
                }
            }
        }
        loop {
            match sub.take() {
                Ok(Some((m, _info))) => st.on_arrival(&node, &out, m),
                Ok(None) => break,
                Err(e) => {
                    st.counters.decode_errors += 1;
                    st.log.limited("decode", || {
                        format!("a pulse arrival did not decode: {e:?}")
                    });
                    break;
                }
            }
        }
        st.serve_params(&node, &out, &ps);
        if Instant::now() >= next_diag {
            let period = st.setup.node.diagnostics_period_s.clamp(0.05, 60.0);
            let elapsed = last_diag.elapsed().as_secs_f64().max(1e-3);
            last_diag = Instant::now();
            st.publish_diagnostics(&node, &out, elapsed);
            next_diag = Instant::now() + Duration::from_secs_f64(period);
        }
    }
    st.log.info("shutting down (signal received)");
    node.stop_spinner();
    drop(out);
    drop(sub);
    drop(set_sub);
    drop(ps);
    let _ = spin_thread.join();
    drop(node);
    drop(context);
    Ok(())
}

fn time_of_ns(ns: i128) -> Time {
    Time::from_nanos(ns.clamp(i64::MIN as i128, i64::MAX as i128) as i64)
}

impl State {
    /// The header of a fix: its epoch as ROS time with the clock zero
    /// ([`ros_stamp_at`], the same mapping as `solve` with zero 0).
    fn header(&self, epoch: crate::time::ClockTime) -> Header {
        Header {
            stamp: ros_stamp_at(epoch, self.clock_zero_ns.unwrap_or(0)),
            frame_id: self.setup.frame_id.clone(),
        }
    }

    fn frame_names(&self) -> Vec<String> {
        self.nav.as_ref().map_or(Vec::new(), |n| {
            n.frame().sources().iter().map(|s| s.name.clone()).collect()
        })
    }

    /// A SourceSet: the frame when the parameters give none (the first one
    /// wins, as in `solve`; a different later one is reported and ignored).
    fn on_source_set(&mut self, node: &Node, out: &Outputs, m: SourceSet) {
        let sources = match sources_from_set(&m) {
            Ok(s) => s,
            Err(e) => {
                self.counters.bad_value += 1;
                self.log
                    .limited("set", || format!("SourceSet ignored: {e}"));
                return;
            }
        };
        if !self.setup.sources.is_empty() {
            self.log.limited("set_params", || {
                "SourceSet ignored: the sources.* parameters define the frame".to_string()
            });
            return;
        }
        if !self.input_sources.is_empty() {
            if self.input_sources != sources {
                self.log.limited("set_changed", || {
                    "a different SourceSet ignored: the first one defines the frame (restart the node, or set sources.* parameters)".to_string()
                });
            }
            return;
        }
        match build_setup(self.store.given(), &sources) {
            Ok((_, Some(frame))) => {
                let nav = match Navigator::new(frame, self.setup.cfg.clone()) {
                    Ok(n) => n,
                    Err(e) => {
                        self.log.warn(&format!("SourceSet refused: {e}"));
                        return;
                    }
                };
                self.input_sources = sources;
                self.period_counts = vec![0; nav.frame().len()];
                self.nav = Some(nav);
                self.generation += 1;
                self.last_change = format!(
                    "frame from the SourceSet on {}: [{}]",
                    self.source_set_topic,
                    self.frame_names().join(", ")
                );
                self.log.info(&self.last_change);
                self.replaying = true;
                for a in std::mem::take(&mut self.held) {
                    self.on_arrival(node, out, a);
                }
                self.replaying = false;
            }
            Ok((_, None)) => {}
            Err(e) => {
                self.log.warn(&format!("SourceSet refused: {e}"));
            }
        }
    }

    fn on_arrival(&mut self, node: &Node, out: &Outputs, m: PulseArrival) {
        let Some(nav) = self.nav.as_ref() else {
            self.arrivals_total += 1;
            self.last_arrival = Some(Instant::now());
            if self.held.len() < self.setup.node.queue_depth {
                self.held.push(m);
            } else {
                self.counters.no_frame += 1;
                let topic = self.source_set_topic.clone();
                self.log.limited("no_frame", || {
                    format!("pulse arrival dropped: no null frame yet (no sources.* parameters, no SourceSet on {topic}) and the hold-back buffer is full")
                });
            }
            return;
        };
        let id = nav.frame().id_of(&m.source_id);
        // Held-back arrivals were counted when they came.
        if !self.replaying {
            self.arrivals_total += 1;
            self.last_arrival = Some(Instant::now());
        }
        let Some(id) = id else {
            if self.setup.exclude.contains(&m.source_id) {
                return;
            }
            self.counters.unknown_source += 1;
            let names = self.frame_names();
            self.log.limited("unknown", || {
                format!(
                    "pulse arrival for unknown source {:?} ignored (the frame has {}): fix the receiver's source_id or sources.names",
                    m.source_id,
                    names.join(", ")
                )
            });
            return;
        };
        let Some(sigma) = self.setup.effective_sigma(m.sigma_s) else {
            self.counters.bad_value += 1;
            self.log.limited("sigma", || {
                format!("pulse arrival from {} with sigma_s = {} ignored: sigma must be positive and finite (0 means solver.default_sigma_s)", m.source_id, m.sigma_s)
            });
            return;
        };
        let mut a = match m.to_arrival(SourceId(id.0)) {
            Ok(a) => a,
            Err(e) => {
                self.counters.bad_value += 1;
                self.log.limited("clock", || {
                    format!("pulse arrival from {} ignored: {e}", m.source_id)
                });
                return;
            }
        };
        a.sigma_s = sigma;
        if self.clock_zero_ns.is_none() {
            // The mapping of `solve` (msg::convert::ros_time_ns): then a
            // bag stamped by pulsar-nav gives clock zero 0 exactly.
            let clock_ns = crate::msg::convert::ros_time_ns(a.clock) as i128;
            let stamp = m.header.stamp.as_nanos() as i128;
            // A stamp of 0 means "unstamped", unless the reading maps to
            // 0 too (then 0 is the stamp `solve` would give it).
            let base = if stamp != 0 || clock_ns == 0 {
                stamp
            } else {
                node.time_now().to_nanos() as i128
            };
            self.clock_zero_ns =
                Some((base - clock_ns).clamp(i64::MIN as i128, i64::MAX as i128) as i64);
        }
        let Some(nav) = self.nav.as_mut() else {
            return;
        };
        match nav.push(a) {
            Ok(TrackOutcome::Accepted { .. }) => self.period_counts[id.0] += 1,
            Ok(TrackOutcome::Slip(reason)) => {
                self.period_counts[id.0] += 1;
                if matches!(reason, SlipReason::ClockBackwards { .. }) {
                    self.counters.time_backwards += 1;
                }
                let name = m.source_id.clone();
                self.log.limited("slip", || {
                    format!("cycle slip on {name}: {reason:?}; the source rejoins once re-anchored")
                });
            }
            Ok(TrackOutcome::Rejected(r)) => {
                match r {
                    RejectReason::Duplicate(_) => self.counters.duplicates += 1,
                    RejectReason::OffGrid { .. } => self.counters.off_grid += 1,
                    RejectReason::OutOfOrder(_) => self.counters.time_backwards += 1,
                }
                let name = m.source_id.clone();
                self.log.limited("rejected", || {
                    format!("pulse arrival from {name} ignored: {r:?}")
                });
            }
            Err(ArrivalError::Late(t)) => {
                self.counters.time_backwards += 1;
                let name = m.source_id.clone();
                self.log.limited("late", || {
                    format!("pulse arrival from {name} at clock {t:.9} s is older than data already solved (time going backwards?); ignored")
                });
            }
            Err(e) => {
                self.counters.bad_value += 1;
                self.log
                    .limited("arrival", || format!("pulse arrival ignored: {e}"));
            }
        }
        let ready = self
            .nav
            .as_mut()
            .map(|n| n.drain_ready())
            .unwrap_or_default();
        for att in ready {
            self.publish_attempt(out, att);
        }
    }

    /// Publishes a fix exactly as `solve` writes it: `solver.min_sources`
    /// applied, NavFix always, pose (and odometry) unless invalid.
    fn publish_attempt(&mut self, out: &Outputs, att: FixAttempt) {
        self.last_attempt = Some(Instant::now());
        let Some(frame) = self.nav.as_ref().map(|n| n.frame().clone()) else {
            return;
        };
        match att.result {
            Ok(mut fix) => {
                self.setup.apply_min_sources(&mut fix);
                let header = self.header(fix.epoch);
                if !matches!(fix.status, FixStatus::Invalid(_)) {
                    let pose = pose_with_covariance_with_header(&fix, header.clone());
                    if let Err(e) = out.fix.publish(pose) {
                        self.log
                            .limited("pub", || format!("publishing ~/fix failed: {e:?}"));
                    }
                    let odom = odometry(&fix, header.clone(), &self.setup.child_frame_id);
                    if let Err(e) = out.odom.publish(odom) {
                        self.log
                            .limited("pub", || format!("publishing ~/odom failed: {e:?}"));
                    }
                }
                match nav_fix_with_header(&fix, &frame, header) {
                    Ok(m) => {
                        if let Err(e) = out.detail.publish(m) {
                            self.log.limited("pub", || {
                                format!("publishing ~/fix_detail failed: {e:?}")
                            });
                        }
                    }
                    Err(e) => self
                        .log
                        .limited("conv", || format!("fix not publishable: {e}")),
                }
                self.fixes_published += 1;
                self.last_error = None;
                self.last_fix = Some(fix);
            }
            Err(e) => {
                self.fix_errors += 1;
                let msg = format!("no fix at clock {:.6} s: {e}", att.epoch.seconds_f64());
                self.log.limited("nofix", || msg.clone());
                self.last_error = Some(msg);
            }
        }
    }

    fn publish_diagnostics(&mut self, node: &Node, out: &Outputs, elapsed_s: f64) {
        let rates: Vec<f64> = self
            .period_counts
            .iter()
            .map(|&n| n as f64 / elapsed_s)
            .collect();
        let recent = self.counters.since(&self.counters_at_diag);
        let stamp = Header {
            stamp: time_of_ns(node.time_now().to_nanos() as i128),
            frame_id: String::new(),
        };
        let Some(nav) = self.nav.as_ref() else {
            let msg = DiagnosticArray {
                header: stamp,
                status: diagnostics::waiting_for_frame(
                    &self.name,
                    &self.setup.node.hardware_id,
                    &self.source_set_topic,
                    self.held.len(),
                    self.arrivals_total,
                    &self.counters,
                ),
            };
            if let Err(e) = out.diag.publish(msg) {
                self.log
                    .limited("pub", || format!("publishing /diagnostics failed: {e:?}"));
            }
            self.counters_at_diag = self.counters;
            return;
        };
        let method = match nav.config().method {
            Method::Octet => "octet".to_string(),
            Method::OctetGrid => "octet-grid".to_string(),
            Method::Window {
                width_s,
                degree,
                alignment,
            } => format!("window {width_s} s, degree {degree}, {alignment:?}").to_lowercase(),
        };
        let d = DiagInput {
            node_name: &self.name,
            hardware_id: &self.setup.node.hardware_id,
            input_topic: &self.input_topic,
            frame: nav.frame(),
            stats: nav.stats(),
            rates_hz: &rates,
            excluded: &self.setup.exclude,
            stale_after_s: nav.config().stale_after_s,
            last_fix: self.last_fix.as_ref(),
            last_error: self.last_error.as_deref(),
            fixes_published: self.fixes_published,
            fix_errors: self.fix_errors,
            since_arrival_s: self.last_arrival.map(|t| t.elapsed().as_secs_f64()),
            since_attempt_s: self.last_attempt.map(|t| t.elapsed().as_secs_f64()),
            arrivals_total: self.arrivals_total,
            counters: self.counters,
            recent,
            generation: self.generation,
            method: &method,
            last_change: &self.last_change,
            last_rejected: &self.last_rejected,
        };
        let msg = DiagnosticArray {
            header: stamp,
            status: diagnostics::statuses(&d),
        };
        if let Err(e) = out.diag.publish(msg) {
            self.log
                .limited("pub", || format!("publishing /diagnostics failed: {e:?}"));
        }
        self.counters_at_diag = self.counters;
        self.period_counts.iter_mut().for_each(|c| *c = 0);
    }

    /// Validates and applies a set of changes as one transaction.
    fn apply(
        &mut self,
        node: &Node,
        out: &Outputs,
        changes: &[(String, RclValue)],
    ) -> Result<(), String> {
        let m = self.store.candidate(changes)?;
        let (setup, frame) = build_setup(&m, &self.input_sources)?;
        let old_names = self.frame_names();
        let nav = match (frame, self.nav.as_ref()) {
            (Some(f), Some(old)) => Some(
                old.reconfigured(f, setup.cfg.clone())
                    .map_err(|e| e.to_string())?,
            ),
            (Some(f), None) => {
                Some(Navigator::new(f, setup.cfg.clone()).map_err(|e| e.to_string())?)
            }
            (None, Some(_)) => {
                return Err(
                    "the change leaves no null frame (no sources.* and no SourceSet received)"
                        .into(),
                )
            }
            (None, None) => None,
        };
        let new_names: Vec<String> = nav.as_ref().map_or(Vec::new(), |n| {
            n.frame().sources().iter().map(|s| s.name.clone()).collect()
        });
        if let Some(RclValue::Boolean(b)) = changes
            .iter()
            .find(|(n, _)| n == "use_sim_time")
            .map(|(_, v)| v)
        {
            node.set_parameter("use_sim_time", RclValue::Boolean(*b))?;
        }
        if changes.iter().any(|(n, _)| n == "stamp.clock_zero_ns") {
            self.clock_zero_ns = setup.node.clock_zero_ns;
        }
        let dropped: Vec<&String> = old_names
            .iter()
            .filter(|n| !new_names.contains(n))
            .collect();
        let added: Vec<&String> = new_names
            .iter()
            .filter(|n| !old_names.contains(n))
            .collect();
        let names: Vec<&str> = changes.iter().map(|(n, _)| n.as_str()).collect();
        let epoch = self.last_fix.as_ref().map_or("start".to_string(), |f| {
            format!("{:.6} s", f.epoch.seconds_f64())
        });
        self.generation += 1;
        self.last_change = format!(
            "set [{}] after the fix at {epoch}; frame now [{}] ({} sources){}{}",
            names.join(", "),
            new_names.join(", "),
            new_names.len(),
            if dropped.is_empty() {
                String::new()
            } else {
                format!(
                    "; dropped [{}]",
                    dropped
                        .iter()
                        .map(|s| s.as_str())
                        .collect::<Vec<_>>()
                        .join(", ")
                )
            },
            if added.is_empty() {
                String::new()
            } else {
                format!(
                    "; added [{}]",
                    added
                        .iter()
                        .map(|s| s.as_str())
                        .collect::<Vec<_>>()
                        .join(", ")
                )
            },
        );
        self.period_counts = vec![0; new_names.len()];
        let first_frame = self.nav.is_none() && nav.is_some();
        self.nav = nav;
        self.setup = setup;
        self.store.commit(m);
        self.log
            .info(&format!("parameters changed: {}", self.last_change));
        if first_frame {
            self.replaying = true;
            for a in std::mem::take(&mut self.held) {
                self.on_arrival(node, out, a);
            }
            self.replaying = false;
        }
        Ok(())
    }

    fn apply_logged(
        &mut self,
        node: &Node,
        out: &Outputs,
        changes: &[(String, RclValue)],
    ) -> raw::SetParametersResult {
        match self.apply(node, out, changes) {
            Ok(()) => raw::SetParametersResult {
                successful: true,
                reason: String::new(),
            },
            Err(reason) => {
                let names: Vec<&str> = changes.iter().map(|(n, _)| n.as_str()).collect();
                self.last_rejected = format!("[{}]: {reason}", names.join(", "));
                self.log.warn(&format!(
                    "parameter change rejected, nothing changed: {}",
                    self.last_rejected
                ));
                raw::SetParametersResult {
                    successful: false,
                    reason,
                }
            }
        }
    }

    fn serve_params(&mut self, node: &Node, out: &Outputs, ps: &ParamServers) {
        while let Ok(Some((id, req))) = ps.list.receive_request() {
            let result = self.store.list(&req.prefixes, req.depth);
            let _ = ps.list.send_response(id, ListParametersResponse { result });
        }
        while let Ok(Some((id, req))) = ps.get.receive_request() {
            let values = self.store.get_many(&req.names);
            let _ = ps.get.send_response(id, GetParametersResponse { values });
        }
        while let Ok(Some((id, req))) = ps.types.receive_request() {
            let values = self.store.get_types(&req.names);
            let _ = ps
                .types
                .send_response(id, GetParameterTypesResponse { values });
        }
        while let Ok(Some((id, req))) = ps.describe.receive_request() {
            let values = self.store.describe(&req.names);
            let _ = ps
                .describe
                .send_response(id, DescribeParametersResponse { values });
        }
        while let Ok(Some((id, req))) = ps.set.receive_request() {
            let results = req
                .parameter
                .into_iter()
                .map(|p| {
                    let p = ros2_client::Parameter::from(p);
                    self.apply_logged(node, out, &[(p.name, p.value)])
                })
                .collect();
            let _ = ps.set.send_response(id, SetParametersResponse { results });
        }
        while let Ok(Some((id, req))) = ps.set_atomic.receive_request() {
            let changes: Vec<(String, RclValue)> = req
                .parameter
                .into_iter()
                .map(|p| {
                    let p = ros2_client::Parameter::from(p);
                    (p.name, p.value)
                })
                .collect();
            let result = self.apply_logged(node, out, &changes);
            let _ = ps
                .set_atomic
                .send_response(id, SetParametersAtomicallyResponse { result });
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn topic_resolution() {
        assert_eq!(resolve_topic("~/fix", "/", "pulsar_nav"), "/pulsar_nav/fix");
        assert_eq!(resolve_topic("~/fix", "/robot1", "nav"), "/robot1/nav/fix");
        assert_eq!(
            resolve_topic("pulse_arrivals", "/robot1", "nav"),
            "/robot1/pulse_arrivals"
        );
        assert_eq!(
            resolve_topic("pulse_arrivals", "/", "nav"),
            "/pulse_arrivals"
        );
        assert_eq!(
            resolve_topic("/diagnostics", "/robot1", "nav"),
            "/diagnostics"
        );
    }
}
