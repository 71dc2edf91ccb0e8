//! Chi-square acceptance threshold (for the consistency test of a fix).

/// Upper `alpha` quantile of chi-square with `dof` degrees of freedom, by the
/// Wilson–Hilferty cube approximation (within ~1% for dof >= 3, conservative
/// enough below). Returns infinity for dof = 0 (nothing to test).
pub fn chi2_threshold(dof: usize, alpha: f64) -> f64 {
    if dof == 0 {
        return f64::INFINITY;
    }
    let z = normal_upper_quantile(alpha);
    let k = dof as f64;
    let a = 2.0 / (9.0 * k);
    k * (1.0 - a + z * a.sqrt()).powi(3)
}

/// Upper quantile z with P(Z > z) = alpha of the standard normal (Acklam's
/// rational approximation, relative error < 1.2e-9).
pub fn normal_upper_quantile(alpha: f64) -> f64 {
    let p = (1.0 - alpha).clamp(1e-300, 1.0 - 1e-16);
    const A: [f64; 6] = [
        -3.969683028665376e1,
        2.209460984245205e2,
        -2.759285104469687e2,
        1.38357751867269e2,
        -3.066479806614716e1,
        2.506628277459239,
    ];
    const B: [f64; 5] = [
        -5.447609879822406e1,
        1.615858368580409e2,
        -1.556989798598866e2,
        6.680131188771972e1,
        -1.328068155288572e1,
    ];
    const C: [f64; 6] = [
        -7.784894002430293e-3,
        -3.223964580411365e-1,
        -2.400758277161838,
        -2.549732539343734,
        4.374664141464968,
        2.938163982698783,
    ];
    const D: [f64; 4] = [
        7.784695709041462e-3,
        3.224671290700398e-1,
        2.445134137142996,
        3.754408661907416,
    ];
    let plow = 0.02425;
    if p < plow {
        let q = (-2.0 * p.ln()).sqrt();
        (((((C[0] * q + C[1]) * q + C[2]) * q + C[3]) * q + C[4]) * q + C[5])
            / ((((D[0] * q + D[1]) * q + D[2]) * q + D[3]) * q + 1.0)
    } else if p <= 1.0 - plow {
        let q = p - 0.5;
        let r = q * q;
        (((((A[0] * r + A[1]) * r + A[2]) * r + A[3]) * r + A[4]) * r + A[5]) * q
            / (((((B[0] * r + B[1]) * r + B[2]) * r + B[3]) * r + B[4]) * r + 1.0)
    } else {
        let q = (-2.0 * (1.0 - p).ln()).sqrt();
        -(((((C[0] * q + C[1]) * q + C[2]) * q + C[3]) * q + C[4]) * q + C[5])
            / ((((D[0] * q + D[1]) * q + D[2]) * q + D[3]) * q + 1.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn known_quantiles() {
        assert!((normal_upper_quantile(0.025) - 1.959964).abs() < 1e-5);
        assert!((normal_upper_quantile(0.001) - 3.090232).abs() < 1e-5);
        // chi2 0.999 quantiles: dof 10 -> 29.588, dof 100 -> 149.449
        assert!((chi2_threshold(10, 0.001) - 29.588).abs() / 29.588 < 0.01);
        assert!((chi2_threshold(100, 0.001) - 149.449).abs() / 149.449 < 0.005);
        assert!(chi2_threshold(0, 0.001).is_infinite());
    }
}
