//! The safety interlock: evaluated once per control cycle, before the command is computed, it
//! decides whether the robot may move. Pure, allocation-free, O(1) per cycle.
//!
//! States:
//! - **Disarmed** (initial): the robot must not move. Failures are reported but do not trip,
//!   except Shutdown, which trips and latches from any state.
//! - **Armed**: may move while every condition holds. Any failure → Tripped.
//! - **Tripped**: latched with the *first* trip (highest-priority failing reason of the cycle it
//!   happened in); later failures never overwrite it. Only [`Interlock::rearm`] clears it.
//!
//! [`Interlock::rearm`] (also the way out of Disarmed) is accepted only after
//! `rearm_healthy_cycles` consecutive cycles with nothing failing, and never after a Shutdown.
//!
//! Samples: the interlock remembers the newest [`TrackSample`] it was given (higher `seq` than
//! the one it holds; equal or lower `seq` is ignored) and the one before it. `CycleInputs::sample`
//! may be the newest the daemon has or `None`; either way the age check runs on the remembered
//! one, so a tracker that stops producing goes stale after `stale_max_s`.

mod checks;
mod config;
mod cycle;
mod jump_noise;
mod reason;
mod window;

#[cfg(test)]
mod tests;

pub use checks::{Fault, Motion, motion, rotation_angle};
pub use config::{FitnessGate, InterlockConfig, MAX_DEADLINE_WINDOW};
pub use cycle::{CycleInputs, InterlockState, Verdict};
pub use reason::{NO_SEQ, RearmRefused, Trip, TripReason};

use crate::Point;
use crate::depth_loss::NO_DEPTH_SHARE_MAX;
use crate::error::Error;
use crate::track_sample::TrackSample;
use checks::{above, below, elapsed_s, flag, pose_jump, sample_non_finite};
use window::MissWindow;

/// The interlock's state machine; sized at construction, no allocation afterwards.
#[derive(Debug, Clone)]
pub struct Interlock {
    cfg: InterlockConfig,
    state: InterlockState,
    cycle: u64,
    last_now_ns: Option<u64>,
    failing: u32,
    failing_since_trip: u32,
    healthy_cycles: u64,
    tripped_cycles: u64,
    newest: Option<TrackSample>,
    previous: Option<TrackSample>,
    misses: MissWindow,
    shutdown_latched: bool,
    reference: Point,
    unconverged_run: u32,
}

/// Default reference point for the translational speed: 1 m in front of the camera, where the
/// paper's back is. The daemon sets the model's centroid with [`Interlock::set_reference_point`].
pub const DEFAULT_REFERENCE_POINT: [f64; 3] = [0.0, 0.0, 1.0];

impl Interlock {
    /// Validates the config; starts Disarmed with no sample seen.
    pub fn new(cfg: &InterlockConfig) -> Result<Self, Error> {
        cfg.validate()?;
        let [x, y, z] = DEFAULT_REFERENCE_POINT;
        Ok(Self {
            cfg: *cfg,
            state: InterlockState::Disarmed,
            cycle: 0,
            last_now_ns: None,
            failing: 0,
            failing_since_trip: 0,
            healthy_cycles: 0,
            tripped_cycles: 0,
            newest: None,
            previous: None,
            misses: MissWindow::new(cfg.deadline_window),
            shutdown_latched: false,
            reference: Point::new(x, y, z),
            unconverged_run: 0,
        })
    }

    /// Sets the point (model frame, m) whose motion is the back's translational speed.
    pub fn set_reference_point(&mut self, p: Point) {
        self.reference = p;
    }

    /// The point whose motion is the back's translational speed (model frame, m).
    pub fn reference_point(&self) -> Point {
        self.reference
    }

    /// Checks every condition for this cycle and advances the state machine.
    pub fn evaluate(&mut self, inp: &CycleInputs) -> Verdict {
        self.take_sample(inp.sample);
        let faults = self.faults(inp);
        self.last_now_ns = Some(inp.now_ns);
        let seq = self.newest.map_or(NO_SEQ, |s| s.seq);
        let cycle = self.cycle;
        let trip_of = |r: TripReason| {
            faults[usize::from(r.code() - 1)].map(|f| Trip {
                reason: r,
                value: f.value,
                limit: f.limit,
                cycle,
                seq,
            })
        };
        let failing = TripReason::ALL.iter().filter(|r| trip_of(**r).is_some()).fold(0, |m, r| m | r.bit());
        let first_failing = TripReason::first_in(failing).and_then(trip_of);
        self.failing = failing;
        self.healthy_cycles = if failing == 0 { self.healthy_cycles + 1 } else { 0 };
        self.shutdown_latched |= inp.shutdown;
        let mut tripped_now = false;
        let trip_now = match self.state {
            InterlockState::Armed => first_failing,
            InterlockState::Disarmed if inp.shutdown => trip_of(TripReason::Shutdown),
            _ => None,
        };
        if let Some(t) = trip_now {
            self.state = InterlockState::Tripped(t);
            self.tripped_cycles = 0;
            self.failing_since_trip = 0;
            tripped_now = true;
        }
        if let InterlockState::Tripped(_) = self.state {
            self.tripped_cycles += 1;
            self.failing_since_trip |= failing;
        }
        self.cycle += 1;
        let trip = match self.state {
            InterlockState::Tripped(t) => Some(t),
            _ => None,
        };
        let may_move = self.state == InterlockState::Armed && failing == 0;
        Verdict { may_move, state: self.state, trip, first_failing, failing, tripped_now }
    }

