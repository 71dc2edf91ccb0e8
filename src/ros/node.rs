//! The navigator node: `pulse_arrivals` in; `~/fix`, `~/odom`,
//! `~/fix_detail` and `/diagnostics` out; parameters served with
//! descriptors and applied atomically. The same [`Navigator`] as the offline
//! `solve` does the work.
//!
//! One thread runs the ros2-client Spinner (discovery, `/clock`); the main
//! thread polls the subscription and the six parameter services with mio
//! and publishes diagnostics every `diagnostics.period_s`. SIGINT and
//! SIGTERM end the loop; the node is dropped cleanly.

use std::collections::HashMap;
use std::path::PathBuf;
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
use crate::msg::{
    DiagnosticArray, Header, NavFix, Odometry, PoseWithCovarianceStamped, PulseArrival, RosMessage,
    Time,
};
use crate::solver::{Fix, FixStatus};
use crate::source::SourceId;
use crate::tracker::{RejectReason, SlipReason, TrackOutcome};

use super::args::{fully_qualified, ArgsError, RosArgs};
use super::context::{create_context, ContextError, DdsOptions};
use super::convert;
use super::diagnostics::{self, DiagInput, InputCounters};
use super::params::ParamStore;
use super::setup::{nav_setup, NavSetup};
use super::value::ParamMap;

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
    /// Directory that relative `.par` paths are resolved against.
    pub base_dir: PathBuf,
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

