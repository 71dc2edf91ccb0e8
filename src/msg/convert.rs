//! Conversions at the border between the core types and the wire types,
//! shared by the offline pipeline (`simulate`, `solve`, `import-tim`) and the
//! ROS node, so that both publish the same messages.
//!
//! # Time stamps
//!
//! Bags and headers need ROS time (integer nanoseconds, unsigned in MCAP).
//! pulsar-nav maps a receiver clock reading to ROS time as
//!
//! `ros_time_ns = floor(clock_reading_attoseconds / 1e9)`, clamped to `[0, 2^63)`
//!
//! i.e. nanoseconds since the receiver clock's zero (for a `.tim` import,
//! MJD E of `SourceSet.clock_epoch_mjd`; for a simulation, the start of the
//! run). No wall clock enters: the same input gives the same bag. Tools such
//! as `ros2 bag info` will show dates in 1970; the exact time is always the
//! message's `ClockReading`, never the stamp. [`ros_time_ns`] gives the bag
//! log time, [`ros_stamp`] the `header.stamp`.
//!
//! The ROS node does the same with a clock zero: its stamps are
//! [`ros_stamp_at`]`(t, clock_zero_ns)` = `clock_zero_ns + floor(attos / 1e9)`
//! (parameter `stamp.clock_zero_ns`, or learned from the first arrival as
//! its `header.stamp` minus its clock reading; 0 for the committed bags, so
//! the node and `solve` stamp alike). The `*_with_header` functions take the
//! header ready-made; the others stamp with [`header_at`].
//!
//! # Pose covariance
//!
//! `PoseWithCovarianceStamped.pose.covariance` is the row-major 6×6
//! covariance of (x, y, z, rot x, rot y, rot z). pulsar-nav fills the 3×3
//! spatial block with the (x, y, z) block of the fix's 4×4 (ct, x, y, z)
//! covariance, m². The orientation is not estimated: the pose's orientation
//! is the identity quaternion (0, 0, 0, 1), the orientation rows and columns
//! are 0 except their diagonal, which is **−1** — the `sensor_msgs/Imu`
//! convention for "this quantity is not estimated". Consumers must ignore the
//! orientation (robot_localization: leave roll/pitch/yaw `false` in the
//! sensor's config).
//!
//! # Odometry
//!
//! `nav_msgs/Odometry` ([`odometry`]): the pose as above; the twist's linear
//! part is the coordinate velocity dx/dt = c u_xyz / u_t from the fix's
//! 4-velocity u, ICRS axes (the receiver's orientation is unknown, so
//! `child_frame_id`'s axes are taken parallel to ICRS), with the covariance
//! propagated from the 4-velocity covariance ([`velocity_covariance`]);
//! angular velocity is not measured (0, variances −1).

use std::sync::Arc;

use nalgebra::Vector3;

use super::beacon_def::{beacon_def, beacon_from_def, tdb_mjd_text, BeaconParts};
use super::{
    ClockReading, CoordinateTime, Header, MsgError, NavFix, Odometry, Point, Pose,
    PoseWithCovariance, PoseWithCovarianceStamped, Quaternion, SourceDef, SourceResidual,
    SourceSet, Time, Truth, Twist, TwistWithCovariance, Vector3 as Vector3Msg,
};
use crate::beacon::BeaconContext;
use crate::dd::Dd;
use crate::frame::{Event, NullFrame};
use crate::gravity::PropagationModel;
use crate::solver::{Fix, FixStatus, Origin};
use crate::source::{Direction, Source, SpinModel, C_M_PER_S};
use crate::time::ClockTime;
use crate::timescale::{Tdb, TimeScale};

/// Significant digits of `SourceDef.f0_hz_text` (all a double-double holds).
pub const F0_TEXT_DIGITS: usize = 31;

/// Variance written on the orientation diagonal of a pose covariance:
/// "not estimated" (see the module docs).
pub const ORIENTATION_UNKNOWN: f64 = -1.0;

