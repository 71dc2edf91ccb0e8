#!/usr/bin/env bash
# The pulsar-nav ROS 2 node against real peers: rclpy from the ROS 2 Kilted
# wheels and from the Jazzy wheels (each with our pulsar_nav_msgs and tf2_msgs
# built by scripts/peers/build_msgs.sh with that distribution's rosidl
# generators, in its own venv), and Cyclone DDS (Python): echo of every
# output, parameter services and events, TF, a QoS override, and the managed
# lifecycle driven by an rclpy client (tests/peers/lifecycle_peer.py).
# Prints PASS/FAIL lines; exits non-zero on any failure.
#
#   scripts/peers/ros.sh                      (both distributions, ~2 x 1.5 min
#                                              warm; a cold run also creates
#                                              .venv-ros, .venv-ros-jazzy and
#                                              .venv-cyclone)
#   ROS_PEER_DISTROS=jazzy scripts/peers/ros.sh
#   SKIP_CYCLONE=1 scripts/peers/ros.sh
#
# NETWORK SAFETY: every process that opens a DDS socket runs inside a private
# network namespace with only `lo` (this script re-executes itself under
# `unshare -n`, which needs root, once per distribution) and in loopback-only
# mode (ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST, loopback-only
# CYCLONEDDS_URI). It refuses to run the DDS part anywhere else.
set -euo pipefail
cd "$(dirname "$0")/../.."
ROOT=$PWD
VC=$ROOT/.venv-cyclone
BASE=$ROOT/target/peers-ros
BIN=$ROOT/target/release/pulsar-nav
PY=${PYTHON311:-python3.11}
DISTROS=${ROS_PEER_DISTROS:-kilted jazzy}

only_lo() { [ "$(tail -n +3 /proc/self/net/dev | cut -d: -f1 | tr -d ' ' | sort | tr '\n' ' ')" = "lo " ]; }

if [ "${PULSAR_NAV_IN_NETNS:-0}" != 1 ]; then
  # ---- set-up, outside the namespace: pip and cargo only, no DDS.
  for d in $DISTROS; do ROS_PEER_DISTRO=$d scripts/peers/build_msgs.sh; done
  if [ "${SKIP_CYCLONE:-0}" != 1 ] && ! "$VC/bin/python" -c 'import cyclonedds' 2>/dev/null; then
    echo "== creating $VC"
    "$PY" -m venv "$VC"
    "$VC/bin/pip" install -q 'cyclonedds==11.0.1'
  fi
  echo "== building pulsar-nav and the fixture"
  cargo build --release --quiet --bin pulsar-nav --example ros_fixture --example read_bag
  rm -rf "$BASE"; mkdir -p "$BASE"
  "$ROOT/target/release/examples/ros_fixture" "$BASE/fixture" 60
  # The beacon SourceSet of bags/lunar.mcap with its raw CDR, for `ros_peer.py msgs`.
  "$ROOT/target/release/examples/read_bag" "$ROOT/bags/lunar.mcap" --cdr | grep '"type":"pulsar_nav_msgs/msg/SourceSet"' > "$BASE/fixture/lunar_source_set.jsonl"
  ALL=0
  for d in $DISTROS; do
    echo "== ROS 2 $d peers: entering a private network namespace (only lo)"
    unshare -n env PULSAR_NAV_IN_NETNS=1 ROS_PEER_DISTRO="$d" \
      bash -c 'ip link set lo up && exec bash "$0"' "$ROOT/scripts/peers/ros.sh" || ALL=1
  done
  if [ "$ALL" = 0 ]; then echo "PASS: ROS peers ($DISTROS)"; else echo "FAIL: ROS peers (logs in $BASE)"; fi
  exit "$ALL"
fi

# ---- inside the namespace.
if ! only_lo; then
  echo "FAIL: refusing to open DDS sockets: this network namespace has $(tail -n +3 /proc/self/net/dev | cut -d: -f1 | tr -d ' ' | tr '\n' ' ')" >&2
  exit 1
