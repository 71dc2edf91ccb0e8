//! The paper's octet at reception events (`Method::Octet`) against the
//! simulator's truth: noise-free to a millimetre, fixes at receptions of the
//! largest-period source, and with 1 ns noise errors that match the fixes'
//! own covariance. All seeds are fixed.

mod common;

use common::sim::solve;
use pulsar_nav::engine::{Method, NavConfig};
use pulsar_nav::sim::scenario::{Scenario, Simulation};
use pulsar_nav::solver::{Fix, SolverKind};
use pulsar_nav::source::six_msp_set;
use pulsar_nav::time::ClockTime;

/// Index of the largest-period source.
fn reference(sim: &Simulation) -> usize {
    let p: Vec<f64> = sim.frame.sources().iter().map(|s| s.period_s()).collect();
    (0..p.len()).max_by(|&a, &b| p[a].total_cmp(&p[b])).unwrap()
}

/// Every fix is at a reception of the reference, at or after its grid epoch
/// (the first such reception), and the epochs strictly increase.
fn assert_at_reference_receptions(sim: &Simulation, fixes: &[Fix], interval_s: f64) {
    let r = reference(sim);
    let mut rx: Vec<ClockTime> = sim
        .arrivals
        .iter()
        .filter(|a| a.source.0 == r)
        .map(|a| a.clock)
        .collect();
    rx.sort();
    let grid = pulsar_nav::time::ClockDuration::from_seconds_f64(interval_s).unwrap();
    for w in fixes.windows(2) {
        assert!(w[0].epoch < w[1].epoch, "{} !< {}", w[0].epoch, w[1].epoch);
    }
    for f in fixes {
        let i = rx
            .binary_search(&f.epoch)
            .unwrap_or_else(|_| panic!("fix at {} is not a reception of the reference", f.epoch));
        // The grid epoch just at or before this reception lies after the
        // previous reception: this is the first reception at or after it.
        let k = f.epoch.attos().div_euclid(grid.attos());
        let g = ClockTime::from_attos(k * grid.attos());
        assert!(
            i == 0 || rx[i - 1] < g,
            "fix at {} is not the first after {g}",
            f.epoch
        );
        assert_eq!(f.method, SolverKind::Octet);
    }
}

#[test]
fn noise_free_paper_octet_is_within_a_millimetre_at_rest_and_at_parkes() {
    for sc in [
        Scenario::rest().duration_s(20.0),
        Scenario::parkes().duration_s(20.0).every_pulse(),
    ] {
        let sim = sc.noise_s(0.0).seed(1).build().unwrap();
        let (fixes, st) = solve(&sim, Method::Octet, 0.1);
        println!(
            "{}: paper octet noise-free max 3-D error {:.3e} m, time {:.3e} s, {} fixes",
            sim.name, st.max_3d_m, st.rms_time_s, st.n
        );
        assert!(st.n >= 190, "{}: {} fixes", sim.name, st.n);
        assert_eq!(st.n, fixes.len());
        assert!(
            st.max_3d_m <= 1e-3,
            "{}: max error {} m",
            sim.name,
            st.max_3d_m
        );
        assert!(
            st.rms_time_s * 299_792_458.0 <= 1e-3,
            "{}: time error {} s",
            sim.name,
            st.rms_time_s
        );
        assert_at_reference_receptions(&sim, &fixes, 0.1);
    }
}

#[test]
fn noise_free_paper_octet_with_six_sources_uses_every_source() {
    // With more than four sources every other source gets its pair after
    // r_1 and after r_5; the reference is the largest-period one.
    let sim = Scenario::rest()
        .sources(six_msp_set())
        .duration_s(10.0)
        .noise_s(0.0)
        .seed(2)
        .build()
        .unwrap();
    let (fixes, st) = solve(&sim, Method::Octet, 0.1);
    println!(
        "six MSPs at rest: max 3-D error {:.3e} m, {} fixes",
        st.max_3d_m, st.n
    );
    assert!(st.n >= 95, "{} fixes", st.n);
    assert!(st.max_3d_m <= 1e-3, "max error {} m", st.max_3d_m);
    assert!(fixes.iter().all(|f| f.n_used() == 6));
    assert_at_reference_receptions(&sim, &fixes, 0.1);
}

#[test]
fn paper_octet_rest_1ns_errors_match_its_own_covariance() {
    // Octets 50 ms apart do not share receptions (one spans ~2 reference
    // periods, 16 ms): independent fixes.
    let sim = Scenario::rest()
        .duration_s(60.0)
        .noise_s(1e-9)
        .seed(21)
        .build()
        .unwrap();
    let (fixes, st) = solve(&sim, Method::Octet, 0.05);
    let ratio = st.rms_3d_m / st.rms_sigma_3d_m;
    println!(
        "paper octet rest 1 ns: {} fixes, RMS {:.2} m, own sigma {:.2} m, ratio {ratio:.3}",
        st.n, st.rms_3d_m, st.rms_sigma_3d_m
    );
    assert!(st.n >= 1150, "{} fixes", st.n);
    assert!((0.8..=1.25).contains(&ratio), "RMS/sigma = {ratio}");
    assert_at_reference_receptions(&sim, &fixes, 0.05);
}

