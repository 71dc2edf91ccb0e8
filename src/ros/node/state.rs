//! The node's state machine, without DDS: messages and parameter changes
//! in, messages to publish and log lines out. The poll loop
//! ([`super::run`]) feeds it and publishes what it returns; tests drive it
//! directly.

use std::collections::HashMap;
use std::time::{Duration, Instant};

use ros2_client::ParameterValue as RclValue;

use crate::gravity::PropagationError;
use crate::msg::convert::{
    fix_messages, ros_stamp_at, source_set_info, sources_from_set, FixMessages, SourceSetInfo,
};
use crate::msg::{DiagnosticArray, Header, PulseArrival, SourceSet, Time};
use crate::params::{adopt_declared_propagation, nav_setup, NavSetup, ParamMap, Resolved};
use crate::pipeline::{
    Admitted, ArrivalIn, Counters, FrameOffer, Output, Pipeline, Refusal, Tally,
};
use crate::solver::{Fix, SolveError};
use crate::tracker::SlipReason;

use super::super::diagnostics::{self, DiagInput};
use super::super::params::ParamStore;
use super::param_events::{self, ParamEvent};

/// What the poll loop must do after an event.
#[derive(Clone, Debug, PartialEq)]
pub enum Effect {
    /// Publish one fix's messages.
    Fix(Box<FixMessages>),
    /// Set the node's `use_sim_time` (ros2-client owns the clock).
    SetUseSimTime(bool),
    /// Publish a `/parameter_events` message ([`super::param_events`]).
    ParameterEvent(ParamEvent),
}

/// Rate-limited logging to stderr (one line per key per 5 s, with the
/// number suppressed).
pub struct Log {
    node: String,
    last: HashMap<&'static str, (Instant, u64)>,
}

impl Log {
    /// A log for node `node`.
    pub fn new(node: &str) -> Log {
        Log {
            node: node.to_string(),
            last: HashMap::new(),
        }
    }
    /// An info line.
    pub fn info(&self, msg: &str) {
        eprintln!("[INFO] [{}]: {msg}", self.node);
    }
    /// A warning line.
    pub fn warn(&self, msg: &str) {
        eprintln!("[WARN] [{}]: {msg}", self.node);
    }
    /// A warning, at most once per 5 s per key.
    pub fn limited(&mut self, key: &'static str, msg: impl FnOnce() -> String) {
        let now = Instant::now();
        let e = self
            .last
            .entry(key)
            .or_insert((now - Duration::from_secs(3600), 0));
        if now.duration_since(e.0) >= Duration::from_secs(5) {
            let suppressed = e.1;
            *e = (now, 0);
            let extra = if suppressed > 0 {
                format!(" ({suppressed} similar suppressed)")
            } else {
                String::new()
            };
            eprintln!("[WARN] [{}]: {}{extra}", self.node, msg());
        } else {
            e.1 += 1;
        }
    }
}

/// The names the state needs to describe itself.
#[derive(Clone, Debug)]
pub struct Names {
    /// Node name (diagnostics task prefix).
    pub node: String,
    /// The resolved `pulse_arrivals` topic.
    pub input_topic: String,
    /// The resolved `source_set` topic.
    pub source_set_topic: String,
}

/// The node's state.
pub struct NodeState {
    names: Names,
    store: ParamStore,
    setup: NavSetup,
    pipe: Pipeline,
    generation: u64,
    last_change: String,
    last_rejected: String,
    clock_zero_ns: Option<i64>,
    /// The first SourceSet's declarations (time origin, propagation model)
    /// and what they resolved to; `None` until one came.
    declared: Option<(SourceSetInfo, Resolved)>,
    counters_at_diag: Counters,
    /// The filter's (rejected, resets) at the previous diagnostics.
    filter_at_diag: (u64, u64),
    /// The filter's start, as last logged.
    filter_start: Option<crate::filter::StartState>,
    accepted_at_diag: HashMap<String, u64>,
    arrivals_total: u64,
    last_arrival: Option<Instant>,
    last_attempt: Option<Instant>,
    last_fix: Option<Fix>,
    tally: Tally,
    /// Why the ephemeris failed at the newest attempt (the `frame`
    /// diagnostic); cleared by a fix.
    ephemeris_error: Option<String>,
    effects: Vec<Effect>,
    outputs: Vec<Output>,
    /// The log.
    pub log: Log,
}

