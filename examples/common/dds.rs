//! DDS helpers shared by the load and soak benchmarks (examples/), which
//! refuse to run outside a private network namespace with only `lo`.
// Each benchmark uses only some of these.
#![allow(dead_code)]

use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

use ros2_client::qos::{History, Reliability, WhenFull};
use ros2_client::{
    Context, MessageTypeName, Name, Node, NodeName, NodeOptions, Publisher, QosProfile,
    Subscription,
};

use pulsar_nav::msg::RosMessage;
use pulsar_nav::ros::context::{
    create_context, network_interfaces, only_loopback_interface, DdsOptions,
};

/// The benchmarks' error type.
pub type Error = Box<dyn std::error::Error>;

/// Exits unless this network namespace has only `lo` (network safety).
pub fn require_private_netns(program: &str) {
    if !only_loopback_interface() {
        eprintln!(
            "{program}: refusing to open DDS sockets in a network namespace with {:?}; run it as \
             `unshare -n sh -c 'ip link set lo up && ...'` (the scripts/ wrappers do)",
            network_interfaces()
        );
        std::process::exit(2);
    }
}

/// The p-th percentile of sorted values (nearest rank).
pub fn percentile(sorted: &[f64], p: f64) -> f64 {
    if sorted.is_empty() {
        return f64::NAN;
    }
    let k = ((p / 100.0) * sorted.len() as f64).ceil() as usize;
    sorted[k.clamp(1, sorted.len()) - 1]
}

pub fn unix_ns() -> u128 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map(|d| d.as_nanos())
        .unwrap_or(0)
}

pub fn dds(domain: u16) -> Result<Context, Error> {
    Ok(create_context(DdsOptions {
        domain_id: domain,
        localhost_only: true,
    })?)
}

pub fn new_node(ctx: &Context, name: &str) -> Result<Node, Error> {
    let mut node = ctx
        .new_node(
            NodeName::new("/", name).map_err(|e| format!("{e:?}"))?,
            NodeOptions::new()
                .enable_rosout(false)
                .start_parameter_services(false),
        )
        .map_err(|e| format!("node: {e:?}"))?;
    let spinner = node.spinner().map_err(|e| format!("spinner: {e:?}"))?;
    std::thread::spawn(move || {
        let _ = futures::executor::block_on(spinner.spin());
    });
    Ok(node)
}

pub fn mtn<T: RosMessage>() -> MessageTypeName {
    let mut it = T::TYPE_NAME.split('/');
    let pkg = it.next().unwrap_or("");
    let ty = it.next_back().unwrap_or("");
    MessageTypeName::new(pkg, ty)
}

/// The node's input QoS (src/ros/node/endpoints.rs).
pub fn input_qos(depth: usize) -> QosProfile {
    QosProfile::subscription_default()
        .reliability(Reliability::Reliable {
            when_full: WhenFull::DEFAULT,
        })
        .history(History::KeepLast { depth })
}

/// A reader of the node's outputs that misses nothing: Reliable, KeepAll.
pub fn output_reader_qos() -> QosProfile {
    QosProfile::subscription_default()
        .reliability(Reliability::Reliable {
            when_full: WhenFull::DEFAULT,
        })
        .history(History::KeepAll)
}

/// `replay --fast`'s publisher QoS.
pub fn replay_qos() -> QosProfile {
    QosProfile::publisher_default()
        .reliability(Reliability::Reliable {
            when_full: WhenFull::Wait(Duration::from_secs(1)),
        })
        .history(History::KeepAll)
}

/// The DDS topic of message type `T` named `name`.
fn topic<T: RosMessage>(
    node: &mut Node,
    name: &str,
    qos: &QosProfile,
) -> Result<ros2_client::dds::rustdds::Topic, Error> {
    let n = Name::parse(name).map_err(|e| format!("{name}: {e:?}"))?;
    Ok(node
        .create_topic(&n, mtn::<T>(), qos)
        .map_err(|e| format!("topic {name}: {e:?}"))?)
}

/// A publisher of `T` on `name`.
pub fn publisher<T: RosMessage + 'static>(
    node: &mut Node,
    name: &str,
    qos: &QosProfile,
) -> Result<Publisher<T>, Error> {
    let t = topic::<T>(node, name, qos)?;
    Ok(node
        .create_publisher::<T>(&t, Some(qos.clone()))
        .map_err(|e| format!("publisher {name}: {e:?}"))?)
}

/// A subscription to `T` on `name`.
pub fn subscription<T: RosMessage + 'static>(
    node: &mut Node,
    name: &str,
    qos: &QosProfile,
) -> Result<Subscription<T>, Error> {
    let t = topic::<T>(node, name, qos)?;
    Ok(node
        .create_subscription::<T>(&t, Some(qos.clone()))
        .map_err(|e| format!("subscription {name}: {e:?}"))?)
}

/// Publishes with Reliable back-pressure (as `replay` does).
pub fn publish_blocking<T: RosMessage>(p: &Publisher<T>, mut m: T) -> Result<(), Error> {
    for _ in 0..60 {
        match p.publish(m) {
            Ok(()) => return Ok(()),
            Err(ros2_client::WriteError::WouldBlock { data }) => m = data,
            Err(e) => return Err(format!("publish: {e}").into()),
        }
    }
    Err("the subscriber acknowledged nothing for 60 s".into())
}

pub fn wait_matched<T: RosMessage>(p: &Publisher<T>, node: &Node, what: &str) -> Result<(), Error> {
    let deadline = Instant::now() + Duration::from_secs(30);
    while p.get_subscription_count(node) == 0 {
        if Instant::now() > deadline {
            return Err(format!("no subscriber for {what} within 30 s").into());
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    // The reader's side of discovery.
    std::thread::sleep(Duration::from_millis(500));
    Ok(())
}

/// Waits until message `i` of a stream paced at `rate` per second is due.
/// Sleeps rather than spins: a spinning publisher would take one of the
/// machine's two cores from the node. Late wake-ups publish in small
/// bursts; latencies count from each message's actual publication.
pub fn pace(start: Instant, i: usize, rate: f64) {
    let due = start + Duration::from_secs_f64(i as f64 / rate);
    let now = Instant::now();
    if due > now {
        std::thread::sleep(due - now);
    }
}
