//! Why a `.par` text was refused, and the unmodelled components it holds.

use std::fmt;

use thiserror::Error;

use crate::source::SourceError;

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
    /// The phase reference (TZRMJD at TZRSITE, frequency TZRFRQ) is not
    /// PEPOCH at the solar-system barycentre, where the engine counts pulse
    /// numbers from.
    #[error("{origin}: line {line}: {key} {value} {why}: pulse numbers would not be counted from PEPOCH at the SSB; re-reference the timing model (tempo2/PINT) so that TZRMJD = PEPOCH, TZRSITE = @ and TZRFRQ = inf")]
    PhaseReference {
        /// Where the text came from.
        origin: String,
        /// 1-based line number.
        line: usize,
        /// TZRMJD, TZRSITE or TZRFRQ.
        key: &'static str,
        /// The value as written.
        value: String,
        /// What is wrong with it.
        why: String,
    },
    /// F1 != 0, but the file does not say that pulse numbers count from
    /// PEPOCH at the SSB, the only reference for which F1 is modelled.
    #[error("{origin}: F1 {f1} is not zero but there is no {missing} line; F1 is modelled only for pulse numbers counted from PEPOCH at the SSB: add `TZRMJD <PEPOCH>` and `TZRSITE @` if that is where they count from, else re-reference the timing model (tempo2/PINT) so that TZRMJD = PEPOCH and TZRSITE = @")]
    SpinDownUnreferenced {
        /// Where the text came from.
        origin: String,
        /// F1 as written.
        f1: String,
        /// TZRMJD or TZRSITE.
        missing: &'static str,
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

impl ParError {
    /// A [`ParError::BadValue`].
    pub(super) fn bad_value(origin: &str, line: usize, key: &str, value: &str, why: &str) -> Self {
        ParError::BadValue {
            origin: origin.to_string(),
            line,
            key: key.to_string(),
            value: value.to_string(),
            why: why.to_string(),
        }
    }

    /// A [`ParError::MissingPosition`].
    pub(super) fn missing_position(origin: &str, what: &str) -> Self {
        ParError::MissingPosition {
            origin: origin.to_string(),
            what: what.to_string(),
        }
    }
}
