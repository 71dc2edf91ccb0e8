//! The pure, seeded pulse-arrival simulator (no I/O, no clock reads).
//!
//! Physics: flat Minkowski spacetime, ICRS axes, the frame in which the
//! sources are at rest (their pulses are plane waves). Pulse k of source N
//! reaches the receiver at the event r(t) where
//! X_N = (c t + nhat_N · x(t)) / λ_N = k, with λ_N = c / f0_N. The receiver's
//! clock shows its proper time (dτ/dt = sqrt(1 - v²/c²)), distorted by an
//! optional offset, rate error and reading noise. No gravity, no aberration
//! of the sources, no dispersion — unless the scenario has a gravitational
//! delay ([`Scenario::gravity`]): then each pulse arrives later by the Sun's
//! (and the planets') Shapiro delay at the receiver's event, from the
//! embedded DE421 with TDB = the scenario's time origin + t. World-line
//! positions are then read as barycentric (ICRS, origin at the SSB): the
//! Keplerian presets keep their fiction of a Sun at the origin (the real Sun
//! is ~1e9 m from the SSB), which only shapes the path, not the delay.
//!
//! Entry points:
//! - [`Scenario`] presets [`Scenario::rest`], [`Scenario::parkes`],
//!   [`Scenario::helio`], [`Scenario::leo`], [`Scenario::sun_pass`], chainable setters, and
//!   [`Scenario::build`] → [`Simulation`] { `frame`, `arrivals`, `truth`,
//!   `faults` };
//! - [`Truth::at_clock`]: the true event, velocity and 4-velocity for a
//!   clock reading; [`Truth::arrival`] for one arrival;
//! - building blocks: [`WorldLine`] ([`AtRest`], [`Uniform`],
//!   [`KeplerOrbit`], [`Observatory`], [`EarthOrbiter`]), [`ProperTime`],
//!   [`ClockModel`], [`Beam`] (exact reception solver), [`FaultConfig`];
//! - X-ray navigation: [`Schedule`] (one pulsar at a time, one TOA per
//!   dwell), [`DynamicsOrbit`] (truth orbit: J2..J4, drag, Sun, Moon) and
//!   [`xnav`] (the ISS-like case and the SEXTANT-like data set).
//!
//! ```
//! use pulsar_nav::sim::{FaultConfig, Scenario};
//!
//! let sim = Scenario::parkes()
//!     .duration_s(600.0)
//!     .noise_s(1e-6)
//!     .faults(FaultConfig { dropout_prob: 0.01, ..FaultConfig::NONE })
//!     .seed(7)
//!     .build()
//!     .unwrap();
//! assert_eq!(sim.frame.len(), 4);
//! let first = &sim.arrivals[0];
//! let truth = sim.truth.at_clock(first.clock).unwrap();
//! // Parkes moves at ~30 km/s relative to the solar-system barycentre.
//! assert!(truth.vel_m_s.norm() > 29e3);
//! ```

use thiserror::Error;

use crate::ephemeris::EphemerisError;
use crate::frame::FrameError;
use crate::time::TimeError;

pub mod beacons;
pub mod clock;
pub mod dynamics;
pub mod faults;
pub mod kepler;
pub mod near_earth;
pub mod observatory;
pub mod proper_time;
pub mod receptions;
pub mod scenario;
pub mod schedule;
pub mod stream;
pub mod sun_pass;
mod trig;
pub mod truth;
pub mod visibility;
pub mod worldline;
pub mod xnav;

pub use clock::ClockModel;
pub use dynamics::{DynamicsOrbit, TruthForces};
pub use faults::{Fault, FaultConfig, FaultKind, FaultLog};
pub use kepler::{KeplerElements, KeplerOrbit, ReferencePlane, AU_M, GM_EARTH, GM_SUN};
pub use observatory::{EarthOrbiter, EarthRotation, GeodeticSite, Observatory};
pub use proper_time::ProperTime;
pub use receptions::{Beam, Reception};
pub use scenario::{Sampling, Scenario, Simulation};
pub use schedule::{Schedule, ScheduleKind};
pub use truth::{Truth, TruthState};
pub use worldline::{AtRest, State, Uniform, WorldLine};

/// Why a simulation could not be set up or run.
#[derive(Debug, Error, PartialEq)]
pub enum SimError {
    /// A receiver (or orbit) would move at or above the speed of light.
    #[error("speed {speed_m_s} m/s is not below c = 299792458 m/s; a receiver must move slower than light")]
    Superluminal {
        /// The offending speed.
        speed_m_s: f64,
    },
    /// A parameter is out of its domain.
    #[error("{name} = {value}: {why}")]
    BadParameter {
        /// Which parameter.
        name: &'static str,
        /// Its value (or a norm of it).
        value: f64,
        /// What it must be.
        why: &'static str,
    },
    /// A Newton iteration failed.
    #[error("{what} did not converge (last step/residual {residual_s:e} s); the world-line may be discontinuous or its velocity inconsistent with its position")]
    NoConvergence {
        /// Which iteration.
        what: &'static str,
        /// The last step or residual, s.
        residual_s: f64,
    },
    /// A time outside the simulated span was asked for.
    #[error("coordinate time {t_s} s is outside the simulated span [0, {horizon_s}] s; ask within the run or lengthen it")]
    OutOfRange {
        /// The time asked for, s.
        t_s: f64,
        /// The end of the span, s.
        horizon_s: f64,
    },
    /// The run would be too large to hold in memory.
    #[error("about {estimated} receptions would be generated (limit {limit}); shorten the run, use fewer sources or sample every S seconds")]
    TooManyReceptions {
        /// The estimate.
        estimated: u64,
        /// The limit.
        limit: u64,
    },
    /// The sources do not make a null frame.
    #[error("the sources do not form a usable null frame: {0}")]
    Frame(#[from] FrameError),
    /// A clock reading could not be represented.
    #[error("a clock reading could not be represented: {0}")]
    Time(#[from] TimeError),
    /// A streamed run met receptions out of time order.
    #[error("{what}: receptions out of time order; a streamed run needs a clock that never runs backwards (simulate it in memory, under the reception limit)")]
    NotTimeOrdered {
        /// Which source or arrival.
        what: String,
    },
    /// The reader of a streamed run stopped before the end.
    #[error("the streamed run was abandoned by its reader")]
    StreamClosed,
    /// The ephemeris could not give the gravitational delay.
    #[error("the simulated gravitational delay: {0}")]
    Ephemeris(#[from] EphemerisError),
}
