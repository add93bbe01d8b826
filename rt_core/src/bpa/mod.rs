//! Ball-Pivoting surface reconstruction (Bernardini, Mittleman, Rushmeier, Silva, Taubin 1999,
//! "The Ball-Pivoting Algorithm for Surface Reconstruction", IEEE TVCG 5(4)).
//!
//! A ball of radius ρ rolls over the oriented point cloud: it starts on a seed triangle whose three
//! points it touches with no other point inside (Sec. 4.4), then pivots about each edge of the
//! front until it touches a new point, which with the edge forms the next triangle (Sec. 4.3).
//! With several radii, each larger ball re-tries the boundary edges left by the smaller one
//! (Sec. 4.6). The rules follow Open3D's `TriangleMesh::create_from_point_cloud_ball_pivoting`, so
//! that meshes match it: seeds are searched only for a radius that re-activates no boundary edge;
//! the front is a depth-first stack; a pivot candidate is the smallest rotation angle in [0, 2π)
//! with an empty ball; triangles must be compatible with all three vertex normals; the ball of a
//! re-activated edge keeps its old centre.
//!
//! Two phases, as everywhere in rt_core: [`BallPivoting::new`] sizes every table;
//! [`BallPivoting::step`] allocates nothing. Bounds, all fixed at construction:
//! - neighbours come from a spatial hash grid (cells of 2ρ, rebuilt per radius) as per-vertex
//!   lists of the points within 2ρ, cached for the radius in an arena of 32 entries per point
//!   (lists that do not fit are made afresh when needed); a list holds at most
//!   [`BpaConfig::max_neighbours`] points, and one that had more is counted in
//!   [`BpaReport::neighbour_overflows`] (and makes the report `truncated`);
//! - at most `triangles_per_point × max_points` triangles (a surface has ≈ 2 per point), at most
//!   3 edges per triangle (hash index with twice as many slots, of which a run uses the prefix its
//!   edges need), front and boundary lists as large
//!   as the edge table; and the output mesh's own capacity. When any is full the run stops adding
//!   triangles and reports [`BpaReport::truncated`].
//!
//! Cost: per radius, O(N) to index the points; per pivot, one pass over the list of the edge's
//! first vertex (k ≤ `max_neighbours` points; a ball position per candidate) plus one emptiness
//! test over the same list per candidate tried, smallest angle first (usually one; if not, the
//! other candidates are sorted once, O(k log k), and the point found inside the last ball is
//! tested first); per seed try, O(k + m log m + m²) for its m orphan neighbours. Measured on the
//! 13 183-point synthetic back (radii 5/10/20 mm, one thread): ≈ 16 ms, and the same 19 161
//! triangles, in the same order, as Open3D 0.20.

mod ball;
mod edges;
mod front;
mod grid;
mod lists;
mod pivot;
mod seed;
mod state;
#[cfg(test)]
mod tests;
#[cfg(test)]
mod tests_input;
#[cfg(test)]
mod tests_open3d;

use crate::cloud::is_finite;
use crate::error::Error;
use crate::mesh::TriMesh;
use crate::{Point, Real, Vector};
use state::Mesher;

/// Most radii one run can use.
pub const MAX_RADII: usize = 8;

/// Parameters of the reconstruction.
#[derive(Debug, Clone, PartialEq)]
pub struct BpaConfig {
    /// Ball radii in metres, strictly increasing; each later radius closes the holes the previous
    /// one left (Open3D's usage: voxel size × [1, 2, 4]).
    pub radii: heapless::Vec<Real, MAX_RADII>,
    /// Bound of one neighbour query (points within 2ρ). 512 leaves room for the ≈ 200 points a
    /// 4-voxel ball sees on a voxel-downsampled surface.
    pub max_neighbours: usize,
    /// Triangle table size per input point (a closed surface has ≈ 2; borders fewer).
    pub triangles_per_point: usize,
}

impl BpaConfig {
    /// Open3D's customary setting for a cloud downsampled with voxel edge `voxel`: radii
    /// `[v, 2v, 4v]`.
    pub fn for_voxel(voxel: Real) -> Self {
        let mut radii = heapless::Vec::new();
        for f in [1.0, 2.0, 4.0] {
            let _ = radii.push(f * voxel);
        }
        Self { radii, max_neighbours: 512, triangles_per_point: 3 }
    }

