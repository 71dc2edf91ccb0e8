//! The node's DDS endpoints: the two subscriptions, the four publishers and
//! the six parameter services, with their QoS, created once at start-up.

use std::time::Duration;

use ros2_client::parameters::raw::ParameterEvent;
use ros2_client::qos::{Durability, History, Reliability, WhenFull};
use ros2_client::rcl_interfaces::*;
use ros2_client::service::{Server, ServiceMapping};
use ros2_client::{
    MessageTypeName, Name, Node, Publisher, QosProfile, ServiceTypeName, Subscription,
};

use super::super::params::ParamStore;
use super::super::qos_overrides;
use super::{create_err, ros_name, type_name, NodeError};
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

/// The publishers.
pub struct Outputs {
    pub(super) fix: Publisher<PoseWithCovarianceStamped>,
    pub(super) odom: Publisher<Odometry>,
    pub(super) detail: Publisher<NavFix>,
    pub(super) diag: Publisher<DiagnosticArray>,
    /// `/parameter_events`: rclcpp's QoS (Reliable, KEEP_LAST 1000) but
    /// offered TransientLocal, so a late subscriber that asks for it still
    /// gets the start-up event (Volatile subscribers match as with rclcpp).
    pub(super) param_events: Publisher<ParameterEvent>,
    /// `/tf`, when `publish_tf` (tf2_ros' broadcaster QoS: Reliable, KEEP_LAST 100).
    pub(super) tf: Option<Publisher<TFMessage>>,
}

/// Every endpoint of the node.
pub struct Endpoints {
    pub(super) arrivals: Subscription<PulseArrival>,
    pub(super) source_set: Subscription<SourceSet>,
    pub(super) out: Outputs,
    pub(super) params: ParamServers,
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

/// Creates the endpoints; `depth` is the arrivals subscription's KEEP_LAST
/// depth (`input.queue_depth`); `publish_tf` adds the `/tf` publisher; the
/// publishers' QoS is the code's unless `store` overrides it
/// ([`qos_overrides`]).
pub fn create(
    node: &mut Node,
    fqn: &str,
    topics: &Topics,
    depth: usize,
    publish_tf: bool,
    store: &ParamStore,
) -> Result<Endpoints, NodeError> {
    let qos_of = |topic: &str| qos_overrides::publisher_qos(topic, |n| store.value(n));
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
    let set_qos = QosProfile::subscription_default()
        .reliability(Reliability::Reliable {
            when_full: WhenFull::DEFAULT,
        })
        .durability(Durability::TransientLocal)
        .history(History::KeepLast { depth: 1 });
    let t_in = node
        .create_topic(
            &ros_name(&topics.input)?,
            type_name::<PulseArrival>(),
            &in_qos,
        )
        .map_err(create_err("topic pulse_arrivals"))?;
    let arrivals = node
        .create_subscription(&t_in, Some(in_qos.clone()))
        .map_err(create_err("subscription"))?;
    let t_set = node
        .create_topic(
            &ros_name(&topics.source_set)?,
            type_name::<SourceSet>(),
            &set_qos,
        )
        .map_err(create_err("topic source_set"))?;
    let source_set = node
        .create_subscription(&t_set, Some(set_qos.clone()))
        .map_err(create_err("subscription source_set"))?;
    let topic = |n: &str, t: MessageTypeName| {
        node.create_topic(&ros_name(n)?, t, &out_qos)
            .map_err(create_err(format!("topic {n}")))
    };
    let t_fix = topic(&topics.fix, type_name::<PoseWithCovarianceStamped>())?;
    let t_odom = topic(&topics.odom, type_name::<Odometry>())?;
    let t_detail = topic(&topics.detail, type_name::<NavFix>())?;
    let t_diag = topic("/diagnostics", type_name::<DiagnosticArray>())?;
    let reliable = |depth| {
        QosProfile::publisher_default()
            .reliability(Reliability::Reliable {
                when_full: WhenFull::Wait(Duration::from_millis(200)),
            })
            .history(History::KeepLast { depth })
            .durability(Durability::Volatile)
    };
    let ev_qos = reliable(1000).durability(Durability::TransientLocal);
    let t_events = node
        .create_topic(
            &ros_name("/parameter_events")?,
            MessageTypeName::new("rcl_interfaces", "ParameterEvent"),
            &ev_qos,
        )
        .map_err(create_err("topic /parameter_events"))?;
    let param_events = node
        .create_publisher(&t_events, Some(ev_qos))
        .map_err(create_err("publisher /parameter_events"))?;
    let tf = if publish_tf {
        let tf_qos = qos_of("/tf");
        let t_tf = node
            .create_topic(&ros_name("/tf")?, type_name::<TFMessage>(), &tf_qos)
            .map_err(create_err("topic /tf"))?;
        Some(
            node.create_publisher(&t_tf, Some(tf_qos))
                .map_err(create_err("publisher /tf"))?,
        )
    } else {
        None
    };
    let out = Outputs {
        fix: node
            .create_publisher(&t_fix, Some(qos_of(&topics.fix)))
            .map_err(create_err("publisher ~/fix"))?,
        odom: node
            .create_publisher(&t_odom, Some(qos_of(&topics.odom)))
            .map_err(create_err("publisher ~/odom"))?,
        detail: node
            .create_publisher(&t_detail, Some(qos_of(&topics.detail)))
            .map_err(create_err("publisher ~/fix_detail"))?,
        diag: node
            .create_publisher(&t_diag, Some(qos_of("/diagnostics")))
            .map_err(create_err("publisher /diagnostics"))?,
        param_events,
        tf,
    };
    let params = param_servers(node, fqn)?;
    Ok(Endpoints {
        arrivals,
        source_set,
        out,
        params,
    })
}

fn param_servers(node: &mut Node, fqn: &str) -> Result<ParamServers, NodeError> {
    let svc_qos = QosProfile::publisher_default().history(History::KeepLast { depth: 10 });
    let server = |svc: &str, ty: &str| -> Result<(Name, ServiceTypeName), NodeError> {
        let n = Name::new(fqn, svc).map_err(|_| NodeError::BadName(format!("{fqn}/{svc}")))?;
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
    Ok(ParamServers {
        get: srv!("get_parameters", "GetParameters"),
        types: srv!("get_parameter_types", "GetParameterTypes"),
        set: srv!("set_parameters", "SetParameters"),
        set_atomic: srv!("set_parameters_atomically", "SetParametersAtomically"),
        list: srv!("list_parameters", "ListParameters"),
        describe: srv!("describe_parameters", "DescribeParameters"),
    })
}
