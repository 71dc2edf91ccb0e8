//! The extended Kalman filter: explicit initialisation, prediction along the
//! process model, one update per pulse arrival (Joseph form) behind the NIS
//! gate, and the divergence reset (back to the first failed measurement,
//! covariance widened, the failed measurements re-applied).

use nalgebra::{Matrix3, Matrix4, Vector3, Vector4};

use super::batch::{position_sigma, BatchArc, MAX_ARRIVALS};
use super::bodies::BodyPaths;
use super::config::{FilterConfig, ProcessModel};
use super::dynamics::Dynamics;
use super::measurement::{innovation, Innovation, PulseObservation};
use super::nis::{NisGate, Verdict};
use super::state::{pos, vel, Epoch0, Mat9, Vec9, CT, DRIFT, POS, RATE, VEL};
use super::FilterError;
use crate::dd::Dd;
use crate::frame::{Event, NullFrame};
use crate::gravity::Propagation;
use crate::source::C_M_PER_S;
use crate::time::ClockTime;

/// A divergence is taken for a receiver clock step only when the first
/// failed arrival misses by more than this many times what the state's own
/// uncertainty makes (its H P Hᵀ): a 1 µs step under a converged 100 ns
/// filter misses by ~75 of them, an orbit carried across a two-day outage
/// by ~3.
const CLOCK_STEP_MISS: f64 = 10.0;

/// What became of one measurement.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Processed {
    /// The observation.
    pub obs: PulseObservation,
    /// Its innovation.
    pub innovation: Innovation,
    /// Innovation variance H P Hᵀ + R, m².
    pub s_m2: f64,
    /// y² / S.
    pub nis: f64,
    /// The gate's verdict.
    pub verdict: Verdict,
    /// Residual after the update, m (the innovation when not applied).
    pub postfit_m: f64,
}

/// An initial state: an event at a clock reading, a velocity, and their
/// covariances.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Start {
    /// The clock reading.
    pub clock: ClockTime,
    /// Coordinate time at it, s.
    pub t_s: Dd,
    /// Position, m (the fixes' frame).
    pub position_m: Vector3<f64>,
    /// Coordinate velocity, m/s.
    pub velocity_mps: Vector3<f64>,
    /// Covariance of (ct, x, y, z), m²; None: `filter.initial.sigma_time_s`
    /// and `sigma_position_m`, uncorrelated in the state's own axes.
    pub event_covariance: Option<Matrix4<f64>>,
    /// Covariance of the velocity, (m/s)².
    pub velocity_covariance: Matrix3<f64>,
}

/// Counters for diagnostics.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct EkfCounters {
    /// Measurements judged.
    pub measurements: u64,
    /// Applied.
    pub applied: u64,
    /// Rejected by the NIS gate.
    pub rejected: u64,
    /// Kept out by hysteresis.
    pub kept_out: u64,
    /// Divergence resets.
    pub resets: u64,
    /// Arrivals applied by the batch orbit determination (before the
    /// hand-over to the sequential update).
    pub batch_solves: u64,
    /// Of which the Gauss-Newton iterations did not converge, or the solve
    /// failed (a singular arc, a model the ephemeris cannot answer): such an
    /// arrival takes the sequential update and the batch phase ends.
    pub batch_unconverged: u64,
}

#[derive(Clone, Debug)]
struct Snapshot {
    tau: ClockTime,
    s: Vec9,
    p: Mat9,
    failed: Vec<PulseObservation>,
}

/// The filter.
#[derive(Clone, Debug)]
pub struct Ekf {
    cfg: FilterConfig,
    frame: NullFrame,
    propagation: Propagation,
    dynamics: Dynamics,
    epoch0: Epoch0,
    /// Fixed reference position of `kinematic`, m.
    x0: Vector3<f64>,
    tau: ClockTime,
    s: Vec9,
    p: Mat9,
    gate: NisGate,
    snapshot: Option<Snapshot>,
    counters: EkfCounters,
    /// The batch arc while `filter.batch_until_sigma_m` holds.
    batch: Option<BatchArc>,
}

