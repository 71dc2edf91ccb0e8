//! The navigator: arrivals in, fixes out. It owns the null frame, one tracker
//! per source and a solver, schedules fixes on a regular grid of receiver
//! clock readings, and emits each fix as soon as the data it needs are in.
//!
//! The same `Navigator` runs offline (bags, `.tim` files, the simulator) and
//! live (the ROS node), which is why both give the same numbers.

use thiserror::Error;

use crate::arrival::Arrival;
use crate::filter::solver::FilterSolver;
use crate::filter::{FilterConfig, FilterRun};
use crate::frame::{NullFrame, MIN_SOURCES};
use crate::gravity::Propagation;
use crate::solver::octet::OctetSolver;
use crate::solver::octet_grid::GridOctetSolver;
use crate::solver::raim::{failed_in, RaimConfig, RaimState};
use crate::solver::reanchor::{anchor_shift, clock_step, step_span, PhasePrediction};
use crate::solver::running::RunningWindowSolver;
use crate::solver::window::WindowSolver;
use crate::solver::{
    Alignment, CombineConfig, EventEpoch, Fix, Origin, Prior, SolveError, Solver, SolverKind,
    SourceNote,
};
use crate::time::{ClockDuration, ClockTime};
use crate::tracker::{RejectReason, SourceTracker, TrackOutcome, TrackedPulse, TrackerConfig};

/// The automatic `input.max_lead_s` of the filter, s: a week (its
/// observations can be hours apart).
pub const FILTER_MAX_LEAD_S: f64 = 7.0 * 86_400.0;
use crate::visibility::{OccultReason, VisibilityModel};

/// Which solver, with its settings.
// The filter's settings make this 224 bytes; it is Copy and built once per
// configuration, so boxing them would buy nothing.
#[allow(clippy::large_enum_variant)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Method {
    /// The paper's octet: fixes at reception events of the largest-period
    /// source, every other source linear through its pair of receptions.
    Octet,
    /// Linear interpolation of every source between its bracketing
    /// receptions at grid epochs (not the paper's recipe).
    OctetGrid,
    /// Sliding-window polynomial least squares.
    Window {
        /// Full window width, s.
        width_s: f64,
        /// Polynomial degree.
        degree: usize,
        /// Centred (offline) or trailing (real time).
        alignment: Alignment,
    },
    /// The dynamics-aided Kalman filter over pulse arrivals
    /// ([`crate::filter`]).
    Filter(FilterConfig),
}

impl Method {
    /// Which solver, without its settings.
    pub fn kind(&self) -> SolverKind {
        match self {
            Method::Octet => SolverKind::Octet,
            Method::OctetGrid => SolverKind::OctetGrid,
            Method::Window { .. } => SolverKind::Window,
            Method::Filter(_) => SolverKind::Filter,
        }
    }
}

/// `octet`, `octet-grid` or `window 10 s, degree 2, trailing`.
impl std::fmt::Display for Method {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Method::Window {
                width_s,
                degree,
                alignment,
            } => write!(f, "window {width_s} s, degree {degree}, {alignment}"),
            Method::Filter(c) => write!(f, "filter ({})", c.process_model),
            other => write!(f, "{}", other.kind()),
        }
    }
}

/// Where the event coordinates have their origin.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum OriginMode {
    /// Decided at the first fix attempt, from the sources that have
    /// arrivals by then: absolute when every one of them has pulse numbers,
    /// else the first reception. A source still silent does not count (it
    /// joins later: numbered, it is used as soon as it has a window).
    Auto,
    /// Pulse numbers are absolute phases of the timing model: r is absolute.
    Absolute,
    /// Self-positioning: the origin is the first reception event (the paper).
    FirstReception,
}
crate::named_enum!(OriginMode, "origin mode", [
    OriginMode::Auto => "auto",
    OriginMode::Absolute => "absolute",
    OriginMode::FirstReception => "first_reception",
]);

/// Everything the navigator needs to know, validated in one place.
#[derive(Clone, Debug, PartialEq)]
pub struct NavConfig {
    /// Solver and its settings.
    pub method: Method,
    /// Spacing of the fix grid, s (grid points are multiples of it on the
    /// receiver clock).
    pub fix_interval_s: f64,
    /// Origin of the coordinates.
    pub origin: OriginMode,
    /// Pulse counting.
    pub tracker: TrackerConfig,
    /// Fix acceptance.
    pub combine: CombineConfig,
    /// A source silent this long (relative to the newest arrival of any
    /// source) no longer holds fixes back.
    pub stale_after_s: f64,
    /// Gravitational delay model and ephemeris (flat by default).
    pub propagation: Propagation,
    /// What can hide a source (nothing by default).
    pub visibility: VisibilityModel,
    /// An arrival further ahead than this (s) of the newest accepted one is
    /// quarantined: refused, counted, and the schedule does not move. 0:
    /// automatic, four times the longest of the solver's data span, the fix
    /// interval and `stale_after_s`. See [`NavConfig::max_lead`].
    pub max_lead_s: f64,
    /// RAIM hysteresis (`solver.raim.*`).
    pub raim: RaimConfig,
}

impl Default for NavConfig {
    fn default() -> Self {
        NavConfig {
            method: Method::Window {
                width_s: 10.0,
                degree: 2,
                alignment: Alignment::Trailing,
            },
            fix_interval_s: 1.0,
            origin: OriginMode::Auto,
            tracker: TrackerConfig::default(),
            combine: CombineConfig::default(),
            stale_after_s: 30.0,
            propagation: Propagation::flat(),
            visibility: VisibilityModel::default(),
            max_lead_s: 0.0,
            raim: RaimConfig::default(),
        }
    }
}

/// A configuration value that cannot work.
#[derive(Debug, Error, PartialEq)]
pub enum ConfigError {
    /// Some setting is out of range.
    #[error("{name} = {value} is invalid: {why}")]
    Invalid {
        /// Setting name.
        name: &'static str,
        /// Its value, as text.
        value: String,
        /// What it must be.
        why: &'static str,
    },
}

fn invalid(name: &'static str, value: impl ToString, why: &'static str) -> ConfigError {
    ConfigError::Invalid {
        name,
        value: value.to_string(),
        why,
    }
}

