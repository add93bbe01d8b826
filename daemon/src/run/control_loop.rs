//! The control thread: absolute-time wake-ups on CLOCK_MONOTONIC, one [`Controller`] step per
//! cycle, the command to the robot, a telemetry record out. It never blocks on another thread:
//! every exchange is a pop or a push on a bounded lock-free queue, and nothing here allocates
//! or formats after warm-up.

use crate::control::{ControlInputs, Controller};
use crate::motion::JointLimits;
use crate::pipeline::track::{CameraPose, CameraPoseQueue};
use crate::pipeline::{FramePool, SampleQueue, TrackedFrame};
use crate::robot::{DOF, JointCommand, RobotBackend};
use crate::rt::PeriodicTimer;
use crate::rt::periodic::now_ns;
use crate::rt::watchdog::ControlHealth;
use crate::sim_world::PathTruth;
use crate::telemetry::record::{CommandReply, CommandRequest, CycleRecord, Phase};
use crossbeam::queue::ArrayQueue;
use rt_core::Real;
use std::sync::atomic::{AtomicBool, Ordering};

/// Queues and flags the control thread shares.
pub struct ControlLinks<'a> {
    /// Tracker → control.
    pub samples: &'a SampleQueue,
    /// The frame pool (counters, camera health).
    pub pool: &'a FramePool,
    /// Control → telemetry.
    pub records: &'a ArrayQueue<CycleRecord>,
    /// Telemetry → control.
    pub commands: &'a ArrayQueue<CommandRequest>,
    /// Control → telemetry.
    pub replies: &'a ArrayQueue<CommandReply>,
    /// Set by the signal handler.
    pub shutdown: &'a AtomicBool,
    /// Health for the systemd watchdog.
    pub health: &'a ControlHealth,
    /// Control → tracker: where the camera is.
    pub camera_poses: &'a CameraPoseQueue,
}

/// What the loop measured, for the run's summary (all bounded scalars).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct LoopStats {
    /// Cycles run.
    pub cycles: u64,
    /// Cycles that started a period or more late or finished after the next wake-up was due.
    pub deadline_misses: u64,
    /// Wake-ups skipped because a cycle overran by more than a period.
    pub skipped: u64,
    /// Worst wake-up latency (ns).
    pub max_wake_latency_ns: i64,
    /// Worst compute time of a cycle (ns).
    pub max_compute_ns: u64,
    /// Largest |v|/v_max, |a|/a_max and |jerk|/j_max over all commands and joints (jerk by
    /// finite differences of the commanded accelerations).
    pub max_velocity_ratio: Real,
    /// See `max_velocity_ratio`.
    pub max_acceleration_ratio: Real,
    /// See `max_velocity_ratio`.
    pub max_jerk_ratio: Real,
    /// Follow-phase distance of the commanded ball from the true moving path (simulator only):
    /// max and mean (m), and the number of cycles measured.
    pub truth_max_m: Real,
    /// See `truth_max_m`.
    pub truth_sum_m: Real,
    /// See `truth_max_m`.
    pub truth_cycles: u64,
    /// Follow-phase distance of the commanded ball from the true path curve (nearest point,
    /// whatever the lag along it): max and sum (m), over `truth_cycles`.
    pub path_max_m: Real,
    /// See `path_max_m`.
    pub path_sum_m: Real,
    /// Largest contact force seen (N).
    pub max_force_n: Real,
    /// Robot commands the backend refused.
    pub send_errors: u64,
    /// The phase the loop ended in.
    pub final_phase: Phase,
    /// The last record (the latched trip, counters).
    pub last: CycleRecord,
    /// A stroke reached Done.
    pub completed: bool,
    /// How the loop ended.
    pub ended_by: LoopEnd,
    /// Allocations on the control thread after [`WARM_UP_CYCLES`] (with an allocation probe).
    pub allocations_after_warm_up: Option<usize>,
}

/// How the loop decides to end.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LoopExit {
    /// Keep running after a completed stroke (the service); false = end at Done (a run).
    pub continuous: bool,
    /// End after this many seconds whatever the state (through the same stop).
    pub max_seconds: Option<Real>,
    /// A one-shot run (not `continuous`) ends once the robot has held this long on a latched
    /// stop nobody re-armed (`control.trip_exit_s`); None = wait for the operator.
    pub trip_exit_s: Option<Real>,
}

/// Why the control loop ended (the summary's `ended_by`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum LoopEnd {
    /// The stroke reached Done (a one-shot run).
    #[default]
    Done,
    /// SIGTERM/SIGINT: the shutdown stop completed.
    Signal,
    /// `--max-seconds` ran out: the shutdown stop completed.
    MaxSeconds,
    /// A one-shot run held on a latched stop for `control.trip_exit_s` without a re-arm.
    TripNotRearmed,
}

