//! Nearest-neighbour index over the fixed model cloud P, for ICP's correspondence search.
//!
//! Why this structure: P never changes after the model is built, while Q is new every frame.
//! So the index is built once over P and queried with `x = T⁻¹ q` for every point q of Q —
//! nothing is built per frame. It is a uniform grid of cells of edge `cell_m` over P's bounding
//! box grown by the correspondence threshold; each cell stores the *exact* candidate set of P
//! points that can be the nearest neighbour of some point inside the cell:
//!
//!   C(c) = { p : d_min(p, c) ≤ min(D(c), τ) and, for each reference r, some x in c has
//!            ‖x − p‖ ≤ ‖x − r‖ },  D(c) = min_p' d_max(p', c),
//!
//! with d_min / d_max the smallest / largest distance from p to the cell box, τ the threshold
//! and the references the 8 points nearest the cell's centre. For any x in c, NN(x) ∈ C(c)
//! because d(x, NN) ≤ d(x, p*) ≤ D(c), d(x, NN) ≥ d_min(NN, c) and NN is at least as close to x
//! as every reference; a p with d_min > τ can never be a correspondence. The bisector test keeps
//! the sets to the few points whose Voronoi cells can reach c. Cells farther than τ from all of P are
//! empty, and a query outside the grid has no correspondence (the margin is ≥ τ).
//!
//! Bound: a query is one cell lookup plus at most `max_candidates` distance evaluations (a
//! config value). A cell whose exact set is larger keeps its `max_candidates` nearest (by d_min)
//! and is counted in [`IndexReport::truncated_cells`]: the bound always holds, exactness holds
//! wherever that count is zero (it is on voxel-downsampled backs at the default cell size).
//! Building is a one-time model cost: one nearest and one radius query on a kd-tree per cell.

mod batch;
mod cells;
mod hint;

use crate::cell_reach::cells_within_reach;
use crate::error::{Error, check_range};
use crate::kdtree::{KdTree, KnnQuery, Neighbours};
use crate::{Point, Real};
pub use batch::Nearest;
use cells::{CellTable, TILE, cell_slot, slot_cell};
pub use hint::Memo;
use std::sync::Arc;

/// Index parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IndexConfig {
    /// Cell edge (m); about P's voxel size keeps candidate sets small.
    pub cell_m: Real,
    /// Correspondence threshold τ (m): no correspondence is farther.
    pub max_distance_m: Real,
    /// Per-cell candidate cap: the per-query cost bound.
    pub max_candidates: usize,
    /// Cap on the grid's cell count (memory bound: 4 bytes per 64 cells, 136 per 64 cells
    /// near P, 4 per candidate).
    pub max_cells: usize,
}

impl Default for IndexConfig {
    fn default() -> Self {
        Self { cell_m: 0.005, max_distance_m: 0.025, max_candidates: 24, max_cells: 4_000_000 }
    }
}

impl IndexConfig {
    /// Checks every value, naming the key.
    pub fn validate(&self) -> Result<(), Error> {
        check_range("icp.index_cell_m", self.cell_m, 1e-3, 0.1, "1e-3..=0.1 m")?;
        check_range("icp.max_correspondence_m", self.max_distance_m, 1e-3, 0.2, "1e-3..=0.2 m")?;
        check_range("icp.index_max_candidates", self.max_candidates as f64, 1.0, 256.0, "1..=256")?;
        check_range("icp.index_max_cells", self.max_cells as f64, 1.0, 1e8, "1..=100000000")
    }
}

/// What building the index found.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct IndexReport {
    /// Cells in the grid.
    pub cells: usize,
    /// Cells with at least one candidate.
    pub nonempty_cells: usize,
    /// Candidate entries stored.
    pub candidates: usize,
    /// Largest candidate set kept.
    pub max_per_cell: usize,
    /// Cells whose exact set exceeded `max_candidates` (nearest kept).
    pub truncated_cells: usize,
}