impl NavConfig {
    /// Checks every setting.
    pub fn validate(&self) -> Result<(), ConfigError> {
        let pos = |x: f64| x.is_finite() && x > 0.0;
        if !pos(self.fix_interval_s) || self.fix_interval_s < 1e-6 {
            return Err(invalid(
                "fix_interval_s",
                self.fix_interval_s,
                "must be a finite number of seconds >= 1e-6",
            ));
        }
        if let Method::Window {
            width_s, degree, ..
        } = self.method
        {
            if !pos(width_s) {
                return Err(invalid("window_s", width_s, "must be positive and finite"));
            }
            if degree > crate::solver::polyfit::MAX_DEGREE {
                return Err(invalid("degree", degree, "must be 0..=8"));
            }
        }
        self.validate_filter()?;
        if !pos(self.stale_after_s) {
            return Err(invalid(
                "stale_after_s",
                self.stale_after_s,
                "must be positive",
            ));
        }
        if !(self.max_lead_s.is_finite() && self.max_lead_s >= 0.0) {
            return Err(invalid(
                "max_lead_s",
                self.max_lead_s,
                "must be a finite number of seconds >= 0 (0: automatic)",
            ));
        }
        if self.raim.exclude_after > 0 && self.raim.readmit_after == 0 {
            return Err(invalid(
                "raim.readmit_after",
                0,
                "must be at least 1 when raim.exclude_after > 0 (an excluded source must be able to come back)",
            ));
        }
        let c = &self.combine;
        if !pos(c.max_gdop) || !pos(c.warn_gdop) {
            return Err(invalid("max_gdop", c.max_gdop, "must be positive"));
        }
        if !(c.chi2_alpha > 0.0 && c.chi2_alpha < 1.0) {
            return Err(invalid("chi2_alpha", c.chi2_alpha, "must lie in (0, 1)"));
        }
        if self.origin == OriginMode::FirstReception && !self.propagation.is_flat() {
            return Err(invalid(
                "propagation.model",
                self.propagation.model(),
                "the gravitational delay needs absolute coordinates: give pulse numbers (origin: absolute)",
            ));
        }
        let t = &self.tracker;
        if !(t.max_doppler > 0.0 && t.max_doppler < 0.1) {
            return Err(invalid(
                "max_doppler",
                t.max_doppler,
                "must lie in (0, 0.1)",
            ));
        }
        if !(t.grid_tolerance > 0.0 && t.grid_tolerance < 0.5) {
            return Err(invalid(
                "grid_tolerance",
                t.grid_tolerance,
                "must lie in (0, 0.5)",
            ));
        }
        Ok(())
    }

    /// The filter's settings, when it is the method: its own checks, and
    /// absolute pulse numbers.
    fn validate_filter(&self) -> Result<(), ConfigError> {
        let Method::Filter(f) = &self.method else {
            return Ok(());
        };
        f.validate().map_err(|e| match e {
            crate::filter::FilterError::Config { name, value, why } => invalid(name, value, why),
            other => invalid("filter", other, "is not a usable filter configuration"),
        })?;
        if self.origin == OriginMode::FirstReception {
            return Err(invalid(
                "origin",
                self.origin,
                "solver.method filter needs absolute pulse numbers (origin: absolute or auto)",
            ));
        }
        Ok(())
    }

    /// The lead beyond which an arrival is quarantined: `max_lead_s`, or when
    /// 0, four times the longest of the window width (octets: the staleness
    /// limit), the fix interval and `stale_after_s`.
    pub fn max_lead(&self) -> ClockDuration {
        let s = if self.max_lead_s > 0.0 {
            self.max_lead_s
        } else {
            let span = match self.method {
                Method::Window { width_s, .. } => width_s,
                _ => 0.0,
            };
            match self.method {
                // Gaps of hours are normal for the filter; its NIS test
                // catches a wrong clock reading.
                Method::Filter(_) => FILTER_MAX_LEAD_S.max(4.0 * self.fix_interval_s),
                _ => 4.0 * span.max(self.fix_interval_s).max(self.stale_after_s),
            }
        };
        ClockDuration::from_seconds_f64(s).unwrap_or(ClockDuration::from_nanos(i64::MAX))
    }

    /// The solver this configuration asks for.
    pub fn solver(&self) -> Box<dyn Solver> {
        match self.method {
            Method::Octet => Box::new(OctetSolver),
            Method::OctetGrid => Box::new(GridOctetSolver { extrapolate: false }),
            Method::Window {
                width_s,
                degree,
                alignment,
            } => Box::new(RunningWindowSolver::new(WindowSolver {
                width: ClockDuration::from_seconds_f64(width_s).unwrap_or(ClockDuration::ZERO),
                degree,
                alignment,
            })),
            Method::Filter(_) => Box::new(FilterSolver),
        }
    }
}

/// An arrival that cannot be used at all.
#[derive(Debug, Error, PartialEq)]
pub enum ArrivalError {
    /// Source index outside the frame.
    #[error("arrival for source #{0}, but the frame has only {1} sources")]
    UnknownSource(usize, usize),
    /// Sigma not positive and finite.
    #[error("arrival sigma {0} s must be positive and finite")]
    BadSigma(f64),
    /// Arrived after the fixes it belonged to were made.
    #[error("arrival at {0} s is older than the data already solved; it was dropped")]
    Late(f64),
    /// Too far ahead of every other arrival: quarantined.
    #[error("arrival at {clock_s} s is {lead_s} s ahead of the newest accepted arrival (limit {max_s} s, input.max_lead_s); quarantined as a clock fault")]
    TooFarAhead {
        /// Its clock reading, s.
        clock_s: f64,
        /// How far ahead, s.
        lead_s: f64,
        /// The limit, s.
        max_s: f64,
    },
}

/// Counters for diagnostics.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SourceStats {
    /// Arrivals accepted.
    pub accepted: u64,
    /// Arrivals rejected (duplicates, off-grid, out of order).
    pub rejected: u64,
    /// Pulses missing between accepted ones.
    pub missing: u64,
    /// Cycle slips / tracking resets.
    pub slips: u64,
    /// Late arrivals dropped.
    pub late: u64,
    /// Newest arrival clock.
    pub newest: Option<ClockTime>,
}

/// One scheduled fix: its epoch and what came of it.
#[derive(Debug)]
pub struct FixAttempt {
    /// The grid epoch (the fix itself may be at a later event: the paper's
    /// octet solves at a reception of its reference source).
    pub epoch: ClockTime,
    /// The fix, or why there is none.
    pub result: Result<Fix, SolveError>,
}

