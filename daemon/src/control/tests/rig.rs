//! The test rig: the controller stepped deterministically without threads, an ideal robot (the
//! measured state is the last command), samples at 30 Hz, and every input a fault can come
//! through ([`Fault`]) under the test's control.

use crate::control::ControlConfig;
use crate::control::config::{ControlSection, RobotSection, validate};
use crate::control::controller::{ControlInputs, ControlOutput, Controller, WorldModel};
use crate::motion::JointLimits;
use crate::robot::{DOF, JointCommand, JointState, RobotError, from_array, to_array};
use crate::telemetry::record::{CommandRequest, CycleRecord, OperatorCommand};
use nalgebra::{Isometry3, Matrix3, Rotation3, Translation3, UnitQuaternion, Vector3};
use rt_core::hand_pose::ContactPose;
use rt_core::hsr_kinematics::{HsrJoints, WHOLE_BODY_LIMITS, head_camera_pose};
use rt_core::interlock::InterlockConfig;
use rt_core::path::PathSample;
use rt_core::progress::StrokeConfig;
use rt_core::track_sample::TrackSample;
use rt_core::whole_body_ik::ball_pose;
use rt_core::{Point, Real, Vector};

/// The control cycle (ns).
pub const CYCLE_NS: u64 = 10_000_000;
/// The control cycle (s).
pub const DT: Real = CYCLE_NS as Real * 1e-9;
/// A sample every third cycle (a 33 Hz camera).
const SAMPLE_EVERY: usize = 3;
const SAMPLE_PERIOD_S: Real = SAMPLE_EVERY as Real * DT;
/// Speed of [`Fault::offset`]'s drift (m/s): under the 0.5 m/s pose-jump gate.
pub const DRIFT_M_S: Real = 0.3;
/// Samples withheld before [`Fault::leap`] shows.
pub const LEAP_GAP_SAMPLES: u32 = 5;

/// A 0.2 m stroke along `dir` (unit, in the x-z plane; straight down in most tests) from 0.1 m
/// above the ball of a reachable arm pose, the approach axis +x made perpendicular to it.
fn reachable_model_along(cfg: &ControlConfig, dir: Vector) -> WorldModel {
    let mid = HsrJoints { arm_lift: 0.35, arm_flex: -1.4, wrist_flex: -0.17, ..cfg.home };
    let (c, _) = ball_pose(&mid, &cfg.ik.ball_in_hand);
    // The approach axis: +x, made perpendicular to the stroke.
    let axis = (Vector::x() - dir * dir.x).normalize();
    let rot = Rotation3::from_matrix_unchecked(Matrix3::from_columns(&[dir, axis.cross(&dir), axis]));
    let n = 41;
    let step = 0.005;
    let mut path = Vec::new();
    let mut poses = Vec::new();
    for i in 0..n {
        let s = i as Real * step;
        let centre = Point::new(c.x, c.y, c.z + 0.1) + dir * s;
        path.push(PathSample { position: centre + axis * 0.04, normal: -axis, arc_length: s });
        poses.push(ContactPose { centre, rotation: rot, contact: centre + axis * 0.05, arc_length: s });
    }
    let world_from_cam0 = head_camera_pose(&cfg.home, &cfg.mount);
    let axis_s = path.iter().map(|p| p.arc_length).collect();
    WorldModel { path, poses, world_from_cam0, centroid: Point::new(c.x + 0.05, c.y, c.z), axis_s }
}

