//! The navigator node: `pulse_arrivals` (and `source_set`) in; `~/fix`,
//! `~/odom`, `~/fix_detail` and `/diagnostics` out; parameters served with
//! descriptors and applied atomically; a managed (lifecycle) node. The same
//! parameters ([`crate::params`]), the same [`crate::pipeline::Pipeline`]
//! and the same message conversions ([`crate::msg::convert`]) as the
//! offline `solve`.
//!
//! The parts: [`endpoints`] (the DDS entities, in the lifetimes of a
//! managed node), [`lifecycle`] (the ROS 2 managed-node state machine),
//! [`managed`] (what each transition does to the navigator), [`state`] (the
//! navigator's state machine without DDS that tests can drive),
//! [`services`] and [`lifecycle_services`] (the `rcl_interfaces` and
//! `lifecycle_msgs` services), [`time_jump`] (ROS time going back), and
//! the poll loop here ([`run`]).
//!
//! The null frame is the `sources.*` parameters' or, when they give none,
//! the first `SourceSet` received on `source_set` (latched), exactly as
//! `solve` takes a bag's; arrivals that come before it are held back (up to
//! `input.queue_depth`) and pushed in order once it is known.
//!
//! One thread runs the ros2-client Spinner (discovery, `/clock`); the main
//! thread polls the subscriptions and the eleven services with mio and
//! publishes diagnostics every `diagnostics.period_s`. With `autostart`
//! (the default) the node configures and activates itself at start-up.
//! SIGINT and SIGTERM end the loop; the node is dropped cleanly.

pub mod endpoints;
pub mod lifecycle;
pub mod lifecycle_services;
#[cfg(test)]
mod lifecycle_tests;
pub mod managed;
pub mod param_events;
pub mod services;
pub mod state;
#[cfg(test)]
mod state_tests;
pub mod tf;
pub mod time_jump;

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::task::Poll as TaskPoll;
use std::time::{Duration, Instant};

use futures::Stream;

use ros2_client::dds::rustdds::mio1::{Events, Interest, Poll, Token};

use ros2_client::{
    Context, MessageTypeName, Name, Node, NodeName, NodeOptions, ParameterValue as RclValue,
    ReadError,
};
use thiserror::Error;

use crate::msg::{RosMessage, Time};

use super::args::{fully_qualified, ArgsError, RosArgs};
use super::context::{create_context, ContextError, DdsOptions};
use super::params::ParamStore;
use super::qos_overrides;
use endpoints::{Base, Configured, TopicSet, Topics};
use lifecycle::{State, Step};
use managed::{EndpointHooks, ManagedNode};
use state::{Effect, Names, NodeState};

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

