//! k-d tree over a fixed point set, with k-nearest and radius queries into caller-owned buffers.
//!
//! Written here rather than taken from a crate: the kd-tree crates on crates.io (kiddo, kdtree)
//! allocate when building and return `Vec`s from their k-nearest queries, and the tracker reuses
//! this index on its real-time path. Storage (nodes, permutation, a copy of the points in leaf
//! order) is sized once by [`KdTree::with_capacity`]; `build` and every query allocate nothing.
//!
//! Cost: `build` is O(N log N) (median split by `select_nth_unstable`). A query visits at most
//! `max_leaves` leaves of `LEAF_SIZE` points when a cap is given ([`KnnQuery::max_leaves`]), so its
//! cost is bounded by `max_leaves × LEAF_SIZE` distance evaluations plus the tree depth; without a
//! cap it is exact (O(log N) expected for well-spread points).

use crate::error::Error;
use crate::{Point, Real};

/// Points per leaf: small enough that a leaf scan is cheap, large enough to keep the tree shallow.
pub const LEAF_SIZE: usize = 12;

#[derive(Debug, Clone, Copy, Default)]
struct Node {
    /// Leaf: first index into `order`; inner: split value.
    split: Real,
    /// Inner: axis 0..3; leaf: 3.
    axis: u8,
    /// Leaf: [start, end) into `order`; inner: children node indices.
    a: u32,
    b: u32,
}

/// A neighbour found by a query: squared distance and the point's index in the built set.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Neighbour {
    /// Squared Euclidean distance to the query point (m²).
    pub dist2: Real,
    /// Index of the point in the slice given to [`KdTree::build`].
    pub index: u32,
}

/// Fixed-capacity result buffer of a query: keeps the nearest `limit` neighbours seen so far.
///
/// A binary max-heap on squared distance while the query runs, sorted nearest-first by
/// [`Neighbours::sort`] afterwards. Allocated once; queries only overwrite it.
#[derive(Debug, Clone)]
pub struct Neighbours {
    items: Vec<Neighbour>,
    limit: usize,
    /// How many candidates within the search radius were dropped because `limit` was reached.
    pub overflowed: usize,
    /// Candidate area of the column grid's threshold search (fixed length, sized here).
    pub(crate) scratch: Vec<Neighbour>,
    /// The grid's guess of the next query's squared k-th distance, from the previous query
    /// (0: none). Only a speed hint: any value gives the exact answer.
    pub(crate) hint: Real,
}

impl Neighbours {
    /// A buffer for at most `capacity` neighbours.
    pub fn with_capacity(capacity: usize) -> Self {
        let scratch = vec![Neighbour { dist2: 0.0, index: 0 }; 4 * capacity + 32];
        Self { items: Vec::with_capacity(capacity), limit: capacity, overflowed: 0, scratch, hint: 0.0 }
    }

    pub(crate) fn reset(&mut self, limit: usize) {
        self.items.clear();
        self.limit = limit.min(self.items.capacity());
        self.overflowed = 0;
    }

    /// Found neighbours: sorted nearest-first after a query, in any order after a
    /// [`NeighbourIndex::neighbour_set`] query.
    pub fn as_slice(&self) -> &[Neighbour] {
        &self.items
    }

    /// Number of neighbours held.
    pub fn len(&self) -> usize {
        self.items.len()
    }

    /// True when nothing was found.
    pub fn is_empty(&self) -> bool {
        self.items.is_empty()
    }

    /// Squared distance a candidate must beat to enter the buffer.
    #[inline]
    pub(crate) fn worst(&self, r2: Real) -> Real {
        if self.items.len() < self.limit { r2 } else { self.items[0].dist2.min(r2) }
    }

    /// Inserts `n` if it is nearer (by distance, then index) than the worst one held.
    #[inline]
    pub(crate) fn offer(&mut self, n: Neighbour) {
        if self.items.len() < self.limit {
            self.items.push(n);
            let last = self.items.len() - 1;
            sift_up(&mut self.items, last);
        } else {
            self.overflowed += 1;
            if self.limit > 0 && worse(&self.items[0], &n) {
                self.items[0] = n;
                sift_down(&mut self.items, 0);
            }
        }
    }

