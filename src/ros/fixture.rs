//! The fixture of the ROS peer tests (`pulsar-nav` example `ros_fixture`,
//! `tests/ros_e2e.rs`, `scripts/peers/ros.sh`), written into a directory:
//! * `arrivals.mcap`: a simulated low-Earth-orbit receiver, six millisecond
//!   pulsars, 100 ns noise, one pulse per source per second, on
//!   `/pulse_arrivals` (and the SourceSet on `/pulsar_nav/sources`);
//! * `arrivals.jsonl`: the same arrivals, one JSON object a line, for
//!   Python publishers;
//! * `params.yaml`: the node parameters of that frame (trailing window);
//! * `offline.json`: the offline solve of the bag with those parameters —
//!   what the node must reproduce.

use std::fmt::Write as _;
use std::path::Path;

use crate::bag::{BagWriter, Qos};
use crate::msg::*;
use crate::ros::args::load_params_file;
use crate::ros::offline::solve_bag;
use crate::sim::scenario::Scenario;
use serde_json::json;

/// Writes the fixture into `dir` (see the module docs); returns the number
/// of arrivals and of offline fixes.
pub fn write_fixture(
    dir: &Path,
    duration: f64,
) -> Result<(usize, usize), Box<dyn std::error::Error>> {
    std::fs::create_dir_all(dir)?;
    let sim = Scenario::leo().duration_s(duration).seed(7).build()?;
    let t0: u64 = 1_750_000_000_000_000_000;

    let mut yaml = String::from("/**:\n  ros__parameters:\n    sources:\n");
    let names: Vec<String> = sim
        .frame
        .sources()
        .iter()
        .map(|s| format!("{:?}", s.name))
        .collect();
    writeln!(yaml, "      names: [{}]", names.join(", "))?;
    let periods: Vec<String> = sim
        .frame
        .sources()
        .iter()
        .map(|s| format!("{:?}", s.period_s()))
        .collect();
    writeln!(yaml, "      period_s: [{}]", periods.join(", "))?;
    writeln!(yaml, "      direction_frame: [icrs]")?;
    let dirs: Vec<String> = sim
        .frame
        .sources()
        .iter()
        .flat_map(|s| {
            let n = s.nhat();
            [n.x, n.y, n.z]
        })
        .map(|x| format!("{x:?}"))
        .collect();
    writeln!(yaml, "      direction_icrs: [{}]", dirs.join(", "))?;
    yaml.push_str("    solver:\n      method: window\n      window_s: 10.0\n      degree: 2\n      alignment: trailing\n      fix_interval_s: 1.0\n    frame_id: icrs\n    child_frame_id: receiver\n");
    std::fs::write(dir.join("params.yaml"), &yaml)?;

    let bag = dir.join("arrivals.mcap");
    let mut w = BagWriter::create(&bag)?;
    let ts = w.add_topic::<SourceSet>("/pulsar_nav/sources", Qos::LATCHED)?;
    let set = SourceSet {
        header: Header {
            stamp: Time::from_nanos(t0 as i64),
            frame_id: "icrs".into(),
        },
        sources: sim
            .frame
            .sources()
            .iter()
            .map(|s| {
                let n = s.nhat();
                SourceDef {
                    name: s.name.clone(),
                    f0_hz_text: String::new(),
                    f0_hz: s.spin.f0_hz.to_f64(),
                    f1_hz_per_s: s.spin.f1_hz_per_s,
                    direction_icrs: [n.x, n.y, n.z],
                    ..Default::default()
                }
            })
            .collect(),
        ..Default::default()
    };
    w.write(&ts, t0, t0, &set)?;
    let ta = w.add_topic::<PulseArrival>("/pulse_arrivals", Qos::DEFAULT)?;
    let mut arrivals = sim.arrivals.clone();
    arrivals.sort_by_key(|a| a.clock);
    for a in &arrivals {
        let ns = t0 + (a.clock.attos() / 1_000_000_000) as u64;
        let hdr = Header {
            stamp: Time::from_nanos(ns as i64),
            frame_id: "receiver".into(),
        };
        let m = PulseArrival::from_arrival(a, &sim.frame.source(a.source).name, hdr)?;
        w.write(&ta, ns, ns, &m)?;
    }
    w.finish()?;

    let params = load_params_file(&dir.join("params.yaml"), "/pulsar_nav")?;
    let fixes = solve_bag(&bag, &params, dir)?;
    let rows: Vec<_> = fixes
        .iter()
        .filter_map(|f| f.result.as_ref().ok().map(|x| (f.epoch, x)))
        .map(|(e, f)| {
            let r = ClockReading::from_clock_time(e).unwrap_or_default();
            json!({
                "epoch_sec": r.sec, "epoch_attos": r.attos,
                "t": f.event.t_s().to_f64(),
                "x": f.event.pos_m.x, "y": f.event.pos_m.y, "z": f.event.pos_m.z,
                "vx": f.velocity_mps.x, "vy": f.velocity_mps.y, "vz": f.velocity_mps.z,
                "gdop": f.dops.gdop, "pdop": f.dops.pdop, "status": f.status.label(),
                "n_used": f.n_used(),
            })
        })
        .collect();
    std::fs::write(
        dir.join("offline.json"),
        serde_json::to_string_pretty(&json!({
            "t0_ns": t0, "arrivals": arrivals.len(), "fixes": rows,
            "sources": sim.frame.sources().iter().map(|s| s.name.clone()).collect::<Vec<_>>(),
        }))?,
    )?;
    let mut jl = String::new();
    for a in &arrivals {
        let r = ClockReading::from_clock_time(a.clock)?;
        writeln!(
            jl,
            "{}",
            json!({"source_id": sim.frame.source(a.source).name, "sec": r.sec, "attos": r.attos,
                   "has_pulse_number": a.pulse.is_some(), "pulse_number": a.pulse.unwrap_or(0),
                   "sigma_s": a.sigma_s})
        )?;
    }
    std::fs::write(dir.join("arrivals.jsonl"), jl)?;
    Ok((arrivals.len(), rows.len()))
}
