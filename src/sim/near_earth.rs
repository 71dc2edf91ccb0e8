//! A satellite in low Earth orbit about the ephemeris' Earth, for the
//! Earth's own Shapiro delay: the other Earth-bound presets ride a
//! Keplerian model Earth ([`super::observatory`]) that is nowhere near the
//! ephemeris' one, so their Earth term is that of a far-away Earth (ps).
//! Here the Earth's heliocentric ellipse osculates the ephemeris' Earth at
//! mid-run, so the receiver stays within ~1 km of the ephemeris' geocentre
//! plus its orbit over a few thousand seconds (the Moon's pull and the
//! Sun's offset from the barycentre are left out), and the Earth's term is
//! the real one (~0.3 ns, varying by tens of ps with the geometry).

use nalgebra::Vector3;

use super::kepler::{KeplerElements, GM_SUN};
use super::observatory::EarthOrbiter;
use super::{Scenario, SimError};
use crate::ephemeris::{Body, Ephemeris};
use crate::gravity::Propagation;
use crate::source::six_msp_set;
use crate::timescale::Tdb;

/// The Earth's barycentric ellipse osculating the ephemeris' Earth at
/// coordinate time `t_mid_s` (TDB `origin` + t), ICRS-equator elements
/// about the origin with the Sun's GM.
pub fn ephemeris_earth_elements(
    eph: &Ephemeris,
    origin: Tdb,
    t_mid_s: f64,
) -> Result<KeplerElements, SimError> {
    // Central difference over ±60 s: the velocity to ~1e-6 m/s.
    const H: f64 = 60.0;
    let at = |dt: f64| eph.position_m(Body::Earth, origin.add_seconds(t_mid_s + dt));
    let p: Vector3<f64> = at(0.0)?;
    let v = (at(H)? - at(-H)?) / (2.0 * H);
    KeplerElements::from_state(&p, &v, GM_SUN, t_mid_s)
}

impl Scenario {
    /// The ISS-like orbit of [`Scenario::leo`] about the ephemeris' Earth
    /// ([`ephemeris_earth_elements`] at mid-run), six millisecond pulsars,
    /// 100 ns, every 1 s, 6000 s; transparent Earth, as `leo`. `gravity`
    /// gives the ephemeris and the TDB of t = 0 (and, unless flat, the
    /// delay the pulses carry; with `planets` the Earth's term).
    pub fn leo_ephemeris(gravity: Propagation) -> Result<Scenario, SimError> {
        let duration = 6000.0;
        let eph = gravity.ephemeris().ok_or(SimError::BadParameter {
            name: "leo-ephem ephemeris",
            value: 0.0,
            why: "the leo-ephem scenario needs an ephemeris and a time origin (Propagation::new)",
        })?;
        let origin = gravity
            .tdb_at(crate::dd::Dd::ZERO)
            .expect("a propagation with an ephemeris has a time origin");
        let earth = ephemeris_earth_elements(eph, origin, duration / 2.0)?;
        let wl = EarthOrbiter::new(KeplerElements::leo(), earth)?;
        Ok(
            Scenario::base("leo-ephem", six_msp_set(), std::sync::Arc::new(wl))
                .noise_s(1e-7)
                .every_s(1.0)
                .duration_s(duration)
                .gravity(gravity),
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dd::Dd;
    use crate::gravity::{PropagationModel, ReceiverSite};
    use crate::sim::worldline::to_f64_vec;
    use std::sync::Arc;

    #[test]
    fn the_model_earth_follows_the_ephemeris() {
        let eph = Arc::new(Ephemeris::embedded());
        let origin = Tdb::from_mjd(60800, Dd::ZERO);
        let el = ephemeris_earth_elements(&eph, origin, 3000.0).unwrap();
        let sc = Scenario::leo_ephemeris(Propagation::new(
            PropagationModel::SunPlanets,
            eph.clone(),
            origin,
            ReceiverSite::Auto,
        ))
        .unwrap();
        let orbiter = EarthOrbiter::new(KeplerElements::leo(), el).unwrap();
        for t in [0.0, 3000.0, 6000.0] {
            let g = to_f64_vec(&orbiter.geocentre(Dd::from_f64(t)).pos_m);
            let want = eph.position_m(Body::Earth, origin.add_seconds(t)).unwrap();
            let d = (g - want).norm();
            assert!(d < 5e3, "{t}: the model Earth is {d} m off");
            // The receiver is in orbit about it: 6778 km ± 5 km.
            let x = to_f64_vec(&sc.worldline.state(Dd::from_f64(t)).pos_m);
            let r = (x - want).norm();
            assert!((r - 6.778e6).abs() < 1e4, "{t}: {r}");
        }
        assert!(Scenario::leo_ephemeris(Propagation::flat()).is_err());
    }
}
