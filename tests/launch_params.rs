//! The shipped parameter files (`launch_params/`): each loads, validates and
//! yields the geometry its README states; the paper's files reproduce the
//! built-in source sets; and `simulate`/`solve` accept them.

use std::path::PathBuf;
use std::process::Command;

use pulsar_nav::engine::Method;
use pulsar_nav::frame::NullFrame;
use pulsar_nav::params::{load_params_file, nav_setup, NavSetup, NODE_NAME};
use pulsar_nav::solver::Alignment;
use pulsar_nav::source::{paper_quartet, six_msp_set};

fn file(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("launch_params")
        .join(name)
}

fn setup(name: &str) -> NavSetup {
    nav_setup(&load_params_file(file(name), NODE_NAME).unwrap())
        .unwrap_or_else(|e| panic!("{name}: {e}"))
}

fn dops(s: &NavSetup) -> (f64, f64, f64) {
    let f = NullFrame::new(s.sources.clone()).unwrap();
    let d = f.dops(&vec![true; f.len()]).unwrap();
    (d.gdop, d.pdop, d.tdop)
}

#[test]
fn paper_quartet_file_is_table_1() {
    let s = setup("paper_quartet.yaml");
    let (g, p, t) = dops(&s);
    assert!((g - 189.2).abs() < 0.05, "GDOP {g}");
    assert!((p - 162.5).abs() < 0.05, "PDOP {p}");
    assert!((t - 96.9).abs() < 0.05, "TDOP {t}");
    for (a, b) in s.sources.iter().zip(paper_quartet()) {
        assert_eq!(a.name, b.name);
        assert_eq!(a.spin, b.spin);
        assert!((a.nhat() - b.nhat()).norm() < 1e-15, "{}", a.name);
    }
    assert_eq!(
        s.cfg.method,
        Method::Window {
            width_s: 10.0,
            degree: 2,
            alignment: Alignment::Trailing
        }
    );
    assert_eq!(s.frame_id, "icrs");
}

#[test]
fn six_msp_file_is_the_six_pulsar_set() {
    let s = setup("six_msp.yaml");
    let (g, p, _) = dops(&s);
    assert!((g - 1.436).abs() < 0.001, "GDOP {g}");
    assert!((p - 1.36).abs() < 0.01, "PDOP {p}");
    for (a, b) in s.sources.iter().zip(six_msp_set()) {
        assert_eq!(a.name, b.name);
        assert!((a.period_s() - b.period_s()).abs() < 1e-18);
        assert!((a.nhat() - b.nhat()).norm() < 1e-14, "{}", a.name);
    }
}

#[test]
fn beacon_file_has_six_well_spread_beacons() {
    let s = setup("beacons.yaml");
    assert_eq!(s.sources.len(), 6);
    let (g, p, _) = dops(&s);
    assert!((g - 1.30).abs() < 0.01, "GDOP {g}");
    assert!((p - 1.25).abs() < 0.01, "PDOP {p}");
    assert_eq!(s.sources[5].spin.f0_hz.to_f64(), 2.0e6);
    assert_eq!(s.sources[1].spin.f0_hz.to_f64(), 2500.5);
    assert_eq!(s.default_sigma_s, 1e-9);
    assert_eq!(s.cfg.fix_interval_s, 0.1);
}

#[test]
fn simulate_and_solve_take_the_files() {
    let bin = env!("CARGO_BIN_EXE_pulsar-nav");
    let d = std::env::temp_dir().join(format!("pulsar-nav-lp-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    let arr = d.join("a.mcap");
    let fix = d.join("f.mcap");
    let run = |args: &[&str]| {
        let o = Command::new(bin).args(args).output().unwrap();
        assert!(
            o.status.success(),
            "{args:?}: {}",
            String::from_utf8_lossy(&o.stderr)
        );
        String::from_utf8_lossy(&o.stdout).into_owned()
    };
    let six = file("six_msp.yaml");
    let out = run(&[
        "simulate",
        "--scenario",
        "rest",
        "--params",
        six.to_str().unwrap(),
        "--sample-s",
        "0.5",
        "--duration-s",
        "60",
        "--noise-s",
        "1e-7",
        "-o",
        arr.to_str().unwrap(),
    ]);
    assert!(out.contains("of 6 sources"), "{out}");
    let out = run(&[
        "solve",
        arr.to_str().unwrap(),
        "-o",
        fix.to_str().unwrap(),
        "--params",
        six.to_str().unwrap(),
        "--fix-interval-s",
        "5",
    ]);
    assert!(out.contains("(0 invalid)"), "{out}");
    let fb = pulsar_nav::offline::fixes::read_fixes_bag(&fix).unwrap();
    assert!(fb.fixes.len() >= 8);
    assert!(fb.fixes.iter().all(|f| (f.gdop - 1.436).abs() < 0.001));
    assert_eq!(
        fb.settings["alignment"], "trailing",
        "the file's alignment wins over the offline default"
    );
    std::fs::remove_dir_all(d).ok();
}

#[test]
fn par_files_are_read_relative_to_the_parameter_file() {
    let pint = std::env::var_os("PULSAR_NAV_PINT_DIR")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("data/pint"));
    let d = std::env::temp_dir().join(format!("pulsar-nav-lp-par-{}", std::process::id()));
    std::fs::create_dir_all(d.join("par")).unwrap();
    let names = [
        "J1730-2304",
        "J2322+2057",
        "B0021-72N",
        "B1937+21",
        "J0437-4715",
    ];
    for n in names {
        std::fs::copy(
            pint.join("gbt_6h_10s/par").join(format!("{n}.par")),
            d.join("par").join(format!("{n}.par")),
        )
        .unwrap();
    }
    let list: Vec<String> = names.iter().map(|n| format!("par/{n}.par")).collect();
    let yaml = d.join("p.yaml");
    std::fs::write(
        &yaml,
        format!(
            "pulsar_nav:\n  ros__parameters:\n    sources:\n      par_files: [{}]\n",
            list.join(", ")
        ),
    )
    .unwrap();
    let s = nav_setup(&load_params_file(&yaml, NODE_NAME).unwrap()).unwrap();
    assert_eq!(s.sources.len(), 5);
    assert_eq!(s.sources[0].name, "J1730-2304");
    let want = pulsar_nav::dd::Dd::parse_decimal("123.1072263941893389141943").unwrap();
    assert!(((s.sources[0].spin.f0_hz - want).to_f64()).abs() < 1e-25);
    // A name that does not match its .par is refused.
    std::fs::write(&yaml, format!("pulsar_nav:\n  ros__parameters:\n    sources:\n      par_files: [{}]\n      names: [a, b, c, d, e]\n", list.join(", "))).unwrap();
    let e = nav_setup(&load_params_file(&yaml, NODE_NAME).unwrap())
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("sources.names[0] = \"a\" is invalid: must equal the PSR name \"J1730-2304\""),
        "{e}"
    );
    std::fs::remove_dir_all(d).ok();
}

