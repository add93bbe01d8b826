//! Q into P's frame under the piecewise-rigid model: the inverse of the blended band transforms,
//! precomputed once per pass so that each point costs one dot product and two 3×3 products.
//!
//! Why a type of its own: the refinement's association and the model-support test
//! ([`crate::support`]) must map a q the same way. The support test at the one rigid T drops
//! the points of a twisted band that the band transform would place inside the model's mask
//! (the lower back's edge on the side it turned toward), and with them the evidence of the turn.

use super::bands::{Bands, MAX_SEGMENTS};
use super::layout::Layout;
use crate::{Point, Real, Vector};
use nalgebra::{Isometry3, Matrix3};

/// The blended inverse of K band transforms (stack only: built per frame, allocates nothing).
#[derive(Debug, Clone, Copy)]
pub struct BandMap {
    bands: Bands,
    /// s(global⁻¹q) = g·q + g0: the axis coordinate that picks the two bands.
    g: Vector,
    g0: Real,
    inv: [(Matrix3<Real>, Vector); MAX_SEGMENTS],
}

/// Rotation matrix and translation of T⁻¹: a matrix product per point costs half a quaternion
/// rotation.
pub fn inverse_parts(t: &Isometry3<Real>) -> (Matrix3<Real>, Vector) {
    let inv = t.inverse();
    (inv.rotation.to_rotation_matrix().into_inner(), inv.translation.vector)
}

impl BandMap {
    /// The map for band transforms `t` (P → Q), the bands picked at the axis coordinate of
    /// `global`⁻¹q (the rigid T the bands are relative to).
    pub fn new(layout: &Layout, global: &Isometry3<Real>, t: &[Isometry3<Real>; MAX_SEGMENTS]) -> Self {
        let axis = &layout.axis;
        let (rg, tg) = inverse_parts(global);
        Self {
            bands: layout.bands,
            g: rg.transpose() * axis.dir,
            g0: axis.dir.dot(&(tg - axis.origin.coords)),
            inv: std::array::from_fn(|k| inverse_parts(&t[k])),
        }
    }

    /// x = (1 − f) T_k⁻¹q + f T_{k+1}⁻¹q, with (k, f) the hat weights at s(global⁻¹q).
    #[inline]
    pub fn to_model(&self, q: &Point) -> Point {
        let (k, f) = self.bands.hat(self.g.dot(&q.coords) + self.g0);
        let (ra, ta) = &self.inv[k];
        let (rb, tb) = &self.inv[k + 1];
        Point::from((1.0 - f) * (ra * q.coords + ta) + f * (rb * q.coords + tb))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::segmented::bands::Axis;
    use nalgebra::{Translation3, UnitQuaternion};

    fn layout() -> Layout {
        let p: Vec<Point> = (0..400)
            .map(|i| Point::new((i % 20) as Real * 0.02 - 0.2, (i / 20) as Real * 0.02, 1.0))
            .collect();
        let axis = Axis::new(Point::new(0.0, 0.0, 1.0), Vector::y()).expect("axis");
        Layout::new(&p, axis, 4).expect("layout")
    }

    #[test]
    fn equal_bands_map_like_the_rigid_inverse() {
        let l = layout();
        let t = Isometry3::from_parts(
            Translation3::new(0.01, -0.02, 0.03),
            UnitQuaternion::from_euler_angles(0.1, -0.05, 0.2),
        );
        let m = BandMap::new(&l, &t, &[t; MAX_SEGMENTS]);
        for q in [Point::new(0.1, 0.2, 1.1), Point::new(-0.3, 0.35, 0.9), Point::new(0.0, -1.0, 1.0)] {
            assert!((m.to_model(&q) - t.inverse() * q).norm() < 1e-12);
        }
    }

    #[test]
    fn a_point_at_a_band_centre_follows_that_band_alone() {
        let l = layout();
        let g = Isometry3::identity();
        let mut t = [g; MAX_SEGMENTS];
        t[2] = Isometry3::translation(0.0, 0.0, 0.05);
        let m = BandMap::new(&l, &g, &t);
        let s = l.bands.centre(2);
        let q = Point::new(0.05, s, 1.0);
        assert!((m.to_model(&q) - Point::new(0.05, s, 0.95)).norm() < 1e-12);
        // Half-way to the next band centre the two transforms are blended equally.
        let s = 0.5 * (l.bands.centre(2) + l.bands.centre(3));
        let q = Point::new(0.05, s, 1.0);
        assert!((m.to_model(&q) - Point::new(0.05, s, 0.975)).norm() < 1e-12);
    }
}
