//! `pulsar-nav import-tim`: tempo2 `.par`/`.tim` pairs → an arrivals bag.

use std::path::PathBuf;

use clap::Args;

use super::progress::{bar, updater};
use crate::offline::import::{import_tim, ImportOptions};
use crate::params::PropagationSetup;

/// Options of `import-tim`.
#[derive(Debug, Args)]
pub struct ImportTimArgs {
    /// A tempo2 .par file (repeat; the i-th --tim belongs to the i-th --par).
    #[arg(long, value_name = "A.par", required = true)]
    pub par: Vec<PathBuf>,
    /// A tempo2 FORMAT 1 .tim file (or .tim.gz), one per --par.
    #[arg(long, value_name = "A.tim", required = true)]
    pub tim: Vec<PathBuf>,
    /// Accept timing-model components the engine does not model (binary
    /// orbits, DM, ...) with a warning instead of failing.
    #[arg(long)]
    pub allow_unmodelled: bool,
    /// The SPK kernels the data will be solved with (default: the embedded
    /// DE421): a .par whose EPHEM none of them is, is refused. The
    /// ephemeris of a kernel is read from its file name (de440.bsp: DE440).
    #[arg(long, value_name = "FILE", num_args = 1..)]
    pub ephemeris: Vec<PathBuf>,
    /// Declare this propagation model instead of the one the .par files
    /// imply (PLANET_SHAPIRO N: sun, Y: planets), e.g. `flat` for TOAs made
    /// without any Shapiro delay.
    #[arg(long, value_name = "MODEL", value_parser = ["flat", "sun", "planets"])]
    pub propagation: Option<String>,
    /// Output bag.
    #[arg(short = 'o', long = "output", value_name = "OUT.mcap")]
    pub output: PathBuf,
}

/// Runs `import-tim`.
pub fn run(a: &ImportTimArgs) -> Result<(), Box<dyn std::error::Error>> {
    if a.par.len() != a.tim.len() {
        return Err(format!(
            "{} --par but {} --tim; give them in pairs (the i-th --tim belongs to the i-th --par)",
            a.par.len(),
            a.tim.len()
        )
        .into());
    }
    let pairs: Vec<(PathBuf, PathBuf)> = a.par.iter().cloned().zip(a.tim.iter().cloned()).collect();
    let pb = bar("importing");
    let files = a
        .ephemeris
        .iter()
        .map(|p| p.display().to_string())
        .collect();
    let opts = ImportOptions {
        allow_unmodelled: a.allow_unmodelled,
        ephemeris: PropagationSetup::new(None, files)?,
        declare: a.propagation.as_deref().map(str::parse).transpose()?,
        ..ImportOptions::default()
    };
    let s = import_tim(&pairs, &a.output, &opts, &mut updater(&pb))?;
    pb.finish_and_clear();
    for w in &s.warnings {
        eprintln!("warning: {w}");
    }
    println!(
        "wrote {}: {} messages; clock_s = (MJD - {}) x 86400",
        a.output.display(),
        s.bag.message_count,
        s.epoch_mjd
    );
    Ok(())
}
