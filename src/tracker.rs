//! Per-source phase tracking: turns a source's arrivals into (clock reading,
//! pulse count) pairs, counting pulses when the input has no pulse numbers,
//! and keeps the sliding history the solvers read.
//!
//! Arrivals are ordered by pulse number *within* a source, never by time
//! across sources: with µs noise, receptions of different sources swap order.
//!
//! A miscounted pulse moves a fix by about c·T (hundreds of km), so a gap the
//! Doppler prediction cannot bridge with confidence is never guessed: it is
//! reported as a cycle slip and the source restarts a new segment whose
//! integer offset is unknown until the engine re-anchors it.
//!
//! A gap the prediction can bridge may still hide a receiver clock step
//! (a leap second, or a step of a whole number of this source's periods):
//! the tracker alone cannot tell, so it remembers every gap it counted
//! across ([`Bridge`]), and the engine restarts the source at one
//! ([`SourceTracker::restart_at_bridge`]) when the other sources show a
//! step there.

use std::collections::VecDeque;

use crate::time::{ClockDuration, ClockTime};

pub mod pulse_store;

pub use pulse_store::PulseStore;

/// One counted pulse.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TrackedPulse {
    /// Reception clock reading.
    pub clock: ClockTime,
    /// Pulse count in this source's continuous numbering.
    pub count: i64,
    /// Timing sigma, s.
    pub sigma_s: f64,
}

/// A gap counted across: the pulses either side of it. Counting assumed
/// the clock ran on through it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Bridge {
    /// The last pulse before the gap.
    pub from: ClockTime,
    /// The first pulse after it.
    pub to: ClockTime,
    /// Pulses counted as missing in it.
    pub missing: i64,
}

/// Settings of the pulse counter.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TrackerConfig {
    /// Largest |Doppler| (v/c plus clock-rate error) assumed before the
    /// observed period has been measured. 2e-4 covers 60 km/s.
    pub max_doppler: f64,
    /// An arrival whose predicted count is further than this from an integer
    /// (cycles) is off the pulse grid: rejected as spurious.
    pub grid_tolerance: f64,
    /// A gap is bridged only when the 1-sigma count prediction error is below
    /// this (cycles); otherwise it is a cycle slip.
    pub max_count_sigma: f64,
    /// This many consecutive off-grid arrivals mean the grid is lost: slip.
    pub max_consecutive_rejects: u32,
    /// Number of most recent pulses used to measure the observed period.
    pub period_fit_pulses: usize,
    /// An arrival is taken as the predicted pulse only within this many
    /// sigma of the count prediction (and within `grid_tolerance`): keeps
    /// spurious pulses from stealing a real pulse's count.
    pub accept_sigmas: f64,
    /// A numbered pulse this many cycles (beyond the prediction's own
    /// uncertainty) off the count predicted from the last accepted pulse is
    /// quarantined; this many consecutive quarantined pulses that agree with
    /// each other are a real re-numbering and restart the source.
    pub renumber_after: u32,
}

impl Default for TrackerConfig {
    fn default() -> Self {
        TrackerConfig {
            max_doppler: 2e-4,
            grid_tolerance: 0.25,
            max_count_sigma: 0.05,
            max_consecutive_rejects: 8,
            period_fit_pulses: 64,
            accept_sigmas: 6.0,
            renumber_after: 4,
        }
    }
}

/// Why an arrival was ignored (the tracker's state is unchanged).
#[derive(Clone, Debug, PartialEq)]
pub enum RejectReason {
    /// The same pulse number was already received.
    Duplicate(i64),
    /// The arrival falls between pulses of the predicted grid.
    OffGrid {
        /// Distance from the nearest integer count, cycles.
        fraction: f64,
    },
    /// A pulse number inconsistent with the time order of this source.
    OutOfOrder(i64),
    /// A pulse number inconsistent with the source's period and the clock:
    /// quarantined, the source's state is unchanged.
    Inconsistent {
        /// The pulse number given.
        got: i64,
        /// The count predicted from the last accepted pulse.
        expected: i64,
    },
}

