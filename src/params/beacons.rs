//! `sources.*` for beacons: a source whose `sources.direction_frame` entry
//! is `beacon` gets its world-line from `sources.beacon_orbit` (a body for
//! Keplerian elements, `earth-site`, or `spk:<NAIF id>`) and
//! `sources.beacon_elements` (six numbers per source), its clock from
//! `sources.beacon_clock` (offset and rate, two per source), with t = 0 at
//! `sources.time_origin_mjd` (TDB; also the elements' epoch). Everything is
//! checked here, at configuration time: a beacon that describes no orbit,
//! leaves its kernel's span or whose light time cannot converge is refused.

use std::sync::Arc;

use super::ParamError;
use crate::beacon::{
    Beacon, BeaconClock, BeaconContext, CentralBody, OrbitElements, WorldLineSpec,
};
use crate::dd::Dd;
use crate::ephemeris::Ephemeris;
use crate::source::Source;
use crate::timescale::Tdb;

/// Coordinate-time span a configured beacon is checked over, s after the
/// time origin (two days: a navigation session; longer runs use a later
/// origin).
pub const BEACON_SPAN_S: (f64, f64) = (-60.0, 2.0 * 86_400.0);

/// The shared context of a parameter file's beacons.
pub fn context(
    origin_mjd: &str,
    ephemeris: Arc<Ephemeris>,
) -> Result<Arc<BeaconContext>, ParamError> {
    let origin = Tdb::from_mjd_text(origin_mjd).map_err(|e| ParamError::Invalid {
        name: "sources.time_origin_mjd".into(),
        value: format!("{origin_mjd:?}"),
        allowed: format!("a TDB MJD as decimal text, e.g. \"60800\" ({e})"),
    })?;
    Ok(Arc::new(BeaconContext::cislunar(ephemeris, origin)))
}

/// Beacon `k` of the parameter file.
#[allow(clippy::too_many_arguments)]
pub fn beacon_source(
    k: usize,
    name: &str,
    period_s: f64,
    orbit: &str,
    elements: &[f64],
    clock: &[f64],
    ctx: &Arc<BeaconContext>,
    kernels: &[Vec<u8>],
) -> Result<Source, ParamError> {
    let bad = |what: String| ParamError::Source(format!("sources[{k}] ({name}): {what}"));
    let spec = if let Some(id) = orbit.strip_prefix("spk:") {
        let naif_id = id.trim().parse::<i32>().map_err(|_| {
            bad(format!(
                "sources.beacon_orbit {orbit:?}: spk:<NAIF id> needs an integer id"
            ))
        })?;
        WorldLineSpec::Spk { naif_id }
    } else if orbit == "earth-site" {
        WorldLineSpec::EarthSite {
            ecef_m: [elements[0], elements[1], elements[2]],
        }
    } else {
        let central = CentralBody::by_name(orbit).ok_or_else(|| {
            bad(format!(
                "sources.beacon_orbit {orbit:?} must be earth, moon, mars, sun, earth-site or spk:<NAIF id>"
            ))
        })?;
        WorldLineSpec::Kepler {
            central,
            elements: OrbitElements {
                a_m: elements[0],
                e: elements[1],
                i_rad: elements[2].to_radians(),
                raan_rad: elements[3].to_radians(),
                argp_rad: elements[4].to_radians(),
                mean_anomaly_rad: elements[5].to_radians(),
                epoch: ctx.time_origin,
            },
        }
    };
    let clock = BeaconClock {
        period_s,
        epoch_s: Dd::ZERO,
        offset_s: Dd::from_f64(clock[0]),
        rate: clock[1],
    };
    let refs: Vec<&[u8]> = kernels.iter().map(Vec::as_slice).collect();
    let b = Beacon::new(
        name,
        spec,
        clock,
        ctx.clone(),
        &refs,
        BEACON_SPAN_S.0,
        BEACON_SPAN_S.1,
    )
    .map_err(|e| bad(e.to_string()))?;
    Source::beacon(b).map_err(|e| bad(e.to_string()))
}
