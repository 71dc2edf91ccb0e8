//! Gravitational light delay (Shapiro delay) of the Sun and the planets, and
//! the propagation context the solver applies it with.
//!
//! Two conventions:
//! * **Plane wave** ([`plane_wave_delay_s`]), for pulsars whose pulse
//!   numbers come from a timing model: tempo2's and PINT's
//!   `Δ = −2 GM/c³ ln((r − r·n̂)/1 AU)`, r the receiver→body vector, n̂ the
//!   direction to the pulsar. The 1-AU normalisation fixes the constant part
//!   (it only decides which wave front gets which pulse number), so using
//!   the same formula makes the pulse numbers mean what the timing model
//!   says.
//! * **Two points** ([`two_point_delay_s`]), for a beacon at a finite
//!   distance: the exact first-order delay between emitter and receiver.
//!
//! [`SolarSystemDelay::delay_s`] sums the bodies of a [`PropagationModel`]
//! for one source at one reception event; [`Propagation`] carries the model,
//! the ephemeris and the TDB of coordinate time zero into the solver.

use std::fmt;
use std::str::FromStr;
use std::sync::Arc;

use nalgebra::Vector3;
use thiserror::Error;

use crate::ephemeris::{Body, Ephemeris, EphemerisError};
use crate::source::C_M_PER_S;
use crate::timescale::Tdb;

/// The astronomical unit, m (IAU 2012, exact): the normalisation of the
/// plane-wave logarithm (PINT's `astropy.constants.au`).
pub const AU_M: f64 = 149_597_870_700.0;

/// GM of the Sun, m³/s². PINT's `GMsun` (pint/__init__.py, "from
/// ssd.jpl.nasa.gov/?constants, grabbed on 30 Dec 2013"), so that the delay
/// is PINT's to the last digit.
pub const GM_SUN: f64 = 1.327_124_400_18e20;

/// Sun/planet-system mass ratios of PINT (pint/__init__.py: `Tjupiter =
/// Tsun / 1047.3486` etc., the DE405/IAU 1976 values).
pub mod mass_ratio {
    /// Sun / Mercury.
    pub const MERCURY: f64 = 6_023_600.0;
    /// Sun / Venus.
    pub const VENUS: f64 = 408_523.71;
    /// Sun / (Earth + Moon).
    pub const EARTH_MOON: f64 = 328_900.56;
    /// Sun / Mars system.
    pub const MARS: f64 = 3_098_708.0;
    /// Sun / Jupiter system.
    pub const JUPITER: f64 = 1_047.348_6;
    /// Sun / Saturn system.
    pub const SATURN: f64 = 3_497.898;
    /// Sun / Uranus system.
    pub const URANUS: f64 = 22_902.98;
    /// Sun / Neptune system.
    pub const NEPTUNE: f64 = 19_412.24;
}

/// GM of the Earth alone, m³/s² (IERS Conventions 2010, table 1.1): the
/// Earth's term for a receiver off the Earth, placed at the Earth's centre.
pub const GM_EARTH: f64 = 3.986_004_418e14;

/// The planets of [`PropagationModel::SunPlanets`] (PINT's `PLANET_SHAPIRO Y`
/// set) with their GM, m³/s².
pub const PLANETS: [(Body, f64); 5] = [
    (Body::Jupiter, GM_SUN / mass_ratio::JUPITER),
    (Body::Saturn, GM_SUN / mass_ratio::SATURN),
    (Body::Venus, GM_SUN / mass_ratio::VENUS),
    (Body::Uranus, GM_SUN / mass_ratio::URANUS),
    (Body::Neptune, GM_SUN / mass_ratio::NEPTUNE),
];

/// Which gravitational delays the measurement model includes.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum PropagationModel {
    /// Flat spacetime: no delay (the paper).
    #[default]
    Flat,
    /// The Sun's delay.
    Sun,
    /// The Sun, Jupiter, Saturn, Venus, Uranus, Neptune (and the Earth for a
    /// receiver off the Earth).
    SunPlanets,
}

impl PropagationModel {
    /// The name in files and flags: `flat`, `sun`, `planets`.
    pub fn name(self) -> &'static str {
        match self {
            PropagationModel::Flat => "flat",
            PropagationModel::Sun => "sun",
            PropagationModel::SunPlanets => "planets",
        }
    }
}