    /// Sets the result to the `limit` nearest of the grid's `n` scratch candidates (all of them
    /// when fewer), in no particular order; returns the k-th squared distance when there are k.
    pub(crate) fn take_nearest(&mut self, n: usize) -> Option<Real> {
        let cand = &mut self.scratch[..n];
        let k = self.limit;
        self.items.clear();
        if n > k && k > 0 {
            cand.select_nth_unstable_by(k - 1, by_distance_then_index);
            self.overflowed += n - k;
        }
        self.items.extend_from_slice(&cand[..n.min(k)]);
        (n >= k && k > 0).then(|| self.items.iter().fold(0.0, |m: Real, c| m.max(c.dist2)))
    }

    /// Current result limit (k).
    pub(crate) fn limit(&self) -> usize {
        self.limit
    }

    /// Sorts nearest-first (ties by index, for deterministic output).
    pub fn sort(&mut self) {
        self.items.sort_unstable_by(by_distance_then_index);
    }
}

/// The result order: nearer first, ties by index.
#[inline]
fn by_distance_then_index(a: &Neighbour, b: &Neighbour) -> std::cmp::Ordering {
    a.dist2.total_cmp(&b.dist2).then(a.index.cmp(&b.index))
}

/// Total order used by the heap: farther is worse; at equal distance the higher index is worse.
#[inline]
fn worse(a: &Neighbour, b: &Neighbour) -> bool {
    a.dist2 > b.dist2 || (a.dist2 == b.dist2 && a.index > b.index)
}

fn sift_up(h: &mut [Neighbour], mut i: usize) {
    while i > 0 {
        let p = (i - 1) / 2;
        if !worse(&h[i], &h[p]) {
            break;
        }
        h.swap(p, i);
        i = p;
    }
}

fn sift_down(h: &mut [Neighbour], mut i: usize) {
    loop {
        let (l, r) = (2 * i + 1, 2 * i + 2);
        let mut m = i;
        if l < h.len() && worse(&h[l], &h[m]) {
            m = l;
        }
        if r < h.len() && worse(&h[r], &h[m]) {
            m = r;
        }
        if m == i {
            break;
        }
        h.swap(i, m);
        i = m;
    }
}

/// Parameters of one query.
#[derive(Debug, Clone, Copy)]
pub struct KnnQuery {
    /// Keep at most this many neighbours (the nearest ones).
    pub k: usize,
    /// Only neighbours with distance ≤ radius count (`Real::INFINITY` for plain kNN).
    pub radius: Real,
    /// Visit at most this many leaves (`usize::MAX` for an exact search).
    pub max_leaves: usize,
}

impl KnnQuery {
    /// Exact k nearest neighbours.
    pub fn knn(k: usize) -> Self {
        Self { k, radius: Real::INFINITY, max_leaves: usize::MAX }
    }

    /// Exact search of the at most `max` nearest neighbours within `radius`.
    pub fn radius(radius: Real, max: usize) -> Self {
        Self { k: max, radius, max_leaves: usize::MAX }
    }
}

/// What a query did: whether the leaf cap cut it short.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct QueryReport {
    /// Leaves scanned.
    pub leaves: usize,
    /// True when `max_leaves` stopped the search before it was exact.
    pub capped: bool,
}

/// An exact neighbour index over a built point set: lets the normal estimator run on the kd-tree
/// or on the faster column grid ([`crate::grid_index::GridIndex`]) with identical results.
pub trait NeighbourIndex {
    /// Number of points indexed (the estimator checks it against its point slice).
    fn indexed(&self) -> usize;
    /// Neighbours of `q` per `query` into `out`, sorted by (distance, index) as [`KdTree::search`].
    fn neighbours(&self, q: &Point, query: KnnQuery, out: &mut Neighbours);
    /// The same neighbours in any order: for callers that only need the set (PCA), so an index
    /// may skip the final sort.
    fn neighbour_set(&self, q: &Point, query: KnnQuery, out: &mut Neighbours) {
        self.neighbours(q, query, out);
    }
}

impl NeighbourIndex for KdTree {
    fn indexed(&self) -> usize {
        self.len()
    }

    fn neighbours(&self, q: &Point, query: KnnQuery, out: &mut Neighbours) {
        self.search(q, query, out);
    }
}

/// The tree. Build once per point set; query many times.
#[derive(Debug, Clone)]
pub struct KdTree {
    nodes: Vec<Node>,
    order: Vec<u32>,
    /// Points copied in leaf order, so a leaf scan reads contiguous memory.
    leaf_points: Vec<Point>,
    capacity: usize,
}

