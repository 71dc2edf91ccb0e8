//! Truth dynamics of an Earth orbiter, richer than any navigation filter's
//! model: the Earth's zonal harmonics J2..J4, an exponential atmosphere
//! whose density varies by up to ±20 % (seeded), and the Sun and the Moon
//! as third bodies from the embedded ephemeris; integrated by a fixed-step
//! classical Runge–Kutta (RK4, this module's own, tested against the
//! two-body Kepler solution) and read between steps by quintic Hermite
//! interpolation, so that velocity and acceleration are the derivatives of
//! the position.
//!
//! The receiver's world-line is the ephemeris' Earth (barycentric, ICRS) plus
//! this geocentric orbit. Simplifications (deliberate): the Earth's pole is
//! the ICRS z axis (as in [`super::observatory`]), the atmosphere co-rotates
//! with the Earth at the nominal rate and its height is above a sphere of
//! the WGS84 equatorial radius, and the orbit's acceleration is Newtonian
//! in TDB.
//!
//! Constants typed from memory (no catalogue file at hand, say so): EGM96
//! zonal coefficients J2 = 1.08262668e-3, J3 = -2.53265649e-6,
//! J4 = -1.61962159e-6 with R = 6378136.3 m; DE421 GM of the Moon
//! 4902.800066 km³/s²; the 400–450 km row of Vallado's exponential
//! atmosphere (Fundamentals of Astrodynamics, table 8-4): ρ0 = 2.803e-12
//! kg/m³ at 400 km, scale height 58.515 km.

use std::sync::Arc;

use nalgebra::Vector3;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::dd::Dd;
use crate::ephemeris::{Body, Ephemeris, EphemerisError};
use crate::timescale::Tdb;

use super::kepler::{GM_EARTH, GM_SUN};
use super::observatory::{EARTH_OMEGA_RAD_S, WGS84_A_M};
use super::worldline::{State, WorldLine};
use super::SimError;

/// EGM96 reference radius of the zonal coefficients, m.
pub const EGM96_R_M: f64 = 6_378_136.3;
/// EGM96 J2 (unnormalised, = -C20).
pub const J2: f64 = 1.082_626_68e-3;
/// EGM96 J3.
pub const J3: f64 = -2.532_656_49e-6;
/// EGM96 J4.
pub const J4: f64 = -1.619_621_59e-6;
/// GM of the Moon (DE421), m³/s².
pub const GM_MOON: f64 = 4.902_800_066e12;

/// Most integration steps one orbit may take (memory guard).
const MAX_STEPS: f64 = 20_000_000.0;

/// An exponential atmosphere ρ(h) = ρ0 exp(-(h - h0)/H) (1 + δ(t)), with a
/// seeded, smooth density variation δ(t) = amplitude Σ w_k sin(2π t/P_k +
/// φ_k), Σ w_k = 1, so |δ| ≤ amplitude.
#[derive(Clone, Debug, PartialEq)]
pub struct Atmosphere {
    /// Density at the reference height, kg/m³.
    pub rho0_kg_m3: f64,
    /// Reference height above the sphere of radius [`WGS84_A_M`], m.
    pub h0_m: f64,
    /// Scale height, m.
    pub scale_height_m: f64,
    /// Largest relative density variation (0.2 = ±20 %).
    pub amplitude: f64,
    /// (weight, period s, phase rad) of each term of δ(t).
    pub terms: Vec<(f64, f64, f64)>,
}

impl Atmosphere {
    /// The 400 km exponential atmosphere with a ±`amplitude` variation of
    /// three terms whose weights, periods (1.5 h – 2 days) and phases are
    /// drawn from `seed`.
    pub fn seeded(amplitude: f64, seed: u64) -> Atmosphere {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        rng.set_stream(11);
        let raw: Vec<(f64, f64, f64)> = (0..3)
            .map(|_| {
                (
                    rng.random_range(0.2..1.0),
                    rng.random_range(5_400.0..172_800.0),
                    rng.random_range(0.0..std::f64::consts::TAU),
                )
            })
            .collect();
        let sum: f64 = raw.iter().map(|t| t.0).sum();
        Atmosphere {
            rho0_kg_m3: 2.803e-12,
            h0_m: 400e3,
            scale_height_m: 58_515.0,
            amplitude,
            terms: raw.into_iter().map(|(w, p, f)| (w / sum, p, f)).collect(),
        }
    }

