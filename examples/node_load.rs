//! The node under load, measured against the transport, in one run (issue
//! 10, item 4). Three phases, each on its own DDS domain so they cannot
//! hear each other:
//!
//! 1. **transport**: this process publishes every `PulseArrival` of the bag
//!    (Reliable, KeepAll, blocking when full, as `replay --fast` does) to a
//!    child process that only subscribes with the node's input QoS
//!    (Reliable, KeepLast `input.queue_depth`) and decodes them, once with
//!    `Subscription::take` after each poll wake-up and once through the
//!    subscription's stream with a waker on the poll set (the node's way);
//!    the node is compared with the faster of the two;
//! 2. **node, fast**: the same stream into `pulsar-nav node`; the run ends at
//!    the last fix, and every fix must equal the offline `solve` of the same
//!    bag with the same parameters, while the node's `arrivals_total`
//!    diagnostic must equal the number sent (no loss);
//! 3. **node, paced** at `--rate` arrivals/s: the latency from the
//!    publication of the arrival that completes a fix's input to the
//!    reception of that fix. Which arrival that is comes from `solve`,
//!    which logs each fix at the log time of the input that made it ready.
//!
//! Everything is loopback only, and the program refuses to run unless its
//! network namespace has only `lo` (`scripts/bench_node.sh` makes one).
//!
//! Usage: `node_load --bag B.mcap --params P.yaml [--rate 10000]`.

use std::collections::{BTreeMap, HashMap};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use clap::Parser;
use futures::Stream;
use ros2_client::dds::rustdds::mio1::{Events, Interest, Poll, Token, Waker};
use ros2_client::qos::{Durability, History, Reliability, WhenFull};
use ros2_client::rcl_interfaces::{GetParametersRequest, GetParametersResponse};
use ros2_client::service::{Client, ServiceMapping};
use ros2_client::{Name, Publisher, QosProfile, ServiceTypeName, Subscription};

use pulsar_nav::bag::BagReader;
use pulsar_nav::msg::{
    to_cdr, ClockReading, DiagnosticArray, NavFix, PulseArrival, RosMessage, SourceSet,
};
use pulsar_nav::offline::solve::{solve_bag, SolveOptions};
use pulsar_nav::params::{load_params_file, nav_setup, NODE_NAME};

#[path = "common/dds.rs"]
mod dds;

use dds::*;

#[derive(Debug, Parser)]
struct Args {
    /// Arrivals bag (PulseArrival and its SourceSet).
    #[arg(long)]
    bag: Option<PathBuf>,
    /// Parameter file for the node and for the offline solve.
    #[arg(long)]
    params: Option<PathBuf>,
    /// Arrival rate of the latency phase, per second.
    #[arg(long, default_value_t = 10_000.0)]
    rate: f64,
    /// Length of the latency phase, s (its arrivals are the bag's first ones).
    #[arg(long, default_value_t = 10.0)]
    latency_s: f64,
    /// The pulsar-nav binary.
    #[arg(long, default_value = "target/release/pulsar-nav")]
    bin: PathBuf,
    /// First of the three DDS domains used.
    #[arg(long, default_value_t = 91)]
    domain: u16,
    /// Work directory (logs, the offline fixes).
    #[arg(long, default_value = "target/bench/node_load")]
    work: PathBuf,
    /// Internal: run as the transport phase's subscriber, expecting this
    /// many messages.
    #[arg(long, hide = true)]
    sink: Option<u64>,
    /// Internal: the sink measures latency from the header stamps.
    #[arg(long, hide = true)]
    stamped: bool,
    /// Internal: the sink takes its arrivals through the subscription's
    /// stream with a waker on its poll set (the node's way), not `take`.
    #[arg(long, hide = true)]
    stream: bool,
    /// Internal: the sink's queue depth.
    #[arg(long, hide = true, default_value_t = 100_000)]
    depth: usize,
}

