//! A dynamics-aided navigation filter: an extended Kalman filter over the
//! receiver's state (coordinate-time offset, position, velocity, clock rate
//! and drift) whose measurements are individual pulse arrivals, so that it
//! navigates from sparse, one-source-at-a-time observations as a flight
//! XNAV system does (`solver.method: filter`).
//!
//! Time: the filter runs on the receiver clock reading τ (what arrivals and
//! fix epochs carry). The coordinate time at τ is
//! `t = t0 + (τ − τ0) + s_ct / c`, with (τ0, t0) the initial epoch
//! (`filter.initial.clock_s`, `filter.initial.time_s`) kept exact (attoseconds,
//! double-double) and only the small offset `s_ct` in the state. Positions
//! are kept relative to a reference (the central body's ephemeris path for
//! `orbit`, the initial position for `kinematic`), so no f64 of the state
//! ever holds a 1e11–1e16 m term; `earth-site` keeps the geocentre's departure
//! from a two-body ellipse about the Sun ([`kepler_reference`]) and the
//! site, Earth-fixed, apart.
//!
//! Pure core: no I/O. [`ekf::Ekf`] is the estimator, [`run::FilterRun`] the
//! part the [`crate::engine::Navigator`] drives (queue, clock order, fix
//! grid).

pub mod batch;
pub mod bodies;
pub mod config;
pub mod dynamics;
pub mod earth_spin;
pub mod ekf;
pub mod kepler_reference;
pub mod measurement;
pub mod nis;
pub mod output;
pub mod run;
pub mod solver;
pub mod state;

pub use config::{
    CentralBody, FilterConfig, InitialFrom, InitialState, NisConfig, ProcessModel, ProcessNoise,
    WindowStart,
};
pub use ekf::Ekf;
pub use run::{FilterRun, FilterStats, StartState};

use thiserror::Error;

/// Why the filter cannot run or cannot take a measurement.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum FilterError {
    /// A `filter.*` setting is unusable.
    #[error("{name} = {value} is invalid: {why}")]
    Config {
        /// Setting name, e.g. `filter.initial.sigma_time_s`.
        name: &'static str,
        /// Its value, as text.
        value: String,
        /// What it must be.
        why: &'static str,
    },
    /// The orbit model needs an ephemeris and the TDB of coordinate time 0.
    #[error("filter.process_model orbit needs the ephemeris and the TDB of coordinate time 0: use absolute pulse numbers from a SourceSet with time_origin_mjd and a propagation model with an ephemeris (propagation.model sun or planets)")]
    NoEphemeris,
    /// `filter.earth.of_date` without a date.
    #[error("filter.earth.of_date needs the TDB of coordinate time 0 to date the Earth's rotation: use a SourceSet with time_origin_mjd, or give filter.earth.rotation_angle_rad, rotation_rate_rad_s and pole instead")]
    EarthOfDateUndated,
    /// The ephemeris could not answer.
    #[error("filter: {0}")]
    Ephemeris(String),
    /// An arrival without a pulse number.
    #[error("the filter needs absolute pulse numbers (counted from the timing model's epoch); source #{source_index} arrived without one at clock {clock_s} s: give pulse numbers or use another solver.method")]
    NoPulseNumber {
        /// Source index.
        source_index: usize,
        /// Its clock reading, s.
        clock_s: f64,
    },
    /// `filter.initial.from: window_fix` and no OK window fix yet.
    #[error("the filter waits for its initial state from the first OK window fix (filter.initial.from window_fix; solver.window_s {width_s} s, solver.degree {degree}, trailing): {why}")]
    WaitingForWindowFix {
        /// Window width, s.
        width_s: f64,
        /// Its degree.
        degree: usize,
        /// Why there is none yet.
        why: String,
    },
    /// The state or covariance stopped being finite.
    #[error("the filter state is no longer finite at clock {clock_s} s; it was reset to filter.initial.*")]
    NotFinite {
        /// Clock reading, s.
        clock_s: f64,
    },
}

pub(crate) fn config_error(
    name: &'static str,
    value: impl ToString,
    why: &'static str,
) -> FilterError {
    FilterError::Config {
        name,
        value: value.to_string(),
        why,
    }
}
