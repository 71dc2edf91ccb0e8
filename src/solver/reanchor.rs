//! Re-anchoring counted sources after a slip: the integer offset of a new
//! segment comes from a prediction of its phase by the previous fix carried
//! forward. A wrong integer moves every later fix by c·T (hundreds of km)
//! while the covariance stays small, so a prediction is taken only when it
//! is sure: its sigma well under a cycle, and the pulse within 3 sigma and
//! 0.2 cycle of an integer count.
//!
//! A clock step (a leap second on a UTC clock) slips every source at once,
//! and no single source can be re-anchored: its phase at the stepped
//! reading is off by the step times its frequency. [`clock_step`] finds the
//! one step that puts every source on an integer count at once. A source
//! that counted across a gap holding the step does not slip; [`step_span`]
//! says where the others' slips put the step, so the engine restarts that
//! source at its gap there and resolves the step with it.

use thiserror::Error;

use super::Prior;
use crate::frame::NullFrame;
use crate::source::SourceId;
use crate::time::ClockTime;
use crate::tracker::TrackedPulse;

/// A prediction must be better than this (1 sigma, cycles) to re-anchor.
pub const MAX_SIGMA_CYCLES: f64 = 0.1;
/// The pulse must lie within this many sigma of an integer count...
pub const MAX_RESIDUAL_SIGMAS: f64 = 3.0;
/// ...and within this many cycles.
pub const MAX_RESIDUAL_CYCLES: f64 = 0.2;
/// Clock-step candidates searched at most (bounds the work per attempt).
pub const MAX_STEP_CANDIDATES: f64 = 2.0e6;

/// One source's newest pulse against the prior carried forward.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PhasePrediction {
    /// The source.
    pub source: SourceId,
    /// Predicted phase at the pulse's reading minus its tracked count,
    /// cycles, for no clock step.
    pub excess: f64,
    /// Phase rate, cycles per second of receiver clock: a clock step of
    /// `d` seconds lowers the predicted phase by `rate * d`.
    pub rate: f64,
    /// Variance of the prior's event projected on the source, cycles^2.
    pub var_event: f64,
    /// Variance of the prior's 4-velocity projected, cycles^2/s^2.
    pub var_rate: f64,
    /// Seconds from the prior's epoch to the pulse (no step).
    pub dt_s: f64,
    /// The pulse's own timing sigma, cycles.
    pub noise: f64,
}

impl PhasePrediction {
    /// The prediction of `pulse` of source `id` from `prior`, with the
    /// source's relative-origin `offset` (cycles; 0 for absolute counts).
    pub fn new(
        frame: &NullFrame,
        id: SourceId,
        prior: &Prior,
        pulse: &TrackedPulse,
        offset: f64,
    ) -> PhasePrediction {
        let ev = prior.propagate(pulse.clock);
        let h = frame.unit_row(id);
        let lam = frame.wavelength(id);
        let rho = ev
            .ct_m
            .add_f64(h[1] * ev.pos_m.x + h[2] * ev.pos_m.y + h[3] * ev.pos_m.z);
        let l = lam.to_f64();
        let x_pred = (rho / lam).to_f64() + offset;
        let hv = nalgebra::Vector4::new(h[0], h[1], h[2], h[3]);
        let u = prior.four_velocity;
        PhasePrediction {
            source: id,
            excess: x_pred - pulse.count as f64,
            rate: (h[0] * u[0] + h[1] * u[1] + h[2] * u[2] + h[3] * u[3]) / l,
            var_event: (hv.transpose() * prior.covariance * hv)[(0, 0)].max(0.0) / (l * l),
            var_rate: (hv.transpose() * prior.velocity_covariance * hv)[(0, 0)].max(0.0) / (l * l),
            dt_s: (pulse.clock - prior.epoch).seconds_f64(),
            noise: pulse.sigma_s / frame.source(id).period_s(),
        }
    }

    /// 1-sigma of the prediction (cycles) for a clock step of `step_s`.
    pub fn sigma(&self, step_s: f64) -> f64 {
        let dt = self.dt_s - step_s;
        (self.var_event + self.var_rate * dt * dt).sqrt() + self.noise
    }

    /// Predicted phase minus count for a clock step of `step_s`, cycles.
    pub fn excess_at(&self, step_s: f64) -> f64 {
        self.excess - self.rate * step_s
    }
}

/// Why a source is not re-anchored.
#[derive(Clone, Debug, Error, PartialEq)]
pub enum AnchorRefusal {
    /// The prediction is too uncertain.
    #[error("the prediction's sigma {sigma:.3} cycle is above {MAX_SIGMA_CYCLES}")]
    Uncertain {
        /// 1 sigma, cycles.
        sigma: f64,
    },
    /// The pulse is not on an integer count of the prediction.
    #[error("the pulse is {residual:.3} cycle from the predicted count (sigma {sigma:.2e}; at most 3 sigma and {MAX_RESIDUAL_CYCLES} cycle)")]
    Residual {
        /// Pulse minus nearest integer of the prediction, cycles.
        residual: f64,
        /// 1 sigma, cycles.
        sigma: f64,
    },
}

