#!/usr/bin/env bash
# Control-loop timing benchmark: wake-up latency of our PeriodicTimer vs cyclictest (rt-tests) on
# this machine, one right after the other, under the same conditions (100 Hz, mlockall, and
# SCHED_FIFO 80 when this user is permitted it).
#
#   scripts/bench_control.sh [--out DIR] [--seconds N] [--period-us US] [--cpu N]
#
#   1. cargo bench -p strokerd --bench control_jitter -- --seconds N --period-us US
#        --hist DIR/ours.hist [--fifo 80] [--cpu N] [--dma-latency 0]
#        (PeriodicTimer loop with a small fixed amount of work per cycle)
#   2. cyclictest -q -m -i US -l N*1e6/US -h 100000 [-p 80] [-a N]   → DIR/cyclictest.hist
#        (rt-tests is installed with apt-get if cyclictest is missing; clock_nanosleep on
#        CLOCK_MONOTONIC with absolute deadlines is its default, the old -n flag is gone in 2.x)
#   3. prints a table (also saved as DIR/comparison_control.md): samples, median, p99, p99.9, max
#      wake-up latency in µs per column, and each column's ratio to cyclictest.
#
# Columns: every source leaves DIR/NAME.hist, one "latency_us count" line per 1 µs bin (floor),
# and, for samples beyond a histogram's range, one "overflow COUNT LIMIT_US MAX_US" line (a
# percentile that falls among them prints as ">LIMIT").
# To add one (e.g. the daemon's own control loop), write a run_NAME function that produces
# DIR/NAME.hist and add NAME to COLUMNS; the table and ratios follow.
set -euo pipefail

SCRIPT_DIR="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
REPO="$(cd "$SCRIPT_DIR/.." && pwd)"

die() { echo "bench_control.sh: ERROR: $*" >&2; exit 1; }
OUT="" SECONDS_RUN=30 PERIOD_US=10000 CPU=""
while (($#)); do
    case "$1" in
        --out) OUT="$2"; shift 2 ;;
        --seconds) SECONDS_RUN="$2"; shift 2 ;;
        --period-us) PERIOD_US="$2"; shift 2 ;;
        --cpu) CPU="$2"; shift 2 ;;
        -h|--help) sed -n '2,20p' "$0"; exit 0 ;;
        *) die "unknown argument: $1 (see --help)" ;;
    esac
done
[[ "$SECONDS_RUN" =~ ^[0-9]+$ && "$SECONDS_RUN" -gt 0 ]] || die "--seconds must be a positive integer"
[[ "$PERIOD_US" =~ ^[0-9]+$ && "$PERIOD_US" -gt 0 ]] || die "--period-us must be a positive integer"
[[ -z "$CPU" || "$CPU" =~ ^[0-9]+$ ]] || die "--cpu must be a CPU index"
[[ -n "$OUT" ]] || OUT="$(mktemp -d -t strokerd-bench-control.XXXXXX)"
mkdir -p "$OUT"
OUT="$(cd "$OUT" && pwd)"
LOOPS=$(( SECONDS_RUN * 1000000 / PERIOD_US ))
CT_HIST_US=100000   # cyclictest histogram range (1 µs bins): 10 periods at 100 Hz

# Same scheduling for every column: SCHED_FIFO 80 if permitted, else the normal scheduler.
PRIO=""
if command -v chrt >/dev/null && chrt -f 80 true 2>/dev/null; then PRIO=80; fi
echo "bench_control.sh: ${LOOPS} cycles of ${PERIOD_US} us per column," \
     "SCHED_FIFO ${PRIO:-not permitted (normal scheduler)}${CPU:+, cpu $CPU}; output in $OUT"

ensure_cyclictest() {
    command -v cyclictest >/dev/null && return 0
    local sudo=""
    if [[ "$(id -u)" -ne 0 ]]; then
        command -v sudo >/dev/null || die "cyclictest missing and not root (no sudo): install rt-tests"
        sudo="sudo"
    fi
    echo "bench_control.sh: installing rt-tests (cyclictest)"
    $sudo apt-get install -y rt-tests >/dev/null 2>&1 \
        || { $sudo apt-get update >/dev/null && $sudo apt-get install -y rt-tests >/dev/null; } \
        || die "apt-get install rt-tests failed"
    command -v cyclictest >/dev/null || die "rt-tests installed but no cyclictest on PATH"
}

run_ours() {
    local args=(--seconds "$SECONDS_RUN" --period-us "$PERIOD_US" --hist "$OUT/ours.hist")
    [[ -n "$PRIO" ]] && args+=(--fifo "$PRIO")
    [[ -n "$CPU" ]] && args+=(--cpu "$CPU")
    [[ -w /dev/cpu_dma_latency ]] && args+=(--dma-latency 0)   # as cyclictest does by default
    (cd "$REPO" && cargo bench -q -p strokerd --bench control_jitter -- "${args[@]}") | tee "$OUT/ours.log"
}

