//! Solving receptions computed in closed form for a receiver at rest: an
//! independent check of the whole engine that does not rely on the
//! simulator. Pulse k of source N reaches x0 at c t = k lambda_N - nhat·x0.

use nalgebra::Vector3;
use pulsar_nav::arrival::Arrival;
use pulsar_nav::dd::Dd;
use pulsar_nav::engine::{Method, NavConfig, Navigator, OriginMode};
use pulsar_nav::frame::NullFrame;
use pulsar_nav::solver::Alignment;
use pulsar_nav::source::{paper_quartet, SourceId, C_M_PER_S};
use pulsar_nav::time::ClockTime;

/// Every pulse received in [t0, t0 + seconds].
fn arrivals(
    frame: &NullFrame,
    x0: Vector3<f64>,
    t0: f64,
    seconds: f64,
    numbered: bool,
) -> Vec<Arrival> {
    let mut v = Vec::new();
    for (i, s) in frame.sources().iter().enumerate() {
        let lam = s.wavelength_m();
        let p = s.period_s();
        let k0 = ((t0 * C_M_PER_S + s.nhat().dot(&x0)) / lam.to_f64()).ceil() as i64;
        let n = (seconds / p) as i64;
        for k in k0..k0 + n {
            let ct = Dd::from_i64(k) * lam - Dd::from_f64(s.nhat().dot(&x0));
            let t = ct / Dd::from_f64(C_M_PER_S);
            v.push(Arrival {
                source: SourceId(i),
                clock: ClockTime::from_seconds_dd(t).unwrap(),
                pulse: numbered.then_some(k),
                sigma_s: 1e-9,
            });
        }
    }
    v.sort_by_key(|a| a.clock);
    v
}

fn run(cfg: NavConfig, arr: &[Arrival], frame: NullFrame) -> Vec<pulsar_nav::solver::Fix> {
    let mut nav = Navigator::new(frame, cfg).unwrap();
    let mut fixes = vec![];
    for a in arr {
        nav.push(*a).unwrap();
        fixes.extend(nav.drain_ready().into_iter().filter_map(|f| f.result.ok()));
    }
    fixes
}

#[test]
fn absolute_octets_and_window_reproduce_rest_to_a_millimetre() {
    let frame = NullFrame::new(paper_quartet()).unwrap();
    let x0 = Vector3::new(1.2e11, -7.0e10, 3.0e10);
    // Start at day 30 (pulse numbers ~3e8..1.7e9) so that the phases are
    // large, as over days.
    let arr = arrivals(&frame, x0, 30.0 * 86400.0, 3.0, true);
    for method in [
        Method::Octet,
        Method::OctetGrid,
        Method::Window {
            width_s: 1.0,
            degree: 1,
            alignment: Alignment::Centred,
        },
    ] {
        let cfg = NavConfig {
            method,
            fix_interval_s: 0.25,
            origin: OriginMode::Absolute,
            ..NavConfig::default()
        };
        let fixes = run(cfg, &arr, frame.clone());
        assert!(fixes.len() >= 4, "{method:?}: {} fixes", fixes.len());
        for f in &fixes {
            let ct_true = f.epoch.seconds_dd() * Dd::from_f64(C_M_PER_S);
            let dt = (f.event.ct_m - ct_true).to_f64();
            let dx = (f.event.pos_m - x0).norm();
            assert!(
                dx < 1e-3 && dt.abs() < 1e-3,
                "{method:?} at {}: dx {dx} dt {dt}",
                f.epoch
            );
            assert!(
                f.velocity_mps.norm() < 1e-3,
                "{method:?} {} {}",
                f.velocity_mps,
                f.four_velocity
            );
            assert!(f.clock_rate.abs() < 1e-12, "{}", f.clock_rate);
        }
    }
}

#[test]
fn counted_pulses_give_positions_relative_to_first_reception() {
    let frame = NullFrame::new(paper_quartet()).unwrap();
    let x0 = Vector3::new(5.0e6, 1.0e6, -2.0e6);
    let arr = arrivals(&frame, x0, 10.0, 2.0, false);
    let t0 = arr[0].clock;
    for method in [Method::Octet, Method::OctetGrid] {
        let cfg = NavConfig {
            method,
            fix_interval_s: 0.1,
            ..NavConfig::default()
        };
        let fixes = run(cfg, &arr, frame.clone());
        assert!(fixes.len() > 10, "{method:?}: {} fixes", fixes.len());
        for f in &fixes {
            // At rest: relative position zero, relative time = epoch - t0.
            let ct_rel = (f.epoch - t0).seconds_f64() * C_M_PER_S;
            assert!(f.event.pos_m.norm() < 1e-3, "{method:?}: {}", f.event.pos_m);
            assert!((f.event.ct_m.to_f64() - ct_rel).abs() < 1e-3, "{method:?}");
        }
    }
}
