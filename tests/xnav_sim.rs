//! The X-ray navigation simulator: the truth dynamics (RK4 against Kepler,
//! each force against hand computations), the observation schedule (counts,
//! σ distribution) and the SEXTANT-like data set (78 TOAs, exact against
//! the truth world-line to the noise).

use std::sync::Arc;

use nalgebra::Vector3;

use pulsar_nav::dd::Dd;
use pulsar_nav::ephemeris::{Body, Ephemeris};
use pulsar_nav::params::{load_params_file, nav_setup, NODE_NAME};
use pulsar_nav::sim::dynamics::{
    drag_acceleration, third_body_acceleration, zonal_acceleration, Atmosphere, IntegratedOrbit,
    TruthForces, EGM96_R_M, GM_MOON, J2, J3, J4,
};
use pulsar_nav::sim::xnav::{
    iss_elements, iss_truth_orbit, sextant_case, simulate_sextant, xnav_pulsars,
    SEXTANT_DURATION_S, XNAV_TIME_ORIGIN_MJD,
};
use pulsar_nav::sim::{Beam, KeplerOrbit, Scenario, Schedule, Simulation, WorldLine, GM_EARTH};
use pulsar_nav::source::SourceId;
use pulsar_nav::timescale::Tdb;

fn origin() -> Tdb {
    Tdb::from_mjd(XNAV_TIME_ORIGIN_MJD, Dd::ZERO)
}

fn iss_start() -> (Vector3<f64>, Vector3<f64>) {
    let (r, v, _) = KeplerOrbit::new(iss_elements())
        .unwrap()
        .relative_state(Dd::ZERO);
    (Vector3::new(r[0].to_f64(), r[1].to_f64(), r[2].to_f64()), v)
}

/// Largest position error of a two-body RK4 integration against Kepler over
/// a day, sampled off the nodes too (interpolation included).
fn kepler_error(step_s: f64) -> f64 {
    let (r0, v0) = iss_start();
    let kepler = KeplerOrbit::new(iss_elements()).unwrap();
    let o = IntegratedOrbit::integrate(&TruthForces::two_body(origin()), r0, v0, 86_400.0, step_s)
        .unwrap();
    let mut worst: f64 = 0.0;
    for i in 0..=400 {
        let t = Dd::from_f64(i as f64 * 215.97);
        let (r, v, _) = o.at(t);
        let (rk, vk, _) = kepler.relative_state(t);
        let rk = Vector3::new(rk[0].to_f64(), rk[1].to_f64(), rk[2].to_f64());
        worst = worst.max((r - rk).norm());
        assert!(
            (v - vk).norm() < 1e-2,
            "{step_s}: velocity off by {}",
            (v - vk).norm()
        );
    }
    worst
}

#[test]
fn rk4_matches_kepler_and_is_fourth_order() {
    let e: Vec<f64> = [2.0, 4.0, 8.0].iter().map(|&h| kepler_error(h)).collect();
    eprintln!(
        "RK4 vs Kepler over 1 day: step 2 s {:.3e} m, 4 s {:.3e} m, 8 s {:.3e} m",
        e[0], e[1], e[2]
    );
    // The truth step keeps the integrator below a centimetre per day, far
    // below the forces it models (J2 moves the orbit by tens of km a day).
    assert!(e[0] < 1e-2, "{}", e[0]);
    // Fourth order: RK4's phase error grows as h^4 t; over ~100 radians its
    // energy error (h^5 per orbit) adds an along-track drift ~ h^5 t^2, so a
    // doubled step multiplies the error by between 2^4 and 2^5.
    for w in e.windows(2) {
        let ratio = w[1] / w[0];
        assert!((16.0..32.0).contains(&ratio), "ratio {ratio}");
    }
}

