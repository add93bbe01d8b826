//! The mesher's working state: the compacted vertices, their types, the edge and triangle tables,
//! the front, the neighbour index, and the one mutation of the mesh, [`Mesher::create_triangle`]
//! (paper Sec. 4.1 "join": add a triangle, create or close its three edges).

use super::ball::faces_along;
use super::edges::{EdgeKind, EdgeTable, NONE};
use super::front::Front;
use super::grid::{Grid, Hit};
use super::lists::{GATHER_PER_NEIGHBOUR, LIST_ENTRIES_PER_POINT};
use crate::mesh::TriMesh;
use crate::{Point, Real, Vector};

/// A point the pivoting ball can reach, with the ball's position there.
#[derive(Debug, Clone, Copy)]
pub(super) struct Cand {
    /// Monotone in the pivot angle (see `find_candidate`).
    pub key: Real,
    pub index: u32,
    /// Where the centre is on the pivot circle.
    pub cos: Real,
    pub sin: Real,
}

/// A triangle as the mesher knows it: vertices in creation order (local ids) and the centre of
/// the ball that touched them, from which its edges are pivoted (paper Sec. 4.1).
#[derive(Debug, Clone, Copy)]
pub(super) struct Tri {
    pub v: [u32; 3],
    pub center: Point,
}

/// Everything `step` works on, sized once in [`Mesher::new`].
#[derive(Debug, Clone)]
pub(super) struct Mesher {
    /// Usable points (valid, finite), in input order.
    pub pts: Vec<Point>,
    pub nrm: Vec<Vector>,
    /// Input index of each usable point (output triangles index the input).
    pub orig: Vec<u32>,
    /// Edges at each vertex, and how many of those are not inner (Open3D's vertex type:
    /// orphan = no edge, inner = all edges inner, front otherwise).
    deg: Vec<u32>,
    open: Vec<u32>,
    pub edges: EdgeTable,
    pub tris: Vec<Tri>,
    tri_cap: usize,
    pub front: Front,
    pub grid: Grid,
    /// Result buffer of every neighbour query (one query is live at a time), ≤ `max_nb` long.
    pub nb: Vec<Hit>,
    pub max_nb: usize,
    /// Pivot candidates with a ball, ≤ `max_nb` long (see `find_candidate`).
    pub cands: Vec<Cand>,
    /// Cached 2ρ neighbour lists of the current radius (see [`Mesher::load_list`]): indices, in
    /// no particular order; `list_start[v]` is `NONE` until `v`'s list is made.
    /// `arena` has its full length from construction (so lists are written in place, with no
    /// clearing); `arena_len` of it is in use.
    pub arena: Vec<u32>,
    pub arena_len: usize,
    pub list_start: Vec<u32>,
    pub list_len: Vec<u32>,
    /// The list of one vertex when the arena is full.
    pub scratch: Vec<u32>,
    /// The orphan neighbours of a seed candidate (see `try_seed`), ≤ `max_nb` long.
    pub orphans: Vec<u32>,
    /// The list entries within reach of both ends of the edge being pivoted (see `find_candidate`).
    pub near: Vec<u32>,
    /// Points of a 3 × 3 × 3 cell block, for [`Mesher::build_all_lists`].
    pub gather: Vec<(Point, u32)>,
    pub list_radius: Real,
    /// A table or the output filled up: the run stops adding triangles.
    pub full: bool,
    pub nb_overflows: usize,
    pub seeds: usize,
}

impl Mesher {
    /// Sizes every table: `max_points` vertices, `tri_cap` triangles, `3·tri_cap` edges.
    pub fn new(max_points: usize, tri_cap: usize, max_nb: usize) -> Self {
        let edge_cap = 3 * tri_cap;
        Self {
            pts: Vec::with_capacity(max_points),
            nrm: Vec::with_capacity(max_points),
            orig: Vec::with_capacity(max_points),
            deg: Vec::with_capacity(max_points),
            open: Vec::with_capacity(max_points),
            edges: EdgeTable::with_capacity(edge_cap),
            tris: Vec::with_capacity(tri_cap),
            tri_cap,
            front: Front::with_capacity(edge_cap),
            grid: Grid::with_capacity(max_points),
            nb: Vec::with_capacity(max_nb),
            max_nb,
            cands: Vec::with_capacity(max_nb),
            arena: vec![0; LIST_ENTRIES_PER_POINT * max_points],
            arena_len: 0,
            list_start: Vec::with_capacity(max_points),
            list_len: Vec::with_capacity(max_points),
            scratch: Vec::with_capacity(max_nb),
            orphans: Vec::with_capacity(max_nb),
            near: Vec::with_capacity(max_nb),
            gather: Vec::with_capacity(GATHER_PER_NEIGHBOUR * max_nb),
            list_radius: 0.0,
            full: false,
            nb_overflows: 0,
            seeds: 0,
        }
    }

    /// Forgets the previous run (vertices must be refilled by the caller, then [`Mesher::ready`]).
    pub fn reset(&mut self) {
        self.pts.clear();
        self.nrm.clear();
        self.orig.clear();
        self.edges.clear();
        self.tris.clear();
        self.front.clear();
        self.full = false;
        self.nb_overflows = 0;
        self.seeds = 0;
    }