/// The navigator.
pub struct Navigator {
    frame: NullFrame,
    cfg: NavConfig,
    solver: Box<dyn Solver>,
    trackers: Vec<SourceTracker>,
    stats: Vec<SourceStats>,
    newest_any: Option<ClockTime>,
    first_reception: Option<ClockTime>,
    next_epoch: Option<ClockTime>,
    interval: ClockDuration,
    absolute: Option<bool>,
    origin: Option<Vec<(f64, f64)>>,
    prior: Option<Prior>,
    solved_until: Option<ClockTime>,
    /// Event epoch of the last attempted fix: a grid epoch whose event is
    /// the same (the octet's reference reception, with a grid finer than
    /// its period) is skipped, so fix epochs strictly increase.
    last_event: Option<ClockTime>,
    /// The last grid epoch attempted: the next attempt waits for data newer
    /// than it.
    last_attempt: Option<ClockTime>,
    /// Quarantined far-ahead arrivals in a row (source, clock): when enough
    /// distinct sources agree, the data really moved on.
    far_ahead: Vec<(usize, ClockTime)>,
    /// `cfg.stale_after_s` and `cfg.max_lead()` as durations, converted once
    /// (they are read at every arrival).
    stale: ClockDuration,
    max_lead: ClockDuration,
    /// Each source's latest restart (slip or renumbering) not yet part of
    /// a resolved clock step.
    restarts: Vec<Option<Restart>>,
    /// The latest clock step resolved: (first reading after it, step s).
    clock_step: Option<(ClockTime, f64)>,
    /// Clock steps resolved so far.
    clock_steps: u64,
    /// Each source's RAIM hysteresis.
    raim: Vec<RaimState>,
    /// Sources excluded by RAIM hysteresis so far (events).
    raim_exclusions: u64,
    /// The filter, when it is the method.
    filter: Option<FilterRun>,
    /// The octet's event last found: for (grid epoch, reference source,
    /// the reference history's revision), asked again at every arrival
    /// while the other sources' data come in.
    event_memo: Option<((ClockTime, usize, u64), Option<EventEpoch>)>,
    /// A source with a pulse in (previous attempt, next epoch]: for
    /// ((previous attempt, next epoch), source, its history's edit count).
    data_memo: Option<((ClockTime, ClockTime), usize, u64)>,
}

/// A source's restart, for clock-step detection.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Restart {
    /// The first pulse of the new segment.
    at: ClockTime,
    /// The last pulse of the old one (a step lies between the two).
    before: Option<ClockTime>,
    /// Numbered pulses: how much later the new segment's pulses came than
    /// their numbers predict from the old segment, s.
    late_s: Option<f64>,
}

impl Navigator {
    /// A navigator for `frame` with `cfg` (validated).
    pub fn new(frame: NullFrame, cfg: NavConfig) -> Result<Navigator, ConfigError> {
        cfg.validate()?;
        let trackers = frame
            .sources()
            .iter()
            .map(|s| SourceTracker::new(s.period_s(), cfg.tracker))
            .collect();
        let interval = ClockDuration::from_seconds_f64(cfg.fix_interval_s)
            .map_err(|_| invalid("fix_interval_s", cfg.fix_interval_s, "must be finite"))?;
        let n_sources = frame.len();
        let filter = match cfg.method {
            Method::Filter(f) => Some(FilterRun::for_navigator(f, &frame, &cfg)?),
            _ => None,
        };
        Ok(Navigator {
            stats: vec![SourceStats::default(); frame.len()],
            solver: cfg.solver(),
            frame,
            trackers,
            newest_any: None,
            first_reception: None,
            next_epoch: None,
            interval,
            absolute: None,
            origin: None,
            prior: None,
            solved_until: None,
            last_event: None,
            last_attempt: None,
            far_ahead: Vec::new(),
            stale: ClockDuration::from_seconds_f64(cfg.stale_after_s)
                .unwrap_or(ClockDuration::ZERO),
            max_lead: cfg.max_lead(),
            restarts: vec![None; n_sources],
            clock_step: None,
            clock_steps: 0,
            raim: vec![RaimState::default(); n_sources],
            raim_exclusions: 0,
            filter,
            event_memo: None,
            data_memo: None,
            cfg,
        })
    }

    /// A navigator for a new frame and configuration that keeps what the
    /// old one learned about the sources it shares with the new frame: a
    /// source whose name and model (frequency, direction) are unchanged keeps
    /// its pulse history, counters and origin offset, so the next grid epoch
    /// is solved in the new frame without waiting for a new window. Dropping
    /// sources or changing solver settings therefore takes effect at the next
    /// fix. When the new frame has a source the old one lacks (or changed),
    /// and the coordinates are relative to the first reception, that source
    /// has no origin: the navigator then starts afresh (fixes resume after
    /// one window). Validation failures leave `self` untouched.
    pub fn reconfigured(&self, frame: NullFrame, cfg: NavConfig) -> Result<Navigator, ConfigError> {
        let mut next = Navigator::new(frame, cfg)?;
        let same_tracking = self.cfg.tracker == next.cfg.tracker;
        let mut map = Vec::with_capacity(next.frame.len());
        for s in next.frame.sources() {
            let old = self
                .frame
                .id_of(&s.name)
                .filter(|id| self.frame.source(*id) == s && same_tracking);
            map.push(old.map(|id| id.0));
        }
        let all_known = map.iter().all(|m| m.is_some());
        let relative = self.absolute == Some(false);
        if self.first_reception.is_none() || (relative && !all_known) {
            return Ok(next);
        }
        for (i, m) in map.iter().enumerate() {
            if let Some(j) = *m {
                next.trackers[i] = self.trackers[j].clone();
                next.stats[i] = self.stats[j].clone();
                next.restarts[i] = self.restarts[j];
                next.raim[i] = self.raim[j];
            }
        }
        next.clock_step = self.clock_step;
        next.clock_steps = self.clock_steps;
        next.raim_exclusions = self.raim_exclusions;
        next.newest_any = self.newest_any;
        next.first_reception = self.first_reception;
        next.absolute = self.absolute;
        next.origin = self
            .origin
            .as_ref()
            .map(|o| map.iter().map(|m| m.map_or((0.0, 0.0), |j| o[j])).collect());
        next.prior = self.prior;
        next.solved_until = self.solved_until;
        next.last_event = self.last_event;
        next.last_attempt = self.last_attempt;
        // Keep the grid: the next epoch is the old next epoch, on the new
        // interval's grid from there.
        next.next_epoch = self.next_epoch;
        if all_known
            && self.cfg.method == next.cfg.method
            && self.frame.sources() == next.frame.sources()
        {
            next.filter = self.filter.clone();
        }
        Ok(next)
    }

    /// The frame in use.
    pub fn frame(&self) -> &NullFrame {
        &self.frame
    }

    /// The configuration in use.
    pub fn config(&self) -> &NavConfig {
        &self.cfg
    }

    /// Per-source counters.
    pub fn stats(&self) -> &[SourceStats] {
        &self.stats
    }

    /// The trackers (for inspection).
    pub fn trackers(&self) -> &[SourceTracker] {
        &self.trackers
    }

    /// The clock reading of the first arrival pushed.
    pub fn first_reception(&self) -> Option<ClockTime> {
        self.first_reception
    }

    /// The latest clock step resolved (the first reading after it, and the
    /// step in seconds), and how many so far.
    pub fn clock_steps(&self) -> (Option<(ClockTime, f64)>, u64) {
        (self.clock_step, self.clock_steps)
    }

    /// Each source's RAIM hysteresis state, and the exclusions so far.
    pub fn raim(&self) -> (&[RaimState], u64) {
        (&self.raim, self.raim_exclusions)
    }

