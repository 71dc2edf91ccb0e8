//! The receiver clock: the proper time, distorted by a constant offset, a
//! fractional rate error and white reading noise.
//!
//! reading = τ (1 + rate) + offset + noise. The noiseless part is kept in
//! double-double so that it inverts exactly; the noise is drawn per reading
//! by the simulator (see [`super::faults`]) and is not invertible, so
//! [`ClockModel::tau_of_reading`] maps a reading through the noiseless model.

use crate::dd::Dd;
use crate::time::{ClockTime, TimeError, AS_PER_S};

use super::SimError;

/// Parameters of the receiver clock.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ClockModel {
    /// Reading at τ = 0, s.
    pub offset_s: f64,
    /// Fractional rate error (reading runs fast by this fraction).
    pub rate: f64,
    /// White noise of each reading, one sigma, s.
    pub white_noise_s: f64,
}

impl Default for ClockModel {
    /// A perfect clock: reading = τ.
    fn default() -> Self {
        ClockModel::PERFECT
    }
}

impl ClockModel {
    /// reading = τ.
    pub const PERFECT: ClockModel = ClockModel {
        offset_s: 0.0,
        rate: 0.0,
        white_noise_s: 0.0,
    };

    /// Checks the parameters.
    pub fn validate(&self) -> Result<(), SimError> {
        if !(self.offset_s.is_finite() && self.offset_s.abs() < 1e9) {
            return Err(SimError::BadParameter {
                name: "clock offset",
                value: self.offset_s,
                why: "must be finite and below 1e9 s",
            });
        }
        if !(self.rate.is_finite() && self.rate.abs() < 1e-3) {
            return Err(SimError::BadParameter {
                name: "clock rate error",
                value: self.rate,
                why: "must be a finite fraction below 1e-3 (e.g. 1e-9 for a quartz drift)",
            });
        }
        if !(self.white_noise_s.is_finite() && self.white_noise_s >= 0.0) {
            return Err(SimError::BadParameter {
                name: "clock white noise",
                value: self.white_noise_s,
                why: "must be a finite sigma >= 0 s",
            });
        }
        Ok(())
    }

    /// The noiseless reading at proper time τ, s (double-double).
    pub fn reading_s(&self, tau_s: Dd) -> Dd {
        tau_s + tau_s.mul_f64(self.rate).add_f64(self.offset_s)
    }

    /// The proper time at which the noiseless clock shows `reading`.
    pub fn tau_of_reading(&self, reading: ClockTime) -> Dd {
        (reading.seconds_dd().add_f64(-self.offset_s)) / Dd::sum(1.0, self.rate)
    }
}

/// Seconds to a clock reading, rounded to the nearest attosecond.
///
/// Why not `ClockTime::from_seconds_dd`: it keeps the fraction of a second
/// as an f64, i.e. to ~1e-16 s; the simulator's readings should be exact.
pub fn clock_time_of(seconds: Dd) -> Result<ClockTime, SimError> {
    if !seconds.is_finite() {
        return Err(TimeError::NotFinite(seconds.to_f64()).into());
    }
    if seconds.hi.abs() >= 1.0e15 {
        return Err(TimeError::OutOfRange(seconds.hi).into());
    }
    let whole = seconds.hi.floor();
    // Exact: whole is an integer within 1 of the value.
    let frac = seconds - Dd::from_f64(whole);
    // 1e18 is exact in f64; the product is good to ~1e-14 as.
    let (n, f) = frac.mul_f64(1.0e18).floor_split();
    let round = i128::from(f >= 0.5);
    Ok(ClockTime::from_attos(whole as i128 * AS_PER_S + n + round))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn conversion_is_exact_to_the_attosecond() {
        let t =
            Dd::from_f64(2_592_000.0) + Dd::from_f64(0.123_456_789_012_345) + Dd::from_f64(3e-18);
        let c = clock_time_of(t).unwrap();
        let back = c.seconds_dd() - t;
        assert!(back.to_f64().abs() <= 0.5e-18, "{:e}", back.to_f64());
        let neg = clock_time_of(Dd::from_f64(-1.5).add_f64(-1e-18)).unwrap();
        assert_eq!(neg.attos(), -1_500_000_000_000_000_001);
        assert!(clock_time_of(Dd::from_f64(f64::NAN)).is_err());
        assert!(clock_time_of(Dd::from_f64(1e300)).is_err());
    }

    #[test]
    fn inverts_exactly() {
        let c = ClockModel {
            offset_s: 0.125,
            rate: 3.7e-9,
            white_noise_s: 0.0,
        };
        let tau = Dd::from_f64(2.592e6).add_f64(4.2e-13);
        let r = ClockTime::from_seconds_dd(c.reading_s(tau)).unwrap();
        let back = c.tau_of_reading(r);
        assert!((back - tau).to_f64().abs() < 1e-17);
        // 3.7e-9 * 2.592e6 = 9.5904e-3 s fast, plus the offset.
        let fast = (c.reading_s(tau) - tau).to_f64();
        assert!((fast - 0.125 - 9.5904e-3).abs() < 1e-12, "{fast}");
        assert!(ClockModel { rate: 0.1, ..c }.validate().is_err());
        assert!(ClockModel {
            white_noise_s: -1.0,
            ..c
        }
        .validate()
        .is_err());
    }
}
