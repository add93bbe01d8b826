//! Robot backends behind one trait, so the control loop runs the same on the simulated HSR and
//! on the real one (ROS 1, a later backend).
//!
//! The control thread calls both methods once per cycle: implementations must not block, lock
//! or allocate after construction (they exchange fixed-size records with their own I/O threads).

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
    [j.odom_x, j.odom_y, j.odom_t, j.arm_lift, j.arm_flex, j.arm_roll, j.wrist_flex, j.wrist_roll]
}

/// `head`'s joints with the whole-body ones replaced by `q` (the head is not commanded).
pub fn from_array(q: &[Real; DOF], head: &HsrJoints) -> HsrJoints {
    HsrJoints {
        odom_x: q[0],
        odom_y: q[1],
        odom_t: q[2],
        arm_lift: q[3],
        arm_flex: q[4],
        arm_roll: q[5],
        wrist_flex: q[6],
        wrist_roll: q[7],
        ..*head
    }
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
