//! The command line (adapter): each subcommand parses its flags and calls the
//! library.

pub mod demo;
pub mod node;
pub mod record;
pub mod replay;

use clap::{Parser, Subcommand};

/// pulsar-nav: where and when a receiver is, from pulse arrival times.
#[derive(Debug, Parser)]
#[command(name = "pulsar-nav", version, about, long_about = None)]
pub struct Cli {
    /// What to do.
    #[command(subcommand)]
    pub command: Command,
}

/// Subcommands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Run the paper's two scenarios in memory (rest with 1 ns noise, Parkes
    /// with 1 µs noise), with the octet and the window solver; print a table
    /// and write plots to ./out/.
    Demo(demo::DemoArgs),
    /// Run the ROS 2 navigator node (pulse_arrivals in; ~/fix, ~/odom,
    /// ~/fix_detail, /diagnostics out); see docs/ros2.md.
    Node(node::NodeArgs),
    /// Record topics over DDS into a rosbag2-compatible .mcap.
    Record(record::RecordArgs),
    /// Publish a bag's messages over DDS (paced, or as fast as subscribers take them).
    Replay(replay::ReplayArgs),
}

/// Runs the parsed command; returns the process exit code.
pub fn run(cli: Cli) -> Result<(), Box<dyn std::error::Error>> {
    match cli.command {
        Command::Demo(a) => demo::run(&a),
        Command::Node(a) => node::run(&a),
        Command::Record(a) => record::run(&a),
        Command::Replay(a) => replay::run(&a),
    }
}
