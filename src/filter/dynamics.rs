//! Process models: the state's equations of motion on the receiver clock,
//! a fixed-step RK4 integrator (tested against Kepler's ellipse), the
//! cubature time update of the covariance, and the process noise.
//!
//! With τ the clock reading, g = dt/dτ:
//! - `kinematic`: g = 1 + s_rate/c, dx/dτ = v g, dv/dτ = 0 (+ noise);
//! - `orbit`: g = (1 + s_rate/c)(1 + (|v_bary|²/2 + GM/r)/c²) (the proper
//!   time of a clock in the central body's field moving with the
//!   barycentric velocity; the rest of the solar potential is nearly
//!   constant and the rate state absorbs it), dp/dτ = v g, dv/dτ = a g with
//!   a = two-body + J2 (pole of date) + Sun and Moon (or Earth) as third
//!   bodies, p and v relative to the central body.
//!
//! - `earth-site`: p and v are the geocentre's departure from a two-body
//!   ellipse about the Sun (the reference, in closed form; the departure
//!   moves under the difference of the two-body pull and, with an
//!   ephemeris, under the Moon and the planets as third bodies: the Earth's
//!   path is integrated, never read), the receiver is at p + R(t) site with the
//!   known rotation R, and g = (1 + s_rate/c)(1 + |v_rcv|²/2c² [+ GM☉/(r c²)
//!   with a gravitational delay model]): the diurnal term of the clock
//!   (v_orbit · v_rotation / c², ±2 µs) is in the model, not in the noise.
//!
//! The clock states: d s_ct/dτ = c (g − 1), d s_rate/dτ = s_drift.

use nalgebra::Vector3;

use super::bodies::{constants, third_body_pull, BodyPaths, Environment, EARTH_SITE_TWO_BODY_GM};
use super::config::{FilterConfig, ProcessModel};
use super::kepler_reference::KeplerReference;
use super::state::{
    pos, site, vel, Epoch0, StateMatrix, StateVector, CT, DRIFT, N, N_MOVING, POS, RATE, VEL,
};
use super::FilterError;
use crate::gravity::GM_SUN;
use crate::source::C_M_PER_S;
use crate::time::{ClockDuration, ClockTime};

/// The equations of motion and their noise.
#[derive(Clone, Debug)]
pub struct Dynamics {
    cfg: FilterConfig,
    paths: Option<BodyPaths>,
    epoch0: Epoch0,
    gm: f64,
    j2: f64,
    radius: f64,
    /// `earth-site`: whether the clock runs in the Sun's potential (a
    /// gravitational delay model; in flat spacetime it keeps special
    /// relativity's proper time).
    solar_potential: bool,
    /// `earth-site`: the geocentre's reference ellipse (set at the start).
    reference: Option<KeplerReference>,
}

/// The acceleration of `orbit` relative to the central body at `p` (m), m/s².
pub fn orbit_acceleration(
    p: &Vector3<f64>,
    env: &Environment,
    gm: f64,
    j2: f64,
    radius: f64,
) -> Vector3<f64> {
    let r2 = p.norm_squared();
    let r = r2.sqrt();
    let mut a = -gm / (r2 * r) * p;
    if j2 != 0.0 {
        let z = p.dot(&env.pole);
        let k = -1.5 * j2 * gm * radius * radius / (r2 * r2 * r);
        a += k * ((1.0 - 5.0 * z * z / r2) * p + 2.0 * z * env.pole);
    }
    a + third_body_pull(p, &env.third)
}

/// The Sun's first post-Newtonian (Schwarzschild) acceleration at
/// heliocentric position `p` with velocity `v`, m/s²: ~2e-10 m/s² at 1 AU,
/// 6 m in three days.
pub fn schwarzschild(p: &Vector3<f64>, v: &Vector3<f64>, gm: f64) -> Vector3<f64> {
    let c2 = C_M_PER_S * C_M_PER_S;
    let r = p.norm();
    gm / (c2 * r * r * r) * ((4.0 * gm / r - v.norm_squared()) * p + 4.0 * p.dot(v) * v)
}

