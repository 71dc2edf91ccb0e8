//! The fixture of the ROS peer tests (`scripts/peers/ros.sh`), cut from a
//! committed bag (`bags/leo_dropouts.mcap` by default: six pulsars, so one
//! can be dropped mid-stream) and written into a directory:
//!
//! * `arrivals.mcap`: the bag's SourceSet and its PulseArrivals of the first
//!   DURATION_S seconds of receiver clock (same messages, same log times);
//! * `arrivals.jsonl`: those arrivals, one JSON object a line, for the
//!   Python publishers (rclpy, Cyclone DDS);
//! * `params.yaml`: node parameters whose `sources.*` are the bag's
//!   SourceSet (F0 as its decimal text, ICRS directions), trailing window;
//! * `offline.json`: the NavFix messages of the offline `solve`
//!   ([`pulsar_nav::offline::solve::solve_bag`]) of `arrivals.mcap` with
//!   `params.yaml` — what the node must reproduce;
//! * `params_relative.yaml`, `offline_relative.json`: the same with
//!   `solver.origin: first_reception` (fixes relative to the first
//!   reception, published under `relative_frame_id`).
//!
//! Usage: cargo run --release --example ros_fixture -- DIR [DURATION_S] [BAG]

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use pulsar_nav::bag::{BagReader, BagWriter, KnownMessage, Qos};
use pulsar_nav::msg::{NavFix, PulseArrival, RosMessage, SourceSet};
use pulsar_nav::offline::solve::{solve_bag, SolveOptions};
use pulsar_nav::params::{load_params_file, nav_setup, NODE_NAME};
use serde_json::json;

/// The offline `solve` of `cut` with the parameter file `params` (in
/// `dir`): its valid NavFix messages as JSON rows.
fn offline(
    dir: &Path,
    cut: &Path,
    params: &str,
    out: &str,
) -> Result<Vec<serde_json::Value>, Box<dyn std::error::Error>> {
    let setup = nav_setup(&load_params_file(dir.join(params), NODE_NAME)?)?;
    let out = dir.join(out);
    let opts = SolveOptions {
        setup,
        skip_unknown: false,
    };
    solve_bag(cut, &out, &opts, &mut |_, _| {})?;
    let mut rows = Vec::new();
    for m in BagReader::open(&out)?.messages() {
        let m = m?;
        if m.channel.schema_name != NavFix::TYPE_NAME {
            continue;
        }
        let f: NavFix = m.decode()?;
        if f.status == NavFix::INVALID {
            continue;
        }
        rows.push(json!({
            "epoch_sec": f.epoch.sec, "epoch_attos": f.epoch.attos,
            "t": f.t.seconds_dd().to_f64(),
            "x": f.x, "y": f.y, "z": f.z, "vx": f.vx, "vy": f.vy, "vz": f.vz,
            "gdop": f.gdop, "pdop": f.pdop, "status": f.status,
            "n_used": f.sources.iter().filter(|s| s.used).count(),
            "origin": f.origin, "frame_id": f.header.frame_id,
        }));
    }
    Ok(rows)
}

