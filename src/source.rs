//! Pulse sources (pulsars or artificial beacons): a name, a spin model and a
//! sky direction.
//!
//! Directions follow the pulsar-timing convention: `nhat` points from the
//! observer's frame origin *towards* the source. The pulses propagate along
//! `n = -nhat`, which is what enters the null vector f_N = (1/(cT)) (1, n).

use nalgebra::Vector3;
use serde::{Deserialize, Serialize};
use thiserror::Error;

use std::sync::Arc;

use crate::beacon::{Beacon, BeaconError};
use crate::dd::Dd;

/// Speed of light in vacuum, m/s (exact by definition of the metre).
pub const C_M_PER_S: f64 = 299_792_458.0;

/// Obliquity of the ecliptic at J2000 in the IERS 2010 conventions, arcsec.
/// tempo2/PINT use it for `ECL IERS2010`.
pub const OBLIQUITY_IERS2010_ARCSEC: f64 = 84381.406;

/// Index of a source inside a [`crate::frame::NullFrame`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
pub struct SourceId(pub usize);

/// Where a source is on the sky.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub enum Direction {
    /// A unit vector towards the source in ICRS axes (normalised on use; must
    /// not be zero).
    Icrs([f64; 3]),
    /// ICRS right ascension and declination, radians.
    RaDec {
        /// Right ascension, rad.
        ra_rad: f64,
        /// Declination, rad.
        dec_rad: f64,
    },
    /// Ecliptic longitude and latitude (IERS 2010 obliquity), radians.
    Ecliptic {
        /// Ecliptic longitude, rad.
        lon_rad: f64,
        /// Ecliptic latitude, rad.
        lat_rad: f64,
    },
}

/// The source's pulse frequency model: nu(s) = f0 + f1 s, with s the source's
/// emission time since the spin epoch.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SpinModel {
    /// Pulse frequency at the spin epoch, Hz, in double-double (a `.par` F0
    /// carries 25 digits, and they matter: see [`Dd::parse_decimal`]).
    pub f0_hz: Dd,
    /// Frequency derivative, Hz/s (0 for an ideal beacon).
    pub f1_hz_per_s: f64,
}

/// What emits: a pulsar (a plane wave from a fixed direction) or a beacon
/// on a known world-line.
#[derive(Clone, Debug, PartialEq)]
pub enum SourceKind {
    /// Fixed direction at infinity: f_N is constant.
    Pulsar,
    /// A beacon: f_N depends on the reception event.
    Beacon(Arc<Beacon>),
}

/// A pulse source.
#[derive(Clone, Debug, PartialEq)]
pub struct Source {
    /// Name, e.g. `J0437-4715`.
    pub name: String,
    /// Frequency model.
    pub spin: SpinModel,
    /// Pulsar or beacon.
    pub kind: SourceKind,
    /// Unit vector towards the source, ICRS (a beacon's nominal direction).
    nhat: Vector3<f64>,
    /// `period_s()` for the `spin` it was made from.
    period: PeriodCache,
}

/// The nominal period computed once (a double-double division the octet
/// needs at every arrival), with the frequency it belongs to: `spin` is a
/// public field, so a changed frequency is recomputed, never stale. Not part
/// of a source's identity (equality ignores it).
#[derive(Clone, Copy, Debug)]
struct PeriodCache {
    f0_hz: Dd,
    period_s: f64,
}

impl PeriodCache {
    fn of(f0_hz: Dd) -> PeriodCache {
        PeriodCache {
            f0_hz,
            period_s: (Dd::ONE / f0_hz).to_f64(),
        }
    }
}

impl PartialEq for PeriodCache {
    fn eq(&self, _: &Self) -> bool {
        true
    }
}

