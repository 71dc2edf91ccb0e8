//! The paper's recipe (its eqs. tableXNi and ext11–ext14): fixes at
//! reception events. The sources are ordered from the largest period (the
//! reference "a") to the shortest. Event r_1 is a reception of a and r_5 the
//! next one; every other source has the pair r_k (its first reception after
//! r_1) and r_{k+4} (its first after r_5), about one reference period apart.
//! At r_1 the reference's phase is its integer count (p_1 = 0) and every
//! other source's phase is linear in receiver proper time through its pair,
//! extrapolated back to τ_1 (ext11: q_1 = n_2 − n_1 − (n_6 − n_2) τ_21/τ_62,
//! i.e. X_b1 = n_2 − (n_6 − n_2) τ_21/τ_62); then r_1 = X_N f^N. With more
//! than four sources every other source is treated like b, c and d.

use super::octet_grid::through;
use super::{
    combine_phases, CombineConfig, EstimateError, EventEpoch, Fix, PhaseEstimate, Prior,
    SolveError, Solver, SolverKind, SourceNote,
};
use crate::frame::NullFrame;
use crate::gravity::Propagation;
use crate::time::{ClockDuration, ClockTime};
use crate::tracker::{PulseStore, TrackedPulse};

/// The paper's octet at reception events of the reference source.
#[derive(Clone, Copy, Debug, Default)]
pub struct OctetSolver;

/// The reference's two receptions of one octet.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ReferencePair {
    /// The reference source (index in the frame).
    pub source: usize,
    /// r_1: its first reception at or after the grid epoch.
    pub r1: TrackedPulse,
    /// r_5: its next reception.
    pub r5: TrackedPulse,
}

impl OctetSolver {
    /// The reference: the usable source with the largest period (the first
    /// in frame order on a tie).
    pub fn reference(frame: &NullFrame, usable: &[bool]) -> Option<usize> {
        Self::reference_by(frame, |i| usable[i])
    }

    /// [`OctetSolver::reference`], with whether source `i` is usable
    /// asked of `usable(i)`.
    pub fn reference_by(frame: &NullFrame, usable: impl Fn(usize) -> bool) -> Option<usize> {
        let mut best: Option<(usize, f64)> = None;
        for (i, s) in frame.sources().iter().enumerate() {
            let p = s.period_s();
            if usable(i) && best.is_none_or(|(_, q)| p > q) {
                best = Some((i, p));
            }
        }
        best.map(|(i, _)| i)
    }

    /// The reference receptions r_1 (the first at or after `grid`) and r_5
    /// (the next one), or why they are not there yet.
    pub fn reference_pair(
        frame: &NullFrame,
        histories: &[&PulseStore],
        usable: &[bool],
        grid: ClockTime,
    ) -> Result<ReferencePair, String> {
        Self::find_pair(frame, histories, usable, grid).map_err(|why| match why {
            PairMissing::NoReference => "no usable source to be the reference".to_string(),
            PairMissing::R1(i) => format!(
                "the reference {} has no reception at or after the epoch yet",
                frame.sources()[i].name
            ),
            PairMissing::R5(i) => format!(
                "the reference {} has no reception after r_1 yet (r_5 of the octet)",
                frame.sources()[i].name
            ),
        })
    }

    /// [`OctetSolver::reference_pair`] without the message (the engine asks
    /// at every arrival while it waits for r_5).
    fn find_pair(
        frame: &NullFrame,
        histories: &[&PulseStore],
        usable: &[bool],
        grid: ClockTime,
    ) -> Result<ReferencePair, PairMissing> {
        let source = Self::reference(frame, usable).ok_or(PairMissing::NoReference)?;
        let (r1, r5) = Self::pair_in(histories[source], grid);
        match (r1, r5) {
            (Some(r1), Some(r5)) => Ok(ReferencePair { source, r1, r5 }),
            (None, _) => Err(PairMissing::R1(source)),
            (Some(_), None) => Err(PairMissing::R5(source)),
        }
    }

    /// r_1 and r_5 in the reference's history `h`: its first reception at
    /// or after `grid` and the next one.
    fn pair_in(h: &PulseStore, grid: ClockTime) -> (Option<TrackedPulse>, Option<TrackedPulse>) {
        let j = h.partition_by_clock(|c| c < grid);
        (h.get(j), h.get(j + 1))
    }

    /// The event of grid epoch `grid` when the reference's history is `h`
    /// ([`Solver::event_epoch`] with the reference already chosen, by
    /// [`OctetSolver::reference_by`]).
    pub fn event_in(h: &PulseStore, grid: ClockTime) -> Option<EventEpoch> {
        match Self::pair_in(h, grid) {
            (Some(r1), Some(r5)) => Some(EventEpoch {
                epoch: r1.clock,
                data_until: r5.clock - ClockDuration::from_attos(1),
            }),
            _ => None,
        }
    }
}

/// What of the reference pair is missing (the reference's index).
enum PairMissing {
    NoReference,
    R1(usize),
    R5(usize),
}

