//! tempo2 `.par` (timing model) text → [`ParFile`].
//!
//! Only what a positioning engine can use is interpreted: the name, the spin
//! frequency F0 (kept to ~32 digits, parsed straight from the text), F1, the
//! spin epoch, the phase reference (TZRMJD/TZRSITE/TZRFRQ, which must put
//! pulse 0 at PEPOCH at the barycentre, where the engine counts pulse
//! numbers from: [`ParError::PhaseReference`]) and the sky position
//! (RAJ/DECJ or ELONG/ELAT with `ECL IERS2010`), and the light propagation
//! (`PLANET_SHAPIRO`, `EPHEM`: [`ParFile::propagation_model`]). Every line is `KEY VALUE [FIT_FLAG] [UNCERTAINTY]`; the
//! trailing columns are tolerated and ignored.
//!
//! Keys fall into four groups:
//! * interpreted (above);
//! * known and harmless for this engine (POSEPOCH, CLOCK, ...,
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

mod astrometry;
mod error;
mod keys;
mod lex;
mod propagation;
mod reference;
mod spin;
mod validate;

#[cfg(test)]
mod tests;

use crate::dd::Dd;
use crate::gravity::PropagationModel;
use crate::source::{Direction, Source, SpinModel};

pub use error::{ParError, Unmodelled, UnmodelledKind};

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
    /// Spin-down F1, Hz/s (0 when absent). Non-zero only in a file whose
    /// TZRMJD = PEPOCH at TZRSITE `@`: the engine models F1
    /// ([`Source::linear_phase_correction`] inverts `f0 s + f1 s^2 / 2`, `s`
    /// the emission time since PEPOCH) only for pulse numbers counted from
    /// PEPOCH at the SSB ([`ParError::SpinDownUnreferenced`]).
    pub f1: f64,
    /// Spin epoch PEPOCH (MJD, TDB), if given.
    pub pepoch_mjd: Option<Dd>,
    /// PEPOCH exactly as written.
    pub pepoch_text: Option<String>,
    /// Sky position: [`Direction::RaDec`] from RAJ/DECJ or
    /// [`Direction::Ecliptic`] from ELONG/ELAT.
    pub direction: Direction,
    /// The gravitational delays the pulse numbers include: `PLANET_SHAPIRO
    /// Y` → [`PropagationModel::SunPlanets`], else the Sun (tempo2 and PINT
    /// always apply it).
    pub propagation_model: PropagationModel,
    /// `EPHEM` in upper case (e.g. `DE421`), if given.
    pub ephem: Option<String>,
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

/// Parses `.par` text with options.
pub fn parse_par_with(text: &str, origin: &str, opts: ParOptions) -> Result<ParFile, ParError> {
    let lex::Lexed {
        keys,
        mut unmodelled,
        unhandled,
    } = lex::lex(text, origin)?;
    let name = pulsar_name(&keys, origin)?;
    let spin = spin::spin(&keys, origin)?;
    reference::check(&keys, origin, &spin)?;
    validate::units(&keys, &mut unmodelled);
    let direction = astrometry::direction(&keys, origin, &mut unmodelled)?;
    let propagation_model = propagation::model(&keys, origin)?;
    let ephem = propagation::ephem(&keys);
    validate::unmodelled_allowed(origin, &mut unmodelled, opts)?;
    let par = ParFile {
        origin: origin.to_string(),
        name,
        f0: spin.f0,
        f0_text: spin.f0_text,
        f1: spin.f1,
        pepoch_mjd: spin.pepoch_mjd,
        pepoch_text: spin.pepoch_text,
        direction,
        propagation_model,
        ephem,
        unmodelled,
        unhandled,
    };
    // Validate once, so that a parsed ParFile always makes a source.
    par.to_source()?;
    Ok(par)
}

/// PSRJ if given, else PSR, else PSRB.
fn pulsar_name(keys: &lex::Keys, origin: &str) -> Result<String, ParError> {
    ["PSRJ", "PSR", "PSRB"]
        .iter()
        .find_map(|k| keys.get(k))
        .map(|(_, v)| v.to_string())
        .ok_or_else(|| ParError::MissingKey {
            origin: origin.to_string(),
            key: "PSR",
            hint: "add `PSR <name>` (or PSRJ)",
        })
}
