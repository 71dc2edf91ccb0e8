//! `/diagnostics` in `diagnostic_updater` style: one `DiagnosticStatus` per
//! task, named `<node>: <task>`, with key/value details and a message a
//! person can act on.
//!
//! Tasks and keys (docs/ros2.md lists them):
//! * `fix`: `status`, `gdop`, `pdop`, `tdop`, `sources_used`,
//!   `sources_total`, `residual_rms_m`, `chi2`, `dof`, `chi2_per_dof`,
//!   `clock_rate`, `sigma_x_m`/`sigma_y_m`/`sigma_z_m`, `fix_epoch_s`,
//!   `fixes_published`, `fix_errors`, `last_error`.
//! * `sources`: `live`, `stale`, `missing` (never heard), `excluded`, and per
//!   source `<name>.rate_hz`, `.accepted`, `.missing_pulses`, `.slips`,
//!   `.rejected`, `.late`, `.age_s`, and from the newest fix `.delay_us`
//!   (the gravitational delay applied, µs) and `.visibility` (`visible`,
//!   `occulted`, `missing`; `unknown` before the first fix).
//! * `input`: `arrivals_total`, `arrival_rate_hz`, and the bad-message
//!   counters `unknown_source`, `bad_value`, `time_backwards`, `duplicates`,
//!   `off_grid`, `decode_errors`, `no_frame` (totals, and `*_recent` for the
//!   last period).
//! * `frame`: `generation`, `sources`, `method`, `last_change`,
//!   `last_rejected`, `ephemeris_error`. While the ephemeris cannot answer
//!   (an instant outside the loaded kernels' span, a body they lack) the
//!   task is at ERROR with the span named, and no fix is published.
//! * `clock`: `clock_steps` (receiver clock steps resolved so far),
//!   `last_step_s`, `last_step_at_s` (the newest one: its size and the
//!   first clock reading after it; empty before any). WARN while the step is
//!   recent (the newest fix's window holds it, or no fix came since), OK
//!   after, the count kept.
//! * `filter` (only with `solver.method: filter`): `start` (how the filter
//!   started, or that it waits for its first window fix), `measurements`,
//!   `used`, `rejected` (by the NIS gate), `kept_out` (arrivals of sources
//!   excluded by the hysteresis), `excluded_sources`, `resets` (after
//!   divergence), `unnumbered`, `before_initial`, `rejected_recent` and
//!   `resets_recent` (the last period), `last_nis`,
//!   `since_last_measurement_s` (receiver clock, from the newest
//!   measurement to the newest fix), `sigma_3d_m` (the newest fix's) and
//!   `sigma_warn_m`. ERROR while a divergence reset is recent (the last
//!   period), WARN while a rejection is recent, a source is kept out or
//!   the 3-D sigma exceeds `filter.sigma_warn_m`, else OK; the counts are
//!   kept.

use crate::engine::SourceStats;
use crate::filter::{FilterStats, StartState};
use crate::frame::NullFrame;
use crate::msg::{DiagnosticStatus, KeyValue};
use crate::solver::{Fix, FixStatus};
use crate::time::ClockTime;

/// RMS of the post-fit residuals of the sources used, m.
fn residual_rms_m(fix: &Fix) -> f64 {
    let used: Vec<f64> = fix
        .sources
        .iter()
        .filter(|s| s.used)
        .map(|s| s.postfit_m)
        .collect();
    if used.is_empty() {
        return f64::NAN;
    }
    (used.iter().map(|r| r * r).sum::<f64>() / used.len() as f64).sqrt()
}

const OK: u8 = DiagnosticStatus::LEVEL_OK;
const WARN: u8 = DiagnosticStatus::LEVEL_WARN;
const ERROR: u8 = DiagnosticStatus::LEVEL_ERROR;
const STALE: u8 = DiagnosticStatus::LEVEL_STALE;

/// The bad-message counters are the pipeline's admission counters.
pub use crate::pipeline::Counters as InputCounters;

