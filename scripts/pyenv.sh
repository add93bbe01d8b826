#!/usr/bin/env bash
# Idempotent Python test environment for strokerd.
#
#   scripts/pyenv.sh            -> ensures Debian runtime libs, creates/updates the
#                                  venv, prints the venv's python path (last line).
#
# Environment:
#   STROKERD_VENV     venv directory            (default: <repo>/.venv, gitignored)
#   STROKERD_PYTHON   interpreter for the venv  (default: python3 first on PATH)
#   STROKERD_REQUIREMENTS  requirements file    (default: scripts/requirements-test.txt)
#   STROKERD_IMPORT_CHECK  modules imported after install (default: "numpy, pyrealsense2")
#
# Quiet on success: apt/pip output goes to <venv>.log files and is shown only on failure.
# A second run with unchanged requirements does no network access and takes ~0.1 s.
set -euo pipefail

SCRIPT_DIR="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
REPO="$(cd "$SCRIPT_DIR/.." && pwd)"
VENV="${STROKERD_VENV:-$REPO/.venv}"
PY="${STROKERD_PYTHON:-python3}"
REQ="${STROKERD_REQUIREMENTS:-$SCRIPT_DIR/requirements-test.txt}"
IMPORTS="${STROKERD_IMPORT_CHECK:-numpy, pyrealsense2}"
# Debian runtime libraries the wheels dlopen/link: pyrealsense2 (libusb-1.0, libudev),
# open3d (libusb-1.0). Extra packages can be appended by callers (space separated).
DEB_PKGS="libusb-1.0-0 libudev1 ${STROKERD_EXTRA_DEBS:-}"

die() { echo "pyenv.sh: $*" >&2; exit 1; }

[[ -f "$REQ" ]] || die "requirements file not found: $REQ"
command -v "$PY" >/dev/null 2>&1 || die "python interpreter '$PY' not found on PATH"

# ---------------------------------------------------------------- Debian packages
deb_installed() {
    [[ "$(dpkg-query -W -f='${Status}' "$1" 2>/dev/null || true)" == "install ok installed" ]]
}

missing=()
if command -v dpkg-query >/dev/null 2>&1; then
    for p in $DEB_PKGS; do deb_installed "$p" || missing+=("$p"); done
    # venv + ensurepip: built into a self-compiled CPython (pyenv), but Debian's
    # /usr/bin/python3 needs python3-venv (which pulls python3.X-venv).
    if ! "$PY" -c 'import venv, ensurepip' >/dev/null 2>&1; then
        pyver="$("$PY" -c 'import sys; print("%d.%d" % sys.version_info[:2])')"
        missing+=("python${pyver}-venv")
    fi
fi
if ((${#missing[@]})); then
    SUDO=()
    if [[ "$(id -u)" != 0 ]]; then
        command -v sudo >/dev/null 2>&1 || die "need root (or sudo) to install: ${missing[*]}"
        SUDO=(sudo -n)
    fi
    aptlog="$(mktemp -t strokerd-apt.XXXXXX.log)"
    export DEBIAN_FRONTEND=noninteractive
    if ! { "${SUDO[@]}" apt-get update -q &&
           "${SUDO[@]}" apt-get install -y -q --no-install-recommends "${missing[@]}"; } \
           >"$aptlog" 2>&1; then
        cat "$aptlog" >&2
        die "apt-get install failed for: ${missing[*]}"
    fi
    rm -f "$aptlog"
fi

# --------------------------------------------------------------------------- venv
VPY="$VENV/bin/python"
STAMP="$VENV/.strokerd-requirements.sha256"
want="$( { sha256sum "$REQ" | cut -d' ' -f1; "$PY" -c 'import sys; print(sys.version)'; } | sha256sum | cut -d' ' -f1)"

if [[ -x "$VPY" && -f "$STAMP" && "$(cat "$STAMP")" == "$want" ]] && "$VPY" -c '' >/dev/null 2>&1; then
    echo "$VPY"
    exit 0
fi

piplog="$(mktemp -t strokerd-pip.XXXXXX.log)"
trap 'rm -f "$piplog"' EXIT
run() {
    if ! "$@" >>"$piplog" 2>&1; then
        cat "$piplog" >&2
        die "failed: $*"
    fi
}
# A venv from another interpreter (or a broken one) is rebuilt from scratch.
if [[ -e "$VENV" ]] && ! "$VPY" -c '' >/dev/null 2>&1; then
    rm -rf "$VENV"
fi
if [[ ! -x "$VPY" ]]; then
    run "$PY" -m venv "$VENV"
fi
rm -f "$STAMP"
export PIP_DISABLE_PIP_VERSION_CHECK=1 PIP_NO_INPUT=1
run "$VPY" -m pip install -q --no-input -r "$REQ"
# Import check: catches a missing shared library right here, not in a test.
run "$VPY" -c "import $IMPORTS"
echo "$want" >"$STAMP"
echo "$VPY"
