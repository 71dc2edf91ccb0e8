//! Two-body Keplerian orbits: elements -> position and velocity versus time.
//!
//! Why its own module: the Earth's heliocentric motion, a heliocentric
//! spacecraft and a low-Earth orbiter are all ellipses. The mean anomaly
//! M = M0 + n t is formed in double-double (n t reaches thousands of radians
//! in LEO), Kepler's equation M = E - e sin E is solved by Newton in f64 and
//! then polished once in double-double, and the position is assembled in
//! double-double so that a 1-AU orbit is smooth to ~1e-8 m.

use nalgebra::Vector3;

use crate::dd::Dd;
use crate::source::ecliptic_to_icrs;

use super::trig::sin_cos_dd;
use super::worldline::{DdVec3, State, WorldLine};
use super::SimError;

/// Heliocentric gravitational parameter, m³/s².
pub const GM_SUN: f64 = 1.327_124_400_18e20;
/// Geocentric gravitational parameter, m³/s².
pub const GM_EARTH: f64 = 3.986_004_418e14;
/// Astronomical unit, m (IAU 2012, exact).
pub const AU_M: f64 = 149_597_870_700.0;

/// 2π in double-double.
const TWO_PI: Dd = Dd {
    hi: std::f64::consts::TAU,
    lo: 2.449_293_598_294_706_4e-16,
};

/// Which plane the inclination and node are measured from.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ReferencePlane {
    /// The J2000 ecliptic (rotated to ICRS with the IERS 2010 obliquity).
    Ecliptic,
    /// The ICRS equator (for Earth orbiters, ignoring precession).
    Equator,
}

/// Classical orbital elements of an ellipse.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct KeplerElements {
    /// Semi-major axis, m.
    pub a_m: f64,
    /// Eccentricity, 0 <= e < 1.
    pub e: f64,
    /// Inclination, rad.
    pub i_rad: f64,
    /// Longitude of the ascending node, rad.
    pub raan_rad: f64,
    /// Argument of the pericentre, rad.
    pub argp_rad: f64,
    /// Mean anomaly at t = 0, rad.
    pub mean_anomaly_rad: f64,
    /// Gravitational parameter of the central body, m³/s².
    pub gm: f64,
    /// Reference plane of `i_rad` and `raan_rad`.
    pub plane: ReferencePlane,
}

impl KeplerElements {
    /// The Earth's heliocentric orbit, J2000-like (Standish's mean elements:
    /// a = 1.00000261 AU, e = 0.01671123, i = 0 to the ecliptic, longitude of
    /// perihelion 102.93768193°, mean longitude 100.46457166°). t = 0 is
    /// treated as J2000.0. This is a model, not an ephemeris: no planets,
    /// no Moon, Sun at the origin.
    pub fn earth() -> KeplerElements {
        let varpi = 102.937_681_93_f64;
        let mean_lon = 100.464_571_66_f64;
        KeplerElements {
            a_m: 1.000_002_61 * AU_M,
            e: 0.016_711_23,
            i_rad: 0.0,
            raan_rad: 0.0,
            argp_rad: varpi.to_radians(),
            mean_anomaly_rad: (mean_lon - varpi).to_radians(),
            gm: GM_SUN,
            plane: ReferencePlane::Ecliptic,
        }
    }

    /// A heliocentric spacecraft: a = 1.5 AU, e = 0.1, i = 5° to the
    /// ecliptic, node 40°, pericentre 60°, starting at pericentre.
    pub fn helio_spacecraft() -> KeplerElements {
        KeplerElements {
            a_m: 1.5 * AU_M,
            e: 0.1,
            i_rad: 5f64.to_radians(),
            raan_rad: 40f64.to_radians(),
            argp_rad: 60f64.to_radians(),
            mean_anomaly_rad: 0.0,
            gm: GM_SUN,
            plane: ReferencePlane::Ecliptic,
        }
    }

