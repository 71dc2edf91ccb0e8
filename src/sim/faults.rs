//! Seeded timing noise and faults: Gaussian noise, dropouts, outliers and
//! spurious pulses, with a log of everything corrupted so that tests can
//! check what a tracker detected.
//!
//! Each effect draws from its own ChaCha8 stream (same seed, different
//! stream numbers), so changing, say, the dropout probability does not change
//! the noise on the pulses that remain.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Exp, Normal};

use crate::arrival::Arrival;
use crate::dd::Dd;
use crate::source::SourceId;
use crate::time::{ClockDuration, ClockTime};

use super::SimError;

/// Stream numbers of the independent random sequences.
const STREAM_TIMING: u64 = 1;
const STREAM_CLOCK: u64 = 2;
const STREAM_DROPOUT: u64 = 3;
const STREAM_OUTLIER: u64 = 4;
const STREAM_SPURIOUS: u64 = 5;

/// `Arrival.sigma_s` when the run is noiseless: the simulator's own
/// exactness (receptions are solved to < 1e-13 s).
pub const NOISELESS_SIGMA_S: f64 = 1e-12;

/// Which faults to inject.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct FaultConfig {
    /// Probability that a pulse is lost.
    pub dropout_prob: f64,
    /// Probability that a (kept) pulse is an outlier.
    pub outlier_prob: f64,
    /// Size of an outlier's extra offset, s (sign random).
    pub outlier_s: f64,
    /// Rate of spurious extra pulses over all sources, per second of
    /// coordinate time (a Poisson process; the source is chosen uniformly).
    pub spurious_rate_hz: f64,
}

impl FaultConfig {
    /// No faults.
    pub const NONE: FaultConfig = FaultConfig {
        dropout_prob: 0.0,
        outlier_prob: 0.0,
        outlier_s: 0.0,
        spurious_rate_hz: 0.0,
    };

    /// Checks the parameters.
    pub fn validate(&self) -> Result<(), SimError> {
        let prob = |name, p: f64| {
            if p.is_finite() && (0.0..=1.0).contains(&p) {
                Ok(())
            } else {
                Err(SimError::BadParameter {
                    name,
                    value: p,
                    why: "must be a probability in [0, 1]",
                })
            }
        };
        prob("dropout probability", self.dropout_prob)?;
        prob("outlier probability", self.outlier_prob)?;
        if !(self.outlier_s.is_finite() && self.outlier_s >= 0.0 && self.outlier_s < 1e6) {
            return Err(SimError::BadParameter {
                name: "outlier size",
                value: self.outlier_s,
                why: "must be a finite number of seconds in [0, 1e6)",
            });
        }
        if !(self.spurious_rate_hz.is_finite()
            && self.spurious_rate_hz >= 0.0
            && self.spurious_rate_hz <= 1e5)
        {
            return Err(SimError::BadParameter {
                name: "spurious pulse rate",
                value: self.spurious_rate_hz,
                why: "must be a finite rate in [0, 1e5] per second",
            });
        }
        Ok(())
    }
}

/// What happened to a pulse.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum FaultKind {
    /// The pulse was lost (it has no arrival).
    Dropped,
    /// The arrival carries an extra offset, s.
    Outlier {
        /// The offset added to the reading, s.
        offset_s: f64,
    },
    /// The arrival is not a pulse of the source at all.
    Spurious,
}

/// One corrupted (or missing) arrival.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Fault {
    /// What happened.
    pub kind: FaultKind,
    /// The source it was attributed to.
    pub source: SourceId,
    /// The true pulse number (None for spurious pulses).
    pub pulse: Option<i64>,
    /// Index into `Simulation::arrivals` (None when dropped).
    pub arrival: Option<usize>,
    /// The noiseless clock reading of the (would-be) reception.
    pub true_clock: ClockTime,
}

/// All injected faults, in arrival order.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct FaultLog {
    /// The faults.
    pub faults: Vec<Fault>,
}

impl FaultLog {
    /// Number of dropped pulses.
    pub fn dropped(&self) -> usize {
        self.count(|k| matches!(k, FaultKind::Dropped))
    }

    /// Number of outliers.
    pub fn outliers(&self) -> usize {
        self.count(|k| matches!(k, FaultKind::Outlier { .. }))
    }

    /// Number of spurious pulses.
    pub fn spurious(&self) -> usize {
        self.count(|k| matches!(k, FaultKind::Spurious))
    }

    fn count(&self, f: impl Fn(&FaultKind) -> bool) -> usize {
        self.faults.iter().filter(|x| f(&x.kind)).count()
    }

