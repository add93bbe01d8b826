//! Every one of the 19 trip reasons driven through the controller's inputs mid-stroke (Follow,
//! the arm moving), and checked on the command stream: the trip latches with that reason, the
//! stream brakes from the first command on and comes to rest within every limit
//! ([`super::brake`]), holds there latched, and a re-arm is refused while the fault persists.

use super::brake::{assert_stops_from, longest_stop_cycles};
use super::rig::{Fault, Rig, assert_within_limits, auto, still};
use crate::control::controller::reply_code;
use crate::control::{ControlSection, RobotSection};
use crate::motion::MotionError;
use crate::telemetry::record::{ArmState, OperatorCommand, Phase};
use rt_core::Vector;
use rt_core::interlock::{InterlockConfig, TripReason};
use rt_core::progress::StrokeConfig;

/// What a re-arm meets while the fault is still injected.
#[derive(Debug, Clone, Copy, PartialEq)]
enum WhileInjected {
    /// The interlock still sees the fault at rest: the re-arm is refused.
    Refused,
    /// A one-cycle command (the operator's stop): the re-arm in the next cycle is refused (not
    /// healthy for long enough), the stop latches until a re-arm.
    OneShot,
    /// Judged only on a moving phase's target (IK, workspace), which a holding arm has none of:
    /// the re-arm is accepted, and the start trips again with the same reason without moving.
    OnTheTarget,
    /// Shutdown: refused for good, even once healthy.
    Forever,
}

struct Case {
    reason: TripReason,
    fault: Fault,
    /// The command of the fault's first cycle.
    command: Option<OperatorCommand>,
    /// ruckig fails every step and reset while injected (the fallback stop takes over).
    motion_failure: bool,
    rearm: WhileInjected,
}

fn case(reason: TripReason, fault: Fault, rearm: WhileInjected) -> Case {
    Case { reason, fault, command: None, motion_failure: false, rearm }
}

fn cases() -> Vec<Case> {
    use TripReason as R;
    use WhileInjected::*;
    let f = Fault::NONE;
    vec![
        case(R::FitnessLow, Fault { fitness: Some(0.1), ..f }, Refused),
        case(R::RmseHigh, Fault { rmse_m: Some(0.02), ..f }, Refused),
        case(R::FrameStale, Fault { no_samples: true, ..f }, Refused),
        case(R::PoseJump, Fault { jump_m: Some(0.03), ..f }, Refused),
        case(R::IcpNotConverged, Fault { unconverged_step_m: Some(0.01), ..f }, Refused),
        case(R::IcpNonFinite, Fault { non_finite: true, ..f }, Refused),
        // The back out of view for 150 ms, then 0.7 m higher (z ≈ 1.49 m, inside the workspace
        // box): the tracking IK cannot follow the leap. At 4.7 m/s it is a pose jump too, named
        // first, so this case's rig has the pose gate at its 5 m/s ceiling. (Drifting there at
        // 0.3 m/s the arm does follow: inside the box the whole body reaches.)
        case(R::IkInfeasible, Fault { leap: Some(Vector::new(0.0, 0.0, 0.7)), ..f }, OnTheTarget),
        case(R::JointLimit, Fault { joint_beyond: Some((3, 0.001)), ..f }, Refused),
        // Drifting 0.9 m sideways: y ≈ 0.98 m, beyond the box's 0.6 m.
        case(R::WorkspaceLimit, Fault { offset: Some(Vector::new(0.0, 0.9, 0.0)), ..f }, OnTheTarget),
        case(R::ContactForceHigh, Fault { force_n: Some(30.0), ..f }, Refused),
        case(R::DeadlineOverrun, Fault { deadline_misses: 1, ..f }, Refused),
        case(R::CameraLost, Fault { camera_lost: true, ..f }, Refused),
        case(R::RobotLinkLost, Fault { robot_error: true, ..f }, Refused),
        Case { command: Some(OperatorCommand::Stop), ..case(R::OperatorStop, f, OneShot) },
        case(R::Shutdown, Fault { shutdown: true, ..f }, Forever),
        case(R::ClockBackwards, Fault { capture_back_ns: Some(1_000_000), ..f }, Refused),
        Case { motion_failure: true, ..case(R::MotionInfeasible, f, Refused) },
        // A towel over most of the back: the fit holds on the rest, the share does not.
        case(R::ObjectInFront, Fault { front_share: Some(0.6), ..f }, Refused),
        // A depth hole over most of the back: 0.8 of its pixels without depth.
        case(R::DepthLost, Fault { no_depth_share: Some(0.8), ..f }, Refused),
    ]
}

