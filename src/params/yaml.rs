//! The ROS 2 parameter file format → [`ParamMap`].
//!
//! ```yaml
//! /**:                      # every node (wildcard)
//!   ros__parameters:
//!     frame_id: icrs
//! pulsar_nav:               # this node (also accepted: /pulsar_nav, /ns/pulsar_nav, /**/pulsar_nav)
//!   ros__parameters:
//!     solver:
//!       method: window      # nested dicts flatten to solver.method
//!     sources.names: [A, B] # dotted names work as well
//! ```
//!
//! Entries that apply to the node are merged in file order (a later value
//! replaces an earlier one). Values map to [`ParamValue`] as rcl does:
//! `true`/`false` → bool, integers → integer, other numbers → double,
//! strings → string, lists of one scalar kind → the matching array (a list
//! mixing integers and doubles is a double array). `null`, an empty list
//! (its type is unknown) and lists of lists are errors.

use std::path::Path;

use serde_yaml::Value;

use super::{ParamError, ParamMap, ParamValue};

/// The node name the CLI uses and the ROS node runs under.
pub const NODE_NAME: &str = "pulsar_nav";

/// Whether a node key of a parameter file (nested namespace keys joined
/// with `/`) addresses node `node`.
///
/// * `node` a fully qualified name (`/ns/name`, as the ROS node passes it):
///   rcl's rule for keys with a leading `/` — tokens split at `/`, `*`
///   matches one token, `**` any number. A key without one (`pulsar_nav:`,
///   as in `launch_params/`) matches that node name in any namespace, so
///   the shipped files also apply under `-r __ns:=/robot1` (rcl would
///   need `/**/pulsar_nav`).
/// * `node` a plain name (the CLI, which has no namespace): `/**`, `name`,
///   `/name`, `/**/name` or any `/ns/name`.
fn applies(key: &str, node: &str) -> bool {
    if node.starts_with('/') {
        if key.starts_with('/') {
            return node_matches(key, node);
        }
        return node_matches(&format!("/**/{key}"), node);
    }
    key == "/**"
        || key == node
        || key.strip_prefix('/') == Some(node)
        || key.strip_prefix("/**/") == Some(node)
        || (key.starts_with('/') && key.rsplit('/').next() == Some(node))
}

/// Whether a parameter-file node pattern matches a fully qualified node
/// name (`*` one token, `**` any number of tokens).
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

/// Deepest nesting a parameter file may have (mappings, lists, flow
/// brackets together). ROS parameter files need about 6; the limit is
/// checked by a linear scan before the YAML is parsed, because parsing and
/// flattening deeper documents costs time quadratic in the depth.
pub const MAX_YAML_DEPTH: usize = 32;

/// The nesting depth of YAML text, by one linear pass: block indentation
/// levels (a `- ` item counts as one more) plus open flow brackets, outside
/// quotes and comments. An over-estimate for odd layouts, never an under-
/// estimate of the real structure's depth.
fn nesting_depth(text: &str) -> usize {
    let mut indents: Vec<usize> = Vec::new();
    let mut flow = 0usize;
    let mut deepest = 0usize;
    let mut quote: Option<char> = None;
    for line in text.lines() {
        let body = line.trim_start_matches(' ');
        let mut indent = line.len() - body.len();
        if quote.is_none() && flow == 0 {
            if body.is_empty() || body.starts_with('#') {
                continue;
            }
            let mut rest = body;
            while let Some(r) = rest
                .strip_prefix("- ")
                .or_else(|| rest.strip_prefix('-').filter(|r| r.is_empty()))
            {
                // `- - x`: each dash opens one more level.
                while indents.last().is_some_and(|&t| t >= indent) {
                    indents.pop();
                }
                indents.push(indent);
                indent += 2;
                rest = r.trim_start_matches(' ');
            }
            while indents.last().is_some_and(|&t| t >= indent) {
                indents.pop();
            }
            indents.push(indent);
        }
        let mut prev = ' ';
        for c in body.chars() {
            match quote {
                Some(q) if c == q => quote = None,
                Some(_) => {}
                None => match c {
                    '"' | '\'' => quote = Some(c),
                    '#' if prev == ' ' || prev == '\t' => break,
                    '{' | '[' => flow += 1,
                    '}' | ']' => flow = flow.saturating_sub(1),
                    _ => {}
                },
            }
            prev = c;
            deepest = deepest.max(indents.len() + flow);
        }
        deepest = deepest.max(indents.len() + flow);
        // A single-quoted scalar does not continue on the next line in a
        // block context often enough to matter; double quotes may.
        if quote == Some('\'') && flow == 0 {
            quote = None;
        }
    }
    deepest
}

