//! The spin model: F0 (parsed straight from the text, ~32 digits), F1 and
//! the spin epoch PEPOCH.

use crate::dd::Dd;

use super::error::ParError;
use super::lex::{number, Keys};

/// F0, F1 and PEPOCH as read.
pub(super) struct Spin {
    pub f0: Dd,
    pub f0_text: String,
    pub f1: f64,
    pub pepoch_mjd: Option<Dd>,
    pub pepoch_text: Option<String>,
}

/// Reads the spin model; F1 != 0 needs a PEPOCH.
pub(super) fn spin(keys: &Keys, origin: &str) -> Result<Spin, ParError> {
    let (f0, f0_text) = f0(keys, origin)?;
    let f1 = f1(keys, origin)?;
    let (pepoch_mjd, pepoch_text) = match keys.get("PEPOCH") {
        None => (None, None),
        Some((l, t)) => {
            let v = number(t).ok_or_else(|| {
                ParError::bad_value(origin, l, "PEPOCH", t, "expected an MJD such as 60795")
            })?;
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
    Ok(Spin {
        f0,
        f0_text,
        f1,
        pepoch_mjd,
        pepoch_text,
    })
}

/// F0 in Hz (required, positive) and its text.
fn f0(keys: &Keys, origin: &str) -> Result<(Dd, String), ParError> {
    let (line, text) = keys.get("F0").ok_or_else(|| ParError::MissingKey {
        origin: origin.to_string(),
        key: "F0",
        hint: "the spin frequency is required: add `F0 <Hz>` (at least 20 significant digits)",
    })?;
    let bad = |why| ParError::bad_value(origin, line, "F0", text, why);
    let f0 = number(text).ok_or_else(|| bad("expected a decimal number of Hz"))?;
    if !(f0.hi.is_finite() && f0.hi > 0.0) {
        return Err(bad("the spin frequency must be positive"));
    }
    Ok((f0, text.to_string()))
}

/// F1 in Hz/s (0 when absent).
fn f1(keys: &Keys, origin: &str) -> Result<f64, ParError> {
    let Some((line, text)) = keys.get("F1") else {
        return Ok(0.0);
    };
    number(text)
        .map(Dd::to_f64)
        .filter(|v| v.is_finite())
        .ok_or_else(|| {
            ParError::bad_value(
                origin,
                line,
                "F1",
                text,
                "expected a finite decimal number of Hz/s",
            )
        })
}
