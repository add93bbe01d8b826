//! Mesh → graph (paper Section II-C): nodes carry a vertex's position and normal, edges the
//! Euclidean length between the two vertices they join.
//!
//! Stored as compressed sparse rows (CSR) over all vertex indices of P, so node ids are P's
//! point ids and unused points are isolated nodes. Each undirected mesh edge appears once per
//! direction. Built by a counting sort of the 6 directed half-edges of every triangle by source
//! vertex and a dedup per vertex: O(V + T) with buffers sized at construction.

use crate::error::Error;
use crate::mesh::TriMesh;
use crate::{Point, Real};

/// Adjacency of the mesh in CSR form.
#[derive(Debug, Clone)]
pub struct MeshGraph {
    offsets: Vec<u32>,
    targets: Vec<u32>,
    weights: Vec<Real>,
    /// Fill position per vertex during the counting sort.
    cursor: Vec<u32>,
    max_vertices: usize,
    max_triangles: usize,
}

/// Size of the built graph.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct GraphReport {
    /// Nodes (all vertices of P).
    pub nodes: usize,
    /// Nodes with at least one edge.
    pub connected_nodes: usize,
    /// Undirected edges.
    pub edges: usize,
}

impl MeshGraph {
    /// Sizes the buffers for a mesh of up to `max_triangles` over up to `max_vertices` points.
    pub fn new(max_vertices: usize, max_triangles: usize) -> Self {
        Self {
            offsets: Vec::with_capacity(max_vertices + 1),
            targets: Vec::with_capacity(6 * max_triangles),
            weights: Vec::with_capacity(6 * max_triangles),
            cursor: Vec::with_capacity(max_vertices),
            max_vertices,
            max_triangles,
        }
    }

    /// Builds the graph of `mesh` over `vertices`.
    pub fn build(&mut self, vertices: &[Point], mesh: &TriMesh) -> Result<GraphReport, Error> {
        if vertices.len() > self.max_vertices {
            return Err(Error::Capacity {
                what: "graph nodes",
                got: vertices.len(),
                capacity: self.max_vertices,
            });
        }
        if mesh.len() > self.max_triangles {
            return Err(Error::Capacity {
                what: "graph triangles",
                got: mesh.len(),
                capacity: self.max_triangles,
            });
        }
        let n = vertices.len() as u32;
        for t in mesh.triangles() {
            if let Some(&bad) = t.iter().find(|&&v| v >= n) {
                return Err(Error::InputSize {
                    what: "triangle vertex index",
                    got: bad as usize,
                    expected: vertices.len(),
                });
            }
        }
        // Counting sort of the half-edges by source (two per triangle corner), then a small sort +
        // dedup per vertex (its neighbours, ~6–12): O(T) overall instead of sorting 6T pairs.
        self.offsets.clear();
        self.offsets.resize(n as usize + 1, 0);
        for t in mesh.triangles() {
            for &v in t {
                self.offsets[v as usize + 1] += 2;
            }
        }
        for v in 0..n as usize {
            self.offsets[v + 1] += self.offsets[v];
        }
        let total = self.offsets[n as usize] as usize;
        self.targets.clear();
        self.targets.resize(total, 0);
        self.cursor.clear();
        self.cursor.extend_from_slice(&self.offsets[..n as usize]);
        for t in mesh.triangles() {
            for (a, b, c) in [(t[0], t[1], t[2]), (t[1], t[2], t[0]), (t[2], t[0], t[1])] {
                let cur = &mut self.cursor[a as usize];
                self.targets[*cur as usize] = b;
                self.targets[*cur as usize + 1] = c;
                *cur += 2;
            }
        }
        // Compact: sort and dedup each vertex's slice, drop self-loops of degenerate triangles.
        self.weights.clear();
        let mut write = 0usize;
        let mut connected = 0;
        let mut begin = 0usize;
        for v in 0..n as usize {
            let end = self.offsets[v + 1] as usize;
            self.targets[begin..end].sort_unstable();
            self.offsets[v] = write as u32;
            let start = write;
            let mut last = u32::MAX;
            for i in begin..end {
                let w = self.targets[i];
                if w != last && w != v as u32 {
                    self.targets[write] = w;
                    self.weights.push(edge_length(&vertices[v], &vertices[w as usize]));
                    write += 1;
                    last = w;
                }
            }
            if write > start {
                connected += 1;
            }
            begin = end;
        }
        self.offsets[n as usize] = write as u32;
        self.targets.truncate(write);
        Ok(GraphReport { nodes: n as usize, connected_nodes: connected, edges: self.targets.len() / 2 })
    }

    /// Number of nodes.
    pub fn nodes(&self) -> usize {
        self.offsets.len().saturating_sub(1)
    }

    /// Number of directed edges (twice the undirected count).
    pub fn directed_edges(&self) -> usize {
        self.targets.len()
    }

    /// Degree of node `v`.
    pub fn degree(&self, v: u32) -> usize {
        let v = v as usize;
        (self.offsets[v + 1] - self.offsets[v]) as usize
    }

    /// Neighbours of `v` with the edge lengths.
    pub fn neighbours(&self, v: u32) -> impl Iterator<Item = (u32, Real)> + '_ {
        let (a, b) = (self.offsets[v as usize] as usize, self.offsets[v as usize + 1] as usize);
        self.targets[a..b].iter().copied().zip(self.weights[a..b].iter().copied())
    }
}

/// Connected components of a graph, labelled by breadth-first search into caller buffers.
#[derive(Debug, Clone)]
pub struct Components {
    /// Component id per node (`u32::MAX` for isolated nodes, which belong to no component).
    pub label: Vec<u32>,
    /// Node count per component id.
    pub size: Vec<u32>,
    queue: Vec<u32>,
}

impl Components {
    /// Sizes the buffers for `max_nodes`.
    pub fn new(max_nodes: usize) -> Self {
        Self {
            label: Vec::with_capacity(max_nodes),
            size: Vec::with_capacity(max_nodes),
            queue: Vec::with_capacity(max_nodes),
        }
    }

    /// Labels the components of `g` (isolated nodes excluded); returns the largest one's id.
    pub fn label(&mut self, g: &MeshGraph) -> Option<u32> {
        let n = g.nodes();
        self.label.clear();
        self.label.resize(n.min(self.label.capacity()), u32::MAX);
        self.size.clear();
        for s in 0..self.label.len() as u32 {
            if self.label[s as usize] != u32::MAX || g.degree(s) == 0 {
                continue;
            }
            let id = self.size.len() as u32;
            self.queue.clear();
            self.queue.push(s);
            self.label[s as usize] = id;
            let mut head = 0;
            while head < self.queue.len() {
                let v = self.queue[head];
                head += 1;
                for (w, _) in g.neighbours(v) {
                    if self.label[w as usize] == u32::MAX {
                        self.label[w as usize] = id;
                        self.queue.push(w);
                    }
                }
            }
            self.size.push(self.queue.len() as u32);
        }
        (0..self.size.len() as u32).max_by_key(|&c| (self.size[c as usize], std::cmp::Reverse(c)))
    }
}

/// Edge weight: the Euclidean distance between the vertices (the paper's choice).
#[inline]
pub fn edge_length(a: &Point, b: &Point) -> Real {
    (a - b).norm()
}
