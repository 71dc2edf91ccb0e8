//! RAIM hysteresis: a source that fails its chi-square test in `k`
//! consecutive fixes is kept out of the following fixes until it passes in
//! `m` consecutive ones. Each fix still excludes a failing source at once
//! ([`super::combine()`]); the hysteresis keeps a source that keeps failing
//! from flickering in and out, at a false-alarm rate on clean data of about
//! `(1 - alpha) alpha^k` exclusions per source and fix with independent
//! windows (docs/robustness.md gives the measured figure).

use super::chi2::chi2_threshold;
use super::fix::{Fix, SourceNote};

/// The hysteresis settings (`solver.raim.exclude_after`,
/// `solver.raim.readmit_after`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct RaimConfig {
    /// Consecutive failures that exclude a source (0: never).
    pub exclude_after: u32,
    /// Consecutive passes that readmit it.
    pub readmit_after: u32,
}

impl Default for RaimConfig {
    fn default() -> Self {
        RaimConfig {
            exclude_after: 3,
            readmit_after: 3,
        }
    }
}

/// One source's hysteresis state.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct RaimState {
    /// Consecutive failures so far.
    pub failures: u32,
    /// Consecutive passes so far.
    pub passes: u32,
    /// Kept out of the solution.
    pub excluded: bool,
}

/// Whether a source failed its test in `fix`: its own fit's chi-square
/// above the threshold for `alpha`, or excluded by the geometric test.
/// `None` when the fix says nothing about it (no phase, not usable).
pub fn failed_in(fix: &Fix, source: usize, alpha: f64) -> Option<bool> {
    let r = fix.sources.get(source)?;
    match &r.note {
        SourceNote::FitExcluded { .. } | SourceNote::GeometryExcluded { .. } => Some(true),
        SourceNote::Used => Some(r.fit_chi2 > chi2_threshold(r.fit_dof, alpha)),
        _ => None,
    }
}

impl RaimState {
    /// Counts one test outcome; returns true when it changed `excluded`.
    pub fn record(&mut self, failed: bool, cfg: &RaimConfig) -> bool {
        if failed {
            self.failures = self.failures.saturating_add(1);
            self.passes = 0;
        } else {
            self.passes = self.passes.saturating_add(1);
            self.failures = 0;
        }
        let was = self.excluded;
        if !self.excluded && cfg.exclude_after > 0 && self.failures >= cfg.exclude_after {
            self.excluded = true;
        } else if self.excluded && self.passes >= cfg.readmit_after.max(1) {
            self.excluded = false;
        }
        was != self.excluded
    }
}

/// The rate of exclusions per source and fix for independent tests that
/// each fail with probability `p`: the stationary probability of the state
/// "not excluded, `k - 1` failures in a row" times `p` (a Markov chain over
/// the failure and pass streaks, solved by iteration).
pub fn exclusion_rate(p: f64, cfg: &RaimConfig) -> f64 {
    let k = cfg.exclude_after as usize;
    let m = cfg.readmit_after.max(1) as usize;
    if k == 0 {
        return 0.0;
    }
    // States 0..k: in, with that many failures; k..k+m: out, with that
    // many passes.
    let n = k + m;
    let mut pi = vec![0.0; n];
    pi[0] = 1.0;
    for _ in 0..100_000 {
        let mut next = vec![0.0; n];
        for (s, w) in pi.iter().enumerate() {
            if s < k {
                // in: fail -> s+1 (k: out with 0 passes), pass -> 0
                next[s + 1] += w * p;
                next[0] += w * (1.0 - p);
            } else {
                let passes = s - k;
                // out: fail -> 0 passes, pass -> passes+1 (m: in)
                next[k] += w * p;
                if passes + 1 >= m {
                    next[0] += w * (1.0 - p);
                } else {
                    next[s + 1] += w * (1.0 - p);
                }
            }
        }
        let change: f64 = next.iter().zip(&pi).map(|(a, b)| (a - b).abs()).sum();
        pi = next;
        if change < 1e-15 {
            break;
        }
    }
    pi[k - 1] * p
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hysteresis_excludes_after_k_and_readmits_after_m() {
        let cfg = RaimConfig {
            exclude_after: 2,
            readmit_after: 3,
        };
        let mut s = RaimState::default();
        let seq = [
            true, false, true, true, false, false, true, false, false, false,
        ];
        let out: Vec<bool> = seq
            .iter()
            .map(|f| {
                s.record(*f, &cfg);
                s.excluded
            })
            .collect();
        assert_eq!(
            out,
            [false, false, false, true, true, true, true, true, true, false]
        );
        // The chain's rate for k = 1, m = 1 is p(1 - p) (in, then a fail).
        let one = RaimConfig {
            exclude_after: 1,
            readmit_after: 1,
        };
        assert!((exclusion_rate(0.1, &one) - 0.1 * 0.9).abs() < 1e-12);
        // Small p: about p^k.
        let r = exclusion_rate(1e-2, &cfg);
        assert!((r / 1e-4 - 1.0).abs() < 0.03, "{r}");
    }
}
