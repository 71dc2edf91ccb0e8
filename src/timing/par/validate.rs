//! Checks over the whole file: the time units, and whether the unmodelled
//! components may be returned as warnings.

use super::error::{ParError, Unmodelled, UnmodelledKind};
use super::lex::Keys;
use super::ParOptions;

/// Units other than TDB (or no UNITS line: tempo2 then assumes TCB) are
/// unmodelled.
pub(super) fn units(keys: &Keys, unmodelled: &mut Vec<Unmodelled>) {
    let (line, value) = match keys.get("UNITS") {
        Some((_, u)) if u.eq_ignore_ascii_case("TDB") => return,
        Some((l, u)) => (Some(l), u.to_string()),
        None => (None, String::new()),
    };
    unmodelled.push(Unmodelled {
        line,
        key: "UNITS".into(),
        value,
        kind: UnmodelledKind::Units,
    });
}

/// Sorts the unmodelled components into file order (missing lines last)
/// and refuses them unless `opts` allows them.
pub(super) fn unmodelled_allowed(
    origin: &str,
    unmodelled: &mut Vec<Unmodelled>,
    opts: ParOptions,
) -> Result<(), ParError> {
    if unmodelled.is_empty() || opts.allow_unmodelled {
        return Ok(());
    }
    unmodelled.sort_by_key(|u| u.line.unwrap_or(usize::MAX));
    Err(ParError::Unmodelled {
        origin: origin.to_string(),
        items: std::mem::take(unmodelled),
    })
}
