//! The filter as the navigator drives it: arrivals queue up as they come
//! (sources can reorder with noise); at each fix epoch that is ready, the
//! queued pulses up to it are processed in clock order, the state is
//! carried to the epoch and the fix is made.
//!
//! With `filter.initial.from: window_fix` a window solver (its own
//! [`Navigator`], trailing alignment) runs on the same arrivals until its
//! first OK fix; the filter starts there, from that fix's event and
//! covariance, and the window solver is dropped.

use nalgebra::{Matrix3, Matrix3x4, Vector3};

use super::config::InitialFrom;
use super::ekf::{EkfCounters, Processed, Start};
use super::measurement::PulseObservation;
use super::output::fix_of;
use super::{Ekf, FilterConfig, FilterError};
use crate::arrival::Arrival;
use crate::dd::Dd;
use crate::engine::{ConfigError, Method, NavConfig, Navigator};
use crate::frame::NullFrame;
use crate::gravity::Propagation;
use crate::solver::{Alignment, Fix, FixStatus, Origin, SolveError};
use crate::source::{SourceId, C_M_PER_S};
use crate::time::ClockTime;

/// Where the filter's start stands (the diagnostics say it).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub enum StartState {
    /// From `filter.initial.*`.
    #[default]
    Parameters,
    /// Waiting for the first OK window fix; `attempts` window fixes so far
    /// (none OK).
    WaitingForWindowFix {
        /// Window fix attempts so far.
        attempts: u64,
    },
    /// Started from the window fix at `clock`.
    FromWindowFix {
        /// Its epoch.
        clock: ClockTime,
        /// Its 3-D position sigma, m.
        sigma_position_m: f64,
        /// Whether its velocity came from the window's polynomial (else
        /// `filter.initial.velocity_mps` ± `sigma_velocity_mps`).
        window_velocity: bool,
    },
}

impl StartState {
    /// In words, for logs and diagnostics.
    pub fn describe(&self) -> String {
        match self {
            StartState::Parameters => "from the parameters filter.initial.*".into(),
            StartState::WaitingForWindowFix { attempts } => format!(
                "waiting for the first OK window fix (filter.initial.from window_fix; {attempts} window attempts so far)"
            ),
            StartState::FromWindowFix {
                clock,
                sigma_position_m,
                window_velocity,
            } => format!(
                "from the window fix at clock {:.6} s (3-D sigma {sigma_position_m:.3} m; velocity {})",
                clock.seconds_f64(),
                if *window_velocity {
                    "from the window's polynomial"
                } else {
                    "from filter.initial.velocity_mps"
                }
            ),
        }
    }
}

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
    /// Clock reading of the newest measurement processed.
    pub last_measurement: Option<ClockTime>,
    /// How the filter started (or waits to).
    pub start: StartState,
}

/// A queued arrival.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Queued {
    source: SourceId,
    clock: ClockTime,
    pulse: Option<i64>,
    sigma_s: f64,
}

/// The window solver of `filter.initial.from: window_fix`.
struct WindowBoot {
    frame: NullFrame,
    cfg: NavConfig,
    nav: Option<Box<Navigator>>,
    /// Window attempts so far, and the newest one's epoch.
    attempts: u64,
    attempted_until: Option<ClockTime>,
    /// Why the newest attempt gave no OK fix.
    why: Option<String>,
    /// Its first OK fix, until the filter reaches its epoch.
    found: Option<Fix>,
}

impl WindowBoot {
    fn new(
        frame: &NullFrame,
        nav: &NavConfig,
        f: &FilterConfig,
    ) -> Result<WindowBoot, ConfigError> {
        let cfg = NavConfig {
            method: Method::Window {
                width_s: f.window_start.width_s,
                degree: f.window_start.degree,
                alignment: Alignment::Trailing,
            },
            ..nav.clone()
        };
        let n = Navigator::new(frame.clone(), cfg.clone())?;
        Ok(WindowBoot {
            frame: frame.clone(),
            cfg,
            nav: Some(Box::new(n)),
            attempts: 0,
            attempted_until: None,
            why: None,
            found: None,
        })
    }

