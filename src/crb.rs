//! An independent Cramér–Rao bound of a windowed fix, built straight from the
//! arrival-time measurement model. It shares no code with the solver (no
//! polynomial fit, no weighted dual, no DOP code), so comparing the solver's
//! own sigma with it checks the solver.
//!
//! **Measurement model.** Around the epoch τe the receiver's event is a
//! polynomial in its clock reading, r(τ) = Σ_{j=0..d} a_j (τ − τe)^j with
//! a_j ∈ R⁴ (ct, x, y, z). Pulse k of source N is received when
//! X_N(r(τ)) = f_N·r(τ) = k + const_N (Minkowski +,−,−,−;
//! f_N = (f0_N / c)(1, −n̂_N)). What is measured is the clock reading τ_Nk,
//! with white Gaussian noise σ_Nk. Linearised, δX = (f_N·u) δτ with
//! u = dr/dτ (by default (c, 0, 0, 0), a slow receiver), so the phase-domain
//! noise is σ_X = |f_N·u| σ_τ and ∂X_Nk/∂a_j = η f_N (τ_Nk − τe)^j. The Fisher
//! matrix is F = Σ JᵀJ / σ_X², and the bound is the r(τe) block of F⁻¹.
//!
//! **Two motion models** ([`MotionModel`]):
//! * [`MotionModel::JointWorldLine`]: one polynomial world line shared by all
//!   sources, 4(d + 1) unknowns. The bound of any unbiased estimator that
//!   knows the receiver moves on a degree-d curve.
//! * [`MotionModel::PerSourcePhase`]: each source's phase its own degree-d
//!   polynomial, tied to the others only at the epoch through
//!   X_N(τe) = f_N·r(τe): 4 + N d unknowns. This is what the window solver
//!   (and the LS rows of the PINT reference, "formal" column) estimate.
//!
//! For exactly four sources the two are the same model (b_Nj = f_N·a_j is
//! invertible). For more sources the joint bound is lower when the sources'
//! pulse times differ; with identical time patterns the Fisher matrix is a
//! Kronecker product and the two bounds coincide again.
//!
//! **Origin** ([`Origin`]): with absolute pulse numbers the phase constants
//! are known and the bound is for r(τe). With counted pulses each source has
//! an unknown constant; the bound is then for r(τe) − r(τ0), τ0 the first
//! reception, and needs the pulses of the origin window too (a second,
//! separate polynomial about τ0, as the engine fits).

use nalgebra::{DMatrix, Matrix4, Vector4};
use thiserror::Error;

use crate::arrival::Arrival;
use crate::beacon::{Beacon, BeaconError};
use crate::frame::Event;
use crate::frame::NullFrame;
use crate::solver::Alignment;
use crate::source::{Source, C_M_PER_S};
use crate::time::ClockTime;

/// A beacon's phase gradient ∂X/∂(ct, x, y, z) at `event`, cycles/m, by
/// central differences of its phase (±`step_m` along each axis): from the
/// measurement model alone, not from its analytic row nor from the solver.
pub fn beacon_gradient(
    beacon: &Beacon,
    event: &Event,
    step_m: f64,
) -> Result<Vector4<f64>, BeaconError> {
    let mut g = Vector4::zeros();
    for mu in 0..4 {
        let shifted = |h: f64| {
            let mut e = *event;
            if mu == 0 {
                e.ct_m = e.ct_m.add_f64(h);
            } else {
                e.pos_m[mu - 1] += h;
            }
            beacon.phase_at(&e).map(|p| p.phase)
        };
        g[mu] = (shifted(step_m)? - shifted(-step_m)?).to_f64() / (2.0 * step_m);
    }
    Ok(g)
}

/// Highest polynomial degree accepted (monomials beyond it are ill
/// conditioned even on a scaled abscissa).
pub const MAX_DEGREE: usize = 8;

