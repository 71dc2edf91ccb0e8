//! `earth-site`'s reference path: the two-body ellipse about the Sun
//! through the initial geocentre state, in closed form (Lagrange's f and g
//! with the eccentric-anomaly change from Kepler's equation). The state
//! holds the geocentre's departure from it (metres), not its 1.5e11 m
//! heliocentric position: integrated in f64 by ~1e8 steps of a millisecond
//! (every pulse), a 1.5e11 m coordinate took the same rounding at every
//! step and drifted by hundreds of metres in half a day.

use nalgebra::Vector3;

use crate::dd::Dd;

/// A Keplerian ellipse through a state at a time.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct KeplerReference {
    t0_s: Dd,
    r0: Vector3<f64>,
    v0: Vector3<f64>,
    mu: f64,
    /// 1 / a.
    alpha: f64,
    /// r0 · v0 / √μ.
    sigma0: f64,
}

impl KeplerReference {
    /// The ellipse of GM `mu` through position `r0` (m) and velocity `v0`
    /// (m/s) relative to the attracting body at coordinate time `t0_s`;
    /// None unless the state is bound and finite.
    pub fn new(t0_s: Dd, r0: Vector3<f64>, v0: Vector3<f64>, mu: f64) -> Option<KeplerReference> {
        let alpha = 2.0 / r0.norm() - v0.norm_squared() / mu;
        (alpha.is_finite() && alpha > 0.0 && mu > 0.0).then(|| KeplerReference {
            t0_s,
            r0,
            v0,
            mu,
            alpha,
            sigma0: r0.dot(&v0) / mu.sqrt(),
        })
    }

    /// Position and velocity on the ellipse at coordinate time `t_s`.
    pub fn state(&self, t_s: Dd) -> (Vector3<f64>, Vector3<f64>) {
        let dt = (t_s - self.t0_s).to_f64();
        let r0n = self.r0.norm();
        let a = 1.0 / self.alpha;
        let n = (self.mu * self.alpha.powi(3)).sqrt();
        let (c1, s1) = (1.0 - r0n * self.alpha, self.sigma0 * self.alpha.sqrt());
        // Kepler's equation in the change of eccentric anomaly E:
        // n Δt = E − c1 sin E + s1 (1 − cos E); its derivative is r / a.
        let m = n * dt;
        let mut e = m;
        for _ in 0..30 {
            let (se, ce) = e.sin_cos();
            let omc = 2.0 * (0.5 * e).sin().powi(2);
            let step = (e - c1 * se + s1 * omc - m) / (1.0 - c1 * ce + s1 * se);
            e -= step;
            if step.abs() <= 1e-15 * e.abs().max(1e-300) {
                break;
            }
        }
        let (se, ce) = e.sin_cos();
        let omc = 2.0 * (0.5 * e).sin().powi(2);
        let r = a * (1.0 - c1 * ce + s1 * se);
        // f − 1, g, ḟ, ġ − 1: the departures from the initial state kept
        // small, so that r0 + (…) rounds once.
        let f_m1 = -(a / r0n) * omc;
        let g = dt - (e - se) / n;
        let fdot = -(self.mu * a).sqrt() / (r * r0n) * se;
        let gdot_m1 = -(a / r) * omc;
        (
            self.r0 + (self.r0 * f_m1 + self.v0 * g),
            self.v0 + (self.r0 * fdot + self.v0 * gdot_m1),
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::gravity::GM_SUN;

    #[test]
    fn a_circular_orbit_turns_at_its_mean_motion() {
        let r = 1.496e11;
        let v = (GM_SUN / r).sqrt();
        let k = KeplerReference::new(
            Dd::from_f64(100.0),
            Vector3::new(r, 0.0, 0.0),
            Vector3::new(0.0, v, 0.0),
            GM_SUN,
        )
        .unwrap();
        let n = v / r;
        for dt in [1e-3, 10.0, 86_400.0, 3.0e7] {
            let (p, w) = k.state(Dd::from_f64(100.0 + dt));
            let want = Vector3::new(r * (n * dt).cos(), r * (n * dt).sin(), 0.0);
            assert!(
                (p - want).norm() < 1e-4 * (1.0 + dt / 86_400.0),
                "{dt}: {}",
                (p - want).norm()
            );
            let want_v = Vector3::new(-v * (n * dt).sin(), v * (n * dt).cos(), 0.0);
            assert!((w - want_v).norm() < 1e-9 * (1.0 + dt / 86_400.0), "{dt}");
        }
    }

    #[test]
    fn an_eccentric_orbit_matches_a_fine_integration_and_keeps_its_energy() {
        let r0 = Vector3::new(1.2e11, 0.5e11, 0.1e11);
        let v0 = Vector3::new(-12e3, 31e3, 2e3);
        let k = KeplerReference::new(Dd::ZERO, r0, v0, GM_SUN).unwrap();
        // RK4 with 10-s steps over 3 days (its error is far below a mm).
        let acc = |p: &Vector3<f64>| -GM_SUN / p.norm().powi(3) * p;
        let (mut p, mut v) = (r0, v0);
        let h = 10.0;
        for _ in 0..25_920 {
            let (k1p, k1v) = (v, acc(&p));
            let (k2p, k2v) = (v + k1v * (h / 2.0), acc(&(p + k1p * (h / 2.0))));
            let (k3p, k3v) = (v + k2v * (h / 2.0), acc(&(p + k2p * (h / 2.0))));
            let (k4p, k4v) = (v + k3v * h, acc(&(p + k3p * h)));
            p += (k1p + k2p * 2.0 + k3p * 2.0 + k4p) * (h / 6.0);
            v += (k1v + k2v * 2.0 + k3v * 2.0 + k4v) * (h / 6.0);
        }
        let (q, w) = k.state(Dd::from_f64(25_920.0 * h));
        assert!((q - p).norm() < 0.01, "{}", (q - p).norm());
        assert!((w - v).norm() < 1e-7, "{}", (w - v).norm());
        let energy =
            |p: &Vector3<f64>, v: &Vector3<f64>| 0.5 * v.norm_squared() - GM_SUN / p.norm();
        assert!((energy(&q, &w) / energy(&r0, &v0) - 1.0).abs() < 1e-12);
        // A millisecond on: the departure from the start is v0 Δt.
        let (p1, _) = k.state(Dd::from_f64(1e-3));
        assert!(((p1 - r0) - v0 * 1e-3).norm() < 1e-4);
        assert!(KeplerReference::new(Dd::ZERO, r0, v0 * 3.0, GM_SUN).is_none());
    }
}
