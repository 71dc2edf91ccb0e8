//! `pulsar-nav import-tim`: tempo2 `.par`/`.tim` pairs → an arrivals bag.

use std::path::PathBuf;

use clap::Args;

use super::progress::{bar, updater};
use crate::offline::import::{import_tim, ImportOptions};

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
    let opts = ImportOptions {
        allow_unmodelled: a.allow_unmodelled,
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
