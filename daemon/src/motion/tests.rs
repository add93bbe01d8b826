//! Tests of the jerk limiter against its limits, its stop, and its input validation.

use super::jerk_limiter::error_of;
use super::*;

const DT: f64 = 0.01;
/// Relative slack for floating-point round-off in ruckig's profiles.
const REL_TOL: f64 = 1e-6;
const ABS_TOL: f64 = 1e-9;

fn limiter() -> JerkLimiter {
    match JerkLimiter::new(&JointLimits::default(), DT) {
        Ok(l) => l,
        Err(e) => panic!("default limits rejected: {e}"),
    }
}

fn bound(limit: f64) -> f64 {
    limit * (1.0 + REL_TOL) + ABS_TOL
}

/// Checks one sample against the limits; `prev_a` is the previous sample's acceleration.
fn check_sample(l: &JointLimits, s: &MotionState, prev_a: &[f64; 8], cycle: usize) {
    for j in 0..8 {
        let name = JOINT_NAMES[j];
        assert!(s.velocity[j].abs() <= bound(l.velocity[j]), "cycle {cycle} {name}: v = {}", s.velocity[j]);
        assert!(
            s.acceleration[j].abs() <= bound(l.acceleration[j]),
            "cycle {cycle} {name}: a = {}",
            s.acceleration[j]
        );
        let jerk = (s.acceleration[j] - prev_a[j]) / DT;
        assert!(jerk.abs() <= bound(l.jerk[j]), "cycle {cycle} {name}: jerk = {jerk}");
    }
}

/// A changing target: slow sinusoids with a velocity feed-forward, plus a jump every 3 s.
fn moving_target(l: &JointLimits, cycle: usize) -> MotionState {
    let t = cycle as f64 * DT;
    let mut target = MotionState::default();
    for j in 0..8 {
        let w = 0.3 + 0.1 * j as f64;
        let amp = 0.3 + 0.05 * j as f64;
        let jump = if (cycle / 300) % 2 == 1 { 0.2 } else { -0.1 };
        target.position[j] = amp * (w * t + j as f64).sin() + jump;
        target.velocity[j] = (0.5 * l.velocity[j]) * (w * t).cos();
    }
    target
}

#[test]
fn streamed_targets_respect_velocity_acceleration_and_jerk_limits() {
    let mut lim = limiter();
    let l = *lim.limits();
    let mut prev = lim.state();
    let mut recalculated_targets = 0;
    for cycle in 0..2000 {
        let report = match lim.step_position(&moving_target(&l, cycle)) {
            Ok(r) => r,
            Err(e) => panic!("cycle {cycle}: {e}"),
        };
        check_sample(&l, &report.state, &prev.acceleration, cycle);
        assert_eq!(report.state, lim.state());
        if report.status == StepStatus::Working {
            recalculated_targets += 1;
        }
        prev = report.state;
    }
    // The targets keep moving: the stream must not have settled.
    assert!(recalculated_targets > 1900, "only {recalculated_targets} working cycles");
}

#[test]
fn position_mode_reaches_a_fixed_target_and_finishes() {
    let mut lim = limiter();
    let l = *lim.limits();
    let target =
        MotionState { position: [0.05, -0.04, 0.2, 0.1, -0.5, 0.3, -0.4, 0.6], ..MotionState::default() };
    let mut prev = lim.state();
    let mut finished = None;
    for cycle in 0..10_000 {
        let report = lim.step_position(&target).unwrap_or_else(|e| panic!("cycle {cycle}: {e}"));
        check_sample(&l, &report.state, &prev.acceleration, cycle);
        assert!(report.duration_s > 0.0);
        prev = report.state;
        if report.status == StepStatus::Finished {
            finished = Some(report);
            break;
        }
    }
    let report = finished.unwrap_or_else(|| panic!("never finished"));
    for (j, name) in JOINT_NAMES.iter().enumerate() {
        assert!((report.state.position[j] - target.position[j]).abs() < 1e-6, "{name}");
        assert!(report.state.velocity[j].abs() < 1e-9, "{name}");
        assert!(report.state.acceleration[j].abs() < 1e-9, "{name}");
    }
}

