//! Which sources the receiver should be able to see, predicted from the
//! navigator's own estimate (the previous fix carried forward) and the
//! ephemeris. A source that is silent while predicted hidden is `occulted`
//! (expected, no warning); one that is silent while predicted visible is
//! `missing` (a [`Degradation::Missing`]).

use nalgebra::Vector3;

use crate::ephemeris::{Body, Ephemeris};
use crate::frame::NullFrame;
use crate::gravity::Propagation;
use crate::solver::{Degradation, Fix, FixStatus, Prior, SolveError, SourceNote};
use crate::source::SourceId;
use crate::time::ClockTime;
use crate::timescale::Tdb;

/// Earth rotation angle at J2000.0, rad (IERS: 2π × 0.7790572732640).
pub const ERA_J2000_RAD: f64 = std::f64::consts::TAU * 0.779_057_273_264_0;
/// Nominal Earth rotation rate, rad/s.
pub const EARTH_OMEGA_RAD_S: f64 = 7.292_115e-5;
/// The names `visibility.occulting_bodies` accepts.
pub const OCCULTING_BODIES: &[&str] = &["earth", "moon"];

/// Mean radii used for occultation, m.
const EARTH_RADIUS_M: f64 = 6_371_000.0;
const MOON_RADIUS_M: f64 = 1_737_400.0;

/// A ground site whose local vertical turns with the Earth's rotation angle
/// θ = θ0 + ω t, t the receiver clock reading in seconds.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GroundSite {
    /// Geodetic latitude, degrees.
    pub lat_deg: f64,
    /// East longitude, degrees.
    pub lon_deg: f64,
    /// Earth rotation angle at clock reading zero, rad.
    pub theta0_rad: f64,
    /// Earth rotation rate, rad/s.
    pub omega_rad_s: f64,
}

impl GroundSite {
    /// Elevation of direction `nhat` above the site's horizon at clock
    /// reading `clock_s`, degrees.
    pub fn elevation_deg(&self, nhat: &Vector3<f64>, clock_s: f64) -> f64 {
        let (sp, cp) = self.lat_deg.to_radians().sin_cos();
        let th = (self.theta0_rad + self.omega_rad_s * clock_s).rem_euclid(std::f64::consts::TAU);
        let (s, c) = (th + self.lon_deg.to_radians()).sin_cos();
        let up = Vector3::new(cp * c, cp * s, sp);
        nhat.dot(&up).clamp(-1.0, 1.0).asin().to_degrees()
    }
}

/// What can hide a source. The default hides nothing.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct VisibilityModel {
    /// A ground site and its elevation mask, degrees.
    pub elevation_mask: Option<(GroundSite, f64)>,
    /// Bodies (Earth, Moon) that occult sources behind them, from the
    /// ephemeris (needs an estimate and a time origin).
    pub occulting: Vec<Body>,
    /// Sun-avoidance half-angle, degrees (needs an estimate and a time
    /// origin).
    pub sun_avoidance_deg: Option<f64>,
}

/// Why a source is predicted hidden.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum OccultReason {
    /// Below the elevation mask.
    BelowMask {
        /// Its predicted elevation, degrees.
        elevation_deg: f64,
        /// The mask, degrees.
        mask_deg: f64,
    },
    /// Behind a body.
    Behind(Body),
    /// Within the Sun-avoidance angle.
    NearSun {
        /// Angle to the Sun, degrees.
        angle_deg: f64,
    },
}

impl std::fmt::Display for OccultReason {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            OccultReason::BelowMask {
                elevation_deg,
                mask_deg,
            } => write!(
                f,
                "elevation {elevation_deg:.1}° below the mask of {mask_deg:.1}°"
            ),
            OccultReason::Behind(b) => write!(f, "behind the {b:?}"),
            OccultReason::NearSun { angle_deg } => {
                write!(
                    f,
                    "{angle_deg:.1}° from the Sun, within the avoidance angle"
                )
            }
        }
    }
}