impl LoopEnd {
    /// Stable name (the summary's `ended_by`).
    pub fn name(self) -> &'static str {
        match self {
            LoopEnd::Done => "done",
            LoopEnd::Signal => "signal",
            LoopEnd::MaxSeconds => "max_seconds",
            LoopEnd::TripNotRearmed => "trip_not_rearmed",
        }
    }
}

/// Whether a one-shot run has held on a latched stop for `exit.trip_exit_s` (s): `held_since`
/// is when the present Hold began (ns), kept here; any other phase clears it.
fn trip_exit_due(exit: &LoopExit, phase: Phase, now_ns: u64, held_since: &mut Option<u64>) -> bool {
    if phase != Phase::Hold || exit.continuous {
        *held_since = None;
        return false;
    }
    let since = *held_since.get_or_insert(now_ns);
    exit.trip_exit_s.is_some_and(|s| now_ns.saturating_sub(since) as Real * 1e-9 >= s)
}

/// The loop's fixed parameters.
#[derive(Debug, Clone, Copy)]
pub struct LoopParams {
    /// Control period (ns).
    pub period_ns: u64,
    /// No frame for this long = camera lost (s).
    pub camera_timeout_s: Real,
    /// Joint limits (for the stats' limit ratios).
    pub limits: JointLimits,
    /// When to end.
    pub exit: LoopExit,
    /// Per-thread allocation counter (tests).
    pub alloc_probe: Option<crate::run::AllocProbe>,
}

/// Cycles after which the loop counts as warmed up (allocation accounting starts).
pub const WARM_UP_CYCLES: u64 = 100;

/// Runs the loop until shutdown completes, the stroke is done (unless continuous), or the
/// time limit (which acts as a shutdown: the jerk-limited stop first).
pub fn run_control(
    ctl: &mut Controller,
    robot: &mut dyn RobotBackend,
    links: &ControlLinks<'_>,
    params: &LoopParams,
    truth: Option<&PathTruth>,
) -> LoopStats {
    let (period_ns, camera_timeout_s, limits, exit) =
        (params.period_ns, params.camera_timeout_s, &params.limits, params.exit);
    let mut allocs_at_warm_up = None;
    let mut timer = match PeriodicTimer::new(period_ns) {
        Ok(t) => t,
        Err(_) => return LoopStats::default(),
    };
    let t_start = now_ns();
    let mut stats = LoopStats::default();
    let mut rec = CycleRecord::default();
    let mut prev: Option<JointCommand> = None;
    let dt = period_ns as Real * 1e-9;
    let mut held_since = None;
    let mut timed_out_once = false;
    loop {
        // Lateness against the deadline slept to (as cyclictest measures it): `Wake::latency_ns`
        // is counted from the grid point served, which hides an overrun of more than a period.
        let deadline = timer.next_deadline_ns();
        let wake = timer.wait();
        let lateness_ns = (i128::from(wake.woke_ns) - i128::from(deadline)) as i64;
        let now = wake.woke_ns;
        let mut newest: Option<TrackedFrame> = None;
        while let Some(s) = links.samples.pop() {
            newest = Some(s);
        }
        let last_frame = links.pool.last_frame_ns.load(Ordering::Acquire);
        let camera_lost = links.pool.camera_failed.load(Ordering::Acquire)
            || links.pool.camera_frozen.load(Ordering::Acquire)
            || now.saturating_sub(last_frame) as Real * 1e-9 > camera_timeout_s;
        let timed_out = exit.max_seconds.is_some_and(|m| now.saturating_sub(t_start) as Real * 1e-9 > m);
        timed_out_once |= timed_out;
        let shutdown = links.shutdown.load(Ordering::Acquire) || timed_out;
        let inputs = ControlInputs {
            now_ns: now,
            state: robot.read_state(now),
            sample: newest.map(|f| f.sample),
            frame: newest.map(|f| f.record),
            deadline_misses: wake.missed,
            camera_lost,
            shutdown,
            command: links.commands.pop(),
        };
        rec.frames_captured_total = links.pool.captured.load(Ordering::Relaxed);
        rec.frames_dropped_total = links.pool.dropped.load(Ordering::Relaxed);
        let out = ctl.step(&inputs, &mut rec);
        if robot.send(now, &out.command).is_err() {
            stats.send_errors += 1;
        }
        if let Some(r) = out.reply {
            let _ = links.replies.force_push(r);
        }
        let done_ns = now_ns();
        let overran = timer.finish(done_ns);
        // This cycle missed a deadline: it started a period or more late, or overran.
        let missed = overran || wake.missed > 0;
        rec.scheduled_ns = deadline;
        rec.wake_latency_ns = lateness_ns;
        rec.compute_ns = done_ns.saturating_sub(now);
        rec.deadline_missed = missed;
        let _ = links.records.force_push(rec);
        let _ = links.camera_poses.force_push(CameraPose {
            t_ns: now,
            world_from_cam: ctl.camera_pose(),
            joints: ctl.measured_joints(),
        });
        // A stalled or overrunning cycle is not healthy: the watchdog is not fed on it.
        links.health.record(done_ns, !missed, ctl.deadline_budget_ok());

        account(&mut stats, &rec, &out.command, prev.as_ref(), limits, dt, wake.skipped);
        if let (Some(t), Phase::Follow) = (truth, rec.phase) {
            let f = t.follow_error(&out.command.position, &ctl.ball_in_hand(), rec.s_m, now);
            let (d, e) = (f.to_path_m, f.to_centre_m);
            stats.path_max_m = stats.path_max_m.max(d);
            stats.path_sum_m += d;
            stats.truth_max_m = stats.truth_max_m.max(e);
            stats.truth_sum_m += e;
            stats.truth_cycles += 1;
        }
        prev = Some(out.command);
        if let Some(p) = params.alloc_probe
            && stats.cycles == WARM_UP_CYCLES
        {
            allocs_at_warm_up = Some(p());
        }
        stats.completed |= rec.phase == Phase::Done;
        if out.shutdown_complete {
            stats.ended_by = if timed_out_once { LoopEnd::MaxSeconds } else { LoopEnd::Signal };
            break;
        }
        if !exit.continuous && rec.phase == Phase::Done {
            stats.ended_by = LoopEnd::Done;
            break;
        }
        if trip_exit_due(&exit, rec.phase, now, &mut held_since) {
            stats.ended_by = LoopEnd::TripNotRearmed;
            break;
        }
    }
    if let (Some(p), Some(a)) = (params.alloc_probe, allocs_at_warm_up) {
        stats.allocations_after_warm_up = Some(p() - a);
    }
    stats.final_phase = rec.phase;
    stats.last = rec;
    stats
}

