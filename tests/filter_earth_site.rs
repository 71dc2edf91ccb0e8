//! The paper's Earth case with the `earth-site` model: Parkes on the
//! rotating Earth, which orbits the Sun, the paper's four pulsars, one pulse
//! per pulsar every 10 s with 1 µs noise, three days (the simulator's
//! `parkes` preset). The filter estimates the site and the geocentre's
//! orbit (it is told neither the Earth's path nor its velocity beyond a
//! loose prior) with the rotation known.
//!
//! The bound it is held to is computed here, independently of the filter:
//! the Cramér–Rao bound of the same data for the same model, its Fisher
//! information built from the simulator's own world-line by central
//! differences (the geocentre's state at t = 0, the site's latitude,
//! longitude and height, the clock's offset and rate), causal (at each fix,
//! the arrivals up to it) and with the filter's prior.

mod common;

use nalgebra::{SMatrix, SVector, Vector3};
use pulsar_nav::arrival::Arrival;
use pulsar_nav::dd::Dd;
use pulsar_nav::engine::Method;
use pulsar_nav::filter::{FilterConfig, InitialFrom, ProcessModel, ProcessNoise, WindowStart};
use pulsar_nav::sim::kepler::KeplerElements;
use pulsar_nav::sim::observatory::{EarthRotation, GeodeticSite, Observatory};
use pulsar_nav::sim::scenario::{Scenario, Simulation};
use pulsar_nav::sim::worldline::{to_f64_vec, WorldLine};
use pulsar_nav::solver::{Alignment, Fix, FixStatus};
use pulsar_nav::source::C_M_PER_S;
use pulsar_nav::time::ClockTime;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

/// Fix interval, s.
const EVERY_S: f64 = 600.0;
/// Parameters of the bound: geocentre position (3) and velocity (3) at
/// t = 0, site latitude, longitude, height, clock offset, clock rate.
const P: usize = 11;
type Theta = SVector<f64, P>;

fn simulate(duration_s: f64, seed: u64) -> Simulation {
    Scenario::parkes()
        .duration_s(duration_s)
        .seed(seed)
        .build()
        .unwrap()
}

/// The filter's prior: one sigma of the receiver's time, position (per
/// axis), velocity (per axis), site (per axis) and clock rate.
struct Prior {
    sig_t: f64,
    sig_x: f64,
    sig_v: f64,
    sig_site: f64,
    sig_rate: f64,
}

const PRIOR: Prior = Prior {
    sig_t: 1e-5,
    sig_x: 5e3,
    sig_v: 50.0,
    sig_site: 1e3,
    sig_rate: 1e-10,
};

/// The earth-site filter started from the truth at clock 0 moved by an
/// error drawn from its own prior (seeded), so that RMS / σ over seeds
/// tests the covariance. The rate starts at the truth's (the simulator's
/// clock is perfect).
fn earth_site_filter(sim: &Simulation, seed: u64) -> FilterConfig {
    let mut rng = ChaCha8Rng::seed_from_u64(1000 + seed);
    let mut draw = |sigma: f64| -> Vector3<f64> {
        Vector3::from_fn(|_, _| {
            let z: f64 = StandardNormal.sample(&mut rng);
            sigma * z
        })
    };
    let (dx, dv, dsite) = (draw(PRIOR.sig_x), draw(PRIOR.sig_v), draw(PRIOR.sig_site));
    let dt = draw(PRIOR.sig_t).x;
    let t0 = sim.truth.at_clock(ClockTime::ZERO).unwrap();
    let site = Observatory::parkes().ecef_m();
    let mut f = FilterConfig {
        process_model: ProcessModel::EarthSite,
        step_s: 60.0,
        // The simulator's clock is perfect and its Earth exactly Keplerian:
        // no process noise but a token acceleration noise.
        noise: ProcessNoise::perfect_clock(1e-18),
        ..FilterConfig::default()
    };
    // Each fix follows hundreds of arrivals (every pulse: ~6500): a
    // per-arrival false-alarm rate of 1e-6 keeps false rejections rare.
    f.nis.alpha = 1e-6;
    f.initial.clock_s = 0.0;
    f.initial.time_s = t0.t_s.to_f64() + dt;
    f.initial.position_m = (t0.event.pos_m + dx).into();
    f.initial.velocity_mps = (t0.vel_m_s + dv).into();
    f.initial.site_m = (site + dsite).into();
    f.initial.sigma_time_s = PRIOR.sig_t;
    f.initial.sigma_position_m = PRIOR.sig_x;
    f.initial.sigma_velocity_mps = PRIOR.sig_v;
    f.initial.sigma_site_m = PRIOR.sig_site;
    f.initial.sigma_clock_rate = PRIOR.sig_rate;
    f
}