/// Why no bound could be computed.
#[derive(Debug, Error, PartialEq)]
pub enum CrbError {
    /// The pulse lists do not match the sources.
    #[error("{got} pulse lists for {want} sources; give one list per source, in source order")]
    SourceCount {
        /// Lists given.
        got: usize,
        /// Sources given.
        want: usize,
    },
    /// A timing sigma or pulse time that cannot be used.
    #[error("source {source_index}: pulse with offset {offset_s} s and sigma {sigma_s} s; sigma must be positive and finite, the offset finite")]
    BadPulse {
        /// Index of the source.
        source_index: usize,
        /// The offending offset from the epoch, s.
        offset_s: f64,
        /// The offending sigma, s.
        sigma_s: f64,
    },
    /// An arrival names a source that is not there.
    #[error("an arrival names source {id}, but only {n} sources are given")]
    UnknownSource {
        /// The source index named.
        id: usize,
        /// Sources given.
        n: usize,
    },
    /// Degree above [`MAX_DEGREE`].
    #[error("polynomial degree {0} is above the maximum {MAX_DEGREE}")]
    DegreeTooHigh(usize),
    /// The four-velocity is not future-pointing timelike.
    #[error("four-velocity {0:?} m/s is not future-pointing timelike (need u0 > |u|)")]
    BadVelocity([f64; 4]),
    /// Fewer than four sources carry information.
    #[error("only {usable} sources have enough pulses (degree + 1 per window for the per-source model, one for the joint model); a bound needs four")]
    TooFewSources {
        /// Sources with enough pulses.
        usable: usize,
    },
    /// Origin and epoch windows share pulses.
    #[error("source {source_index}: the origin window reaches into the epoch window; the two windows must not share pulses")]
    OverlappingWindows {
        /// Index of the source.
        source_index: usize,
    },
    /// The Fisher matrix is singular.
    #[error("the pulses do not determine the degree-{0} motion model (Fisher matrix singular: too few distinct times or sources)")]
    Singular(usize),
    /// A window could not be laid out.
    #[error("window from {from_s} s to {to_s} s is not finite")]
    BadWindow {
        /// Start offset, s.
        from_s: f64,
        /// End offset, s.
        to_s: f64,
    },
}

/// One received pulse as the bound sees it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PulseReading {
    /// Clock reading minus the window's epoch, s.
    pub offset_s: f64,
    /// One-sigma noise of the clock reading, s.
    pub sigma_s: f64,
}

/// The pulses of one window, per source (source order), about its epoch.
#[derive(Clone, Debug, PartialEq)]
pub struct WindowPulses {
    /// The clock reading the polynomial is centred on (τe, or τ0 for the
    /// origin window).
    pub epoch: ClockTime,
    /// Pulses of each source.
    pub per_source: Vec<Vec<PulseReading>>,
}

impl WindowPulses {
    /// The arrivals with `from <= clock <= to` (the window solver's rule),
    /// grouped by source, about `epoch`.
    pub fn from_arrivals(
        n_sources: usize,
        arrivals: &[Arrival],
        epoch: ClockTime,
        from: ClockTime,
        to: ClockTime,
    ) -> Result<WindowPulses, CrbError> {
        let mut per_source = vec![Vec::new(); n_sources];
        for a in arrivals.iter().filter(|a| (from..=to).contains(&a.clock)) {
            let list = per_source
                .get_mut(a.source.0)
                .ok_or(CrbError::UnknownSource {
                    id: a.source.0,
                    n: n_sources,
                })?;
            list.push(PulseReading {
                offset_s: (a.clock - epoch).seconds_f64(),
                sigma_s: a.sigma_s,
            });
        }
        Ok(WindowPulses { epoch, per_source })
    }

    /// `counts[N]` pulses of source N equally spaced over
    /// [`from_s`, `to_s`] (offsets from `epoch`, both ends included; a single
    /// pulse sits mid-window), each with noise `sigma_s[N]`.
    pub fn equally_spaced(
        epoch: ClockTime,
        counts: &[usize],
        sigma_s: &[f64],
        from_s: f64,
        to_s: f64,
    ) -> Result<WindowPulses, CrbError> {
        if !(from_s.is_finite() && to_s.is_finite()) {
            return Err(CrbError::BadWindow { from_s, to_s });
        }
        if sigma_s.len() != counts.len() {
            return Err(CrbError::SourceCount {
                got: sigma_s.len(),
                want: counts.len(),
            });
        }
        let per_source = counts
            .iter()
            .zip(sigma_s)
            .map(|(&n, &s)| {
                (0..n)
                    .map(|i| PulseReading {
                        offset_s: if n == 1 {
                            0.5 * (from_s + to_s)
                        } else {
                            from_s + (to_s - from_s) * i as f64 / (n - 1) as f64
                        },
                        sigma_s: s,
                    })
                    .collect()
            })
            .collect();
        Ok(WindowPulses { epoch, per_source })
    }

    /// Pulses per source.
    pub fn counts(&self) -> Vec<usize> {
        self.per_source.iter().map(Vec::len).collect()
    }
}

/// Which motion model the bound is for (see the module documentation).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MotionModel {
    /// One degree-d world line for all sources: 4(d + 1) unknowns.
    JointWorldLine,
    /// Each source's phase its own degree-d polynomial, combined at the
    /// epoch: 4 + N d unknowns (the window solver's model).
    PerSourcePhase,
}

/// How the pulse numbers are anchored.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Origin<'a> {
    /// Absolute pulse numbers: the bound is for r(τe).
    Absolute,
    /// Counted pulses with an unknown constant per source: the bound is for
    /// r(τe) − r(τ0), τ0 the first reception; the argument holds the origin
    /// window's pulses (about τ0).
    FirstReception(&'a WindowPulses),
}

