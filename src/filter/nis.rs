//! Fault detection on the normalised innovation squared (NIS = y²/S, χ² with
//! one degree of freedom for a consistent filter): a measurement beyond the
//! gate is not applied; a source failing `exclude_after` times in a row is
//! kept out until it passes `readmit_after` in a row (hysteresis); failures
//! in a row of two sources or more (or twice as many of one) mean the
//! state is wrong, not the data: divergence.

use super::config::NisConfig;
use crate::solver::chi2::chi2_threshold;

/// One source's hysteresis.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct SourceGate {
    /// Its own failures in a row.
    pub failures: u32,
    /// Kept out.
    pub excluded: bool,
    /// Passes in a row while kept out.
    pub passes: u32,
}

/// What to do with one measurement.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Verdict {
    /// Apply it.
    Apply,
    /// Within the gate, but its source is kept out (hysteresis).
    KeptOut {
        /// Passes in a row so far.
        passes: u32,
    },
    /// Beyond the gate: not applied.
    Rejected,
    /// Beyond the gate, and the failures in a row say the filter diverged.
    Diverged,
}

/// The gate over every source.
#[derive(Clone, Debug, PartialEq)]
pub struct NisGate {
    cfg: NisConfig,
    threshold: f64,
    sources: Vec<SourceGate>,
    /// Sources of the failures in a row (any source), oldest first.
    run: Vec<usize>,
}

impl NisGate {
    /// A gate for `n` sources.
    pub fn new(cfg: NisConfig, n: usize) -> NisGate {
        NisGate {
            threshold: chi2_threshold(1, cfg.alpha),
            cfg,
            sources: vec![SourceGate::default(); n],
            run: Vec::new(),
        }
    }

    /// The one-measurement threshold.
    pub fn threshold(&self) -> f64 {
        self.threshold
    }

    /// Each source's hysteresis state.
    pub fn sources(&self) -> &[SourceGate] {
        &self.sources
    }

    /// Failures in a row so far.
    pub fn run_len(&self) -> usize {
        self.run.len()
    }

    /// Judges a measurement of source `i` with normalised innovation
    /// squared `nis`, and records it.
    pub fn judge(&mut self, i: usize, nis: f64) -> Verdict {
        let cfg = self.cfg;
        let pass = nis.is_finite() && nis <= self.threshold;
        let g = &mut self.sources[i];
        if pass {
            g.failures = 0;
            if g.excluded {
                g.passes += 1;
                if g.passes >= cfg.readmit_after {
                    g.excluded = false;
                    g.passes = 0;
                } else {
                    return Verdict::KeptOut { passes: g.passes };
                }
            }
            self.run.clear();
            return Verdict::Apply;
        }
        g.failures += 1;
        g.passes = 0;
        if cfg.exclude_after > 0 && g.failures >= cfg.exclude_after {
            g.excluded = true;
        }
        self.run.push(i);
        let n = self.run.len() as u32;
        let distinct = {
            let mut v = self.run.clone();
            v.sort_unstable();
            v.dedup();
            v.len()
        };
        if n >= cfg.divergence_after && (distinct >= 2 || n >= 2 * cfg.divergence_after) {
            return Verdict::Diverged;
        }
        Verdict::Rejected
    }

    /// After a reset: every source starts afresh.
    pub fn reset(&mut self) {
        for g in &mut self.sources {
            *g = SourceGate::default();
        }
        self.run.clear();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cfg() -> NisConfig {
        crate::filter::FilterConfig::default().nis
    }

    #[test]
    fn one_outlier_is_rejected_and_the_next_pass_clears_the_run() {
        let mut g = NisGate::new(cfg(), 3);
        // chi2(1) at 1e-3 is 10.83; the crate's approximation gives 11.16.
        assert!((g.threshold() - 10.83).abs() < 0.4, "{}", g.threshold());
        assert_eq!(g.judge(0, 1.0), Verdict::Apply);
        assert_eq!(g.judge(1, 1e4), Verdict::Rejected);
        assert_eq!(g.run_len(), 1);
        assert_eq!(g.judge(2, 0.5), Verdict::Apply);
        assert_eq!(g.run_len(), 0);
    }

    #[test]
    fn failures_of_two_sources_in_a_row_are_divergence_but_one_source_needs_twice_as_many() {
        let mut g = NisGate::new(cfg(), 3);
        assert_eq!(g.judge(0, 100.0), Verdict::Rejected);
        assert_eq!(g.judge(1, 100.0), Verdict::Diverged);
        g.reset();
        assert_eq!(g.judge(0, 100.0), Verdict::Rejected);
        assert_eq!(g.judge(0, 100.0), Verdict::Rejected);
        assert_eq!(g.judge(0, 100.0), Verdict::Rejected);
        assert_eq!(g.judge(0, 100.0), Verdict::Diverged);
    }

    #[test]
    fn a_source_failing_between_good_ones_is_kept_out_until_it_passes_three_in_a_row() {
        let mut g = NisGate::new(cfg(), 2);
        for _ in 0..3 {
            assert_eq!(g.judge(0, 1e3), Verdict::Rejected);
            assert_eq!(g.judge(1, 1.0), Verdict::Apply);
        }
        assert!(g.sources()[0].excluded);
        assert_eq!(g.judge(0, 1.0), Verdict::KeptOut { passes: 1 });
        assert_eq!(g.judge(0, 1.0), Verdict::KeptOut { passes: 2 });
        assert_eq!(g.judge(0, 1.0), Verdict::Apply);
        assert!(!g.sources()[0].excluded);
    }
}
