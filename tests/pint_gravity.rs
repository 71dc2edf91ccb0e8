//! The solar Shapiro delay against PINT: the `pint_*` TOAs of data/pint
//! (which contain it) solved with the Sun's delay in the measurement model
//! must be as good as their flat-spacetime twins solved flat; the delay
//! itself must be PINT's TOA by TOA; the clock → TDB map must be PINT's to
//! the documented level.

mod common;

use std::sync::Arc;

use common::pint::{
    dense_centres, load, ls, pint_directions, six_hour_centres, solve_at_epochs, PintSet,
    PAPER_FOUR, PULSARS,
};
use nalgebra::Vector3;
use pulsar_nav::arrival::Arrival;
use pulsar_nav::dd::Dd;
use pulsar_nav::engine::{ConfigError, Method, NavConfig, Navigator, OriginMode};
use pulsar_nav::ephemeris::{Ephemeris, EphemerisError};
use pulsar_nav::evaluate::ErrorStats;
use pulsar_nav::frame::NullFrame;
use pulsar_nav::gravity::{
    Propagation, PropagationError, PropagationModel, ReceiverSite, SolarSystemDelay,
};
use pulsar_nav::solver::{Fix, SolveError};
use pulsar_nav::source::{Source, C_M_PER_S};
use pulsar_nav::time::ClockTime;
use pulsar_nav::timescale::{clock_to_tdb, Tdb, TimeScale, TDB_SERIES_BOUND_S};

/// The Sun's delay with the embedded DE421, coordinate time 0 at PEPOCH.
fn sun_model(set: &PintSet) -> Propagation {
    Propagation::new(
        PropagationModel::Sun,
        Arc::new(Ephemeris::embedded()),
        Tdb::from_mjd(set.info.pepoch_tdb_mjd, Dd::ZERO),
        ReceiverSite::OnEarth,
    )
}

struct Run {
    stats: ErrorStats,
    fixes: Vec<Fix>,
}

impl Run {
    fn ok_share(&self) -> f64 {
        self.fixes
            .iter()
            .filter(|f| f.status.label() == "ok")
            .count() as f64
            / self.fixes.len() as f64
    }
}

fn solve(
    set: &PintSet,
    sources: Vec<Source>,
    method: Method,
    epochs_s: &[f64],
    propagation: Propagation,
) -> Run {
    let cfg = NavConfig {
        method,
        origin: OriginMode::Absolute,
        propagation: propagation.clone(),
        ..NavConfig::default()
    };
    let (stats, fixes) = solve_at_epochs(set, sources, cfg, epochs_s);
    let ok = fixes.iter().filter(|f| f.status.label() == "ok").count();
    println!(
        "{} {} pulsars {:?} propagation {}: RMS 3-D {:.4e} m (own sigma {:.4e} m), bias {:.3e} m, {} fixes, {} ok",
        set.variant,
        set.sources().len(),
        method,
        propagation.model(),
        stats.rms_3d_m,
        stats.rms_sigma_3d_m,
        stats.bias_m,
        stats.n,
        ok
    );
    Run { stats, fixes }
}

/// Largest position difference between two runs, fix by fix, m.
fn max_difference(a: &Run, b: &Run) -> f64 {
    assert_eq!(a.fixes.len(), b.fixes.len());
    a.fixes
        .iter()
        .zip(&b.fixes)
        .map(|(x, y)| {
            assert_eq!(x.epoch, y.epoch);
            (x.event.pos_m - y.event.pos_m).norm()
        })
        .fold(0.0, f64::max)
}

/// The acceptance pair: the pint files with the Sun's delay against the
/// flat twin solved flat (same solver, same epochs, same noise realisation).
fn pint_vs_flat(
    set: &str,
    noise: &str,
    pulsars: &[&str],
    method: Method,
    epochs: &[f64],
) -> (Run, Run) {
    let pint = load(set, &format!("pint_{noise}"), pulsars);
    let flat = load(set, &format!("flat_{noise}"), pulsars);
    let p = solve(
        &pint,
        pint.sources().to_vec(),
        method,
        epochs,
        sun_model(&pint),
    );
    let f = solve(
        &flat,
        flat.sources().to_vec(),
        method,
        epochs,
        Propagation::flat(),
    );
    (p, f)
}

