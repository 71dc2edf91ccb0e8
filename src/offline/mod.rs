//! The offline pipeline (adapter): simulations and tempo2 files to bags,
//! bags through the [`Navigator`](crate::engine::Navigator) to fix bags, and
//! fix bags to CSV and reports. Each step is one function that the CLI calls
//! (`src/cli/`), with progress reported through a callback (no terminal
//! code here) and output written to `OUT.partial`, renamed on success
//! ([`output::PartialFile`]).
//!
//! | step | function | CLI |
//! |---|---|---|
//! | simulation → arrivals bag | [`simulate::write_simulation`] | `simulate` |
//! | arrivals bag → fixes bag | [`solve::solve_bag`] | `solve` |
//! | `.par`/`.tim` → arrivals bag | [`import::import_tim`] | `import-tim` |
//! | unfinished bag → finished bag | [`recover::recover_bag`] | `recover` |
//! | fixes bag → CSV | [`export::export_csv`] | `export` |
//! | fixes bag (+ truth) → report | [`report::make_report`] | `report` |
//!
//! Topics (the node publishes the same): [`TOPIC_ARRIVALS`],
//! [`TOPIC_SOURCE_SET`], [`TOPIC_TRUTH`], [`TOPIC_FIX`], [`TOPIC_FIX_DETAIL`].
//! Log times follow [`crate::msg::convert`]: nanoseconds of receiver clock.

pub mod export;
pub mod fixes;
pub mod import;
pub mod output;
pub mod read_ahead;
pub mod recover;
pub mod report;
pub mod report_beacons;
pub mod simulate;
pub mod solve;

use std::path::PathBuf;

use thiserror::Error;

use crate::bag::BagError;
use crate::engine::ConfigError;
use crate::msg::MsgError;
use crate::params::ParamError;
use crate::plot::PlotError;
use crate::sim::SimError;
use crate::timing::LoadError;

/// Pulse arrivals (`pulsar_nav_msgs/msg/PulseArrival`).
pub const TOPIC_ARRIVALS: &str = "/pulse_arrivals";
/// The null frame (`pulsar_nav_msgs/msg/SourceSet`, latched).
pub const TOPIC_SOURCE_SET: &str = "/source_set";
/// Simulated ground truth (`pulsar_nav_msgs/msg/Truth`).
pub const TOPIC_TRUTH: &str = "/truth";
/// Fix poses (`geometry_msgs/msg/PoseWithCovarianceStamped`): the node's `~/fix`.
pub const TOPIC_FIX: &str = "/pulsar_nav/fix";
/// Full fixes (`pulsar_nav_msgs/msg/NavFix`): the node's `~/fix_detail`.
pub const TOPIC_FIX_DETAIL: &str = "/pulsar_nav/fix_detail";
/// Name of the MCAP metadata record in which `solve` notes its settings.
pub const SOLVE_METADATA: &str = "pulsar_nav.solve";

/// Why an offline step failed.
#[derive(Debug, Error)]
pub enum OfflineError {
    /// Reading or writing a bag.
    #[error(transparent)]
    Bag(#[from] BagError),
    /// A message could not be converted.
    #[error(transparent)]
    Msg(#[from] MsgError),
    /// Parameters were refused.
    #[error(transparent)]
    Params(#[from] ParamError),
    /// The simulation could not run.
    #[error("simulation: {0}")]
    Sim(#[from] SimError),
    /// tempo2 files could not be loaded.
    #[error(transparent)]
    Load(#[from] LoadError),
    /// The navigator refused its configuration.
    #[error("navigator configuration: {0}")]
    Config(#[from] ConfigError),
    /// The pipeline could not be built (frame, exclusions, settings).
    #[error(transparent)]
    Pipeline(#[from] crate::pipeline::PipelineError),
    /// A plot could not be drawn.
    #[error(transparent)]
    Plot(#[from] PlotError),
    /// A file could not be written or renamed.
    #[error("{path}: {what}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// What was being done.
        what: &'static str,
        /// The OS error.
        source: std::io::Error,
    },
    /// The input does not make sense (what, where, and what to do).
    #[error("{0}")]
    Input(String),
}

/// A progress callback: `(done, total)` with `total` 0 when unknown.
pub type Progress<'a> = &'a mut dyn FnMut(u64, u64);