/// The ROS time, ns, of a receiver clock reading (see the module docs).
pub fn ros_time_ns(t: ClockTime) -> u64 {
    ros_time_ns_at(t, 0)
}

/// The ROS time, ns, of a receiver clock reading when clock reading 0 is at
/// ROS time `clock_zero_ns`, clamped to `[0, 2^63)`.
pub fn ros_time_ns_at(t: ClockTime, clock_zero_ns: i64) -> u64 {
    let ns = clock_zero_ns as i128 + t.attos().div_euclid(1_000_000_000);
    ns.clamp(0, i64::MAX as i128) as u64
}

/// `header.stamp` of a clock reading with the node's clock zero (see the
/// module docs).
pub fn ros_stamp_at(t: ClockTime, clock_zero_ns: i64) -> Time {
    Time::from_nanos(ros_time_ns_at(t, clock_zero_ns) as i64)
}

/// `header.stamp` for a receiver clock reading (see the module docs).
pub fn ros_stamp(t: ClockTime) -> Time {
    Time::from_nanos(ros_time_ns(t) as i64)
}

/// A header stamped with [`ros_stamp`] of `t`.
pub fn header_at(t: ClockTime, frame_id: &str) -> Header {
    Header {
        stamp: ros_stamp(t),
        frame_id: frame_id.to_string(),
    }
}

fn status_code(s: &FixStatus) -> u8 {
    match s {
        FixStatus::Ok => NavFix::OK,
        FixStatus::Degraded(_) => NavFix::DEGRADED,
        FixStatus::Invalid(_) => NavFix::INVALID,
    }
}

/// The `NavFix` of a fix. Source ids are the frame's source names; a
/// pre-fit residual that does not exist (the first fix) is NaN; the header is
/// stamped at the fix epoch.
pub fn nav_fix(fix: &Fix, frame: &NullFrame, frame_id: &str) -> Result<NavFix, MsgError> {
    nav_fix_with_header(fix, frame, header_at(fix.epoch, frame_id))
}

/// [`nav_fix`] with a given header.
pub fn nav_fix_with_header(
    fix: &Fix,
    frame: &NullFrame,
    header: Header,
) -> Result<NavFix, MsgError> {
    let mut cov = [0.0; 16];
    for r in 0..4 {
        for c in 0..4 {
            cov[4 * r + c] = fix.covariance[(r, c)];
        }
    }
    let sources = fix
        .sources
        .iter()
        .map(|s| SourceResidual {
            source_id: frame
                .sources()
                .get(s.source.0)
                .map(|x| x.name.clone())
                .unwrap_or_else(|| format!("#{}", s.source.0)),
            used: s.used,
            prefit_residual_m: s.prefit_m.unwrap_or(f64::NAN),
            postfit_residual_m: s.postfit_m,
            normalized_residual: s.normalized,
            pulses_in_window: u32::try_from(s.pulses_in_window).unwrap_or(u32::MAX),
            delay_us: s.delay_s * 1e6,
            visibility: SourceResidual::visibility_of(&s.note),
        })
        .collect();
    Ok(NavFix {
        header,
        epoch: ClockReading::from_clock_time(fix.epoch)?,
        origin: match fix.origin {
            Origin::Absolute => NavFix::ORIGIN_ABSOLUTE,
            Origin::FirstReception { .. } => NavFix::ORIGIN_FIRST_RECEPTION,
        },
        origin_clock: match fix.origin {
            Origin::Absolute => ClockReading::default(),
            Origin::FirstReception { clock } => ClockReading::from_clock_time(clock)?,
        },
        t: CoordinateTime::from_seconds_dd(fix.event.t_s())?,
        x: fix.event.pos_m.x,
        y: fix.event.pos_m.y,
        z: fix.event.pos_m.z,
        vx: fix.velocity_mps.x,
        vy: fix.velocity_mps.y,
        vz: fix.velocity_mps.z,
        covariance: cov,
        gdop: fix.dops.gdop,
        pdop: fix.dops.pdop,
        tdop: fix.dops.tdop,
        chi2: fix.chi2,
        dof: u32::try_from(fix.dof).unwrap_or(u32::MAX),
        clock_rate: fix.clock_rate,
        status: status_code(&fix.status),
        status_reason: fix.status_reason(frame),
        sources,
    })
}

