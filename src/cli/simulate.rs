//! `pulsar-nav simulate`: a scenario preset → an arrivals bag.

use std::path::PathBuf;

use clap::{Args, ValueEnum};

use super::progress::{bar, updater};
use super::simulate_beacons::run_beacons;
use crate::dd::Dd;
use crate::gravity::{Propagation, PropagationModel, ReceiverSite};
use crate::offline::simulate::{
    default_truth_interval_s, write_simulation, write_streamed, SimBagOptions,
};
use crate::params::propagation::embedded;
use crate::params::{load_params_file, nav_setup, NODE_NAME};
use crate::sim::beacons::BeaconScenario;
use crate::sim::xnav::{sextant_pulsars, SEXTANT_DURATION_S, SEXTANT_VISITS};
use crate::sim::{FaultConfig, Scenario, Schedule};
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
    /// ISS-like orbit (400 km, 51.6°) under the truth dynamics (J2..J4,
    /// drag ±20 %, Sun, Moon) about the ephemeris' Earth, the five X-ray
    /// navigation pulsars, 1 day; needs --schedule.
    #[value(name = "xnav-iss")]
    XnavIss,
    /// The SEXTANT-like data set: xnav-iss with the four SEXTANT pulsars,
    /// 2.2 days, 78 TOAs (33, 30, 13, 2) with σ drawn in [1, 5] µs
    /// (the `sextant` schedule unless --schedule is given).
    #[value(name = "xnav-sextant")]
    XnavSextant,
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

/// `--schedule`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum ScheduleArg {
    /// The sources in turn, one dwell each.
    #[value(name = "round-robin")]
    RoundRobin,
    /// Dwells in proportion to --visits (one count per source).
    Weighted,
    /// SEXTANT's 33, 30, 13, 2 TOAs of its four pulsars, 78 dwells over the
    /// run (dwell = duration / 78 unless --dwell-s is given).
    Sextant,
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
    /// Observe one source at a time: each dwell of --dwell-s gives one TOA
    /// (--toa-per-dwell) with its own σ; replaces the sampling and the noise.
    #[arg(long, value_enum, conflicts_with_all = ["every_pulse", "sample_s", "noise_s"])]
    pub schedule: Option<ScheduleArg>,
    /// Length of one dwell of the schedule, s.
    #[arg(long, value_name = "S")]
    pub dwell_s: Option<f64>,
    /// One time of arrival per dwell (the only mode of --schedule; say it).
    #[arg(long)]
    pub toa_per_dwell: bool,
    /// Dwells per cycle of each source for --schedule weighted, in the
    /// sources' order (e.g. 33,30,13,2).
    #[arg(long, value_delimiter = ',', value_name = "N,N,...")]
    pub visits: Vec<u32>,
    /// Smallest per-observation σ of a schedule, s (σ is drawn uniformly).
    #[arg(long, default_value_t = 1e-6, value_name = "S")]
    pub sigma_min_s: f64,
    /// Largest per-observation σ of a schedule, s.
    #[arg(long, default_value_t = 5e-6, value_name = "S")]
    pub sigma_max_s: f64,
    /// Output bag (.mcap).
    #[arg(short = 'o', long = "output", value_name = "OUT.mcap")]
    pub output: PathBuf,
}

