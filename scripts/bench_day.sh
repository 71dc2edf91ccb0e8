#!/usr/bin/env bash
# Issue 10's "day of the paper's continuous case" (not in CI): 24 h of the
# Parkes observatory with the paper's four pulsars and every pulse (about
# 1.1e8 arrivals, 4-5 GB, simulated as a stream into target/bench/, not
# committed), then, one after the other in the same run, the raw read of
# the bag (examples/raw_read: the mcap crate's MessageStream over a memory
# map, decompression included) and `solve` with a 2 h window. Prints both
# wall and CPU times, their ratio, and each process's peak RSS.
#
# Usage: scripts/bench_day.sh [DURATION_S] [WINDOW_S]
set -euo pipefail
cd "$(dirname "$0")/.."
DUR=${1:-86400}
WIN=${2:-7200}
cargo build --release --quiet --bin pulsar-nav --example raw_read
BIN=target/release/pulsar-nav
RAW=target/release/examples/raw_read
mkdir -p target/bench
BAG=target/bench/parkes4_${DUR}s_every_pulse.mcap
if [[ ! -s $BAG ]]; then
  echo "simulating $DUR s of Parkes, the paper's quartet, every pulse (streamed) ..."
  /usr/bin/time -f "simulate: %e s wall, %U+%S s CPU, peak RSS %M kB" \
    $BIN simulate --scenario parkes --every-pulse --duration-s "$DUR" --noise-s 1e-6 \
    --seed 1 -o "$BAG.tmp.mcap"
  mv "$BAG.tmp.mcap" "$BAG"
fi
echo "bag: $BAG ($(du -h "$BAG" | cut -f1)); load average: $(cut -d' ' -f1-3 /proc/loadavg); $(nproc) cores"

# Runs "$@" once; sets WALL, CPU (s) and RSS (peak, MB).
timed() {
  /usr/bin/time -f "%e %U %S %M" -o target/bench/day_time.txt "$@" >target/bench/day_last.out
  read -r WALL user sys kb < <(tail -1 target/bench/day_time.txt)
  CPU=$(echo "$user + $sys" | bc -l)
  RSS=$(echo "$kb / 1024" | bc -l)
}
timed $RAW "$BAG"
N=$(awk '{print $1}' target/bench/day_last.out)
RAW_W=$WALL RAW_C=$CPU RAW_R=$RSS
timed $BIN solve "$BAG" -o target/bench/day_fixes.mcap --method window --window-s "$WIN" \
  --degree 2 --fix-interval-s 1
printf "%-40s %9s %9s %10s\n" what "wall s" "CPU s" "peak RSS MB"
printf "%-40s %9.1f %9.1f %10.1f\n" "raw read ($N messages)" "$RAW_W" "$RAW_C" "$RAW_R"
printf "%-40s %9.1f %9.1f %10.1f\n" "solve window $WIN s degree 2" "$WALL" "$CPU" "$RSS"
printf "solve / raw read: wall %.2f, CPU %.2f (issue 10 asks < 1.5 in time)\n" \
  "$(echo "$WALL / $RAW_W" | bc -l)" "$(echo "$CPU / $RAW_C" | bc -l)"
echo "load average after: $(cut -d' ' -f1-3 /proc/loadavg)"