/// The grid. Built once; queries never allocate. A clone shares the cells and candidates
/// (they never change after the build): the bands' refinement queries the ICP's own index
/// right after ICP's last pass, and one copy in the cache serves both.
#[derive(Debug, Clone)]
pub struct ModelIndex {
    origin: Point,
    inv_cell: Real,
    dims: [usize; 3],
    /// Each cell's candidate range ([`cells`]).
    cells: CellTable,
    /// Each cell's candidates, as indices into P (4 bytes an entry: a cell's list is usually
    /// within one cache line, and the cells of a tile share lines).
    cands: Arc<[u32]>,
    /// P in single precision, indexed like P: what the candidates' distances are computed
    /// from. A point is a candidate of ~35 cells; stored once (12 bytes a point, a back's P
    /// fits in the L2 cache) instead of with each entry, the index's memory is a quarter and
    /// the query is bound by memory latency. Single precision decides only which candidate is
    /// nearest (6e-8 m resolution at 1 m); the distance returned is recomputed in double
    /// precision by the caller. The fourth value is the point's safe radius ([`hint`]).
    pts: Arc<[[f32; 4]]>,
    /// Storage slots of the cells whose candidate sets were truncated, in order ([`hint`]).
    truncated: Arc<[u32]>,
    max_d2: Real,
    /// √`max_d2`.
    tau: Real,
    report: IndexReport,
}

/// The nearest candidate so far (index u32::MAX: none yet; P has fewer points) and the least
/// distance of the others offered ([`hint`]'s margin).
#[derive(Debug, Clone, Copy)]
struct Best {
    index: u32,
    d2: f32,
    second: f32,
}

impl Best {
    /// Takes candidate `i` at `p` if it is nearer to `q`, or as near with a smaller index: the
    /// least (distance, index) of the candidates below τ, whatever order they are offered in.
    #[inline]
    fn offer(&mut self, i: u32, p: &[f32; 4], q: &[f32; 3]) {
        let (dx, dy, dz) = (p[0] - q[0], p[1] - q[1], p[2] - q[2]);
        let d2 = dx * dx + dy * dy + dz * dz;
        if d2 < self.d2 || (d2 == self.d2 && self.index != u32::MAX && i < self.index) {
            if self.index != u32::MAX {
                self.second = self.second.min(self.d2);
            }
            self.index = i;
            self.d2 = d2;
        } else {
            self.second = self.second.min(d2);
        }
    }
}

/// Squared distance from `p` to the box [lo, lo + h]³ (0 inside).
#[inline]
pub fn box_dist2_min(p: &Point, lo: &Point, h: Real) -> Real {
    (0..3).map(|k| (lo[k] - p[k]).max(p[k] - (lo[k] + h)).max(0.0).powi(2)).sum()
}

/// How many of the points nearest a cell's centre serve as references in the bisector test.
const REFERENCES: usize = 8;

/// True when some point of the box [lo, lo + h]³ is at least as close to `p` as to `r`, i.e.
/// the half-space ‖x − p‖ ≤ ‖x − r‖ ⇔ 2x·(r − p) ≤ ‖r‖² − ‖p‖² meets the box (its minimum over
/// the box is at the corner chosen per axis by the sign of r − p). A p failing this for any r
/// is nearer to r everywhere in the cell and can never be the nearest neighbour there.
#[inline]
pub fn closer_somewhere(p: &Point, r: &Point, lo: &Point, h: Real) -> bool {
    let d = r - p;
    let mut lhs = 0.0;
    for k in 0..3 {
        let x = if d[k] > 0.0 { lo[k] } else { lo[k] + h };
        lhs += 2.0 * x * d[k];
    }
    lhs <= r.coords.norm_squared() - p.coords.norm_squared() + 1e-12
}

/// Squared distance from `p` to the farthest corner of the box [lo, lo + h]³.
#[inline]
pub fn box_dist2_max(p: &Point, lo: &Point, h: Real) -> Real {
    (0..3).map(|k| (p[k] - lo[k]).abs().max((lo[k] + h - p[k]).abs()).powi(2)).sum()
}

