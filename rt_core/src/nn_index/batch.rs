//! Many queries at once, software-pipelined: the cell of query k + [`AHEAD`] is looked up
//! before query k's candidates are compared.
//!
//! Why: a query is bound by memory latency (its cell's entry and candidate list are rarely in
//! the cache), and one at a time the next query's loads wait behind this one's compare loop
//! (its branches mispredict and throw away what was started after them). Issued
//! [`AHEAD`] queries early, ahead of any compare in program order, the loads of several queries
//! are in flight at once. Each query's result is exactly [`ModelIndex::nearest_with_point`]'s.

use super::{Best, ModelIndex};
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

/// A query whose cell has been looked up: the point, its candidate range and the first
/// candidate (read early: it brings the list's line in), or the hint taken.
#[derive(Debug, Clone, Copy)]
struct Pending {
    x: Option<Point>,
    a: usize,
    b: usize,
    first: u32,
    /// `first` is the hint, certainly the answer.
    sure: bool,
}

impl Pending {
    const NONE: Pending = Pending { x: None, a: 0, b: 0, first: u32::MAX, sure: false };
}

impl ModelIndex {
    /// The nearest model point within τ of every point `xs` yields (None: no query, e.g. a
    /// non-finite point) into `out` (cleared first), in order: entry k is
    /// [`ModelIndex::nearest_with_point`] of the k-th point, with ‖p − x‖². Each point comes
    /// with a hint, a model point it is likely nearest to (u32::MAX: none): one that is
    /// certainly the answer ([`super::hint`]) is taken without the search. Allocates nothing
    /// while `xs` fits `out`'s capacity.
    pub fn nearest_batch(&self, xs: impl Iterator<Item = (Option<Point>, u32)>, out: &mut Vec<Nearest>) {
        out.clear();
        let mut ring = [Pending::NONE; AHEAD];
        let mut n = 0;
        for (x, hint) in xs {
            let slot = n % AHEAD;
            let due = ring[slot];
            ring[slot] = self.look_up(x, hint);
            if n >= AHEAD {
                out.push(self.compare(&due));
            }
            n += 1;
        }
        for k in n.saturating_sub(AHEAD)..n {
            out.push(self.compare(&ring[k % AHEAD]));
        }
    }

    /// The first stage of a query: the hint if it is certainly the answer, else the cell's
    /// range and first candidate.
    #[inline]
    fn look_up(&self, x: Option<Point>, hint: u32) -> Pending {
        let Some(x) = x else { return Pending::NONE };
        if hint != u32::MAX && self.is_surely_nearest(&x, hint) {
            return Pending { x: Some(x), a: 0, b: 0, first: hint, sure: true };
        }
        let (a, b) = self.range_of(&x);
        let first = if a < b { self.cands[a] } else { u32::MAX };
        Pending { x: Some(x), a, b, first, sure: false }
    }

    /// The second stage: the candidates compared (the first one as read by [`Self::look_up`]),
    /// or the hint taken.
    #[inline]
    fn compare(&self, q: &Pending) -> Nearest {
        let Some(x) = q.x else { return Nearest::NONE };
        let best = if q.sure {
            Best { index: q.first, d2: 0.0 }
        } else {
            if q.a >= q.b {
                return Nearest::NONE;
            }
            let q32 = [x.x as f32, x.y as f32, x.z as f32];
            let mut best = self.no_best();
            best.offer(q.first, &self.pts[q.first as usize], &q32);
            for &i in &self.cands[q.a + 1..q.b] {
                best.offer(i, &self.pts[i as usize], &q32);
            }
            best
        };
        self.found(&best).map_or(Nearest::NONE, |(index, p)| Nearest { index, p, d2: (p - x).norm_squared() })
    }
}
