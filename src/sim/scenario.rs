//! Scenario presets and the builder that runs a simulation.
//!
//! A [`Scenario`] is plain data (sources, world-line, clock, sampling,
//! noise, faults, duration, seed); [`Scenario::build`] turns it into a
//! [`Simulation`]: the null frame, the arrivals in reception order, the
//! truth and the fault log. Building is deterministic for a given seed.

use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};

use nalgebra::Vector3;

use crate::arrival::Arrival;
use crate::dd::Dd;
use crate::frame::NullFrame;
use crate::source::{paper_quartet, six_msp_set, Source};
use crate::time::ClockTime;

use super::clock::ClockModel;
use super::faults::{corrupt, spurious_times, FaultConfig, FaultLog, NoiseSettings, Pending};
use super::kepler::{KeplerElements, KeplerOrbit};
use super::observatory::{EarthOrbiter, Observatory};
use super::proper_time::ProperTime;
use super::receptions::{every_pulse, sampled, Beam, Reception};
use super::truth::Truth;
use super::worldline::{AtRest, WorldLine};
use super::SimError;

/// Longest run accepted, s (400 days).
pub const MAX_DURATION_S: f64 = 400.0 * 86_400.0;
/// Most receptions one run may generate (memory guard, ~5 GB).
pub const MAX_RECEPTIONS: u64 = 50_000_000;

/// One source's receptions, tagged with its index.
type PerSource = (usize, Result<Vec<Pending>, SimError>);

/// Which pulses are kept.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Sampling {
    /// Every pulse of every source.
    EveryPulse,
    /// For each source, the first pulse at or after each instant i·interval
    /// of coordinate time (like tempo2 `fake` and the PINT sample data).
    Every {
        /// The grid spacing, s.
        interval_s: f64,
    },
}

/// Everything that defines a run. Fields are public; the chainable setters
/// are for convenience. Nothing is checked until [`Scenario::build`].
#[derive(Clone, Debug)]
pub struct Scenario {
    /// Preset name, for logs.
    pub name: String,
    /// The sources (they define the null frame; at least four).
    pub sources: Vec<Source>,
    /// The receiver's world-line.
    pub worldline: Arc<dyn WorldLine>,
    /// The receiver clock.
    pub clock: ClockModel,
    /// Which pulses are kept.
    pub sampling: Sampling,
    /// Gaussian timing noise per arrival, one sigma, s.
    pub noise_s: f64,
    /// Injected faults.
    pub faults: FaultConfig,
    /// Length of the run in coordinate time, s.
    pub duration_s: f64,
    /// Seed of all random draws.
    pub seed: u64,
    /// Proper-time knot spacing, s.
    pub knot_s: f64,
}

/// The result of a run.
#[derive(Clone, Debug)]
pub struct Simulation {
    /// The preset name.
    pub name: String,
    /// The null frame of the sources (arrivals refer to it by index).
    pub frame: NullFrame,
    /// The arrivals, ordered by their noiseless clock reading (reading noise
    /// may reorder arrivals of different sources by a few sigma).
    pub arrivals: Vec<Arrival>,
    /// The ground truth.
    pub truth: Truth,
    /// What was corrupted.
    pub faults: FaultLog,
}

impl Scenario {
    fn base(name: &str, sources: Vec<Source>, wl: Arc<dyn WorldLine>) -> Scenario {
        Scenario {
            name: name.to_string(),
            sources,
            worldline: wl,
            clock: ClockModel::PERFECT,
            sampling: Sampling::EveryPulse,
            noise_s: 0.0,
            faults: FaultConfig::NONE,
            duration_s: 60.0,
            seed: 1,
            knot_s: 60.0,
        }
    }

    /// The paper's calibration run: its four pulsars, a receiver at rest at
    /// the origin, 1 ns noise, every pulse, 60 s.
    pub fn rest() -> Scenario {
        let wl = AtRest::new(Vector3::zeros()).expect("origin is valid");
        Scenario::base("rest", paper_quartet(), Arc::new(wl)).noise_s(1e-9)
    }

