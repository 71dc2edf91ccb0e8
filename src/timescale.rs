//! Time scales of the receiver clock and the map of a clock reading to TDB,
//! the argument of the ephemeris.
//!
//! A clock reading is an MJD epoch E (the clock's zero, integer days, as in
//! `SourceSet.clock_epoch_mjd`) plus an exact [`ClockTime`] offset, both in
//! the clock's [`TimeScale`]. [`clock_to_tdb`] keeps that exactness: the
//! reading becomes seconds since J2000 in double-double, and only the small
//! offset TDB − scale (≈ 69 s) comes from hifitime.
//!
//! # Accuracy
//!
//! * UTC → TAI (leap seconds), TAI → TT (+32.184 s) and GPS → TAI (+19 s) are
//!   exact.
//! * TT → TDB is hifitime's geocentric series, TDB − TT =
//!   1.658 ms · sin(g + 0.0167 sin g), g the Earth's mean anomaly. It leaves
//!   out the smaller periodic terms of the full Fairhead–Bretagnon series
//!   (the largest: 22 µs from Jupiter, 14 µs at twice the Earth's anomaly,
//!   4.8 µs from the Moon) and the topocentric term v_E·x_obs/c² (≤ 2.1 µs
//!   for a ground site, daily). Against PINT's TDB of the GBT data (which has
//!   both, via ERFA `dtdb`) it is off by 20.5 µs on 2025-05-19, varying by
//!   1.8 µs over 6 h (the topocentric term); the omitted terms add up to
//!   less than [`TDB_SERIES_BOUND_S`] (50 µs) at any date. hifitime rounds
//!   to 1 ns on top.
//!
//! That is plenty for ephemeris look-ups: the Earth moves ~30 km/s, so
//! a 1 µs time error moves the Sun–Earth vector by ~3 cm, and 50 µs by 1.5 m,
//! which changes the solar Shapiro delay by < 1e-16 s. Where the event's
//! TDB is known better (the solver's absolute event gives it directly), use
//! that instead.

use std::fmt;
use std::str::FromStr;

use hifitime::{Duration, Epoch, TimeScale as HifiScale};
use thiserror::Error;

use crate::dd::Dd;
use crate::time::ClockTime;

/// MJD of J2000.0 (2000-01-01T12:00:00), whose TDB is the origin of [`Tdb`].
pub const MJD_J2000: f64 = 51544.5;

/// MJD of hifitime's prime epoch J1900 (1900-01-01T00:00:00), the reference of
/// its UTC, TAI and TT durations.
const MJD_J1900: i64 = 15020;

/// Bound on |hifitime's TDB − the full TDB| (the omitted periodic terms of
/// the geocentric series, ≲ 45 µs together, plus the topocentric term,
/// ≤ 2.1 µs), s; 20.5 µs measured against PINT's TDB in tests/pint_gravity.rs.
pub const TDB_SERIES_BOUND_S: f64 = 50e-6;

/// A receiver clock's time scale.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum TimeScale {
    /// Coordinated Universal Time (with leap seconds).
    Utc,
    /// International Atomic Time.
    Tai,
    /// Terrestrial Time, TAI + 32.184 s.
    Tt,
    /// GPS time, TAI − 19 s.
    Gps,
    /// Barycentric Dynamical Time (the ephemeris' own scale).
    Tdb,
}

impl TimeScale {
    /// Every scale, in the order of their names in messages.
    pub const ALL: [TimeScale; 5] = [
        TimeScale::Utc,
        TimeScale::Tai,
        TimeScale::Tt,
        TimeScale::Gps,
        TimeScale::Tdb,
    ];

    /// The name used in files and messages: `UTC`, `TAI`, `TT`, `GPS`, `TDB`.
    pub fn name(self) -> &'static str {
        match self {
            TimeScale::Utc => "UTC",
            TimeScale::Tai => "TAI",
            TimeScale::Tt => "TT",
            TimeScale::Gps => "GPS",
            TimeScale::Tdb => "TDB",
        }
    }
}

impl fmt::Display for TimeScale {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// Why a time scale or a conversion was refused.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum TimeScaleError {
    /// Not one of the names.
    #[error("unknown time scale {0:?}; give one of UTC, TAI, TT, GPS, TDB")]
    Unknown(String),
    /// Not an MJD in decimal text.
    #[error("TDB MJD {0:?} is not a decimal number like 60795 or 60795.5; give the time origin as an MJD")]
    BadMjd(String),
    /// The reading is not a finite time hifitime can hold.
    #[error("clock reading {seconds} s after MJD {epoch_mjd} cannot be converted to TDB: {why}")]
    OutOfRange {
        /// The clock's epoch, MJD.
        epoch_mjd: i64,
        /// The reading, s.
        seconds: f64,
        /// What was wrong.
        why: &'static str,
    },
}

impl FromStr for TimeScale {
    type Err = TimeScaleError;

