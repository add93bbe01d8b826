//! Indexed triangle mesh over the points of a cloud.
//!
//! Vertices are indices into the cloud the mesh was built from (P), so the mesh, the graph and the
//! stroke path all share one numbering and one set of normals.

use crate::{Point, Real};

/// A triangle as three vertex indices, counter-clockwise seen from the side its normal points to.
pub type Triangle = [u32; 3];

/// Triangle mesh with storage fixed at construction.
#[derive(Debug, Clone)]
pub struct TriMesh {
    triangles: Vec<Triangle>,
    capacity: usize,
}

impl TriMesh {
    /// Allocates room for `capacity` triangles.
    pub fn with_capacity(capacity: usize) -> Self {
        Self { triangles: Vec::with_capacity(capacity), capacity }
    }

    /// Appends a triangle, or hands it back when full.
    #[inline]
    pub fn push(&mut self, t: Triangle) -> Result<(), Triangle> {
        if self.triangles.len() < self.capacity {
            self.triangles.push(t);
            Ok(())
        } else {
            Err(t)
        }
    }

    /// Removes every triangle, keeping the storage.
    pub fn clear(&mut self) {
        self.triangles.clear();
    }

    /// The triangles.
    pub fn triangles(&self) -> &[Triangle] {
        &self.triangles
    }

    /// Number of triangles.
    pub fn len(&self) -> usize {
        self.triangles.len()
    }

    /// True when there is no triangle.
    pub fn is_empty(&self) -> bool {
        self.triangles.is_empty()
    }

    /// The capacity fixed at construction.
    pub fn capacity(&self) -> usize {
        self.capacity
    }

    /// Total surface area over `vertices` (m²).
    pub fn area(&self, vertices: &[Point]) -> Real {
        self.triangles.iter().map(|t| triangle_area(vertices, t)).sum()
    }
}

/// Area of one triangle: half the norm of the cross product of two edges.
#[inline]
pub fn triangle_area(v: &[Point], t: &Triangle) -> Real {
    let (a, b, c) = (v[t[0] as usize], v[t[1] as usize], v[t[2] as usize]);
    0.5 * (b - a).cross(&(c - a)).norm()
}

/// Unit normal of a triangle by the right-hand rule (zero vector for a degenerate triangle).
#[inline]
pub fn triangle_normal(v: &[Point], t: &Triangle) -> crate::Vector {
    let (a, b, c) = (v[t[0] as usize], v[t[1] as usize], v[t[2] as usize]);
    let n = (b - a).cross(&(c - a));
    let len = n.norm();
    if len > 0.0 { n / len } else { crate::Vector::zeros() }
}
