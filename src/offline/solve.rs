//! An arrivals bag → a fixes bag, streaming in constant memory: each
//! message is read, pushed into the [`Navigator`] and every fix that is ready
//! is written at once ([`Navigator::drain_ready`]); nothing is collected.
//!
//! * Input: `PulseArrival` on any topic; the null frame from the first
//!   `SourceSet` (unless the [`NavSetup`] has sources, which then win);
//!   `Truth` is copied through.
//! * Output: `NavFix` on [`TOPIC_FIX_DETAIL`], `PoseWithCovarianceStamped`
//!   on [`TOPIC_FIX`] (not for invalid fixes), the `SourceSet` used on
//!   [`TOPIC_SOURCE_SET`], the `Truth` copy on [`TOPIC_TRUTH`], and a metadata
//!   record [`SOLVE_METADATA`] with the settings and the coordinate origin.
//! * Log times: a fix is logged at the log time of the input message that
//!   made it ready (as a recorder of the live node would see it); its
//!   `header.stamp` is its epoch ([`crate::msg::convert`]).
//! * Refused: an arrival before any source set, an unknown `source_id`, a
//!   negative/NaN sigma (0 means "unknown" and takes
//!   `solver.default_sigma_s`), unknown schemas (unless skipped), and a
//!   truncated or damaged bag. The output then is not written at all.

use std::collections::BTreeMap;
use std::path::Path;

use super::output::PartialFile;
use super::{
    OfflineError, Progress, SOLVE_METADATA, TOPIC_FIX, TOPIC_FIX_DETAIL, TOPIC_SOURCE_SET,
    TOPIC_TRUTH,
};
use crate::bag::{
    BagError, BagReader, BagSummary, BagWriter, KnownMessage, Qos, Topic, WriterOptions,
};
use crate::engine::{ArrivalError, FixAttempt, Method, Navigator};
use crate::frame::NullFrame;
use crate::msg::convert::{
    frame_from_set, nav_fix, pose_with_covariance, source_set, SourceSetInfo,
};
use crate::msg::{NavFix, PoseWithCovarianceStamped, SourceSet, Truth};
use crate::params::NavSetup;
use crate::solver::{Alignment, FixStatus};
use crate::time::ClockTime;

/// What `solve` should do besides the navigation settings.
#[derive(Clone, Debug, PartialEq)]
pub struct SolveOptions {
    /// Navigation settings (and, if non-empty, the sources).
    pub setup: NavSetup,
    /// Skip topics of unknown type with a warning instead of failing.
    pub skip_unknown: bool,
}

/// What a solve did.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SolveSummary {
    /// Arrivals read.
    pub arrivals: u64,
    /// Arrivals the navigator dropped as late.
    pub late: u64,
    /// Fixes written (any status).
    pub fixes: u64,
    /// Of which invalid.
    pub invalid: u64,
    /// Grid epochs without a fix.
    pub failed_epochs: u64,
    /// The first reason an epoch had no fix.
    pub first_failure: Option<String>,
    /// Topics skipped (unknown type).
    pub skipped_topics: Vec<String>,
    /// Whether coordinates are absolute (pulse numbers) or relative to the
    /// first reception.
    pub absolute: Option<bool>,
    /// The first reception's clock reading.
    pub first_reception: Option<ClockTime>,
    /// The written bag.
    pub bag: Option<BagSummary>,
}

struct Sink<'a> {
    w: BagWriter,
    detail: Topic<NavFix>,
    pose: Topic<PoseWithCovarianceStamped>,
    setup: &'a NavSetup,
    sum: SolveSummary,
}

impl Sink<'_> {
    fn emit(
        &mut self,
        frame: &NullFrame,
        attempts: Vec<FixAttempt>,
        log_ns: u64,
    ) -> Result<(), OfflineError> {
        for a in attempts {
            match a.result {
                Ok(mut fix) => {
                    self.setup.apply_min_sources(&mut fix);
                    let m = nav_fix(&fix, frame, &self.setup.frame_id)?;
                    self.w.write(&self.detail, log_ns, log_ns, &m)?;
                    self.sum.fixes += 1;
                    if matches!(fix.status, FixStatus::Invalid(_)) {
                        self.sum.invalid += 1;
                    } else {
                        let p = pose_with_covariance(&fix, &self.setup.frame_id);
                        self.w.write(&self.pose, log_ns, log_ns, &p)?;
                    }
                }
                Err(e) => {
                    self.sum.failed_epochs += 1;
                    if self.sum.first_failure.is_none() {
                        self.sum.first_failure = Some(format!("epoch {} s: {e}", a.epoch));
                    }
                }
            }
        }
        Ok(())
    }
}

