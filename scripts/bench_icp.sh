#!/usr/bin/env bash
# Performance benchmark: the tracker's ICP vs Open3D 0.20 point-to-point ICP (1 thread), one run.
#
#   scripts/bench_icp.sh [--out DIR] [--reps N] [--ours-json FILE] [--open3d-json FILE]
#
#   1. <o3d venv>/bin/python <shared>/bench/peer/bench_open3d.py --data <bench>
#        --out DIR/open3d --libs open3d --threads 1 --voxels 0.005
#        (all its stages; its ICP rows are what is compared; a few minutes)
#                                                 [skipped by --open3d-json DIR/open3d/results.json]
#   2. cargo bench -p strokerd --bench icp_tracker -- --data <bench> --json DIR/ours_icp.json
#        [--reps N]                                                      [skipped by --ours-json]
#   3. prints a markdown table (also saved as DIR/comparison_icp.md): per sequence (slow, fast,
#      fast_t10, occluded) our median / max per-frame ICP time vs Open3D's point-to-point
#      tracker (init "previous": warm start from its previous estimate) median / max per-frame
#      registration_icp time, both rotation errors vs ground truth (mean / max over the frames),
#      the ratio Open3D / ours (median), and whether ours is >= 10x faster at the median with a
#      mean rotation error no worse (<= Open3D's + 0.001 deg); then the adversarial rows of
#      ours and their worst time vs the 5 ms target.
#
# Open3D's figures come from bench_open3d.py's results.json (per-frame times and errors; its
# accuracy pass adds rot_err_deg to every frame). Environment: STROKERD_SHARED (default
# <repo>/../shared), STROKERD_TESTDATA (default <repo>/target/testdata), STROKERD_O3D_VENV
# (default <repo>/.venv-o3d).
set -euo pipefail

SCRIPT_DIR="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
REPO="$(cd "$SCRIPT_DIR/.." && pwd)"
SHARED="${STROKERD_SHARED:-$REPO/../shared}"
TESTDATA="${STROKERD_TESTDATA:-$REPO/target/testdata}"
O3D_VENV="${STROKERD_O3D_VENV:-$REPO/.venv-o3d}"
BENCH="$TESTDATA/bench"

die() { echo "bench_icp.sh: ERROR: $*" >&2; exit 1; }
OUT="" REPS="" OURS_JSON="" O3D_JSON=""
while (($#)); do
    case "$1" in
        --out) OUT="$2"; shift 2 ;;
        --reps) REPS="$2"; shift 2 ;;
        --ours-json) OURS_JSON="$2"; shift 2 ;;
        --open3d-json) O3D_JSON="$2"; shift 2 ;;
        -h|--help) sed -n '2,23p' "$0"; exit 0 ;;
        *) die "unknown argument: $1 (see --help)" ;;
    esac
done
[[ -n "$OUT" ]] || OUT="$(mktemp -d -t strokerd-bench-icp.XXXXXX)"
mkdir -p "$OUT"
OUT="$(cd "$OUT" && pwd)"
[[ -f "$SHARED/bench/peer/bench_open3d.py" ]] \
    || die "missing $SHARED/bench/peer/bench_open3d.py (set STROKERD_SHARED)"

O3D_PY="$(STROKERD_VENV="$O3D_VENV" \
          STROKERD_REQUIREMENTS="$SCRIPT_DIR/requirements-open3d.txt" \
          STROKERD_IMPORT_CHECK="numpy, open3d" \
          "$SCRIPT_DIR/pyenv.sh" | tail -n 1)"
if [[ ! -f "$BENCH/.stamp" || ! -f "$BENCH/ground_truth.json" ]]; then
    "$SCRIPT_DIR/test-setup.sh"
fi