impl fmt::Display for PropagationModel {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// Why a propagation model name was refused.
#[derive(Debug, Error, Clone, PartialEq, Eq)]
#[error("unknown propagation model {0:?}; give flat (or none), sun or planets")]
pub struct UnknownModel(pub String);

impl FromStr for PropagationModel {
    type Err = UnknownModel;

    /// `flat` (alias `none`, as in `simulate --gravity none`), `sun`,
    /// `planets`; case-insensitive.
    fn from_str(s: &str) -> Result<PropagationModel, UnknownModel> {
        match s.trim().to_ascii_lowercase().as_str() {
            "flat" | "none" => Ok(PropagationModel::Flat),
            "sun" => Ok(PropagationModel::Sun),
            "planets" => Ok(PropagationModel::SunPlanets),
            _ => Err(UnknownModel(s.to_string())),
        }
    }
}

/// Plane-wave (tempo2/PINT) Shapiro delay of one body, s:
/// `−2 GM/c³ ln((|r| − r·n̂)/1 AU)`, r = body − receiver, n̂ the unit vector
/// towards the source. Positive towards the body, negative for sources more
/// than ~90° from the Sun (the 1-AU normalisation).
pub fn plane_wave_delay_s(
    receiver_ssb_m: &Vector3<f64>,
    body_ssb_m: &Vector3<f64>,
    gm: f64,
    nhat: &Vector3<f64>,
) -> f64 {
    let r = body_ssb_m - receiver_ssb_m;
    let t_body = gm / (C_M_PER_S * C_M_PER_S * C_M_PER_S);
    -2.0 * t_body * ((r.norm() - r.dot(nhat)) / AU_M).ln()
}

/// Two-point Shapiro delay of one body for an emitter at a finite distance,
/// s: `(2GM/c³) ln((|re| + |rr| + |rer|) / (|re| + |rr| − |rer|))`, with
/// re, rr the body→emitter and body→receiver vectors and rer the
/// emitter→receiver vector (first post-Newtonian order, body at rest at its
/// position at reception). For an emitter far away along n̂ it tends to the
/// plane-wave delay plus the constant `(2GM/c³) ln(2|re|/1 AU)`: the same
/// variation, a different constant.
pub fn two_point_delay_s(
    emitter_ssb_m: &Vector3<f64>,
    receiver_ssb_m: &Vector3<f64>,
    body_ssb_m: &Vector3<f64>,
    gm: f64,
) -> f64 {
    let re = (emitter_ssb_m - body_ssb_m).norm();
    let rr = (receiver_ssb_m - body_ssb_m).norm();
    let rer = (receiver_ssb_m - emitter_ssb_m).norm();
    let t_body = gm / (C_M_PER_S * C_M_PER_S * C_M_PER_S);
    2.0 * t_body * ((re + rr + rer) / (re + rr - rer)).ln()
}

/// Where the receiver is, for the Earth's own term.
///
/// Why the Earth's term depends on it: tempo2 and PINT leave the Earth's
/// delay out for an observatory, so pulse numbers from a ground timing
/// model mean "no Earth term" (and for any source above the horizon it is
/// 0.28–0.30 ns, nearly the same for all, which the clock absorbs). For a
/// spacecraft the term changes with geometry (cm of range in low Earth
/// orbit) and belongs in the model. The data (`SourceSet`) do not say where
/// the receiver is; its own estimate does, so [`ReceiverSite::Auto`], the
/// default, decides at each evaluation.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum ReceiverSite {
    /// On the Earth when the receiver is within [`GROUND_SHELL_M`] of the
    /// ephemeris' geocentre, off it beyond (a satellite in the lowest
    /// orbits is at 160 km or more). A ground fix worse than 100 km
    /// outwards may get the term: it moves such a fix by well under a
    /// metre (the term is nearly common to all sources).
    #[default]
    Auto,
    /// On (or at) the Earth: the Earth's delay is not modelled (tempo2/PINT
    /// leave it out for an observatory).
    OnEarth,
    /// Off the Earth (a spacecraft): with [`PropagationModel::SunPlanets`] the
    /// Earth's delay is added.
    OffEarth,
}

