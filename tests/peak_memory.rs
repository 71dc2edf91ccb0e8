//! Peak memory of `solve` and of the node on the crafted inputs of issue 9,
//! each at or below 200 MB (on main a far-future clock took `solve` to
//! 4.3 GB and the node to 3.5 GB in 8 s, a 1e-6 s fix interval wrote 725 MB
//! in 60 s).
//!
//! Each measurement runs in a child process, this test binary re-run in a
//! child mode (`PULSAR_NAV_PEAK_CHILD`), so that nothing of this process
//! counts: a spawned child's `ru_maxrss` starts at its spawner's resident
//! set (Linux carries the old memory's peak across `exec`), and this
//! process holds the crafted bags. In `spawn` mode the child runs
//! `pulsar-nav` and reaps it with `wait4`, whose `ru_maxrss` is then the
//! binary's own peak (or the small child's, if larger); in `node` mode it
//! feeds a bag to the node's state machine as its subscriptions would,
//! without DDS, and reads its own `VmHWM`.

mod common;

use std::collections::HashMap;
use std::fs::File;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

use pulsar_nav::bag::{BagReader, BagWriter, KnownMessage, WriterOptions};
use pulsar_nav::msg::nav::{ClockReading, PulseArrival};
use pulsar_nav::msg::{to_cdr, DiagnosticArray, DiagnosticStatus, Time};
use pulsar_nav::params::{ParamMap, ParamValue};
use pulsar_nav::ros::node::state::{Effect, Names, NodeState};
use pulsar_nav::ros::params::ParamStore;
use pulsar_nav::timing::load::read_text;

const BIN: &str = env!("CARGO_BIN_EXE_pulsar-nav");
const LIMIT_KB: i64 = 200 * 1000;

/// `struct rusage` of Linux (x86_64 and aarch64): two timevals, then 14
/// longs of which the first is `ru_maxrss` (KiB).
#[repr(C)]
struct Rusage {
    utime: [i64; 2],
    stime: [i64; 2],
    maxrss: i64,
    rest: [i64; 13],
}

extern "C" {
    fn wait4(pid: i32, status: *mut i32, options: i32, rusage: *mut Rusage) -> i32;
}

/// The child-mode switch, its arguments (separated by `SEP`), and the
/// test the child runs (each test first hands over to the child mode).
const CHILD: &str = "PULSAR_NAV_PEAK_CHILD";
const CHILD_ARGS: &str = "PULSAR_NAV_PEAK_ARGS";
const SEP: char = '\u{1f}';
const CHILD_TEST: &str = "solve_stays_under_200_mb_on_every_crafted_input";

/// Runs this binary in child `mode` with `args`; returns the payload of its
/// stdout line that starts with `marker`.
fn in_child(mode: &str, args: &[String], marker: &str) -> String {
    let out = Command::new(std::env::current_exe().unwrap())
        .args(["--exact", CHILD_TEST, "--nocapture", "--test-threads", "1"])
        .env(CHILD, mode)
        .env(CHILD_ARGS, args.join(&SEP.to_string()))
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    text.lines()
        .find_map(|l| l.split_once(marker).map(|(_, rest)| rest))
        .unwrap_or_else(|| {
            let err = String::from_utf8_lossy(&out.stderr);
            let tail = &err[err.len().saturating_sub(3000)..];
            panic!("the {mode} child {args:?} printed no {marker:?} line: {text}\n{tail}")
        })
        .to_string()
}

/// In a child process: does the child's job and returns true.
fn as_child() -> bool {
    let args = || -> Vec<String> {
        let a = std::env::var(CHILD_ARGS).unwrap_or_default();
        a.split(SEP).map(String::from).collect()
    };
    match std::env::var(CHILD).as_deref() {
        Ok("spawn") => {
            let a = args();
            let mut cmd = Command::new(BIN);
            cmd.args(&a[1..])
                .stdout(Stdio::null())
                .stderr(File::create(&a[0]).unwrap());
            let (code, kib) = reaped(&mut cmd);
            println!("PEAK {code} {kib}");
            true
        }
        Ok("node") => {
            let a = args();
            node_child(&a[0], &a[1]);
            true
        }
        _ => false,
    }
}

/// Runs `pulsar-nav args`, returns (exit code, peak RSS in KiB).
fn peak_kib(args: &[&str]) -> (i32, i64) {
    let (code, kib, _) = peak_kib_logged(args);
    (code, kib)
}

