use super::window::MissWindow;
use super::*;
use crate::Vector;
use nalgebra::{Isometry3, Matrix6, Translation3, UnitQuaternion, Vector6};

const CYCLE_NS: u64 = 10_000_000; // 100 Hz
const LATENCY_NS: u64 = 5_000_000;

/// Drives an interlock at 100 Hz with a fresh identity sample every cycle.
struct Harness {
    il: Interlock,
    now: u64,
    seq: u64,
}

impl Harness {
    fn new(cfg: InterlockConfig) -> Self {
        Self { il: Interlock::new(&cfg).unwrap(), now: 1_000_000_000, seq: 0 }
    }

    fn armed() -> Self {
        Self::armed_with(InterlockConfig::default())
    }

    fn armed_with(cfg: InterlockConfig) -> Self {
        let mut h = Self::new(cfg);
        h.healthy(50);
        h.il.rearm(h.now).unwrap();
        assert!(h.step(|_| {}).may_move);
        h
    }

    fn step(&mut self, fault: impl FnOnce(&mut CycleInputs)) -> Verdict {
        self.now += CYCLE_NS;
        self.seq += 1;
        let mut inp =
            CycleInputs::healthy(self.now, Some(TrackSample::identity(self.seq, self.now - LATENCY_NS)));
        fault(&mut inp);
        self.il.evaluate(&inp)
    }

    fn healthy(&mut self, n: usize) -> Verdict {
        let mut v = None;
        for _ in 0..n {
            v = Some(self.step(|_| {}));
        }
        v.unwrap()
    }
}

fn sample_mut(inp: &mut CycleInputs) -> &mut TrackSample {
    inp.sample.as_mut().unwrap()
}

/// Injects one fault into an armed interlock and checks the latched trip carries it.
fn trips(reason: TripReason, fault: impl FnOnce(&mut CycleInputs)) -> Trip {
    let mut h = Harness::armed();
    let v = h.step(fault);
    assert!(!v.may_move, "{reason:?} must stop the robot");
    assert!(v.tripped_now);
    let trip = v.trip.expect("latched");
    assert_eq!(trip.reason, reason, "failing mask {:#x}", v.failing);
    assert!(matches!(v.state, InterlockState::Tripped(t) if t.reason == reason && t.cycle == trip.cycle));
    assert_ne!(v.failing & reason.bit(), 0);
    assert_eq!(trip.seq, h.seq);
    trip
}

#[test]
fn starts_disarmed_and_never_moves_unarmed() {
    let mut h = Harness::new(InterlockConfig::default());
    let v = h.healthy(200);
    assert_eq!(v.state, InterlockState::Disarmed);
    assert!(!v.may_move && v.failing == 0 && v.trip.is_none());
}

#[test]
fn arming_needs_the_healthy_streak() {
    let mut h = Harness::new(InterlockConfig::default());
    h.healthy(49);
    assert_eq!(
        h.il.rearm(h.now),
        Err(RearmRefused::NotHealthyLongEnough { healthy_cycles: 49, required: 50 })
    );
    h.healthy(1);
    assert_eq!(h.il.rearm(h.now), Ok(()));
    assert!(h.step(|_| {}).may_move);
}

#[test]
fn every_flag_reason_trips_with_value_one() {
    type Fault = fn(&mut CycleInputs);
    let cases: [(TripReason, Fault); 8] = [
        (TripReason::IcpNonFinite, |i| sample_mut(i).finite = false),
        (TripReason::IkInfeasible, |i| i.ik_infeasible = true),
        (TripReason::JointLimit, |i| i.joint_limit = true),
        (TripReason::WorkspaceLimit, |i| i.workspace_limit = true),
        (TripReason::CameraLost, |i| i.camera_lost = true),
        (TripReason::RobotLinkLost, |i| i.robot_link_lost = true),
        (TripReason::OperatorStop, |i| i.operator_stop = true),
        (TripReason::Shutdown, |i| i.shutdown = true),
    ];
    for (reason, fault) in cases {
        let t = trips(reason, fault);
        assert_eq!((t.value, t.limit), (1.0, 0.0), "{reason:?}");
    }
}

