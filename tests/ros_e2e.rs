//! End to end over DDS: `replay` of a bag → `node` → `record`; the recorded
//! fixes equal the offline solve of the same bag with the same parameters
//! (trailing window), bit for bit. Proves that the DDS path and the offline
//! path are one computation.
//!
//! NETWORK SAFETY: every DDS process runs inside a private network namespace
//! that has only `lo` (the test re-executes itself under `unshare -n`, which
//! needs root), and in loopback-only mode. It refuses to run otherwise.

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use pulsar_nav::bag::BagReader;
use pulsar_nav::msg::{DiagnosticArray, NavFix, Odometry, PoseWithCovarianceStamped, RosMessage};
use pulsar_nav::ros::args::load_params_file;
use pulsar_nav::ros::context::{network_interfaces, only_loopback_interface};
use pulsar_nav::ros::fixture::write_fixture;
use pulsar_nav::ros::offline::solve_bag;

const BIN: &str = env!("CARGO_BIN_EXE_pulsar-nav");

/// True: run the test body here (a private namespace with only `lo`).
/// False: the test was re-executed in one and passed there.
fn in_private_netns(test: &str) -> bool {
    if only_loopback_interface() {
        return true;
    }
    if std::env::var("PULSAR_NAV_IN_NETNS").as_deref() == Ok("1") {
        panic!(
            "refusing to open DDS sockets: this network namespace has {:?}, not only lo",
            network_interfaces()
        );
    }
    let exe = std::env::current_exe().expect("test executable path");
    let st = Command::new("unshare")
        .args(["-n", "sh", "-c", "ip link set lo up && exec \"$0\" \"$@\""])
        .arg(exe)
        .args(["--exact", test, "--nocapture", "--test-threads=1"])
        .env("PULSAR_NAV_IN_NETNS", "1")
        .status()
        .expect("running `unshare -n` (needs root and util-linux): DDS tests only run in a private network namespace");
    assert!(
        st.success(),
        "the test failed inside its network namespace (see above)"
    );
    false
}

