//! `pulsar-nav export`: a fixes bag → CSV.

use std::path::PathBuf;

use clap::Args;

use crate::offline::export::export_csv;

/// Options of `export`.
#[derive(Debug, Args)]
pub struct ExportArgs {
    /// A fixes bag (the output of `solve`).
    pub input: PathBuf,
    /// The CSV file to write.
    #[arg(long, value_name = "OUT.csv")]
    pub csv: PathBuf,
}

/// Runs `export`.
pub fn run(a: &ExportArgs) -> Result<(), Box<dyn std::error::Error>> {
    let n = export_csv(&a.input, &a.csv)?;
    println!("wrote {}: {n} fixes", a.csv.display());
    Ok(())
}
