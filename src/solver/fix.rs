//! The fix record: what one solution says about where and when the receiver
//! was, how well that is known, and how every source contributed.

use nalgebra::{Matrix4, Vector3, Vector4};

use super::{EstimateError, SolverKind};
use crate::frame::{Dops, Event, NullFrame};
use crate::source::SourceId;
use crate::time::ClockTime;

/// How trustworthy a fix is. The reasons are typed; their text is made at
/// the message boundary ([`Fix::status_reason`]).
#[derive(Clone, Debug, PartialEq)]
pub enum FixStatus {
    /// Consistent and within the configured geometry limits.
    Ok,
    /// Usable with care, for these reasons.
    Degraded(Vec<Degradation>),
    /// Not to be used, for this reason.
    Invalid(Invalidity),
}

/// Why a fix is usable only with care.
#[derive(Clone, Debug, PartialEq)]
pub enum Degradation {
    /// This source's own phase fit failed its chi-square test; it was left
    /// out.
    FitExcluded(SourceId),
    /// Leaving this source out repaired the geometric chi-square test.
    GeometryExcluded(SourceId),
    /// This source of the frame has no phase at this epoch (its note says
    /// why).
    Missing(SourceId),
    /// The whole fit fails its chi-square test: the data do not fit the
    /// model.
    Chi2 {
        /// Chi-square.
        chi2: f64,
        /// The test's threshold.
        threshold: f64,
        /// Degrees of freedom.
        dof: usize,
    },
    /// The geometry is weak (GDOP above the warning level).
    WeakGeometry {
        /// The GDOP.
        gdop: f64,
    },
    /// The receiver clock stepped inside this fix's data span: every source
    /// slipped (or was renumbered) together and was re-anchored from the
    /// step (see [`crate::solver::reanchor::clock_step`]).
    ClockStep {
        /// The first reading after the step seen.
        at: ClockTime,
        /// The step, s (the clock reads this much more than before).
        by_s: f64,
    },
}

/// Why a fix must not be used.
#[derive(Clone, Debug, PartialEq)]
pub enum Invalidity {
    /// GDOP above `solver.max_gdop`.
    GdopAboveLimit {
        /// The GDOP.
        gdop: f64,
        /// The limit.
        limit: f64,
    },
    /// Fewer sources used than `solver.min_sources`.
    TooFewSources {
        /// Sources used.
        used: usize,
        /// The minimum.
        min: usize,
    },
}

impl std::fmt::Display for Invalidity {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Invalidity::GdopAboveLimit { gdop, limit } => {
                write!(f, "GDOP {gdop:.0} above the limit {limit:.0}")
            }
            Invalidity::TooFewSources { used, min } => {
                write!(f, "only {used} sources used; solver.min_sources = {min}")
            }
        }
    }
}

impl FixStatus {
    /// Short label: `ok`, `degraded` or `invalid`.
    pub fn label(&self) -> &'static str {
        match self {
            FixStatus::Ok => "ok",
            FixStatus::Degraded(_) => "degraded",
            FixStatus::Invalid(_) => "invalid",
        }
    }

    /// The clock step inside the fix's data span, if any.
    pub fn clock_step(&self) -> Option<(ClockTime, f64)> {
        match self {
            FixStatus::Degraded(why) => why.iter().find_map(|d| match d {
                Degradation::ClockStep { at, by_s } => Some((*at, *by_s)),
                _ => None,
            }),
            _ => None,
        }
    }

    /// Marks a fix whose data span holds a clock step (an invalid fix stays
    /// invalid).
    pub fn add_clock_step(&mut self, at: ClockTime, by_s: f64) {
        let d = Degradation::ClockStep { at, by_s };
        match self {
            FixStatus::Ok => *self = FixStatus::Degraded(vec![d]),
            FixStatus::Degraded(why) => why.push(d),
            FixStatus::Invalid(_) => {}
        }
    }

    /// Whether a chi-square test failed: the whole fit's, or a source's
    /// that excluded it.
    pub fn failed_chi2(&self) -> bool {
        matches!(self, FixStatus::Degraded(why) if why.iter().any(|d| matches!(
            d,
            Degradation::Chi2 { .. } | Degradation::FitExcluded(_) | Degradation::GeometryExcluded(_)
        )))
    }
}

