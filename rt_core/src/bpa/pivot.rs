//! The pivot (paper Sec. 4.3) and the front expansion loop that applies it (Sec. 4.1), plus the
//! re-activation of boundary edges when the radius grows (Sec. 4.6, multiple passes).

use super::ball::{COPLANAR_EPS, ball_center, is_compatible, points_coplanar, segment_distance};
use super::edges::EdgeKind;
use super::state::{Cand, Mesher};
use crate::mesh::TriMesh;
use crate::{Point, Real};

impl Mesher {
    /// Paper Sec. 4.3 "ball pivoting": rotate the ball of edge `e`'s triangle about `e` and return
    /// the first point it hits (smallest rotation angle whose ball is empty) and the new centre.
    ///
    /// Candidates are the points within 2ρ of the edge midpoint m (every ρ-ball through both ends
    /// lies inside that sphere). The angle θ is measured from `a = c_old − m` to `b = c_new − m`,
    /// counter-clockwise about the oriented edge direction, in [0, 2π) as in Open3D. Candidates
    /// lying in the triangle's plane on a segment from m that crosses the triangle's other two
    /// edges are skipped (they would fold the new triangle back onto the old one).
    ///
    /// The new centre is found as in the paper, on the circle γ of radius `ρ_e = sqrt(ρ² − |e|²/4)`
    /// about m in the plane ⊥ e: in the frame (u = a, w = v × u, v = e/|e|) a candidate at
    /// `d = p − m = (x, y, z)` is at distance ρ from `m + ρ_e (cos θ, sin θ, 0)` when
    /// `x cos θ + y sin θ = κ = (ρ_e² + |d|² − ρ²) / (2 ρ_e)`, i.e. `θ = φ ± α` with
    /// `φ = atan2(y, x)`, `cos α = κ / h`, `h² = x² + y²` (no solution: circumradius > ρ). Of the
    /// two, Open3D's `ComputeBallCenter` takes the one on the side of the triangle normal
    /// `∝ v × d = x w − y u` that agrees with the summed vertex normals: `+α` then, `−α` otherwise.
    /// This is the same centre with no division by the triangle's shape and no normalisation.
    ///
    /// Open3D scans candidates keeping the smallest angle whose ball is empty. The same choice is
    /// made here by collecting every candidate that has a ball and taking them smallest angle first
    /// until one passes the (costlier) fold-back and emptiness tests: usually the first, so one
    /// emptiness test per pivot. The angle itself is not needed: `key = 1 − cos θ` for `sin θ ≥ 0`
    /// and `3 + cos θ` otherwise increases with it (θ = 2π ↔ key 4, Open3D's initial bound, which
    /// is excluded).
    pub(super) fn find_candidate(&mut self, e: u32, radius: Real) -> Option<(u32, Point)> {
        let edge = *self.edges.get(e);
        let (src, tgt, opp) = (edge.src, edge.tgt, self.opposite(e));
        let old_center = self.tris[edge.tri0 as usize].center;
        let (ps, pt, po) = (self.pts[src as usize], self.pts[tgt as usize], self.pts[opp as usize]);
        let mp = Point::from((ps.coords + pt.coords) * 0.5);
        let e2 = (pt - ps).norm_squared();
        let rho2 = radius * radius - 0.25 * e2;
        if rho2.is_nan() || rho2 <= 0.0 {
            return None;
        }
        let rho = rho2.sqrt();
        let v = (pt - ps) / e2.sqrt();
        let a = old_center - mp;
        let u = (a - a.dot(&v) * v).normalize();
        let w = v.cross(&u);
        let s_ends = self.nrm[src as usize] + self.nrm[tgt as usize];
        let (su, sw) = (s_ends.dot(&u), s_ends.dot(&w));
        let (r2, inv_2rho) = (radius * radius, 0.5 / rho);
        // Every candidate (its ball touches `src`) and every point inside its ball lies within 2ρ
        // of `src`: Open3D's query at m within 2ρ sees the same ones (parallelogram law).
        let list = self.load_list(src);
        let mut cands = self.take_cands();
        cands.clear();

        // A side longer than 2ρ means a circumradius above ρ: no ball (margin for rounding).
        let side2 = 4.0 * r2 * (1.0 + 1e-9);
        // First the entries within reach of `tgt` too (about half), without a branch on the data:
        // every index is written, the ones that pass are kept.
        let mut near = std::mem::take(&mut self.near);
        let nl = self.list(list).len().min(near.capacity());
        near.clear();
        near.resize(nl, 0);
        let mut kept = 0;
        for &c in &self.list(list)[..nl] {
            near[kept] = c;
            let ok =
                (c != src) & (c != tgt) & (c != opp) & ((self.pts[c as usize] - pt).norm_squared() <= side2);
            kept += ok as usize;
        }
        near.truncate(kept);
        // Index of the smallest key, tracked while collecting (the usual winner).
        let mut first = 0;
        for &c in &near {
            let pc = self.pts[c as usize];
            let d = pc - mp;
            let (x, y, z) = (d.dot(&u), d.dot(&w), d.dot(&v));
            let h2 = x * x + y * y;
            // Open3D's degeneracy bound 16·area² = 4·|e|²·h² ≥ 1e-16 (h: distance to the edge).
            let abg = 4.0 * e2 * h2;
            if abg.is_nan() || abg < 1e-16 {
                continue;
            }
            let kappa = (rho2 + h2 + z * z - r2) * inv_2rho;
            let disc = h2 - kappa * kappa;
            if disc.is_nan() || disc < 0.0 {
                continue;
            }
            let sa = disc.sqrt();
            let nc = &self.nrm[c as usize];
            let side = x * (sw + nc.dot(&w)) - y * (su + nc.dot(&u));
            let sa = if side < 0.0 { -sa } else { sa };
            let inv_h2 = 1.0 / h2;
            let cos = ((x * kappa - y * sa) * inv_h2).clamp(-1.0, 1.0);
            let sin = (y * kappa + x * sa) * inv_h2;
            let key = if sin < 0.0 { 3.0 + cos } else { 1.0 - cos };
            // `<` also drops NaN.
            if key < 4.0 && cands.len() < cands.capacity() {
                let better = cands.get(first).is_none_or(|b| key < b.key || (key == b.key && c < b.index));
                if better {
                    first = cands.len();
                }
                cands.push(Cand { key, index: c, cos, sin });
            }
        }

        // Smallest key first: the minimum tracked above is usually taken; if it is not, the rest
        // are sorted once (by key, then index: a total order, so the same sequence as repeated
        // extraction of minima).
        let empty_r = radius - 1e-16;
        let empty_r2 = empty_r * empty_r;
        let mut found = None;
        let mut fold = FoldTest::new(&ps, &pt, &po, &mp);
        // The point that made the last tried ball non-empty: a ball at a nearby angle usually
        // contains it too, so it is tested first (the verdict does not depend on the order).
        let mut witness = None;
        // `None` while trying `first`; then the position in the sorted rest.
        let mut rest: Option<usize> = None;
        loop {
            let cand = match rest {
                None if cands.is_empty() => break,
                None => cands.swap_remove(first),
                Some(i) if i < cands.len() => cands[i],
                Some(_) => break,
            };
            let Cand { index: c, cos, sin, .. } = cand;
            let center = mp + rho * (cos * u + sin * w);
            let inside = |m: u32| {
                !((center - self.pts[m as usize]).norm_squared() >= empty_r2
                    || m == src
                    || m == tgt
                    || m == c)
            };
            if !fold.folds_back(&self.pts[c as usize]) {
                if witness.is_some_and(inside) {
                    // Not empty.
                } else if let Some(&m) = self.list(list).iter().find(|&&m| inside(m)) {
                    witness = Some(m);
                } else {
                    found = Some((c, center));
                    break;
                }
            }
            rest = match rest {
                None => {
                    cands.sort_unstable_by(|x, y| x.key.total_cmp(&y.key).then(x.index.cmp(&y.index)));
                    Some(0)
                }
                Some(i) => Some(i + 1),
            };
        }
        self.near = near;
        self.put_cands(cands);
        found
    }