/// The fixes of `method` every [`EVERY_S`] (no arrival refused).
fn run(sim: &Simulation, method: Method) -> Vec<Fix> {
    common::sim::solve(sim, method, EVERY_S).0
}

/// (RMS 3-D error, RMS 3-D sigma) over `fixes`.
fn score(sim: &Simulation, fixes: &[Fix]) -> (f64, f64) {
    let (mut e2, mut s2) = (0.0, 0.0);
    for f in fixes {
        let t = sim.truth.at_clock(f.epoch).unwrap();
        e2 += (f.event.pos_m - t.event.pos_m).norm_squared();
        s2 += f.covariance.fixed_view::<3, 3>(1, 1).trace();
    }
    let n = fixes.len() as f64;
    ((e2 / n).sqrt(), (s2 / n).sqrt())
}

/// The simulator's observatory with the parameters moved by `d`.
struct Perturbed {
    earth: KeplerElements,
    site: GeodeticSite,
}

fn perturbed(d: &Theta) -> Observatory {
    let p = perturbation_base();
    let g = Observatory::parkes().geocentre(Dd::ZERO);
    let x = to_f64_vec(&g.pos_m) + Vector3::new(d[0], d[1], d[2]);
    let v = g.vel_m_s + Vector3::new(d[3], d[4], d[5]);
    let earth = KeplerElements::from_state(&x, &v, p.earth.gm, 0.0).unwrap();
    let site = GeodeticSite {
        lat_deg: p.site.lat_deg + d[6],
        lon_deg: p.site.lon_deg + d[7],
        height_m: p.site.height_m + d[8],
    };
    Observatory::new(site, earth, EarthRotation::default()).unwrap()
}

fn perturbation_base() -> Perturbed {
    Perturbed {
        earth: KeplerElements::earth(),
        site: GeodeticSite::PARKES,
    }
}

/// Central-difference steps: 100 m, 1 cm/s, ~10 m of site, 1 µs, 1e-10.
fn steps() -> Theta {
    Theta::from_row_slice(&[
        100.0, 100.0, 100.0, 0.01, 0.01, 0.01, 1e-4, 1e-4, 10.0, 1e-6, 1e-10,
    ])
}

/// ∂x(t)/∂θ (path parameters; the clock's columns are zero) for each `t`.
fn path_jacobians(ts: &[Dd]) -> Vec<SMatrix<f64, 3, P>> {
    let h = steps();
    let mut out = vec![SMatrix::<f64, 3, P>::zeros(); ts.len()];
    for k in 0..9 {
        let mut d = Theta::zeros();
        d[k] = h[k];
        let (a, b) = (perturbed(&d), perturbed(&(-d)));
        for (j, t) in ts.iter().enumerate() {
            let (pa, pb) = (a.state(*t).pos_m, b.state(*t).pos_m);
            for i in 0..3 {
                out[j][(i, k)] = (pa[i] - pb[i]).to_f64() / (2.0 * h[k]);
            }
        }
    }
    out
}

/// [`crb_rms_at`] at the fixes' epochs, for the arrivals themselves.
fn crb_rms(sim: &Simulation, fixes: &[Fix]) -> f64 {
    let epochs: Vec<ClockTime> = fixes.iter().map(|f| f.epoch).collect();
    crb_rms_at(sim, &epochs, |_| 1.0)
}