fn main() {
    let args = Args::parse();
    dds::require_private_netns("node_load");
    let res = match args.sink {
        Some(n) => sink(&args, n),
        None => bench(&args),
    };
    if let Err(e) = res {
        eprintln!("node_load: {e}");
        std::process::exit(1);
    }
}

/// The transport phase's subscriber: takes `n` arrivals, then prints
/// `n first_unix_ns last_unix_ns` and exits.
fn sink(args: &Args, n: u64) -> Result<(), Error> {
    let ctx = dds(args.domain)?;
    let mut node = new_node(&ctx, "node_load_sink")?;
    let mut sub: Subscription<PulseArrival> =
        subscription(&mut node, "/pulse_arrivals", &input_qos(args.depth))?;
    let mut poll = Poll::new()?;
    // `take` reads RustDDS' per-sample notification socket; the stream is
    // woken through a waker (an eventfd on the poll set) once per batch.
    let waker = std::task::Waker::from(Arc::new(PollWake(Waker::new(poll.registry(), Token(1))?)));
    if !args.stream {
        poll.registry()
            .register(&mut sub, Token(0), Interest::READABLE)?;
    }
    let mut events = Events::with_capacity(8);
    let (mut got, mut first, mut last) = (0u64, 0u128, 0u128);
    // Paced runs stamp each message with its publication time (same host,
    // same clock): the one-way latency.
    let mut lat_ms = Vec::new();
    let deadline = Instant::now() + Duration::from_secs(600);
    let next = |sub: &Subscription<PulseArrival>| -> Option<PulseArrival> {
        if !args.stream {
            return sub.take().ok().flatten().map(|(m, _)| m);
        }
        let mut cx = std::task::Context::from_waker(&waker);
        match std::pin::pin!(sub.async_stream())
            .as_mut()
            .poll_next(&mut cx)
        {
            std::task::Poll::Ready(Some(Ok((m, _)))) => Some(m),
            _ => None,
        }
    };
    while got < n && Instant::now() < deadline {
        poll.poll(&mut events, Some(Duration::from_millis(100)))?;
        while let Some(m) = next(&sub) {
            let now = unix_ns();
            if got == 0 {
                first = now;
            }
            last = now;
            got += 1;
            if args.stamped {
                let sent =
                    m.header.stamp.sec as u128 * 1_000_000_000 + m.header.stamp.nanosec as u128;
                lat_ms.push(now.saturating_sub(sent) as f64 * 1e-6);
            }
        }
    }
    lat_ms.sort_by(f64::total_cmp);
    println!(
        "{got} {first} {last} {} {} {}",
        percentile(&lat_ms, 50.0),
        percentile(&lat_ms, 99.0),
        lat_ms.last().copied().unwrap_or(f64::NAN)
    );
    Ok(())
}

/// A [`std::task::Waker`] that wakes a mio poll.
struct PollWake(Waker);

impl std::task::Wake for PollWake {
    fn wake(self: Arc<Self>) {
        let _ = self.0.wake();
    }
}

/// The bag's messages, for publishing.
struct Input {
    set: Option<SourceSet>,
    arrivals: Vec<(u64, PulseArrival)>,
}

fn read_input(bag: &Path) -> Result<Input, Error> {
    let r = BagReader::open(bag)?;
    let mut set = None;
    let mut arrivals = Vec::new();
    for m in r.messages() {
        let m = m?;
        match m.channel.schema_name.as_str() {
            SourceSet::TYPE_NAME if set.is_none() => set = Some(m.decode::<SourceSet>()?),
            PulseArrival::TYPE_NAME => arrivals.push((m.log_time_ns, m.decode::<PulseArrival>()?)),
            _ => {}
        }
    }
    Ok(Input { set, arrivals })
}