    /// δ(t), the relative density variation at coordinate time t.
    pub fn variation(&self, t_s: f64) -> f64 {
        self.amplitude
            * self
                .terms
                .iter()
                .map(|&(w, p, f)| w * (std::f64::consts::TAU * t_s / p + f).sin())
                .sum::<f64>()
    }

    /// Density at geocentric distance `r_m` and time t, kg/m³.
    pub fn density(&self, r_m: f64, t_s: f64) -> f64 {
        let h = r_m - WGS84_A_M;
        self.rho0_kg_m3
            * (-(h - self.h0_m) / self.scale_height_m).exp()
            * (1.0 + self.variation(t_s))
    }
}

/// The forces of the truth model. Each term can be switched off (tests).
#[derive(Clone, Debug)]
pub struct TruthForces {
    /// GM of the Earth, m³/s².
    pub gm: f64,
    /// Zonal coefficients [J2, J3, J4] (zeros switch them off).
    pub zonal: [f64; 3],
    /// Reference radius of the zonal coefficients, m.
    pub zonal_radius_m: f64,
    /// The atmosphere (None: no drag).
    pub atmosphere: Option<Atmosphere>,
    /// Ballistic coefficient Cd·A/m, m²/kg.
    pub cd_area_over_mass_m2_kg: f64,
    /// Sun and Moon third-body terms from this ephemeris (None: off).
    pub ephemeris: Option<Arc<Ephemeris>>,
    /// TDB of coordinate time 0 (for the ephemeris).
    pub origin: Tdb,
}

impl TruthForces {
    /// Two-body only (for testing the integrator against Kepler).
    pub fn two_body(origin: Tdb) -> TruthForces {
        TruthForces {
            gm: GM_EARTH,
            zonal: [0.0; 3],
            zonal_radius_m: EGM96_R_M,
            atmosphere: None,
            cd_area_over_mass_m2_kg: 0.0,
            ephemeris: None,
            origin,
        }
    }

    /// The full model: J2..J4, the seeded ±20 % atmosphere with Cd·A/m =
    /// 0.01 m²/kg (ISS-like: Cd 2.2, ~1900 m², ~420 t), Sun and Moon.
    pub fn full(eph: Arc<Ephemeris>, origin: Tdb, seed: u64) -> TruthForces {
        TruthForces {
            gm: GM_EARTH,
            zonal: [J2, J3, J4],
            zonal_radius_m: EGM96_R_M,
            atmosphere: Some(Atmosphere::seeded(0.2, seed)),
            cd_area_over_mass_m2_kg: 0.01,
            ephemeris: Some(eph),
            origin,
        }
    }

    /// The total geocentric acceleration at time t, position r, velocity v.
    pub fn acceleration(
        &self,
        t_s: f64,
        r: &Vector3<f64>,
        v: &Vector3<f64>,
    ) -> Result<Vector3<f64>, EphemerisError> {
        let rn = r.norm();
        let mut a = -self.gm / (rn * rn * rn) * r;
        a += zonal_acceleration(self.gm, self.zonal_radius_m, &self.zonal, r);
        if let Some(atm) = &self.atmosphere {
            a += drag_acceleration(atm, self.cd_area_over_mass_m2_kg, t_s, r, v);
        }
        if let Some(eph) = &self.ephemeris {
            let tdb = self.origin.add_seconds(t_s);
            let earth = eph.position_m(Body::Earth, tdb)?;
            let sun = eph.position_m(Body::Sun, tdb)? - earth;
            let moon = eph.position_m(Body::Moon, tdb)? - earth;
            a += third_body_acceleration(GM_SUN, &sun, r);
            a += third_body_acceleration(GM_MOON, &moon, r);
        }
        Ok(a)
    }
}