    /// Whether fixes are absolute (pulse numbers) or relative to the first
    /// reception; `None` until decided.
    pub fn is_absolute(&self) -> Option<bool> {
        self.absolute
    }

    /// Feeds one arrival.
    pub fn push(&mut self, a: Arrival) -> Result<TrackOutcome, ArrivalError> {
        let n = self.frame.len();
        let i = a.source.0;
        if i >= n {
            return Err(ArrivalError::UnknownSource(i, n));
        }
        if !(a.sigma_s.is_finite() && a.sigma_s > 0.0) {
            return Err(ArrivalError::BadSigma(a.sigma_s));
        }
        if let Some(done) = self.solved_until {
            if a.clock + self.solver.lookback() < done {
                self.stats[i].late += 1;
                return Err(ArrivalError::Late(a.clock.seconds_f64()));
            }
        }
        self.check_lead(i, a.clock)?;
        if self.first_reception.is_none() {
            self.first_reception = Some(a.clock);
        }
        let before = self.trackers[i].history().back();
        let segment = self.trackers[i].segment();
        let out = self.trackers[i].push(a.clock, a.pulse, a.sigma_s);
        if self.trackers[i].segment() != segment {
            // The period observed before this arrival.
            let period = self.trackers[i].period_at_restart();
            self.note_restart(i, before, period);
        }
        let st = &mut self.stats[i];
        match &out {
            TrackOutcome::Accepted { missing, .. } => {
                st.accepted += 1;
                st.missing += (*missing).max(0) as u64;
            }
            TrackOutcome::Rejected(_) => st.rejected += 1,
            TrackOutcome::Slip(_) => {
                st.slips += 1;
                st.accepted += 1;
            }
        }
        let fresh = !matches!(out, TrackOutcome::Rejected(RejectReason::Duplicate(_)));
        if !matches!(out, TrackOutcome::Rejected(_)) || (self.filter.is_some() && fresh) {
            st.newest = Some(st.newest.map_or(a.clock, |t| t.max(a.clock)));
            self.newest_any = Some(self.newest_any.map_or(a.clock, |t| t.max(a.clock)));
        }
        if let Some(f) = self.filter.as_mut().filter(|_| fresh) {
            f.queue(a.source, a.clock, a.pulse, a.sigma_s);
        }
        Ok(out)
    }

    /// Records source `i`'s restart (its tracker began a new segment);
    /// `before` is its newest pulse of the old segment and `period` the
    /// period observed there.
    fn note_restart(&mut self, i: usize, before: Option<TrackedPulse>, period: f64) {
        let t = &self.trackers[i];
        let Some(first) = t.history().front() else {
            return;
        };
        let late_s = before.filter(|_| t.is_explicit()).map(|b| {
            (first.clock - b.clock).seconds_f64()
                - (i128::from(first.count) - i128::from(b.count)) as f64 * period
        });
        self.restarts[i] = Some(Restart {
            at: first.clock,
            before: before.map(|b| b.clock),
            late_s,
        });
    }

    /// A clock step inside a gap that a counted source counted across
    /// slips every other source; that one's counts after the gap are off by
    /// the step. When the slips show a step ([`step_span`]) and every live
    /// source that did not slip counted across a gap there, each of those
    /// restarts at its gap, so the step is resolved with all of them.
    fn restart_at_bridges(&mut self, live: &[usize]) {
        let spans: Vec<(ClockTime, ClockTime)> = live
            .iter()
            .filter_map(|&i| self.restarts[i])
            .map(|r| (r.before.unwrap_or(r.at), r.at))
            .collect();
        let quiet: Vec<usize> = live
            .iter()
            .copied()
            .filter(|&i| self.restarts[i].is_none())
            .collect();
        let Some((lo, hi)) = step_span(&spans, quiet.len()) else {
            return;
        };
        if !quiet
            .iter()
            .all(|&i| self.trackers[i].counted_across(lo, hi))
        {
            return;
        }
        for i in quiet {
            if let Some(b) = self.trackers[i].restart_at_bridge(lo, hi) {
                self.stats[i].slips += 1;
                self.restarts[i] = Some(Restart {
                    at: b.to,
                    before: Some(b.from),
                    late_s: None,
                });
            }
        }
    }

    /// A clock step before the relative origin was determined: the data
    /// before it are gone from every source (each restarted), so the
    /// coordinates start afresh at the first reception after the step.
    fn restart_before_origin(&mut self) {
        let Some(newest) = self.newest_any else {
            return;
        };
        let stale = self.stale;
        let live: Vec<usize> = (0..self.frame.len())
            .filter(|&i| self.stats[i].newest.is_some_and(|t| newest - t <= stale))
            .collect();
        self.restart_at_bridges(&live);
        let at = live
            .iter()
            .map(|&i| self.restarts[i].map(|r| r.at))
            .collect::<Option<Vec<_>>>()
            .and_then(|v| v.into_iter().min());
        let Some(at) = at.filter(|_| live.len() >= MIN_SOURCES) else {
            return;
        };
        for &i in &live {
            self.trackers[i].shift_counts(0);
            self.restarts[i] = None;
        }
        self.first_reception = Some(at);
    }

