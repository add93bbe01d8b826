#!/usr/bin/env bash
# Test setup the Rust tests rely on. Idempotent; a second run only checks stamps.
#
#   1. scripts/pyenv.sh                     -> venv with numpy + pyrealsense2
#   2. <shared>/bench/peer/make_back_clouds.py --out <testdata>/bench
#   3. scripts/rs_deproject_fixture.py <shared>/data/<bag> <testdata>/rs_deproject
#   4. scripts/pyenv.sh with requirements-rsbag.txt -> .venv-rsbag: pyrealsense2 2.57, whose
#      recorder still writes ROS 1 .bag (the replay tests write recordings with it)
#   5. scripts/ros1-setup.sh                -> Debian's rosmaster + rospy (the ros1 backend's test)
#   6. Node.js (Debian's nodejs) for the segmenter stand-in and its tests (segmenter/)
#   7. systemd-analyze (Debian's systemd) for the unit lint (daemon/tests/systemd_unit.rs, which
#      fails without it)
#   8. <testdata>/READY
#
# A step is skipped when its output stamp exists and is newer than every one of
# its inputs (generator script, data file, requirements, this script).
#
# Environment:
#   STROKERD_SHARED    shared reference dir (default: <repo>/../shared, may be read-only)
#   STROKERD_TESTDATA  output dir           (default: <repo>/target/testdata)
#   STROKERD_VENV      venv dir, see pyenv.sh (default: <repo>/.venv)
#   STROKERD_FORCE=1   redo every step
set -euo pipefail

SCRIPT_DIR="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
REPO="$(cd "$SCRIPT_DIR/.." && pwd)"
SHARED="${STROKERD_SHARED:-$REPO/../shared}"
TESTDATA="${STROKERD_TESTDATA:-$REPO/target/testdata}"
FORCE="${STROKERD_FORCE:-0}"

die() { echo "test-setup.sh: ERROR: $*" >&2; exit 1; }
log() { echo "test-setup: $*" >&2; }

# ------------------------------------------------------------ shared inputs
[[ -d "$SHARED" ]] || die "shared reference directory not found: $SHARED
  (expected ../shared beside the repository, or set STROKERD_SHARED)"
SHARED="$(cd "$SHARED" && pwd)"
GEN="$SHARED/bench/peer/make_back_clouds.py"
BAG="$SHARED/data/d435_single_depth_color_640x480.bag"
for f in "$GEN" "$BAG"; do
    [[ -f "$f" ]] || die "missing shared input: $f"
done
REQ="$SCRIPT_DIR/requirements-test.txt"
RSFIX="$SCRIPT_DIR/rs_deproject_fixture.py"
SELF="$SCRIPT_DIR/test-setup.sh"

mkdir -p "$TESTDATA"
# Serialise concurrent callers (parallel test binaries): one does the work.
exec 9>"$TESTDATA/.lock"
flock 9

# up_to_date STAMP INPUT...: true when STAMP exists and is newer than all inputs.
up_to_date() {
    local stamp="$1"; shift
    [[ "$FORCE" != 1 && -f "$stamp" ]] || return 1
    local f
    for f in "$@"; do [[ "$stamp" -nt "$f" ]] || return 1; done
}
now() { date +%s.%N; }
since() { awk -v a="$1" -v b="$(now)" 'BEGIN { printf "%.1f s", b - a }'; }

# ------------------------------------------------------------------ 1. venv
t=$(now)
VPY="$("$SCRIPT_DIR/pyenv.sh" | tail -n 1)"
[[ -x "$VPY" ]] || die "pyenv.sh did not yield a python: '$VPY'"
log "python env ok: $VPY ($(since "$t"))"

# ------------------------------------------------------------ 2. bench data
BENCH="$TESTDATA/bench"
BENCH_STAMP="$BENCH/.stamp"
if up_to_date "$BENCH_STAMP" "$GEN" "$REQ" "$SELF"; then
    log "bench data up to date: $BENCH"
