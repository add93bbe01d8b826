//! One evaluation trial with the whole daemon stack in lockstep with the simulator: the same
//! model start-up, self-filter, tracker, controller (interlock, IK, jerk-limited stream) and
//! simulated HSR as `strokerd run`, but on a simulated clock instead of threads, so that a
//! trial runs as fast as the two cores allow and gives the same result on every machine.
//!
//! The cycle itself is [`super::stepper`]'s: this module says how trials run, what they find
//! and where a fault campaign may hook into them.

use super::scenario::TrialSpec;
use super::stepper::Lockstep;
use crate::camera::FrameSlot;
use crate::config::Config;
use crate::control::ControlInputs;
use crate::pipeline::TrackedFrame;
use crate::run::RunError;
use crate::run::stack_cache::StackCache;
use crate::telemetry::record::{CycleRecord, Phase};
use rt_core::Real;

/// How trials run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrialOptions {
    /// Capture → sample latency modelled (s).
    pub latency_s: Real,
    /// Length of a condition without a stroke (C1–C3), s.
    pub track_only_s: Real,
    /// A stroke not done by then is a failure (s).
    pub max_s: Real,
    /// A simulated operator: after a trip has stopped the robot, ask to re-arm every 0.5 s and
    /// start again once armed (the recovery test; the evaluation's trials never re-arm).
    pub operator_rearm: bool,
    /// Times each frame's tracker step this many more times from the same state before the
    /// step that counts (benchmarks only: 0 in the evaluation). Identical work, so the least
    /// of them is the step's own cost and the spread is the machine's.
    pub timing_reps: usize,
    /// Success-rate trials run on through the retreat home (to Done) instead of ending when the
    /// lift-off at G completes. The retreat is outside the stroke the paper scores (a fifth of
    /// a trial's time); this puts it, and any trip in it, back into the run.
    pub through_retreat: bool,
}

impl Default for TrialOptions {
    fn default() -> Self {
        Self {
            latency_s: 0.040,
            track_only_s: 30.0,
            max_s: 60.0,
            operator_rearm: false,
            timing_reps: 0,
            through_retreat: false,
        }
    }
}

/// One tracked frame, as the tables and plots need it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FrameRow {
    /// Simulated capture time (s).
    pub t_s: Real,
    /// The controller's phase when the frame was captured.
    pub phase: Phase,
    /// Eq. (2) fitness N_K / N_Q.
    pub fitness: Real,
    /// Visibility-aware fitness (the raw one where the tracker does not compute it).
    pub fitness_visible: Real,
    /// |orientation error| about the marker's X, Y, Z axes (deg), the marker as the rigid plate
    /// it is ([`crate::camera::sim::Body::marker_plate_pose`]).
    pub orientation_err_deg: [Real; 3],
    /// The same against the marker's surface frame (x on the u tangent,
    /// [`crate::camera::sim::Body::marker_pose`]): the truth before the plate; it holds
    /// the shear's rotation about the normal on a twisting back.
    pub orientation_err_surface_deg: [Real; 3],
    /// Tracker time for this frame: self-filter + extraction + voxel + ICP (ns, wall clock).
    pub track_ns: u64,
    /// ICP iterations.
    pub iterations: u32,
    /// With `timing_reps` > 0: the least and the greatest wall time of the repeated steps
    /// (extraction to visibility-aware fitness, ns); 0 otherwise.
    pub repeat_ns: [u64; 2],
}

/// What a trial found.
#[derive(Debug, Clone, PartialEq)]
pub struct TrialResult {
    /// The trial.
    pub spec: TrialSpec,
    /// The stroke reached its end: the lift-off at G completed (success-rate trials), or also
    /// the retreat home (Done; condition trials, or with `through_retreat`).
    pub completed: bool,
    /// Trip reason code (0 = never tripped).
    pub trip_code: u16,
    /// Simulated time of the trip (s).
    pub trip_t_s: Real,
    /// Follow phase: the commanded ball's distance from the true path curve, max and mean (m).
    pub path_max_m: Real,
    /// See `path_max_m`.
    pub path_mean_m: Real,
    /// Follow phase: the tracked path's ball centre at the stroke's arc length against the
    /// true one there (the tracker's share of the error, without the arm's lag), max (m).
    pub track_max_m: Real,
    /// Largest simulated contact force (N).
    pub max_force_n: Real,
    /// Simulated seconds run.
    pub sim_s: Real,
    /// Wall seconds the trial took.
    pub wall_s: Real,
    /// Every tracked frame.
    pub frames: Vec<FrameRow>,
    /// With the simulated operator: when a re-arm was first refused and when one was accepted
    /// (simulated s; NaN = never).
    pub rearm_refused_s: Real,
    /// See `rearm_refused_s`.
    pub rearmed_s: Real,
    /// Largest commanded joint speed (rad/s or m/s) between the stop's completion and the
    /// re-arm: must be 0 (the stop latches).
    pub max_speed_while_latched: Real,
}

