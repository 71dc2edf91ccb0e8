//! Artificial beacons on known world-lines (the paper's closing remark: the
//! emitters "could not be in any way fixed into the sky and we would have to
//! know very well their worldlines").
//!
//! A [`Beacon`] is a world-line ([`worldline`]: Keplerian elements about an
//! ephemeris body with two-body + J2 motion, a site on the rotating Earth,
//! an SPK segment, or uniform motion), a clock ticking in the beacon's own
//! proper time ([`clock`]) and the light-time solution ([`light_time`]) that
//! finds where the receiver's past light cone meets that world-line. Its
//! [`measurement`] is the beacon's pulse count at emission as a function of
//! the reception event, and its gradient: the paper's f_N, now a function of
//! the event.
//!
//! Coordinates: the solver's events, (c t, x) with t in TDB seconds since the
//! beacon's time origin and x SSB-centred in ICRS axes (the ephemeris'
//! frame), metres. Pure core: no I/O; kernels come in as bytes.

pub mod clock;
pub mod error;
pub mod kepler;
pub mod light_time;
pub mod measurement;
pub mod site;
pub mod spk;
pub mod state;
pub mod worldline;

pub use clock::BeaconClock;
pub use error::BeaconError;
pub use kepler::{CentralBody, OrbitElements};
pub use light_time::{Emission, LIGHT_TIME_TOLERANCE_S};
pub use measurement::{Beacon, BeaconPhase};
pub use state::BeaconState;
pub use worldline::{BeaconContext, WorldLineSpec};
