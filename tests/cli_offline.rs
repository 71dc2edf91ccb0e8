//! The offline CLI end to end: import-tim on the PINT data set (then solve,
//! export, report, checked against truth.csv), and bad input: each gives a
//! clear error, a non-zero exit and no output file (neither the named one
//! nor a `.partial`).

mod common;

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use common::pint::{set_dir, SplineEnd, Truth as PintTruth};
use pulsar_nav::bag::{BagWriter, Qos};
use pulsar_nav::frame::NullFrame;
use pulsar_nav::msg::convert::{header_at, source_set, SourceSetInfo};
use pulsar_nav::msg::*;
use pulsar_nav::offline::fixes::{fix_event, read_fixes_bag};
use pulsar_nav::source::paper_quartet;
use pulsar_nav::time::{ClockTime, AS_PER_S};
use pulsar_nav::timing::load::read_text;

const BIN: &str = env!("CARGO_BIN_EXE_pulsar-nav");
const SIX: [&str; 6] = common::pint::PULSARS;

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("pulsar-nav-cli-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn pn(args: &[&str]) -> Output {
    Command::new(BIN)
        .args(args)
        .output()
        .expect("run pulsar-nav")
}

fn ok(args: &[&str]) -> String {
    let o = pn(args);
    assert!(
        o.status.success(),
        "{args:?}: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    String::from_utf8_lossy(&o.stdout).into_owned()
}

/// Runs a command that must fail: exit 1, `error: ...` on stderr containing
/// every `want`, no panic, and neither `out` nor `out.partial` left behind.
fn fails(args: &[&str], out: &Path, want: &[&str]) {
    let o = pn(args);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(
        o.status.code(),
        Some(1),
        "{args:?} should fail with exit 1; stderr: {err}"
    );
    assert!(err.contains("error: "), "{args:?}: {err}");
    assert!(!err.contains("panicked"), "{args:?} panicked: {err}");
    for w in want {
        assert!(err.contains(w), "{args:?}: stderr lacks {w:?}:\n{err}");
    }
    let mut partial = out.as_os_str().to_owned();
    partial.push(".partial");
    assert!(!out.exists(), "{args:?} left {}", out.display());
    assert!(!Path::new(&partial).exists(), "{args:?} left a .partial");
}

fn pint_pairs(variant: &str) -> Vec<String> {
    let dir = set_dir("gbt_6h_10s");
    let mut args = Vec::new();
    for p in SIX {
        args.push("--par".to_string());
        args.push(
            dir.join("par")
                .join(format!("{p}.par"))
                .display()
                .to_string(),
        );
        args.push("--tim".to_string());
        args.push(
            dir.join(variant)
                .join(format!("{p}.tim.gz"))
                .display()
                .to_string(),
        );
    }
    args
}

#[test]
fn import_tim_of_the_pint_set_solves_to_the_reference_accuracy() {
    let d = tmp("pint");
    let arr = d.join("arrivals.mcap");
    let fixes = d.join("fixes.mcap");
    let pairs = pint_pairs("flat_1us");
    let mut args: Vec<&str> = vec!["import-tim"];
    args.extend(pairs.iter().map(String::as_str));
    // The flat twin's TOAs have no Shapiro delay, though its .pars
    // (PLANET_SHAPIRO N) imply the Sun's: declare what the TOAs are.
    args.extend(["--propagation", "flat", "-o", arr.to_str().unwrap()]);
    let out = ok(&args);
    assert!(out.contains("clock_s = (MJD - 60800) x 86400"), "{out}");

    // The bag: a SourceSet with the .par F0 text, then every TOA.
    let r = pulsar_nav::bag::BagReader::open(&arr).unwrap();
    let mut n = 0;
    let mut set = None;
    let mut first_clock = None;
    for m in r.messages() {
        match m.unwrap().decode_known().unwrap() {
            pulsar_nav::bag::KnownMessage::SourceSet(s) => set = Some(s),
            pulsar_nav::bag::KnownMessage::PulseArrival(a) => {
                n += 1;
                assert!(a.has_pulse_number);
                assert_eq!(a.sigma_s, 1e-6);
                first_clock.get_or_insert(a.clock);
            }
            other => panic!("unexpected {other:?}"),
        }
    }
    assert_eq!(n, 6 * 2160);
    let set = set.unwrap();
    assert_eq!(set.clock_epoch_mjd, "60800");
    assert_eq!(set.time_origin_mjd, "60795");
    assert_eq!(set.propagation_model, "flat");
    assert_eq!(set.clock_timescale, "UTC");
    assert_eq!(set.sources[0].f0_hz_text, "123.1072263941893389141943");
    assert_eq!(set.sources[5].name, "J1012+5307");
    assert!(first_clock.unwrap().sec < 20);

    // Solve (window ±300 s, degree 2) and compare with truth.csv: the
    // reference implementation reaches 80.1 m RMS; we must be within 1.25x.
    ok(&[
        "solve",
        arr.to_str().unwrap(),
        "-o",
        fixes.to_str().unwrap(),
        "--method",
        "window",
        "--window-s",
        "600",
        "--degree",
        "2",
        "--fix-interval-s",
        "300",
    ]);
    let truth = PintTruth::load(
        &set_dir("gbt_6h_10s").join("truth.csv"),
        SplineEnd::NotAKnot,
    );
    let fb = read_fixes_bag(&fixes).unwrap();
    assert!(fb.fixes.len() >= 60, "{} fixes", fb.fixes.len());
    let mut sq = 0.0;
    for f in &fb.fixes {
        assert_eq!(f.status, NavFix::OK, "{}", f.status_reason);
        let (clock, ev) = fix_event(f).unwrap();
        let e = ev.minus(&truth.event(clock));
        sq += e[1] * e[1] + e[2] * e[2] + e[3] * e[3];
        assert!((f.gdop - 1.4).abs() < 0.1, "GDOP {}", f.gdop);
    }
    let rms = (sq / fb.fixes.len() as f64).sqrt();
    assert!(rms < 1.25 * 80.1, "RMS {rms} m");
    assert!(rms > 20.0, "RMS {rms} m is implausibly small for 1 us TOAs");

    // Export: one row per fix, exact clock readings.
    let csv = d.join("fixes.csv");
    ok(&[
        "export",
        fixes.to_str().unwrap(),
        "--csv",
        csv.to_str().unwrap(),
    ]);
    let text = std::fs::read_to_string(&csv).unwrap();
    let mut lines = text.lines();
    assert_eq!(
        lines.next().unwrap(),
        "clock_s,t_s,x_m,y_m,z_m,vx_mps,vy_mps,vz_mps,sigma_x_m,sigma_y_m,sigma_z_m,sigma_t_s,gdop,pdop,tdop,n_sources,chi2,dof,status"
    );
    let rows: Vec<&str> = lines.collect();
    assert_eq!(rows.len(), fb.fixes.len());
    let c: Vec<&str> = rows[0].split(',').collect();
    assert_eq!(c.len(), 19);
    let (clock, _) = fix_event(&fb.fixes[0]).unwrap();
    assert_eq!(c[0], clock.to_string());
    assert_eq!(c[0].split('.').nth(1).unwrap().len(), 18);
    assert_eq!(c[15], "6");
    assert_eq!(c[18], "ok");
    let x: f64 = c[2].parse().unwrap();
    assert_eq!(x, fb.fixes[0].x);

    // Report without truth: statistics are absent, plots are there.
    let rep = d.join("report");
    let out = ok(&[
        "report",
        fixes.to_str().unwrap(),
        "-o",
        rep.to_str().unwrap(),
    ]);
    assert!(out.contains("no truth"), "{out}");
    for f in pulsar_nav::offline::report::REPORT_FILES {
        assert!(rep.join(f).is_file(), "{f}");
    }
    // A report replaces an old report, but not a directory with other files.
    ok(&[
        "report",
        fixes.to_str().unwrap(),
        "-o",
        rep.to_str().unwrap(),
    ]);
    std::fs::write(rep.join("notes.txt"), "mine").unwrap();
    let o = pn(&[
        "report",
        fixes.to_str().unwrap(),
        "-o",
        rep.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&o.stderr).contains("notes.txt, which is not a report file"));
    assert_eq!(
        std::fs::read_to_string(rep.join("notes.txt")).unwrap(),
        "mine"
    );
    assert!(!d.join("report.partial").exists());
    std::fs::remove_dir_all(d).ok();
}

fn write_arrivals_bag(path: &Path, sigmas: &[f64]) {
    let frame = NullFrame::new(paper_quartet()).unwrap();
    let mut w = BagWriter::create(path).unwrap();
    let ts = w
        .add_topic::<SourceSet>("/source_set", Qos::LATCHED)
        .unwrap();
    let ta = w
        .add_topic::<PulseArrival>("/pulse_arrivals", Qos::DEFAULT)
        .unwrap();
    let set = source_set(&frame, &SourceSetInfo::default(), ClockTime::ZERO, "icrs");
    w.write(&ts, 0, 0, &set).unwrap();
    for (k, &s) in sigmas.iter().enumerate() {
        let clock = ClockTime::from_attos(k as i128 * AS_PER_S / 100);
        let m = PulseArrival {
            header: header_at(clock, "receiver"),
            source_id: frame.sources()[k % 4].name.clone(),
            clock: ClockReading::from_clock_time(clock).unwrap(),
            has_pulse_number: false,
            pulse_number: 0,
            sigma_s: s,
        };
        let lt = (k as u64 + 1) * 10_000_000;
        w.write(&ta, lt, lt, &m).unwrap();
    }
    w.finish().unwrap();
}

#[test]
fn bad_bags_are_clear_errors_without_output() {
    let d = tmp("badbag");
    let out = d.join("fixes.mcap");
    let o = out.to_str().unwrap();

    // Truncated: half of a fixture bag.
    let bytes =
        std::fs::read(Path::new(env!("CARGO_MANIFEST_DIR")).join("bags/rest_1ns.mcap")).unwrap();
    let cut = d.join("cut.mcap");
    std::fs::write(&cut, &bytes[..bytes.len() / 2]).unwrap();
    fails(
        &["solve", cut.to_str().unwrap(), "-o", o],
        &out,
        &["is truncated at byte"],
    );

    // Not a bag at all.
    let junk = d.join("junk.mcap");
    std::fs::write(&junk, b"hello").unwrap();
    fails(
        &["solve", junk.to_str().unwrap(), "-o", o],
        &out,
        &["not an MCAP file"],
    );

    // An unknown schema.
    let unk = d.join("unknown.mcap");
    {
        let f = std::io::BufWriter::new(std::fs::File::create(&unk).unwrap());
        let mut w = mcap::WriteOptions::new().profile("ros2").create(f).unwrap();
        let sid = w
            .add_schema(
                "sensor_msgs/msg/Temperature",
                "ros2msg",
                b"float64 temperature\nfloat64 variance\n",
            )
            .unwrap();
        let cid = w
            .add_channel(sid, "/temperature", "cdr", &Default::default())
            .unwrap();
        let data = [
            0u8, 1, 0, 0, 0, 0, 0, 0, 0, 0, 0x34, 0x40, 0, 0, 0, 0, 0, 0, 0, 0,
        ];
        let h = mcap::records::MessageHeader {
            channel_id: cid,
            sequence: 1,
            log_time: 5,
            publish_time: 5,
        };
        w.write_to_known_channel(&h, &data).unwrap();
        w.finish().unwrap();
    }
    fails(
        &["solve", unk.to_str().unwrap(), "-o", o],
        &out,
        &[
            "/temperature",
            "sensor_msgs/msg/Temperature",
            "--skip-unknown",
        ],
    );
    // Skipped, it is a bag without arrivals: still an error, still no output.
    fails(
        &["solve", unk.to_str().unwrap(), "-o", o, "--skip-unknown"],
        &out,
        &["no SourceSet"],
    );

    // NaN and negative sigmas.
    for (s, text) in [(f64::NAN, "sigma_s = NaN"), (-1e-6, "sigma_s = -0.000001")] {
        let b = d.join("sigma.mcap");
        let mut sig = vec![1e-6; 40];
        sig[21] = s;
        write_arrivals_bag(&b, &sig);
        fails(
            &["solve", b.to_str().unwrap(), "-o", o],
            &out,
            &[text, "must be positive and finite", "log time 220000000 ns"],
        );
    }
    // A failed solve leaves an existing output untouched.
    std::fs::write(&out, b"previous").unwrap();
    let o2 = pn(&["solve", cut.to_str().unwrap(), "-o", o]);
    assert_eq!(o2.status.code(), Some(1));
    assert_eq!(std::fs::read(&out).unwrap(), b"previous");
    std::fs::remove_dir_all(d).ok();
}

#[test]
fn bad_tempo2_files_are_clear_errors_without_output() {
    let d = tmp("badtim");
    let out = d.join("arrivals.mcap");
    let o = out.to_str().unwrap();
    let src = set_dir("gbt_6h_10s");
    // Copies of four pulsars' files, one of which is then damaged.
    let four = &SIX[..4];
    let copy = |p: &str| {
        let par = d.join(format!("{p}.par"));
        let tim = d.join(format!("{p}.tim"));
        std::fs::copy(src.join("par").join(format!("{p}.par")), &par).unwrap();
        let text = read_text(&src.join("flat_1us").join(format!("{p}.tim.gz"))).unwrap();
        std::fs::write(&tim, text).unwrap();
        (par, tim)
    };
    let files: Vec<(PathBuf, PathBuf)> = four.iter().map(|p| copy(p)).collect();
    let args = |files: &[(PathBuf, PathBuf)]| -> Vec<String> {
        let mut a = vec!["import-tim".to_string()];
        for (p, t) in files {
            a.extend([
                "--par".into(),
                p.display().to_string(),
                "--tim".into(),
                t.display().to_string(),
            ]);
        }
        a.extend(["-o".into(), o.to_string()]);
        a
    };
    let run = |want: &[&str]| {
        let a = args(&files);
        let a: Vec<&str> = a.iter().map(String::as_str).collect();
        fails(&a, &out, want);
    };
    let tim = &files[1].1;
    let good_tim = std::fs::read_to_string(tim).unwrap();
    let line_no = |text: &str, k: usize| {
        text.lines()
            .enumerate()
            .filter(|(_, l)| l.starts_with(four[1]))
            .nth(k)
            .unwrap()
            .0
    };

    // A malformed TOA line (the MJD is not a number).
    let k = line_no(&good_tim, 3);
    let bad: Vec<String> = good_tim
        .lines()
        .enumerate()
        .map(|(i, l)| {
            if i == k {
                l.replacen(" 608", " 6O8", 1)
            } else {
                l.to_string()
            }
        })
        .collect();
    std::fs::write(tim, bad.join("\n")).unwrap();
    run(&[&format!("line {}", k + 1), "MJD"]);

    // Negative and NaN TOA errors.
    for e in ["-1.0", "nan"] {
        let bad: Vec<String> = good_tim
            .lines()
            .enumerate()
            .map(|(i, l)| {
                if i == k {
                    let mut f: Vec<&str> = l.split_whitespace().collect();
                    f[3] = e;
                    f.join(" ")
                } else {
                    l.to_string()
                }
            })
            .collect();
        std::fs::write(tim, bad.join("\n")).unwrap();
        run(&[&format!("line {}", k + 1), "error", "positive, finite"]);
    }
    std::fs::write(tim, &good_tim).unwrap();

    // A .par without F0.
    let par = &files[2].0;
    let good_par = std::fs::read_to_string(par).unwrap();
    let no_f0: String = good_par
        .lines()
        .filter(|l| !l.starts_with("F0 "))
        .map(|l| format!("{l}\n"))
        .collect();
    std::fs::write(par, no_f0).unwrap();
    run(&["no F0 line"]);
    // A binary model is refused unless allowed.
    std::fs::write(par, format!("{good_par}BINARY BT\nPB 1.5\n")).unwrap();
    run(&["binary orbit", "--allow-unmodelled"]);
    std::fs::write(par, &good_par).unwrap();

    // Unpaired files.
    let a = [
        "import-tim",
        "--par",
        "a.par",
        "--tim",
        "a.tim",
        "--par",
        "b.par",
        "-o",
        o,
    ];
    fails(&a, &out, &["2 --par but 1 --tim"]);
    // A key the engine does not interpret is imported with a warning.
    std::fs::write(par, format!("{good_par}NEWKEY 42\n")).unwrap();
    let a = args(&files);
    let a: Vec<&str> = a.iter().map(String::as_str).collect();
    let o = pn(&a);
    assert!(o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("warning: ") && err.contains("NEWKEY 42 is not interpreted"),
        "{err}"
    );
    std::fs::write(par, &good_par).unwrap();
    // And the good files import.
    ok(&a);
    assert!(out.is_file());
    std::fs::remove_dir_all(d).ok();
}
