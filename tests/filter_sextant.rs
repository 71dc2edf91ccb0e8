//! The SEXTANT-like acceptance on the simulator's own data set
//! (`pulsar_nav::sim::xnav::simulate_sextant`: ISS-like orbit under zonals
//! to J4, drag ±20 %, Sun and Moon; the four SEXTANT pulsars observed in
//! turn, 78 TOAs in 2.2 days, σ in [1, 5] µs), with 50 km and 5 m/s of
//! initial error given through `filter.initial.*`.

use nalgebra::Vector3;
use pulsar_nav::engine::{Method, NavConfig, OriginMode};
use pulsar_nav::filter::ekf::EkfCounters;
use pulsar_nav::filter::{FilterConfig, ProcessModel};
use pulsar_nav::pipeline::{fixes, Pipeline, PipelineConfig};
use pulsar_nav::sim::scenario::Simulation;
use pulsar_nav::sim::xnav::simulate_sextant;
use pulsar_nav::solver::Fix;
use pulsar_nav::time::ClockTime;

pub struct Run {
    pub ekf: EkfCounters,
    pub hours: Vec<f64>,
    pub err: Vec<f64>,
    pub nees3: Vec<f64>,
    pub fixes: Vec<Fix>,
}

impl Run {
    /// The last time, h, the 3-D error was at least `m` metres.
    fn last_at_least(&self, m: f64) -> f64 {
        self.hours
            .iter()
            .zip(&self.err)
            .filter(|(_, e)| **e >= m)
            .map(|(h, _)| *h)
            .fold(0.0, f64::max)
    }

    /// The mean 3-D NEES over the run, divided by 3.
    fn mean_nees3(&self) -> f64 {
        self.nees3.iter().sum::<f64>() / self.nees3.len() as f64
    }
}

/// The initial error: 50 km and 5 m/s.
fn dx() -> Vector3<f64> {
    Vector3::new(0.6, -0.48, 0.64) * 50e3
}

fn dv() -> Vector3<f64> {
    Vector3::new(-0.36, 0.8, 0.48) * 5.0
}

fn initial(sim: &Simulation, dx: Vector3<f64>, dv: Vector3<f64>) -> FilterConfig {
    let t = sim.truth.at_clock(ClockTime::ZERO).unwrap();
    let mut f = FilterConfig {
        process_model: ProcessModel::Orbit,
        ..FilterConfig::default()
    };
    f.initial.clock_s = 0.0;
    f.initial.time_s = t.t_s.to_f64();
    f.initial.position_m = (t.event.pos_m + dx).into();
    f.initial.velocity_mps = (t.vel_m_s + dv).into();
    f.initial.sigma_time_s = 1e-6;
    f.initial.sigma_position_m = dx.norm() / 3f64.sqrt();
    f.initial.sigma_velocity_mps = dv.norm() / 3f64.sqrt();
    f.initial.sigma_clock_rate = 1e-9;
    f.noise.acceleration_psd = 1e-8;
    f
}

pub fn run(sim: &Simulation, f: FilterConfig) -> Run {
    let nav = NavConfig {
        method: Method::Filter(f),
        fix_interval_s: 600.0,
        origin: OriginMode::Absolute,
        propagation: sim.gravity.clone(),
        ..NavConfig::default()
    };
    let mut pipe = Pipeline::new(PipelineConfig::with_sources(
        nav,
        sim.frame.sources().to_vec(),
    ))
    .unwrap();
    let fixes = fixes(pipe.run(&sim.arrivals, |_| {}));
    let ekf = pipe.navigator().unwrap().filter_stats().unwrap().ekf;
    let (mut hours, mut err, mut nees3) = (Vec::new(), Vec::new(), Vec::new());
    for f in &fixes {
        let t = sim.truth.at_clock(f.epoch).unwrap();
        let e = f.event.pos_m - t.event.pos_m;
        let p = f.covariance.fixed_view::<3, 3>(1, 1).into_owned();
        hours.push(f.epoch.seconds_f64() / 3600.0);
        err.push(e.norm());
        nees3.push((e.transpose() * p.try_inverse().unwrap() * e)[0] / 3.0);
    }
    Run {
        ekf,
        hours,
        err,
        nees3,
        fixes,
    }
}