#[test]
fn icp_at_its_cap_trips_only_when_it_persists() {
    let mut h = Harness::armed();
    // At the cap with the last update still moving the model by 5 mm (> the 2 mm default).
    let capped = |i: &mut CycleInputs| {
        let s = sample_mut(i);
        (s.converged, s.last_step_m) = (false, 0.005);
    };
    assert!(h.step(capped).may_move);
    assert!(h.step(capped).may_move);
    assert!(h.step(|_| {}).may_move, "a converged frame ends the run");
    assert!(h.step(capped).may_move && h.step(capped).may_move);
    let v = h.step(capped);
    let t = v.trip.expect("third capped frame in a row trips");
    assert_eq!((t.reason, t.value, t.limit), (TripReason::IcpNotConverged, 3.0, 3.0));
    // The same sample seen again in later cycles does not lengthen the run.
    let strict = InterlockConfig { max_unconverged_frames: 1, ..InterlockConfig::default() };
    let mut h = Harness::new(strict);
    h.healthy(50);
    h.il.rearm(h.now).unwrap();
    let t = h.step(capped).trip.expect("1 = stop on the first capped frame");
    assert_eq!((t.value, t.limit), (1.0, 1.0));
    assert!(Interlock::new(&InterlockConfig { max_unconverged_frames: 0, ..strict }).is_err());
    assert!(Interlock::new(&InterlockConfig { unconverged_step_m: -0.001, ..strict }).is_err());
    assert!(Interlock::new(&InterlockConfig { unconverged_step_m: f64::NAN, ..strict }).is_err());
}

#[test]
fn icp_at_its_cap_creeping_below_the_step_limit_is_settled() {
    // A twisting back: the rigid stage stops at the cap frame after frame with last updates of a
    // fraction of a millimetre (measured 0.2-1.1 mm) while the fit is good: never a trip.
    let mut h = Harness::armed();
    let creeping = |i: &mut CycleInputs| {
        let s = sample_mut(i);
        (s.converged, s.last_step_m) = (false, 0.0015);
    };
    for k in 0..20 {
        let v = h.step(creeping);
        assert!(v.may_move && v.trip.is_none(), "frame {k}: {v:?}");
    }
    // The limit is inclusive and configurable: a stricter one counts the same frames.
    let mut h =
        Harness::armed_with(InterlockConfig { unconverged_step_m: 0.001, ..InterlockConfig::default() });
    assert!(h.step(creeping).may_move && h.step(creeping).may_move);
    let t = h.step(creeping).trip.expect("1.5 mm > 1 mm: the third capped frame trips");
    assert_eq!(t.reason, TripReason::IcpNotConverged);
}

#[test]
fn numeric_reasons_carry_their_numbers() {
    let t = trips(TripReason::FitnessLow, |i| sample_mut(i).fitness = 0.31);
    assert_eq!((t.value, t.limit), (0.31, 0.4));
    let t = trips(TripReason::RmseHigh, |i| sample_mut(i).rmse_m = 0.02);
    assert_eq!((t.value, t.limit), (0.02, 0.012));
    let t = trips(TripReason::ContactForceHigh, |i| i.contact_force_n = 25.0);
    assert_eq!((t.value, t.limit), (25.0, 20.0));
    let t = trips(TripReason::ContactForceHigh, |i| i.contact_force_n = -25.0);
    assert_eq!(t.value, 25.0, "the magnitude is checked");
    let t = trips(TripReason::ClockBackwards, |i| i.now_ns -= 2 * CYCLE_NS);
    assert!((t.value + 0.01).abs() < 1e-12 && t.limit == 0.0, "{t:?}");
}

#[test]
fn fitness_at_the_gate_passes() {
    let mut h = Harness::armed();
    assert!(h.step(|i| sample_mut(i).fitness = 0.4).may_move);
    assert!(h.step(|i| sample_mut(i).rmse_m = 0.012).may_move);
    assert!(h.step(|i| i.contact_force_n = 20.0).may_move);
}

#[test]
fn the_fitness_gate_reads_the_configured_fitness() {
    let scores = |raw: f64, visible: f64| {
        move |i: &mut CycleInputs| {
            let s = sample_mut(i);
            (s.fitness, s.fitness_visible) = (raw, visible);
        }
    };
    // Raw (the default, the paper's Eq. 2): the visibility score is ignored.
    assert_eq!(InterlockConfig::default().fitness_gate, FitnessGate::Raw);
    let t = trips(TripReason::FitnessLow, scores(0.3, 0.9));
    assert_eq!((t.value, t.limit), (0.3, 0.4));
    assert!(Harness::armed().step(scores(0.9, 0.3)).may_move);
    // Visible: a hidden but tracked back (raw 0.3, visible 0.9) keeps moving; a lost track that
    // Eq. (2) misses (raw 0.9, visible 0.3) trips fitness_low with the visible score.
    let visible = InterlockConfig { fitness_gate: FitnessGate::Visible, ..InterlockConfig::default() };
    let mut h = Harness::armed_with(visible);
    let v = h.step(scores(0.3, 0.9));
    assert!(v.may_move && v.failing == 0, "{v:?}");
    let v = h.step(scores(0.9, 0.3));
    assert!(!v.may_move && v.tripped_now, "{v:?}");
    let t = v.trip.unwrap();
    assert_eq!((t.reason, t.value, t.limit), (TripReason::FitnessLow, 0.3, 0.4));
    // A NaN visibility score trips whichever gate is configured (it is checked as a number).
    for cfg in [InterlockConfig::default(), visible] {
        let v = Harness::armed_with(cfg).step(scores(0.9, f64::NAN));
        assert!(!v.may_move, "{cfg:?}");
        assert_ne!(v.failing & TripReason::IcpNonFinite.bit(), 0);
    }
}

