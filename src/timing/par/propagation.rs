//! The light-propagation keys: `PLANET_SHAPIRO` (which gravitational delays
//! the timing model's pulse numbers include) and `EPHEM` (the solar-system
//! ephemeris they were computed with).

use super::error::ParError;
use super::lex::Keys;
use crate::gravity::PropagationModel;

/// The propagation model a `.par` implies: tempo2 and PINT always apply the
/// Sun's Shapiro delay, and the planets' with `PLANET_SHAPIRO Y` (absent:
/// `N`).
pub(super) fn model(keys: &Keys, origin: &str) -> Result<PropagationModel, ParError> {
    let Some((line, v)) = keys.get("PLANET_SHAPIRO") else {
        return Ok(PropagationModel::Sun);
    };
    match v.to_ascii_uppercase().as_str() {
        "Y" | "YES" | "1" | "T" | "TRUE" => Ok(PropagationModel::SunPlanets),
        "N" | "NO" | "0" | "F" | "FALSE" => Ok(PropagationModel::Sun),
        _ => Err(ParError::bad_value(
            origin,
            line,
            "PLANET_SHAPIRO",
            v,
            "expected Y (the Sun and the planets) or N (the Sun only)",
        )),
    }
}

/// `EPHEM` in upper case (e.g. `DE421`), if given.
pub(super) fn ephem(keys: &Keys) -> Option<String> {
    keys.get("EPHEM").map(|(_, v)| v.to_ascii_uppercase())
}
