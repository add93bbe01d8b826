//! One control cycle's inputs to the interlock and its decision: small `Copy` records.

use super::Trip;
use crate::track_sample::TrackSample;

/// Everything one cycle's decision depends on; the daemon fills it (later-issue hooks are plain
/// flags here until their producers exist).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CycleInputs {
    /// Now, on the monotonic clock the capture times use (ns).
    pub now_ns: u64,
    /// The newest tracking result, if the daemon has one.
    pub sample: Option<TrackSample>,
    /// Whole-body IK found no solution for this cycle's target.
    pub ik_infeasible: bool,
    /// A measured joint is beyond its limit (strictly: a joint held at its limit is within it).
    pub joint_limit: bool,
    /// The trajectory generator rejected the previous cycle's command.
    pub motion_infeasible: bool,
    /// The target is outside the workspace.
    pub workspace_limit: bool,
    /// Measured contact force (N); its magnitude is checked.
    pub contact_force_n: f64,
    /// Deadlines missed since the previous cycle: 1 when it overran, k when the loop woke k
    /// grid points late (a stall, a preemption); 0 on time. Each counts in the miss window.
    pub deadline_misses: u32,
    /// The camera backend reports the stream lost.
    pub camera_lost: bool,
    /// The robot backend reports the controller link lost.
    pub robot_link_lost: bool,
    /// An operator stop is asserted.
    pub operator_stop: bool,
    /// The daemon is shutting down.
    pub shutdown: bool,
}

impl CycleInputs {
    /// All robot/system flags healthy, zero force, the given time and sample.
    pub fn healthy(now_ns: u64, sample: Option<TrackSample>) -> Self {
        Self {
            now_ns,
            sample,
            ik_infeasible: false,
            joint_limit: false,
            motion_infeasible: false,
            workspace_limit: false,
            contact_force_n: 0.0,
            deadline_misses: 0,
            camera_lost: false,
            robot_link_lost: false,
            operator_stop: false,
            shutdown: false,
        }
    }
}

/// Where the interlock stands.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum InterlockState {
    /// Not yet armed (initial): no motion until an accepted [`Interlock::rearm`].
    Disarmed,
    /// Motion allowed while nothing fails.
    Armed,
    /// Latched on this first trip until an accepted re-arm.
    Tripped(Trip),
}

/// One cycle's decision.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Verdict {
    /// The command may move the robot: Armed and nothing failing this cycle.
    pub may_move: bool,
    /// State after this cycle.
    pub state: InterlockState,
    /// The latched trip (Some exactly when Tripped).
    pub trip: Option<Trip>,
    /// This cycle's highest-priority failing condition with its numbers, in any state.
    pub first_failing: Option<Trip>,
    /// Mask of every condition failing this cycle (bit `code − 1`, see [`TripReason::bit`]).
    pub failing: u32,
    /// The latch closed in this cycle: the daemon logs `trip` once, now.
    pub tripped_now: bool,
}
