//! The emission event: where the receiver's past light cone meets the
//! beacon's world-line, c (t_r − t_e) = |x_r − x_B(t_e)| + c Δ, with Δ the
//! two-point Shapiro delay of the context's bodies (at their positions at
//! reception). Newton on t_e (the derivative is c − û·v_B, û the unit
//! vector from the beacon to the receiver) to below [`LIGHT_TIME_TOLERANCE_S`].

use nalgebra::Vector3;

use super::error::BeaconError;
use super::state::BeaconState;
use super::worldline::{BeaconContext, BoundWorldLine};
use crate::dd::Dd;
use crate::frame::Event;
use crate::gravity::two_point_delay_s;
use crate::source::C_M_PER_S;

/// The light-time iteration stops when its step is below this, s.
pub const LIGHT_TIME_TOLERANCE_S: f64 = 1e-13;

/// Newton steps before the iteration is declared not converged.
pub const MAX_LIGHT_TIME_ITERATIONS: usize = 12;

/// The solved emission.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Emission {
    /// Coordinate time of emission, s since the origin.
    pub t_s: Dd,
    /// The beacon's state there.
    pub state: BeaconState,
    /// Geometric range, m.
    pub range_m: f64,
    /// Unit vector from the beacon to the receiver.
    pub unit: Vector3<f64>,
    /// Shapiro delay, s.
    pub delay_s: f64,
}

/// Distance and unit vector from `from` to `to`, formed in double-double.
pub fn separation(from: &[Dd; 3], to: &[Dd; 3]) -> (Dd, Vector3<f64>) {
    let d = [to[0] - from[0], to[1] - from[1], to[2] - from[2]];
    let r = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
    let rf = r.to_f64();
    (
        r,
        Vector3::new(
            (d[0] / r).to_f64(),
            (d[1] / r).to_f64(),
            (d[2] / r).to_f64(),
        )
        .scale(if rf > 0.0 { 1.0 } else { 0.0 }),
    )
}

/// Solves the emission for a reception at `receiver`, with at most
/// `max_iterations` Newton steps.
pub fn solve(
    name: &str,
    wl: &BoundWorldLine,
    ctx: &BeaconContext,
    receiver: &Event,
    max_iterations: usize,
) -> Result<Emission, BeaconError> {
    let t_r = receiver.t_s();
    let xr = [
        Dd::from_f64(receiver.pos_m.x),
        Dd::from_f64(receiver.pos_m.y),
        Dd::from_f64(receiver.pos_m.z),
    ];
    let mut bodies = Vec::with_capacity(ctx.shapiro.len());
    for &(body, gm) in &ctx.shapiro {
        let (p, _) = ctx.body_state(name, body, t_r)?;
        bodies.push((
            Vector3::new(p[0].to_f64(), p[1].to_f64(), p[2].to_f64()),
            gm,
        ));
    }
    let st = wl.state(name, ctx, t_r)?;
    let (r0, _) = separation(&st.pos_m, &xr);
    let mut t_e = t_r - r0 / Dd::from_f64(C_M_PER_S);
    let mut change = f64::INFINITY;
    for _ in 0..max_iterations {
        let st = wl.state(name, ctx, t_e)?;
        let (range, unit) = separation(&st.pos_m, &xr);
        let rf = range.to_f64();
        if rf.is_nan() || rf <= 1e-3 {
            return Err(BeaconError::ZeroRange {
                name: name.to_string(),
                range_m: rf,
            });
        }
        let pe = st.pos_f64();
        let delay: f64 = bodies
            .iter()
            .map(|(b, gm)| two_point_delay_s(&pe, &receiver.pos_m, b, *gm))
            .sum();
        let g = ((t_r - t_e).mul_f64(C_M_PER_S) - range).to_f64() - C_M_PER_S * delay;
        let dg = -C_M_PER_S + unit.dot(&st.vel_m_s);
        let step = -g / dg;
        if !step.is_finite() {
            break;
        }
        t_e = t_e.add_f64(step);
        change = step.abs();
        if change < LIGHT_TIME_TOLERANCE_S {
            return Ok(Emission {
                t_s: t_e,
                state: st,
                range_m: rf,
                unit,
                delay_s: delay,
            });
        }
    }
    Err(BeaconError::LightTimeNotConverged {
        name: name.to_string(),
        iterations: max_iterations,
        change_s: change,
    })
}