/// The simulator's truth puts J2..J4 about the ICRS z axis (not the pole
/// of date), so the filter is told the same: `filter.pole_of_date: false`.
/// The filter's defaults otherwise: the batch orbit determination
/// (`filter.batch_until_sigma_m` 2 km) until it hands over to the
/// sequential update.
#[test]
fn sextant_like_acceptance() {
    let mut err75 = Vec::new();
    let mut bound75 = Vec::new();
    for seed in [1u64, 2, 3] {
        let sim = simulate_sextant(seed).unwrap();
        assert_eq!(sim.arrivals.len(), 78);
        let mut f = initial(&sim, dx(), dv());
        f.pole_of_date = false;
        let r = run(&sim, f);
        let at = |h: f64| {
            r.hours
                .iter()
                .zip(&r.err)
                .filter(move |(x, _)| **x >= h)
                .map(|(_, e)| *e)
        };
        let worst_after = |h: f64| at(h).fold(0.0, f64::max);
        let last_above_10km = r.last_at_least(10e3);
        let steady: Vec<f64> = at(26.4).collect();
        let srms = (steady.iter().map(|e| e * e).sum::<f64>() / steady.len() as f64).sqrt();
        let nees = r.mean_nees3();
        // At 7.5 h: the filter's error and 3-D sigma against the bound.
        let k75 = r.hours.iter().rposition(|h| *h <= 7.5).unwrap();
        let sigma75 = r.fixes[k75]
            .covariance
            .fixed_view::<3, 3>(1, 1)
            .trace()
            .sqrt();
        let b = information_bound(&sim, f, &[]);
        let kb = b
            .clock_s
            .iter()
            .rposition(|c| *c <= r.fixes[k75].epoch.seconds_f64())
            .unwrap();
        let bound = b.rss_q[kb];
        err75.push(r.err[k75]);
        bound75.push(bound);
        eprintln!(
            "seed {seed}: last >= 10 km at {last_above_10km:.2} h, worst after 7.5 h {:.0} m; at 7.5 h error {:.0} m, filter 3-D sigma {sigma75:.0} m, bound {bound:.0} m; steady RMS (t >= 26.4 h) {srms:.0} m, 3-D NEES/3 {nees:.3}; {:?}",
            worst_after(7.5),
            r.err[k75],
            r.ekf
        );
        // < 10 km RSS within 7.5 h and after it (SEXTANT's figure).
        assert!(
            last_above_10km > 1.0 && last_above_10km < 7.5,
            "seed {seed}: {last_above_10km}"
        );
        let w = worst_after(7.5);
        assert!(w > 1e3 && w < 10e3, "seed {seed}: {w}");
        // SEXTANT's stretch goal and an honest covariance.
        assert!(srms > 100.0 && srms <= 1.7e3, "seed {seed}: {srms}");
        assert!((0.5..=1.5).contains(&nees), "seed {seed}: {nees}");
        // The batch phase reaches the information bound: its covariance
        // is the bound's (same prior, data and dynamics, re-linearised at
        // the estimate instead of the truth), and the error is a draw of
        // it (|e| / sigma_3d is chi_3 / sqrt 3: 0.2 to 2 at 99 %).
        assert!(
            (0.9..=1.2).contains(&(sigma75 / bound)),
            "seed {seed}: {sigma75} {bound}"
        );
        assert!(
            (0.2..=2.0).contains(&(r.err[k75] / bound)),
            "seed {seed}: {} {bound}",
            r.err[k75]
        );
        assert!(
            r.ekf.batch_solves >= 5
                && r.ekf.batch_solves <= 40
                && r.ekf.batch_unconverged == 0
                && r.ekf.resets == 0
                && r.ekf.applied >= 75,
            "seed {seed}: {:?}",
            r.ekf
        );
    }
    // Over the three seeds, the RMS error at 7.5 h against the RMS bound.
    let ms = |v: &[f64]| (v.iter().map(|x| x * x).sum::<f64>() / v.len() as f64).sqrt();
    let ratio = ms(&err75) / ms(&bound75);
    eprintln!(
        "at 7.5 h: RMS error {:.0} m, RMS bound {:.0} m, ratio {ratio:.2}",
        ms(&err75),
        ms(&bound75)
    );
    assert!((0.5..=1.6).contains(&ratio), "{ratio}");
}

