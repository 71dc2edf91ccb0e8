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
