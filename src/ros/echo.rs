//! `pulsar-nav echo TOPIC`: prints a topic's messages as `ros2 topic echo`
//! does (YAML documents separated by `---`, or `--csv`: one line of the
//! leaf values in field order), for the types pulsar-nav knows.
//!
//! The type comes from DDS discovery (or `TOPIC@pkg/msg/Type`). The
//! subscription is best-effort and volatile, the QoS that matches every
//! writer (a best-effort reader is compatible with reliable and best-effort
//! writers, a volatile one with volatile and transient-local ones), as
//! `ros2 topic echo` adapts to the publisher; on loopback nothing is lost
//! at the node's rates.

use std::collections::BTreeMap;
use std::io::Write;
use std::sync::atomic::Ordering;
use std::time::Duration;

use ros2_client::dds::rustdds::mio1::{Events, Interest, Poll, Token};
use ros2_client::qos::{Durability, History, Reliability};
use ros2_client::{Node, QosProfile};
use serde::Serialize;
use serde_yaml::Value;

use super::bagio::{
    absolute, create_err, discover_types, mtn, new_node, ros_name, spawn_spinner, stop_flag,
    BagIoError, KNOWN_TYPES,
};
use super::context::DdsOptions;
use crate::msg::*;

/// What `echo` does.
#[derive(Clone, Debug)]
pub struct EchoOptions {
    /// `NAME` or `NAME@pkg/msg/Type`.
    pub topic: String,
    /// Stop after the first message.
    pub once: bool,
    /// One CSV line per message instead of YAML.
    pub csv: bool,
    /// DDS options.
    pub dds: DdsOptions,
    /// How long to wait for the topic to be discovered, s.
    pub discovery_timeout_s: f64,
}

/// A message as `ros2 topic echo` prints it: YAML, then `---`.
pub fn yaml<T: Serialize>(m: &T) -> String {
    let mut s = serde_yaml::to_string(m).unwrap_or_else(|e| format!("# not printable: {e}\n"));
    s.push_str("---\n");
    s
}

/// A message as `ros2 topic echo --csv` prints it: the leaf values in
/// field order, comma separated.
pub fn csv<T: Serialize>(m: &T) -> String {
    fn leaves(v: &Value, out: &mut Vec<String>) {
        match v {
            Value::Mapping(m) => m.values().for_each(|x| leaves(x, out)),
            Value::Sequence(s) => s.iter().for_each(|x| leaves(x, out)),
            Value::String(s) => out.push(s.clone()),
            Value::Number(n) => out.push(n.to_string()),
            Value::Bool(b) => out.push(b.to_string()),
            Value::Null => out.push(String::new()),
            Value::Tagged(t) => leaves(&t.value, out),
        }
    }
    let mut out = Vec::new();
    if let Ok(v) = serde_yaml::to_value(m) {
        leaves(&v, &mut out);
    }
    out.join(",") + "\n"
}

fn echo_typed<T: RosMessage + Serialize + 'static>(
    node: &mut Node,
    topic: &str,
    o: &EchoOptions,
    stop: &std::sync::atomic::AtomicBool,
) -> Result<u64, BagIoError> {
    let qos = QosProfile::subscription_default()
        .reliability(Reliability::BestEffort)
        .durability(Durability::Volatile)
        .history(History::KeepLast { depth: 1000 });
    let t = node
        .create_topic(&ros_name(topic)?, mtn(T::TYPE_NAME), &qos)
        .map_err(create_err(format!("topic {topic}")))?;
    let mut sub = node
        .create_subscription::<T>(&t, Some(qos))
        .map_err(create_err(format!("subscription {topic}")))?;
    let poll = Poll::new().map_err(|source| BagIoError::Io {
        what: "creating the poll set",
        source,
    })?;
    poll.registry()
        .register(&mut sub, Token(0), Interest::READABLE)
        .map_err(|source| BagIoError::Io {
            what: "registering the subscription",
            source,
        })?;
    let mut poll = poll;
    let mut events = Events::with_capacity(8);
    let mut out = std::io::stdout().lock();
    let mut n = 0;
    while !stop.load(Ordering::Relaxed) {
        let _ = poll.poll(&mut events, Some(Duration::from_millis(100)));
        while let Ok(Some((m, _))) = sub.take() {
            let text = if o.csv { csv(&m) } else { yaml(&m) };
            if let Err(source) = out.write_all(text.as_bytes()).and_then(|()| out.flush()) {
                // The reader went away (`| head`): done, as `ros2 topic echo`.
                if source.kind() == std::io::ErrorKind::BrokenPipe {
                    return Ok(n);
                }
                return Err(BagIoError::Io {
                    what: "writing to standard output",
                    source,
                });
            }
            n += 1;
            if o.once {
                return Ok(n);
            }
        }
    }
    Ok(n)
}

