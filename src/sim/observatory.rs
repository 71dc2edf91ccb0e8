//! Receivers attached to the Earth: an observatory on the rotating Earth and
//! a satellite in low Earth orbit, both carried by the Earth's Keplerian
//! heliocentric orbit.
//!
//! Simplifications (deliberate, documented): the Sun is at the origin and is
//! the solar-system barycentre; the Earth's orbit is a pure ellipse (no Moon,
//! no planets); the Earth's rotation axis is the ICRS z axis and the rotation
//! angle is θ(t) = θ0 + ω t (no precession, nutation or polar motion); the
//! Earth orbiter's ellipse is unperturbed (no J2, no drag). None of this
//! matters for positioning tests, which only need a smooth, realistic,
//! exactly known world-line.

use nalgebra::Vector3;

use crate::dd::Dd;

use super::kepler::{KeplerElements, KeplerOrbit};
use super::worldline::{add_f64_vec, State, WorldLine};
use super::SimError;

/// WGS84 equatorial radius, m.
pub const WGS84_A_M: f64 = 6_378_137.0;
/// WGS84 flattening.
pub const WGS84_F: f64 = 1.0 / 298.257_223_563;
/// Nominal Earth rotation rate, rad/s.
pub const EARTH_OMEGA_RAD_S: f64 = 7.292_115e-5;
/// Earth rotation angle at J2000.0, rad (IERS: 2π × 0.7790572732640).
pub const ERA_J2000_RAD: f64 = std::f64::consts::TAU * 0.779_057_273_264_0;

/// A geodetic site on the WGS84 ellipsoid.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GeodeticSite {
    /// Geodetic latitude, degrees (north positive).
    pub lat_deg: f64,
    /// Longitude, degrees (east positive).
    pub lon_deg: f64,
    /// Height above the ellipsoid, m.
    pub height_m: f64,
}

impl GeodeticSite {
    /// The Parkes radio telescope: -32.998°, 148.263°, 415 m.
    pub const PARKES: GeodeticSite = GeodeticSite {
        lat_deg: -32.998,
        lon_deg: 148.263,
        height_m: 415.0,
    };

    /// Earth-centred, Earth-fixed Cartesian coordinates, m.
    pub fn ecef_m(&self) -> Result<Vector3<f64>, SimError> {
        if !(self.lat_deg.is_finite() && self.lat_deg.abs() <= 90.0) {
            return Err(SimError::BadParameter {
                name: "latitude",
                value: self.lat_deg,
                why: "must be between -90 and 90 degrees",
            });
        }
        if !self.lon_deg.is_finite() {
            return Err(SimError::BadParameter {
                name: "longitude",
                value: self.lon_deg,
                why: "must be finite degrees",
            });
        }
        if !(self.height_m.is_finite() && self.height_m.abs() < 1.0e6) {
            return Err(SimError::BadParameter {
                name: "height",
                value: self.height_m,
                why: "must be within 1000 km of the ellipsoid (use an orbit for spacecraft)",
            });
        }
        let e2 = WGS84_F * (2.0 - WGS84_F);
        let (sp, cp) = self.lat_deg.to_radians().sin_cos();
        let (sl, cl) = self.lon_deg.to_radians().sin_cos();
        let n = WGS84_A_M / (1.0 - e2 * sp * sp).sqrt();
        let h = self.height_m;
        Ok(Vector3::new(
            (n + h) * cp * cl,
            (n + h) * cp * sl,
            (n * (1.0 - e2) + h) * sp,
        ))
    }
}

/// The Earth rotation angle θ(t) = θ0 + ω t about the ICRS z axis.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EarthRotation {
    /// θ at t = 0, rad.
    pub theta0_rad: f64,
    /// ω, rad/s.
    pub omega_rad_s: f64,
}

impl Default for EarthRotation {
    fn default() -> Self {
        EarthRotation {
            theta0_rad: ERA_J2000_RAD,
            omega_rad_s: EARTH_OMEGA_RAD_S,
        }
    }
}

