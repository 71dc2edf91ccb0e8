//! Engine-side robustness (issue 9, part 1): a bad pulse number, a source
//! acquired late, far-future arrivals and a too-fine fix grid, each driven
//! through the [`Pipeline`] from the simulator and checked against its truth.

mod common;

use common::sim::{run, trailing_window};
use pulsar_nav::arrival::Arrival;
use pulsar_nav::engine::{Method, NavConfig, OriginMode};
use pulsar_nav::evaluate::{compare, summarize, ErrorStats};
use pulsar_nav::pipeline::{self, Output};
use pulsar_nav::sim::scenario::{Scenario, Simulation};
use pulsar_nav::solver::{Fix, FixStatus};
use pulsar_nav::source::SourceId;
use pulsar_nav::time::{ClockDuration, ClockTime};
use pulsar_nav::tracker::{RejectReason, SourceTracker, TrackOutcome, TrackerConfig};

fn absolute_stats(sim: &Simulation, fixes: &[Fix]) -> ErrorStats {
    summarize(&compare(fixes, |t| {
        sim.truth.at_clock(t).ok().map(|s| (s.event, s.vel_m_s))
    }))
}

fn secs(s: f64) -> ClockDuration {
    ClockDuration::from_seconds_f64(s).unwrap()
}

/// The paper's quartet at rest, 1 ns, one pulse per source every 10 ms.
fn rest(duration_s: f64) -> Simulation {
    Scenario::rest()
        .every_s(0.01)
        .duration_s(duration_s)
        .seed(91)
        .build()
        .unwrap()
}

#[test]
fn one_pulse_number_far_off_is_quarantined_and_its_source_lives_on() {
    let sim = rest(30.0);
    let cfg = trailing_window(2.0, 1, 0.5, OriginMode::Auto);
    let (clean, _) = run(&sim, cfg.clone(), &sim.arrivals);
    let clean = pipeline::fixes(clean);
    let mut bad = sim.arrivals.clone();
    let t0 = bad[0].clock;
    let k = bad
        .iter()
        .position(|a| a.source == SourceId(1) && a.clock > t0 + secs(10.0))
        .unwrap();
    bad[k].pulse = Some(bad[k].pulse.unwrap() + 1_000_000);
    let (out, pipe) = run(&sim, cfg, &bad);
    let c = pipe.counters();
    assert_eq!(c.inconsistent_pulse, 1, "{c:?}");
    assert_eq!(c.time_backwards, 0, "{c:?}");
    let fixes = pipeline::fixes(out);
    // Every fix of the clean run is still made, with all four sources and
    // at the noise level (a 1e6-cycle error would be ~1e8 m).
    assert_eq!(fixes.len(), clean.len());
    assert!(fixes.len() > 50);
    assert!(fixes.iter().all(|f| f.n_used() == 4));
    let st = absolute_stats(&sim, &fixes);
    let st_clean = absolute_stats(&sim, &clean);
    assert!(
        st.max_3d_m < 1.5 * st_clean.max_3d_m + 1.0,
        "{st:?} vs {st_clean:?}"
    );
    assert!(fixes.iter().all(|f| f.status == FixStatus::Ok));
}

#[test]
fn a_run_of_consistent_new_pulse_numbers_is_a_renumbering() {
    let cfg = TrackerConfig::default();
    let p = 0.01;
    let mut t = SourceTracker::new(p, cfg);
    let at = |k: i64| ClockTime::from_seconds_f64(k as f64 * p).unwrap();
    for k in 0..10 {
        assert!(matches!(
            t.push(at(k), Some(k), 1e-9),
            TrackOutcome::Accepted { .. }
        ));
    }
    // From pulse 10 on, the numbering is shifted by 5000.
    for k in 10..13 {
        assert_eq!(
            t.push(at(k), Some(k + 5000), 1e-9),
            TrackOutcome::Rejected(RejectReason::Inconsistent {
                got: k + 5000,
                expected: k,
            })
        );
        assert_eq!(t.history().back().unwrap().count, 9, "state moved");
    }
    let seg = t.segment();
    assert!(matches!(
        t.push(at(13), Some(5013), 1e-9),
        TrackOutcome::Accepted { count: 5013, .. }
    ));
    assert_eq!(t.segment(), seg + 1);
    assert_eq!(t.history().len(), cfg.renumber_after as usize);
    // A single consistent pulse in between resets the run.
    let mut t = SourceTracker::new(p, cfg);
    for k in 0..10 {
        t.push(at(k), Some(k), 1e-9);
    }
    for k in 10..20 {
        let pulse = if k % 3 == 0 { k } else { k + 5000 };
        let out = t.push(at(k), Some(pulse), 1e-9);
        assert_eq!(
            matches!(out, TrackOutcome::Accepted { .. }),
            k % 3 == 0,
            "{k}: {out:?}"
        );
    }
}