/// The reference's row of the octet at r_1: its integer count exactly
/// (p_1 = 0), with variance (σ_1 ν)^2 (ν its rate over r_1..r_5, ≈ 1/T):
/// the clock reading τ_1 itself carries the reception's timing noise.
pub fn at_reception(r1: &TrackedPulse, r5: &TrackedPulse) -> Result<PhaseEstimate, EstimateError> {
    through(r1, r5, r1.clock)
}

/// Another source's phase at τ_1: linear through its first reception after
/// τ_1 and its first after τ_5, extrapolated back to τ_1; its variance comes
/// from those two receptions' sigmas. A source with no reception between
/// τ_1 and τ_5 (sparse or dropped pulses) has one reception for both, and
/// the recipe gives it no phase in this octet.
pub fn through_pair(
    h: &PulseStore,
    t1: ClockTime,
    t5: ClockTime,
) -> Result<PhaseEstimate, EstimateError> {
    let k = h.partition_by_clock(|c| c <= t1);
    let k4 = h.partition_by_clock(|c| c <= t5);
    match (h.get(k), h.get(k4)) {
        (Some(_), Some(_)) if k4 == k => Err(EstimateError::Missing(
            "no reception between r_1 and r_5 of the reference: its pair is one reception".into(),
        )),
        (Some(a), Some(b)) => through(&a, &b, t1),
        (None, _) => Err(EstimateError::Missing(
            "no reception after r_1 of the reference yet".into(),
        )),
        (Some(_), None) => Err(EstimateError::Missing(
            "no reception after r_5 of the reference yet".into(),
        )),
    }
}

impl Solver for OctetSolver {
    fn kind(&self) -> SolverKind {
        SolverKind::Octet
    }

    /// Zero: the data an octet waits for follow from its receptions
    /// ([`Solver::event_epoch`]).
    fn lookahead(&self) -> ClockDuration {
        ClockDuration::ZERO
    }

    fn lookback(&self) -> ClockDuration {
        ClockDuration::ZERO
    }

    /// The fix for grid epoch `grid` is made at r_1, the reference's first
    /// reception at or after it, once every source has a reception at or
    /// after r_5 (so that r_6.. exist): `data_until` is τ_5 less one
    /// attosecond, as the engine waits for data strictly past it.
    fn event_epoch(
        &self,
        frame: &NullFrame,
        histories: &[&PulseStore],
        usable: &[bool],
        grid: ClockTime,
    ) -> Option<EventEpoch> {
        let source = Self::reference(frame, usable)?;
        Self::event_in(histories[source], grid)
    }

    /// `None`: the event is the reference's reception, in the data.
    fn event_at_grid(&self, _: ClockTime) -> Option<EventEpoch> {
        None
    }

    /// A source's phase at one of its own receptions (the reference's row):
    /// the integer count there. The other rows need the reference's
    /// receptions and are made by [`Solver::solve`].
    fn estimate(&self, h: &PulseStore, epoch: ClockTime) -> Result<PhaseEstimate, EstimateError> {
        let j = h.partition_point(|p| p.clock < epoch);
        match (h.get(j), h.get(j + 1)) {
            (Some(r1), Some(r5)) if r1.clock == epoch => at_reception(&r1, &r5),
            (Some(r1), None) if r1.clock == epoch => Err(EstimateError::Missing(
                "no reception after this one yet (for the rate)".into(),
            )),
            _ => Err(EstimateError::Missing(
                "the epoch is not a reception of this source".into(),
            )),
        }
    }

