#!/usr/bin/env bash
# Test-setup workaround for building strokerd --features realsense on a machine without
# librealsense2 (Debian 12 does not package it): the pyrealsense2 wheel contains the SDK
# statically and its extension module exports librealsense's C API, so it is linked in place of
# librealsense2.so. On the robot none of this is used: the feature links the system
# librealsense2 found by pkg-config, as realsense-sys does by default.
#
#   scripts/realsense-wheel.sh      -> prints the environment to build and run with, as
#                                      `export NAME=value` lines (eval them)
#
# What it sets up in <repo>/target/rs-wheel: librealsense2.so and the module's SONAME as
# symlinks to the wheel's module, and a realsense2.pc naming them. The module also has undefined
# Python symbols (it is never initialised as a Python module here), so the consumer links
# libpython with --no-as-needed (STROKERD_REALSENSE_LINK_ARGS, read by daemon/build.rs) and
# finds both at run time through an rpath (STROKERD_REALSENSE_RPATH).
set -euo pipefail
SCRIPT_DIR="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
REPO="$(cd "$SCRIPT_DIR/.." && pwd)"
die() { echo "realsense-wheel.sh: $*" >&2; exit 1; }

VPY="$("$SCRIPT_DIR/pyenv.sh" | tail -n 1)"
read -r MOD PYLIBDIR PYLIB VERSION < <("$VPY" - <<'PY'
import os, sysconfig, pyrealsense2 as rs
d = os.path.dirname(rs.__file__)
mods = [f for f in os.listdir(d) if f.startswith("pyrealsense2.") and f.endswith(".so")]
lib = sysconfig.get_config_var("LDLIBRARY") or ""
print(os.path.join(d, mods[0]) if mods else "-", sysconfig.get_config_var("LIBDIR"), lib, rs.__version__)
PY
)
[[ -f "$MOD" ]] || die "no pyrealsense2 extension module found (venv: $VPY)"
[[ "$PYLIB" == libpython*.so ]] || die "this Python has no shared libpython ($PYLIB): the wheel's module needs one"
command -v pkg-config >/dev/null || die "pkg-config is not installed"
SONAME="$(readelf -d "$MOD" | sed -n 's/.*(SONAME).*\[\(.*\)\]/\1/p')"
[[ -n "$SONAME" ]] || die "cannot read the SONAME of $MOD"

OUT="$REPO/target/rs-wheel"
mkdir -p "$OUT"
ln -sf "$MOD" "$OUT/librealsense2.so"
ln -sf "$MOD" "$OUT/$SONAME"
cat >"$OUT/realsense2.pc" <<PC
prefix=$OUT
libdir=$OUT
Name: realsense2
Description: librealsense2 from the pyrealsense2 $VERSION wheel (strokerd test setup)
Version: $VERSION
Libs: -L$OUT -lrealsense2
Cflags:
PC
PYNAME="${PYLIB#lib}"; PYNAME="${PYNAME%.so}"
echo "export PKG_CONFIG_PATH=$OUT"
echo "export STROKERD_REALSENSE_LINK_ARGS='-L$PYLIBDIR -Wl,--no-as-needed,-l$PYNAME,--as-needed'"
echo "export STROKERD_REALSENSE_RPATH=$OUT:$PYLIBDIR"