impl EarthRotation {
    /// Rotates an Earth-fixed vector to ICRS axes at time t; returns the
    /// rotated position, velocity and acceleration of a point fixed on the
    /// Earth.
    pub fn carry(&self, ecef: &Vector3<f64>, t_s: Dd) -> [Vector3<f64>; 3] {
        // θ reaches ~200 rad in a month: form it in double-double, reduce.
        let th = t_s.mul_f64(self.omega_rad_s).add_f64(self.theta0_rad);
        let k = (th.hi / std::f64::consts::TAU).round();
        let th = (th - Dd::from_f64(std::f64::consts::TAU).mul_f64(k))
            .add_f64(-k * 2.449_293_598_294_706_4e-16)
            .to_f64();
        let (s, c) = th.sin_cos();
        let w = self.omega_rad_s;
        let x = Vector3::new(c * ecef.x - s * ecef.y, s * ecef.x + c * ecef.y, ecef.z);
        let v = Vector3::new(-w * x.y, w * x.x, 0.0);
        let a = Vector3::new(-w * w * x.x, -w * w * x.y, 0.0);
        [x, v, a]
    }
}

/// An observatory on the rotating Earth, which orbits the Sun.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Observatory {
    earth: KeplerOrbit,
    rotation: EarthRotation,
    site: GeodeticSite,
    ecef: Vector3<f64>,
}

impl Observatory {
    /// An observatory at `site` on the Earth with the given heliocentric
    /// orbit and rotation.
    pub fn new(
        site: GeodeticSite,
        earth: KeplerElements,
        rotation: EarthRotation,
    ) -> Result<Observatory, SimError> {
        if !(rotation.theta0_rad.is_finite()
            && rotation.omega_rad_s.is_finite()
            && rotation.omega_rad_s.abs() < 1e-2)
        {
            return Err(SimError::BadParameter {
                name: "Earth rotation rate",
                value: rotation.omega_rad_s,
                why: "θ0 and ω must be finite and |ω| < 0.01 rad/s",
            });
        }
        Ok(Observatory {
            earth: KeplerOrbit::new(earth)?,
            rotation,
            site,
            ecef: site.ecef_m()?,
        })
    }

    /// Parkes on the J2000-like Earth orbit.
    pub fn parkes() -> Observatory {
        Observatory::new(
            GeodeticSite::PARKES,
            KeplerElements::earth(),
            EarthRotation::default(),
        )
        .expect("preset values are valid")
    }

    /// The site.
    pub fn site(&self) -> GeodeticSite {
        self.site
    }

    /// The site's Earth-fixed coordinates, m.
    pub fn ecef_m(&self) -> Vector3<f64> {
        self.ecef
    }

    /// The geocentre's heliocentric state.
    pub fn geocentre(&self, t_s: Dd) -> State {
        self.earth.state(t_s)
    }
}

impl WorldLine for Observatory {
    fn state(&self, t_s: Dd) -> State {
        let g = self.earth.state(t_s);
        let [x, v, a] = self.rotation.carry(&self.ecef, t_s);
        State {
            t_s,
            pos_m: add_f64_vec(&g.pos_m, &x),
            vel_m_s: g.vel_m_s + v,
            acc_m_s2: g.acc_m_s2 + a,
        }
    }
}

/// A satellite on a Keplerian orbit about the (moving) Earth.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EarthOrbiter {
    earth: KeplerOrbit,
    orbit: KeplerOrbit,
}

impl EarthOrbiter {
    /// `orbit` is geocentric (normally [`ReferencePlane::Equator`]
    /// elements with GM of the Earth); `earth` the Earth's heliocentric orbit.
    ///
    /// [`ReferencePlane::Equator`]: super::kepler::ReferencePlane::Equator
    pub fn new(orbit: KeplerElements, earth: KeplerElements) -> Result<EarthOrbiter, SimError> {
        Ok(EarthOrbiter {
            earth: KeplerOrbit::new(earth)?,
            orbit: KeplerOrbit::new(orbit)?,
        })
    }

