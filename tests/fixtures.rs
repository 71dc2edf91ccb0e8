//! The committed fixture bags (`bags/`): regeneration with the commands in
//! `bags/README.md` is byte for byte deterministic, and solving each bag
//! with the documented flags reproduces the accuracy table of that README.

use std::path::{Path, PathBuf};
use std::process::Command;

use pulsar_nav::bag::BagReader;
use pulsar_nav::offline::report::make_report;

const BIN: &str = env!("CARGO_BIN_EXE_pulsar-nav");

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn readme() -> String {
    std::fs::read_to_string(root().join("bags/README.md")).expect("bags/README.md")
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("pulsar-nav-fixtures-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn run(args: &[String]) {
    let out = Command::new(BIN)
        .args(args)
        .output()
        .expect("run pulsar-nav");
    assert!(
        out.status.success(),
        "pulsar-nav {args:?} failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
}

/// The `pulsar-nav simulate ... -o bags/X.mcap` lines of the README.
fn simulate_commands() -> Vec<(Vec<String>, String)> {
    readme()
        .lines()
        .filter_map(|l| l.strip_prefix("pulsar-nav simulate "))
        .map(|rest| {
            let mut args: Vec<String> = std::iter::once("simulate".to_string())
                .chain(rest.split_whitespace().map(str::to_string))
                .collect();
            let k = args
                .iter()
                .position(|a| a == "-o")
                .expect("-o in the command");
            let out = args.remove(k + 1);
            args.remove(k);
            (args, out)
        })
        .collect()
}

#[test]
fn regeneration_is_byte_for_byte_deterministic() {
    let cmds = simulate_commands();
    assert_eq!(cmds.len(), 6, "six fixture commands in bags/README.md");
    let dir = tmp("regen");
    for (mut args, out) in cmds {
        let committed = root().join(&out);
        let name = Path::new(&out).file_name().unwrap();
        let fresh = dir.join(name);
        args.push("-o".into());
        args.push(fresh.display().to_string());
        run(&args);
        let a = std::fs::read(&committed).unwrap();
        let b = std::fs::read(&fresh).unwrap();
        assert!(a.len() <= 2_000_000, "{out}: {} bytes, over 2 MB", a.len());
        assert!(
            a == b,
            "{out}: regenerated bag differs from the committed one ({} vs {} bytes)",
            a.len(),
            b.len()
        );
        // The rosbag2 metadata's times come from the log times.
        let r = BagReader::open(&committed).unwrap();
        let first = r.messages().next().unwrap().unwrap().log_time_ns;
        let yaml = r.rosbag2_metadata().unwrap();
        assert!(
            yaml.contains(&format!("nanoseconds_since_epoch: {first}\n")),
            "{out}: starting_time is not the first log time {first}"
        );
        assert!(
            first < 1_000_000_000_000,
            "{out}: log time {first} looks like a wall clock"
        );
        assert!(yaml.contains(&format!("path: \"{}\"", name.to_string_lossy())));
    }
    std::fs::remove_dir_all(dir).ok();
}

struct Row {
    bag: String,
    flags: Vec<String>,
    fixes: usize,
    rms: f64,
    sigma: f64,
    check_ratio: bool,
}

fn accuracy_rows() -> Vec<Row> {
    let text = readme();
    let tick = |c: &str| c.trim().trim_matches('`').to_string();
    text.lines()
        .filter(|l| l.starts_with("| `") && l.matches('|').count() == 8)
        .map(|l| {
            let c: Vec<&str> = l.split('|').map(str::trim).collect();
            Row {
                bag: tick(c[1]),
                flags: tick(c[2]).split_whitespace().map(str::to_string).collect(),
                fixes: c[3].parse().unwrap(),
                rms: c[4].parse().unwrap(),
                sigma: c[5].parse().unwrap(),
                check_ratio: c[7] == "yes",
            }
        })
        .collect()
}

#[test]
fn replaying_each_bag_reproduces_the_recorded_accuracy() {
    let rows = accuracy_rows();
    assert_eq!(
        rows.len(),
        14,
        "fourteen rows in the accuracy table of bags/README.md"
    );
    let dir = tmp("replay");
    for (k, r) in rows.iter().enumerate() {
        let fixes = dir.join(format!("fixes{k}.mcap"));
        let mut args = vec![
            "solve".to_string(),
            root().join("bags").join(&r.bag).display().to_string(),
            "-o".into(),
            fixes.display().to_string(),
        ];
        args.extend(r.flags.iter().cloned());
        run(&args);
        let rep = make_report(&fixes, None, &dir.join(format!("report{k}"))).unwrap();
        let s = rep.stats.expect("truth in the fixes bag");
        let what = format!("{} {:?}", r.bag, r.flags);
        assert_eq!(rep.invalid, 0, "{what}");
        assert_eq!(s.n, r.fixes, "{what}: fix count");
        assert!(
            (s.rms_3d_m / r.rms - 1.0).abs() < 0.02,
            "{what}: RMS {} vs recorded {}",
            s.rms_3d_m,
            r.rms
        );
        assert!(
            (s.rms_sigma_3d_m / r.sigma - 1.0).abs() < 0.02,
            "{what}: sigma {} vs recorded {}",
            s.rms_sigma_3d_m,
            r.sigma
        );
        if r.check_ratio {
            let q = s.rms_3d_m / s.rms_sigma_3d_m;
            assert!((0.8..=1.25).contains(&q), "{what}: error/sigma {q}");
        }
    }
    std::fs::remove_dir_all(dir).ok();
}
