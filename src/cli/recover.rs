//! `pulsar-nav recover X.mcap.partial -o X.mcap`: a killed recorder's (or
//! damaged) bag → a finished one.

use std::path::PathBuf;

use clap::Args;

use crate::offline::recover::recover_bag;

/// Options of `recover`.
#[derive(Debug, Args)]
pub struct RecoverArgs {
    /// The unfinished or damaged bag (e.g. `X.mcap.partial` of a killed `record`).
    pub input: PathBuf,
    /// The finished bag to write.
    #[arg(short, long)]
    pub output: PathBuf,
}

/// Runs `recover`.
pub fn run(a: &RecoverArgs) -> Result<(), Box<dyn std::error::Error>> {
    let s = recover_bag(&a.input, &a.output)?;
    if s.was_finished {
        eprintln!(
            "warning: {} was already finished; copied it",
            a.input.display()
        );
    }
    if let Some(why) = &s.stopped {
        eprintln!(
            "warning: reading stopped {why}; the last {} bytes were not recovered",
            s.lost_bytes
        );
    }
    println!(
        "wrote {}: {} messages ({} s of log time)",
        a.output.display(),
        s.bag.message_count,
        (s.bag.end_ns.saturating_sub(s.bag.start_ns)) as f64 * 1e-9
    );
    for (t, ty, n) in &s.bag.topics {
        println!("  {t} ({ty}): {n}");
    }
    Ok(())
}
