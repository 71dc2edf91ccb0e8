//! Clock steps (issue 9): the receiver clock jumps by a second (a leap
//! second on a UTC clock). Every case must give correct fixes, or no fix
//! with a typed reason, within one window of the step; none may give a
//! wrong fix with status OK.

mod common;

use common::sim::{run, trailing_window};
use nalgebra::Vector3;
use pulsar_nav::arrival::Arrival;
use pulsar_nav::engine::{NavConfig, OriginMode};
use pulsar_nav::pipeline::{Output, Pipeline};
use pulsar_nav::sim::faults::ClockStep;
use pulsar_nav::sim::scenario::{Scenario, Simulation};
use pulsar_nav::solver::{Fix, FixStatus, Origin};
use pulsar_nav::source::{six_msp_set, SourceId};
use pulsar_nav::time::{ClockDuration, ClockTime};

fn secs(s: f64) -> ClockDuration {
    ClockDuration::from_seconds_f64(s).unwrap()
}

/// A trailing window of degree 1.
fn window(width_s: f64, interval_s: f64, origin: OriginMode) -> NavConfig {
    trailing_window(width_s, 1, interval_s, origin)
}

/// A fix's 3-D position error against the truth at the unstepped reading
/// (relative to the fix's origin), and its own 3-D sigma.
fn error_m(sim: &Simulation, step: &ClockStep, f: &Fix) -> (f64, f64) {
    let origin = match f.origin {
        Origin::FirstReception { clock } => {
            sim.truth
                .at_clock(step.unstepped(clock))
                .unwrap()
                .event
                .pos_m
        }
        Origin::Absolute => Vector3::zeros(),
    };
    let truth = |t: ClockTime| {
        let mut e = sim.truth.at_clock(t).unwrap().event;
        e.pos_m -= origin;
        (f.event.pos_m - e.pos_m).norm()
    };
    // In the jumped span either reading is the receiver's.
    let err = truth(step.unstepped(f.epoch)).min(truth(f.epoch));
    (err, f.position_sigma().norm())
}

/// What came out around a clock step, checked against the truth.
struct Outcome {
    /// Fixes, and of them wrong ones (error above 5 sigma + 1 m), wrong
    /// ones with status OK.
    fixes: usize,
    wrong: usize,
    wrong_ok: usize,
    /// Largest error / own sigma over every fix.
    worst_ratio: f64,
    /// No-fix epochs later than one window after the step.
    late_no_fix: usize,
    /// Fixes reporting the step, and the steps they report, s.
    reported: Vec<f64>,
}

fn outcome(sim: &Simulation, step: &ClockStep, out: &[Output], window_s: f64) -> Outcome {
    let settled = step.at + step.by.max(ClockDuration::ZERO) + secs(window_s);
    let mut o = Outcome {
        fixes: 0,
        wrong: 0,
        wrong_ok: 0,
        worst_ratio: 0.0,
        late_no_fix: 0,
        reported: Vec::new(),
    };
    for x in out {
        match x {
            Output::Fix(f) => {
                o.fixes += 1;
                let (e, s) = error_m(sim, step, f);
                o.worst_ratio = o.worst_ratio.max(e / s);
                if e > 5.0 * s + 1.0 {
                    o.wrong += 1;
                    if f.status == FixStatus::Ok {
                        o.wrong_ok += 1;
                    }
                }
                if let Some((_, by)) = f.status.clock_step() {
                    o.reported.push(by);
                }
            }
            Output::NoFix { epoch, .. } => {
                if *epoch > settled {
                    o.late_no_fix += 1;
                }
            }
        }
    }
    o
}

fn counted(sim: &Simulation, step: &ClockStep) -> Vec<Arrival> {
    let mut a: Vec<Arrival> = sim
        .arrivals
        .iter()
        .map(|a| Arrival { pulse: None, ..*a })
        .collect();
    step.apply(&mut a);
    a
}

/// The case: the paper's quartet at rest, 1 ns, every pulse, 30 s
/// (`bags/rest_1ns.mcap`'s simulation), counted pulses, +1 s at 15 s,
/// a 2 s window of degree 1, a fix every 0.5 s. On main 29 of 54 fixes
/// were 8,356 km off with status OK.
fn counted_step(sim: &Simulation, by_s: f64) -> (Outcome, Pipeline) {
    let step = ClockStep {
        at: sim.arrivals[0].clock + secs(15.0),
        by: secs(by_s),
    };
    let arrivals = counted(sim, &step);
    let (out, pipe) = run(sim, window(2.0, 0.5, OriginMode::Auto), &arrivals);
    assert_eq!(pipe.navigator().unwrap().is_absolute(), Some(false));
    (outcome(sim, &step, &out, 2.0), pipe)
}

fn quartet() -> Simulation {
    Scenario::rest()
        .duration_s(30.0)
        .noise_s(1e-9)
        .seed(1)
        .build()
        .unwrap()
}

