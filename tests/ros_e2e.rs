//! End to end over DDS, for each committed bag in `bags/`: `replay` →
//! `node` → `record`. The node has no `sources.*` parameters, so it takes
//! the null frame from the bag's SourceSet (replayed latched on
//! `/source_set`), as `solve` does. The recorded `~/fix_detail` (NavFix) and
//! `~/fix` (PoseWithCovarianceStamped) messages are **byte for byte** the
//! ones the offline `solve` ([`pulsar_nav::offline::solve::solve_bag`]) of
//! the same bag with the same parameter file (trailing window) writes,
//! stamps included; the live run may lack only the last epoch(s), which
//! `solve` flushes at the end of the data. Proves that the DDS path and the
//! offline path are one computation.
//!
//! NETWORK SAFETY: every DDS process runs inside a private network namespace
//! that has only `lo` (the test re-executes itself under `unshare -n`, which
//! needs root), and in loopback-only mode. It refuses to run otherwise.

mod common;

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use common::netns::in_private_netns;
use pulsar_nav::bag::{BagMessage, BagReader};
use pulsar_nav::msg::{DiagnosticArray, NavFix, Odometry, PoseWithCovarianceStamped, RosMessage};
use pulsar_nav::offline::solve::{solve_bag, SolveOptions};
use pulsar_nav::params::{load_params_file, nav_setup, NODE_NAME};

const BIN: &str = env!("CARGO_BIN_EXE_pulsar-nav");

