//! The PINT data sets load through `pulsar_nav::timing` with the right
//! counts and pulse numbers, and the truth interpolation agrees with the
//! TOAs: on the flat-spacetime twin, `(c (TDB - PEPOCH) + nhat.x) / lambda`
//! equals the `-pn` pulse number at the truth event.

mod common;

use common::pint::{self, SplineEnd, Truth, SET_6H, SET_DENSE};
use pulsar_nav::dd::Dd;
use pulsar_nav::source::{Direction, Source};
use pulsar_nav::time::ClockTime;

/// README table order.
const NAMES: [&str; 6] = common::pint::PULSARS;

/// Dense-set TOA counts, README table order.
const DENSE_COUNTS: [usize; 6] = [7387, 12480, 19647, 38514, 10422, 11415];

/// Checks counts, pulse numbers and ordering of one loaded variant.
fn check_structure(set: &pint::PintSet, counts: &[usize], consecutive: bool, sigma_s: f64) {
    let what = format!("{}/{}", set.dir.display(), set.variant);
    assert_eq!(set.timing.epoch_mjd, 60800, "{what}");
    let names: Vec<&str> = set.sources().iter().map(|s| s.name.as_str()).collect();
    assert_eq!(names, NAMES, "{what}");
    let total: usize = counts.iter().sum();
    assert_eq!(set.arrivals().len(), total, "{what}");
    for (i, &count) in counts.iter().enumerate() {
        let info = set.pulsar_info(i);
        assert_eq!(set.tims[i].toas.len(), count, "{what} {}", info.name);
        assert_eq!(info.n_toas, count, "{what} {}: dataset.json", info.name);
        assert_eq!(set.pars[i].f0_text, info.f0_par, "{what} {}", info.name);
        let pulses: Vec<i64> = set
            .arrivals()
            .iter()
            .filter(|a| a.source.0 == i)
            .map(|a| a.pulse.expect("every TOA has -pn"))
            .collect();
        assert_eq!(pulses.len(), count);
        assert_eq!(pulses[0], info.first_pulse, "{what} {}", info.name);
        assert_eq!(pulses[count - 1], info.last_pulse, "{what} {}", info.name);
        assert!(
            pulses.windows(2).all(|w| w[1] > w[0]),
            "{what}: pulse order"
        );
        if consecutive {
            assert_eq!(
                (info.last_pulse - info.first_pulse + 1) as usize,
                count,
                "{what} {}: every pulse",
                info.name
            );
        }
    }
    assert!(
        set.arrivals().windows(2).all(|w| w[0].clock <= w[1].clock),
        "{what}: merged in clock order"
    );
    assert!(
        set.arrivals().iter().all(|a| a.sigma_s == sigma_s),
        "{what}"
    );
    // Every TOA is at or after the clock epoch (README: E = 60800).
    assert!(set.arrivals()[0].clock >= ClockTime::ZERO, "{what}");
}

#[test]
fn six_hour_set_counts_and_pulse_numbers() {
    for (variant, sigma) in [
        ("flat_noisefree", 1e-9),
        ("flat_1us", 1e-6),
        ("pint_noisefree", 1e-9),
        ("pint_1us", 1e-6),
    ] {
        let set = pint::load(SET_6H, variant, &[]);
        check_structure(&set, &[2160; 6], false, sigma);
    }
}

#[test]
fn dense_set_counts_and_pulse_numbers() {
    for (variant, sigma) in [
        ("flat_noisefree", 1e-9),
        ("flat_1ns", 1e-9),
        ("flat_1us", 1e-6),
        ("pint_noisefree", 1e-9),
        ("pint_1ns", 1e-9),
        ("pint_1us", 1e-6),
    ] {
        let set = pint::load(SET_DENSE, variant, &[]);
        check_structure(&set, &DENSE_COUNTS, true, sigma);
    }
}

