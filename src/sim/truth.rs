//! The ground truth of a simulation: where and when the receiver really was
//! for any clock reading, and for each arrival.
//!
//! A clock reading is mapped through the *noiseless* clock model to the
//! proper time τ, then through t(τ) to the coordinate time, then through
//! the world-line. Reading noise is by construction not recoverable.

use std::sync::Arc;

use nalgebra::{Vector3, Vector4};

use crate::dd::Dd;
use crate::frame::Event;
use crate::time::ClockTime;

use super::clock::{clock_time_of, ClockModel};
use super::proper_time::ProperTime;
use super::worldline::{State, WorldLine};
use super::SimError;

/// The true state of the receiver at one instant.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TruthState {
    /// Coordinate time since the start, s.
    pub t_s: Dd,
    /// Proper time since the start, s.
    pub tau_s: Dd,
    /// The event (ct, x), m (position rounded to f64).
    pub event: Event,
    /// Coordinate velocity, m/s.
    pub vel_m_s: Vector3<f64>,
    /// The 4-velocity u = dr/dτ = γ (c, v), m/s (with respect to proper
    /// time, not to the possibly rate-biased clock).
    pub four_velocity: Vector4<f64>,
    /// The full state (double-double position, acceleration).
    pub state: State,
}

/// Ground truth of a run.
#[derive(Clone, Debug)]
pub struct Truth {
    worldline: Arc<dyn WorldLine>,
    proper: ProperTime,
    clock: ClockModel,
    arrival_t: Vec<Dd>,
}

impl Truth {
    pub(crate) fn new(
        worldline: Arc<dyn WorldLine>,
        proper: ProperTime,
        clock: ClockModel,
        arrival_t: Vec<Dd>,
    ) -> Truth {
        Truth {
            worldline,
            proper,
            clock,
            arrival_t,
        }
    }

    /// The truth at coordinate time `t_s` (within the simulated span).
    pub fn at_t(&self, t_s: Dd) -> Result<TruthState, SimError> {
        let tau_s = self.proper.tau_s(t_s)?;
        let state = self.worldline.state(t_s);
        Ok(TruthState {
            t_s,
            tau_s,
            event: state.event(),
            vel_m_s: state.vel_m_s,
            four_velocity: state.four_velocity(),
            state,
        })
    }

    /// The truth when the receiver's (noiseless) clock reads `reading`.
    pub fn at_clock(&self, reading: ClockTime) -> Result<TruthState, SimError> {
        let tau = self.clock.tau_of_reading(reading);
        let t = self.proper.t_of_tau(tau)?;
        self.at_t(t)
    }

    /// The noiseless clock reading at coordinate time `t_s`.
    pub fn clock_at_t(&self, t_s: Dd) -> Result<ClockTime, SimError> {
        let tau = self.proper.tau_s(t_s)?;
        clock_time_of(self.clock.reading_s(tau))
    }

    /// Coordinate time of arrival `index` (for a spurious pulse: the time
    /// of its noiseless reading).
    pub fn arrival_t_s(&self, index: usize) -> Option<Dd> {
        self.arrival_t.get(index).copied()
    }

    /// The truth at arrival `index`.
    pub fn arrival(&self, index: usize) -> Option<TruthState> {
        self.at_t(self.arrival_t_s(index)?).ok()
    }

    /// The receiver's state relative to the body it orbits or stands on
    /// ([`WorldLine::central_body`]) at coordinate time t: position (m) and
    /// velocity (m/s), ICRS axes. None when the world-line has no central
    /// body.
    pub fn relative_to_central_at_t(&self, t_s: Dd) -> Option<(Vector3<f64>, Vector3<f64>)> {
        let c = self.worldline.central_body(t_s)?;
        let s = self.worldline.state(t_s);
        let pos = Vector3::from_fn(|i, _| (s.pos_m[i] - c.pos_m[i]).to_f64());
        Some((pos, s.vel_m_s - c.vel_m_s))
    }

    /// The receiver's world-line.
    pub fn worldline(&self) -> &dyn WorldLine {
        &*self.worldline
    }

    /// The proper-time table.
    pub fn proper_time(&self) -> &ProperTime {
        &self.proper
    }

    /// The clock model (without its noise).
    pub fn clock_model(&self) -> &ClockModel {
        &self.clock
    }
}
