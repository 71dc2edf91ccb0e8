//! Issue 12 acceptance: beacons on known world-lines. Noise-free fixes in
//! both presets, 1 ns Monte Carlo against the fix covariance and the
//! independent Cramér–Rao bound, the far-source limit, a mixed frame, and
//! bad input refused at configuration time.

mod common;

use std::sync::Arc;

use nalgebra::{Vector3, Vector4};
use pulsar_nav::beacon::{
    Beacon, BeaconClock, BeaconContext, BeaconError, CentralBody, OrbitElements, WorldLineSpec,
};
use pulsar_nav::crb::{beacon_gradient, rms_position, CrbSpec, MotionModel, Origin, WindowPulses};
use pulsar_nav::dd::Dd;
use pulsar_nav::engine::Method;
use pulsar_nav::ephemeris::{Body, Ephemeris};
use pulsar_nav::frame::{Event, NullFrame};
use pulsar_nav::pipeline::Output;
use pulsar_nav::sim::beacons::BeaconScenario;
use pulsar_nav::sim::scenario::{Scenario, Simulation};
use pulsar_nav::sim::Uniform;
use pulsar_nav::solver::{Alignment, Fix, FixStatus};
use pulsar_nav::source::{six_msp_set, Source, C_M_PER_S};
use pulsar_nav::time::{ClockDuration, ClockTime};
use pulsar_nav::timescale::Tdb;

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

/// The window the centred solver uses around `epoch`.
fn centred_window(fix: &Fix, width_s: f64) -> (ClockTime, ClockTime) {
    let half =
        ClockDuration::from_attos(ClockDuration::from_seconds_f64(width_s).unwrap().attos() / 2);
    (fix.epoch - half, fix.epoch + half)
}

/// Monte Carlo statistics of the position errors.
struct Stats {
    /// Pooled RMS error, RMS formal sigma, RMS CRB, m (dominated by the
    /// weakest geometries).
    rms: f64,
    sigma: f64,
    crb: f64,
    /// Per-fix normalised: sqrt(mean(e²/σ²)) and sqrt(mean(e²/CRB²)), for a
    /// geometry that changes from fix to fix.
    rms_over_sigma: f64,
    rms_over_crb: f64,
    /// sqrt(mean(σ²/CRB²)): the formal sigma against the bound.
    sigma_over_crb: f64,
}

fn monte_carlo(sim: &Simulation, fixes: &[Fix], width_s: f64, degree: usize) -> Stats {
    let n = fixes.len() as f64;
    let mut e2 = 0.0;
    let mut s2 = 0.0;
    let mut c2 = 0.0;
    let (mut es, mut ec, mut sc) = (0.0, 0.0, 0.0);
    let spec = CrbSpec::new(degree, MotionModel::PerSourcePhase);
    for f in fixes {
        let tr = sim.truth.at_clock(f.epoch).unwrap();
        let e = (f.event.pos_m - tr.event.pos_m).norm_squared();
        let s = f.covariance[(1, 1)] + f.covariance[(2, 2)] + f.covariance[(3, 3)];
        e2 += e;
        s2 += s;
        let (from, to) = centred_window(f, width_s);
        let a = sim.arrivals.partition_point(|p| p.clock < from);
        let b = sim.arrivals.partition_point(|p| p.clock <= to);
        let w =
            WindowPulses::from_arrivals(sim.frame.len(), &sim.arrivals[a..b], f.epoch, from, to)
                .unwrap();
        // Sources the fix left out (too few pulses, excluded) carry no
        // pulses into the bound either; the others must be the same pulses.
        let mut w = w;
        for (i, s) in f.sources.iter().enumerate() {
            if !s.used {
                w.per_source[i].clear();
            } else {
                assert_eq!(
                    w.per_source[i].len(),
                    s.pulses_in_window,
                    "source {i} at {}",
                    f.epoch
                );
            }
        }
        let grads: Vec<Vector4<f64>> = sim
            .frame
            .sources()
            .iter()
            .map(|s| match s.as_beacon() {
                Some(b) => beacon_gradient(b, &tr.event, 1.0).unwrap(),
                None => {
                    let k = s.spin.f0_hz.to_f64() / C_M_PER_S;
                    let n = s.nhat();
                    Vector4::new(k, k * n.x, k * n.y, k * n.z)
                }
            })
            .collect();
        let cov = spec
            .with_four_velocity(tr.four_velocity)
            .event_covariance_with_gradients(sim.frame.sources(), &grads, &w, Origin::Absolute)
            .unwrap();
        let c = rms_position(&cov).powi(2);
        c2 += c;
        es += e / s;
        ec += e / c;
        sc += s / c;
    }
    Stats {
        rms: (e2 / n).sqrt(),
        sigma: (s2 / n).sqrt(),
        crb: (c2 / n).sqrt(),
        rms_over_sigma: (es / n).sqrt(),
        rms_over_crb: (ec / n).sqrt(),
        sigma_over_crb: (sc / n).sqrt(),
    }
}

