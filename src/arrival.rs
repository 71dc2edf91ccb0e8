//! A pulse arrival: the one input of the engine, whatever produced it
//! (a receiver, a bag, a `.tim` file or the simulator).

use crate::source::SourceId;
use crate::time::ClockTime;

/// One received pulse.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Arrival {
    /// Which source of the frame sent it.
    pub source: SourceId,
    /// Reception time as read by the receiver's clock.
    pub clock: ClockTime,
    /// The pulse number, when the input has it (tempo2 `-pn`, a beacon that
    /// encodes its count, or the simulator). `None`: the tracker counts.
    pub pulse: Option<i64>,
    /// One-sigma timing uncertainty of `clock`, seconds (> 0).
    pub sigma_s: f64,
}
