//! Old wire layouts that pulsar-nav still reads.
//!
//! `SourceSet` v1 (every bag recorded before beacons got their own message
//! fields): its `SourceDef` had no `kind` and no `beacon`, and a beacon rode
//! in it as text ([`super::beacon_text`]). A bag channel says which layout
//! its payloads have through its `ros2msg` schema text: [`source_set_layout`]
//! hashes that text (RIHS01, so comments and spacing do not matter) and
//! compares it with this version's and v1's. A v1 payload is decoded with
//! the v1 structs and upgraded ([`upgrade_v1`]) to the current
//! [`SourceSet`], so everything downstream sees one type.

use std::collections::BTreeMap;
use std::sync::OnceLock;

use serde::{Deserialize, Serialize};

use super::beacon_def::beacon_def;
use super::beacon_text::{is_beacon_text, parse_beacon_text};
use super::msgdef::MsgDef;
use super::{
    from_cdr, hash, parsed, schema_text, CoordinateTime, Header, MsgError, RosMessage, SourceDef,
    SourceSet, SCHEMA_SEPARATOR,
};

/// The v1 definitions, as they were in `msg/msg/` (`pkg/msg/Type`, text).
pub static V1_DEFINITIONS: &[(&str, &str)] = &[
    (
        "pulsar_nav_msgs/msg/SourceDef",
        include_str!("legacy/SourceDef_v1.msg"),
    ),
    (
        "pulsar_nav_msgs/msg/SourceSet",
        include_str!("legacy/SourceSet_v1.msg"),
    ),
];

/// `SourceDef` v1.
#[allow(missing_docs)]
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct SourceDefV1 {
    pub name: String,
    pub f0_hz_text: String,
    pub f0_hz: f64,
    pub f1_hz_per_s: f64,
    pub direction_icrs: [f64; 3],
    pub pepoch: CoordinateTime,
    pub pepoch_mjd: String,
}

/// `SourceSet` v1.
#[allow(missing_docs)]
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct SourceSetV1 {
    pub header: Header,
    pub clock_epoch_mjd: String,
    pub clock_timescale: String,
    pub time_origin_mjd: String,
    pub time_scale: String,
    pub propagation_model: String,
    pub sources: Vec<SourceDefV1>,
}

// A RosMessage only so that it goes through `from_cdr`; never written.
impl RosMessage for SourceSetV1 {
    const TYPE_NAME: &'static str = "pulsar_nav_msgs/msg/SourceSet";
}

/// Which layout a `SourceSet` payload has.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SourceSetLayout {
    /// This version's (`msg/msg/SourceSet.msg`).
    Current,
    /// v1: no `kind`/`beacon` in `SourceDef`, beacons as text.
    V1,
}

fn v1_parsed(type_name: &str) -> Result<MsgDef, MsgError> {
    match V1_DEFINITIONS.iter().find(|(n, _)| *n == type_name) {
        Some((n, t)) => Ok(MsgDef::parse(n, t)?),
        None => parsed(type_name),
    }
}

/// The RIHS01 hash of `SourceSet` v1.
pub fn v1_type_hash() -> Result<String, MsgError> {
    hash::rihs01(SourceSet::TYPE_NAME, &v1_parsed)
}

/// The RIHS01 hash of the type a `ros2msg` schema text (root first, then
/// `MSG: pkg/msg/Dep` sections) defines as `type_name`; types the text
/// does not define are taken from this version's definitions.
pub fn schema_text_hash(type_name: &str, text: &str) -> Result<String, MsgError> {
    let mut defs: BTreeMap<String, MsgDef> = BTreeMap::new();
    let mut name = type_name.to_string();
    let mut body = String::new();
    let mut flush = |name: &str, body: &str| -> Result<(), MsgError> {
        let d = MsgDef::parse(name, body)?;
        defs.insert(d.type_name.clone(), d);
        Ok(())
    };
    let mut lines = text.lines().peekable();
    while let Some(line) = lines.next() {
        if line.trim() == SCHEMA_SEPARATOR {
            flush(&name, &body)?;
            body.clear();
            if let Some(next) = lines.peek() {
                if let Some(n) = next.trim().strip_prefix("MSG: ") {
                    name = n.trim().to_string();
                    lines.next();
                }
            }
            continue;
        }
        body.push_str(line);
        body.push('\n');
    }
    flush(&name, &body)?;
    let root = defs
        .get(type_name)
        .map(|d| d.type_name.clone())
        .unwrap_or_else(|| type_name.to_string());
    hash::rihs01(&root, &|t| match defs.get(t) {
        Some(d) => Ok(d.clone()),
        None => parsed(t),
    })
}

