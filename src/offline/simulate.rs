//! A [`Simulation`] → an arrivals bag: the `SourceSet` once (latched) on
//! [`TOPIC_SOURCE_SET`], every arrival as a `PulseArrival` on
//! [`TOPIC_ARRIVALS`], and the true world-line as `Truth` on [`TOPIC_TRUTH`]
//! at the first arrival's clock reading and at every multiple of
//! `truth_interval_s` of receiver clock after it, up to the last arrival.
//!
//! Everything is written in log-time order (log time = the clock reading in
//! ns, [`crate::msg::convert`]); arrivals are ordered by their clock reading
//! (stable, so ties keep the simulator's order). The bytes depend only on
//! the simulation and the options ([`WriterOptions::deterministic`]).

use std::path::Path;

use super::output::PartialFile;
use super::{OfflineError, Progress, TOPIC_ARRIVALS, TOPIC_SOURCE_SET, TOPIC_TRUTH};
use crate::arrival::Arrival;
use crate::bag::{BagSummary, BagWriter, Qos, WriterOptions};
use crate::frame::NullFrame;
use crate::gravity::Propagation;
use crate::msg::convert::{header_at, ros_time_ns, source_set, truth_msg, SourceSetInfo};
use crate::msg::{PulseArrival, SourceSet, Truth};
use crate::sim::stream::StreamedRun;
use crate::sim::{SimError, Simulation};
use crate::time::{ClockDuration, ClockTime};
use crate::timescale::{Tdb, TimeScale};

/// How a simulation is written.
#[derive(Clone, Debug, PartialEq)]
pub struct SimBagOptions {
    /// Spacing of the truth samples, s of receiver clock (default 0.1 s:
    /// every fix grid of a multiple of 0.1 s has its truth exactly).
    pub truth_interval_s: f64,
    /// Keep the simulator's pulse numbers (false: every arrival says
    /// "unknown", and the tracker counts).
    pub pulse_numbers: bool,
    /// `header.frame_id` of the source set and the truth.
    pub frame_id: String,
    /// `header.frame_id` of the arrivals (the receiver).
    pub receiver_frame_id: String,
}

impl Default for SimBagOptions {
    fn default() -> Self {
        SimBagOptions {
            truth_interval_s: 0.1,
            pulse_numbers: true,
            frame_id: "icrs".into(),
            receiver_frame_id: "receiver".into(),
        }
    }
}

/// The truth spacing `simulate` uses unless told: the smallest of 0.1, 0.2,
/// 0.5, 1, 2, 5 and 10 s that keeps a run of `duration_s` to at most 100 000
/// samples (fix grids on multiples of these get their truth exactly; others
/// are interpolated, [`super::fixes::TruthTable::at`]).
pub fn default_truth_interval_s(duration_s: f64) -> f64 {
    [0.1, 0.2, 0.5, 1.0, 2.0, 5.0]
        .into_iter()
        .find(|i| duration_s / i <= 100_000.0)
        .unwrap_or(10.0)
}

/// Writes `sim` to the bag `out` (via `out.partial`).
pub fn write_simulation(
    sim: &Simulation,
    out: &Path,
    opts: &SimBagOptions,
    progress: Progress,
) -> Result<BagSummary, OfflineError> {
    let mut order: Vec<usize> = (0..sim.arrivals.len()).collect();
    order.sort_by_key(|&i| sim.arrivals[i].clock);
    let parts = RunParts {
        frame: &sim.frame,
        truth: &sim.truth,
        gravity: &sim.gravity,
    };
    let total = order.len() as u64;
    let arrivals = order.into_iter().map(|i| Ok(sim.arrivals[i]));
    write_arrivals(&parts, arrivals, total, out, opts, progress)
}

/// Writes a streamed run to the bag `out` as it is simulated: the same
/// bytes [`write_simulation`] writes for the same scenario, in bounded
/// memory whatever the run's length.
pub fn write_streamed(
    run: &mut StreamedRun,
    out: &Path,
    opts: &SimBagOptions,
    progress: Progress,
) -> Result<(BagSummary, u64), OfflineError> {
    let (frame, truth, gravity) = (run.frame.clone(), run.truth.clone(), run.gravity.clone());
    let parts = RunParts {
        frame: &frame,
        truth: &truth,
        gravity: &gravity,
    };
    let total = run.estimated;
    let mut count = 0u64;
    let arrivals = std::iter::from_fn(|| run.next_arrival()).inspect(|a| {
        if a.is_ok() {
            count += 1;
        }
    });
    let summary = write_arrivals(&parts, arrivals, total, out, opts, progress)?;
    Ok((summary, count))
}

/// What the bag needs of a run besides its arrivals.
struct RunParts<'a> {
    frame: &'a NullFrame,
    truth: &'a crate::sim::truth::Truth,
    gravity: &'a Propagation,
}