/// Why tracking restarted.
#[derive(Clone, Debug, PartialEq)]
pub enum SlipReason {
    /// The gap is too long for the period prediction to count it safely.
    GapTooLong {
        /// The gap, s.
        gap_s: f64,
        /// The 1-sigma count uncertainty it would need, cycles.
        count_sigma: f64,
    },
    /// Too many consecutive arrivals off the predicted grid.
    LostGrid,
    /// The clock went backwards for this source by more than a period.
    ClockBackwards {
        /// How far, s.
        by_s: f64,
    },
}

/// What the tracker did with an arrival.
#[derive(Clone, Debug, PartialEq)]
pub enum TrackOutcome {
    /// Counted; `missing` pulses were skipped since the previous one.
    Accepted {
        /// The pulse count assigned.
        count: i64,
        /// Pulses missing between this and the previous accepted pulse.
        missing: i64,
    },
    /// Ignored.
    Rejected(RejectReason),
    /// Tracking restarted at this arrival; the new segment's integer offset
    /// is unknown (counted pulses only).
    Slip(SlipReason),
}

/// The count predicted at `clock` from pulse `from` with period `p` ± `sig_p`
/// (s), and the tolerance (cycles) beyond which a pulse number disagrees: half
/// a cycle plus six sigma of the prediction. `None` when nothing can be
/// predicted (not finite).
fn predicted_count(
    from: &TrackedPulse,
    clock: ClockTime,
    sigma_s: f64,
    p: f64,
    sig_p: f64,
) -> Option<(f64, f64)> {
    let n = (clock - from.clock).seconds_f64() / p;
    let sig = ((from.sigma_s.powi(2) + sigma_s.powi(2)).sqrt() / p).hypot(n * sig_p / p);
    let pred = from.count as f64 + n;
    let tol = 0.5 + 6.0 * sig;
    (pred.is_finite() && tol.is_finite()).then_some((pred, tol))
}

/// Whether pulse number `k` at `clock` lies within half a cycle of the count
/// predicted from `from` with period `p`, with a margin that covers the
/// rounding of this cheap estimate (hardware f64 instead of the exact
/// double-double seconds): then [`predicted_count`]'s test passes whatever
/// the sigmas, as its tolerance is at least half a cycle. `false` means
/// "not sure": the exact test decides.
fn surely_within_half_a_cycle(from: &TrackedPulse, clock: ClockTime, k: i64, p: f64) -> bool {
    const SMALL: i64 = 1 << 36;
    let Ok(attos) = i64::try_from((clock - from.clock).attos()) else {
        return false;
    };
    if !(from.count.unsigned_abs() < SMALL as u64 && k.unsigned_abs() < SMALL as u64) {
        return false;
    }
    // With counts and |n| below 2^36 the estimate (3 roundings) is within
    // 3e-5 cycles of the exact n, and the exact test's own roundings within
    // 1e-5: far inside the 1e-3 margin.
    let n = attos as f64 * 1e-18 / p;
    n.abs() < SMALL as f64 && ((k - from.count) as f64 - n).abs() <= 0.499
}

/// Tracks one source.
#[derive(Clone, Debug)]
pub struct SourceTracker {
    nominal_period_s: f64,
    cfg: TrackerConfig,
    history: PulseStore,
    /// Segment number: bumps at every slip.
    segment: u32,
    /// True when the current segment's counts came from explicit pulse
    /// numbers (absolute) rather than counting.
    explicit: bool,
    /// Whether the current segment's integer offset is known.
    anchored: bool,
    consecutive_rejects: u32,
    /// Numbered pulses quarantined in a row, consistent with each other.
    quarantine: Vec<TrackedPulse>,
    /// Added to every incoming pulse number (see [`SourceTracker::rebase`]).
    bias: i64,
    /// The gaps counted across in the current segment, oldest first; pruned
    /// with the history (each ends at a pulse still in it), so bounded by it.
    bridges: VecDeque<Bridge>,
    /// The observed period (s) of the segment before the current one, as
    /// it was when that segment ended.
    period_at_restart: f64,
}

impl SourceTracker {
    /// A tracker for a source of nominal period `period_s`.
    pub fn new(period_s: f64, cfg: TrackerConfig) -> SourceTracker {
        SourceTracker {
            nominal_period_s: period_s,
            cfg,
            history: PulseStore::new(),
            segment: 0,
            explicit: false,
            anchored: true,
            consecutive_rejects: 0,
            quarantine: Vec::new(),
            bias: 0,
            bridges: VecDeque::new(),
            period_at_restart: period_s,
        }
    }

