#!/usr/bin/env bash
# Per-frame tracker latency of the running daemon at 30 and 90 fps (the D435's modes), against
# the simulator, one invocation of each in this script: capture → sample published (the whole
# tracker path: extraction, voxel, thinning, ICP), and the ICP stage alone; median, p99, p99.9,
# max, and the ratio of the worst case to the frame period.
#
# Then the step's own worst case told apart from the machine's stalls (benches/tracker_repeat.rs):
# C6 in lockstep, each frame's step repeated from the same state; the least of the repeats is
# the step's work, the spread above it the machine (a vCPU stall counts as thread CPU time too).
#
#   scripts/bench_tracker.sh [--seconds N]
set -euo pipefail
REPO="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
SECONDS_RUN=20
[[ "${1:-}" == "--seconds" ]] && SECONDS_RUN="$2"
OUT="$(mktemp -d -t strokerd-bench-tracker.XXXXXX)"
(cd "$REPO" && cargo build -q --release -p strokerd --bin strokerd)
for fps in 30 90; do
    sed -e "s#/tmp/strokerd-sim.sock#$OUT/telemetry-$fps.sock#" -e "s/^fps = 30$/fps = $fps/" \
        "$REPO/config/sim.toml" >"$OUT/sim-$fps.toml"
    "$REPO/target/release/strokerd" run --config "$OUT/sim-$fps.toml" --continuous \
        --max-seconds "$SECONDS_RUN" >"$OUT/run-$fps.json" 2>"$OUT/run-$fps.log" || true
done
python3 - "$OUT" <<'PY'
import json, sys
out = sys.argv[1]
print(f"{'fps':>4} {'stage':<17} {'frames':>7} {'median ms':>10} {'p99 ms':>8} {'p99.9 ms':>9} {'max ms':>8} {'max/period':>10}")
for fps in (30, 90):
    d = json.load(open(f"{out}/run-{fps}.json"))
    period = 1000.0 / fps
    for key, name in (("frame_latency", "capture→sample"), ("track_time", "tracker step"),
                      ("track_cpu_time", "tracker step cpu"), ("icp_time", "icp")):
        h = d[key]
        print(f"{fps:>4} {name:<17} {h['count']:>7} {h['median_us']/1e3:>10.2f} {h['p99_us']/1e3:>8.2f} "
              f"{h['p999_us']/1e3:>9.2f} {h['max_us']/1e3:>8.2f} {h['max_us']/1e3/period:>10.2f}")
    f = d["frames"]
    print(f"{fps:>4} frames captured {f['captured']}, dropped {f['dropped']}, tracked {f['tracked']}")
print("capture→sample includes the simulator's own rendering of the frame (it runs on the same two cores);")
print("tracker step = extraction + voxel + model support + ICP + bands + visibility-aware fitness;")
print("tracker step cpu = the tracker thread's CPU time for it (CLOCK_THREAD_CPUTIME_ID): its own work,")
print("without preemption by other threads; a hypervisor's stall of the vCPU still counts (see below).")
PY
echo
(cd "$REPO" && cargo bench -q -p strokerd --bench tracker_repeat -- --seconds "$SECONDS_RUN" --reps 4)
