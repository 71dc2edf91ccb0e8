//! A truth generator for the filter tests, independent of the filter's own
//! model: an Earth orbiter integrated with zonal harmonics to J4 (pole of
//! date), Sun and Moon from the embedded ephemeris, an exponential
//! atmosphere with a ±20 % density variation, and optionally an impulsive
//! manoeuvre; a proper-time clock; one numbered time of arrival per dwell,
//! each with its own sigma. Coordinate time 0 is TDB MJD `ORIGIN_MJD`.
#![allow(dead_code)]

use std::sync::Arc;

use nalgebra::Vector3;
use pulsar_nav::arrival::Arrival;
use pulsar_nav::dd::Dd;
use pulsar_nav::engine::{Method, NavConfig, OriginMode};
use pulsar_nav::ephemeris::{Body, Ephemeris};
use pulsar_nav::filter::bodies::earth_pole;
use pulsar_nav::filter::FilterConfig;
use pulsar_nav::frame::NullFrame;
use pulsar_nav::gravity::{Propagation, PropagationModel, ReceiverSite, GM_EARTH, GM_SUN};
use pulsar_nav::pipeline::{fixes, Pipeline, PipelineConfig};
use pulsar_nav::solver::Fix;
use pulsar_nav::source::{Direction, Source, SourceId, C_M_PER_S};
use pulsar_nav::time::ClockTime;
use pulsar_nav::timescale::Tdb;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

/// TDB MJD of coordinate time 0.
pub const ORIGIN_MJD: i64 = 60800;
const GM_MOON: f64 = 4.902_800_066e12;
const R_E: f64 = 6_378_137.0;
const J: [f64; 3] = [1.082_626_68e-3, -2.532_65e-6, -1.619_62e-6];
/// Truth integration step, s.
const H: f64 = 5.0;

pub fn origin() -> Tdb {
    Tdb::from_mjd(ORIGIN_MJD, Dd::ZERO)
}

pub fn ephemeris() -> Arc<Ephemeris> {
    pulsar_nav::params::propagation::embedded()
}

/// Flat spacetime, with the ephemeris and time origin the orbit model reads.
pub fn flat_with_ephemeris() -> Propagation {
    Propagation::new(
        PropagationModel::Flat,
        ephemeris(),
        origin(),
        ReceiverSite::Auto,
    )
}

/// The four SEXTANT pulsars (ATNF positions and periods).
pub fn sextant_pulsars() -> Vec<Source> {
    let ra = |h: f64, m: f64, s: f64| (h + m / 60.0 + s / 3600.0) * 15.0;
    let dec = |sg: f64, d: f64, m: f64, s: f64| sg * (d + m / 60.0 + s / 3600.0);
    [
        (
            "J0218+4232",
            2.323_09e-3,
            ra(2.0, 18.0, 6.35),
            dec(1.0, 42.0, 32.0, 17.4),
        ),
        (
            "B1821-24",
            3.054_31e-3,
            ra(18.0, 24.0, 32.008),
            dec(-1.0, 24.0, 52.0, 10.83),
        ),
        (
            "J0030+0451",
            4.865_45e-3,
            ra(0.0, 30.0, 27.43),
            dec(1.0, 4.0, 51.0, 39.7),
        ),
        (
            "J0437-4715",
            5.757_45e-3,
            ra(4.0, 37.0, 15.9),
            dec(-1.0, 47.0, 15.0, 9.0),
        ),
    ]
    .iter()
    .map(|&(n, p, r, d)| Source::with_period(n, p, Direction::radec_deg(r, d)).unwrap())
    .collect()
}

/// The truth world line: geocentric samples every `H` s and the proper-time
/// lag D = t − τ.
pub struct Truth {
    eph: Arc<Ephemeris>,
    t0: f64,
    samples: Vec<([f64; 6], f64)>,
}

fn zonal_potential(p: &Vector3<f64>, pole: &Vector3<f64>) -> f64 {
    let r = p.norm();
    let u = p.dot(pole) / r;
    let p2 = 0.5 * (3.0 * u * u - 1.0);
    let p3 = 0.5 * (5.0 * u * u * u - 3.0 * u);
    let p4 = (35.0 * u.powi(4) - 30.0 * u * u + 3.0) / 8.0;
    let q = R_E / r;
    -(GM_EARTH / r) * (J[0] * q * q * p2 + J[1] * q.powi(3) * p3 + J[2] * q.powi(4) * p4)
}

