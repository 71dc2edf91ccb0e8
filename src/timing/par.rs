//! tempo2 `.par` (timing model) text → [`ParFile`].
//!
//! Only what a positioning engine can use is interpreted: the name, the spin
//! frequency F0 (kept to ~32 digits, parsed straight from the text), F1, the
//! spin epoch, and the sky position (RAJ/DECJ or ELONG/ELAT with
//! `ECL IERS2010`). Every line is `KEY VALUE [FIT_FLAG] [UNCERTAINTY]`; the
//! trailing columns are tolerated and ignored.
//!
//! Keys fall into four groups:
//! * interpreted (above);
//! * known and harmless for this engine (POSEPOCH, EPHEM, CLOCK, TZR*, ...,
//!   and DM, F2+, PM*, PX when they are zero);
//! * **unmodelled**: keys that change the arrival times in ways the engine
//!   does not model (binary orbits, dispersion, proper motion, parallax,
//!   higher spin derivatives, glitches, jumps, TCB units...). By default they
//!   are an error ([`ParError::Unmodelled`], listing all of them); with
//!   [`ParOptions::allow_unmodelled`] they are returned as the typed list
//!   [`ParFile::unmodelled`] instead. They are never dropped silently;
//! * anything else is kept verbatim in [`ParFile::unhandled`].
//!
//! The parser does no I/O: see [`crate::timing::load`] for files.

use std::fmt;

use thiserror::Error;

use crate::dd::Dd;
use crate::source::{Direction, Source, SourceError, SpinModel};

/// One `KEY VALUE ...` line that was kept but not interpreted.
#[derive(Clone, Debug, PartialEq)]
pub struct ParLine {
    /// 1-based line number.
    pub line: usize,
    /// The key as written.
    pub key: String,
    /// Everything after the key, whitespace-normalised.
    pub value: String,
}

/// What kind of unmodelled timing-model component a key belongs to.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum UnmodelledKind {
    /// A binary orbit (BINARY, PB, A1, T0, ECC, EPS1, FB0, ...).
    BinaryModel,
    /// Dispersion or solar-wind electron density (DM != 0, DM1.., DMX_, NE_SW).
    Dispersion,
    /// Proper motion (PMRA, PMDEC, PMELONG, PMELAT, ... != 0).
    ProperMotion,
    /// Parallax (PX != 0).
    Parallax,
    /// A spin derivative beyond F1 (F2, F3, ... != 0).
    SpinDerivative,
    /// A glitch (GLEP_n, GLPH_n, GLF0_n, ...).
    Glitch,
    /// A phase or time jump (JUMP).
    Jump,
    /// Deterministic timing-noise terms (WAVE*, IFUNC*).
    TimingNoise,
    /// Time units other than TDB, or no `UNITS` line (tempo2 then assumes TCB).
    Units,
    /// ELONG/ELAT without an `ECL` line: tempo2 then assumes IERS2003 and
    /// PINT IERS2010, whose obliquities differ by 1e-4 arcsec (~70 m of range
    /// at 1 AU).
    EclipticFrame,
}

impl fmt::Display for UnmodelledKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let s = match self {
            UnmodelledKind::BinaryModel => "binary orbit",
            UnmodelledKind::Dispersion => "dispersion",
            UnmodelledKind::ProperMotion => "proper motion",
            UnmodelledKind::Parallax => "parallax",
            UnmodelledKind::SpinDerivative => "spin derivative beyond F1",
            UnmodelledKind::Glitch => "glitch",
            UnmodelledKind::Jump => "jump",
            UnmodelledKind::TimingNoise => "timing-noise terms",
            UnmodelledKind::Units => "time units",
            UnmodelledKind::EclipticFrame => "ecliptic frame",
        };
        f.write_str(s)
    }
}

/// A timing-model component that matters for the arrival times and that the
/// engine does not model.
#[derive(Clone, Debug, PartialEq)]
pub struct Unmodelled {
    /// 1-based line number (`None` when it is about a missing line).
    pub line: Option<usize>,
    /// The key (or the missing key).
    pub key: String,
    /// The value as written (empty for a missing line).
    pub value: String,
    /// The component.
    pub kind: UnmodelledKind,
}

impl fmt::Display for Unmodelled {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.line {
            Some(l) => write!(f, "line {l}: {} {} ({})", self.key, self.value, self.kind),
            None => match self.kind {
                UnmodelledKind::Units => {
                    write!(f, "no UNITS line (tempo2 assumes TCB; add `UNITS TDB`)")
                }
                UnmodelledKind::EclipticFrame => write!(
                    f,
                    "ELONG/ELAT without ECL (tempo2 assumes IERS2003, PINT IERS2010; add `ECL IERS2010`)"
                ),
                _ => write!(f, "missing {} ({})", self.key, self.kind),
            },
        }
    }
}

fn list_unmodelled(items: &[Unmodelled]) -> String {
    items
        .iter()
        .map(ToString::to_string)
        .collect::<Vec<_>>()
        .join("; ")
}