/// Echoes until SIGINT/SIGTERM (or one message with `once`); returns the
/// number printed.
pub fn echo(o: &EchoOptions) -> Result<u64, BagIoError> {
    let stop = stop_flag()?;
    let (ctx, mut node) = new_node(o.dds, "pulsar_nav_echo")?;
    let spin = spawn_spinner(&mut node)?;
    let mut wanted: BTreeMap<String, Option<String>> = BTreeMap::new();
    let (name, ty) = match o.topic.split_once('@') {
        Some((n, t)) => (absolute(n), Some(t.to_string())),
        None => (absolute(&o.topic), None),
    };
    wanted.insert(name.clone(), ty);
    discover_types(&ctx, &mut wanted, o.discovery_timeout_s, &stop)?;
    let ty = wanted.remove(&name).flatten().unwrap_or_default();
    let (n, s) = (&mut node, &stop);
    let r = match ty.as_str() {
        PulseArrival::TYPE_NAME => echo_typed::<PulseArrival>(n, &name, o, s),
        NavFix::TYPE_NAME => echo_typed::<NavFix>(n, &name, o, s),
        SourceSet::TYPE_NAME => echo_typed::<SourceSet>(n, &name, o, s),
        Truth::TYPE_NAME => echo_typed::<Truth>(n, &name, o, s),
        Odometry::TYPE_NAME => echo_typed::<Odometry>(n, &name, o, s),
        PoseWithCovarianceStamped::TYPE_NAME => {
            echo_typed::<PoseWithCovarianceStamped>(n, &name, o, s)
        }
        DiagnosticArray::TYPE_NAME => echo_typed::<DiagnosticArray>(n, &name, o, s),
        TFMessage::TYPE_NAME => echo_typed::<TFMessage>(n, &name, o, s),
        Time::TYPE_NAME => echo_typed::<Time>(n, &name, o, s),
        _ => Err(BagIoError::UnknownType {
            topic: name.clone(),
            type_name: ty,
            known: format!("{}, {}", KNOWN_TYPES.join(", "), TFMessage::TYPE_NAME),
        }),
    };
    node.stop_spinner();
    let _ = spin.join();
    drop(node);
    drop(ctx);
    r
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pose() -> PoseWithCovarianceStamped {
        let mut p = PoseWithCovarianceStamped::default();
        p.header.stamp = Time { sec: 5, nanosec: 7 };
        p.header.frame_id = "icrs".into();
        p.pose.pose.position.x = -2.5e10;
        p.pose.covariance[0] = 1347.25;
        p
    }

    #[test]
    fn yaml_is_ros2_topic_echo_style() {
        let y = yaml(&pose());
        assert!(
            y.starts_with(
                "header:\n  stamp:\n    sec: 5\n    nanosec: 7\n  frame_id: icrs\npose:\n  pose:\n    position:\n      x: -25000000000.0\n      y: 0.0\n"
            ),
            "{y}"
        );
        assert!(
            y.contains("\n      w: 1.0\n  covariance:\n  - 1347.25\n  - 0.0\n"),
            "{y}"
        );
        assert!(y.ends_with("- 0.0\n---\n"), "{y}");
        assert_eq!(y.matches("\n  - ").count(), 36);
    }

    #[test]
    fn csv_is_the_leaves_in_field_order() {
        let c = csv(&pose());
        let f: Vec<&str> = c.trim_end().split(',').collect();
        // stamp (2), frame_id, position (3), orientation (4), covariance (36).
        assert_eq!(f.len(), 2 + 1 + 3 + 4 + 36);
        assert_eq!(
            &f[..7],
            ["5", "7", "icrs", "-25000000000.0", "0.0", "0.0", "0.0"]
        );
        assert_eq!(f[9], "1.0");
        assert_eq!(f[10], "1347.25");
    }
}
