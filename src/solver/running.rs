//! The sliding-window fit at O(degree²) per fix whatever the window: per
//! source, the weighted moment sums of the normal equations are kept as
//! pulses enter and leave the window, instead of refitting every pulse of
//! the window at every fix ([`WindowSolver::estimate`], kept as the
//! reference the tests compare against).
//!
//! For one source the sums are Σ w t^k, Σ w y t^k and Σ w y², with w = 1/σ²,
//! t = τ - t_ref the clock reading from a reference and y = count - L(τ) the
//! count less a straight line L. At each fix the reference is moved to the
//! epoch and the line to the refit's detrending line (through the window's
//! first pulse, at its end-to-end rate); both moves are exact linear maps
//! of the sums (binomial for t, affine for y), so y is then the refit's
//! ordinate z and t / scale its abscissa u. The sums are double-double:
//! removals cancel additions, and Σ w y² cancels against the fitted part
//! when the chi-square is formed. They are rebuilt from the pulses when the
//! history changed in a way the append/prune bookkeeping cannot follow (a
//! re-count after a slip, a reset, a late pulse inserted inside the
//! covered range) and after every [`REBUILD_AFTER_WINDOWS`] windows' worth
//! of removals, which bounds the rounding left over by removals.

use std::sync::{Mutex, PoisonError};

use super::polyfit::{FitError, PolyFit, MAX_DEGREE};
use super::window::WindowSolver;
use super::{
    combine_phases, per_source, Alignment, CombineConfig, EstimateError, Fix, PhaseEstimate, Prior,
    SolveError, Solver, SolverKind,
};
use crate::dd::Dd;
use crate::frame::NullFrame;
use crate::gravity::Propagation;
use crate::time::{ClockDuration, ClockTime};
use crate::tracker::{PulseStore, TrackedPulse};

/// Moments Σ w t^k kept, k < this (2·degree at most, and 2 for the re-line).
const T_MOMENTS: usize = 2 * MAX_DEGREE + 1;
/// Moments Σ w y t^k kept, k < this.
const Y_MOMENTS: usize = MAX_DEGREE + 1;
/// The sums are rebuilt from the pulses after this many windows' worth of
/// removals (costs 1/64 of the additions; keeps removal rounding from
/// accumulating over an unbounded stream).
pub const REBUILD_AFTER_WINDOWS: usize = 64;
/// Attoseconds per second (exact in f64).
const AS_PER_S: f64 = 1e18;

/// The straight line the ordinate is measured from:
/// L(τ) = count + rate·(τ - clock).
#[derive(Clone, Copy, Debug, PartialEq)]
struct Line {
    clock: ClockTime,
    count: i64,
    rate: f64,
}

/// Which pulses the sums hold: a contiguous run of the history, recognised
/// again by its two ends and its length.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Covered {
    first: TrackedPulse,
    last: TrackedPulse,
    n: usize,
}

/// One source's running sums.
#[derive(Clone, Debug)]
pub struct WindowSums {
    degree: usize,
    t_ref: ClockTime,
    line: Line,
    /// Σ w t^k.
    tm: [Dd; T_MOMENTS],
    /// Σ w y t^k.
    ym: [Dd; Y_MOMENTS],
    /// Σ w y².
    yy: Dd,
    covered: Option<Covered>,
    removed_since_rebuild: usize,
    /// 1e-18 in double-double (attoseconds to seconds).
    s_per_as: Dd,
    /// The line's rate per attosecond, `line.rate` · 1e-18.
    rate_per_as: Dd,
    /// Rebuilds so far (for tests and diagnostics).
    rebuilds: u64,
}

impl Default for WindowSums {
    fn default() -> Self {
        WindowSums::new()
    }
}

