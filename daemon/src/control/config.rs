//! `[control]` (the loop and the stroke's phases) and `[robot]` (the HSR's pose, the camera
//! mount, the workspace): the settings the control thread is built from.

use nalgebra::Isometry3;
use rt_core::Real;
use rt_core::error::check_range;
use rt_core::hsr_kinematics::{HsrJoints, WHOLE_BODY_LIMITS, XTION_MOUNT, origin};
use rt_core::resolved_rate::RateGains;
use rt_core::whole_body_ik::IkConfig;

use super::controller::LIMIT_MARGIN;
use serde::Deserialize;

/// `[control]`.
#[derive(Debug, Clone, Deserialize, serde::Serialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct ControlSection {
    /// Control rate (Hz); 100 = the HSR controllers' own rate.
    pub rate_hz: Real,
    /// Arm automatically once the interlock allows it (the simulator; never on the robot).
    pub auto_arm: bool,
    /// Start the stroke automatically once armed (the simulator; never on the robot).
    pub auto_start: bool,
    /// Ball back-off from the back before touching and after lifting off (m).
    pub approach_offset_m: Real,
    /// Speed of the ball on its way to the pose above S (m/s).
    pub approach_speed_m_s: Real,
    /// Speed of the ball descending onto and lifting off the back (m/s).
    pub descend_speed_m_s: Real,
    /// The ball counts as "there" when its commanded centre is this close to the target (m).
    pub arrive_tolerance_m: Real,
    /// Frame slots shared by the capture and tracker threads.
    pub frame_pool: usize,
    /// No frame from the camera for this long = camera lost (s).
    pub camera_timeout_s: Real,
    /// Longest back-off of the ball along its approach axis over one latched stop when the
    /// measured force is above `[interlock] contact_force_max_n` (m; 0 = hold, never release).
    pub release_max_m: Real,
    /// Speed of that back-off (m/s): slow, the ball leaves the person, it does not jump.
    pub release_speed_m_s: Real,
    /// How far the back-off goes on once the force is at the limit again (m): the back's
    /// breathing and sway, so the next breath does not press it back above the limit.
    pub release_clearance_m: Real,
    /// A one-shot `strokerd run` ends (summary, exit 3) once the robot has held this long on
    /// a latched stop nobody re-armed (s; 0 = wait for the operator): the simulator has none.
    pub trip_exit_s: Real,
}

impl Default for ControlSection {
    fn default() -> Self {
        Self {
            rate_hz: 100.0,
            auto_arm: false,
            auto_start: false,
            approach_offset_m: 0.08,
            approach_speed_m_s: 0.08,
            descend_speed_m_s: 0.02,
            arrive_tolerance_m: 0.005,
            frame_pool: 4,
            camera_timeout_s: 0.5,
            release_max_m: 0.1,
            release_speed_m_s: 0.05,
            release_clearance_m: 0.02,
            trip_exit_s: 0.0,
        }
    }
}

/// Default IK weights: the base moves least, turning most of all (a turn of the base swings the
/// head camera's view of the back and the whole arm with it); the lift next (it also moves
/// the camera, by half); the arm's rotary joints do the stroking. Ratios as in the HSR's own
/// pseudo end-effector controller, which weighs the base and the lift far above the arm.
pub const DEFAULT_IK_WEIGHTS: [Real; 8] = [100.0, 100.0, 300.0, 10.0, 1.0, 1.0, 1.0, 1.0];

