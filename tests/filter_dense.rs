//! Dense data, filter against window: the issue's `bags/leo_dropouts.mcap`
//! setting (six MSPs, 100 ns, one pulse per pulsar per second, 20 %
//! dropped, 900 s) on receivers whose central body the orbit model can
//! place (the committed bag's Earth is the simulator's Kepler ellipse,
//! undated: see the README's issue-13 section).

use pulsar_nav::arrival::Arrival;
use pulsar_nav::dd::Dd;
use pulsar_nav::engine::{Method, NavConfig, OriginMode};
use pulsar_nav::filter::{FilterConfig, InitialFrom, ProcessModel, WindowStart};
use pulsar_nav::gravity::{Propagation, PropagationModel, ReceiverSite};
use pulsar_nav::pipeline::{fixes, Pipeline, PipelineConfig};
use pulsar_nav::sim::faults::{ClockStep, FaultConfig};
use pulsar_nav::sim::scenario::{Scenario, Simulation};
use pulsar_nav::solver::{Alignment, Fix};
use pulsar_nav::source::six_msp_set;
use pulsar_nav::time::ClockDuration;
use pulsar_nav::timescale::Tdb;

fn propagation() -> Propagation {
    Propagation::new(
        PropagationModel::Flat,
        pulsar_nav::params::propagation::embedded(),
        Tdb::from_mjd(60800, Dd::ZERO),
        ReceiverSite::Auto,
    )
}

fn dense(sc: Scenario) -> Simulation {
    sc.noise_s(1e-7)
        .every_s(1.0)
        .duration_s(900.0)
        .faults(FaultConfig {
            dropout_prob: 0.2,
            ..FaultConfig::default()
        })
        .seed(1)
        .build()
        .unwrap()
}

fn run(sim: &Simulation, method: Method) -> Vec<Fix> {
    run_on(sim, method, &sim.arrivals).0
}

/// The fixes of `method` on `arrivals` (the simulation's, or altered), and
/// the filter's divergence resets (0 for the other solvers).
fn run_on(sim: &Simulation, method: Method, arrivals: &[Arrival]) -> (Vec<Fix>, u64) {
    let nav = NavConfig {
        method,
        fix_interval_s: 5.0,
        origin: OriginMode::Absolute,
        propagation: propagation(),
        ..NavConfig::default()
    };
    let mut pipe = Pipeline::new(PipelineConfig::with_sources(
        nav,
        sim.frame.sources().to_vec(),
    ))
    .unwrap();
    let out = fixes(pipe.run(arrivals, |_| {}));
    let resets = pipe
        .navigator()
        .and_then(|n| n.filter_stats())
        .map_or(0, |s| s.ekf.resets);
    (out, resets)
}

/// (fixes, RMS 3-D error, RMS 3-D sigma) over the fixes at or after clock
/// `from_s`.
fn score(sim: &Simulation, fixes: &[Fix], from_s: f64) -> (usize, f64, f64) {
    let (mut e2, mut s2, mut n) = (0.0, 0.0, 0usize);
    for f in fixes.iter().filter(|f| f.epoch.seconds_f64() >= from_s) {
        let t = sim.truth.at_clock(f.epoch).unwrap();
        e2 += (f.event.pos_m - t.event.pos_m).norm_squared();
        s2 += f.covariance.fixed_view::<3, 3>(1, 1).trace();
        n += 1;
    }
    (n, (e2 / n as f64).sqrt(), (s2 / n as f64).sqrt())
}

fn window() -> Method {
    Method::Window {
        width_s: 20.0,
        degree: 2,
        alignment: Alignment::Centred,
    }
}