/// The setup and pipeline a parameter map gives.
pub fn build(m: &ParamMap) -> Result<(NavSetup, Pipeline), String> {
    let setup = nav_setup(m).map_err(|e| e.to_string())?;
    let pipe = Pipeline::new(setup.pipeline_config()).map_err(|e| e.to_string())?;
    Ok((setup, pipe))
}

impl NodeState {
    /// The state for parameters `store` (what configure builds; the
    /// start-up `/parameter_events` publication is the managed node's).
    pub fn new(names: Names, store: ParamStore) -> Result<NodeState, String> {
        let (setup, pipe) = build(store.given())?;
        let log = Log::new(&names.node);
        Ok(NodeState {
            clock_zero_ns: setup.node.clock_zero_ns,
            declared: None,
            names,
            store,
            setup,
            pipe,
            generation: 0,
            last_change: String::new(),
            last_rejected: String::new(),
            counters_at_diag: Counters::default(),
            filter_at_diag: (0, 0),
            filter_start: None,
            accepted_at_diag: HashMap::new(),
            arrivals_total: 0,
            last_arrival: None,
            last_attempt: None,
            last_fix: None,
            tally: Tally::default(),
            ephemeris_error: None,
            effects: Vec::new(),
            outputs: Vec::new(),
            log,
        })
    }

    /// The settings in force.
    pub fn setup(&self) -> &NavSetup {
        &self.setup
    }

    /// The parameter store (for the parameter services).
    pub fn store(&self) -> &ParamStore {
        &self.store
    }

    /// The pipeline.
    pub fn pipeline(&self) -> &Pipeline {
        &self.pipe
    }

    /// What the loop must do now (drained).
    pub fn take_effects(&mut self) -> Vec<Effect> {
        std::mem::take(&mut self.effects)
    }

    fn frame_names(&self) -> Vec<String> {
        self.pipe.frame().map_or(Vec::new(), |f| {
            f.sources().iter().map(|s| s.name.clone()).collect()
        })
    }

    /// A message that did not decode.
    pub fn on_undecodable(&mut self, what: &'static str, err: String) {
        let r = self.pipe.refuse(Refusal::Undecodable(err));
        self.log
            .limited(what, || format!("a {what} message did not decode: {r}"));
    }

    /// A SourceSet: the frame when the parameters give none (the first one
    /// wins, as in `solve`; a different later one is reported and ignored).
    pub fn on_source_set(&mut self, m: SourceSet) {
        let sources = match sources_from_set(&m) {
            Ok(s) => s,
            Err(e) => {
                self.pipe.refuse(Refusal::BadClock(e.to_string()));
                self.log
                    .limited("set", || format!("SourceSet ignored: {e}"));
                return;
            }
        };
        if self.declared.is_none() {
            // The first SourceSet declares the propagation model, as in
            // `solve`: the pipeline is rebuilt for it before the frame.
            let declared = source_set_info(&m)
                .map_err(|e| e.to_string())
                .and_then(|info| {
                    adopt_declared_propagation(&self.setup, &mut self.pipe, &m, &mut self.outputs)
                        .map(|r| (info, r))
                });
            match declared {
                Ok(d) => self.declared = Some(d),
                Err(e) => {
                    self.last_rejected =
                        format!("SourceSet on {}: {e}", self.names.source_set_topic);
                    self.log.warn(&format!("SourceSet refused: {e}"));
                    return;
                }
            }
        }
        match self.pipe.offer_sources(sources, &mut self.outputs) {
            Ok(FrameOffer::Adopted) => {
                self.generation += 1;
                self.last_change = format!(
                    "frame from the SourceSet on {}: [{}]",
                    self.names.source_set_topic,
                    self.frame_names().join(", ")
                );
                self.log.info(&self.last_change);
                self.flush_outputs();
            }
            Ok(FrameOffer::ConfiguredSourcesWin) => self.log.limited("set_params", || {
                "SourceSet ignored: the sources.* parameters define the frame".to_string()
            }),
            Ok(FrameOffer::Differs) => self.log.limited("set_changed", || {
                "a different SourceSet ignored: the first one defines the frame (restart the node, or set sources.* parameters)".to_string()
            }),
            Ok(FrameOffer::Same) => {}
            Err(e) => self.log.warn(&format!("SourceSet refused: {e}")),
        }
    }

