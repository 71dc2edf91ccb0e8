//! Observation schedules: an X-ray telescope points at one pulsar at a time
//! and gets one time of arrival (TOA) per dwell of minutes, each with its
//! own uncertainty. A [`Schedule`] replaces a scenario's sampling and noise:
//! the run is cut into dwells of `dwell_s`, each dwell observes one source
//! (in turn, or in proportion to given visit counts), and gives the first
//! pulse of that source received at or after the dwell's midpoint, with a
//! σ drawn uniformly in [σ_min, σ_max] and Gaussian noise of that σ; the
//! arrival's `sigma_s` carries it. A dwell whose source is hidden
//! (visibility) gives nothing. Dropouts and outliers of the scenario's
//! [`super::FaultConfig`] apply; spurious pulses are refused.

use std::sync::Arc;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};

use crate::dd::Dd;
use crate::frame::NullFrame;
use crate::source::C_M_PER_S;
use crate::time::ClockDuration;

use super::clock::clock_time_of;
use super::faults::{corrupt, NoiseSettings, Pending};
use super::proper_time::ProperTime;
use super::receptions::Beam;
use super::scenario::{Scenario, Simulation};
use super::truth::Truth;
use super::worldline::WorldLine;
use super::SimError;

/// Random streams of the schedule (distinct from [`super::faults`]' 1–5).
const STREAM_SIGMA: u64 = 21;
const STREAM_NOISE: u64 = 22;

/// Which source each dwell observes.
#[derive(Clone, Debug, PartialEq)]
pub enum ScheduleKind {
    /// The sources in their frame order, one dwell each, again and again.
    RoundRobin,
    /// In each cycle of Σ visits dwells, source i is observed `visits[i]`
    /// times, interleaved (each dwell goes to the source furthest behind its
    /// share; ties to the lower index).
    Weighted {
        /// Dwells per cycle of each source (one entry per source).
        visits: Vec<u32>,
    },
}

/// An observation schedule (see the module documentation).
#[derive(Clone, Debug, PartialEq)]
pub struct Schedule {
    /// Who is observed when.
    pub kind: ScheduleKind,
    /// Length of one dwell, s of coordinate time.
    pub dwell_s: f64,
    /// Smallest per-observation σ, s.
    pub sigma_min_s: f64,
    /// Largest per-observation σ, s.
    pub sigma_max_s: f64,
}

impl Schedule {
    /// Round-robin with dwells of `dwell_s` and σ uniform in [1, 5] µs.
    pub fn round_robin(dwell_s: f64) -> Schedule {
        Schedule {
            kind: ScheduleKind::RoundRobin,
            dwell_s,
            sigma_min_s: 1e-6,
            sigma_max_s: 5e-6,
        }
    }

    /// Weighted by `visits` with dwells of `dwell_s` and σ in [1, 5] µs.
    pub fn weighted(visits: Vec<u32>, dwell_s: f64) -> Schedule {
        Schedule {
            kind: ScheduleKind::Weighted { visits },
            ..Schedule::round_robin(dwell_s)
        }
    }

    /// Sets the σ range, s.
    pub fn sigma_range_s(mut self, min: f64, max: f64) -> Schedule {
        self.sigma_min_s = min;
        self.sigma_max_s = max;
        self
    }

    /// Checks the schedule for `n_sources` sources over `duration_s`.
    pub fn validate(&self, n_sources: usize, duration_s: f64) -> Result<(), SimError> {
        let bad = |name, value, why| Err(SimError::BadParameter { name, value, why });
        if !(self.dwell_s.is_finite() && self.dwell_s > 0.0) {
            return bad(
                "dwell",
                self.dwell_s,
                "must be a positive number of seconds",
            );
        }
        if self.dwell_s > duration_s {
            return bad(
                "dwell",
                self.dwell_s,
                "is longer than the run; shorten the dwell or lengthen the run",
            );
        }
        if duration_s / self.dwell_s > 1e7 {
            return bad(
                "dwell",
                self.dwell_s,
                "gives more than 1e7 dwells over the run; lengthen the dwell",
            );
        }
        let (lo, hi) = (self.sigma_min_s, self.sigma_max_s);
        if !(lo.is_finite() && hi.is_finite() && lo > 0.0 && lo <= hi && hi <= 1.0) {
            return bad(
                "per-observation sigma range",
                lo,
                "needs 0 < sigma_min <= sigma_max <= 1 s",
            );
        }
        if let ScheduleKind::Weighted { visits } = &self.kind {
            if visits.len() != n_sources {
                return bad(
                    "schedule visits",
                    visits.len() as f64,
                    "need one count per source, in the frame's order",
                );
            }
            if visits.iter().all(|&v| v == 0) {
                return bad("schedule visits", 0.0, "must not all be zero");
            }
        }
        Ok(())
    }

