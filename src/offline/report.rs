//! A fixes bag (and its truth) → a report directory: `summary.md` with the
//! error statistics against the truth ([`crate::evaluate`]) and SVG plots of
//! the trajectory, the error with ±1σ bands, the 3-D error with its ±3σ
//! envelope, the GDOP and the per-source residuals (a filter's normalised
//! innovations). Invalid fixes are counted but not evaluated.
//!
//! A receiver about the Earth (the truth within 100 000 km of the
//! ephemeris' Earth, which needs the bag's `SourceSet.time_origin_mjd`) is
//! read as flight-dynamics teams read it: errors and σ in radial /
//! in-track / cross-track ([`LocalFrame::Ric`], `error_ric.svg`) and the
//! orbit drawn about the Earth; a ground site (within 100 km of the surface,
//! slower than 1 km/s relative to the geocentre) in east / north / up
//! ([`LocalFrame::Enu`], `error_enu.svg`).
//!
//! The directory is written as `DIR.partial` and renamed when complete; an
//! existing `DIR` is replaced only if it holds nothing but report files.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use nalgebra::{Matrix3, Vector3, Vector4};

use super::fixes::{fix_event, read_fixes_bag, FixesBag};
use super::OfflineError;
use crate::ephemeris::{Body, Ephemeris};
use crate::evaluate::{summarize, ErrorStats, FixError};
use crate::msg::NavFix;
use crate::plot::{
    band_panels_chart, map_chart, xy_chart, xy_chart_log_y_with_bands, xy_chart_with_bands, Band,
    BandPanel, Series,
};
use crate::sim::observatory::{WGS84_A_M, WGS84_F};
use crate::source::C_M_PER_S;
use crate::time::ClockTime;
use crate::timescale::Tdb;

/// The files every report holds.
pub const REPORT_FILES: &[&str] = &[
    "summary.md",
    "trajectory.svg",
    "error.svg",
    "error_3d.svg",
    "gdop.svg",
    "residuals.svg",
];

/// The files a report holds when the receiver is about the Earth (one of
/// them: orbiter or ground site).
pub const LOCAL_FRAME_FILES: &[&str] = &["error_ric.svg", "error_enu.svg"];

/// Truth farther than this from the Earth's centre is not "about the
/// Earth", m (a quarter of the Moon's distance).
const ABOUT_EARTH_M: f64 = 1.0e8;
/// A ground site is within this of the equatorial radius, m.
const GROUND_HEIGHT_M: f64 = 1.0e5;
/// A ground site moves slower than this relative to the geocentre, m/s
/// (the rotation gives at most 465 m/s).
const GROUND_SPEED_M_S: f64 = 1.0e3;

/// A local frame about a central body in which errors are read.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LocalFrame {
    /// Radial, in-track, cross-track of an orbiter.
    Ric,
    /// East, north, up (geodetic, WGS84) of a ground site.
    Enu,
}

impl LocalFrame {
    /// The names of the three axes.
    pub fn axes(self) -> [&'static str; 3] {
        match self {
            LocalFrame::Ric => ["radial", "in-track", "cross-track"],
            LocalFrame::Enu => ["east", "north", "up"],
        }
    }

    /// The plot of the errors in this frame.
    pub fn file(self) -> &'static str {
        match self {
            LocalFrame::Ric => LOCAL_FRAME_FILES[0],
            LocalFrame::Enu => LOCAL_FRAME_FILES[1],
        }
    }
}

/// The RIC axes (rows: radial, in-track, cross-track) of a geocentric
/// position and velocity: R = r/|r|, C = r×v/|r×v|, I = C×R (along the
/// velocity for a circular orbit). None for a radial or zero state.
pub fn ric_axes(r: &Vector3<f64>, v: &Vector3<f64>) -> Option<Matrix3<f64>> {
    let h = r.cross(v);
    if !(r.norm() > 0.0 && h.norm() > 0.0) {
        return None;
    }
    let rr = r.normalize();
    let c = h.normalize();
    let i = c.cross(&rr);
    Some(Matrix3::from_rows(&[
        rr.transpose(),
        i.transpose(),
        c.transpose(),
    ]))
}

