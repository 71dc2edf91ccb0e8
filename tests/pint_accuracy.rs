//! The real-timing-package check: PINT-simulated TOAs (tempo2 .par/.tim,
//! absolute pulse numbers) from data/pint, flat-spacetime twin,
//! solved by our engine and compared with truth.csv. The reference figures
//! are those of an independent numpy implementation (reference.md); we must
//! be within 1.25x of them.

mod common;

use common::pint::{load, PintSet};
use pulsar_nav::engine::{Method, NavConfig, Navigator, OriginMode};
use pulsar_nav::evaluate::{compare, summarize, ErrorStats};
use pulsar_nav::frame::NullFrame;
use pulsar_nav::solver::{Alignment, Fix};
use pulsar_nav::source::{Direction, Source};
use pulsar_nav::time::ClockTime;

const PAPER_FOUR: [&str; 4] = ["J1730-2304", "J2322+2057", "B0021-72N", "B1937+21"];

fn solve_at(set: &PintSet, method: Method, epochs_s: &[f64]) -> ErrorStats {
    solve_with(set, method, epochs_s, true).0
}

/// The sources with PINT's own unit vectors (dataset.json) instead of the
/// ones computed from the .par coordinates. They differ by <= 5e-16, which is
/// 7e-5 m of range at 1 AU and, through PDOP 163, ~1 cm of position: only
/// the noise-free millimetre comparisons need this.
fn with_pint_directions(set: &PintSet) -> Vec<Source> {
    set.sources()
        .iter()
        .enumerate()
        .map(|(i, s)| {
            Source::new(
                s.name.clone(),
                s.spin,
                Direction::Icrs(set.pulsar_info(i).nhat_icrs),
            )
            .unwrap()
        })
        .collect()
}

fn solve_with(
    set: &PintSet,
    method: Method,
    epochs_s: &[f64],
    fault_exclusion: bool,
) -> (ErrorStats, Vec<Fix>) {
    solve_frame(
        set,
        set.sources().to_vec(),
        method,
        epochs_s,
        fault_exclusion,
    )
}

fn solve_frame(
    set: &PintSet,
    sources: Vec<Source>,
    method: Method,
    epochs_s: &[f64],
    fault_exclusion: bool,
) -> (ErrorStats, Vec<Fix>) {
    let frame = NullFrame::new(sources).unwrap();
    let mut cfg = NavConfig {
        method,
        origin: OriginMode::Absolute,
        ..NavConfig::default()
    };
    cfg.combine.fault_exclusion = fault_exclusion;
    let mut nav = Navigator::new(frame, cfg).unwrap();
    for a in set.arrivals() {
        nav.push(*a).unwrap();
    }
    let fixes: Vec<Fix> = epochs_s
        .iter()
        .map(|&t| {
            nav.solve_at(ClockTime::from_seconds_f64(t).unwrap())
                .unwrap()
        })
        .collect();
    assert!(fixes.iter().all(|f| f.n_used() == set.sources().len()));
    let st = summarize(&compare(&fixes, |t| {
        set.truth.state(t).map(|s| (s.event, s.vel_mps))
    }));
    println!(
        "{} {} pulsars {:?}: RMS 3-D {:.4e} m (own sigma {:.4e} m), bias {:.3e} m, {} fixes",
        set.variant,
        set.sources().len(),
        method,
        st.rms_3d_m,
        st.rms_sigma_3d_m,
        st.bias_m,
        st.n
    );
    (st, fixes)
}

fn ls(width_s: f64) -> Method {
    Method::Window {
        width_s,
        degree: 2,
        alignment: Alignment::Centred,
    }
}

/// Six-hour set: centres every 300 s, half-way between 10-s grid times.
fn six_hour_centres(half: f64) -> Vec<f64> {
    (1..=70)
        .map(|k| 300.0 * k as f64 + 5.0)
        .filter(|&c| c - half >= 0.0 && c + half <= 21590.0)
        .collect()
}

fn dense_centres() -> Vec<f64> {
    (0..40).map(|i| 5.5 + 49.0 * i as f64 / 39.0).collect()
}

fn within(got: f64, reference: f64) {
    assert!(
        got <= 1.25 * reference,
        "RMS {got:.4e} m is more than 1.25x the reference {reference:.4e} m"
    );
}

#[test]
fn six_hour_flat_1us_window_matches_reference() {
    // reference.md: flat_1us, LS deg 2 +-300 s: 6 pulsars 80.1 m, 4 pulsars 9.6e3 m.
    let six = load("gbt_6h_10s", "flat_1us", &[]);
    let st = solve_at(&six, ls(600.0), &six_hour_centres(300.0));
    within(st.rms_3d_m, 80.1);
    let ratio = st.rms_3d_m / st.rms_sigma_3d_m;
    assert!((0.75..1.33).contains(&ratio), "RMS/sigma {ratio}");
    let four = load("gbt_6h_10s", "flat_1us", &PAPER_FOUR);
    let st = solve_at(&four, ls(600.0), &six_hour_centres(300.0));
    within(st.rms_3d_m, 9.6e3);
}

#[test]
fn six_hour_flat_noise_free_octet_and_window_match_reference() {
    // reference.md: flat_noisefree, 4 pulsars: octet (bracketing interpolation: our octet-grid) 0.284 m (10-s sampling
    // makes the straight-line interpolation the error), LS deg 2 +-300 s 3.92 mm.
    let four = load("gbt_6h_10s", "flat_noisefree", &PAPER_FOUR);
    let epochs: Vec<f64> = (0..1990).map(|i| 7.0 + 10.7993 * i as f64).collect();
    let st = solve_at(&four, Method::OctetGrid, &epochs);
    within(st.rms_3d_m, 0.284);
    let pint_dirs = with_pint_directions(&four);
    let (st, _) = solve_frame(&four, pint_dirs, ls(600.0), &six_hour_centres(300.0), true);
    within(st.rms_3d_m, 0.00392);
}

#[test]
fn dense_flat_1ns_window_matches_reference() {
    // reference.md: flat_1ns, LS deg 2 +-5 s: 6 pulsars 0.0136 m, 4 pulsars 1.05 m.
    let six = load("gbt_dense_60s", "flat_1ns", &[]);
    let st = solve_at(&six, ls(10.0), &dense_centres());
    within(st.rms_3d_m, 0.0136);
    let four = load("gbt_dense_60s", "flat_1ns", &PAPER_FOUR);
    let st = solve_at(&four, ls(10.0), &dense_centres());
    within(st.rms_3d_m, 1.05);
}

#[test]
fn flat_model_on_pint_files_shows_the_shapiro_bias() {
    // The pint files include the solar Shapiro delay: a flat-spacetime
    // reconstruction is biased by ~3.4 km with six pulsars (reference.md).
    // The unmodelled delay makes the six phases inconsistent, and the
    // chi-square test says so.
    let six = load("gbt_6h_10s", "pint_noisefree", &[]);
    let (st, fixes) = solve_with(&six, ls(600.0), &six_hour_centres(300.0), false);
    assert!((3.0e3..4.0e3).contains(&st.bias_m), "bias {}", st.bias_m);
    assert!(fixes
        .iter()
        .all(|f| f.status.label() == "degraded" && f.status.reason().contains("chi2")));
}
