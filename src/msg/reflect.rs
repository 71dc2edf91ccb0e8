//! Test-only serde reflection: reads a struct's field names (in declaration
//! order, from its `Deserialize` impl) and the wire shape of each field (from
//! serialising a sample value), so that a test can hold every Rust struct
//! against its parsed `.msg`, field by field.

use std::fmt;

use serde::de::{self, Deserialize, Visitor};
use serde::ser::{self, Impossible, Serialize};

use super::msgdef::{ArrayKind, BaseType, MsgDef};
use super::RosMessage;

#[derive(Debug)]
pub struct Stop(String);

impl fmt::Display for Stop {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.0)
    }
}
impl std::error::Error for Stop {}
impl de::Error for Stop {
    fn custom<T: fmt::Display>(msg: T) -> Self {
        Stop(msg.to_string())
    }
}
impl ser::Error for Stop {
    fn custom<T: fmt::Display>(msg: T) -> Self {
        Stop(msg.to_string())
    }
}

/// A deserializer that only records what `deserialize_struct` is asked for.
struct NameProbe<'a>(&'a mut Option<(&'static str, &'static [&'static str])>);

impl<'de> de::Deserializer<'de> for NameProbe<'_> {
    type Error = Stop;
    fn deserialize_any<V: Visitor<'de>>(self, _: V) -> Result<V::Value, Stop> {
        Err(Stop("not a struct".into()))
    }
    fn deserialize_struct<V: Visitor<'de>>(
        self,
        name: &'static str,
        fields: &'static [&'static str],
        _: V,
    ) -> Result<V::Value, Stop> {
        *self.0 = Some((name, fields));
        Err(Stop("probed".into()))
    }
    serde::forward_to_deserialize_any! {
        bool i8 i16 i32 i64 i128 u8 u16 u32 u64 u128 f32 f64 char str string
        bytes byte_buf option unit unit_struct newtype_struct seq tuple
        tuple_struct map enum identifier ignored_any
    }
}