/// The east / north / up axes (rows) at geocentric position `r`, with the
/// Earth's pole on the z axis (the simulator's Earth) and "up" the WGS84
/// geodetic normal (latitude by fixed-point iteration of
/// φ = atan2(z + e² N(φ) sin φ, p), converged to 1e-15 rad at any height
/// near the surface). None at the centre or on the pole's axis (east
/// undefined).
pub fn enu_axes(r: &Vector3<f64>) -> Option<Matrix3<f64>> {
    let e2 = WGS84_F * (2.0 - WGS84_F);
    let p = r.x.hypot(r.y);
    if !(p > 1e-9 * r.norm() && r.iter().all(|c| c.is_finite())) {
        return None;
    }
    let mut phi = r.z.atan2(p * (1.0 - e2));
    for _ in 0..10 {
        let s = phi.sin();
        let n = WGS84_A_M / (1.0 - e2 * s * s).sqrt();
        phi = (r.z + e2 * n * s).atan2(p);
    }
    let (sp, cp) = phi.sin_cos();
    let (sl, cl) = (r.y / p, r.x / p);
    let up = Vector3::new(cp * cl, cp * sl, sp);
    let east = Vector3::new(-sl, cl, 0.0);
    let north = up.cross(&east);
    Some(Matrix3::from_rows(&[
        east.transpose(),
        north.transpose(),
        up.transpose(),
    ]))
}

/// An error `e` and its covariance `p` in the frame of `axes` (rows): the
/// components A e and the one-sigma values sqrt(diag(A P Aᵀ)).
pub fn to_local(
    axes: &Matrix3<f64>,
    e: &Vector3<f64>,
    p: &Matrix3<f64>,
) -> (Vector3<f64>, Vector3<f64>) {
    let q = axes * p * axes.transpose();
    (
        axes * e,
        Vector3::new(
            q[(0, 0)].max(0.0).sqrt(),
            q[(1, 1)].max(0.0).sqrt(),
            q[(2, 2)].max(0.0).sqrt(),
        ),
    )
}

/// The position block of a fix's covariance (rows/columns x, y, z), m².
fn position_covariance(f: &NavFix) -> Matrix3<f64> {
    Matrix3::from_fn(|i, j| f.covariance[4 * (i + 1) + (j + 1)])
}

/// One evaluated fix with what the local frames need.
#[derive(Clone, Copy, Debug)]
struct Evaluated {
    epoch: ClockTime,
    /// Fix minus truth, m.
    error: Vector3<f64>,
    /// Position covariance, m².
    cov: Matrix3<f64>,
    /// The truth's coordinate time, s since the origin.
    t_s: f64,
    /// The truth's position, m.
    truth: Vector3<f64>,
    /// The truth's velocity, m/s.
    vel: Vector3<f64>,
}

/// The valid fixes that have truth, in order (as [`fix_errors`]).
fn evaluated(fb: &FixesBag) -> Result<Vec<Evaluated>, OfflineError> {
    let mut out = Vec::new();
    for f in fb.fixes.iter().filter(|f| f.status != NavFix::INVALID) {
        let (clock, ev) = fix_event(f)?;
        let Some((truth, vel)) = fb.truth_for(clock) else {
            continue;
        };
        out.push(Evaluated {
            epoch: clock,
            error: ev.pos_m - truth.pos_m,
            cov: position_covariance(f),
            t_s: truth.ct_m.to_f64() / C_M_PER_S,
            truth: truth.pos_m,
            vel,
        });
    }
    Ok(out)
}

/// The receiver about the Earth: which frame, and for each evaluated fix
/// the truth's geocentric position and velocity.
#[derive(Clone, Debug)]
struct AboutEarth {
    frame: LocalFrame,
    geocentric: Vec<(Vector3<f64>, Vector3<f64>)>,
    origin: Tdb,
}

/// The ephemeris' Earth at `t_s`: position and velocity (±60 s central
/// difference), m and m/s.
fn earth_at(eph: &Ephemeris, origin: Tdb, t_s: f64) -> Option<(Vector3<f64>, Vector3<f64>)> {
    let p = |dt: f64| {
        eph.position_m(Body::Earth, origin.add_seconds(t_s + dt))
            .ok()
    };
    let (a, b, c) = (p(-60.0)?, p(0.0)?, p(60.0)?);
    Some((b, (c - a) / 120.0))
}