/// The causal Cramér–Rao bound of the 3-D position at each of `epochs`
/// (RMS over them), for the arrivals of `sim` and the filter's prior. Each
/// arrival counts `weight(its period)` times: 1 for the arrivals
/// themselves; 10 s / T for 10-s samples standing for every pulse of the
/// 10 s before them (the information of a pulse changes by nothing that
/// matters in 10 s: `the_binned_bound_is_the_every_pulse_bound`).
fn crb_rms_at(sim: &Simulation, epochs: &[ClockTime], weight: impl Fn(f64) -> f64) -> f64 {
    let sigma = 1e-6;
    // Receptions: coordinate time and direction.
    let arrivals: Vec<(f64, Dd, Vector3<f64>, f64)> = sim
        .arrivals
        .iter()
        .enumerate()
        .map(|(i, a): (usize, &Arrival)| {
            let src = sim.frame.source(a.source);
            (
                a.clock.seconds_f64(),
                sim.truth.arrival_t_s(i).unwrap(),
                src.nhat(),
                weight(src.period_s()),
            )
        })
        .collect();
    let ts: Vec<Dd> = arrivals.iter().map(|a| a.1).collect();
    let jac = path_jacobians(&ts);
    let nominal = Observatory::parkes();
    // The prior, in θ: the filter's sigmas are on the receiver's position
    // and velocity at t = 0, the site (Earth-fixed) and the time and rate.
    let prior = {
        let h = steps();
        let mut z = SMatrix::<f64, P, P>::zeros();
        for k in 0..9 {
            let mut d = Theta::zeros();
            d[k] = h[k];
            let (a, b) = (perturbed(&d), perturbed(&(-d)));
            let (sa, sb) = (a.state(Dd::ZERO), b.state(Dd::ZERO));
            let dsite = (a.ecef_m() - b.ecef_m()) / (2.0 * h[k]);
            for i in 0..3 {
                z[(i, k)] = (sa.pos_m[i] - sb.pos_m[i]).to_f64() / (2.0 * h[k]);
                z[(3 + i, k)] = (sa.vel_m_s[i] - sb.vel_m_s[i]) / (2.0 * h[k]);
                z[(6 + i, k)] = dsite[i];
            }
        }
        z[(9, 9)] = 1.0;
        z[(10, 10)] = 1.0;
        let w = Theta::from_row_slice(&[
            PRIOR.sig_x,
            PRIOR.sig_x,
            PRIOR.sig_x,
            PRIOR.sig_v,
            PRIOR.sig_v,
            PRIOR.sig_v,
            PRIOR.sig_site,
            PRIOR.sig_site,
            PRIOR.sig_site,
            PRIOR.sig_t,
            PRIOR.sig_rate,
        ])
        .map(|s| 1.0 / (s * s));
        z.transpose() * SMatrix::<f64, P, P>::from_diagonal(&w) * z
    };
    let mut info = prior;
    let mut next = 0;
    let mut sum = 0.0;
    for epoch in epochs {
        let tau = epoch.seconds_f64();
        while next < arrivals.len() && arrivals[next].0 <= tau {
            let (clock, t, n, w) = &arrivals[next];
            let v = nominal.state(*t).vel_m_s;
            // c t + n̂·x(t) = λ k: δt = −n̂·δx / (c + n̂·v); the reading
            // moves with t, and by the offset and rate·τ.
            let mut g = Theta::zeros();
            let row = jac[next].transpose() * n * (-1.0 / (C_M_PER_S + n.dot(&v)));
            g += row;
            g[9] = 1.0;
            g[10] = *clock;
            info += g * g.transpose() * (*w / (sigma * sigma));
            next += 1;
        }
        // The position at clock reading τ: x(t(τ)), t = τ − offset − rate τ
        // (to first order).
        let t = sim.truth.at_clock(*epoch).unwrap();
        let mut d = path_jacobians(&[t.t_s])[0];
        for i in 0..3 {
            d[(i, 9)] = -t.vel_m_s[i];
            d[(i, 10)] = -t.vel_m_s[i] * tau;
        }
        let inv = info.try_inverse().unwrap();
        let cov = d * inv * d.transpose();
        sum += cov.trace();
    }
    (sum / epochs.len() as f64).sqrt()
}

/// One seed's figures.
struct Run {
    fixes: usize,
    not_ok: usize,
    rms: f64,
    sigma: f64,
    crb: f64,
    best_window: f64,
}

fn one_seed(seed: u64) -> Run {
    let sim = simulate(3.0 * 86_400.0, seed);
    let fx = run(&sim, Method::Filter(earth_site_filter(&sim, seed)));
    let not_ok = fx
        .iter()
        .filter(|f| !matches!(f.status, FixStatus::Ok))
        .count();
    let (rms, sigma) = score(&sim, &fx);
    let crb = crb_rms(&sim, &fx);
    let mut best_window = f64::INFINITY;
    for width in [3600.0, 7200.0] {
        let w = run(
            &sim,
            Method::Window {
                width_s: width,
                degree: 2,
                alignment: Alignment::Centred,
            },
        );
        let (r, s) = score(&sim, &w);
        eprintln!(
            "seed {seed}: window {width} s, degree 2, centred: {} fixes, RMS {r:.0} m, sigma {s:.0} m",
            w.len()
        );
        best_window = best_window.min(r);
    }
    eprintln!(
        "seed {seed}: earth-site filter: {} fixes ({not_ok} not OK), RMS {rms:.0} m, sigma {sigma:.0} m (RMS/sigma {:.3}), CRB {crb:.0} m (RMS/CRB {:.3}, sigma/CRB {:.3}); best window {best_window:.0} m (filter/window {:.3})",
        fx.len(),
        rms / sigma,
        rms / crb,
        sigma / crb,
        rms / best_window
    );
    Run {
        fixes: fx.len(),
        not_ok,
        rms,
        sigma,
        crb,
        best_window,
    }
}

