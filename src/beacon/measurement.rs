//! The beacon measurement model: its phase at a receiver event is the pulse
//! count its clock showed at the emission on the receiver's past light
//! cone, and its gradient is the time-varying null covector, in the
//! frame's units (the row h = λ ∂Φ/∂(ct, x) with λ = c T):
//! h = D (1, n̂), n̂ the unit vector from the receiver towards the beacon at
//! emission and D = (dτ_B/dt)(1 + rate)/(1 − û·v_B/c) the Doppler factor.
//! A beacon at rest far away has D = 1 and a fixed n̂: a pulsar's row.

use std::sync::Arc;

use nalgebra::Vector3;

use super::clock::BeaconClock;
use super::error::BeaconError;
use super::light_time::{self, Emission, MAX_LIGHT_TIME_ITERATIONS};
use super::worldline::{BeaconContext, BoundWorldLine, WorldLineSpec};
use crate::dd::Dd;
use crate::frame::Event;
use crate::source::C_M_PER_S;

/// A configured beacon.
#[derive(Clone, Debug, PartialEq)]
pub struct Beacon {
    /// Its name.
    pub name: String,
    /// What its world-line was made from.
    pub spec: WorldLineSpec,
    /// The bound world-line.
    pub worldline: BoundWorldLine,
    /// Its clock.
    pub clock: BeaconClock,
    /// Ephemeris, time origin, delay bodies.
    pub context: Arc<BeaconContext>,
    /// Newton steps allowed in the light-time solution.
    pub max_light_time_iterations: usize,
}

/// The model's value at one reception event.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BeaconPhase {
    /// Pulse count at emission, cycles.
    pub phase: Dd,
    /// The row h = λ ∇Φ in (ct, x, y, z) (dimensionless).
    pub row: [f64; 4],
    /// Doppler factor D = dΦ/dt_r · T.
    pub doppler: f64,
    /// Unit vector from the receiver towards the beacon at emission.
    pub nhat: Vector3<f64>,
    /// The emission.
    pub emission: Emission,
}

impl Beacon {
    /// Binds and validates a beacon for coordinate times `[t_from, t_to]`
    /// (s since the context's origin): elements, clock, kernel span, and a
    /// light time that converges at the span's ends for a receiver at the
    /// beacon's central body (or the SSB). Every error here is a
    /// configuration error: such a beacon gives no fix.
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        name: impl Into<String>,
        spec: WorldLineSpec,
        clock: BeaconClock,
        context: Arc<BeaconContext>,
        kernels: &[&[u8]],
        t_from: f64,
        t_to: f64,
    ) -> Result<Beacon, BeaconError> {
        let name = name.into();
        clock.validate(&name)?;
        let worldline = BoundWorldLine::bind(&name, &spec, &context, kernels, t_from, t_to)?;
        let b = Beacon {
            name,
            spec,
            worldline,
            clock,
            context,
            max_light_time_iterations: MAX_LIGHT_TIME_ITERATIONS,
        };
        b.probe(t_from, t_to)?;
        Ok(b)
    }

    /// The light time must converge, and the beacon move slower than c/2,
    /// over the configured span (probed at 17 instants).
    fn probe(&self, t_from: f64, t_to: f64) -> Result<(), BeaconError> {
        for j in 0..=16 {
            let t = Dd::from_f64(t_from + (t_to - t_from) * j as f64 / 16.0);
            let st = self.worldline.state(&self.name, &self.context, t)?;
            let v = st.vel_m_s.norm();
            if v.is_nan() || v >= 0.5 * C_M_PER_S {
                return Err(BeaconError::BadParameter {
                    name: self.name.clone(),
                    what: "speed",
                    value: v,
                    why: "must be below c/2 over the run, or the light time cannot converge",
                });
            }
            // A receiver 1000 km off the beacon, towards the SSB.
            let p = st.pos_f64();
            let off = if p.norm() > 0.0 {
                -p.normalize() * 1.0e6
            } else {
                Vector3::x() * 1.0e6
            };
            let rx = Event {
                ct_m: t.add_f64(2.0e-2).mul_f64(C_M_PER_S),
                pos_m: p + off,
            };
            self.phase_at(&rx)?;
        }
        Ok(())
    }

    /// Period in proper time, s.
    pub fn period_s(&self) -> f64 {
        self.clock.period_s
    }

    /// The phase, row and Doppler factor for a reception at `event`.
    pub fn phase_at(&self, event: &Event) -> Result<BeaconPhase, BeaconError> {
        let em = light_time::solve(
            &self.name,
            &self.worldline,
            &self.context,
            event,
            self.max_light_time_iterations,
        )?;
        let (phase, dphi_dt) = self.clock.phase(&self.worldline, &self.context, em.t_s);
        let denom = 1.0 - em.unit.dot(&em.state.vel_m_s) / C_M_PER_S;
        let d = dphi_dt * self.clock.period_s / denom;
        let n = -em.unit;
        Ok(BeaconPhase {
            phase,
            row: [d, d * n.x, d * n.y, d * n.z],
            doppler: d,
            nhat: n,
            emission: em,
        })
    }

    /// A nominal direction (for the frame's rows before linearisation).
    pub fn nominal_direction(&self) -> Result<Vector3<f64>, BeaconError> {
        self.worldline.nominal_direction(&self.name, &self.context)
    }
}

impl Beacon {
    /// A point near the body the beacon orbits or stands on, at coordinate
    /// time `t_s`: 10 m from its centre towards the beacon (the centre
    /// itself is a singular point of the body's Shapiro delay). From the
    /// centre, Gauss–Newton finds the near-body solution, not the mirror
    /// one far out (as GNSS receivers start at the geocentre).
    /// `None` for kernel and inertial world-lines. Where a receiver near
    /// that body may start its iteration.
    pub fn central_point(&self, t_s: Dd) -> Result<Option<Vector3<f64>>, BeaconError> {
        let body = match &self.worldline {
            BoundWorldLine::Kepler(k) => k.central.body,
            BoundWorldLine::Site(_) => crate::ephemeris::Body::Earth,
            _ => return Ok(None),
        };
        let (p, _) = self.context.body_state(&self.name, body, t_s)?;
        let st = self.worldline.state(&self.name, &self.context, t_s)?;
        let (_, towards) = light_time::separation(&p, &st.pos_m);
        let c = Vector3::new(p[0].to_f64(), p[1].to_f64(), p[2].to_f64());
        Ok(Some(c + towards * 10.0))
    }
}
