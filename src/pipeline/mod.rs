//! The one way through, for every front end: arrivals → admission →
//! per-source tracking and estimation (the [`Navigator`]) → fix policy →
//! outputs. The offline `solve`, the ROS node, `demo`, the tests and the
//! benchmarks all drive a [`Pipeline`]; each keeps only its own I/O.
//!
//! Pure core: no ROS, no I/O. Arrivals come in one at a time with their
//! source's *name* (as on the wire); outputs are typed: a [`Fix`] (with the
//! fix policy applied) or "no fix at this epoch" with its reason.

pub mod admission;
pub mod config;

use std::collections::VecDeque;

pub use admission::{Admitted, Counters, Refusal};
pub use config::{FrameError, PipelineConfig, DEFAULT_HOLD_LIMIT};

use crate::arrival::Arrival;
use crate::engine::{ArrivalError, ConfigError, FixAttempt, Navigator};
use crate::frame::NullFrame;
use crate::solver::{Fix, FixStatus, Invalidity, SolveError};
use crate::source::Source;
use crate::time::ClockTime;
use crate::tracker::{SlipReason, TrackOutcome};

/// One arrival as a front end sees it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ArrivalIn<'a> {
    /// The source's name.
    pub source: &'a str,
    /// Receiver clock reading of the reception.
    pub clock: ClockTime,
    /// Pulse number, when the input has one.
    pub pulse: Option<i64>,
    /// Timing sigma, s (0: unknown, take the configured default).
    pub sigma_s: f64,
}

/// What the pipeline yields. Almost every output is a fix, so the fix is
/// held inline rather than boxed.
#[allow(clippy::large_enum_variant)]
#[derive(Debug, PartialEq)]
pub enum Output {
    /// A fix (any status).
    Fix(Fix),
    /// No fix at this grid epoch, and why.
    NoFix {
        /// The grid epoch.
        epoch: ClockTime,
        /// Why.
        reason: SolveError,
    },
}

/// Why the pipeline cannot be built or changed.
#[derive(Debug, thiserror::Error, Clone, PartialEq)]
pub enum PipelineError {
    /// The frame cannot be made.
    #[error(transparent)]
    Frame(#[from] FrameError),
    /// The navigator settings are invalid.
    #[error("navigator settings: {0}")]
    Config(String),
}

impl From<ConfigError> for PipelineError {
    fn from(e: ConfigError) -> Self {
        PipelineError::Config(e.to_string())
    }
}

/// How an offered source set was taken.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum FrameOffer {
    /// It made the frame (held-back arrivals were pushed).
    Adopted,
    /// Ignored: the configured sources define the frame.
    ConfiguredSourcesWin,
    /// Ignored: the same as the one already in use.
    Same,
    /// Ignored: it differs from the first one, which defines the frame.
    Differs,
}

struct Held {
    source: String,
    clock: ClockTime,
    pulse: Option<i64>,
    sigma_s: f64,
}

/// The navigation pipeline.
pub struct Pipeline {
    cfg: PipelineConfig,
    nav: Option<Navigator>,
    /// The sources of the first source set offered (empty: none yet).
    input_sources: Vec<Source>,
    held: VecDeque<Held>,
    counters: Counters,
}

impl Pipeline {
    /// A pipeline; its frame is the configured sources', or unknown until
    /// [`Pipeline::offer_sources`] when none are configured.
    pub fn new(cfg: PipelineConfig) -> Result<Pipeline, PipelineError> {
        cfg.nav.validate()?;
        let nav = if cfg.sources.is_empty() {
            None
        } else {
            Some(navigator(&cfg, &[])?)
        };
        Ok(Pipeline {
            cfg,
            nav,
            input_sources: Vec::new(),
            held: VecDeque::new(),
            counters: Counters::default(),
        })
    }

    /// A pipeline that keeps what this one learned (see
    /// [`Navigator::reconfigured`]) under a new configuration; `self` is
    /// untouched when the new one is refused.
    pub fn reconfigured(&self, cfg: PipelineConfig) -> Result<Pipeline, PipelineError> {
        cfg.nav.validate()?;
        let known = !cfg.sources.is_empty() || !self.input_sources.is_empty();
        let nav = match (known, &self.nav) {
            (false, _) => None,
            (true, Some(old)) => {
                let frame = frame_of(&cfg, &self.input_sources)?;
                Some(old.reconfigured(frame, cfg.nav.clone())?)
            }
            (true, None) => Some(navigator(&cfg, &self.input_sources)?),
        };
        Ok(Pipeline {
            cfg,
            nav,
            input_sources: self.input_sources.clone(),
            held: VecDeque::new(),
            counters: self.counters,
        })
    }