/// The messages of one fix, as every front end records or publishes them:
/// the `NavFix` always; the pose and odometry unless the fix is invalid.
#[derive(Clone, Debug, PartialEq)]
pub struct FixMessages {
    /// `~/fix_detail`.
    pub detail: NavFix,
    /// `~/fix` (`None` for an invalid fix).
    pub pose: Option<PoseWithCovarianceStamped>,
    /// `~/odom` (`None` for an invalid fix).
    pub odom: Option<Odometry>,
}

/// [`FixMessages`] of a fix under `header`.
pub fn fix_messages(
    fix: &Fix,
    frame: &NullFrame,
    header: Header,
    child_frame_id: &str,
) -> Result<FixMessages, MsgError> {
    let usable = !matches!(fix.status, FixStatus::Invalid(_));
    Ok(FixMessages {
        pose: usable.then(|| pose_with_covariance_with_header(fix, header.clone())),
        odom: usable.then(|| odometry(fix, header.clone(), child_frame_id)),
        detail: nav_fix_with_header(fix, frame, header)?,
    })
}

/// The `PoseWithCovarianceStamped` of a fix (covariance convention in the
/// module docs).
pub fn pose_with_covariance(fix: &Fix, frame_id: &str) -> PoseWithCovarianceStamped {
    pose_with_covariance_with_header(fix, header_at(fix.epoch, frame_id))
}

/// [`pose_with_covariance`] with a given header.
pub fn pose_with_covariance_with_header(fix: &Fix, header: Header) -> PoseWithCovarianceStamped {
    PoseWithCovarianceStamped {
        header,
        pose: pose_of(fix),
    }
}

/// A 6×6 covariance: `block` in the upper left, the rotational diagonal
/// [`ORIENTATION_UNKNOWN`].
fn cov6(block: impl Fn(usize, usize) -> f64) -> [f64; 36] {
    let mut cov = [0.0; 36];
    for r in 0..3 {
        for c in 0..3 {
            cov[6 * r + c] = block(r, c);
        }
    }
    for k in 3..6 {
        cov[6 * k + k] = ORIENTATION_UNKNOWN;
    }
    cov
}

fn pose_of(fix: &Fix) -> PoseWithCovariance {
    PoseWithCovariance {
        pose: Pose {
            position: Point {
                x: fix.event.pos_m.x,
                y: fix.event.pos_m.y,
                z: fix.event.pos_m.z,
            },
            orientation: Quaternion::default(),
        },
        covariance: cov6(|r, c| fix.covariance[(r + 1, c + 1)]),
    }
}

/// Covariance, (m/s)², of the coordinate velocity v = c u_xyz / u_t,
/// propagated (first order) from the fix's 4-velocity covariance.
pub fn velocity_covariance(fix: &Fix) -> nalgebra::Matrix3<f64> {
    let u = fix.four_velocity;
    let u0 = u[0];
    let mut j = nalgebra::Matrix3x4::zeros();
    for i in 0..3 {
        j[(i, 0)] = -C_M_PER_S * u[i + 1] / (u0 * u0);
        j[(i, i + 1)] = C_M_PER_S / u0;
    }
    j * fix.velocity_covariance * j.transpose()
}

/// The `nav_msgs/Odometry` of a fix (conventions in the module docs).
pub fn odometry(fix: &Fix, header: Header, child_frame_id: &str) -> Odometry {
    let vc = velocity_covariance(fix);
    Odometry {
        header,
        child_frame_id: child_frame_id.to_string(),
        pose: pose_of(fix),
        twist: TwistWithCovariance {
            twist: Twist {
                linear: Vector3Msg {
                    x: fix.velocity_mps.x,
                    y: fix.velocity_mps.y,
                    z: fix.velocity_mps.z,
                },
                angular: Vector3Msg::default(),
            },
            covariance: cov6(|r, c| vc[(r, c)]),
        },
    }
}

