//! The `earth-site` filter on PINT's TOAs (data/pint `gbt_6h_10s`): the
//! real Earth (DE421's geocentre, IERS rotation, a UTC clock), six hours,
//! one TOA per pulsar every 10 s with 1 µs noise. The `pint_1us` files
//! contain the solar Shapiro delay, and the filter models it (propagation
//! `sun`); their flat-spacetime twin `flat_1us` (the same pulses, world line,
//! clock and noise, no delay) is solved flat. The acceptance: the
//! `pint_1us` RMS within 1.2 × the flat twin's.
//!
//! The filter is told the Earth's rotation (`filter.earth.*`, from
//! `scripts/earth_orientation.py`) and the site, and starts from the truth
//! moved by an error drawn from its prior; the geocentre's path is
//! integrated (two-body about the ephemeris' Sun, the Moon and the planets
//! as third bodies), never read.

mod common;

use std::sync::Arc;

use common::pint::{load, PintSet, PAPER_FOUR};
use nalgebra::Vector3;
use pulsar_nav::dd::Dd;
use pulsar_nav::engine::{Method, NavConfig, OriginMode};
use pulsar_nav::ephemeris::Ephemeris;
use pulsar_nav::filter::earth_spin::EarthSpin;
use pulsar_nav::filter::{FilterConfig, ProcessModel, ProcessNoise};
use pulsar_nav::gravity::{Propagation, PropagationModel, ReceiverSite};
use pulsar_nav::pipeline::{fixes, Pipeline, PipelineConfig};
use pulsar_nav::solver::Fix;
use pulsar_nav::source::C_M_PER_S;
use pulsar_nav::time::ClockTime;
use pulsar_nav::timescale::Tdb;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

/// The Earth's rotation over the set, coordinate time since PEPOCH, and
/// GBT in that rotating frame: the output of
/// `scripts/earth_orientation.py --itrf-m 882589.289 -4924872.368
/// 3943729.418 --utc-mjd 60800 --hours 6 --time-origin-tdb-mjd 60795`
/// (astropy 8.0.3, astropy-iers-data 0.2026.11.23.0.35.53, as PINT made
/// the data), whose model reproduces astropy's GCRS site every minute of
/// the six hours to 0.106 m RMS, 0.183 m worst.
const EARTH: EarthSpin = EarthSpin {
    angle_at_t0_rad: 3.797_455_261_989_565,
    rate_rad_s: 7.292_115_125_715_611e-5,
    pole: [
        2.463_563_739_178_169e-3,
        3.710_084_523_850_243e-5,
        0.999_996_964_734_008_8,
    ],
};
const SITE_M: [f64; 3] = [882_587.838, -4_924_864.254, 3_943_739.875];

/// Fix interval, s.
const EVERY_S: f64 = 300.0;

/// The filter's prior, one sigma: time, position and velocity (per axis),
/// site (per axis), clock rate.
const SIG_T: f64 = 1e-5;
const SIG_X: f64 = 5e3;
const SIG_V: f64 = 50.0;
const SIG_SITE: f64 = 30.0;
const SIG_RATE: f64 = 1e-10;

/// The Sun's delay (`pint`) or none (`flat`), with the embedded DE421 and
/// coordinate time 0 at PEPOCH either way: earth-site reads the Sun's path
/// and the third bodies from it.
fn propagation(set: &PintSet, model: PropagationModel) -> Propagation {
    Propagation::new(
        model,
        Arc::new(Ephemeris::embedded()),
        Tdb::from_mjd(set.info.pepoch_tdb_mjd, Dd::ZERO),
        ReceiverSite::OnEarth,
    )
}

