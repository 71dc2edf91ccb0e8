//! End-to-end tests of the MCAP bag writer and reader: round trip of every
//! type, log-time order, the periodic flush that survives a killed writer,
//! and clear errors (never panics) on truncated or damaged files.

use std::path::{Path, PathBuf};

use pulsar_nav::bag::{BagError, BagReader, BagWriter, KnownMessage, Qos, WriterOptions};
use pulsar_nav::msg::*;

fn tmp(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("pulsar-nav-bags-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

fn arrival(i: i64) -> PulseArrival {
    PulseArrival {
        header: Header {
            stamp: Time::from_nanos(1_700_000_000_000_000_000 + i * 1000),
            frame_id: "receiver".into(),
        },
        source_id: format!("J{:04}", i % 5),
        clock: ClockReading {
            sec: 2_592_000 + i,
            attos: 123_456_789_012_345_678 + i as u64,
        },
        has_pulse_number: i % 2 == 0,
        pulse_number: if i % 2 == 0 { i * 1000 - 7 } else { 0 },
        sigma_s: 1e-7 * (1.0 + i as f64),
    }
}

/// Reads every message and the final error, if any.
fn read_all(path: &Path) -> (Vec<pulsar_nav::bag::BagMessage>, Option<BagError>) {
    let r = BagReader::open(path).unwrap();
    let mut msgs = Vec::new();
    for m in r.messages() {
        match m {
            Ok(m) => msgs.push(m),
            Err(e) => return (msgs, Some(e)),
        }
    }
    (msgs, None)
}

#[test]
fn round_trip_of_every_topic_type() {
    let path = tmp("roundtrip.mcap");
    let mut w = BagWriter::create(&path).unwrap();
    let ta = w
        .add_topic::<PulseArrival>("/arrivals", Qos::DEFAULT)
        .unwrap();
    let tf = w.add_topic::<NavFix>("/fix", Qos::DEFAULT).unwrap();
    let ts = w.add_topic::<SourceSet>("/sources", Qos::LATCHED).unwrap();
    let tt = w.add_topic::<Truth>("/truth", Qos::DEFAULT).unwrap();
    let to = w.add_topic::<Odometry>("/odom", Qos::DEFAULT).unwrap();
    let tp = w
        .add_topic::<PoseWithCovarianceStamped>("/pose", Qos::DEFAULT)
        .unwrap();
    let td = w
        .add_topic::<DiagnosticArray>("/diagnostics", Qos::DEFAULT)
        .unwrap();
    let set = SourceSet {
        clock_epoch_mjd: "60800.0".into(),
        sources: vec![SourceDef {
            name: "J0437-4715".into(),
            f0_hz_text: "173.6879458121843".into(),
            f0_hz: 173.6879458121843,
            direction_icrs: [0.1, -0.2, 0.97],
            ..Default::default()
        }],
        ..Default::default()
    };
    w.write(&ts, 1, 1, &set).unwrap();
    let mut fix = NavFix {
        covariance: std::array::from_fn(|i| i as f64 * 0.5),
        status: NavFix::DEGRADED,
        status_reason: "few sources".into(),
        sources: vec![SourceResidual {
            source_id: "J0437-4715".into(),
            used: true,
            pulses_in_window: 12,
            ..Default::default()
        }],
        ..Default::default()
    };
    fix.t.frac = 0.25;
    let mut odom = Odometry::default();
    odom.pose.covariance[35] = 9.0;
    odom.twist.covariance[0] = 4.0;
    let diag = DiagnosticArray {
        status: vec![DiagnosticStatus {
            level: DiagnosticStatus::LEVEL_WARN,
            name: "pulsar_nav".into(),
            values: vec![KeyValue {
                key: "k".into(),
                value: "v".into(),
            }],
            ..Default::default()
        }],
        ..Default::default()
    };
    for i in 0..50 {
        w.write(&ta, 10 + i as u64, 9 + i as u64, &arrival(i))
            .unwrap();
    }
    w.write(&tf, 100, 100, &fix).unwrap();
    w.write(&tt, 101, 101, &Truth::default()).unwrap();
    w.write(&to, 102, 102, &odom).unwrap();
    w.write(&tp, 103, 103, &PoseWithCovarianceStamped::default())
        .unwrap();
    w.write(&td, 104, 104, &diag).unwrap();
    let summary = w.finish().unwrap();
    assert_eq!(summary.message_count, 56);

    let r = BagReader::open(&path).unwrap();
    let meta = r.rosbag2_metadata().expect("rosbag2 metadata record");
    assert!(meta.contains("version: 9"), "{meta}");
    assert!(meta.contains("message_count: 56"), "{meta}");
    let msgs: Vec<_> = r.messages().collect::<Result<_, _>>().unwrap();
    assert_eq!(msgs.len(), 56);
    assert_eq!(
        msgs[0].channel.metadata["topic_type_hash"],
        type_hash(SourceSet::TYPE_NAME).unwrap()
    );
    assert!(msgs[0].channel.metadata["offered_qos_profiles"].contains("transient_local"));
    assert_eq!(msgs[0].channel.schema_encoding, "ros2msg");
    assert_eq!(
        msgs[0].channel.schema_text,
        schema_text(SourceSet::TYPE_NAME).unwrap()
    );
    assert!(msgs
        .windows(2)
        .all(|w| w[0].log_time_ns <= w[1].log_time_ns));
    let mut n_arr = 0;
    for m in &msgs {
        match m.decode_known().unwrap() {
            KnownMessage::PulseArrival(a) => {
                assert_eq!(a, arrival(n_arr));
                assert_eq!(m.log_time_ns, 10 + n_arr as u64);
                n_arr += 1;
            }
            KnownMessage::NavFix(f) => assert_eq!(*f, fix),
            KnownMessage::SourceSet(s) => assert_eq!(s, set),
            KnownMessage::Truth(t) => assert_eq!(t, Truth::default()),
            KnownMessage::Odometry(o) => assert_eq!(*o, odom),
            KnownMessage::PoseWithCovarianceStamped(p) => {
                assert_eq!(*p, PoseWithCovarianceStamped::default())
            }
            KnownMessage::DiagnosticArray(d) => assert_eq!(d, diag),
        }
    }
    assert_eq!(n_arr, 50);
    // Wrong type is a clear error.
    assert!(matches!(
        msgs[1].decode::<NavFix>(),
        Err(BagError::WrongType { .. })
    ));
}

#[test]
fn messages_come_in_log_time_order_across_chunks() {
    let path = tmp("order.mcap");
    let opts = WriterOptions {
        chunk_size: 200,
        ..Default::default()
    };
    let mut w = BagWriter::create_with(&path, opts).unwrap();
    let t = w.add_topic::<Time>("/t", Qos::DEFAULT).unwrap();
    // Slightly out of order within a chunk and against the previous chunk's
    // tail: each message written at i*10 ± 3.
    let mut times = Vec::new();
    for i in 0..200u64 {
        let lt = 1000 + i * 10 - if i % 3 == 0 { 3 } else { 0 };
        times.push(lt);
        w.write(&t, lt, lt, &Time::from_nanos(lt as i64)).unwrap();
    }
    w.finish().unwrap();
    let (msgs, err) = read_all(&path);
    assert!(err.is_none(), "{err:?}");
    let got: Vec<u64> = msgs.iter().map(|m| m.log_time_ns).collect();
    let mut want = times.clone();
    want.sort();
    assert_eq!(got, want);
}

#[test]
fn periodic_flush_survives_a_killed_writer() {
    let path = tmp("killed.mcap");
    // The log-time flush only: a wall-time flush (default 1 s) during a
    // pause of the loop would flush the last message too.
    let mut w = BagWriter::create_with(
        &path,
        WriterOptions {
            flush_interval_wall: std::time::Duration::MAX,
            ..WriterOptions::default()
        },
    )
    .unwrap();
    let t = w
        .add_topic::<PulseArrival>("/arrivals", Qos::DEFAULT)
        .unwrap();
    // 10 s of log time at 10 Hz: the writer flushes once per second.
    let mut n = 0;
    for i in 0..100 {
        w.write(&t, i * 100_000_000, i * 100_000_000, &arrival(i as i64))
            .unwrap();
        n += 1;
    }
    assert!(w.flush_count() >= 9, "{}", w.flush_count());
    // Snapshot of the file as a SIGKILL would leave it.
    let killed = tmp("killed-copy.mcap");
    std::fs::copy(&path, &killed).unwrap();
    // Simulate the kill of the original too: no finish, no Drop.
    std::mem::forget(w);

    for p in [&killed, &path] {
        let (msgs, err) = read_all(p);
        // Everything up to the last flush (log time 9.0 s) is there.
        assert!(msgs.len() >= 91 && msgs.len() < n, "{}", msgs.len());
        for (i, m) in msgs.iter().enumerate() {
            assert_eq!(m.decode::<PulseArrival>().unwrap(), arrival(i as i64));
        }
        match err {
            // At the end of the file, or at the start of the chunk that
            // was being written (its header is already in the file).
            Some(BagError::Truncated { offset, .. }) => {
                assert!(offset > 8 && offset <= std::fs::metadata(p).unwrap().len())
            }
            other => panic!("expected Truncated, got {other:?}"),
        }
    }

    // An explicit flush makes everything so far readable.
    let path2 = tmp("flushed.mcap");
    let mut w = BagWriter::create(&path2).unwrap();
    let t = w
        .add_topic::<PulseArrival>("/arrivals", Qos::DEFAULT)
        .unwrap();
    for i in 0..7 {
        w.write(&t, i, i, &arrival(i as i64)).unwrap();
    }
    w.flush().unwrap();
    std::mem::forget(w);
    let (msgs, err) = read_all(&path2);
    assert_eq!(msgs.len(), 7);
    assert!(matches!(err, Some(BagError::Truncated { .. })));
}

fn write_small_bag(path: &Path, chunk_size: u64) -> usize {
    let opts = WriterOptions {
        chunk_size,
        ..Default::default()
    };
    let mut w = BagWriter::create_with(path, opts).unwrap();
    let t = w
        .add_topic::<PulseArrival>("/arrivals", Qos::DEFAULT)
        .unwrap();
    for i in 0..40 {
        w.write(&t, i, i, &arrival(i as i64)).unwrap();
    }
    w.finish().unwrap();
    40
}

#[test]
fn truncation_anywhere_gives_the_prefix_and_an_offset() {
    let path = tmp("full.mcap");
    let n = write_small_bag(&path, 1000);
    let bytes = std::fs::read(&path).unwrap();
    let cut = tmp("cut.mcap");
    let mut last_count = 0;
    for len in (0..bytes.len()).step_by(7) {
        std::fs::write(&cut, &bytes[..len]).unwrap();
        let r = match BagReader::open(&cut) {
            Ok(r) => r,
            Err(BagError::NotMcap { .. }) => {
                assert!(len < 8);
                continue;
            }
            Err(e) => panic!("{e}"),
        };
        let mut count = 0;
        let mut err = None;
        for m in r.messages() {
            match m {
                Ok(m) => {
                    assert_eq!(m.decode::<PulseArrival>().unwrap(), arrival(count as i64));
                    count += 1;
                }
                Err(e) => err = Some(e),
            }
        }
        assert!(
            count >= last_count,
            "a longer prefix never reads fewer messages"
        );
        last_count = count;
        // Cutting into the data section is always reported, naming an offset
        // inside the file; cutting into the summary loses nothing.
        if count < n {
            match err {
                Some(BagError::Truncated {
                    offset, ref detail, ..
                }) => {
                    assert!(offset as usize <= len, "{offset} {len} {detail}");
                    let text = err.as_ref().unwrap().to_string();
                    assert!(text.contains(&format!("byte {offset}")), "{text}");
                }
                other => panic!("len {len}: expected Truncated, got {other:?}"),
            }
        }
    }
    assert_eq!(last_count, n);
}

#[test]
fn corrupt_bytes_give_errors_not_panics() {
    let path = tmp("tocorrupt.mcap");
    write_small_bag(&path, 1000);
    let bytes = std::fs::read(&path).unwrap();
    let bad = tmp("corrupt.mcap");
    let mut saw_corrupt = false;
    for pos in (8..bytes.len()).step_by(5) {
        let mut b = bytes.clone();
        b[pos] ^= 0x5a;
        std::fs::write(&bad, &b).unwrap();
        let Ok(r) = BagReader::open(&bad) else {
            continue;
        };
        for m in r.messages() {
            match m {
                Ok(m) => {
                    let _ = m.decode_known();
                }
                Err(e) => {
                    saw_corrupt |= matches!(e, BagError::Corrupt { .. });
                    assert!(e.to_string().contains("byte "), "{e}");
                }
            }
        }
    }
    assert!(saw_corrupt);
}

#[test]
fn not_mcap_and_empty_files_are_clear_errors() {
    let p = tmp("empty.mcap");
    std::fs::write(&p, b"").unwrap();
    assert!(matches!(BagReader::open(&p), Err(BagError::NotMcap { .. })));
    std::fs::write(&p, b"hello world, not a bag").unwrap();
    let e = BagReader::open(&p).err().unwrap();
    assert!(e.to_string().contains("not an MCAP file"), "{e}");
    let e = BagReader::open(tmp("missing.mcap")).err().unwrap();
    assert!(matches!(e, BagError::Io { .. }), "{e}");
}

#[test]
fn unknown_schema_is_reported_per_message() {
    let path = tmp("unknown.mcap");
    {
        let mut w = mcap::WriteOptions::new()
            .profile("ros2")
            .create(std::io::BufWriter::new(
                std::fs::File::create(&path).unwrap(),
            ))
            .unwrap();
        let s = w
            .add_schema("foo_msgs/msg/Bar", "ros2msg", b"int32 a\n")
            .unwrap();
        let c = w
            .add_channel(s, "/bar", "cdr", &Default::default())
            .unwrap();
        w.write_to_known_channel(
            &mcap::records::MessageHeader {
                channel_id: c,
                sequence: 1,
                log_time: 5,
                publish_time: 5,
            },
            &[0, 1, 0, 0, 1, 0, 0, 0],
        )
        .unwrap();
        w.finish().unwrap();
    }
    let (msgs, err) = read_all(&path);
    assert!(err.is_none());
    assert_eq!(msgs.len(), 1);
    let e = msgs[0].decode_known().unwrap_err();
    assert!(matches!(e, BagError::UnknownSchema { .. }));
    assert!(e.to_string().contains("foo_msgs/msg/Bar"), "{e}");
}

#[test]
fn bad_topic_names_are_refused() {
    let mut w = BagWriter::create(tmp("topics.mcap")).unwrap();
    for bad in ["", "/", "arrivals", "/a b", "/a//b", "/a/"] {
        assert!(
            matches!(
                w.add_topic::<Time>(bad, Qos::DEFAULT),
                Err(BagError::BadTopic { .. })
            ),
            "{bad:?}"
        );
    }
    w.add_topic::<Time>("/t", Qos::DEFAULT).unwrap();
    assert!(w.add_topic::<Header>("/t", Qos::DEFAULT).is_err());
}