struct Env {
    sun: Vector3<f64>,
    moon: Vector3<f64>,
    pole: Vector3<f64>,
    earth_vel: Vector3<f64>,
}

impl Truth {
    fn env(eph: &Ephemeris, t: f64) -> Env {
        let tdb = origin().add_seconds(t);
        let e = eph.position_m(Body::Earth, tdb).unwrap();
        let ev = (eph.position_m(Body::Earth, tdb.add_seconds(1.0)).unwrap()
            - eph.position_m(Body::Earth, tdb.add_seconds(-1.0)).unwrap())
            / 2.0;
        Env {
            sun: eph.position_m(Body::Sun, tdb).unwrap() - e,
            moon: eph.position_m(Body::Moon, tdb).unwrap() - e,
            pole: earth_pole(tdb),
            earth_vel: ev,
        }
    }

    /// d/dt of (p, v, D).
    fn deriv(y: &[f64; 7], env: &Env, t: f64, drag_b: f64) -> [f64; 7] {
        let p = Vector3::new(y[0], y[1], y[2]);
        let v = Vector3::new(y[3], y[4], y[5]);
        let r = p.norm();
        let mut a = -GM_EARTH / r.powi(3) * p;
        let hstep = 1.0;
        for k in 0..3 {
            let mut e = Vector3::zeros();
            e[k] = hstep;
            a[k] += (zonal_potential(&(p + e), &env.pole) - zonal_potential(&(p - e), &env.pole))
                / (2.0 * hstep);
        }
        for (b, gm) in [(env.sun, GM_SUN), (env.moon, GM_MOON)] {
            let d = b - p;
            a += gm * (d / d.norm().powi(3) - b / b.norm().powi(3));
        }
        if drag_b > 0.0 {
            let h = r - R_E;
            let rho = 3.0e-12
                * (-(h - 400e3) / 60e3).exp()
                * (1.0 + 0.2 * (2.0 * std::f64::consts::PI * t / 86_400.0).sin());
            let w = Vector3::new(0.0, 0.0, 7.292_115e-5);
            let vr = v - w.cross(&p);
            a -= 0.5 * rho * drag_b * vr.norm() * vr;
        }
        let vb = v + env.earth_vel;
        let dd = (0.5 * vb.norm_squared() + GM_EARTH / r) / (C_M_PER_S * C_M_PER_S);
        [v.x, v.y, v.z, a.x, a.y, a.z, dd]
    }

    /// An ISS-like orbit (400 km circular, 51.6°, node `raan_deg`) from `t0`
    /// for `duration_s`, with drag (ballistic coefficient Cd A/m, m²/kg) and
    /// an optional manoeuvre (time, Δv).
    pub fn iss(
        t0: f64,
        duration_s: f64,
        raan_deg: f64,
        drag_b: f64,
        manoeuvre: Option<(f64, Vector3<f64>)>,
    ) -> Truth {
        let eph = ephemeris();
        let a = R_E + 400e3;
        let (i, o) = (51.6f64.to_radians(), raan_deg.to_radians());
        let vc = (GM_EARTH / a).sqrt();
        let p = Vector3::new(o.cos(), o.sin(), 0.0) * a;
        let v = Vector3::new(-o.sin() * i.cos(), o.cos() * i.cos(), i.sin()) * vc;
        let mut y = [p.x, p.y, p.z, v.x, v.y, v.z, 0.0];
        let n = (duration_s / H).ceil() as usize + 2;
        let mut samples = Vec::with_capacity(n);
        let mut t = t0;
        let mut env0 = Self::env(&eph, t);
        for _ in 0..n {
            // An impulsive manoeuvre on a sample time (the tests put it there).
            if let Some((tm, dv)) = manoeuvre {
                if (tm - t).abs() < 1e-6 {
                    y[3] += dv.x;
                    y[4] += dv.y;
                    y[5] += dv.z;
                }
            }
            samples.push(([y[0], y[1], y[2], y[3], y[4], y[5]], y[6]));
            let envm = Self::env(&eph, t + 0.5 * H);
            let env1 = Self::env(&eph, t + H);
            let add = |y: &[f64; 7], k: &[f64; 7], s: f64| {
                let mut o = *y;
                for j in 0..7 {
                    o[j] += s * k[j];
                }
                o
            };
            let k1 = Self::deriv(&y, &env0, t, drag_b);
            let k2 = Self::deriv(&add(&y, &k1, 0.5 * H), &envm, t + 0.5 * H, drag_b);
            let k3 = Self::deriv(&add(&y, &k2, 0.5 * H), &envm, t + 0.5 * H, drag_b);
            let k4 = Self::deriv(&add(&y, &k3, H), &env1, t + H, drag_b);
            for j in 0..7 {
                y[j] += H / 6.0 * (k1[j] + 2.0 * k2[j] + 2.0 * k3[j] + k4[j]);
            }
            t += H;
            env0 = env1;
        }
        Truth { eph, t0, samples }
    }

