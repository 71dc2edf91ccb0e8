//! The managed node driven without DDS: the edges and callback results of
//! the ROS 2 lifecycle design, fixes only while active, a deactivate that
//! keeps the navigator (the fixes equal an offline run over exactly the
//! arrivals taken while active), a failed configure that says why and
//! stays unconfigured, and the reset on a backward jump of ROS time.

use std::collections::VecDeque;

use ros2_client::ParameterValue as RclValue;

use super::lifecycle::{CallbackResult, Callbacks, Lifecycle, LifecycleError, State, GRAPH};
use super::lifecycle_services::{available_states, event, transition_graph};
use super::managed::{ManagedNode, NoEndpoints};
use super::state::{build, Effect};
use crate::msg::convert::{fix_messages, header_at, source_set, SourceSetInfo};
use crate::msg::{DiagnosticStatus, NavFix, PulseArrival, Time};
use crate::params::{ParamMap, ParamValue};
use crate::pipeline::Output;
use crate::ros::params::ParamStore;
use crate::sim::scenario::Simulation;

/// Callbacks answering from a script, recording what was called.
struct Script {
    results: VecDeque<CallbackResult>,
    calls: Vec<String>,
}

impl Script {
    fn new(r: &[CallbackResult]) -> Script {
        Script {
            results: r.iter().copied().collect(),
            calls: Vec::new(),
        }
    }
    fn next(&mut self, what: String) -> CallbackResult {
        self.calls.push(what);
        self.results.pop_front().unwrap_or(CallbackResult::Success)
    }
}

impl Callbacks for Script {
    fn on_configure(&mut self) -> CallbackResult {
        self.next("configure".into())
    }
    fn on_cleanup(&mut self) -> CallbackResult {
        self.next("cleanup".into())
    }
    fn on_activate(&mut self) -> CallbackResult {
        self.next("activate".into())
    }
    fn on_deactivate(&mut self) -> CallbackResult {
        self.next("deactivate".into())
    }
    fn on_shutdown(&mut self, from: State) -> CallbackResult {
        self.next(format!("shutdown from {}", from.label()))
    }
    fn on_error(&mut self, from: State) -> CallbackResult {
        self.next(format!("error in {}", from.label()))
    }
}

fn ids(o: &super::lifecycle::Outcome) -> Vec<u8> {
    o.steps.iter().map(|s| s.transition.id).collect()
}

#[test]
fn the_edges_are_the_design_s_and_unavailable_ones_change_nothing() {
    let avail = |m: &Lifecycle| -> Vec<(u8, &str)> {
        m.available().iter().map(|t| (t.id, t.label)).collect()
    };
    let mut m = Lifecycle::new();
    let mut ok = Script::new(&[]);
    assert_eq!(m.state(), State::Unconfigured);
    assert_eq!(avail(&m), [(1, "configure"), (5, "shutdown")]);
    // Not available here: refused with the reason, nothing called.
    let e = m.trigger(3, "", &mut ok).unwrap_err();
    let LifecycleError::NotAvailable {
        state, available, ..
    } = &e;
    assert_eq!(*state, "unconfigured");
    assert_eq!(available, "1 (configure), 5 (shutdown)");
    assert!(ok.calls.is_empty());
    // By label (id 0, as rclcpp reads TRANSITION_CREATE).
    let o = m.trigger(0, "configure", &mut ok).unwrap();
    assert_eq!((ids(&o), o.state), (vec![1, 10], State::Inactive));
    assert_eq!(
        avail(&m),
        [(2, "cleanup"), (3, "activate"), (6, "shutdown")]
    );
    let o = m.trigger(3, "", &mut ok).unwrap();
    assert_eq!((ids(&o), o.state), (vec![3, 30], State::Active));
    assert_eq!(avail(&m), [(4, "deactivate"), (7, "shutdown")]);
    // cleanup needs inactive.
    assert!(m.trigger(2, "cleanup", &mut ok).is_err());
    assert!(m.trigger(0, "cleanup", &mut ok).is_err());
    assert_eq!(m.state(), State::Active);
    let o = m.trigger(4, "", &mut ok).unwrap();
    assert_eq!((ids(&o), o.state), (vec![4, 40], State::Inactive));
    let o = m.trigger(2, "", &mut ok).unwrap();
    assert_eq!((ids(&o), o.state), (vec![2, 20], State::Unconfigured));
    let o = m.trigger(5, "", &mut ok).unwrap();
    assert_eq!((ids(&o), o.state), (vec![5, 50], State::Finalized));
    assert!(m.available().is_empty());
    assert_eq!(
        ok.calls,
        [
            "configure",
            "activate",
            "deactivate",
            "cleanup",
            "shutdown from unconfigured"
        ]
    );
    // The service answers: 10 states, 25 edges with lifecycle_msgs ids.
    let states: Vec<u8> = available_states()
        .available_states
        .iter()
        .map(|s| s.id)
        .collect();
    assert_eq!(states, [1, 2, 3, 4, 10, 11, 12, 13, 14, 15]);
    assert_eq!(transition_graph().available_transitions.len(), 25);
    assert!(GRAPH
        .iter()
        .all(|t| t.start.is_primary() == t.is_requestable()));
}

