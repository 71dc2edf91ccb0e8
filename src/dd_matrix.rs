//! A 4×4 matrix of double-doubles with Gauss–Jordan inversion.
//!
//! The normal matrix of the null frame is inverted in double-double so that
//! the generalised dual basis is good to ~1e-30 relative: its columns are
//! multiplied by ranges of ~1e15 m.

use crate::dd::Dd;

/// A dense 4×4 double-double matrix, row-major.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Dd4(pub [[Dd; 4]; 4]);

impl Dd4 {
    /// All zeros.
    pub const ZERO: Dd4 = Dd4([[Dd::ZERO; 4]; 4]);

    /// The identity.
    pub fn identity() -> Dd4 {
        let mut m = Dd4::ZERO;
        for (i, row) in m.0.iter_mut().enumerate() {
            row[i] = Dd::ONE;
        }
        m
    }

    /// Rounds to f64.
    pub fn to_f64(&self) -> nalgebra::Matrix4<f64> {
        nalgebra::Matrix4::from_fn(|i, j| self.0[i][j].to_f64())
    }

    /// The inverse by Gauss–Jordan elimination with partial pivoting, or
    /// `None` when a pivot falls below `tiny` times the largest entry (the
    /// matrix is singular to working precision).
    pub fn inverse(&self, tiny: f64) -> Option<Dd4> {
        let mut a = self.0;
        let mut inv = Dd4::identity().0;
        let scale = a
            .iter()
            .flatten()
            .map(|x| x.to_f64().abs())
            .fold(0.0, f64::max);
        if !(scale.is_finite() && scale > 0.0) {
            return None;
        }
        for col in 0..4 {
            let piv = (col..4)
                .max_by(|&i, &j| {
                    a[i][col]
                        .to_f64()
                        .abs()
                        .total_cmp(&a[j][col].to_f64().abs())
                })
                .unwrap_or(col);
            if a[piv][col].to_f64().abs() <= tiny * scale {
                return None;
            }
            a.swap(col, piv);
            inv.swap(col, piv);
            let p = a[col][col];
            for j in 0..4 {
                a[col][j] = a[col][j] / p;
                inv[col][j] = inv[col][j] / p;
            }
            for i in 0..4 {
                if i == col {
                    continue;
                }
                let f = a[i][col];
                if f.hi == 0.0 {
                    continue;
                }
                for j in 0..4 {
                    a[i][j] -= f * a[col][j];
                    inv[i][j] -= f * inv[col][j];
                }
            }
        }
        Some(Dd4(inv))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn inverse_of_ill_conditioned_matrix() {
        // Hilbert-like 4x4, condition ~1.5e4.
        let mut m = Dd4::ZERO;
        for i in 0..4 {
            for j in 0..4 {
                m.0[i][j] = Dd::ONE / Dd::from_f64((i + j + 1) as f64);
            }
        }
        let inv = m.inverse(1e-30).unwrap();
        for i in 0..4 {
            for j in 0..4 {
                let mut s = Dd::ZERO;
                for k in 0..4 {
                    s += m.0[i][k] * inv.0[k][j];
                }
                let want = if i == j { 1.0 } else { 0.0 };
                assert!((s.to_f64() - want).abs() < 1e-26, "{i}{j} {}", s.to_f64());
            }
        }
    }

    #[test]
    fn singular_is_none() {
        let mut m = Dd4::identity();
        m.0[3] = m.0[2];
        assert!(m.inverse(1e-25).is_none());
        assert!(Dd4::ZERO.inverse(1e-25).is_none());
    }
}