#[test]
fn zonal_terms_match_hand_computations() {
    let mu = GM_EARTH;
    let r = 7.0e6;
    let j = |k: usize| {
        let mut c = [0.0; 3];
        c[k] = [J2, J3, J4][k];
        c
    };
    let eq = Vector3::new(r, 0.0, 0.0);
    let pole = Vector3::new(0.0, 0.0, r);
    // Closed forms evaluated by hand (python) at 7000 km:
    // J2 equator -3/2 J2 mu R^2/r^4, pole 3 J2 mu R^2/r^4;
    // J3 equator (z) 3/2 J3 mu R^3/r^5, pole 4 J3 mu R^3/r^5;
    // J4 equator (x) 15/8 J4 mu R^4/r^6, pole 5 J4 mu R^4/r^6.
    let cases = [
        (0, eq, Vector3::new(-0.010_967_387_592_781_22, 0.0, 0.0)),
        (0, pole, Vector3::new(0.0, 0.0, 0.021_934_775_185_562_44)),
        (1, eq, Vector3::new(0.0, 0.0, -2.337_741_634_781_661e-5)),
        (1, pole, Vector3::new(0.0, 0.0, -6.233_977_692_751_097e-5)),
        (2, eq, Vector3::new(-1.702_705_537_408_347e-5, 0.0, 0.0)),
        (2, pole, Vector3::new(0.0, 0.0, -4.540_548_099_755_591e-5)),
    ];
    for (k, at, want) in cases {
        let a = zonal_acceleration(mu, EGM96_R_M, &j(k), &at);
        assert!(
            (a - want).norm() < 1e-12 * want.norm() + 1e-22,
            "J{}: {a:?} vs {want:?}",
            k + 2
        );
    }
    // A general point: Vallado's Cartesian closed forms (typed
    // independently of the Legendre-gradient code) and a numerical gradient
    // of the potential U = -mu/r sum J_n (R/r)^n P_n(z/r).
    let p: Vector3<f64> = Vector3::new(3.1e6, -4.4e6, 4.9e6);
    let (x, y, z) = (p.x, p.y, p.z);
    let rn = p.norm();
    let re = EGM96_R_M;
    let z2 = z * z / (rn * rn);
    let c2 = -1.5 * J2 * mu * re * re / rn.powi(5);
    let a2 = Vector3::new(
        c2 * x * (1.0 - 5.0 * z2),
        c2 * y * (1.0 - 5.0 * z2),
        c2 * z * (3.0 - 5.0 * z2),
    );
    let c3 = -2.5 * J3 * mu * re.powi(3) / rn.powi(7);
    let a3 = Vector3::new(
        c3 * x * (3.0 * z - 7.0 * z * z2),
        c3 * y * (3.0 * z - 7.0 * z * z2),
        c3 * (6.0 * z * z - 7.0 * z * z * z2 - 0.6 * rn * rn),
    );
    let c4 = 15.0 / 8.0 * J4 * mu * re.powi(4) / rn.powi(7);
    let a4 = Vector3::new(
        c4 * x * (1.0 - 14.0 * z2 + 21.0 * z2 * z2),
        c4 * y * (1.0 - 14.0 * z2 + 21.0 * z2 * z2),
        c4 * z * (5.0 - 70.0 / 3.0 * z2 + 21.0 * z2 * z2),
    );
    for (k, want) in [a2, a3, a4].into_iter().enumerate() {
        let a = zonal_acceleration(mu, re, &j(k), &p);
        let rel = (a - want).norm() / want.norm();
        assert!(rel < 1e-12, "J{}: relative difference {rel:e}", k + 2);
        let u = |q: Vector3<f64>| {
            let r = q.norm();
            let s = q.z / r;
            let pn = [
                0.5 * (3.0 * s * s - 1.0),
                0.5 * (5.0 * s * s * s - 3.0 * s),
                (35.0 * s.powi(4) - 30.0 * s * s + 3.0) / 8.0,
            ][k];
            -mu / r * [J2, J3, J4][k] * (re / r).powi(k as i32 + 2) * pn
        };
        let h = 1.0;
        let grad = Vector3::from_fn(|i, _| {
            let mut e = Vector3::zeros();
            e[i] = h;
            (u(p + e) - u(p - e)) / (2.0 * h)
        });
        let rel = (a - grad).norm() / want.norm();
        assert!(rel < 1e-6, "J{}: gradient of U differs by {rel:e}", k + 2);
    }
}

