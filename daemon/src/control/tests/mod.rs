//! The controller, stepped deterministically without threads ([`rig`]): an ideal robot, samples
//! at 30 Hz, faults injected into the inputs, and every check made on the command stream itself
//! ([`brake`] defines what braking at once means; [`reasons`] drives all 18 trip reasons,
//! [`fallback`] the stop that needs no ruckig, [`release`] the back-off after a stop in
//! contact).

mod brake;
mod fallback;
mod reasons;
mod release;
mod rig;

use super::ControlSection;
use super::config::RobotSection;
use crate::telemetry::record::{ArmState, CycleRecord, OperatorCommand, Phase};
use brake::assert_stops_from;
use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use rig::{Fault, Rig, auto, bowing, still};
use rt_core::interlock::TripReason;
use rt_core::progress::StrokeConfig;
use rt_core::{Real, Vector};

#[test]
fn a_stroke_on_a_still_back_completes_within_limits() {
    let mut rig = Rig::new(auto(), still);
    assert!(
        rig.run_until(6000, |r| r.phase == Phase::Done),
        "phases: {:?}",
        rig.records.last().map(|r| r.phase)
    );
    let phases: Vec<Phase> = rig.records.iter().map(|r| r.phase).fold(Vec::new(), |mut v, p| {
        if v.last() != Some(&p) {
            v.push(p);
        }
        v
    });
    assert_eq!(
        phases,
        [
            Phase::Idle,
            Phase::Approach,
            Phase::Descend,
            Phase::Follow,
            Phase::LiftOff,
            Phase::Retreat,
            Phase::Done
        ]
    );
    let last = rig.records.last().unwrap();
    assert!((last.s_m - 0.2).abs() < 1e-9 && last.arm == ArmState::Disarmed, "{last:?}");
    let follow: Vec<&CycleRecord> = rig.records.iter().filter(|r| r.phase == Phase::Follow).collect();
    let worst = follow.iter().map(|r| r.tracking_error_m).fold(0.0, Real::max);
    println!(
        "still back: {} follow cycles, worst commanded-ball distance from the target {worst:.4} m",
        follow.len()
    );
    assert!(worst < 0.01, "{worst}");
    rig.assert_within_limits();
}

#[test]
fn a_bowing_back_is_followed() {
    let mut rig = Rig::new(auto(), bowing);
    assert!(rig.run_until(6000, |r| r.phase == Phase::Done));
    let worst = rig
        .records
        .iter()
        .filter(|r| r.phase == Phase::Follow)
        .map(|r| r.tracking_error_m)
        .fold(0.0, Real::max);
    println!("bowing back (0.45 deg/s): worst commanded-ball distance from the moving target {worst:.4} m");
    assert!(worst < 0.01, "{worst}");
    rig.assert_within_limits();
}

#[test]
fn a_trip_brakes_at_once_latches_and_rearm_resumes() {
    let mut rig = Rig::new(auto(), still);
    assert!(rig.run_until(6000, |r| r.phase == Phase::Follow && r.s_m > 0.05));
    let moving = rig.commands.last().unwrap().velocity.iter().any(|v| v.abs() > 1e-3);
    assert!(moving, "the hand must be moving when the fault comes");
    // Fault: the tracker reports a lost match.
    let trip = rig.records.len();
    let mut tripped = None;
    for _ in 0..6 {
        let out = rig.step(Fault::LOW_FITNESS, None);
        if out.verdict.tripped_now {
            tripped = Some(rig.records.len() - 1);
            break;
        }
    }
    let trip_at = tripped.expect("the fitness gate trips within two samples");
    assert!(trip_at >= trip);
    let r = &rig.records[trip_at];
    assert_eq!((r.trip.reason_code, r.phase), (TripReason::FitnessLow.code(), Phase::Stopping));
    assert!((r.trip.value - 0.1).abs() < 1e-12 && r.trip.limit == 0.4);
    // Healthy again, but latched: the stop runs to rest and then holds, without moving.
    assert!(rig.run_until(1000, |r| r.phase == Phase::Hold), "comes to rest");
    let hold_q = rig.commands.last().unwrap().position;
    for _ in 0..200 {
        rig.step(Fault::NONE, None);
    }
    assert_stops_from(&rig, trip_at);
    let r = rig.records.last().unwrap();
    assert_eq!((r.phase, r.arm), (Phase::Hold, ArmState::Tripped), "the stop latches");
    let drift = rig
        .commands
        .last()
        .unwrap()
        .position
        .iter()
        .zip(hold_q)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, Real::max);
    assert!(drift < 1e-9, "no motion while latched ({drift})");
    let s_at_stop = r.s_m;
    // A start without re-arming is refused; a re-arm after the healthy streak is accepted.
    let out = rig.step(Fault::NONE, Some(OperatorCommand::Start));
    assert!(!out.reply.unwrap().ok);
    let out = rig.step(Fault::NONE, Some(OperatorCommand::Arm));
    assert!(out.reply.unwrap().ok, "{:?}", out.reply);
    let out = rig.step(Fault::NONE, Some(OperatorCommand::Start));
    assert!(out.reply.unwrap().ok, "{:?}", out.reply);
    assert!(rig.run_until(8000, |r| r.phase == Phase::Done), "the stroke resumes and completes");
    let resumed = rig.records.iter().rev().find(|r| r.phase == Phase::Follow).unwrap();
    assert!(resumed.s_m > s_at_stop, "resumed from where it stopped");
    rig.assert_within_limits();
}

