//! The closed-form stop against its limits, against ruckig's own stop, and on bad input.

use super::*;
use crate::control::braking::stop_distance;
use crate::motion::JerkLimiter;

const DT: f64 = 0.01;

/// Streams the fallback from `s` until at rest (at most `max` cycles): the samples, `s` first.
fn run(s: &MotionState, l: &JointLimits, max: usize) -> Vec<MotionState> {
    let mut out = vec![*s];
    while !at_rest(out.last().unwrap()) && out.len() <= max {
        let next = step(out.last().unwrap(), l, DT);
        out.push(next);
    }
    out
}

/// States of joint `k` within its limits that a jerk-limited stream can be in: every
/// velocity/acceleration pair on a grid whose unavoidable peak speed |v| + a²/(2j) (speeding
/// up) stays within the velocity limit.
fn states(l: &JointLimits, k: usize) -> Vec<(f64, f64)> {
    let (vm, am, j) = (l.velocity[k], l.acceleration[k], l.jerk[k]);
    let mut out = Vec::new();
    for iv in -8..=8 {
        for ia in -8..=8 {
            let (v, a) = (vm * f64::from(iv) / 8.0, am * f64::from(ia) / 8.0);
            if v.abs() + if a * v >= 0.0 { a * a / (2.0 * j) } else { 0.0 } <= vm {
                out.push((v, a));
            }
        }
    }
    out
}

#[test]
fn from_every_state_within_the_limits_it_stays_within_them_and_reaches_rest() {
    let l = JointLimits::default();
    let mut cases = 0;
    let mut longest = 0;
    for k in 0..8 {
        let (vm, am, j) = (l.velocity[k], l.acceleration[k], l.jerk[k]);
        // The longest stop: full speed, full acceleration against the stop (vm/am + am/j + 2 am/j).
        let bound = ((vm / am + 3.0 * am / j) / DT).ceil() as usize + 2;
        for (v, a) in states(&l, k) {
            let mut s = MotionState::default();
            (s.position[k], s.velocity[k], s.acceleration[k]) = (0.3, v, a);
            let stream = run(&s, &l, bound);
            let end = stream.last().unwrap();
            assert!(at_rest(end), "joint {k} from v {v} a {a}: not at rest after {bound} cycles");
            longest = longest.max(stream.len() - 1);
            let sign = v.signum();
            let envelope = v.abs() + if a * sign > 0.0 { a * a / (2.0 * j) } else { 0.0 };
            // The deceleration turned: from there the speed only falls (or swings back past
            // zero by what a joint braking harder than it needs cannot avoid, a²/(2j)).
            let mut turned = a * sign <= 0.0;
            for (i, w) in stream.windows(2).enumerate() {
                let (p, c) = (&w[0], &w[1]);
                let jerk = (c.acceleration[k] - p.acceleration[k]) / DT;
                let ctx = || format!("joint {k} from v {v} a {a}, cycle {i}: {c:?}");
                assert!(c.velocity[k].abs() <= vm * (1.0 + 1e-9), "v {}", ctx());
                assert!(c.acceleration[k].abs() <= am * (1.0 + 1e-12), "a {}", ctx());
                assert!(jerk.abs() <= j * (1.0 + 1e-9), "jerk {jerk}: {}", ctx());
                if c.velocity[k] * sign >= 0.0 {
                    assert!(c.velocity[k].abs() <= envelope + 1e-12, "speed above the envelope: {}", ctx());
                    if turned {
                        assert!(c.velocity[k].abs() <= p.velocity[k].abs() + 1e-12, "speed grew: {}", ctx());
                    }
                } else {
                    let noise = c.velocity[k].abs() <= 1e-12;
                    assert!(a * sign < 0.0 || noise, "only a joint braking hard swings back: {}", ctx());
                    assert!(c.velocity[k].abs() <= a * a / (2.0 * j) + 1e-12, "swing {}", ctx());
                }
                turned |= c.acceleration[k] * sign <= 0.0;
                for other in (0..8).filter(|&o| o != k) {
                    assert_eq!(c.position[other], 0.0, "joint {other} moved: {}", ctx());
                }
            }
            // Where it stops: the time-optimal stop's distance (braking.rs, written apart), for
            // every stop that does not swing back.
            if v != 0.0 && (v + a * a.abs() / (2.0 * j)) * sign > 0.0 {
                let d = (end.position[k] - 0.3) * sign;
                let want = stop_distance(v.abs(), a * sign, am, j);
                assert!((d - want).abs() <= 1e-9 + 1e-9 * want, "joint {k} v {v} a {a}: {d} vs {want}");
            }
            cases += 1;
        }
    }
    println!("fallback stop: {cases} states, longest stop {longest} cycles");
    assert!(cases > 8 * 100);
}

#[test]
fn it_stops_where_ruckig_stops() {
    // ruckig's velocity-mode stop is unsynchronised and time-optimal per joint as well: from the
    // same moving state both come to rest at the same place within a cycle of each other.
    let l = JointLimits::default();
    let mut lim = JerkLimiter::new(&l, DT).unwrap();
    let mut s = MotionState::default();
    for k in 0..8 {
        let f = (k as f64 - 3.5) / 4.0;
        s.position[k] = 0.1 * f;
        s.velocity[k] = 0.7 * l.velocity[k] * f.signum() * (0.3 + f.abs());
        s.acceleration[k] = 0.5 * l.acceleration[k] * (1.0 - f);
    }
    lim.reset(&s).unwrap();
    let mut ruckig_cycles = 0;
    let mut r = s;
    while !lim.step_stop().is_ok_and(|rep| rep.status == crate::motion::StepStatus::Finished) {
        r = lim.state();
        ruckig_cycles += 1;
        assert!(ruckig_cycles < 1000);
    }
    let stream = run(&s, &l, 1000);
    let ours = stream.last().unwrap();
    println!("stop: ruckig {ruckig_cycles} cycles, fallback {}", stream.len() - 1);
    assert!((stream.len() as i64 - 1 - ruckig_cycles).abs() <= 1, "{} vs {ruckig_cycles}", stream.len() - 1);
    for k in 0..8 {
        let d = (ours.position[k] - r.position[k]).abs();
        assert!(d <= 1e-6, "joint {k}: fallback stops at {}, ruckig at {}", ours.position[k], r.position[k]);
    }
}

#[test]
fn at_rest_it_holds_and_bad_numbers_do_not_escape() {
    let l = JointLimits::default();
    let s = MotionState { position: [0.1, -0.2, 0.3, 0.4, -0.5, 0.6, -0.7, 0.8], ..MotionState::default() };
    assert_eq!(step(&s, &l, DT), s);
    let mut bad = s;
    bad.velocity[2] = f64::NAN;
    bad.acceleration[3] = f64::INFINITY;
    bad.acceleration[4] = 10.0;
    bad.velocity[4] = 0.1;
    let stream = run(&bad, &l, 1000);
    assert!(at_rest(stream.last().unwrap()));
    for c in &stream[1..] {
        for k in 0..8 {
            assert!(c.position[k].is_finite() && c.velocity[k].is_finite() && c.acceleration[k].is_finite());
            assert!(c.acceleration[k].abs() <= l.acceleration[k]);
        }
    }
    assert_eq!(stream[1].position[2], s.position[2], "a NaN velocity is taken as rest");
}