fn spawn(dir: &Path, domain: u16, log: &str, args: &[&str]) -> Child {
    let f = std::fs::File::create(dir.join(log)).unwrap();
    Command::new(BIN)
        .args(args)
        .current_dir(dir)
        .env("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
        .env("ROS_DOMAIN_ID", domain.to_string())
        .stdout(Stdio::null())
        .stderr(f)
        .spawn()
        .expect("spawn pulsar-nav")
}

fn signal(child: &Child, sig: &str) {
    let st = Command::new("kill")
        .args([sig, &child.id().to_string()])
        .status()
        .unwrap();
    assert!(st.success());
}

fn wait_ok(mut child: Child, what: &str, dir: &Path, log: &str) {
    let deadline = Instant::now() + Duration::from_secs(20);
    loop {
        if let Some(st) = child.try_wait().unwrap() {
            let text = std::fs::read_to_string(dir.join(log)).unwrap_or_default();
            assert!(st.success(), "{what} exited with {st}:\n{text}");
            return;
        }
        if Instant::now() > deadline {
            let _ = child.kill();
            panic!("{what} did not shut down within 20 s of the signal");
        }
        std::thread::sleep(Duration::from_millis(50));
    }
}

fn workdir(name: &str) -> PathBuf {
    let d = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(name);
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn bag(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("bags")
        .join(format!("{name}.mcap"))
}

/// The messages of `schema` in a bag, in log order.
fn messages(path: &Path, schema: &str) -> Vec<BagMessage> {
    BagReader::open(path)
        .unwrap()
        .messages()
        .map(Result::unwrap)
        .filter(|m| m.channel.schema_name == schema)
        .collect()
}

/// How many messages of `schema` the recorder has flushed so far to
/// `rec.mcap.partial` in `dir` (it flushes at least once a second), up to
/// the first unreadable record (0 before the file exists).
fn recorded_so_far(dir: &Path, schema: &str) -> usize {
    let Ok(reader) = BagReader::open(dir.join("rec.mcap.partial")) else {
        return 0;
    };
    reader
        .messages()
        .tolerate_unfinished()
        .map_while(Result::ok)
        .filter(|m| m.channel.schema_name == schema)
        .count()
}

/// Waits until the recorder in `dir` has flushed at least `want` messages
/// of each (schema, count); panics after 120 s (a hang guard, not a pace).
fn wait_for(dir: &Path, want: &[(&str, usize)], when: &str) {
    let deadline = Instant::now() + Duration::from_secs(120);
    while !want
        .iter()
        .all(|&(schema, n)| recorded_so_far(dir, schema) >= n)
    {
        if Instant::now() > deadline {
            let got: Vec<(&str, usize)> = want
                .iter()
                .map(|&(schema, _)| (schema, recorded_so_far(dir, schema)))
                .collect();
            panic!("the recorder had {got:?} of {want:?} 120 s {when}");
        }
        std::thread::sleep(Duration::from_millis(200));
    }
}

/// Whether the node's parameter file in `dir` sets `use_sim_time` (its
/// diagnostics then wait for the replayed clock).
fn use_sim_time(dir: &Path) -> bool {
    std::fs::read_to_string(dir.join("params.yaml")).is_ok_and(|p| p.contains("use_sim_time: true"))
}

/// Runs the node (with `params.yaml` in `dir`) and `record` of `topics` to
/// `rec.mcap` (and, when it records `/diagnostics`, waits for the first
/// one), replays `replay_args`, waits until the recorder has flushed
/// at least `want` messages of each (schema, count) (at most 120 s: a hang
/// guard, not a pace; a fixed wait raced a slow or loaded machine), lets
/// the last messages settle for `settle_ms`, then stops record (SIGINT)
/// and the node (SIGTERM), both of which must exit 0.
fn live_run(
    dir: &Path,
    domain: u16,
    topics: &[&str],
    replay_args: &[&str],
    want: &[(&str, usize)],
    settle_ms: u64,
) {
    let node = spawn(
        dir,
        domain,
        "node.log",
        &["node", "--ros-args", "--params-file", "params.yaml"],
    );
    let mut rec_args = vec!["record", "--localhost-only", "-o", "rec.mcap"];
    rec_args.extend_from_slice(topics);
    let rec = spawn(dir, domain, "record.log", &rec_args);
    if topics.contains(&"/diagnostics") && !use_sim_time(dir) {
        // The node's 1 Hz diagnostics in the recorder's file: the two have
        // discovered each other, so the first fixes are not published
        // before the recorder listens (its outputs are volatile).
        wait_for(dir, &[(DiagnosticArray::TYPE_NAME, 1)], "before the replay");
    }
    let st = Command::new(BIN)
        .arg("replay")
        .args(replay_args)
        .args(["--wait-s", "20", "--localhost-only"])
        .current_dir(dir)
        .env("ROS_DOMAIN_ID", domain.to_string())
        .status()
        .unwrap();
    assert!(st.success(), "replay {replay_args:?} failed");
    wait_for(dir, want, "after the replay ended");
    std::thread::sleep(Duration::from_millis(settle_ms));
    signal(&rec, "-INT");
    wait_ok(rec, "record", dir, "record.log");
    signal(&node, "-TERM");
    wait_ok(node, "node", dir, "node.log");
}

/// replay BAG → node (parameter file `solver`, no sources) → record, and
/// the comparison with `solve` (see the module docs).
fn replay_node_record(name: &str, domain: u16, solver: &str) {
    replay_node_record_with(
        name,
        domain,
        &format!("{NODE_NAME}:\n  ros__parameters:\n    solver:\n{solver}"),
    );
}

/// [`replay_node_record`] with the whole parameter file `params`.
fn replay_node_record_with(name: &str, domain: u16, params: &str) {
    let dir = workdir(&format!("ros-e2e-{name}"));
    std::fs::write(dir.join("params.yaml"), params).unwrap();
    let input = bag(name);
    // solve first: its fix count is what the live run waits for.
    let setup = nav_setup(&load_params_file(dir.join("params.yaml"), NODE_NAME).unwrap()).unwrap();
    let opts = SolveOptions {
        setup,
        skip_unknown: false,
    };
    solve_bag(&input, &dir.join("offline.mcap"), &opts, &mut |_, _| {}).unwrap();
    let off = dir.join("offline.mcap");
    // Trailing alignment: every epoch but the last one(s) is ready live.
    let want: Vec<(&str, usize)> = [NavFix::TYPE_NAME, PoseWithCovarianceStamped::TYPE_NAME]
        .into_iter()
        .map(|schema| (schema, messages(&off, schema).len().saturating_sub(2)))
        .collect();

    let started = Instant::now();
    live_run(
        &dir,
        domain,
        &[
            "/pulsar_nav/fix_detail",
            "/pulsar_nav/fix",
            "/pulsar_nav/odom",
            "/diagnostics",
        ],
        &[input.to_str().unwrap(), "--fast"],
        &want,
        2500,
    );
    let live_s = started.elapsed().as_secs_f64();

    let rec = dir.join("rec.mcap");
    for schema in [NavFix::TYPE_NAME, PoseWithCovarianceStamped::TYPE_NAME] {
        let live = messages(&rec, schema);
        let offline = messages(&off, schema);
        eprintln!(
            "{name}: {schema}: node {} / solve {} ({live_s:.1} s live)",
            live.len(),
            offline.len()
        );
        assert!(!offline.is_empty());
        // Trailing alignment: every epoch but the last one(s) is ready live.
        assert!(
            live.len() <= offline.len() && live.len() + 2 >= offline.len(),
            "{name}: the node published {} {schema}, solve wrote {}",
            live.len(),
            offline.len()
        );
        for (k, (a, b)) in live.iter().zip(&offline).enumerate() {
            if a.data != b.data {
                panic!(
                    "{name}: {schema} #{k} differs:\n node: {:?}\nsolve: {:?}",
                    a.decode_known().unwrap(),
                    b.decode_known().unwrap()
                );
            }
        }
    }
    // Numbers, to 1e-9 relative, as well as bytes (the task's own words).
    let live: Vec<NavFix> = messages(&rec, NavFix::TYPE_NAME)
        .iter()
        .map(|m| m.decode().unwrap())
        .collect();
    let offline: Vec<NavFix> = messages(&off, NavFix::TYPE_NAME)
        .iter()
        .map(|m| m.decode().unwrap())
        .collect();
    let rel = |a: f64, b: f64| (a - b).abs() / b.abs().max(1e-300);
    for (l, o) in live.iter().zip(&offline) {
        assert_eq!(l.epoch, o.epoch);
        for (a, b) in [
            (l.x, o.x),
            (l.y, o.y),
            (l.z, o.z),
            (l.vx, o.vx),
            (l.gdop, o.gdop),
        ] {
            assert!(a == b || rel(a, b) <= 1e-9, "{name}: {a} vs {b}");
        }
    }
    // Odometry: the fix's pose, the NavFix velocity, the documented frames.
    let odoms: Vec<Odometry> = messages(&rec, Odometry::TYPE_NAME)
        .iter()
        .map(|m| m.decode().unwrap())
        .collect();
    let poses: Vec<PoseWithCovarianceStamped> =
        messages(&rec, PoseWithCovarianceStamped::TYPE_NAME)
            .iter()
            .map(|m| m.decode().unwrap())
            .collect();
    assert_eq!(odoms.len(), poses.len());
    let valid: Vec<&NavFix> = live
        .iter()
        .filter(|f| f.status != NavFix::INVALID)
        .collect();
    for ((o, p), f) in odoms.iter().zip(&poses).zip(&valid) {
        assert_eq!(o.header, p.header);
        assert_eq!(o.pose, p.pose);
        assert_eq!(o.child_frame_id, "receiver");
        assert_eq!(
            [
                o.twist.twist.linear.x,
                o.twist.twist.linear.y,
                o.twist.twist.linear.z
            ],
            [f.vx, f.vy, f.vz]
        );
        assert!(o.twist.covariance[0] > 0.0);
        assert_eq!(
            o.twist.covariance[21], -1.0,
            "angular velocity not estimated"
        );
        assert_eq!(p.pose.covariance[21], -1.0, "orientation not estimated");
    }

    let diags: Vec<DiagnosticArray> = messages(&rec, DiagnosticArray::TYPE_NAME)
        .iter()
        .map(|m| m.decode().unwrap())
        .collect();
    let last = diags.last().expect("no /diagnostics recorded");
    let names: Vec<&str> = last.status.iter().map(|s| s.name.as_str()).collect();
    let mut want = vec![
        "pulsar_nav: fix",
        "pulsar_nav: sources",
        "pulsar_nav: input",
        "pulsar_nav: frame",
        "pulsar_nav: clock",
    ];
    let filter = params.contains("method: filter");
    if filter {
        want.push("pulsar_nav: filter");
    }
    assert_eq!(names, want);
    let frame = &last.status[3];
    assert!(
        frame.message.contains("SourceSet")
            || frame.values.iter().any(|v| v.value.contains("SourceSet")),
        "the frame task says where the frame came from: {frame:?}"
    );
    if filter {
        // One TOA per dwell: a filter fix uses the one source heard since
        // the previous fix; the filter task counts every arrival used.
        let f = &last.status[5];
        let get = |k: &str| f.values.iter().find(|v| v.key == k).unwrap().value.clone();
        let used: u64 = get("used").parse().unwrap();
        let sum: u64 = live
            .iter()
            .map(|x| x.sources.iter().filter(|s| s.used).count() as u64)
            .sum();
        assert!(used >= sum && used > 0, "{f:?}");
        assert_eq!(get("resets"), "0", "{f:?}");
        return;
    }
    let n_sources = offline[0].sources.len().to_string();
    let used = last.status[0]
        .values
        .iter()
        .find(|v| v.key == "sources_used")
        .map(|v| v.value.clone());
    assert_eq!(used.as_deref(), Some(n_sources.as_str()));
}

#[test]
fn rest_1ns_replay_node_record_equals_offline_solve() {
    if !in_private_netns("rest_1ns_replay_node_record_equals_offline_solve") {
        return;
    }
    replay_node_record(
        "rest_1ns",
        17,
        "      method: window\n      window_s: 10.0\n      degree: 1\n      alignment: trailing\n      fix_interval_s: 1.0\n",
    );
}

#[test]
fn parkes_1us_replay_node_record_equals_offline_solve() {
    if !in_private_netns("parkes_1us_replay_node_record_equals_offline_solve") {
        return;
    }
    replay_node_record(
        "parkes_1us",
        18,
        "      method: window\n      window_s: 10.0\n      degree: 2\n      alignment: trailing\n      fix_interval_s: 1.0\n",
    );
}

#[test]
fn leo_dropouts_replay_node_record_equals_offline_solve() {
    if !in_private_netns("leo_dropouts_replay_node_record_equals_offline_solve") {
        return;
    }
    replay_node_record(
        "leo_dropouts",
        19,
        "      method: window\n      window_s: 20.0\n      degree: 2\n      alignment: trailing\n      fix_interval_s: 5.0\n",
    );
}

#[test]
fn helio_sun_replay_node_record_equals_offline_solve() {
    if !in_private_netns("helio_sun_replay_node_record_equals_offline_solve") {
        return;
    }
    // The bag declares the Sun's delay: the node must apply it as solve does.
    replay_node_record(
        "helio_sun",
        21,
        "      method: window\n      window_s: 600.0\n      degree: 2\n      alignment: trailing\n      fix_interval_s: 60.0\n",
    );
}

#[test]
fn lunar_beacons_replay_node_record_equals_offline_solve() {
    if !in_private_netns("lunar_beacons_replay_node_record_equals_offline_solve") {
        return;
    }
    // Four beacons on lunar orbits: the node takes their world-lines from
    // the bag's SourceSet and must solve them as solve does.
    replay_node_record(
        "lunar",
        22,
        "      method: window\n      window_s: 10.0\n      degree: 4\n      alignment: trailing\n      fix_interval_s: 10.0\n",
    );
}

#[test]
fn xnav_iss_filter_replay_node_record_equals_offline_solve() {
    if !in_private_netns("xnav_iss_filter_replay_node_record_equals_offline_solve") {
        return;
    }
    // The orbit filter (solver.method filter) on one TOA per dwell, with the
    // bag's own parameter file (initial state 10 km, 1 m/s off the truth).
    let params = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("bags/xnav_iss_filter.yaml"),
    )
    .unwrap();
    replay_node_record_with("xnav_iss", 23, &params);
}

/// `use_sim_time` with `/clock` from `replay --clock`: the node's own
/// stamps (its diagnostics) follow the bag's clock, not the wall clock.
#[test]
fn use_sim_time_follows_replayed_clock() {
    if !in_private_netns("use_sim_time_follows_replayed_clock") {
        return;
    }
    let dir = workdir("ros-e2e-sim-time");
    std::fs::write(
        dir.join("params.yaml"),
        format!(
            "{NODE_NAME}:\n  ros__parameters:\n    use_sim_time: true\n    solver:\n      method: octet\n      fix_interval_s: 0.5\n"
        ),
    )
    .unwrap();
    // 30 s of bag at 5x: about 6 s of wall time, /clock at the bag's times.
    live_run(
        &dir,
        20,
        &["/diagnostics", "/clock"],
        &[bag("rest_1ns").to_str().unwrap(), "--rate", "5", "--clock"],
        &[(DiagnosticArray::TYPE_NAME, 2)],
        1500,
    );
    let diags: Vec<DiagnosticArray> = messages(&dir.join("rec.mcap"), DiagnosticArray::TYPE_NAME)
        .iter()
        .map(|m| m.decode().unwrap())
        .collect();
    assert!(diags.len() >= 2, "only {} diagnostics", diags.len());
    // The bag's clock runs from ~0 to 30 s; wall time would be ~1.7e9 s.
    let stamps: Vec<f64> = diags
        .iter()
        .map(|d| d.header.stamp.sec as f64 + d.header.stamp.nanosec as f64 * 1e-9)
        .collect();
    let sim = stamps
        .iter()
        .filter(|&&s| (0.0..=31.0).contains(&s))
        .count();
    assert!(
        sim >= 2 && stamps.iter().all(|&s| s < 1.0e6),
        "diagnostics stamps do not follow /clock: {stamps:?}"
    );
}
