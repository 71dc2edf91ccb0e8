//! `/parameter_events` (`rcl_interfaces/msg/ParameterEvent`) as rclcpp
//! publishes it: every declared parameter as `new_parameters` when the node
//! starts, and one event per accepted transaction (`changed_parameters`; a
//! parameter set back to NOT_SET is `deleted_parameters`). A refused change
//! publishes nothing. Built here without DDS; the poll loop stamps and
//! publishes it.

use ros2_client::parameters::raw;
use ros2_client::ParameterValue as RclValue;

use super::super::params::{to_rcl, ParamStore};

/// One parameter event, before it is stamped.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ParamEvent {
    /// Declared (at start: all of them; NOT_SET when unset).
    pub new: Vec<(String, RclValue)>,
    /// Set by an accepted change, with the value now in force.
    pub changed: Vec<(String, RclValue)>,
    /// Set back to NOT_SET by an accepted change.
    pub deleted: Vec<(String, RclValue)>,
}

fn value_of(store: &ParamStore, name: &str) -> RclValue {
    store.value(name).as_ref().map_or(RclValue::NotSet, to_rcl)
}

/// The start-up event: every declared parameter with its value.
pub fn on_start(store: &ParamStore) -> ParamEvent {
    ParamEvent {
        new: store
            .names()
            .map(|n| (n.to_string(), value_of(store, n)))
            .collect(),
        ..ParamEvent::default()
    }
}

/// The event of an accepted transaction `changes`, read from the store
/// after it was committed (each name once, in request order).
pub fn on_change(store: &ParamStore, changes: &[(String, RclValue)]) -> ParamEvent {
    let mut ev = ParamEvent::default();
    for (name, _) in changes {
        if ev.changed.iter().chain(&ev.deleted).any(|(n, _)| n == name) {
            continue;
        }
        match value_of(store, name) {
            RclValue::NotSet => ev.deleted.push((name.clone(), RclValue::NotSet)),
            v => ev.changed.push((name.clone(), v)),
        }
    }
    ev
}

fn raw_list(v: &[(String, RclValue)]) -> Vec<raw::Parameter> {
    v.iter()
        .map(|(name, value)| {
            raw::Parameter::from(ros2_client::Parameter {
                name: name.clone(),
                value: value.clone(),
            })
        })
        .collect()
}

/// The wire message, stamped `stamp` and naming node `fqn`.
pub fn to_message(
    ev: &ParamEvent,
    stamp: ros2_client::builtin_interfaces::Time,
    fqn: &str,
) -> raw::ParameterEvent {
    raw::ParameterEvent {
        stamp,
        node: fqn.to_string(),
        new_parameters: raw_list(&ev.new),
        changed_parameters: raw_list(&ev.changed),
        deleted_parameters: raw_list(&ev.deleted),
    }
}

#[cfg(test)]
mod tests {
    use super::super::managed::{ManagedNode, NoEndpoints};
    use super::super::state::{Effect, Names};
    use super::*;
    use crate::params::{ParamMap, ParamValue};

    fn quartet() -> ParamMap {
        let mut m = ParamMap::new();
        let names = ["J1730-2304", "J2322+2057", "B0021-72N", "B1937+21"];
        m.insert(
            "sources.names".into(),
            ParamValue::StringArray(names.iter().map(|s| s.to_string()).collect()),
        );
        m.insert(
            "sources.period_s".into(),
            ParamValue::DoubleArray(vec![8.123e-3, 4.808e-3, 3.054e-3, 1.558e-3]),
        );
        m.insert(
            "sources.f1_hz_per_s".into(),
            ParamValue::DoubleArray(vec![0.0; 4]),
        );
        m.insert(
            "sources.direction_frame".into(),
            ParamValue::StringArray(vec!["ecliptic".into()]),
        );
        m.insert(
            "sources.lon_deg".into(),
            ParamValue::DoubleArray(vec![263.19, 0.14, 311.27, 301.97]),
        );
        m.insert(
            "sources.lat_deg".into(),
            ParamValue::DoubleArray(vec![0.19, 22.88, -62.35, 42.30]),
        );
        m
    }

    /// An autostarted (active) node.
    fn state(m: &ParamMap) -> ManagedNode {
        let names = Names {
            node: "pulsar_nav".into(),
            input_topic: "/pulse_arrivals".into(),
            source_set_topic: "/source_set".into(),
        };
        let mut st = ManagedNode::new(names, ParamStore::new(m).unwrap());
        st.autostart(&mut NoEndpoints);
        st
    }