#[test]
fn drag_and_third_body_match_hand_computations() {
    // 400 km on the x axis, 7670 m/s along y: the co-rotating air moves at
    // omega r = 494.27 m/s, so v_r = 7175.730455 m/s; delta = +0.2 exactly
    // (one term with phase pi/2 at t = 0): rho = 1.2 * 2.803e-12;
    // a = -1/2 * 0.01 * rho * v_r^2 = -8.659774470e-7 m/s^2 (python).
    let atm = Atmosphere {
        rho0_kg_m3: 2.803e-12,
        h0_m: 400e3,
        scale_height_m: 58_515.0,
        amplitude: 0.2,
        terms: vec![(1.0, 1000.0, std::f64::consts::FRAC_PI_2)],
    };
    let r = Vector3::new(6_378_137.0 + 400e3, 0.0, 0.0);
    let v = Vector3::new(0.0, 7670.0, 0.0);
    let a = drag_acceleration(&atm, 0.01, 0.0, &r, &v);
    let want = -8.659_774_470_161_421e-7;
    assert!((a.y / want - 1.0).abs() < 1e-12, "{a:?}");
    assert!(a.x.abs() < 1e-25 && a.z.abs() < 1e-25);
    // One scale height up: 1/e of the density, a quarter period later
    // delta = 0 (sin(pi) = 0).
    let up = Vector3::new(r.x + 58_515.0, 0.0, 0.0);
    let rho = atm.density(up.norm(), 250.0);
    assert!(
        (rho / (2.803e-12 / std::f64::consts::E) - 1.0).abs() < 1e-12,
        "{rho}"
    );
    // The seeded variation stays within ±20 % and uses most of it.
    let seeded = Atmosphere::seeded(0.2, 7);
    let d: Vec<f64> = (0..20_000)
        .map(|i| seeded.variation(i as f64 * 60.0))
        .collect();
    let (lo, hi) = d
        .iter()
        .fold((f64::MAX, f64::MIN), |(a, b), &x| (a.min(x), b.max(x)));
    assert!(lo >= -0.2 && hi <= 0.2, "{lo} {hi}");
    assert!(hi - lo > 0.2, "variation only spans {lo}..{hi}");
    assert_ne!(Atmosphere::seeded(0.2, 8), seeded);
    // The Moon at 384 400 km on the x axis, the satellite at 7000 km on it:
    // GM (1/(s - r)^2 - 1/s^2) = 1.2422604020e-6 m/s^2 (python).
    let s = Vector3::new(3.844e8, 0.0, 0.0);
    let a = third_body_acceleration(GM_MOON, &s, &Vector3::new(7.0e6, 0.0, 0.0));
    assert!(
        (a.x / 1.242_260_401_960_811_5e-6 - 1.0).abs() < 1e-9,
        "{a:?}"
    );
    // Perpendicular to the line: the tidal pull is -GM r / s^3 (to 1e-4).
    let a = third_body_acceleration(GM_MOON, &s, &Vector3::new(0.0, 7.0e6, 0.0));
    let want = -GM_MOON * 7.0e6 / 3.844e8f64.powi(3);
    assert!((a.y / want - 1.0).abs() < 1e-3, "{} vs {want}", a.y);
}

