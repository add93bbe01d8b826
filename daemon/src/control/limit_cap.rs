//! The speed cap before each joint's limit, and the latch that keeps a joint braking once its
//! stop no longer fits anywhere short of the limit.
//!
//! Without the latch the cap chattered at the boundary: the cycle the stop stopped fitting,
//! the cap went to zero and ruckig began to brake; one cycle of jerk later the acceleration
//! toward the limit was a little smaller, the same test said "fits" again, the cap came back
//! and ruckig accelerated toward the limit once more. Two such cycles at 0.6 rad/s² let
//! wrist_flex run 1.3 mrad past its lower limit (paper mode, pitch/higher seed 15839, a43d158:
//! joint_limit trip; the test below replays that state: 2.3 mrad past unlatched, 0.75 mrad
//! short of the margin line latched). Latched, the joint brakes without a break until it no
//! longer moves that way. Fixed-size state, no allocation.

use rt_core::Real;
use rt_core::hsr_kinematics::WHOLE_BODY_LIMITS;

use super::braking::{braking_speed, stop_distance};
use super::controller::LIMIT_MARGIN;
use crate::motion::{JointLimits, MotionState};

/// Room (m or rad) joint `k` at `position` has before its limit (less [`LIMIT_MARGIN`]) in the
/// direction of `dir` (> 0: toward the upper limit).
fn room(k: usize, position: Real, dir: Real) -> Real {
    let (_, lo, hi, _) = WHOLE_BODY_LIMITS[k];
    if dir > 0.0 { hi - LIMIT_MARGIN - position } else { position - lo - LIMIT_MARGIN }
}

/// Whether joint `k`'s time-optimal stop from its state in `cur` (speed, acceleration, plus one
/// more cycle `dt` at them) still ends inside the room ahead of it; true when it is still.
pub fn stop_fits(k: usize, cur: &MotionState, a: Real, j: Real, dt: Real) -> bool {
    let (v0, a0) = (cur.velocity[k], cur.acceleration[k]);
    if v0 == 0.0 {
        return true;
    }
    let (speed, acc) = (v0.abs(), a0 * v0.signum());
    let cycle = speed * dt + acc.max(0.0) * dt * dt / 2.0;
    stop_distance(speed + acc.max(0.0) * dt, acc, a, j) + cycle < room(k, cur.position[k], v0)
}

/// Per joint, the direction (−1, +1) it is latched braking in, 0 when free.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct LimitBrake {
    dir: [i8; 8],
}

impl LimitBrake {
    /// Latches every joint whose stop no longer fits ([`stop_fits`]) in the direction it moves;
    /// releases a latch once its joint no longer moves that way. Called once per cycle with the
    /// stream's present state, before any cap is asked for.
    pub fn update(&mut self, cur: &MotionState, limits: &JointLimits, dt: Real) {
        for k in 0..8 {
            let v0 = cur.velocity[k];
            if self.dir[k] != 0 && v0 * Real::from(self.dir[k]) <= 0.0 {
                self.dir[k] = 0;
            }
            if self.dir[k] == 0 && !stop_fits(k, cur, limits.acceleration[k], limits.jerk[k], dt) {
                self.dir[k] = if v0 > 0.0 { 1 } else { -1 };
            }
        }
    }

    /// Whether joint `k` is latched braking in the direction of `vk`.
    pub fn holds(&self, k: usize, vk: Real) -> bool {
        self.dir[k] != 0 && vk * Real::from(self.dir[k]) > 0.0
    }
}

/// The largest |velocity| joint `k` may be commanded in the direction of `vk` from `cur`: what
/// can still brake before its limit less [`LIMIT_MARGIN`] ([`braking_speed`]), and zero while
/// it is latched braking that way. `brake` must have been updated from `cur`
/// ([`LimitBrake::update`]): that is where a stop that no longer fits is found.
pub fn limit_cap(k: usize, cur: &MotionState, vk: Real, limits: &JointLimits, brake: &LimitBrake) -> Real {
    if brake.holds(k, vk) {
        return 0.0;
    }
    0.9 * braking_speed(limits.acceleration[k], limits.jerk[k], room(k, cur.position[k], vk))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::motion::JerkLimiter;

    /// wrist_flex streamed toward its lower limit at the rate law's request, each cycle capped:
    /// the lowest commanded position, from the state of the seed-15839 trip (−1.727 rad,
    /// −0.175 rad/s, still speeding up at 0.6 rad/s²). Unlatched, the brake forgets every cycle:
    /// that cycle's stop test alone, as the cap was before the latch.
    fn lowest_position(latch: bool) -> Real {
        let limits = JointLimits::default();
        let dt = 0.01;
        let mut lim = JerkLimiter::new(&limits, dt).unwrap();
        let mut s = MotionState::default();
        (s.position[6], s.velocity[6], s.acceleration[6]) = (-1.72703, -0.1751, -0.6);
        lim.reset(&s).unwrap();
        let mut brake = LimitBrake::default();
        let mut lowest = Real::INFINITY;
        for _ in 0..300 {
            let cur = lim.state();
            if !latch {
                brake = LimitBrake::default();
            }
            brake.update(&cur, &limits, dt);
            let mut v = [0.0; 8];
            v[6] = (-0.36f64).max(-limit_cap(6, &cur, -0.36, &limits, &brake));
            lowest = lowest.min(lim.step_velocity(&v).unwrap().state.position[6]);
        }
        lowest
    }

    #[test]
    fn a_joint_latched_braking_stops_short_of_its_limit() {
        let lo = WHOLE_BODY_LIMITS[6].1;
        let (free, latched) = (lowest_position(false), lowest_position(true));
        println!("lowest wrist_flex command: unlatched {free:.5}, latched {latched:.5} (limit {lo})");
        assert!(free < lo, "the unlatched cap chatters past the limit: {free} vs {lo}");
        assert!(latched > lo && latched < lo + LIMIT_MARGIN + 0.01, "latched: {latched} vs {lo}");
    }

    #[test]
    fn the_latch_holds_only_the_way_the_joint_was_moving_and_ends_when_it_stops() {
        let mut b = LimitBrake::default();
        let limits = JointLimits { acceleration: [0.6; 8], jerk: [2.4; 8], ..JointLimits::default() };
        let mut s = MotionState::default();
        (s.position[6], s.velocity[6], s.acceleration[6]) = (-1.85, -0.3, -0.6);
        b.update(&s, &limits, 0.01);
        assert!(b.holds(6, -0.1) && !b.holds(6, 0.1) && !b.holds(5, -0.1));
        // Braking has made the stop fit again: still latched while it moves down.
        s.acceleration[6] = 0.6;
        s.velocity[6] = -0.05;
        b.update(&s, &limits, 0.01);
        assert!(b.holds(6, -0.1));
        s.velocity[6] = 0.0;
        b.update(&s, &limits, 0.01);
        assert!(!b.holds(6, -0.1), "released once it no longer moves down");
    }
}
