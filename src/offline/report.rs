//! A fixes bag (and its truth) → a report directory: `summary.md` with the
//! error statistics against the truth ([`crate::evaluate`]) and SVG plots of
//! the trajectory, the error with ±1σ bands, the GDOP and the per-source
//! residuals. Invalid fixes are counted but not evaluated.
//!
//! The directory is written as `DIR.partial` and renamed when complete; an
//! existing `DIR` is replaced only if it holds nothing but report files.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use nalgebra::{Vector3, Vector4};

use super::fixes::{fix_event, read_fixes_bag, read_truth, FixesBag};
use super::OfflineError;
use crate::evaluate::{summarize, ErrorStats, FixError};
use crate::msg::NavFix;
use crate::plot::{xy_chart, xy_chart_with_bands, Band, Series};

/// The files a report holds.
pub const REPORT_FILES: &[&str] = &[
    "summary.md",
    "trajectory.svg",
    "error.svg",
    "error_3d.svg",
    "gdop.svg",
    "residuals.svg",
];

/// What a report found.
#[derive(Clone, Debug, PartialEq)]
pub struct ReportSummary {
    /// Fixes in the bag.
    pub fixes: usize,
    /// Of which invalid.
    pub invalid: usize,
    /// Error statistics of the valid fixes against the truth (None without
    /// truth).
    pub stats: Option<ErrorStats>,
    /// RMS 3-D error / RMS 3-D sigma (1 for an honest covariance).
    pub error_over_sigma: Option<f64>,
    /// The report directory.
    pub dir: PathBuf,
}

/// Per-fix errors of the valid fixes against the bag's truth.
pub fn fix_errors(fb: &FixesBag) -> Result<Vec<FixError>, OfflineError> {
    let mut out = Vec::new();
    for f in fb.fixes.iter().filter(|f| f.status != NavFix::INVALID) {
        let (clock, ev) = fix_event(f)?;
        let Some((truth, vel)) = fb.truth_for(clock) else {
            continue;
        };
        let c = &f.covariance;
        out.push(FixError {
            epoch: clock,
            error: ev.minus(&truth),
            sigma: Vector4::new(
                c[0].max(0.0).sqrt(),
                c[5].max(0.0).sqrt(),
                c[10].max(0.0).sqrt(),
                c[15].max(0.0).sqrt(),
            ),
            velocity_error: Vector3::new(f.vx, f.vy, f.vz) - vel,
        });
    }
    Ok(out)
}

fn prepare_dir(dir: &Path) -> Result<PathBuf, OfflineError> {
    let io = |what| {
        let path = dir.to_path_buf();
        move |source| OfflineError::Io { path, what, source }
    };
    let mut name = dir
        .file_name()
        .ok_or_else(|| OfflineError::Input(format!("{} is not a directory name", dir.display())))?
        .to_os_string();
    name.push(".partial");
    let partial = dir.with_file_name(name);
    if partial.exists() {
        std::fs::remove_dir_all(&partial).map_err(io("cannot remove an old .partial report"))?;
    }
    std::fs::create_dir_all(&partial).map_err(io("cannot create the report directory"))?;
    Ok(partial)
}

fn replace_dir(partial: &Path, dir: &Path) -> Result<(), OfflineError> {
    let io = |what| {
        let path = dir.to_path_buf();
        move |source| OfflineError::Io { path, what, source }
    };
    if dir.exists() {
        let entries = std::fs::read_dir(dir).map_err(io("cannot list the existing report"))?;
        for e in entries {
            let e = e.map_err(io("cannot list the existing report"))?;
            let n = e.file_name().to_string_lossy().into_owned();
            if !REPORT_FILES.contains(&n.as_str()) {
                let _ = std::fs::remove_dir_all(partial);
                return Err(OfflineError::Input(format!(
                    "{} exists and holds {n}, which is not a report file; choose another -o",
                    dir.display()
                )));
            }
        }
        std::fs::remove_dir_all(dir).map_err(io("cannot replace the existing report"))?;
    }
    std::fs::rename(partial, dir).map_err(io("cannot rename the finished report"))
}

/// Writes the report for `fixes_bag` into `dir`. The truth comes from
/// `truth_bag` when given (e.g. the simulated arrivals bag), else from the
/// fixes bag's own `/truth` copy.
pub fn make_report(
    fixes_bag: &Path,
    truth_bag: Option<&Path>,
    dir: &Path,
) -> Result<ReportSummary, OfflineError> {
    let mut fb = read_fixes_bag(fixes_bag)?;
    if fb.fixes.is_empty() {
        return Err(OfflineError::Input(format!(
            "{}: no NavFix messages; report reads the output of `pulsar-nav solve`",
            fixes_bag.display()
        )));
    }
    if let Some(t) = truth_bag {
        fb.truth = read_truth(t)?;
        if fb.truth.is_empty() {
            return Err(OfflineError::Input(format!(
                "{}: no Truth messages (only simulated bags have them)",
                t.display()
            )));
        }
    }
    let errs = fix_errors(&fb)?;
    let stats = (!errs.is_empty()).then(|| summarize(&errs));
    let partial = prepare_dir(dir)?;
    let result = write_all(&fb, &errs, stats.as_ref(), fixes_bag, &partial);
    if let Err(e) = result {
        let _ = std::fs::remove_dir_all(&partial);
        return Err(e);
    }
    replace_dir(&partial, dir)?;
    let invalid = fb
        .fixes
        .iter()
        .filter(|f| f.status == NavFix::INVALID)
        .count();
    Ok(ReportSummary {
        fixes: fb.fixes.len(),
        invalid,
        error_over_sigma: stats.map(|s| s.rms_3d_m / s.rms_sigma_3d_m),
        stats,
        dir: dir.to_path_buf(),
    })
}