fn list<T>(v: &[T], f: impl Fn(&T) -> String) -> String {
    v.iter().map(f).collect::<Vec<_>>().join(", ")
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let dir = PathBuf::from(
        args.next()
            .ok_or("usage: ros_fixture DIR [DURATION_S] [BAG]")?,
    );
    let duration: f64 = args.next().map(|s| s.parse()).transpose()?.unwrap_or(60.0);
    let bag = args
        .next()
        .map(PathBuf::from)
        .unwrap_or_else(|| Path::new(env!("CARGO_MANIFEST_DIR")).join("bags/leo_dropouts.mcap"));
    std::fs::create_dir_all(&dir)?;

    // The bag's source set and its arrivals up to DURATION_S.
    let r = BagReader::open(&bag)?;
    let mut set: Option<(u64, SourceSet)> = None;
    let mut arrivals: Vec<(u64, PulseArrival)> = Vec::new();
    for m in r.messages() {
        let m = m?;
        match m.decode_known()? {
            KnownMessage::SourceSet(s) if set.is_none() => set = Some((m.log_time_ns, s)),
            KnownMessage::PulseArrival(p)
                if p.clock.sec as f64 + (p.clock.attos as f64) * 1e-18 < duration =>
            {
                arrivals.push((m.log_time_ns, p))
            }
            _ => {}
        }
    }
    let (set_ns, set) = set.ok_or("the bag has no SourceSet")?;

    let cut = dir.join("arrivals.mcap");
    let mut w = BagWriter::create(&cut)?;
    let ts = w.add_topic::<SourceSet>("/source_set", Qos::LATCHED)?;
    w.write(&ts, set_ns, set_ns, &set)?;
    let ta = w.add_topic::<PulseArrival>("/pulse_arrivals", Qos::DEFAULT)?;
    for (ns, p) in &arrivals {
        w.write(&ta, *ns, *ns, p)?;
    }
    w.finish()?;

    let s = &set.sources;
    let mut yaml = format!(
        "# Cut from {} (first {duration} s): the bag's SourceSet as parameters.\n{NODE_NAME}:\n  ros__parameters:\n    sources:\n",
        bag.file_name().unwrap_or_default().to_string_lossy()
    );
    writeln!(
        yaml,
        "      names: [{}]",
        list(s, |d| format!("{:?}", d.name))
    )?;
    writeln!(
        yaml,
        "      f0_hz: [{}]",
        list(s, |d| if d.f0_hz_text.is_empty() {
            format!("\"{:?}\"", d.f0_hz)
        } else {
            format!("{:?}", d.f0_hz_text)
        })
    )?;
    writeln!(
        yaml,
        "      f1_hz_per_s: [{}]",
        list(s, |d| format!("{:?}", d.f1_hz_per_s))
    )?;
    writeln!(yaml, "      direction_frame: [icrs]")?;
    writeln!(
        yaml,
        "      direction_icrs: [{}]",
        list(s, |d| list(&d.direction_icrs, |x| format!("{x:?}")))
    )?;
    yaml.push_str("    solver:\n      method: window\n      window_s: 10.0\n      degree: 2\n      alignment: trailing\n      fix_interval_s: 1.0\n");
    std::fs::write(dir.join("params.yaml"), &yaml)?;

    std::fs::write(
        dir.join("params_relative.yaml"),
        format!("{yaml}      origin: first_reception\n"),
    )?;
    let rows = offline(&dir, &cut, "params.yaml", "offline.mcap")?;
    let relative = offline(&dir, &cut, "params_relative.yaml", "offline_relative.mcap")?;
    for (rows, name) in [
        (&rows, "offline.json"),
        (&relative, "offline_relative.json"),
    ] {
        std::fs::write(
            dir.join(name),
            serde_json::to_string_pretty(&json!({
                "bag": bag.display().to_string(), "duration_s": duration,
                "arrivals": arrivals.len(), "fixes": rows,
                "sources": s.iter().map(|d| d.name.clone()).collect::<Vec<_>>(),
            }))?,
        )?;
    }
    let mut jl = String::new();
    for (_, p) in &arrivals {
        writeln!(
            jl,
            "{}",
            json!({"source_id": p.source_id, "sec": p.clock.sec, "attos": p.clock.attos,
                   "has_pulse_number": p.has_pulse_number, "pulse_number": p.pulse_number,
                   "sigma_s": p.sigma_s})
        )?;
    }
    std::fs::write(dir.join("arrivals.jsonl"), jl)?;
    println!(
        "{}: {} arrivals, {} offline fixes (from {})",
        dir.display(),
        arrivals.len(),
        rows.len(),
        bag.display()
    );
    Ok(())
}
