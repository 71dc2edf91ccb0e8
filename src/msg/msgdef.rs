//! A small parser for ROS 2 `.msg` text: fields (type, name, array kind,
//! default) and constants. Enough for the schema checks and the RIHS01 hash;
//! not a full rosidl front end (no `wstring`, no bounded-string constants).

use thiserror::Error;

/// Why a `.msg` text could not be parsed.
#[derive(Debug, Error, PartialEq)]
pub enum MsgDefError {
    /// A line is neither a field, a constant, a comment nor empty.
    #[error("{type_name}.msg line {line}: {why}: {text:?}")]
    BadLine {
        /// The message type being parsed (`pkg/msg/Type`).
        type_name: String,
        /// 1-based line number.
        line: usize,
        /// The offending line.
        text: String,
        /// What is wrong with it.
        why: &'static str,
    },
    /// A type name without a package, like `Foo` not inside a package.
    #[error("type name {0:?} must look like pkg/msg/Type or pkg/Type")]
    BadTypeName(String),
}

/// The element type of a field.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum BaseType {
    /// `bool`, `byte`, `char`, `int8` … `uint64`, `float32`, `float64`,
    /// `string`.
    Primitive(String),
    /// `string<=N`.
    BoundedString(u64),
    /// Another message type, fully qualified `pkg/msg/Type`.
    Nested(String),
}

/// Scalar, fixed array, bounded or unbounded sequence.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ArrayKind {
    /// Not an array.
    Scalar,
    /// `T[N]`.
    Fixed(u64),
    /// `T[<=N]`.
    Bounded(u64),
    /// `T[]`.
    Unbounded,
}

/// One field of a message.
#[derive(Clone, Debug, PartialEq)]
pub struct FieldDef {
    /// Field name.
    pub name: String,
    /// Element type.
    pub base: BaseType,
    /// Array kind.
    pub array: ArrayKind,
    /// Default value text, if any (not part of the type hash).
    pub default: Option<String>,
}

/// One constant of a message.
#[derive(Clone, Debug, PartialEq)]
pub struct ConstantDef {
    /// Primitive type name.
    pub type_name: String,
    /// Constant name.
    pub name: String,
    /// Value text.
    pub value: String,
}

/// A parsed message definition.
#[derive(Clone, Debug, PartialEq)]
pub struct MsgDef {
    /// `pkg/msg/Type`.
    pub type_name: String,
    /// Fields in declaration (= CDR) order.
    pub fields: Vec<FieldDef>,
    /// Constants.
    pub constants: Vec<ConstantDef>,
}

const PRIMITIVES: &[&str] = &[
    "bool", "byte", "char", "int8", "uint8", "int16", "uint16", "int32", "uint32", "int64",
    "uint64", "float32", "float64", "string",
];

/// Splits `pkg/msg/Type` into (`pkg`, `Type`).
pub fn split_type_name(full: &str) -> Result<(&str, &str), MsgDefError> {
    let parts: Vec<&str> = full.split('/').collect();
    match parts.as_slice() {
        [pkg, "msg", ty] | [pkg, ty] if !pkg.is_empty() && !ty.is_empty() => Ok((pkg, ty)),
        _ => Err(MsgDefError::BadTypeName(full.to_string())),
    }
}

impl FieldDef {
    /// The type as `.msg` would write it with a fully qualified nested name,
    /// e.g. `float64[16]`, `std_msgs/msg/Header`, `pkg/msg/Dep[]`.
    pub fn type_text(&self) -> String {
        let base = match &self.base {
            BaseType::Primitive(p) => p.clone(),
            BaseType::BoundedString(n) => format!("string<={n}"),
            BaseType::Nested(n) => n.clone(),
        };
        match self.array {
            ArrayKind::Scalar => base,
            ArrayKind::Fixed(n) => format!("{base}[{n}]"),
            ArrayKind::Bounded(n) => format!("{base}[<={n}]"),
            ArrayKind::Unbounded => format!("{base}[]"),
        }
    }
}

