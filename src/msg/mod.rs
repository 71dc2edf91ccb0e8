//! Wire types: Rust mirrors of the `pulsar_nav_msgs` interfaces in `msg/`
//! and of the standard ROS 2 types the crate uses, with their CDR encoding,
//! schema text and RIHS01 type hashes.
//!
//! The `.msg` texts are the single source of truth: they are embedded here
//! with `include_str!` ([`DEFINITIONS`]), the MCAP schema text and the type
//! hash are computed from them, and a test checks field by field (names,
//! order, types) that each Rust struct agrees with its parsed `.msg`.
//!
//! CDR is XCDR1 little endian behind the `00 01 00 00` encapsulation header,
//! produced by serde with the `cdr-encoding` crate (the one RustDDS and
//! ros2-client use). A struct's field order *is* its CDR layout.

pub mod beacon_def;
pub mod beacon_text;
pub mod convert;
pub mod hash;
pub mod legacy;
pub mod msgdef;
pub mod nav;
pub mod std_types;
pub mod view;

#[cfg(test)]
mod reflect;

use serde::de::DeserializeOwned;
use serde::Serialize;
use thiserror::Error;

pub use msgdef::{MsgDef, MsgDefError};
pub use nav::*;
pub use std_types::*;

/// A message type with a ROS 2 name and an embedded `.msg` definition.
pub trait RosMessage: Serialize + DeserializeOwned + Default + Clone {
    /// `pkg/msg/Type`.
    const TYPE_NAME: &'static str;

    /// A value whose sequences hold one element each (used by the schema
    /// agreement test to see the element types).
    fn sample() -> Self {
        Self::default()
    }

    /// Decodes a payload recorded under `schema` (a bag channel's `ros2msg`
    /// schema text; empty: none, taken as this version's layout). Types
    /// whose older layouts pulsar-nav still reads ([`SourceSet`], see
    /// [`legacy`]) tell them apart here; the others ignore `schema`.
    fn from_cdr_with_schema(bytes: &[u8], schema: &str) -> Result<Self, MsgError> {
        let _ = schema;
        from_cdr(bytes)
    }
}