/// The sequential filter alone (`filter.batch_until_sigma_m: 0`, the
/// linear update underweighted by β = 0.1 from the 50 km prior) converges
/// too, but hours later: the reason for the batch phase.
#[test]
fn the_sequential_update_alone_is_slower() {
    let sim = simulate_sextant(1).unwrap();
    let mut f = initial(&sim, dx(), dv());
    f.pole_of_date = false;
    f.batch_until_sigma_m = 0.0;
    let r = run(&sim, f);
    let last_above_10km = r.last_at_least(10e3);
    let nees = r.mean_nees3();
    eprintln!(
        "sequential only: last >= 10 km at {last_above_10km:.2} h, NEES/3 {nees:.3}, {:?}",
        r.ekf
    );
    assert_eq!(r.ekf.batch_solves, 0);
    assert!(
        last_above_10km > 7.5 && last_above_10km < 16.0,
        "{last_above_10km}"
    );
    assert!((0.5..=1.5).contains(&nees), "{nees}");
}

/// The linearised information bound of the SEXTANT-like arc: the
/// covariance of a linear estimator about the truth's initial state carried
/// by the filter's own dynamics (its RK4 of filter.step_s), with the
/// filter's prior (`filter.initial.*` sigmas) and the arrivals' own sigmas.
pub struct Bound {
    /// Clock readings of the grid, s.
    pub clock_s: Vec<f64>,
    /// 3-D position sigma without process noise (batch least squares), m.
    pub rss: Vec<f64>,
    /// The same with the filter's process noise (a linear Kalman filter
    /// about the truth: the bound with process noise), m.
    pub rss_q: Vec<f64>,
    /// Batch information-form 3-D sigma at the query clocks, m.
    pub batch_at: Vec<(f64, f64)>,
}

// The filter's state (its site components, an `earth-site` state, are
// zero and constant here).
type M9 = nalgebra::SMatrix<f64, 12, 12>;
type V9 = nalgebra::SVector<f64, 12>;

