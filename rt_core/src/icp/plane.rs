//! Point-to-plane Gauss-Newton step (Chen & Medioni 1991), using P's normals:
//! minimise Σ wᵢ ((T pᵢ − qᵢ) · nᵢ)² linearised about the current T, with nᵢ = R n(pᵢ).
//!
//! For a small motion (ω, τ) about the centre c, y ↦ y + ω × (y − c) + τ, so the residual's
//! Jacobian is Jᵢ = [ (yᵢ − c) × nᵢ ; nᵢ ] and the step solves (Σ w J Jᵀ) δ = −Σ w J r. The same
//! J Jᵀ, with the rotation rows divided by a length scale, is the constraint matrix whose
//! smallest eigenvalue says how well the geometry pins each motion (see `health.rs`).

use crate::{Point, Real, Vector};
use nalgebra::{Isometry3, Matrix6, Rotation3, Translation3, UnitQuaternion, Vector6};

/// Normal equations of the point-to-plane problem, accumulated per pair.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlaneSums {
    /// Σ w J Jᵀ, lower triangle (the upper is not kept up to date: read it through
    /// [`PlaneSums::symmetric`]).
    pub h: Matrix6<Real>,
    /// Σ w J r.
    pub g: Vector6<Real>,
    /// Σ w.
    pub w: Real,
}

impl Default for PlaneSums {
    fn default() -> Self {
        Self { h: Matrix6::zeros(), g: Vector6::zeros(), w: 0.0 }
    }
}

/// The Jacobian row of one pair: [(y − c) × n ; n].
#[inline]
pub fn jacobian(y: &Point, c: &Point, n: &Vector) -> Vector6<Real> {
    let m = (y - c).cross(n);
    Vector6::new(m.x, m.y, m.z, n.x, n.y, n.z)
}

impl PlaneSums {
    /// Adds the pair: y = T p (model point moved into Q), its normal n, the observed q.
    #[inline]
    pub fn add(&mut self, y: &Point, n: &Vector, q: &Point, c: &Point, w: Real) {
        let j = jacobian(y, c, n);
        let r = (y - q).dot(n);
        // Rank-1 update of the lower triangle in place (Cholesky reads only it, see `step`).
        self.h.syger(w, &j, &j, 1.0);
        self.g += (w * r) * j;
        self.w += w;
    }

    /// Adds a residual `r` of another kind whose gradient in y = T p is `n` (e.g. the
    /// photometric one, [`crate::segmented::photometric`]): the same Jacobian form
    /// [(y − c) × n ; n].
    #[inline]
    pub fn add_residual(&mut self, y: &Point, n: &Vector, r: Real, c: &Point, w: Real) {
        let j = jacobian(y, c, n);
        self.h.syger(w, &j, &j, 1.0);
        self.g += (w * r) * j;
        self.w += w;
    }

    /// Σ w J Jᵀ in full: [`PlaneSums::add`] accumulates its lower triangle only.
    pub fn symmetric(&self) -> Matrix6<Real> {
        let mut h = self.h;
        h.fill_upper_triangle_with_lower_triangle();
        h
    }

    /// The updated transform after one Gauss-Newton step from `t`, or None if singular.
    pub fn step(&self, t: &Isometry3<Real>, c: &Point) -> Option<Isometry3<Real>> {
        let chol = self.symmetric().cholesky()?;
        let d = -chol.solve(&self.g);
        if !d.iter().all(|x| x.is_finite()) {
            return None;
        }
        let rot = Rotation3::new(Vector::new(d[0], d[1], d[2]));
        // y ↦ R_ω (y − c) + c + τ, applied after t.
        let tr = c.coords + Vector::new(d[3], d[4], d[5]) - rot * c.coords;
        let inc = Isometry3::from_parts(Translation3::from(tr), UnitQuaternion::from_rotation_matrix(&rot));
        Some(inc * t)
    }
}
