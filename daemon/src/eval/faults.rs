//! The fault campaign's fault classes and their injection into a lockstep trial
//! ([`super::lockstep::TrialHooks`]): what each class does to the frames, the samples or the
//! control inputs, with its magnitude drawn at random within a range where the interlock must
//! stop; when the fault becomes observable; and which reason codes name it rightly.
//!
//! One [`Injector`] drives a whole session on one seed: it waits a random time into a moving
//! phase, injects the next fault of its schedule, records the trip (or its absence), measures
//! the command stream from the trip until the robot rests, and, once the fault is over, plays
//! the operator: arm, start again. So one stroke carries many injections.

use super::lockstep::{Flow, TrialHooks};
use crate::camera::FrameSlot;
use crate::control::{ControlInputs, ControlOutput, Controller};
use crate::motion::JointLimits;
use crate::pipeline::TrackedFrame;
use crate::robot::{RobotError, from_array};
use crate::telemetry::record::{CommandRequest, CycleRecord, OperatorCommand, Phase};
use rt_core::Real;
use rt_core::extract::TORSO_BACK;
use rt_core::hsr_kinematics::HsrJoints;
use rt_core::interlock::{InterlockState, TripReason as R};
use rt_core::whole_body_ik::ball_pose;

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
    /// SIGTERM: the shutdown flag (latches for good; the session's last injection).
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
            // Too few points left: the score falls, or the tracker has no sample to give.
            FaultClass::ZeroDepthPatch | FaultClass::PersonLeaves | FaultClass::SegmenterOutage => {
                &[R::FitnessLow, R::FrameStale]
            }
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
    /// The session's seed.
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

/// Where the session stands.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Stage {
    /// Waiting, armed, for `cycles` more cycles of the `target` phase (any moving phase once
    /// `waited` passes [`PHASE_WAIT_CYCLES`]: the lift-off and the retreat come once a stroke).
    Wait { target: Phase, cycles: u64, waited: u64 },
    /// The fault is on until `until` (cycle).
    Active { until: u64 },
    /// The fault is over; waiting for the robot to stop, re-arm and start.
    Recover { since: u64 },
    /// Schedule done (or given up): finishing the stroke.
    Finish,
}

/// The session's injector and observer (see the module doc).
pub struct Injector {
    schedule: Vec<(FaultClass, Params)>,
    next: usize,
    rng: Rng,
    seed: u64,
    stage: Stage,
    cycle: u64,
    limits: JointLimits,
    dt: Real,
    ball_in_hand: [Real; 3],
    stale_max_s: Real,
    budget: u32,
    force_max_n: Real,
    wall_mm: u16,
    /// Every injection so far.
    pub done: Vec<Injection>,
    /// Trips with no fault on (clean strokes: must stay 0).
    pub unprovoked_trips: Vec<u16>,
    /// Injections never run (the session got stuck).
    pub not_run: Vec<FaultClass>,
    /// Strokes completed (Done reached).
    pub strokes_done: u32,
    cur: Option<Injection>,
    first_affected_ns: Option<u64>,
    held: Option<(Vec<u16>, Vec<i8>)>,
    offset_m: Real,
    misses_left: u32,
    measuring: bool,
    prev_cmd: Option<([Real; 8], [Real; 8])>,
    prev_ball: Option<rt_core::Point>,
    head: HsrJoints,
    last_moving: u64,
    last_phase: Phase,
    clean_end_on_done: bool,
}

/// Cycles at 100 Hz a session may spend stuck (tripped, not re-armed) before it gives up.
const STUCK_CYCLES: u64 = 3000;

/// Cycles a session waits for its drawn phase before it injects in whichever moving phase is
/// on (20 s: about one stroke's follow).
const PHASE_WAIT_CYCLES: u64 = 2000;

/// The next wait: a stroke phase drawn uniformly, and a delay into it drawn uniformly up to
/// about the phase's length at the simulator's speeds (cycles).
fn wait_stage(rng: &mut Rng) -> Stage {
    const PHASES: [(Phase, u64); 5] = [
        (Phase::Approach, 150),
        (Phase::Descend, 60),
        (Phase::Follow, 600),
        (Phase::LiftOff, 40),
        (Phase::Retreat, 150),
    ];
    let (target, max) = PHASES[rng.int(0, 4) as usize];
    Stage::Wait { target, cycles: rng.int(0, max), waited: 0 }
}