/// Runs `pulsar-nav args`, returns (exit code, peak RSS in KiB, stderr).
fn peak_kib_logged(args: &[&str]) -> (i32, i64, String) {
    let log = tmp("stderr.txt");
    let mut a = vec![log.display().to_string()];
    a.extend(args.iter().map(|s| s.to_string()));
    let line = in_child("spawn", &a, "PEAK ");
    let (code, kib) = line.split_once(' ').unwrap();
    (
        code.parse().unwrap(),
        kib.parse().unwrap(),
        std::fs::read_to_string(&log).unwrap(),
    )
}

/// Runs `cmd`, returns (exit code, peak RSS in KiB). The child is reaped by
/// `wait4`, not `Child::wait` (which gives no rusage).
#[allow(clippy::zombie_processes)]
fn reaped(cmd: &mut Command) -> (i32, i64) {
    let child = cmd.spawn().unwrap();
    let mut status = 0i32;
    let mut ru = Rusage {
        utime: [0; 2],
        stime: [0; 2],
        maxrss: 0,
        rest: [0; 13],
    };
    // SAFETY: `child` is ours and not waited for elsewhere; both pointers
    // are to live locals of the right layout.
    let pid = unsafe { wait4(child.id() as i32, &mut status, 0, &mut ru) };
    assert_eq!(pid, child.id() as i32, "wait4 failed");
    let code = if status & 0x7f == 0 {
        (status >> 8) & 0xff
    } else {
        -(status & 0x7f)
    };
    (code, ru.maxrss)
}

