//! The advancing front (paper Sec. 4.1: the list of active edges) and the list of boundary edges
//! kept for re-pivoting with the next, larger radius (paper Sec. 4.6, multiple passes).
//!
//! Open3D pops from the front, pushes the edges of each new triangle to the front (so the mesh
//! grows depth-first from its newest edges) and appends re-activated boundary edges at the back;
//! this deque does the same within a capacity fixed at construction. An edge is in the front at
//! most once at a time (it enters when created or re-activated, and leaves before it can re-enter),
//! so a capacity equal to the edge table's can only be hit if that table is full too.

use std::collections::VecDeque;

/// Fixed-capacity deque of edge ids plus the boundary list.
#[derive(Debug, Clone)]
pub(super) struct Front {
    queue: VecDeque<u32>,
    /// Boundary edges in the order they became boundary (Open3D's `border_edges_`).
    pub border: Vec<u32>,
    cap: usize,
}

impl Front {
    /// Room for `cap` edge ids in each list.
    pub fn with_capacity(cap: usize) -> Self {
        Self { queue: VecDeque::with_capacity(cap), border: Vec::with_capacity(cap), cap }
    }

    /// Empties both lists, keeping their storage.
    pub fn clear(&mut self) {
        self.queue.clear();
        self.border.clear();
    }

    /// True when no edge waits to be pivoted.
    pub fn is_empty(&self) -> bool {
        self.queue.is_empty()
    }

    /// Next edge to pivot.
    pub fn pop(&mut self) -> Option<u32> {
        self.queue.pop_front()
    }

    /// Queues a new edge to be pivoted next; false when full.
    #[must_use]
    pub fn push_front(&mut self, e: u32) -> bool {
        if self.queue.len() < self.cap {
            self.queue.push_front(e);
            true
        } else {
            false
        }
    }

    /// Queues a re-activated boundary edge after the others; false when full.
    #[must_use]
    pub fn push_back(&mut self, e: u32) -> bool {
        if self.queue.len() < self.cap {
            self.queue.push_back(e);
            true
        } else {
            false
        }
    }

    /// Records a boundary edge; false when full.
    #[must_use]
    pub fn push_border(&mut self, e: u32) -> bool {
        if self.border.len() < self.cap {
            self.border.push(e);
            true
        } else {
            false
        }
    }
}
