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
use pulsar_nav::time::{ClockDuration, ClockTime};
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
/// (the issue asks ⅓: not met, and out of reach of any causal estimator:
/// the causal-bound test below), RMS/σ 1.18 (in [0.8, 1.25]: met); after its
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

/// The Cramér–Rao bound of any causal estimator on `sim` at each of
/// `epochs`: at each, the position error bound from the arrivals up to it
/// and `prior` (one sigma of the position and velocity per axis and of the
/// time at clock 0: what a start from parameters adds; none for a window
/// start, which is itself made from these arrivals), with the filter's
/// clock-rate prior (1e-10), for the unknowns geocentric
/// position and velocity at clock 0, clock offset and rate. Computed here,
/// sharing no code with the filter: the geocentric state transition by
/// central differences of Kepler ellipses (the simulator's `KeplerOrbit`,
/// through the truth's state at clock 0; J2..J4, drag and the third bodies
/// change it by ~1e-3 over 900 s), plane-wave rows from the truth.
fn causal_bound(
    sim: &Simulation,
    epochs: &[ClockTime],
    prior: Option<[f64; 3]>,
    earth: &dyn Fn(f64) -> nalgebra::Vector3<f64>,
) -> Vec<f64> {
    use nalgebra::{SMatrix, SVector, Vector3};
    use pulsar_nav::sim::kepler::{KeplerElements, KeplerOrbit, GM_EARTH};
    use pulsar_nav::sim::worldline::to_f64_vec;
    use pulsar_nav::source::C_M_PER_S;
    type Row = SVector<f64, 8>;

    let start = sim.truth.at_clock(ClockTime::ZERO).unwrap();
    let t00 = start.t_s.to_f64();
    let r0 = start.event.pos_m - earth(t00);
    let v0 = start.vel_m_s - (earth(t00 + 10.0) - earth(t00 - 10.0)) / 20.0;
    let step = [1.0, 1.0, 1.0, 1e-3, 1e-3, 1e-3];
    let orbit = |j: usize, sign: f64| {
        let mut d = [0.0; 6];
        d[j] = sign * step[j];
        let r = r0 + Vector3::new(d[0], d[1], d[2]);
        let v = v0 + Vector3::new(d[3], d[4], d[5]);
        KeplerOrbit::new(KeplerElements::from_state(&r, &v, GM_EARTH, t00).unwrap()).unwrap()
    };
    let orbits: Vec<(KeplerOrbit, KeplerOrbit)> =
        (0..6).map(|j| (orbit(j, 1.0), orbit(j, -1.0))).collect();
    // d(position at t)/d(state at clock 0).
    let phi = |t: Dd| {
        SMatrix::<f64, 3, 6>::from_fn(|r, j| {
            let (p, m) = &orbits[j];
            let d = to_f64_vec(&p.relative_state(t).0) - to_f64_vec(&m.relative_state(t).0);
            d[r] / (2.0 * step[j])
        })
    };
    let c = C_M_PER_S;
    let mut info = SMatrix::<f64, 8, 8>::zeros();
    info[(7, 7)] = 1.0 / (c * 1e-10).powi(2);
    if let Some([sx, sv, st]) = prior {
        for k in 0..3 {
            info[(k, k)] += 1.0 / (sx * sx);
            info[(3 + k, 3 + k)] += 1.0 / (sv * sv);
        }
        info[(6, 6)] += 1.0 / (c * st).powi(2);
    }
    let mut arrivals = sim.arrivals.iter().peekable();
    let mut out = Vec::with_capacity(epochs.len());
    for &epoch in epochs {
        while let Some(a) = arrivals.next_if(|a| a.clock <= epoch) {
            let tr = sim.truth.at_clock(a.clock).unwrap();
            let n = sim.frame.source(a.source).propagation();
            let tau = a.clock.seconds_f64();
            let ph = phi(tr.t_s);
            let mut h = Row::zeros();
            let nx = n.transpose() * ph;
            for j in 0..6 {
                h[j] = nx[j];
            }
            h[6] = -1.0;
            h[7] = -tau;
            let h = h / (1.0 - n.dot(&tr.vel_m_s) / c);
            info += h * h.transpose() / (c * a.sigma_s).powi(2);
        }
        let tr = sim.truth.at_clock(epoch).unwrap();
        let tau = epoch.seconds_f64();
        let mut p = SMatrix::<f64, 3, 8>::zeros();
        p.fixed_view_mut::<3, 6>(0, 0).copy_from(&phi(tr.t_s));
        let v = tr.vel_m_s / c;
        for k in 0..3 {
            p[(k, 6)] = v[k];
            p[(k, 7)] = v[k] * tau;
        }
        let cov = p * info.try_inverse().unwrap() * p.transpose();
        out.push(cov.trace().sqrt());
    }
    out
}

/// The ephemeris' Earth (barycentric, m) at coordinate time `t` of the
/// dated scenarios.
fn ephemeris_earth(t: f64) -> nalgebra::Vector3<f64> {
    let eph = pulsar_nav::params::propagation::embedded();
    let origin = Tdb::from_mjd(60800, Dd::ZERO);
    eph.position_m(pulsar_nav::ephemeris::Body::Earth, origin.add_seconds(t))
        .unwrap()
}