/// What the simulated world, the robot and the daemon's other threads do wrong this cycle.
/// [`Fault::NONE`] is a healthy cycle: perfect samples every third cycle, 3 N of contact force.
#[derive(Debug, Clone, Copy)]
pub struct Fault {
    /// The sample's fitness (healthy 1.0).
    pub fitness: Option<Real>,
    /// The sample's inlier RMSE (healthy 3 mm).
    pub rmse_m: Option<Real>,
    /// The sample's share of supported points in front of the back (healthy 0).
    pub front_share: Option<Real>,
    /// The sample's share of the back's pixels without depth (healthy 0).
    pub no_depth_share: Option<Real>,
    /// ICP stopped on its iteration cap, its last update still moving the model this far (m).
    pub unconverged_step_m: Option<Real>,
    /// The tracker flags the sample non-finite.
    pub non_finite: bool,
    /// Each sample captured this long (ns) before the previous one: the clock went back.
    pub capture_back_ns: Option<u64>,
    /// Each sample captured this long (ns) after now: a capture time in the future.
    pub capture_ahead_ns: Option<u64>,
    /// No samples arrive.
    pub no_samples: bool,
    /// Every other sample shows the back displaced this far sideways (+y, m): an ICP flip.
    pub jump_m: Option<Real>,
    /// The back drifts toward this displacement (world, m) at [`DRIFT_M_S`], under the pose-jump
    /// gate, as a person moving out of the arm's reach does (an instant displacement would be a
    /// pose jump, named before the target it makes).
    pub offset: Option<Vector>,
    /// The back out of view for [`LEAP_GAP_SAMPLES`] samples (150 ms, under the staleness limit),
    /// then back displaced by this (world, m): a leap the tracking IK cannot follow, at 4.7 m/s
    /// for 0.7 m (a pose jump, unless the rig's pose gate is lifted to its 5 m/s ceiling).
    pub leap: Option<Vector>,
    /// The measured contact force (healthy 3 N).
    pub force_n: Option<Real>,
    /// Deadlines missed since the previous cycle.
    pub deadline_misses: u32,
    /// The capture side reports the camera lost.
    pub camera_lost: bool,
    /// The robot backend returns an error instead of a joint state.
    pub robot_error: bool,
    /// The joint state is this old (s).
    pub robot_stale_s: Option<Real>,
    /// A shutdown signal arrived.
    pub shutdown: bool,
    /// The measured whole-body joint `.0` is `.1` beyond its upper limit.
    pub joint_beyond: Option<(usize, Real)>,
}

impl Fault {
    /// A healthy cycle.
    pub const NONE: Fault = Fault {
        fitness: None,
        rmse_m: None,
        front_share: None,
        no_depth_share: None,
        unconverged_step_m: None,
        non_finite: false,
        capture_back_ns: None,
        capture_ahead_ns: None,
        no_samples: false,
        jump_m: None,
        offset: None,
        leap: None,
        force_n: None,
        deadline_misses: 0,
        camera_lost: false,
        robot_error: false,
        robot_stale_s: None,
        shutdown: false,
        joint_beyond: None,
    };
    /// The tracker reports a lost match (fitness 0.1, below the 0.4 gate).
    pub const LOW_FITNESS: Fault = Fault { fitness: Some(0.1), ..Fault::NONE };
    /// No samples arrive.
    pub const NO_SAMPLES: Fault = Fault { no_samples: true, ..Fault::NONE };
}

/// The controller, an ideal robot and the recorded stream.
pub struct Rig {
    pub ctl: Controller,
    pub cfg: ControlConfig,
    pub limits: JointLimits,
    pub now: u64,
    pub joints: HsrJoints,
    pub seq: u64,
    last_capture_ns: u64,
    /// How far the back has drifted so far toward [`Fault::offset`] (m).
    drifted: Vector,
    /// Samples withheld so far for the current [`Fault::leap`] (past the gap: it shows).
    leap_wait: u32,
    /// World motion of the back (applied to the model) as a function of time (s).
    back: fn(Real) -> Isometry3<Real>,
    pub records: Vec<CycleRecord>,
    pub commands: Vec<JointCommand>,
    next_id: u64,
}

/// A back that does not move.
pub fn still(_: Real) -> Isometry3<Real> {
    Isometry3::identity()
}

/// The paper's quantitative pitch speed, 0.45 deg/s, about a waist axis 0.4 m below the path.
pub fn bowing(t: Real) -> Isometry3<Real> {
    let pivot = Vector3::new(0.8, 0.0, 0.45);
    let r = UnitQuaternion::from_axis_angle(&Vector3::y_axis(), (0.45 * t).to_radians());
    Translation3::from(pivot) * r * Translation3::from(-pivot)
}

impl Rig {
    /// The default stroke, straight down.
    pub fn new(control: ControlSection, back: fn(Real) -> Isometry3<Real>) -> Self {
        Self::with_stroke(control, &StrokeConfig::default(), back, -Vector::z())
    }

