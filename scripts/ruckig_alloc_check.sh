#!/usr/bin/env bash
# C++-side allocation proof for the jerk limiter (DESIGN.md "Real-time rules" 2).
#
#   scripts/ruckig_alloc_check.sh
#
# Builds two examples (cargo profile "test": opt-level 2, shares artifacts with `cargo test`):
#   ruckig_updates        our shim: ruckig::Ruckig<8> behind daemon/cpp/ruckig_shim.cpp
#   ruckig_crate_wrapper  the ruckig crate's own Rust wrapper (Ruckig<0>, Vec-based), for comparison
# and runs each under valgrind memcheck for N=1000 and N=20000 updates with changing targets.
# Our shim passes when valgrind's "total heap usage: X allocs" is the same for both N (every
# allocation is at start-up, none per update); otherwise exit 1. The crate wrapper's numbers are
# only printed (it allocates per update). Respects CARGO_TARGET_DIR. Takes about a minute.
set -euo pipefail

SCRIPT_DIR="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
REPO="$(cd "$SCRIPT_DIR/.." && pwd)"
N_SMALL=1000
N_LARGE=20000

command -v valgrind >/dev/null || { echo "ruckig_alloc_check: valgrind not found (apt-get install valgrind)" >&2; exit 2; }

# Build both examples and learn their paths from cargo's JSON messages.
exes="$(cd "$REPO" && cargo build -q -p strokerd --profile test \
    --example ruckig_updates --example ruckig_crate_wrapper --message-format=json-render-diagnostics |
    python3 -c '
import json, sys
for line in sys.stdin:
    try:
        m = json.loads(line)
    except ValueError:
        continue
    if m.get("reason") == "compiler-artifact" and m.get("executable"):
        print(m["target"]["name"], m["executable"])
')"
exe_of() { awk -v n="$1" '$1 == n { print $2 }' <<<"$exes"; }
OURS="$(exe_of ruckig_updates)"
CRATE="$(exe_of ruckig_crate_wrapper)"
[[ -x "$OURS" && -x "$CRATE" ]] || { echo "ruckig_alloc_check: example build produced no executables" >&2; exit 2; }

# Prints the "total heap usage: X allocs" number of one run of "$@" under memcheck.
allocs() {
    local log
    log="$(mktemp)"
    if ! valgrind --tool=memcheck --log-file="$log" "$@" >/dev/null; then
        echo "ruckig_alloc_check: '$*' failed under valgrind:" >&2
        cat "$log" >&2
        rm -f "$log"
        exit 1
    fi
    local n
    n="$(sed -n 's/.*total heap usage: \([0-9,]*\) allocs.*/\1/p' "$log" | tr -d ,)"
    rm -f "$log"
    [[ -n "$n" ]] || { echo "ruckig_alloc_check: no heap summary from valgrind for '$*'" >&2; exit 1; }
    echo "$n"
}

ours_small="$(allocs "$OURS" "$N_SMALL")"
ours_large="$(allocs "$OURS" "$N_LARGE")"
crate_small="$(allocs "$CRATE" "$N_SMALL")"
crate_large="$(allocs "$CRATE" "$N_LARGE")"

printf 'shim  Ruckig<8> (ours):      N=%-6s %8s allocs   N=%-6s %8s allocs\n' \
    "$N_SMALL" "$ours_small" "$N_LARGE" "$ours_large"
printf 'ruckig crate Rust wrapper: N=%-6s %8s allocs   N=%-6s %8s allocs   (%s per update)\n' \
    "$N_SMALL" "$crate_small" "$N_LARGE" "$crate_large" \
    "$(awk -v a="$crate_small" -v b="$crate_large" -v s="$N_SMALL" -v l="$N_LARGE" 'BEGIN { printf "%.1f", (b - a) / (l - s) }')"

if [[ "$ours_small" != "$ours_large" ]]; then
    echo "FAIL: the shim allocates per update: $ours_small allocs for $N_SMALL updates," \
        "$ours_large for $N_LARGE" >&2
    exit 1
fi
echo "OK: the shim makes no allocation per update ($ours_small allocs in total, all at start-up)"
