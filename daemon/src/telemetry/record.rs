//! The fixed-size records that cross between the control thread and the telemetry thread.
//!
//! Everything here is `Copy` and heap-free, so the control thread can hand a record to a lock-free
//! queue every cycle without allocating or formatting (real-time rule 4). The telemetry thread
//! turns them into histograms and JSON.

/// Joints the whole-body command stream moves (odom_x, odom_y, odom_t, arm_lift, arm_flex,
/// arm_roll, wrist_flex, wrist_roll).
pub const DOF: usize = 8;

/// Where the stroke is; `code()` is stable (telemetry carries it).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[repr(u8)]
pub enum Phase {
    /// Model being built / waiting for the tracker's first healthy samples.
    #[default]
    Starting = 0,
    /// Ready: waiting for `arm` and `start`.
    Idle = 1,
    /// Moving to the pose above the start point S.
    Approach = 2,
    /// Descending onto the back at S.
    Descend = 3,
    /// Following the moving path from S to G at the stroke speed.
    Follow = 4,
    /// Lifting off at G.
    LiftOff = 5,
    /// Returning to the home pose.
    Retreat = 6,
    /// The stroke is complete; the robot holds at home.
    Done = 7,
    /// Jerk-limited stop in progress after a trip or a stop request.
    Stopping = 8,
    /// Stopped and holding; the interlock is latched until re-armed.
    Hold = 9,
    /// Stopped, latched, and the ball pressed harder than the force limit: backing off along
    /// the approach axis, away from the back ([`crate::control::release`]), then Hold.
    Release = 10,
}

impl Phase {
    /// Stable numeric code.
    pub fn code(self) -> u8 {
        self as u8
    }

    /// Stable snake_case name, for JSON and strokectl.
    pub fn name(self) -> &'static str {
        match self {
            Phase::Starting => "starting",
            Phase::Idle => "idle",
            Phase::Approach => "approach",
            Phase::Descend => "descend",
            Phase::Follow => "follow",
            Phase::LiftOff => "lift_off",
            Phase::Retreat => "retreat",
            Phase::Done => "done",
            Phase::Stopping => "stopping",
            Phase::Hold => "hold",
            Phase::Release => "release",
        }
    }
}

/// Interlock state as a stable code: 0 disarmed, 1 armed, 2 tripped.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[repr(u8)]
pub enum ArmState {
    /// No motion until armed.
    #[default]
    Disarmed = 0,
    /// Motion allowed while nothing fails.
    Armed = 1,
    /// Latched on a trip until re-armed.
    Tripped = 2,
}

impl ArmState {
    /// Stable snake_case name.
    pub fn name(self) -> &'static str {
        match self {
            ArmState::Disarmed => "disarmed",
            ArmState::Armed => "armed",
            ArmState::Tripped => "tripped",
        }
    }
}

/// The latched trip, as numbers (reason code from `rt_core::interlock::TripReason::code`).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct TripRecord {
    /// `TripReason::code()` (1..=19); 0 = no trip.
    pub reason_code: u16,
    /// The measured value that crossed the limit.
    pub value: f64,
    /// The limit.
    pub limit: f64,
    /// Control cycle in which the latch closed.
    pub cycle: u64,
    /// Track sample sequence number then (`u64::MAX` = none had arrived).
    pub seq: u64,
}

/// Per-frame tracker timings and health, filled when the control thread sees a new sample.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct FrameRecord {
    /// Frame sequence number.
    pub seq: u64,
    /// Capture → sample published (ns): the tracker's whole latency for this frame.
    pub latency_ns: u64,
    /// Extraction (mask + deprojection) time (ns).
    pub extract_ns: u64,
    /// Voxel + thinning time (ns).
    pub voxel_ns: u64,
    /// ICP time (ns).
    pub icp_ns: u64,
    /// The whole tracker step (ns): extraction, voxel, model support, ICP, the bands and the
    /// visibility-aware fitness — the per-frame worst case to hold within the frame period.
    pub track_ns: u64,
    /// The tracker thread's CPU time for that step (ns): its own work without preemption by
    /// other threads and processes (0 where not measured, e.g. in the lockstep evaluation).
    pub track_cpu_ns: u64,
    /// Eq. (2) fitness N_K / N_Q.
    pub fitness: f64,
    /// Inlier RMSE (m).
    pub rmse_m: f64,
    /// ICP iterations.
    pub iterations: u32,
    /// Points in Q.
    pub points: u32,
}

