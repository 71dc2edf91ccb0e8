//! Beyond the paper: per source, a weighted least-squares polynomial of phase
//! versus receiver clock over a sliding window, evaluated at the fix epoch.
//! With white timing noise this is the minimum-variance unbiased estimator of
//! the polynomial motion model, so its covariance is the Cramér–Rao bound.
//!
//! This refits every pulse of the window at each fix (O(window)); the
//! navigator runs [`super::running::RunningWindowSolver`], the same fit from
//! running sums, and this one stays as the reference it is tested against
//! (and for one-off estimates such as the relative origin).

use super::polyfit::PolyFit;
use super::{Alignment, EstimateError, PhaseEstimate, Solver, SolverKind};
use crate::dd::Dd;
use crate::time::{ClockDuration, ClockTime};
use crate::tracker::{pulses_between, PulseStore, TrackedPulse};

/// The sliding-window least-squares solver.
#[derive(Clone, Copy, Debug)]
pub struct WindowSolver {
    /// Full width of the window.
    pub width: ClockDuration,
    /// Polynomial degree of phase versus time.
    pub degree: usize,
    /// Where the epoch sits in the window.
    pub alignment: Alignment,
}

impl WindowSolver {
    /// The window `[from, to]` around an epoch.
    pub fn window(&self, epoch: ClockTime) -> (ClockTime, ClockTime) {
        match self.alignment {
            Alignment::Centred => {
                let half = ClockDuration::from_attos(self.width.attos() / 2);
                (epoch - half, epoch + half)
            }
            Alignment::Trailing => (epoch - self.width, epoch),
        }
    }
}

impl Solver for WindowSolver {
    fn kind(&self) -> SolverKind {
        SolverKind::Window
    }

    fn lookahead(&self) -> ClockDuration {
        match self.alignment {
            Alignment::Centred => ClockDuration::from_attos(self.width.attos() / 2),
            Alignment::Trailing => ClockDuration::ZERO,
        }
    }

    fn lookback(&self) -> ClockDuration {
        match self.alignment {
            Alignment::Centred => ClockDuration::from_attos(self.width.attos() / 2),
            Alignment::Trailing => self.width,
        }
    }

    fn estimate(&self, h: &PulseStore, epoch: ClockTime) -> Result<PhaseEstimate, EstimateError> {
        let (from, to) = self.window(epoch);
        let pts: Vec<TrackedPulse> = pulses_between(h, from, to).collect();
        if pts.len() < self.degree + 2 {
            return Err(EstimateError::Fit(format!(
                "{} pulses in the window, need {} for degree {}",
                pts.len(),
                self.degree + 2,
                self.degree
            )));
        }
        let first = pts[0];
        let last = pts[pts.len() - 1];
        let span = (last.clock - first.clock).seconds_f64();
        if span <= 0.0 {
            return Err(EstimateError::Fit("all pulses at one time".into()));
        }
        // Detrend with the end-to-end rate nu0, in double-double, so that the
        // fitted ordinate is small (the counts themselves reach 1e9).
        // i128: explicit pulse numbers may span the whole i64 range.
        let nu0 = (last.count as i128 - first.count as i128) as f64 / span;
        let scale = match self.alignment {
            Alignment::Centred => 0.5 * self.width.seconds_f64(),
            Alignment::Trailing => self.width.seconds_f64(),
        }
        .max(span * 0.5);
        let mut fit_pts = Vec::with_capacity(pts.len());
        for p in &pts {
            let dt_first = (p.clock - first.clock).seconds_dd();
            let z = (Dd::from_i128(p.count as i128 - first.count as i128) - dt_first.mul_f64(nu0))
                .to_f64();
            let u = (p.clock - epoch).seconds_f64() / scale;
            let sig_cycles = nu0 * p.sigma_s;
            fit_pts.push((u, z, 1.0 / (sig_cycles * sig_cycles)));
        }
        let fit =
            PolyFit::fit(&fit_pts, self.degree).map_err(|e| EstimateError::Fit(e.to_string()))?;
        let trend = (epoch - first.clock).seconds_dd().mul_f64(nu0);
        let phase = (Dd::from_i64(first.count) + trend).add_f64(fit.value(0.0));
        Ok(PhaseEstimate {
            phase,
            var: fit.value_var(0.0),
            rate: nu0 + fit.slope(0.0) / scale,
            rate_var: fit.slope_var(0.0) / (scale * scale),
            pulses: pts.len(),
            fit_chi2: fit.chi2,
            fit_dof: fit.dof,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::solver::Alignment;

    /// Found by the pipeline fuzz target: pulse numbers at both ends of
    /// i64 in one window overflowed the detrending difference. Now the fit
    /// runs (or refuses) without a panic or a wrapped count.
    #[test]
    fn counts_spanning_the_whole_i64_range_do_not_overflow() {
        let s = WindowSolver {
            width: ClockDuration::from_seconds_f64(10.0).unwrap(),
            degree: 1,
            alignment: Alignment::Centred,
        };
        let h: PulseStore = [(0.0, i64::MIN + 1), (1.0, 0), (2.0, i64::MAX - 1)]
            .iter()
            .map(|&(t, count)| TrackedPulse {
                clock: ClockTime::from_seconds_f64(t).unwrap(),
                count,
                sigma_s: 1e-9,
            })
            .collect();
        let e = s.estimate(&h, ClockTime::from_seconds_f64(1.0).unwrap());
        if let Ok(p) = e {
            assert!(p.rate > 0.0, "{p:?}");
        }
    }
}
