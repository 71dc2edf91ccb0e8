//! Receiver world-lines in the frame where the sources are at rest.
//!
//! A world-line is parametrised by the coordinate time t, in seconds since
//! the start of the simulation, held in double-double: at 30 days an f64 of
//! seconds resolves only 0.5 ns, and c t reaches 1e15 m. Positions are
//! double-double too, so that evaluating the world-line is smooth far below
//! the 1e-5 m (3e-14 s) grain of an f64 at 1 AU; velocities and accelerations
//! are small quantities and stay f64.

use std::fmt::Debug;

use nalgebra::{Vector3, Vector4};

use crate::dd::Dd;
use crate::frame::Event;
use crate::source::C_M_PER_S;

use super::SimError;

/// A 3-vector of double-doubles (a position in metres).
pub type DdVec3 = [Dd; 3];

/// Rounds a double-double 3-vector to f64.
pub fn to_f64_vec(v: &DdVec3) -> Vector3<f64> {
    Vector3::new(v[0].to_f64(), v[1].to_f64(), v[2].to_f64())
}

/// Adds an f64 vector to a double-double one.
pub fn add_f64_vec(a: &DdVec3, b: &Vector3<f64>) -> DdVec3 {
    [a[0].add_f64(b.x), a[1].add_f64(b.y), a[2].add_f64(b.z)]
}

/// The receiver's kinematic state at one coordinate time.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct State {
    /// Coordinate time since the simulation start, s.
    pub t_s: Dd,
    /// Position, m, ICRS axes, double-double.
    pub pos_m: DdVec3,
    /// Coordinate velocity dx/dt, m/s.
    pub vel_m_s: Vector3<f64>,
    /// Coordinate acceleration d²x/dt², m/s².
    pub acc_m_s2: Vector3<f64>,
}

impl State {
    /// The event (ct, x) with the position rounded to f64.
    pub fn event(&self) -> Event {
        Event {
            ct_m: self.t_s.mul_f64(C_M_PER_S),
            pos_m: to_f64_vec(&self.pos_m),
        }
    }

    /// v²/c².
    pub fn beta2(&self) -> f64 {
        self.vel_m_s.norm_squared() / (C_M_PER_S * C_M_PER_S)
    }

    /// dτ/dt = sqrt(1 - v²/c²).
    pub fn dtau_dt(&self) -> f64 {
        (1.0 - self.beta2()).max(0.0).sqrt()
    }

    /// The 4-velocity u = dr/dτ = γ (c, v), m/s.
    pub fn four_velocity(&self) -> Vector4<f64> {
        let g = 1.0 / self.dtau_dt();
        let v = self.vel_m_s;
        Vector4::new(g * C_M_PER_S, g * v.x, g * v.y, g * v.z)
    }
}

/// A time-like world-line x(t). `state` must be defined for every finite t
/// (the simulator only asks for t in [0, duration + margin]) and its velocity
/// must be the derivative of its position (the reception solver's Newton
/// step relies on it).
pub trait WorldLine: Send + Sync + Debug {
    /// The state at coordinate time `t_s` (seconds since the start).
    fn state(&self, t_s: Dd) -> State;

    /// The state of the body the receiver orbits or stands on, in the same
    /// coordinates as [`WorldLine::state`], when the world-line knows it
    /// (radial / in-track / cross-track and east / north / up frames are
    /// about it). None by default.
    fn central_body(&self, _t_s: Dd) -> Option<State> {
        None
    }

    /// A short human-readable description for logs.
    fn describe(&self) -> String {
        format!("{self:?}")
    }
}

/// Checks that a velocity is finite and below c.
pub fn check_velocity(v: &Vector3<f64>) -> Result<(), SimError> {
    let speed = v.norm();
    if !speed.is_finite() {
        return Err(SimError::BadParameter {
            name: "velocity",
            value: speed,
            why: "must be finite",
        });
    }
    if speed >= C_M_PER_S {
        return Err(SimError::Superluminal { speed_m_s: speed });
    }
    Ok(())
}

fn check_position(x: &Vector3<f64>) -> Result<(), SimError> {
    if !x.iter().all(|c| c.is_finite()) {
        return Err(SimError::BadParameter {
            name: "position",
            value: x.norm(),
            why: "every component must be finite",
        });
    }
    Ok(())
}

/// A receiver at rest at `x0` (the paper's calibration case).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AtRest {
    x0: Vector3<f64>,
}

impl AtRest {
    /// At rest at `x0_m` (metres, ICRS); non-finite positions are refused.
    pub fn new(x0_m: Vector3<f64>) -> Result<AtRest, SimError> {
        check_position(&x0_m)?;
        Ok(AtRest { x0: x0_m })
    }
}

impl WorldLine for AtRest {
    fn state(&self, t_s: Dd) -> State {
        State {
            t_s,
            pos_m: [self.x0.x.into(), self.x0.y.into(), self.x0.z.into()],
            vel_m_s: Vector3::zeros(),
            acc_m_s2: Vector3::zeros(),
        }
    }
}

/// Uniform motion x0 + v t.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Uniform {
    x0: Vector3<f64>,
    v: Vector3<f64>,
}

impl Uniform {
    /// Starts at `x0_m` and moves with velocity `v_m_s`; |v| must be below c.
    pub fn new(x0_m: Vector3<f64>, v_m_s: Vector3<f64>) -> Result<Uniform, SimError> {
        check_position(&x0_m)?;
        check_velocity(&v_m_s)?;
        Ok(Uniform { x0: x0_m, v: v_m_s })
    }
}

impl WorldLine for Uniform {
    fn state(&self, t_s: Dd) -> State {
        let p = |x0: f64, v: f64| t_s.mul_f64(v).add_f64(x0);
        State {
            t_s,
            pos_m: [
                p(self.x0.x, self.v.x),
                p(self.x0.y, self.v.y),
                p(self.x0.z, self.v.z),
            ],
            vel_m_s: self.v,
            acc_m_s2: Vector3::zeros(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn uniform_refuses_superluminal_and_nan() {
        let z = Vector3::zeros();
        assert!(matches!(
            Uniform::new(z, Vector3::new(C_M_PER_S, 0.0, 0.0)),
            Err(SimError::Superluminal { .. })
        ));
        assert!(Uniform::new(z, Vector3::new(f64::NAN, 0.0, 0.0)).is_err());
        assert!(AtRest::new(Vector3::new(0.0, f64::INFINITY, 0.0)).is_err());
    }

    #[test]
    fn uniform_position_is_double_double() {
        let u = Uniform::new(Vector3::new(1.0, 0.0, 0.0), Vector3::new(3.0e4, 0.0, 0.0)).unwrap();
        let t = Dd::from_f64(30.0 * 86400.0).add_f64(1e-12);
        let s = u.state(t);
        // x = 1 + 3e4 * (2592000 + 1e-12) = 77760000001 + 3e-8
        let rest = s.pos_m[0] - Dd::from_f64(77_760_000_001.0);
        assert!((rest.to_f64() - 3e-8).abs() < 1e-20, "{}", rest.to_f64());
        let u4 = s.four_velocity();
        let norm = u4[0] * u4[0] - u4.fixed_rows::<3>(1).norm_squared();
        assert!((norm / (C_M_PER_S * C_M_PER_S) - 1.0).abs() < 1e-15);
    }
}
