//! `pulsar-nav record -o out.mcap TOPIC…`.

use std::path::PathBuf;

use clap::Args;

use crate::ros::bagio::{record, RecordOptions};
use crate::ros::context::DdsOptions;

/// Flags of `record`.
#[derive(Debug, Args)]
pub struct RecordArgs {
    /// Output bag (.mcap); written as OUT.partial until a clean stop
    /// (`pulsar-nav recover` finishes a killed recording's OUT.partial).
    #[arg(short, long)]
    pub output: PathBuf,
    /// Topics to record: NAME (type from discovery) or NAME@pkg/msg/Type.
    #[arg(required = true)]
    pub topics: Vec<String>,
    /// Restrict DDS to 127.0.0.1 (as ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST).
    #[arg(long)]
    pub localhost_only: bool,
    /// DDS domain (overrides ROS_DOMAIN_ID).
    #[arg(long, value_parser = clap::value_parser!(u16).range(0..=232))]
    pub domain_id: Option<u16>,
    /// Seconds to wait for the topics to be discovered.
    #[arg(long, default_value_t = 30.0)]
    pub discovery_timeout_s: f64,
    /// Stop after this many seconds (default: at SIGINT/SIGTERM).
    #[arg(long)]
    pub duration_s: Option<f64>,
}

/// Records until SIGINT (or the duration), then finishes the file.
pub fn run(a: &RecordArgs) -> Result<(), Box<dyn std::error::Error>> {
    let mut dds = DdsOptions::from_env()?;
    dds.localhost_only |= a.localhost_only;
    if let Some(d) = a.domain_id {
        dds.domain_id = d;
    }
    let s = record(&RecordOptions {
        output: a.output.clone(),
        topics: a.topics.clone(),
        dds,
        discovery_timeout_s: a.discovery_timeout_s,
        duration_s: a.duration_s,
    })?;
    eprintln!(
        "[INFO] [record]: wrote {} messages to {}",
        s.message_count,
        a.output.display()
    );
    for (t, ty, n) in &s.topics {
        eprintln!("[INFO] [record]:   {t} ({ty}): {n}");
    }
    Ok(())
}
