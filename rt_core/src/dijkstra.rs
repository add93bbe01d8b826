//! Shortest path on the mesh graph by Dijkstra's algorithm with a binary heap (paper Section II-C).
//!
//! Lazy deletion: a node may sit in the heap once per incoming edge relaxation, so the heap's
//! capacity is the number of directed edges + 1, reserved at construction; pushes never
//! reallocate. O((V + E) log E).

use crate::Real;
use crate::error::Error;
use crate::graph::MeshGraph;
use std::cmp::Ordering;
use std::collections::BinaryHeap;

#[derive(Debug, Clone, Copy, PartialEq)]
struct Entry {
    dist: Real,
    node: u32,
}

impl Eq for Entry {}

impl Ord for Entry {
    fn cmp(&self, o: &Self) -> Ordering {
        // Min-heap on distance; ties by node id for determinism.
        o.dist.total_cmp(&self.dist).then_with(|| o.node.cmp(&self.node))
    }
}

impl PartialOrd for Entry {
    fn partial_cmp(&self, o: &Self) -> Option<Ordering> {
        Some(self.cmp(o))
    }
}

/// What one search did.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct DijkstraReport {
    /// Length of the shortest path along mesh edges (m).
    pub length: Real,
    /// Vertices on the path, start and goal included.
    pub vertices: usize,
    /// Nodes settled before the goal was reached.
    pub settled: usize,
}

/// Dijkstra's search with every buffer sized at construction.
#[derive(Debug, Clone)]
pub struct Dijkstra {
    dist: Vec<Real>,
    prev: Vec<u32>,
    done: Vec<bool>,
    heap: BinaryHeap<Entry>,
    max_nodes: usize,
    max_directed_edges: usize,
}

const NONE: u32 = u32::MAX;

impl Dijkstra {
    /// Sizes the buffers for graphs of up to `max_nodes` and `max_directed_edges`.
    pub fn new(max_nodes: usize, max_directed_edges: usize) -> Self {
        Self {
            dist: Vec::with_capacity(max_nodes),
            prev: Vec::with_capacity(max_nodes),
            done: Vec::with_capacity(max_nodes),
            heap: BinaryHeap::with_capacity(max_directed_edges + 1),
            max_nodes,
            max_directed_edges,
        }
    }

    /// Shortest path from `start` to `goal`; its vertex ids (start first) go into `path`, which
    /// must have room for them (capacity is not grown: a longer path is an error).
    pub fn run(
        &mut self,
        g: &MeshGraph,
        start: u32,
        goal: u32,
        path: &mut Vec<u32>,
    ) -> Result<DijkstraReport, Error> {
        let n = g.nodes();
        if n > self.max_nodes || g.directed_edges() > self.max_directed_edges {
            return Err(Error::Capacity {
                what: "dijkstra graph",
                got: g.directed_edges(),
                capacity: self.max_directed_edges,
            });
        }
        for v in [start, goal] {
            if v as usize >= n {
                return Err(Error::InputSize { what: "path endpoint vertex", got: v as usize, expected: n });
            }
        }
        self.dist.clear();
        self.dist.resize(n, Real::INFINITY);
        self.prev.clear();
        self.prev.resize(n, NONE);
        self.done.clear();
        self.done.resize(n, false);
        self.heap.clear();
        self.dist[start as usize] = 0.0;
        self.heap.push(Entry { dist: 0.0, node: start });
        let mut settled = 0;
        while let Some(Entry { dist, node }) = self.heap.pop() {
            if self.done[node as usize] {
                continue;
            }
            self.done[node as usize] = true;
            settled += 1;
            if node == goal {
                break;
            }
            for (w, len) in g.neighbours(node) {
                let d = dist + len;
                if d < self.dist[w as usize] {
                    self.dist[w as usize] = d;
                    self.prev[w as usize] = node;
                    self.heap.push(Entry { dist: d, node: w });
                }
            }
        }
        if !self.done[goal as usize] {
            return Err(Error::Disconnected { start, goal });
        }
        // Walk back from the goal, then reverse in place.
        path.clear();
        let mut v = goal;
        loop {
            if path.len() == path.capacity() {
                return Err(Error::Capacity {
                    what: "path vertices",
                    got: path.len() + 1,
                    capacity: path.capacity(),
                });
            }
            path.push(v);
            if v == start {
                break;
            }
            v = self.prev[v as usize];
        }
        path.reverse();
        Ok(DijkstraReport { length: self.dist[goal as usize], vertices: path.len(), settled })
    }

    /// Distances of the last search (∞ where unreached or not settled).
    pub fn distances(&self) -> &[Real] {
        &self.dist
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Point;
    use crate::mesh::TriMesh;

    /// A strip of unit squares split into triangles, plus one separate triangle.
    fn strip() -> (Vec<Point>, TriMesh) {
        let mut v = Vec::new();
        for i in 0..6 {
            v.push(Point::new(i as Real, 0.0, 0.0));
            v.push(Point::new(i as Real, 1.0, 0.0));
        }
        v.extend([Point::new(10.0, 0.0, 0.0), Point::new(11.0, 0.0, 0.0), Point::new(10.0, 1.0, 0.0)]);
        let mut m = TriMesh::with_capacity(20);
        for i in 0..5u32 {
            let (a, b, c, d) = (2 * i, 2 * i + 1, 2 * i + 2, 2 * i + 3);
            m.push([a, c, b]).unwrap();
            m.push([b, c, d]).unwrap();
        }
        m.push([12, 13, 14]).unwrap();
        (v, m)
    }

    #[test]
    fn finds_the_shortest_path_and_its_length() {
        let (v, m) = strip();
        let mut g = MeshGraph::new(v.len(), m.len());
        let rep = g.build(&v, &m).unwrap();
        assert_eq!(rep.edges, 10 + 6 + 5 + 3); // rails, rungs, diagonals, the lone triangle
        let mut dj = Dijkstra::new(v.len(), g.directed_edges());
        let mut path = Vec::with_capacity(v.len());
        let r = dj.run(&g, 0, 10, &mut path).unwrap();
        assert_eq!(path, vec![0, 2, 4, 6, 8, 10]);
        assert!((r.length - 5.0).abs() < 1e-12);
        let r = dj.run(&g, 1, 10, &mut path).unwrap(); // one diagonal shortcut
        assert!((r.length - (4.0 + 2f64.sqrt())).abs() < 1e-12, "{}", r.length);
    }

    #[test]
    fn different_components_are_a_clear_error() {
        let (v, m) = strip();
        let mut g = MeshGraph::new(v.len(), m.len());
        g.build(&v, &m).unwrap();
        let mut dj = Dijkstra::new(v.len(), g.directed_edges());
        let mut path = Vec::with_capacity(v.len());
        assert_eq!(dj.run(&g, 0, 13, &mut path), Err(Error::Disconnected { start: 0, goal: 13 }));
        assert!(matches!(dj.run(&g, 0, 99, &mut path), Err(Error::InputSize { .. })));
        let mut short = Vec::with_capacity(2);
        assert!(matches!(dj.run(&g, 0, 10, &mut short), Err(Error::Capacity { .. })));
    }
}