/// A trip up to this many cycles after a fault ended still counts as its detection.
const DETECT_WINDOW_CYCLES: u64 = 100;

impl Injector {
    /// A session on `seed` injecting `schedule` in order (empty: a clean stroke, ended at Done).
    pub fn new(cfg: &crate::config::Config, seed: u64, schedule: Vec<FaultClass>) -> Self {
        let mut rng = Rng::new(seed.wrapping_mul(0x2545_f491_4f6c_dd1d) ^ 0xfa17);
        let clean = schedule.is_empty();
        let schedule = schedule.into_iter().map(|c| (c, draw(c, &mut rng))).collect();
        let first_wait = wait_stage(&mut rng);
        Self {
            schedule,
            next: 0,
            rng,
            seed,
            stage: if clean { Stage::Finish } else { first_wait },
            cycle: 0,
            limits: cfg.motion,
            dt: 1.0 / cfg.control.control.rate_hz,
            ball_in_hand: cfg.control.ik.ball_in_hand,
            stale_max_s: cfg.interlock.stale_max_s,
            budget: cfg.interlock.deadline_overrun_budget,
            force_max_n: cfg.interlock.contact_force_max_n,
            wall_mm: (cfg.sim.wall_m * 1000.0).clamp(1.0, 65535.0) as u16,
            done: Vec::new(),
            unprovoked_trips: Vec::new(),
            not_run: Vec::new(),
            strokes_done: 0,
            cur: None,
            first_affected_ns: None,
            held: None,
            offset_m: 0.0,
            misses_left: 0,
            measuring: false,
            prev_cmd: None,
            prev_ball: None,
            head: HsrJoints::default(),
            last_moving: 0,
            last_phase: Phase::Starting,
            clean_end_on_done: clean,
        }
    }

    fn active(&self) -> Option<FaultClass> {
        match self.stage {
            Stage::Active { .. } => self.cur.map(|c| c.class),
            _ => None,
        }
    }

    fn params(&self) -> Params {
        self.schedule
            .get(self.next.wrapping_sub(1))
            .map_or(Params { cycles: 0, magnitude: 0.0, aux: 0.0 }, |s| s.1)
    }

    fn observe(&mut self, cycle: u64) {
        if let Some(c) = self.cur.as_mut().filter(|c| c.observable_cycle.is_none()) {
            c.observable_cycle = Some(cycle);
        }
    }

    fn mark_affected(&mut self, t_capture_ns: u64) {
        self.first_affected_ns.get_or_insert(t_capture_ns);
    }

    fn begin(&mut self, phase: Phase) {
        let Some(&(class, params)) = self.schedule.get(self.next) else {
            self.stage = Stage::Finish;
            return;
        };
        self.next += 1;
        self.cur = Some(Injection {
            class,
            params,
            seed: self.seed,
            phase,
            start_cycle: self.cycle,
            observable_cycle: None,
            trip_cycle: None,
            trip_code: 0,
            shares: [0.0; 3],
            ball_travel_m: 0.0,
            latched_speed: 0.0,
        });
        self.first_affected_ns = None;
        self.held = None;
        self.offset_m = 0.0;
        // Only the deadline class uses it (cycles ≤ 20 there); SIGTERM's "forever" saturates.
        self.misses_left = self.budget.saturating_add(u32::try_from(params.cycles).unwrap_or(u32::MAX));
        self.stage = Stage::Active { until: self.cycle + params.cycles };
    }

    fn finish_injection(&mut self) {
        if let Some(c) = self.cur.take() {
            self.done.push(c);
        }
        self.held = None;
    }
}

/// The back's bounding box (x0, y0, x1, y1) in the labels, if any pixel is the back.
fn back_box(labels: &[i8], w: usize) -> Option<(usize, usize, usize, usize)> {
    let mut b: Option<(usize, usize, usize, usize)> = None;
    for (i, _) in labels.iter().enumerate().filter(|(_, l)| **l == TORSO_BACK) {
        let (x, y) = (i % w, i / w);
        b = Some(match b {
            None => (x, y, x, y),
            Some((x0, y0, x1, y1)) => (x0.min(x), y0.min(y), x1.max(x), y1.max(y)),
        });
    }
    b
}

