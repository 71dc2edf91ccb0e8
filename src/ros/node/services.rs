//! The six parameter services, answered from the [`ManagedNode`]: reads from
//! its store, changes through [`ManagedNode::apply`] (one transaction per
//! request for `set_parameters_atomically`, one per parameter for
//! `set_parameters`, as rclcpp does).

use ros2_client::parameters::raw;
use ros2_client::rcl_interfaces::*;
use ros2_client::ParameterValue as RclValue;

use super::endpoints::ParamServers;
use super::managed::ManagedNode;
use crate::ros::params::raw_change;

fn result(r: Result<(), String>) -> raw::SetParametersResult {
    match r {
        Ok(()) => raw::SetParametersResult {
            successful: true,
            reason: String::new(),
        },
        Err(reason) => raw::SetParametersResult {
            successful: false,
            reason,
        },
    }
}

/// Answers every pending request.
pub fn serve(st: &mut ManagedNode, ps: &ParamServers) {
    while let Ok(Some((id, req))) = ps.list.receive_request() {
        let result = st.store().list(&req.prefixes, req.depth);
        let _ = ps.list.send_response(id, ListParametersResponse { result });
    }
    while let Ok(Some((id, req))) = ps.get.receive_request() {
        let values = st.store().get_many(&req.names);
        let _ = ps.get.send_response(id, GetParametersResponse { values });
    }
    while let Ok(Some((id, req))) = ps.types.receive_request() {
        let values = st.store().get_types(&req.names);
        let _ = ps
            .types
            .send_response(id, GetParameterTypesResponse { values });
    }
    while let Ok(Some((id, req))) = ps.describe.receive_request() {
        let values = st.store().describe(&req.names);
        let _ = ps
            .describe
            .send_response(id, DescribeParametersResponse { values });
    }
    while let Ok(Some((id, req))) = ps.set.receive_request() {
        let results = req
            .parameter
            .into_iter()
            .map(|p| result(raw_change(p).and_then(|c| st.apply(&[c]))))
            .collect();
        let _ = ps.set.send_response(id, SetParametersResponse { results });
    }
    while let Ok(Some((id, req))) = ps.set_atomic.receive_request() {
        let changes: Result<Vec<(String, RclValue)>, String> =
            req.parameter.into_iter().map(raw_change).collect();
        let result = result(changes.and_then(|c| st.apply(&c)));
        let _ = ps
            .set_atomic
            .send_response(id, SetParametersAtomicallyResponse { result });
    }
}