/// Whether the truth is about the ephemeris' Earth (see the module
/// documentation); needs the time origin of the data, absolute fixes and
/// the embedded ephemeris' span.
fn about_earth(fb: &FixesBag, origin: Option<Tdb>, ev: &[Evaluated]) -> Option<AboutEarth> {
    let origin = origin?;
    if ev.is_empty() || fb.relative_origin().is_some() {
        return None;
    }
    let eph = crate::params::propagation::embedded();
    let mut geocentric = Vec::with_capacity(ev.len());
    for e in ev {
        let (p, v) = earth_at(&eph, origin, e.t_s)?;
        geocentric.push((e.truth - p, e.vel - v));
    }
    let frame = classify(&geocentric)?;
    Some(AboutEarth {
        frame,
        geocentric,
        origin,
    })
}

/// The local frame of geocentric states (r, v): None if any is farther
/// than 1e8 m (a quarter of the Moon's distance); east / north / up if
/// every one is within 100 km of the equatorial radius and slower than
/// 1 km/s; else radial / in-track / cross-track.
pub fn classify(geocentric: &[(Vector3<f64>, Vector3<f64>)]) -> Option<LocalFrame> {
    if geocentric.is_empty() || !geocentric.iter().all(|g| g.0.norm() < ABOUT_EARTH_M) {
        return None;
    }
    let ground = geocentric
        .iter()
        .all(|(r, v)| r.norm() < WGS84_A_M + GROUND_HEIGHT_M && v.norm() < GROUND_SPEED_M_S);
    Some(if ground {
        LocalFrame::Enu
    } else {
        LocalFrame::Ric
    })
}

/// One fix's error and σ in a local frame: (epoch, error, σ), m.
type LocalError = (ClockTime, Vector3<f64>, Vector3<f64>);

/// Per-fix errors and σ in the local frame.
fn local_errors(ev: &[Evaluated], about: &AboutEarth) -> Vec<LocalError> {
    ev.iter()
        .zip(&about.geocentric)
        .filter_map(|(e, (r, v))| {
            let axes = match about.frame {
                LocalFrame::Ric => ric_axes(r, v)?,
                LocalFrame::Enu => enu_axes(r)?,
            };
            let (err, sig) = to_local(&axes, &e.error, &e.cov);
            Some((e.epoch, err, sig))
        })
        .collect()
}

/// RMS error, RMS σ per local axis.
pub type LocalStats = [(f64, f64); 3];

fn local_stats(loc: &[LocalError]) -> LocalStats {
    let n = loc.len().max(1) as f64;
    let rms =
        |f: &dyn Fn(&LocalError) -> f64| (loc.iter().map(|x| f(x).powi(2)).sum::<f64>() / n).sqrt();
    [0, 1, 2].map(|k| (rms(&|x| x.1[k]), rms(&|x| x.2[k])))
}

/// The mean position NEES / 3 (eᵀ P⁻¹ e / 3; 1 for an honest covariance)
/// over the fixes whose covariance is invertible, and their number.
fn mean_nees(ev: &[Evaluated]) -> Option<(f64, usize)> {
    let v: Vec<f64> = ev
        .iter()
        .filter_map(|e| {
            let inv = e.cov.try_inverse()?;
            let q = (e.error.transpose() * inv * e.error)[(0, 0)];
            q.is_finite().then_some(q / 3.0)
        })
        .collect();
    (!v.is_empty()).then(|| (v.iter().sum::<f64>() / v.len() as f64, v.len()))
}

/// The first epoch after which every later 3-D error stays below `limit_m`.
fn settled_after(ev: &[Evaluated], limit_m: f64) -> Option<ClockTime> {
    let last_bad = ev
        .iter()
        .rposition(|e| e.error.norm() >= limit_m || e.error.norm().is_nan());
    match last_bad {
        None => ev.first().map(|e| e.epoch),
        Some(i) => ev.get(i + 1).map(|e| e.epoch),
    }
}