/// The clock rate of the filter's model at clock 0: the truth's
/// dTDB/dclock over the model's own (1 + (v²/2 [+ GM☉/r]) / c²) at the
/// truth's state (what a user gets from the time scales: a UTC clock runs
/// at TDB's mean rate, not at a clock's proper time).
fn clock_rate(set: &PintSet, with_sun: bool) -> f64 {
    let h = 10.0;
    let at = |s: f64| {
        set.truth
            .state(ClockTime::from_seconds_f64(s).unwrap())
            .unwrap()
    };
    let dtdb = (at(h).tdb_since_pepoch_s - at(-h).tdb_since_pepoch_s).to_f64() / (2.0 * h);
    let s = at(0.0);
    let eph = Ephemeris::embedded();
    let tdb =
        Tdb::from_mjd(set.info.pepoch_tdb_mjd, Dd::ZERO).add_seconds(s.tdb_since_pepoch_s.to_f64());
    let sun = eph
        .position_m(pulsar_nav::ephemeris::Body::Sun, tdb)
        .unwrap();
    let mut l = 0.5 * s.vel_mps.norm_squared();
    if with_sun {
        l += pulsar_nav::gravity::GM_SUN / (s.event.pos_m - sun).norm();
    }
    dtdb / (1.0 + l / (C_M_PER_S * C_M_PER_S)) - 1.0
}

/// Where the filter's Earth rotation and site prior come from.
#[derive(Clone, Copy, PartialEq)]
enum Rotation {
    /// [`EARTH`] and [`SITE_M`] (astropy, by the script).
    Script,
    /// `filter.earth.of_date` with UT1 − UTC 0.0302825 s (IERS-B), and the
    /// site's ITRF coordinates, polar motion (~14 m) left to the estimate.
    OfDate,
}

/// The earth-site filter from the truth at clock 0 moved by an error drawn
/// from the prior (seeded).
fn filter_with(set: &PintSet, seed: u64, with_sun: bool, rotation: Rotation) -> FilterConfig {
    let mut rng = ChaCha8Rng::seed_from_u64(4000 + seed);
    let mut normal = || -> f64 { StandardNormal.sample(&mut rng) };
    let mut draw = |sigma: f64| Vector3::new(normal(), normal(), normal()) * sigma;
    let (dx, dv, dsite, dt) = (draw(SIG_X), draw(SIG_V), draw(SIG_SITE), draw(SIG_T).x);
    let t0 = set.truth.state(ClockTime::ZERO).unwrap();
    let mut f = FilterConfig {
        process_model: ProcessModel::EarthSite,
        step_s: 60.0,
        earth: EARTH,
        // A perfect UTC clock and DE421's Earth: a token acceleration noise
        // for what the integrated path leaves out (relativity, asteroids:
        // ≤ 1e-9 m/s²).
        noise: ProcessNoise::perfect_clock(1e-18),
        ..FilterConfig::default()
    };
    f.nis.alpha = 1e-6;
    f.initial.clock_s = 0.0;
    f.initial.time_s = t0.tdb_since_pepoch_s.to_f64() + dt;
    f.initial.position_m = (t0.event.pos_m + dx).into();
    f.initial.velocity_mps = (t0.vel_mps + dv).into();
    let site = match rotation {
        Rotation::Script => Vector3::from(SITE_M),
        Rotation::OfDate => {
            f.earth_of_date = Some(0.030_282_5);
            Vector3::from(set.info.site_itrf_m)
        }
    };
    f.initial.site_m = (site + dsite).into();
    f.initial.clock_rate = clock_rate(set, with_sun) + SIG_RATE * normal();
    f.initial.sigma_time_s = SIG_T;
    f.initial.sigma_position_m = SIG_X;
    f.initial.sigma_velocity_mps = SIG_V;
    f.initial.sigma_site_m = SIG_SITE;
    f.initial.sigma_clock_rate = SIG_RATE;
    f
}

/// Every arrival of `set` through the pipeline with the filter, a fix every
/// [`EVERY_S`].
fn run(set: &PintSet, f: FilterConfig, propagation: Propagation) -> Vec<Fix> {
    let cfg = NavConfig {
        method: Method::Filter(f),
        fix_interval_s: EVERY_S,
        origin: OriginMode::Absolute,
        propagation,
        ..NavConfig::default()
    };
    let mut pipe =
        Pipeline::new(PipelineConfig::with_sources(cfg, set.sources().to_vec())).unwrap();
    let out = fixes(pipe.run(set.arrivals(), |_| {}));
    assert_eq!(pipe.counters().total(), 0, "refused: {:?}", pipe.counters());
    out
}