    /// The ISS-like preset of [`KeplerElements::leo`].
    pub fn leo() -> EarthOrbiter {
        EarthOrbiter::new(KeplerElements::leo(), KeplerElements::earth())
            .expect("preset values are valid")
    }

    /// The state relative to the geocentre.
    pub fn geocentric(&self, t_s: Dd) -> State {
        self.orbit.state(t_s)
    }

    /// The geocentre's heliocentric state.
    pub fn geocentre(&self, t_s: Dd) -> State {
        self.earth.state(t_s)
    }
}

impl WorldLine for EarthOrbiter {
    fn state(&self, t_s: Dd) -> State {
        let g = self.earth.state(t_s);
        let s = self.orbit.state(t_s);
        State {
            t_s,
            pos_m: [
                g.pos_m[0] + s.pos_m[0],
                g.pos_m[1] + s.pos_m[1],
                g.pos_m[2] + s.pos_m[2],
            ],
            vel_m_s: g.vel_m_s + s.vel_m_s,
            acc_m_s2: g.acc_m_s2 + s.acc_m_s2,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::worldline::to_f64_vec;

    #[test]
    fn parkes_geometry_and_speed() {
        let o = Observatory::parkes();
        let r = o.ecef_m().norm();
        assert!((r - 6_372_000.0).abs() < 1_000.0, "geocentric distance {r}");
        for t in [0.0, 3600.0, 43_200.0, 30.0 * 86400.0] {
            let t = Dd::from_f64(t);
            let s = o.state(t);
            let v = s.vel_m_s.norm();
            assert!((29.0e3..31.0e3).contains(&v), "{v}");
            let g = o.geocentre(t);
            let rel = to_f64_vec(&s.pos_m) - to_f64_vec(&g.pos_m);
            assert!((rel.norm() - r).abs() < 1e-3);
            let vrot = (s.vel_m_s - g.vel_m_s).norm();
            // ω R cos(lat) with geocentric latitude ~ -32.8°.
            assert!((vrot - 390.6).abs() < 1.0, "rotation speed {vrot}");
        }
    }

    #[test]
    fn sidereal_day() {
        let o = Observatory::parkes();
        let day = std::f64::consts::TAU / EARTH_OMEGA_RAD_S;
        let [a, _, _] = EarthRotation::default().carry(&o.ecef_m(), Dd::ZERO);
        let [b, _, _] = EarthRotation::default().carry(&o.ecef_m(), Dd::from_f64(day));
        assert!((a - b).norm() < 1e-6, "{}", (a - b).norm());
        // The nominal ω = 7.292115e-5 rad/s gives 86164.10 s (the true stellar
        // day is 86164.0989 s).
        assert!((day - 86164.10).abs() < 0.005, "{day}");
    }

    #[test]
    fn leo_speed_relative_to_earth() {
        let l = EarthOrbiter::leo();
        for t in [0.0, 2000.0, 30.0 * 86400.0] {
            let t = Dd::from_f64(t);
            let rel = l.state(t).vel_m_s - l.geocentre(t).vel_m_s;
            assert!((rel.norm() - 7.67e3).abs() < 10.0, "{}", rel.norm());
            let r = to_f64_vec(&l.geocentric(t).pos_m).norm();
            assert!((r - 6_778_000.0).abs() < 4_000.0, "{r}");
        }
    }

    #[test]
    fn bad_sites_are_refused() {
        let mut s = GeodeticSite::PARKES;
        s.lat_deg = 91.0;
        assert!(s.ecef_m().is_err());
        s.lat_deg = f64::NAN;
        assert!(s.ecef_m().is_err());
        let rot = EarthRotation {
            omega_rad_s: f64::INFINITY,
            ..EarthRotation::default()
        };
        assert!(Observatory::new(GeodeticSite::PARKES, KeplerElements::earth(), rot).is_err());
    }
}
