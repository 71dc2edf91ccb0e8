//! The ROS 2 command-line conventions, which ros2-client does not parse:
//!
//! ```text
//! pulsar-nav node [own flags] --ros-args [-p NAME:=VALUE] [--params-file FILE]
//!                 [-r FROM:=TO] [-r __ns:=/NS] [-r __node:=NAME]
//!                 [--log-level LEVEL] [-e ENCLAVE] [--] [own flags]
//! ```
//!
//! * A `--ros-args` section runs to a lone `--` or to the end; there may be
//!   several sections.
//! * `-p`/`--param NAME:=VALUE`: VALUE is YAML (`1` integer, `1.0` double,
//!   `true` bool, `[a, b]` array, anything else a string).
//! * `--params-file FILE`: the standard `node: ros__parameters:` YAML,
//!   `/**` and `*` wildcards included (read by the shared
//!   [`crate::params::load_params_file`] for the node's fully qualified name).
//! * `-r`/`--remap FROM:=TO`: a topic remap, or `__ns:=/ns` / `__node:=name`;
//!   `NODE:FROM:=TO` applies only to node NODE.
//! * Parameters apply in command-line order: a later `-p` or file wins.

use std::path::PathBuf;

use thiserror::Error;

use crate::params::{load_params_file, parse_param_value, ParamMap, ParamValue};

/// A malformed ROS argument.
#[derive(Debug, Error, PartialEq)]
pub enum ArgsError {
    /// A flag that needs a value was last.
    #[error("{flag} needs a value after it (e.g. {example})")]
    MissingValue {
        /// The flag.
        flag: String,
        /// A correct example.
        example: &'static str,
    },
    /// `-p`/`-r` value without `:=`.
    #[error("{flag} {arg:?}: expected NAME:=VALUE (with ':='), e.g. {example}")]
    NotAssignment {
        /// The flag.
        flag: String,
        /// The argument.
        arg: String,
        /// A correct example.
        example: &'static str,
    },
    /// A parameter name that ROS would refuse.
    #[error("parameter name {0:?} is invalid: use letters, digits, '_' and '.' separators (e.g. solver.window_s)")]
    BadParamName(String),
    /// The YAML value of `-p` did not parse.
    #[error("-p {name}:={text}: {why}")]
    BadValue {
        /// Parameter name.
        name: String,
        /// The value text.
        text: String,
        /// What is wrong.
        why: String,
    },
    /// An argument inside `--ros-args` that is not a ROS argument.
    #[error("unknown ROS argument {0:?} inside --ros-args (known: -p, --params-file, -r, --log-level, -e; end the section with --)")]
    Unknown(String),
    /// A namespace remap that is not absolute or has bad characters.
    #[error("-r __ns:={0}: a namespace must be absolute (start with '/'), e.g. __ns:=/robot1")]
    BadNamespace(String),
    /// A node name with characters ROS does not allow.
    #[error("-r __node:={0}: a node name must be non-empty letters, digits and '_', not starting with a digit")]
    BadNodeName(String),
    /// A topic remap with an empty side or bad characters.
    #[error("-r {0}: remap sides must be topic names (letters, digits, '_', '/', '~')")]
    BadRemap(String),
    /// A parameter file could not be read or parsed.
    #[error("--params-file {path}: {why}")]
    ParamsFile {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        why: String,
    },
}

/// One topic remap rule.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Remap {
    /// Only for this node name, when given as `NODE:FROM:=TO`.
    pub node: Option<String>,
    /// The name as the program spells it (e.g. `pulse_arrivals`, `~/fix`).
    pub from: String,
    /// What to use instead.
    pub to: String,
}

/// Where a parameter assignment came from, in command-line order.
#[derive(Clone, Debug, PartialEq)]
pub enum ParamSource {
    /// `-p NAME:=VALUE`.
    Single(String, ParamValue),
    /// `--params-file FILE`.
    File(PathBuf),
}

