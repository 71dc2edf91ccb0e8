//! Receiver clock readings and intervals, exact to one attosecond.
//!
//! A float64 count of seconds since an epoch is good to ~0.5 ns after 30 days,
//! and a float64 MJD to ~1 µs: both far too coarse for ns-class pulse timing.
//! So a clock reading is an integer count of attoseconds (1e-18 s) in an
//! `i128`, which is exact over ±5e12 years, and an MJD with up to 20 decimals
//! (tempo2 `.tim` text) converts to it without any rounding, since
//! 1e-20 day = 864 as.

use std::fmt;
use std::ops::{Add, AddAssign, Neg, Sub};

use thiserror::Error;

use crate::dd::Dd;

/// Attoseconds per second.
pub const AS_PER_S: i128 = 1_000_000_000_000_000_000;
/// Attoseconds per day.
pub const AS_PER_DAY: i128 = 86_400 * AS_PER_S;

/// A reading of the receiver's clock, as an exact offset from the clock's
/// epoch (whatever the receiver calls zero).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct ClockTime {
    attos: i128,
}

/// An exact signed interval of receiver clock time.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct ClockDuration {
    attos: i128,
}

/// Why a time could not be made.
#[derive(Debug, Error, PartialEq)]
pub enum TimeError {
    /// The value was NaN or infinite.
    #[error("time value {0} is not finite; give a finite number of seconds")]
    NotFinite(f64),
    /// The value is beyond what the receiver clock can hold.
    #[error("time value {0} s is out of range (|t| must be below 1e18 s)")]
    OutOfRange(f64),
    /// MJD text could not be parsed.
    #[error("MJD text {text:?} is not a decimal number like 60800.00000006055898545795: {why}")]
    BadMjd {
        /// The text that was given.
        text: String,
        /// What was wrong with it.
        why: &'static str,
    },
}

/// Converts finite seconds (f64 or double-double) to attoseconds, rounding to
/// the nearest attosecond.
fn seconds_dd_to_attos(s: Dd) -> Result<i128, TimeError> {
    if !s.is_finite() {
        return Err(TimeError::NotFinite(s.to_f64()));
    }
    if s.hi.abs() >= 1.0e18 {
        return Err(TimeError::OutOfRange(s.hi));
    }
    // Whole seconds, then the remainder scaled to attoseconds in
    // double-double, so that the conversion itself is exact to < 1e-3 as.
    let fh = s.hi.floor();
    let rem = Dd::sum(s.hi - fh, s.lo) * Dd::from_f64(AS_PER_S as f64);
    let (rem_as, frac) = rem.floor_split();
    let frac_as = rem_as + i128::from(frac >= 0.5);
    let whole = fh as i128;
    Ok(whole * AS_PER_S + frac_as)
}

impl ClockTime {
    /// The clock's zero.
    pub const ZERO: ClockTime = ClockTime { attos: 0 };

    /// From an exact count of attoseconds.
    pub const fn from_attos(attos: i128) -> ClockTime {
        ClockTime { attos }
    }

    /// From an exact count of nanoseconds.
    pub const fn from_nanos(ns: i64) -> ClockTime {
        ClockTime {
            attos: ns as i128 * 1_000_000_000,
        }
    }

    /// From seconds held as double-double (exact to well below 1 as for
    /// values of a few years).
    pub fn from_seconds_dd(s: Dd) -> Result<ClockTime, TimeError> {
        Ok(ClockTime {
            attos: seconds_dd_to_attos(s)?,
        })
    }

    /// From f64 seconds: convenient for tests and configuration, but note that
    /// f64 only resolves ~0.5 ns at 30 days.
    pub fn from_seconds_f64(s: f64) -> Result<ClockTime, TimeError> {
        Self::from_seconds_dd(Dd::from_f64(s))
    }

    /// Exact attoseconds since the clock's zero.
    pub const fn attos(self) -> i128 {
        self.attos
    }

    /// Seconds since the clock's zero as double-double (exact to < 1e-25 s
    /// relative).
    pub fn seconds_dd(self) -> Dd {
        let whole = self.attos.div_euclid(AS_PER_S);
        let rest = self.attos.rem_euclid(AS_PER_S);
        Dd::from_i128(whole) + Dd::from_i128(rest) / Dd::from_i128(AS_PER_S)
    }