/// What the bound assumes: polynomial degree, motion model, and the
/// four-velocity that turns clock noise into phase noise.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CrbSpec {
    /// Polynomial degree d.
    pub degree: usize,
    /// Motion model.
    pub model: MotionModel,
    /// u = dr/dτ, m/s; (c, 0, 0, 0) unless told otherwise.
    pub four_velocity_m_s: Vector4<f64>,
}

/// Which window a row of the Jacobian comes from.
#[derive(Clone, Copy, PartialEq)]
enum Segment {
    Epoch,
    Origin,
}

/// Column layout of the Fisher matrix: the 4 event columns first, then the
/// epoch window's higher-order coefficients, then (relative origin only)
/// the origin window's and one phase constant per used source.
struct Layout {
    degree: usize,
    model: MotionModel,
    /// Index among used sources, per source (`None` = not used).
    slot: Vec<Option<usize>>,
    n_used: usize,
    relative: bool,
}

impl Layout {
    /// Higher-order columns per window.
    fn block(&self) -> usize {
        match self.model {
            MotionModel::JointWorldLine => 4 * self.degree,
            MotionModel::PerSourcePhase => self.n_used * self.degree,
        }
    }

    fn len(&self) -> usize {
        4 + self.block() * if self.relative { 2 } else { 1 } + self.constants()
    }

    fn constants(&self) -> usize {
        if self.relative {
            self.n_used
        } else {
            0
        }
    }

    /// Column of coefficient j >= 1 (component `mu` for the joint model).
    fn higher(&self, seg: Segment, slot: usize, j: usize, mu: usize) -> usize {
        let base = 4 + if seg == Segment::Origin {
            self.block()
        } else {
            0
        };
        match self.model {
            MotionModel::JointWorldLine => base + 4 * (j - 1) + mu,
            MotionModel::PerSourcePhase => base + self.degree * slot + (j - 1),
        }
    }

    fn constant(&self, slot: usize) -> usize {
        4 + 2 * self.block() + slot
    }

    /// The power of the time scale each natural-units column carries.
    fn power(&self, col: usize) -> i32 {
        if col < 4 || col >= 4 + self.block() * if self.relative { 2 } else { 1 } {
            return 0;
        }
        let k = (col - 4) % self.block();
        match self.model {
            MotionModel::JointWorldLine => (k / 4 + 1) as i32,
            MotionModel::PerSourcePhase => (k % self.degree + 1) as i32,
        }
    }
}

/// The Fisher matrix on scaled columns ((t / scale)^j), with its layout.
struct Assembled {
    scaled: DMatrix<f64>,
    layout: Layout,
    scale_epoch: f64,
    scale_origin: f64,
}

impl CrbSpec {
    /// Degree `degree`, `model`, slow receiver (u = (c, 0, 0, 0)).
    pub fn new(degree: usize, model: MotionModel) -> CrbSpec {
        CrbSpec {
            degree,
            model,
            four_velocity_m_s: Vector4::new(C_M_PER_S, 0.0, 0.0, 0.0),
        }
    }

    /// The same with the receiver's true four-velocity dr/dτ, m/s.
    pub fn with_four_velocity(self, u: Vector4<f64>) -> CrbSpec {
        CrbSpec {
            four_velocity_m_s: u,
            ..self
        }
    }

    /// Covariance bound of the event (ct, x, y, z) at the epoch, m²
    /// (of r(τe) − r(τ0) with [`Origin::FirstReception`]).
    pub fn event_covariance(
        &self,
        sources: &[Source],
        window: &WindowPulses,
        origin: Origin,
    ) -> Result<Matrix4<f64>, CrbError> {
        self.covariance_of(sources, None, window, origin)
    }

    /// [`CrbSpec::event_covariance`] for sources whose null covector
    /// depends on the event (beacons): `gradients[N]` = ∂X_N/∂(ct, x, y, z)
    /// at the epoch's true event, cycles/m (for a pulsar (f0/c)(1, n̂); for
    /// a beacon see [`beacon_gradient`]). The per-source phase polynomials
    /// are tied to the event only at the epoch, so only the epoch's
    /// gradient enters.
    pub fn event_covariance_with_gradients(
        &self,
        sources: &[Source],
        gradients: &[Vector4<f64>],
        window: &WindowPulses,
        origin: Origin,
    ) -> Result<Matrix4<f64>, CrbError> {
        if gradients.len() != sources.len() {
            return Err(CrbError::SourceCount {
                got: gradients.len(),
                want: sources.len(),
            });
        }
        self.covariance_of(sources, Some(gradients), window, origin)
    }