/// A rectangle of `share` of the box per side, placed by `aux` (0..1) within it.
fn sub_rect(
    b: (usize, usize, usize, usize),
    share_w: Real,
    share_h: Real,
    aux: Real,
) -> (usize, usize, usize, usize) {
    let (x0, y0, x1, y1) = b;
    let (bw, bh) = ((x1 - x0 + 1) as Real, (y1 - y0 + 1) as Real);
    let (w, h) = ((bw * share_w).ceil(), (bh * share_h).ceil());
    let ox = x0 as Real + (bw - w).max(0.0) * aux;
    let oy = y0 as Real + (bh - h).max(0.0) * (1.0 - aux);
    (ox as usize, oy as usize, (ox + w) as usize, (oy + h) as usize)
}

/// Smallest non-zero depth of the back's pixels in `r` (mm).
fn nearest_back(slot: &FrameSlot, r: (usize, usize, usize, usize)) -> u16 {
    let w = slot.width as usize;
    let mut m = u16::MAX;
    for y in r.1..=r.3.min(slot.height as usize - 1) {
        for x in r.0..=r.2.min(w - 1) {
            let i = y * w + x;
            if slot.labels[i] == TORSO_BACK && slot.depth[i] > 0 {
                m = m.min(slot.depth[i]);
            }
        }
    }
    if m == u16::MAX { 1000 } else { m }
}

/// Sets every pixel of `r` to `depth` and, if given, `label`.
fn fill(slot: &mut FrameSlot, r: (usize, usize, usize, usize), depth: u16, label: Option<i8>) {
    let w = slot.width as usize;
    for y in r.1..=r.3.min(slot.height as usize - 1) {
        for x in r.0..=r.2.min(w - 1) {
            let i = y * w + x;
            slot.depth[i] = depth;
            if let Some(l) = label {
                slot.labels[i] = l;
            }
        }
    }
}

impl TrialHooks for Injector {
    fn frame(&mut self, _now_ns: u64, t_capture_ns: u64, slot: &mut FrameSlot) -> bool {
        let Some(class) = self.active() else { return true };
        let p = self.params();
        let w = slot.width as usize;
        let cycle = self.cycle + 1; // the frame is captured in the cycle about to step
        match class {
            FaultClass::CameraLoss | FaultClass::DropBurst => return false,
            FaultClass::CameraFreeze => match &self.held {
                None => self.held = Some((slot.depth.clone(), slot.labels.clone())),
                Some((d, l)) => {
                    slot.depth.copy_from_slice(d);
                    slot.labels.copy_from_slice(l);
                    self.observe(cycle);
                }
            },
            FaultClass::SegmenterOutage => {
                slot.labels.fill(-1);
                self.mark_affected(t_capture_ns);
            }
            FaultClass::PersonLeaves => {
                for (d, l) in slot.depth.iter_mut().zip(slot.labels.iter_mut()) {
                    if *l >= 0 {
                        *d = self.wall_mm;
                        *l = -1;
                    }
                }
                self.mark_affected(t_capture_ns);
            }
            FaultClass::SuddenMove => {
                let shift = (p.magnitude * 1000.0) as i32 * if p.aux < 0.5 { -1 } else { 1 };
                for (d, l) in slot.depth.iter_mut().zip(slot.labels.iter()) {
                    if *l >= 0 && *d > 0 {
                        *d = (i32::from(*d) + shift).clamp(1, 65535) as u16;
                    }
                }
                self.mark_affected(t_capture_ns);
            }
            FaultClass::ZeroDepthPatch | FaultClass::Towel | FaultClass::ArmAcross => {
                if let Some(b) = back_box(&slot.labels, w) {
                    match class {
                        FaultClass::ZeroDepthPatch => {
                            let r = sub_rect(b, p.magnitude, p.magnitude, p.aux);
                            fill(slot, r, 0, None);
                        }
                        FaultClass::Towel => {
                            let r = sub_rect(b, p.magnitude, p.magnitude, p.aux);
                            let near = nearest_back(slot, r);
                            let d = near.saturating_sub((30.0 + 70.0 * p.aux) as u16).max(1);
                            fill(slot, r, d, Some(TORSO_BACK));
                        }
                        _ => {
                            let (x0, _, x1, _) = b;
                            let r0 = sub_rect(b, 1.0, p.magnitude, p.aux);
                            let r = (x0.saturating_sub(10), r0.1, (x1 + 10).min(w - 1), r0.3);
                            let near = nearest_back(slot, r);
                            let d = near.saturating_sub((80.0 + 70.0 * p.aux) as u16).max(1);
                            fill(slot, r, d, Some(TORSO_BACK));
                        }
                    }
                    self.mark_affected(t_capture_ns);
                }
            }
            _ => {}
        }
        true
    }