/// The Rust struct name and its field names, in order.
pub fn struct_fields<T: for<'de> Deserialize<'de>>() -> (&'static str, &'static [&'static str]) {
    let mut got = None;
    let _ = T::deserialize(NameProbe(&mut got));
    got.expect("type deserializes as a struct")
}

/// Serializer giving the shape of one value: `float64`, `string`, `Header`,
/// `float64[16]`, `KeyValue[]`.
struct Shape;

/// A shape, and for a struct its fields' (name, shape).
type Out = (String, Vec<(&'static str, String)>);

struct SeqShape {
    fixed: Option<usize>,
    first: Option<String>,
}

impl ser::SerializeSeq for SeqShape {
    type Ok = Out;
    type Error = Stop;
    fn serialize_element<T: ?Sized + Serialize>(&mut self, v: &T) -> Result<(), Stop> {
        let s = v.serialize(Shape)?.0;
        match &self.first {
            None => self.first = Some(s),
            Some(f) if *f != s => return Err(Stop(format!("mixed elements {f} / {s}"))),
            _ => {}
        }
        Ok(())
    }
    fn end(self) -> Result<Out, Stop> {
        let e = self.first.unwrap_or_else(|| "?".into());
        let s = match self.fixed {
            Some(n) => format!("{e}[{n}]"),
            None => format!("{e}[]"),
        };
        Ok((s, Vec::new()))
    }
}

impl ser::SerializeTuple for SeqShape {
    type Ok = Out;
    type Error = Stop;
    fn serialize_element<T: ?Sized + Serialize>(&mut self, v: &T) -> Result<(), Stop> {
        ser::SerializeSeq::serialize_element(self, v)
    }
    fn end(self) -> Result<Out, Stop> {
        ser::SerializeSeq::end(self)
    }
}

struct StructShape(&'static str, Vec<(&'static str, String)>);

impl ser::SerializeStruct for StructShape {
    type Ok = Out;
    type Error = Stop;
    fn serialize_field<T: ?Sized + Serialize>(
        &mut self,
        k: &'static str,
        v: &T,
    ) -> Result<(), Stop> {
        self.1.push((k, v.serialize(Shape)?.0));
        Ok(())
    }
    fn end(self) -> Result<Out, Stop> {
        Ok((self.0.to_string(), self.1))
    }
}

macro_rules! prim {
    ($($f:ident : $t:ty => $n:literal),*) => {
        $(fn $f(self, _: $t) -> Result<Out, Stop> { Ok(($n.into(), Vec::new())) })*
    };
}

impl ser::Serializer for Shape {
    type Ok = Out;
    type Error = Stop;
    type SerializeSeq = SeqShape;
    type SerializeTuple = SeqShape;
    type SerializeTupleStruct = Impossible<Out, Stop>;
    type SerializeTupleVariant = Impossible<Out, Stop>;
    type SerializeMap = Impossible<Out, Stop>;
    type SerializeStruct = StructShape;
    type SerializeStructVariant = Impossible<Out, Stop>;

    prim!(serialize_bool: bool => "bool", serialize_i8: i8 => "int8", serialize_i16: i16 => "int16",
          serialize_i32: i32 => "int32", serialize_i64: i64 => "int64", serialize_u8: u8 => "uint8",
          serialize_u16: u16 => "uint16", serialize_u32: u32 => "uint32", serialize_u64: u64 => "uint64",
          serialize_f32: f32 => "float32", serialize_f64: f64 => "float64", serialize_char: char => "char",
          serialize_str: &str => "string", serialize_bytes: &[u8] => "uint8[]");

    fn serialize_none(self) -> Result<Out, Stop> {
        Err(Stop("Option is not a ROS type".into()))
    }
    fn serialize_some<T: ?Sized + Serialize>(self, _: &T) -> Result<Out, Stop> {
        Err(Stop("Option is not a ROS type".into()))
    }
    fn serialize_unit(self) -> Result<Out, Stop> {
        Err(Stop("unit".into()))
    }
    fn serialize_unit_struct(self, n: &'static str) -> Result<Out, Stop> {
        Err(Stop(format!("unit struct {n}")))
    }
    fn serialize_unit_variant(self, n: &'static str, _: u32, _: &'static str) -> Result<Out, Stop> {
        Err(Stop(format!("enum {n}")))
    }
    fn serialize_newtype_struct<T: ?Sized + Serialize>(
        self,
        n: &'static str,
        _: &T,
    ) -> Result<Out, Stop> {
        Err(Stop(format!("newtype {n}")))
    }
    fn serialize_newtype_variant<T: ?Sized + Serialize>(
        self,
        n: &'static str,
        _: u32,
        _: &'static str,
        _: &T,
    ) -> Result<Out, Stop> {
        Err(Stop(format!("enum {n}")))
    }
    fn serialize_seq(self, _: Option<usize>) -> Result<SeqShape, Stop> {
        Ok(SeqShape {
            fixed: None,
            first: None,
        })
    }
    fn serialize_tuple(self, len: usize) -> Result<SeqShape, Stop> {
        Ok(SeqShape {
            fixed: Some(len),
            first: None,
        })
    }
    fn serialize_tuple_struct(
        self,
        n: &'static str,
        _: usize,
    ) -> Result<Self::SerializeTupleStruct, Stop> {
        Err(Stop(format!("tuple struct {n}")))
    }
    fn serialize_tuple_variant(
        self,
        n: &'static str,
        _: u32,
        _: &'static str,
        _: usize,
    ) -> Result<Self::SerializeTupleVariant, Stop> {
        Err(Stop(format!("enum {n}")))
    }
    fn serialize_map(self, _: Option<usize>) -> Result<Self::SerializeMap, Stop> {
        Err(Stop("map".into()))
    }
    fn serialize_struct(self, n: &'static str, _: usize) -> Result<StructShape, Stop> {
        Ok(StructShape(n, Vec::new()))
    }
    fn serialize_struct_variant(
        self,
        n: &'static str,
        _: u32,
        _: &'static str,
        _: usize,
    ) -> Result<Self::SerializeStructVariant, Stop> {
        Err(Stop(format!("enum {n}")))
    }
}

/// The (name, shape) of each serialised field of `v`, in wire order.
pub fn field_shapes<T: Serialize>(v: &T) -> Result<Vec<(&'static str, String)>, Stop> {
    Ok(v.serialize(Shape)?.1)
}

/// The shape the `.msg` field implies, in the notation of [`Shape`].
pub fn expected_shape(f: &super::msgdef::FieldDef) -> String {
    let base = match &f.base {
        BaseType::Primitive(p) => match p.as_str() {
            "byte" | "char" => "uint8".to_string(),
            other => other.to_string(),
        },
        BaseType::BoundedString(_) => "string".into(),
        BaseType::Nested(n) => n.rsplit('/').next().unwrap_or(n).to_string(),
    };
    match f.array {
        ArrayKind::Scalar => base,
        ArrayKind::Fixed(n) => format!("{base}[{n}]"),
        ArrayKind::Bounded(_) | ArrayKind::Unbounded => format!("{base}[]"),
    }
}

/// Checks a Rust type against its `.msg`, returning every disagreement.
pub fn check<T: RosMessage>() -> Vec<String> {
    let mut errs = Vec::new();
    let def: MsgDef = match super::parsed(T::TYPE_NAME) {
        Ok(d) => d,
        Err(e) => return vec![e.to_string()],
    };
    let (rust_name, names) = struct_fields::<T>();
    let short = T::TYPE_NAME.rsplit('/').next().unwrap_or_default();
    if rust_name != short {
        errs.push(format!(
            "{}: Rust struct is named {rust_name}",
            T::TYPE_NAME
        ));
    }
    let msg_names: Vec<&str> = def.fields.iter().map(|f| f.name.as_str()).collect();
    if names != msg_names.as_slice() {
        errs.push(format!(
            "{}: field names/order differ: Rust {names:?} vs .msg {msg_names:?}",
            T::TYPE_NAME
        ));
    }
    match field_shapes(&T::sample()) {
        Ok(shapes) => {
            let got: Vec<String> = shapes.iter().map(|(n, s)| format!("{s} {n}")).collect();
            let want: Vec<String> = def
                .fields
                .iter()
                .map(|f| format!("{} {}", expected_shape(f), f.name))
                .collect();
            if got != want {
                errs.push(format!(
                    "{}: field types differ:\n  Rust: {got:?}\n  .msg: {want:?}",
                    T::TYPE_NAME
                ));
            }
        }
        Err(e) => errs.push(format!("{}: {e}", T::TYPE_NAME)),
    }
    errs
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::msg::*;

    #[test]
    fn every_rust_struct_matches_its_msg() {
        let mut errs = Vec::new();
        macro_rules! all {
            ($($t:ty),*) => { $( errs.extend(check::<$t>()); )* };
        }
        all!(
            Time,
            Header,
            Point,
            Quaternion,
            Pose,
            PoseWithCovariance,
            PoseWithCovarianceStamped,
            Vector3,
            Twist,
            TwistWithCovariance,
            Odometry,
            DiagnosticArray,
            DiagnosticStatus,
            KeyValue,
            Transform,
            TransformStamped,
            TFMessage,
            lifecycle_msgs::State,
            lifecycle_msgs::Transition,
            lifecycle_msgs::TransitionDescription,
            lifecycle_msgs::TransitionEvent,
            ClockReading,
            CoordinateTime,
            PulseArrival,
            SourceResidual,
            NavFix,
            DoubleDouble,
            BeaconDef,
            SourceDef,
            SourceSet,
            Truth
        );
        assert!(errs.is_empty(), "{}", errs.join("\n"));
        // Every definition has a Rust type checked above.
        assert_eq!(DEFINITIONS.len(), 31);
    }

    #[test]
    fn the_check_catches_drift() {
        #[derive(Clone, Default, serde::Serialize, serde::Deserialize)]
        struct Time {
            nanosec: u32,
            sec: i32,
        }
        impl RosMessage for Time {
            const TYPE_NAME: &'static str = "builtin_interfaces/msg/Time";
        }
        let e = check::<Time>();
        assert_eq!(e.len(), 2, "{e:?}");

        #[derive(Clone, Default, serde::Serialize, serde::Deserialize)]
        struct Header {
            stamp: crate::msg::Time,
            frame_id: Vec<String>,
        }
        impl RosMessage for Header {
            const TYPE_NAME: &'static str = "std_msgs/msg/Header";
            fn sample() -> Self {
                Header {
                    frame_id: vec![String::new()],
                    ..Default::default()
                }
            }
        }
        let e = check::<Header>();
        assert_eq!(e.len(), 1, "{e:?}");
        assert!(e[0].contains("string[] frame_id"), "{e:?}");
    }
}