    /// The fault of arrival `index`, if it was corrupted (linear search).
    pub fn of_arrival(&self, index: usize) -> Option<&Fault> {
        self.faults.iter().find(|f| f.arrival == Some(index))
    }
}

fn stream(seed: u64, n: u64) -> ChaCha8Rng {
    let mut r = ChaCha8Rng::seed_from_u64(seed);
    r.set_stream(n);
    r
}

/// A noiseless reception before corruption.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Pending {
    /// Noiseless clock reading, attoseconds.
    pub true_clock: ClockTime,
    /// Coordinate time of the reception, s.
    pub t_s: Dd,
    /// Source index.
    pub source: u32,
    /// Pulse number; None for spurious pulses.
    pub pulse: Option<i64>,
}

/// Coordinate times and sources of spurious pulses over [0, duration), in
/// time order, drawn as they are asked for (a streamed run of 1e9
/// receptions may be mostly spurious: a list made up front would hold them
/// all).
pub(crate) struct SpuriousTimes {
    rng: ChaCha8Rng,
    /// `None` once the run's end is reached (or there are none).
    exp: Option<Exp<f64>>,
    t: f64,
    duration_s: f64,
    n_sources: u32,
}

impl SpuriousTimes {
    pub(crate) fn new(
        cfg: &FaultConfig,
        duration_s: f64,
        n_sources: usize,
        seed: u64,
    ) -> SpuriousTimes {
        let exp = if cfg.spurious_rate_hz > 0.0 && n_sources > 0 {
            Exp::new(cfg.spurious_rate_hz).ok()
        } else {
            None
        };
        SpuriousTimes {
            rng: stream(seed, STREAM_SPURIOUS),
            exp,
            t: 0.0,
            duration_s,
            n_sources: u32::try_from(n_sources).unwrap_or(u32::MAX),
        }
    }
}

impl Iterator for SpuriousTimes {
    type Item = (f64, u32);

    fn next(&mut self) -> Option<(f64, u32)> {
        let exp = self.exp.as_ref()?;
        self.t += exp.sample(&mut self.rng);
        if self.t >= self.duration_s {
            self.exp = None;
            return None;
        }
        Some((self.t, self.rng.random_range(0..self.n_sources)))
    }
}

/// Noise settings for [`corrupt`].
pub(crate) struct NoiseSettings {
    pub timing_sigma_s: f64,
    pub clock_sigma_s: f64,
    pub seed: u64,
}

/// Applies noise and faults to time-ordered noiseless receptions. Returns
/// the arrivals, the coordinate time of each, and the fault log.
pub(crate) fn corrupt(
    pending: &[Pending],
    cfg: &FaultConfig,
    noise: &NoiseSettings,
) -> (Vec<Arrival>, Vec<Dd>, FaultLog) {
    let mut c = Corrupter::new(cfg, noise);
    let mut arrivals = Vec::with_capacity(pending.len());
    let mut times = Vec::with_capacity(pending.len());
    let mut log = FaultLog::default();
    for p in pending {
        let (arrival, fault) = c.apply(p, arrivals.len());
        log.faults.extend(fault);
        if let Some(a) = arrival {
            arrivals.push(a);
            times.push(p.t_s);
        }
    }
    (arrivals, times, log)
}

/// The noise and faults of a run, applied one reception at a time in time
/// order: [`corrupt`] for a run held in memory and the streaming simulator
/// draw the same random numbers in the same order, so both give the same
/// arrivals.
pub(crate) struct Corrupter {
    r_timing: ChaCha8Rng,
    r_clock: ChaCha8Rng,
    r_drop: ChaCha8Rng,
    r_out: ChaCha8Rng,
    timing: Option<Normal<f64>>,
    clock: Option<Normal<f64>>,
    sigma_s: f64,
    dropout_prob: f64,
    outlier_prob: f64,
    outlier_s: f64,
}

impl Corrupter {
    pub(crate) fn new(cfg: &FaultConfig, noise: &NoiseSettings) -> Corrupter {
        let gauss = |sigma: f64| Normal::new(0.0, sigma).ok().filter(|_| sigma > 0.0);
        let total = noise.timing_sigma_s.hypot(noise.clock_sigma_s);
        Corrupter {
            r_timing: stream(noise.seed, STREAM_TIMING),
            r_clock: stream(noise.seed, STREAM_CLOCK),
            r_drop: stream(noise.seed, STREAM_DROPOUT),
            r_out: stream(noise.seed, STREAM_OUTLIER),
            timing: gauss(noise.timing_sigma_s),
            clock: gauss(noise.clock_sigma_s),
            sigma_s: if total > 0.0 {
                total
            } else {
                NOISELESS_SIGMA_S
            },
            dropout_prob: cfg.dropout_prob,
            outlier_prob: cfg.outlier_prob,
            outlier_s: cfg.outlier_s,
        }
    }

