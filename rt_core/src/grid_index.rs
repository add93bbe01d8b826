//! Exact neighbour index over P: a uniform grid of x–y columns, faster than the kd-tree here.
//!
//! P is a voxel-centroid cloud of a back that faces the camera, so seen along z it is nearly a
//! height field: a column of `h × h` in x–y holds one to three points. The x–y distance from a
//! query to a column lower-bounds the 3-D distance to every point in it, so for a threshold `u`
//! on the squared distance, the columns within `√u` in x–y hold every point within `√u` in 3-D.
//! Columns are stored row by row in CSR form (counting sort, points copied in column order), so
//! those columns are one contiguous run of points per grid row: a query scans about
//! `2√u / h + 2` runs, with no per-column work and no branch on the data but `d² ≤ u`.
//!
//! A query guesses `u` (the previous query's k-th squared distance with a margin, kept in the
//! [`Neighbours`] buffer; else one from the mean area per point), collects the points with
//! `d² ≤ u` and, if fewer than k, retries with `4u`. Once at least k are within `u`, the k nearest
//! are all among them: a selection by (distance, index) gives exactly the kd-tree's neighbours,
//! ties included. A radius query caps `u` at `r²`. Cost: O(N + columns) `build`, no allocation;
//! a query scans the points in the `√u`-disc's columns, about 1.5–2 k on P (≈ 60 for k = 30),
//! plus one selection over the candidates, O(k); it is O(N) at worst (sparse data, huge k).

use crate::error::Error;
use crate::kdtree::{KnnQuery, Neighbour, NeighbourIndex, Neighbours};
use crate::{Point, Real};

/// Margin on the previous query's k-th squared distance for the next threshold guess.
const HINT_MARGIN: Real = 1.25;
/// Widens the column ranges a little so rounding never leaves out a column within reach.
const WIDEN: Real = 1.0 + 1e-9;

/// The column grid. `new` sizes every buffer; `build` and queries allocate nothing.
#[derive(Debug, Clone)]
pub struct GridIndex {
    capacity: usize,
    max_columns: usize,
    /// CSR: points of column c are `start[c]..start[c + 1]` of `pts` / `idx`.
    start: Vec<u32>,
    column_of: Vec<u32>,
    pts: Vec<Point>,
    idx: Vec<u32>,
    origin: [Real; 2],
    h: Real,
    inv_h: Real,
    nx: usize,
    ny: usize,
    /// Occupied x–y area per point (m²), for the first threshold guess.
    area_per_point: Real,
}

impl GridIndex {
    /// Sizes the index for up to `capacity` points (and at most 4 columns per point).
    pub fn new(capacity: usize) -> Self {
        let max_columns = 4 * capacity + 16;
        Self {
            capacity,
            max_columns,
            start: Vec::with_capacity(max_columns + 1),
            column_of: Vec::with_capacity(capacity),
            pts: Vec::with_capacity(capacity),
            idx: Vec::with_capacity(capacity),
            origin: [0.0; 2],
            h: 1.0,
            inv_h: 1.0,
            nx: 0,
            ny: 0,
            area_per_point: 0.0,
        }
    }

    /// Number of points indexed.
    pub fn len(&self) -> usize {
        self.pts.len()
    }

    /// True when no point is indexed.
    pub fn is_empty(&self) -> bool {
        self.pts.is_empty()
    }

    /// The column edge in use (m): `cell` from [`GridIndex::build`], or larger if the footprint
    /// needed more columns than the capacity allows.
    pub fn cell(&self) -> Real {
        self.h
    }

