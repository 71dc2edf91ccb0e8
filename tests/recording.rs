//! Crash-safe recording at the writer level (no DDS): a writer that is
//! SIGKILLed mid-recording leaves an unfinished `X.mcap.partial` that
//! `solve` and `export` read with a warning, and `recover` turns into a
//! finished bag holding every message but the last ≤ ~1 s.
//!
//! The writer is this test binary re-executed as a child: it copies
//! `bags/rest_1ns.mcap` into a bag with the recorder's options (flush at
//! least every second of wall time), paced at the bags' log-time rate, and
//! reports how far it got; the parent kills it with SIGKILL.

use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use pulsar_nav::bag::{BagError, BagReader, BagWriter, WriterOptions};

const BIN: &str = env!("CARGO_BIN_EXE_pulsar-nav");
const CHILD_ENV: &str = "PULSAR_NAV_RECORDING_CHILD";
/// Wall seconds the child writes before it is killed.
const KILL_AFTER_S: f64 = 3.0;

fn source_bag() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("bags/rest_1ns.mcap")
}

fn tmp(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("pulsar-nav-recording-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

/// Copies the first `n` messages (or, paced, as many as time allows) of
/// `src` into `dst`; `finish` false leaves the file as a killed writer would.
fn copy(src: &Path, dst: &Path, n: usize, opts: WriterOptions, pace: bool, finish: bool) {
    let r = BagReader::open(src).unwrap();
    let mut w = BagWriter::create_with(dst, opts).unwrap();
    let mut ids = std::collections::HashMap::new();
    let started = Instant::now();
    let mut t0 = None;
    for (k, m) in r.messages().take(n).enumerate() {
        let m = m.unwrap();
        let t0 = *t0.get_or_insert(m.log_time_ns);
        if pace {
            let due = Duration::from_nanos(m.log_time_ns - t0);
            if let Some(wait) = due.checked_sub(started.elapsed()) {
                std::thread::sleep(wait);
            }
        }
        let id = *ids
            .entry(m.channel.id)
            .or_insert_with(|| w.add_raw_channel(&m.channel).unwrap());
        w.write_raw(id, m.sequence, m.log_time_ns, m.publish_time_ns, &m.data)
            .unwrap();
        if pace && k % 100 == 0 {
            // What the parent knows was handed to the writer.
            println!("WROTE {} {}", k + 1, m.log_time_ns);
        }
    }
    if finish {
        w.finish().unwrap();
    } else {
        std::mem::forget(w);
    }
}

/// The child: records (paced) until it is killed.
#[test]
fn child_records_until_killed() {
    let Ok(path) = std::env::var(CHILD_ENV) else {
        return;
    };
    copy(
        &source_bag(),
        Path::new(&path),
        usize::MAX,
        WriterOptions::default(),
        true,
        true,
    );
}

/// Short windows, so a few seconds of arrivals give several fixes.
const SOLVE_FLAGS: &[&str] = &[
    "--method",
    "window",
    "--window-s",
    "1",
    "--degree",
    "1",
    "--fix-interval-s",
    "0.25",
];

fn run(args: &[&str]) -> (bool, String, String) {
    let mut cmd = Command::new(BIN);
    cmd.args(args);
    if args[0] == "solve" {
        cmd.args(SOLVE_FLAGS);
    }
    let o = cmd.output().unwrap();
    (
        o.status.success(),
        String::from_utf8_lossy(&o.stdout).into_owned(),
        String::from_utf8_lossy(&o.stderr).into_owned(),
    )
}

fn all_messages(p: &Path) -> Vec<(String, u64, Vec<u8>)> {
    BagReader::open(p)
        .unwrap()
        .messages()
        .map(|m| {
            let m = m.unwrap();
            (m.channel.topic.clone(), m.log_time_ns, m.data)
        })
        .collect()
}

#[test]
fn sigkilled_writer_loses_at_most_a_second_and_recover_then_solve_work() {
    let partial = tmp("rec.mcap.partial");
    let exe = std::env::current_exe().unwrap();
    let mut child = Command::new(exe)
        .args([
            "child_records_until_killed",
            "--exact",
            "--nocapture",
            "--test-threads=1",
        ])
        .env(CHILD_ENV, &partial)
        .stdout(Stdio::piped())
        .spawn()
        .unwrap();
    let out = child.stdout.take().unwrap();
    let (tx, rx) = std::sync::mpsc::channel();
    let lines = std::thread::spawn(move || {
        for line in BufReader::new(out).lines().map_while(Result::ok) {
            if let Some((_, rest)) = line.split_once("WROTE ") {
                // A line the kill cut short is left out.
                let mut it = rest.split(' ').map(|x| x.parse::<u64>());
                if let (Some(Ok(n)), Some(Ok(ns))) = (it.next(), it.next()) {
                    let _ = tx.send((n, ns));
                }
            }
        }
    });
    std::thread::sleep(Duration::from_secs_f64(KILL_AFTER_S));
    child.kill().unwrap(); // SIGKILL
    child.wait().unwrap();
    // Every line the child wrote before the kill (the thread ends at EOF).
    lines.join().unwrap();
    let reported: Vec<(u64, u64)> = rx.try_iter().collect();
    let &(written, written_log_ns) = reported.last().expect("the child reported nothing");
    assert!(written > 1000, "the child wrote only {written} messages");

    // The plain reader stops at the open chunk with a clear error...
    let r = BagReader::open(&partial).unwrap();
    assert!(!r.is_finished());
    let last = r.messages().last().unwrap();
    match last {
        Err(BagError::Truncated { detail, .. }) => assert!(
            detail.contains("inside the chunk the writer had open")
                || detail.contains("without a data-end record"),
            "{detail}"
        ),
        other => panic!("expected Truncated, got {other:?}"),
    }

    // ...solve reads it with a warning...
    let fixes_partial = tmp("fixes_from_partial.mcap");
    let (ok, _, err) = run(&[
        "solve",
        partial.to_str().unwrap(),
        "-o",
        fixes_partial.to_str().unwrap(),
    ]);
    assert!(ok, "solve refused the unfinished bag: {err}");
    assert!(
        err.contains("warning:") && err.contains("is unfinished"),
        "{err}"
    );

    // ...and recover makes a finished bag of every complete message.
    let recovered = tmp("rec.mcap");
    let (ok, stdout, err) = run(&[
        "recover",
        partial.to_str().unwrap(),
        "-o",
        recovered.to_str().unwrap(),
    ]);
    assert!(ok, "recover failed: {err}");
    assert!(stdout.contains("wrote"), "{stdout}");
    let r = BagReader::open(&recovered).unwrap();
    assert!(r.is_finished());
    let got = all_messages(&recovered);
    assert_eq!(r.message_count(), Some(got.len() as u64));
    assert!(r.rosbag2_metadata().unwrap().contains("message_count"));
    // Exactly a prefix of the source, losing at most ~1 s of log time (the
    // child writes at the log-time rate; the writer flushes every second).
    let src = all_messages(&source_bag());
    assert_eq!(
        got[..],
        src[..got.len()],
        "the recovered messages are not the source's prefix"
    );
    let lost_s = written_log_ns.saturating_sub(got.last().unwrap().1) as f64 * 1e-9;
    assert!(
        got.len() as u64 <= written + 100,
        "{} recovered, {written} reported",
        got.len()
    );
    assert!(
        lost_s <= 1.25,
        "lost {lost_s} s of log time (wrote to {written_log_ns} ns)"
    );

    // solve on the recovered bag gives the same fixes as on a clean bag of
    // the same messages.
    let clean = tmp("clean_prefix.mcap");
    copy(
        &source_bag(),
        &clean,
        got.len(),
        WriterOptions::deterministic(),
        false,
        true,
    );
    let mut csvs = Vec::new();
    for (name, bag) in [
        ("rec", &recovered),
        ("clean", &clean),
        ("partial", &partial),
    ] {
        let fixes = if name == "partial" {
            fixes_partial.clone()
        } else {
            let f = tmp(&format!("fixes_{name}.mcap"));
            let (ok, _, err) = run(&["solve", bag.to_str().unwrap(), "-o", f.to_str().unwrap()]);
            assert!(ok, "{name}: {err}");
            f
        };
        let csv = tmp(&format!("{name}.csv"));
        let (ok, _, err) = run(&[
            "export",
            fixes.to_str().unwrap(),
            "--csv",
            csv.to_str().unwrap(),
        ]);
        assert!(ok, "{name}: {err}");
        csvs.push(std::fs::read_to_string(csv).unwrap());
    }
    let rows = csvs[0].lines().count() - 1;
    assert!(rows >= 2, "only {rows} fixes from the recovered bag");
    assert_eq!(
        csvs[0], csvs[1],
        "recovered and clean prefix solve differently"
    );
    assert_eq!(
        csvs[0], csvs[2],
        "the partial bag solves differently from its recovery"
    );
}

#[test]
fn export_reads_an_unfinished_fixes_bag_with_a_warning() {
    // A fixes bag whose writer died: solve a small bag, then cut the
    // finished file back to an unfinished one by copying it without finish.
    let arrivals = tmp("arr.mcap");
    copy(
        &source_bag(),
        &arrivals,
        6000,
        WriterOptions::deterministic(),
        false,
        true,
    );
    let fixes = tmp("fx.mcap");
    let (ok, _, err) = run(&[
        "solve",
        arrivals.to_str().unwrap(),
        "-o",
        fixes.to_str().unwrap(),
    ]);
    assert!(ok, "{err}");
    let n_fix = all_messages(&fixes).len();
    let unfinished = tmp("fx_unfinished.mcap");
    let opts = WriterOptions {
        chunk_size: 512,
        ..WriterOptions::deterministic()
    };
    copy(&fixes, &unfinished, usize::MAX, opts, false, false);
    let r = BagReader::open(&unfinished).unwrap();
    assert!(!r.is_finished());
    let csv = tmp("fx.csv");
    let (ok, stdout, err) = run(&[
        "export",
        unfinished.to_str().unwrap(),
        "--csv",
        csv.to_str().unwrap(),
    ]);
    assert!(ok, "export refused the unfinished bag: {err}");
    assert!(err.contains("is unfinished"), "{err}");
    // The chunks that were complete: some but not all of the fixes.
    let rows: usize = stdout
        .split(": ")
        .nth(1)
        .unwrap()
        .split(' ')
        .next()
        .unwrap()
        .parse()
        .unwrap();
    assert!(rows > 0 && rows < n_fix, "{rows} of {n_fix} messages");
}