#[test]
fn stale_samples_operator_stop_and_unauthorised_start_stop_the_stream() {
    let mut rig = Rig::new(auto(), still);
    assert!(rig.run_until(6000, |r| r.phase == Phase::Descend));
    let mut at = None;
    for _ in 0..40 {
        if rig.step(Fault::NO_SAMPLES, None).verdict.tripped_now {
            at = Some(rig.records.len() - 1);
            break;
        }
    }
    let at = at.expect("no samples for 0.2 s trips frame_stale");
    assert_eq!(rig.records[at].trip.reason_code, TripReason::FrameStale.code());
    assert!(rig.run_until(1000, |r| r.phase == Phase::Hold));
    assert_stops_from(&rig, at);

    let mut rig = Rig::new(auto(), still);
    assert!(rig.run_until(6000, |r| r.phase == Phase::Follow));
    let out = rig.step(Fault::NONE, Some(OperatorCommand::Stop));
    assert!(out.verdict.tripped_now && out.reply.unwrap().ok);
    assert_eq!(rig.records.last().unwrap().trip.reason_code, TripReason::OperatorStop.code());
    let at = rig.records.len() - 1;
    assert!(rig.run_until(1000, |r| r.phase == Phase::Hold));
    assert_stops_from(&rig, at);
    rig.assert_within_limits();
}

#[test]
fn nothing_moves_before_arm_and_start() {
    let mut rig = Rig::new(ControlSection::default(), still);
    for _ in 0..300 {
        rig.step(Fault::NONE, None);
    }
    assert_eq!(rig.records.last().unwrap().phase, Phase::Idle);
    assert!(rig.commands.iter().all(|c| c.velocity.iter().all(|v| *v == 0.0)));
    let out = rig.step(Fault::NONE, Some(OperatorCommand::Start));
    assert_eq!(out.reply.unwrap().code, super::controller::reply_code::NOT_ARMED);
}

/// Distance a jerk-limited stop from speed `v` (zero acceleration at first) covers: jerk −j
/// until the deceleration reaches a (or half the speed is gone), hold it, then ease it off.
fn stop_distance(v: Real, a: Real, j: Real) -> Real {
    let dt = 1e-5;
    let (mut x, mut vel, mut acc) = (0.0, v, 0.0);
    while vel > 0.0 {
        // Ease off once the remaining speed is what easing off removes (acc² / 2j).
        let jerk = if vel <= acc * acc / (2.0 * j) {
            j
        } else if -acc < a {
            -j
        } else {
            0.0
        };
        acc = (acc + jerk * dt).clamp(-a, a);
        vel += acc * dt;
        x += vel.max(0.0) * dt;
    }
    x
}

#[test]
fn the_speed_cap_before_a_limit_accounts_for_the_jerk_limit() {
    use super::controller::braking_speed;
    // The lift (a 0.1 m/s², j 0.4 m/s³) and arm_flex (0.4 rad/s², 1.6 rad/s³).
    for (a, j) in [(0.1, 0.4), (0.4, 1.6)] {
        for room in [0.0005, 0.002, 0.01, 0.05] {
            let v = braking_speed(a, j, room);
            let d = stop_distance(v, a, j);
            assert!(v > 0.0 && d <= room * 1.001, "a {a} j {j} room {room}: v {v} stops in {d}");
            // The jerk-free cap √(2a·room) does not stop in time.
            assert!(stop_distance((2.0 * a * room).sqrt(), a, j) > room, "{a} {j} {room}");
        }
    }
    assert_eq!(braking_speed(0.1, 0.4, 0.0), 0.0);
    assert_eq!(braking_speed(0.1, 0.4, -0.01), 0.0);
}

