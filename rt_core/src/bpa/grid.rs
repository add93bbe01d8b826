//! Fixed-capacity spatial hash grid for the radius queries of the pivot and the seed search.
//!
//! Rebuilt for each ball radius ρ with cell edge 2ρ, so a query of radius ≤ 2ρ (every query the
//! mesher makes) scans at most 3 × 3 × 3 cells. Cells are hashed into `2^k ≥ 2·n` buckets (n the
//! points indexed, within the `2·max_points` allocated) by a counting sort (no allocation after construction); each slot keeps its point's cell
//! key, so cells colliding in one bucket are told apart and no point is reported twice. Results
//! are unsorted (callers that need Open3D's nearest-first order sort them).
//!
//! Chosen over `crate::kdtree` here because a pivot needs neither the k-nearest heap nor sorted
//! output, and a 27-cell scan is several times cheaper than a tree descent at this density.

use crate::{Point, Real};

/// A point found by a query: squared distance to the query point and its (local) index.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct Hit {
    pub dist2: Real,
    pub index: u32,
}

/// Bits per axis in a cell key; keys wrap, which is harmless (see `key`).
const AXIS_BITS: u32 = 21;
const AXIS_MASK: i64 = (1 << AXIS_BITS) - 1;

#[derive(Debug, Clone)]
pub(super) struct Grid {
    /// Bucket b holds slots `start[b] .. start[b + 1]`, for the `2^(64 − shift)` buckets in use.
    start: Vec<u32>,
    cursor: Vec<u32>,
    slot_key: Vec<u64>,
    slot_index: Vec<u32>,
    slot_point: Vec<Point>,
    /// Cell key of each input point during `build`.
    key_of: Vec<u64>,
    shift: u32,
    origin: Point,
    inv_cell: Real,
}

/// Cell key of integer cell coordinates. Wrapping at 2^21 cells per axis never merges two cells
/// of one query (they are at most 3 apart per axis).
#[inline]
fn key(c: [i64; 3]) -> u64 {
    (((c[0] & AXIS_MASK) << (2 * AXIS_BITS)) | ((c[1] & AXIS_MASK) << AXIS_BITS) | (c[2] & AXIS_MASK)) as u64
}

impl Grid {
    /// Storage for up to `cap` points.
    pub fn with_capacity(cap: usize) -> Self {
        let buckets = (2 * cap).max(16).next_power_of_two();
        Self {
            start: vec![0; buckets + 1],
            cursor: vec![0; buckets],
            slot_key: Vec::with_capacity(cap),
            slot_index: Vec::with_capacity(cap),
            slot_point: Vec::with_capacity(cap),
            key_of: Vec::with_capacity(cap),
            shift: 64 - buckets.trailing_zeros(),
            origin: Point::origin(),
            inv_cell: 1.0,
        }
    }

    #[inline]
    fn bucket(&self, k: u64) -> usize {
        (k.wrapping_mul(0x9E37_79B9_7F4A_7C15) >> self.shift) as usize
    }

    #[inline]
    pub fn cell(&self, p: &Point) -> [i64; 3] {
        // floor(x) as `(x + 2^20) as i64 − 2^20`: truncation is floor for the non-negative sum,
        // which holds for every point and query (they are within a few cells of the bounding
        // box); `as` saturates and maps NaN to 0, so no input panics. Avoids a libm call.
        const OFF: Real = (1 << 20) as Real;
        let f = |k: usize| (((p[k] - self.origin[k]) * self.inv_cell + OFF) as i64).saturating_sub(1 << 20);
        [f(0), f(1), f(2)]
    }

    /// Indexes `pts` (at most the capacity; finite) in cells of edge `cell`.
    pub fn build(&mut self, pts: &[Point], cell: Real) {
        let n = pts.len().min(self.slot_key.capacity());
        let pts = &pts[..n];
        self.origin = crate::cloud::bounds(pts).map_or(Point::origin(), |b| b.0);
        self.inv_cell = 1.0 / cell;
        let buckets = (2 * n).max(16).next_power_of_two().min(self.cursor.len());
        self.shift = 64 - buckets.trailing_zeros();
        self.start[..=buckets].fill(0);
        self.key_of.clear();
        for p in pts {
            let k = key(self.cell(p));
            self.key_of.push(k);
            let b = self.bucket(k);
            self.start[b + 1] += 1;
        }
        for b in 1..=buckets {
            self.start[b] += self.start[b - 1];
        }
        self.cursor[..buckets].copy_from_slice(&self.start[..buckets]);
        // Every slot is written once below: only the length matters (no clearing).
        self.slot_key.resize(n, 0);
        self.slot_index.resize(n, 0);
        self.slot_point.resize(n, Point::origin());
        for (i, p) in pts.iter().enumerate() {
            let k = self.key_of[i];
            let b = self.bucket(k);
            let s = self.cursor[b] as usize;
            self.cursor[b] += 1;
            self.slot_key[s] = k;
            self.slot_index[s] = i as u32;
            self.slot_point[s] = *p;
        }
    }

