//! `pulsar-nav demo`: the paper's two scenarios, end to end, in memory.

use std::path::{Path, PathBuf};

use clap::Args;
use indicatif::{ProgressBar, ProgressStyle};

use crate::crb::{rms_position, window_crb};
use crate::engine::{Method, NavConfig, OriginMode};
use crate::evaluate::{compare, summarize, ErrorStats, FixError};
use crate::pipeline::{fixes, Pipeline, PipelineConfig};
use crate::plot::{xy_chart, Series};
use crate::sim::scenario::{Scenario, Simulation};
use crate::solver::{Alignment, Fix};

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

/// One line of the results table.
pub struct Row {
    /// Scenario label.
    pub scenario: &'static str,
    /// Solver label.
    pub method: String,
    /// Error statistics against the truth.
    pub stats: ErrorStats,
    /// RMS Cramér–Rao bound of the position over the fixes, m (window only).
    pub crb_m: Option<f64>,
    /// GDOP of the sources.
    pub gdop: f64,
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

/// Solves a simulation with one method and compares with its truth.
pub fn solve_case(
    sim: &Simulation,
    method: Method,
    fix_interval_s: f64,
    label: &str,
) -> Result<(Vec<Fix>, Vec<FixError>), Box<dyn std::error::Error>> {
    let cfg = NavConfig {
        method,
        fix_interval_s,
        origin: OriginMode::Absolute,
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

fn error_series(label: &'static str, errs: &[FixError], t0: f64) -> Series<'static> {
    Series {
        label,
        points: errs
            .iter()
            .map(|e| {
                let p = nalgebra::Vector3::new(e.error[1], e.error[2], e.error[3]);
                (e.epoch.seconds_f64() - t0, p.norm())
            })
            .collect(),
        dots: true,
    }
}

fn sigma_series(label: &'static str, errs: &[FixError], t0: f64) -> Series<'static> {
    Series {
        label,
        points: errs
            .iter()
            .map(|e| {
                let s = nalgebra::Vector3::new(e.sigma[1], e.sigma[2], e.sigma[3]);
                (e.epoch.seconds_f64() - t0, s.norm())
            })
            .collect(),
        dots: false,
    }
}

/// Runs the demo.
pub fn run(args: &DemoArgs) -> Result<(), Box<dyn std::error::Error>> {
    std::fs::create_dir_all(&args.out)
        .map_err(|e| format!("cannot create {}: {e}", args.out.display()))?;
    let mut rows = Vec::new();

    // 1. Receiver at rest, paper quartet, 1 ns, every pulse.
    let pb = bar(1, "simulating rest (1 ns)");
    let rest = Scenario::rest()
        .duration_s(60.0)
        .noise_s(1e-9)
        .seed(args.seed)
        .build()?;
    pb.finish_and_clear();
    let gdop = rest.frame.dops(&[true; 4])?.gdop;
    let (_, oct_e) = solve_case(&rest, Method::Octet, 0.25, "rest: octet")?;
    let (_, grid_e) = solve_case(&rest, Method::OctetGrid, 0.25, "rest: octet-grid")?;
    let win_m = Method::Window {
        width_s: 10.0,
        degree: 1,
        alignment: Alignment::Centred,
    };
    let (win, win_e) = solve_case(&rest, win_m, 1.0, "rest: window 10 s")?;
    rows.push(Row {
        scenario: "rest, 1 ns",
        method: "octet (paper)".into(),
        stats: summarize(&oct_e),
        crb_m: None,
        gdop,
        paper: "< 0.40 m",
    });
    rows.push(Row {
        scenario: "rest, 1 ns",
        method: "octet-grid".into(),
        stats: summarize(&grid_e),
        crb_m: None,
        gdop,
        paper: "< 0.40 m",
    });
    rows.push(Row {
        scenario: "rest, 1 ns",
        method: "window 10 s, deg 1".into(),
        stats: summarize(&win_e),
        crb_m: Some(rms_crb(&rest, &win, 1e-9, 1, Alignment::Centred)),
        gdop,
        paper: "< 0.40 m",
    });
    let t0 = rest.arrivals.first().map_or(0.0, |a| a.clock.seconds_f64());
    xy_chart(
        &args.out.join("rest_error.svg"),
        "Receiver at rest, paper quartet, 1 ns: 3-D position error",
        "receiver clock [s]",
        "|error| [m]",
        &[
            error_series("octet", &oct_e, t0),
            error_series("window 10 s", &win_e, t0),
            sigma_series("window 1-sigma (own covariance)", &win_e, t0),
        ],
    )?;

    // 2. Parkes, paper quartet, 1 µs, continuous pulses.
    let pb = bar(1, "simulating Parkes (1 µs)");
    let parkes = Scenario::parkes()
        .duration_s(300.0)
        .every_pulse()
        .noise_s(1e-6)
        .seed(args.seed)
        .build()?;
    pb.finish_and_clear();
    let (_, poct_e) = solve_case(&parkes, Method::Octet, 1.0, "Parkes: octet")?;
    let (_, pgrid_e) = solve_case(&parkes, Method::OctetGrid, 1.0, "Parkes: octet-grid")?;
    let pwin_m = Method::Window {
        width_s: 60.0,
        degree: 2,
        alignment: Alignment::Centred,
    };
    let (pwin, pwin_e) = solve_case(&parkes, pwin_m, 5.0, "Parkes: window 60 s")?;
    rows.push(Row {
        scenario: "Parkes, 1 µs, every pulse",
        method: "octet (paper)".into(),
        stats: summarize(&poct_e),
        crb_m: None,
        gdop,
        paper: "a few hundred m",
    });
    rows.push(Row {
        scenario: "Parkes, 1 µs, every pulse",
        method: "octet-grid".into(),
        stats: summarize(&pgrid_e),
        crb_m: None,
        gdop,
        paper: "a few hundred m",
    });
    rows.push(Row {
        scenario: "Parkes, 1 µs, every pulse",
        method: "window 60 s, deg 2".into(),
        stats: summarize(&pwin_e),
        crb_m: Some(rms_crb(&parkes, &pwin, 1e-6, 2, Alignment::Centred)),
        gdop,
        paper: "a few hundred m",
    });
    plot_parkes(&args.out, &parkes, &pwin, &pwin_e)?;

    print_table(&rows);
    println!(
        "\nplots: {}, {}, {}",
        args.out.join("rest_error.svg").display(),
        args.out.join("parkes_trajectory.svg").display(),
        args.out.join("parkes_error.svg").display()
    );
    println!(
        "note: the paper's quartet has GDOP {gdop:.0}: its four directions lie near one great \
         circle, so a single octet fix with 1 ns timing is off by ~40-60 m, not < 0.40 m. Only fits \
         over many pulses (the window solver) get lower, down to the Cramér–Rao bound."
    );
    Ok(())
}

fn plot_parkes(
    out: &Path,
    sim: &Simulation,
    fixes: &[Fix],
    errs: &[FixError],
) -> Result<(), Box<dyn std::error::Error>> {
    let Some(first) = fixes.first() else {
        return Ok(());
    };
    let origin = first.event.pos_m;
    let km = |v: nalgebra::Vector3<f64>| ((v.x - origin.x) / 1e3, (v.y - origin.y) / 1e3);
    let start = sim.arrivals.first().map(|a| a.clock).unwrap_or_default();
    let end = sim.arrivals.last().map(|a| a.clock).unwrap_or_default();
    let n = 200;
    let truth: Vec<(f64, f64)> = (0..=n)
        .filter_map(|i| {
            let t = crate::time::ClockTime::from_attos(
                start.attos() + (end.attos() - start.attos()) * i / n,
            );
            sim.truth.at_clock(t).ok().map(|s| km(s.event.pos_m))
        })
        .collect();
    xy_chart(
        &out.join("parkes_trajectory.svg"),
        "Parkes observatory, 300 s: ICRS x-y track relative to the first fix",
        "x [km]",
        "y [km]",
        &[
            Series {
                label: "truth",
                points: truth,
                dots: false,
            },
            Series {
                label: "window fixes",
                points: fixes.iter().map(|f| km(f.event.pos_m)).collect(),
                dots: true,
            },
        ],
    )?;
    let t0 = start.seconds_f64();
    xy_chart(
        &out.join("parkes_error.svg"),
        "Parkes, paper quartet, 1 µs every pulse: window 60 s position error",
        "receiver clock [s]",
        "|error| [m]",
        &[
            error_series("window 60 s", errs, t0),
            sigma_series("1-sigma (own covariance)", errs, t0),
        ],
    )?;
    Ok(())
}

fn fmt_m(x: f64) -> String {
    if x >= 1000.0 {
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
        "\n{:<28} {:<20} {:>6} {:>12} {:>12} {:>12} {:>7}  paper",
        "scenario", "method", "fixes", "RMS 3-D err", "RMS sigma", "CRB", "GDOP"
    );
    for r in rows {
        println!(
            "{:<28} {:<20} {:>6} {:>12} {:>12} {:>12} {:>7.1}  {}",
            r.scenario,
            r.method,
            r.stats.n,
            fmt_m(r.stats.rms_3d_m),
            fmt_m(r.stats.rms_sigma_3d_m),
            r.crb_m.map_or("-".to_string(), fmt_m),
            r.gdop,
            r.paper
        );
    }
}
