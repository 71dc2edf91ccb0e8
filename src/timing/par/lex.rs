//! Line lexing: `KEY VALUE [FIT_FLAG] [UNCERTAINTY]` lines sorted into the
//! interpreted keys (first value and line, each key once), the unmodelled
//! components and the lines kept verbatim.

use crate::dd::Dd;

use super::error::{ParError, Unmodelled};
use super::keys::{always_unmodelled, canonical, is_harmless, zero_or, INTERPRETED};
use super::ParLine;

/// The interpreted keys, each with its line and first value token.
#[derive(Default)]
pub(super) struct Keys {
    entries: Vec<(String, usize, String)>,
}

impl Keys {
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

    /// The line and value of `key` (canonical, upper case), if given.
    pub(super) fn get(&self, key: &str) -> Option<(usize, &str)> {
        self.entries
            .iter()
            .find(|(k, _, _)| k == key)
            .map(|(_, l, v)| (*l, v.as_str()))
    }

    /// The (canonical) key given on `line`.
    pub(super) fn key_at(&self, line: usize) -> Option<&str> {
        self.entries
            .iter()
            .find(|(_, l, _)| *l == line)
            .map(|(k, _, _)| k.as_str())
    }
}

/// A lexed `.par` text.
#[derive(Default)]
pub(super) struct Lexed {
    /// The interpreted keys.
    pub keys: Keys,
    /// Unmodelled components, in file order.
    pub unmodelled: Vec<Unmodelled>,
    /// Lines kept verbatim.
    pub unhandled: Vec<ParLine>,
}

/// One non-comment line split into its key and the tokens after it.
struct Line<'a> {
    number: usize,
    key_raw: &'a str,
    key: String,
    rest: Vec<&'a str>,
}

impl Line<'_> {
    fn value(&self, origin: &str) -> Result<&str, ParError> {
        self.rest
            .first()
            .copied()
            .ok_or_else(|| ParError::MissingValue {
                origin: origin.to_string(),
                line: self.number,
                key: self.key_raw.to_string(),
            })
    }
}

/// Sorts every line of `text` into [`Lexed`].
pub(super) fn lex(text: &str, origin: &str) -> Result<Lexed, ParError> {
    let mut out = Lexed::default();
    for (idx, raw) in text.lines().enumerate() {
        let mut toks = raw.split_whitespace();
        let Some(key_raw) = toks.next() else {
            continue;
        };
        if key_raw.starts_with('#') || key_raw == "C" || key_raw == "c" {
            continue;
        }
        let line = Line {
            number: idx + 1,
            key_raw,
            key: key_raw.to_ascii_uppercase(),
            rest: toks.collect(),
        };
        if INTERPRETED.contains(&line.key.as_str()) {
            let v = line.value(origin)?;
            out.keys
                .insert(origin, canonical(&line.key), line.number, v)?;
        } else {
            classify(&line, origin, &mut out)?;
        }
    }
    Ok(out)
}

/// A key that is not interpreted: unmodelled, harmless or kept verbatim.
fn classify(line: &Line<'_>, origin: &str, out: &mut Lexed) -> Result<(), ParError> {
    let unmodelled = |value: String, kind| Unmodelled {
        line: Some(line.number),
        key: line.key_raw.to_string(),
        value,
        kind,
    };
    if let Some(kind) = always_unmodelled(&line.key) {
        out.unmodelled.push(unmodelled(line.rest.join(" "), kind));
    } else if let Some(kind) = zero_or(&line.key) {
        let v = line.value(origin)?;
        let x = number(v).ok_or_else(|| {
            ParError::bad_value(
                origin,
                line.number,
                line.key_raw,
                v,
                "expected a decimal number",
            )
        })?;
        if x.hi != 0.0 {
            out.unmodelled.push(unmodelled(v.to_string(), kind));
        }
    } else if !is_harmless(&line.key) {
        out.unhandled.push(ParLine {
            line: line.number,
            key: line.key_raw.to_string(),
            value: line.rest.join(" "),
        });
    }
    Ok(())
}

/// A decimal number (tempo2 also writes `1.0D-12`), at ~32 digits. Refuses
/// absurd exponents up front, so that hostile text cannot make
/// [`Dd::parse_decimal`] loop for long.
pub(super) fn number(text: &str) -> Option<Dd> {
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