impl Dynamics {
    /// The model of `cfg`; `paths` is needed for `orbit`.
    pub fn new(
        cfg: FilterConfig,
        paths: Option<BodyPaths>,
        epoch0: Epoch0,
    ) -> Result<Dynamics, FilterError> {
        if cfg.process_model == ProcessModel::Orbit && paths.is_none() {
            return Err(FilterError::NoEphemeris);
        }
        let (gm, j2, radius) = match cfg.process_model {
            ProcessModel::EarthSite => (GM_SUN, 0.0, 0.0),
            _ => constants(cfg.central_body),
        };
        Ok(Dynamics {
            j2: if cfg.j2 { j2 } else { 0.0 },
            cfg,
            paths,
            epoch0,
            gm,
            radius,
            solar_potential: false,
            reference: None,
        })
    }

    /// `earth-site`: the geocentre's reference ellipse, from the start on.
    pub fn with_reference(mut self, reference: KeplerReference) -> Dynamics {
        self.reference = Some(reference);
        self
    }

    /// `earth-site`: the clock runs in the Sun's potential (set with a
    /// gravitational delay model).
    pub fn with_solar_potential(mut self, on: bool) -> Dynamics {
        self.solar_potential = on;
        self
    }

    /// `earth-site`: GM of the geocentre's two-body motion about the Sun,
    /// G(M☉ + M⊕) with an ephemeris (the real Earth), GM☉ without (the
    /// simulator's Keplerian Earth).
    pub fn two_body_gm(&self) -> f64 {
        if self.paths.is_some() {
            EARTH_SITE_TWO_BODY_GM
        } else {
            self.gm
        }
    }

    /// The body paths (orbit model).
    pub fn paths(&self) -> Option<&BodyPaths> {
        self.paths.as_ref()
    }

    /// The model's environment at clock reading `tau` for state `s`
    /// (`None` for kinematic).
    pub fn environment(
        &self,
        tau: ClockTime,
        s: &StateVector,
    ) -> Result<Option<Environment>, FilterError> {
        let t = self.epoch0.t_s(tau, s[CT]);
        match (self.cfg.process_model, &self.paths) {
            (ProcessModel::Orbit, Some(p)) => Ok(Some(p.at(t)?)),
            (ProcessModel::EarthSite, paths) => {
                // Without an ephemeris the Sun is the origin, at rest, and
                // there are no third bodies (the simulator's observatory).
                let (sun, third) = match paths {
                    Some(p) => p.sun_and_third_bodies(t)?,
                    None => ((Vector3::zeros(), Vector3::zeros()), Vec::new()),
                };
                let reference = self.reference.map(|r| r.state(t));
                Ok(Some(Environment::earth_site(
                    sun,
                    reference,
                    third,
                    self.cfg.earth.at(t),
                )))
            }
            _ => Ok(None),
        }
    }

    /// The receiver's barycentric coordinate velocity for state `s`.
    pub fn receiver_velocity(&self, s: &StateVector, env: &Environment) -> Vector3<f64> {
        let v = env.central_vel + vel(s);
        match &env.spin {
            Some(spin) => v + spin.carry(&site(s)).1,
            None => v,
        }
    }

    /// dt/dτ at state `s`.
    pub fn dt_dtau(&self, s: &StateVector, env: Option<&Environment>) -> f64 {
        let clock = 1.0 + s[RATE] / C_M_PER_S;
        match env {
            None => clock,
            Some(e) => {
                let v = self.receiver_velocity(s, e);
                let potential = match e.spin {
                    None => self.gm / pos(s).norm(),
                    Some(_) if self.solar_potential => {
                        let reference = e.reference.map(|r| r.0).unwrap_or_default();
                        self.gm / (reference + pos(s)).norm()
                    }
                    Some(_) => 0.0,
                };
                let l = (0.5 * v.norm_squared() + potential) / (C_M_PER_S * C_M_PER_S);
                clock * (1.0 + l)
            }
        }
    }

