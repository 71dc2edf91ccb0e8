//! The sky position: RAJ/DECJ (sexagesimal) or ELONG/ELAT (degrees, with
//! `ECL IERS2010`), in one system only.

use std::f64::consts::{FRAC_PI_2, PI};

use crate::dd::Dd;
use crate::source::Direction;

use super::error::{ParError, Unmodelled, UnmodelledKind};
use super::lex::{number, Keys};

/// The direction; a missing `ECL` line is pushed to `unmodelled`.
pub(super) fn direction(
    keys: &Keys,
    origin: &str,
    unmodelled: &mut Vec<Unmodelled>,
) -> Result<Direction, ParError> {
    let eq = (keys.get("RAJ"), keys.get("DECJ"));
    let ecl = (keys.get("ELONG"), keys.get("ELAT"));
    let any_eq = eq.0.or(eq.1);
    let any_ecl = ecl.0.or(ecl.1);
    if let (Some(_), Some((l, _))) = (any_eq, any_ecl) {
        return Err(ParError::ConflictingPosition {
            origin: origin.to_string(),
            line: l,
            key: keys.key_at(l).unwrap_or_default().to_string(),
            other: "RAJ/DECJ".into(),
        });
    }
    match (eq, ecl) {
        ((Some(ra), Some(dec)), _) => equatorial(origin, ra, dec),
        ((Some(_), None), _) => Err(ParError::missing_position(origin, "RAJ without DECJ")),
        ((None, Some(_)), _) => Err(ParError::missing_position(origin, "DECJ without RAJ")),
        (_, (Some(lon), Some(lat))) => {
            let d = ecliptic(origin, lon, lat)?;
            ecliptic_frame(keys, origin, unmodelled)?;
            Ok(d)
        }
        (_, (Some(_), None)) => Err(ParError::missing_position(origin, "ELONG without ELAT")),
        (_, (None, Some(_))) => Err(ParError::missing_position(origin, "ELAT without ELONG")),
        _ => Err(ParError::missing_position(
            origin,
            "no position (RAJ/DECJ or ELONG/ELAT)",
        )),
    }
}

/// RAJ `hh:mm:ss.s` in 0h..24h, DECJ `±dd:mm:ss.s` within ±90°.
fn equatorial(
    origin: &str,
    (lr, ra): (usize, &str),
    (ld, dec): (usize, &str),
) -> Result<Direction, ParError> {
    let ra_rad = parse_sexagesimal(ra, false)
        .map(|h| h * (PI / 12.0))
        .map_err(|why| ParError::bad_value(origin, lr, "RAJ", ra, &why))?;
    if !(0.0..2.0 * PI).contains(&ra_rad) {
        let why = "right ascension must be in 0h..24h";
        return Err(ParError::bad_value(origin, lr, "RAJ", ra, why));
    }
    let dec_rad = parse_sexagesimal(dec, true)
        .map(f64::to_radians)
        .map_err(|why| ParError::bad_value(origin, ld, "DECJ", dec, &why))?;
    if dec_rad.abs() > FRAC_PI_2 {
        let why = "declination must be within ±90°";
        return Err(ParError::bad_value(origin, ld, "DECJ", dec, why));
    }
    Ok(Direction::RaDec { ra_rad, dec_rad })
}

/// ELONG/ELAT in decimal degrees, the latitude within ±90°.
fn ecliptic(
    origin: &str,
    (ll, lon): (usize, &str),
    (lb, lat): (usize, &str),
) -> Result<Direction, ParError> {
    let deg = |l: usize, k: &str, t: &str| {
        number(t)
            .map(Dd::to_f64)
            .filter(|v| v.is_finite())
            .ok_or_else(|| ParError::bad_value(origin, l, k, t, "expected decimal degrees"))
    };
    let lon_deg = deg(ll, "ELONG", lon)?;
    let lat_deg = deg(lb, "ELAT", lat)?;
    if lat_deg.abs() > 90.0 {
        let why = "ecliptic latitude must be within ±90°";
        return Err(ParError::bad_value(origin, lb, "ELAT", lat, why));
    }
    Ok(Direction::Ecliptic {
        lon_rad: lon_deg.to_radians(),
        lat_rad: lat_deg.to_radians(),
    })
}

/// Only `ECL IERS2010` is supported; no `ECL` line is unmodelled (tempo2
/// and PINT assume different frames then).
fn ecliptic_frame(
    keys: &Keys,
    origin: &str,
    unmodelled: &mut Vec<Unmodelled>,
) -> Result<(), ParError> {
    match keys.get("ECL") {
        Some((_, v)) if v.eq_ignore_ascii_case("IERS2010") => Ok(()),
        Some((l, v)) => Err(ParError::UnsupportedEcl {
            origin: origin.to_string(),
            line: l,
            value: v.to_string(),
        }),
        None => {
            unmodelled.push(Unmodelled {
                line: None,
                key: "ECL".into(),
                value: String::new(),
                kind: UnmodelledKind::EclipticFrame,
            });
            Ok(())
        }
    }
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
