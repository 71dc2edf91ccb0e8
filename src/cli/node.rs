//! `pulsar-nav node [--localhost-only] [--domain-id N] [--ros-args …]`.

use clap::Args;

use crate::ros::args::split_ros_args;
use crate::ros::node::{run as run_node, NodeConfig};

/// Flags of `node`.
#[derive(Debug, Args)]
pub struct NodeArgs {
    /// Restrict DDS to 127.0.0.1 (as ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST).
    #[arg(long)]
    pub localhost_only: bool,
    /// DDS domain (overrides ROS_DOMAIN_ID).
    #[arg(long, value_parser = clap::value_parser!(u16).range(0..=232))]
    pub domain_id: Option<u16>,
    /// ROS arguments: --ros-args [-p NAME:=VALUE] [--params-file FILE]
    /// [-r FROM:=TO] [-r __ns:=/NS] [-r __node:=NAME] [--]
    #[arg(
        trailing_var_arg = true,
        allow_hyphen_values = true,
        value_name = "--ros-args …"
    )]
    pub ros_args: Vec<String>,
}

/// Runs the node until SIGINT/SIGTERM.
pub fn run(a: &NodeArgs) -> Result<(), Box<dyn std::error::Error>> {
    let (rest, ros) = split_ros_args(&a.ros_args)?;
    if let Some(x) = rest.first() {
        return Err(format!(
            "unexpected argument {x:?} for `node`; ROS arguments go after --ros-args"
        )
        .into());
    }
    run_node(NodeConfig {
        ros,
        localhost_only: a.localhost_only,
        domain_id: a.domain_id,
    })?;
    Ok(())
}