    /// Indexes `points` with columns of edge `cell` (m); 1.5 voxel sizes suits kNN-30 on P.
    pub fn build(&mut self, points: &[Point], cell: Real) -> Result<(), Error> {
        if points.len() > self.capacity {
            return Err(Error::Capacity {
                what: "grid index points",
                got: points.len(),
                capacity: self.capacity,
            });
        }
        if !points.iter().all(crate::cloud::is_finite) {
            return Err(Error::NonFinite { what: "grid index input point" });
        }
        crate::error::check_range("grid index cell", cell, 1e-9, 1e9, "1e-9..=1e9 m")?;
        let (mut lo, mut hi) = ([0.0; 2], [0.0; 2]);
        if let Some(p) = points.first() {
            (lo, hi) = ([p.x, p.y], [p.x, p.y]);
        }
        for p in points {
            for a in 0..2 {
                lo[a] = lo[a].min(p[a]);
                hi[a] = hi[a].max(p[a]);
            }
        }
        let mut h = cell;
        let columns = |h: Real, a: usize| ((hi[a] - lo[a]) / h).floor() + 1.0;
        while columns(h, 0) * columns(h, 1) > self.max_columns as Real {
            h *= 1.25;
        }
        (self.h, self.inv_h, self.origin) = (h, 1.0 / h, lo);
        (self.nx, self.ny) = (columns(h, 0) as usize, columns(h, 1) as usize);
        // Counting sort of the points by column.
        self.start.clear();
        self.start.resize(self.nx * self.ny + 1, 0);
        self.column_of.clear();
        for p in points {
            let c = self.column(p[0], 0, self.nx) + self.nx * self.column(p[1], 1, self.ny);
            self.column_of.push(c as u32);
            self.start[c + 1] += 1;
        }
        let occupied = self.start.iter().filter(|&&c| c > 0).count();
        self.area_per_point = occupied as Real * h * h / points.len().max(1) as Real;
        for c in 1..self.start.len() {
            self.start[c] += self.start[c - 1];
        }
        // Every slot is written once below: only the length matters (no clearing).
        self.pts.resize(points.len(), Point::origin());
        self.idx.resize(points.len(), 0);
        for (i, p) in points.iter().enumerate() {
            let slot = &mut self.start[self.column_of[i] as usize];
            self.pts[*slot as usize] = *p;
            self.idx[*slot as usize] = i as u32;
            *slot += 1;
        }
        // The scatter advanced each start to its column's end: shift back by one column.
        let last = self.start.len() - 1;
        self.start.copy_within(0..last, 1);
        self.start[0] = 0;
        Ok(())
    }

    /// Column of an indexed coordinate along axis `a`.
    #[inline]
    fn column(&self, v: Real, a: usize, n: usize) -> usize {
        (((v - self.origin[a]) * self.inv_h) as usize).min(n - 1)
    }

    /// Puts into `out.scratch` the points with `d² ≤ u` from the columns within `√u` of `q` in
    /// x–y; returns their count, the threshold (lowered if the scratch had to be compacted), and
    /// whether every column was within reach (so only a larger `u` can find more).
    fn collect(&self, q: &Point, mut u: Real, out: &mut Neighbours) -> (usize, Real, bool) {
        let t = [(q[0] - self.origin[0]) * self.inv_h, (q[1] - self.origin[1]) * self.inv_h];
        let s = u.sqrt() * self.inv_h * WIDEN + 1e-9;
        let (nx, ny) = (self.nx as Real, self.ny as Real);
        let far = |t: Real, n: Real| t.abs().max((n - t).abs());
        let whole = far(t[0], nx).powi(2) + far(t[1], ny).powi(2) <= s * s;
        // Clamped to the grid (a superset is harmless); truncation of v ≥ 0 is floor, which is a libm
        // call on the default x86-64 target.
        let fl = |v: Real, n: Real| (v.max(0.0) as usize as Real).min(n - 1.0);
        let (y0, y1) = (fl(t[1] - s, ny), fl(t[1] + s, ny));
        let mut n = 0;
        let mut y = y0;
        while y <= y1 {
            let gy = (y - t[1]).max(t[1] - y - 1.0).max(0.0);
            let sx = (s * s - gy * gy).max(0.0).sqrt();
            let (x0, x1) = (fl(t[0] - sx, nx), fl(t[0] + sx, nx));
            if x0 <= x1 && t[0] + sx >= 0.0 {
                let row = y as usize * self.nx;
                let (j0, j1) =
                    (self.start[row + x0 as usize] as usize, self.start[row + x1 as usize + 1] as usize);
                if n + (j1 - j0) <= out.scratch.len() {
                    // The whole run fits: no compaction check per point.
                    let dst = &mut out.scratch[n..n + (j1 - j0)];
                    let mut m = 0;
                    for (p, &i) in self.pts[j0..j1].iter().zip(&self.idx[j0..j1]) {
                        let d2 = (p - q).norm_squared();
                        dst[m] = Neighbour { dist2: d2, index: i };
                        m += (d2 <= u) as usize;
                    }
                    n += m;
                } else {
                    for j in j0..j1 {
                        if n == out.scratch.len() {
                            // Keep the k nearest so far (the selection leaves them first in the
                            // scratch); the k-th becomes the threshold.
                            u = out.take_nearest(n).unwrap_or(u);
                            n = out.len();
                        }
                        let d2 = (self.pts[j] - q).norm_squared();
                        out.scratch[n] = Neighbour { dist2: d2, index: self.idx[j] };
                        n += (d2 <= u) as usize;
                    }
                }
            }
            y += 1.0;
        }
        (n, u, whole)
    }
}

