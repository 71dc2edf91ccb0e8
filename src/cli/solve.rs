//! `pulsar-nav solve`: an arrivals bag → a fixes bag.

use std::path::PathBuf;

use clap::Args;

use super::progress::{bar, updater};
use crate::offline::solve::{solve_bag, SolveOptions};
use crate::params::{load_params_file, nav_setup, ParamMap, ParamValue, NODE_NAME};
use crate::solver::{Alignment, SolverKind};

/// Options of `solve`. Precedence: these flags, then `--params`, then the
/// parameter defaults (except the alignment, `centred` offline).
#[derive(Debug, Args)]
pub struct SolveArgs {
    /// Input bag with PulseArrival (and SourceSet) messages.
    pub input: PathBuf,
    /// Output bag.
    #[arg(short = 'o', long = "output", value_name = "OUT.mcap")]
    pub output: PathBuf,
    /// Solver (parameter solver.method).
    #[arg(long, value_enum)]
    pub method: Option<SolverKind>,
    /// Full window width, s (solver.window_s).
    #[arg(long, value_name = "W")]
    pub window_s: Option<f64>,
    /// Polynomial degree of the window solver (solver.degree).
    #[arg(long, value_name = "D")]
    pub degree: Option<i64>,
    /// Fix grid spacing on the receiver clock, s (solver.fix_interval_s).
    #[arg(long, value_name = "S")]
    pub fix_interval_s: Option<f64>,
    /// Window alignment (solver.alignment; offline default centred).
    #[arg(long, value_enum)]
    pub alignment: Option<Alignment>,
    /// ROS 2 parameter file (node pulsar_nav); its sources, if any,
    /// replace the bag's SourceSet.
    #[arg(long, value_name = "FILE.yaml")]
    pub params: Option<PathBuf>,
    /// Skip topics of unknown type (with a warning) instead of failing.
    #[arg(long)]
    pub skip_unknown: bool,
}

/// The parameter map `solve` runs with.
pub fn param_map(a: &SolveArgs) -> Result<ParamMap, Box<dyn std::error::Error>> {
    let mut m = ParamMap::new();
    m.insert(
        "solver.alignment".into(),
        ParamValue::String(Alignment::Centred.name().into()),
    );
    if let Some(p) = &a.params {
        m.extend(load_params_file(p, NODE_NAME)?);
    }
    let s = |v: &str| ParamValue::String(v.into());
    if let Some(x) = a.method {
        m.insert("solver.method".into(), s(x.name()));
    }
    if let Some(x) = a.alignment {
        m.insert("solver.alignment".into(), s(x.name()));
    }
    if let Some(x) = a.window_s {
        m.insert("solver.window_s".into(), ParamValue::Double(x));
    }
    if let Some(x) = a.degree {
        m.insert("solver.degree".into(), ParamValue::Integer(x));
    }
    if let Some(x) = a.fix_interval_s {
        m.insert("solver.fix_interval_s".into(), ParamValue::Double(x));
    }
    Ok(m)
}

/// Runs `solve`.
pub fn run(a: &SolveArgs) -> Result<(), Box<dyn std::error::Error>> {
    let setup = nav_setup(&param_map(a)?)?;
    let pb = bar("solving");
    let opts = SolveOptions {
        setup,
        skip_unknown: a.skip_unknown,
    };
    let s = solve_bag(&a.input, &a.output, &opts, &mut updater(&pb))?;
    pb.finish_and_clear();
    for t in &s.skipped_topics {
        eprintln!("warning: skipped topic {t} (unknown type)");
    }
    if s.late > 0 {
        eprintln!(
            "warning: {} arrivals came too late for their fixes and were dropped",
            s.late
        );
    }
    if let Some(why) = &s.first_failure {
        eprintln!(
            "note: {} grid epochs had no fix; the first: {why}",
            s.failed_epochs
        );
    }
    println!(
        "wrote {}: {} fixes ({} invalid) from {} arrivals; coordinates {}",
        a.output.display(),
        s.fixes,
        s.invalid,
        s.arrivals,
        match s.absolute {
            Some(true) => "absolute (pulse numbers)",
            Some(false) => "relative to the first reception",
            None => "undecided",
        }
    );
    Ok(())
}