impl Ekf {
    /// A filter at `filter.initial.*`. `propagation` is the delay model; for
    /// `orbit` its ephemeris and time origin also give the central body.
    pub fn new(
        cfg: FilterConfig,
        frame: NullFrame,
        propagation: Propagation,
    ) -> Result<Ekf, FilterError> {
        cfg.validate()?;
        let i = cfg.initial;
        let clock = ClockTime::from_seconds_f64(i.clock_s).map_err(|_| {
            super::config_error(
                "filter.initial.clock_s",
                i.clock_s,
                "must be a clock reading below 1e18 s",
            )
        })?;
        let start = Start {
            clock,
            t_s: Dd::from_f64(i.time_s),
            position_m: Vector3::from(i.position_m),
            velocity_mps: Vector3::from(i.velocity_mps),
            event_covariance: None,
            velocity_covariance: Matrix3::identity() * i.sigma_velocity_mps.powi(2),
        };
        Ekf::with_start(cfg, frame, propagation, &start)
    }

    /// A filter at `start` (the settings' `initial` gives only the clock
    /// rate and its sigma, and, without an event covariance, the sigmas of
    /// time and position).
    pub fn with_start(
        cfg: FilterConfig,
        frame: NullFrame,
        propagation: Propagation,
        start: &Start,
    ) -> Result<Ekf, FilterError> {
        cfg.validate()?;
        let i = cfg.initial;
        let clock = start.clock;
        let epoch0 = Epoch0 {
            clock,
            t_s: start.t_s,
        };
        let paths = match cfg.process_model {
            ProcessModel::Orbit => Some(BodyPaths::new(
                &propagation,
                cfg.central_body,
                cfg.pole_of_date,
            )?),
            ProcessModel::Kinematic => None,
        };
        let dynamics = Dynamics::new(cfg, paths, epoch0)?;
        let x = start.position_m;
        let v = start.velocity_mps;
        let mut s = Vec9::zeros();
        let env = dynamics.environment(clock, &s)?;
        let (p_rel, v_rel, x0, v_ref) = match &env {
            Some(env) => (
                x - env.central_pos,
                v - env.central_vel,
                Vector3::zeros(),
                env.central_vel,
            ),
            None => (Vector3::zeros(), v, x, Vector3::zeros()),
        };
        for k in 0..3 {
            s[POS + k] = p_rel[k];
            s[VEL + k] = v_rel[k];
        }
        s[RATE] = C_M_PER_S * i.clock_rate;
        let mut p = Mat9::zeros();
        match &start.event_covariance {
            None => {
                p[(CT, CT)] = (C_M_PER_S * i.sigma_time_s).powi(2);
                for k in 0..3 {
                    p[(POS + k, POS + k)] = i.sigma_position_m.powi(2);
                }
            }
            Some(c) => {
                // The event (ct, x) is J s (see the fix's covariance): ct =
                // CT, x = reference + POS + (v_ref / c) CT; so s = J⁻¹ (ct, x).
                let mut j_inv = Matrix4::<f64>::identity();
                for k in 0..3 {
                    j_inv[(1 + k, 0)] = -v_ref[k] / C_M_PER_S;
                }
                let q = j_inv * c * j_inv.transpose();
                for a in 0..4 {
                    for b in 0..4 {
                        p[(CT + a, CT + b)] = q[(a, b)];
                    }
                }
            }
        }
        for a in 0..3 {
            for b in 0..3 {
                p[(VEL + a, VEL + b)] = start.velocity_covariance[(a, b)];
            }
        }
        p[(RATE, RATE)] = (C_M_PER_S * i.sigma_clock_rate).powi(2);
        p[(DRIFT, DRIFT)] = 0.0;
        if !s.iter().chain(p.iter()).all(|x| x.is_finite()) {
            return Err(FilterError::NotFinite {
                clock_s: clock.seconds_f64(),
            });
        }
        let gate = NisGate::new(cfg.nis, frame.len());
        let batch = (cfg.process_model == ProcessModel::Orbit
            && cfg.batch_until_sigma_m > 0.0
            && position_sigma(&p) > cfg.batch_until_sigma_m)
            .then(|| BatchArc::new(clock, s, p));
        Ok(Ekf {
            cfg,
            frame,
            propagation,
            dynamics,
            epoch0,
            x0,
            tau: clock,
            s,
            p,
            gate,
            snapshot: None,
            counters: EkfCounters::default(),
            batch,
        })
    }