    /// A low Earth orbit like the ISS's: a = 6778 km, e = 0.0005, i = 51.6°
    /// to the equator, node 30°, pericentre 0°, mean anomaly 0 at t = 0.
    pub fn leo() -> KeplerElements {
        KeplerElements {
            a_m: 6_778_000.0,
            e: 0.0005,
            i_rad: 51.6f64.to_radians(),
            raan_rad: 30f64.to_radians(),
            argp_rad: 0.0,
            mean_anomaly_rad: 0.0,
            gm: GM_EARTH,
            plane: ReferencePlane::Equator,
        }
    }
}

impl KeplerElements {
    /// The osculating ellipse (ICRS-equator elements) through position
    /// `pos_m` with velocity `vel_m_s` at time `t_s` about a body of `gm` at
    /// the origin: the orbit that matches an ephemeris' state at one instant.
    /// Refuses states that are not bound ellipses, or lie in the equator
    /// (no node).
    pub fn from_state(
        pos_m: &Vector3<f64>,
        vel_m_s: &Vector3<f64>,
        gm: f64,
        t_s: f64,
    ) -> Result<KeplerElements, SimError> {
        let bad = |value, why| {
            Err(SimError::BadParameter {
                name: "orbit state",
                value,
                why,
            })
        };
        let (r, v2) = (pos_m.norm(), vel_m_s.norm_squared());
        let h = pos_m.cross(vel_m_s);
        let node = Vector3::z().cross(&h);
        if !(r > 0.0 && gm > 0.0 && h.norm() > 0.0 && t_s.is_finite()) {
            return bad(r, "needs a finite, non-radial state and a positive GM");
        }
        if node.norm() < 1e-9 * h.norm() {
            return bad(h.z, "an orbit in the equator has no ascending node");
        }
        let inv_a = 2.0 / r - v2 / gm;
        if !(inv_a.is_finite() && inv_a > 0.0) {
            return bad(inv_a, "the state is not bound (parabolic or hyperbolic)");
        }
        let evec = ((v2 - gm / r) * pos_m - pos_m.dot(vel_m_s) * vel_m_s) / gm;
        let e = evec.norm();
        let hhat = h.normalize();
        let nhat = node.normalize();
        // Near-circular orbits: measure from the node instead.
        let ehat = if e > 1e-12 { evec / e } else { nhat };
        let argp = hhat.dot(&nhat.cross(&ehat)).atan2(nhat.dot(&ehat));
        let rhat = pos_m / r;
        let nu = hhat.dot(&ehat.cross(&rhat)).atan2(ehat.dot(&rhat));
        let ea = ((1.0 - e * e).sqrt() * nu.sin()).atan2(e + nu.cos());
        let m_at_t = ea - e * ea.sin();
        let a = 1.0 / inv_a;
        let n = (gm / (a * a * a)).sqrt();
        Ok(KeplerElements {
            a_m: a,
            e,
            i_rad: hhat.z.clamp(-1.0, 1.0).acos(),
            raan_rad: node.y.atan2(node.x),
            argp_rad: argp,
            mean_anomaly_rad: (m_at_t - n * t_s).rem_euclid(std::f64::consts::TAU),
            gm,
            plane: ReferencePlane::Equator,
        })
    }
}

/// An elliptic two-body orbit about a central body fixed at the origin.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct KeplerOrbit {
    el: KeplerElements,
    /// Mean motion, rad/s.
    n: f64,
    /// Semi-minor axis, m.
    b: f64,
    /// Unit vectors towards pericentre (P) and 90° ahead (Q), ICRS.
    p: Vector3<f64>,
    q: Vector3<f64>,
}