impl KdTree {
    /// Sizes every buffer for up to `capacity` points.
    pub fn with_capacity(capacity: usize) -> Self {
        let leaves = capacity.div_ceil(LEAF_SIZE).max(1);
        Self {
            nodes: Vec::with_capacity(2 * leaves + 1),
            order: Vec::with_capacity(capacity),
            leaf_points: Vec::with_capacity(capacity),
            capacity,
        }
    }

    /// Number of points indexed.
    pub fn len(&self) -> usize {
        self.order.len()
    }

    /// True when no point is indexed.
    pub fn is_empty(&self) -> bool {
        self.order.is_empty()
    }

    /// Indexes `points` (non-finite points must have been removed by the caller).
    pub fn build(&mut self, points: &[Point]) -> Result<(), Error> {
        if points.len() > self.capacity {
            return Err(Error::Capacity {
                what: "kd-tree points",
                got: points.len(),
                capacity: self.capacity,
            });
        }
        if !points.iter().all(crate::cloud::is_finite) {
            return Err(Error::NonFinite { what: "kd-tree input point" });
        }
        self.nodes.clear();
        self.order.clear();
        self.order.extend(0..points.len() as u32);
        self.leaf_points.clear();
        if points.is_empty() {
            return Ok(());
        }
        let mut depth = 0;
        self.build_node(points, 0, points.len(), 0, &mut depth);
        debug_assert!(depth < 60, "kd-tree depth {depth} exceeds the query stack");
        self.leaf_points.extend(self.order.iter().map(|&i| points[i as usize]));
        Ok(())
    }

    fn build_node(&mut self, pts: &[Point], lo: usize, hi: usize, level: usize, depth: &mut usize) -> u32 {
        *depth = (*depth).max(level);
        let id = self.nodes.len() as u32;
        self.nodes.push(Node::default());
        if hi - lo <= LEAF_SIZE {
            self.nodes[id as usize] = Node { split: 0.0, axis: 3, a: lo as u32, b: hi as u32 };
            return id;
        }
        // Split the widest axis at the median (sliding-midpoint would be faster on skewed data;
        // the median keeps the depth ≤ log2(N / LEAF_SIZE) + 1, which the bound relies on).
        let idx = &mut self.order[lo..hi];
        let (mut mn, mut mx) = ([Real::INFINITY; 3], [Real::NEG_INFINITY; 3]);
        for &i in idx.iter() {
            let p = &pts[i as usize];
            for k in 0..3 {
                mn[k] = mn[k].min(p[k]);
                mx[k] = mx[k].max(p[k]);
            }
        }
        let axis = (0..3).max_by(|&a, &b| (mx[a] - mn[a]).total_cmp(&(mx[b] - mn[b]))).unwrap_or(0);
        let mid = idx.len() / 2;
        idx.select_nth_unstable_by(mid, |&a, &b| pts[a as usize][axis].total_cmp(&pts[b as usize][axis]));
        let split = pts[idx[mid] as usize][axis];
        let left = self.build_node(pts, lo, lo + mid, level + 1, depth);
        let right = self.build_node(pts, lo + mid, hi, level + 1, depth);
        self.nodes[id as usize] = Node { split, axis: axis as u8, a: left, b: right };
        id
    }

    /// Nearest neighbours of `q` per `query`, written into `out` sorted nearest-first.
    ///
    /// Ties in distance are broken by index so results do not depend on traversal order.
    pub fn search(&self, q: &Point, query: KnnQuery, out: &mut Neighbours) -> QueryReport {
        out.reset(query.k);
        let mut rep = QueryReport::default();
        if self.nodes.is_empty() || query.k == 0 {
            return rep;
        }
        let r2 = if query.radius.is_finite() { query.radius * query.radius } else { Real::INFINITY };
        // Depth-first with a fixed-size stack on the call stack: the tree depth is bounded by
        // log2(capacity / LEAF_SIZE) + 2 ≤ 64 for any capacity that fits in memory.
        let mut stack = [(0u32, 0.0 as Real); 64];
        let mut sp = 1;
        while sp > 0 {
            sp -= 1;
            let (node_id, bound) = stack[sp];
            if bound > out.worst(r2) {
                continue;
            }
            let node = self.nodes[node_id as usize];
            if node.axis == 3 {
                if rep.leaves >= query.max_leaves {
                    rep.capped = true;
                    break;
                }
                rep.leaves += 1;
                for j in node.a as usize..node.b as usize {
                    let d2 = (self.leaf_points[j] - q).norm_squared();
                    if d2 <= r2 {
                        out.offer(Neighbour { dist2: d2, index: self.order[j] });
                    }
                }
                continue;
            }
            let diff = q[node.axis as usize] - node.split;
            let (near, far) = if diff < 0.0 { (node.a, node.b) } else { (node.b, node.a) };
            // Push far first so near is explored first.
            let far_bound = bound.max(diff * diff);
            if sp + 2 <= stack.len() {
                stack[sp] = (far, far_bound);
                stack[sp + 1] = (near, bound);
                sp += 2;
            }
        }
        out.sort();
        rep
    }