#[test]
fn stop_brakes_every_joint_to_rest_within_limits() {
    let mut lim = limiter();
    let l = *lim.limits();
    // Accelerate towards a far target: after 1.5 s the arm cruises and the base still accelerates.
    let far = MotionState { position: [1.0, -1.0, 2.0, 0.5, -2.0, 3.0, 1.5, -1.5], ..MotionState::default() };
    let mut prev = lim.state();
    for cycle in 0..150 {
        prev = lim.step_position(&far).unwrap_or_else(|e| panic!("cycle {cycle}: {e}")).state;
    }
    let at_stop = prev;
    let sign: Vec<f64> = at_stop.velocity.iter().map(|v| v.signum()).collect();
    for (j, name) in JOINT_NAMES.iter().enumerate() {
        assert!(at_stop.velocity[j].abs() > 0.01, "{name} not moving: {}", at_stop.velocity[j]);
    }
    // At least one joint is still accelerating when the stop starts: the hard case.
    assert!((0..8).any(|j| at_stop.acceleration[j] * sign[j] > 1e-6));

    let mut finished = false;
    for cycle in 0..5000 {
        let report = lim.step_stop().unwrap_or_else(|e| panic!("stop cycle {cycle}: {e}"));
        let s = report.state;
        check_sample(&l, &s, &prev.acceleration, cycle);
        for j in 0..8 {
            let name = JOINT_NAMES[j];
            // Never reverses: the stop ends at rest, it does not swing back.
            assert!(s.velocity[j] * sign[j] >= -ABS_TOL, "stop cycle {cycle} {name}: v = {}", s.velocity[j]);
            if s.velocity[j].abs() > 1e-6 {
                // Still moving: either already braking, or the acceleration moves towards braking.
                let braking = s.acceleration[j] * sign[j] < 0.0;
                let towards = (s.acceleration[j] - prev.acceleration[j]) * sign[j] < 0.0;
                assert!(
                    braking || towards,
                    "stop cycle {cycle} {name}: a = {}, prev a = {}",
                    s.acceleration[j],
                    prev.acceleration[j]
                );
            }
        }
        prev = s;
        if report.status == StepStatus::Finished {
            finished = true;
            break;
        }
    }
    assert!(finished, "stop never finished");
    for (j, name) in JOINT_NAMES.iter().enumerate() {
        assert!(prev.velocity[j].abs() < 1e-9, "{name}: v = {}", prev.velocity[j]);
        assert!(prev.acceleration[j].abs() < 1e-9, "{name}: a = {}", prev.acceleration[j]);
    }
}

#[test]
fn stop_at_rest_stays_at_rest() {
    let mut lim = limiter();
    let start = MotionState { position: [0.1, 0.2, 0.3, 0.4, -0.5, 0.6, 0.7, 0.8], ..MotionState::default() };
    lim.reset(&start).unwrap_or_else(|e| panic!("{e}"));
    let report = lim.step_stop().unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(report.status, StepStatus::Finished);
    for j in 0..8 {
        assert!((report.state.position[j] - start.position[j]).abs() < 1e-12);
        assert!(report.state.velocity[j].abs() < 1e-12);
    }
}

#[test]
fn reset_sets_the_state_streaming_continues_from() {
    let mut lim = limiter();
    let moving = MotionState {
        position: [0.5; 8],
        velocity: [0.05, 0.0, 0.1, 0.0, 0.2, 0.0, -0.1, 0.0],
        acceleration: [0.0; 8],
    };
    lim.reset(&moving).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(lim.state(), moving);
    let s = lim.step_stop().unwrap_or_else(|e| panic!("{e}")).state;
    // One cycle later the joints have moved on from the reset state, in the direction of travel.
    assert!(s.position[0] > 0.5 && s.position[4] > 0.5 && s.position[6] < 0.5);
}

#[test]
fn invalid_limits_are_rejected_with_code_700_naming_the_joint() {
    for bad in [f64::NAN, 0.0, -1.0, f64::INFINITY] {
        let mut l = JointLimits::default();
        l.jerk[4] = bad;
        match JerkLimiter::new(&l, DT) {
            Err(e @ MotionError::InvalidLimit { joint, quantity, .. }) => {
                assert_eq!(e.code(), 700);
                assert_eq!((joint, quantity), ("arm_flex", "jerk"));
            }
            Err(e) => panic!("{bad}: wrong error {e}"),
            Ok(_) => panic!("{bad}: accepted"),
        }
        let mut l = JointLimits::default();
        l.velocity[0] = bad;
        let err = JerkLimiter::new(&l, DT).err();
        assert!(matches!(err, Some(MotionError::InvalidLimit { joint: "odom_x", quantity: "velocity", .. })));
        let mut l = JointLimits::default();
        l.acceleration[7] = bad;
        let err = JerkLimiter::new(&l, DT).err();
        assert!(matches!(err, Some(MotionError::InvalidLimit { joint: "wrist_roll", .. })));
    }
    for bad in [f64::NAN, 0.0, -0.01, f64::INFINITY] {
        let err = JerkLimiter::new(&JointLimits::default(), bad).err();
        assert_eq!(err.map(|e| e.code()), Some(705), "cycle {bad}");
    }
}

