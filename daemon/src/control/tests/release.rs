//! The release after a stop in contact ([`crate::control::release`]), checked on the command
//! stream: the stop is the time-optimal one to rest, then the ball backs off along its
//! approach axis (never toward the back, never sideways by more than a few mm, no faster than
//! asked), every limit holds, the trip stays latched, and the arm holds again once clear.
//!
//! The back is a spring where the stop left the ball: 30 N there (above the default 20 N
//! limit), falling 300 N/m (the simulator's soft back) as the ball backs off.

use super::brake::{assert_brakes_to_rest, assert_stops_from, longest_stop_cycles};
use super::reasons::{mid_stroke, mid_stroke_with};
use super::rig::{DT, Fault, Rig, assert_within_limits, auto};
use crate::control::ControlSection;
use crate::robot::from_array;
use crate::telemetry::record::{ArmState, OperatorCommand, Phase};
use rt_core::interlock::TripReason;
use rt_core::whole_body_ik::ball_pose;
use rt_core::{Point, Real, Vector};

/// Force at rest where the stop left the ball (N), and the back's stiffness (N/m).
const PRESSED_N: Real = 30.0;
const STIFFNESS_N_M: Real = 300.0;
/// How far the arm's jerk-limited stop from the release's 5 cm/s may carry the ball on (m).
const STOP_M: Real = 0.02;

/// The ball centre and approach axis of command `i`.
fn ball(rig: &Rig, i: usize) -> (Point, Vector) {
    ball_pose(&from_array(&rig.commands[i].position, &rig.joints), &rig.cfg.ik.ball_in_hand)
}

/// Trips the rig mid-stroke on a 30 N force and runs the stop to rest; returns the trip's
/// index and the first index after the stop (the stop's last command is the one before).
fn pressed_stop(rig: &mut Rig) -> (usize, usize) {
    let pressed = Fault { force_n: Some(PRESSED_N), ..Fault::NONE };
    let out = rig.step(pressed, None);
    assert!(out.verdict.tripped_now, "30 N trips at once: {:?}", out.verdict);
    let trip = rig.commands.len() - 1;
    let settle = longest_stop_cycles(&rig.limits);
    assert!(rig.run_until_with(pressed, settle, |r| r.phase != Phase::Stopping), "the stop ends");
    (trip, rig.commands.len() - 1)
}

/// Steps `n` cycles with the spring force at the newest command's ball (or until `until`).
fn pressed_on(rig: &mut Rig, at: (Point, Vector), n: usize, fault: Fault, until: impl Fn(Phase) -> bool) {
    for _ in 0..n {
        let (c, _) = ball(rig, rig.commands.len() - 1);
        let into = (c - at.0).dot(&at.1);
        let f = (PRESSED_N + STIFFNESS_N_M * into).max(0.0);
        rig.step(Fault { force_n: Some(f), ..fault }, None);
        if until(rig.records.last().unwrap().phase) {
            return;
        }
    }
}

/// The phases from index `from` on, repeats folded.
fn phases(rig: &Rig, from: usize) -> Vec<Phase> {
    rig.records[from..].iter().map(|r| r.phase).fold(Vec::new(), |mut v, p| {
        if v.last() != Some(&p) {
            v.push(p);
        }
        v
    })
}

