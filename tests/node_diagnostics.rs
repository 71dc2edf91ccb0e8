//! The node's `/diagnostics` for the solar-system model, driven through its
//! state machine without DDS: a SourceSet whose time origin lies outside
//! the ephemeris' span gives an ERROR `frame` status naming the span and no
//! fix; with the Sun's delay each source's `delay_us` and `visibility`
//! match the published NavFix.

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
