//! Parameters → null frame and navigator configuration, with a descriptor
//! (type, description, range, default) for every parameter.
//!
//! PROVISIONAL: the shared `crate::params` module (branch `cli`) owns this
//! mapping for the whole crate (`nav_setup`, `describe`). Until it is merged
//! the node uses this local version with the same parameter names; on merge
//! the node switches to `crate::params` and this file goes.

use std::path::Path;

use crate::dd::Dd;
use crate::engine::{Method, NavConfig, OriginMode};
use crate::frame::{NullFrame, MIN_SOURCES};
use crate::solver::Alignment;
use crate::source::{Direction, Source, SpinModel};

use super::value::{ParamMap, ParamValue};

/// A numeric range for a descriptor.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Range {
    /// No range.
    None,
    /// Integer range, inclusive.
    Int(i64, i64),
    /// Floating-point range, inclusive.
    Float(f64, f64),
}

/// What a parameter is.
#[derive(Clone, Debug, PartialEq)]
pub struct ParamDescriptor {
    /// Dotted name.
    pub name: &'static str,
    /// Default value (also gives the type).
    pub default: ParamValue,
    /// One-line description.
    pub description: &'static str,
    /// Constraints not expressible as a range.
    pub constraints: &'static str,
    /// Numeric range.
    pub range: Range,
    /// Only settable at start-up.
    pub read_only: bool,
}

fn d(
    name: &'static str,
    default: ParamValue,
    description: &'static str,
    constraints: &'static str,
    range: Range,
) -> ParamDescriptor {
    ParamDescriptor {
        name,
        default,
        description,
        constraints,
        range,
        read_only: false,
    }
}

/// Every navigation parameter, with its default.
pub fn describe() -> Vec<ParamDescriptor> {
    use ParamValue as P;
    let s = |x: &str| P::Str(x.into());
    vec![
        d("sources.names", P::StrArray(vec![]), "Source names, in frame order; PulseArrival.source_id refers to them", "at least solver.min_sources unique names; the per-source arrays below are empty or one entry per name", Range::None),
        d("sources.par_files", P::StrArray(vec![]), "tempo2 .par file per source ('' for none); a .par gives F0, F1 and the direction", "empty, or one entry per source", Range::None),
        d("sources.f0_hz", P::StrArray(vec![]), "Pulse frequency per source, Hz, as decimal text (all digits kept)", "empty, or one entry per source ('' when period_s or a .par gives it)", Range::None),
        d("sources.period_s", P::DoubleArray(vec![]), "Pulse period per source, s (used when f0_hz is '')", "empty, or one positive entry per source (0 = not given)", Range::None),
        d("sources.f1_hz_per_s", P::DoubleArray(vec![]), "Frequency derivative per source, Hz/s", "empty (all 0), or one entry per source", Range::None),
        d("sources.direction_frame", P::StrArray(vec![]), "Sky frame of lon_deg/lat_deg per source: ecliptic, equatorial (RA/Dec, ICRS) or icrs (use direction_icrs)", "one entry for all sources, or one per source", Range::None),
        d("sources.lon_deg", P::DoubleArray(vec![]), "Ecliptic longitude or right ascension per source, degrees", "one entry per source unless direction_icrs/par gives the direction", Range::None),
        d("sources.lat_deg", P::DoubleArray(vec![]), "Ecliptic latitude or declination per source, degrees", "one entry per source unless direction_icrs/par gives the direction", Range::None),
        d("sources.direction_icrs", P::DoubleArray(vec![]), "Unit vectors towards the sources, ICRS, flattened x,y,z per source", "3 entries per source when direction_frame is icrs", Range::None),
        d("solver.method", s("window"), "Solver: window (sliding polynomial least squares) or octet (the paper's interpolation)", "window | octet", Range::None),
        d("solver.window_s", P::Double(10.0), "Window width, s", "", Range::Float(1e-3, 1e6)),
        d("solver.degree", P::Int(2), "Polynomial degree of the window fit", "", Range::Int(0, 8)),
        d("solver.alignment", s("trailing"), "Window alignment: trailing (real time, default for the node) or centred (smoothing, one half window of delay)", "trailing | centred", Range::None),
        d("solver.fix_interval_s", P::Double(1.0), "Spacing of the fix grid on the receiver clock, s", "", Range::Float(1e-6, 86400.0)),
        d("solver.default_sigma_s", P::Double(1e-6), "Timing sigma used for arrivals whose sigma_s is 0, s", "", Range::Float(1e-15, 1.0)),
        d("solver.max_gdop", P::Double(1e4), "Fixes with a larger GDOP are INVALID (DEGRADED above a tenth of it)", "", Range::Float(1.0, 1e9)),
        d("solver.min_sources", P::Int(4), "Fewest sources the frame may have", "", Range::Int(4, 64)),
        d("solver.origin", s("auto"), "Coordinate origin: auto, absolute (pulse numbers are timing-model phases) or first_reception", "auto | absolute | first_reception", Range::None),
        d("solver.fault_exclusion", P::Bool(true), "Exclude a source whose fit fails the chi-square test", "", Range::None),
        d("frame_id", s("icrs"), "header.frame_id of the fixes (the frame of the sources, ICRS axes)", "non-empty", Range::None),
        d("child_frame_id", s("receiver"), "child_frame_id of the odometry", "non-empty", Range::None),
    ]
}