impl KeplerOrbit {
    /// Builds the orbit; refuses non-finite elements, e outside [0, 1),
    /// a or GM not positive.
    pub fn new(el: KeplerElements) -> Result<KeplerOrbit, SimError> {
        let bad = |name, value, why| Err(SimError::BadParameter { name, value, why });
        let angles = [el.i_rad, el.raan_rad, el.argp_rad, el.mean_anomaly_rad];
        if !angles.iter().all(|x| x.is_finite()) {
            return bad("orbit angle", f64::NAN, "angles must be finite radians");
        }
        if !(el.a_m.is_finite() && el.a_m > 0.0) {
            return bad(
                "semi-major axis",
                el.a_m,
                "must be a positive number of metres",
            );
        }
        if !(el.e.is_finite() && (0.0..1.0).contains(&el.e)) {
            return bad(
                "eccentricity",
                el.e,
                "must be in [0, 1): only ellipses are modelled",
            );
        }
        if !(el.gm.is_finite() && el.gm > 0.0) {
            return bad("GM", el.gm, "must be positive (m^3/s^2)");
        }
        let n = (el.gm / (el.a_m * el.a_m * el.a_m)).sqrt();
        // Speed at pericentre: sqrt(GM/a (1+e)/(1-e)) must be below c.
        let vmax = (el.gm / el.a_m * (1.0 + el.e) / (1.0 - el.e)).sqrt();
        if vmax >= crate::source::C_M_PER_S * 0.1 {
            return Err(SimError::BadParameter {
                name: "orbit speed",
                value: vmax,
                why: "Keplerian orbits faster than 0.1 c are outside this flat-spacetime model; lower GM or raise a",
            });
        }
        let (so, co) = el.argp_rad.sin_cos();
        let (sn, cn) = el.raan_rad.sin_cos();
        let (si, ci) = el.i_rad.sin_cos();
        let mut p = Vector3::new(co * cn - so * sn * ci, co * sn + so * cn * ci, so * si);
        let mut q = Vector3::new(-so * cn - co * sn * ci, -so * sn + co * cn * ci, co * si);
        if el.plane == ReferencePlane::Ecliptic {
            p = ecliptic_to_icrs(p);
            q = ecliptic_to_icrs(q);
        }
        Ok(KeplerOrbit {
            el,
            n,
            b: el.a_m * (1.0 - el.e * el.e).sqrt(),
            p,
            q,
        })
    }

    /// The elements.
    pub fn elements(&self) -> &KeplerElements {
        &self.el
    }

    /// Orbital period, s.
    pub fn period_s(&self) -> f64 {
        std::f64::consts::TAU / self.n
    }

    /// Eccentric anomaly at time t: E as f64, its double-double correction,
    /// and sin E, cos E in double-double.
    fn eccentric_anomaly(&self, t_s: Dd) -> (f64, f64, Dd, Dd) {
        let m = t_s.mul_f64(self.n).add_f64(self.el.mean_anomaly_rad);
        let k = (m.hi / TWO_PI.hi).round();
        let m = m - TWO_PI.mul_f64(k); // now in [-π, π]
        let e = self.el.e;
        let mf = m.to_f64();
        let mut ea = if e < 0.8 {
            // Second-order start: error ~e³.
            let (sm, cm) = mf.sin_cos();
            mf + e * sm * (1.0 + e * cm)
        } else {
            std::f64::consts::PI.copysign(mf)
        };
        for _ in 0..50 {
            let (s, c) = ea.sin_cos();
            let step = (ea - e * s - mf) / (1.0 - e * c);
            ea -= step;
            // After a 1e-6 step the error is below ~e·1e-12/(1-e): the
            // double-double Newton polish below squares it away.
            if step.abs() < 1e-6 {
                break;
            }
        }
        // One double-double Newton polish of g(E) = E - e sin E - M.
        let (s, c) = sin_cos_dd(ea);
        let g = Dd::from_f64(ea) - s.mul_f64(e) - m;
        let delta = -g.to_f64() / (1.0 - e * c.to_f64());
        (ea, delta, s, c)
    }

