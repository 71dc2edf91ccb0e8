//! The orbit filter on sparse, one-at-a-time pulsar observations of an
//! ISS-like orbit, against an independent truth (tests/filter_common:
//! zonals to J4 about the pole of date, drag with a ±20 % density
//! variation, Sun and Moon, a proper-time clock): convergence, an outlier,
//! a 6-hour gap, an unmodelled manoeuvre, and observations hours apart.

mod filter_common;

use filter_common::*;
use nalgebra::Vector3;
use pulsar_nav::arrival::Arrival;
use pulsar_nav::filter::FilterConfig;
use pulsar_nav::frame::NullFrame;
use pulsar_nav::solver::{Degradation, Fix, FixStatus, SourceNote};
use pulsar_nav::time::ClockDuration;

const DAY: f64 = 86_400.0;
const T0: f64 = 1000.0;
/// ISS ballistic coefficient Cd A / m, m²/kg.
const ISS_B: f64 = 7.9e-3;

struct Case {
    frame: NullFrame,
    truth: Truth,
    arrivals: Vec<Arrival>,
    start: f64,
}

fn case(manoeuvre: Option<(f64, Vector3<f64>)>, sched: impl Fn(f64) -> Vec<(usize, f64)>) -> Case {
    case_with_drag(ISS_B, manoeuvre, sched)
}

/// [`case`] with the truth's ballistic coefficient `b` (m²/kg; 0: no drag).
fn case_with_drag(
    b: f64,
    manoeuvre: Option<(f64, Vector3<f64>)>,
    sched: impl Fn(f64) -> Vec<(usize, f64)>,
) -> Case {
    let frame = NullFrame::new(sextant_pulsars()).unwrap();
    let dur = 2.2 * DAY;
    let truth = Truth::iss(T0, dur + 3600.0, 30.0, b, manoeuvre);
    let arrivals = toas(&truth, &frame, &sched(dur), 1e-6, 5e-6, 8);
    let start = truth.clock_s(T0);
    Case {
        frame,
        truth,
        arrivals,
        start,
    }
}

fn sextant_schedule(dur: f64) -> Vec<(usize, f64)> {
    interleaved(&[33, 30, 13, 2], T0 + 600.0, dur - 600.0, 7)
}

/// 50 km and 5 m/s of initial error, with the matching sigmas.
fn filter(c: &Case) -> FilterConfig {
    started_off_by(c, 50e3, 5.0, 50e3, 5.0)
}

/// The orbit filter started `dx_m` and `dv_mps` off the truth (in fixed
/// unit directions), with 3-D sigmas `sigma_x_m` and `sigma_v_mps`.
fn started_off_by(
    c: &Case,
    dx_m: f64,
    dv_mps: f64,
    sigma_x_m: f64,
    sigma_v_mps: f64,
) -> FilterConfig {
    let dx = Vector3::new(0.6, -0.48, 0.64) * dx_m;
    let dv = Vector3::new(-0.36, 0.8, 0.48) * dv_mps;
    orbit_filter(
        &c.truth,
        c.start,
        dx,
        dv,
        sigma_x_m / 3f64.sqrt(),
        sigma_v_mps / 3f64.sqrt(),
    )
}

fn hours(c: &Case, s: &Scored) -> f64 {
    (s.clock_s - c.start) / 3600.0
}

fn steady_rms(c: &Case, s: &[Scored]) -> f64 {
    let v: Vec<_> = s.iter().filter(|x| hours(c, x) >= 26.4).collect();
    (v.iter().map(|x| x.err.norm_squared()).sum::<f64>() / v.len() as f64).sqrt()
}

fn mean_nees(s: &[Scored]) -> f64 {
    s.iter().map(|x| x.nees3).sum::<f64>() / s.len() as f64
}

fn flagged(f: &Fix) -> bool {
    matches!(&f.status, FixStatus::Degraded(w) if w.iter().any(|d| matches!(d, Degradation::FitExcluded(_) | Degradation::Chi2 { .. })))
}