#[test]
fn failure_goes_back_error_goes_through_errorprocessing() {
    use CallbackResult::*;
    let mut m = Lifecycle::new();
    let o = m.trigger(1, "", &mut Script::new(&[Failure])).unwrap();
    assert_eq!(
        (o.result, ids(&o), o.state),
        (Failure, vec![1, 11], State::Unconfigured)
    );
    // ERROR, then a recovering on_error: unconfigured.
    let mut s = Script::new(&[Error, Success]);
    let o = m.trigger(1, "", &mut s).unwrap();
    assert_eq!(
        (o.result, ids(&o), o.state),
        (Error, vec![1, 12, 60], State::Unconfigured)
    );
    assert_eq!(s.calls, ["configure", "error in configuring"]);
    // An activate that fails stays inactive; one that errs and whose
    // on_error fails finalizes.
    m.trigger(1, "", &mut Script::new(&[])).unwrap();
    let o = m.trigger(3, "", &mut Script::new(&[Failure])).unwrap();
    assert_eq!((ids(&o), o.state), (vec![3, 31], State::Inactive));
    let o = m
        .trigger(3, "", &mut Script::new(&[Error, Failure]))
        .unwrap();
    assert_eq!((ids(&o), o.state), (vec![3, 32, 61], State::Finalized));
    // A failed shutdown finalizes all the same.
    let mut m = Lifecycle::new();
    let o = m.trigger(5, "", &mut Script::new(&[Failure])).unwrap();
    assert_eq!((ids(&o), o.state), (vec![5, 51], State::Finalized));
    // Each step is one TransitionEvent, start and goal as the edge says.
    let e = event(&o.steps[0], 42);
    assert_eq!(
        (
            e.timestamp,
            e.transition.id,
            e.start_state.id,
            e.goal_state.id
        ),
        (42, 5, 1, 12)
    );
    assert_eq!(
        (e.transition.label.as_str(), e.goal_state.label.as_str()),
        ("shutdown", "shuttingdown")
    );
}

use super::state_tests::{names, sim};

/// The simulation's arrivals as messages, in clock order.
fn messages(sim: &Simulation) -> Vec<PulseArrival> {
    let mut sorted = sim.arrivals.clone();
    sorted.sort_by_key(|a| a.clock);
    sorted
        .iter()
        .map(|a| {
            let name = &sim.frame.source(a.source).name;
            PulseArrival::from_arrival(a, name, header_at(a.clock, "")).unwrap()
        })
        .collect()
}

/// The simulation's sources as `sources.*` parameters (as the peers'
/// fixture writes them); a trailing 10-s window, a fix a second.
fn params(sim: &Simulation) -> ParamMap {
    let set = source_set(
        &sim.frame,
        &SourceSetInfo::default(),
        sim.arrivals[0].clock,
        "icrs",
    );
    let s = &set.sources;
    let mut m = ParamMap::new();
    let strings = |f: &dyn Fn(&crate::msg::SourceDef) -> String| {
        ParamValue::StringArray(s.iter().map(f).collect())
    };
    m.insert("sources.names".into(), strings(&|d| d.name.clone()));
    m.insert("sources.f0_hz".into(), strings(&|d| d.f0_hz_text.clone()));
    m.insert(
        "sources.f1_hz_per_s".into(),
        ParamValue::DoubleArray(s.iter().map(|d| d.f1_hz_per_s).collect()),
    );
    m.insert(
        "sources.direction_frame".into(),
        ParamValue::StringArray(vec!["icrs".into()]),
    );
    m.insert(
        "sources.direction_icrs".into(),
        ParamValue::DoubleArray(s.iter().flat_map(|d| d.direction_icrs).collect()),
    );
    m.insert("autostart".into(), ParamValue::Bool(false));
    m
}

