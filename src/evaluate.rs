//! Accuracy of fixes against a known truth: per-fix errors and the summary
//! statistics the README, the demo and the tests report.

use nalgebra::{Vector3, Vector4};

use crate::frame::Event;
use crate::solver::Fix;
use crate::source::C_M_PER_S;
use crate::time::ClockTime;

/// One fix compared with the truth.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FixError {
    /// The fix epoch.
    pub epoch: ClockTime,
    /// Fix minus truth, (ct, x, y, z), m.
    pub error: Vector4<f64>,
    /// The fix's own 1-sigma of (ct, x, y, z), m.
    pub sigma: Vector4<f64>,
    /// Velocity error, m/s.
    pub velocity_error: Vector3<f64>,
}

/// Summary over many fixes.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct ErrorStats {
    /// Number of fixes.
    pub n: usize,
    /// RMS of the 3-D position error, m.
    pub rms_3d_m: f64,
    /// RMS of the fixes' own 3-D position sigma, m.
    pub rms_sigma_3d_m: f64,
    /// Norm of the mean position error vector, m.
    pub bias_m: f64,
    /// Largest 3-D position error, m.
    pub max_3d_m: f64,
    /// RMS time error, s.
    pub rms_time_s: f64,
    /// RMS 3-D velocity error, m/s.
    pub rms_velocity_mps: f64,
}

/// Compares fixes with `truth(epoch) -> (event, coordinate velocity)`.
pub fn compare<F>(fixes: &[Fix], mut truth: F) -> Vec<FixError>
where
    F: FnMut(ClockTime) -> Option<(Event, Vector3<f64>)>,
{
    fixes
        .iter()
        .filter_map(|f| {
            let (t, v) = truth(f.epoch)?;
            let c = &f.covariance;
            Some(FixError {
                epoch: f.epoch,
                error: f.event.minus(&t),
                sigma: Vector4::new(
                    c[(0, 0)].max(0.0).sqrt(),
                    c[(1, 1)].max(0.0).sqrt(),
                    c[(2, 2)].max(0.0).sqrt(),
                    c[(3, 3)].max(0.0).sqrt(),
                ),
                velocity_error: f.velocity_mps - v,
            })
        })
        .collect()
}

/// Summary statistics of compared fixes.
pub fn summarize(errs: &[FixError]) -> ErrorStats {
    let n = errs.len();
    if n == 0 {
        return ErrorStats::default();
    }
    let nf = n as f64;
    let pos = |e: &Vector4<f64>| Vector3::new(e[1], e[2], e[3]);
    let mean: Vector3<f64> = errs.iter().map(|e| pos(&e.error)).sum::<Vector3<f64>>() / nf;
    ErrorStats {
        n,
        rms_3d_m: (errs
            .iter()
            .map(|e| pos(&e.error).norm_squared())
            .sum::<f64>()
            / nf)
            .sqrt(),
        rms_sigma_3d_m: (errs
            .iter()
            .map(|e| pos(&e.sigma).norm_squared())
            .sum::<f64>()
            / nf)
            .sqrt(),
        bias_m: mean.norm(),
        max_3d_m: errs
            .iter()
            .map(|e| pos(&e.error).norm())
            .fold(0.0, f64::max),
        rms_time_s: (errs.iter().map(|e| e.error[0].powi(2)).sum::<f64>() / nf).sqrt() / C_M_PER_S,
        rms_velocity_mps: (errs
            .iter()
            .map(|e| e.velocity_error.norm_squared())
            .sum::<f64>()
            / nf)
            .sqrt(),
    }
}
