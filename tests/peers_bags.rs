//! Runs the independent peer checks (scripts/peers/bags.sh: rosbags,
//! mcap-ros2-support, colcon-built type hashes). They need Python 3.11 and
//! PyPI, so they run only when PULSAR_NAV_PEERS=1 (about 1 min warm).

#[test]
fn bags_against_rosbags_mcap_ros2_and_colcon() {
    if std::env::var("PULSAR_NAV_PEERS").as_deref() != Ok("1") {
        eprintln!("skipped: set PULSAR_NAV_PEERS=1 to run scripts/peers/bags.sh");
        return;
    }
    let root = env!("CARGO_MANIFEST_DIR");
    let status = std::process::Command::new("bash")
        .arg(format!("{root}/scripts/peers/bags.sh"))
        .status()
        .expect("run scripts/peers/bags.sh");
    assert!(
        status.success(),
        "peer checks failed: see the FAIL lines above"
    );
}
