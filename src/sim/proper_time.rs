//! The receiver's proper time along its world-line, τ(t) = ∫ sqrt(1 - v²/c²) dt
//! (special relativity only: the simulation is in flat spacetime).
//!
//! Why this shape: τ itself reaches 2.6e6 s in a month, where f64 resolves
//! 0.5 ns. So we integrate the *small* lag D(t) = t - τ = ∫ g dt with
//! g = 1 - dτ/dt = β²/(1 + sqrt(1 - β²)) (no cancellation) in f64, and keep
//! τ = t - D in double-double. The integral uses 6-point Gauss–Legendre
//! quadrature on fixed knots (default every 60 s); inside an interval D is
//! the exact integral of the degree-5 polynomial through the six samples,
//! which is continuous at the knots and is what the quadrature integrates.
//! For an Earth-bound receiver g ~ 1e-8 and the interpolation error is far
//! below 1e-18 s per interval.

use crate::dd::Dd;

use super::worldline::WorldLine;
use super::SimError;

/// Gauss–Legendre points on [-1, 1] (6 points).
const GL_X: [f64; 6] = [
    -0.932_469_514_203_152,
    -0.661_209_386_466_264_5,
    -0.238_619_186_083_196_9,
    0.238_619_186_083_196_9,
    0.661_209_386_466_264_5,
    0.932_469_514_203_152,
];
/// Gauss–Legendre weights (sum 2).
const GL_W: [f64; 6] = [
    0.171_324_492_379_170_3,
    0.360_761_573_048_138_6,
    0.467_913_934_572_691,
    0.467_913_934_572_691,
    0.360_761_573_048_138_6,
    0.171_324_492_379_170_3,
];

/// Largest number of knot intervals (memory guard: 48 MB).
pub const MAX_INTERVALS: usize = 1_000_000;

/// Inverse of the Vandermonde matrix V[m][i] = x_m^i on the GL points.
fn vandermonde_inverse() -> [[f64; 6]; 6] {
    let mut a = [[0.0; 12]; 6];
    for (m, row) in a.iter_mut().enumerate() {
        for (i, x) in row.iter_mut().take(6).enumerate() {
            *x = GL_X[m].powi(i as i32);
        }
        row[6 + m] = 1.0;
    }
    // Gauss–Jordan with partial pivoting (6×6, well conditioned).
    for col in 0..6 {
        let piv = (col..6)
            .max_by(|&p, &q| a[p][col].abs().total_cmp(&a[q][col].abs()))
            .unwrap_or(col);
        a.swap(col, piv);
        let d = a[col][col];
        for x in a[col].iter_mut() {
            *x /= d;
        }
        for r in 0..6 {
            if r != col {
                let f = a[r][col];
                let pivot_row = a[col];
                for (x, p) in a[r].iter_mut().zip(pivot_row) {
                    *x -= f * p;
                }
            }
        }
    }
    let mut inv = [[0.0; 6]; 6];
    for (i, row) in inv.iter_mut().enumerate() {
        row.copy_from_slice(&a[i][6..]);
    }
    inv
}

/// τ(t) and its inverse, tabulated on knots over [0, horizon].
#[derive(Clone, Debug)]
pub struct ProperTime {
    knot_s: f64,
    /// D at the start of each interval, and at the end of the last.
    lag_at_knot: Vec<Dd>,
    /// Per interval: monomial coefficients of g in u = 2 (t - t_j)/h - 1.
    coef: Vec<[f64; 6]>,
}

/// 1 - sqrt(1 - b2) without cancellation.
fn g_of_beta2(b2: f64) -> f64 {
    b2 / (1.0 + (1.0 - b2).sqrt())
}