    /// The paper's Earth run: its four pulsars seen from Parkes on the
    /// rotating, orbiting Earth, 1 µs noise, one pulse per source every 10 s,
    /// 3 days (~26 000 pulses per pulsar).
    pub fn parkes() -> Scenario {
        Scenario::base("parkes", paper_quartet(), Arc::new(Observatory::parkes()))
            .noise_s(1e-6)
            .every_s(10.0)
            .duration_s(3.0 * 86_400.0)
    }

    /// A spacecraft on a heliocentric ellipse (a = 1.5 AU, e = 0.1, i = 5°),
    /// six millisecond pulsars (PDOP 1.4), 100 ns noise, every 10 s, 1 day.
    pub fn helio() -> Scenario {
        let wl = KeplerOrbit::new(KeplerElements::helio_spacecraft()).expect("preset is valid");
        Scenario::base("helio", six_msp_set(), Arc::new(wl))
            .noise_s(1e-7)
            .every_s(10.0)
            .duration_s(86_400.0)
    }

    /// A satellite in an ISS-like low Earth orbit, six pulsars, 100 ns noise,
    /// every second, 6000 s (about one orbit).
    pub fn leo() -> Scenario {
        Scenario::base("leo", six_msp_set(), Arc::new(EarthOrbiter::leo()))
            .noise_s(1e-7)
            .every_s(1.0)
            .duration_s(6000.0)
    }

    /// Sets the run length, s.
    pub fn duration_s(mut self, d: f64) -> Self {
        self.duration_s = d;
        self
    }

    /// Sets the Gaussian timing noise, s (0 for exact arrivals).
    pub fn noise_s(mut self, sigma: f64) -> Self {
        self.noise_s = sigma;
        self
    }

    /// Keeps every pulse.
    pub fn every_pulse(mut self) -> Self {
        self.sampling = Sampling::EveryPulse;
        self
    }

    /// Keeps one pulse per source every `interval` seconds.
    pub fn every_s(mut self, interval: f64) -> Self {
        self.sampling = Sampling::Every {
            interval_s: interval,
        };
        self
    }

    /// Replaces the sources.
    pub fn sources(mut self, sources: Vec<Source>) -> Self {
        self.sources = sources;
        self
    }

    /// Replaces the world-line.
    pub fn worldline(mut self, wl: impl WorldLine + 'static) -> Self {
        self.worldline = Arc::new(wl);
        self
    }

    /// Replaces the clock model.
    pub fn clock(mut self, clock: ClockModel) -> Self {
        self.clock = clock;
        self
    }

    /// Replaces the fault settings.
    pub fn faults(mut self, faults: FaultConfig) -> Self {
        self.faults = faults;
        self
    }

    /// Sets the seed.
    pub fn seed(mut self, seed: u64) -> Self {
        self.seed = seed;
        self
    }

    /// Sets the proper-time knot spacing, s.
    pub fn knot_s(mut self, knot: f64) -> Self {
        self.knot_s = knot;
        self
    }

    fn validate(&self) -> Result<(), SimError> {
        if !(self.duration_s.is_finite()
            && self.duration_s > 0.0
            && self.duration_s <= MAX_DURATION_S)
        {
            return Err(SimError::BadParameter {
                name: "duration",
                value: self.duration_s,
                why: "must be in (0, 400 days] seconds",
            });
        }
        if !(self.noise_s.is_finite() && (0.0..=1.0).contains(&self.noise_s)) {
            return Err(SimError::BadParameter {
                name: "timing noise",
                value: self.noise_s,
                why: "must be a sigma in [0, 1] s",
            });
        }
        if let Sampling::Every { interval_s } = self.sampling {
            if !(interval_s.is_finite() && interval_s > 0.0) {
                return Err(SimError::BadParameter {
                    name: "sampling interval",
                    value: interval_s,
                    why: "must be a positive number of seconds",
                });
            }
        }
        self.clock.validate()?;
        if self.clock.white_noise_s > 1.0 {
            return Err(SimError::BadParameter {
                name: "clock white noise",
                value: self.clock.white_noise_s,
                why: "must be at most 1 s",
            });
        }
        self.faults.validate()
    }