/// The orbit filter, started from the truth at clock 0 off by 1 km and
/// 1 m/s (one sigma per axis: 1 km / √3, 1 m/s / √3), or from the first
/// OK fix of the window solver (20 s, degree 2, trailing).
fn filter(sim: &Simulation, j2: bool, pole_of_date: bool, from_window: bool) -> Method {
    let t = sim
        .truth
        .at_clock(pulsar_nav::time::ClockTime::ZERO)
        .unwrap();
    let mut f = FilterConfig {
        process_model: ProcessModel::Orbit,
        j2,
        pole_of_date,
        ..FilterConfig::default()
    };
    let s3 = 3f64.sqrt();
    f.initial.sigma_time_s = 1e-6;
    f.initial.sigma_clock_rate = 1e-10;
    if from_window {
        f.initial_from = InitialFrom::WindowFix;
        f.window_start = WindowStart {
            width_s: 20.0,
            degree: 2,
        };
    } else {
        f.initial.clock_s = 0.0;
        f.initial.time_s = t.t_s.to_f64();
        f.initial.position_m = (t.event.pos_m + nalgebra::Vector3::new(600.0, -800.0, 0.0)).into();
        f.initial.velocity_mps = (t.vel_m_s + nalgebra::Vector3::new(0.0, 0.6, -0.8)).into();
        f.initial.sigma_position_m = 1e3 / s3;
        f.initial.sigma_velocity_mps = 1.0 / s3;
    }
    Method::Filter(f)
}

/// (fixes, RMS error, RMS sigma) of the window solver, the filter, and the
/// filter after its first 300 s.
struct Score {
    window: (usize, f64, f64),
    filter: (usize, f64, f64),
    late: (usize, f64, f64),
}

fn compare(name: &str, sim: &Simulation, f: Method) -> Score {
    let w = run(sim, window());
    let fx = run(sim, f);
    let sw = score(sim, &w, 0.0);
    let sf = score(sim, &fx, 0.0);
    let sf_late = score(sim, &fx, 300.0);
    eprintln!(
        "{name}: window {} fixes RMS {:.3} m sigma {:.3} m (ratio {:.3}); filter {} fixes RMS {:.3} m sigma {:.3} m (ratio {:.3}); after 300 s {} fixes RMS {:.3} m sigma {:.3} m (ratio {:.3}); filter/window {:.3}",
        sw.0, sw.1, sw.2, sw.1 / sw.2, sf.0, sf.1, sf.2, sf.1 / sf.2, sf_late.0, sf_late.1, sf_late.2, sf_late.1 / sf_late.2, sf.1 / sw.1
    );
    Score {
        window: sw,
        filter: sf,
        late: sf_late,
    }
}

fn xnav_dense() -> Simulation {
    let sc = Scenario::xnav_iss(
        pulsar_nav::params::propagation::embedded(),
        Tdb::from_mjd(60800, Dd::ZERO),
        900.0,
        1,
    )
    .unwrap()
    .sources(six_msp_set());
    dense(sc)
}

/// The `leo-ephem` receiver is two-body about an osculating Kepler ellipse
/// of the Earth fitted at 3000 s, which leaves the ephemeris' Earth (the
/// one the orbit model goes round) by the Moon's pull on the Earth over
/// that lever arm (an estimate, not measured here: ~1e2 m at 0–900 s, a
/// gravity-gradient error ~1e-4 m/s²): the filter is over-confident
/// (RMS/σ 2.5–2.8). Measured, not hidden.
#[test]
fn leo_ephemeris_twin_its_earth_is_not_the_ephemeris_one() {
    let sim = dense(Scenario::leo_ephemeris(propagation()).unwrap());
    let a = compare(
        "leo-ephem, J2 off, from window fix",
        &sim,
        filter(&sim, false, false, true),
    );
    let b = compare(
        "leo-ephem, J2 off, from parameters",
        &sim,
        filter(&sim, false, false, false),
    );
    for s in [&a, &b] {
        assert!((14.0..16.5).contains(&s.window.1), "{}", s.window.1);
        let r = s.filter.1 / s.filter.2;
        assert!((2.0..4.0).contains(&r), "RMS/sigma {r}");
    }
}

