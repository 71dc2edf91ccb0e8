//! The `pulsar_nav_msgs` interfaces (`msg/msg/*.msg`) as serde structs, and
//! their conversions to and from the core types at the border.

use serde::{Deserialize, Serialize};

use super::std_types::{ros_type, Header};
use super::{MsgError, RosMessage};
use crate::arrival::Arrival;
use crate::dd::Dd;
use crate::source::SourceId;
use crate::time::{ClockTime, AS_PER_S};

/// `pulsar_nav_msgs/msg/ClockReading`: a receiver clock reading,
/// `sec + attos * 1e-18` s, `0 <= attos < 1e18`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, PartialOrd, Ord, Serialize, Deserialize)]
pub struct ClockReading {
    /// Whole seconds (floor).
    pub sec: i64,
    /// Attoseconds past `sec`, `0 <= attos < 1e18`.
    pub attos: u64,
}
ros_type!(ClockReading, "pulsar_nav_msgs/msg/ClockReading");

impl ClockReading {
    /// The exact wire form of a clock reading; fails only beyond ±2.9e11
    /// years (i64 seconds).
    pub fn from_clock_time(t: ClockTime) -> Result<ClockReading, MsgError> {
        let sec = t.attos().div_euclid(AS_PER_S);
        let attos = t.attos().rem_euclid(AS_PER_S) as u64;
        let sec = i64::try_from(sec).map_err(|_| MsgError::ClockOutOfRange {
            what: format!("clock reading {t} s does not fit int64 seconds"),
        })?;
        Ok(ClockReading { sec, attos })
    }

    /// The exact clock reading; fails when `attos` is not below 1e18.
    pub fn to_clock_time(self) -> Result<ClockTime, MsgError> {
        if self.attos as i128 >= AS_PER_S {
            return Err(MsgError::ClockOutOfRange {
                what: format!(
                    "ClockReading.attos = {} must be below 1e18 (carry whole seconds into sec)",
                    self.attos
                ),
            });
        }
        Ok(ClockTime::from_attos(
            self.sec as i128 * AS_PER_S + self.attos as i128,
        ))
    }
}

/// `pulsar_nav_msgs/msg/CoordinateTime`: `t = sec + frac`, `0 <= frac < 1`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct CoordinateTime {
    /// Whole seconds (floor).
    pub sec: i64,
    /// Fraction of a second, `[0, 1)`.
    pub frac: f64,
}
ros_type!(CoordinateTime, "pulsar_nav_msgs/msg/CoordinateTime");

impl CoordinateTime {
    /// From double-double seconds (keeps ~1e-16 s at any epoch).
    pub fn from_seconds_dd(t: Dd) -> Result<CoordinateTime, MsgError> {
        let (whole, frac) = t.floor_split();
        let sec = i64::try_from(whole).ok().filter(|_| frac.is_finite());
        match sec {
            Some(sec) => Ok(CoordinateTime { sec, frac }),
            None => Err(MsgError::ClockOutOfRange {
                what: format!(
                    "coordinate time {} s is not finite or too large",
                    t.to_f64()
                ),
            }),
        }
    }

    /// Seconds as double-double.
    pub fn seconds_dd(self) -> Dd {
        Dd::from_i64(self.sec) + Dd::from_f64(self.frac)
    }
}

/// `pulsar_nav_msgs/msg/PulseArrival`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct PulseArrival {
    /// Header (stamp: ROS time of publication; frame_id: the receiver).
    pub header: Header,
    /// `SourceDef.name` of the sending source.
    pub source_id: String,
    /// Reception time on the receiver clock.
    pub clock: ClockReading,
    /// Whether `pulse_number` is known.
    pub has_pulse_number: bool,
    /// Pulse number (0 and ignored when unknown).
    pub pulse_number: i64,
    /// One-sigma timing uncertainty, s.
    pub sigma_s: f64,
}
ros_type!(PulseArrival, "pulsar_nav_msgs/msg/PulseArrival");

impl PulseArrival {
    /// The pulse number, if known.
    pub fn pulse(&self) -> Option<i64> {
        self.has_pulse_number.then_some(self.pulse_number)
    }

    /// The wire form of a core arrival, `source_name` being the name of
    /// `a.source` in the frame.
    pub fn from_arrival(
        a: &Arrival,
        source_name: &str,
        header: Header,
    ) -> Result<PulseArrival, MsgError> {
        Ok(PulseArrival {
            header,
            source_id: source_name.to_string(),
            clock: ClockReading::from_clock_time(a.clock)?,
            has_pulse_number: a.pulse.is_some(),
            pulse_number: a.pulse.unwrap_or(0),
            sigma_s: a.sigma_s,
        })
    }

