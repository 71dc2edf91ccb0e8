#!/usr/bin/env bash
# Runs every fuzz target of fuzz/ for SECONDS each (default 20) with the
# address sanitizer (cargo fuzz's default), starting from the committed
# seeds fuzz/corpus/<target>/ (read only; new inputs go to a scratch
# corpus under fuzz/target/). Fails on any finding (crash, panic, leak,
# timeout, out-of-memory); the input that found it is kept in
# fuzz/artifacts/<target>/.
#
# Long campaigns: scripts/fuzz.sh 3600, or one target with
#   cargo +nightly fuzz run bag_reader fuzz/target/corpus/bag_reader fuzz/corpus/bag_reader -- -rss_limit_mb=1024
# Needs the nightly toolchain and cargo-fuzz (`cargo install cargo-fuzz`).
set -euo pipefail
cd "$(dirname "$0")/../fuzz"
SECONDS_EACH="${1:-20}"
TARGETS=(cdr par tim params_yaml bag_reader pipeline)

if ! cargo fuzz --version >/dev/null 2>&1; then
  echo "== installing cargo-fuzz"
  cargo install --locked cargo-fuzz --version 0.13.2
fi
cargo +nightly fuzz build
summary=()
for t in "${TARGETS[@]}"; do
  work="target/corpus/$t"
  mkdir -p "$work"
  log="target/fuzz-$t.log"
  echo "== fuzz $t (${SECONDS_EACH} s)"
  # -rss_limit_mb: any input that makes a target use more is a finding.
  if ! cargo +nightly fuzz run "$t" "$work" "corpus/$t" -- \
      -max_total_time="$SECONDS_EACH" -rss_limit_mb=1024 -timeout=10 \
      -print_final_stats=1 >"$log" 2>&1; then
    tail -n 40 "$log"
    echo "FAIL: fuzz target $t found a problem (input in fuzz/artifacts/$t/, log $PWD/$log)"
    exit 1
  fi
  runs=$(grep -o 'stat::number_of_executed_units: *[0-9]*' "$log" | grep -o '[0-9]*$' || echo "?")
  summary+=("$t: $runs executions in ${SECONDS_EACH} s, no finding")
done
printf '%s\n' "${summary[@]}"