/// Other ways the same reasons arrive: a NaN force, a joint state too old, one stall that
/// skips 6 deadlines at once, a capture time in the future.
fn variants() -> Vec<Case> {
    use TripReason as R;
    use WhileInjected::*;
    let f = Fault::NONE;
    vec![
        case(R::ContactForceHigh, Fault { force_n: Some(f64::NAN), ..f }, Refused),
        case(R::RobotLinkLost, Fault { robot_stale_s: Some(0.15), ..f }, Refused),
        case(R::DeadlineOverrun, Fault { deadline_misses: 6, ..f }, Refused),
        case(R::ClockBackwards, Fault { capture_ahead_ns: Some(50_000_000), ..f }, Refused),
    ]
}

/// A rig mid-stroke: Follow, a quarter of the way along, the arm moving.
pub fn mid_stroke() -> Rig {
    mid_stroke_with(auto())
}

/// [`mid_stroke`] with its own `[control]`.
pub fn mid_stroke_with(control: ControlSection) -> Rig {
    let mut rig = Rig::new(control, still);
    assert!(rig.run_until(6000, |r| r.phase == Phase::Follow && r.s_m > 0.05), "reaches Follow");
    rig
}

fn moving(rig: &Rig, i: usize) -> bool {
    rig.commands[i].velocity.iter().any(|v| v.abs() > 1e-3)
}