    /// Seconds since the clock's zero as f64 (rounded: for display only).
    pub fn seconds_f64(self) -> f64 {
        self.seconds_dd().to_f64()
    }

    /// The interval from `earlier` to `self`.
    pub const fn since(self, earlier: ClockTime) -> ClockDuration {
        ClockDuration {
            attos: self.attos - earlier.attos,
        }
    }

    /// Parses a Modified Julian Date given as decimal text, exactly, and
    /// returns the reading `(MJD - epoch_mjd) * 86400 s`. Decimals past the
    /// 20th are rounded (they are below 1 as).
    pub fn from_mjd_text(text: &str, epoch_mjd: i64) -> Result<ClockTime, TimeError> {
        let bad = |why| TimeError::BadMjd {
            text: text.to_string(),
            why,
        };
        let t = text.trim();
        let (neg, body) = match t.strip_prefix('-') {
            Some(rest) => (true, rest),
            None => (false, t.strip_prefix('+').unwrap_or(t)),
        };
        let (int_part, frac_part) = match body.split_once('.') {
            Some((i, f)) => (i, f),
            None => (body, ""),
        };
        if int_part.is_empty() && frac_part.is_empty() {
            return Err(bad("no digits"));
        }
        if !int_part.bytes().all(|b| b.is_ascii_digit())
            || !frac_part.bytes().all(|b| b.is_ascii_digit())
        {
            return Err(bad("only digits and one decimal point are allowed"));
        }
        if int_part.len() > 12 {
            return Err(bad("integer part too large for an MJD"));
        }
        let days: i128 = if int_part.is_empty() {
            0
        } else {
            int_part.parse().map_err(|_| bad("integer part"))?
        };
        // Fraction of a day with exactly 20 decimals (pad or round).
        let mut digits: Vec<u8> = frac_part.bytes().map(|b| b - b'0').collect();
        let mut round_up = false;
        if digits.len() > 20 {
            round_up = digits[20] >= 5;
            digits.truncate(20);
        }
        digits.resize(20, 0);
        let mut frac20: i128 = 0;
        for d in digits {
            frac20 = frac20 * 10 + d as i128;
        }
        if round_up {
            frac20 += 1;
        }
        // 1e-20 day = 864 as exactly.
        let mut attos = days * AS_PER_DAY + frac20 * 864;
        if neg {
            attos = -attos;
        }
        Ok(ClockTime {
            attos: attos - epoch_mjd as i128 * AS_PER_DAY,
        })
    }
}

impl ClockDuration {
    /// Zero length.
    pub const ZERO: ClockDuration = ClockDuration { attos: 0 };

    /// From an exact count of attoseconds.
    pub const fn from_attos(attos: i128) -> ClockDuration {
        ClockDuration { attos }
    }

    /// From exact nanoseconds.
    pub const fn from_nanos(ns: i64) -> ClockDuration {
        ClockDuration {
            attos: ns as i128 * 1_000_000_000,
        }
    }

    /// From f64 seconds, rounded to the nearest attosecond.
    pub fn from_seconds_f64(s: f64) -> Result<ClockDuration, TimeError> {
        Ok(ClockDuration {
            attos: seconds_dd_to_attos(Dd::from_f64(s))?,
        })
    }

    /// From double-double seconds.
    pub fn from_seconds_dd(s: Dd) -> Result<ClockDuration, TimeError> {
        Ok(ClockDuration {
            attos: seconds_dd_to_attos(s)?,
        })
    }

    /// Exact attoseconds.
    pub const fn attos(self) -> i128 {
        self.attos
    }

    /// The length in seconds as f64: relative error 1e-16, which is what a
    /// short interval needs (1e-16 × 1 day ≈ 10 fs).
    pub fn seconds_f64(self) -> f64 {
        self.seconds_dd().to_f64()
    }

    /// The length in seconds as double-double.
    pub fn seconds_dd(self) -> Dd {
        ClockTime::from_attos(self.attos).seconds_dd()
    }

