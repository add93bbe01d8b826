//! Edge records and the fixed-capacity lookup "which edge joins vertices a and b".
//!
//! The paper (Sec. 4.1) keeps, per edge, its two end vertices, the opposite vertex and the ball
//! centre of the triangle it borders, and marks it *active* (front), *boundary* or inner. Here an
//! edge stores its (oriented) ends and its one or two triangles; the lookup is an open-addressing
//! hash table (linear probing, load ≤ ½) allocated once for the full capacity, with no deletion
//! (edges are never removed). A run uses only a power-of-two prefix of it, as large as its edges
//! need (doubled and re-indexed as they grow, O(1) amortised per edge): a small mesh keeps its
//! lookups in cache, and clearing costs O(edges of the last run), not O(capacity).

/// "No triangle / no edge" marker.
pub(super) const NONE: u32 = u32::MAX;

/// Paper Sec. 4.1 edge states (Open3D's `Front`, `Border`, `Inner`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum EdgeKind {
    /// One triangle, still to be pivoted (the paper's *active* edge).
    Front,
    /// One triangle, the ball found nothing to pivot onto at the current radius (*boundary*).
    Border,
    /// Two triangles: interior of the mesh, never touched again.
    Inner,
}

/// One mesh edge. `src → tgt` is oriented (once its first triangle exists) so that
/// `(tgt − src) × (opp − src)` agrees with the vertex normals.
#[derive(Debug, Clone, Copy)]
pub(super) struct Edge {
    pub src: u32,
    pub tgt: u32,
    pub tri0: u32,
    pub tri1: u32,
    pub kind: EdgeKind,
}

/// Edges plus the hash index over their unordered end pairs.
///
/// The index uses a power-of-two prefix of its slots (`mask + 1` of them), doubled and rebuilt
/// from the edge list whenever the edges would fill more than half of it: a small mesh touches a
/// small, cache-resident table, and [`EdgeTable::clear`] only resets the slots its edges used.
#[derive(Debug, Clone)]
pub(super) struct EdgeTable {
    pub edges: Vec<Edge>,
    slots: Vec<u32>,
    /// Slots in use minus one; `slots[..=mask]` is the index, the rest is all `NONE`.
    mask: usize,
    cap: usize,
}

/// Slots of the index prefix after a clear (it grows from there).
const MIN_SLOTS: usize = 1 << 12;

#[inline]
fn hash(a: u32, b: u32) -> usize {
    let (lo, hi) = if a < b { (a, b) } else { (b, a) };
    let k = ((hi as u64) << 32) | lo as u64;
    // Fibonacci hashing; the caller masks the high-quality upper bits down.
    (k.wrapping_mul(0x9E37_79B9_7F4A_7C15) >> 20) as usize
}

impl EdgeTable {
    /// Room for `cap` edges; the index has the next power of two ≥ 2·cap slots.
    pub fn with_capacity(cap: usize) -> Self {
        let n_slots = (2 * cap.max(1)).next_power_of_two();
        Self {
            edges: Vec::with_capacity(cap),
            slots: vec![NONE; n_slots],
            mask: n_slots.min(MIN_SLOTS) - 1,
            cap,
        }
    }

    /// Forgets every edge (O(edges): only the slots in use are reset; no allocation).
    pub fn clear(&mut self) {
        let mask = self.mask;
        for (id, e) in self.edges.iter().enumerate() {
            let mut i = hash(e.src, e.tgt) & mask;
            while self.slots[i] != id as u32 {
                i = (i + 1) & mask;
            }
            self.slots[i] = NONE;
        }
        self.edges.clear();
        self.mask = self.slots.len().min(MIN_SLOTS) - 1;
    }

    /// Edges that can still be added.
    #[inline]
    pub fn room(&self) -> usize {
        self.cap - self.edges.len()
    }

    /// Open3D's `GetLinkingEdge`: the edge joining `a` and `b`, in either direction.
    #[inline]
    pub fn find(&self, a: u32, b: u32) -> Option<u32> {
        let mask = self.mask;
        let mut i = hash(a, b) & mask;
        loop {
            let id = self.slots[i];
            if id == NONE {
                return None;
            }
            let e = &self.edges[id as usize];
            if (e.src == a && e.tgt == b) || (e.src == b && e.tgt == a) {
                return Some(id);
            }
            i = (i + 1) & mask;
        }
    }

    /// Adds the front edge `a → b` (caller checked it is absent); `None` when the table is full.
    pub fn insert(&mut self, a: u32, b: u32) -> Option<u32> {
        if self.edges.len() >= self.cap {
            return None;
        }
        let id = self.edges.len() as u32;
        self.edges.push(Edge { src: a, tgt: b, tri0: NONE, tri1: NONE, kind: EdgeKind::Front });
        if 2 * self.edges.len() > self.mask + 1 {
            // Double the prefix (≤ all slots, as 2·cap ≤ their count) and re-index every edge.
            self.slots[..=self.mask].fill(NONE);
            self.mask = 2 * self.mask + 1;
            for id in 0..self.edges.len() {
                let e = &self.edges[id];
                self.place(hash(e.src, e.tgt), id as u32);
            }
        } else {
            self.place(hash(a, b), id);
        }
        Some(id)
    }

    /// Puts `id` in the first free slot from `h` on.
    #[inline]
    fn place(&mut self, h: usize, id: u32) {
        let mask = self.mask;
        let mut i = h & mask;
        // Load ≤ ½ guarantees a free slot.
        while self.slots[i] != NONE {
            i = (i + 1) & mask;
        }
        self.slots[i] = id;
    }

    /// The edge `id` (ids come from [`EdgeTable::find`] / [`EdgeTable::insert`]).
    #[inline]
    pub fn get(&self, id: u32) -> &Edge {
        &self.edges[id as usize]
    }

    /// Mutable access to the edge `id`.
    #[inline]
    pub fn get_mut(&mut self, id: u32) -> &mut Edge {
        &mut self.edges[id as usize]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn find_is_direction_blind_and_capacity_is_enforced() {
        let mut t = EdgeTable::with_capacity(3);
        assert_eq!(t.insert(1, 2), Some(0));
        assert_eq!(t.insert(5, 2), Some(1));
        assert_eq!(t.find(2, 1), Some(0));
        assert_eq!(t.find(2, 5), Some(1));
        assert_eq!(t.find(1, 5), None);
        assert_eq!(t.insert(7, 8), Some(2));
        assert_eq!(t.insert(9, 8), None);
        t.clear();
        assert_eq!(t.find(1, 2), None);
        assert_eq!(t.room(), 3);
    }
}
