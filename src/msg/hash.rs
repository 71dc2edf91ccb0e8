//! RIHS01 type hashes (REP-2011): the type description of a message and of
//! every type it references, as canonical JSON, hashed with SHA-256.
//!
//! The JSON is what rosidl (and rosbags' `hash_rihs01`) produce: Python's
//! `json.dumps` layout (`", "` and `": "` separators), keys in the order
//! `type_name, fields` / `name, type` / `type_id, capacity, string_capacity,
//! nested_type_name`, referenced types sorted by name, no defaults, no
//! constants, and an empty message gets the placeholder field
//! `uint8 structure_needs_at_least_one_member`.

use sha2::{Digest, Sha256};

use super::msgdef::{ArrayKind, BaseType, FieldDef, MsgDef};
use super::MsgError;

/// The REP-2011 field type id of a field.
pub fn type_id(f: &FieldDef) -> u8 {
    let base = match &f.base {
        BaseType::Nested(_) => 1,
        BaseType::BoundedString(_) => 21,
        BaseType::Primitive(p) => match p.as_str() {
            "int8" => 2,
            "uint8" => 3,
            "int16" => 4,
            "uint16" => 5,
            "int32" => 6,
            "uint32" => 7,
            "int64" => 8,
            "uint64" => 9,
            "float32" => 10,
            "float64" => 11,
            "char" => 13,
            "bool" => 15,
            "byte" => 16,
            "string" => 17,
            // The parser admits no other primitive.
            _ => 0,
        },
    };
    base + match f.array {
        ArrayKind::Scalar => 0,
        ArrayKind::Fixed(_) => 48,
        ArrayKind::Bounded(_) => 96,
        ArrayKind::Unbounded => 144,
    }
}

fn json_str(out: &mut String, s: &str) {
    out.push('"');
    for c in s.chars() {
        match c {
            '"' => out.push_str("\\\""),
            '\\' => out.push_str("\\\\"),
            c if (c as u32) < 0x20 || (c as u32) > 0x7e => {
                let mut buf = [0u16; 2];
                for u in c.encode_utf16(&mut buf) {
                    out.push_str(&format!("\\u{u:04x}"));
                }
            }
            c => out.push(c),
        }
    }
    out.push('"');
}

fn struct_json(out: &mut String, d: &MsgDef) {
    out.push_str("{\"type_name\": ");
    json_str(out, &d.type_name);
    out.push_str(", \"fields\": [");
    let placeholder;
    let fields: &[FieldDef] = if d.fields.is_empty() {
        placeholder = [FieldDef {
            name: "structure_needs_at_least_one_member".into(),
            base: BaseType::Primitive("uint8".into()),
            array: ArrayKind::Scalar,
            default: None,
        }];
        &placeholder
    } else {
        &d.fields
    };
    for (i, f) in fields.iter().enumerate() {
        if i > 0 {
            out.push_str(", ");
        }
        let capacity = match f.array {
            ArrayKind::Fixed(n) | ArrayKind::Bounded(n) => n,
            _ => 0,
        };
        let string_capacity = match f.base {
            BaseType::BoundedString(n) => n,
            _ => 0,
        };
        let nested = match &f.base {
            BaseType::Nested(n) => n.as_str(),
            _ => "",
        };
        out.push_str("{\"name\": ");
        json_str(out, &f.name);
        out.push_str(&format!(
            ", \"type\": {{\"type_id\": {}, \"capacity\": {capacity}, \"string_capacity\": {string_capacity}, \"nested_type_name\": ",
            type_id(f)
        ));
        json_str(out, nested);
        out.push_str("}}");
    }
    out.push_str("]}");
}

/// The canonical JSON of a type's description, with `lookup` giving the
/// parsed definition of any type name.
pub fn canonical_json(
    type_name: &str,
    lookup: &dyn Fn(&str) -> Result<MsgDef, MsgError>,
) -> Result<String, MsgError> {
    let root = lookup(type_name)?;
    // All types referenced transitively, by name.
    let mut refs: std::collections::BTreeMap<String, MsgDef> = Default::default();
    let mut todo = root.direct_dependencies();
    while let Some(t) = todo.pop() {
        if t == root.type_name || refs.contains_key(&t) {
            continue;
        }
        let d = lookup(&t)?;
        todo.extend(d.direct_dependencies());
        refs.insert(t, d);
    }
    let mut out = String::from("{\"type_description\": ");
    struct_json(&mut out, &root);
    out.push_str(", \"referenced_type_descriptions\": [");
    for (i, d) in refs.values().enumerate() {
        if i > 0 {
            out.push_str(", ");
        }
        struct_json(&mut out, d);
    }
    out.push_str("]}");
    Ok(out)
}

