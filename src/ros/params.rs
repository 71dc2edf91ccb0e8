//! The node's ROS parameters: every parameter of the shared table
//! ([`crate::params::describe`]) declared with its descriptor (type,
//! description, constraints, range, read-only), and the `rcl_interfaces`
//! services (list, get, get types, describe, set, set atomically) answered
//! from them.
//!
//! ros2-client's built-in parameter services cannot describe parameters and
//! validate one parameter at a time, so they are switched off and served
//! here: a set request is turned into a *candidate* parameter map, the node
//! rebuilds the whole setup from it with [`crate::params::nav_setup`], and
//! only when that succeeds is the map (and the new frame) swapped in. A
//! rejected change leaves everything as it was and returns the reason to the
//! client.
//!
//! Parameters without a default (the optional `sources.*` arrays) are
//! declared but NOT_SET until given; setting one that is given to NOT_SET
//! unsets it again. Any other NOT_SET request (a parameter with a default,
//! or one not given), and a type code that is not an `rcl_interfaces`
//! type ([`raw_change`]), is refused with a reason: nothing would change,
//! and answering "successful" would say it had.

use ros2_client::parameters::raw;
use ros2_client::rcl_interfaces::ListParametersResult;
use ros2_client::ParameterValue as RclValue;

use crate::params::table::{check_known, compatible};
use crate::params::{describe, ParamDescriptor, ParamMap, ParamRange, ParamType, ParamValue};

/// A shared parameter value as ros2-client's.
pub fn to_rcl(v: &ParamValue) -> RclValue {
    match v.clone() {
        ParamValue::Bool(b) => RclValue::Boolean(b),
        ParamValue::Integer(i) => RclValue::Integer(i),
        ParamValue::Double(f) => RclValue::Double(f),
        ParamValue::String(s) => RclValue::String(s),
        ParamValue::BoolArray(v) => RclValue::BooleanArray(v),
        ParamValue::IntegerArray(v) => RclValue::IntegerArray(v),
        ParamValue::DoubleArray(v) => RclValue::DoubleArray(v),
        ParamValue::StringArray(v) => RclValue::StringArray(v),
    }
}

/// ros2-client's value as a shared one; `None` for NOT_SET and byte arrays.
pub fn from_rcl(v: &RclValue) -> Option<ParamValue> {
    Some(match v.clone() {
        RclValue::Boolean(b) => ParamValue::Bool(b),
        RclValue::Integer(i) => ParamValue::Integer(i),
        RclValue::Double(f) => ParamValue::Double(f),
        RclValue::String(s) => ParamValue::String(s),
        RclValue::BooleanArray(v) => ParamValue::BoolArray(v),
        RclValue::IntegerArray(v) => ParamValue::IntegerArray(v),
        RclValue::DoubleArray(v) => ParamValue::DoubleArray(v),
        RclValue::StringArray(v) => ParamValue::StringArray(v),
        RclValue::NotSet | RclValue::ByteArray(_) => return None,
    })
}

/// `rcl_interfaces/msg/ParameterType` of a type.
fn type_code(t: ParamType) -> u8 {
    match t {
        ParamType::Bool => 1,
        ParamType::Integer => 2,
        ParamType::Double => 3,
        ParamType::String => 4,
        ParamType::BoolArray => 6,
        ParamType::IntegerArray => 7,
        ParamType::DoubleArray => 8,
        ParamType::StringArray => 9,
    }
}

/// `value` as the declared type (an integer for a double, element-wise).
fn as_declared(value: ParamValue, want: ParamType) -> ParamValue {
    match (value, want) {
        (ParamValue::Integer(i), ParamType::Double) => ParamValue::Double(i as f64),
        (ParamValue::IntegerArray(v), ParamType::DoubleArray) => {
            ParamValue::DoubleArray(v.into_iter().map(|i| i as f64).collect())
        }
        (v, _) => v,
    }
}

