//! `pulsar-nav echo TOPIC [--once] [--csv]`: `ros2 topic echo` for machines
//! without the ros2 CLI.

use clap::Args;

use crate::ros::context::DdsOptions;
use crate::ros::echo::{echo, EchoOptions};

/// Flags of `echo`.
#[derive(Debug, Args)]
pub struct EchoArgs {
    /// Topic: NAME (type from discovery) or NAME@pkg/msg/Type.
    pub topic: String,
    /// Print one message and exit.
    #[arg(long)]
    pub once: bool,
    /// One comma-separated line of values per message instead of YAML.
    #[arg(long)]
    pub csv: bool,
    /// Restrict DDS to 127.0.0.1 (as ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST).
    #[arg(long)]
    pub localhost_only: bool,
    /// DDS domain (overrides ROS_DOMAIN_ID).
    #[arg(long, value_parser = clap::value_parser!(u16).range(0..=232))]
    pub domain_id: Option<u16>,
    /// Seconds to wait for the topic to be discovered.
    #[arg(long, default_value_t = 30.0)]
    pub discovery_timeout_s: f64,
}

/// Echoes until SIGINT (or one message with --once).
pub fn run(a: &EchoArgs) -> Result<(), Box<dyn std::error::Error>> {
    let mut dds = DdsOptions::from_env()?;
    dds.localhost_only |= a.localhost_only;
    if let Some(d) = a.domain_id {
        dds.domain_id = d;
    }
    echo(&EchoOptions {
        topic: a.topic.clone(),
        once: a.once,
        csv: a.csv,
        dds,
        discovery_timeout_s: a.discovery_timeout_s,
    })?;
    Ok(())
}