/// Legendre polynomial P_n(u) and its derivative, n = 2..4.
fn legendre(n: usize, u: f64) -> (f64, f64) {
    let u2 = u * u;
    match n {
        2 => (0.5 * (3.0 * u2 - 1.0), 3.0 * u),
        3 => (0.5 * (5.0 * u2 - 3.0) * u, 0.5 * (15.0 * u2 - 3.0)),
        _ => (
            (35.0 * u2 * u2 - 30.0 * u2 + 3.0) / 8.0,
            0.5 * (35.0 * u2 - 15.0) * u,
        ),
    }
}

/// The acceleration of the zonal terms [J2, J3, J4]: the gradient of
/// U_n = -GM J_n R^n r^-(n+1) P_n(z/r), axis = ICRS z.
pub fn zonal_acceleration(gm: f64, radius_m: f64, j: &[f64; 3], r: &Vector3<f64>) -> Vector3<f64> {
    let rn = r.norm();
    let u = r.z / rn;
    // ∇u = ẑ/r − z r/r³.
    let grad_u = Vector3::z() / rn - r * (r.z / (rn * rn * rn));
    let mut a = Vector3::zeros();
    for (k, &jn) in j.iter().enumerate() {
        if jn == 0.0 {
            continue;
        }
        let n = k + 2;
        let (p, dp) = legendre(n, u);
        let rpow = rn.powi(-(n as i32 + 1));
        let c = -gm * jn * radius_m.powi(n as i32);
        // ∇(r^-(n+1) P_n) = -(n+1) r^-(n+3) P_n r + r^-(n+1) P_n' ∇u.
        a += c * (-(n as f64 + 1.0) * rpow / (rn * rn) * p * r + rpow * dp * grad_u);
    }
    a
}

/// Drag of a co-rotating atmosphere: -½ (Cd A/m) ρ |v_r| v_r with
/// v_r = v − ω ẑ × r.
pub fn drag_acceleration(
    atm: &Atmosphere,
    cd_area_over_mass: f64,
    t_s: f64,
    r: &Vector3<f64>,
    v: &Vector3<f64>,
) -> Vector3<f64> {
    let vr = v - Vector3::new(-EARTH_OMEGA_RAD_S * r.y, EARTH_OMEGA_RAD_S * r.x, 0.0);
    -0.5 * cd_area_over_mass * atm.density(r.norm(), t_s) * vr.norm() * vr
}

/// The tidal acceleration of a third body of `gm` at geocentric position
/// `s` on a satellite at `r`: GM ((s − r)/|s − r|³ − s/|s|³).
pub fn third_body_acceleration(gm: f64, s: &Vector3<f64>, r: &Vector3<f64>) -> Vector3<f64> {
    let d = s - r;
    let (dn, sn) = (d.norm(), s.norm());
    gm * (d / (dn * dn * dn) - s / (sn * sn * sn))
}

/// One node of the integrated orbit.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Node {
    r: Vector3<f64>,
    v: Vector3<f64>,
    a: Vector3<f64>,
}

/// A geocentric orbit integrated by RK4 with a fixed step, kept at every
/// node and read between nodes by quintic Hermite interpolation
/// (position, velocity, acceleration at both ends: error ~ (hω)⁶ r / 46080,
/// far below a millimetre at 2 s).
#[derive(Clone, Debug)]
pub struct IntegratedOrbit {
    step_s: f64,
    nodes: Vec<Node>,
}