    /// Starts the next segment number, noting the period observed in the
    /// one that ends.
    fn next_segment(&mut self) {
        self.period_at_restart = self.observed_period().0;
        self.segment += 1;
    }

    /// The observed period (s) of the previous segment when it ended
    /// ([`SourceTracker::observed_period`] just before the restart): what
    /// a restart is measured with, without asking for the period at every
    /// arrival.
    pub fn period_at_restart(&self) -> f64 {
        self.period_at_restart
    }

    /// The counted pulses, sorted by count (and so by time).
    pub fn history(&self) -> &PulseStore {
        &self.history
    }

    /// Segment number (number of slips so far).
    pub fn segment(&self) -> u32 {
        self.segment
    }

    /// True when counts come from explicit pulse numbers.
    pub fn is_explicit(&self) -> bool {
        self.explicit
    }

    /// Whether the current segment's integer count offset is known. Segment 0
    /// of a counted source is anchored by definition (its origin is set by the
    /// engine); later segments are not until [`SourceTracker::shift_counts`].
    pub fn is_anchored(&self) -> bool {
        self.anchored
    }

    /// Adds an integer to every count of the current segment (re-anchoring
    /// after a slip) and marks it anchored.
    pub fn shift_counts(&mut self, by: i64) {
        self.history.add_to_counts(by);
        self.anchored = true;
    }

    /// Renumbers the source by `by` cycles, now and for every pulse number
    /// still to come: the engine moves the integer part of a relative
    /// origin's phase into the counts, so offsets and counts stay small
    /// and exact in f64 whatever the pulse numbers' magnitude.
    pub fn rebase(&mut self, by: i64) {
        self.history.add_to_counts(by);
        for p in self.quarantine.iter_mut() {
            p.count = p.count.saturating_add(by);
        }
        self.bias = self.bias.saturating_add(by);
    }

    /// Drops pulses older than `before`, keeping at least `keep_min`.
    pub fn prune_before(&mut self, before: ClockTime, keep_min: usize) {
        let removable = self.history.len().saturating_sub(keep_min);
        let old = self
            .history
            .iter()
            .take(removable)
            .take_while(|p| p.clock < before)
            .count();
        self.history.truncate_front(old);
        let first = self.history.front().map(|p| p.clock);
        while self
            .bridges
            .front()
            .is_some_and(|b| first.is_none_or(|f| b.to < f))
        {
            self.bridges.pop_front();
        }
    }

    /// The gaps counted across in the current segment, oldest first.
    pub fn bridges(&self) -> &VecDeque<Bridge> {
        &self.bridges
    }

    /// Whether this counted source counted across a gap overlapping
    /// `[lo, hi]`.
    pub fn counted_across(&self, lo: ClockTime, hi: ClockTime) -> bool {
        !self.explicit && self.bridges.iter().any(|b| b.from < hi && b.to > lo)
    }

    /// Restarts the source at the newest gap it counted across that overlaps
    /// `[lo, hi]` (where the other sources show a clock step): the pulses
    /// from that gap on become a new, unanchored segment (their counts kept
    /// relative to each other), the pulses before it are dropped. Returns
    /// the gap, or `None` (nothing changed) when no gap overlaps.
    pub fn restart_at_bridge(&mut self, lo: ClockTime, hi: ClockTime) -> Option<Bridge> {
        let b = *self
            .bridges
            .iter()
            .rev()
            .find(|b| b.from < hi && b.to > lo)?;
        let keep_from = self.history.partition_by_clock(|c| c < b.to);
        self.history.truncate_front(keep_from);
        self.bridges.clear();
        self.quarantine.clear();
        self.consecutive_rejects = 0;
        self.next_segment();
        self.anchored = false;
        Some(b)
    }

