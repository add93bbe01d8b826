//! The tracker's pose change in the world frame.
//!
//! The tracker aligns the model cloud P (camera frame when the model was captured, `cam0`) to
//! the current cloud Q (camera frame at capture, `cam`): T_cam←cam0. The robot's head moves
//! with the torso and the base, so the back's own motion in `odom` is
//! T_w = world←cam(t_capture) · T · (world←cam0)⁻¹. The interlock judges T_w (a torso lift is
//! not the person moving) and the stroke path, stored in `odom` at model time, moves by it.
//!
//! T's covariance follows: a perturbation of T in the camera frame (a rotation ω about the
//! pivot c, a translation τ) is, conjugated by world←cam, the rotation R ω about world←cam · c
//! and the translation R τ, R the camera's rotation: Σ_w = diag(R, R) Σ diag(R, R)ᵀ.

use nalgebra::{Isometry3, Matrix6};
use rt_core::Real;
use rt_core::track_sample::TrackSample;

/// `s` with its transform (and its covariance) expressed in the world frame (module doc).
pub fn to_world(
    s: &TrackSample,
    world_from_cam: &Isometry3<Real>,
    world_from_cam0: &Isometry3<Real>,
) -> TrackSample {
    let r = world_from_cam.rotation.to_rotation_matrix();
    let mut rr = Matrix6::<Real>::zeros();
    rr.fixed_view_mut::<3, 3>(0, 0).copy_from(r.matrix());
    rr.fixed_view_mut::<3, 3>(3, 3).copy_from(r.matrix());
    TrackSample {
        transform: world_from_cam * s.transform * world_from_cam0.inverse(),
        covariance: s.covariance.map(|c| rr * c * rr.transpose()),
        pivot: world_from_cam * s.pivot,
        ..*s
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Point3, Translation3, UnitQuaternion, Vector3};

    #[test]
    fn a_moving_camera_watching_a_still_back_gives_the_identity() {
        let cam0 = Isometry3::from_parts(
            Translation3::new(0.0, 0.0, 1.0),
            UnitQuaternion::from_euler_angles(-1.9, 0.0, -1.57),
        );
        // The torso rose 5 cm: the back, still in the world, appears 5 cm lower to the camera.
        let cam = Translation3::new(0.0, 0.0, 0.05) * cam0;
        let p_world = Point3::new(0.9, 0.0, 0.8);
        let t_cam = cam.inverse() * cam0; // what ICP finds: P (cam0 coordinates) → Q (cam coordinates)
        let s = TrackSample { transform: t_cam, ..TrackSample::identity(1, 0) };
        let w = to_world(&s, &cam, &cam0);
        assert!((w.transform * p_world - p_world).norm() < 1e-12);
        // A back that moved 1 cm in the world while the camera stood still.
        let moved = Translation3::new(0.01, 0.0, 0.0);
        let s = TrackSample { transform: cam0.inverse() * moved * cam0, ..s };
        let w = to_world(&s, &cam0, &cam0);
        assert!((w.transform * p_world - (p_world + Vector3::new(0.01, 0.0, 0.0))).norm() < 1e-12);
    }
}
