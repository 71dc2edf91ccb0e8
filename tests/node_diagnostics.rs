//! The node's `/diagnostics` for the solar-system model, driven through its
//! state machine without DDS: a SourceSet whose time origin lies outside
//! the ephemeris' span gives an ERROR `frame` status naming the span and no
//! fix; with the Sun's delay each source's `delay_us` and `visibility`
//! match the published NavFix; a receiver clock step is counted and kept by
//! the `clock` task, at WARN only while it is recent.

use pulsar_nav::cli::demo::sun_propagation;
use pulsar_nav::gravity::PropagationModel;
use pulsar_nav::msg::convert::{header_at, source_set, SourceSetInfo};
use pulsar_nav::msg::{DiagnosticArray, DiagnosticStatus, NavFix, PulseArrival, Time};
use pulsar_nav::params::{ParamMap, ParamValue};
use pulsar_nav::ros::node::state::{Effect, Names, NodeState};
use pulsar_nav::ros::params::ParamStore;
use pulsar_nav::sim::scenario::{Scenario, Simulation};

fn node() -> NodeState {
    let names = Names {
        node: "pulsar_nav".into(),
        input_topic: "/pulse_arrivals".into(),
        source_set_topic: "/source_set".into(),
    };
    let mut st = NodeState::new(names, ParamStore::new(&ParamMap::new()).unwrap()).unwrap();
    st.take_effects();
    st
}

/// Feeds a simulation, its SourceSet declaring the Sun's delay with coordinate
/// time 0 at TDB MJD `origin_mjd`; returns the NavFix messages published.
fn feed(st: &mut NodeState, sim: &Simulation, origin_mjd: &str) -> Vec<NavFix> {
    let info = SourceSetInfo {
        time_origin_mjd: origin_mjd.into(),
        time_scale: "TDB".into(),
        propagation_model: PropagationModel::Sun,
        ..SourceSetInfo::default()
    };
    st.on_source_set(source_set(&sim.frame, &info, sim.arrivals[0].clock, "icrs"));
    let mut fixes = Vec::new();
    for a in &sim.arrivals {
        let name = &sim.frame.source(a.source).name;
        let m = PulseArrival::from_arrival(a, name, header_at(a.clock, "")).unwrap();
        st.on_arrival(m, 0);
        for e in st.take_effects() {
            if let Effect::Fix(m) = e {
                fixes.push(m.detail);
            }
        }
    }
    fixes
}

fn task<'a>(d: &'a DiagnosticArray, name: &str) -> &'a DiagnosticStatus {
    d.status
        .iter()
        .find(|s| s.name == format!("pulsar_nav: {name}"))
        .unwrap_or_else(|| panic!("no {name} status in {d:?}"))
}

fn value<'a>(s: &'a DiagnosticStatus, key: &str) -> &'a str {
    s.values
        .iter()
        .find(|kv| kv.key == key)
        .map(|kv| kv.value.as_str())
        .unwrap_or_else(|| panic!("no {key} in {s:?}"))
}

fn stamp() -> Time {
    Time { sec: 0, nanosec: 0 }
}

#[test]
fn ephemeris_outside_its_span_is_a_frame_error_and_no_fix() {
    // Pulse numbers made with the Sun's delay (2025), declared as if coordinate
    // time 0 were MJD 40000 (1968), which the embedded DE421 (2024-2034) does
    // not cover.
    let sim = Scenario::leo()
        .duration_s(60.0)
        .gravity(sun_propagation())
        .seed(3)
        .build()
        .unwrap();
    let mut st = node();
    let fixes = feed(&mut st, &sim, "40000");
    assert!(fixes.is_empty(), "{} fixes published", fixes.len());
    let d = st.diagnostics(stamp(), 1.0);
    let frame = task(&d, "frame");
    assert_eq!(frame.level, DiagnosticStatus::LEVEL_ERROR, "{frame:?}");
    assert!(
        frame.message.contains("ephemeris covers")
            && frame.message.contains("MJD 60304")
            && frame.message.contains("MJD 63968"),
        "{}",
        frame.message
    );
    assert!(
        frame.message.contains("no fix is published"),
        "{}",
        frame.message
    );
    assert!(
        value(frame, "ephemeris_error").contains("covers"),
        "{frame:?}"
    );
    // The fix task reports the failed attempts too.
    let fix = task(&d, "fix");
    assert_eq!(fix.level, DiagnosticStatus::LEVEL_ERROR);
    assert!(value(fix, "fix_errors").parse::<u64>().unwrap() > 0);
}