fn write_all(
    fb: &FixesBag,
    errs: &[FixError],
    stats: Option<&ErrorStats>,
    bag: &Path,
    dir: &Path,
) -> Result<(), OfflineError> {
    let t0 = fix_event(&fb.fixes[0])?.0;
    let rel = |c: crate::time::ClockTime| (c - t0).seconds_f64();
    std::fs::write(dir.join("summary.md"), summary_text(fb, errs, stats, bag)).map_err(
        |source| OfflineError::Io {
            path: dir.join("summary.md"),
            what: "cannot write",
            source,
        },
    )?;

    // Trajectory, x-y relative to the truth at the first fix (or to the
    // first fix without truth), km.
    let first = Vector3::new(fb.fixes[0].x, fb.fixes[0].y, fb.fixes[0].z);
    let truth0 = fb.truth_for(t0).map(|(e, _)| e.pos_m);
    let origin = truth0.unwrap_or(first);
    let title = if truth0.is_some() {
        "Trajectory: ICRS x-y relative to the truth at the first fix"
    } else {
        "Trajectory: ICRS x-y relative to the first fix"
    };
    let km = |p: Vector3<f64>| ((p.x - origin.x) / 1e3, (p.y - origin.y) / 1e3);
    let valid: Vec<&NavFix> = fb
        .fixes
        .iter()
        .filter(|f| f.status != NavFix::INVALID)
        .collect();
    let mut truth_pts = Vec::new();
    for f in &valid {
        let (c, _) = fix_event(f)?;
        if let Some((e, _)) = fb.truth_for(c) {
            truth_pts.push(km(e.pos_m));
        }
    }
    xy_chart(
        &dir.join("trajectory.svg"),
        title,
        "x [km]",
        "y [km]",
        &[
            Series {
                label: "truth (at the fix epochs)",
                points: truth_pts,
                dots: false,
            },
            Series {
                label: "fixes",
                points: valid
                    .iter()
                    .map(|f| km(Vector3::new(f.x, f.y, f.z)))
                    .collect(),
                dots: true,
            },
        ],
    )?;

    // Error per axis with ±1σ bands.
    type AxisPlot = (Vec<(f64, f64)>, Vec<(f64, f64, f64)>);
    let axis = |k: usize| -> AxisPlot {
        let pts = errs.iter().map(|e| (rel(e.epoch), e.error[k])).collect();
        let band = errs
            .iter()
            .map(|e| (rel(e.epoch), -e.sigma[k], e.sigma[k]))
            .collect();
        (pts, band)
    };
    let (ex, bx) = axis(1);
    let (ey, by) = axis(2);
    let (ez, bz) = axis(3);
    xy_chart_with_bands(
        &dir.join("error.svg"),
        "Position error (fix - truth) with the fixes' own ±1σ",
        "receiver clock since the first fix [s]",
        "error [m]",
        &[
            Series {
                label: "x",
                points: ex,
                dots: true,
            },
            Series {
                label: "y",
                points: ey,
                dots: true,
            },
            Series {
                label: "z",
                points: ez,
                dots: true,
            },
        ],
        &[
            Band {
                label: "±1σ x",
                points: bx,
            },
            Band {
                label: "±1σ y",
                points: by,
            },
            Band {
                label: "±1σ z",
                points: bz,
            },
        ],
    )?;
    let norm3 = |v: &Vector4<f64>| Vector3::new(v[1], v[2], v[3]).norm();
    xy_chart(
        &dir.join("error_3d.svg"),
        "3-D position error and the fixes' 3-D 1σ",
        "receiver clock since the first fix [s]",
        "[m]",
        &[
            Series {
                label: "|error|",
                points: errs
                    .iter()
                    .map(|e| (rel(e.epoch), norm3(&e.error)))
                    .collect(),
                dots: true,
            },
            Series {
                label: "1σ (3-D)",
                points: errs
                    .iter()
                    .map(|e| (rel(e.epoch), norm3(&e.sigma)))
                    .collect(),
                dots: false,
            },
        ],
    )?;

    let mut gdop = Vec::new();
    for f in &fb.fixes {
        gdop.push((rel(fix_event(f)?.0), f.gdop));
    }
    xy_chart(
        &dir.join("gdop.svg"),
        "Geometric dilution of precision",
        "receiver clock since the first fix [s]",
        "GDOP",
        &[Series {
            label: "GDOP",
            points: gdop,
            dots: true,
        }],
    )?;

    // Normalised post-fit residual per source.
    let names: Vec<String> = fb.fixes[0]
        .sources
        .iter()
        .map(|s| s.source_id.clone())
        .collect();
    let mut per: Vec<Vec<(f64, f64)>> = vec![Vec::new(); names.len()];
    for f in &valid {
        let x = rel(fix_event(f)?.0);
        for s in f.sources.iter().filter(|s| s.used) {
            if let Some(k) = names.iter().position(|n| *n == s.source_id) {
                per[k].push((x, s.normalized_residual));
            }
        }
    }
    let series: Vec<Series> = names
        .iter()
        .zip(per)
        .map(|(n, points)| Series {
            label: n.as_str(),
            points,
            dots: true,
        })
        .collect();
    xy_chart(
        &dir.join("residuals.svg"),
        "Post-fit residual per source / its sigma",
        "receiver clock since the first fix [s]",
        "normalised residual",
        &series,
    )?;
    Ok(())
}

