//! `pulsar-nav demo`: the paper's three figures, end to end, in memory,
//! with our numbers beside the paper's.
//!
//! * Fig. 1–2: the user at rest, its four pulsars, 1 ns noise, every pulse,
//!   fixes by the paper's octet: the reconstructed world-line in two
//!   dimensions plus time, and x, y, z, Δt against the reception sequence.
//! * Fig. 3: the Parkes observatory over three days, one pulse per pulsar
//!   every 10 s, 1 µs noise, pulses that carry the Sun's Shapiro delay
//!   (simulated as `simulate --gravity sun`), solved with the delay the data
//!   declare; the true path is drawn over the reconstructed one.
//! * §3.2's "continuous set of data": Parkes, every pulse, 300 s.
//!
//! The scenario functions are public so that `tests/demo.rs` checks the
//! same numbers (two-sided, against the formal σ and the independent
//! Cramér–Rao bound of [`crate::crb`]).

use std::path::{Path, PathBuf};

use clap::Args;
use indicatif::{ProgressBar, ProgressStyle};
use nalgebra::{Vector3, Vector4};

use crate::cli::simulate::SIM_TIME_ORIGIN_MJD;
use crate::crb::{rms_position, window_crb, CrbSpec, MotionModel, Origin, WindowPulses};
use crate::dd::Dd;
use crate::engine::{Method, NavConfig, OriginMode};
use crate::evaluate::{compare, summarize, ErrorStats, FixError};
use crate::gravity::{Propagation, PropagationModel, ReceiverSite};
use crate::params::propagation::embedded;
use crate::pipeline::{fixes, Pipeline, PipelineConfig};
use crate::plot::{panels_chart, worldline_3d, xy_chart, Panel, Series};
use crate::sim::scenario::{Scenario, Simulation};
use crate::solver::{Alignment, Fix};
use crate::source::C_M_PER_S;
use crate::time::ClockTime;
use crate::timescale::Tdb;

/// Options of `demo`.
#[derive(Debug, Args)]
pub struct DemoArgs {
    /// Where the plots go.
    #[arg(long, default_value = "out")]
    pub out: PathBuf,
    /// Seed of the simulated noise.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
}

/// Length of the rest run (Fig. 1–2), s.
pub const REST_DURATION_S: f64 = 60.0;
/// Length of the Parkes run (Fig. 3): the paper's "about three days", s.
pub const PARKES_DURATION_S: f64 = 3.0 * 86_400.0;
/// The window solver of Fig. 3: ±300 s, degree 2 (as on the PINT TOAs).
pub const PARKES_WINDOW: Method = Method::Window {
    width_s: 600.0,
    degree: 2,
    alignment: Alignment::Centred,
};

/// One line of the results table.
pub struct Row {
    /// Which figure of the paper.
    pub figure: &'static str,
    /// Scenario label.
    pub scenario: &'static str,
    /// Solver label.
    pub method: String,
    /// Error statistics against the truth.
    pub stats: ErrorStats,
    /// RMS Cramér–Rao bound of the position over the fixes, m.
    pub crb_m: Option<f64>,
    /// What the paper says for this scenario.
    pub paper: &'static str,
}

fn bar(len: u64, msg: &str) -> ProgressBar {
    let pb = ProgressBar::new(len);
    pb.set_style(
        ProgressStyle::with_template("{msg:28} [{bar:40}] {pos}/{len} ({eta})")
            .unwrap_or_else(|_| ProgressStyle::default_bar())
            .progress_chars("=> "),
    );
    pb.set_message(msg.to_string());
    pb
}

/// The Sun's delay as `simulate --gravity sun` applies it: embedded DE421,
/// t = 0 at TDB MJD [`SIM_TIME_ORIGIN_MJD`].
pub fn sun_propagation() -> Propagation {
    Propagation::new(
        PropagationModel::Sun,
        embedded(),
        Tdb::from_mjd(SIM_TIME_ORIGIN_MJD, Dd::ZERO),
        ReceiverSite::default(),
    )
}