/// Position errors against the truth.
struct Score {
    /// RMS 3-D error, m.
    rms_m: f64,
    /// RMS of the fixes' own 3-D sigma, m.
    sigma_m: f64,
    /// Mean over fixes of |error|² / trace(position covariance): 1 for an
    /// honest covariance, whatever the sigma does over the run.
    nees: f64,
    /// Worst 3-D error, m.
    worst_m: f64,
    /// Share of fixes flagged ok.
    ok: f64,
}

fn score(set: &PintSet, fixes: &[Fix]) -> Score {
    let (mut e2, mut s2, mut nees, mut worst, mut ok) = (0.0, 0.0, 0.0, 0.0f64, 0);
    for f in fixes {
        let t = set.truth.state(f.epoch).unwrap();
        let e = (f.event.pos_m - t.event.pos_m).norm_squared();
        let tr = f.covariance.fixed_view::<3, 3>(1, 1).trace();
        e2 += e;
        s2 += tr;
        nees += e / tr;
        worst = worst.max(e.sqrt());
        ok += usize::from(f.status.label() == "ok");
    }
    let n = fixes.len() as f64;
    Score {
        rms_m: (e2 / n).sqrt(),
        sigma_m: (s2 / n).sqrt(),
        nees: nees / n,
        worst_m: worst,
        ok: ok as f64 / n,
    }
}

impl std::fmt::Display for Score {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "RMS {:.3} m (sigma {:.3} m, NEES/3 {:.2}, worst {:.3} m, ok {:.2})",
            self.rms_m, self.sigma_m, self.nees, self.worst_m, self.ok
        )
    }
}

/// The filter on `variant` of the six-hour set (the Sun's delay modelled
/// for `pint_*`, none for `flat_*`), from prior draw `seed`.
fn solve(variant: &str, pulsars: &[&str], seed: u64) -> Score {
    solve_with(variant, pulsars, seed, Rotation::Script)
}

fn solve_with(variant: &str, pulsars: &[&str], seed: u64, rotation: Rotation) -> Score {
    let set = load("gbt_6h_10s", variant, pulsars);
    let with_sun = variant.starts_with("pint");
    let model = if with_sun {
        PropagationModel::Sun
    } else {
        PropagationModel::Flat
    };
    let f = filter_with(&set, seed, with_sun, rotation);
    let fixes = run(&set, f, propagation(&set, model));
    // 300 s .. 21 300 s: the data end at 21 590 s.
    assert_eq!(fixes.len(), 71, "a fix every 300 s for 6 h");
    let s = score(&set, &fixes);
    let n = if pulsars.is_empty() { 6 } else { pulsars.len() };
    println!("{variant}, {n} pulsars, prior draw {seed}: {s}");
    s
}

#[test]
fn on_pint_toas_the_earth_site_filter_with_the_sun_matches_its_flat_twin() {
    let (mut nees, mut ratio) = (0.0, Vec::new());
    for seed in 1..=3 {
        let (p, f) = (solve("pint_1us", &[], seed), solve("flat_1us", &[], seed));
        // Acceptance: within 1.2 x the flat twin. The noise is the same
        // realisation, so the two are nearly equal; below 0.8 x would mean
        // the correction removed more than the delay.
        let q = p.rms_m / f.rms_m;
        assert!((0.8..=1.2).contains(&q), "pint/flat RMS ratio {q}");
        ratio.push(q);
        assert_eq!((p.ok, f.ok), (1.0, 1.0), "every fix ok");
        nees += p.nees;
    }
    println!(
        "pint/flat RMS ratios {ratio:.4?}, mean NEES/3 (pint) {:.2}",
        nees / 3.0
    );
    // Honest covariance: 216 correlated fixes, so a wide band.
    assert!((0.5..=1.5).contains(&(nees / 3.0)), "NEES/3 {}", nees / 3.0);
}

