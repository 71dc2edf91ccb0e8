//! `filter.initial.from: window_fix`: the filter waits for the first OK fix
//! of a trailing window solver on the same arrivals, starts from its event,
//! covariance and velocity, and says so.

use nalgebra::Vector3;
use pulsar_nav::engine::{Method, NavConfig, OriginMode};
use pulsar_nav::filter::{FilterConfig, InitialFrom, ProcessModel, StartState, WindowStart};
use pulsar_nav::pipeline::{fixes, Output, Pipeline, PipelineConfig};
use pulsar_nav::sim::scenario::{Scenario, Simulation};
use pulsar_nav::sim::worldline::Uniform;
use pulsar_nav::solver::{Alignment, Fix, FixStatus, SolveError};
use pulsar_nav::source::six_msp_set;

fn sim() -> Simulation {
    Scenario::rest()
        .sources(six_msp_set())
        .worldline(
            Uniform::new(
                Vector3::new(1.496e11, 0.0, 0.0),
                Vector3::new(0.0, 29_780.0, 0.0),
            )
            .unwrap(),
        )
        .noise_s(1e-7)
        .every_s(1.0)
        .duration_s(3600.0)
        .seed(11)
        .build()
        .unwrap()
}

fn pipe(sim: &Simulation, method: Method) -> Pipeline {
    let nav = NavConfig {
        method,
        fix_interval_s: 30.0,
        origin: OriginMode::Absolute,
        ..NavConfig::default()
    };
    Pipeline::new(PipelineConfig::with_sources(
        nav,
        sim.frame.sources().to_vec(),
    ))
    .unwrap()
}

fn filter(degree: usize) -> FilterConfig {
    let mut f = FilterConfig {
        process_model: ProcessModel::Kinematic,
        initial_from: InitialFrom::WindowFix,
        window_start: WindowStart {
            width_s: 60.0,
            degree,
        },
        ..FilterConfig::default()
    };
    f.noise.acceleration_psd = 1e-12;
    f.initial.velocity_mps = [0.0, 29_780.0, 0.0];
    f.initial.sigma_velocity_mps = 5.0;
    f
}

/// The first OK fix of the window solver the filter starts from.
fn first_window_fix(sim: &Simulation, degree: usize) -> Fix {
    let w = Method::Window {
        width_s: 60.0,
        degree,
        alignment: Alignment::Trailing,
    };
    fixes(pipe(sim, w).run(&sim.arrivals, |_| {}))
        .into_iter()
        .find(|f| f.status == FixStatus::Ok)
        .unwrap()
}

#[test]
fn the_filter_starts_from_the_first_window_fix_and_says_so() {
    let sim = sim();
    let w = first_window_fix(&sim, 2);
    let mut p = pipe(&sim, Method::Filter(filter(2)));
    let out = p.run(&sim.arrivals, |_| {});
    // Before the window fix: no fix, and the reason says what it waits for.
    let before: Vec<&Output> = out
        .iter()
        .take_while(|o| !matches!(o, Output::Fix(_)))
        .collect();
    assert!(!before.is_empty());
    for o in &before {
        let Output::NoFix { epoch, reason } = o else {
            unreachable!()
        };
        assert!(*epoch < w.epoch);
        assert!(matches!(reason, SolveError::Filter(_)), "{reason}");
        assert!(
            reason
                .to_string()
                .contains("waits for its initial state from the first OK window fix"),
            "{reason}"
        );
    }
    let fx = fixes(out);
    let first = &fx[0];
    // The filter's first fix is the window fix: same epoch, event,
    // covariance and velocity.
    assert_eq!(first.epoch, w.epoch);
    assert_eq!(first.event.pos_m, w.event.pos_m);
    assert_eq!(first.event.ct_m.to_f64(), w.event.ct_m.to_f64());
    let d = (first.covariance - w.covariance).abs().max();
    assert!(d <= 1e-9 * w.covariance.abs().max(), "{d}");
    let dv = (first.velocity_mps - w.velocity_mps).norm();
    assert!(dv < 1e-6, "{dv}");
    let stats = p.navigator().unwrap().filter_stats().unwrap();
    let StartState::FromWindowFix {
        clock,
        sigma_position_m,
        window_velocity,
    } = stats.start
    else {
        panic!("{:?}", stats.start)
    };
    assert_eq!(clock, w.epoch);
    assert!(window_velocity);
    assert_eq!(sigma_position_m, w.position_sigma().norm());
    let said = format!(
        "from the window fix at clock {:.6} s",
        w.epoch.seconds_f64()
    );
    assert!(
        stats.start.describe().contains(&said),
        "{}",
        stats.start.describe()
    );
    // The arrivals of its window are not used again.
    assert!(stats.before_initial >= 6 * 55, "{}", stats.before_initial);
    assert_eq!(
        stats.ekf.measurements + stats.before_initial,
        sim.arrivals
            .iter()
            .filter(|a| a.clock <= fx.last().unwrap().epoch)
            .count() as u64
    );
    // Then it converges: over the last half hour, RMS and sigma well below
    // the window fix's and consistent with each other.
    let (mut e2, mut s2, mut n) = (0.0, 0.0, 0.0);
    for f in fx.iter().filter(|f| f.epoch.seconds_f64() > 1800.0) {
        let t = sim.truth.at_clock(f.epoch).unwrap();
        e2 += (f.event.pos_m - t.event.pos_m).norm_squared();
        s2 += f.covariance.fixed_view::<3, 3>(1, 1).trace();
        n += 1.0;
    }
    let (rms, sig) = ((e2 / n).sqrt(), (s2 / n).sqrt());
    eprintln!(
        "window fix at {} s: sigma {:.2} m; filter after 1800 s: RMS {rms:.3} m, sigma {sig:.3} m, {:?}",
        w.epoch.seconds_f64(),
        w.position_sigma().norm(),
        stats.ekf
    );
    assert!(sig < 0.2 * w.position_sigma().norm(), "{sig}");
    assert!((0.5..=1.6).contains(&(rms / sig)), "{rms} / {sig}");
    assert_eq!(stats.ekf.resets, 0);
}

#[test]
fn a_degree_zero_window_gives_no_velocity_so_the_parameters_do() {
    let sim = sim();
    let w = first_window_fix(&sim, 0);
    let mut p = pipe(&sim, Method::Filter(filter(0)));
    let fx = fixes(p.run(&sim.arrivals, |_| {}));
    assert_eq!(fx[0].epoch, w.epoch);
    assert_eq!(fx[0].event.pos_m, w.event.pos_m);
    assert_eq!(fx[0].velocity_mps, Vector3::new(0.0, 29_780.0, 0.0));
    let vc = fx[0].velocity_covariance;
    // sigma_velocity_mps 5 m/s per axis (the 4-velocity's factor dt/dtau
    // ~ 1 + 1e-8).
    for k in 1..4 {
        assert!((vc[(k, k)].sqrt() - 5.0).abs() < 1e-6, "{}", vc[(k, k)]);
    }
    let stats = p.navigator().unwrap().filter_stats().unwrap();
    assert!(
        matches!(
            stats.start,
            StartState::FromWindowFix {
                window_velocity: false,
                ..
            }
        ),
        "{:?}",
        stats.start
    );
    assert!(stats
        .start
        .describe()
        .contains("velocity from filter.initial.velocity_mps"));
}