    /// The observed period (s) and its 1-sigma uncertainty from the recent
    /// history, or the nominal period with the Doppler bound.
    pub fn observed_period(&self) -> (f64, f64) {
        let n = self.history.len();
        let nominal = (
            self.nominal_period_s,
            self.nominal_period_s * self.cfg.max_doppler,
        );
        if n < 2 {
            return nominal;
        }
        let k = self.cfg.period_fit_pulses.max(2).min(n);
        let (Some(first), Some(last)) = (self.history.get(n - k), self.history.get(n - 1)) else {
            return nominal;
        };
        // i128: explicit pulse numbers may span the whole i64 range.
        let dk = (last.count as i128 - first.count as i128) as f64;
        if dk <= 0.0 {
            return nominal;
        }
        let dt = (last.clock - first.clock).seconds_f64();
        let p = dt / dk;
        // Endpoint slope: sigma from the two end timings (conservative).
        let sig = (first.sigma_s.powi(2) + last.sigma_s.powi(2)).sqrt() / dk;
        // A measured period outside the Doppler bound means a bad pulse got
        // in: fall back on the nominal period rather than trust it.
        if sig >= nominal.1 || (p - self.nominal_period_s).abs() > nominal.1 {
            return nominal;
        }
        (p, sig)
    }

    /// Starts a new segment at `pulse`.
    fn restart(&mut self, clock: ClockTime, count: i64, sigma_s: f64, explicit: bool) {
        self.history.clear();
        self.history.push_back(TrackedPulse {
            clock,
            count,
            sigma_s,
        });
        self.explicit = explicit;
        self.consecutive_rejects = 0;
        self.quarantine.clear();
        self.bridges.clear();
    }

    /// Processes one arrival of this source.
    pub fn push(&mut self, clock: ClockTime, pulse: Option<i64>, sigma_s: f64) -> TrackOutcome {
        let pulse = pulse.map(|k| k.saturating_add(self.bias));
        let Some(last) = self.history.back() else {
            let explicit = pulse.is_some();
            self.restart(clock, pulse.unwrap_or(0), sigma_s, explicit);
            self.anchored = explicit || self.segment == 0;
            return TrackOutcome::Accepted {
                count: pulse.unwrap_or(0),
                missing: 0,
            };
        };
        if let Some(k) = pulse {
            return self.push_explicit(clock, k, sigma_s);
        }
        let dt = (clock - last.clock).seconds_f64();
        let (p, sig_p) = self.observed_period();
        if dt < -0.5 * p {
            // Earlier than the last pulse by more than half a period: the
            // clock or the input order is broken for this source.
            self.next_segment();
            self.anchored = false;
            self.restart(clock, last.count, sigma_s, false);
            return TrackOutcome::Slip(SlipReason::ClockBackwards { by_s: -dt });
        }
        let n_float = dt / p;
        if n_float.is_nan() || n_float >= 1e12 {
            // A jump of over 1e12 periods (or a NaN): nothing to count across.
            self.next_segment();
            self.anchored = false;
            self.restart(clock, last.count, sigma_s, false);
            return TrackOutcome::Slip(SlipReason::GapTooLong {
                gap_s: dt,
                count_sigma: f64::INFINITY,
            });
        }
        let m = n_float.round();
        let frac = (n_float - m).abs();
        let count_sigma =
            ((last.sigma_s.powi(2) + sigma_s.powi(2)).sqrt() / p).hypot(m * sig_p / p);
        let tolerance = self
            .cfg
            .grid_tolerance
            .min(self.cfg.accept_sigmas * count_sigma);
        if m < 1.0 || frac > tolerance {
            self.consecutive_rejects += 1;
            if self.consecutive_rejects >= self.cfg.max_consecutive_rejects {
                self.next_segment();
                self.anchored = false;
                self.restart(
                    clock,
                    last.count.saturating_add(m.max(1.0) as i64),
                    sigma_s,
                    false,
                );
                return TrackOutcome::Slip(SlipReason::LostGrid);
            }
            return TrackOutcome::Rejected(RejectReason::OffGrid {
                fraction: n_float - m,
            });
        }
        let m_i = m as i64;
        if count_sigma > self.cfg.max_count_sigma {
            self.next_segment();
            self.anchored = false;
            self.restart(clock, last.count.saturating_add(m_i), sigma_s, false);
            return TrackOutcome::Slip(SlipReason::GapTooLong {
                gap_s: dt,
                count_sigma,
            });
        }
        self.consecutive_rejects = 0;
        // Saturates (then later pulses are duplicates) rather than wrap
        // when an explicit pulse number near i64::MAX started the count.
        let count = last.count.saturating_add(m_i);
        self.history.push_back(TrackedPulse {
            clock,
            count,
            sigma_s,
        });
        if m_i > 1 {
            self.bridges.push_back(Bridge {
                from: last.clock,
                to: clock,
                missing: m_i - 1,
            });
        }
        TrackOutcome::Accepted {
            count,
            missing: m_i - 1,
        }
    }