/// Worst distance (m) of the commanded ball from its moving target over the Follow cycles.
fn worst_follow_error(rig: &Rig) -> Real {
    rig.records.iter().filter(|r| r.phase == Phase::Follow).map(|r| r.tracking_error_m).fold(0.0, Real::max)
}

#[test]
fn the_stroke_ramps_up_so_the_ball_keeps_to_its_target() {
    // Down and toward the robot, as on a bowed back: the descent ends moving +x, the stroke
    // moves −x, and the base (a tenth of the arm's acceleration) must turn round. Full speed
    // from the first cycle against the default ramp.
    let dir = Vector::new(-0.6, 0.0, -0.8);
    let worst_with = |ramp_s: Real| {
        let stroke = StrokeConfig { ramp_s, ..StrokeConfig::default() };
        let mut rig = Rig::with_stroke(auto(), &stroke, still, dir);
        assert!(rig.run_until(6000, |r| r.phase == Phase::Done), "ramp {ramp_s}");
        rig.assert_within_limits();
        let last = rig.records.last().unwrap();
        assert!((last.s_m - 0.2).abs() < 1e-9, "the whole stroke: {last:?}");
        worst_follow_error(&rig)
    };
    let (abrupt, ramped) = (worst_with(0.0), worst_with(StrokeConfig::default().ramp_s));
    println!("worst commanded-ball distance from the target: no ramp {abrupt:.4} m, ramped {ramped:.4} m");
    assert!(ramped < 0.5 * abrupt && ramped < 0.01, "{ramped} vs {abrupt}");
}

/// Table I's fastest yaw, 1.06 deg/s, about a vertical axis through the person 0.15 m beyond
/// the path: the path swings sideways and turns, which the base must help with.
fn twisting(t: Real) -> Isometry3<Real> {
    let pivot = Vector3::new(0.95, 0.0, 0.0);
    let r = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), (1.06 * t).to_radians());
    Translation3::from(pivot) * r * Translation3::from(-pivot)
}

/// [`twisting`] seen through a tracker's frame-to-frame jitter: ±2 mm and ±0.2° at a few Hz.
fn twisting_jittery(t: Real) -> Isometry3<Real> {
    let w = |f: Real| (std::f64::consts::TAU * f * t).sin();
    let shake = Translation3::new(0.002 * w(3.1), 0.002 * w(4.7), 0.002 * w(5.3))
        * UnitQuaternion::from_axis_angle(&Vector3::z_axis(), (0.2 * w(2.3)).to_radians());
    shake * twisting(t)
}

#[test]
fn the_acceleration_bound_holds_a_slow_joint_only_on_the_back() {
    // A slanted stroke on a twisting back seen through a tracker's jitter: the rate law asks
    // joints (the base at 0.05 m/s² first) for changes they cannot make in 0.3 s, holds them at
    // their reach and solves the rest again. Off the back, and with the bound off, none is.
    let dir = Vector::new(-0.6, 0.0, -0.8);
    let run = |horizon: Real| {
        let robot = RobotSection { rate_accel_horizon_s: horizon, ..RobotSection::default() };
        let mut rig = Rig::with_robot(auto(), &robot, &StrokeConfig::default(), twisting_jittery, dir);
        assert!(rig.run_until(6000, |r| r.phase == Phase::Done), "horizon {horizon}");
        rig.assert_within_limits();
        let last = rig.records.last().unwrap();
        assert!((last.s_m - 0.2).abs() < 1e-9, "the whole stroke: {last:?}");
        rig
    };
    let on_back = |p: Phase| matches!(p, Phase::Descend | Phase::Follow | Phase::LiftOff);
    let bound_held = |rig: &Rig, on: bool| {
        rig.records.iter().filter(|r| on_back(r.phase) == on && r.rate_held >> 8 != 0).count()
    };
    let (off, on) = (run(0.0), run(RobotSection::default().rate_accel_horizon_s));
    let held_joints = on.records.iter().fold(0u16, |m, r| m | (r.rate_held >> 8));
    println!(
        "acceleration bound: held on {} of {} cycles on the back (joint mask {held_joints:#010b}); \
         worst commanded-ball distance off {:.4} m, on {:.4} m",
        bound_held(&on, true),
        on.records.iter().filter(|r| on_back(r.phase)).count(),
        worst_follow_error(&off),
        worst_follow_error(&on)
    );
    assert!(bound_held(&on, true) > 0, "the jitter asks the base for more than it reaches");
    assert_eq!(bound_held(&on, false), 0, "only on the back");
    assert_eq!(bound_held(&off, true) + bound_held(&off, false), 0, "off means off");
    assert!(worst_follow_error(&on) < 0.03);
}