/// `[robot]`.
#[derive(Debug, Clone, Deserialize, serde::Serialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct RobotSection {
    /// "sim" (the simulated HSR) or "ros1" (the HSR-B over ROS 1, `[ros1]`).
    pub backend: String,
    /// Whole-body joints at start and after a stroke: odom_x, odom_y, odom_t, arm_lift, arm_flex,
    /// arm_roll, wrist_flex, wrist_roll (m, rad).
    pub home: [Real; 8],
    /// Head pan and tilt held during the stroke (rad).
    pub head_pan_rad: Real,
    /// See `head_pan_rad`.
    pub head_tilt_rad: Real,
    /// The D435's optical frame on `head_tilt_link`: xyz (m) and rpy (rad).
    pub camera_mount_xyz: [Real; 3],
    /// See `camera_mount_xyz`.
    pub camera_mount_rpy: [Real; 3],
    /// Ball centre in `hand_palm_link` (m).
    pub ball_in_hand: [Real; 3],
    /// Whole-body IK weights per joint (odom_x, odom_y, odom_t, arm_lift, arm_flex, arm_roll,
    /// wrist_flex, wrist_roll): larger = moves less.
    pub ik_weights: [Real; 8],
    /// Fraction of the way back to the phase's starting posture the redundant joints move per
    /// control cycle, in the IK's null space (0 = free to drift, 1 = snap back).
    pub ik_posture_gain: Real,
    /// Gain of the resolved-rate law on the ball's pose error (1/s): how fast the command closes
    /// the distance to the moving target.
    pub rate_error_gain: Real,
    /// Null-space gain of the resolved-rate law toward the IK posture (1/s).
    pub rate_posture_gain: Real,
    /// How much the palm's approach axis counts in the rate law against the ball's place
    /// (m/rad), when not both can be had: the person feels where the ball is, not its tilt.
    pub rate_axis_weight: Real,
    /// On the back, each joint's rate stays within what its acceleration limit reaches in this
    /// time from its present velocity (s; 0 = off): the stream limits every joint on its own,
    /// so a slow joint (the base) would lag its share while the arm did its own at once.
    pub rate_accel_horizon_s: Real,
    /// Box in `odom` the ball centre must stay in (m): min x, y, z …
    pub workspace_min: [Real; 3],
    /// … and max x, y, z.
    pub workspace_max: [Real; 3],
    /// No joint state for this long = robot link lost (s).
    pub joint_state_timeout_s: Real,
}

impl Default for RobotSection {
    fn default() -> Self {
        Self {
            backend: "sim".into(),
            home: [0.0, 0.0, 0.0, 0.25, -0.6, 0.0, -0.97, 0.0],
            head_pan_rad: 0.0,
            head_tilt_rad: -0.35,
            camera_mount_xyz: XTION_MOUNT.0,
            camera_mount_rpy: XTION_MOUNT.1,
            ball_in_hand: IkConfig::default().ball_in_hand,
            ik_weights: DEFAULT_IK_WEIGHTS,
            ik_posture_gain: 0.05,
            rate_error_gain: 0.5,
            // Measured in config/strokerd.toml.
            rate_posture_gain: 0.05,
            rate_axis_weight: 0.1,
            rate_accel_horizon_s: 0.3,
            workspace_min: [0.2, -0.6, 0.3],
            workspace_max: [1.5, 0.6, 1.5],
            joint_state_timeout_s: 0.1,
        }
    }
}

/// The validated `[control]` + `[robot]`.
#[derive(Debug, Clone, PartialEq)]
pub struct ControlConfig {
    /// `[control]` as written (checked).
    pub control: ControlSection,
    /// Home joints (head included).
    pub home: HsrJoints,
    /// Camera on `head_tilt_link`.
    pub mount: Isometry3<Real>,
    /// IK, with the ball's place in the hand from `[robot]`.
    pub ik: IkConfig,
    /// See `RobotSection::ik_posture_gain`.
    pub ik_posture_gain: Real,
    /// The rate law's gains and axis weight (`RobotSection::rate_error_gain`,
    /// `rate_posture_gain`, `rate_axis_weight`), validated.
    pub rate: RateGains,
    /// See `RobotSection::rate_accel_horizon_s`.
    pub rate_accel_horizon_s: Real,
    /// Workspace box.
    pub workspace: ([Real; 3], [Real; 3]),
    /// See `RobotSection::joint_state_timeout_s`.
    pub joint_state_timeout_s: Real,
}

impl ControlConfig {
    /// Control period (ns).
    pub fn period_ns(&self) -> u64 {
        (1e9 / self.control.rate_hz).round() as u64
    }
}

/// `robot.home` entry by entry, for the error message: each names its joint.
const HOME_KEYS: [&str; 8] = [
    "robot.home[0] (odom_x)",
    "robot.home[1] (odom_y)",
    "robot.home[2] (odom_t)",
    "robot.home[3] (arm_lift)",
    "robot.home[4] (arm_flex)",
    "robot.home[5] (arm_roll)",
    "robot.home[6] (wrist_flex)",
    "robot.home[7] (wrist_roll)",
];

