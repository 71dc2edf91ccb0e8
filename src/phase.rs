//! Phases as an integer cycle count plus a fraction.
//!
//! Pulse numbers reach ~1e9 over a month; an f64 phase of that size keeps only
//! ~1e-7 cycles, i.e. a few metres of range. Keeping the count an integer and
//! the fraction a small f64 preserves ~1e-16 cycles at any count.

use crate::dd::Dd;

/// A phase in cycles: `cycles + frac` with `frac` in [0, 1).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Phase {
    /// Whole cycles.
    pub cycles: i64,
    /// Fraction of a cycle, in [0, 1).
    pub frac: f64,
}

impl Phase {
    /// A whole pulse number.
    pub const fn whole(cycles: i64) -> Phase {
        Phase { cycles, frac: 0.0 }
    }

    /// An integer count plus any real offset (normalised so that the fraction
    /// lies in [0, 1)).
    pub fn new(cycles: i64, offset: f64) -> Phase {
        let fl = offset.floor();
        let mut p = Phase {
            cycles: cycles + fl as i64,
            frac: offset - fl,
        };
        if p.frac >= 1.0 {
            p.frac -= 1.0;
            p.cycles += 1;
        }
        p
    }

    /// The phase as a double-double (exact).
    pub fn to_dd(self) -> Dd {
        Dd::from_i64(self.cycles).add_f64(self.frac)
    }

    /// `self - other` in cycles, as f64 (exact integer part, so accurate for
    /// differences up to ~1e15 cycles).
    pub fn minus(self, other: Phase) -> f64 {
        (self.cycles - other.cycles) as f64 + (self.frac - other.frac)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn normalises_fraction() {
        let p = Phase::new(10, -0.25);
        assert_eq!(
            p,
            Phase {
                cycles: 9,
                frac: 0.75
            }
        );
        let q = Phase::new(10, 2.5);
        assert_eq!(
            q,
            Phase {
                cycles: 12,
                frac: 0.5
            }
        );
    }

    #[test]
    fn keeps_fraction_at_large_counts() {
        let a = Phase::new(900_000_000, 1e-9);
        let b = Phase::whole(900_000_000);
        assert!((a.minus(b) - 1e-9).abs() < 1e-24);
        assert_eq!(a.to_dd().floor_split().0, 900_000_000);
    }
}
