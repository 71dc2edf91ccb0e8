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
//!   `/**` and `*` wildcards included (see [`parse_params_yaml`]).
//! * `-r`/`--remap FROM:=TO`: a topic remap, or `__ns:=/ns` / `__node:=name`;
//!   `NODE:FROM:=TO` applies only to node NODE.
//! * Parameters apply in command-line order: a later `-p` or file wins.

use std::path::{Path, PathBuf};

use thiserror::Error;

use super::value::{ParamMap, ParamValue};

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
                let value =
                    ParamValue::parse_yaml_text(text).map_err(|why| ArgsError::BadValue {
                        name: name.into(),
                        text: text.into(),
                        why,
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
                    let text =
                        std::fs::read_to_string(path).map_err(|e| ArgsError::ParamsFile {
                            path: path.clone(),
                            why: format!("cannot read it: {e}"),
                        })?;
                    let m = parse_params_yaml(&text, fqn).map_err(|why| ArgsError::ParamsFile {
                        path: path.clone(),
                        why,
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

/// Parses a standard ROS 2 parameter file and returns the parameters that
/// apply to the node with fully qualified name `fqn`: each top-level key
/// (`/**`, `/ns/node`, `node`, `/**/node`, with `*` for one token and `**`
/// for any number) whose pattern matches, in file order, nested dicts
/// flattened with `.`.
pub fn parse_params_yaml(text: &str, fqn: &str) -> Result<ParamMap, String> {
    use serde_yaml::Value as Y;
    let doc: Y = serde_yaml::from_str(text).map_err(|e| format!("not valid YAML: {e}"))?;
    let Y::Mapping(top) = doc else {
        return Err("the top level must be a mapping of node names (e.g. /**:)".into());
    };
    let mut out = ParamMap::new();
    fn walk(
        prefix: &str,
        v: &serde_yaml::Value,
        fqn: &str,
        out: &mut ParamMap,
    ) -> Result<(), String> {
        let Y::Mapping(m) = v else {
            return Err(format!("{prefix}: expected a mapping with ros__parameters"));
        };
        for (k, v) in m {
            let k = k
                .as_str()
                .ok_or_else(|| format!("{prefix}: keys must be strings"))?;
            if k == "ros__parameters" {
                let pat = if prefix.starts_with('/') {
                    prefix.to_string()
                } else {
                    format!("/{prefix}")
                };
                if node_matches(&pat, fqn) {
                    flatten("", v, out)?;
                }
            } else {
                let p = if prefix.is_empty() {
                    k.to_string()
                } else {
                    format!(
                        "{}/{}",
                        prefix.trim_end_matches('/'),
                        k.trim_start_matches('/')
                    )
                };
                walk(&p, v, fqn, out)?;
            }
        }
        Ok(())
    }
    fn flatten(prefix: &str, v: &serde_yaml::Value, out: &mut ParamMap) -> Result<(), String> {
        match v {
            Y::Mapping(m) => {
                for (k, v) in m {
                    let k = match k {
                        Y::String(s) => s.clone(),
                        Y::Number(n) => n.to_string(),
                        Y::Bool(b) => b.to_string(),
                        _ => return Err(format!("{prefix}: parameter keys must be strings")),
                    };
                    let name = if prefix.is_empty() {
                        k
                    } else {
                        format!("{prefix}.{k}")
                    };
                    flatten(&name, v, out)?;
                }
                Ok(())
            }
            other => {
                if prefix.is_empty() {
                    return Err("ros__parameters must be a mapping of names to values".into());
                }
                let val = ParamValue::from_yaml(other).map_err(|e| format!("{prefix}: {e}"))?;
                out.insert(prefix.to_string(), val);
                Ok(())
            }
        }
    }
    walk("", &Y::Mapping(top), fqn, &mut out)?;
    Ok(out)
}

/// Whether a parameter-file node pattern matches a fully qualified node
/// name: tokens split at `/`, `*` matches one token, `**` any number.
pub fn node_matches(pattern: &str, fqn: &str) -> bool {
    let p: Vec<&str> = pattern.split('/').filter(|t| !t.is_empty()).collect();
    let n: Vec<&str> = fqn.split('/').filter(|t| !t.is_empty()).collect();
    fn m(p: &[&str], n: &[&str]) -> bool {
        match p.first() {
            None => n.is_empty(),
            Some(&"**") => (0..=n.len()).any(|k| m(&p[1..], &n[k..])),
            Some(&tok) => !n.is_empty() && (tok == "*" || tok == n[0]) && m(&p[1..], &n[1..]),
        }
    }
    m(&p, &n)
}

/// The fully qualified name of node `name` in namespace `ns`.
pub fn fully_qualified(ns: &str, name: &str) -> String {
    if ns == "/" || ns.is_empty() {
        format!("/{name}")
    } else {
        format!("{}/{name}", ns.trim_end_matches('/'))
    }
}

/// Reads and parses a parameter file for node `fqn`.
pub fn load_params_file(path: &Path, fqn: &str) -> Result<ParamMap, ArgsError> {
    RosArgs {
        params: vec![ParamSource::File(path.to_path_buf())],
        ..Default::default()
    }
    .parameters_for(fqn)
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
                    ParamValue::StrArray(v(&["a", "b", "c", "d"]))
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
    fn params_file_wildcards_and_nesting() {
        let text = r#"
/**:
  ros__parameters:
    solver:
      window_s: 5.0
      method: window
    frame_id: icrs
/robot1/nav:
  ros__parameters:
    solver:
      window_s: 7.5
/other:
  ros__parameters:
    solver.degree: 3
/robot1:
  "*":
    ros__parameters:
      sources.f0_hz: ["173.6879458121843067861936", "1000"]
"#;
        let m = parse_params_yaml(text, "/robot1/nav").unwrap();
        assert_eq!(m["solver.window_s"], ParamValue::Double(7.5));
        assert_eq!(m["solver.method"], ParamValue::Str("window".into()));
        assert_eq!(m["frame_id"], ParamValue::Str("icrs".into()));
        assert!(!m.contains_key("solver.degree"));
        assert_eq!(
            m["sources.f0_hz"],
            ParamValue::StrArray(v(&["173.6879458121843067861936", "1000"]))
        );
        let m = parse_params_yaml(text, "/other").unwrap();
        assert_eq!(m["solver.degree"], ParamValue::Int(3));
        assert_eq!(m["solver.window_s"], ParamValue::Double(5.0));
        assert!(parse_params_yaml("[1, 2]", "/n").is_err());
        assert!(parse_params_yaml("/**:\n  ros__parameters: 3\n", "/n").is_err());
        assert!(
            parse_params_yaml("/**:\n  ros__parameters:\n    a: [1, x]\n", "/n")
                .unwrap_err()
                .contains("a:")
        );
    }

    #[test]
    fn node_patterns() {
        assert!(node_matches("/**", "/a/b"));
        assert!(node_matches("/**", "/a"));
        assert!(node_matches("/**/b", "/a/b"));
        assert!(node_matches("/**/b", "/b"));
        assert!(node_matches("/*/b", "/a/b"));
        assert!(!node_matches("/*/b", "/b"));
        assert!(node_matches("/pulsar_nav", "/pulsar_nav"));
        assert!(!node_matches("/pulsar_nav", "/ns/pulsar_nav"));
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
        assert_eq!(m["a"], ParamValue::Int(1));
        assert_eq!(m["b"], ParamValue::Int(20));
        let missing = load_params_file(&dir.join("nope.yaml"), "/n").unwrap_err();
        assert!(missing.to_string().contains("cannot read"));
    }
}