/// Largest |odom_x|, |odom_y| of the home pose (m): the base starts inside the workspace's own
/// horizontal bound ([`WORKSPACE_XY_M`]).
const HOME_ODOM_XY_M: Real = 2.0;

/// The allowed range of each `robot.home` entry: the HSR-B's URDF joint limits less the
/// controller's [`LIMIT_MARGIN`] (every commanded target stays that far inside), so that the
/// robot starts from a pose it is allowed to command; the base within [`HOME_ODOM_XY_M`] and
/// its heading within one turn.
const HOME_ALLOWED: [&str; 8] = [
    "odom_x: -2..=2 m",
    "odom_y: -2..=2 m",
    "odom_t: -3.1416..=3.1416 rad",
    "arm_lift: 0.005..=0.685 m (URDF 0..=0.69 less the controller's 0.005 margin)",
    "arm_flex: -2.615..=-0.005 rad (URDF -2.62..=0 less the controller's 0.005 margin)",
    "arm_roll: -2.085..=3.835 rad (URDF -2.09..=3.84 less the controller's 0.005 margin)",
    "wrist_flex: -1.915..=1.215 rad (URDF -1.92..=1.22 less the controller's 0.005 margin)",
    "wrist_roll: -1.915..=3.665 rad (URDF -1.92..=3.67 less the controller's 0.005 margin)",
];

/// Horizontal bound of the workspace box in `odom` (m): the base starts at the origin, the arm
/// reaches about 0.7 m from it (HSR-B data sheet: arm_flex to hand_palm 0.345 + 0.1405 m, plus
/// the 0.141 m offset and the ball), and a stroke needs no more than a metre of base travel.
const WORKSPACE_XY_M: Real = 2.0;

/// Highest the ball's centre can be (m): the HSR-B's arm_lift_joint at 0.34 m plus its 0.69 m
/// travel, the arm (0.345 m) and the hand (0.1405 m) straight up, and the ball (~0.06 m) ≈ 1.58.
const WORKSPACE_TOP_M: Real = 1.6;

/// Longest `control.camera_timeout_s` and `robot.joint_state_timeout_s` (s): what the robot may
/// run on without fresh eyes or without hearing its own joints. The camera's matches
/// `[interlock] stale_max_s`'s ceiling (15 frames at 30 fps); the link's is the HSR's own omni
/// base command_timeout (0.5 s, after which its controller stops the base).
pub const TIMEOUT_CEILING_S: Real = 0.5;

/// Longest `control.release_max_m` (m): twice the approach offset's default, more than the
/// 6.7 cm the simulator's soft back (300 N/m, `camera/sim/contact.rs`) needs to fall from the
/// 20 N force limit to nothing, and short
/// enough that a release cannot carry the arm far from where the stop left it.
pub const RELEASE_MAX_CEILING_M: Real = 0.15;

/// The home pose's range of joint `k` (see [`HOME_ALLOWED`]).
fn home_range(k: usize) -> (Real, Real) {
    match k {
        0 | 1 => (-HOME_ODOM_XY_M, HOME_ODOM_XY_M),
        2 => (-std::f64::consts::PI, std::f64::consts::PI),
        _ => (WHOLE_BODY_LIMITS[k].1 + LIMIT_MARGIN, WHOLE_BODY_LIMITS[k].2 - LIMIT_MARGIN),
    }
}

