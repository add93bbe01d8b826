//! The tracker's per-frame result, as the control thread sees it.
//!
//! A small `Copy` record so that it crosses the tracker → control SPSC queue by value: the
//! tracker fills it from its ICP report, the daemon hands the newest one to the interlock and the
//! trajectory update.

use crate::segmented::SegmentedPose;
use crate::{Point, Real};
use nalgebra::{Isometry3, Matrix6};

/// One tracking result: the pose change T of the back (P → Q) and how far it can be trusted.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrackSample {
    /// Frame sequence number from the camera; distinct samples have distinct numbers.
    pub seq: u64,
    /// When the frame was captured (monotonic ns): the age and speed checks are measured on it.
    pub t_capture_ns: u64,
    /// T: maps the model cloud P (and the base stroke path) onto the current cloud Q.
    pub transform: Isometry3<Real>,
    /// Eq. (2) of the paper: N_K / N_Q, correspondences over points in the *current* cloud.
    pub fitness: Real,
    /// The visibility-aware fitness ([`crate::visibility`]): matched over expected-visible
    /// model points (with its floor). The tracker sets it to `fitness` when it has no such score
    /// (a cloud given directly, or the score switched off), so it is always a number.
    pub fitness_visible: Real,
    /// RMSE of the inlier correspondences (m).
    pub rmse_m: Real,
    /// ICP stopped on its convergence criteria, not on the iteration cap.
    pub converged: bool,
    /// How far ICP's last update moved the model (m, [`crate::icp::IcpReport::last_step_m`]):
    /// a frame stopped at the cap by a sub-noise creep is not a registration that fails to settle.
    pub last_step_m: Real,
    /// The tracker found every number it computed finite (it may still be wrong: checked again).
    pub finite: bool,
    /// Share of the frame's masked points that landed on the model's support which lie in
    /// front of the model's back by more than the support's depth margin (0..=1; the
    /// tracker's [`crate::tracker::TrackReport::coverage`]): something covers the back there.
    /// 0 when the support test is off or has no model frame.
    pub front_share: Real,
    /// Share of the frame's back pixels (labelled as the back, inside the ROI, not
    /// self-filtered) the camera returned no depth for (0..=1,
    /// [`crate::depth_loss::no_depth_share`]); 0 for a frame without labels.
    pub no_depth_share: Real,
    /// The back's local transforms along the spine (piecewise-rigid refinement, P's frame →
    /// Q's), when the tracker computes them: the stroke path moves with these, `transform`
    /// stays the whole back's motion the interlock judges.
    pub local: Option<SegmentedPose>,
    /// Covariance of `transform` (ICP's point-to-plane estimate,
    /// [`crate::icp::covariance::pose_covariance`]): rotation ω (rad) about [`Self::pivot`] and
    /// translation τ (m), both in the sample's frame, y ↦ y + ω × (y − pivot) + τ. None when the
    /// tracker has none: the pose-jump gate then allows no noise at all.
    pub covariance: Option<Matrix6<Real>>,
    /// The point the covariance's rotations are about (the model's centroid at T).
    pub pivot: Point,
}

impl TrackSample {
    /// A sample with the identity pose and perfect scores, for tests and simulations.
    pub fn identity(seq: u64, t_capture_ns: u64) -> Self {
        Self {
            seq,
            t_capture_ns,
            transform: Isometry3::identity(),
            fitness: 1.0,
            fitness_visible: 1.0,
            rmse_m: 0.0,
            converged: true,
            last_step_m: 0.0,
            finite: true,
            front_share: 0.0,
            no_depth_share: 0.0,
            local: None,
            covariance: None,
            pivot: Point::origin(),
        }
    }
}