fn assert_as_good(p: &Run, f: &Run, reference_m: f64) {
    // The flat twin is the solver's reference.md figure (sanity of the pair).
    let r = f.stats.rms_3d_m / reference_m;
    assert!((0.8..1.25).contains(&r), "flat RMS {} m", f.stats.rms_3d_m);
    // Acceptance: <= 1.1x the flat twin. The noise is the same realisation,
    // so the two are in fact almost equal; below 0.9x would mean the
    // correction removed more than the delay.
    let q = p.stats.rms_3d_m / f.stats.rms_3d_m;
    assert!((0.9..=1.1).contains(&q), "pint/flat RMS ratio {q}");
    // Same share of fixes flagged ok, within 5 points.
    let d = (p.ok_share() - f.ok_share()).abs();
    assert!(
        d <= 0.05,
        "ok share pint {} vs flat {}",
        p.ok_share(),
        f.ok_share()
    );
}

#[test]
fn six_hour_1us_six_pulsars_with_the_sun_matches_the_flat_twin() {
    let (p, f) = pint_vs_flat(
        "gbt_6h_10s",
        "1us",
        &[],
        ls(600.0),
        &six_hour_centres(300.0),
    );
    assert_as_good(&p, &f, 80.1);
    // The same noise, so the same fixes to far below the noise.
    let d = max_difference(&p, &f);
    println!("max |pint - flat| fix by fix: {d:.3e} m");
    assert!(d < 0.05, "{d}");
}

#[test]
fn six_hour_1us_paper_four_with_the_sun_matches_the_flat_twin() {
    let (p, f) = pint_vs_flat(
        "gbt_6h_10s",
        "1us",
        &PAPER_FOUR,
        ls(600.0),
        &six_hour_centres(300.0),
    );
    assert_as_good(&p, &f, 9.60e3);
}

#[test]
fn dense_1ns_six_pulsars_with_the_sun_matches_the_flat_twin() {
    let (p, f) = pint_vs_flat("gbt_dense_60s", "1ns", &[], ls(10.0), &dense_centres());
    assert_as_good(&p, &f, 0.0140);
}

#[test]
fn noise_free_with_the_sun_is_the_flat_twin_fix_by_fix() {
    for pulsars in [&PULSARS[..], &PAPER_FOUR[..]] {
        let pint = load("gbt_6h_10s", "pint_noisefree", pulsars);
        let flat = load("gbt_6h_10s", "flat_noisefree", pulsars);
        let epochs = six_hour_centres(300.0);
        let p = solve(
            &pint,
            pint_directions(&pint),
            ls(600.0),
            &epochs,
            sun_model(&pint),
        );
        let f = solve(
            &flat,
            pint_directions(&flat),
            ls(600.0),
            &epochs,
            Propagation::flat(),
        );
        let d = max_difference(&p, &f);
        let dv = p
            .fixes
            .iter()
            .zip(&f.fixes)
            .map(|(x, y)| (x.velocity_mps - y.velocity_mps).norm())
            .fold(0.0, f64::max);
        println!(
            "{} pulsars: max |pint(sun) - flat| = {d:.3e} m, velocity {dv:.3e} m/s",
            pulsars.len()
        );
        assert!(d <= 0.05, "{} pulsars: {d} m", pulsars.len());
        // The delay's rate enters the phase rates: without it the velocity
        // would be off by ~c dΔ/dτ PDOP ~ 1e-3 m/s x PDOP.
        assert!(dv < 1e-4, "{} pulsars: velocity {dv} m/s", pulsars.len());
        // Without the correction the same fixes are km off (reference.md:
        // 3.42 km with six, 136 km with four): the test can see a failure.
        assert!(p.stats.rms_3d_m < 0.05, "{}", p.stats.rms_3d_m);
    }
}

#[test]
fn flat_model_forced_on_pint_files_is_flagged_by_chi2() {
    for variant in ["pint_noisefree", "pint_1us"] {
        let pint = load("gbt_6h_10s", variant, &[]);
        let r = solve(
            &pint,
            pint.sources().to_vec(),
            ls(600.0),
            &six_hour_centres(300.0),
            Propagation::flat(),
        );
        // Biased by km (reference.md: 3.4 km without fault exclusion; here
        // with it, which leaves out one pulsar), far beyond the noise.
        assert!(r.stats.bias_m > 1e3, "bias {}", r.stats.bias_m);
        for f in &r.fixes {
            assert_eq!(f.status.label(), "degraded", "{variant} {}", f.epoch);
            assert!(f.status.failed_chi2(), "{:?}", f.status);
        }
    }
}

/// PINT's delay of one TOA, from its two arrivals: with g(τ) = t(τ) +
/// n̂·x(τ)/c along the receiver's world line, the pint and flat arrivals of
/// pulse k satisfy g(τ_pint) − Δ(τ_pint) = g(τ_flat) = k T + PEPOCH, so
/// Δ(τ_pint) = g(τ_pint) − g(τ_flat), exactly.
fn pint_implied_delay(set: &PintSet, nhat: &Vector3<f64>, pint: ClockTime, flat: ClockTime) -> f64 {
    let p = set.truth.state(pint).unwrap();
    let f = set.truth.state(flat).unwrap();
    (p.tdb_since_pepoch_s - f.tdb_since_pepoch_s).to_f64()
        + nhat.dot(&(p.event.pos_m - f.event.pos_m)) / C_M_PER_S
}