    /// Position (double-double), velocity and acceleration relative to the
    /// central body at time t.
    pub fn relative_state(&self, t_s: Dd) -> (DdVec3, Vector3<f64>, Vector3<f64>) {
        let (_, delta, s0, c0) = self.eccentric_anomaly(t_s);
        // sin/cos of E + delta, |delta| < ~1e-12.
        let half_d2 = 0.5 * delta * delta;
        let sin_e = s0 + (c0.mul_f64(delta) - s0.mul_f64(half_d2));
        let cos_e = c0 - (s0.mul_f64(delta) + c0.mul_f64(half_d2));
        let (a, b, e) = (self.el.a_m, self.b, self.el.e);
        let xp = cos_e.add_f64(-e).mul_f64(a);
        let yp = sin_e.mul_f64(b);
        let pos = [
            xp.mul_f64(self.p.x) + yp.mul_f64(self.q.x),
            xp.mul_f64(self.p.y) + yp.mul_f64(self.q.y),
            xp.mul_f64(self.p.z) + yp.mul_f64(self.q.z),
        ];
        let (sf, cf) = (sin_e.to_f64(), cos_e.to_f64());
        let edot = self.n / (1.0 - e * cf);
        let vel = self.p * (-a * sf * edot) + self.q * (b * cf * edot);
        let r = Vector3::new(pos[0].to_f64(), pos[1].to_f64(), pos[2].to_f64());
        let rn = r.norm();
        let acc = r * (-self.el.gm / (rn * rn * rn));
        (pos, vel, acc)
    }
}