/// The prediction for one source.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Predicted {
    /// It should be heard.
    Visible,
    /// It is expected to be silent.
    Occulted(OccultReason),
}

/// Where and when the prediction is made.
#[derive(Clone, Copy, Debug)]
pub struct PredictAt<'a> {
    /// The receiver clock reading, s.
    pub clock_s: f64,
    /// The estimated receiver position, m (ephemeris frame), if any.
    pub position_m: Option<Vector3<f64>>,
    /// TDB of the event, if the time origin is known.
    pub tdb: Option<Tdb>,
    /// The ephemeris, if any.
    pub ephemeris: Option<&'a Ephemeris>,
}

impl VisibilityModel {
    /// Whether anything can hide a source.
    pub fn is_none(&self) -> bool {
        self.elevation_mask.is_none()
            && self.occulting.is_empty()
            && self.sun_avoidance_deg.is_none()
    }

    /// Predicts whether the source towards `nhat` is visible. What cannot be
    /// evaluated (no estimate yet, no ephemeris) counts as visible, so that
    /// a silent source is then reported missing rather than excused.
    pub fn predict(&self, nhat: &Vector3<f64>, at: &PredictAt) -> Predicted {
        if let Some((site, mask_deg)) = self.elevation_mask {
            let elevation_deg = site.elevation_deg(nhat, at.clock_s);
            if elevation_deg < mask_deg {
                return Predicted::Occulted(OccultReason::BelowMask {
                    elevation_deg,
                    mask_deg,
                });
            }
        }
        let (Some(pos), Some(tdb), Some(eph)) = (at.position_m, at.tdb, at.ephemeris) else {
            return Predicted::Visible;
        };
        for &body in &self.occulting {
            let radius = match body {
                Body::Earth => EARTH_RADIUS_M,
                Body::Moon => MOON_RADIUS_M,
                _ => continue,
            };
            if let Ok(b) = eph.position_m(body, tdb) {
                let r = pos - b;
                let along = r.dot(nhat);
                if along < 0.0 && (r - nhat * along).norm() < radius {
                    return Predicted::Occulted(OccultReason::Behind(body));
                }
            }
        }
        if let (Some(avoid), Ok(sun)) = (self.sun_avoidance_deg, eph.position_m(Body::Sun, tdb)) {
            let angle_deg = nhat.angle(&(sun - pos)).to_degrees();
            if angle_deg < avoid {
                return Predicted::Occulted(OccultReason::NearSun { angle_deg });
            }
        }
        Predicted::Visible
    }

    /// The reason each source of `frame` is expected silent at `epoch`
    /// (`None`: expected visible), from the previous fix carried forward.
    pub fn predict_all(
        &self,
        frame: &NullFrame,
        prior: Option<&Prior>,
        propagation: &Propagation,
        epoch: ClockTime,
    ) -> Vec<Option<OccultReason>> {
        if self.is_none() {
            return vec![None; frame.len()];
        }
        let event = prior.map(|p| p.propagate(epoch));
        let at = PredictAt {
            clock_s: epoch.seconds_f64(),
            position_m: event.map(|e| e.pos_m),
            tdb: event.and_then(|e| propagation.tdb_at(e.t_s())),
            ephemeris: propagation.ephemeris(),
        };
        frame
            .sources()
            .iter()
            .map(|s| match self.predict(&s.nhat(), &at) {
                Predicted::Visible => None,
                Predicted::Occulted(r) => Some(r),
            })
            .collect()
    }
}