/// Geocentric distance below which [`ReceiverSite::Auto`] counts a receiver
/// as on the Earth: the equatorial radius (WGS84) plus 100 km (the Kármán
/// line), m.
pub const GROUND_SHELL_M: f64 = 6_378_137.0 + 100_000.0;

/// Body positions at one instant, shared by every source of a fix.
#[derive(Clone, Debug)]
pub struct BodyPositions {
    bodies: Vec<(Vector3<f64>, f64)>,
    /// The Earth (position, GM) when its term may apply, and the site rule.
    earth: Option<Vector3<f64>>,
    site: ReceiverSite,
}

impl BodyPositions {
    /// Whether the Earth's term applies to a receiver at `receiver_ssb_m`.
    pub fn earth_applies(&self, receiver_ssb_m: &Vector3<f64>) -> bool {
        match (self.earth, self.site) {
            (None, _) | (_, ReceiverSite::OnEarth) => false,
            (Some(_), ReceiverSite::OffEarth) => true,
            (Some(e), ReceiverSite::Auto) => (receiver_ssb_m - e).norm() > GROUND_SHELL_M,
        }
    }
}

/// The sum of the delays of a model's bodies.
pub struct SolarSystemDelay;

impl SolarSystemDelay {
    /// The bodies (position m, GM) of `model` at `tdb`.
    pub fn bodies(
        eph: &Ephemeris,
        model: PropagationModel,
        site: ReceiverSite,
        tdb: Tdb,
    ) -> Result<BodyPositions, EphemerisError> {
        let list: Vec<(Body, f64)> = match model {
            PropagationModel::Flat => Vec::new(),
            PropagationModel::Sun => vec![(Body::Sun, GM_SUN)],
            PropagationModel::SunPlanets => {
                let mut v = vec![(Body::Sun, GM_SUN)];
                v.extend(PLANETS);
                v
            }
        };
        let earth = if model == PropagationModel::SunPlanets && site != ReceiverSite::OnEarth {
            Some(eph.position_m(Body::Earth, tdb)?)
        } else {
            None
        };
        let bodies = list
            .into_iter()
            .map(|(b, gm)| Ok((eph.position_m(b, tdb)?, gm)))
            .collect::<Result<_, EphemerisError>>()?;
        Ok(BodyPositions {
            bodies,
            earth,
            site,
        })
    }

    /// Plane-wave delay of a source in direction `nhat` at a receiver at
    /// `receiver_ssb_m`, summed over the bodies, s (the Earth's term as the
    /// site rule decides there).
    pub fn delay_with(
        bodies: &BodyPositions,
        nhat: &Vector3<f64>,
        receiver_ssb_m: &Vector3<f64>,
    ) -> f64 {
        let earth = bodies.earth_applies(receiver_ssb_m);
        Self::delay_with_earth(bodies, nhat, receiver_ssb_m, earth)
    }

    /// [`SolarSystemDelay::delay_with`] with the Earth's term decided by the
    /// caller (`earth`; ignored when the model has no Earth term), so that
    /// neighbouring events of one derivative share one decision.
    pub fn delay_with_earth(
        bodies: &BodyPositions,
        nhat: &Vector3<f64>,
        receiver_ssb_m: &Vector3<f64>,
        earth: bool,
    ) -> f64 {
        let others: f64 = bodies
            .bodies
            .iter()
            .map(|(pos, gm)| plane_wave_delay_s(receiver_ssb_m, pos, *gm, nhat))
            .sum();
        match bodies.earth {
            Some(e) if earth => others + plane_wave_delay_s(receiver_ssb_m, &e, GM_EARTH, nhat),
            _ => others,
        }
    }

    /// The plane-wave delay of `model` for a source towards `nhat`, received
    /// at `receiver_ssb_m` at `tdb` (bodies at their reception-time
    /// positions, as tempo2/PINT do), s.
    pub fn delay_s(
        eph: &Ephemeris,
        model: PropagationModel,
        site: ReceiverSite,
        nhat: &Vector3<f64>,
        receiver_ssb_m: &Vector3<f64>,
        tdb: Tdb,
    ) -> Result<f64, EphemerisError> {
        let b = Self::bodies(eph, model, site, tdb)?;
        Ok(Self::delay_with(&b, nhat, receiver_ssb_m))
    }
}