    /// The observations over `duration_s`: (source index, coordinate time
    /// of the dwell's midpoint), in time order. A dwell counts when its
    /// midpoint is inside the run.
    pub fn observations(&self, n_sources: usize, duration_s: f64) -> Vec<(usize, f64)> {
        let visits: Vec<u32> = match &self.kind {
            ScheduleKind::RoundRobin => vec![1; n_sources],
            ScheduleKind::Weighted { visits } => visits.clone(),
        };
        let cycle: u32 = visits.iter().sum();
        let mut done = vec![0u32; visits.len()];
        let mut out = Vec::new();
        if cycle == 0 {
            return out;
        }
        for j in 0u64.. {
            let mid = (j as f64 + 0.5) * self.dwell_s;
            if mid >= duration_s || mid.is_nan() {
                break;
            }
            let jj = (j % u64::from(cycle)) as u32;
            if jj == 0 {
                done.iter_mut().for_each(|d| *d = 0);
            }
            // The source furthest behind its share visits[i] (jj+1)/cycle.
            let mut best: Option<(usize, f64)> = None;
            for (i, (&v, &d)) in visits.iter().zip(&done).enumerate() {
                if d >= v {
                    continue;
                }
                let deficit = f64::from(v) * f64::from(jj + 1) / f64::from(cycle) - f64::from(d);
                if best.is_none_or(|(_, b)| deficit > b) {
                    best = Some((i, deficit));
                }
            }
            if let Some((i, _)) = best {
                done[i] += 1;
                out.push((i, mid));
            }
        }
        out
    }

    /// Runs `sc` under this schedule (its sampling and `noise_s` are not
    /// used). Deterministic for the scenario's seed.
    pub fn simulate(&self, sc: &Scenario) -> Result<Simulation, SimError> {
        sc.validate()?;
        self.validate(sc.sources.len(), sc.duration_s)?;
        if sc.faults.spurious_rate_hz > 0.0 {
            return Err(SimError::BadParameter {
                name: "spurious pulse rate",
                value: sc.faults.spurious_rate_hz,
                why: "spurious pulses are not simulated under an observation schedule; set it to 0",
            });
        }
        let frame = NullFrame::new(sc.sources.clone())?;
        let wl: &dyn WorldLine = &*sc.worldline;
        let proper = ProperTime::new(wl, sc.duration_s + 1.0, sc.knot_s)?;
        let mut pending = Vec::new();
        for (i, t_mid) in self.observations(sc.sources.len(), sc.duration_s) {
            let beam = Beam::of(&sc.sources[i]);
            let (k, guess) = first_pulse_after(wl, &beam, sc, Dd::from_f64(t_mid))?;
            let (t, _) = beam.solve_in(wl, &sc.gravity, k, guess)?;
            if sc.visibility.hidden(&beam.nhat, &wl.state(t)).is_some() {
                continue;
            }
            pending.push(Pending {
                true_clock: clock_time_of(sc.clock.reading_s(proper.tau_s(t)?))?,
                t_s: t,
                source: i as u32,
                pulse: Some(k),
            });
        }
        pending.sort_by_key(|p| (p.true_clock, p.source));
        let settings = NoiseSettings {
            timing_sigma_s: 0.0,
            clock_sigma_s: sc.clock.white_noise_s,
            seed: sc.seed,
        };
        let (mut arrivals, times, faults) = corrupt(&pending, &sc.faults, &settings);
        let stream = |n| {
            let mut r = ChaCha8Rng::seed_from_u64(sc.seed);
            r.set_stream(n);
            r
        };
        let (mut r_sigma, mut r_noise) = (stream(STREAM_SIGMA), stream(STREAM_NOISE));
        for a in arrivals.iter_mut() {
            let sigma = r_sigma.random_range(self.sigma_min_s..=self.sigma_max_s);
            let noise = Normal::new(0.0, sigma)
                .map(|d| d.sample(&mut r_noise))
                .unwrap_or(0.0);
            // |noise| < 1e3 s: exact to the attosecond.
            a.clock += ClockDuration::from_attos((noise * 1e18).round() as i128);
            a.sigma_s = sigma.hypot(sc.clock.white_noise_s);
        }
        Ok(Simulation {
            name: sc.name.clone(),
            frame,
            arrivals,
            truth: Truth::new(Arc::clone(&sc.worldline), proper, sc.clock, times),
            faults,
            gravity: sc.gravity.clone(),
        })
    }
}