#[test]
fn grid_octet_keeps_its_grid_epochs_and_paper_octet_moves_to_receptions() {
    let sim = Scenario::rest()
        .duration_s(5.0)
        .noise_s(1e-9)
        .seed(3)
        .build()
        .unwrap();
    let (grid, _) = solve(&sim, Method::OctetGrid, 0.25);
    let (paper, _) = solve(&sim, Method::Octet, 0.25);
    assert!(grid.len() >= 18 && paper.len() >= 18);
    for f in &grid {
        assert_eq!(f.epoch.attos() % 250_000_000_000_000_000, 0, "{}", f.epoch);
        assert_eq!(f.method, SolverKind::OctetGrid);
    }
    let r = reference(&sim);
    let period = sim.frame.sources()[r].period_s();
    for f in &paper {
        let since_grid = (f.epoch.attos() % 250_000_000_000_000_000) as f64 * 1e-18;
        assert!(
            since_grid >= 0.0 && since_grid <= period * 1.001,
            "{}",
            f.epoch
        );
    }
}

#[test]
fn solver_method_names_both_octets() {
    use pulsar_nav::params::{nav_setup, parse_params_yaml};
    let setup = |m: &str| {
        let yaml = format!("/**:\n  ros__parameters:\n    solver:\n      method: {m}\n");
        nav_setup(&parse_params_yaml(&yaml, "pulsar_nav", None).unwrap())
    };
    assert_eq!(setup("octet").unwrap().cfg.method, Method::Octet);
    assert_eq!(setup("octet-grid").unwrap().cfg.method, Method::OctetGrid);
    let err = setup("octet_grid").unwrap_err().to_string();
    assert!(err.contains("one of: octet, octet-grid, window"), "{err}");
    assert_eq!(
        NavConfig {
            method: Method::Octet,
            ..NavConfig::default()
        }
        .solver()
        .kind(),
        SolverKind::Octet
    );
    assert_eq!(
        NavConfig {
            method: Method::OctetGrid,
            ..NavConfig::default()
        }
        .solver()
        .kind(),
        SolverKind::OctetGrid
    );
}

/// The grid variant's behaviour, as it was for `Method::Octet` before the
/// paper's recipe took that name.
#[test]
fn octet_grid_noise_free_reproduces_rest_and_parkes_to_1_cm() {
    for sc in [
        Scenario::rest().duration_s(20.0),
        Scenario::parkes().duration_s(20.0).every_pulse(),
    ] {
        let sim = sc.noise_s(0.0).seed(1).build().unwrap();
        let (_, st) = solve(&sim, Method::OctetGrid, 0.1);
        println!(
            "{}: octet-grid noise-free max 3-D error {:.3e} m over {} fixes",
            sim.name, st.max_3d_m, st.n
        );
        assert!(st.n > 150, "{} fixes", st.n);
        assert!(
            st.max_3d_m <= 0.01,
            "{}: max error {} m",
            sim.name,
            st.max_3d_m
        );
    }
}

#[test]
fn octet_grid_rest_1ns_is_tens_of_metres_and_matches_its_covariance() {
    // Interpolation between bracketing receptions: range error about
    // sqrt(2/3) c 1 ns per source, times PDOP 162.5.
    let sim = Scenario::rest()
        .duration_s(60.0)
        .noise_s(1e-9)
        .seed(5)
        .build()
        .unwrap();
    let (_, st) = solve(&sim, Method::OctetGrid, 0.05);
    let ratio = st.rms_3d_m / st.rms_sigma_3d_m;
    println!(
        "octet-grid rest 1 ns: {} fixes, RMS {:.2} m, own sigma {:.2} m, ratio {ratio:.3}",
        st.n, st.rms_3d_m, st.rms_sigma_3d_m
    );
    assert!(st.n >= 1150, "{} fixes", st.n);
    assert!((25.0..60.0).contains(&st.rms_3d_m), "RMS {}", st.rms_3d_m);
    assert!((0.8..=1.25).contains(&ratio), "RMS/sigma = {ratio}");
}

#[test]
fn a_grid_finer_than_the_reference_period_gives_one_fix_per_reference_reception() {
    // Grid 2 ms, reference period 8.123 ms: several grid epochs map to the
    // same reception; it is solved once.
    let sim = Scenario::rest()
        .duration_s(1.0)
        .noise_s(0.0)
        .seed(4)
        .build()
        .unwrap();
    let (fixes, st) = solve(&sim, Method::Octet, 0.002);
    let r = reference(&sim);
    let receptions = sim.arrivals.iter().filter(|a| a.source.0 == r).count();
    println!(
        "{} fixes from {receptions} reference receptions",
        fixes.len()
    );
    // Every reception but one before the first grid epoch and the last
    // (no r_5 after it), give or take one.
    assert!(
        fixes.len() + 3 >= receptions && fixes.len() < receptions,
        "{} fixes, {receptions} receptions",
        fixes.len()
    );
    assert!(st.max_3d_m <= 1e-3, "max error {} m", st.max_3d_m);
    assert_at_reference_receptions(&sim, &fixes, 0.002);
}