#[test]
fn an_object_in_front_trips_above_its_share_only() {
    let share = |x: f64| move |i: &mut CycleInputs| sample_mut(i).front_share = x;
    // At or below the limit (default 0.10): moving.
    let mut h = Harness::armed();
    for x in [0.0, 0.05, 0.1] {
        let v = h.step(share(x));
        assert!(v.may_move && v.failing == 0, "{x}: {v:?}");
    }
    // Above it: trips with the share and the limit in the record.
    let t = trips(TripReason::ObjectInFront, share(0.11));
    assert_eq!((t.value, t.limit), (0.11, 0.1));
    let t = trips(TripReason::ObjectInFront, share(1.0));
    assert_eq!((t.value, t.limit), (1.0, 0.1));
    // The limit is the config's; 1 never trips (a share is at most 1).
    let strict = InterlockConfig { front_share_max: 0.05, ..InterlockConfig::default() };
    let v = Harness::armed_with(strict).step(share(0.06));
    assert_eq!(v.trip.map(|t| (t.reason, t.limit)), Some((TripReason::ObjectInFront, 0.05)));
    let off = InterlockConfig { front_share_max: 1.0, ..InterlockConfig::default() };
    assert!(Harness::armed_with(off).step(share(1.0)).may_move);
}

#[test]
fn depth_lost_over_most_of_the_back_trips_above_half_only() {
    let share = |x: f64| move |i: &mut CycleInputs| sample_mut(i).no_depth_share = x;
    // Up to the limit (0.5: half of the back without depth): moving.
    let mut h = Harness::armed();
    for x in [0.0, 0.05, 0.5] {
        let v = h.step(share(x));
        assert!(v.may_move && v.failing == 0, "{x}: {v:?}");
    }
    let t = trips(TripReason::DepthLost, share(0.88));
    assert_eq!((t.value, t.limit), (0.88, crate::depth_loss::NO_DEPTH_SHARE_MAX));
    // A NaN share is a number that is not one: named non-finite, its own gate failing too.
    let v = Harness::armed().step(share(f64::NAN));
    assert_eq!(v.trip.map(|t| t.reason), Some(TripReason::IcpNonFinite));
    assert_ne!(v.failing & TripReason::DepthLost.bit(), 0, "{:#x}", v.failing);
}

#[test]
fn lost_depth_is_named_before_the_slide_of_the_fit_on_its_remnant() {
    // The campaign's 99 % hole: ICP on 47 points slid 5 cm in one frame and its score fell:
    // the cause is named, not the jump nor the score.
    let mut h = Harness::armed();
    h.healthy(3);
    let jumped = h.step(|i| {
        let s = sample_mut(i);
        s.no_depth_share = 0.996;
        s.fitness = 0.0;
        s.fitness_visible = 0.0;
        s.transform = Isometry3::from_parts(Translation3::new(0.0, 0.0, 0.05), UnitQuaternion::identity());
    });
    assert!(jumped.tripped_now);
    assert_ne!(jumped.failing & TripReason::PoseJump.bit(), 0, "{:#x}", jumped.failing);
    assert_ne!(jumped.failing & TripReason::FitnessLow.bit(), 0, "{:#x}", jumped.failing);
    assert_eq!(jumped.trip.map(|t| t.reason), Some(TripReason::DepthLost));
}

#[test]
fn a_nan_front_share_trips_as_a_non_finite_sample() {
    // A NaN fails the share's own gate too, but a number that is not one is named first.
    let v = Harness::armed().step(|i| sample_mut(i).front_share = f64::NAN);
    assert!(!v.may_move && v.tripped_now);
    assert_eq!(v.trip.map(|t| t.reason), Some(TripReason::IcpNonFinite));
    assert_ne!(v.failing & TripReason::ObjectInFront.bit(), 0, "{:#x}", v.failing);
    for bad in [f64::INFINITY, -f64::INFINITY] {
        let v = Harness::armed().step(|i| sample_mut(i).front_share = bad);
        assert_eq!(v.trip.map(|t| t.reason), Some(TripReason::IcpNonFinite), "{bad}");
    }
}