/// `query_s`: clock readings where the batch (information form) is also
/// evaluated, from the arrivals up to each.
pub fn information_bound(sim: &Simulation, f: FilterConfig, query_s: &[f64]) -> Bound {
    use pulsar_nav::filter::measurement::PulseObservation;
    use pulsar_nav::filter::Ekf;
    // The filter at the truth (same sigmas): its prior and state axes.
    let mut ft = f;
    let t = sim
        .truth
        .at_clock(ClockTime::from_seconds_f64(f.initial.clock_s).unwrap())
        .unwrap();
    ft.initial.position_m = t.event.pos_m.into();
    ft.initial.velocity_mps = t.vel_m_s.into();
    ft.initial.time_s = t.t_s.to_f64();
    ft.initial.clock_rate = 0.0;
    let ekf = Ekf::new(ft, sim.frame.clone(), sim.gravity.clone()).unwrap();
    let dynamics = ekf.dynamics().clone();
    let p0 = *ekf.covariance();
    let s0: V9 = *ekf.state();
    // Central differences of the propagation; steps far below the
    // nonlinearity scale (metres against the orbit's 6.8e6 m) and far above
    // rounding.
    let delta = [1.0, 1.0, 1.0, 1.0, 1e-3, 1e-3, 1e-3, 1e-3, 1e-6];
    let mut states = vec![s0];
    for (j, d) in delta.iter().enumerate() {
        for sign in [1.0, -1.0] {
            let mut x = s0;
            x[j] += sign * d;
            states.push(x);
        }
    }
    let obs: Vec<PulseObservation> = sim
        .arrivals
        .iter()
        .map(|a| PulseObservation {
            source: a.source,
            clock: a.clock,
            pulse: a.pulse.unwrap(),
            sigma_s: a.sigma_s,
        })
        .collect();
    let t0 = f.initial.clock_s;
    let end = obs.iter().map(|o| o.clock.seconds_f64()).fold(t0, f64::max) + 600.0;
    // Grid: every 60 s, and each arrival (index into obs).
    let mut grid: Vec<(f64, Option<usize>)> = (0..)
        .map(|k| t0 + 60.0 * k as f64)
        .take_while(|x| *x <= end)
        .map(|x| (x, None))
        .collect();
    for (i, o) in obs.iter().enumerate() {
        grid.push((o.clock.seconds_f64(), Some(i)));
    }
    grid.sort_by(|a, b| a.0.total_cmp(&b.0));
    let mut phis: Vec<M9> = Vec::with_capacity(grid.len());
    let mut noms: Vec<V9> = Vec::with_capacity(grid.len());
    let mut tau = ClockTime::from_seconds_f64(t0).unwrap();
    for &(c, i) in &grid {
        let to = match i {
            Some(i) => obs[i].clock,
            None => ClockTime::from_seconds_f64(c).unwrap(),
        };
        dynamics.propagate_states(&mut states, tau, to).unwrap();
        tau = tau.max(to);
        let mut phi = M9::identity();
        for (j, d) in delta.iter().enumerate() {
            let col = (states[1 + 2 * j] - states[2 + 2 * j]) / (2.0 * d);
            phi.set_column(j, &col);
        }
        phis.push(phi);
        noms.push(states[0]);
    }
    let pos_sigma = |k: usize, p: &M9| -> f64 {
        let kin = ekf
            .kinematics_at(ClockTime::from_seconds_f64(grid[k].0).unwrap(), &noms[k])
            .unwrap();
        let j = kin.jacobian.event.fixed_view::<3, 12>(1, 0).into_owned();
        (j * p * j.transpose()).trace().sqrt()
    };
    let rows: Vec<Option<(V9, f64)>> = grid
        .iter()
        .enumerate()
        .map(|(k, &(_, i))| {
            i.map(|i| {
                let m = ekf.measurement_at(&obs[i], &noms[k]).unwrap();
                (m.h, m.r_m2)
            })
        })
        .collect();
    let kf = |with_q: bool| -> Vec<f64> {
        let mut p = p0;
        let mut out = Vec::with_capacity(grid.len());
        let mut prev = M9::identity();
        let mut prev_c = t0;
        for k in 0..grid.len() {
            let step = phis[k] * prev.try_inverse().unwrap();
            p = step * p * step.transpose();
            if with_q {
                p += dynamics.process_noise(grid[k].0 - prev_c);
            }
            if let Some((h, r)) = rows[k] {
                let ph = p * h;
                let s = (h.transpose() * ph)[0] + r;
                p -= ph * ph.transpose() / s;
                p = (p + p.transpose()) * 0.5;
            }
            prev = phis[k];
            prev_c = grid[k].0;
            out.push(pos_sigma(k, &p));
        }
        out
    };
    let rss = kf(false);
    let rss_q = kf(true);
    // Batch least squares in information form over the 8 states with a
    // prior (the drift has none: it is held at zero, as in the filter).
    let n = 8;
    let mut batch_at = Vec::new();
    for &q in query_s {
        let mut info = nalgebra::DMatrix::<f64>::zeros(n, n);
        for a in 0..n {
            info[(a, a)] = 1.0 / p0[(a, a)];
        }
        let mut kq = 0;
        for k in 0..grid.len() {
            if grid[k].0 > q {
                break;
            }
            kq = k;
            if let Some((h, r)) = rows[k] {
                let a = (h.transpose() * phis[k]).columns(0, n).into_owned();
                info += a.transpose() * a / r;
            }
        }
        let c = info.try_inverse().unwrap();
        let phi = phis[kq].columns(0, n).into_owned();
        let pc = &phi * c * phi.transpose();
        let p9 = M9::from_fn(|i, j| pc[(i, j)]);
        batch_at.push((grid[kq].0, pos_sigma(kq, &p9)));
    }
    Bound {
        clock_s: grid.iter().map(|g| g.0).collect(),
        rss,
        rss_q,
        batch_at,
    }
}