#[test]
fn truth_orbit_precesses_like_j2_and_rides_the_ephemeris_earth() {
    let eph = Arc::new(Ephemeris::embedded());
    let o = iss_truth_orbit(eph.clone(), origin(), 86_400.0, 1).unwrap();
    // The ascending node regresses at -3/2 n J2 (R/p)^2 cos i (about
    // -5°/day for the ISS); J4, the Moon and the Sun change it by < 1 %.
    let node = |t: f64| {
        let g = o.geocentric(Dd::from_f64(t));
        let r = Vector3::from_fn(|i, _| g.pos_m[i].to_f64());
        let h = r.cross(&g.vel_m_s);
        h.x.atan2(-h.y)
    };
    let el = iss_elements();
    let n = (GM_EARTH / el.a_m.powi(3)).sqrt();
    let p = el.a_m * (1.0 - el.e * el.e);
    let want = -1.5 * n * J2 * (EGM96_R_M / p).powi(2) * el.i_rad.cos() * 86_400.0;
    let got = node(86_400.0) - node(0.0);
    eprintln!(
        "node drift over a day: {:.4}° (J2 secular {:.4}°)",
        got.to_degrees(),
        want.to_degrees()
    );
    assert!((got / want - 1.0).abs() < 0.03, "{got} vs {want}");
    // The world-line is the ephemeris' Earth plus the geocentric orbit.
    for t in [0.0, 40_000.0, 86_400.0] {
        let td = Dd::from_f64(t);
        let earth = eph
            .position_m(Body::Earth, origin().add_seconds(t))
            .unwrap();
        let s = o.state(td);
        let g = o.geocentric(td);
        let x = Vector3::from_fn(|i, _| (s.pos_m[i] - g.pos_m[i]).to_f64());
        assert!((x - earth).norm() < 1e-3, "{t}: {}", (x - earth).norm());
        let c = o.central_body(td).unwrap();
        assert!((s.vel_m_s - c.vel_m_s - g.vel_m_s).norm() < 1e-9);
        let r = Vector3::from_fn(|i, _| g.pos_m[i].to_f64()).norm();
        assert!((r - 6.778e6).abs() < 25e3, "{t}: r = {r}");
    }
    // The velocity is the derivative of the barycentric position: central
    // differences over ±0.5 s are good to h²/6 |jerk| = 4e-4 m/s in LEO (the
    // ephemeris' own jitter, ~1 mm, adds 1e-5 m/s at this step).
    let t = Dd::from_f64(12_345.6);
    let h = 0.5;
    let (a, b) = (o.state(t.add_f64(h)), o.state(t.add_f64(-h)));
    let num = Vector3::from_fn(|i, _| (a.pos_m[i] - b.pos_m[i]).to_f64() / (2.0 * h));
    assert!(
        (num - o.state(t).vel_m_s).norm() < 1e-3,
        "{}",
        (num - o.state(t).vel_m_s).norm()
    );
}

/// Each arrival's error: (clock − noiseless clock at its true reception) /
/// its σ, and the same seen from the truth world-line (the phase of pulse k
/// at the event the noisy reading maps to, in seconds, over σ).
fn normalised_errors(sim: &Simulation) -> (Vec<f64>, Vec<f64>) {
    let wl = sim.truth.worldline();
    let mut by_clock = Vec::new();
    let mut by_phase = Vec::new();
    for (i, a) in sim.arrivals.iter().enumerate() {
        let t = sim.truth.arrival_t_s(i).unwrap();
        let beam = Beam::of(sim.frame.source(a.source));
        let k = a.pulse.unwrap();
        // The simulator solved pulse k exactly.
        assert!(beam.residual_s(wl, k, t).abs() < 1e-12);
        let clean = sim.truth.clock_at_t(t).unwrap();
        by_clock.push((a.clock - clean).seconds_f64() / a.sigma_s);
        let seen = sim.truth.at_clock(a.clock).unwrap();
        by_phase.push(beam.residual_s(wl, k, seen.t_s) / a.sigma_s);
    }
    (by_clock, by_phase)
}

