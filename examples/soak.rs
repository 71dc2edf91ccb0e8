//! Soak (issue 9, item 6): the node for a long run at a high arrival rate
//! inside a private network namespace, with a fault injected every minute,
//! reporting every minute the node's memory, the fixes made against the
//! fixes expected, and the diagnostics' counts.
//!
//! The stream: a receiver at rest at the frame's origin, with absolute
//! pulse numbers, so that pulse k of source N arrives at clock k T_N (plus
//! seeded 1-ns Gaussian noise) and every fix should be at the origin. It is
//! published as fast as `--rate` allows, so receiver time runs faster than
//! wall time (the node does not mind: it runs on the receiver clock).
//!
//! Faults, one a minute in turn:
//! * `bad arrivals`: 12 arrivals the node must refuse (NaN and negative
//!   sigma, an unknown source, a clock reading out of range), counted by
//!   its input diagnostics;
//! * `source dropped`: one source stops for 10 s of wall time and comes
//!   back (absolute pulse numbers: used again at once);
//! * `parameter change`: `diagnostics.hardware_id` set over the
//!   `set_parameters` service, seen as one `/parameter_events` message;
//! * `peer killed`: a Reliable subscriber of `~/fix_detail`
//!   (`pulsar-nav echo`) is started and SIGKILLed 20 s later.
//!
//! Usage (scripts/soak.sh wraps it in a namespace):
//! `soak --params launch_params/six_msp.yaml [--duration-s 3600] [--rate 20000]`

#[path = "common/dds.rs"]
mod dds;

use std::collections::BTreeSet;
use std::path::PathBuf;
use std::process::{Child, Command, Stdio};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use clap::Parser;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};
use ros2_client::dds::rustdds::mio1::{Events, Interest, Poll, Token};
use ros2_client::parameters::raw::Parameter;
use ros2_client::qos::{Durability, History};
use ros2_client::rcl_interfaces::{SetParametersRequest, SetParametersResponse};
use ros2_client::service::ServiceMapping;
use ros2_client::{Name, QosProfile, ServiceTypeName, Subscription};

use dds::*;
use pulsar_nav::msg::{ClockReading, DiagnosticArray, Header, NavFix, PulseArrival};
use pulsar_nav::params::{load_params_file, nav_setup, NODE_NAME};

#[derive(Debug, Parser)]
struct Args {
    /// Parameter file with the sources (and solver settings) for the node.
    #[arg(long)]
    params: PathBuf,
    /// Wall seconds to run.
    #[arg(long, default_value_t = 3600.0)]
    duration_s: f64,
    /// Arrivals per wall second.
    #[arg(long, default_value_t = 20_000.0)]
    rate: f64,
    /// Wall seconds between faults.
    #[arg(long, default_value_t = 60.0)]
    fault_every_s: f64,
    /// The pulsar-nav binary.
    #[arg(long, default_value = "target/release/pulsar-nav")]
    bin: PathBuf,
    /// DDS domain.
    #[arg(long, default_value_t = 95)]
    domain: u16,
    /// Work directory (node log).
    #[arg(long, default_value = "target/soak")]
    work: PathBuf,
    /// Noise seed.
    #[arg(long, default_value_t = 1)]
    seed: u64,
}

const NOISE_S: f64 = 1e-9;
const DROPPED_FOR_S: f64 = 10.0;
const PEER_LIVES_S: f64 = 20.0;

fn main() {
    dds::require_private_netns("soak");
    let args = Args::parse();
    if let Err(e) = soak(&args) {
        eprintln!("soak: {e}");
        std::process::exit(1);
    }
}

/// One source of the synthetic stream.
struct Emitter {
    name: String,
    period_s: f64,
    next_k: i64,
}

impl Emitter {
    fn next_t(&self) -> f64 {
        self.next_k as f64 * self.period_s
    }
}

fn reading(t: f64) -> ClockReading {
    let sec = t.floor();
    let frac = t - sec;
    ClockReading {
        sec: sec as i64,
        attos: ((frac * 1e18) as u64).min(999_999_999_999_999_999),
    }
}

fn arrival(source: &str, t: f64, k: i64, sigma_s: f64) -> PulseArrival {
    PulseArrival {
        header: Header {
            frame_id: "receiver".into(),
            ..Header::default()
        },
        source_id: source.into(),
        clock: reading(t),
        has_pulse_number: true,
        pulse_number: k,
        sigma_s,
    }
}