# ------------------------------------------------------------- 1. Open3D
if [[ -z "$O3D_JSON" ]]; then
    O3D_ARGS=(--libs open3d --threads 1)
    if PYTHONDONTWRITEBYTECODE=1 "$O3D_PY" "$SHARED/bench/peer/bench_open3d.py" --help 2>/dev/null \
            | grep -q -- '--voxels'; then
        O3D_ARGS+=(--voxels 0.005)
    fi
    echo "== Open3D (bench_open3d.py ${O3D_ARGS[*]}) -> $OUT/open3d" >&2
    t0=$SECONDS
    PYTHONDONTWRITEBYTECODE=1 "$O3D_PY" "$SHARED/bench/peer/bench_open3d.py" --data "$BENCH" \
        --out "$OUT/open3d" "${O3D_ARGS[@]}" >"$OUT/open3d.log" 2>&1 \
        || { tail -n 40 "$OUT/open3d.log" >&2; die "bench_open3d.py failed (log: $OUT/open3d.log)"; }
    echo "== Open3D done in $((SECONDS - t0)) s" >&2
    O3D_JSON="$OUT/open3d/results.json"
fi
[[ -f "$O3D_JSON" ]] || die "no Open3D results: $O3D_JSON"

# ---------------------------------------------------------------- 2. ours
if [[ -z "$OURS_JSON" ]]; then
    echo "== ours (cargo bench -p strokerd --bench icp_tracker)" >&2
    t0=$SECONDS
    OURS_JSON="$OUT/ours_icp.json"
    EXTRA=()
    [[ -z "$REPS" ]] || EXTRA=(--reps "$REPS")
    if ! (cd "$REPO" && cargo bench -p strokerd --bench icp_tracker -- \
            --data "$BENCH" --json "$OURS_JSON" "${EXTRA[@]}") 2>&1 | tee "$OUT/ours_icp.log" >&2; then
        die "cargo bench failed (log: $OUT/ours_icp.log)"
    fi
    echo "== ours done in $((SECONDS - t0)) s" >&2
fi
[[ -f "$OURS_JSON" ]] || die "no results of ours: $OURS_JSON"

# --------------------------------------------------------------- 3. table
"$O3D_PY" - "$O3D_JSON" "$OURS_JSON" "$OUT/comparison_icp.md" <<'PY'
import json, statistics, sys

o3d_path, ours_path, md_path = sys.argv[1:4]
res = json.load(open(o3d_path))
runs = res["runs"] if "runs" in res else [res]
try:
    o3d = next(r for r in runs if r["lib"] == "open3d" and r["nthreads"] == 1)
except StopIteration:
    sys.exit("%s: no open3d 1-thread run" % o3d_path)
ours = json.load(open(ours_path))
SEQS = ["slow", "fast", "fast_t10", "occluded"]
FACTOR, TARGET_MS = 10.0, 5.0
# "No worse": ours <= Open3D + this (deg), numerical noise only; as tests/icp_vs_open3d.rs.
ROT_SLACK_DEG = 1e-3
VOXEL = 0.005


def o3d_rows(seq):
    rows = [r for r in o3d["frames"] if r["method"] == "o3d_p2p" and r["init"] == "previous"
            and r["seq"] == seq and abs(r["voxel"] - VOXEL) < 1e-9]
    if not rows:
        sys.exit("Open3D results: no o3d_p2p / previous rows for %s at 5 mm" % seq)
    if any("rot_err_deg" not in r for r in rows):
        sys.exit("Open3D results: frames without rot_err_deg (pass results.json, not a "
                 "worker JSON: the accuracy pass adds the errors)")
    if seq.startswith("occluded"):       # one frame, timed reps times
        med, mx = rows[0]["time_ms"], rows[0]["time_max_ms"]
    else:                                # one call per frame: over the frames
        t = [r["time_ms"] for r in rows]
        med, mx = statistics.median(t), max(t)
    e = [r["rot_err_deg"] for r in rows]
    return dict(median=med, max=mx, n=len(rows), err_mean=sum(e) / len(e), err_max=max(e),
                iters=statistics.median([r["iterations"] for r in rows
                                         if r.get("iterations") is not None] or [0]))


def our_row(case):
    rows = [r for r in ours if r["case"] == case]
    if len(rows) > 1:
        sys.exit("ours: %d rows for %s" % (len(rows), case))
    return rows[0] if rows else None


def f(x, fmt="%.3f"):
    return fmt % x if x is not None else "–"


