//! Sine and cosine to ~1e-20 absolute, for the Kepler solver.
//!
//! Why: a heliocentric position is ~1.5e11 m, where one f64 ulp is 1.5e-5 m
//! (5e-14 s of light time) and libm's sin/cos carry up to ~1 ulp of
//! pseudo-random rounding. That noise would make the world-line jitter at the
//! level we want to resolve pulse receptions (1e-13 s), so orbits evaluate
//! their anomalies with this double-double routine instead.
//!
//! Method: x = j/8 + s with s exact in f64 and |s| <= 1/16; sin and cos of
//! j/8 come from a double-double table (Taylor series, built once), and those
//! of s from short series whose tails are small enough for f64.

use std::sync::OnceLock;

use crate::dd::Dd;

/// Half-width of the table in steps of 1/8: covers |x| <= 4 + 1/16.
const HALF: i32 = 32;

/// (sin, cos) of j/8 for j in -HALF..=HALF.
fn table() -> &'static [(Dd, Dd)] {
    static T: OnceLock<Vec<(Dd, Dd)>> = OnceLock::new();
    T.get_or_init(|| {
        (-HALF..=HALF)
            .map(|j| taylor_sin_cos(Dd::from_f64(j as f64 / 8.0)))
            .collect()
    })
}

/// Plain double-double Taylor series (slow; used for the table only).
fn taylor_sin_cos(x: Dd) -> (Dd, Dd) {
    let mut sin = Dd::ZERO;
    let mut cos = Dd::ZERO;
    let mut term = Dd::ONE; // x^n / n!
    for n in 0..60u32 {
        match n % 4 {
            0 => cos += term,
            1 => sin += term,
            2 => cos -= term,
            _ => sin -= term,
        }
        term = term * x / Dd::from_f64(f64::from(n + 1));
        if term.hi.abs() < 1e-40 {
            break;
        }
    }
    (sin, cos)
}

/// sin x and cos x for |x| <= 4 (callers reduce first), absolute error below
/// ~1e-20. Outside that range it falls back to libm precision.
pub fn sin_cos_dd(x: f64) -> (Dd, Dd) {
    let j = (x * 8.0).round();
    if j.is_nan() || j.abs() > f64::from(HALF) {
        let (s, c) = x.sin_cos();
        return (Dd::from_f64(s), Dd::from_f64(c));
    }
    // Exact: |x - j/8| <= 1/16 and j/8 is within a factor 2 of x (Sterbenz),
    // or j = 0.
    let s = x - j / 8.0;
    let s2 = s * s;
    // sin s - s and cos s - 1: small, so after their leading terms f64 is
    // enough (the tails are below 4e-5 and 7e-7).
    let sin_tail = -s * s2 / 6.0
        * (1.0 - s2 / 20.0 * (1.0 - s2 / 42.0 * (1.0 - s2 / 72.0 * (1.0 - s2 / 110.0))));
    let cos_m1 = Dd::prod(s, s)
        .mul_f64(-0.5)
        .add_f64(s2 * s2 / 24.0 * (1.0 - s2 / 30.0 * (1.0 - s2 / 56.0 * (1.0 - s2 / 90.0))));
    let sin_s = Dd::sum(s, sin_tail);
    let (sj, cj) = table()[(j as i32 + HALF) as usize];
    // sin(a+s) = sin a (1 + (cos s - 1)) + cos a sin s, and likewise for cos.
    let sin = sj + sj * cos_m1 + cj * sin_s;
    let cos = cj + cj * cos_m1 - sj * sin_s;
    (sin, cos)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn matches_slow_series_to_2e_minus_20() {
        let mut worst: f64 = 0.0;
        for i in -4000..=4000 {
            let x = i as f64 * 1.0e-3 + 1.234_567e-7;
            let (s, c) = sin_cos_dd(x);
            let (s2, c2) = taylor_sin_cos(Dd::from_f64(x));
            worst = worst
                .max((s - s2).to_f64().abs())
                .max((c - c2).to_f64().abs());
        }
        assert!(worst < 2e-20, "worst {worst:e}");
    }

    #[test]
    fn agrees_with_libm_and_identity() {
        for x in [-3.9, -1.0, 0.0, 0.3, 2.5, 3.0] {
            let (s, c) = sin_cos_dd(x);
            assert!((s.to_f64() - x.sin()).abs() < 2e-16);
            assert!((c.to_f64() - x.cos()).abs() < 2e-16);
            let one = s * s + c * c - Dd::ONE;
            assert!(one.to_f64().abs() < 4e-20, "{x}: {}", one.to_f64());
        }
    }
}
