//! Why a beacon could not be configured or evaluated.

use thiserror::Error;

use crate::ephemeris::EphemerisError;

/// A beacon that describes no usable world-line, clock or signal path.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum BeaconError {
    /// Keplerian elements that describe no ellipse.
    #[error("beacon {name}: the Keplerian elements describe no orbit: {what}; give 0 <= e < 1 and a semi-major axis a > 0 above the body's surface")]
    NoOrbit {
        /// Beacon name.
        name: String,
        /// What was wrong.
        what: String,
    },
    /// A parameter that is not a finite number in its range.
    #[error("beacon {name}: {what} = {value} is not valid: {why}")]
    BadParameter {
        /// Beacon name.
        name: String,
        /// The parameter.
        what: &'static str,
        /// Its value.
        value: f64,
        /// What it must be.
        why: &'static str,
    },
    /// The world-line leaves the span of its kernel (or of the ephemeris of
    /// its central body) within the interval it is configured for.
    #[error("beacon {name}: its world-line needs TDB {from} .. {to}, but the kernel covers {span}; load a kernel that covers the run or shorten it")]
    OutOfSpan {
        /// Beacon name.
        name: String,
        /// First instant needed.
        from: String,
        /// Last instant needed.
        to: String,
        /// What the kernel covers.
        span: String,
    },
    /// The kernels have no segment for the NAIF id asked for.
    #[error("beacon {name}: no SPK segment for NAIF id {naif_id} in the kernels ({why}); load the mission's kernel or fix the id")]
    NoSegment {
        /// Beacon name.
        name: String,
        /// The id.
        naif_id: i32,
        /// What ANISE said.
        why: String,
    },
    /// A kernel could not be parsed.
    #[error("beacon {name}: the kernel is not a readable SPK file: {why}")]
    BadKernel {
        /// Beacon name.
        name: String,
        /// What was wrong.
        why: String,
    },
    /// The ephemeris could not place a body.
    #[error("beacon {name}: {source}")]
    Ephemeris {
        /// Beacon name.
        name: String,
        /// The ephemeris' error.
        source: EphemerisError,
    },
    /// The light-time iteration did not settle (a world-line moving at
    /// nearly the speed of light, or an inconsistent kernel).
    #[error("beacon {name}: the light-time iteration did not converge to 1 ps in {iterations} iterations (last change {change_s:.3e} s); check the beacon's world-line")]
    LightTimeNotConverged {
        /// Beacon name.
        name: String,
        /// Iterations made.
        iterations: usize,
        /// Last change of the emission time, s.
        change_s: f64,
    },
    /// The receiver is at the beacon (zero range): no direction.
    #[error("beacon {name}: the receiver event is at the beacon itself (range {range_m:.3e} m); no signal direction")]
    ZeroRange {
        /// Beacon name.
        name: String,
        /// The range.
        range_m: f64,
    },
}
