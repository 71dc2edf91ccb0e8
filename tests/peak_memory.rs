//! Peak memory of `solve` on the crafted inputs of issue 9: each run of the
//! binary is reaped with `wait4`, whose `ru_maxrss` is that child's peak
//! resident set, and must stay at or below 200 MB (on main a far-future
//! clock took `solve` to 4.3 GB, a 1e-6 s fix interval wrote 725 MB in
//! 60 s).

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

use pulsar_nav::bag::{BagReader, BagWriter, WriterOptions};
use pulsar_nav::msg::nav::{ClockReading, PulseArrival};
use pulsar_nav::msg::to_cdr;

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

/// Runs `pulsar-nav args`, returns (exit code, peak RSS in KiB). The child
/// is reaped by `wait4`, not `Child::wait` (which gives no rusage).
#[allow(clippy::zombie_processes)]
fn peak_kib(args: &[&str]) -> (i32, i64) {
    let child = Command::new(BIN)
        .args(args)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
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

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("pulsar-nav-peak-{}", std::process::id()));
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
    let out = tmp("fixes.mcap");
    let _ = std::fs::remove_file(&out);
    let mut args = vec![
        "solve",
        input.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
    ];
    args.extend_from_slice(extra);
    peak_kib(&args)
}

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
        // `solve` refuses the quarantined arrival by name (exit 1) or
        // solves around it (exit 0); either way no signal, no blow-up.
        let (code, kib) = solve(&p, &ISSUE_FLAGS);
        assert!(code == 0 || code == 1, "{name}: exit {code}");
        report.push((name, code, kib));
    }

    // The clock step of the issue, counted pulses.
    let p = tmp("step.mcap");
    rewritten(&p, WriterOptions::deterministic(), |_, a| {
        a.has_pulse_number = false;
        a.pulse_number = 0;
        if a.clock.sec >= 15 {
            a.clock.sec += 1;
        }
    });
    let (code, kib) = solve(&p, &ISSUE_FLAGS);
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
