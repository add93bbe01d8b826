//! The health of an alignment, returned with every result (small_gicp's `RegistrationResult`
//! style): whether to trust T is decided by the interlock from these numbers.

use crate::Real;
use nalgebra::{Isometry3, Matrix6, SymmetricEigen};

/// Result and health of one ICP run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IcpReport {
    /// Estimated T with q ≈ T p (P's frame into Q's).
    pub transform: Isometry3<Real>,
    /// The paper's Eq. (2): correspondences / points in Q (N_K / N_Q); the safety gate.
    pub fitness: Real,
    /// Open3D's normalisation: correspondences / points in P (N_K / N_P).
    pub fitness_open3d: Real,
    /// RMS distance of the correspondences at T (m).
    pub inlier_rmse: Real,
    /// Correspondences N_K at T.
    pub inliers: usize,
    /// Finite points of Q used (N_Q).
    pub q_points: usize,
    /// Non-finite points of Q dropped.
    pub non_finite: usize,
    /// Solves performed (≤ the iteration cap).
    pub iterations: usize,
    /// True when a convergence criterion stopped the loop (not the cap, not a failure).
    pub converged: bool,
    /// How far the last update moved the model (m): its centroid's displacement plus the
    /// rotation times P's RMS radius, a bound on the RMS motion of the model's points. At the
    /// iteration cap it tells a registration still creeping by a fraction of the sensor noise
    /// (a twisting back that no rigid T fits exactly) from one that does not settle.
    pub last_step_m: Real,
    /// The last update's rotation (rad).
    pub last_step_rad: Real,
    /// Smallest eigenvalue of the point-to-plane constraint matrix at T (dimensionless, per
    /// correspondence; rotations scaled by P's RMS radius): near 0 means a direction the
    /// geometry does not pin (a cylinder along its axis).
    pub min_eigenvalue: Real,
    /// Covariance of T (rotation about [`IcpReport::pivot`], then translation; Q's frame):
    /// [`super::covariance::pose_covariance`]; None when the pairs do not determine the pose.
    pub covariance: Option<Matrix6<Real>>,
    /// The model's centroid at T: the point the covariance's rotations are about.
    pub pivot: crate::Point,
    /// Time in correspondence search (ns, from the caller's clock).
    pub time_associate_ns: u64,
    /// Time in the solves (ns).
    pub time_solve_ns: u64,
}

/// Smallest eigenvalue of a symmetric 6×6 matrix (stack only).
pub fn min_eigenvalue(m: &Matrix6<Real>) -> Real {
    if !m.iter().all(|x| x.is_finite()) {
        return Real::NAN;
    }
    SymmetricEigen::new(*m).eigenvalues.iter().copied().fold(Real::INFINITY, Real::min)
}

/// Largest deviation of RᵀR from I (0 for an exact rotation).
pub fn orthonormality_error(t: &Isometry3<Real>) -> Real {
    let r = t.rotation.to_rotation_matrix().into_inner();
    let d = r.transpose() * r - nalgebra::Matrix3::identity();
    d.iter().fold(0.0, |a, x| a.max(x.abs()))
}