#[test]
fn diagnostics_show_each_sources_delay_and_visibility() {
    let sim = Scenario::leo()
        .duration_s(60.0)
        .gravity(sun_propagation())
        .seed(3)
        .build()
        .unwrap();
    let mut st = node();
    let fixes = feed(&mut st, &sim, "60800");
    let last = fixes.last().expect("fixes with the Sun's delay");
    let d = st.diagnostics(stamp(), 1.0);
    let frame = task(&d, "frame");
    assert_eq!(frame.level, DiagnosticStatus::LEVEL_OK, "{frame:?}");
    assert_eq!(value(frame, "ephemeris_error"), "");
    let sources = task(&d, "sources");
    assert_eq!(last.sources.len(), sim.frame.len());
    for r in &last.sources {
        let shown: f64 = value(sources, &format!("{}.delay_us", r.source_id))
            .parse()
            .unwrap();
        // The Sun's delay at 1 AU: a few µs to tens of µs, either sign.
        assert!(r.delay_us.abs() > 0.1 && r.delay_us.abs() < 200.0, "{r:?}");
        assert!(
            (shown - r.delay_us).abs() < 1e-6,
            "{shown} vs {}",
            r.delay_us
        );
        assert_eq!(
            value(sources, &format!("{}.visibility", r.source_id)),
            "visible"
        );
    }
}

#[test]
fn unreadable_ephemeris_stops_the_node_naming_the_file() {
    let names = || Names {
        node: "pulsar_nav".into(),
        input_topic: "/pulse_arrivals".into(),
        source_set_topic: "/source_set".into(),
    };
    let mut m = ParamMap::new();
    m.insert(
        "ephemeris.files".into(),
        ParamValue::StringArray(vec!["/nonexistent/de440.bsp".into()]),
    );
    let e = NodeState::new(names(), ParamStore::new(&m).unwrap())
        .err()
        .expect("an unreadable kernel at start-up is refused");
    assert!(
        e.contains("ephemeris.files") && e.contains("/nonexistent/de440.bsp"),
        "{e}"
    );
    // (ephemeris.files is read-only at run time: it cannot change under a
    // running node.)
}

/// A value of the `clock` task.
fn clock_values(d: &DiagnosticArray) -> (u8, u64, String, String) {
    let c = task(d, "clock");
    (
        c.level,
        value(c, "clock_steps").parse().unwrap(),
        value(c, "last_step_s").to_string(),
        value(c, "last_step_at_s").to_string(),
    )
}