/// The schedule the options ask for (None: the scenario's own sampling).
fn schedule_of(a: &SimulateArgs, duration_s: f64) -> Result<Option<Schedule>, String> {
    let kind = match (a.schedule, a.scenario) {
        (Some(k), _) => k,
        (None, ScenarioName::XnavSextant) => ScheduleArg::Sextant,
        (None, ScenarioName::XnavIss) => {
            return Err("--scenario xnav-iss observes one pulsar at a time: give --schedule round-robin --dwell-s S --toa-per-dwell (or --schedule sextant)".into())
        }
        (None, _) => {
            if a.dwell_s.is_some() || a.toa_per_dwell || !a.visits.is_empty() {
                return Err("--dwell-s, --toa-per-dwell and --visits need --schedule".into());
            }
            return Ok(None);
        }
    };
    if a.schedule.is_some() && !a.toa_per_dwell {
        return Err(
            "--schedule needs --toa-per-dwell: one time of arrival per dwell is the only mode"
                .into(),
        );
    }
    if kind != ScheduleArg::Weighted && !a.visits.is_empty() {
        return Err("--visits is for --schedule weighted only".into());
    }
    let dwell = |a: &SimulateArgs| {
        a.dwell_s
            .ok_or_else(|| "--schedule round-robin and weighted need --dwell-s S".to_string())
    };
    let s = match kind {
        ScheduleArg::RoundRobin => Schedule::round_robin(dwell(a)?),
        ScheduleArg::Weighted => {
            if a.visits.is_empty() {
                return Err(
                    "--schedule weighted needs --visits N,N,... (one count per source)".into(),
                );
            }
            Schedule::weighted(a.visits.clone(), dwell(a)?)
        }
        ScheduleArg::Sextant => Schedule::weighted(
            SEXTANT_VISITS.to_vec(),
            a.dwell_s.unwrap_or(duration_s / 78.0),
        ),
    };
    Ok(Some(s.sigma_range_s(a.sigma_min_s, a.sigma_max_s)))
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
        ScenarioName::XnavIss => {
            let d = a.duration_s.unwrap_or(86_400.0);
            Scenario::xnav_iss(embedded(), origin, d, a.seed)?
        }
        ScenarioName::XnavSextant => {
            let d = a.duration_s.unwrap_or(SEXTANT_DURATION_S);
            let mut sc =
                Scenario::xnav_iss(embedded(), origin, d, a.seed)?.sources(sextant_pulsars());
            sc.name = "xnav-sextant".into();
            sc
        }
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
    let schedule = schedule_of(a, sc.duration_s)?;
    let pb = bar("simulating");
    pb.tick();
    let sim = match &schedule {
        Some(s) => s.simulate(&sc)?,
        None => return write_streamed_bag(a, &sc, &pb),
    };
    write_bag(a, &sim, sc.duration_s, &pb, "sources")
}

/// Simulates and writes a run without a schedule as a stream: bounded
/// memory however long, and the same bag as an in-memory run.
fn write_streamed_bag(
    a: &SimulateArgs,
    sc: &Scenario,
    pb: &indicatif::ProgressBar,
) -> Result<(), Box<dyn std::error::Error>> {
    pb.set_message("simulating and writing the bag");
    let opts = SimBagOptions {
        truth_interval_s: a
            .truth_interval_s
            .unwrap_or_else(|| default_truth_interval_s(sc.duration_s)),
        pulse_numbers: !a.no_pulse_numbers,
        ..SimBagOptions::default()
    };
    let (summary, arrivals, sources) = sc.stream_with(|run| {
        let written = write_streamed(run, &a.output, &opts, &mut updater(pb));
        written.map(|(s, n)| (s, n, run.frame.len()))
    })??;
    pb.finish_and_clear();
    println!(
        "wrote {}: {} arrivals of {} sources, {} messages, {:.1} s of clock",
        a.output.display(),
        arrivals,
        sources,
        summary.message_count,
        (summary.end_ns - summary.start_ns) as f64 * 1e-9
    );
    Ok(())
}

/// Writes a simulation's bag (its truth every `--truth-interval-s`, or the
/// default for its duration) and says what it wrote; `noun` names the
/// sources ("sources", "beacons").
pub(super) fn write_bag(
    a: &SimulateArgs,
    sim: &crate::sim::Simulation,
    duration_s: f64,
    pb: &indicatif::ProgressBar,
    noun: &str,
) -> Result<(), Box<dyn std::error::Error>> {
    pb.set_message("writing the bag");
    let opts = SimBagOptions {
        truth_interval_s: a
            .truth_interval_s
            .unwrap_or_else(|| default_truth_interval_s(duration_s)),
        pulse_numbers: !a.no_pulse_numbers,
        ..SimBagOptions::default()
    };
    let s = write_simulation(sim, &a.output, &opts, &mut updater(pb))?;
    pb.finish_and_clear();
    println!(
        "wrote {}: {} arrivals of {} {noun}, {} messages, {:.1} s of clock",
        a.output.display(),
        sim.arrivals.len(),
        sim.frame.len(),
        s.message_count,
        (s.end_ns - s.start_ns) as f64 * 1e-9
    );
    Ok(())
}