    /// Arms from Disarmed or clears a trip, if the last evaluated cycles allow it; `now_ns` must
    /// be within `stale_max_s` of the last evaluation. Already Armed: accepted, no change.
    pub fn rearm(&mut self, now_ns: u64) -> Result<(), RearmRefused> {
        if self.shutdown_latched {
            return Err(RearmRefused::ShutdownLatched);
        }
        if self.state == InterlockState::Armed {
            return Ok(());
        }
        if self.failing != 0 {
            return Err(RearmRefused::StillFailing(self.failing));
        }
        let required = self.cfg.rearm_healthy_cycles;
        if self.healthy_cycles < required {
            return Err(RearmRefused::NotHealthyLongEnough { healthy_cycles: self.healthy_cycles, required });
        }
        let last = self.last_now_ns.unwrap_or(0);
        let age_ns = (i128::from(now_ns) - i128::from(last)).clamp(i64::MIN.into(), i64::MAX.into()) as i64;
        if !(0.0..=self.cfg.stale_max_s).contains(&elapsed_s(last, now_ns)) {
            return Err(RearmRefused::NoRecentEvaluation { age_ns });
        }
        self.state = InterlockState::Armed;
        Ok(())
    }

    /// Armed → Disarmed (a normal end of motion, not a trip). A latched trip stays latched.
    pub fn disarm(&mut self) {
        if self.state == InterlockState::Armed {
            self.state = InterlockState::Disarmed;
        }
    }

    /// Current state.
    pub fn state(&self) -> InterlockState {
        self.state
    }

    /// Consecutive cycles, up to the last evaluated one, with nothing failing.
    pub fn healthy_cycles(&self) -> u64 {
        self.healthy_cycles
    }

    /// Cycles evaluated since the latch closed (including that one); 0 when not Tripped.
    pub fn tripped_cycles(&self) -> u64 {
        if let InterlockState::Tripped(_) = self.state { self.tripped_cycles } else { 0 }
    }

    /// Mask of the conditions failing in the last evaluated cycle.
    pub fn latest_failing(&self) -> u32 {
        self.failing
    }

    /// Every condition that failed at some cycle since the latch closed.
    pub fn failing_since_trip(&self) -> u32 {
        self.failing_since_trip
    }

    /// Deadline misses in the current window (telemetry).
    pub fn deadline_misses(&self) -> u32 {
        self.misses.misses()
    }

    /// The newest remembered track sample.
    pub fn newest_sample(&self) -> Option<&TrackSample> {
        self.newest.as_ref()
    }

    /// Keeps the newest sample and the one before it (by seq).
    fn take_sample(&mut self, s: Option<TrackSample>) {
        let Some(s) = s else { return };
        if self.newest.is_none_or(|n| s.seq > n.seq) {
            self.previous = self.newest.replace(s);
            let settled = s.converged || s.last_step_m <= self.cfg.unconverged_step_m;
            self.unconverged_run = if settled { 0 } else { self.unconverged_run.saturating_add(1) };
        }
    }

    /// Each condition's failure this cycle, indexed by code − 1.
    fn faults(&mut self, inp: &CycleInputs) -> [Option<Fault>; TripReason::COUNT] {
        use TripReason as R;
        let missed = self.misses.push_misses(inp.deadline_misses);
        let c = &self.cfg;
        let mut f = [None; TripReason::COUNT];
        let mut set = |r: R, v: Option<Fault>| {
            let slot = &mut f[usize::from(r.code() - 1)];
            *slot = slot.or(v);
        };
        set(R::DeadlineOverrun, above(f64::from(missed), f64::from(c.deadline_overrun_budget)));
        if let Some(last) = self.last_now_ns {
            set(R::ClockBackwards, below(elapsed_s(last, inp.now_ns), 0.0));
        }
        match &self.newest {
            None => set(R::FrameStale, Some(Fault { value: f64::INFINITY, limit: c.stale_max_s })),
            Some(s) => {
                let age = elapsed_s(s.t_capture_ns, inp.now_ns);
                set(R::ClockBackwards, below(age, 0.0));
                set(R::FrameStale, above(age, c.stale_max_s));
                set(R::IcpNonFinite, sample_non_finite(s));
                let (run, max) = (self.unconverged_run, c.max_unconverged_frames);
                if run >= max {
                    set(R::IcpNotConverged, Some(Fault { value: f64::from(run), limit: f64::from(max) }));
                }
                let fitness = match c.fitness_gate {
                    FitnessGate::Raw => s.fitness,
                    FitnessGate::Visible => s.fitness_visible,
                };
                set(R::FitnessLow, below(fitness, c.fitness_min));
                set(R::RmseHigh, above(s.rmse_m, c.rmse_max_m));
                set(R::ObjectInFront, above(s.front_share, c.front_share_max));
                set(R::DepthLost, above(s.no_depth_share, NO_DEPTH_SHARE_MAX));
                if let Some(p) = &self.previous {
                    let m = motion(p, s, &self.reference);
                    if m.dt_s > 0.0 {
                        set(
                            R::PoseJump,
                            pose_jump(&m, c.max_speed_m_s, c.max_angular_speed_deg_s, c.pose_noise_sigmas),
                        );
                    } else {
                        set(R::ClockBackwards, Some(Fault { value: m.dt_s, limit: 0.0 }));
                    }
                }
            }
        }
        set(R::IkInfeasible, flag(inp.ik_infeasible));
        set(R::JointLimit, flag(inp.joint_limit));
        set(R::MotionInfeasible, flag(inp.motion_infeasible));
        set(R::WorkspaceLimit, flag(inp.workspace_limit));
        set(R::ContactForceHigh, above(inp.contact_force_n.abs(), c.contact_force_max_n));
        set(R::CameraLost, flag(inp.camera_lost));
        set(R::RobotLinkLost, flag(inp.robot_link_lost));
        set(R::OperatorStop, flag(inp.operator_stop));
        set(R::Shutdown, flag(inp.shutdown));
        f
    }
}
