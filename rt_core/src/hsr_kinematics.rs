//! Forward kinematics of the Toyota HSR-B (`hsrb4s` URDF, hsr-project/hsrb_description): the
//! hand (`hand_palm_link`) and the head camera, from the 8 joints the whole-body controller moves
//! plus the head's pan and tilt. Joint origins, axes and limits are from
//! `shared/reference/facts.md` §1.2 (URDF rpy: R = Rz(yaw)·Ry(pitch)·Rx(roll)).
//!
//! The base is the controllers' virtual planar joint (odom_x, odom_y, odom_t) placing
//! `base_footprint` in `odom`; `torso_lift_joint` mimics `arm_lift_joint` × 0.5; `wrist_roll_link`
//! coincides with `wrist_ft_sensor_mount_link` (the F/T sensor's two fixed joints cancel). The
//! D435 on the head is a custom mount, so the camera's pose on `head_tilt_link` is a parameter;
//! [`XTION_MOUNT`] is the stock sensor's, for reference.

use crate::{Point, Real, Vector};
use nalgebra::{Isometry3, Translation3, UnitQuaternion};
use std::f64::consts::{FRAC_PI_2, PI};

/// Joint positions (m for prismatic, rad for revolute).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct HsrJoints {
    /// Base position in odom, x (m).
    pub odom_x: Real,
    /// Base position in odom, y (m).
    pub odom_y: Real,
    /// Base heading in odom (rad).
    pub odom_t: Real,
    /// Arm lift (m), 0..=0.69; the torso (head) rises by half of it.
    pub arm_lift: Real,
    /// Arm flex (rad), −2.62..=0 (negative pitches the arm forward).
    pub arm_flex: Real,
    /// Arm roll (rad), −2.09..=3.84.
    pub arm_roll: Real,
    /// Wrist flex (rad), −1.92..=1.22.
    pub wrist_flex: Real,
    /// Wrist roll (rad), −1.92..=3.67.
    pub wrist_roll: Real,
    /// Head pan (rad), −3.84..=1.75.
    pub head_pan: Real,
    /// Head tilt (rad), −1.57..=0.52 (negative looks down).
    pub head_tilt: Real,
}

impl HsrJoints {
    /// The 8 whole-body joints in command order (odom_x, odom_y, odom_t, arm_lift, arm_flex,
    /// arm_roll, wrist_flex, wrist_roll): the order of [`WHOLE_BODY_LIMITS`], IK and the stream.
    pub fn whole_body(&self) -> [Real; 8] {
        [
            self.odom_x,
            self.odom_y,
            self.odom_t,
            self.arm_lift,
            self.arm_flex,
            self.arm_roll,
            self.wrist_flex,
            self.wrist_roll,
        ]
    }

    /// These joints with the whole-body ones replaced by `q` (command order); the head is kept.
    pub fn with_whole_body(&self, q: &[Real; 8]) -> Self {
        let [odom_x, odom_y, odom_t, arm_lift, arm_flex, arm_roll, wrist_flex, wrist_roll] = *q;
        Self { odom_x, odom_y, odom_t, arm_lift, arm_flex, arm_roll, wrist_flex, wrist_roll, ..*self }
    }
}

/// Name, lower and upper limit and velocity limit of each whole-body joint (URDF / MoveIt).
pub const WHOLE_BODY_LIMITS: [(&str, Real, Real, Real); 8] = [
    ("odom_x", Real::NEG_INFINITY, Real::INFINITY, 0.2),
    ("odom_y", Real::NEG_INFINITY, Real::INFINITY, 0.2),
    ("odom_t", Real::NEG_INFINITY, Real::INFINITY, 1.0),
    ("arm_lift_joint", 0.0, 0.69, 0.2),
    ("arm_flex_joint", -2.62, 0.0, 1.2),
    ("arm_roll_joint", -2.09, 3.84, 2.0),
    ("wrist_flex_joint", -1.92, 1.22, 1.5),
    ("wrist_roll_joint", -1.92, 3.67, 1.5),
];