/// Everything a diagnostics publication reports.
pub struct DiagInput<'a> {
    /// Node name (status names are `<node>: <task>`).
    pub node_name: &'a str,
    /// `hardware_id`.
    pub hardware_id: &'a str,
    /// The arrivals topic (for messages).
    pub input_topic: &'a str,
    /// The frame in force.
    pub frame: &'a NullFrame,
    /// Per-source counters, frame order.
    pub stats: &'a [SourceStats],
    /// Per-source arrival rates over the last period, Hz (wall clock).
    pub rates_hz: &'a [f64],
    /// Sources named in `sources.names` but excluded.
    pub excluded: &'a [String],
    /// Seconds after which a silent source is stale.
    pub stale_after_s: f64,
    /// The newest fix.
    pub last_fix: Option<&'a Fix>,
    /// Why the newest attempt failed, if it did.
    pub last_error: Option<&'a str>,
    /// Fixes published.
    pub fixes_published: u64,
    /// Attempts without a fix.
    pub fix_errors: u64,
    /// Wall seconds since the last arrival (None: none yet).
    pub since_arrival_s: Option<f64>,
    /// Wall seconds since the last fix attempt (None: none yet).
    pub since_attempt_s: Option<f64>,
    /// Arrivals received.
    pub arrivals_total: u64,
    /// Bad-message totals.
    pub counters: InputCounters,
    /// Bad messages in the last period.
    pub recent: InputCounters,
    /// Frame generation (bumps at every accepted parameter change).
    pub generation: u64,
    /// Solver method label.
    pub method: &'a str,
    /// The last accepted change, described.
    pub last_change: &'a str,
    /// The last rejected change with its reason.
    pub last_rejected: &'a str,
    /// Why the ephemeris could not answer at the newest attempt (cleared by
    /// the next fix).
    pub ephemeris_error: Option<&'a str>,
    /// Receiver clock steps resolved so far, and the newest (first reading
    /// after it, step s): the navigator's `clock_steps()`.
    pub clock_steps: (Option<(ClockTime, f64)>, u64),
    /// The filter's counters, with `solver.method: filter`.
    pub filter: Option<FilterDiag>,
}

/// What the `filter` task reports.
#[derive(Clone, Debug, PartialEq)]
pub struct FilterDiag {
    /// The filter's counters now.
    pub stats: FilterStats,
    /// Measurements rejected by the NIS gate in the last period.
    pub rejected_recent: u64,
    /// Divergence resets in the last period.
    pub resets_recent: u64,
    /// `filter.sigma_warn_m`.
    pub sigma_warn_m: f64,
}

fn kv(k: impl Into<String>, v: impl ToString) -> KeyValue {
    KeyValue {
        key: k.into(),
        value: v.to_string(),
    }
}

fn g(x: f64) -> String {
    format!("{x:.6e}")
}

/// The statuses of one publication.
pub fn statuses(d: &DiagInput) -> Vec<DiagnosticStatus> {
    let mut v = vec![
        fix_status(d),
        sources_status(d),
        input_status(d),
        frame_status(d),
        clock_status(d),
    ];
    if let Some(f) = &d.filter {
        v.push(filter_status(d, f));
    }
    v
}

