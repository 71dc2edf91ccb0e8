//! The node's DDS endpoints and their QoS, in the three lifetimes of a
//! managed node (as nav2's nodes make them):
//!
//! * [`Base`], for the node's whole life: the parameter and lifecycle
//!   services, `/parameter_events`, `~/transition_event`, `/diagnostics`
//!   and the fix publishers (`~/fix`, `~/odom`, `~/fix_detail`, `/tf`; with
//!   their QoS overrides, start-up parameters), which publish only while
//!   active, as rclcpp's `LifecyclePublisher`s (made with the participant,
//!   before discovery runs: RustDDS writers made while a peer is being
//!   discovered were seen to miss rclpy readers now and then);
//! * [`Configured`], made at configure and dropped at cleanup or shutdown:
//!   the `source_set` subscription;
//! * the `pulse_arrivals` subscription ([`create_arrivals`]), made at
//!   activate and dropped at deactivate.

use std::time::Duration;

use ros2_client::dds::rustdds::Topic;
use ros2_client::parameters::raw::ParameterEvent;
use ros2_client::qos::{Durability, History, Reliability, WhenFull};
use ros2_client::rcl_interfaces::*;
use ros2_client::service::{Server, ServiceMapping};
use ros2_client::{
    MessageTypeName, Name, Node, Publisher, QosProfile, ServiceTypeName, Subscription,
};

use super::super::params::ParamStore;
use super::super::qos_overrides;
use super::lifecycle_services::LifecycleServers;
use super::{create_err, ros_name, type_name, NodeError};
use crate::msg::lifecycle_msgs::TransitionEvent;
use crate::msg::{
    DiagnosticArray, NavFix, Odometry, PoseWithCovarianceStamped, PulseArrival, SourceSet,
    TFMessage,
};

/// The six `rcl_interfaces` parameter services.
pub struct ParamServers {
    pub(super) get: Server<GetParametersRequest, GetParametersResponse>,
    pub(super) types: Server<GetParameterTypesRequest, GetParameterTypesResponse>,
    pub(super) set: Server<SetParametersRequest, SetParametersResponse>,
    pub(super) set_atomic: Server<SetParametersRequest, SetParametersAtomicallyResponse>,
    pub(super) list: Server<ListParametersRequest, ListParametersResponse>,
    pub(super) describe: Server<DescribeParametersRequest, DescribeParametersResponse>,
}

/// What the node has for its whole life.
pub struct Base {
    pub(super) params: ParamServers,
    pub(super) lifecycle: LifecycleServers,
    pub(super) diag: Publisher<DiagnosticArray>,
    /// `/parameter_events`: rclcpp's QoS (Reliable, KEEP_LAST 1000) but
    /// offered TransientLocal, so a late subscriber that asks for it still
    /// gets the start-up event (Volatile subscribers match as with rclcpp).
    pub(super) param_events: Publisher<ParameterEvent>,
    /// `~/transition_event`: rcl_lifecycle's QoS (Reliable, Volatile,
    /// KEEP_LAST 10).
    pub(super) transition_event: Publisher<TransitionEvent>,
    /// The fix publishers.
    pub(super) out: Outputs,
}

/// The fix publishers.
pub struct Outputs {
    pub(super) fix: Publisher<PoseWithCovarianceStamped>,
    pub(super) odom: Publisher<Odometry>,
    pub(super) detail: Publisher<NavFix>,
    /// `/tf`, when `publish_tf` (tf2_ros' broadcaster QoS: Reliable, KEEP_LAST 100).
    pub(super) tf: Option<Publisher<TFMessage>>,
}

/// What configure makes.
pub struct Configured {
    pub(super) source_set: Subscription<SourceSet>,
    /// While active.
    pub(super) arrivals: Option<Subscription<PulseArrival>>,
}

/// Resolved topic names (after remapping and namespacing).
pub struct Topics {
    /// `pulse_arrivals`.
    pub input: String,
    /// `source_set`.
    pub source_set: String,
    /// `~/fix`.
    pub fix: String,
    /// `~/odom`.
    pub odom: String,
    /// `~/fix_detail`.
    pub detail: String,
}

