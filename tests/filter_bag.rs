//! The committed filter bag `bags/xnav_iss.mcap` (an ISS-like orbit under
//! the simulator's truth dynamics, the five X-ray navigation pulsars
//! observed one at a time, one TOA per 60-s dwell, σ in [1, 5] µs, 6 h)
//! and its parameter file `bags/xnav_iss_filter.yaml`: the file's initial
//! state is the bag's first truth sample offset by (+6, −8, 0) km and
//! (0, +0.6, −0.8) m/s (so 10 km and 1 m/s off), and `solve` with it gives
//! these figures: first fix 9980 m off (σ 10 km), after 3 h RMS 153 m,
//! RMS σ 244 m. `tests/ros_e2e.rs` replays the same bag through the
//! node.

use std::path::{Path, PathBuf};

use pulsar_nav::bag::BagReader;
use pulsar_nav::msg::{NavFix, RosMessage, Truth};
use pulsar_nav::offline::solve::{solve_bag, SolveOptions};
use pulsar_nav::params::{load_params_file, nav_setup, ParamValue, NODE_NAME};

fn path(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("bags")
        .join(name)
}

fn decoded<T: RosMessage>(p: &Path) -> Vec<T> {
    BagReader::open(p)
        .unwrap()
        .messages()
        .map(Result::unwrap)
        .filter(|m| m.channel.schema_name == T::TYPE_NAME)
        .map(|m| m.decode().unwrap())
        .collect()
}

fn seconds(sec: i64, frac: f64) -> f64 {
    sec as f64 + frac
}

#[test]
fn the_parameter_files_initial_state_is_the_bags_truth_offset_by_10_km_and_1_mps() {
    let truth: Vec<Truth> = decoded(&path("xnav_iss.mcap"));
    let t0 = &truth[0];
    let m = load_params_file(path("xnav_iss_filter.yaml"), NODE_NAME).unwrap();
    let get = |k: &str| m.get(k).unwrap_or_else(|| panic!("{k} not in the file"));
    let clock = seconds(t0.epoch.sec, t0.epoch.attos as f64 * 1e-18);
    let want = [
        ("filter.initial.clock_s", vec![clock]),
        ("filter.initial.time_s", vec![seconds(t0.t.sec, t0.t.frac)]),
        (
            "filter.initial.position_m",
            vec![t0.x + 6e3, t0.y - 8e3, t0.z],
        ),
        (
            "filter.initial.velocity_mps",
            vec![t0.vx, t0.vy + 0.6, t0.vz - 0.8],
        ),
    ];
    for (k, w) in &want {
        eprintln!("{k}: {w:?}");
    }
    for (k, w) in want {
        let have = match get(k) {
            ParamValue::Double(x) => vec![*x],
            ParamValue::DoubleArray(v) => v.clone(),
            other => panic!("{k}: {other:?}"),
        };
        assert_eq!(have.len(), w.len(), "{k}");
        for (a, b) in have.iter().zip(&w) {
            // Written with 17 significant digits: equal to the last bit, or
            // to 1 mm / 1 µm/s where the truth is a sum.
            assert!((a - b).abs() <= 1e-3, "{k}: {a} vs {b}");
        }
    }
}

#[test]
fn solve_with_the_filter_converges_from_10_km_on_one_toa_per_dwell() {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("filter-bag");
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let setup =
        nav_setup(&load_params_file(path("xnav_iss_filter.yaml"), NODE_NAME).unwrap()).unwrap();
    let opts = SolveOptions {
        setup,
        skip_unknown: false,
    };
    let out = dir.join("fixes.mcap");
    solve_bag(&path("xnav_iss.mcap"), &out, &opts, &mut |_, _| {}).unwrap();
    let fixes: Vec<NavFix> = decoded(&out);
    let truth: Vec<Truth> = decoded(&path("xnav_iss.mcap"));
    // Truth every 10 s of clock, fixes every 60 s: the same epochs.
    let mut scored = Vec::new();
    for f in &fixes {
        let Some(t) = truth.iter().find(|t| t.epoch == f.epoch) else {
            continue;
        };
        let e = ((f.x - t.x).powi(2) + (f.y - t.y).powi(2) + (f.z - t.z).powi(2)).sqrt();
        let s = (f.covariance[5] + f.covariance[10] + f.covariance[15]).sqrt();
        scored.push((f.epoch.sec as f64, e, s));
    }
    let first = scored[0];
    let late: Vec<_> = scored.iter().filter(|s| s.0 >= 3.0 * 3600.0).collect();
    let rms = (late.iter().map(|s| s.1 * s.1).sum::<f64>() / late.len() as f64).sqrt();
    let sig = (late.iter().map(|s| s.2 * s.2).sum::<f64>() / late.len() as f64).sqrt();
    eprintln!(
        "{} fixes ({} scored): first error {:.0} m (sigma {:.0} m); after 3 h: {} fixes, RMS {rms:.1} m, RMS sigma {sig:.1} m, ratio {:.2}",
        fixes.len(),
        scored.len(),
        first.1,
        first.2,
        late.len(),
        rms / sig
    );
    assert_eq!(fixes.len(), 359);
    assert_eq!(scored.len(), fixes.len());
    assert!((9e3..11e3).contains(&first.1), "{}", first.1);
    // Measured: RMS 184 m, RMS sigma 252 m (one orbit solution's error,
    // strongly correlated from fix to fix: the ratio is one draw).
    assert!((120.0..190.0).contains(&rms), "{rms}");
    assert!((200.0..290.0).contains(&sig), "{sig}");
}
