#!/usr/bin/env bash
# Independent checks of pulsar-nav's bags and type hashes against rosbags,
# mcap-ros2-support and a colcon build of msg/ from the PyPI ROS 2 wheels.
#
#   scripts/peers/bags.sh            (about 1 minute warm; first run also
#                                     creates .venv-bags and .venv-ros)
#   SKIP_COLCON=1 scripts/peers/bags.sh   (only the rosbags/mcap checks)
#
# Prints PASS/FAIL lines and exits non-zero if any check failed.
# Opens no network sockets besides pip's, and imports no rclpy.
set -euo pipefail
cd "$(dirname "$0")/../.."
ROOT=$PWD
PY=${PYTHON311:-python3.11}
V=$ROOT/.venv-bags
WORK=$ROOT/target/peers-bags
mkdir -p "$WORK"

if [ ! -x "$V/bin/python" ] || ! "$V/bin/python" -c 'import rosbags, mcap, mcap_ros2' 2>/dev/null; then
  echo "== creating $V"
  "$PY" -m venv "$V"
  "$V/bin/pip" install -q 'rosbags==0.11.9' 'mcap==1.6.0' 'mcap-ros2-support==0.6.0'
fi

echo "== building the examples"
cargo build --release --quiet --example write_sample_bag --example read_bag
BIN=$ROOT/target/release/examples
"$BIN/write_sample_bag" "$WORK/sample.mcap"

EXTRA=()
if [ "${SKIP_COLCON:-0}" != 1 ]; then
  INSTALL=$ROOT/target/ros_msgs_install
  scripts/peers/build_msgs.sh "$INSTALL"
  EXTRA=(--install "$INSTALL" --ros-venv "$ROOT/.venv-ros")
fi

# Run from the work dir: no source folder named pulsar_nav_msgs around.
cd "$WORK"
"$V/bin/python" "$ROOT/tests/peers/check_bags.py" \
  --bag "$WORK/sample.mcap" --expected "$WORK/sample.expected.json" \
  --read-bag "$BIN/read_bag" --msg-dir "$ROOT/msg/msg" --workdir "$WORK" "${EXTRA[@]}"