/// Why a message could not be encoded or decoded, or a schema not found.
#[derive(Debug, Error)]
pub enum MsgError {
    /// The type is not one of [`DEFINITIONS`].
    #[error("message type {0:?} is unknown to pulsar-nav (known: pulsar_nav_msgs/msg/*, and the standard types listed in pulsar_nav::msg::DEFINITIONS)")]
    UnknownType(String),
    /// An embedded `.msg` failed to parse (a bug in the shipped definitions).
    #[error("embedded message definition is invalid: {0}")]
    BadDefinition(#[from] MsgDefError),
    /// CDR encoding or decoding failed.
    #[error("CDR {op} of {type_name} failed: {source}; check that the payload really is a {type_name} in XCDR1")]
    Cdr {
        /// `encoding` or `decoding`.
        op: &'static str,
        /// The Rust/ROS type.
        type_name: &'static str,
        /// What the CDR layer said.
        source: cdr_encoding::Error,
    },
    /// The payload is shorter than the 4-byte encapsulation header.
    #[error("CDR payload of {len} bytes is too short for the 4-byte encapsulation header")]
    TooShort {
        /// Payload length.
        len: usize,
    },
    /// The encapsulation is not plain CDR (e.g. XCDR2 or PL_CDR).
    #[error("CDR encapsulation {0:02x} {1:02x} is not supported; only plain CDR (00 00 big endian, 00 01 little endian) is")]
    Encapsulation(u8, u8),
    /// A `SourceSet` does not define a usable null frame.
    #[error("SourceSet: {0}")]
    BadSourceSet(String),
    /// A bag's schema for a type is neither this version's layout nor an
    /// older one pulsar-nav reads.
    #[error("the recorded schema of {type_name} has RIHS01 {hash}, a layout this pulsar-nav does not read (it reads {known}); read the bag with the pulsar-nav version that wrote it")]
    UnknownLayout {
        /// The type.
        type_name: &'static str,
        /// The hash of the recorded schema.
        hash: String,
        /// The hashes this version reads.
        known: String,
    },
    /// A clock reading or coordinate time does not fit its wire form.
    #[error("time out of range for the wire format: {what}")]
    ClockOutOfRange {
        /// What did not fit.
        what: String,
    },
}

macro_rules! defs {
    ($( $name:literal => $file:literal ),* $(,)?) => {
        &[ $( ($name, include_str!($file)) ),* ]
    };
}

/// Every message definition the crate knows: (`pkg/msg/Type`, `.msg` text).
/// Ours come from `msg/msg/` (the colcon package), the standard ones from
/// `src/msg/std_defs/`.
pub static DEFINITIONS: &[(&str, &str)] = defs! {
    "builtin_interfaces/msg/Time" => "std_defs/builtin_interfaces__Time.msg",
    "std_msgs/msg/Header" => "std_defs/std_msgs__Header.msg",
    "geometry_msgs/msg/Point" => "std_defs/geometry_msgs__Point.msg",
    "geometry_msgs/msg/Quaternion" => "std_defs/geometry_msgs__Quaternion.msg",
    "geometry_msgs/msg/Pose" => "std_defs/geometry_msgs__Pose.msg",
    "geometry_msgs/msg/PoseWithCovariance" => "std_defs/geometry_msgs__PoseWithCovariance.msg",
    "geometry_msgs/msg/PoseWithCovarianceStamped" => "std_defs/geometry_msgs__PoseWithCovarianceStamped.msg",
    "geometry_msgs/msg/Vector3" => "std_defs/geometry_msgs__Vector3.msg",
    "geometry_msgs/msg/Twist" => "std_defs/geometry_msgs__Twist.msg",
    "geometry_msgs/msg/TwistWithCovariance" => "std_defs/geometry_msgs__TwistWithCovariance.msg",
    "nav_msgs/msg/Odometry" => "std_defs/nav_msgs__Odometry.msg",
    "diagnostic_msgs/msg/DiagnosticArray" => "std_defs/diagnostic_msgs__DiagnosticArray.msg",
    "diagnostic_msgs/msg/DiagnosticStatus" => "std_defs/diagnostic_msgs__DiagnosticStatus.msg",
    "diagnostic_msgs/msg/KeyValue" => "std_defs/diagnostic_msgs__KeyValue.msg",
    "geometry_msgs/msg/Transform" => "std_defs/geometry_msgs__Transform.msg",
    "geometry_msgs/msg/TransformStamped" => "std_defs/geometry_msgs__TransformStamped.msg",
    "tf2_msgs/msg/TFMessage" => "std_defs/tf2_msgs__TFMessage.msg",
    "lifecycle_msgs/msg/State" => "std_defs/lifecycle_msgs__State.msg",
    "lifecycle_msgs/msg/Transition" => "std_defs/lifecycle_msgs__Transition.msg",
    "lifecycle_msgs/msg/TransitionDescription" => "std_defs/lifecycle_msgs__TransitionDescription.msg",
    "lifecycle_msgs/msg/TransitionEvent" => "std_defs/lifecycle_msgs__TransitionEvent.msg",
    "pulsar_nav_msgs/msg/ClockReading" => "../../msg/msg/ClockReading.msg",
    "pulsar_nav_msgs/msg/CoordinateTime" => "../../msg/msg/CoordinateTime.msg",
    "pulsar_nav_msgs/msg/PulseArrival" => "../../msg/msg/PulseArrival.msg",
    "pulsar_nav_msgs/msg/SourceResidual" => "../../msg/msg/SourceResidual.msg",
    "pulsar_nav_msgs/msg/NavFix" => "../../msg/msg/NavFix.msg",
    "pulsar_nav_msgs/msg/DoubleDouble" => "../../msg/msg/DoubleDouble.msg",
    "pulsar_nav_msgs/msg/BeaconDef" => "../../msg/msg/BeaconDef.msg",
    "pulsar_nav_msgs/msg/SourceDef" => "../../msg/msg/SourceDef.msg",
    "pulsar_nav_msgs/msg/SourceSet" => "../../msg/msg/SourceSet.msg",
    "pulsar_nav_msgs/msg/Truth" => "../../msg/msg/Truth.msg",
};

/// The `.msg` text of a known type.
pub fn definition(type_name: &str) -> Result<&'static str, MsgError> {
    DEFINITIONS
        .iter()
        .find(|(n, _)| *n == type_name)
        .map(|(_, t)| *t)
        .ok_or_else(|| MsgError::UnknownType(type_name.to_string()))
}