/// Why a source definition was refused.
#[derive(Debug, Error, PartialEq)]
pub enum SourceError {
    /// Period or frequency not positive and finite.
    #[error("source {name}: frequency {f0_hz} Hz must be positive and finite (give F0 > 0 or a period > 0)")]
    BadFrequency {
        /// Source name.
        name: String,
        /// The offending value.
        f0_hz: f64,
    },
    /// f1 not finite.
    #[error("source {name}: frequency derivative {f1} Hz/s is not finite")]
    BadF1 {
        /// Source name.
        name: String,
        /// The offending value.
        f1: f64,
    },
    /// Direction not usable.
    #[error("source {name}: direction {what}")]
    BadDirection {
        /// Source name.
        name: String,
        /// What was wrong.
        what: String,
    },
    /// Empty name.
    #[error("a source needs a non-empty name")]
    EmptyName,
    /// A beacon that could not be configured.
    #[error(transparent)]
    Beacon(Box<BeaconError>),
}

impl From<BeaconError> for SourceError {
    fn from(e: BeaconError) -> SourceError {
        SourceError::Beacon(Box::new(e))
    }
}

impl Direction {
    /// The unit vector towards the source in ICRS axes.
    pub fn to_icrs(self) -> Option<Vector3<f64>> {
        let v = match self {
            Direction::Icrs(v) => Vector3::new(v[0], v[1], v[2]),
            Direction::RaDec { ra_rad, dec_rad } => Vector3::new(
                dec_rad.cos() * ra_rad.cos(),
                dec_rad.cos() * ra_rad.sin(),
                dec_rad.sin(),
            ),
            Direction::Ecliptic { lon_rad, lat_rad } => {
                let e = Vector3::new(
                    lat_rad.cos() * lon_rad.cos(),
                    lat_rad.cos() * lon_rad.sin(),
                    lat_rad.sin(),
                );
                ecliptic_to_icrs(e)
            }
        };
        let norm = v.norm();
        if !norm.is_finite() || norm < 1e-12 {
            return None;
        }
        Some(v / norm)
    }

    /// Convenience: ecliptic coordinates in degrees.
    pub fn ecliptic_deg(lon_deg: f64, lat_deg: f64) -> Direction {
        Direction::Ecliptic {
            lon_rad: lon_deg.to_radians(),
            lat_rad: lat_deg.to_radians(),
        }
    }

    /// Convenience: RA/Dec in degrees.
    pub fn radec_deg(ra_deg: f64, dec_deg: f64) -> Direction {
        Direction::RaDec {
            ra_rad: ra_deg.to_radians(),
            dec_rad: dec_deg.to_radians(),
        }
    }
}

/// Rotates an ecliptic (J2000, IERS 2010 obliquity) vector to ICRS axes.
pub fn ecliptic_to_icrs(e: Vector3<f64>) -> Vector3<f64> {
    let eps = (OBLIQUITY_IERS2010_ARCSEC / 3600.0).to_radians();
    let (s, c) = eps.sin_cos();
    Vector3::new(e.x, c * e.y - s * e.z, s * e.y + c * e.z)
}

impl Source {
    /// A source with a constant frequency `f0_hz` (double-double).
    pub fn new(
        name: impl Into<String>,
        spin: SpinModel,
        direction: Direction,
    ) -> Result<Source, SourceError> {
        let name = name.into();
        if name.trim().is_empty() {
            return Err(SourceError::EmptyName);
        }
        let f0 = spin.f0_hz.to_f64();
        if !(f0.is_finite() && f0 > 0.0 && spin.f0_hz.is_finite()) {
            return Err(SourceError::BadFrequency { name, f0_hz: f0 });
        }
        if !spin.f1_hz_per_s.is_finite() {
            return Err(SourceError::BadF1 {
                name,
                f1: spin.f1_hz_per_s,
            });
        }
        let nhat = direction
            .to_icrs()
            .ok_or_else(|| SourceError::BadDirection {
                name: name.clone(),
                what: format!("{direction:?} is not a finite, non-zero direction"),
            })?;
        Ok(Source {
            name,
            spin,
            kind: SourceKind::Pulsar,
            nhat,
            period: PeriodCache::of(spin.f0_hz),
        })
    }

