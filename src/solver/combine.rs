//! The step shared by every solver: N per-source phases -> event, 4-velocity,
//! covariance, residuals, chi-square and status, with RTKLIB-style fault
//! exclusion.

use nalgebra::{Matrix4, Vector3, Vector4};

use super::chi2::chi2_threshold;
use super::fix::{Degradation, Fix, FixStatus, Invalidity, SourceNote, SourceResidual};
use super::{PhaseEstimate, SolveError, SolverKind};
use crate::dd::Dd;
use crate::frame::{Event, NullFrame, WeightedDual, MIN_SOURCES};
use crate::gravity::{Propagation, PropagationError};
use crate::source::{SourceId, C_M_PER_S};
use crate::time::ClockTime;

/// Acceptance settings for a fix.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CombineConfig {
    /// Above this GDOP a fix is invalid.
    pub max_gdop: f64,
    /// Above this GDOP a fix is degraded.
    pub warn_gdop: f64,
    /// False-alarm probability of the chi-square tests.
    pub chi2_alpha: f64,
    /// Exclude a source whose own fit fails, or the one whose removal best
    /// repairs a failing geometric test (needs >= 6 sources to identify).
    pub fault_exclusion: bool,
}

impl Default for CombineConfig {
    fn default() -> Self {
        CombineConfig {
            max_gdop: 1.0e4,
            warn_gdop: 1.0e3,
            chi2_alpha: 1e-3,
            fault_exclusion: true,
        }
    }
}

/// The a-priori state for pre-fit residuals: the previous fix.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Prior {
    /// Its epoch.
    pub epoch: ClockTime,
    /// Its event.
    pub event: Event,
    /// Its 4-velocity, m/s of receiver clock.
    pub four_velocity: Vector4<f64>,
    /// Covariance of its event, m^2.
    pub covariance: Matrix4<f64>,
    /// Covariance of its 4-velocity, (m/s)^2.
    pub velocity_covariance: Matrix4<f64>,
}

impl Prior {
    /// The prior carried from a fix.
    pub fn from_fix(f: &Fix) -> Prior {
        Prior {
            epoch: f.epoch,
            event: f.event,
            four_velocity: f.four_velocity,
            covariance: f.covariance,
            velocity_covariance: f.velocity_covariance,
        }
    }

    /// The prior event carried forward to `epoch` along the 4-velocity.
    pub fn propagate(&self, epoch: ClockTime) -> Event {
        let dt = (epoch - self.epoch).seconds_f64();
        let u = self.four_velocity;
        Event {
            ct_m: self.event.ct_m.add_f64(u[0] * dt),
            pos_m: self.event.pos_m + Vector3::new(u[1], u[2], u[3]) * dt,
        }
    }
}

/// Range residual rho - h·r, computed without losing the ~1e15 m terms.
fn range_residual(frame: &NullFrame, id: SourceId, rho: Dd, r: &Event) -> f64 {
    // A pulsar's row is (1, n̂); a beacon's linearised row is D (1, n̂),
    // whose time part must scale ct too (ct reaches 1e11 m, so D − 1 ~ 1e-5
    // left out is a residual of 1e6 m).
    let h = frame.unit_row(id);
    let spatial = h[1] * r.pos_m.x + h[2] * r.pos_m.y + h[3] * r.pos_m.z;
    (rho - r.ct_m.mul_f64(h[0])).to_f64() - spatial
}

struct Solution {
    event: Event,
    cov: Matrix4<f64>,
    u: Vector4<f64>,
    u_cov: Matrix4<f64>,
    post: Vec<f64>,
    chi2_geom: f64,
}