/// `filter`: the estimator's counters and health (see the module docs).
fn filter_status(d: &DiagInput, f: &FilterDiag) -> DiagnosticStatus {
    let e = &f.stats.ekf;
    let excluded: Vec<&str> = f
        .stats
        .kept_out
        .iter()
        .enumerate()
        .filter(|(_, k)| **k)
        .filter_map(|(i, _)| d.frame.sources().get(i).map(|s| s.name.as_str()))
        .collect();
    let fix = d
        .last_fix
        .filter(|x| x.method == crate::solver::SolverKind::Filter);
    let sigma = fix.map(|x| x.position_sigma().norm());
    let since = match (fix, f.stats.last_measurement) {
        (Some(x), Some(m)) => Some((x.epoch - m).seconds_f64()),
        _ => None,
    };
    let values = vec![
        kv("start", f.stats.start.describe()),
        kv("measurements", e.measurements),
        kv("used", e.applied),
        kv("rejected", e.rejected),
        kv("rejected_recent", f.rejected_recent),
        kv("kept_out", e.kept_out),
        kv("excluded_sources", excluded.join(",")),
        kv("resets", e.resets),
        kv("resets_recent", f.resets_recent),
        kv("unnumbered", f.stats.unnumbered),
        kv("before_initial", f.stats.before_initial),
        kv("last_nis", f.stats.last_nis.map_or(String::new(), g)),
        kv(
            "since_last_measurement_s",
            since.map_or("never".into(), |s| format!("{s:.3}")),
        ),
        kv("sigma_3d_m", sigma.map_or(String::new(), g)),
        kv("sigma_warn_m", g(f.sigma_warn_m)),
    ];
    let counts = format!(
        "{} of {} measurements used, {} rejected by the NIS gate, {} resets",
        e.applied, e.measurements, e.rejected, e.resets
    );
    let (level, msg) = if f.resets_recent > 0 {
        (
            ERROR,
            format!(
                "the filter diverged: {} reset(s) in the last period (the state went back to the first failed arrival, its covariance widened); {counts}",
                f.resets_recent
            ),
        )
    } else if let StartState::WaitingForWindowFix { .. } = f.stats.start {
        (OK, format!("no state yet: {}", f.stats.start.describe()))
    } else {
        let mut why = Vec::new();
        if f.rejected_recent > 0 {
            why.push(format!(
                "{} arrival(s) rejected by the NIS gate in the last period",
                f.rejected_recent
            ));
        }
        if !excluded.is_empty() {
            why.push(format!(
                "kept out by the NIS hysteresis: [{}]",
                excluded.join(", ")
            ));
        }
        if let Some(s) = sigma.filter(|s| *s > f.sigma_warn_m) {
            why.push(format!(
                "3-D sigma {s:.1} m exceeds filter.sigma_warn_m {:.1} m",
                f.sigma_warn_m
            ));
        }
        if why.is_empty() {
            (OK, format!("filter healthy: {counts}"))
        } else {
            (WARN, format!("{}; {counts}", why.join("; ")))
        }
    };
    status(d, "filter", level, msg, values)
}

/// `clock`: the steps resolved so far and the newest one, always; WARN
/// while that one is recent (the newest fix's window holds it, or no fix
/// came after it), then OK with the count kept (a transient fault, as
/// `diagnostic_updater` reports one).
fn clock_status(d: &DiagInput) -> DiagnosticStatus {
    let (last, n) = d.clock_steps;
    let (by, at) = last.map_or((String::new(), String::new()), |(at, by_s)| {
        (g(by_s), g(at.seconds_f64()))
    });
    let values = vec![
        kv("clock_steps", n),
        kv("last_step_s", by),
        kv("last_step_at_s", at),
    ];
    let Some((at, by_s)) = last else {
        return status(d, "clock", OK, "no clock step".to_string(), values);
    };
    let in_window = d.last_fix.and_then(|f| f.status.clock_step());
    let recent = in_window.is_some() || d.last_fix.is_none_or(|f| f.epoch < at);
    let (at, by_s) = in_window.unwrap_or((at, by_s));
    let (level, msg) = if recent {
        (
            WARN,
            format!(
                "receiver clock stepped by {by_s:+.9} s near clock {:.6} s; every source re-anchored from the step ({n} so far)",
                at.seconds_f64()
            ),
        )
    } else {
        (
            OK,
            format!(
                "no clock step in the newest fix's window; {n} so far, the last {by_s:+.9} s near clock {:.6} s",
                at.seconds_f64()
            ),
        )
    };
    status(d, "clock", level, msg, values)
}

/// The statuses while no null frame is known (no `sources.*` parameters
/// and no SourceSet received yet): one `frame` task at ERROR saying what to
/// do, and the `input` counters.
pub fn waiting_for_frame(
    node_name: &str,
    hardware_id: &str,
    source_set_topic: &str,
    held: usize,
    arrivals_total: u64,
    counters: &InputCounters,
) -> Vec<DiagnosticStatus> {
    let kv = |k: &str, v: String| KeyValue {
        key: k.to_string(),
        value: v,
    };
    let mut values = vec![
        kv("arrivals_total", arrivals_total.to_string()),
        kv("held_back", held.to_string()),
    ];
    for (k, n) in counters.pairs() {
        values.push(kv(k, n.to_string()));
    }
    vec![DiagnosticStatus {
        level: ERROR,
        name: format!("{node_name}: frame"),
        message: format!(
            "no null frame: waiting for a SourceSet on {source_set_topic} (or give the sources.* parameters); {held} arrivals held back"
        ),
        hardware_id: hardware_id.to_string(),
        values,
    }]
}

