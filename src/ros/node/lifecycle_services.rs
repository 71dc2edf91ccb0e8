//! The `lifecycle_msgs` services of a managed node, as rclcpp's
//! `LifecycleNode` serves them: `~/change_state`, `~/get_state`,
//! `~/get_available_states`, `~/get_available_transitions` and
//! `~/get_transition_graph`; ros2-client has no lifecycle support, so the
//! request and response types are here (their CDR layout is the `.srv`
//! field order; the empty requests carry rosidl's one placeholder byte).

use serde::{Deserialize, Serialize};

use ros2_client::service::Server;

use super::lifecycle::{CallbackResult, State, Step, GRAPH};
use super::managed::{EndpointHooks, ManagedNode};
use crate::msg::lifecycle_msgs::{
    State as LifecycleState, Transition as LifecycleTransition, TransitionDescription,
    TransitionEvent,
};

/// `lifecycle_msgs/srv/ChangeState` request.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct ChangeStateRequest {
    /// The transition: by id, or by label when the id is 0.
    pub transition: LifecycleTransition,
}
/// `lifecycle_msgs/srv/ChangeState` response.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct ChangeStateResponse {
    /// True when the transition's callback succeeded.
    pub success: bool,
}
/// The request of the three services without arguments (rosidl gives an
/// empty structure one `uint8` member).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct EmptyRequest {
    /// rosidl's `structure_needs_at_least_one_member`.
    pub structure_needs_at_least_one_member: u8,
}
/// `lifecycle_msgs/srv/GetState` response.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct GetStateResponse {
    /// The current state.
    pub current_state: LifecycleState,
}
/// `lifecycle_msgs/srv/GetAvailableStates` response.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct GetAvailableStatesResponse {
    /// Every state of the machine.
    pub available_states: Vec<LifecycleState>,
}
/// `lifecycle_msgs/srv/GetAvailableTransitions` response (also
/// `get_transition_graph`'s).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct GetAvailableTransitionsResponse {
    /// The transitions.
    pub available_transitions: Vec<TransitionDescription>,
}

macro_rules! message {
    ($($t:ty),*) => { $( impl ros2_client::Message for $t {} )* };
}
message!(
    ChangeStateRequest,
    ChangeStateResponse,
    EmptyRequest,
    GetStateResponse,
    GetAvailableStatesResponse,
    GetAvailableTransitionsResponse
);

/// The five lifecycle servers.
pub struct LifecycleServers {
    pub(super) change_state: Server<ChangeStateRequest, ChangeStateResponse>,
    pub(super) get_state: Server<EmptyRequest, GetStateResponse>,
    pub(super) get_available_states: Server<EmptyRequest, GetAvailableStatesResponse>,
    pub(super) get_available_transitions: Server<EmptyRequest, GetAvailableTransitionsResponse>,
    pub(super) get_transition_graph: Server<EmptyRequest, GetAvailableTransitionsResponse>,
}

/// A step as a `TransitionEvent` at `timestamp_ns` of the node's clock.
pub fn event(step: &Step, timestamp_ns: u64) -> TransitionEvent {
    TransitionEvent {
        timestamp: timestamp_ns,
        transition: step.transition.msg(),
        start_state: step.transition.start.msg(),
        goal_state: step.transition.goal.msg(),
    }
}

/// `get_available_states`.
pub fn available_states() -> GetAvailableStatesResponse {
    GetAvailableStatesResponse {
        available_states: State::ALL.iter().map(|s| s.msg()).collect(),
    }
}

/// `get_transition_graph`.
pub fn transition_graph() -> GetAvailableTransitionsResponse {
    GetAvailableTransitionsResponse {
        available_transitions: GRAPH.iter().map(|t| t.description()).collect(),
    }
}

/// `get_available_transitions`.
pub fn available_transitions(st: &ManagedNode) -> GetAvailableTransitionsResponse {
    GetAvailableTransitionsResponse {
        available_transitions: st
            .lifecycle()
            .available()
            .iter()
            .map(|t| t.description())
            .collect(),
    }
}

/// Answers every pending request; the steps of the transitions taken are
/// returned for `~/transition_event`, in order.
pub fn serve(
    st: &mut ManagedNode,
    ls: &LifecycleServers,
    hooks: &mut dyn EndpointHooks,
) -> Vec<Step> {
    let mut steps = Vec::new();
    while let Ok(Some((id, _))) = ls.get_state.receive_request() {
        let current_state = st.state().msg();
        let _ = ls
            .get_state
            .send_response(id, GetStateResponse { current_state });
    }
    while let Ok(Some((id, _))) = ls.get_available_states.receive_request() {
        let _ = ls
            .get_available_states
            .send_response(id, available_states());
    }
    while let Ok(Some((id, _))) = ls.get_available_transitions.receive_request() {
        let _ = ls
            .get_available_transitions
            .send_response(id, available_transitions(st));
    }
    while let Ok(Some((id, _))) = ls.get_transition_graph.receive_request() {
        let _ = ls
            .get_transition_graph
            .send_response(id, transition_graph());
    }
    while let Ok(Some((id, req))) = ls.change_state.receive_request() {
        let t = &req.transition;
        let success = match st.change_state(t.id, &t.label, hooks) {
            Ok(o) => {
                steps.extend(o.steps);
                o.result == CallbackResult::Success
            }
            Err(_) => false,
        };
        let _ = ls
            .change_state
            .send_response(id, ChangeStateResponse { success });
    }
    steps
}