    /// Marks `e` boundary and remembers it for the next radius.
    fn mark_border(&mut self, e: u32) {
        self.edges.get_mut(e).kind = EdgeKind::Border;
        if !self.front.push_border(e) {
            self.full = true;
        }
    }

    /// Paper Sec. 4.1 main loop: pivot every front edge until the front is empty. An edge whose
    /// ball hits nothing, hits an inner vertex, makes an incompatible triangle, or would join along
    /// a non-front edge becomes boundary; otherwise the triangle is added and its two new edges go
    /// to the front (Open3D's `ExpandTriangulation`, the paper's join and glue in one).
    pub(super) fn expand(&mut self, radius: Real, out: &mut TriMesh) {
        while !self.full {
            let Some(e) = self.front.pop() else { break };
            if self.edges.get(e).kind != EdgeKind::Front {
                continue;
            }
            let Some((c, center)) = self.find_candidate(e, radius) else {
                self.mark_border(e);
                continue;
            };
            let edge = *self.edges.get(e);
            let (s, t) = (edge.src, edge.tgt);
            let (pc, ps, pt) = (&self.pts[c as usize], &self.pts[s as usize], &self.pts[t as usize]);
            let (nc, ns, nt) = (&self.nrm[c as usize], &self.nrm[s as usize], &self.nrm[t as usize]);
            if self.is_inner(c) || !is_compatible([pc, ps, pt], [nc, ns, nt]) {
                self.mark_border(e);
                continue;
            }
            let not_front = |k: Option<EdgeKind>| k.is_some_and(|k| k != EdgeKind::Front);
            let (ecs, ect) = (self.edges.find(c, s), self.edges.find(c, t));
            let kind = |x: Option<u32>| x.map(|x| self.edges.get(x).kind);
            if not_front(kind(ecs)) || not_front(kind(ect)) {
                self.mark_border(e);
                continue;
            }
            // Edges (s,t), (t,c), (c,s); Open3D queues (c,s) then (c,t), so (c,t) is pivoted first.
            let Some(ids) =
                self.create_triangle([s, t, c], center, [Some(Some(e)), Some(ect), Some(ecs)], out)
            else {
                return;
            };
            for ne in [ids[2], ids[1]] {
                if self.edges.get(ne).kind == EdgeKind::Front && !self.front.push_front(ne) {
                    self.full = true;
                }
            }
        }
    }

