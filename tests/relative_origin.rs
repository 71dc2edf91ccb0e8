//! Relative-origin offsets (issue 9): with explicit pulse numbers near 1e10
//! in relative mode, noise-free fixes of the paper's quartet were reported
//! 40 m off. The integer part of each origin phase now moves into the
//! counts. This test (window solver, noise-free, +0, +1e10, +1.2e10) asserts
//! the fixes exact to 1 mm; note that it passes on the previous arithmetic
//! too (the f64 origin phase put back in `determine_origin`: worst error
//! 3.6e-9 m), so like `tests/robustness_engine.rs::relative_fixes_do_not_
//! depend_on_the_pulse_numbers_magnitude` it does not reproduce the 40 m.

use pulsar_nav::arrival::Arrival;
use pulsar_nav::engine::{Method, NavConfig, OriginMode};
use pulsar_nav::pipeline::{fixes, Pipeline, PipelineConfig};
use pulsar_nav::sim::scenario::Scenario;
use pulsar_nav::solver::{Alignment, Origin};

#[test]
fn noise_free_relative_fixes_with_pulse_numbers_near_1e10_are_exact() {
    let sim = Scenario::rest()
        .duration_s(10.0)
        .noise_s(0.0)
        .seed(96)
        .build()
        .unwrap();
    let cfg = NavConfig {
        method: Method::Window {
            width_s: 2.0,
            degree: 1,
            alignment: Alignment::Trailing,
        },
        fix_interval_s: 0.5,
        origin: OriginMode::FirstReception,
        ..NavConfig::default()
    };
    for offset in [0i64, 10_000_000_000, 12_345_678_901] {
        let arrivals: Vec<Arrival> = sim
            .arrivals
            .iter()
            .map(|a| Arrival {
                pulse: a.pulse.map(|k| k + offset),
                ..*a
            })
            .collect();
        let mut pipe = Pipeline::new(PipelineConfig::with_sources(
            cfg.clone(),
            sim.frame.sources().to_vec(),
        ))
        .unwrap();
        let fixes = fixes(pipe.run(&arrivals, |_| {}));
        assert_eq!(pipe.counters().total(), 0);
        assert!(fixes.len() >= 15, "{}", fixes.len());
        let mut worst: f64 = 0.0;
        for f in &fixes {
            let Origin::FirstReception { clock } = f.origin else {
                panic!("{:?}", f.origin)
            };
            let origin = sim.truth.at_clock(clock).unwrap().event.pos_m;
            let truth = sim.truth.at_clock(f.epoch).unwrap().event.pos_m - origin;
            worst = worst.max((f.event.pos_m - truth).norm());
        }
        eprintln!("pulse numbers +{offset}: worst error {worst:.3e} m");
        assert!(worst < 1e-3, "+{offset}: {worst} m");
    }
}
