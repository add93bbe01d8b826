//! Seed triangle selection (paper Sec. 4.4): scan the orphan vertices in input order, and for the
//! first one that has two orphan neighbours forming a compatible triangle with an empty ρ-ball,
//! start a new front there.

use super::ball::{ball_center, is_compatible};
use super::edges::EdgeKind;
use super::grid::Hit;
use super::lists::List;
use super::state::Mesher;
use crate::mesh::TriMesh;
use crate::{Point, Real};

impl Mesher {
    /// Paper Sec. 4.4 seed test for `(v0, v1, v2)` against the neighbours in `self.nb` (all points
    /// within 2ρ of `v0`, which contain every ρ-ball through `v0`): compatible normals, no inner
    /// edge among the two that would be shared, a ρ-ball exists and no other point lies inside it.
    ///
    /// `witness` is a point found inside an earlier ball at the same `v0`, tried first (a ball
    /// through nearby points often contains it too); it is replaced by the one found here.
    fn try_triangle_seed(
        &self,
        v: [u32; 3],
        list: List,
        radius: Real,
        witness: &mut Option<u32>,
    ) -> Option<Point> {
        let p = v.map(|i| &self.pts[i as usize]);
        let n = v.map(|i| &self.nrm[i as usize]);
        // All tests must pass, so the cheapest go first: a side longer than 2ρ has no ρ-ball (the
        // other two sides are within 2ρ by the list), and an orphan has no edge to be inner.
        if (p[1] - p[2]).norm_squared() > 4.0 * radius * radius * (1.0 + 1e-9) {
            return None;
        }
        if !is_compatible(p, n) {
            return None;
        }
        if !self.is_orphan(v[2])
            && (self.link_kind(v[0], v[2]) == Some(EdgeKind::Inner)
                || self.link_kind(v[1], v[2]) == Some(EdgeKind::Inner))
        {
            return None;
        }
        let center = ball_center(p, n, radius)?;
        let r = radius - 1e-16;
        let r2 = r * r;
        let inside = |m: u32| !((center - self.pts[m as usize]).norm_squared() >= r2 || v.contains(&m));
        if witness.is_some_and(inside) {
            return None;
        }
        match self.list(list).iter().find(|&&m| inside(m)) {
            Some(&m) => {
                *witness = Some(m);
                None
            }
            None => Some(center),
        }
    }

    /// Open3D's `TrySeed` for orphan `v`: pairs of orphan neighbours in nearest-first order, the
    /// first pair that passes [`Mesher::try_triangle_seed`] per first neighbour; the triangle is
    /// created and its three edges are pushed to the front. True when a seed was placed.
    fn try_seed(&mut self, v: u32, radius: Real, out: &mut TriMesh) -> bool {
        let list = self.load_list(v);
        if self.list(list).len() < 3 {
            return false;
        }
        // The orphan neighbours (none becomes a vertex during the search), nearest first with ties
        // by index: the order in which Open3D's kd-tree returns them and so in which its seed
        // search tries them. Only they are sorted, in the query buffer (free here).
        let mut orphans = std::mem::take(&mut self.orphans);
        orphans.clear();
        orphans.extend(self.list(list).iter().copied().filter(|&n| n != v && self.is_orphan(n)));
        let p = self.pts[v as usize];
        self.nb.clear();
        self.nb.extend(
            orphans.iter().map(|&n| Hit { dist2: (self.pts[n as usize] - p).norm_squared(), index: n }),
        );
        self.nb.sort_unstable_by(|a, b| a.dist2.total_cmp(&b.dist2).then(a.index.cmp(&b.index)));
        for (o, h) in orphans.iter_mut().zip(&self.nb) {
            *o = h.index;
        }
        let mut seed = None;
        let mut witness = None;
        'outer: for (i0, &n0) in orphans.iter().enumerate() {
            for &n1 in &orphans[i0 + 1..] {
                if let Some(c) = self.try_triangle_seed([v, n0, n1], list, radius, &mut witness) {
                    // The three edges must be absent or front (they are: all three are orphans).
                    let ok = [(v, n1), (n0, n1), (v, n0)]
                        .iter()
                        .all(|&(a, b)| self.link_kind(a, b).is_none_or(|k| k == EdgeKind::Front));
                    if ok {
                        seed = Some((n0, n1, c));
                        break 'outer;
                    }
                    // Open3D moves on to the next first neighbour here.
                    continue 'outer;
                }
            }
        }
        self.orphans = orphans;
        let Some((n0, n1, center)) = seed else { return false };
        // Edges (v,n0), (n0,n1), (n1,v); Open3D queues (v,n1), (n0,n1), (v,n0) in that order.
        let Some(ids) = self.create_triangle([v, n0, n1], center, [None; 3], out) else { return false };
        for e in [ids[2], ids[1], ids[0]] {
            if self.edges.get(e).kind == EdgeKind::Front && !self.front.push_front(e) {
                self.full = true;
            }
        }
        true
    }

    /// Paper Sec. 4.4 / 4.1: every orphan vertex in input order may seed a new component, which
    /// is then grown by [`Mesher::expand`] before the scan goes on (Open3D's `FindSeedTriangle`).
    pub(super) fn find_seeds(&mut self, radius: Real, out: &mut TriMesh) {
        for v in 0..self.pts.len() as u32 {
            if self.full {
                return;
            }
            if self.is_orphan(v) && self.try_seed(v, radius, out) {
                self.seeds += 1;
                self.expand(radius, out);
            }
        }
    }
}