impl Topics {
    /// The output topics with QoS overrides, and their KEEP_LAST depth in
    /// code: `~/fix`, `~/odom`, `~/fix_detail`, `/diagnostics` (1000) and
    /// `/tf` (100).
    pub fn outputs(&self) -> Vec<(String, i64)> {
        vec![
            (self.fix.clone(), 1000),
            (self.odom.clone(), 1000),
            (self.detail.clone(), 1000),
            ("/diagnostics".to_string(), 1000),
            ("/tf".to_string(), 100),
        ]
    }
}

/// The DDS topics of the configured endpoints, made once.
pub struct TopicSet {
    input: Topic,
    source_set: Topic,
    fix: Topic,
    odom: Topic,
    detail: Topic,
    tf: Topic,
}

fn reliable(depth: usize) -> QosProfile {
    QosProfile::publisher_default()
        .reliability(Reliability::Reliable {
            when_full: WhenFull::Wait(Duration::from_millis(200)),
        })
        .history(History::KeepLast { depth })
        .durability(Durability::Volatile)
}

fn set_qos() -> QosProfile {
    QosProfile::subscription_default()
        .reliability(Reliability::Reliable {
            when_full: WhenFull::DEFAULT,
        })
        .durability(Durability::TransientLocal)
        .history(History::KeepLast { depth: 1 })
}

fn in_qos(depth: usize) -> QosProfile {
    QosProfile::subscription_default()
        .reliability(Reliability::Reliable {
            when_full: WhenFull::DEFAULT,
        })
        .history(History::KeepLast { depth })
}

/// Creates the base endpoints and the topics of the others; `/diagnostics`
/// takes its QoS override from `store`.
pub fn create_base(
    node: &mut Node,
    fqn: &str,
    topics: &Topics,
    store: &ParamStore,
) -> Result<(Base, TopicSet), NodeError> {
    let out_qos = reliable(1000);
    let topic = |n: &str, t: MessageTypeName, q: &QosProfile| {
        node.create_topic(&ros_name(n)?, t, q)
            .map_err(create_err(format!("topic {n}")))
    };
    let set = TopicSet {
        input: topic(&topics.input, type_name::<PulseArrival>(), &in_qos(1))?,
        source_set: topic(&topics.source_set, type_name::<SourceSet>(), &set_qos())?,
        fix: topic(
            &topics.fix,
            type_name::<PoseWithCovarianceStamped>(),
            &out_qos,
        )?,
        odom: topic(&topics.odom, type_name::<Odometry>(), &out_qos)?,
        detail: topic(&topics.detail, type_name::<NavFix>(), &out_qos)?,
        tf: topic("/tf", type_name::<TFMessage>(), &reliable(100))?,
    };
    let t_diag = topic("/diagnostics", type_name::<DiagnosticArray>(), &out_qos)?;
    let diag_qos = qos_overrides::publisher_qos("/diagnostics", |n| store.value(n));
    let ev_qos = reliable(1000).durability(Durability::TransientLocal);
    let t_events = topic(
        "/parameter_events",
        MessageTypeName::new("rcl_interfaces", "ParameterEvent"),
        &ev_qos,
    )?;
    let te_qos = reliable(10);
    let t_transition = topic(
        &format!("{fqn}/transition_event"),
        type_name::<TransitionEvent>(),
        &te_qos,
    )?;
    let base = Base {
        diag: node
            .create_publisher(&t_diag, Some(diag_qos))
            .map_err(create_err("publisher /diagnostics"))?,
        param_events: node
            .create_publisher(&t_events, Some(ev_qos))
            .map_err(create_err("publisher /parameter_events"))?,
        transition_event: node
            .create_publisher(&t_transition, Some(te_qos))
            .map_err(create_err("publisher ~/transition_event"))?,
        out: create_outputs(node, &set, topics, store)?,
        params: param_servers(node, fqn)?,
        lifecycle: lifecycle_servers(node, fqn)?,
    };
    Ok((base, set))
}