/// Seconds or hours for a time axis spanning `span_s`.
fn time_axis(span_s: f64) -> (f64, &'static str) {
    if span_s > 6.0 * 3600.0 {
        (1.0 / 3600.0, "receiver clock since the first fix [h]")
    } else {
        (1.0, "receiver clock since the first fix [s]")
    }
}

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
    /// The local frame the errors were also read in, and per axis (RMS
    /// error, RMS σ), m (None: not about the Earth).
    pub local: Option<(LocalFrame, LocalStats)>,
    /// Mean position NEES / 3 and the number of fixes it is over.
    pub nees: Option<(f64, usize)>,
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
            if !REPORT_FILES.contains(&n.as_str()) && !LOCAL_FRAME_FILES.contains(&n.as_str()) {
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
    let mut truth_set = None;
    if let Some(t) = truth_bag {
        let tb = read_fixes_bag(t)?;
        fb.truth = tb.truth;
        truth_set = tb.source_set;
        if fb.truth.is_empty() {
            return Err(OfflineError::Input(format!(
                "{}: no Truth messages (only simulated bags have them)",
                t.display()
            )));
        }
    }
    let errs = fix_errors(&fb)?;
    let stats = (!errs.is_empty()).then(|| summarize(&errs));
    let ev = evaluated(&fb)?;
    let origin = fb
        .source_set
        .as_ref()
        .or(truth_set.as_ref())
        .filter(|s| !s.time_origin_mjd.trim().is_empty())
        .and_then(|s| Tdb::from_mjd_text(&s.time_origin_mjd).ok());
    let about = about_earth(&fb, origin, &ev);
    let report = Report {
        fb: &fb,
        errs: &errs,
        stats: stats.as_ref(),
        ev: &ev,
        about: about.as_ref(),
    };
    let partial = prepare_dir(dir)?;
    let result = report.write_all(fixes_bag, &partial);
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
        local: about
            .as_ref()
            .map(|a| (a.frame, local_stats(&local_errors(&ev, a)))),
        nees: mean_nees(&ev),
    })
}

/// What one report is drawn from.
struct Report<'a> {
    fb: &'a FixesBag,
    errs: &'a [FixError],
    stats: Option<&'a ErrorStats>,
    ev: &'a [Evaluated],
    about: Option<&'a AboutEarth>,
}