/// The stock head sensor's (ASUS Xtion) pose on `head_tilt_link`, optical convention.
pub const XTION_MOUNT: ([Real; 3], [Real; 3]) = ([-0.079796, 0.022, 0.215172], [-FRAC_PI_2, 0.0, -FRAC_PI_2]);

/// A URDF joint origin: translation xyz, then rotation rpy.
pub fn origin(xyz: [Real; 3], rpy: [Real; 3]) -> Isometry3<Real> {
    Isometry3::from_parts(
        Translation3::new(xyz[0], xyz[1], xyz[2]),
        UnitQuaternion::from_euler_angles(rpy[0], rpy[1], rpy[2]),
    )
}

/// Rotation by `q` about a unit axis.
fn revolute(axis: Vector, q: Real) -> Isometry3<Real> {
    Isometry3::from_parts(Translation3::identity(), UnitQuaternion::from_scaled_axis(axis * q))
}

/// Translation by `q` along a unit axis.
fn prismatic(axis: Vector, q: Real) -> Isometry3<Real> {
    Isometry3::from_parts(Translation3::from(axis * q), UnitQuaternion::identity())
}

fn neg_y() -> Vector {
    Vector::new(0.0, -1.0, 0.0)
}

/// `base_footprint` in `odom` (the virtual planar joint).
pub fn base_pose(j: &HsrJoints) -> Isometry3<Real> {
    Isometry3::from_parts(
        Translation3::new(j.odom_x, j.odom_y, 0.0),
        UnitQuaternion::from_scaled_axis(Vector::z() * j.odom_t),
    )
}

/// `hand_palm_link` in `odom`.
pub fn hand_palm_pose(j: &HsrJoints) -> Isometry3<Real> {
    base_pose(j)
        * origin([0.0, 0.0, 0.340], [0.0; 3])
        * prismatic(Vector::z(), j.arm_lift)
        * origin([0.141, 0.078, 0.0], [0.0; 3])
        * revolute(neg_y(), j.arm_flex)
        * origin([0.005, 0.0, 0.345], [0.0; 3])
        * revolute(Vector::z(), j.arm_roll)
        * revolute(neg_y(), j.wrist_flex)
        * revolute(Vector::z(), j.wrist_roll)
        * origin([0.012, 0.0, 0.1405], [0.0, 0.0, PI])
}

/// Points along the arm in `odom`, for drawing it (the simulator's occluders, self-filtering):
/// the arm-flex joint (shoulder), the wrist (arm_roll_link's end, where wrist_flex turns) and the
/// palm. The links between consecutive points are what hides the back from the head camera.
pub fn arm_points(j: &HsrJoints) -> [Point; 3] {
    let shoulder = base_pose(j)
        * origin([0.0, 0.0, 0.340], [0.0; 3])
        * prismatic(Vector::z(), j.arm_lift)
        * origin([0.141, 0.078, 0.0], [0.0; 3]);
    let wrist = shoulder
        * revolute(neg_y(), j.arm_flex)
        * origin([0.005, 0.0, 0.345], [0.0; 3])
        * revolute(Vector::z(), j.arm_roll);
    let at = |t: &Isometry3<Real>| Point::from(t.translation.vector);
    [at(&shoulder), at(&wrist), at(&hand_palm_pose(j))]
}

/// `head_tilt_link` in `odom` (the torso rises by half the arm lift).
pub fn head_tilt_pose(j: &HsrJoints) -> Isometry3<Real> {
    base_pose(j)
        * origin([0.0, 0.0, 0.752], [0.0; 3])
        * prismatic(Vector::z(), 0.5 * j.arm_lift)
        * revolute(Vector::z(), j.head_pan)
        * origin([0.02, 0.0, 0.0], [0.0; 3])
        * revolute(neg_y(), j.head_tilt)
}

/// The head camera's optical frame (z forward, x right, y down) in `odom`, for a camera mounted
/// at `mount` on `head_tilt_link`.
pub fn head_camera_pose(j: &HsrJoints, mount: &Isometry3<Real>) -> Isometry3<Real> {
    head_tilt_pose(j) * mount
}

