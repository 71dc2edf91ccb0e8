//! `pulsar-nav simulate`: a scenario preset → an arrivals bag.

use std::path::PathBuf;

use clap::{Args, ValueEnum};

use super::progress::{bar, updater};
use super::simulate_beacons::run_beacons;
use crate::dd::Dd;
use crate::gravity::{Propagation, PropagationModel, ReceiverSite};
use crate::offline::simulate::{default_truth_interval_s, write_simulation, SimBagOptions};
use crate::params::propagation::embedded;
use crate::params::{load_params_file, nav_setup, NODE_NAME};
use crate::sim::beacons::BeaconScenario;
use crate::sim::{FaultConfig, Scenario};
use crate::timescale::Tdb;

/// The presets.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum ScenarioName {
    /// Receiver at rest, paper quartet, 1 ns, every pulse, 60 s.
    Rest,
    /// Parkes on the Earth, paper quartet, 1 µs, every 10 s, 3 days.
    Parkes,
    /// Heliocentric spacecraft, six MSPs, 100 ns, every 10 s, 1 day.
    Helio,
    /// Low Earth orbit, six MSPs, 100 ns, every 1 s, 6000 s.
    Leo,
    /// Heliocentric cruise, six MSPs, J1730-2304's line of sight 5° from
    /// the Sun at mid-run, 100 ns, every 10 s, 1 day (give --gravity sun or
    /// planets for the delay).
    SunPass,
    /// The same orbit with the Earth and the Moon hiding what is behind them.
    #[value(name = "leo-occulted")]
    LeoOcculted,
    /// Parkes, eight MSPs, 20° elevation mask, 1 µs, every 10 s, 24 h.
    #[value(name = "parkes-8msp")]
    Parkes8Msp,
    /// The `leo` orbit about the ephemeris' Earth (with --gravity planets the
    /// Earth's own delay is real), 100 ns, every 1 s, 6000 s.
    #[value(name = "leo-ephem")]
    LeoEphem,
    /// Six beacons in medium Earth orbits, a receiver in low Earth orbit,
    /// 1 kHz, 1 ns, one pulse per beacon per second, one orbit.
    #[value(name = "beacons-leo")]
    BeaconsLeo,
    /// Four beacons in lunar frozen orbits, a receiver in low lunar orbit,
    /// 1 kHz, 1 ns, one pulse per beacon per second, one orbit.
    Lunar,
    /// The lunar beacons, a receiver at the lunar south pole.
    #[value(name = "lunar-surface")]
    LunarSurface,
}

/// `--gravity`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum GravityArg {
    /// Flat spacetime (no delay).
    None,
    /// The Sun's Shapiro delay.
    Sun,
    /// The Sun, Jupiter, Saturn, Venus, Uranus and Neptune.
    Planets,
}

impl GravityArg {
    /// The propagation model.
    pub fn model(self) -> PropagationModel {
        match self {
            GravityArg::None => PropagationModel::Flat,
            GravityArg::Sun => PropagationModel::Sun,
            GravityArg::Planets => PropagationModel::SunPlanets,
        }
    }
}

/// TDB MJD of coordinate time 0 of every simulation (2025-05-19, inside the
/// embedded DE421's 2024-2034).
pub const SIM_TIME_ORIGIN_MJD: i64 = 60800;

/// Options of `simulate` (unset options keep the preset's value).
#[derive(Debug, Args)]
pub struct SimulateArgs {
    /// Scenario preset.
    #[arg(long, value_enum)]
    pub scenario: ScenarioName,
    /// Length of the run, s of coordinate time.
    #[arg(long)]
    pub duration_s: Option<f64>,
    /// Gaussian timing noise per arrival (one sigma), s.
    #[arg(long)]
    pub noise_s: Option<f64>,
    /// Keep every pulse of every source.
    #[arg(long, conflicts_with = "sample_s")]
    pub every_pulse: bool,
    /// Keep one pulse per source every S seconds.
    #[arg(long, value_name = "S")]
    pub sample_s: Option<f64>,
    /// Take the sources from a parameter file (`sources.*`).
    #[arg(long, value_name = "FILE.yaml")]
    pub params: Option<PathBuf>,
    /// Probability that a pulse is lost.
    #[arg(long, default_value_t = 0.0, value_name = "P")]
    pub dropout: f64,
    /// Probability that a pulse is an outlier.
    #[arg(long, default_value_t = 0.0, value_name = "P")]
    pub outlier_prob: f64,
    /// Size of an outlier's offset, s.
    #[arg(long, default_value_t = 1e-3, value_name = "S")]
    pub outlier_s: f64,
    /// Rate of spurious pulses over all sources, per second.
    #[arg(long, default_value_t = 0.0, value_name = "R")]
    pub spurious_hz: f64,
    /// Hide sources below this elevation, degrees (ground presets only).
    #[arg(long, value_name = "DEG")]
    pub elevation_mask_deg: Option<f64>,
    /// Hide sources closer than this to the Sun, degrees (X-ray instruments).
    #[arg(long, value_name = "DEG")]
    pub sun_avoidance_deg: Option<f64>,
    /// Seed of every random draw.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Write arrivals without pulse numbers (the tracker then counts, and
    /// fixes are relative to the first reception).
    #[arg(long)]
    pub no_pulse_numbers: bool,
    /// Spacing of the truth samples, s of receiver clock (default: 0.1 s, or
    /// the smallest of 0.2, 0.5, 1, 2, 5, 10 s that keeps the run to 100 000
    /// samples).
    #[arg(long, value_name = "S")]
    pub truth_interval_s: Option<f64>,
    /// Gravitational delay the simulated pulses carry (embedded DE421, t = 0
    /// at TDB MJD 60800); recorded in the SourceSet, so that `solve` and the
    /// node apply it.
    #[arg(long, value_enum, default_value_t = GravityArg::None)]
    pub gravity: GravityArg,
    /// Output bag (.mcap).
    #[arg(short = 'o', long = "output", value_name = "OUT.mcap")]
    pub output: PathBuf,
}