#[test]
fn a_leap_second_on_counted_pulses_reanchors_every_source_from_the_step() {
    let (o, pipe) = counted_step(&quartet(), 1.0);
    assert_eq!(o.wrong, 0, "worst error/sigma {}", o.worst_ratio);
    assert!(o.worst_ratio < 5.0, "{}", o.worst_ratio);
    // Fixes resume at once: 57 grid epochs, 3 without data (the trailing
    // window of the first fixes after the step is still empty).
    assert!(o.fixes >= 50, "{}", o.fixes);
    assert_eq!(o.late_no_fix, 0);
    // Reported on the fixes whose window holds it (one window, 2 s, at
    // 0.5 s), with its size.
    assert!((3..=5).contains(&o.reported.len()), "{:?}", o.reported);
    for by in &o.reported {
        assert!((by - 1.0).abs() < 1e-6, "{by}");
    }
    let (last, n) = pipe.navigator().unwrap().clock_steps();
    assert_eq!(n, 1);
    assert!((last.unwrap().1 - 1.0).abs() < 1e-6);
}

#[test]
fn a_backward_clock_step_on_counted_pulses_is_resolved_too() {
    let (o, _) = counted_step(&quartet(), -1.0);
    assert_eq!(o.wrong, 0, "worst error/sigma {}", o.worst_ratio);
    assert!(o.fixes >= 45, "{}", o.fixes);
    assert_eq!(o.late_no_fix, 0);
    assert!(!o.reported.is_empty());
    for by in &o.reported {
        assert!((by + 1.0).abs() < 1e-6, "{by}");
    }
}

#[test]
fn a_leap_second_with_six_pulsars_is_resolved() {
    // On main: every fix after the step 384 km off (degraded).
    let sim = Scenario::rest()
        .sources(six_msp_set())
        .every_s(0.01)
        .duration_s(30.0)
        .noise_s(1e-9)
        .seed(2)
        .build()
        .unwrap();
    let (o, _) = counted_step(&sim, 1.0);
    assert_eq!(o.wrong, 0, "worst error/sigma {}", o.worst_ratio);
    assert!(o.fixes >= 50, "{}", o.fixes);
    assert_eq!(o.late_no_fix, 0);
    assert!(!o.reported.is_empty());
}

#[test]
fn a_clock_step_before_the_origin_is_known_restarts_the_coordinates_after_it() {
    // The step comes before the first fix: the coordinates start at the
    // first reception after it (each source's earlier pulses are gone).
    let sim = quartet();
    let step = ClockStep {
        at: sim.arrivals[0].clock + secs(1.0),
        by: secs(1.0),
    };
    let arrivals = counted(&sim, &step);
    let (out, _) = run(&sim, window(2.0, 0.5, OriginMode::Auto), &arrivals);
    let o = outcome(&sim, &step, &out, 2.0);
    assert_eq!(o.wrong, 0, "worst error/sigma {}", o.worst_ratio);
    assert_eq!(o.late_no_fix, 0);
    assert!(o.fixes >= 50, "{}", o.fixes);
    let first = out
        .iter()
        .find_map(|x| match x {
            Output::Fix(f) => Some(f.origin),
            _ => None,
        })
        .unwrap();
    let Origin::FirstReception { clock } = first else {
        panic!("{first:?}")
    };
    assert!(clock > step.at + step.by, "{clock}");
}

#[test]
fn a_clock_step_on_numbered_pulses_of_a_moving_receiver_is_reported_and_never_wrong_ok() {
    for (every_s, by_s) in [(1.0, 1.0), (1.0, -1.0), (0.1, 1.0)] {
        let sim = Scenario::leo()
            .every_s(every_s)
            .duration_s(60.0)
            .seed(3)
            .build()
            .unwrap();
        let step = ClockStep {
            at: sim.arrivals[0].clock + secs(30.0),
            by: secs(by_s),
        };
        let mut arrivals = sim.arrivals.clone();
        step.apply(&mut arrivals);
        let cfg = NavConfig::default();
        let (out, pipe) = run(&sim, cfg, &arrivals);
        let o = outcome(&sim, &step, &out, 10.0);
        assert_eq!(o.wrong_ok, 0, "{every_s} {by_s}");
        assert_eq!(o.wrong, 0, "{every_s} {by_s}: {}", o.worst_ratio);
        assert_eq!(o.late_no_fix, 0, "{every_s} {by_s}");
        assert!(!o.reported.is_empty(), "{every_s} {by_s}");
        for by in &o.reported {
            assert!((by - by_s).abs() < 1e-4, "{every_s} {by_s}: {by}");
        }
        assert_eq!(pipe.navigator().unwrap().clock_steps().1, 1);
    }
}

/// J2322+2057's period (the quartet's source 1), s.
const P_J2322: f64 = 4.808e-3;

