//! The extended Kalman filter: explicit initialisation, prediction along the
//! process model, one update per pulse arrival (Joseph form) behind the NIS
//! gate, and the divergence reset (back to the first failed measurement,
//! covariance widened, the failed measurements re-applied).

use nalgebra::{Matrix3, Matrix4, SMatrix, Vector3, Vector4};

use super::batch::{position_sigma, BatchArc, MAX_ARRIVALS};
use super::bodies::{BodyPaths, Environment};
use super::config::{FilterConfig, InitialState, ProcessModel};
use super::dynamics::Dynamics;
use super::earth_spin::EarthSpin;
use super::kepler_reference::KeplerReference;
use super::measurement::{innovation, Innovation, PulseObservation};
use super::nis::{NisGate, Verdict};
use super::state::{
    pos, site, vel, Epoch0, StateMatrix, StateVector, CT, DRIFT, N, POS, RATE, SITE, VEL,
};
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

/// The initial state and covariance of `kinematic` and `orbit`, and the
/// fixed reference of `kinematic`.
fn moving_start(
    dynamics: &Dynamics,
    start: &Start,
    i: &InitialState,
) -> Result<(StateVector, StateMatrix, Vector3<f64>), FilterError> {
    let clock = start.clock;
    let x = start.position_m;
    let v = start.velocity_mps;
    let mut s = StateVector::zeros();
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
    let mut p = StateMatrix::zeros();
    let q = match &start.event_covariance {
        // The sigmas alone: uncorrelated in the state's own axes.
        None => event_prior(start, i),
        Some(c) => {
            // The event (ct, x) is J s (see the fix's covariance): ct =
            // CT, x = reference + POS + (v_ref / c) CT; so s = J⁻¹ (ct, x).
            let mut j_inv = Matrix4::<f64>::identity();
            for k in 0..3 {
                j_inv[(1 + k, 0)] = -v_ref[k] / C_M_PER_S;
            }
            j_inv * c * j_inv.transpose()
        }
    };
    p.fixed_view_mut::<4, 4>(CT, CT).copy_from(&q);
    for a in 0..3 {
        for b in 0..3 {
            p[(VEL + a, VEL + b)] = start.velocity_covariance[(a, b)];
        }
    }
    p[(RATE, RATE)] = (C_M_PER_S * i.sigma_clock_rate).powi(2);
    p[(DRIFT, DRIFT)] = 0.0;
    Ok((s, p, x0))
}

/// The covariance of the start's event (ct, x): the window fix's, or the
/// settings' sigmas, uncorrelated.
fn event_prior(start: &Start, i: &InitialState) -> Matrix4<f64> {
    start.event_covariance.unwrap_or_else(|| {
        let mut q = Matrix4::zeros();
        q[(0, 0)] = (C_M_PER_S * i.sigma_time_s).powi(2);
        for k in 1..4 {
            q[(k, k)] = i.sigma_position_m.powi(2);
        }
        q
    })
}

