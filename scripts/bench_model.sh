#!/usr/bin/env bash
# Performance benchmark: our model pipeline vs Open3D 0.20 (1 thread), one run.
#
#   scripts/bench_model.sh [--out DIR] [--reps N] [--ours-json FILE] [--open3d-json FILE]
#
#   1. <o3d venv>/bin/python <shared>/bench/peer/bench_open3d.py --data <bench>
#        --out DIR/open3d --libs open3d --threads 1 --reps N   (voxel, normals, BPA, ICP;
#        a few minutes)                                        [skipped by --open3d-json]
#   2. cargo bench -p strokerd --bench model_pipeline -- --data <bench> --json DIR/ours.json
#                                                              [skipped by --ours-json]
#   3. prints a markdown table (also saved as DIR/comparison.md): per stage and voxel,
#      ours median/max, Open3D median/max, ratio Open3D/ours, totals, and whether ours
#      is <= 1/5 of Open3D's total at 5 mm.
#
# Environment: STROKERD_SHARED (default <repo>/../shared), STROKERD_TESTDATA
# (default <repo>/target/testdata), STROKERD_O3D_VENV (default <repo>/.venv-o3d).
set -euo pipefail

SCRIPT_DIR="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
REPO="$(cd "$SCRIPT_DIR/.." && pwd)"
SHARED="${STROKERD_SHARED:-$REPO/../shared}"
TESTDATA="${STROKERD_TESTDATA:-$REPO/target/testdata}"
O3D_VENV="${STROKERD_O3D_VENV:-$REPO/.venv-o3d}"
BENCH="$TESTDATA/bench"

die() { echo "bench_model.sh: ERROR: $*" >&2; exit 1; }
OUT="" REPS=20 OURS_JSON="" O3D_JSON=""
while (($#)); do
    case "$1" in
        --out) OUT="$2"; shift 2 ;;
        --reps) REPS="$2"; shift 2 ;;
        --ours-json) OURS_JSON="$2"; shift 2 ;;
        --open3d-json) O3D_JSON="$2"; shift 2 ;;
        -h|--help) sed -n '2,17p' "$0"; exit 0 ;;
        *) die "unknown argument: $1 (see --help)" ;;
    esac
done
[[ -n "$OUT" ]] || OUT="$(mktemp -d -t strokerd-bench.XXXXXX)"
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
    echo "== Open3D (bench_open3d.py, 1 thread, reps $REPS) -> $OUT/open3d" >&2
    t0=$SECONDS
    PYTHONDONTWRITEBYTECODE=1 "$O3D_PY" "$SHARED/bench/peer/bench_open3d.py" --data "$BENCH" --out "$OUT/open3d" \
        --libs open3d --threads 1 --reps "$REPS" >"$OUT/open3d.log" 2>&1 \
        || { tail -n 40 "$OUT/open3d.log" >&2; die "bench_open3d.py failed (log: $OUT/open3d.log)"; }
    echo "== Open3D done in $((SECONDS - t0)) s" >&2
    O3D_JSON="$OUT/open3d/worker_open3d_1T.json"
fi
[[ -f "$O3D_JSON" ]] || die "no Open3D results: $O3D_JSON"

# ---------------------------------------------------------------- 2. ours
if [[ -z "$OURS_JSON" ]]; then
    echo "== ours (cargo bench -p strokerd --bench model_pipeline)" >&2
    t0=$SECONDS
    OURS_JSON="$OUT/ours.json"
    (cd "$REPO" && cargo bench -p strokerd --bench model_pipeline -- \
        --data "$BENCH" --json "$OURS_JSON") || die "cargo bench failed"
    echo "== ours done in $((SECONDS - t0)) s" >&2
fi
[[ -f "$OURS_JSON" ]] || die "no results of ours: $OURS_JSON"

# --------------------------------------------------------------- 3. table
"$O3D_PY" - "$O3D_JSON" "$OURS_JSON" "$OUT/comparison.md" <<'PY'
import json, re, sys

o3d_path, ours_path, md_path = sys.argv[1:4]
o3d = json.load(open(o3d_path))
if "runs" in o3d:                       # results.json: pick the open3d 1-thread run
    o3d = next(r for r in o3d["runs"] if r["lib"] == "open3d" and r["nthreads"] == 1)
assert o3d["lib"] == "open3d" and o3d["nthreads"] == 1, (o3d["lib"], o3d["nthreads"])
ours = json.load(open(ours_path))
STAGES = ["voxel_down_sample", "estimate_normals", "ball_pivoting"]


def vox_mm(variant):
    m = re.search(r"(\d+(?:\.\d+)?) mm$", variant)
    return float(m.group(1)) if m else None