/// The first pulse of `beam` received at or after `t_s` (with the
/// scenario's delay), and a Newton guess for its reception time.
fn first_pulse_after(
    wl: &dyn WorldLine,
    beam: &Beam,
    sc: &Scenario,
    t_s: Dd,
) -> Result<(i64, Dd), SimError> {
    let s = wl.state(t_s);
    let observed = beam
        .range_m(&s)
        .add_f64(-beam.delay_s(&sc.gravity, &s)? * C_M_PER_S);
    let (n, frac) = (observed / beam.lambda_m).floor_split();
    let k = if frac > 0.0 { n + 1 } else { n };
    let k = i64::try_from(k).map_err(|_| SimError::BadParameter {
        name: "pulse phase",
        value: observed.to_f64(),
        why: "does not fit a 64-bit pulse count; move the receiver closer to the origin",
    })?;
    let f = (observed - Dd::from_i64(k) * beam.lambda_m).to_f64();
    let rate = C_M_PER_S + beam.nhat.dot(&s.vel_m_s);
    Ok((k, t_s.add_f64(-f / rate)))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn weighted_cycle_has_the_exact_counts_interleaved() {
        let s = Schedule::weighted(vec![33, 30, 13, 2], 100.0);
        let obs = s.observations(4, 7800.0);
        assert_eq!(obs.len(), 78);
        let count = |i| obs.iter().filter(|o| o.0 == i).count();
        assert_eq!([count(0), count(1), count(2), count(3)], [33, 30, 13, 2]);
        // Interleaved: no source takes more than 2 dwells in a row here.
        let mut run = 1;
        for w in obs.windows(2) {
            run = if w[0].0 == w[1].0 { run + 1 } else { 1 };
            assert!(run <= 2, "{obs:?}");
        }
        let rr = Schedule::round_robin(10.0).observations(3, 95.0);
        let who: Vec<usize> = rr.iter().map(|o| o.0).collect();
        assert_eq!(who, [0, 1, 2, 0, 1, 2, 0, 1, 2]);
        assert_eq!(rr[0].1, 5.0);
        assert_eq!(rr[8].1, 85.0);
    }

    #[test]
    fn bad_schedules_are_refused() {
        let ok = Schedule::round_robin(10.0);
        assert!(ok.validate(4, 100.0).is_ok());
        for bad in [
            Schedule::round_robin(0.0),
            Schedule::round_robin(f64::NAN),
            Schedule::round_robin(200.0),
            ok.clone().sigma_range_s(5e-6, 1e-6),
            ok.clone().sigma_range_s(0.0, 1e-6),
            Schedule::weighted(vec![1, 2, 3], 10.0),
            Schedule::weighted(vec![0, 0, 0, 0], 10.0),
        ] {
            let e = bad.validate(4, 100.0).unwrap_err();
            assert!(!e.to_string().is_empty());
        }
    }
}
