//! Batch initial orbit determination (`filter.batch_until_sigma_m`): while
//! the filter's position is known only to tens of kilometres, one arrival
//! at a time is a poor fit for a sequential linear update: the orbit's
//! uncertainty, carried for an hour, is a curved (along-track) banana, not
//! a Cartesian ellipsoid, and the update either overstates what an arrival
//! tells or, underweighted to stay honest, takes many arrivals to
//! converge. Instead, each arrival applied during this phase re-solves the
//! whole arc from the initial epoch: Gauss-Newton on the initial state
//! with the prior (`filter.initial.*`) and every arrival so far, the
//! dynamics re-linearised about the new trajectory at each iteration (the
//! classical batch least-squares orbit determination, in the iterated
//! Kalman form of Bell and Cathey, 1993, so that a prior with a zero
//! variance, the clock drift's, needs no inverse). Then a linear Kalman
//! pass along the converged trajectory adds the process noise and gives
//! the state and covariance at the arrival. Once the 3-D position sigma is
//! below the threshold the arc is dropped and the sequential filter goes
//! on from there (hand-over).
//!
//! The state transition is differenced from the filter's own propagation
//! ([`super::dynamics::Dynamics::propagate_states`]), restarted at every
//! stop so that the perturbations stay small.

use super::dynamics::Dynamics;
use super::ekf::Ekf;
use super::measurement::PulseObservation;
use super::state::{StateMatrix, StateVector, N, N_MOVING, POS};
use super::FilterError;
use crate::time::{ClockDuration, ClockTime};

/// Gauss-Newton iterations at most per arrival.
const MAX_ITERATIONS: usize = 12;
/// Convergence: the step in units of the posterior sigma of each
/// component.
const CONVERGED: f64 = 1e-3;
/// The arc is handed over to the sequential filter after this many
/// arrivals whatever its sigma: a bound on the cost, which grows with the
/// arc (each arrival re-integrates it from the initial epoch). In the
/// SEXTANT-like case the sigma threshold is met after 10-16 arrivals.
pub const MAX_ARRIVALS: usize = 64;
/// Nor does an arc span more than this, s (two days: the SEXTANT-like arcs
/// hand over within hours). Each arrival re-integrates the arc from its
/// start, so its span, not its arrivals alone, sets the cost: an arrival a
/// year after the first one (a long outage during the batch phase) would
/// otherwise cost ~1e9 RK4 steps on the caller's thread. Such an arrival
/// is left to the sequential update, which carries the state across the
/// gap once, at the price of a wider covariance (and resets) than the arc
/// would give (`tests/filter_orbit.rs`, outage).
pub const MAX_SPAN_S: f64 = 2.0 * 86_400.0;
/// The process noise is added over sub-steps of at most this, s (its
/// discrete form assumes the transition is near identity over a sub-step;
/// 60 s is 1 % of a low orbit).
const Q_STEP_S: f64 = 60.0;
/// Central-difference steps of the state transition: metres for the clock
/// offset and position, mm/s for the velocity and clock rate (the orbit's
/// nonlinearity scale is 1e6 m, rounding 1e-9 m).
/// (The site, a state of `earth-site` alone, is not differenced: the batch
/// serves `orbit`, and the site is constant.)
const DELTA: [f64; N_MOVING] = [1.0, 1.0, 1.0, 1.0, 1e-3, 1e-3, 1e-3, 1e-3, 1e-6];

/// The arc of arrivals since the initial epoch, with the prior.
#[derive(Clone, Debug, PartialEq)]
pub struct BatchArc {
    tau0: ClockTime,
    s0: StateVector,
    p0: StateMatrix,
    /// The current estimate of the initial state (the linearisation).
    x_ref: StateVector,
    obs: Vec<PulseObservation>,
}

/// One re-solve.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BatchSolution {
    /// The state at the newest arrival.
    pub s: StateVector,
    /// Its covariance.
    pub p: StateMatrix,
    /// Gauss-Newton iterations taken.
    pub iterations: usize,
    /// Whether the steps converged.
    pub converged: bool,
}

/// A point of the reference trajectory.
struct Stop {
    clock: ClockTime,
    state: StateVector,
    /// Transition from the previous stop.
    step: StateMatrix,
    /// Transition from the initial epoch.
    phi: StateMatrix,
    /// Index of the arrival at this stop.
    obs: Option<usize>,
}

impl BatchArc {
    /// An arc from the prior `s0`, `p0` at clock reading `tau0`.
    pub fn new(tau0: ClockTime, s0: StateVector, p0: StateMatrix) -> BatchArc {
        BatchArc {
            tau0,
            s0,
            p0,
            x_ref: s0,
            obs: Vec::new(),
        }
    }

    /// Whether an arrival at clock reading `clock` would stretch the arc
    /// beyond [`MAX_SPAN_S`].
    pub fn would_span_too_long(&self, clock: ClockTime) -> bool {
        (clock - self.tau0).seconds_f64() > MAX_SPAN_S
    }

    /// Arrivals in the arc.
    pub fn len(&self) -> usize {
        self.obs.len()
    }

    /// Whether the arc has no arrival yet.
    pub fn is_empty(&self) -> bool {
        self.obs.is_empty()
    }

