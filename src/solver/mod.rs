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
//! [`octet::OctetSolver`] is the paper's recipe (phases at reception events
//! of the reference source, each other source linear through its pair of
//! receptions one reference period apart); [`octet_grid::GridOctetSolver`]
//! interpolates every source between its bracketing receptions at grid
//! epochs; [`window::WindowSolver`] fits a polynomial over a sliding window
//! and reaches the Cramér–Rao bound; [`running::RunningWindowSolver`] is the
//! same fit kept up to date by running sums (what the navigator runs).

pub mod chi2;
pub mod combine;
pub mod fix;
pub mod octet;
pub mod octet_grid;
pub mod polyfit;
pub mod raim;
pub mod reanchor;
pub mod running;
pub mod window;

use thiserror::Error;

pub use combine::{combine, combine_propagated, CombineConfig, Prior};
pub use fix::{Degradation, Fix, FixStatus, Invalidity, Origin, SourceNote, SourceResidual};

use crate::dd::Dd;
use crate::frame::{FrameError, NullFrame};
use crate::gravity::{Propagation, PropagationError};
use crate::time::{ClockDuration, ClockTime};
use crate::tracker::PulseStore;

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
    /// A reception the paper's octet needs is not in the history.
    #[error("{0}")]
    Missing(String),
}

/// Why no fix could be made.
#[derive(Debug, Error, PartialEq)]
pub enum SolveError {
    /// Fewer than four usable sources.
    #[error(
        "only {usable} of {total} sources have a phase at this epoch ({}); a fix needs four",
        notes(missing)
    )]
    TooFewSources {
        /// Usable sources.
        usable: usize,
        /// Sources in the frame.
        total: usize,
        /// The others, by name, with why.
        missing: Vec<(String, SourceNote)>,
    },
    /// Nothing has arrived yet.
    #[error("no arrivals yet")]
    NoArrivals,
    /// Relative coordinates: the phase of some source at the first
    /// reception is not known yet.
    #[error("origin at the first reception not yet determined: {}", notes(missing))]
    OriginUndetermined {
        /// The sources without one, by name, with why.
        missing: Vec<(String, SourceNote)>,
    },
    /// The frame could not be inverted with these sources.
    #[error(transparent)]
    Frame(#[from] FrameError),
    /// The receiver clock stepped (every source slipped together) and the
    /// sources could not be re-anchored from the step: no fix rather than
    /// a wrong one.
    #[error("the receiver clock stepped (all {sources} sources slipped together) and they could not be re-anchored together: {why}; no fix until they can (give pulse numbers, or restart the navigator after the step)")]
    ClockStep {
        /// Sources that slipped.
        sources: usize,
        /// Why the step was not resolved.
        why: reanchor::ClockStepError,
    },
    /// The gravitational delay could not be applied (ephemeris span,
    /// relative coordinates): no fix rather than a wrong one.
    #[error(transparent)]
    Propagation(#[from] PropagationError),
    /// The navigation filter could not run (settings, ephemeris, input).
    #[error(transparent)]
    Filter(#[from] crate::filter::FilterError),
}

/// Which part of the data a window uses relative to the fix epoch.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Alignment {
    /// The epoch is the window's centre: smoothing, for offline use.
    Centred,
    /// The window ends at the epoch (the newest data): real time.
    Trailing,
}
crate::named_enum!(Alignment, "window alignment", [
    Alignment::Trailing => "trailing",
    Alignment::Centred => "centred",
]);

/// Which solver made a fix.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SolverKind {
    /// The paper's octet at reception events.
    Octet,
    /// Linear interpolation at grid epochs (not the paper's recipe).
    OctetGrid,
    /// Sliding-window polynomial least squares.
    Window,
    /// The dynamics-aided Kalman filter ([`crate::filter`]).
    Filter,
}
crate::named_enum!(SolverKind, "solver method", [
    SolverKind::Octet => "octet",
    SolverKind::OctetGrid => "octet-grid",
    SolverKind::Window => "window",
    SolverKind::Filter => "filter",
]);

/// `name: why; name: why`.
fn notes(missing: &[(String, SourceNote)]) -> String {
    missing
        .iter()
        .map(|(n, w)| format!("{n}: {w}"))
        .collect::<Vec<_>>()
        .join("; ")
}

/// The epoch a scheduled fix is made at and the data it waits for.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct EventEpoch {
    /// The event's clock reading (the `Fix::epoch`).
    pub epoch: ClockTime,
    /// Every live source's data must reach past this clock reading before
    /// the fix can be made.
    pub data_until: ClockTime,
}

/// A navigation solver.
pub trait Solver: Send + Sync {
    /// `octet`, `octet-grid` or `window`.
    fn kind(&self) -> SolverKind;

    /// How far past the epoch the solver needs data.
    fn lookahead(&self) -> ClockDuration;

    /// How far before the epoch the solver reads data.
    fn lookback(&self) -> ClockDuration;