impl WorldLine for KeplerOrbit {
    /// A spacecraft on this orbit, the central body being at the origin (for
    /// heliocentric orbits: the Sun, taken as the solar-system barycentre).
    fn state(&self, t_s: Dd) -> State {
        let (pos_m, vel_m_s, acc_m_s2) = self.relative_state(t_s);
        State {
            t_s,
            pos_m,
            vel_m_s,
            acc_m_s2,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::worldline::to_f64_vec;

    #[test]
    fn earth_orbit_has_a_year_and_right_speed() {
        let o = KeplerOrbit::new(KeplerElements::earth()).unwrap();
        let year_days = o.period_s() / 86400.0;
        assert!((year_days - 365.256).abs() < 0.01, "{year_days}");
        let (x, v, _) = o.relative_state(Dd::ZERO);
        let r = to_f64_vec(&x).norm() / AU_M;
        assert!((0.98..1.02).contains(&r), "{r}");
        assert!((29.0e3..31.0e3).contains(&v.norm()), "{}", v.norm());
        // Vis-viva: v² = GM (2/r - 1/a).
        let want = GM_SUN * (2.0 / (r * AU_M) - 1.0 / o.elements().a_m);
        assert!((v.norm_squared() / want - 1.0).abs() < 1e-12);
        // The orbit is in the ecliptic: normal tilted by the obliquity.
        let h = to_f64_vec(&x).cross(&v).normalize();
        let tilt = h.z.acos().to_degrees();
        assert!((tilt - 23.439).abs() < 1e-3, "{tilt}");
    }

    #[test]
    fn velocity_is_derivative_of_position() {
        for el in [
            KeplerElements::earth(),
            KeplerElements::helio_spacecraft(),
            KeplerElements::leo(),
        ] {
            let o = KeplerOrbit::new(el).unwrap();
            let t = Dd::from_f64(30.0 * 86400.0 + 0.3);
            // A step of 1e-6 period: truncation ~7e-12 v, rounding far less.
            let h = o.period_s() * 1e-6;
            let (xp, _, _) = o.relative_state(t.add_f64(h));
            let (xm, _, _) = o.relative_state(t.add_f64(-h));
            let (_, v, a) = o.relative_state(t);
            let num = Vector3::from_fn(|i, _| (xp[i] - xm[i]).to_f64() / (2.0 * h));
            assert!((num - v).norm() < 1e-6, "{el:?}: {}", (num - v).norm());
            assert!(a.norm() > 0.0);
        }
    }

    #[test]
    fn leo_speed_about_7_67_km_s() {
        let o = KeplerOrbit::new(KeplerElements::leo()).unwrap();
        for t in [0.0, 1000.0, 2.0e6] {
            let (_, v, _) = o.relative_state(Dd::from_f64(t));
            assert!((v.norm() - 7669.0).abs() < 10.0, "{}", v.norm());
        }
        assert!(
            (o.period_s() / 60.0 - 92.56).abs() < 0.1,
            "{}",
            o.period_s() / 60.0
        );
    }

    #[test]
    fn position_is_smooth_at_1_au() {
        // Second differences over 1e-4 s would be ~1e-10 m for the true
        // orbit; f64 evaluation noise (1e-5 m) would dominate them.
        let o = KeplerOrbit::new(KeplerElements::helio_spacecraft()).unwrap();
        let t0 = Dd::from_f64(2.592e6);
        let mut worst: f64 = 0.0;
        for i in 0..200 {
            let t = t0.add_f64(i as f64 * 1.37e-4);
            let f = |dt: f64| o.relative_state(t.add_f64(dt)).0;
            let (a, b, c) = (f(-1e-4), f(0.0), f(1e-4));
            for k in 0..3 {
                worst = worst.max((a[k] + c[k] - b[k] - b[k]).to_f64().abs());
            }
        }
        assert!(worst < 1e-7, "jitter {worst:e} m");
    }

    #[test]
    fn from_state_rebuilds_the_orbit() {
        for el in [
            KeplerElements::earth(),
            KeplerElements::helio_spacecraft(),
            KeplerElements::leo(),
        ] {
            let o = KeplerOrbit::new(el).unwrap();
            let t = 1234.5;
            let (p, v, _) = o.relative_state(Dd::from_f64(t));
            let p = to_f64_vec(&p);
            let back =
                KeplerOrbit::new(KeplerElements::from_state(&p, &v, el.gm, t).unwrap()).unwrap();
            for dt in [0.0, -3000.0, 5000.0] {
                let tt = Dd::from_f64(t + dt);
                let (a, va, _) = o.relative_state(tt);
                let (b, vb, _) = back.relative_state(tt);
                let d = (to_f64_vec(&a) - to_f64_vec(&b)).norm();
                // 1e-15 of the radius (f64 elements), more for the year-long ones.
                assert!(d < 1e-3 + 1e-13 * p.norm(), "{dt}: {d}");
                assert!((va - vb).norm() < 1e-6, "{}", (va - vb).norm());
            }
        }
        let z = Vector3::zeros();
        let x = Vector3::new(7e6, 0.0, 0.0);
        assert!(KeplerElements::from_state(&z, &x, GM_EARTH, 0.0).is_err());
        // Escape speed: not an ellipse.
        let fast = Vector3::new(0.0, 0.0, 2.0 * (GM_EARTH / 7e6).sqrt());
        assert!(KeplerElements::from_state(&x, &fast, GM_EARTH, 0.0).is_err());
        // In the equator: no node.
        let eq = Vector3::new(0.0, 7.5e3, 0.0);
        assert!(KeplerElements::from_state(&x, &eq, GM_EARTH, 0.0).is_err());
    }

    #[test]
    fn bad_elements_are_refused() {
        let mut el = KeplerElements::earth();
        el.e = 1.0;
        assert!(KeplerOrbit::new(el).is_err());
        let mut el = KeplerElements::earth();
        el.a_m = -1.0;
        assert!(KeplerOrbit::new(el).is_err());
        let mut el = KeplerElements::earth();
        el.i_rad = f64::NAN;
        assert!(KeplerOrbit::new(el).is_err());
        let mut el = KeplerElements::leo();
        el.gm = 1e30;
        assert!(KeplerOrbit::new(el).is_err());
    }
}
