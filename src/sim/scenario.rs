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
use crate::gravity::Propagation;
use crate::source::{paper_quartet, six_msp_set, Source};
use crate::time::ClockTime;

use super::clock::{clock_time_of, ClockModel};
use super::faults::{corrupt, FaultConfig, FaultLog, NoiseSettings, Pending, SpuriousTimes};
use super::kepler::{KeplerElements, KeplerOrbit};
use super::observatory::{EarthOrbiter, Observatory};
use super::proper_time::ProperTime;
use super::receptions::{every_pulse, sampled, Beam, Reception};
use super::truth::Truth;
use super::visibility::{Platform, Visibility};
use super::worldline::{AtRest, WorldLine};
use super::SimError;

/// Longest run accepted, s (400 days).
pub const MAX_DURATION_S: f64 = 400.0 * 86_400.0;
/// Most receptions one run held in memory may generate (memory guard,
/// ~5 GB); longer runs are streamed ([`super::stream`]).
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
    /// The gravitational delay the pulses carry and the TDB of t = 0
    /// (flat by default; [`super::receptions`]).
    pub gravity: Propagation,
    /// Which sources the receiver can see (hidden ones send no arrivals).
    pub visibility: Visibility,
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
    /// The gravitational delay the pulses carry (the scenario's).
    pub gravity: Propagation,
}

impl Scenario {
    pub(super) fn base(name: &str, sources: Vec<Source>, wl: Arc<dyn WorldLine>) -> Scenario {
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
            gravity: Propagation::flat(),
            visibility: Visibility::ALWAYS,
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
        let site = Observatory::parkes();
        let mut sc = Scenario::base("parkes", paper_quartet(), Arc::new(site))
            .noise_s(1e-6)
            .every_s(10.0)
            .duration_s(3.0 * 86_400.0);
        sc.visibility.platform = Platform::observatory(&site);
        sc
    }