    /// Moves the held-back arrivals of `old` into `self` and pushes them if
    /// the frame is now known (after [`Pipeline::reconfigured`]).
    pub fn take_held_from(&mut self, old: &mut Pipeline, out: &mut Vec<Output>) {
        self.held = std::mem::take(&mut old.held);
        self.release_held(out);
    }

    /// The configuration.
    pub fn config(&self) -> &PipelineConfig {
        &self.cfg
    }

    /// The navigator, once the frame is known.
    pub fn navigator(&self) -> Option<&Navigator> {
        self.nav.as_ref()
    }

    /// The null frame, once known.
    pub fn frame(&self) -> Option<&NullFrame> {
        self.nav.as_ref().map(Navigator::frame)
    }

    /// Refusals so far, by kind.
    pub fn counters(&self) -> &Counters {
        &self.counters
    }

    /// Arrivals held back waiting for the frame.
    pub fn held(&self) -> usize {
        self.held.len()
    }

    /// Counts a refusal found by the front end at its own boundary (a
    /// message that did not decode, a clock reading out of range).
    pub fn refuse(&mut self, r: Refusal) -> Refusal {
        self.counters.count(&r);
        r
    }

    /// A source set from the input. The first one makes the frame when no
    /// sources are configured; the arrivals held back are then pushed, and
    /// whatever fixes they complete go to `out`.
    pub fn offer_sources(
        &mut self,
        sources: Vec<Source>,
        out: &mut Vec<Output>,
    ) -> Result<FrameOffer, PipelineError> {
        if !self.cfg.sources.is_empty() {
            return Ok(FrameOffer::ConfiguredSourcesWin);
        }
        if !self.input_sources.is_empty() {
            return Ok(if self.input_sources == sources {
                FrameOffer::Same
            } else {
                FrameOffer::Differs
            });
        }
        self.nav = Some(navigator(&self.cfg, &sources)?);
        self.input_sources = sources;
        self.release_held(out);
        Ok(FrameOffer::Adopted)
    }

    fn release_held(&mut self, out: &mut Vec<Output>) {
        if self.nav.is_none() {
            return;
        }
        while let Some(h) = self.held.pop_front() {
            let a = ArrivalIn {
                source: &h.source,
                clock: h.clock,
                pulse: h.pulse,
                sigma_s: h.sigma_s,
            };
            // Refusals are counted inside; the caller saw "held" already.
            let _ = self.push(a, out);
        }
    }

    /// One arrival. Fixes it completes go to `out`.
    pub fn push(&mut self, a: ArrivalIn<'_>, out: &mut Vec<Output>) -> Result<Admitted, Refusal> {
        let r = self.admit(a, out);
        if let Err(e) = &r {
            self.counters.count(e);
        }
        r
    }

    fn admit(&mut self, a: ArrivalIn<'_>, out: &mut Vec<Output>) -> Result<Admitted, Refusal> {
        let Some(nav) = self.nav.as_mut() else {
            if self.held.len() >= self.cfg.hold_limit {
                return Err(Refusal::NoFrame(self.held.len()));
            }
            self.held.push_back(Held {
                source: a.source.to_string(),
                clock: a.clock,
                pulse: a.pulse,
                sigma_s: a.sigma_s,
            });
            return Ok(Admitted::Held);
        };
        let Some(id) = nav.frame().id_of(a.source) else {
            if self.cfg.exclude.iter().any(|x| x == a.source) {
                return Ok(Admitted::Excluded);
            }
            return Err(Refusal::UnknownSource {
                name: a.source.to_string(),
                known: nav
                    .frame()
                    .sources()
                    .iter()
                    .map(|s| s.name.as_str())
                    .collect::<Vec<_>>()
                    .join(", "),
            });
        };
        let sigma_s = self
            .cfg
            .effective_sigma(a.sigma_s)
            .ok_or(Refusal::BadSigma(a.sigma_s))?;
        let outcome = nav
            .push(Arrival {
                source: id,
                clock: a.clock,
                pulse: a.pulse,
                sigma_s,
            })
            .map_err(|e| match e {
                ArrivalError::Late(t) => Refusal::Late(t),
                ArrivalError::TooFarAhead {
                    clock_s, lead_s, ..
                } => Refusal::TooFarAhead { clock_s, lead_s },
                ArrivalError::BadSigma(s) => Refusal::BadSigma(s),
                ArrivalError::UnknownSource(..) => Refusal::UnknownSource {
                    name: a.source.to_string(),
                    known: String::new(),
                },
            });
        let ready = nav.drain_ready();
        self.emit(ready, out);
        match outcome? {
            TrackOutcome::Accepted { .. } => Ok(Admitted::Tracked),
            TrackOutcome::Rejected(r) => Err(Refusal::Tracker(r)),
            TrackOutcome::Slip(s) => {
                if matches!(s, SlipReason::ClockBackwards { .. }) {
                    self.counters.time_backwards += 1;
                }
                Ok(Admitted::Slip(s))
            }
        }
    }