/// What the receiver thread has seen.
#[derive(Default)]
struct Seen {
    epochs: BTreeSet<i64>,
    fixes: u64,
    /// Fixes farther than 6 sigma from the origin, or not finite.
    wrong: u64,
    worst_ratio: f64,
    refusals: u64,
    fix_errors: u64,
    param_events: u64,
    diag: u64,
    /// Times the dropped source went from listed live to listed stale or
    /// missing in the source diagnostics.
    drop_episodes: u64,
    dropped_listed: bool,
}

/// Whether the source diagnostics list `name` as stale or missing.
fn listed_absent(d: &DiagnosticArray, name: &str) -> Option<bool> {
    let mut found = None;
    for kv in d.status.iter().flat_map(|s| s.values.iter()) {
        if kv.key == "stale" || kv.key == "missing" {
            let here = kv.value.split(',').any(|n| n == name);
            found = Some(found.unwrap_or(false) || here);
        }
    }
    found
}

fn refusals(d: &DiagnosticArray) -> Option<(u64, u64)> {
    const KEYS: [&str; 9] = [
        "unknown_source",
        "bad_value",
        "time_backwards",
        "duplicates",
        "off_grid",
        "decode_errors",
        "inconsistent_pulse",
        "far_ahead",
        "no_frame",
    ];
    let mut total = None;
    let mut errors = 0;
    for s in &d.status {
        for kv in &s.values {
            if KEYS.contains(&kv.key.as_str()) {
                *total.get_or_insert(0) += kv.value.parse::<u64>().unwrap_or(0);
            }
            if kv.key == "fix_errors" {
                errors = kv.value.parse().unwrap_or(0);
            }
        }
    }
    total.map(|t| (t, errors))
}

fn rss_kb(pid: u32, key: &str) -> u64 {
    std::fs::read_to_string(format!("/proc/{pid}/status"))
        .unwrap_or_default()
        .lines()
        .find(|l| l.starts_with(key))
        .and_then(|l| l.split_whitespace().nth(1))
        .and_then(|v| v.parse().ok())
        .unwrap_or(0)
}

fn kill(child: &mut Child, sig: &str) {
    let _ = Command::new("kill")
        .args([sig, &child.id().to_string()])
        .status();
    let _ = child.wait();
}

fn soak(args: &Args) -> Result<(), Error> {
    std::fs::create_dir_all(&args.work)?;
    let setup = nav_setup(&load_params_file(&args.params, NODE_NAME)?)?;
    if setup.sources.len() < 5 {
        return Err("the parameter file needs five or more sources (one is dropped)".into());
    }
    let mut emitters: Vec<Emitter> = setup
        .sources
        .iter()
        .map(|s| Emitter {
            name: s.name.clone(),
            period_s: s.period_s(),
            next_k: 1,
        })
        .collect();
    let rate_hz: f64 = emitters.iter().map(|e| 1.0 / e.period_s).sum();
    let speedup = args.rate / rate_hz;
    let fix_interval_s = setup.cfg.fix_interval_s;
    eprintln!(
        "soak: {} sources, {rate_hz:.0} arrivals per receiver second; {:.0} arrivals/s of wall \
         time is {speedup:.1} receiver seconds per wall second; a fix every {fix_interval_s} s",
        emitters.len(),
        args.rate
    );

    let log = std::fs::File::create(args.work.join("node.log"))?;
    let env = [
        ("ROS_DOMAIN_ID", args.domain.to_string()),
        ("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST".to_string()),
    ];
    let mut node_proc = Command::new(&args.bin)
        .args(["node", "--localhost-only", "--ros-args", "--params-file"])
        .arg(&args.params)
        .envs(env.clone())
        .stdout(Stdio::null())
        .stderr(log)
        .spawn()?;
    let result = drive(args, &mut emitters, &env, node_proc.id());
    kill(&mut node_proc, "-TERM");
    result
}

