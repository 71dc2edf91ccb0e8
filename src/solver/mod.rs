//! Solvers: from per-source pulse histories to a [`Fix`].
//!
//! Every solver is two steps behind one [`Solver`] interface:
//! 1. a per-source *phase estimator* gives the phase X_N at the fix epoch
//!    (with its variance and rate) from that source's pulses alone;
//! 2. the shared [`combine()`] step turns the N phases into the event
//!    r = X_N f^N (or its weighted least-squares form for N > 4), the
//!    4-velocity, the covariance, the residuals and the status. With a
//!    gravitational delay model ([`Propagation`]), [`combine_propagated`]
//!    corrects each phase by the delay at the current estimate of the event
//!    and re-combines until the correction settles.
//!
//! [`octet::OctetSolver`] is the paper's recipe (linear interpolation between
//! the two receptions that bracket the epoch); [`window::WindowSolver`] fits a
//! polynomial over a sliding window and reaches the Cramér–Rao bound.

pub mod chi2;
pub mod combine;
pub mod fix;
pub mod octet;
pub mod polyfit;
pub mod window;

use std::collections::VecDeque;

use thiserror::Error;

pub use combine::{combine, combine_propagated, CombineConfig, Prior};
pub use fix::{Fix, FixStatus, Origin, SourceResidual};

use crate::dd::Dd;
use crate::frame::{FrameError, NullFrame};
use crate::gravity::{Propagation, PropagationError};
use crate::time::{ClockDuration, ClockTime};
use crate::tracker::TrackedPulse;

/// A source's phase at the fix epoch, from its own pulses.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PhaseEstimate {
    /// Phase in cycles (double-double: counts reach 1e9).
    pub phase: Dd,
    /// Its variance, cycles^2.
    pub var: f64,
    /// dX/dtau_clock, cycles per second of receiver clock.
    pub rate: f64,
    /// Variance of the rate.
    pub rate_var: f64,
    /// Pulses used.
    pub pulses: usize,
    /// Chi-square of the per-source fit (0 if none).
    pub fit_chi2: f64,
    /// Its degrees of freedom.
    pub fit_dof: usize,
}

/// Why one source's phase could not be estimated.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum EstimateError {
    /// No reception on one side of the epoch.
    #[error("no reception brackets the epoch")]
    NoBracket,
    /// Not enough pulses in the window.
    #[error("{0}")]
    Fit(String),
}

/// Why no fix could be made.
#[derive(Debug, Error, PartialEq)]
pub enum SolveError {
    /// Fewer than four usable sources.
    #[error(
        "only {usable} of {total} sources have a phase at this epoch ({why}); a fix needs four"
    )]
    TooFewSources {
        /// Usable sources.
        usable: usize,
        /// Sources in the frame.
        total: usize,
        /// Per-source reasons.
        why: String,
    },
    /// The frame could not be inverted with these sources.
    #[error(transparent)]
    Frame(#[from] FrameError),
    /// The gravitational delay could not be applied (ephemeris span,
    /// relative coordinates): no fix rather than a wrong one.
    #[error(transparent)]
    Propagation(#[from] PropagationError),
}

/// Which part of the data a window uses relative to the fix epoch.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Alignment {
    /// The epoch is the window's centre: smoothing, for offline use.
    Centred,
    /// The window ends at the epoch (the newest data): real time.
    Trailing,
}

/// A navigation solver.
pub trait Solver: Send + Sync {
    /// `octet` or `window`.
    fn name(&self) -> &'static str;

    /// How far past the epoch the solver needs data.
    fn lookahead(&self) -> ClockDuration;

    /// How far before the epoch the solver reads data.
    fn lookback(&self) -> ClockDuration;

    /// The phase of one source at `epoch` from its pulse history (counts as
    /// tracked; the caller applies origin and spin-down corrections).
    fn estimate(
        &self,
        history: &VecDeque<TrackedPulse>,
        epoch: ClockTime,
    ) -> Result<PhaseEstimate, EstimateError>;

    /// Estimates every source and combines them into a fix. `offsets` are
    /// (phase, variance) pairs subtracted from the tracked counts (the
    /// relative-origin phases and their uncertainty, which the fix inherits),
    /// `usable[N]` = false leaves a source out (stale, unanchored, excluded).
    /// `propagation` is the delay model; a non-flat one needs `absolute`.
    #[allow(clippy::too_many_arguments)]
    fn solve(
        &self,
        frame: &NullFrame,
        histories: &[&VecDeque<TrackedPulse>],
        usable: &[bool],
        offsets: &[(f64, f64)],
        absolute: bool,
        epoch: ClockTime,
        prior: Option<&Prior>,
        cfg: &CombineConfig,
        propagation: &Propagation,
    ) -> Result<Fix, SolveError> {
        if !absolute && !propagation.is_flat() {
            return Err(PropagationError::NeedsAbsolute {
                model: propagation.model(),
            }
            .into());
        }
        let mut ests = Vec::with_capacity(frame.len());
        let mut notes = Vec::with_capacity(frame.len());
        for (i, h) in histories.iter().enumerate() {
            if !usable[i] {
                ests.push(None);
                notes.push("not usable (stale, reset or excluded)".to_string());
                continue;
            }
            match self.estimate(h, epoch) {
                Ok(mut e) => {
                    e.phase = e.phase.add_f64(-offsets[i].0);
                    e.var += offsets[i].1;
                    if absolute {
                        let src = &frame.sources()[i];
                        e.phase = e
                            .phase
                            .add_f64(src.linear_phase_correction(e.phase.to_f64()));
                    }
                    ests.push(Some(e));
                    notes.push(String::new());
                }
                Err(err) => {
                    ests.push(None);
                    notes.push(err.to_string());
                }
            }
        }
        combine_propagated(
            frame,
            &ests,
            &notes,
            epoch,
            prior,
            cfg,
            self.name(),
            propagation,
        )
    }
}
