//! A heliocentric cruise whose line of sight to one pulsar passes close to
//! the Sun: the case where the solar Shapiro delay is largest and changes
//! fastest. The receiver moves uniformly (barycentric ICRS, 30 km/s) 1 AU
//! from the Sun, and at mid-run the Sun is `elongation_deg` from the pulsar
//! as seen from the receiver (it moves away from that minimum on both
//! sides). The Sun's position is the ephemeris', at the scenario's time
//! origin + mid-run, so the geometry is the real one of that date.

use nalgebra::Vector3;

use super::worldline::Uniform;
use super::{Scenario, SimError};
use crate::ephemeris::{Body, Ephemeris};
use crate::gravity::{Propagation, AU_M};
use crate::source::six_msp_set;
use crate::timescale::Tdb;

/// The receiver's speed, m/s.
pub const SUN_PASS_SPEED_M_S: f64 = 30e3;

/// The uniform world-line that sees the Sun `elongation_deg` from the unit
/// vector `nhat` at coordinate time `t_mid_s` (TDB `origin` + t), 1 AU
/// from the Sun, moving perpendicular to both the pulsar and the Sun
/// directions.
pub fn sun_pass_worldline(
    eph: &Ephemeris,
    origin: Tdb,
    nhat: &Vector3<f64>,
    elongation_deg: f64,
    t_mid_s: f64,
) -> Result<Uniform, SimError> {
    if !(elongation_deg.is_finite() && elongation_deg > 0.3 && elongation_deg < 180.0) {
        return Err(SimError::BadParameter {
            name: "solar elongation",
            value: elongation_deg,
            why: "must be between 0.3 degrees (outside the Sun's disc) and 180 degrees",
        });
    }
    let sun = eph.position_m(Body::Sun, origin.add_seconds(t_mid_s))?;
    let n = nhat.normalize();
    // A unit vector perpendicular to n (any: the ecliptic-ish z axis unless
    // n is along it).
    let helper = if n.z.abs() < 0.9 {
        Vector3::z()
    } else {
        Vector3::x()
    };
    let p = n.cross(&helper).normalize();
    let e = elongation_deg.to_radians();
    let towards_sun = n * e.cos() + p * e.sin();
    let x_mid = sun - towards_sun * AU_M;
    let v = n.cross(&p).normalize() * SUN_PASS_SPEED_M_S;
    Uniform::new(x_mid - v * t_mid_s, v)
}

impl Scenario {
    /// A one-day heliocentric cruise, six millisecond pulsars, the line of
    /// sight to the first (J1730-2304, near the ecliptic) passing 5° from
    /// the Sun at mid-run; one pulse per pulsar every 10 s, 100 ns noise.
    /// `gravity` gives the ephemeris and the TDB of t = 0 for the geometry
    /// (and, unless flat, the delay the pulses carry).
    pub fn sun_pass(gravity: Propagation) -> Result<Scenario, SimError> {
        let sources = six_msp_set();
        let duration = 86_400.0;
        let eph = gravity.ephemeris().ok_or(SimError::BadParameter {
            name: "sun-pass ephemeris",
            value: 0.0,
            why: "the sun-pass scenario needs an ephemeris and a time origin (Propagation::new)",
        })?;
        let origin = gravity
            .tdb_at(crate::dd::Dd::ZERO)
            .expect("a propagation with an ephemeris has a time origin");
        let wl = sun_pass_worldline(eph, origin, &sources[0].nhat(), 5.0, duration / 2.0)?;
        Ok(Scenario::base("sun-pass", sources, std::sync::Arc::new(wl))
            .noise_s(1e-7)
            .every_s(10.0)
            .duration_s(duration)
            .gravity(gravity))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::gravity::{PropagationModel, ReceiverSite};
    use std::sync::Arc;

    #[test]
    fn the_sun_is_five_degrees_from_the_pulsar_at_mid_run_and_further_elsewhere() {
        let eph = Arc::new(Ephemeris::embedded());
        let origin = Tdb::from_mjd(60800, crate::dd::Dd::ZERO);
        let g = Propagation::new(
            PropagationModel::Sun,
            eph.clone(),
            origin,
            ReceiverSite::OnEarth,
        );
        let sc = Scenario::sun_pass(g).unwrap();
        let n = sc.sources[0].nhat();
        let angle = |t: f64| {
            let s = sc.worldline.state(crate::dd::Dd::from_f64(t));
            let x = Vector3::new(
                s.pos_m[0].to_f64(),
                s.pos_m[1].to_f64(),
                s.pos_m[2].to_f64(),
            );
            let sun = eph.position_m(Body::Sun, origin.add_seconds(t)).unwrap();
            let u = (sun - x).normalize();
            (
                u.dot(&n).clamp(-1.0, 1.0).acos().to_degrees(),
                (sun - x).norm() / AU_M,
            )
        };
        let (mid, r) = angle(43_200.0);
        assert!((mid - 5.0).abs() < 1e-4, "{mid}");
        assert!((r - 1.0).abs() < 1e-6, "{r}");
        let (start, _) = angle(0.0);
        let (end, _) = angle(86_400.0);
        assert!(start > mid && end > mid && start < 5.2, "{start} {end}");
    }
}