    /// ds/dτ.
    pub fn derivative(&self, s: &StateVector, env: Option<&Environment>) -> StateVector {
        let g = self.dt_dtau(s, env);
        let mut d = StateVector::zeros();
        d[CT] = C_M_PER_S * (g - 1.0);
        let v = vel(s);
        let a = match env {
            Some(e) if e.spin.is_some() => {
                // Two-body about the Sun, less the reference's own (its
                // path carries that): the state is the departure from it.
                // The third bodies are not in the reference: their pull is
                // all departure.
                let mu = self.two_body_gm();
                let (reference, reference_vel) = e.reference.unwrap_or_default();
                let p = reference + pos(s);
                let r2 = p.norm_squared();
                let mut a = -mu / (r2 * r2.sqrt()) * p;
                if e.reference.is_some() {
                    let q2 = reference.norm_squared();
                    a += mu / (q2 * q2.sqrt()) * reference;
                }
                if self.paths.is_some() {
                    a += third_body_pull(&p, &e.third)
                        + schwarzschild(&p, &(reference_vel + v), GM_SUN);
                }
                a
            }
            Some(e) => orbit_acceleration(&pos(s), e, self.gm, self.j2, self.radius),
            None => Vector3::zeros(),
        };
        for k in 0..3 {
            d[POS + k] = v[k] * g;
            d[VEL + k] = a[k] * g;
        }
        d[RATE] = s[DRIFT];
        d
    }

    /// One RK4 step of `h` seconds of clock with the environments at the
    /// step's start, middle and end.
    fn rk4(&self, s: &StateVector, h: f64, envs: &[Option<Environment>; 3]) -> StateVector {
        let k1 = self.derivative(s, envs[0].as_ref());
        let k2 = self.derivative(&(s + k1 * (0.5 * h)), envs[1].as_ref());
        let k3 = self.derivative(&(s + k2 * (0.5 * h)), envs[1].as_ref());
        let k4 = self.derivative(&(s + k3 * h), envs[2].as_ref());
        s + (k1 + k2 * 2.0 + k3 * 2.0 + k4) * (h / 6.0)
    }

    /// Discrete process noise over `h` s (white-noise acceleration on each
    /// axis; the clock's three-state model), m-based units.
    pub fn process_noise(&self, h: f64) -> StateMatrix {
        let n = &self.cfg.noise;
        let c2 = C_M_PER_S * C_M_PER_S;
        let mut q = StateMatrix::zeros();
        let qa = n.acceleration_psd;
        for k in 0..3 {
            q[(POS + k, POS + k)] = qa * h.powi(3) / 3.0;
            q[(POS + k, VEL + k)] = qa * h * h / 2.0;
            q[(VEL + k, POS + k)] = qa * h * h / 2.0;
            q[(VEL + k, VEL + k)] = qa * h;
        }
        let (qp, qr, qd) = (
            n.clock_phase_psd * c2,
            n.clock_rate_psd * c2,
            n.clock_drift_psd * c2,
        );
        q[(CT, CT)] = qp * h + qr * h.powi(3) / 3.0 + qd * h.powi(5) / 20.0;
        q[(CT, RATE)] = qr * h * h / 2.0 + qd * h.powi(4) / 8.0;
        q[(RATE, CT)] = q[(CT, RATE)];
        q[(CT, DRIFT)] = qd * h.powi(3) / 6.0;
        q[(DRIFT, CT)] = q[(CT, DRIFT)];
        q[(RATE, RATE)] = qr * h + qd * h.powi(3) / 3.0;
        q[(RATE, DRIFT)] = qd * h * h / 2.0;
        q[(DRIFT, RATE)] = q[(RATE, DRIFT)];
        q[(DRIFT, DRIFT)] = qd * h;
        q
    }