#[test]
fn subset_keeps_the_requested_order() {
    let want = ["J0437-4715", "B1937+21", "J1730-2304", "J2322+2057"];
    let set = pint::load(SET_6H, "flat_1us", &want);
    let names: Vec<&str> = set.sources().iter().map(|s| s.name.as_str()).collect();
    assert_eq!(names, want);
    assert_eq!(set.arrivals().len(), 4 * 2160);
    for a in set.arrivals() {
        let first = set.pulsar_info(a.source.0).first_pulse;
        assert!(a.pulse.unwrap() >= first);
    }
}

/// `(c (TDB - PEPOCH) + nhat.x) / lambda - pn` at the truth event, cycles.
fn phase_residual(truth: &Truth, src: &Source, clock: ClockTime, pn: i64) -> f64 {
    let st = truth
        .state(clock)
        .expect("every TOA lies inside the truth node range");
    let n = src.nhat();
    let x = st.event.pos_m;
    let ndotx = Dd::prod(n.x, x.x) + Dd::prod(n.y, x.y) + Dd::prod(n.z, x.z);
    let cycles = (st.event.ct_m + ndotx) / src.wavelength_m();
    (cycles - Dd::from_i64(pn)).to_f64()
}

/// Max |residual| in cycles and in seconds, per source.
fn residuals(set: &pint::PintSet) -> Vec<(f64, f64, f64)> {
    let mut out = vec![(0.0f64, f64::INFINITY, f64::NEG_INFINITY); set.sources().len()];
    for a in set.arrivals() {
        let src = &set.sources()[a.source.0];
        let r = phase_residual(&set.truth, src, a.clock, a.pulse.unwrap());
        let r_s = r * src.period_s();
        let o = &mut out[a.source.0];
        o.0 = o.0.max(r.abs());
        o.1 = o.1.min(r_s);
        o.2 = o.2.max(r_s);
    }
    out
}

#[test]
fn flat_noisefree_phase_condition_holds_at_the_truth() {
    for set_name in [SET_6H, SET_DENSE] {
        let set = pint::load(set_name, "flat_noisefree", &[]);
        for (i, (max_cycles, lo_s, hi_s)) in residuals(&set).into_iter().enumerate() {
            let name = &set.sources()[i].name;
            eprintln!(
                "{set_name} {name}: max |phase - pn| = {max_cycles:.3e} cycles ({:.3e} s)",
                lo_s.abs().max(hi_s.abs())
            );
            assert!(
                max_cycles < 1e-6,
                "{set_name} {name}: {max_cycles:e} cycles"
            );
        }
        // With PINT's own unit vectors (dataset.json) instead of the .par
        // formula (they differ by <= 5.1e-16, i.e. <= 0.26 ps at 1 AU), what
        // is left is the f64 rounding of the interpolated position: < 0.2 ps.
        let mut worst_s: f64 = 0.0;
        for a in set.arrivals() {
            let src = &set.sources()[a.source.0];
            let info = set.pulsar_info(a.source.0);
            let pint_src =
                Source::new(src.name.clone(), src.spin, Direction::Icrs(info.nhat_icrs)).unwrap();
            let r = phase_residual(&set.truth, &pint_src, a.clock, a.pulse.unwrap());
            worst_s = worst_s.max((r * src.period_s()).abs());
        }
        eprintln!("{set_name}: with PINT's nhat, max |phase - pn| = {worst_s:.3e} s");
        assert!(worst_s < 2e-13, "{set_name}: {worst_s:e} s");
    }
}

#[test]
fn pint_noisefree_residual_is_the_solar_shapiro_delay() {
    // pint: t - PEPOCH + nhat.x/c - Dshap = k T, so the flat residual in
    // seconds is +Dshap; it must lie within PINT's range for the set.
    for set_name in [SET_6H, SET_DENSE] {
        let set = pint::load(set_name, "pint_noisefree", &[]);
        for (i, (_, lo_s, hi_s)) in residuals(&set).into_iter().enumerate() {
            let info = set.pulsar_info(i);
            let (_, min_us, max_us) = info.shapiro_us;
            let tol_us = 1e-3;
            assert!(
                lo_s * 1e6 >= min_us - tol_us && hi_s * 1e6 <= max_us + tol_us,
                "{set_name} {}: residual {:.6}..{:.6} us, Shapiro {min_us:.6}..{max_us:.6} us",
                info.name,
                lo_s * 1e6,
                hi_s * 1e6
            );
        }
    }
}

