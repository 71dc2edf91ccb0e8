//! The Earth's rotation as the `earth-site` model knows it: a rotation at a
//! constant rate about a fixed pole, θ(t) = θ0 + ω t. The site is fixed in
//! the Earth's frame and estimated; the rotation is not (the issue's "the
//! Earth's rotation, rate and pole, is known").

use nalgebra::{Matrix3, Vector3};

use super::config_error;
use super::FilterError;
use crate::dd::Dd;
use crate::timescale::Tdb;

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

/// MJD 0 as a Julian date.
const MJD_ZERO_JD: f64 = 2_400_000.5;

impl EarthSpin {
    /// The Earth's rotation of date about its celestial intermediate pole
    /// (IAU 2006/2000A, SOFA's `xys06a` and `era00` by the `sofars`
    /// crate), for the filter's model near coordinate time `at_t_s`
    /// (seconds since `origin`, TDB): the pole of that instant, θ the Earth
    /// rotation angle (UT1 = UTC + `ut1_minus_utc_s`, IERS Bulletin A; 0 if
    /// unknown, |UT1 − UTC| < 0.9 s, which moves the site's longitude by up
    /// to 320 m at the equator) and ω its rate per TDB second there. Over
    /// hours the fixed pole is the real rotation to well below a metre
    /// (`tests/filter_pint.rs`); polar motion (~10 m) is left to the site
    /// estimate.
    pub fn of_date(
        origin: Tdb,
        at_t_s: f64,
        ut1_minus_utc_s: f64,
    ) -> Result<EarthSpin, FilterError> {
        if !(at_t_s.is_finite() && ut1_minus_utc_s.is_finite() && ut1_minus_utc_s.abs() < 1.0) {
            return Err(config_error(
                "filter.earth.ut1_minus_utc_s",
                ut1_minus_utc_s,
                "must be finite and below 1 s in magnitude (IERS Bulletin A's DUT1)",
            ));
        }
        let era = |t_s: f64| {
            let (utc, _) = origin.add_seconds(t_s).mjd_utc_and_tt();
            sofars::erst::era00(MJD_ZERO_JD, utc + ut1_minus_utc_s / 86_400.0)
        };
        let (_, tt) = origin.add_seconds(at_t_s).mjd_utc_and_tt();
        let (x, y, _) = sofars::pnp::xys06a(MJD_ZERO_JD, tt);
        // The rate over ±1 h (UT1 runs at TDB's rate to ~1e-8, the length
        // of day's excess: 1e-12 rad/s).
        let h = 3_600.0;
        let mut d = era(at_t_s + h) - era(at_t_s - h);
        d -= std::f64::consts::TAU * (d / std::f64::consts::TAU).floor();
        let rate = d / (2.0 * h);
        let angle = (era(at_t_s) - rate * at_t_s).rem_euclid(std::f64::consts::TAU);
        Ok(EarthSpin {
            angle_at_t0_rad: angle,
            rate_rad_s: rate,
            pole: [x, y, (1.0 - x * x - y * y).sqrt()],
        })
    }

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

    #[test]
    fn the_rotation_of_date_refuses_a_dut1_of_a_second() {
        let origin = Tdb::from_mjd(60_795, Dd::ZERO);
        assert!(EarthSpin::of_date(origin, 0.0, 0.03).is_ok());
        let e = EarthSpin::of_date(origin, 0.0, 1.5).unwrap_err();
        assert!(
            e.to_string().contains("filter.earth.ut1_minus_utc_s"),
            "{e}"
        );
    }
}