    /// Paper Sec. 4.6: with the larger `radius`, a boundary edge whose triangle admits an empty
    /// ball of that radius becomes a front edge again (appended at the back of the front).
    ///
    /// The triangle keeps its old ball centre, from which the next pivot measures its angle, as
    /// Open3D does. The grid scan of the points within ρ of the new centre stops at the first one
    /// strictly inside that is not a vertex of the triangle.
    pub(super) fn reactivate_borders(&mut self, radius: Real) {
        let r2 = radius * radius;
        let mut keep = 0;
        for i in 0..self.front.border.len() {
            let e = self.front.border[i];
            let tri = self.tris[self.edges.get(e).tri0 as usize].v;
            let p = tri.map(|v| &self.pts[v as usize]);
            let n = tri.map(|v| &self.nrm[v as usize]);
            let mut reactivate = false;
            if let Some(center) = ball_center(p, n, radius) {
                reactivate =
                    self.grid.for_each_within(&center, radius, |m| tri.contains(&m.index) || m.dist2 >= r2);
            }
            if reactivate && self.front.push_back(e) {
                self.edges.get_mut(e).kind = EdgeKind::Front;
            } else {
                if reactivate {
                    self.full = true;
                }
                self.front.border[keep] = e;
                keep += 1;
            }
        }
        self.front.border.truncate(keep);
    }
}

/// Open3D's fold-back rejection of a pivot candidate p: p coplanar (signed test) with the old
/// triangle (s, t, o) and the segment from the edge midpoint m to p within 1e-12 of segment s–o
/// or t–o.
///
/// The two segment distances are skipped when they provably exceed the threshold: if q on
/// [m, p] is within ε of a segment lying in the triangle's plane, then q is within ε of the plane,
/// so its parameter is below ε/h (h: distance of p to the plane) and it is within ε·|p − m|/h of
/// m; so it cannot happen when m is farther than ε + ε·|p − m|/h from both segments. That is
/// checked first with a lower bound of m's distance to the segments, its distance to their lines
/// (`n_len / (2 · |o − s|)` and `n_len / (2 · |o − t|)`, m being the midpoint of s–t), and only if
/// that is not enough with the segment distances themselves.
struct FoldTest<'a> {
    s: &'a Point,
    t: &'a Point,
    o: &'a Point,
    m: &'a Point,
    /// |(t − s) × (o − s)|, to turn the triple product into h (computed on first need).
    n_len: Real,
    /// A lower bound of the distance from m to the segments s–o, t–o (computed with `n_len`).
    m_lower: Real,
    /// Distance from m to the nearer of the segments s–o, t–o (computed on first need).
    m_dist: Option<Real>,
}

impl<'a> FoldTest<'a> {
    fn new(s: &'a Point, t: &'a Point, o: &'a Point, m: &'a Point) -> Self {
        Self { s, t, o, m, n_len: 0.0, m_lower: 0.0, m_dist: None }
    }

    fn folds_back(&mut self, p: &Point) -> bool {
        if !points_coplanar(self.s, self.t, self.o, p) {
            return false;
        }
        let (s, t, o, m) = (self.s, self.t, self.o, self.m);
        if self.n_len == 0.0 {
            self.n_len = (t - s).cross(&(o - s)).norm();
            // Line distances (m is s–t's midpoint up to rounding: a 1e-3 relative margin).
            let longer = (o - s).norm_squared().max((o - t).norm_squared()).sqrt();
            self.m_lower = 0.999 * 0.5 * self.n_len / longer;
        }
        // |triple| = h · n_len; bound with a factor-2 margin for rounding.
        let triple = (self.t - self.s).dot(&(self.o - self.s).cross(&(p - self.s))).abs();
        let eps = COPLANAR_EPS;
        let bound = 2.0 * eps * (triple + (p - self.m).norm() * self.n_len);
        // `>=` is false for NaN, which falls through to the exact test.
        if self.m_lower * triple >= bound {
            return false;
        }
        let m_dist = *self
            .m_dist
            .get_or_insert_with(|| segment_distance(m, m, s, o).min(segment_distance(m, m, t, o)));
        if m_dist * triple >= bound {
            return false;
        }
        segment_distance(self.m, p, self.s, self.o) < eps || segment_distance(self.m, p, self.t, self.o) < eps
    }
}
