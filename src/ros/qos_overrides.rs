//! QoS overrides in rclcpp's form: for each output topic (resolved name),
//! `qos_overrides.<topic>.publisher.{reliability,durability,history,depth}`,
//! read-only, given at start-up (`-p` or `--params-file`, where rclcpp's
//! YAML nesting `qos_overrides: /pulsar_nav/fix: publisher: ...` flattens
//! to the same names). Their defaults are the node's own QoS, so
//! `list_parameters` / `describe_parameters` show what is in force.
//!
//! A family, not table entries: the names depend on the node's name,
//! namespace and remappings, so they are made once per node start (their
//! names leaked into `'static`, a few dozen bytes per topic).

use std::time::Duration;

use ros2_client::qos::{Durability, History, Reliability, WhenFull};
use ros2_client::QosProfile;

use crate::params::{ParamDescriptor, ParamType, ParamValue};

/// Prefix of every override.
pub const PREFIX: &str = "qos_overrides.";
const RELIABILITY: &[&str] = &["reliable", "best_effort"];
const DURABILITY: &[&str] = &["volatile", "transient_local"];
const HISTORY: &[&str] = &["keep_last", "keep_all"];

/// Whether `name` is in the override family (known or not).
pub fn is_override(name: &str) -> bool {
    name.starts_with(PREFIX)
}

fn name(topic: &str, policy: &str) -> &'static str {
    Box::leak(format!("{PREFIX}{topic}.publisher.{policy}").into_boxed_str())
}

/// The four override parameters of the publisher on `topic` (resolved),
/// whose QoS in code is Reliable, Volatile, KEEP_LAST `depth`.
pub fn descriptors(topic: &str, depth: i64) -> Vec<ParamDescriptor> {
    let d =
        |policy: &str, default: ParamValue, choices, range, what: &'static str| ParamDescriptor {
            name: name(topic, policy),
            ty: default.param_type(),
            default: Some(default),
            description: what,
            range,
            choices,
            read_only: true,
            node_only: true,
        };
    vec![
        d("reliability", ParamValue::String("reliable".into()), RELIABILITY, None,
          "Reliability of this publisher (rclcpp QoS override): reliable or best_effort (for lossy telemetry links; reliable subscribers then do not match). Start-up only."),
        d("durability", ParamValue::String("volatile".into()), DURABILITY, None,
          "Durability of this publisher (rclcpp QoS override): volatile or transient_local (late joiners asking for it get the last `depth` messages). Start-up only."),
        d("history", ParamValue::String("keep_last".into()), HISTORY, None,
          "History of this publisher (rclcpp QoS override): keep_last (depth messages) or keep_all. Start-up only."),
        d("depth", ParamValue::Integer(depth), &[],
          Some(crate::params::ParamRange::Integer { from: 1, to: 10_000_000 }),
          "KEEP_LAST depth of this publisher (rclcpp QoS override). Start-up only."),
    ]
}

/// Checks a given override value against its descriptor (type, choice,
/// range); the message says what is allowed.
pub fn check(d: &ParamDescriptor, v: &ParamValue) -> Result<(), String> {
    match (v, d.ty) {
        (ParamValue::String(s), ParamType::String) if d.choices.contains(&s.as_str()) => Ok(()),
        (ParamValue::String(s), ParamType::String) => Err(format!(
            "{} = {s:?} is not one of: {}",
            d.name,
            d.choices.join(", ")
        )),
        (ParamValue::Integer(i), ParamType::Integer) if (1..=10_000_000).contains(i) => Ok(()),
        _ => Err(format!(
            "{} = {v} must be a {} ({})",
            d.name,
            d.ty,
            d.constraints()
        )),
    }
}