/// The same on the committed bag's own data: `bags/leo_dropouts.mcap` is
/// `simulate --scenario leo --duration-s 900 --noise-s 1e-7 --sample-s 1
/// --dropout 0.2 --seed 1`, which [`dense`] of [`Scenario::leo`] is (the
/// same 4297 arrivals, the same window RMS as bags/README.md's 14.95 m).
/// Its receiver is an unperturbed ellipse about the simulator's Earth, so
/// the bound's Kepler state transition is exact there. The orbit filter
/// cannot run on it (undated: no ephemeris Earth), but no causal estimator
/// reaches ⅓ of the window on it either.
#[test]
fn on_the_leo_dropouts_bag_a_third_of_the_window_is_below_the_causal_bound() {
    use pulsar_nav::sim::observatory::EarthOrbiter;
    use pulsar_nav::sim::worldline::to_f64_vec;
    let sim = dense(Scenario::leo());
    assert_eq!(sim.arrivals.len(), 4297, "the bag's arrivals");
    let w = run(&sim, window());
    let (n, w_rms, _) = score(&sim, &w, 0.0);
    assert_eq!(n, 177);
    assert!(
        (w_rms - 14.95).abs() < 0.01,
        "window RMS {w_rms} m, the bag's 14.95 m"
    );
    let orbiter = EarthOrbiter::leo();
    let earth = |t: f64| to_f64_vec(&orbiter.geocentre(Dd::from_f64(t)).pos_m);
    // The epochs of a filter started from the first window fix (25 s on).
    let epochs: Vec<ClockTime> = (5..180)
        .map(|k| ClockTime::from_seconds_f64(5.0 * k as f64).unwrap())
        .collect();
    let bound = causal_bound(&sim, &epochs, None, &earth);
    let b_rms = (bound.iter().map(|x| x * x).sum::<f64>() / bound.len() as f64).sqrt();
    eprintln!(
        "leo_dropouts: window RMS {w_rms:.3} m (a third {:.3} m); causal bound RMS over {} fixes from 25 s {b_rms:.3} m = {:.3} of the window (first {:.1} m, last {:.2} m)",
        w_rms / 3.0,
        bound.len(),
        b_rms / w_rms,
        bound[0],
        bound[bound.len() - 1]
    );
    assert!(
        b_rms > w_rms / 3.0,
        "bound {b_rms} m, a third {} m",
        w_rms / 3.0
    );
}

/// ⅓ of the window solver's RMS over the whole run is below what any
/// causal estimator can reach on this data: the bound's RMS over the
/// filter's fix epochs, from the arrivals up to each, is above it. Started
/// from parameters (1 km, 1 m/s), the filter is at that bound over the
/// whole run; started from the first window fix, it pays for the window's
/// first 20 s (a trailing degree-2 fix: σ 34 m at 25 s where the bound is
/// 18 m) and is at the bound after 300 s, where it meets ⅓.
#[test]
fn on_dense_leo_data_a_third_of_the_window_over_the_whole_run_is_below_the_causal_bound() {
    let sim = xnav_dense();
    let w = run(&sim, window());
    let (_, w_rms, _) = score(&sim, &w, 0.0);
    let rms = |v: &[f64]| (v.iter().map(|x| x * x).sum::<f64>() / v.len() as f64).sqrt();
    let mut whole = Vec::new();
    for (name, from_window) in [("from window fix", true), ("from parameters", false)] {
        let fx = run(&sim, filter(&sim, true, true, from_window));
        let epochs: Vec<ClockTime> = fx.iter().map(|f| f.epoch).collect();
        // filter(): from parameters, 1 km and 1 m/s (3-D), 1 µs.
        let s3 = 3f64.sqrt();
        let prior = (!from_window).then_some([1e3 / s3, 1.0 / s3, 1e-6]);
        let bound = causal_bound(&sim, &epochs, prior, &ephemeris_earth);
        let late = |v: &[f64]| -> Vec<f64> {
            epochs
                .iter()
                .zip(v)
                .filter(|(e, _)| e.seconds_f64() >= 300.0)
                .map(|(_, x)| *x)
                .collect()
        };
        let sigma: Vec<f64> = fx
            .iter()
            .map(|f| f.covariance.fixed_view::<3, 3>(1, 1).trace().sqrt())
            .collect();
        let (b_rms, b_late) = (rms(&bound), rms(&late(&bound)));
        let (_, f_rms, _) = score(&sim, &fx, 0.0);
        let (_, f_late, _) = score(&sim, &fx, 300.0);
        let s_late = rms(&late(&sigma));
        eprintln!(
            "{name}: window RMS {w_rms:.3} m (a third: {:.3} m); causal bound RMS over the filter's {} fixes {b_rms:.3} m = {:.3} of the window (first {:.1} m at {:.0} s, last {:.2} m); filter RMS {f_rms:.3} m = {:.3} of the window = {:.3} x the bound (its sigma {:.1} m at the first fix); after 300 s: bound {b_late:.3} m, filter {f_late:.3} m = {:.3} x the bound, its sigma {:.3} x the bound",
            w_rms / 3.0,
            epochs.len(),
            b_rms / w_rms,
            bound[0],
            epochs[0].seconds_f64(),
            bound[bound.len() - 1],
            f_rms / w_rms,
            f_rms / b_rms,
            sigma[0],
            f_late / b_late,
            s_late / b_late,
        );
        // The whole-run third is out of reach of any causal
        // estimator.
        assert!(
            b_rms > w_rms / 3.0,
            "bound {b_rms} m, a third of the window {} m",
            w_rms / 3.0
        );
        // At the bound once the start is paid for, with an honest sigma.
        let q = f_late / b_late;
        assert!(
            (0.8..=1.25).contains(&q),
            "{name}, after 300 s: filter / bound {q}"
        );
        let q = s_late / b_late;
        assert!(
            (0.98..=1.15).contains(&q),
            "{name}, after 300 s: sigma / bound {q}"
        );
        whole.push(f_rms / b_rms);
    }
    assert!(
        (1.2..=1.7).contains(&whole[0]),
        "from the window fix: filter / bound {}",
        whole[0]
    );
    assert!(
        (0.8..=1.25).contains(&whole[1]),
        "from parameters: filter / bound {}",
        whole[1]
    );
}