    /// The settings.
    pub fn config(&self) -> &FilterConfig {
        &self.cfg
    }

    /// The frame.
    pub fn frame(&self) -> &NullFrame {
        &self.frame
    }

    /// Clock reading the state is at.
    pub fn clock(&self) -> ClockTime {
        self.tau
    }

    /// The state vector (see [`super::state`]).
    pub fn state(&self) -> &Vec9 {
        &self.s
    }

    /// Its covariance.
    pub fn covariance(&self) -> &Mat9 {
        &self.p
    }

    /// Counters.
    pub fn counters(&self) -> EkfCounters {
        self.counters
    }

    /// The gate.
    pub fn gate(&self) -> &NisGate {
        &self.gate
    }

    /// Whether the batch orbit determination is still on (before the
    /// hand-over).
    pub fn in_batch(&self) -> bool {
        self.batch.is_some()
    }

    /// Carries the state forward to clock reading `to` (never back).
    pub fn advance(&mut self, to: ClockTime) -> Result<(), FilterError> {
        if to > self.tau {
            self.dynamics
                .propagate(&mut self.s, &mut self.p, self.tau, to)?;
            self.tau = to;
        }
        if !self.s.iter().chain(self.p.iter()).all(|x| x.is_finite()) {
            return Err(FilterError::NotFinite {
                clock_s: self.tau.seconds_f64(),
            });
        }
        Ok(())
    }

    /// The process model.
    pub fn dynamics(&self) -> &Dynamics {
        &self.dynamics
    }

    /// The event, 4-velocity dr/dτ and the reference's velocity at the
    /// current state.
    pub fn kinematics(&self) -> Result<(Event, Vector4<f64>, Vector3<f64>), FilterError> {
        self.kinematics_at(self.tau, &self.s)
    }

    /// The event, 4-velocity dr/dτ and the reference's velocity of state
    /// `s` at clock reading `tau`.
    pub fn kinematics_at(
        &self,
        tau: ClockTime,
        s: &Vec9,
    ) -> Result<(Event, Vector4<f64>, Vector3<f64>), FilterError> {
        let env = self.dynamics.environment(tau, s)?;
        let g = self.dynamics.dt_dtau(s, env.as_ref());
        let (x_ref, v_ref) = match &env {
            Some(e) => (e.central_pos, e.central_vel),
            None => (self.x0, Vector3::zeros()),
        };
        let event = Event {
            ct_m: self.epoch0.ct_m(tau, s[CT]),
            pos_m: x_ref + pos(s),
        };
        let v = (v_ref + vel(s)) * g;
        Ok((event, Vector4::new(C_M_PER_S * g, v.x, v.y, v.z), v_ref))
    }

    /// The measurement of `obs` linearised at state `s` at the arrival's
    /// clock reading, without underweighting: its residual, row and
    /// variance.
    pub fn measurement_at(
        &self,
        obs: &PulseObservation,
        s: &Vec9,
    ) -> Result<Innovation, FilterError> {
        let (event, u, v_ref) = self.kinematics_at(obs.clock, s)?;
        innovation(&self.frame, &self.propagation, obs, &event, &u, &v_ref)
            .map_err(|e| FilterError::Ephemeris(e.to_string()))
    }

