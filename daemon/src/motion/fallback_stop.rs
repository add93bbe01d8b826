//! The stop that needs no ruckig: each joint's time-optimal jerk-limited deceleration to rest,
//! in closed form, for when the jerk limiter's own stop fails (a ruckig error, a rejected state).
//!
//! Per joint, from speed v and acceleration a (within the limits): jerk toward braking until
//! the deceleration reaches its peak a_p, hold it, jerk back so that velocity and acceleration
//! reach zero together. In the frame where the speed left after easing off at once,
//! v + a·|a|/(2j), is ≥ 0 (mirrored otherwise): jerk −j from a to −a_p, hold −a_p, jerk +j to 0,
//! with v + a²/(2j) − a_p²/j − a_p·t_hold = 0, so a_p = √(j·v + a²/2) without a hold and
//! a_max (with t_hold ≥ 0) when that is more. Every segment has |jerk| ≤ j, the acceleration
//! moves monotonically between a, −a_p and 0 (so stays within a_max), and the speed peaks at the
//! unavoidable |v| + a²/(2j) of a joint still speeding up. The joints are not synchronised
//! (each brakes as fast as it can, as ruckig's velocity-mode stop does).
//!
//! [`step`] advances one control cycle exactly along that profile (position, velocity and
//! acceleration integrated in closed form over each constant-jerk piece), so re-planning every
//! cycle from its own output follows the same profile; a profile that ends within the cycle
//! ends there, at rest. Only arithmetic on fixed-size arrays: no allocation, no failure.

use super::jerk_limiter::MotionState;
use super::limits::JointLimits;

/// One joint's state (m or rad, per s, per s²).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
struct Joint {
    x: f64,
    v: f64,
    a: f64,
}

/// `s` after `t` seconds at constant jerk `jerk`.
fn advance(s: Joint, jerk: f64, t: f64) -> Joint {
    Joint {
        x: s.x + s.v * t + s.a * t * t / 2.0 + jerk * t * t * t / 6.0,
        v: s.v + s.a * t + jerk * t * t / 2.0,
        a: s.a + jerk * t,
    }
}

/// The profile's three pieces (duration s, jerk), in the joint's own frame.
fn profile(v: f64, a: f64, a_max: f64, j: f64) -> [(f64, f64); 3] {
    // The frame in which braking means negative acceleration.
    let after_ease = v + a * a.abs() / (2.0 * j);
    let sign = if after_ease >= 0.0 { 1.0 } else { -1.0 };
    let (v, a) = (v * sign, a * sign);
    let peak = (j * v + a * a / 2.0).max(0.0).sqrt();
    let a_p = peak.min(a_max);
    let t1 = ((a + a_p) / j).max(0.0);
    let t2 = if peak > a_max { ((v + a * a / (2.0 * j) - a_max * a_max / j) / a_max).max(0.0) } else { 0.0 };
    let t3 = a_p / j;
    [(t1, -j * sign), (t2, 0.0), (t3, j * sign)]
}

/// One joint `dt` seconds along its stop; exactly at rest once the profile has ended.
fn step_joint(s: Joint, a_max: f64, j: f64, dt: f64) -> Joint {
    let pieces = profile(s.v, s.a, a_max, j);
    let total: f64 = pieces.iter().map(|p| p.0).sum();
    let mut left = dt;
    let mut s = s;
    for (t, jerk) in pieces {
        let piece = t.min(left);
        s = advance(s, jerk, piece);
        left -= piece;
        if left <= 0.0 && total > dt {
            return s;
        }
    }
    // The profile ended within the cycle: at rest where it ended.
    Joint { x: s.x, v: 0.0, a: 0.0 }
}

/// Largest difference of joint `k`'s position, velocity and acceleration between two states:
/// how far a recorded stop is from this stop's sample (the tests compare command streams so).
pub fn joint_deviation(a: &MotionState, b: &MotionState, k: usize) -> f64 {
    let d =
        [a.position[k] - b.position[k], a.velocity[k] - b.velocity[k], a.acceleration[k] - b.acceleration[k]];
    d.iter().fold(0.0, |m: f64, x| m.max(x.abs()))
}

/// The stream's next sample, one cycle `dt` (s) along every joint's jerk-limited stop from
/// `state` under `limits`. A joint at rest stays exactly where it is. A non-finite velocity or
/// acceleration is taken as zero (nothing better is known), and an acceleration beyond its limit
/// as at the limit: the output is always finite where the position is, and within the limits.
pub fn step(state: &MotionState, limits: &JointLimits, dt: f64) -> MotionState {
    let mut out = *state;
    for k in 0..state.position.len() {
        let (a_max, j) = (limits.acceleration[k], limits.jerk[k]);
        let finite_or_zero = |x: f64| if x.is_finite() { x } else { 0.0 };
        let s = Joint {
            x: state.position[k],
            v: finite_or_zero(state.velocity[k]),
            a: finite_or_zero(state.acceleration[k]).clamp(-a_max, a_max),
        };
        let n = if s.v == 0.0 && s.a == 0.0 {
            Joint { x: s.x, ..Joint::default() }
        } else {
            step_joint(s, a_max, j, dt)
        };
        (out.position[k], out.velocity[k], out.acceleration[k]) = (n.x, n.v, n.a);
    }
    out
}

/// Whether every joint of `state` is exactly at rest (what [`step`] ends in).
pub fn at_rest(state: &MotionState) -> bool {
    state.velocity.iter().chain(&state.acceleration).all(|x| *x == 0.0)
}

#[cfg(test)]
mod tests;