    /// Checks a numbered pulse after the newest one against the count the
    /// period predicts: one far off is quarantined (`Some`), unless it
    /// completes a run of `renumber_after` quarantined pulses that agree with
    /// each other, which restarts the source at the new numbering.
    fn quarantined(&mut self, clock: ClockTime, k: i64, sigma_s: f64) -> Option<TrackOutcome> {
        let last = self.history.back()?;
        // The nominal period with the Doppler bound, not the observed one:
        // over long gaps (days between TOAs) the observed period drifts with
        // the receiver's acceleration, and a real pulse must never be lost.
        let nominal = (
            self.nominal_period_s,
            self.nominal_period_s * self.cfg.max_doppler,
        );
        if surely_within_half_a_cycle(&last, clock, k, nominal.0) {
            return None;
        }
        let (pred, tol) = predicted_count(&last, clock, sigma_s, nominal.0, nominal.1)?;
        if (k as f64 - pred).abs() <= tol {
            return None;
        }
        let pulse = TrackedPulse {
            clock,
            count: k,
            sigma_s,
        };
        let agrees = self.quarantine.last().is_some_and(|q| {
            q.count < k
                && predicted_count(q, clock, sigma_s, nominal.0, nominal.1)
                    .is_some_and(|(pr, t)| (k as f64 - pr).abs() <= t)
        });
        if !agrees {
            self.quarantine.clear();
        }
        self.quarantine.push(pulse);
        if self.quarantine.len() as u32 >= self.cfg.renumber_after.max(1) {
            let run = std::mem::take(&mut self.quarantine);
            self.next_segment();
            self.history.clear();
            self.history.extend(run);
            self.anchored = true;
            self.consecutive_rejects = 0;
            return Some(TrackOutcome::Accepted {
                count: k,
                missing: 0,
            });
        }
        Some(TrackOutcome::Rejected(RejectReason::Inconsistent {
            got: k,
            expected: pred.round() as i64,
        }))
    }

    fn push_explicit(&mut self, clock: ClockTime, k: i64, sigma_s: f64) -> TrackOutcome {
        if !self.explicit {
            // Switching from counted to numbered pulses: numbered wins, as a
            // new, anchored segment.
            self.next_segment();
            self.restart(clock, k, sigma_s, true);
            self.anchored = true;
            return TrackOutcome::Accepted {
                count: k,
                missing: 0,
            };
        }
        // Find the insertion point by count (usually the end: no search).
        let pos = match self.history.back() {
            Some(last) if last.count < k => self.history.len(),
            _ => self.history.partition_point(|p| p.count < k),
        };
        let at = self.history.get(pos);
        if at.is_some_and(|p| p.count == k) {
            return TrackOutcome::Rejected(RejectReason::Duplicate(k));
        }
        let before = pos.checked_sub(1).and_then(|i| self.history.get(i));
        let before_ok = before.is_none_or(|p| p.clock < clock);
        let after_ok = at.is_none_or(|p| p.clock > clock);
        if !(before_ok && after_ok) {
            return TrackOutcome::Rejected(RejectReason::OutOfOrder(k));
        }
        if pos == self.history.len() {
            if let Some(r) = self.quarantined(clock, k, sigma_s) {
                return r;
            }
        }
        let missing = match before {
            Some(b) if pos == self.history.len() => k.saturating_sub(b.count).saturating_sub(1),
            _ => 0,
        };
        self.history.insert(
            pos,
            TrackedPulse {
                clock,
                count: k,
                sigma_s,
            },
        );
        self.consecutive_rejects = 0;
        self.quarantine.clear();
        TrackOutcome::Accepted { count: k, missing }
    }
}

/// The pulses of a history whose clock lies in `[from, to]` (a contiguous
/// run of the store, found by binary search).
pub fn pulses_between(h: &PulseStore, from: ClockTime, to: ClockTime) -> pulse_store::Iter<'_> {
    let a = h.partition_by_clock(|c| c < from);
    let b = h.partition_by_clock(|c| c <= to);
    h.range(a..b.max(a))
}

