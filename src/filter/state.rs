//! The state vector and its reference: which component is which, and how a
//! state becomes an event without losing the large terms.

use nalgebra::{SMatrix, SVector, Vector3};

use crate::dd::Dd;
use crate::source::C_M_PER_S;
use crate::time::ClockTime;

/// State dimension.
pub const N: usize = 12;
/// Dimension of the `kinematic` and `orbit` models: every component but
/// the site (which they hold at zero with zero covariance).
pub const N_MOVING: usize = 9;
/// c·(t − t0 − (τ − τ0)): the coordinate-time offset, m.
pub const CT: usize = 0;
/// Position relative to the reference, m (3 components from here).
pub const POS: usize = 1;
/// Coordinate velocity dx/dt relative to the reference's, m/s (3).
pub const VEL: usize = 4;
/// c times the clock's fractional rate error, m/s.
pub const RATE: usize = 7;
/// c times its drift, m/s².
pub const DRIFT: usize = 8;
/// `earth-site`: the receiver's position in the Earth-fixed frame, m (3).
/// There POS and VEL are the geocentre's departure from its reference
/// ellipse about the Sun ([`super::kepler_reference`]).
pub const SITE: usize = 9;

/// A state vector.
pub type StateVector = SVector<f64, N>;
/// A state covariance or transition matrix.
pub type StateMatrix = SMatrix<f64, N, N>;

/// The fixed epoch every state is counted from: a clock reading τ0 and the
/// coordinate time t0 at it (exact).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Epoch0 {
    /// τ0.
    pub clock: ClockTime,
    /// t0, s since the coordinate time origin.
    pub t_s: Dd,
}

impl Epoch0 {
    /// c·t at clock reading `tau` for a state offset `ct_offset_m`, m
    /// (double-double: c·t reaches 1e16 m).
    pub fn ct_m(&self, tau: ClockTime, ct_offset_m: f64) -> Dd {
        let dtau = (tau - self.clock).seconds_dd();
        ((self.t_s + dtau) * Dd::from_f64(C_M_PER_S)).add_f64(ct_offset_m)
    }

    /// The coordinate time at `tau`, s.
    pub fn t_s(&self, tau: ClockTime, ct_offset_m: f64) -> Dd {
        let dtau = (tau - self.clock).seconds_dd();
        (self.t_s + dtau).add_f64(ct_offset_m / C_M_PER_S)
    }
}

/// Position part of a state.
pub fn pos(s: &StateVector) -> Vector3<f64> {
    Vector3::new(s[POS], s[POS + 1], s[POS + 2])
}

/// Velocity part of a state.
pub fn vel(s: &StateVector) -> Vector3<f64> {
    Vector3::new(s[VEL], s[VEL + 1], s[VEL + 2])
}

/// Site part of a state (`earth-site`).
pub fn site(s: &StateVector) -> Vector3<f64> {
    Vector3::new(s[SITE], s[SITE + 1], s[SITE + 2])
}