/// A scratch path of this process and test (the tests run in parallel).
fn tmp(name: &str) -> PathBuf {
    let test = std::thread::current()
        .name()
        .unwrap_or("main")
        .replace(|c: char| !c.is_ascii_alphanumeric(), "_");
    let d = std::env::temp_dir().join(format!("pulsar-nav-peak-{}-{test}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d.join(name)
}

fn rest_bag() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("bags/rest_1ns.mcap")
}

/// `bags/rest_1ns.mcap` rewritten with `edit` applied to its k-th arrival.
fn rewritten(dst: &Path, opts: WriterOptions, mut edit: impl FnMut(usize, &mut PulseArrival)) {
    let r = BagReader::open(rest_bag()).unwrap();
    let mut w = BagWriter::create_with(dst, opts).unwrap();
    let mut ids = HashMap::new();
    let mut k = 0;
    for m in r.messages() {
        let m = m.unwrap();
        let cid = *ids
            .entry(m.channel.id)
            .or_insert_with(|| w.add_raw_channel(&m.channel).unwrap());
        let data = if m.channel.schema_name == "pulsar_nav_msgs/msg/PulseArrival" {
            let mut a: PulseArrival = m.decode().unwrap();
            edit(k, &mut a);
            k += 1;
            to_cdr(&a).unwrap()
        } else {
            m.data.clone()
        };
        w.write_raw(cid, m.sequence, m.log_time_ns, m.publish_time_ns, &data)
            .unwrap();
    }
    w.finish().unwrap();
}

fn solve(input: &Path, extra: &[&str]) -> (i32, i64) {
    let (code, kib, _) = solve_logged(input, extra);
    (code, kib)
}

/// `solve`'s exit code, peak RSS (KiB) and stderr.
fn solve_logged(input: &Path, extra: &[&str]) -> (i32, i64, String) {
    let out = tmp("fixes.mcap");
    let _ = std::fs::remove_file(&out);
    let mut args = vec![
        "solve",
        input.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
    ];
    args.extend_from_slice(extra);
    peak_kib_logged(&args)
}

/// The refusal `solve` stops on for a far-ahead arrival.
const QUARANTINED: &str = "beyond input.max_lead_s: quarantined";

/// `bags/rest_1ns.mcap` with its 5000th arrival's clock moved: to
/// `clock.sec` = `sec`, or 1e5 s ahead (`None`).
fn far_ahead_bag(name: &str, sec: Option<i64>) -> PathBuf {
    let p = tmp(&format!("{}.mcap", name.replace(' ', "_")));
    rewritten(&p, WriterOptions::deterministic(), |k, a| {
        if k == 5000 {
            a.clock = match sec {
                Some(s) => ClockReading { sec: s, attos: 0 },
                None => ClockReading {
                    sec: a.clock.sec + 100_000,
                    attos: a.clock.attos,
                },
            };
        }
    });
    p
}

/// `bags/rest_1ns.mcap` without pulse numbers, its clock stepped by +1 s
/// at 15 s (the issue's leap second).
fn stepped_bag() -> PathBuf {
    let p = tmp("step.mcap");
    rewritten(&p, WriterOptions::deterministic(), |_, a| {
        a.has_pulse_number = false;
        a.pulse_number = 0;
        if a.clock.sec >= 15 {
            a.clock.sec += 1;
        }
    });
    p
}

/// The PINT data set's six pulsars (`data/pint/gbt_6h_10s`, flat twin,
/// 1 µs): `import-tim` arguments for `.tim` copies in `dir`, J0437-4715's
/// with one more TOA 10,000 days after its last when `far` (the last TOA's
/// line with the MJD + 10000 and its pulse number moved on by F0 × 10,000
/// days, so only the clock is odd).
fn pint_tims(dir: &Path, far: bool) -> Vec<String> {
    let src = common::pint::set_dir("gbt_6h_10s");
    let mut args = Vec::new();
    for p in common::pint::PULSARS {
        let par = src.join("par").join(format!("{p}.par"));
        let mut text = read_text(&src.join("flat_1us").join(format!("{p}.tim.gz"))).unwrap();
        if far && p == "J0437-4715" {
            let f0: f64 = std::fs::read_to_string(&par)
                .unwrap()
                .lines()
                .find_map(|l| l.strip_prefix("F0 "))
                .and_then(|v| v.split_whitespace().next()?.parse().ok())
                .unwrap();
            let last = text.lines().last().unwrap().to_string();
            let mut f: Vec<String> = last.split_whitespace().map(String::from).collect();
            let (day, frac) = f[2].split_once('.').unwrap();
            f[2] = format!("{}.{frac}", day.parse::<i64>().unwrap() + 10_000);
            let pn: i64 = f.last().unwrap().parse().unwrap();
            *f.last_mut().unwrap() = (pn + (f0 * 864.0e6).round() as i64).to_string();
            if !text.ends_with('\n') {
                text.push('\n');
            }
            text.push_str(&f.join(" "));
            text.push('\n');
        }
        let tim = dir.join(format!("{p}.tim"));
        std::fs::write(&tim, text).unwrap();
        args.extend([
            "--par".to_string(),
            par.display().to_string(),
            "--tim".to_string(),
            tim.display().to_string(),
        ]);
    }
    args
}

/// `import-tim` of [`pint_tims`] into `out`: exit code and peak RSS (KiB).
fn import_pint(out: &Path, far: bool) -> (i32, i64) {
    let dir = tmp(if far { "tim_far" } else { "tim_clean" });
    std::fs::create_dir_all(&dir).unwrap();
    let mut args = vec!["import-tim".to_string()];
    args.extend(pint_tims(&dir, far));
    args.extend(["--propagation", "flat", "-o"].map(String::from));
    args.push(out.display().to_string());
    let args: Vec<&str> = args.iter().map(String::as_str).collect();
    peak_kib(&args)
}

/// The solve settings of `tests/cli_offline.rs` for the PINT set.
const PINT_FLAGS: [&str; 8] = [
    "--method",
    "window",
    "--window-s",
    "600",
    "--degree",
    "2",
    "--fix-interval-s",
    "300",
];

const ISSUE_FLAGS: [&str; 8] = [
    "--method",
    "window",
    "--window-s",
    "2",
    "--degree",
    "1",
    "--fix-interval-s",
    "0.5",
];

#[test]
fn solve_stays_under_200_mb_on_every_crafted_input() {
    if as_child() {
        return;
    }
    let mut report = Vec::new();
    // The reference: the bag as it is.
    let (code, kib) = solve(&rest_bag(), &ISSUE_FLAGS);
    assert_eq!(code, 0);
    report.push(("rest_1ns as is", code, kib));

    // One arrival with clock.sec = 1e15, one 1e5 s ahead.
    for (name, sec) in [
        ("far future 1e15 s", Some(1_000_000_000_000_000i64)),
        ("1e5 s ahead", None),
    ] {
        // `solve` stops on the quarantined arrival, naming it (exit 1).
        let (code, kib, err) = solve_logged(&far_ahead_bag(name, sec), &ISSUE_FLAGS);
        assert_eq!(code, 1, "{name}: {err}");
        assert!(err.contains(QUARANTINED), "{name}: {err}");
        report.push((name, code, kib));
    }

    // A .tim with one TOA 10,000 days after the rest, through import-tim
    // and solve (its clean twin solves).
    for far in [false, true] {
        let name = if far {
            "TOA 10,000 days ahead"
        } else {
            "PINT set as is"
        };
        let bag = tmp(if far { "pint_far.mcap" } else { "pint.mcap" });
        let (code, kib) = import_pint(&bag, far);
        assert_eq!(code, 0, "{name}: import-tim");
        report.push(("import-tim", code, kib));
        let (code, kib, err) = solve_logged(&bag, &PINT_FLAGS);
        if far {
            assert_eq!(code, 1, "{name}: {err}");
            assert!(
                err.contains(QUARANTINED)
                    && err.contains("J0437-4715")
                    && err.contains("864000000"),
                "{name}: {err}"
            );
        } else {
            assert_eq!(code, 0, "{name}: {err}");
        }
        report.push((name, code, kib));
    }

    // The clock step of the issue, counted pulses.
    let (code, kib) = solve(&stepped_bag(), &ISSUE_FLAGS);
    assert_eq!(code, 0);
    report.push(("counted, +1 s at 15 s", code, kib));

    // A microsecond fix grid (inside the documented range).
    let (code, kib) = solve(
        &rest_bag(),
        &[
            "--method",
            "window",
            "--window-s",
            "2",
            "--degree",
            "1",
            "--fix-interval-s",
            "1e-6",
        ],
    );
    assert_eq!(code, 0);
    report.push(("--fix-interval-s 1e-6", code, kib));

    // Corrupt lengths: an uncompressed copy with each of the first top-level
    // record lengths set to 2^63.
    let plain = tmp("plain.mcap");
    rewritten(
        &plain,
        WriterOptions {
            compression: None,
            ..WriterOptions::deterministic()
        },
        |_, _| {},
    );
    let bytes = std::fs::read(&plain).unwrap();
    let mut at = 8; // after the magic
    for i in 0..4 {
        let len = u64::from_le_bytes(bytes[at + 1..at + 9].try_into().unwrap()) as usize;
        let mut bad = bytes.clone();
        bad[at + 1..at + 9].copy_from_slice(&(1u64 << 63).to_le_bytes());
        let p = tmp(&format!("corrupt{i}.mcap"));
        std::fs::write(&p, bad).unwrap();
        let (code, kib) = solve(&p, &ISSUE_FLAGS);
        assert!(code == 0 || code == 1, "record {i}: exit {code}");
        report.push(("corrupt record length", code, kib));
        at += 9 + len;
        if at + 9 > bytes.len() {
            break;
        }
    }

    for (name, code, kib) in &report {
        eprintln!(
            "{name}: exit {code}, peak RSS {:.1} MB",
            *kib as f64 / 1000.0
        );
    }
    for (name, _, kib) in &report {
        assert!(*kib > 1000, "{name}: {kib} KiB is not a measurement");
        assert!(*kib <= LIMIT_KB, "{name}: peak RSS {kib} KiB over 200 MB");
    }
}

/// What the node's path made of a bag, measured in its own process.
#[derive(Debug, PartialEq)]
struct NodeRun {
    /// `VmHWM` of the child, KiB.
    peak_kib: i64,
    /// NavFix messages published.
    fixes: u64,
    /// The `input` task's `far_ahead` count at the end.
    far_ahead: u64,
    /// The `clock` task's `clock_steps` at the end.
    clock_steps: u64,
}

fn diag_value(d: &DiagnosticArray, task: &str, key: &str) -> u64 {
    let s: &DiagnosticStatus = d
        .status
        .iter()
        .find(|s| s.name == format!("pulsar_nav: {task}"))
        .unwrap_or_else(|| panic!("no {task} task in {d:?}"));
    s.values
        .iter()
        .find(|kv| kv.key == key)
        .and_then(|kv| kv.value.parse().ok())
        .unwrap_or_else(|| panic!("no {key} in {s:?}"))
}

/// The child: feeds the bag to the node's state machine in log-time order
/// (SourceSet and arrivals, as its subscriptions deliver them), then prints
/// one `NODE_RUN` line.
fn node_child(bag: &str, params: &str) {
    let mut m = ParamMap::new();
    for kv in params.split(',').filter(|s| !s.is_empty()) {
        let (k, v) = kv.split_once('=').unwrap();
        let v = match v.parse::<i64>() {
            Ok(i) if k == "solver.degree" => ParamValue::Integer(i),
            _ => ParamValue::Double(v.parse().unwrap()),
        };
        m.insert(k.to_string(), v);
    }
    let names = Names {
        node: "pulsar_nav".into(),
        input_topic: "/pulse_arrivals".into(),
        source_set_topic: "/source_set".into(),
    };
    let mut st = NodeState::new(names, ParamStore::new(&m).unwrap()).unwrap();
    let r = BagReader::open(bag).unwrap();
    let mut fixes = 0u64;
    for msg in r.messages() {
        match msg.unwrap().decode_known().unwrap() {
            KnownMessage::SourceSet(s) => st.on_source_set(s),
            KnownMessage::PulseArrival(a) => st.on_arrival(a, 0),
            // Not the node's input (the simulator's truth).
            _ => {}
        }
        for e in st.take_effects() {
            if let Effect::Fix(_) = e {
                fixes += 1;
            }
        }
    }
    let d = st.diagnostics(Time { sec: 0, nanosec: 0 }, 1.0);
    let status = std::fs::read_to_string("/proc/self/status").unwrap();
    let peak_kib: i64 = status
        .lines()
        .find_map(|l| l.strip_prefix("VmHWM:"))
        .and_then(|v| v.trim().strip_suffix("kB")?.trim().parse().ok())
        .unwrap();
    println!(
        "NODE_RUN {peak_kib} {fixes} {} {}",
        diag_value(&d, "input", "far_ahead"),
        diag_value(&d, "clock", "clock_steps")
    );
}

/// The node's path on `bag` with `params` (`name=value,...`), in a child.
fn node_run(bag: &Path, params: &str) -> NodeRun {
    let line = in_child(
        "node",
        &[bag.display().to_string(), params.to_string()],
        "NODE_RUN ",
    );
    let v: Vec<i64> = line.split(' ').map(|x| x.parse().unwrap()).collect();
    NodeRun {
        peak_kib: v[0],
        fixes: v[1] as u64,
        far_ahead: v[2] as u64,
        clock_steps: v[3] as u64,
    }
}

#[test]
fn the_node_stays_under_200_mb_on_every_crafted_input() {
    if as_child() {
        return;
    }
    let issue = "solver.window_s=2,solver.degree=1,solver.fix_interval_s=0.5";
    let mut report = Vec::new();
    let clean = node_run(&rest_bag(), issue);
    report.push(("rest_1ns as is", &clean.peak_kib, clean.fixes));
    // 30 s at 0.5 s, the first window (2 s) and the last epochs unflushed.
    assert!((50..=57).contains(&clean.fixes), "{clean:?}");
    assert_eq!((clean.far_ahead, clean.clock_steps), (0, 0));

    let mut runs = Vec::new();
    for (name, sec) in [
        ("far future 1e15 s", Some(1_000_000_000_000_000i64)),
        ("1e5 s ahead", None),
    ] {
        // Quarantined and counted; every fix of the clean run still made.
        let r = node_run(&far_ahead_bag(name, sec), issue);
        assert_eq!(r.far_ahead, 1, "{name}: {r:?}");
        assert_eq!(r.fixes, clean.fixes, "{name}: {r:?}");
        runs.push((name, r));
    }
    // The leap second on counted pulses: resolved, fixes go on.
    let r = node_run(&stepped_bag(), issue);
    assert_eq!(r.clock_steps, 1, "{r:?}");
    assert!(
        r.fixes + 4 >= clean.fixes && r.fixes <= clean.fixes,
        "{r:?} vs {clean:?}"
    );
    runs.push(("counted, +1 s at 15 s", r));
    // A microsecond grid: at most one fix per arrival (39,014), and one for
    // nearly every one.
    let r = node_run(
        &rest_bag(),
        "solver.window_s=2,solver.degree=1,solver.fix_interval_s=1e-6",
    );
    assert!((30_000..=39_014).contains(&r.fixes), "{r:?}");
    runs.push(("solver.fix_interval_s 1e-6", r));
    // The .tim with one TOA 10,000 days ahead, imported: the clean twin's
    // fixes, and the TOA counted.
    let pint = "solver.window_s=600,solver.degree=2,solver.fix_interval_s=300";
    let (clean_bag, far_bag) = (tmp("node_pint.mcap"), tmp("node_pint_far.mcap"));
    assert_eq!(import_pint(&clean_bag, false).0, 0);
    assert_eq!(import_pint(&far_bag, true).0, 0);
    let pint_clean = node_run(&clean_bag, pint);
    assert!(pint_clean.fixes >= 60, "{pint_clean:?}");
    assert_eq!(pint_clean.far_ahead, 0);
    let r = node_run(&far_bag, pint);
    assert_eq!(r.far_ahead, 1, "{r:?}");
    assert_eq!(r.fixes, pint_clean.fixes, "{r:?}");
    runs.push(("PINT set as is", pint_clean));
    runs.push(("TOA 10,000 days ahead", r));

    for (name, r) in &runs {
        report.push((name, &r.peak_kib, r.fixes));
    }
    for (name, kib, fixes) in &report {
        eprintln!(
            "node, {name}: {fixes} fixes, peak RSS {:.1} MB",
            **kib as f64 / 1000.0
        );
    }
    for (name, kib, _) in &report {
        assert!(**kib > 1000, "{name}: {kib} KiB is not a measurement");
        assert!(**kib <= LIMIT_KB, "{name}: peak RSS {kib} KiB over 200 MB");
    }
}
