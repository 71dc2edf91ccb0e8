//! The managed (lifecycle) node without DDS: the [`Lifecycle`] machine and
//! what each transition does to the navigator.
//!
//! * **configure** validates the parameters and builds the setup, the
//!   frame and the ephemeris ([`NodeState::new`]); a failure is FAILURE
//!   with its reason logged, kept for `/diagnostics`, and the node stays
//!   `unconfigured`.
//! * **activate** starts taking arrivals and publishing fixes;
//!   **deactivate** stops both and keeps the navigator (tracks, window,
//!   clock zero) for the next activate.
//! * **cleanup** (and `errorprocessing`) drops the navigator: back to
//!   `unconfigured`, with the parameters as they are. **shutdown** drops it
//!   for good.
//!
//! The DDS side ([`super::run`]) adds its endpoints through
//! [`EndpointHooks`]: the `source_set` subscription at configure, the
//! arrivals subscription at activate (the fix publishers exist from
//! start-up and are fed only while active). While unconfigured, parameter changes are checked one by one
//! (declared, type, range) and the whole set is validated by configure.

use ros2_client::ParameterValue as RclValue;

use super::super::params::ParamStore;
use super::lifecycle::{CallbackResult, Callbacks, Lifecycle, LifecycleError, Outcome, State};
use super::param_events;
use super::state::{Effect, Log, Names, NodeState};
use crate::msg::{
    DiagnosticArray, DiagnosticStatus, Header, KeyValue, PulseArrival, SourceSet, Time,
};

/// What the DDS side does at each transition (nothing, in tests).
pub trait EndpointHooks {
    /// After a successful configure: create the `source_set`
    /// subscription.
    fn configured(&mut self, nav: &NodeState) -> Result<(), String>;
    /// After a successful activate: create the arrivals subscription.
    fn activated(&mut self, nav: &NodeState) -> Result<(), String>;
    /// Deactivate: drop the arrivals subscription.
    fn deactivated(&mut self);
    /// Cleanup, shutdown or error: drop everything configure made.
    fn cleaned_up(&mut self);
}

/// No endpoints (the DDS-free tests).
pub struct NoEndpoints;

impl EndpointHooks for NoEndpoints {
    fn configured(&mut self, _: &NodeState) -> Result<(), String> {
        Ok(())
    }
    fn activated(&mut self, _: &NodeState) -> Result<(), String> {
        Ok(())
    }
    fn deactivated(&mut self) {}
    fn cleaned_up(&mut self) {}
}

/// The navigator's part of the node, as the transitions leave it.
struct Inner {
    names: Names,
    /// The parameters while no navigator holds them (unconfigured,
    /// finalized).
    store: ParamStore,
    nav: Option<NodeState>,
    active: bool,
    /// Why the last configure failed (cleared by a successful one).
    configure_error: Option<String>,
    /// The last SourceSet received, offered again to a navigator rebuilt
    /// after a time jump (its publisher may not send it again).
    last_source_set: Option<SourceSet>,
    dropped_inactive: u64,
    effects: Vec<Effect>,
    log: Log,
}

impl Inner {
    fn drop_nav(&mut self) {
        if let Some(nav) = self.nav.take() {
            self.store = nav.store().clone();
        }
        self.active = false;
        // A new configuration takes its frame from a SourceSet it receives
        // itself (the topic is latched), not from the old navigator's.
        self.last_source_set = None;
    }
}

struct Hooked<'a> {
    inner: &'a mut Inner,
    hooks: &'a mut dyn EndpointHooks,
}

impl Callbacks for Hooked<'_> {
    fn on_configure(&mut self) -> CallbackResult {
        let i = &mut *self.inner;
        match NodeState::new(i.names.clone(), i.store.clone()) {
            Ok(nav) => {
                if let Err(e) = self.hooks.configured(&nav) {
                    i.log
                        .warn(&format!("configure: creating the outputs failed: {e}"));
                    i.configure_error = Some(e);
                    return CallbackResult::Error;
                }
                let n = nav.pipeline().frame().map_or(0, |f| f.len());
                i.log.info(&if n > 0 {
                    format!("configured: frame of {n} sources from the parameters")
                } else {
                    format!(
                        "configured: no sources.* parameters, the frame comes from the first SourceSet on {}",
                        i.names.source_set_topic
                    )
                });
                i.nav = Some(nav);
                i.configure_error = None;
                CallbackResult::Success
            }
            Err(reason) => {
                i.log.warn(&format!(
                    "configure failed, the node stays unconfigured: {reason} (fix the parameters, e.g. with set_parameters, and configure again)"
                ));
                i.configure_error = Some(reason);
                CallbackResult::Failure
            }
        }
    }

    fn on_cleanup(&mut self) -> CallbackResult {
        self.hooks.cleaned_up();
        self.inner.drop_nav();
        self.inner.log.info("cleaned up: unconfigured");
        CallbackResult::Success
    }

    fn on_activate(&mut self) -> CallbackResult {
        let i = &mut *self.inner;
        let Some(nav) = i.nav.as_ref() else {
            return CallbackResult::Error;
        };
        if let Err(e) = self.hooks.activated(nav) {
            i.log
                .warn(&format!("activate: subscribing the arrivals failed: {e}"));
            return CallbackResult::Error;
        }
        i.active = true;
        i.log.info(&format!(
            "active: taking arrivals on {}",
            i.names.input_topic
        ));
        CallbackResult::Success
    }

    fn on_deactivate(&mut self) -> CallbackResult {
        self.hooks.deactivated();
        self.inner.active = false;
        self.inner
            .log
            .info("inactive: arrivals and fixes stopped, the navigator kept");
        CallbackResult::Success
    }

    fn on_shutdown(&mut self, from: State) -> CallbackResult {
        self.hooks.cleaned_up();
        self.inner.drop_nav();
        self.inner
            .log
            .info(&format!("shut down from {}: finalized", from.label()));
        CallbackResult::Success
    }

    fn on_error(&mut self, from: State) -> CallbackResult {
        self.hooks.cleaned_up();
        self.inner.drop_nav();
        self.inner.log.warn(&format!(
            "error while {}: everything configured dropped, unconfigured",
            from.label()
        ));
        CallbackResult::Success
    }
}