/// The initial state and covariance of `earth-site`: the prior is on the
/// receiver's event and velocity (as for the other models) and on the
/// site, independently; the geocentre's follows from them.
fn earth_site_start(
    dynamics: Dynamics,
    start: &Start,
    i: &InitialState,
) -> Result<(Dynamics, StateVector, StateMatrix), FilterError> {
    let mut s = StateVector::zeros();
    for k in 0..3 {
        s[SITE + k] = i.site_m[k];
    }
    s[RATE] = C_M_PER_S * i.clock_rate;
    let env = dynamics
        .environment(start.clock, &s)?
        .ok_or(FilterError::NoEphemeris)?;
    let spin = env.spin.ok_or(FilterError::NoEphemeris)?;
    let (x_site, v_site) = spin.carry(&site(&s));
    // The geocentre relative to the Sun: the reference ellipse goes
    // through it, and the state starts at zero departure.
    let p_geo = start.position_m - env.central_pos - x_site;
    let v_geo = start.velocity_mps - env.central_vel - v_site;
    let reference = KeplerReference::new(start.t_s, p_geo, v_geo, dynamics.two_body_gm())
        .ok_or_else(|| {
        super::config_error(
            "filter.initial.velocity_mps",
            format!("{:?}", start.velocity_mps.as_slice()),
            "with filter.initial.position_m, must put the geocentre on a bound orbit about the Sun (earth-site)",
        )
    })?;
    let dynamics = dynamics.with_reference(reference);
    let env = dynamics
        .environment(start.clock, &s)?
        .ok_or(FilterError::NoEphemeris)?;
    // z = (ct, x, v, rate, drift, site) of the receiver is M s: build its
    // prior, then P = M⁻¹ P_z M⁻ᵀ.
    let mut pz = StateMatrix::zeros();
    pz.fixed_view_mut::<4, 4>(CT, CT)
        .copy_from(&event_prior(start, i));
    pz.fixed_view_mut::<3, 3>(VEL, VEL)
        .copy_from(&start.velocity_covariance);
    pz[(RATE, RATE)] = (C_M_PER_S * i.sigma_clock_rate).powi(2);
    for k in 0..3 {
        pz[(SITE + k, SITE + k)] = i.sigma_site_m.powi(2);
    }
    let mut m = StateMatrix::identity();
    let j = event_jacobian(&env, &s);
    m.fixed_view_mut::<4, N>(CT, 0).copy_from(&j.event);
    m.fixed_view_mut::<3, 3>(VEL, SITE)
        .copy_from(&spin.velocity_matrix());
    let m_inv = m.try_inverse().ok_or(FilterError::NotFinite {
        clock_s: start.clock.seconds_f64(),
    })?;
    let p = m_inv * pz * m_inv.transpose();
    Ok((dynamics, s, (p + p.transpose()) * 0.5))
}

/// The receiver's event (ct, x) and velocity as linear functions of the
/// state near `s`: their Jacobians.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EventJacobian {
    /// ∂(ct, x)/∂s.
    pub event: SMatrix<f64, 4, N>,
    /// ∂(dx/dt)/∂s.
    pub velocity: SMatrix<f64, 3, N>,
}

/// The Jacobians at `s` in environment `env`: x = ref(t) + p [+ R(t) site],
/// t moving with the clock offset, so ∂x/∂s_ct is the reference's (and the
/// site's) velocity over c.
pub fn event_jacobian(env: &Environment, s: &StateVector) -> EventJacobian {
    let mut carried = env.central_vel;
    let mut event = SMatrix::<f64, 4, N>::zeros();
    let mut velocity = SMatrix::<f64, 3, N>::zeros();
    if let Some(spin) = &env.spin {
        carried += spin.carry(&site(s)).1;
        event
            .fixed_view_mut::<3, 3>(1, SITE)
            .copy_from(&spin.to_icrs);
        velocity
            .fixed_view_mut::<3, 3>(0, SITE)
            .copy_from(&spin.velocity_matrix());
    }
    event[(0, CT)] = 1.0;
    for k in 0..3 {
        event[(1 + k, POS + k)] = 1.0;
        event[(1 + k, CT)] = carried[k] / C_M_PER_S;
        velocity[(k, VEL + k)] = 1.0;
    }
    EventJacobian { event, velocity }
}

