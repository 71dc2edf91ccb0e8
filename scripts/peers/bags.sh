#!/usr/bin/env bash
# Independent checks of pulsar-nav's bags and type hashes against rosbags,
# mcap-ros2-support and a colcon build of msg/ from the PyPI ROS 2 wheels.
#
#   scripts/peers/bags.sh            (about 1 minute warm; first run also
#                                     creates .venv-bags and .venv-ros)
#
# Besides the sample bag: every message of the committed bags/ and of two
# `solve` outputs is decoded by rosbags and by mcap-ros2-support and compared
# with our reader; a rosbags-written SourceSet + PulseArrival bag is solved
# by our `solve` and must give the same fixes as the original. The beacon
# fields (SourceDef.kind, BeaconDef) of bags/lunar.mcap are checked as
# rosbags decodes them, and a v1 bag (beacons as text) as our reader does.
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

echo "== building the examples and pulsar-nav"
cargo build --release --quiet --example write_sample_bag --example read_bag --bin pulsar-nav
BIN=$ROOT/target/release/examples
PN=$ROOT/target/release/pulsar-nav
"$BIN/write_sample_bag" "$WORK/sample.mcap"

# Our bags for the decode checks: the committed fixtures, and solve outputs
# (NavFix, PoseWithCovarianceStamped, the SourceSet and Truth copies).
"$PN" solve bags/leo_dropouts.mcap -o "$WORK/leo_fixes.mcap" --method window --window-s 20 --degree 2 --fix-interval-s 5 >/dev/null
"$PN" solve bags/rest_1ns.mcap -o "$WORK/rest_fixes.mcap" --method octet --fix-interval-s 0.25 >/dev/null
OURS=()
for b in "$ROOT"/bags/*.mcap "$WORK/leo_fixes.mcap" "$WORK/rest_fixes.mcap"; do
  OURS+=(--our-bag "$b")
done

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
  --read-bag "$BIN/read_bag" --msg-dir "$ROOT/msg/msg" --workdir "$WORK" \
  --pulsar-nav "$PN" --solve-source "$ROOT/bags/rest_1ns.mcap" "${OURS[@]}" "${EXTRA[@]}" \
  --legacy-bag "$ROOT/tests/data/lunar_sourcedef_v1.mcap"
