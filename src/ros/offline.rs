//! The offline twin of the node: the same parameters, the same arrival
//! admission and the same [`Navigator`], run over a bag's PulseArrival
//! messages in bag order. The end-to-end tests compare the node's fixes with
//! this (until the shared `solve` command lands, which runs the same
//! navigator).

use std::path::Path;

use crate::arrival::Arrival;
use crate::bag::{BagError, BagReader};
use crate::engine::{run_all, FixAttempt, Navigator};
use crate::msg::{PulseArrival, RosMessage};
use crate::source::SourceId;

use super::node::build_setup;
use super::params::ParamStore;
use super::value::ParamMap;

/// The arrivals of `topic` (all PulseArrival topics when `None`) as the node
/// admits them: known sources only, sigma 0 replaced by `default_sigma_s`,
/// unusable messages skipped.
pub fn bag_arrivals(
    bag: &Path,
    topic: Option<&str>,
    frame: &crate::frame::NullFrame,
    default_sigma_s: f64,
) -> Result<Vec<Arrival>, BagError> {
    let r = BagReader::open(bag)?;
    let mut out = Vec::new();
    for m in r.messages() {
        let m = m?;
        if m.channel.schema_name != PulseArrival::TYPE_NAME
            || topic.is_some_and(|t| t != m.channel.topic)
        {
            continue;
        }
        let p: PulseArrival = m.decode()?;
        let Some(id) = frame.id_of(&p.source_id) else {
            continue;
        };
        let Ok(mut a) = p.to_arrival(SourceId(id.0)) else {
            continue;
        };
        if a.sigma_s == 0.0 {
            a.sigma_s = default_sigma_s;
        }
        if a.sigma_s.is_finite() && a.sigma_s > 0.0 {
            out.push(a);
        }
    }
    Ok(out)
}

/// Solves a bag offline with the node's parameters (a flat map as from
/// `--params-file`).
pub fn solve_bag(bag: &Path, params: &ParamMap, base: &Path) -> Result<Vec<FixAttempt>, String> {
    let store = ParamStore::new(params)?;
    let (setup, frame, _) = build_setup(store.values(), base)?;
    let arrivals =
        bag_arrivals(bag, None, &frame, setup.default_sigma_s).map_err(|e| e.to_string())?;
    let mut nav = Navigator::new(frame, setup.cfg).map_err(|e| e.to_string())?;
    let (fixes, _) = run_all(&mut nav, &arrivals, |_| {});
    Ok(fixes)
}
