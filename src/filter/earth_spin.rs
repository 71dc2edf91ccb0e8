//! The Earth's rotation as the `earth-site` model knows it: a rotation at a
//! constant rate about a fixed pole, θ(t) = θ0 + ω t. The site is fixed in
//! the Earth's frame and estimated; the rotation is not (the issue's "the
//! Earth's rotation, rate and pole, is known").

use nalgebra::{Matrix3, Vector3};

use super::config_error;
use super::FilterError;
use crate::dd::Dd;

/// The rotation angle of the Earth at J2000.0, rad (IERS: 2π × 0.7790572732640).
pub const ERA_J2000_RAD: f64 = std::f64::consts::TAU * 0.779_057_273_264;
/// The Earth's nominal rotation rate, rad/s.
pub const EARTH_RATE_RAD_S: f64 = 7.292_115e-5;

/// The part of 2π that an f64 of 2π leaves out.
const TAU_LO: f64 = 2.449_293_598_294_706_4e-16;

/// `filter.earth.*`: the rotation of the Earth-fixed frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EarthSpin {
    /// θ at coordinate time 0, rad (`filter.earth.rotation_angle_rad`).
    pub angle_at_t0_rad: f64,
    /// ω, rad/s (`filter.earth.rotation_rate_rad_s`).
    pub rate_rad_s: f64,
    /// The rotation pole in ICRS axes (`filter.earth.pole`; normalised).
    pub pole: [f64; 3],
}

impl Default for EarthSpin {
    /// The simulator's Earth: ERA of J2000 at t = 0, the nominal rate,
    /// the ICRS z axis.
    fn default() -> Self {
        EarthSpin {
            angle_at_t0_rad: ERA_J2000_RAD,
            rate_rad_s: EARTH_RATE_RAD_S,
            pole: [0.0, 0.0, 1.0],
        }
    }
}

/// The Earth-fixed frame at one instant.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SpinState {
    /// Earth-fixed → ICRS axes.
    pub to_icrs: Matrix3<f64>,
    /// The angular velocity, rad/s, ICRS axes.
    pub omega: Vector3<f64>,
}

impl SpinState {
    /// ICRS position and velocity of the Earth-fixed point `site`, relative
    /// to the geocentre.
    pub fn carry(&self, site: &Vector3<f64>) -> (Vector3<f64>, Vector3<f64>) {
        let x = self.to_icrs * site;
        (x, self.omega.cross(&x))
    }

    /// ∂(ICRS velocity of a fixed point)/∂(its Earth-fixed coordinates).
    pub fn velocity_matrix(&self) -> Matrix3<f64> {
        self.omega.cross_matrix() * self.to_icrs
    }
}

impl EarthSpin {
    /// Checks the settings (names the parameter).
    pub fn validate(&self) -> Result<(), FilterError> {
        if !self.angle_at_t0_rad.is_finite() {
            return Err(config_error(
                "filter.earth.rotation_angle_rad",
                self.angle_at_t0_rad,
                "must be finite",
            ));
        }
        if !(self.rate_rad_s.is_finite() && self.rate_rad_s.abs() < 1e-2) {
            return Err(config_error(
                "filter.earth.rotation_rate_rad_s",
                self.rate_rad_s,
                "must be finite and below 0.01 rad/s",
            ));
        }
        let p = Vector3::from(self.pole);
        if !(p.iter().all(|x| x.is_finite()) && p.norm() > 0.5 && p.norm() < 2.0) {
            return Err(config_error(
                "filter.earth.pole",
                format!("{:?}", self.pole),
                "must be a unit vector [x, y, z] in ICRS axes",
            ));
        }
        Ok(())
    }

    /// The pole's tilt from the ICRS z axis as a rotation (identity for z).
    fn tilt(&self) -> Matrix3<f64> {
        let p = Vector3::from(self.pole).normalize();
        let z = Vector3::z();
        let axis = z.cross(&p);
        let s = axis.norm();
        if s < 1e-15 {
            return Matrix3::identity();
        }
        let k = (axis / s).cross_matrix();
        let c = p.z;
        Matrix3::identity() + k * s + k * k * (1.0 - c)
    }

    /// The frame at coordinate time `t_s` (s since the time origin).
    pub fn at(&self, t_s: Dd) -> SpinState {
        // θ grows by ~6.3 rad a day: formed and reduced in double-double so
        // that a year of it keeps sub-nanoradian resolution.
        let theta = t_s.mul_f64(self.rate_rad_s).add_f64(self.angle_at_t0_rad);
        let turns = (theta.hi / std::f64::consts::TAU).round();
        let theta = (theta - Dd::from_f64(std::f64::consts::TAU).mul_f64(turns))
            .add_f64(-turns * TAU_LO)
            .to_f64();
        let (s, c) = theta.sin_cos();
        let spin = Matrix3::new(c, -s, 0.0, s, c, 0.0, 0.0, 0.0, 1.0);
        let tilt = self.tilt();
        let pole = Vector3::from(self.pole).normalize();
        SpinState {
            to_icrs: tilt * spin,
            omega: pole * self.rate_rad_s,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_sidereal_day_brings_the_site_back_and_the_speed_is_omega_r() {
        let spin = EarthSpin::default();
        let site = Vector3::new(4.0e6, 3.0e6, -3.5e6);
        let day = std::f64::consts::TAU / EARTH_RATE_RAD_S;
        let t = Dd::from_f64(1.0e8);
        let (a, v) = spin.at(t).carry(&site);
        let (b, _) = spin.at(t + Dd::from_f64(day)).carry(&site);
        assert!((a - b).norm() < 1e-6, "{}", (a - b).norm());
        assert!((v.norm() - EARTH_RATE_RAD_S * 5.0e6).abs() < 1e-9);
        assert!((a.z - site.z).abs() < 1e-9);
        // The velocity is the derivative of the position.
        let h = 1.0;
        let (p1, _) = spin.at(t + Dd::from_f64(h)).carry(&site);
        let (p0, _) = spin.at(t - Dd::from_f64(h)).carry(&site);
        assert!(((p1 - p0) / (2.0 * h) - v).norm() < 1e-6);
        assert!((spin.at(t).velocity_matrix() * site - v).norm() < 1e-9);
    }

    #[test]
    fn a_tilted_pole_carries_the_z_axis_onto_itself() {
        let spin = EarthSpin {
            pole: [0.01, -0.02, (1.0f64 - 0.0005).sqrt()],
            ..EarthSpin::default()
        };
        let s = spin.at(Dd::from_f64(12_345.0));
        let pole = Vector3::from(spin.pole).normalize();
        assert!((s.to_icrs * Vector3::z() - pole).norm() < 1e-15);
        assert!((s.to_icrs.transpose() * s.to_icrs - Matrix3::identity()).norm() < 1e-14);
        assert!((s.omega.normalize() - pole).norm() < 1e-15);
        let bad = EarthSpin {
            pole: [0.0, 0.0, 0.0],
            ..EarthSpin::default()
        };
        assert!(bad.validate().is_err());
    }
}