    /// The innovation of `obs` at the current state (no update).
    pub fn innovation(&self, obs: &PulseObservation) -> Result<(Innovation, f64), FilterError> {
        let (event, u, v_ref) = self.kinematics()?;
        let inn = innovation(&self.frame, &self.propagation, obs, &event, &u, &v_ref)
            .map_err(|e| FilterError::Ephemeris(e.to_string()))?;
        let hph = (inn.h.transpose() * self.p * inn.h)[0];
        // Underweighting (Lear): while the prior is far wider than the
        // measurement, the linear update overstates what one arrival tells
        // (the orbit's uncertainty is not Gaussian in Cartesian axes at tens
        // of km); a fraction of H P Hᵀ added to R keeps the filter honest
        // during convergence and vanishes once H P Hᵀ << R.
        // The batch phase re-linearises instead (and is not a linear
        // update): no underweighting there.
        let mut inn = inn;
        if self.batch.is_none() {
            inn.r_m2 += self.cfg.underweighting * hph;
        }
        Ok((inn, hph + inn.r_m2))
    }

    fn apply(&mut self, inn: &Innovation, s_m2: f64) -> f64 {
        let ph = self.p * inn.h;
        let k = ph / s_m2;
        self.s += k * inn.y_m;
        let i_kh = Mat9::identity() - k * inn.h.transpose();
        self.p = i_kh * self.p * i_kh.transpose() + k * k.transpose() * inn.r_m2;
        self.p = (self.p + self.p.transpose()) * 0.5;
        inn.y_m * inn.r_m2 / s_m2
    }

    /// Processes one arrival (at or after the state's clock reading).
    pub fn process(&mut self, obs: PulseObservation) -> Result<Vec<Processed>, FilterError> {
        self.advance(obs.clock)?;
        let (inn, s_m2) = self.innovation(&obs)?;
        let nis = inn.y_m * inn.y_m / s_m2;
        let verdict = self.gate.judge(obs.source.0, nis);
        self.counters.measurements += 1;
        let mut out = Vec::with_capacity(1);
        let postfit_m = match verdict {
            Verdict::Apply => {
                self.snapshot = None;
                self.counters.applied += 1;
                // A failed batch solve (the arc is dropped: the batch phase
                // ends) leaves this arrival to the sequential update.
                // An arrival beyond the arc's span bound ends the batch
                // phase too (see `batch::MAX_SPAN_S`).
                let solved = self
                    .batch
                    .take()
                    .filter(|arc| !arc.would_span_too_long(obs.clock))
                    .map(|mut arc| arc.add_and_solve(self, obs).map(|sol| (arc, sol)));
                match solved {
                    Some(Ok((arc, sol))) => {
                        self.s = sol.s;
                        self.p = sol.p;
                        self.counters.batch_solves += 1;
                        if !sol.converged {
                            self.counters.batch_unconverged += 1;
                        }
                        if position_sigma(&self.p) > self.cfg.batch_until_sigma_m
                            && arc.len() < MAX_ARRIVALS
                        {
                            self.batch = Some(arc);
                        }
                        self.measurement_at(&obs, &self.s)?.y_m
                    }
                    Some(Err(_)) => {
                        self.counters.batch_solves += 1;
                        self.counters.batch_unconverged += 1;
                        self.apply(&inn, s_m2)
                    }
                    None => self.apply(&inn, s_m2),
                }
            }
            Verdict::KeptOut { .. } => {
                self.snapshot = None;
                self.counters.kept_out += 1;
                inn.y_m
            }
            Verdict::Rejected | Verdict::Diverged => {
                self.counters.rejected += 1;
                match &mut self.snapshot {
                    Some(snap) => snap.failed.push(obs),
                    None => {
                        self.snapshot = Some(Snapshot {
                            tau: self.tau,
                            s: self.s,
                            p: self.p,
                            failed: vec![obs],
                        })
                    }
                }
                inn.y_m
            }
        };
        out.push(Processed {
            obs,
            innovation: inn,
            s_m2,
            nis,
            verdict,
            postfit_m,
        });
        if verdict == Verdict::Diverged {
            out.extend(self.reset()?);
        }
        Ok(out)
    }

    /// Whether `failed`, applied in turn from this state, all pass the
    /// gate.
    fn explains(&mut self, failed: &[PulseObservation]) -> Result<bool, FilterError> {
        let threshold = self.gate.threshold();
        for obs in failed {
            self.advance(obs.clock)?;
            let (inn, s_m2) = self.innovation(obs)?;
            let nis = inn.y_m * inn.y_m / s_m2;
            if nis.is_nan() || nis > threshold {
                return Ok(false);
            }
            self.apply(&inn, s_m2);
        }
        Ok(failed.len() >= 2)
    }

