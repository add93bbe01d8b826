//! One control cycle, as a pure step: measured state, newest track sample and operator command
//! in; the interlock's verdict, one jerk-limited command sample and a telemetry record out.
//!
//! Order within a cycle (DESIGN.md, safety semantics): the target and its IK are computed, the
//! interlock is evaluated on everything this cycle knows, and only then is the command made —
//! a trip in this cycle already turns this cycle's command into the jerk-limited stop.
//! Everything is sized in [`Controller::new`]; [`Controller::step`] allocates nothing.

pub use super::braking::braking_speed;
use super::config::ControlConfig;
use super::history::JointHistory;
use super::limit_cap::{LimitBrake, limit_cap};
use super::release::{Release, ReleaseConfig, ReleaseStep};
use super::targets::{BallTarget, above, blend, in_box, on};
use super::world_sample::to_world;
use crate::motion::{JerkLimiter, JointLimits, MotionState, StepStatus, fallback_stop};
use crate::robot::{JointCommand, JointState, RobotError, from_array, to_array};
use crate::telemetry::record::{
    ArmState, CommandReply, CommandRequest, CycleRecord, FrameRecord, OperatorCommand, Phase, TripRecord,
};
use nalgebra::Isometry3;
use rt_core::hand_pose::ContactPose;
use rt_core::hsr_kinematics::{HsrJoints, WHOLE_BODY_LIMITS, first_limit_violation, head_camera_pose};
use rt_core::interlock::{CycleInputs, Interlock, InterlockConfig, InterlockState, Verdict};
use rt_core::path::PathSample;
use rt_core::progress::{StrokeConfig, StrokeProgress, sample_at};
use rt_core::resolved_rate::{rate_parts, scale_into};
use rt_core::track_sample::TrackSample;
use rt_core::trajectory::TrackedPath;
use rt_core::whole_body_ik::{Posture, ball_pose, solve, solve_tracking};
use rt_core::{Point, Real, Vector};