/// Is < 10 km within 7.5 h possible with 11 arrivals? The bound says
/// yes: a 3-D sigma of 2-4 km at 7.5 h (and ~0.5 km without process noise,
/// ~0.8 km with it, at the end).
#[test]
fn information_bound_of_the_sextant_arc() {
    for seed in [1u64, 2, 3] {
        let sim = simulate_sextant(seed).unwrap();
        let mut f = initial(&sim, dx(), dv());
        f.pole_of_date = false;
        let end = sim
            .arrivals
            .iter()
            .map(|a| a.clock.seconds_f64())
            .fold(0.0, f64::max);
        let b = information_bound(&sim, f, &[7.5 * 3600.0, end]);
        let at = |v: &[f64], c: f64| {
            let k = b.clock_s.iter().rposition(|x| *x <= c).unwrap();
            v[k]
        };
        let n75 = sim
            .arrivals
            .iter()
            .filter(|a| a.clock.seconds_f64() <= 27000.0)
            .count();
        let (b75, q75, end0, endq) = (
            at(&b.rss, 27000.0),
            at(&b.rss_q, 27000.0),
            at(&b.rss, end),
            at(&b.rss_q, end),
        );
        eprintln!(
            "seed {seed}: {n75} TOAs by 7.5 h; bound 3-D sigma at 7.5 h {b75:.0} m (with process noise {q75:.0} m, batch information form {:.0} m); at the end {end0:.0} m (with process noise {endq:.0} m, batch {:.0} m)",
            b.batch_at[0].1, b.batch_at[1].1
        );
        let line: Vec<String> = [1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.5, 10.0, 16.0, 24.0, 48.0]
            .iter()
            .map(|h| {
                format!(
                    "{h} h {:.0}/{:.0}",
                    at(&b.rss, h * 3600.0),
                    at(&b.rss_q, h * 3600.0)
                )
            })
            .collect();
        eprintln!("  bound without/with process noise, m: {}", line.join(", "));
        assert_eq!(n75, 11);
        // The batch information form and the Kalman form agree (the same
        // linear problem, two algebras).
        for (x, y) in [(b.batch_at[0].1, b75), (b.batch_at[1].1, end0)] {
            assert!((x / y - 1.0).abs() < 1e-4, "seed {seed}: {x} {y}");
        }
        // Process noise only adds uncertainty, and little within 7.5 h.
        assert!(q75 >= b75 && q75 < 1.05 * b75, "seed {seed}: {q75} {b75}");
        assert!(
            endq > end0 && endq < 2.0 * end0,
            "seed {seed}: {endq} {end0}"
        );
        assert!(b75 > 1.5e3 && b75 < 5e3, "seed {seed}: {b75}");
        assert!(end0 > 300.0 && end0 < 1e3, "seed {seed}: {end0}");
        // Before the first arrivals, the prior (50 km) carried along the
        // orbit: far wider.
        assert!(at(&b.rss, 3600.0) > 5e4, "seed {seed}");
    }
}