/// The last pulse at or before `t` and the first after it.
pub fn bracket(h: &PulseStore, t: ClockTime) -> (Option<TrackedPulse>, Option<TrackedPulse>) {
    let i = h.partition_by_clock(|c| c <= t);
    (i.checked_sub(1).and_then(|j| h.get(j)), h.get(i))
}

/// A duration helper for configuration.
pub fn seconds(s: f64) -> ClockDuration {
    ClockDuration::from_seconds_f64(s).unwrap_or(ClockDuration::ZERO)
}

#[cfg(test)]
mod tests {
    use super::*;

    const P: f64 = 1.558e-3;

    fn t(s: f64) -> ClockTime {
        ClockTime::from_seconds_f64(s).unwrap()
    }

    /// Found by the pipeline fuzz target once wild pulse numbers spanned
    /// the whole i64 range: counts at both ends of i64 overflowed the
    /// period estimate and the counted path. Now nothing panics, and the
    /// count saturates instead of wrapping to the other end.
    #[test]
    fn pulse_numbers_at_the_ends_of_i64_neither_panic_nor_wrap() {
        let mut tr = SourceTracker::new(P, TrackerConfig::default());
        tr.push(t(0.0), Some(i64::MIN + 1), 1e-9);
        tr.push(t(P), Some(i64::MIN + 2), 1e-9);
        assert_eq!(tr.observed_period().0, P);
        let mut tr = SourceTracker::new(P, TrackerConfig::default());
        tr.push(t(0.0), Some(i64::MAX - 1), 1e-9);
        for k in 1..5 {
            tr.push(t(k as f64 * P), None, 1e-9);
            let _ = tr.observed_period();
        }
        let counts: Vec<i64> = tr.history().iter().map(|p| p.count).collect();
        assert_eq!(counts[..2], [i64::MAX - 1, i64::MAX]);
        assert!(counts.iter().all(|&c| c >= i64::MAX - 1), "{counts:?}");
    }

    #[test]
    fn counts_consecutive_and_gapped_pulses() {
        let mut tr = SourceTracker::new(P, TrackerConfig::default());
        let p_obs = P * (1.0 + 1e-4);
        let mut outcomes = vec![];
        for k in [0i64, 1, 2, 3, 4, 6, 7, 8, 12, 13] {
            outcomes.push(tr.push(t(k as f64 * p_obs), None, 1e-9));
        }
        let counts: Vec<i64> = tr.history().iter().map(|p| p.count).collect();
        assert_eq!(counts, vec![0, 1, 2, 3, 4, 6, 7, 8, 12, 13]);
        assert_eq!(
            outcomes[5],
            TrackOutcome::Accepted {
                count: 6,
                missing: 1
            }
        );
        assert_eq!(
            outcomes[8],
            TrackOutcome::Accepted {
                count: 12,
                missing: 3
            }
        );
    }

    #[test]
    fn long_gap_is_a_slip_not_a_guess() {
        let cfg = TrackerConfig::default();
        let mut tr = SourceTracker::new(P, cfg);
        for k in 0..3 {
            tr.push(t(k as f64 * P), None, 1e-6);
        }
        // 1 µs noise: period known to ~7e-7 s / 2 pulses... a 10 s gap
        // (6400 pulses) cannot be bridged.
        let out = tr.push(t(6400.0 * P), None, 1e-6);
        assert!(
            matches!(out, TrackOutcome::Slip(SlipReason::GapTooLong { .. })),
            "{out:?}"
        );
        assert_eq!(tr.segment(), 1);
        assert!(!tr.is_anchored());
    }

    #[test]
    fn spurious_pulse_is_rejected() {
        let mut tr = SourceTracker::new(P, TrackerConfig::default());
        tr.push(t(0.0), None, 1e-9);
        tr.push(t(P), None, 1e-9);
        let out = tr.push(t(1.5 * P), None, 1e-9);
        assert!(matches!(
            out,
            TrackOutcome::Rejected(RejectReason::OffGrid { .. })
        ));
        let out = tr.push(t(2.0 * P), None, 1e-9);
        assert_eq!(
            out,
            TrackOutcome::Accepted {
                count: 2,
                missing: 0
            }
        );
    }