    /// The event at which the fix scheduled for grid epoch `grid` is made.
    /// Solvers that estimate phases at any epoch make it at the grid epoch
    /// itself (the default); the paper's octet makes it at a reception of
    /// its reference source. `None` while the histories do not yet hold the
    /// event (more data needed).
    fn event_epoch(
        &self,
        frame: &NullFrame,
        histories: &[&PulseStore],
        usable: &[bool],
        grid: ClockTime,
    ) -> Option<EventEpoch> {
        let _ = (frame, histories, usable);
        self.event_at_grid(grid)
    }

    /// The event of grid epoch `grid` when it follows from the grid epoch
    /// alone, whatever the histories: by default the grid epoch itself,
    /// with data up to the look-ahead. `None` for a solver whose event is
    /// in the data (the paper's octet), which [`Solver::event_epoch`] then
    /// finds. Lets the navigator skip gathering the histories at every
    /// arrival.
    fn event_at_grid(&self, grid: ClockTime) -> Option<EventEpoch> {
        Some(EventEpoch {
            epoch: grid,
            data_until: grid + self.lookahead(),
        })
    }

    /// The phase of one source at `epoch` from its pulse history (counts as
    /// tracked; the caller applies origin and spin-down corrections).
    fn estimate(
        &self,
        history: &PulseStore,
        epoch: ClockTime,
    ) -> Result<PhaseEstimate, EstimateError>;

    /// [`Solver::estimate`] for source `source` of the frame, asked at
    /// every fix (RAIM's test of a source it has excluded from the fixes):
    /// a solver that keeps per-source state between fixes reuses it, so the
    /// cost does not grow with the window.
    fn estimate_source(
        &self,
        source: usize,
        history: &PulseStore,
        epoch: ClockTime,
    ) -> Result<PhaseEstimate, EstimateError> {
        let _ = source;
        self.estimate(history, epoch)
    }

    /// Estimates every source and combines them into a fix. `offsets` are
    /// (phase, variance) pairs subtracted from the tracked counts (the
    /// relative-origin phases and their uncertainty, which the fix inherits),
    /// `usable[N]` = false leaves a source out (stale, unanchored, excluded).
    /// `propagation` is the delay model; a non-flat one needs `absolute`.
    #[allow(clippy::too_many_arguments)]
    fn solve(
        &self,
        frame: &NullFrame,
        histories: &[&PulseStore],
        usable: &[bool],
        offsets: &[(f64, f64)],
        absolute: bool,
        epoch: ClockTime,
        prior: Option<&Prior>,
        cfg: &CombineConfig,
        propagation: &Propagation,
    ) -> Result<Fix, SolveError> {
        let ests = per_source(usable, |i| self.estimate(histories[i], epoch));
        combine_phases(
            frame,
            ests,
            offsets,
            absolute,
            epoch,
            prior,
            cfg,
            self.kind(),
            propagation,
        )
    }
}

/// Each usable source's estimate from `estimate(index)`; the others are
/// [`SourceNote::NotUsable`], a failed estimate its [`SourceNote::NoPhase`].
pub fn per_source(
    usable: &[bool],
    mut estimate: impl FnMut(usize) -> Result<PhaseEstimate, EstimateError>,
) -> Vec<Result<PhaseEstimate, SourceNote>> {
    (0..usable.len())
        .map(|i| {
            if usable[i] {
                estimate(i).map_err(SourceNote::NoPhase)
            } else {
                Err(SourceNote::NotUsable)
            }
        })
        .collect()
}

/// The step after per-source estimation, shared by every solver: subtracts
/// the origin offsets (adding their variance), applies the spin-down
/// correction for absolute pulse numbers, and combines the phases at
/// `epoch` into a fix. `ests[N]` is the estimate or why there is none.
#[allow(clippy::too_many_arguments)]
pub fn combine_phases(
    frame: &NullFrame,
    ests: Vec<Result<PhaseEstimate, SourceNote>>,
    offsets: &[(f64, f64)],
    absolute: bool,
    epoch: ClockTime,
    prior: Option<&Prior>,
    cfg: &CombineConfig,
    method: SolverKind,
    propagation: &Propagation,
) -> Result<Fix, SolveError> {
    if !absolute && !propagation.is_flat() {
        return Err(PropagationError::NeedsAbsolute {
            model: propagation.model(),
        }
        .into());
    }
    let mut phases = Vec::with_capacity(ests.len());
    let mut notes = Vec::with_capacity(ests.len());
    for (i, est) in ests.into_iter().enumerate() {
        match est {
            Ok(mut e) => {
                e.phase = e.phase.add_f64(-offsets[i].0);
                e.var += offsets[i].1;
                if absolute {
                    let src = &frame.sources()[i];
                    e.phase = e
                        .phase
                        .add_f64(src.linear_phase_correction(e.phase.to_f64()));
                }
                phases.push(Some(e));
                notes.push(SourceNote::Used);
            }
            Err(why) => {
                phases.push(None);
                notes.push(why);
            }
        }
    }
    combine_propagated(
        frame,
        &phases,
        &notes,
        epoch,
        prior,
        cfg,
        method,
        propagation,
    )
}