/// The publisher QoS on `topic` with the overrides in force; `value` reads
/// a parameter (the store's value, defaults included).
pub fn publisher_qos(topic: &str, value: impl Fn(&str) -> Option<ParamValue>) -> QosProfile {
    let s = |policy: &str| match value(&format!("{PREFIX}{topic}.publisher.{policy}")) {
        Some(ParamValue::String(s)) => s,
        _ => String::new(),
    };
    let depth = match value(&format!("{PREFIX}{topic}.publisher.depth")) {
        Some(ParamValue::Integer(i)) => i.clamp(1, 10_000_000) as usize,
        _ => 1000,
    };
    let reliability = if s("reliability") == "best_effort" {
        Reliability::BestEffort
    } else {
        Reliability::Reliable {
            when_full: WhenFull::Wait(Duration::from_millis(200)),
        }
    };
    let durability = if s("durability") == "transient_local" {
        Durability::TransientLocal
    } else {
        Durability::Volatile
    };
    let history = if s("history") == "keep_all" {
        History::KeepAll
    } else {
        History::KeepLast { depth }
    };
    QosProfile::publisher_default()
        .reliability(reliability)
        .durability(durability)
        .history(history)
}

#[cfg(test)]
mod tests {
    use super::super::args::split_ros_args;
    use super::super::params::ParamStore;
    use super::*;

    fn store(args: &[&str]) -> Result<ParamStore, String> {
        let args: Vec<String> = args.iter().map(|s| s.to_string()).collect();
        let (_, ros) = split_ros_args(&args).map_err(|e| e.to_string())?;
        let initial = ros
            .parameters_for("/pulsar_nav")
            .map_err(|e| e.to_string())?;
        let extra = ["/pulsar_nav/fix", "/tf"]
            .iter()
            .flat_map(|t| descriptors(t, 1000))
            .collect();
        ParamStore::with_overrides(&initial, extra)
    }

    #[test]
    fn overrides_are_read_and_others_keep_the_code_qos() {
        let s = store(&[
            "--ros-args",
            "-p",
            "qos_overrides./pulsar_nav/fix.publisher.reliability:=best_effort",
            "-p",
            "qos_overrides./pulsar_nav/fix.publisher.depth:=7",
            "-p",
            "qos_overrides./pulsar_nav/fix.publisher.durability:=transient_local",
        ])
        .unwrap();
        let q = publisher_qos("/pulsar_nav/fix", |n| s.value(n));
        assert_eq!(q.reliability, Reliability::BestEffort);
        assert_eq!(q.history, History::KeepLast { depth: 7 });
        assert_eq!(q.durability, Durability::TransientLocal);
        let q = publisher_qos("/tf", |n| s.value(n));
        assert!(matches!(q.reliability, Reliability::Reliable { .. }));
        assert_eq!(q.history, History::KeepLast { depth: 1000 });
        assert_eq!(q.durability, Durability::Volatile);
        // Declared (listable, described) and not part of the navigator's map.
        assert!(s
            .names()
            .any(|n| n == "qos_overrides./tf.publisher.history"));
        assert!(s.given().keys().all(|k| !is_override(k)));
        // Read-only at run time, like rclcpp's.
        let e = s
            .candidate(&[(
                "qos_overrides./pulsar_nav/fix.publisher.depth".into(),
                ros2_client::ParameterValue::Integer(3),
            )])
            .unwrap_err();
        assert!(e.contains("read-only"), "{e}");
    }

    #[test]
    fn bad_overrides_are_refused_with_what_is_allowed() {
        let e = store(&[
            "--ros-args",
            "-p",
            "qos_overrides./pulsar_nav/fix.publisher.reliability:=sometimes",
        ])
        .unwrap_err();
        assert!(e.contains("not one of: reliable, best_effort"), "{e}");
        let e = store(&[
            "--ros-args",
            "-p",
            "qos_overrides./pulsar_nav/odom.publisher.depth:=5",
        ])
        .unwrap_err();
        assert!(
            e.contains("not a QoS override of this node's publishers"),
            "{e}"
        );
        let e = store(&[
            "--ros-args",
            "-p",
            "qos_overrides./pulsar_nav/fix.publisher.depth:=0",
        ])
        .unwrap_err();
        assert!(e.contains("1 ..= 10000000"), "{e}");
    }
}