impl ModelIndex {
    /// Builds the index over `points` (P). Allocates: this is the construction phase.
    pub fn build(cfg: &IndexConfig, points: &[Point]) -> Result<Self, Error> {
        cfg.validate()?;
        if points.is_empty() {
            return Err(Error::Empty { what: "model cloud for the ICP index" });
        }
        let (lo, hi) = crate::cloud::bounds(points).ok_or(Error::Empty { what: "model cloud" })?;
        let (h, tau) = (cfg.cell_m, cfg.max_distance_m);
        let margin = tau + h;
        let origin = Point::new(lo.x - margin, lo.y - margin, lo.z - margin);
        // Cell counts rounded up to whole tiles.
        let dims = [0, 1, 2]
            .map(|k| ((((hi[k] - lo[k]) + 2.0 * margin) / h).ceil().max(1.0) as usize).div_ceil(TILE) * TILE);
        let cells = dims[0].saturating_mul(dims[1]).saturating_mul(dims[2]);
        if cells > cfg.max_cells {
            return Err(Error::Capacity {
                what: "ICP index cells (icp.index_max_cells)",
                got: cells,
                capacity: cfg.max_cells,
            });
        }
        let mut tree = KdTree::with_capacity(points.len());
        tree.build(points)?;
        let mut nb = Neighbours::with_capacity(1024);
        let mut offsets = Vec::with_capacity(cells + 1);
        let mut cands = Vec::new();
        let mut truncated = Vec::new();
        let mut rep = IndexReport { cells, ..Default::default() };
        let half_diag = 0.5 * h * (3.0 as Real).sqrt();
        let mut kept: Vec<(Real, u32)> = Vec::with_capacity(1024);
        // A point within τ + half the cell's diagonal of a cell's centre lies within that
        // distance per axis, so its own cell is within `reach` cells of this one: the cells
        // beyond reach of every point are skipped without a query (the query would find none).
        let reach = ((tau + half_diag) / h).ceil() as usize + 1;
        let near = cells_within_reach(points, &origin, h, dims, reach);
        // Cells in storage order: tile by tile, then within the tile (see `cell_slot`).
        for slot in 0..cells {
            let [ix, iy, iz] = slot_cell(slot, &dims);
            {
                {
                    offsets.push(cands.len() as u32);
                    if !near[(ix * dims[1] + iy) * dims[2] + iz] {
                        continue;
                    }
                    let cl = Point::new(
                        origin.x + ix as Real * h,
                        origin.y + iy as Real * h,
                        origin.z + iz as Real * h,
                    );
                    let centre = Point::new(cl.x + 0.5 * h, cl.y + 0.5 * h, cl.z + 0.5 * h);
                    // A cell farther than τ from all of P is empty: the nearest query need not look beyond.
                    let Some(n0) = tree.nearest(&centre, tau + half_diag, &mut nb) else { continue };
                    if n0.dist2.sqrt() - half_diag > tau {
                        continue;
                    }
                    let d_max = box_dist2_max(&points[n0.index as usize], &cl, h).sqrt();
                    let bound = d_max.min(tau);
                    tree.search(&centre, KnnQuery::radius(bound + half_diag, 1024), &mut nb);
                    let overflowed = nb.overflowed > 0;
                    // Tighten D(c) with every point found.
                    let d_cell = nb
                        .as_slice()
                        .iter()
                        .map(|n| box_dist2_max(&points[n.index as usize], &cl, h))
                        .fold(d_max * d_max, Real::min);
                    let limit2 = d_cell.min(tau * tau);
                    // The points nearest the centre are the references of the bisector test.
                    let refs = &nb.as_slice()[..nb.len().min(REFERENCES)];
                    kept.clear();
                    for n in nb.as_slice() {
                        let p = points[n.index as usize];
                        let dmin2 = box_dist2_min(&p, &cl, h);
                        if dmin2 <= limit2
                            && refs.iter().all(|r| closer_somewhere(&p, &points[r.index as usize], &cl, h))
                        {
                            kept.push((dmin2, n.index));
                        }
                    }
                    if overflowed && kept.len() <= cfg.max_candidates {
                        rep.truncated_cells += 1; // the radius query itself was cut short
                        truncated.push(slot as u32);
                    }
                    if kept.len() > cfg.max_candidates {
                        rep.truncated_cells += 1;
                        truncated.push(slot as u32);
                        kept.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
                        kept.truncate(cfg.max_candidates);
                    }
                    if !kept.is_empty() {
                        rep.nonempty_cells += 1;
                        rep.max_per_cell = rep.max_per_cell.max(kept.len());
                        cands.extend(kept.iter().map(|k| k.1));
                    }
                }
            }
        }
        offsets.push(cands.len() as u32);
        rep.candidates = cands.len();
        Ok(Self {
            origin,
            inv_cell: 1.0 / h,
            dims,
            cells: CellTable::from_offsets(&offsets)?,
            cands: cands.into(),
            pts: points
                .iter()
                .zip(hint::safe_radii(points, &tree, tau))
                .map(|(p, r)| [p.x as f32, p.y as f32, p.z as f32, r])
                .collect(),
            truncated: truncated.into(),
            max_d2: tau * tau,
            tau: (tau * tau).sqrt(),
            report: rep,
        })
    }

