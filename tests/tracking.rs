//! Pulse counting through the whole engine: no pulse numbers in the input,
//! dropouts and spurious pulses injected, a long gap forcing a cycle slip.
//! A miscount would move the fix by ~c·T (hundreds of km), so every check
//! below would fail by orders of magnitude.

use pulsar_nav::arrival::Arrival;
use pulsar_nav::engine::{Method, NavConfig, OriginMode};
use pulsar_nav::evaluate::{compare, summarize, ErrorStats};
mod common;

use common::sim::run;
use pulsar_nav::pipeline::{self, Output};
use pulsar_nav::sim::faults::FaultConfig;
use pulsar_nav::sim::scenario::{Scenario, Simulation};
use pulsar_nav::solver::{Alignment, Fix};
use pulsar_nav::source::{six_msp_set, SourceId};
use pulsar_nav::time::{ClockDuration, ClockTime};

/// The simulation's arrivals without pulse numbers, with source 3
/// (B1937+21) silent from `from_s` to `to_s` after the first arrival: a gap
/// of thousands of pulses. Returns the arrivals and the gap's bounds.
fn counted_with_gap(
    sim: &Simulation,
    from_s: i64,
    to_s: i64,
) -> (Vec<Arrival>, ClockTime, ClockTime) {
    let t0 = sim.arrivals[0].clock;
    let gap_from = t0 + ClockDuration::from_nanos(from_s * 1_000_000_000);
    let gap_to = t0 + ClockDuration::from_nanos(to_s * 1_000_000_000);
    let arrivals = sim
        .arrivals
        .iter()
        .filter(|a| !(a.source == SourceId(3) && a.clock > gap_from && a.clock < gap_to))
        .map(|a| Arrival { pulse: None, ..*a })
        .collect();
    (arrivals, gap_from, gap_to)
}

/// A real-time (trailing, degree 1) window navigator for counted pulses.
fn trailing_counted(width_s: f64) -> NavConfig {
    NavConfig {
        method: Method::Window {
            width_s,
            degree: 1,
            alignment: Alignment::Trailing,
        },
        fix_interval_s: 1.0,
        origin: OriginMode::FirstReception,
        stale_after_s: 5.0,
        ..NavConfig::default()
    }
}

/// Errors of relative fixes against the truth relative to the first
/// reception event (the origin of counted pulses).
fn relative_stats(sim: &Simulation, fixes: &[Fix]) -> ErrorStats {
    let origin = sim.truth.arrival(0).unwrap().event;
    summarize(&compare(fixes, |t| {
        sim.truth.at_clock(t).ok().map(|s| {
            let mut e = s.event;
            e.ct_m -= origin.ct_m;
            e.pos_m -= origin.pos_m;
            (e, s.vel_m_s)
        })
    }))
}

#[test]
fn counted_pulses_survive_dropouts_and_spurious_pulses() {
    let sim = Scenario::parkes()
        .duration_s(30.0)
        .every_pulse()
        .noise_s(1e-9)
        .faults(FaultConfig {
            dropout_prob: 0.05,
            outlier_prob: 0.0,
            outlier_s: 0.0,
            spurious_rate_hz: 20.0,
        })
        .seed(21)
        .build()
        .unwrap();
    assert!(sim.faults.dropped() > 1000 && sim.faults.spurious() > 400);
    let mut arrivals = sim.arrivals.clone();
    for a in &mut arrivals {
        a.pulse = None;
    }
    let cfg = NavConfig {
        method: Method::Window {
            width_s: 4.0,
            degree: 2,
            alignment: Alignment::Centred,
        },
        fix_interval_s: 1.0,
        origin: OriginMode::FirstReception,
        ..NavConfig::default()
    };
    let (outputs, pipe) = run(&sim, cfg, &arrivals);
    let refused = pipe.counters();
    assert_eq!((refused.unknown_source, refused.bad_value), (0, 0));
    let nav = pipe.navigator().unwrap();
    let rejected: u64 = nav.stats().iter().map(|s| s.rejected).sum();
    let missing: u64 = nav.stats().iter().map(|s| s.missing).sum();
    let slips: u64 = nav.stats().iter().map(|s| s.slips).sum();
    println!(
        "spurious {} rejected {rejected}; dropped {} missing {missing}; slips {slips}",
        sim.faults.spurious(),
        sim.faults.dropped()
    );
    assert_eq!(slips, 0);
    // Every spurious pulse is refused (a spurious pulse within the grid
    // tolerance of a real one could be taken instead of it: allow a few).
    assert!(rejected as f64 >= 0.9 * sim.faults.spurious() as f64);
    // Dropped pulses are counted across, not miscounted.
    let d = sim.faults.dropped() as f64;
    assert!(
        (missing as f64 - d).abs() <= 0.1 * d,
        "missing {missing} vs dropped {d}"
    );
    let fixes = pipeline::fixes(outputs);
    assert!(fixes.len() > 20);
    // Origin of counted pulses: the first reception event.
    let st = relative_stats(&sim, &fixes);
    println!(
        "relative fixes: RMS {:.3} m, own sigma {:.3} m",
        st.rms_3d_m, st.rms_sigma_3d_m
    );
    // Noise-level errors (metres), where one miscount would be ~1e5..1e6 m.
    assert!(
        st.max_3d_m < 20.0 * st.rms_sigma_3d_m.max(1.0),
        "max {} m",
        st.max_3d_m
    );
}

