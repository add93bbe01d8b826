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