fn managed(m: &ParamMap) -> ManagedNode {
    let mut st = ManagedNode::new(names(), ParamStore::new(m).unwrap());
    let start = st.take_effects();
    assert!(matches!(start[..], [Effect::ParameterEvent(_)]));
    st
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

fn key(f: &NavFix) -> (i64, u64, f64, f64, f64, f64) {
    (f.epoch.sec, f.epoch.attos, f.x, f.y, f.z, f.vx)
}

#[test]
fn fixes_flow_only_while_active_and_deactivate_keeps_the_navigator() {
    let sim = sim();
    let p = params(&sim);
    let msgs = messages(&sim);
    // The same arrivals, for the offline comparison.
    let mut sorted = sim.arrivals.clone();
    sorted.sort_by_key(|a| a.clock);
    let n = msgs.len();
    // Phases by arrival index: unconfigured, inactive, active, inactive
    // (a short one: the trailing window spans it), active.
    let cut = [0, n / 10, n / 5, n / 2, n / 2 + n / 20, n * 17 / 20];
    let mut st = managed(&p);
    let feed = |st: &mut ManagedNode, k: usize| {
        for m in &msgs[cut[k]..cut[k + 1]] {
            st.on_arrival(m.clone(), 0);
        }
        details(st.take_effects())
    };
    let mut hooks = NoEndpoints;

    assert_eq!(st.state(), State::Unconfigured);
    assert!(feed(&mut st, 0).is_empty());
    assert_eq!(st.dropped_inactive(), cut[1] as u64);
    let d = st.diagnostics(Time::default(), 1.0).unwrap();
    assert_eq!(d.status.len(), 1);
    assert_eq!(d.status[0].level, DiagnosticStatus::LEVEL_WARN);
    assert!(d.status[0].message.starts_with("unconfigured"));

    let o = st.change_state(0, "configure", &mut hooks).unwrap();
    assert_eq!(o.result, CallbackResult::Success);
    assert_eq!(st.state(), State::Inactive);
    assert_eq!(st.nav().unwrap().pipeline().frame().unwrap().len(), 6);
    assert!(feed(&mut st, 1).is_empty());
    assert_eq!(st.dropped_inactive(), cut[2] as u64);

    st.change_state(3, "", &mut hooks).unwrap();
    assert_eq!(st.state(), State::Active);
    let first = feed(&mut st, 2);
    assert!(
        first.len() >= 5,
        "{} fixes in the first active phase",
        first.len()
    );
    let d = st.diagnostics(Time::default(), 1.0).unwrap();
    assert_eq!(d.status.len(), 5, "input, sources, fix, clock, frame");
    assert!(d.status.iter().all(|s| s
        .values
        .iter()
        .any(|kv| kv.key == "lifecycle_state" && kv.value == "active")));

    st.change_state(4, "", &mut hooks).unwrap();
    assert_eq!(st.state(), State::Inactive);
    assert!(feed(&mut st, 3).is_empty());
    assert!(st.nav().is_some(), "deactivate keeps the navigator");

    st.change_state(0, "activate", &mut hooks).unwrap();
    let second = feed(&mut st, 4);
    assert!(
        second.len() >= 10,
        "{} fixes after re-activation",
        second.len()
    );

    // The fixes are an offline run over exactly the arrivals taken while
    // active, one pipeline across the pause (not restarted at activate).
    let offline = |ranges: &[(usize, usize)]| -> Vec<NavFix> {
        let (_, mut pipe) = build(&p).unwrap();
        let arr: Vec<_> = ranges
            .iter()
            .flat_map(|&(a, b)| sorted[a..b].iter().cloned())
            .collect();
        let frame = pipe.frame().unwrap().clone();
        pipe.run(&arr, |_| {})
            .into_iter()
            .filter_map(|o| match o {
                Output::Fix(f) => Some(
                    fix_messages(&f, &frame, header_at(f.epoch, "icrs"), "receiver")
                        .unwrap()
                        .detail,
                ),
                Output::NoFix { .. } => None,
            })
            .collect()
    };
    let live: Vec<_> = first.iter().chain(&second).map(key).collect();
    let kept: Vec<_> = offline(&[(cut[2], cut[3]), (cut[4], cut[5])])
        .iter()
        .map(key)
        .collect();
    assert_eq!(live[..], kept[..live.len()]);
    assert!(kept.len() - live.len() <= 2);
    // A navigator restarted at activate would have given other fixes.
    let restarted: Vec<_> = offline(&[(cut[4], cut[5])]).iter().map(key).collect();
    assert_ne!(second.iter().map(key).collect::<Vec<_>>(), restarted);

    // cleanup needs inactive: refused while active, nothing changes.
    assert!(st.change_state(2, "", &mut hooks).is_err());
    assert_eq!(st.state(), State::Active);
    st.change_state(4, "", &mut hooks).unwrap();
    // A parameter set while configured survives cleanup.
    st.apply(&[("solver.window_s".into(), RclValue::Double(12.0))])
        .unwrap();
    let o = st.change_state(2, "", &mut hooks).unwrap();
    assert_eq!(o.state, State::Unconfigured);
    assert!(st.nav().is_none());
    assert_eq!(
        st.store().value("solver.window_s"),
        Some(ParamValue::Double(12.0))
    );
    let o = st.change_state(0, "shutdown", &mut hooks).unwrap();
    assert_eq!((ids(&o), o.state), (vec![5, 50], State::Finalized));
    assert!(st.diagnostics(Time::default(), 1.0).is_none());
}

#[test]
fn a_failed_configure_says_why_and_stays_unconfigured() {
    let sim = sim();
    let good = params(&sim);
    let mut bad = good.clone();
    // Every source in the same direction: no null frame.
    let ParamValue::DoubleArray(dirs) = &good["sources.direction_icrs"] else {
        unreachable!()
    };
    let same: Vec<f64> = dirs[..3].iter().cycle().take(dirs.len()).copied().collect();
    bad.insert(
        "sources.direction_icrs".into(),
        ParamValue::DoubleArray(same),
    );
    let mut st = managed(&bad);
    let mut hooks = NoEndpoints;
    let o = st.change_state(1, "", &mut hooks).unwrap();
    assert_eq!(
        (o.result, ids(&o), o.state),
        (CallbackResult::Failure, vec![1, 11], State::Unconfigured)
    );
    assert!(st.nav().is_none());
    let why = st.configure_error().unwrap().to_string();
    assert!(why.contains("singular"), "{why}");
    let d = st.diagnostics(Time::default(), 1.0).unwrap();
    assert_eq!(d.status[0].level, DiagnosticStatus::LEVEL_ERROR);
    assert!(d.status[0].message.contains(&why), "{:?}", d.status[0]);
    assert!(d.status[0]
        .values
        .iter()
        .any(|kv| kv.key == "configure_error" && kv.value == why));
    // Activate is not available from unconfigured.
    assert!(st.change_state(3, "", &mut hooks).is_err());
    // Unconfigured, a change is checked against its declaration only (one
    // /parameter_events each); configure then validates the whole.
    let e = st
        .apply(&[("solver.window_s".into(), RclValue::String("x".into()))])
        .unwrap_err();
    assert!(e.contains("must be a double"), "{e}");
    st.apply(&[(
        "sources.direction_icrs".into(),
        RclValue::DoubleArray(dirs.clone()),
    )])
    .unwrap();
    let ev = st.take_effects();
    assert!(matches!(ev[..], [Effect::ParameterEvent(_)]), "{ev:?}");
    let o = st.change_state(1, "", &mut hooks).unwrap();
    assert_eq!(
        (o.result, o.state),
        (CallbackResult::Success, State::Inactive)
    );
    assert!(st.configure_error().is_none());
}

#[test]
fn autostart_goes_straight_to_active() {
    let sim = sim();
    let mut st = managed(&params(&sim));
    let steps: Vec<u8> = st
        .autostart(&mut NoEndpoints)
        .iter()
        .flat_map(|o| o.steps.iter().map(|s| s.transition.id))
        .collect();
    assert_eq!(steps, [1, 10, 3, 30]);
    assert_eq!(st.state(), State::Active);
}

/// A bag replayed again under `use_sim_time`: ROS time jumps back, the node
/// rebuilds its navigator (the frame from the last SourceSet), and the
/// second pass gives the first pass's fixes; without the reset the old
/// tracks make the replayed arrivals late and there are none.
#[test]
fn a_time_jump_back_resets_the_navigator_and_a_replay_gives_the_same_fixes() {
    let sim = sim();
    let msgs = messages(&sim);
    let set = source_set(
        &sim.frame,
        &SourceSetInfo::default(),
        sim.arrivals[0].clock,
        "icrs",
    );
    // No sources.* parameters: the frame is the SourceSet's.
    let mut st = managed(&ParamMap::new());
    st.autostart(&mut NoEndpoints);
    st.on_source_set(set);
    let pass = |st: &mut ManagedNode| {
        for m in &msgs {
            st.on_arrival(m.clone(), 0);
        }
        details(st.take_effects())
            .iter()
            .map(key)
            .collect::<Vec<_>>()
    };
    let first = pass(&mut st);
    assert!(first.len() >= 40, "{} fixes", first.len());
    // Replayed without a reset: nothing new comes out.
    let stale = pass(&mut st);
    assert!(
        stale.is_empty(),
        "{} fixes from replayed arrivals",
        stale.len()
    );
    assert!(st.reset_on_time_jump(60_000_000_000));
    assert_eq!(st.state(), State::Active);
    assert_eq!(st.nav().unwrap().pipeline().frame().unwrap().len(), 6);
    assert_eq!(st.nav().unwrap().pipeline().counters().time_backwards, 0);
    let again = pass(&mut st);
    assert_eq!(again, first);
    // Unconfigured there is nothing to reset.
    let mut idle = managed(&ParamMap::new());
    assert!(!idle.reset_on_time_jump(1));
}
