//! Closed-form rigid alignment of weighted point pairs: the minimiser of Eq. (1),
//! E(T) = Σ wᵢ ‖qᵢ − T pᵢ‖², by Umeyama (1991) / Kabsch without scale.
//!
//! With weighted centroids p̄, q̄ and the cross-covariance H = Σ wᵢ (pᵢ − p̄)(qᵢ − q̄)ᵀ = U S Vᵀ,
//! R = V diag(1, 1, sign det(V Uᵀ)) Uᵀ and t = q̄ − R p̄. Sums are accumulated relative to fixed
//! offsets (about the clouds' centres) so that metre-scale coordinates do not cancel away the
//! millimetre-scale spread in H.

use crate::{Point, Real, Vector};
use nalgebra::{Isometry3, Matrix3, Rotation3, Translation3, UnitQuaternion};

/// Running weighted sums of point pairs; `Copy` and fixed size, so clearing is free.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PairSums {
    /// Offset subtracted from every p.
    pub op: Vector,
    /// Offset subtracted from every q.
    pub oq: Vector,
    /// Σ w.
    pub w: Real,
    /// Σ w p (offset).
    pub p: Vector,
    /// Σ w q (offset).
    pub q: Vector,
    /// Σ w p qᵀ (offset).
    pub pq: Matrix3<Real>,
}

impl PairSums {
    /// Empty sums with the given offsets.
    pub fn new(op: Vector, oq: Vector) -> Self {
        Self { op, oq, w: 0.0, p: Vector::zeros(), q: Vector::zeros(), pq: Matrix3::zeros() }
    }

    /// Adds the pair (p, q) with weight w.
    #[inline]
    pub fn add(&mut self, p: &Point, q: &Point, w: Real) {
        let (a, b) = (p.coords - self.op, q.coords - self.oq);
        self.w += w;
        self.p += w * a;
        self.q += w * b;
        self.pq += (w * a) * b.transpose();
    }
}

/// The rigid T minimising Σ w ‖q − T p‖², or None when the pairs do not determine it
/// (no weight, or a non-finite result).
pub fn rigid_from_sums(s: &PairSums) -> Option<Isometry3<Real>> {
    if s.w.is_nan() || s.w <= 0.0 {
        return None;
    }
    let pm = s.p / s.w;
    let qm = s.q / s.w;
    let h = s.pq - s.w * pm * qm.transpose();
    let svd = h.svd(true, true);
    let (u, vt) = (svd.u?, svd.v_t?);
    let v = vt.transpose();
    let d = (v * u.transpose()).determinant().signum();
    let r = v * Matrix3::from_diagonal(&Vector::new(1.0, 1.0, d)) * u.transpose();
    if !r.iter().all(|x| x.is_finite()) {
        return None;
    }
    let rot = Rotation3::from_matrix_unchecked(r);
    // Back from offset coordinates: q = R (p − op) + oq + (q̄ − R p̄) ⇒ t = oq + q̄ − R (op + p̄).
    let t = s.oq + qm - r * (s.op + pm);
    Some(Isometry3::from_parts(Translation3::from(t), UnitQuaternion::from_rotation_matrix(&rot)))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn recovers_a_known_motion_exactly() {
        let t = Isometry3::new(Vector::new(0.03, -0.02, 0.05), Vector::new(0.1, -0.05, 0.2));
        let pts: Vec<Point> = (0..50)
            .map(|i| {
                Point::new(
                    (i % 7) as Real * 0.03,
                    (i / 7) as Real * 0.02,
                    1.0 + ((i * 13) % 5) as Real * 0.01,
                )
            })
            .collect();
        let mut s = PairSums::new(Vector::new(0.1, 0.1, 1.0), Vector::new(0.1, 0.1, 1.0));
        for p in &pts {
            s.add(p, &(t * p), 1.0);
        }
        let est = rigid_from_sums(&s).unwrap();
        assert!((est.translation.vector - t.translation.vector).norm() < 1e-12);
        assert!(est.rotation.angle_to(&t.rotation) < 1e-12);
    }

    #[test]
    fn reflections_are_excluded_and_empty_sums_give_none() {
        assert!(rigid_from_sums(&PairSums::new(Vector::zeros(), Vector::zeros())).is_none());
        // Planar points mirrored through their plane: the best rotation, not the reflection.
        let mut s = PairSums::new(Vector::zeros(), Vector::zeros());
        for i in 0..10 {
            let p = Point::new(i as Real * 0.01, (i * i) as Real * 0.001, 0.0);
            s.add(&p, &p, 1.0);
        }
        let est = rigid_from_sums(&s).unwrap();
        assert!((est.rotation.to_rotation_matrix().matrix().determinant() - 1.0).abs() < 1e-12);
    }
}