/// Runs one case and returns a line for the summary.
fn run(c: &Case) -> String {
    let name = c.reason.name();
    // A force held above the limit at rest would start the release (tested in
    // super::release); here the stop itself is judged, so the release is off.
    let mut rig = match c.reason {
        TripReason::ContactForceHigh => mid_stroke_with(ControlSection { release_max_m: 0.0, ..auto() }),
        TripReason::IkInfeasible => {
            let lifted = InterlockConfig { max_speed_m_s: 5.0, ..InterlockConfig::default() };
            let mut rig = Rig::with_interlock(
                auto(),
                &RobotSection::default(),
                &StrokeConfig::default(),
                &lifted,
                still,
                -Vector::z(),
            );
            assert!(rig.run_until(6000, |r| r.phase == Phase::Follow && r.s_m > 0.05), "reaches Follow");
            rig
        }
        _ => mid_stroke(),
    };
    let fault_at = rig.commands.len();
    if c.motion_failure {
        rig.ctl.inject_motion_failure(Some(MotionError::Calculation { result: -110 }));
    }
    // The fault, until the interlock trips (frame_stale takes 0.2 s; the back drifting out of
    // reach at 0.3 m/s takes up to 3 s).
    let mut trip = None;
    for i in 0..300 {
        let command = if i == 0 { c.command } else { None };
        let out = rig.step(c.fault, command);
        if out.verdict.tripped_now {
            assert_eq!(out.verdict.trip.map(|t| t.reason), Some(c.reason), "{name}: {:?}", out.verdict);
            trip = Some(rig.commands.len() - 1);
            break;
        }
    }
    let trip = trip.unwrap_or_else(|| panic!("{name}: no trip within 300 cycles"));
    let r = &rig.records[trip];
    assert_eq!(
        (r.trip.reason_code, r.phase, r.arm),
        (c.reason.code(), Phase::Stopping, ArmState::Tripped),
        "{name}"
    );
    assert!(r.failing & c.reason.bit() != 0, "{name}: failing in its trip's cycle");
    // The arm was moving when the stop began: the brake is tested, not a held arm.
    let first = if c.motion_failure { fault_at } else { trip };
    assert!(moving(&rig, first - 1), "{name}: the arm must be moving when the stop begins");
    if c.motion_failure {
        assert_eq!(trip, fault_at + 1, "{name}: the failure is judged in the next cycle");
        assert!(rig.ctl.on_fallback_stop(), "{name}: the closed-form stop took over");
    }

    // The fault persists: the stop runs to rest and holds; a re-arm is refused.
    let fault = if c.rearm == WhileInjected::OneShot { Fault::NONE } else { c.fault };
    if c.rearm == WhileInjected::OneShot {
        let out = rig.step(fault, Some(OperatorCommand::Arm));
        assert_eq!(out.reply.map(|r| (r.ok, r.code)), Some((false, reply_code::REARM_REFUSED)), "{name}");
    }
    let settle = longest_stop_cycles(&rig.limits);
    assert!(rig.run_until_with(fault, settle, |r| r.phase == Phase::Hold), "{name}: comes to rest, latched");
    for _ in 0..100 {
        rig.step(fault, None);
    }
    if c.rearm == WhileInjected::Forever {
        let out = rig.step(fault, None);
        assert!(out.shutdown_complete, "{name}: at rest after a shutdown, the daemon may exit");
    }
    if matches!(c.rearm, WhileInjected::Refused | WhileInjected::Forever) {
        let out = rig.step(fault, Some(OperatorCommand::Arm));
        assert_eq!(
            out.reply.map(|r| (r.ok, r.code)),
            Some((false, reply_code::REARM_REFUSED)),
            "{name}: re-arm"
        );
        let out = rig.step(fault, Some(OperatorCommand::Start));
        assert_eq!(out.reply.map(|r| r.code), Some(reply_code::NOT_ARMED), "{name}: start");
        for _ in 0..20 {
            rig.step(fault, None);
        }
    }
    let rest = assert_stops_from(&rig, first);
    assert_within_limits(&rig.limits, &rig.commands);
    for (i, r) in rig.records.iter().enumerate().skip(trip) {
        assert_eq!(
            (r.trip.reason_code, r.arm),
            (c.reason.code(), ArmState::Tripped),
            "{name}: latched at {i}"
        );
        assert!(matches!(r.phase, Phase::Stopping | Phase::Hold), "{name}: {:?} at {i}", r.phase);
    }
    let stop_cycles = rest - first;
    let peak_v = (0..8).map(|k| rig.commands[first - 1].velocity[k].abs()).fold(0.0, f64::max);

    // The fault cleared: healthy long enough, the re-arm is accepted (never after a shutdown).
    if c.motion_failure {
        rig.ctl.inject_motion_failure(None);
    }
    // (The back stays out of reach for the target-judged reasons: moving it back would be a
    // pose jump.)
    let cleared = if c.rearm == WhileInjected::OnTheTarget { c.fault } else { Fault::NONE };
    for _ in 0..200 {
        rig.step(cleared, None);
    }
    let after = match c.rearm {
        WhileInjected::Forever => {
            let out = rig.step(Fault::NONE, Some(OperatorCommand::Arm));
            assert_eq!(out.reply.map(|r| r.ok), Some(false), "{name}: a shutdown never re-arms");
            "never re-arms".to_string()
        }
        WhileInjected::OnTheTarget => {
            // The back is still out of reach: the re-arm passes (a holding arm has no target to
            // judge), the approach sets off from where the ball is, and the first of its
            // targets that is out of reach trips the same reason and the same stop.
            let out = rig.step(c.fault, Some(OperatorCommand::Arm));
            assert!(out.reply.is_some_and(|r| r.ok), "{name}: {:?}", out.reply);
            let out = rig.step(c.fault, Some(OperatorCommand::Start));
            assert!(out.reply.is_some_and(|r| r.ok), "{name}: {:?}", out.reply);
            let started = rig.commands.len();
            let again = (0..3000).find_map(|_| {
                let out = rig.step(c.fault, None);
                out.verdict.tripped_now.then(|| (out.verdict.trip.map(|t| t.reason), rig.commands.len() - 1))
            });
            let (reason, at) = again.unwrap_or_else(|| {
                panic!(
                    "{name}: the approach never trips: {:?}",
                    rig.records.last().map(|r| (r.phase, r.arm, r.s_m, r.trip.reason_code))
                )
            });
            assert_eq!(reason, Some(c.reason), "{name}: the approach trips the same reason");
            assert!(rig.run_until_with(c.fault, settle, |r| r.phase == Phase::Hold), "{name}: rest again");
            for _ in 0..20 {
                rig.step(c.fault, None);
            }
            assert_stops_from(&rig, at);
            assert_within_limits(&rig.limits, &rig.commands);
            "re-armed; the approach trips it again ".to_string()
                + &format!("{} cycles after the start and stops the same way", at - started)
        }
        _ => {
            let out = rig.step(Fault::NONE, Some(OperatorCommand::Arm));
            assert!(out.reply.is_some_and(|r| r.ok), "{name}: healthy, re-arm accepted: {:?}", out.reply);
            "re-armed once healthy".to_string()
        }
    };
    format!(
        "{:>2} {name:<18} trip {:>2} cycles after the fault, stop from {peak_v:.3} (fastest joint, m/s or rad/s) to rest in {stop_cycles} cycles; {after}",
        c.reason.code(),
        trip - fault_at
    )
}

#[test]
fn every_reason_mid_stroke_brakes_at_once_latches_and_refuses_rearm_while_it_persists() {
    let cases = cases();
    let codes: Vec<u16> = cases.iter().map(|c| c.reason.code()).collect();
    assert_eq!(codes, TripReason::ALL.map(TripReason::code), "every reason, in code order");
    for c in cases.iter().chain(&variants()) {
        println!("{}", run(c));
    }
}
