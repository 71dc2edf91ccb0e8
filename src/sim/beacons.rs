//! Exact receptions from beacons on their world-lines, and the two beacon
//! presets (`beacons-leo`, `lunar`).
//!
//! Pulse k leaves the beacon when its clock reads k·T (the clock's inverse,
//! [`BeaconClock::emission_of_pulse`]); it reaches the receiver at the root
//! t_r of c (t_r − t_e) = |x_R(t_r) − x_B(t_e)| + c Δ (the two-point Shapiro
//! delay of the context's bodies at reception), solved forward by Newton on
//! the receiver's world-line. The solver's model solves the same condition
//! backward, from the reception event along the receiver's past light cone
//! ([`crate::beacon::light_time`]), so the two share the physics but not the
//! root finding. The receiver's clock shows its proper time (as for every
//! simulation, [`ProperTime`]). Pulses are sampled, one per source every
//! `interval_s` of coordinate time (the pulse rate, 1 kHz by default, sets
//! the counts); a pulse whose path passes through the Earth or the Moon is
//! not received; dropouts and noise are the simulator's own (`sim::faults`).

use std::sync::Arc;

use nalgebra::Vector3;

use super::clock::{clock_time_of, ClockModel};
use super::faults::{corrupt, FaultConfig, NoiseSettings, Pending};
use super::proper_time::ProperTime;
use super::receptions::{sampled, Beam, Reception};
use super::scenario::Simulation;
use super::truth::Truth;
use super::worldline::{State, WorldLine};
use super::SimError;
use crate::beacon::kepler::{CentralBody, KeplerJ2, OrbitElements};
use crate::beacon::light_time::separation;
use crate::beacon::{Beacon, BeaconClock, BeaconContext, BeaconError, WorldLineSpec};
use crate::dd::Dd;
use crate::ephemeris::{Body, Ephemeris};
use crate::frame::{FrameError, NullFrame};
use crate::gravity::{two_point_delay_s, Propagation};
use crate::source::{Source, C_M_PER_S};
use crate::timescale::Tdb;

/// TDB MJD of t = 0 of the beacon presets (inside the embedded DE421).
pub const BEACON_TIME_ORIGIN_MJD: i64 = 60800;

/// Default beacon pulse period, s (1 kHz).
pub const DEFAULT_BEACON_PERIOD_S: f64 = 1e-3;

/// Mean radii for occultation, m.
const EARTH_RADIUS_M: f64 = 6_371_000.0;
const MOON_RADIUS_M: f64 = 1_737_400.0;

/// Sidereal rotation rate of the Moon, rad/s (27.321661 d).
pub const MOON_OMEGA_RAD_S: f64 = std::f64::consts::TAU / (27.321_661 * 86_400.0);

fn beacon_err(e: BeaconError) -> SimError {
    SimError::Frame(FrameError::from(e))
}

/// A receiver on Keplerian elements (two-body + J2) about an ephemeris body.
#[derive(Clone, Debug)]
pub struct BodyOrbiter {
    orbit: KeplerJ2,
    ctx: Arc<BeaconContext>,
}

impl BodyOrbiter {
    /// Validates the elements and the ephemeris span over `[0, horizon]`.
    pub fn new(
        elements: OrbitElements,
        central: CentralBody,
        ctx: Arc<BeaconContext>,
        horizon_s: f64,
    ) -> Result<BodyOrbiter, SimError> {
        let orbit = KeplerJ2::new("receiver", elements, central).map_err(beacon_err)?;
        span_check(&ctx, central.body, horizon_s)?;
        Ok(BodyOrbiter { orbit, ctx })
    }

    /// Orbital period, s.
    pub fn period_s(&self) -> f64 {
        self.orbit.period_s()
    }
}

fn span_check(ctx: &BeaconContext, body: Body, horizon_s: f64) -> Result<(), SimError> {
    for t in [-3000.0, horizon_s + 3000.0] {
        ctx.ephemeris
            .position_m(body, ctx.tdb(Dd::from_f64(t)))
            .map_err(SimError::Ephemeris)?;
    }
    Ok(())
}

fn nan_state(t_s: Dd) -> State {
    State {
        t_s,
        pos_m: [Dd::from_f64(f64::NAN); 3],
        vel_m_s: Vector3::repeat(f64::NAN),
        acc_m_s2: Vector3::zeros(),
    }
}