fn check_depth(text: &str) -> Result<(), String> {
    let d = nesting_depth(text);
    if d > MAX_YAML_DEPTH {
        return Err(format!(
            "nesting is {d} levels deep, more than the {MAX_YAML_DEPTH} a parameter file may have; \
             a ROS 2 parameter file needs about 6 (node, ros__parameters, dotted groups)"
        ));
    }
    Ok(())
}

/// Parses the VALUE of a command-line `-p NAME:=VALUE` (YAML, typed as in
/// a parameter file; an empty VALUE is the empty string).
pub fn parse_param_value(name: &str, text: &str) -> Result<ParamValue, ParamError> {
    let yerr = |why: String| ParamError::Yaml {
        origin: format!("-p {name}:={text}"),
        why,
    };
    if text.trim().is_empty() {
        return Ok(ParamValue::String(String::new()));
    }
    check_depth(text).map_err(yerr)?;
    let v: Value = serde_yaml::from_str(text).map_err(|e| yerr(format!("not valid YAML: {e}")))?;
    if let Value::Mapping(_) = v {
        return Err(yerr("a mapping is not a parameter value".into()));
    }
    scalar_or_list(name, &v).map_err(yerr)
}

/// Parses parameter-file text for node `node`. `base_dir`: the directory
/// that relative paths in `sources.par_files` and `ephemeris.files` are relative to (the YAML
/// file's directory); `None` leaves them as written.
pub fn parse_params_yaml(
    text: &str,
    node: &str,
    base_dir: Option<&Path>,
) -> Result<ParamMap, ParamError> {
    parse_with_origin(text, node, base_dir, "<parameter text>")
}

/// Reads a parameter file for node `node`; relative `sources.par_files`
/// entries are resolved against the file's directory.
pub fn load_params_file(path: impl AsRef<Path>, node: &str) -> Result<ParamMap, ParamError> {
    let path = path.as_ref();
    let text = std::fs::read_to_string(path).map_err(|e| ParamError::Io {
        path: path.display().to_string(),
        why: e.to_string(),
    })?;
    let dir = path.parent().unwrap_or_else(|| Path::new("."));
    parse_with_origin(&text, node, Some(dir), &path.display().to_string())
}

fn parse_with_origin(
    text: &str,
    node: &str,
    base_dir: Option<&Path>,
    origin: &str,
) -> Result<ParamMap, ParamError> {
    let yerr = |why: String| ParamError::Yaml {
        origin: origin.to_string(),
        why,
    };
    check_depth(text).map_err(yerr)?;
    let doc: Value =
        serde_yaml::from_str(text).map_err(|e| yerr(format!("not valid YAML: {e}")))?;
    let mut out = ParamMap::new();
    let top = match doc {
        Value::Null => return Ok(out),
        Value::Mapping(m) => m,
        _ => {
            return Err(yerr(
                "a ROS 2 parameter file is a mapping `node_name: {ros__parameters: {...}}`".into(),
            ))
        }
    };
    // Node keys (namespace keys may nest: `/ns: {node: {ros__parameters:
    // ...}}`), then wildcards first, then the rest, each in file order.
    let mut entries: Vec<(String, Value)> = Vec::new();
    for (k, v) in top {
        let Value::String(k) = k else {
            return Err(yerr(format!("top-level key {k:?} is not a node name")));
        };
        node_entries(&k, v, &mut entries).map_err(yerr)?;
    }
    entries.sort_by_key(|(k, _)| k != "/**");
    for (key, params) in entries {
        if !applies(&key, node) {
            continue;
        }
        flatten("", &params, &mut out).map_err(|why| yerr(format!("{key}: {why}")))?;
    }
    for key in ["sources.par_files", "ephemeris.files"] {
        if let (Some(dir), Some(ParamValue::StringArray(files))) = (base_dir, out.get_mut(key)) {
            for f in files.iter_mut() {
                if Path::new(f.as_str()).is_relative() {
                    *f = dir.join(f.as_str()).display().to_string();
                }
            }
        }
    }
    Ok(out)
}

