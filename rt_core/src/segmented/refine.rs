//! One refinement iteration: association under the current band transforms, hat-weighted pair
//! sums per band, the smoothness pseudo-pairs at the band boundaries, and each band's
//! closed-form solve; bands with too few pairs take the blend of their nearest solved neighbours.

use super::bands::MAX_SEGMENTS;
use super::blend::blend;
use super::layout::{ANCHORS, Layout};
use crate::icp::umeyama::{PairSums, rigid_from_sums};
use crate::nn_index::ModelIndex;
use crate::{Point, Real, Vector};
use nalgebra::{Isometry3, Matrix3};

/// What one association pass found, per band.
#[derive(Debug, Clone, Copy)]
pub struct Pass {
    /// Hat-weighted pair sums of each band (its data term).
    pub sums: [PairSums; MAX_SEGMENTS],
    /// Pairs whose model point lies in each band's extent (nearest centre).
    pub pairs: [usize; MAX_SEGMENTS],
    /// Σ squared pair distance of those pairs (m², measured in P's frame).
    pub sse: [Real; MAX_SEGMENTS],
    /// Finite points of Q.
    pub finite: usize,
}

/// Rotation matrix and translation of T⁻¹: a matrix product per point costs half a quaternion
/// rotation.
fn inverse_parts(t: &Isometry3<Real>) -> (Matrix3<Real>, Vector) {
    let inv = t.inverse();
    (inv.rotation.to_rotation_matrix().into_inner(), inv.translation.vector)
}

/// Correspondences of the piecewise-rigid model (Eq. (1)'s nearest-within-τ pairs, per band):
/// each finite q is placed in P's frame at x = (1 − f) T_k⁻¹q + f T_{k+1}⁻¹q, with (k, f) the hat
/// weights at the axis coordinate of global⁻¹q (bounded: no per-point state, no search over
/// bands), and paired with the nearest model point p within τ of x. The pair enters band j's
/// sums with p's own hat weight w_j(p). One index query per q.
pub fn associate(
    index: &ModelIndex,
    layout: &Layout,
    global: &Isometry3<Real>,
    t: &[Isometry3<Real>; MAX_SEGMENTS],
    q: &[Point],
    tau2: Real,
) -> Pass {
    let (axis, bands) = (&layout.axis, &layout.bands);
    let mut pass = Pass {
        sums: std::array::from_fn(|k| {
            let c = layout.centroids[k];
            PairSums::new(c.coords, (t[k] * c).coords)
        }),
        pairs: [0; MAX_SEGMENTS],
        sse: [0.0; MAX_SEGMENTS],
        finite: 0,
    };
    // s(global⁻¹q) = d·(R⁻¹q + t⁻¹ − o) = g·q + g0: one dot product per point.
    let (rg, tg) = inverse_parts(global);
    let g = rg.transpose() * axis.dir;
    let g0 = axis.dir.dot(&(tg - axis.origin.coords));
    let inv: [(Matrix3<Real>, Vector); MAX_SEGMENTS] = std::array::from_fn(|k| inverse_parts(&t[k]));
    for qi in q {
        if !crate::cloud::is_finite(qi) {
            continue;
        }
        pass.finite += 1;
        let (k, f) = bands.hat(g.dot(&qi.coords) + g0);
        let (ra, ta) = &inv[k];
        let (rb, tb) = &inv[k + 1];
        let x = Point::from((1.0 - f) * (ra * qi.coords + ta) + f * (rb * qi.coords + tb));
        let Some((_, p)) = index.nearest_with_point(&x) else { continue };
        let d2 = (p - x).norm_squared();
        if d2 > tau2 {
            continue;
        }
        let s = axis.coordinate(&p);
        let (j, g) = bands.hat(s);
        if g < 1.0 {
            pass.sums[j].add(&p, qi, 1.0 - g);
        }
        if g > 0.0 {
            pass.sums[j + 1].add(&p, qi, g);
        }
        let b = bands.band_of(s);
        pass.pairs[b] += 1;
        pass.sse[b] += d2;
    }
    pass
}

/// Adds the smoothness pseudo-pairs (a, T_nb a) of one boundary's anchors, weight `w` each.
fn add_anchors(sums: &mut PairSums, anchors: &[Point; ANCHORS], neighbour: &Isometry3<Real>, w: Real) {
    for a in anchors {
        sums.add(a, &(neighbour * a), w);
    }
}

/// Solves every band into `out`: T_k minimises
///   Σ_pairs w_k(p) ‖q − T p‖² + λ Σ_{nb = k±1} Σ_{a ∈ anchors(k, nb)} ‖T_nb a − T a‖²
/// in closed form (Umeyama, [`rigid_from_sums`]), with the neighbours at their previous values
/// (`prev`, Jacobi style) and λ = smoothness × (pairs / K) / ANCHORS: one boundary weighs
/// `smoothness` times an average band's data. A band with fewer than `min_points` pairs (or a
/// degenerate solve) is not solved: it takes the blend of its nearest solved neighbours at its
/// centre, or the one solved neighbour's transform, or keeps `prev` when none was solved.
/// Returns the number of bands so filled.
pub fn solve(
    layout: &Layout,
    pass: &Pass,
    prev: &[Isometry3<Real>; MAX_SEGMENTS],
    smoothness: Real,
    min_points: usize,
    out: &mut [Isometry3<Real>; MAX_SEGMENTS],
) -> usize {
    let n = layout.bands.count;
    let total: usize = pass.pairs[..n].iter().sum();
    let lambda = smoothness * (total as Real / n as Real) / ANCHORS as Real;
    let mut solved = [false; MAX_SEGMENTS];
    for k in 0..n {
        out[k] = prev[k];
        if pass.pairs[k] < min_points {
            continue;
        }
        let mut s = pass.sums[k];
        if lambda > 0.0 {
            if k > 0 {
                add_anchors(&mut s, &layout.anchors[k - 1], &prev[k - 1], lambda);
            }
            if k + 1 < n {
                add_anchors(&mut s, &layout.anchors[k], &prev[k + 1], lambda);
            }
        }
        if let Some(t) = rigid_from_sums(&s) {
            out[k] = t;
            solved[k] = true;
        }
    }
    let mut filled = 0;
    for k in (0..n).filter(|&k| !solved[k]) {
        filled += 1;
        let left = (0..k).rev().find(|&i| solved[i]);
        let right = (k + 1..n).find(|&i| solved[i]);
        let c = |i: usize| layout.bands.centre(i);
        out[k] = match (left, right) {
            (Some(l), Some(r)) => {
                let f = (c(k) - c(l)) / (c(r) - c(l));
                blend(&out[l], &out[r], f, &layout.axis.point_at(c(k)))
            }
            (Some(i), None) | (None, Some(i)) => out[i],
            (None, None) => prev[k],
        };
    }
    filled
}
