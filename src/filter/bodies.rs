//! The central body's path and the third bodies, from the ephemeris: what
//! the `orbit` model needs at one instant.

use nalgebra::Vector3;

use super::config::CentralBody;
use super::earth_spin::SpinState;
use super::FilterError;
use crate::dd::Dd;
use crate::ephemeris::Body;
use crate::gravity::{mass_ratio, Propagation, GM_EARTH, GM_SUN};
use crate::timescale::Tdb;

/// GM of the Moon, m³/s² (DE421).
pub const GM_MOON: f64 = 4.902_800_066e12;
/// J2 of the Earth (EGM2008, unnormalised).
pub const J2_EARTH: f64 = 1.082_626_68e-3;
/// Equatorial radius of the Earth (WGS84), m.
pub const R_EARTH: f64 = 6_378_137.0;
/// J2 of the Moon (GRAIL).
pub const J2_MOON: f64 = 2.033e-4;
/// Mean radius of the Moon, m.
pub const R_MOON: f64 = 1_738_000.0;

/// Half-width of the central difference for the central body's velocity,
/// s (its error is ~a h² / 6: far below a µm/s for the Earth).
const VEL_H_S: f64 = 10.0;

/// The central body and the third bodies at one instant.
#[derive(Clone, Debug, PartialEq)]
pub struct Environment {
    /// The central body's barycentric position, m.
    pub central_pos: Vector3<f64>,
    /// Its barycentric velocity, m/s.
    pub central_vel: Vector3<f64>,
    /// Third bodies: position relative to the central body (`earth-site`:
    /// to the Sun), m, and GM.
    pub third: Vec<(Vector3<f64>, f64)>,
    /// The central body's rotation pole (unit vector, ICRS).
    pub pole: Vector3<f64>,
    /// `earth-site`: the Earth-fixed frame (the central body is then the
    /// Sun, about which the geocentre moves).
    pub spin: Option<SpinState>,
    /// `earth-site`: the reference ellipse's heliocentric position, m, and
    /// velocity, m/s (the central path is the Sun's plus it; the state is
    /// the geocentre's departure from it).
    pub reference: Option<(Vector3<f64>, Vector3<f64>)>,
}

impl Environment {
    /// `earth-site`'s: the Sun at `sun` (position, velocity), the
    /// geocentre's reference ellipse at `reference` (heliocentric position,
    /// velocity; none before the start sets it), the Moon and the planets
    /// `third` (heliocentric; none without an ephemeris), the Earth's frame
    /// `spin`.
    pub fn earth_site(
        sun: (Vector3<f64>, Vector3<f64>),
        reference: Option<(Vector3<f64>, Vector3<f64>)>,
        third: Vec<(Vector3<f64>, f64)>,
        spin: SpinState,
    ) -> Environment {
        let (rp, rv) = reference.unwrap_or((Vector3::zeros(), Vector3::zeros()));
        Environment {
            central_pos: sun.0 + rp,
            central_vel: sun.1 + rv,
            third,
            pole: spin.omega.normalize(),
            spin: Some(spin),
            reference,
        }
    }
}

/// Constants of a central body: GM, J2, reference radius.
pub fn constants(body: CentralBody) -> (f64, f64, f64) {
    match body {
        CentralBody::Earth => (GM_EARTH, J2_EARTH, R_EARTH),
        CentralBody::Moon => (GM_MOON, J2_MOON, R_MOON),
    }
}

/// The Earth's pole of date in ICRS axes: the IAU 2006 precession series of
/// the CIP to second order in time (nutation, ≤ 9″, left out): the J2000
/// pole is 0.36° off by 2026, which in J2 is tens of µm/s² of error.
pub fn earth_pole(tdb: Tdb) -> Vector3<f64> {
    let t = tdb.seconds_since_j2000().to_f64() / (86_400.0 * 36_525.0);
    let as_rad = std::f64::consts::PI / (180.0 * 3600.0);
    let x = (-0.016_617 + 2_004.191_898 * t - 0.429_782_9 * t * t) * as_rad;
    let y = (-0.006_951 - 0.025_896 * t - 22.407_274_7 * t * t) * as_rad;
    Vector3::new(x, y, (1.0 - x * x - y * y).sqrt())
}

/// The Moon's mean pole (IAU WGCCRE: RA 269.9949°, Dec 66.5392°).
pub fn moon_pole() -> Vector3<f64> {
    let (ra, dec) = (269.9949_f64.to_radians(), 66.5392_f64.to_radians());
    Vector3::new(dec.cos() * ra.cos(), dec.cos() * ra.sin(), dec.sin())
}

/// Reads the ephemeris for the `orbit` model.
#[derive(Clone, Debug)]
pub struct BodyPaths {
    propagation: Propagation,
    central: CentralBody,
    pole_of_date: bool,
}

impl BodyPaths {
    /// Paths from `propagation`'s ephemeris and time origin (needed even in
    /// flat spacetime: they say where the central body is).
    pub fn new(
        propagation: &Propagation,
        central: CentralBody,
        pole_of_date: bool,
    ) -> Result<BodyPaths, FilterError> {
        if propagation.ephemeris().is_none() || propagation.tdb_at(Dd::ZERO).is_none() {
            return Err(FilterError::NoEphemeris);
        }
        Ok(BodyPaths {
            propagation: propagation.clone(),
            central,
            pole_of_date,
        })
    }