/// Collects `(node key, ros__parameters value)` under key `key`.
fn node_entries(key: &str, v: Value, out: &mut Vec<(String, Value)>) -> Result<(), String> {
    let Value::Mapping(m) = v else {
        return Err(format!(
            "{key}: expected `ros__parameters:` under the node name"
        ));
    };
    for (k, v) in m {
        match k.as_str() {
            Some("ros__parameters") => out.push((key.to_string(), v)),
            Some(sub) if !sub.is_empty() && v.is_mapping() => node_entries(
                &format!(
                    "{}/{}",
                    key.trim_end_matches('/'),
                    sub.trim_start_matches('/')
                ),
                v,
                out,
            )?,
            _ => {
                return Err(format!(
                "{key}: found {k:?} where `ros__parameters` (or a nested node name) was expected"
            ))
            }
        }
    }
    Ok(())
}

fn flatten(prefix: &str, v: &Value, out: &mut ParamMap) -> Result<(), String> {
    let Value::Mapping(m) = v else {
        return Err(format!(
            "ros__parameters must be a mapping of names to values, found {}",
            kind(v)
        ));
    };
    for (k, val) in m {
        let name = match k {
            Value::String(s) => s.clone(),
            other => return Err(format!("parameter name {other:?} is not a string")),
        };
        let full = if prefix.is_empty() {
            name
        } else {
            format!("{prefix}.{name}")
        };
        if let Value::Mapping(_) = val {
            flatten(&full, val, out)?;
        } else {
            out.insert(full.clone(), scalar_or_list(&full, val)?);
        }
    }
    Ok(())
}

fn kind(v: &Value) -> &'static str {
    match v {
        Value::Null => "null",
        Value::Bool(_) => "a bool",
        Value::Number(_) => "a number",
        Value::String(_) => "a string",
        Value::Sequence(_) => "a list",
        Value::Mapping(_) => "a mapping",
        Value::Tagged(_) => "a tagged value",
    }
}

