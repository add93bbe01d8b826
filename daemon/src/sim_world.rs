//! The simulated world shared by the simulated HSR and the simulated camera: one clock origin,
//! one body, and the robot's pose flowing from the control thread to the capture thread through
//! a one-slot lock-free queue (newest wins), so the camera sees the arm where it really is.

use crate::camera::sim::{Body, Primitive};
use crate::robot::{ARM_RADII_M, arm_in_camera};
use crossbeam::queue::ArrayQueue;
use nalgebra::Isometry3;
use rt_core::hsr_kinematics::{HsrJoints, head_camera_pose};
use rt_core::whole_body_ik::ball_pose;
use rt_core::{Point, Real};
use std::sync::Arc;

/// The robot's joints at an instant, as the camera needs them.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RobotView {
    /// Measurement time (CLOCK_MONOTONIC ns).
    pub t_ns: u64,
    /// Joint positions.
    pub joints: HsrJoints,
}

/// Fixed facts of one simulated run.
#[derive(Debug, Clone)]
pub struct SimWorld {
    /// CLOCK_MONOTONIC time of simulated t = 0 (ns).
    pub t0_ns: u64,
    /// The person's body (same config as the camera's: bit-identical surfaces).
    pub body: Body,
    /// The camera's pose in `odom` at the start: the frame the scene is configured in.
    pub world_from_cam0: Isometry3<Real>,
    /// The camera's pose on `head_tilt_link`.
    pub mount: Isometry3<Real>,
    /// Ball centre in `hand_palm_link` (m).
    pub ball_in_hand: [Real; 3],
    /// Ball radius (m).
    pub ball_radius_m: Real,
    /// Newest robot pose for the camera.
    pub view: Arc<ArrayQueue<RobotView>>,
    /// What the segmenter labels the robot's pixels: −1 (not a person) or
    /// [`crate::camera::sim::raster::INHERIT_LABEL`] (the part of the person they cover).
    pub robot_label: i8,
}

impl SimWorld {
    /// Simulated time (s) at monotonic time `t_ns`.
    pub fn sim_time_s(&self, t_ns: u64) -> Real {
        t_ns.saturating_sub(self.t0_ns) as Real * 1e-9
    }

    /// The camera's pose in `odom` for joints `j`.
    pub fn world_from_cam(&self, j: &HsrJoints) -> Isometry3<Real> {
        head_camera_pose(j, &self.mount)
    }

    /// Maps the scene's frame (camera at start) into the camera frame for joints `j`.
    pub fn cam_from_cam0(&self, j: &HsrJoints) -> Isometry3<Real> {
        self.world_from_cam(j).inverse() * self.world_from_cam0
    }

    /// The ball centre in `odom` for joints `j`.
    pub fn ball_centre(&self, j: &HsrJoints) -> Point {
        ball_pose(j, &self.ball_in_hand).0
    }

    /// The arm links and the ball as primitives in the camera frame of joints `j` (labelled
    /// `robot_label`), written into `out`.
    pub fn robot_primitives(&self, j: &HsrJoints, out: &mut heapless::Vec<Primitive, 4>) {
        out.clear();
        let a = arm_in_camera(j, &self.world_from_cam(j), &self.ball_in_hand);
        let label = self.robot_label;
        let _ = out.push(Primitive::Capsule { a: a.shoulder, b: a.wrist, radius: ARM_RADII_M[0], label });
        let _ = out.push(Primitive::Capsule { a: a.wrist, b: a.palm, radius: ARM_RADII_M[1], label });
        let _ = out.push(Primitive::Sphere { centre: a.ball, radius: self.ball_radius_m, label });
    }
}

/// Half-width of the arc-length window searched for the nearest true path point (m).
pub const TRUTH_WINDOW_M: Real = 0.15;

