//! A query's answer known without its cell: a hint (the model point the same q paired with in
//! the previous pass) that is *certainly* what the search would find.
//!
//! Between ICP's iterations (and the bands' passes) T barely moves, so x = T⁻¹q barely moves
//! and its nearest model point is mostly the one of the pass before. Each model point p stores
//! r(p), half the distance to its nearest other model point. If ‖x − p‖ < r(p) − ε, every other
//! model point p' is farther from x than p by more than 2ε (‖x − p'‖ ≥ ‖p − p'‖ − ‖x − p‖ >
//! 2r − (r − ε) = r + ε), and p is within τ − ε of x when r is capped at τ. Then the search's
//! answer is p, bit for bit:
//!
//! * p is in x's cell's candidate set: the set holds x's nearest model point within τ (module
//!   doc of [`super`]) wherever the cell was not truncated, and the hint is never taken in a
//!   truncated cell (they are listed, usually none);
//! * the search compares single-precision distances (the query point rounded to f32, the
//!   points as stored): their error is below 1e-7·(|x| + τ) m, far below ε, so p's is strictly
//!   the least and strictly below τ²: no other candidate, and no tie;
//! * the distance returned is computed from the same stored p and x as the search's.
//!
//! ε = 10 µm + 1e-6·|x|∞ also covers the model points' rounding to f32 (r is computed from P
//! in double precision). A hint that fails the test costs one point read; the query is then
//! searched as without.

use super::ModelIndex;
use crate::kdtree::{KdTree, KnnQuery, Neighbours};
use crate::{Point, Real};

/// ε's absolute part (m).
const SLACK_M: Real = 1e-5;
/// ε's part relative to the query's largest coordinate.
const SLACK_REL: Real = 1e-6;

/// r(p) of every point of `points` (indexed by `tree`): half the distance to its nearest other
/// point (0 for a point with a duplicate), capped at `tau`.
pub fn safe_radii(points: &[Point], tree: &KdTree, tau: Real) -> Vec<f32> {
    let mut nb = Neighbours::with_capacity(2);
    points
        .iter()
        .enumerate()
        .map(|(i, p)| {
            tree.search(p, KnnQuery::knn(2), &mut nb);
            let other = nb.as_slice().iter().find(|n| n.index as usize != i);
            let r = other.map_or(tau, |n| (0.5 * n.dist2.sqrt()).min(tau));
            r as f32
        })
        .collect()
}

impl ModelIndex {
    /// Whether model point `j` is certainly the search's answer for `x` (module doc).
    #[inline]
    pub(super) fn is_surely_nearest(&self, x: &Point, j: u32) -> bool {
        let Some(p) = self.pts.get(j as usize) else { return false };
        let d2 = (p[0] as Real - x.x).powi(2) + (p[1] as Real - x.y).powi(2) + (p[2] as Real - x.z).powi(2);
        let eps = SLACK_M + SLACK_REL * x.x.abs().max(x.y.abs()).max(x.z.abs());
        let r = p[3] as Real - eps;
        r > 0.0 && d2 < r * r && !self.in_truncated_cell(x)
    }

    /// Whether `x` is in a cell whose candidate set was truncated (or outside the grid).
    #[inline]
    fn in_truncated_cell(&self, x: &Point) -> bool {
        if self.truncated.is_empty() {
            return false;
        }
        self.cell_of(x).is_none_or(|c| self.truncated.binary_search(&(c as u32)).is_ok())
    }
}