#[test]
fn a_failing_fit_is_named_before_the_object_in_front() {
    // A sudden move toward the camera puts every point in front and fails the fit: the fit is
    // named. Each gate of the tracking group that fails with the share comes first.
    type Fault = fn(&mut CycleInputs);
    let cases: [(TripReason, Fault); 4] = [
        (TripReason::FitnessLow, |i| sample_mut(i).fitness = 0.1),
        (TripReason::RmseHigh, |i| sample_mut(i).rmse_m = 0.02),
        (TripReason::IcpNonFinite, |i| sample_mut(i).finite = false),
        (TripReason::ContactForceHigh, |i| i.contact_force_n = 30.0),
    ];
    for (reason, fault) in cases {
        let v = Harness::armed().step(|i| {
            fault(i);
            sample_mut(i).front_share = 0.9;
        });
        assert_eq!(v.trip.map(|t| t.reason), Some(reason), "{:#x}", v.failing);
        assert_ne!(v.failing & TripReason::ObjectInFront.bit(), 0);
    }
    let mask = TripReason::ObjectInFront.bit() | TripReason::RmseHigh.bit();
    assert_eq!(TripReason::first_in(mask), Some(TripReason::RmseHigh));
    assert_eq!(TripReason::first_in(TripReason::ObjectInFront.bit()), Some(TripReason::ObjectInFront));
}

#[test]
fn a_rejected_sample_is_named_before_the_target_it_made() {
    // The cycle's target is computed from the cycle's sample: a jump that the pose gate rejects
    // also puts the target out of reach; the jump is named (the campaign's sudden_move seed
    // 182138 was named ik_infeasible). With the tracking healthy, the target's failure is named.
    type Fault = fn(&mut CycleInputs);
    let tracking: [(TripReason, Fault); 4] = [
        (TripReason::FitnessLow, |i| sample_mut(i).fitness = 0.1),
        (TripReason::RmseHigh, |i| sample_mut(i).rmse_m = 0.02),
        (TripReason::IcpNonFinite, |i| sample_mut(i).finite = false),
        (TripReason::ObjectInFront, |i| sample_mut(i).front_share = 0.9),
    ];
    let target: [(TripReason, Fault); 2] = [
        (TripReason::IkInfeasible, |i| i.ik_infeasible = true),
        (TripReason::WorkspaceLimit, |i| i.workspace_limit = true),
    ];
    for (reason, fault) in tracking {
        for (symptom, target_fault) in target {
            let v = Harness::armed().step(|i| {
                fault(i);
                target_fault(i);
            });
            assert_eq!(v.trip.map(|t| t.reason), Some(reason), "{:#x}", v.failing);
            assert_ne!(v.failing & symptom.bit(), 0);
            let alone = Harness::armed().step(target_fault);
            assert_eq!(alone.trip.map(|t| t.reason), Some(symptom));
        }
    }
    // The robot's measured state and the force stay before the tracking.
    let v = Harness::armed().step(|i| {
        i.joint_limit = true;
        sample_mut(i).fitness = 0.1;
    });
    assert_eq!(v.trip.map(|t| t.reason), Some(TripReason::JointLimit));
    assert_eq!(TripReason::PRIORITY.last(), Some(&TripReason::IkInfeasible));
}

#[test]
fn stale_when_the_tracker_stops() {
    let mut h = Harness::armed();
    let mut cycles = 0;
    let v = loop {
        cycles += 1;
        let v = h.step(|i| i.sample = None);
        if !v.may_move {
            break v;
        }
    };
    let t = v.trip.unwrap();
    assert_eq!(t.reason, TripReason::FrameStale);
    assert!(t.value > 0.2 && t.value <= 0.2 + 1e-9 + CYCLE_NS as f64 * 1e-9, "{t:?}");
    assert_eq!(t.limit, 0.2);
    assert_eq!(cycles, 20, "0.2 s at 100 Hz, counting the 5 ms capture latency");
}

#[test]
fn stale_when_no_sample_ever_arrived() {
    let mut il = Interlock::new(&InterlockConfig::default()).unwrap();
    let v = il.evaluate(&CycleInputs::healthy(1, None));
    assert_eq!(v.failing, TripReason::FrameStale.bit());
    let t = v.first_failing.unwrap();
    assert_eq!((t.reason, t.value, t.seq), (TripReason::FrameStale, f64::INFINITY, NO_SEQ));
    assert!(!v.may_move);
    assert!(matches!(il.rearm(1), Err(RearmRefused::StillFailing(_))));
}