    /// The first OK fix with absolute coordinates among the attempts that
    /// are ready.
    fn poll(&mut self) {
        if self.found.is_some() {
            return;
        }
        let Some(nav) = self.nav.as_mut() else {
            return;
        };
        for a in nav.drain_ready() {
            self.attempts += 1;
            self.attempted_until = Some(a.epoch);
            match a.result {
                Ok(f) if f.status == FixStatus::Ok && f.origin == Origin::Absolute => {
                    self.found = Some(f);
                    return;
                }
                Ok(f) => {
                    self.why = Some(format!(
                        "the window fix at clock {:.6} s is not OK ({})",
                        a.epoch.seconds_f64(),
                        f.status_reason(&self.frame)
                    ))
                }
                Err(e) => self.why = Some(e.to_string()),
            }
        }
    }
}

impl Clone for WindowBoot {
    /// The window solver's pulse history and counters are kept (its
    /// reconfiguration to the same frame and settings).
    fn clone(&self) -> Self {
        WindowBoot {
            frame: self.frame.clone(),
            cfg: self.cfg.clone(),
            nav: self.nav.as_ref().and_then(|n| {
                n.reconfigured(self.frame.clone(), self.cfg.clone())
                    .ok()
                    .map(Box::new)
            }),
            attempts: self.attempts,
            attempted_until: self.attempted_until,
            why: self.why.clone(),
            found: self.found.clone(),
        }
    }
}

impl std::fmt::Debug for WindowBoot {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("WindowBoot")
            .field("attempts", &self.attempts)
            .field("attempted_until", &self.attempted_until)
            .field("found", &self.found.as_ref().map(|f| f.epoch))
            .finish()
    }
}

/// The filter's initial state from a window fix: its event and covariance,
/// its velocity and covariance when the polynomial gives one (degree ≥ 1),
/// else `filter.initial.velocity_mps` ± `sigma_velocity_mps`.
fn start_of(fix: &Fix, cfg: &FilterConfig) -> (Start, bool) {
    let u = fix.four_velocity;
    let mut j = Matrix3x4::zeros();
    for i in 0..3 {
        j[(i, 0)] = -C_M_PER_S * u[i + 1] / (u[0] * u[0]);
        j[(i, i + 1)] = C_M_PER_S / u[0];
    }
    let vc: Matrix3<f64> = j * fix.velocity_covariance * j.transpose();
    let usable = cfg.window_start.degree >= 1
        && fix.velocity_mps.iter().all(|x| x.is_finite())
        && vc.iter().all(|x| x.is_finite())
        && (0..3).all(|k| vc[(k, k)] > 0.0);
    let (v, vc) = if usable {
        (fix.velocity_mps, vc)
    } else {
        (
            Vector3::from(cfg.initial.velocity_mps),
            Matrix3::identity() * cfg.initial.sigma_velocity_mps.powi(2),
        )
    };
    let start = Start {
        clock: fix.epoch,
        t_s: fix.event.ct_m / Dd::from_f64(C_M_PER_S),
        position_m: fix.event.pos_m,
        velocity_mps: v,
        event_covariance: Some(fix.covariance),
        velocity_covariance: vc,
    };
    (start, usable)
}

/// The filter inside the navigator.
#[derive(Clone, Debug)]
pub struct FilterRun {
    cfg: FilterConfig,
    ekf: Option<Ekf>,
    queue: Vec<Queued>,
    stats: FilterStats,
    boot: Option<WindowBoot>,
}

impl FilterRun {
    /// A run that starts its filter at `cfg.initial` at the first fix.
    pub fn new(cfg: FilterConfig) -> FilterRun {
        FilterRun {
            cfg,
            ekf: None,
            queue: Vec::new(),
            stats: FilterStats::default(),
            boot: None,
        }
    }