#[test]
fn noise_is_shared_between_pint_and_flat() {
    let load = |v| pint::load(SET_6H, v, &[]);
    let (pn, p1, fnf, f1) = (
        load("pint_noisefree"),
        load("pint_1us"),
        load("flat_noisefree"),
        load("flat_1us"),
    );
    let mut max_as = 0i128;
    for i in 0..6 {
        let toas = |s: &pint::PintSet| s.tims[i].toas.clone();
        let (a, b, c, d) = (toas(&pn), toas(&p1), toas(&fnf), toas(&f1));
        for k in 0..a.len() {
            assert_eq!(a[k].pulse_number, d[k].pulse_number);
            let dp = b[k].clock - a[k].clock;
            let df = d[k].clock - c[k].clock;
            max_as = max_as.max((dp - df).attos().abs());
        }
    }
    // Each MJD is rounded to 1e-20 day = 864 as: four roundings.
    assert!(max_as <= 4 * 864, "{max_as} as");
}

#[test]
fn truth_interpolation_reproduces_nodes_and_cubics() {
    let dir = pint::set_dir(SET_6H);
    let nak = Truth::load(&dir.join("truth.csv"), SplineEnd::NotAKnot);
    let nat = Truth::load(&dir.join("truth.csv"), SplineEnd::Natural);
    let n = nak.clock_s.len();
    assert_eq!(n, 2173);
    let mut max_end_diff: f64 = 0.0;
    for i in 0..n {
        let c = ClockTime::from_seconds_dd(nak.clock_s[i]).unwrap();
        let st = nak.state(c).unwrap();
        let dt = (st.tdb_since_pepoch_s - nak.tdb_s[i]).to_f64();
        assert!(dt.abs() < 1e-15, "node {i}: {dt:e} s");
        assert!((st.event.pos_m - nak.pos_m[i]).norm() < 1e-4, "node {i}");
        assert!((st.vel_mps - nak.vel_mps[i]).norm() < 1e-9, "node {i}");
        // Half-way between nodes, away from the ends, the end condition
        // does not matter.
        if (10..n - 11).contains(&i) {
            let mid = ClockTime::from_seconds_dd(nak.clock_s[i].add_f64(5.0)).unwrap();
            let d =
                (nak.tdb_since_pepoch(mid).unwrap() - nat.tdb_since_pepoch(mid).unwrap()).to_f64();
            max_end_diff = max_end_diff.max(d.abs());
        }
    }
    eprintln!("not-a-knot vs natural, 10+ nodes from the ends: {max_end_diff:.3e} s");
    assert!(max_end_diff < 1e-13, "{max_end_diff:e} s");
    assert!(nak
        .state(ClockTime::from_seconds_f64(-61.0).unwrap())
        .is_none());
    assert!(nak
        .state(ClockTime::from_seconds_f64(21661.0).unwrap())
        .is_none());

    // A not-a-knot spline reproduces any cubic exactly.
    let xs = [0.0, 1.0, 2.5, 3.0, 4.5, 6.0, 7.0];
    let f = |x: f64| 0.01 * x * x * x - 0.05 * x * x + 0.02 * x - 5.0;
    let mut text =
        String::from("utc_mjd,clock_s,tdb_s_since_pepoch,x_m,y_m,z_m,vx_mps,vy_mps,vz_mps\n");
    for x in xs {
        text += &format!("0,{x},{},0,0,0,1,1,1\n", x + 100.0 + f(x));
    }
    let t = Truth::parse(&text, SplineEnd::NotAKnot);
    for k in 0..=70 {
        let x = k as f64 * 0.1;
        let got = t
            .tdb_since_pepoch(ClockTime::from_seconds_f64(x).unwrap())
            .unwrap();
        let want = x + 100.0 + f(x);
        assert!((got.to_f64() - want).abs() < 1e-12, "{x}: {got} vs {want}");
    }
}
