//! DDS tests run only inside a private network namespace with nothing but
//! `lo` (network safety): a test re-executes itself there under
//! `unshare -n` (root), and refuses to open DDS sockets anywhere else.

use std::process::Command;

use pulsar_nav::ros::context::{network_interfaces, only_loopback_interface};

/// True: run the test body here (a private namespace with only `lo`).
/// False: the test was re-executed in one and passed there.
pub fn in_private_netns(test: &str) -> bool {
    if only_loopback_interface() {
        return true;
    }
    if std::env::var("PULSAR_NAV_IN_NETNS").as_deref() == Ok("1") {
        panic!(
            "refusing to open DDS sockets: this network namespace has {:?}, not only lo",
            network_interfaces()
        );
    }
    let exe = std::env::current_exe().expect("test executable path");
    let st = Command::new("unshare")
        .args(["-n", "sh", "-c", "ip link set lo up && exec \"$0\" \"$@\""])
        .arg(exe)
        .args(["--exact", test, "--nocapture", "--test-threads=1"])
        .env("PULSAR_NAV_IN_NETNS", "1")
        .status()
        .expect("running `unshare -n` (needs root and util-linux): DDS tests only run in a private network namespace");
    assert!(
        st.success(),
        "the test failed inside its network namespace (see above)"
    );
    false
}