impl NeighbourIndex for GridIndex {
    fn indexed(&self) -> usize {
        self.len()
    }

    /// Always exact: `query.max_leaves` (a kd-tree work cap) is ignored.
    fn neighbours(&self, q: &Point, query: KnnQuery, out: &mut Neighbours) {
        self.neighbour_set(q, query, out);
        out.sort();
    }

    fn neighbour_set(&self, q: &Point, query: KnnQuery, out: &mut Neighbours) {
        out.reset(query.k);
        let k = out.limit();
        if self.pts.is_empty() || k == 0 {
            return;
        }
        let r2 = if query.radius.is_finite() { query.radius * query.radius } else { Real::INFINITY };
        let guess = if out.hint > 0.0 {
            out.hint
        } else {
            2.0 * k as Real * self.area_per_point / std::f64::consts::PI + self.h * self.h
        };
        let mut u = guess.min(r2);
        loop {
            let (n, used, whole) = self.collect(q, u, out);
            if n >= k || u >= r2 {
                if let Some(kth) = out.take_nearest(n) {
                    out.hint = kth * HINT_MARGIN;
                }
                return;
            }
            // Too few within √u: widen (to everything within r if the grid is already covered).
            u = if whole { r2 } else { (used * 4.0).min(r2) };
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kdtree::KdTree;

    fn lcg(seed: &mut u64) -> Real {
        *seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        ((*seed >> 11) as Real) / ((1u64 << 53) as Real)
    }

    /// Every query (the points themselves and `extra`) gives the kd-tree's exact answer.
    fn same_as_kdtree(pts: &[Point], extra: &[Point], cells: &[Real], queries: &[KnnQuery]) {
        let mut tree = KdTree::with_capacity(pts.len());
        tree.build(pts).unwrap();
        let mut grid = GridIndex::new(pts.len());
        let (mut a, mut b) = (Neighbours::with_capacity(256), Neighbours::with_capacity(256));
        for &cell in cells {
            grid.build(pts, cell).unwrap();
            assert_eq!(grid.len(), pts.len());
            for q in pts.iter().chain(extra) {
                for &query in queries {
                    tree.search(q, query, &mut a);
                    grid.neighbours(q, query, &mut b);
                    assert_eq!(a.as_slice(), b.as_slice(), "cell {cell} query {query:?} at {q:?}");
                }
            }
        }
    }

    fn queries() -> Vec<KnnQuery> {
        vec![
            KnnQuery::knn(1),
            KnnQuery::knn(30),
            KnnQuery::knn(200),
            KnnQuery::radius(0.02, 30),
            KnnQuery::radius(0.005, 256),
            KnnQuery::radius(0.3, 10),
        ]
    }

    fn random(n: usize, seed: u64, scale: [Real; 3]) -> Vec<Point> {
        let mut s = seed;
        (0..n)
            .map(|_| Point::new(lcg(&mut s) * scale[0], lcg(&mut s) * scale[1], lcg(&mut s) * scale[2]))
            .collect()
    }

    #[test]
    fn random_clouds_match_the_kdtree() {
        let pts = random(1500, 5, [0.3, 0.2, 0.3]);
        let extra = random(100, 9, [0.5, 0.4, 0.5]);
        same_as_kdtree(&pts, &extra, &[0.005, 0.02, 1.0], &queries());
    }

    #[test]
    fn planar_and_tilted_clouds_match_the_kdtree() {
        // A flat sheet facing the camera, and one seen almost edge-on (many points per column).
        let mut s = 2;
        let flat: Vec<Point> =
            (0..1500).map(|_| Point::new(lcg(&mut s) * 0.2, lcg(&mut s) * 0.2, 0.8)).collect();
        let steep: Vec<Point> = (0..1500)
            .map(|_| {
                let (u, v) = (lcg(&mut s) * 0.2, lcg(&mut s) * 0.2);
                Point::new(u, 0.02 * v, 0.7 + v)
            })
            .collect();
        let extra = random(50, 4, [0.2, 0.2, 1.0]);
        same_as_kdtree(&flat, &extra, &[0.005, 0.01], &queries());
        same_as_kdtree(&steep, &extra, &[0.005, 0.01], &queries());
    }

    #[test]
    fn duplicate_heavy_clouds_break_ties_by_index() {
        // A voxel-like lattice where every site holds several identical points.
        let mut pts = Vec::new();
        for i in 0..12 {
            for j in 0..12 {
                for _ in 0..(1 + (i * j) % 4) {
                    pts.push(Point::new(i as Real * 0.005, j as Real * 0.005, 0.6 + 0.001 * (i % 3) as Real));
                }
            }
        }
        let extra = vec![Point::new(0.0125, 0.0125, 0.6), Point::new(0.0275, 0.03, 0.7)];
        same_as_kdtree(&pts, &extra, &[0.005, 0.0025, 0.0071], &queries());
    }

    #[test]
    fn sparse_clouds_and_far_queries_fall_back_exactly() {
        // Spacing ≫ cell: the precomputed square runs out and the ring search finishes the job.
        let pts = random(60, 8, [2.0, 2.0, 0.5]);
        let extra = vec![Point::new(-50.0, 3.0, 0.0), Point::new(1.0, 1e6, 1.0), Point::new(1.0, 1.0, -9.0)];
        same_as_kdtree(&pts, &extra, &[0.001, 0.05], &queries());
        same_as_kdtree(&pts[..1], &extra, &[0.01], &queries());
    }

    #[test]
    fn huge_footprint_grows_the_cell_instead_of_allocating() {
        let mut pts = random(200, 3, [0.1, 0.1, 0.1]);
        pts.push(Point::new(500.0, -300.0, 1.0));
        let mut grid = GridIndex::new(pts.len());
        grid.build(&pts, 0.001).unwrap();
        assert!(grid.cell() > 0.001 && grid.nx * grid.ny <= grid.max_columns);
        same_as_kdtree(&pts, &[], &[0.001], &[KnnQuery::knn(30), KnnQuery::radius(0.02, 30)]);
    }

    #[test]
    fn empty_overflowing_and_invalid_input() {
        let mut grid = GridIndex::new(3);
        grid.build(&[], 0.01).unwrap();
        let mut out = Neighbours::with_capacity(4);
        grid.neighbours(&Point::origin(), KnnQuery::knn(4), &mut out);
        assert!(out.is_empty() && grid.is_empty());
        assert!(matches!(grid.build(&random(4, 1, [1.0; 3]), 0.01), Err(Error::Capacity { .. })));
        let mut pts = random(3, 1, [1.0; 3]);
        assert!(matches!(grid.build(&pts, 0.0), Err(Error::InvalidConfig { .. })));
        pts[2].x = Real::NAN;
        assert!(matches!(grid.build(&pts, 0.01), Err(Error::NonFinite { .. })));
    }
}