/// Why the controller could not be built. Codes in the 1100 block.
#[derive(Debug, thiserror::Error)]
pub enum ControlError {
    /// A stage rejected its config or the model.
    #[error("control setup: {0}")]
    Setup(#[from] rt_core::Error),
    /// The trajectory generator could not be built.
    #[error("control setup: {0}")]
    Motion(#[from] crate::motion::MotionError),
}

impl ControlError {
    /// Stable numeric code.
    pub fn code(&self) -> u16 {
        match self {
            ControlError::Setup(_) => 1100,
            ControlError::Motion(_) => 1101,
        }
    }
}

/// Everything one cycle reads.
#[derive(Debug, Clone, Copy)]
pub struct ControlInputs {
    /// Now (CLOCK_MONOTONIC ns), the cycle's wake-up.
    pub now_ns: u64,
    /// The robot's measured state, or why there is none.
    pub state: Result<JointState, RobotError>,
    /// The newest track sample, if one arrived since the last cycle.
    pub sample: Option<TrackSample>,
    /// Its timings, for telemetry.
    pub frame: Option<FrameRecord>,
    /// Deadlines missed since the previous cycle ([`crate::rt::Wake::missed`]): its overrun, or
    /// the grid points a stall skipped. Each counts in the interlock's miss budget.
    pub deadline_misses: u32,
    /// The capture side reports the camera lost.
    pub camera_lost: bool,
    /// A shutdown signal arrived.
    pub shutdown: bool,
    /// An operator command, if one arrived.
    pub command: Option<CommandRequest>,
}

/// What one cycle produced.
#[derive(Debug, Clone, Copy)]
pub struct ControlOutput {
    /// The command sample to send.
    pub command: JointCommand,
    /// The answer to this cycle's operator command.
    pub reply: Option<CommandReply>,
    /// The interlock's verdict.
    pub verdict: Verdict,
    /// The motion has come to rest after a shutdown: the daemon may exit.
    pub shutdown_complete: bool,
}

/// How far inside its URDF range every commanded joint target stays (m or rad).
pub const LIMIT_MARGIN: Real = 0.005;

/// Weight of the newest finite difference in the target's smoothed velocity (per cycle): 0.1 at
/// 100 Hz is a 0.1 s time constant, a few camera frames.
pub const FEED_FORWARD_SMOOTHING: Real = 0.1;

/// Reply codes of operator commands (0 = accepted).
pub mod reply_code {
    /// Re-arm refused by the interlock (see the message).
    pub const REARM_REFUSED: u16 = 1;
    /// Start refused: not armed.
    pub const NOT_ARMED: u16 = 2;
    /// Start refused: a stroke is in progress or stopping.
    pub const BUSY: u16 = 3;
    /// Start refused: no tracked path yet.
    pub const NO_PATH: u16 = 4;
}

/// The model's stroke in the world frame, fixed at start.
#[derive(Debug, Clone)]
pub struct WorldModel {
    /// Base stroke path (odom, at model time).
    pub path: Vec<PathSample>,
    /// Contact poses along it.
    pub poses: Vec<ContactPose>,
    /// The camera's pose when the model frame was captured.
    pub world_from_cam0: Isometry3<Real>,
    /// Model centroid (odom): the interlock measures the back's speed there.
    pub centroid: Point,
    /// Each path sample's coordinate along the spine axis in the model's camera frame (the
    /// tracker's band layout), so that it moves with the back's local transform there.
    pub axis_s: Vec<Real>,
}

impl WorldModel {
    /// Moves a camera-frame model (path, poses, centroid) into the world frame; `spine` is the
    /// tracker's band axis in the camera frame (each sample's coordinate along it is kept).
    pub fn from_camera(
        path: &[PathSample],
        poses: &[ContactPose],
        centroid_cam: &Point,
        world_from_cam0: &Isometry3<Real>,
        spine: &rt_core::segmented::Axis,
    ) -> Result<Self, rt_core::Error> {
        let r = rt_core::trajectory::rigid_rotation(world_from_cam0)?;
        let axis = spine;
        Ok(Self {
            axis_s: path.iter().map(|s| axis.coordinate(&s.position)).collect(),
            path: path.iter().map(|s| rt_core::trajectory::move_sample(s, world_from_cam0, &r)).collect(),
            poses: poses.iter().map(|p| rt_core::trajectory::move_pose(p, world_from_cam0, &r)).collect(),
            world_from_cam0: *world_from_cam0,
            centroid: world_from_cam0 * centroid_cam,
        })
    }
}

/// The control loop's state.
pub struct Controller {
    cfg: ControlConfig,
    dt: Real,
    interlock: Interlock,
    model: WorldModel,
    tracked: TrackedPath,
    progress: StrokeProgress,
    limiter: JerkLimiter,
    limits: JointLimits,
    phase: Phase,
    interrupted: Phase,
    sigma: Real,
    from: BallTarget,
    seg_len: Real,
    phase_cycles: u64,
    ik_prev: Option<HsrJoints>,
    nominal: HsrJoints,
    target_prev: Option<Point>,
    target_velocity: Vector,
    /// This cycle's [`CycleRecord::rate_held`].
    rate_held: u16,
    /// Joints latched braking before a limit ([`super::limit_cap`]).
    limit_brake: LimitBrake,
    history: JointHistory,
    last_state: Option<JointState>,
    joints: HsrJoints,
    cycle: u64,
    deadline_misses: u64,
    motion_failed: bool,
    /// The closed-form stop's state while it replaces ruckig's ([`Self::stop`]).
    fallback: Option<MotionState>,
    auto_armed: bool,
    auto_started: bool,
    last_trip: TripRecord,
    deadline_budget: u32,
    /// The back-off after a stop in contact ([`super::release`]).
    release: Release,
    /// This cycle's Cartesian target (None outside the moving phases and the release).
    target: Option<BallTarget>,
}

impl Controller {
    /// Sizes everything; the robot is assumed at `start` (the trajectory generator starts there,
    /// at rest).
    pub fn new(
        cfg: &ControlConfig,
        interlock: &InterlockConfig,
        stroke: &StrokeConfig,
        limits: &JointLimits,
        model: WorldModel,
        start: &HsrJoints,
    ) -> Result<Self, ControlError> {
        let dt = 1.0 / cfg.control.rate_hz;
        let mut il = Interlock::new(interlock)?;
        il.set_reference_point(model.centroid);
        let mut tracked = TrackedPath::new(model.path.len());
        tracked.update(&model.path, &model.poses, &Isometry3::identity())?;
        let mut limiter = JerkLimiter::new(limits, dt)?;
        limiter.reset(&MotionState { position: to_array(start), ..MotionState::default() })?;
        let here = ball_target_of(start, &cfg.ik.ball_in_hand);
        Ok(Self {
            cfg: cfg.clone(),
            dt,
            interlock: il,
            model,
            tracked,
            progress: StrokeProgress::new(stroke)?,
            limiter,
            limits: *limits,
            phase: Phase::Starting,
            interrupted: Phase::Idle,
            sigma: 0.0,
            from: here,
            seg_len: 0.0,
            phase_cycles: 0,
            ik_prev: None,
            nominal: *start,
            target_prev: None,
            target_velocity: Vector::zeros(),
            rate_held: 0,
            limit_brake: LimitBrake::default(),
            history: JointHistory::default(),
            last_state: None,
            joints: *start,
            cycle: 0,
            deadline_misses: 0,
            motion_failed: false,
            fallback: None,
            auto_armed: false,
            auto_started: false,
            last_trip: TripRecord::default(),
            deadline_budget: interlock.deadline_overrun_budget,
            target: None,
            release: Release::new(ReleaseConfig {
                force_limit_n: interlock.contact_force_max_n,
                speed_m_s: cfg.control.release_speed_m_s,
                clearance_m: cfg.control.release_clearance_m,
                max_m: cfg.control.release_max_m,
            }),
        })
    }

    /// The stroke phase.
    pub fn phase(&self) -> Phase {
        self.phase
    }

    /// The interlock (read-only: state, trips).
    pub fn interlock(&self) -> &Interlock {
        &self.interlock
    }

    /// Deadline misses in the interlock's window are within its budget (the watchdog's test).
    pub fn deadline_budget_ok(&self) -> bool {
        self.interlock.deadline_misses() <= self.deadline_budget
    }

    /// The last measured joints.
    pub fn measured_joints(&self) -> HsrJoints {
        self.joints
    }

    /// The head camera's pose in `odom` for the last measured joints.
    pub fn camera_pose(&self) -> Isometry3<Real> {
        head_camera_pose(&self.joints, &self.cfg.mount)
    }

    /// Ball centre in `hand_palm_link` (m).
    pub fn ball_in_hand(&self) -> [Real; 3] {
        self.cfg.ik.ball_in_hand
    }

    /// The tracked path (world frame).
    pub fn tracked_path(&self) -> &TrackedPath {
        &self.tracked
    }

    /// The ball target of the last step (None when it had none): what the IK and the
    /// workspace check judged, for an observer that checks reachability on its own.
    pub fn target(&self) -> Option<BallTarget> {
        self.target
    }

    /// Test hook: the jerk limiter fails every step and reset with `error` from now on (None:
    /// it works again), as a broken ruckig would.
    #[cfg(test)]
    pub(crate) fn inject_motion_failure(&mut self, error: Option<crate::motion::MotionError>) {
        self.limiter.inject_failure(error);
    }

    /// Whether the closed-form stop has replaced ruckig's ([`Self::stop`]).
    pub fn on_fallback_stop(&self) -> bool {
        self.fallback.is_some()
    }

    /// One control cycle (see the module doc). Never allocates.
    pub fn step(&mut self, inp: &ControlInputs, rec: &mut CycleRecord) -> ControlOutput {
        let (force, link_lost) = self.take_state(inp);
        let in_world = inp.sample.and_then(|s| self.sample_to_world(&s));
        let new_sample = in_world.map(|(s, _)| s);
        if let Some((s, cam)) = in_world.filter(|(s, _)| s.finite) {
            // A rejected T (not rigid, non-finite) leaves the previous path; the interlock
            // judges the sample on its own. With the back's local transforms, each path sample
            // moves with the one where it lies (camera frames into odom as for T).
            let m = &self.model;
            let _ = match s.local {
                Some(local) => {
                    let cam0_inv = m.world_from_cam0.inverse();
                    self.tracked.update_local(&m.path, &m.poses, |i| {
                        cam * local.transform_at(m.axis_s.get(i).copied().unwrap_or(Real::NAN)) * cam0_inv
                    })
                }
                None => self.tracked.update(&m.path, &m.poses, &s.transform),
            };
        }
        let operator_stop = matches!(inp.command.map(|c| c.command), Some(OperatorCommand::Stop));
        if self.phase == Phase::Starting && new_sample.is_some() {
            self.phase = Phase::Idle;
        }

        // Target and IK for this cycle.
        self.rate_held = 0;
        let mut ik_infeasible = false;
        let mut workspace_limit = false;
        let mut ik_error = 0.0;
        let target = if self.is_moving_phase() {
            self.phase_target()
        } else if self.phase == Phase::Release {
            self.release_target(force)
        } else {
            None
        };
        self.target = target;
        let mut q_target = None;
        if let Some(t) = &target {
            workspace_limit = !in_box(&t.centre, &self.cfg.workspace);
            // The first solution of a stroke (and after any stop) is seeded at the command
            // stream; every later one at the previous solution, so that the joint target is a
            // continuous function of the Cartesian one and does not depend on how far the
            // jerk-limited command lags (seeding at the lagging command fed that lag back into
            // the target and made the redundant joints oscillate). The null-space pull toward
            // the posture where the phase began keeps the redundant joints from drifting.
            let rep = match self.ik_prev {
                Some(prev) => {
                    let posture = Posture { nominal: self.nominal, gain: self.cfg.ik_posture_gain };
                    solve_tracking(&self.cfg.ik, &prev, &t.centre, &t.axis, &posture)
                }
                None => solve(
                    &self.cfg.ik,
                    &from_array(&self.command_state().position, &self.joints),
                    &t.centre,
                    &t.axis,
                ),
            };
            match rep {
                Ok(rep) => {
                    ik_error = rep.position_error_m;
                    if self.ik_prev.is_none() {
                        self.nominal = rep.joints;
                    }
                    self.ik_prev = Some(rep.joints);
                    q_target = Some(rep.joints);
                }
                Err(_) => ik_infeasible = true,
            }
        }
        if self.phase == Phase::Retreat {
            q_target = Some(self.cfg.home);
        }

        let verdict = self.interlock.evaluate(&CycleInputs {
            now_ns: inp.now_ns,
            sample: new_sample,
            ik_infeasible,
            joint_limit: first_limit_violation(&self.joints).is_some(),
            motion_infeasible: std::mem::take(&mut self.motion_failed),
            workspace_limit,
            contact_force_n: force,
            deadline_misses: inp.deadline_misses,
            camera_lost: inp.camera_lost,
            robot_link_lost: link_lost,
            operator_stop,
            shutdown: inp.shutdown,
        });
        if let Some(t) = verdict.trip.filter(|_| verdict.tripped_now) {
            self.last_trip = TripRecord {
                reason_code: t.reason.code(),
                value: t.value,
                limit: t.limit,
                cycle: t.cycle,
                seq: t.seq,
            };
        }

        let moving = self.is_moving_phase() || self.phase == Phase::Retreat;
        // Nothing moves on the closed-form stop: it only brakes and holds (see Self::stop).
        let state = if self.phase == Phase::Release {
            self.release_command(q_target, target, link_lost || workspace_limit)
        } else {
            match (moving && verdict.may_move && self.fallback.is_none(), q_target, target) {
                // Only the moving phases have a Cartesian target; the retreat has home.
                (true, Some(q), Some(t)) => self.command_rate(&t, &q),
                (true, Some(q), None) => self.retreat_towards(&q),
                _ => {
                    if moving {
                        self.interrupted = self.phase;
                        self.phase = Phase::Stopping;
                        self.progress.pause();
                    }
                    self.ik_prev = None;
                    self.target_prev = None;
                    self.stop()
                }
            }
        };
        if self.phase == Phase::Stopping && at_rest(&state) {
            self.phase = Phase::Hold;
        }
        // One forward kinematics of the command per cycle: the tracking error, the phase's
        // arrival test and the release's start all use it.
        let cmd_ball = ball_target_of(&from_array(&state.position, &self.joints), &self.cfg.ik.ball_in_hand);
        if self.phase == Phase::Hold && !link_lost && self.fallback.is_none() && self.release.wanted(force) {
            self.begin_release(cmd_ball);
        }
        let tracking_error = target.map_or(0.0, |t| (cmd_ball.centre - t.centre).norm());
        if moving && verdict.may_move {
            self.advance_phase(&cmd_ball, target.as_ref());
        }
        let reply = inp.command.map(|c| self.handle_command(c, inp.now_ns));
        self.automatic(inp.now_ns);

        self.deadline_misses += u64::from(inp.deadline_misses);
        *rec = CycleRecord {
            cycle: self.cycle,
            deadline_misses_total: self.deadline_misses,
            phase: self.phase,
            arm: arm_state(&self.interlock.state()),
            failing: verdict.failing,
            trip: if verdict.trip.is_some() { self.last_trip } else { TripRecord::default() },
            tripped_now: verdict.tripped_now,
            frame: inp.frame,
            s_m: self.progress.s_m(),
            length_m: self.tracked.length_m(),
            q_cmd: state.position,
            v_cmd: state.velocity,
            a_cmd: state.acceleration,
            contact_force_n: force,
            ik_error_m: ik_error,
            tracking_error_m: tracking_error,
            rate_held: self.rate_held,
            ..*rec
        };
        self.cycle += 1;
        let shutdown_complete = inp.shutdown && !moving && self.phase != Phase::Release && at_rest(&state);
        ControlOutput {
            command: JointCommand {
                position: state.position,
                velocity: state.velocity,
                acceleration: state.acceleration,
            },
            reply,
            verdict,
            shutdown_complete,
        }
    }

    /// Reads the measured state; returns (contact force, robot link lost).
    fn take_state(&mut self, inp: &ControlInputs) -> (Real, bool) {
        match inp.state {
            Ok(s) => {
                self.history.push(s.t_ns, s.joints);
                self.joints = s.joints;
                self.last_state = Some(s);
                let age_s = inp.now_ns.saturating_sub(s.t_ns) as Real * 1e-9;
                (s.contact_force_n, age_s > self.cfg.joint_state_timeout_s)
            }
            Err(_) => (self.last_state.map_or(0.0, |s| s.contact_force_n), true),
        }
    }

    /// `s` in the world frame, with the camera's pose at its capture time.
    fn sample_to_world(&self, s: &TrackSample) -> Option<(TrackSample, Isometry3<Real>)> {
        let j = self.history.at(s.t_capture_ns)?;
        let cam = head_camera_pose(&j, &self.cfg.mount);
        Some((to_world(s, &cam, &self.model.world_from_cam0), cam))
    }

    fn is_moving_phase(&self) -> bool {
        matches!(self.phase, Phase::Approach | Phase::Descend | Phase::Follow | Phase::LiftOff)
    }

    /// Descending onto, following or lifting off the back: where the ball's path matters more
    /// than how fast the robot gets into posture.
    fn on_the_back(&self) -> bool {
        matches!(self.phase, Phase::Descend | Phase::Follow | Phase::LiftOff)
    }

    /// The contact pose at the current arc length on the tracked path.
    fn pose_at_s(&self) -> Option<ContactPose> {
        sample_at(&self.tracked, self.progress.s_m()).ok().map(|(p, _)| p)
    }

    /// This cycle's Cartesian target of the current phase.
    fn phase_target(&self) -> Option<BallTarget> {
        let pose = self.pose_at_s()?;
        let off = self.cfg.control.approach_offset_m;
        Some(match self.phase {
            Phase::Approach => blend(&self.from, &above(&pose, off), self.sigma),
            Phase::Descend => blend(&above(&pose, off), &on(&pose), self.sigma),
            Phase::Follow => on(&pose),
            Phase::LiftOff => blend(&on(&pose), &above(&pose, off), self.sigma),
            _ => return None,
        })
    }

    /// A jerk-limited step of the resolved-rate law toward Cartesian target `t`, the redundant
    /// joints drawn toward this cycle's IK solution `q_ik` (see [`rt_core::resolved_rate`]).
    /// The target's own velocity is its smoothed finite difference (it moves with the stroke's
    /// arc length and the back). Velocities are scaled down together to 90 % of the limits, so
    /// the ball keeps its direction, and each is capped before its joint's limit
    /// ([`Self::limit_cap`]); a capped joint is held at its cap while the others take its share.
    fn command_rate(&mut self, t: &BallTarget, q_ik: &HsrJoints) -> MotionState {
        let raw = self.target_prev.map_or(Vector::zeros(), |p| (t.centre - p) / self.dt);
        self.target_velocity = match self.target_prev {
            Some(_) => self.target_velocity + (raw - self.target_velocity) * FEED_FORWARD_SMOOTHING,
            None => Vector::zeros(),
        };
        self.target_prev = Some(t.centre);
        let cur = self.limiter.state();
        self.limit_brake.update(&cur, &self.limits, self.dt);
        let here = from_array(&cur.position, &self.joints);
        let Some((mut v, held)) = self.solve_capped(&cur, &here, t, q_ik) else {
            self.motion_failed = true;
            return self.stop();
        };
        self.rate_held = held;
        for (k, vk) in v.iter_mut().enumerate() {
            let cap = self.limit_cap(k, &cur, *vk);
            *vk = vk.clamp(-cap, cap);
        }
        match self.limiter.step_velocity(&v) {
            Ok(r) => r.state,
            Err(_) => {
                self.motion_failed = true;
                self.stop()
            }
        }
    }

    /// The rate law's joint velocities, scaled into 90 % of the limits, with every joint whose
    /// cap ([`Self::limit_cap`]) binds held at it and, on the back, every joint asked for more
    /// than its acceleration reaches in `rate_accel_horizon_s` held at that reach; the rest are
    /// solved again (each pass holds at least one more joint, so at most 9 solves of the 6×6
    /// system, all on the stack), and the [`CycleRecord::rate_held`] mask of the held ones.
    /// None: the solve failed.
    fn solve_capped(
        &self,
        cur: &MotionState,
        here: &HsrJoints,
        t: &BallTarget,
        q_ik: &HsrJoints,
    ) -> Option<([Real; 8], u16)> {
        let gains = self.cfg.rate;
        let limits = self.limits.velocity.map(|l| 0.9 * l);
        let on_the_back = self.on_the_back();
        let horizon = if on_the_back { self.cfg.rate_accel_horizon_s } else { 0.0 };
        let mut fixed = [None; 8];
        let mut mask = 0u16;
        let mut v = [0.0; 8];
        for _ in 0..=8 {
            let parts = rate_parts(
                &self.cfg.ik,
                here,
                &t.centre,
                &t.axis,
                &self.target_velocity,
                q_ik,
                &gains,
                &fixed,
            )
            .ok()?;
            v = if on_the_back {
                parts.combine(&limits)
            } else {
                let mut v = parts.sum();
                scale_into(&mut v, &limits);
                v
            };
            let mut held = false;
            for k in 0..8 {
                if fixed[k].is_some() {
                    continue;
                }
                let cap = self.limit_cap(k, cur, v[k]);
                // At the limit cap first; else within what the joint's acceleration reaches
                // over the horizon (never past the cap). The others are solved again to take
                // the share it cannot.
                let hold = if v[k].abs() > cap {
                    Some((cap.copysign(v[k]), k))
                } else if horizon > 0.0 {
                    let reach = self.limits.acceleration[k] * horizon;
                    within_reach(v[k], cur.velocity[k], reach).map(|b| (b.max(-cap).min(cap), 8 + k))
                } else {
                    None
                };
                if let Some((value, bit)) = hold {
                    fixed[k] = Some(value);
                    mask |= 1 << bit;
                    held = true;
                }
            }
            if !held {
                break;
            }
        }
        Some((v, mask))
    }

    /// The largest |velocity| joint `k` may be commanded in the direction of `vk` from state
    /// `cur` ([`limit_cap`]): what can still brake before its limit less [`LIMIT_MARGIN`], and
    /// zero while the joint is latched braking that way (the latch was updated from `cur` at the
    /// top of [`Self::command_rate`]). The stream lags its target, so the braking speed alone
    /// let the lift reach its lower limit still moving at 3 cm/s (2 joint_limit trips in 20
    /// yaw/higher strokes); zero makes ruckig brake this cycle, not the next, and the latch
    /// keeps it braking.
    fn limit_cap(&self, k: usize, cur: &MotionState, vk: Real) -> Real {
        limit_cap(k, cur, vk, &self.limits, &self.limit_brake)
    }

    /// A time-synchronised jerk-limited step of the retreat towards joint target `q` (home),
    /// kept [`LIMIT_MARGIN`] inside each joint's range; arriving ends the stroke and disarms.
    fn retreat_towards(&mut self, q: &HsrJoints) -> MotionState {
        let mut qa = to_array(q);
        for (x, (_, lo, hi, _)) in qa.iter_mut().zip(WHOLE_BODY_LIMITS.iter()) {
            *x = x.clamp(lo + LIMIT_MARGIN, hi - LIMIT_MARGIN);
        }
        match self.limiter.step_position(&MotionState { position: qa, ..MotionState::default() }) {
            Ok(r) => {
                if r.status == StepStatus::Finished {
                    self.phase = Phase::Done;
                    self.interlock.disarm();
                }
                r.state
            }
            Err(_) => {
                self.motion_failed = true;
                self.stop()
            }
        }
    }

    /// The jerk-limited stop (or the hold once at rest).
    ///
    /// When ruckig's stop fails (or failed in an earlier cycle of this stop), the stop goes on
    /// in closed form ([`fallback_stop`]: each joint's time-optimal jerk-limited deceleration
    /// from the last commanded state, within every velocity, acceleration and jerk limit), and
    /// every such cycle is flagged motion_infeasible for the next cycle's interlock. Once at
    /// rest the limiter is reset there; until a reset succeeds the fallback holds the position
    /// and the flag stays raised, so the trip cannot be re-armed while ruckig is broken. (The
    /// stop used to command the last position with the velocity zeroed: a step in velocity
    /// and acceleration far beyond the jerk limit.)
    fn stop(&mut self) -> MotionState {
        if let Some(s) = self.fallback {
            return self.fallback_step(&s);
        }
        match self.limiter.step_stop() {
            Ok(r) => r.state,
            Err(_) => {
                let s = self.limiter.state();
                self.fallback_step(&s)
            }
        }
    }

    /// This cycle's release target, or None once the release is over (the stop follows).
    fn release_target(&mut self, force: Real) -> Option<BallTarget> {
        let ball = ball_target_of(
            &from_array(&self.command_state().position, &self.joints),
            &self.cfg.ik.ball_in_hand,
        );
        match self.release.step(force, &ball.centre, self.dt) {
            ReleaseStep::Move(t) => Some(t),
            ReleaseStep::Done => None,
        }
    }

    /// The release's command: the only motion under a latched stop, away from the back, while
    /// the robot is heard and commandable and the target is reachable and inside the workspace
    /// (`blocked` = link lost or outside it); anything else ends it.
    fn release_command(
        &mut self,
        q_target: Option<HsrJoints>,
        target: Option<BallTarget>,
        blocked: bool,
    ) -> MotionState {
        match (q_target, target) {
            (Some(q), Some(t)) if !blocked && self.fallback.is_none() => {
                let s = self.command_rate(&t, &q);
                if self.motion_failed { self.end_release() } else { s }
            }
            _ => self.end_release(),
        }
    }

    /// Starts backing off from the commanded ball `at` (at rest, the stop latched).
    fn begin_release(&mut self, at: BallTarget) {
        self.release.begin(at);
        self.ik_prev = None;
        self.target_prev = None;
        self.phase = Phase::Release;
    }

    /// Ends the release (done, or aborted): the jerk-limited stop, then Hold again.
    fn end_release(&mut self) -> MotionState {
        self.release.end();
        self.ik_prev = None;
        self.target_prev = None;
        self.phase = Phase::Stopping;
        self.stop()
    }

    /// One cycle of the closed-form stop from `s` (see [`Self::stop`]).
    fn fallback_step(&mut self, s: &MotionState) -> MotionState {
        let next = fallback_stop::step(s, &self.limits, self.dt);
        if fallback_stop::at_rest(&next) && self.limiter.reset(&next).is_ok() {
            self.fallback = None;
        } else {
            self.motion_failed = true;
            self.fallback = Some(next);
        }
        next
    }

    /// The commanded state the stream continues from: the fallback stop's while it runs.
    fn command_state(&self) -> MotionState {
        self.fallback.unwrap_or_else(|| self.limiter.state())
    }

    /// Moves σ, s and the phase on after a cycle that moved.
    fn advance_phase(&mut self, cmd_ball: &BallTarget, target: Option<&BallTarget>) {
        self.phase_cycles += 1;
        let c = &self.cfg.control;
        let arrived = target.is_none_or(|t| (cmd_ball.centre - t.centre).norm() <= c.arrive_tolerance_m);
        let step = |speed: Real, len: Real| speed * self.dt / len.max(1e-3);
        match self.phase {
            Phase::Approach => {
                self.sigma = (self.sigma + step(c.approach_speed_m_s, self.seg_len)).min(1.0);
                if self.sigma >= 1.0 && arrived {
                    self.enter(Phase::Descend, c.approach_offset_m);
                }
            }
            Phase::Descend => {
                self.sigma = (self.sigma + step(c.descend_speed_m_s, c.approach_offset_m)).min(1.0);
                if self.sigma >= 1.0 && arrived {
                    self.progress.resume();
                    self.enter(Phase::Follow, 0.0);
                }
            }
            Phase::Follow => {
                let done = self.progress.advance(self.dt).is_ok_and(|a| a.finished);
                if done {
                    self.enter(Phase::LiftOff, c.approach_offset_m);
                }
            }
            Phase::LiftOff => {
                self.sigma = (self.sigma + step(c.descend_speed_m_s, c.approach_offset_m)).min(1.0);
                if self.sigma >= 1.0 && arrived {
                    self.enter(Phase::Retreat, 0.0);
                }
            }
            _ => {}
        }
    }

    fn enter(&mut self, phase: Phase, seg_len: Real) {
        if let Some(q) = self.ik_prev {
            self.nominal = q;
        }
        self.phase = phase;
        self.sigma = 0.0;
        self.seg_len = seg_len;
        self.phase_cycles = 0;
    }

    /// Begins (or resumes, from Hold) a stroke: approach to the pose above the current s.
    fn begin(&mut self) {
        let resume = self.phase == Phase::Hold;
        self.ik_prev = None;
        self.target_prev = None;
        let cmd = from_array(&self.command_state().position, &self.joints);
        self.from = ball_target_of(&cmd, &self.cfg.ik.ball_in_hand);
        if !resume {
            let _ = self.progress.reset(self.tracked.length_m());
        }
        self.progress.pause();
        if resume && self.interrupted == Phase::Retreat {
            self.enter(Phase::Retreat, 0.0);
            return;
        }
        let above_s = self.pose_at_s().map(|p| above(&p, self.cfg.control.approach_offset_m));
        let len = above_s.map_or(0.0, |t| (t.centre - self.from.centre).norm());
        self.enter(Phase::Approach, len);
    }

    fn handle_command(&mut self, c: CommandRequest, now_ns: u64) -> CommandReply {
        let reply = |ok: bool, code: u16, message: &'static str| CommandReply { id: c.id, ok, code, message };
        match c.command {
            OperatorCommand::Stop => reply(true, 0, "stopping"),
            OperatorCommand::Arm => match self.interlock.rearm(now_ns) {
                Ok(()) => {
                    self.release.reset();
                    reply(true, 0, "armed")
                }
                Err(e) => reply(false, reply_code::REARM_REFUSED, rearm_message(&e)),
            },
            OperatorCommand::Start => {
                if self.interlock.state() != InterlockState::Armed {
                    reply(false, reply_code::NOT_ARMED, "not armed: arm first")
                } else if !matches!(self.phase, Phase::Idle | Phase::Done | Phase::Hold) {
                    reply(false, reply_code::BUSY, "a stroke is in progress or stopping")
                } else if self.tracked.is_empty() {
                    reply(false, reply_code::NO_PATH, "no tracked path yet")
                } else {
                    self.begin();
                    reply(true, 0, "stroke started")
                }
            }
        }
    }

    /// `control.auto_arm` / `auto_start`: once each, from the initial state only — never after
    /// a trip (a latched stop always needs a person).
    fn automatic(&mut self, now_ns: u64) {
        let c = &self.cfg.control;
        if c.auto_arm
            && !self.auto_armed
            && self.interlock.state() == InterlockState::Disarmed
            && self.phase == Phase::Idle
            && self.interlock.rearm(now_ns).is_ok()
        {
            self.auto_armed = true;
        }
        if c.auto_start
            && !self.auto_started
            && self.auto_armed
            && self.phase == Phase::Idle
            && self.interlock.state() == InterlockState::Armed
        {
            self.auto_started = true;
            self.begin();
        }
    }
}

/// Ball centre and approach axis for joints `j`.
/// `vk` brought within `reach` of the present velocity `v0`, or None when it already is.
fn within_reach(vk: Real, v0: Real, reach: Real) -> Option<Real> {
    let bounded = vk.max(v0 - reach).min(v0 + reach);
    (bounded != vk).then_some(bounded)
}

fn ball_target_of(j: &HsrJoints, ball_in_hand: &[Real; 3]) -> BallTarget {
    let (centre, axis) = ball_pose(j, ball_in_hand);
    BallTarget { centre, axis }
}

/// Velocity and acceleration all (numerically) zero.
fn at_rest(s: &MotionState) -> bool {
    s.velocity.iter().chain(&s.acceleration).all(|v| v.abs() < 1e-6)
}

fn arm_state(s: &InterlockState) -> ArmState {
    match s {
        InterlockState::Disarmed => ArmState::Disarmed,
        InterlockState::Armed => ArmState::Armed,
        InterlockState::Tripped(_) => ArmState::Tripped,
    }
}

fn rearm_message(e: &rt_core::interlock::RearmRefused) -> &'static str {
    use rt_core::interlock::RearmRefused as R;
    match e {
        R::ShutdownLatched => "refused: shutting down",
        R::StillFailing(_) => "refused: conditions still failing (see status)",
        R::NotHealthyLongEnough { .. } => "refused: not healthy for long enough yet",
        R::NoRecentEvaluation { .. } => "refused: no recent interlock evaluation",
    }
}
