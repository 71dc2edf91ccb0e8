//! Crash-safe recording over DDS (issue 9): `replay` (paced) → `record`;
//! the recorder is SIGKILLed mid-stream. It leaves `rec.mcap.partial` and
//! no `rec.mcap`; `recover` finishes it; what it holds is exactly a prefix
//! of what was sent, short by at most about one second of wall time; and
//! `solve` works on it.
//!
//! NETWORK SAFETY: runs only in a private network namespace with only `lo`
//! (re-executes itself under `unshare -n`), loopback-only DDS.

mod common;

use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use common::netns::in_private_netns;
use pulsar_nav::bag::BagReader;
use pulsar_nav::msg::{NavFix, PulseArrival, RosMessage};

const BIN: &str = env!("CARGO_BIN_EXE_pulsar-nav");
/// Replay pace: the 30 s bag takes 6 s of wall time.
const RATE: f64 = 5.0;
/// Wall seconds from the first publication to the SIGKILL.
const KILL_AFTER_S: f64 = 3.0;
/// The recorder flushes a chunk at least every second of wall time.
const FLUSH_S: f64 = 1.0;
/// Transport and scheduling slack on a loaded 2-core machine, s.
const SLACK_S: f64 = 0.5;

fn workdir(name: &str) -> PathBuf {
    let d = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(name);
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// (log time, payload) of every PulseArrival of a bag, in log order.
fn arrivals(p: &Path) -> Vec<(u64, Vec<u8>)> {
    BagReader::open(p)
        .unwrap()
        .messages()
        .map(Result::unwrap)
        .filter(|m| m.channel.schema_name == PulseArrival::TYPE_NAME)
        .map(|m| (m.log_time_ns, m.data.to_vec()))
        .collect()
}

fn run(dir: &Path, args: &[&str]) -> (bool, String) {
    let out = Command::new(BIN)
        .args(args)
        .current_dir(dir)
        .output()
        .unwrap();
    (
        out.status.success(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

#[test]
fn sigkilled_recorder_loses_at_most_a_second_over_dds() {
    if !in_private_netns("sigkilled_recorder_loses_at_most_a_second_over_dds") {
        return;
    }
    let dir = workdir("record-kill-dds");
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("bags/rest_1ns.mcap");
    let env = [
        ("ROS_DOMAIN_ID", "61"),
        ("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST"),
    ];
    let rec_log = std::fs::File::create(dir.join("record.log")).unwrap();
    let mut rec = Command::new(BIN)
        .args([
            "record",
            "--localhost-only",
            "-o",
            "rec.mcap",
            "/pulse_arrivals@pulsar_nav_msgs/msg/PulseArrival",
            "/source_set@pulsar_nav_msgs/msg/SourceSet",
        ])
        .current_dir(&dir)
        .envs(env)
        .stdout(Stdio::null())
        .stderr(rec_log)
        .spawn()
        .unwrap();
    let mut replay = Command::new(BIN)
        .arg("replay")
        .arg(&src)
        .args([
            "--rate",
            &RATE.to_string(),
            "--wait-s",
            "20",
            "--localhost-only",
        ])
        .current_dir(&dir)
        .envs(env)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // The replay says when it starts publishing.
    let err = replay.stderr.take().unwrap();
    let (tx, rx) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        for line in BufReader::new(err).lines().map_while(Result::ok) {
            if line.contains("[replay]: replaying") {
                let _ = tx.send(Instant::now());
            }
        }
    });
    let started = rx
        .recv_timeout(Duration::from_secs(40))
        .expect("replay never started publishing");
    std::thread::sleep(Duration::from_secs_f64(KILL_AFTER_S));
    rec.kill().unwrap(); // SIGKILL
    let killed = started.elapsed().as_secs_f64();
    rec.wait().unwrap();
    // The replay's messages went out at a known pace; its end is not needed
    // (a dead Reliable reader holds it up until RustDDS drops the reader's
    // participant at its 50-s lease, which issue 9 leaves open).
    replay.kill().unwrap();
    replay.wait().unwrap();

    let partial = dir.join("rec.mcap.partial");
    assert!(
        partial.exists(),
        "the killed recorder left no rec.mcap.partial"
    );
    assert!(
        !dir.join("rec.mcap").exists(),
        "a killed recording was renamed as finished"
    );
    let (ok, err) = run(&dir, &["recover", "rec.mcap.partial", "-o", "rec.mcap"]);
    assert!(ok, "recover failed: {err}");
    let got = arrivals(&dir.join("rec.mcap"));
    let sent = arrivals(&src);
    // Exactly a prefix of what was sent (Reliable, in order).
    let payloads = |v: &[(u64, Vec<u8>)]| v.iter().map(|m| m.1.clone()).collect::<Vec<_>>();
    assert_eq!(
        payloads(&got),
        payloads(&sent[..got.len()]),
        "the recovered arrivals are not a prefix of the replayed ones"
    );
    // Paced replay: message k went out (log_k - log_0) / RATE after the start.
    let log0 = sent[0].0;
    let sent_by = |wall_s: f64| {
        sent.iter()
            .filter(|m| (m.0 - log0) as f64 * 1e-9 / RATE <= wall_s)
            .count()
    };
    let at_kill = sent_by(killed);
    let floor = sent_by(killed - FLUSH_S - SLACK_S);
    eprintln!(
        "killed after {killed:.2} s: {at_kill} sent, {} recovered (floor {floor}, {} per wall s)",
        got.len(),
        sent_by(1.0)
    );
    assert!(
        got.len() >= floor && got.len() <= at_kill + sent_by(SLACK_S),
        "recovered {} arrivals; by the kill {at_kill} were sent, and at most {FLUSH_S} s of them may be lost",
        got.len()
    );
    // And solve works on what remains.
    let (ok, err) = run(&dir, &["solve", "rec.mcap", "-o", "fixes.mcap"]);
    assert!(ok, "solve of the recovered bag failed: {err}");
    let fixes = BagReader::open(dir.join("fixes.mcap"))
        .unwrap()
        .messages()
        .map(Result::unwrap)
        .filter(|m| m.channel.schema_name == NavFix::TYPE_NAME)
        .count();
    assert!(
        fixes >= 5,
        "solve made only {fixes} fixes of the recovered bag"
    );
}