/// Everything the parameters set up.
#[derive(Clone, Debug)]
pub struct NavSetup {
    /// The sources, in frame order.
    pub sources: Vec<Source>,
    /// The navigator configuration.
    pub cfg: NavConfig,
    /// Sigma for arrivals without one, s.
    pub default_sigma_s: f64,
    /// Frame of the fixes.
    pub frame_id: String,
    /// Child frame of the odometry.
    pub child_frame_id: String,
}

impl NavSetup {
    /// The null frame of these sources.
    pub fn frame(&self) -> Result<NullFrame, String> {
        NullFrame::new(self.sources.clone()).map_err(|e| e.to_string())
    }
}

fn get<'a>(m: &'a ParamMap, name: &str, defaults: &'a [ParamDescriptor]) -> &'a ParamValue {
    m.get(name).unwrap_or_else(|| {
        &defaults
            .iter()
            .find(|d| d.name == name)
            .expect("a described parameter")
            .default
    })
}

fn strs(v: &ParamValue, name: &str) -> Result<Vec<String>, String> {
    match v.coerce_to(&ParamValue::StrArray(vec![])) {
        Some(ParamValue::StrArray(a)) => Ok(a),
        _ => Err(format!(
            "{name} must be a string array, got {} {v}",
            v.type_name()
        )),
    }
}

fn dbls(v: &ParamValue, name: &str) -> Result<Vec<f64>, String> {
    match v.coerce_to(&ParamValue::DoubleArray(vec![])) {
        Some(ParamValue::DoubleArray(a)) => Ok(a),
        _ => Err(format!(
            "{name} must be a double array, got {} {v}",
            v.type_name()
        )),
    }
}

fn dbl(v: &ParamValue, name: &str) -> Result<f64, String> {
    match v.coerce_to(&ParamValue::Double(0.0)) {
        Some(ParamValue::Double(x)) => Ok(x),
        _ => Err(format!(
            "{name} must be a double, got {} {v}",
            v.type_name()
        )),
    }
}

fn int(v: &ParamValue, name: &str) -> Result<i64, String> {
    match v {
        ParamValue::Int(i) => Ok(*i),
        _ => Err(format!(
            "{name} must be an integer, got {} {v}",
            v.type_name()
        )),
    }
}

fn text(v: &ParamValue, name: &str) -> Result<String, String> {
    match v {
        ParamValue::Str(s) => Ok(s.clone()),
        _ => Err(format!(
            "{name} must be a string, got {} {v}",
            v.type_name()
        )),
    }
}

fn boolean(v: &ParamValue, name: &str) -> Result<bool, String> {
    match v {
        ParamValue::Bool(b) => Ok(*b),
        _ => Err(format!("{name} must be a bool, got {} {v}", v.type_name())),
    }
}