    /// A rig with its own stroke timing and the stroke along `dir` ([`reachable_model_along`]).
    pub fn with_stroke(
        control: ControlSection,
        stroke: &StrokeConfig,
        back: fn(Real) -> Isometry3<Real>,
        dir: Vector,
    ) -> Self {
        Self::with_robot(control, &RobotSection::default(), stroke, back, dir)
    }

    /// [`Rig::with_stroke`] with its own `[robot]` section.
    pub fn with_robot(
        control: ControlSection,
        robot: &RobotSection,
        stroke: &StrokeConfig,
        back: fn(Real) -> Isometry3<Real>,
        dir: Vector,
    ) -> Self {
        Self::with_interlock(control, robot, stroke, &InterlockConfig::default(), back, dir)
    }

    /// [`Rig::with_robot`] judged by its own interlock settings.
    pub fn with_interlock(
        control: ControlSection,
        robot: &RobotSection,
        stroke: &StrokeConfig,
        interlock: &InterlockConfig,
        back: fn(Real) -> Isometry3<Real>,
        dir: Vector,
    ) -> Self {
        let cfg = validate(&control, robot).unwrap();
        let limits = JointLimits::default();
        let model = reachable_model_along(&cfg, dir);
        let ctl = Controller::new(&cfg, interlock, stroke, &limits, model, &cfg.home).unwrap();
        Self {
            ctl,
            joints: cfg.home,
            cfg,
            limits,
            now: 1_000_000_000,
            seq: 0,
            last_capture_ns: 0,
            drifted: Vector::zeros(),
            leap_wait: 0,
            back,
            records: Vec::new(),
            commands: Vec::new(),
            next_id: 1,
        }
    }

    /// One cycle under `fault`; a sample every third cycle (≈ 30 Hz).
    pub fn step(&mut self, fault: Fault, command: Option<OperatorCommand>) -> ControlOutput {
        self.now += CYCLE_NS;
        let t_s = (self.now - 1_000_000_000) as Real * 1e-9;
        let slot = self.records.len().is_multiple_of(SAMPLE_EVERY) && !fault.no_samples;
        if fault.leap.is_none() {
            self.leap_wait = 0;
        }
        let in_gap = fault.leap.is_some() && self.leap_wait < LEAP_GAP_SAMPLES;
        if slot && in_gap {
            self.leap_wait += 1;
        }
        let sample = (slot && !in_gap).then(|| self.sample(&fault, t_s));
        let command = command.map(|c| {
            self.next_id += 1;
            CommandRequest { id: self.next_id, command: c }
        });
        let mut measured = self.joints;
        if let Some((k, beyond)) = fault.joint_beyond {
            let mut q = to_array(&measured);
            q[k] = WHOLE_BODY_LIMITS[k].2 + beyond;
            measured = from_array(&q, &measured);
        }
        let age_ns = fault.robot_stale_s.map_or(0, |s| (s * 1e9) as u64);
        let state = if fault.robot_error {
            Err(RobotError::LinkLost { since_ms: 500 })
        } else {
            Ok(JointState {
                t_ns: self.now - age_ns,
                joints: measured,
                contact_force_n: fault.force_n.unwrap_or(3.0),
            })
        };
        let inputs = ControlInputs {
            now_ns: self.now,
            state,
            sample,
            frame: None,
            deadline_misses: fault.deadline_misses,
            camera_lost: fault.camera_lost,
            shutdown: fault.shutdown,
            command,
        };
        let mut rec = CycleRecord::default();
        let out = self.ctl.step(&inputs, &mut rec);
        self.joints = from_array(&out.command.position, &self.joints);
        self.records.push(rec);
        self.commands.push(out.command);
        out
    }

    /// One healthy cycle without samples at `force_n`, not recorded (the rig's Vecs grow):
    /// for counting the controller's own allocations. `rec` is handed to the controller.
    pub fn step_unrecorded(&mut self, force_n: Real, rec: &mut CycleRecord) -> ControlOutput {
        self.now += CYCLE_NS;
        let inputs = ControlInputs {
            now_ns: self.now,
            state: Ok(JointState { t_ns: self.now, joints: self.joints, contact_force_n: force_n }),
            sample: None,
            frame: None,
            deadline_misses: 0,
            camera_lost: false,
            shutdown: false,
            command: None,
        };
        let out = self.ctl.step(&inputs, rec);
        self.joints = from_array(&out.command.position, &self.joints);
        out
    }