/// What a `SourceSet` says besides the sources, typed: the clock's time
/// scale and the propagation model are parsed at this boundary
/// ([`source_set_info`]), so an unknown name is an error here rather than a
/// silent default later.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SourceSetInfo {
    /// MJD text of the receiver clock's zero (may be empty).
    pub clock_epoch_mjd: String,
    /// Receiver clock time scale (`None`: not stated).
    pub clock_timescale: Option<TimeScale>,
    /// MJD text of coordinate time zero (may be empty).
    pub time_origin_mjd: String,
    /// Coordinate time scale (may be empty).
    pub time_scale: String,
    /// The propagation model of the pulse numbers (empty on the wire: flat).
    pub propagation_model: PropagationModel,
}

/// The typed [`SourceSetInfo`] of a `SourceSet`: an unknown
/// `clock_timescale` or `propagation_model` is refused (empty means "not
/// stated" and "flat").
pub fn source_set_info(set: &SourceSet) -> Result<SourceSetInfo, MsgError> {
    let clock_timescale = if set.clock_timescale.trim().is_empty() {
        None
    } else {
        Some(
            set.clock_timescale
                .parse::<TimeScale>()
                .map_err(|e| MsgError::BadSourceSet(format!("clock_timescale: {e}")))?,
        )
    };
    let propagation_model = if set.propagation_model.trim().is_empty() {
        PropagationModel::Flat
    } else {
        set.propagation_model
            .parse::<PropagationModel>()
            .map_err(|e| MsgError::BadSourceSet(format!("propagation_model: {e}")))?
    };
    Ok(SourceSetInfo {
        clock_epoch_mjd: set.clock_epoch_mjd.clone(),
        clock_timescale,
        time_origin_mjd: set.time_origin_mjd.clone(),
        time_scale: set.time_scale.clone(),
        propagation_model,
    })
}

/// The `SourceDef` of a source (spin epoch at coordinate time 0, no MJD):
/// a pulsar's spin model, or a beacon's `BeaconDef` (its world-line, clock
/// and delays; `f0_hz` is 1/period, `f0_hz_text` empty).
pub fn source_def(s: &Source) -> SourceDef {
    let n = s.nhat();
    let beacon: Vec<_> = s
        .as_beacon()
        .map(|b| beacon_def(&BeaconParts::of(b)))
        .into_iter()
        .collect();
    SourceDef {
        name: s.name.clone(),
        kind: if beacon.is_empty() {
            SourceDef::KIND_PULSAR
        } else {
            SourceDef::KIND_BEACON
        },
        f0_hz_text: if beacon.is_empty() {
            s.spin.f0_hz.to_decimal(F0_TEXT_DIGITS).unwrap_or_default()
        } else {
            String::new()
        },
        f0_hz: s.spin.f0_hz.to_f64(),
        f1_hz_per_s: s.spin.f1_hz_per_s,
        direction_icrs: [n.x, n.y, n.z],
        pepoch: CoordinateTime::default(),
        pepoch_mjd: String::new(),
        beacon,
    }
}

/// The `SourceSet` of a frame, stamped at `stamp`.
pub fn source_set(
    frame: &NullFrame,
    info: &SourceSetInfo,
    stamp: ClockTime,
    frame_id: &str,
) -> SourceSet {
    // Beacons need coordinate time 0 to be read back: when `info` has none,
    // their context's (a frame from `sources.*` parameters).
    let beacon_origin = frame
        .sources()
        .iter()
        .find_map(|s| s.as_beacon())
        .map(|b| b.context.time_origin)
        .filter(|_| info.time_origin_mjd.trim().is_empty());
    let (time_origin_mjd, time_scale) = match beacon_origin {
        Some(t) => (tdb_mjd_text(t), "TDB".to_string()),
        None => (info.time_origin_mjd.clone(), info.time_scale.clone()),
    };
    SourceSet {
        header: header_at(stamp, frame_id),
        clock_epoch_mjd: info.clock_epoch_mjd.clone(),
        clock_timescale: info
            .clock_timescale
            .map(|t| t.name().to_string())
            .unwrap_or_default(),
        time_origin_mjd,
        time_scale,
        propagation_model: info.propagation_model.name().to_string(),
        sources: frame.sources().iter().map(source_def).collect(),
    }
}