#[test]
fn converges_from_one_source_at_a_time() {
    let c = case(None, sextant_schedule);
    assert_eq!(c.arrivals.len(), 78);
    let (fixes, pipe) = run_filter(&c.frame, filter(&c), &c.arrivals, 600.0);
    let s = score(&c.truth, &fixes);
    let last_above = s
        .iter()
        .filter(|x| x.err.norm() >= 10e3)
        .map(|x| hours(&c, x))
        .fold(0.0, f64::max);
    let (srms, nees) = (steady_rms(&c, &s), mean_nees(&s));
    let stats = pipe.navigator().unwrap().filter_stats().unwrap();
    eprintln!(
        "last >= 10 km {last_above:.2} h, steady RMS {srms:.0} m, NEES/3 {nees:.2}, {:?}",
        stats.ekf
    );
    assert_eq!(s.len(), fixes.len());
    assert!(s.len() > 300, "{}", s.len());
    // < 10 km within 7.5 h (the batch orbit determination; the
    // sequential update alone took 10-16 h).
    assert!(last_above > 1.0 && last_above < 7.5, "{last_above}");
    assert!(srms > 100.0 && srms <= 1.7e3, "{srms}");
    assert!((0.5..=1.5).contains(&nees), "{nees}");
    assert!(
        stats.ekf.applied >= 75 && stats.ekf.resets == 0,
        "{:?}",
        stats.ekf
    );
}

#[test]
fn an_outlier_of_100_sigma_is_excluded_and_the_state_is_unharmed() {
    let c = case(None, sextant_schedule);
    let k = 50;
    let mut bad = c.arrivals.clone();
    let shift = 100.0 * bad[k].sigma_s;
    bad[k].clock += ClockDuration::from_seconds_f64(shift).unwrap();
    let mut without = c.arrivals.clone();
    without.remove(k);
    let (with_fixes, pipe) = run_filter(&c.frame, filter(&c), &bad, 600.0);
    let (ref_fixes, _) = run_filter(&c.frame, filter(&c), &without, 600.0);
    assert_eq!(with_fixes.len(), ref_fixes.len());
    let hit = with_fixes
        .iter()
        .find(|f| f.sources.iter().any(|r| r.pulses_in_window > 0 && !r.used))
        .expect("the outlier's fix");
    let r = &hit.sources[bad[k].source.0];
    eprintln!(
        "outlier normalised innovation {:.1}, note {:?}",
        r.normalized, r.note
    );
    assert!(hit.epoch >= bad[k].clock && flagged(hit));
    assert!(matches!(r.note, SourceNote::FitExcluded { .. }));
    assert!(
        r.normalized.abs() > 20.0 && r.normalized.abs() < 100.0,
        "{}",
        r.normalized
    );
    let worst = with_fixes
        .iter()
        .zip(&ref_fixes)
        .map(|(a, b)| (a.event.pos_m - b.event.pos_m).norm())
        .fold(0.0, f64::max);
    eprintln!("worst difference from the run without the outlier: {worst:.2e} m");
    // Not applied; only the extra stop at its clock reading changes the
    // integrator's steps (sub-mm).
    assert!(worst < 1e-2, "the outlier moved the state by {worst} m");
    assert_eq!(
        pipe.navigator()
            .unwrap()
            .filter_stats()
            .unwrap()
            .ekf
            .rejected,
        1
    );
}

#[test]
fn a_6_hour_gap_only_inflates_the_covariance() {
    let (g0, g1) = (24.0 * 3600.0, 30.0 * 3600.0);
    let c = case(None, |dur| {
        sextant_schedule(dur)
            .into_iter()
            .filter(|(_, t)| *t < T0 + g0 || *t > T0 + g1)
            .collect()
    });
    let (fixes, _) = run_filter(&c.frame, filter(&c), &c.arrivals, 600.0);
    let s = score(&c.truth, &fixes);
    let last_obs = c
        .arrivals
        .iter()
        .rev()
        .find(|a| a.clock.seconds_f64() < c.start + g0)
        .unwrap()
        .clock
        .seconds_f64();
    let next_obs = c
        .arrivals
        .iter()
        .find(|a| a.clock.seconds_f64() > c.start + g0)
        .unwrap()
        .clock
        .seconds_f64();
    let gap: Vec<&Scored> = s
        .iter()
        .filter(|x| x.clock_s > last_obs && x.clock_s < next_obs)
        .collect();
    let (first, last) = (gap[0], gap[gap.len() - 1]);
    let ratio = gap
        .iter()
        .map(|x| x.err.norm() / x.sigma3d)
        .fold(0.0, f64::max);
    eprintln!(
        "gap {:.1} h: sigma {:.0} -> {:.0} m, error {:.0} -> {:.0} m, max err/sigma {ratio:.2}",
        (next_obs - last_obs) / 3600.0,
        first.sigma3d,
        last.sigma3d,
        first.err.norm(),
        last.err.norm()
    );
    assert!(next_obs - last_obs > 6.0 * 3600.0);
    assert!(
        last.sigma3d > 1.2 * first.sigma3d,
        "{} {}",
        first.sigma3d,
        last.sigma3d
    );
    assert!(ratio > 0.1 && ratio < 3.0, "{ratio}");
    let after: Vec<&Scored> = s
        .iter()
        .filter(|x| x.clock_s > next_obs + 4.0 * 3600.0)
        .collect();
    let rms_after =
        (after.iter().map(|x| x.err.norm_squared()).sum::<f64>() / after.len() as f64).sqrt();
    assert!(rms_after > 100.0 && rms_after < 3e3, "{rms_after}");
}

