//! The phase reference: TZRMJD, TZRSITE and TZRFRQ say where pulse 0 is.
//!
//! The engine counts pulse numbers from PEPOCH at the solar-system
//! barycentre: an absolute fix reads a source's phase as `f_N · r` with `r`
//! from the barycentre at the spin epoch, and F1 is undone by
//! [`Source::linear_phase_correction`](crate::source::Source::linear_phase_correction),
//! which inverts `phi = f0 s + f1 s^2 / 2` with `s` the emission time since
//! PEPOCH. A timing model whose pulse 0 is elsewhere (another epoch, a
//! topocentric site, a dispersed arrival at a finite frequency) would shift
//! every phase by a fraction of a cycle and bend F1's correction, so it is
//! refused. With F1 = 0 a file without TZR lines is accepted (the phase is
//! linear, and `-pn` pulse numbers are taken as counted from PEPOCH at the
//! SSB); with F1 != 0 the file must say so: TZRMJD = PEPOCH and TZRSITE at
//! the SSB.

use super::error::ParError;
use super::lex::{number, Keys};
use super::spin::Spin;

/// TZRSITE codes of the barycentre (tempo2 `@`/`bat`, PINT `ssb`).
const SSB_SITES: &[&str] = &["@", "ssb", "bat"];

/// Refuses a phase reference other than PEPOCH at the SSB, and F1 != 0
/// without TZRMJD and TZRSITE.
pub(super) fn check(keys: &Keys, origin: &str, spin: &Spin) -> Result<(), ParError> {
    let refuse = |line, key, value: &str, why: String| ParError::PhaseReference {
        origin: origin.to_string(),
        line,
        key,
        value: value.to_string(),
        why,
    };
    if let Some((l, t)) = keys.get("TZRMJD") {
        let mjd = number(t).ok_or_else(|| {
            ParError::bad_value(origin, l, "TZRMJD", t, "expected an MJD such as 60795")
        })?;
        match (spin.pepoch_mjd, spin.pepoch_text.as_deref()) {
            (Some(p), Some(pt)) if p != mjd => {
                return Err(refuse(l, "TZRMJD", t, format!("differs from PEPOCH {pt}")));
            }
            (Some(_), _) => {}
            (None, _) => {
                return Err(refuse(
                    l,
                    "TZRMJD",
                    t,
                    "is given but there is no PEPOCH".into(),
                ));
            }
        }
    }
    if let Some((l, s)) = keys.get("TZRSITE") {
        if !SSB_SITES.iter().any(|b| s.eq_ignore_ascii_case(b)) {
            let why = "is not the barycentre (@, ssb or bat)".to_string();
            return Err(refuse(l, "TZRSITE", s, why));
        }
    }
    if let Some((l, f)) = keys.get("TZRFRQ") {
        let infinite = f.eq_ignore_ascii_case("inf") || number(f).is_some_and(|x| x.hi == 0.0);
        if !infinite {
            let why = "is neither 0 nor inf (a finite frequency refers to a dispersed arrival)";
            return Err(refuse(l, "TZRFRQ", f, why.into()));
        }
    }
    spin_down_referenced(keys, origin, spin)
}

/// F1 != 0 is modelled only for pulse numbers counted from PEPOCH at the
/// SSB, so the file must say that is where they count from.
fn spin_down_referenced(keys: &Keys, origin: &str, spin: &Spin) -> Result<(), ParError> {
    if spin.f1 == 0.0 {
        return Ok(());
    }
    for missing in ["TZRMJD", "TZRSITE"] {
        if keys.get(missing).is_none() {
            return Err(ParError::SpinDownUnreferenced {
                origin: origin.to_string(),
                f1: keys
                    .get("F1")
                    .map(|(_, t)| t)
                    .unwrap_or_default()
                    .to_string(),
                missing,
            });
        }
    }
    Ok(())
}