impl WindowSums {
    /// Empty sums (the first fix builds them).
    pub fn new() -> WindowSums {
        WindowSums {
            degree: 0,
            t_ref: ClockTime::ZERO,
            line: Line {
                clock: ClockTime::ZERO,
                count: 0,
                rate: 0.0,
            },
            tm: [Dd::ZERO; T_MOMENTS],
            ym: [Dd::ZERO; Y_MOMENTS],
            yy: Dd::ZERO,
            covered: None,
            removed_since_rebuild: 0,
            s_per_as: Dd::ONE / Dd::from_f64(AS_PER_S),
            rate_per_as: Dd::ZERO,
            rebuilds: 0,
        }
    }

    /// How many times the sums were rebuilt from the pulses.
    pub fn rebuilds(&self) -> u64 {
        self.rebuilds
    }

    fn n_t(&self) -> usize {
        (2 * self.degree).max(2) + 1
    }

    fn n_y(&self) -> usize {
        self.degree.max(1) + 1
    }

    fn seconds_dd(&self, d: ClockDuration) -> Dd {
        Dd::from_i128(d.attos()) * self.s_per_as
    }

    /// The phase estimate of `solver`'s window at `epoch` from history `h`
    /// (equal to [`WindowSolver::estimate`] to rounding).
    pub fn estimate(
        &mut self,
        solver: &WindowSolver,
        h: &PulseStore,
        epoch: ClockTime,
    ) -> Result<PhaseEstimate, EstimateError> {
        let degree = solver.degree;
        let (from, to) = solver.window(epoch);
        let a = h.partition_by_clock(|c| c < from);
        let b = h.partition_by_clock(|c| c <= to).max(a);
        let n = b - a;
        if n < degree + 2 {
            return Err(EstimateError::Fit(format!(
                "{n} pulses in the window, need {} for degree {degree}",
                degree + 2,
            )));
        }
        let (Some(first), Some(last)) = (h.get(a), h.get(b - 1)) else {
            return Err(EstimateError::Fit(
                "the window's pulses are not in the history".into(),
            ));
        };
        let span = (last.clock - first.clock).seconds_f64();
        if span <= 0.0 {
            return Err(EstimateError::Fit("all pulses at one time".into()));
        }
        if degree > MAX_DEGREE {
            return Err(EstimateError::Fit(
                FitError::DegreeTooHigh(degree).to_string(),
            ));
        }
        // The refit's detrending rate and abscissa scale, computed alike.
        let nu0 = (i128::from(last.count) - i128::from(first.count)) as f64 / span;
        let scale = match solver.alignment {
            Alignment::Centred => 0.5 * solver.width.seconds_f64(),
            Alignment::Trailing => solver.width.seconds_f64(),
        }
        .max(span * 0.5);
        let line = Line {
            clock: first.clock,
            count: first.count,
            rate: nu0,
        };
        self.cover(h, a, b, degree, epoch, line);
        let fit = self
            .fit(n, nu0, scale)
            .map_err(|e| EstimateError::Fit(e.to_string()))?;
        let trend = (epoch - first.clock).seconds_dd().mul_f64(nu0);
        let phase = (Dd::from_i64(first.count) + trend).add_f64(fit.value(0.0));
        Ok(PhaseEstimate {
            phase,
            var: fit.value_var(0.0),
            rate: nu0 + fit.slope(0.0) / scale,
            rate_var: fit.slope_var(0.0) / (scale * scale),
            pulses: n,
            fit_chi2: fit.chi2,
            fit_dof: fit.dof,
        })
    }

