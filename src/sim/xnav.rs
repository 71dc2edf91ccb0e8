//! The X-ray navigation case: an ISS-like orbit (400 km, 51.6°) under the
//! truth dynamics of [`super::dynamics`], about the ephemeris' Earth, and
//! the pulsars of an X-ray navigation set, observed one at a time
//! ([`super::schedule`]). [`sextant_case`] is the SEXTANT-like data set:
//! the four SEXTANT pulsars, 78 TOAs in 2.2 days (33, 30, 13, 2), σ drawn
//! in [1, 5] µs.
//!
//! Pulsar positions and frequencies: ATNF Pulsar Catalogue (Manchester et
//! al. 2005, AJ 129, 1993), psrcat.db version 1.59 as packaged by
//! kernsuite-debian/psrcat (tag 1.59-1). J0218+4232 and J1939+2134
//! (B1937+21) are listed there with P0; their F0 is 1/P0. J0030+0451 is
//! listed in ecliptic coordinates (ELONG/ELAT). The same values are in
//! `launch_params/xnav_iss.yaml`.

use std::sync::Arc;

use nalgebra::Vector3;

use crate::dd::Dd;
use crate::ephemeris::Ephemeris;
use crate::gravity::{Propagation, PropagationModel, ReceiverSite};
use crate::source::{Direction, Source, SpinModel};
use crate::timescale::Tdb;

use super::dynamics::{DynamicsOrbit, TruthForces};
use super::kepler::{KeplerElements, KeplerOrbit, ReferencePlane, GM_EARTH};
use super::observatory::WGS84_A_M;
use super::scenario::{Scenario, Simulation};
use super::schedule::Schedule;
use super::SimError;

/// TDB MJD of coordinate time 0 of the X-ray navigation runs (2025-05-19,
/// the `simulate` command's origin too).
pub const XNAV_TIME_ORIGIN_MJD: i64 = 60800;
/// The SEXTANT run's length: 2.2 days, s.
pub const SEXTANT_DURATION_S: f64 = 2.2 * 86_400.0;
/// SEXTANT's measurements per pulsar (J0218+4232, B1821−24, J0030+0451,
/// J0437−4715): 78 in all.
pub const SEXTANT_VISITS: [u32; 4] = [33, 30, 13, 2];
/// The truth integrator's step, s (RK4: centimetres over days, tested).
pub const XNAV_STEP_S: f64 = 2.0;
/// The orbit is integrated this much past the run, s.
const HORIZON_MARGIN_S: f64 = 3_600.0;

/// (name, F0 text in Hz, direction) from psrcat 1.59.
fn catalogue() -> [(&'static str, &'static str, Direction); 5] {
    let ra = |h: f64, m: f64, s: f64| (h + m / 60.0 + s / 3600.0) * 15.0;
    let dec = |sign: f64, d: f64, m: f64, s: f64| sign * (d + m / 60.0 + s / 3600.0);
    [
        (
            "J0218+4232",
            "430.46105454574755",
            Direction::radec_deg(ra(2.0, 18.0, 6.358569), dec(1.0, 42.0, 32.0, 17.37515)),
        ),
        (
            "B1821-24",
            "327.40559048006",
            Direction::radec_deg(ra(18.0, 24.0, 32.00788), dec(-1.0, 24.0, 52.0, 10.834)),
        ),
        (
            "J0030+0451",
            "205.530699110769",
            Direction::ecliptic_deg(8.910354709, 1.4456968),
        ),
        (
            "J0437-4715",
            "173.6879458121843",
            Direction::radec_deg(ra(4.0, 37.0, 15.8961737), dec(-1.0, 47.0, 15.0, 9.110714)),
        ),
        (
            "B1937+21",
            "641.92822458235945",
            Direction::radec_deg(ra(19.0, 39.0, 38.561224), dec(1.0, 21.0, 34.0, 59.1257)),
        ),
    ]
}

/// The five pulsars of the X-ray navigation set: J0218+4232, B1821−24,
/// J0030+0451, J0437−4715, B1937+21 (constant frequency: no F1).
pub fn xnav_pulsars() -> Vec<Source> {
    catalogue()
        .into_iter()
        .map(|(name, f0, dir)| {
            let f0_hz = Dd::parse_decimal(f0).expect("catalogue text is a decimal");
            Source::new(
                name,
                SpinModel {
                    f0_hz,
                    f1_hz_per_s: 0.0,
                },
                dir,
            )
            .expect("catalogue values are valid")
        })
        .collect()
}

