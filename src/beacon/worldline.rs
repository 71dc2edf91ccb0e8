//! A beacon's world-line, bound to an ephemeris and a time origin: the SSB
//! state at coordinate time t (TDB seconds since the origin) and the lag
//! t − τ of the beacon's proper time.

use std::collections::HashMap;
use std::sync::{Arc, Mutex};

use nalgebra::Vector3;

use super::error::BeaconError;
use super::kepler::{CentralBody, KeplerJ2, OrbitElements};
use super::site::EarthSite;
use super::spk::SpkSegment;
use super::state::BeaconState;
use crate::dd::Dd;
use crate::ephemeris::{Body, Ephemeris};
use crate::source::C_M_PER_S;
use crate::timescale::Tdb;

/// What a world-line is made of (plain data, before binding).
#[derive(Clone, Debug, PartialEq)]
pub enum WorldLineSpec {
    /// Keplerian elements about an ephemeris body, two-body + J2.
    Kepler {
        /// The body.
        central: CentralBody,
        /// The elements at their epoch.
        elements: OrbitElements,
    },
    /// A point fixed on the rotating Earth.
    EarthSite {
        /// Earth-fixed position, m.
        ecef_m: [f64; 3],
    },
    /// A kernel segment (the kernel bytes are given when binding).
    Spk {
        /// The target's NAIF id.
        naif_id: i32,
    },
    /// Uniform motion in the SSB frame from a position at the time origin
    /// (a distant beacon, for the far-source limit).
    Inertial {
        /// Position at t = 0, m (double-double: 1e20 m must be exact).
        pos_m: [Dd; 3],
        /// Velocity, m/s.
        vel_m_s: [f64; 3],
    },
}

/// Body positions at knots, by (body, knot index).
type KnotCache = HashMap<(Body, i64), Vector3<f64>>;

/// Spacing of the knots the bodies' positions are interpolated on, s.
pub const BODY_KNOT_S: f64 = 600.0;
/// Knots per interpolation (degree 7): for the Moon about the SSB the
/// interpolation error is ~1e-14 m.
const BODY_KNOTS: usize = 8;

/// The ephemeris, the time origin and the bodies whose Shapiro delay the
/// signal carries, shared by the beacons of a frame.
///
/// Why bodies are interpolated: ANISE evaluates a kernel at an f64 of
/// seconds since J2000 (1.2e-7 s grain near 2025), so a body at 30 km/s
/// moves in mm steps; a light-time iteration to 1 ps then cannot settle.
/// A degree-7 Lagrange polynomial through kernel positions every
/// [`BODY_KNOT_S`] is smooth (and within a few mm of the kernel): it is the
/// body's world-line for the simulator and the solver alike.
#[derive(Clone, Debug)]
pub struct BeaconContext {
    /// The ephemeris.
    pub ephemeris: Arc<Ephemeris>,
    /// TDB of coordinate time zero.
    pub time_origin: Tdb,
    /// Bodies (with GM) whose two-point delay is in the light time.
    pub shapiro: Vec<(Body, f64)>,
    knots: Arc<Mutex<KnotCache>>,
}

impl PartialEq for BeaconContext {
    fn eq(&self, o: &BeaconContext) -> bool {
        Arc::ptr_eq(&self.ephemeris, &o.ephemeris)
            && self.time_origin == o.time_origin
            && self.shapiro == o.shapiro
    }
}

impl BeaconContext {
    /// Sun, Earth and Moon delays: what a signal in cislunar space carries
    /// at the picosecond level.
    pub fn cislunar(ephemeris: Arc<Ephemeris>, time_origin: Tdb) -> BeaconContext {
        BeaconContext {
            ephemeris,
            time_origin,
            knots: Arc::default(),
            shapiro: vec![
                (Body::Sun, CentralBody::SUN.gm),
                (Body::Earth, CentralBody::EARTH.gm),
                (Body::Moon, CentralBody::MOON.gm),
            ],
        }
    }

    /// No gravitational delay (flat spacetime).
    pub fn flat(ephemeris: Arc<Ephemeris>, time_origin: Tdb) -> BeaconContext {
        BeaconContext {
            ephemeris,
            time_origin,
            knots: Arc::default(),
            shapiro: Vec::new(),
        }
    }

    /// TDB of coordinate time `t_s`.
    pub fn tdb(&self, t_s: Dd) -> Tdb {
        Tdb::from_seconds_since_j2000(self.time_origin.seconds_since_j2000() + t_s)
    }

    /// A context with other delay bodies.
    pub fn with_shapiro(mut self, shapiro: Vec<(Body, f64)>) -> BeaconContext {
        self.shapiro = shapiro;
        self
    }

