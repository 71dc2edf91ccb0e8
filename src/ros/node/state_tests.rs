//! The node's state machine driven without DDS: the same fixes as the
//! offline pipeline, frames from a SourceSet with held-back arrivals, and
//! parameter changes that apply atomically or not at all.

use ros2_client::ParameterValue as RclValue;

use super::state::{Effect, Names, NodeState};
use crate::engine::{Method, NavConfig, OriginMode};
use crate::msg::convert::{fix_messages, header_at, source_set, SourceSetInfo};
use crate::msg::{NavFix, PulseArrival};
use crate::params::ParamMap;
use crate::pipeline::{Output, Pipeline, PipelineConfig};
use crate::ros::params::ParamStore;
use crate::sim::scenario::{Scenario, Simulation};
use crate::solver::Alignment;

/// A short LEO run (shared with the lifecycle tests).
pub(super) fn sim() -> Simulation {
    Scenario::leo().duration_s(60.0).seed(4).build().unwrap()
}

/// The default node's names (shared with the lifecycle tests).
pub(super) fn names() -> Names {
    Names {
        node: "pulsar_nav".into(),
        input_topic: "/pulse_arrivals".into(),
        source_set_topic: "/source_set".into(),
    }
}

/// A node with default parameters (no sources: the frame comes from the
/// SourceSet) and a trailing 10-s window, a fix every second.
fn node() -> NodeState {
    NodeState::new(names(), ParamStore::new(&ParamMap::new()).unwrap()).unwrap()
}

fn arrivals(sim: &Simulation) -> Vec<PulseArrival> {
    let mut a = sim.arrivals.clone();
    a.sort_by_key(|a| a.clock);
    a.iter()
        .map(|a| {
            let name = &sim.frame.source(a.source).name;
            PulseArrival::from_arrival(a, name, header_at(a.clock, "")).unwrap()
        })
        .collect()
}

fn details(effects: Vec<Effect>) -> Vec<NavFix> {
    effects
        .into_iter()
        .filter_map(|e| match e {
            Effect::Fix(m) => Some(m.detail),
            _ => None,
        })
        .collect()
}

#[test]
fn arrivals_held_until_the_source_set_give_the_offline_fixes() {
    let sim = sim();
    let msgs = arrivals(&sim);
    let mut st = node();
    // The first 30 arrivals come before the SourceSet: held back.
    for m in &msgs[..30] {
        st.on_arrival(m.clone(), 0);
    }
    assert_eq!(st.pipeline().held(), 30);
    assert!(st.take_effects().is_empty());
    let set = source_set(
        &sim.frame,
        &SourceSetInfo::default(),
        sim.arrivals[0].clock,
        "icrs",
    );
    st.on_source_set(set);
    assert_eq!(st.pipeline().held(), 0);
    for m in &msgs[30..] {
        st.on_arrival(m.clone(), 0);
    }
    let live = details(st.take_effects());

    // The offline pipeline with the same settings, converted the same way.
    let cfg = NavConfig {
        method: Method::Window {
            width_s: 10.0,
            degree: 2,
            alignment: Alignment::Trailing,
        },
        origin: OriginMode::Auto,
        ..NavConfig::default()
    };
    let mut pipe = Pipeline::new(PipelineConfig::with_sources(
        cfg,
        sim.frame.sources().to_vec(),
    ))
    .unwrap();
    let mut sorted = sim.arrivals.clone();
    sorted.sort_by_key(|a| a.clock);
    let offline: Vec<NavFix> = pipe
        .run(&sorted, |_| {})
        .into_iter()
        .filter_map(|o| match o {
            Output::Fix(f) => Some(
                fix_messages(&f, &sim.frame, header_at(f.epoch, "icrs"), "receiver")
                    .unwrap()
                    .detail,
            ),
            Output::NoFix { .. } => None,
        })
        .collect();
    assert!(live.len() >= 15, "{} live fixes", live.len());
    // The live node has not flushed the epochs at the end of the data.
    // (Compared as text: the first fix's missing pre-fit residuals are NaN.)
    let text = |v: &[NavFix]| format!("{v:?}");
    assert_eq!(text(&live), text(&offline[..live.len()]));
    assert!(offline.len() - live.len() <= 2);
}