impl ProperTime {
    /// Integrates along `wl` from t = 0 to at least `horizon_s`, with knots
    /// every `knot_s` seconds.
    pub fn new(wl: &dyn WorldLine, horizon_s: f64, knot_s: f64) -> Result<ProperTime, SimError> {
        if !(knot_s.is_finite() && knot_s > 0.0 && knot_s <= 86_400.0) {
            return Err(SimError::BadParameter {
                name: "proper-time knot spacing",
                value: knot_s,
                why: "must be in (0, 86400] s; 60 s is a good default",
            });
        }
        if !(horizon_s.is_finite() && horizon_s >= 0.0) {
            return Err(SimError::BadParameter {
                name: "proper-time horizon",
                value: horizon_s,
                why: "must be a finite non-negative number of seconds",
            });
        }
        let n = ((horizon_s / knot_s).ceil() as usize).max(1);
        if n > MAX_INTERVALS {
            return Err(SimError::BadParameter {
                name: "proper-time knot spacing",
                value: knot_s,
                why: "gives more than 1e6 intervals over the duration; use wider knots or a shorter run",
            });
        }
        let vinv = vandermonde_inverse();
        let mut lag_at_knot = Vec::with_capacity(n + 1);
        let mut coef = Vec::with_capacity(n);
        let mut lag = Dd::ZERO;
        lag_at_knot.push(lag);
        for j in 0..n {
            let t0 = Dd::prod(knot_s, j as f64);
            let mut g = [0.0; 6];
            for (gm, x) in g.iter_mut().zip(GL_X) {
                let s = wl.state(t0.add_f64(0.5 * knot_s * (1.0 + x)));
                let b2 = s.beta2();
                if !(b2.is_finite() && b2 < 1.0) {
                    return Err(SimError::Superluminal {
                        speed_m_s: b2.sqrt() * crate::source::C_M_PER_S,
                    });
                }
                *gm = g_of_beta2(b2);
            }
            let integral: f64 = 0.5 * knot_s * g.iter().zip(GL_W).map(|(a, w)| a * w).sum::<f64>();
            lag = lag.add_f64(integral);
            lag_at_knot.push(lag);
            let mut c = [0.0; 6];
            for (i, ci) in c.iter_mut().enumerate() {
                *ci = (0..6).map(|m| vinv[i][m] * g[m]).sum();
            }
            coef.push(c);
        }
        Ok(ProperTime {
            knot_s,
            lag_at_knot,
            coef,
        })
    }

    /// The end of the tabulated range, s.
    pub fn horizon_s(&self) -> f64 {
        self.knot_s * self.coef.len() as f64
    }

    /// Interval index and local coordinate u in [-1, 1].
    fn locate(&self, t_s: Dd) -> Result<(usize, f64), SimError> {
        let tf = t_s.to_f64();
        let slack = 1e-3;
        if !(tf >= -slack && tf <= self.horizon_s() + slack) {
            return Err(SimError::OutOfRange {
                t_s: tf,
                horizon_s: self.horizon_s(),
            });
        }
        let j = ((tf / self.knot_s).floor().max(0.0) as usize).min(self.coef.len() - 1);
        let local = (t_s - Dd::prod(self.knot_s, j as f64)).to_f64();
        Ok((j, 2.0 * local / self.knot_s - 1.0))
    }

    /// The lag D(t) = t - τ(t), s.
    pub fn lag_s(&self, t_s: Dd) -> Result<Dd, SimError> {
        let (j, u) = self.locate(t_s)?;
        let c = &self.coef[j];
        // ∫_{-1}^{u} Σ c_i x^i dx = Σ c_i (u^{i+1} - (-1)^{i+1}) / (i+1).
        let mut up = u;
        let mut m1 = -1.0;
        let mut acc = 0.0;
        for (i, ci) in c.iter().enumerate() {
            acc += ci * (up - m1) / (i as f64 + 1.0);
            up *= u;
            m1 = -m1;
        }
        Ok(self.lag_at_knot[j].add_f64(0.5 * self.knot_s * acc))
    }

    /// Proper time τ(t), s, double-double.
    pub fn tau_s(&self, t_s: Dd) -> Result<Dd, SimError> {
        Ok(t_s - self.lag_s(t_s)?)
    }

    /// dτ/dt at t.
    pub fn dtau_dt(&self, t_s: Dd) -> Result<f64, SimError> {
        let (j, u) = self.locate(t_s)?;
        let g = self.coef[j].iter().rev().fold(0.0, |acc, ci| acc * u + ci);
        Ok(1.0 - g)
    }

    /// The coordinate time at which the proper time is `tau_s` (Newton).
    pub fn t_of_tau(&self, tau_s: Dd) -> Result<Dd, SimError> {
        let mut t = tau_s;
        for _ in 0..4 {
            // Lag is nearly constant: converges in 1-2 steps.
            let r = self.tau_s(t)? - tau_s;
            let step = r.to_f64() / self.dtau_dt(t)?;
            t = t.add_f64(-step);
            if step.abs() < 1e-20 {
                break;
            }
        }
        let r = (self.tau_s(t)? - tau_s).to_f64();
        if r.is_nan() || r.abs() >= 1e-15 {
            return Err(SimError::NoConvergence {
                what: "t(τ) inversion",
                residual_s: r,
            });
        }
        Ok(t)
    }
}

