//! `bags/lunar.mcap` (issue 12): its `SourceSet` carries the lunar
//! preset's beacons exactly, and `solve` on it, from the bag's own
//! `SourceSet` or with `launch_params/lunar.yaml`, gives fixes whose errors
//! against the truth are their own σ (RMS error / RMS σ in [0.9, 1.1]).

use std::path::PathBuf;
use std::process::Command;

use pulsar_nav::bag::BagReader;
use pulsar_nav::msg::convert::frame_from_set;
use pulsar_nav::msg::{NavFix, SourceSet};
use pulsar_nav::offline::report::make_report;
use pulsar_nav::offline::report_beacons::{beacon_plots, beacon_tracks};
use pulsar_nav::offline::TOPIC_SOURCE_SET;
use pulsar_nav::sim::beacons::BeaconScenario;

const BIN: &str = env!("CARGO_BIN_EXE_pulsar-nav");

fn bag() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("bags/lunar.mcap")
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!(
        "pulsar-nav-beacons-bag-{}-{name}",
        std::process::id()
    ));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

#[test]
fn the_bag_carries_the_lunar_beacons_exactly() {
    let r = BagReader::open(bag()).unwrap();
    let set: SourceSet = r
        .messages()
        .map(Result::unwrap)
        .find(|m| m.channel.topic == TOPIC_SOURCE_SET)
        .expect("a SourceSet")
        .decode()
        .unwrap();
    assert_eq!(set.time_origin_mjd, "60800");
    assert_eq!(set.time_scale, "TDB");
    let frame = frame_from_set(&set).unwrap();
    let preset = BeaconScenario::lunar(false).unwrap();
    assert_eq!(frame.len(), preset.sources.len());
    for (a, b) in frame.sources().iter().zip(&preset.sources) {
        let (x, y) = (a.as_beacon().unwrap(), b.as_beacon().unwrap());
        assert_eq!(a.name, b.name);
        assert_eq!(x.spec, y.spec, "{}", a.name);
        assert_eq!(x.clock, y.clock, "{}", a.name);
        assert_eq!(x.context.time_origin, y.context.time_origin);
        assert_eq!(x.context.shapiro, y.context.shapiro);
    }
}

/// The window solver the bag's figures are quoted for (README, bags/README.md).
const WINDOW_10S_DEGREE_4: [&str; 8] = [
    "--method",
    "window",
    "--window-s",
    "10",
    "--degree",
    "4",
    "--fix-interval-s",
    "10",
];