#[test]
fn latch_holds_on_healthy_inputs_and_keeps_the_first_trip() {
    let mut h = Harness::armed();
    let first = h.step(|i| sample_mut(i).fitness = 0.31).trip.unwrap();
    let v = h.step(|i| i.contact_force_n = 30.0);
    assert_eq!(v.trip, Some(first), "a later failure does not overwrite the first trip");
    assert_eq!(v.failing, TripReason::ContactForceHigh.bit());
    assert_eq!(v.first_failing.unwrap().reason, TripReason::ContactForceHigh);
    assert!(!v.tripped_now);
    let v = h.healthy(100);
    assert!(!v.may_move && v.failing == 0);
    assert_eq!(v.state, InterlockState::Tripped(first));
    assert_eq!(h.il.tripped_cycles(), 102);
    assert_eq!(h.il.failing_since_trip(), TripReason::FitnessLow.bit() | TripReason::ContactForceHigh.bit());
}

#[test]
fn rearm_refused_while_failing_and_before_the_streak_then_accepted() {
    let mut h = Harness::armed();
    h.step(|i| i.joint_limit = true);
    assert_eq!(h.il.rearm(h.now), Err(RearmRefused::StillFailing(TripReason::JointLimit.bit())));
    h.healthy(10);
    assert_eq!(
        h.il.rearm(h.now),
        Err(RearmRefused::NotHealthyLongEnough { healthy_cycles: 10, required: 50 })
    );
    h.step(|i| i.joint_limit = true); // the streak restarts
    h.healthy(49);
    assert!(matches!(h.il.rearm(h.now), Err(RearmRefused::NotHealthyLongEnough { healthy_cycles: 49, .. })));
    h.healthy(1);
    assert_eq!(
        h.il.rearm(h.now + 1_000_000_000),
        Err(RearmRefused::NoRecentEvaluation { age_ns: 1_000_000_000 })
    );
    assert_eq!(h.il.rearm(h.now), Ok(()));
    let v = h.step(|_| {});
    assert!(v.may_move && v.trip.is_none() && v.state == InterlockState::Armed);
    assert_eq!(h.il.tripped_cycles(), 0);
}

#[test]
fn shutdown_never_rearms() {
    let mut h = Harness::armed();
    h.step(|i| i.shutdown = true);
    h.healthy(500);
    assert_eq!(h.il.rearm(h.now), Err(RearmRefused::ShutdownLatched));
    // Also from Disarmed: a shutdown signal trips and latches even before arming.
    let mut h = Harness::new(InterlockConfig::default());
    let v = h.step(|i| i.shutdown = true);
    assert_eq!(v.trip.unwrap().reason, TripReason::Shutdown);
    h.healthy(100);
    assert_eq!(h.il.rearm(h.now), Err(RearmRefused::ShutdownLatched));
}

#[test]
fn disarmed_failures_are_reported_but_do_not_latch() {
    let mut h = Harness::new(InterlockConfig::default());
    let v = h.step(|i| i.operator_stop = true);
    assert_eq!(v.state, InterlockState::Disarmed);
    assert_eq!(v.failing, TripReason::OperatorStop.bit());
    h.healthy(50);
    assert_eq!(h.il.rearm(h.now), Ok(()));
    h.il.disarm();
    assert!(!h.step(|_| {}).may_move);
}

#[test]
fn nan_anywhere_trips() {
    type Fault = fn(&mut CycleInputs);
    let cases: [Fault; 7] = [
        |i| sample_mut(i).fitness = f64::NAN,
        |i| sample_mut(i).rmse_m = f64::NAN,
        |i| sample_mut(i).transform.translation.x = f64::NAN,
        |i| sample_mut(i).transform.translation.z = f64::INFINITY,
        |i| {
            sample_mut(i).transform.rotation =
                UnitQuaternion::new_unchecked(nalgebra::Quaternion::new(f64::NAN, 0.0, 0.0, 0.0))
        },
        |i| {
            sample_mut(i).transform.rotation =
                UnitQuaternion::new_unchecked(nalgebra::Quaternion::new(1.1, 0.0, 0.0, 0.0))
        },
        |i| i.contact_force_n = f64::NAN,
    ];
    for (k, fault) in cases.into_iter().enumerate() {
        let mut h = Harness::armed();
        let v = h.step(fault);
        assert!(!v.may_move, "case {k}");
        let r = v.trip.unwrap().reason;
        let expect = if k == 6 { TripReason::ContactForceHigh } else { TripReason::IcpNonFinite };
        assert_eq!(r, expect, "case {k}: mask {:#x}", v.failing);
    }
    let t = trips(TripReason::ContactForceHigh, |i| i.contact_force_n = f64::NAN);
    assert!(t.value.is_nan());
}