/// `RIHS01_` + lower-case hex SHA-256 of [`canonical_json`].
pub fn rihs01(
    type_name: &str,
    lookup: &dyn Fn(&str) -> Result<MsgDef, MsgError>,
) -> Result<String, MsgError> {
    let json = canonical_json(type_name, lookup)?;
    let digest = Sha256::digest(json.as_bytes());
    let mut s = String::from("RIHS01_");
    for b in digest {
        s.push_str(&format!("{b:02x}"));
    }
    Ok(s)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn json_layout_of_time() {
        let j =
            canonical_json("builtin_interfaces/msg/Time", &|t| super::super::parsed(t)).unwrap();
        assert_eq!(
            j,
            "{\"type_description\": {\"type_name\": \"builtin_interfaces/msg/Time\", \"fields\": [\
             {\"name\": \"sec\", \"type\": {\"type_id\": 6, \"capacity\": 0, \"string_capacity\": 0, \"nested_type_name\": \"\"}}, \
             {\"name\": \"nanosec\", \"type\": {\"type_id\": 7, \"capacity\": 0, \"string_capacity\": 0, \"nested_type_name\": \"\"}}]}, \
             \"referenced_type_descriptions\": []}"
        );
    }

    #[test]
    fn known_standard_hashes() {
        // Values from ROS 2 (Jazzy/Kilted) share/*/msg/*.json; the Python peer
        // check compares all of them against rosbags and the built wheels.
        assert_eq!(
            super::super::type_hash("builtin_interfaces/msg/Time").unwrap(),
            "RIHS01_b106235e25a4c5ed35098aa0a61a3ee9c9b18d197f398b0e4206cea9acf9c197"
        );
        assert_eq!(
            super::super::type_hash("std_msgs/msg/Header").unwrap(),
            "RIHS01_f49fb3ae2cf070f793645ff749683ac6b06203e41c891e17701b1cb597ce6a01"
        );
        // From the ros-geometry-msgs 5.5.1 wheel's share/geometry_msgs/msg/*.json.
        assert_eq!(
            super::super::type_hash("geometry_msgs/msg/TransformStamped").unwrap(),
            "RIHS01_0a241f87d04668d94099cbb5ba11691d5ad32c2f29682e4eb5653424bd275206"
        );
        // rosidl's own value (share/tf2_msgs/msg/TFMessage.json of the colcon
        // build by scripts/peers/build_msgs.sh, Kilted generators).
        assert_eq!(
            super::super::type_hash("tf2_msgs/msg/TFMessage").unwrap(),
            "RIHS01_e369d0f05a23ae52508854b66f6aa0437f3449d652e8cbf22d5abe85d020f087"
        );
        // share/lifecycle_msgs/msg/*.json of both the Kilted (ros-lifecycle-msgs
        // 2.3.0) and the Jazzy (ros-jazzy-lifecycle-msgs 2.0.3) wheels: the
        // two distributions agree.
        for (ty, h) in [
            (
                "State",
                "RIHS01_dd2d02b82f3ebc858e53c431b1e6e91f3ffc71436fc81d0715214ac6ee2107a0",
            ),
            (
                "Transition",
                "RIHS01_c65d7b31ea134cba4f54fc867b817979be799f7452035cd35fac9b7421fb3424",
            ),
            (
                "TransitionDescription",
                "RIHS01_c5f1cd4bb1ad2ba0e3329d4ac7015c52a674a72c1faf7974c37a33f4f6048b28",
            ),
            (
                "TransitionEvent",
                "RIHS01_d5f8873a2f0146498f812d7885c7327ce27e463d36811d8792f35ee38c0d6c38",
            ),
        ] {
            assert_eq!(
                super::super::type_hash(&format!("lifecycle_msgs/msg/{ty}")).unwrap(),
                h,
                "{ty}"
            );
        }
    }
}