/// Re-labels the sources left out of a fix that were expected silent as
/// occulted, and drops their `Missing` degradation (an expected absence is
/// no warning). Sources that entered the fix keep their note.
pub fn classify(
    result: &mut Result<Fix, SolveError>,
    frame: &NullFrame,
    hidden: &[Option<OccultReason>],
) {
    match result {
        Ok(fix) => {
            for s in fix.sources.iter_mut() {
                if let (false, Some(Some(r))) = (s.used, hidden.get(s.source.0)) {
                    s.note = SourceNote::Occulted(*r);
                }
            }
            if let FixStatus::Degraded(why) = &mut fix.status {
                why.retain(|d| !matches!(d, Degradation::Missing(SourceId(i)) if hidden.get(*i).is_some_and(|h| h.is_some())));
                if why.is_empty() {
                    fix.status = FixStatus::Ok;
                }
            }
        }
        Err(SolveError::TooFewSources { missing, .. }) => {
            for (name, note) in missing.iter_mut() {
                if let Some(Some(r)) = frame.id_of(name).and_then(|id| hidden.get(id.0)) {
                    *note = SourceNote::Occulted(*r);
                }
            }
        }
        Err(_) => {}
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const PARKES: GroundSite = GroundSite {
        lat_deg: -32.998,
        lon_deg: 148.263,
        theta0_rad: 0.3,
        omega_rad_s: 7.292_115e-5,
    };

    #[test]
    fn the_south_pole_stands_at_the_latitude_and_the_north_pole_is_down() {
        let model = VisibilityModel {
            elevation_mask: Some((PARKES, 20.0)),
            ..VisibilityModel::default()
        };
        let at = |t| PredictAt {
            clock_s: t,
            position_m: None,
            tdb: None,
            ephemeris: None,
        };
        for t in [0.0, 20_000.0, 60_000.0] {
            let el = PARKES.elevation_deg(&Vector3::new(0.0, 0.0, -1.0), t);
            assert!((el - 32.998).abs() < 1e-9, "{el}");
            assert_eq!(
                model.predict(&Vector3::new(0.0, 0.0, -1.0), &at(t)),
                Predicted::Visible
            );
            assert!(matches!(
                model.predict(&Vector3::new(0.0, 0.0, 1.0), &at(t)),
                Predicted::Occulted(OccultReason::BelowMask { elevation_deg, .. })
                    if (elevation_deg + 32.998).abs() < 1e-9
            ));
        }
        assert!(VisibilityModel::default().is_none());
    }

    #[test]
    fn the_earth_occults_what_is_behind_it() {
        let eph = Ephemeris::embedded();
        let tdb = Tdb::from_mjd(60_500, crate::dd::Dd::ZERO);
        let earth = eph.position_m(Body::Earth, tdb).unwrap();
        let model = VisibilityModel {
            occulting: vec![Body::Earth, Body::Moon],
            sun_avoidance_deg: Some(30.0),
            ..VisibilityModel::default()
        };
        // 7000 km from the geocentre along +x: -x is behind the Earth.
        let at = PredictAt {
            clock_s: 0.0,
            position_m: Some(earth + Vector3::new(7.0e6, 0.0, 0.0)),
            tdb: Some(tdb),
            ephemeris: Some(&eph),
        };
        assert_eq!(
            model.predict(&Vector3::new(-1.0, 0.0, 0.0), &at),
            Predicted::Occulted(OccultReason::Behind(Body::Earth))
        );
        let to_sun = (eph.position_m(Body::Sun, tdb).unwrap() - earth).normalize();
        assert!(matches!(
            model.predict(&to_sun, &at),
            Predicted::Occulted(OccultReason::NearSun { angle_deg }) if angle_deg < 0.1
        ));
        // Sideways (perpendicular to both the Earth and the Sun): visible.
        let side = to_sun.cross(&Vector3::new(1.0, 0.0, 0.0)).normalize();
        assert_eq!(model.predict(&side, &at), Predicted::Visible);
        // Without an estimate nothing but the mask can be predicted.
        let blind = PredictAt {
            position_m: None,
            ..at
        };
        assert_eq!(
            model.predict(&Vector3::new(-1.0, 0.0, 0.0), &blind),
            Predicted::Visible
        );
    }
}