/// The parsed definition of a known type.
pub fn parsed(type_name: &str) -> Result<MsgDef, MsgError> {
    Ok(MsgDef::parse(type_name, definition(type_name)?)?)
}

/// The separator line between definitions in a `ros2msg` schema.
pub const SCHEMA_SEPARATOR: &str =
    "================================================================================";

/// The MCAP `ros2msg` schema data of a type, as rosbag2 writes it: the type's
/// `.msg` text, then for each dependency (depth-first, each once) a line of 80
/// `=`, a line `MSG: pkg/msg/Dep` and the dependency's text.
pub fn schema_text(type_name: &str) -> Result<String, MsgError> {
    let mut out = definition(type_name)?.trim_end().to_string();
    out.push('\n');
    let mut seen = vec![type_name.to_string()];
    fn visit(ty: &str, seen: &mut Vec<String>, out: &mut String) -> Result<(), MsgError> {
        for dep in parsed(ty)?.direct_dependencies() {
            if seen.contains(&dep) {
                continue;
            }
            seen.push(dep.clone());
            out.push_str(SCHEMA_SEPARATOR);
            out.push('\n');
            out.push_str("MSG: ");
            out.push_str(&dep);
            out.push('\n');
            out.push_str(definition(&dep)?.trim_end());
            out.push('\n');
            visit(&dep, seen, out)?;
        }
        Ok(())
    }
    visit(type_name, &mut seen, &mut out)?;
    Ok(out)
}

/// The RIHS01 type hash (REP-2011) of a known type, e.g. `RIHS01_5c...`.
pub fn type_hash(type_name: &str) -> Result<String, MsgError> {
    hash::rihs01(type_name, &|t| parsed(t))
}

/// Encodes a message as CDR little endian with its encapsulation header.
pub fn to_cdr<T: RosMessage>(msg: &T) -> Result<Vec<u8>, MsgError> {
    let body = cdr_encoding::to_vec::<T, byteorder::LittleEndian>(msg).map_err(|source| {
        MsgError::Cdr {
            op: "encoding",
            type_name: T::TYPE_NAME,
            source,
        }
    })?;
    let mut out = Vec::with_capacity(body.len() + 4);
    out.extend_from_slice(&[0x00, 0x01, 0x00, 0x00]);
    out.extend_from_slice(&body);
    Ok(out)
}

/// Decodes a CDR payload (big or little endian, with its encapsulation
/// header). Trailing alignment padding is ignored.
pub fn from_cdr<T: RosMessage>(bytes: &[u8]) -> Result<T, MsgError> {
    if bytes.len() < 4 {
        return Err(MsgError::TooShort { len: bytes.len() });
    }
    let body = &bytes[4..];
    let res = match (bytes[0], bytes[1]) {
        (0x00, 0x01) => cdr_encoding::from_bytes::<T, byteorder::LittleEndian>(body),
        (0x00, 0x00) => cdr_encoding::from_bytes::<T, byteorder::BigEndian>(body),
        (a, b) => return Err(MsgError::Encapsulation(a, b)),
    };
    res.map(|(v, _)| v).map_err(|source| MsgError::Cdr {
        op: "decoding",
        type_name: T::TYPE_NAME,
        source,
    })
}

