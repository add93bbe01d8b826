//! The simulated HSR: follows the command stream exactly (the HSR's trajectory controllers run
//! open loop on positions), reports the joints, measures the ball's contact force against the
//! simulated back, and publishes its pose for the simulated camera.

use super::{DOF, JointCommand, JointState, RobotBackend, RobotError, from_array};
use crate::camera::sim::{SpringModel, contact};
use crate::sim_world::{RobotView, SimWorld};
use rt_core::Real;
use rt_core::hsr_kinematics::HsrJoints;

/// What a [`SimRobot`] carries from one cycle to the next (its world is fixed).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SimRobotState {
    joints: HsrJoints,
    last_penetration: Option<(u64, Real)>,
}

/// A simulated HSR in a [`SimWorld`].
pub struct SimRobot {
    world: SimWorld,
    joints: HsrJoints,
    spring: SpringModel,
    last_penetration: Option<(u64, Real)>,
    link_lost_after_s: Option<Real>,
}

impl SimRobot {
    /// Starts at `home`; `link_lost_after_s` injects a lost controller link from that simulated
    /// time on (a fault for tests).
    pub fn new(world: SimWorld, home: HsrJoints, link_lost_after_s: Option<Real>) -> Self {
        let mut r = Self {
            world,
            joints: home,
            spring: SpringModel::default(),
            last_penetration: None,
            link_lost_after_s,
        };
        r.publish(r.world.t0_ns);
        r
    }

    /// The joints the robot is at.
    pub fn joints(&self) -> HsrJoints {
        self.joints
    }

    /// Its state, to go back to with [`SimRobot::restore`] (a fork of the simulation; the pose
    /// it published is in the world's queue, the world's to save).
    pub fn state(&self) -> SimRobotState {
        SimRobotState { joints: self.joints, last_penetration: self.last_penetration }
    }

    /// Puts back a state from [`SimRobot::state`] (publishes nothing).
    pub fn restore(&mut self, s: &SimRobotState) {
        self.joints = s.joints;
        self.last_penetration = s.last_penetration;
    }

    fn publish(&mut self, now_ns: u64) {
        let _ = self.world.view.force_push(RobotView { t_ns: now_ns, joints: self.joints });
    }

    /// Contact force magnitude (N) of the ball against the back at `now_ns`.
    fn force_n(&mut self, now_ns: u64) -> Real {
        let w = &self.world;
        let pose = w.body.surface_at(w.sim_time_s(now_ns));
        let centre = w.world_from_cam0.inverse() * w.ball_centre(&self.joints);
        let rate = match self.last_penetration {
            Some((t, p)) if now_ns > t => {
                let c = contact(&pose, &centre, w.ball_radius_m, 0.0, &self.spring);
                (c.penetration_m - p) / ((now_ns - t) as Real * 1e-9)
            }
            _ => 0.0,
        };
        let c = contact(&pose, &centre, w.ball_radius_m, rate, &self.spring);
        self.last_penetration = Some((now_ns, c.penetration_m));
        c.force_n
    }

    fn link_lost(&self, now_ns: u64) -> bool {
        self.link_lost_after_s.is_some_and(|t| self.world.sim_time_s(now_ns) >= t)
    }
}

impl RobotBackend for SimRobot {
    fn read_state(&mut self, now_ns: u64) -> Result<JointState, RobotError> {
        if self.link_lost(now_ns) {
            let since = self.world.sim_time_s(now_ns) - self.link_lost_after_s.unwrap_or(0.0);
            return Err(RobotError::LinkLost { since_ms: (since * 1e3) as u64 });
        }
        let contact_force_n = self.force_n(now_ns);
        Ok(JointState { t_ns: now_ns, joints: self.joints, contact_force_n })
    }

    fn send(&mut self, now_ns: u64, cmd: &JointCommand) -> Result<(), RobotError> {
        if !cmd.position.iter().chain(&cmd.velocity).all(|v| v.is_finite()) {
            return Err(RobotError::Rejected("non-finite joint command"));
        }
        if self.link_lost(now_ns) {
            return Err(RobotError::Rejected("controller link lost"));
        }
        let q: [Real; DOF] = cmd.position;
        self.joints = from_array(&q, &self.joints);
        self.publish(now_ns);
        Ok(())
    }
}