    /// One pulse arrival; `now_ns` is the node's clock (for unstamped
    /// arrivals when the clock zero is learned).
    pub fn on_arrival(&mut self, m: PulseArrival, now_ns: i64) {
        self.arrivals_total += 1;
        self.last_arrival = Some(Instant::now());
        let clock = match m.clock.to_clock_time() {
            Ok(c) => c,
            Err(e) => {
                let r = self.pipe.refuse(Refusal::BadClock(e.to_string()));
                self.log.limited("clock", || {
                    format!("pulse arrival from {} ignored: {r}", m.source_id)
                });
                return;
            }
        };
        if self.clock_zero_ns.is_none() {
            self.learn_clock_zero(clock, m.header.stamp.as_nanos(), now_ns);
        }
        let a = ArrivalIn {
            source: &m.source_id,
            clock,
            pulse: m.pulse(),
            sigma_s: m.sigma_s,
        };
        let r = self.pipe.push(a, &mut self.outputs);
        self.report(&m.source_id, r);
        self.flush_outputs();
    }

    /// The mapping of `solve` (msg::convert::ros_time_ns): a bag stamped by
    /// pulsar-nav gives clock zero 0 exactly. A stamp of 0 means
    /// "unstamped", unless the reading maps to 0 too.
    fn learn_clock_zero(&mut self, clock: crate::time::ClockTime, stamp_ns: i64, now_ns: i64) {
        let clock_ns = crate::msg::convert::ros_time_ns(clock) as i128;
        let stamp = stamp_ns as i128;
        let base = if stamp != 0 || clock_ns == 0 {
            stamp
        } else {
            now_ns as i128
        };
        self.clock_zero_ns =
            Some((base - clock_ns).clamp(i64::MIN as i128, i64::MAX as i128) as i64);
    }

    fn report(&mut self, name: &str, r: Result<Admitted, Refusal>) {
        match r {
            Ok(Admitted::Slip(reason)) => self.log.limited("slip", || {
                let what = match reason {
                    SlipReason::ClockBackwards { .. } => "clock went backwards",
                    _ => "tracking restarted",
                };
                format!("cycle slip on {name} ({what}): {reason:?}; the source rejoins once re-anchored")
            }),
            Ok(_) => {}
            Err(r @ Refusal::NoFrame(_)) => {
                let topic = self.names.source_set_topic.clone();
                self.log.limited("no_frame", || {
                    format!("pulse arrival dropped: {r} (on {topic})")
                })
            }
            Err(r @ Refusal::Late(_)) => self
                .log
                .limited("late", || format!("pulse arrival from {name} ignored: {r}")),
            Err(r @ Refusal::Tracker(_)) => self.log.limited("rejected", || {
                format!("pulse arrival from {name} ignored: {r}")
            }),
            Err(r @ Refusal::UnknownSource { .. }) => self.log.limited("unknown", || {
                format!("pulse arrival ignored: {r}")
            }),
            Err(r) => self
                .log
                .limited("arrival", || format!("pulse arrival from {name} ignored: {r}")),
        }
    }

    /// The header of a fix: its origin's frame, its epoch as ROS time with the clock zero
    /// ([`ros_stamp_at`], the same mapping as `solve` with zero 0).
    fn header(&self, fix: &Fix) -> Header {
        Header {
            stamp: ros_stamp_at(fix.epoch, self.clock_zero_ns.unwrap_or(0)),
            frame_id: self.setup.frame_id_of(fix.origin).to_string(),
        }
    }