#[test]
fn a_source_acquired_late_is_used_in_auto_mode() {
    let sim = Scenario::leo()
        .duration_s(80.0)
        .noise_s(1e-9)
        .seed(92)
        .build()
        .unwrap();
    let t0 = sim.arrivals[0].clock;
    let late = SourceId(5);
    let arrivals: Vec<Arrival> = sim
        .arrivals
        .iter()
        .filter(|a| !(a.source == late && a.clock < t0 + secs(30.0)))
        .copied()
        .collect();
    let (out, pipe) = run(&sim, NavConfig::default(), &arrivals);
    let nav = pipe.navigator().unwrap();
    assert_eq!(nav.is_absolute(), Some(true));
    let fixes = pipeline::fixes(out);
    // Fixes from the first full window on (10 s), with five sources until
    // the late one has a window of its own, then with all six.
    let before: Vec<&Fix> = fixes.iter().filter(|f| f.epoch < t0 + secs(30.0)).collect();
    assert!(before.len() >= 15, "{}", before.len());
    assert!(before.iter().all(|f| f.n_used() == 5));
    let after: Vec<&Fix> = fixes.iter().filter(|f| f.epoch > t0 + secs(42.0)).collect();
    assert!(after.len() >= 30, "{}", after.len());
    assert!(after.iter().all(|f| f.n_used() == 6));
    let st = absolute_stats(&sim, &fixes);
    assert!(st.max_3d_m < 10.0 * st.rms_sigma_3d_m.max(0.01), "{st:?}");
    // Histories are pruned: about one window of one pulse per second.
    for t in nav.trackers() {
        assert!(t.history().len() <= 80, "{}", t.history().len());
    }
}

fn one_far_ahead(lead_s: f64) {
    let sim = rest(20.0);
    let cfg = trailing_window(2.0, 1, 0.5, OriginMode::Auto);
    let (clean, _) = run(&sim, cfg.clone(), &sim.arrivals);
    let clean = pipeline::fixes(clean);
    let mut bad = sim.arrivals.clone();
    let t0 = bad[0].clock;
    let k = bad.partition_point(|a| a.clock < t0 + secs(8.0));
    let mut a = bad[k];
    a.clock = ClockTime::from_seconds_f64(lead_s).unwrap();
    a.pulse = None;
    bad.insert(k, a);
    let (out, pipe) = run(&sim, cfg, &bad);
    assert_eq!(pipe.counters().far_ahead, 1, "{:?}", pipe.counters());
    assert_eq!(pipe.counters().total(), 1, "{:?}", pipe.counters());
    // Nothing else changes: the same fixes, one attempt per grid epoch.
    assert_eq!(out.len(), clean.len());
    let fixes = pipeline::fixes(out);
    assert_eq!(fixes.len(), clean.len());
    for (f, g) in fixes.iter().zip(&clean) {
        assert_eq!(f.epoch, g.epoch);
        assert_eq!(f.event.pos_m, g.event.pos_m);
    }
}

#[test]
fn an_arrival_1e5_s_ahead_is_quarantined() {
    one_far_ahead(1e5);
}

#[test]
fn an_arrival_at_1e15_s_is_quarantined() {
    one_far_ahead(1e15);
}

#[test]
fn data_that_really_jump_ahead_are_taken_after_four_sources_agree() {
    // Counted pulses: the recording resumes ~1e5 s later on every source.
    // At rest each source's pulses then come a whole number of its periods
    // later (shifting every reading by 1e5 s instead would be a clock step
    // of 1e5 s: see tests/clock_step.rs).
    let sim = rest(20.0);
    let t0 = sim.arrivals[0].clock;
    let mut arrivals: Vec<Arrival> = sim
        .arrivals
        .iter()
        .map(|a| Arrival { pulse: None, ..*a })
        .collect();
    for a in arrivals.iter_mut() {
        if a.clock > t0 + secs(10.0) {
            let p = sim.frame.source(a.source).period_s();
            a.clock += secs((1e5 / p).round() * p);
        }
    }
    let cfg = trailing_window(2.0, 1, 0.5, OriginMode::FirstReception);
    let (out, pipe) = run(&sim, cfg, &arrivals);
    let c = pipe.counters();
    // Quarantined until four distinct sources agree (a few arrivals).
    assert!((3..=12).contains(&c.far_ahead), "{c:?}");
    // Bounded work: no attempt for the 2e5 empty grid epochs.
    assert!(out.len() < 100, "{}", out.len());
    let resumed: Vec<Fix> = pipeline::fixes(out)
        .into_iter()
        .filter(|f| f.epoch > t0 + secs(1e5 + 10.0))
        .collect();
    assert!(
        resumed.len() >= 10,
        "{} fixes after the jump",
        resumed.len()
    );
    // At rest at the first reception's place: each within 5 sigma of it.
    let origin = sim.truth.arrival(0).unwrap().event.pos_m;
    for f in &resumed {
        let truth = sim.truth.at_clock(t0).unwrap().event.pos_m - origin;
        let e = (f.event.pos_m - truth).norm();
        assert!(e < 5.0 * f.position_sigma().norm() + 1.0, "{e} m");
    }
}