    fn knot(&self, name: &str, body: Body, k: i64) -> Result<Vector3<f64>, BeaconError> {
        if let Ok(g) = self.knots.lock() {
            if let Some(p) = g.get(&(body, k)) {
                return Ok(*p);
            }
        }
        let p = self
            .ephemeris
            .position_m(body, self.tdb(Dd::from_f64(k as f64 * BODY_KNOT_S)))
            .map_err(|e| BeaconError::Ephemeris {
                name: name.to_string(),
                source: e,
            })?;
        if let Ok(mut g) = self.knots.lock() {
            if g.len() > 100_000 {
                g.clear();
            }
            g.insert((body, k), p);
        }
        Ok(p)
    }

    /// SSB position and velocity of a body at `t_s`, from the smooth
    /// interpolant (velocity its exact derivative).
    pub fn body_state(
        &self,
        name: &str,
        body: Body,
        t_s: Dd,
    ) -> Result<([Dd; 3], Vector3<f64>), BeaconError> {
        let x = t_s.to_f64() / BODY_KNOT_S;
        let k0 = x.floor() as i64 - (BODY_KNOTS as i64 / 2 - 1);
        let u = (t_s - Dd::from_f64(k0 as f64 * BODY_KNOT_S)).to_f64() / BODY_KNOT_S;
        let p0 = self.knot(name, body, k0)?;
        let mut pos = Vector3::zeros();
        let mut vel = Vector3::zeros();
        for j in 1..BODY_KNOTS {
            let d = self.knot(name, body, k0 + j as i64)? - p0;
            // Lagrange basis L_j(u) on nodes 0..N-1 and its derivative.
            let mut l = 1.0;
            let mut dl = 0.0;
            for m in 0..BODY_KNOTS {
                if m == j {
                    continue;
                }
                let den = j as f64 - m as f64;
                dl = dl * (u - m as f64) / den + l / den;
                l *= (u - m as f64) / den;
            }
            pos += d * l;
            vel += d * (dl / BODY_KNOT_S);
        }
        Ok((
            [
                Dd::from_f64(p0.x) + Dd::from_f64(pos.x),
                Dd::from_f64(p0.y) + Dd::from_f64(pos.y),
                Dd::from_f64(p0.z) + Dd::from_f64(pos.z),
            ],
            vel,
        ))
    }
}

/// A world-line ready to evaluate.
#[derive(Clone, Debug, PartialEq)]
pub enum BoundWorldLine {
    /// About a body.
    Kepler(KeplerJ2),
    /// On the Earth.
    Site(EarthSite),
    /// From a kernel.
    Spk(SpkSegment),
    /// Uniform motion.
    Inertial {
        /// Position at t = 0.
        pos_m: [Dd; 3],
        /// Velocity.
        vel_m_s: Vector3<f64>,
    },
}

impl BoundWorldLine {
    /// Binds a spec; `kernels` are needed only for [`WorldLineSpec::Spk`],
    /// whose span is checked over `[t_from, t_to]` coordinate seconds.
    pub fn bind(
        name: &str,
        spec: &WorldLineSpec,
        ctx: &BeaconContext,
        kernels: &[&[u8]],
        t_from: f64,
        t_to: f64,
    ) -> Result<BoundWorldLine, BeaconError> {
        let bad = |what: &'static str, value: f64, why: &'static str| BeaconError::BadParameter {
            name: name.to_string(),
            what,
            value,
            why,
        };
        if !(t_from.is_finite() && t_to.is_finite() && t_from <= t_to) {
            return Err(bad(
                "configured span start",
                t_from,
                "must be finite and not after its end",
            ));
        }
        let wl = match spec {
            WorldLineSpec::Kepler { central, elements } => {
                BoundWorldLine::Kepler(KeplerJ2::new(name, *elements, *central)?)
            }
            WorldLineSpec::EarthSite { ecef_m } => {
                BoundWorldLine::Site(EarthSite::new(name, Vector3::from(*ecef_m))?)
            }
            WorldLineSpec::Spk { naif_id } => BoundWorldLine::Spk(SpkSegment::new(
                name,
                &format!("NAIF {naif_id}"),
                kernels,
                *naif_id,
                ctx.tdb(Dd::from_f64(t_from)),
                ctx.tdb(Dd::from_f64(t_to)),
            )?),
            WorldLineSpec::Inertial { pos_m, vel_m_s } => {
                let v = Vector3::from(*vel_m_s);
                if !pos_m.iter().all(|p| p.is_finite()) {
                    return Err(bad("position", pos_m[0].to_f64(), "must be finite"));
                }
                if v.norm().is_nan() || v.norm() >= 0.5 * C_M_PER_S {
                    return Err(bad(
                        "speed",
                        v.norm(),
                        "must be finite and below c/2, or the light-time iteration cannot converge",
                    ));
                }
                BoundWorldLine::Inertial {
                    pos_m: *pos_m,
                    vel_m_s: v,
                }
            }
        };
        // The central body (or the kernel) must cover the configured span.
        let span_ok = |body: Body| -> Result<(), BeaconError> {
            let span = ctx
                .ephemeris
                .body_span(body)
                .map_err(|e| BeaconError::Ephemeris {
                    name: name.to_string(),
                    source: e,
                })?;
            let (a, b) = (
                ctx.tdb(Dd::from_f64(t_from - 3000.0)),
                ctx.tdb(Dd::from_f64(t_to + 3000.0)),
            );
            if span.contains(a) && span.contains(b) {
                Ok(())
            } else {
                Err(BeaconError::OutOfSpan {
                    name: name.to_string(),
                    from: a.to_string(),
                    to: b.to_string(),
                    span: format!("{span} for the {body}"),
                })
            }
        };
        match &wl {
            BoundWorldLine::Kepler(k) => span_ok(k.central.body)?,
            BoundWorldLine::Site(_) => span_ok(Body::Earth)?,
            _ => {}
        }
        Ok(wl)
    }