#[test]
fn a_refused_change_leaves_everything_as_it_was_and_an_accepted_one_applies() {
    let sim = sim();
    let msgs = arrivals(&sim);
    let mut st = node();
    st.on_source_set(source_set(
        &sim.frame,
        &SourceSetInfo::default(),
        sim.arrivals[0].clock,
        "icrs",
    ));
    let half = msgs.len() / 2;
    for m in &msgs[..half] {
        st.on_arrival(m.clone(), 0);
    }
    let before = details(st.take_effects()).len();
    assert!(before > 0);
    // Excluding four of six sources leaves too few: refused, nothing changes.
    let four: Vec<String> = sim.frame.sources()[..4]
        .iter()
        .map(|s| s.name.clone())
        .collect();
    let bad = [("sources.exclude".to_string(), RclValue::StringArray(four))];
    let e = st.apply(&bad).unwrap_err();
    assert!(e.contains("at least"), "{e}");
    assert_eq!(st.pipeline().frame().unwrap().len(), 6);
    assert!(st.setup().exclude.is_empty());
    // Dropping one applies at the next fix, without waiting for a new window.
    let one = sim.frame.sources()[4].name.clone();
    let good = [(
        "sources.exclude".to_string(),
        RclValue::StringArray(vec![one.clone()]),
    )];
    st.apply(&good).unwrap();
    assert_eq!(st.pipeline().frame().unwrap().len(), 5);
    for m in &msgs[half..] {
        st.on_arrival(m.clone(), 0);
    }
    let after = details(st.take_effects());
    assert!(!after.is_empty());
    assert!(after
        .iter()
        .all(|f| f.sources.len() == 5 && f.sources.iter().all(|s| s.source_id != one)));
    // An arrival of the excluded source is not counted as bad.
    assert_eq!(st.pipeline().counters().unknown_source, 0);
}

/// `solver.method: filter` live: the node's fixes are the offline
/// pipeline's (the same Pipeline; arrivals one at a time, in clock order).
#[test]
fn the_filter_runs_live_with_the_offline_fixes() {
    use crate::params::{nav_setup, ParamValue};
    let sim = sim();
    let t = sim.truth.at_clock(crate::time::ClockTime::ZERO).unwrap();
    let mut map = ParamMap::new();
    let d = |x: f64| ParamValue::Double(x);
    map.insert("solver.method".into(), ParamValue::String("filter".into()));
    map.insert("solver.fix_interval_s".into(), d(2.0));
    map.insert("filter.initial.clock_s".into(), d(0.0));
    map.insert("filter.initial.time_s".into(), d(t.t_s.to_f64()));
    let p = t.event.pos_m + nalgebra::Vector3::new(300.0, -400.0, 0.0);
    map.insert(
        "filter.initial.position_m".into(),
        ParamValue::DoubleArray(vec![p.x, p.y, p.z]),
    );
    let v = t.vel_m_s;
    map.insert(
        "filter.initial.velocity_mps".into(),
        ParamValue::DoubleArray(vec![v.x, v.y, v.z]),
    );
    map.insert("filter.initial.sigma_position_m".into(), d(1e3));
    map.insert("filter.initial.sigma_velocity_mps".into(), d(1.0));
    map.insert("filter.noise.acceleration_psd".into(), d(100.0));
    let mut st = NodeState::new(names(), ParamStore::new(&map).unwrap()).unwrap();
    let set = source_set(
        &sim.frame,
        &SourceSetInfo::default(),
        sim.arrivals[0].clock,
        "icrs",
    );
    st.on_source_set(set);
    for m in arrivals(&sim) {
        st.on_arrival(m, 0);
    }
    let live = details(st.take_effects());
    let setup = nav_setup(&map).unwrap();
    let mut pipe = Pipeline::new(PipelineConfig::with_sources(
        setup.cfg.clone(),
        sim.frame.sources().to_vec(),
    ))
    .unwrap();
    let mut sorted = sim.arrivals.clone();
    sorted.sort_by_key(|a| a.clock);
    let offline: Vec<NavFix> = pipe
        .run(&sorted, |_| {})
        .into_iter()
        .filter_map(|o| match o {
            Output::Fix(f) => Some(
                fix_messages(&f, &sim.frame, header_at(f.epoch, "icrs"), "receiver")
                    .unwrap()
                    .detail,
            ),
            Output::NoFix { .. } => None,
        })
        .collect();
    assert!(live.len() >= 25, "{} live fixes", live.len());
    let text = |v: &[NavFix]| format!("{v:?}");
    assert_eq!(text(&live), text(&offline[..live.len()]));
    assert!(offline.len() - live.len() <= 2);
    // Every source has its innovations in the residuals.
    assert!(live[5]
        .sources
        .iter()
        .all(|r| r.pulses_in_window >= 1 && r.used));
}