pub(crate) fn create_err(
    what: impl Into<String>,
) -> impl FnOnce(ros2_client::CreateError) -> NodeError {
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

pub(crate) fn ros_name(full: &str) -> Result<Name, NodeError> {
    Name::parse(full).map_err(|_| NodeError::BadName(full.into()))
}

pub(crate) fn type_name<T: RosMessage>() -> MessageTypeName {
    let mut it = T::TYPE_NAME.split('/');
    let pkg = it.next().unwrap_or("");
    let ty = it.next_back().unwrap_or("");
    MessageTypeName::new(pkg, ty)
}

const T_SUB: Token = Token(0);
const T_SOURCE_SET: Token = Token(1);
const T_PARAMS: [Token; 6] = [Token(2), Token(3), Token(4), Token(5), Token(6), Token(7)];
const T_LIFECYCLE: [Token; 5] = [Token(8), Token(9), Token(10), Token(11), Token(12)];

/// Arrivals taken per wake-up before the services and diagnostics get a
/// turn: at 300 k arrivals/s about 14 ms of input, so a flood cannot hold
/// a service request or `/diagnostics` back by more than that.
const BATCH: usize = 4096;

/// The longest the source set and the services go unlooked-at while
/// arrivals keep the loop busy (their edges are the fast path).
const SWEEP: Duration = Duration::from_millis(100);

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
    let remap = |n: &str| resolve_topic(&cfg.ros.remap(n, &node_name), &ns, &node_name);
    let topics = Topics {
        input: remap("pulse_arrivals"),
        source_set: remap("source_set"),
        fix: remap("~/fix"),
        odom: remap("~/odom"),
        detail: remap("~/fix_detail"),
    };
    let overrides = topics
        .outputs()
        .iter()
        .flat_map(|(t, depth)| qos_overrides::descriptors(t, *depth))
        .collect();
    let store = ParamStore::with_overrides(&initial, overrides).map_err(NodeError::Params)?;
    let autostart = !matches!(
        store.value("autostart"),
        Some(crate::params::ParamValue::Bool(false))
    );
    // Without a lifecycle manager, parameters that make no navigator are a
    // start-up error, before any DDS.
    let use_sim_time = if autostart {
        state::build(store.given())
            .map_err(NodeError::Params)?
            .0
            .node
            .use_sim_time
    } else {
        matches!(
            store.value("use_sim_time"),
            Some(crate::params::ParamValue::Bool(true))
        )
    };
    let names = Names {
        node: node_name.clone(),
        input_topic: topics.input.clone(),
        source_set_topic: topics.source_set.clone(),
    };
    let mut st = ManagedNode::new(names, store);

    let mut dds = DdsOptions::from_env()?;
    if cfg.localhost_only {
        dds.localhost_only = true;
    }
    if let Some(d) = cfg.domain_id {
        dds.domain_id = d;
    }
    st.log().info(&format!("{}; node {fqn}", dds.describe()));
    let context: Context = create_context(dds)?;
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
    let (mut base, topic_set) = endpoints::create_base(&mut node, &fqn, &topics, st.store())?;

    let stop = Arc::new(AtomicBool::new(false));
    for sig in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
        signal_hook::flag::register(sig, Arc::clone(&stop)).map_err(|source| NodeError::Io {
            what: "installing the SIGINT/SIGTERM handler",
            source,
        })?;
    }
    let poll = register(&mut base)?;
    let arrival_waker = ros2_client::dds::rustdds::mio1::Waker::new(poll.registry(), T_SUB)
        .map(|w| std::task::Waker::from(Arc::new(PollWake(w))))
        .map_err(|source| NodeError::Io {
            what: "creating the poll set's waker",
            source,
        })?;
    let mut configured: Option<Configured> = None;
    st.log().info(&format!(
        "lifecycle services ~/change_state, ~/get_state, ~/get_available_states, ~/get_available_transitions, ~/get_transition_graph; ~/transition_event; once configured: subscribing {} and {} (active only); publishing {}, {}, {} (fixes while active), /diagnostics",
        topics.source_set, topics.input, topics.fix, topics.odom, topics.detail,
    ));
    let mut lp = Loop {
        st,
        node,
        base,
        configured: &mut configured,
        topic_set: &topic_set,
        poll,
        arrival_waker,
        fqn: &fqn,
    };
    if autostart {
        let outcomes = {
            let (st, _, mut hooks) = lp.split();
            st.autostart(&mut hooks)
        };
        let steps: Vec<Step> = outcomes.into_iter().flat_map(|o| o.steps).collect();
        lp.publish_steps(&steps);
        if lp.st.state() != State::Active {
            let why = lp
                .st
                .configure_error()
                .unwrap_or("autostart did not reach active")
                .to_string();
            let at = lp.st.state().label();
            lp.st
                .log()
                .warn(&format!("autostart stopped at {at}: {why}"));
        }
    } else {
        lp.st.log().info(
            "autostart:=false: unconfigured, waiting for a lifecycle manager (~/change_state)",
        );
    }
    // Spun only now: with autostart, every endpoint exists before discovery
    // runs (as before the node was managed).
    let spinner = lp.node.spinner().map_err(create_err("spinner"))?;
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
    lp.perform();
    lp.run(&stop);
    lp.st.log().info("shutting down (signal received)");
    let Loop { node, base, .. } = lp;
    node.stop_spinner();
    drop(configured);
    drop(base);
    let _ = spin_thread.join();
    drop(node);
    drop(context);
    Ok(())
}

