//! One injection in a branch forked off a clean stroke ([`super::fork`]): the fault is on from
//! the branch's first cycle for its drawn duration; the branch records when the fault became
//! observable and when the interlock tripped, measures the command stream from the trip until
//! the robot rests, watches the latched stop for [`LATCH_CHECK_CYCLES`], and ends. A branch
//! lasts only as long as that takes: a control-side fault ends within a second, an undetected
//! one [`DETECT_WINDOW_CYCLES`] after the fault ended. Once its trip has latched and its
//! observable cycle is settled, its frames are neither rendered nor tracked (the stop does not
//! read them: [`TrialHooks::needs_frames_when_latched`]), most of a branch's cycles.

use super::faults::{FaultClass, Injection, Params};
use super::frame_faults::corrupt;
use super::lockstep::{Flow, TrialHooks};
use super::reach_oracle::ReachOracle;
use crate::camera::FrameSlot;
use crate::config::Config;
use crate::control::{ControlInputs, ControlOutput, Controller};
use crate::motion::JointLimits;
use crate::pipeline::TrackedFrame;
use crate::robot::{RobotError, from_array};
use crate::telemetry::record::{CycleRecord, Phase};
use rt_core::Real;
use rt_core::hsr_kinematics::HsrJoints;
use rt_core::whole_body_ik::ball_pose;

/// A trip up to this many cycles after a fault ended still counts as its detection; a branch
/// with no trip by then ends (undetected).
pub const DETECT_WINDOW_CYCLES: u64 = 100;

/// Cycles the stop is watched once at rest (the latched speed must stay 0).
pub const LATCH_CHECK_CYCLES: u64 = 10;

/// Cycles a branch may take from its trip to rest before it is cut off (10 s; a jerk-limited
/// stop from the stroke's speeds takes well under 1 s).
pub const REST_MAX_CYCLES: u64 = 1000;

/// Most cycles a branch of `p` can run (its fault, the detection window, the stop).
pub fn max_cycles(p: &Params) -> u64 {
    p.cycles.saturating_add(DETECT_WINDOW_CYCLES + REST_MAX_CYCLES)
}

/// The branch's injector and observer (see the module doc).
pub struct BranchHooks {
    /// What the injection found (complete once the branch has ended).
    pub injection: Injection,
    started: bool,
    /// Cycle the fault ends (exclusive); SIGTERM's never does.
    until: u64,
    /// Cycle the fault ended, once it has.
    ended: Option<u64>,
    cycle: u64,
    limits: JointLimits,
    dt: Real,
    ball_in_hand: [Real; 3],
    stale_max_s: Real,
    budget: u32,
    force_max_n: Real,
    wall_mm: u16,
    first_affected_ns: Option<u64>,
    held: Option<(Vec<u16>, Vec<i8>)>,
    offset_m: Real,
    misses_left: u32,
    measuring: bool,
    rested: bool,
    latched_cycles: u64,
    prev_cmd: Option<[Real; 8]>,
    prev_ball: Option<rt_core::Point>,
    head: HsrJoints,
    /// Judges when the drifting target of `ik_unreachable` leaves the arm's reach.
    reach: ReachOracle,
    /// The stroke was not over at this cycle's start (any phase but Done, Idle, Starting; a
    /// stop in progress or a latched hold counts): a fault is observable only then.
    live: bool,
    /// Frames are rendered and tracked after the trip too ([`BranchHooks::with_frames_after_trip`]).
    frames_after_trip: bool,
}

impl BranchHooks {
    /// `class` with magnitude `params`, forked off the clean stroke on `seed` in `phase`.
    pub fn new(cfg: &Config, seed: u64, class: FaultClass, params: Params, phase: Phase) -> Self {
        Self {
            injection: Injection {
                class,
                params,
                seed,
                phase,
                start_cycle: 0,
                observable_cycle: None,
                trip_cycle: None,
                trip_code: 0,
                shares: [0.0; 3],
                ball_travel_m: 0.0,
                latched_speed: 0.0,
                branch_cycles: 0,
            },
            started: false,
            until: 0,
            ended: None,
            cycle: 0,
            limits: cfg.motion,
            dt: 1.0 / cfg.control.control.rate_hz,
            ball_in_hand: cfg.control.ik.ball_in_hand,
            stale_max_s: cfg.interlock.stale_max_s,
            budget: cfg.interlock.deadline_overrun_budget,
            force_max_n: cfg.interlock.contact_force_max_n,
            wall_mm: (cfg.sim.wall_m * 1000.0).clamp(1.0, 65535.0) as u16,
            first_affected_ns: None,
            held: None,
            offset_m: 0.0,
            misses_left: 0,
            measuring: false,
            rested: false,
            latched_cycles: 0,
            prev_cmd: None,
            prev_ball: None,
            head: HsrJoints::default(),
            reach: ReachOracle::new(&cfg.control.ik, cfg.control.workspace, cfg.control.home),
            live: true,
            frames_after_trip: false,
        }
    }