#[test]
fn a_stop_pressed_into_the_back_backs_off_along_the_axis_and_stays_latched() {
    let mut rig = mid_stroke();
    let (trip, release_at) = pressed_stop(&mut rig);
    let rest = assert_brakes_to_rest(&rig, trip);
    // The controller calls rest at 1e-6 m/s (and m/s²), this check at 1e-9: one cycle apart
    // at most, and the release's first command still matched the stop's next sample.
    assert!(rest.abs_diff(release_at - 1) <= 1, "the stop is the time-optimal one, to rest: {rest}");
    assert_eq!(rig.records[release_at].phase, Phase::Release, "the release follows the stop at once");
    let at = ball(&rig, rest);
    pressed_on(&mut rig, at, 2000, Fault::NONE, |p| p == Phase::Hold);
    let held = rig.commands.len() - 1;
    pressed_on(&mut rig, at, 300, Fault::NONE, |_| false);
    assert_eq!(phases(&rig, trip), [Phase::Stopping, Phase::Release, Phase::Stopping, Phase::Hold]);

    // Away along the axis, never back toward the person, hardly sideways, at the asked speed.
    let c = &rig.cfg.control;
    let (mut d_prev, mut side, mut speed) = (0.0, 0.0 as Real, 0.0 as Real);
    for i in release_at..rig.commands.len() {
        let (p, _) = ball(&rig, i);
        let d = (at.0 - p).dot(&at.1);
        assert!(d >= d_prev - 1e-6, "cycle {i}: the ball moved toward the back ({d_prev} → {d})");
        side = side.max((p - at.0).cross(&at.1).norm());
        speed = speed.max((d - d_prev) / DT);
        d_prev = d;
    }
    let force_end = PRESSED_N - STIFFNESS_N_M * d_prev;
    let free_at = (PRESSED_N - 20.0) / STIFFNESS_N_M;
    println!(
        "released {:.1} mm (force {force_end:.1} N; at the limit after {:.1} mm + {:.0} mm clearance), \
         {:.2} mm sideways at most, top speed {:.1} mm/s (asked {:.0})",
        d_prev * 1e3,
        free_at * 1e3,
        c.release_clearance_m * 1e3,
        side * 1e3,
        speed * 1e3,
        c.release_speed_m_s * 1e3
    );
    assert!(force_end <= 20.0, "the force is at or below the limit once held: {force_end}");
    assert!(d_prev >= free_at + c.release_clearance_m - 1e-3, "the clearance was kept: {d_prev}");
    // Then the arm's own jerk-limited stop from the release's speed (the base and the lift
    // build up deceleration over 0.25 s): ≤ STOP_M further, away from the back.
    assert!(d_prev <= free_at + c.release_clearance_m + STOP_M, "no further than needed: {d_prev}");
    assert!(side <= 0.002, "along the axis: {side} m sideways");
    assert!(speed <= 1.2 * c.release_speed_m_s, "slow: {speed} m/s");
    assert_within_limits(&rig.limits, &rig.commands);

    // Held again: the stop into Hold is jerk-limited and nothing moves after it; still latched.
    assert_stops_from(&rig, rig.records[..held].iter().rposition(|r| r.phase == Phase::Release).unwrap() + 1);
    for (i, r) in rig.records.iter().enumerate().skip(trip) {
        assert_eq!(
            (r.trip.reason_code, r.arm),
            (TripReason::ContactForceHigh.code(), ArmState::Tripped),
            "{i}"
        );
    }
    // Clear of the back, the re-arm is accepted and a start resumes the stroke.
    let out = rig.step(Fault { force_n: Some(0.0), ..Fault::NONE }, Some(OperatorCommand::Arm));
    assert!(out.reply.is_some_and(|r| r.ok), "{:?}", out.reply);
    let out = rig.step(Fault { force_n: Some(0.0), ..Fault::NONE }, Some(OperatorCommand::Start));
    assert!(out.reply.is_some_and(|r| r.ok), "{:?}", out.reply);
    assert_eq!(rig.records.last().unwrap().phase, Phase::Approach);
}