fn fmt_len(x: f64) -> String {
    if !x.is_finite() {
        "-".into()
    } else if x >= 1000.0 {
        format!("{:.3} km", x / 1000.0)
    } else if x >= 1.0 {
        format!("{x:.3} m")
    } else {
        format!("{:.3} mm", x * 1000.0)
    }
}

/// The text of `summary.md`.
pub fn summary_text(
    fb: &FixesBag,
    errs: &[FixError],
    stats: Option<&ErrorStats>,
    bag: &Path,
) -> String {
    let mut s = String::new();
    let name = bag
        .file_name()
        .map(|f| f.to_string_lossy().into_owned())
        .unwrap_or_default();
    let _ = writeln!(s, "# pulsar-nav report: {name}\n");
    let count = |code| fb.fixes.iter().filter(|f| f.status == code).count();
    let _ = writeln!(
        s,
        "- fixes: {} (ok {}, degraded {}, invalid {})",
        fb.fixes.len(),
        count(NavFix::OK),
        count(NavFix::DEGRADED),
        count(NavFix::INVALID)
    );
    if !fb.settings.is_empty() {
        let kv: Vec<String> = fb
            .settings
            .iter()
            .map(|(k, v)| format!("{k} = {v}"))
            .collect();
        let _ = writeln!(s, "- solve settings: {}", kv.join(", "));
    }
    let mean = |f: &dyn Fn(&NavFix) -> f64| {
        fb.fixes.iter().map(f).sum::<f64>() / fb.fixes.len().max(1) as f64
    };
    let _ = writeln!(
        s,
        "- mean GDOP {:.2}, PDOP {:.2}, TDOP {:.2}",
        mean(&|f| f.gdop),
        mean(&|f| f.pdop),
        mean(&|f| f.tdop)
    );
    let chi: Vec<f64> = fb
        .fixes
        .iter()
        .filter(|f| f.dof > 0)
        .map(|f| f.chi2 / f.dof as f64)
        .collect();
    if !chi.is_empty() {
        let _ = writeln!(
            s,
            "- mean chi2/dof {:.3} over {} fixes with dof > 0",
            chi.iter().sum::<f64>() / chi.len() as f64,
            chi.len()
        );
    }
    match stats {
        None => {
            let _ = writeln!(
                s,
                "\nNo truth to compare with (real data, or give --truth arrivals.mcap)."
            );
        }
        Some(st) => {
            let _ = writeln!(s, "\n## Errors against the truth ({} valid fixes)\n", st.n);
            let _ = writeln!(s, "| quantity | value |\n|---|---|");
            let _ = writeln!(s, "| RMS 3-D position error | {} |", fmt_len(st.rms_3d_m));
            let _ = writeln!(
                s,
                "| RMS 3-D 1σ (own covariance) | {} |",
                fmt_len(st.rms_sigma_3d_m)
            );
            let _ = writeln!(
                s,
                "| RMS error / RMS σ | {:.3} |",
                st.rms_3d_m / st.rms_sigma_3d_m
            );
            let _ = writeln!(s, "| mean error (bias) | {} |", fmt_len(st.bias_m));
            let _ = writeln!(s, "| largest 3-D error | {} |", fmt_len(st.max_3d_m));
            for (k, ax) in ["x", "y", "z"].iter().enumerate() {
                let rms = (errs.iter().map(|e| e.error[k + 1].powi(2)).sum::<f64>()
                    / errs.len() as f64)
                    .sqrt();
                let _ = writeln!(s, "| RMS {ax} error | {} |", fmt_len(rms));
            }
            let _ = writeln!(s, "| RMS time error | {:.3e} s |", st.rms_time_s);
            let _ = writeln!(
                s,
                "| RMS velocity error | {:.3e} m/s |",
                st.rms_velocity_mps
            );
        }
    }
    let _ = writeln!(s, "\nPlots: trajectory.svg, error.svg (per axis, ±1σ bands), error_3d.svg, gdop.svg, residuals.svg.");
    s
}