/// `solve`'s fixes: by epoch, the fix and the log time of the input that
/// made it ready.
fn offline_fixes(
    bag: &Path,
    params: &Path,
    out: &Path,
) -> Result<BTreeMap<ClockReading, (NavFix, u64)>, Error> {
    let setup = nav_setup(&load_params_file(params, NODE_NAME)?)?;
    let opts = SolveOptions {
        setup,
        skip_unknown: true,
    };
    solve_bag(bag, out, &opts, &mut |_, _| {})?;
    let mut fixes = BTreeMap::new();
    for m in BagReader::open(out)?.messages() {
        let m = m?;
        if m.channel.schema_name == NavFix::TYPE_NAME {
            let f: NavFix = m.decode()?;
            fixes.insert(f.epoch, (f, m.log_time_ns));
        }
    }
    Ok(fixes)
}

fn bench(args: &Args) -> Result<(), Error> {
    let bag = args.bag.clone().ok_or("--bag is required")?;
    let params = args.params.clone().ok_or("--params is required")?;
    std::fs::create_dir_all(&args.work)?;
    let input = read_input(&bag)?;
    let n = input.arrivals.len() as u64;
    if n == 0 {
        return Err(format!("{} has no PulseArrival", bag.display()).into());
    }
    let depth = nav_setup(&load_params_file(&params, NODE_NAME)?)?
        .node
        .queue_depth
        .max(1);
    let offline = offline_fixes(&bag, &params, &args.work.join("offline.mcap"))?;
    eprintln!(
        "bag {}: {n} arrivals; solve: {} fixes; node input depth {depth}; load average {}",
        bag.display(),
        offline.len(),
        std::fs::read_to_string("/proc/loadavg")
            .unwrap_or_default()
            .split_whitespace()
            .take(3)
            .collect::<Vec<_>>()
            .join(" ")
    );

    // 1. The transport alone, read both ways ros2-client offers: `take`
    // after each poll wake-up, and the subscription's stream (the node's
    // way). The node is compared with the faster.
    let mut transport_rate: f64 = 0.0;
    for (stream, domain, how) in [
        (false, args.domain, "take"),
        (true, args.domain + 4, "stream"),
    ] {
        let t = transport_phase(args, &input.arrivals, depth, domain, None, stream)?;
        let rate = n as f64 / t.elapsed_s;
        transport_rate = transport_rate.max(rate);
        println!(
            "transport  {:>10} arrivals in {:>7.3} s: {:>9.0} arrivals/s (subscriber got {}; {how})",
            n, t.elapsed_s, rate, t.got
        );
    }

    // 2. Through the node, as fast as it takes them.
    let fast = node_phase(args, &input, &params, &offline, args.domain + 1, None)?;
    let node_rate = n as f64 / fast.elapsed_s;
    println!(
        "node       {:>10} arrivals in {:>7.3} s: {:>9.0} arrivals/s, {:.2} x the faster transport; \
         fixes {} of solve's {} (all equal: {}); node counted {} arrivals (lost {}); \
         get_parameters during the stream answered in {}",
        n,
        fast.elapsed_s,
        node_rate,
        node_rate / transport_rate,
        fast.fixes,
        offline.len(),
        fast.mismatches == 0,
        fast.node_arrivals,
        n as i64 - fast.node_arrivals as i64,
        answered(fast.service_ms),
    );

    // 3. Paced: latency.
    let m = ((args.rate * args.latency_s) as usize).min(input.arrivals.len());
    let paced = Input {
        set: input.set.clone(),
        arrivals: input.arrivals[..m].to_vec(),
    };
    let paced_bag_fixes: BTreeMap<ClockReading, (NavFix, u64)> = {
        // The offline fixes of the first m arrivals: those of the whole bag
        // whose trigger lies inside them (trailing: a fix only needs the past).
        let last_log = paced.arrivals.last().map_or(0, |a| a.0);
        offline
            .iter()
            .filter(|(_, (_, l))| *l <= last_log)
            .map(|(k, v)| (*k, v.clone()))
            .collect()
    };
    let floor = transport_phase(
        args,
        &paced.arrivals,
        depth,
        args.domain + 3,
        Some(args.rate),
        true,
    )?;
    println!(
        "transport at {:.0} arrivals/s, {} messages: one-way p50 {:.3} ms, p99 {:.3} ms, max {:.3} ms",
        args.rate, floor.got, floor.latency_ms[0], floor.latency_ms[1], floor.latency_ms[2]
    );
    let lat = node_phase(
        args,
        &paced,
        &params,
        &paced_bag_fixes,
        args.domain + 2,
        Some(args.rate),
    )?;
    let mut ms = lat.latencies_ms.clone();
    ms.sort_by(f64::total_cmp);
    println!(
        "latency at {:.0} arrivals/s (achieved {:.0}/s), {} fixes: p50 {:.3} ms, p99 {:.3} ms, max {:.3} ms; \
         fixes equal to solve: {}; lost arrivals {}; get_parameters answered in {}",
        args.rate,
        m as f64 / lat.publish_s,
        ms.len(),
        percentile(&ms, 50.0),
        percentile(&ms, 99.0),
        ms.last().copied().unwrap_or(f64::NAN),
        lat.mismatches == 0,
        m as i64 - lat.node_arrivals as i64,
        answered(lat.service_ms),
    );
    let lost = (n as i64 - fast.node_arrivals as i64) + (m as i64 - lat.node_arrivals as i64);
    if fast.service_ms.is_none() || lat.service_ms.is_none() {
        return Err("the node did not answer get_parameters while taking the stream".into());
    }
    if fast.mismatches + lat.mismatches > 0 || lost != 0 {
        return Err(format!(
            "the node lost {lost} arrival(s) or published {} fix(es) unlike solve's",
            fast.mismatches + lat.mismatches
        )
        .into());
    }
    Ok(())
}