/// Solves the bag `input` into the bag `output` (via `output.partial`).
pub fn solve_bag(
    input: &Path,
    output: &Path,
    opts: &SolveOptions,
    progress: Progress,
) -> Result<SolveSummary, OfflineError> {
    let reader = BagReader::open(input)?;
    let total = reader.message_count().unwrap_or(0);
    let part = PartialFile::new(output)?;
    let wopts = WriterOptions {
        recorded_name: Some(part.target_name()),
        ..WriterOptions::deterministic()
    };
    let mut w = BagWriter::create_with(part.path(), wopts)?;
    let t_set = w.add_topic::<SourceSet>(TOPIC_SOURCE_SET, Qos::LATCHED)?;
    let t_truth = w.add_topic::<Truth>(TOPIC_TRUTH, Qos::DEFAULT)?;
    let detail = w.add_topic::<NavFix>(TOPIC_FIX_DETAIL, Qos::DEFAULT)?;
    let pose = w.add_topic::<PoseWithCovarianceStamped>(TOPIC_FIX, Qos::DEFAULT)?;
    let setup = &opts.setup;
    let mut sink = Sink {
        w,
        detail,
        pose,
        setup,
        sum: SolveSummary::default(),
    };

    let from_params = !setup.sources.is_empty();
    let mut nav: Option<Navigator> = None;
    let mut pending_set: Option<SourceSet> = None;
    if from_params {
        let frame = NullFrame::new(setup.frame_sources(&[])?)
            .map_err(|e| OfflineError::Input(format!("--params sources: {e}")))?;
        pending_set = Some(source_set(
            &frame,
            &SourceSetInfo::default(),
            ClockTime::ZERO,
            &setup.frame_id,
        ));
        nav = Some(Navigator::new(frame, setup.cfg.clone())?);
    }
    let mut bag_set: Option<SourceSet> = None;
    let mut last_ns = 0u64;
    let mut read = 0u64;
    for m in reader.messages() {
        let m = m?;
        read += 1;
        if read.is_multiple_of(4096) {
            progress(read, total);
        }
        last_ns = last_ns.max(m.log_time_ns);
        let decoded = match m.decode_known() {
            Ok(d) => d,
            Err(BagError::UnknownSchema { topic, .. }) if opts.skip_unknown => {
                if !sink.sum.skipped_topics.contains(&topic) {
                    sink.sum.skipped_topics.push(topic);
                }
                continue;
            }
            Err(e @ BagError::UnknownSchema { .. }) => {
                return Err(OfflineError::Input(format!(
                    "{e} (or run solve with --skip-unknown to ignore such topics)"
                )))
            }
            Err(e) => return Err(e.into()),
        };
        match decoded {
            KnownMessage::SourceSet(s) => {
                if let Some(prev) = &bag_set {
                    if prev.sources != s.sources {
                        return Err(OfflineError::Input(format!(
                            "{}: the SourceSet on {} at log time {} ns differs from the first one; a bag must keep one null frame",
                            input.display(), m.channel.topic, m.log_time_ns
                        )));
                    }
                    continue;
                }
                if nav.is_none() {
                    let bad = |e: String| {
                        OfflineError::Input(format!(
                            "{}: topic {}: {e}",
                            input.display(),
                            m.channel.topic
                        ))
                    };
                    let all = frame_from_set(&s).map_err(|e| bad(e.to_string()))?;
                    let kept = setup
                        .frame_sources(all.sources())
                        .map_err(|e| bad(e.to_string()))?;
                    let frame = if kept.len() == all.len() {
                        all
                    } else {
                        NullFrame::new(kept).map_err(|e| bad(e.to_string()))?
                    };
                    // The SourceSet written is the frame used (less sources.exclude).
                    let mut used = s.clone();
                    used.sources.retain(|d| !setup.exclude.contains(&d.name));
                    nav = Some(Navigator::new(frame, setup.cfg.clone())?);
                    pending_set = Some(used);
                }
                bag_set = Some(s);
            }
            KnownMessage::Truth(t) => {
                sink.w
                    .write(&t_truth, m.log_time_ns, m.publish_time_ns, &t)?;
            }
            KnownMessage::PulseArrival(p) => {
                let Some(nav) = nav.as_mut() else {
                    return Err(OfflineError::Input(format!(
                        "{}: a PulseArrival (topic {}, log time {} ns) comes before any SourceSet; record the source set first or give --params with sources",
                        input.display(), m.channel.topic, m.log_time_ns
                    )));
                };
                if let Some(s) = pending_set.take() {
                    sink.w.write(&t_set, m.log_time_ns, m.log_time_ns, &s)?;
                }
                let id = nav.frame().id_of(&p.source_id).ok_or_else(|| {
                    OfflineError::Input(format!(
                        "{}: PulseArrival at log time {} ns names source {:?}, which the source set does not have (it has: {})",
                        input.display(),
                        m.log_time_ns,
                        p.source_id,
                        nav.frame().sources().iter().map(|s| s.name.as_str()).collect::<Vec<_>>().join(", ")
                    ))
                })?;
                let sigma = setup.effective_sigma(p.sigma_s).ok_or_else(|| {
                    OfflineError::Input(format!(
                        "{}: PulseArrival at log time {} ns (source {}) has sigma_s = {}; a timing sigma must be positive and finite (0 means unknown: solver.default_sigma_s)",
                        input.display(), m.log_time_ns, p.source_id, p.sigma_s
                    ))
                })?;
                let mut a = p.to_arrival(id)?;
                a.sigma_s = sigma;
                sink.sum.arrivals += 1;
                match nav.push(a) {
                    Ok(_) => {
                        sink.sum.first_reception.get_or_insert(a.clock);
                    }
                    Err(ArrivalError::Late(_)) => sink.sum.late += 1,
                    Err(e) => {
                        return Err(OfflineError::Input(format!(
                            "{}: PulseArrival at log time {} ns: {e}",
                            input.display(),
                            m.log_time_ns
                        )))
                    }
                }
                let ready = nav.drain_ready();
                sink.emit(nav.frame(), ready, m.log_time_ns)?;
            }
            _ => {}
        }
    }
    progress(read, total.max(read));
    let Some(mut nav) = nav else {
        return Err(OfflineError::Input(format!(
            "{}: no SourceSet and no --params sources: the null frame is unknown",
            input.display()
        )));
    };
    if sink.sum.arrivals == 0 {
        return Err(OfflineError::Input(format!(
            "{}: no PulseArrival messages on any topic",
            input.display()
        )));
    }
    let rest = nav.finish();
    sink.emit(nav.frame(), rest, last_ns)?;
    sink.sum.absolute = nav.is_absolute();
    let mut sum = sink.sum;
    let meta = settings_metadata(setup, &sum, input, from_params);
    sink.w.write_metadata(SOLVE_METADATA, meta)?;
    sum.bag = Some(sink.w.finish()?);
    part.commit()?;
    Ok(sum)
}