#[test]
fn a_gap_too_long_to_count_is_a_slip_and_the_source_is_reanchored() {
    let sim = Scenario::rest()
        .sources(six_msp_set())
        .duration_s(40.0)
        .noise_s(1e-6)
        .seed(22)
        .build()
        .unwrap();
    // Remove 12 s of B1937+21 (source 3): ~7700 pulses, far too many to
    // count across with 1 µs timing.
    let (arrivals, gap_from, gap_to) = counted_with_gap(&sim, 14, 26);
    let (outputs, pipe) = run(&sim, trailing_counted(2.0), &arrivals);
    let nav = pipe.navigator().unwrap();
    assert_eq!(nav.stats()[3].slips, 1, "{:?}", nav.stats()[3]);
    let fixes = pipeline::fixes(outputs);
    let during: Vec<&Fix> = fixes
        .iter()
        .filter(|f| {
            f.epoch > gap_from + ClockDuration::from_nanos(6_000_000_000) && f.epoch < gap_to
        })
        .collect();
    assert!(!during.is_empty() && during.iter().all(|f| !f.sources[3].used));
    assert!(during.iter().all(|f| f.status.label() == "degraded"));
    let after: Vec<&Fix> = fixes
        .iter()
        .filter(|f| f.epoch > gap_to + ClockDuration::from_nanos(4_000_000_000))
        .collect();
    assert!(after.len() >= 5);
    assert!(
        after.iter().all(|f| f.sources[3].used),
        "source 3 not re-anchored"
    );
    let owned: Vec<Fix> = after.iter().map(|f| (*f).clone()).collect();
    let st = relative_stats(&sim, &owned);
    println!(
        "after re-anchoring: RMS {:.3} m, own sigma {:.3} m",
        st.rms_3d_m, st.rms_sigma_3d_m
    );
    assert!(st.rms_3d_m < 4.0 * st.rms_sigma_3d_m, "{st:?}");
}

#[test]
fn with_only_four_sources_a_slipped_source_is_reanchored_from_the_last_fix() {
    // The paper's quartet: while one source is out there is no fix at all,
    // so the new segment is anchored from the last fix carried forward.
    let sim = Scenario::rest()
        .duration_s(40.0)
        .noise_s(1e-6)
        .seed(23)
        .build()
        .unwrap();
    let (arrivals, _, gap_to) = counted_with_gap(&sim, 14, 26);
    let (outputs, pipe) = run(&sim, trailing_counted(4.0), &arrivals);
    let nav = pipe.navigator().unwrap();
    assert_eq!(nav.stats()[3].slips, 1, "{:?}", nav.stats()[3]);
    let resume = gap_to + ClockDuration::from_nanos(5_000_000_000);
    let after: Vec<Fix> = outputs
        .into_iter()
        .filter_map(|o| match o {
            Output::Fix(f) => (f.epoch > resume).then_some(f),
            Output::NoFix { epoch, reason } => {
                assert!(epoch <= resume, "no fix at {epoch} after the gap: {reason}");
                None
            }
        })
        .collect();
    assert!(after.len() >= 5);
    let st = relative_stats(&sim, &after);
    println!(
        "quartet after re-anchoring: RMS {:.3} m, own sigma {:.3} m",
        st.rms_3d_m, st.rms_sigma_3d_m
    );
    assert!(st.rms_3d_m < 4.0 * st.rms_sigma_3d_m, "{st:?}");
}
