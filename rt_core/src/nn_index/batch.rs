//! Many queries at once, software-pipelined: the cell of query k + [`AHEAD`] is looked up
//! before query k's candidates are compared.
//!
//! Why: a query is bound by memory latency (its cell's entry and candidate list are rarely in
//! the cache), and one at a time the next query's loads wait behind this one's compare loop
//! (its branches mispredict and throw away what was started after them). Issued
//! [`AHEAD`] queries early, ahead of any compare in program order, the loads of several queries
//! are in flight at once. Each query's result is exactly [`ModelIndex::nearest_with_point`]'s.

use super::{Memo, ModelIndex};
use crate::{Point, Real};

/// How many queries ahead the cells are looked up.
const AHEAD: usize = 8;

/// One query's nearest model point: its index into P (u32::MAX: none within τ, or no query),
/// its stored position and its squared distance to the query point.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Nearest {
    index: u32,
    p: Point,
    d2: Real,
}

impl Nearest {
    /// No neighbour.
    pub const NONE: Nearest = Nearest { index: u32::MAX, p: Point::new(0.0, 0.0, 0.0), d2: 0.0 };

    /// The model point's index into P (u32::MAX: none): the next pass's hint.
    #[inline]
    pub fn index(&self) -> u32 {
        self.index
    }

    /// (index into P, stored position, squared distance ‖p − x‖² in double precision), None
    /// when there is none.
    #[inline]
    pub fn get(&self) -> Option<(u32, Point, Real)> {
        (self.index != u32::MAX).then_some((self.index, self.p, self.d2))
    }
}

/// A query whose cell has been looked up: the point, its cell's slot, its candidate range and
/// the first candidate (read early: it brings the list's line in), or the answer known.
#[derive(Debug, Clone, Copy)]
struct Pending {
    x: Option<Point>,
    slot: Option<usize>,
    a: usize,
    b: usize,
    first: u32,
    /// `first` is certainly the answer ([`super::hint`]).
    sure: bool,
}

impl Pending {
    const NONE: Pending = Pending { x: None, slot: None, a: 0, b: 0, first: u32::MAX, sure: false };
}

impl ModelIndex {
    /// The nearest model point within τ of every point `xs` yields (None: no query, e.g. a
    /// non-finite point) into `out` (cleared first), in order: entry k is
    /// [`ModelIndex::nearest_with_point`] of the k-th point, with ‖p − x‖². `memo` holds one
    /// [`Memo`] per point: with `reuse`, those of the previous pass over the same points, whose
    /// answers are taken without the search where they are certain ([`super::hint`]); each full
    /// search leaves its own (without `reuse` they are all new). Allocates nothing while `xs`
    /// fits the capacity of `memo` and `out`.
    pub fn nearest_batch(
        &self,
        xs: impl Iterator<Item = Option<Point>>,
        memo: &mut Vec<Memo>,
        reuse: bool,
        out: &mut Vec<Nearest>,
    ) {
        out.clear();
        if !reuse {
            memo.clear();
        }
        let mut ring = [Pending::NONE; AHEAD];
        let mut n = 0;
        for x in xs {
            let known = memo.get(n).copied().unwrap_or(Memo::NONE);
            let slot = n % AHEAD;
            let due = ring[slot];
            ring[slot] = self.look_up(x, &known);
            if n >= AHEAD {
                self.finish(&due, n - AHEAD, memo, out);
            }
            n += 1;
        }
        for k in n.saturating_sub(AHEAD)..n {
            self.finish(&ring[k % AHEAD], k, memo, out);
        }
    }

    /// The first stage of a query: the memo's answer if it is certain, else the cell's range
    /// and first candidate.
    #[inline]
    fn look_up(&self, x: Option<Point>, memo: &Memo) -> Pending {
        let Some(x) = x else { return Pending::NONE };
        let slot = self.cell_of(&x);
        let j = memo.index();
        if j != u32::MAX && (self.memo_holds(memo, &x, slot) || self.is_surely_nearest(&x, j)) {
            return Pending { x: Some(x), slot, a: 0, b: 0, first: j, sure: true };
        }
        let (a, b) = slot.map_or((0, 0), |c| self.cells.range(c));
        let first = if a < b { self.cands[a] } else { u32::MAX };
        Pending { x: Some(x), slot, a, b, first, sure: false }
    }

    /// The second stage: query `k`'s candidates compared (the first one as read by
    /// [`Self::look_up`]) or its known answer taken, into `out`; a full search's memo into
    /// `memo` (entry k).
    #[inline]
    fn finish(&self, q: &Pending, k: usize, memo: &mut Vec<Memo>, out: &mut Vec<Nearest>) {
        let (best, left) = match (q.x, q.slot) {
            (None, _) => (None, Some(Memo::NONE)),
            (Some(_), _) if q.sure => (Some(q.first), None),
            (Some(x), Some(slot)) if q.a < q.b => {
                let q32 = [x.x as f32, x.y as f32, x.z as f32];
                let mut best = self.no_best();
                best.offer(q.first, &self.pts[q.first as usize], &q32);
                for &i in &self.cands[q.a + 1..q.b] {
                    best.offer(i, &self.pts[i as usize], &q32);
                }
                ((best.index != u32::MAX).then_some(best.index), Some(self.memo_of(&x, slot, &best)))
            }
            (Some(_), _) => (None, Some(Memo::NONE)),
        };
        let nearest = match (best, q.x) {
            (Some(index), Some(x)) => {
                let p = self.stored(index);
                Nearest { index, p, d2: (p - x).norm_squared() }
            }
            _ => Nearest::NONE,
        };
        out.push(nearest);
        if let Some(left) = left {
            match memo.get_mut(k) {
                Some(m) => *m = left,
                None => memo.push(left),
            }
        }
    }
}
