#!/usr/bin/env bash
# The project's one test command (README "Test"). CI (.ci/run) calls exactly this.
# It needs only the Rust toolchain; peer checks that need Python venvs set
# them up themselves.
set -euo pipefail
cd "$(dirname "$0")/.."

echo "== cargo fmt --check"
cargo fmt --all -- --check

echo "== cargo clippy --all-targets -D warnings"
cargo clippy --release --all-targets -- -D warnings

echo "== cargo test --release (unit, integration, doc, bench smoke)"
cargo test --release --all-targets
cargo test --release --doc

# ---- ROS 2 node peers (branch `node`; keep this block separate) ----
# rclpy (Kilted wheels) and Cyclone DDS against the node, all inside a
# private network namespace with only lo (needs root for `unshare -n`).
# Cold: ~2 min of venvs; warm: ~1.5 min.
echo "== ROS 2 peers (scripts/peers/ros.sh)"
bash scripts/peers/ros.sh