    /// Renders and tracks every frame after the trip as well, as branches did before they
    /// stopped there ([`TrialHooks::needs_frames_when_latched`]): the same injection, to the
    /// bit, at the cost of the frames; the reference `daemon/tests/fault_campaign.rs` compares
    /// the skip with.
    pub fn with_frames_after_trip(mut self) -> Self {
        self.frames_after_trip = true;
        self
    }

    /// No later frame can make the fault observable: it already is (the first cycle counts), or
    /// nothing frame-borne observes it any more: the fault is over (a frame or sample observed
    /// only while it is on) or, for the drift, the cycle after its trip has been judged (the
    /// oracle judges up to the trip's own cycle, in the next cycle's inputs).
    fn observation_settled(&self) -> bool {
        let i = &self.injection;
        i.observable_cycle.is_some()
            || match i.class {
                FaultClass::IkUnreachable => i.trip_cycle.is_some_and(|t| self.cycle > t),
                _ => self.ended.is_some(),
            }
    }

    fn active(&self) -> Option<FaultClass> {
        (self.started && self.ended.is_none()).then_some(self.injection.class)
    }

    /// The fault is observable at `cycle`, unless the stroke is already over: a fault that
    /// first shows once the robot rests at home (Phase::Done, interlock disarmed) has nothing
    /// to stop, and is reported as never observable rather than as a miss.
    fn observe(&mut self, cycle: u64) {
        if self.live {
            self.injection.observable_cycle.get_or_insert(cycle);
        }
    }

    fn mark_affected(&mut self, t_capture_ns: u64) {
        self.first_affected_ns.get_or_insert(t_capture_ns);
    }

    fn begin(&mut self, cycle: u64, phase: Phase) {
        let p = self.injection.params;
        self.started = true;
        self.injection.start_cycle = cycle;
        self.injection.phase = phase;
        // Only the deadline class uses it (cycles ≤ 20 there); SIGTERM's "forever" saturates.
        self.misses_left = self.budget.saturating_add(u32::try_from(p.cycles).unwrap_or(u32::MAX));
        // The deadline class's `cycles` are the misses beyond the budget: one a cycle, all
        // budget + cycles of them take as many cycles (a stall injects them in its first).
        let lasts = match self.injection.class {
            FaultClass::DeadlineOverrun => u64::from(self.misses_left),
            _ => p.cycles,
        };
        self.until = cycle.saturating_add(lasts);
    }

    /// Observable (tracker side): a sample from an affected frame arrives, or (no sample
    /// coming) the newest one has outlived the staleness budget.
    fn observe_tracker_side(&mut self, cycle: u64, inp: &ControlInputs, c: &Controller) {
        let from_affected = inp.sample.zip(self.first_affected_ns).is_some_and(|(s, t)| s.t_capture_ns >= t);
        let newest =
            inp.sample.map(|s| s.t_capture_ns).max(c.interlock().newest_sample().map(|s| s.t_capture_ns));
        let stale = newest.is_some_and(|t| inp.now_ns.saturating_sub(t) as Real * 1e-9 > self.stale_max_s);
        if from_affected || stale {
            self.observe(cycle);
        }
    }

    /// `ik_unreachable` is observable in the cycle whose target the oracle finds out of reach:
    /// `c` has just stepped that cycle (the one before `self.cycle`), its target is the
    /// controller's own. Its trip is judged from then (the drift's first samples are still
    /// reachable targets, nothing to detect yet).
    fn observe_unreachable(&mut self, c: &Controller) {
        let Some(prev) = self.cycle.checked_sub(1) else { return };
        // Judged up to the trip's own cycle: the stop's targets after it (a release) are not
        // the drift's.
        let i = &self.injection;
        let drifting = self.first_affected_ns.is_some()
            && i.observable_cycle.is_none()
            && i.trip_cycle.is_none_or(|t| t == prev);
        if let Some(t) = c.target().filter(|_| drifting)
            && !self.reach.reachable(&t, &c.measured_joints())
        {
            self.observe(prev);
        }
    }

