//! A beacon's clock: pulses every `period` of its own proper time, with an
//! offset and a rate error. Pulse k leaves when the clock reads k·T, so the
//! pulse count at an emission at coordinate time t is
//! Φ(t) = (offset + (1 + rate) Δτ(t)) / T, with Δτ the proper time since the
//! clock's epoch.

use super::error::BeaconError;
use super::worldline::{BeaconContext, BoundWorldLine};
use crate::dd::Dd;

/// The clock model of one beacon.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BeaconClock {
    /// Pulse period in the beacon's proper time, s.
    pub period_s: f64,
    /// Coordinate time (s since the time origin) at which the clock reads
    /// `offset_s`.
    pub epoch_s: Dd,
    /// Clock reading at the epoch, s (double-double: a far-away test beacon
    /// needs 1e11 s to the attosecond).
    pub offset_s: Dd,
    /// Fractional rate error (reading = offset + (1 + rate) Δτ).
    pub rate: f64,
}

impl BeaconClock {
    /// A clock pulsing every `period_s` of proper time from the time origin.
    pub fn ideal(period_s: f64) -> BeaconClock {
        BeaconClock {
            period_s,
            epoch_s: Dd::ZERO,
            offset_s: Dd::ZERO,
            rate: 0.0,
        }
    }

    /// Refuses a non-positive period, a rate at or below −1, non-finite
    /// values.
    pub fn validate(&self, name: &str) -> Result<(), BeaconError> {
        let bad = |what: &'static str, value: f64, why: &'static str| {
            Err(BeaconError::BadParameter {
                name: name.to_string(),
                what,
                value,
                why,
            })
        };
        if !(self.period_s.is_finite() && self.period_s > 0.0) {
            return bad(
                "pulse period",
                self.period_s,
                "must be positive and finite, s",
            );
        }
        if !(self.rate.is_finite() && self.rate.abs() < 1e-3) {
            return bad(
                "clock rate",
                self.rate,
                "must be a finite fractional rate below 1e-3",
            );
        }
        if !(self.offset_s.is_finite() && self.epoch_s.is_finite()) {
            return bad(
                "clock offset or epoch",
                self.offset_s.to_f64(),
                "must be finite, s",
            );
        }
        Ok(())
    }

    /// Proper time since the epoch at coordinate time `t_s`.
    fn proper_since_epoch(&self, wl: &BoundWorldLine, ctx: &BeaconContext, t_s: Dd) -> (Dd, f64) {
        let (lag, lag_rate) = wl.proper_lag(ctx, t_s);
        let (lag0, _) = wl.proper_lag(ctx, self.epoch_s);
        ((t_s - self.epoch_s) - (lag - lag0), 1.0 - lag_rate)
    }

    /// The pulse count Φ at an emission at `t_s` and dΦ/dt, cycles and
    /// cycles per coordinate second.
    pub fn phase(&self, wl: &BoundWorldLine, ctx: &BeaconContext, t_s: Dd) -> (Dd, f64) {
        let (dtau, dtau_dt) = self.proper_since_epoch(wl, ctx, t_s);
        let reading = self.offset_s + dtau.mul_f64(1.0 + self.rate);
        let f0 = Dd::ONE / Dd::from_f64(self.period_s);
        (reading * f0, (1.0 + self.rate) * dtau_dt / self.period_s)
    }

    /// The coordinate time at which pulse `k` leaves (inverse of
    /// [`BeaconClock::phase`], by fixed-point on the small lag).
    pub fn emission_of_pulse(&self, wl: &BoundWorldLine, ctx: &BeaconContext, k: i64) -> Dd {
        let reading = Dd::from_i64(k).mul_f64(self.period_s);
        let dtau = (reading - self.offset_s) / Dd::from_f64(1.0 + self.rate);
        let (lag0, _) = wl.proper_lag(ctx, self.epoch_s);
        let mut t = self.epoch_s + dtau;
        for _ in 0..4 {
            let (lag, _) = wl.proper_lag(ctx, t);
            t = self.epoch_s + dtau + (lag - lag0);
        }
        t
    }
}