    /// The core arrival, with `source` the frame index of `source_id` (the
    /// caller looks the name up, e.g. with `NullFrame::id_of`).
    pub fn to_arrival(&self, source: SourceId) -> Result<Arrival, MsgError> {
        Ok(Arrival {
            source,
            clock: self.clock.to_clock_time()?,
            pulse: self.pulse(),
            sigma_s: self.sigma_s,
        })
    }
}

/// `pulsar_nav_msgs/msg/SourceResidual`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct SourceResidual {
    /// Source name.
    pub source_id: String,
    /// Used in the fix.
    pub used: bool,
    /// Pre-fit residual, m.
    pub prefit_residual_m: f64,
    /// Post-fit residual, m.
    pub postfit_residual_m: f64,
    /// Post-fit residual / sigma.
    pub normalized_residual: f64,
    /// Pulses in the solver window.
    pub pulses_in_window: u32,
    /// Gravitational light delay applied to the source, µs (0 flat).
    pub delay_us: f64,
    /// [`SourceResidual::VISIBLE`], [`SourceResidual::OCCULTED`] or
    /// [`SourceResidual::MISSING`].
    pub visibility: u8,
}
ros_type!(SourceResidual, "pulsar_nav_msgs/msg/SourceResidual");

impl SourceResidual {
    /// Heard (used, or excluded by a test).
    pub const VISIBLE: u8 = 0;
    /// Silent as predicted (set, behind a body, near the Sun).
    pub const OCCULTED: u8 = 1;
    /// Silent though predicted visible.
    pub const MISSING: u8 = 2;

    /// The visibility state a fix's note for a source implies.
    pub fn visibility_of(note: &crate::solver::SourceNote) -> u8 {
        use crate::solver::SourceNote as N;
        match note {
            N::Used
            | N::FitExcluded { .. }
            | N::GeometryExcluded { .. }
            | N::RaimExcluded { .. } => Self::VISIBLE,
            N::Occulted(_) => Self::OCCULTED,
            N::NotUsable | N::NoPhase(_) => Self::MISSING,
        }
    }
}

/// `pulsar_nav_msgs/msg/NavFix`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct NavFix {
    /// Header.
    pub header: Header,
    /// Receiver clock reading of the fix.
    pub epoch: ClockReading,
    /// [`NavFix::ORIGIN_ABSOLUTE`] or [`NavFix::ORIGIN_FIRST_RECEPTION`].
    pub origin: u8,
    /// The first reception's clock reading (relative fixes; zero otherwise).
    pub origin_clock: ClockReading,
    /// Coordinate time of the event.
    pub t: CoordinateTime,
    /// Position x, m (ICRS).
    pub x: f64,
    /// Position y, m.
    pub y: f64,
    /// Position z, m.
    pub z: f64,
    /// Velocity x, m/s.
    pub vx: f64,
    /// Velocity y, m/s.
    pub vy: f64,
    /// Velocity z, m/s.
    pub vz: f64,
    /// Row-major 4x4 covariance of (ct, x, y, z), m².
    pub covariance: [f64; 16],
    /// Geometric DOP.
    pub gdop: f64,
    /// Position DOP.
    pub pdop: f64,
    /// Time DOP.
    pub tdop: f64,
    /// Chi-square of the fit.
    pub chi2: f64,
    /// Degrees of freedom.
    pub dof: u32,
    /// |u|/c - 1.
    pub clock_rate: f64,
    /// [`NavFix::OK`], [`NavFix::DEGRADED`] or [`NavFix::INVALID`].
    pub status: u8,
    /// Why the status is not OK.
    pub status_reason: String,
    /// Per-source residuals.
    pub sources: Vec<SourceResidual>,
}
ros_type!(NavFix, "pulsar_nav_msgs/msg/NavFix", sample: NavFix {
    sources: vec![SourceResidual::default()],
    ..Default::default()
});

impl NavFix {
    /// Status: a good fix.
    pub const OK: u8 = 0;
    /// Status: usable with care (see `status_reason`).
    pub const DEGRADED: u8 = 1;
    /// Status: not usable.
    pub const INVALID: u8 = 2;
    /// Origin: the timing model's (absolute pulse numbers).
    pub const ORIGIN_ABSOLUTE: u8 = 0;
    /// Origin: the receiver's first reception event.
    pub const ORIGIN_FIRST_RECEPTION: u8 = 1;
}

impl Default for NavFix {
    fn default() -> Self {
        NavFix {
            header: Header::default(),
            epoch: ClockReading::default(),
            origin: NavFix::ORIGIN_ABSOLUTE,
            origin_clock: ClockReading::default(),
            t: CoordinateTime::default(),
            x: 0.0,
            y: 0.0,
            z: 0.0,
            vx: 0.0,
            vy: 0.0,
            vz: 0.0,
            covariance: [0.0; 16],
            gdop: 0.0,
            pdop: 0.0,
            tdop: 0.0,
            chi2: 0.0,
            dof: 0,
            clock_rate: 0.0,
            status: NavFix::INVALID,
            status_reason: String::new(),
            sources: Vec::new(),
        }
    }
}