    /// Brings the sums to hold exactly `h[a..b]`, measured from `epoch` and
    /// `line`: incrementally when the covered run is still in the history
    /// and overlaps, else by a rebuild.
    fn cover(
        &mut self,
        h: &PulseStore,
        a: usize,
        b: usize,
        degree: usize,
        epoch: ClockTime,
        line: Line,
    ) {
        let reuse = self
            .covered
            .filter(|_| self.degree == degree)
            .filter(|_| self.removed_since_rebuild <= REBUILD_AFTER_WINDOWS * (b - a))
            .and_then(|c| locate(h, &c))
            .filter(|&(ia, ie)| a < ie && ia < b && a.abs_diff(ia) + b.abs_diff(ie) < b - a);
        match reuse {
            Some((ia, ie)) => {
                if ia < a {
                    self.remove(h.range(ia..a));
                } else {
                    self.add(h.range(a..ia), 1.0);
                }
                if ie < b {
                    self.add(h.range(ie..b), 1.0);
                } else {
                    self.remove(h.range(b..ie));
                }
                self.shift_to(epoch);
                self.reline(line);
            }
            None => {
                self.degree = degree;
                self.tm = [Dd::ZERO; T_MOMENTS];
                self.ym = [Dd::ZERO; Y_MOMENTS];
                self.yy = Dd::ZERO;
                self.t_ref = epoch;
                self.set_line(line);
                self.removed_since_rebuild = 0;
                self.rebuilds += 1;
                self.add(h.range(a..b), 1.0);
            }
        }
        if let (Some(first), Some(last)) = (h.get(a), h.get(b - 1)) {
            self.covered = Some(Covered {
                first,
                last,
                n: b - a,
            });
        }
    }

    fn remove(&mut self, pulses: impl Iterator<Item = TrackedPulse>) {
        let before = self.removed_since_rebuild;
        let mut k = 0;
        for p in pulses {
            self.accumulate(&p, -1.0);
            k += 1;
        }
        self.renormalize();
        self.removed_since_rebuild = before + k;
    }

    fn add(&mut self, pulses: impl Iterator<Item = TrackedPulse>, sign: f64) {
        for p in pulses {
            self.accumulate(&p, sign);
        }
        self.renormalize();
    }

    /// Adds (`sign` = 1) or removes (-1) one pulse's terms. The sums
    /// gather rounding errors loosely ([`Dd::add_f64_loose`]) until
    /// [`WindowSums::renormalize`] at the end of the run.
    #[inline]
    fn accumulate(&mut self, p: &TrackedPulse, sign: f64) {
        let t = seconds_approx((p.clock - self.t_ref).attos());
        // rate · (τ - line clock), in double-double: it cancels against the
        // count to leave y.
        let along = Dd::from_i128((p.clock - self.line.clock).attos()) * self.rate_per_as;
        let y = match p.count.checked_sub(self.line.count) {
            // Nearly always: the count difference is exact in f64.
            Some(d) if d.unsigned_abs() < 1 << 53 => (d as f64 - along.hi) - along.lo,
            _ => {
                (Dd::from_i128(i128::from(p.count) - i128::from(self.line.count)) - along).to_f64()
            }
        };
        let w = sign / (p.sigma_s * p.sigma_s);
        let wy = w * y;
        self.yy = self.yy.add_f64_loose(wy * y);
        let (n_t, n_y) = (self.n_t(), self.n_y());
        let mut tk = 1.0;
        for k in 0..n_t {
            self.tm[k] = self.tm[k].add_f64_loose(w * tk);
            if k < n_y {
                self.ym[k] = self.ym[k].add_f64_loose(wy * tk);
            }
            tk *= t;
        }
    }

    /// Proper double-doubles again after a run of [`WindowSums::accumulate`].
    fn renormalize(&mut self) {
        self.yy = self.yy.renormalized();
        for m in self.tm.iter_mut().chain(self.ym.iter_mut()) {
            *m = m.renormalized();
        }
    }

    /// Measures y from `line` (and keeps its rate per attosecond).
    fn set_line(&mut self, line: Line) {
        self.line = line;
        self.rate_per_as = Dd::from_f64(line.rate) * self.s_per_as;
    }

