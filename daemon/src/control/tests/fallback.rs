//! The jerk-limited stop when ruckig itself fails: the closed-form stop
//! ([`crate::motion::fallback_stop`]) takes over from the last command, within every limit, and
//! the limiter is reset where it comes to rest.

use super::brake::assert_stops_from;
use super::rig::{Fault, Rig, auto, still};
use crate::motion::MotionError;
use crate::telemetry::record::{OperatorCommand, Phase};
use rt_core::interlock::TripReason;

const BROKEN: Option<MotionError> = Some(MotionError::Calculation { result: -110 });

#[test]
fn ruckig_failing_mid_stop_hands_over_to_the_closed_form_stop_within_the_limits() {
    let mut rig = Rig::new(auto(), still);
    assert!(rig.run_until(6000, |r| r.phase == Phase::Follow && r.s_m > 0.05));
    let trip = rig.commands.len();
    let out = rig.step(Fault::NONE, Some(OperatorCommand::Stop));
    assert!(out.verdict.tripped_now);
    // ruckig's stop runs for 5 cycles, then every call fails.
    for _ in 0..5 {
        rig.step(Fault::NONE, None);
    }
    assert!(!rig.ctl.on_fallback_stop());
    rig.ctl.inject_motion_failure(BROKEN);
    rig.step(Fault::NONE, None);
    assert!(rig.ctl.on_fallback_stop(), "the closed-form stop took over");
    assert!(rig.run_until(1000, |r| r.phase == Phase::Hold));
    for _ in 0..50 {
        rig.step(Fault::NONE, None);
    }
    // One stop from the trip's cycle on, seamless across the hand-over.
    let rest = assert_stops_from(&rig, trip);
    rig.assert_within_limits();
    println!("operator stop, ruckig broken 6 cycles in: at rest {} cycles after the trip", rest - trip);
    // Still broken: the limiter cannot be reset, motion_infeasible keeps failing and the
    // re-arm is refused (the first trip, operator_stop, stays the latched one).
    assert!(rig.ctl.on_fallback_stop());
    let r = rig.records.last().unwrap();
    assert_eq!(r.trip.reason_code, TripReason::OperatorStop.code());
    assert!(r.failing & TripReason::MotionInfeasible.bit() != 0, "{r:?}");
    let out = rig.step(Fault::NONE, Some(OperatorCommand::Arm));
    assert_eq!(out.reply.map(|r| r.ok), Some(false));
}

#[test]
fn a_ruckig_failure_mid_stroke_stops_within_the_limits_and_the_stroke_resumes_once_it_works() {
    let mut rig = Rig::new(auto(), still);
    assert!(rig.run_until(6000, |r| r.phase == Phase::Follow && r.s_m > 0.05));
    let fault_at = rig.commands.len();
    assert!(rig.commands[fault_at - 1].velocity.iter().any(|v| v.abs() > 1e-3), "moving");
    // One cycle of a broken ruckig: the rate step and the stop both fail.
    rig.ctl.inject_motion_failure(BROKEN);
    rig.step(Fault::NONE, None);
    rig.ctl.inject_motion_failure(None);
    assert!(rig.ctl.on_fallback_stop());
    let out = rig.step(Fault::NONE, None);
    assert_eq!(out.verdict.trip.map(|t| t.reason), Some(TripReason::MotionInfeasible));
    assert!(out.verdict.tripped_now);
    assert!(rig.run_until(1000, |r| r.phase == Phase::Hold));
    // ruckig works again: reset at the rest the closed-form stop ended in.
    assert!(!rig.ctl.on_fallback_stop(), "the limiter is reset at rest");
    for _ in 0..60 {
        rig.step(Fault::NONE, None);
    }
    let rest = assert_stops_from(&rig, fault_at);
    println!("ruckig failure mid-stroke: at rest {} cycles after it", rest - fault_at);
    let s_at_stop = rig.records.last().unwrap().s_m;
    let out = rig.step(Fault::NONE, Some(OperatorCommand::Arm));
    assert!(out.reply.is_some_and(|r| r.ok), "{:?}", out.reply);
    let out = rig.step(Fault::NONE, Some(OperatorCommand::Start));
    assert!(out.reply.is_some_and(|r| r.ok), "{:?}", out.reply);
    assert!(rig.run_until(8000, |r| r.phase == Phase::Done), "the stroke resumes and completes");
    assert!(rig.records.iter().rev().find(|r| r.phase == Phase::Follow).unwrap().s_m > s_at_stop);
    rig.assert_within_limits();
}

/// The counting allocator for this crate's unit-test binary (per-thread counts, so the other
/// tests running in parallel do not disturb a count). The only `#[global_allocator]` of
/// `strokerd`'s lib tests.
#[global_allocator]
static COUNTING: alloc_counter::Counting = alloc_counter::Counting;

#[test]
fn the_controller_on_the_closed_form_stop_allocates_nothing() {
    use crate::telemetry::record::CycleRecord;
    let mut rig = Rig::new(auto(), still);
    assert!(rig.run_until(6000, |r| r.phase == Phase::Follow && r.s_m > 0.05));
    rig.ctl.inject_motion_failure(BROKEN);
    // Stepped by hand, without the rig's recording (its Vecs grow): 300 cycles from the
    // failure through the closed-form stop to its hold.
    let mut rec = CycleRecord::default();
    let ((fallback_cycles, at_rest), allocs) = alloc_counter::count_in(|| {
        let mut fallback_cycles = 0;
        let mut at_rest = false;
        for _ in 0..300 {
            let out = rig.step_unrecorded(3.0, &mut rec);
            fallback_cycles += usize::from(rig.ctl.on_fallback_stop());
            at_rest = out.command.velocity.iter().chain(&out.command.acceleration).all(|x| *x == 0.0);
        }
        (fallback_cycles, at_rest)
    });
    assert!(
        fallback_cycles == 300 && at_rest && rec.phase == Phase::Hold,
        "{fallback_cycles} {at_rest} {rec:?}"
    );
    assert_eq!(allocs, 0, "allocations in 300 controller cycles on the closed-form stop");
}
