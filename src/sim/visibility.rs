//! Which sources the simulated receiver can see: a ground receiver sees
//! nothing below its elevation mask, a receiver in Earth orbit nothing behind
//! the Earth or the Moon, an X-ray instrument nothing within its
//! Sun-avoidance angle. Hidden sources send no arrivals.
//!
//! The geometry is the simulator's own (the Sun at the origin, the Keplerian
//! Earth of [`super::observatory`], a Moon on a circular geocentric orbit in
//! the ecliptic), so that what is hidden is exactly known.

use nalgebra::Vector3;

use crate::dd::Dd;
use crate::source::ecliptic_to_icrs;

use super::observatory::{EarthOrbiter, EarthRotation, GeodeticSite, Observatory};
use super::worldline::{to_f64_vec, State};
use super::SimError;

/// Mean Earth radius used for occultation, m.
pub const EARTH_RADIUS_M: f64 = 6_371_000.0;
/// Mean Moon radius, m.
pub const MOON_RADIUS_M: f64 = 1_737_400.0;
/// Mean Earth–Moon distance of the circular Moon, m.
pub const MOON_DISTANCE_M: f64 = 384_400_000.0;
/// Sidereal month of the circular Moon, s.
pub const MOON_PERIOD_S: f64 = 27.321_661 * 86_400.0;

/// What carries the receiver, as far as visibility is concerned.
#[derive(Clone, Debug, PartialEq)]
pub enum Platform {
    /// Nothing blocks the view (free space, or a receiver the simulator
    /// knows nothing about).
    Free,
    /// A site on the rotating Earth.
    Ground {
        /// The site.
        site: GeodeticSite,
        /// The Earth's rotation.
        rotation: EarthRotation,
    },
    /// A satellite of the Earth: the Earth and the Moon can hide sources.
    EarthOrbit(Box<EarthOrbiter>),
}

impl Platform {
    /// The ground platform of an observatory built with the default rotation.
    pub fn observatory(o: &Observatory) -> Platform {
        Platform::Ground {
            site: o.site(),
            rotation: EarthRotation::default(),
        }
    }
}

/// Why a source is hidden.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Hidden {
    /// Below the elevation mask (elevation in degrees).
    BelowMask {
        /// The source's elevation, degrees.
        elevation_deg: f64,
    },
    /// Behind the Earth.
    BehindEarth,
    /// Behind the Moon.
    BehindMoon,
    /// Too close to the Sun (angle in degrees).
    NearSun {
        /// Angle between the source and the Sun, degrees.
        angle_deg: f64,
    },
}

/// The visibility settings of a run.
#[derive(Clone, Debug, PartialEq)]
pub struct Visibility {
    /// The receiver's platform.
    pub platform: Platform,
    /// Elevation mask, degrees (ground platforms only).
    pub elevation_mask_deg: Option<f64>,
    /// Sun-avoidance half-angle, degrees.
    pub sun_avoidance_deg: Option<f64>,
}

impl Visibility {
    /// Everything always visible.
    pub const ALWAYS: Visibility = Visibility {
        platform: Platform::Free,
        elevation_mask_deg: None,
        sun_avoidance_deg: None,
    };

    /// Checks the settings.
    pub fn validate(&self) -> Result<(), SimError> {
        if let Some(m) = self.elevation_mask_deg {
            if !(m.is_finite() && (-90.0..90.0).contains(&m)) {
                return Err(SimError::BadParameter {
                    name: "elevation mask",
                    value: m,
                    why: "must be degrees in [-90, 90)",
                });
            }
            if !matches!(self.platform, Platform::Ground { .. }) {
                return Err(SimError::BadParameter {
                    name: "elevation mask",
                    value: m,
                    why: "needs a ground receiver (an observatory scenario such as parkes)",
                });
            }
        }
        if let Some(a) = self.sun_avoidance_deg {
            if !(a.is_finite() && (0.0..180.0).contains(&a)) {
                return Err(SimError::BadParameter {
                    name: "sun avoidance",
                    value: a,
                    why: "must be degrees in [0, 180)",
                });
            }
        }
        Ok(())
    }

    /// Whether the source in direction `nhat` is hidden from the receiver in
    /// state `st`, and why.
    pub fn hidden(&self, nhat: &Vector3<f64>, st: &State) -> Option<Hidden> {
        let t = st.t_s;
        match &self.platform {
            Platform::Free => {}
            Platform::Ground { site, rotation } => {
                if let Some(mask) = self.elevation_mask_deg {
                    let el = elevation_deg(site, rotation, nhat, t);
                    if el < mask {
                        return Some(Hidden::BelowMask { elevation_deg: el });
                    }
                }
            }
            Platform::EarthOrbit(orbiter) => {
                let r = to_f64_vec(&orbiter.geocentric(t).pos_m);
                if blocked(&r, nhat, EARTH_RADIUS_M) {
                    return Some(Hidden::BehindEarth);
                }
                if blocked(&(r - moon_geocentric_m(t)), nhat, MOON_RADIUS_M) {
                    return Some(Hidden::BehindMoon);
                }
            }
        }
        if let Some(avoid) = self.sun_avoidance_deg {
            // The Sun is at the origin of the simulator's frame.
            let to_sun = -to_f64_vec(&st.pos_m);
            let angle_deg = nhat.angle(&to_sun).to_degrees();
            if angle_deg < avoid {
                return Some(Hidden::NearSun { angle_deg });
            }
        }
        None
    }
}