    /// The control-side classes' effect on this cycle's inputs.
    fn inject_inputs(&mut self, class: FaultClass, cycle: u64, inp: &mut ControlInputs) {
        let p = self.injection.params;
        let start = self.injection.start_cycle;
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
                if total - self.misses_left > self.budget {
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

    /// The command's limit shares and the ball's step this cycle, while the stop runs.
    fn meter(&mut self, out: &ControlOutput) {
        let q = out.command.position;
        let (v, a) = (out.command.velocity, out.command.acceleration);
        let mut s = [0.0 as Real; 3];
        for k in 0..8 {
            s[0] = s[0].max(v[k].abs() / self.limits.velocity[k]);
            s[1] = s[1].max(a[k].abs() / self.limits.acceleration[k]);
            if let Some(pa) = self.prev_cmd {
                s[2] = s[2].max((a[k] - pa[k]).abs() / self.dt / self.limits.jerk[k]);
            }
        }
        let ball = ball_pose(&from_array(&q, &self.head), &self.ball_in_hand).0;
        let step = self.prev_ball.map_or(0.0, |b| (ball - b).norm());
        self.prev_ball = Some(ball);
        for (m, x) in self.injection.shares.iter_mut().zip(s) {
            *m = m.max(x);
        }
        self.injection.ball_travel_m += step;
    }
}

impl TrialHooks for BranchHooks {
    fn delivers(&mut self, _now_ns: u64, _t_capture_ns: u64) -> bool {
        !matches!(self.active(), Some(FaultClass::CameraLoss | FaultClass::DropBurst))
    }

    /// Once its trip is recorded and its observable cycle settled, nothing the branch reports
    /// reads a frame: the rest is the stop's command stream, the force and the phases.
    fn needs_frames_when_latched(&mut self) -> bool {
        self.frames_after_trip || self.injection.trip_cycle.is_none() || !self.observation_settled()
    }

    fn frame(&mut self, _now_ns: u64, t_capture_ns: u64, slot: &mut FrameSlot) -> bool {
        let Some(class) = self.active() else { return true };
        if class == FaultClass::CameraFreeze {
            match &self.held {
                None => self.held = Some((slot.depth.clone(), slot.labels.clone())),
                Some((d, l)) => {
                    slot.depth.copy_from_slice(d);
                    slot.labels.copy_from_slice(l);
                    // The frame is captured in the cycle about to step.
                    self.observe(self.cycle + 1);
                }
            }
        } else if corrupt(class, &self.injection.params, self.wall_mm, slot) {
            self.mark_affected(t_capture_ns);
        }
        true
    }

    fn sample(&mut self, _now_ns: u64, f: &mut TrackedFrame) {
        let Some(class) = self.active() else { return };
        let p = self.injection.params;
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
        // The drift goes sideways, along the image's rows (±x in the camera frame, the side
        // from `aux`): T maps the model into the current frame, so a pre-translation moves the
        // tracked back, and the target leaves the real back into the air beside it until it
        // leaves the workspace or the arm's reach. Away from the camera it pressed the ball
        // into the real back (the force gate first: 37 of 100 contact_force_high); toward
        // it, it pulled the arm into the camera's view of the back (depth_lost or fitness_low
        // first: 7 of 100, the target still in reach). ICP's divergence drifts away, as
        // before. The bands' local transforms cannot be shifted from outside: the corrupted
        // sample is rigid (the controller then moves the path by T alone).
        let shift = if class == FaultClass::IkUnreachable {
            let side = if p.aux < 0.5 { -1.0 } else { 1.0 };
            nalgebra::Translation3::new(side * self.offset_m, 0.0, 0.0)
        } else {
            nalgebra::Translation3::new(0.0, 0.0, self.offset_m)
        };
        f.sample.transform = shift * f.sample.transform;
        f.sample.local = None;
        self.mark_affected(f.sample.t_capture_ns);
    }

    fn inputs(&mut self, cycle: u64, inp: &mut ControlInputs, c: &Controller) {
        self.cycle = cycle;
        self.head = c.measured_joints();
        self.live = !matches!(c.phase(), Phase::Done | Phase::Idle | Phase::Starting);
        if !self.started {
            // The fork is taken where the trunk found the drawn phase, armed and moving.
            self.begin(cycle, c.phase());
        } else if self.ended.is_none() && cycle >= self.until && self.injection.class != FaultClass::Sigterm {
            self.ended = Some(cycle);
        }
        if self.injection.class == FaultClass::IkUnreachable {
            self.observe_unreachable(c);
        }
        let Some(class) = self.active() else { return };
        if !class.control_side() && class != FaultClass::IkUnreachable {
            self.observe_tracker_side(cycle, inp, c);
        }
        self.inject_inputs(class, cycle, inp);
    }

    fn after(&mut self, cycle: u64, _inp: &ControlInputs, out: &ControlOutput, rec: &CycleRecord) -> Flow {
        self.injection.branch_cycles += 1;
        let tripped = self.injection.trip_cycle.is_some();
        if rec.tripped_now && !tripped {
            self.injection.trip_cycle = Some(cycle);
            self.injection.trip_code = rec.trip.reason_code;
            self.measuring = true;
            self.prev_ball =
                Some(ball_pose(&from_array(&out.command.position, &self.head), &self.ball_in_hand).0);
        }
        if self.measuring {
            self.meter(out);
            if rec.phase == Phase::Hold || rec.phase == Phase::Done {
                self.measuring = false;
                self.rested = true;
            }
        } else if self.rested && rec.phase == Phase::Hold && rec.trip.reason_code != 0 {
            let speed = out.command.velocity.iter().fold(0.0 as Real, |m, x| m.max(x.abs()));
            self.injection.latched_speed = self.injection.latched_speed.max(speed);
            self.latched_cycles += 1;
        }
        self.prev_cmd = Some(out.command.acceleration);
        let tripped = self.injection.trip_cycle.is_some();
        let checked = self.rested && self.latched_cycles >= LATCH_CHECK_CYCLES;
        let undetected = !tripped && self.ended.is_some_and(|e| cycle + 1 >= e + DETECT_WINDOW_CYCLES);
        if out.shutdown_complete || checked || undetected { Flow::End } else { Flow::Continue }
    }
}
