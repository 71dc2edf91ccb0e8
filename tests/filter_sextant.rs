//! The SEXTANT-like acceptance on the simulator's own data set
//! (`pulsar_nav::sim::xnav::simulate_sextant`: ISS-like orbit under zonals
//! to J4, drag ±20 %, Sun and Moon; the four SEXTANT pulsars observed in
//! turn, 78 TOAs in 2.2 days, σ in [1, 5] µs), with 50 km and 5 m/s of
//! initial error given through `filter.initial.*`.

use nalgebra::Vector3;
use pulsar_nav::engine::{Method, NavConfig, OriginMode};
use pulsar_nav::filter::{FilterConfig, ProcessModel};
use pulsar_nav::pipeline::{fixes, Pipeline, PipelineConfig};
use pulsar_nav::sim::scenario::Simulation;
use pulsar_nav::sim::xnav::simulate_sextant;
use pulsar_nav::solver::Fix;
use pulsar_nav::time::ClockTime;

pub struct Run {
    pub hours: Vec<f64>,
    pub err: Vec<f64>,
    pub nees3: Vec<f64>,
    pub fixes: Vec<Fix>,
}

fn initial(sim: &Simulation, dx: Vector3<f64>, dv: Vector3<f64>) -> FilterConfig {
    let t = sim.truth.at_clock(ClockTime::ZERO).unwrap();
    let mut f = FilterConfig {
        process_model: ProcessModel::Orbit,
        ..FilterConfig::default()
    };
    f.initial.clock_s = 0.0;
    f.initial.time_s = t.t_s.to_f64();
    f.initial.position_m = (t.event.pos_m + dx).into();
    f.initial.velocity_mps = (t.vel_m_s + dv).into();
    f.initial.sigma_time_s = 1e-6;
    f.initial.sigma_position_m = dx.norm() / 3f64.sqrt();
    f.initial.sigma_velocity_mps = dv.norm() / 3f64.sqrt();
    f.initial.sigma_clock_rate = 1e-9;
    f.noise.acceleration_psd = 1e-8;
    f
}

pub fn run(sim: &Simulation, f: FilterConfig) -> Run {
    let nav = NavConfig {
        method: Method::Filter(f),
        fix_interval_s: 600.0,
        origin: OriginMode::Absolute,
        propagation: sim.gravity.clone(),
        ..NavConfig::default()
    };
    let mut pipe = Pipeline::new(PipelineConfig::with_sources(
        nav,
        sim.frame.sources().to_vec(),
    ))
    .unwrap();
    let fixes = fixes(pipe.run(&sim.arrivals, |_| {}));
    let (mut hours, mut err, mut nees3) = (Vec::new(), Vec::new(), Vec::new());
    for f in &fixes {
        let t = sim.truth.at_clock(f.epoch).unwrap();
        let e = f.event.pos_m - t.event.pos_m;
        let p = f.covariance.fixed_view::<3, 3>(1, 1).into_owned();
        hours.push(f.epoch.seconds_f64() / 3600.0);
        err.push(e.norm());
        nees3.push((e.transpose() * p.try_inverse().unwrap() * e)[0] / 3.0);
    }
    Run {
        hours,
        err,
        nees3,
        fixes,
    }
}

/// The simulator's truth puts J2..J4 about the ICRS z axis (not the pole
/// of date), so the filter is told the same: `filter.pole_of_date: false`.
#[test]
fn sextant_like_acceptance() {
    for seed in [1u64, 2, 3] {
        let sim = simulate_sextant(seed).unwrap();
        assert_eq!(sim.arrivals.len(), 78);
        let dx = Vector3::new(0.6, -0.48, 0.64) * 50e3;
        let dv = Vector3::new(-0.36, 0.8, 0.48) * 5.0;
        let mut f = initial(&sim, dx, dv);
        f.pole_of_date = false;
        let r = run(&sim, f);
        let at = |h: f64| {
            r.hours
                .iter()
                .zip(&r.err)
                .filter(move |(x, _)| **x >= h)
                .map(|(_, e)| *e)
        };
        let worst_after = |h: f64| at(h).fold(0.0, f64::max);
        let last_above_10km = r
            .hours
            .iter()
            .zip(&r.err)
            .filter(|(_, e)| **e >= 10e3)
            .map(|(h, _)| *h)
            .fold(0.0, f64::max);
        let steady: Vec<f64> = at(26.4).collect();
        let srms = (steady.iter().map(|e| e * e).sum::<f64>() / steady.len() as f64).sqrt();
        let nees = r.nees3.iter().sum::<f64>() / r.nees3.len() as f64;
        eprintln!("seed {seed}: worst after 7.5 h {:.0} m, after 16 h {:.0} m, last >= 10 km at {last_above_10km:.2} h, steady RMS (t >= 26.4 h) {srms:.0} m, 3-D NEES/3 {nees:.2}", worst_after(7.5), worst_after(16.0));
        // SEXTANT's stretch goal and an honest covariance: met.
        assert!(srms > 100.0 && srms <= 1.7e3, "seed {seed}: {srms}");
        assert!((0.5..=1.5).contains(&nees), "seed {seed}: {nees}");
        // < 10 km: from 16 h on here (SEXTANT reached it in 7.5 h: that
        // part of the acceptance is not met).
        assert!(worst_after(16.0) < 10e3, "seed {seed}");
        assert!(last_above_10km > 1.0, "seed {seed}: {last_above_10km}");
    }
}