fn status(
    d: &DiagInput,
    task: &str,
    level: u8,
    message: String,
    values: Vec<KeyValue>,
) -> DiagnosticStatus {
    DiagnosticStatus {
        level,
        name: format!("{}: {task}", d.node_name),
        message,
        hardware_id: d.hardware_id.to_string(),
        values,
    }
}

fn fix_status(d: &DiagInput) -> DiagnosticStatus {
    let mut v = Vec::new();
    let (mut level, mut msg) = match (d.since_arrival_s, d.last_fix) {
        (None, _) => (
            STALE,
            format!("waiting for pulse arrivals on {}: is the receiver publishing, and the topic remapped right?", d.input_topic),
        ),
        (Some(age), _) if age > 5.0 => (
            STALE,
            format!("no pulse arrivals for {age:.0} s on {}: check the receiver", d.input_topic),
        ),
        (Some(_), None) => match d.last_error {
            Some(e) => (ERROR, format!("no fix yet: {e}")),
            None => (OK, "collecting the first window of pulses".to_string()),
        },
        (Some(_), Some(f)) => match &f.status {
            FixStatus::Ok => (
                OK,
                format!("fix OK from {} sources, GDOP {:.3}", f.n_used(), f.dops.gdop),
            ),
            FixStatus::Degraded(_) => (
                WARN,
                format!("fix degraded: {}", f.status_reason(d.frame)),
            ),
            FixStatus::Invalid(_) => (
                ERROR,
                format!("fix invalid: {}", f.status_reason(d.frame)),
            ),
        },
    };
    if let (Some(e), Some(_)) = (d.last_error, d.last_fix) {
        if level < ERROR {
            level = ERROR;
            msg = format!("latest fix attempt failed: {e}");
        }
    }
    if let Some(f) = d.last_fix {
        let s = f.position_sigma();
        v.extend([
            kv("status", f.status.label()),
            kv("status_reason", f.status_reason(d.frame)),
            kv("gdop", g(f.dops.gdop)),
            kv("pdop", g(f.dops.pdop)),
            kv("tdop", g(f.dops.tdop)),
            kv("sources_used", f.n_used()),
            kv("sources_total", f.sources.len()),
            kv("residual_rms_m", g(residual_rms_m(f))),
            kv("chi2", g(f.chi2)),
            kv("dof", f.dof),
            kv(
                "chi2_per_dof",
                g(if f.dof > 0 {
                    f.chi2 / f.dof as f64
                } else {
                    f64::NAN
                }),
            ),
            kv("clock_rate", g(f.clock_rate)),
            kv("sigma_x_m", g(s.x)),
            kv("sigma_y_m", g(s.y)),
            kv("sigma_z_m", g(s.z)),
            kv("fix_epoch_s", format!("{:.9}", f.epoch.seconds_f64())),
        ]);
    }
    v.extend([
        kv("fixes_published", d.fixes_published),
        kv("fix_errors", d.fix_errors),
        kv("last_error", d.last_error.unwrap_or("")),
        kv(
            "since_last_attempt_s",
            d.since_attempt_s
                .map_or("never".into(), |s| format!("{s:.1}")),
        ),
    ]);
    status(d, "fix", level, msg, v)
}

fn source_age(newest_any: Option<ClockTime>, st: &SourceStats) -> Option<f64> {
    Some((newest_any? - st.newest?).seconds_f64())
}