#[test]
fn an_unmodelled_1_mps_manoeuvre_is_detected_and_recovered_within_3_observations() {
    let tm = T0 + 30.0 * 3600.0;
    let probe = Truth::iss(T0, 31.0 * 3600.0, 30.0, ISS_B, None);
    let (_, v, _) = probe.geocentric(tm);
    let dv = v.normalize() * 1.0;
    let c = case(Some((tm, dv)), sextant_schedule);
    let (fixes, pipe) = run_filter(&c.frame, filter(&c), &c.arrivals, 600.0);
    let s = score(&c.truth, &fixes);
    let clock_m = c.truth.clock_s(tm);
    let obs_after: Vec<f64> = c
        .arrivals
        .iter()
        .map(|a| a.clock.seconds_f64())
        .filter(|&t| t > clock_m)
        .collect();
    let first_flag = fixes
        .iter()
        .find(|f| f.epoch.seconds_f64() > clock_m && flagged(f))
        .map(|f| f.epoch.seconds_f64());
    let stats = pipe.navigator().unwrap().filter_stats().unwrap();
    for x in s
        .iter()
        .filter(|x| x.clock_s > clock_m - 3600.0 && x.clock_s < clock_m + 6.0 * 3600.0)
        .step_by(3)
    {
        eprintln!(
            "{:6.2} h err {:6.0} sigma {:6.0}",
            hours(&c, x),
            x.err.norm(),
            x.sigma3d
        );
    }
    eprintln!(
        "flag at {:?} h, observations after: {:?} h, {:?}",
        first_flag.map(|t| (t - c.start) / 3600.0),
        obs_after
            .iter()
            .take(4)
            .map(|t| (t - c.start) / 3600.0)
            .collect::<Vec<_>>(),
        stats.ekf
    );
    let detected = first_flag.expect("the NIS test flags the manoeuvre");
    assert!(
        detected >= obs_after[0] && detected <= obs_after[2] + 600.0,
        "detected at {detected}"
    );
    assert!(
        stats.ekf.resets >= 1 && stats.ekf.resets <= 3,
        "{:?}",
        stats.ekf
    );
    // Recovered: from the third observation after the detection on, the
    // error stays within 3 sigma and comes back under 3 km.
    let k = obs_after.iter().position(|&t| t >= detected).unwrap();
    let from = obs_after[(k + 2).min(obs_after.len() - 1)];
    let rest: Vec<&Scored> = s.iter().filter(|x| x.clock_s >= from).collect();
    let ratio = rest
        .iter()
        .map(|x| x.err.norm() / x.sigma3d)
        .fold(0.0, f64::max);
    let end_rms = (rest
        .iter()
        .rev()
        .take(100)
        .map(|x| x.err.norm_squared())
        .sum::<f64>()
        / 100.0)
        .sqrt();
    eprintln!("after recovery: max err/sigma {ratio:.2}, RMS of the last 100 fixes {end_rms:.0} m");
    assert!(ratio > 0.1 && ratio < 3.0, "{ratio}");
    assert!(end_rms > 100.0 && end_rms < 3e3, "{end_rms}");
}

