//! Accuracy of the window solver against the simulator's truth (the octets
//! are in tests/octet.rs): noise-free reproduction of the world-line, and
//! Monte Carlo checks that its errors match its own covariance and the
//! independent Cramér–Rao bound of `crb` (built from each fix's own pulses,
//! sharing no code with the solver). All seeds are fixed.

mod common;

use common::sim::solve;
use pulsar_nav::arrival::Arrival;
use pulsar_nav::crb::{rms_position, CrbSpec, MotionModel, Origin, WindowPulses};
use pulsar_nav::engine::Method;
use pulsar_nav::evaluate::{compare, summarize, ErrorStats};
use pulsar_nav::sim::scenario::{Scenario, Simulation};
use pulsar_nav::solver::{Alignment, Fix};
use pulsar_nav::time::{ClockDuration, ClockTime};

/// Fixes whose window lies wholly inside the data (the first and last
/// half-windows see only one side).
fn interior(sim: &Simulation, fixes: Vec<Fix>, margin_s: f64) -> Vec<Fix> {
    let t0 = sim.arrivals.first().unwrap().clock.seconds_f64() + margin_s;
    let t1 = sim.arrivals.last().unwrap().clock.seconds_f64() - margin_s;
    fixes
        .into_iter()
        .filter(|f| (t0..=t1).contains(&f.epoch.seconds_f64()))
        .collect()
}

fn stats_of(sim: &Simulation, fixes: &[Fix]) -> ErrorStats {
    summarize(&compare(fixes, |t| {
        sim.truth.at_clock(t).ok().map(|s| (s.event, s.vel_m_s))
    }))
}

/// The window `[from, to]` the window solver uses around `epoch`.
fn solver_window(epoch: ClockTime, width_s: f64, alignment: Alignment) -> (ClockTime, ClockTime) {
    let width = ClockDuration::from_seconds_f64(width_s).unwrap();
    match alignment {
        Alignment::Centred => {
            let half = ClockDuration::from_attos(width.attos() / 2);
            (epoch - half, epoch + half)
        }
        Alignment::Trailing => (epoch - width, epoch),
    }
}

/// The pulses of one fix's window, from the simulated arrivals (sorted by
/// clock), checked against the counts the fix reports.
fn window_pulses(sim: &Simulation, fix: &Fix, width_s: f64, alignment: Alignment) -> WindowPulses {
    let (from, to) = solver_window(fix.epoch, width_s, alignment);
    let arr: &[Arrival] = &sim.arrivals;
    let a = arr.partition_point(|p| p.clock < from);
    let b = arr.partition_point(|p| p.clock <= to);
    let w = WindowPulses::from_arrivals(sim.frame.len(), &arr[a..b], fix.epoch, from, to).unwrap();
    let reported: Vec<usize> = fix.sources.iter().map(|s| s.pulses_in_window).collect();
    assert_eq!(
        w.counts(),
        reported,
        "pulses in the window at {}",
        fix.epoch
    );
    w
}

/// RMS over fixes of the independent Cramér–Rao bound (per-source phase
/// model, the solver's, for the pulses each fix used). With the paper's
/// four pulsars the joint world-line model is the same model; checked.
fn crb_rms(sim: &Simulation, fixes: &[Fix], width_s: f64, degree: usize, al: Alignment) -> f64 {
    let per_source = CrbSpec::new(degree, MotionModel::PerSourcePhase);
    let joint = CrbSpec::new(degree, MotionModel::JointWorldLine);
    let s: f64 = fixes
        .iter()
        .map(|f| {
            let w = window_pulses(sim, f, width_s, al);
            let p = per_source
                .event_covariance(sim.frame.sources(), &w, Origin::Absolute)
                .unwrap();
            let j = joint
                .event_covariance(sim.frame.sources(), &w, Origin::Absolute)
                .unwrap();
            let (rp, rj) = (rms_position(&p), rms_position(&j));
            assert!(
                (rj / rp - 1.0).abs() < 1e-6,
                "joint {rj} vs per-source {rp}"
            );
            rp * rp
        })
        .sum();
    (s / fixes.len() as f64).sqrt()
}

/// The two-sided checks of one Monte Carlo run: errors against the fixes'
/// own sigma and against the bound, and the sigma against the bound.
fn assert_consistent(label: &str, st: &ErrorStats, crb: f64) {
    let ratio = st.rms_3d_m / st.rms_sigma_3d_m;
    assert!(
        (0.8..=1.25).contains(&ratio),
        "{label}: RMS/sigma = {ratio}"
    );
    let ratio = st.rms_3d_m / crb;
    assert!((0.8..=1.25).contains(&ratio), "{label}: RMS/CRB = {ratio}");
    let ratio = st.rms_sigma_3d_m / crb;
    assert!(
        (0.98..=1.02).contains(&ratio),
        "{label}: own sigma / CRB = {ratio}"
    );
}

