//! Robot backends behind one trait, so the control loop runs the same on the simulated HSR and
//! on the real one (ROS 1, [`ros1`], cargo feature `ros1`, on by default).
//!
//! The control thread calls both methods once per cycle: implementations must not block, lock
//! or allocate after construction (they exchange fixed-size records with their own I/O threads).

#[cfg(feature = "ros1")]
pub mod ros1;
pub mod sim;

use rt_core::Real;
use rt_core::hsr_kinematics::HsrJoints;
use thiserror::Error;

/// Joints the whole-body command stream moves, in command order.
pub const DOF: usize = crate::telemetry::record::DOF;

/// The measured state of the robot.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct JointState {
    /// When it was measured (CLOCK_MONOTONIC ns).
    pub t_ns: u64,
    /// Joint positions, head included.
    pub joints: HsrJoints,
    /// Magnitude of the force on the ball (N), from the wrist force sensor.
    pub contact_force_n: Real,
}

/// One sample of the jerk-limited command stream, whole-body joint order (see [`DOF`]).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct JointCommand {
    /// Positions (m, rad).
    pub position: [Real; DOF],
    /// Velocities (m/s, rad/s).
    pub velocity: [Real; DOF],
    /// Accelerations (m/s², rad/s²).
    pub acceleration: [Real; DOF],
}

/// Why a robot backend could not read or command. `code()` is stable (1000 block).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Error)]
pub enum RobotError {
    /// No joint state for longer than the backend's timeout: the interlock trips robot link lost.
    #[error("robot link lost: no joint state for {since_ms} ms")]
    LinkLost {
        /// Age of the newest joint state.
        since_ms: u64,
    },
    /// The command was refused before it was sent (static reason: the control thread never
    /// formats).
    #[error("robot command rejected: {0}")]
    Rejected(&'static str),
}

impl RobotError {
    /// Stable numeric code.
    pub fn code(&self) -> u16 {
        match self {
            RobotError::LinkLost { .. } => 1000,
            RobotError::Rejected(_) => 1001,
        }
    }
}

/// A robot the control loop can read and command.
pub trait RobotBackend: Send {
    /// The newest measured state (never waits for a new one).
    fn read_state(&mut self, now_ns: u64) -> Result<JointState, RobotError>;
    /// Sends one command sample (never waits for the robot).
    fn send(&mut self, now_ns: u64, cmd: &JointCommand) -> Result<(), RobotError>;
}

/// The whole-body joints of `j` in command order.
pub fn to_array(j: &HsrJoints) -> [Real; DOF] {
    j.whole_body()
}

/// `head`'s joints with the whole-body ones replaced by `q` (the head is not commanded).
pub fn from_array(q: &[Real; DOF], head: &HsrJoints) -> HsrJoints {
    head.with_whole_body(q)
}

/// Radii of the arm as drawn and filtered: the upper arm (shoulder → wrist) and the wrist +
/// hand (m). Generous cylinders around the HSR's links.
pub const ARM_RADII_M: [Real; 2] = [0.05, 0.045];

/// The arm's axis points and the ball centre in a camera frame: what hides the back from the
/// head camera (the simulator draws it, the self-filter removes it).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ArmInCamera {
    /// Arm-flex joint.
    pub shoulder: rt_core::Point,
    /// Wrist (where wrist_flex turns).
    pub wrist: rt_core::Point,
    /// hand_palm_link.
    pub palm: rt_core::Point,
    /// Ball centre.
    pub ball: rt_core::Point,
}

/// [`ArmInCamera`] for joints `j` seen from `world_from_cam`.
pub fn arm_in_camera(
    j: &HsrJoints,
    world_from_cam: &nalgebra::Isometry3<Real>,
    ball_in_hand: &[Real; 3],
) -> ArmInCamera {
    let cam = world_from_cam.inverse();
    let [shoulder, wrist, palm] = rt_core::hsr_kinematics::arm_points(j).map(|x| cam * x);
    let ball = cam * rt_core::whole_body_ik::ball_pose(j, ball_in_hand).0;
    ArmInCamera { shoulder, wrist, palm, ball }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn arrays_round_trip_and_keep_the_head() {
        let j =
            HsrJoints { odom_x: 1.0, arm_lift: 0.2, wrist_roll: -0.3, head_tilt: -0.4, ..Default::default() };
        let q = to_array(&j);
        assert_eq!(q, [1.0, 0.0, 0.0, 0.2, 0.0, 0.0, 0.0, -0.3]);
        assert_eq!(from_array(&q, &j), j);
        assert_eq!(RobotError::LinkLost { since_ms: 300 }.code(), 1000);
        assert!(RobotError::LinkLost { since_ms: 300 }.to_string().contains("300 ms"));
    }
}