/// Fig. 1–2: the receiver at rest, the paper's four pulsars, 1 ns noise,
/// every pulse, `duration_s` long.
pub fn rest_simulation(
    seed: u64,
    duration_s: f64,
) -> Result<Simulation, Box<dyn std::error::Error>> {
    Ok(Scenario::rest()
        .duration_s(duration_s)
        .noise_s(1e-9)
        .seed(seed)
        .build()?)
}

/// Fig. 3: Parkes, the paper's four pulsars, one pulse each per 10 s, 1 µs
/// noise, pulses carrying the Sun's delay ([`sun_propagation`]).
pub fn parkes_simulation(
    seed: u64,
    duration_s: f64,
) -> Result<Simulation, Box<dyn std::error::Error>> {
    Ok(Scenario::parkes()
        .duration_s(duration_s)
        .every_s(10.0)
        .noise_s(1e-6)
        .gravity(sun_propagation())
        .seed(seed)
        .build()?)
}

/// Solves a simulation with one method under `propagation` and compares
/// with its truth.
pub fn solve_case(
    sim: &Simulation,
    method: Method,
    fix_interval_s: f64,
    propagation: &Propagation,
    label: &str,
) -> Result<(Vec<Fix>, Vec<FixError>), Box<dyn std::error::Error>> {
    let cfg = NavConfig {
        method,
        fix_interval_s,
        origin: OriginMode::Absolute,
        propagation: propagation.clone(),
        ..NavConfig::default()
    };
    let mut pipe = Pipeline::new(PipelineConfig::with_sources(
        cfg,
        sim.frame.sources().to_vec(),
    ))?;
    let pb = bar(sim.arrivals.len() as u64, label);
    let outputs = pipe.run(&sim.arrivals, |i| pb.set_position(i as u64));
    pb.finish_and_clear();
    let refused = pipe.counters();
    if refused.total() > 0 {
        return Err(format!("{label}: arrivals refused: {refused:?}").into());
    }
    let fixes = fixes(outputs);
    let errs = compare(&fixes, |t| {
        sim.truth.at_clock(t).ok().map(|s| (s.event, s.vel_m_s))
    });
    Ok((fixes, errs))
}

/// RMS over fixes of the window Cramér–Rao bound for the pulses each used.
pub fn rms_crb(sim: &Simulation, fixes: &[Fix], sigma_s: f64, degree: usize, al: Alignment) -> f64 {
    let n = sim.frame.len();
    let mut acc = 0.0;
    let mut k = 0;
    for f in fixes {
        let pulses: Vec<usize> = f.sources.iter().map(|s| s.pulses_in_window).collect();
        if let Ok(c) = window_crb(&sim.frame, &vec![sigma_s; n], &pulses, degree, al) {
            acc += rms_position(&c).powi(2);
            k += 1;
        }
    }
    (acc / k.max(1) as f64).sqrt()
}

