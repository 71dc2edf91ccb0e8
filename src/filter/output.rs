//! The filter's state as a [`Fix`]: the event and 4-velocity with their
//! covariance, and the innovations of the arrivals since the previous fix
//! as the per-source residuals.

use nalgebra::{Matrix4, SMatrix};

use super::ekf::{Ekf, Processed};
use super::nis::Verdict;
use super::state::{N, RATE};
use super::FilterError;
use crate::frame::Dops;
use crate::solver::{
    Degradation, EstimateError, Fix, FixStatus, Origin, SolverKind, SourceNote, SourceResidual,
};
use crate::source::{SourceId, C_M_PER_S};

/// The fix at the filter's current clock reading; `since` are the
/// measurements processed since the previous fix, in order.
pub fn fix_of(ekf: &Ekf, since: &[Processed]) -> Result<Fix, FilterError> {
    let k = ekf.kinematics()?;
    let (event, u) = (k.event, k.u);
    let p = ekf.covariance();
    let j = k.jacobian.event;
    let covariance: Matrix4<f64> = j * p * j.transpose();
    let g = u[0] / C_M_PER_S;
    let mut ju = SMatrix::<f64, 4, N>::zeros();
    ju[(0, RATE)] = 1.0;
    ju.fixed_view_mut::<3, N>(1, 0)
        .copy_from(&(k.jacobian.velocity * g));
    let velocity_covariance: Matrix4<f64> = ju * p * ju.transpose();
    let n = ekf.frame().len();
    let mut sources: Vec<SourceResidual> = (0..n)
        .map(|i| SourceResidual {
            source: SourceId(i),
            used: false,
            note: SourceNote::NoPhase(EstimateError::Missing(
                "no arrival since the previous fix (the filter predicts)".into(),
            )),
            prefit_m: None,
            postfit_m: f64::NAN,
            normalized: f64::NAN,
            sigma_m: f64::NAN,
            pulses_in_window: 0,
            fit_chi2: 0.0,
            fit_dof: 0,
            delay_s: 0.0,
        })
        .collect();
    let thr = ekf.gate().threshold();
    let (mut chi2, mut dof) = (0.0, 0usize);
    let mut reasons = Vec::new();
    let mut last_r2 = None;
    for m in since {
        let i = m.obs.source.0;
        let r = &mut sources[i];
        r.pulses_in_window += 1;
        r.fit_chi2 += m.nis;
        r.fit_dof += 1;
        r.prefit_m = Some(m.innovation.y_m);
        r.postfit_m = m.postfit_m;
        r.normalized = m.innovation.y_m / m.s_m2.sqrt();
        r.sigma_m = m.innovation.r_m2.sqrt();
        r.delay_s = m.innovation.delay_s;
        last_r2 = Some(m.innovation.r_m2);
        match m.verdict {
            Verdict::Apply => {
                r.used = true;
                r.note = SourceNote::Used;
                chi2 += m.nis;
                dof += 1;
            }
            Verdict::KeptOut { passes } => {
                r.used = false;
                r.note = SourceNote::RaimExcluded {
                    exclude_after: ekf.config().nis.exclude_after,
                    passes,
                    readmit_after: ekf.config().nis.readmit_after,
                };
            }
            Verdict::Rejected | Verdict::Diverged => {
                r.used = false;
                r.note = SourceNote::FitExcluded {
                    chi2: m.nis,
                    threshold: thr,
                    dof: 1,
                };
                reasons.push(Degradation::FitExcluded(SourceId(i)));
            }
        }
        if m.verdict == Verdict::Diverged {
            reasons.push(Degradation::Chi2 {
                chi2: m.nis,
                threshold: thr,
                dof: 1,
            });
        }
    }
    // The filter has no geometry of its own at one epoch: the DOPs are its
    // event covariance in units of the latest measurement variance.
    let r2 = last_r2.unwrap_or((C_M_PER_S * 1e-6).powi(2));
    let q = covariance / r2;
    let dops = Dops {
        gdop: q.trace().max(0.0).sqrt(),
        pdop: (q[(1, 1)] + q[(2, 2)] + q[(3, 3)]).max(0.0).sqrt(),
        tdop: q[(0, 0)].max(0.0).sqrt(),
        q,
    };
    let speed_norm2 = u[0] * u[0] - u[1] * u[1] - u[2] * u[2] - u[3] * u[3];
    Ok(Fix {
        epoch: ekf.clock(),
        event,
        four_velocity: u,
        velocity_mps: nalgebra::Vector3::new(u[1], u[2], u[3]) * (C_M_PER_S / u[0]),
        clock_rate: speed_norm2.max(0.0).sqrt() / C_M_PER_S - 1.0,
        covariance,
        velocity_covariance,
        dops,
        sources,
        chi2,
        dof,
        status: if reasons.is_empty() {
            FixStatus::Ok
        } else {
            FixStatus::Degraded(reasons)
        },
        method: SolverKind::Filter,
        origin: Origin::Absolute,
    })
}