#[test]
fn sun_delay_is_pints_for_every_toa() {
    let pint = load("gbt_6h_10s", "pint_noisefree", &[]);
    let flat = load("gbt_6h_10s", "flat_noisefree", &[]);
    let eph = Ephemeris::embedded();
    let pepoch = Tdb::from_mjd(pint.info.pepoch_tdb_mjd, Dd::ZERO);
    // README table: mean (min .. max), µs.
    let table = [
        (-5.769, -5.776, -5.761),
        (10.496, 10.456, 10.536),
        (-0.340, -0.350, -0.330),
        (-1.553, -1.567, -1.540),
        (4.542, 4.541, 4.543),
        (0.074, 0.058, 0.090),
    ];
    let (mut worst_exact, mut worst_first_order) = (0.0f64, 0.0f64);
    assert_eq!(pint.sources().len(), table.len());
    for (i, &(tm, tmin, tmax)) in table.iter().enumerate() {
        let info = pint.pulsar_info(i);
        let nhat = Vector3::from(info.nhat_icrs);
        let (tp, tf) = (&pint.tims[i].toas, &flat.tims[i].toas);
        assert_eq!(tp.len(), tf.len());
        let mut ours = Vec::with_capacity(tp.len());
        for (a, b) in tp.iter().zip(tf) {
            assert_eq!(a.pulse_number, b.pulse_number);
            let st = pint.truth.state(a.clock).unwrap();
            let tdb =
                Tdb::from_seconds_since_j2000(pepoch.seconds_since_j2000() + st.tdb_since_pepoch_s);
            let d = SolarSystemDelay::delay_s(
                &eph,
                PropagationModel::Sun,
                ReceiverSite::OnEarth,
                &nhat,
                &st.event.pos_m,
                tdb,
            )
            .unwrap();
            let implied = pint_implied_delay(&pint, &nhat, a.clock, b.clock);
            worst_exact = worst_exact.max((d - implied).abs());
            // First order: Δ ≈ (τ_pint − τ_flat) (dt/dτ) (1 + n̂·v/c); the
            // neglected term is g'' Δτ²/2 ~ (a/c) Δτ² ~ 1e-20 s.
            let dtau = (a.clock - b.clock).seconds_f64();
            let h = ClockTime::from_seconds_f64(1.0)
                .unwrap()
                .since(ClockTime::ZERO);
            let rate = (pint.truth.tdb_since_pepoch(a.clock + h).unwrap()
                - pint.truth.tdb_since_pepoch(a.clock - h).unwrap())
            .to_f64()
                / 2.0;
            let first = dtau * rate * (1.0 + nhat.dot(&st.vel_mps) / C_M_PER_S);
            worst_first_order = worst_first_order.max((first - implied).abs());
            ours.push(d * 1e6);
        }
        let mean = ours.iter().sum::<f64>() / ours.len() as f64;
        let min = ours.iter().copied().fold(f64::INFINITY, f64::min);
        let max = ours.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        println!(
            "{}: mean {mean:.6} us ({min:.6} .. {max:.6}), dataset.json {:?}",
            info.name, info.shapiro_us
        );
        assert!((mean - tm).abs() <= 1e-3, "{} mean {mean}", info.name);
        assert!((min - tmin).abs() <= 1e-3, "{} min {min}", info.name);
        assert!((max - tmax).abs() <= 1e-3, "{} max {max}", info.name);
        // dataset.json's full-precision statistics of PINT's delays: 1 ps.
        let (jm, jmin, jmax) = info.shapiro_us;
        assert!(
            (mean - jm).abs() < 1e-6,
            "{} mean {mean} vs {jm}",
            info.name
        );
        assert!(
            (min - jmin).abs() < 1e-6,
            "{} min {min} vs {jmin}",
            info.name
        );
        assert!(
            (max - jmax).abs() < 1e-6,
            "{} max {max} vs {jmax}",
            info.name
        );
    }
    println!(
        "max |ours - PINT| per TOA: exact relation {worst_exact:.3e} s, first-order relation {worst_first_order:.3e} s"
    );
    // Measured 5.9e-14 s. The floor is the float64 truth positions (ulp
    // 3e-5 m at 1.5e11 m, 1e-13 s of n̂·x/c) in the implied delay.
    assert!(worst_exact < 2e-13, "{worst_exact}");
    assert!(worst_first_order < 2e-13, "{worst_first_order}");
}

