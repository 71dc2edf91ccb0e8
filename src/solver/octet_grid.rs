//! Linear interpolation of every source between its bracketing receptions
//! at grid epochs (not the paper's recipe, which works at reception events:
//! see [`super::octet`]): each source's phase at the epoch is interpolated
//! linearly in receiver proper time between the two receptions that bracket
//! it (a straight world-line between receptions), then r = X_N f^N.

use super::{EstimateError, PhaseEstimate, Solver, SolverKind};
use crate::dd::Dd;
use crate::time::{ClockDuration, ClockTime};
use crate::tracker::{bracket, PulseStore, TrackedPulse};

/// The grid-interpolating octet solver.
#[derive(Clone, Copy, Debug, Default)]
pub struct GridOctetSolver {
    /// Allow linear extrapolation from the two nearest receptions when the
    /// epoch is outside the data (used for the relative origin at the first
    /// reception, as the paper's formula for event 1 does).
    pub extrapolate: bool,
}

/// Linear phase through two receptions, evaluated at `epoch` (inside or
/// outside them), with its variance from the two receptions' sigmas.
pub fn through(
    a: &TrackedPulse,
    b: &TrackedPulse,
    epoch: ClockTime,
) -> Result<PhaseEstimate, EstimateError> {
    let span = (b.clock - a.clock).seconds_f64();
    // Counts near the ends of i64 (a hostile pulse number) must not overflow.
    let dk = match b.count.checked_sub(a.count) {
        Some(d) if d > 0 && span > 0.0 => d as f64,
        _ => return Err(EstimateError::NoBracket),
    };
    let alpha = (epoch - a.clock).seconds_f64() / span;
    let rate = dk / span;
    let var = rate * rate * ((a.sigma_s * (1.0 - alpha)).powi(2) + (b.sigma_s * alpha).powi(2));
    let rate_var = rate * rate * (a.sigma_s.powi(2) + b.sigma_s.powi(2)) / (span * span);
    Ok(PhaseEstimate {
        phase: Dd::from_i64(a.count).add_f64(dk * alpha),
        var,
        rate,
        rate_var,
        pulses: 2,
        fit_chi2: 0.0,
        fit_dof: 0,
    })
}

impl Solver for GridOctetSolver {
    fn kind(&self) -> SolverKind {
        SolverKind::OctetGrid
    }

    fn lookahead(&self) -> ClockDuration {
        ClockDuration::ZERO
    }

    fn lookback(&self) -> ClockDuration {
        ClockDuration::ZERO
    }

    fn estimate(&self, h: &PulseStore, epoch: ClockTime) -> Result<PhaseEstimate, EstimateError> {
        match bracket(h, epoch) {
            (Some(a), Some(b)) => through(&a, &b, epoch),
            (None, Some(_)) if self.extrapolate => match (h.get(0), h.get(1)) {
                (Some(a), Some(b)) => through(&a, &b, epoch),
                _ => Err(EstimateError::NoBracket),
            },
            (Some(_), None) if self.extrapolate && h.len() >= 2 => {
                match (h.get(h.len() - 2), h.back()) {
                    (Some(a), Some(b)) => through(&a, &b, epoch),
                    _ => Err(EstimateError::NoBracket),
                }
            }
            _ => Err(EstimateError::NoBracket),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn counts_at_the_ends_of_i64_are_no_bracket_not_an_overflow() {
        let p = |s: i128, count: i64| TrackedPulse {
            clock: ClockTime::from_attos(s * crate::time::AS_PER_S),
            count,
            sigma_s: 1e-9,
        };
        let e = through(&p(0, i64::MIN), &p(10, i64::MAX), ClockTime::from_attos(0));
        assert_eq!(e, Err(EstimateError::NoBracket));
        // An ordinary pair still works.
        assert!(through(&p(0, 5), &p(10, 15), ClockTime::from_attos(0)).is_ok());
    }
}