fn solve_subset(
    frame: &NullFrame,
    phase: &[Dd],
    rho: &[Dd],
    sig: &[f64],
    rate: &[f64],
    rate_sig: &[f64],
    used: &[bool],
) -> Result<Solution, SolveError> {
    let w: Vec<f64> = (0..frame.len())
        .map(|i| {
            if used[i] {
                1.0 / (sig[i] * sig[i])
            } else {
                0.0
            }
        })
        .collect();
    let dual = WeightedDual::new(frame, &w)?;
    let event = dual.event(phase);
    let cov = dual.unit_covariance();
    let rates: Vec<f64> = (0..frame.len())
        .map(|i| if used[i] { rate[i] } else { 0.0 })
        .collect();
    let u = dual.apply_f64(&rates);
    let mut u_cov = Matrix4::zeros();
    for i in 0..frame.len() {
        if used[i] {
            let c = dual.column(SourceId(i));
            u_cov += c * c.transpose() * (rate_sig[i] * rate_sig[i]);
        }
    }
    let post: Vec<f64> = (0..frame.len())
        .map(|i| range_residual(frame, SourceId(i), rho[i], &event))
        .collect();
    let chi2_geom = (0..frame.len())
        .filter(|&i| used[i])
        .map(|i| (post[i] / sig[i]).powi(2))
        .sum();
    Ok(Solution {
        event,
        cov,
        u,
        u_cov,
        post,
        chi2_geom,
    })
}

/// Combines per-source phase estimates into a fix.
pub fn combine(
    frame: &NullFrame,
    ests: &[Option<PhaseEstimate>],
    notes: &[SourceNote],
    epoch: ClockTime,
    prior: Option<&Prior>,
    cfg: &CombineConfig,
    method: SolverKind,
) -> Result<Fix, SolveError> {
    let n = frame.len();
    let mut used: Vec<bool> = ests.iter().map(Option::is_some).collect();
    let mut note: Vec<SourceNote> = notes.to_vec();
    let lam: Vec<Dd> = (0..n).map(|i| frame.wavelength(SourceId(i))).collect();
    let mut rho = vec![Dd::ZERO; n];
    let mut phase = vec![Dd::ZERO; n];
    let mut sig = vec![1.0; n];
    let mut rate = vec![0.0; n];
    let mut rate_sig = vec![0.0; n];
    for (i, e) in ests.iter().enumerate() {
        if let Some(e) = e {
            phase[i] = e.phase;
            rho[i] = e.phase * lam[i];
            let l = lam[i].to_f64();
            sig[i] = (l * e.var.max(0.0).sqrt()).max(1e-9);
            rate[i] = l * e.rate;
            rate_sig[i] = l * e.rate_var.max(0.0).sqrt();
        }
    }
    let mut reasons: Vec<Degradation> = Vec::new();
    // Per-source fit test: a source whose own fit is inconsistent (outliers
    // or a miscount inside its window) is excluded when enough remain.
    if cfg.fault_exclusion {
        for i in 0..n {
            if let Some(e) = &ests[i] {
                let thr = chi2_threshold(e.fit_dof, cfg.chi2_alpha);
                let others = used.iter().filter(|&&u| u).count() - 1;
                if e.fit_chi2 > thr && others >= MIN_SOURCES {
                    used[i] = false;
                    note[i] = SourceNote::FitExcluded {
                        chi2: e.fit_chi2,
                        threshold: thr,
                        dof: e.fit_dof,
                    };
                    reasons.push(Degradation::FitExcluded(SourceId(i)));
                }
            }
        }
    }
    let usable = used.iter().filter(|&&u| u).count();
    if usable < MIN_SOURCES {
        let missing = (0..n)
            .filter(|&i| !used[i])
            .map(|i| (frame.sources()[i].name.clone(), note[i].clone()))
            .collect();
        return Err(SolveError::TooFewSources {
            usable,
            total: n,
            missing,
        });
    }
    let mut sol = solve_subset(frame, &phase, &rho, &sig, &rate, &rate_sig, &used)?;
    // Geometric test with leave-one-out exclusion.
    let geom_dof = usable - MIN_SOURCES;
    let thr = chi2_threshold(geom_dof, cfg.chi2_alpha);
    if sol.chi2_geom > thr && cfg.fault_exclusion && geom_dof >= 2 {
        let mut best: Option<(usize, Solution)> = None;
        for k in (0..n).filter(|&k| used[k]) {
            let mut u2 = used.clone();
            u2[k] = false;
            if let Ok(s) = solve_subset(frame, &phase, &rho, &sig, &rate, &rate_sig, &u2) {
                if best.as_ref().is_none_or(|(_, b)| s.chi2_geom < b.chi2_geom) {
                    best = Some((k, s));
                }
            }
        }
        if let Some((k, s)) = best {
            if s.chi2_geom <= chi2_threshold(geom_dof - 1, cfg.chi2_alpha) {
                used[k] = false;
                note[k] = SourceNote::GeometryExcluded {
                    before: sol.chi2_geom,
                    after: s.chi2_geom,
                };
                reasons.push(Degradation::GeometryExcluded(SourceId(k)));
                sol = s;
            }
        }
    }
    let used_n = used.iter().filter(|&&u| u).count();
    let dops = frame.dops(&used)?;
    let mut chi2 = sol.chi2_geom;
    let mut dof = used_n - MIN_SOURCES;
    for i in 0..n {
        if used[i] {
            if let Some(e) = &ests[i] {
                chi2 += e.fit_chi2;
                dof += e.fit_dof;
            }
        }
    }
    let prior_event = prior.map(|p| p.propagate(epoch));
    let sources = (0..n)
        .map(|i| {
            let e = ests[i].as_ref();
            SourceResidual {
                source: SourceId(i),
                used: used[i],
                note: note[i].clone(),
                prefit_m: match (e, &prior_event) {
                    (Some(_), Some(pe)) => Some(range_residual(frame, SourceId(i), rho[i], pe)),
                    _ => None,
                },
                postfit_m: if e.is_some() { sol.post[i] } else { f64::NAN },
                normalized: if e.is_some() {
                    sol.post[i] / sig[i]
                } else {
                    f64::NAN
                },
                sigma_m: if e.is_some() { sig[i] } else { f64::NAN },
                pulses_in_window: e.map_or(0, |e| e.pulses),
                fit_chi2: e.map_or(0.0, |e| e.fit_chi2),
                fit_dof: e.map_or(0, |e| e.fit_dof),
                delay_s: 0.0,
            }
        })
        .collect::<Vec<_>>();
    reasons.extend(
        (0..n)
            .filter(|&i| ests[i].is_none())
            .map(|i| Degradation::Missing(SourceId(i))),
    );
    let total_thr = chi2_threshold(dof, cfg.chi2_alpha);
    if chi2 > total_thr {
        reasons.push(Degradation::Chi2 {
            chi2,
            threshold: total_thr,
            dof,
        });
    }
    if dops.gdop > cfg.warn_gdop {
        reasons.push(Degradation::WeakGeometry { gdop: dops.gdop });
    }
    let status = if dops.gdop > cfg.max_gdop {
        FixStatus::Invalid(Invalidity::GdopAboveLimit {
            gdop: dops.gdop,
            limit: cfg.max_gdop,
        })
    } else if reasons.is_empty() {
        FixStatus::Ok
    } else {
        FixStatus::Degraded(reasons)
    };
    let u = sol.u;
    let speed_norm2 = u[0] * u[0] - u[1] * u[1] - u[2] * u[2] - u[3] * u[3];
    let clock_rate = speed_norm2.max(0.0).sqrt() / C_M_PER_S - 1.0;
    let velocity_mps = Vector3::new(u[1], u[2], u[3]) * (C_M_PER_S / u[0]);
    Ok(Fix {
        epoch,
        event: sol.event,
        four_velocity: u,
        velocity_mps,
        clock_rate,
        covariance: sol.cov,
        velocity_covariance: sol.u_cov,
        dops,
        sources,
        chi2,
        dof,
        status,
        method,
        origin: crate::solver::fix::Origin::Absolute,
    })
}