#[test]
fn the_clock_task_counts_clock_steps_and_keeps_the_last_one() {
    use pulsar_nav::arrival::Arrival;
    use pulsar_nav::sim::faults::ClockStep;
    use pulsar_nav::time::ClockDuration;
    // The leap second (tests/clock_step.rs): the quartet at rest,
    // counted pulses, +1 s at 15 s, a 2-s window of degree 1, a fix every
    // 0.5 s.
    let sim = Scenario::rest()
        .duration_s(30.0)
        .noise_s(1e-9)
        .seed(1)
        .build()
        .unwrap();
    let secs = |s: f64| ClockDuration::from_seconds_f64(s).unwrap();
    let step = ClockStep {
        at: sim.arrivals[0].clock + secs(15.0),
        by: secs(1.0),
    };
    let mut arrivals: Vec<Arrival> = sim
        .arrivals
        .iter()
        .map(|a| Arrival { pulse: None, ..*a })
        .collect();
    step.apply(&mut arrivals);
    let mut m = ParamMap::new();
    m.insert("solver.window_s".into(), ParamValue::Double(2.0));
    m.insert("solver.degree".into(), ParamValue::Integer(1));
    m.insert("solver.fix_interval_s".into(), ParamValue::Double(0.5));
    let names = Names {
        node: "pulsar_nav".into(),
        input_topic: "/pulse_arrivals".into(),
        source_set_topic: "/source_set".into(),
    };
    let mut st = NodeState::new(names, ParamStore::new(&m).unwrap()).unwrap();
    st.on_source_set(source_set(
        &sim.frame,
        &SourceSetInfo::default(),
        sim.arrivals[0].clock,
        "icrs",
    ));
    // The clock task after each fix published, with the fix's epoch.
    let mut seen = Vec::new();
    for a in &arrivals {
        let name = &sim.frame.source(a.source).name;
        let msg = PulseArrival::from_arrival(a, name, header_at(a.clock, "")).unwrap();
        st.on_arrival(msg, 0);
        let fixes = st
            .take_effects()
            .into_iter()
            .filter(|e| matches!(e, Effect::Fix(_)))
            .count();
        if fixes > 0 {
            let d = st.diagnostics(stamp(), 1.0);
            let epoch = st.pipeline().navigator().unwrap().clock_steps();
            seen.push((clock_values(&d), epoch));
        }
    }
    let stepped_at = (step.at + step.by).seconds_f64();
    let before: Vec<_> = seen
        .iter()
        .filter(|(_, (_, n))| *n == 0)
        .map(|(c, _)| c)
        .collect();
    let after: Vec<_> = seen
        .iter()
        .filter(|(_, (_, n))| *n == 1)
        .map(|(c, _)| c)
        .collect();
    eprintln!(
        "clock task at {} fixes before the step; after it {} WARN then {} OK",
        before.len(),
        after
            .iter()
            .take_while(|c| c.0 == DiagnosticStatus::LEVEL_WARN)
            .count(),
        after
            .iter()
            .filter(|c| c.0 == DiagnosticStatus::LEVEL_OK)
            .count()
    );
    assert_eq!(before.len() + after.len(), seen.len());
    assert!(
        before.len() >= 20 && after.len() >= 20,
        "{} {}",
        before.len(),
        after.len()
    );
    for c in &before {
        assert_eq!(
            **c,
            (DiagnosticStatus::LEVEL_OK, 0, String::new(), String::new())
        );
    }
    // After the step: WARN on the fixes whose window holds it (2 s at
    // 0.5 s), then OK, the count and the step kept.
    let warn = after
        .iter()
        .take_while(|c| c.0 == DiagnosticStatus::LEVEL_WARN)
        .count();
    assert!((3..=5).contains(&warn), "{warn} WARN of {after:?}");
    for (level, n, by, at) in &after {
        assert!(
            *level == DiagnosticStatus::LEVEL_WARN || *level == DiagnosticStatus::LEVEL_OK,
            "{level}"
        );
        assert_eq!(*n, 1);
        let by: f64 = by.parse().unwrap();
        let at: f64 = at.parse().unwrap();
        assert!((by - 1.0).abs() < 1e-6, "{by}");
        // The first reading after the step, within a window of it.
        assert!(
            at >= stepped_at && at < stepped_at + 2.0,
            "{at} vs {stepped_at}"
        );
    }
    assert!(after[warn..]
        .iter()
        .all(|c| c.0 == DiagnosticStatus::LEVEL_OK));
    assert!(after.len() - warn >= 20, "{}", after.len() - warn);
    // At the end of the data, 15 s later: OK, saying how many and which.
    let d = st.diagnostics(stamp(), 1.0);
    let c = task(&d, "clock");
    assert_eq!(c.level, DiagnosticStatus::LEVEL_OK, "{c:?}");
    assert!(
        c.message.contains("1 so far") && c.message.contains("+1.000000"),
        "{}",
        c.message
    );
}