fn report(name: &str, n: usize, st: &Stats) {
    eprintln!(
        "{name}: {n} fixes; pooled RMS {:.4} m, sigma {:.4} m, CRB {:.4} m; per fix RMS/sigma {:.3}, RMS/CRB {:.3}, sigma/CRB {:.4}",
        st.rms, st.sigma, st.crb, st.rms_over_sigma, st.rms_over_crb, st.sigma_over_crb
    );
}

#[test]
fn one_nanosecond_noise_meets_the_covariance_and_the_independent_bound() {
    for sc in [
        BeaconScenario::beacons_leo().unwrap(),
        BeaconScenario::lunar(false).unwrap(),
    ] {
        let mut sc = sc;
        sc.noise_s = 1e-9;
        sc.seed = 12;
        let sim = sc.build().unwrap();
        let (width, degree) = (10.0, 4);
        let fixes = valid(interior(
            &sim,
            solve(&sim, window(width, degree), 10.0),
            width,
        ));
        let st = monte_carlo(&sim, &fixes, width, degree);
        report(&sc.name, fixes.len(), &st);
        assert!(fixes.len() > 150, "{}: {} fixes", sc.name, fixes.len());
        assert!(
            (0.9..=1.1).contains(&st.rms_over_sigma),
            "{}: RMS/sigma {}",
            sc.name,
            st.rms_over_sigma
        );
        assert!(
            (0.9..=1.1).contains(&st.rms_over_crb),
            "{}: RMS/CRB {}",
            sc.name,
            st.rms_over_crb
        );
        // The solver's sigma is the bound of its own model.
        assert!(
            (st.sigma_over_crb - 1.0).abs() < 0.01,
            "{}: sigma/CRB {}",
            sc.name,
            st.sigma_over_crb
        );
    }
}

/// Each source of `sim` replaced by a beacon at rest 1e20 m away in its
/// direction, whose clock is set so that its pulses leave in step with the
/// plane wave's (offset |P|/c).
fn far_beacons(sim: &Simulation) -> Vec<Source> {
    let ctx = Arc::new(BeaconContext::flat(
        Arc::new(Ephemeris::embedded()),
        Tdb::from_mjd(60800, Dd::ZERO),
    ));
    sim.frame
        .sources()
        .iter()
        .map(|s| {
            let p = s.nhat() * 1e20;
            let pos = [Dd::from_f64(p.x), Dd::from_f64(p.y), Dd::from_f64(p.z)];
            let dist = (pos[0] * pos[0] + pos[1] * pos[1] + pos[2] * pos[2]).sqrt();
            let clock = BeaconClock {
                period_s: s.period_s(),
                epoch_s: Dd::ZERO,
                offset_s: dist / Dd::from_f64(C_M_PER_S),
                rate: 0.0,
            };
            let spec = WorldLineSpec::Inertial {
                pos_m: pos,
                vel_m_s: [0.0; 3],
            };
            let b =
                Beacon::new(s.name.clone(), spec, clock, ctx.clone(), &[], 0.0, 7000.0).unwrap();
            let src = Source::beacon(b).unwrap();
            assert_eq!(src.spin.f0_hz, s.spin.f0_hz, "same frequency");
            src
        })
        .collect()
}