    fn covariance_of(
        &self,
        sources: &[Source],
        gradients: Option<&[Vector4<f64>]>,
        window: &WindowPulses,
        origin: Origin,
    ) -> Result<Matrix4<f64>, CrbError> {
        let a = self.assemble(sources, gradients, window, origin)?;
        let f = &a.scaled;
        // Equilibrate (the columns mix metres, scaled coefficients and
        // cycles), then a plain Cholesky inverse.
        let d: Vec<f64> = (0..f.nrows()).map(|i| 1.0 / f[(i, i)].sqrt()).collect();
        let g = DMatrix::from_fn(f.nrows(), f.ncols(), |i, k| f[(i, k)] * d[i] * d[k]);
        let inv = g
            .cholesky()
            .ok_or(CrbError::Singular(self.degree))?
            .inverse();
        let cov = Matrix4::from_fn(|i, k| inv[(i, k)] * d[i] * d[k]);
        if cov.iter().all(|v| v.is_finite()) && (0..4).all(|i| cov[(i, i)] > 0.0) {
            Ok(cov)
        } else {
            Err(CrbError::Singular(self.degree))
        }
    }

    /// The Fisher matrix in natural units: the event (m), then the epoch
    /// window's coefficients a_j (joint: j = 1..d, four components each,
    /// m/s^j; per-source: d per used source, cycles/s^j), then for a relative
    /// origin the origin window's and the phase constants (cycles). For the
    /// numeric cross-check; [`CrbSpec::event_covariance`] is what to use.
    pub fn fisher_matrix(
        &self,
        sources: &[Source],
        window: &WindowPulses,
        origin: Origin,
    ) -> Result<DMatrix<f64>, CrbError> {
        let a = self.assemble(sources, None, window, origin)?;
        let n_epoch = 4 + a.layout.block();
        let scale = |c: usize| {
            let s = if c < n_epoch {
                a.scale_epoch
            } else {
                a.scale_origin
            };
            s.powi(a.layout.power(c))
        };
        let f = &a.scaled;
        Ok(DMatrix::from_fn(f.nrows(), f.ncols(), |i, k| {
            f[(i, k)] * scale(i) * scale(k)
        }))
    }

    fn assemble(
        &self,
        sources: &[Source],
        gradients: Option<&[Vector4<f64>]>,
        window: &WindowPulses,
        origin: Origin,
    ) -> Result<Assembled, CrbError> {
        let d = self.degree;
        if d > MAX_DEGREE {
            return Err(CrbError::DegreeTooHigh(d));
        }
        let u = self.four_velocity_m_s;
        let speed = (u[1] * u[1] + u[2] * u[2] + u[3] * u[3]).sqrt();
        if !(u.iter().all(|v| v.is_finite()) && u[0] > speed) {
            return Err(CrbError::BadVelocity([u[0], u[1], u[2], u[3]]));
        }
        let origin_window = match origin {
            Origin::Absolute => None,
            Origin::FirstReception(w) => Some(w),
        };
        for w in std::iter::once(window).chain(origin_window) {
            check_window(w, sources.len())?;
        }
        if let Some(o) = origin_window {
            let shift = (window.epoch - o.epoch).seconds_f64();
            for (i, (e, p)) in window.per_source.iter().zip(&o.per_source).enumerate() {
                let first_e = e
                    .iter()
                    .map(|p| p.offset_s + shift)
                    .fold(f64::MAX, f64::min);
                let last_o = p.iter().map(|p| p.offset_s).fold(f64::MIN, f64::max);
                if last_o >= first_e {
                    return Err(CrbError::OverlappingWindows { source_index: i });
                }
            }
        }
        // Sources that carry information about the event.
        let need = match self.model {
            MotionModel::JointWorldLine => 1,
            MotionModel::PerSourcePhase => d + 1,
        };
        let mut slot = Vec::with_capacity(sources.len());
        let mut n_used = 0;
        for i in 0..sources.len() {
            let e = window.per_source[i].len();
            let ok = match origin_window {
                None => e >= need,
                Some(o) => {
                    let o = o.per_source[i].len();
                    match self.model {
                        MotionModel::JointWorldLine => e + o >= need,
                        MotionModel::PerSourcePhase => e >= need && o >= need,
                    }
                }
            };
            slot.push(ok.then(|| {
                n_used += 1;
                n_used - 1
            }));
        }
        if n_used < 4 {
            return Err(CrbError::TooFewSources { usable: n_used });
        }
        let layout = Layout {
            degree: d,
            model: self.model,
            slot,
            n_used,
            relative: origin_window.is_some(),
        };
        let span = |w: &WindowPulses| {
            let s = w
                .per_source
                .iter()
                .flatten()
                .map(|p| p.offset_s.abs())
                .fold(0.0, f64::max);
            if s > 0.0 {
                s
            } else {
                1.0
            }
        };
        let scale_epoch = span(window);
        let scale_origin = origin_window.map_or(1.0, span);
        let mut f = DMatrix::<f64>::zeros(layout.len(), layout.len());
        let mut row: Vec<(usize, f64)> = Vec::with_capacity(4 * (d + 1) + 1);
        let windows = std::iter::once((Segment::Epoch, window, scale_epoch))
            .chain(origin_window.map(|w| (Segment::Origin, w, scale_origin)));
        for (seg, w, scale) in windows {
            for (i, src) in sources.iter().enumerate() {
                let Some(s) = layout.slot[i] else { continue };
                // eta f_N = (f0 / c)(1, nhat); f_N . u = (f0 / c)(u0 + nhat . u).
                let k = src.spin.f0_hz.to_f64() / C_M_PER_S;
                let nhat = src.nhat();
                let v = match gradients {
                    Some(g) => g[i],
                    None => Vector4::new(k, k * nhat.x, k * nhat.y, k * nhat.z),
                };
                let fu = v.dot(&u);
                for p in &w.per_source[i] {
                    let sigma_x = fu * p.sigma_s;
                    let wgt = 1.0 / (sigma_x * sigma_x);
                    let t = p.offset_s / scale;
                    row.clear();
                    if seg == Segment::Epoch {
                        row.extend((0..4).map(|mu| (mu, v[mu])));
                    }
                    let mut tj = 1.0;
                    for j in 1..=d {
                        tj *= t;
                        match self.model {
                            MotionModel::JointWorldLine => row.extend(
                                (0..4).map(|mu| (layout.higher(seg, s, j, mu), v[mu] * tj)),
                            ),
                            MotionModel::PerSourcePhase => {
                                row.push((layout.higher(seg, s, j, 0), tj))
                            }
                        }
                    }
                    if layout.relative {
                        row.push((layout.constant(s), -1.0));
                    }
                    for &(a, ga) in &row {
                        for &(b, gb) in &row {
                            f[(a, b)] += wgt * ga * gb;
                        }
                    }
                }
            }
        }
        Ok(Assembled {
            scaled: f,
            layout,
            scale_epoch,
            scale_origin,
        })
    }
}