/// The commanded ball against the true moving path ([`PathTruth::follow_error`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FollowError {
    /// Distance from the true path curve (m).
    pub to_path_m: Real,
    /// Distance from the true ball centre at the stroke's arc length (m).
    pub to_centre_m: Real,
}

/// Ground truth of the stroke path on the simulated back: each model path sample is pinned to
/// the body's surface coordinates (u, v) at the model's time, so at any later time its true
/// position is where the moving, twisting surface has taken that (u, v). The control thread
/// compares the commanded ball with it (the simulator's "hand within a stated distance of the
/// true moving path").
#[derive(Debug, Clone)]
pub struct PathTruth {
    world: SimWorld,
    uv: Vec<[Real; 2]>,
    step_m: Real,
    offset_m: Real,
}

impl PathTruth {
    /// Pins `path_world` (odom, arc-length step `step_m`) to the body at simulated time
    /// `t_model_s`; `offset_m` = ball radius − press depth (centre above the surface).
    pub fn new(
        world: &SimWorld,
        path_world: &[Point],
        step_m: Real,
        t_model_s: Real,
        offset_m: Real,
    ) -> Self {
        let pose = world.body.surface_at(t_model_s);
        let spring = crate::camera::sim::SpringModel::default();
        let to_cam0 = world.world_from_cam0.inverse();
        let uv = path_world
            .iter()
            .map(|p| crate::camera::sim::contact(&pose, &(to_cam0 * p), 0.0, 0.0, &spring).uv)
            .collect();
        Self { world: world.clone(), uv, step_m, offset_m }
    }

    /// Distance (m) from `p` to the true ball-centre path at time `t_ns`, searched over arc
    /// lengths within `window_m` of `s_m` in `step_m / 2` steps: how far the hand is from the
    /// moving path, whatever its lag along it.
    pub fn distance_to_path(&self, p: &Point, s_m: Real, window_m: Real, t_ns: u64) -> Option<Real> {
        let h = 0.5 * self.step_m;
        let n = (window_m / h).ceil() as i64;
        (-n..=n)
            .filter_map(|k| self.ball_centre(s_m + k as Real * h, t_ns))
            .map(|c| (c - p).norm())
            .min_by(|a, b| a.total_cmp(b))
    }

    /// How far the ball of the joint command `command` is from the truth at arc length `s_m`
    /// and time `t_ns`: from the true path curve (nearest point within [`TRUTH_WINDOW_M`] of
    /// `s_m`, whatever the lag along it) and from the true ball centre at `s_m` itself (m).
    pub fn follow_error(
        &self,
        command: &[Real; crate::robot::DOF],
        ball_in_hand: &[Real; 3],
        s_m: Real,
        t_ns: u64,
    ) -> FollowError {
        let b = ball_pose(&crate::robot::from_array(command, &HsrJoints::default()), ball_in_hand).0;
        FollowError {
            to_path_m: self.distance_to_path(&b, s_m, TRUTH_WINDOW_M, t_ns).unwrap_or(0.0),
            to_centre_m: self.ball_centre(s_m, t_ns).map_or(0.0, |c| (b - c).norm()),
        }
    }

    /// The true ball centre (odom) at arc length `s_m` and monotonic time `t_ns`.
    pub fn ball_centre(&self, s_m: Real, t_ns: u64) -> Option<Point> {
        let n = self.uv.len();
        if n < 2 || self.step_m <= 0.0 {
            return None;
        }
        let x = (s_m / self.step_m).clamp(0.0, (n - 1) as Real);
        let i = (x.floor() as usize).min(n - 2);
        let f = x - i as Real;
        let (a, b) = (self.uv[i], self.uv[i + 1]);
        let (u, v) = (a[0] + (b[0] - a[0]) * f, a[1] + (b[1] - a[1]) * f);
        let sp = self.world.body.surface_at(self.world.sim_time_s(t_ns)).eval(u, v);
        Some(self.world.world_from_cam0 * (sp.p + sp.normal() * self.offset_m))
    }
}
