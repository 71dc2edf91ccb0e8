//! Runs the independent peer checks (scripts/peers/bags.sh: rosbags,
//! mcap-ros2-support, colcon-built type hashes). They need Python 3.11 and
//! PyPI, so `cargo test` lists this test as ignored; scripts/test.sh runs it
//! explicitly with `--ignored` (about 1 min warm).

#[test]
#[ignore = "needs Python 3.11 and PyPI: run by scripts/test.sh (cargo test --release --test peers_bags -- --ignored)"]
fn bags_against_rosbags_mcap_ros2_and_colcon() {
    let root = env!("CARGO_MANIFEST_DIR");
    let status = std::process::Command::new("bash")
        .arg(format!("{root}/scripts/peers/bags.sh"))
        .status()
        .expect("run scripts/peers/bags.sh (needs bash)");
    assert!(
        status.success(),
        "peer checks failed: see the FAIL lines above (scripts/peers/bags.sh needs python3.11 or PYTHON311, and PyPI access for its venvs)"
    );
}
