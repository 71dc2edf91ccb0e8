//! The ROS 2 managed-node state machine, without DDS: the states and
//! transitions of the design (design.ros2.org "Managed nodes") with the ids
//! of `lifecycle_msgs/msg/State` and `Transition`, and the labels and
//! callback-result transitions of rcl_lifecycle's default state machine, so
//! that a lifecycle manager (nav2's, or an rclpy client) sees what it sees
//! from an rclcpp `LifecycleNode`.
//!
//! A requested transition (configure, cleanup, activate, deactivate,
//! shutdown) moves to its transition state, runs the node's callback and
//! moves on by the callback's result: SUCCESS to the goal, FAILURE back to
//! where it started (shutdown always finalizes), ERROR to
//! `errorprocessing`, whose own callback decides between `unconfigured`
//! (SUCCESS) and `finalized`. Every step is a [`Step`], published as a
//! `TransitionEvent`.

use thiserror::Error;

use crate::msg::lifecycle_msgs::{
    State as LifecycleState, Transition as LifecycleTransition, TransitionDescription,
};

/// A state of the machine, primary or transitional.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum State {
    /// `unconfigured` (1): nothing built; the start state.
    Unconfigured,
    /// `inactive` (2): configured, not processing.
    Inactive,
    /// `active` (3): processing and publishing.
    Active,
    /// `finalized` (4): the end.
    Finalized,
    /// `configuring` (10).
    Configuring,
    /// `cleaningup` (11).
    CleaningUp,
    /// `shuttingdown` (12).
    ShuttingDown,
    /// `activating` (13).
    Activating,
    /// `deactivating` (14).
    Deactivating,
    /// `errorprocessing` (15).
    ErrorProcessing,
}

impl State {
    /// Every state of the machine, primary states first (what
    /// `get_available_states` answers, as rcl_lifecycle registers them).
    pub const ALL: [State; 10] = [
        State::Unconfigured,
        State::Inactive,
        State::Active,
        State::Finalized,
        State::Configuring,
        State::CleaningUp,
        State::ShuttingDown,
        State::Activating,
        State::Deactivating,
        State::ErrorProcessing,
    ];

    /// The `lifecycle_msgs/msg/State` id.
    pub fn id(self) -> u8 {
        match self {
            State::Unconfigured => 1,
            State::Inactive => 2,
            State::Active => 3,
            State::Finalized => 4,
            State::Configuring => 10,
            State::CleaningUp => 11,
            State::ShuttingDown => 12,
            State::Activating => 13,
            State::Deactivating => 14,
            State::ErrorProcessing => 15,
        }
    }

    /// rcl_lifecycle's label.
    pub fn label(self) -> &'static str {
        match self {
            State::Unconfigured => "unconfigured",
            State::Inactive => "inactive",
            State::Active => "active",
            State::Finalized => "finalized",
            State::Configuring => "configuring",
            State::CleaningUp => "cleaningup",
            State::ShuttingDown => "shuttingdown",
            State::Activating => "activating",
            State::Deactivating => "deactivating",
            State::ErrorProcessing => "errorprocessing",
        }
    }

    /// As a message.
    pub fn msg(self) -> LifecycleState {
        LifecycleState {
            id: self.id(),
            label: self.label().to_string(),
        }
    }

    /// True for the four primary states (the only ones the machine rests in).
    pub fn is_primary(self) -> bool {
        self.id() <= 4
    }
}

/// A node callback's answer (`lifecycle_msgs/msg/Transition`
/// `TRANSITION_CALLBACK_*`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum CallbackResult {
    /// Done: go on to the goal.
    Success,
    /// Refused, nothing changed: back to the start state.
    Failure,
    /// Something broke: to `errorprocessing`.
    Error,
}

/// One edge of the machine.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Transition {
    /// The `lifecycle_msgs/msg/Transition` id.
    pub id: u8,
    /// rcl_lifecycle's label.
    pub label: &'static str,
    /// Where it starts.
    pub start: State,
    /// Where it goes.
    pub goal: State,
}

