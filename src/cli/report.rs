//! `pulsar-nav report`: a fixes bag → summary and plots.

use std::path::PathBuf;

use clap::Args;

use crate::offline::report::make_report;

/// Options of `report`.
#[derive(Debug, Args)]
pub struct ReportArgs {
    /// A fixes bag (the output of `solve`).
    pub input: PathBuf,
    /// Take the truth from this bag (e.g. the simulated arrivals) instead of
    /// the fixes bag's own /truth copy.
    #[arg(long, value_name = "arrivals.mcap")]
    pub truth: Option<PathBuf>,
    /// Report directory.
    #[arg(short = 'o', long = "output", value_name = "DIR")]
    pub output: PathBuf,
}

/// Runs `report`.
pub fn run(a: &ReportArgs) -> Result<(), Box<dyn std::error::Error>> {
    crate::offline::report_beacons::remove_old_plots(&a.output)?;
    let r = make_report(&a.input, a.truth.as_deref(), &a.output)?;
    let beacon_plots = crate::offline::report_beacons::beacon_plots(&a.input, &r.dir)?;
    match (r.stats, r.error_over_sigma) {
        (Some(s), Some(q)) => println!(
            "{} fixes ({} invalid): RMS 3-D error {:.6} m, RMS 3-D sigma {:.6} m, ratio {q:.3}; report in {}",
            r.fixes, r.invalid, s.rms_3d_m, s.rms_sigma_3d_m, r.dir.display()
        ),
        _ => println!("{} fixes ({} invalid), no truth; report in {}", r.fixes, r.invalid, r.dir.display()),
    }
    if !beacon_plots.is_empty() {
        println!("beacon range and Doppler plots in {}", r.dir.display());
    }
    Ok(())
}