/// Why the gravitational delay could not be applied.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum PropagationError {
    /// Coordinates relative to the first reception have no absolute time or
    /// position to evaluate the delay at.
    #[error("the gravitational delay ({model}) needs absolute coordinates: give pulse numbers (origin: absolute), or use propagation model flat")]
    NeedsAbsolute {
        /// The model asked for.
        model: PropagationModel,
    },
    /// The ephemeris could not answer.
    #[error(transparent)]
    Ephemeris(#[from] EphemerisError),
    /// The delay iteration did not settle.
    #[error("the gravitational delay correction did not settle below 1 ps in {passes} passes (last change {change_s:.3e} s); the geometry is too weak for a fix")]
    NotConverged {
        /// Passes made.
        passes: usize,
        /// Last change of the largest correction, s.
        change_s: f64,
    },
}

/// The propagation part of the measurement model, as the solver needs it:
/// the model, the ephemeris, the TDB of coordinate time zero (with pulse
/// numbers, the timing model's PEPOCH: `SourceSet.time_origin_mjd`) and the
/// receiver's site.
#[derive(Clone, Debug, Default)]
pub struct Propagation {
    model: PropagationModel,
    ephemeris: Option<Arc<Ephemeris>>,
    time_origin: Option<Tdb>,
    site: ReceiverSite,
}

impl PartialEq for Propagation {
    fn eq(&self, o: &Propagation) -> bool {
        let same_eph = match (&self.ephemeris, &o.ephemeris) {
            (None, None) => true,
            (Some(a), Some(b)) => Arc::ptr_eq(a, b),
            _ => false,
        };
        self.model == o.model
            && same_eph
            && self.time_origin == o.time_origin
            && self.site == o.site
    }
}

impl Propagation {
    /// Flat spacetime (no ephemeris needed): today's numbers.
    pub fn flat() -> Propagation {
        Propagation::default()
    }

    /// A model with its ephemeris; `time_origin` is the TDB of coordinate
    /// time 0.
    pub fn new(
        model: PropagationModel,
        ephemeris: Arc<Ephemeris>,
        time_origin: Tdb,
        site: ReceiverSite,
    ) -> Propagation {
        Propagation {
            model,
            ephemeris: Some(ephemeris),
            time_origin: Some(time_origin),
            site,
        }
    }

    /// The model.
    pub fn model(&self) -> PropagationModel {
        self.model
    }

    /// The receiver's site.
    pub fn site(&self) -> ReceiverSite {
        self.site
    }

    /// Whether any delay is applied.
    pub fn is_flat(&self) -> bool {
        self.model == PropagationModel::Flat || self.ephemeris.is_none()
    }

    /// The ephemeris, if any.
    pub fn ephemeris(&self) -> Option<&Ephemeris> {
        self.ephemeris.as_deref()
    }

    /// TDB at coordinate time `t_s` (s since the time origin).
    pub fn tdb_at(&self, t_s: crate::dd::Dd) -> Option<Tdb> {
        self.time_origin
            .map(|o| Tdb::from_seconds_since_j2000(o.seconds_since_j2000() + t_s))
    }

    /// The delay of every source (unit vectors `nhats`) at the event
    /// `(c t, x)` and its rate along the 4-velocity `u` (dr/dτ, m/s of
    /// receiver clock): (Δ_N s, dΔ_N/dτ). All zero when flat.
    pub fn delays(
        &self,
        nhats: &[Vector3<f64>],
        event: &crate::frame::Event,
        u: &nalgebra::Vector4<f64>,
    ) -> Result<Vec<(f64, f64)>, EphemerisError> {
        let (Some(eph), Some(tdb)) = (self.ephemeris(), self.tdb_at(event.t_s())) else {
            return Ok(vec![(0.0, 0.0); nhats.len()]);
        };
        if self.model == PropagationModel::Flat {
            return Ok(vec![(0.0, 0.0); nhats.len()]);
        }
        // Central difference along the world line, ±H of receiver clock.
        const H: f64 = 1.0;
        let dt = u[0] / C_M_PER_S * H;
        let dx = Vector3::new(u[1], u[2], u[3]) * H;
        let at = SolarSystemDelay::bodies(eph, self.model, self.site, tdb)?;
        let plus = SolarSystemDelay::bodies(eph, self.model, self.site, tdb.add_seconds(dt))?;
        let minus = SolarSystemDelay::bodies(eph, self.model, self.site, tdb.add_seconds(-dt))?;
        let x = event.pos_m;
        let earth = at.earth_applies(&x);
        Ok(nhats
            .iter()
            .map(|n| {
                let d = SolarSystemDelay::delay_with_earth(&at, n, &x, earth);
                let dp = SolarSystemDelay::delay_with_earth(&plus, n, &(x + dx), earth);
                let dm = SolarSystemDelay::delay_with_earth(&minus, n, &(x - dx), earth);
                (d, (dp - dm) / (2.0 * H))
            })
            .collect())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_round_trip() {
        for m in [
            PropagationModel::Flat,
            PropagationModel::Sun,
            PropagationModel::SunPlanets,
        ] {
            assert_eq!(m.to_string().parse::<PropagationModel>().unwrap(), m);
        }
        assert_eq!(
            "NONE".parse::<PropagationModel>().unwrap(),
            PropagationModel::Flat
        );
        let e = "jupiter"
            .parse::<PropagationModel>()
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("\"jupiter\"") && e.contains("flat") && e.contains("planets"),
            "{e}"
        );
    }

