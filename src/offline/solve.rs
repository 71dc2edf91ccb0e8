//! An arrivals bag → a fixes bag, streaming in constant memory: each
//! message is read, pushed into the [`Pipeline`] (the same one the node
//! drives) and every fix that is ready is written at once; nothing is
//! collected.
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
//! * Arrivals that come before the bag's first `SourceSet` are held back
//!   (up to `input.queue_depth`) and solved once it comes, as the node does.
//!   Arrivals of `sources.exclude` are left out.
//! * Refused: an unknown `source_id`, a negative/NaN sigma (0 means
//!   "unknown" and takes `solver.default_sigma_s`), unknown schemas (unless
//!   skipped), and a truncated or damaged bag. The output then is not
//!   written at all. Late, duplicate and off-grid arrivals are counted
//!   ([`SolveSummary::refused`]).

use std::collections::BTreeMap;
use std::path::Path;

use super::output::PartialFile;
use super::read_ahead::{Input, ReadAhead};
use super::{
    OfflineError, Progress, SOLVE_METADATA, TOPIC_FIX, TOPIC_FIX_DETAIL, TOPIC_SOURCE_SET,
    TOPIC_TRUTH,
};
use crate::bag::{
    BagError, BagReader, BagSummary, BagWriter, KnownMessage, MessageRef, Qos, Topic, WriterOptions,
};
use crate::engine::{Method, OriginMode};
use crate::msg::convert::{fix_messages, header_at, source_set, sources_from_set, SourceSetInfo};
use crate::msg::{NavFix, PoseWithCovarianceStamped, SourceSet, Truth};
use crate::params::{adopt_declared_propagation, NavSetup, Resolved};
use crate::pipeline::{
    Admitted, ArrivalIn, Counters, FrameOffer, Output, Pipeline, Refusal, Tally,
};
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
    /// Arrivals refused, by kind (late ones included).
    pub refused: Counters,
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
    /// The propagation model applied (the declared one unless overridden).
    pub propagation: Option<String>,
    /// Set when `propagation.model` overrode the declared model, e.g.
    /// `flat (data declare sun)`.
    pub propagation_override: Option<String>,
}

/// The output side: the bag, its topics, and the tally.
struct Sink<'a> {
    w: BagWriter,
    set: Topic<SourceSet>,
    detail: Topic<NavFix>,
    pose: Topic<PoseWithCovarianceStamped>,
    setup: &'a NavSetup,
    tally: Tally,
    /// The source set to write before the first output (the frame used).
    pending_set: Option<SourceSet>,
    /// The propagation model, once the first `SourceSet` has declared one.
    resolved: Option<Resolved>,
}