impl WorldLine for BodyOrbiter {
    fn state(&self, t_s: Dd) -> State {
        let dt = (self.ctx.tdb(t_s).seconds_since_j2000()
            - self.orbit.elements.epoch.seconds_since_j2000())
        .to_f64();
        let rel = self.orbit.relative_state(dt);
        match self
            .ctx
            .body_state("receiver", self.orbit.central.body, t_s)
        {
            Ok((p, v)) => State {
                t_s,
                pos_m: [
                    p[0] + rel.pos_m[0],
                    p[1] + rel.pos_m[1],
                    p[2] + rel.pos_m[2],
                ],
                vel_m_s: v + rel.vel_m_s,
                acc_m_s2: rel.acc_m_s2,
            },
            // Outside the span checked at construction only.
            Err(_) => nan_state(t_s),
        }
    }
}

/// A receiver on the Moon's surface; the Moon turns about the ICRS z axis
/// at its sidereal rate (a simplification: the real pole is ~25° away,
/// which changes which beacons a site sees, not the method).
#[derive(Clone, Debug)]
pub struct MoonSite {
    /// Moon-fixed position at t = 0, m.
    pub fixed_m: Vector3<f64>,
    ctx: Arc<BeaconContext>,
}

impl MoonSite {
    /// A site at selenographic latitude/longitude (degrees) on the mean
    /// sphere.
    pub fn new(
        lat_deg: f64,
        lon_deg: f64,
        ctx: Arc<BeaconContext>,
        horizon_s: f64,
    ) -> Result<MoonSite, SimError> {
        if !(lat_deg.is_finite() && lon_deg.is_finite() && lat_deg.abs() <= 90.0) {
            return Err(SimError::BadParameter {
                name: "lunar site latitude",
                value: lat_deg,
                why: "must be finite and within ±90°",
            });
        }
        span_check(&ctx, Body::Moon, horizon_s)?;
        let (la, lo) = (lat_deg.to_radians(), lon_deg.to_radians());
        Ok(MoonSite {
            fixed_m: Vector3::new(la.cos() * lo.cos(), la.cos() * lo.sin(), la.sin())
                * MOON_RADIUS_M,
            ctx,
        })
    }
}

impl WorldLine for MoonSite {
    fn state(&self, t_s: Dd) -> State {
        let th = t_s.to_f64() * MOON_OMEGA_RAD_S;
        let (s, c) = th.sin_cos();
        let f = &self.fixed_m;
        let w = MOON_OMEGA_RAD_S;
        let x = Vector3::new(c * f.x - s * f.y, s * f.x + c * f.y, f.z);
        match self.ctx.body_state("receiver", Body::Moon, t_s) {
            Ok((p, v)) => State {
                t_s,
                pos_m: [p[0].add_f64(x.x), p[1].add_f64(x.y), p[2].add_f64(x.z)],
                vel_m_s: v + Vector3::new(-w * x.y, w * x.x, 0.0),
                acc_m_s2: Vector3::new(-w * w * x.x, -w * w * x.y, 0.0),
            },
            Err(_) => nan_state(t_s),
        }
    }
}

/// A run with beacons (and possibly pulsars).
#[derive(Clone, Debug)]
pub struct BeaconScenario {
    /// Preset name.
    pub name: String,
    /// Sources: beacons, and pulsars as plane waves.
    pub sources: Vec<Source>,
    /// The receiver.
    pub receiver: Arc<dyn WorldLine>,
    /// Ephemeris, time origin, delay bodies (the beacons').
    pub context: Arc<BeaconContext>,
    /// Receiver clock.
    pub clock: ClockModel,
    /// One pulse per source every this many seconds of coordinate time.
    pub interval_s: f64,
    /// Timing noise, s.
    pub noise_s: f64,
    /// Dropouts, outliers, spurious pulses.
    pub faults: FaultConfig,
    /// Run length, s.
    pub duration_s: f64,
    /// Seed.
    pub seed: u64,
    /// Bodies that hide a beacon when its signal path crosses them.
    pub occulters: Vec<(Body, f64)>,
}