    /// Number of indexed points.
    pub fn len(&self) -> usize {
        self.slot_key.len()
    }

    /// Slot `s` (storage order groups the points of a cell together, barring hash collisions):
    /// its cell key, point index and position.
    #[inline]
    pub fn slot(&self, s: usize) -> (u64, u32, &Point) {
        (self.slot_key[s], self.slot_index[s], &self.slot_point[s])
    }

    /// Calls `f` for every point of the 3 × 3 × 3 cells around cell `c` (a superset of the points
    /// within one cell edge of any point of `c`).
    pub fn for_each_around(&self, c: [i64; 3], mut f: impl FnMut(u32, &Point)) {
        let (lo, hi) = (c.map(|v| v.saturating_sub(1)), c.map(|v| v.saturating_add(1)));
        for x in lo[0]..=hi[0] {
            for y in lo[1]..=hi[1] {
                for z in lo[2]..=hi[2] {
                    let k = key([x, y, z]);
                    let b = self.bucket(k);
                    for s in self.start[b] as usize..self.start[b + 1] as usize {
                        if self.slot_key[s] == k {
                            f(self.slot_index[s], &self.slot_point[s]);
                        }
                    }
                }
            }
        }
    }

    /// Calls `f` for every indexed point within distance `radius` (≤ the cell edge) of `q`; stops
    /// early when `f` returns false. Returns false if it was stopped.
    #[inline]
    pub fn for_each_within(&self, q: &Point, radius: Real, mut f: impl FnMut(Hit) -> bool) -> bool {
        let r2 = radius * radius;
        let lo = self.cell(&(q - crate::Vector::repeat(radius)));
        let hi = self.cell(&(q + crate::Vector::repeat(radius)));
        // A radius ≤ one cell spans ≤ 3 cells per axis; the clamp guards against misuse.
        let hi = [0, 1, 2].map(|k| hi[k].min(lo[k].saturating_add(2)));
        // Squared distance from q to the slab of cell i along axis k, to skip cells the sphere
        // misses (corner cells mostly).
        let cell = 1.0 / self.inv_cell;
        let gap2 = |k: usize, i: i64| {
            let lo_edge = self.origin[k] + i as Real * cell;
            let d = (lo_edge - q[k]).max(q[k] - (lo_edge + cell)).max(0.0);
            d * d
        };
        for x in lo[0]..=hi[0] {
            let gx = gap2(0, x);
            for y in lo[1]..=hi[1] {
                let gxy = gx + gap2(1, y);
                if gxy > r2 {
                    continue;
                }
                for z in lo[2]..=hi[2] {
                    if gxy + gap2(2, z) > r2 {
                        continue;
                    }
                    let k = key([x, y, z]);
                    let b = self.bucket(k);
                    for s in self.start[b] as usize..self.start[b + 1] as usize {
                        if self.slot_key[s] != k {
                            continue;
                        }
                        let d2 = (self.slot_point[s] - q).norm_squared();
                        if d2 <= r2 && !f(Hit { dist2: d2, index: self.slot_index[s] }) {
                            return false;
                        }
                    }
                }
            }
        }
        true
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn matches_brute_force() {
        let mut s = 12345u64;
        let mut r = || {
            s = s.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            (s >> 11) as Real / (1u64 << 53) as Real
        };
        let pts: Vec<Point> = (0..2000).map(|_| Point::new(r(), r(), 0.1 * r())).collect();
        let mut g = Grid::with_capacity(2000);
        g.build(&pts, 0.1);
        for i in 0..100 {
            let q = pts[i * 7] + crate::Vector::new(0.01, -0.02, 0.03);
            let mut got = Vec::new();
            g.for_each_within(&q, 0.1, |h| {
                got.push(h.index);
                true
            });
            got.sort_unstable();
            let want: Vec<u32> =
                (0..2000u32).filter(|&j| (pts[j as usize] - q).norm_squared() <= 0.01).collect();
            assert_eq!(got, want);
        }
    }
}