/// serde (de)serialisation of `[f64; N]` for any N as a CDR fixed array
/// (serde's own impls stop at 32 elements).
pub mod big_array {
    use serde::de::{Error, SeqAccess, Visitor};
    use serde::ser::SerializeTuple;
    use serde::{Deserializer, Serializer};

    /// Serialises as a tuple: no length prefix in CDR.
    pub fn serialize<S: Serializer, const N: usize>(a: &[f64; N], s: S) -> Result<S::Ok, S::Error> {
        let mut t = s.serialize_tuple(N)?;
        for x in a {
            t.serialize_element(x)?;
        }
        t.end()
    }

    /// Deserialises exactly N elements.
    pub fn deserialize<'de, D: Deserializer<'de>, const N: usize>(
        d: D,
    ) -> Result<[f64; N], D::Error> {
        struct V<const N: usize>;
        impl<'de, const N: usize> Visitor<'de> for V<N> {
            type Value = [f64; N];
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                write!(f, "an array of {N} float64")
            }
            fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<[f64; N], A::Error> {
                let mut out = [0.0; N];
                for (i, slot) in out.iter_mut().enumerate() {
                    *slot = seq
                        .next_element()?
                        .ok_or_else(|| A::Error::invalid_length(i, &self))?;
                }
                Ok(out)
            }
        }
        d.deserialize_tuple(N, V::<N>)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn all_definitions_parse_and_resolve() {
        for (name, _) in DEFINITIONS {
            let d = parsed(name).unwrap();
            for dep in d.direct_dependencies() {
                definition(&dep).unwrap_or_else(|e| panic!("{name}: {e}"));
            }
            schema_text(name).unwrap();
            assert!(type_hash(name).unwrap().starts_with("RIHS01_"));
        }
    }

    #[test]
    fn schema_text_lists_each_dependency_once_depth_first() {
        let s = schema_text("nav_msgs/msg/Odometry").unwrap();
        let deps: Vec<&str> = s.lines().filter_map(|l| l.strip_prefix("MSG: ")).collect();
        assert_eq!(
            deps,
            [
                "std_msgs/msg/Header",
                "builtin_interfaces/msg/Time",
                "geometry_msgs/msg/PoseWithCovariance",
                "geometry_msgs/msg/Pose",
                "geometry_msgs/msg/Point",
                "geometry_msgs/msg/Quaternion",
                "geometry_msgs/msg/TwistWithCovariance",
                "geometry_msgs/msg/Twist",
                "geometry_msgs/msg/Vector3",
            ]
        );
        assert_eq!(s.lines().filter(|l| *l == SCHEMA_SEPARATOR).count(), 9);
        assert!(s.starts_with("std_msgs/Header header\n"));
    }

    #[test]
    fn cdr_header_and_layout_of_time() {
        let t = Time { sec: 1, nanosec: 2 };
        let b = to_cdr(&t).unwrap();
        assert_eq!(b, [0, 1, 0, 0, 1, 0, 0, 0, 2, 0, 0, 0]);
        assert_eq!(from_cdr::<Time>(&b).unwrap(), t);
        // Big endian decodes too.
        let be = [0, 0, 0, 0, 0, 0, 0, 1, 0, 0, 0, 2];
        assert_eq!(from_cdr::<Time>(&be).unwrap(), t);
        assert!(matches!(
            from_cdr::<Time>(&[0, 7, 0, 0]),
            Err(MsgError::Encapsulation(0, 7))
        ));
        assert!(matches!(
            from_cdr::<Time>(&[0, 1]),
            Err(MsgError::TooShort { len: 2 })
        ));
        assert!(from_cdr::<Time>(&[0, 1, 0, 0, 1]).is_err());
    }
}