    /// The correspondence threshold τ it was built with (m).
    pub fn max_distance_m(&self) -> Real {
        self.tau
    }

    /// What the build found.
    pub fn report(&self) -> &IndexReport {
        &self.report
    }

    /// The nearest model point to `x` within the threshold: (index into P, squared distance).
    /// At most one cell lookup and `max_candidates` distance evaluations.
    #[inline]
    pub fn nearest(&self, x: &Point) -> Option<(u32, Real)> {
        self.nearest_with_point(x).map(|(i, p)| (i, (p - x).norm_squared()))
    }

    /// As [`ModelIndex::nearest`], also returning the stored (single precision) position of
    /// the model point, so a caller needs no second memory access into P.
    #[inline]
    pub fn nearest_with_point(&self, x: &Point) -> Option<(u32, Point)> {
        let (a, b) = self.range_of(x);
        let q = [x.x as f32, x.y as f32, x.z as f32];
        let mut best = self.no_best();
        for &i in &self.cands[a..b] {
            best.offer(i, &self.pts[i as usize], &q);
        }
        self.found(&best)
    }

    /// The candidate range [a, b) of the cell holding `x` (empty outside the grid).
    #[inline]
    fn range_of(&self, x: &Point) -> (usize, usize) {
        self.cell_of(x).map_or((0, 0), |c| self.cells.range(c))
    }

    /// The search's start: nothing found, nothing at or beyond τ accepted.
    #[inline]
    fn no_best(&self) -> Best {
        Best { index: u32::MAX, d2: self.max_d2 as f32, second: f32::INFINITY }
    }

    /// The model point `best` names, at its stored position.
    #[inline]
    fn found(&self, best: &Best) -> Option<(u32, Point)> {
        (best.index != u32::MAX).then(|| (best.index, self.stored(best.index)))
    }

    /// Model point `i` as stored (single precision).
    #[inline]
    fn stored(&self, i: u32) -> Point {
        let p = &self.pts[i as usize];
        Point::new(p[0] as Real, p[1] as Real, p[2] as Real)
    }

