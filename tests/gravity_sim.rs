//! The simulator with the Sun's Shapiro delay, end to end through the CLI:
//! a heliocentric cruise whose line of sight to J1730-2304 passes 5° from
//! the Sun (`simulate --scenario sun-pass --gravity sun`), noise-free, one
//! day, solved with the model the bag declares, is exact to 1 mm at every
//! fix; the same arrivals solved flat (`--propagation flat`) are biased by
//! more than 10 km and the chi-square test flags every fix. Each fix
//! reports the delay it applied per source (`NavFix.sources[].delay_us`).

use std::path::PathBuf;
use std::process::Command;

use nalgebra::Vector3;
use pulsar_nav::dd::Dd;
use pulsar_nav::ephemeris::Ephemeris;
use pulsar_nav::gravity::{PropagationModel, ReceiverSite, SolarSystemDelay};
use pulsar_nav::msg::NavFix;
use pulsar_nav::offline::fixes::read_fixes_bag;
use pulsar_nav::offline::report::fix_errors;
use pulsar_nav::timescale::Tdb;

const BIN: &str = env!("CARGO_BIN_EXE_pulsar-nav");

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!(
        "pulsar-nav-gravity-sim-{}-{name}",
        std::process::id()
    ));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn run(args: &[&str]) -> String {
    let out = Command::new(BIN)
        .args(args)
        .output()
        .expect("run pulsar-nav");
    assert!(
        out.status.success(),
        "pulsar-nav {args:?} failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    format!(
        "{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    )
}

const SOLVE: [&str; 8] = [
    "--method",
    "window",
    "--window-s",
    "600",
    "--degree",
    "2",
    "--fix-interval-s",
    "300",
];

#[test]
fn sun_pass_with_the_solar_delay_is_exact_and_flat_is_biased_and_flagged() {
    let d = tmp("sunpass");
    let arr = d.join("arrivals.mcap");
    let arr_s = arr.to_str().unwrap();
    run(&[
        "simulate",
        "--scenario",
        "sun-pass",
        "--gravity",
        "sun",
        "--noise-s",
        "0",
        "--truth-interval-s",
        "60",
        "-o",
        arr_s,
    ]);

    // The declared model: every fix of the day within 1 mm of the truth.
    let fixes = d.join("sun.mcap");
    let mut a = vec!["solve", arr_s, "-o", fixes.to_str().unwrap()];
    a.extend(SOLVE);
    let out = run(&a);
    assert!(!out.contains("overridden"), "{out}");
    let fb = read_fixes_bag(&fixes).unwrap();
    assert_eq!(
        fb.settings.get("propagation").map(String::as_str),
        Some("sun")
    );
    assert!(!fb.settings.contains_key("propagation_override"));
    // 300-s grid over 86 400 s, less the first and last half-windows.
    assert!(fb.fixes.len() >= 285, "{} fixes", fb.fixes.len());
    assert!(
        fb.fixes.iter().all(|f| f.status == NavFix::OK),
        "a fix not OK"
    );
    let errs = fix_errors(&fb).unwrap();
    assert_eq!(errs.len(), fb.fixes.len());
    let worst = errs
        .iter()
        .map(|e| e.error.fixed_rows::<3>(1).norm())
        .fold(0.0, f64::max);
    let worst_t = errs.iter().map(|e| e.error[0].abs()).fold(0.0, f64::max);
    eprintln!(
        "sun: {} fixes, worst 3-D error {worst:.3e} m, worst c dt {worst_t:.3e} m",
        errs.len()
    );
    assert!(worst < 1e-3, "worst 3-D error {worst} m");
    assert!(worst_t < 1e-3, "worst c dt error {worst_t} m");

    // NavFix.sources[].delay_us: the delay applied, equal to the Sun's
    // delay at the true event (t = 0 at TDB MJD 60800) to 1 ps.
    let eph = Ephemeris::embedded();
    let set = fb
        .source_set
        .clone()
        .expect("the fixes bag has its SourceSet");
    assert_eq!(set.propagation_model, "sun");
    assert_eq!(set.time_origin_mjd, "60800");
    let origin = Tdb::from_mjd(60800, Dd::ZERO);
    let mut largest: f64 = 0.0;
    for (f, e) in fb.fixes.iter().zip(&errs) {
        let (truth, _) = fb.truth_for(e.epoch).unwrap();
        let tdb = Tdb::from_seconds_since_j2000(origin.seconds_since_j2000() + truth.t_s());
        for (r, d) in f.sources.iter().zip(&set.sources) {
            let n = Vector3::from(d.direction_icrs);
            let want = SolarSystemDelay::delay_s(
                &eph,
                PropagationModel::Sun,
                ReceiverSite::OnEarth,
                &n,
                &truth.pos_m,
                tdb,
            )
            .unwrap();
            assert!(
                (r.delay_us * 1e-6 - want).abs() < 1e-12,
                "{}: {} us vs {} us",
                r.source_id,
                r.delay_us,
                want * 1e6
            );
            largest = largest.max(r.delay_us.abs());
        }
    }
    eprintln!("sun: largest delay applied {largest:.3} us");
    assert!((40.0..80.0).contains(&largest), "{largest} us");

    // Forced flat: biased by far more than a km, and flagged.
    let flat = d.join("flat.mcap");
    let mut a = vec![
        "solve",
        arr_s,
        "-o",
        flat.to_str().unwrap(),
        "--propagation",
        "flat",
    ];
    a.extend(SOLVE);
    let out = run(&a);
    assert!(out.contains("overridden: flat (data declare sun)"), "{out}");
    let fb = read_fixes_bag(&flat).unwrap();
    assert_eq!(
        fb.settings.get("propagation_override").map(String::as_str),
        Some("flat (data declare sun)")
    );
    let flagged = fb.fixes.iter().filter(|f| f.status != NavFix::OK).count();
    eprintln!("flat: {flagged} of {} fixes flagged", fb.fixes.len());
    assert_eq!(flagged, fb.fixes.len(), "every flat fix must be flagged");
    assert!(fb
        .fixes
        .iter()
        .all(|f| f.chi2 > 100.0 * f64::from(f.dof.max(1))));
    let errs = fix_errors(&fb).unwrap();
    let best = errs
        .iter()
        .map(|e| e.error.fixed_rows::<3>(1).norm())
        .fold(f64::INFINITY, f64::min);
    eprintln!("flat: smallest 3-D error {best:.0} m");
    assert!(fb
        .fixes
        .iter()
        .all(|f| f.sources.iter().all(|r| r.delay_us == 0.0)));
    assert!(best > 1e3, "flat bias only {best} m");
    let _ = std::fs::remove_dir_all(&d);
}