/// Runs `simulate`.
pub fn run(a: &SimulateArgs) -> Result<(), Box<dyn std::error::Error>> {
    if a.gravity != GravityArg::None && a.no_pulse_numbers {
        return Err("--gravity needs pulse numbers (the delay is evaluated at absolute events); drop --no-pulse-numbers".into());
    }
    let origin = Tdb::from_mjd(SIM_TIME_ORIGIN_MJD, Dd::ZERO);
    let gravity = Propagation::new(a.gravity.model(), embedded(), origin, ReceiverSite::Auto);
    let mut sc = match a.scenario {
        ScenarioName::Rest => Scenario::rest(),
        ScenarioName::Parkes => Scenario::parkes(),
        ScenarioName::Helio => Scenario::helio(),
        ScenarioName::Leo => Scenario::leo(),
        ScenarioName::SunPass => Scenario::sun_pass(gravity.clone())?,
        ScenarioName::LeoOcculted => Scenario::leo_occulted(),
        ScenarioName::Parkes8Msp => Scenario::parkes8(),
        ScenarioName::LeoEphem => Scenario::leo_ephemeris(gravity.clone())?,
        ScenarioName::BeaconsLeo => return run_beacons(a, BeaconScenario::beacons_leo()?),
        ScenarioName::Lunar => return run_beacons(a, BeaconScenario::lunar(false)?),
        ScenarioName::LunarSurface => return run_beacons(a, BeaconScenario::lunar(true)?),
    };
    if a.gravity != GravityArg::None {
        sc = sc.gravity(gravity);
    }
    if let Some(m) = a.elevation_mask_deg {
        sc = sc.elevation_mask_deg(m);
    }
    if let Some(s) = a.sun_avoidance_deg {
        sc = sc.sun_avoidance_deg(s);
    }
    if let Some(d) = a.duration_s {
        sc = sc.duration_s(d);
    }
    if let Some(n) = a.noise_s {
        sc = sc.noise_s(n);
    }
    if a.every_pulse {
        sc = sc.every_pulse();
    }
    if let Some(s) = a.sample_s {
        sc = sc.every_s(s);
    }
    if let Some(p) = &a.params {
        let setup = nav_setup(&load_params_file(p, NODE_NAME)?)?;
        if setup.sources.is_empty() {
            return Err(format!(
                "{}: no sources.* parameters; it cannot replace the sources",
                p.display()
            )
            .into());
        }
        sc = sc.sources(setup.sources);
    }
    sc = sc
        .faults(FaultConfig {
            dropout_prob: a.dropout,
            outlier_prob: a.outlier_prob,
            outlier_s: a.outlier_s,
            spurious_rate_hz: a.spurious_hz,
        })
        .seed(a.seed);
    let pb = bar("simulating");
    pb.tick();
    let sim = sc.build()?;
    pb.set_message("writing the bag");
    let opts = SimBagOptions {
        truth_interval_s: a
            .truth_interval_s
            .unwrap_or_else(|| default_truth_interval_s(sc.duration_s)),
        pulse_numbers: !a.no_pulse_numbers,
        ..SimBagOptions::default()
    };
    let s = write_simulation(&sim, &a.output, &opts, &mut updater(&pb))?;
    pb.finish_and_clear();
    println!(
        "wrote {}: {} arrivals of {} sources, {} messages, {:.1} s of clock",
        a.output.display(),
        sim.arrivals.len(),
        sim.frame.len(),
        s.message_count,
        (s.end_ns - s.start_ns) as f64 * 1e-9
    );
    Ok(())
}