#[test]
fn a_back_that_keeps_pressing_is_left_after_the_longest_release() {
    // Shutdown on top: the release still runs, and the daemon may exit only once it is over.
    let mut rig = mid_stroke();
    let (_, release_at) = pressed_stop(&mut rig);
    let at = ball(&rig, release_at - 1);
    let pressed = Fault { force_n: Some(PRESSED_N), shutdown: true, ..Fault::NONE };
    let mut done_at = None;
    for _ in 0..3000 {
        let out = rig.step(pressed, None);
        if out.shutdown_complete {
            done_at = Some(rig.records.len() - 1);
            break;
        }
    }
    let done_at = done_at.expect("the daemon may exit once the release is over");
    assert_eq!(rig.records[done_at].phase, Phase::Hold);
    assert!(rig.records[release_at..done_at].iter().any(|r| r.phase == Phase::Release));
    let (p, _) = ball(&rig, done_at);
    let d = (at.0 - p).dot(&at.1);
    let max = rig.cfg.control.release_max_m;
    println!("pressed for good: backed off {:.1} mm (release_max_m {:.0} mm)", d * 1e3, max * 1e3);
    // The target stops at release_max_m; the arm's own stop carries the ball on (≤ STOP_M).
    assert!(d >= max - 1e-3 && d <= max + STOP_M, "the whole release_max_m and its stop: {d}");
    for _ in 0..200 {
        rig.step(pressed, None);
    }
    assert!(rig.records[done_at..].iter().all(|r| r.phase == Phase::Hold), "one trip's distance is all");
    assert_within_limits(&rig.limits, &rig.commands);
}

#[test]
fn no_release_without_the_force_the_robot_or_the_setting() {
    // The robot not heard (a joint state too old, the force 30 N): the arm holds.
    let mut rig = mid_stroke();
    let stale = Fault { force_n: Some(PRESSED_N), robot_stale_s: Some(0.15), ..Fault::NONE };
    let out = rig.step(stale, None);
    assert_eq!(out.verdict.trip.map(|t| t.reason), Some(TripReason::RobotLinkLost));
    let trip = rig.commands.len() - 1;
    assert!(rig.run_until_with(stale, 1000, |r| r.phase == Phase::Hold));
    rig.run_until_with(stale, 200, |_| false);
    assert_stops_from(&rig, trip);
    // A stop off the limit (a lost match, 3 N of contact): it holds.
    let mut rig = mid_stroke();
    let trip = rig.commands.len();
    rig.run_until_with(Fault::LOW_FITNESS, 300, |_| false);
    assert!(
        rig.records[trip..].iter().all(|r| matches!(r.phase, Phase::Follow | Phase::Stopping | Phase::Hold))
    );
    // release_max_m = 0: it holds at 30 N.
    let mut rig = mid_stroke_with(ControlSection { release_max_m: 0.0, ..auto() });
    let (trip, _) = pressed_stop(&mut rig);
    rig.run_until_with(Fault { force_n: Some(PRESSED_N), ..Fault::NONE }, 300, |_| false);
    assert_stops_from(&rig, trip);
}

#[test]
fn the_link_lost_mid_release_brakes_at_once() {
    let mut rig = mid_stroke();
    let (_, release_at) = pressed_stop(&mut rig);
    let at = ball(&rig, release_at - 1);
    pressed_on(&mut rig, at, 40, Fault::NONE, |_| false);
    assert_eq!(rig.records.last().unwrap().phase, Phase::Release);
    let lost = rig.commands.len();
    let gone = Fault { robot_error: true, ..Fault::NONE };
    assert!(rig.run_until_with(gone, 1000, |r| r.phase == Phase::Hold));
    rig.run_until_with(gone, 100, |_| false);
    assert_stops_from(&rig, lost);
    assert_within_limits(&rig.limits, &rig.commands);
}

#[test]
fn the_release_allocates_nothing() {
    use crate::telemetry::record::CycleRecord;
    let mut rig = mid_stroke();
    let (_, release_at) = pressed_stop(&mut rig);
    assert_eq!(rig.records[release_at].phase, Phase::Release);
    // Stepped by hand, without the rig's recording (its Vecs grow): 30 N for good, so every
    // one of the 400 cycles releases, stops, or holds after the whole distance.
    let mut rec = CycleRecord::default();
    let (phases, allocs) = alloc_counter::count_in(|| {
        let mut releasing = 0;
        for _ in 0..400 {
            rig.step_unrecorded(PRESSED_N, &mut rec);
            releasing += usize::from(rec.phase == Phase::Release);
        }
        (releasing, rec.phase)
    });
    assert!(phases.0 > 100 && phases.1 == Phase::Hold, "{phases:?}");
    assert_eq!(allocs, 0, "allocations in 400 controller cycles of release and hold");
}