/// The context every preset uses: the embedded DE421, t = 0 at TDB MJD
/// [`BEACON_TIME_ORIGIN_MJD`], Sun, Earth and Moon delays.
pub fn preset_context() -> Arc<BeaconContext> {
    Arc::new(BeaconContext::cislunar(
        Arc::new(Ephemeris::embedded()),
        Tdb::from_mjd(BEACON_TIME_ORIGIN_MJD, Dd::ZERO),
    ))
}

fn kepler_beacon(
    name: &str,
    central: CentralBody,
    elements: OrbitElements,
    ctx: &Arc<BeaconContext>,
    horizon_s: f64,
) -> Result<Source, SimError> {
    let b = Beacon::new(
        name,
        WorldLineSpec::Kepler { central, elements },
        BeaconClock::ideal(DEFAULT_BEACON_PERIOD_S),
        ctx.clone(),
        &[],
        -10.0,
        horizon_s + 10.0,
    )
    .map_err(beacon_err)?;
    Source::beacon(b).map_err(|e| SimError::BadParameter {
        name: "beacon",
        value: f64::NAN,
        why: leak(e.to_string()),
    })
}

fn leak(s: String) -> &'static str {
    Box::leak(s.into_boxed_str())
}

/// Longest preset run the beacon presets are built for, s (their span
/// checks cover it).
pub const PRESET_HORIZON_S: f64 = 2.0 * 86_400.0;

impl BeaconScenario {
    /// Six beacons in medium Earth orbits (a = 26 560 km, i = 55°, Walker
    /// 6/6/1), a receiver in an ISS-like low Earth orbit; 1 kHz,
    /// 1 ns noise, one pulse per beacon per second, one receiver orbit;
    /// the Earth and the Moon occult.
    pub fn beacons_leo() -> Result<BeaconScenario, SimError> {
        let ctx = preset_context();
        let epoch = ctx.time_origin;
        let mut sources = Vec::new();
        // A Walker 6/6/1 constellation: one beacon per plane, planes 60°
        // apart in node, 60° apart in phase.
        for j in 0..6 {
            let el = OrbitElements {
                a_m: 26_560e3,
                e: 0.01,
                i_rad: 55f64.to_radians(),
                raan_rad: (60.0 * j as f64).to_radians(),
                argp_rad: 0.0,
                mean_anomaly_rad: (60.0 * j as f64).to_radians(),
                epoch,
            };
            sources.push(kepler_beacon(
                &format!("MEO-{}", j + 1),
                CentralBody::EARTH,
                el,
                &ctx,
                PRESET_HORIZON_S,
            )?);
        }
        let rx = OrbitElements {
            a_m: 6_778e3,
            e: 0.001,
            i_rad: 51.6f64.to_radians(),
            raan_rad: 0.5,
            argp_rad: 0.0,
            mean_anomaly_rad: 0.0,
            epoch,
        };
        let orbiter = BodyOrbiter::new(rx, CentralBody::EARTH, ctx.clone(), PRESET_HORIZON_S)?;
        let duration = orbiter.period_s();
        Ok(BeaconScenario::base(
            "beacons-leo",
            sources,
            Arc::new(orbiter),
            ctx,
            duration,
        ))
    }

    /// Four beacons in elliptical lunar frozen orbits (a = 6142 km,
    /// e = 0.6, i = 57.8°, apolune over the south pole, nodes 90° apart), a
    /// receiver in a polar low lunar orbit (100 km) — or, with `surface`,
    /// at the lunar south pole (89.5° S) for the same length of time.
    pub fn lunar(surface: bool) -> Result<BeaconScenario, SimError> {
        let ctx = preset_context();
        let epoch = ctx.time_origin;
        let mut sources = Vec::new();
        for j in 0..4 {
            let el = OrbitElements {
                a_m: 6_142e3,
                e: 0.6,
                i_rad: 57.8f64.to_radians(),
                raan_rad: (90.0 * j as f64).to_radians(),
                argp_rad: 90f64.to_radians(),
                mean_anomaly_rad: (180.0 + 30.0 * j as f64).to_radians(),
                epoch,
            };
            sources.push(kepler_beacon(
                &format!("LUNA-{}", j + 1),
                CentralBody::MOON,
                el,
                &ctx,
                PRESET_HORIZON_S,
            )?);
        }
        let rx = OrbitElements {
            a_m: 1_838e3,
            e: 0.001,
            i_rad: 90f64.to_radians(),
            raan_rad: 0.3,
            argp_rad: 0.0,
            mean_anomaly_rad: 250f64.to_radians(),
            epoch,
        };
        let orbiter = BodyOrbiter::new(rx, CentralBody::MOON, ctx.clone(), PRESET_HORIZON_S)?;
        let duration = orbiter.period_s();
        if surface {
            let site = MoonSite::new(-89.5, 0.0, ctx.clone(), PRESET_HORIZON_S)?;
            Ok(BeaconScenario::base(
                "lunar-surface",
                sources,
                Arc::new(site),
                ctx,
                duration,
            ))
        } else {
            Ok(BeaconScenario::base(
                "lunar",
                sources,
                Arc::new(orbiter),
                ctx,
                duration,
            ))
        }
    }

