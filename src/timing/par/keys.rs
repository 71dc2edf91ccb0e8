//! Which group a key belongs to: interpreted, harmless, unmodelled (always
//! or unless zero), or unknown.

use super::error::UnmodelledKind;

/// Keys whose value the parser reads (each may appear once).
pub(super) const INTERPRETED: &[&str] = &[
    "PSR",
    "PSRJ",
    "PSRB",
    "F0",
    "F1",
    "PEPOCH",
    "RAJ",
    "DECJ",
    "ELONG",
    "ELAT",
    "LAMBDA",
    "BETA",
    "ECL",
    "UNITS",
    "TZRMJD",
    "TZRSITE",
    "TZRFRQ",
    "EPHEM",
    "PLANET_SHAPIRO",
];

/// The interpreted name of a key: LAMBDA/BETA are PINT's aliases of
/// ELONG/ELAT.
pub(super) fn canonical(key: &str) -> &str {
    match key {
        "LAMBDA" => "ELONG",
        "BETA" => "ELAT",
        k => k,
    }
}

/// Keys that are understood and do not affect this engine, whatever their
/// value.
const HARMLESS: &[&str] = &[
    "POSEPOCH",
    "DMEPOCH",
    "EPHVER",
    "CLOCK",
    "CLK",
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

/// True for keys that are understood and have no effect on this engine.
pub(super) fn is_harmless(key: &str) -> bool {
    HARMLESS.contains(&key) || key.starts_with("DMXR1_") || key.starts_with("DMXR2_")
}

/// Binary-model parameter names (also matched with a `_n` companion suffix).
const BINARY: &[&str] = &[
    "BINARY", "PB", "PBDOT", "A1", "A1DOT", "XDOT", "T0", "TASC", "OM", "OMDOT", "ECC", "E",
    "EDOT", "EPS1", "EPS2", "EPS1DOT", "EPS2DOT", "GAMMA", "SINI", "M2", "MTOT", "KIN", "KOM",
    "H3", "H4", "STIG", "VARSIGMA", "SHAPMAX", "DR", "DTH", "DTHETA", "XPBDOT", "A0", "B0", "BP",
    "BPP", "XOMDOT", "AFAC", "ORBPX", "LNEDOT",
];

/// True if `key` is `prefix` followed by one or more digits.
fn digits_after(key: &str, prefix: &str) -> bool {
    key.strip_prefix(prefix)
        .is_some_and(|r| !r.is_empty() && r.bytes().all(|b| b.is_ascii_digit()))
}

/// Keys that are harmless when zero and unmodelled otherwise.
pub(super) fn zero_or(key: &str) -> Option<UnmodelledKind> {
    // (DMX itself is the bin width; the DMX_nnnn values are the offsets.)
    if key == "DM" || digits_after(key, "DM") || key.starts_with("DMX_") {
        return Some(UnmodelledKind::Dispersion);
    }
    if matches!(key, "NE_SW" | "NE1AU" | "SOLARN0") {
        return Some(UnmodelledKind::Dispersion);
    }
    if matches!(
        key,
        "PMRA" | "PMDEC" | "PMELONG" | "PMELAT" | "PMLAMBDA" | "PMBETA" | "PMRV"
    ) {
        return Some(UnmodelledKind::ProperMotion);
    }
    if key == "PX" {
        return Some(UnmodelledKind::Parallax);
    }
    let spin_order = key.strip_prefix('F').and_then(|r| r.parse::<u32>().ok());
    if digits_after(key, "F") && spin_order.is_some_and(|n| n >= 2) {
        return Some(UnmodelledKind::SpinDerivative);
    }
    None
}

/// Keys that are unmodelled whatever their value.
pub(super) fn always_unmodelled(key: &str) -> Option<UnmodelledKind> {
    let base = match key.rsplit_once('_') {
        Some((b, n)) if !n.is_empty() && n.bytes().all(|c| c.is_ascii_digit()) => b,
        _ => key,
    };
    if BINARY.contains(&key) || BINARY.contains(&base) || digits_after(key, "FB") {
        return Some(UnmodelledKind::BinaryModel);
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
