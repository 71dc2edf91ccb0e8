//! The [`Solver`] face of `solver.method: filter`: the navigator runs the
//! filter itself ([`super::FilterRun`]); this only answers the questions the
//! navigator asks of every solver (no look-back or look-ahead: each arrival
//! is used once, in clock order).

use crate::solver::{EstimateError, PhaseEstimate, Solver, SolverKind};
use crate::time::{ClockDuration, ClockTime};
use crate::tracker::PulseStore;

/// The filter's solver entry.
#[derive(Clone, Copy, Debug, Default)]
pub struct FilterSolver;

impl Solver for FilterSolver {
    fn kind(&self) -> SolverKind {
        SolverKind::Filter
    }

    fn lookahead(&self) -> ClockDuration {
        ClockDuration::ZERO
    }

    fn lookback(&self) -> ClockDuration {
        ClockDuration::ZERO
    }

    fn estimate(&self, _: &PulseStore, _: ClockTime) -> Result<PhaseEstimate, EstimateError> {
        Err(EstimateError::Missing(
            "solver.method filter estimates the receiver state, not per-source phases".into(),
        ))
    }
}