    fn base(
        name: &str,
        sources: Vec<Source>,
        receiver: Arc<dyn WorldLine>,
        context: Arc<BeaconContext>,
        duration_s: f64,
    ) -> BeaconScenario {
        BeaconScenario {
            name: name.to_string(),
            sources,
            receiver,
            context,
            clock: ClockModel::PERFECT,
            interval_s: 1.0,
            noise_s: 1e-9,
            faults: FaultConfig::NONE,
            duration_s,
            seed: 1,
            occulters: vec![(Body::Earth, EARTH_RADIUS_M), (Body::Moon, MOON_RADIUS_M)],
        }
    }

    /// Runs it.
    pub fn build(&self) -> Result<Simulation, SimError> {
        if !(self.duration_s.is_finite()
            && self.duration_s > 0.0
            && self.duration_s <= PRESET_HORIZON_S)
        {
            return Err(SimError::BadParameter {
                name: "duration",
                value: self.duration_s,
                why: "must be in (0, 2 days] seconds for a beacon run",
            });
        }
        if !(self.interval_s.is_finite() && self.interval_s > 0.0) {
            return Err(SimError::BadParameter {
                name: "sampling interval",
                value: self.interval_s,
                why: "must be a positive number of seconds",
            });
        }
        if !(self.noise_s.is_finite() && (0.0..=1.0).contains(&self.noise_s)) {
            return Err(SimError::BadParameter {
                name: "timing noise",
                value: self.noise_s,
                why: "must be a sigma in [0, 1] s",
            });
        }
        self.clock.validate()?;
        self.faults.validate()?;
        let frame = NullFrame::new(self.sources.clone())?;
        let wl: &dyn WorldLine = &*self.receiver;
        let proper = ProperTime::new(wl, self.duration_s + 1.0, 60.0)?;
        let mut pending = Vec::new();
        for (i, src) in self.sources.iter().enumerate() {
            match src.as_beacon() {
                Some(b) => self.beacon_receptions(b, i, &proper, &mut pending)?,
                None => {
                    let beam = Beam::of(src);
                    let mut sink = |r: Reception| {
                        let t_r = r_t(wl, &beam, r)?;
                        pending.push(Pending {
                            true_clock: clock_time_of(self.clock.reading_s(proper.tau_s(t_r)?))?,
                            t_s: t_r,
                            source: i as u32,
                            pulse: Some(r.pulse),
                        });
                        Ok(())
                    };
                    sampled(
                        wl,
                        &beam,
                        &Propagation::flat(),
                        i,
                        self.duration_s,
                        self.interval_s,
                        &mut sink,
                    )?;
                }
            }
        }
        pending.sort_by_key(|p| (p.true_clock, p.source, p.pulse));
        let noise = NoiseSettings {
            timing_sigma_s: self.noise_s,
            clock_sigma_s: self.clock.white_noise_s,
            seed: self.seed,
        };
        let (arrivals, times, faults) = corrupt(&pending, &self.faults, &noise);
        Ok(Simulation {
            name: self.name.clone(),
            frame,
            arrivals,
            truth: Truth::new(self.receiver.clone(), proper, self.clock, times),
            faults,
            gravity: Propagation::flat(),
        })
    }