/// The layout of `SourceSet` payloads recorded under `schema_text` (empty:
/// the channel has no schema, taken as this version's); an error for a
/// layout this pulsar-nav does not know.
pub fn source_set_layout(schema: &str) -> Result<SourceSetLayout, MsgError> {
    static CURRENT: OnceLock<(String, String)> = OnceLock::new();
    if schema.trim().is_empty() {
        return Ok(SourceSetLayout::Current);
    }
    let (text, current) = match CURRENT.get() {
        Some(c) => c,
        None => {
            let c = (
                schema_text(SourceSet::TYPE_NAME)?,
                super::type_hash(SourceSet::TYPE_NAME)?,
            );
            CURRENT.get_or_init(|| c)
        }
    };
    if schema == text {
        return Ok(SourceSetLayout::Current);
    }
    let got = schema_text_hash(SourceSet::TYPE_NAME, schema)?;
    if got == *current {
        return Ok(SourceSetLayout::Current);
    }
    let v1 = v1_type_hash()?;
    if got == v1 {
        return Ok(SourceSetLayout::V1);
    }
    Err(MsgError::UnknownLayout {
        type_name: SourceSet::TYPE_NAME,
        hash: got,
        known: format!("{current} (this version), {v1} (v1, beacons as text)"),
    })
}

/// The current `SourceSet` of a v1 one: pulsars as they were, beacons'
/// text parsed into `BeaconDef`s (an error names the source and what is
/// wrong with its text).
pub fn upgrade_v1(v1: SourceSetV1) -> Result<SourceSet, MsgError> {
    let sources = v1
        .sources
        .into_iter()
        .enumerate()
        .map(|(k, d)| {
            if !is_beacon_text(&d.pepoch_mjd) {
                return Ok(SourceDef {
                    name: d.name,
                    kind: SourceDef::KIND_PULSAR,
                    f0_hz_text: d.f0_hz_text,
                    f0_hz: d.f0_hz,
                    f1_hz_per_s: d.f1_hz_per_s,
                    direction_icrs: d.direction_icrs,
                    pepoch: d.pepoch,
                    pepoch_mjd: d.pepoch_mjd,
                    beacon: Vec::new(),
                });
            }
            let parts = parse_beacon_text(&d.pepoch_mjd).map_err(|e| {
                MsgError::BadSourceSet(format!("source #{k} ({:?}), v1 beacon text: {e}", d.name))
            })?;
            Ok(SourceDef {
                name: d.name,
                kind: SourceDef::KIND_BEACON,
                f0_hz_text: String::new(),
                f0_hz: d.f0_hz,
                f1_hz_per_s: d.f1_hz_per_s,
                direction_icrs: d.direction_icrs,
                pepoch: d.pepoch,
                pepoch_mjd: String::new(),
                beacon: vec![beacon_def(&parts)],
            })
        })
        .collect::<Result<Vec<_>, MsgError>>()?;
    Ok(SourceSet {
        header: v1.header,
        clock_epoch_mjd: v1.clock_epoch_mjd,
        clock_timescale: v1.clock_timescale,
        time_origin_mjd: v1.time_origin_mjd,
        time_scale: v1.time_scale,
        propagation_model: v1.propagation_model,
        sources,
    })
}

/// A `SourceSet` payload recorded under `schema` (a bag channel's schema
/// text), in either layout, as the current type.
pub fn source_set_from_cdr(bytes: &[u8], schema: &str) -> Result<SourceSet, MsgError> {
    match source_set_layout(schema)? {
        SourceSetLayout::Current => from_cdr(bytes),
        SourceSetLayout::V1 => upgrade_v1(from_cdr::<SourceSetV1>(bytes)?),
    }
}