/// Why a `.par` text was refused. `origin` is the file name (or whatever
/// the caller passed to say where the text came from).
#[derive(Debug, Error, PartialEq)]
pub enum ParError {
    /// A required key is absent.
    #[error("{origin}: no {key} line; {hint}")]
    MissingKey {
        /// Where the text came from.
        origin: String,
        /// The missing key.
        key: &'static str,
        /// What to add.
        hint: &'static str,
    },
    /// No sky position.
    #[error("{origin}: {what}; give `RAJ hh:mm:ss.s` and `DECJ ±dd:mm:ss.s`, or `ELONG deg`, `ELAT deg` and `ECL IERS2010`")]
    MissingPosition {
        /// Where the text came from.
        origin: String,
        /// What is missing.
        what: String,
    },
    /// Both equatorial and ecliptic positions.
    #[error("{origin}: line {line}: {key} given together with {other}; give the position in one system only")]
    ConflictingPosition {
        /// Where the text came from.
        origin: String,
        /// 1-based line number.
        line: usize,
        /// The key on that line.
        key: String,
        /// The key of the other system.
        other: String,
    },
    /// A key without a value.
    #[error("{origin}: line {line}: {key} has no value; write `{key} <value>`")]
    MissingValue {
        /// Where the text came from.
        origin: String,
        /// 1-based line number.
        line: usize,
        /// The key.
        key: String,
    },
    /// A value that could not be used.
    #[error("{origin}: line {line}: {key} {value:?}: {why}")]
    BadValue {
        /// Where the text came from.
        origin: String,
        /// 1-based line number.
        line: usize,
        /// The key.
        key: String,
        /// The value as written.
        value: String,
        /// What is wrong and what is expected.
        why: String,
    },
    /// The same key twice.
    #[error("{origin}: line {line}: {key} was already given on line {first_line}; keep one")]
    Duplicate {
        /// Where the text came from.
        origin: String,
        /// The key.
        key: String,
        /// Where it first appeared.
        first_line: usize,
        /// Where it appeared again.
        line: usize,
    },
    /// An ecliptic frame other than IERS2010.
    #[error("{origin}: line {line}: ECL {value}: only ECL IERS2010 (obliquity 84381.406 arcsec) is supported; convert the position or use RAJ/DECJ")]
    UnsupportedEcl {
        /// Where the text came from.
        origin: String,
        /// 1-based line number.
        line: usize,
        /// The value as written.
        value: String,
    },
    /// Timing-model components the engine cannot model.
    #[error("{origin}: the timing model has components this engine does not model: {}; remove them (or set them to 0) if they do not apply, or parse with ParOptions {{ allow_unmodelled: true }} to get them as warnings", list_unmodelled(.items))]
    Unmodelled {
        /// Where the text came from.
        origin: String,
        /// Every such component, in file order.
        items: Vec<Unmodelled>,
    },
    /// The parsed values do not make a valid source.
    #[error("{origin}: {source}")]
    BadSource {
        /// Where the text came from.
        origin: String,
        /// Why the source was refused.
        source: SourceError,
    },
}

/// Parsing options.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct ParOptions {
    /// Return unmodelled components in [`ParFile::unmodelled`] instead of
    /// failing with [`ParError::Unmodelled`].
    pub allow_unmodelled: bool,
}

/// The parts of a tempo2 timing model that the engine uses.
#[derive(Clone, Debug, PartialEq)]
pub struct ParFile {
    /// Where the text came from (file name), for messages.
    pub origin: String,
    /// PSRJ if given, else PSR, else PSRB.
    pub name: String,
    /// Spin frequency F0, Hz, parsed from the text with ~32 digits.
    pub f0: Dd,
    /// F0 exactly as written.
    pub f0_text: String,
    /// Spin-down F1, Hz/s (0 when absent).
    pub f1: f64,
    /// Spin epoch PEPOCH (MJD, TDB), if given.
    pub pepoch_mjd: Option<Dd>,
    /// PEPOCH exactly as written.
    pub pepoch_text: Option<String>,
    /// Sky position: [`Direction::RaDec`] from RAJ/DECJ or
    /// [`Direction::Ecliptic`] from ELONG/ELAT.
    pub direction: Direction,
    /// Unmodelled components (only non-empty with
    /// [`ParOptions::allow_unmodelled`]).
    pub unmodelled: Vec<Unmodelled>,
    /// Keys kept verbatim but not interpreted (unknown keys, noise-model
    /// keys such as EFAC/EQUAD, ...).
    pub unhandled: Vec<ParLine>,
}

impl ParFile {
    /// Parses `.par` text strictly (unmodelled components are an error).
    pub fn parse(text: &str, origin: &str) -> Result<ParFile, ParError> {
        parse_par_with(text, origin, ParOptions::default())
    }

