//! How far two noisy pose estimates of a still back lie apart: the noise term of the pose-jump
//! gate (`checks::pose_jump`).
//!
//! Each sample carries the covariance Σ of its T ([`crate::icp::covariance`]): a rotation ω
//! about its pivot c and a translation τ, y ↦ y + ω × (y − c) + τ. The two estimates' errors are
//! independent (two frames' sensor noise), so their difference has Σ_a + Σ_b:
//! * the rotation angle, about the rotation's own axis u: σ² = uᵀ (Σ_a,ωω + Σ_b,ωω) u;
//! * the reference point p, at y = T p: δy = A ξ with A = [−[y − c]×, I], so along the
//!   displacement's direction m̂: σ² = m̂ᵀ (A_a Σ_a A_aᵀ + A_b Σ_b A_bᵀ) m̂.
//!
//! A sample without a covariance contributes nothing (its pose taken as exact: the gate stays
//! as strict as without this term).

use crate::track_sample::TrackSample;
use crate::{Point, Real, Vector};
use nalgebra::{Matrix3, Matrix3x6};

/// (σ of the displacement `moved` of `reference` along itself (m), σ of the rotation about
/// `axis` (rad)) between samples `a` and `b`; 0 for what cannot be computed.
pub fn sigmas(
    a: &TrackSample,
    b: &TrackSample,
    reference: &Point,
    moved: &Vector,
    axis: &Vector,
) -> (Real, Real) {
    let dir = moved.try_normalize(1e-12).unwrap_or_else(Vector::z);
    let u = axis.try_normalize(1e-12).unwrap_or_else(Vector::z);
    let (mut var_m, mut var_r) = (0.0, 0.0);
    for s in [a, b] {
        let Some(cov) = s.covariance else { continue };
        let y = s.transform * reference;
        let jac = point_jacobian(&(y - s.pivot));
        let cov_y = jac * cov * jac.transpose();
        var_m += (dir.transpose() * cov_y * dir)[0];
        var_r += (u.transpose() * cov.fixed_view::<3, 3>(0, 0) * u)[0];
    }
    (finite_sqrt(var_m), finite_sqrt(var_r))
}

/// A = [−[r]×, I]: how a point at r from the pivot moves under (ω, τ) (ω × r = −[r]× ω).
fn point_jacobian(r: &Vector) -> Matrix3x6<Real> {
    let mut a = Matrix3x6::zeros();
    a.fixed_view_mut::<3, 3>(0, 0).copy_from(&(-r.cross_matrix()));
    a.fixed_view_mut::<3, 3>(0, 3).copy_from(&Matrix3::identity());
    a
}

/// √v for a finite v ≥ 0, else 0 (a broken covariance allows no noise).
fn finite_sqrt(v: Real) -> Real {
    if v.is_finite() && v > 0.0 { v.sqrt() } else { 0.0 }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Matrix6;

    fn with_cov(diag: [Real; 6], pivot: Point) -> TrackSample {
        TrackSample {
            covariance: Some(Matrix6::from_diagonal(&nalgebra::Vector6::from(diag))),
            pivot,
            ..TrackSample::identity(1, 0)
        }
    }

    #[test]
    fn the_noise_adds_over_the_two_samples_and_follows_the_lever() {
        // 1° σ about y only, at the pivot 0.2 m from the reference point along x.
        let r = 1f64.to_radians();
        let a = with_cov([0.0, r * r, 0.0, 0.0, 0.0, 0.0], Point::new(-0.2, 0.0, 0.0));
        let (m, t) = sigmas(&a, &a, &Point::origin(), &Vector::z(), &Vector::y());
        // The angle: √2 · 1°; the point, along z (the lever 0.2 m turned about y): √2 · 0.2 m · r.
        assert!((t - 2f64.sqrt() * r).abs() < 1e-12, "{t}");
        assert!((m - 2f64.sqrt() * 0.2 * r).abs() < 1e-12, "{m}");
        // Along y (the axis) the point does not move, and about x the angle has no noise.
        assert!(sigmas(&a, &a, &Point::origin(), &Vector::y(), &Vector::x()) == (0.0, 0.0));
        // Translation noise moves every point alike.
        let b = with_cov([0.0, 0.0, 0.0, 1e-6, 0.0, 0.0], Point::origin());
        let (m, _) =
            sigmas(&b, &TrackSample::identity(2, 1), &Point::new(3.0, 1.0, 0.0), &Vector::x(), &Vector::z());
        assert!((m - 1e-3).abs() < 1e-12);
    }

    #[test]
    fn no_or_broken_covariances_allow_no_noise() {
        let plain = TrackSample::identity(1, 0);
        assert_eq!(sigmas(&plain, &plain, &Point::origin(), &Vector::x(), &Vector::y()), (0.0, 0.0));
        let nan = with_cov([Real::NAN; 6], Point::origin());
        assert_eq!(sigmas(&nan, &nan, &Point::origin(), &Vector::x(), &Vector::y()), (0.0, 0.0));
        let neg = with_cov([-1.0; 6], Point::origin());
        assert_eq!(sigmas(&neg, &neg, &Point::origin(), &Vector::x(), &Vector::y()), (0.0, 0.0));
    }
}