/// The delay iteration stops when no source's correction changes by more
/// than this, s.
pub const DELAY_TOLERANCE_S: f64 = 1e-12;

/// Passes of the delay iteration before it is declared unsettled. Each pass
/// shrinks the error by ~c |dΔ/dx| PDOP (~1e-5 for the Sun at 1 AU), so two
/// passes after the flat start are normal.
const MAX_DELAY_PASSES: usize = 6;

/// [`combine`] with the gravitational delay in the measurement model. With
/// absolute pulse numbers a pulse of source N leaves the condition
/// `t − t0 + n̂·x/c − Δ_N = k T_N`, so the flat phase f_N·r is the observed
/// phase plus Δ_N/T_N: each phase (and its rate, by dΔ_N/dτ) is corrected
/// by the delay at the current estimate of the event, and the phases are
/// re-combined until the correction changes by less than
/// [`DELAY_TOLERANCE_S`]. The first estimate is the flat solution. Residuals
/// and chi-square are those of the corrected model. Flat: exactly
/// [`combine`].
#[allow(clippy::too_many_arguments)]
pub fn combine_propagated(
    frame: &NullFrame,
    ests: &[Option<PhaseEstimate>],
    notes: &[SourceNote],
    epoch: ClockTime,
    prior: Option<&Prior>,
    cfg: &CombineConfig,
    method: SolverKind,
    propagation: &Propagation,
) -> Result<Fix, SolveError> {
    if frame.has_beacons() {
        return combine_beacons(frame, ests, notes, epoch, prior, cfg, method, propagation);
    }
    let mut fix = combine(frame, ests, notes, epoch, prior, cfg, method)?;
    if propagation.is_flat() {
        return Ok(fix);
    }
    let nhats: Vec<Vector3<f64>> = frame.sources().iter().map(|s| s.nhat()).collect();
    let f0: Vec<f64> = frame
        .sources()
        .iter()
        .map(|s| s.spin.f0_hz.to_f64())
        .collect();
    let mut applied = vec![0.0; frame.len()];
    let mut change = f64::INFINITY;
    for _ in 0..MAX_DELAY_PASSES {
        let delays = propagation
            .delays(&nhats, &fix.event, &fix.four_velocity)
            .map_err(PropagationError::from)?;
        change = (0..frame.len())
            .filter(|&i| ests[i].is_some())
            .map(|i| (delays[i].0 - applied[i]).abs())
            .fold(0.0, f64::max);
        if change < DELAY_TOLERANCE_S {
            // The fix was made with `applied`; report it per source.
            for (r, d) in fix.sources.iter_mut().zip(&applied) {
                r.delay_s = *d;
            }
            return Ok(fix);
        }
        let corrected: Vec<Option<PhaseEstimate>> = ests
            .iter()
            .enumerate()
            .map(|(i, e)| {
                e.map(|mut e| {
                    e.phase = e.phase.add_f64(delays[i].0 * f0[i]);
                    e.rate += delays[i].1 * f0[i];
                    e
                })
            })
            .collect();
        applied = delays.iter().map(|d| d.0).collect();
        fix = combine(frame, &corrected, notes, epoch, prior, cfg, method)?;
    }
    Err(PropagationError::NotConverged {
        passes: MAX_DELAY_PASSES,
        change_s: change,
    }
    .into())
}