/// The fix publishers (QoS overrides from `store`; `/tf` when
/// `publish_tf` is true there).
fn create_outputs(
    node: &mut Node,
    t: &TopicSet,
    topics: &Topics,
    store: &ParamStore,
) -> Result<Outputs, NodeError> {
    let qos_of = |topic: &str| qos_overrides::publisher_qos(topic, |n| store.value(n));
    let publish_tf = matches!(
        store.value("publish_tf"),
        Some(crate::params::ParamValue::Bool(true))
    );
    let tf = if publish_tf {
        Some(
            node.create_publisher(&t.tf, Some(qos_of("/tf")))
                .map_err(create_err("publisher /tf"))?,
        )
    } else {
        None
    };
    Ok(Outputs {
        fix: node
            .create_publisher(&t.fix, Some(qos_of(&topics.fix)))
            .map_err(create_err("publisher ~/fix"))?,
        odom: node
            .create_publisher(&t.odom, Some(qos_of(&topics.odom)))
            .map_err(create_err("publisher ~/odom"))?,
        detail: node
            .create_publisher(&t.detail, Some(qos_of(&topics.detail)))
            .map_err(create_err("publisher ~/fix_detail"))?,
        tf,
    })
}

/// Creates what configure makes: the `source_set` subscription.
pub fn create_configured(node: &mut Node, t: &TopicSet) -> Result<Configured, String> {
    let source_set = node
        .create_subscription(&t.source_set, Some(set_qos()))
        .map_err(|err| format!("creating the subscription source_set failed: {err:?}"))?;
    Ok(Configured {
        source_set,
        arrivals: None,
    })
}

/// The Reliable `pulse_arrivals` subscription of KEEP_LAST `depth`
/// (`input.queue_depth`).
pub fn create_arrivals(
    node: &mut Node,
    t: &TopicSet,
    depth: usize,
) -> Result<Subscription<PulseArrival>, String> {
    node.create_subscription(&t.input, Some(in_qos(depth)))
        .map_err(|err| format!("creating the subscription pulse_arrivals failed: {err:?}"))
}

fn service_name(fqn: &str, svc: &str) -> Result<Name, NodeError> {
    Name::new(fqn, svc).map_err(|_| NodeError::BadName(format!("{fqn}/{svc}")))
}

/// rmw's services QoS (Reliable, Volatile, KEEP_LAST 10).
fn svc_qos() -> QosProfile {
    QosProfile::publisher_default().history(History::KeepLast { depth: 10 })
}

macro_rules! srv {
    ($node:expr, $fqn:expr, $pkg:literal, $svc:literal, $ty:literal) => {{
        let n = service_name($fqn, $svc)?;
        let t = ServiceTypeName::new($pkg, $ty);
        $node
            .create_server(ServiceMapping::Enhanced, &n, &t, svc_qos(), svc_qos())
            .map_err(create_err(concat!("service ", $svc)))?
    }};
}

fn param_servers(node: &mut Node, fqn: &str) -> Result<ParamServers, NodeError> {
    Ok(ParamServers {
        get: srv!(
            node,
            fqn,
            "rcl_interfaces",
            "get_parameters",
            "GetParameters"
        ),
        types: srv!(
            node,
            fqn,
            "rcl_interfaces",
            "get_parameter_types",
            "GetParameterTypes"
        ),
        set: srv!(
            node,
            fqn,
            "rcl_interfaces",
            "set_parameters",
            "SetParameters"
        ),
        set_atomic: srv!(
            node,
            fqn,
            "rcl_interfaces",
            "set_parameters_atomically",
            "SetParametersAtomically"
        ),
        list: srv!(
            node,
            fqn,
            "rcl_interfaces",
            "list_parameters",
            "ListParameters"
        ),
        describe: srv!(
            node,
            fqn,
            "rcl_interfaces",
            "describe_parameters",
            "DescribeParameters"
        ),
    })
}

fn lifecycle_servers(node: &mut Node, fqn: &str) -> Result<LifecycleServers, NodeError> {
    Ok(LifecycleServers {
        change_state: srv!(node, fqn, "lifecycle_msgs", "change_state", "ChangeState"),
        get_state: srv!(node, fqn, "lifecycle_msgs", "get_state", "GetState"),
        get_available_states: srv!(
            node,
            fqn,
            "lifecycle_msgs",
            "get_available_states",
            "GetAvailableStates"
        ),
        get_available_transitions: srv!(
            node,
            fqn,
            "lifecycle_msgs",
            "get_available_transitions",
            "GetAvailableTransitions"
        ),
        get_transition_graph: srv!(
            node,
            fqn,
            "lifecycle_msgs",
            "get_transition_graph",
            "GetAvailableTransitions"
        ),
    })
}
