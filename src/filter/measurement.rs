//! The measurement model of one pulse arrival, the same as the window
//! solver's ([`crate::solver::combine_propagated`]): a pulse numbered k of
//! source N received at event r satisfies ρ_N = h_N · r with
//! ρ_N = λ_N (k + spin-down correction + Δ_N f0) and h_N = (1, n̂_N), Δ_N the
//! gravitational delay at r. The residual is formed exactly as the solvers
//! form theirs (double-double ρ − ct first), so in flat spacetime it agrees
//! with theirs to the last bit at the same event.

use nalgebra::{SMatrix, Vector4};

use super::state::{StateVector, N};
use crate::dd::Dd;
use crate::frame::{Event, NullFrame};
use crate::gravity::Propagation;
use crate::source::{SourceId, C_M_PER_S};
use crate::time::ClockTime;

/// One numbered pulse arrival.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PulseObservation {
    /// The source.
    pub source: SourceId,
    /// Receiver clock reading of the reception.
    pub clock: ClockTime,
    /// Absolute pulse number (from the timing model's epoch).
    pub pulse: i64,
    /// Timing sigma, s.
    pub sigma_s: f64,
}

/// The linear phase of pulse `pulse` of source `id` (the phase the null
/// frame is linear in), as [`crate::solver::combine_phases`] forms it.
pub fn observed_phase(frame: &NullFrame, id: SourceId, pulse: i64) -> Dd {
    let phase = Dd::from_i64(pulse);
    let src = &frame.sources()[id.0];
    phase.add_f64(src.linear_phase_correction(phase.to_f64()))
}

/// Range residual ρ − h·r, m, without losing the ~1e15 m terms (the
/// expression of the solvers' combine step).
pub fn range_residual(frame: &NullFrame, id: SourceId, rho: Dd, r: &Event) -> f64 {
    let h = frame.unit_row(id);
    let spatial = h[1] * r.pos_m.x + h[2] * r.pos_m.y + h[3] * r.pos_m.z;
    (rho - r.ct_m).to_f64() - spatial
}

/// A measurement linearised at the predicted state.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Innovation {
    /// Observed minus predicted range, m.
    pub y_m: f64,
    /// ∂(predicted range)/∂state.
    pub h: StateVector,
    /// Measurement variance, m².
    pub r_m2: f64,
    /// The gravitational delay applied, s.
    pub delay_s: f64,
}

/// The innovation of `obs` at the predicted `event` (with 4-velocity `u`),
/// where the event moves with the state as `j_event` (∂(ct, x)/∂s) says.
pub fn innovation(
    frame: &NullFrame,
    propagation: &Propagation,
    obs: &PulseObservation,
    event: &Event,
    u: &Vector4<f64>,
    j_event: &SMatrix<f64, 4, N>,
) -> Result<Innovation, crate::gravity::PropagationError> {
    let id = obs.source;
    let src = &frame.sources()[id.0];
    let f0 = src.spin.f0_hz.to_f64();
    let mut phase = observed_phase(frame, id, obs.pulse);
    let mut delay_s = 0.0;
    if !propagation.is_flat() {
        let d = propagation.delays(&[src.nhat()], event, u)?;
        delay_s = d[0].0;
        phase = phase.add_f64(delay_s * f0);
    }
    let rho = phase * frame.wavelength(id);
    let y_m = range_residual(frame, id, rho, event);
    // The predicted range is ct + n̂ · x.
    let row = frame.unit_row(id);
    let h: StateVector = j_event.transpose() * Vector4::new(row[0], row[1], row[2], row[3]);
    let sig_m = C_M_PER_S * obs.sigma_s;
    Ok(Innovation {
        y_m,
        h,
        r_m2: sig_m * sig_m,
        delay_s,
    })
}