    /// The pulse source: name, spin model (F0, F1) and direction.
    pub fn to_source(&self) -> Result<Source, ParError> {
        Source::new(
            self.name.clone(),
            SpinModel {
                f0_hz: self.f0,
                f1_hz_per_s: self.f1,
            },
            self.direction,
        )
        .map_err(|source| ParError::BadSource {
            origin: self.origin.clone(),
            source,
        })
    }
}

/// Parses `.par` text strictly: see [`ParFile::parse`].
pub fn parse_par(text: &str, origin: &str) -> Result<ParFile, ParError> {
    parse_par_with(text, origin, ParOptions::default())
}

/// Keys that are understood and do not affect this engine, whatever their
/// value.
const HARMLESS: &[&str] = &[
    "POSEPOCH",
    "DMEPOCH",
    "EPHEM",
    "EPHVER",
    "CLOCK",
    "CLK",
    "PLANET_SHAPIRO",
    "TZRMJD",
    "TZRSITE",
    "TZRFRQ",
    "FORMAT",
    "START",
    "FINISH",
    "NTOA",
    "TRES",
    "CHI2",
    "CHI2R",
    "NITS",
    "IBOOT",
    "MODE",
    "DILATEFREQ",
    "TIMEEPH",
    "T2CMETHOD",
    "CORRECT_TROPOSPHERE",
    "TRACK",
    "INFO",
    "DMDATA",
    "NE_SW_IFUNC_NHARMS",
    "SWM",
    "DMX",
];

/// Binary-model parameter names (also matched with a `_n` companion suffix).
const BINARY: &[&str] = &[
    "BINARY", "PB", "PBDOT", "A1", "A1DOT", "XDOT", "T0", "TASC", "OM", "OMDOT", "ECC", "E",
    "EDOT", "EPS1", "EPS2", "EPS1DOT", "EPS2DOT", "GAMMA", "SINI", "M2", "MTOT", "KIN", "KOM",
    "H3", "H4", "STIG", "VARSIGMA", "SHAPMAX", "DR", "DTH", "DTHETA", "XPBDOT", "A0", "B0", "BP",
    "BPP", "XOMDOT", "AFAC", "ORBPX", "LNEDOT",
];

/// Keys that are harmless when zero and unmodelled otherwise.
fn zero_or(key: &str) -> Option<UnmodelledKind> {
    let k = key;
    let digits_after = |p: &str| {
        k.strip_prefix(p)
            .is_some_and(|r| !r.is_empty() && r.bytes().all(|b| b.is_ascii_digit()))
    };
    // (DMX itself is the bin width; the DMX_nnnn values are the offsets.)
    if k == "DM" || digits_after("DM") || k.starts_with("DMX_") {
        return Some(UnmodelledKind::Dispersion);
    }
    if k == "NE_SW" || k == "NE1AU" || k == "SOLARN0" {
        return Some(UnmodelledKind::Dispersion);
    }
    if matches!(
        k,
        "PMRA" | "PMDEC" | "PMELONG" | "PMELAT" | "PMLAMBDA" | "PMBETA" | "PMRV"
    ) {
        return Some(UnmodelledKind::ProperMotion);
    }
    if k == "PX" {
        return Some(UnmodelledKind::Parallax);
    }
    if let Some(r) = k.strip_prefix('F') {
        if let Ok(n) = r.parse::<u32>() {
            if n >= 2 && r.bytes().all(|b| b.is_ascii_digit()) {
                return Some(UnmodelledKind::SpinDerivative);
            }
        }
    }
    None
}

/// Keys that are unmodelled whatever their value.
fn always_unmodelled(key: &str) -> Option<UnmodelledKind> {
    let base = match key.rsplit_once('_') {
        Some((b, n)) if !n.is_empty() && n.bytes().all(|c| c.is_ascii_digit()) => b,
        _ => key,
    };
    if BINARY.contains(&key) || BINARY.contains(&base) {
        return Some(UnmodelledKind::BinaryModel);
    }
    if let Some(r) = key.strip_prefix("FB") {
        if !r.is_empty() && r.bytes().all(|b| b.is_ascii_digit()) {
            return Some(UnmodelledKind::BinaryModel);
        }
    }
    if key.starts_with("GL")
        && matches!(
            base,
            "GLEP" | "GLPH" | "GLF0" | "GLF1" | "GLF2" | "GLF0D" | "GLTD"
        )
    {
        return Some(UnmodelledKind::Glitch);
    }
    if key == "JUMP" || key.starts_with("JUMP_") {
        return Some(UnmodelledKind::Jump);
    }
    if key.starts_with("WAVE") || key.starts_with("IFUNC") {
        return Some(UnmodelledKind::TimingNoise);
    }
    None
}

/// Seen-once bookkeeping for the interpreted keys.
#[derive(Default)]
struct Seen {
    entries: Vec<(String, usize, String)>,
}