impl IntegratedOrbit {
    /// Integrates from (r0, v0) at t = 0 to at least `horizon_s` with step
    /// `step_s` under `forces`.
    pub fn integrate(
        forces: &TruthForces,
        r0: Vector3<f64>,
        v0: Vector3<f64>,
        horizon_s: f64,
        step_s: f64,
    ) -> Result<IntegratedOrbit, SimError> {
        if !(step_s.is_finite() && step_s > 0.0 && step_s <= 600.0) {
            return Err(SimError::BadParameter {
                name: "integration step",
                value: step_s,
                why: "must be in (0, 600] s; 2 s keeps RK4 at centimetres over days in LEO",
            });
        }
        if !(horizon_s.is_finite() && horizon_s >= 0.0 && horizon_s / step_s <= MAX_STEPS) {
            return Err(SimError::BadParameter {
                name: "integration span",
                value: horizon_s,
                why: "must be finite, non-negative and at most 2e7 steps long; shorten the run or widen the step",
            });
        }
        if !(r0.iter().chain(v0.iter()).all(|x| x.is_finite()) && r0.norm() > WGS84_A_M) {
            return Err(SimError::BadParameter {
                name: "initial orbit state",
                value: r0.norm(),
                why: "must be finite and above the Earth's surface",
            });
        }
        let n = (horizon_s / step_s).ceil() as usize + 1;
        let f = |t: f64, r: &Vector3<f64>, v: &Vector3<f64>| forces.acceleration(t, r, v);
        let mut nodes = Vec::with_capacity(n + 1);
        let (mut r, mut v) = (r0, v0);
        let mut a = f(0.0, &r, &v)?;
        nodes.push(Node { r, v, a });
        let h = step_s;
        for k in 0..n {
            let t = k as f64 * h;
            // Classical RK4 on y = (r, v), y' = (v, a(t, r, v)); k1 reuses a.
            let (k1r, k1v) = (v, a);
            let (r2, v2) = (r + 0.5 * h * k1r, v + 0.5 * h * k1v);
            let (k2r, k2v) = (v2, f(t + 0.5 * h, &r2, &v2)?);
            let (r3, v3) = (r + 0.5 * h * k2r, v + 0.5 * h * k2v);
            let (k3r, k3v) = (v3, f(t + 0.5 * h, &r3, &v3)?);
            let (r4, v4) = (r + h * k3r, v + h * k3v);
            let (k4r, k4v) = (v4, f(t + h, &r4, &v4)?);
            r += h / 6.0 * (k1r + 2.0 * k2r + 2.0 * k3r + k4r);
            v += h / 6.0 * (k1v + 2.0 * k2v + 2.0 * k3v + k4v);
            a = f(t + h, &r, &v)?;
            if r.norm().is_nan() || r.norm() <= WGS84_A_M {
                return Err(SimError::BadParameter {
                    name: "orbit height",
                    value: r.norm() - WGS84_A_M,
                    why: "the integrated orbit reached the Earth's surface; raise the orbit or shorten the run",
                });
            }
            nodes.push(Node { r, v, a });
        }
        Ok(IntegratedOrbit { step_s, nodes })
    }

    /// The integration step, s.
    pub fn step_s(&self) -> f64 {
        self.step_s
    }

    /// The last integrated time, s.
    pub fn end_s(&self) -> f64 {
        (self.nodes.len() - 1) as f64 * self.step_s
    }