    /// A constant-period source (period in seconds, f64).
    pub fn with_period(
        name: impl Into<String>,
        period_s: f64,
        direction: Direction,
    ) -> Result<Source, SourceError> {
        let name = name.into();
        if !(period_s.is_finite() && period_s > 0.0) {
            return Err(SourceError::BadFrequency {
                name,
                f0_hz: 1.0 / period_s,
            });
        }
        let f0 = Dd::ONE / Dd::from_f64(period_s);
        Source::new(
            name,
            SpinModel {
                f0_hz: f0,
                f1_hz_per_s: 0.0,
            },
            direction,
        )
    }

    /// A beacon source: its frequency is 1/period (its proper-time
    /// period), its direction the beacon's nominal one.
    pub fn beacon(beacon: Beacon) -> Result<Source, SourceError> {
        let dir = beacon.nominal_direction()?;
        let mut s = Source::with_period(
            beacon.name.clone(),
            beacon.period_s(),
            Direction::Icrs(dir.into()),
        )?;
        s.kind = SourceKind::Beacon(Arc::new(beacon));
        Ok(s)
    }

    /// The beacon, if this source is one.
    pub fn as_beacon(&self) -> Option<&Beacon> {
        match &self.kind {
            SourceKind::Beacon(b) => Some(b),
            SourceKind::Pulsar => None,
        }
    }

    /// Unit vector from the origin towards the source (ICRS).
    pub fn nhat(&self) -> Vector3<f64> {
        self.nhat
    }

    /// Propagation direction of the pulses, n = -nhat.
    pub fn propagation(&self) -> Vector3<f64> {
        -self.nhat
    }

    /// Nominal period T = 1/f0, s.
    pub fn period_s(&self) -> f64 {
        let c = &self.period;
        if c.f0_hz.hi.to_bits() == self.spin.f0_hz.hi.to_bits()
            && c.f0_hz.lo.to_bits() == self.spin.f0_hz.lo.to_bits()
        {
            c.period_s
        } else {
            (Dd::ONE / self.spin.f0_hz).to_f64()
        }
    }

    /// Wavelength c T = c / f0 in metres, double-double.
    pub fn wavelength_m(&self) -> Dd {
        Dd::from_f64(C_M_PER_S) / self.spin.f0_hz
    }

    /// Maps a pulse phase counted from the spin epoch to the "linear phase"
    /// f0 s, where s is the emission time since the spin epoch. With f1 = 0
    /// they are equal; otherwise phi = f0 s + f1 s^2 / 2 is inverted, so that
    /// the null frame (built on f0) stays linear in the event coordinates.
    /// Returns the correction to add to the phase, in cycles.
    pub fn linear_phase_correction(&self, phase_cycles: f64) -> f64 {
        let f1 = self.spin.f1_hz_per_s;
        if f1 == 0.0 {
            return 0.0;
        }
        let f0 = self.spin.f0_hz.to_f64();
        // Solve f0 s + f1 s^2/2 = phi for s by Newton, starting at phi/f0.
        let mut s = phase_cycles / f0;
        for _ in 0..4 {
            let g = f0 * s + 0.5 * f1 * s * s - phase_cycles;
            s -= g / (f0 + f1 * s);
        }
        // f0 s - phi = -f1 s^2 / 2, computed without cancellation.
        -0.5 * f1 * s * s
    }
}

/// The four pulsars of the paper's Table 1 (periods and ecliptic
/// coordinates from the ATNF catalogue, as printed).
pub fn paper_quartet() -> Vec<Source> {
    let table = [
        ("J1730-2304", 8.123e-3, 263.19, 0.19),
        ("J2322+2057", 4.808e-3, 0.14, 22.88),
        ("B0021-72N", 3.054e-3, 311.27, -62.35),
        ("B1937+21", 1.558e-3, 301.97, 42.30),
    ];
    table
        .iter()
        .map(|&(name, p, lon, lat)| {
            Source::with_period(name, p, Direction::ecliptic_deg(lon, lat))
                .expect("table values are valid")
        })
        .collect()
}

