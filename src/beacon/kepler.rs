//! Keplerian elements about an ephemeris body, propagated with two-body
//! motion plus the secular J2 drift of the node, the perigee and the mean
//! anomaly (Brouwer's first-order rates), and the proper time of a clock on
//! that orbit.
//!
//! The clock's proper time is that of the body's local frame, monopole
//! field: dτ/dt = 1 − (v²/2 + GM/r)/c², which on a Kepler ellipse
//! integrates in closed form to t − τ = (GM/c²)[2(E − E0)/(a n) − Δt/(2a)]
//! (E the eccentric anomaly; this holds the familiar −2√(GMa) e sin E/c²
//! eccentricity term). The J2 potential, the body's motion about the SSB and
//! third bodies are left out of the clock: they are the clock's definition
//! here, shared by the simulator and the solver.

use nalgebra::{Matrix3, Vector3};

use super::error::BeaconError;
use super::state::BeaconState;
use crate::ephemeris::Body;
use crate::source::C_M_PER_S;
use crate::timescale::Tdb;

/// A body a beacon may orbit: its ephemeris entry, GM, J2 and equatorial
/// radius (the J2 reference radius and the lowest periapsis allowed).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CentralBody {
    /// The ephemeris body.
    pub body: Body,
    /// GM, m³/s².
    pub gm: f64,
    /// Second zonal harmonic (unnormalised).
    pub j2: f64,
    /// Equatorial radius, m.
    pub radius_m: f64,
}

impl CentralBody {
    /// The Earth (EGM2008 GM, J2; WGS84 radius).
    pub const EARTH: CentralBody = CentralBody {
        body: Body::Earth,
        gm: 3.986_004_418e14,
        j2: 1.082_626_68e-3,
        radius_m: 6_378_137.0,
    };
    /// The Moon (GRAIL GL0660B GM and J2).
    pub const MOON: CentralBody = CentralBody {
        body: Body::Moon,
        gm: 4.902_800_1e12,
        j2: 2.033_0e-4,
        radius_m: 1_738_000.0,
    };
    /// Mars (system barycentre of the ephemeris; GM of the system, J2 of
    /// the planet).
    pub const MARS: CentralBody = CentralBody {
        body: Body::Mars,
        gm: 4.282_837e13,
        j2: 1.960_45e-3,
        radius_m: 3_396_190.0,
    };
    /// The Sun.
    pub const SUN: CentralBody = CentralBody {
        body: Body::Sun,
        gm: 1.327_124_400_18e20,
        j2: 2.0e-7,
        radius_m: 6.957e8,
    };

    /// By name: `earth`, `moon`, `mars`, `sun` (case-insensitive).
    pub fn by_name(name: &str) -> Option<CentralBody> {
        match name.trim().to_ascii_lowercase().as_str() {
            "earth" => Some(CentralBody::EARTH),
            "moon" => Some(CentralBody::MOON),
            "mars" => Some(CentralBody::MARS),
            "sun" => Some(CentralBody::SUN),
            _ => None,
        }
    }
}

/// Osculating-mean Keplerian elements at a TDB epoch, ICRS axes.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OrbitElements {
    /// Semi-major axis, m.
    pub a_m: f64,
    /// Eccentricity, [0, 1).
    pub e: f64,
    /// Inclination to the ICRS equator, rad.
    pub i_rad: f64,
    /// Right ascension of the ascending node, rad.
    pub raan_rad: f64,
    /// Argument of periapsis, rad.
    pub argp_rad: f64,
    /// Mean anomaly at the epoch, rad.
    pub mean_anomaly_rad: f64,
    /// The epoch.
    pub epoch: Tdb,
}

/// A validated orbit with its J2 rates.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct KeplerJ2 {
    /// The elements.
    pub elements: OrbitElements,
    /// The body.
    pub central: CentralBody,
    n: f64,
    raan_dot: f64,
    argp_dot: f64,
    m_dot: f64,
    e_anom0: f64,
}

fn solve_kepler(m: f64, e: f64) -> f64 {
    let m = m.rem_euclid(std::f64::consts::TAU);
    let mut ea = if e < 0.8 { m } else { std::f64::consts::PI };
    for _ in 0..50 {
        let d = (ea - e * ea.sin() - m) / (1.0 - e * ea.cos());
        ea -= d;
        if d.abs() < 1e-15 {
            break;
        }
    }
    ea
}

