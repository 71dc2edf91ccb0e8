//! `pulsar-nav solve`: an arrivals bag → a fixes bag.

use std::path::PathBuf;

use clap::Args;

use super::progress::{bar, updater};
use crate::offline::solve::{solve_bag, SolveOptions};
use crate::params::{load_params_file, nav_setup, ParamMap, ParamValue, NODE_NAME};
use crate::solver::{Alignment, SolverKind};

/// Options of `solve`. Precedence: these flags, then the `--params` files
/// (the last one first), then the parameter defaults (except the alignment, `centred` offline).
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
    /// replace the bag's SourceSet. May be given more than once: later
    /// files override earlier ones parameter by parameter (a mission file,
    /// then a per-run initial state).
    #[arg(long, value_name = "FILE.yaml")]
    pub params: Vec<PathBuf>,
    /// Skip topics of unknown type (with a warning) instead of failing.
    #[arg(long)]
    pub skip_unknown: bool,
    /// Gravitational light delay (propagation.model): the data's declared
    /// model unless given; anything else overrides it, and the fixes say so.
    #[arg(long, value_name = "MODEL", value_parser = ["declared", "flat", "sun", "planets"])]
    pub propagation: Option<String>,
    /// SPK kernels for the delay (ephemeris.files; default: the embedded
    /// DE421, 2024-2034).
    #[arg(long, value_name = "FILE", num_args = 1..)]
    pub ephemeris: Vec<PathBuf>,
}

/// The parameter map `solve` runs with.
pub fn param_map(a: &SolveArgs) -> Result<ParamMap, Box<dyn std::error::Error>> {
    let mut m = ParamMap::new();
    m.insert(
        "solver.alignment".into(),
        ParamValue::String(Alignment::Centred.name().into()),
    );
    for p in &a.params {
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
    if let Some(x) = &a.propagation {
        m.insert("propagation.model".into(), s(x));
    }
    if !a.ephemeris.is_empty() {
        m.insert("ephemeris.files".into(), ephemeris_param(&a.ephemeris));
    }
    Ok(m)
}

/// `--ephemeris FILE...` as the value of `ephemeris.files`.
pub fn ephemeris_param(files: &[PathBuf]) -> ParamValue {
    ParamValue::StringArray(files.iter().map(|p| p.display().to_string()).collect())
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
    if let Some(o) = &s.propagation_override {
        eprintln!("note: propagation model overridden: {o}");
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

#[cfg(test)]
mod params_tests {
    use super::*;
    use clap::Parser;

    #[derive(Parser)]
    struct Cli {
        #[command(flatten)]
        solve: SolveArgs,
    }

    fn write(name: &str, text: &str) -> PathBuf {
        let dir = std::env::temp_dir().join(format!("pulsar-nav-params-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join(name);
        std::fs::write(&p, text).unwrap();
        p
    }

    #[test]
    fn params_given_twice_later_files_override_earlier_ones() {
        let mission = write(
            "mission.yaml",
            "pulsar_nav:\n  ros__parameters:\n    solver:\n      method: filter\n      fix_interval_s: 60.0\n    filter:\n      process_model: orbit\n      initial:\n        clock_s: 0.0\n        time_s: 0.0\n        position_m: [1.0, 2.0, 3.0]\n        velocity_mps: [0.0, 0.0, 0.0]\n",
        );
        let run = write(
            "run.yaml",
            "pulsar_nav:\n  ros__parameters:\n    filter:\n      initial:\n        time_s: 5.0\n        position_m: [4.0e10, 5.0, 6.0]\n        sigma_position_m: 5.0e4\n",
        );
        let cli = Cli::try_parse_from([
            "solve",
            "in.mcap",
            "-o",
            "out.mcap",
            "--params",
            mission.to_str().unwrap(),
            "--params",
            run.to_str().unwrap(),
        ])
        .unwrap();
        assert_eq!(cli.solve.params.len(), 2);
        let setup = nav_setup(&param_map(&cli.solve).unwrap()).unwrap();
        let crate::engine::Method::Filter(f) = setup.cfg.method else {
            panic!("{:?}", setup.cfg.method);
        };
        assert_eq!(f.process_model, crate::filter::ProcessModel::Orbit);
        assert_eq!(f.initial.time_s, 5.0);
        assert_eq!(f.initial.position_m, [4.0e10, 5.0, 6.0]);
        assert_eq!(f.initial.sigma_position_m, 5.0e4);
        assert_eq!(setup.cfg.fix_interval_s, 60.0);
        // The other order: the mission file's values win.
        let cli = Cli::try_parse_from([
            "solve",
            "in.mcap",
            "-o",
            "out.mcap",
            "--params",
            run.to_str().unwrap(),
            "--params",
            mission.to_str().unwrap(),
        ])
        .unwrap();
        let setup = nav_setup(&param_map(&cli.solve).unwrap()).unwrap();
        let crate::engine::Method::Filter(f) = setup.cfg.method else {
            panic!("not the filter");
        };
        assert_eq!(f.initial.position_m, [1.0, 2.0, 3.0]);
        assert_eq!(f.initial.sigma_position_m, 5.0e4);
    }
}