    /// Logs how the filter started, once it did (or that it waits for a
    /// window fix, once).
    fn log_filter_start(&mut self) {
        let Some(start) = self
            .pipe
            .navigator()
            .and_then(|n| n.filter_stats())
            .map(|s| s.start)
        else {
            return;
        };
        let kind = |s: &crate::filter::StartState| std::mem::discriminant(s);
        if self.filter_start.as_ref().map(kind) != Some(kind(&start)) {
            self.log
                .info(&format!("filter start: {}", start.describe()));
            self.filter_start = Some(start);
        }
    }

    /// Turns the pipeline's outputs into effects, exactly as `solve` writes
    /// them.
    fn flush_outputs(&mut self) {
        if !self.outputs.is_empty() {
            self.log_filter_start();
        }
        let outputs = std::mem::take(&mut self.outputs);
        for o in outputs {
            self.last_attempt = Some(Instant::now());
            self.tally.note(&o);
            match o {
                Output::Fix(fix) => {
                    let Some(frame) = self.pipe.frame() else {
                        continue;
                    };
                    let header = self.header(&fix);
                    match fix_messages(&fix, frame, header, &self.setup.child_frame_id) {
                        Ok(m) => self.effects.push(Effect::Fix(Box::new(m))),
                        Err(e) => self
                            .log
                            .limited("conv", || format!("fix not publishable: {e}")),
                    }
                    self.last_fix = Some(fix);
                    self.ephemeris_error = None;
                }
                Output::NoFix { reason, .. } => {
                    if let SolveError::Propagation(PropagationError::Ephemeris(e)) = &reason {
                        self.ephemeris_error = Some(e.to_string());
                    }
                    let msg = self.tally.last_no_fix.clone().unwrap_or_default();
                    self.log.limited("nofix", || msg);
                }
            }
        }
    }

    /// The `/diagnostics` message for a period of `elapsed_s` wall seconds.
    pub fn diagnostics(&mut self, stamp: Time, elapsed_s: f64) -> DiagnosticArray {
        let counters = *self.pipe.counters();
        let recent = counters.since(&self.counters_at_diag);
        self.counters_at_diag = counters;
        let header = Header {
            stamp,
            frame_id: String::new(),
        };
        let Some(nav) = self.pipe.navigator() else {
            return DiagnosticArray {
                header,
                status: diagnostics::waiting_for_frame(
                    &self.names.node,
                    &self.setup.node.hardware_id,
                    &self.names.source_set_topic,
                    self.pipe.held(),
                    self.arrivals_total,
                    &counters,
                ),
            };
        };
        let frame = nav.frame();
        let rates: Vec<f64> = frame
            .sources()
            .iter()
            .zip(nav.stats())
            .map(|(s, st)| {
                let before = self.accepted_at_diag.get(&s.name).copied().unwrap_or(0);
                st.accepted.saturating_sub(before) as f64 / elapsed_s
            })
            .collect();
        self.accepted_at_diag = frame
            .sources()
            .iter()
            .zip(nav.stats())
            .map(|(s, st)| (s.name.clone(), st.accepted))
            .collect();
        let method = nav.config().method.to_string();
        let filter = match (nav.filter_stats(), &nav.config().method) {
            (Some(stats), crate::engine::Method::Filter(cfg)) => {
                let (rej, resets) = self.filter_at_diag;
                self.filter_at_diag = (stats.ekf.rejected, stats.ekf.resets);
                Some(diagnostics::FilterDiag {
                    rejected_recent: stats.ekf.rejected.saturating_sub(rej),
                    resets_recent: stats.ekf.resets.saturating_sub(resets),
                    sigma_warn_m: cfg.sigma_warn_m,
                    stats,
                })
            }
            _ => None,
        };
        let d = DiagInput {
            node_name: &self.names.node,
            hardware_id: &self.setup.node.hardware_id,
            input_topic: &self.names.input_topic,
            frame,
            stats: nav.stats(),
            rates_hz: &rates,
            excluded: &self.setup.exclude,
            stale_after_s: nav.config().stale_after_s,
            last_fix: self.last_fix.as_ref(),
            last_error: self.tally.last_no_fix.as_deref(),
            fixes_published: self.tally.fixes,
            fix_errors: self.tally.no_fix,
            since_arrival_s: self.last_arrival.map(|t| t.elapsed().as_secs_f64()),
            since_attempt_s: self.last_attempt.map(|t| t.elapsed().as_secs_f64()),
            arrivals_total: self.arrivals_total,
            counters,
            recent,
            generation: self.generation,
            method: &method,
            last_change: &self.last_change,
            last_rejected: &self.last_rejected,
            ephemeris_error: self.ephemeris_error.as_deref(),
            clock_steps: nav.clock_steps(),
            filter,
        };
        DiagnosticArray {
            header,
            status: diagnostics::statuses(&d),
        }
    }