#[test]
fn deadline_budget_is_a_sliding_window() {
    let cfg = InterlockConfig::default(); // 5 misses allowed in 100 cycles
    let mut h = Harness::new(cfg);
    h.healthy(50);
    h.il.rearm(h.now).unwrap();
    for _ in 0..5 {
        assert!(h.step(|i| i.deadline_misses = 1).may_move, "within the budget");
        h.healthy(10);
    }
    let v = h.step(|i| i.deadline_misses = 1);
    let t = v.trip.unwrap();
    assert_eq!((t.reason, t.value, t.limit), (TripReason::DeadlineOverrun, 6.0, 5.0));
    // The failure clears once the first miss slides out of the window (100 cycles after it).
    let mut cleared_after = 0;
    while h.step(|_| {}).failing != 0 {
        cleared_after += 1;
    }
    assert_eq!(cleared_after, 100 - 5 * 11 - 1, "cycles until the first miss leaves the window");
    // Spread-out misses never trip.
    let mut h = Harness::armed();
    for k in 0..1000 {
        assert!(h.step(|i| i.deadline_misses = u32::from(k % 21 == 0)).may_move);
    }
}

#[test]
fn a_stall_of_several_periods_counts_each_skipped_deadline() {
    // 100 Hz: a 20 ms stall skips 2 grid points, 50 ms 5 (the budget), 150 ms 15.
    for (skipped, trips) in [(2, false), (5, false), (15, true)] {
        let mut h = Harness::armed();
        let v = h.step(|i| i.deadline_misses = skipped);
        assert_eq!(v.may_move, !trips, "{skipped} skipped deadlines");
        assert_eq!(h.il.deadline_misses(), skipped);
        if trips {
            let t = v.trip.unwrap();
            assert_eq!((t.reason, t.value, t.limit), (TripReason::DeadlineOverrun, 15.0, 5.0));
        }
    }
    // A stall longer than the window fills it, no more.
    let mut w = MissWindow::new(100);
    assert_eq!(w.push_misses(10_000), 100);
    assert_eq!(w.push_misses(0), 99);
}

#[test]
fn miss_window_counts_exactly() {
    let mut w = MissWindow::new(3);
    assert_eq!([w.push(true), w.push(true), w.push(false), w.push(false), w.push(false)], [1, 2, 2, 1, 0]);
    let mut w = MissWindow::new(1024);
    for k in 0..5000 {
        w.push(k % 2 == 0);
    }
    assert_eq!(w.misses(), 512);
}

/// A sample rotated by `deg` about `axis` through the point `pivot`, captured at `t_ns`.
fn rotated(seq: u64, t_ns: u64, deg: f64, pivot: Point) -> TrackSample {
    let r = UnitQuaternion::from_axis_angle(&Vector::y_axis(), deg.to_radians());
    let t = Translation3::from(pivot.coords - r * pivot.coords);
    TrackSample { transform: Isometry3::from_parts(t, r), ..TrackSample::identity(seq, t_ns) }
}

#[test]
fn pose_jump_maths() {
    let dt = 33_333_333;
    let on_back = Point::new(0.0, 0.0, 1.0);
    let a = TrackSample::identity(1, 0);
    let m = motion(&a, &rotated(2, dt, 10.0, on_back), &on_back);
    assert!((m.angular_speed_deg_s - 300.0).abs() < 1e-3 && m.speed_m_s < 1e-9, "{m:?}");
    assert!(checks::pose_jump(&m, 0.5, 90.0, 5.0).is_some());
    let m = motion(&a, &rotated(2, dt, 0.5, on_back), &on_back);
    assert!((m.angular_speed_deg_s - 15.0).abs() < 1e-3);
    assert!(checks::pose_jump(&m, 0.5, 90.0, 5.0).is_none());
    // About the camera origin the back (1 m away) also translates: 2·sin(5°) m in 33 ms.
    let m = motion(&a, &rotated(2, dt, 10.0, Point::origin()), &on_back);
    assert!((m.speed_m_s - 2.0 * 5f64.to_radians().sin() * 30.0).abs() < 1e-6, "{m:?}");
    // Pure translation: 2 cm in a frame is 0.6 m/s (trips), 1 cm is 0.3 m/s (passes).
    let moved = |d: f64| TrackSample {
        transform: Isometry3::translation(d, 0.0, 0.0),
        ..TrackSample::identity(2, dt)
    };
    let f = checks::pose_jump(&motion(&a, &moved(0.02), &on_back), 0.5, 90.0, 5.0).unwrap();
    assert!((f.value - 0.6).abs() < 1e-6 && f.limit == 0.5);
    assert!(checks::pose_jump(&motion(&a, &moved(0.01), &on_back), 0.5, 90.0, 5.0).is_none());
    // Small-angle accuracy of the angle formula.
    let q = UnitQuaternion::from_axis_angle(&Vector::x_axis(), 1e-7);
    assert!((rotation_angle(&q) - 1e-7).abs() < 1e-15);
}