/// The managed node.
pub struct ManagedNode {
    machine: Lifecycle,
    inner: Inner,
}

impl ManagedNode {
    /// Unconfigured, with parameters `store` (checked one by one already;
    /// configure validates them as a whole). Queues the start-up
    /// `/parameter_events` publication.
    pub fn new(names: Names, store: ParamStore) -> ManagedNode {
        let log = Log::new(&names.node);
        let start = Effect::ParameterEvent(param_events::on_start(&store));
        ManagedNode {
            machine: Lifecycle::new(),
            inner: Inner {
                names,
                store,
                nav: None,
                active: false,
                configure_error: None,
                last_source_set: None,
                dropped_inactive: 0,
                effects: vec![start],
                log,
            },
        }
    }

    /// The current state.
    pub fn state(&self) -> State {
        self.machine.state()
    }

    /// The machine (for the services).
    pub fn lifecycle(&self) -> &Lifecycle {
        &self.machine
    }

    /// Why the last configure failed, while it is the last word.
    pub fn configure_error(&self) -> Option<&str> {
        self.inner.configure_error.as_deref()
    }

    /// The navigator, once configured.
    pub fn nav(&self) -> Option<&NodeState> {
        self.inner.nav.as_ref()
    }

    /// Arrivals received while not active, and so dropped.
    pub fn dropped_inactive(&self) -> u64 {
        self.inner.dropped_inactive
    }

    /// The log.
    pub fn log(&mut self) -> &mut Log {
        match &mut self.inner.nav {
            Some(n) => &mut n.log,
            None => &mut self.inner.log,
        }
    }

    /// The parameters in force.
    pub fn store(&self) -> &ParamStore {
        self.inner
            .nav
            .as_ref()
            .map_or(&self.inner.store, |n| n.store())
    }

    /// Requests transition `id` (by `label` when `id` is 0).
    pub fn change_state(
        &mut self,
        id: u8,
        label: &str,
        hooks: &mut dyn EndpointHooks,
    ) -> Result<Outcome, LifecycleError> {
        let mut cb = Hooked {
            inner: &mut self.inner,
            hooks,
        };
        let r = self.machine.trigger(id, label, &mut cb);
        if let Err(e) = &r {
            self.inner.log.warn(&format!("change_state refused: {e}"));
        }
        r
    }

    /// `autostart`: configure, then activate; stops at the first transition
    /// that does not succeed and returns its outcome.
    pub fn autostart(&mut self, hooks: &mut dyn EndpointHooks) -> Vec<Outcome> {
        let mut out = Vec::new();
        for label in ["configure", "activate"] {
            match self.change_state(0, label, hooks) {
                Ok(o) => {
                    let ok = o.result == CallbackResult::Success;
                    out.push(o);
                    if !ok {
                        break;
                    }
                }
                Err(_) => break,
            }
        }
        out
    }

    /// A pulse arrival: to the navigator while active, else dropped.
    pub fn on_arrival(&mut self, m: PulseArrival, now_ns: i64) {
        match (&mut self.inner.nav, self.inner.active) {
            (Some(nav), true) => nav.on_arrival(m, now_ns),
            _ => {
                self.inner.dropped_inactive += 1;
                let state = self.machine.state().label();
                self.inner.log.limited("inactive", || {
                    format!("pulse arrival dropped: the node is {state}, not active")
                });
            }
        }
    }

    /// A SourceSet: to the navigator once configured (inactive or active).
    pub fn on_source_set(&mut self, m: SourceSet) {
        if let Some(nav) = &mut self.inner.nav {
            self.inner.last_source_set = Some(m.clone());
            nav.on_source_set(m);
        }
    }