/// The parsed ROS arguments.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct RosArgs {
    /// Parameter assignments in order.
    pub params: Vec<ParamSource>,
    /// Topic remaps.
    pub remaps: Vec<Remap>,
    /// `__ns` remap.
    pub namespace: Option<String>,
    /// `__node` remap.
    pub node_name: Option<String>,
    /// `--log-level` (accepted; pulsar-nav logs to stderr at info).
    pub log_level: Option<String>,
}

/// Splits `args` (without the program name) into the program's own
/// arguments and the ROS arguments.
pub fn split_ros_args(args: &[String]) -> Result<(Vec<String>, RosArgs), ArgsError> {
    let mut own = Vec::new();
    let mut ros = RosArgs::default();
    let mut i = 0;
    let mut in_ros = false;
    while i < args.len() {
        let a = args[i].as_str();
        if !in_ros {
            if a == "--ros-args" {
                in_ros = true;
            } else {
                own.push(args[i].clone());
            }
            i += 1;
            continue;
        }
        let next = |i: usize, example: &'static str| -> Result<&str, ArgsError> {
            args.get(i + 1)
                .map(|s| s.as_str())
                .ok_or_else(|| ArgsError::MissingValue {
                    flag: a.to_string(),
                    example,
                })
        };
        match a {
            "--" => {
                in_ros = false;
                i += 1;
            }
            "--ros-args" => i += 1,
            "-p" | "--param" => {
                let v = next(i, "-p solver.window_s:=20.0")?;
                let (name, text) = assignment(a, v, "-p solver.window_s:=20.0")?;
                check_param_name(name)?;
                let value = parse_param_value(name, text).map_err(|e| ArgsError::BadValue {
                    name: name.into(),
                    text: text.into(),
                    why: match e {
                        crate::params::ParamError::Yaml { why, .. } => why,
                        other => other.to_string(),
                    },
                })?;
                ros.params.push(ParamSource::Single(name.into(), value));
                i += 2;
            }
            "--params-file" => {
                let v = next(i, "--params-file launch_params/paper_quartet.yaml")?;
                ros.params.push(ParamSource::File(PathBuf::from(v)));
                i += 2;
            }
            "-r" | "--remap" => {
                let v = next(i, "-r pulse_arrivals:=/rx/arrivals")?;
                let (lhs, to) = assignment(a, v, "-r pulse_arrivals:=/rx/arrivals")?;
                let (node, from) = match lhs.split_once(':') {
                    Some((n, f)) => (Some(n.to_string()), f),
                    None => (None, lhs),
                };
                match from {
                    "__ns" => {
                        if !to.starts_with('/') || !valid_name(to, true) {
                            return Err(ArgsError::BadNamespace(to.into()));
                        }
                        ros.namespace = Some(to.trim_end_matches('/').to_string());
                        if ros.namespace.as_deref() == Some("") {
                            ros.namespace = Some("/".into());
                        }
                    }
                    "__node" | "__name" => {
                        if !valid_node_name(to) {
                            return Err(ArgsError::BadNodeName(to.into()));
                        }
                        ros.node_name = Some(to.into());
                    }
                    _ => {
                        if from.is_empty()
                            || to.is_empty()
                            || !valid_name(from, false)
                            || !valid_name(to, false)
                        {
                            return Err(ArgsError::BadRemap(v.into()));
                        }
                        ros.remaps.push(Remap {
                            node,
                            from: from.into(),
                            to: to.into(),
                        });
                    }
                }
                i += 2;
            }
            "--log-level" => {
                let v = next(i, "--log-level info")?;
                ros.log_level = Some(v.into());
                i += 2;
            }
            "-e" | "--enclave" => {
                next(i, "-e /enclave")?;
                i += 2;
            }
            "--enable-rosout-logs"
            | "--disable-rosout-logs"
            | "--enable-stdout-logs"
            | "--disable-stdout-logs"
            | "--enable-external-lib-logs"
            | "--disable-external-lib-logs" => i += 1,
            other => return Err(ArgsError::Unknown(other.into())),
        }
    }
    Ok((own, ros))
}

