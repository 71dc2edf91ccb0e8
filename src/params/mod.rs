//! Navigation parameters (adapter, no ROS): the standard ROS 2 parameter
//! YAML read into a flat map of typed values, one table that describes every
//! parameter, and one function that validates a map and turns it into the
//! typed [`NavSetup`] (sources + [`NavConfig`](crate::engine::NavConfig)).
//!
//! * [`yaml`]: `node: ros__parameters: {...}` text (with `/**` wildcards,
//!   nested dicts flattened to dotted names) → [`ParamMap`];
//! * [`table`]: [`describe`] — name, type, default, description and range of
//!   every parameter (the ROS node declares its descriptors from it);
//! * [`setup`]: [`nav_setup`] — a [`ParamMap`] → [`NavSetup`], every check
//!   in one place, errors that name the parameter, the bad value and what is
//!   allowed.
//!
//! The CLI (`solve --params`, `simulate --params`) and the ROS node use the
//! same three steps, so a parameter file means the same thing to both.
//!
//! ```
//! use pulsar_nav::params::{nav_setup, parse_params_yaml};
//!
//! let yaml = "/**:\n  ros__parameters:\n    solver:\n      method: octet\n      fix_interval_s: 0.5\n";
//! let map = parse_params_yaml(yaml, "pulsar_nav", None).unwrap();
//! let setup = nav_setup(&map).unwrap();
//! assert_eq!(setup.cfg.method, pulsar_nav::engine::Method::Octet);
//! assert!(setup.sources.is_empty()); // the frame then comes from the bag
//! ```

pub mod beacons;
pub mod propagation;
pub mod setup;
pub mod table;
pub mod yaml;

use std::collections::BTreeMap;
use std::fmt;

use thiserror::Error;

pub use propagation::{PropagationSetup, Resolved};
pub use setup::{adopt_declared_propagation, nav_setup, NavSetup, NodeSettings};
pub use table::{describe, ParamDescriptor, ParamRange};
pub use yaml::{load_params_file, node_matches, parse_param_value, parse_params_yaml, NODE_NAME};

/// A ROS 2 parameter value (the types of `rcl_interfaces/msg/ParameterType`
/// that pulsar-nav uses).
#[derive(Clone, Debug, PartialEq)]
pub enum ParamValue {
    /// `bool`.
    Bool(bool),
    /// `integer` (int64).
    Integer(i64),
    /// `double`.
    Double(f64),
    /// `string`.
    String(String),
    /// `bool_array`.
    BoolArray(Vec<bool>),
    /// `integer_array`.
    IntegerArray(Vec<i64>),
    /// `double_array`.
    DoubleArray(Vec<f64>),
    /// `string_array`.
    StringArray(Vec<String>),
}

/// The type of a parameter, as ROS 2 names it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ParamType {
    /// `bool`.
    Bool,
    /// `integer`.
    Integer,
    /// `double`.
    Double,
    /// `string`.
    String,
    /// `bool_array`.
    BoolArray,
    /// `integer_array`.
    IntegerArray,
    /// `double_array`.
    DoubleArray,
    /// `string_array`.
    StringArray,
}

impl ParamType {
    /// The ROS 2 name (`rcl_interfaces/msg/ParameterType` without `PARAMETER_`,
    /// lower case).
    pub fn name(self) -> &'static str {
        match self {
            ParamType::Bool => "bool",
            ParamType::Integer => "integer",
            ParamType::Double => "double",
            ParamType::String => "string",
            ParamType::BoolArray => "bool_array",
            ParamType::IntegerArray => "integer_array",
            ParamType::DoubleArray => "double_array",
            ParamType::StringArray => "string_array",
        }
    }
}