/// A node running the kinematic filter (solver.method filter) on a receiver
/// in uniform motion, six pulsars, 100 ns every 10 s, the initial state from
/// `filter.initial.*` (or from the first window fix with `window_fix`).
fn filter_node(extra: &[(&str, ParamValue)], remove: &[&str]) -> (NodeState, Simulation) {
    use nalgebra::Vector3;
    use pulsar_nav::sim::worldline::Uniform;
    let x0 = Vector3::new(1.496e11, 0.0, 0.0);
    let v = Vector3::new(0.0, 29_780.0, 0.0);
    let sim = Scenario::rest()
        .sources(pulsar_nav::source::six_msp_set())
        .worldline(Uniform::new(x0, v).unwrap())
        .noise_s(1e-7)
        .every_s(10.0)
        .duration_s(4000.0)
        .seed(7)
        .build()
        .unwrap();
    let t = sim
        .truth
        .at_clock(pulsar_nav::time::ClockTime::ZERO)
        .unwrap();
    let mut m = ParamMap::new();
    let d = |x: f64| ParamValue::Double(x);
    let p = t.event.pos_m + Vector3::new(300.0, -400.0, 0.0);
    let w = t.vel_m_s + Vector3::new(0.0, 0.3, -0.4);
    m.insert("solver.method".into(), ParamValue::String("filter".into()));
    m.insert("solver.fix_interval_s".into(), d(60.0));
    m.insert("filter.initial.clock_s".into(), d(0.0));
    m.insert("filter.initial.time_s".into(), d(t.t_s.to_f64()));
    m.insert(
        "filter.initial.position_m".into(),
        ParamValue::DoubleArray(vec![p.x, p.y, p.z]),
    );
    m.insert(
        "filter.initial.velocity_mps".into(),
        ParamValue::DoubleArray(vec![w.x, w.y, w.z]),
    );
    m.insert("filter.initial.sigma_time_s".into(), d(1e-6));
    m.insert("filter.initial.sigma_position_m".into(), d(500.0));
    m.insert("filter.initial.sigma_velocity_mps".into(), d(0.5));
    m.insert("filter.noise.acceleration_psd".into(), d(1e-12));
    // A gate of 1e-6 false alarms: none expected in these runs, so every
    // rejection counted is one the test made.
    m.insert("filter.nis.alpha".into(), d(1e-6));
    for (k, v) in extra {
        m.insert((*k).into(), v.clone());
    }
    for k in remove {
        m.remove(*k);
    }
    let names = Names {
        node: "pulsar_nav".into(),
        input_topic: "/pulse_arrivals".into(),
        source_set_topic: "/source_set".into(),
    };
    let mut st = NodeState::new(names, ParamStore::new(&m).unwrap()).unwrap();
    st.take_effects();
    st.on_source_set(source_set(
        &sim.frame,
        &SourceSetInfo::default(),
        sim.arrivals[0].clock,
        "icrs",
    ));
    (st, sim)
}

/// Feeds the arrivals with clock readings in `range`, each shifted by the
/// light time of a receiver displaced by `dx_m` (m, ICRS), returns the
/// NavFix messages published.
fn feed_filter(
    st: &mut NodeState,
    sim: &Simulation,
    range: std::ops::Range<f64>,
    dx_m: [f64; 3],
) -> Vec<NavFix> {
    let mut fixes = Vec::new();
    for a in sim
        .arrivals
        .iter()
        .filter(|a| range.contains(&a.clock.seconds_f64()))
    {
        let mut a = *a;
        let n = sim.frame.source(a.source).nhat();
        let shift_s = -(n.x * dx_m[0] + n.y * dx_m[1] + n.z * dx_m[2]) / 299_792_458.0;
        if shift_s != 0.0 {
            a.clock += pulsar_nav::time::ClockDuration::from_seconds_f64(shift_s).unwrap();
        }
        let name = &sim.frame.source(a.source).name;
        let m = PulseArrival::from_arrival(&a, name, header_at(a.clock, "")).unwrap();
        st.on_arrival(m, 0);
        for e in st.take_effects() {
            if let Effect::Fix(m) = e {
                fixes.push(m.detail);
            }
        }
    }
    fixes
}