impl Sink<'_> {
    fn write_set(&mut self, log_ns: u64) -> Result<(), OfflineError> {
        if let Some(s) = self.pending_set.take() {
            self.w.write(&self.set, log_ns, log_ns, &s)?;
        }
        Ok(())
    }

    fn emit(
        &mut self,
        pipe: &Pipeline,
        outputs: &mut Vec<Output>,
        log_ns: u64,
    ) -> Result<(), OfflineError> {
        let Some(frame) = pipe.frame() else {
            return Ok(());
        };
        for o in outputs.drain(..) {
            self.tally.note(&o);
            if let Output::Fix(fix) = &o {
                let header = header_at(fix.epoch, self.setup.frame_id_of(fix.origin));
                let m = fix_messages(fix, frame, header, &self.setup.child_frame_id)?;
                self.w.write(&self.detail, log_ns, log_ns, &m.detail)?;
                if let Some(p) = &m.pose {
                    self.w.write(&self.pose, log_ns, log_ns, p)?;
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
    if let Some(w) = reader.unfinished_warning() {
        eprintln!("warning: {w}");
    }
    let total = reader.message_count().unwrap_or(0);
    let part = PartialFile::new(output)?;
    let wopts = WriterOptions {
        recorded_name: Some(part.target_name()),
        ..WriterOptions::deterministic()
    };
    let mut w = BagWriter::create_with(part.path(), wopts)?;
    let set = w.add_topic::<SourceSet>(TOPIC_SOURCE_SET, Qos::LATCHED)?;
    let t_truth = w.add_topic::<Truth>(TOPIC_TRUTH, Qos::DEFAULT)?;
    let detail = w.add_topic::<NavFix>(TOPIC_FIX_DETAIL, Qos::DEFAULT)?;
    let pose = w.add_topic::<PoseWithCovarianceStamped>(TOPIC_FIX, Qos::DEFAULT)?;
    let setup = &opts.setup;
    let mut pipe = Pipeline::new(setup.pipeline_config())?;
    let from_params = pipe.frame().is_some();
    let mut sink = Sink {
        w,
        set,
        detail,
        pose,
        setup,
        tally: Tally::default(),
        pending_set: pipe.frame().map(|f| {
            source_set(
                f,
                &SourceSetInfo::default(),
                ClockTime::ZERO,
                &setup.frame_id,
            )
        }),
        resolved: None,
    };
    let mut sum = SolveSummary::default();
    let mut outputs = Vec::new();
    let mut last_ns = 0u64;
    let mut read = 0u64;
    std::thread::scope(|scope| -> Result<(), OfflineError> {
        let mut messages = ReadAhead::start(
            scope,
            input,
            reader.messages().tolerate_unfinished().single_threaded(),
        )
        .map_err(|source| OfflineError::Io {
            path: input.to_path_buf(),
            what: "starting the bag reader thread",
            source,
        })?;
        while let Some(m) = messages.next_input() {
            read += 1;
            if read.is_multiple_of(4096) {
                progress(read, total);
            }
            let m = m?;
            last_ns = last_ns.max(m.log_time_ns());
            let m = match m {
                Input::Arrival(a) => {
                    // The bulk of a bag, decoded on the reader thread.
                    sum.arrivals += 1;
                    let arrival = ArrivalIn {
                        source: a.source,
                        clock: a.clock.to_clock_time()?,
                        pulse: a.pulse,
                        sigma_s: a.sigma_s,
                    };
                    let at = (input, a.log_time_ns, a.channel.topic.as_str());
                    on_arrival(at, arrival, &mut pipe, &mut sum, &mut outputs)?;
                    if pipe.frame().is_some() {
                        sink.write_set(a.log_time_ns)?;
                    }
                    sink.emit(&pipe, &mut outputs, a.log_time_ns)?;
                    continue;
                }
                Input::Other(m) => m,
            };
            let decoded = match m.decode_known() {
                Ok(d) => d,
                Err(BagError::UnknownSchema { topic, .. }) if opts.skip_unknown => {
                    if !sum.skipped_topics.contains(&topic) {
                        sum.skipped_topics.push(topic);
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
                    on_source_set(input, &m, s, &mut pipe, &mut sink, &mut outputs)?;
                }
                KnownMessage::Truth(t) => {
                    sink.w
                        .write(&t_truth, m.log_time_ns, m.publish_time_ns, &t)?;
                }
                _ => {}
            }
            sink.emit(&pipe, &mut outputs, m.log_time_ns)?;
        }
        Ok(())
    })?;
    progress(read, total.max(read));
    if pipe.frame().is_none() {
        return Err(OfflineError::Input(format!(
            "{}: no SourceSet and no --params sources: the null frame is unknown",
            input.display()
        )));
    }
    if sum.arrivals == 0 {
        return Err(OfflineError::Input(format!(
            "{}: no PulseArrival messages on any topic",
            input.display()
        )));
    }
    pipe.finish(&mut outputs);
    sink.emit(&pipe, &mut outputs, last_ns)?;
    let nav = pipe.navigator();
    sum.absolute = nav.and_then(|n| n.is_absolute());
    sum.first_reception = nav.and_then(|n| n.first_reception());
    sum.refused = *pipe.counters();
    sum.fixes = sink.tally.fixes;
    sum.invalid = sink.tally.invalid;
    sum.failed_epochs = sink.tally.no_fix;
    sum.first_failure = sink.tally.first_no_fix.clone();
    sum.propagation = sink
        .resolved
        .as_ref()
        .map(|r| r.propagation.model().name().to_string());
    sum.propagation_override = sink.resolved.as_ref().and_then(Resolved::override_note);
    let meta = settings_metadata(setup, &sum, input, from_params);
    sink.w.write_metadata(SOLVE_METADATA, meta)?;
    sum.bag = Some(sink.w.finish()?);
    part.commit()?;
    Ok(sum)
}

/// A bag's `SourceSet`: the first one makes the frame (unless `--params`
/// gives sources); a later different one is an error.
fn on_source_set(
    input: &Path,
    m: &MessageRef,
    s: SourceSet,
    pipe: &mut Pipeline,
    sink: &mut Sink,
    outputs: &mut Vec<Output>,
) -> Result<(), OfflineError> {
    let bad = |e: String| {
        OfflineError::Input(format!(
            "{}: topic {}: {e}",
            input.display(),
            m.channel.topic
        ))
    };
    let sources = sources_from_set(&s).map_err(|e| bad(e.to_string()))?;
    if sink.resolved.is_none() {
        // The first SourceSet declares the propagation model.
        let r = adopt_declared_propagation(sink.setup, pipe, &s, outputs).map_err(bad)?;
        sink.resolved = Some(r);
    }
    let held = pipe.held() > 0;
    match pipe
        .offer_sources(sources, outputs)
        .map_err(|e| bad(e.to_string()))?
    {
        FrameOffer::Adopted => {
            // The SourceSet written is the frame used (less sources.exclude).
            let mut used = s;
            used.sources
                .retain(|d| !sink.setup.exclude.contains(&d.name));
            sink.pending_set = Some(used);
            if held {
                sink.write_set(m.log_time_ns)?;
            }
        }
        FrameOffer::Differs => {
            return Err(OfflineError::Input(format!(
                "{}: the SourceSet on {} at log time {} ns differs from the first one; a bag must keep one null frame",
                input.display(), m.channel.topic, m.log_time_ns
            )))
        }
        FrameOffer::Same | FrameOffer::ConfiguredSourcesWin => {}
    }
    Ok(())
}

/// One `PulseArrival` (`at`: the bag, its log time and topic): bad values
/// and unknown sources are errors (a bag is data to be trusted or
/// refused); late, duplicate and off-grid arrivals are counted, as the
/// node counts them.
fn on_arrival(
    at: (&Path, u64, &str),
    a: ArrivalIn,
    pipe: &mut Pipeline,
    sum: &mut SolveSummary,
    outputs: &mut Vec<Output>,
) -> Result<(), OfflineError> {
    let (input, log_time_ns, topic) = at;
    let source = a.source;
    let here = || {
        format!(
            "{}: PulseArrival at log time {log_time_ns} ns (topic {topic}, source {source:?})",
            input.display(),
        )
    };
    match pipe.push(a, outputs) {
        Ok(Admitted::Tracked | Admitted::Slip(_) | Admitted::Held | Admitted::Excluded) => {
            Ok(())
        }
        Err(Refusal::Late(_)) => {
            sum.late += 1;
            Ok(())
        }
        Err(Refusal::Tracker(_)) => Ok(()),
        Err(Refusal::NoFrame(n)) => Err(OfflineError::Input(format!(
            "{}: {n} PulseArrival messages came before any SourceSet; record the source set first or give --params with sources",
            here()
        ))),
        Err(e) => Err(OfflineError::Input(format!("{}: {e}", here()))),
    }
}

fn settings_metadata(
    setup: &NavSetup,
    sum: &SolveSummary,
    input: &Path,
    from_params: bool,
) -> BTreeMap<String, String> {
    let mut m = BTreeMap::new();
    let cfg = &setup.cfg;
    m.insert("method".into(), cfg.method.kind().to_string());
    if let Method::Window {
        width_s,
        degree,
        alignment,
    } = cfg.method
    {
        m.insert("window_s".into(), format!("{width_s}"));
        m.insert("degree".into(), format!("{degree}"));
        m.insert("alignment".into(), alignment.to_string());
    }
    if let Method::Filter(f) = &cfg.method {
        m.insert("filter.process_model".into(), f.process_model.to_string());
        // Only `orbit` goes round a central body (earth-site's is the Sun).
        if f.process_model == crate::filter::ProcessModel::Orbit {
            m.insert("filter.central_body".into(), f.central_body.to_string());
        }
    }
    m.insert("fix_interval_s".into(), format!("{}", cfg.fix_interval_s));
    if let Some(p) = &sum.propagation {
        m.insert("propagation".into(), p.clone());
    }
    if let Some(o) = &sum.propagation_override {
        m.insert("propagation_override".into(), o.clone());
    }
    let origin = match sum.absolute {
        Some(true) => OriginMode::Absolute.name(),
        Some(false) => OriginMode::FirstReception.name(),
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