/// The Gauss–Newton iteration over a frame with beacons stops when the
/// event moves by less than this, m (the linearisation error is then
/// ~step²/range, far below a nanometre).
pub const GAUSS_NEWTON_TOLERANCE_M: f64 = 1e-6;

/// Oldest prior a beacon fix starts from, s of receiver clock.
pub const MAX_PRIOR_AGE_S: f64 = 30.0;

/// Gauss–Newton steps before a beacon fix is declared not converged.
pub const MAX_GAUSS_NEWTON_STEPS: usize = 30;

/// [`combine_propagated`] for a frame with beacons, whose rows depend on
/// the event: linearise each beacon about the estimate (its row is its
/// gradient there, its phase is moved to the linear model through the
/// estimate), combine as for pulsars (exclusion, residuals, χ², DOPs), and
/// iterate to convergence. Pulsars keep their rows; with a delay model
/// they get their delay at the estimate, as in [`combine_propagated`].
#[allow(clippy::too_many_arguments)]
fn combine_beacons(
    frame: &NullFrame,
    ests: &[Option<PhaseEstimate>],
    notes: &[SourceNote],
    epoch: ClockTime,
    prior: Option<&Prior>,
    cfg: &CombineConfig,
    method: SolverKind,
    propagation: &Propagation,
) -> Result<Fix, SolveError> {
    // A prior older than this is a poor start on a curved orbit (with four
    // beacons Gauss–Newton may then find the mirror solution).
    let fresh = prior.filter(|p| (epoch - p.epoch).seconds_f64().abs() <= MAX_PRIOR_AGE_S);
    let (mut event, mut u) = match fresh {
        Some(p) => (p.propagate(epoch), p.four_velocity),
        None => (
            initial_guess(frame, ests, epoch, cfg, method)?,
            Vector4::new(C_M_PER_S, 0.0, 0.0, 0.0),
        ),
    };
    let nhats: Vec<Vector3<f64>> = frame.sources().iter().map(|s| s.nhat()).collect();
    let mut step = f64::INFINITY;
    for _ in 0..MAX_GAUSS_NEWTON_STEPS {
        let delays = if propagation.is_flat() {
            vec![(0.0, 0.0); frame.len()]
        } else {
            propagation
                .delays(&nhats, &event, &u)
                .map_err(PropagationError::from)?
        };
        let mut rows = Vec::with_capacity(frame.len());
        let mut lin = Vec::with_capacity(frame.len());
        let mut beacon_delay = vec![0.0; frame.len()];
        for (i, src) in frame.sources().iter().enumerate() {
            let id = SourceId(i);
            match src.as_beacon() {
                None => {
                    rows.push(frame.unit_row(id));
                    let f0 = src.spin.f0_hz.to_f64();
                    lin.push(ests[i].map(|mut e| {
                        e.phase = e.phase.add_f64(delays[i].0 * f0);
                        e.rate += delays[i].1 * f0;
                        e
                    }));
                    beacon_delay[i] = delays[i].0;
                }
                Some(b) => {
                    let bp = b.phase_at(&event).map_err(crate::frame::FrameError::from)?;
                    rows.push(bp.row);
                    beacon_delay[i] = bp.emission.delay_s;
                    let h = bp.row;
                    let hr = event.ct_m.mul_f64(h[0])
                        + Dd::prod(h[1], event.pos_m.x)
                        + Dd::prod(h[2], event.pos_m.y)
                        + Dd::prod(h[3], event.pos_m.z);
                    let lam = frame.wavelength(id);
                    lin.push(ests[i].map(|mut e| {
                        e.phase = e.phase - bp.phase + hr / lam;
                        e
                    }));
                }
            }
        }
        let lf = frame.with_rows(rows);
        let mut fix = combine(&lf, &lin, notes, epoch, prior, cfg, method)?;
        step = fix.event.minus(&event).norm();
        event = fix.event;
        u = fix.four_velocity;
        if step < GAUSS_NEWTON_TOLERANCE_M {
            for (r, d) in fix.sources.iter_mut().zip(&beacon_delay) {
                r.delay_s = *d;
            }
            return Ok(fix);
        }
    }
    Err(crate::frame::FrameError::NotConverged {
        iterations: MAX_GAUSS_NEWTON_STEPS,
        step_m: step,
    }
    .into())
}

