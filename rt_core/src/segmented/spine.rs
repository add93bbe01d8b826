//! The spine tie: neighbouring bands agree on where the spine, deep under the skin, lies
//! sideways.
//!
//! Why: a back twists about a line inside the body (the spine), so each band of the skin turns
//! about that line and slides sideways by the turn times the line's depth. The turn is what the
//! depth image shows (one side of the band comes nearer); the slide along the smooth skin it
//! barely shows, so a band left to the data alone turns but does not slide, and a twist that
//! grows along the back leaves the bands near the hips beside the true path (measured: 1–3 cm
//! lateral at the lower back on pitch+yaw/higher). Tying the bands together *at the spine's
//! depth*, in the lateral direction only, costs a twist nothing (every band's turn about the
//! spine leaves the spine where it is) while it carries each band's slide along with its turn;
//! bending and bowing move the spine along itself and along the normal, which the tie leaves
//! free. The skin-level tie (`smoothness`, [`super::layout`]'s anchors) resists the shear a
//! twist is, and is off by default.
//!
//! Per band and iteration: at most two 1-D pseudo-pairs (one per neighbour), added to the
//! band's point-to-plane normal equations with the neighbours' transforms of the last
//! iteration (as the skin anchors are).

use super::bands::MAX_SEGMENTS;
use super::layout::Layout;
use crate::icp::plane::PlaneSums;
use crate::{Point, Real, Vector};
use nalgebra::Isometry3;

/// One band boundary's point on the spine (model frame) and the lateral direction there.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SpinePoint {
    /// The skin point on the spine line at the boundary, moved `depth` into the body along the
    /// mean normal.
    pub point: Point,
    /// Unit vector across the back: the spine axis × the mean normal.
    pub lateral: Vector,
}

/// The spine point of each boundary k | k + 1 (entry k; None past the last boundary or where
/// the two bands have no normals to average). P is in the camera frame of the model: the body
/// lies on the far side of the skin from the camera, whichever way `normals` are signed.
pub fn spine_points(
    p: &[Point],
    normals: &[Vector],
    layout: &Layout,
    depth_m: Real,
) -> [Option<SpinePoint>; MAX_SEGMENTS] {
    let mut sum = [Vector::zeros(); MAX_SEGMENTS];
    for (q, n) in p.iter().zip(normals) {
        sum[layout.bands.band_of(layout.axis.coordinate(q))] += n;
    }
    let (axis, bands) = (&layout.axis, &layout.bands);
    std::array::from_fn(|k| {
        if k + 1 >= bands.count {
            return None;
        }
        let n = (sum[k] + sum[k + 1]).try_normalize(1e-12)?;
        // Into the body: away from the camera at the origin.
        let inward = if n.dot(&axis.origin.coords) < 0.0 { -n } else { n };
        let lateral = axis.dir.cross(&inward).try_normalize(1e-6)?;
        // The skin on the spine line: of the points within half a band of the boundary, the one
        // least far sideways from the axis (the stroke path's line; the straight axis itself
        // leaves a bowed back's skin).
        let b = bands.centre(k) + 0.5 * bands.spacing;
        let side = |q: &Point| (q - axis.origin).dot(&lateral).abs();
        let skin = p
            .iter()
            .filter(|q| (axis.coordinate(q) - b).abs() <= 0.5 * bands.spacing)
            .min_by(|a, c| side(a).total_cmp(&side(c)))?;
        Some(SpinePoint { point: skin + depth_m * inward, lateral })
    })
}

/// Adds band k's ties to its neighbours: the spine point of each shared boundary, moved by the
/// band's own transform, held sideways to where the neighbour's transform puts it. Each tie
/// weighs the smaller of its two bands' `weights` (the tie weight times each band's pairs): a
/// tie is only as sure as its less observed end, so a band beside one the arm hides is not
/// pulled toward the hidden one's guess, while the hidden one is still held by its better seen
/// neighbours.
pub fn add_spine_ties(
    sums: &mut PlaneSums,
    k: usize,
    prev: &[Isometry3<Real>; MAX_SEGMENTS],
    spine: &[Option<SpinePoint>; MAX_SEGMENTS],
    count: usize,
    c: &Point,
    weights: &[Real; MAX_SEGMENTS],
) {
    let left = k.checked_sub(1).map(|b| (b, b));
    let right = (k + 1 < count).then_some((k, k + 1));
    for (boundary, other) in [left, right].into_iter().flatten() {
        if let Some(s) = spine[boundary] {
            let y = prev[k] * s.point;
            let weight = weights[k].min(weights[other]);
            sums.add(&y, &(prev[k].rotation * s.lateral), &(prev[other] * s.point), c, weight);
        }
    }
}
