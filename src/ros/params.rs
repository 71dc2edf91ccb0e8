//! The node's ROS parameters: every parameter declared with a descriptor
//! (type, description, constraints, range, read-only), and the
//! `rcl_interfaces` services (list, get, get types, describe, set, set
//! atomically) answered from them.
//!
//! ros2-client's built-in parameter services cannot describe parameters and
//! validate one parameter at a time, so they are switched off and served
//! here: a set request is turned into a *candidate* parameter map, the node
//! rebuilds the whole setup from it, and only when that succeeds is the map
//! (and the new frame) swapped in. A rejected change leaves everything as it
//! was and returns the reason to the client.

use ros2_client::parameters::raw;
use ros2_client::rcl_interfaces::ListParametersResult;
use ros2_client::ParameterValue as RclValue;

use super::setup::{self, ParamDescriptor, Range};
use super::value::{ParamMap, ParamValue};

/// The node-only parameters (besides the navigation ones of
/// [`setup::describe`]).
pub fn node_descriptors() -> Vec<ParamDescriptor> {
    use ParamValue as P;
    let d = |name, default, description, constraints, range, read_only| ParamDescriptor {
        name,
        default,
        description,
        constraints,
        range,
        read_only,
    };
    vec![
        d("use_sim_time", P::Bool(false), "Take ROS time from /clock (for replay)", "", Range::None, false),
        d("sources.exclude", P::StrArray(vec![]), "Names of sources.names to leave out of the frame (e.g. a faulty pulsar)", "names must be in sources.names; at least solver.min_sources must remain", Range::None, false),
        d("diagnostics.period_s", P::Double(1.0), "Period of /diagnostics, s (wall clock)", "", Range::Float(0.05, 60.0), false),
        d("diagnostics.hardware_id", P::Str("pulsar_nav".into()), "hardware_id of the diagnostic statuses", "", Range::None, false),
        d("stamp.clock_zero_ns", P::Int(-1), "ROS time (ns) of receiver clock reading 0; -1: learned from the first arrival (header.stamp - clock, or now - clock when the stamp is 0)", "-1 or >= 0", Range::Int(-1, i64::MAX), false),
        d("input.queue_depth", P::Int(100_000), "KEEP_LAST depth of the Reliable pulse_arrivals subscription (bursts of 100k arrivals/s)", "set at start-up", Range::Int(1, 10_000_000), true),
    ]
}

/// The declared parameters and their current values.
#[derive(Clone, Debug)]
pub struct ParamStore {
    descriptors: Vec<ParamDescriptor>,
    values: ParamMap,
}

impl ParamStore {
    /// All parameters at their defaults, overridden by `initial` (unknown
    /// names and wrong types are errors naming the parameter).
    pub fn new(initial: &ParamMap) -> Result<ParamStore, String> {
        let mut descriptors = setup::describe();
        descriptors.extend(node_descriptors());
        let mut values: ParamMap = descriptors
            .iter()
            .map(|d| (d.name.to_string(), d.default.clone()))
            .collect();
        for (k, v) in initial {
            let d = descriptors.iter().find(|d| d.name == k).ok_or_else(|| {
                format!("parameter {k:?} is not a pulsar-nav parameter (see `ros2 param list` or docs/ros2.md)")
            })?;
            let v = v.coerce_to(&d.default).ok_or_else(|| {
                format!(
                    "parameter {k} must be of type {}, got {} {v}",
                    d.default.type_name(),
                    v.type_name()
                )
            })?;
            values.insert(k.clone(), v);
        }
        Ok(ParamStore {
            descriptors,
            values,
        })
    }

    /// Current values.
    pub fn values(&self) -> &ParamMap {
        &self.values
    }

    /// One value.
    pub fn get(&self, name: &str) -> Option<&ParamValue> {
        self.values.get(name)
    }

    /// A double parameter (declared, so present).
    pub fn double(&self, name: &str) -> f64 {
        match self.values.get(name) {
            Some(ParamValue::Double(x)) => *x,
            Some(ParamValue::Int(i)) => *i as f64,
            _ => f64::NAN,
        }
    }

    /// An integer parameter.
    pub fn int(&self, name: &str) -> i64 {
        match self.values.get(name) {
            Some(ParamValue::Int(i)) => *i,
            _ => 0,
        }
    }

    /// A string parameter.
    pub fn string(&self, name: &str) -> String {
        match self.values.get(name) {
            Some(ParamValue::Str(s)) => s.clone(),
            _ => String::new(),
        }
    }

    /// A bool parameter.
    pub fn boolean(&self, name: &str) -> bool {
        matches!(self.values.get(name), Some(ParamValue::Bool(true)))
    }

    /// A string array parameter.
    pub fn strings(&self, name: &str) -> Vec<String> {
        match self.values.get(name) {
            Some(ParamValue::StrArray(v)) => v.clone(),
            _ => Vec::new(),
        }
    }