    /// Geocentric position, velocity and acceleration at t (outside the
    /// integrated span the end intervals' polynomials are extrapolated).
    pub fn at(&self, t_s: Dd) -> (Vector3<f64>, Vector3<f64>, Vector3<f64>) {
        let h = self.step_s;
        let last = self.nodes.len().saturating_sub(2);
        let k = ((t_s.to_f64() / h).floor().max(0.0) as usize).min(last);
        // The offset within the interval, formed exactly in double-double.
        let s = (t_s - Dd::prod(k as f64, h)).to_f64() / h;
        let (n0, n1) = (
            &self.nodes[k],
            &self.nodes[(k + 1).min(self.nodes.len() - 1)],
        );
        let (s2, s3) = (s * s, s * s * s);
        let (s4, s5) = (s3 * s, s3 * s2);
        // Quintic Hermite basis, its first and second derivatives in s.
        let b = [
            1.0 - 10.0 * s3 + 15.0 * s4 - 6.0 * s5,
            s - 6.0 * s3 + 8.0 * s4 - 3.0 * s5,
            0.5 * s2 - 1.5 * s3 + 1.5 * s4 - 0.5 * s5,
            0.5 * s3 - s4 + 0.5 * s5,
            -4.0 * s3 + 7.0 * s4 - 3.0 * s5,
            10.0 * s3 - 15.0 * s4 + 6.0 * s5,
        ];
        let d = [
            -30.0 * s2 + 60.0 * s3 - 30.0 * s4,
            1.0 - 18.0 * s2 + 32.0 * s3 - 15.0 * s4,
            s - 4.5 * s2 + 6.0 * s3 - 2.5 * s4,
            1.5 * s2 - 4.0 * s3 + 2.5 * s4,
            -12.0 * s2 + 28.0 * s3 - 15.0 * s4,
            30.0 * s2 - 60.0 * s3 + 30.0 * s4,
        ];
        let dd = [
            -60.0 * s + 180.0 * s2 - 120.0 * s3,
            -36.0 * s + 96.0 * s2 - 60.0 * s3,
            1.0 - 9.0 * s + 18.0 * s2 - 10.0 * s3,
            3.0 * s - 12.0 * s2 + 10.0 * s3,
            -24.0 * s + 84.0 * s2 - 60.0 * s3,
            60.0 * s - 180.0 * s2 + 120.0 * s3,
        ];
        let comb = |w: &[f64; 6]| {
            w[0] * n0.r
                + w[1] * h * n0.v
                + w[2] * h * h * n0.a
                + w[3] * h * h * n1.a
                + w[4] * h * n1.v
                + w[5] * n1.r
        };
        (comb(&b), comb(&d) / h, comb(&dd) / (h * h))
    }
}

/// An Earth orbiter under [`TruthForces`], carried by the ephemeris' Earth:
/// a [`WorldLine`] in barycentric ICRS coordinates.
#[derive(Clone, Debug)]
pub struct DynamicsOrbit {
    orbit: IntegratedOrbit,
    eph: Arc<Ephemeris>,
    origin: Tdb,
    /// The coordinate times between which the Earth is looked up (the
    /// world-line is not physical beyond them).
    earth_span_s: (f64, f64),
}

/// Half-width of the central differences of the Earth's ephemeris path, s.
const EARTH_DIFF_S: f64 = 60.0;

impl DynamicsOrbit {
    /// Integrates the orbit through (r0, v0) geocentric at t = 0 over
    /// `horizon_s` with `step_s`, under `forces` (whose ephemeris and origin
    /// also place the Earth).
    pub fn new(
        forces: &TruthForces,
        r0: Vector3<f64>,
        v0: Vector3<f64>,
        horizon_s: f64,
        step_s: f64,
    ) -> Result<DynamicsOrbit, SimError> {
        let eph = forces.ephemeris.clone().ok_or(SimError::BadParameter {
            name: "truth dynamics ephemeris",
            value: 0.0,
            why: "an orbiter carried by the Earth needs the ephemeris (TruthForces::full)",
        })?;
        let origin = forces.origin;
        // Margins for the reception solver's Newton steps and the truth's
        // clock mapping: a day either side, checked against the ephemeris.
        let span = (-86_400.0, horizon_s + 86_400.0);
        for t in [span.0 - EARTH_DIFF_S, span.1 + EARTH_DIFF_S] {
            eph.position_m(Body::Earth, origin.add_seconds(t))?;
        }
        let orbit = IntegratedOrbit::integrate(forces, r0, v0, horizon_s, step_s)?;
        Ok(DynamicsOrbit {
            orbit,
            eph,
            origin,
            earth_span_s: span,
        })
    }

    /// The integrated geocentric orbit.
    pub fn orbit(&self) -> &IntegratedOrbit {
        &self.orbit
    }