L = ["| sequence | ours median ms | ours max ms | Open3D median ms | Open3D max ms "
     "| Open3D / ours (median) | ours rot err mean / max ° | Open3D rot err mean / max ° "
     "| ≥ %g× faster, rot err no worse |" % FACTOR, "|---|---|---|---|---|---|---|---|---|"]
verdicts = []
for s in SEQS:
    o = o3d_rows(s)
    w = our_row(s)
    if w is None:
        L.append("| %s | – | – | %s | %s | – | – | %s / %s | no result of ours |" % (
            s, f(o["median"]), f(o["max"]), f(o["err_mean"], "%.5f"), f(o["err_max"], "%.4f")))
        verdicts.append(False)
        continue
    ratio = o["median"] / w["median_ms"] if w.get("median_ms") else None
    fast = ratio is not None and ratio >= FACTOR
    acc = (w.get("rot_err_mean_deg") is not None
           and w["rot_err_mean_deg"] <= o["err_mean"] + ROT_SLACK_DEG)
    ok = fast and acc
    verdicts.append(ok)
    why = [] if ok else ([] if fast else ["speed"]) + ([] if acc else ["rot err"])
    L.append("| %s | %s | %s | %s | %s | %s | %s / %s | %s / %s | %s |" % (
        s, f(w["median_ms"]), f(w["max_ms"]), f(o["median"]), f(o["max"]),
        f(ratio, "%.1f×"), f(w.get("rot_err_mean_deg"), "%.5f"),
        f(w.get("rot_err_max_deg"), "%.4f"), f(o["err_mean"], "%.5f"), f(o["err_max"], "%.4f"),
        "yes" if ok else "**no** (%s)" % ", ".join(why)))

adv = [r for r in ours if r["case"].startswith("adversarial")]
L += ["", "| adversarial case (ours) | median ms | max ms | n | ≤ %g ms |" % TARGET_MS,
      "|---|---|---|---|---|"]
for r in adv:
    ok = r.get("max_ms") is not None and r["max_ms"] <= TARGET_MS
    L.append("| %s | %s | %s | %s | %s |" % (r["case"], f(r.get("median_ms")), f(r.get("max_ms")),
                                              r.get("n"), "yes" if ok else "**no**"))
L.append("")
vers = ", ".join("%s %s" % kv for kv in o3d.get("versions", {}).items())
L.append("Open3D: %s, 1 thread (pinned): registration_icp(source=P_down, target=Q_down, 0.025, "
         "init = its previous estimate, PointToPoint, relative fitness / rmse 1e-6, 30 "
         "iterations) per frame, call time (it builds Q's KD-tree inside); fast_t10 starts from "
         "the motion 1/30 s before its first frame, occluded from its estimate of the fast frame "
         "before. Ours: the ICP stage's time per frame (median / max over frames × reps). "
         "Rotation errors vs ground_truth.json's T_gt." % vers)
ok_all = all(verdicts)
L.append("Goal (every sequence: ours ≥ %g× faster at the median, mean rotation error no worse "
         "than Open3D's, i.e. ≤ Open3D's + %g°): **%s** (%d/%d sequences)." % (
             FACTOR, ROT_SLACK_DEG, "MET" if ok_all else "NOT MET", sum(verdicts),
             len(verdicts)))
if adv:
    timed = [r for r in adv if r.get("max_ms") is not None]
    if len(timed) < len(adv):
        L.append("Goal (adversarial worst case ≤ %g ms): **NOT MET** (untimed rows: %s)." % (
            TARGET_MS, ", ".join(r["case"] for r in adv if r.get("max_ms") is None)))
    else:
        w = max(adv, key=lambda r: r["max_ms"])
        L.append("Goal (adversarial worst case ≤ %g ms): worst %s, max %.3f ms → **%s**." % (
            TARGET_MS, w["case"], w["max_ms"],
            "MET" if w["max_ms"] <= TARGET_MS else "NOT MET"))
else:
    L.append("Goal (adversarial worst case ≤ %g ms): no adversarial rows of ours." % TARGET_MS)
text = "\n".join(L) + "\n"
open(md_path, "w").write(text)
print(text, end="")
PY
echo "results: $OUT/comparison_icp.md (Open3D: $O3D_JSON, ours: $OURS_JSON)" >&2
