//! Admission: what may enter the navigator, and a count of everything
//! refused, by typed reason. Front ends report refusals they find at their
//! own boundary (a message that does not decode, a clock reading out of
//! range) through the same counters, so every refusal is counted once.

use thiserror::Error;

use crate::tracker::{RejectReason, SlipReason};

/// Why an arrival did not enter the navigator.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum Refusal {
    /// No null frame yet and the hold-back buffer is full.
    #[error("no null frame yet (no configured sources, no source set received) and {0} arrivals are already held back; send the source set first")]
    NoFrame(usize),
    /// The source is not in the frame (nor excluded).
    #[error("source {name:?} is not in the null frame ({known}); fix the receiver's source_id or the frame's names")]
    UnknownSource {
        /// The name given.
        name: String,
        /// The frame's names, comma-separated.
        known: String,
    },
    /// Sigma negative, NaN or infinite.
    #[error("sigma_s = {0} s; a timing sigma must be positive and finite (0 means unknown: solver.default_sigma_s)")]
    BadSigma(f64),
    /// The clock reading could not be represented.
    #[error("clock reading unusable: {0}")]
    BadClock(String),
    /// The message did not decode.
    #[error("message did not decode: {0}")]
    Undecodable(String),
    /// Older than data already solved.
    #[error(
        "arrival at clock {0:.9} s is older than the data already solved (time going backwards?)"
    )]
    Late(f64),
    /// Too far ahead of every other arrival (`input.max_lead_s`):
    /// quarantined, the schedule does not move.
    #[error("arrival at clock {clock_s:.9} s is {lead_s:.3} s ahead of the newest accepted arrival, beyond input.max_lead_s: quarantined (a clock fault?)")]
    TooFarAhead {
        /// Its clock reading, s.
        clock_s: f64,
        /// How far ahead, s.
        lead_s: f64,
    },
    /// The tracker refused it (duplicate, off the pulse grid, out of order).
    #[error("refused by its source's tracker: {0:?}")]
    Tracker(RejectReason),
}

/// What happened to an admitted arrival.
#[derive(Clone, Debug, PartialEq)]
pub enum Admitted {
    /// Held back until the frame is known.
    Held,
    /// Left out on purpose (`sources.exclude`): not an error.
    Excluded,
    /// Entered its source's tracker.
    Tracked,
    /// Entered, but tracking restarted (counted pulses: re-anchored later).
    Slip(SlipReason),
}

/// Refusals by kind (and slips through a backwards clock).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Counters {
    /// `source_id` not in the frame (nor excluded).
    pub unknown_source: u64,
    /// NaN, infinite or negative sigma; clock reading out of range.
    pub bad_value: u64,
    /// Older than data already solved, out of order for its source, or a
    /// clock that went backwards.
    pub time_backwards: u64,
    /// The same pulse twice.
    pub duplicates: u64,
    /// Between pulses of the predicted grid.
    pub off_grid: u64,
    /// Messages that did not decode.
    pub decode_errors: u64,
    /// Arrivals too far ahead of the others (quarantined).
    pub far_ahead: u64,
    /// Pulse numbers inconsistent with their source's period and the clock
    /// (quarantined).
    pub inconsistent_pulse: u64,
    /// Dropped while no frame was known and the hold-back buffer was full.
    pub no_frame: u64,
}

impl Counters {
    /// Counts one refusal.
    pub fn count(&mut self, r: &Refusal) {
        let c = match r {
            Refusal::NoFrame(_) => &mut self.no_frame,
            Refusal::UnknownSource { .. } => &mut self.unknown_source,
            Refusal::BadSigma(_) | Refusal::BadClock(_) => &mut self.bad_value,
            Refusal::Undecodable(_) => &mut self.decode_errors,
            Refusal::Late(_) | Refusal::Tracker(RejectReason::OutOfOrder(_)) => {
                &mut self.time_backwards
            }
            Refusal::Tracker(RejectReason::Duplicate(_)) => &mut self.duplicates,
            Refusal::Tracker(RejectReason::OffGrid { .. }) => &mut self.off_grid,
            Refusal::Tracker(RejectReason::Inconsistent { .. }) => &mut self.inconsistent_pulse,
            Refusal::TooFarAhead { .. } => &mut self.far_ahead,
        };
        *c += 1;
    }

    /// Sum of all counters.
    pub fn total(&self) -> u64 {
        self.pairs().iter().map(|(_, n)| n).sum()
    }

    /// Field-wise `self - earlier`.
    pub fn since(&self, earlier: &Counters) -> Counters {
        Counters {
            unknown_source: self.unknown_source - earlier.unknown_source,
            bad_value: self.bad_value - earlier.bad_value,
            time_backwards: self.time_backwards - earlier.time_backwards,
            duplicates: self.duplicates - earlier.duplicates,
            off_grid: self.off_grid - earlier.off_grid,
            decode_errors: self.decode_errors - earlier.decode_errors,
            inconsistent_pulse: self.inconsistent_pulse - earlier.inconsistent_pulse,
            far_ahead: self.far_ahead - earlier.far_ahead,
            no_frame: self.no_frame - earlier.no_frame,
        }
    }

    /// (name, count) pairs, in a fixed order (diagnostics keys).
    pub fn pairs(&self) -> [(&'static str, u64); 9] {
        [
            ("unknown_source", self.unknown_source),
            ("bad_value", self.bad_value),
            ("time_backwards", self.time_backwards),
            ("duplicates", self.duplicates),
            ("off_grid", self.off_grid),
            ("decode_errors", self.decode_errors),
            ("inconsistent_pulse", self.inconsistent_pulse),
            ("far_ahead", self.far_ahead),
            ("no_frame", self.no_frame),
        ]
    }
}
