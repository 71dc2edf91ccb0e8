//! The Cramér–Rao bound of a windowed fix, from the geometry and the pulse
//! count alone: what no unbiased estimator using the same pulses and the same
//! polynomial motion model can beat. The window solver reaches it; the tests
//! check that it does.

use nalgebra::Matrix4;

use crate::frame::{FrameError, NullFrame, WeightedDual};
use crate::solver::polyfit::uniform_prediction_factor;
use crate::solver::Alignment;
use crate::source::C_M_PER_S;

/// Covariance bound of (ct, x, y, z) in m^2 for `pulses[N]` equally spaced
/// receptions of each source with white timing noise `sigma_t_s[N]`, a
/// degree-`degree` phase polynomial, and the epoch placed by `alignment`.
/// Sources with fewer than degree + 1 pulses are left out.
pub fn window_crb(
    frame: &NullFrame,
    sigma_t_s: &[f64],
    pulses: &[usize],
    degree: usize,
    alignment: Alignment,
) -> Result<Matrix4<f64>, FrameError> {
    let (u0, u1) = match alignment {
        Alignment::Centred => (-1.0, 1.0),
        Alignment::Trailing => (-1.0, 0.0),
    };
    let w: Vec<f64> = (0..frame.len())
        .map(
            |i| match uniform_prediction_factor(pulses[i], degree, u0, u1, 0.0) {
                Some(g) if g > 0.0 => {
                    let sig = C_M_PER_S * sigma_t_s[i];
                    1.0 / (sig * sig * g)
                }
                _ => 0.0,
            },
        )
        .collect();
    Ok(WeightedDual::new(frame, &w)?.unit_covariance())
}

/// RMS 3-D position of a covariance, m.
pub fn rms_position(cov: &Matrix4<f64>) -> f64 {
    (cov[(1, 1)] + cov[(2, 2)] + cov[(3, 3)]).max(0.0).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::source::paper_quartet;

    #[test]
    fn single_pulse_bound_is_pdop_times_range_sigma() {
        let f = NullFrame::new(paper_quartet()).unwrap();
        // Degree 0 with one pulse per source: var factor 1, so the bound is
        // PDOP * c sigma.
        let cov = window_crb(&f, &[1e-9; 4], &[2; 4], 0, Alignment::Centred).unwrap();
        let pdop = f.dops(&[true; 4]).unwrap().pdop;
        let want = pdop * C_M_PER_S * 1e-9 / 2f64.sqrt();
        assert!((rms_position(&cov) - want).abs() / want < 1e-9);
    }

    #[test]
    fn bound_shrinks_as_one_over_root_n() {
        let f = NullFrame::new(paper_quartet()).unwrap();
        let a =
            rms_position(&window_crb(&f, &[1e-6; 4], &[100; 4], 2, Alignment::Centred).unwrap());
        let b =
            rms_position(&window_crb(&f, &[1e-6; 4], &[400; 4], 2, Alignment::Centred).unwrap());
        assert!((a / b - 2.0).abs() < 0.02, "{}", a / b);
        // Trailing is worse than centred (extrapolation to the window's end).
        let t =
            rms_position(&window_crb(&f, &[1e-6; 4], &[100; 4], 2, Alignment::Trailing).unwrap());
        assert!(t > 1.5 * a, "{t} vs {a}");
    }
}