impl Transition {
    /// As a message.
    pub fn msg(&self) -> LifecycleTransition {
        LifecycleTransition {
            id: self.id,
            label: self.label.to_string(),
        }
    }

    /// As a `TransitionDescription`.
    pub fn description(&self) -> TransitionDescription {
        TransitionDescription {
            transition: self.msg(),
            start_state: self.start.msg(),
            goal_state: self.goal.msg(),
        }
    }

    /// True for the transitions a client may request (ids below 10); the
    /// others follow a callback's result.
    pub fn is_requestable(&self) -> bool {
        self.id < 10
    }
}

const fn t(id: u8, label: &'static str, start: State, goal: State) -> Transition {
    Transition {
        id,
        label,
        start,
        goal,
    }
}

const OK: &str = "transition_success";
const FAIL: &str = "transition_failure";
const ERR: &str = "transition_error";

/// rcl_lifecycle's default state machine, every edge (what
/// `get_transition_graph` answers).
pub const GRAPH: [Transition; 25] = {
    use State::*;
    [
        t(1, "configure", Unconfigured, Configuring),
        t(10, OK, Configuring, Inactive),
        t(11, FAIL, Configuring, Unconfigured),
        t(12, ERR, Configuring, ErrorProcessing),
        t(2, "cleanup", Inactive, CleaningUp),
        t(20, OK, CleaningUp, Unconfigured),
        t(21, FAIL, CleaningUp, Inactive),
        t(22, ERR, CleaningUp, ErrorProcessing),
        t(3, "activate", Inactive, Activating),
        t(30, OK, Activating, Active),
        t(31, FAIL, Activating, Inactive),
        t(32, ERR, Activating, ErrorProcessing),
        t(4, "deactivate", Active, Deactivating),
        t(40, OK, Deactivating, Inactive),
        t(41, FAIL, Deactivating, Active),
        t(42, ERR, Deactivating, ErrorProcessing),
        t(5, "shutdown", Unconfigured, ShuttingDown),
        t(6, "shutdown", Inactive, ShuttingDown),
        t(7, "shutdown", Active, ShuttingDown),
        t(50, OK, ShuttingDown, Finalized),
        t(51, FAIL, ShuttingDown, Finalized),
        t(52, ERR, ShuttingDown, ErrorProcessing),
        t(60, OK, ErrorProcessing, Unconfigured),
        t(61, FAIL, ErrorProcessing, Finalized),
        t(62, ERR, ErrorProcessing, Finalized),
    ]
};

/// The node's side of the machine: one callback per requested transition,
/// and one for `errorprocessing`.
pub trait Callbacks {
    /// `configuring`: validate the parameters, build what the node needs.
    fn on_configure(&mut self) -> CallbackResult;
    /// `cleaningup`: forget what configure built.
    fn on_cleanup(&mut self) -> CallbackResult;
    /// `activating`: start processing and publishing.
    fn on_activate(&mut self) -> CallbackResult;
    /// `deactivating`: stop processing and publishing, keep the state.
    fn on_deactivate(&mut self) -> CallbackResult;
    /// `shuttingdown`, from the primary state `from`.
    fn on_shutdown(&mut self, from: State) -> CallbackResult;
    /// `errorprocessing`, entered from the transition state `from`:
    /// SUCCESS recovers to `unconfigured`, anything else finalizes.
    fn on_error(&mut self, from: State) -> CallbackResult;
}

/// A transition that cannot be taken now.
#[derive(Clone, Debug, Error, PartialEq, Eq)]
pub enum LifecycleError {
    /// No transition of that id (or label) starts at the current state.
    #[error("transition {requested} is not available in state {state}; available: {available}")]
    NotAvailable {
        /// What was asked, as `id (label)`.
        requested: String,
        /// The current state's label.
        state: &'static str,
        /// The transitions that are, as `id (label)`.
        available: String,
    },
}

/// One step the machine took (a `TransitionEvent`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Step {
    /// The edge taken.
    pub transition: Transition,
}