    /// The storage slot of the cell holding `x`, or None outside the grid (or NaN).
    #[inline]
    fn cell_of(&self, x: &Point) -> Option<usize> {
        let fx = (x.x - self.origin.x) * self.inv_cell;
        let fy = (x.y - self.origin.y) * self.inv_cell;
        let fz = (x.z - self.origin.z) * self.inv_cell;
        // `!(f >= 0)` also rejects NaN.
        if !(fx >= 0.0 && fy >= 0.0 && fz >= 0.0) {
            return None;
        }
        let (ix, iy, iz) = (fx as usize, fy as usize, fz as usize);
        if ix >= self.dims[0] || iy >= self.dims[1] || iz >= self.dims[2] {
            return None;
        }
        Some(cell_slot(ix, iy, iz, &self.dims))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Vector;

    fn lcg(s: &mut u64) -> Real {
        *s = s.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        ((*s >> 11) as Real) / ((1u64 << 53) as Real)
    }

    fn brute(p: &[Point], x: &Point, tau: Real) -> Option<(u32, Real)> {
        let mut best: Option<(u32, Real)> = None;
        for (i, q) in p.iter().enumerate() {
            let d2 = (q - x).norm_squared();
            if d2 <= tau * tau && best.is_none_or(|b| d2 < b.1) {
                best = Some((i as u32, d2));
            }
        }
        best
    }

    #[test]
    fn nearest_is_exact_on_a_bumpy_sheet() {
        let mut s = 9;
        let p: Vec<Point> = (0..4000)
            .map(|_| {
                let (x, y) = (lcg(&mut s) * 0.3, lcg(&mut s) * 0.3);
                Point::new(x, y, 1.0 + 0.02 * (20.0 * x).sin() * (15.0 * y).cos())
            })
            .collect();
        let idx = ModelIndex::build(&IndexConfig { max_candidates: 256, ..Default::default() }, &p).unwrap();
        assert_eq!(idx.report().truncated_cells, 0);
        for _ in 0..5000 {
            let x =
                Point::new(lcg(&mut s) * 0.36 - 0.03, lcg(&mut s) * 0.36 - 0.03, 0.96 + lcg(&mut s) * 0.08);
            let got = idx.nearest(&x);
            let want = brute(&p, &x, 0.025);
            assert_eq!(got.map(|g| g.0), want.map(|w| w.0), "at {x:?}");
            let with_point = idx.nearest_with_point(&x);
            assert_eq!(with_point.map(|g| g.0), want.map(|w| w.0));
            if let Some((i, q)) = with_point {
                assert!((q - p[i as usize]).norm() < 1e-6, "stored position of {i}");
            }
        }
    }

    /// The batch with memos of earlier passes (the points not moved, moved a little, moved a
    /// lot) gives the single query's answer bit for bit, on an exact index and on a truncated
    /// one; and mostly takes the answers known.
    #[test]
    fn hinted_batches_answer_as_single_queries() {
        let mut s = 21;
        let mut p: Vec<Point> = (0..3000)
            .map(|_| {
                let (x, y) = (lcg(&mut s) * 0.2, lcg(&mut s) * 0.2);
                Point::new(x, y, 1.0 + 0.02 * (20.0 * x).sin() * (15.0 * y).cos())
            })
            .collect();
        // Exact ties: a duplicate and a pair symmetric about a query point.
        p.push(p[0]);
        p.push(Point::new(0.1, 0.1, 1.0));
        p.push(Point::new(0.104, 0.1, 1.0));
        for cap in [256, 4] {
            let idx =
                ModelIndex::build(&IndexConfig { max_candidates: cap, ..Default::default() }, &p).unwrap();
            assert_eq!(idx.report().truncated_cells > 0, cap == 4);
            let mut xs: Vec<Point> = (0..4000)
                .map(|_| {
                    Point::new(
                        lcg(&mut s) * 0.24 - 0.02,
                        lcg(&mut s) * 0.24 - 0.02,
                        0.97 + lcg(&mut s) * 0.06,
                    )
                })
                .collect();
            for q in p.iter().take(2000) {
                let d = Vector::new(lcg(&mut s) - 0.5, lcg(&mut s) - 0.5, lcg(&mut s) - 0.5);
                xs.push(q + 1e-3 * d);
            }
            xs.push(Point::new(0.102, 0.1, 1.0));
            xs.push(p[0]);
            let want: Vec<_> = xs.iter().map(|x| idx.nearest_with_point(x)).collect();
            // The true answers as hints are mostly taken without a search (else the test
            // would not exercise the shortcut).
            let sure = xs
                .iter()
                .zip(&want)
                .filter(|(x, w)| w.is_some_and(|w| idx.is_surely_nearest(x, w.0)))
                .count();
            assert!(cap == 4 || sure * 10 > xs.len(), "{sure} of {}", xs.len());
            // A pass without memos, then passes over the same points moved a little, by more
            // and not at all, reusing them: every pass answers as the single queries.
            let mut memo = Vec::with_capacity(xs.len());
            let mut out = Vec::with_capacity(xs.len());
            for (pass, step) in [0.0, 2e-4, 0.0, 1e-3, 3e-5, 4e-3].into_iter().enumerate() {
                let moved: Vec<Point> = xs
                    .iter()
                    .enumerate()
                    .map(|(k, x)| x + step * Vector::new((k % 7) as Real - 3.0, 1.0, -0.5) / 3.0)
                    .collect();
                let known =
                    moved.iter().zip(&memo).filter(|(x, m)| idx.memo_holds(m, x, idx.cell_of(x))).count();
                idx.nearest_batch(moved.iter().map(|x| Some(*x)), &mut memo, pass > 0, &mut out);
                assert_eq!((out.len(), memo.len()), (xs.len(), xs.len()));
                for (x, o) in moved.iter().zip(&out) {
                    let want =
                        idx.nearest_with_point(x).map(|(i, q)| (i, q, (q - x).norm_squared().to_bits()));
                    assert_eq!(o.get().map(|g| (g.0, g.1, g.2.to_bits())), want, "pass {pass} at {x:?}");
                }
                // Small moves from the first pass (and none) mostly keep the answer known.
                assert!(
                    !(1..=2).contains(&pass) || known * 3 > xs.len(),
                    "pass {pass}: {known} of {}",
                    xs.len()
                );
            }
        }
    }

    #[test]
    fn far_nan_and_outside_queries_have_no_neighbour() {
        let p = vec![Point::new(0.0, 0.0, 1.0), Point::new(0.01, 0.0, 1.0)];
        let idx = ModelIndex::build(&IndexConfig::default(), &p).unwrap();
        assert!(idx.nearest(&Point::new(0.0, 0.0, 1.03)).is_none());
        assert!(idx.nearest(&Point::new(Real::NAN, 0.0, 1.0)).is_none());
        assert!(idx.nearest(&Point::new(5.0, 0.0, 1.0)).is_none());
        assert_eq!(idx.nearest(&Point::new(0.004, 0.0, 1.0)).map(|n| n.0), Some(0));
    }

    #[test]
    fn the_candidate_cap_bounds_every_cell_and_is_reported() {
        let mut s = 4;
        let p: Vec<Point> = (0..3000)
            .map(|_| Point::new(lcg(&mut s) * 0.05, lcg(&mut s) * 0.05, lcg(&mut s) * 0.05))
            .collect();
        let idx = ModelIndex::build(&IndexConfig { max_candidates: 4, ..Default::default() }, &p).unwrap();
        assert!(idx.report().max_per_cell <= 4);
        assert!(idx.report().truncated_cells > 0);
    }

    #[test]
    fn bad_config_and_empty_input_are_errors() {
        let p = [Point::origin()];
        assert!(matches!(
            ModelIndex::build(&IndexConfig { cell_m: 0.0, ..Default::default() }, &p),
            Err(Error::InvalidConfig { key: "icp.index_cell_m", .. })
        ));
        assert!(matches!(ModelIndex::build(&IndexConfig::default(), &[]), Err(Error::Empty { .. })));
        let huge = [Point::origin(), Point::new(100.0, 100.0, 100.0)];
        assert!(matches!(ModelIndex::build(&IndexConfig::default(), &huge), Err(Error::Capacity { .. })));
    }
}
