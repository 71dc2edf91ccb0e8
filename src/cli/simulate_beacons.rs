//! `pulsar-nav simulate` for the beacon presets (`beacons-leo`, `lunar`,
//! `lunar-surface`, [`crate::sim::beacons::BeaconScenario`]): the options a
//! beacon run understands, and a clear refusal of those it does not.

use super::progress::bar;
use super::simulate::{write_bag, GravityArg, SimulateArgs};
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
    write_bag(a, &sim, sc.duration_s, &pb, "beacons")
}