fn rms(x: &[f64]) -> f64 {
    (x.iter().map(|v| v * v).sum::<f64>() / x.len() as f64).sqrt()
}

#[test]
fn sextant_data_set_has_78_toas_and_honest_sigmas() {
    let sim = simulate_sextant(1).unwrap();
    assert_eq!(sim.arrivals.len(), 78);
    let count = |i| {
        sim.arrivals
            .iter()
            .filter(|a| a.source == SourceId(i))
            .count()
    };
    assert_eq!([count(0), count(1), count(2), count(3)], [33, 30, 13, 2]);
    let names: Vec<&str> = sim
        .frame
        .sources()
        .iter()
        .map(|s| s.name.as_str())
        .collect();
    assert_eq!(
        names,
        ["J0218+4232", "B1821-24", "J0030+0451", "J0437-4715"]
    );
    let sig: Vec<f64> = sim.arrivals.iter().map(|a| a.sigma_s).collect();
    assert!(sig.iter().all(|s| (1e-6..=5e-6).contains(s)), "{sig:?}");
    let mean = sig.iter().sum::<f64>() / 78.0;
    // Uniform on [1, 5] µs: mean 3 µs, sd of the mean 0.13 µs.
    assert!((mean - 3e-6).abs() < 0.5e-6, "{mean}");
    // Within 2.2 days, one TOA per 2437 s dwell at its midpoint.
    let t: Vec<f64> = (0..78)
        .map(|i| sim.truth.arrival_t_s(i).unwrap().to_f64())
        .collect();
    let dwell = SEXTANT_DURATION_S / 78.0;
    for (j, tj) in t.iter().enumerate() {
        let lag = tj - (j as f64 + 0.5) * dwell;
        assert!((0.0..0.01).contains(&lag), "{j}: {lag}");
    }
    assert!(t[77] < SEXTANT_DURATION_S);
    let (by_clock, by_phase) = normalised_errors(&sim);
    let (a, b) = (rms(&by_clock), rms(&by_phase));
    eprintln!("SEXTANT-like set: mean sigma {:.3} us, RMS error/sigma {a:.3} (clock), {b:.3} (truth world-line)", mean * 1e6);
    // chi-square with 78 dof: RMS/σ = 1 ± 0.08 (1σ).
    assert!((0.75..1.25).contains(&a), "{a}");
    // Seen from the world-line the error is the same to the Doppler factor.
    for (x, y) in by_clock.iter().zip(&by_phase) {
        assert!((x - y).abs() < 1e-4 * x.abs().max(1.0), "{x} {y}");
    }
    // The receiver is 400 km up, at 7.67 km/s, about the ephemeris' Earth.
    for i in [0, 40, 77] {
        let ts = sim.truth.arrival_t_s(i).unwrap();
        let (r, v) = sim.truth.relative_to_central_at_t(ts).unwrap();
        assert!((r.norm() - 6.778e6).abs() < 25e3, "{}", r.norm());
        assert!((v.norm() - 7.67e3).abs() < 30.0, "{}", v.norm());
    }
    // Same seed, same data; another seed, other data.
    assert_eq!(simulate_sextant(1).unwrap().arrivals, sim.arrivals);
    assert_ne!(simulate_sextant(2).unwrap().arrivals, sim.arrivals);
}

