//! Why the interlock stops the robot: reason codes, their priority, and the trip record.
//!
//! Codes are part of the interface (telemetry, logs, the operator's screen carry them): never
//! renumber, only append. The failing-set bitmask uses bit `code − 1`, so it is stable too.

/// A condition under which the robot must not move. `code()` is stable.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[repr(u16)]
pub enum TripReason {
    /// Eq. (2) fitness N_K / N_Q below the gate: the alignment has failed (the paper's stop rule).
    FitnessLow = 1,
    /// Inlier RMSE above its limit: the pairs are found but do not fit (deformed or wrong match).
    RmseHigh = 2,
    /// The newest sample is older than the age limit, or no sample has ever arrived.
    FrameStale = 3,
    /// The back moved faster between two samples than a person being stroked does: a false match.
    PoseJump = 4,
    /// ICP stopped on its iteration cap, not on convergence.
    IcpNotConverged = 5,
    /// ICP produced a NaN/infinite number, a non-unit rotation, or flagged itself non-finite.
    IcpNonFinite = 6,
    /// Whole-body IK found no solution for the target pose.
    IkInfeasible = 7,
    /// A measured joint is beyond its URDF limit (or not a number); the daemon keeps its
    /// commands a margin inside, so reaching this means the robot went where it was not sent.
    JointLimit = 8,
    /// The target is outside the allowed workspace.
    WorkspaceLimit = 9,
    /// The measured contact force is above its limit (or not a number).
    ContactForceHigh = 10,
    /// More control-cycle deadline misses in the sliding window than the budget allows.
    DeadlineOverrun = 11,
    /// The camera backend reports the device or stream lost.
    CameraLost = 12,
    /// The robot backend reports the link to the controllers lost.
    RobotLinkLost = 13,
    /// An operator (or strokectl) asked for a stop.
    OperatorStop = 14,
    /// The daemon is shutting down (signal): latches for good, can never be re-armed.
    Shutdown = 15,
    /// Time went backwards: control clock, a capture time in the future, or two samples with
    /// non-increasing capture times. Separate from PoseJump because it is a clock or tracker bug,
    /// not a movement of the body, and the logs should say so.
    ClockBackwards = 16,
    /// The jerk-limited trajectory generator rejected the next command (a target it cannot
    /// reach within the limits, or a numerical failure): the robot cannot be commanded safely.
    MotionInfeasible = 17,
    /// An object covers the back: more than `front_share_max` of the masked points that landed
    /// on the model's support lie in front of the model's back by more than the support's depth
    /// margin ([`crate::track_sample::TrackSample::front_share`]). The tracker drops those
    /// points and the rest of the back keeps a good fit, so no other gate sees it, while the
    /// ball would press on the object (a towel held up, an arm across the back).
    ObjectInFront = 18,
    /// Most of the back returned no depth: more than
    /// [`crate::depth_loss::NO_DEPTH_SHARE_MAX`] of the pixels labelled as the back (the
    /// self-filtered arm not among them) have depth 0, the D435's "no data"
    /// ([`crate::track_sample::TrackSample::no_depth_share`]). ICP then fits what is left (a
    /// strip of the outline): its score stays high on the remnant, or it slides.
    DepthLost = 19,
}

impl TripReason {
    /// Number of reasons.
    pub const COUNT: usize = 19;

    /// Every reason, in code order.
    pub const ALL: [TripReason; Self::COUNT] = [
        Self::FitnessLow,
        Self::RmseHigh,
        Self::FrameStale,
        Self::PoseJump,
        Self::IcpNotConverged,
        Self::IcpNonFinite,
        Self::IkInfeasible,
        Self::JointLimit,
        Self::WorkspaceLimit,
        Self::ContactForceHigh,
        Self::DeadlineOverrun,
        Self::CameraLost,
        Self::RobotLinkLost,
        Self::OperatorStop,
        Self::Shutdown,
        Self::ClockBackwards,
        Self::MotionInfeasible,
        Self::ObjectInFront,
        Self::DepthLost,
    ];

