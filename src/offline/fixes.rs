//! Reading a fixes bag back: the `NavFix` messages, the truth (interpolated
//! to any clock reading) and the settings `solve` noted.

use std::collections::BTreeMap;
use std::path::Path;

use nalgebra::Vector3;

use super::{OfflineError, SOLVE_METADATA};
use crate::bag::{BagError, BagReader, KnownMessage};
use crate::frame::Event;
use crate::msg::convert::{nav_fix_event, truth_state};
use crate::msg::{NavFix, SourceSet};
use crate::time::ClockTime;

/// The true world-line as sampled in a bag's `Truth` topic.
#[derive(Clone, Debug, Default)]
pub struct TruthTable {
    samples: Vec<(ClockTime, Event, Vector3<f64>)>,
}

/// Largest gap between truth samples that is interpolated, s (a cubic
/// Hermite over 10 s is good to ~1e-6 m in low Earth orbit).
pub const MAX_TRUTH_GAP_S: f64 = 10.0;

impl TruthTable {
    /// Number of samples.
    pub fn len(&self) -> usize {
        self.samples.len()
    }

    /// No samples.
    pub fn is_empty(&self) -> bool {
        self.samples.is_empty()
    }

    /// Adds a sample (any order; call [`TruthTable::sort`] before lookups).
    pub fn push(&mut self, clock: ClockTime, event: Event, vel: Vector3<f64>) {
        self.samples.push((clock, event, vel));
    }

    /// Sorts the samples by clock reading.
    pub fn sort(&mut self) {
        self.samples.sort_by_key(|s| s.0);
        self.samples.dedup_by_key(|s| s.0);
    }

    /// The true event and velocity at clock reading `t`: the sample itself
    /// when there is one at `t`, else a cubic Hermite interpolation of the
    /// position (tangents from the velocities) and a linear one of the time
    /// and velocity between the neighbouring samples (at most
    /// [`MAX_TRUTH_GAP_S`] apart). `None` outside the samples.
    pub fn at(&self, t: ClockTime) -> Option<(Event, Vector3<f64>)> {
        let i = self.samples.partition_point(|s| s.0 < t);
        if let Some(s) = self.samples.get(i).filter(|s| s.0 == t) {
            return Some((s.1, s.2));
        }
        if i == 0 || i >= self.samples.len() {
            return None;
        }
        let (a, b) = (&self.samples[i - 1], &self.samples[i]);
        let h = (b.0 - a.0).seconds_f64();
        if h > MAX_TRUTH_GAP_S {
            return None;
        }
        let s = (t - a.0).seconds_f64() / h;
        let dct = (b.1.ct_m - a.1.ct_m).to_f64();
        // dt/dtau over the gap, for tangents in clock time.
        let g = dct / crate::source::C_M_PER_S / h;
        let (h00, h10, h01, h11) = (
            2.0 * s.powi(3) - 3.0 * s * s + 1.0,
            s.powi(3) - 2.0 * s * s + s,
            -2.0 * s.powi(3) + 3.0 * s * s,
            s.powi(3) - s * s,
        );
        let pos = a.1.pos_m * h00 + a.2 * (g * h * h10) + b.1.pos_m * h01 + b.2 * (g * h * h11);
        let ev = Event {
            ct_m: a.1.ct_m.add_f64(dct * s),
            pos_m: pos,
        };
        Some((ev, a.2 * (1.0 - s) + b.2 * s))
    }
}

/// What a fixes bag holds.
#[derive(Clone, Debug, Default)]
pub struct FixesBag {
    /// The fixes, in the bag's order.
    pub fixes: Vec<NavFix>,
    /// The truth copied through by `solve` (empty for real data).
    pub truth: TruthTable,
    /// The source set.
    pub source_set: Option<SourceSet>,
    /// The [`SOLVE_METADATA`] record, if any.
    pub settings: BTreeMap<String, String>,
}