/// RMS over octet fixes of the Cramér–Rao bound for the eight receptions
/// each octet uses (the paper's recipe, [`crate::solver::octet`]): the
/// reference (largest period) at r_1 = the fix epoch and its next
/// reception r_5, every other source at its first reception after r_1 and
/// its first after r_5; each source's phase linear in the clock (the
/// per-source model of degree 1). Eight readings for eight unknowns: the
/// octet is the only unbiased estimator on them, so its RMS error should
/// equal this bound. Fixes whose octet cannot be rebuilt are skipped.
pub fn octet_crb(sim: &Simulation, fixes: &[Fix]) -> Option<f64> {
    let n = sim.frame.len();
    let mut by_source: Vec<Vec<(ClockTime, f64)>> = vec![Vec::new(); n];
    for a in &sim.arrivals {
        by_source[a.source.0].push((a.clock, a.sigma_s));
    }
    for l in by_source.iter_mut() {
        l.sort_by_key(|p| p.0);
    }
    // The octet's own choice, so that the bound and the fixes agree.
    let reference = crate::solver::octet::OctetSolver::reference(&sim.frame, &vec![true; n])?;
    let first_after = |l: &[(ClockTime, f64)], t: ClockTime| {
        let i = l.partition_point(|p| p.0 <= t);
        l.get(i).copied()
    };
    let spec = CrbSpec::new(1, MotionModel::PerSourcePhase);
    let (mut acc, mut k) = (0.0, 0usize);
    for f in fixes {
        let refl = &by_source[reference];
        let i1 = refl.partition_point(|p| p.0 < f.epoch);
        let (Some(r1), Some(r5)) = (refl.get(i1).copied(), refl.get(i1 + 1).copied()) else {
            continue;
        };
        if r1.0 != f.epoch {
            continue;
        }
        let mut per_source = Vec::with_capacity(n);
        for (s, l) in by_source.iter().enumerate() {
            let pair = if s == reference {
                Some((r1, r5))
            } else {
                first_after(l, r1.0).zip(first_after(l, r5.0))
            };
            let Some((p, q)) = pair else {
                break;
            };
            per_source.push(
                [p, q]
                    .iter()
                    .map(|&(t, sigma_s)| crate::crb::PulseReading {
                        offset_s: (t - f.epoch).seconds_f64(),
                        sigma_s,
                    })
                    .collect(),
            );
        }
        if per_source.len() != n {
            continue;
        }
        let w = WindowPulses {
            epoch: f.epoch,
            per_source,
        };
        if let Ok(c) = spec.event_covariance(sim.frame.sources(), &w, Origin::Absolute) {
            acc += rms_position(&c).powi(2);
            k += 1;
        }
    }
    (k > 0).then(|| (acc / k as f64).sqrt())
}

/// RMS of each coordinate's error, (c t, x, y, z), m.
pub fn coordinate_rms(errs: &[FixError]) -> Vector4<f64> {
    let n = errs.len().max(1) as f64;
    let ss = errs.iter().fold(Vector4::zeros(), |a: Vector4<f64>, e| {
        a + e.error.component_mul(&e.error)
    });
    (ss / n).map(f64::sqrt)
}

/// Everything the rest figures (1–2) show.
pub struct RestFigure {
    /// The simulation.
    pub sim: Simulation,
    /// The octet fixes.
    pub fixes: Vec<Fix>,
    /// Their errors.
    pub errs: Vec<FixError>,
    /// RMS Cramér–Rao bound of the octets, m.
    pub crb_m: Option<f64>,
    /// The window fit (10 s, degree 1) on the same pulses, for the table.
    pub window: (Vec<Fix>, Vec<FixError>),
}

/// Simulates and solves Fig. 1–2.
pub fn rest_figure(seed: u64, duration_s: f64) -> Result<RestFigure, Box<dyn std::error::Error>> {
    let sim = rest_simulation(seed, duration_s)?;
    let flat = Propagation::flat();
    let (fixes, errs) = solve_case(&sim, Method::Octet, 0.25, &flat, "rest: octet")?;
    let crb_m = octet_crb(&sim, &fixes);
    let win_m = Method::Window {
        width_s: 10.0,
        degree: 1,
        alignment: Alignment::Centred,
    };
    let window = solve_case(&sim, win_m, 1.0, &flat, "rest: window 10 s")?;
    Ok(RestFigure {
        sim,
        fixes,
        errs,
        crb_m,
        window,
    })
}

/// Everything Fig. 3 shows.
pub struct ParkesFigure {
    /// The simulation (with the Sun's delay).
    pub sim: Simulation,
    /// The paper's octet, delay applied.
    pub octet: (Vec<Fix>, Vec<FixError>),
    /// The window solver, delay applied (the declared model).
    pub window: (Vec<Fix>, Vec<FixError>),
    /// The window solver with the delay ignored (flat), for contrast.
    pub window_flat: (Vec<Fix>, Vec<FixError>),
}

