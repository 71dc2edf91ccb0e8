#!/usr/bin/env bash
# The node under load against the DDS transport, in one run (issue 10):
# examples/node_load.rs inside a private network namespace with only lo.
# Simulates (and caches in target/bench/) a Parkes bag with six MSPs and
# every pulse, solves it with a trailing 10-s window and a fix every 0.1 s,
# and prints the transport's and the node's throughput (arrivals/s), the
# node's share of the transport, lost arrivals, fixes against solve's, and
# the arrival→fix latency (p50, p99, max) at RATE arrivals/s.
#
# Usage: scripts/bench_node.sh [DURATION_S (default 120)] [RATE (default 10000)]
set -euo pipefail
cd "$(dirname "$0")/.."
DUR=${1:-120}
RATE=${2:-10000}
cargo build --release --quiet --bin pulsar-nav --example node_load
BIN=target/release/pulsar-nav
mkdir -p target/bench/node_load
BAG=target/bench/parkes6_${DUR}s_every.mcap
if [[ ! -s $BAG ]]; then
  $BIN simulate --scenario parkes --params launch_params/six_msp.yaml \
    --duration-s "$DUR" --every-pulse --seed 1 -o "$BAG.tmp.mcap" >/dev/null
  mv "$BAG.tmp.mcap" "$BAG"
fi
PARAMS=target/bench/node_load/params.yaml
cat >"$PARAMS" <<YAML
pulsar_nav:
  ros__parameters:
    solver:
      method: window
      window_s: 10.0
      degree: 2
      alignment: trailing
      fix_interval_s: 0.1
YAML
# NETWORK SAFETY: DDS only inside a namespace with nothing but lo.
unshare -n sh -c 'ip link set lo up && exec "$@"' sh \
  target/release/examples/node_load --bag "$BAG" --params "$PARAMS" --rate "$RATE" \
  --bin "$BIN" --work target/bench/node_load