#[test]
fn far_beacons_at_rest_give_the_pulsar_fixes() {
    // At rest at the origin, and moving at 7.5 km/s from 1000 km out (the
    // wave front's curvature over |x| is |x|^2 / 2e20 m < 1e-6 m here; at
    // 1 AU it would be 100 m: 1e20 m is "far" only near the origin).
    let moving = Uniform::new(
        Vector3::new(1.0e6, -2.0e5, 3.0e5),
        Vector3::new(7.5e3, 1.0e3, -2.0e3),
    )
    .unwrap();
    for sc in [
        Scenario::rest().duration_s(40.0),
        Scenario::rest()
            .worldline(moving)
            .every_s(0.1)
            .duration_s(600.0),
    ] {
        let sim = sc.build().unwrap();
        let method = window(10.0, 2);
        let pulsar = solve(&sim, method, 5.0);
        let mut far = sim.clone();
        far.frame = NullFrame::new(far_beacons(&sim)).unwrap();
        let beacon = solve(&far, method, 5.0);
        assert_eq!(pulsar.len(), beacon.len());
        assert!(pulsar.len() >= 3, "{} fixes", pulsar.len());
        let mut worst_rel: f64 = 0.0;
        let mut worst_pos: f64 = 0.0;
        for (p, b) in pulsar.iter().zip(&beacon) {
            assert_eq!(p.epoch, b.epoch);
            let d = p.event.minus(&b.event);
            let r = Vector4::new(
                p.event.ct_m.to_f64(),
                p.event.pos_m.x,
                p.event.pos_m.y,
                p.event.pos_m.z,
            );
            worst_rel = worst_rel.max(d.norm() / r.norm());
            worst_pos = worst_pos.max((p.event.pos_m - b.event.pos_m).norm());
            let sig = |f: &Fix| {
                (f.covariance[(1, 1)] + f.covariance[(2, 2)] + f.covariance[(3, 3)]).sqrt()
            };
            assert!(
                (sig(p) / sig(b) - 1.0).abs() < 1e-6,
                "{} vs {} at {}: {:?} / {:?}",
                sig(p),
                sig(b),
                p.epoch,
                p.sources
                    .iter()
                    .map(|s| (s.used, s.sigma_m))
                    .collect::<Vec<_>>(),
                b.sources
                    .iter()
                    .map(|s| (s.used, s.sigma_m))
                    .collect::<Vec<_>>()
            );
            assert_eq!(p.dof, b.dof);
        }
        eprintln!("{}: {} fixes, worst |dr|/|r| = {worst_rel:.3e}, worst position difference {worst_pos:.3e} m", sc.name, pulsar.len());
        assert!(worst_rel <= 1e-9, "{}: {worst_rel:e}", sc.name);
    }
}

#[test]
fn two_pulsars_and_three_beacons_make_a_frame() {
    let mut sc = BeaconScenario::lunar(false).unwrap();
    let pulsars: Vec<Source> = six_msp_set().into_iter().take(2).collect();
    sc.sources.truncate(3);
    sc.sources.extend(pulsars);
    sc.name = "mixed".into();
    sc.noise_s = 0.0;
    let sim = sc.build().unwrap();
    let fixes = valid(interior(&sim, solve(&sim, window(10.0, 4), 10.0), 10.0));
    let worst = worst_error_m(&sim, &fixes);
    let with_all = fixes
        .iter()
        .filter(|f| f.sources.iter().all(|s| s.used))
        .count();
    eprintln!("mixed: {} valid fixes ({with_all} with all five sources), worst position error {worst:.3e} m", fixes.len());
    assert!(with_all > 50, "{with_all}");
    assert!(worst < 1e-3, "{worst:e}");
    // And with 1 ns noise the errors match the covariance.
    let mut sc = sc;
    sc.noise_s = 1e-9;
    sc.seed = 5;
    let sim = sc.build().unwrap();
    let fixes = valid(interior(&sim, solve(&sim, window(10.0, 4), 10.0), 10.0));
    let st = monte_carlo(&sim, &fixes, 10.0, 4);
    report("mixed, 1 ns", fixes.len(), &st);
    assert!(
        (0.9..=1.1).contains(&st.rms_over_sigma),
        "{}",
        st.rms_over_sigma
    );
    assert!(
        (0.9..=1.1).contains(&st.rms_over_crb),
        "{}",
        st.rms_over_crb
    );
}

fn lunar_elements(a_m: f64, e: f64, epoch: Tdb) -> OrbitElements {
    OrbitElements {
        a_m,
        e,
        i_rad: 1.0,
        raan_rad: 0.0,
        argp_rad: 0.0,
        mean_anomaly_rad: 0.0,
        epoch,
    }
}