/// One `rcl_interfaces/msg/Parameter` of a set request as a change, or the
/// reason it is refused: ros2-client maps a type code it does not know to
/// NOT_SET, which would unset the parameter or be answered "successful"
/// while nothing changed, so the code is checked here first.
pub fn raw_change(p: raw::Parameter) -> Result<(String, RclValue), String> {
    if p.value.ptype > 9 {
        return Err(format!(
            "parameter {}: type code {} is not an rcl_interfaces/msg/ParameterType (0..=9)",
            p.name, p.value.ptype
        ));
    }
    let p = ros2_client::Parameter::from(p);
    Ok((p.name, p.value))
}

/// The declared parameters and the values given (explicitly) so far.
#[derive(Clone, Debug)]
pub struct ParamStore {
    descriptors: Vec<ParamDescriptor>,
    /// Only the parameters given; the others are at their defaults.
    given: ParamMap,
    /// The read-only parameters of the `extra` family (QoS overrides)
    /// given at start-up: kept apart, since the navigator's setup does not
    /// read them.
    fixed: ParamMap,
}

impl ParamStore {
    /// All parameters declared, `initial` given (unknown names and wrong
    /// types are errors naming the parameter).
    pub fn new(initial: &ParamMap) -> Result<ParamStore, String> {
        ParamStore::with_overrides(initial, Vec::new())
    }

    /// As [`ParamStore::new`], also declaring the QoS override family
    /// `extra` ([`super::qos_overrides`]); a given `qos_overrides.*` name
    /// must be one of them, with an allowed value.
    pub fn with_overrides(
        initial: &ParamMap,
        extra: Vec<ParamDescriptor>,
    ) -> Result<ParamStore, String> {
        let (qos, initial): (ParamMap, ParamMap) = initial
            .clone()
            .into_iter()
            .partition(|(k, _)| super::qos_overrides::is_override(k));
        let mut fixed = ParamMap::new();
        for (k, v) in qos {
            let Some(d) = extra.iter().find(|d| d.name == k) else {
                let known: Vec<&str> = extra.iter().map(|d| d.name).collect();
                return Err(format!(
                    "{k} is not a QoS override of this node's publishers (known: {})",
                    known.join(", ")
                ));
            };
            super::qos_overrides::check(d, &v)?;
            fixed.insert(k, v);
        }
        check_known(&initial).map_err(|e| e.to_string())?;
        let mut descriptors = describe();
        descriptors.extend(extra);
        let given = initial
            .iter()
            .map(|(k, v)| {
                let ty = descriptors.iter().find(|d| d.name == k).map(|d| d.ty);
                (
                    k.clone(),
                    as_declared(v.clone(), ty.unwrap_or(v.param_type())),
                )
            })
            .collect();
        Ok(ParamStore {
            descriptors,
            given,
            fixed,
        })
    }

    /// The parameters given (what [`crate::params::nav_setup`] takes).
    pub fn given(&self) -> &ParamMap {
        &self.given
    }

    /// The current value: given, else the default (`None`: NOT_SET).
    pub fn value(&self, name: &str) -> Option<ParamValue> {
        let given = self.given.get(name).or_else(|| self.fixed.get(name));
        given.cloned().or_else(|| {
            self.descriptors
                .iter()
                .find(|d| d.name == name)
                .and_then(|d| d.default.clone())
        })
    }