    /// Geocentric position, velocity and lag at coordinate time `t`
    /// (cubic Hermite between samples; the lag linear).
    pub fn geocentric(&self, t: f64) -> (Vector3<f64>, Vector3<f64>, f64) {
        let x = (t - self.t0) / H;
        let k = (x.floor().max(0.0) as usize).min(self.samples.len() - 2);
        let s = x - k as f64;
        let (a, da) = &self.samples[k];
        let (b, db) = &self.samples[k + 1];
        let p0 = Vector3::new(a[0], a[1], a[2]);
        let v0 = Vector3::new(a[3], a[4], a[5]);
        let p1 = Vector3::new(b[0], b[1], b[2]);
        let v1 = Vector3::new(b[3], b[4], b[5]);
        let (h00, h10, h01, h11) = (
            2.0 * s.powi(3) - 3.0 * s * s + 1.0,
            s.powi(3) - 2.0 * s * s + s,
            -2.0 * s.powi(3) + 3.0 * s * s,
            s.powi(3) - s * s,
        );
        let p = p0 * h00 + v0 * (h10 * H) + p1 * h01 + v1 * (h11 * H);
        let (d00, d10, d01, d11) = (
            6.0 * s * s - 6.0 * s,
            3.0 * s * s - 4.0 * s + 1.0,
            -6.0 * s * s + 6.0 * s,
            3.0 * s * s - 2.0 * s,
        );
        let v = (p0 * d00 + v0 * (d10 * H) + p1 * d01 + v1 * (d11 * H)) / H;
        (p, v, da + (db - da) * s)
    }

    /// Barycentric position and velocity at `t`.
    pub fn barycentric(&self, t: f64) -> (Vector3<f64>, Vector3<f64>) {
        let tdb = origin().add_seconds(t);
        let e = self.eph.position_m(Body::Earth, tdb).unwrap();
        let ev = (self
            .eph
            .position_m(Body::Earth, tdb.add_seconds(1.0))
            .unwrap()
            - self
                .eph
                .position_m(Body::Earth, tdb.add_seconds(-1.0))
                .unwrap())
            / 2.0;
        let (p, v, _) = self.geocentric(t);
        (e + p, ev + v)
    }

    /// The clock reading at `t` (a proper-time clock reading 0 at t = 0
    /// minus the lag accumulated from `t0`).
    pub fn clock_s(&self, t: f64) -> f64 {
        t - self.geocentric(t).2
    }

    /// Coordinate time at clock reading `r`.
    pub fn t_of_clock(&self, r: f64) -> f64 {
        let mut t = r;
        for _ in 0..3 {
            t = r + self.geocentric(t).2;
        }
        t
    }

    /// The reception time of the first pulse of source `nhat` (wavelength
    /// `lambda` m) after `t_d`: (pulse number, coordinate time).
    pub fn reception(&self, nhat: &Vector3<f64>, lambda: Dd, t_d: f64) -> (i64, Dd) {
        let c = Dd::from_f64(C_M_PER_S);
        let phase = |t: Dd| -> Dd {
            let (x, _) = self.barycentric(t.to_f64());
            (c * t).add_f64(nhat.dot(&x)) / lambda
        };
        let k = phase(Dd::from_f64(t_d)).to_f64().floor() as i64 + 1;
        let mut t = Dd::from_f64(t_d);
        for _ in 0..4 {
            let (x, v) = self.barycentric(t.to_f64());
            let f = ((c * t).add_f64(nhat.dot(&x)) - lambda * Dd::from_i64(k)).to_f64();
            t = t.add_f64(-f / (C_M_PER_S + nhat.dot(&v)));
        }
        (k, t)
    }
}