    /// TDB of coordinate time 0.
    pub fn origin(&self) -> Tdb {
        self.origin
    }

    /// The geocentric state (ICRS axes, origin at the Earth's centre).
    pub fn geocentric(&self, t_s: Dd) -> State {
        let (r, v, a) = self.orbit.at(t_s);
        State {
            t_s,
            pos_m: [r.x.into(), r.y.into(), r.z.into()],
            vel_m_s: v,
            acc_m_s2: a,
        }
    }

    /// The ephemeris' Earth: barycentric position, and velocity and
    /// acceleration by central differences over ±60 s.
    pub fn earth(&self, t_s: Dd) -> State {
        let t = t_s.to_f64().clamp(self.earth_span_s.0, self.earth_span_s.1);
        let tdb = |dt: f64| self.origin.add_seconds(dt).add_seconds(t);
        // The span was checked at construction; a failure here cannot
        // happen, and a zero vector would show up in every test.
        let p = |dt: f64| {
            self.eph
                .position_m(Body::Earth, tdb(dt))
                .unwrap_or_else(|_| Vector3::zeros())
        };
        let (pm, p0, pp) = (p(-EARTH_DIFF_S), p(0.0), p(EARTH_DIFF_S));
        let h = EARTH_DIFF_S;
        // Extrapolate linearly over the clamped part (never inside the run).
        let beyond = t_s.to_f64() - t;
        let v = (pp - pm) / (2.0 * h);
        let pos = p0 + v * beyond;
        State {
            t_s,
            pos_m: [pos.x.into(), pos.y.into(), pos.z.into()],
            vel_m_s: v,
            acc_m_s2: (pp - 2.0 * p0 + pm) / (h * h),
        }
    }
}

impl WorldLine for DynamicsOrbit {
    fn state(&self, t_s: Dd) -> State {
        let g = self.earth(t_s);
        let (r, v, a) = self.orbit.at(t_s);
        State {
            t_s,
            pos_m: [
                g.pos_m[0].add_f64(r.x),
                g.pos_m[1].add_f64(r.y),
                g.pos_m[2].add_f64(r.z),
            ],
            vel_m_s: g.vel_m_s + v,
            acc_m_s2: g.acc_m_s2 + a,
        }
    }

    fn central_body(&self, t_s: Dd) -> Option<State> {
        Some(self.earth(t_s))
    }

    fn describe(&self) -> String {
        format!(
            "DynamicsOrbit (J2..J4, drag, Sun, Moon; RK4 {} s; {} s)",
            self.orbit.step_s,
            self.orbit.end_s()
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hermite_reproduces_the_nodes_and_is_its_own_derivative() {
        let f = TruthForces::two_body(Tdb::from_mjd(60800, Dd::ZERO));
        let r0 = Vector3::new(6.778e6, 0.0, 0.0);
        let v0 = Vector3::new(0.0, 4770.0, 6010.0);
        let o = IntegratedOrbit::integrate(&f, r0, v0, 100.0, 2.0).unwrap();
        let (r, v, _) = o.at(Dd::ZERO);
        assert_eq!(r, r0);
        assert_eq!(v, v0);
        let t = Dd::from_f64(37.3);
        let h = 1e-3;
        let (rp, _, _) = o.at(t.add_f64(h));
        let (rm, _, _) = o.at(t.add_f64(-h));
        let (_, vt, at) = o.at(t);
        let num = (rp - rm) / (2.0 * h);
        assert!((num - vt).norm() < 1e-5, "{}", (num - vt).norm());
        let (_, vp, _) = o.at(t.add_f64(h));
        let (_, vm, _) = o.at(t.add_f64(-h));
        assert!(((vp - vm) / (2.0 * h) - at).norm() < 1e-6);
        assert!(IntegratedOrbit::integrate(&f, r0, v0, 100.0, 0.0).is_err());
        assert!(IntegratedOrbit::integrate(&f, Vector3::zeros(), v0, 100.0, 2.0).is_err());
    }
}
