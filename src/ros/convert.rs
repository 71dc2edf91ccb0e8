//! A core [`Fix`] as the node's three output messages.
//!
//! Conventions (documented in docs/ros2.md):
//! * `header.stamp` is the fix's measurement epoch mapped to ROS time (the
//!   caller computes it); `header.frame_id` the frame of the sources.
//! * Position: the event's (x, y, z), m, ICRS axes, frame origin.
//! * Orientation is not measured: the quaternion is the identity and the
//!   three rotational variances are **-1** (the `sensor_msgs/Imu` "not
//!   estimated" convention); cross terms with rotation are 0.
//! * The position covariance is the (x, y, z) block of the fix covariance.
//! * Odometry twist: coordinate velocity dx/dt from the 4-velocity u
//!   (v = c u_xyz / u_t), ICRS axes (the receiver's `child_frame_id` has
//!   unknown orientation, so its axes are taken parallel to ICRS), with the
//!   covariance propagated from the 4-velocity covariance; angular velocity
//!   is not measured (variances -1).

use nalgebra::{Matrix3x4, Matrix4};

use crate::frame::NullFrame;
use crate::msg::{
    ClockReading, CoordinateTime, Header, MsgError, NavFix, Odometry, Point, Pose,
    PoseWithCovariance, PoseWithCovarianceStamped, Quaternion, SourceResidual, Twist,
    TwistWithCovariance, Vector3,
};
use crate::solver::{Fix, FixStatus};
use crate::source::C_M_PER_S;

/// Variance marking a component as not estimated.
pub const NOT_ESTIMATED: f64 = -1.0;

fn cov6(block: &[[f64; 3]; 3]) -> [f64; 36] {
    let mut c = [0.0; 36];
    for i in 0..3 {
        for j in 0..3 {
            c[6 * i + j] = block[i][j];
        }
        c[6 * (i + 3) + (i + 3)] = NOT_ESTIMATED;
    }
    c
}

fn position_block(cov: &Matrix4<f64>) -> [[f64; 3]; 3] {
    let mut b = [[0.0; 3]; 3];
    for (i, row) in b.iter_mut().enumerate() {
        for (j, x) in row.iter_mut().enumerate() {
            *x = cov[(i + 1, j + 1)];
        }
    }
    b
}

fn pose(fix: &Fix) -> PoseWithCovariance {
    PoseWithCovariance {
        pose: Pose {
            position: Point {
                x: fix.event.pos_m.x,
                y: fix.event.pos_m.y,
                z: fix.event.pos_m.z,
            },
            orientation: Quaternion::default(),
        },
        covariance: cov6(&position_block(&fix.covariance)),
    }
}

/// `geometry_msgs/PoseWithCovarianceStamped` of a fix.
pub fn to_pose(fix: &Fix, header: Header) -> PoseWithCovarianceStamped {
    PoseWithCovarianceStamped {
        header,
        pose: pose(fix),
    }
}

/// Covariance of v = c u_xyz / u_t from that of u.
pub fn velocity_covariance(fix: &Fix) -> [[f64; 3]; 3] {
    let u = fix.four_velocity;
    let u0 = u[0];
    let mut j = Matrix3x4::zeros();
    for i in 0..3 {
        j[(i, 0)] = -C_M_PER_S * u[i + 1] / (u0 * u0);
        j[(i, i + 1)] = C_M_PER_S / u0;
    }
    let c = j * fix.velocity_covariance * j.transpose();
    let mut b = [[0.0; 3]; 3];
    for (i, row) in b.iter_mut().enumerate() {
        for (k, x) in row.iter_mut().enumerate() {
            *x = c[(i, k)];
        }
    }
    b
}

/// `nav_msgs/Odometry` of a fix.
pub fn to_odometry(fix: &Fix, header: Header, child_frame_id: &str) -> Odometry {
    Odometry {
        header,
        child_frame_id: child_frame_id.to_string(),
        pose: pose(fix),
        twist: TwistWithCovariance {
            twist: Twist {
                linear: Vector3 {
                    x: fix.velocity_mps.x,
                    y: fix.velocity_mps.y,
                    z: fix.velocity_mps.z,
                },
                angular: Vector3::default(),
            },
            covariance: cov6(&velocity_covariance(fix)),
        },
    }
}

/// `pulsar_nav_msgs/NavFix` of a fix.
pub fn to_navfix(fix: &Fix, frame: &NullFrame, header: Header) -> Result<NavFix, MsgError> {
    let mut covariance = [0.0; 16];
    for i in 0..4 {
        for j in 0..4 {
            covariance[4 * i + j] = fix.covariance[(i, j)];
        }
    }
    let (status, status_reason) = match &fix.status {
        FixStatus::Ok => (NavFix::OK, String::new()),
        FixStatus::Degraded(r) => (NavFix::DEGRADED, r.clone()),
        FixStatus::Invalid(r) => (NavFix::INVALID, r.clone()),
    };
    Ok(NavFix {
        header,
        epoch: ClockReading::from_clock_time(fix.epoch)?,
        t: CoordinateTime::from_seconds_dd(fix.event.t_s())?,
        x: fix.event.pos_m.x,
        y: fix.event.pos_m.y,
        z: fix.event.pos_m.z,
        vx: fix.velocity_mps.x,
        vy: fix.velocity_mps.y,
        vz: fix.velocity_mps.z,
        covariance,
        gdop: fix.dops.gdop,
        pdop: fix.dops.pdop,
        tdop: fix.dops.tdop,
        chi2: fix.chi2,
        dof: fix.dof as u32,
        clock_rate: fix.clock_rate,
        status,
        status_reason,
        sources: fix
            .sources
            .iter()
            .map(|s| SourceResidual {
                source_id: frame.source(s.source).name.clone(),
                used: s.used,
                prefit_residual_m: s.prefit_m.unwrap_or(f64::NAN),
                postfit_residual_m: s.postfit_m,
                normalized_residual: s.normalized,
                pulses_in_window: s.pulses_in_window as u32,
            })
            .collect(),
    })
}

/// RMS of the post-fit residuals of the sources used, m.
pub fn residual_rms_m(fix: &Fix) -> f64 {
    let used: Vec<f64> = fix
        .sources
        .iter()
        .filter(|s| s.used)
        .map(|s| s.postfit_m)
        .collect();
    if used.is_empty() {
        return f64::NAN;
    }
    (used.iter().map(|r| r * r).sum::<f64>() / used.len() as f64).sqrt()
}
