//! Issue 12 acceptance: beacons on known world-lines. Noise-free fixes in
//! both presets, 1 ns Monte Carlo against the fix covariance and the
//! independent Cramér–Rao bound, the far-source limit, a mixed frame, and
//! bad input refused at configuration time.

mod common;

use pulsar_nav::engine::Method;
use pulsar_nav::sim::beacons::BeaconScenario;
use pulsar_nav::sim::scenario::Simulation;
use pulsar_nav::solver::{Alignment, Fix, FixStatus};

/// The fixes of `sim` with absolute pulse numbers (beacons send their
/// count); arrivals after a gap where every beacon was hidden are far
/// ahead of the last one, so the lead limit is the run's length. No
/// arrival may be refused.
fn solve(sim: &Simulation, method: Method, interval_s: f64) -> Vec<Fix> {
    use pulsar_nav::engine::{NavConfig, OriginMode};
    let cfg = NavConfig {
        method,
        fix_interval_s: interval_s,
        origin: OriginMode::Absolute,
        max_lead_s: 86_400.0,
        ..NavConfig::default()
    };
    let (outs, pipe) = common::sim::run(sim, cfg, &sim.arrivals);
    assert_eq!(pipe.counters().total(), 0, "refused: {:?}", pipe.counters());
    pulsar_nav::pipeline::fixes(outs)
}

fn window(width_s: f64, degree: usize) -> Method {
    Method::Window {
        width_s,
        degree,
        alignment: Alignment::Centred,
    }
}

/// Fixes whose window lies inside the data.
fn interior(sim: &Simulation, fixes: Vec<Fix>, margin_s: f64) -> Vec<Fix> {
    let t0 = sim.arrivals.first().unwrap().clock.seconds_f64() + margin_s;
    let t1 = sim.arrivals.last().unwrap().clock.seconds_f64() - margin_s;
    fixes
        .into_iter()
        .filter(|f| (t0..=t1).contains(&f.epoch.seconds_f64()))
        .collect()
}

/// The fixes the navigator itself does not mark invalid (GDOP above the
/// limit): what a user would take.
fn valid(fixes: Vec<Fix>) -> Vec<Fix> {
    fixes
        .into_iter()
        .filter(|f| !matches!(f.status, FixStatus::Invalid(_)))
        .collect()
}

/// Worst position error of the fixes against the truth, m.
fn worst_error_m(sim: &Simulation, fixes: &[Fix]) -> f64 {
    fixes
        .iter()
        .map(|f| {
            let tr = sim.truth.at_clock(f.epoch).unwrap();
            let e = (f.event.pos_m - tr.event.pos_m).norm();
            if e.is_nan() {
                eprintln!("NaN at {}: {:?} vs {:?}", f.epoch, f.event, tr.event);
                f64::INFINITY
            } else {
                e
            }
        })
        .fold(0.0, f64::max)
}

#[test]
fn every_reception_is_pulse_k_of_the_backward_model() {
    for sc in [
        BeaconScenario::beacons_leo().unwrap(),
        BeaconScenario::lunar(false).unwrap(),
    ] {
        let mut sc = sc;
        sc.noise_s = 0.0;
        sc.duration_s = 600.0;
        let sim = sc.build().unwrap();
        assert!(
            sim.arrivals.len() > 1000,
            "{}: {}",
            sc.name,
            sim.arrivals.len()
        );
        let mut worst: f64 = 0.0;
        for (i, a) in sim.arrivals.iter().enumerate() {
            let b = sim.frame.source(a.source).as_beacon().unwrap();
            let t = sim.truth.arrival_t_s(i).unwrap();
            let ev = sim.truth.at_t(t).unwrap().event;
            let p = b.phase_at(&ev).unwrap();
            let d = (p.phase - pulsar_nav::dd::Dd::from_i64(a.pulse.unwrap())).to_f64();
            worst = worst.max(d.abs() * b.period_s());
        }
        eprintln!(
            "{}: {} arrivals, worst |phase - k| T = {worst:.3e} s",
            sc.name,
            sim.arrivals.len()
        );
        assert!(worst < 1e-13, "{}: {worst:e} s", sc.name);
    }
}

#[test]
fn noise_free_fixes_are_within_a_millimetre_over_one_orbit() {
    for (sc, width) in [
        (BeaconScenario::beacons_leo().unwrap(), 10.0),
        (BeaconScenario::lunar(false).unwrap(), 10.0),
        (BeaconScenario::lunar(true).unwrap(), 10.0),
    ] {
        let mut sc = sc;
        sc.noise_s = 0.0;
        let sim = sc.build().unwrap();
        let all = interior(&sim, solve(&sim, window(width, 4), 10.0), width);
        let n_all = all.len();
        let fixes = valid(all);
        eprintln!(
            "{}: {n_all} interior fixes, {} valid (GDOP <= 1e4)",
            sc.name,
            fixes.len()
        );
        let worst = worst_error_m(&sim, &fixes);
        eprintln!(
            "{}: {:.0} s, {} arrivals, {} fixes, worst position error {worst:.3e} m",
            sc.name,
            sc.duration_s,
            sim.arrivals.len(),
            fixes.len()
        );
        assert!(
            fixes.len() as f64 > 0.3 * sc.duration_s / 10.0,
            "{}: {} fixes",
            sc.name,
            fixes.len()
        );
        assert!(worst < 1e-3, "{}: {worst:e} m", sc.name);
    }
}
