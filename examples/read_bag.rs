//! Prints every message of a bag as one JSON line
//! `{"topic", "type", "log_time", "msg"}` (field names = .msg names), and
//! warns on stderr about topics of unknown type, which it skips. Exits 1 if
//! the bag is damaged (after printing what was read). Used by the peer checks.
//!
//! With `--cdr` each line also has `"cdr"`: the raw payload in hex (the
//! ROS peers deserialize it with rclpy).
//!
//! Usage: cargo run --release --example read_bag -- BAG(.mcap or directory) [--cdr]

use pulsar_nav::bag::{BagError, BagReader, KnownMessage};
use serde_json::json;

fn main() {
    let cdr = std::env::args().any(|a| a == "--cdr");
    let Some(path) = std::env::args().skip(1).find(|a| a != "--cdr") else {
        eprintln!("usage: read_bag BAG [--cdr]");
        std::process::exit(2);
    };
    let reader = match BagReader::open(&path) {
        Ok(r) => r,
        Err(e) => {
            eprintln!("error: {e}");
            std::process::exit(1);
        }
    };
    let mut warned = std::collections::BTreeSet::new();
    for m in reader.messages() {
        let m = match m {
            Ok(m) => m,
            Err(e) => {
                eprintln!("error: {e}");
                std::process::exit(1);
            }
        };
        let v = match m.decode_known() {
            Ok(KnownMessage::PulseArrival(x)) => serde_json::to_value(x),
            Ok(KnownMessage::NavFix(x)) => serde_json::to_value(x),
            Ok(KnownMessage::SourceSet(x)) => serde_json::to_value(x),
            Ok(KnownMessage::Truth(x)) => serde_json::to_value(x),
            Ok(KnownMessage::Odometry(x)) => serde_json::to_value(x),
            Ok(KnownMessage::PoseWithCovarianceStamped(x)) => serde_json::to_value(x),
            Ok(KnownMessage::DiagnosticArray(x)) => serde_json::to_value(x),
            Err(e @ BagError::UnknownSchema { .. }) => {
                if warned.insert(m.channel.topic.clone()) {
                    eprintln!("warning: skipping: {e}");
                }
                continue;
            }
            Err(e) => {
                eprintln!("error: {e}");
                std::process::exit(1);
            }
        }
        .expect("JSON of a message");
        let mut line = json!({"topic": m.channel.topic, "type": m.channel.schema_name,
               "hash": m.channel.metadata.get("topic_type_hash"),
               "log_time": m.log_time_ns, "msg": v});
        if cdr {
            line["cdr"] = m
                .data
                .iter()
                .map(|b| format!("{b:02x}"))
                .collect::<String>()
                .into();
        }
        println!("{line}");
    }
}
