//! `propagation.model` and `ephemeris.files` → the [`Propagation`] a data set
//! is solved with. The data declare their model (`SourceSet.propagation_model`,
//! from the `.par`'s `PLANET_SHAPIRO` or `simulate --gravity`); the parameter
//! overrides it, and a fix made under an override says so
//! ([`Resolved::overridden`]). The ephemeris is loaded once per file list and
//! shared ([`Arc`]) by every setup that names the same files.

use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex, OnceLock};

use super::ParamError;
use crate::ephemeris::Ephemeris;
use crate::gravity::{Propagation, PropagationModel, ReceiverSite};
use crate::timescale::Tdb;

/// The ephemeris the embedded kernel is (`de421_2024_2034.bsp`).
pub const EMBEDDED_EPHEMERIS: &str = "DE421";

/// What `propagation.model` and `ephemeris.files` say.
#[derive(Clone, Debug)]
pub struct PropagationSetup {
    /// `None`: the data's declared model; `Some`: this one, overriding it.
    pub forced: Option<PropagationModel>,
    /// `ephemeris.files` (empty: the embedded DE421).
    pub files: Vec<String>,
    ephemeris: Arc<Ephemeris>,
}

impl PartialEq for PropagationSetup {
    /// The same parameters (the kernels loaded from them are then the same).
    fn eq(&self, o: &PropagationSetup) -> bool {
        self.forced == o.forced && self.files == o.files
    }
}

impl Default for PropagationSetup {
    fn default() -> Self {
        PropagationSetup {
            forced: None,
            files: Vec::new(),
            ephemeris: embedded(),
        }
    }
}

/// The model a data set is solved with, and whether it overrides the
/// declared one.
#[derive(Clone, Debug, PartialEq)]
pub struct Resolved {
    /// The measurement model's propagation part.
    pub propagation: Propagation,
    /// `Some(declared)` when `propagation.model` / `--propagation` replaced
    /// a different declared model.
    pub overridden: Option<PropagationModel>,
}

impl Resolved {
    /// The `propagation_override` diagnostic / metadata text, e.g.
    /// `flat (data declare sun)`; `None` without an override.
    pub fn override_note(&self) -> Option<String> {
        self.overridden
            .map(|d| format!("{} (data declare {d})", self.propagation.model().name()))
    }
}

/// The embedded DE421, loaded once per process.
pub fn embedded() -> Arc<Ephemeris> {
    static EMBEDDED: OnceLock<Arc<Ephemeris>> = OnceLock::new();
    EMBEDDED
        .get_or_init(|| Arc::new(Ephemeris::embedded()))
        .clone()
}

/// The kernels of `files`, loaded once per distinct list (the node rebuilds
/// its setup on every parameter change).
fn load_shared(files: &[String]) -> Result<Arc<Ephemeris>, ParamError> {
    if files.is_empty() {
        return Ok(embedded());
    }
    static LAST: Mutex<Option<(Vec<String>, Arc<Ephemeris>)>> = Mutex::new(None);
    if let Ok(g) = LAST.lock() {
        if let Some((f, e)) = g.as_ref().filter(|(f, _)| f == files) {
            debug_assert_eq!(f, files);
            return Ok(e.clone());
        }
    }
    let paths: Vec<PathBuf> = files.iter().map(PathBuf::from).collect();
    let eph = Arc::new(Ephemeris::load_files(&paths).map_err(|e| ParamError::Invalid {
        name: "ephemeris.files".into(),
        value: format!("{files:?}"),
        allowed: format!(
            "{e}; give readable SPK (.bsp) kernels that hold the Sun and the Earth, or leave ephemeris.files empty for the embedded DE421 (2024-2034)"
        ),
    })?);
    if let Ok(mut g) = LAST.lock() {
        *g = Some((files.to_vec(), eph.clone()));
    }
    Ok(eph)
}

/// Which JPL ephemeris a kernel file is, from its name: `de440.bsp`,
/// `de440s.bsp` → `DE440`, `de421_2024_2034.bsp` → `DE421`; `None` when the
/// name does not start with `de` and digits.
pub fn ephemeris_name_of(path: &str) -> Option<String> {
    let stem = Path::new(path).file_name()?.to_str()?.to_ascii_uppercase();
    let digits: String = stem
        .strip_prefix("DE")?
        .chars()
        .take_while(char::is_ascii_digit)
        .collect();
    (!digits.is_empty()).then(|| format!("DE{digits}"))
}

impl PropagationSetup {
    /// From the parameters: `model` `None` = declared; `files` loaded now
    /// (an unreadable one is an error that names it).
    pub fn new(
        forced: Option<PropagationModel>,
        files: Vec<String>,
    ) -> Result<PropagationSetup, ParamError> {
        let ephemeris = load_shared(&files)?;
        Ok(PropagationSetup {
            forced,
            files,
            ephemeris,
        })
    }

    /// The loaded ephemeris (shared).
    pub fn ephemeris(&self) -> &Arc<Ephemeris> {
        &self.ephemeris
    }

    /// The ephemerides the loaded kernels are (`None` for a kernel whose
    /// file name does not say).
    pub fn ephemeris_names(&self) -> Vec<(String, Option<String>)> {
        if self.files.is_empty() {
            return vec![(
                "embedded de421_2024_2034.bsp".into(),
                Some(EMBEDDED_EPHEMERIS.into()),
            )];
        }
        self.files
            .iter()
            .map(|f| (f.clone(), ephemeris_name_of(f)))
            .collect()
    }

