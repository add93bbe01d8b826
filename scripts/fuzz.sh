#!/usr/bin/env bash
# Runs every fuzz target (tests/fuzz) for N inputs each (default 10^6) and prints, per target:
# inputs run, distinct outcomes (the path proxy: docs/fuzzing.md), crashing inputs, distinct
# crashes, aborts, time and rate, as a markdown table.
#
# Usage: scripts/fuzz.sh [N] [extra strokerd-fuzz arguments, e.g. --target config --seed 7]
#
# Seeds: the built-in ones (shipped configs, our encoders' output, the librealsense-written bags
# under tests/fuzz/seeds/) plus, when present, the shared D435 recording (whole file for the bag
# targets, its messages for the per-message decoders): $STROKERD_RECORDING, default
# /work/shared/data/d435_single_depth_color_640x480.bag.
# Crashing inputs go to tests/fuzz/crashes/<target>/ (commit them: tests/regressions.rs runs
# them). Exit status 1 when anything crashed.
set -euo pipefail
cd "$(dirname "$0")/.."
n="${1:-1000000}"
shift || true
recording="${STROKERD_RECORDING:-$(pwd)/../shared/data/d435_single_depth_color_640x480.bag}"
# The test profile (opt-level 2) shares its build with `cargo test`.
cargo build -q --profile test -p strokerd-fuzz --bin strokerd-fuzz
extra=()
if [ -f "$recording" ]; then extra+=(--recording "$recording"); else echo "fuzz.sh: no $recording, built-in seeds only" >&2; fi
start=$(date +%s)
set +e
target/debug/strokerd-fuzz --inputs "$n" --crashes tests/fuzz/crashes "${extra[@]}" "$@"
rc=$?
set -e
echo "fuzz.sh: $n inputs per target, $(( $(date +%s) - start )) s in all, exit $rc"
exit $rc
