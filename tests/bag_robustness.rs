//! Hostile bags: every record length of an uncompressed bag is set to huge
//! values, and the reader (messages, metadata, statistics) must answer with
//! a [`BagError`] or the messages, never abort on an allocation.
//!
//! Each mutation is read in a child process (this test binary re-executed
//! under `ulimit -v`), so an abort or an out-of-memory kill shows up as a
//! failed child with its stderr, not as a dead test harness.

use std::path::{Path, PathBuf};
use std::process::Command;

use pulsar_nav::bag::{BagError, BagReader, BagWriter, Qos, WriterOptions};
use pulsar_nav::msg::*;

const CHILD_ENV: &str = "PULSAR_NAV_BAG_ROBUSTNESS_CHILD";
/// Address-space limit of the child, KiB (the reader needs a few MB).
const CHILD_AS_KIB: u64 = 1 << 20;

fn tmp(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("pulsar-nav-bagrob-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

fn arrival(i: i64) -> PulseArrival {
    PulseArrival {
        header: Header {
            stamp: Time::from_nanos(1_000 + i),
            frame_id: "receiver".into(),
        },
        source_id: format!("J{:04}", i % 4),
        clock: ClockReading { sec: i, attos: 0 },
        has_pulse_number: false,
        pulse_number: 0,
        sigma_s: 1e-7,
    }
}

/// An uncompressed, finished bag of `n` arrivals in chunks of ~1 kB.
fn uncompressed_bag(path: &Path, n: i64) {
    let mut w = BagWriter::create_with(
        path,
        WriterOptions {
            compression: None,
            chunk_size: 1024,
            ..WriterOptions::deterministic()
        },
    )
    .unwrap();
    let t = w
        .add_topic::<PulseArrival>("/arrivals", Qos::DEFAULT)
        .unwrap();
    for i in 0..n {
        w.write(&t, i as u64 * 1000, i as u64 * 1000, &arrival(i))
            .unwrap();
    }
    w.finish().unwrap();
}

/// Byte offsets of every record length field in the file: top-level
/// records, records inside (uncompressed) chunks, and the footer's fields.
fn length_fields(bytes: &[u8]) -> Vec<usize> {
    let mut out = Vec::new();
    let mut p = 8;
    while p + 9 <= bytes.len() {
        let op = bytes[p];
        let len = u64::from_le_bytes(bytes[p + 1..p + 9].try_into().unwrap()) as usize;
        out.push(p + 1);
        let body = p + 9;
        if op == 0x06 {
            // Chunk: start, end, uncompressed size, crc, compression (u32
            // len + text), compressed size (u64), then the records.
            out.push(body + 16);
            let clen = u32::from_le_bytes(bytes[body + 28..body + 32].try_into().unwrap()) as usize;
            out.push(body + 28);
            let sz = body + 32 + clen;
            out.push(sz);
            let mut q = sz + 8;
            let end = body + len;
            while q + 9 <= end {
                out.push(q + 1);
                let l = u64::from_le_bytes(bytes[q + 1..q + 9].try_into().unwrap()) as usize;
                q += 9 + l;
            }
        }
        if op == 0x02 {
            // Footer: summary start, summary offset start.
            out.push(body);
            out.push(body + 8);
            break;
        }
        p = body + len;
    }
    out
}

/// Reads everything a tool reads from a bag; Ok(message count) or the error.
fn read_everything(path: &Path) -> Result<usize, BagError> {
    let r = BagReader::open(path)?;
    let _ = r.message_count();
    let _ = r.rosbag2_metadata();
    let mut n = 0;
    for m in r.messages() {
        let m = m?;
        let _ = m.decode_known();
        n += 1;
    }
    Ok(n)
}

/// The child side: read the bag named in the environment, print the
/// outcome; an abort or OOM kills the child and the parent sees it.
#[test]
fn child_reads_one_bag() {
    let Ok(path) = std::env::var(CHILD_ENV) else {
        return;
    };
    match read_everything(Path::new(&path)) {
        Ok(n) => println!("OUTCOME ok {n}"),
        Err(e) => println!("OUTCOME err {e}"),
    }
}

fn read_in_child(path: &Path) -> Result<String, String> {
    let exe = std::env::current_exe().unwrap();
    let out = Command::new("sh")
        .arg("-c")
        .arg(format!(
            "ulimit -v {CHILD_AS_KIB}; exec \"$0\" child_reads_one_bag --exact --nocapture --test-threads=1"
        ))
        .arg(&exe)
        .env(CHILD_ENV, path)
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    match stdout
        .lines()
        .find_map(|l| l.split_once("OUTCOME ").map(|x| x.1))
    {
        Some(o) if out.status.success() => Ok(o.to_string()),
        _ => Err(format!(
            "child died ({}): {}",
            out.status,
            String::from_utf8_lossy(&out.stderr)
                .lines()
                .rev()
                .take(4)
                .collect::<Vec<_>>()
                .join(" | ")
        )),
    }
}

#[test]
fn huge_record_lengths_give_bag_errors_not_aborts() {
    let good = tmp("good.mcap");
    uncompressed_bag(&good, 60);
    let bytes = std::fs::read(&good).unwrap();
    assert_eq!(read_everything(&good).unwrap(), 60);
    let fields = length_fields(&bytes);
    assert!(
        fields.len() > 30,
        "only {} length fields found",
        fields.len()
    );
    let mut died = Vec::new();
    let mut outcomes = [0usize; 2];
    for (k, &off) in fields.iter().enumerate() {
        for value in [u64::MAX, u64::MAX / 2, 1u64 << 40, bytes.len() as u64 * 3] {
            let mut b = bytes.clone();
            b[off..off + 8].copy_from_slice(&value.to_le_bytes());
            let p = tmp(&format!("mut-{k}-{value:x}.mcap"));
            std::fs::write(&p, &b).unwrap();
            match read_in_child(&p) {
                Ok(o) if o.starts_with("ok") => outcomes[0] += 1,
                Ok(o) => {
                    assert!(
                        o.contains("is truncated at byte")
                            || o.contains("is damaged at byte")
                            || o.contains("record opcode"),
                        "unclear error at field {off} = {value}: {o}"
                    );
                    outcomes[1] += 1
                }
                Err(why) => died.push(format!("field at byte {off} = {value}: {why}")),
            }
            let _ = std::fs::remove_file(&p);
        }
    }
    assert!(
        died.is_empty(),
        "{} of {} mutations killed the reader:\n{}",
        died.len(),
        fields.len() * 4,
        died.join("\n")
    );
    // Most mutations must be detected (a length in the summary may be
    // ignored by the message stream, which does not need the summary).
    assert!(outcomes[1] >= outcomes[0], "{outcomes:?}");
}