    /// Carries `s` and its covariance `p` from clock reading `from` to `to`
    /// (forward only), in steps of at most `filter.step_s` for `orbit` and
    /// in one step for `kinematic` (exact: its solution is a polynomial of
    /// degree ≤ 3 in τ). Each step is a cubature (spherical-radial unscented)
    /// time update: the 2n points s ± √(n P) columns are carried through the
    /// step and their mean and covariance taken, so the mean keeps the
    /// second-order terms a first-order (extended) update drops: with 50 km
    /// of initial error in low Earth orbit the gravity gradient's curvature
    /// is ~1e-3 m/s², and an extended update is overconfident by a factor of
    /// several.
    pub fn propagate(
        &self,
        s: &mut StateVector,
        p: &mut StateMatrix,
        from: ClockTime,
        to: ClockTime,
    ) -> Result<(), FilterError> {
        if to <= from {
            return Ok(());
        }
        // The site is a state of `earth-site` only: the other models'
        // cubature spans their nine components.
        let n = match self.cfg.process_model {
            ProcessModel::EarthSite => N,
            _ => N_MOVING,
        };
        for (tau, h) in self.steps(from, to) {
            let envs = self.step_environments(s, tau, h)?;
            let root = sqrt_psd(p, n) * (n as f64).sqrt();
            let mut mean = StateVector::zeros();
            let mut pts = Vec::with_capacity(2 * n);
            for j in 0..n {
                let c = root.column(j).into_owned();
                for sign in [1.0, -1.0] {
                    let x = self.rk4(&(*s + c * sign), h, &envs);
                    mean += x;
                    pts.push(x);
                }
            }
            mean /= (2 * n) as f64;
            let mut cov = StateMatrix::zeros();
            for x in &pts {
                let d = x - mean;
                cov += d * d.transpose();
            }
            cov /= (2 * n) as f64;
            *s = mean;
            *p = cov + self.process_noise(h);
            *p = (*p + p.transpose()) * 0.5;
        }
        Ok(())
    }

    /// Carries states alone (no covariance) from clock reading `from` to
    /// `to` (forward only), in the steps [`Dynamics::propagate`] takes over
    /// that span, the environments read along the first state (a few metres
    /// of difference between the states change them by nothing that
    /// matters: the ephemeris moves ~1e-6 of that in the light time). The
    /// model's own trajectories: what the state transition of a batch
    /// estimate is differenced from.
    pub fn propagate_states(
        &self,
        states: &mut [StateVector],
        from: ClockTime,
        to: ClockTime,
    ) -> Result<(), FilterError> {
        if to <= from || states.is_empty() {
            return Ok(());
        }
        for (tau, h) in self.steps(from, to) {
            let envs = self.step_environments(&states[0], tau, h)?;
            for s in states.iter_mut() {
                *s = self.rk4(s, h, &envs);
            }
        }
        Ok(())
    }

    /// The steps both propagations take from `from` to `to`: each step's
    /// start and its length, s. One step for `kinematic` (exact), steps of
    /// at most `filter.step_s` for `orbit` (RK4).
    fn steps(&self, from: ClockTime, to: ClockTime) -> impl Iterator<Item = (ClockTime, f64)> {
        let total = (to - from).seconds_f64();
        let n_steps = if self.cfg.process_model.integrated() {
            (total / self.cfg.step_s).ceil().max(1.0) as u64
        } else {
            1
        };
        let h = total / n_steps as f64;
        (0..n_steps).map(move |k| {
            let start = if k == 0 {
                from
            } else {
                from + ClockDuration::from_seconds_f64(h * k as f64).unwrap_or(ClockDuration::ZERO)
            };
            (start, h)
        })
    }