#[test]
fn utc_clock_to_tdb_is_pints_to_the_documented_level() {
    let set = load("gbt_6h_10s", "flat_noisefree", &PAPER_FOUR);
    let pepoch = Tdb::from_mjd(set.info.pepoch_tdb_mjd, Dd::ZERO);
    let mut worst = 0.0f64;
    let mut diffs = Vec::new();
    for (c, t) in set.truth.clock_s.iter().zip(&set.truth.tdb_s) {
        let clock = ClockTime::from_seconds_dd(*c).unwrap();
        let ours = clock_to_tdb(TimeScale::Utc, set.info.clock_epoch_mjd, clock).unwrap();
        let pint = pepoch.seconds_since_j2000() + *t;
        let d = (ours.seconds_since_j2000() - pint).to_f64();
        worst = worst.max(d.abs());
        diffs.push(d);
    }
    let spread = diffs.iter().copied().fold(f64::NEG_INFINITY, f64::max)
        - diffs.iter().copied().fold(f64::INFINITY, f64::min);
    println!("hifitime UTC->TDB - PINT: max |d| {worst:.3e} s, spread over 6 h {spread:.3e} s");
    assert!(worst <= TDB_SERIES_BOUND_S, "{worst}");
    // Two-sided: over 6 h the difference varies by the topocentric term
    // (daily, amplitude <= 2.1 µs), so it moves by a measurable fraction of
    // a microsecond but not by more than its full swing.
    assert!((1e-8..4.3e-6).contains(&spread), "{spread}");
}

#[test]
fn relative_origin_with_a_delay_model_is_refused() {
    let set = load("gbt_6h_10s", "pint_noisefree", &[]);
    let frame = NullFrame::new(set.sources().to_vec()).unwrap();
    let cfg = NavConfig {
        method: ls(600.0),
        origin: OriginMode::FirstReception,
        propagation: sun_model(&set),
        ..NavConfig::default()
    };
    let Err(e) = Navigator::new(frame.clone(), cfg) else {
        panic!("a relative origin with the Sun's delay was accepted");
    };
    let ConfigError::Invalid { name, why, .. } = &e;
    assert_eq!(*name, "propagation.model");
    assert!(why.contains("absolute coordinates"), "{e}");
    // Auto with counted pulses (no pulse numbers: every pulse of the dense
    // set, so the tracker can count) resolves to relative at the first fix:
    // a typed error, no fix.
    let dense = load("gbt_dense_60s", "pint_noisefree", &[]);
    let cfg = NavConfig {
        method: ls(10.0),
        origin: OriginMode::Auto,
        propagation: sun_model(&dense),
        ..NavConfig::default()
    };
    let mut nav = Navigator::new(NullFrame::new(dense.sources().to_vec()).unwrap(), cfg).unwrap();
    for a in dense
        .arrivals()
        .iter()
        .filter(|a| a.clock.seconds_f64() < 40.0)
    {
        nav.push(Arrival { pulse: None, ..*a }).unwrap();
    }
    let e = nav
        .solve_at(ClockTime::from_seconds_f64(20.0).unwrap())
        .unwrap_err();
    assert!(
        matches!(
            e,
            SolveError::Propagation(PropagationError::NeedsAbsolute { .. })
        ),
        "{e}"
    );
    assert!(e.to_string().contains("pulse numbers"), "{e}");
    assert_eq!(nav.is_absolute(), Some(false));
}

#[test]
fn an_ephemeris_that_does_not_cover_the_data_gives_no_fix() {
    let set = load("gbt_6h_10s", "pint_noisefree", &[]);
    let frame = NullFrame::new(set.sources().to_vec()).unwrap();
    // Coordinate time 0 put 30 years later: outside DE421 2024-2034.
    let late = Propagation::new(
        PropagationModel::Sun,
        Arc::new(Ephemeris::embedded()),
        Tdb::from_mjd(set.info.pepoch_tdb_mjd + 11_000, Dd::ZERO),
        ReceiverSite::OnEarth,
    );
    let cfg = NavConfig {
        method: ls(600.0),
        origin: OriginMode::Absolute,
        propagation: late,
        ..NavConfig::default()
    };
    let mut nav = Navigator::new(frame, cfg).unwrap();
    for a in set
        .arrivals()
        .iter()
        .filter(|a| a.clock.seconds_f64() < 1300.0)
    {
        nav.push(*a).unwrap();
    }
    let e = nav
        .solve_at(ClockTime::from_seconds_f64(905.0).unwrap())
        .unwrap_err();
    assert!(
        matches!(
            e,
            SolveError::Propagation(PropagationError::Ephemeris(
                EphemerisError::OutOfSpan { .. }
            ))
        ),
        "{e}"
    );
    assert!(e.to_string().contains("--ephemeris FILE"), "{e}");
}