    /// The reference trajectory from `x0` through the arrivals, with
    /// sub-steps of at most [`Q_STEP_S`].
    fn trajectory(&self, dynamics: &Dynamics, x0: &StateVector) -> Result<Vec<Stop>, FilterError> {
        let mut stops: Vec<(ClockTime, Option<usize>)> = Vec::new();
        let mut prev = self.tau0;
        for (i, o) in self.obs.iter().enumerate() {
            let span = (o.clock - prev).seconds_f64();
            let n = (span / Q_STEP_S).ceil().max(1.0) as u64;
            for k in 1..n {
                let d = ClockDuration::from_seconds_f64(span * k as f64 / n as f64)
                    .unwrap_or(ClockDuration::ZERO);
                stops.push((prev + d, None));
            }
            stops.push((o.clock, Some(i)));
            prev = o.clock;
        }
        let mut out = Vec::with_capacity(stops.len());
        let mut x = *x0;
        let mut phi = StateMatrix::identity();
        let mut tau = self.tau0;
        let mut states = vec![StateVector::zeros(); 1 + 2 * N_MOVING];
        for (clock, obs) in stops {
            states[0] = x;
            for (j, d) in DELTA.iter().enumerate() {
                let mut a = x;
                a[j] += d;
                let mut b = x;
                b[j] -= d;
                states[1 + 2 * j] = a;
                states[2 + 2 * j] = b;
            }
            dynamics.propagate_states(&mut states, tau, clock)?;
            let mut step = StateMatrix::identity();
            for (j, d) in DELTA.iter().enumerate() {
                step.set_column(j, &((states[1 + 2 * j] - states[2 + 2 * j]) / (2.0 * d)));
            }
            x = states[0];
            phi = step * phi;
            tau = tau.max(clock);
            out.push(Stop {
                clock,
                state: x,
                step,
                phi,
                obs,
            });
        }
        if !out
            .iter()
            .all(|s| s.state.iter().chain(s.phi.iter()).all(|v| v.is_finite()))
        {
            return Err(FilterError::NotFinite {
                clock_s: tau.seconds_f64(),
            });
        }
        Ok(out)
    }

    /// Adds `obs` (the newest arrival, at the filter's clock reading) and
    /// re-solves the arc; `ekf` gives the dynamics and the measurement
    /// model.
    pub fn add_and_solve(
        &mut self,
        ekf: &Ekf,
        obs: PulseObservation,
    ) -> Result<BatchSolution, FilterError> {
        self.obs.push(obs);
        let dynamics = ekf.dynamics();
        let m = self.obs.len();
        let mut iterations = 0;
        let mut converged = false;
        let mut traj = self.trajectory(dynamics, &self.x_ref)?;
        while iterations < MAX_ITERATIONS {
            iterations += 1;
            // Rows and residuals at the reference.
            let mut a = nalgebra::DMatrix::<f64>::zeros(m, N);
            let mut r = nalgebra::DVector::<f64>::zeros(m);
            let mut s = nalgebra::DMatrix::<f64>::zeros(m, m);
            for st in &traj {
                let Some(i) = st.obs else { continue };
                let z = ekf.measurement_at(&self.obs[i], &st.state)?;
                let row = z.h.transpose() * st.phi;
                a.row_mut(i).copy_from(&row);
                r[i] = z.y_m;
                s[(i, i)] = z.r_m2;
            }
            let p0 = nalgebra::DMatrix::<f64>::from_fn(N, N, |i, j| self.p0[(i, j)]);
            let d = nalgebra::DVector::<f64>::from_fn(N, |i, _| self.s0[i] - self.x_ref[i]);
            let pat = &p0 * a.transpose();
            s += &a * &pat;
            let Some(chol) = s.clone().cholesky() else {
                return Err(FilterError::NotFinite {
                    clock_s: obs.clock.seconds_f64(),
                });
            };
            let innov = &r - &a * &d;
            let x_new =
                nalgebra::DVector::<f64>::from_fn(N, |i, _| self.s0[i]) + &pat * chol.solve(&innov);
            let post = &p0 - &pat * chol.solve(&pat.transpose());
            let mut worst: f64 = 0.0;
            let mut next = self.x_ref;
            for i in 0..N {
                next[i] = x_new[i];
                let sd = post[(i, i)].max(0.0).sqrt();
                if sd > 0.0 {
                    worst = worst.max((x_new[i] - self.x_ref[i]).abs() / sd);
                }
            }
            if !next.iter().all(|v| v.is_finite()) {
                return Err(FilterError::NotFinite {
                    clock_s: obs.clock.seconds_f64(),
                });
            }
            self.x_ref = next;
            traj = self.trajectory(dynamics, &self.x_ref)?;
            if worst < CONVERGED {
                converged = true;
                break;
            }
        }
        // The linear Kalman pass along the reference, with process noise.
        let mut delta = self.s0 - self.x_ref;
        let mut p = self.p0;
        let mut prev = self.tau0;
        for st in &traj {
            delta = st.step * delta;
            p = st.step * p * st.step.transpose()
                + dynamics.process_noise((st.clock - prev).seconds_f64());
            prev = st.clock;
            if let Some(i) = st.obs {
                let z = ekf.measurement_at(&self.obs[i], &st.state)?;
                let ph = p * z.h;
                let sv = (z.h.transpose() * ph)[0] + z.r_m2;
                let k = ph / sv;
                delta += k * (z.y_m - (z.h.transpose() * delta)[0]);
                let i_kh = StateMatrix::identity() - k * z.h.transpose();
                p = i_kh * p * i_kh.transpose() + k * k.transpose() * z.r_m2;
                p = (p + p.transpose()) * 0.5;
            }
        }
        let last = traj.last().map(|s| s.state).unwrap_or(self.x_ref);
        Ok(BatchSolution {
            s: last + delta,
            p,
            iterations,
            converged,
        })
    }
}

/// 3-D position sigma of a covariance, m.
pub fn position_sigma(p: &StateMatrix) -> f64 {
    (p[(POS, POS)] + p[(POS + 1, POS + 1)] + p[(POS + 2, POS + 2)]).sqrt()
}