    /// The paper's remark (section 3.2) made concrete: Parkes over 24 h with
    /// eight millisecond pulsars ([`parkes_8msp_set`]) and a 20° elevation
    /// mask, 1 µs noise, one pulse per source every 10 s.
    pub fn parkes8() -> Scenario {
        let mut sc = Scenario::parkes()
            .sources(parkes_8msp_set())
            .duration_s(86_400.0)
            .elevation_mask_deg(20.0);
        sc.name = "parkes-8msp".to_string();
        sc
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

    /// [`Scenario::leo`] with the Earth and the Moon opaque: sources behind
    /// them send nothing (`leo` itself keeps a transparent Earth, which the
    /// accuracy tests rely on).
    pub fn leo_occulted() -> Scenario {
        let mut sc = Scenario::leo();
        sc.name = "leo-occulted".to_string();
        sc.visibility.platform = Platform::EarthOrbit(Box::new(EarthOrbiter::leo()));
        sc
    }

    /// Hides sources below `mask` degrees of elevation (ground receivers).
    pub fn elevation_mask_deg(mut self, mask: f64) -> Self {
        self.visibility.elevation_mask_deg = Some(mask);
        self
    }

    /// Hides sources within `angle` degrees of the Sun.
    pub fn sun_avoidance_deg(mut self, angle: f64) -> Self {
        self.visibility.sun_avoidance_deg = Some(angle);
        self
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
    /// The visibility platform no longer applies and is reset to free space.
    pub fn worldline(mut self, wl: impl WorldLine + 'static) -> Self {
        self.worldline = Arc::new(wl);
        self.visibility.platform = Platform::Free;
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

    /// Sets the gravitational delay of the pulses (and the TDB of t = 0).
    pub fn gravity(mut self, gravity: Propagation) -> Self {
        self.gravity = gravity;
        self
    }

    /// Sets the proper-time knot spacing, s.
    pub fn knot_s(mut self, knot: f64) -> Self {
        self.knot_s = knot;
        self
    }

    pub(crate) fn validate(&self) -> Result<(), SimError> {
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
        self.visibility.validate()?;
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
    pub(super) fn estimate(&self) -> u64 {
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

    /// What every run starts from: the checked sources' frame and the
    /// proper time along the world-line; a run estimated at more than
    /// `limit` receptions is refused.
    pub(super) fn prepare(&self, limit: u64) -> Result<(NullFrame, ProperTime), SimError> {
        self.validate()?;
        let frame = NullFrame::new(self.sources.clone())?;
        let estimated = self.estimate();
        if estimated > limit {
            return Err(SimError::TooManyReceptions { estimated, limit });
        }
        let proper = ProperTime::new(&*self.worldline, self.duration_s + 1.0, self.knot_s)?;
        Ok((frame, proper))
    }

    /// The run's spurious pulses in time order, drawn as they are taken.
    pub(super) fn spurious<'a>(
        &'a self,
        proper: &'a ProperTime,
    ) -> impl Iterator<Item = Result<Pending, SimError>> + 'a {
        SpuriousTimes::new(&self.faults, self.duration_s, self.sources.len(), self.seed).map(
            move |(t, source)| {
                let t = Dd::from_f64(t);
                Ok(Pending {
                    true_clock: self.reading(proper, t)?,
                    t_s: t,
                    source,
                    pulse: None,
                })
            },
        )
    }

    /// The run's reading noise.
    pub(super) fn noise(&self) -> NoiseSettings {
        NoiseSettings {
            timing_sigma_s: self.noise_s,
            clock_sigma_s: self.clock.white_noise_s,
            seed: self.seed,
        }
    }

    /// Runs the simulation.
    pub fn build(&self) -> Result<Simulation, SimError> {
        let (frame, proper) = self.prepare(MAX_RECEPTIONS)?;
        let wl: &dyn WorldLine = &*self.worldline;
        let mut lists = self.receptions(wl, &proper)?;
        for l in lists.iter_mut() {
            l.retain(|p| self.is_visible(wl, p));
        }
        lists.push(self.spurious(&proper).collect::<Result<Vec<_>, _>>()?);
        let pending = merge(lists);

        let (arrivals, times, faults) = corrupt(&pending, &self.faults, &self.noise());
        drop(pending);
        Ok(Simulation {
            name: self.name.clone(),
            frame,
            arrivals,
            truth: Truth::new(self.worldline.clone(), proper, self.clock, times),
            faults,
            gravity: self.gravity.clone(),
        })
    }

    /// Whether the reception `p` can be seen (hidden sources send nothing).
    pub(super) fn is_visible(&self, wl: &dyn WorldLine, p: &Pending) -> bool {
        let nhat = self.sources[p.source as usize].nhat();
        self.visibility.hidden(&nhat, &wl.state(p.t_s)).is_none()
    }

    /// The noiseless clock reading at coordinate time t.
    pub(super) fn reading(&self, proper: &ProperTime, t: Dd) -> Result<ClockTime, SimError> {
        clock_time_of(self.clock.reading_s(proper.tau_s(t)?))
    }

    /// All noiseless receptions, one list per source, solved on up to as
    /// many threads as there are cores.
    fn receptions(
        &self,
        wl: &dyn WorldLine,
        proper: &ProperTime,
    ) -> Result<Vec<Vec<Pending>>, SimError> {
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
        results.into_iter().map(|(_, r)| r).collect()
    }

    fn one_source(
        &self,
        wl: &dyn WorldLine,
        proper: &ProperTime,
        i: usize,
    ) -> Result<Vec<Pending>, SimError> {
        let src = &self.sources[i];
        let beam = Beam::of(src);
        let expected = match self.sampling {
            Sampling::EveryPulse => self.duration_s / src.period_s() * 1.001 + 2.0,
            Sampling::Every { interval_s } => (self.duration_s / interval_s).ceil() + 1.0,
        };
        let mut out = Vec::with_capacity(expected.min(MAX_RECEPTIONS as f64) as usize);
        let mut sink = |r: Reception| {
            out.push(Pending {
                true_clock: self.reading(proper, r.t_s)?,
                t_s: r.t_s,
                source: i as u32,
                pulse: Some(r.pulse),
            });
            Ok(())
        };
        self.solve_source(wl, &beam, i, &mut sink)?;
        Ok(out)
    }

    /// Solves source `i`'s receptions in time order, as the run samples
    /// them, into `sink`.
    pub(super) fn solve_source(
        &self,
        wl: &dyn WorldLine,
        beam: &Beam,
        i: usize,
        sink: &mut impl FnMut(Reception) -> Result<(), SimError>,
    ) -> Result<(), SimError> {
        match self.sampling {
            Sampling::EveryPulse => every_pulse(wl, beam, &self.gravity, i, self.duration_s, sink),
            Sampling::Every { interval_s } => sampled(
                wl,
                beam,
                &self.gravity,
                i,
                self.duration_s,
                interval_s,
                sink,
            ),
        }
    }
}

/// The six pulsars of [`six_msp_set`] plus J1017-7156 and J0711-6830, two
/// far-southern millisecond pulsars that stay up over Parkes for most of
/// the day (of the catalogue pairs tried, they give the most minutes with
/// four or more pulsars above 20°: about 15 h of 24). Positions (J2000 RA/Dec) and periods from the
/// ATNF Pulsar Catalogue (Manchester et al. 2005; periods checked against
/// a psrcat v2.8.1 snapshot: J1017-7156 P0 = 2.338514 ms, J0711-6830
/// P0 = 5.490969 ms).
pub fn parkes_8msp_set() -> Vec<Source> {
    let ra = |h: f64, m: f64, s: f64| (h + m / 60.0 + s / 3600.0) * 15.0;
    let dec = |d: f64, m: f64, s: f64| -(d + m / 60.0 + s / 3600.0);
    let mut v = six_msp_set();
    for (name, p, ra_deg, dec_deg) in [
        (
            "J1017-7156",
            2.338_514e-3,
            ra(10.0, 17.0, 51.32),
            dec(71.0, 56.0, 41.6),
        ),
        (
            "J0711-6830",
            5.490_969e-3,
            ra(7.0, 11.0, 54.19),
            dec(68.0, 30.0, 47.4),
        ),
    ] {
        v.push(
            Source::with_period(
                name,
                p,
                crate::source::Direction::radec_deg(ra_deg, dec_deg),
            )
            .expect("catalogue values are valid"),
        );
    }
    v
}

/// Merges lists into one ordered by (reading, source, pulse). Each list is
/// already in reception order (t increases with k, readings with t), so
/// this is a linear k-way merge rather than a sort of millions of records.
fn merge(mut lists: Vec<Vec<Pending>>) -> Vec<Pending> {
    type Key = (ClockTime, u32, Option<i64>);
    let key = |p: &Pending| -> Key { (p.true_clock, p.source, p.pulse) };
    for l in lists.iter_mut() {
        if !l.is_sorted_by_key(key) {
            l.sort_unstable_by_key(key);
        }
    }
    let total = lists.iter().map(Vec::len).sum();
    let mut out = Vec::with_capacity(total);
    let mut at = vec![0usize; lists.len()];
    loop {
        let mut best: Option<(usize, Key)> = None;
        for (l, list) in lists.iter().enumerate() {
            if let Some(p) = list.get(at[l]) {
                let k = key(p);
                if best.is_none_or(|(_, b)| k < b) {
                    best = Some((l, k));
                }
            }
        }
        let Some((l, _)) = best else {
            return out;
        };
        out.push(lists[l][at[l]]);
        at[l] += 1;
        if at[l] == lists[l].len() {
            lists[l] = Vec::new();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::faults::FaultKind;
    use crate::sim::worldline::Uniform;
    use crate::source::{SourceId, C_M_PER_S};

    /// The noise actually applied to arrival i: reading minus the noiseless
    /// reading at its true reception time.
    fn noise_of(sim: &Simulation, i: usize) -> f64 {
        let t = sim.truth.arrival_t_s(i).unwrap();
        let clean = sim.truth.clock_at_t(t).unwrap();
        (sim.arrivals[i].clock - clean).seconds_f64()
    }

    #[test]
    fn every_s_gives_one_arrival_per_source_per_interval() {
        for sc in [Scenario::parkes(), Scenario::helio(), Scenario::leo()] {
            let sim = sc.clone().duration_s(600.0).every_s(10.0).build().unwrap();
            let n = sim.frame.len();
            assert_eq!(sim.arrivals.len(), 60 * n, "{}", sc.name);
            for id in 0..n {
                let mine: Vec<_> = (0..sim.arrivals.len())
                    .filter(|&i| sim.arrivals[i].source == SourceId(id))
                    .collect();
                assert_eq!(mine.len(), 60);
                for (j, &i) in mine.iter().enumerate() {
                    let t = sim.truth.arrival_t_s(i).unwrap().to_f64();
                    let lag = t - 10.0 * j as f64;
                    let period = sim.frame.source(SourceId(id)).period_s();
                    assert!((0.0..period * 1.001).contains(&lag), "{lag}");
                    // And it is exactly pulse k.
                    let beam = Beam::of(sim.frame.source(SourceId(id)));
                    let k = sim.arrivals[i].pulse.unwrap();
                    let r = beam.residual_s(
                        sim.truth.worldline(),
                        k,
                        Dd::from_f64(0.0) + sim.truth.arrival_t_s(i).unwrap(),
                    );
                    assert!(r.abs() <= 1e-13, "{r:e}");
                }
            }
        }
    }

    #[test]
    fn thirty_day_runs_stay_exact() {
        // Hourly sampling over 30 days: every arrival is pulse k to 1e-13 s,
        // and clock reading -> truth -> reading closes to an attosecond.
        for sc in [Scenario::parkes(), Scenario::helio(), Scenario::leo()] {
            let sim = sc
                .clone()
                .duration_s(30.0 * 86_400.0)
                .every_s(3_600.0)
                .noise_s(0.0)
                .build()
                .unwrap();
            assert_eq!(sim.arrivals.len(), 720 * sim.frame.len());
            let mut worst: f64 = 0.0;
            for (i, a) in sim.arrivals.iter().enumerate() {
                let t = sim.truth.arrival_t_s(i).unwrap();
                let beam = Beam::of(sim.frame.source(a.source));
                let r = beam.residual_s(sim.truth.worldline(), a.pulse.unwrap(), t);
                worst = worst.max(r.abs());
                let tr = sim.truth.at_clock(a.clock).unwrap();
                assert!((tr.t_s - t).to_f64().abs() < 1e-15);
                assert_eq!(sim.truth.clock_at_t(tr.t_s).unwrap(), a.clock);
            }
            assert!(worst <= 1e-13, "{}: {worst:e}", sc.name);
        }
    }

    #[test]
    fn rest_every_pulse_counts_and_truth() {
        let sim = Scenario::rest()
            .duration_s(2.0)
            .noise_s(0.0)
            .build()
            .unwrap();
        let want: f64 = sim.frame.sources().iter().map(|s| 2.0 / s.period_s()).sum();
        assert!(
            (sim.arrivals.len() as f64 - want).abs() <= 4.0,
            "{}",
            sim.arrivals.len()
        );
        for (i, a) in sim.arrivals.iter().enumerate().step_by(97) {
            let tr = sim.truth.at_clock(a.clock).unwrap();
            // At rest: τ = t, the clock reads τ, and the event is the origin.
            assert!((tr.t_s - a.clock.seconds_dd()).to_f64().abs() < 1e-20);
            assert_eq!(tr.event.pos_m, Vector3::zeros());
            assert!((tr.four_velocity[0] - C_M_PER_S).abs() < 1e-6);
            let t_arr = sim.truth.arrival_t_s(i).unwrap();
            // Readings are rounded to the attosecond.
            let d = (tr.t_s - t_arr).to_f64().abs();
            assert!(d < 1e-18, "{d:e}");
            assert_eq!(a.sigma_s, crate::sim::faults::NOISELESS_SIGMA_S);
        }
        // Sorted by reading.
        assert!(sim.arrivals.windows(2).all(|w| w[0].clock <= w[1].clock));
    }

    #[test]
    fn truth_at_clock_inverts_a_biased_clock() {
        let clock = ClockModel {
            offset_s: 0.25,
            rate: 2.0e-9,
            white_noise_s: 0.0,
        };
        let sim = Scenario::leo()
            .duration_s(3000.0)
            .noise_s(0.0)
            .clock(clock)
            .build()
            .unwrap();
        let mut worst: f64 = 0.0;
        for (i, a) in sim.arrivals.iter().enumerate().step_by(37) {
            let tr = sim.truth.at_clock(a.clock).unwrap();
            let t = sim.truth.arrival_t_s(i).unwrap();
            worst = worst.max((tr.t_s - t).to_f64().abs());
            // u·u = c².
            let u = tr.four_velocity;
            let uu = u[0] * u[0] - u[1] * u[1] - u[2] * u[2] - u[3] * u[3];
            assert!((uu / (C_M_PER_S * C_M_PER_S) - 1.0).abs() < 1e-12);
        }
        assert!(worst < 1e-15, "{worst:e}");
        // The reading runs ahead by offset + rate τ - (t - τ) of the lag.
        let last = sim.arrivals.len() - 1;
        let t = sim.truth.arrival_t_s(last).unwrap();
        let tau = sim.truth.proper_time().tau_s(t).unwrap();
        let ahead = (sim.arrivals[last].clock.seconds_dd() - tau).to_f64();
        assert!(
            (ahead - 0.25 - 2e-9 * tau.to_f64()).abs() < 1e-15,
            "{ahead}"
        );
    }

    #[test]
    fn noise_statistics() {
        // 4 sources × 2500 s at 1 s = 10^4 arrivals.
        let sigma = 1e-6;
        let sim = Scenario::parkes()
            .duration_s(2500.0)
            .every_s(1.0)
            .noise_s(sigma)
            .seed(42)
            .build()
            .unwrap();
        assert_eq!(sim.arrivals.len(), 10_000);
        let x: Vec<f64> = (0..sim.arrivals.len()).map(|i| noise_of(&sim, i)).collect();
        let n = x.len() as f64;
        let mean = x.iter().sum::<f64>() / n;
        let sd = (x.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt();
        assert!((sd / sigma - 1.0).abs() < 0.05, "sd {sd:e}");
        assert!(mean.abs() < 4.0 * sigma / n.sqrt(), "mean {mean:e}");
        assert!(sim.arrivals.iter().all(|a| a.sigma_s == sigma));
        // Same seed, same run; other seed, other noise.
        let again = Scenario::parkes()
            .duration_s(2500.0)
            .every_s(1.0)
            .noise_s(sigma)
            .seed(42)
            .build()
            .unwrap();
        assert_eq!(again.arrivals, sim.arrivals);
        let other = Scenario::parkes()
            .duration_s(2500.0)
            .every_s(1.0)
            .noise_s(sigma)
            .seed(43)
            .build()
            .unwrap();
        assert_ne!(other.arrivals, sim.arrivals);
    }

    #[test]
    fn fault_counts_near_expectation() {
        let faults = FaultConfig {
            dropout_prob: 0.1,
            outlier_prob: 0.05,
            outlier_s: 1e-3,
            spurious_rate_hz: 0.2,
        };
        let sim = Scenario::parkes()
            .duration_s(2500.0)
            .every_s(1.0)
            .noise_s(1e-6)
            .faults(faults)
            .seed(9)
            .build()
            .unwrap();
        let log = &sim.faults;
        // Expectations and ~5 sigma: 1000 ± 150, 450 ± 110, 500 ± 112.
        assert!(
            (log.dropped() as f64 - 1000.0).abs() < 150.0,
            "{}",
            log.dropped()
        );
        assert!(
            (log.outliers() as f64 - 450.0).abs() < 110.0,
            "{}",
            log.outliers()
        );
        assert!(
            (log.spurious() as f64 - 500.0).abs() < 112.0,
            "{}",
            log.spurious()
        );
        assert_eq!(sim.arrivals.len(), 10_000 - log.dropped() + log.spurious());
        // Every pulse = None arrival is logged as spurious and vice versa.
        let none = sim.arrivals.iter().filter(|a| a.pulse.is_none()).count();
        assert_eq!(none, log.spurious());
        for f in &log.faults {
            match f.kind {
                FaultKind::Dropped => {
                    assert!(f.arrival.is_none());
                    let k = f.pulse.unwrap();
                    assert!(!sim
                        .arrivals
                        .iter()
                        .any(|a| a.source == f.source && a.pulse == Some(k)));
                }
                FaultKind::Outlier { offset_s } => {
                    let i = f.arrival.unwrap();
                    assert_eq!(offset_s.abs(), 1e-3);
                    let d = noise_of(&sim, i) - offset_s;
                    assert!(d.abs() < 6e-6, "{d:e}");
                }
                FaultKind::Spurious => {
                    let i = f.arrival.unwrap();
                    assert!(sim.arrivals[i].pulse.is_none());
                    assert_eq!(sim.arrivals[i].source, f.source);
                }
            }
        }
        // Clean arrivals have only Gaussian noise.
        let clean_max = (0..sim.arrivals.len())
            .filter(|&i| log.of_arrival(i).is_none())
            .map(|i| noise_of(&sim, i).abs())
            .fold(0.0, f64::max);
        assert!(clean_max < 6e-6, "{clean_max:e}");
    }

    #[test]
    fn bad_input_is_an_error_not_a_panic() {
        let ok = || Scenario::rest().duration_s(1.0);
        assert!(ok().build().is_ok());
        let bad = [
            ok().duration_s(f64::NAN),
            ok().duration_s(-1.0),
            ok().noise_s(-1e-9),
            ok().every_s(0.0),
            ok().knot_s(0.0),
            ok().faults(FaultConfig {
                dropout_prob: 1.5,
                ..FaultConfig::NONE
            }),
            ok().clock(ClockModel {
                rate: f64::NAN,
                ..ClockModel::PERFECT
            }),
            ok().sources(paper_quartet()[..3].to_vec()),
            ok().duration_s(300.0 * 86_400.0),
        ];
        for sc in bad {
            let e = sc.build().unwrap_err();
            assert!(!e.to_string().is_empty());
        }
        assert!(matches!(
            ok().duration_s(300.0 * 86_400.0).build(),
            Err(SimError::TooManyReceptions { .. })
        ));
        // A world-line that breaks the light barrier mid-run is caught.
        #[derive(Debug)]
        struct Runaway;
        impl WorldLine for Runaway {
            fn state(&self, t: Dd) -> super::super::State {
                let v = Vector3::new(1.0e8 * t.to_f64(), 0.0, 0.0);
                super::super::State {
                    t_s: t,
                    pos_m: [t * t * Dd::from_f64(0.5e8), Dd::ZERO, Dd::ZERO],
                    vel_m_s: v,
                    acc_m_s2: Vector3::new(1e8, 0.0, 0.0),
                }
            }
        }
        assert!(matches!(
            ok().duration_s(5.0).worldline(Runaway).build(),
            Err(SimError::Superluminal { .. })
        ));
        assert!(Uniform::new(Vector3::zeros(), Vector3::new(0.0, 0.0, 3.1e8)).is_err());
    }

    #[test]
    #[ignore = "timing run: cargo test --release sim -- --ignored --nocapture"]
    fn every_pulse_2000_s_timing() {
        let start = std::time::Instant::now();
        let sim = Scenario::parkes()
            .duration_s(2000.0)
            .every_pulse()
            .build()
            .unwrap();
        let dt = start.elapsed();
        eprintln!(
            "parkes every pulse 2000 s: {} arrivals in {:?}",
            sim.arrivals.len(),
            dt
        );
        assert!(sim.arrivals.len() > 2_500_000);
        for sc in [
            Scenario::rest(),
            Scenario::parkes(),
            Scenario::helio(),
            Scenario::leo(),
        ] {
            let start = std::time::Instant::now();
            let sim = sc.build().unwrap();
            eprintln!(
                "preset {}: {} arrivals in {:?}",
                sc.name,
                sim.arrivals.len(),
                start.elapsed()
            );
        }
    }
}