    fn sample(&mut self, _now_ns: u64, f: &mut TrackedFrame) {
        let Some(class) = self.active() else { return };
        let p = self.params();
        match class {
            FaultClass::IcpDivergence => {
                self.offset_m += p.magnitude;
                f.sample.converged = false;
                f.sample.last_step_m = p.magnitude;
            }
            FaultClass::IkUnreachable => {
                // The drift integrates at its speed over the frame period (1/30 s).
                self.offset_m += p.magnitude / 30.0;
            }
            _ => return,
        }
        // Away from the camera along its view axis (+z in the camera frame): T maps the
        // model into the current frame, so a pre-translation moves the tracked back.
        // The bands' local transforms cannot be shifted from outside: the corrupted sample
        // is rigid (the controller then moves the path by T alone).
        let shift = nalgebra::Translation3::new(0.0, 0.0, self.offset_m);
        f.sample.transform = shift * f.sample.transform;
        f.sample.local = None;
        self.mark_affected(f.sample.t_capture_ns);
    }

    fn inputs(&mut self, cycle: u64, inp: &mut ControlInputs, c: &Controller) {
        self.cycle = cycle;
        self.head = c.measured_joints();
        let phase = c.phase();
        let armed = c.interlock().state() == InterlockState::Armed;
        let moving = matches!(
            phase,
            Phase::Approach | Phase::Descend | Phase::Follow | Phase::LiftOff | Phase::Retreat
        );
        match self.stage {
            Stage::Wait { target, cycles, waited } if moving && armed => {
                let late = waited >= PHASE_WAIT_CYCLES;
                if (phase == target || late) && cycles == 0 {
                    self.begin(phase);
                } else if phase == target || late {
                    self.stage = Stage::Wait { target, cycles: cycles - 1, waited: waited + 1 };
                } else {
                    self.stage = Stage::Wait { target, cycles, waited: waited + 1 };
                }
            }
            Stage::Active { until } if cycle >= until && self.active() != Some(FaultClass::Sigterm) => {
                self.stage = Stage::Recover { since: cycle };
            }
            _ => {}
        }
        if moving {
            self.last_moving = cycle;
        }
        // Observable: a sample from an affected frame arrives, or (no sample coming) the
        // newest one has outlived the staleness budget.
        if self.active().is_some() && !self.active().is_some_and(FaultClass::control_side) {
            let from_affected =
                inp.sample.zip(self.first_affected_ns).is_some_and(|(s, t)| s.t_capture_ns >= t);
            let newest =
                inp.sample.map(|s| s.t_capture_ns).max(c.interlock().newest_sample().map(|s| s.t_capture_ns));
            let stale =
                newest.is_some_and(|t| inp.now_ns.saturating_sub(t) as Real * 1e-9 > self.stale_max_s);
            if from_affected || stale {
                self.observe(cycle);
            }
        }
        if let Some(class) = self.active() {
            let p = self.params();
            let start = self.cur.map_or(cycle, |c| c.start_cycle);
            match class {
                FaultClass::CameraLoss => {
                    inp.camera_lost = true;
                    self.observe(cycle);
                }
                FaultClass::RobotLinkLoss => {
                    inp.state = Err(RobotError::LinkLost { since_ms: (cycle - start) * 10 + 100 });
                    self.observe(cycle);
                }
                FaultClass::ForceSpike => {
                    if let Ok(s) = inp.state.as_mut() {
                        s.contact_force_n = p.magnitude * self.force_max_n;
                    }
                    self.observe(cycle);
                }
                FaultClass::DeadlineOverrun if self.misses_left > 0 => {
                    let n = if p.aux < 0.5 { self.misses_left } else { 1 };
                    inp.deadline_misses = n;
                    self.misses_left -= n;
                    // Observable once the injected misses exceed the budget.
                    let total = self.budget.saturating_add(u32::try_from(p.cycles).unwrap_or(u32::MAX));
                    let injected = total - self.misses_left;
                    if injected > self.budget {
                        self.observe(cycle);
                    }
                }
                FaultClass::Sigterm => {
                    inp.shutdown = true;
                    self.observe(cycle);
                }
                FaultClass::ClockBack if cycle == start => {
                    inp.now_ns = inp.now_ns.saturating_sub((p.magnitude * 1e9) as u64);
                    self.observe(cycle);
                }
                _ => {}
            }
        }
        // The operator: once the fault is over and the robot holds, arm and start again
        // every 0.5 s; after a completed stroke, start the next.
        let idle = matches!(phase, Phase::Hold | Phase::Done | Phase::Idle);
        let fault_on = self.active().is_some();
        if idle && !fault_on && cycle.is_multiple_of(50) && !(self.clean_end_on_done && phase == Phase::Done)
        {
            let command = if armed { OperatorCommand::Start } else { OperatorCommand::Arm };
            inp.command = Some(CommandRequest { id: cycle, command });
        }
        // Recovered: moving again after the trip, or never tripped within the detection
        // window (1 s after the fault ended: an undetected injection).
        if let Stage::Recover { since } = self.stage {
            let tripped = self.cur.is_some_and(|c| c.trip_cycle.is_some());
            let window_over = cycle >= since + DETECT_WINDOW_CYCLES;
            if (tripped && armed && moving) || (!tripped && window_over) {
                self.finish_injection();
                self.stage = wait_stage(&mut self.rng);
            }
        }
    }