fn drive(
    args: &Args,
    emitters: &mut [Emitter],
    env: &[(&str, String); 2],
    node_pid: u32,
) -> Result<(), Error> {
    let ctx = dds(args.domain)?;
    let mut node = new_node(&ctx, "soak_driver")?;
    let input = publisher::<PulseArrival>(&mut node, "/pulse_arrivals", &replay_qos())?;
    let reliable_all = output_reader_qos();
    let mut fix_sub: Subscription<NavFix> =
        subscription(&mut node, "/pulsar_nav/fix_detail", &reliable_all)?;
    let mut diag_sub: Subscription<DiagnosticArray> =
        subscription(&mut node, "/diagnostics", &reliable_all)?;
    let ev_qos = reliable_all.clone().durability(Durability::TransientLocal);
    let mut ev_sub: Subscription<ros2_client::parameters::raw::ParameterEvent> = {
        let t = node
            .create_topic(
                &Name::parse("/parameter_events").map_err(|e| format!("{e:?}"))?,
                ros2_client::MessageTypeName::new("rcl_interfaces", "ParameterEvent"),
                &ev_qos,
            )
            .map_err(|e| format!("{e:?}"))?;
        node.create_subscription(&t, Some(ev_qos.clone()))
            .map_err(|e| format!("{e:?}"))?
    };
    let svc_qos = QosProfile::publisher_default().history(History::KeepLast { depth: 10 });
    let client = node
        .create_client::<SetParametersRequest, SetParametersResponse>(
            ServiceMapping::Enhanced,
            &Name::new("/pulsar_nav", "set_parameters").map_err(|e| format!("{e:?}"))?,
            &ServiceTypeName::new("rcl_interfaces", "SetParameters"),
            svc_qos.clone(),
            svc_qos,
        )
        .map_err(|e| format!("{e:?}"))?;

    // Absent until its first arrivals: only a later absence is an episode.
    let seen = Arc::new(Mutex::new(Seen {
        dropped_listed: true,
        ..Seen::default()
    }));
    let stop = Arc::new(AtomicBool::new(false));
    let dropped_name = emitters[emitters.len() - 1].name.clone();
    let receiver = {
        let (seen, stop) = (seen.clone(), stop.clone());
        std::thread::spawn(move || -> Result<(), String> {
            let mut poll = Poll::new().map_err(|e| e.to_string())?;
            let r = poll.registry();
            r.register(&mut fix_sub, Token(0), Interest::READABLE)
                .map_err(|e| e.to_string())?;
            r.register(&mut diag_sub, Token(1), Interest::READABLE)
                .map_err(|e| e.to_string())?;
            r.register(&mut ev_sub, Token(2), Interest::READABLE)
                .map_err(|e| e.to_string())?;
            let mut events = Events::with_capacity(8);
            while !stop.load(Ordering::Relaxed) {
                let _ = poll.poll(&mut events, Some(Duration::from_millis(100)));
                let Ok(mut s) = seen.lock() else {
                    return Err("poisoned".into());
                };
                while let Ok(Some((f, _))) = fix_sub.take() {
                    s.fixes += 1;
                    s.epochs.insert(f.epoch.sec);
                    let r = (f.x * f.x + f.y * f.y + f.z * f.z).sqrt();
                    let sigma = (f.covariance[0] + f.covariance[5] + f.covariance[10]).sqrt();
                    let ratio = r / sigma;
                    if !ratio.is_finite() || ratio > 6.0 {
                        s.wrong += 1;
                    }
                    if ratio.is_finite() {
                        s.worst_ratio = s.worst_ratio.max(ratio);
                    }
                }
                while let Ok(Some((d, _))) = diag_sub.take() {
                    if let Some((n, e)) = refusals(&d) {
                        s.refusals = n;
                        s.fix_errors = e;
                        s.diag += 1;
                    }
                    if let Some(absent) = listed_absent(&d, &dropped_name) {
                        if absent && !s.dropped_listed {
                            s.drop_episodes += 1;
                        }
                        s.dropped_listed = absent;
                    }
                }
                while let Ok(Some(_)) = ev_sub.take() {
                    s.param_events += 1;
                }
            }
            Ok(())
        })
    };
    wait_matched(&input, &node, "/pulse_arrivals (the node)")?;
    std::thread::sleep(Duration::from_secs(1)); // the outputs' discovery

    let mut rng = ChaCha8Rng::seed_from_u64(args.seed);
    let noise = Normal::new(0.0, NOISE_S).map_err(|e| e.to_string())?;
    let start = Instant::now();
    let mut sent = 0usize;
    let mut minute = 0u64;
    let mut dropped_until: Option<Instant> = None;
    let mut peer: Option<(Child, Instant)> = None;
    let mut expected_refusals = 0u64;
    let mut expected_events = 0u64;
    let mut drops = 0u64;
    let mut kills = 0u64;
    let mut service_ok = 0u64;
    let mut pending_reply = false;
    let mut rss0: Option<u64> = None;
    let (mut rss_min, mut rss_max) = (u64::MAX, 0u64);
    let mut last_fault = String::from("-");
    let dropped = emitters.len() - 1;
    println!(
        "{:>4} {:>7} {:>9} {:>10} {:>8} {:>8} {:>6} {:>6} {:>8} {:>9} {:>8} {:>7}  last fault",
        "min",
        "wall_s",
        "recv_s",
        "arrivals",
        "fixes",
        "expected",
        "lost",
        "wrong",
        "rss_MB",
        "refusals",
        "expected",
        "p_events"
    );
    let mut next_report = Instant::now() + Duration::from_secs_f64(args.fault_every_s);
    while start.elapsed().as_secs_f64() < args.duration_s {
        // The next arrival: the earliest of the sources.
        let i = (0..emitters.len())
            .min_by(|&a, &b| emitters[a].next_t().total_cmp(&emitters[b].next_t()))
            .unwrap_or(0);
        let t = emitters[i].next_t();
        let k = emitters[i].next_k;
        emitters[i].next_k += 1;
        let is_dropped = i == dropped && dropped_until.is_some_and(|u| Instant::now() < u);
        if !is_dropped {
            pace(start, sent, args.rate);
            let a = arrival(&emitters[i].name, t + noise.sample(&mut rng), k, NOISE_S);
            publish_blocking(&input, a)?;
            sent += 1;
        }
        if pending_reply {
            if let Ok(Some((_, r))) = client.receive_response() {
                pending_reply = false;
                if r.results.iter().all(|x| x.successful) {
                    service_ok += 1;
                }
            }
        }
        if peer
            .as_ref()
            .is_some_and(|(_, at)| at.elapsed().as_secs_f64() > PEER_LIVES_S)
        {
            if let Some((mut c, _)) = peer.take() {
                let _ = c.kill(); // SIGKILL
                let _ = c.wait();
                kills += 1;
            }
        }
        if Instant::now() < next_report {
            continue;
        }
        next_report += Duration::from_secs_f64(args.fault_every_s);
        minute += 1;
        // Report the minute that ended, then inject the next fault.
        let rss = rss_kb(node_pid, "VmRSS:");
        if minute > 5 {
            rss_min = rss_min.min(rss);
            rss_max = rss_max.max(rss);
        } else if minute == 5 {
            rss0 = Some(rss);
        }
        let recv_s = t;
        let (fixes, wrong, lost, refused, events) = {
            let s = seen.lock().map_err(|_| "poisoned")?;
            // Every whole receiver second from the first fix to 3 fix
            // intervals before now should have a fix.
            let lost = match s.epochs.first() {
                Some(&first) => {
                    let last = (recv_s - 3.0 * setup_margin(emitters)).floor() as i64;
                    (first..=last).filter(|e| !s.epochs.contains(e)).count()
                }
                None => 0,
            };
            (s.fixes, s.wrong, lost, s.refusals, s.param_events)
        };
        let expected_fixes = seen
            .lock()
            .map(|s| {
                s.epochs.first().map_or(0, |&f| {
                    ((recv_s - 3.0 * setup_margin(emitters)).floor() as i64 - f + 1).max(0)
                })
            })
            .unwrap_or(0);
        println!(
            "{minute:>4} {:>7.0} {recv_s:>9.0} {sent:>10} {fixes:>8} {expected_fixes:>8} {lost:>6} {wrong:>6} {:>8.1} {refused:>9} {expected_refusals:>8} {events:>7}  {last_fault}",
            start.elapsed().as_secs_f64(),
            rss as f64 / 1024.0,
        );
        last_fault = match minute % 4 {
            1 => {
                let e = &emitters[0];
                let t_now = e.next_t();
                for j in 0..3 {
                    let k = e.next_k - 1 - j;
                    for a in [
                        arrival(&e.name, t_now, k, f64::NAN),
                        arrival(&e.name, t_now, k, -1e-9),
                        arrival("J0000+0000", t_now, k, NOISE_S),
                        arrival(&e.name, 1e300, k, NOISE_S),
                    ] {
                        publish_blocking(&input, a)?;
                    }
                }
                expected_refusals += 12;
                "bad arrivals (12)".into()
            }
            2 => {
                dropped_until = Some(Instant::now() + Duration::from_secs_f64(DROPPED_FOR_S));
                drops += 1;
                format!(
                    "source {} dropped for {DROPPED_FOR_S} s",
                    emitters[dropped].name
                )
            }
            3 => {
                let v = format!("soak-{minute}");
                let req = SetParametersRequest {
                    parameter: vec![Parameter {
                        name: "diagnostics.hardware_id".into(),
                        value: ros2_client::parameters::ParameterValue::String(v.clone()).into(),
                    }],
                };
                client
                    .send_request(req)
                    .map_err(|e| format!("set_parameters: {e:?}"))?;
                pending_reply = true;
                expected_events += 1;
                format!("parameter change (hardware_id {v})")
            }
            _ => {
                let log =
                    std::fs::File::create(format!("{}/peer-{minute}.log", args.work.display()))?;
                let c = Command::new(&args.bin)
                    .args(["echo", "/pulsar_nav/fix_detail", "--localhost-only"])
                    .envs(env.iter().map(|(k, v)| (*k, v.as_str())))
                    .stdout(Stdio::null())
                    .stderr(log)
                    .spawn()?;
                peer = Some((c, Instant::now()));
                format!("peer started, SIGKILLed after {PEER_LIVES_S} s")
            }
        };
    }
    std::thread::sleep(Duration::from_secs(3));
    stop.store(true, Ordering::Relaxed);
    receiver
        .join()
        .map_err(|_| "receiver thread panicked")?
        .map_err(|e| format!("receiver: {e}"))?;
    if let Some((mut c, _)) = peer.take() {
        let _ = c.kill();
        let _ = c.wait();
    }
    let s = seen.lock().map_err(|_| "poisoned")?;
    let last_t = emitters.iter().map(Emitter::next_t).fold(0.0, f64::max);
    let (first, last) = (
        s.epochs.first().copied().unwrap_or(0),
        (last_t - 3.0 * setup_margin(emitters)).floor() as i64,
    );
    let lost = (first..=last).filter(|e| !s.epochs.contains(e)).count();
    let drift = rss0.map_or(f64::NAN, |r0| {
        let r0 = r0 as f64;
        ((rss_max as f64 - r0) / r0)
            .abs()
            .max((rss_min as f64 - r0).abs() / r0)
            * 100.0
    });
    println!(
        "summary: {sent} arrivals in {:.0} s ({:.0}/s), {} fixes, {lost} lost, {} wrong (worst |r|/sigma {:.2}); \
         refusals counted {} of {expected_refusals} injected; parameter events {} of {expected_events} changes \
         ({service_ok} answered successful); source drops seen {} of {drops}; peers killed {kills}; \
         node fix_errors {}; node RSS after minute 5: {:.1} MB, \
         then {:.1}..{:.1} MB ({drift:.1} % from it)",
        start.elapsed().as_secs_f64(),
        sent as f64 / start.elapsed().as_secs_f64(),
        s.fixes,
        s.wrong,
        s.worst_ratio,
        s.refusals,
        // The start-up event counts too.
        s.param_events.saturating_sub(1),
        s.drop_episodes,
        s.fix_errors,
        rss0.unwrap_or(0) as f64 / 1024.0,
        rss_min as f64 / 1024.0,
        rss_max as f64 / 1024.0,
    );
    let ok = lost == 0
        && s.wrong == 0
        && s.refusals == expected_refusals
        && s.param_events.saturating_sub(1) == expected_events
        && s.drop_episodes == drops
        && s.fix_errors == 0
        && (rss0.is_none() || drift <= 10.0);
    if !ok {
        return Err("the soak failed one of its checks (see the summary)".into());
    }
    Ok(())
}

/// Receiver seconds the trailing fixes may lag behind the newest arrival
/// (the slowest source's period, rounded up to a second).
fn setup_margin(emitters: &[Emitter]) -> f64 {
    emitters
        .iter()
        .map(|e| e.period_s)
        .fold(0.0, f64::max)
        .max(1.0)
}