/// Validates a parameter map (unset names take their defaults) and builds
/// the setup. `base_dir` resolves relative `.par` paths. The error is a
/// sentence a person can act on.
pub fn nav_setup(m: &ParamMap, base_dir: &Path) -> Result<NavSetup, String> {
    let defs = describe();
    for (k, v) in m {
        let Some(desc) = defs.iter().find(|d| d.name == k) else {
            continue;
        };
        if v.coerce_to(&desc.default).is_none() {
            return Err(format!(
                "{k} must be of type {}, got {} {v}",
                desc.default.type_name(),
                v.type_name()
            ));
        }
        let num = match v {
            ParamValue::Int(i) => Some(*i as f64),
            ParamValue::Double(x) => Some(*x),
            _ => None,
        };
        match (desc.range, num) {
            (Range::Int(lo, hi), Some(x)) if !(x >= lo as f64 && x <= hi as f64) => {
                return Err(format!("{k} = {v} is out of range [{lo}, {hi}]"));
            }
            (Range::Float(lo, hi), Some(x)) if !(x >= lo && x <= hi) => {
                return Err(format!("{k} = {v} is out of range [{lo}, {hi}]"));
            }
            _ => {}
        }
    }
    let g = |n: &str| get(m, n, &defs);
    let names = strs(g("sources.names"), "sources.names")?;
    let n = names.len();
    let min_sources = int(g("solver.min_sources"), "solver.min_sources")? as usize;
    if n < min_sources.max(MIN_SOURCES) {
        return Err(format!(
            "sources.names has {n} sources; the frame needs at least {} (solver.min_sources)",
            min_sources.max(MIN_SOURCES)
        ));
    }
    let per = |name: &str, len: usize, mult: usize| -> Result<(), String> {
        if len != 0 && len != n * mult {
            Err(format!(
                "{name} has {len} entries but sources.names has {n}: give {} entries or none",
                n * mult
            ))
        } else {
            Ok(())
        }
    };
    let pars = strs(g("sources.par_files"), "sources.par_files")?;
    per("sources.par_files", pars.len(), 1)?;
    let f0 = strs(g("sources.f0_hz"), "sources.f0_hz")?;
    per("sources.f0_hz", f0.len(), 1)?;
    let period = dbls(g("sources.period_s"), "sources.period_s")?;
    per("sources.period_s", period.len(), 1)?;
    let f1 = dbls(g("sources.f1_hz_per_s"), "sources.f1_hz_per_s")?;
    per("sources.f1_hz_per_s", f1.len(), 1)?;
    let frames = strs(g("sources.direction_frame"), "sources.direction_frame")?;
    if frames.len() > 1 {
        per("sources.direction_frame", frames.len(), 1)?;
    }
    let lon = dbls(g("sources.lon_deg"), "sources.lon_deg")?;
    per("sources.lon_deg", lon.len(), 1)?;
    let lat = dbls(g("sources.lat_deg"), "sources.lat_deg")?;
    per("sources.lat_deg", lat.len(), 1)?;
    let icrs = dbls(g("sources.direction_icrs"), "sources.direction_icrs")?;
    per("sources.direction_icrs", icrs.len(), 3)?;

    let mut sources = Vec::with_capacity(n);
    for (i, name) in names.iter().enumerate() {
        if let Some(p) = pars.get(i).filter(|p| !p.is_empty()) {
            let path = base_dir.join(p);
            let par = crate::timing::load::load_par(&path).map_err(|e| e.to_string())?;
            let mut s = par.to_source().map_err(|e| e.to_string())?;
            s.name = name.clone();
            sources.push(s);
            continue;
        }
        let f0_text = f0.get(i).map(|s| s.trim()).unwrap_or("");
        let f0_hz = if !f0_text.is_empty() {
            Dd::parse_decimal(f0_text).ok_or_else(|| {
                format!("sources.f0_hz[{i}] = {f0_text:?} ({name}) is not a decimal number")
            })?
        } else if let Some(p) = period.get(i).filter(|p| **p != 0.0) {
            if !(p.is_finite() && *p > 0.0) {
                return Err(format!(
                    "sources.period_s[{i}] = {p} ({name}) must be positive"
                ));
            }
            Dd::ONE / Dd::from_f64(*p)
        } else {
            return Err(format!(
                "source {name} (#{i}) has no frequency: give sources.f0_hz, sources.period_s or sources.par_files for it"
            ));
        };
        let frame = frames
            .get(if frames.len() == 1 { 0 } else { i })
            .map(|s| s.to_ascii_lowercase())
            .unwrap_or_else(|| {
                if icrs.is_empty() {
                    "ecliptic".into()
                } else {
                    "icrs".into()
                }
            });
        let dir = match frame.as_str() {
            "icrs" => {
                if icrs.is_empty() {
                    return Err(format!("source {name}: direction_frame icrs needs sources.direction_icrs (x, y, z per source)"));
                }
                Direction::Icrs([icrs[3 * i], icrs[3 * i + 1], icrs[3 * i + 2]])
            }
            "ecliptic" | "equatorial" => {
                let (Some(a), Some(b)) = (lon.get(i), lat.get(i)) else {
                    return Err(format!(
                        "source {name}: direction_frame {frame} needs sources.lon_deg and sources.lat_deg"
                    ));
                };
                if !(-90.0..=90.0).contains(b) || !a.is_finite() {
                    return Err(format!("source {name}: latitude {b} must lie in [-90, 90] and longitude {a} be finite"));
                }
                if frame == "ecliptic" {
                    Direction::ecliptic_deg(*a, *b)
                } else {
                    Direction::radec_deg(*a, *b)
                }
            }
            other => {
                return Err(format!(
                "sources.direction_frame = {other:?} for {name}: use ecliptic, equatorial or icrs"
            ))
            }
        };
        let s = Source::new(
            name.clone(),
            SpinModel {
                f0_hz,
                f1_hz_per_s: f1.get(i).copied().unwrap_or(0.0),
            },
            dir,
        )
        .map_err(|e| e.to_string())?;
        sources.push(s);
    }
    NullFrame::new(sources.clone()).map_err(|e| e.to_string())?;

    let mut cfg = NavConfig::default();
    let alignment = match text(g("solver.alignment"), "solver.alignment")?.as_str() {
        "trailing" => Alignment::Trailing,
        "centred" | "centered" => Alignment::Centred,
        other => {
            return Err(format!(
                "solver.alignment = {other:?}: use trailing or centred"
            ))
        }
    };
    cfg.method = match text(g("solver.method"), "solver.method")?.as_str() {
        "window" => Method::Window {
            width_s: dbl(g("solver.window_s"), "solver.window_s")?,
            degree: int(g("solver.degree"), "solver.degree")? as usize,
            alignment,
        },
        "octet" => Method::Octet,
        other => return Err(format!("solver.method = {other:?}: use window or octet")),
    };
    cfg.fix_interval_s = dbl(g("solver.fix_interval_s"), "solver.fix_interval_s")?;
    cfg.origin = match text(g("solver.origin"), "solver.origin")?.as_str() {
        "auto" => OriginMode::Auto,
        "absolute" => OriginMode::Absolute,
        "first_reception" => OriginMode::FirstReception,
        other => {
            return Err(format!(
                "solver.origin = {other:?}: use auto, absolute or first_reception"
            ))
        }
    };
    let max_gdop = dbl(g("solver.max_gdop"), "solver.max_gdop")?;
    cfg.combine.max_gdop = max_gdop;
    cfg.combine.warn_gdop = max_gdop / 10.0;
    cfg.combine.fault_exclusion = boolean(g("solver.fault_exclusion"), "solver.fault_exclusion")?;
    cfg.validate().map_err(|e| e.to_string())?;
    let default_sigma_s = dbl(g("solver.default_sigma_s"), "solver.default_sigma_s")?;
    let frame_id = text(g("frame_id"), "frame_id")?;
    let child_frame_id = text(g("child_frame_id"), "child_frame_id")?;
    if frame_id.is_empty() || child_frame_id.is_empty() {
        return Err("frame_id and child_frame_id must not be empty".into());
    }
    Ok(NavSetup {
        sources,
        cfg,
        default_sigma_s,
        frame_id,
        child_frame_id,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    pub(crate) fn quartet() -> ParamMap {
        let mut m = ParamMap::new();
        let s = |v: &[&str]| ParamValue::StrArray(v.iter().map(|x| x.to_string()).collect());
        m.insert("sources.names".into(), s(&["A", "B", "C", "D"]));
        m.insert("sources.f0_hz".into(), s(&["100", "200", "", "400"]));
        m.insert(
            "sources.period_s".into(),
            ParamValue::DoubleArray(vec![0.0, 0.0, 1.0 / 300.0, 0.0]),
        );
        m.insert("sources.direction_frame".into(), s(&["ecliptic"]));
        m.insert(
            "sources.lon_deg".into(),
            ParamValue::DoubleArray(vec![0.0, 90.0, 180.0, 45.0]),
        );
        m.insert(
            "sources.lat_deg".into(),
            ParamValue::DoubleArray(vec![0.0, 10.0, -20.0, 60.0]),
        );
        m
    }

    #[test]
    fn builds_a_frame_and_rejects_with_reasons() {
        let base = Path::new(".");
        let s = nav_setup(&quartet(), base).unwrap();
        assert_eq!(s.sources.len(), 4);
        assert!((s.sources[2].period_s() - 1.0 / 300.0).abs() < 1e-15);
        assert!(matches!(
            s.cfg.method,
            Method::Window {
                alignment: Alignment::Trailing,
                ..
            }
        ));
        let mut m = quartet();
        m.insert("solver.window_s".into(), ParamValue::Double(-1.0));
        assert!(nav_setup(&m, base).unwrap_err().contains("out of range"));
        let mut m = quartet();
        m.insert("solver.method".into(), ParamValue::Str("magic".into()));
        assert!(nav_setup(&m, base).unwrap_err().contains("window or octet"));
        let mut m = quartet();
        m.insert("sources.lat_deg".into(), ParamValue::DoubleArray(vec![0.0]));
        assert!(nav_setup(&m, base)
            .unwrap_err()
            .contains("4 entries or none"));
        let mut m = quartet();
        m.insert("solver.degree".into(), ParamValue::Double(2.0));
        assert!(nav_setup(&m, base).unwrap_err().contains("integer"));
        let mut m = quartet();
        m.insert(
            "sources.names".into(),
            ParamValue::StrArray(vec!["A".into()]),
        );
        assert!(nav_setup(&m, base).unwrap_err().contains("at least 4"));
    }
}