fn register(base: &mut Base) -> Result<Poll, NodeError> {
    let poll = Poll::new().map_err(|source| NodeError::Io {
        what: "creating the poll set",
        source,
    })?;
    let io = |source| NodeError::Io {
        what: "registering with the poll set",
        source,
    };
    let r = poll.registry();
    let ps = &mut base.params;
    r.register(&mut ps.get, T_PARAMS[0], Interest::READABLE)
        .map_err(io)?;
    r.register(&mut ps.types, T_PARAMS[1], Interest::READABLE)
        .map_err(io)?;
    r.register(&mut ps.set, T_PARAMS[2], Interest::READABLE)
        .map_err(io)?;
    r.register(&mut ps.set_atomic, T_PARAMS[3], Interest::READABLE)
        .map_err(io)?;
    r.register(&mut ps.list, T_PARAMS[4], Interest::READABLE)
        .map_err(io)?;
    r.register(&mut ps.describe, T_PARAMS[5], Interest::READABLE)
        .map_err(io)?;
    let ls = &mut base.lifecycle;
    r.register(&mut ls.change_state, T_LIFECYCLE[0], Interest::READABLE)
        .map_err(io)?;
    r.register(&mut ls.get_state, T_LIFECYCLE[1], Interest::READABLE)
        .map_err(io)?;
    r.register(
        &mut ls.get_available_states,
        T_LIFECYCLE[2],
        Interest::READABLE,
    )
    .map_err(io)?;
    r.register(
        &mut ls.get_available_transitions,
        T_LIFECYCLE[3],
        Interest::READABLE,
    )
    .map_err(io)?;
    r.register(
        &mut ls.get_transition_graph,
        T_LIFECYCLE[4],
        Interest::READABLE,
    )
    .map_err(io)?;
    Ok(poll)
}

/// The DDS side of the transitions ([`managed::EndpointHooks`]).
struct DdsHooks<'a> {
    node: &'a mut Node,
    configured: &'a mut Option<Configured>,
    topic_set: &'a TopicSet,
    poll: &'a Poll,
}

impl EndpointHooks for DdsHooks<'_> {
    fn configured(&mut self, _nav: &NodeState) -> Result<(), String> {
        let mut c = endpoints::create_configured(self.node, self.topic_set)?;
        self.poll
            .registry()
            .register(&mut c.source_set, T_SOURCE_SET, Interest::READABLE)
            .map_err(|e| format!("registering source_set with the poll set: {e}"))?;
        *self.configured = Some(c);
        Ok(())
    }

    fn activated(&mut self, nav: &NodeState) -> Result<(), String> {
        let Some(c) = self.configured.as_mut() else {
            return Err("activate without the configured endpoints".into());
        };
        let depth = nav.setup().node.queue_depth.max(1);
        // Not registered with the poll set: RustDDS wakes the loop through
        // the waker of `Loop::take_arrivals`.
        c.arrivals = Some(endpoints::create_arrivals(
            self.node,
            self.topic_set,
            depth,
        )?);
        Ok(())
    }

    fn deactivated(&mut self) {
        if let Some(c) = self.configured.as_mut() {
            c.arrivals = None;
        }
    }

    fn cleaned_up(&mut self) {
        self.deactivated();
        if let Some(mut c) = self.configured.take() {
            let _ = self.poll.registry().deregister(&mut c.source_set);
        }
    }
}

/// The poll loop's state.
struct Loop<'a> {
    st: ManagedNode,
    node: Node,
    base: Base,
    configured: &'a mut Option<Configured>,
    topic_set: &'a TopicSet,
    poll: Poll,
    /// Wakes the poll (token [`T_SUB`]) from RustDDS' thread when an
    /// arrival comes ([`Loop::take_arrivals`]).
    arrival_waker: std::task::Waker,
    fqn: &'a str,
}

/// A [`std::task::Waker`] that wakes a mio poll.
struct PollWake(ros2_client::dds::rustdds::mio1::Waker);

impl std::task::Wake for PollWake {
    fn wake(self: Arc<Self>) {
        self.wake_by_ref();
    }
    fn wake_by_ref(self: &Arc<Self>) {
        // Fails only if the eventfd cannot be written: the loop's timeout
        // (at most 100 ms) takes the arrivals then.
        let _ = self.0.wake();
    }
}