fi
DISTRO=${ROS_PEER_DISTRO:-kilted}
case "$DISTRO" in
  kilted) V=$ROOT/.venv-ros; INSTALL=$ROOT/target/ros_msgs_install ;;
  jazzy) V=$ROOT/.venv-ros-jazzy; INSTALL=$ROOT/target/ros_msgs_install_jazzy; SKIP_CYCLONE=1 ;;
  *) echo "FAIL: ROS_PEER_DISTRO=$DISTRO: use kilted or jazzy" >&2; exit 1 ;;
esac
WORK=$BASE/$DISTRO
mkdir -p "$WORK"
rm -f "$WORK"/*.ready
export ROS_DISTRO=$DISTRO
export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST ROS_DOMAIN_ID=23
export RMW_IMPLEMENTATION=rmw_fastrtps_cpp ROS_LOG_DIR=$WORK/roslog
export LD_LIBRARY_PATH=$INSTALL/lib PYTHONPATH=$INSTALL/lib/python3.11/site-packages AMENT_PREFIX_PATH=$INSTALL:$V
FX=$BASE/fixture
cd "$WORK"   # no folder named pulsar_nav_msgs here
RC=0
PIDS=()
cleanup() { for p in "${PIDS[@]}"; do kill -TERM "$p" 2>/dev/null || true; done; }
trap cleanup EXIT

start_node() { # LOG [PARAMS [-p NAME:=VALUE ...]]
  "$BIN" node --ros-args --params-file "$FX/${2:-params.yaml}" "${@:3}" >"$1" 2>&1 &
  NODE=$!; PIDS+=("$NODE")
}
stop_node() { # LOG
  kill -TERM "$NODE"
  if wait "$NODE"; then echo "PASS: node shut down cleanly on SIGTERM"; else echo "FAIL: node exit status $? (log: $1)"; RC=1; fi
}
peer() { "$V/bin/python" "$ROOT/tests/peers/ros_peer.py" "$@"; }
wait_ready() { # FILE: the echo peer's subscriptions are matched (at most 60 s)
  for _ in $(seq 600); do [ -e "$1" ] && return 0; sleep 0.1; done
  echo "FAIL: $1 not written within 60 s"; RC=1
}

echo "== 0. the rosidl-built SourceSet/SourceDef/BeaconDef: constants, bounds, rclpy (de)serialization of a beacon SourceSet (no DDS)"
peer msgs --fixture "$FX" || RC=1

echo "== 1. rclpy publisher -> node -> rclpy echo (fix, odom, fix_detail, diagnostics, /tf with publish_tf) and pulsar-nav echo --once"
start_node "$WORK/node1.log" params.yaml -p publish_tf:=true
N=$(python3 -c "import json;print(len(json.load(open('$FX/offline.json'))['fixes'])-2)")
peer echo --fixture "$FX" --out "$WORK/echo1.json" --expect "$N" --timeout 60 --tf --ready "$WORK/echo1.ready" > "$WORK/echo1.log" 2>&1 &
ECHO=$!
timeout 120 "$BIN" echo /pulsar_nav/fix --once > "$WORK/cli_echo.yaml" 2> "$WORK/cli_echo.log" &
CLI=$!
wait_ready "$WORK/echo1.ready"
peer publish --fixture "$FX" || RC=1
wait "$ECHO" || RC=1
wait "$CLI" || { RC=1; cat "$WORK/cli_echo.log"; }
head -30 "$WORK/echo1.log"
stop_node "$WORK/node1.log"
peer check --fixture "$FX" --echo "$WORK/echo1.json" --bad --tf || RC=1
peer cli_echo_check --fixture "$FX" --out "$WORK/cli_echo.yaml" --echo "$WORK/echo1.json" || RC=1

echo "== 2. rclpy parameter client; a source dropped mid-stream; /parameter_events"
start_node "$WORK/node2.log"
peer echo --fixture "$FX" --out "$WORK/echo2.json" --timeout 40 --expect 40 --events --ready "$WORK/echo2.ready" > "$WORK/echo2.log" 2>&1 &
ECHO=$!
wait_ready "$WORK/echo2.ready"
peer params --fixture "$FX" --out "$WORK/params.json" --after 8 --drop J0437-4715 > "$WORK/params.log" 2>&1 &
PAR=$!
peer publish --fixture "$FX" --rate 3 || RC=1
wait "$PAR" || { RC=1; cat "$WORK/params.log"; }
wait "$ECHO" || RC=1
stop_node "$WORK/node2.log"
peer check --fixture "$FX" --echo "$WORK/echo2.json" --params "$WORK/params.json" --dropped J0437-4715 --events || RC=1

echo "== 3. relative origin (solver.origin: first_reception): fixes and /tf under relative_frame_id"
start_node "$WORK/node4.log" params_relative.yaml -p publish_tf:=true
NR=$(python3 -c "import json;print(len(json.load(open('$FX/offline_relative.json'))['fixes'])-2)")
peer echo --fixture "$FX" --out "$WORK/echo4.json" --expect "$NR" --timeout 60 --tf --ready "$WORK/echo4.ready" > "$WORK/echo4.log" 2>&1 &
ECHO=$!
wait_ready "$WORK/echo4.ready"
peer publish --fixture "$FX" || RC=1
wait "$ECHO" || RC=1
stop_node "$WORK/node4.log"
peer check --fixture "$FX" --echo "$WORK/echo4.json" --relative --tf || RC=1

echo "== 4. a best-effort QoS override on ~/fix (rclcpp's qos_overrides parameters)"
start_node "$WORK/node5.log" params.yaml -p qos_overrides./pulsar_nav/fix.publisher.reliability:=best_effort
peer qos --fixture "$FX" --out "$WORK/qos.json" --expect "$N" --timeout 60 --ready "$WORK/qos.ready" > "$WORK/qos.log" 2>&1 &
QOS=$!
wait_ready "$WORK/qos.ready"
peer publish --fixture "$FX" --rate 3 || RC=1
wait "$QOS" || RC=1
stop_node "$WORK/node5.log"
peer qos_check --fixture "$FX" --echo "$WORK/qos.json" || { RC=1; cat "$WORK/qos.log"; }

echo "== 5. managed lifecycle (autostart:=false): an rclpy lifecycle client; a failed configure; fixes only while active"
start_node "$WORK/node6.log" params.yaml -p autostart:=false
"$V/bin/python" "$ROOT/tests/peers/lifecycle_peer.py" --fixture "$FX" --out "$WORK/lifecycle.json" --rate 1.5 || RC=1
stop_node "$WORK/node6.log"
if grep -q "configure failed, the node stays unconfigured: .*singular" "$WORK/node6.log"; then
  echo "PASS: the node log says why configure failed: $(grep -o 'configure failed.*' "$WORK/node6.log" | head -1 | cut -c1-160)"
else
  echo "FAIL: the node log does not say why configure failed (log: $WORK/node6.log)"; RC=1
fi

if [ "${SKIP_CYCLONE:-0}" != 1 ]; then
  echo "== 6. Cyclone DDS publisher -> node -> rclpy echo"
  export CYCLONEDDS_URI="<CycloneDDS><Domain><General><Interfaces><NetworkInterface address=\"127.0.0.1\"/></Interfaces><AllowMulticast>false</AllowMulticast></General><Discovery><ParticipantIndex>auto</ParticipantIndex><Peers><Peer address=\"127.0.0.1\"/></Peers></Discovery></Domain></CycloneDDS>"
  start_node "$WORK/node3.log"
  peer echo --fixture "$FX" --out "$WORK/echo3.json" --expect "$N" --timeout 60 --ready "$WORK/echo3.ready" > "$WORK/echo3.log" 2>&1 &
  ECHO=$!
  wait_ready "$WORK/echo3.ready"
  "$VC/bin/python" "$ROOT/tests/peers/cyclone_pub.py" --fixture "$FX" --domain "$ROS_DOMAIN_ID" || RC=1
  wait "$ECHO" || RC=1
  stop_node "$WORK/node3.log"
  peer check --fixture "$FX" --echo "$WORK/echo3.json" || RC=1
fi

trap - EXIT
if [ "$RC" = 0 ]; then echo "PASS: ROS peers ($DISTRO)"; else echo "FAIL: ROS peers ($DISTRO; logs in $WORK)"; fi
exit "$RC"
