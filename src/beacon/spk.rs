//! A beacon whose world-line is a segment of an SPK kernel (a mission's own
//! kernel), chosen by NAIF id, read by ANISE. The clock of an SPK beacon
//! ticks TDB (its proper-time lag is left to the clock rate): a kernel gives
//! positions, not the potential along them.

use std::fmt;
use std::sync::Arc;

use anise::almanac::Almanac;
use anise::constants::frames::SSB_J2000;
use anise::frames::Frame;
use anise::naif::SPK;
use nalgebra::Vector3;

use super::error::BeaconError;
use super::state::BeaconState;
use crate::dd::Dd;
use crate::timescale::Tdb;

/// One target of a loaded kernel.
#[derive(Clone)]
pub struct SpkSegment {
    /// The target's NAIF id.
    pub naif_id: i32,
    /// What was loaded (for messages).
    pub label: String,
    almanac: Arc<Almanac>,
    start: Tdb,
    end: Tdb,
}

impl fmt::Debug for SpkSegment {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("SpkSegment")
            .field("naif_id", &self.naif_id)
            .field("label", &self.label)
            .finish()
    }
}

impl PartialEq for SpkSegment {
    fn eq(&self, o: &SpkSegment) -> bool {
        self.naif_id == o.naif_id && self.label == o.label
    }
}

fn to_tdb(e: hifitime::Epoch) -> Tdb {
    let ns = e.to_et_duration().total_nanoseconds();
    Tdb::from_seconds_since_j2000(Dd::from_i128(ns) / Dd::from_f64(1e9))
}

impl SpkSegment {
    /// Loads `kernels` (bytes; later ones take precedence) and checks that
    /// `naif_id` is covered over `[from, to]` TDB, all the way to the SSB.
    pub fn new(
        name: &str,
        label: &str,
        kernels: &[&[u8]],
        naif_id: i32,
        from: Tdb,
        to: Tdb,
    ) -> Result<SpkSegment, BeaconError> {
        let mut almanac = Almanac::default();
        for (k, bytes) in kernels.iter().enumerate() {
            if bytes.len() < 1024 || &bytes[..7] != b"DAF/SPK" {
                return Err(BeaconError::BadKernel {
                    name: name.to_string(),
                    why: format!("kernel #{} does not start with a DAF/SPK record", k + 1),
                });
            }
            let spk = SPK::parse(*bytes).map_err(|e| BeaconError::BadKernel {
                name: name.to_string(),
                why: e.to_string(),
            })?;
            almanac = almanac.with_spk_as(spk, Some(format!("{k}: {label}")));
        }
        let (s, e) = almanac
            .spk_domain(naif_id)
            .map_err(|e| BeaconError::NoSegment {
                name: name.to_string(),
                naif_id,
                why: e.to_string(),
            })?;
        let (start, end) = (to_tdb(s), to_tdb(e));
        let seg = SpkSegment {
            naif_id,
            label: label.to_string(),
            almanac: Arc::new(almanac),
            start,
            end,
        };
        if from < start || to > end {
            return Err(BeaconError::OutOfSpan {
                name: name.to_string(),
                from: from.to_string(),
                to: to.to_string(),
                span: format!("{start} .. {end} for NAIF {naif_id}"),
            });
        }
        // The whole chain to the SSB must answer at both ends.
        seg.state(name, from)?;
        seg.state(name, to)?;
        Ok(seg)
    }

    /// SSB-centred state at `tdb`.
    pub fn state(&self, name: &str, tdb: Tdb) -> Result<BeaconState, BeaconError> {
        if tdb < self.start || tdb > self.end {
            return Err(BeaconError::OutOfSpan {
                name: name.to_string(),
                from: tdb.to_string(),
                to: tdb.to_string(),
                span: format!("{} .. {} for NAIF {}", self.start, self.end, self.naif_id),
            });
        }
        let st = self
            .almanac
            .translate_geometric(
                Frame::from_ephem_j2000(self.naif_id),
                SSB_J2000,
                tdb.to_et_epoch(),
            )
            .map_err(|e| BeaconError::NoSegment {
                name: name.to_string(),
                naif_id: self.naif_id,
                why: e.to_string(),
            })?;
        let r = st.radius_km * 1e3;
        let v = st.velocity_km_s * 1e3;
        Ok(BeaconState {
            pos_m: [Dd::from_f64(r[0]), Dd::from_f64(r[1]), Dd::from_f64(r[2])],
            vel_m_s: Vector3::new(v[0], v[1], v[2]),
            acc_m_s2: Vector3::zeros(),
        })
    }
}
