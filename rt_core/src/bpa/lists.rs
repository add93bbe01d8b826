//! Per-vertex neighbour lists (Open3D's `SearchRadius(v, 2ρ)`) for the current radius: made one
//! by one on demand, or all at once for the first radius, and cached in a fixed-size arena.

use super::edges::NONE;
use super::grid::Hit;
use super::state::Mesher;
use crate::{Point, Real};

/// Cached neighbour-list entries per point: ≈ 20 are used at ρ = voxel size, more at larger
/// radii for the few vertices pivoted there; past that, lists are made afresh each time.
pub(super) const LIST_ENTRIES_PER_POINT: usize = 32;

/// Size of the cell-block buffer of [`Mesher::build_all_lists`], in units of `max_neighbours`.
pub(super) const GATHER_PER_NEIGHBOUR: usize = 4;

/// Where a neighbour list is (see [`Mesher::load_list`]).
#[derive(Debug, Clone, Copy)]
pub(super) enum List {
    Arena(u32, u32),
    Scratch,
}

#[inline]
fn list_of<'a>(arena: &'a [u32], scratch: &'a [u32], l: List) -> &'a [u32] {
    match l {
        List::Arena(s, n) => &arena[s as usize..(s + n) as usize],
        List::Scratch => scratch,
    }
}

impl Mesher {
    /// Switches to ball radius `radius`: re-indexes the points in cells of 2ρ and forgets the
    /// neighbour lists of the previous radius.
    pub fn set_radius(&mut self, radius: Real) {
        self.list_radius = 2.0 * radius;
        self.grid.build(&self.pts, self.list_radius);
        self.arena.clear();
        self.list_start.fill(NONE);
        self.list_sorted.fill(false);
    }

    /// Makes the list of the points within 2ρ of vertex `v` (itself included) — Open3D's
    /// `SearchRadius(v, 2ρ)` — and says where it is; in no particular order (see
    /// [`Mesher::load_sorted_list`]).
    ///
    /// Every ρ-ball through `v` lies within 2ρ of it, so this list serves the seed test at `v`,
    /// the pivot about any edge from `v` (candidates and emptiness) and the re-activation test of
    /// a triangle at `v`. Lists are cached for the whole radius in an arena of
    /// `LIST_ENTRIES_PER_POINT × max_points` entries; when it is full the list goes to a scratch
    /// buffer valid until the next call.
    pub fn load_list(&mut self, v: u32) -> List {
        let vi = v as usize;
        if self.list_start[vi] != NONE {
            return List::Arena(self.list_start[vi], self.list_len[vi]);
        }
        let q = self.pts[vi];
        self.query(&q, self.list_radius, false);
        let len = self.nb.len();
        if self.arena.len() + len <= self.arena.capacity() {
            let start = self.arena.len() as u32;
            self.arena.extend(self.nb.iter().map(|h| h.index));
            self.list_start[vi] = start;
            self.list_len[vi] = len as u32;
            List::Arena(start, len as u32)
        } else {
            self.scratch.clear();
            self.scratch.extend(self.nb.iter().map(|h| h.index));
            List::Scratch
        }
    }

    /// Makes the 2ρ lists of all vertices at once, as [`Mesher::load_list`] would one by one, but
    /// gathering each grid cell's 3 × 3 × 3 block once for all of the cell's points instead of
    /// once per point. Used for the first radius, where nearly every vertex is pivoted about or
    /// tried as a seed. Stops (leaving the rest to `load_list`) when the arena is full; skips a cell
    /// whose block holds more than the gather buffer.
    pub fn build_all_lists(&mut self) {
        let r2 = self.list_radius * self.list_radius;
        let n = self.grid.len();
        let mut s = 0;
        while s < n {
            let (k, _, p) = self.grid.slot(s);
            let c = self.grid.cell(p);
            let mut end = s + 1;
            while end < n && self.grid.slot(end).0 == k {
                end += 1;
            }
            self.gather.clear();
            let (gather, mut overflow) = (&mut self.gather, false);
            self.grid.for_each_around(c, |i, q| {
                if gather.len() < gather.capacity() {
                    gather.push((*q, i));
                } else {
                    overflow = true;
                }
            });
            if !overflow {
                for t in s..end {
                    let (_, i, p) = self.grid.slot(t);
                    let vi = i as usize;
                    if self.list_start[vi] != NONE {
                        continue;
                    }
                    let start = self.arena.len();
                    let mut dropped = false;
                    for &(q, j) in &self.gather {
                        if (q - p).norm_squared() <= r2 {
                            if self.arena.len() - start >= self.max_nb {
                                dropped = true;
                            } else if self.arena.len() < self.arena.capacity() {
                                self.arena.push(j);
                            } else {
                                // Arena full: undo this list, leave the rest to `load_list`.
                                self.arena.truncate(start);
                                return;
                            }
                        }
                    }
                    if dropped {
                        self.nb_overflows += 1;
                    }
                    self.list_start[vi] = start as u32;
                    self.list_len[vi] = (self.arena.len() - start) as u32;
                }
            }
            s = end;
        }
    }

    /// [`Mesher::load_list`], sorted nearest first with ties by index, the order in which Open3D's
    /// kd-tree returns them and so in which its seed search tries them.
    pub fn load_sorted_list(&mut self, v: u32) -> List {
        let l = self.load_list(v);
        if matches!(l, List::Arena(..)) && self.list_sorted[v as usize] {
            return l;
        }
        let p = self.pts[v as usize];
        let slice = match l {
            List::Arena(s, n) => &mut self.arena[s as usize..(s + n) as usize],
            List::Scratch => &mut self.scratch[..],
        };
        // Sort (distance, index) pairs in the query buffer, which is free now.
        self.nb.clear();
        self.nb.extend(
            slice.iter().map(|&i| Hit { dist2: (self.pts[i as usize] - p).norm_squared(), index: i }),
        );
        self.nb.sort_unstable_by(|a, b| a.dist2.total_cmp(&b.dist2).then(a.index.cmp(&b.index)));
        for (dst, h) in slice.iter_mut().zip(&self.nb) {
            *dst = h.index;
        }
        self.list_sorted[v as usize] = true;
        l
    }

    /// The indices of a list made by [`Mesher::load_list`].
    #[inline]
    pub fn list(&self, l: List) -> &[u32] {
        list_of(&self.arena, &self.scratch, l)
    }

    /// Points within `radius` (≤ the grid cell) of `q` into `self.nb`, at most `max_nb` of them
    /// (a query that finds more is counted); `sorted` orders them nearest first, ties by index,
    /// as Open3D's kd-tree returns them.
    pub fn query(&mut self, q: &Point, radius: Real, sorted: bool) {
        self.nb.clear();
        let (nb, cap) = (&mut self.nb, self.max_nb);
        let mut overflow = false;
        self.grid.for_each_within(q, radius, |h| {
            if nb.len() < cap {
                nb.push(h);
            } else {
                overflow = true;
            }
            true
        });
        if overflow {
            self.nb_overflows += 1;
        }
        if sorted {
            self.nb.sort_unstable_by(|a, b| a.dist2.total_cmp(&b.dist2).then(a.index.cmp(&b.index)));
        }
    }
}