impl TrialResult {
    /// The paper's success plus ours: the stroke reached G, the interlock never tripped and
    /// the ball stayed within `tolerance_m` of the true path while following.
    pub fn success(&self, tolerance_m: Real) -> bool {
        self.completed && self.trip_code == 0 && self.path_max_m <= tolerance_m
    }
}

/// What a trial's loop lets an observer do after a control cycle.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Flow {
    /// The trial's own rule decides (a stroke ends at its end phase or its stop).
    Default,
    /// Keep running even where the trial's own rule would end it (until `max_s`).
    Continue,
    /// End the trial now.
    End,
}

/// Fault injection and observation points in a trial's loop (the fault campaign,
/// [`super::faults`]): each sees the data where a fault of its kind enters the real daemon.
/// The default methods change nothing, so a trial with [`NoHooks`] is exactly a plain trial.
pub trait TrialHooks {
    /// Whether the frame due at `t_capture_ns` reaches the daemon at all: false drops it
    /// before it is rendered (the camera never delivered it, so nothing looks at it).
    fn delivers(&mut self, _now_ns: u64, _t_capture_ns: u64) -> bool {
        true
    }
    /// Whether the hooks still need camera frames once the interlock has latched a trip that
    /// nothing will clear: false when nothing they still observe depends on a frame and they
    /// send no operator command (a re-arm is the only way out of the latch). The trial then
    /// neither renders nor tracks the frames due, which changes no command
    /// ([`super::stepper::Lockstep::step`] says why); asked before each cycle's frames.
    fn needs_frames_when_latched(&mut self) -> bool {
        true
    }
    /// A frame just captured at `t_capture_ns` (before the self-filter and the tracker): may
    /// change it; false drops it (the camera never delivered it).
    fn frame(&mut self, _now_ns: u64, _t_capture_ns: u64, _slot: &mut FrameSlot) -> bool {
        true
    }
    /// A tracked frame, before it waits for its delivery: may corrupt the sample.
    fn sample(&mut self, _now_ns: u64, _frame: &mut TrackedFrame) {}
    /// This cycle's inputs, just before the controller steps: may inject into them (the
    /// operator's command included).
    fn inputs(&mut self, _cycle: u64, _inputs: &mut ControlInputs, _controller: &crate::control::Controller) {
    }
    /// After the step: what the cycle commanded and recorded.
    fn after(
        &mut self,
        _cycle: u64,
        _inputs: &ControlInputs,
        _out: &crate::control::ControlOutput,
        _rec: &CycleRecord,
    ) -> Flow {
        Flow::Default
    }
}

/// No injection: a plain trial.
pub struct NoHooks;

impl TrialHooks for NoHooks {}

/// Runs one trial with `cfg` (already specialised by [`super::scenario::trial_config`]).
pub fn run_trial(cfg: &Config, spec: &TrialSpec, opts: &TrialOptions) -> Result<TrialResult, RunError> {
    run_trial_cached(cfg, spec, opts, None)
}

/// [`run_trial`], reusing start-up builds from `cache` where the model frame is one built
/// before (the result is the same: see [`StackCache`]).
pub fn run_trial_cached(
    cfg: &Config,
    spec: &TrialSpec,
    opts: &TrialOptions,
    cache: Option<&StackCache>,
) -> Result<TrialResult, RunError> {
    run_trial_hooked(cfg, spec, opts, cache, &mut NoHooks)
}

/// [`run_trial_cached`] with `hooks` injecting faults and observing every cycle.
pub fn run_trial_hooked(
    cfg: &Config,
    spec: &TrialSpec,
    opts: &TrialOptions,
    cache: Option<&StackCache>,
    hooks: &mut dyn TrialHooks,
) -> Result<TrialResult, RunError> {
    let mut trial = Lockstep::new(cfg, spec, opts, cache)?;
    while !trial.step(hooks)? {}
    Ok(trial.finish())
}