    /// A clock step: every live source restarted within `stale_after_s` of
    /// the newest arrival. Counted sources are then re-anchored together
    /// from the one step that fits them all ([`clock_step`]); numbered ones
    /// restarted by themselves, and agreeing on how late their pulses came
    /// makes it a step. An unresolved step is an error: no fix until it is
    /// resolved, since re-anchoring any source alone would be wrong.
    fn resolve_clock_step(&mut self, offsets: &[(f64, f64)]) -> Result<(), SolveError> {
        let Some(newest) = self.newest_any else {
            return Ok(());
        };
        let stale = self.stale;
        for r in self.restarts.iter_mut() {
            if r.is_some_and(|r| r.at + stale < newest) {
                *r = None;
            }
        }
        // The usual case, at every attempt: no restart pending.
        if self.restarts.iter().all(Option::is_none) {
            return Ok(());
        }
        let live: Vec<usize> = (0..self.frame.len())
            .filter(|&i| self.stats[i].newest.is_some_and(|t| newest - t <= stale))
            .collect();
        self.restart_at_bridges(&live);
        if live.len() < MIN_SOURCES || live.iter().any(|&i| self.restarts[i].is_none()) {
            return Ok(());
        }
        let at = live
            .iter()
            .filter_map(|&i| self.restarts[i].map(|r| r.at))
            .min()
            .unwrap_or(newest);
        let unanchored: Vec<usize> = live
            .iter()
            .copied()
            .filter(|&i| !self.trackers[i].is_anchored())
            .collect();
        if unanchored.is_empty() {
            let late: Vec<f64> = live
                .iter()
                .filter_map(|&i| self.restarts[i].and_then(|r| r.late_s))
                .collect();
            for &i in &live {
                self.restarts[i] = None;
            }
            if let Some(step) = agreed_step(&late, live.len()) {
                self.clock_step = Some((at, step));
                self.clock_steps += 1;
            }
            return Ok(());
        }
        let Some(prior) = self.prior else {
            return Err(SolveError::ClockStep {
                sources: unanchored.len(),
                why: crate::solver::reanchor::ClockStepError::NoPrior,
            });
        };
        // Shifts come back in the order of `preds`: keep each one's source.
        let (ids, preds): (Vec<usize>, Vec<PhasePrediction>) = unanchored
            .iter()
            .filter_map(|&i| {
                let p = self.trackers[i].history().back()?;
                Some((
                    i,
                    PhasePrediction::new(
                        &self.frame,
                        crate::source::SourceId(i),
                        &prior,
                        &p,
                        offsets[i].0,
                    ),
                ))
            })
            .unzip();
        let sol = clock_step(&preds, self.max_lead.seconds_f64()).map_err(|why| {
            SolveError::ClockStep {
                sources: unanchored.len(),
                why,
            }
        })?;
        for (&i, &shift) in ids.iter().zip(&sol.shifts) {
            self.trackers[i].shift_counts(shift);
        }
        for &i in &live {
            self.restarts[i] = None;
        }
        // A common outage without a step resolves to ~0: not a step.
        if sol.step_s.abs() > (6.0 * sol.sigma_s).max(1e-9) {
            self.clock_step = Some((at, sol.step_s));
            self.clock_steps += 1;
            // The prior now predicts at stepped readings.
            if let (Some(p), Ok(d)) = (
                self.prior.as_mut(),
                ClockDuration::from_seconds_f64(sol.step_s),
            ) {
                p.epoch += d;
            }
        }
        Ok(())
    }

    /// Quarantines an arrival too far ahead of the newest accepted one,
    /// unless it completes a run of far-ahead arrivals from `MIN_SOURCES`
    /// distinct sources within the limit of each other (the data really
    /// jumped: a resumed recording).
    fn check_lead(&mut self, i: usize, clock: ClockTime) -> Result<(), ArrivalError> {
        let Some(newest) = self.newest_any else {
            return Ok(());
        };
        let max = self.max_lead;
        if clock <= newest + max {
            self.far_ahead.clear();
            return Ok(());
        }
        if self
            .far_ahead
            .first()
            .is_some_and(|&(_, t)| clock > t + max || t > clock + max)
        {
            self.far_ahead.clear();
        }
        self.far_ahead.retain(|&(j, _)| j != i);
        self.far_ahead.push((i, clock));
        if self.far_ahead.len() >= MIN_SOURCES {
            self.far_ahead.clear();
            return Ok(());
        }
        Err(ArrivalError::TooFarAhead {
            clock_s: clock.seconds_f64(),
            lead_s: (clock - newest).seconds_f64(),
            max_s: max.seconds_f64(),
        })
    }

    /// The grid epoch to try next: epoch `e` is attempted only when some
    /// source has an arrival in `(e_prev, e]`, `e_prev` the previous
    /// attempted epoch; grid epochs without one are jumped over in one step
    /// (never enumerated). So there is at most one attempt per arrival,
    /// whatever the fix interval (1e-6 s on data every millisecond made a
    /// fix per microsecond), and as before when arrivals are denser than
    /// the grid. `None`: no arrival after the previous attempt.
    fn next_with_data(&mut self) -> Option<ClockTime> {
        let e = self.next_epoch?;
        let Some(prev) = self.last_attempt else {
            return Some(e);
        };
        // Fast path (no search): the newest pulse of each source with data
        // after `prev` bounds its oldest such pulse from above; usually that
        // already shows that no span is to be jumped.
        let newest_new = self
            .trackers
            .iter()
            .filter_map(|t| t.history().back_clock().filter(|&c| c > prev))
            .min();
        match newest_new {
            None => return None,
            Some(ub) if ub <= e => return Some(e),
            Some(_) => {}
        }
        // A source found with a pulse in (prev, e] still has it while its
        // history had nothing but appends (the usual case at every arrival
        // while a look-ahead fills).
        if let Some((key, i, edits)) = self.data_memo {
            if key == (prev, e) && self.trackers[i].history().edits() == edits {
                return Some(e);
            }
        }
        let mut oldest_new: Option<ClockTime> = None;
        for (i, t) in self.trackers.iter().enumerate() {
            let h = t.history();
            let k = h.partition_by_clock(|c| c <= prev);
            let Some(c) = h.get(k).map(|p| p.clock) else {
                continue;
            };
            if c <= e {
                self.data_memo = Some(((prev, e), i, h.edits()));
                return Some(e);
            }
            oldest_new = Some(oldest_new.map_or(c, |o| o.min(c)));
        }
        let oldest_new = oldest_new?;
        let step = self.interval.attos().max(1);
        let k = oldest_new.attos().div_euclid(step);
        let mut g = ClockTime::from_attos(k.saturating_mul(step));
        if g < oldest_new {
            g += self.interval;
        }
        Some(g.max(e))
    }

    /// The first grid epoch: a multiple of the interval at or after the first
    /// moment every source can have a full window.
    fn first_epoch(&self) -> Option<ClockTime> {
        let t0 = self.first_reception?;
        let start = t0 + self.solver.lookback();
        let k = start.attos().div_euclid(self.interval.attos().max(1));
        let mut e = ClockTime::from_attos(k * self.interval.attos());
        if e < start {
            e += self.interval;
        }
        Some(e)
    }

    /// The solver's event for grid epoch `grid` (itself, or the octet's
    /// reference reception) and the data it waits for.
    fn event_of(&mut self, grid: ClockTime) -> Option<EventEpoch> {
        if let Some(event) = self.solver.event_at_grid(grid) {
            return Some(event);
        }
        if self.cfg.method == Method::Octet {
            // What `OctetSolver::event_epoch` finds, without gathering the
            // histories, and found again only when the reference or its
            // history changed.
            let newest_any = self.newest_any.unwrap_or(grid);
            let reference =
                OctetSolver::reference_by(&self.frame, |i| self.is_usable(i, newest_any))?;
            let h = self.trackers[reference].history();
            let key = (grid, reference, h.revision());
            if let Some((k, event)) = self.event_memo {
                if k == key {
                    return event;
                }
            }
            let event = OctetSolver::event_in(h, grid);
            self.event_memo = Some((key, event));
            return event;
        }
        let hist: Vec<_> = self.trackers.iter().map(|t| t.history()).collect();
        let usable = self.usable(grid);
        self.solver.event_epoch(&self.frame, &hist, &usable, grid)
    }