impl MsgDef {
    /// Parses the `.msg` text of the type `type_name` (`pkg/msg/Type`).
    /// Unqualified nested types are resolved to the same package.
    pub fn parse(type_name: &str, text: &str) -> Result<MsgDef, MsgDefError> {
        let (pkg, _) = split_type_name(type_name)?;
        let full_name = qualify(type_name, pkg)?;
        let mut fields = Vec::new();
        let mut constants = Vec::new();
        for (i, raw) in text.lines().enumerate() {
            let bad = |why| MsgDefError::BadLine {
                type_name: full_name.clone(),
                line: i + 1,
                text: raw.to_string(),
                why,
            };
            let trimmed = raw.trim();
            if trimmed.is_empty() || trimmed.starts_with('#') {
                continue;
            }
            let (ty, rest) = match trimmed.split_once(char::is_whitespace) {
                Some((t, r)) => (t, r.trim_start()),
                None => return Err(bad("expected `type name`")),
            };
            let is_string = ty.starts_with("string");
            // A constant: NAME=VALUE (string constants keep '#').
            if let Some((name, value)) = rest.split_once('=') {
                let name = name.trim();
                if !name.is_empty()
                    && name.bytes().all(|b| b.is_ascii_alphanumeric() || b == b'_')
                    && !rest.trim_start().starts_with('[')
                {
                    let value = if is_string {
                        value.trim()
                    } else {
                        strip_comment(value).trim()
                    };
                    if !PRIMITIVES.contains(&ty) {
                        return Err(bad("constants must have a primitive type"));
                    }
                    if !name.bytes().all(|b| !b.is_ascii_lowercase()) {
                        return Err(bad("constant names must be upper case"));
                    }
                    constants.push(ConstantDef {
                        type_name: ty.to_string(),
                        name: name.to_string(),
                        value: value.to_string(),
                    });
                    continue;
                }
            }
            let rest = if is_string { rest } else { strip_comment(rest) };
            let (name, default) = match rest.trim().split_once(char::is_whitespace) {
                Some((n, d)) => (n, Some(d.trim().to_string())),
                None => (rest.trim(), None),
            };
            if name.is_empty()
                || !name.bytes().all(|b| b.is_ascii_alphanumeric() || b == b'_')
                || name.as_bytes()[0].is_ascii_digit()
            {
                return Err(bad("bad field name"));
            }
            let (base_text, array) = parse_array(ty).ok_or_else(|| bad("bad array suffix"))?;
            let base = if let Some(n) = base_text.strip_prefix("string<=") {
                BaseType::BoundedString(n.parse().map_err(|_| bad("bad string bound"))?)
            } else if PRIMITIVES.contains(&base_text) {
                BaseType::Primitive(base_text.to_string())
            } else if base_text
                .bytes()
                .all(|b| b.is_ascii_alphanumeric() || b == b'_' || b == b'/')
                && base_text.as_bytes()[0].is_ascii_alphabetic()
            {
                BaseType::Nested(qualify(base_text, pkg).map_err(|_| bad("bad type name"))?)
            } else {
                return Err(bad("unknown field type"));
            };
            fields.push(FieldDef {
                name: name.to_string(),
                base,
                array,
                default,
            });
        }
        Ok(MsgDef {
            type_name: full_name,
            fields,
            constants,
        })
    }

    /// The fully qualified nested types this one uses directly, in field
    /// order, each once.
    pub fn direct_dependencies(&self) -> Vec<String> {
        let mut out: Vec<String> = Vec::new();
        for f in &self.fields {
            if let BaseType::Nested(n) = &f.base {
                if !out.contains(n) {
                    out.push(n.clone());
                }
            }
        }
        out
    }
}

fn strip_comment(s: &str) -> &str {
    match s.find('#') {
        Some(i) => &s[..i],
        None => s,
    }
}

/// `pkg/Type`, `pkg/msg/Type` or `Type` (same package) → `pkg/msg/Type`.
fn qualify(name: &str, pkg: &str) -> Result<String, MsgDefError> {
    let parts: Vec<&str> = name.split('/').collect();
    match parts.as_slice() {
        [ty] if !ty.is_empty() => Ok(format!("{pkg}/msg/{ty}")),
        [p, ty] if !p.is_empty() && !ty.is_empty() => Ok(format!("{p}/msg/{ty}")),
        [p, "msg", ty] if !p.is_empty() && !ty.is_empty() => Ok(name.to_string()),
        _ => Err(MsgDefError::BadTypeName(name.to_string())),
    }
}

fn parse_array(ty: &str) -> Option<(&str, ArrayKind)> {
    let Some(open) = ty.find('[') else {
        return Some((ty, ArrayKind::Scalar));
    };
    let inner = ty[open + 1..].strip_suffix(']')?;
    let base = &ty[..open];
    let kind = if inner.is_empty() {
        ArrayKind::Unbounded
    } else if let Some(n) = inner.strip_prefix("<=") {
        ArrayKind::Bounded(n.parse().ok()?)
    } else {
        ArrayKind::Fixed(inner.parse().ok()?)
    };
    Some((base, kind))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_fields_constants_arrays_defaults() {
        let text = "# comment\nbyte OK=0\nuint8 BIG = 2 # two\n\nstd_msgs/Header header\n\
                    float64[36] covariance # c\nPoint[] pts\nstring<=5 s\nint32[<=3] b\nfloat64 w 1\n\
                    string TXT=a#b\n";
        let d = MsgDef::parse("geometry_msgs/msg/X", text).unwrap();
        assert_eq!(d.type_name, "geometry_msgs/msg/X");
        assert_eq!(d.constants.len(), 3);
        assert_eq!(d.constants[1].value, "2");
        assert_eq!(d.constants[2].value, "a#b");
        let types: Vec<String> = d.fields.iter().map(|f| f.type_text()).collect();
        assert_eq!(
            types,
            [
                "std_msgs/msg/Header",
                "float64[36]",
                "geometry_msgs/msg/Point[]",
                "string<=5",
                "int32[<=3]",
                "float64"
            ]
        );
        assert_eq!(d.fields[5].default.as_deref(), Some("1"));
        assert_eq!(
            d.direct_dependencies(),
            ["std_msgs/msg/Header", "geometry_msgs/msg/Point"]
        );
    }

    #[test]
    fn rejects_garbage() {
        assert!(MsgDef::parse("p/msg/T", "float64").is_err());
        assert!(MsgDef::parse("p/msg/T", "float64[x] a").is_err());
        assert!(MsgDef::parse("p/msg/T", "flo-at b").is_err());
        assert!(MsgDef::parse("nopkg", "int32 a").is_err());
    }
}