    /// Zeroes the vertex types for the points just loaded (within capacity: no allocation).
    pub fn ready(&mut self) {
        self.deg.clear();
        self.deg.resize(self.pts.len(), 0);
        self.open.clear();
        self.open.resize(self.pts.len(), 0);
        self.list_start.clear();
        self.list_start.resize(self.pts.len(), NONE);
        self.list_len.clear();
        self.list_len.resize(self.pts.len(), 0);
    }

    /// Moves the candidate buffer out (no allocation) so it can be filled while a list is read.
    pub fn take_cands(&mut self) -> Vec<Cand> {
        std::mem::take(&mut self.cands)
    }

    /// Puts the candidate buffer back.
    pub fn put_cands(&mut self, c: Vec<Cand>) {
        self.cands = c;
    }

    /// A vertex no triangle uses yet (seed triangles are made of orphans only).
    #[inline]
    pub fn is_orphan(&self, v: u32) -> bool {
        self.deg[v as usize] == 0
    }

    /// A vertex all of whose edges have two triangles: the ball may not pivot onto it.
    #[inline]
    pub fn is_inner(&self, v: u32) -> bool {
        self.deg[v as usize] > 0 && self.open[v as usize] == 0
    }

    /// Vertices used by at least one triangle.
    pub fn vertices_used(&self) -> usize {
        self.deg.iter().filter(|&&d| d > 0).count()
    }

    /// Kind of the edge joining `a` and `b`, if there is one.
    #[inline]
    pub fn link_kind(&self, a: u32, b: u32) -> Option<EdgeKind> {
        self.edges.find(a, b).map(|e| self.edges.get(e).kind)
    }

    /// The vertex of `edge`'s first triangle that is not one of its ends.
    #[inline]
    pub fn opposite(&self, edge: u32) -> u32 {
        let e = self.edges.get(edge);
        let t = &self.tris[e.tri0 as usize].v;
        if t[0] != e.src && t[0] != e.tgt {
            t[0]
        } else if t[1] != e.src && t[1] != e.tgt {
            t[1]
        } else {
            t[2]
        }
    }

    /// Adds triangle `(v0, v1, v2)` whose ball sits at `center`, creating or closing its edges and
    /// writing it to `out` oriented along `v0`'s normal. Returns the ids of edges `(v0, v1)`,
    /// `(v1, v2)`, `(v2, v0)`; `None` (and `full` set) when any table or `out` has no room, and
    /// nothing is changed then.
    ///
    /// `known[k]` is the caller's lookup of edge k if it made one (`Some(None)`: absent), to save
    /// repeating it; `None` means "look it up".
    pub fn create_triangle(
        &mut self,
        v: [u32; 3],
        center: Point,
        known: [Option<Option<u32>>; 3],
        out: &mut TriMesh,
    ) -> Option<[u32; 3]> {
        if self.full
            || self.tris.len() >= self.tri_cap
            || out.len() >= out.capacity()
            || self.edges.room() < 3
        {
            self.full = true;
            return None;
        }
        let t = self.tris.len() as u32;
        self.tris.push(Tri { v, center });
        let mut ids = [0; 3];
        for (k, (a, b)) in [(v[0], v[1]), (v[1], v[2]), (v[2], v[0])].into_iter().enumerate() {
            let e = match known[k].unwrap_or_else(|| self.edges.find(a, b)) {
                Some(e) => e,
                None => {
                    // Room was checked above.
                    let e = self.edges.insert(a, b)?;
                    for x in [a, b] {
                        self.deg[x as usize] += 1;
                        self.open[x as usize] += 1;
                    }
                    e
                }
            };
            self.add_adjacent(e, t);
            ids[k] = e;
        }
        let [p0, p1, p2] = v.map(|i| self.pts[i as usize]);
        let [o0, o1, o2] = v.map(|i| self.orig[i as usize]);
        let along = faces_along(&p0, &p1, &p2, &self.nrm[v[0] as usize]);
        let tri = if along { [o0, o1, o2] } else { [o0, o2, o1] };
        // Capacity was checked above.
        let _ = out.push(tri);
        Some(ids)
    }

    /// Attaches triangle `t` to edge `e`: the first triangle makes it a front edge and orients it
    /// along the vertex normals; the second makes it inner (Open3D's `AddAdjacentTriangle`).
    fn add_adjacent(&mut self, e: u32, t: u32) {
        let edge = *self.edges.get(e);
        if edge.tri0 == t || edge.tri1 == t {
            return;
        }
        if edge.tri0 == NONE {
            self.edges.get_mut(e).tri0 = t;
            self.edges.get_mut(e).kind = EdgeKind::Front;
            let opp = self.opposite(e);
            let (s, g, o) = (edge.src as usize, edge.tgt as usize, opp as usize);
            let tri_n = (self.pts[g] - self.pts[s]).cross(&(self.pts[o] - self.pts[s]));
            let pt_n = self.nrm[s] + self.nrm[g] + self.nrm[o];
            if pt_n.dot(&tri_n) < 0.0 {
                let m = self.edges.get_mut(e);
                std::mem::swap(&mut m.src, &mut m.tgt);
            }
        } else if edge.tri1 == NONE {
            let m = self.edges.get_mut(e);
            m.tri1 = t;
            if m.kind != EdgeKind::Inner {
                m.kind = EdgeKind::Inner;
                self.open[edge.src as usize] -= 1;
                self.open[edge.tgt as usize] -= 1;
            }
        }
        // A third triangle cannot happen: callers only join along edges that are absent or front.
    }
}