    /// The absolute value.
    pub const fn abs(self) -> ClockDuration {
        ClockDuration {
            attos: self.attos.abs(),
        }
    }
}

impl Add<ClockDuration> for ClockTime {
    type Output = ClockTime;
    fn add(self, d: ClockDuration) -> ClockTime {
        ClockTime {
            attos: self.attos + d.attos,
        }
    }
}

impl AddAssign<ClockDuration> for ClockTime {
    fn add_assign(&mut self, d: ClockDuration) {
        self.attos += d.attos;
    }
}

impl Sub<ClockDuration> for ClockTime {
    type Output = ClockTime;
    fn sub(self, d: ClockDuration) -> ClockTime {
        ClockTime {
            attos: self.attos - d.attos,
        }
    }
}

impl Sub for ClockTime {
    type Output = ClockDuration;
    fn sub(self, other: ClockTime) -> ClockDuration {
        self.since(other)
    }
}

impl Add for ClockDuration {
    type Output = ClockDuration;
    fn add(self, d: ClockDuration) -> ClockDuration {
        ClockDuration {
            attos: self.attos + d.attos,
        }
    }
}

impl Sub for ClockDuration {
    type Output = ClockDuration;
    fn sub(self, d: ClockDuration) -> ClockDuration {
        ClockDuration {
            attos: self.attos - d.attos,
        }
    }
}

impl Neg for ClockDuration {
    type Output = ClockDuration;
    fn neg(self) -> ClockDuration {
        ClockDuration { attos: -self.attos }
    }
}

impl fmt::Display for ClockTime {
    /// Seconds with 18 decimals, exactly.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let sign = if self.attos < 0 { "-" } else { "" };
        let a = self.attos.unsigned_abs();
        write!(
            f,
            "{sign}{}.{:018}",
            a / AS_PER_S as u128,
            a % AS_PER_S as u128
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mjd_text_is_exact() {
        let t = ClockTime::from_mjd_text("60800.00000006055898545795", 60800).unwrap();
        // 6055898545795e-20 day * 864 as per 1e-20 day
        assert_eq!(t.attos(), 6_055_898_545_795i128 * 864);
        let t2 = ClockTime::from_mjd_text("60801.5", 60800).unwrap();
        assert_eq!(t2.attos(), AS_PER_DAY * 3 / 2);
    }

    #[test]
    fn mjd_text_rejects_garbage() {
        for bad in ["", "abc", "60800.0.1", "6e4", "1234567890123.0"] {
            assert!(ClockTime::from_mjd_text(bad, 0).is_err(), "{bad}");
        }
    }

    #[test]
    fn picosecond_exact_at_day_30() {
        // A reading at day 30 plus 1 ps, and a 1-ps interval, are exact.
        let day30 = ClockTime::from_attos(30 * AS_PER_DAY);
        let ps = ClockDuration::from_attos(1_000_000);
        let t = day30 + ps;
        assert_eq!((t - day30).attos(), 1_000_000);
        assert_eq!(t.since(day30), ps);
        // Seconds as double-double keep the picosecond.
        let s = t.seconds_dd() - day30.seconds_dd();
        assert!((s.to_f64() - 1e-12).abs() < 1e-27, "{}", s.to_f64());
        // Plain f64 seconds would not.
        let f = t.seconds_f64() - day30.seconds_f64();
        assert!((f - 1e-12).abs() > 1e-13);
    }

    #[test]
    fn round_trip_via_seconds_dd() {
        let t = ClockTime::from_attos(30 * AS_PER_DAY + 123_456_789_012_345);
        let back = ClockTime::from_seconds_dd(t.seconds_dd()).unwrap();
        assert!((back.attos() - t.attos()).abs() <= 1);
    }

    #[test]
    fn non_finite_seconds_are_errors() {
        assert!(ClockTime::from_seconds_f64(f64::NAN).is_err());
        assert!(ClockDuration::from_seconds_f64(f64::INFINITY).is_err());
        assert!(ClockTime::from_seconds_f64(1e300).is_err());
    }

    #[test]
    fn display_is_exact() {
        let t = ClockTime::from_attos(-1_500_000_000_000_000_001);
        assert_eq!(t.to_string(), "-1.500000000000000001");
    }
}