/// `pulsar_nav_msgs/msg/DoubleDouble`: `hi + lo`, the wire form of a
/// [`Dd`] (bit for bit).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct DoubleDouble {
    /// The leading float64.
    pub hi: f64,
    /// The rounding error of `hi`.
    pub lo: f64,
}
ros_type!(DoubleDouble, "pulsar_nav_msgs/msg/DoubleDouble");

impl From<Dd> for DoubleDouble {
    fn from(x: Dd) -> DoubleDouble {
        DoubleDouble { hi: x.hi, lo: x.lo }
    }
}

impl From<DoubleDouble> for Dd {
    fn from(x: DoubleDouble) -> Dd {
        Dd { hi: x.hi, lo: x.lo }
    }
}

/// `pulsar_nav_msgs/msg/BeaconDef`: a beacon's world-line (one group of
/// fields, chosen by `worldline`), clock and delays.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct BeaconDef {
    /// [`BeaconDef::WORLDLINE_KEPLER`], [`BeaconDef::WORLDLINE_EARTH_SITE`],
    /// [`BeaconDef::WORLDLINE_INERTIAL`] or [`BeaconDef::WORLDLINE_SPK`].
    pub worldline: u8,
    /// Kepler: NAIF id of the central body.
    pub central_naif_id: i32,
    /// Kepler: GM of the central body, m³/s².
    pub central_gm_m3_s2: f64,
    /// Kepler: J2 of the central body.
    pub central_j2: f64,
    /// Kepler: equatorial radius of the central body, m.
    pub central_radius_m: f64,
    /// Kepler: semi-major axis, m.
    pub a_m: f64,
    /// Kepler: eccentricity.
    pub e: f64,
    /// Kepler: inclination, rad.
    pub i_rad: f64,
    /// Kepler: right ascension of the ascending node, rad.
    pub raan_rad: f64,
    /// Kepler: argument of periapsis, rad.
    pub argp_rad: f64,
    /// Kepler: mean anomaly at the epoch, rad.
    pub mean_anomaly_rad: f64,
    /// Kepler: epoch, TDB s since J2000.
    pub elements_epoch_tdb_s: DoubleDouble,
    /// Earth site: ECEF position, m.
    pub site_ecef_m: [f64; 3],
    /// Inertial: position at t = 0, m.
    pub position_m: [DoubleDouble; 3],
    /// Inertial: velocity, m/s.
    pub velocity_m_s: [f64; 3],
    /// SPK: the target's NAIF id.
    pub spk_naif_id: i32,
    /// Pulse period in proper time, s.
    pub period_s: f64,
    /// Coordinate time at which the clock reads `clock_offset_s`, s.
    pub clock_epoch_s: DoubleDouble,
    /// Clock reading at `clock_epoch_s`, s.
    pub clock_offset_s: DoubleDouble,
    /// Fractional rate error of the clock.
    pub clock_rate: f64,
    /// [`BeaconDef::DELAYS_NONE`] or [`BeaconDef::DELAYS_CISLUNAR`].
    pub delays: u8,
}
ros_type!(BeaconDef, "pulsar_nav_msgs/msg/BeaconDef");

impl BeaconDef {
    /// World-line: Keplerian elements about a body.
    pub const WORLDLINE_KEPLER: u8 = 0;
    /// World-line: fixed on the rotating Earth.
    pub const WORLDLINE_EARTH_SITE: u8 = 1;
    /// World-line: uniform motion.
    pub const WORLDLINE_INERTIAL: u8 = 2;
    /// World-line: an SPK segment.
    pub const WORLDLINE_SPK: u8 = 3;
    /// No gravitational delay.
    pub const DELAYS_NONE: u8 = 0;
    /// The Sun's, the Earth's and the Moon's delays.
    pub const DELAYS_CISLUNAR: u8 = 1;
}

/// `pulsar_nav_msgs/msg/SourceDef`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct SourceDef {
    /// Source name.
    pub name: String,
    /// [`SourceDef::KIND_PULSAR`] or [`SourceDef::KIND_BEACON`].
    pub kind: u8,
    /// F0 as decimal text (full precision; empty for a beacon).
    pub f0_hz_text: String,
    /// F0 as float64.
    pub f0_hz: f64,
    /// F1, Hz/s.
    pub f1_hz_per_s: f64,
    /// Unit vector towards the source, ICRS.
    pub direction_icrs: [f64; 3],
    /// Spin epoch as frame coordinate time.
    pub pepoch: CoordinateTime,
    /// Spin epoch MJD text (may be empty).
    pub pepoch_mjd: String,
    /// The beacon (one element for [`SourceDef::KIND_BEACON`], none for a
    /// pulsar; the `.msg` bounds it to one).
    pub beacon: Vec<BeaconDef>,
}
ros_type!(SourceDef, "pulsar_nav_msgs/msg/SourceDef", sample: SourceDef {
    beacon: vec![BeaconDef::default()],
    ..Default::default()
});