    /// The octet for grid epoch `epoch`: made at r_1 (the reference's first
    /// reception at or after it), so `Fix::epoch` is τ_1.
    #[allow(clippy::too_many_arguments)]
    fn solve(
        &self,
        frame: &NullFrame,
        histories: &[&PulseStore],
        usable: &[bool],
        offsets: &[(f64, f64)],
        absolute: bool,
        epoch: ClockTime,
        prior: Option<&Prior>,
        cfg: &CombineConfig,
        propagation: &Propagation,
    ) -> Result<Fix, SolveError> {
        let n = frame.len();
        let mut ests: Vec<Result<PhaseEstimate, SourceNote>> =
            (0..n).map(|_| Err(SourceNote::NotUsable)).collect();
        let at = match Self::reference_pair(frame, histories, usable, epoch) {
            Ok(pair) => {
                let (t1, t5) = (pair.r1.clock, pair.r5.clock);
                for (i, est) in ests.iter_mut().enumerate().filter(|(i, _)| usable[*i]) {
                    let e = if i == pair.source {
                        at_reception(&pair.r1, &pair.r5)
                    } else {
                        through_pair(histories[i], t1, t5)
                    };
                    *est = e.map_err(SourceNote::NoPhase);
                }
                t1
            }
            Err(why) => {
                for (i, est) in ests.iter_mut().enumerate() {
                    if usable[i] {
                        *est = Err(SourceNote::NoPhase(EstimateError::Missing(why.clone())));
                    }
                }
                epoch
            }
        };
        combine_phases(
            frame,
            ests,
            offsets,
            absolute,
            at,
            prior,
            cfg,
            self.kind(),
            propagation,
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dd::Dd;

    /// A reception at `us` microseconds with pulse count `n` and sigma `s`.
    fn rx(us: i64, n: i64, s: f64) -> TrackedPulse {
        TrackedPulse {
            clock: ClockTime::from_nanos(us * 1000),
            count: n,
            sigma_s: s,
        }
    }

    fn hist(v: &[TrackedPulse]) -> PulseStore {
        v.iter().copied().collect()
    }

    #[test]
    fn the_reference_phase_at_its_reception_is_its_integer_count() {
        // The reference "a": period T = 8 ms, a large absolute count.
        let sigma = 3e-9;
        let t = 8e-3;
        let n1 = 1_234_567_890_i64;
        let h = hist(&[
            rx(992_000, n1 - 1, sigma),
            rx(1_000_000, n1, sigma),
            rx(1_008_000, n1 + 1, sigma),
        ]);
        let e = OctetSolver.estimate(&h, h.get(1).unwrap().clock).unwrap();
        assert_eq!(e.phase, Dd::from_i64(n1), "p_1 = 0 exactly");
        let want = (sigma / t).powi(2);
        assert!((e.var / want - 1.0).abs() < 1e-12, "{} vs {want}", e.var);
        assert!((e.rate * t - 1.0).abs() < 1e-12);
        // Not at one of its receptions: no phase (the other rows of the
        // octet are made from the reference's receptions, in `solve`).
        let between = ClockTime::from_nanos(1_004_000_000);
        assert!(matches!(
            OctetSolver.estimate(&h, between),
            Err(EstimateError::Missing(_))
        ));
    }

    #[test]
    fn another_sources_phase_at_r1_is_the_papers_ext11() {
        // r_1 = 1.000 s and r_5 = 1.008 s: receptions of the reference.
        let (t1, t5) = (1.000, 1.008);
        // Source b, period ~3.1 ms: r_2 (first after r_1) at 1.0013 s,
        // count 500; r_6 (first after r_5) at 1.0106 s, count 503.
        let (s2, s6) = (1e-9, 2e-9);
        let h = hist(&[
            rx(998_200, 499, 1e-9),
            rx(1_001_300, 500, s2),
            rx(1_004_400, 501, 1e-9),
            rx(1_007_500, 502, 1e-9),
            rx(1_010_600, 503, s6),
            rx(1_013_700, 504, 1e-9),
        ]);
        let at = |s: f64| ClockTime::from_seconds_f64(s).unwrap();
        let e = through_pair(&h, at(t1), at(t5)).unwrap();
        // ext11: q_1 = n_2 - n_1 - (n_6 - n_2) tau_21 / tau_62, X_b1 = n_1 + q_1.
        let (n1, n2, n6) = (499.0, 500.0, 503.0);
        let (tau21, tau62) = (1.0013 - t1, 1.0106 - 1.0013);
        let q1 = n2 - n1 - (n6 - n2) * tau21 / tau62;
        let x = e.phase.to_f64();
        assert!((x - (n1 + q1)).abs() < 1e-9, "{x} vs {}", n1 + q1);
        assert!(q1 > 0.0 && q1 < 1.0, "q_1 = {q1} is a fraction");
        // Variance from the two receptions: alpha = -tau21/tau62.
        let alpha = -tau21 / tau62;
        let rate = (n6 - n2) / tau62;
        let want = rate * rate * ((s2 * (1.0 - alpha)).powi(2) + (s6 * alpha).powi(2));
        assert!((e.var / want - 1.0).abs() < 1e-6, "{} vs {want}", e.var);
        assert_eq!(e.pulses, 2);
    }

    #[test]
    fn a_source_with_no_reception_between_r1_and_r5_has_no_phase() {
        let (t1, t5) = (
            ClockTime::from_nanos(1_000_000_000),
            ClockTime::from_nanos(1_008_000_000),
        );
        let gap = hist(&[
            rx(999_000, 10, 1e-9),
            rx(1_009_000, 11, 1e-9),
            rx(1_019_000, 12, 1e-9),
        ]);
        assert!(matches!(
            through_pair(&gap, t1, t5),
            Err(EstimateError::Missing(_))
        ));
        // Not yet received after r_5: no phase either.
        let short = hist(&[rx(999_000, 10, 1e-9), rx(1_004_000, 11, 1e-9)]);
        assert!(through_pair(&short, t1, t5).is_err());
        let both = hist(&[rx(1_004_000, 11, 1e-9), rx(1_009_000, 12, 1e-9)]);
        let e = through_pair(&both, t1, t5).unwrap();
        assert!(
            (e.phase.to_f64() - 10.2).abs() < 1e-9,
            "{}",
            e.phase.to_f64()
        );
    }
}
