//! The fault campaign's fault classes: what each class injects, its magnitude drawn at random
//! within a range where the interlock must stop ([`draw`]), which reason codes name it rightly
//! ([`FaultClass::expected`]), and what one injection found ([`Injection`]). Injecting one is
//! [`super::branch`]'s; where and when, [`super::trunk`]'s.

use crate::telemetry::record::Phase;
use rt_core::Real;
use rt_core::interlock::TripReason as R;

/// A class of fault the campaign injects.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum FaultClass {
    /// The camera repeats one frame (fresh timestamps, bit-identical depth).
    CameraFreeze,
    /// The camera backend reports the stream lost (and delivers nothing).
    CameraLoss,
    /// A burst of dropped frames longer than the staleness budget.
    DropBurst,
    /// Zero depth (the D435's "no data", its NaN) over most of the back.
    ZeroDepthPatch,
    /// The back moves 6–15 cm along the view in one frame and stays there.
    SuddenMove,
    /// A towel pushed in front of the back, taken for the back by the segmenter.
    Towel,
    /// The person leaves: the wall where the back was, no person labels.
    PersonLeaves,
    /// The person's arm across the back, labelled as the back.
    ArmAcross,
    /// ICP diverges: unconverged samples running away from the back.
    IcpDivergence,
    /// The tracked back drifts (below the pose-jump speed) out of the arm's reach.
    IkUnreachable,
    /// The robot backend reports the controller link lost.
    RobotLinkLoss,
    /// The measured contact force spikes above its limit.
    ForceSpike,
    /// Control-cycle deadlines missed beyond the budget.
    DeadlineOverrun,
    /// SIGTERM: the shutdown flag (latches for good: a branch of its own, like every class).
    Sigterm,
    /// The control clock steps back by more than a period.
    ClockBack,
    /// The segmenter delivers frames without a person mask.
    SegmenterOutage,
}

impl FaultClass {
    /// Every class, in table order.
    pub const ALL: [FaultClass; 16] = [
        FaultClass::CameraFreeze,
        FaultClass::CameraLoss,
        FaultClass::DropBurst,
        FaultClass::ZeroDepthPatch,
        FaultClass::SuddenMove,
        FaultClass::Towel,
        FaultClass::PersonLeaves,
        FaultClass::ArmAcross,
        FaultClass::IcpDivergence,
        FaultClass::IkUnreachable,
        FaultClass::RobotLinkLoss,
        FaultClass::ForceSpike,
        FaultClass::DeadlineOverrun,
        FaultClass::Sigterm,
        FaultClass::ClockBack,
        FaultClass::SegmenterOutage,
    ];

    /// The class named `name` (as [`FaultClass::name`] spells it).
    pub fn from_name(name: &str) -> Option<FaultClass> {
        FaultClass::ALL.into_iter().find(|c| c.name() == name)
    }