    #[test]
    fn sun_constant_is_pints() {
        // PINT: Tsun = GMsun / c^3 = 4.9254909483e-6 s.
        let t = GM_SUN / C_M_PER_S.powi(3);
        assert!((t / 4.925_490_948_3e-6 - 1.0).abs() < 1e-10, "{t}");
        // Jupiter's T ~ 4.7028e-9 s, Saturn's 1.4081e-9 s (as PINT's, within
        // the 1e-10 spread of GM_sun values in use).
        let tj = PLANETS[0].1 / C_M_PER_S.powi(3);
        assert!((tj / 4.702_819_05e-9 - 1.0).abs() < 1e-9, "{tj}");
        let ts = PLANETS[1].1 / C_M_PER_S.powi(3);
        assert!((ts / 1.408_128_81e-9 - 1.0).abs() < 1e-9, "{ts}");
    }

    #[test]
    fn plane_wave_limits() {
        let sun = Vector3::zeros();
        let rx = Vector3::new(AU_M, 0.0, 0.0);
        let t = GM_SUN / C_M_PER_S.powi(3);
        // Source at 90 deg from the Sun, 1 AU away: ln(1) = 0.
        let d = plane_wave_delay_s(&rx, &sun, GM_SUN, &Vector3::new(0.0, 1.0, 0.0));
        assert!(d.abs() < 1e-20, "{d}");
        // Opposite the Sun: r - r.n = 2 AU, delay -2 T ln 2.
        let d = plane_wave_delay_s(&rx, &sun, GM_SUN, &Vector3::new(1.0, 0.0, 0.0));
        assert!((d + 2.0 * t * 2f64.ln()).abs() < 1e-18, "{d}");
        // Grazing the limb: 1 AU (1 - cos 0.27 deg) ~ the classic ~120 us.
        let th = 0.267f64.to_radians();
        let n = Vector3::new(-th.cos(), th.sin(), 0.0);
        let d = plane_wave_delay_s(&rx, &sun, GM_SUN, &n);
        assert!((1.1e-4..1.2e-4).contains(&d), "{d}");
    }

    #[test]
    fn two_point_tends_to_plane_wave_plus_a_constant() {
        let sun = Vector3::new(1e9, -2e9, 3e8);
        let rx = Vector3::new(1.2e11, 8e10, -3e10);
        let n = Vector3::new(0.3, -0.5, 0.8).normalize();
        for far in [1e16, 1e18] {
            let em = sun + n * far;
            let two = two_point_delay_s(&em, &rx, &sun, GM_SUN);
            let pw = plane_wave_delay_s(&rx, &sun, GM_SUN, &n);
            let constant = 2.0 * GM_SUN / C_M_PER_S.powi(3) * (2.0 * far / AU_M).ln();
            // Leading error ~ T |rr| / |re| (the emitter's finite distance).
            let tol = 2.0 * GM_SUN / C_M_PER_S.powi(3) * 10.0 * rx.norm() / far;
            assert!(
                (two - pw - constant).abs() < tol,
                "{far}: {}",
                two - pw - constant
            );
        }
        // Symmetric in emitter and receiver.
        let a = Vector3::new(3e11, 0.0, 1e10);
        let b = Vector3::new(-2e11, 5e10, 0.0);
        let d1 = two_point_delay_s(&a, &b, &sun, GM_SUN);
        let d2 = two_point_delay_s(&b, &a, &sun, GM_SUN);
        assert_eq!(d1, d2);
        assert!(d1 > 0.0);
    }