    /// Moves the abscissa's zero to `epoch`: Σ w (t - s)^k from the Σ w t^j
    /// by the binomial expansion, in double-double.
    fn shift_to(&mut self, epoch: ClockTime) {
        if epoch == self.t_ref {
            return;
        }
        let minus_s = -self.seconds_dd(epoch - self.t_ref);
        let n_t = self.n_t();
        let mut pow = [Dd::ONE; T_MOMENTS];
        for k in 1..n_t {
            pow[k] = pow[k - 1] * minus_s;
        }
        let shift = |m: &[Dd], len: usize| {
            let mut out = [Dd::ZERO; T_MOMENTS];
            let mut binom = [0.0f64; T_MOMENTS];
            for k in 0..len {
                // Row k of Pascal's triangle, in place.
                binom[k] = 1.0;
                for j in (1..k).rev() {
                    binom[j] += binom[j - 1];
                }
                let mut acc = Dd::ZERO;
                for j in 0..=k {
                    acc += (pow[k - j] * m[j]).mul_f64(binom[j]);
                }
                out[k] = acc;
            }
            out
        };
        let tm = shift(&self.tm, n_t);
        let n_y = self.n_y();
        let ym = shift(&self.ym, n_y);
        self.tm = tm;
        self.ym[..n_y].copy_from_slice(&ym[..n_y]);
        self.t_ref = epoch;
    }

    /// Measures y from `line` instead: y' = y - α - β t with α, β from the
    /// two lines at the reference, an affine map of the sums.
    fn reline(&mut self, line: Line) {
        if line == self.line {
            return;
        }
        let old = self.line;
        let alpha = Dd::from_i128(i128::from(line.count) - i128::from(old.count))
            + self.seconds_dd(self.t_ref - line.clock).mul_f64(line.rate)
            - self.seconds_dd(self.t_ref - old.clock).mul_f64(old.rate);
        let beta = Dd::sum(line.rate, -old.rate);
        let m = &self.tm;
        let two = Dd::from_f64(2.0);
        self.yy = self.yy - two * alpha * self.ym[0] - two * beta * self.ym[1]
            + alpha * alpha * m[0]
            + two * alpha * beta * m[1]
            + beta * beta * m[2];
        for k in 0..self.n_y() {
            self.ym[k] = self.ym[k] - alpha * m[k] - beta * m[k + 1];
        }
        self.set_line(line);
    }

    /// The fit of z(u) = Σ c_j u^j, u = t / scale, weights 1/(ν0 σ)².
    fn fit(&self, n: usize, nu0: f64, scale: f64) -> Result<PolyFit, FitError> {
        let m = self.degree + 1;
        let nu2 = nu0 * nu0;
        let mut inv_scale_k = [1.0f64; T_MOMENTS];
        for k in 1..2 * m - 1 {
            inv_scale_k[k] = inv_scale_k[k - 1] / scale;
        }
        let pw: Vec<f64> = (0..2 * m - 1)
            .map(|k| self.tm[k].to_f64() * inv_scale_k[k] / nu2)
            .collect();
        let rhs: Vec<f64> = (0..m)
            .map(|j| self.ym[j].to_f64() * inv_scale_k[j] / nu2)
            .collect();
        PolyFit::from_normal_equations(&pw, &rhs, n, self.degree, |c| {
            // Σ w (z - p(u))² = Σ w z² - 2 Σ c'_j Σ w z t^j + Σ c'_j c'_k Σ w t^(j+k)
            // with c'_j = c_j / scale^j, in double-double (it cancels).
            let cp: Vec<f64> = (0..m).map(|j| c[j] * inv_scale_k[j]).collect();
            let mut q = self.yy;
            for j in 0..m {
                q -= self.ym[j].mul_f64(2.0 * cp[j]);
                for k in 0..m {
                    q += self.tm[j + k] * Dd::prod(cp[j], cp[k]);
                }
            }
            (q.to_f64() / nu2).max(0.0)
        })
    }
}

/// Attoseconds `x` in seconds, to an ulp or two (an abscissa: no
/// cancellation follows), without the software i128 conversion.
#[inline]
fn seconds_approx(x: i128) -> f64 {
    let whole = match i64::try_from(x) {
        Ok(v) => v as f64,
        Err(_) => (x >> 64) as i64 as f64 * TWO_64 + x as u64 as f64,
    };
    whole / AS_PER_S
}