impl fmt::Display for ParamType {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl ParamValue {
    /// Its type.
    pub fn param_type(&self) -> ParamType {
        match self {
            ParamValue::Bool(_) => ParamType::Bool,
            ParamValue::Integer(_) => ParamType::Integer,
            ParamValue::Double(_) => ParamType::Double,
            ParamValue::String(_) => ParamType::String,
            ParamValue::BoolArray(_) => ParamType::BoolArray,
            ParamValue::IntegerArray(_) => ParamType::IntegerArray,
            ParamValue::DoubleArray(_) => ParamType::DoubleArray,
            ParamValue::StringArray(_) => ParamType::StringArray,
        }
    }
}

impl fmt::Display for ParamValue {
    /// YAML-like text: `true`, `3`, `0.5`, `"octet"`, `[1, 2]`.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        fn list<T>(f: &mut fmt::Formatter<'_>, v: &[T], g: impl Fn(&T) -> String) -> fmt::Result {
            let items: Vec<String> = v.iter().map(g).collect();
            write!(f, "[{}]", items.join(", "))
        }
        match self {
            ParamValue::Bool(b) => write!(f, "{b}"),
            ParamValue::Integer(i) => write!(f, "{i}"),
            ParamValue::Double(x) => write!(f, "{x:?}"),
            ParamValue::String(s) => write!(f, "{s:?}"),
            ParamValue::BoolArray(v) => list(f, v, |b| b.to_string()),
            ParamValue::IntegerArray(v) => list(f, v, |i| i.to_string()),
            ParamValue::DoubleArray(v) => list(f, v, |x| format!("{x:?}")),
            ParamValue::StringArray(v) => list(f, v, |s| format!("{s:?}")),
        }
    }
}

/// Parameters by fully dotted name, e.g. `solver.window_s`.
pub type ParamMap = BTreeMap<String, ParamValue>;

/// Why parameters were refused. Every variant names the parameter (or the
/// file), the value and what is allowed.
#[derive(Debug, Error, PartialEq)]
pub enum ParamError {
    /// A string or array value is over its documented size limit.
    #[error("{name}: {what} is {got} {unit}, more than the {max} allowed (see the parameter's constraints)")]
    TooLarge {
        /// The parameter.
        name: String,
        /// Which part (the string, the array, entry k).
        what: String,
        /// Its size.
        got: usize,
        /// The limit.
        max: usize,
        /// `bytes` or `entries`.
        unit: &'static str,
    },
    /// The YAML text could not be parsed or does not have the ROS 2 layout.
    #[error("{origin}: {why}")]
    Yaml {
        /// File name (or `<text>`).
        origin: String,
        /// What is wrong.
        why: String,
    },
    /// The file could not be read.
    #[error("cannot read parameter file {path}: {why}")]
    Io {
        /// The file.
        path: String,
        /// The OS error.
        why: String,
    },
    /// A name that is not a pulsar-nav parameter (a typo?).
    #[error("unknown parameter {name:?}{}; the parameters are: {known}", suggestion.as_ref().map(|s| format!(" (did you mean {s:?}?)")).unwrap_or_default())]
    Unknown {
        /// The name as given.
        name: String,
        /// The closest known name, if any is close.
        suggestion: Option<String>,
        /// All known names.
        known: String,
    },
    /// A value of the wrong type.
    #[error("parameter {name} = {value} has type {got}, but must be a {want}")]
    WrongType {
        /// The parameter.
        name: String,
        /// The value as given.
        value: String,
        /// Its type.
        got: ParamType,
        /// The type required.
        want: ParamType,
    },
    /// A value outside what is allowed.
    #[error("parameter {name} = {value} is invalid: {allowed}")]
    Invalid {
        /// The parameter (with an index for array elements, e.g.
        /// `sources.f0_hz[2]`).
        name: String,
        /// The value as given.
        value: String,
        /// What is allowed.
        allowed: String,
    },
    /// Parameters that do not fit together (array lengths, missing partners).
    #[error("{0}")]
    Inconsistent(String),
    /// A source could not be made (a `.par` file, a direction, a frequency).
    #[error("{0}")]
    Source(String),
}
