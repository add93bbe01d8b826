//! Fixed-capacity point cloud: the container every stage reads from and writes into.
//!
//! Capacity is fixed at construction; [`PointCloud::push`] hands the point back when full (the
//! heapless convention) so a producer can count what it dropped instead of growing.

use crate::{Point, Real};

/// A point cloud whose storage is allocated once, at construction.
#[derive(Debug, Clone)]
pub struct PointCloud {
    points: Vec<Point>,
    capacity: usize,
}

impl PointCloud {
    /// Allocates room for `capacity` points; nothing allocates after this.
    pub fn with_capacity(capacity: usize) -> Self {
        Self { points: Vec::with_capacity(capacity), capacity }
    }

    /// Builds a cloud holding exactly `points` (capacity = their count); for tests and file input.
    pub fn from_points(points: Vec<Point>) -> Self {
        let capacity = points.len();
        Self { points, capacity }
    }

    /// Appends a point, or returns it when the cloud is full.
    #[inline]
    pub fn push(&mut self, p: Point) -> Result<(), Point> {
        if self.points.len() < self.capacity {
            self.points.push(p);
            Ok(())
        } else {
            Err(p)
        }
    }

    /// Removes every point, keeping the storage.
    pub fn clear(&mut self) {
        self.points.clear();
    }

    /// Keeps the first `n` points (no-op when `n` ≥ len); the storage stays.
    pub fn truncate(&mut self, n: usize) {
        self.points.truncate(n);
    }

    /// Number of points held.
    pub fn len(&self) -> usize {
        self.points.len()
    }

    /// True when the cloud holds no point.
    pub fn is_empty(&self) -> bool {
        self.points.is_empty()
    }

    /// The capacity fixed at construction.
    pub fn capacity(&self) -> usize {
        self.capacity
    }

    /// The points, in insertion order.
    pub fn points(&self) -> &[Point] {
        &self.points
    }

    /// Mutable access to the points (count stays fixed).
    pub fn points_mut(&mut self) -> &mut [Point] {
        &mut self.points
    }

    /// Axis-aligned bounding box (min, max) of the points, or None when empty.
    pub fn bounds(&self) -> Option<(Point, Point)> {
        bounds(&self.points)
    }
}

/// Axis-aligned bounding box of `points`, or None when there is none.
pub fn bounds<'a>(points: impl IntoIterator<Item = &'a Point>) -> Option<(Point, Point)> {
    let mut it = points.into_iter();
    let first = *it.next()?;
    let (mut lo, mut hi) = (first, first);
    for p in it {
        for k in 0..3 {
            lo[k] = lo[k].min(p[k]);
            hi[k] = hi[k].max(p[k]);
        }
    }
    Some((lo, hi))
}

/// True when all three coordinates are finite.
#[inline]
pub fn is_finite(p: &Point) -> bool {
    p.x.is_finite() && p.y.is_finite() && p.z.is_finite()
}

/// Squared Euclidean distance, the quantity every neighbour search compares.
#[inline]
pub fn dist2(a: &Point, b: &Point) -> Real {
    (a - b).norm_squared()
}