    /// The single nearest point within `radius`, if any.
    pub fn nearest(&self, q: &Point, radius: Real, out: &mut Neighbours) -> Option<Neighbour> {
        self.search(q, KnnQuery { k: 1, radius, max_leaves: usize::MAX }, out);
        out.as_slice().first().copied()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn lcg(seed: &mut u64) -> Real {
        *seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        ((*seed >> 11) as Real) / ((1u64 << 53) as Real)
    }

    fn cloud(n: usize, seed: u64) -> Vec<Point> {
        let mut s = seed;
        (0..n).map(|_| Point::new(lcg(&mut s), lcg(&mut s), lcg(&mut s) * 0.1)).collect()
    }

    fn brute(pts: &[Point], q: &Point, k: usize, r: Real) -> Vec<Neighbour> {
        let mut v: Vec<Neighbour> = pts
            .iter()
            .enumerate()
            .map(|(i, p)| Neighbour { dist2: (p - q).norm_squared(), index: i as u32 })
            .filter(|n| n.dist2 <= r * r)
            .collect();
        v.sort_by(|a, b| a.dist2.total_cmp(&b.dist2).then(a.index.cmp(&b.index)));
        v.truncate(k);
        v
    }

    #[test]
    fn knn_and_radius_match_brute_force() {
        let pts = cloud(3000, 7);
        let mut tree = KdTree::with_capacity(4000);
        tree.build(&pts).unwrap();
        let mut out = Neighbours::with_capacity(64);
        let queries = cloud(200, 99);
        for q in &queries {
            tree.search(q, KnnQuery::knn(30), &mut out);
            assert_eq!(out.as_slice(), brute(&pts, q, 30, Real::INFINITY).as_slice());
            tree.search(q, KnnQuery::radius(0.05, 64), &mut out);
            assert_eq!(out.as_slice(), brute(&pts, q, 64, 0.05).as_slice());
        }
    }

    #[test]
    fn duplicates_and_ties_are_deterministic() {
        let mut pts = vec![Point::new(0.0, 0.0, 0.0); 40];
        pts.extend(cloud(100, 3));
        let mut tree = KdTree::with_capacity(pts.len());
        tree.build(&pts).unwrap();
        let mut out = Neighbours::with_capacity(10);
        tree.search(&Point::origin(), KnnQuery::knn(10), &mut out);
        let idx: Vec<u32> = out.as_slice().iter().map(|n| n.index).collect();
        assert_eq!(idx, (0..10).collect::<Vec<u32>>());
    }

    #[test]
    fn leaf_cap_bounds_the_work_and_is_reported() {
        let pts = cloud(5000, 11);
        let mut tree = KdTree::with_capacity(pts.len());
        tree.build(&pts).unwrap();
        let mut out = Neighbours::with_capacity(30);
        let rep = tree.search(
            &Point::new(0.5, 0.5, 0.05),
            KnnQuery { k: 30, radius: Real::INFINITY, max_leaves: 2 },
            &mut out,
        );
        assert!(rep.leaves <= 2);
        assert!(rep.capped);
        assert!(!out.is_empty());
    }

    #[test]
    fn rejects_overflow_and_nan() {
        let mut tree = KdTree::with_capacity(3);
        assert!(matches!(tree.build(&cloud(4, 1)), Err(Error::Capacity { .. })));
        let mut pts = cloud(3, 1);
        pts[1].y = Real::NAN;
        assert!(matches!(tree.build(&pts), Err(Error::NonFinite { .. })));
    }
}