fn spawn(dir: &Path, log: &str, args: &[&str]) -> Child {
    let f = std::fs::File::create(dir.join(log)).unwrap();
    Command::new(BIN)
        .args(args)
        .current_dir(dir)
        .env("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
        .env("ROS_DOMAIN_ID", "17")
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

#[test]
fn replay_node_record_equals_offline_solve() {
    if !in_private_netns("replay_node_record_equals_offline_solve") {
        return;
    }
    let dir = workdir("ros-e2e");
    let (_, n_offline) = write_fixture(&dir, 60.0).unwrap();
    let node = spawn(
        &dir,
        "node.log",
        &["node", "--ros-args", "--params-file", "params.yaml"],
    );
    let rec = spawn(
        &dir,
        "record.log",
        &[
            "record",
            "--localhost-only",
            "-o",
            "rec.mcap",
            "/pulsar_nav/fix_detail",
            "/pulsar_nav/fix",
            "/pulsar_nav/odom",
            "/diagnostics",
        ],
    );
    let st = Command::new(BIN)
        .args([
            "replay",
            "arrivals.mcap",
            "--fast",
            "--wait-s",
            "20",
            "--localhost-only",
        ])
        .current_dir(&dir)
        .env("ROS_DOMAIN_ID", "17")
        .status()
        .unwrap();
    assert!(st.success(), "replay failed");
    std::thread::sleep(Duration::from_millis(2500));
    signal(&rec, "-INT");
    wait_ok(rec, "record", &dir, "record.log");
    signal(&node, "-TERM");
    wait_ok(node, "node", &dir, "node.log");

    let params = load_params_file(&dir.join("params.yaml"), "/pulsar_nav").unwrap();
    let offline: Vec<_> = solve_bag(&dir.join("arrivals.mcap"), &params, &dir)
        .unwrap()
        .into_iter()
        .filter_map(|a| a.result.ok())
        .collect();
    assert_eq!(offline.len(), n_offline);

    let r = BagReader::open(dir.join("rec.mcap")).unwrap();
    let (mut fixes, mut poses, mut odoms, mut diags) = (vec![], vec![], vec![], vec![]);
    for m in r.messages() {
        let m = m.unwrap();
        match m.channel.schema_name.as_str() {
            NavFix::TYPE_NAME => fixes.push(m.decode::<NavFix>().unwrap()),
            PoseWithCovarianceStamped::TYPE_NAME => {
                poses.push(m.decode::<PoseWithCovarianceStamped>().unwrap())
            }
            Odometry::TYPE_NAME => odoms.push(m.decode::<Odometry>().unwrap()),
            DiagnosticArray::TYPE_NAME => diags.push(m.decode::<DiagnosticArray>().unwrap()),
            _ => {}
        }
    }
    // Trailing alignment: every offline epoch is ready live except, at
    // most, the last one (offline `finish` flushes it at the end of data).
    assert!(
        fixes.len() + 1 >= offline.len() && fixes.len() <= offline.len(),
        "node published {} fixes, offline solve has {}",
        fixes.len(),
        offline.len()
    );
    let rel = |a: f64, b: f64| (a - b).abs() / b.abs().max(1e-300);
    for (live, off) in fixes.iter().zip(&offline) {
        let e = live.epoch.to_clock_time().unwrap();
        assert_eq!(e, off.epoch, "fix epochs differ");
        for (a, b) in [
            (live.x, off.event.pos_m.x),
            (live.y, off.event.pos_m.y),
            (live.z, off.event.pos_m.z),
            (live.vx, off.velocity_mps.x),
            (live.vy, off.velocity_mps.y),
            (live.vz, off.velocity_mps.z),
            (live.gdop, off.dops.gdop),
            (live.chi2, off.chi2),
        ] {
            assert!(
                a == b || rel(a, b) <= 1e-9,
                "live {a} vs offline {b} at epoch {e}"
            );
            assert_eq!(
                a.to_bits(),
                b.to_bits(),
                "not bit-identical at epoch {e}: {a} vs {b}"
            );
        }
        let t = live.t.seconds_dd() - off.event.t_s();
        assert!(
            t.to_f64().abs() <= 1e-15,
            "coordinate time differs by {} s",
            t.to_f64()
        );
        for i in 0..4 {
            for j in 0..4 {
                assert_eq!(live.covariance[4 * i + j], off.covariance[(i, j)]);
            }
        }
        assert_eq!(live.sources.len(), 6);
    }
    // The pose and odometry carry the same position, the stamp is the
    // measurement epoch mapped to ROS time (bag clock zero = t0).
    assert_eq!(poses.len(), fixes.len());
    assert_eq!(odoms.len(), fixes.len());
    for ((p, o), f) in poses.iter().zip(&odoms).zip(&fixes) {
        assert_eq!(p.pose.pose.position.x, f.x);
        assert_eq!(o.pose.pose.position.z, f.z);
        assert_eq!(o.twist.twist.linear.x, f.vx);
        assert_eq!(p.pose.covariance[0], f.covariance[5]);
        assert_eq!(
            p.pose.covariance[21], -1.0,
            "orientation marked not estimated"
        );
        assert_eq!(p.header.stamp, f.header.stamp);
        let epoch_ns = f.epoch.sec * 1_000_000_000 + (f.epoch.attos / 1_000_000_000) as i64;
        assert_eq!(
            f.header.stamp.as_nanos(),
            1_750_000_000_000_000_000 + epoch_ns
        );
        assert_eq!(o.child_frame_id, "receiver");
        assert_eq!(p.header.frame_id, "icrs");
    }
    assert!(!diags.is_empty(), "no /diagnostics recorded");
    let last = diags.last().unwrap();
    let fix = last
        .status
        .iter()
        .find(|s| s.name == "pulsar_nav: fix")
        .expect("fix status");
    let val = |k: &str| {
        fix.values
            .iter()
            .find(|v| v.key == k)
            .map(|v| v.value.clone())
    };
    assert_eq!(val("sources_used").as_deref(), Some("6"));
    assert!(val("gdop").unwrap().parse::<f64>().unwrap() > 1.0);
    let names: Vec<&str> = last.status.iter().map(|s| s.name.as_str()).collect();
    assert_eq!(
        names,
        [
            "pulsar_nav: fix",
            "pulsar_nav: sources",
            "pulsar_nav: input",
            "pulsar_nav: frame"
        ]
    );
}