impl Seen {
    fn insert(
        &mut self,
        origin: &str,
        key: &str,
        line: usize,
        value: &str,
    ) -> Result<(), ParError> {
        if let Some((_, first, _)) = self.entries.iter().find(|(k, _, _)| k == key) {
            return Err(ParError::Duplicate {
                origin: origin.to_string(),
                key: key.to_string(),
                first_line: *first,
                line,
            });
        }
        self.entries
            .push((key.to_string(), line, value.to_string()));
        Ok(())
    }

    fn get(&self, key: &str) -> Option<(usize, &str)> {
        self.entries
            .iter()
            .find(|(k, _, _)| k == key)
            .map(|(_, l, v)| (*l, v.as_str()))
    }
}

/// Parses `.par` text with options.
pub fn parse_par_with(text: &str, origin: &str, opts: ParOptions) -> Result<ParFile, ParError> {
    let bad = |line: usize, key: &str, value: &str, why: String| ParError::BadValue {
        origin: origin.to_string(),
        line,
        key: key.to_string(),
        value: value.to_string(),
        why,
    };
    let mut seen = Seen::default();
    let mut unmodelled = Vec::new();
    let mut unhandled = Vec::new();

    for (idx, raw) in text.lines().enumerate() {
        let line = idx + 1;
        let mut toks = raw.split_whitespace();
        let Some(key_raw) = toks.next() else {
            continue;
        };
        if key_raw.starts_with('#') || key_raw == "C" || key_raw == "c" {
            continue;
        }
        let key = key_raw.to_ascii_uppercase();
        let rest: Vec<&str> = toks.collect();
        let value = rest.first().copied();
        let joined = rest.join(" ");

        match key.as_str() {
            "PSR" | "PSRJ" | "PSRB" | "F0" | "F1" | "PEPOCH" | "RAJ" | "DECJ" | "ELONG"
            | "ELAT" | "LAMBDA" | "BETA" | "ECL" | "UNITS" => {
                let v = value.ok_or_else(|| ParError::MissingValue {
                    origin: origin.to_string(),
                    line,
                    key: key_raw.to_string(),
                })?;
                // LAMBDA/BETA are PINT's aliases of ELONG/ELAT.
                let canon = match key.as_str() {
                    "LAMBDA" => "ELONG",
                    "BETA" => "ELAT",
                    k => k,
                };
                seen.insert(origin, canon, line, v)?;
            }
            _ => {
                if let Some(kind) = always_unmodelled(&key) {
                    unmodelled.push(Unmodelled {
                        line: Some(line),
                        key: key_raw.to_string(),
                        value: joined,
                        kind,
                    });
                } else if let Some(kind) = zero_or(&key) {
                    let v = value.ok_or_else(|| ParError::MissingValue {
                        origin: origin.to_string(),
                        line,
                        key: key_raw.to_string(),
                    })?;
                    let x = number(v).ok_or_else(|| {
                        bad(line, key_raw, v, "expected a decimal number".to_string())
                    })?;
                    if x.hi != 0.0 {
                        unmodelled.push(Unmodelled {
                            line: Some(line),
                            key: key_raw.to_string(),
                            value: v.to_string(),
                            kind,
                        });
                    }
                } else if HARMLESS.contains(&key.as_str())
                    || key.starts_with("DMXR1_")
                    || key.starts_with("DMXR2_")
                {
                    // Understood; no effect on this engine.
                } else {
                    unhandled.push(ParLine {
                        line,
                        key: key_raw.to_string(),
                        value: joined,
                    });
                }
            }
        }
    }

    // Name.
    let name = ["PSRJ", "PSR", "PSRB"]
        .iter()
        .find_map(|k| seen.get(k))
        .map(|(_, v)| v.to_string())
        .ok_or_else(|| ParError::MissingKey {
            origin: origin.to_string(),
            key: "PSR",
            hint: "add `PSR <name>` (or PSRJ)",
        })?;

    // Spin.
    let (f0_line, f0_text) = seen.get("F0").ok_or_else(|| ParError::MissingKey {
        origin: origin.to_string(),
        key: "F0",
        hint: "the spin frequency is required: add `F0 <Hz>` (at least 20 significant digits)",
    })?;
    let f0 = number(f0_text).ok_or_else(|| {
        bad(
            f0_line,
            "F0",
            f0_text,
            "expected a decimal number of Hz".into(),
        )
    })?;
    if !(f0.hi.is_finite() && f0.hi > 0.0) {
        return Err(bad(
            f0_line,
            "F0",
            f0_text,
            "the spin frequency must be positive".into(),
        ));
    }
    let f1 = match seen.get("F1") {
        None => 0.0,
        Some((l, t)) => number(t)
            .map(Dd::to_f64)
            .filter(|v| v.is_finite())
            .ok_or_else(|| {
                bad(
                    l,
                    "F1",
                    t,
                    "expected a finite decimal number of Hz/s".into(),
                )
            })?,
    };
    let (pepoch_mjd, pepoch_text) = match seen.get("PEPOCH") {
        None => (None, None),
        Some((l, t)) => {
            let v = number(t)
                .ok_or_else(|| bad(l, "PEPOCH", t, "expected an MJD such as 60795".into()))?;
            (Some(v), Some(t.to_string()))
        }
    };
    if f1 != 0.0 && pepoch_mjd.is_none() {
        return Err(ParError::MissingKey {
            origin: origin.to_string(),
            key: "PEPOCH",
            hint: "F1 is not zero, so the spin epoch is needed: add `PEPOCH <MJD>`",
        });
    }

    // Units.
    match seen.get("UNITS") {
        Some((l, u)) if !u.eq_ignore_ascii_case("TDB") => unmodelled.push(Unmodelled {
            line: Some(l),
            key: "UNITS".into(),
            value: u.to_string(),
            kind: UnmodelledKind::Units,
        }),
        Some(_) => {}
        None => unmodelled.push(Unmodelled {
            line: None,
            key: "UNITS".into(),
            value: String::new(),
            kind: UnmodelledKind::Units,
        }),
    }

    // Position.
    let eq = (seen.get("RAJ"), seen.get("DECJ"));
    let ecl = (seen.get("ELONG"), seen.get("ELAT"));
    let any_eq = eq.0.or(eq.1);
    let any_ecl = ecl.0.or(ecl.1);
    if let (Some(_), Some((l, _))) = (any_eq, any_ecl) {
        let key = seen
            .entries
            .iter()
            .find(|(_, el, _)| *el == l)
            .map(|(k, _, _)| k.clone())
            .unwrap_or_default();
        return Err(ParError::ConflictingPosition {
            origin: origin.to_string(),
            line: l,
            key,
            other: "RAJ/DECJ".into(),
        });
    }
    let direction = if any_eq.is_some() {
        let ((lr, ra), (ld, dec)) = match eq {
            (Some(r), Some(d)) => (r, d),
            (Some(_), None) => {
                return Err(ParError::MissingPosition {
                    origin: origin.to_string(),
                    what: "RAJ without DECJ".into(),
                })
            }
            _ => {
                return Err(ParError::MissingPosition {
                    origin: origin.to_string(),
                    what: "DECJ without RAJ".into(),
                })
            }
        };
        let ra_rad = parse_sexagesimal(ra, false)
            .map(|h| h * (std::f64::consts::PI / 12.0))
            .map_err(|why| bad(lr, "RAJ", ra, why))?;
        if !(0.0..2.0 * std::f64::consts::PI).contains(&ra_rad) {
            return Err(bad(
                lr,
                "RAJ",
                ra,
                "right ascension must be in 0h..24h".into(),
            ));
        }
        let dec_rad = parse_sexagesimal(dec, true)
            .map(f64::to_radians)
            .map_err(|why| bad(ld, "DECJ", dec, why))?;
        if dec_rad.abs() > std::f64::consts::FRAC_PI_2 {
            return Err(bad(
                ld,
                "DECJ",
                dec,
                "declination must be within ±90°".into(),
            ));
        }
        Direction::RaDec { ra_rad, dec_rad }
    } else if any_ecl.is_some() {
        let ((ll, lon), (lb, lat)) = match ecl {
            (Some(a), Some(b)) => (a, b),
            (Some(_), None) => {
                return Err(ParError::MissingPosition {
                    origin: origin.to_string(),
                    what: "ELONG without ELAT".into(),
                })
            }
            _ => {
                return Err(ParError::MissingPosition {
                    origin: origin.to_string(),
                    what: "ELAT without ELONG".into(),
                })
            }
        };
        let deg = |l: usize, k: &str, t: &str| {
            number(t)
                .map(Dd::to_f64)
                .filter(|v| v.is_finite())
                .ok_or_else(|| bad(l, k, t, "expected decimal degrees".into()))
        };
        let lon_deg = deg(ll, "ELONG", lon)?;
        let lat_deg = deg(lb, "ELAT", lat)?;
        if lat_deg.abs() > 90.0 {
            return Err(bad(
                lb,
                "ELAT",
                lat,
                "ecliptic latitude must be within ±90°".into(),
            ));
        }
        match seen.get("ECL") {
            Some((_, v)) if v.eq_ignore_ascii_case("IERS2010") => {}
            Some((l, v)) => {
                return Err(ParError::UnsupportedEcl {
                    origin: origin.to_string(),
                    line: l,
                    value: v.to_string(),
                })
            }
            None => unmodelled.push(Unmodelled {
                line: None,
                key: "ECL".into(),
                value: String::new(),
                kind: UnmodelledKind::EclipticFrame,
            }),
        }
        Direction::Ecliptic {
            lon_rad: lon_deg.to_radians(),
            lat_rad: lat_deg.to_radians(),
        }
    } else {
        return Err(ParError::MissingPosition {
            origin: origin.to_string(),
            what: "no position (RAJ/DECJ or ELONG/ELAT)".into(),
        });
    };

    if !unmodelled.is_empty() && !opts.allow_unmodelled {
        unmodelled.sort_by_key(|u| u.line.unwrap_or(usize::MAX));
        return Err(ParError::Unmodelled {
            origin: origin.to_string(),
            items: unmodelled,
        });
    }

    let par = ParFile {
        origin: origin.to_string(),
        name,
        f0,
        f0_text: f0_text.to_string(),
        f1,
        pepoch_mjd,
        pepoch_text,
        direction,
        unmodelled,
        unhandled,
    };
    // Validate once, so that a parsed ParFile always makes a source.
    par.to_source()?;
    Ok(par)
}