/// Simulates and solves Fig. 3 over `duration_s`.
pub fn parkes_figure(
    seed: u64,
    duration_s: f64,
) -> Result<ParkesFigure, Box<dyn std::error::Error>> {
    let sim = parkes_simulation(seed, duration_s)?;
    // Solved with the model the data declare (the simulation's).
    let declared = sim.gravity.clone();
    let octet = solve_case(&sim, Method::Octet, 10.0, &declared, "Parkes 3 d: octet")?;
    let window = solve_case(&sim, PARKES_WINDOW, 300.0, &declared, "Parkes 3 d: window")?;
    let window_flat = solve_case(
        &sim,
        PARKES_WINDOW,
        300.0,
        &Propagation::flat(),
        "Parkes 3 d: window, flat",
    )?;
    Ok(ParkesFigure {
        sim,
        octet,
        window,
        window_flat,
    })
}

/// Runs the demo.
pub fn run(args: &DemoArgs) -> Result<(), Box<dyn std::error::Error>> {
    std::fs::create_dir_all(&args.out)
        .map_err(|e| format!("cannot create {}: {e}", args.out.display()))?;
    let mut rows = Vec::new();

    // Fig. 1-2.
    let rest = rest_figure(args.seed, REST_DURATION_S)?;
    let dops = rest.sim.frame.dops(&[true; 4])?;
    rows.push(Row {
        figure: "1-2",
        scenario: "rest, 1 ns, every pulse, 60 s",
        method: "octet (paper)".into(),
        stats: summarize(&rest.errs),
        crb_m: rest.crb_m,
        paper: "RMS < 0.40 m",
    });
    rows.push(Row {
        figure: "(1-2)",
        scenario: "rest, 1 ns, every pulse, 60 s",
        method: "window 10 s, deg 1".into(),
        stats: summarize(&rest.window.1),
        crb_m: Some(rms_crb(
            &rest.sim,
            &rest.window.0,
            1e-9,
            1,
            Alignment::Centred,
        )),
        paper: "RMS < 0.40 m",
    });
    plot_rest(&args.out, &rest)?;

    // Fig. 3.
    let parkes = parkes_figure(args.seed, PARKES_DURATION_S)?;
    rows.push(Row {
        figure: "3",
        scenario: "Parkes, 3 d, 10 s, 1 µs, sun",
        method: "octet (paper)".into(),
        stats: summarize(&parkes.octet.1),
        crb_m: octet_crb(&parkes.sim, &parkes.octet.0),
        paper: "\"correct result with a poor accuracy\"",
    });
    rows.push(Row {
        figure: "3",
        scenario: "Parkes, 3 d, 10 s, 1 µs, sun",
        method: "window 600 s, deg 2".into(),
        stats: summarize(&parkes.window.1),
        crb_m: Some(rms_crb(
            &parkes.sim,
            &parkes.window.0,
            1e-6,
            2,
            Alignment::Centred,
        )),
        paper: "curves indistinguishable at the scale",
    });
    rows.push(Row {
        figure: "(3)",
        scenario: "Parkes, 3 d, 10 s, 1 µs, sun",
        method: "window, delay ignored".into(),
        stats: summarize(&parkes.window_flat.1),
        crb_m: None,
        paper: "(the paper ignores it)",
    });
    plot_parkes(&args.out, &parkes)?;

    // Section 3.2: "a continuous set of data".
    let continuous = Scenario::parkes()
        .duration_s(300.0)
        .every_pulse()
        .noise_s(1e-6)
        .seed(args.seed)
        .build()?;
    let cwin = Method::Window {
        width_s: 60.0,
        degree: 2,
        alignment: Alignment::Centred,
    };
    let flat = Propagation::flat();
    let (cfix, cerr) = solve_case(&continuous, cwin, 5.0, &flat, "Parkes: every pulse")?;
    rows.push(Row {
        figure: "§3.2",
        scenario: "Parkes, every pulse, 300 s",
        method: "window 60 s, deg 2".into(),
        stats: summarize(&cerr),
        crb_m: Some(rms_crb(&continuous, &cfix, 1e-6, 2, Alignment::Centred)),
        paper: "\"a few hundred metres\"",
    });

    print_table(&rows);
    let c = coordinate_rms(&rest.errs);
    println!(
        "\nFig. 2 per coordinate (octet, rest): RMS x {}, y {}, z {}, Δt {:.1} ns",
        fmt_m(c[1]),
        fmt_m(c[2]),
        fmt_m(c[3]),
        c[0] / C_M_PER_S * 1e9
    );
    println!(
        "\nnote: the paper's four pulsars have GDOP {:.1} (PDOP {:.1}): their directions lie near \
         one great circle, so one octet fix with 1 ns timing is off by ~40-60 m (PDOP x c x 1 ns \
         = {:.0} m), not \"< 0.40 m\"; our octet's error matches its Cramér–Rao bound. Only fits \
         over many pulses (the window solver) get lower.",
        dops.gdop,
        dops.pdop,
        dops.pdop * C_M_PER_S * 1e-9
    );
    println!("plots:");
    for f in PLOTS {
        println!("  {}", args.out.join(f).display());
    }
    Ok(())
}

