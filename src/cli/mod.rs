//! The command line (adapter): each subcommand parses its flags and calls the
//! library ([`crate::offline`] for the offline pipeline).

pub mod demo;
pub mod echo;
pub mod export;
pub mod import_tim;
pub mod node;
pub mod progress;
pub mod record;
pub mod recover;
pub mod replay;
pub mod report;
pub mod simulate;
pub mod simulate_beacons;
pub mod solve;
pub mod values;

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
    /// with 1 µs noise), with the paper's octet, the grid octet and the
    /// window solver; print a table and write plots to ./out/.
    Demo(demo::DemoArgs),
    /// Run the ROS 2 navigator node (pulse_arrivals in; ~/fix, ~/odom,
    /// ~/fix_detail, /diagnostics out); see docs/ros2.md.
    Node(node::NodeArgs),
    /// Print a topic's messages as `ros2 topic echo` does (YAML, --once,
    /// --csv), for the types pulsar-nav knows.
    Echo(echo::EchoArgs),
    /// Record topics over DDS into a rosbag2-compatible .mcap.
    Record(record::RecordArgs),
    /// Rebuild a finished bag (summary, indexes) from every complete
    /// message of an unfinished or damaged one (a killed `record`'s
    /// X.mcap.partial).
    Recover(recover::RecoverArgs),
    /// Publish a bag's messages over DDS (paced, or as fast as subscribers take them).
    Replay(replay::ReplayArgs),
    /// Simulate a scenario into a bag: PulseArrival on /pulse_arrivals, the
    /// SourceSet on /source_set, the true world-line on /truth.
    Simulate(simulate::SimulateArgs),
    /// Solve a bag of pulse arrivals: NavFix on /pulsar_nav/fix_detail and
    /// PoseWithCovarianceStamped on /pulsar_nav/fix (the node's topics).
    Solve(solve::SolveArgs),
    /// Import tempo2 .par/.tim pairs into a bag of pulse arrivals.
    ImportTim(import_tim::ImportTimArgs),
    /// Export the fixes of a bag to CSV.
    Export(export::ExportArgs),
    /// Error statistics against the truth and SVG plots of a fixes bag.
    Report(report::ReportArgs),
}

impl Command {
    /// Commands that write their results and exit. A closed standard output
    /// (`pulsar-nav demo | head`) ends them quietly, as it ends `cat`,
    /// instead of a panic in `println!`. The DDS commands are left alone:
    /// they print no results (`echo` stops by itself when its reader goes).
    pub fn ends_on_closed_stdout(&self) -> bool {
        !matches!(
            self,
            Command::Node(_) | Command::Record(_) | Command::Replay(_) | Command::Echo(_)
        )
    }
}

/// Runs the parsed command.
pub fn run(cli: Cli) -> Result<(), Box<dyn std::error::Error>> {
    match cli.command {
        Command::Demo(a) => demo::run(&a),
        Command::Node(a) => node::run(&a),
        Command::Echo(a) => echo::run(&a),
        Command::Record(a) => record::run(&a),
        Command::Recover(a) => recover::run(&a),
        Command::Replay(a) => replay::run(&a),
        Command::Simulate(a) => simulate::run(&a),
        Command::Solve(a) => solve::run(&a),
        Command::ImportTim(a) => import_tim::run(&a),
        Command::Export(a) => export::run(&a),
        Command::Report(a) => report::run(&a),
    }
}