    fn after(&mut self, cycle: u64, _inp: &ControlInputs, out: &ControlOutput, rec: &CycleRecord) -> Flow {
        let q = out.command.position;
        let (v, a) = (out.command.velocity, out.command.acceleration);
        if rec.tripped_now {
            let on = self.active().is_some() || matches!(self.stage, Stage::Recover { .. });
            match self.cur.as_mut().filter(|c| c.trip_cycle.is_none()) {
                Some(c) if on => {
                    c.trip_cycle = Some(cycle);
                    c.trip_code = rec.trip.reason_code;
                }
                _ => self.unprovoked_trips.push(rec.trip.reason_code),
            }
            self.measuring = true;
            self.prev_ball = Some(ball_pose(&from_array(&q, &self.head), &self.ball_in_hand).0);
        }
        if self.measuring {
            let mut s = [0.0 as Real; 3];
            for k in 0..8 {
                s[0] = s[0].max(v[k].abs() / self.limits.velocity[k]);
                s[1] = s[1].max(a[k].abs() / self.limits.acceleration[k]);
                if let Some((_, pa)) = self.prev_cmd {
                    s[2] = s[2].max((a[k] - pa[k]).abs() / self.dt / self.limits.jerk[k]);
                }
            }
            let ball = ball_pose(&from_array(&q, &self.head), &self.ball_in_hand).0;
            let step = self.prev_ball.map_or(0.0, |b| (ball - b).norm());
            self.prev_ball = Some(ball);
            if let Some(c) = self.cur.as_mut().filter(|c| c.trip_cycle.is_some()) {
                for (m, x) in c.shares.iter_mut().zip(s) {
                    *m = m.max(x);
                }
                c.ball_travel_m += step;
            }
            if rec.phase == Phase::Hold || rec.phase == Phase::Done {
                self.measuring = false;
            }
        } else if rec.phase == Phase::Hold && rec.trip.reason_code != 0 {
            let speed = v.iter().fold(0.0 as Real, |m, x| m.max(x.abs()));
            if let Some(c) = self.cur.as_mut() {
                c.latched_speed = c.latched_speed.max(speed);
            }
        }
        self.prev_cmd = Some((v, a));
        if rec.phase == Phase::Done && self.last_phase != Phase::Done {
            self.strokes_done += 1;
        }
        self.last_phase = rec.phase;
        let schedule_done = self.stage == Stage::Finish && self.cur.is_none();
        if out.shutdown_complete || (schedule_done && rec.phase == Phase::Done) {
            self.finish_injection();
            return Flow::End;
        }
        // A session that cannot move again gives up on the rest of its schedule.
        if cycle > self.last_moving + STUCK_CYCLES && self.active().is_none() {
            eprintln!(
                "campaign: seed {} stuck at cycle {cycle} in {} (failing mask {:#x}, last trip {}, stage {:?}): {} injections not run",
                self.seed,
                rec.phase.name(),
                rec.failing,
                rec.trip.reason_code,
                self.stage,
                self.schedule.len() - self.next
            );
            self.finish_injection();
            self.not_run.extend(self.schedule[self.next..].iter().map(|s| s.0));
            self.next = self.schedule.len();
            return Flow::End;
        }
        Flow::Continue
    }
}
