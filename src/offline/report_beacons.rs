//! The beacon plots of `report`: each beacon's range and Doppler factor at
//! every valid fix, from the fixes bag's own `SourceSet` (issue 12). A
//! beacon's geometry changes over a pass (the null frame is a function of
//! the event), so the fix errors are read next to these curves.
//!
//! Range is the geometric light path from the emission event the model
//! finds (light time from the fix's event back to the beacon's world-line)
//! to the fix; the Doppler factor is the model's D = T ∂Φ/∂t at the fix
//! (the time component of the paper's f_N, now a function of the event:
//! the beacon's clock and its motion in the barycentric frame, the
//! receiver's own motion not included), shown as (D − 1) in ppm.

use std::path::{Path, PathBuf};

use nalgebra::Vector3;

use super::fixes::read_fixes_bag;
use super::OfflineError;
use crate::frame::Event;
use crate::msg::convert::sources_from_set;
use crate::msg::NavFix;
use crate::plot::{xy_chart, Series};
use crate::source::C_M_PER_S;

/// Range and Doppler factor of one beacon at the fixes.
#[derive(Clone, Debug, PartialEq)]
pub struct BeaconTrack {
    /// Beacon name.
    pub name: String,
    /// (receiver clock since the first fix, s; range, m).
    pub range_m: Vec<(f64, f64)>,
    /// (receiver clock since the first fix, s; Doppler factor D).
    pub doppler: Vec<(f64, f64)>,
}

/// The tracks of the beacons of the fixes bag at `fixes` (empty when its
/// `SourceSet` has no beacons, or it has no `SourceSet`).
pub fn beacon_tracks(fixes: &Path) -> Result<Vec<BeaconTrack>, OfflineError> {
    let bag = read_fixes_bag(fixes)?;
    let Some(set) = bag.source_set.as_ref() else {
        return Ok(Vec::new());
    };
    let sources = sources_from_set(set)?;
    let valid: Vec<&NavFix> = bag
        .fixes
        .iter()
        .filter(|f| f.status != NavFix::INVALID)
        .collect();
    let Some(first) = valid.first() else {
        return Ok(Vec::new());
    };
    let t0 = first.epoch.to_clock_time()?;
    let mut tracks = Vec::new();
    for s in &sources {
        let Some(b) = s.as_beacon() else { continue };
        let mut tr = BeaconTrack {
            name: s.name.clone(),
            range_m: Vec::new(),
            doppler: Vec::new(),
        };
        for f in &valid {
            let x = (f.epoch.to_clock_time()? - t0).seconds_f64();
            let ev = Event {
                ct_m: f.t.seconds_dd().mul_f64(C_M_PER_S),
                pos_m: Vector3::new(f.x, f.y, f.z),
            };
            // A fix far off the beacon's span has no emission: no point.
            if let Ok(p) = b.phase_at(&ev) {
                tr.range_m.push((x, p.emission.range_m));
                tr.doppler.push((x, p.doppler));
            }
        }
        tracks.push(tr);
    }
    Ok(tracks)
}

/// The files [`beacon_plots`] writes.
pub const BEACON_PLOT_FILES: [&str; 2] = ["beacon_range.svg", "beacon_doppler.svg"];

/// Removes an earlier run's beacon plots from the report directory `dir`
/// (the report refuses to replace a directory holding files it does not
/// know; these are ours).
pub fn remove_old_plots(dir: &Path) -> Result<(), OfflineError> {
    for n in BEACON_PLOT_FILES {
        let p = dir.join(n);
        if p.is_file() {
            std::fs::remove_file(&p).map_err(|source| OfflineError::Io {
                path: p.clone(),
                what: "cannot remove an old beacon plot",
                source,
            })?;
        }
    }
    Ok(())
}

/// Writes `beacon_range.svg` and `beacon_doppler.svg` into `dir` for the
/// beacons of the fixes bag at `fixes`; the files written (none without
/// beacons).
pub fn beacon_plots(fixes: &Path, dir: &Path) -> Result<Vec<PathBuf>, OfflineError> {
    let tracks = beacon_tracks(fixes)?;
    if tracks.is_empty() {
        return Ok(Vec::new());
    }
    let x_label = "receiver clock since the first fix [s]";
    let range: Vec<Series> = tracks
        .iter()
        .map(|t| Series {
            label: &t.name,
            points: t.range_m.iter().map(|&(x, r)| (x, r * 1e-3)).collect(),
            dots: true,
        })
        .collect();
    let doppler: Vec<Series> = tracks
        .iter()
        .map(|t| Series {
            label: &t.name,
            points: t
                .doppler
                .iter()
                .map(|&(x, d)| (x, (d - 1.0) * 1e6))
                .collect(),
            dots: true,
        })
        .collect();
    let (pr, pd) = (
        dir.join(BEACON_PLOT_FILES[0]),
        dir.join(BEACON_PLOT_FILES[1]),
    );
    xy_chart(
        &pr,
        "Range of each beacon at the fixes",
        x_label,
        "[km]",
        &range,
    )?;
    xy_chart(
        &pd,
        "Doppler factor D = T ∂Φ/∂t of each beacon at the fixes (barycentric)",
        x_label,
        "D − 1 [ppm]",
        &doppler,
    )?;
    Ok(vec![pr, pd])
}