    /// The SSB state at coordinate time `t_s`.
    pub fn state(
        &self,
        name: &str,
        ctx: &BeaconContext,
        t_s: Dd,
    ) -> Result<BeaconState, BeaconError> {
        match self {
            BoundWorldLine::Kepler(k) => {
                let dt = (ctx.tdb(t_s).seconds_since_j2000()
                    - k.elements.epoch.seconds_since_j2000())
                .to_f64();
                let (p, v) = ctx.body_state(name, k.central.body, t_s)?;
                Ok(BeaconState::offset(p, v, &k.relative_state(dt)))
            }
            BoundWorldLine::Site(s) => {
                let (p, v) = ctx.body_state(name, Body::Earth, t_s)?;
                Ok(BeaconState::offset(p, v, &s.relative_state(ctx.tdb(t_s))))
            }
            BoundWorldLine::Spk(seg) => seg.state(name, ctx.tdb(t_s)),
            BoundWorldLine::Inertial { pos_m, vel_m_s } => Ok(BeaconState {
                pos_m: [
                    pos_m[0] + t_s.mul_f64(vel_m_s.x),
                    pos_m[1] + t_s.mul_f64(vel_m_s.y),
                    pos_m[2] + t_s.mul_f64(vel_m_s.z),
                ],
                vel_m_s: *vel_m_s,
                acc_m_s2: Vector3::zeros(),
            }),
        }
    }

    /// t − τ since an arbitrary fixed reference, s (double-double: linear
    /// lags reach 1e-3 s a year), and its rate d(t − τ)/dt.
    pub fn proper_lag(&self, ctx: &BeaconContext, t_s: Dd) -> (Dd, f64) {
        match self {
            BoundWorldLine::Kepler(k) => {
                let dt = (ctx.tdb(t_s).seconds_since_j2000()
                    - k.elements.epoch.seconds_since_j2000())
                .to_f64();
                let (l, r) = k.proper_lag(dt);
                (Dd::from_f64(l), r)
            }
            BoundWorldLine::Site(s) => {
                let r = s.lag_rate();
                (t_s.mul_f64(r), r)
            }
            BoundWorldLine::Spk(_) => (Dd::ZERO, 0.0),
            BoundWorldLine::Inertial { vel_m_s, .. } => {
                let b2 = vel_m_s.norm_squared() / (C_M_PER_S * C_M_PER_S);
                let r = b2 / (1.0 + (1.0 - b2).sqrt());
                (t_s.mul_f64(r), r)
            }
        }
    }

    /// A direction for displays and the frame's nominal rows: from the SSB
    /// (or the central body) towards the beacon at t = 0.
    pub fn nominal_direction(
        &self,
        name: &str,
        ctx: &BeaconContext,
    ) -> Result<Vector3<f64>, BeaconError> {
        let v = match self {
            BoundWorldLine::Kepler(k) => {
                let dt = (ctx.time_origin.seconds_since_j2000()
                    - k.elements.epoch.seconds_since_j2000())
                .to_f64();
                k.relative_state(dt).pos_f64()
            }
            BoundWorldLine::Site(s) => s.ecef_m,
            BoundWorldLine::Spk(seg) => seg.state(name, ctx.time_origin)?.pos_f64(),
            BoundWorldLine::Inertial { pos_m, .. } => {
                Vector3::new(pos_m[0].to_f64(), pos_m[1].to_f64(), pos_m[2].to_f64())
            }
        };
        let n = v.norm();
        if n > 0.0 && n.is_finite() {
            Ok(v / n)
        } else {
            Ok(Vector3::x())
        }
    }
}
