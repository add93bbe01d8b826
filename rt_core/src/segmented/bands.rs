//! The spine axis, the bands along it and their linear "hat" weights.
//!
//! A point p of P has the axis coordinate s(p) = (p − o)·d (o, d: the stroke path's start and
//! unit direction, in P's frame). K bands of equal extent h = (s_max − s_min) / K have centres
//! c_k = s_min + (k + ½) h. The hat weights are the linear interpolation weights between the two
//! nearest centres, w_k = 1 − f, w_{k+1} = f with f = (s − c_k) / h, clamped to the end band
//! beyond c_0 and c_{K−1}: they sum to 1 everywhere, so neighbouring bands overlap and blend.

use crate::error::Error;
use crate::{Point, Real, Vector};

/// Largest band count (fixed-size arrays everywhere).
pub const MAX_SEGMENTS: usize = 8;

/// Least extent of the model along the spine axis that bands can be laid over (m).
pub const MIN_EXTENT_M: Real = 1e-3;

/// The spine axis in P's frame: origin and unit direction.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Axis {
    /// Start of the stroke path (upper back).
    pub origin: Point,
    /// Unit direction toward the lower back.
    pub dir: Vector,
}

impl Axis {
    /// Normalises `dir`; errors when either input is not finite or `dir` is (near) zero.
    pub fn new(origin: Point, dir: Vector) -> Result<Self, Error> {
        if !crate::cloud::is_finite(&origin) || !dir.iter().all(|x| x.is_finite()) {
            return Err(Error::NonFinite { what: "segmented spine axis" });
        }
        let n = dir.norm();
        if n < 1e-9 {
            return Err(Error::OutOfRange {
                what: "segmented axis direction norm",
                value: n,
                allowed: "> 1e-9",
            });
        }
        Ok(Self { origin, dir: dir / n })
    }

    /// The spine of a stroke path: from its first sample toward its last (the path runs from
    /// the upper back to the lower back), in the path's own frame.
    pub fn of_path(path: &[crate::path::PathSample]) -> Result<Self, Error> {
        match (path.first(), path.last()) {
            (Some(a), Some(b)) if path.len() >= 2 => Self::new(a.position, b.position - a.position),
            _ => Err(Error::Empty { what: "stroke path for the spine axis (fewer than 2 samples)" }),
        }
    }

    /// The axis coordinate s(p) = (p − o)·d (m).
    #[inline]
    pub fn coordinate(&self, p: &Point) -> Real {
        (p - self.origin).dot(&self.dir)
    }

    /// The axis point o + s d (the pivot the band transforms are blended about).
    #[inline]
    pub fn point_at(&self, s: Real) -> Point {
        self.origin + s * self.dir
    }
}

/// K equal bands along the axis.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Bands {
    /// K (2..=MAX_SEGMENTS).
    pub count: usize,
    /// c_0 (m).
    pub first_centre: Real,
    /// h: band extent and centre spacing (m).
    pub spacing: Real,
}

impl Bands {
    /// K (2..=8) bands of equal extent between `s_min` and `s_max` (at least 1 mm apart).
    pub fn new(count: usize, s_min: Real, s_max: Real) -> Result<Self, Error> {
        if !(2..=MAX_SEGMENTS).contains(&count) {
            let (key, allowed) = ("segmented.segments", "2..=8");
            return Err(Error::InvalidConfig { key, value: count as f64, allowed });
        }
        let extent = s_max - s_min;
        if extent.is_nan() || extent < MIN_EXTENT_M {
            return Err(Error::OutOfRange {
                what: "model extent along the spine axis (m)",
                value: extent,
                allowed: ">= 1e-3 m",
            });
        }
        let spacing = extent / count as Real;
        Ok(Self { count, first_centre: s_min + 0.5 * spacing, spacing })
    }

    /// c_k.
    #[inline]
    pub fn centre(&self, k: usize) -> Real {
        self.first_centre + k as Real * self.spacing
    }

    /// Hat weights at s: (k, f) with weight 1 − f on band k and f on band k + 1 (k ≤ K − 2).
    /// A NaN s gives a NaN f (it propagates, it is never mistaken for a band).
    #[inline]
    pub fn hat(&self, s: Real) -> (usize, Real) {
        let u = ((s - self.first_centre) / self.spacing).clamp(0.0, (self.count - 1) as Real);
        let k = (u as usize).min(self.count - 2);
        (k, u - k as Real)
    }

    /// The band whose extent holds s (the nearest centre).
    #[inline]
    pub fn band_of(&self, s: Real) -> usize {
        let (k, f) = self.hat(s);
        if f > 0.5 { k + 1 } else { k }
    }
}
