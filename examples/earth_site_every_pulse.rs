//! The paper's Earth case with every pulse (issue 13; a long run, not part
//! of CI): Parkes, the paper's four pulsars, 1 µs, every pulse for three
//! days (about 3.4e8 arrivals), simulated as a stream and fed straight to
//! the `earth-site` filter, never held in memory or written to disk. The
//! filter starts from the truth moved by an error drawn from its prior
//! (σ 5 km, 50 m/s, 10 µs on the receiver, 1 km on the site), as
//! `tests/filter_earth_site.rs` does on shorter runs, where its σ is
//! checked against an independent Cramér–Rao bound.
//!
//! `cargo run --release --example earth_site_every_pulse -- [--duration-s
//! 259200] [--seed 1] [--fix-interval-s 600]`

use std::time::Instant;

use clap::Parser;
use nalgebra::Vector3;
use pulsar_nav::engine::{Method, NavConfig, OriginMode};
use pulsar_nav::filter::{FilterConfig, ProcessModel, ProcessNoise};
use pulsar_nav::pipeline::{ArrivalIn, Output, Pipeline, PipelineConfig};
use pulsar_nav::sim::observatory::Observatory;
use pulsar_nav::sim::scenario::Scenario;
use pulsar_nav::time::ClockTime;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

#[derive(Debug, Parser)]
struct Args {
    /// Run length, s of coordinate time.
    #[arg(long, default_value_t = 3.0 * 86_400.0)]
    duration_s: f64,
    /// Seed of the simulation and of the initial error.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Fix interval, s.
    #[arg(long, default_value_t = 600.0)]
    fix_interval_s: f64,
    /// Print every fix (clock, error, sigma, status).
    #[arg(long)]
    each_fix: bool,
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args = Args::parse();
    let scenario = Scenario::parkes()
        .every_pulse()
        .duration_s(args.duration_s)
        .seed(args.seed);
    let started = Instant::now();
    let result = scenario.stream_with(|run| -> Result<(), Box<dyn std::error::Error>> {
        let t0 = run.truth.at_clock(ClockTime::ZERO)?;
        let mut rng = ChaCha8Rng::seed_from_u64(1000 + args.seed);
        let mut draw = |sigma: f64| -> Vector3<f64> {
            Vector3::from_fn(|_, _| {
                let z: f64 = StandardNormal.sample(&mut rng);
                sigma * z
            })
        };
        let mut f = FilterConfig {
            process_model: ProcessModel::EarthSite,
            step_s: 60.0,
            noise: ProcessNoise::perfect_clock(1e-18),
            ..FilterConfig::default()
        };
        // ~780 000 arrivals per 600-s fix: a per-arrival false-alarm rate
        // of 1e-9 leaves about one false rejection in a thousand fixes.
        f.nis.alpha = 1e-9;
        f.initial.clock_s = 0.0;
        f.initial.time_s = t0.t_s.to_f64() + draw(1e-5).x;
        f.initial.position_m = (t0.event.pos_m + draw(5e3)).into();
        f.initial.velocity_mps = (t0.vel_m_s + draw(50.0)).into();
        f.initial.site_m = (Observatory::parkes().ecef_m() + draw(1e3)).into();
        f.initial.sigma_time_s = 1e-5;
        f.initial.sigma_position_m = 5e3;
        f.initial.sigma_velocity_mps = 50.0;
        f.initial.sigma_site_m = 1e3;
        f.initial.sigma_clock_rate = 1e-10;
        let nav = NavConfig {
            method: Method::Filter(f),
            fix_interval_s: args.fix_interval_s,
            origin: OriginMode::Absolute,
            ..NavConfig::default()
        };
        let mut pipe = Pipeline::new(PipelineConfig::with_sources(
            nav,
            run.frame.sources().to_vec(),
        ))?;
        let names: Vec<String> = run.frame.sources().iter().map(|s| s.name.clone()).collect();
        let (mut n, mut refused) = (0u64, 0u64);
        let mut score = Score {
            each_fix: args.each_fix,
            ..Score::default()
        };
        let mut out = Vec::new();
        let truth = run.truth.clone();
        while let Some(a) = run.next_arrival() {
            let a = a?;
            let pushed = pipe.push(
                ArrivalIn {
                    source: &names[a.source.0],
                    clock: a.clock,
                    pulse: a.pulse,
                    sigma_s: a.sigma_s,
                },
                &mut out,
            );
            refused += u64::from(pushed.is_err());
            n += 1;
            score.take(&truth, &mut out)?;
            if n % 10_000_000 == 0 {
                eprintln!(
                    "{:.0} s: {n} arrivals ({:.2} M/s), {} fixes; last at {:.0} s: error {:.1} m, sigma {:.1} m",
                    started.elapsed().as_secs_f64(),
                    n as f64 / started.elapsed().as_secs_f64() / 1e6,
                    score.fixes,
                    score.last.0,
                    score.last.1,
                    score.last.2
                );
            }
        }
        pipe.finish(&mut out);
        score.take(&truth, &mut out)?;
        let Score {
            fixes,
            not_ok,
            e2,
            s2,
            last,
            ..
        } = score;
        let k = fixes.max(1) as f64;
        println!(
            "earth-site filter, Parkes every pulse, {:.0} s, seed {}: {n} arrivals ({refused} refused), {fixes} fixes ({not_ok} not OK), RMS 3-D error {:.1} m, RMS 3-D sigma {:.1} m (RMS/sigma {:.3}); last fix at {:.0} s: error {:.1} m, sigma {:.1} m; {:.0} s wall",
            args.duration_s,
            args.seed,
            (e2 / k).sqrt(),
            (s2 / k).sqrt(),
            (e2 / s2).sqrt(),
            last.0,
            last.1,
            last.2,
            started.elapsed().as_secs_f64()
        );
        Ok(())
    })?;
    result
}

/// The fixes' errors against the truth, as they come.
#[derive(Default)]
struct Score {
    fixes: usize,
    not_ok: usize,
    e2: f64,
    s2: f64,
    /// The latest fix: clock reading, 3-D error, 3-D sigma.
    last: (f64, f64, f64),
    each_fix: bool,
}

impl Score {
    fn take(
        &mut self,
        truth: &pulsar_nav::sim::truth::Truth,
        out: &mut Vec<Output>,
    ) -> Result<(), Box<dyn std::error::Error>> {
        for o in out.drain(..) {
            if let Output::Fix(fx) = o {
                let e = (fx.event.pos_m - truth.at_clock(fx.epoch)?.event.pos_m).norm_squared();
                let s = fx.covariance.fixed_view::<3, 3>(1, 1).trace();
                self.e2 += e;
                self.s2 += s;
                self.fixes += 1;
                self.not_ok += usize::from(!matches!(fx.status, pulsar_nav::solver::FixStatus::Ok));
                self.last = (fx.epoch.seconds_f64(), e.sqrt(), s.sqrt());
                if self.each_fix {
                    eprintln!(
                        "fix at {:.0} s: error {:.2} m, sigma {:.2} m, {}",
                        self.last.0,
                        self.last.1,
                        self.last.2,
                        fx.status.label()
                    );
                }
            }
        }
        Ok(())
    }
}