/// The integer to add to the source's counts, for a clock step of
/// `step_s` (0 for a plain slip), or why there is none.
pub fn anchor_shift(p: &PhasePrediction, step_s: f64) -> Result<i64, AnchorRefusal> {
    let sigma = p.sigma(step_s);
    // NaN fails too.
    if sigma.is_nan() || sigma >= MAX_SIGMA_CYCLES {
        return Err(AnchorRefusal::Uncertain { sigma });
    }
    let x = p.excess_at(step_s);
    let shift = x.round();
    let residual = x - shift;
    if !(residual.abs() < MAX_RESIDUAL_SIGMAS * sigma && residual.abs() < MAX_RESIDUAL_CYCLES) {
        return Err(AnchorRefusal::Residual { residual, sigma });
    }
    Ok(shift as i64)
}

/// Where a clock step lies, from the spans of the sources that restarted
/// (each from its last pulse before the restart to its first after, either
/// order: a backward step puts the second first): a step lies in every one,
/// so in their intersection. `None` unless they show a step: most of the
/// live sources (more than the `quiet` ones that did not restart, and two
/// at least) with spans that intersect. One source's slip is not a step.
pub fn step_span(spans: &[(ClockTime, ClockTime)], quiet: usize) -> Option<(ClockTime, ClockTime)> {
    if spans.len() < 2 || spans.len() <= quiet {
        return None;
    }
    let ordered = || spans.iter().map(|&(a, b)| (a.min(b), a.max(b)));
    let lo = ordered().map(|s| s.0).max()?;
    let hi = ordered().map(|s| s.1).min()?;
    (lo <= hi).then_some((lo, hi))
}

/// A clock step that re-anchors every source at once.
#[derive(Clone, Debug, PartialEq)]
pub struct StepSolution {
    /// The step, s (the clock reads this much more than before).
    pub step_s: f64,
    /// Its 1-sigma, s.
    pub sigma_s: f64,
    /// The integer to add to each source's counts, in the order given.
    pub shifts: Vec<i64>,
}

/// Why a clock step could not be resolved.
#[derive(Clone, Debug, Error, PartialEq)]
pub enum ClockStepError {
    /// No fix before the step to predict from.
    #[error("there is no fix before the step to predict the phases from")]
    NoPrior,
    /// Too few sources to pin a step down.
    #[error("only {0} sources slipped; resolving a step needs four")]
    TooFewSources(usize),
    /// The search would be too long (a huge range or phase rate).
    #[error("±{range_s} s spans {span:.0} cycles of the slowest source, more than the {MAX_STEP_CANDIDATES} searched (lower input.max_lead_s)")]
    TooWide {
        /// Searched range, s.
        range_s: f64,
        /// Cycles of the slowest source in it.
        span: f64,
    },
    /// No step within the range fits every source.
    #[error("no step within ±{range_s} s puts every source on an integer count")]
    NoStep {
        /// Searched range, s.
        range_s: f64,
    },
    /// More than one step fits.
    #[error("steps of {first:+.9} s and {second:+.9} s both fit every source")]
    Ambiguous {
        /// One solution, s.
        first: f64,
        /// Another, s.
        second: f64,
    },
}

/// The clock step within `±range_s` that puts every source's newest pulse on
/// an integer count of the prior's prediction, by searching the steps that
/// do so for the source of lowest phase rate and keeping those that fit
/// every other one (each refined by weighted least squares over all). Exactly
/// one must fit.
pub fn clock_step(preds: &[PhasePrediction], range_s: f64) -> Result<StepSolution, ClockStepError> {
    if preds.len() < crate::frame::MIN_SOURCES {
        return Err(ClockStepError::TooFewSources(preds.len()));
    }
    let slowest = preds
        .iter()
        .min_by(|a, b| a.rate.abs().total_cmp(&b.rate.abs()))
        .copied()
        .ok_or(ClockStepError::TooFewSources(0))?;
    let span = 2.0 * range_s * slowest.rate.abs();
    if span.is_nan() || span >= MAX_STEP_CANDIDATES || slowest.rate == 0.0 {
        return Err(ClockStepError::TooWide { range_s, span });
    }
    // excess - rate * d = j (integer) for the slowest source.
    let (lo, hi) = {
        let a = slowest.excess - slowest.rate * range_s;
        let b = slowest.excess + slowest.rate * range_s;
        (a.min(b).ceil() as i64, a.max(b).floor() as i64)
    };
    let mut found: Option<StepSolution> = None;
    for j in lo..=hi {
        let d0 = (slowest.excess - j as f64) / slowest.rate;
        let Some(sol) = fit_step(preds, d0) else {
            continue;
        };
        if sol.step_s.abs() > range_s {
            continue;
        }
        if let Some(f) = &found {
            return Err(ClockStepError::Ambiguous {
                first: f.step_s,
                second: sol.step_s,
            });
        }
        found = Some(sol);
    }
    found.ok_or(ClockStepError::NoStep { range_s })
}

