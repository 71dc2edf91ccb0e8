//! The orbit filter on sparse, one-at-a-time pulsar observations of an
//! ISS-like orbit, against an independent truth (zonals to J4, drag with a
//! ±20 % density variation, Sun and Moon; tests/filter_common).

mod filter_common;

use filter_common::*;
use nalgebra::Vector3;
use pulsar_nav::frame::NullFrame;

const DAY: f64 = 86_400.0;
/// ISS ballistic coefficient Cd A / m, m²/kg.
const ISS_B: f64 = 7.9e-3;

/// An initial error of exactly `dx` m and `dv` m/s in seeded directions.
fn initial_error(dx: f64, dv: f64) -> (Vector3<f64>, Vector3<f64>) {
    (
        Vector3::new(0.6, -0.48, 0.64) * dx,
        Vector3::new(-0.36, 0.8, 0.48) * dv,
    )
}

#[test]
fn sextant_like_case() {
    let frame = NullFrame::new(sextant_pulsars()).unwrap();
    let t0 = 1000.0;
    let dur = 2.2 * DAY;
    let truth = Truth::iss(t0, dur + 3600.0, 30.0, ISS_B, None);
    let sched = interleaved(&[33, 30, 13, 2], t0 + 600.0, dur - 600.0, 7);
    let arrivals = toas(&truth, &frame, &sched, 1e-6, 5e-6, 8);
    assert_eq!(arrivals.len(), 78);
    let (dx, dv) = initial_error(50e3, 5.0);
    let start = truth.clock_s(t0);
    let f = orbit_filter(&truth, start, dx, dv, 50e3 / 3f64.sqrt(), 5.0 / 3f64.sqrt());
    let (fixes, _) = run_filter(&frame, f, &arrivals, 600.0);
    let s = score(&truth, &fixes);
    let hours = |x: &Scored| (x.clock_s - start) / 3600.0;
    let after = |h: f64| s.iter().filter(move |x| hours(x) >= h);
    let worst_after_7_5h = after(7.5).map(|x| x.err.norm()).fold(0.0, f64::max);
    let steady: Vec<_> = s.iter().filter(|x| hours(x) >= 26.4).collect();
    let steady_rms =
        (steady.iter().map(|x| x.err.norm_squared()).sum::<f64>() / steady.len() as f64).sqrt();
    let nees = s.iter().map(|x| x.nees3).sum::<f64>() / s.len() as f64;
    let first_below_10km = s.iter().find(|x| x.err.norm() < 10e3).map(hours);
    eprintln!(
        "fixes {} first<10km {:?} h worst after 7.5 h {:.0} m steady RMS {:.0} m NEES/3 {:.2}",
        s.len(),
        first_below_10km,
        worst_after_7_5h,
        steady_rms,
        nees
    );
    for x in s.iter().step_by(12) {
        eprintln!(
            "{:6.1} h err {:8.0} m sigma {:8.0} m nees {:.2}",
            hours(x),
            x.err.norm(),
            x.sigma3d,
            x.nees3
        );
    }
    assert!(worst_after_7_5h < 10e3, "{worst_after_7_5h}");
    assert!(steady_rms <= 1.7e3, "{steady_rms}");
    assert!((0.5..=1.5).contains(&nees), "{nees}");
}