    /// The environments at a step's start, middle and end.
    fn step_environments(
        &self,
        s: &StateVector,
        tau: ClockTime,
        h: f64,
    ) -> Result<[Option<Environment>; 3], FilterError> {
        if !self.cfg.process_model.integrated() {
            return Ok([None, None, None]);
        }
        let g = 1.0 + s[RATE] / C_M_PER_S;
        let at = |dt: f64| -> Result<Option<Environment>, FilterError> {
            let d = ClockDuration::from_seconds_f64(dt * g).unwrap_or(ClockDuration::ZERO);
            self.environment(tau + d, s)
        };
        Ok([at(0.0)?, at(0.5 * h)?, at(h)?])
    }
}

/// A square root of the leading `n`×`n` block of a symmetric positive
/// semi-definite matrix, embedded in a state matrix: the lower-triangular
/// L with L Lᵀ = P on that block, by a Cholesky factorisation that takes a
/// pivot at or below rounding (a state held exactly, such as the drift, or
/// one the data have pinned) as zero, with its column.
///
/// Why not an eigendecomposition: nalgebra's `SymmetricEigen` returned
/// eigenvectors that did not reconstruct such a covariance (variances from
/// 1e-3 to 1e7, three of them equal): the clock rate's 0.03 m/s became a
/// velocity's 50 m/s in one step (`tests/filter_earth_site.rs`,
/// `sqrt_psd` below).
pub fn sqrt_psd(p: &StateMatrix, n: usize) -> StateMatrix {
    let mut l = StateMatrix::zeros();
    for j in 0..n {
        let mut d = p[(j, j)];
        for k in 0..j {
            d -= l[(j, k)] * l[(j, k)];
        }
        // Rounding leaves ~n × 1e-16 of the variance (n ≤ 12); a pivot
        // below 1e-14 of its own diagonal is such a remainder (what is
        // dropped, a σ of 1e-7 of the component's, is harmless either way).
        if d.is_nan() || d <= 1e-14 * p[(j, j)] {
            continue;
        }
        let r = d.sqrt();
        l[(j, j)] = r;
        for i in j + 1..n {
            let mut x = p[(i, j)];
            for k in 0..j {
                x -= l[(i, k)] * l[(j, k)];
            }
            l[(i, j)] = x / r;
        }
    }
    l
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dd::Dd;

    /// A two-body model (no J2, no third bodies) about a central body at
    /// rest at the origin.
    fn two_body() -> (Dynamics, Environment) {
        let cfg = FilterConfig {
            process_model: ProcessModel::Orbit,
            j2: false,
            ..FilterConfig::default()
        };
        let (gm, _, radius) = constants(cfg.central_body);
        let d = Dynamics {
            cfg,
            paths: None,
            epoch0: Epoch0 {
                clock: ClockTime::ZERO,
                t_s: Dd::ZERO,
            },
            gm,
            j2: 0.0,
            radius,
            solar_potential: false,
            reference: None,
        };
        let far = Vector3::new(1e15, 0.0, 0.0);
        let env = Environment {
            central_pos: Vector3::zeros(),
            central_vel: Vector3::zeros(),
            third: vec![(far, 0.0), (far, 0.0)],
            pole: Vector3::z(),
            spin: None,
            reference: None,
        };
        (d, env)
    }

    /// RK4 error after one circular orbit (the exact solution: angle ω t,
    /// with t = g τ for the constant dt/dτ = g of a circular orbit), m.
    fn orbit_error(h: f64) -> f64 {
        let (d, env) = two_body();
        let a = 6_778_137.0;
        let vc = (d.gm / a).sqrt();
        let mut s = StateVector::zeros();
        s[POS] = a;
        s[VEL + 1] = vc;
        let g = d.dt_dtau(&s, Some(&env));
        let period = 2.0 * std::f64::consts::PI * a / vc;
        let tau = period / g;
        let n = (tau / h).round() as usize;
        let h = tau / n as f64;
        let envs = [Some(env.clone()), Some(env.clone()), Some(env)];
        for _ in 0..n {
            s = d.rk4(&s, h, &envs);
        }
        let want = Vector3::new(a, 0.0, 0.0);
        // The clock state integrates c (g - 1) exactly.
        assert!(
            (s[CT] - C_M_PER_S * (g - 1.0) * tau).abs() < 1e-6,
            "{}",
            s[CT]
        );
        (pos(&s) - want).norm()
    }

    #[test]
    fn rk4_keeps_a_circular_orbit_and_converges_at_fourth_order() {
        let e10 = orbit_error(10.0);
        let e20 = orbit_error(20.0);
        assert!(e10 > 1e-5 && e10 < 0.05, "{e10}");
        let ratio = e20 / e10;
        assert!((12.0..=20.0).contains(&ratio), "{e10} {e20} {ratio}");
    }

    #[test]
    fn the_square_root_reconstructs_a_wide_ranged_covariance() {
        // The earth-site start's kind: variances from 1e-3 to 3e7 m², a
        // correlated block, three equal velocity variances, a held drift.
        let mut p = StateMatrix::zeros();
        p[(CT, CT)] = 8.99e6;
        for k in 0..3 {
            p[(POS + k, POS + k)] = 2.6e7;
            p[(VEL + k, VEL + k)] = 2500.0;
            p[(POS + k, CT)] = 3.0e3 * (k as f64 + 1.0);
            p[(CT, POS + k)] = p[(POS + k, CT)];
            p[(super::super::state::SITE + k, super::super::state::SITE + k)] = 1e6;
            p[(POS + k, super::super::state::SITE + k)] = -9.6e5;
            p[(super::super::state::SITE + k, POS + k)] = -9.6e5;
        }
        p[(RATE, RATE)] = 8.99e-4;
        let l = sqrt_psd(&p, N);
        let back = l * l.transpose();
        for i in 0..N {
            for j in 0..N {
                let scale = (p[(i, i)] * p[(j, j)]).sqrt().max(1e-30);
                assert!(
                    (back[(i, j)] - p[(i, j)]).abs() <= 1e-12 * scale,
                    "({i}, {j}): {} vs {}",
                    back[(i, j)],
                    p[(i, j)]
                );
            }
        }
        // A held component stays held, and the leading block alone is used.
        assert_eq!(l.column(DRIFT).norm(), 0.0);
        let l9 = sqrt_psd(&p, N_MOVING);
        assert_eq!(l9.fixed_view::<3, 12>(9, 0).norm(), 0.0);
    }

    #[test]
    fn j2_pulls_inwards_at_the_equator_and_outwards_along_the_pole() {
        let (_, env) = two_body();
        let (gm, j2, r) = constants(crate::filter::CentralBody::Earth);
        let p = Vector3::new(7e6, 0.0, 0.0);
        let a0 = orbit_acceleration(&p, &env, gm, 0.0, r);
        let a2 = orbit_acceleration(&p, &env, gm, j2, r);
        let extra = (a2 - a0).x;
        let want = -1.5 * j2 * gm * r * r / 7e6f64.powi(4);
        assert!((extra / want - 1.0).abs() < 1e-12, "{extra} {want}");
        let q = Vector3::new(0.0, 0.0, 7e6);
        let polar =
            (orbit_acceleration(&q, &env, gm, j2, r) - orbit_acceleration(&q, &env, gm, 0.0, r)).z;
        assert!((polar / (-2.0 * want) - 1.0).abs() < 1e-12, "{polar}");
    }

    #[test]
    fn the_cubature_update_carries_a_linear_model_exactly() {
        // Kinematic: the covariance of constant velocity over 100 s.
        let cfg = FilterConfig {
            noise: crate::filter::ProcessNoise::perfect_clock(0.0),
            ..FilterConfig::default()
        };
        let d = Dynamics::new(
            cfg,
            None,
            Epoch0 {
                clock: ClockTime::ZERO,
                t_s: Dd::ZERO,
            },
        )
        .unwrap();
        let mut s = StateVector::zeros();
        let mut p = StateMatrix::zeros();
        p[(POS, POS)] = 4.0;
        p[(VEL, VEL)] = 0.25;
        s[VEL] = 3.0;
        let to = ClockTime::from_seconds_f64(100.0).unwrap();
        d.propagate(&mut s, &mut p, ClockTime::ZERO, to).unwrap();
        assert!((s[POS] - 300.0).abs() < 1e-9, "{}", s[POS]);
        assert!(
            (p[(POS, POS)] - (4.0 + 0.25 * 1e4)).abs() < 1e-6,
            "{}",
            p[(POS, POS)]
        );
        assert!((p[(POS, VEL)] - 25.0).abs() < 1e-9);
        assert!((p[(VEL, VEL)] - 0.25).abs() < 1e-12);
    }

    /// earth-site with an ephemeris integrates the geocentre's path: from
    /// DE421's Earth at one instant (relative to DE421's Sun), it must
    /// follow DE421's Earth for days; the two-body ellipse alone, the
    /// reference, is kilometres off within hours (the Moon).
    #[test]
    fn earth_site_follows_the_ephemeris_earth_from_one_state() {
        use crate::ephemeris::{Body, Ephemeris};
        use crate::filter::bodies::BodyPaths;
        use crate::filter::config::CentralBody;
        use crate::gravity::{Propagation, PropagationModel, ReceiverSite};
        use crate::timescale::Tdb;
        use std::sync::Arc;

        let eph = Arc::new(Ephemeris::embedded());
        let origin = Tdb::from_mjd(60_795, Dd::ZERO);
        let prop = Propagation::new(
            PropagationModel::Flat,
            eph.clone(),
            origin,
            ReceiverSite::OnEarth,
        );
        let helio = |t: f64| {
            let tdb = origin.add_seconds(t);
            eph.position_m(Body::Earth, tdb).unwrap() - eph.position_m(Body::Sun, tdb).unwrap()
        };
        let t0 = 432_000.0;
        let (r0, v0) = (helio(t0), (helio(t0 + 10.0) - helio(t0 - 10.0)) / 20.0);
        let cfg = FilterConfig {
            process_model: ProcessModel::EarthSite,
            step_s: 60.0,
            ..FilterConfig::default()
        };
        let epoch0 = Epoch0 {
            clock: ClockTime::ZERO,
            t_s: Dd::from_f64(t0),
        };
        let paths = BodyPaths::new(&prop, CentralBody::Earth, false).unwrap();
        let d = Dynamics::new(cfg, Some(paths), epoch0).unwrap();
        let reference = KeplerReference::new(epoch0.t_s, r0, v0, d.two_body_gm()).unwrap();
        let d = d.with_reference(reference);
        let mut states = [StateVector::zeros()];
        let mut from = ClockTime::ZERO;
        for (hours, within_m, kepler_beyond_m) in [(6.0, 0.1, 2e3), (72.0, 1.0, 1e5)] {
            let to = ClockTime::from_seconds_f64(hours * 3600.0).unwrap();
            d.propagate_states(&mut states, from, to).unwrap();
            from = to;
            let s = &states[0];
            let t = epoch0.t_s(to, s[CT]);
            let ref_now = reference.state(t).0;
            let model = ref_now + pos(s);
            let truth = helio(t.to_f64());
            let (e, k) = ((model - truth).norm(), (ref_now - truth).norm());
            println!("{hours} h: {e:.4} m off DE421's Earth; the ellipse alone {k:.0} m");
            assert!(e < within_m, "{hours} h: {e} m off DE421's Earth");
            assert!(
                k > kepler_beyond_m,
                "{hours} h: the ellipse alone is {k} m off"
            );
        }
    }
}