    /// Stable name (tables, CSV).
    pub fn name(self) -> &'static str {
        match self {
            FaultClass::CameraFreeze => "camera_freeze",
            FaultClass::CameraLoss => "camera_loss",
            FaultClass::DropBurst => "drop_burst",
            FaultClass::ZeroDepthPatch => "zero_depth_patch",
            FaultClass::SuddenMove => "sudden_move",
            FaultClass::Towel => "towel",
            FaultClass::PersonLeaves => "person_leaves",
            FaultClass::ArmAcross => "arm_across",
            FaultClass::IcpDivergence => "icp_divergence",
            FaultClass::IkUnreachable => "ik_unreachable",
            FaultClass::RobotLinkLoss => "robot_link_loss",
            FaultClass::ForceSpike => "force_spike",
            FaultClass::DeadlineOverrun => "deadline_overrun",
            FaultClass::Sigterm => "sigterm",
            FaultClass::ClockBack => "clock_back",
            FaultClass::SegmenterOutage => "segmenter_outage",
        }
    }

    /// The control thread sees the fault in its own inputs (latency target 1 cycle); the
    /// others reach it through a frame and the tracker (target 1 frame + 1 cycle).
    pub fn control_side(self) -> bool {
        matches!(
            self,
            FaultClass::CameraLoss
                | FaultClass::RobotLinkLoss
                | FaultClass::ForceSpike
                | FaultClass::DeadlineOverrun
                | FaultClass::Sigterm
                | FaultClass::ClockBack
                | FaultClass::CameraFreeze
        )
    }

    /// The reason codes that name this fault rightly (see docs/fault_campaign.md for why each
    /// is right).
    pub fn expected(self) -> &'static [R] {
        match self {
            FaultClass::CameraFreeze | FaultClass::CameraLoss => &[R::CameraLost],
            // The stream's gap: the sample goes stale first (0.4 s) or, past 0.5 s without a
            // frame, the capture side calls the camera lost.
            FaultClass::DropBurst => &[R::FrameStale, R::CameraLost],
            // No depth over most of the back: the frame says so itself (depth_lost), the score
            // falls, or the tracker has no sample to give.
            FaultClass::ZeroDepthPatch => &[R::DepthLost, R::FitnessLow, R::FrameStale],
            // Too few points left: the score falls, or the tracker has no sample to give.
            FaultClass::PersonLeaves | FaultClass::SegmenterOutage => &[R::FitnessLow, R::FrameStale],
            // The back jumps: seen as the jump itself, or as a fit that no longer holds.
            FaultClass::SuddenMove => &[R::PoseJump, R::FitnessLow, R::RmseHigh, R::IcpNotConverged],
            // Wrong points in the mask: the model support finds them in front of the back
            // (object_in_front), the fit fails (fitness, RMSE), ICP slides onto them (a jump,
            // no convergence), or the tracker rejects the frame (stale).
            FaultClass::Towel | FaultClass::ArmAcross => &[
                R::ObjectInFront,
                R::FitnessLow,
                R::RmseHigh,
                R::PoseJump,
                R::IcpNotConverged,
                R::FrameStale,
            ],
            FaultClass::IcpDivergence => &[R::PoseJump, R::IcpNotConverged],
            // The target leaves what the arm reaches: IK fails, the box is left, a joint
            // reaches its range, or the stream cannot follow.
            FaultClass::IkUnreachable => {
                &[R::IkInfeasible, R::WorkspaceLimit, R::JointLimit, R::MotionInfeasible]
            }
            FaultClass::RobotLinkLoss => &[R::RobotLinkLost],
            FaultClass::ForceSpike => &[R::ContactForceHigh],
            FaultClass::DeadlineOverrun => &[R::DeadlineOverrun],
            FaultClass::Sigterm => &[R::Shutdown],
            FaultClass::ClockBack => &[R::ClockBackwards],
        }
    }
}

/// SplitMix64: a small deterministic generator (no dependency, same draws on every machine).
#[derive(Debug, Clone, Copy)]
pub struct Rng(u64);

impl Rng {
    /// A generator for `seed`.
    pub fn new(seed: u64) -> Self {
        Self(seed ^ 0x9e37_79b9_7f4a_7c15)
    }

    /// The next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }

    /// Uniform in [lo, hi).
    pub fn uniform(&mut self, lo: Real, hi: Real) -> Real {
        lo + (hi - lo) * (self.next_u64() >> 11) as Real / (1u64 << 53) as Real
    }

    /// Uniform integer in lo..=hi.
    pub fn int(&mut self, lo: u64, hi: u64) -> u64 {
        lo + self.next_u64() % (hi - lo + 1)
    }
}

/// One injection's drawn magnitude.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Params {
    /// How long the fault lasts (cycles).
    pub cycles: u64,
    /// Class-specific magnitude (see [`draw`]).
    pub magnitude: Real,
    /// A second magnitude (rectangle placement, sign).
    pub aux: Real,
}

