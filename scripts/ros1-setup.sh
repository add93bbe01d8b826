#!/usr/bin/env bash
# Debian's ROS 1 (Noetic-era ros_comm 1.15 from bookworm) for the ros1 backend's tests: a real
# rosmaster and rospy for the stand-in HSR controller node (tests/ros1/fake_hsr.py). Idempotent:
# a second run only checks that the packages are installed. Quiet on success.
#
# Nothing of ROS is needed to build strokerd: its ROS 1 client is pure Rust (daemon/src/ros1/).
set -euo pipefail

PKGS="python3-rosmaster python3-rospy python3-rostopic python3-roslaunch rosout python3-rosnode
python3-rosmsg ros-std-msgs ros-geometry-msgs ros-sensor-msgs ros-trajectory-msgs ros-nav-msgs
python3-std-msgs python3-geometry-msgs python3-sensor-msgs python3-trajectory-msgs python3-nav-msgs"

die() { echo "ros1-setup.sh: $*" >&2; exit 1; }
missing=()
for p in $PKGS; do
    [[ "$(dpkg-query -W -f='${Status}' "$p" 2>/dev/null || true)" == "install ok installed" ]] || missing+=("$p")
done
if ((${#missing[@]})); then
    SUDO=()
    if [[ "$(id -u)" != 0 ]]; then
        command -v sudo >/dev/null 2>&1 || die "need root (or sudo) to install: ${missing[*]}"
        SUDO=(sudo -n)
    fi
    log="$(mktemp -t strokerd-ros1-apt.XXXXXX.log)"
    export DEBIAN_FRONTEND=noninteractive
    if ! { "${SUDO[@]}" apt-get update -q &&
           "${SUDO[@]}" apt-get install -y -q --no-install-recommends "${missing[@]}"; } >"$log" 2>&1; then
        cat "$log" >&2
        die "apt-get install failed for: ${missing[*]}"
    fi
    rm -f "$log"
fi
# Debian's rospy must run under Debian's python3 (another python3 may come first on PATH).
/usr/bin/python3 -c 'import rospy, rosgraph, trajectory_msgs.msg, sensor_msgs.msg, geometry_msgs.msg, nav_msgs.msg' \
    || die "rospy or the message packages do not import under /usr/bin/python3"
command -v roscore >/dev/null || [[ -x /usr/bin/roscore ]] || die "roscore not installed"
echo "ros1 ok: $(/usr/bin/python3 -c 'import rospy, os; print(os.path.dirname(rospy.__file__))')"