impl FixesBag {
    /// Whether the fixes are relative to the first reception, and its clock
    /// reading (from the settings `solve` noted).
    pub fn relative_origin(&self) -> Option<ClockTime> {
        if self.settings.get("origin").map(String::as_str)
            != Some(crate::engine::OriginMode::FirstReception.name())
        {
            return None;
        }
        let text = self.settings.get("first_reception_clock_s")?;
        let d = crate::dd::Dd::parse_decimal(text)?;
        ClockTime::from_seconds_dd(d).ok()
    }

    /// The truth to compare a fix at `t` with, in the fixes' coordinates
    /// (shifted to the first reception for relative fixes).
    pub fn truth_for(&self, t: ClockTime) -> Option<(Event, Vector3<f64>)> {
        let (ev, v) = self.truth.at(t)?;
        match self.relative_origin() {
            None => Some((ev, v)),
            Some(t0) => {
                let (e0, _) = self.truth.at(t0)?;
                Some((
                    Event {
                        ct_m: ev.ct_m - e0.ct_m,
                        pos_m: ev.pos_m - e0.pos_m,
                    },
                    v,
                ))
            }
        }
    }
}

/// Reads the `NavFix`, `Truth` and `SourceSet` messages of a bag (other
/// topics are ignored). A damaged bag is an error.
pub fn read_fixes_bag(path: &Path) -> Result<FixesBag, OfflineError> {
    let r = BagReader::open(path)?;
    let mut out = FixesBag {
        settings: r.metadata(SOLVE_METADATA).unwrap_or_default(),
        ..FixesBag::default()
    };
    let mut messages = r.messages().tolerate_unfinished();
    while let Some(m) = messages.next_ref() {
        match m?.decode_known() {
            Ok(KnownMessage::NavFix(f)) => out.fixes.push(*f),
            Ok(KnownMessage::Truth(t)) => {
                let (c, e, v) = truth_state(&t)?;
                out.truth.push(c, e, v);
            }
            Ok(KnownMessage::SourceSet(s)) => {
                out.source_set.get_or_insert(s);
            }
            Ok(_) | Err(BagError::UnknownSchema { .. }) => {}
            Err(e) => return Err(e.into()),
        }
    }
    out.truth.sort();
    Ok(out)
}

/// Reads only the truth of a bag (e.g. the arrivals bag of a simulation).
pub fn read_truth(path: &Path) -> Result<TruthTable, OfflineError> {
    Ok(read_fixes_bag(path)?.truth)
}

/// The clock reading and event of a fix message.
pub fn fix_event(f: &NavFix) -> Result<(ClockTime, Event), OfflineError> {
    Ok(nav_fix_event(f)?)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dd::Dd;
    use crate::time::AS_PER_S;

    #[test]
    fn hermite_is_exact_for_cubic_motion_and_samples_are_returned_as_is() {
        // x(t) = t^3 along x, clock = coordinate time.
        let c = crate::source::C_M_PER_S;
        let mut tt = TruthTable::default();
        for k in 0..5 {
            let t = k as f64;
            let ev = Event {
                ct_m: Dd::from_f64(c * t),
                pos_m: Vector3::new(t * t * t, 0.0, 1.0),
            };
            tt.push(
                ClockTime::from_attos(k * AS_PER_S),
                ev,
                Vector3::new(3.0 * t * t, 0.0, 0.0),
            );
        }
        tt.sort();
        let (e, _) = tt.at(ClockTime::from_attos(AS_PER_S * 5 / 2)).unwrap();
        assert!((e.pos_m.x - 2.5f64.powi(3)).abs() < 1e-9, "{}", e.pos_m.x);
        assert!((e.t_s().to_f64() - 2.5).abs() < 1e-12);
        let (e, _) = tt.at(ClockTime::from_attos(2 * AS_PER_S)).unwrap();
        assert_eq!(e.pos_m.x, 8.0);
        assert!(tt.at(ClockTime::from_attos(5 * AS_PER_S)).is_none());
        assert!(tt.at(ClockTime::from_attos(-1)).is_none());
    }
}