/// What a requested transition did.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Outcome {
    /// The result of the requested transition's callback
    /// (`ChangeState` answers `success` only for SUCCESS, as rclcpp).
    pub result: CallbackResult,
    /// The steps, in order: into the transition state, out of it by the
    /// result, and (after ERROR) out of `errorprocessing`.
    pub steps: Vec<Step>,
    /// The primary state reached.
    pub state: State,
}

/// The machine: always at rest in a primary state between requests.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Lifecycle {
    current: State,
}

impl Default for Lifecycle {
    fn default() -> Self {
        Lifecycle::new()
    }
}

fn edge(start: State, id: u8) -> Option<Transition> {
    GRAPH
        .iter()
        .find(|t| t.start == start && t.id == id)
        .copied()
}

fn describe(ts: &[Transition]) -> String {
    let v: Vec<String> = ts
        .iter()
        .map(|t| format!("{} ({})", t.id, t.label))
        .collect();
    if v.is_empty() {
        "none".into()
    } else {
        v.join(", ")
    }
}

impl Lifecycle {
    /// At `unconfigured`.
    pub fn new() -> Lifecycle {
        Lifecycle {
            current: State::Unconfigured,
        }
    }

    /// The current (primary) state.
    pub fn state(&self) -> State {
        self.current
    }

    /// The transitions a client may request now (`get_available_transitions`).
    pub fn available(&self) -> Vec<Transition> {
        GRAPH
            .iter()
            .filter(|t| t.start == self.current && t.is_requestable())
            .copied()
            .collect()
    }

    /// The requested transition: by `id`, or by `label` when `id` is 0
    /// (`TRANSITION_CREATE`, as rclcpp's `change_state` service reads it).
    pub fn resolve(&self, id: u8, label: &str) -> Result<Transition, LifecycleError> {
        let avail = self.available();
        let found = if id == 0 {
            avail.iter().find(|t| t.label == label)
        } else {
            avail.iter().find(|t| t.id == id)
        };
        found.copied().ok_or_else(|| LifecycleError::NotAvailable {
            requested: if id == 0 {
                format!("{label:?}")
            } else {
                format!("{id} ({label:?})")
            },
            state: self.current.label(),
            available: describe(&avail),
        })
    }

    /// Takes the requested transition, running the callbacks; a transition
    /// not available now changes nothing.
    pub fn trigger(
        &mut self,
        id: u8,
        label: &str,
        cb: &mut dyn Callbacks,
    ) -> Result<Outcome, LifecycleError> {
        let first = self.resolve(id, label)?;
        let from = self.current;
        let mut steps = vec![Step { transition: first }];
        let middle = first.goal;
        let result = match middle {
            State::Configuring => cb.on_configure(),
            State::CleaningUp => cb.on_cleanup(),
            State::Activating => cb.on_activate(),
            State::Deactivating => cb.on_deactivate(),
            _ => cb.on_shutdown(from),
        };
        let mut here = self.follow(middle, result, &mut steps);
        if here == State::ErrorProcessing {
            let r = cb.on_error(middle);
            here = self.follow(here, r, &mut steps);
        }
        self.current = here;
        Ok(Outcome {
            result,
            steps,
            state: here,
        })
    }

    /// Leaves transition state `at` by the callback result.
    fn follow(&self, at: State, r: CallbackResult, steps: &mut Vec<Step>) -> State {
        let base = match at {
            State::Configuring => 10,
            State::CleaningUp => 20,
            State::Activating => 30,
            State::Deactivating => 40,
            State::ShuttingDown => 50,
            _ => 60,
        };
        let id = base
            + match r {
                CallbackResult::Success => 0,
                CallbackResult::Failure => 1,
                CallbackResult::Error => 2,
            };
        // Every (transition state, result) pair is in GRAPH.
        let Some(t) = edge(at, id) else {
            return State::Finalized;
        };
        steps.push(Step { transition: t });
        t.goal
    }
}