fn answered(ms: Option<f64>) -> String {
    ms.map_or("(never)".to_string(), |ms| format!("{ms:.1} ms"))
}

/// What the transport phase measured.
struct TransportRun {
    /// Messages the subscriber got.
    got: u64,
    /// Seconds from the first publication to the last reception.
    elapsed_s: f64,
    /// One-way latency p50, p99, max, ms (paced runs).
    latency_ms: [f64; 3],
}

fn transport_phase(
    args: &Args,
    arrivals: &[(u64, PulseArrival)],
    depth: usize,
    domain: u16,
    rate: Option<f64>,
    stream: bool,
) -> Result<TransportRun, Error> {
    let exe = std::env::current_exe()?;
    let log = std::fs::File::create(args.work.join(format!("sink-{domain}.log")))?;
    let mut cmd = Command::new(exe);
    cmd.args(["--sink", &arrivals.len().to_string()])
        .args(["--depth", &depth.to_string()])
        .args(["--domain", &domain.to_string()]);
    if rate.is_some() {
        cmd.arg("--stamped");
    }
    if stream {
        cmd.arg("--stream");
    }
    let child = cmd.stdout(Stdio::piped()).stderr(log).spawn()?;
    let ctx = dds(domain)?;
    let mut node = new_node(&ctx, "node_load_pub")?;
    let p: Publisher<PulseArrival> = publisher(&mut node, "/pulse_arrivals", &replay_qos())?;
    wait_matched(&p, &node, "/pulse_arrivals (sink)")?;
    let t0 = unix_ns();
    let start = Instant::now();
    for (i, (_, a)) in arrivals.iter().enumerate() {
        let mut a = a.clone();
        if let Some(r) = rate {
            pace(start, i, r);
            let now = unix_ns();
            a.header.stamp.sec = (now / 1_000_000_000) as i32;
            a.header.stamp.nanosec = (now % 1_000_000_000) as u32;
        }
        publish_blocking(&p, a)?;
    }
    let out = child.wait_with_output()?;
    let text = String::from_utf8_lossy(&out.stdout);
    let f: Vec<&str> = text.split_whitespace().collect();
    let num = |k: usize| f.get(k).and_then(|s| s.parse::<f64>().ok());
    let got = num(0).ok_or("sink printed nothing")? as u64;
    let last: u128 = f.get(2).and_then(|s| s.parse().ok()).unwrap_or(0);
    drop(p);
    drop(node);
    drop(ctx);
    Ok(TransportRun {
        got,
        elapsed_s: (last.saturating_sub(t0)) as f64 * 1e-9,
        latency_ms: [
            num(3).unwrap_or(f64::NAN),
            num(4).unwrap_or(f64::NAN),
            num(5).unwrap_or(f64::NAN),
        ],
    })
}