fn settings_metadata(
    setup: &NavSetup,
    sum: &SolveSummary,
    input: &Path,
    from_params: bool,
) -> BTreeMap<String, String> {
    let mut m = BTreeMap::new();
    let cfg = &setup.cfg;
    match cfg.method {
        Method::Octet => {
            m.insert("method".into(), "octet".into());
        }
        Method::OctetGrid => {
            m.insert("method".into(), "octet-grid".into());
        }
        Method::Window {
            width_s,
            degree,
            alignment,
        } => {
            m.insert("method".into(), "window".into());
            m.insert("window_s".into(), format!("{width_s}"));
            m.insert("degree".into(), format!("{degree}"));
            let al = match alignment {
                Alignment::Centred => "centred",
                Alignment::Trailing => "trailing",
            };
            m.insert("alignment".into(), al.into());
        }
    }
    m.insert("fix_interval_s".into(), format!("{}", cfg.fix_interval_s));
    let origin = match sum.absolute {
        Some(true) => "absolute",
        Some(false) => "first_reception",
        None => "undecided",
    };
    m.insert("origin".into(), origin.into());
    if let Some(t) = sum.first_reception {
        m.insert("first_reception_clock_s".into(), t.to_string());
    }
    m.insert(
        "input".into(),
        input
            .file_name()
            .map(|f| f.to_string_lossy().into_owned())
            .unwrap_or_default(),
    );
    m.insert(
        "frame_from".into(),
        if from_params {
            "params"
        } else {
            "bag SourceSet"
        }
        .into(),
    );
    m
}