    /// ROS time went back by `back_ns` ([`super::time_jump`]): the
    /// navigator is rebuilt from the parameters in force, as configure
    /// builds it (tracks, window, held arrivals and the learned clock zero
    /// dropped; a frame from a SourceSet taken again from the last one),
    /// and the lifecycle state is kept. False when there is nothing to
    /// reset (not configured).
    pub fn reset_on_time_jump(&mut self, back_ns: i64) -> bool {
        let i = &mut self.inner;
        let Some(old) = i.nav.take() else {
            return false;
        };
        let store = old.store().clone();
        match NodeState::new(i.names.clone(), store) {
            Ok(mut nav) => {
                if let Some(set) = i.last_source_set.clone() {
                    nav.on_source_set(set);
                }
                nav.log.warn(&format!(
                    "ROS time jumped back by {:.3} s (use_sim_time): navigator reset, tracks and window dropped",
                    back_ns as f64 * 1e-9
                ));
                // Fixes of the old navigator not yet published are dropped.
                i.nav = Some(nav);
                true
            }
            Err(e) => {
                // The parameters were accepted by the old navigator; keep it.
                i.log.warn(&format!(
                    "time jump: rebuilding the navigator failed, kept the old one: {e}"
                ));
                i.nav = Some(old);
                false
            }
        }
    }

    /// A message that did not decode.
    pub fn on_undecodable(&mut self, what: &'static str, err: String) {
        match &mut self.inner.nav {
            Some(nav) => nav.on_undecodable(what, err),
            None => self
                .inner
                .log
                .limited(what, || format!("a {what} message did not decode: {err}")),
        }
    }

    /// Validates and applies a set of changes as one transaction: through
    /// the navigator once configured; while unconfigured, each change is
    /// checked against its declaration (the whole set at configure).
    pub fn apply(&mut self, changes: &[(String, RclValue)]) -> Result<(), String> {
        if let Some(nav) = &mut self.inner.nav {
            return nav.apply(changes);
        }
        let i = &mut self.inner;
        let m = match i.store.candidate(changes) {
            Ok(m) => m,
            Err(reason) => {
                let names: Vec<&str> = changes.iter().map(|(n, _)| n.as_str()).collect();
                i.log.warn(&format!(
                    "parameter change rejected, nothing changed: [{}]: {reason}",
                    names.join(", ")
                ));
                return Err(reason);
            }
        };
        if let Some((_, RclValue::Boolean(b))) = changes.iter().find(|(n, _)| n == "use_sim_time") {
            i.effects.push(Effect::SetUseSimTime(*b));
        }
        i.store.commit(m);
        i.effects
            .push(Effect::ParameterEvent(param_events::on_change(
                &i.store, changes,
            )));
        Ok(())
    }

    /// What the loop must do now (drained). Fixes only while active.
    pub fn take_effects(&mut self) -> Vec<Effect> {
        let mut v = std::mem::take(&mut self.inner.effects);
        if let Some(nav) = &mut self.inner.nav {
            let active = self.inner.active;
            v.extend(
                nav.take_effects()
                    .into_iter()
                    .filter(|e| active || !matches!(e, Effect::Fix(_))),
            );
        }
        v
    }

    /// The `/diagnostics` message: the navigator's statuses, each with the
    /// lifecycle state, once configured; one `lifecycle` status (with the
    /// reason of a failed configure) before; none once finalized.
    pub fn diagnostics(&mut self, stamp: Time, elapsed_s: f64) -> Option<DiagnosticArray> {
        let state = self.machine.state();
        if state == State::Finalized {
            return None;
        }
        let kv = |k: &str, v: &str| KeyValue {
            key: k.to_string(),
            value: v.to_string(),
        };
        if let Some(nav) = &mut self.inner.nav {
            let mut d = nav.diagnostics(stamp, elapsed_s);
            for s in &mut d.status {
                s.values.push(kv("lifecycle_state", state.label()));
            }
            return Some(d);
        }
        let (level, message) = match &self.inner.configure_error {
            Some(e) => (
                DiagnosticStatus::LEVEL_ERROR,
                format!("unconfigured: configure failed: {e}"),
            ),
            None => (
                DiagnosticStatus::LEVEL_WARN,
                "unconfigured: waiting for configure (~/change_state)".to_string(),
            ),
        };
        let mut values = vec![
            kv("lifecycle_state", state.label()),
            kv(
                "arrivals_dropped_inactive",
                &self.inner.dropped_inactive.to_string(),
            ),
        ];
        if let Some(e) = &self.inner.configure_error {
            values.push(kv("configure_error", e));
        }
        let hardware_id = match self.inner.store.value("diagnostics.hardware_id") {
            Some(crate::params::ParamValue::String(s)) => s,
            _ => self.inner.names.node.clone(),
        };
        Some(DiagnosticArray {
            header: Header {
                stamp,
                frame_id: String::new(),
            },
            status: vec![DiagnosticStatus {
                level,
                name: format!("{}: lifecycle", self.inner.names.node),
                message,
                hardware_id,
                values,
            }],
        })
    }
}