/// A decimal number (tempo2 also writes `1.0D-12`), at ~32 digits. Refuses
/// absurd exponents up front, so that hostile text cannot make
/// [`Dd::parse_decimal`] loop for long.
fn number(text: &str) -> Option<Dd> {
    if let Some(i) = text.find(['e', 'E', 'd', 'D']) {
        let exp: i32 = text[i + 1..].parse().ok()?;
        if exp.unsigned_abs() > 400 {
            return None;
        }
    }
    if text.len() > 200 {
        return None;
    }
    Dd::parse_decimal(text)
}

/// Parses `[±]a[:b[:c]]` (hours or degrees, minutes, seconds) to units of
/// `a`. `signed` allows a leading sign (declinations).
fn parse_sexagesimal(text: &str, signed: bool) -> Result<f64, String> {
    let (neg, body) = match text.strip_prefix('-') {
        Some(r) => (true, r),
        None => (false, text.strip_prefix('+').unwrap_or(text)),
    };
    if !signed && (neg || text.starts_with('+')) {
        return Err("expected hh:mm:ss.s without a sign".into());
    }
    let parts: Vec<&str> = body.split(':').collect();
    if parts.len() > 3 || parts.iter().any(|p| p.is_empty()) {
        return Err("expected sexagesimal text such as 04:37:15.9 or -47:15:09".into());
    }
    let mut total_s = 0.0;
    for (i, p) in parts.iter().enumerate() {
        let last = i + 1 == parts.len();
        let ok_chars = p.bytes().all(|b| b.is_ascii_digit() || (last && b == b'.'));
        if !ok_chars {
            return Err(format!(
                "field {p:?} is not a number (only the last field may have decimals)"
            ));
        }
        let v: f64 = p
            .parse()
            .map_err(|_| format!("field {p:?} is not a number"))?;
        if i > 0 && v >= 60.0 {
            return Err(format!("minutes and seconds must be below 60, got {p}"));
        }
        // Accumulate in seconds (exact for the integer fields).
        total_s += v * [3600.0, 60.0, 1.0][i];
    }
    let v = total_s / 3600.0;
    Ok(if neg { -v } else { v })
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Vector3;

    /// The shared PINT set's `.par` files (verbatim) and the unit vectors PINT
    /// used for them (`dataset.json`, `nhat_icrs`).
    const PARS: &[(&str, &str, [f64; 3])] = &[
        (
            "J1730-2304",
            "PSR J1730-2304\nELONG 263.19\nELAT 0.19\nPOSEPOCH 60795\nF0 123.1072263941893389141943\nF1 0\nPEPOCH 60795\nDM 0\nEPHEM DE421\nECL IERS2010\nUNITS TDB\nCLOCK TT(TAI)\nPLANET_SHAPIRO N\nTZRMJD 60795\nTZRSITE @\nTZRFRQ 0\n",
            [-0.11857661969889445, -0.9123232152914891, -0.39192593190676095],
        ),
        (
            "J2322+2057",
            "PSR J2322+2057\nELONG 0.14\nELAT 22.88\nPOSEPOCH 60795\nF0 207.9866888519134775374376\nF1 0\nPEPOCH 60795\nDM 0\nEPHEM DE421\nECL IERS2010\nUNITS TDB\nCLOCK TT(TAI)\nPLANET_SHAPIRO N\nTZRMJD 60795\nTZRSITE @\nTZRFRQ 0\n",
            [0.9213184289503654, -0.15259118409231723, 0.35761471308341736],
        ),
        (
            "B0021-72N",
            "PSR B0021-72N\nELONG 311.27\nELAT -62.35\nPOSEPOCH 60795\nF0 327.4394237066142763588736\nF1 0\nPEPOCH 60795\nDM 0\nEPHEM DE421\nECL IERS2010\nUNITS TDB\nCLOCK TT(TAI)\nPLANET_SHAPIRO N\nTZRMJD 60795\nTZRSITE @\nTZRFRQ 0\n",
            [0.3061038686539497, 0.03233367202207471, -0.9514488715893537],
        ),
        (
            "B1937+21",
            "PSR B1937+21\nELONG 301.97\nELAT 42.30\nPOSEPOCH 60795\nF0 641.8485237483953786906290\nF1 0\nPEPOCH 60795\nDM 0\nEPHEM DE421\nECL IERS2010\nUNITS TDB\nCLOCK TT(TAI)\nPLANET_SHAPIRO N\nTZRMJD 60795\nTZRSITE @\nTZRFRQ 0\n",
            [0.3916162884114411, -0.8433811013511031, 0.36789264811171135],
        ),
        (
            "J0437-4715",
            "PSR J0437-4715\nRAJ 04:37:15.9\nDECJ -47:15:09\nPOSEPOCH 60795\nF0 173.7015806843842278964739\nF1 0\nPEPOCH 60795\nDM 0\nEPHEM DE421\nUNITS TDB\nCLOCK TT(TAI)\nPLANET_SHAPIRO N\nTZRMJD 60795\nTZRSITE @\nTZRFRQ 0\n",
            [0.239747569950528, 0.635018154278848, -0.7343521270065893],
        ),
        (
            "J1012+5307",
            "PSR J1012+5307\nRAJ 10:12:33.4\nDECJ +53:07:02\nPOSEPOCH 60795\nF0 190.2587519025875190258752\nF1 0\nPEPOCH 60795\nDM 0\nEPHEM DE421\nUNITS TDB\nCLOCK TT(TAI)\nPLANET_SHAPIRO N\nTZRMJD 60795\nTZRSITE @\nTZRFRQ 0\n",
            [-0.5354243833316804, 0.2711762389267198, 0.7998650993607912],
        ),
    ];

    const J0437: &str = PARS[4].1;

    #[test]
    fn shared_pars_give_pint_unit_vectors() {
        for (name, text, want) in PARS {
            let p = parse_par(text, name).unwrap();
            assert_eq!(p.name, *name);
            assert!(p.unmodelled.is_empty() && p.unhandled.is_empty(), "{p:?}");
            let is_ecl = matches!(p.direction, Direction::Ecliptic { .. });
            assert_eq!(is_ecl, text.contains("ELONG"), "{name}");
            let s = p.to_source().unwrap();
            let d = (s.nhat() - Vector3::from(*want)).norm();
            assert!(d <= 1e-15, "{name}: |nhat - PINT| = {d:e}");
            eprintln!("{name}: |nhat - PINT| = {d:e}");
            assert_eq!(p.pepoch_text.as_deref(), Some("60795"));
            assert_eq!(p.f1, 0.0);
        }
    }

    #[test]
    fn f0_keeps_digits_beyond_f64() {
        let p = parse_par(PARS[0].1, "J1730").unwrap();
        // 123.1072263941893389141943 - 123.10722639418933 (the f64) is about
        // -1.9e-15 Hz, which an f64 parse would lose.
        let want_rest = Dd::parse_decimal("0.0000000000000089141943").unwrap();
        let got_rest = p.f0 - Dd::parse_decimal("123.10722639418933").unwrap();
        assert!(
            (got_rest - want_rest).to_f64().abs() < 1e-28,
            "{}",
            (got_rest - want_rest).to_f64()
        );
        assert_eq!(p.f0_text, "123.1072263941893389141943");
        assert!(p.f0.lo != 0.0);
    }

    #[test]
    fn fit_flags_uncertainties_and_comments_are_tolerated() {
        let text = "# a comment\nC another\nPSRJ   J0437-4715\nRAJ 04:37:15.9 1 0.00001\nDECJ -47:15:09 1 1e-4\n\nF0 173.7015806843842278964739 1 1.0D-12\nF1 -1.7D-15 1 2e-18\nPEPOCH 60795.5\nUNITS TDB\nEFAC 1.1\nDM 0 0\nPMRA 0\nPX 0.0\nF2 0\nDMX 14.0\nDMX_0001 0\nSWM 1\nNE_SW 0.0\n";
        let p = parse_par(text, "t.par").unwrap();
        assert_eq!(p.name, "J0437-4715");
        assert!((p.f1 + 1.7e-15).abs() < 1e-30);
        assert_eq!(p.pepoch_mjd.unwrap().to_f64(), 60795.5);
        assert_eq!(p.unhandled.len(), 1);
        assert_eq!(p.unhandled[0].key, "EFAC");
        assert_eq!(p.unhandled[0].line, 11);
        let want = Vector3::from(PARS[4].2);
        assert!((p.to_source().unwrap().nhat() - want).norm() <= 1e-15);
    }

    #[test]
    fn missing_f0_is_an_error_naming_the_file() {
        let text = J0437.replace("F0 173.7015806843842278964739\n", "");
        let e = parse_par(&text, "J0437-4715.par").unwrap_err();
        assert!(matches!(e, ParError::MissingKey { key: "F0", .. }), "{e:?}");
        let msg = e.to_string();
        assert!(
            msg.contains("J0437-4715.par") && msg.contains("F0"),
            "{msg}"
        );
    }

    #[test]
    fn missing_or_partial_position_is_an_error() {
        let text = J0437.replace("RAJ 04:37:15.9\nDECJ -47:15:09\n", "");
        let e = parse_par(&text, "p.par").unwrap_err();
        assert!(matches!(e, ParError::MissingPosition { .. }), "{e:?}");
        let text = J0437.replace("DECJ -47:15:09\n", "");
        let e = parse_par(&text, "p.par").unwrap_err();
        assert!(e.to_string().contains("RAJ without DECJ"), "{e}");
        let text = format!("{J0437}ELONG 10\nELAT 3\nECL IERS2010\n");
        let e = parse_par(&text, "p.par").unwrap_err();
        assert!(
            matches!(e, ParError::ConflictingPosition { line: 16, .. }),
            "{e:?}"
        );
    }

    #[test]
    fn bad_values_name_the_line() {
        for (from, to, line) in [
            ("F0 173.7015806843842278964739", "F0 abc", 5),
            ("F0 173.7015806843842278964739", "F0 -173.7", 5),
            ("RAJ 04:37:15.9", "RAJ 04:77:15.9", 2),
            ("RAJ 04:37:15.9", "RAJ 25:00:00", 2),
            ("DECJ -47:15:09", "DECJ -47:1x:09", 3),
            ("DECJ -47:15:09", "DECJ -97:00:00", 3),
            ("F1 0", "F1 nan", 6),
        ] {
            let text = J0437.replace(from, to);
            let e = parse_par(&text, "p.par").unwrap_err();
            match &e {
                ParError::BadValue { line: l, .. } => assert_eq!(*l, line, "{e}"),
                _ => panic!("{to}: {e:?}"),
            }
            assert!(e.to_string().contains(&format!("line {line}")), "{e}");
        }
        let e = parse_par(&J0437.replace("F0 173.7015806843842278964739", "F0"), "p").unwrap_err();
        assert!(matches!(e, ParError::MissingValue { line: 5, .. }), "{e:?}");
        let e = parse_par(&format!("{J0437}F0 1.0\n"), "p").unwrap_err();
        assert!(
            matches!(
                e,
                ParError::Duplicate {
                    first_line: 5,
                    line: 16,
                    ..
                }
            ),
            "{e:?}"
        );
    }

    #[test]
    fn binary_model_is_an_error_or_a_warning() {
        let text = format!("{J0437}BINARY DD\nPB 5.741 1 1e-9\nA1 3.36 1\nDM 2.64\nPMRA 121.4\nF2 1e-27\nGLEP_1 55000\nDMX_0001 1e-3\nPX 6.4\nJUMP -fe L 1e-6 1\n");
        let e = parse_par(&text, "j0437.par").unwrap_err();
        let ParError::Unmodelled { items, .. } = &e else {
            panic!("{e:?}");
        };
        let kinds: Vec<_> = items.iter().map(|u| u.kind).collect();
        use UnmodelledKind::*;
        assert_eq!(
            kinds,
            [
                BinaryModel,
                BinaryModel,
                BinaryModel,
                Dispersion,
                ProperMotion,
                SpinDerivative,
                Glitch,
                Dispersion,
                Parallax,
                Jump,
            ]
        );
        assert_eq!(items[0].line, Some(16));
        let msg = e.to_string();
        assert!(msg.contains("line 16: BINARY DD (binary orbit)"), "{msg}");
        assert!(msg.contains("allow_unmodelled"), "{msg}");

        let p = parse_par_with(
            &text,
            "j0437.par",
            ParOptions {
                allow_unmodelled: true,
            },
        )
        .unwrap();
        assert_eq!(p.unmodelled.len(), 10);
        assert!(p.to_source().is_ok());
    }

    #[test]
    fn units_and_ecliptic_frame_are_checked() {
        let tcb = J0437.replace("UNITS TDB", "UNITS TCB");
        let e = parse_par(&tcb, "p").unwrap_err();
        assert!(
            matches!(&e, ParError::Unmodelled { items, .. } if items[0].kind == UnmodelledKind::Units),
            "{e:?}"
        );
        let none = J0437.replace("UNITS TDB\n", "");
        assert!(parse_par(&none, "p")
            .unwrap_err()
            .to_string()
            .contains("TCB"));

        let j1730 = PARS[0].1;
        let e = parse_par(&j1730.replace("ECL IERS2010", "ECL IERS2003"), "p").unwrap_err();
        assert!(
            matches!(e, ParError::UnsupportedEcl { line: 10, .. }),
            "{e:?}"
        );
        assert!(e.to_string().contains("IERS2010"));
        let e = parse_par(&j1730.replace("ECL IERS2010\n", ""), "p").unwrap_err();
        assert!(e.to_string().contains("add `ECL IERS2010`"), "{e}");
    }

    #[test]
    fn garbage_never_panics() {
        for text in [
            "",
            "\n\n",
            "PSR",
            "F0 1e400\nPSR x",
            "PSR x\nF0 1\nRAJ :\nDECJ 0",
            "PSR x\nF0 1\nRAJ 1:2:3:4\nDECJ 0\nUNITS TDB",
        ] {
            assert!(parse_par(text, "g").is_err(), "{text:?}");
        }
    }
}