/// The sources of a `SourceSet`. Pulsars: F0 from `f0_hz_text` (all its
/// digits) or, when that is empty, from `f0_hz`; directions from
/// `direction_icrs`; a spin epoch other than 0 is refused (the engine
/// counts phases from coordinate time 0). Beacons: from their one
/// `BeaconDef`, bound to the embedded ephemeris with coordinate time 0 at
/// `time_origin_mjd`.
pub fn sources_from_set(set: &SourceSet) -> Result<Vec<Source>, MsgError> {
    let beacons = beacon_context(set)?;
    set.sources
        .iter()
        .enumerate()
        .map(|(k, d)| {
            let bad =
                |why: String| MsgError::BadSourceSet(format!("source #{k} ({:?}): {why}", d.name));
            match (d.kind, d.beacon.as_slice(), beacons.as_ref()) {
                (SourceDef::KIND_BEACON, [def], Some(ctx)) => {
                    let (from, to) = crate::params::beacons::BEACON_SPAN_S;
                    let b = beacon_from_def(&d.name, def, ctx, from, to).map_err(bad)?;
                    return Source::beacon(b).map_err(|e| bad(e.to_string()));
                }
                (SourceDef::KIND_BEACON, defs, _) => {
                    return Err(bad(format!(
                        "kind is KIND_BEACON but beacon has {} elements, not one",
                        defs.len()
                    )))
                }
                (SourceDef::KIND_PULSAR, [], _) => {}
                (SourceDef::KIND_PULSAR, _, _) => return Err(bad(
                    "kind is KIND_PULSAR but beacon is not empty (a beacon needs kind KIND_BEACON)"
                        .into(),
                )),
                (k, _, _) => {
                    return Err(bad(format!(
                        "kind {k} is not KIND_PULSAR (0) or KIND_BEACON (1)"
                    )))
                }
            }
            let f0 = if d.f0_hz_text.trim().is_empty() {
                Dd::from_f64(d.f0_hz)
            } else {
                Dd::parse_decimal(&d.f0_hz_text).ok_or_else(|| {
                    bad(format!(
                        "f0_hz_text {:?} is not a decimal number",
                        d.f0_hz_text
                    ))
                })?
            };
            if d.pepoch.sec != 0 || d.pepoch.frac != 0.0 {
                return Err(bad(format!(
                    "pepoch {} s is not 0; only spin epochs at coordinate time 0 are supported",
                    d.pepoch.seconds_dd()
                )));
            }
            Source::new(
                d.name.clone(),
                SpinModel {
                    f0_hz: f0,
                    f1_hz_per_s: d.f1_hz_per_s,
                },
                Direction::Icrs(d.direction_icrs),
            )
            .map_err(|e| bad(e.to_string()))
        })
        .collect()
}

/// The context of a set's beacons (`None` when it has none): the embedded
/// DE421 with coordinate time 0 at `time_origin_mjd` (TDB), which a set
/// with beacons must state.
fn beacon_context(set: &SourceSet) -> Result<Option<Arc<BeaconContext>>, MsgError> {
    if !set.sources.iter().any(|d| d.kind == SourceDef::KIND_BEACON) {
        return Ok(None);
    }
    let origin = Tdb::from_mjd_text(&set.time_origin_mjd).map_err(|e| {
        MsgError::BadSourceSet(format!(
            "time_origin_mjd {:?}: a set with beacons needs coordinate time 0 as a TDB MJD ({e})",
            set.time_origin_mjd
        ))
    })?;
    Ok(Some(Arc::new(BeaconContext::cislunar(
        crate::params::propagation::embedded(),
        origin,
    ))))
}