fn scalar_or_list(name: &str, v: &Value) -> Result<ParamValue, String> {
    Ok(match v {
        Value::Bool(b) => ParamValue::Bool(*b),
        Value::Number(n) => match n.as_i64() {
            Some(i) => ParamValue::Integer(i),
            None => ParamValue::Double(
                n.as_f64()
                    .ok_or_else(|| format!("{name}: {n} is not a number"))?,
            ),
        },
        Value::String(s) => ParamValue::String(s.clone()),
        Value::Sequence(items) => {
            if items.is_empty() {
                return Err(format!(
                    "{name}: an empty list has no type; leave the parameter out instead"
                ));
            }
            if items.iter().all(|x| matches!(x, Value::Bool(_))) {
                ParamValue::BoolArray(items.iter().filter_map(Value::as_bool).collect())
            } else if items.iter().all(|x| x.as_i64().is_some()) {
                ParamValue::IntegerArray(items.iter().filter_map(Value::as_i64).collect())
            } else if items.iter().all(|x| matches!(x, Value::Number(_))) {
                ParamValue::DoubleArray(items.iter().filter_map(Value::as_f64).collect())
            } else if items.iter().all(|x| matches!(x, Value::String(_))) {
                ParamValue::StringArray(
                    items
                        .iter()
                        .filter_map(|x| x.as_str().map(str::to_string))
                        .collect(),
                )
            } else {
                return Err(format!(
                    "{name}: a list must hold values of one kind (all bools, all numbers or all strings)"
                ));
            }
        }
        other => {
            return Err(format!(
                "{name}: {} is not a parameter value (bool, number, string or a list of them)",
                kind(other)
            ))
        }
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wildcards_nesting_and_node_names() {
        let text = "\
/**:
  ros__parameters:
    frame_id: icrs
    solver:
      window_s: 10
other_node:
  ros__parameters:
    frame_id: wrong
/ns/pulsar_nav:
  ros__parameters:
    solver:
      window_s: 20.5
      method: octet
    sources.names: [A, B]
    sources.period_s: [1, 2.5]
    solver.fault_exclusion: false
";
        let m = parse_params_yaml(text, "pulsar_nav", None).unwrap();
        assert_eq!(m["frame_id"], ParamValue::String("icrs".into()));
        assert_eq!(m["solver.window_s"], ParamValue::Double(20.5));
        assert_eq!(m["solver.method"], ParamValue::String("octet".into()));
        assert_eq!(
            m["sources.names"],
            ParamValue::StringArray(vec!["A".into(), "B".into()])
        );
        assert_eq!(
            m["sources.period_s"],
            ParamValue::DoubleArray(vec![1.0, 2.5])
        );
        assert_eq!(m["solver.fault_exclusion"], ParamValue::Bool(false));
        assert_eq!(m.len(), 6);
        // The wildcard alone for another node.
        let o = parse_params_yaml(text, "x", None).unwrap();
        assert_eq!(o["solver.window_s"], ParamValue::Integer(10));
    }

    #[test]
    fn fully_qualified_names_follow_rcl_patterns_and_nesting() {
        let text = "\
/**:
  ros__parameters:
    solver: {window_s: 5.0, method: window}
/robot1/nav:
  ros__parameters:
    solver.window_s: 7.5
/other:
  ros__parameters:
    solver.degree: 3
/robot1:
  \"*\":
    ros__parameters:
      frame_id: gcrs
";
        let m = parse_params_yaml(text, "/robot1/nav", None).unwrap();
        assert_eq!(m["solver.window_s"], ParamValue::Double(7.5));
        assert_eq!(m["solver.method"], ParamValue::String("window".into()));
        assert_eq!(m["frame_id"], ParamValue::String("gcrs".into()));
        assert!(!m.contains_key("solver.degree"));
        let m = parse_params_yaml(text, "/other", None).unwrap();
        assert_eq!(m["solver.degree"], ParamValue::Integer(3));
        assert!(!m.contains_key("frame_id"));
        assert!(node_matches("/**", "/a/b"));
        assert!(node_matches("/**/b", "/b"));
        assert!(node_matches("/*/b", "/a/b"));
        assert!(!node_matches("/*/b", "/b"));
        assert!(node_matches("pulsar_nav", "/pulsar_nav"));
        // Relative keys: the node name in any namespace.
        let rel = "pulsar_nav:\n  ros__parameters:\n    frame_id: x\n";
        assert_eq!(
            parse_params_yaml(rel, "/robot1/pulsar_nav", None)
                .unwrap()
                .len(),
            1
        );
        assert!(parse_params_yaml(rel, "/robot1/other", None)
            .unwrap()
            .is_empty());
        assert!(!node_matches("/pulsar_nav", "/ns/pulsar_nav"));
    }

    #[test]
    fn command_line_values_are_typed_yaml() {
        let p = |t| parse_param_value("x", t);
        assert_eq!(p("1").unwrap(), ParamValue::Integer(1));
        assert_eq!(p("1.5").unwrap(), ParamValue::Double(1.5));
        assert_eq!(p("true").unwrap(), ParamValue::Bool(true));
        assert_eq!(p("octet").unwrap(), ParamValue::String("octet".into()));
        assert_eq!(
            p("'173.68794581218430678'").unwrap(),
            ParamValue::String("173.68794581218430678".into())
        );
        assert_eq!(
            p("[1, 2.5]").unwrap(),
            ParamValue::DoubleArray(vec![1.0, 2.5])
        );
        assert_eq!(
            p("[a, b]").unwrap(),
            ParamValue::StringArray(vec!["a".into(), "b".into()])
        );
        assert_eq!(p("").unwrap(), ParamValue::String(String::new()));
        for (t, want) in [
            ("[1, a]", "one kind"),
            ("{a: 1}", "mapping"),
            ("[unclosed", "YAML"),
            ("[]", "empty list"),
        ] {
            let e = p(t).unwrap_err().to_string();
            assert!(e.contains(want) && e.contains("-p x:="), "{t}: {e}");
        }
    }

    #[test]
    fn par_files_are_relative_to_the_yaml_directory() {
        let text =
            "pulsar_nav:\n  ros__parameters:\n    sources:\n      par_files: [a.par, /abs/b.par]\n";
        let m = parse_params_yaml(text, "pulsar_nav", Some(Path::new("/cfg"))).unwrap();
        assert_eq!(
            m["sources.par_files"],
            ParamValue::StringArray(vec!["/cfg/a.par".into(), "/abs/b.par".into()])
        );
    }

    #[test]
    fn malformed_files_name_the_problem() {
        for (text, want) in [
            ("a: [", "not valid YAML"),
            ("- 1\n- 2\n", "mapping"),
            ("pulsar_nav:\n  params:\n    a: 1\n", "ros__parameters"),
            ("pulsar_nav:\n  ros__parameters:\n    a: []\n", "empty list"),
            (
                "pulsar_nav:\n  ros__parameters:\n    a: [1, x]\n",
                "one kind",
            ),
            ("pulsar_nav:\n  ros__parameters:\n    a: null\n", "null"),
        ] {
            let e = parse_params_yaml(text, "pulsar_nav", None).unwrap_err();
            assert!(e.to_string().contains(want), "{text:?}: {e}");
        }
        assert!(load_params_file("/nonexistent/x.yaml", "pulsar_nav")
            .unwrap_err()
            .to_string()
            .contains("/nonexistent/x.yaml"));
    }

    #[test]
    fn deep_nesting_is_refused_before_parsing() {
        // Flow style, 40 000 levels: refused at once (4.3 s of parsing before).
        let n = 40_000;
        let text = format!(
            "pulsar_nav:\n  ros__parameters:\n    a: {}1{}\n",
            "[".repeat(n),
            "]".repeat(n)
        );
        let e = parse_params_yaml(&text, NODE_NAME, None)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("nesting is 40003 levels deep, more than the 32"),
            "{e}"
        );
        // Block style, 33 levels of mappings under ros__parameters.
        let mut text = String::from("pulsar_nav:\n  ros__parameters:\n");
        for k in 0..33 {
            text.push_str(&format!("{}g{k}:\n", " ".repeat(4 + 2 * k)));
        }
        text.push_str(&format!("{}x: 1\n", " ".repeat(4 + 2 * 33)));
        let e = parse_params_yaml(&text, NODE_NAME, None)
            .unwrap_err()
            .to_string();
        assert!(e.contains("levels deep, more than the 32"), "{e}");
        // Just within the limit it parses (and flattens to one dotted name).
        let mut text = String::from("pulsar_nav:\n  ros__parameters:\n");
        for k in 0..28 {
            text.push_str(&format!("{}g{k}:\n", " ".repeat(4 + 2 * k)));
        }
        text.push_str(&format!("{}x: [1, 2]\n", " ".repeat(4 + 2 * 28)));
        assert_eq!(nesting_depth(&text), 32);
        let m = parse_params_yaml(&text, NODE_NAME, None).unwrap();
        assert_eq!(m.len(), 1);
        assert!(m.keys().next().unwrap().ends_with("g27.x"));
        // A command-line value too.
        let e = parse_param_value("x", &"[".repeat(100))
            .unwrap_err()
            .to_string();
        assert!(e.contains("more than the 32"), "{e}");
        // Quotes and comments do not count.
        assert_eq!(nesting_depth("a: \"[[[[{{{{\"  # [[[[[\n"), 1);
    }
}
