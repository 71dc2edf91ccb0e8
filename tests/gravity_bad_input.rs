//! Bad input for the gravitational delay gets a clear error and no fix
//! rather than a wrong one: an unreadable ephemeris, one that does not cover
//! the data's span, and `.par` files whose PLANET_SHAPIRO or EPHEM the
//! engine cannot honour.

mod common;

use std::path::{Path, PathBuf};
use std::process::Command;

use pulsar_nav::bag::{BagReader, BagWriter, KnownMessage, Qos, WriterOptions};
use pulsar_nav::msg::{PulseArrival, SourceSet, Truth};
use pulsar_nav::offline::solve::{solve_bag, SolveOptions};
use pulsar_nav::params::{load_params_file, nav_setup, NODE_NAME};

const BIN: &str = env!("CARGO_BIN_EXE_pulsar-nav");

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!(
        "pulsar-nav-gravity-bad-{}-{name}",
        std::process::id()
    ));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn helio_sun() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("bags/helio_sun.mcap")
}

/// Runs pulsar-nav, which must fail with every `want` in its stderr and
/// leave no output file.
fn fails(args: &[&str], out: &Path, want: &[&str]) {
    let o = Command::new(BIN).args(args).output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success(), "{args:?} succeeded");
    for w in want {
        assert!(err.contains(w), "{args:?}: {err:?} lacks {w:?}");
    }
    assert!(!out.exists(), "{} written", out.display());
}

#[test]
fn unreadable_ephemeris_is_refused_naming_the_file() {
    let d = tmp("unreadable");
    let out = d.join("fixes.mcap");
    let o = out.to_str().unwrap();
    let bag = helio_sun();
    let b = bag.to_str().unwrap();
    fails(
        &["solve", b, "-o", o, "--ephemeris", "/nonexistent/de440.bsp"],
        &out,
        &["ephemeris.files", "/nonexistent/de440.bsp"],
    );
    let junk = d.join("de440.bsp");
    std::fs::write(&junk, vec![7u8; 5000]).unwrap();
    fails(
        &["solve", b, "-o", o, "--ephemeris", junk.to_str().unwrap()],
        &out,
        &["ephemeris.files", "de440.bsp"],
    );
    // The same through a parameter file (relative to its directory).
    let p = d.join("params.yaml");
    std::fs::write(
        &p,
        format!("{NODE_NAME}:\n  ros__parameters:\n    ephemeris:\n      files: [missing.bsp]\n"),
    )
    .unwrap();
    let e = nav_setup(&load_params_file(&p, NODE_NAME).unwrap())
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("ephemeris.files") && e.contains(&d.join("missing.bsp").display().to_string()),
        "{e}"
    );
}

/// `bags/helio_sun.mcap` with its time origin moved to `origin_mjd`.
fn moved(dir: &Path, origin_mjd: &str) -> PathBuf {
    let out = dir.join("moved.mcap");
    let r = BagReader::open(helio_sun()).unwrap();
    let mut w = BagWriter::create_with(&out, WriterOptions::deterministic()).unwrap();
    let ts = w
        .add_topic::<SourceSet>("/source_set", Qos::LATCHED)
        .unwrap();
    let ta = w
        .add_topic::<PulseArrival>("/pulse_arrivals", Qos::DEFAULT)
        .unwrap();
    let tt = w.add_topic::<Truth>("/truth", Qos::DEFAULT).unwrap();
    for m in r.messages() {
        let m = m.unwrap();
        let (l, p) = (m.log_time_ns, m.publish_time_ns);
        match m.decode_known().unwrap() {
            KnownMessage::SourceSet(mut s) => {
                assert_eq!(s.propagation_model, "sun");
                s.time_origin_mjd = origin_mjd.into();
                w.write(&ts, l, p, &s).unwrap();
            }
            KnownMessage::PulseArrival(a) => w.write(&ta, l, p, &a).unwrap(),
            KnownMessage::Truth(t) => w.write(&tt, l, p, &t).unwrap(),
            other => panic!("unexpected {other:?}"),
        }
    }
    w.finish().unwrap();
    out
}

#[test]
fn data_outside_the_ephemeris_span_get_no_fix_and_the_span_is_named() {
    let d = tmp("span");
    // 2059: outside the embedded DE421's 2024-2034.
    let bag = moved(&d, "73000");
    let mut m = pulsar_nav::params::ParamMap::new();
    for (k, x) in [
        ("solver.window_s", "600.0"),
        ("solver.fix_interval_s", "60.0"),
        ("solver.alignment", "centred"),
    ] {
        m.insert(
            k.into(),
            pulsar_nav::params::parse_param_value(k, x).unwrap(),
        );
    }
    let setup = nav_setup(&m).unwrap();
    let opts = SolveOptions {
        setup,
        skip_unknown: false,
    };
    let out = d.join("fixes.mcap");
    let s = solve_bag(&bag, &out, &opts, &mut |_, _| {}).unwrap();
    assert_eq!(s.fixes, 0, "a fix outside the ephemeris span");
    assert!(s.failed_epochs > 0);
    let why = s.first_failure.unwrap();
    assert!(
        why.contains("the ephemeris covers 2023-12-26")
            && why.contains("2034-01-05")
            && why.contains("2058-09-29")
            && why.contains("--ephemeris"),
        "{why}"
    );
    // Inside the span the same bag solves (the control).
    let ok = moved(&tmp("span-ok"), "60800");
    let s = solve_bag(&ok, &d.join("ok.mcap"), &opts, &mut |_, _| {}).unwrap();
    assert!(s.fixes > 100, "{}", s.fixes);
    assert_eq!(s.propagation.as_deref(), Some("sun"));
}