#[cfg(test)]
mod tests {
    use nalgebra::Vector3;

    use super::*;
    use crate::sim::observatory::{EarthOrbiter, Observatory};
    use crate::sim::worldline::{AtRest, Uniform};
    use crate::source::C_M_PER_S;

    const DAY30: f64 = 30.0 * 86400.0;

    #[test]
    fn gauss_legendre_table_is_right() {
        // Exact for polynomials up to degree 11.
        for k in 0..12 {
            let q: f64 = GL_X.iter().zip(GL_W).map(|(x, w)| w * x.powi(k)).sum();
            let want = if k % 2 == 1 {
                0.0
            } else {
                2.0 / (k as f64 + 1.0)
            };
            assert!((q - want).abs() < 1e-15, "x^{k}: {q} vs {want}");
        }
    }

    #[test]
    fn uniform_motion_is_exact() {
        for speed in [3.0e4, 3.0e6] {
            let v = Vector3::new(0.6, -0.48, 0.64) * speed;
            let u = Uniform::new(Vector3::new(1.0e11, 0.0, 0.0), v).unwrap();
            let pt = ProperTime::new(&u, DAY30 + 10.0, 60.0).unwrap();
            let b2 = Dd::from_f64(v.norm_squared()) / Dd::prod(C_M_PER_S, C_M_PER_S);
            let gamma_inv = (Dd::ONE - b2).sqrt();
            for t in [0.0, 1.5, 12_345.678, DAY30 - 0.3, DAY30] {
                let t = Dd::from_f64(t).add_f64(1e-13);
                let want = t * gamma_inv;
                let err = (pt.tau_s(t).unwrap() - want).to_f64().abs();
                assert!(err < 1e-13, "v={speed}, t={}: {err:e}", t.to_f64());
                let back = (pt.t_of_tau(want).unwrap() - t).to_f64().abs();
                assert!(back < 1e-13, "round trip {back:e}");
            }
        }
    }

    #[test]
    fn at_rest_tau_is_t() {
        let pt = ProperTime::new(&AtRest::new(Vector3::zeros()).unwrap(), 1000.0, 60.0).unwrap();
        let t = Dd::from_f64(777.25).add_f64(3e-17);
        assert_eq!(pt.tau_s(t).unwrap(), t);
    }

    #[test]
    fn knot_spacing_does_not_matter_for_orbits() {
        // Halving the knots changes τ by far less than a picosecond: the
        // integration is converged.
        let obs = Observatory::parkes();
        let leo = EarthOrbiter::leo();
        let wls: [&dyn WorldLine; 2] = [&obs, &leo];
        for wl in wls {
            let a = ProperTime::new(wl, DAY30, 60.0).unwrap();
            let b = ProperTime::new(wl, DAY30, 30.0).unwrap();
            for t in [1234.5, 86_400.0 * 7.3, DAY30 - 17.0] {
                let t = Dd::from_f64(t);
                let d = (a.tau_s(t).unwrap() - b.tau_s(t).unwrap()).to_f64().abs();
                assert!(d < 1e-14, "{}: {d:e}", wl.describe());
                let back = (a.t_of_tau(a.tau_s(t).unwrap()).unwrap() - t)
                    .to_f64()
                    .abs();
                assert!(back < 1e-13, "{back:e}");
            }
            // The lag is of the expected size: |v|²/2c² ~ 5e-9 for 30 km/s.
            let lag = a.lag_s(Dd::from_f64(DAY30)).unwrap().to_f64() / DAY30;
            assert!((4.0e-9..6.0e-9).contains(&lag), "{lag:e}");
        }
    }

    #[test]
    fn refuses_bad_input() {
        let wl = AtRest::new(Vector3::zeros()).unwrap();
        assert!(ProperTime::new(&wl, 100.0, 0.0).is_err());
        assert!(ProperTime::new(&wl, f64::NAN, 60.0).is_err());
        let pt = ProperTime::new(&wl, 100.0, 60.0).unwrap();
        assert!(matches!(
            pt.tau_s(Dd::from_f64(500.0)),
            Err(SimError::OutOfRange { .. })
        ));
    }
}
