//! The real-timing-package check: PINT-simulated TOAs (tempo2 .par/.tim,
//! absolute pulse numbers) from data/pint, flat-spacetime twin,
//! solved by our engine and compared with truth.csv. The reference figures
//! are those of an independent numpy implementation (reference.md); ours
//! must be within [0.8, 1.25] of them. The independent Cramér–Rao bound of
//! `crb`, from the data's own pulses, must be within 10 % of the
//! reference's "formal" column, and our fixes' own sigma within 2 % of it.

mod common;

use common::pint::{
    dense_centres, load, ls, pint_directions, six_hour_centres, solve_at_epochs, PintSet,
    PAPER_FOUR,
};
use pulsar_nav::crb::{rms_position, CrbSpec, MotionModel, Origin, WindowPulses};
use pulsar_nav::engine::{Method, NavConfig, OriginMode};
use pulsar_nav::evaluate::ErrorStats;
use pulsar_nav::solver::Fix;
use pulsar_nav::source::Source;
use pulsar_nav::time::{ClockDuration, ClockTime};

fn solve_at(set: &PintSet, method: Method, epochs_s: &[f64]) -> ErrorStats {
    solve_with(set, method, epochs_s, true).0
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
    let mut cfg = NavConfig {
        method,
        origin: OriginMode::Absolute,
        ..NavConfig::default()
    };
    cfg.combine.fault_exclusion = fault_exclusion;
    let (st, fixes) = solve_at_epochs(set, sources, cfg, epochs_s);
    assert!(fixes.iter().all(|f| f.n_used() == set.sources().len()));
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

fn within(got: f64, reference: f64) {
    let ratio = got / reference;
    assert!(
        (0.8..=1.25).contains(&ratio),
        "RMS {got:.4e} m is {ratio:.3}x the reference {reference:.4e} m (want 0.8 to 1.25)"
    );
}

/// RMS over the windows `centre +- half_s` of the independent Cramér–Rao
/// bound for the data's own pulses (clock readings, with the .tim sigma,
/// which must be `sigma_s`), degree 2, absolute pulse numbers.
fn crb_rms(set: &PintSet, model: MotionModel, centres: &[f64], half_s: f64, sigma_s: f64) -> f64 {
    let spec = CrbSpec::new(2, model);
    let arr = set.arrivals();
    assert!(arr.iter().all(|a| (a.sigma_s / sigma_s - 1.0).abs() < 1e-9));
    let half = ClockDuration::from_seconds_f64(half_s).unwrap();
    let sum: f64 = centres
        .iter()
        .map(|&c| {
            let epoch = ClockTime::from_seconds_f64(c).unwrap();
            let (from, to) = (epoch - half, epoch + half);
            let a = arr.partition_point(|p| p.clock < from);
            let b = arr.partition_point(|p| p.clock <= to);
            let w = WindowPulses::from_arrivals(set.sources().len(), &arr[a..b], epoch, from, to)
                .unwrap();
            let cov = spec
                .event_covariance(set.sources(), &w, Origin::Absolute)
                .unwrap();
            rms_position(&cov).powi(2)
        })
        .sum();
    (sum / centres.len() as f64).sqrt()
}

/// The bound against the reference's formal figure (within 10 %) and our
/// fixes' own sigma against the bound (within 2 %).
fn bound_matches(
    set: &PintSet,
    st: &ErrorStats,
    centres: &[f64],
    half_s: f64,
    sigma_s: f64,
    formal: f64,
) {
    let crb = crb_rms(set, MotionModel::PerSourcePhase, centres, half_s, sigma_s);
    let joint = crb_rms(set, MotionModel::JointWorldLine, centres, half_s, sigma_s);
    println!(
        "{} {} pulsars: CRB per-source {crb:.4e} m, joint world line {joint:.4e} m (joint / per-source {:.6}), reference formal {formal:.4e} m, own sigma {:.4e} m",
        set.variant,
        set.sources().len(),
        joint / crb,
        st.rms_sigma_3d_m
    );
    let ratio = crb / formal;
    assert!((0.9..=1.1).contains(&ratio), "CRB / formal = {ratio}");
    let ratio = st.rms_sigma_3d_m / crb;
    assert!((0.98..=1.02).contains(&ratio), "own sigma / CRB = {ratio}");
    // The joint model can only be lower (equal for four sources).
    assert!(
        joint <= crb * (1.0 + 1e-6),
        "joint {joint} vs per-source {crb}"
    );
}

#[test]
fn six_hour_flat_1us_window_matches_reference() {
    // reference.md, gbt_6h_10s, flat_1us, LS deg 2, +-300 s (70): RMS 3-D
    // 80.1 m, formal 79 m (6 pulsars); RMS 9.6e+03 m, formal 9.44e+03 m (4).
    const SIX_RMS: f64 = 80.1;
    const SIX_FORMAL: f64 = 79.0;
    const FOUR_RMS: f64 = 9.6e3;
    const FOUR_FORMAL: f64 = 9.44e3;
    let centres = six_hour_centres(300.0);
    let six = load("gbt_6h_10s", "flat_1us", &[]);
    let st = solve_at(&six, ls(600.0), &centres);
    within(st.rms_3d_m, SIX_RMS);
    let ratio = st.rms_3d_m / st.rms_sigma_3d_m;
    assert!((0.75..1.33).contains(&ratio), "RMS/sigma {ratio}");
    bound_matches(&six, &st, &centres, 300.0, 1e-6, SIX_FORMAL);
    let four = load("gbt_6h_10s", "flat_1us", &PAPER_FOUR);
    let st = solve_at(&four, ls(600.0), &centres);
    within(st.rms_3d_m, FOUR_RMS);
    bound_matches(&four, &st, &centres, 300.0, 1e-6, FOUR_FORMAL);
}

#[test]
fn six_hour_flat_noise_free_octet_and_window_match_reference() {
    // reference.md: flat_noisefree, 4 pulsars: octet (bracketing interpolation: our octet-grid) 0.284 m (10-s sampling
    // makes the straight-line interpolation the error), LS deg 2 +-300 s 3.92 mm.
    let four = load("gbt_6h_10s", "flat_noisefree", &PAPER_FOUR);
    let epochs: Vec<f64> = (0..1990).map(|i| 7.0 + 10.7993 * i as f64).collect();
    let st = solve_at(&four, Method::OctetGrid, &epochs);
    within(st.rms_3d_m, 0.284);
    let pint_dirs = pint_directions(&four);
    let (st, _) = solve_frame(&four, pint_dirs, ls(600.0), &six_hour_centres(300.0), true);
    within(st.rms_3d_m, 0.00392);
}

#[test]
fn dense_flat_1ns_window_matches_reference() {
    // reference.md, gbt_dense_60s, flat_1ns, LS deg 2, +-5 s (40): RMS 3-D
    // 0.0136 m, formal 0.0136 m (6 pulsars); RMS 1.05 m, formal 1.49 m (4).
    // The 40 windows overlap, so the RMS is only a few independent draws.
    const SIX_RMS: f64 = 0.0136;
    const SIX_FORMAL: f64 = 0.0136;
    const FOUR_RMS: f64 = 1.05;
    const FOUR_FORMAL: f64 = 1.49;
    let centres = dense_centres();
    let six = load("gbt_dense_60s", "flat_1ns", &[]);
    let st = solve_at(&six, ls(10.0), &centres);
    within(st.rms_3d_m, SIX_RMS);
    bound_matches(&six, &st, &centres, 5.0, 1e-9, SIX_FORMAL);
    let four = load("gbt_dense_60s", "flat_1ns", &PAPER_FOUR);
    let st = solve_at(&four, ls(10.0), &centres);
    within(st.rms_3d_m, FOUR_RMS);
    bound_matches(&four, &st, &centres, 5.0, 1e-9, FOUR_FORMAL);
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
        .all(|f| f.status.label() == "degraded" && f.status.failed_chi2()));
}