#[test]
fn solving_the_bag_gives_fixes_at_their_sigma() {
    let dir = tmp("solve");
    for (k, (flags, min_fixes)) in [
        (&WINDOW_10S_DEGREE_4[..], 140),
        (&["--params", "launch_params/lunar.yaml"][..], 140),
    ]
    .into_iter()
    .enumerate()
    {
        let fixes = dir.join(format!("fixes{k}.mcap"));
        let out = Command::new(BIN)
            .current_dir(env!("CARGO_MANIFEST_DIR"))
            .arg("solve")
            .arg(bag())
            .arg("-o")
            .arg(&fixes)
            .args(flags)
            .output()
            .unwrap();
        assert!(
            out.status.success(),
            "{flags:?}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        let rep = make_report(&fixes, None, &dir.join(format!("report{k}"))).unwrap();
        // The fixes bag's SourceSet (the bag's own, or the parameters')
        // still describes the four beacons.
        assert_eq!(beacon_tracks(&fixes).unwrap().len(), 4, "{flags:?}");
        let s = rep.stats.expect("truth in the fixes bag");
        assert_eq!(rep.invalid, 0, "{flags:?}");
        assert!(s.n >= min_fixes, "{flags:?}: {} fixes", s.n);
        let q = s.rms_3d_m / s.rms_sigma_3d_m;
        eprintln!(
            "{flags:?}: {} fixes, RMS {:.4} m, RMS sigma {:.4} m, ratio {q:.3}, worst {:.3} m",
            s.n, s.rms_3d_m, s.rms_sigma_3d_m, s.max_3d_m
        );
        assert!((0.9..=1.1).contains(&q), "{flags:?}: RMS/sigma {q}");
        // No fix is an outlier of its own covariance (5 sigma of the RMS).
        assert!(
            s.max_3d_m < 5.0 * s.rms_sigma_3d_m,
            "{flags:?}: worst {}",
            s.max_3d_m
        );
        // The residuals and chi-square are those of the beacon model: until
        // the range residual scaled ct by the Doppler factor, every
        // residual was ~1e6 m, chi2/dof ~1e14 and every fix "degraded".
        let fx = fix_details(&fixes);
        let (chi2, dof) = fx.iter().fold((0.0, 0u64), |(c, d), (f, _)| {
            (c + f.chi2, d + u64::from(f.dof))
        });
        let per_dof = chi2 / dof as f64;
        let ok = fx.iter().filter(|(f, _)| f.status == NavFix::OK).count();
        let worst_normalised = fx
            .iter()
            .flat_map(|(f, _)| f.sources.iter().filter(|r| r.used))
            .map(|r| r.normalized_residual.abs())
            .fold(0.0, f64::max);
        eprintln!(
            "{flags:?}: chi2/dof {per_dof:.3} over {dof} dof, {ok} of {} OK, worst |normalised residual| {worst_normalised:.2}",
            fx.len()
        );
        assert!(
            (0.8..=1.25).contains(&per_dof),
            "{flags:?}: chi2/dof {per_dof}"
        );
        assert!(
            ok * 100 >= 95 * fx.len(),
            "{flags:?}: {ok} of {} OK",
            fx.len()
        );
        assert!(worst_normalised < 6.0, "{flags:?}: {worst_normalised}");
    }
    std::fs::remove_dir_all(dir).ok();
}

#[test]
fn report_plots_each_beacons_range_and_doppler() {
    let dir = tmp("report");
    let fixes = dir.join("fixes.mcap");
    let out = Command::new(BIN)
        .arg("solve")
        .arg(bag())
        .arg("-o")
        .arg(&fixes)
        .args(["--method", "window", "--window-s", "10", "--degree", "4"])
        .args(["--fix-interval-s", "10"])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let tracks = beacon_tracks(&fixes).unwrap();
    let names: Vec<&str> = tracks.iter().map(|t| t.name.as_str()).collect();
    assert_eq!(names, ["LUNA-1", "LUNA-2", "LUNA-3", "LUNA-4"]);
    // The preset's orbits: a receiver 100 km up and beacons between
    // perilune 2457 km and apolune 9827 km from the Moon's centre.
    let preset = BeaconScenario::lunar(false).unwrap();
    for (t, src) in tracks.iter().zip(&preset.sources) {
        assert!(t.range_m.len() >= 140, "{}: {}", t.name, t.range_m.len());
        assert_eq!(t.range_m.len(), t.doppler.len());
        for &(_, r) in &t.range_m {
            assert!((0.5e6..11.7e6).contains(&r), "{}: range {r}", t.name);
        }
        // D − 1 is the line-of-sight speed over c: the Moon's ~1 km/s
        // about the Earth-Moon barycentre, the Earth's 30 km/s about the
        // Sun, the beacon's ≤ 2.1 km/s about the Moon (≤ 1.2e-4 in all).
        for &(_, d) in &t.doppler {
            assert!((d - 1.0).abs() < 1.2e-4, "{}: D {d}", t.name);
        }
        assert!(src.as_beacon().is_some());
    }
    let files = beacon_plots(&fixes, &dir).unwrap();
    assert_eq!(files.len(), 2);
    for f in files {
        let svg = std::fs::read_to_string(&f).unwrap();
        assert!(svg.contains("LUNA-4"), "{}", f.display());
    }
    // `report` twice into the same directory: the second replaces the first.
    let rd = dir.join("rep");
    for _ in 0..2 {
        let out = Command::new(BIN)
            .arg("report")
            .arg(&fixes)
            .arg("-o")
            .arg(&rd)
            .output()
            .unwrap();
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        assert!(rd.join("beacon_doppler.svg").is_file());
    }
    // A pulsar bag has no beacon plots.
    let pf = dir.join("rest.mcap");
    let out = Command::new(BIN)
        .arg("solve")
        .arg(bag().with_file_name("rest_1ns.mcap"))
        .arg("-o")
        .arg(&pf)
        .args(["--method", "octet", "--fix-interval-s", "1"])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(beacon_plots(&pf, &dir.join("rest")).unwrap().is_empty());
    std::fs::remove_dir_all(dir).ok();
}

#[test]
fn beacon_presets_refuse_options_they_do_not_have() {
    let dir = tmp("refuse");
    for extra in [
        &["--gravity", "sun"][..],
        &["--params", "launch_params/lunar.yaml"][..],
        &["--elevation-mask-deg", "10"][..],
    ] {
        let out = Command::new(BIN)
            .current_dir(env!("CARGO_MANIFEST_DIR"))
            .args(["simulate", "--scenario", "lunar", "--duration-s", "10"])
            .args(extra)
            .arg("-o")
            .arg(dir.join("x.mcap"))
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success(), "{extra:?} was accepted");
        assert!(
            err.contains(extra[0]) && err.contains("beacon presets"),
            "{extra:?}: {err}"
        );
        assert!(!dir.join("x.mcap").exists());
    }
    std::fs::remove_dir_all(dir).ok();
}