/// One control cycle, as the telemetry thread receives it.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct CycleRecord {
    /// Control cycle number (from 0).
    pub cycle: u64,
    /// Scheduled wake-up time (CLOCK_MONOTONIC ns).
    pub scheduled_ns: u64,
    /// Actual wake-up minus scheduled (ns): the loop's jitter (≥ 0 unless the clock misbehaves).
    pub wake_latency_ns: i64,
    /// Time spent computing this cycle, wake-up to command sent (ns).
    pub compute_ns: u64,
    /// This cycle missed a deadline: it woke a period or more late (grid points skipped by an
    /// overrun or a stall) or finished after the next one was due.
    pub deadline_missed: bool,
    /// Deadline misses since start.
    pub deadline_misses_total: u64,
    /// Stroke phase after this cycle.
    pub phase: Phase,
    /// Interlock state after this cycle.
    pub arm: ArmState,
    /// Mask of interlock conditions failing this cycle (bit code − 1).
    pub failing: u32,
    /// The latched trip (reason_code 0 = none).
    pub trip: TripRecord,
    /// The interlock latched in this very cycle.
    pub tripped_now: bool,
    /// Set when a new track sample arrived since the previous cycle.
    pub frame: Option<FrameRecord>,
    /// Frames the capture side dropped since start (tracker behind).
    pub frames_dropped_total: u64,
    /// Frames captured since start.
    pub frames_captured_total: u64,
    /// Stroke progress: arc length s reached (m) and stroke length L (m).
    pub s_m: f64,
    /// See `s_m`.
    pub length_m: f64,
    /// Commanded joint positions, velocities and accelerations (joint order as [`DOF`]).
    pub q_cmd: [f64; DOF],
    /// See `q_cmd`.
    pub v_cmd: [f64; DOF],
    /// See `q_cmd`.
    pub a_cmd: [f64; DOF],
    /// Measured contact force magnitude (N).
    pub contact_force_n: f64,
    /// Remaining IK position error of this cycle's target (m).
    pub ik_error_m: f64,
    /// Commanded ball centre's distance from the tracked target (m), for following accuracy.
    pub tracking_error_m: f64,
    /// Joints the rate law held this cycle (bit k = joint k in [`DOF`] order): bits 0–7 at the
    /// speed that can still brake before a joint limit, bits 8–15 at what the joint's
    /// acceleration reaches (`robot.rate_accel_horizon_s`); the other joints took their share.
    pub rate_held: u16,
}

/// What an operator (through the socket) asks the control thread to do.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum OperatorCommand {
    /// Arm, or re-arm after a trip (the interlock decides whether it is accepted).
    Arm,
    /// Start a stroke (needs Armed and Idle or Done).
    Start,
    /// Stop: jerk-limited stop, then hold, latched (operator stop).
    Stop,
}

impl OperatorCommand {
    /// Stable name, as in the request.
    pub fn name(self) -> &'static str {
        match self {
            OperatorCommand::Arm => "arm",
            OperatorCommand::Start => "start",
            OperatorCommand::Stop => "stop",
        }
    }
}

/// A command with the id the telemetry thread uses to route the reply to its client.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct CommandRequest {
    /// Chosen by the telemetry thread; echoed in the reply.
    pub id: u64,
    /// What to do.
    pub command: OperatorCommand,
}

/// The control thread's answer to a [`CommandRequest`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct CommandReply {
    /// The request's id.
    pub id: u64,
    /// Accepted.
    pub ok: bool,
    /// Stable code: 0 accepted; otherwise why not (see `message`).
    pub code: u16,
    /// Why (static text: the control thread never formats).
    pub message: &'static str,
}

/// What the real-time setup obtained, reported once at start and in `status`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct RtStatus {
    /// `mlockall(MCL_CURRENT | MCL_FUTURE)` succeeded.
    pub memory_locked: bool,
    /// SCHED_FIFO was granted to the control thread.
    pub control_fifo: bool,
    /// SCHED_FIFO was granted to the tracker thread.
    pub tracker_fifo: bool,
    /// SCHED_FIFO was granted to the capture thread.
    pub capture_fifo: bool,
    /// CPU affinity was applied as configured (true when none was configured).
    pub affinity_applied: bool,
}