fn sources_status(d: &DiagInput) -> DiagnosticStatus {
    let newest_any = d.stats.iter().filter_map(|s| s.newest).max();
    let mut live = Vec::new();
    let mut stale = Vec::new();
    let mut missing = Vec::new();
    let mut v = Vec::new();
    let mut slips = 0;
    for (i, src) in d.frame.sources().iter().enumerate() {
        let st = &d.stats[i];
        let age = source_age(newest_any, st);
        match age {
            None => missing.push(src.name.clone()),
            Some(a) if a > d.stale_after_s => stale.push(src.name.clone()),
            Some(_) => live.push(src.name.clone()),
        }
        slips += st.slips;
        let n = &src.name;
        v.extend([
            kv(
                format!("{n}.rate_hz"),
                format!("{:.3}", d.rates_hz.get(i).copied().unwrap_or(0.0)),
            ),
            kv(format!("{n}.accepted"), st.accepted),
            kv(format!("{n}.missing_pulses"), st.missing),
            kv(format!("{n}.slips"), st.slips),
            kv(format!("{n}.rejected"), st.rejected),
            kv(format!("{n}.late"), st.late),
            kv(
                format!("{n}.age_s"),
                age.map_or("never".into(), |a| format!("{a:.3}")),
            ),
            kv(
                format!("{n}.delay_us"),
                d.last_fix
                    .and_then(|f| f.sources.get(i))
                    .map_or("unknown".into(), |r| format!("{:.6}", r.delay_s * 1e6)),
            ),
            kv(
                format!("{n}.visibility"),
                d.last_fix
                    .and_then(|f| f.sources.get(i))
                    .map_or(
                        "unknown",
                        |r| match crate::msg::SourceResidual::visibility_of(&r.note) {
                            crate::msg::SourceResidual::OCCULTED => "occulted",
                            crate::msg::SourceResidual::MISSING => "missing",
                            _ => "visible",
                        },
                    ),
            ),
        ]);
    }
    let mut head = vec![
        kv("live", live.join(",")),
        kv("stale", stale.join(",")),
        kv("missing", missing.join(",")),
        kv("excluded", d.excluded.join(",")),
        kv("cycle_slips", slips),
    ];
    head.append(&mut v);
    let n = d.frame.len();
    let (level, msg) = if d.since_arrival_s.is_none() {
        (STALE, "no arrivals yet".to_string())
    } else if live.len() < crate::frame::MIN_SOURCES {
        (
            ERROR,
            format!(
                "only {} of {n} sources live (stale: [{}], never heard: [{}]); a fix needs four: check the receiver tracks them, or drop them with sources.exclude",
                live.len(),
                stale.join(", "),
                missing.join(", ")
            ),
        )
    } else if !stale.is_empty() || !missing.is_empty() {
        (
            WARN,
            format!(
                "{} of {n} sources live; stale: [{}], never heard: [{}]",
                live.len(),
                stale.join(", "),
                missing.join(", ")
            ),
        )
    } else if slips > 0 {
        (
            OK,
            format!("all {n} sources live ({slips} cycle slips so far, re-anchored)"),
        )
    } else {
        (OK, format!("all {n} sources live"))
    };
    status(d, "sources", level, msg, head)
}

fn input_status(d: &DiagInput) -> DiagnosticStatus {
    let rate: f64 = d.rates_hz.iter().sum();
    let mut v = vec![
        kv("arrivals_total", d.arrivals_total),
        kv("arrival_rate_hz", format!("{rate:.3}")),
    ];
    for (k, n) in d.counters.pairs() {
        v.push(kv(k, n));
    }
    for (k, n) in d.recent.pairs() {
        v.push(kv(format!("{k}_recent"), n));
    }
    let (level, msg) = if d.recent.total() == 0 {
        (
            OK,
            format!(
                "{} arrivals, {} bad messages in total",
                d.arrivals_total,
                d.counters.total()
            ),
        )
    } else {
        let parts: Vec<String> = d
            .recent
            .pairs()
            .iter()
            .filter(|(_, n)| *n > 0)
            .map(|(k, n)| format!("{n} {k}"))
            .collect();
        (
            WARN,
            format!(
                "bad messages ignored in the last period: {}; check source_id against sources.names and the receiver clock",
                parts.join(", ")
            ),
        )
    };
    status(d, "input", level, msg, v)
}

fn frame_status(d: &DiagInput) -> DiagnosticStatus {
    let names: Vec<&str> = d.frame.sources().iter().map(|s| s.name.as_str()).collect();
    let v = vec![
        kv("generation", d.generation),
        kv("sources", names.join(",")),
        kv("method", d.method),
        kv("last_change", d.last_change),
        kv("last_rejected", d.last_rejected),
        kv("ephemeris_error", d.ephemeris_error.unwrap_or("")),
    ];
    if let Some(e) = d.ephemeris_error {
        let msg = format!("ephemeris: {e}; no fix is published until it can answer");
        return status(d, "frame", ERROR, msg, v);
    }
    let msg = if d.last_change.is_empty() {
        format!(
            "frame of {} sources (generation {})",
            names.len(),
            d.generation
        )
    } else {
        format!("generation {}: {}", d.generation, d.last_change)
    };
    status(d, "frame", OK, msg, v)
}