#[test]
fn the_pose_gate_allows_the_noise_the_covariances_predict_and_no_more() {
    let dt = 33_333_333;
    let on_back = Point::new(0.0, 0.0, 1.0);
    // 1° σ about y (a cylinder's weak axis), 0.1 mm σ in translation, pivot at the back.
    let cov = |s: TrackSample| {
        let d = [1e-10, 1f64.to_radians().powi(2), 1e-10, 1e-8, 1e-8, 1e-8];
        TrackSample { covariance: Some(Matrix6::from_diagonal(&Vector6::from(d))), pivot: on_back, ..s }
    };
    let a = cov(TrackSample::identity(1, 0));
    // A 4° turn in a frame (120 °/s) about the weak axis: σ of the difference √2°, 5σ over dt
    // adds 212 °/s, capped at 90: the limit is 180 °/s and 4° passes; without covariances it trips.
    let jitter = cov(rotated(2, dt, 4.0, on_back));
    let m = motion(&a, &jitter, &on_back);
    assert!((m.turned_sigma_deg - 2f64.sqrt()).abs() < 1e-9, "{m:?}");
    assert!(checks::pose_jump(&m, 0.5, 90.0, 5.0).is_none());
    assert!(checks::pose_jump(&m, 0.5, 90.0, 0.0).is_some());
    let bare = motion(&TrackSample::identity(1, 0), &rotated(2, dt, 4.0, on_back), &on_back);
    assert!(checks::pose_jump(&bare, 0.5, 90.0, 5.0).is_some());
    // 7° (210 °/s) is beyond the doubled limit, whatever the noise.
    let f = checks::pose_jump(&motion(&a, &cov(rotated(2, dt, 7.0, on_back)), &on_back), 0.5, 90.0, 5.0);
    assert_eq!(f.map(|f| f.limit), Some(180.0));
    // The same turn about a well-pinned axis (x: σ 1e-5 rad) is allowed 0.12 °/s of noise.
    let about_x = TrackSample {
        transform: Isometry3::rotation(Vector::x() * 4f64.to_radians()),
        ..cov(TrackSample::identity(2, dt))
    };
    let m = motion(&a, &about_x, &Point::origin());
    let f = checks::pose_jump(&m, 0.5, 90.0, 5.0).unwrap();
    assert!(f.limit < 90.2, "{f:?}");
    // A 2 cm jump in a frame (0.6 m/s) trips at the physical limit whatever the noise: the
    // translation is allowed none.
    let moved = TrackSample {
        transform: Isometry3::translation(0.02, 0.0, 0.0),
        ..cov(TrackSample::identity(2, dt))
    };
    let m = motion(&a, &moved, &on_back);
    assert!((m.moved_sigma_m - 2f64.sqrt() * 1e-4).abs() < 1e-9, "{m:?}");
    assert_eq!(checks::pose_jump(&m, 0.5, 90.0, 5.0).map(|f| f.limit), Some(0.5));
}

#[test]
fn pose_jump_trips_through_evaluate_and_needs_two_samples() {
    let mut h = Harness::armed();
    let (seq, now) = (h.seq + 1, h.now + 33_333_333);
    let s = rotated(seq, now - LATENCY_NS, 10.0, Point::new(0.0, 0.0, 1.0));
    let v = h.il.evaluate(&CycleInputs::healthy(now, Some(s)));
    let t = v.trip.unwrap();
    assert_eq!(t.reason, TripReason::PoseJump);
    assert!(t.value > 200.0 && t.limit == 90.0, "deg/s: {t:?}");
    // The very first sample has nothing to jump from.
    let mut il = Interlock::new(&InterlockConfig::default()).unwrap();
    let v = il.evaluate(&CycleInputs::healthy(10, Some(rotated(1, 5, 90.0, Point::origin()))));
    assert_eq!(v.failing, 0);
}