    /// Which failing reason is reported (and latched) when several fail in the same cycle: causes
    /// before their symptoms. Commands first (shutdown, operator), then lost links (a lost camera
    /// explains a stale frame), untrustworthy time (it makes ages and speeds meaningless), the
    /// loop's own health, harm to the person (force), the robot's measured state (a joint at its
    /// range) and the stream's failure of the last cycle's target, then the tracking quality,
    /// ordered so that a stale or non-finite sample is named before the numbers it carries, and
    /// a frame that lacked depth over most of the back before what the fit made of the rest (the
    /// remnant's fit slides: a pose jump, no convergence, a low score are its symptoms).
    /// ObjectInFront follows the fit's gates: a fit that fails is named first, because a whole
    /// back displaced toward the camera (a sudden move) also puts every point in front. Last come
    /// the failures of this cycle's target (outside the workspace, no IK solution): the target is
    /// computed from this cycle's sample, so when a tracking gate rejects that sample, a target
    /// the arm cannot reach is its symptom (the campaign's sudden_move seed 182138: a 6.3 cm jump
    /// named ik_infeasible); when the tracking holds, they are named alone.
    pub const PRIORITY: [TripReason; Self::COUNT] = [
        Self::Shutdown,
        Self::OperatorStop,
        Self::RobotLinkLost,
        Self::CameraLost,
        Self::ClockBackwards,
        Self::DeadlineOverrun,
        Self::ContactForceHigh,
        Self::JointLimit,
        Self::MotionInfeasible,
        Self::FrameStale,
        Self::IcpNonFinite,
        Self::DepthLost,
        Self::IcpNotConverged,
        Self::PoseJump,
        Self::FitnessLow,
        Self::RmseHigh,
        Self::ObjectInFront,
        Self::WorkspaceLimit,
        Self::IkInfeasible,
    ];

    /// Stable numeric code (1..=19).
    pub fn code(self) -> u16 {
        self as u16
    }

    /// This reason's bit in a failing-set mask (bit `code − 1`).
    pub fn bit(self) -> u32 {
        1 << (self.code() - 1)
    }

    /// The reason with this code, if any.
    pub fn from_code(code: u16) -> Option<Self> {
        Self::ALL.get(usize::from(code).checked_sub(1)?).copied()
    }

    /// Stable snake_case name, for telemetry and logs.
    pub fn name(self) -> &'static str {
        match self {
            Self::FitnessLow => "fitness_low",
            Self::RmseHigh => "rmse_high",
            Self::FrameStale => "frame_stale",
            Self::PoseJump => "pose_jump",
            Self::IcpNotConverged => "icp_not_converged",
            Self::IcpNonFinite => "icp_non_finite",
            Self::IkInfeasible => "ik_infeasible",
            Self::JointLimit => "joint_limit",
            Self::WorkspaceLimit => "workspace_limit",
            Self::ContactForceHigh => "contact_force_high",
            Self::DeadlineOverrun => "deadline_overrun",
            Self::CameraLost => "camera_lost",
            Self::RobotLinkLost => "robot_link_lost",
            Self::OperatorStop => "operator_stop",
            Self::Shutdown => "shutdown",
            Self::ClockBackwards => "clock_backwards",
            Self::MotionInfeasible => "motion_infeasible",
            Self::ObjectInFront => "object_in_front",
            Self::DepthLost => "depth_lost",
        }
    }

    /// The highest-priority reason set in `mask`.
    pub fn first_in(mask: u32) -> Option<Self> {
        Self::PRIORITY.iter().copied().find(|r| mask & r.bit() != 0)
    }

    /// The reasons set in `mask`, in code order (no allocation).
    pub fn iter_mask(mask: u32) -> impl Iterator<Item = TripReason> {
        Self::ALL.into_iter().filter(move |r| mask & r.bit() != 0)
    }
}

/// A tripped condition with the numbers that caused it, for the log and the operator.
///
/// `value` and `limit` are in the limit's unit (fitness, m, s, m/s or deg/s, N, misses, share).
/// Boolean conditions carry value 1, limit 0; a sample that never arrived has an infinite age.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Trip {
    /// Which condition.
    pub reason: TripReason,
    /// The measured value.
    pub value: f64,
    /// The limit it crossed.
    pub limit: f64,
    /// Interlock cycle (count of `evaluate` calls, from 0) in which it was seen.
    pub cycle: u64,
    /// Sequence number of the newest track sample then ([`NO_SEQ`] if none had arrived).
    pub seq: u64,
}

/// `Trip::seq` when no track sample had arrived yet.
pub const NO_SEQ: u64 = u64::MAX;

/// Why an arm or re-arm request was refused. `code()` is stable.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RearmRefused {
    /// A shutdown was seen: this interlock can never move the robot again.
    ShutdownLatched,
    /// Conditions failed in the last evaluated cycle (the mask of them).
    StillFailing(u32),
    /// All healthy now, but not for long enough yet.
    NotHealthyLongEnough {
        /// Consecutive healthy cycles so far.
        healthy_cycles: u64,
        /// Consecutive healthy cycles required (`interlock.rearm_healthy_cycles`).
        required: u64,
    },
    /// The last evaluation is older than the frame age limit (or in the future): its verdict no
    /// longer describes the present.
    NoRecentEvaluation {
        /// Signed age of the last evaluation (ns).
        age_ns: i64,
    },
}

impl RearmRefused {
    /// Stable numeric code.
    pub fn code(&self) -> u16 {
        match self {
            Self::ShutdownLatched => 1,
            Self::StillFailing(_) => 2,
            Self::NotHealthyLongEnough { .. } => 3,
            Self::NoRecentEvaluation { .. } => 4,
        }
    }
}