#[test]
fn docs_ros2_lists_every_parameter_of_the_table() {
    let doc =
        std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/docs/ros2.md")).unwrap();
    for d in pulsar_nav::params::describe() {
        assert!(
            doc.contains(&format!("`{}`", d.name)),
            "docs/ros2.md does not list parameter {}",
            d.name
        );
    }
}

#[test]
fn parkes_8msp_file_is_the_parkes8_scenario() {
    let s = setup("parkes_8msp.yaml");
    let want = pulsar_nav::sim::scenario::parkes_8msp_set();
    assert_eq!(s.sources.len(), 8);
    for (a, b) in s.sources.iter().zip(&want) {
        assert_eq!(a.name, b.name);
        assert!(
            (a.period_s() / b.period_s() - 1.0).abs() < 1e-12,
            "{}",
            a.name
        );
        assert!((a.nhat() - b.nhat()).norm() < 1e-12, "{}", a.name);
    }
    let (site, mask) = s.cfg.visibility.elevation_mask.expect("a mask");
    assert_eq!(mask, 20.0);
    assert_eq!((site.lat_deg, site.lon_deg), (-32.998, 148.263));
    assert!(s.cfg.visibility.occulting.is_empty());
    assert_eq!(s.cfg.visibility.sun_avoidance_deg, None);
    assert_eq!(s.cfg.fix_interval_s, 60.0);
    // All eight together are a good frame (GDOP of a few); the point of the
    // file is the subsets that are up at once.
    let (g, _, _) = dops(&s);
    assert!(g > 1.0 && g < 3.0, "GDOP {g}");
}

#[test]
fn parkes_earth_site_file_runs_the_earth_site_filter_on_a_simulated_day() {
    use pulsar_nav::filter::{InitialFrom, ProcessModel};
    use pulsar_nav::pipeline::{fixes, Pipeline, PipelineConfig};
    use pulsar_nav::sim::observatory::Observatory;
    use pulsar_nav::sim::scenario::Scenario;
    let s = setup("parkes_earth_site.yaml");
    let Method::Filter(f) = s.cfg.method else {
        panic!("{:?}", s.cfg.method)
    };
    assert_eq!(f.process_model, ProcessModel::EarthSite);
    assert_eq!(f.initial_from, InitialFrom::WindowFix);
    let site = nalgebra::Vector3::from(f.initial.site_m);
    assert!((site - Observatory::parkes().ecef_m()).norm() < 0.01);
    for (a, b) in s.sources.iter().zip(paper_quartet()) {
        assert!((a.nhat() - b.nhat()).norm() < 1e-15, "{}", a.name);
    }
    let sim = Scenario::parkes()
        .duration_s(86_400.0)
        .seed(7)
        .build()
        .unwrap();
    let mut pipe = Pipeline::new(PipelineConfig::with_sources(
        s.cfg.clone(),
        s.sources.clone(),
    ))
    .unwrap();
    let fx = fixes(pipe.run(&sim.arrivals, |_| {}));
    assert!(fx.len() >= 140, "{} fixes", fx.len());
    assert!(fx.iter().all(|f| f.status.label() == "ok"));
    let (mut e2, mut s2, mut n) = (0.0, 0.0, 0.0);
    for f in fx.iter().filter(|f| f.epoch.seconds_f64() >= 43_200.0) {
        let t = sim.truth.at_clock(f.epoch).unwrap();
        e2 += (f.event.pos_m - t.event.pos_m).norm_squared();
        s2 += f.covariance.fixed_view::<3, 3>(1, 1).trace();
        n += 1.0;
    }
    let (rms, sigma) = ((e2 / n).sqrt(), (s2 / n).sqrt());
    eprintln!(
        "parkes_earth_site.yaml, 1 day: {} fixes; from 12 h RMS {rms:.0} m, sigma {sigma:.0} m",
        fx.len()
    );
    assert!(sigma < 1.5e3, "sigma {sigma} m");
    // One seed, its errors correlated along the day (seeds 1-8 spread 0.57
    // to 1.63, pooled 1.03): a sanity band; the covariance's honesty is
    // tested over seeds in tests/filter_earth_site.rs.
    assert!(
        (0.3..=2.5).contains(&(rms / sigma)),
        "RMS/sigma {}",
        rms / sigma
    );
}