fn check_window(w: &WindowPulses, n_sources: usize) -> Result<(), CrbError> {
    if w.per_source.len() != n_sources {
        return Err(CrbError::SourceCount {
            got: w.per_source.len(),
            want: n_sources,
        });
    }
    for (i, list) in w.per_source.iter().enumerate() {
        if let Some(p) = list
            .iter()
            .find(|p| !(p.offset_s.is_finite() && p.sigma_s.is_finite() && p.sigma_s > 0.0))
        {
            return Err(CrbError::BadPulse {
                source_index: i,
                offset_s: p.offset_s,
                sigma_s: p.sigma_s,
            });
        }
    }
    Ok(())
}

/// Convenience for equally spaced pulses: the per-source (window solver's)
/// bound for `pulses[N]` receptions of each source spread evenly over the
/// window with noise `sigma_t_s[N]`, absolute pulse numbers, the epoch
/// placed by `alignment`. The bound does not depend on the window's length
/// (only on where the epoch sits in it), so a 2-s window is laid out.
/// Sources with fewer than degree + 1 pulses are left out.
pub fn window_crb(
    frame: &NullFrame,
    sigma_t_s: &[f64],
    pulses: &[usize],
    degree: usize,
    alignment: Alignment,
) -> Result<Matrix4<f64>, CrbError> {
    let (from_s, to_s) = match alignment {
        Alignment::Centred => (-1.0, 1.0),
        Alignment::Trailing => (-2.0, 0.0),
    };
    let w = WindowPulses::equally_spaced(ClockTime::ZERO, pulses, sigma_t_s, from_s, to_s)?;
    CrbSpec::new(degree, MotionModel::PerSourcePhase).event_covariance(
        frame.sources(),
        &w,
        Origin::Absolute,
    )
}