#[test]
fn round_robin_sigma_distribution_and_noise_over_a_day() {
    let (sc, _) = sextant_case(3).unwrap();
    let sc: Scenario = sc.sources(xnav_pulsars()).duration_s(86_400.0);
    let sim = Schedule::round_robin(60.0).simulate(&sc).unwrap();
    assert_eq!(sim.arrivals.len(), 1440);
    for i in 0..5 {
        assert_eq!(
            sim.arrivals
                .iter()
                .filter(|a| a.source == SourceId(i))
                .count(),
            288
        );
    }
    // In turn: arrival j is source j mod 5.
    assert!(sim
        .arrivals
        .iter()
        .enumerate()
        .all(|(j, a)| a.source == SourceId(j % 5)));
    let sig: Vec<f64> = sim.arrivals.iter().map(|a| a.sigma_s * 1e6).collect();
    let n = sig.len() as f64;
    let mean = sig.iter().sum::<f64>() / n;
    let var = sig.iter().map(|s| (s - mean).powi(2)).sum::<f64>() / (n - 1.0);
    // Uniform on [1, 5]: mean 3 (±0.03 1σ), variance 16/12 = 1.333 (±0.04).
    assert!((mean - 3.0).abs() < 0.12, "{mean}");
    assert!((var / (16.0 / 12.0) - 1.0).abs() < 0.1, "{var}");
    // Each quarter of [1, 5] µs holds a quarter of them (±4σ of a binomial).
    for q in 0..4 {
        let lo = 1.0 + q as f64;
        let k = sig.iter().filter(|s| (lo..lo + 1.0).contains(*s)).count() as f64;
        assert!(
            (k - 360.0).abs() < 4.0 * (1440.0f64 * 0.25 * 0.75).sqrt(),
            "{q}: {k}"
        );
    }
    let (by_clock, _) = normalised_errors(&sim);
    let r = rms(&by_clock);
    let m = by_clock.iter().sum::<f64>() / n;
    eprintln!("round-robin 1 day: {n} TOAs, RMS error/sigma {r:.4}, mean {m:.4}");
    assert!((r - 1.0).abs() < 0.08, "{r}");
    assert!(m.abs() < 4.0 / n.sqrt(), "{m}");
}

#[test]
fn xnav_iss_file_is_the_xnav_set() {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("launch_params/xnav_iss.yaml");
    let s = nav_setup(&load_params_file(path, NODE_NAME).unwrap()).unwrap();
    let want = xnav_pulsars();
    assert_eq!(s.sources.len(), 5);
    for (a, b) in s.sources.iter().zip(&want) {
        assert_eq!(a.name, b.name);
        assert_eq!(a.spin, b.spin);
        let d = (a.nhat() - b.nhat()).norm();
        assert!(d < 1e-15, "{}: {d:e}", a.name);
    }
    // Periods as the catalogue has them (P0 of J0218+4232 and B1937+21;
    // 1/F0 of the others to 1e-12 relative).
    let p: Vec<f64> = want.iter().map(|s| s.period_s()).collect();
    for (got, cat) in p.iter().zip([
        0.00232309053151224,
        1.0 / 327.40559048006,
        1.0 / 205.530699110769,
        1.0 / 173.6879458121843,
        0.00155780656108493,
    ]) {
        assert!((got / cat - 1.0).abs() < 1e-14, "{got} vs {cat}");
    }
}

#[test]
fn bad_schedule_and_scenario_values_are_errors() {
    let eph = Arc::new(Ephemeris::embedded());
    assert!(Scenario::xnav_iss(eph.clone(), origin(), -1.0, 1).is_err());
    assert!(Scenario::xnav_iss(eph, origin(), f64::NAN, 1).is_err());
    let (sc, sched) = sextant_case(1).unwrap();
    for bad in [
        Schedule::round_robin(0.0),
        Schedule::round_robin(3.0 * SEXTANT_DURATION_S),
        sched.clone().sigma_range_s(2e-6, 1e-6),
        Schedule::weighted(vec![1, 2], 100.0),
    ] {
        let e = bad.simulate(&sc).unwrap_err().to_string();
        assert!(
            e.contains("dwell") || e.contains("sigma") || e.contains("visits"),
            "{e}"
        );
    }
    let mut spurious = sc.clone();
    spurious.faults.spurious_rate_hz = 0.1;
    assert!(sched
        .simulate(&spurious)
        .unwrap_err()
        .to_string()
        .contains("spurious"));
}

