//! How close to a joint limit a jerk-limited joint may move: the speed it can still brake
//! from, and the distance the time-optimal stop from its current state covers. Written here:
//! ruckig plans one trajectory, it does not answer "how far would a stop from here go" in
//! closed form, and the control cycle needs the answer for 8 joints every 10 ms without
//! allocating.

use rt_core::Real;

/// The highest speed from which a jerk-limited stop (acceleration ≤ `a`, jerk ≤ `j`, starting at
/// zero acceleration) still ends within `room`: the stop covers v²/(2a) + v·a/(2j), so
/// v = √(a⁴/(4j²) + 2a·room) − a²/(2j). The jerk-free √(2a·room) overshot: the lift ran 0.5 mm
/// past its lower limit on lifting off the lower back (strokerd eval, pitch/lower #2, seed 3),
/// which tripped joint_limit in 5 of 45 strokes. 0 for no room.
pub fn braking_speed(a: Real, j: Real, room: Real) -> Real {
    if room <= 0.0 || a <= 0.0 || j <= 0.0 {
        return 0.0;
    }
    let h = a * a / (2.0 * j);
    ((h * h + 2.0 * a * room).sqrt() - h).max(0.0)
}

/// Position change over `t` at constant jerk `jerk` from speed `v` and acceleration `acc`,
/// with the speed and acceleration at its end.
fn jerk_segment(v: Real, acc: Real, jerk: Real, t: Real) -> (Real, Real, Real) {
    (v * t + acc * t * t / 2.0 + jerk * t * t * t / 6.0, v + acc * t + jerk * t * t / 2.0, acc + jerk * t)
}

/// Distance covered by the time-optimal jerk-limited stop from speed `v` ≥ 0 and acceleration
/// `acc` (positive = speeding up in the direction of motion), with |acceleration| ≤ `a_max`
/// and |jerk| ≤ `j`: jerk −j down to the peak deceleration a_p, hold it, jerk +j back to zero.
/// Without a hold, v = (2a_p² − acc²)/(2j) gives a_p = √(acc²/2 + v·j); with one, a_p = a_max.
/// A joint that is already braking harder than it needs eases off at once. The braking-speed cap assumed zero acceleration at the start; the
/// velocity stream lags its target, and the lift reached its limit still moving at 3 cm/s
/// (joint_limit, 2 of 20 yaw/higher strokes): the current acceleration is part of the stop.
pub fn stop_distance(v: Real, acc: Real, a_max: Real, j: Real) -> Real {
    if v <= 0.0 || a_max <= 0.0 || j <= 0.0 {
        return 0.0;
    }
    let acc = acc.clamp(-a_max, a_max);
    let peak = (acc * acc / 2.0 + v * j).sqrt();
    if -acc > peak {
        // Braking harder than a stop needs: ease off now (jerk +j); the speed reaches zero at
        // v + acc·t + j·t²/2 = 0 (acc² > 2vj here), the furthest point towards the limit.
        let t = (-acc - (acc * acc - 2.0 * v * j).max(0.0).sqrt()) / j;
        return jerk_segment(v, acc, j, t).0;
    }
    let a_p = peak.min(a_max);
    let (d1, v1, _) = jerk_segment(v, acc, -j, (acc + a_p) / j);
    // Speed still to lose before easing off (which removes a_p² / 2j).
    let hold_v = (v1 - a_p * a_p / (2.0 * j)).max(0.0);
    let t2 = hold_v / a_p;
    let (d2, v2, _) = jerk_segment(v1, -a_p, 0.0, t2);
    let (d3, _, _) = jerk_segment(v2, -a_p, j, a_p / j);
    d1 + d2 + d3
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The same stop integrated in 10 µs steps: jerk −j until the deceleration is at a_max or
    /// easing off from here would just end at zero speed, hold, then jerk +j.
    fn simulated(v: Real, acc: Real, a_max: Real, j: Real) -> Real {
        let dt = 1e-5;
        let (mut x, mut vel, mut a) = (0.0, v, acc);
        let mut steps = 0;
        while vel > 0.0 && steps < 10_000_000 {
            // Speed lost easing off from a (< 0) to 0: a² / 2j.
            let ease = a < 0.0 && vel <= a * a / (2.0 * j);
            let jerk = if ease {
                j
            } else if a > -a_max {
                -j
            } else {
                0.0
            };
            a = (a + jerk * dt).clamp(-a_max, a_max);
            vel += a * dt;
            x += vel.max(0.0) * dt;
            steps += 1;
        }
        x
    }

    #[test]
    fn the_stop_distance_matches_an_integrated_stop() {
        // The lift (0.1 m/s², 0.4 m/s³) and arm_flex (0.4 rad/s², 1.6 rad/s³), at speeds that
        // reach the acceleration limit and that do not, speeding up, coasting and braking.
        for (a_max, j) in [(0.1, 0.4), (0.4, 1.6)] {
            for v in [0.002, 0.01, 0.03, 0.1, 0.3] {
                for acc in [0.1 * a_max, 0.5 * a_max, a_max, 0.0, -0.2 * a_max, -a_max] {
                    let (d, s) = (stop_distance(v, acc, a_max, j), simulated(v, acc, a_max, j));
                    assert!((d - s).abs() <= 1e-3 * s + 1e-7, "v {v} acc {acc} a {a_max} j {j}: {d} vs {s}");
                }
            }
        }
    }

    #[test]
    fn speeding_up_lengthens_the_stop_and_braking_hard_bounds_it() {
        let (a_max, j) = (0.1, 0.4);
        let coast = stop_distance(0.03, 0.0, a_max, j);
        assert!(stop_distance(0.03, 0.05, a_max, j) > coast);
        // From zero acceleration the braking-speed cap stops within `room` (exactly where the
        // stop reaches a_max, short of it where it does not).
        for room in [0.001, 0.005, 0.05] {
            let v = braking_speed(a_max, j, room);
            let d = stop_distance(v, 0.0, a_max, j);
            assert!(d <= room * (1.0 + 1e-9) && d > 0.8 * room, "room {room}: {d}");
        }
        // Already braking at a_max from a low speed: it eases off, covering less than v·a/j.
        let d = stop_distance(0.001, -a_max, a_max, j);
        assert!(d < 0.001 * a_max / j && d > 0.0);
        assert_eq!(stop_distance(0.0, 0.05, a_max, j), 0.0);
        assert_eq!(stop_distance(-0.01, 0.0, a_max, j), 0.0);
        assert_eq!(braking_speed(0.1, 0.4, 0.0), 0.0);
        assert_eq!(braking_speed(0.1, 0.4, -0.01), 0.0);
    }
}
