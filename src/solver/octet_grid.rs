//! Linear interpolation of every source between its bracketing receptions
//! at grid epochs (not the paper's recipe, which works at reception events:
//! see [`super::octet`]): each source's phase at the epoch is interpolated
//! linearly in receiver proper time between the two receptions that bracket
//! it (a straight world-line between receptions), then r = X_N f^N.

use std::collections::VecDeque;

use super::{EstimateError, PhaseEstimate, Solver, SolverKind};
use crate::dd::Dd;
use crate::time::{ClockDuration, ClockTime};
use crate::tracker::{bracket, TrackedPulse};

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
    if span <= 0.0 || b.count <= a.count {
        return Err(EstimateError::NoBracket);
    }
    let dk = (b.count - a.count) as f64;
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

    fn estimate(
        &self,
        h: &VecDeque<TrackedPulse>,
        epoch: ClockTime,
    ) -> Result<PhaseEstimate, EstimateError> {
        match bracket(h, epoch) {
            (Some(a), Some(b)) => through(a, b, epoch),
            (None, Some(_)) if self.extrapolate && h.len() >= 2 => through(&h[0], &h[1], epoch),
            (Some(_), None) if self.extrapolate && h.len() >= 2 => {
                through(&h[h.len() - 2], &h[h.len() - 1], epoch)
            }
            _ => Err(EstimateError::NoBracket),
        }
    }
}
