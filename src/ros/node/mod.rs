//! The navigator node: `pulse_arrivals` (and `source_set`) in; `~/fix`,
//! `~/odom`, `~/fix_detail` and `/diagnostics` out; parameters served with
//! descriptors and applied atomically. The same parameters
//! ([`crate::params`]), the same [`crate::pipeline::Pipeline`] and the same
//! message conversions ([`crate::msg::convert`]) as the offline `solve`.
//!
//! Three parts: [`endpoints`] (the DDS entities, made once), [`state`] (a
//! state machine without DDS that tests can drive) and the poll loop here
//! ([`run`]); [`services`] answers the parameter services from the state.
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

pub mod endpoints;
pub mod param_events;
pub mod services;
pub mod state;
#[cfg(test)]
mod state_tests;
pub mod tf;

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use ros2_client::dds::rustdds::mio1::{Events, Interest, Poll, Token};
use ros2_client::{
    Context, MessageTypeName, Name, Node, NodeName, NodeOptions, ParameterValue as RclValue,
};
use thiserror::Error;

use crate::msg::{RosMessage, Time};

use super::args::{fully_qualified, ArgsError, RosArgs};
use super::context::{create_context, ContextError, DdsOptions};
use super::params::ParamStore;
use super::qos_overrides;
use endpoints::{Endpoints, Topics};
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
    let names = Names {
        node: node_name.clone(),
        input_topic: topics.input.clone(),
        source_set_topic: topics.source_set.clone(),
    };
    let mut st = NodeState::new(names, store).map_err(NodeError::Params)?;

    let mut dds = DdsOptions::from_env()?;
    if cfg.localhost_only {
        dds.localhost_only = true;
    }
    if let Some(d) = cfg.domain_id {
        dds.domain_id = d;
    }
    st.log.info(&format!("{}; node {fqn}", dds.describe()));
    let context: Context = create_context(dds)?;
    let use_sim_time = st.setup().node.use_sim_time;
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
    let depth = st.setup().node.queue_depth.max(1);
    let publish_tf = matches!(
        st.store().value("publish_tf"),
        Some(crate::params::ParamValue::Bool(true))
    );
    let mut ep = endpoints::create(&mut node, &fqn, &topics, depth, publish_tf, st.store())?;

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
    let mut poll = register(&mut ep)?;
    let n_src = st.pipeline().frame().map_or(0, |f| f.len());
    st.log.info(&format!(
        "subscribing {} (Reliable, depth {depth}) and {}; publishing {}, {}, {}, /diagnostics; {}",
        topics.input,
        topics.source_set,
        topics.fix,
        topics.odom,
        topics.detail,
        if n_src > 0 {
            format!("frame of {n_src} sources from the parameters")
        } else {
            format!(
                "no sources.* parameters: the frame comes from the first SourceSet on {}",
                topics.source_set
            )
        }
    ));
    perform(&mut st, &node, &ep, &fqn);
    poll_loop(&mut st, &node, &mut ep, &mut poll, &stop, &fqn);
    st.log.info("shutting down (signal received)");
    node.stop_spinner();
    drop(ep);
    let _ = spin_thread.join();
    drop(node);
    drop(context);
    Ok(())
}

fn register(ep: &mut Endpoints) -> Result<Poll, NodeError> {
    let poll = Poll::new().map_err(|source| NodeError::Io {
        what: "creating the poll set",
        source,
    })?;
    let io = |source| NodeError::Io {
        what: "registering with the poll set",
        source,
    };
    let r = poll.registry();
    r.register(&mut ep.arrivals, T_SUB, Interest::READABLE)
        .map_err(io)?;
    r.register(&mut ep.source_set, T_SOURCE_SET, Interest::READABLE)
        .map_err(io)?;
    let ps = &mut ep.params;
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
    Ok(poll)
}

/// Edge-triggered: every wake-up drains everything, whatever woke it; the
/// source set first, since arrivals may wait for it.
fn poll_loop(
    st: &mut NodeState,
    node: &Node,
    ep: &mut Endpoints,
    poll: &mut Poll,
    stop: &AtomicBool,
    fqn: &str,
) {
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
        loop {
            match ep.source_set.take() {
                Ok(Some((m, _info))) => st.on_source_set(m),
                Ok(None) => break,
                Err(e) => {
                    st.on_undecodable("SourceSet", format!("{e:?}"));
                    break;
                }
            }
        }
        loop {
            match ep.arrivals.take() {
                Ok(Some((m, _info))) => st.on_arrival(m, node.time_now().to_nanos()),
                Ok(None) => break,
                Err(e) => {
                    st.on_undecodable("PulseArrival", format!("{e:?}"));
                    break;
                }
            }
            perform(st, node, ep, fqn);
        }
        services::serve(st, &ep.params);
        perform(st, node, ep, fqn);
        if Instant::now() >= next_diag {
            let period = st.setup().node.diagnostics_period_s.clamp(0.05, 60.0);
            let elapsed = last_diag.elapsed().as_secs_f64().max(1e-3);
            last_diag = Instant::now();
            let stamp = time_of_ns(node.time_now().to_nanos() as i128);
            let msg = st.diagnostics(stamp, elapsed);
            if let Err(e) = ep.out.diag.publish(msg) {
                st.log
                    .limited("pub", || format!("publishing /diagnostics failed: {e:?}"));
            }
            next_diag = Instant::now() + Duration::from_secs_f64(period);
        }
    }
}

/// Carries out what the state asked for; `fqn` names the node in parameter
/// events.
fn perform(st: &mut NodeState, node: &Node, ep: &Endpoints, fqn: &str) {
    for e in st.take_effects() {
        match e {
            Effect::Fix(m) => {
                let m = *m;
                let mut failed = Vec::new();
                let tf_msg = ep
                    .out
                    .tf
                    .as_ref()
                    .and_then(|p| Some((p, tf::transform_of(&m, &st.setup().child_frame_id)?)));
                if let Some((pub_tf, t)) = tf_msg {
                    if let Err(e) = pub_tf.publish(t) {
                        failed.push(format!("/tf: {e:?}"));
                    }
                }
                if let Some(p) = m.pose {
                    if let Err(e) = ep.out.fix.publish(p) {
                        failed.push(format!("~/fix: {e:?}"));
                    }
                }
                if let Some(o) = m.odom {
                    if let Err(e) = ep.out.odom.publish(o) {
                        failed.push(format!("~/odom: {e:?}"));
                    }
                }
                if let Err(e) = ep.out.detail.publish(m.detail) {
                    failed.push(format!("~/fix_detail: {e:?}"));
                }
                if !failed.is_empty() {
                    st.log.limited("pub", || {
                        format!("publishing failed: {}", failed.join("; "))
                    });
                }
            }
            Effect::ParameterEvent(ev) => {
                let msg = param_events::to_message(&ev, node.time_now().into(), fqn);
                if let Err(e) = ep.out.param_events.publish(msg) {
                    st.log
                        .warn(&format!("publishing /parameter_events failed: {e:?}"));
                }
            }
            Effect::SetUseSimTime(b) => {
                if let Err(e) = node.set_parameter("use_sim_time", RclValue::Boolean(b)) {
                    st.log.warn(&format!("use_sim_time not changed: {e}"));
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