    fn beacon_receptions(
        &self,
        b: &Beacon,
        i: usize,
        proper: &ProperTime,
        out: &mut Vec<Pending>,
    ) -> Result<(), SimError> {
        let wl: &dyn WorldLine = &*self.receiver;
        let mut last_k = None;
        for j in 0u64.. {
            let t_g = Dd::prod(self.interval_s, j as f64);
            if t_g.to_f64() >= self.duration_s {
                break;
            }
            // The first pulse received at or after t_g.
            let at = b.phase_at(&wl.state(t_g).event()).map_err(beacon_err)?;
            let (n, frac) = at.phase.floor_split();
            let k = (n + i128::from(frac > 0.0)) as i64;
            if last_k == Some(k) {
                continue;
            }
            last_k = Some(k);
            let t_e = b.clock.emission_of_pulse(&b.worldline, &b.context, k);
            let guess =
                t_g.add_f64((Dd::from_i64(k) - at.phase).to_f64() * b.period_s() / at.doppler);
            let (t_r, hidden) = self.reception(b, t_e, guess)?;
            if t_r.to_f64() >= self.duration_s || hidden {
                continue;
            }
            out.push(Pending {
                true_clock: clock_time_of(self.clock.reading_s(proper.tau_s(t_r)?))?,
                t_s: t_r,
                source: i as u32,
                pulse: Some(k),
            });
        }
        Ok(())
    }

    /// The reception time of a pulse emitted at `t_e` (Newton forward on the
    /// receiver's world-line), and whether its path is occulted.
    pub fn reception(&self, b: &Beacon, t_e: Dd, guess: Dd) -> Result<(Dd, bool), SimError> {
        let wl: &dyn WorldLine = &*self.receiver;
        let em = b
            .worldline
            .state(&b.name, &b.context, t_e)
            .map_err(beacon_err)?;
        let xe = em.pos_f64();
        let mut t = guess;
        let mut last = f64::NAN;
        for _ in 0..20 {
            let s = wl.state(t);
            let (range, unit) = separation(&em.pos_m, &s.pos_m);
            let xr = super::worldline::to_f64_vec(&s.pos_m);
            let mut delay = 0.0;
            for &(body, gm) in &self.context.shapiro {
                let (p, _) = self
                    .context
                    .body_state("receiver", body, t)
                    .map_err(beacon_err)?;
                let p = Vector3::new(p[0].to_f64(), p[1].to_f64(), p[2].to_f64());
                delay += two_point_delay_s(&xe, &xr, &p, gm);
            }
            let g = ((t - t_e).mul_f64(C_M_PER_S) - range).to_f64() - C_M_PER_S * delay;
            let step = -g / (C_M_PER_S - unit.dot(&s.vel_m_s));
            if !step.is_finite() {
                break;
            }
            t = t.add_f64(step);
            last = step;
            if step.abs() < 1e-15 {
                let hidden = self.occulted(&em.pos_m, &s.pos_m, t)?;
                return Ok((t, hidden));
            }
        }
        Err(SimError::NoConvergence {
            what: "beacon pulse reception (Newton on the receiver's world-line)",
            residual_s: last,
        })
    }

    fn occulted(&self, from: &[Dd; 3], to: &[Dd; 3], t: Dd) -> Result<bool, SimError> {
        let d = Vector3::new(
            (to[0] - from[0]).to_f64(),
            (to[1] - from[1]).to_f64(),
            (to[2] - from[2]).to_f64(),
        );
        for &(body, radius) in &self.occulters {
            let c = self
                .context
                .ephemeris
                .position_m(body, self.context.tdb(t))?;
            let rel = Vector3::new(
                (Dd::from_f64(c.x) - from[0]).to_f64(),
                (Dd::from_f64(c.y) - from[1]).to_f64(),
                (Dd::from_f64(c.z) - from[2]).to_f64(),
            );
            let s = (rel.dot(&d) / d.norm_squared()).clamp(0.0, 1.0);
            // 100 m of slack: a surface site is not hidden by its own ground.
            if (d * s - rel).norm() < radius - 100.0 {
                return Ok(true);
            }
        }
        Ok(false)
    }
}

fn r_t(wl: &dyn WorldLine, beam: &Beam, r: Reception) -> Result<Dd, SimError> {
    // `sampled` reports the pulse; its reception time is the root again
    // (cheap: one Newton step from the exact plane-wave guess).
    let guess = Dd::from_i64(r.pulse) * beam.lambda_m / Dd::from_f64(C_M_PER_S);
    Ok(beam.solve(wl, r.pulse, guess)?.0)
}
