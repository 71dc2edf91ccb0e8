#!/usr/bin/env bash
# A long fuzz campaign: every target of fuzz/ for RUNS executions each
# (default 10,000,000), starting from the committed seeds. Not part of CI
# (scripts/test.sh runs each target 20 s with the address sanitizer).
#
# The campaign trades the sanitizer for speed: release code with debug
# assertions on (`-O -a --sanitizer none`), so overflow and every
# debug_assert! still abort, about 5x faster than under ASan. libFuzzer's
# own limits stay: -rss_limit_mb=1024 (an input that makes a target use
# more is a finding) and -timeout=10 (one input taking over 10 s is one).
# Any finding fails the script; its input is kept in fuzz/artifacts/<target>/.
#
# Prints one line per target: executions, wall seconds, findings; the same
# lines go to fuzz/target/campaign.txt.
#
#   scripts/fuzz_campaign.sh            # 10 M executions per target
#   scripts/fuzz_campaign.sh 1000000    # a shorter one
set -euo pipefail
cd "$(dirname "$0")/../fuzz"
RUNS="${1:-10000000}"
TARGETS=(cdr par tim params_yaml pipeline bag_reader)
FLAGS=(-O -a --sanitizer none)

if ! cargo fuzz --version >/dev/null 2>&1; then
  echo "== installing cargo-fuzz"
  cargo install --locked cargo-fuzz --version 0.13.2
fi
cargo +nightly fuzz build "${FLAGS[@]}"
out=target/campaign.txt
: >"$out"
for t in "${TARGETS[@]}"; do
  work="target/corpus/$t"
  mkdir -p "$work"
  log="target/campaign-$t.log"
  echo "== fuzz $t ($RUNS executions)"
  start=$(date +%s)
  if ! cargo +nightly fuzz run "${FLAGS[@]}" "$t" "$work" "corpus/$t" -- \
      -runs="$RUNS" -rss_limit_mb=1024 -timeout=10 \
      -print_final_stats=1 >"$log" 2>&1; then
    tail -n 40 "$log"
    echo "FAIL: fuzz target $t found a problem (input in fuzz/artifacts/$t/, log $PWD/$log)"
    exit 1
  fi
  secs=$(( $(date +%s) - start ))
  runs=$(grep -o 'stat::number_of_executed_units: *[0-9]*' "$log" | grep -o '[0-9]*$' || echo "?")
  peak=$(grep -o 'stat::peak_rss_mb: *[0-9]*' "$log" | grep -o '[0-9]*$' || echo "?")
  line="$t: $runs executions in $secs s, peak RSS $peak MB, no crash, timeout or OOM"
  echo "$line" | tee -a "$out"
done