    fn is_ready(&self, grid: ClockTime, event: Option<EventEpoch>) -> bool {
        let Some(newest_any) = self.newest_any else {
            return false;
        };
        let stale = self.stale;
        // No event in the data yet: wait, unless the data have moved on by
        // more than the staleness limit (then the attempt says why).
        let Some(event) = event else {
            return newest_any > grid + self.solver.lookahead() + stale;
        };
        let need = event.data_until;
        // Nothing can hide a source (the usual case): no prediction, no
        // vector per arrival.
        let hidden = if self.cfg.visibility.is_none() {
            Vec::new()
        } else {
            self.hidden_at(grid)
        };
        let mut live = 0;
        for (i, st) in self.stats.iter().enumerate() {
            if hidden.get(i).is_some_and(Option::is_some) {
                continue;
            }
            match st.newest {
                Some(t) if newest_any - t <= stale => {
                    live += 1;
                    if t <= need {
                        return false;
                    }
                }
                _ => {}
            }
        }
        live >= MIN_SOURCES || newest_any > need + stale
    }

    /// The filter's counters, when it is the method.
    pub fn filter_stats(&self) -> Option<crate::filter::FilterStats> {
        self.filter.as_ref().map(FilterRun::stats)
    }

    /// The filter's fixes: every grid epoch from the first arrival (or the
    /// initial epoch, if later) whose arrivals are all in (every source
    /// heard within `stale_after_s` of the newest arrival has passed it, or
    /// the newest arrival is more than that past it), or at the end every
    /// epoch up to the newest arrival. Gaps get fixes too: predictions,
    /// whose covariance grows.
    fn drain_filter(&mut self, at_end: bool) -> Vec<FixAttempt> {
        let mut out = Vec::new();
        let (Some(newest), Some(first)) = (self.newest_any, self.first_reception) else {
            return out;
        };
        // The filter needs absolute pulse numbers (checked per arrival).
        self.absolute = Some(true);
        if self.next_epoch.is_none() {
            let start = self
                .filter
                .as_ref()
                .and_then(FilterRun::initial_clock)
                .map_or(first, |c| c.max(first));
            let step = self.interval.attos().max(1);
            let mut e = ClockTime::from_attos(start.attos().div_euclid(step) * step);
            if e < start {
                e += self.interval;
            }
            self.next_epoch = Some(e);
        }
        while let Some(e) = self.next_epoch {
            let ready = if at_end {
                e <= newest
            } else {
                newest > e + self.stale
                    || self
                        .stats
                        .iter()
                        .filter_map(|s| s.newest)
                        .filter(|&t| newest - t <= self.stale)
                        .all(|t| t > e)
            };
            if !ready {
                break;
            }
            self.next_epoch = Some(e + self.interval);
            let Some(f) = self.filter.as_mut() else {
                break;
            };
            let result = f.fix_at(e, &self.frame, &self.cfg.propagation);
            self.solved_until = Some(e);
            self.last_attempt = Some(e);
            for t in &mut self.trackers {
                t.prune_before(e, self.cfg.tracker.period_fit_pulses + 2);
            }
            out.push(FixAttempt { epoch: e, result });
        }
        out
    }

    /// Fixes whose data are complete, in epoch order.
    pub fn drain_ready(&mut self) -> Vec<FixAttempt> {
        if self.filter.is_some() {
            return self.drain_filter(false);
        }
        let mut out = Vec::new();
        if self.next_epoch.is_none() {
            self.next_epoch = self.first_epoch();
        }
        while let Some(e) = self.next_with_data() {
            self.next_epoch = Some(e);
            let event = self.event_of(e);
            if !self.is_ready(e, event) {
                break;
            }
            self.next_epoch = Some(e + self.interval);
            match self.attempt_new(e, event) {
                Some(a) => out.push(a),
                None => self.skip_past_last_event(),
            }
        }
        out
    }

    /// After a grid epoch skipped because its event was the last one: every
    /// grid epoch up to that event maps to it too (the octet's event is the
    /// reference's first reception at or after the grid epoch), so go on
    /// from the first grid epoch past it in O(1) instead of stepping
    /// through them (a far-future reception made that unbounded).
    fn skip_past_last_event(&mut self) {
        let (Some(last), Some(next)) = (self.last_event, self.next_epoch) else {
            return;
        };
        let step = self.interval.attos().max(1);
        let k = last.attos().div_euclid(step).saturating_add(1);
        let past = ClockTime::from_attos(k.saturating_mul(step));
        self.next_epoch = Some(next.max(past));
    }

    /// The attempt for grid epoch `grid`, unless its event is the one of the
    /// previous attempt.
    fn attempt_new(&mut self, grid: ClockTime, event: Option<EventEpoch>) -> Option<FixAttempt> {
        if let Some(ev) = event {
            if self.last_event.is_some_and(|last| ev.epoch <= last) {
                return None;
            }
            self.last_event = Some(ev.epoch);
        }
        Some(self.attempt(grid))
    }

    /// At the end of the data: the remaining grid epochs up to the newest
    /// arrival, with whatever data there is (centred windows shrink to one
    /// side, and their covariance says so).
    pub fn finish(&mut self) -> Vec<FixAttempt> {
        if self.filter.is_some() {
            return self.drain_filter(true);
        }
        let mut out = self.drain_ready();
        let Some(end) = self.newest_any else {
            return out;
        };
        while let Some(e) = self.next_with_data() {
            if e > end {
                break;
            }
            let event = self.event_of(e);
            self.next_epoch = Some(e + self.interval);
            match self.attempt_new(e, event) {
                Some(a) => out.push(a),
                None => self.skip_past_last_event(),
            }
        }
        out
    }

    fn decide_mode(&mut self) -> bool {
        if let Some(a) = self.absolute {
            return a;
        }
        let a = match self.cfg.origin {
            OriginMode::Absolute => true,
            OriginMode::FirstReception => false,
            // Only sources with arrivals count: an empty tracker says
            // nothing about numbering.
            OriginMode::Auto => {
                let heard: Vec<_> = self
                    .trackers
                    .iter()
                    .filter(|t| !t.history().is_empty())
                    .collect();
                !heard.is_empty() && heard.iter().all(|t| t.is_explicit())
            }
        };
        self.absolute = Some(a);
        a
    }