    /// The map that `changes` would give, checking that each name is
    /// declared, writable and of the declared type (an integer is accepted
    /// for a double), and within its range. The whole-setup validation is
    /// the caller's.
    pub fn candidate(&self, changes: &[(String, RclValue)]) -> Result<ParamMap, String> {
        let mut m = self.values.clone();
        for (name, v) in changes {
            let d = self
                .descriptors
                .iter()
                .find(|d| d.name == name)
                .ok_or_else(|| format!("parameter {name:?} is not declared by this node"))?;
            if d.read_only {
                return Err(format!(
                    "parameter {name} is read-only: set it at start-up with -p {name}:=VALUE"
                ));
            }
            let pv = ParamValue::from_rcl(v).ok_or_else(|| {
                format!(
                    "parameter {name} cannot be unset or a byte array; it is {}",
                    d.default.type_name()
                )
            })?;
            let pv = pv.coerce_to(&d.default).ok_or_else(|| {
                format!(
                    "parameter {name} must be of type {}, got {} {pv}",
                    d.default.type_name(),
                    pv.type_name()
                )
            })?;
            let num = match &pv {
                ParamValue::Int(i) => Some(*i as f64),
                ParamValue::Double(x) => Some(*x),
                _ => None,
            };
            match (d.range, num) {
                (Range::Int(lo, hi), Some(x)) if !(x >= lo as f64 && x <= hi as f64) => {
                    return Err(format!("{name} = {pv} is out of range [{lo}, {hi}]"));
                }
                (Range::Float(lo, hi), Some(x)) if !(x >= lo && x <= hi) => {
                    return Err(format!("{name} = {pv} is out of range [{lo}, {hi}]"));
                }
                _ => {}
            }
            m.insert(name.clone(), pv);
        }
        Ok(m)
    }

    /// Installs a validated map.
    pub fn commit(&mut self, m: ParamMap) {
        self.values = m;
    }

    /// `ListParameters`, with rclcpp's semantics.
    pub fn list(&self, prefixes: &[String], depth: u64) -> ListParametersResult {
        let within = |s: &str| depth == 0 || (s.matches('.').count() as u64) < depth;
        let mut names = Vec::new();
        let mut pre: Vec<String> = Vec::new();
        for name in self.values.keys() {
            let all = prefixes.is_empty() && within(name);
            let by_prefix = prefixes.iter().any(|p| {
                name == p
                    || name
                        .strip_prefix(p.as_str())
                        .and_then(|r| r.strip_prefix('.'))
                        .is_some_and(within)
            });
            if all || by_prefix {
                names.push(name.clone());
                if let Some((ns, _)) = name.rsplit_once('.') {
                    if !pre.iter().any(|p| p == ns) {
                        pre.push(ns.to_string());
                    }
                }
            }
        }
        ListParametersResult {
            names,
            prefixes: pre,
        }
    }

    /// `GetParameters` (NOT_SET for unknown names).
    pub fn get_many(&self, names: &[String]) -> Vec<raw::ParameterValue> {
        names
            .iter()
            .map(|n| {
                raw::ParameterValue::from(
                    self.values
                        .get(n)
                        .map(ParamValue::to_rcl)
                        .unwrap_or(RclValue::NotSet),
                )
            })
            .collect()
    }

    /// `GetParameterTypes`.
    pub fn get_types(&self, names: &[String]) -> Vec<u8> {
        self.get_many(names).iter().map(|v| v.ptype).collect()
    }

    /// `DescribeParameters`.
    pub fn describe(&self, names: &[String]) -> Vec<raw::ParameterDescriptor> {
        names
            .iter()
            .map(|n| match self.descriptors.iter().find(|d| d.name == n) {
                Some(d) => {
                    let ptype = raw::ParameterValue::from(d.default.to_rcl()).ptype;
                    let (floating_point_range, integer_range) = match d.range {
                        Range::None => (vec![], vec![]),
                        Range::Float(a, b) => (
                            vec![raw::FloatingPointRange {
                                from_value: a,
                                to_value: b,
                                step: 0.0,
                            }],
                            vec![],
                        ),
                        Range::Int(a, b) => (
                            vec![],
                            vec![raw::IntegerRange {
                                from_value: a,
                                to_value: b,
                                step: 0,
                            }],
                        ),
                    };
                    raw::ParameterDescriptor {
                        name: n.clone(),
                        r#type: ptype,
                        description: d.description.to_string(),
                        additional_constraints: d.constraints.to_string(),
                        read_only: d.read_only,
                        dynamic_typing: false,
                        floating_point_range,
                        integer_range,
                    }
                }
                None => raw::ParameterDescriptor {
                    name: n.clone(),
                    r#type: 0,
                    description: "not a parameter of this node".into(),
                    additional_constraints: String::new(),
                    read_only: true,
                    dynamic_typing: false,
                    floating_point_range: vec![],
                    integer_range: vec![],
                },
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn declared_typed_ranged_read_only() {
        let s = ParamStore::new(&ParamMap::new()).unwrap();
        assert!(s
            .list(&[], 0)
            .names
            .contains(&"solver.window_s".to_string()));
        let l = s.list(&["solver".into()], 1);
        assert!(l.names.iter().all(|n| n.starts_with("solver.")));
        assert_eq!(l.prefixes, vec!["solver".to_string()]);
        let c = s
            .candidate(&[("solver.window_s".into(), RclValue::Integer(20))])
            .unwrap();
        assert_eq!(c["solver.window_s"], ParamValue::Double(20.0));
        let e = s
            .candidate(&[("solver.window_s".into(), RclValue::String("x".into()))])
            .unwrap_err();
        assert!(e.contains("type double"), "{e}");
        let e = s
            .candidate(&[("solver.degree".into(), RclValue::Integer(99))])
            .unwrap_err();
        assert!(e.contains("out of range"), "{e}");
        let e = s
            .candidate(&[("input.queue_depth".into(), RclValue::Integer(5))])
            .unwrap_err();
        assert!(e.contains("read-only"), "{e}");
        let e = s
            .candidate(&[("nope".into(), RclValue::Integer(5))])
            .unwrap_err();
        assert!(e.contains("not declared"), "{e}");
        let d = s.describe(&["solver.degree".into()]);
        assert_eq!(d[0].integer_range.len(), 1);
        assert!(!d[0].description.is_empty());
        assert!(ParamStore::new(
            &[("bogus".to_string(), ParamValue::Int(1))]
                .into_iter()
                .collect()
        )
        .is_err());
    }
}