    fn position(&self, body: Body, tdb: Tdb) -> Result<Vector3<f64>, FilterError> {
        self.propagation
            .ephemeris()
            .ok_or(FilterError::NoEphemeris)?
            .position_m(body, tdb)
            .map_err(|e| FilterError::Ephemeris(e.to_string()))
    }

    /// The central body's barycentric position at coordinate time `t_s`.
    pub fn central_position(&self, t_s: Dd) -> Result<Vector3<f64>, FilterError> {
        let tdb = self
            .propagation
            .tdb_at(t_s)
            .ok_or(FilterError::NoEphemeris)?;
        self.position(self.body(), tdb)
    }

    fn body(&self) -> Body {
        match self.central {
            CentralBody::Earth => Body::Earth,
            CentralBody::Moon => Body::Moon,
        }
    }

    /// Everything at coordinate time `t_s` (s since the time origin).
    pub fn at(&self, t_s: Dd) -> Result<Environment, FilterError> {
        let tdb = self
            .propagation
            .tdb_at(t_s)
            .ok_or(FilterError::NoEphemeris)?;
        let c = self.body();
        let central_pos = self.position(c, tdb)?;
        let central_vel = (self.position(c, tdb.add_seconds(VEL_H_S))?
            - self.position(c, tdb.add_seconds(-VEL_H_S))?)
            / (2.0 * VEL_H_S);
        let sun = self.position(Body::Sun, tdb)? - central_pos;
        let (other, gm_other, pole) = match self.central {
            CentralBody::Earth if self.pole_of_date => (Body::Moon, GM_MOON, earth_pole(tdb)),
            CentralBody::Earth => (Body::Moon, GM_MOON, Vector3::z()),
            CentralBody::Moon => (Body::Earth, GM_EARTH, moon_pole()),
        };
        let o = self.position(other, tdb)? - central_pos;
        Ok(Environment {
            central_pos,
            central_vel,
            third: vec![(sun, GM_SUN), (o, gm_other)],
            pole,
            spin: None,
            reference: None,
        })
    }

    /// `earth-site`'s bodies at coordinate time `t_s`: the Sun's
    /// barycentric position and velocity (what the geocentre is measured
    /// from), and the Moon and the planets relative to the Sun with their
    /// GM (the third bodies of the geocentre's heliocentric motion: the
    /// Moon alone moves it by ~8 km in 6 h off a two-body ellipse).
    #[allow(clippy::type_complexity)]
    pub fn sun_and_third_bodies(
        &self,
        t_s: Dd,
    ) -> Result<((Vector3<f64>, Vector3<f64>), Vec<(Vector3<f64>, f64)>), FilterError> {
        let tdb = self
            .propagation
            .tdb_at(t_s)
            .ok_or(FilterError::NoEphemeris)?;
        let pos = self.position(Body::Sun, tdb)?;
        let vel = (self.position(Body::Sun, tdb.add_seconds(VEL_H_S))?
            - self.position(Body::Sun, tdb.add_seconds(-VEL_H_S))?)
            / (2.0 * VEL_H_S);
        let mut third = Vec::with_capacity(GEOCENTRE_THIRD_BODIES.len());
        for (body, gm) in GEOCENTRE_THIRD_BODIES {
            third.push((self.position(body, tdb)? - pos, gm));
        }
        Ok(((pos, vel), third))
    }
}

/// The third bodies of the geocentre's motion about the Sun, with their GM
/// (the planets' system values of PINT's mass ratios; the Earth's own mass
/// is in the two-body term, [`EARTH_SITE_TWO_BODY_GM`]).
pub const GEOCENTRE_THIRD_BODIES: [(Body, f64); 8] = [
    (Body::Moon, GM_MOON),
    (Body::Mercury, GM_SUN / mass_ratio::MERCURY),
    (Body::Venus, GM_SUN / mass_ratio::VENUS),
    (Body::Mars, GM_SUN / mass_ratio::MARS),
    (Body::Jupiter, GM_SUN / mass_ratio::JUPITER),
    (Body::Saturn, GM_SUN / mass_ratio::SATURN),
    (Body::Uranus, GM_SUN / mass_ratio::URANUS),
    (Body::Neptune, GM_SUN / mass_ratio::NEPTUNE),
];

/// GM of the geocentre's two-body motion about the Sun with an ephemeris:
/// G(M☉ + M⊕), the Sun's pull and its reflex to the Earth (the Earth's
/// share, 3e-6 of the pull, is ~4 m in 6 h).
pub const EARTH_SITE_TWO_BODY_GM: f64 = GM_SUN + GM_EARTH;

/// The pull of third bodies `third` (positions relative to the origin body,
/// GM) on a point at `p` relative to it, less their pull on the origin
/// body (whose path is read, not integrated), m/s².
pub fn third_body_pull(p: &Vector3<f64>, third: &[(Vector3<f64>, f64)]) -> Vector3<f64> {
    let mut a = Vector3::zeros();
    for (rb, gmb) in third {
        let d = rb - p;
        let dn = d.norm();
        let rn = rb.norm();
        a += *gmb * (d / (dn * dn * dn) - rb / (rn * rn * rn));
    }
    a
}