#[test]
fn simulate_cli_writes_the_sextant_bag_and_refuses_bad_values() {
    let bin = env!("CARGO_BIN_EXE_pulsar-nav");
    let d = std::env::temp_dir().join(format!("pulsar-nav-xnav-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    let out = d.join("s.mcap");
    let run = |args: &[&str]| std::process::Command::new(bin).args(args).output().unwrap();
    let o = run(&[
        "simulate",
        "--scenario",
        "xnav-sextant",
        "-o",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(text.contains("78 arrivals of 4 sources"), "{text}");
    let fb = pulsar_nav::offline::fixes::read_truth(&out).unwrap();
    assert!(fb.len() > 1000);
    let o = run(&[
        "simulate",
        "--scenario",
        "xnav-iss",
        "--schedule",
        "round-robin",
        "--dwell-s",
        "600",
        "--toa-per-dwell",
        "--duration-s",
        "6000",
        "-o",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(String::from_utf8_lossy(&o.stdout).contains("10 arrivals of 5 sources"));
    for (args, want) in [
        (vec!["--scenario", "xnav-iss"], "--schedule"),
        (
            vec![
                "--scenario",
                "xnav-iss",
                "--schedule",
                "round-robin",
                "--dwell-s",
                "600",
            ],
            "--toa-per-dwell",
        ),
        (
            vec![
                "--scenario",
                "xnav-iss",
                "--schedule",
                "round-robin",
                "--toa-per-dwell",
            ],
            "--dwell-s",
        ),
        (
            vec![
                "--scenario",
                "xnav-iss",
                "--schedule",
                "round-robin",
                "--toa-per-dwell",
                "--dwell-s=-5",
            ],
            "dwell",
        ),
        (
            vec![
                "--scenario",
                "xnav-iss",
                "--schedule",
                "weighted",
                "--toa-per-dwell",
                "--dwell-s",
                "60",
            ],
            "--visits",
        ),
        (
            vec!["--scenario", "xnav-sextant", "--sigma-min-s", "0"],
            "sigma",
        ),
        (vec!["--scenario", "leo", "--dwell-s", "60"], "--schedule"),
    ] {
        let mut a = vec!["simulate"];
        a.extend(args.iter());
        a.extend(["-o", out.to_str().unwrap()]);
        let o = run(&a);
        assert!(!o.status.success(), "{a:?} succeeded");
        let e = String::from_utf8_lossy(&o.stderr);
        assert!(e.contains(want), "{a:?}: {e}");
    }
    std::fs::remove_dir_all(d).ok();
}

/// Synthetic fixes about the SEXTANT truth with known errors in radial /
/// in-track / cross-track: the report reads them back in that frame.
#[test]
fn report_reads_errors_in_ric_about_the_earth() {
    use pulsar_nav::bag::{BagWriter, Qos};
    use pulsar_nav::msg::{ClockReading, CoordinateTime, NavFix};
    use pulsar_nav::offline::report::{make_report, LocalFrame};
    use pulsar_nav::offline::simulate::{write_simulation, SimBagOptions};
    use pulsar_nav::source::C_M_PER_S;
    use pulsar_nav::time::{ClockTime, AS_PER_S};
    use rand::SeedableRng;
    use rand_distr::{Distribution, StandardNormal};

    let d = std::env::temp_dir().join(format!("pulsar-nav-xnav-report-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    let sim = simulate_sextant(1).unwrap();
    let arrivals = d.join("arrivals.mcap");
    // Truth every 2 s, as `simulate` writes a 2.2-day run.
    let opts = SimBagOptions {
        truth_interval_s: 2.0,
        ..SimBagOptions::default()
    };
    write_simulation(&sim, &arrivals, &opts, &mut |_, _| {}).unwrap();
    // σ radial 100 m, in-track 1 km, cross-track 300 m.
    let sig = Vector3::new(100.0, 1000.0, 300.0);
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
    let fixes = d.join("fixes.mcap");
    let mut w = BagWriter::create(&fixes).unwrap();
    let tf = w.add_topic::<NavFix>("/fix", Qos::DEFAULT).unwrap();
    let n = 104;
    for k in 1..=n {
        let c = ClockTime::from_attos(i128::from(k) * 1800 * AS_PER_S);
        let tr = sim.truth.at_clock(c).unwrap();
        let (r, v) = sim.truth.relative_to_central_at_t(tr.t_s).unwrap();
        // The RIC axes by their definition, rows R, I, C.
        let rr = r.normalize();
        let cc = r.cross(&v).normalize();
        let ii = cc.cross(&rr);
        let a = nalgebra::Matrix3::from_rows(&[rr.transpose(), ii.transpose(), cc.transpose()]);
        let local = Vector3::from_fn(|i, _| {
            let z: f64 = StandardNormal.sample(&mut rng);
            z * sig[i]
        });
        let e = a.transpose() * local;
        let p = a.transpose() * nalgebra::Matrix3::from_diagonal(&sig.component_mul(&sig)) * a;
        let mut cov = [0.0; 16];
        cov[0] = 1.0;
        for i in 0..3 {
            for j in 0..3 {
                cov[4 * (i + 1) + j + 1] = p[(i, j)];
            }
        }
        let x = tr.event.pos_m + e;
        let fix = NavFix {
            epoch: ClockReading::from_clock_time(c).unwrap(),
            t: CoordinateTime::from_seconds_dd(tr.event.ct_m / Dd::from_f64(C_M_PER_S)).unwrap(),
            x: x.x,
            y: x.y,
            z: x.z,
            vx: tr.vel_m_s.x,
            vy: tr.vel_m_s.y,
            vz: tr.vel_m_s.z,
            covariance: cov,
            status: NavFix::OK,
            ..Default::default()
        };
        let ns = (i128::from(k) * 1800 * 1_000_000_000) as u64;
        w.write(&tf, ns, ns, &fix).unwrap();
    }
    w.finish().unwrap();
    let rep = make_report(&fixes, Some(&arrivals), &d.join("report")).unwrap();
    let (frame, stats) = rep.local.expect("about the Earth");
    assert_eq!(frame, LocalFrame::Ric);
    let s3 = rep.stats.unwrap();
    assert_eq!(s3.n, n as usize);
    for k in 0..3 {
        let (rms, rms_sigma) = stats[k];
        // The σ rotate back exactly (the report's Earth is the ephemeris',
        // the test's the world-line's: the same to a millimetre).
        assert!((rms_sigma / sig[k] - 1.0).abs() < 1e-6, "{k}: {rms_sigma}");
        // 104 draws: RMS/σ = 1 ± 0.07.
        assert!((rms / sig[k] - 1.0).abs() < 0.25, "{k}: {rms}");
    }
    let rss = (stats[0].0.powi(2) + stats[1].0.powi(2) + stats[2].0.powi(2)).sqrt();
    assert!(
        (rss / s3.rms_3d_m - 1.0).abs() < 1e-9,
        "{rss} vs {}",
        s3.rms_3d_m
    );
    let (nees, m) = rep.nees.unwrap();
    assert_eq!(m, n as usize);
    assert!((0.7..1.3).contains(&nees), "{nees}");
    let text = std::fs::read_to_string(d.join("report/summary.md")).unwrap();
    assert!(text.contains("| in-track |"), "{text}");
    assert!(
        text.contains("stays below 10 km from 0.00 h after the first fix (clock 1800.0 s)"),
        "{text}"
    );
    let traj = std::fs::read_to_string(d.join("report/trajectory.svg")).unwrap();
    assert!(traj.contains("Orbit about the Earth"));
    assert!(d.join("report/error_ric.svg").is_file());
    if std::env::var_os("KEEP").is_none() {
        std::fs::remove_dir_all(d).ok();
    }
}
