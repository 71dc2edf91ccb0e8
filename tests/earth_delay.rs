//! The Earth's own Shapiro delay for receivers off the Earth
//! (`ReceiverSite::Auto`, the default): a satellite in low Earth orbit about
//! the ephemeris' Earth and a heliocentric spacecraft, simulated with
//! `--gravity planets` and no noise, are fixed within 1 mm of the truth
//! with the declared model; the same LEO pulses solved without the Earth's
//! term (`ReceiverSite::OnEarth`, the ground convention) are off by
//! centimetres, and the term the fixes applied is the ~0.3 ns it should be.

use std::path::PathBuf;
use std::process::Command;

use pulsar_nav::cli::simulate::SIM_TIME_ORIGIN_MJD;
use pulsar_nav::dd::Dd;
use pulsar_nav::engine::{Method, NavConfig, OriginMode};
use pulsar_nav::evaluate::{compare, FixError};
use pulsar_nav::gravity::{Propagation, PropagationModel, ReceiverSite};
use pulsar_nav::msg::NavFix;
use pulsar_nav::offline::fixes::read_fixes_bag;
use pulsar_nav::offline::report::fix_errors;
use pulsar_nav::params::propagation::embedded;
use pulsar_nav::pipeline::{fixes, Pipeline, PipelineConfig};
use pulsar_nav::sim::scenario::{Scenario, Simulation};
use pulsar_nav::solver::{Alignment, Fix};
use pulsar_nav::timescale::Tdb;

const BIN: &str = env!("CARGO_BIN_EXE_pulsar-nav");

fn planets(site: ReceiverSite) -> Propagation {
    Propagation::new(
        PropagationModel::SunPlanets,
        embedded(),
        Tdb::from_mjd(SIM_TIME_ORIGIN_MJD, Dd::ZERO),
        site,
    )
}

/// Every pulse, 0.2-s windows of degree 2, a fix per second.
fn solve(sim: &Simulation, propagation: Propagation) -> (Vec<Fix>, Vec<FixError>) {
    let cfg = NavConfig {
        method: Method::Window {
            width_s: 0.2,
            degree: 2,
            alignment: Alignment::Centred,
        },
        fix_interval_s: 1.0,
        origin: OriginMode::Absolute,
        propagation,
        ..NavConfig::default()
    };
    let mut pipe = Pipeline::new(PipelineConfig::with_sources(
        cfg,
        sim.frame.sources().to_vec(),
    ))
    .unwrap();
    let f = fixes(pipe.run(&sim.arrivals, |_| {}));
    let e = compare(&f, |t| {
        sim.truth.at_clock(t).ok().map(|s| (s.event, s.vel_m_s))
    });
    (f, e)
}

fn worst_3d(errs: &[FixError]) -> f64 {
    errs.iter()
        .map(|e| e.error.fixed_rows::<3>(1).norm())
        .fold(0.0, f64::max)
}

#[test]
fn leo_about_the_ephemeris_earth_needs_and_gets_the_earths_term() {
    let sim = Scenario::leo_ephemeris(planets(ReceiverSite::Auto))
        .unwrap()
        .duration_s(20.0)
        .every_pulse()
        .noise_s(0.0)
        .build()
        .unwrap();
    let (auto, auto_e) = solve(&sim, planets(ReceiverSite::Auto));
    assert!(auto.len() >= 18, "{} fixes", auto.len());
    assert_eq!(auto_e.len(), auto.len());
    let worst = worst_3d(&auto_e);
    let worst_t = auto_e.iter().map(|e| e.error[0].abs()).fold(0.0, f64::max);
    eprintln!("LEO, planets, Earth's term (auto): worst 3-D {worst:.2e} m, c dt {worst_t:.2e} m");
    assert!(worst < 1e-3, "{worst}");
    assert!(worst_t < 1e-3, "{worst_t}");

    // Without the Earth's term (the ground convention) the fixes are off.
    let (ground, ground_e) = solve(&sim, planets(ReceiverSite::OnEarth));
    let off = worst_3d(&ground_e);
    eprintln!("LEO, planets, no Earth term: worst 3-D {off:.3e} m");
    assert!(off > 3e-3 && off < 1.0, "{off}");
    // The term applied: ~0.3 ns (2 GM_E/c^3 ln(AU / r(1 - cos)) at 6778 km).
    for (a, g) in auto.iter().zip(&ground) {
        for (sa, sg) in a.sources.iter().zip(&g.sources) {
            let earth = sa.delay_s - sg.delay_s;
            assert!((0.2e-9..0.6e-9).contains(&earth), "{earth:e}");
        }
    }
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!(
        "pulsar-nav-earth-delay-{}-{name}",
        std::process::id()
    ));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn run(args: &[&str]) {
    let out = Command::new(BIN).args(args).output().unwrap();
    assert!(
        out.status.success(),
        "pulsar-nav {args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
}

/// `simulate --gravity planets --noise-s 0`, then `solve` with the declared
/// model: every fix within 1 mm.
fn cli_within_a_millimetre(scenario: &str, sim_extra: &[&str], solve_extra: &[&str]) {
    let d = tmp(scenario);
    let arr = d.join("arrivals.mcap");
    let fixes = d.join("fixes.mcap");
    let (a, f) = (arr.to_str().unwrap(), fixes.to_str().unwrap());
    let mut s = vec![
        "simulate",
        "--scenario",
        scenario,
        "--gravity",
        "planets",
        "--noise-s",
        "0",
        "-o",
        a,
    ];
    s.extend(sim_extra);
    run(&s);
    let mut v = vec!["solve", a, "-o", f];
    v.extend(solve_extra);
    run(&v);
    let fb = read_fixes_bag(&fixes).unwrap();
    assert_eq!(
        fb.settings.get("propagation").map(String::as_str),
        Some("planets")
    );
    assert!(fb.fixes.len() >= 15, "{} fixes", fb.fixes.len());
    assert!(fb.fixes.iter().all(|f| f.status == NavFix::OK));
    let errs = fix_errors(&fb).unwrap();
    let worst = worst_3d(&errs);
    eprintln!(
        "{scenario}, planets, noise-free: {} fixes, worst 3-D {worst:.2e} m",
        errs.len()
    );
    assert!(worst < 1e-3, "{scenario}: {worst}");
    std::fs::remove_dir_all(&d).ok();
}

#[test]
fn simulate_planets_leo_and_heliocentric_are_exact_to_a_millimetre() {
    cli_within_a_millimetre(
        "leo-ephem",
        &["--every-pulse", "--duration-s", "20"],
        &[
            "--method",
            "window",
            "--window-s",
            "0.2",
            "--degree",
            "2",
            "--fix-interval-s",
            "1",
        ],
    );
    cli_within_a_millimetre(
        "helio",
        &["--duration-s", "7200"],
        &[
            "--method",
            "window",
            "--window-s",
            "600",
            "--degree",
            "2",
            "--fix-interval-s",
            "300",
        ],
    );
}