fn num(s: &DiagnosticStatus, key: &str) -> f64 {
    value(s, key)
        .parse()
        .unwrap_or_else(|_| panic!("{key} = {:?} is not a number", value(s, key)))
}

#[test]
fn the_filter_task_counts_rejections_and_resets_and_reports_sigma() {
    let (mut st, sim) = filter_node(&[], &[]);
    let fixes = feed_filter(&mut st, &sim, 0.0..1000.0, [0.0; 3]);
    let d = st.diagnostics(stamp(), 1.0);
    let names: Vec<&str> = d.status.iter().map(|s| s.name.as_str()).collect();
    assert_eq!(names.last(), Some(&"pulsar_nav: filter"), "{names:?}");
    let f = task(&d, "filter");
    assert_eq!(f.level, DiagnosticStatus::LEVEL_OK, "{f:?}");
    assert_eq!(value(f, "start"), "from the parameters filter.initial.*");
    // 1000 s of six sources every 10 s: 600 arrivals, those up to the
    // newest fix epoch processed, every one used.
    let n = num(f, "measurements");
    assert!((540.0..=600.0).contains(&n), "{n}");
    assert_eq!(num(f, "used"), n);
    assert_eq!(num(f, "rejected"), 0.0);
    assert_eq!(num(f, "resets"), 0.0);
    assert_eq!(value(f, "excluded_sources"), "");
    // The newest fix's sigma, as the NavFix says it; converged from 866 m
    // to metres.
    let last = fixes.last().unwrap();
    let s3 = (last.covariance[5] + last.covariance[10] + last.covariance[15]).sqrt();
    let sig = num(f, "sigma_3d_m");
    assert!((sig - s3).abs() <= 1e-6 * s3, "{sig} vs {s3}");
    assert!(sig > 1.0 && sig < 100.0, "{sig}");
    // Fixes every 60 s, arrivals every 10 s: the newest measurement is at
    // most one sampling interval before the fix.
    let since = num(f, "since_last_measurement_s");
    assert!((0.0..10.0).contains(&since), "{since}");

    // One arrival 100 µs late (1000 sigma): rejected, WARN for one period.
    let mut bad = *sim
        .arrivals
        .iter()
        .find(|a| a.clock.seconds_f64() >= 1000.0)
        .unwrap();
    bad.clock += pulsar_nav::time::ClockDuration::from_seconds_f64(1e-4).unwrap();
    let name = &sim.frame.source(bad.source).name;
    st.on_arrival(
        PulseArrival::from_arrival(&bad, name, header_at(bad.clock, "")).unwrap(),
        0,
    );
    let first = bad.clock.seconds_f64();
    feed_filter(&mut st, &sim, first + 1e-3..1500.0, [0.0; 3]);
    let d = st.diagnostics(stamp(), 1.0);
    let f = task(&d, "filter");
    assert_eq!(f.level, DiagnosticStatus::LEVEL_WARN, "{f:?}");
    assert_eq!(num(f, "rejected"), 1.0);
    assert_eq!(num(f, "rejected_recent"), 1.0);
    assert!(
        f.message.contains("1 arrival(s) rejected by the NIS gate"),
        "{}",
        f.message
    );
    let nis = num(f, "last_nis");
    assert!(nis < 24.0, "the newest NIS is a good arrival's: {nis}");
    // The next period without a rejection: OK, the count kept.
    feed_filter(&mut st, &sim, 1500.0..2000.0, [0.0; 3]);
    let d = st.diagnostics(stamp(), 1.0);
    let f = task(&d, "filter");
    assert_eq!(f.level, DiagnosticStatus::LEVEL_OK, "{f:?}");
    assert_eq!(num(f, "rejected"), 1.0);
    assert_eq!(num(f, "rejected_recent"), 0.0);

    // From 2000 s on the arrivals are those of a receiver 2 km further
    // along x (up to 65 sigma): the state, not one source, is wrong:
    // divergence, a reset, ERROR.
    feed_filter(&mut st, &sim, 2000.0..2600.0, [2e3, 0.0, 0.0]);
    let d = st.diagnostics(stamp(), 1.0);
    let f = task(&d, "filter");
    assert_eq!(f.level, DiagnosticStatus::LEVEL_ERROR, "{f:?}");
    let resets = num(f, "resets");
    assert!((1.0..=3.0).contains(&resets), "{resets}");
    assert_eq!(num(f, "resets_recent"), resets);
    assert!(f.message.contains("diverged"), "{}", f.message);
    // After it the filter follows the shifted data: OK again next period.
    feed_filter(&mut st, &sim, 2600.0..4000.0, [2e3, 0.0, 0.0]);
    let d = st.diagnostics(stamp(), 1.0);
    let f = task(&d, "filter");
    assert_eq!(num(f, "resets_recent"), 0.0, "{f:?}");
    assert_eq!(num(f, "resets"), resets);
    assert_ne!(f.level, DiagnosticStatus::LEVEL_ERROR, "{f:?}");
}

