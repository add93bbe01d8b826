//! The whole-body IK allocates nothing: 100 solves along a stroke-like line of targets,
//! warm-started from the previous solution as the control loop will do, counted on this thread.

use rt_core::hsr_kinematics::HsrJoints;
use rt_core::whole_body_ik::{IkConfig, ball_pose, solve};
use rt_core::{Point, Vector};

#[global_allocator]
static GLOBAL: alloc_counter::Counting = alloc_counter::Counting;

#[test]
fn a_hundred_solves_allocate_nothing() {
    let cfg = IkConfig::default();
    let mut q = HsrJoints { arm_lift: 0.3, arm_flex: -1.2, wrist_flex: -0.4, ..Default::default() };
    let (p0, a) = ball_pose(&q, &cfg.ball_in_hand);
    let _ = solve(&cfg, &q, &p0, &a).unwrap(); // warm-up
    let ((), n) = alloc_counter::count_in(|| {
        for k in 0..100 {
            let target = p0 + Vector::new(0.0, 0.0, -0.002 * k as f64);
            q = solve(&cfg, &q, &Point::from(target.coords), &a).unwrap().joints;
        }
    });
    assert_eq!(n, 0);
    let (p, _) = ball_pose(&q, &cfg.ball_in_hand);
    assert!((p - (p0 + Vector::new(0.0, 0.0, -0.198))).norm() < 5e-4, "followed the line to its end");
}

/// The control loop's per-cycle pair — the tracking IK with its posture pull and the
/// resolved-rate law — allocates nothing either, over a 2 s stroke at 100 Hz.
#[test]
fn tracking_ik_and_the_rate_law_allocate_nothing() {
    use rt_core::resolved_rate::{RateGains, joint_velocities, scale_into};
    use rt_core::whole_body_ik::{Posture, solve_tracking};
    let cfg = IkConfig::default();
    let start = HsrJoints { arm_lift: 0.3, arm_flex: -1.2, wrist_flex: -0.4, ..Default::default() };
    let (p0, a) = ball_pose(&start, &cfg.ball_in_hand);
    let posture = Posture { nominal: start, gain: 0.05 };
    let gains = RateGains { error: 0.5, posture: 0.3, axis_weight: 0.1 };
    let v = Vector::new(0.0, 0.0, -0.05);
    let (mut q_ik, mut q) = (start, start);
    let _ = solve_tracking(&cfg, &q_ik, &p0, &a, &posture).unwrap(); // warm-up
    let ((), n) = alloc_counter::count_in(|| {
        for k in 0..200 {
            let target = p0 + v * (k as f64 * 0.01);
            q_ik = solve_tracking(&cfg, &q_ik, &target, &a, &posture).unwrap().joints;
            let mut qdot = joint_velocities(&cfg, &q, &target, &a, &v, &q_ik, &gains).unwrap();
            scale_into(&mut qdot, &[0.1, 0.1, 0.3, 0.1, 0.3, 0.5, 0.5, 0.5]);
            let mut w = q.whole_body();
            for (x, d) in w.iter_mut().zip(qdot) {
                *x += d * 0.01;
            }
            q = q.with_whole_body(&w);
        }
    });
    assert_eq!(n, 0);
    let end = p0 + v * 1.99;
    assert!((ball_pose(&q_ik, &cfg.ball_in_hand).0 - end).norm() < 5e-4, "IK followed the line");
    assert!((ball_pose(&q, &cfg.ball_in_hand).0 - end).norm() < 0.01, "the rate law kept up");
}
