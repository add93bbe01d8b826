//! One evaluation trial with the whole daemon stack in lockstep with the simulator: the same
//! model start-up, self-filter, tracker, controller (interlock, IK, jerk-limited stream) and
//! simulated HSR as `strokerd run`, but on a simulated clock instead of threads, so that a
//! trial runs as fast as the two cores allow and gives the same result on every machine.
//!
//! Each 10 ms control cycle first captures the frames due by then (the camera renders the arm
//! where the robot is), tracks them at once, and hands each sample to the controller a fixed
//! latency after its capture (the threaded daemon's measured capture → sample latency is 18 ms
//! median at 30 fps; the default 40 ms is a frame period plus that).

use super::metrics::{estimated_plate_motion, orientation_error_deg};
use super::scenario::{TrialKind, TrialSpec};
use crate::camera::{CameraBackend, FrameSlot};
use crate::config::Config;
use crate::control::ControlInputs;
use crate::pipeline::TrackedFrame;
use crate::pipeline::recovery::Recovery;
use crate::pipeline::self_filter::clear_robot_marked;
use crate::pipeline::track::{
    CameraPose, FrameCamera, MonotonicClock, PoseHistory, anchored_warm_start, sample_of,
};
use crate::robot::RobotBackend;
use crate::run::RunError;
use crate::run::sim_setup::build_at;
use crate::run::stack::{Stack, StartPose, build_stack};
use crate::run::stack_cache::StackCache;
use crate::telemetry::record::{CommandRequest, CycleRecord, OperatorCommand, Phase};
use nalgebra::Isometry3;
use rt_core::Real;
use rt_core::extract::DepthFrame;
use rt_core::hsr_kinematics::HsrJoints;
use rt_core::progress::sample_at;
use rt_core::tracker::Tracker;
use std::time::Instant;

/// Simulated time of t = 0 on the trial's clock (ns): any fixed value; 1 s keeps every
/// "time since" positive.
const T0_NS: u64 = 1_000_000_000;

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

/// The phase whose start ends a stroking trial: the retreat (lift-off at G done) for a
/// success-rate trial unless `through_retreat`, else Done (home again).
fn last_phase(spec: &TrialSpec, opts: &TrialOptions) -> Phase {
    match spec.kind {
        TrialKind::Success(_) if !opts.through_retreat => Phase::Retreat,
        _ => Phase::Done,
    }
}

/// The simulated operator's request this cycle: while the robot holds after a trip, every
/// 0.5 s (50 cycles at 100 Hz), arm — or start, once armed.
fn operator(
    opts: &TrialOptions,
    controller: &crate::control::Controller,
    phase: Phase,
    trip_code: u16,
    cycle: u64,
) -> Option<CommandRequest> {
    if !(opts.operator_rearm && trip_code != 0 && phase == Phase::Hold && cycle.is_multiple_of(50)) {
        return None;
    }
    let armed = controller.interlock().state() == rt_core::interlock::InterlockState::Armed;
    let command = if armed { OperatorCommand::Start } else { OperatorCommand::Arm };
    Some(CommandRequest { id: cycle, command })
}

/// Least and greatest wall time of `reps` steps of `tracker` on `frame`, each from the state it
/// is in now, which it is left in ([0, 0] for no repeats).
fn time_repeats(tracker: &mut Tracker, frame: &DepthFrame, colour: Option<&[u8]>, reps: usize) -> [u64; 2] {
    let state = tracker.state();
    let mut out = [u64::MAX, 0];
    for _ in 0..reps {
        let t0 = Instant::now();
        let _ = tracker.step_coloured(frame, colour, &MonotonicClock);
        let ns = t0.elapsed().as_nanos() as u64;
        tracker.restore(&state);
        out = [out[0].min(ns), out[1].max(ns)];
    }
    if reps == 0 { [0, 0] } else { out }
}

