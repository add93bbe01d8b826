//! The lockstep trial as a value: [`Lockstep`] holds the simulator, the daemon stack and the
//! loop's own state, and [`Lockstep::step`] runs one 10 ms control cycle. A plain trial
//! ([`super::lockstep::run_trial_hooked`]) steps it until it ends; the fault campaign also
//! forks it ([`super::fork`]), which needs the loop's state as one value it can save and put
//! back ([`LoopState`]).
//!
//! Each cycle first captures the frames due by then (the camera renders the arm where the robot
//! is), tracks them at once, and hands each sample to the controller a fixed latency after its
//! capture (the threaded daemon's measured capture → sample latency is 18 ms median at 30 fps;
//! the default 40 ms is a frame period plus that).

use super::lockstep::{Flow, FrameRow, TrialHooks, TrialOptions, TrialResult};
use super::metrics::{estimated_plate_motion, orientation_error_deg};
use super::scenario::{TrialKind, TrialSpec};
use crate::camera::sim::marker::PLATE_POINTS;
use crate::camera::sim_live::LiveSimCamera;
use crate::camera::{CameraBackend, FrameSlot};
use crate::config::Config;
use crate::control::{ControlInputs, Controller, WorldModel};
use crate::pipeline::TrackedFrame;
use crate::pipeline::freeze::FreezeDetector;
use crate::pipeline::recovery::Recovery;
use crate::pipeline::self_filter::{SelfFilterConfig, clear_robot_marked};
use crate::pipeline::track::{
    CameraPose, FrameCamera, MonotonicClock, PoseHistory, anchored_warm_start, sample_of,
};
use crate::robot::RobotBackend;
use crate::robot::sim::SimRobot;
use crate::run::RunError;
use crate::run::sim_setup::build_at;
use crate::run::stack::{Stack, StartPose, build_stack};
use crate::run::stack_cache::StackCache;
use crate::sim_world::{PathTruth, SimWorld};
use crate::telemetry::record::{CommandRequest, CycleRecord, OperatorCommand, Phase};
use nalgebra::Isometry3;
use rt_core::camera::Intrinsics;
use rt_core::extract::DepthFrame;
use rt_core::hsr_kinematics::HsrJoints;
use rt_core::interlock::InterlockState;
use rt_core::progress::sample_at;
use rt_core::tracker::Tracker;
use rt_core::{Point, Real};
use std::time::Instant;

/// Simulated time of t = 0 on the trial's clock (ns): any fixed value; 1 s keeps every
/// "time since" positive.
pub const T0_NS: u64 = 1_000_000_000;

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
    controller: &Controller,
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

