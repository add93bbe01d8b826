//! How uncertain T is: the covariance of the point-to-plane least-squares estimate,
//! Σ = σ_r² (Σ J Jᵀ)⁻¹, J = [(y − c) × n; n] (the Gauss–Newton information of the residuals
//! n·(T p − q) at the solution, σ_r² their variance).
//!
//! Why: how far T may move between two frames on a still back is a property of the data, not
//! a constant. A back is nearly a cylinder, its normal matrix nearly singular about the spine;
//! with the robot's arm hiding half of it and a noisy sensor, the estimate about that axis
//! moves by degrees from frame to frame (2.5× the D435's noise: 1–4°, read as 35–115 °/s by a
//! 90 °/s gate on a back turning at ≤ 1 °/s). Σ says so: its rotational block about that axis
//! is large exactly then, and tiny about every well-pinned direction, so the pose-jump gate can
//! allow the noise it predicts without loosening where the data pin the pose.
//!
//! σ_r is the pass's own inlier RMSE (sensor noise plus what a rigid T leaves of the back's
//! bending): no noise figure to configure. The perturbation is the ICP's own: a rotation ω
//! about the model's centroid c at T and a translation τ, both in Q's frame
//! (y ↦ y + ω × (y − c) + τ). Rotations are scaled by the model's RMS radius L before the
//! inversion (the same conditioning as the constraint eigenvalue) and unscaled after.

use crate::Real;
use nalgebra::Matrix6;

/// Σ from `h` = Σ J̃ J̃ᵀ over the pairs (J̃: rotation rows divided by `lever_m`, the model's RMS
/// radius) and the residual RMS `rmse_m`; None when `h` is not positive definite (fewer than
/// six independent constraints: the pose is not determined at all) or a number is not finite.
pub fn pose_covariance(h: &Matrix6<Real>, rmse_m: Real, lever_m: Real) -> Option<Matrix6<Real>> {
    if !(rmse_m.is_finite() && lever_m.is_finite() && lever_m > 0.0) {
        return None;
    }
    let inv = h.cholesky()?.inverse();
    // H = S⁻¹ h S⁻¹ with S = diag(1/L ×3, 1 ×3), so H⁻¹ = S h⁻¹ S.
    let s = |i: usize| if i < 3 { 1.0 / lever_m } else { 1.0 };
    let cov = Matrix6::from_fn(|i, j| rmse_m * rmse_m * s(i) * inv[(i, j)] * s(j));
    cov.iter().all(|v| v.is_finite()).then_some(cov)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::icp::plane::jacobian;
    use crate::{Point, Vector};

    /// The information of `pairs` (point, normal) about centroid `c`, rotations scaled by `l`.
    fn info(pairs: &[(Point, Vector)], c: &Point, l: Real) -> Matrix6<Real> {
        let mut h = Matrix6::zeros();
        for (y, n) in pairs {
            let mut j = jacobian(y, c, n);
            for k in 0..3 {
                j[k] /= l;
            }
            h += j * j.transpose();
        }
        h
    }

    #[test]
    fn a_cylinder_is_uncertain_about_its_axis_only() {
        // A half-cylinder of radius 0.15 m about y, 0.4 m long, seen from -z, bowed 0.5 y² along
        // its length (a back's lordosis) so that every direction is pinned at least a little.
        let mut pairs = Vec::new();
        for i in 0..40 {
            for k in 0..=20 {
                let a = std::f64::consts::PI * (k as Real / 20.0 - 0.5);
                let y = -0.2 + 0.01 * i as Real;
                let n = Vector::new(a.sin(), y * a.cos(), -a.cos()).normalize();
                pairs.push((Point::new(0.15 * a.sin(), y, 1.0 - 0.15 * a.cos() + 0.5 * y * y), n));
            }
        }
        let c = Point::new(0.0, 0.0, 1.0);
        let cov = pose_covariance(&info(&pairs, &c, 0.2), 0.004, 0.2).unwrap();
        let sd = |i: usize| cov[(i, i)].sqrt();
        // About the axis (y) only the bow pins it, along it (ty, with the pitch about x that
        // slides along the bow) only the bow's curvature: well above the rotation about the
        // view axis and two orders above the translations across it (measured 0.032 rad,
        // 0.059 m against 0.0018 rad, 0.2–0.3 mm).
        assert!(sd(1) > 10.0 * sd(2) && sd(0) > 10.0 * sd(2), "{cov}");
        assert!(sd(4) > 100.0 * sd(3) && sd(4) > 100.0 * sd(5), "{cov}");
        // The well-pinned ones scale as σ_r / √N: 4 mm over 840 points, a few 0.1 mm.
        assert!(sd(5) < 3e-4 && sd(5) > 1e-5, "{}", sd(5));
        // Twice the residual, twice the deviation.
        let cov2 = pose_covariance(&info(&pairs, &c, 0.2), 0.008, 0.2).unwrap();
        assert!((cov2[(0, 0)].sqrt() / sd(0) - 2.0).abs() < 1e-9);
    }

    #[test]
    fn an_undetermined_pose_or_bad_numbers_give_none() {
        // One plane: rotation about its normal and the in-plane translations are free.
        let pairs: Vec<(Point, Vector)> = (0..100)
            .map(|i| {
                (
                    Point::new((i % 10) as Real * 0.01, (i / 10) as Real * 0.01, 1.0),
                    Vector::new(0.0, 0.0, -1.0),
                )
            })
            .collect();
        let c = Point::new(0.05, 0.05, 1.0);
        assert!(pose_covariance(&info(&pairs, &c, 0.1), 0.004, 0.1).is_none());
        assert!(pose_covariance(&Matrix6::identity(), Real::NAN, 0.1).is_none());
        assert!(pose_covariance(&Matrix6::identity(), 0.004, 0.0).is_none());
        assert!(pose_covariance(&Matrix6::identity(), 0.004, 0.1).is_some());
    }
}