/// A sample waiting for its delivery time.
#[derive(Clone, Copy)]
struct Pending {
    due_ns: u64,
    frame: TrackedFrame,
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
    let wall = Instant::now();
    let sim = build_at(cfg, T0_NS, false).map_err(RunError::Sim)?;
    let (mut camera, mut robot, world) = (sim.camera, sim.robot, sim.world);
    let intr = camera.intrinsics();
    let mut slot = FrameSlot::new(intr.width, intr.height);
    let start = StartPose {
        joints: cfg.control.home,
        world_from_cam0: world.world_from_cam0,
        world: Some(&world),
        cache,
    };
    let Stack { init, mut tracker, mut controller, truth, self_filter, .. } =
        build_stack(cfg, &mut camera, &start, &mut slot)?;
    let truth =
        truth.ok_or(RunError::Sim(rt_core::Error::Empty { what: "ground truth of the simulated path" }))?;
    // The model frame had colour; later frames need it only if the tracker uses it.
    camera.set_colour(tracker.photo_points() > 0);
    let t_model_s = world.sim_time_s(init.t_capture_ns);
    let marker0 = world.body.marker_plate_pose(t_model_s);
    let surface0 = world.body.marker_pose(t_model_s);
    // The skin under the marker in P's frame: with local transforms the tracker's estimate of
    // the plate is the rigid fit of its own deformation over it, the way the truth is taken.
    let plate0 = world.body.marker_plate_points(&world.body.surface_at(t_model_s));
    let period_ns = cfg.control.period_ns();
    let latency_ns = (opts.latency_s * 1e9) as u64;
    let end_s = if spec.strokes() { opts.max_s } else { opts.track_only_s };
    let end_phase = last_phase(spec, opts);
    let blank = CameraPose { t_ns: 0, world_from_cam: Isometry3::identity(), joints: HsrJoints::default() };
    let mut poses = PoseHistory::new(blank);
    poses.push(
        T0_NS,
        CameraPose { t_ns: T0_NS, world_from_cam: world.world_from_cam0, joints: robot.joints() },
    );
    let mut pending: heapless::Deque<Pending, 16> = heapless::Deque::new();
    let mut recovery = Recovery::for_config(cfg);
    let mut res = TrialResult {
        spec: *spec,
        completed: false,
        trip_code: 0,
        trip_t_s: 0.0,
        path_max_m: 0.0,
        path_mean_m: 0.0,
        track_max_m: 0.0,
        max_force_n: 0.0,
        sim_s: 0.0,
        wall_s: 0.0,
        frames: Vec::with_capacity((end_s * cfg.sim.fps) as usize + 8),
        rearm_refused_s: Real::NAN,
        rearmed_s: Real::NAN,
        max_speed_while_latched: 0.0,
    };
    let (mut rec, mut phase) = (CycleRecord::default(), Phase::Starting);
    let mut prev: Option<FrameCamera> = None;
    let (mut path_sum, mut path_n) = (0.0, 0u64);
    let mut last_frame_ns = init.t_capture_ns;
    // The capture path's frozen-camera detector: a frame bit-identical to the one before is
    // the camera repeating itself (sensor noise makes two real ones differ), reported as the
    // camera lost in the cycle that captured it.
    let mut freeze = crate::pipeline::freeze::FreezeDetector::default();
    let mut cycle = 0u64;
    loop {
        let now = T0_NS + cycle * period_ns;
        cycle += 1;
        let mut frozen = false;
        // Frames captured by now: rendered with the arm where the robot is, tracked at once.
        while camera.capture_ns(camera.scene().next_seq()) <= now {
            let info = camera.next_frame(&mut slot).map_err(|e| RunError::Model(e.into()))?;
            if !hooks.frame(now, info.t_capture_ns, &mut slot) {
                continue;
            }
            frozen |= freeze.repeated(&slot.depth);
            last_frame_ns = info.t_capture_ns;
            let joints = robot.joints();
            let t0 = Instant::now();
            if let (Some(f), Some(p)) = (self_filter.as_ref(), poses.at(info.t_capture_ns)) {
                clear_robot_marked(
                    &mut slot.depth,
                    Some(&mut slot.labels),
                    &intr,
                    &p.joints,
                    &p.world_from_cam,
                    f,
                );
            }
            let filter_ns = t0.elapsed().as_nanos() as u64;
            // As the daemon's tracker thread (pipeline/track.rs): each frame's camera pose is
            // kept from when it was tracked, so a gap of any length is bridged.
            let cam = poses.at(info.t_capture_ns).map(|p| p.world_from_cam);
            tracker.reset(anchored_warm_start(
                &mut recovery,
                &poses,
                prev,
                info.t_capture_ns,
                &tracker.warm_start(),
            ));
            prev = cam.map(|c| (info.t_capture_ns, c));
            let frame = DepthFrame { depth: &slot.depth, labels: Some(&slot.labels) };
            let colour = info.has_colour.then_some(slot.colour.as_slice());
            let repeat_ns = time_repeats(&mut tracker, &frame, colour, opts.timing_reps);
            let t1 = Instant::now();
            let Ok(rep) = tracker.step_coloured(&frame, colour, &MonotonicClock) else { continue };
            let track_ns = filter_ns + t1.elapsed().as_nanos() as u64;
            let mut tracked = sample_of(info.seq, info.t_capture_ns, &rep, info.t_capture_ns + latency_ns);
            hooks.sample(now, &mut tracked);
            recovery.observe_with_camera(&tracked.sample, cam.as_ref());
            let t_s = world.sim_time_s(info.t_capture_ns);
            let surface = world.body.surface_at(t_s);
            let cam = world.cam_from_cam0(&joints);
            let marker_now = cam * world.body.marker_plate_pose_on(&surface);
            let surface_now = cam * world.body.marker_pose_on(&surface);
            let t_marker = tracked
                .sample
                .local
                .map_or(tracked.sample.transform, |l| estimated_plate_motion(&l, &plate0));
            res.frames.push(FrameRow {
                t_s,
                phase,
                fitness: tracked.sample.fitness,
                fitness_visible: tracked.sample.fitness_visible,
                orientation_err_deg: orientation_error_deg(&t_marker, &marker0, &marker_now),
                orientation_err_surface_deg: orientation_error_deg(&t_marker, &surface0, &surface_now),
                track_ns,
                iterations: tracked.record.iterations,
                repeat_ns,
            });
            if pending.is_full() {
                pending.pop_front();
            }
            let _ = pending.push_back(Pending { due_ns: info.t_capture_ns + latency_ns, frame: tracked });
        }
        let mut newest = None;
        while pending.front().is_some_and(|p| p.due_ns <= now) {
            newest = pending.pop_front().map(|p| p.frame);
        }
        let mut inputs = ControlInputs {
            now_ns: now,
            state: robot.read_state(now),
            sample: newest.map(|f| f.sample),
            frame: newest.map(|f| f.record),
            deadline_misses: 0,
            camera_lost: frozen
                || now.saturating_sub(last_frame_ns) as Real * 1e-9 > cfg.control.control.camera_timeout_s,
            shutdown: false,
            command: operator(opts, &controller, phase, res.trip_code, cycle),
        };
        hooks.inputs(cycle, &mut inputs, &controller);
        let out = controller.step(&inputs, &mut rec);
        if let (Some(reply), Some(c)) = (out.reply, inputs.command) {
            let t = world.sim_time_s(now);
            match (c.command, reply.ok) {
                (OperatorCommand::Arm, true) if res.rearmed_s.is_nan() => res.rearmed_s = t,
                (OperatorCommand::Arm, false) if res.rearm_refused_s.is_nan() => res.rearm_refused_s = t,
                _ => {}
            }
        }
        if phase == Phase::Hold && res.trip_code != 0 && res.rearmed_s.is_nan() {
            let v = out.command.velocity.iter().fold(0.0, |m: Real, x| m.max(x.abs()));
            res.max_speed_while_latched = res.max_speed_while_latched.max(v);
        }
        let _ = robot.send(now, &out.command);
        poses.push(
            now,
            CameraPose {
                t_ns: now,
                world_from_cam: controller.camera_pose(),
                joints: controller.measured_joints(),
            },
        );
        phase = rec.phase;
        res.max_force_n = res.max_force_n.max(rec.contact_force_n);
        if rec.trip.reason_code != 0 && res.trip_code == 0 {
            res.trip_code = rec.trip.reason_code;
            res.trip_t_s = world.sim_time_s(now);
        }
        if phase == Phase::Follow {
            let d =
                truth.follow_error(&out.command.position, &controller.ball_in_hand(), rec.s_m, now).to_path_m;
            res.path_max_m = res.path_max_m.max(d);
            if let (Ok((pose, _)), Some(c)) =
                (sample_at(controller.tracked_path(), rec.s_m), truth.ball_centre(rec.s_m, now))
            {
                res.track_max_m = res.track_max_m.max((pose.centre - c).norm());
            }
            path_sum += d;
            path_n += 1;
        }
        res.sim_s = world.sim_time_s(now);
        res.completed |= phase == end_phase;
        let stopped = (phase == Phase::Hold && !opts.operator_rearm) || phase == end_phase;
        let flow = hooks.after(cycle, &inputs, &out, &rec);
        if flow == Flow::End || (flow == Flow::Default && spec.strokes() && stopped) || res.sim_s >= end_s {
            break;
        }
    }
    res.path_mean_m = if path_n > 0 { path_sum / path_n as Real } else { 0.0 };
    res.wall_s = wall.elapsed().as_secs_f64();
    Ok(res)
}
