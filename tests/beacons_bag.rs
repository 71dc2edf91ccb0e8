//! `bags/lunar.mcap` (issue 12): its `SourceSet` carries the lunar
//! preset's beacons exactly, and `solve` on it, from the bag's own
//! `SourceSet` or with `launch_params/lunar.yaml`, gives fixes whose errors
//! against the truth are their own σ (RMS error / RMS σ in [0.9, 1.1]).

use std::path::PathBuf;
use std::process::Command;

use pulsar_nav::bag::BagReader;
use pulsar_nav::msg::convert::frame_from_set;
use pulsar_nav::msg::SourceSet;
use pulsar_nav::offline::report::make_report;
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

#[test]
fn solving_the_bag_gives_fixes_at_their_sigma() {
    let dir = tmp("solve");
    for (k, (flags, min_fixes)) in [
        (
            &[
                "--method",
                "window",
                "--window-s",
                "10",
                "--degree",
                "4",
                "--fix-interval-s",
                "10",
            ][..],
            140,
        ),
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
    }
    std::fs::remove_dir_all(dir).ok();
}