/// The files `demo` writes into `--out`.
pub const PLOTS: [&str; 4] = [
    "fig1_rest_worldline.svg",
    "fig2_rest_coordinates.svg",
    "fig3_parkes_trajectory.svg",
    "fig3_parkes_error.svg",
];

fn plot_rest(out: &Path, rest: &RestFigure) -> Result<(), Box<dyn std::error::Error>> {
    let t0 = rest
        .sim
        .arrivals
        .first()
        .map_or(0.0, |a| a.clock.seconds_f64());
    // The truth is the origin at rest: the fix itself is the error.
    let pts: Vec<(f64, f64, f64)> = rest
        .fixes
        .iter()
        .map(|f| (f.event.pos_m.x, f.event.pos_m.y, f.epoch.seconds_f64() - t0))
        .collect();
    let t_end = pts.last().map_or(1.0, |p| p.2);
    let truth: Vec<(f64, f64, f64)> = (0..=20)
        .map(|i| {
            let t = pts.first().map_or(0.0, |p| p.2);
            (0.0, 0.0, t + (t_end - t) * i as f64 / 20.0)
        })
        .collect();
    worldline_3d(
        &out.join(PLOTS[0]),
        "Fig. 1: user at rest, 1 ns, octet fixes",
        ["x [m]", "y [m]", "t [s]"],
        &truth,
        &pts,
    )?;
    let seq = |k: usize, scale: f64| -> Vec<(f64, f64)> {
        rest.errs
            .iter()
            .enumerate()
            .map(|(i, e)| (i as f64, e.error[k] * scale))
            .collect()
    };
    let sig = |k: usize, scale: f64, sign: f64| -> Vec<(f64, f64)> {
        rest.errs
            .iter()
            .enumerate()
            .map(|(i, e)| (i as f64, sign * e.sigma[k] * scale))
            .collect()
    };
    let ns = 1e9 / C_M_PER_S;
    let panel = |label: &'static str, k: usize, scale: f64| Panel {
        y_label: label,
        series: vec![
            Series {
                label: "octet (paper's recipe)",
                points: seq(k, scale),
                dots: true,
            },
            Series {
                label: "+1σ (own covariance)",
                points: sig(k, scale, 1.0),
                dots: false,
            },
            Series {
                label: "−1σ",
                points: sig(k, scale, -1.0),
                dots: false,
            },
        ],
    };
    panels_chart(
        &out.join(PLOTS[1]),
        "Fig. 2: user at rest, 1 ns: each coordinate of the octet fixes (truth: 0)",
        "reception sequence (fix number)",
        &[
            panel("x [m]", 1, 1.0),
            panel("y [m]", 2, 1.0),
            panel("z [m]", 3, 1.0),
            panel("Δt [ns]", 0, ns),
        ],
    )?;
    Ok(())
}