/// The counted leap-second case with source 1 (J2322+2057) silent
/// from `before_s` before the step until `after_s` after it (unstepped):
/// its tracker counts across the gap, which hides the step.
fn counted_step_across_a_gap(noise_s: f64, before_s: f64, after_s: f64, by_s: f64) -> Outcome {
    let sim = Scenario::rest()
        .duration_s(30.0)
        .noise_s(noise_s)
        .seed(1)
        .build()
        .unwrap();
    let step = ClockStep {
        at: sim.arrivals[0].clock + secs(15.0),
        by: secs(by_s),
    };
    let (g0, g1) = (step.at - secs(before_s), step.at + secs(after_s));
    let mut arrivals: Vec<Arrival> = sim
        .arrivals
        .iter()
        .filter(|a| !(a.source == SourceId(1) && a.clock > g0 && a.clock < g1))
        .map(|a| Arrival { pulse: None, ..*a })
        .collect();
    step.apply(&mut arrivals);
    let (out, pipe) = run(&sim, window(2.0, 0.5, OriginMode::Auto), &arrivals);
    let o = outcome(&sim, &step, &out, 2.0);
    assert_eq!(pipe.navigator().unwrap().clock_steps().1, 1, "{by_s}");
    o
}

#[test]
fn a_clock_step_inside_a_gap_counted_across_restarts_that_source_with_the_others() {
    // (noise, gap before and after the step, step). Before the fix the
    // first three bridged J2322+2057's gap by the clock difference (208
    // cycles too many or too few, or 208 with -0.013 cycle left, inside the
    // 6 sigma of a 1 µs count), the step was never resolved and no fix came
    // for the rest of the run (25 or 23 epochs).
    let cases = [
        (1e-9, 0.5, 1.0, 208.0 * P_J2322),
        (1e-9, 0.5, 1.0, -208.0 * P_J2322),
        (1e-6, 2.0, 1.0, 1.0),
        // A sub-period step: off J2322's grid, a slip of its own.
        (1e-9, 2.0, 1.0, 0.3 * P_J2322),
    ];
    for (noise_s, before_s, after_s, by_s) in cases {
        let o = counted_step_across_a_gap(noise_s, before_s, after_s, by_s);
        let what = format!(
            "noise {noise_s} step {by_s}: {} fixes, worst error/sigma {}",
            o.fixes, o.worst_ratio
        );
        eprintln!("{what}, steps reported {:?}", o.reported);
        assert_eq!(o.wrong, 0, "{what}");
        assert!(o.worst_ratio < 5.0, "{what}");
        assert_eq!(o.late_no_fix, 0, "{what}");
        assert!((45..=57).contains(&o.fixes), "{what}");
        assert!(
            (2..=5).contains(&o.reported.len()),
            "{what}: {:?}",
            o.reported
        );
        for by in &o.reported {
            assert!((by - by_s).abs() < 20.0 * noise_s, "{what}: {by}");
        }
    }
}

#[test]
fn one_sources_slip_does_not_restart_the_others_at_their_dropouts() {
    use pulsar_nav::sim::faults::FaultConfig;
    // No clock step: 5 % dropouts everywhere, and B1937+21 silent for 8 s,
    // too long to count at 1 µs (a slip of its own). The others counted
    // across dropouts inside that gap, and must not be restarted there.
    let sim = Scenario::rest()
        .duration_s(30.0)
        .noise_s(1e-6)
        .faults(FaultConfig {
            dropout_prob: 0.05,
            ..FaultConfig::NONE
        })
        .seed(5)
        .build()
        .unwrap();
    let t0 = sim.arrivals[0].clock;
    let (g0, g1) = (t0 + secs(10.0), t0 + secs(18.0));
    let arrivals: Vec<Arrival> = sim
        .arrivals
        .iter()
        .filter(|a| !(a.source == SourceId(3) && a.clock > g0 && a.clock < g1))
        .map(|a| Arrival { pulse: None, ..*a })
        .collect();
    let (out, pipe) = run(&sim, window(2.0, 0.5, OriginMode::Auto), &arrivals);
    let nav = pipe.navigator().unwrap();
    let slips: Vec<u64> = nav.stats().iter().map(|s| s.slips).collect();
    assert_eq!(slips, vec![0, 0, 0, 1]);
    assert_eq!(nav.clock_steps().1, 0);
    // No step: measured against the truth as is, the gap's end as the
    // event. No fix while only three sources are heard (16 epochs of 57),
    // fixes again within a window of B1937+21's return.
    let gap_end = ClockStep {
        at: g1,
        by: ClockDuration::ZERO,
    };
    let o = outcome(&sim, &gap_end, &out, 2.0);
    assert_eq!(o.wrong, 0, "worst error/sigma {}", o.worst_ratio);
    assert_eq!(o.late_no_fix, 0);
    assert!(o.reported.is_empty(), "{:?}", o.reported);
    assert!((36..=41).contains(&o.fixes), "{}", o.fixes);
}