/// Elevation of direction `nhat` above the site's horizon (the plane normal
/// to the geodetic vertical) at coordinate time t, degrees.
pub fn elevation_deg(
    site: &GeodeticSite,
    rotation: &EarthRotation,
    nhat: &Vector3<f64>,
    t_s: Dd,
) -> f64 {
    let (sp, cp) = site.lat_deg.to_radians().sin_cos();
    let (sl, cl) = site.lon_deg.to_radians().sin_cos();
    let up_fixed = Vector3::new(cp * cl, cp * sl, sp);
    let [up, _, _] = rotation.carry(&up_fixed, t_s);
    nhat.dot(&up).clamp(-1.0, 1.0).asin().to_degrees()
}

/// Whether a sphere of `radius` centred at `-r` (r: receiver relative to the
/// body) lies across the ray from the receiver towards `nhat`.
fn blocked(r: &Vector3<f64>, nhat: &Vector3<f64>, radius: f64) -> bool {
    let along = r.dot(nhat);
    along < 0.0 && (r - nhat * along).norm() < radius
}

/// The simulator's Moon: a circular geocentric orbit in the ecliptic.
pub fn moon_geocentric_m(t_s: Dd) -> Vector3<f64> {
    let phase = (t_s.to_f64() / MOON_PERIOD_S).fract() * std::f64::consts::TAU;
    let (s, c) = phase.sin_cos();
    ecliptic_to_icrs(Vector3::new(c, s, 0.0)) * MOON_DISTANCE_M
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::worldline::WorldLine;
    use crate::source::Direction;

    #[test]
    fn elevation_of_the_local_vertical_is_ninety() {
        let rot = EarthRotation::default();
        let site = GeodeticSite::PARKES;
        let t = Dd::from_f64(1234.5);
        let (sp, cp) = site.lat_deg.to_radians().sin_cos();
        let (sl, cl) = site.lon_deg.to_radians().sin_cos();
        let [up, _, _] = rot.carry(&Vector3::new(cp * cl, cp * sl, sp), t);
        assert!((elevation_deg(&site, &rot, &up, t) - 90.0).abs() < 1e-6);
        assert!((elevation_deg(&site, &rot, &-up, t) + 90.0).abs() < 1e-6);
        // The south celestial pole stands at |latitude| above Parkes, always.
        let scp = Vector3::new(0.0, 0.0, -1.0);
        for h in [0.0, 6.0, 12.0, 18.0] {
            let el = elevation_deg(&site, &rot, &scp, Dd::from_f64(h * 3600.0));
            assert!((el - 32.998).abs() < 1e-9, "{el}");
        }
    }

    #[test]
    fn the_earth_hides_the_sky_behind_it_from_leo() {
        let leo = EarthOrbiter::leo();
        let v = Visibility {
            platform: Platform::EarthOrbit(Box::new(leo)),
            ..Visibility::ALWAYS
        };
        let st = leo.state(Dd::from_f64(0.0));
        let r = to_f64_vec(&leo.geocentric(Dd::from_f64(0.0)).pos_m);
        let down = -r.normalize();
        assert_eq!(v.hidden(&down, &st), Some(Hidden::BehindEarth));
        assert_eq!(v.hidden(&r.normalize(), &st), None);
    }

    #[test]
    fn sun_avoidance_hides_sources_near_the_sun() {
        let o = Observatory::parkes();
        let st = o.state(Dd::from_f64(0.0));
        let to_sun = -to_f64_vec(&st.pos_m).normalize();
        let v = Visibility {
            sun_avoidance_deg: Some(10.0),
            ..Visibility::ALWAYS
        };
        assert!(matches!(
            v.hidden(&to_sun, &st),
            Some(Hidden::NearSun { angle_deg }) if angle_deg < 1e-6
        ));
        assert_eq!(v.hidden(&-to_sun, &st), None);
        let n = Direction::radec_deg(0.0, 0.0).to_icrs().unwrap();
        assert_eq!(
            v.hidden(&n, &st).is_some(),
            n.angle(&to_sun) < 10f64.to_radians()
        );
    }

    #[test]
    fn bad_settings_are_errors() {
        let ground = Platform::observatory(&Observatory::parkes());
        let with = |platform, mask, sun| Visibility {
            platform,
            elevation_mask_deg: mask,
            sun_avoidance_deg: sun,
        };
        assert!(with(ground.clone(), Some(20.0), Some(45.0))
            .validate()
            .is_ok());
        assert!(with(ground.clone(), Some(f64::NAN), None)
            .validate()
            .is_err());
        assert!(with(ground.clone(), Some(95.0), None).validate().is_err());
        assert!(with(Platform::Free, Some(20.0), None).validate().is_err());
        assert!(with(ground, None, Some(-1.0)).validate().is_err());
    }
}
