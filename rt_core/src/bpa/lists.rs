//! Per-vertex neighbour lists (Open3D's `SearchRadius(v, 2ρ)`) for the current radius: made one
//! by one on demand, or all at once for the first radius, and cached in a fixed-size arena.

use super::edges::NONE;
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
        self.arena_len = 0;
        self.list_start.fill(NONE);
    }

    /// Makes the list of the points within 2ρ of vertex `v` (itself included) — Open3D's
    /// `SearchRadius(v, 2ρ)` — and says where it is; in no particular order (the seed search
    /// sorts the part it needs).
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
        if self.arena_len + len <= self.arena.len() {
            let start = self.arena_len as u32;
            for (dst, h) in self.arena[self.arena_len..self.arena_len + len].iter_mut().zip(&self.nb) {
                *dst = h.index;
            }
            self.arena_len += len;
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
    /// tried as a seed. Each point's list is filtered from the block without a branch on the data
    /// (every index written, the ones within 2ρ kept). Stops (leaving the rest to `load_list`) when
    /// the arena might not hold the next list (less room than the block's size); skips a cell whose
    /// block holds more than the gather buffer.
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
                    let start = self.arena_len;
                    if start + self.gather.len() > self.arena.len() {
                        // The list might not fit: leave it and the rest to `load_list`.
                        return;
                    }
                    // Write every gathered index, keep those within 2ρ (no branch on the data).
                    let dst = &mut self.arena[start..start + self.gather.len()];
                    let mut kept = 0;
                    for &(q, j) in &self.gather {
                        dst[kept] = j;
                        kept += ((q - p).norm_squared() <= r2) as usize;
                    }
                    let mut end = start + kept;
                    if end - start > self.max_nb {
                        end = start + self.max_nb;
                        self.nb_overflows += 1;
                    }
                    self.arena_len = end;
                    self.list_start[vi] = start as u32;
                    self.list_len[vi] = (end - start) as u32;
                }
            }
            s = end;
        }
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