    /// Rejects a configuration that could not run: radii empty, non-finite, ≤ 0 or not strictly
    /// increasing; fewer than 3 neighbours; no triangle room.
    pub fn validate(&self) -> Result<(), Error> {
        const KEY: &str = "model.bpa.radii";
        if self.radii.is_empty() {
            return Err(Error::InvalidConfig { key: KEY, value: 0.0, allowed: "at least one radius" });
        }
        let mut prev = 0.0;
        for &r in &self.radii {
            if !(r.is_finite() && r > prev) {
                return Err(Error::InvalidConfig {
                    key: KEY,
                    value: r,
                    allowed: "finite, > 0 and strictly increasing (metres)",
                });
            }
            prev = r;
        }
        crate::error::check_range(
            "model.bpa.max_neighbours",
            self.max_neighbours as f64,
            3.0,
            65536.0,
            "3 ..= 65536",
        )?;
        crate::error::check_range(
            "model.bpa.triangles_per_point",
            self.triangles_per_point as f64,
            1.0,
            16.0,
            "1 ..= 16",
        )
    }
}

/// What one run did, for telemetry and to tell a partial mesh from a complete one.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct BpaReport {
    /// Triangles written to the output mesh.
    pub triangles: usize,
    /// Input points used by at least one triangle.
    pub vertices_used: usize,
    /// Seed triangles placed (≈ connected pieces of the mesh).
    pub seeds: usize,
    /// Triangles added while each radius was in use, in radius order.
    pub per_radius_triangles: heapless::Vec<usize, MAX_RADII>,
    /// The output mesh or an internal table was full, or a neighbour query overflowed: the mesh
    /// may miss triangles.
    pub truncated: bool,
    /// Points skipped because `valid` was false.
    pub skipped_invalid: usize,
    /// Points skipped because their position or normal was NaN or infinite.
    pub skipped_non_finite: usize,
    /// Edges still on the boundary at the end (holes and outer border).
    pub border_edges: usize,
    /// Neighbour queries that found more than `max_neighbours` points.
    pub neighbour_overflows: usize,
}

/// The Ball-Pivoting mesher with all of its storage.
#[derive(Debug, Clone)]
pub struct BallPivoting {
    radii: heapless::Vec<Real, MAX_RADII>,
    max_points: usize,
    m: Mesher,
}

impl BallPivoting {
    /// Validates `cfg` and sizes every table for clouds of up to `max_points` points.
    pub fn new(cfg: &BpaConfig, max_points: usize) -> Result<Self, Error> {
        cfg.validate()?;
        // Vertex, triangle and edge ids are u32; the edge table holds 3 per triangle.
        let id_limit = (u32::MAX as usize - 64) / (3 * cfg.triangles_per_point);
        if max_points > id_limit {
            return Err(Error::Capacity { what: "bpa max_points", got: max_points, capacity: id_limit });
        }
        let tri_cap = cfg.triangles_per_point * max_points + 16;
        Ok(Self {
            radii: cfg.radii.clone(),
            max_points,
            m: Mesher::new(max_points, tri_cap, cfg.max_neighbours),
        })
    }

    /// Meshes `points` (with unit `normals` pointing to the camera; points whose `valid` flag is
    /// false are ignored) into `out`, which is cleared first. Triangles index `points` and are
    /// counter-clockwise seen from the side the normals point to. Allocates nothing.
    pub fn step(
        &mut self,
        points: &[Point],
        normals: &[Vector],
        valid: &[bool],
        out: &mut TriMesh,
    ) -> Result<BpaReport, Error> {
        let n = points.len();
        if normals.len() != n {
            return Err(Error::InputSize { what: "bpa normals", got: normals.len(), expected: n });
        }
        if valid.len() != n {
            return Err(Error::InputSize { what: "bpa valid flags", got: valid.len(), expected: n });
        }
        if n > self.max_points {
            return Err(Error::Capacity { what: "bpa points", got: n, capacity: self.max_points });
        }
        out.clear();
        let m = &mut self.m;
        m.reset();
        let mut rep = BpaReport::default();
        for (i, ((p, nrm), &ok)) in points.iter().zip(normals).zip(valid).enumerate() {
            if !ok {
                rep.skipped_invalid += 1;
            } else if !(is_finite(p) && nrm.x.is_finite() && nrm.y.is_finite() && nrm.z.is_finite()) {
                rep.skipped_non_finite += 1;
            } else {
                m.pts.push(*p);
                m.nrm.push(*nrm);
                m.orig.push(i as u32);
            }
        }
        m.ready();
        for (k, &r) in self.radii.iter().enumerate() {
            let before = m.tris.len();
            if !m.full {
                m.set_radius(r);
                if k == 0 {
                    m.build_all_lists();
                }
                m.reactivate_borders(r);
                if m.front.is_empty() {
                    m.find_seeds(r, out);
                } else {
                    m.expand(r, out);
                }
            }
            let _ = rep.per_radius_triangles.push(m.tris.len() - before);
        }
        rep.triangles = out.len();
        rep.vertices_used = m.vertices_used();
        rep.seeds = m.seeds;
        rep.neighbour_overflows = m.nb_overflows;
        rep.truncated = m.full || m.nb_overflows > 0;
        rep.border_edges = m.front.border.len();
        Ok(rep)
    }
}