/// A starting event for a frame with beacons and no prior: the central
/// body of the first beacon that has one (else the plane-wave solution
/// with the nominal directions), at the time that fits that beacon's phase.
fn initial_guess(
    frame: &NullFrame,
    ests: &[Option<PhaseEstimate>],
    epoch: ClockTime,
    cfg: &CombineConfig,
    method: SolverKind,
) -> Result<Event, SolveError> {
    let t0 = epoch.seconds_dd();
    let mut start: Option<Event> = None;
    let mut timing: Option<(usize, &crate::beacon::Beacon)> = None;
    for (i, s) in frame.sources().iter().enumerate() {
        if let (Some(b), Some(_)) = (s.as_beacon(), &ests[i]) {
            if timing.is_none() {
                timing = Some((i, b));
            }
            if start.is_none() {
                if let Some(p) = b
                    .central_point(t0)
                    .map_err(crate::frame::FrameError::from)?
                {
                    start = Some(Event {
                        ct_m: t0.mul_f64(C_M_PER_S),
                        pos_m: p,
                    });
                }
            }
        }
    }
    let Some(mut ev) = start else {
        let flat = combine(
            frame,
            ests,
            &vec![SourceNote::Used; frame.len()],
            epoch,
            None,
            cfg,
            method,
        )?;
        return Ok(flat.event);
    };
    // Slide the time until the first beacon's phase fits (its phase grows
    // at ~1/T per second).
    if let Some((i, b)) = timing {
        let want = ests[i].map_or(Dd::ZERO, |e| e.phase);
        for _ in 0..4 {
            let bp = b.phase_at(&ev).map_err(crate::frame::FrameError::from)?;
            let dt = (want - bp.phase).to_f64() * b.period_s() / bp.doppler;
            ev.ct_m = ev.ct_m.add_f64(dt * C_M_PER_S);
        }
    }
    Ok(ev)
}
