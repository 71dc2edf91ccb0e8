//! A beacon fixed on the rotating Earth (a ground station): the Earth's
//! rotation about the ICRS z axis at the nominal rate from the J2000 Earth
//! rotation angle (no precession, nutation or polar motion — enough to
//! begin with, as the issue asks).

use nalgebra::Vector3;

use super::error::BeaconError;
use super::kepler::CentralBody;
use super::state::{dd3, BeaconState};
use crate::dd::Dd;
use crate::source::C_M_PER_S;
use crate::timescale::Tdb;
use crate::visibility::{EARTH_OMEGA_RAD_S, ERA_J2000_RAD};

/// A point fixed in the Earth's rotating frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EarthSite {
    /// Earth-fixed position, m.
    pub ecef_m: Vector3<f64>,
}

impl EarthSite {
    /// Validates the position: finite, within 100 km of the surface.
    pub fn new(name: &str, ecef_m: Vector3<f64>) -> Result<EarthSite, BeaconError> {
        let r = ecef_m.norm();
        if !r.is_finite() || !(6.3e6..6.5e6).contains(&r) {
            return Err(BeaconError::BadParameter {
                name: name.to_string(),
                what: "site geocentric distance",
                value: r,
                why: "a ground site must be finite and between 6300 and 6500 km from the geocentre",
            });
        }
        Ok(EarthSite { ecef_m })
    }

    /// The geocentric state at `tdb`.
    pub fn relative_state(&self, tdb: Tdb) -> BeaconState {
        let th = tdb
            .seconds_since_j2000()
            .mul_f64(EARTH_OMEGA_RAD_S)
            .add_f64(ERA_J2000_RAD);
        let k = (th.hi / std::f64::consts::TAU).round();
        let th = (th - Dd::from_f64(std::f64::consts::TAU).mul_f64(k)).to_f64();
        let (s, c) = th.sin_cos();
        let e = &self.ecef_m;
        let w = EARTH_OMEGA_RAD_S;
        let x = Vector3::new(c * e.x - s * e.y, s * e.x + c * e.y, e.z);
        BeaconState {
            pos_m: dd3(&x),
            vel_m_s: Vector3::new(-w * x.y, w * x.x, 0.0),
            acc_m_s2: Vector3::new(-w * w * x.x, -w * w * x.y, 0.0),
        }
    }

    /// d(t − τ)/dt, constant: (v²/2 + GM/r)/c² in the geocentric frame.
    pub fn lag_rate(&self) -> f64 {
        let w = EARTH_OMEGA_RAD_S;
        let rho2 = self.ecef_m.x.powi(2) + self.ecef_m.y.powi(2);
        (0.5 * w * w * rho2 + CentralBody::EARTH.gm / self.ecef_m.norm()) / (C_M_PER_S * C_M_PER_S)
    }
}