def o3d_row(stage, v):
    """(median, max, n) of Open3D's rows for a stage (normals = KNN 30 + orient)."""
    if stage == "estimate_normals":
        rows = [r for r in o3d["stages"] if vox_mm(r["variant"]) == v and (
            (r["stage"] == "estimate_normals" and r["variant"].startswith("KNN 30"))
            or (r["stage"] == "orient normals z<0" and "KNN 30" in r["variant"]))]
        want = 2
    else:
        rows = [r for r in o3d["stages"] if r["stage"] == stage and r["lib"] == "open3d"
                and vox_mm(r["variant"]) == v]
        want = 1
    if len(rows) != want:
        sys.exit("Open3D results: expected %d row(s) for %s at %g mm, found %d"
                 % (want, stage, v, len(rows)))
    return (sum(r["median_ms"] for r in rows), sum(r["max_ms"] for r in rows),
            min(r["n"] for r in rows))


def our_row(stage, v):
    rows = [r for r in ours if r["stage"] == stage and float(r["voxel_mm"]) == v]
    if len(rows) > 1:
        sys.exit("ours: %d rows for %s at %g mm" % (len(rows), stage, v))
    return (rows[0]["median_ms"], rows[0]["max_ms"], rows[0]["n"]) if rows else None


def f(x):
    return "%.3f" % x if x is not None else "–"


def ratio(a, b):
    return "%.2f×" % (a / b) if a is not None and b else "–"


voxels = sorted({float(r["voxel_mm"]) for r in ours} | {5.0, 10.0})
L = ["| stage | voxel | ours median ms | ours max ms | Open3D median ms | Open3D max ms "
     "| Open3D / ours (median) |", "|---|---|---|---|---|---|---|"]
totals = {}
for v in voxels:
    so = [0.0, 0.0]
    sw = [0.0, 0.0]
    have_all = True
    for st in STAGES:
        oo = o3d_row(st, v)
        w = our_row(st, v)
        if w is None:
            have_all = False
        else:
            sw[0] += w[0]; sw[1] += w[1]
        so[0] += oo[0]; so[1] += oo[1]
        name = st + (" (KNN 30 + orient)" if st == "estimate_normals" else "")
        L.append("| %s | %g mm | %s | %s | %s | %s | %s |" % (
            name, v, f(w and w[0]), f(w and w[1]), f(oo[0]), f(oo[1]),
            ratio(oo[0], w and w[0])))
    sw_med = sw[0] if have_all else None
    L.append("| **total (sum of the 3 stages)** | %g mm | %s | %s | %s | %s | %s |" % (
        v, f(sw_med), f(sw[1] if have_all else None), f(so[0]), f(so[1]),
        ratio(so[0], sw_med)))
    mt = our_row("model_total", v)
    if mt:
        L.append("| model_total (ours, end to end) | %g mm | %s | %s | %s | %s | %s |" % (
            v, f(mt[0]), f(mt[1]), f(so[0]), f(so[1]), ratio(so[0], mt[0])))
    totals[v] = (sw_med, mt[0] if mt else None, so[0])

L.append("")
L.append("Open3D: %s, 1 thread (pinned), %s; normals row = estimate_normals(KNN 30) + "
         "orient_normals_to_align_with_direction: sum of the two medians / maxima. "
         "Totals: sums of per-stage medians / maxima." % (
             ", ".join("%s %s" % kv for kv in o3d.get("versions", {}).items()),
             "reps %s" % o3d.get("params", {}).get("reps", "?")))
sw_med, mt_med, so_med = totals[5.0]
# The goal compares the same stages (voxel + normals + Ball-Pivoting): Open3D has no stroke-path
# stage. Our end-to-end model_total (with the path) is reported beside it.
if sw_med is None:
    L.append("Goal (ours ≤ 1/5 of Open3D's total at 5 mm): no results of ours at 5 mm.")
else:
    ok = sw_med <= so_med / 5
    L.append("Goal (ours ≤ 1/5 of Open3D's total for the same stages at 5 mm): ours %.3f ms vs "
             "Open3D %.3f ms / 5 = %.3f ms → **%s** (Open3D / ours = %.2f×)" % (
                 sw_med, so_med, so_med / 5, "MET" if ok else "NOT MET", so_med / sw_med))
    if mt_med:
        L.append("Including our stroke-path stage (model_total %.3f ms): Open3D's three stages / ours = "
                 "%.2f×" % (mt_med, so_med / mt_med))
text = "\n".join(L) + "\n"
open(md_path, "w").write(text)
print(text, end="")
PY
echo "results: $OUT/comparison.md (Open3D: $O3D_JSON, ours: $OURS_JSON)" >&2