fn plot_parkes(out: &Path, p: &ParkesFigure) -> Result<(), Box<dyn std::error::Error>> {
    let sim = &p.sim;
    let start = sim.arrivals.first().map(|a| a.clock).unwrap_or_default();
    let end = sim.arrivals.last().map(|a| a.clock).unwrap_or_default();
    let Ok(first) = sim.truth.at_clock(start) else {
        return Ok(());
    };
    let origin = first.event.pos_m;
    let mkm = |v: Vector3<f64>| ((v.x - origin.x) / 1e9, (v.y - origin.y) / 1e9);
    let n = 400;
    let truth: Vec<(f64, f64)> = (0..=n)
        .filter_map(|i| {
            let t = ClockTime::from_attos(start.attos() + (end.attos() - start.attos()) * i / n);
            sim.truth.at_clock(t).ok().map(|s| mkm(s.event.pos_m))
        })
        .collect();
    xy_chart(
        &out.join(PLOTS[2]),
        "Fig. 3: Parkes over three days (ICRS x-y from the start), Sun's delay applied",
        "x [10^6 km]",
        "y [10^6 km]",
        &[
            Series {
                label: "octet fixes (paper's recipe; every 10th)",
                points: p
                    .octet
                    .0
                    .iter()
                    .step_by(10)
                    .map(|f| mkm(f.event.pos_m))
                    .collect(),
                dots: true,
            },
            Series {
                label: "window 600 s fixes",
                points: p.window.0.iter().map(|f| mkm(f.event.pos_m)).collect(),
                dots: true,
            },
            Series {
                label: "true path (drawn over the fixes)",
                points: truth,
                dots: false,
            },
        ],
    )?;
    let t0 = start.seconds_f64();
    let hours = |errs: &[FixError], k: usize| -> Vec<(f64, f64)> {
        errs.iter()
            .map(|e| ((e.epoch.seconds_f64() - t0) / 3600.0, e.error[k] / 1e3))
            .collect()
    };
    let sigma = |errs: &[FixError], k: usize, sign: f64| -> Vec<(f64, f64)> {
        errs.iter()
            .map(|e| {
                (
                    (e.epoch.seconds_f64() - t0) / 3600.0,
                    sign * e.sigma[k] / 1e3,
                )
            })
            .collect()
    };
    let panel = |label: &'static str, k: usize| Panel {
        y_label: label,
        series: vec![
            Series {
                label: "window 600 s, Sun's delay applied",
                points: hours(&p.window.1, k),
                dots: true,
            },
            Series {
                label: "window 600 s, delay ignored (flat)",
                points: hours(&p.window_flat.1, k),
                dots: true,
            },
            Series {
                label: "+1σ (own covariance)",
                points: sigma(&p.window.1, k, 1.0),
                dots: false,
            },
            Series {
                label: "−1σ",
                points: sigma(&p.window.1, k, -1.0),
                dots: false,
            },
        ],
    };
    panels_chart(
        &out.join(PLOTS[3]),
        "Fig. 3: Parkes, 1 µs every 10 s: fix minus truth",
        "hours since the start",
        &[
            panel("Δx [km]", 1),
            panel("Δy [km]", 2),
            panel("Δz [km]", 3),
        ],
    )?;
    Ok(())
}

fn fmt_m(x: f64) -> String {
    if !x.is_finite() {
        "-".to_string()
    } else if x >= 1000.0 {
        format!("{:.1} km", x / 1000.0)
    } else if x >= 1.0 {
        format!("{x:.2} m")
    } else {
        format!("{:.1} mm", x * 1000.0)
    }
}

/// Prints the results table.
pub fn print_table(rows: &[Row]) {
    println!(
        "\n{:<6} {:<30} {:<22} {:>6} {:>11} {:>11} {:>11} {:>6} {:>11}  paper",
        "fig", "scenario", "method", "fixes", "RMS 3-D", "formal σ", "CRB", "RMS/σ", "bias"
    );
    for r in rows {
        println!(
            "{:<6} {:<30} {:<22} {:>6} {:>11} {:>11} {:>11} {:>6.2} {:>11}  {}",
            r.figure,
            r.scenario,
            r.method,
            r.stats.n,
            fmt_m(r.stats.rms_3d_m),
            fmt_m(r.stats.rms_sigma_3d_m),
            r.crb_m.map_or("-".to_string(), fmt_m),
            r.stats.rms_3d_m / r.stats.rms_sigma_3d_m,
            fmt_m(r.stats.bias_m),
            r.paper
        );
    }
}