/// A schedule: which source is observed at which dwell, `counts[j]` times
/// each, spread evenly and interleaved over `duration_s` from `t0`, with a
/// seeded jitter of up to a quarter dwell.
pub fn interleaved(counts: &[usize], t0: f64, duration_s: f64, seed: u64) -> Vec<(usize, f64)> {
    let mut slots: Vec<(f64, usize)> = Vec::new();
    for (j, &n) in counts.iter().enumerate() {
        for i in 0..n {
            slots.push(((i as f64 + 0.5) / n as f64 + 1e-6 * j as f64, j));
        }
    }
    slots.sort_by(|a, b| a.0.total_cmp(&b.0));
    let m = slots.len();
    let dwell = duration_s / m as f64;
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    slots
        .iter()
        .enumerate()
        .map(|(k, &(_, j))| {
            let jitter: f64 = rng.random_range(-0.25..0.25);
            (j, t0 + (k as f64 + 0.5 + jitter) * dwell)
        })
        .collect()
}

/// One numbered TOA per scheduled dwell, σ drawn uniformly in
/// [`sig_lo`, `sig_hi`] s per observation, Gaussian noise with that σ.
pub fn toas(
    truth: &Truth,
    frame: &NullFrame,
    schedule: &[(usize, f64)],
    sig_lo: f64,
    sig_hi: f64,
    seed: u64,
) -> Vec<Arrival> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    schedule
        .iter()
        .map(|&(j, t_d)| {
            let id = SourceId(j);
            let (k, t) = truth.reception(&frame.source(id).nhat(), frame.wavelength(id), t_d);
            let sigma: f64 = rng.random_range(sig_lo..=sig_hi);
            let z: f64 = StandardNormal.sample(&mut rng);
            let lag = truth.geocentric(t.to_f64()).2;
            let reading = t.add_f64(-lag + sigma * z);
            Arrival {
                source: id,
                clock: ClockTime::from_seconds_dd(reading).unwrap(),
                pulse: Some(k),
                sigma_s: sigma,
            }
        })
        .collect()
}

/// The orbit filter's configuration with the initial state at clock reading
/// `clock_s` offset from the truth by `dx` (m) and `dv` (m/s).
pub fn orbit_filter(
    truth: &Truth,
    clock_s: f64,
    dx: Vector3<f64>,
    dv: Vector3<f64>,
    sig_x: f64,
    sig_v: f64,
) -> FilterConfig {
    let t = truth.t_of_clock(clock_s);
    let (x, v) = truth.barycentric(t);
    let mut f = FilterConfig {
        process_model: pulsar_nav::filter::ProcessModel::Orbit,
        ..FilterConfig::default()
    };
    f.initial.clock_s = clock_s;
    f.initial.time_s = t;
    f.initial.position_m = (x + dx).into();
    f.initial.velocity_mps = (v + dv).into();
    f.initial.sigma_time_s = 1e-6;
    f.initial.sigma_position_m = sig_x;
    f.initial.sigma_velocity_mps = sig_v;
    f.initial.sigma_clock_rate = 1e-10;
    f.noise.acceleration_psd = 1e-8;
    f
}

/// Runs the pipeline with `filter` on `arrivals`, fixes every `interval_s`.
pub fn run_filter(
    frame: &NullFrame,
    filter: FilterConfig,
    arrivals: &[Arrival],
    interval_s: f64,
) -> (Vec<Fix>, Pipeline) {
    let nav = NavConfig {
        method: Method::Filter(filter),
        fix_interval_s: interval_s,
        origin: OriginMode::Absolute,
        propagation: flat_with_ephemeris(),
        ..NavConfig::default()
    };
    let mut pipe =
        Pipeline::new(PipelineConfig::with_sources(nav, frame.sources().to_vec())).unwrap();
    let out = pipe.run(arrivals, |_| {});
    (fixes(out), pipe)
}

/// Per fix: clock reading s, 3-D position error vector, its covariance and
/// the position NEES / 3.
pub struct Scored {
    pub clock_s: f64,
    pub err: Vector3<f64>,
    pub sigma3d: f64,
    pub nees3: f64,
}

pub fn score(truth: &Truth, fixes: &[Fix]) -> Vec<Scored> {
    fixes
        .iter()
        .map(|f| {
            let r = f.epoch.seconds_f64();
            let (x, _) = truth.barycentric(truth.t_of_clock(r));
            let err = f.event.pos_m - x;
            let p = f.covariance.fixed_view::<3, 3>(1, 1).into_owned();
            let nees = (err.transpose() * p.try_inverse().unwrap() * err)[0];
            Scored {
                clock_s: r,
                err,
                sigma3d: p.trace().sqrt(),
                nees3: nees / 3.0,
            }
        })
        .collect()
}

/// RMS of the 3-D error over `s`.
pub fn rms(s: &[Scored]) -> f64 {
    (s.iter().map(|x| x.err.norm_squared()).sum::<f64>() / s.len() as f64).sqrt()
}
