#!/usr/bin/env bash
# The project's one test command (README "Test"). CI (.ci/run) calls exactly this.
# It needs only the Rust toolchain; peer checks that need Python venvs set
# them up themselves.
set -euo pipefail
cd "$(dirname "$0")/.."

echo "== cargo fmt --check"
cargo fmt --all -- --check

echo "== cargo clippy --all-targets -D warnings"
cargo clippy --release --all-targets -- -D warnings

echo "== cargo doc (broken links are errors)"
RUSTDOCFLAGS="-D warnings" cargo doc --no-deps --quiet

echo "== cargo test --release (unit, integration, doc, bench smoke)"
cargo test --release --all-targets
cargo test --release --doc