#[test]
fn the_earth_site_filter_navigates_parkes_at_its_bound_and_beats_the_window() {
    let runs: Vec<Run> = (1..=4).map(one_seed).collect();
    let pooled = |f: &dyn Fn(&Run) -> f64| {
        (runs.iter().map(|r| f(r).powi(2)).sum::<f64>() / runs.len() as f64).sqrt()
    };
    let (rms, sigma, crb) = (pooled(&|r| r.rms), pooled(&|r| r.sigma), pooled(&|r| r.crb));
    eprintln!(
        "seeds 1-4 pooled: RMS {rms:.0} m, sigma {sigma:.0} m, CRB {crb:.0} m: RMS/CRB {:.3}, RMS/sigma {:.3}, sigma/CRB {:.3}",
        rms / crb,
        rms / sigma,
        sigma / crb
    );
    for r in &runs {
        assert!(r.fixes > 400, "{} fixes", r.fixes);
        assert_eq!(r.not_ok, 0, "every fix OK");
        assert!(
            r.rms <= 0.5 * r.best_window,
            "filter/window {}",
            r.rms / r.best_window
        );
        // The filter's own sigma is the bound (its model is the data's).
        assert!(
            (0.95..=1.05).contains(&(r.sigma / r.crb)),
            "sigma/CRB {}",
            r.sigma / r.crb
        );
    }
    assert!(
        rms <= 1.25 * crb && rms >= 0.8 * crb,
        "RMS/CRB {}",
        rms / crb
    );
    assert!(
        (0.8..=1.25).contains(&(rms / sigma)),
        "RMS/sigma {}",
        rms / sigma
    );
}

/// Dense data: Parkes with every pulse (about 1300 arrivals/s), 1 µs,
/// 600 s, fixes every 5 s; the earth-site filter (started from an error
/// drawn from its prior, as above) against the window solver (20 s,
/// degree 2, centred: the accuracy table's) on the same pulses, six seeds
/// pooled; for the first, the filter's σ against the independent CRB.
#[test]
fn on_every_pulse_at_parkes_the_earth_site_filter_beats_the_window() {
    let (mut f2, mut s2, mut w2, mut n) = (0.0, 0.0, 0.0, 0.0);
    for seed in 1..=6 {
        let sim = Scenario::parkes()
            .every_pulse()
            .duration_s(600.0)
            .seed(seed)
            .build()
            .unwrap();
        let f = earth_site_filter(&sim, seed);
        let fx = common::sim::solve(&sim, Method::Filter(f), 5.0).0;
        let w = common::sim::solve(
            &sim,
            Method::Window {
                width_s: 20.0,
                degree: 2,
                alignment: Alignment::Centred,
            },
            5.0,
        )
        .0;
        let (rms, sigma) = score(&sim, &fx);
        let (wr, ws) = score(&sim, &w);
        if seed == 1 {
            let crb = crb_rms(&sim, &fx);
            eprintln!("seed 1, every pulse: filter sigma {sigma:.1} m, CRB {crb:.1} m");
            assert!(
                (0.95..=1.05).contains(&(sigma / crb)),
                "sigma/CRB {}",
                sigma / crb
            );
        }
        eprintln!(
            "seed {seed}, every pulse, {} arrivals: window {} fixes RMS {wr:.0} m sigma {ws:.0} m; filter {} fixes RMS {rms:.0} m sigma {sigma:.0} m (RMS/sigma {:.3}, filter/window {:.3})",
            sim.arrivals.len(),
            w.len(),
            fx.len(),
            rms / sigma,
            rms / wr
        );
        assert!(fx.len() >= 55 && w.len() >= 55, "{} {}", fx.len(), w.len());
        f2 += rms * rms;
        s2 += sigma * sigma;
        w2 += wr * wr;
        n += 1.0;
    }
    let (rms, sigma, wr) = ((f2 / n).sqrt(), (s2 / n).sqrt(), (w2 / n).sqrt());
    eprintln!(
        "seeds 1-6 pooled: filter RMS {rms:.0} m, sigma {sigma:.0} m (RMS/sigma {:.3}); window RMS {wr:.0} m; filter/window {:.3}",
        rms / sigma,
        rms / wr
    );
    assert!(rms <= wr / 3.0, "filter/window {}", rms / wr);
    assert!(
        (0.8..=1.25).contains(&(rms / sigma)),
        "RMS/sigma {}",
        rms / sigma
    );
}