    /// What ICP would report: the back's world motion seen from the moving head camera, with
    /// `fault`'s changes.
    fn sample(&mut self, fault: &Fault, t_s: Real) -> TrackSample {
        self.seq += 1;
        let cam = head_camera_pose(&self.joints, &self.cfg.mount);
        let cam0 = head_camera_pose(&self.cfg.home, &self.cfg.mount);
        let goal = fault.offset.unwrap_or_else(Vector::zeros);
        let to_go = goal - self.drifted;
        let step = DRIFT_M_S * SAMPLE_PERIOD_S;
        self.drifted += if to_go.norm() <= step { to_go } else { to_go * (step / to_go.norm()) };
        let mut shift = self.drifted + fault.leap.unwrap_or_else(Vector::zeros);
        if let Some(j) = fault.jump_m.filter(|_| self.seq.is_multiple_of(2)) {
            shift.y += j;
        }
        let t = cam.inverse() * Translation3::from(shift) * (self.back)(t_s) * cam0;
        let t_capture_ns = match (fault.capture_back_ns, fault.capture_ahead_ns) {
            (Some(back), _) => self.last_capture_ns - back,
            (None, Some(ahead)) => self.now + ahead,
            (None, None) => self.now - 20_000_000,
        };
        self.last_capture_ns = t_capture_ns;
        TrackSample {
            transform: t,
            fitness: fault.fitness.unwrap_or(1.0),
            fitness_visible: fault.fitness.unwrap_or(1.0),
            rmse_m: fault.rmse_m.unwrap_or(0.003),
            front_share: fault.front_share.unwrap_or(0.0),
            no_depth_share: fault.no_depth_share.unwrap_or(0.0),
            converged: fault.unconverged_step_m.is_none(),
            last_step_m: fault.unconverged_step_m.unwrap_or(0.0),
            finite: !fault.non_finite,
            ..TrackSample::identity(self.seq, t_capture_ns)
        }
    }

    /// Healthy cycles until `done` holds for the newest record (at most `max_cycles`).
    pub fn run_until(&mut self, max_cycles: usize, done: impl FnMut(&CycleRecord) -> bool) -> bool {
        self.run_until_with(Fault::NONE, max_cycles, done)
    }

    /// [`Rig::run_until`] under `fault`.
    pub fn run_until_with(
        &mut self,
        fault: Fault,
        max_cycles: usize,
        mut done: impl FnMut(&CycleRecord) -> bool,
    ) -> bool {
        for _ in 0..max_cycles {
            self.step(fault, None);
            if done(self.records.last().unwrap()) {
                return true;
            }
        }
        false
    }

    /// Every command within velocity, acceleration and (finite-difference) jerk limits.
    pub fn assert_within_limits(&self) {
        assert_within_limits(&self.limits, &self.commands);
    }
}

/// Every command of `commands` (one per cycle) within velocity, acceleration and
/// finite-difference jerk limits.
pub fn assert_within_limits(limits: &JointLimits, commands: &[JointCommand]) {
    for (i, c) in commands.iter().enumerate() {
        for k in 0..DOF {
            assert!(c.velocity[k].abs() <= limits.velocity[k] * (1.0 + 1e-6) + 1e-9, "cycle {i} joint {k} v");
            assert!(
                c.acceleration[k].abs() <= limits.acceleration[k] * (1.0 + 1e-6) + 1e-9,
                "cycle {i} joint {k} a"
            );
            if i > 0 {
                let j = (c.acceleration[k] - commands[i - 1].acceleration[k]) / DT;
                assert!(j.abs() <= limits.jerk[k] * (1.0 + 1e-6) + 1e-6, "cycle {i} joint {k} jerk {j}");
            }
        }
    }
}

/// The control section that arms and starts on its own.
pub fn auto() -> ControlSection {
    ControlSection { auto_arm: true, auto_start: true, ..ControlSection::default() }
}