    /// Exact names, case-insensitive (`utc`, `Tdb`, ...), surrounding blanks
    /// ignored.
    fn from_str(s: &str) -> Result<TimeScale, TimeScaleError> {
        let t = s.trim();
        TimeScale::ALL
            .into_iter()
            .find(|k| k.name().eq_ignore_ascii_case(t))
            .ok_or_else(|| TimeScaleError::Unknown(s.to_string()))
    }
}

/// An instant of TDB, as seconds since J2000.0 TDB in double-double (exact to
/// far below a picosecond over centuries).
#[derive(Clone, Copy, Debug, PartialEq, PartialOrd)]
pub struct Tdb(Dd);

impl Tdb {
    /// From seconds since J2000.0 TDB.
    pub fn from_seconds_since_j2000(s: Dd) -> Tdb {
        Tdb(s)
    }

    /// From an integer TDB MJD plus seconds.
    pub fn from_mjd(day: i64, seconds: Dd) -> Tdb {
        // (day - 51544.5) * 86400 = (day - 51544) * 86400 - 43200, exact.
        Tdb(Dd::from_i64((day - 51544) * 86_400 - 43_200) + seconds)
    }

    /// From a TDB MJD as decimal text (e.g. `SourceSet.time_origin_mjd`,
    /// a `.par` PEPOCH), exactly.
    pub fn from_mjd_text(text: &str) -> Result<Tdb, TimeScaleError> {
        let day = text
            .trim()
            .split('.')
            .next()
            .and_then(|d| d.parse::<i64>().ok())
            .ok_or_else(|| TimeScaleError::BadMjd(text.to_string()))?;
        let secs = ClockTime::from_mjd_text(text, day)
            .map_err(|_| TimeScaleError::BadMjd(text.to_string()))?;
        Ok(Tdb::from_mjd(day, secs.seconds_dd()))
    }

    /// Seconds since J2000.0 TDB.
    pub fn seconds_since_j2000(self) -> Dd {
        self.0
    }

    /// TDB MJD (f64, ~1 µs resolution: for messages).
    pub fn mjd_f64(self) -> f64 {
        MJD_J2000 + self.0.to_f64() / 86_400.0
    }

    /// `self + s` seconds.
    pub fn add_seconds(self, s: f64) -> Tdb {
        Tdb(self.0.add_f64(s))
    }

    /// The instant's MJD in UTC and in TT (hifitime's leap seconds and
    /// TDB − TT; f64 days, ~1 µs): the arguments of the Earth's rotation
    /// angle and of the precession-nutation series.
    pub fn mjd_utc_and_tt(self) -> (f64, f64) {
        let e = Epoch::from_tdb_duration(dd_to_duration(self.0));
        (e.to_mjd_utc_days(), e.to_mjd_tt_days())
    }

    /// The instant as a hifitime epoch in NAIF's ET scale (= TDB seconds
    /// past J2000, the SPK time argument), rounded to 1 ns.
    pub fn to_et_epoch(self) -> Epoch {
        Epoch::from_et_duration(dd_to_duration(self.0))
    }
}

impl fmt::Display for Tdb {
    /// `2025-05-19T00:01:09.184000000 TDB (MJD 60814.000800741)`.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let e = Epoch::from_tdb_duration(dd_to_duration(self.0));
        let (y, mo, d, h, mi, s, ns) = e.to_gregorian(HifiScale::TDB);
        write!(
            f,
            "{y:04}-{mo:02}-{d:02}T{h:02}:{mi:02}:{s:02}.{ns:09} TDB (MJD {:.9})",
            self.mjd_f64()
        )
    }
}

/// Double-double seconds to a hifitime duration, rounded to 1 ns.
fn dd_to_duration(s: Dd) -> Duration {
    let (whole, frac) = s.floor_split();
    let ns = whole * 1_000_000_000 + (frac * 1e9).round() as i128;
    Duration::from_total_nanoseconds(ns)
}

/// An exact whole number of seconds as a hifitime duration.
fn whole_seconds(s: i64) -> Duration {
    Duration::from_total_nanoseconds(i128::from(s) * 1_000_000_000)
}