/// The setup a parameter map gives: the shared mapping plus the node's
/// `sources.exclude`.
pub fn build_setup(
    m: &ParamMap,
    base: &std::path::Path,
) -> Result<(NavSetup, NullFrame, Vec<String>), String> {
    let mut setup = nav_setup(m, base)?;
    let excluded = match m.get("sources.exclude") {
        Some(super::value::ParamValue::StrArray(v)) => v.clone(),
        _ => Vec::new(),
    };
    for x in &excluded {
        if !setup.sources.iter().any(|s| &s.name == x) {
            return Err(format!(
                "sources.exclude names {x:?}, which is not in sources.names"
            ));
        }
    }
    setup.sources.retain(|s| !excluded.contains(&s.name));
    let min = match m.get("solver.min_sources") {
        Some(super::value::ParamValue::Int(i)) => (*i).max(4) as usize,
        _ => 4,
    };
    if setup.sources.len() < min {
        return Err(format!(
            "excluding [{}] leaves {} sources; the frame needs at least {min} (solver.min_sources)",
            excluded.join(", "),
            setup.sources.len()
        ));
    }
    let frame = setup.frame()?;
    Ok((setup, frame, excluded))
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
    base_dir: PathBuf,
    store: ParamStore,
    setup: NavSetup,
    excluded: Vec<String>,
    nav: Navigator,
    generation: u64,
    last_change: String,
    last_rejected: String,
    clock_zero_ns: Option<i128>,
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
    let (setup, frame, excluded) =
        build_setup(store.values(), &cfg.base_dir).map_err(NodeError::Params)?;
    let nav =
        Navigator::new(frame, setup.cfg.clone()).map_err(|e| NodeError::Params(e.to_string()))?;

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
    let use_sim_time = store.boolean("use_sim_time");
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
    let depth = store.int("input.queue_depth").max(1) as usize;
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

    let n_src = nav.frame().len();
    let clock_zero = store.int("stamp.clock_zero_ns");
    let mut st = State {
        name: node_name.clone(),
        input_topic: input_topic.clone(),
        base_dir: cfg.base_dir.clone(),
        store,
        setup,
        excluded,
        nav,
        generation: 0,
        last_change: String::new(),
        last_rejected: String::new(),
        clock_zero_ns: (clock_zero >= 0).then_some(clock_zero as i128),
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
        "subscribing {input_topic} (Reliable, depth {depth}); publishing {}, {}, {}, /diagnostics; frame of {} sources",
        remap("~/fix"),
        remap("~/odom"),
        remap("~/fix_detail"),
        n_src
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
        st.serve_params(&node, &ps);
        if Instant::now() >= next_diag {
            let period = st.store.double("diagnostics.period_s").clamp(0.05, 60.0);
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
    fn header(&self, epoch: crate::time::ClockTime) -> Header {
        let ns = self.clock_zero_ns.unwrap_or(0) + epoch.attos().div_euclid(1_000_000_000);
        Header {
            stamp: time_of_ns(ns),
            frame_id: self.setup.frame_id.clone(),
        }
    }

    fn on_arrival(&mut self, node: &Node, out: &Outputs, m: PulseArrival) {
        self.arrivals_total += 1;
        self.last_arrival = Some(Instant::now());
        let Some(id) = self.nav.frame().id_of(&m.source_id) else {
            if self.excluded.contains(&m.source_id) {
                return;
            }
            self.counters.unknown_source += 1;
            let names: Vec<String> = self
                .nav
                .frame()
                .sources()
                .iter()
                .map(|s| s.name.clone())
                .collect();
            self.log.limited("unknown", || {
                format!(
                    "pulse arrival for unknown source {:?} ignored (the frame has {}): fix the receiver's source_id or sources.names",
                    m.source_id,
                    names.join(", ")
                )
            });
            return;
        };
        let mut sigma = m.sigma_s;
        if sigma == 0.0 {
            sigma = self.setup.default_sigma_s;
        }
        if !(sigma.is_finite() && sigma > 0.0) {
            self.counters.bad_value += 1;
            self.log.limited("sigma", || {
                format!("pulse arrival from {} with sigma_s = {} ignored: sigma must be positive and finite (0 means solver.default_sigma_s)", m.source_id, m.sigma_s)
            });
            return;
        }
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
            let clock_ns = a.clock.attos().div_euclid(1_000_000_000);
            let stamp = m.header.stamp.as_nanos() as i128;
            let base = if stamp != 0 {
                stamp
            } else {
                node.time_now().to_nanos() as i128
            };
            self.clock_zero_ns = Some(base - clock_ns);
        }
        match self.nav.push(a) {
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
        for att in self.nav.drain_ready() {
            self.publish_attempt(out, att);
        }
    }

    fn publish_attempt(&mut self, out: &Outputs, att: FixAttempt) {
        self.last_attempt = Some(Instant::now());
        match att.result {
            Ok(fix) => {
                let header = self.header(fix.epoch);
                if !matches!(fix.status, FixStatus::Invalid(_)) {
                    if let Err(e) = out.fix.publish(convert::to_pose(&fix, header.clone())) {
                        self.log
                            .limited("pub", || format!("publishing ~/fix failed: {e:?}"));
                    }
                    let odom =
                        convert::to_odometry(&fix, header.clone(), &self.setup.child_frame_id);
                    if let Err(e) = out.odom.publish(odom) {
                        self.log
                            .limited("pub", || format!("publishing ~/odom failed: {e:?}"));
                    }
                }
                match convert::to_navfix(&fix, self.nav.frame(), header) {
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
        let method = match self.nav.config().method {
            Method::Octet => "octet".to_string(),
            Method::Window {
                width_s,
                degree,
                alignment,
            } => format!("window {width_s} s, degree {degree}, {alignment:?}").to_lowercase(),
        };
        let hw = self.store.string("diagnostics.hardware_id");
        let d = DiagInput {
            node_name: &self.name,
            hardware_id: &hw,
            input_topic: &self.input_topic,
            frame: self.nav.frame(),
            stats: self.nav.stats(),
            rates_hz: &rates,
            excluded: &self.excluded,
            stale_after_s: self.nav.config().stale_after_s,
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
            header: Header {
                stamp: time_of_ns(node.time_now().to_nanos() as i128),
                frame_id: String::new(),
            },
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
    fn apply(&mut self, node: &Node, changes: &[(String, RclValue)]) -> Result<(), String> {
        let m = self.store.candidate(changes)?;
        let (setup, frame, excluded) = build_setup(&m, &self.base_dir)?;
        let old_names: Vec<String> = self
            .nav
            .frame()
            .sources()
            .iter()
            .map(|s| s.name.clone())
            .collect();
        let new_names: Vec<String> = frame.sources().iter().map(|s| s.name.clone()).collect();
        let nav = self
            .nav
            .reconfigured(frame, setup.cfg.clone())
            .map_err(|e| e.to_string())?;
        if let Some(RclValue::Boolean(b)) = changes
            .iter()
            .find(|(n, _)| n == "use_sim_time")
            .map(|(_, v)| v)
        {
            node.set_parameter("use_sim_time", RclValue::Boolean(*b))?;
        }
        if let Some(RclValue::Integer(z)) = changes
            .iter()
            .find(|(n, _)| n == "stamp.clock_zero_ns")
            .map(|(_, v)| v)
        {
            self.clock_zero_ns = (*z >= 0).then_some(*z as i128);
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
        self.period_counts = vec![0; nav.frame().len()];
        self.nav = nav;
        self.setup = setup;
        self.excluded = excluded;
        self.store.commit(m);
        self.log
            .info(&format!("parameters changed: {}", self.last_change));
        Ok(())
    }

    fn apply_logged(
        &mut self,
        node: &Node,
        changes: &[(String, RclValue)],
    ) -> raw::SetParametersResult {
        match self.apply(node, changes) {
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

    fn serve_params(&mut self, node: &Node, ps: &ParamServers) {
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
                    self.apply_logged(node, &[(p.name, p.value)])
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
            let result = self.apply_logged(node, &changes);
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