    /// The run the navigator of `frame` with `nav` drives: with
    /// `filter.initial.from: window_fix`, a window solver with `nav`'s
    /// other settings runs alongside until its first OK fix.
    pub fn for_navigator(
        cfg: FilterConfig,
        frame: &NullFrame,
        nav: &NavConfig,
    ) -> Result<FilterRun, ConfigError> {
        let mut run = FilterRun::new(cfg);
        if cfg.initial_from == InitialFrom::WindowFix {
            run.boot = Some(WindowBoot::new(frame, nav, &cfg)?);
            run.stats.start = StartState::WaitingForWindowFix { attempts: 0 };
        }
        Ok(run)
    }

    /// The clock reading of the initial epoch (None while it is not known:
    /// a window fix to come).
    pub fn initial_clock(&self) -> Option<ClockTime> {
        match self.cfg.initial_from {
            InitialFrom::Parameters => ClockTime::from_seconds_f64(self.cfg.initial.clock_s).ok(),
            InitialFrom::WindowFix => self.ekf.as_ref().map(Ekf::clock),
        }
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
        if self.ekf.is_none() {
            if let Some(nav) = self.boot.as_mut().and_then(|b| b.nav.as_mut()) {
                // The window solver counts its own refusals; the filter's
                // are the navigator's.
                let _ = nav.push(Arrival {
                    source,
                    clock,
                    pulse,
                    sigma_s,
                });
            }
        }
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
            match self.cfg.initial_from {
                InitialFrom::Parameters => {
                    self.ekf = Some(
                        Ekf::new(self.cfg, frame.clone(), propagation.clone())
                            .map_err(SolveError::from)?,
                    );
                }
                InitialFrom::WindowFix => self.start_from_window(epoch, frame, propagation)?,
            }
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
                    self.stats.last_measurement = Some(q.clock);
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

    /// With `window_fix`: polls the window solver; once its first OK fix is
    /// at or before `epoch`, the filter starts from it (the arrivals up to
    /// it, which its window used, are dropped). Until then, why not.
    fn start_from_window(
        &mut self,
        epoch: ClockTime,
        frame: &NullFrame,
        propagation: &Propagation,
    ) -> Result<(), SolveError> {
        let ws = self.cfg.window_start;
        let Some(boot) = self.boot.as_mut() else {
            return Err(FilterError::WaitingForWindowFix {
                width_s: ws.width_s,
                degree: ws.degree,
                why: "the window solver could not be set up".into(),
            }
            .into());
        };
        if boot.nav.is_none() {
            boot.nav = Navigator::new(boot.frame.clone(), boot.cfg.clone())
                .ok()
                .map(Box::new);
        }
        boot.poll();
        self.stats.start = StartState::WaitingForWindowFix {
            attempts: boot.attempts,
        };
        let Some(fix) = boot.found.as_ref().filter(|f| f.epoch <= epoch) else {
            // Nothing before the newest window attempt can start the
            // filter: those arrivals go.
            if boot.found.is_none() {
                if let Some(until) = boot.attempted_until {
                    let k = self.queue.partition_point(|o| o.clock <= until);
                    self.stats.before_initial += k as u64;
                    self.queue.drain(..k);
                }
            }
            let why = match (&boot.found, &boot.why) {
                (Some(f), _) => format!(
                    "the first OK window fix is at clock {:.6} s, after this epoch",
                    f.epoch.seconds_f64()
                ),
                (None, Some(w)) => w.clone(),
                (None, None) => "no window fix yet".into(),
            };
            return Err(FilterError::WaitingForWindowFix {
                width_s: ws.width_s,
                degree: ws.degree,
                why,
            }
            .into());
        };
        let (start, window_velocity) = start_of(fix, &self.cfg);
        let sigma_position_m = fix.position_sigma().norm();
        let ekf = Ekf::with_start(self.cfg, frame.clone(), propagation.clone(), &start)?;
        let k = self.queue.partition_point(|o| o.clock <= start.clock);
        self.stats.before_initial += k as u64;
        self.queue.drain(..k);
        self.stats.start = StartState::FromWindowFix {
            clock: start.clock,
            sigma_position_m,
            window_velocity,
        };
        self.ekf = Some(ekf);
        self.boot = None;
        Ok(())
    }
}