#[test]
fn relative_fixes_do_not_depend_on_the_pulse_numbers_magnitude() {
    // Noise-free: any difference is arithmetic, not noise.
    let sim = Scenario::rest()
        .every_s(0.01)
        .duration_s(20.0)
        .noise_s(0.0)
        .seed(94)
        .build()
        .unwrap();
    let cfg = NavConfig {
        method: Method::Octet,
        origin: OriginMode::FirstReception,
        ..NavConfig::default()
    };
    let fixes = |offset: i64| {
        let arrivals: Vec<Arrival> = sim
            .arrivals
            .iter()
            .map(|a| Arrival {
                pulse: a.pulse.map(|k| k + offset),
                ..*a
            })
            .collect();
        let (out, pipe) = run(&sim, cfg.clone(), &arrivals);
        assert_eq!(pipe.counters().total(), 0, "{:?}", pipe.counters());
        pipeline::fixes(out)
    };
    let small = fixes(0);
    let large = fixes(10_000_000_000);
    assert!(small.len() > 10, "{}", small.len());
    assert_eq!(small.len(), large.len());
    let worst = small
        .iter()
        .zip(&large)
        .map(|(a, b)| (a.event.pos_m - b.event.pos_m).norm())
        .fold(0.0, f64::max);
    assert!(worst < 1e-3, "relative fixes differ by {worst} m");
}

#[test]
fn a_microsecond_fix_interval_gives_at_most_one_output_per_arrival() {
    // On main every microsecond of the grid was attempted: 3e6 attempts
    // for these 3 s (725 MB in 60 s through `solve`).
    let sim = Scenario::rest()
        .duration_s(3.0)
        .noise_s(1e-9)
        .seed(95)
        .build()
        .unwrap();
    let mut clocks: Vec<ClockTime> = sim.arrivals.iter().map(|a| a.clock).collect();
    clocks.sort();
    clocks.dedup();
    for origin in [OriginMode::Absolute, OriginMode::FirstReception] {
        let cfg = trailing_window(1.0, 1, 1e-6, origin);
        let arrivals: Vec<Arrival> = sim
            .arrivals
            .iter()
            .map(|a| Arrival {
                pulse: a.pulse.filter(|_| origin == OriginMode::Absolute),
                ..*a
            })
            .collect();
        let (out, pipe) = run(&sim, cfg, &arrivals);
        assert_eq!(pipe.counters().total(), 0, "{:?}", pipe.counters());
        // Epochs with data: at most one per distinct arrival reading, and
        // strictly increasing.
        assert!(
            out.len() <= clocks.len(),
            "{} > {}",
            out.len(),
            clocks.len()
        );
        let epochs: Vec<ClockTime> = out
            .iter()
            .map(|o| match o {
                Output::Fix(f) => f.epoch,
                Output::NoFix { epoch, .. } => *epoch,
            })
            .collect();
        assert!(epochs.windows(2).all(|w| w[0] < w[1]));
        let fixes = pipeline::fixes(out);
        // About one fix per arrival after the first window (~2/3 of them).
        assert!(fixes.len() * 2 > clocks.len(), "{}", fixes.len());
        if origin == OriginMode::Absolute {
            let st = absolute_stats(&sim, &fixes);
            assert!(st.max_3d_m < 6.0 * st.rms_sigma_3d_m, "{st:?}");
        }
    }
}

/// Found by the pipeline fuzz target once its clocks reached 1e15 s: three
/// first arrivals near 1e15 s under the octet, with a 0.5 s grid, made the
/// navigator step one grid epoch at a time through the grid epochs that
/// map to the octet's last event (it ran for over 15 minutes). Now those
/// are skipped at once: every arrival returns at once, each with at most
/// one output.
#[test]
fn octet_with_first_arrivals_near_1e15_s_does_not_step_through_the_grid() {
    use pulsar_nav::pipeline::{ArrivalIn, Pipeline, PipelineConfig};
    use pulsar_nav::source::paper_quartet;
    let sources = paper_quartet();
    let nav = NavConfig {
        method: Method::Octet,
        fix_interval_s: 0.5,
        ..NavConfig::default()
    };
    let mut pipe = Pipeline::new(PipelineConfig::with_sources(nav, sources.clone())).unwrap();
    let attos: [(usize, i128, f64); 3] = [
        (1, 999_996_260_851_999_000_000_000_000_000_000, 772e-9),
        (2, 999_996_260_850_281_013_081_000_000_000_000, 772e-9),
        (3, 999_999_999_999_116_926_301_000_000_000_000, 1e-9),
    ];
    let mut out = Vec::new();
    for (k, clock, sigma_s) in attos {
        let before = out.len();
        let _ = pipe.push(
            ArrivalIn {
                source: &sources[k].name,
                clock: ClockTime::from_attos(clock),
                pulse: None,
                sigma_s,
            },
            &mut out,
        );
        assert!(
            out.len() - before <= 1,
            "{} outputs from one arrival",
            out.len() - before
        );
    }
    pipe.finish(&mut out);
    assert!(out.len() <= 4, "{} outputs from three arrivals", out.len());
    assert!(
        out.iter()
            .all(|o| !matches!(o, Output::Fix(f) if f.status == FixStatus::Ok)),
        "no fix can be OK from three sources: {out:?}"
    );
}