/// The null frame of a `SourceSet`.
pub fn frame_from_set(set: &SourceSet) -> Result<NullFrame, MsgError> {
    NullFrame::new(sources_from_set(set)?)
        .map_err(|e| MsgError::BadSourceSet(format!("the sources do not make a null frame: {e}")))
}

/// A `Truth` message: the true event and velocity at clock reading `epoch`.
pub fn truth_msg(
    epoch: ClockTime,
    event: &Event,
    vel_mps: &Vector3<f64>,
    frame_id: &str,
) -> Result<Truth, MsgError> {
    Ok(Truth {
        header: header_at(epoch, frame_id),
        epoch: ClockReading::from_clock_time(epoch)?,
        t: CoordinateTime::from_seconds_dd(event.t_s())?,
        x: event.pos_m.x,
        y: event.pos_m.y,
        z: event.pos_m.z,
        vx: vel_mps.x,
        vy: vel_mps.y,
        vz: vel_mps.z,
    })
}

/// The clock reading, event and velocity of a `Truth` message.
pub fn truth_state(t: &Truth) -> Result<(ClockTime, Event, Vector3<f64>), MsgError> {
    let event = Event {
        ct_m: t.t.seconds_dd().mul_f64(C_M_PER_S),
        pos_m: Vector3::new(t.x, t.y, t.z),
    };
    Ok((
        t.epoch.to_clock_time()?,
        event,
        Vector3::new(t.vx, t.vy, t.vz),
    ))
}

