#!/usr/bin/env bash
# Soak test (issue 9; not in CI): the node for DURATION_S (default one hour)
# at RATE arrivals/s (default 20 000) inside a private network namespace
# with only lo, a fault injected every minute (bad arrivals, a dropped
# source, a parameter change, a killed peer). Prints a line a minute (node
# RSS, fixes against expected, refusals counted against injected) and a
# summary; exits non-zero if a fix was lost or wrong, a fault went
# uncounted, or the node's RSS moved more than 10 % after minute 5.
#
# Usage: scripts/soak.sh [DURATION_S] [RATE]
set -euo pipefail
cd "$(dirname "$0")/.."
DUR=${1:-3600}
RATE=${2:-20000}
cargo build --release --quiet --bin pulsar-nav --example soak
mkdir -p target/soak
# NETWORK SAFETY: DDS only inside a namespace with nothing but lo.
unshare -n sh -c 'ip link set lo up && exec "$@"' sh \
  target/release/examples/soak --params launch_params/six_msp.yaml \
  --duration-s "$DUR" --rate "$RATE" --bin target/release/pulsar-nav --work target/soak
