//! Weighted least-squares polynomial fit on a centred, scaled abscissa.
//!
//! The abscissa is u = (tau - tau_c) / scale with |u| <= 1, so monomials up
//! to degree 8 stay well conditioned; the ordinate is a small detrended
//! phase, so f64 suffices here (the large parts are kept in double-double by
//! the caller).

use nalgebra::{DMatrix, DVector};
use thiserror::Error;

/// Highest supported polynomial degree.
pub const MAX_DEGREE: usize = 8;

/// Why a fit failed.
#[derive(Debug, Error, PartialEq)]
pub enum FitError {
    /// Not enough points for the degree (need degree + 2 for one dof).
    #[error("{have} pulses in the window, need at least {need} for degree {degree}; widen the window or lower the degree")]
    TooFewPoints {
        /// Points available.
        have: usize,
        /// Points needed.
        need: usize,
        /// Degree asked for.
        degree: usize,
    },
    /// Degree above [`MAX_DEGREE`].
    #[error("polynomial degree {0} is above the maximum {MAX_DEGREE}")]
    DegreeTooHigh(usize),
    /// The normal matrix is singular (points bunched at one abscissa).
    #[error("the pulses in the window do not determine a degree-{0} polynomial (too few distinct times)")]
    Singular(usize),
}

/// The fitted polynomial and its covariance (in u).
#[derive(Clone, Debug)]
pub struct PolyFit {
    /// Coefficients c_j of u^j.
    pub coeffs: DVector<f64>,
    /// Their covariance (inverse normal matrix).
    pub cov: DMatrix<f64>,
    /// Weighted sum of squared residuals.
    pub chi2: f64,
    /// Points minus coefficients.
    pub dof: usize,
}

impl PolyFit {
    /// Fits `z(u)` of `degree` to points `(u, z, weight)`.
    pub fn fit(points: &[(f64, f64, f64)], degree: usize) -> Result<PolyFit, FitError> {
        if degree > MAX_DEGREE {
            return Err(FitError::DegreeTooHigh(degree));
        }
        let m = degree + 1;
        if points.len() < m + 1 {
            return Err(FitError::TooFewPoints {
                have: points.len(),
                need: m + 1,
                degree,
            });
        }
        let mut pw = vec![0.0; 2 * m - 1];
        // Accumulate power sums sum w u^k (Hankel normal matrix).
        let mut rhs = vec![0.0; m];
        for &(u, z, w) in points {
            let mut p = w;
            for (k, s) in pw.iter_mut().enumerate() {
                *s += p;
                if k < m {
                    rhs[k] += p * z;
                }
                p *= u;
            }
        }
        PolyFit::from_normal_equations(&pw, &rhs, points.len(), degree, |coeffs| {
            points
                .iter()
                .map(|&(u, z, w)| {
                    let r = z - eval(coeffs, u);
                    w * r * r
                })
                .sum()
        })
    }

    /// Solves the normal equations given as the power sums `pw[k]` = Σ w u^k
    /// (k < 2·degree + 1) and `rhs[j]` = Σ w u^j z of `n_points` points;
    /// `chi2` gives Σ w r² for the solved coefficients. Shared by the
    /// point-by-point fit and the running sums of the sliding window, so
    /// both solve exactly the same way.
    pub fn from_normal_equations(
        pw: &[f64],
        rhs: &[f64],
        n_points: usize,
        degree: usize,
        chi2: impl FnOnce(&DVector<f64>) -> f64,
    ) -> Result<PolyFit, FitError> {
        if degree > MAX_DEGREE {
            return Err(FitError::DegreeTooHigh(degree));
        }
        let m = degree + 1;
        if n_points < m + 1 {
            return Err(FitError::TooFewPoints {
                have: n_points,
                need: m + 1,
                degree,
            });
        }
        let mut ata = DMatrix::<f64>::zeros(m, m);
        let mut atb = DVector::<f64>::zeros(m);
        for i in 0..m {
            atb[i] = rhs[i];
            for j in 0..m {
                ata[(i, j)] = pw[i + j];
            }
        }
        let chol = ata.cholesky().ok_or(FitError::Singular(degree))?;
        let coeffs = chol.solve(&atb);
        let cov = chol.inverse();
        let chi2 = chi2(&coeffs);
        Ok(PolyFit {
            coeffs,
            cov,
            chi2,
            dof: n_points - m,
        })
    }