/// The clock reading and event of a `NavFix` (for reports and tests).
pub fn nav_fix_event(f: &NavFix) -> Result<(ClockTime, Event), MsgError> {
    Ok((
        f.epoch.to_clock_time()?,
        Event {
            ct_m: f.t.seconds_dd().mul_f64(C_M_PER_S),
            pos_m: Vector3::new(f.x, f.y, f.z),
        },
    ))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::source::six_msp_set;
    use crate::time::AS_PER_S;

    #[test]
    fn ros_time_is_floor_ns_clamped() {
        assert_eq!(ros_time_ns(ClockTime::from_attos(1_999_999_999)), 1);
        assert_eq!(ros_time_ns(ClockTime::from_attos(-1)), 0);
        assert_eq!(
            ros_time_ns(ClockTime::from_attos(86_400 * AS_PER_S)),
            86_400_000_000_000
        );
        let s = ros_stamp(ClockTime::from_attos(3 * AS_PER_S + 5_000_000_000));
        assert_eq!((s.sec, s.nanosec), (3, 5));
    }

    fn sample_fix() -> Fix {
        use crate::solver::SourceResidual as Res;
        use nalgebra::{Matrix4, Vector4};
        let frame = NullFrame::new(six_msp_set()).unwrap();
        let mut cov = Matrix4::zeros();
        for r in 0..4 {
            for c in 0..4 {
                cov[(r, c)] = (10 * r + c) as f64 + if r == c { 100.0 } else { 0.0 };
            }
        }
        Fix {
            epoch: ClockTime::from_attos(7 * AS_PER_S + 123),
            event: Event {
                ct_m: Dd::from_f64(7.5 * C_M_PER_S),
                pos_m: Vector3::new(1.5e11, -2.0, 3.0),
            },
            four_velocity: Vector4::new(C_M_PER_S, 1.0, 2.0, 3.0),
            velocity_mps: Vector3::new(1.0, 2.0, 3.0),
            clock_rate: 1e-9,
            covariance: cov,
            velocity_covariance: Matrix4::identity(),
            dops: frame.dops(&[true; 6]).unwrap(),
            sources: (0..6)
                .map(|i| Res {
                    source: crate::source::SourceId(i),
                    used: i != 2,
                    note: crate::solver::SourceNote::Used,
                    prefit_m: (i > 0).then_some(i as f64),
                    postfit_m: -(i as f64),
                    normalized: 0.5,
                    sigma_m: 1.0,
                    pulses_in_window: 100 + i,
                    fit_chi2: 0.0,
                    fit_dof: 0,
                    delay_s: 1e-6 * i as f64,
                })
                .collect(),
            chi2: 3.5,
            dof: 2,
            status: FixStatus::Degraded(vec![crate::solver::Degradation::GeometryExcluded(
                crate::source::SourceId(2),
            )]),
            method: crate::solver::SolverKind::Window,
            origin: Origin::FirstReception {
                clock: ClockTime::from_attos(2 * AS_PER_S + 9),
            },
        }
    }

    #[test]
    fn nav_fix_and_pose_carry_the_fix() {
        let frame = NullFrame::new(six_msp_set()).unwrap();
        let f = sample_fix();
        let m = nav_fix(&f, &frame, "icrs").unwrap();
        assert_eq!(m.epoch.to_clock_time().unwrap(), f.epoch);
        assert_eq!(m.origin, NavFix::ORIGIN_FIRST_RECEPTION);
        assert_eq!(
            m.origin_clock.to_clock_time().unwrap(),
            ClockTime::from_attos(2 * AS_PER_S + 9)
        );
        assert_eq!((m.header.stamp.sec, m.header.stamp.nanosec), (7, 0));
        assert_eq!(m.header.frame_id, "icrs");
        assert!((m.t.seconds_dd().to_f64() - 7.5).abs() < 1e-15);
        assert_eq!(
            (m.x, m.y, m.z, m.vx, m.vy, m.vz),
            (1.5e11, -2.0, 3.0, 1.0, 2.0, 3.0)
        );
        assert_eq!(m.covariance[4 * 2 + 3], f.covariance[(2, 3)]);
        assert_eq!(m.covariance[4 * 3 + 2], f.covariance[(3, 2)]);
        assert_eq!(
            (m.gdop, m.pdop, m.tdop),
            (f.dops.gdop, f.dops.pdop, f.dops.tdop)
        );
        assert_eq!((m.chi2, m.dof, m.clock_rate), (3.5, 2, 1e-9));
        assert_eq!(
            (m.status, m.status_reason.as_str()),
            (NavFix::DEGRADED, "B0021-72N excluded (chi2)")
        );
        assert_eq!(m.sources.len(), 6);
        assert_eq!(m.sources[4].source_id, "J0437-4715");
        assert!(!m.sources[2].used && m.sources[3].used);
        assert!(m.sources[0].prefit_residual_m.is_nan());
        assert_eq!(m.sources[5].prefit_residual_m, 5.0);
        assert_eq!(m.sources[5].pulses_in_window, 105);
        // The delay in µs: 5e-6 s.
        assert!((m.sources[5].delay_us - 5.0).abs() < 1e-12);
        assert_eq!(m.sources[0].delay_us, 0.0);

        let p = pose_with_covariance(&f, "icrs");
        assert_eq!(p.header, m.header);
        assert_eq!(p.pose.pose.position.x, 1.5e11);
        assert_eq!(p.pose.pose.orientation, Quaternion::default());
        for r in 0..6 {
            for c in 0..6 {
                let want = if r < 3 && c < 3 {
                    f.covariance[(r + 1, c + 1)]
                } else if r == c {
                    ORIENTATION_UNKNOWN
                } else {
                    0.0
                };
                assert_eq!(p.pose.covariance[6 * r + c], want, "({r}, {c})");
            }
        }
    }

    #[test]
    fn source_set_round_trips_the_frame() {
        let frame = NullFrame::new(six_msp_set()).unwrap();
        let set = source_set(&frame, &SourceSetInfo::default(), ClockTime::ZERO, "icrs");
        let back = frame_from_set(&set).unwrap();
        for (a, b) in frame.sources().iter().zip(back.sources()) {
            assert_eq!(a.name, b.name);
            let rel = ((a.spin.f0_hz - b.spin.f0_hz) / a.spin.f0_hz)
                .to_f64()
                .abs();
            assert!(rel < 1e-30, "{}: {rel:e}", a.name);
            assert!((a.nhat() - b.nhat()).norm() < 1e-16);
        }
        let mut bad = set.clone();
        bad.sources[2].f0_hz_text = "fast".into();
        assert!(frame_from_set(&bad)
            .unwrap_err()
            .to_string()
            .contains("B0021-72N"));
        bad.sources.truncate(3);
        assert!(frame_from_set(&bad).is_err());
    }

    #[test]
    fn source_set_round_trips_beacons_exactly() {
        let sc = crate::sim::beacons::BeaconScenario::lunar(false).unwrap();
        let mut sources = sc.sources.clone();
        sources.extend(six_msp_set().into_iter().take(2));
        let frame = NullFrame::new(sources).unwrap();
        let info = SourceSetInfo {
            time_origin_mjd: "60800".into(),
            time_scale: "TDB".into(),
            ..SourceSetInfo::default()
        };
        let set = source_set(&frame, &info, ClockTime::ZERO, "icrs");
        // Through CDR, as a bag carries it.
        let set: SourceSet = crate::msg::from_cdr(&crate::msg::to_cdr(&set).unwrap()).unwrap();
        let back = frame_from_set(&set).unwrap();
        assert_eq!(back.len(), 6);
        for (a, b) in frame.sources().iter().zip(back.sources()) {
            assert_eq!(a.name, b.name);
            match (a.as_beacon(), b.as_beacon()) {
                (Some(x), Some(y)) => {
                    assert_eq!(x.spec, y.spec, "{}", a.name);
                    assert_eq!(x.clock, y.clock, "{}", a.name);
                    assert_eq!(x.context.time_origin, y.context.time_origin);
                    assert_eq!(x.context.shapiro, y.context.shapiro);
                }
                (None, None) => assert!(set.sources[4].beacon.is_empty()),
                _ => panic!("{}: beacon/pulsar kind changed", a.name),
            }
        }
        // Without a stated origin, the beacons' own is written.
        let own = source_set(&frame, &SourceSetInfo::default(), ClockTime::ZERO, "icrs");
        assert_eq!(
            (own.time_origin_mjd.as_str(), own.time_scale.as_str()),
            ("60800", "TDB")
        );
        assert_eq!(own.sources, set.sources);
        // A beacon says so, and carries its world-line in its BeaconDef.
        assert_eq!(set.sources[0].kind, SourceDef::KIND_BEACON);
        assert_eq!(set.sources[0].f0_hz_text, "");
        assert_eq!(set.sources[0].pepoch_mjd, "");
        assert_eq!(set.sources[0].beacon.len(), 1);
        assert_eq!(set.sources[4].kind, SourceDef::KIND_PULSAR);
        assert!((set.sources[0].f0_hz - 1e3).abs() < 1e-9);
        // A set with beacons needs its time origin.
        let mut bad = set.clone();
        bad.time_origin_mjd.clear();
        let e = frame_from_set(&bad).unwrap_err().to_string();
        assert!(e.contains("time_origin_mjd"), "{e}");
        // A damaged BeaconDef names the source and what is wrong.
        let mut bad = set.clone();
        bad.sources[1].beacon[0].e = 1.5;
        let e = frame_from_set(&bad).unwrap_err().to_string();
        assert!(e.contains("LUNA-2"), "{e}");
        let mut bad = set.clone();
        bad.sources[0].beacon[0].central_naif_id = 134_340;
        let e = frame_from_set(&bad).unwrap_err().to_string();
        assert!(e.contains("134340"), "{e}");
        // kind and beacon must agree.
        let mut bad = set.clone();
        bad.sources[0].beacon.clear();
        let e = frame_from_set(&bad).unwrap_err().to_string();
        assert!(e.contains("0 elements"), "{e}");
        let mut bad = set.clone();
        bad.sources[0].kind = SourceDef::KIND_PULSAR;
        let e = frame_from_set(&bad).unwrap_err().to_string();
        assert!(e.contains("KIND_PULSAR but beacon"), "{e}");
        let mut bad = set;
        bad.sources[0].kind = 7;
        let e = frame_from_set(&bad).unwrap_err().to_string();
        assert!(e.contains("kind 7"), "{e}");
    }
}