    /// Validates and applies a set of changes as one transaction; on
    /// refusal nothing changes and the reason is returned.
    pub fn apply(&mut self, changes: &[(String, RclValue)]) -> Result<(), String> {
        match self.try_apply(changes) {
            Ok(()) => Ok(()),
            Err(reason) => {
                let names: Vec<&str> = changes.iter().map(|(n, _)| n.as_str()).collect();
                self.last_rejected = format!("[{}]: {reason}", names.join(", "));
                self.log.warn(&format!(
                    "parameter change rejected, nothing changed: {}",
                    self.last_rejected
                ));
                Err(reason)
            }
        }
    }

    fn try_apply(&mut self, changes: &[(String, RclValue)]) -> Result<(), String> {
        let m = self.store.candidate(changes)?;
        let setup = nav_setup(&m).map_err(|e| e.to_string())?;
        let (cfg, resolved) = match &self.declared {
            Some((info, _)) => {
                let (cfg, r) = setup.pipeline_config_for(info).map_err(|e| e.to_string())?;
                (cfg, Some((info.clone(), r)))
            }
            None => (setup.pipeline_config(), None),
        };
        let mut pipe = self.pipe.reconfigured(cfg).map_err(|e| e.to_string())?;
        if self.pipe.frame().is_some() && pipe.frame().is_none() {
            return Err(
                "the change leaves no null frame (no sources.* and no SourceSet received)".into(),
            );
        }
        let old_names = self.frame_names();
        if let Some((_, RclValue::Boolean(b))) = changes.iter().find(|(n, _)| n == "use_sim_time") {
            self.effects.push(Effect::SetUseSimTime(*b));
        }
        if changes.iter().any(|(n, _)| n == "stamp.clock_zero_ns") {
            self.clock_zero_ns = setup.node.clock_zero_ns;
        }
        pipe.take_held_from(&mut self.pipe, &mut self.outputs);
        self.pipe = pipe;
        if resolved.is_some() {
            self.declared = resolved;
        }
        self.setup = setup;
        self.store.commit(m);
        self.effects
            .push(Effect::ParameterEvent(param_events::on_change(
                &self.store,
                changes,
            )));
        self.generation += 1;
        self.last_change =
            describe_change(changes, &old_names, &self.frame_names(), &self.last_fix);
        self.log
            .info(&format!("parameters changed: {}", self.last_change));
        self.flush_outputs();
        Ok(())
    }
}

fn describe_change(
    changes: &[(String, RclValue)],
    old: &[String],
    new: &[String],
    last_fix: &Option<Fix>,
) -> String {
    let list = |v: Vec<&String>| v.iter().map(|s| s.as_str()).collect::<Vec<_>>().join(", ");
    let dropped = list(old.iter().filter(|n| !new.contains(n)).collect());
    let added = list(new.iter().filter(|n| !old.contains(n)).collect());
    let names: Vec<&str> = changes.iter().map(|(n, _)| n.as_str()).collect();
    let epoch = last_fix.as_ref().map_or("start".to_string(), |f| {
        format!("{:.6} s", f.epoch.seconds_f64())
    });
    let mut s = format!(
        "set [{}] after the fix at {epoch}; frame now [{}] ({} sources)",
        names.join(", "),
        new.join(", "),
        new.len()
    );
    if !dropped.is_empty() {
        s.push_str(&format!("; dropped [{dropped}]"));
    }
    if !added.is_empty() {
        s.push_str(&format!("; added [{added}]"));
    }
    s
}