fn rotation(raan: f64, i: f64, argp: f64) -> Matrix3<f64> {
    let rz = |a: f64| {
        let (s, c) = a.sin_cos();
        Matrix3::new(c, -s, 0.0, s, c, 0.0, 0.0, 0.0, 1.0)
    };
    let (si, ci) = i.sin_cos();
    let rx = Matrix3::new(1.0, 0.0, 0.0, 0.0, ci, -si, 0.0, si, ci);
    rz(raan) * rx * rz(argp)
}

impl KeplerJ2 {
    /// Validates the elements: a > 0, 0 <= e < 1, periapsis above the
    /// body's radius, every angle finite.
    pub fn new(
        name: &str,
        elements: OrbitElements,
        central: CentralBody,
    ) -> Result<KeplerJ2, BeaconError> {
        let no = |what: String| BeaconError::NoOrbit {
            name: name.to_string(),
            what,
        };
        let el = elements;
        if !el.a_m.is_finite() || el.a_m <= 0.0 {
            return Err(no(format!(
                "semi-major axis a = {} m must be positive and finite (a <= 0 is no ellipse)",
                el.a_m
            )));
        }
        if !el.e.is_finite() || !(0.0..1.0).contains(&el.e) {
            return Err(no(format!(
                "eccentricity e = {} must be in [0, 1) for an ellipse",
                el.e
            )));
        }
        for (what, v) in [
            ("inclination", el.i_rad),
            ("node", el.raan_rad),
            ("argument of periapsis", el.argp_rad),
            ("mean anomaly", el.mean_anomaly_rad),
        ] {
            if !v.is_finite() {
                return Err(no(format!("{what} = {v} rad is not finite")));
            }
        }
        if !el.epoch.seconds_since_j2000().is_finite() {
            return Err(no("the epoch is not finite".to_string()));
        }
        let peri = el.a_m * (1.0 - el.e);
        if peri <= central.radius_m {
            return Err(no(format!(
                "periapsis {peri:.0} m is inside the {} (radius {:.0} m)",
                central.body, central.radius_m
            )));
        }
        let n = (central.gm / el.a_m.powi(3)).sqrt();
        let p = el.a_m * (1.0 - el.e * el.e);
        let k = central.j2 * (central.radius_m / p).powi(2);
        let ci = el.i_rad.cos();
        let raan_dot = -1.5 * n * k * ci;
        let argp_dot = 0.75 * n * k * (5.0 * ci * ci - 1.0);
        let m_dot = n * (1.0 + 0.75 * k * (1.0 - el.e * el.e).sqrt() * (3.0 * ci * ci - 1.0));
        let e_anom0 = solve_kepler(el.mean_anomaly_rad, el.e);
        Ok(KeplerJ2 {
            elements: el,
            central,
            n,
            raan_dot,
            argp_dot,
            m_dot,
            e_anom0,
        })
    }

    /// Orbital period 2π/Ṁ, s.
    pub fn period_s(&self) -> f64 {
        std::f64::consts::TAU / self.m_dot
    }

    /// The body-relative state `dt` seconds after the epoch.
    pub fn relative_state(&self, dt: f64) -> BeaconState {
        let el = &self.elements;
        let m = el.mean_anomaly_rad + self.m_dot * dt;
        let ea = solve_kepler(m, el.e);
        let (s, c) = ea.sin_cos();
        let b = el.a_m * (1.0 - el.e * el.e).sqrt();
        let e_dot = self.m_dot / (1.0 - el.e * c);
        let p = Vector3::new(el.a_m * (c - el.e), b * s, 0.0);
        let pv = Vector3::new(-el.a_m * s * e_dot, b * c * e_dot, 0.0);
        let rot = rotation(
            el.raan_rad + self.raan_dot * dt,
            el.i_rad,
            el.argp_rad + self.argp_dot * dt,
        );
        let r = rot * p;
        let h = rot * Vector3::z();
        let w = Vector3::z() * self.raan_dot + h * self.argp_dot;
        let v = rot * pv + w.cross(&r);
        let acc = -r * (self.central.gm / r.norm().powi(3));
        BeaconState {
            pos_m: super::state::dd3(&r),
            vel_m_s: v,
            acc_m_s2: acc,
        }
    }

