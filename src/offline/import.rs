//! tempo2 `.par`/`.tim` pairs → an arrivals bag.
//!
//! The i-th `.tim` belongs to the i-th `.par`. MJDs are read exactly from
//! their text ([`crate::timing`]); the clock reading is
//! `clock_s = (MJD − E) × 86400` with E the integer MJD of the earliest TOA
//! of all files (`SourceSet.clock_epoch_mjd` = E). Pulse numbers come from
//! `-pn`; sigmas from the error column (µs). The `SourceSet` keeps each F0
//! exactly as written and the spin epoch (`pepoch_mjd`; all pars must share
//! one PEPOCH, which becomes `time_origin_mjd`, scale TDB). The propagation
//! model comes from `PLANET_SHAPIRO` (the Sun always, the planets with `Y`);
//! an `EPHEM` that no loaded kernel is, is refused. The clock scale is UTC
//! for observatory TOAs (tempo2 reads site clocks as UTC), TDB for
//! barycentric ones (site `@`).
//!
//! Timing-model components the engine does not model (binary orbits, DM,
//! proper motion, ...) are an error, or warnings with `allow_unmodelled`;
//! keys that are kept but not interpreted are always warned about.

use std::path::{Path, PathBuf};

use super::output::PartialFile;
use super::{OfflineError, Progress, TOPIC_ARRIVALS, TOPIC_SOURCE_SET};
use crate::bag::{BagSummary, BagWriter, Qos, WriterOptions};
use crate::frame::NullFrame;
use crate::gravity::PropagationModel;
use crate::msg::convert::{header_at, ros_time_ns, source_set, SourceSetInfo};
use crate::msg::{PulseArrival, SourceSet};
use crate::params::PropagationSetup;
use crate::timing::{load_pairs, toa_timescale, LoadError, ParError, ParOptions};

/// Options of an import.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ImportOptions {
    /// Turn unmodelled timing-model components into warnings.
    pub allow_unmodelled: bool,
    /// `header.frame_id` of the arrivals (default `receiver`).
    pub receiver_frame_id: Option<String>,
    /// The kernels the data will be solved with: a `.par` whose `EPHEM` none
    /// of them is, is refused (default: the embedded DE421).
    pub ephemeris: PropagationSetup,
    /// Declare this propagation model instead of the one the `.par` files
    /// imply (for TOAs made without the delay the pars say).
    pub declare: Option<PropagationModel>,
}

/// What an import did.
#[derive(Clone, Debug, PartialEq)]
pub struct ImportSummary {
    /// Warnings (unmodelled components allowed, uninterpreted keys).
    pub warnings: Vec<String>,
    /// The clock epoch E (integer MJD).
    pub epoch_mjd: i64,
    /// The bag written.
    pub bag: BagSummary,
}

/// Imports `(par, tim)` pairs into the bag `out` (via `out.partial`).
pub fn import_tim(
    pairs: &[(PathBuf, PathBuf)],
    out: &Path,
    opts: &ImportOptions,
    progress: Progress,
) -> Result<ImportSummary, OfflineError> {
    if pairs.is_empty() {
        return Err(OfflineError::Input(
            "give at least one --par FILE --tim FILE pair (four or more sources make a fix)".into(),
        ));
    }
    let popts = ParOptions {
        allow_unmodelled: opts.allow_unmodelled,
    };
    let (pars, tims, set) = load_pairs(pairs, popts).map_err(|e| match e {
        LoadError::Par(p @ ParError::Unmodelled { .. }) => OfflineError::Input(format!(
            "{p}\n(import-tim: pass --allow-unmodelled to import anyway, with these as warnings; the fixes will then be biased by what is not modelled)"
        )),
        other => other.into(),
    })?;
    let mut warnings = Vec::new();
    for p in &pars {
        for u in &p.unmodelled {
            warnings.push(format!(
                "{}: {u} is not modelled by the engine (allowed by --allow-unmodelled)",
                p.origin
            ));
        }
        for l in &p.unhandled {
            warnings.push(format!(
                "{}: line {}: {} {} is not interpreted",
                p.origin, l.line, l.key, l.value
            ));
        }
    }
    let pepoch = pars[0].pepoch_mjd;
    if let Some(p) = pars.iter().find(|p| p.pepoch_mjd != pepoch) {
        return Err(OfflineError::Input(format!(
            "{} has PEPOCH {}, but {} has {}; the engine counts every source's phase from one spin epoch: give the pars a common PEPOCH",
            p.origin,
            p.pepoch_text.as_deref().unwrap_or("(none)"),
            pars[0].origin,
            pars[0].pepoch_text.as_deref().unwrap_or("(none)")
        )));
    }
    // The pulse numbers mean what the timing model says only under its
    // propagation model and ephemeris.
    let model = pars[0].propagation_model;
    if let Some(p) = pars.iter().find(|p| p.propagation_model != model) {
        return Err(OfflineError::Input(format!(
            "{} implies propagation model {} (PLANET_SHAPIRO), but {} implies {}; one SourceSet declares one model: give the pars the same PLANET_SHAPIRO",
            p.origin, p.propagation_model, pars[0].origin, model
        )));
    }
    for p in &pars {
        if let Some(e) = &p.ephem {
            opts.ephemeris
                .check_ephem(e, &p.origin)
                .map_err(OfflineError::Input)?;
        }
    }
    let frame = NullFrame::new(set.sources.clone()).map_err(|e| {
        OfflineError::Input(format!("the .par sources do not make a null frame: {e}"))
    })?;
    let first = set
        .arrivals
        .first()
        .ok_or_else(|| OfflineError::Input("the .tim files hold no TOAs".into()))?
        .clock;
    let info = SourceSetInfo {
        clock_epoch_mjd: set.epoch_mjd.to_string(),
        clock_timescale: Some(toa_timescale(&tims)),
        time_origin_mjd: pars[0].pepoch_text.clone().unwrap_or_default(),
        time_scale: "TDB".into(),
        propagation_model: opts.declare.unwrap_or(model),
    };
    let mut msg: SourceSet = source_set(&frame, &info, first, "icrs");
    for (d, p) in msg.sources.iter_mut().zip(&pars) {
        d.f0_hz_text = p.f0_text.clone();
        d.pepoch_mjd = p.pepoch_text.clone().unwrap_or_default();
    }

    let part = PartialFile::new(out)?;
    let wopts = WriterOptions {
        recorded_name: Some(part.target_name()),
        ..WriterOptions::deterministic()
    };
    let mut w = BagWriter::create_with(part.path(), wopts)?;
    let ts = w.add_topic::<SourceSet>(TOPIC_SOURCE_SET, Qos::LATCHED)?;
    let ta = w.add_topic::<PulseArrival>(TOPIC_ARRIVALS, Qos::DEFAULT)?;
    let t0 = ros_time_ns(first);
    w.write(&ts, t0, t0, &msg)?;
    let rx = opts.receiver_frame_id.as_deref().unwrap_or("receiver");
    let total = set.arrivals.len() as u64;
    for (n, a) in set.arrivals.iter().enumerate() {
        let name = &frame.sources()[a.source.0].name;
        let m = PulseArrival::from_arrival(a, name, header_at(a.clock, rx))?;
        let lt = ros_time_ns(a.clock);
        w.write(&ta, lt, lt, &m)?;
        if n % 8192 == 0 {
            progress(n as u64, total);
        }
    }
    progress(total, total);
    let bag = w.finish()?;
    part.commit()?;
    Ok(ImportSummary {
        warnings,
        epoch_mjd: set.epoch_mjd,
        bag,
    })
}
