//! The fix record: what one solution says about where and when the receiver
//! was, how well that is known, and how every source contributed.

use nalgebra::{Matrix4, Vector3, Vector4};

use super::SolverKind;
use crate::frame::{Dops, Event};
use crate::source::SourceId;
use crate::time::ClockTime;

/// How trustworthy a fix is.
#[derive(Clone, Debug, PartialEq)]
pub enum FixStatus {
    /// Consistent and within the configured geometry limits.
    Ok,
    /// Usable with care; the reason says why (a failed chi-square test, an
    /// excluded source, a weak geometry).
    Degraded(String),
    /// Not to be used; the reason says why.
    Invalid(String),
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

    /// The reason ("" when ok).
    pub fn reason(&self) -> &str {
        match self {
            FixStatus::Ok => "",
            FixStatus::Degraded(r) | FixStatus::Invalid(r) => r,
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
    /// Why not, when not used.
    pub note: String,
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

    /// 1-sigma of the coordinate time, s.
    pub fn time_sigma_s(&self) -> f64 {
        self.covariance[(0, 0)].max(0.0).sqrt() / crate::source::C_M_PER_S
    }
}