    /// Value at u.
    pub fn value(&self, u: f64) -> f64 {
        eval(&self.coeffs, u)
    }

    /// Variance of the value at u.
    pub fn value_var(&self, u: f64) -> f64 {
        let g = powers(u, self.coeffs.len());
        (g.transpose() * &self.cov * &g)[(0, 0)]
    }

    /// Derivative dz/du at u.
    pub fn slope(&self, u: f64) -> f64 {
        let mut s = 0.0;
        let mut p = 1.0;
        for j in 1..self.coeffs.len() {
            s += j as f64 * self.coeffs[j] * p;
            p *= u;
        }
        s
    }

    /// Variance of dz/du at u.
    pub fn slope_var(&self, u: f64) -> f64 {
        let m = self.coeffs.len();
        let mut g = DVector::zeros(m);
        let mut p = 1.0;
        for j in 1..m {
            g[j] = j as f64 * p;
            p *= u;
        }
        (g.transpose() * &self.cov * &g)[(0, 0)]
    }
}

fn powers(u: f64, m: usize) -> DVector<f64> {
    let mut g = DVector::zeros(m);
    let mut p = 1.0;
    for j in 0..m {
        g[j] = p;
        p *= u;
    }
    g
}

fn eval(c: &DVector<f64>, u: f64) -> f64 {
    c.iter().rev().fold(0.0, |acc, &cj| acc * u + cj)
}

/// Variance factor e0' (V'V)^-1 e0 of a degree-`degree` fit evaluated at
/// `u_eval`, for `n` equally spaced unit-weight samples on [u0, u1]: the
/// Cramér–Rao factor of the polynomial model for white noise.
pub fn uniform_prediction_factor(
    n: usize,
    degree: usize,
    u0: f64,
    u1: f64,
    u_eval: f64,
) -> Option<f64> {
    if n < degree + 1 || n < 2 {
        return None;
    }
    let pts: Vec<_> = (0..n)
        .map(|i| (u0 + (u1 - u0) * i as f64 / (n - 1) as f64, 0.0, 1.0))
        .collect();
    let mut pts = pts;
    if pts.len() == degree + 1 {
        // Need one dof for `fit`; add a duplicate point of zero weight.
        pts.push((u_eval, 0.0, 0.0));
    }
    PolyFit::fit(&pts, degree).ok().map(|f| f.value_var(u_eval))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn recovers_exact_polynomial() {
        let pts: Vec<_> = (0..50)
            .map(|i| {
                let u = -1.0 + 2.0 * i as f64 / 49.0;
                (u, 3.0 - 2.0 * u + 0.5 * u * u - 0.25 * u * u * u, 1.0)
            })
            .collect();
        let f = PolyFit::fit(&pts, 3).unwrap();
        assert!((f.value(0.0) - 3.0).abs() < 1e-12);
        assert!((f.slope(0.0) + 2.0).abs() < 1e-12);
        assert!(f.chi2 < 1e-20);
        assert_eq!(f.dof, 46);
    }

    #[test]
    fn mean_variance_is_sigma2_over_n() {
        // Degree 0 with n unit-weight points: var = 1/n.
        let k = uniform_prediction_factor(100, 0, -1.0, 1.0, 0.0).unwrap();
        assert!((k - 0.01).abs() < 1e-12);
        // Straight line evaluated at the centre: also 1/n.
        let k = uniform_prediction_factor(100, 1, -1.0, 1.0, 0.0).unwrap();
        assert!((k - 0.01).abs() < 1e-12);
        // At the end of the window it is ~4/n.
        let k = uniform_prediction_factor(1000, 1, -1.0, 0.0, 0.0).unwrap();
        assert!((k * 1000.0 - 4.0).abs() < 0.02, "{k}");
    }

    #[test]
    fn too_few_points() {
        assert!(matches!(
            PolyFit::fit(&[(0.0, 1.0, 1.0), (1.0, 2.0, 1.0)], 1),
            Err(FitError::TooFewPoints { .. })
        ));
        assert!(PolyFit::fit(&[(0.0, 1.0, 1.0); 5], 2).is_err());
    }
}
