//! The refinement's configuration (validated, naming each key) and its per-frame report.

use super::MAX_SEGMENTS;
use crate::Real;
use crate::error::{Error, check_range};
use crate::icp::{Kernel, Objective};

/// Refinement parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SegmentedConfig {
    /// Off: `step` returns the global T in every band (the daemon decides).
    pub enabled: bool,
    /// K, bands along the spine (2..=8).
    pub segments: usize,
    /// Association + solve iterations per frame (1..=10).
    pub iterations: usize,
    /// Weight of one band boundary's pseudo-pairs relative to an average band's data (0..=100).
    pub smoothness: Real,
    /// A band with fewer pairs takes the blend of its neighbours.
    pub min_points: usize,
    /// Correspondence threshold τ (m) of the refinement's own index.
    pub threshold_m: Real,
    /// Largest Q (the worst-case bound).
    pub max_points: usize,
    /// Each band's fit: point to point (closed form) or point to plane with P's normals (one
    /// Gauss-Newton step per iteration). Point to point barely slides a band along the smooth
    /// back in a few iterations, so it cannot follow a twist's lateral shear.
    pub objective: Objective,
    /// Robust kernel on the point-to-plane residuals (as the global ICP's).
    pub kernel: Kernel,
    /// Share of the way each band's bend (relative to the global T) moves toward this frame's
    /// fit (0.01..=1; 1 = no smoothing). A twist builds up over seconds, while frame to frame
    /// the fit of a band (a sixth of the back, part of it hidden) jitters by tenths of a degree
    /// about its weakly observed axes.
    pub bend_smoothing: Real,
    /// Weight of one outline pair (the back's edge in Q with the model's edge, point to point;
    /// [`crate::boundary`]) relative to one surface pair (0..=100; 0 = no outline term). The
    /// surface alone barely shows a band's turn about its normal or slide along itself.
    pub outline_weight: Real,
    /// Correspondence threshold of the outline pairs (m).
    pub outline_threshold_m: Real,
    /// Cap on the outline points of a frame (the worst-case bound of the outline term).
    pub outline_max_points: usize,
    /// Weight of each spine tie ([`super::spine`]: neighbouring bands agree sideways on where
    /// the spine lies) per pair of the band (0..=10; 0 = off; point to plane only). A band's
    /// turn about the spine shows in depth, its slide along the skin barely: tied at the spine,
    /// the slide goes with the turn.
    pub spine_tie: Real,
    /// Depth of the spine under the skin (m, 0.01..=0.3).
    pub spine_depth_m: Real,
    /// Share of the way each reported bend moves toward the straight-line fit of its own and
    /// its neighbours' bends along the spine ([`super::spatial`]; 0..=1, 0 = off): the path and
    /// the marker move with the difference between neighbours, where the bands' noise counts.
    pub spatial_smoothing: Real,
    /// Weight of one photometric residual (brightness, full scale 1) relative to one surface
    /// pair (m) in the bands' fit ([`super::photometric`]; 0..=10, 0 = off; point to plane
    /// only, and only once the model frame's colour was given). The colour image pins the
    /// skin's slide along itself that depth barely sees.
    pub photo_weight: Real,
    /// Least brightness gradient (full scale per pixel) of a model point used by that term.
    pub photo_min_gradient: Real,
    /// Most model points that term uses (its worst-case bound).
    pub photo_max_points: usize,
}

impl Default for SegmentedConfig {
    fn default() -> Self {
        Self {
            enabled: true,
            segments: 4,
            iterations: 3,
            smoothness: 0.1,
            min_points: 30,
            threshold_m: 0.025,
            max_points: 6_000,
            objective: Objective::PointToPoint,
            kernel: Kernel::None,
            bend_smoothing: 1.0,
            outline_weight: 0.0,
            outline_threshold_m: 0.03,
            outline_max_points: 3_000,
            spine_tie: 0.0,
            spine_depth_m: 0.10,
            spatial_smoothing: 0.0,
            photo_weight: 0.0,
            photo_min_gradient: 0.01,
            photo_max_points: 1_500,
        }
    }
}

impl SegmentedConfig {
    /// Checks every value, naming the key.
    pub fn validate(&self) -> Result<(), Error> {
        check_range("segmented.segments", self.segments as f64, 2.0, MAX_SEGMENTS as f64, "2..=8")?;
        check_range("segmented.iterations", self.iterations as f64, 1.0, 10.0, "1..=10")?;
        check_range("segmented.smoothness", self.smoothness, 0.0, 100.0, "0..=100")?;
        check_range("segmented.min_points", self.min_points as f64, 3.0, 1e6, "3..=1000000")?;
        check_range("segmented.threshold_m", self.threshold_m, 1e-3, 0.2, "1e-3..=0.2 m")?;
        check_range("segmented.bend_smoothing", self.bend_smoothing, 0.01, 1.0, "0.01..=1")?;
        check_range("segmented.outline_weight", self.outline_weight, 0.0, 100.0, "0..=100")?;
        check_range("segmented.outline_threshold_m", self.outline_threshold_m, 1e-3, 0.2, "1e-3..=0.2 m")?;
        check_range("segmented.outline_max_points", self.outline_max_points as f64, 1.0, 1e6, "1..=1000000")?;
        check_range("segmented.spine_tie", self.spine_tie, 0.0, 10.0, "0..=10")?;
        check_range("segmented.spine_depth_m", self.spine_depth_m, 0.01, 0.3, "0.01..=0.3 m")?;
        check_range("segmented.spatial_smoothing", self.spatial_smoothing, 0.0, 1.0, "0..=1")?;
        check_range("segmented.photo_weight", self.photo_weight, 0.0, 10.0, "0..=10")?;
        check_range("segmented.photo_min_gradient", self.photo_min_gradient, 0.0, 1.0, "0..=1")?;
        check_range("segmented.photo_max_points", self.photo_max_points as f64, 1.0, 1e5, "1..=100000")?;
        check_range("segmented.photo_weight", self.photo_weight, 0.0, 10.0, "0..=10")?;
        check_range("segmented.photo_min_gradient", self.photo_min_gradient, 0.0, 1.0, "0..=1")?;
        check_range("segmented.photo_max_points", self.photo_max_points as f64, 1.0, 1e5, "1..=100000")?;
        check_range("segmented.max_points", self.max_points as f64, 1.0, 1e7, "1..=10000000")
    }
}

/// Result health of one refinement.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SegmentedReport {
    /// Iterations performed (≤ `iterations`; fewer when every band stopped moving).
    pub iterations: usize,
    /// Pairs of the last association per band (model point in the band's extent); entries ≥ K are 0.
    pub pairs_per_band: [usize; MAX_SEGMENTS],
    /// RMS pair distance per band at the last association (m; 0 without pairs).
    pub rmse_per_band_m: [Real; MAX_SEGMENTS],
    /// Bands that took their neighbours' blend in the last iteration (too few pairs).
    pub sparse_bands: usize,
    /// Largest rotation of a band relative to the global T (degrees).
    pub max_deviation_deg: Real,
    /// Largest displacement of a band centroid between its band transform and the global T (m).
    pub max_deviation_m: Real,
    /// Pairs / finite points of Q at the last association.
    pub fitness: Real,
    /// Finite points of Q used.
    pub q_points: usize,
    /// Non-finite points of Q skipped.
    pub non_finite: usize,
    /// The photometric term at the last pass (zero when off or without colour).
    pub photo: super::photometric::PhotoReport,
}
