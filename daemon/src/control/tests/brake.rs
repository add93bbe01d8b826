//! What "the stream brakes at once" means, checked on the commands themselves.
//!
//! From the command before the first braking cycle, (x₀, v₀, a₀) per joint, the stop is the
//! time-optimal jerk-limited one ([`fallback_stop`], which ruckig's velocity-mode stop also is):
//! 1. every command from the first on is that stop's next sample from the command before it
//!    (within 1e-6 in position, velocity and acceleration): the first already brakes as hard as
//!    the jerk limit lets the acceleration turn, and the stop never eases until it must;
//! 2. no joint's speed ever exceeds |v₀| + max(a₀·sign v₀, 0)²/(2j), the unavoidable excursion
//!    of a joint still speeding up at the trip, and once its acceleration no longer speeds it
//!    up its speed never increases (a joint braking harder than it needs may swing back past
//!    zero, by at most a₀²/(2j), and return);
//! 3. the stream reaches rest (velocity and acceleration 0, to 1e-9) within the longest stop the
//!    limits allow, and the position does not change after that.

use super::rig::{DT, Rig};
use crate::motion::{JointLimits, MotionState, fallback_stop};
use crate::robot::{DOF, JointCommand};
use rt_core::Real;

fn state_of(c: &JointCommand) -> MotionState {
    MotionState { position: c.position, velocity: c.velocity, acceleration: c.acceleration }
}

/// Velocity and acceleration zero (to 1e-9: ruckig's finished profile may leave round-off).
fn at_rest(c: &JointCommand) -> bool {
    c.velocity.iter().chain(&c.acceleration).all(|x| x.abs() <= 1e-9)
}

/// Cycles the slowest time-optimal stop from within the limits takes (v/a + 3a/j, rounded up).
pub fn longest_stop_cycles(l: &JointLimits) -> usize {
    (0..DOF)
        .map(|k| {
            ((l.velocity[k] / l.acceleration[k] + 3.0 * l.acceleration[k] / l.jerk[k]) / DT).ceil() as usize
        })
        .max()
        .unwrap()
        + 2
}

/// Checks 1–3 on `rig`'s commands from index `first` (the first cycle that must brake) and
/// returns the index of the first command at rest. Panics naming the joint and cycle.
pub fn assert_stops_from(rig: &Rig, first: usize) -> usize {
    let rest = assert_brakes_to_rest(rig, first);
    let cmds = &rig.commands;
    let q = cmds[rest].position;
    for (i, c) in cmds.iter().enumerate().skip(rest) {
        let moved = c.position.iter().zip(q).map(|(a, b)| (a - b).abs()).fold(0.0, Real::max);
        assert!(moved <= 1e-12 && at_rest(c), "cycle {i}: moved {moved} after rest: {c:?}");
    }
    rest
}

/// Checks 1–2 and that rest is reached (3 without the hold after it: a release may follow);
/// returns the index of the first command at rest.
pub fn assert_brakes_to_rest(rig: &Rig, first: usize) -> usize {
    let l = &rig.limits;
    let cmds = &rig.commands;
    assert!(first >= 1 && first < cmds.len(), "no command before the stop");
    let start = &cmds[first - 1];
    let bound = longest_stop_cycles(l);
    let rest = (first..cmds.len())
        .find(|&i| at_rest(&cmds[i]))
        .unwrap_or_else(|| panic!("not at rest within {} cycles of cycle {first}", cmds.len() - first));
    assert!(rest - first <= bound, "the stop took {} cycles, the limits allow {bound}", rest - first);
    for i in first..=rest {
        let want = fallback_stop::step(&state_of(&cmds[i - 1]), l, DT);
        let got = state_of(&cmds[i]);
        for k in 0..DOF {
            assert!(
                fallback_stop::joint_deviation(&got, &want, k) <= 1e-6,
                "cycle {i} (stop cycle {}) joint {k}: commanded {got:?}, the time-optimal stop {want:?}",
                i - first
            );
        }
    }
    for k in 0..DOF {
        let (v0, a0, j) = (start.velocity[k], start.acceleration[k], l.jerk[k]);
        let sign = if v0 != 0.0 { v0.signum() } else { -a0.signum() };
        let speeding = (a0 * sign).max(0.0);
        let envelope = v0.abs() + speeding * speeding / (2.0 * j);
        let swing = if a0 * sign < 0.0 { a0 * a0 / (2.0 * j) } else { 0.0 };
        let mut turned = a0 * sign <= 0.0;
        for i in first..=rest {
            let (p, c) = (&cmds[i - 1], &cmds[i]);
            let (v, pv) = (c.velocity[k], p.velocity[k]);
            if v * sign >= 0.0 {
                assert!(
                    v.abs() <= envelope + 1e-9,
                    "cycle {i} joint {k}: speed {v} above {envelope} (v0 {v0}, a0 {a0})"
                );
                if turned && pv * sign >= 0.0 {
                    assert!(v.abs() <= pv.abs() + 1e-9, "cycle {i} joint {k}: speed grew {pv} → {v}");
                }
            } else {
                assert!(v.abs() <= swing + 1e-9, "cycle {i} joint {k}: reversed to {v} (v0 {v0}, a0 {a0})");
            }
            turned |= c.acceleration[k] * sign <= 0.0;
        }
    }
    rest
}