impl SourceDef {
    /// Kind: a pulsar.
    pub const KIND_PULSAR: u8 = 0;
    /// Kind: an artificial beacon (`beacon` holds it).
    pub const KIND_BEACON: u8 = 1;
}

/// `pulsar_nav_msgs/msg/SourceSet`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct SourceSet {
    /// Header.
    pub header: Header,
    /// MJD text of the receiver clock's zero (may be empty).
    pub clock_epoch_mjd: String,
    /// Receiver clock time scale (may be empty).
    pub clock_timescale: String,
    /// MJD text of coordinate time zero (may be empty).
    pub time_origin_mjd: String,
    /// Coordinate time scale (may be empty).
    pub time_scale: String,
    /// Propagation model of the pulse numbers: `flat`, `sun`, `planets`
    /// (empty: flat).
    pub propagation_model: String,
    /// The sources.
    pub sources: Vec<SourceDef>,
}
impl RosMessage for SourceSet {
    const TYPE_NAME: &'static str = "pulsar_nav_msgs/msg/SourceSet";
    fn sample() -> Self {
        SourceSet {
            sources: vec![SourceDef::sample()],
            ..Default::default()
        }
    }
    /// Either layout: this version's, or v1 (beacons as text), upgraded
    /// ([`super::legacy`]).
    fn from_cdr_with_schema(bytes: &[u8], schema: &str) -> Result<Self, MsgError> {
        super::legacy::source_set_from_cdr(bytes, schema)
    }
}

/// `pulsar_nav_msgs/msg/Truth`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Truth {
    /// Header.
    pub header: Header,
    /// Receiver clock reading.
    pub epoch: ClockReading,
    /// Coordinate time.
    pub t: CoordinateTime,
    /// Position x, m.
    pub x: f64,
    /// Position y, m.
    pub y: f64,
    /// Position z, m.
    pub z: f64,
    /// Velocity x, m/s.
    pub vx: f64,
    /// Velocity y, m/s.
    pub vy: f64,
    /// Velocity z, m/s.
    pub vz: f64,
}
ros_type!(Truth, "pulsar_nav_msgs/msg/Truth");

#[cfg(test)]
mod tests {
    use super::*;
    use crate::msg::{from_cdr, to_cdr};

    #[test]
    fn clock_reading_is_exact_both_ways() {
        for attos in [
            0i128,
            1,
            -1,
            30 * 86_400 * AS_PER_S + 123_456_789_012_345_678,
            -5 * AS_PER_S - 7,
        ] {
            let t = ClockTime::from_attos(attos);
            let r = ClockReading::from_clock_time(t).unwrap();
            assert!((r.attos as i128) < AS_PER_S);
            assert_eq!(r.to_clock_time().unwrap(), t);
        }
        let r = ClockReading::from_clock_time(ClockTime::from_attos(-1)).unwrap();
        assert_eq!((r.sec, r.attos), (-1, 999_999_999_999_999_999));
        assert!(ClockReading {
            sec: 0,
            attos: 1_000_000_000_000_000_000
        }
        .to_clock_time()
        .is_err());
        assert!(ClockReading::from_clock_time(ClockTime::from_attos(i128::MAX)).is_err());
    }

    #[test]
    fn pulse_arrival_round_trips_through_cdr_and_core() {
        let a = Arrival {
            source: SourceId(2),
            clock: ClockTime::from_attos(2_592_000 * AS_PER_S + 1_000_000),
            pulse: Some(-42),
            sigma_s: 1e-7,
        };
        let m = PulseArrival::from_arrival(&a, "J0437-4715", Header::default()).unwrap();
        let back: PulseArrival = from_cdr(&to_cdr(&m).unwrap()).unwrap();
        assert_eq!(back, m);
        assert_eq!(back.to_arrival(SourceId(2)).unwrap(), a);
        let none = PulseArrival {
            has_pulse_number: false,
            ..m
        };
        assert_eq!(none.pulse(), None);
    }

    #[test]
    fn coordinate_time_keeps_sub_ns() {
        let t = Dd::from_i64(2_592_000) + Dd::from_f64(1.25e-10);
        let c = CoordinateTime::from_seconds_dd(t).unwrap();
        assert_eq!(c.sec, 2_592_000);
        let d = (c.seconds_dd() - t).to_f64();
        assert!(d.abs() < 1e-20, "{d}");
        assert!(CoordinateTime::from_seconds_dd(Dd::from_f64(f64::NAN)).is_err());
    }
}
