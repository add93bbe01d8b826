#!/usr/bin/python3
"""A stand-in for the HSR-B's controllers, for the ros1 backend's test (rospy, Debian's ROS 1).

Usage:  fake_hsr.py REPORT.json

Subscribes to the whole-body command stream and checks every message:
  /hsrb/arm_trajectory_controller/command   joint names arm_lift, arm_flex, arm_roll, wrist_flex,
                                            wrist_roll (in that order), one point, positions within
                                            the HSR-B's joint limits, |velocity| within its limits
  /hsrb/omni_base_controller/command        odom_x, odom_y, odom_t, the same checks
  both: header stamp zero ("start now"), 0 < time_from_start <= 0.5 s, finite values.
Publishes back, at 100 Hz: /hsrb/joint_states (arm and head joints at the last commanded
point, as the HSR's position controllers track it), /hsrb/odom (the base at its last point) and
/hsrb/wrist_wrench/raw (a constant 3 N push along the sensor's z).
SIGUSR1 stops the joint states (the link to the robot lost); SIGUSR2 resumes them.
Every 0.2 s and at exit it writes REPORT.json: per topic the message count, the receive
intervals (median, p95, max, SD in ms), the violations found (first 20), the last point.
"""

import json
import math
import os
import signal
import statistics
import sys
import threading
import time

import rospy
from geometry_msgs.msg import WrenchStamped
from nav_msgs.msg import Odometry
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory

ARM = ["arm_lift_joint", "arm_flex_joint", "arm_roll_joint", "wrist_flex_joint", "wrist_roll_joint"]
BASE = ["odom_x", "odom_y", "odom_t"]
# hsrb_description URDF limits (facts.md): position (lower, upper), max |velocity|.
LIMITS = {
    "arm_lift_joint": ((0.0, 0.69), 0.2),
    "arm_flex_joint": ((-2.62, 0.0), 1.2),
    "arm_roll_joint": ((-2.09, 3.84), 2.0),
    "wrist_flex_joint": ((-1.92, 1.22), 1.5),
    "wrist_roll_joint": ((-1.92, 3.67), 1.5),
    "odom_x": ((-math.inf, math.inf), 0.2),
    "odom_y": ((-math.inf, math.inf), 0.2),
    "odom_t": ((-math.inf, math.inf), 1.0),
}

lock = threading.Lock()
stats = {"arm": {"t": [], "violations": [], "last": None}, "base": {"t": [], "violations": [], "last": None}}
state = {n: 0.0 for n in ARM + BASE}
state.update({"arm_lift_joint": 0.25, "arm_flex_joint": -0.6, "wrist_flex_joint": -0.97})
silent = threading.Event()


def check(kind, names, msg):
    bad = []
    if list(msg.joint_names) != names:
        bad.append(f"joint names {list(msg.joint_names)}")
    if msg.header.stamp.to_sec() != 0.0:
        bad.append(f"header stamp {msg.header.stamp.to_sec()} (expected 0 = now)")
    if len(msg.points) != 1:
        bad.append(f"{len(msg.points)} points (expected 1)")
        return bad
    p = msg.points[0]
    tfs = p.time_from_start.to_sec()
    if not (0.0 < tfs <= 0.5):
        bad.append(f"time_from_start {tfs}")
    if len(p.positions) != len(names) or len(p.velocities) != len(names):
        bad.append(f"{len(p.positions)} positions / {len(p.velocities)} velocities for {len(names)} joints")
        return bad
    for n, q, v in zip(names, p.positions, p.velocities):
        (lo, hi), vmax = LIMITS[n]
        if not (math.isfinite(q) and math.isfinite(v)):
            bad.append(f"{n}: non-finite {q} / {v}")
        elif not (lo <= q <= hi):
            bad.append(f"{n}: position {q} outside [{lo}, {hi}]")
        elif abs(v) > vmax + 1e-9:
            bad.append(f"{n}: |velocity| {abs(v)} > {vmax}")
    return bad


def on_command(kind, names):
    def cb(msg):
        now = time.monotonic()
        bad = check(kind, names, msg)
        with lock:
            s = stats[kind]
            s["t"].append(now)
            if bad and len(s["violations"]) < 20:
                s["violations"].append({"seq": msg.header.seq, "problems": bad})
            if not bad:
                s["last"] = list(msg.points[0].positions)
                for n, q in zip(names, msg.points[0].positions):
                    state[n] = q
    return cb


def summary(ts):
    iv = [1000.0 * (b - a) for a, b in zip(ts, ts[1:])]
    if not iv:
        return {"count": len(ts)}
    iv_sorted = sorted(iv)
    return {
        "count": len(ts),
        "rate_hz": (len(ts) - 1) / (ts[-1] - ts[0]) if ts[-1] > ts[0] else 0.0,
        "interval_ms": {
            "median": statistics.median(iv),
            "p95": iv_sorted[min(len(iv) - 1, int(0.95 * len(iv)))],
            "max": iv_sorted[-1],
            "sd": statistics.pstdev(iv),
        },
    }


def write_report(path):
    with lock:
        out = {k: dict(summary(v["t"]), violations=v["violations"], last=v["last"]) for k, v in stats.items()}
    out["silent"] = silent.is_set()
    tmp = path + ".tmp"
    with open(tmp, "w") as f:
        json.dump(out, f)
    os.replace(tmp, path)


def main():
    report = sys.argv[1]
    rospy.init_node("fake_hsr", disable_signals=True)
    signal.signal(signal.SIGUSR1, lambda *_: silent.set())
    signal.signal(signal.SIGUSR2, lambda *_: silent.clear())
    stop = threading.Event()
    signal.signal(signal.SIGTERM, lambda *_: stop.set())
    signal.signal(signal.SIGINT, lambda *_: stop.set())
    rospy.Subscriber("/hsrb/arm_trajectory_controller/command", JointTrajectory, on_command("arm", ARM), queue_size=100)
    rospy.Subscriber("/hsrb/omni_base_controller/command", JointTrajectory, on_command("base", BASE), queue_size=100)
    js = rospy.Publisher("/hsrb/joint_states", JointState, queue_size=10)
    odom = rospy.Publisher("/hsrb/odom", Odometry, queue_size=10)
    wrench = rospy.Publisher("/hsrb/wrist_wrench/raw", WrenchStamped, queue_size=10)
    next_report = 0.0
    while not stop.is_set() and not rospy.is_shutdown():
        with lock:
            s = dict(state)
        now = rospy.Time.now()
        if not silent.is_set():
            m = JointState()
            m.header.stamp = now
            m.name = ARM + ["head_pan_joint", "head_tilt_joint"]
            m.position = [s[n] for n in ARM] + [0.0, -0.35]
            js.publish(m)
        o = Odometry()
        o.header.stamp = now
        o.pose.pose.position.x, o.pose.pose.position.y = s["odom_x"], s["odom_y"]
        o.pose.pose.orientation.z, o.pose.pose.orientation.w = math.sin(s["odom_t"] / 2), math.cos(s["odom_t"] / 2)
        odom.publish(o)
        w = WrenchStamped()
        w.header.stamp = now
        w.wrench.force.z = 3.0
        wrench.publish(w)
        if time.monotonic() >= next_report:
            write_report(report)
            next_report = time.monotonic() + 0.2
        time.sleep(0.01)
    write_report(report)


if __name__ == "__main__":
    main()