#[test]
fn non_increasing_capture_time_between_distinct_samples_trips() {
    let mut h = Harness::armed();
    let prev_t = h.now - LATENCY_NS;
    let v = h.step(|i| sample_mut(i).t_capture_ns = prev_t);
    let t = v.trip.unwrap();
    assert_eq!((t.reason, t.value, t.limit), (TripReason::ClockBackwards, 0.0, 0.0));
    // A capture time in the future is a clock fault too.
    let t = trips(TripReason::ClockBackwards, |i| sample_mut(i).t_capture_ns = i.now_ns + 1);
    assert!(t.value < 0.0);
}

#[test]
fn older_or_repeated_samples_are_ignored() {
    let mut h = Harness::armed();
    let newest = *h.il.newest_sample().unwrap();
    let old = TrackSample { fitness: 0.0, ..TrackSample::identity(newest.seq - 1, 0) };
    let v = h.il.evaluate(&CycleInputs::healthy(h.now + CYCLE_NS, Some(old)));
    assert!(v.may_move);
    assert_eq!(h.il.newest_sample(), Some(&newest));
}

#[test]
fn config_keys_are_named() {
    let bad = |c: InterlockConfig| match c.validate() {
        Err(Error::InvalidConfig { key, .. }) => key,
        other => panic!("{other:?}"),
    };
    let d = InterlockConfig::default();
    assert!(d.validate().is_ok());
    assert_eq!(bad(InterlockConfig { fitness_min: 1.5, ..d }), "interlock.fitness_min");
    assert_eq!(bad(InterlockConfig { fitness_min: f64::NAN, ..d }), "interlock.fitness_min");
    assert_eq!(bad(InterlockConfig { rmse_max_m: 0.0, ..d }), "interlock.rmse_max_m");
    assert_eq!(bad(InterlockConfig { stale_max_s: 5.0, ..d }), "interlock.stale_max_s");
    assert_eq!(bad(InterlockConfig { max_speed_m_s: -1.0, ..d }), "interlock.max_speed_m_s");
    assert_eq!(
        bad(InterlockConfig { max_angular_speed_deg_s: 0.0, ..d }),
        "interlock.max_angular_speed_deg_s"
    );
    assert_eq!(bad(InterlockConfig { contact_force_max_n: 1e3, ..d }), "interlock.contact_force_max_n");
    assert_eq!(bad(InterlockConfig { deadline_window: 2048, ..d }), "interlock.deadline_window");
    assert_eq!(
        bad(InterlockConfig { deadline_overrun_budget: 100, ..d }),
        "interlock.deadline_overrun_budget"
    );
    assert_eq!(bad(InterlockConfig { rearm_healthy_cycles: 0, ..d }), "interlock.rearm_healthy_cycles");
    for x in [-0.01, 1.01, f64::NAN] {
        assert_eq!(bad(InterlockConfig { front_share_max: x, ..d }), "interlock.front_share_max", "{x}");
    }
    for x in [0.0, 1.0] {
        assert!(InterlockConfig { front_share_max: x, ..d }.validate().is_ok(), "{x}");
    }
    assert!(Interlock::new(&InterlockConfig { fitness_min: 2.0, ..d }).is_err());
}

#[test]
fn reason_codes_are_stable() {
    let codes: Vec<u16> = TripReason::ALL.iter().map(|r| r.code()).collect();
    assert_eq!(codes, (1..=19).collect::<Vec<u16>>());
    assert_eq!(TripReason::FitnessLow.code(), 1);
    assert_eq!(TripReason::Shutdown.code(), 15);
    assert_eq!(TripReason::ClockBackwards.code(), 16);
    for r in TripReason::ALL {
        assert_eq!(TripReason::from_code(r.code()), Some(r));
        assert_eq!(TripReason::PRIORITY.iter().filter(|p| **p == r).count(), 1, "priority is a permutation");
    }
    assert_eq!(TripReason::from_code(0), None);
    assert_eq!(TripReason::MotionInfeasible.code(), 17);
    assert_eq!(TripReason::ObjectInFront.code(), 18);
    assert_eq!(TripReason::ObjectInFront.name(), "object_in_front");
    assert_eq!(TripReason::DepthLost.code(), 19);
    assert_eq!(TripReason::DepthLost.name(), "depth_lost");
    assert_eq!(TripReason::from_code(20), None);
    let mask = TripReason::FitnessLow.bit() | TripReason::CameraLost.bit();
    assert_eq!(TripReason::first_in(mask), Some(TripReason::CameraLost));
    assert_eq!(TripReason::iter_mask(mask).count(), 2);
}