/// 2^64.
const TWO_64: f64 = 18_446_744_073_709_551_616.0;

/// Where the covered run sits in `h` now, `[ia, ie)`, if it is still there
/// unchanged at both ends and in length (a re-count changes every count, a
/// reset or an insertion inside the run changes an end or the length).
fn locate(h: &PulseStore, c: &Covered) -> Option<(usize, usize)> {
    let ia = h.partition_by_clock(|t| t < c.first.clock);
    let ie = ia + c.n;
    (h.get(ia) == Some(c.first) && h.get(ie.checked_sub(1)?) == Some(c.last)).then_some((ia, ie))
}

/// The sliding-window solver with running sums: the same fixes as
/// [`WindowSolver`] (to rounding) at a cost per fix that does not grow
/// with the window. The navigator uses it for `method: window`.
#[derive(Debug)]
pub struct RunningWindowSolver {
    window: WindowSolver,
    /// One entry per source index of the histories passed to `solve`.
    sums: Mutex<Vec<WindowSums>>,
}

impl RunningWindowSolver {
    /// A running solver for `window`'s settings.
    pub fn new(window: WindowSolver) -> RunningWindowSolver {
        RunningWindowSolver {
            window,
            sums: Mutex::new(Vec::new()),
        }
    }

    /// The window settings.
    pub fn window(&self) -> &WindowSolver {
        &self.window
    }

    /// Rebuilds per source so far (how often the bookkeeping had to start
    /// over).
    pub fn rebuilds(&self) -> Vec<u64> {
        let sums = self.sums.lock().unwrap_or_else(PoisonError::into_inner);
        sums.iter().map(WindowSums::rebuilds).collect()
    }
}

impl Solver for RunningWindowSolver {
    fn kind(&self) -> SolverKind {
        self.window.kind()
    }

    fn lookahead(&self) -> ClockDuration {
        self.window.lookahead()
    }

    fn lookback(&self) -> ClockDuration {
        self.window.lookback()
    }

    /// A one-off estimate (no source index, so no cache): the sums are
    /// built for this call.
    fn estimate(
        &self,
        history: &PulseStore,
        epoch: ClockTime,
    ) -> Result<PhaseEstimate, EstimateError> {
        WindowSums::new().estimate(&self.window, history, epoch)
    }

    /// The source's running sums (the same the fixes use), kept up to date
    /// while it is left out of the fixes: O(1) per arrival, not O(window)
    /// per fix.
    fn estimate_source(
        &self,
        source: usize,
        history: &PulseStore,
        epoch: ClockTime,
    ) -> Result<PhaseEstimate, EstimateError> {
        let mut sums = self.sums.lock().unwrap_or_else(PoisonError::into_inner);
        match sums.get_mut(source) {
            Some(s) => s.estimate(&self.window, history, epoch),
            None => WindowSums::new().estimate(&self.window, history, epoch),
        }
    }

    fn solve(
        &self,
        frame: &NullFrame,
        histories: &[&PulseStore],
        usable: &[bool],
        offsets: &[(f64, f64)],
        absolute: bool,
        epoch: ClockTime,
        prior: Option<&Prior>,
        cfg: &CombineConfig,
        propagation: &Propagation,
    ) -> Result<Fix, SolveError> {
        let ests = {
            let mut sums = self.sums.lock().unwrap_or_else(PoisonError::into_inner);
            if sums.len() != histories.len() {
                sums.clear();
                sums.resize_with(histories.len(), WindowSums::new);
            }
            per_source(usable, |i| {
                sums[i].estimate(&self.window, histories[i], epoch)
            })
        };
        combine_phases(
            frame,
            ests,
            offsets,
            absolute,
            epoch,
            prior,
            cfg,
            self.kind(),
            propagation,
        )
    }
}