#[test]
fn unknown_declared_model_or_clock_scale_is_refused() {
    let d = tmp("declared");
    let out = d.join("fixes.mcap");
    for (field, value, want) in [
        ("model", "jupiter", "propagation_model"),
        ("scale", "UTC(NIST)", "clock_timescale"),
    ] {
        let src = moved(&d, "60800");
        let bag = d.join(format!("{field}.mcap"));
        let r = BagReader::open(&src).unwrap();
        let mut w = BagWriter::create_with(&bag, WriterOptions::deterministic()).unwrap();
        let ts = w
            .add_topic::<SourceSet>("/source_set", Qos::LATCHED)
            .unwrap();
        let ta = w
            .add_topic::<PulseArrival>("/pulse_arrivals", Qos::DEFAULT)
            .unwrap();
        for m in r.messages() {
            let m = m.unwrap();
            let (l, p) = (m.log_time_ns, m.publish_time_ns);
            match m.decode_known().unwrap() {
                KnownMessage::SourceSet(mut s) => {
                    if field == "model" {
                        s.propagation_model = value.into();
                    } else {
                        s.clock_timescale = value.into();
                    }
                    w.write(&ts, l, p, &s).unwrap();
                }
                KnownMessage::PulseArrival(a) => w.write(&ta, l, p, &a).unwrap(),
                _ => {}
            }
        }
        w.finish().unwrap();
        fails(
            &["solve", bag.to_str().unwrap(), "-o", out.to_str().unwrap()],
            &out,
            &[want, value],
        );
    }
}

#[test]
fn pars_whose_planet_shapiro_or_ephem_cannot_be_honoured_are_refused() {
    let d = tmp("pars");
    let src = common::pint::set_dir("gbt_6h_10s");
    let four = ["J1730-2304", "J2322+2057", "B0021-72N", "B1937+21"];
    let mut files = Vec::new();
    for p in four {
        let par = d.join(format!("{p}.par"));
        std::fs::copy(src.join("par").join(format!("{p}.par")), &par).unwrap();
        files.push((par, src.join("pint_1us").join(format!("{p}.tim.gz"))));
    }
    let out = d.join("arrivals.mcap");
    let o = out.to_str().unwrap().to_string();
    let args = |extra: &[&str]| -> Vec<String> {
        let mut a = vec!["import-tim".to_string()];
        for (p, t) in &files {
            a.extend([
                "--par".into(),
                p.display().to_string(),
                "--tim".into(),
                t.display().to_string(),
            ]);
        }
        a.extend(extra.iter().map(|s| s.to_string()));
        a.extend(["-o".into(), o.clone()]);
        a
    };
    let run = |extra: &[&str], want: &[&str]| {
        let a = args(extra);
        let a: Vec<&str> = a.iter().map(String::as_str).collect();
        fails(&a, &out, want);
    };
    let par = files[1].0.clone();
    let good = std::fs::read_to_string(&par).unwrap();
    assert!(good.contains("EPHEM DE421") && good.contains("PLANET_SHAPIRO N"));

    // EPHEM DE440 while only the embedded DE421 is loaded.
    std::fs::write(&par, good.replace("EPHEM DE421", "EPHEM DE440")).unwrap();
    run(
        &[],
        &["J2322+2057.par", "EPHEM DE440", "DE421", "--ephemeris"],
    );
    // A kernel whose name does not say which ephemeris it is.
    let anon = d.join("planets.bsp");
    std::fs::copy(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("data/ephemeris/de421_2024_2034.bsp"),
        &anon,
    )
    .unwrap();
    run(
        &["--ephemeris", anon.to_str().unwrap()],
        &["EPHEM DE421", "planets.bsp", "not told by the file name"],
    );
    // PLANET_SHAPIRO with a value that is neither Y nor N.
    std::fs::write(
        &par,
        good.replace("PLANET_SHAPIRO N", "PLANET_SHAPIRO maybe"),
    )
    .unwrap();
    run(
        &[],
        &[
            "PLANET_SHAPIRO",
            "maybe",
            "Y (the Sun and the planets) or N",
        ],
    );
    // One par with the planets, the others without: no single declared model.
    std::fs::write(&par, good.replace("PLANET_SHAPIRO N", "PLANET_SHAPIRO Y")).unwrap();
    run(
        &[],
        &["J2322+2057.par implies propagation model planets", "sun"],
    );

    // The good pars import, declaring the Sun (tempo2/PINT always apply it)
    // and a UTC clock (observatory TOAs).
    std::fs::write(&par, &good).unwrap();
    let a = args(&[]);
    let a: Vec<&str> = a.iter().map(String::as_str).collect();
    let st = Command::new(BIN).args(&a).output().unwrap();
    assert!(
        st.status.success(),
        "{}",
        String::from_utf8_lossy(&st.stderr)
    );
    let r = BagReader::open(&out).unwrap();
    let set = r
        .messages()
        .find_map(|m| match m.unwrap().decode_known().unwrap() {
            KnownMessage::SourceSet(s) => Some(s),
            _ => None,
        })
        .unwrap();
    assert_eq!(set.propagation_model, "sun");
    assert_eq!(set.clock_timescale, "UTC");
    assert_eq!(set.time_origin_mjd, "60795");
}