    fn events(st: &mut ManagedNode) -> Vec<ParamEvent> {
        st.take_effects()
            .into_iter()
            .filter_map(|e| match e {
                Effect::ParameterEvent(ev) => Some(ev),
                _ => None,
            })
            .collect()
    }

    #[test]
    fn start_declares_every_parameter_with_its_value() {
        let mut st = state(&quartet());
        let ev = events(&mut st);
        assert_eq!(ev.len(), 1);
        let n = st.store().names().count();
        assert_eq!(ev[0].new.len(), n);
        assert!(ev[0].changed.is_empty() && ev[0].deleted.is_empty());
        let get = |k: &str| ev[0].new.iter().find(|(n, _)| n == k).unwrap().1.clone();
        assert_eq!(get("solver.method"), RclValue::String("window".into()));
        assert_eq!(
            get("sources.period_s"),
            RclValue::DoubleArray(vec![8.123e-3, 4.808e-3, 3.054e-3, 1.558e-3])
        );
        assert_eq!(get("sources.f0_hz"), RclValue::NotSet);
        assert!(events(&mut st).is_empty(), "effects are drained");
    }

    #[test]
    fn one_event_per_accepted_change_none_for_a_refused_one() {
        let mut st = state(&quartet());
        events(&mut st);
        st.apply(&[("solver.window_s".into(), RclValue::Integer(20))])
            .unwrap();
        let ev = events(&mut st);
        assert_eq!(ev.len(), 1);
        assert_eq!(
            ev[0].changed,
            [("solver.window_s".to_string(), RclValue::Double(20.0))]
        );
        assert!(ev[0].new.is_empty() && ev[0].deleted.is_empty());
        // Refused: wrong type, unknown name, a frame that is not one.
        st.apply(&[("solver.window_s".into(), RclValue::String("x".into()))])
            .unwrap_err();
        st.apply(&[("solver.windw_s".into(), RclValue::Double(1.0))])
            .unwrap_err();
        st.apply(&[(
            "sources.exclude".into(),
            RclValue::StringArray(vec!["B1937+21".into()]),
        )])
        .unwrap_err();
        assert!(events(&mut st).is_empty());
    }

    #[test]
    fn an_atomic_frame_rebuild_is_one_event() {
        let mut st = state(&quartet());
        events(&mut st);
        let changes = [
            (
                "sources.names".to_string(),
                RclValue::StringArray(
                    ["A", "B", "C", "D", "E"]
                        .iter()
                        .map(|s| s.to_string())
                        .collect(),
                ),
            ),
            (
                "sources.period_s".to_string(),
                RclValue::DoubleArray(vec![1e-3, 2e-3, 3e-3, 4e-3, 5e-3]),
            ),
            (
                "sources.lon_deg".to_string(),
                RclValue::DoubleArray(vec![0.0, 90.0, 180.0, 270.0, 45.0]),
            ),
            (
                "sources.lat_deg".to_string(),
                RclValue::DoubleArray(vec![0.0, 10.0, -10.0, 20.0, 60.0]),
            ),
            ("solver.min_sources".to_string(), RclValue::Integer(5)),
            ("sources.f1_hz_per_s".to_string(), RclValue::NotSet),
        ];
        st.apply(&changes).unwrap();
        assert_eq!(st.nav().unwrap().pipeline().frame().unwrap().len(), 5);
        let ev = events(&mut st);
        assert_eq!(ev.len(), 1);
        let names: Vec<&str> = ev[0].changed.iter().map(|(n, _)| n.as_str()).collect();
        assert_eq!(
            names,
            [
                "sources.names",
                "sources.period_s",
                "sources.lon_deg",
                "sources.lat_deg",
                "solver.min_sources"
            ]
        );
        assert_eq!(
            ev[0].deleted,
            [("sources.f1_hz_per_s".to_string(), RclValue::NotSet)]
        );
        let msg = to_message(
            &ev[0],
            ros2_client::builtin_interfaces::Time::new(3, 4),
            "/pulsar_nav",
        );
        assert_eq!(msg.node, "/pulsar_nav");
        assert_eq!(msg.changed_parameters.len(), 5);
        assert_eq!(msg.changed_parameters[4].value.int_value, 5);
        assert_eq!(msg.deleted_parameters[0].value.ptype, 0);
    }
}