#[test]
fn observations_two_hours_apart_one_source_at_a_time() {
    // One arrival every 2 h, the four pulsars in turn: 26 in 2.2 days.
    let c = case(None, |dur| {
        (0..(dur / 7200.0) as usize)
            .map(|k| (k % 4, T0 + 600.0 + 7200.0 * k as f64))
            .collect()
    });
    // From a state known to 5 km and 0.5 m/s (after a first convergence).
    let f = started_off_by(&c, 5e3, 0.5, 5e3, 0.5);
    let (fixes, pipe) = run_filter(&c.frame, f, &c.arrivals, 600.0);
    let s = score(&c.truth, &fixes);
    let end: Vec<&Scored> = s.iter().filter(|x| hours(&c, x) >= 40.0).collect();
    let rms_end = (end.iter().map(|x| x.err.norm_squared()).sum::<f64>() / end.len() as f64).sqrt();
    let nees = mean_nees(&s);
    let stats = pipe.navigator().unwrap().filter_stats().unwrap();
    eprintln!(
        "{} arrivals; RMS after 40 h {rms_end:.0} m, NEES/3 {nees:.2}, {:?}",
        c.arrivals.len(),
        stats.ekf
    );
    assert_eq!(c.arrivals.len(), 26);
    assert!(rms_end > 200.0 && rms_end < 10e3, "{rms_end}");
    assert!((0.3..=2.0).contains(&nees), "{nees}");
}

/// An outage longer than the batch arc's span bound during the batch phase:
/// three TOAs in the first hour (the 50 km prior is still far above the
/// 2 km hand-over), then none for two days. Each batch arrival
/// re-integrates the arc from its start, so an arrival after the outage
/// ends the batch phase (`filter::batch::MAX_SPAN_S`) and is left to the
/// sequential update, which crosses the gap once: the cost per arrival is
/// bounded by the span, whatever the outage. The price, measured here: the
/// sequential update across the outage needs 2 divergence resets and ends
/// with a 3-D σ of 8.0 km (error 3.3 km); re-solving the whole arc at each
/// arrival after it (no bound) gave σ 0.93 km (error 1.6 km) for 3 re-solves
/// of a two-day arc, about 1.3 s each on the caller's thread, and an outage
/// of a year would cost minutes per arrival.
#[test]
fn an_outage_beyond_the_batch_span_bound_ends_the_batch_phase() {
    // No drag in the truth: the filter's model then predicts across the
    // outage well enough for the arrivals after it to pass the NIS gate
    // (a rejected one ends the batch phase by the divergence reset anyway).
    let c = case_with_drag(0.0, None, |dur| {
        let mut sched = vec![(0, T0 + 600.0), (1, T0 + 1800.0), (2, T0 + 3000.0)];
        let mut t = T0 + 2.05 * DAY;
        while t < T0 + dur {
            sched.push((sched.len() % 3, t));
            t += 600.0;
        }
        sched
    });
    assert!(c.arrivals.len() > 15, "{}", c.arrivals.len());
    // A prior that keeps the batch phase on (above 2 km) through the three
    // TOAs.
    let f = started_off_by(&c, 2e3, 0.002, 15e3, 0.02);
    let (fixes, pipe) = run_filter(&c.frame, f, &c.arrivals, 3600.0);
    let stats = pipe.navigator().unwrap().filter_stats().unwrap();
    let s = score(&c.truth, &fixes);
    let last = s.last().unwrap();
    eprintln!(
        "{} arrivals; last fix error {:.0} m, 3-D sigma {:.0} m; {:?}",
        c.arrivals.len(),
        last.err.norm(),
        last.sigma3d,
        stats.ekf
    );
    assert_eq!(stats.ekf.batch_solves, 3, "{:?}", stats.ekf);
    // Every arrival up to the last fix epoch was judged.
    let last_epoch = fixes.last().unwrap().epoch;
    let judged = c.arrivals.iter().filter(|a| a.clock <= last_epoch).count();
    assert_eq!(stats.ekf.measurements as usize, judged, "{:?}", stats.ekf);
    assert!(judged > 15, "{judged}");
    // The covariance carried across the outage is honest.
    assert!(
        last.err.norm() < 3.0 * last.sigma3d,
        "{} {}",
        last.err.norm(),
        last.sigma3d
    );
}