#[test]
fn noise_free_window_reproduces_rest_and_parkes_to_1_cm() {
    for (sc, degree, width) in [
        (Scenario::rest().duration_s(30.0), 1, 10.0),
        (Scenario::parkes().duration_s(120.0).every_pulse(), 2, 60.0),
    ] {
        let sim = sc.noise_s(0.0).seed(1).build().unwrap();
        let m = Method::Window {
            width_s: width,
            degree,
            alignment: Alignment::Centred,
        };
        let (fixes, _) = solve(&sim, m, 1.0);
        let fixes = interior(&sim, fixes, width / 2.0);
        let st = stats_of(&sim, &fixes);
        assert!(st.n >= 20, "{} fixes", st.n);
        println!(
            "{}: window noise-free max 3-D error {:.3e} m over {} fixes",
            sim.name, st.max_3d_m, st.n
        );
        assert!(
            st.max_3d_m <= 0.01,
            "{}: max error {} m",
            sim.name,
            st.max_3d_m
        );
    }
}

/// Monte Carlo over independent (non-overlapping) windows: the errors must
/// match the fixes' own covariance and the independent Cramér–Rao bound
/// (RMS/sigma and RMS/CRB in [0.8, 1.25]), and the own sigma the bound
/// (within 2 %).
fn monte_carlo(sim: &Simulation, width: f64, degree: usize) {
    let m = Method::Window {
        width_s: width,
        degree,
        alignment: Alignment::Centred,
    };
    let (fixes, _) = solve(sim, m, width);
    let fixes = interior(sim, fixes, width / 2.0);
    let st = stats_of(sim, &fixes);
    let crb = crb_rms(sim, &fixes, width, degree, Alignment::Centred);
    println!(
        "{}: {} fixes, RMS 3-D error {:.4} m, RMS own sigma {:.4} m, CRB {:.4} m, RMS/sigma {:.3}, RMS/CRB {:.3}, sigma/CRB {:.4}",
        sim.name,
        st.n,
        st.rms_3d_m,
        st.rms_sigma_3d_m,
        crb,
        st.rms_3d_m / st.rms_sigma_3d_m,
        st.rms_3d_m / crb,
        st.rms_sigma_3d_m / crb
    );
    assert!((140..=160).contains(&st.n), "{} fixes", st.n);
    assert_consistent(&sim.name, &st, crb);
}

#[test]
fn window_rest_1ns_errors_match_covariance_and_crb() {
    let sim = Scenario::rest()
        .duration_s(302.0)
        .noise_s(1e-9)
        .seed(11)
        .build()
        .unwrap();
    monte_carlo(&sim, 2.0, 1);
}

#[test]
fn window_parkes_continuous_1us_errors_match_covariance_and_crb() {
    let sim = Scenario::parkes()
        .duration_s(3020.0)
        .every_pulse()
        .noise_s(1e-6)
        .seed(12)
        .build()
        .unwrap();
    monte_carlo(&sim, 20.0, 2);
}

#[test]
fn trailing_window_covariance_is_honest_and_larger_than_centred() {
    // Real-time (trailing) fixes extrapolate to the window's end: their own
    // sigma must grow accordingly and still match the errors.
    let sim = Scenario::rest()
        .duration_s(302.0)
        .noise_s(1e-9)
        .seed(13)
        .build()
        .unwrap();
    let mut res = vec![];
    for alignment in [Alignment::Centred, Alignment::Trailing] {
        let m = Method::Window {
            width_s: 2.0,
            degree: 1,
            alignment,
        };
        let (fixes, _) = solve(&sim, m, 2.0);
        let fixes = interior(&sim, fixes, 2.0);
        let st = stats_of(&sim, &fixes);
        let crb = crb_rms(&sim, &fixes, 2.0, 1, alignment);
        println!(
            "{alignment:?}: RMS {:.3} m, own sigma {:.3} m, CRB {:.3} m, {} fixes",
            st.rms_3d_m, st.rms_sigma_3d_m, crb, st.n
        );
        assert!((140..=160).contains(&st.n), "{} fixes", st.n);
        assert_consistent(&format!("{alignment:?}"), &st, crb);
        res.push(st.rms_sigma_3d_m);
    }
    // Degree 1 at the end of the window: variance 4/n against 1/n.
    assert!(
        (res[1] / res[0] - 2.0).abs() < 0.1,
        "trailing/centred sigma {}",
        res[1] / res[0]
    );
}

#[test]
fn clock_rate_error_is_estimated() {
    use pulsar_nav::sim::clock::ClockModel;
    let rate = 3e-7;
    let sim = Scenario::rest()
        .duration_s(20.0)
        .noise_s(1e-9)
        .clock(ClockModel {
            offset_s: 0.0,
            rate,
            white_noise_s: 0.0,
        })
        .seed(14)
        .build()
        .unwrap();
    let m = Method::Window {
        width_s: 10.0,
        degree: 1,
        alignment: Alignment::Centred,
    };
    let (fixes, _) = solve(&sim, m, 1.0);
    let fixes = interior(&sim, fixes, 5.0);
    assert!(!fixes.is_empty());
    for f in &fixes {
        // |u|/c - 1 = 1/(1 + rate) - 1 for a clock running fast by `rate`.
        let want = 1.0 / (1.0 + rate) - 1.0;
        assert!(
            (f.clock_rate - want).abs() < 2e-8,
            "clock rate {} vs {want}",
            f.clock_rate
        );
    }
}