    /// Phase of each source at the first reception (relative origin).
    fn determine_origin(&mut self) -> Result<(), SolveError> {
        let Some(t0) = self.first_reception else {
            return Err(SolveError::NoArrivals);
        };
        // The origin estimate looks forward from the first reception: both
        // octets extrapolate each source linearly from its first two
        // receptions (as the paper's ext11 does for event 1); the window fits
        // [t0, t0 + W] (a centred window of twice the width, whose first half
        // is empty).
        let est: Box<dyn Solver> = match self.cfg.method {
            Method::Octet | Method::OctetGrid | Method::Filter(_) => {
                Box::new(GridOctetSolver { extrapolate: true })
            }
            Method::Window {
                width_s, degree, ..
            } => Box::new(WindowSolver {
                width: ClockDuration::from_seconds_f64(2.0 * width_s)
                    .unwrap_or(ClockDuration::ZERO),
                degree,
                alignment: Alignment::Centred,
            }),
        };
        let mut off = Vec::with_capacity(self.frame.len());
        let mut missing = Vec::new();
        let mut whole = Vec::with_capacity(self.frame.len());
        for (i, t) in self.trackers.iter().enumerate() {
            match est.estimate(t.history(), t0) {
                Ok(e) => {
                    // The integer part goes into the counts (exact), the
                    // fraction stays the offset: f64 keeps it to 1e-16
                    // cycle whatever the pulse numbers' magnitude.
                    let n = e.phase.to_f64().floor();
                    if n.abs() < 9.0e18 {
                        whole.push(n as i64);
                        off.push(((e.phase - crate::dd::Dd::from(n)).to_f64(), e.var));
                    } else {
                        whole.push(0);
                        off.push((e.phase.to_f64(), e.var));
                    }
                }
                Err(err) => {
                    missing.push((
                        self.frame.sources()[i].name.clone(),
                        SourceNote::NoPhase(err),
                    ));
                    off.push((f64::NAN, 0.0));
                }
            }
        }
        if !missing.is_empty() {
            return Err(SolveError::OriginUndetermined { missing });
        }
        for (t, n) in self.trackers.iter_mut().zip(whole) {
            t.rebase(-n);
        }
        self.origin = Some(off);
        Ok(())
    }

    /// Solves at one epoch now, with the data at hand (the paper's octet
    /// solves at the reference's first reception at or after `epoch`, which
    /// is then the fix's epoch).
    pub fn solve_at(&mut self, epoch: ClockTime) -> Result<Fix, SolveError> {
        let absolute = self.decide_mode();
        if !absolute && self.origin.is_none() {
            self.restart_before_origin();
            self.determine_origin()?;
        }
        let n = self.frame.len();
        let offsets = self.origin.clone().unwrap_or_else(|| vec![(0.0, 0.0); n]);
        self.resolve_clock_step(&offsets)?;
        let usable = self.usable(epoch);
        let result = self.solve_with(&usable, &offsets, absolute, epoch);
        let result = match result {
            // With too few anchored sources there is no current fix to
            // re-anchor from: try the previous one carried forward.
            Err(SolveError::TooFewSources { .. })
                if usable
                    .iter()
                    .zip(&self.trackers)
                    .any(|(u, t)| !u && !t.is_anchored()) =>
            {
                let prior = self.prior;
                match prior {
                    Some(prior) if self.reanchor(&prior, &offsets) => {
                        let usable = self.usable(epoch);
                        self.solve_with(&usable, &offsets, absolute, epoch)
                    }
                    _ => result,
                }
            }
            r => r,
        };
        let mut result = result;
        crate::visibility::classify(&mut result, &self.frame, &self.hidden_at(epoch));
        let mut fix = result?;
        fix.origin = match (absolute, self.first_reception) {
            (false, Some(clock)) => Origin::FirstReception { clock },
            _ => Origin::Absolute,
        };
        if let Some((at, by_s)) = self.clock_step {
            if fix.epoch - self.solver.lookback() <= at && at <= fix.epoch + self.solver.lookahead()
            {
                fix.status.add_clock_step(at, by_s);
            }
        }
        self.reanchor(&Prior::from_fix(&fix), &offsets);
        Ok(fix)
    }

    /// Why each source is expected silent at `epoch` (`None`: expected
    /// heard), from the previous fix carried forward.
    fn hidden_at(&self, epoch: ClockTime) -> Vec<Option<OccultReason>> {
        self.cfg.visibility.predict_all(
            &self.frame,
            self.prior.as_ref(),
            &self.cfg.propagation,
            epoch,
        )
    }

    fn usable(&self, epoch: ClockTime) -> Vec<bool> {
        let newest_any = self.newest_any.unwrap_or(epoch);
        (0..self.frame.len())
            .map(|i| self.is_usable(i, newest_any))
            .collect()
    }

    /// Whether source `i` enters a fix: anchored, not excluded by RAIM, and
    /// heard within `stale_after_s` of `newest_any`.
    fn is_usable(&self, i: usize, newest_any: ClockTime) -> bool {
        self.trackers[i].is_anchored()
            && !self.raim[i].excluded
            && self.stats[i]
                .newest
                .is_some_and(|t| newest_any - t <= self.stale)
    }

    fn solve_with(
        &self,
        usable: &[bool],
        offsets: &[(f64, f64)],
        absolute: bool,
        epoch: ClockTime,
    ) -> Result<Fix, SolveError> {
        let hist: Vec<_> = self.trackers.iter().map(|t| t.history()).collect();
        self.solver.solve(
            &self.frame,
            &hist,
            usable,
            offsets,
            absolute,
            epoch,
            self.prior.as_ref(),
            &self.cfg.combine,
            &self.cfg.propagation,
        )
    }

    /// After a slip, a counted source's new segment gets its integer offset
    /// from a fix (of the other sources, or the previous one carried
    /// forward), when the prediction is sure to well under a cycle and the
    /// pulse lies within 3 sigma and 0.2 cycle of an integer count
    /// ([`anchor_shift`]); until then it stays out of the solution. Returns
    /// whether any source was re-anchored.
    fn reanchor(&mut self, prior: &Prior, offsets: &[(f64, f64)]) -> bool {
        let mut any = false;
        for i in 0..self.frame.len() {
            if self.trackers[i].is_anchored() {
                continue;
            }
            let Some(p) = self.trackers[i].history().back() else {
                continue;
            };
            let id = crate::source::SourceId(i);
            let pred = PhasePrediction::new(&self.frame, id, prior, &p, offsets[i].0);
            if let Ok(shift) = anchor_shift(&pred, 0.0) {
                self.trackers[i].shift_counts(shift);
                self.restarts[i] = None;
                any = true;
            }
        }
        any
    }

    /// Marks the sources RAIM kept out of `fix` (if there is one), then
    /// counts each source's test: a source kept out is estimated by itself,
    /// so it can come back even while there is no fix. A source is kept
    /// out only while at least four others are in.
    fn update_raim(&mut self, epoch: ClockTime, mut fix: Option<&mut Fix>) {
        let cfg = self.cfg.raim;
        let alpha = self.cfg.combine.chi2_alpha;
        for i in 0..self.frame.len() {
            let st = self.raim[i];
            let failed = if st.excluded {
                if let Some(r) = fix.as_deref_mut().and_then(|f| f.sources.get_mut(i)) {
                    r.note = SourceNote::RaimExcluded {
                        exclude_after: cfg.exclude_after,
                        passes: st.passes,
                        readmit_after: cfg.readmit_after,
                    };
                }
                self.solver
                    .estimate_source(i, self.trackers[i].history(), epoch)
                    .ok()
                    .map(|e| e.fit_chi2 > crate::solver::chi2::chi2_threshold(e.fit_dof, alpha))
            } else {
                fix.as_deref().and_then(|f| failed_in(f, i, alpha))
            };
            let Some(failed) = failed else {
                continue;
            };
            let mut next = self.raim[i];
            next.record(failed, &cfg);
            let others_in = self
                .raim
                .iter()
                .enumerate()
                .filter(|(j, r)| *j != i && !r.excluded)
                .count();
            if next.excluded && !st.excluded {
                if others_in < MIN_SOURCES {
                    next.excluded = false;
                } else {
                    self.raim_exclusions += 1;
                }
            }
            self.raim[i] = next;
        }
    }

