//! Structure-aware: arbitrary arrival sequences (sources known and not,
//! clocks forwards, backwards and repeated, pulse numbers right, off by a
//! few, wild or absent, sigmas good, zero, negative, NaN, infinite) through
//! the `Pipeline` the node and `solve` use, under either solver. It must
//! not panic, every fix it yields that is not invalid must be finite, and
//! it must stay bounded: at most one output per grid epoch of the clock
//! span seen.
#![no_main]

use arbitrary::Arbitrary;
use libfuzzer_sys::fuzz_target;
use pulsar_nav::engine::{Method, NavConfig};
use pulsar_nav::pipeline::{ArrivalIn, Output, Pipeline, PipelineConfig};
use pulsar_nav::solver::{Alignment, FixStatus};
use pulsar_nav::source::paper_quartet;
use pulsar_nav::time::{ClockTime, AS_PER_S};

/// Longest arrival sequence tried (keeps one input well under a second).
const MAX_ARRIVALS: usize = 1024;
/// Clocks are kept in [0, MAX_CLOCK_S] (1e15 s: the far-future clock of
/// issue 9, which the navigator's bounded admission quarantines; epochs
/// without data are skipped in O(1), so the span costs nothing).
const MAX_CLOCK_S: i128 = 1_000_000_000_000_000;
const FIX_INTERVAL_S: f64 = 0.5;

/// The unit of one clock step, so that one input can both jitter by
/// microseconds and leap by years.
#[derive(Arbitrary, Debug, Clone, Copy)]
enum Unit {
    Micro,
    Milli,
    Second,
    Mega,
}

impl Unit {
    fn attos(self) -> i128 {
        match self {
            Unit::Micro => 1_000_000_000_000,
            Unit::Milli => 1_000_000_000_000_000,
            Unit::Second => AS_PER_S,
            Unit::Mega => 1_000_000 * AS_PER_S,
        }
    }
}

#[derive(Arbitrary, Debug)]
enum Sigma {
    Good(u16),
    Zero,
    Negative,
    NaN,
    Inf,
}

#[derive(Arbitrary, Debug)]
enum Pulse {
    None,
    /// The right pulse number for the clock, plus a small offset.
    Near(i8),
    Wild(i64),
}

#[derive(Arbitrary, Debug)]
struct Step {
    /// 0..=3 the quartet, 4 an unknown name.
    source: u8,
    /// Clock step in `unit`s (negative: backwards).
    dt: i32,
    unit: Unit,
    pulse: Pulse,
    sigma: Sigma,
}

#[derive(Arbitrary, Debug)]
struct Input {
    octet: bool,
    steps: Vec<Step>,
}

fuzz_target!(|input: Input| {
    let sources = paper_quartet();
    let method = if input.octet {
        Method::Octet
    } else {
        Method::Window {
            width_s: 2.0,
            degree: 1,
            alignment: Alignment::Trailing,
        }
    };
    let nav = NavConfig {
        method,
        fix_interval_s: FIX_INTERVAL_S,
        ..NavConfig::default()
    };
    let Ok(mut pipe) = Pipeline::new(PipelineConfig::with_sources(nav, sources.clone())) else {
        return;
    };
    let names: Vec<String> = sources.iter().map(|s| s.name.clone()).collect();
    let max_attos = MAX_CLOCK_S * AS_PER_S;
    let mut clock: i128 = 0;
    let (mut first, mut last) = (i128::MAX, i128::MIN);
    let mut out = Vec::new();
    for s in input.steps.iter().take(MAX_ARRIVALS) {
        clock = (clock + s.dt as i128 * s.unit.attos()).clamp(0, max_attos);
        first = first.min(clock);
        last = last.max(clock);
        let k = (s.source % 5) as usize;
        let name = if k < 4 {
            names[k].as_str()
        } else {
            "J0000+0000"
        };
        let period = sources[k.min(3)].period_s();
        let pulse = match s.pulse {
            Pulse::None => None,
            Pulse::Near(d) => {
                Some((clock as f64 / AS_PER_S as f64 / period).round() as i64 + d as i64)
            }
            Pulse::Wild(p) => Some(p),
        };
        let sigma_s = match s.sigma {
            Sigma::Good(x) => 1e-9 * (1.0 + x as f64),
            Sigma::Zero => 0.0,
            Sigma::Negative => -1e-9,
            Sigma::NaN => f64::NAN,
            Sigma::Inf => f64::INFINITY,
        };
        let _ = pipe.push(
            ArrivalIn {
                source: name,
                clock: ClockTime::from_attos(clock),
                pulse,
                sigma_s,
            },
            &mut out,
        );
    }
    pipe.finish(&mut out);
    // Bounded: one output per grid epoch of the clock span seen at most
    // (memory and time beyond that are libFuzzer's -rss_limit_mb and
    // -timeout findings).
    let span_s = last.saturating_sub(first).max(0) as f64 / AS_PER_S as f64;
    let epochs = (span_s / FIX_INTERVAL_S) as usize + 2;
    assert!(
        out.len() <= epochs,
        "{} outputs for at most {epochs} epochs",
        out.len()
    );
    for o in &out {
        if let Output::Fix(f) = o {
            if matches!(f.status, FixStatus::Invalid(_)) {
                continue;
            }
            assert!(
                f.event.ct_m.to_f64().is_finite()
                    && f.event.pos_m.iter().all(|x| x.is_finite())
                    && f.covariance.iter().all(|x| x.is_finite())
                    && f.chi2.is_finite(),
                "a {} fix that is not finite: {f:?}",
                f.status.label()
            );
        }
    }
});