/// Folds one cycle into the stats.
fn account(
    stats: &mut LoopStats,
    rec: &CycleRecord,
    cmd: &JointCommand,
    prev: Option<&JointCommand>,
    limits: &JointLimits,
    dt: Real,
    skipped: u64,
) {
    stats.cycles += 1;
    stats.deadline_misses += u64::from(rec.deadline_missed);
    stats.skipped += skipped;
    stats.max_wake_latency_ns = stats.max_wake_latency_ns.max(rec.wake_latency_ns);
    stats.max_compute_ns = stats.max_compute_ns.max(rec.compute_ns);
    stats.max_force_n = stats.max_force_n.max(rec.contact_force_n);
    for k in 0..DOF {
        stats.max_velocity_ratio = stats.max_velocity_ratio.max(cmd.velocity[k].abs() / limits.velocity[k]);
        stats.max_acceleration_ratio =
            stats.max_acceleration_ratio.max(cmd.acceleration[k].abs() / limits.acceleration[k]);
        if let Some(p) = prev {
            let jerk = (cmd.acceleration[k] - p.acceleration[k]) / dt;
            stats.max_jerk_ratio = stats.max_jerk_ratio.max(jerk.abs() / limits.jerk[k]);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const S: u64 = 1_000_000_000;

    fn exit(continuous: bool, trip_exit_s: Option<Real>) -> LoopExit {
        LoopExit { continuous, max_seconds: None, trip_exit_s }
    }

    #[test]
    fn a_one_shot_run_ends_after_holding_on_a_stop_for_the_bound_and_not_before() {
        let e = exit(false, Some(3.0));
        let mut since = None;
        assert!(!trip_exit_due(&e, Phase::Stopping, 0, &mut since), "braking, not held");
        assert!(!trip_exit_due(&e, Phase::Hold, S, &mut since), "held from 1 s");
        assert!(!trip_exit_due(&e, Phase::Hold, 3 * S, &mut since), "2 s held");
        assert!(trip_exit_due(&e, Phase::Hold, 4 * S, &mut since), "3 s held");
        // A re-arm (any phase but Hold) clears it: the next Hold counts from its own start.
        assert!(!trip_exit_due(&e, Phase::Approach, 5 * S, &mut since));
        assert!(!trip_exit_due(&e, Phase::Hold, 6 * S, &mut since));
        assert!(!trip_exit_due(&e, Phase::Hold, 8 * S, &mut since));
        assert!(trip_exit_due(&e, Phase::Hold, 9 * S, &mut since));
    }

    #[test]
    fn the_service_and_a_zero_bound_wait_for_the_operator() {
        for e in [exit(true, Some(3.0)), exit(false, None)] {
            let mut since = None;
            for t in 0..100 {
                assert!(!trip_exit_due(&e, Phase::Hold, t * S, &mut since), "{e:?} at {t} s");
            }
        }
    }
}