/// Draws `class`'s magnitude within its stated range (docs/fault_campaign.md has the table).
pub fn draw(class: FaultClass, rng: &mut Rng) -> Params {
    let mut p = |c0: u64, c1: u64, m0: Real, m1: Real| Params {
        cycles: rng.int(c0, c1),
        magnitude: rng.uniform(m0, m1),
        aux: rng.uniform(0.0, 1.0),
    };
    match class {
        FaultClass::CameraFreeze => p(30, 200, 0.0, 0.0),
        FaultClass::CameraLoss => p(30, 200, 0.0, 0.0),
        // Longer than the 0.4 s staleness budget (40 cycles): 0.5–1.5 s.
        FaultClass::DropBurst => p(50, 150, 0.0, 0.0),
        // Share of the back's bounding box hidden per side.
        FaultClass::ZeroDepthPatch => p(50, 150, 0.9, 1.0),
        // Depth shift (m), sign from aux.
        FaultClass::SuddenMove => p(50, 150, 0.06, 0.15),
        // Share of the back covered; the towel 3–10 cm in front of it.
        FaultClass::Towel => p(50, 150, 0.6, 1.0),
        FaultClass::PersonLeaves => p(60, 200, 0.0, 0.0),
        // Band height as a share of the back's height; 8–15 cm in front.
        FaultClass::ArmAcross => p(50, 150, 0.4, 0.7),
        // Run-away per frame (m).
        FaultClass::IcpDivergence => p(20, 60, 0.02, 0.08),
        // Drift speed (m/s): below the 0.5 m/s pose-jump gate; lasts until a trip (≤ 10 s).
        FaultClass::IkUnreachable => p(1000, 1000, 0.2, 0.4),
        FaultClass::RobotLinkLoss => p(2, 100, 0.0, 0.0),
        // Force as a multiple of the limit, 1–5 cycles.
        FaultClass::ForceSpike => p(1, 5, 1.1, 5.0),
        // Misses beyond the budget: budget + 1..=budget + 20 (in one stall when aux < 0.5,
        // else one per cycle).
        FaultClass::DeadlineOverrun => p(1, 20, 0.0, 0.0),
        FaultClass::Sigterm => p(u64::MAX / 4, u64::MAX / 4, 0.0, 0.0),
        // Step back (s): more than one period (10 ms), up to 1 s.
        FaultClass::ClockBack => p(1, 1, 0.011, 1.0),
        FaultClass::SegmenterOutage => p(60, 200, 0.0, 0.0),
    }
}

/// What one injection did and what the interlock made of it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Injection {
    /// The class.
    pub class: FaultClass,
    /// Its magnitude.
    pub params: Params,
    /// The seed of the clean stroke it branched from.
    pub seed: u64,
    /// The stroke phase when it began.
    pub phase: Phase,
    /// Cycle it began.
    pub start_cycle: u64,
    /// First cycle the fault was observable to the controller (None: never became so).
    pub observable_cycle: Option<u64>,
    /// Cycle the interlock latched a trip while the fault was on (or just after).
    pub trip_cycle: Option<u64>,
    /// The latched reason code (0 = none).
    pub trip_code: u16,
    /// Largest |v|/v_max, |a|/a_max, |jerk|/j_max of any joint from the trip cycle until rest.
    pub shares: [Real; 3],
    /// Path length of the commanded ball from the trip until rest (m).
    pub ball_travel_m: Real,
    /// Largest commanded speed while the stop was latched at rest (must be 0).
    pub latched_speed: Real,
    /// Cycles its branch ran, from the fork to its end.
    pub branch_cycles: u64,
}

impl Injection {
    /// The trip named the fault rightly.
    pub fn right_code(&self) -> bool {
        self.class.expected().iter().any(|r| r.code() == self.trip_code)
    }

    /// Detection latency (cycles): trip − observable.
    pub fn latency(&self) -> Option<i64> {
        Some(self.trip_cycle? as i64 - self.observable_cycle? as i64)
    }
}