/// The first joint outside its limits, with its value (IK and the interlock use it).
pub fn first_limit_violation(j: &HsrJoints) -> Option<(&'static str, Real)> {
    let q = j.whole_body();
    WHOLE_BODY_LIMITS
        .iter()
        .zip(q)
        .find(|((_, lo, hi, _), v)| !(v >= lo && v <= hi))
        .map(|((n, ..), v)| (*n, v))
}

/// The hand's position as a point, for convenience.
pub fn hand_position(j: &HsrJoints) -> Point {
    Point::from(hand_palm_pose(j).translation.vector)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(p: &Point, want: [Real; 3], tol: Real) -> bool {
        (p - Point::new(want[0], want[1], want[2])).norm() < tol
    }

    #[test]
    fn zero_configuration_matches_the_urdf() {
        let j = HsrJoints::default();
        let hand = hand_palm_pose(&j);
        assert!(close(&Point::from(hand.translation.vector), [0.158, 0.078, 0.8255], 1e-9));
        let r = hand.rotation.to_rotation_matrix().into_inner();
        assert!((r - nalgebra::Matrix3::from_diagonal(&Vector::new(-1.0, -1.0, 1.0))).norm() < 1e-12);
        let head = head_tilt_pose(&j);
        assert!(close(&Point::from(head.translation.vector), [0.020, 0.0, 0.752], 1e-12));
        let cam = head_camera_pose(&j, &origin(XTION_MOUNT.0, XTION_MOUNT.1));
        assert!(close(&Point::from(cam.translation.vector), [-0.0598, 0.022, 0.9672], 1e-4));
        // Optical convention: the camera's z axis looks along the base's +x.
        assert!((cam.rotation * Vector::z() - Vector::x()).norm() < 1e-12);
        assert!((cam.rotation * Vector::x() - (-Vector::y())).norm() < 1e-12);
    }

    #[test]
    fn check_point_from_the_facts() {
        let j = HsrJoints {
            arm_lift: 0.3,
            arm_flex: -0.5,
            wrist_flex: -1.0,
            head_pan: 0.3,
            head_tilt: -0.5,
            ..Default::default()
        };
        let hand = hand_palm_pose(&j);
        assert!(close(&Point::from(hand.translation.vector), [0.4518, 0.078, 0.9383], 1e-4), "{hand:?}");
        let z = hand.rotation * Vector::z();
        assert!((z - Vector::new(0.9975, 0.0, 0.0707)).norm() < 1e-4, "{z:?}");
        let cam = head_camera_pose(&j, &origin(XTION_MOUNT.0, XTION_MOUNT.1));
        assert!(close(&Point::from(cam.translation.vector), [0.0443, 0.0367, 1.1291], 1e-4), "{cam:?}");
    }

    #[test]
    fn arm_points_lie_on_the_chain() {
        let j = HsrJoints { arm_lift: 0.2, arm_flex: -1.0, wrist_flex: -0.5, ..Default::default() };
        let [s, w, p] = arm_points(&j);
        assert!(close(&s, [0.141, 0.078, 0.54], 1e-12));
        assert!(((w - s).norm() - (0.005f64.hypot(0.345))).abs() < 1e-12);
        assert!((p - Point::from(hand_palm_pose(&j).translation.vector)).norm() < 1e-12);
        assert!(((p - w).norm() - 0.012f64.hypot(0.1405)).abs() < 1e-12);
    }

    #[test]
    fn the_base_moves_everything_and_limits_are_checked() {
        let j = HsrJoints { odom_x: 1.0, odom_y: -0.5, odom_t: FRAC_PI_2, ..Default::default() };
        // Zero-config hand (0.158, 0.078) rotated by 90° then shifted.
        assert!(close(&hand_position(&j), [1.0 - 0.078, -0.5 + 0.158, 0.8255], 1e-12));
        assert_eq!(first_limit_violation(&j), None);
        let bad = HsrJoints { arm_flex: 0.1, ..Default::default() };
        assert_eq!(first_limit_violation(&bad), Some(("arm_flex_joint", 0.1)));
        let nan = HsrJoints { arm_lift: Real::NAN, ..Default::default() };
        assert_eq!(first_limit_violation(&nan).map(|v| v.0), Some("arm_lift_joint"));
    }
}
