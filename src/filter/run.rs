//! The filter as the navigator drives it: arrivals queue up as they come
//! (sources can reorder with noise); at each fix epoch that is ready, the
//! queued pulses up to it are processed in clock order, the state is
//! carried to the epoch and the fix is made.

use super::ekf::{EkfCounters, Processed};
use super::measurement::PulseObservation;
use super::output::fix_of;
use super::{Ekf, FilterConfig, FilterError};
use crate::frame::NullFrame;
use crate::gravity::Propagation;
use crate::solver::{Fix, SolveError};
use crate::source::SourceId;
use crate::time::ClockTime;

/// Counters for diagnostics.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct FilterStats {
    /// The estimator's counters.
    pub ekf: EkfCounters,
    /// Arrivals without a pulse number (not usable by the filter).
    pub unnumbered: u64,
    /// Arrivals before the initial epoch (`filter.initial.clock_s`).
    pub before_initial: u64,
    /// Sources kept out by the NIS hysteresis now.
    pub kept_out: Vec<bool>,
    /// The latest NIS, if any.
    pub last_nis: Option<f64>,
}

/// A queued arrival.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Queued {
    source: SourceId,
    clock: ClockTime,
    pulse: Option<i64>,
    sigma_s: f64,
}

/// The filter inside the navigator.
#[derive(Clone, Debug)]
pub struct FilterRun {
    cfg: FilterConfig,
    ekf: Option<Ekf>,
    queue: Vec<Queued>,
    stats: FilterStats,
}

impl FilterRun {
    /// A run that starts its filter at `cfg.initial` at the first fix.
    pub fn new(cfg: FilterConfig) -> FilterRun {
        FilterRun {
            cfg,
            ekf: None,
            queue: Vec::new(),
            stats: FilterStats::default(),
        }
    }

    /// The clock reading of the initial epoch.
    pub fn initial_clock(&self) -> Option<ClockTime> {
        ClockTime::from_seconds_f64(self.cfg.initial.clock_s).ok()
    }

    /// The estimator, once started.
    pub fn ekf(&self) -> Option<&Ekf> {
        self.ekf.as_ref()
    }

    /// Counters.
    pub fn stats(&self) -> FilterStats {
        let mut s = self.stats.clone();
        if let Some(e) = &self.ekf {
            s.ekf = e.counters();
            s.kept_out = e.gate().sources().iter().map(|g| g.excluded).collect();
        }
        s
    }

    /// Queues an accepted arrival.
    pub fn queue(&mut self, source: SourceId, clock: ClockTime, pulse: Option<i64>, sigma_s: f64) {
        let q = Queued {
            source,
            clock,
            pulse,
            sigma_s,
        };
        let k = self.queue.partition_point(|o| o.clock <= clock);
        self.queue.insert(k, q);
    }

    /// The fix at `epoch`: the queued arrivals up to it in clock order, then
    /// the prediction to it.
    pub fn fix_at(
        &mut self,
        epoch: ClockTime,
        frame: &NullFrame,
        propagation: &Propagation,
    ) -> Result<Fix, SolveError> {
        if self.ekf.is_none() {
            self.ekf = Some(
                Ekf::new(self.cfg, frame.clone(), propagation.clone()).map_err(SolveError::from)?,
            );
        }
        let Some(ekf) = self.ekf.as_mut() else {
            return Err(SolveError::NoArrivals);
        };
        let k = self.queue.partition_point(|o| o.clock <= epoch);
        let mut since: Vec<Processed> = Vec::new();
        let mut failure: Option<FilterError> = None;
        for q in self.queue.drain(..k) {
            let Some(pulse) = q.pulse else {
                self.stats.unnumbered += 1;
                failure.get_or_insert(FilterError::NoPulseNumber {
                    source_index: q.source.0,
                    clock_s: q.clock.seconds_f64(),
                });
                continue;
            };
            if q.clock < ekf.clock() {
                self.stats.before_initial += 1;
                continue;
            }
            let obs = PulseObservation {
                source: q.source,
                clock: q.clock,
                pulse,
                sigma_s: q.sigma_s,
            };
            match ekf.process(obs) {
                Ok(p) => {
                    self.stats.last_nis = p.first().map(|m| m.nis);
                    since.extend(p);
                }
                Err(e) => return Err(e.into()),
            }
        }
        if epoch < ekf.clock() {
            return Err(FilterError::Config {
                name: "filter.initial.clock_s",
                value: format!("{}", self.cfg.initial.clock_s),
                why: "is after this fix epoch: the filter has no state before its initial epoch",
            }
            .into());
        }
        ekf.advance(epoch)?;
        if since.is_empty() {
            if let Some(e) = failure {
                return Err(e.into());
            }
        }
        Ok(fix_of(ekf, &since)?)
    }
}