    /// The divergence reset: back to the state at the first failed
    /// measurement; the clock offset moved by the first failure's miss when
    /// that explains every failure (a receiver clock step), else the
    /// position and velocity covariance scaled by the failed arrivals'
    /// largest NIS and widened by the reset sigmas; then the failed
    /// measurements applied without the gate.
    fn reset(&mut self) -> Result<Vec<Processed>, FilterError> {
        let Some(snap) = self.snapshot.take() else {
            return Ok(Vec::new());
        };
        self.counters.resets += 1;
        // A divergence during the batch phase ends it: the sequential
        // filter goes on from the widened state.
        self.batch = None;
        self.tau = snap.tau;
        self.s = snap.s;
        self.p = snap.p;
        // How far off the failed arrivals are: their largest NIS, judged at
        // the snapshot's covariance, and the first one's innovation.
        let mut scale: f64 = 1.0;
        let mut first = None;
        {
            let mut probe = self.clone();
            for obs in &snap.failed {
                probe.advance(obs.clock)?;
                let (inn, s_m2) = probe.innovation(obs)?;
                scale = scale.max(inn.y_m * inn.y_m / s_m2);
                first.get_or_insert((inn, s_m2));
            }
        }
        // Two explanations. A receiver clock step moves every source's
        // arrivals alike, which no position explains: with only position
        // and velocity widened, a 1 µs step under 100 ns arrivals left the
        // filter diverging again and again (91 resets, errors of ~1 km for
        // the rest of the run; `tests/filter_dense.rs`). So first a clock
        // step is tried: the clock offset moved by what the first failed
        // arrival says (its innovation over its clock-offset coefficient)
        // and its variance widened by that arrival's innovation variance;
        // that is kept if every failed arrival then passes the gate. (A
        // step is estimated, not covered by a variance: a leap second's
        // 3e8 m in one variance next to metres in the others leaves the
        // covariance to rounding.) Otherwise (an unmodelled force, a bad
        // state) the position and velocity covariance is scaled by the NIS
        // and widened by the configured floor, the clock left as it was.
        let clock_step = match first {
            // Only a miss far beyond what the state's own uncertainty
            // could make is taken for a step: with a wide covariance
            // (after a long outage) an orbit error would fit too.
            Some((inn, s_m2))
                if inn.h[CT].abs() > 0.5
                    && inn.y_m * inn.y_m
                        > CLOCK_STEP_MISS * CLOCK_STEP_MISS * (s_m2 - inn.r_m2).max(0.0) =>
            {
                let mut shifted = self.clone();
                shifted.s[CT] += inn.y_m / inn.h[CT];
                shifted.p[(CT, CT)] += s_m2;
                let (s, p) = (shifted.s, shifted.p);
                shifted.explains(&snap.failed)?.then_some((s, p))
            }
            _ => None,
        };
        match clock_step {
            Some((s, p)) => {
                self.s = s;
                self.p = p;
            }
            None => {
                let g = self.cfg.nis;
                for i in POS..VEL + 3 {
                    for j in POS..VEL + 3 {
                        self.p[(i, j)] *= scale;
                    }
                }
                for k in 0..3 {
                    self.p[(POS + k, POS + k)] += g.reset_sigma_position_m.powi(2);
                    self.p[(VEL + k, VEL + k)] += g.reset_sigma_velocity_mps.powi(2);
                }
            }
        }
        self.gate.reset();
        let mut out = Vec::with_capacity(snap.failed.len());
        for obs in snap.failed {
            self.advance(obs.clock)?;
            let (inn, s_m2) = self.innovation(&obs)?;
            let nis = inn.y_m * inn.y_m / s_m2;
            let postfit_m = self.apply(&inn, s_m2);
            self.counters.applied += 1;
            out.push(Processed {
                obs,
                innovation: inn,
                s_m2,
                nis,
                verdict: Verdict::Apply,
                postfit_m,
            });
        }
        Ok(out)
    }
}