/// TDB of the event at which a clock in `scale`, whose zero is MJD
/// `epoch_mjd` (integer day, in that scale), reads `clock`. The reading is
/// kept exact; TDB − scale comes from hifitime (see the module
/// documentation for its accuracy).
pub fn clock_to_tdb(
    scale: TimeScale,
    epoch_mjd: i64,
    clock: ClockTime,
) -> Result<Tdb, TimeScaleError> {
    let secs = clock.seconds_dd();
    let err = |why| TimeScaleError::OutOfRange {
        epoch_mjd,
        seconds: secs.to_f64(),
        why,
    };
    if !secs.is_finite() || secs.hi.abs() > 1e11 || !(-1_000_000..=1_000_000).contains(&epoch_mjd) {
        return Err(err("more than ~3000 years from J2000"));
    }
    // The reading as if it were TDB: seconds since J2000 of that calendar
    // reading, exact.
    let nominal = Tdb::from_mjd(epoch_mjd, secs);
    if scale == TimeScale::Tdb {
        return Ok(nominal);
    }
    let reading = dd_to_duration(secs);
    let since_j1900 = whole_seconds(86_400 * (epoch_mjd - MJD_J1900)) + reading;
    let epoch = match scale {
        TimeScale::Utc => Epoch::from_utc_duration(since_j1900),
        TimeScale::Tai => Epoch::from_tai_duration(since_j1900),
        TimeScale::Tt => Epoch::from_tt_duration(since_j1900),
        TimeScale::Gps => Epoch::from_tai_duration(since_j1900 + whole_seconds(19)),
        TimeScale::Tdb => unreachable!("handled above"),
    };
    // TDB − (the reading taken as TDB): a small exact-ns duration.
    let nominal_dur = whole_seconds(86_400 * (epoch_mjd - 51544) - 43_200) + reading;
    let offset = (epoch.to_tdb_duration() - nominal_dur).to_seconds();
    if !offset.is_finite() || offset.abs() > 1e3 {
        return Err(err("hifitime gave no usable TDB offset"));
    }
    Ok(nominal.add_seconds(offset))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_round_trip_case_insensitively() {
        for s in TimeScale::ALL {
            assert_eq!(s.to_string().parse::<TimeScale>().unwrap(), s);
            assert_eq!(s.name().to_lowercase().parse::<TimeScale>().unwrap(), s);
        }
        assert_eq!(" tdb ".parse::<TimeScale>().unwrap(), TimeScale::Tdb);
        let e = "TCB".parse::<TimeScale>().unwrap_err();
        let m = e.to_string();
        assert!(
            m.contains("\"TCB\"") && m.contains("UTC, TAI, TT, GPS, TDB"),
            "{m}"
        );
        assert!("UTC(NIST)".parse::<TimeScale>().is_err());
    }

    #[test]
    fn fixed_offsets_between_atomic_scales_are_exact() {
        let c = ClockTime::from_attos(1234 * crate::time::AS_PER_S + crate::time::AS_PER_S / 2);
        let tt = clock_to_tdb(TimeScale::Tt, 60800, c).unwrap();
        let tai = clock_to_tdb(TimeScale::Tai, 60800, c).unwrap();
        let gps = clock_to_tdb(TimeScale::Gps, 60800, c).unwrap();
        let utc = clock_to_tdb(TimeScale::Utc, 60800, c).unwrap();
        let d = |a: Tdb, b: Tdb| (a.seconds_since_j2000() - b.seconds_since_j2000()).to_f64();
        // The same reading in TAI is 32.184 s later (in TDB) than in TT, GPS a
        // further 19 s, UTC (37 leap seconds in 2025) 37 s; TDB - TT changes
        // by at most 3.3e-10 s/s between the two instants (+ 1 ns rounding).
        let close = |got: f64, want: f64| (got - want).abs() < 3.3e-10 * want + 2e-9;
        assert!(close(d(tai, tt), 32.184), "{}", d(tai, tt));
        assert!(close(d(gps, tai), 19.0), "{}", d(gps, tai));
        assert!(close(d(utc, tai), 37.0), "{}", d(utc, tai));
        // TDB - TT is the 1.66 ms annual term at most.
        let nominal = Tdb::from_mjd(60800, c.seconds_dd());
        let dtt = d(tt, nominal);
        assert!(dtt.abs() < 1.7e-3 && dtt.abs() > 1e-6, "TDB - TT = {dtt}");
        assert_eq!(clock_to_tdb(TimeScale::Tdb, 60800, c).unwrap(), nominal);
    }

    #[test]
    fn tdb_keeps_sub_nanosecond_readings() {
        let a = ClockTime::from_attos(10 * 1_000_000_000_000_000_000);
        let b = ClockTime::from_attos(10 * 1_000_000_000_000_000_000 + 1_000_000); // +1 ps
        let ta = clock_to_tdb(TimeScale::Utc, 60800, a).unwrap();
        let tb = clock_to_tdb(TimeScale::Utc, 60800, b).unwrap();
        let step = (tb.seconds_since_j2000() - ta.seconds_since_j2000()).to_f64();
        assert!((step - 1e-12).abs() < 1e-18, "{step}");
    }

    #[test]
    fn tdb_from_mjd_text_is_exact() {
        let t = Tdb::from_mjd_text("60795.25").unwrap();
        assert_eq!(t, Tdb::from_mjd(60795, Dd::from_f64(21_600.0)));
        assert_eq!(
            Tdb::from_mjd_text("60795").unwrap(),
            Tdb::from_mjd(60795, Dd::ZERO)
        );
        for bad in ["", "MJD60795", "60795.x", "1e5"] {
            let e = Tdb::from_mjd_text(bad).unwrap_err();
            assert!(matches!(e, TimeScaleError::BadMjd(_)), "{bad}: {e}");
        }
    }

    #[test]
    fn display_names_the_date_and_scale() {
        let t = Tdb::from_mjd(60676, Dd::ZERO); // 2025-01-01T00:00:00 TDB
        let s = t.to_string();
        assert!(s.starts_with("2025-01-01T00:00:00.000000000 TDB"), "{s}");
    }
}