run_cyclictest() {
    ensure_cyclictest
    local args=(-q -m -i "$PERIOD_US" -l "$LOOPS" -h "$CT_HIST_US")
    [[ -n "$PRIO" ]] && args+=(-p "$PRIO")
    [[ -n "$CPU" ]] && args+=(-a "$CPU")
    echo "cyclictest ${args[*]}"
    cyclictest "${args[@]}" >"$OUT/cyclictest.out"
    # Histogram lines "bucket_us count"; samples beyond CT_HIST_US only have a count and the max.
    awk -v limit="$CT_HIST_US" '
        /^# Max Latencies:/ { max = $4 + 0 }
        /^# Histogram Overflows:/ { over = $4 + 0 }
        /^[0-9]+[ \t]+[0-9]+/ { if ($2 + 0 > 0) print $1 + 0, $2 + 0 }
        END { if (over > 0) print "overflow", over, limit, max }
    ' "$OUT/cyclictest.out" >"$OUT/cyclictest.hist"
    grep '^#' "$OUT/cyclictest.out" | grep -v 'Histogram Overflow at' || true
}

# The daemon itself: its control thread during a simulated stroke (config/sim.toml, the
# simulator rendering on the same cores), wake-up latency from the recorded command stream.
run_daemon() {
    local cfg="$OUT/daemon.toml"
    sed "s#/tmp/strokerd-sim.sock#$OUT/telemetry.sock#" "$REPO/config/sim.toml" >"$cfg"
    (cd "$REPO" && cargo build -q --release -p strokerd --bin strokerd)
    "$REPO/target/release/strokerd" run --config "$cfg" --continuous --max-seconds "$SECONDS_RUN" \
        --record "$OUT/daemon.csv" >"$OUT/daemon.json" 2>"$OUT/daemon.log" || true
    python3 - "$OUT/daemon.csv" >"$OUT/daemon.hist" <<'PY'
import csv, collections, sys
rows = list(csv.DictReader(open(sys.argv[1])))
h = collections.Counter(max(0, int(r["wake_latency_ns"])) // 1000 for r in rows)
for us in sorted(h):
    print(us, h[us])
PY
}

COLUMNS=(ours daemon cyclictest)
BASELINE=cyclictest
for c in "${COLUMNS[@]}"; do
    "run_$c"
    [[ -s "$OUT/$c.hist" ]] || die "column $c produced no histogram ($OUT/$c.hist)"
done

python3 - "$OUT" "$BASELINE" "${COLUMNS[@]}" <<'EOF' | tee "$OUT/comparison_control.md"
import math, sys
out, base, cols = sys.argv[1], sys.argv[2], sys.argv[3:]

def load(name):
    """Bins [(latency_us, count)] and overflow (count, limit_us, max_us)."""
    bins, over = {}, (0, 0, 0)
    for line in open(f"{out}/{name}.hist"):
        f = line.split()
        if f[0] == "overflow":
            over = tuple(int(x) for x in f[1:4])
        else:
            bins[int(f[0])] = bins.get(int(f[0]), 0) + int(f[1])
    return sorted(bins.items()), over

def stats(name):
    hist, (n_over, limit, max_over) = load(name)
    total = sum(n for _, n in hist) + n_over
    def pct(p):  # nearest rank on 1 us bins: (value, exact?)
        rank, seen = max(1, math.ceil(p / 100 * total)), 0
        for v, n in hist:
            seen += n
            if seen >= rank:
                return (v, True)
        return (limit, False)
    top = max_over if n_over else hist[-1][0]
    return {"samples": (total, True), "median": pct(50), "p99": pct(99), "p99.9": pct(99.9),
            "max": (top, True)}

def show(x):
    return str(x[0]) if x[1] else f">{x[0]}"

s = {c: stats(c) for c in cols}
others = [c for c in cols if c != base]
head = ["wake-up latency (us)"] + cols + [f"{c}/{base}" for c in others]
print("| " + " | ".join(head) + " |")
print("|" + "---|" * len(head))
for k in ["samples", "median", "p99", "p99.9", "max"]:
    row = [k] + [show(s[c][k]) for c in cols]
    for c in others:
        (a, ea), (b, eb) = s[c][k], s[base][k]
        ok = k != "samples" and ea and eb and b > 0
        row.append(f"{a / b:.2f}" if ok else "-")
    print("| " + " | ".join(row) + " |")
EOF