/// Validates both sections, naming the key of the first bad value.
pub fn validate(c: &ControlSection, r: &RobotSection) -> Result<ControlConfig, rt_core::Error> {
    check_range("control.rate_hz", c.rate_hz, 10.0, 1000.0, "10..=1000 Hz")?;
    check_range("control.approach_offset_m", c.approach_offset_m, 0.02, 0.3, "0.02..=0.3 m")?;
    check_range("control.approach_speed_m_s", c.approach_speed_m_s, 0.01, 0.25, "0.01..=0.25 m/s")?;
    check_range("control.descend_speed_m_s", c.descend_speed_m_s, 0.005, 0.1, "0.005..=0.1 m/s")?;
    check_range("control.arrive_tolerance_m", c.arrive_tolerance_m, 1e-4, 0.05, "1e-4..=0.05 m")?;
    check_range("control.frame_pool", c.frame_pool as f64, 2.0, 64.0, "2..=64")?;
    check_range(
        "control.camera_timeout_s",
        c.camera_timeout_s,
        0.05,
        TIMEOUT_CEILING_S,
        "0.05..=0.5 s (15 frames at 30 fps)",
    )?;
    check_range(
        "control.release_max_m",
        c.release_max_m,
        0.0,
        RELEASE_MAX_CEILING_M,
        "0..=0.15 m (0 = hold, never release)",
    )?;
    check_range("control.release_speed_m_s", c.release_speed_m_s, 0.005, 0.1, "0.005..=0.1 m/s")?;
    check_range("control.release_clearance_m", c.release_clearance_m, 0.0, 0.05, "0..=0.05 m")?;
    check_range("control.trip_exit_s", c.trip_exit_s, 0.0, 3600.0, "0..=3600 s (0 = wait for the operator)")?;
    for (k, v) in r.home.into_iter().enumerate() {
        let (lo, hi) = home_range(k);
        check_range(HOME_KEYS[k], v, lo, hi, HOME_ALLOWED[k])?;
    }
    check_range("robot.head_pan_rad", r.head_pan_rad, -3.84, 1.75, "-3.84..=1.75 rad")?;
    check_range("robot.head_tilt_rad", r.head_tilt_rad, -1.57, 0.52, "-1.57..=0.52 rad")?;
    for v in r.camera_mount_xyz {
        check_range("robot.camera_mount_xyz", v, -0.5, 0.5, "-0.5..=0.5 m")?;
    }
    for v in r.camera_mount_rpy {
        check_range("robot.camera_mount_rpy", v, -7.0, 7.0, "-7..=7 rad")?;
    }
    for i in 0..3 {
        let (lo, hi, key_min, key_max) = if i < 2 {
            (
                -WORKSPACE_XY_M,
                WORKSPACE_XY_M,
                ["robot.workspace_min[0] (x)", "robot.workspace_min[1] (y)"][i],
                ["robot.workspace_max[0] (x)", "robot.workspace_max[1] (y)"][i],
            )
        } else {
            (0.0, WORKSPACE_TOP_M, "robot.workspace_min[2] (z)", "robot.workspace_max[2] (z)")
        };
        let (range_min, range_max) = if i < 2 {
            ("-2..=2 m (the arm's reach and a metre of base travel)", "above workspace_min, ..=2 m")
        } else {
            (
                "0..=1.6 m (the floor up to the ball's highest reach)",
                "above workspace_min, ..=1.6 m (the ball's highest reach)",
            )
        };
        check_range(key_min, r.workspace_min[i], lo, hi, range_min)?;
        check_range(key_max, r.workspace_max[i], r.workspace_min[i] + 0.01, hi, range_max)?;
    }
    check_range(
        "robot.joint_state_timeout_s",
        r.joint_state_timeout_s,
        0.01,
        TIMEOUT_CEILING_S,
        "0.01..=0.5 s (the HSR base's own command timeout)",
    )?;
    check_range("robot.ik_posture_gain", r.ik_posture_gain, 0.0, 1.0, "0..=1")?;
    let rate =
        RateGains { error: r.rate_error_gain, posture: r.rate_posture_gain, axis_weight: r.rate_axis_weight };
    rate.validate()?;
    check_range("robot.rate_accel_horizon_s", r.rate_accel_horizon_s, 0.0, 5.0, "0..=5 s")?;
    let ik = IkConfig { ball_in_hand: r.ball_in_hand, weights: r.ik_weights, ..IkConfig::default() };
    ik.validate()?;
    let home = crate::robot::from_array(
        &r.home,
        &HsrJoints { head_pan: r.head_pan_rad, head_tilt: r.head_tilt_rad, ..Default::default() },
    );
    Ok(ControlConfig {
        control: c.clone(),
        home,
        mount: origin(r.camera_mount_xyz, r.camera_mount_rpy),
        ik,
        ik_posture_gain: r.ik_posture_gain,
        rate,
        rate_accel_horizon_s: r.rate_accel_horizon_s,
        workspace: (r.workspace_min, r.workspace_max),
        joint_state_timeout_s: r.joint_state_timeout_s,
    })
}