/// The `ros2msg` schema text a v1 bag's `SourceSet` channel carries.
pub fn v1_schema_text() -> String {
    let def = |n: &str| {
        V1_DEFINITIONS
            .iter()
            .find(|(m, _)| *m == n)
            .map(|(_, t)| t.trim_end().to_string())
            .unwrap_or_default()
    };
    let mut out = def("pulsar_nav_msgs/msg/SourceSet");
    for (dep, text) in [
        ("std_msgs/msg/Header", None),
        ("builtin_interfaces/msg/Time", None),
        (
            "pulsar_nav_msgs/msg/SourceDef",
            Some(def("pulsar_nav_msgs/msg/SourceDef")),
        ),
        ("pulsar_nav_msgs/msg/CoordinateTime", None),
    ] {
        let text = text.unwrap_or_else(|| {
            super::definition(dep)
                .map(|t| t.trim_end().to_string())
                .unwrap_or_default()
        });
        out.push_str(&format!("\n{SCHEMA_SEPARATOR}\nMSG: {dep}\n{text}"));
    }
    out.push('\n');
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::msg::{to_cdr, type_hash};

    #[test]
    fn layouts_are_told_apart_by_the_schema_hash() {
        let current = schema_text(SourceSet::TYPE_NAME).unwrap();
        assert_eq!(
            source_set_layout(&current).unwrap(),
            SourceSetLayout::Current
        );
        assert_eq!(source_set_layout("").unwrap(), SourceSetLayout::Current);
        // The same text with other comments and spacing: the same type.
        let recommented = current.replace("# ", "#  ").replace("\n\n", "\n\n\n");
        assert_ne!(recommented, current);
        assert_eq!(
            source_set_layout(&recommented).unwrap(),
            SourceSetLayout::Current
        );
        assert_eq!(
            schema_text_hash(SourceSet::TYPE_NAME, &current).unwrap(),
            type_hash(SourceSet::TYPE_NAME).unwrap()
        );
        let v1 = v1_schema_text();
        assert_eq!(source_set_layout(&v1).unwrap(), SourceSetLayout::V1);
        // The v1 hash, as the committed bags before beacon fields carried it
        // in their channel metadata (topic_type_hash).
        assert_eq!(
            v1_type_hash().unwrap(),
            "RIHS01_5191a0825f8abf8a7bce9996d9caaa3a6834fcb1f9363915aeb211330db74a41"
        );
        // Anything else is refused, with both known hashes in the message.
        let other = v1.replace("string pepoch_mjd", "string pepoch_text");
        let e = source_set_layout(&other).unwrap_err().to_string();
        assert!(e.contains("v1") && e.contains("RIHS01_"), "{e}");
    }

    #[test]
    fn a_v1_payload_upgrades_pulsars_and_beacon_text() {
        let pulsar = SourceDefV1 {
            name: "J0437-4715".into(),
            f0_hz_text: "173.6879458121843067861936".into(),
            f0_hz: 173.687_945_812_184_3,
            direction_icrs: [0.6, 0.0, 0.8],
            ..Default::default()
        };
        let text = "beacon/1 earth-site ecef_m=1,2.5,-3 period_s=0.001 clock_epoch_s=0,0 offset_s=1.5,1e-17 rate=0 delays=none";
        let beacon = SourceDefV1 {
            name: "GS".into(),
            f0_hz_text: "beacon".into(),
            f0_hz: 1000.0,
            direction_icrs: [0.0, 0.0, 1.0],
            pepoch_mjd: text.into(),
            ..Default::default()
        };
        let v1 = SourceSetV1 {
            time_origin_mjd: "60800".into(),
            sources: vec![pulsar.clone(), beacon],
            ..Default::default()
        };
        let bytes = to_cdr(&v1).unwrap();
        let set = source_set_from_cdr(&bytes, &v1_schema_text()).unwrap();
        assert_eq!(set.time_origin_mjd, "60800");
        let p = &set.sources[0];
        assert_eq!(
            (p.kind, p.f0_hz_text.as_str(), p.beacon.len()),
            (SourceDef::KIND_PULSAR, pulsar.f0_hz_text.as_str(), 0)
        );
        let b = &set.sources[1];
        assert_eq!(
            (b.kind, b.f0_hz_text.as_str()),
            (SourceDef::KIND_BEACON, "")
        );
        let d = &b.beacon[0];
        assert_eq!(d.worldline, crate::msg::BeaconDef::WORLDLINE_EARTH_SITE);
        assert_eq!(d.site_ecef_m, [1.0, 2.5, -3.0]);
        assert_eq!((d.clock_offset_s.hi, d.clock_offset_s.lo), (1.5, 1e-17));
        assert_eq!(d.delays, crate::msg::BeaconDef::DELAYS_NONE);
        // Damaged text names the source.
        let mut bad = v1;
        bad.sources[1].pepoch_mjd = text.replace("ecef_m=1,2.5,-3", "ecef_m=1,2");
        let e = source_set_from_cdr(&to_cdr(&bad).unwrap(), &v1_schema_text())
            .unwrap_err()
            .to_string();
        assert!(e.contains("\"GS\"") && e.contains("ecef_m"), "{e}");
    }
}