else
    t=$(now)
    rm -rf "$BENCH.tmp"
    PYTHONDONTWRITEBYTECODE=1 "$VPY" "$GEN" --out "$BENCH.tmp" >"$TESTDATA/bench.log" 2>&1 \
        || { cat "$TESTDATA/bench.log" >&2; die "make_back_clouds.py failed"; }
    [[ -f "$BENCH.tmp/P.ply" && -f "$BENCH.tmp/ground_truth.json" ]] \
        || die "make_back_clouds.py wrote no P.ply/ground_truth.json"
    rm -rf "$BENCH"
    mv "$BENCH.tmp" "$BENCH"
    touch "$BENCH_STAMP"
    log "bench data generated: $BENCH ($(since "$t")): $(tail -n 1 "$TESTDATA/bench.log")"
fi

# ------------------------------------------------- 3. librealsense fixture
RSOUT="$TESTDATA/rs_deproject"
RS_STAMP="$RSOUT/meta.json"        # written last, only on success
if up_to_date "$RS_STAMP" "$RSFIX" "$BAG" "$REQ" "$SELF"; then
    log "rs_deproject fixture up to date: $RSOUT"
else
    t=$(now)
    line="$("$VPY" "$RSFIX" "$BAG" "$RSOUT")" || die "rs_deproject_fixture.py failed"
    [[ -f "$RS_STAMP" ]] || die "rs_deproject_fixture.py wrote no $RS_STAMP"
    log "$line"
    log "rs_deproject fixture generated ($(since "$t"))"
fi

# ------------------------------------------------- 4. bag-writing venv
t=$(now)
RSBAG_VPY="$(STROKERD_VENV="${STROKERD_RSBAG_VENV:-$REPO/.venv-rsbag}" \
    STROKERD_REQUIREMENTS="$SCRIPT_DIR/requirements-rsbag.txt" "$SCRIPT_DIR/pyenv.sh" | tail -n 1)"
[[ -x "$RSBAG_VPY" ]] || die "pyenv.sh did not yield the bag-writing python: '$RSBAG_VPY'"
log "bag-writing python env ok: $RSBAG_VPY ($(since "$t"))"

# ------------------------------------------------------------- 5. ROS 1
t=$(now)
log "$("$SCRIPT_DIR/ros1-setup.sh") ($(since "$t"))"

# ------------------------------------------------------------- 6. Node.js
if ! command -v node >/dev/null 2>&1; then
    t=$(now)
    SUDO=()
    [[ "$(id -u)" == 0 ]] || SUDO=(sudo -n)
    nodelog="$(mktemp -t strokerd-node-apt.XXXXXX.log)"
    { DEBIAN_FRONTEND=noninteractive "${SUDO[@]}" apt-get update -q &&
      DEBIAN_FRONTEND=noninteractive "${SUDO[@]}" apt-get install -y -q --no-install-recommends nodejs; } \
        >"$nodelog" 2>&1 || { cat "$nodelog" >&2; die "apt-get install nodejs failed"; }
    rm -f "$nodelog"
    log "nodejs installed ($(since "$t"))"
fi
log "node ok: $(node --version)"

# ----------------------------------------------------- 7. systemd-analyze
if ! command -v systemd-analyze >/dev/null 2>&1; then
    t=$(now)
    SUDO=()
    [[ "$(id -u)" == 0 ]] || SUDO=(sudo -n)
    sdlog="$(mktemp -t strokerd-systemd-apt.XXXXXX.log)"
    { DEBIAN_FRONTEND=noninteractive "${SUDO[@]}" apt-get update -q &&
      DEBIAN_FRONTEND=noninteractive "${SUDO[@]}" apt-get install -y -q --no-install-recommends systemd; } \
        >"$sdlog" 2>&1 || { cat "$sdlog" >&2; die "apt-get install systemd failed"; }
    rm -f "$sdlog"
    log "systemd installed ($(since "$t"))"
fi
log "systemd-analyze ok: $(systemd-analyze --version | head -n 1)"

# ---------------------------------------------------------------- 8. READY
{
    echo "shared=$SHARED"
    echo "python=$VPY"
    echo "rsbag_python=$RSBAG_VPY"
    echo "bench=$BENCH"
    echo "rs_deproject=$RSOUT"
} >"$TESTDATA/READY.tmp"
mv "$TESTDATA/READY.tmp" "$TESTDATA/READY"
log "ready: $TESTDATA/READY"