#[test]
fn the_filter_task_warns_while_sigma_exceeds_its_bound() {
    let (mut st, sim) = filter_node(&[("filter.sigma_warn_m", ParamValue::Double(20.0))], &[]);
    // After the first fix (60 s, 36 arrivals) the sigma is still above 20 m.
    feed_filter(&mut st, &sim, 0.0..70.0, [0.0; 3]);
    let d = st.diagnostics(stamp(), 1.0);
    let f = task(&d, "filter");
    let sig = num(f, "sigma_3d_m");
    assert!(sig > 20.0 && sig < 866.0, "{sig}");
    assert_eq!(f.level, DiagnosticStatus::LEVEL_WARN, "{f:?}");
    assert!(
        f.message.contains("exceeds filter.sigma_warn_m 20.0 m"),
        "{}",
        f.message
    );
    // Converged below it: OK.
    feed_filter(&mut st, &sim, 70.0..2000.0, [0.0; 3]);
    let d = st.diagnostics(stamp(), 1.0);
    let f = task(&d, "filter");
    assert!(num(f, "sigma_3d_m") < 20.0, "{f:?}");
    assert_eq!(f.level, DiagnosticStatus::LEVEL_OK, "{f:?}");
    // Other methods have no filter task.
    let d = node().diagnostics(stamp(), 1.0);
    assert!(d.status.iter().all(|s| !s.name.ends_with("filter")));
}

#[test]
fn the_filter_task_says_it_waits_for_and_then_started_from_the_window_fix() {
    let (mut st, sim) = filter_node(
        &[
            (
                "filter.initial.from",
                ParamValue::String("window_fix".into()),
            ),
            ("solver.window_s", ParamValue::Double(60.0)),
            ("solver.degree", ParamValue::Integer(1)),
        ],
        &[
            "filter.initial.clock_s",
            "filter.initial.time_s",
            "filter.initial.position_m",
        ],
    );
    let fixes = feed_filter(&mut st, &sim, 0.0..50.0, [0.0; 3]);
    assert!(fixes.is_empty());
    let d = st.diagnostics(stamp(), 1.0);
    let f = task(&d, "filter");
    assert_eq!(f.level, DiagnosticStatus::LEVEL_OK, "{f:?}");
    assert!(
        value(f, "start").starts_with("waiting for the first OK window fix"),
        "{f:?}"
    );
    assert!(f.message.contains("no state yet"), "{}", f.message);
    let fixes = feed_filter(&mut st, &sim, 50.0..1000.0, [0.0; 3]);
    let d = st.diagnostics(stamp(), 1.0);
    let f = task(&d, "filter");
    let start = value(f, "start");
    let first = fixes[0].epoch.sec as f64 + fixes[0].epoch.attos as f64 * 1e-18;
    assert!(
        start.starts_with(&format!("from the window fix at clock {first:.6} s")),
        "{start} (first fix at {first})"
    );
    assert!(
        start.contains("velocity from the window's polynomial"),
        "{start}"
    );
    assert!((60.0..=120.0).contains(&first), "{first}");
    assert!(num(f, "before_initial") > 0.0);
    assert_eq!(f.level, DiagnosticStatus::LEVEL_OK, "{f:?}");
}