    /// The map that `changes` would give, checking that each name is
    /// declared, writable and of the declared type (an integer is accepted
    /// for a double), and within its range. NOT_SET unsets a parameter. The
    /// whole-setup validation is the caller's.
    pub fn candidate(&self, changes: &[(String, RclValue)]) -> Result<ParamMap, String> {
        let mut m = self.given.clone();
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
            let Some(pv) = from_rcl(v) else {
                if matches!(v, RclValue::NotSet) {
                    if let Some(def) = &d.default {
                        return Err(format!(
                            "parameter {name} cannot be unset (NOT_SET): it has a default ({def}); set a value of type {} instead",
                            d.ty
                        ));
                    }
                    if m.remove(name).is_none() {
                        return Err(format!(
                            "parameter {name} is not set, so NOT_SET changes nothing; give a value of type {}",
                            d.ty
                        ));
                    }
                    continue;
                }
                return Err(format!(
                    "parameter {name} cannot be a byte array; it is a {}",
                    d.ty
                ));
            };
            if !compatible(pv.param_type(), d.ty) {
                return Err(format!(
                    "parameter {name} = {pv} has type {}, but must be a {}",
                    pv.param_type(),
                    d.ty
                ));
            }
            d.check_size(&pv).map_err(|e| e.to_string())?;
            let pv = as_declared(pv, d.ty);
            let nums: Vec<f64> = match &pv {
                ParamValue::Integer(i) => vec![*i as f64],
                ParamValue::Double(x) => vec![*x],
                ParamValue::DoubleArray(v) => v.clone(),
                _ => vec![],
            };
            for x in nums {
                match d.range {
                    Some(ParamRange::Integer { from, to })
                        if !(x >= from as f64 && x <= to as f64) =>
                    {
                        return Err(format!(
                            "parameter {name} = {pv} is out of range [{from}, {to}]"
                        ));
                    }
                    Some(ParamRange::Double { from, to }) if !(x >= from && x <= to) => {
                        return Err(format!(
                            "parameter {name} = {pv} is out of range [{from:e}, {to:e}]"
                        ));
                    }
                    _ => {}
                }
            }
            m.insert(name.clone(), pv);
        }
        Ok(m)
    }

    /// Every declared name, in table order.
    pub fn names(&self) -> impl Iterator<Item = &'static str> + '_ {
        self.descriptors.iter().map(|d| d.name)
    }

    /// Installs a validated map of given parameters.
    pub fn commit(&mut self, m: ParamMap) {
        self.given = m;
    }

    /// `ListParameters`, with rclcpp's semantics (every declared name).
    pub fn list(&self, prefixes: &[String], depth: u64) -> ListParametersResult {
        let within = |s: &str| depth == 0 || (s.matches('.').count() as u64) < depth;
        let mut names = Vec::new();
        let mut pre: Vec<String> = Vec::new();
        for name in self.descriptors.iter().map(|d| d.name) {
            let all = prefixes.is_empty() && within(name);
            let by_prefix = prefixes.iter().any(|p| {
                name == p
                    || name
                        .strip_prefix(p.as_str())
                        .and_then(|r| r.strip_prefix('.'))
                        .is_some_and(within)
            });
            if all || by_prefix {
                names.push(name.to_string());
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

    /// `GetParameters` (NOT_SET for unknown and unset names).
    pub fn get_many(&self, names: &[String]) -> Vec<raw::ParameterValue> {
        names
            .iter()
            .map(|n| {
                raw::ParameterValue::from(
                    self.value(n)
                        .as_ref()
                        .map(to_rcl)
                        .unwrap_or(RclValue::NotSet),
                )
            })
            .collect()
    }

    /// `GetParameterTypes` (the declared type, also for unset parameters).
    pub fn get_types(&self, names: &[String]) -> Vec<u8> {
        names
            .iter()
            .map(|n| {
                self.descriptors
                    .iter()
                    .find(|d| d.name == n)
                    .map_or(0, |d| type_code(d.ty))
            })
            .collect()
    }

    /// `DescribeParameters`.
    pub fn describe(&self, names: &[String]) -> Vec<raw::ParameterDescriptor> {
        names
            .iter()
            .map(|n| match self.descriptors.iter().find(|d| d.name == n) {
                Some(d) => {
                    let (floating_point_range, integer_range) = match d.range {
                        None => (vec![], vec![]),
                        Some(ParamRange::Double { from, to }) => (
                            vec![raw::FloatingPointRange {
                                from_value: from,
                                to_value: to,
                                step: 0.0,
                            }],
                            vec![],
                        ),
                        Some(ParamRange::Integer { from, to }) => (
                            vec![],
                            vec![raw::IntegerRange {
                                from_value: from,
                                to_value: to,
                                step: 0,
                            }],
                        ),
                    };
                    raw::ParameterDescriptor {
                        name: n.clone(),
                        r#type: type_code(d.ty),
                        description: d.description.to_string(),
                        additional_constraints: d.constraints(),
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
        let all = s.list(&[], 0).names;
        assert_eq!(all.len(), describe().len());
        assert!(all.contains(&"solver.window_s".to_string()));
        assert!(all.contains(&"sources.names".to_string()));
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
        assert!(e.contains("must be a double"), "{e}");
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
        // The descriptors are the shared table's.
        let d = s.describe(&["solver.degree".into(), "solver.method".into()]);
        assert_eq!(d[0].integer_range[0].to_value, 8);
        assert_eq!(d[0].r#type, 2);
        assert_eq!(
            d[1].additional_constraints,
            "one of: octet, octet-grid, window, filter; strings at most 256 bytes"
        );
        // Unset optional arrays: declared, typed, NOT_SET.
        assert_eq!(s.get_types(&["sources.names".into()]), vec![9]);
        assert_eq!(s.get_many(&["sources.names".into()])[0].ptype, 0);
        assert!(ParamStore::new(
            &[("bogus".to_string(), ParamValue::Integer(1))]
                .into_iter()
                .collect()
        )
        .unwrap_err()
        .contains("unknown parameter"));
    }

    #[test]
    fn values_convert_both_ways() {
        for v in [
            ParamValue::Bool(true),
            ParamValue::Integer(-3),
            ParamValue::Double(0.5),
            ParamValue::String("a".into()),
            ParamValue::DoubleArray(vec![1.0]),
            ParamValue::StringArray(vec!["x".into()]),
        ] {
            assert_eq!(from_rcl(&to_rcl(&v)), Some(v.clone()));
            assert_eq!(
                raw::ParameterValue::from(to_rcl(&v)).ptype,
                type_code(v.param_type())
            );
        }
        assert_eq!(from_rcl(&RclValue::NotSet), None);
    }

    #[test]
    fn not_set_invalid_type_codes_and_oversize_values_are_refused() {
        let s = ParamStore::new(&ParamMap::new()).unwrap();
        // NOT_SET on a parameter with a default: refused (was "successful").
        let e = s
            .candidate(&[("solver.window_s".into(), RclValue::NotSet)])
            .unwrap_err();
        assert!(
            e.contains("solver.window_s cannot be unset (NOT_SET)"),
            "{e}"
        );
        // NOT_SET on an optional parameter that is not set: refused.
        let e = s
            .candidate(&[("sources.names".into(), RclValue::NotSet)])
            .unwrap_err();
        assert!(e.contains("is not set, so NOT_SET changes nothing"), "{e}");
        // NOT_SET on one that is set: unsets it.
        let names = ParamValue::StringArray(vec!["A".into(), "B".into()]);
        let given: ParamMap = [("sources.names".to_string(), names)].into_iter().collect();
        let s2 = ParamStore::new(&given).unwrap();
        let m = s2
            .candidate(&[("sources.names".into(), RclValue::NotSet)])
            .unwrap();
        assert!(!m.contains_key("sources.names"));
        // A type code beyond 9: refused before ros2-client turns it into NOT_SET.
        let mut v = raw::ParameterValue::from(RclValue::Double(3.0));
        v.ptype = 42;
        let e = raw_change(raw::Parameter {
            name: "solver.window_s".into(),
            value: v,
        })
        .unwrap_err();
        assert!(e.contains("type code 42 is not an rcl_interfaces"), "{e}");
        let ok = raw_change(raw::Parameter {
            name: "solver.window_s".into(),
            value: raw::ParameterValue::from(RclValue::Double(3.0)),
        })
        .unwrap();
        assert_eq!(ok, ("solver.window_s".to_string(), RclValue::Double(3.0)));
        // A 100 kB frame_id: refused naming the limit.
        let e = s
            .candidate(&[("frame_id".into(), RclValue::String("f".repeat(100_000)))])
            .unwrap_err();
        assert!(
            e.contains("frame_id: the string is 100000 bytes, more than the 256 allowed"),
            "{e}"
        );
    }
}