    /// The largest shift of a reading from its noiseless value that can
    /// reasonably occur: 12 sigma of the Gaussian noise (a chance of 4e-33
    /// per reading) plus an outlier.
    pub(crate) fn max_shift_s(&self) -> f64 {
        let gaussian = if self.timing.is_some() || self.clock.is_some() {
            self.sigma_s
        } else {
            0.0
        };
        // An outlier size with no outliers shifts nothing.
        let outlier = if self.outlier_prob > 0.0 {
            self.outlier_s.abs()
        } else {
            0.0
        };
        12.0 * gaussian + outlier
    }

    /// Corrupts one reception; `index` is the arrival index it gets if
    /// kept. Returns the arrival (None when dropped) and its fault, if any.
    pub(crate) fn apply(&mut self, p: &Pending, index: usize) -> (Option<Arrival>, Option<Fault>) {
        let source = SourceId(p.source as usize);
        let genuine = p.pulse.is_some();
        if genuine && self.dropout_prob > 0.0 && self.r_drop.random::<f64>() < self.dropout_prob {
            let fault = Fault {
                kind: FaultKind::Dropped,
                source,
                pulse: p.pulse,
                arrival: None,
                true_clock: p.true_clock,
            };
            return (None, Some(fault));
        }
        let mut offset = 0.0;
        if let Some(d) = self.timing {
            offset += d.sample(&mut self.r_timing);
        }
        if let Some(d) = self.clock {
            offset += d.sample(&mut self.r_clock);
        }
        let mut kind = if genuine {
            None
        } else {
            Some(FaultKind::Spurious)
        };
        if genuine && self.outlier_prob > 0.0 && self.r_out.random::<f64>() < self.outlier_prob {
            let sign = if self.r_out.random::<bool>() {
                1.0
            } else {
                -1.0
            };
            let o = sign * self.outlier_s;
            offset += o;
            kind = Some(FaultKind::Outlier { offset_s: o });
        }
        let fault = kind.map(|kind| Fault {
            kind,
            source,
            pulse: p.pulse,
            arrival: Some(index),
            true_clock: p.true_clock,
        });
        // |offset| < 1e7 s (validated sizes, Gaussian tails), so this is exact
        // to the attosecond.
        let d = ClockDuration::from_attos((offset * 1e18).round() as i128);
        let arrival = Arrival {
            source,
            clock: p.true_clock + d,
            pulse: p.pulse,
            sigma_s: self.sigma_s,
        };
        (Some(arrival), fault)
    }
}

/// A step of the receiver clock: every reading at or after `at` (before the
/// step) reads `by` more, as a leap second inserted on a UTC clock would.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ClockStep {
    /// First affected reading, before the step.
    pub at: ClockTime,
    /// The step (positive: the clock jumps ahead).
    pub by: ClockDuration,
}

impl ClockStep {
    /// Steps the readings of `arrivals` in place; returns how many moved.
    pub fn apply(&self, arrivals: &mut [Arrival]) -> usize {
        let mut n = 0;
        for a in arrivals.iter_mut().filter(|a| a.clock >= self.at) {
            a.clock += self.by;
            n += 1;
        }
        n
    }

    /// The reading the unstepped clock showed for stepped reading `reading`
    /// (what the simulator's truth is indexed by). Readings that are
    /// ambiguous (a backward step shows `[at + by, at)` twice) or never
    /// shown (a forward step jumps over `[at, at + by)`) are taken as
    /// before the step.
    pub fn unstepped(&self, reading: ClockTime) -> ClockTime {
        if reading >= self.at + self.by.max(ClockDuration::ZERO) {
            reading - self.by
        } else {
            reading
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_outlier_size_with_no_outliers_widens_no_reordering_horizon() {
        let noise = NoiseSettings {
            timing_sigma_s: 1e-6,
            clock_sigma_s: 0.0,
            seed: 1,
        };
        let sized = |outlier_prob| FaultConfig {
            outlier_prob,
            outlier_s: 1e5,
            ..FaultConfig::NONE
        };
        assert_eq!(Corrupter::new(&sized(0.0), &noise).max_shift_s(), 12e-6);
        assert_eq!(
            Corrupter::new(&sized(0.01), &noise).max_shift_s(),
            12e-6 + 1e5
        );
    }
}