/// The four SEXTANT pulsars (the first four of [`xnav_pulsars`]).
pub fn sextant_pulsars() -> Vec<Source> {
    xnav_pulsars().into_iter().take(4).collect()
}

/// The ISS-like orbit: 400 km above the WGS84 equatorial radius
/// (a = 6778.137 km), e = 0.0005, i = 51.6°, node 30°, pericentre 0°,
/// mean anomaly 0 at t = 0, geocentric ICRS-equator elements.
pub fn iss_elements() -> KeplerElements {
    KeplerElements {
        a_m: WGS84_A_M + 400e3,
        e: 0.0005,
        i_rad: 51.6f64.to_radians(),
        raan_rad: 30f64.to_radians(),
        argp_rad: 0.0,
        mean_anomaly_rad: 0.0,
        gm: GM_EARTH,
        plane: ReferencePlane::Equator,
    }
}

/// The truth orbit of the ISS-like case: the osculating [`iss_elements`]
/// at t = 0 under [`TruthForces::full`] (seeded atmosphere), integrated
/// over `duration_s` (plus an hour).
pub fn iss_truth_orbit(
    eph: Arc<Ephemeris>,
    origin: Tdb,
    duration_s: f64,
    seed: u64,
) -> Result<DynamicsOrbit, SimError> {
    let (r0, v0, _) = KeplerOrbit::new(iss_elements())?.relative_state(Dd::ZERO);
    let r0 = Vector3::new(r0[0].to_f64(), r0[1].to_f64(), r0[2].to_f64());
    let forces = TruthForces::full(eph, origin, seed);
    DynamicsOrbit::new(&forces, r0, v0, duration_s + HORIZON_MARGIN_S, XNAV_STEP_S)
}

impl Scenario {
    /// `xnav-iss`: the ISS-like truth orbit ([`iss_truth_orbit`]) over
    /// `duration_s`, the five X-ray navigation pulsars, noiseless, flat
    /// propagation with the time origin `origin` (so that bags are dated and
    /// the Earth can be placed); `seed` is the run's seed and the
    /// atmosphere's. Observe it with a [`Schedule`]. The duration must not
    /// be lengthened afterwards (the orbit is integrated for this one).
    pub fn xnav_iss(
        eph: Arc<Ephemeris>,
        origin: Tdb,
        duration_s: f64,
        seed: u64,
    ) -> Result<Scenario, SimError> {
        if !(duration_s.is_finite() && duration_s > 0.0 && duration_s <= 30.0 * 86_400.0) {
            return Err(SimError::BadParameter {
                name: "xnav-iss duration",
                value: duration_s,
                why: "must be in (0, 30 days] seconds",
            });
        }
        let wl = iss_truth_orbit(eph.clone(), origin, duration_s, seed)?;
        let gravity = Propagation::new(PropagationModel::Flat, eph, origin, ReceiverSite::Auto);
        Ok(Scenario::base("xnav-iss", xnav_pulsars(), Arc::new(wl))
            .noise_s(0.0)
            .duration_s(duration_s)
            .seed(seed)
            .gravity(gravity))
    }
}

/// The SEXTANT schedule: [`SEXTANT_VISITS`] interleaved in 78 dwells of
/// 2.2 days / 78 (2437 s), σ uniform in [1, 5] µs.
pub fn sextant_schedule() -> Schedule {
    Schedule::weighted(SEXTANT_VISITS.to_vec(), SEXTANT_DURATION_S / 78.0)
}

/// The SEXTANT-like case: [`Scenario::xnav_iss`] over 2.2 days with the four
/// SEXTANT pulsars (embedded ephemeris, t = 0 at TDB MJD 60800) and
/// [`sextant_schedule`].
pub fn sextant_case(seed: u64) -> Result<(Scenario, Schedule), SimError> {
    let eph = Arc::new(Ephemeris::embedded());
    let origin = Tdb::from_mjd(XNAV_TIME_ORIGIN_MJD, Dd::ZERO);
    let mut sc =
        Scenario::xnav_iss(eph, origin, SEXTANT_DURATION_S, seed)?.sources(sextant_pulsars());
    sc.name = "xnav-sextant".into();
    Ok((sc, sextant_schedule()))
}

/// Simulates [`sextant_case`]: 78 arrivals and the truth.
pub fn simulate_sextant(seed: u64) -> Result<Simulation, SimError> {
    let (sc, schedule) = sextant_case(seed)?;
    schedule.simulate(&sc)
}