#[test]
fn non_finite_targets_are_rejected_with_code_701_and_leave_the_state_alone() {
    let mut lim = limiter();
    let good = MotionState { position: [0.1; 8], ..MotionState::default() };
    for _ in 0..5 {
        lim.step_position(&good).unwrap_or_else(|e| panic!("{e}"));
    }
    let before = lim.state();
    type Case = (fn(&mut MotionState), &'static str, &'static str);
    let cases: [Case; 5] = [
        (|t| t.position[2] = f64::NAN, "odom_t", "target position"),
        (|t| t.position[0] = f64::INFINITY, "odom_x", "target position"),
        (|t| t.velocity[5] = f64::NEG_INFINITY, "arm_roll", "target velocity"),
        (|t| t.acceleration[3] = f64::NAN, "arm_lift", "target acceleration"),
        (|t| t.velocity[4] = 10.0, "arm_flex", "target velocity"),
    ];
    for (spoil, joint, quantity) in cases {
        let mut t = good;
        spoil(&mut t);
        match lim.step_position(&t) {
            Err(e @ MotionError::InvalidInput { joint: j, quantity: q, .. }) => {
                assert_eq!(e.code(), 701);
                assert_eq!((j, q), (joint, quantity));
            }
            other => panic!("{joint} {quantity}: {other:?}"),
        }
        assert_eq!(lim.state(), before);
    }
    let bad_state = MotionState { velocity: [f64::NAN; 8], ..MotionState::default() };
    assert_eq!(lim.reset(&bad_state).err().map(|e| e.code()), Some(701));
    assert_eq!(lim.state(), before);
    // Still usable afterwards.
    lim.step_position(&good).unwrap_or_else(|e| panic!("{e}"));
}

#[test]
fn ruckig_result_codes_map_to_stable_errors() {
    assert_eq!(error_of(-100).code(), 704);
    for calc in [-1, -101, -102, -104, -110, -111, -7] {
        assert_eq!(error_of(calc), MotionError::Calculation { result: calc });
        assert_eq!(error_of(calc).code(), 702);
    }
    for shim in [-1000, -1001, -1002] {
        assert_eq!(error_of(shim).code(), 703);
    }
    assert_eq!(MotionError::CreateFailed.code(), 706);
}

#[test]
fn limiter_is_send() {
    fn assert_send<T: Send>() {}
    assert_send::<JerkLimiter>();
}

#[test]
fn motion_section_defaults_parse_and_validate() {
    let empty: MotionSection = toml::from_str("").unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(empty.to_limits(), Ok(JointLimits::default()));

    let text = "jerk = [1, 1, 1, 1, 2.5, 2, 2, 2]\n";
    let s: MotionSection = toml::from_str(text).unwrap_or_else(|e| panic!("{e}"));
    let l = s.to_limits().unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(l.jerk[4], 2.5);
    assert_eq!(l.velocity, JointLimits::default().velocity);

    assert!(toml::from_str::<MotionSection>("cycle_hz = 100\n").is_err());
    assert!(toml::from_str::<MotionSection>("jerk = [1, 2, 3]\n").is_err());

    for default in HARDWARE_VELOCITY.iter().zip(JointLimits::default().velocity.iter()) {
        assert!(default.1 <= default.0);
    }
}

#[test]
fn motion_section_errors_name_the_key_and_value() {
    let mut s = MotionSection::default();
    s.jerk[4] = -2.0;
    match s.to_limits() {
        Err(e @ rt_core::Error::InvalidConfig { key, value, .. }) => {
            assert_eq!(key, "motion.jerk[4] (arm_flex)");
            assert_eq!(value, -2.0);
            assert_eq!(e.code(), 100);
        }
        other => panic!("{other:?}"),
    }
    let mut s = MotionSection::default();
    s.velocity[1] = 0.3;
    assert!(matches!(
        s.to_limits(),
        Err(rt_core::Error::InvalidConfig { key: "motion.velocity[1] (odom_y)", .. })
    ));
    let mut s = MotionSection::default();
    s.acceleration[0] = f64::NAN;
    assert!(matches!(
        s.to_limits(),
        Err(rt_core::Error::InvalidConfig { key: "motion.acceleration[0] (odom_x)", .. })
    ));
}