/// The integers nearest to each prediction at step `d0`, the step refined
/// by weighted least squares with them, and the shifts if every source then
/// passes [`anchor_shift`].
fn fit_step(preds: &[PhasePrediction], d0: f64) -> Option<StepSolution> {
    let n: Vec<f64> = preds.iter().map(|p| p.excess_at(d0).round()).collect();
    let (mut sw, mut swx) = (0.0, 0.0);
    for (p, k) in preds.iter().zip(&n) {
        let w = 1.0 / p.sigma(d0).powi(2);
        sw += w * p.rate * p.rate;
        swx += w * p.rate * (p.excess - k);
    }
    let d = swx / sw;
    let shifts = preds
        .iter()
        .zip(&n)
        .map(|(p, k)| match anchor_shift(p, d) {
            Ok(s) if s as f64 == *k => Some(s),
            _ => None,
        })
        .collect::<Option<Vec<i64>>>()?;
    Some(StepSolution {
        step_s: d,
        sigma_s: sw.recip().sqrt(),
        shifts,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pred(rate: f64, step: f64, k: f64, sigma: f64) -> PhasePrediction {
        PhasePrediction {
            source: SourceId(0),
            excess: rate * step + k,
            rate,
            var_event: sigma * sigma,
            var_rate: 0.0,
            dt_s: 1.0,
            noise: 0.0,
        }
    }

    #[test]
    fn a_step_is_found_among_incommensurate_rates() {
        let rates = [641.928_22, 123.110_39, 287.457_13, 449.071_61];
        let preds: Vec<_> = rates
            .iter()
            .enumerate()
            .map(|(i, r)| pred(*r, 1.0, 1000.0 * i as f64 + 0.3e-4, 1e-4))
            .collect();
        let sol = clock_step(&preds, 100.0).unwrap();
        assert!((sol.step_s - 1.0).abs() < 1e-6, "{sol:?}");
        for (i, s) in sol.shifts.iter().enumerate() {
            assert_eq!(*s, 1000 * i as i64);
        }
        // A plain slip is not re-anchored off the integer.
        let off = pred(641.928_22, 1.0, 0.0, 1e-4);
        assert!(matches!(
            anchor_shift(&off, 0.0),
            Err(AnchorRefusal::Residual { .. })
        ));
        assert_eq!(anchor_shift(&off, 1.0), Ok(0));
    }

    #[test]
    fn a_step_lies_where_most_sources_slipped_together() {
        let t = |s: f64| ClockTime::from_seconds_f64(s).unwrap();
        // Three slips across a +1 s step at 15 s (last pulse before, first
        // after), and one the other way round (a backward step).
        let fwd = [
            (t(14.99), t(16.02)),
            (t(14.995), t(16.05)),
            (t(14.98), t(16.01)),
        ];
        assert_eq!(step_span(&fwd, 1), Some((t(14.995), t(16.01))));
        let back = [
            (t(14.99), t(14.02)),
            (t(14.995), t(14.05)),
            (t(14.98), t(14.01)),
        ];
        assert_eq!(step_span(&back, 1), Some((t(14.05), t(14.98))));
        // One slip, or as many quiet sources as slipped ones: no step.
        assert_eq!(step_span(&fwd[..1], 3), None);
        assert_eq!(step_span(&fwd[..2], 2), None);
        // Slips at different times: no common instant.
        let apart = [(t(1.0), t(2.0)), (t(5.0), t(6.0)), (t(5.5), t(6.5))];
        assert_eq!(step_span(&apart, 1), None);
    }

    #[test]
    fn too_few_or_too_uncertain_sources_give_reasons() {
        let p = pred(100.0, 1.0, 0.0, 1e-4);
        assert_eq!(
            clock_step(&[p, p, p], 10.0),
            Err(ClockStepError::TooFewSources(3))
        );
        let q = pred(100.0, 1.0, 0.0, 0.2);
        assert_eq!(
            clock_step(&[q, q, q, q], 10.0),
            Err(ClockStepError::NoStep { range_s: 10.0 })
        );
        // Four sources of one rate: every candidate fits them all.
        assert!(matches!(
            clock_step(&[p, p, p, p], 10.0),
            Err(ClockStepError::Ambiguous { .. })
        ));
    }
}