/// Why a source did or did not enter a fix.
#[derive(Clone, Debug, PartialEq)]
pub enum SourceNote {
    /// It entered the solution.
    Used,
    /// Left out before estimation: stale, reset (unanchored) or excluded.
    NotUsable,
    /// Its phase could not be estimated at this epoch.
    NoPhase(EstimateError),
    /// Excluded: its own phase fit failed its chi-square test.
    FitExcluded {
        /// Its fit's chi-square.
        chi2: f64,
        /// The threshold.
        threshold: f64,
        /// Degrees of freedom.
        dof: usize,
    },
    /// Excluded: leaving it out repaired the geometric chi-square test.
    GeometryExcluded {
        /// Geometric chi-square with it.
        before: f64,
        /// Without it.
        after: f64,
    },
    /// Silent as expected: predicted hidden (set, behind a body, near the
    /// Sun). Not a degradation.
    Occulted(crate::visibility::OccultReason),
    /// Kept out by RAIM hysteresis: it failed its chi-square test in
    /// `exclude_after` consecutive fixes, and has passed `passes` of the
    /// `readmit_after` in a row it needs to come back.
    RaimExcluded {
        /// solver.raim.exclude_after.
        exclude_after: u32,
        /// Passes in a row so far.
        passes: u32,
        /// solver.raim.readmit_after.
        readmit_after: u32,
    },
}

impl std::fmt::Display for SourceNote {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            SourceNote::Used => f.write_str("used"),
            SourceNote::NotUsable => f.write_str("not usable (stale, reset or excluded)"),
            SourceNote::NoPhase(e) => write!(f, "{e}"),
            SourceNote::FitExcluded {
                chi2,
                threshold,
                dof,
            } => write!(
                f,
                "excluded: its phase fit chi2 {chi2:.1} exceeds {threshold:.1} (dof {dof})"
            ),
            SourceNote::GeometryExcluded { before, after } => write!(
                f,
                "excluded: leaving it out brings the geometric chi2 from {before:.1} to {after:.1}"
            ),
            SourceNote::Occulted(why) => write!(f, "occulted: {why}"),
            SourceNote::RaimExcluded {
                exclude_after,
                passes,
                readmit_after,
            } => write!(
                f,
                "excluded by RAIM after {exclude_after} consecutive chi2 failures; {passes} of the {readmit_after} passes in a row that readmit it"
            ),
        }
    }
}

/// Where a fix's coordinates have their origin.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Origin {
    /// The timing model's: absolute pulse numbers give the event in the
    /// frame where the sources are at rest (the barycentre, for pulsars).
    Absolute,
    /// The receiver's own first reception event (counted pulses: the
    /// paper's self-positioning), at this clock reading.
    FirstReception {
        /// Receiver clock reading of the first reception.
        clock: ClockTime,
    },
}

/// One source's part in a fix (residuals in metres of range, c·T·cycles).
#[derive(Clone, Debug, PartialEq)]
pub struct SourceResidual {
    /// The source.
    pub source: SourceId,
    /// Whether it entered the solution.
    pub used: bool,
    /// Why it was (not) used.
    pub note: SourceNote,
    /// Range residual against the a-priori state (the previous fix carried
    /// forward along its 4-velocity), m; `None` for the first fix.
    pub prefit_m: Option<f64>,
    /// Range residual against this fix, m (zero for exactly four sources).
    pub postfit_m: f64,
    /// Post-fit residual divided by the source's range sigma.
    pub normalized: f64,
    /// Range sigma of this source's phase estimate, m.
    pub sigma_m: f64,
    /// Pulses that entered its phase estimate.
    pub pulses_in_window: usize,
    /// Chi-square of its per-source phase fit (0 for the octets).
    pub fit_chi2: f64,
    /// Degrees of freedom of that fit.
    pub fit_dof: usize,
    /// Gravitational light delay applied to this source at the fix's event,
    /// s (0 in flat spacetime; [`crate::solver::combine_propagated`]).
    pub delay_s: f64,
}