    /// The unwrapped eccentric anomaly `dt` after the epoch.
    fn e_unwrapped(&self, dt: f64) -> (f64, f64) {
        let el = &self.elements;
        let m_unwrapped = el.mean_anomaly_rad + self.m_dot * dt;
        let ea = solve_kepler(m_unwrapped, el.e);
        (m_unwrapped + el.e * ea.sin(), ea)
    }

    /// t − τ accumulated since the epoch, s, and its rate d(t − τ)/dt.
    pub fn proper_lag(&self, dt: f64) -> (f64, f64) {
        let el = &self.elements;
        let gm_c2 = self.central.gm / (C_M_PER_S * C_M_PER_S);
        let (e_now, ea) = self.e_unwrapped(dt);
        let e_then = el.mean_anomaly_rad + el.e * self.e_anom0.sin();
        let k = 2.0 / (el.a_m * self.n);
        let lag = gm_c2 * (k * (e_now - e_then) - dt / (2.0 * el.a_m));
        let e_dot = self.m_dot / (1.0 - el.e * ea.cos());
        let rate = gm_c2 * (k * e_dot - 1.0 / (2.0 * el.a_m));
        (lag, rate)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dd::Dd;

    fn leo(e: f64) -> OrbitElements {
        OrbitElements {
            a_m: 7.0e6,
            e,
            i_rad: 0.9,
            raan_rad: 0.3,
            argp_rad: 1.1,
            mean_anomaly_rad: 0.4,
            epoch: Tdb::from_mjd(60676, Dd::ZERO),
        }
    }

    #[test]
    fn velocity_is_the_derivative_of_position_and_energy_is_kepler() {
        let k = KeplerJ2::new("b", leo(0.05), CentralBody::EARTH).unwrap();
        for dt in [0.0, 1234.5, 86_400.0] {
            // h: truncation v (n h)^2 / 6 ~ 4e-6 m/s, rounding of the mean
            // anomaly at a day (1e-14 rad) ~ 1e-6 m/s.
            let h = 0.05;
            let p = |t: f64| k.relative_state(t).pos_f64();
            let num = (p(dt + h) - p(dt - h)) / (2.0 * h);
            let v = k.relative_state(dt).vel_m_s;
            assert!((num - v).norm() < 1e-5, "{}", (num - v).norm());
        }
        // The clock rate is (v²/2 + GM/r)/c² to first order in J2.
        let s = k.relative_state(500.0);
        let r = s.pos_f64().norm();
        let want =
            (s.vel_m_s.norm_squared() / 2.0 + CentralBody::EARTH.gm / r) / (C_M_PER_S * C_M_PER_S);
        let (_, rate) = k.proper_lag(500.0);
        assert!((rate / want - 1.0).abs() < 3e-3, "{rate:e} vs {want:e}");
        // The lag is the integral of its rate.
        let (l0, _) = k.proper_lag(0.0);
        assert_eq!(l0, 0.0);
        let n = 2000;
        let t1 = 3000.0;
        let integral: f64 = (0..n)
            .map(|j| k.proper_lag((j as f64 + 0.5) * t1 / n as f64).1 * t1 / n as f64)
            .sum();
        let (l1, _) = k.proper_lag(t1);
        assert!((integral - l1).abs() < 1e-14, "{integral:e} vs {l1:e}");
    }

    #[test]
    fn elements_that_describe_no_orbit_are_refused() {
        for (e, a) in [
            (1.0, 7e6),
            (1.5, 7e6),
            (f64::NAN, 7e6),
            (0.1, -7e6),
            (0.1, 0.0),
            (0.1, f64::NAN),
            (0.5, 7e6),
        ] {
            let el = OrbitElements {
                a_m: a,
                e,
                ..leo(0.0)
            };
            let err = KeplerJ2::new("bad", el, CentralBody::EARTH).unwrap_err();
            assert!(matches!(err, BeaconError::NoOrbit { .. }), "{err}");
            assert!(err.to_string().contains("bad"));
        }
    }
}
