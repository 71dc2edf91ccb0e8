#!/usr/bin/env bash
# Offline throughput benchmark (issue 10): the solve of a simulated bag by
# each solver against the raw read of the same bag, in one run, so that the
# ratios hold however loaded the machine is. Bags are cached in
# target/bench/ (not committed). Prints arrivals/s, the ratio to the raw
# read (of CPU time, user + sys of all threads, and of wall time: `solve`
# decompresses chunks on a second thread, which wall time shows when a core
# is free and CPU time never does), and the peak RssAnon of each process
# (sampled every 5 ms from /proc/PID/status, in a run of its own).
#
# REPEAT rounds (default 10), each running all of them in turn; the least
# CPU and wall time of each are kept: on a shared machine the other jobs
# only ever add time, and interleaving spreads a slow spell over all.
#
# Usage: [REPEAT=N] scripts/bench.sh [DURATION_S] [SAMPLE_S]
#   default: 7200 s of Parkes with six MSPs, one pulse per source every
#   0.01 s (4.3 M arrivals, so that a 3600 s window slides over the bag);
#   SAMPLE_S=0 keeps every pulse (the issue's 600 s bag: `bench.sh 600 0`).
set -euo pipefail
cd "$(dirname "$0")/.."
DUR=${1:-7200}
SAMPLE=${2:-0.01}
REPEAT=${REPEAT:-10}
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


# One run of "$@": WALL, and SECS (user + sys) from /usr/bin/time; with
# SAMPLE=1 also PEAK_KB, the peak RssAnon of the process sampled every 5 ms
# (the sampler's own processes would take CPU from a two-threaded solve on a
# 2-core machine, so timed runs are not sampled).
measure_once() {
  local pid child="" kb t0
  PEAK_KB=0
  t0=$(date +%s%N)
  /usr/bin/time -f "%e %U %S" -o target/bench/time.txt "$@" >/dev/null 2>target/bench/last.err &
  pid=$!
  while ((SAMPLE)) && kill -0 "$pid" 2>/dev/null; do
    [[ -z $child ]] && child=$(cat "/proc/$pid/task/$pid/children" 2>/dev/null | awk '{print $1}')
    if [[ -n $child ]]; then
      kb=$(awk '/^RssAnon:/ {print $2}' "/proc/$child/status" 2>/dev/null || true)
      [[ -n $kb && $kb -gt $PEAK_KB ]] && PEAK_KB=$kb
    fi
    sleep 0.005
  done
  wait "$pid" || { cat target/bench/last.err >&2; exit 1; }
  # Wall time to the millisecond (time's %e has two decimals).
  WALL=$(echo "($(date +%s%N) - $t0) / 1000000000" | bc -l)
  read -r _ user sys < <(tail -1 target/bench/time.txt)
  SECS=$(echo "$user + $sys" | bc -l)
}

echo "bag: $BAG ($(du -h "$BAG" | cut -f1)); load average: $(cut -d' ' -f1-3 /proc/loadavg); $(nproc) cores"
N=$($RAW "$BAG" | awk '{print $1}')
NAMES=("raw read (mcap MessageStream)" "solve octet" "solve window 10 s deg 2"
  "solve window 600 s deg 2" "solve window 3600 s deg 2")
ARGS=("" "--method octet" "--method window --window-s 10 --degree 2"
  "--method window --window-s 600 --degree 2" "--method window --window-s 3600 --degree 2")
run() {
  if (($1 == 0)); then
    measure_once $RAW "$BAG"
  else
    # shellcheck disable=SC2086
    measure_once $BIN solve "$BAG" -o target/bench/out.mcap --fix-interval-s 1 ${ARGS[$1]}
  fi
}
# The peak heap of each, from one sampled run.
declare -a T W P
SAMPLE=1
for i in "${!NAMES[@]}"; do
  run "$i"
  P[$i]=$PEAK_KB
done
# Timed rounds interleave the raw read and every solver, so that a slow
# spell of a shared machine hits them all alike; each keeps its least wall
# and CPU time over the rounds (other jobs only ever add time).
SAMPLE=0
for ((r = 0; r < REPEAT; r++)); do
  for i in "${!NAMES[@]}"; do
    run "$i"
    if ((r == 0)); then
      T[$i]=$SECS W[$i]=$WALL
    else
      T[$i]=$(awk -v a="$SECS" -v b="${T[$i]}" 'BEGIN { print (a < b) ? a : b }')
      W[$i]=$(awk -v a="$WALL" -v b="${W[$i]}" 'BEGIN { print (a < b) ? a : b }')
    fi
  done
done
printf "%-30s %7s %7s %11s %9s %10s %10s\n" "what" "wall s" "CPU s" "msgs/CPU s" "ratio CPU" "ratio wall" "RssAnon MB"
for i in "${!NAMES[@]}"; do
  printf "%-30s %7.3f %7.2f %11.0f %9.2f %10.2f %10.1f\n" "${NAMES[$i]}" "${W[$i]}" "${T[$i]}" \
    "$(echo "$N / ${T[$i]}" | bc -l)" "$(echo "${T[0]} / ${T[$i]}" | bc -l)" \
    "$(echo "${W[0]} / ${W[$i]}" | bc -l)" "$(echo "${P[$i]} / 1024" | bc -l)"
done
printf "window 3600 s / window 10 s: CPU time %.2f, wall time %.2f\n" \
  "$(echo "${T[4]} / ${T[2]}" | bc -l)" "$(echo "${W[4]} / ${W[2]}" | bc -l)"
echo "load average after: $(cut -d' ' -f1-3 /proc/loadavg)"