fn assignment<'a>(
    flag: &str,
    arg: &'a str,
    example: &'static str,
) -> Result<(&'a str, &'a str), ArgsError> {
    arg.split_once(":=")
        .ok_or_else(|| ArgsError::NotAssignment {
            flag: flag.into(),
            arg: arg.into(),
            example,
        })
}

fn check_param_name(name: &str) -> Result<(), ArgsError> {
    // rclcpp's QoS overrides name a resolved topic:
    // qos_overrides./pulsar_nav/fix.publisher.depth.
    if let Some(rest) = name.strip_prefix(super::qos_overrides::PREFIX) {
        let ok = rest.starts_with('/')
            && !rest.contains("..")
            && !rest.contains("//")
            && rest
                .chars()
                .all(|c| c.is_ascii_alphanumeric() || matches!(c, '_' | '/' | '.'));
        return if ok {
            Ok(())
        } else {
            Err(ArgsError::BadParamName(name.into()))
        };
    }
    let ok = !name.is_empty()
        && name.split('.').all(|t| {
            !t.is_empty()
                && t.chars().all(|c| c.is_ascii_alphanumeric() || c == '_')
                && !t.starts_with(|c: char| c.is_ascii_digit())
        });
    if ok {
        Ok(())
    } else {
        Err(ArgsError::BadParamName(name.into()))
    }
}

fn valid_name(s: &str, absolute_only: bool) -> bool {
    if absolute_only && !s.starts_with('/') {
        return false;
    }
    !s.contains("//")
        && s.chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '/' || c == '~')
}

fn valid_node_name(s: &str) -> bool {
    !s.is_empty()
        && s.chars().all(|c| c.is_ascii_alphanumeric() || c == '_')
        && !s.starts_with(|c: char| c.is_ascii_digit())
}

impl RosArgs {
    /// The parameters for node `fqn` (e.g. `/pulsar_nav`), files and `-p`
    /// applied in command-line order.
    pub fn parameters_for(&self, fqn: &str) -> Result<ParamMap, ArgsError> {
        let mut out = ParamMap::new();
        for p in &self.params {
            match p {
                ParamSource::Single(n, v) => {
                    out.insert(n.clone(), v.clone());
                }
                ParamSource::File(path) => {
                    let m = load_params_file(path, fqn).map_err(|e| ArgsError::ParamsFile {
                        path: path.clone(),
                        why: match e {
                            crate::params::ParamError::Io { why, .. } => {
                                format!("cannot read it: {why}")
                            }
                            crate::params::ParamError::Yaml { why, .. } => why,
                            other => other.to_string(),
                        },
                    })?;
                    out.extend(m);
                }
            }
        }
        Ok(out)
    }

    /// Applies the remaps to a name as the program spells it, for node
    /// `node_name`.
    pub fn remap(&self, name: &str, node_name: &str) -> String {
        for r in &self.remaps {
            if r.node.as_deref().is_some_and(|n| n != node_name) {
                continue;
            }
            if r.from == name {
                return r.to.clone();
            }
        }
        name.to_string()
    }
}

