//! (par, tim) pairs → the frame's source list and the engine's arrivals.

use thiserror::Error;

use crate::arrival::Arrival;
use crate::source::{Source, SourceId};
use crate::time::ClockTime;

use super::par::{ParError, ParFile};
use super::tim::TimFile;

/// Sources (in par order: `SourceId(i)` is the i-th pair) and their arrivals.
#[derive(Clone, Debug)]
pub struct TimingSet {
    /// The integer MJD E of clock zero: `clock = (MJD - E) × 86400 s`.
    pub epoch_mjd: i64,
    /// One source per pair, in the order given.
    pub sources: Vec<Source>,
    /// All arrivals merged in clock order; within a source in pulse-number
    /// order (see [`arrivals_from_pairs`]).
    pub arrivals: Vec<Arrival>,
}

/// Why the pairs do not make a consistent set of arrivals.
#[derive(Debug, Error, PartialEq)]
pub enum BuildError {
    /// No pairs at all.
    #[error("no (par, tim) pairs were given")]
    Empty,
    /// The `.tim` files count their clocks from different days.
    #[error("{origin} counts its clock from MJD {epoch}, but {first_origin} from MJD {first_epoch}; rebase them first (timing::tim::rebase_to_common_epoch)")]
    EpochMismatch {
        /// The first file.
        first_origin: String,
        /// Its epoch.
        first_epoch: i64,
        /// The file that differs.
        origin: String,
        /// Its epoch.
        epoch: i64,
    },
    /// Two pars name the same source.
    #[error("source {name:?} appears twice ({first_origin} and {origin}); give each pulsar once")]
    DuplicateSource {
        /// The name.
        name: String,
        /// The first par.
        first_origin: String,
        /// The second par.
        origin: String,
    },
    /// Some TOAs of a source have `-pn` and others do not.
    #[error("{origin}: line {line} has no -pn, but line {other_line} has one; give every TOA of a pulsar a pulse number, or none")]
    MixedPulseNumbers {
        /// The tim file.
        origin: String,
        /// A line without -pn.
        line: usize,
        /// A line with -pn.
        other_line: usize,
    },
    /// The same pulse number twice for one source.
    #[error("{origin}: lines {first_line} and {line} both have pulse number {pulse}; each pulse can arrive once")]
    DuplicatePulse {
        /// The tim file.
        origin: String,
        /// The pulse number.
        pulse: i64,
        /// First line.
        first_line: usize,
        /// Second line.
        line: usize,
    },
    /// The par does not make a valid source.
    #[error(transparent)]
    Par(#[from] ParError),
}

/// Turns (par, tim) pairs into the frame's sources and the arrivals.
///
/// * Source ids follow the order of `pairs`.
/// * `sigma_s = error_us × 1e-6`, `pulse = -pn` when present.
/// * Within a source the TOAs are sorted by pulse number when they have one
///   (by clock reading otherwise). They are never sorted by time across
///   sources: the result is a stable k-way merge of the per-source lists by
///   clock reading (ties: lower source id first), so every source keeps its
///   own order even if noise made it non-monotonic in time.
/// * All tim files must share one clock epoch
///   ([`super::tim::rebase_to_common_epoch`]).
pub fn arrivals_from_pairs<'a>(
    pairs: impl IntoIterator<Item = (&'a ParFile, &'a TimFile)>,
) -> Result<TimingSet, BuildError> {
    let pairs: Vec<(&ParFile, &TimFile)> = pairs.into_iter().collect();
    let (_, first_tim) = pairs.first().ok_or(BuildError::Empty)?;
    let epoch_mjd = first_tim.epoch_mjd;
    let mut sources = Vec::with_capacity(pairs.len());
    let mut per_source: Vec<Vec<Arrival>> = Vec::with_capacity(pairs.len());
    for (i, (par, tim)) in pairs.iter().enumerate() {
        if tim.epoch_mjd != epoch_mjd {
            return Err(BuildError::EpochMismatch {
                first_origin: first_tim.origin.clone(),
                first_epoch: epoch_mjd,
                origin: tim.origin.clone(),
                epoch: tim.epoch_mjd,
            });
        }
        if let Some((p, _)) = pairs[..i].iter().find(|(p, _)| p.name == par.name) {
            return Err(BuildError::DuplicateSource {
                name: par.name.clone(),
                first_origin: p.origin.clone(),
                origin: par.origin.clone(),
            });
        }
        sources.push(par.to_source()?);

        let with_pn = tim.toas.iter().find(|t| t.pulse_number.is_some());
        let without_pn = tim.toas.iter().find(|t| t.pulse_number.is_none());
        if let (Some(a), Some(b)) = (without_pn, with_pn) {
            return Err(BuildError::MixedPulseNumbers {
                origin: tim.origin.clone(),
                line: a.line,
                other_line: b.line,
            });
        }
        let mut order: Vec<usize> = (0..tim.toas.len()).collect();
        if with_pn.is_some() {
            order.sort_by_key(|&k| tim.toas[k].pulse_number);
            for w in order.windows(2) {
                let (a, b) = (&tim.toas[w[0]], &tim.toas[w[1]]);
                if a.pulse_number == b.pulse_number {
                    return Err(BuildError::DuplicatePulse {
                        origin: tim.origin.clone(),
                        pulse: a.pulse_number.unwrap_or_default(),
                        first_line: a.line.min(b.line),
                        line: a.line.max(b.line),
                    });
                }
            }
        } else {
            order.sort_by_key(|&k| tim.toas[k].clock);
        }
        per_source.push(
            order
                .into_iter()
                .map(|k| {
                    let t = &tim.toas[k];
                    Arrival {
                        source: SourceId(i),
                        clock: t.clock,
                        pulse: t.pulse_number,
                        sigma_s: t.error_us * 1e-6,
                    }
                })
                .collect(),
        );
    }
    Ok(TimingSet {
        epoch_mjd,
        sources,
        arrivals: merge_by_clock(per_source),
    })
}