/// Whether the frames due this cycle can change anything the trial reports. Not once the
/// interlock holds a latched trip that nothing will clear (no simulated operator re-arms it)
/// and `hooks` need no frames then ([`TrialHooks::needs_frames_when_latched`]): under a latched
/// trip the controller never moves a stroke again, and its command is the jerk-limited stop,
/// the hold or the compliant release, functions of the commanded state, the measured joints
/// and the measured force alone (`control/controller.rs`: a Cartesian target only in the
/// moving phases, which need an armed interlock, and the release's, `control/release.rs`).
/// A sample it is given then moves only the tracked path (read by the moving phases and a
/// Start) and the interlock's failing mask (telemetry, and a re-arm), never the latched trip.
/// Skipped, the camera goes stale for the interlock (frame_stale and camera_lost failing, in
/// that mask only) and the command stream is the same to the bit
/// (`daemon/tests/fault_campaign.rs` checks it).
fn frames_matter(opts: &TrialOptions, controller: &Controller, hooks: &mut dyn TrialHooks) -> bool {
    let latched = matches!(controller.interlock().state(), InterlockState::Tripped(_));
    opts.operator_rearm || !latched || hooks.needs_frames_when_latched()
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
#[derive(Debug, Clone, Copy)]
pub struct Pending {
    due_ns: u64,
    frame: TrackedFrame,
}

/// Everything the loop itself carries from one cycle to the next (the components' own state
/// is theirs): one value, so that a fork saves and restores all of it or none.
#[derive(Debug, Clone)]
pub struct LoopState {
    /// Camera poses by time, for the self-filter and the warm start.
    pub poses: PoseHistory,
    /// Samples tracked, not yet delivered.
    pub pending: heapless::Deque<Pending, 16>,
    /// The tracker's re-acquisition state.
    pub recovery: Recovery,
    /// What the trial found so far.
    pub res: TrialResult,
    /// The controller's record (it is handed the same one every cycle).
    pub rec: CycleRecord,
    /// The phase after the last cycle.
    pub phase: Phase,
    /// Capture time of the last tracked frame and world ← camera then, as it was looked up
    /// when it was tracked ([`anchored_warm_start`]).
    pub prev: Option<FrameCamera>,
    /// Sum and count of the follow phase's path distances.
    pub path_sum: Real,
    /// See `path_sum`.
    pub path_n: u64,
    /// Capture time of the last delivered frame (the camera timeout counts from it).
    pub last_frame_ns: u64,
    /// The capture path's frozen-camera detector.
    pub freeze: FreezeDetector,
    /// Cycles run.
    pub cycle: u64,
}

/// One trial's whole lockstep state (see the module doc).
pub struct Lockstep<'a> {
    pub(super) cfg: &'a Config,
    pub(super) spec: TrialSpec,
    pub(super) opts: TrialOptions,
    pub(super) camera: LiveSimCamera,
    pub(super) robot: SimRobot,
    pub(super) world: SimWorld,
    intr: Intrinsics,
    slot: FrameSlot,
    pub(super) tracker: Tracker,
    /// The trial's controller.
    pub(super) controller: Controller,
    /// A fork's controller while a branch runs ([`super::fork`]): the trunk's stays untouched.
    pub(super) branch_controller: Option<Controller>,
    /// The stroke in the world frame, as the controller was built with (forks rebuild it).
    pub(super) world_model: WorldModel,
    truth: PathTruth,
    self_filter: Option<SelfFilterConfig>,
    marker0: Isometry3<Real>,
    surface0: Isometry3<Real>,
    plate0: [Point; PLATE_POINTS],
    period_ns: u64,
    latency_ns: u64,
    end_s: Real,
    end_phase: Phase,
    /// Per-frame rows and follow-phase path metrics are computed (the evaluation's tables);
    /// the campaign reads none of them.
    metrics: bool,
    /// Every cycle's controller inputs, when kept for forks ([`super::fork`]).
    pub(super) log: Option<Vec<ControlInputs>>,
    pub(super) st: LoopState,
    wall: Instant,
}

