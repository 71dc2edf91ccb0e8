//! `pulsar-nav simulate` for the beacon presets (`beacons-leo`, `lunar`,
//! `lunar-surface`, [`crate::sim::beacons::BeaconScenario`]): the options a
//! beacon run understands, and a clear refusal of those it does not.

use super::progress::{bar, updater};
use super::simulate::{GravityArg, SimulateArgs};
use crate::offline::simulate::{default_truth_interval_s, write_simulation, SimBagOptions};
use crate::sim::beacons::{BeaconScenario, DEFAULT_BEACON_PERIOD_S};
use crate::sim::FaultConfig;

/// Simulates `sc` with the options of `a` and writes the bag.
pub fn run_beacons(
    a: &SimulateArgs,
    mut sc: BeaconScenario,
) -> Result<(), Box<dyn std::error::Error>> {
    let refuse = |what: &str| -> Result<(), Box<dyn std::error::Error>> {
        Err(format!(
            "--scenario {}: {what} is not available for beacon presets (their delays are the beacons' own, src/sim/beacons.rs); drop it",
            sc.name
        )
        .into())
    };
    if a.gravity != GravityArg::None {
        refuse("--gravity")?;
    }
    if a.params.is_some() {
        refuse("--params")?;
    }
    if a.elevation_mask_deg.is_some() || a.sun_avoidance_deg.is_some() {
        refuse("--elevation-mask-deg / --sun-avoidance-deg")?;
    }
    if let Some(d) = a.duration_s {
        sc.duration_s = d;
    }
    if let Some(n) = a.noise_s {
        sc.noise_s = n;
    }
    if a.every_pulse {
        sc.interval_s = DEFAULT_BEACON_PERIOD_S;
    }
    if let Some(s) = a.sample_s {
        sc.interval_s = s;
    }
    sc.faults = FaultConfig {
        dropout_prob: a.dropout,
        outlier_prob: a.outlier_prob,
        outlier_s: a.outlier_s,
        spurious_rate_hz: a.spurious_hz,
    };
    sc.seed = a.seed;
    let pb = bar("simulating");
    pb.tick();
    let sim = sc.build()?;
    pb.set_message("writing the bag");
    let opts = SimBagOptions {
        truth_interval_s: a
            .truth_interval_s
            .unwrap_or_else(|| default_truth_interval_s(sc.duration_s)),
        pulse_numbers: !a.no_pulse_numbers,
        ..SimBagOptions::default()
    };
    let s = write_simulation(&sim, &a.output, &opts, &mut updater(&pb))?;
    pb.finish_and_clear();
    println!(
        "wrote {}: {} arrivals of {} beacons, {} messages, {:.1} s of clock",
        a.output.display(),
        sim.arrivals.len(),
        sim.frame.len(),
        s.message_count,
        (s.end_ns - s.start_ns) as f64 * 1e-9
    );
    Ok(())
}
