//! A motion prior on the point-to-plane step: the pose between two frames moves little, so the
//! step minimises Σ w r² + σ_r² · eᵀ Σ_p⁻¹ e, where e is the pose's offset from the warm
//! start (the prediction) and Σ_p = diag(σ_θ² ×3, σ_τ² ×3) the plausible change in one frame
//! (a maximum-a-posteriori step, as an iterated Kalman update with the prediction as prior).
//!
//! Why: the point-to-plane normal matrix of a back is nearly singular along the slide of a
//! cylinder about its own axis (the spine), more so when the arm hides half of it. There
//! the data barely pin the pose, and the depth noise moves the estimate by degrees from one
//! frame to the next (measured at 2.5× the D435's noise with the arm over the back: 1–4° a
//! frame about the spine axis, 35–115 °/s read by the pose-jump gate on a back turning at
//! ≤ 1 °/s). The prior pins only such directions: where N points constrain the pose, their
//! information N·(lever or 1)² is orders above the prior's σ_r²/σ², and the prior shifts
//! the estimate by a share of σ_r²/(N·σ²) of the data's pull.
//!
//! The data term's residual variance σ_r² is the pass's own (its inlier RMSE²): the prior's
//! weight follows the sensor noise actually seen, with no noise figure to configure.

use super::plane::PlaneSums;
use crate::{Point, Real, Vector};
use nalgebra::{Isometry3, Vector6};

/// How fast the back plausibly moves beyond the warm start (1σ, per second); zero = no prior.
/// One frame's σ is this times the time since the frame before ([`MotionPrior::per_frame`]):
/// after a gap the pose may have moved further, and the prior lets it.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct MotionPrior {
    /// Turn rate (rad/s).
    pub rad_s: Real,
    /// Speed of the model's centroid (m/s).
    pub m_s: Real,
}

/// Shortest and longest frame interval the prior is scaled by (s): a frame closer than 1 ms
/// to the one before is a repeat, and after a second the prior is no help either way.
const DT_RANGE_S: (Real, Real) = (1e-3, 1.0);

impl MotionPrior {
    /// Whether the prior is on (both rates positive).
    pub fn enabled(&self) -> bool {
        self.rad_s > 0.0 && self.m_s > 0.0
    }

    /// One frame's σ (rad, m) after `dt_s` seconds.
    pub fn per_frame(&self, dt_s: Real) -> (Real, Real) {
        let dt = if dt_s.is_finite() { dt_s.clamp(DT_RANGE_S.0, DT_RANGE_S.1) } else { DT_RANGE_S.1 };
        (self.rad_s * dt, self.m_s * dt)
    }
}

/// The offset e of `t` from `init` in the step's parametrisation about `c`: t = Inc(e)·init
/// with Inc(ω, τ): y ↦ R_ω (y − c) + c + τ (see `plane.rs`), so ω is the rotation vector of
/// t·init⁻¹ and τ = (t·init⁻¹)(c) − c.
pub fn offset(t: &Isometry3<Real>, init: &Isometry3<Real>, c: &Point) -> Vector6<Real> {
    let d = t * init.inverse();
    let w: Vector = d.rotation.scaled_axis();
    let tau = d * c - c;
    Vector6::new(w.x, w.y, w.z, tau.x, tau.y, tau.z)
}

/// Adds σ_r² · eᵀ Σ_p⁻¹ e to the normal equations, Σ_p = diag(σ_θ² ×3, σ_τ² ×3): H += Λ,
/// g += Λ e (Λ = σ_r² Σ_p⁻¹, diagonal). The step then solves (H + Λ) δ = −(g + Λ e), the
/// Gauss-Newton step of the sum.
pub fn add_prior(sums: &mut PlaneSums, sigma: (Real, Real), sigma_r2: Real, e: &Vector6<Real>) {
    let (lr, lt) = (sigma_r2 / (sigma.0 * sigma.0), sigma_r2 / (sigma.1 * sigma.1));
    for k in 0..6 {
        let l = if k < 3 { lr } else { lt };
        sums.h[(k, k)] += l;
        sums.g[k] += l * e[k];
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Translation3, UnitQuaternion};

    #[test]
    fn the_offset_of_the_prediction_itself_is_zero_and_a_small_move_reads_as_itself() {
        let init = Isometry3::from_parts(
            Translation3::new(0.1, -0.2, 1.0),
            UnitQuaternion::from_euler_angles(0.1, 0.2, -0.3),
        );
        let c = Point::new(0.05, 0.0, 1.1);
        assert!(offset(&init, &init, &c).norm() < 1e-12);
        let inc = Isometry3::from_parts(
            Translation3::new(0.002, 0.0, -0.001),
            UnitQuaternion::from_scaled_axis(Vector::new(0.0, 0.01, 0.0)),
        );
        // A move that turns about c by 0.01 rad and shifts c by (2, 0, −1) mm.
        let about_c = Isometry3::translation(c.x, c.y, c.z) * inc * Isometry3::translation(-c.x, -c.y, -c.z);
        let e = offset(&(about_c * init), &init, &c);
        let want = Vector6::new(0.0, 0.01, 0.0, 0.002, 0.0, -0.001);
        assert!((e - want).norm() < 1e-12, "{e:?}");
    }

    #[test]
    fn with_no_data_the_step_returns_to_the_prediction_and_strong_data_outweighs_it() {
        let prior = MotionPrior { rad_s: 0.09, m_s: 0.06 }.per_frame(1.0 / 30.0);
        let e = Vector6::new(0.01, -0.02, 0.0, 0.004, 0.0, -0.003);
        // No data: the step is −e, back onto the prediction.
        let mut s = PlaneSums::default();
        add_prior(&mut s, prior, 1e-5, &e);
        let d = -s.symmetric().cholesky().unwrap().solve(&s.g);
        assert!((d + e).norm() < 1e-12, "{d:?}");
        // Data pulling the translation x by +1 cm with 1000 pairs of unit normal x: the prior
        // (σ_r² / σ² = 2.5 pairs' worth) holds it back by 2.5 / 1002.5 of the pull.
        let mut s = PlaneSums::default();
        for k in 0..6 {
            s.h[(k, k)] = 1000.0;
        }
        s.g[3] = -1000.0 * 0.01;
        add_prior(&mut s, prior, 1e-5, &Vector6::zeros());
        let d = -s.symmetric().cholesky().unwrap().solve(&s.g);
        assert!((d[3] - 0.01 * 1000.0 / 1002.5).abs() < 1e-12, "{d:?}");
    }
}

#[cfg(test)]
mod scale_tests {
    use super::*;

    #[test]
    fn a_frame_s_sigma_grows_with_the_gap_before_it_within_bounds() {
        let p = MotionPrior { rad_s: 0.03, m_s: 0.02 };
        let (r, m) = p.per_frame(1.0 / 30.0);
        assert!((r - 0.001).abs() < 1e-15 && (m - 0.02 / 30.0).abs() < 1e-15);
        assert_eq!(p.per_frame(0.0), p.per_frame(1e-3), "a repeat counts as 1 ms");
        assert_eq!(p.per_frame(5.0), p.per_frame(1.0), "capped at 1 s");
        assert_eq!(p.per_frame(Real::NAN), p.per_frame(1.0), "no interval known: the loosest");
        assert!(!MotionPrior::default().enabled() && p.enabled());
    }
}