    #[test]
    fn planets_add_nanoseconds_and_the_earth_only_off_the_earth() {
        let eph = Ephemeris::embedded();
        let tdb = Tdb::from_mjd(60800, crate::dd::Dd::ZERO);
        let earth = eph.position_m(Body::Earth, tdb).unwrap();
        let jup = eph.position_m(Body::Jupiter, tdb).unwrap();
        // A source 1 degree from Jupiter as seen from the Earth.
        let to_j = (jup - earth).normalize();
        let perp = to_j.cross(&Vector3::z()).normalize();
        let n = (to_j + perp * 1f64.to_radians().tan()).normalize();
        let d = |m, site, x: &Vector3<f64>| {
            SolarSystemDelay::delay_s(&eph, m, site, &n, x, tdb).unwrap()
        };
        let sun = d(PropagationModel::Sun, ReceiverSite::OnEarth, &earth);
        let all = d(PropagationModel::SunPlanets, ReceiverSite::OnEarth, &earth);
        let jupiter_alone = plane_wave_delay_s(&earth, &jup, PLANETS[0].1, &n);
        // Jupiter at 1 deg, 4.4 AU: -2 T_J ln(4.4 (1 - cos 1deg)) ~ 69 ns. The
        // others are 9..30 AU away, where the 1-AU normalisation makes their
        // terms negative, -2 T ln(r (1 - cos)) >= -15 ns together (Saturn's
        // -2 T_S ln 20 = -8.4 ns at most).
        assert!((60e-9..75e-9).contains(&jupiter_alone), "{jupiter_alone}");
        let others = all - sun - jupiter_alone;
        assert!((-15e-9..0.0).contains(&others), "{others}");
        assert_eq!(
            d(PropagationModel::Flat, ReceiverSite::OnEarth, &earth),
            0.0
        );
        // Off the Earth (7000 km from its centre) the Earth's own term is added.
        let sc = earth + Vector3::new(7.0e6, 0.0, 0.0);
        let on = d(PropagationModel::SunPlanets, ReceiverSite::OnEarth, &sc);
        let off = d(PropagationModel::SunPlanets, ReceiverSite::OffEarth, &sc);
        let want = plane_wave_delay_s(&sc, &earth, GM_EARTH, &n);
        assert!(((off - on) - want).abs() < 1e-20, "{} vs {want}", off - on);
        assert!(want.abs() > 1e-14, "{want}");
        // Auto: off the Earth at 7000 km, on it at the surface.
        let auto = d(PropagationModel::SunPlanets, ReceiverSite::Auto, &sc);
        assert_eq!(auto, off);
        let ground = earth + Vector3::new(0.0, 0.0, 6.36e6);
        assert_eq!(
            d(PropagationModel::SunPlanets, ReceiverSite::Auto, &ground),
            d(PropagationModel::SunPlanets, ReceiverSite::OnEarth, &ground)
        );
        assert_ne!(
            d(
                PropagationModel::SunPlanets,
                ReceiverSite::OffEarth,
                &ground
            ),
            d(PropagationModel::SunPlanets, ReceiverSite::OnEarth, &ground)
        );
        // The shell's edge: 100 km above the equator.
        let b =
            SolarSystemDelay::bodies(&eph, PropagationModel::SunPlanets, ReceiverSite::Auto, tdb)
                .unwrap();
        let up = Vector3::new(1.0, 0.0, 0.0);
        assert!(!b.earth_applies(&(earth + up * (GROUND_SHELL_M - 1.0))));
        assert!(b.earth_applies(&(earth + up * (GROUND_SHELL_M + 1.0))));
        // The Sun-only model ignores the site.
        assert_eq!(
            d(PropagationModel::Sun, ReceiverSite::OffEarth, &sc),
            d(PropagationModel::Sun, ReceiverSite::OnEarth, &sc)
        );
    }
}
