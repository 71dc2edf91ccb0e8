#![allow(clippy::needless_range_loop)]
//! Numerical precision of r = X_N f^N over 30 days of phases (~1e8..1e9
//! cycles): our double-double path against an *exact* rational computation
//! from the same f64/double-double inputs, and against plain f64 (which
//! loses of the order of a metre).

use nalgebra::Vector3;
use num_bigint::BigInt;
use num_rational::BigRational;
use num_traits::{ToPrimitive, Zero};
use pulsar_nav::dd::Dd;
use pulsar_nav::frame::{NullFrame, WeightedDual};
use pulsar_nav::source::{paper_quartet, six_msp_set, SourceId, C_M_PER_S};

fn q(x: f64) -> BigRational {
    BigRational::from_float(x).expect("finite")
}

fn qd(x: Dd) -> BigRational {
    q(x.hi) + q(x.lo)
}

/// Solves (H'H) r = H' rho exactly, with rho_N = X_N c / f0_N.
fn exact_event(frame: &NullFrame, phases: &[Dd]) -> [BigRational; 4] {
    let n = frame.len();
    let c = BigRational::from_integer(BigInt::from(C_M_PER_S as i64));
    let mut a = vec![vec![BigRational::zero(); 5]; 4];
    for i in 0..n {
        let s = &frame.sources()[i];
        let h: Vec<BigRational> = frame.unit_row(SourceId(i)).iter().map(|&v| q(v)).collect();
        let rho = qd(phases[i]) * &c / qd(s.spin.f0_hz);
        for r in 0..4 {
            for col in 0..4 {
                a[r][col] = &a[r][col] + &h[r] * &h[col];
            }
            a[r][4] = &a[r][4] + &h[r] * &rho;
        }
    }
    // Gauss-Jordan, exact.
    for col in 0..4 {
        let piv = (col..4).find(|&r| !a[r][col].is_zero()).unwrap();
        a.swap(col, piv);
        let p = a[col][col].clone();
        for j in 0..5 {
            a[col][j] = &a[col][j] / &p;
        }
        for r in 0..4 {
            if r != col {
                let f = a[r][col].clone();
                for j in 0..5 {
                    let t = &f * &a[col][j];
                    a[r][j] = &a[r][j] - t;
                }
            }
        }
    }
    [
        a[0][4].clone(),
        a[1][4].clone(),
        a[2][4].clone(),
        a[3][4].clone(),
    ]
}

/// Phases of an event at day 30, 1.2 AU from the origin: X_N ~ 1.7e9 cycles
/// for B1937+21.
fn phases_at_day_30(frame: &NullFrame) -> Vec<Dd> {
    let ct = Dd::from_f64(30.0 * 86400.0).mul_f64(C_M_PER_S);
    let x = Vector3::new(1.1e11, -9.5e10, -4.1e10);
    frame
        .sources()
        .iter()
        .map(|s| (ct.add_f64(s.nhat().dot(&x))) / s.wavelength_m())
        .collect()
}

fn err_m(got: [f64; 4], exact: &[BigRational; 4]) -> f64 {
    // Differences are formed exactly, then rounded.
    let d: Vec<f64> = (0..4)
        .map(|i| (q(got[i]) - &exact[i]).to_f64().unwrap())
        .collect();
    d.iter().map(|x| x * x).sum::<f64>().sqrt()
}

fn check(frame: NullFrame) -> (f64, f64) {
    let phases = phases_at_day_30(&frame);
    assert!(phases.iter().any(|p| p.to_f64() > 1e9));
    let exact = exact_event(&frame, &phases);
    let dual = WeightedDual::new(&frame, &vec![1.0; frame.len()]).unwrap();
    let r = dual.event(&phases);
    // Compare ct in double-double: split it into two f64 terms exactly.
    let ours_ct_err = (qd(r.ct_m) - &exact[0]).to_f64().unwrap();
    let ours = err_m(
        [0.0, r.pos_m.x, r.pos_m.y, r.pos_m.z],
        &[
            BigRational::zero(),
            exact[1].clone(),
            exact[2].clone(),
            exact[3].clone(),
        ],
    )
    .hypot(ours_ct_err);
    // Plain f64: the same least-squares map in f64, applied to f64 phases.
    let naive = if frame.len() == 4 {
        let fdual = frame.dual_basis().unwrap();
        let r: nalgebra::Vector4<f64> = (0..4).map(|n| fdual[n] * phases[n].to_f64()).sum();
        err_m([r[0], r[1], r[2], r[3]], &exact)
    } else {
        let h = nalgebra::DMatrix::from_fn(frame.len(), 4, |i, j| frame.unit_row(SourceId(i))[j]);
        let rho = nalgebra::DVector::from_fn(frame.len(), |i, _| {
            phases[i].to_f64() * frame.sources()[i].wavelength_m().to_f64()
        });
        let ht = h.transpose();
        let r = (&ht * &h).try_inverse().unwrap() * (ht * rho);
        err_m([r[0], r[1], r[2], r[3]], &exact)
    };
    (ours, naive)
}

#[test]
fn paper_quartet_day_30_loses_under_a_millimetre() {
    let (ours, naive) = check(NullFrame::new(paper_quartet()).unwrap());
    println!("quartet: double-double error {ours:.3e} m, plain f64 {naive:.3e} m");
    assert!(ours < 1e-3, "double-double path lost {ours} m");
    assert!(
        naive > 1e-2,
        "plain f64 should lose centimetres or more, got {naive}"
    );
}

#[test]
fn six_pulsars_day_30_loses_under_a_millimetre() {
    let (ours, naive) = check(NullFrame::new(six_msp_set()).unwrap());
    println!("six: double-double error {ours:.3e} m, plain f64 {naive:.3e} m");
    assert!(ours < 1e-3, "double-double path lost {ours} m");
    assert!(naive > ours * 10.0, "plain f64 {naive} vs ours {ours}");
}
