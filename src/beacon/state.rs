//! A beacon's kinematic state at one coordinate time.

use nalgebra::Vector3;

use crate::dd::Dd;

/// Position (double-double: SSB distances reach 1e12 m and the far-source
/// test 1e20 m), velocity and acceleration, ICRS axes, SSB-centred.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BeaconState {
    /// Position, m.
    pub pos_m: [Dd; 3],
    /// Coordinate velocity dx/dt, m/s.
    pub vel_m_s: Vector3<f64>,
    /// Coordinate acceleration, m/s² (for predictors only).
    pub acc_m_s2: Vector3<f64>,
}

impl BeaconState {
    /// A body-relative state added to a body's SSB position.
    pub fn offset(base: [Dd; 3], base_vel: Vector3<f64>, rel: &BeaconState) -> BeaconState {
        BeaconState {
            pos_m: [
                base[0] + rel.pos_m[0],
                base[1] + rel.pos_m[1],
                base[2] + rel.pos_m[2],
            ],
            vel_m_s: base_vel + rel.vel_m_s,
            acc_m_s2: rel.acc_m_s2,
        }
    }

    /// Position rounded to f64.
    pub fn pos_f64(&self) -> Vector3<f64> {
        Vector3::new(
            self.pos_m[0].to_f64(),
            self.pos_m[1].to_f64(),
            self.pos_m[2].to_f64(),
        )
    }

    /// `point - self.pos` in f64, formed in double-double (no cancellation
    /// of the large SSB coordinates).
    pub fn to_point(&self, point: &[Dd; 3]) -> Vector3<f64> {
        Vector3::new(
            (point[0] - self.pos_m[0]).to_f64(),
            (point[1] - self.pos_m[1]).to_f64(),
            (point[2] - self.pos_m[2]).to_f64(),
        )
    }
}

/// Lifts an f64 vector to double-double.
pub fn dd3(v: &Vector3<f64>) -> [Dd; 3] {
    [Dd::from_f64(v.x), Dd::from_f64(v.y), Dd::from_f64(v.z)]
}