    fn attempt(&mut self, epoch: ClockTime) -> FixAttempt {
        let mut result = self.solve_at(epoch);
        let at = result.as_ref().map_or(epoch, |f| f.epoch);
        self.update_raim(at, result.as_mut().ok());
        if let Ok(f) = &result {
            self.prior = Some(Prior::from_fix(f));
        }
        self.solved_until = Some(epoch);
        self.last_attempt = Some(epoch);
        if self.origin.is_some() || self.absolute == Some(true) {
            let keep_from = epoch - self.solver.lookback();
            for t in &mut self.trackers {
                t.prune_before(keep_from, self.cfg.tracker.period_fit_pulses + 2);
            }
        }
        FixAttempt { epoch, result }
    }
}

/// The step on which numbered sources agree: every one of the `n` live
/// sources' pulses came late by the same amount (the median, each within
/// 1 ms + 1e-3 of it), and by more than 1 µs. `None`: a renumbering.
fn agreed_step(late_s: &[f64], n: usize) -> Option<f64> {
    if late_s.len() < n || n == 0 {
        return None;
    }
    let mut v = late_s.to_vec();
    v.sort_by(f64::total_cmp);
    let m = v[v.len() / 2];
    let tol = 1e-3 + 1e-3 * m.abs();
    (m.abs() > 1e-6 && v.iter().all(|x| (x - m).abs() <= tol)).then_some(m)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::scenario::Scenario;

    /// Six pulsars, one pulse each per second, 40 s; arrivals in clock order.
    fn leo() -> (NullFrame, Vec<Arrival>) {
        let sim = Scenario::leo().duration_s(40.0).seed(11).build().unwrap();
        let mut a = sim.arrivals.clone();
        a.sort_by_key(|a| a.clock);
        (sim.frame, a)
    }

    /// The default: a 10 s trailing window of degree 2, a fix every second.
    fn cfg() -> NavConfig {
        NavConfig::default()
    }

    fn feed(nav: &mut Navigator, arrivals: &[Arrival]) -> Vec<FixAttempt> {
        let mut out = Vec::new();
        for a in arrivals {
            let _ = nav.push(*a);
            out.extend(nav.drain_ready());
        }
        out
    }

    #[test]
    fn reconfigured_drops_a_source_and_keeps_the_others_histories() {
        let (frame, arrivals) = leo();
        let half = arrivals.partition_point(|a| a.clock.seconds_f64() < 20.0);
        let mut nav = Navigator::new(frame.clone(), cfg()).unwrap();
        let before = feed(&mut nav, &arrivals[..half]);
        assert!(before.iter().any(|f| f.result.is_ok()));
        let dropped = frame.sources()[4].name.clone();
        let kept: Vec<_> = frame
            .sources()
            .iter()
            .filter(|s| s.name != dropped)
            .cloned()
            .collect();
        let new_frame = NullFrame::new(kept).unwrap();
        let mut next = nav.reconfigured(new_frame.clone(), cfg()).unwrap();
        assert_eq!(next.frame().len(), 5);
        assert!(next.frame().id_of(&dropped).is_none());
        for (i, s) in next.frame().sources().iter().enumerate() {
            let j = frame.id_of(&s.name).unwrap().0;
            assert_eq!(
                next.trackers()[i].history(),
                nav.trackers()[j].history(),
                "{}",
                s.name
            );
            assert!(!next.trackers()[i].history().is_empty());
            assert_eq!(next.stats()[i], nav.stats()[j]);
        }
        // The next epoch is solved at once in the new frame (no new window
        // to wait for), without the dropped source.
        let rest: Vec<Arrival> = arrivals[half..]
            .iter()
            .filter(|a| frame.source(a.source).name != dropped)
            .map(|a| Arrival {
                source: new_frame.id_of(&frame.source(a.source).name).unwrap(),
                ..*a
            })
            .collect();
        let after = feed(&mut next, &rest);
        let last_before = before.last().unwrap().epoch;
        let first = after.first().expect("a fix after the change");
        assert_eq!(first.epoch.seconds_f64(), last_before.seconds_f64() + 1.0);
        let fix = first.result.as_ref().unwrap();
        assert_eq!(fix.sources.len(), 5);
        assert_eq!(fix.n_used(), 5);
    }

    #[test]
    fn an_invalid_reconfiguration_leaves_the_navigator_untouched() {
        let (frame, arrivals) = leo();
        let half = arrivals.partition_point(|a| a.clock.seconds_f64() < 20.0);
        let mut reference = Navigator::new(frame.clone(), cfg()).unwrap();
        let mut nav = Navigator::new(frame.clone(), cfg()).unwrap();
        let mut fixes_ref = feed(&mut reference, &arrivals[..half]);
        let mut fixes = feed(&mut nav, &arrivals[..half]);
        let history: Vec<_> = nav.trackers().iter().map(|t| t.history().clone()).collect();
        let bad = NavConfig {
            fix_interval_s: -1.0,
            ..cfg()
        };
        assert!(nav.reconfigured(frame.clone(), bad).is_err());
        let bad_degree = NavConfig {
            method: Method::Window {
                width_s: 10.0,
                degree: 99,
                alignment: Alignment::Trailing,
            },
            ..cfg()
        };
        assert!(nav.reconfigured(frame.clone(), bad_degree).is_err());
        assert_eq!(nav.frame().len(), 6);
        assert_eq!(nav.config(), &cfg());
        for (t, h) in nav.trackers().iter().zip(&history) {
            assert_eq!(t.history(), h);
        }
        // It goes on exactly as one that was never asked.
        fixes_ref.extend(feed(&mut reference, &arrivals[half..]));
        fixes.extend(feed(&mut nav, &arrivals[half..]));
        assert_eq!(fixes.len(), fixes_ref.len());
        for (a, b) in fixes.iter().zip(&fixes_ref) {
            assert_eq!(a.epoch, b.epoch);
            let (a, b) = (a.result.as_ref().unwrap(), b.result.as_ref().unwrap());
            assert_eq!(a.event.pos_m, b.event.pos_m);
        }
    }
}