#[test]
fn bad_beacons_are_refused_at_configuration() {
    let eph = Arc::new(Ephemeris::embedded());
    let origin = Tdb::from_mjd(60800, Dd::ZERO);
    let ctx = Arc::new(BeaconContext::cislunar(eph.clone(), origin));
    let kepler = |a, e, ctx: &Arc<BeaconContext>| {
        Beacon::new(
            "B",
            WorldLineSpec::Kepler {
                central: CentralBody::MOON,
                elements: lunar_elements(a, e, ctx.time_origin),
            },
            BeaconClock::ideal(1e-3),
            ctx.clone(),
            &[],
            0.0,
            3600.0,
        )
    };
    assert!(kepler(6.0e6, 0.5, &ctx).is_ok());
    for (a, e) in [
        (6.0e6, 1.0),
        (6.0e6, 1.3),
        (-6.0e6, 0.1),
        (6.0e6, f64::NAN),
        (f64::NAN, 0.1),
    ] {
        let err = kepler(a, e, &ctx).unwrap_err();
        assert!(matches!(err, BeaconError::NoOrbit { .. }), "{err}");
        eprintln!("a = {a}, e = {e}: {err}");
    }
    // A run outside the ephemeris (DE421 2024..2034) for the Moon.
    let late = Arc::new(BeaconContext::cislunar(
        eph.clone(),
        Tdb::from_mjd(66000, Dd::ZERO),
    ));
    let err = kepler(6.0e6, 0.1, &late).unwrap_err();
    assert!(matches!(err, BeaconError::OutOfSpan { .. }), "{err}");
    eprintln!("{err}");
    // An SPK segment: inside its span it works, outside it is refused.
    let de421: &[u8] = include_bytes!("../data/ephemeris/de421_2024_2034.bsp");
    let spk = |ctx: &Arc<BeaconContext>, id: i32| {
        Beacon::new(
            "MARS",
            WorldLineSpec::Spk { naif_id: id },
            BeaconClock::ideal(1e-3),
            ctx.clone(),
            &[de421],
            0.0,
            3600.0,
        )
    };
    let mars = spk(&ctx, 4).unwrap();
    let earth_rx = Event {
        ct_m: Dd::from_f64(1000.0 * C_M_PER_S),
        pos_m: eph
            .position_m(Body::Earth, origin.add_seconds(1000.0))
            .unwrap(),
    };
    let p = mars.phase_at(&earth_rx).unwrap();
    assert!(
        (5e10..4e11).contains(&p.emission.range_m),
        "{}",
        p.emission.range_m
    );
    let err = spk(&late, 4).unwrap_err();
    assert!(matches!(err, BeaconError::OutOfSpan { .. }), "{err}");
    eprintln!("{err}");
    assert!(matches!(
        spk(&ctx, 123_456).unwrap_err(),
        BeaconError::NoSegment { .. }
    ));
    // A world-line too fast for the light time to converge.
    let fast = Beacon::new(
        "FAST",
        WorldLineSpec::Inertial {
            pos_m: [Dd::from_f64(1e9), Dd::ZERO, Dd::ZERO],
            vel_m_s: [0.0, 0.6 * C_M_PER_S, 0.0],
        },
        BeaconClock::ideal(1e-3),
        ctx.clone(),
        &[],
        0.0,
        10.0,
    )
    .unwrap_err();
    assert!(
        matches!(fast, BeaconError::BadParameter { what: "speed", .. }),
        "{fast}"
    );
    eprintln!("{fast}");
    // A bad clock.
    let err = Beacon::new(
        "C",
        WorldLineSpec::Kepler {
            central: CentralBody::MOON,
            elements: lunar_elements(6.0e6, 0.1, origin),
        },
        BeaconClock::ideal(0.0),
        ctx.clone(),
        &[],
        0.0,
        10.0,
    )
    .unwrap_err();
    assert!(
        matches!(
            err,
            BeaconError::BadParameter {
                what: "pulse period",
                ..
            }
        ),
        "{err}"
    );
}

#[test]
fn a_light_time_that_does_not_converge_gives_no_fix() {
    let mut sc = BeaconScenario::lunar(false).unwrap();
    sc.duration_s = 300.0;
    sc.noise_s = 0.0;
    let sim = sc.build().unwrap();
    assert!(!solve(&sim, window(10.0, 4), 10.0).is_empty());
    // One Newton step cannot reach 1 ps: every epoch is a NoFix saying so.
    let mut starved = sim.clone();
    let sources: Vec<Source> = sim
        .frame
        .sources()
        .iter()
        .map(|s| {
            let mut b = s.as_beacon().unwrap().clone();
            b.max_light_time_iterations = 1;
            Source::beacon(b).unwrap()
        })
        .collect();
    starved.frame = NullFrame::new(sources).unwrap();
    let cfg = pulsar_nav::engine::NavConfig {
        method: window(10.0, 4),
        fix_interval_s: 10.0,
        origin: pulsar_nav::engine::OriginMode::Absolute,
        max_lead_s: 86_400.0,
        ..Default::default()
    };
    let (outs, _) = common::sim::run(&starved, cfg, &starved.arrivals);
    assert!(!outs.is_empty());
    let mut no_fix = 0;
    for o in &outs {
        match o {
            Output::Fix(f) => panic!(
                "a fix at {} from a light time that did not converge",
                f.epoch
            ),
            Output::NoFix { reason, .. } => {
                let text = reason.to_string();
                if text.contains("light-time iteration did not converge") {
                    no_fix += 1;
                }
            }
        }
    }
    eprintln!(
        "{} of {} epochs: no fix, light time not converged",
        no_fix,
        outs.len()
    );
    assert!(no_fix > 0);
}