/// Writes arrivals that come in (clock reading, simulator) order; `total`
/// (exact or an upper estimate) is for progress only.
fn write_arrivals(
    run: &RunParts,
    arrivals: impl Iterator<Item = Result<Arrival, SimError>>,
    total: u64,
    out: &Path,
    opts: &SimBagOptions,
    progress: Progress,
) -> Result<BagSummary, OfflineError> {
    if !(opts.truth_interval_s.is_finite() && opts.truth_interval_s >= 1e-3) {
        return Err(OfflineError::Input(format!(
            "truth interval {} s must be at least 0.001 s",
            opts.truth_interval_s
        )));
    }
    let mut arrivals = arrivals.peekable();
    let start = match arrivals.peek() {
        None => {
            return Err(OfflineError::Input(
                "the simulation produced no arrivals; lengthen the run".into(),
            ))
        }
        Some(Err(_)) => {
            return Err(arrivals.next().and_then(Result::err).map_or_else(
                || OfflineError::Input("the simulation failed".into()),
                OfflineError::Sim,
            ))
        }
        Some(Ok(a)) => a.clock,
    };

    let part = PartialFile::new(out)?;
    let wopts = WriterOptions {
        recorded_name: Some(part.target_name()),
        ..WriterOptions::deterministic()
    };
    let mut w = BagWriter::create_with(part.path(), wopts)?;
    let ts = w.add_topic::<SourceSet>(TOPIC_SOURCE_SET, Qos::LATCHED)?;
    let ta = w.add_topic::<PulseArrival>(TOPIC_ARRIVALS, Qos::DEFAULT)?;
    let tt = w.add_topic::<Truth>(TOPIC_TRUTH, Qos::DEFAULT)?;

    let set = source_set(run.frame, &set_info(run), start, &opts.frame_id);
    let t0 = ros_time_ns(start);
    w.write(&ts, t0, t0, &set)?;

    let step = ClockDuration::from_seconds_f64(opts.truth_interval_s)
        .map_err(|e| OfflineError::Input(format!("truth interval: {e}")))?;
    // The truth at the first reception too: relative fixes (no pulse
    // numbers) have their origin there.
    write_truth(&mut w, &tt, run.truth, start, &opts.frame_id)?;
    let k0 = start.attos().div_euclid(step.attos()) + 1;
    let mut next = ClockTime::from_attos(k0 * step.attos());
    let mut n = 0u64;
    for a in arrivals {
        let mut a = a?;
        // Truth samples up to this arrival (so none after the last one).
        while next <= a.clock {
            write_truth(&mut w, &tt, run.truth, next, &opts.frame_id)?;
            next += step;
        }
        if !opts.pulse_numbers {
            a.pulse = None;
        }
        let name = &run.frame.sources()[a.source.0].name;
        let m = PulseArrival::from_arrival(&a, name, header_at(a.clock, &opts.receiver_frame_id))?;
        let lt = ros_time_ns(a.clock);
        w.write(&ta, lt, lt, &m)?;
        if n.is_multiple_of(8192) {
            progress(n, total.max(n));
        }
        n += 1;
    }
    progress(n, n);
    let summary = w.finish()?;
    part.commit()?;
    Ok(summary)
}

/// What the `SourceSet` says of a simulation: with a gravitational delay,
/// or with a receiver about a body of the ephemeris (its world-line has a
/// central body, e.g. `xnav-iss`: a filter needs the date to place the
/// Earth), the model, coordinate time 0 (TDB MJD) and the clock's scale
/// (TDB: the simulator's coordinate time is TDB, and its clock reads the
/// receiver's proper time from it); other flat simulations have no date.
fn set_info(sim: &RunParts) -> SourceSetInfo {
    let g = sim.gravity;
    let about_a_body = sim
        .truth
        .worldline()
        .central_body(crate::dd::Dd::ZERO)
        .is_some();
    // Beacons need the date too: their world-lines are tied to the
    // ephemeris (their own delays are in their context, not in the model).
    let beacon_origin = sim
        .frame
        .sources()
        .iter()
        .find_map(|s| s.as_beacon())
        .map(|b| b.context.time_origin);
    match g
        .tdb_at(crate::dd::Dd::ZERO)
        .filter(|_| !g.is_flat() || about_a_body)
        .or(beacon_origin)
    {
        None => SourceSetInfo::default(),
        Some(origin) => SourceSetInfo {
            clock_timescale: Some(TimeScale::Tdb),
            time_origin_mjd: mjd_text(origin),
            time_scale: "TDB".into(),
            propagation_model: g.model(),
            ..SourceSetInfo::default()
        },
    }
}

/// A TDB instant as MJD text: exact for whole seconds (`60800`,
/// `60800.5`), else to 1e-12 day.
fn mjd_text(t: Tdb) -> String {
    crate::msg::beacon_def::tdb_mjd_text(t)
}

fn write_truth(
    w: &mut BagWriter,
    tt: &crate::bag::Topic<Truth>,
    truth: &crate::sim::truth::Truth,
    at: ClockTime,
    frame_id: &str,
) -> Result<(), OfflineError> {
    // Outside the simulated span (the clock's first and last moments) there
    // is no truth; skip such samples.
    let Ok(s) = truth.at_clock(at) else {
        return Ok(());
    };
    let m = truth_msg(at, &s.event, &s.vel_m_s, frame_id)?;
    let lt = ros_time_ns(at);
    w.write(tt, lt, lt, &m)?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_truth_spacing_keeps_runs_to_100k_samples() {
        assert_eq!(default_truth_interval_s(30.0), 0.1);
        assert_eq!(default_truth_interval_s(10_000.0), 0.1);
        assert_eq!(default_truth_interval_s(86_400.0), 1.0);
        assert_eq!(default_truth_interval_s(3.0 * 86_400.0), 5.0);
        assert_eq!(default_truth_interval_s(400.0 * 86_400.0), 10.0);
    }

    #[test]
    fn mjd_text_is_exact_for_whole_seconds() {
        use crate::dd::Dd;
        assert_eq!(mjd_text(Tdb::from_mjd(60800, Dd::ZERO)), "60800");
        assert_eq!(
            mjd_text(Tdb::from_mjd(60800, Dd::from_f64(43_200.0))),
            "60800.5"
        );
        let t = Tdb::from_mjd_text(&mjd_text(Tdb::from_mjd(60800, Dd::from_f64(6.0)))).unwrap();
        let back = (t.seconds_since_j2000()
            - Tdb::from_mjd(60800, Dd::from_f64(6.0)).seconds_since_j2000())
        .to_f64();
        assert!(back.abs() < 1e-6, "{back}");
    }
}