    #[test]
    fn explicit_numbers_sorted_and_deduplicated() {
        let mut tr = SourceTracker::new(P, TrackerConfig::default());
        tr.push(t(10.0 * P), Some(10), 1e-6);
        tr.push(t(12.0 * P), Some(12), 1e-6);
        // Late arrival of 11 is inserted in order.
        assert!(matches!(
            tr.push(t(11.0 * P), Some(11), 1e-6),
            TrackOutcome::Accepted { count: 11, .. }
        ));
        assert_eq!(
            tr.push(t(12.0 * P), Some(12), 1e-6),
            TrackOutcome::Rejected(RejectReason::Duplicate(12))
        );
        assert_eq!(
            tr.push(t(9.0 * P), Some(13), 1e-6),
            TrackOutcome::Rejected(RejectReason::OutOfOrder(13))
        );
        let counts: Vec<i64> = tr.history().iter().map(|p| p.count).collect();
        assert_eq!(counts, vec![10, 11, 12]);
    }

    #[test]
    fn absurd_inputs_do_not_panic() {
        let mut tr = SourceTracker::new(P, TrackerConfig::default());
        tr.push(t(0.0), None, 1e-9);
        let far = ClockTime::from_attos(i128::MAX / 4);
        assert!(matches!(tr.push(far, None, 1e-9), TrackOutcome::Slip(_)));
        let mut tr = SourceTracker::new(P, TrackerConfig::default());
        tr.push(t(0.0), Some(i64::MIN), 1e-9);
        // A pulse number 2^64 cycles off the period's prediction is
        // quarantined, not taken.
        assert!(matches!(
            tr.push(t(1.0), Some(i64::MAX), 1e-9),
            TrackOutcome::Rejected(RejectReason::Inconsistent { .. })
        ));
    }

    #[test]
    fn a_gap_counted_across_is_remembered_and_can_restart_the_source() {
        let mut tr = SourceTracker::new(P, TrackerConfig::default());
        for k in [0i64, 1, 2, 3, 10, 11, 12] {
            tr.push(t(k as f64 * P), None, 1e-9);
        }
        let gap = Bridge {
            from: t(3.0 * P),
            to: t(10.0 * P),
            missing: 6,
        };
        assert_eq!(tr.bridges().iter().copied().collect::<Vec<_>>(), vec![gap]);
        assert!(tr.counted_across(t(5.0 * P), t(6.0 * P)));
        assert!(!tr.counted_across(t(10.5 * P), t(20.0 * P)));
        // A span after the gap leaves the source alone.
        assert_eq!(tr.restart_at_bridge(t(10.5 * P), t(20.0 * P)), None);
        assert!(tr.is_anchored());
        assert_eq!(tr.history().len(), 7);
        // One overlapping it restarts the source there, unanchored, with
        // the counts after the gap kept.
        assert_eq!(tr.restart_at_bridge(t(5.0 * P), t(6.0 * P)), Some(gap));
        assert!(!tr.is_anchored());
        assert_eq!(tr.segment(), 1);
        let counts: Vec<i64> = tr.history().iter().map(|p| p.count).collect();
        assert_eq!(counts, vec![10, 11, 12]);
        assert!(tr.bridges().is_empty());
    }

    #[test]
    fn bridges_are_pruned_with_the_history() {
        let mut tr = SourceTracker::new(P, TrackerConfig::default());
        for k in [0i64, 2, 3, 5, 6, 7] {
            tr.push(t(k as f64 * P), None, 1e-9);
        }
        assert_eq!(tr.bridges().len(), 2);
        tr.prune_before(t(2.5 * P), 1);
        let left: Vec<_> = tr.bridges().iter().map(|b| b.to).collect();
        assert_eq!(left, vec![t(5.0 * P)]);
    }

    #[test]
    fn bracket_and_range() {
        let mut tr = SourceTracker::new(P, TrackerConfig::default());
        for k in 0..10 {
            tr.push(t(k as f64 * P), Some(k), 1e-9);
        }
        let (a, b) = bracket(tr.history(), t(3.5 * P));
        assert_eq!(a.unwrap().count, 3);
        assert_eq!(b.unwrap().count, 4);
        let n = pulses_between(tr.history(), t(2.0 * P), t(5.0 * P)).count();
        assert_eq!(n, 4);
    }
}
