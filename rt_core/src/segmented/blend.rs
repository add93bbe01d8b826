//! Blending band transforms along the axis: the pose a stroke path sample is moved with.
//!
//! Between the centres c_k and c_{k+1} the transform at s is the interpolation of T_k and
//! T_{k+1} with the hat weight f = (s − c_k) / h: rotation by spherical linear interpolation
//! (slerp), translation by linear interpolation of where the two transforms take the axis point
//! a(s) = o + s d. Interpolating the images of a(s) rather than the raw translation vectors keeps
//! the blend independent of where the camera's origin is (the vectors differ by (I − ΔR) times
//! a metre-scale lever arm). Beyond the end centres the end band's transform holds (the hats
//! are clamped the same way in the fit).

use super::bands::{Axis, Bands, MAX_SEGMENTS};
use crate::{Point, Real};
use nalgebra::{Isometry3, Translation3, UnitQuaternion};

/// Slerp from `a` (f = 0) to `b` (f = 1) along the shorter arc. The 4-D angle is taken as
/// 2·atan2(‖a − b‖, ‖a + b‖) (accurate near 0, unlike acos of the dot product); below 1e-9 rad
/// it is a normalised linear blend, which agrees to rounding there.
pub fn slerp(a: &UnitQuaternion<Real>, b: &UnitQuaternion<Real>, f: Real) -> UnitQuaternion<Real> {
    let (qa, mut qb) = (a.coords, b.coords);
    if qa.dot(&qb) < 0.0 {
        qb = -qb;
    }
    let omega = 2.0 * (qa - qb).norm().atan2((qa + qb).norm());
    let (wa, wb) = if omega < 1e-9 {
        (1.0 - f, f)
    } else {
        let s = omega.sin();
        (((1.0 - f) * omega).sin() / s, (f * omega).sin() / s)
    };
    UnitQuaternion::new_normalize(nalgebra::Quaternion::from(wa * qa + wb * qb))
}

/// The blend of `a` (f = 0) and `b` (f = 1) about `pivot`: R = slerp(R_a, R_b, f) and
/// T(pivot) = (1 − f) a(pivot) + f b(pivot).
pub fn blend(a: &Isometry3<Real>, b: &Isometry3<Real>, f: Real, pivot: &Point) -> Isometry3<Real> {
    let r = slerp(&a.rotation, &b.rotation, f);
    let y = (1.0 - f) * (a * pivot).coords + f * (b * pivot).coords;
    Isometry3::from_parts(Translation3::from(y - r * pivot.coords), r)
}

/// Band transforms along the axis (q ≈ T(s) p for a model point p with axis coordinate s).
/// Fixed size and `Copy`: the tracker hands it to the control thread by value.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SegmentedPose {
    transforms: [Isometry3<Real>; MAX_SEGMENTS],
    centres: [Real; MAX_SEGMENTS],
    bands: Bands,
    axis: Axis,
}

impl Default for SegmentedPose {
    /// Two identity bands around s = 0 along z: a placeholder until the first step fills it.
    fn default() -> Self {
        let bands = Bands { count: 2, first_centre: -0.5, spacing: 1.0 };
        let axis = Axis { origin: Point::origin(), dir: nalgebra::Vector3::z() };
        Self::uniform(&Isometry3::identity(), &bands, &axis)
    }
}

impl SegmentedPose {
    /// Every band at `t` (the rigid pose, e.g. when the refinement is disabled).
    pub fn uniform(t: &Isometry3<Real>, bands: &Bands, axis: &Axis) -> Self {
        Self {
            transforms: [*t; MAX_SEGMENTS],
            centres: std::array::from_fn(|k| bands.centre(k.min(bands.count - 1))),
            bands: *bands,
            axis: *axis,
        }
    }

    /// Bands carrying `transforms` (one per band, upper back first), e.g. a deformation built by
    /// hand to check what is computed from it; None when the count is not the bands'.
    pub fn from_transforms(transforms: &[Isometry3<Real>], bands: &Bands, axis: &Axis) -> Option<Self> {
        if transforms.len() != bands.count {
            return None;
        }
        let mut pose = Self::uniform(&Isometry3::identity(), bands, axis);
        pose.transforms[..bands.count].copy_from_slice(transforms);
        Some(pose)
    }

    /// Replaces band k's transform (k < [`SegmentedPose::len`]).
    pub(crate) fn set(&mut self, k: usize, t: Isometry3<Real>) {
        self.transforms[k] = t;
    }

    /// K, the number of bands.
    pub fn len(&self) -> usize {
        self.bands.count
    }

    /// Always false (K ≥ 2); for clippy's `len_without_is_empty`.
    pub fn is_empty(&self) -> bool {
        self.bands.count == 0
    }

    /// The band transforms T_0 … T_{K−1}, upper back first.
    pub fn transforms(&self) -> &[Isometry3<Real>] {
        &self.transforms[..self.bands.count]
    }

    /// The band centres s_k (m along the axis, P's frame).
    pub fn centres(&self) -> &[Real] {
        &self.centres[..self.bands.count]
    }

    /// The spine axis the coordinates refer to.
    pub fn axis(&self) -> &Axis {
        &self.axis
    }

    /// s(p) = (p − o)·d for a point p in P's frame (e.g. a stroke path sample).
    pub fn axis_coordinate(&self, p: &Point) -> Real {
        self.axis.coordinate(p)
    }

    /// The blended transform at axis coordinate s (see the module comment); NaN s gives a NaN
    /// transform.
    pub fn transform_at(&self, s: Real) -> Isometry3<Real> {
        let (k, f) = self.bands.hat(s);
        blend(&self.transforms[k], &self.transforms[k + 1], f, &self.axis.point_at(s))
    }

    /// A model point moved with its local transform: T(s(p)) p.
    pub fn transform_point(&self, p: &Point) -> Point {
        self.transform_at(self.axis_coordinate(p)) * p
    }
}
