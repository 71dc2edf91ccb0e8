//! What the pipeline is told: the navigator settings, where the null frame
//! comes from, and the admission and fix policies. Every front end (the
//! offline `solve`, the ROS node, `demo`, the tests, the benchmarks) builds
//! one of these; [`crate::params::NavSetup::pipeline_config`] makes it from
//! parameters.

use thiserror::Error;

use crate::engine::NavConfig;
use crate::frame::MIN_SOURCES;
use crate::source::Source;

/// Arrivals held back while the frame is unknown, unless configured.
pub const DEFAULT_HOLD_LIMIT: usize = 10_000;

/// The pipeline's settings.
#[derive(Clone, Debug, PartialEq)]
pub struct PipelineConfig {
    /// Navigator settings.
    pub nav: NavConfig,
    /// The sources of the frame; empty: the frame comes from the input's
    /// first source set ([`crate::pipeline::Pipeline::offer_sources`]).
    pub sources: Vec<Source>,
    /// Names left out of the frame.
    pub exclude: Vec<String>,
    /// Sigma for arrivals whose sigma is 0 ("unknown"), s.
    pub default_sigma_s: f64,
    /// Fixes that use fewer sources are marked invalid.
    pub min_sources: usize,
    /// Arrivals held back, in order, until the frame is known.
    pub hold_limit: usize,
}

impl Default for PipelineConfig {
    fn default() -> Self {
        PipelineConfig {
            nav: NavConfig::default(),
            sources: Vec::new(),
            exclude: Vec::new(),
            default_sigma_s: 1e-6,
            min_sources: MIN_SOURCES,
            hold_limit: DEFAULT_HOLD_LIMIT,
        }
    }
}

/// Why the sources do not make the frame the configuration asks for.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum FrameError {
    /// `exclude` names a source the frame does not have.
    #[error("sources.exclude[{index}] = {name:?} is not a source of the frame ({known}); name one of those")]
    UnknownExclusion {
        /// Position in the exclusion list.
        index: usize,
        /// The name given.
        name: String,
        /// The frame's names, comma-separated.
        known: String,
    },
    /// Too few sources remain after the exclusions.
    #[error("excluding [{excluded}] leaves {left} of {total} sources; the frame needs at least {need} (solver.min_sources): exclude fewer")]
    TooFewLeft {
        /// The exclusions, comma-separated.
        excluded: String,
        /// Sources left.
        left: usize,
        /// Sources before the exclusions.
        total: usize,
        /// Sources needed.
        need: usize,
    },
    /// The remaining sources are not a usable null frame.
    #[error("the sources do not make a null frame: {0}")]
    Degenerate(String),
}

impl PipelineConfig {
    /// A configuration with these navigator settings and sources, and the
    /// default policies.
    pub fn with_sources(nav: NavConfig, sources: Vec<Source>) -> PipelineConfig {
        PipelineConfig {
            nav,
            sources,
            ..PipelineConfig::default()
        }
    }

    /// The sources of the null frame: the configured ones if any, else
    /// `input`'s, less the exclusions.
    pub fn frame_sources(&self, input: &[Source]) -> Result<Vec<Source>, FrameError> {
        let all = if self.sources.is_empty() {
            input
        } else {
            &self.sources[..]
        };
        for (index, x) in self.exclude.iter().enumerate() {
            if !all.iter().any(|s| &s.name == x) {
                return Err(FrameError::UnknownExclusion {
                    index,
                    name: x.clone(),
                    known: names(all),
                });
            }
        }
        let kept: Vec<Source> = all
            .iter()
            .filter(|s| !self.exclude.contains(&s.name))
            .cloned()
            .collect();
        let need = self.min_sources.max(MIN_SOURCES);
        if kept.len() < need {
            return Err(FrameError::TooFewLeft {
                excluded: self.exclude.join(", "),
                left: kept.len(),
                total: all.len(),
                need,
            });
        }
        Ok(kept)
    }

    /// The sigma for an arrival that says `sigma_s`: itself when positive
    /// and finite, the default when exactly 0, else `None`.
    pub fn effective_sigma(&self, sigma_s: f64) -> Option<f64> {
        if sigma_s == 0.0 {
            Some(self.default_sigma_s)
        } else if sigma_s.is_finite() && sigma_s > 0.0 {
            Some(sigma_s)
        } else {
            None
        }
    }
}

fn names(s: &[Source]) -> String {
    s.iter()
        .map(|s| s.name.as_str())
        .collect::<Vec<_>>()
        .join(", ")
}