/// The paper's quartet plus J0437-4715 and J1012+5307, which fix the
/// geometry (PDOP 163 -> 1.4), as in the shared PINT data set.
pub fn six_msp_set() -> Vec<Source> {
    let mut v = paper_quartet();
    let ra = |h: f64, m: f64, s: f64| (h + m / 60.0 + s / 3600.0) * 15.0;
    let dec = |sign: f64, d: f64, m: f64, s: f64| sign * (d + m / 60.0 + s / 3600.0);
    v.push(
        Source::with_period(
            "J0437-4715",
            5.757e-3,
            Direction::radec_deg(ra(4.0, 37.0, 15.9), dec(-1.0, 47.0, 15.0, 9.0)),
        )
        .expect("valid"),
    );
    v.push(
        Source::with_period(
            "J1012+5307",
            5.256e-3,
            Direction::radec_deg(ra(10.0, 12.0, 33.4), dec(1.0, 53.0, 7.0, 2.0)),
        )
        .expect("valid"),
    );
    v
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn period_follows_a_changed_frequency_and_equality_ignores_the_cache() {
        let dir = Direction::Icrs([0.6, 0.0, 0.8]);
        let a = Source::with_period("A", 0.004, dir).unwrap();
        assert_eq!(a.period_s(), (Dd::ONE / a.spin.f0_hz).to_f64());
        let mut b = a.clone();
        b.spin.f0_hz = Dd::from_f64(200.0);
        assert_eq!(b.period_s(), 0.005);
        assert_ne!(a, b);
        b.spin.f0_hz = a.spin.f0_hz;
        assert_eq!(
            a, b,
            "same name, spin and direction: equal, whatever the cache"
        );
        assert_eq!(b.period_s(), a.period_s());
    }

    #[test]
    fn ecliptic_matches_pint_unit_vectors() {
        // nhat_icrs of the shared PINT data set (dataset.json).
        let q = paper_quartet();
        let want = [
            [
                -0.11857661969889445,
                -0.9123232152914891,
                -0.39192593190676095,
            ],
            [
                0.9213184289503654,
                -0.15259118409231723,
                0.35761471308341736,
            ],
            [0.3061038686539497, 0.03233367202207471, -0.9514488715893537],
            [0.3916162884114411, -0.8433811013511031, 0.36789264811171135],
        ];
        for (s, w) in q.iter().zip(want) {
            let d = (s.nhat() - Vector3::from(w)).norm();
            assert!(d < 1e-15, "{}: {d}", s.name);
        }
        let six = six_msp_set();
        let j0437 = [0.239747569950528, 0.635018154278848, -0.7343521270065893];
        assert!((six[4].nhat() - Vector3::from(j0437)).norm() < 1e-15);
    }

    #[test]
    fn propagation_is_minus_nhat() {
        let s = Source::with_period("a", 1e-3, Direction::Icrs([0.0, 0.0, 2.0])).unwrap();
        assert_eq!(s.propagation(), Vector3::new(0.0, 0.0, -1.0));
    }

    #[test]
    fn bad_sources_are_refused() {
        let d = Direction::Icrs([1.0, 0.0, 0.0]);
        assert!(Source::with_period("a", 0.0, d).is_err());
        assert!(Source::with_period("a", f64::NAN, d).is_err());
        assert!(Source::with_period("", 1.0, d).is_err());
        assert!(Source::with_period("a", 1.0, Direction::Icrs([0.0; 3])).is_err());
        assert!(Source::with_period("a", 1.0, Direction::Icrs([f64::NAN, 0.0, 0.0])).is_err());
    }

    #[test]
    fn spin_down_correction_inverts_quadratic() {
        let s = Source::new(
            "p",
            SpinModel {
                f0_hz: Dd::from_f64(100.0),
                f1_hz_per_s: -1e-12,
            },
            Direction::Icrs([1.0, 0.0, 0.0]),
        )
        .unwrap();
        let sec = 1.0e6;
        let phi = 100.0 * sec - 0.5e-12 * sec * sec;
        let lin = phi + s.linear_phase_correction(phi);
        assert!((lin - 100.0 * sec).abs() < 1e-6, "{}", lin - 100.0 * sec);
    }
}