impl Loop<'_> {
    /// The node, the base endpoints and the hooks, borrowed apart.
    fn split(&mut self) -> (&mut ManagedNode, &Base, DdsHooks<'_>) {
        (
            &mut self.st,
            &self.base,
            DdsHooks {
                node: &mut self.node,
                configured: self.configured,
                topic_set: self.topic_set,
                poll: &self.poll,
            },
        )
    }

    /// Publishes the steps of the machine on `~/transition_event`.
    fn publish_steps(&mut self, steps: &[Step]) {
        let now = self.node.time_now().to_nanos().max(0) as u64;
        for s in steps {
            let m = lifecycle_services::event(s, now);
            if let Err(e) = self.base.transition_event.publish(m) {
                self.st
                    .log()
                    .warn(&format!("publishing ~/transition_event failed: {e:?}"));
            }
        }
    }

    /// Edge-triggered: a wake-up drains what woke it. The arrivals are
    /// taken at every wake-up, in batches of at most [`BATCH`] (with the
    /// rest taken right after the services had their turn); the source set
    /// (first, since arrivals may wait for it) and the eleven services only
    /// when their own token fired, when the poll timed out, or when
    /// [`SWEEP`] has passed (which catch anything an edge missed, also under
    /// a continuous stream of arrivals). Polling the services
    /// costs a `recv` system call each (RustDDS' notification socket), so
    /// doing it at every arrival's wake-up cost more than the arrival.
    fn run(&mut self, stop: &AtomicBool) {
        let mut events = Events::with_capacity(64);
        let mut clock = time_jump::ClockWatch::default();
        let mut next_diag = Instant::now();
        let mut last_diag = Instant::now();
        let mut more = false;
        let mut last_sweep = Instant::now();
        while !stop.load(Ordering::Relaxed) {
            let timeout = if more {
                Duration::ZERO
            } else {
                next_diag
                    .saturating_duration_since(Instant::now())
                    .min(Duration::from_millis(100))
            };
            if let Err(e) = self.poll.poll(&mut events, Some(timeout)) {
                if e.kind() != std::io::ErrorKind::Interrupted {
                    self.st.log().warn(&format!("poll failed: {e}"));
                }
            }
            // Everything is looked at when the poll timed out, and at least
            // every SWEEP however busy the arrivals keep it: a drain that
            // stopped at an unreadable sample leaves the next one waiting
            // with no new edge to announce it.
            let sweep = events.is_empty() || last_sweep.elapsed() >= SWEEP;
            if sweep {
                last_sweep = Instant::now();
            }
            let fired = |t: &[Token]| events.iter().any(|e| t.contains(&e.token()));
            let set_due = sweep || fired(&[T_SOURCE_SET]);
            let params_due = sweep || fired(&T_PARAMS);
            let lifecycle_due = sweep || fired(&T_LIFECYCLE);
            self.watch_clock(&mut clock);
            if set_due {
                self.take_source_sets();
            }
            more = self.take_arrivals();
            if params_due {
                services::serve(&mut self.st, &self.base.params);
            }
            if lifecycle_due {
                let steps = {
                    let (st, base, mut hooks) = self.split();
                    lifecycle_services::serve(st, &base.lifecycle, &mut hooks)
                };
                self.publish_steps(&steps);
                // An activation made a subscription whose stream has not
                // left its waker yet: look at it without waiting.
                more |= !steps.is_empty();
            }
            self.perform();
            if Instant::now() >= next_diag {
                let period = self.st.store().value("diagnostics.period_s");
                let period = match period {
                    Some(crate::params::ParamValue::Double(p)) => p,
                    _ => 1.0,
                }
                .clamp(0.05, 60.0);
                let elapsed = last_diag.elapsed().as_secs_f64().max(1e-3);
                last_diag = Instant::now();
                let stamp = time_of_ns(self.node.time_now().to_nanos() as i128);
                if let Some(msg) = self.st.diagnostics(stamp, elapsed) {
                    if let Err(e) = self.base.diag.publish(msg) {
                        self.st
                            .log()
                            .limited("pub", || format!("publishing /diagnostics failed: {e:?}"));
                    }
                }
                next_diag = Instant::now() + Duration::from_secs_f64(period);
            }
        }
    }

    /// Under `use_sim_time`, a backward step of ROS time resets the
    /// navigator (before the inputs that follow the jump are taken).
    fn watch_clock(&mut self, clock: &mut time_jump::ClockWatch) {
        let sim = matches!(
            self.st.store().value("use_sim_time"),
            Some(crate::params::ParamValue::Bool(true))
        );
        if !sim {
            clock.forget();
            return;
        }
        if let Some(back) = clock.observe(self.node.time_now().to_nanos()) {
            if !self.st.reset_on_time_jump(back) {
                let at = self.st.state().label();
                self.st.log().info(&format!(
                    "ROS time jumped back by {:.3} s (use_sim_time); nothing to reset while {at}",
                    back as f64 * 1e-9
                ));
            }
        }
    }

    fn take_source_sets(&mut self) {
        let Some(c) = self.configured.as_mut() else {
            return;
        };
        loop {
            match c.source_set.take() {
                Ok(Some((m, _info))) => self.st.on_source_set(m),
                Ok(None) => break,
                Err(e) => {
                    self.st.on_undecodable("SourceSet", format!("{e:?}"));
                    break;
                }
            }
        }
    }

    /// Takes the arrivals waiting, at most [`BATCH`]; true when it stopped
    /// at the limit (more may be waiting, and nothing will wake the poll
    /// for them).
    ///
    /// They come from the subscription's stream, polled with a waker that
    /// wakes the poll set (an eventfd): when the stream has nothing, it
    /// leaves that waker with the reader and looks once more, and RustDDS'
    /// thread calls it on the next sample (after adding the sample to the
    /// reader's cache), so no arrival waits for the poll's timeout. The
    /// waker is one-shot: left once per empty stream, i.e. one wake-up per
    /// batch. `Subscription::take` would instead read RustDDS' per-sample
    /// notification socket (one or two `recv` system calls per take); that
    /// socket is not registered and not read (once its buffer is full,
    /// RustDDS' write to it fails, which it ignores). The samples, their
    /// order and their decoding are `take`'s. Each arrival's fix (if it
    /// completes one) is published before the next arrival is taken.
    fn take_arrivals(&mut self) -> bool {
        let waker = self.arrival_waker.clone();
        let mut cx = std::task::Context::from_waker(&waker);
        // The node's clock, read once per batch: it only matters for the
        // first arrival of an unstamped stream (the clock zero).
        let mut now_ns: Option<i64> = None;
        for _ in 0..BATCH {
            let Some(sub) = self.configured.as_ref().and_then(|c| c.arrivals.as_ref()) else {
                return false;
            };
            let next = {
                let mut stream = std::pin::pin!(sub.async_stream());
                match stream.as_mut().poll_next(&mut cx) {
                    TaskPoll::Ready(r) => r,
                    TaskPoll::Pending => None,
                }
            };
            match next {
                Some(Ok((m, _info))) => {
                    let now = *now_ns.get_or_insert_with(|| self.node.time_now().to_nanos());
                    self.st.on_arrival(m, now);
                }
                // RustDDS advances its read pointer past a sample that did
                // not decode, so the next one can be taken.
                Some(Err(e @ ReadError::Deserialization { .. })) => {
                    self.st.on_undecodable("PulseArrival", format!("{e:?}"))
                }
                // Anything else is RustDDS failing (as before: reported,
                // and the loop's timeout tries again).
                Some(Err(e)) => {
                    self.st.on_undecodable("PulseArrival", format!("{e:?}"));
                    return false;
                }
                None => return false,
            }
            self.perform();
        }
        true
    }

    /// Carries out what the state asked for.
    fn perform(&mut self) {
        for e in self.st.take_effects() {
            match e {
                Effect::Fix(m) => {
                    // (The managed node passes fixes only while active.)
                    let out = &self.base.out;
                    let m = *m;
                    let mut failed = Vec::new();
                    let child = self
                        .st
                        .nav()
                        .map(|n| n.setup().child_frame_id.clone())
                        .unwrap_or_default();
                    let tf_msg = out
                        .tf
                        .as_ref()
                        .and_then(|p| Some((p, tf::transform_of(&m, &child)?)));
                    if let Some((pub_tf, t)) = tf_msg {
                        if let Err(e) = pub_tf.publish(t) {
                            failed.push(format!("/tf: {e:?}"));
                        }
                    }
                    if let Some(p) = m.pose {
                        if let Err(e) = out.fix.publish(p) {
                            failed.push(format!("~/fix: {e:?}"));
                        }
                    }
                    if let Some(o) = m.odom {
                        if let Err(e) = out.odom.publish(o) {
                            failed.push(format!("~/odom: {e:?}"));
                        }
                    }
                    if let Err(e) = out.detail.publish(m.detail) {
                        failed.push(format!("~/fix_detail: {e:?}"));
                    }
                    if !failed.is_empty() {
                        self.st.log().limited("pub", || {
                            format!("publishing failed: {}", failed.join("; "))
                        });
                    }
                }
                Effect::ParameterEvent(ev) => {
                    let msg = param_events::to_message(&ev, self.node.time_now().into(), self.fqn);
                    if let Err(e) = self.base.param_events.publish(msg) {
                        self.st
                            .log()
                            .warn(&format!("publishing /parameter_events failed: {e:?}"));
                    }
                }
                Effect::SetUseSimTime(b) => {
                    if let Err(e) = self
                        .node
                        .set_parameter("use_sim_time", RclValue::Boolean(b))
                    {
                        self.st
                            .log()
                            .warn(&format!("use_sim_time not changed: {e}"));
                    }
                }
            }
        }
    }
}

fn time_of_ns(ns: i128) -> Time {
    Time::from_nanos(ns.clamp(i64::MIN as i128, i64::MAX as i128) as i64)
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