    /// Refuses a timing model made with ephemeris `ephem` (a `.par`'s
    /// `EPHEM`) unless a loaded kernel is that ephemeris.
    pub fn check_ephem(&self, ephem: &str, origin: &str) -> Result<(), String> {
        let want = ephem.trim().to_ascii_uppercase();
        let names = self.ephemeris_names();
        if names
            .iter()
            .any(|(_, n)| n.as_deref() == Some(want.as_str()))
        {
            return Ok(());
        }
        let loaded = names
            .iter()
            .map(|(f, n)| {
                format!(
                    "{f} ({})",
                    n.as_deref()
                        .unwrap_or("ephemeris not told by the file name")
                )
            })
            .collect::<Vec<_>>()
            .join(", ");
        Err(format!(
            "{origin}: EPHEM {want}: the pulse numbers were computed with {want}, but the loaded kernels are {loaded}; load a {want} kernel with --ephemeris FILE (parameter ephemeris.files), named after its ephemeris (e.g. {}.bsp)",
            want.to_ascii_lowercase()
        ))
    }

    /// The propagation for data that declare `declared`, with coordinate time
    /// 0 at TDB MJD `time_origin_mjd` (`SourceSet.time_origin_mjd`).
    pub fn resolve(
        &self,
        declared: PropagationModel,
        time_origin_mjd: &str,
    ) -> Result<Resolved, ParamError> {
        let model = self.forced.unwrap_or(declared);
        let overridden = self.forced.filter(|f| *f != declared).map(|_| declared);
        if model == PropagationModel::Flat {
            // Flat, but dated: the ephemeris and time origin stay at hand
            // for what needs the bodies' paths without a delay (the
            // filter's orbit model); no delay is applied either way.
            let dated = Tdb::from_mjd_text(time_origin_mjd)
                .ok()
                .filter(|_| !time_origin_mjd.trim().is_empty());
            return Ok(Resolved {
                propagation: match dated {
                    Some(origin) => Propagation::new(
                        PropagationModel::Flat,
                        self.ephemeris.clone(),
                        origin,
                        ReceiverSite::Auto,
                    ),
                    None => Propagation::flat(),
                },
                overridden,
            });
        }
        if time_origin_mjd.trim().is_empty() {
            return Err(ParamError::Inconsistent(format!(
                "propagation model {model} needs the TDB of coordinate time 0, but the data give no time_origin_mjd; use propagation.model: flat (--propagation flat) or give the SourceSet a time origin"
            )));
        }
        let origin = Tdb::from_mjd_text(time_origin_mjd)
            .map_err(|e| ParamError::Inconsistent(format!("SourceSet.time_origin_mjd: {e}")))?;
        Ok(Resolved {
            propagation: Propagation::new(
                model,
                self.ephemeris.clone(),
                origin,
                ReceiverSite::Auto,
            ),
            overridden,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ephemeris_names_from_file_names() {
        assert_eq!(ephemeris_name_of("/x/de440.bsp").as_deref(), Some("DE440"));
        assert_eq!(ephemeris_name_of("de440s.bsp").as_deref(), Some("DE440"));
        assert_eq!(
            ephemeris_name_of("data/ephemeris/de421_2024_2034.bsp").as_deref(),
            Some("DE421")
        );
        assert_eq!(ephemeris_name_of("planets.bsp"), None);
        assert_eq!(ephemeris_name_of("de.bsp"), None);
    }

    #[test]
    fn embedded_honours_de421_only() {
        let p = PropagationSetup::default();
        p.check_ephem("de421", "a.par").unwrap();
        let e = p.check_ephem("DE440", "a.par").unwrap_err();
        assert!(
            e.contains("a.par: EPHEM DE440") && e.contains("(DE421)") && e.contains("--ephemeris"),
            "{e}"
        );
    }

    #[test]
    fn declared_model_applies_unless_forced() {
        let p = PropagationSetup::default();
        let r = p.resolve(PropagationModel::Sun, "60795").unwrap();
        assert_eq!(r.propagation.model(), PropagationModel::Sun);
        assert_eq!(r.overridden, None);
        assert!(Arc::ptr_eq(p.ephemeris(), &embedded()));
        let f = PropagationSetup::new(Some(PropagationModel::Flat), Vec::new()).unwrap();
        let r = f.resolve(PropagationModel::Sun, "60795").unwrap();
        assert!(r.propagation.is_flat());
        assert_eq!(
            r.override_note().as_deref(),
            Some("flat (data declare sun)")
        );
        // Flat but dated: no delay, the ephemeris and time origin kept.
        let fl = p
            .resolve(PropagationModel::Flat, "60795")
            .unwrap()
            .propagation;
        assert!(fl.is_flat() && fl.ephemeris().is_some());
        assert_eq!(
            fl.tdb_at(crate::dd::Dd::ZERO),
            Some(Tdb::from_mjd(60795, crate::dd::Dd::ZERO))
        );
        // Forcing the declared model is no override.
        let s = PropagationSetup::new(Some(PropagationModel::Sun), Vec::new()).unwrap();
        assert_eq!(
            s.resolve(PropagationModel::Sun, "60795")
                .unwrap()
                .overridden,
            None
        );
        let e = p
            .resolve(PropagationModel::Sun, "")
            .unwrap_err()
            .to_string();
        assert!(e.contains("time_origin_mjd") && e.contains("flat"), "{e}");
        assert!(p
            .resolve(PropagationModel::Flat, "")
            .unwrap()
            .propagation
            .is_flat());
    }

    #[test]
    fn unreadable_kernel_is_named() {
        let e = PropagationSetup::new(None, vec!["/nonexistent/de440.bsp".into()])
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("ephemeris.files") && e.contains("/nonexistent/de440.bsp"),
            "{e}"
        );
    }
}
