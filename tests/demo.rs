//! The demo's scenarios (the paper's figures), checked two-sided against
//! the solver's own covariance and the independent Cramér–Rao bound of
//! `src/crb.rs`, on shorter spans than the demo's and other seeds; and the
//! `demo` command itself writes its table and its four plots.

use std::process::Command;

use pulsar_nav::cli::demo::{
    coordinate_rms, octet_crb, parkes_figure, rest_figure, rms_crb, PLOTS,
};
use pulsar_nav::evaluate::{summarize, FixError};
use pulsar_nav::gravity::PropagationModel;
use pulsar_nav::solver::Alignment;

/// Per-coordinate mean error, (c t, x, y, z), m.
fn mean(errs: &[FixError]) -> [f64; 4] {
    let n = errs.len() as f64;
    let mut m = [0.0; 4];
    for e in errs {
        for (mk, ek) in m.iter_mut().zip(e.error.iter()) {
            *mk += ek / n;
        }
    }
    m
}

/// Per-coordinate RMS of the fixes' own sigma, m.
fn sigma_rms(errs: &[FixError]) -> [f64; 4] {
    let n = errs.len() as f64;
    let mut s = [0.0; 4];
    for e in errs {
        for (sk, ek) in s.iter_mut().zip(e.sigma.iter()) {
            *sk += ek.powi(2) / n;
        }
    }
    s.map(f64::sqrt)
}

#[test]
fn fig1_2_octet_at_rest_reaches_its_bound_and_x_scatters_most() {
    let rest = rest_figure(7, 30.0).unwrap();
    let s = summarize(&rest.errs);
    let crb = rest.crb_m.expect("octets rebuilt");
    eprintln!(
        "rest octet: {} fixes, RMS {:.2} m, sigma {:.2} m, CRB {crb:.2} m",
        s.n, s.rms_3d_m, s.rms_sigma_3d_m
    );
    assert!(s.n >= 110, "{}", s.n);
    // Eight readings for eight unknowns: the octet's covariance is the bound.
    assert!((s.rms_sigma_3d_m / crb - 1.0).abs() < 0.01, "{s:?} {crb}");
    // ~120 independent 3-D draws: the RMS is within ~4 sigma of the bound.
    let r = s.rms_3d_m / crb;
    assert!((0.85..1.15).contains(&r), "RMS/CRB {r}");
    // Nowhere near the paper's "< 0.40 m" (GDOP 189), and not absurd either.
    assert!((30.0..90.0).contains(&s.rms_3d_m), "{}", s.rms_3d_m);
    // The paper's remark: x scatters more than the others (source geometry).
    let c = coordinate_rms(&rest.errs);
    let sig = sigma_rms(&rest.errs);
    assert!(sig[1] > sig[2] && sig[1] > sig[3], "{sig:?}");
    assert!(c[1] > c[3], "{c:?}");
    // Unbiased: every coordinate's mean within 4 sigma of the mean.
    let m = mean(&rest.errs);
    let n = rest.errs.len() as f64;
    for k in 0..4 {
        assert!(m[k].abs() < 4.0 * sig[k] / n.sqrt(), "{k}: {m:?} {sig:?}");
    }
}

#[test]
fn fig3_parkes_with_the_suns_delay_is_unbiased_and_at_its_bound() {
    // One day instead of three (the demo's), another seed.
    let p = parkes_figure(5, 86_400.0).unwrap();
    assert_eq!(p.sim.gravity.model(), PropagationModel::Sun);
    // Window solver, the declared (Sun's) delay applied.
    let (fixes, errs) = &p.window;
    let s = summarize(errs);
    let crb = rms_crb(&p.sim, fixes, 1e-6, 2, Alignment::Centred);
    eprintln!(
        "Parkes 1 d window: {} fixes, RMS {:.0} m, sigma {:.0} m, CRB {crb:.0} m, bias {:.0} m",
        s.n, s.rms_3d_m, s.rms_sigma_3d_m, s.bias_m
    );
    assert!(s.n >= 280, "{}", s.n);
    assert!((s.rms_sigma_3d_m / crb - 1.0).abs() < 0.05, "{s:?} {crb}");
    let r = s.rms_3d_m / crb;
    assert!((0.8..1.25).contains(&r), "RMS/CRB {r}");
    let r = s.rms_3d_m / s.rms_sigma_3d_m;
    assert!((0.8..1.25).contains(&r), "RMS/sigma {r}");
    // Not biased: each coordinate's mean within 4 sigma of the mean (fixes
    // every 300 s from 600-s windows: adjacent ones share half their
    // pulses, so about n/2 independent draws).
    let m = mean(errs);
    let sig = sigma_rms(errs);
    let n_eff = errs.len() as f64 / 2.0;
    for k in 0..4 {
        assert!(
            m[k].abs() < 4.0 * sig[k] / n_eff.sqrt(),
            "{k}: {m:?} {sig:?}"
        );
    }
    // Every fix passes its chi-square test.
    assert!(
        fixes.iter().all(|f| f.status.label() == "ok"),
        "flagged fixes"
    );
    // The same pulses solved flat are biased by hundreds of km (the
    // issue's 320 km on the held-out Parkes sets), far outside their sigma.
    let fs = summarize(&p.window_flat.1);
    eprintln!("Parkes 1 d window, delay ignored: bias {:.0} m", fs.bias_m);
    assert!(
        fs.bias_m > 100e3 && fs.bias_m > 20.0 * s.rms_sigma_3d_m,
        "{fs:?}"
    );
    // The paper's octet, delay applied: at its bound, unbiased.
    let (ofix, oerr) = &p.octet;
    let os = summarize(oerr);
    let ocrb = octet_crb(&p.sim, ofix).expect("octets rebuilt");
    eprintln!(
        "Parkes 1 d octet: {} fixes, RMS {:.0} m, CRB {ocrb:.0} m, bias {:.0} m",
        os.n, os.rms_3d_m, os.bias_m
    );
    assert!(os.n > 4000, "{}", os.n);
    let r = os.rms_3d_m / ocrb;
    assert!((0.9..1.1).contains(&r), "octet RMS/CRB {r}");
    let om = mean(oerr);
    let osig = sigma_rms(oerr);
    for k in 0..4 {
        let lim = 4.0 * osig[k] / (oerr.len() as f64).sqrt();
        assert!(om[k].abs() < lim, "{k}: {om:?}");
    }
}

#[test]
fn demo_command_prints_the_table_and_writes_the_figures() {
    let dir = std::env::temp_dir().join(format!("pulsar-nav-demo-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let out = Command::new(env!("CARGO_BIN_EXE_pulsar-nav"))
        .args(["demo", "--out"])
        .arg(&dir)
        .output()
        .expect("run pulsar-nav demo");
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    for want in [
        "octet (paper)",
        "window 600 s, deg 2",
        "window, delay ignored",
        "Parkes, 3 d, 10 s, 1 µs, sun",
        "GDOP 189.2",
        "not \"< 0.40 m\"",
    ] {
        assert!(text.contains(want), "missing {want:?} in:\n{text}");
    }
    for f in PLOTS {
        let svg = std::fs::read_to_string(dir.join(f)).unwrap();
        assert!(svg.contains("<svg") && svg.len() > 10_000, "{f}");
    }
    std::fs::remove_dir_all(&dir).ok();
}