/// The same sampling on an ISS-like orbit about the ephemeris' Earth with
/// the simulator's richer truth (J2..J4, drag ±20 %, Sun, Moon): the orbit
/// filter (J2 about the pole of date, default process noise) started from
/// the first window fix. Whole run: RMS about 0.58 of the window solver's
/// (the issue asks ⅓: not met), RMS/σ 1.18 (in [0.8, 1.25]: met); after its
/// first 300 s: 0.29 of the window solver's, RMS/σ 1.08.
#[test]
fn xnav_iss_dense_twin_of_leo_dropouts() {
    let sim = xnav_dense();
    let s = compare(
        "xnav-iss, J2 pole of date, from window fix",
        &sim,
        filter(&sim, true, true, true),
    );
    assert_eq!((s.window.0, s.filter.0, s.late.0), (177, 175, 120));
    assert!(
        (14.5..16.0).contains(&s.window.1),
        "window RMS {}",
        s.window.1
    );
    let whole = s.filter.1 / s.window.1;
    assert!((0.5..0.65).contains(&whole), "filter/window {whole}");
    let r = s.filter.1 / s.filter.2;
    assert!((0.8..=1.25).contains(&r), "RMS/sigma {r}");
    let late = s.late.1 / s.window.1;
    assert!(
        (0.2..=1.0 / 3.0).contains(&late),
        "after 300 s: filter/window {late}"
    );
    let r = s.late.1 / s.late.2;
    assert!((0.8..=1.25).contains(&r), "after 300 s: RMS/sigma {r}");
    // The other settings, for the README (printed, not asserted).
    compare(
        "xnav-iss, J2 about ICRS z, from window fix",
        &sim,
        filter(&sim, true, false, true),
    );
    compare(
        "xnav-iss, J2 pole of date, from parameters",
        &sim,
        filter(&sim, true, true, false),
    );
}

/// A receiver clock step halfway through the dense run (forward and back,
/// from 1 µs, ten arrival sigmas, to a leap second): every arrival after it
/// is late (or early) alike, which no position explains, so the NIS test
/// declares divergence; the reset then tries a clock step (the clock
/// offset moved by what the first failed arrival says) and keeps it when
/// every failed arrival then passes. From 100 s after the step the filter
/// is as good as the same run without a step: the same RMS for steps of
/// 1 µs to 1 ms (one reset), within 1.3x for the leap second (three). (With
/// only position and velocity widened, the 1 µs step gave 91 resets and
/// errors of ~1 km to the end of the run; 10 µs, 119 resets and ~10 km.)
#[test]
fn the_filter_recovers_from_a_receiver_clock_step() {
    let sim = xnav_dense();
    let at = sim.arrivals[0].clock + ClockDuration::from_seconds_f64(450.0).unwrap();
    let mut baseline = None;
    for by_s in [0.0, 1e-6, 1e-5, -1e-5, 1e-3, 1.0] {
        let step = ClockStep {
            at,
            by: ClockDuration::from_seconds_f64(by_s).unwrap(),
        };
        let mut arrivals = sim.arrivals.clone();
        step.apply(&mut arrivals);
        let (fixes, resets) = run_on(&sim, filter(&sim, true, true, true), &arrivals);
        let (mut e2, mut s2, mut n, mut worst) = (0.0, 0.0, 0usize, 0.0f64);
        let from = at + ClockDuration::from_seconds_f64(100.0 + by_s.max(0.0)).unwrap();
        for f in fixes.iter().filter(|f| f.epoch >= from) {
            let t = sim.truth.at_clock(step.unstepped(f.epoch)).unwrap();
            let e = (f.event.pos_m - t.event.pos_m).norm();
            let sigma = f.covariance.fixed_view::<3, 3>(1, 1).trace().sqrt();
            e2 += e * e;
            s2 += sigma * sigma;
            n += 1;
            worst = worst.max(e / sigma);
        }
        let (rms, sig) = ((e2 / n as f64).sqrt(), (s2 / n as f64).sqrt());
        eprintln!(
            "clock step {by_s} s: {resets} resets; from 100 s after it {n} fixes RMS {rms:.2} m sigma {sig:.2} m (ratio {:.2}), worst error/sigma {worst:.2}",
            rms / sig
        );
        assert!(n >= 65, "{by_s}: {n} fixes");
        assert!(
            (0.6..=1.5).contains(&(rms / sig)),
            "{by_s}: RMS/sigma {}",
            rms / sig
        );
        assert!(worst < 4.0, "{by_s}: worst error/sigma {worst}");
        let Some(base) = baseline else {
            // No step: no reset, the run's own figures over the same span.
            assert_eq!(resets, 0);
            assert!((2.0..8.0).contains(&rms), "RMS {rms} m");
            baseline = Some(rms);
            continue;
        };
        let (most_resets, most_ratio) = if by_s.abs() < 0.01 {
            (1, 1.05)
        } else {
            (3, 1.4)
        };
        assert!(
            (1..=most_resets).contains(&resets),
            "{by_s}: {resets} resets"
        );
        assert!(
            rms / base <= most_ratio,
            "{by_s}: RMS {rms} m against {base} m without the step"
        );
    }
}