#[test]
fn on_pint_toas_with_the_papers_four_the_earth_site_filter_matches_its_flat_twin() {
    let (p, f) = (
        solve("pint_1us", &PAPER_FOUR, 1),
        solve("flat_1us", &PAPER_FOUR, 1),
    );
    let q = p.rms_m / f.rms_m;
    println!("pint/flat RMS ratio {q:.4}");
    assert!((0.8..=1.2).contains(&q), "pint/flat RMS ratio {q}");
    assert_eq!((p.ok, f.ok), (1.0, 1.0), "every fix ok");
    assert!((0.5..=1.5).contains(&p.nees), "NEES/3 {}", p.nees);
}

/// The model's own floor: on noise-free TOAs (tagged 1 ns) the error is
/// what the model leaves out (the clock's planetary potentials, the
/// rotation's sub-metre residual), far below the 1-µs sets' ~40 m.
#[test]
fn on_noise_free_pint_toas_the_earth_site_filter_is_within_a_metre() {
    let p = solve("pint_noisefree", &[], 1);
    let f = solve("flat_noisefree", &[], 1);
    assert!(p.worst_m < 0.25, "pint noise-free worst {} m", p.worst_m);
    // The flat model's clock has no solar potential: its change over the
    // six hours (~1e-13 in rate) is left to the rate state.
    assert!(f.worst_m < 0.6, "flat noise-free worst {} m", f.worst_m);
}

/// The filter's own Earth rotation of date (`filter.earth.of_date`: SOFA's
/// IAU 2006/2000A pole and Earth rotation angle) and the site's ITRF
/// coordinates do as well as astropy's rotation by the script.
#[test]
fn on_pint_toas_the_rotation_of_date_does_as_well_as_astropys() {
    for variant in ["pint_1us", "pint_noisefree"] {
        let a = solve_with(variant, &[], 1, Rotation::Script);
        let b = solve_with(variant, &[], 1, Rotation::OfDate);
        println!("{variant}: of date / script RMS {:.4}", b.rms_m / a.rms_m);
        assert_eq!(b.ok, 1.0, "every fix ok");
        if variant == "pint_1us" {
            let q = b.rms_m / a.rms_m;
            assert!((0.95..=1.05).contains(&q), "of date / script {q}");
        } else {
            assert!(b.worst_m < 0.25, "noise-free worst {} m", b.worst_m);
        }
    }
}

/// Without a date there is no rotation of date: a typed error that says
/// what to give, not a guess.
#[test]
fn the_rotation_of_date_needs_a_dated_time_origin() {
    let set = load("gbt_6h_10s", "flat_1us", &[]);
    let f = filter_with(&set, 1, false, Rotation::OfDate);
    let frame = pulsar_nav::frame::NullFrame::new(set.sources().to_vec()).unwrap();
    let e = pulsar_nav::filter::Ekf::new(f, frame, Propagation::flat()).unwrap_err();
    assert_eq!(e, pulsar_nav::filter::FilterError::EarthOfDateUndated);
    assert!(e.to_string().contains("time_origin_mjd"), "{e}");
}

/// `filter.earth.of_date` at GBT on MJD 60800 (UT1 − UTC 0.0302825 s,
/// IERS-B): SOFA in Rust gives astropy's pole and angle ([`EARTH`], from
/// `scripts/earth_orientation.py`) over the six hours.
#[test]
fn the_rotation_of_date_is_astropys() {
    let origin = Tdb::from_mjd(60_795, Dd::ZERO);
    let start = 432_069.185_4;
    let mid = start + 3.0 * 3600.0;
    let spin = EarthSpin::of_date(origin, mid, 0.030_282_5).unwrap();
    let dp = (Vector3::from(spin.pole) - Vector3::from(EARTH.pole)).norm();
    println!("pole {dp:.2e} rad from astropy's");
    assert!(dp < 1e-11, "pole {dp} rad apart");
    for t in [start, mid, start + 6.0 * 3600.0] {
        let a = spin.angle_at_t0_rad + spin.rate_rad_s * t;
        let b = EARTH.angle_at_t0_rad + EARTH.rate_rad_s * t;
        let d =
            (a - b + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU) - std::f64::consts::PI;
        println!("angle {d:.2e} rad from astropy's at {t} s");
        // 1e-8 rad is 0.05 m at the site.
        assert!(d.abs() < 1e-8, "angle {d} rad apart at {t} s");
    }
}
