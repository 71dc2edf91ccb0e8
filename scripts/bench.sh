#!/usr/bin/env bash
# Offline throughput benchmark (issue 10): the solve of a simulated bag by
# each solver against the raw read of the same bag, in one run, so that the
# ratios hold however loaded the machine is. Bags are cached in
# target/bench/ (not committed). Prints arrivals/s, the ratio to the raw
# read (of CPU time, user + sys of all threads, and of wall time: `solve`
# decompresses chunks on a second thread, which wall time shows when a core
# is free and CPU time never does), and the peak RssAnon of each process
# (sampled every 5 ms from /proc/PID/status).
#
# Each is run REPEAT times (default 3) and the least CPU and wall time are
# kept: on a shared machine the other jobs only ever add time.
#
# Usage: [REPEAT=N] scripts/bench.sh [DURATION_S] [SAMPLE_S]
#   default: 7200 s of Parkes with six MSPs, one pulse per source every
#   0.01 s (4.3 M arrivals, so that a 3600 s window slides over the bag);
#   SAMPLE_S=0 keeps every pulse (the issue's 600 s bag: `bench.sh 600 0`).
set -euo pipefail
cd "$(dirname "$0")/.."
DUR=${1:-7200}
SAMPLE=${2:-0.01}
REPEAT=${REPEAT:-3}
cargo build --release --quiet --bin pulsar-nav --example raw_read
BIN=target/release/pulsar-nav
RAW=target/release/examples/raw_read
mkdir -p target/bench
BAG=target/bench/parkes6_${DUR}s_${SAMPLE}.mcap
if [[ ! -s $BAG ]]; then
  if [[ $SAMPLE == 0 ]]; then keep=(--every-pulse); else keep=(--sample-s "$SAMPLE"); fi
  $BIN simulate --scenario parkes --params launch_params/six_msp.yaml \
    --duration-s "$DUR" "${keep[@]}" --seed 1 -o "$BAG.tmp.mcap" >/dev/null
  mv "$BAG.tmp.mcap" "$BAG"
fi


# Runs "$@" REPEAT times; sets WALL (s) and SECS (CPU s, user + sys), the
# least of the runs, and PEAK_KB (max RssAnon seen in any run).
measure() {
  local w=1e9 s=1e9 p=0 k
  for ((k = 0; k < REPEAT; k++)); do
    measure_once "$@"
    w=$(awk -v a="$WALL" -v b="$w" 'BEGIN { print (a < b) ? a : b }')
    s=$(awk -v a="$SECS" -v b="$s" 'BEGIN { print (a < b) ? a : b }')
    ((PEAK_KB > p)) && p=$PEAK_KB
  done
  WALL=$w SECS=$s PEAK_KB=$p
}

measure_once() {
  local pid child="" kb
  PEAK_KB=0
  /usr/bin/time -f "%e %U %S" -o target/bench/time.txt "$@" >/dev/null 2>target/bench/last.err &
  pid=$!
  while kill -0 "$pid" 2>/dev/null; do
    [[ -z $child ]] && child=$(cat "/proc/$pid/task/$pid/children" 2>/dev/null | awk '{print $1}')
    if [[ -n $child ]]; then
      kb=$(awk '/^RssAnon:/ {print $2}' "/proc/$child/status" 2>/dev/null || true)
      [[ -n $kb && $kb -gt $PEAK_KB ]] && PEAK_KB=$kb
    fi
    sleep 0.005
  done
  wait "$pid" || { cat target/bench/last.err >&2; exit 1; }
  read -r WALL user sys < <(tail -1 target/bench/time.txt)
  SECS=$(echo "$user + $sys" | bc -l)
}

echo "bag: $BAG ($(du -h "$BAG" | cut -f1)); load average: $(cut -d' ' -f1-3 /proc/loadavg); $(nproc) cores"
measure $RAW "$BAG"
RAW_S=$SECS
RAW_W=$WALL
N=$($RAW "$BAG" | awk '{print $1}')
row() {
  printf "%-30s %7.2f %7.2f %11.0f %9.2f %10.2f %10.1f\n" "$1" "$WALL" "$SECS" \
    "$(echo "$N / $SECS" | bc -l)" "$(echo "$RAW_S / $SECS" | bc -l)" \
    "$(echo "$RAW_W / $WALL" | bc -l)" "$(echo "$PEAK_KB / 1024" | bc -l)"
}
printf "%-30s %7s %7s %11s %9s %10s %10s\n" "what" "wall s" "CPU s" "msgs/CPU s" "ratio CPU" "ratio wall" "RssAnon MB"
row "raw read (mcap MessageStream)"
declare -A T W
run() {
  local name=$1; shift
  measure $BIN solve "$BAG" -o target/bench/out.mcap --fix-interval-s 1 "$@"
  T[$name]=$SECS
  W[$name]=$WALL
  row "$name"
}
run "solve octet" --method octet
run "solve window 10 s deg 2" --method window --window-s 10 --degree 2
run "solve window 600 s deg 2" --method window --window-s 600 --degree 2
run "solve window 3600 s deg 2" --method window --window-s 3600 --degree 2
printf "window 3600 s / window 10 s: CPU time %.2f, wall time %.2f\n" \
  "$(echo "${T[solve window 3600 s deg 2]} / ${T[solve window 10 s deg 2]}" | bc -l)" \
  "$(echo "${W[solve window 3600 s deg 2]} / ${W[solve window 10 s deg 2]}" | bc -l)"
echo "load average after: $(cut -d' ' -f1-3 /proc/loadavg)"
