//! The kinematic filter on the existing simulator, and the filter's
//! measurement model against the window solver's combine step.

use nalgebra::Vector3;
use pulsar_nav::dd::Dd;
use pulsar_nav::engine::{Method, NavConfig, OriginMode};
use pulsar_nav::filter::measurement::{innovation, PulseObservation};
use pulsar_nav::filter::{FilterConfig, ProcessModel};
use pulsar_nav::frame::{Event, NullFrame};
use pulsar_nav::gravity::Propagation;
use pulsar_nav::pipeline::{fixes, Pipeline, PipelineConfig};
use pulsar_nav::sim::scenario::Scenario;
use pulsar_nav::sim::worldline::Uniform;
use pulsar_nav::solver::{combine, CombineConfig, PhaseEstimate, SolverKind, SourceNote};
use pulsar_nav::source::{six_msp_set, SourceId};
use pulsar_nav::time::ClockTime;

/// In flat spacetime the filter's residual of a pulse is the combine
/// step's post-fit residual at the same event, bit for bit.
#[test]
fn the_measurement_model_is_the_window_solvers_to_the_last_bit() {
    let frame = NullFrame::new(six_msp_set()).unwrap();
    let event = Event {
        ct_m: Dd::from_f64(2.5e15).add_f64(0.123_456_789),
        pos_m: Vector3::new(1.2e11, -7.7e10, 3.1e10),
    };
    let epoch = ClockTime::from_seconds_f64(8.3e6).unwrap();
    let ests: Vec<Option<PhaseEstimate>> = (0..frame.len())
        .map(|i| {
            let id = SourceId(i);
            let h = frame.unit_row(id);
            let rho = event
                .ct_m
                .add_f64(h[1] * event.pos_m.x + h[2] * event.pos_m.y + h[3] * event.pos_m.z);
            // An integer pulse number near the event's phase, off by a few
            // cycles per source so that the residuals are not zero.
            let k = (rho / frame.wavelength(id)).to_f64().round() as i64 + (i as i64 % 3) - 1;
            Some(PhaseEstimate {
                phase: Dd::from_i64(k),
                var: 1e-4,
                rate: 0.0,
                rate_var: 1e-6,
                pulses: 1,
                fit_chi2: 0.0,
                fit_dof: 0,
            })
        })
        .collect();
    let notes = vec![SourceNote::Used; frame.len()];
    let fix = combine(
        &frame,
        &ests,
        &notes,
        epoch,
        None,
        &CombineConfig::default(),
        SolverKind::Window,
    )
    .unwrap();
    let u = fix.four_velocity;
    // A fixed reference: the event is (s_ct, x0 + p).
    let mut fixed_reference =
        nalgebra::SMatrix::<f64, 4, { pulsar_nav::filter::state::N }>::zeros();
    for k in 0..4 {
        fixed_reference[(k, k)] = 1.0;
    }
    let mut nonzero = 0;
    for (i, e) in ests.iter().enumerate() {
        let obs = PulseObservation {
            source: SourceId(i),
            clock: epoch,
            pulse: e.unwrap().phase.to_f64() as i64,
            sigma_s: 1e-6,
        };
        let inn = innovation(
            &frame,
            &Propagation::flat(),
            &obs,
            &fix.event,
            &u,
            &fixed_reference,
        )
        .unwrap();
        let want = fix.sources[i].postfit_m;
        assert_eq!(
            inn.y_m.to_bits(),
            want.to_bits(),
            "source {i}: {} vs {want}",
            inn.y_m
        );
        nonzero += usize::from(want.abs() > 1.0);
    }
    assert!(nonzero >= 3, "the residuals must not all vanish");
}

/// A receiver in uniform motion at 1 AU (the kinematic model's own case),
/// six pulsars observed one at a time (one TOA per 60-s dwell, in turn),
/// 100 ns, one day; the filter starts 10 km and 1 m/s off.
#[test]
fn kinematic_filter_on_one_toa_per_dwell() {
    let x0 = Vector3::new(1.496e11, 0.0, 0.0);
    let v = Vector3::new(0.0, 29_780.0, 0.0);
    let sim = Scenario::rest()
        .sources(six_msp_set())
        .worldline(Uniform::new(x0, v).unwrap())
        .noise_s(1e-7)
        .every_s(10.0)
        .duration_s(86_400.0)
        .seed(5)
        .build()
        .unwrap();
    let n = sim.frame.len();
    let mut arrivals: Vec<_> = sim
        .arrivals
        .iter()
        .copied()
        .filter(|a| {
            let slot = (a.clock.seconds_f64() / 60.0).floor() as usize;
            slot % n == a.source.0 && (a.clock.seconds_f64() % 60.0) < 10.0
        })
        .collect();
    arrivals.sort_by_key(|a| a.clock);
    assert!(
        arrivals.len() > 1300 && arrivals.len() < 1500,
        "{}",
        arrivals.len()
    );
    let t = sim.truth.at_clock(ClockTime::ZERO).unwrap();
    let mut f = FilterConfig {
        process_model: ProcessModel::Kinematic,
        ..FilterConfig::default()
    };
    let (dx, dv) = (Vector3::new(6e3, -8e3, 0.0), Vector3::new(0.0, 0.6, -0.8));
    f.initial.clock_s = 0.0;
    f.initial.time_s = t.t_s.to_f64();
    f.initial.position_m = (t.event.pos_m + dx).into();
    f.initial.velocity_mps = (t.vel_m_s + dv).into();
    f.initial.sigma_time_s = 1e-6;
    f.initial.sigma_position_m = 1e4 / 3f64.sqrt();
    f.initial.sigma_velocity_mps = 1.0 / 3f64.sqrt();
    f.initial.sigma_clock_rate = 1e-8;
    f.noise.acceleration_psd = 1e-12;
    let nav = NavConfig {
        method: Method::Filter(f),
        fix_interval_s: 60.0,
        origin: OriginMode::Absolute,
        ..NavConfig::default()
    };
    let mut pipe = Pipeline::new(PipelineConfig::with_sources(
        nav,
        sim.frame.sources().to_vec(),
    ))
    .unwrap();
    let fixes = fixes(pipe.run(&arrivals, |_| {}));
    let late: Vec<_> = fixes
        .iter()
        .filter(|f| f.epoch.seconds_f64() > 6.0 * 3600.0)
        .collect();
    let (mut e2, mut s2, mut nees) = (0.0, 0.0, 0.0);
    for fx in &late {
        let tr = sim.truth.at_clock(fx.epoch).unwrap();
        let e = fx.event.pos_m - tr.event.pos_m;
        let p = fx.covariance.fixed_view::<3, 3>(1, 1).into_owned();
        e2 += e.norm_squared();
        s2 += p.trace();
        nees += (e.transpose() * p.try_inverse().unwrap() * e)[0] / 3.0;
    }
    let k = late.len() as f64;
    let (rms, sig, nees) = ((e2 / k).sqrt(), (s2 / k).sqrt(), nees / k);
    let stats = pipe.navigator().unwrap().filter_stats().unwrap();
    eprintln!("{} fixes after 6 h: RMS {rms:.1} m, RMS sigma {sig:.1} m, RMS/sigma {:.2}, NEES/3 {nees:.2}, {:?}", late.len(), rms / sig, stats.ekf);
    assert!(late.len() > 1000);
    assert!(rms > 1.0 && rms < 100.0, "{rms}");
    assert!((0.7..=1.3).contains(&(rms / sig)), "{}", rms / sig);
    assert!((0.5..=1.5).contains(&nees), "{nees}");
    assert_eq!(stats.ekf.resets, 0);
}