impl Report<'_> {
    fn write_all(&self, bag: &Path, dir: &Path) -> Result<(), OfflineError> {
        let (fb, errs, stats) = (self.fb, self.errs, self.stats);
        let t0 = fix_event(&fb.fixes[0])?.0;
        let t_end = fix_event(&fb.fixes[fb.fixes.len() - 1])?.0;
        let (scale, t_label) = time_axis((t_end - t0).seconds_f64());
        let rel = |c: crate::time::ClockTime| (c - t0).seconds_f64() * scale;
        let mut text = summary_text(fb, errs, stats, bag);
        if let Some(about) = self.about {
            text.push_str(&self.local_text(about, t0));
            self.local_plots(about, dir, t0)?;
        }
        std::fs::write(dir.join("summary.md"), text).map_err(|source| OfflineError::Io {
            path: dir.join("summary.md"),
            what: "cannot write",
            source,
        })?;

        // Trajectory, x-y relative to the truth at the first fix (or to the
        // first fix without truth), km; about the Earth the orbit (or the site)
        // is drawn about it instead ([`Report::local_plots`]).
        if self.about.is_none() {
            self.trajectory(dir)?;
        }
        self.time_plots(dir, &rel, t_label)
    }

    fn trajectory(&self, dir: &Path) -> Result<(), OfflineError> {
        let fb = self.fb;
        let t0 = fix_event(&fb.fixes[0])?.0;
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

        Ok(())
    }

    fn time_plots(
        &self,
        dir: &Path,
        rel: &dyn Fn(ClockTime) -> f64,
        t_label: &str,
    ) -> Result<(), OfflineError> {
        let (fb, errs) = (self.fb, self.errs);
        let valid: Vec<&NavFix> = fb
            .fixes
            .iter()
            .filter(|f| f.status != NavFix::INVALID)
            .collect();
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
            t_label,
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
        let envelope: Vec<(f64, f64, f64)> = errs
            .iter()
            .map(|e| (rel(e.epoch), 0.0, 3.0 * norm3(&e.sigma)))
            .collect();
        // A covariance that shrinks tenfold or more (a filter converging) is
        // read on a logarithmic axis.
        let (lo, hi) = envelope
            .iter()
            .filter(|p| p.2 > 0.0 && p.2.is_finite())
            .fold((f64::INFINITY, 0.0f64), |(a, b), p| {
                (a.min(p.2), b.max(p.2))
            });
        let log = hi > 10.0 * lo;
        let series = [Series {
            label: "|error| (3-D)",
            points: errs
                .iter()
                .map(|e| (rel(e.epoch), norm3(&e.error)))
                .collect(),
            dots: true,
        }];
        let bands = [Band {
            label: "0 .. 3σ (3-D)",
            points: envelope,
        }];
        let title = "3-D position error and the fixes' 3σ envelope (3·sqrt(trace P))";
        let path = dir.join("error_3d.svg");
        if log {
            xy_chart_log_y_with_bands(&path, title, t_label, "[m] (log scale)", &series, &bands)?;
        } else {
            xy_chart_with_bands(&path, title, t_label, "[m]", &series, &bands)?;
        }

        let mut gdop = Vec::new();
        for f in &fb.fixes {
            gdop.push((rel(fix_event(f)?.0), f.gdop));
        }
        xy_chart(
            &dir.join("gdop.svg"),
            "Geometric dilution of precision",
            t_label,
            "GDOP",
            &[Series {
                label: "GDOP",
                points: gdop,
                dots: true,
            }],
        )?;

        // Normalised residual per source (a filter's: its innovations), of
        // every source any fix names, in order of first appearance; those the
        // fix did not use (excluded) apart.
        let mut names: Vec<String> = Vec::new();
        for f in &valid {
            for s in &f.sources {
                if !names.contains(&s.source_id) {
                    names.push(s.source_id.clone());
                }
            }
        }
        let mut per: Vec<Vec<(f64, f64)>> = vec![Vec::new(); names.len()];
        let mut excluded = Vec::new();
        for f in &valid {
            let x = rel(fix_event(f)?.0);
            for s in &f.sources {
                if !s.used {
                    if s.normalized_residual != 0.0 {
                        excluded.push((x, s.normalized_residual));
                    }
                    continue;
                }
                if let Some(k) = names.iter().position(|n| *n == s.source_id) {
                    per[k].push((x, s.normalized_residual));
                }
            }
        }
        let mut series: Vec<Series> = names
            .iter()
            .zip(per)
            .map(|(n, points)| Series {
                label: n.as_str(),
                points,
                dots: true,
            })
            .collect();
        if !excluded.is_empty() {
            series.push(Series {
                label: "not used (excluded)",
                points: excluded,
                dots: true,
            });
        }
        let filter = fb.settings.get("method").map(String::as_str) == Some("filter");
        xy_chart(
            &dir.join("residuals.svg"),
            if filter {
                "Normalised innovation per source (innovation / its sigma)"
            } else {
                "Post-fit residual per source / its sigma"
            },
            t_label,
            if filter {
                "normalised innovation"
            } else {
                "normalised residual"
            },
            &series,
        )?;
        Ok(())
    }

    /// `trajectory.svg` about the Earth and the local-frame error plot.
    fn local_plots(
        &self,
        about: &AboutEarth,
        dir: &Path,
        t0: ClockTime,
    ) -> Result<(), OfflineError> {
        let t_end = self.ev.last().map(|e| e.epoch).unwrap_or(t0);
        let (scale, t_label) = time_axis((t_end - t0).seconds_f64());
        let rel = |c: ClockTime| (c - t0).seconds_f64() * scale;
        match about.frame {
            LocalFrame::Ric => {
                // The truth every ~1/200 of the span (at least every 60 s), and
                // the fixes, geocentric x-y, km.
                let eph = crate::params::propagation::embedded();
                let mut truth = Vec::new();
                let span = (t_end - t0).seconds_f64();
                let step = (span / 2000.0).clamp(1.0, 60.0);
                let mut k = 0.0;
                while k * step <= span {
                    let c = t0
                        + crate::time::ClockDuration::from_seconds_f64(k * step)
                            .map_err(|e| OfflineError::Input(format!("truth grid: {e}")))?;
                    if let Some((ev, _)) = self.fb.truth_for(c) {
                        let t = ev.ct_m.to_f64() / C_M_PER_S;
                        if let Some((p, _)) = earth_at(&eph, about.origin, t) {
                            let g = ev.pos_m - p;
                            truth.push((g.x / 1e3, g.y / 1e3));
                        }
                    }
                    k += 1.0;
                }
                let fixes = self
                    .ev
                    .iter()
                    .zip(&about.geocentric)
                    .map(|(e, (g, _))| ((g.x + e.error.x) / 1e3, (g.y + e.error.y) / 1e3))
                    .collect();
                map_chart(
                    &dir.join("trajectory.svg"),
                    "Orbit about the Earth: geocentric ICRS x-y",
                    "x [km]",
                    "y [km]",
                    &[
                        Series {
                            label: "truth",
                            points: truth,
                            dots: false,
                        },
                        Series {
                            label: "fixes",
                            points: fixes,
                            dots: true,
                        },
                        Series {
                            label: "the Earth's equator (6378 km)",
                            points: (0..=360)
                                .map(|d| {
                                    let (s, c) = f64::from(d).to_radians().sin_cos();
                                    (c * WGS84_A_M / 1e3, s * WGS84_A_M / 1e3)
                                })
                                .collect(),
                            dots: false,
                        },
                    ],
                )?;
            }
            LocalFrame::Enu => {
                let loc = local_errors(self.ev, about);
                map_chart(
                    &dir.join("trajectory.svg"),
                    "Fixes about the ground site: east / north error",
                    "east [m]",
                    "north [m]",
                    &[
                        Series {
                            label: "truth (the site)",
                            points: vec![(0.0, 0.0)],
                            dots: true,
                        },
                        Series {
                            label: "fixes",
                            points: loc.iter().map(|l| (l.1.x, l.1.y)).collect(),
                            dots: true,
                        },
                    ],
                )?;
            }
        }
        let loc = local_errors(self.ev, about);
        let names = about.frame.axes();
        let y_labels = names.map(|n| format!("{n} [m]"));
        let panels: Vec<BandPanel> = (0..3)
            .map(|k| BandPanel {
                y_label: y_labels[k].as_str(),
                series: vec![Series {
                    label: names[k],
                    points: loc.iter().map(|l| (rel(l.0), l.1[k])).collect(),
                    dots: true,
                }],
                bands: vec![Band {
                    label: "±3σ",
                    points: loc
                        .iter()
                        .map(|l| (rel(l.0), -3.0 * l.2[k], 3.0 * l.2[k]))
                        .collect(),
                }],
            })
            .collect();
        let title = match about.frame {
            LocalFrame::Ric => {
                "Position error (fix - truth) in radial / in-track / cross-track [m], ±3σ"
            }
            LocalFrame::Enu => "Position error (fix - truth) in east / north / up [m], ±3σ",
        };
        band_panels_chart(&dir.join(about.frame.file()), title, t_label, &panels)?;
        Ok(())
    }

    /// The summary's local-frame section.
    fn local_text(&self, about: &AboutEarth, t0: ClockTime) -> String {
        let mut s = String::new();
        let loc = local_errors(self.ev, about);
        if loc.is_empty() {
            return s;
        }
        let what = match about.frame {
            LocalFrame::Ric => "radial / in-track / cross-track (RIC) about the Earth",
            LocalFrame::Enu => "east / north / up (geodetic) at the ground site",
        };
        let _ = writeln!(s, "\n## Errors in {what} ({} fixes)\n", loc.len());
        let _ = writeln!(
            s,
            "| axis | RMS error | RMS 1σ | RMS error / RMS σ |\n|---|---|---|---|"
        );
        for ((name, (e, g)), _) in about.frame.axes().iter().zip(local_stats(&loc)).zip(0..) {
            let _ = writeln!(
                s,
                "| {name} | {} | {} | {:.3} |",
                fmt_len(e),
                fmt_len(g),
                e / g
            );
        }
        if let Some(t) = settled_after(self.ev, 10e3) {
            let _ = writeln!(
                s,
                "\n- the 3-D error stays below 10 km from {:.2} h after the first fix (clock {:.1} s) on",
                (t - t0).seconds_f64() / 3600.0,
                t.seconds_f64()
            );
        } else {
            let _ = writeln!(s, "\n- the 3-D error does not settle below 10 km");
        }
        let _ = writeln!(
            s,
            "- plots: trajectory.svg (about the Earth), {} (±3σ)",
            about.frame.file()
        );
        s
    }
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
            if let Ok(ev) = evaluated(fb) {
                if let Some((q, n)) = mean_nees(&ev) {
                    let _ = writeln!(s, "| mean position NEES / 3 ({n} fixes) | {q:.3} |");
                }
            }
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
    let _ = writeln!(s, "\nPlots: trajectory.svg, error.svg (per axis, ±1σ bands), error_3d.svg (3σ envelope), gdop.svg, residuals.svg.");
    s
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::GeodeticSite;

    fn close(a: &Vector3<f64>, b: &Vector3<f64>, tol: f64) -> bool {
        (a - b).norm() <= tol
    }

    #[test]
    fn ric_axes_by_hand() {
        // r on x, v in the y-z plane at 51.6°: R = x, I = (0, cos i, sin i),
        // C = (0, -sin i, cos i).
        let (si, ci) = 51.6f64.to_radians().sin_cos();
        let r = Vector3::new(7.0e6, 0.0, 0.0);
        let v = Vector3::new(0.0, 7500.0 * ci, 7500.0 * si);
        let a = ric_axes(&r, &v).unwrap();
        let e = Vector3::new(1.0, 2.0, 3.0);
        let p = Matrix3::from_diagonal(&Vector3::new(1.0, 4.0, 9.0));
        let (l, sig) = to_local(&a, &e, &p);
        let want = Vector3::new(1.0, 2.0 * ci + 3.0 * si, -2.0 * si + 3.0 * ci);
        assert!(close(&l, &want, 1e-15), "{l:?} vs {want:?}");
        let want_sig = Vector3::new(
            1.0,
            (4.0 * ci * ci + 9.0 * si * si).sqrt(),
            (4.0 * si * si + 9.0 * ci * ci).sqrt(),
        );
        assert!(close(&sig, &want_sig, 1e-15), "{sig:?}");
        // And back: the axes are orthonormal.
        assert!(close(&(a.transpose() * l), &e, 1e-15));
        // A radial velocity leaves in-track perpendicular to r, in the plane.
        let a = ric_axes(&r, &Vector3::new(300.0, 7500.0, 0.0)).unwrap();
        assert!(close(&a.row(1).transpose(), &Vector3::y(), 1e-15));
        assert!(close(&a.row(2).transpose(), &Vector3::z(), 1e-15));
        assert!(ric_axes(&r, &(r * 1e-3)).is_none());
        assert!(ric_axes(&Vector3::zeros(), &v).is_none());
    }

    #[test]
    fn enu_axes_by_hand_and_against_the_geodetic_site() {
        let eq = GeodeticSite {
            lat_deg: 0.0,
            lon_deg: 0.0,
            height_m: 0.0,
        };
        let a = enu_axes(&eq.ecef_m().unwrap()).unwrap();
        assert!(close(&a.row(0).transpose(), &Vector3::y(), 1e-15));
        assert!(close(&a.row(1).transpose(), &Vector3::z(), 1e-15));
        assert!(close(&a.row(2).transpose(), &Vector3::x(), 1e-15));
        for site in [
            GeodeticSite {
                lat_deg: 45.0,
                lon_deg: 90.0,
                height_m: 0.0,
            },
            GeodeticSite::PARKES,
        ] {
            let (sp, cp) = site.lat_deg.to_radians().sin_cos();
            let (sl, cl) = site.lon_deg.to_radians().sin_cos();
            // Up is the geodetic normal (cos φ cos λ, cos φ sin λ, sin φ),
            // east (-sin λ, cos λ, 0), north (-sin φ cos λ, -sin φ sin λ, cos φ).
            let a = enu_axes(&site.ecef_m().unwrap()).unwrap();
            let up = Vector3::new(cp * cl, cp * sl, sp);
            let east = Vector3::new(-sl, cl, 0.0);
            let north = Vector3::new(-sp * cl, -sp * sl, cp);
            assert!(close(&a.row(0).transpose(), &east, 1e-12), "{site:?}");
            assert!(close(&a.row(1).transpose(), &north, 1e-12), "{site:?}");
            assert!(close(&a.row(2).transpose(), &up, 1e-12), "{site:?}");
        }
        assert!(enu_axes(&Vector3::new(0.0, 0.0, 6.4e6)).is_none());
    }

    #[test]
    fn receivers_are_classified_by_distance_and_speed() {
        let leo = (
            Vector3::new(6.778e6, 0.0, 0.0),
            Vector3::new(0.0, 7.67e3, 0.0),
        );
        let site = (
            Vector3::new(6.37e6, 0.0, 0.0),
            Vector3::new(0.0, 390.0, 0.0),
        );
        let far = (Vector3::new(1.5e11, 0.0, 0.0), Vector3::new(0.0, 3e4, 0.0));
        assert_eq!(classify(&[leo, leo]), Some(LocalFrame::Ric));
        assert_eq!(classify(&[site, site]), Some(LocalFrame::Enu));
        assert_eq!(classify(&[site, leo]), Some(LocalFrame::Ric));
        assert_eq!(classify(&[leo, far]), None);
        assert_eq!(classify(&[]), None);
    }
}
