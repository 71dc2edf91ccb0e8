//! RAIM hysteresis (issue 9): the rate at which clean data get a source
//! excluded, measured by seeded Monte Carlo and checked two-sided against
//! the rate of the hysteresis' Markov chain for the chosen alpha, k and m.

use pulsar_nav::engine::{Method, NavConfig, OriginMode};
use pulsar_nav::pipeline::{fixes, Pipeline, PipelineConfig};
use pulsar_nav::sim::scenario::{parkes_8msp_set, Scenario};
use pulsar_nav::solver::chi2::chi2_threshold;
use pulsar_nav::solver::raim::{exclusion_rate, RaimConfig};
use pulsar_nav::solver::{Alignment, SourceNote};

/// The eight Parkes MSPs at rest, 20 pulses per second each, 100 ns; a 1 s
/// trailing window and a fix every second: independent windows. Per-fix
/// exclusion is off, so each source's test is its own fit's (the geometric
/// test would add its own alarms), and with eight sources the rule that
/// four stay in almost never binds.
/// Returns (exclusions, tests, failures among the tests of sources in use,
/// those tests).
fn monte_carlo(alpha: f64, raim: RaimConfig, duration_s: f64, seed: u64) -> (u64, u64, u64, u64) {
    let sources = parkes_8msp_set();
    let sim = Scenario::rest()
        .sources(sources)
        .every_s(0.05)
        .noise_s(1e-7)
        .duration_s(duration_s)
        .seed(seed)
        .build()
        .unwrap();
    let mut cfg = NavConfig {
        method: Method::Window {
            width_s: 1.0,
            degree: 1,
            alignment: Alignment::Trailing,
        },
        fix_interval_s: 1.0,
        origin: OriginMode::Absolute,
        raim,
        ..NavConfig::default()
    };
    cfg.combine.chi2_alpha = alpha;
    cfg.combine.fault_exclusion = false;
    let mut pipe = Pipeline::new(PipelineConfig::with_sources(
        cfg,
        sim.frame.sources().to_vec(),
    ))
    .unwrap();
    let fixes = fixes(pipe.run(&sim.arrivals, |_| {}));
    assert_eq!(pipe.counters().total(), 0);
    let (_, exclusions) = pipe.navigator().unwrap().raim();
    let (mut tests, mut in_use, mut failed) = (0u64, 0u64, 0u64);
    for f in &fixes {
        for r in &f.sources {
            match r.note {
                SourceNote::RaimExcluded { .. } => tests += 1,
                SourceNote::Used => {
                    tests += 1;
                    in_use += 1;
                    if r.fit_chi2 > chi2_threshold(r.fit_dof, alpha) {
                        failed += 1;
                    }
                }
                _ => {}
            }
        }
    }
    (exclusions, tests, failed, in_use)
}

#[test]
fn clean_data_are_excluded_at_the_rate_of_the_hysteresis_chain() {
    let alpha = 0.2;
    let raim = RaimConfig {
        exclude_after: 2,
        readmit_after: 3,
    };
    let (excl, tests, failed, in_use) = monte_carlo(alpha, raim, 1000.0, 7);
    // Each test fails with probability alpha (two-sided, 4 sigma).
    let p = failed as f64 / in_use as f64;
    let sd = (alpha * (1.0 - alpha) / in_use as f64).sqrt();
    assert!((p - alpha).abs() < 4.0 * sd + 0.005, "per-test rate {p}");
    // Exclusions at the chain's rate, two-sided (Poisson, 4 sigma, and 3 %
    // for the chi-square quantile's approximation).
    let expect = exclusion_rate(alpha, &raim) * tests as f64;
    let tol = 4.0 * expect.sqrt() + 0.03 * expect;
    eprintln!(
        "alpha {alpha} k {} m {}: {excl} exclusions in {tests} tests, expected {expect:.1}; per-test failure {p:.4}",
        raim.exclude_after, raim.readmit_after
    );
    assert!(expect > 150.0, "{expect}");
    assert!(
        (excl as f64 - expect).abs() < tol,
        "{excl} vs {expect:.1} ± {tol:.1}"
    );
}

#[test]
fn hysteresis_off_never_excludes_and_k1_excludes_at_alpha() {
    let alpha = 0.1;
    let off = RaimConfig {
        exclude_after: 0,
        readmit_after: 1,
    };
    let (excl, ..) = monte_carlo(alpha, off, 200.0, 8);
    assert_eq!(excl, 0);
    let one = RaimConfig {
        exclude_after: 1,
        readmit_after: 1,
    };
    let (excl, tests, ..) = monte_carlo(alpha, one, 600.0, 9);
    let expect = exclusion_rate(alpha, &one) * tests as f64;
    let tol = 4.0 * expect.sqrt() + 0.03 * expect;
    eprintln!("alpha {alpha} k 1 m 1: {excl} exclusions in {tests} tests, expected {expect:.1}");
    assert!(
        (excl as f64 - expect).abs() < tol,
        "{excl} vs {expect:.1} ± {tol:.1}"
    );
}