/// Every beacon preset through the CLI: simulate (noise-free) → bag →
/// solve from the bag's own SourceSet → every fix within 1 mm of the truth.
#[test]
fn each_beacon_preset_survives_the_bag_to_a_millimetre() {
    let dir = tmp("presets");
    for preset in ["beacons-leo", "lunar", "lunar-surface"] {
        let arrivals = dir.join(format!("{preset}.mcap"));
        let fixes = dir.join(format!("{preset}-fixes.mcap"));
        for args in [
            vec![
                "simulate".to_string(),
                "--scenario".into(),
                preset.into(),
                "--duration-s".into(),
                "300".into(),
                "--noise-s".into(),
                "0".into(),
                "--truth-interval-s".into(),
                "10".into(),
                "-o".into(),
                arrivals.display().to_string(),
            ],
            [
                "solve",
                &arrivals.display().to_string(),
                "-o",
                &fixes.display().to_string(),
            ]
            .into_iter()
            .chain(WINDOW_10S_DEGREE_4)
            .map(str::to_string)
            .collect(),
        ] {
            let out = Command::new(BIN).args(&args).output().unwrap();
            assert!(
                out.status.success(),
                "{args:?}: {}",
                String::from_utf8_lossy(&out.stderr)
            );
        }
        let rep = make_report(&fixes, None, &dir.join(format!("{preset}-report"))).unwrap();
        let s = rep.stats.expect("truth");
        eprintln!("{preset}: {} fixes, worst {:.3e} m", s.n, s.max_3d_m);
        assert_eq!(rep.invalid, 0, "{preset}");
        assert!(s.n >= 25, "{preset}: {} fixes", s.n);
        assert!(s.max_3d_m < 1e-3, "{preset}: worst {} m", s.max_3d_m);
    }
    std::fs::remove_dir_all(dir).ok();
}

fn source_set_of(path: &std::path::Path) -> (SourceSet, String) {
    let r = BagReader::open(path).unwrap();
    let m = r
        .messages()
        .map(Result::unwrap)
        .find(|m| m.channel.topic == TOPIC_SOURCE_SET)
        .expect("a SourceSet");
    let hash = m
        .channel
        .metadata
        .get("topic_type_hash")
        .cloned()
        .unwrap_or_default();
    (m.decode().unwrap(), hash)
}

/// Each NavFix as decoded and as its CDR bytes (NaN pre-fit residuals
/// make the decoded fixes unequal to themselves; the bytes compare).
fn fix_details(path: &std::path::Path) -> Vec<(pulsar_nav::msg::NavFix, Vec<u8>)> {
    BagReader::open(path)
        .unwrap()
        .messages()
        .map(Result::unwrap)
        .filter(|m| m.channel.topic == pulsar_nav::offline::TOPIC_FIX_DETAIL)
        .map(|m| (m.decode().unwrap(), m.data))
        .collect()
}

/// `tests/data/lunar_sourcedef_v1.mcap` was recorded with the v1
/// `SourceDef` (beacons as text in `pepoch_mjd`; see tests/data/README.md).
/// It still reads: to the same `SourceSet` as the same simulation written
/// today, and to the same fixes, message for message.
#[test]
fn an_old_layout_bag_reads_and_solves_as_before() {
    use pulsar_nav::msg::{legacy, type_hash, RosMessage, SourceDef};
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let old = root.join("tests/data/lunar_sourcedef_v1.mcap");
    let dir = tmp("v1");
    let new = dir.join("lunar_60s.mcap");
    let run = |args: &[&str]| {
        let out = Command::new(BIN).args(args).output().unwrap();
        assert!(
            out.status.success(),
            "{args:?}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
    };
    // The command in tests/data/README.md.
    run(&[
        "simulate",
        "--scenario",
        "lunar",
        "--duration-s",
        "60",
        "--noise-s",
        "1e-9",
        "--sample-s",
        "1",
        "--truth-interval-s",
        "10",
        "--seed",
        "1",
        "-o",
        new.to_str().unwrap(),
    ]);
    let (old_set, old_hash) = source_set_of(&old);
    let (new_set, new_hash) = source_set_of(&new);
    // The bags really have two layouts, and the old one is v1.
    assert_eq!(old_hash, legacy::v1_type_hash().unwrap());
    assert_eq!(new_hash, type_hash(SourceSet::TYPE_NAME).unwrap());
    assert_ne!(old_hash, new_hash);
    // The old text became BeaconDefs: the same set as written today.
    assert_eq!(old_set.sources.len(), 4);
    for d in &old_set.sources {
        assert_eq!(d.kind, SourceDef::KIND_BEACON, "{}", d.name);
        assert_eq!(d.beacon.len(), 1, "{}", d.name);
        assert_eq!(d.pepoch_mjd, "", "{}", d.name);
    }
    assert_eq!(old_set, new_set);
    // And the same fixes (5 over the minute, as the v1 pulsar-nav made).
    let flags = WINDOW_10S_DEGREE_4;
    let (fa, fb) = (dir.join("fixes_old.mcap"), dir.join("fixes_new.mcap"));
    for (bag, out) in [(&old, &fa), (&new, &fb)] {
        let mut args = vec!["solve", bag.to_str().unwrap(), "-o", out.to_str().unwrap()];
        args.extend(flags);
        run(&args);
    }
    let (a, b) = (fix_details(&fa), fix_details(&fb));
    assert_eq!(a.len(), 5);
    assert!(a
        .iter()
        .all(|(f, _)| f.status != pulsar_nav::msg::NavFix::INVALID));
    let bytes = |v: &[(pulsar_nav::msg::NavFix, Vec<u8>)]| -> Vec<Vec<u8>> {
        v.iter().map(|(_, b)| b.clone()).collect()
    };
    assert_eq!(bytes(&a), bytes(&b));
    std::fs::remove_dir_all(dir).ok();
}