/// Without a prior on the receiver: the filter starts from the first OK
/// fix of a trailing window solver (600 s, degree 2) on the same arrivals,
/// the site from the observatory's surveyed position (σ 1 km), as a user
/// at a real observatory would run it (`filter.initial.from: window_fix`).
#[test]
fn the_earth_site_filter_can_start_from_the_first_window_fix() {
    let sim = simulate(86_400.0, 5);
    let mut f = earth_site_filter(&sim, 5);
    f.initial_from = InitialFrom::WindowFix;
    // A window of an hour fails its chi-square test (the rotating site is
    // no parabola over it: the "long windows fail"); 600 s fits.
    f.window_start = WindowStart {
        width_s: 600.0,
        degree: 2,
    };
    f.initial.site_m = Observatory::parkes().ecef_m().into();
    let fx = run(&sim, Method::Filter(f));
    let (rms, sigma) = score(&sim, &fx);
    let late: Vec<Fix> = fx
        .iter()
        .filter(|f| f.epoch.seconds_f64() >= 43_200.0)
        .cloned()
        .collect();
    let (late_rms, late_sigma) = score(&sim, &late);
    let not_ok = fx
        .iter()
        .filter(|f| !matches!(f.status, FixStatus::Ok))
        .count();
    eprintln!(
        "from the first window fix (at {:.0} s): {} fixes ({not_ok} not OK), RMS {rms:.0} m, sigma {sigma:.0} m (RMS/sigma {:.3}); from 12 h: RMS {late_rms:.0} m, sigma {late_sigma:.0} m",
        fx[0].epoch.seconds_f64(),
        fx.len(),
        rms / sigma
    );
    // One seed, errors correlated along the run: loose two-sided bands.
    assert!(fx.len() >= 140, "{} fixes", fx.len());
    assert_eq!(not_ok, 0);
    assert!(
        (0.7..=1.4).contains(&(rms / sigma)),
        "RMS/sigma {}",
        rms / sigma
    );
    assert!(
        (0.5..=1.5).contains(&(late_rms / late_sigma)),
        "from 12 h RMS/sigma {}",
        late_rms / late_sigma
    );
    assert!(late_sigma < 1.5e3, "from 12 h sigma {late_sigma} m");
}

/// Every pulse's bound from 10-s samples, weighted 10 s / T (the cheap
/// bound for runs of 3e8 pulses), against the bound from the pulses
/// themselves: 600 s of Parkes, at every 10 s from 300 s on (in the first
/// minutes a sample, all at one instant, lacks the lever arm its 10 s of
/// pulses give the velocity: 8 % off at 10–590 s).
#[test]
fn the_binned_bound_is_the_every_pulse_bound() {
    let dense = Scenario::parkes()
        .every_pulse()
        .duration_s(600.0)
        .seed(1)
        .build()
        .unwrap();
    let sampled = simulate(600.0, 1);
    let epochs: Vec<ClockTime> = (30..=59)
        .map(|k| ClockTime::from_seconds_f64(10.0 * k as f64).unwrap())
        .collect();
    let exact = crb_rms_at(&dense, &epochs, |_| 1.0);
    let binned = crb_rms_at(&sampled, &epochs, |period| 10.0 / period);
    eprintln!(
        "600 s every pulse: CRB {exact:.2} m from the pulses, {binned:.2} m from 10-s samples"
    );
    assert!((binned / exact - 1.0).abs() < 0.01, "{binned} vs {exact}");
}

/// The bound of the three-day every-pulse run (`examples/
/// earth_site_every_pulse.rs`: fixes every 600 s), which the issue compares
/// its RMS with when it is above 24 m.
#[test]
fn the_three_day_every_pulse_bound() {
    let sampled = simulate(3.0 * 86_400.0, 1);
    let epochs: Vec<ClockTime> = (1..=431)
        .map(|k| ClockTime::from_seconds_f64(600.0 * k as f64).unwrap())
        .collect();
    let crb = crb_rms_at(&sampled, &epochs, |period| 10.0 / period);
    eprintln!(
        "3 days every pulse, fixes every 600 s: RMS CRB {crb:.2} m (1.25 x: {:.2} m)",
        1.25 * crb
    );
    assert!((20.0..40.0).contains(&crb), "{crb}");
}
