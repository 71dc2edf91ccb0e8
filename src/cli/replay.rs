//! `pulsar-nav replay in.mcap [--rate R | --fast] [--clock] [-r FROM:=TO]…`.

use std::path::PathBuf;

use clap::Args;

use crate::ros::args::{split_ros_args, ArgsError, Remap};
use crate::ros::bagio::{replay, ReplayOptions};
use crate::ros::context::DdsOptions;

/// Flags of `replay`.
#[derive(Debug, Args)]
pub struct ReplayArgs {
    /// The bag (.mcap file or rosbag2 directory).
    pub input: PathBuf,
    /// Pace: the recorded pace times this.
    #[arg(long, default_value_t = 1.0)]
    pub rate: f64,
    /// As fast as the subscribers take the messages (Reliable, no loss).
    #[arg(long, conflicts_with = "rate")]
    pub fast: bool,
    /// Publish /clock from the bag's log times (for use_sim_time).
    #[arg(long)]
    pub clock: bool,
    /// Topic remap FROM:=TO (repeatable); --ros-args -r works too.
    #[arg(short = 'r', long = "remap", value_name = "FROM:=TO")]
    pub remaps: Vec<String>,
    /// Wait for a subscriber on this (remapped) topic before starting
    /// (repeatable; default: every PulseArrival topic).
    #[arg(long)]
    pub wait_for: Vec<String>,
    /// Seconds to wait for those subscribers.
    #[arg(long, default_value_t = 10.0)]
    pub wait_s: f64,
    /// Seconds to keep publishing state alive after the last message.
    #[arg(long, default_value_t = 2.0)]
    pub linger_s: f64,
    /// Restrict DDS to 127.0.0.1 (as ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST).
    #[arg(long)]
    pub localhost_only: bool,
    /// DDS domain (overrides ROS_DOMAIN_ID).
    #[arg(long, value_parser = clap::value_parser!(u16).range(0..=232))]
    pub domain_id: Option<u16>,
    /// ROS arguments (-r remaps).
    #[arg(last = true, allow_hyphen_values = true)]
    pub ros_args: Vec<String>,
}

/// Replays the bag.
pub fn run(a: &ReplayArgs) -> Result<(), Box<dyn std::error::Error>> {
    if !(a.rate.is_finite() && a.rate > 0.0) {
        return Err(format!(
            "--rate {} must be a positive number (use --fast for no pacing)",
            a.rate
        )
        .into());
    }
    let mut ros_args = vec!["--ros-args".to_string()];
    ros_args.extend(a.ros_args.iter().filter(|s| *s != "--ros-args").cloned());
    let (_, mut ros) = split_ros_args(&ros_args)?;
    for r in &a.remaps {
        let (from, to) = r.split_once(":=").ok_or_else(|| ArgsError::NotAssignment {
            flag: "-r".into(),
            arg: r.clone(),
            example: "-r /pulse_arrivals:=/rx/arrivals",
        })?;
        ros.remaps.push(Remap {
            node: None,
            from: from.into(),
            to: to.into(),
        });
    }
    let mut dds = DdsOptions::from_env()?;
    dds.localhost_only |= a.localhost_only;
    if let Some(d) = a.domain_id {
        dds.domain_id = d;
    }
    let n = replay(&ReplayOptions {
        input: a.input.clone(),
        rate: a.rate,
        fast: a.fast,
        clock: a.clock,
        ros,
        dds,
        wait_for: a.wait_for.clone(),
        wait_s: a.wait_s,
        linger_s: a.linger_s,
    })?;
    eprintln!("[INFO] [replay]: published {n} messages");
    Ok(())
}