/// The fully qualified name of node `name` in namespace `ns`.
pub fn fully_qualified(ns: &str, name: &str) -> String {
    if ns == "/" || ns.is_empty() {
        format!("/{name}")
    } else {
        format!("{}/{name}", ns.trim_end_matches('/'))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn v(s: &[&str]) -> Vec<String> {
        s.iter().map(|x| x.to_string()).collect()
    }

    #[test]
    fn splits_sections_and_parses_everything() {
        let (own, ros) = split_ros_args(&v(&[
            "--localhost-only",
            "--ros-args",
            "-p",
            "solver.window_s:=20.0",
            "--param",
            "sources.names:=[a, b, c, d]",
            "--params-file",
            "x.yaml",
            "-r",
            "pulse_arrivals:=/rx/arrivals",
            "-r",
            "__ns:=/robot1",
            "-r",
            "__node:=nav",
            "-r",
            "other_node:~/fix:=/f",
            "--log-level",
            "debug",
            "--",
            "--domain-id",
            "3",
        ]))
        .unwrap();
        assert_eq!(own, v(&["--localhost-only", "--domain-id", "3"]));
        assert_eq!(
            ros.params,
            vec![
                ParamSource::Single("solver.window_s".into(), ParamValue::Double(20.0)),
                ParamSource::Single(
                    "sources.names".into(),
                    ParamValue::StringArray(v(&["a", "b", "c", "d"]))
                ),
                ParamSource::File("x.yaml".into()),
            ]
        );
        assert_eq!(ros.namespace.as_deref(), Some("/robot1"));
        assert_eq!(ros.node_name.as_deref(), Some("nav"));
        assert_eq!(ros.remap("pulse_arrivals", "nav"), "/rx/arrivals");
        assert_eq!(ros.remap("~/fix", "nav"), "~/fix");
        assert_eq!(ros.remap("~/fix", "other_node"), "/f");
        assert_eq!(ros.log_level.as_deref(), Some("debug"));
    }

    #[test]
    fn malformed_arguments_get_clear_errors() {
        let e = |a: &[&str]| split_ros_args(&v(a)).unwrap_err();
        assert!(matches!(
            e(&["--ros-args", "-p"]),
            ArgsError::MissingValue { .. }
        ));
        assert!(matches!(
            e(&["--ros-args", "-p", "solver.window_s=3"]),
            ArgsError::NotAssignment { .. }
        ));
        assert_eq!(
            e(&["--ros-args", "-p", "bad name:=1"]),
            ArgsError::BadParamName("bad name".into())
        );
        assert_eq!(
            e(&["--ros-args", "-p", "a..b:=1"]),
            ArgsError::BadParamName("a..b".into())
        );
        assert!(matches!(
            e(&["--ros-args", "-p", "a:=[1, x]"]),
            ArgsError::BadValue { .. }
        ));
        assert_eq!(
            e(&["--ros-args", "--bogus"]),
            ArgsError::Unknown("--bogus".into())
        );
        assert_eq!(
            e(&["--ros-args", "-r", "__ns:=robot"]),
            ArgsError::BadNamespace("robot".into())
        );
        assert_eq!(
            e(&["--ros-args", "-r", "__node:=9x"]),
            ArgsError::BadNodeName("9x".into())
        );
        assert_eq!(
            e(&["--ros-args", "-r", "a:="]),
            ArgsError::BadRemap("a:=".into())
        );
        assert!(matches!(
            e(&["--ros-args", "-r", "noassign"]),
            ArgsError::NotAssignment { .. }
        ));
        let msg = e(&["--ros-args", "-p", "x=1"]).to_string();
        assert!(msg.contains(":="), "{msg}");
    }

    #[test]
    fn no_ros_section_leaves_everything_to_the_program() {
        let (own, ros) = split_ros_args(&v(&["a", "--", "b"])).unwrap();
        assert_eq!(own, v(&["a", "--", "b"]));
        assert_eq!(ros, RosArgs::default());
    }

    #[test]
    fn fully_qualified_names() {
        assert_eq!(fully_qualified("/", "n"), "/n");
        assert_eq!(fully_qualified("/a/", "n"), "/a/n");
    }

    #[test]
    fn later_assignments_win() {
        let dir = std::env::temp_dir().join(format!("pn-args-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let f = dir.join("p.yaml");
        std::fs::write(&f, "/**:\n  ros__parameters:\n    a: 1\n    b: 2\n").unwrap();
        let (_, ros) = split_ros_args(&v(&[
            "--ros-args",
            "-p",
            "a:=10",
            "--params-file",
            f.to_str().unwrap(),
            "-p",
            "b:=20",
        ]))
        .unwrap();
        let m = ros.parameters_for("/n").unwrap();
        assert_eq!(m["a"], ParamValue::Integer(1));
        assert_eq!(m["b"], ParamValue::Integer(20));
        let (_, ros) = split_ros_args(&v(&[
            "--ros-args",
            "--params-file",
            dir.join("nope.yaml").to_str().unwrap(),
        ]))
        .unwrap();
        let missing = ros.parameters_for("/n").unwrap_err();
        assert!(missing.to_string().contains("cannot read"), "{missing}");
    }
}
