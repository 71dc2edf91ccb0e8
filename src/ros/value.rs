//! Typed parameter values as ROS 2 has them, and their YAML forms.
//!
//! Provisional: the shared parameter module (`crate::params`, branch `cli`)
//! defines the crate-wide `ParamValue`; once it is merged this module becomes
//! a thin conversion layer to and from it.

use std::collections::BTreeMap;
use std::fmt;

use ros2_client::ParameterValue as RclValue;

/// One parameter value (the ROS 2 parameter types pulsar-nav uses).
#[derive(Clone, Debug, PartialEq)]
pub enum ParamValue {
    /// `bool`.
    Bool(bool),
    /// `integer` (i64).
    Int(i64),
    /// `double`.
    Double(f64),
    /// `string`.
    Str(String),
    /// `bool[]`.
    BoolArray(Vec<bool>),
    /// `integer[]`.
    IntArray(Vec<i64>),
    /// `double[]`.
    DoubleArray(Vec<f64>),
    /// `string[]`.
    StrArray(Vec<String>),
}

/// A flat parameter map: dotted name → value.
pub type ParamMap = BTreeMap<String, ParamValue>;

impl ParamValue {
    /// The ROS 2 type name (`bool`, `integer`, `double`, `string`, `…[]`).
    pub fn type_name(&self) -> &'static str {
        match self {
            ParamValue::Bool(_) => "bool",
            ParamValue::Int(_) => "integer",
            ParamValue::Double(_) => "double",
            ParamValue::Str(_) => "string",
            ParamValue::BoolArray(_) => "bool[]",
            ParamValue::IntArray(_) => "integer[]",
            ParamValue::DoubleArray(_) => "double[]",
            ParamValue::StrArray(_) => "string[]",
        }
    }

    /// From a YAML value, the way `ros2 param` and rcl read them: a scalar
    /// keeps its YAML type (`1` integer, `1.0` double, `true` bool, anything
    /// else string); a sequence must be homogeneous (integers mixed with
    /// doubles make a double array; an empty sequence is an empty string
    /// array).
    pub fn from_yaml(v: &serde_yaml::Value) -> Result<ParamValue, String> {
        use serde_yaml::Value as Y;
        fn scalar(v: &Y) -> Result<ParamValue, String> {
            match v {
                Y::Bool(b) => Ok(ParamValue::Bool(*b)),
                Y::Number(n) => {
                    if let Some(i) = n.as_i64() {
                        Ok(ParamValue::Int(i))
                    } else if let Some(f) = n.as_f64() {
                        Ok(ParamValue::Double(f))
                    } else {
                        Err(format!(
                            "number {n} does not fit a 64-bit integer or double"
                        ))
                    }
                }
                Y::String(s) => Ok(ParamValue::Str(s.clone())),
                Y::Null => Err("a null value (empty or ~) is not a parameter value".into()),
                Y::Sequence(_) => Err("nested sequences are not parameter values".into()),
                Y::Mapping(_) => Err("a mapping is not a parameter value".into()),
                Y::Tagged(t) => scalar(&t.value),
            }
        }
        match v {
            Y::Sequence(items) => {
                let vals: Vec<ParamValue> = items.iter().map(scalar).collect::<Result<_, _>>()?;
                if vals.is_empty() {
                    return Ok(ParamValue::StrArray(Vec::new()));
                }
                if vals.iter().all(|x| matches!(x, ParamValue::Bool(_))) {
                    return Ok(ParamValue::BoolArray(
                        vals.iter()
                            .map(|x| matches!(x, ParamValue::Bool(true)))
                            .collect(),
                    ));
                }
                if vals.iter().all(|x| matches!(x, ParamValue::Int(_))) {
                    return Ok(ParamValue::IntArray(
                        vals.iter()
                            .map(|x| if let ParamValue::Int(i) = x { *i } else { 0 })
                            .collect(),
                    ));
                }
                if vals
                    .iter()
                    .all(|x| matches!(x, ParamValue::Int(_) | ParamValue::Double(_)))
                {
                    return Ok(ParamValue::DoubleArray(
                        vals.iter()
                            .map(|x| match x {
                                ParamValue::Int(i) => *i as f64,
                                ParamValue::Double(f) => *f,
                                _ => f64::NAN,
                            })
                            .collect(),
                    ));
                }
                if vals.iter().all(|x| matches!(x, ParamValue::Str(_))) {
                    return Ok(ParamValue::StrArray(
                        vals.into_iter()
                            .map(|x| {
                                if let ParamValue::Str(s) = x {
                                    s
                                } else {
                                    String::new()
                                }
                            })
                            .collect(),
                    ));
                }
                Err(
                    "a sequence must hold values of one type (quote numbers meant as strings)"
                        .into(),
                )
            }
            other => scalar(other),
        }
    }

    /// Parses the value text of `-p name:=value` as YAML.
    pub fn parse_yaml_text(text: &str) -> Result<ParamValue, String> {
        let y: serde_yaml::Value =
            serde_yaml::from_str(text).map_err(|e| format!("not valid YAML: {e}"))?;
        if text.trim().is_empty() {
            return Ok(ParamValue::Str(String::new()));
        }
        ParamValue::from_yaml(&y)
    }

    /// The ros2-client value.
    pub fn to_rcl(&self) -> RclValue {
        match self.clone() {
            ParamValue::Bool(b) => RclValue::Boolean(b),
            ParamValue::Int(i) => RclValue::Integer(i),
            ParamValue::Double(f) => RclValue::Double(f),
            ParamValue::Str(s) => RclValue::String(s),
            ParamValue::BoolArray(v) => RclValue::BooleanArray(v),
            ParamValue::IntArray(v) => RclValue::IntegerArray(v),
            ParamValue::DoubleArray(v) => RclValue::DoubleArray(v),
            ParamValue::StrArray(v) => RclValue::StringArray(v),
        }
    }

    /// From a ros2-client value; `None` for `NotSet` and byte arrays.
    pub fn from_rcl(v: &RclValue) -> Option<ParamValue> {
        Some(match v.clone() {
            RclValue::Boolean(b) => ParamValue::Bool(b),
            RclValue::Integer(i) => ParamValue::Int(i),
            RclValue::Double(f) => ParamValue::Double(f),
            RclValue::String(s) => ParamValue::Str(s),
            RclValue::BooleanArray(v) => ParamValue::BoolArray(v),
            RclValue::IntegerArray(v) => ParamValue::IntArray(v),
            RclValue::DoubleArray(v) => ParamValue::DoubleArray(v),
            RclValue::StringArray(v) => ParamValue::StrArray(v),
            RclValue::NotSet | RclValue::ByteArray(_) => return None,
        })
    }

    /// `self` converted to the type of `like`, where ROS would accept it
    /// (an integer for a double, an integer array or an empty array for a
    /// double array, an empty array for any array).
    pub fn coerce_to(&self, like: &ParamValue) -> Option<ParamValue> {
        use ParamValue as P;
        let empty = |v: &P| match v {
            P::BoolArray(a) => a.is_empty(),
            P::IntArray(a) => a.is_empty(),
            P::DoubleArray(a) => a.is_empty(),
            P::StrArray(a) => a.is_empty(),
            _ => false,
        };
        Some(match (self, like) {
            (P::Bool(_), P::Bool(_))
            | (P::Int(_), P::Int(_))
            | (P::Double(_), P::Double(_))
            | (P::Str(_), P::Str(_))
            | (P::BoolArray(_), P::BoolArray(_))
            | (P::IntArray(_), P::IntArray(_))
            | (P::DoubleArray(_), P::DoubleArray(_))
            | (P::StrArray(_), P::StrArray(_)) => self.clone(),
            (P::Int(i), P::Double(_)) => P::Double(*i as f64),
            (P::IntArray(a), P::DoubleArray(_)) => {
                P::DoubleArray(a.iter().map(|&i| i as f64).collect())
            }
            (v, P::BoolArray(_)) if empty(v) => P::BoolArray(Vec::new()),
            (v, P::IntArray(_)) if empty(v) => P::IntArray(Vec::new()),
            (v, P::DoubleArray(_)) if empty(v) => P::DoubleArray(Vec::new()),
            (v, P::StrArray(_)) if empty(v) => P::StrArray(Vec::new()),
            _ => return None,
        })
    }
}