struct NodeRun {
    elapsed_s: f64,
    publish_s: f64,
    fixes: usize,
    mismatches: usize,
    node_arrivals: u64,
    latencies_ms: Vec<f64>,
    /// How long a `get_parameters` request sent while the arrivals
    /// stream took to be answered, ms (`None`: never answered).
    service_ms: Option<f64>,
}

struct Received {
    fixes: Vec<(Instant, NavFix)>,
    arrivals_total: u64,
    diagnostics: u64,
}

fn spawn_node(args: &Args, params: &Path, domain: u16, tag: &str) -> Result<Child, Error> {
    let log = std::fs::File::create(args.work.join(format!("node-{tag}.log")))?;
    // NODE_LOAD_PERF="record -F 1999 -g" (for example) runs the node of
    // the phase NODE_LOAD_PERF_PHASE (default "fast") under `perf`, writing
    // WORK/perf-TAG.data; perf forwards the SIGTERM that ends the phase.
    let perf = std::env::var("NODE_LOAD_PERF")
        .ok()
        .filter(|_| std::env::var("NODE_LOAD_PERF_PHASE").unwrap_or_else(|_| "fast".into()) == tag);
    let mut cmd = match &perf {
        Some(p) => {
            let mut c = Command::new("perf");
            c.args(p.split_whitespace())
                .arg("-o")
                .arg(args.work.join(format!("perf-{tag}.data")))
                .arg("--")
                .arg(&args.bin);
            c
        }
        None => Command::new(&args.bin),
    };
    Ok(cmd
        .args(["node", "--localhost-only", "--ros-args", "--params-file"])
        .arg(params)
        .env("ROS_DOMAIN_ID", domain.to_string())
        .env("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
        .stdout(Stdio::null())
        .stderr(log)
        .spawn()?)
}

fn arrivals_total(d: &DiagnosticArray) -> Option<u64> {
    d.status
        .iter()
        .flat_map(|s| s.values.iter())
        .find(|kv| kv.key == "arrivals_total")
        .and_then(|kv| kv.value.parse().ok())
}

fn node_phase(
    args: &Args,
    input: &Input,
    params: &Path,
    offline: &BTreeMap<ClockReading, (NavFix, u64)>,
    domain: u16,
    rate: Option<f64>,
) -> Result<NodeRun, Error> {
    let tag = if rate.is_some() { "paced" } else { "fast" };
    let mut child = spawn_node(args, params, domain, tag)?;
    let res = drive_node(input, offline, domain, rate);
    let _ = Command::new("kill")
        .args(["-TERM", &child.id().to_string()])
        .status();
    let _ = child.wait();
    res
}

fn drive_node(
    input: &Input,
    offline: &BTreeMap<ClockReading, (NavFix, u64)>,
    domain: u16,
    rate: Option<f64>,
) -> Result<NodeRun, Error> {
    let ctx = dds(domain)?;
    let mut node = new_node(&ctx, "node_load_driver")?;
    let set_qos = QosProfile::publisher_default()
        .reliability(Reliability::Reliable {
            when_full: WhenFull::Wait(Duration::from_secs(1)),
        })
        .durability(Durability::TransientLocal)
        .history(History::KeepLast { depth: 1 });
    let set_pub: Publisher<SourceSet> = publisher(&mut node, "/source_set", &set_qos)?;
    let p: Publisher<PulseArrival> = publisher(&mut node, "/pulse_arrivals", &replay_qos())?;
    let out_qos = output_reader_qos();
    let mut fix_sub: Subscription<NavFix> =
        subscription(&mut node, "/pulsar_nav/fix_detail", &out_qos)?;
    let mut diag_sub: Subscription<DiagnosticArray> =
        subscription(&mut node, "/diagnostics", &out_qos)?;

    let expected = offline.len();
    let stop = Arc::new(AtomicBool::new(false));
    let got = Arc::new(AtomicU64::new(0));
    let received = Arc::new(Mutex::new(Received {
        fixes: Vec::with_capacity(expected),
        arrivals_total: 0,
        diagnostics: 0,
    }));
    let receiver = {
        let (stop, got, received) = (stop.clone(), got.clone(), received.clone());
        std::thread::spawn(move || -> Result<(), String> {
            let mut poll = Poll::new().map_err(|e| e.to_string())?;
            poll.registry()
                .register(&mut fix_sub, Token(0), Interest::READABLE)
                .map_err(|e| e.to_string())?;
            poll.registry()
                .register(&mut diag_sub, Token(1), Interest::READABLE)
                .map_err(|e| e.to_string())?;
            let mut events = Events::with_capacity(8);
            while !stop.load(Ordering::Relaxed) {
                let _ = poll.poll(&mut events, Some(Duration::from_millis(50)));
                while let Ok(Some((f, _))) = fix_sub.take() {
                    let now = Instant::now();
                    if let Ok(mut r) = received.lock() {
                        r.fixes.push((now, f));
                    }
                    got.fetch_add(1, Ordering::Relaxed);
                }
                while let Ok(Some((d, _))) = diag_sub.take() {
                    if let Ok(mut r) = received.lock() {
                        r.diagnostics += 1;
                        if let Some(n) = arrivals_total(&d) {
                            r.arrivals_total = r.arrivals_total.max(n);
                        }
                    }
                }
            }
            Ok(())
        })
    };

    if let Some(s) = &input.set {
        publish_blocking(&set_pub, s.clone())?;
    }
    wait_matched(&p, &node, "/pulse_arrivals (node)")?;
    // The node's writers are matched with our readers once its
    // /diagnostics (made with the fix writers, published every second)
    // reach us: fixes published before that would be lost (Volatile).
    let deadline = Instant::now() + Duration::from_secs(30);
    while received.lock().map(|r| r.diagnostics == 0).unwrap_or(false) {
        if Instant::now() > deadline {
            return Err("no /diagnostics from the node within 30 s".into());
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    // The node must keep serving its services while it takes the stream:
    // one `get_parameters` request, sent once a tenth of the arrivals are
    // out (again every second until answered: a request sent before the
    // service's reader matched ours is lost, as Volatile), answered before
    // the run ends.
    let svc_qos = QosProfile::publisher_default().history(History::KeepLast { depth: 10 });
    let client: Client<GetParametersRequest, GetParametersResponse> = node
        .create_client(
            ServiceMapping::Enhanced,
            &Name::new("/pulsar_nav", "get_parameters").map_err(|e| format!("{e:?}"))?,
            &ServiceTypeName::new("rcl_interfaces", "GetParameters"),
            svc_qos.clone(),
            svc_qos,
        )
        .map_err(|e| format!("get_parameters client: {e:?}"))?;
    let ask_at = input.arrivals.len() / 10;
    let mut asked: Option<Instant> = None;
    let mut service_ms: Option<f64> = None;
    // True once answered.
    let mut probe = |i: usize| -> Result<bool, Error> {
        if service_ms.is_some() || i < ask_at {
            return Ok(service_ms.is_some());
        }
        if let Ok(Some((_, r))) = client.receive_response() {
            if let (Some(t), 1) = (asked, r.values.len()) {
                service_ms = Some(t.elapsed().as_secs_f64() * 1e3);
                return Ok(true);
            }
        }
        if asked.is_none_or(|t| t.elapsed() > Duration::from_secs(1)) {
            let names = vec!["solver.window_s".to_string()];
            client
                .send_request(GetParametersRequest { names })
                .map_err(|e| format!("get_parameters: {e:?}"))?;
            asked = Some(Instant::now());
        }
        Ok(false)
    };
    // Publication instants of each log time (first message with it).
    let mut published: HashMap<u64, Instant> = HashMap::with_capacity(input.arrivals.len());
    let t0 = Instant::now();
    for (i, (log, a)) in input.arrivals.iter().enumerate() {
        if let Some(r) = rate {
            pace(t0, i, r);
        }
        published.entry(*log).or_insert_with(Instant::now);
        publish_blocking(&p, a.clone())?;
        if i % 64 == 0 {
            probe(i)?;
        }
    }
    let publish_s = t0.elapsed().as_secs_f64();
    // Trailing alignment: all but the last one or two epochs come live.
    let deadline = Instant::now() + Duration::from_secs(300);
    let mut last_count = 0;
    let mut last_change = Instant::now();
    loop {
        let c = got.load(Ordering::Relaxed) as usize;
        if c != last_count {
            last_count = c;
            last_change = Instant::now();
        }
        let answered = probe(usize::MAX)?;
        if (c >= expected && answered)
            || last_change.elapsed() > Duration::from_secs(3)
            || Instant::now() > deadline
        {
            break;
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    // Let a diagnostics period pass for the final counters.
    let settle = Instant::now() + Duration::from_millis(2500);
    loop {
        let done = received
            .lock()
            .map(|r| r.arrivals_total >= input.arrivals.len() as u64)
            .unwrap_or(true);
        if done || Instant::now() > settle {
            break;
        }
        std::thread::sleep(Duration::from_millis(50));
    }
    stop.store(true, Ordering::Relaxed);
    receiver
        .join()
        .map_err(|_| "receiver thread panicked")?
        .map_err(|e| format!("receiver: {e}"))?;
    let r = received.lock().map_err(|_| "poisoned")?;
    let end = r.fixes.last().map_or(t0, |f| f.0);
    let mut mismatches = 0;
    let mut latencies_ms = Vec::with_capacity(r.fixes.len());
    for (at, f) in &r.fixes {
        match offline.get(&f.epoch) {
            Some((o, log)) => {
                // Bytes, not `==`: unmeasured residuals are NaN.
                if to_cdr(o)? != to_cdr(f)? {
                    if mismatches == 0 {
                        eprintln!(
                            "node_load: first fix unlike solve's:\n node: {f:?}\nsolve: {o:?}"
                        );
                    }
                    mismatches += 1;
                }
                if let Some(p) = published.get(log) {
                    let ms = at.saturating_duration_since(*p).as_secs_f64() * 1e3;
                    if std::env::var_os("NODE_LOAD_TRACE").is_some() && ms > 1.0 {
                        eprintln!(
                            "slow fix {:?}: {ms:.3} ms, published at {:.3} s",
                            f.epoch,
                            p.saturating_duration_since(t0).as_secs_f64()
                        );
                    }
                    latencies_ms.push(ms);
                }
            }
            None => {
                eprintln!(
                    "node_load: the node's fix at {:?} is not one of solve's",
                    f.epoch
                );
                mismatches += 1
            }
        }
    }
    if r.fixes.len() + 2 < expected {
        eprintln!(
            "node_load: the node published {} fixes, solve {expected}",
            r.fixes.len()
        );
        mismatches += expected - 2 - r.fixes.len();
    }
    drop(p);
    drop(set_pub);
    drop(node);
    drop(ctx);
    Ok(NodeRun {
        elapsed_s: end.saturating_duration_since(t0).as_secs_f64(),
        publish_s,
        fixes: r.fixes.len(),
        mismatches,
        node_arrivals: r.arrivals_total,
        latencies_ms,
        service_ms,
    })
}