impl<'a> Lockstep<'a> {
    /// Builds the simulator and the stack for `cfg` (already specialised by
    /// [`super::scenario::trial_config`]), reusing start-up builds from `cache`.
    pub fn new(
        cfg: &'a Config,
        spec: &TrialSpec,
        opts: &TrialOptions,
        cache: Option<&StackCache>,
    ) -> Result<Self, RunError> {
        let wall = Instant::now();
        let sim = build_at(cfg, T0_NS, false).map_err(RunError::Sim)?;
        let (mut camera, robot, world) = (sim.camera, sim.robot, sim.world);
        let intr = camera.intrinsics();
        let mut slot = FrameSlot::new(intr.width, intr.height);
        let start = StartPose {
            joints: cfg.control.home,
            world_from_cam0: world.world_from_cam0,
            world: Some(&world),
            cache,
        };
        let Stack { init, tracker, controller, truth, self_filter, world_model, .. } =
            build_stack(cfg, &mut camera, &start, &mut slot)?;
        let truth = truth
            .ok_or(RunError::Sim(rt_core::Error::Empty { what: "ground truth of the simulated path" }))?;
        // The model frame had colour; later frames need it only if the tracker uses it.
        camera.set_colour(tracker.photo_points() > 0);
        let t_model_s = world.sim_time_s(init.t_capture_ns);
        let marker0 = world.body.marker_plate_pose(t_model_s);
        let surface0 = world.body.marker_pose(t_model_s);
        // The skin under the marker in P's frame: with local transforms the tracker's estimate
        // of the plate is the rigid fit of its own deformation over it, the way the truth is.
        let plate0 = world.body.marker_plate_points(&world.body.surface_at(t_model_s));
        let end_s = if spec.strokes() { opts.max_s } else { opts.track_only_s };
        let blank =
            CameraPose { t_ns: 0, world_from_cam: Isometry3::identity(), joints: HsrJoints::default() };
        let mut poses = PoseHistory::new(blank);
        poses.push(
            T0_NS,
            CameraPose { t_ns: T0_NS, world_from_cam: world.world_from_cam0, joints: robot.joints() },
        );
        let res = TrialResult {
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
        let st = LoopState {
            poses,
            pending: heapless::Deque::new(),
            recovery: Recovery::for_config(cfg),
            res,
            rec: CycleRecord::default(),
            phase: Phase::Starting,
            prev: None,
            path_sum: 0.0,
            path_n: 0,
            last_frame_ns: init.t_capture_ns,
            // The capture path's frozen-camera detector: a frame bit-identical to the one
            // before is the camera repeating itself (sensor noise makes two real ones
            // differ), reported as the camera lost in the cycle that captured it.
            freeze: FreezeDetector::default(),
            cycle: 0,
        };
        Ok(Self {
            cfg,
            spec: *spec,
            opts: *opts,
            camera,
            robot,
            world,
            intr,
            slot,
            tracker,
            controller,
            branch_controller: None,
            world_model,
            truth,
            self_filter,
            marker0,
            surface0,
            plate0,
            period_ns: cfg.control.period_ns(),
            latency_ns: (opts.latency_s * 1e9) as u64,
            end_s,
            end_phase: last_phase(spec, opts),
            metrics: true,
            log: None,
            st,
            wall,
        })
    }

    /// Stops computing what only the evaluation's tables read (per-frame rows, the follow
    /// phase's path distances): the trial runs the same, [`TrialResult`] then lacks them.
    pub fn without_metrics(mut self) -> Self {
        self.metrics = false;
        self.st.res.frames = Vec::new();
        self
    }

    /// The controller stepping now (a fork's while a branch runs).
    pub fn controller(&self) -> &Controller {
        self.branch_controller.as_ref().unwrap_or(&self.controller)
    }

    /// Cycles run so far.
    pub fn cycle(&self) -> u64 {
        self.st.cycle
    }

    /// Simulated seconds so far.
    pub fn sim_s(&self) -> Real {
        self.st.res.sim_s
    }

    /// Runs one control cycle; true when the trial has ended (its own rule, `hooks`' or
    /// `max_s`).
    pub fn step(&mut self, hooks: &mut dyn TrialHooks) -> Result<bool, RunError> {
        let (cfg, opts, intr) = (self.cfg, &self.opts, self.intr);
        let (camera, robot, world, slot, tracker) =
            (&mut self.camera, &mut self.robot, &self.world, &mut self.slot, &mut self.tracker);
        let controller = self.branch_controller.as_mut().unwrap_or(&mut self.controller);
        let st = &mut self.st;
        let res = &mut st.res;
        let now = T0_NS + st.cycle * self.period_ns;
        st.cycle += 1;
        let cycle = st.cycle;
        let mut frozen = false;
        let wanted = frames_matter(opts, controller, hooks);
        // Frames captured by now: rendered with the arm where the robot is, tracked at once.
        while camera.capture_ns(camera.scene().next_seq()) <= now {
            if !wanted || !hooks.delivers(now, camera.capture_ns(camera.scene().next_seq())) {
                // Not delivered, or nothing depends on it any more: what it would show is
                // never looked at, so it is not drawn.
                camera.skip_frame();
                continue;
            }
            let info = camera.next_frame(slot).map_err(|e| RunError::Model(e.into()))?;
            if !hooks.frame(now, info.t_capture_ns, slot) {
                continue;
            }
            frozen |= st.freeze.repeated(&slot.depth);
            // As the daemon's tracker thread: the motion prior scales with the frame interval.
            if st.last_frame_ns > 0 {
                tracker.set_frame_interval(info.t_capture_ns.saturating_sub(st.last_frame_ns) as f64 * 1e-9);
            }
            st.last_frame_ns = info.t_capture_ns;
            let joints = robot.joints();
            let t0 = Instant::now();
            if let (Some(f), Some(p)) = (self.self_filter.as_ref(), st.poses.at(info.t_capture_ns)) {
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
            // kept from when it was tracked, so a gap longer than the pose history is bridged.
            let cam = st.poses.at(info.t_capture_ns).map(|p| p.world_from_cam);
            tracker.reset(anchored_warm_start(
                &mut st.recovery,
                &st.poses,
                st.prev,
                info.t_capture_ns,
                &tracker.warm_start(),
            ));
            st.prev = cam.map(|c| (info.t_capture_ns, c));
            let frame = DepthFrame { depth: &slot.depth, labels: Some(&slot.labels) };
            let colour = info.has_colour.then_some(slot.colour.as_slice());
            let repeat_ns = time_repeats(tracker, &frame, colour, opts.timing_reps);
            let t1 = Instant::now();
            let Ok(rep) = tracker.step_coloured(&frame, colour, &MonotonicClock) else { continue };
            let track_ns = filter_ns + t1.elapsed().as_nanos() as u64;
            let mut tracked =
                sample_of(info.seq, info.t_capture_ns, &rep, info.t_capture_ns + self.latency_ns);
            hooks.sample(now, &mut tracked);
            st.recovery.observe_with_camera(&tracked.sample, cam.as_ref());
            if self.metrics {
                let t_s = world.sim_time_s(info.t_capture_ns);
                let surface = world.body.surface_at(t_s);
                let cam = world.cam_from_cam0(&joints);
                let marker_now = cam * world.body.marker_plate_pose_on(&surface);
                let surface_now = cam * world.body.marker_pose_on(&surface);
                let t_marker = tracked
                    .sample
                    .local
                    .map_or(tracked.sample.transform, |l| estimated_plate_motion(&l, &self.plate0));
                res.frames.push(FrameRow {
                    t_s,
                    phase: st.phase,
                    fitness: tracked.sample.fitness,
                    fitness_visible: tracked.sample.fitness_visible,
                    orientation_err_deg: orientation_error_deg(&t_marker, &self.marker0, &marker_now),
                    orientation_err_surface_deg: orientation_error_deg(
                        &t_marker,
                        &self.surface0,
                        &surface_now,
                    ),
                    track_ns,
                    iterations: tracked.record.iterations,
                    repeat_ns,
                });
            }
            if st.pending.is_full() {
                st.pending.pop_front();
            }
            let _ =
                st.pending.push_back(Pending { due_ns: info.t_capture_ns + self.latency_ns, frame: tracked });
        }
        let mut newest = None;
        while st.pending.front().is_some_and(|p| p.due_ns <= now) {
            newest = st.pending.pop_front().map(|p| p.frame);
        }
        let mut inputs = ControlInputs {
            now_ns: now,
            state: robot.read_state(now),
            sample: newest.map(|f| f.sample),
            frame: newest.map(|f| f.record),
            deadline_misses: 0,
            camera_lost: frozen
                || now.saturating_sub(st.last_frame_ns) as Real * 1e-9 > cfg.control.control.camera_timeout_s,
            shutdown: false,
            command: operator(opts, controller, st.phase, res.trip_code, cycle),
        };
        hooks.inputs(cycle, &mut inputs, controller);
        if let Some(log) = self.log.as_mut() {
            log.push(inputs);
        }
        let rec = &mut st.rec;
        let out = controller.step(&inputs, rec);
        if let (Some(reply), Some(c)) = (out.reply, inputs.command) {
            let t = world.sim_time_s(now);
            match (c.command, reply.ok) {
                (OperatorCommand::Arm, true) if res.rearmed_s.is_nan() => res.rearmed_s = t,
                (OperatorCommand::Arm, false) if res.rearm_refused_s.is_nan() => res.rearm_refused_s = t,
                _ => {}
            }
        }
        if st.phase == Phase::Hold && res.trip_code != 0 && res.rearmed_s.is_nan() {
            let v = out.command.velocity.iter().fold(0.0, |m: Real, x| m.max(x.abs()));
            res.max_speed_while_latched = res.max_speed_while_latched.max(v);
        }
        let _ = robot.send(now, &out.command);
        st.poses.push(
            now,
            CameraPose {
                t_ns: now,
                world_from_cam: controller.camera_pose(),
                joints: controller.measured_joints(),
            },
        );
        st.phase = rec.phase;
        let phase = st.phase;
        res.max_force_n = res.max_force_n.max(rec.contact_force_n);
        if rec.trip.reason_code != 0 && res.trip_code == 0 {
            res.trip_code = rec.trip.reason_code;
            res.trip_t_s = world.sim_time_s(now);
        }
        if phase == Phase::Follow && self.metrics {
            let d = self
                .truth
                .follow_error(&out.command.position, &controller.ball_in_hand(), rec.s_m, now)
                .to_path_m;
            res.path_max_m = res.path_max_m.max(d);
            if let (Ok((pose, _)), Some(c)) =
                (sample_at(controller.tracked_path(), rec.s_m), self.truth.ball_centre(rec.s_m, now))
            {
                res.track_max_m = res.track_max_m.max((pose.centre - c).norm());
            }
            st.path_sum += d;
            st.path_n += 1;
        }
        res.sim_s = world.sim_time_s(now);
        res.completed |= phase == self.end_phase;
        let stopped = (phase == Phase::Hold && !opts.operator_rearm) || phase == self.end_phase;
        let flow = hooks.after(cycle, &inputs, &out, rec);
        Ok(flow == Flow::End
            || (flow == Flow::Default && self.spec.strokes() && stopped)
            || res.sim_s >= self.end_s)
    }

    /// The trial's result once it has ended.
    pub fn finish(self) -> TrialResult {
        let mut res = self.st.res;
        res.path_mean_m = if self.st.path_n > 0 { self.st.path_sum / self.st.path_n as Real } else { 0.0 };
        res.wall_s = self.wall.elapsed().as_secs_f64();
        res
    }
}