    /// Upper estimate of the number of receptions.
    fn estimate(&self) -> u64 {
        let per_source = |s: &Source| match self.sampling {
            // Doppler shifts are < 1e-3 for anything this simulator models.
            Sampling::EveryPulse => self.duration_s / s.period_s() * 1.001 + 2.0,
            Sampling::Every { interval_s } => (self.duration_s / interval_s).ceil() + 1.0,
        };
        let n: f64 = self.sources.iter().map(per_source).sum::<f64>()
            + self.faults.spurious_rate_hz * self.duration_s * 1.1
            + 10.0;
        if n.is_finite() && n < u64::MAX as f64 {
            n as u64
        } else {
            u64::MAX
        }
    }

    /// Runs the simulation.
    pub fn build(&self) -> Result<Simulation, SimError> {
        self.validate()?;
        let frame = NullFrame::new(self.sources.clone())?;
        let estimated = self.estimate();
        if estimated > MAX_RECEPTIONS {
            return Err(SimError::TooManyReceptions {
                estimated,
                limit: MAX_RECEPTIONS,
            });
        }
        let wl: &dyn WorldLine = &*self.worldline;
        let proper = ProperTime::new(wl, self.duration_s + 1.0, self.knot_s)?;

        let pending = self.receptions(wl, &proper)?;
        let mut pending = pending;
        for (t, source) in spurious_times(&self.faults, self.duration_s, frame.len(), self.seed) {
            let t = Dd::from_f64(t);
            pending.push(Pending {
                true_clock: self.reading(&proper, t)?,
                t_s: t,
                source,
                pulse: None,
            });
        }
        pending.sort_unstable_by_key(|p| (p.true_clock, p.source, p.pulse));

        let noise = NoiseSettings {
            timing_sigma_s: self.noise_s,
            clock_sigma_s: self.clock.white_noise_s,
            seed: self.seed,
        };
        let (arrivals, times, faults) = corrupt(&pending, &self.faults, &noise);
        drop(pending);
        Ok(Simulation {
            name: self.name.clone(),
            frame,
            arrivals,
            truth: Truth::new(self.worldline.clone(), proper, self.clock, times),
            faults,
        })
    }

    /// The noiseless clock reading at coordinate time t.
    fn reading(&self, proper: &ProperTime, t: Dd) -> Result<ClockTime, SimError> {
        Ok(ClockTime::from_seconds_dd(
            self.clock.reading_s(proper.tau_s(t)?),
        )?)
    }

    /// All noiseless receptions, solved per source on up to as many threads
    /// as there are cores.
    fn receptions(
        &self,
        wl: &dyn WorldLine,
        proper: &ProperTime,
    ) -> Result<Vec<Pending>, SimError> {
        let n = self.sources.len();
        let threads = std::thread::available_parallelism()
            .map(|p| p.get())
            .unwrap_or(1)
            .clamp(1, n.max(1));
        let next = AtomicUsize::new(0);
        let results: Mutex<Vec<PerSource>> = Mutex::new(Vec::new());
        std::thread::scope(|scope| {
            for _ in 0..threads {
                scope.spawn(|| loop {
                    let i = next.fetch_add(1, Ordering::Relaxed);
                    if i >= n {
                        break;
                    }
                    let r = self.one_source(wl, proper, i);
                    if let Ok(mut g) = results.lock() {
                        g.push((i, r));
                    }
                });
            }
        });
        let mut results = results.into_inner().unwrap_or_default();
        results.sort_by_key(|(i, _)| *i);
        let mut all = Vec::new();
        for (_, r) in results {
            all.extend(r?);
        }
        Ok(all)
    }

    fn one_source(
        &self,
        wl: &dyn WorldLine,
        proper: &ProperTime,
        i: usize,
    ) -> Result<Vec<Pending>, SimError> {
        let beam = Beam::of(&self.sources[i]);
        let mut rec: Vec<Reception> = Vec::new();
        match self.sampling {
            Sampling::EveryPulse => every_pulse(wl, &beam, i, self.duration_s, &mut rec)?,
            Sampling::Every { interval_s } => {
                sampled(wl, &beam, i, self.duration_s, interval_s, &mut rec)?
            }
        }
        rec.iter()
            .map(|r| {
                Ok(Pending {
                    true_clock: self.reading(proper, r.t_s)?,
                    t_s: r.t_s,
                    source: i as u32,
                    pulse: Some(r.pulse),
                })
            })
            .collect()
    }
}