/// The receiver's event and 4-velocity at one state, with their Jacobians.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Kinematics {
    /// The event.
    pub event: Event,
    /// dr/dτ.
    pub u: Vector4<f64>,
    /// ∂event/∂s and ∂velocity/∂s.
    pub jacobian: EventJacobian,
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
    s: StateVector,
    p: StateMatrix,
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
    s: StateVector,
    p: StateMatrix,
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
        let mut cfg = cfg;
        if let (ProcessModel::EarthSite, Some(dut1)) = (cfg.process_model, cfg.earth_of_date) {
            let origin = propagation
                .tdb_at(Dd::ZERO)
                .ok_or(FilterError::EarthOfDateUndated)?;
            cfg.earth = EarthSpin::of_date(origin, start.t_s.to_f64(), dut1)?;
        }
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
            // The Sun from the ephemeris when there is one; without, the
            // Sun is the origin.
            ProcessModel::EarthSite => {
                BodyPaths::new(&propagation, cfg.central_body, cfg.pole_of_date).ok()
            }
            ProcessModel::Kinematic => None,
        };
        let dynamics =
            Dynamics::new(cfg, paths, epoch0)?.with_solar_potential(!propagation.is_flat());
        let (dynamics, s, p, x0) = if cfg.process_model == ProcessModel::EarthSite {
            let (dynamics, s, p) = earth_site_start(dynamics, start, &i)?;
            (dynamics, s, p, Vector3::zeros())
        } else {
            let (s, p, x0) = moving_start(&dynamics, start, &i)?;
            (dynamics, s, p, x0)
        };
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
    pub fn state(&self) -> &StateVector {
        &self.s
    }

    /// Its covariance.
    pub fn covariance(&self) -> &StateMatrix {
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

    /// The event, 4-velocity dr/dτ and their Jacobians at the current
    /// state.
    pub fn kinematics(&self) -> Result<Kinematics, FilterError> {
        self.kinematics_at(self.tau, &self.s)
    }

    /// The event, 4-velocity dr/dτ and their Jacobians of state `s` at
    /// clock reading `tau`.
    pub fn kinematics_at(
        &self,
        tau: ClockTime,
        s: &StateVector,
    ) -> Result<Kinematics, FilterError> {
        let env = self.dynamics.environment(tau, s)?;
        let g = self.dynamics.dt_dtau(s, env.as_ref());
        let ct_m = self.epoch0.ct_m(tau, s[CT]);
        let (pos_m, v, jacobian) = match &env {
            Some(e) => {
                let mut x = e.central_pos + pos(s);
                if let Some(spin) = &e.spin {
                    x += spin.carry(&site(s)).0;
                }
                (
                    x,
                    self.dynamics.receiver_velocity(s, e),
                    event_jacobian(e, s),
                )
            }
            None => {
                let fixed = Environment {
                    central_pos: self.x0,
                    central_vel: Vector3::zeros(),
                    third: Vec::new(),
                    pole: Vector3::z(),
                    spin: None,
                    reference: None,
                };
                (self.x0 + pos(s), vel(s), event_jacobian(&fixed, s))
            }
        };
        let v = v * g;
        Ok(Kinematics {
            event: Event { ct_m, pos_m },
            u: Vector4::new(C_M_PER_S * g, v.x, v.y, v.z),
            jacobian,
        })
    }

    /// The measurement of `obs` linearised at state `s` at the arrival's
    /// clock reading, without underweighting: its residual, row and
    /// variance.
    pub fn measurement_at(
        &self,
        obs: &PulseObservation,
        s: &StateVector,
    ) -> Result<Innovation, FilterError> {
        self.linearised(obs, obs.clock, s)
    }

    /// The measurement of `obs` linearised at state `s` at clock `tau`.
    fn linearised(
        &self,
        obs: &PulseObservation,
        tau: ClockTime,
        s: &StateVector,
    ) -> Result<Innovation, FilterError> {
        let k = self.kinematics_at(tau, s)?;
        innovation(
            &self.frame,
            &self.propagation,
            obs,
            &k.event,
            &k.u,
            &k.jacobian.event,
        )
        .map_err(|e| FilterError::Ephemeris(e.to_string()))
    }

    /// The innovation of `obs` at the current state (no update).
    pub fn innovation(&self, obs: &PulseObservation) -> Result<(Innovation, f64), FilterError> {
        let inn = self.linearised(obs, self.tau, &self.s)?;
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
        let i_kh = StateMatrix::identity() - k * inn.h.transpose();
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