    /// At the end of the data: the remaining epochs, with what there is.
    pub fn finish(&mut self, out: &mut Vec<Output>) {
        if let Some(nav) = self.nav.as_mut() {
            let rest = nav.finish();
            self.emit(rest, out);
        }
    }

    fn emit(&self, attempts: Vec<FixAttempt>, out: &mut Vec<Output>) {
        for a in attempts {
            out.push(match a.result {
                Ok(mut fix) => {
                    // A filter fix does not rest on the sources of one
                    // epoch: its covariance says how good it is.
                    if fix.method != crate::solver::SolverKind::Filter {
                        apply_min_sources(self.cfg.min_sources, &mut fix);
                    }
                    Output::Fix(fix)
                }
                Err(reason) => Output::NoFix {
                    epoch: a.epoch,
                    reason,
                },
            });
        }
    }

    /// Runs a whole arrival sequence (already in the frame's source ids)
    /// and returns every output: the convenience for simulations, tests and
    /// benchmarks, which have [`Arrival`]s rather than names.
    pub fn run(&mut self, arrivals: &[Arrival], mut progress: impl FnMut(usize)) -> Vec<Output> {
        let mut out = Vec::new();
        let names: Vec<String> = self
            .frame()
            .map(|f| f.sources().iter().map(|s| s.name.clone()).collect())
            .unwrap_or_default();
        for (i, a) in arrivals.iter().enumerate() {
            let Some(name) = names.get(a.source.0) else {
                self.counters.unknown_source += 1;
                continue;
            };
            let _ = self.push(
                ArrivalIn {
                    source: name,
                    clock: a.clock,
                    pulse: a.pulse,
                    sigma_s: a.sigma_s,
                },
                &mut out,
            );
            if i % 4096 == 0 {
                progress(i);
            }
        }
        self.finish(&mut out);
        progress(arrivals.len());
        out
    }
}

/// The fixes among `outputs`.
pub fn fixes(outputs: Vec<Output>) -> Vec<Fix> {
    outputs
        .into_iter()
        .filter_map(|o| match o {
            Output::Fix(f) => Some(f),
            Output::NoFix { .. } => None,
        })
        .collect()
}

fn frame_of(cfg: &PipelineConfig, input: &[Source]) -> Result<NullFrame, PipelineError> {
    let kept = cfg.frame_sources(input)?;
    NullFrame::new(kept).map_err(|e| FrameError::Degenerate(e.to_string()).into())
}

fn navigator(cfg: &PipelineConfig, input: &[Source]) -> Result<Navigator, PipelineError> {
    Ok(Navigator::new(frame_of(cfg, input)?, cfg.nav.clone())?)
}

/// Marks a fix that used fewer than `min_sources` sources invalid.
fn apply_min_sources(min_sources: usize, fix: &mut Fix) {
    let n = fix.n_used();
    if n < min_sources && !matches!(fix.status, FixStatus::Invalid(_)) {
        fix.status = FixStatus::Invalid(Invalidity::TooFewSources {
            used: n,
            min: min_sources,
        });
    }
}

/// What came out of a pipeline, as front ends report it.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Tally {
    /// Fixes (any status).
    pub fixes: u64,
    /// Of which invalid.
    pub invalid: u64,
    /// Grid epochs without a fix.
    pub no_fix: u64,
    /// The first reason an epoch had no fix.
    pub first_no_fix: Option<String>,
    /// The latest reason an epoch had no fix, cleared by the next fix.
    pub last_no_fix: Option<String>,
}

impl Tally {
    /// Counts one output.
    pub fn note(&mut self, o: &Output) {
        match o {
            Output::Fix(f) => {
                self.fixes += 1;
                if matches!(f.status, FixStatus::Invalid(_)) {
                    self.invalid += 1;
                }
                self.last_no_fix = None;
            }
            Output::NoFix { epoch, reason } => {
                self.no_fix += 1;
                let why = format!("no fix at clock {} s: {reason}", epoch);
                if self.first_no_fix.is_none() {
                    self.first_no_fix = Some(why.clone());
                }
                self.last_no_fix = Some(why);
            }
        }
    }
}