/// Stable k-way merge by clock reading; ties go to the lower list index.
fn merge_by_clock(lists: Vec<Vec<Arrival>>) -> Vec<Arrival> {
    let total = lists.iter().map(Vec::len).sum();
    let mut out = Vec::with_capacity(total);
    let mut heads = vec![0usize; lists.len()];
    for _ in 0..total {
        let mut best: Option<(ClockTime, usize)> = None;
        for (i, l) in lists.iter().enumerate() {
            if let Some(a) = l.get(heads[i]) {
                if best.is_none_or(|(c, _)| a.clock < c) {
                    best = Some((a.clock, i));
                }
            }
        }
        let Some((_, i)) = best else { break };
        out.push(lists[i][heads[i]]);
        heads[i] += 1;
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::timing::par::parse_par;
    use crate::timing::tim::parse_tim;

    fn par(name: &str, ra: &str) -> ParFile {
        let text = format!("PSR {name}\nRAJ {ra}\nDECJ +10:00:00\nF0 100.5\nUNITS TDB\n");
        parse_par(&text, &format!("{name}.par")).unwrap()
    }

    #[test]
    fn per_source_pulse_order_then_clock_merge() {
        let pa = par("A", "01:00:00");
        let pb = par("B", "05:00:00");
        // A's lines are out of order in the file; B's has a clock tie with A.
        let ta = parse_tim(
            "FORMAT 1\nA 0 60800.3 1.0 gbt -pn 30\nA 0 60800.1 1.0 gbt -pn 10\nA 0 60800.2 2.0 gbt -pn 20\n",
            "A.tim",
            60800,
        )
        .unwrap();
        let tb = parse_tim(
            "FORMAT 1\nB 0 60800.2 0.5 gbt -pn 7\nB 0 60800.05 0.5 gbt -pn 6\n",
            "B.tim",
            60800,
        )
        .unwrap();
        let set = arrivals_from_pairs([(&pa, &ta), (&pb, &tb)]).unwrap();
        assert_eq!(set.epoch_mjd, 60800);
        assert_eq!(set.sources[0].name, "A");
        assert_eq!(set.sources[1].name, "B");
        let got: Vec<(usize, Option<i64>)> =
            set.arrivals.iter().map(|a| (a.source.0, a.pulse)).collect();
        assert_eq!(
            got,
            [
                (1, Some(6)),
                (0, Some(10)),
                (0, Some(20)),
                (1, Some(7)),
                (0, Some(30))
            ]
        );
        assert_eq!(set.arrivals[2].sigma_s, 2.0e-6);
        assert_eq!(set.arrivals[0].sigma_s, 0.5e-6);
    }

    #[test]
    fn merge_keeps_each_source_order_when_noise_swaps_times() {
        // Pulse 2 reads earlier than pulse 1 (noise): pulse order is kept.
        let pa = par("A", "01:00:00");
        let ta = parse_tim(
            "FORMAT 1\nA 0 60800.2 1 gbt -pn 1\nA 0 60800.1 1 gbt -pn 2\n",
            "A.tim",
            60800,
        )
        .unwrap();
        let set = arrivals_from_pairs([(&pa, &ta)]).unwrap();
        let pulses: Vec<_> = set.arrivals.iter().map(|a| a.pulse).collect();
        assert_eq!(pulses, [Some(1), Some(2)]);
    }

    #[test]
    fn inconsistent_inputs_are_errors() {
        let pa = par("A", "01:00:00");
        let t1 = parse_tim("FORMAT 1\nA 0 60800.2 1 gbt\n", "1.tim", 60800).unwrap();
        let t2 = parse_tim("FORMAT 1\nA 0 60800.2 1 gbt\n", "2.tim", 60000).unwrap();
        let pb = par("B", "02:00:00");
        assert!(matches!(
            arrivals_from_pairs([(&pa, &t1), (&pb, &t2)]),
            Err(BuildError::EpochMismatch { .. })
        ));
        assert!(matches!(
            arrivals_from_pairs([(&pa, &t1), (&pa, &t1)]),
            Err(BuildError::DuplicateSource { .. })
        ));
        let mixed = parse_tim(
            "FORMAT 1\nA 0 60800.2 1 gbt -pn 4\nA 0 60800.3 1 gbt\n",
            "m.tim",
            60800,
        )
        .unwrap();
        assert!(matches!(
            arrivals_from_pairs([(&pa, &mixed)]),
            Err(BuildError::MixedPulseNumbers {
                line: 3,
                other_line: 2,
                ..
            })
        ));
        let dup = parse_tim(
            "FORMAT 1\nA 0 60800.2 1 gbt -pn 4\nA 0 60800.3 1 gbt -pn 4\n",
            "d.tim",
            60800,
        )
        .unwrap();
        let e = arrivals_from_pairs([(&pa, &dup)]).unwrap_err();
        assert!(e.to_string().contains("lines 2 and 3"), "{e}");
        assert_eq!(
            arrivals_from_pairs(std::iter::empty()).unwrap_err(),
            BuildError::Empty
        );
    }
}