/// One navigation solution.
#[derive(Clone, Debug, PartialEq)]
pub struct Fix {
    /// The epoch, as a reading of the receiver clock.
    pub epoch: ClockTime,
    /// The event (ct, x, y, z), m, ICRS axes, in the frame where the sources
    /// are at rest. With absolute pulse numbers it is absolute in the timing
    /// model's frame; with counted pulses its origin is the first reception.
    pub event: Event,
    /// 4-velocity dr/dtau_clock, m/s (its Minkowski norm is c when the clock
    /// keeps proper time).
    pub four_velocity: Vector4<f64>,
    /// Coordinate velocity dx/dt, m/s.
    pub velocity_mps: Vector3<f64>,
    /// Implied clock-rate error |u|/c - 1 (0 for a perfect proper-time clock).
    pub clock_rate: f64,
    /// Covariance of (ct, x, y, z), m^2, propagated from the timing sigmas.
    pub covariance: Matrix4<f64>,
    /// Covariance of the 4-velocity, (m/s)^2.
    pub velocity_covariance: Matrix4<f64>,
    /// Unit dilution of precision of the sources used.
    pub dops: Dops,
    /// Per-source contributions, in frame order.
    pub sources: Vec<SourceResidual>,
    /// Chi-square over the per-source fits and the geometric combination.
    pub chi2: f64,
    /// Its degrees of freedom.
    pub dof: usize,
    /// Status with reason.
    pub status: FixStatus,
    /// Solver that made it (`octet`, `octet-grid` or `window`).
    pub method: SolverKind,
    /// Where the coordinates have their origin (stamped by the navigator,
    /// which decides it; solvers leave [`Origin::Absolute`]).
    pub origin: Origin,
}

impl Fix {
    /// Number of sources used.
    pub fn n_used(&self) -> usize {
        self.sources.iter().filter(|s| s.used).count()
    }

    /// 1-sigma of x, y, z, m.
    pub fn position_sigma(&self) -> Vector3<f64> {
        Vector3::new(
            self.covariance[(1, 1)].max(0.0).sqrt(),
            self.covariance[(2, 2)].max(0.0).sqrt(),
            self.covariance[(3, 3)].max(0.0).sqrt(),
        )
    }

    /// The status reason as text, with the frame's source names ("" when
    /// ok): the one place where a status becomes prose.
    pub fn status_reason(&self, frame: &NullFrame) -> String {
        let name = |id: SourceId| {
            frame
                .sources()
                .get(id.0)
                .map_or_else(|| format!("#{}", id.0), |s| s.name.clone())
        };
        match &self.status {
            FixStatus::Ok => String::new(),
            FixStatus::Invalid(why) => why.to_string(),
            FixStatus::Degraded(why) => why
                .iter()
                .map(|d| match d {
                    Degradation::FitExcluded(id) => format!("{} excluded (fit chi2)", name(*id)),
                    Degradation::GeometryExcluded(id) => format!("{} excluded (chi2)", name(*id)),
                    Degradation::Missing(id) => {
                        let note = self
                            .sources
                            .get(id.0)
                            .map_or(String::new(), |s| s.note.to_string());
                        format!("{} missing ({note})", name(*id))
                    }
                    Degradation::Chi2 {
                        chi2,
                        threshold,
                        dof,
                    } => format!(
                        "chi2 {chi2:.1} exceeds {threshold:.1} for {dof} dof: the data do not fit the model"
                    ),
                    Degradation::WeakGeometry { gdop } => {
                        format!("weak geometry: GDOP {gdop:.0}")
                    }
                    Degradation::ClockStep { at, by_s } => format!(
                        "receiver clock stepped by {by_s:+.9} s near clock {:.6} s; every source re-anchored from the step",
                        at.seconds_f64()
                    ),
                })
                .collect::<Vec<_>>()
                .join("; "),
        }
    }

    /// 1-sigma of the coordinate time, s.
    pub fn time_sigma_s(&self) -> f64 {
        self.covariance[(0, 0)].max(0.0).sqrt() / crate::source::C_M_PER_S
    }
}