/// RMS 3-D position of a covariance, m.
pub fn rms_position(cov: &Matrix4<f64>) -> f64 {
    (cov[(1, 1)] + cov[(2, 2)] + cov[(3, 3)]).max(0.0).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::source::{paper_quartet, six_msp_set};
    use nalgebra::{Matrix4, Vector3};
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    /// Rows (1, nhat): the unit geometry.
    fn geometry(sources: &[Source]) -> DMatrix<f64> {
        DMatrix::from_fn(sources.len(), 4, |i, k| {
            if k == 0 {
                1.0
            } else {
                sources[i].nhat()[k - 1]
            }
        })
    }

    /// (A^T A)^-1 by a plain inverse.
    fn unit_cov(sources: &[Source]) -> Matrix4<f64> {
        let a = geometry(sources);
        let ata = a.transpose() * &a;
        let inv = ata.try_inverse().unwrap();
        Matrix4::from_fn(|i, k| inv[(i, k)])
    }

    fn rel_diff(a: &Matrix4<f64>, b: &Matrix4<f64>) -> f64 {
        (a - b).abs().max() / b.abs().max()
    }

    fn absolute(spec: CrbSpec, s: &[Source], w: &WindowPulses) -> Matrix4<f64> {
        spec.event_covariance(s, w, Origin::Absolute).unwrap()
    }

    fn uniform(n_src: usize, n: usize, sigma: f64, from: f64, to: f64) -> WindowPulses {
        WindowPulses::equally_spaced(
            ClockTime::ZERO,
            &vec![n; n_src],
            &vec![sigma; n_src],
            from,
            to,
        )
        .unwrap()
    }

    /// Different random pulse times and sigmas per source.
    fn random_window(n_src: usize, seed: u64, from: f64, to: f64) -> WindowPulses {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let per_source = (0..n_src)
            .map(|i| {
                (0..30 + 7 * i)
                    .map(|_| PulseReading {
                        offset_s: rng.random_range(from..to),
                        sigma_s: rng.random_range(0.5e-9..2e-9),
                    })
                    .collect()
            })
            .collect();
        WindowPulses {
            epoch: ClockTime::ZERO,
            per_source,
        }
    }

    fn moving() -> Vector4<f64> {
        let v = Vector3::<f64>::new(2.9e4, -1.1e4, 6.0e3);
        let g = 1.0 / (1.0 - v.norm_squared() / (C_M_PER_S * C_M_PER_S)).sqrt();
        Vector4::new(g * C_M_PER_S, g * v.x, g * v.y, g * v.z)
    }

    #[test]
    fn single_pulse_pair_degree_0_is_half_the_unit_covariance() {
        // Two pulses per source, constant event: F = sum 2 (1, nhat)(1, nhat)^T / (c sigma)^2.
        let q = paper_quartet();
        let sigma = 1e-9;
        let w = uniform(4, 2, sigma, -1e-3, 1e-3);
        let want = unit_cov(&q) * (C_M_PER_S * sigma).powi(2) / 2.0;
        for model in [MotionModel::JointWorldLine, MotionModel::PerSourcePhase] {
            let cov = absolute(CrbSpec::new(0, model), &q, &w);
            assert!(rel_diff(&cov, &want) < 1e-9, "{model:?}");
            // reference.md's geometry table: PDOP 162.54 for these four.
            let pdop = rms_position(&cov) / (C_M_PER_S * sigma / 2f64.sqrt());
            assert!((pdop / 162.54 - 1.0).abs() < 1e-4, "PDOP {pdop}");
        }
        let frame = NullFrame::new(q.clone()).unwrap();
        let conv = window_crb(&frame, &[sigma; 4], &[2; 4], 0, Alignment::Centred).unwrap();
        assert!(rel_diff(&conv, &want) < 1e-9);
    }

    #[test]
    fn bound_shrinks_as_one_over_root_n() {
        let q = paper_quartet();
        for model in [MotionModel::JointWorldLine, MotionModel::PerSourcePhase] {
            let spec = CrbSpec::new(2, model);
            let a = rms_position(&absolute(spec, &q, &uniform(4, 100, 1e-6, -1.0, 1.0)));
            let b = rms_position(&absolute(spec, &q, &uniform(4, 400, 1e-6, -1.0, 1.0)));
            assert!((a / b - 2.0).abs() < 0.02, "{model:?}: {}", a / b);
            // Each pulse received four times: exactly half.
            let w = random_window(4, 3, -1.0, 1.0);
            let mut w4 = w.clone();
            for l in w4.per_source.iter_mut() {
                *l = l.iter().flat_map(|p| [*p; 4]).collect();
            }
            let r = rms_position(&absolute(spec, &q, &w)) / rms_position(&absolute(spec, &q, &w4));
            assert!((r - 2.0).abs() < 1e-9, "{model:?}: {r}");
        }
    }

    #[test]
    fn trailing_is_worse_than_centred_by_the_degree_1_closed_form() {
        // n equally spaced pulses, degree 1: variance factor 1/n at the
        // window's middle, 1/n + 3(n-1)/(n(n+1)) at its end.
        let q = paper_quartet();
        let (n, sigma) = (100usize, 1e-9);
        let nf = n as f64;
        let unit = unit_cov(&q) * (C_M_PER_S * sigma).powi(2);
        for model in [MotionModel::JointWorldLine, MotionModel::PerSourcePhase] {
            let spec = CrbSpec::new(1, model);
            let c = absolute(spec, &q, &uniform(4, n, sigma, -1.0, 1.0));
            let t = absolute(spec, &q, &uniform(4, n, sigma, -2.0, 0.0));
            assert!(rel_diff(&c, &(unit / nf)) < 1e-9, "{model:?}");
            let g = 1.0 / nf + 3.0 * (nf - 1.0) / (nf * (nf + 1.0));
            // The joint 8 x 8 Fisher matrix of this geometry has condition
            // ~1e7 off-centre: 1e-8 is its rounding.
            assert!(rel_diff(&t, &(unit * g)) < 1e-8, "{model:?}");
            assert!(rms_position(&t) > 1.9 * rms_position(&c));
        }
    }

    #[test]
    fn joint_and_per_source_models_agree_for_four_sources() {
        let q = paper_quartet();
        let w = random_window(4, 7, -1.3, 0.8);
        for d in [1, 2, 3] {
            let j = absolute(
                CrbSpec::new(d, MotionModel::JointWorldLine).with_four_velocity(moving()),
                &q,
                &w,
            );
            let p = absolute(
                CrbSpec::new(d, MotionModel::PerSourcePhase).with_four_velocity(moving()),
                &q,
                &w,
            );
            assert!(rel_diff(&j, &p) < 1e-9, "degree {d}: {}", rel_diff(&j, &p));
        }
    }

    #[test]
    fn joint_model_is_lower_for_six_sources_unless_their_pulse_times_coincide() {
        let six = six_msp_set();
        let j = CrbSpec::new(2, MotionModel::JointWorldLine);
        let p = CrbSpec::new(2, MotionModel::PerSourcePhase);
        // Different pulse times per source: the shared world line helps.
        let w = random_window(6, 9, -1.0, 1.0);
        let (cj, cp) = (absolute(j, &six, &w), absolute(p, &six, &w));
        let gap = (cp - cj).symmetric_eigenvalues();
        assert!(gap.min() > -1e-9 * cp.abs().max(), "{gap}");
        let ratio = rms_position(&cp) / rms_position(&cj);
        assert!(ratio > 1.0, "per-source / joint = {ratio}");
        // Four sources seen only before the epoch, two around it.
        let mut w = uniform(6, 50, 1e-9, -1.0, 1.0);
        for l in w.per_source.iter_mut().take(4) {
            *l = uniform(1, 50, 1e-9, -2.0, 0.0).per_source.remove(0);
        }
        let (cj, cp) = (absolute(j, &six, &w), absolute(p, &six, &w));
        let ratio = rms_position(&cp) / rms_position(&cj);
        assert!(ratio > 1.01, "per-source / joint = {ratio}");
        // The same times for every source: F is a Kronecker product and the
        // two bounds coincide.
        let w = uniform(6, 50, 1e-9, -1.0, 1.0);
        let (cj, cp) = (absolute(j, &six, &w), absolute(p, &six, &w));
        assert!(rel_diff(&cj, &cp) < 1e-9, "{}", rel_diff(&cj, &cp));
    }

    /// The clock reading (offset from the epoch) at which the straight world
    /// line a0 + a1 t sees phase `phase`, by Newton iteration on the exact
    /// reception condition f . r(t) = phase.
    fn reception(f: &Vector4<f64>, a0: &Vector4<f64>, a1: &Vector4<f64>, phase: f64) -> f64 {
        let dot = |v: &Vector4<f64>| f[0] * v[0] - f[1] * v[1] - f[2] * v[2] - f[3] * v[3];
        let mut t = 0.0;
        for _ in 0..50 {
            let g = dot(a0) + dot(a1) * t - phase;
            let step = g / dot(a1);
            t -= step;
            if step.abs() < 1e-19 {
                break;
            }
        }
        t
    }

    #[test]
    fn fisher_matches_finite_differences_of_the_exact_reception_condition() {
        let q = paper_quartet();
        let sigma = 1e-9;
        let a0 = Vector4::new(0.0, 1.5e3, -2.0e3, 7.0e2);
        let a1 = moving();
        let params = |a0: &Vector4<f64>, a1: &Vector4<f64>| {
            let mut v = [0.0; 8];
            v[..4].copy_from_slice(a0.as_slice());
            v[4..].copy_from_slice(a1.as_slice());
            v
        };
        let theta = params(&a0, &a1);
        // Pulse numbers received within +-20 ms of the epoch.
        let mut per_source = Vec::new();
        let mut grads: Vec<[f64; 8]> = Vec::new();
        for (n, s) in q.iter().enumerate() {
            let k = s.spin.f0_hz.to_f64() / C_M_PER_S;
            let nv = s.propagation();
            let f = Vector4::new(k, k * nv.x, k * nv.y, k * nv.z);
            let c = 0.137 + 0.21 * n as f64;
            let phase_at = |t: f64| {
                let r = a0 + a1 * t;
                f[0] * r[0] - f[1] * r[1] - f[2] * r[2] - f[3] * r[3]
            };
            let (lo, hi) = ((phase_at(-0.02) - c).ceil(), (phase_at(0.02) - c).floor());
            let mut list = Vec::new();
            let mut pulse = lo;
            while pulse <= hi {
                let t_of = |th: &[f64; 8]| {
                    let b0 = Vector4::new(th[0], th[1], th[2], th[3]);
                    let b1 = Vector4::new(th[4], th[5], th[6], th[7]);
                    reception(&f, &b0, &b1, pulse + c)
                };
                list.push(PulseReading {
                    offset_s: t_of(&theta),
                    sigma_s: sigma,
                });
                let mut g = [0.0; 8];
                for (i, gi) in g.iter_mut().enumerate() {
                    let h = if i < 4 { 1.0 } else { 1.0e3 };
                    let (mut up, mut dn) = (theta, theta);
                    up[i] += h;
                    dn[i] -= h;
                    *gi = (t_of(&up) - t_of(&dn)) / (2.0 * h);
                }
                grads.push(g);
                pulse += 1.0;
            }
            per_source.push(list);
        }
        assert!(grads.len() > 40, "{} pulses", grads.len());
        let fd = DMatrix::from_fn(8, 8, |i, k| {
            grads.iter().map(|g| g[i] * g[k]).sum::<f64>() / (sigma * sigma)
        });
        let w = WindowPulses {
            epoch: ClockTime::ZERO,
            per_source,
        };
        let an = CrbSpec::new(1, MotionModel::JointWorldLine)
            .with_four_velocity(a1)
            .fisher_matrix(&q, &w, Origin::Absolute)
            .unwrap();
        // Compare on the analytic matrix's own scale (the a1 block is ~t^2
        // times smaller than the a0 block).
        let d: Vec<f64> = (0..8).map(|i| 1.0 / an[(i, i)].sqrt()).collect();
        let worst = (0..8)
            .flat_map(|i| (0..8).map(move |k| (i, k)))
            .map(|(i, k)| ((fd[(i, k)] - an[(i, k)]) * d[i] * d[k]).abs())
            .fold(0.0, f64::max);
        assert!(worst < 1e-6, "worst normalised difference {worst:e}");
    }

    #[test]
    fn relative_origin_adds_the_origin_windows_uncertainty() {
        let q = paper_quartet();
        let epoch = ClockTime::from_seconds_f64(100.0).unwrap();
        let mut origin = random_window(4, 21, 0.0, 2.0);
        origin.epoch = ClockTime::ZERO;
        let mut w = random_window(4, 22, -1.0, 1.0);
        w.epoch = epoch;
        for d in [1, 2] {
            // Per source with four sources: the phase differences are
            // independent, so the covariances add.
            let p = CrbSpec::new(d, MotionModel::PerSourcePhase);
            let rel = p
                .event_covariance(&q, &w, Origin::FirstReception(&origin))
                .unwrap();
            let sum = absolute(p, &q, &w) + absolute(p, &q, &origin);
            assert!(rel_diff(&rel, &sum) < 1e-9, "degree {d}");
            // Joint: never better than knowing the constants.
            let j = CrbSpec::new(d, MotionModel::JointWorldLine);
            let rel = j
                .event_covariance(&q, &w, Origin::FirstReception(&origin))
                .unwrap();
            let gap = (rel - absolute(j, &q, &w)).symmetric_eigenvalues();
            assert!(gap.min() > 0.0, "{gap}");
        }
        // Windows that share pulses are refused.
        let mut late = origin.clone();
        late.epoch = ClockTime::from_seconds_f64(99.5).unwrap();
        assert!(matches!(
            CrbSpec::new(1, MotionModel::PerSourcePhase).event_covariance(
                &q,
                &w,
                Origin::FirstReception(&late)
            ),
            Err(CrbError::OverlappingWindows { .. })
        ));
    }

    #[test]
    fn bad_input_is_refused_with_a_reason() {
        let q = paper_quartet();
        let spec = CrbSpec::new(1, MotionModel::PerSourcePhase);
        let w = uniform(3, 10, 1e-9, -1.0, 1.0);
        assert_eq!(
            spec.event_covariance(&q, &w, Origin::Absolute),
            Err(CrbError::SourceCount { got: 3, want: 4 })
        );
        let mut w = uniform(4, 10, 1e-9, -1.0, 1.0);
        w.per_source[2][3].sigma_s = 0.0;
        assert!(matches!(
            spec.event_covariance(&q, &w, Origin::Absolute),
            Err(CrbError::BadPulse {
                source_index: 2,
                ..
            })
        ));
        // One source with a single pulse cannot fit a line.
        let w =
            WindowPulses::equally_spaced(ClockTime::ZERO, &[10, 10, 1, 10], &[1e-9; 4], -1.0, 1.0)
                .unwrap();
        assert_eq!(
            spec.event_covariance(&q, &w, Origin::Absolute),
            Err(CrbError::TooFewSources { usable: 3 })
        );
        // All pulses at one time do not determine a velocity.
        let w = uniform(4, 10, 1e-9, 0.5, 0.5);
        assert_eq!(
            CrbSpec::new(1, MotionModel::JointWorldLine).event_covariance(&q, &w, Origin::Absolute),
            Err(CrbError::Singular(1))
        );
        let w = uniform(4, 10, 1e-9, -1.0, 1.0);
        let fast = spec.with_four_velocity(Vector4::new(1.0, 2.0, 0.0, 0.0));
        assert!(matches!(
            fast.event_covariance(&q, &w, Origin::Absolute),
            Err(CrbError::BadVelocity(_))
        ));
        assert_eq!(
            CrbSpec::new(9, MotionModel::JointWorldLine).event_covariance(&q, &w, Origin::Absolute),
            Err(CrbError::DegreeTooHigh(9))
        );
    }
}
