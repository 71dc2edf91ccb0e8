//! Solving a simulation through the pipeline, as every front end does, and
//! comparing with its truth.

use pulsar_nav::arrival::Arrival;
use pulsar_nav::engine::{Method, NavConfig, OriginMode};
use pulsar_nav::evaluate::{compare, summarize, ErrorStats};
use pulsar_nav::pipeline::{fixes, Output, Pipeline, PipelineConfig};
use pulsar_nav::sim::scenario::Simulation;
use pulsar_nav::solver::{Alignment, Fix};

/// The fixes of `sim` with absolute pulse numbers, `method` and a fix every
/// `interval_s`, and their error statistics against the truth. No arrival
/// may be refused.
pub fn solve(sim: &Simulation, method: Method, interval_s: f64) -> (Vec<Fix>, ErrorStats) {
    let cfg = NavConfig {
        method,
        fix_interval_s: interval_s,
        origin: OriginMode::Absolute,
        ..NavConfig::default()
    };
    let mut pipe = Pipeline::new(PipelineConfig::with_sources(
        cfg,
        sim.frame.sources().to_vec(),
    ))
    .unwrap();
    let fixes = fixes(pipe.run(&sim.arrivals, |_| {}));
    assert_eq!(pipe.counters().total(), 0, "refused: {:?}", pipe.counters());
    let st = summarize(&compare(&fixes, |t| {
        sim.truth.at_clock(t).ok().map(|s| (s.event, s.vel_m_s))
    }));
    (fixes, st)
}

/// `arrivals` (in `sim`'s frame) through a pipeline with `sim`'s sources
/// and `cfg`: every output, and the pipeline for its counters.
pub fn run(sim: &Simulation, cfg: NavConfig, arrivals: &[Arrival]) -> (Vec<Output>, Pipeline) {
    let mut pipe = Pipeline::new(PipelineConfig::with_sources(
        cfg,
        sim.frame.sources().to_vec(),
    ))
    .unwrap();
    (pipe.run(arrivals, |_| {}), pipe)
}

/// The window solver of `width_s` and `degree`, trailing (as the node),
/// a fix every `interval_s`, with `origin`.
pub fn trailing_window(
    width_s: f64,
    degree: usize,
    interval_s: f64,
    origin: OriginMode,
) -> NavConfig {
    NavConfig {
        method: Method::Window {
            width_s,
            degree,
            alignment: Alignment::Trailing,
        },
        fix_interval_s: interval_s,
        origin,
        ..NavConfig::default()
    }
}
