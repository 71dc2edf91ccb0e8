//! Solver throughput in arrivals per second: the whole pipeline (admission,
//! tracking, phase estimation, combination, fix policy) on simulated
//! every-pulse data, for the paper's octet, the grid-interpolating octet and
//! the window solver with 4 and 6 sources.
//!
//! Run: `cargo bench --bench solver_throughput`

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use pulsar_nav::engine::{Method, NavConfig, OriginMode};
use pulsar_nav::pipeline::{Pipeline, PipelineConfig};
use pulsar_nav::sim::scenario::Scenario;
use pulsar_nav::solver::Alignment;
use pulsar_nav::source::{paper_quartet, six_msp_set};

fn bench(c: &mut Criterion) {
    let mut g = c.benchmark_group("navigator");
    g.sample_size(10);
    for (label, sources) in [("4 sources", paper_quartet()), ("6 sources", six_msp_set())] {
        let sim = Scenario::rest()
            .sources(sources)
            .duration_s(5.0)
            .noise_s(1e-9)
            .seed(3)
            .build()
            .expect("simulation");
        g.throughput(Throughput::Elements(sim.arrivals.len() as u64));
        for (name, method, interval) in [
            ("octet, fix every 10 ms", Method::Octet, 0.01),
            ("octet-grid, fix every 10 ms", Method::OctetGrid, 0.01),
            (
                "window 1 s deg 2, fix every 100 ms",
                Method::Window {
                    width_s: 1.0,
                    degree: 2,
                    alignment: Alignment::Trailing,
                },
                0.1,
            ),
        ] {
            let cfg = NavConfig {
                method,
                fix_interval_s: interval,
                origin: OriginMode::Absolute,
                ..NavConfig::default()
            };
            g.bench_with_input(BenchmarkId::new(name, label), &sim.arrivals, |b, arr| {
                b.iter(|| {
                    let mut pipe = Pipeline::new(PipelineConfig::with_sources(
                        cfg.clone(),
                        sim.frame.sources().to_vec(),
                    ))
                    .expect("cfg");
                    let outputs = pipe.run(arr, |_| {});
                    assert!(!outputs.is_empty());
                    outputs.len()
                })
            });
        }
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