impl fmt::Display for ParamValue {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        fn list<T: fmt::Display>(f: &mut fmt::Formatter<'_>, v: &[T]) -> fmt::Result {
            write!(f, "[")?;
            for (i, x) in v.iter().enumerate() {
                if i > 0 {
                    write!(f, ", ")?;
                }
                write!(f, "{x}")?;
            }
            write!(f, "]")
        }
        match self {
            ParamValue::Bool(b) => write!(f, "{b}"),
            ParamValue::Int(i) => write!(f, "{i}"),
            ParamValue::Double(x) => write!(f, "{x:?}"),
            ParamValue::Str(s) => write!(f, "{s:?}"),
            ParamValue::BoolArray(v) => list(f, v),
            ParamValue::IntArray(v) => list(f, v),
            ParamValue::DoubleArray(v) => {
                let v: Vec<String> = v.iter().map(|x| format!("{x:?}")).collect();
                list(f, &v)
            }
            ParamValue::StrArray(v) => {
                let v: Vec<String> = v.iter().map(|x| format!("{x:?}")).collect();
                list(f, &v)
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn yaml_scalars_keep_their_types() {
        let p = ParamValue::parse_yaml_text;
        assert_eq!(p("1").unwrap(), ParamValue::Int(1));
        assert_eq!(p("1.5").unwrap(), ParamValue::Double(1.5));
        assert_eq!(p("1e-6").unwrap(), ParamValue::Double(1e-6));
        assert_eq!(p("true").unwrap(), ParamValue::Bool(true));
        assert_eq!(p("window").unwrap(), ParamValue::Str("window".into()));
        assert_eq!(
            p("'173.6879458121843067861936'").unwrap(),
            ParamValue::Str("173.6879458121843067861936".into())
        );
        assert_eq!(
            p("[1, 2.5]").unwrap(),
            ParamValue::DoubleArray(vec![1.0, 2.5])
        );
        assert_eq!(p("[1, 2]").unwrap(), ParamValue::IntArray(vec![1, 2]));
        assert_eq!(
            p("[a, b]").unwrap(),
            ParamValue::StrArray(vec!["a".into(), "b".into()])
        );
        assert_eq!(p("[]").unwrap(), ParamValue::StrArray(vec![]));
        assert_eq!(p("").unwrap(), ParamValue::Str(String::new()));
        assert!(p("[1, a]").unwrap_err().contains("one type"));
        assert!(p("{a: 1}").unwrap_err().contains("mapping"));
        assert!(p("[unclosed").unwrap_err().contains("YAML"));
    }

    #[test]
    fn coercion_follows_ros_rules() {
        assert_eq!(
            ParamValue::Int(2).coerce_to(&ParamValue::Double(0.0)),
            Some(ParamValue::Double(2.0))
        );
        assert_eq!(ParamValue::Double(2.0).coerce_to(&ParamValue::Int(0)), None);
        assert_eq!(
            ParamValue::StrArray(vec![]).coerce_to(&ParamValue::DoubleArray(vec![1.0])),
            Some(ParamValue::DoubleArray(vec![]))
        );
        assert_eq!(
            ParamValue::Str("x".into()).coerce_to(&ParamValue::Bool(true)),
            None
        );
    }
}
