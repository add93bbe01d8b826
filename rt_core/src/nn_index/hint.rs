//! A query's answer known without reading its cell's candidates, when the same q was searched
//! in the previous pass (ICP's iterations, the bands' passes): between passes T barely moves,
//! so x = T⁻¹q barely moves and its nearest model point is mostly the one found before. Two
//! tests, each a proof that the search would return that point bit for bit:
//!
//! * **The last search's margin** ([`Memo`]). A full search at x in cell c found p with the
//!   single-precision squared distance d₁ and the next candidate at d₂. At x′ in the *same*
//!   cell (the same candidates) with ‖x′ − x‖ < m − ε, m = min((√d₂ − √d₁)/2, τ − √d₁), every
//!   other candidate is farther from x′ than p by more than 2ε and p is within τ − ε: the
//!   search's single-precision distances (error below 1e-7·(|x| + τ) m, far below ε) put p
//!   strictly first and strictly below τ², with no tie. The memo keeps the x and m of the last
//!   *full* search, so a chain of small moves is measured from it.
//! * **The point's safe radius.** Each model point p stores r(p), half the distance to its
//!   nearest other model point, capped at τ. If ‖x − p‖ < r(p) − ε, every other model point is
//!   farther from x than p by more than 2ε (‖x − p′‖ ≥ ‖p − p′‖ − ‖x − p‖ > r + ε), and p is in
//!   x's cell's candidate set (it holds x's nearest model point within τ, module doc of
//!   [`super`], wherever the cell was not truncated; the test is never taken in a truncated
//!   cell, they are listed, usually none): the same conclusion, in any cell.
//!
//! ε = 10 µm + 1e-6·|x|∞ also covers the model points' and the memo's rounding to single
//! precision. Either way the distance returned is computed from the same stored p and x as the
//! search's. A test that fails costs a few operations (the radius one a point read); the query
//! is then searched as without.

use super::{Best, ModelIndex};
use crate::kdtree::{KdTree, KnnQuery, Neighbours};
use crate::{Point, Real};

/// ε's absolute part (m).
const SLACK_M: Real = 1e-5;
/// ε's part relative to the query's largest coordinate.
const SLACK_REL: Real = 1e-6;

/// What the last full search of one query point left for the next pass over the same point:
/// where it was (single precision), its cell's slot, the model point it found (u32::MAX: none)
/// and how far it may move within the cell with that answer certain (m).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Memo {
    x: [f32; 3],
    slot: u32,
    index: u32,
    margin: f32,
}

impl Memo {
    /// Nothing known.
    pub const NONE: Memo = Memo { x: [0.0; 3], slot: u32::MAX, index: u32::MAX, margin: 0.0 };

    /// The model point it names (u32::MAX: none).
    #[inline]
    pub(super) fn index(&self) -> u32 {
        self.index
    }
}

/// ε at `x` (module doc).
#[inline]
fn slack(x: &Point) -> Real {
    SLACK_M + SLACK_REL * x.x.abs().max(x.y.abs()).max(x.z.abs())
}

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
    /// The memo of a full search at `x` in cell `slot` that ended with `best`.
    #[inline]
    pub(super) fn memo_of(&self, x: &Point, slot: usize, best: &Best) -> Memo {
        if best.index == u32::MAX {
            return Memo::NONE;
        }
        let (s1, s2) = (Real::from(best.d2).sqrt(), Real::from(best.second).sqrt());
        let margin = (0.5 * (s2 - s1)).min(self.tau - s1);
        Memo {
            x: [x.x as f32, x.y as f32, x.z as f32],
            slot: slot as u32,
            index: best.index,
            margin: margin as f32,
        }
    }

    /// Whether the memo's answer is certainly the search's at `x`, in cell `slot` (module doc).
    #[inline]
    pub(super) fn memo_holds(&self, memo: &Memo, x: &Point, slot: Option<usize>) -> bool {
        if slot != Some(memo.slot as usize) {
            return false;
        }
        let d2 = (Real::from(memo.x[0]) - x.x).powi(2)
            + (Real::from(memo.x[1]) - x.y).powi(2)
            + (Real::from(memo.x[2]) - x.z).powi(2);
        let m = Real::from(memo.margin) - slack(x);
        m > 0.0 && d2 < m * m
    }

    /// Whether model point `j` is certainly the search's answer for `x` by its safe radius
    /// (module doc).
    #[inline]
    pub(super) fn is_surely_nearest(&self, x: &Point, j: u32) -> bool {
        let Some(p) = self.pts.get(j as usize) else { return false };
        let d2 = (p[0] as Real - x.x).powi(2) + (p[1] as Real - x.y).powi(2) + (p[2] as Real - x.z).powi(2);
        let r = p[3] as Real - slack(x);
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
