//! Closed-form eigen-decomposition of a symmetric 3×3 matrix, for the PCA normals.
//!
//! An iterative solver (nalgebra's `SymmetricEigen`) spends most of the normal stage's non-query
//! time on 3×3 matrices. The closed form is the method of Open3D's `FastEigen3x3` and of
//! Geometric Tools' non-iterative symmetric 3×3 solver (D. Eberly, "A Robust Eigensolver for 3×3
//! Symmetric Matrices"): on the matrix scaled to unit max entry, the eigenvalues are the roots of
//! the characteristic cubic by the trigonometric formula; the eigenvector of the eigenvalue that
//! stands apart from the other two (the largest when `det((B − qI)/p) ≥ 0`, else the smallest) is
//! the longest cross product of two rows of `B − λI`, which is well conditioned because that
//! eigenvalue is at least `√3 p` from the others. The remaining pair, which may be (nearly)
//! repeated and where the cubic's roots lose half their digits, is solved as the 2×2 problem in
//! the plane orthogonal to that vector. All three eigenvalues are then Rayleigh quotients of
//! orthonormal vectors, accurate to rounding of the largest like an iterative solver's, so the
//! `λ1 ≤ 1e-10 λ2` collinearity test sees the same values.

use crate::{Real, Vector};
use nalgebra::Matrix3;

/// Eigenvalues of the symmetric `a` in ascending order and the unit eigenvector of the smallest.
///
/// Reads the upper triangle only. A zero (or non-finite-scaled) matrix gives zeros and +z; an
/// isotropic one (all eigenvalues equal to rounding) gives +z, as any vector is an eigenvector.
pub fn symmetric_smallest_eigen(a: &Matrix3<Real>) -> ([Real; 3], Vector) {
    let m = [a[(0, 0)], a[(0, 1)], a[(0, 2)], a[(1, 1)], a[(1, 2)], a[(2, 2)]]
        .iter()
        .fold(0.0, |m: Real, v| m.max(v.abs()));
    if !(m > 0.0 && m.is_finite()) {
        return ([0.0; 3], Vector::z());
    }
    let s = 1.0 / m;
    let b = Matrix3::new(
        a[(0, 0)] * s,
        a[(0, 1)] * s,
        a[(0, 2)] * s,
        a[(0, 1)] * s,
        a[(1, 1)] * s,
        a[(1, 2)] * s,
        a[(0, 2)] * s,
        a[(1, 2)] * s,
        a[(2, 2)] * s,
    );
    let q = (b[(0, 0)] + b[(1, 1)] + b[(2, 2)]) / 3.0;
    let (d0, d1, d2) = (b[(0, 0)] - q, b[(1, 1)] - q, b[(2, 2)] - q);
    let (b01, b02, b12) = (b[(0, 1)], b[(0, 2)], b[(1, 2)]);
    let p2 = d0 * d0 + d1 * d1 + d2 * d2 + 2.0 * (b01 * b01 + b02 * b02 + b12 * b12);
    if p2 < 1e-24 {
        return ([q * m; 3], Vector::z());
    }
    let p = (p2 / 6.0).sqrt();
    // det((B − qI) / p) / 2 = cos 3φ; the roots are q + 2p cos(φ + 2πk/3).
    let det = d0 * (d1 * d2 - b12 * b12) - b01 * (b01 * d2 - b12 * b02) + b02 * (b01 * b12 - d1 * b02);
    let r = (det / (2.0 * p * p * p)).clamp(-1.0, 1.0);
    let phi = r.acos() / 3.0;
    let largest_apart = r >= 0.0;
    let lambda = if largest_apart {
        q + 2.0 * p * phi.cos()
    } else {
        q + 2.0 * p * (phi + 2.0 * std::f64::consts::FRAC_PI_3).cos()
    };
    let w = apart_eigenvector(&b, lambda);
    // Orthonormal u, v spanning the plane ⊥ w (from w's larger components, so no cancellation).
    let u = if w.x.abs() > w.y.abs() {
        Vector::new(-w.z, 0.0, w.x) / (w.x * w.x + w.z * w.z).sqrt()
    } else {
        Vector::new(0.0, w.z, -w.y) / (w.y * w.y + w.z * w.z).sqrt()
    };
    let v = w.cross(&u);
    let (bu, bv) = (b * u, b * v);
    let (m00, m01, m11) = (u.dot(&bu), u.dot(&bv), v.dot(&bv));
    let lw = w.dot(&(b * w));
    // The 2×2 pair: mean ± radius; the smaller's eigenvector from the row without cancellation.
    let (half, mean) = (0.5 * (m00 - m11), 0.5 * (m00 + m11));
    let rad = half.hypot(m01);
    let (lo, hi) = (mean - rad, mean + rad);
    if !largest_apart {
        return ([lw * m, lo * m, hi * m], w);
    }
    let (e0, e1) = if half > 0.0 { (m01, -half - rad) } else { (half - rad, m01) };
    let e = e0 * u + e1 * v;
    let n2 = e.norm_squared();
    let v0 = if n2 > 0.0 { e / n2.sqrt() } else { u };
    ([lo * m, hi * m, lw * m], v0)
}

/// Unit eigenvector of the scaled `b` for its eigenvalue `lambda`, which must be a simple one
/// (apart from the others): the longest cross product of two rows of `b − λI`.
fn apart_eigenvector(b: &Matrix3<Real>, lambda: Real) -> Vector {
    let r0 = Vector::new(b[(0, 0)] - lambda, b[(0, 1)], b[(0, 2)]);
    let r1 = Vector::new(b[(0, 1)], b[(1, 1)] - lambda, b[(1, 2)]);
    let r2 = Vector::new(b[(0, 2)], b[(1, 2)], b[(2, 2)] - lambda);
    let (c01, c02, c12) = (r0.cross(&r1), r0.cross(&r2), r1.cross(&r2));
    let (n01, n02, n12) = (c01.norm_squared(), c02.norm_squared(), c12.norm_squared());
    let (c, n) = if n01 >= n02 && n01 >= n12 {
        (c01, n01)
    } else if n02 >= n12 {
        (c02, n02)
    } else {
        (c12, n12)
    };
    if n > 0.0 { c / n.sqrt() } else { Vector::z() }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Rotation3, SymmetricEigen};

    fn lcg(seed: &mut u64) -> Real {
        *seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        ((*seed >> 11) as Real) / ((1u64 << 53) as Real)
    }

    /// nalgebra's eigenvalues (ascending) and smallest eigenvector.
    fn reference(a: &Matrix3<Real>) -> ([Real; 3], Vector) {
        let e = SymmetricEigen::new(*a);
        let mut o = [0, 1, 2];
        o.sort_by(|&i, &j| e.eigenvalues[i].total_cmp(&e.eigenvalues[j]));
        (o.map(|i| e.eigenvalues[i]), e.eigenvectors.column(o[0]).into_owned())
    }

    /// R diag(l) R^T for a random rotation R.
    fn with_eigenvalues(l: [Real; 3], seed: &mut u64) -> Matrix3<Real> {
        let axis = Vector::new(lcg(seed) - 0.5, lcg(seed) - 0.5, lcg(seed) - 0.5);
        let r = Rotation3::new(axis * 6.0).into_inner();
        r * Matrix3::from_diagonal(&Vector::new(l[0], l[1], l[2])) * r.transpose()
    }

    /// Eigenvalues within `tol` of the largest; the vector within `angle` (rad) of nalgebra's.
    fn check(a: &Matrix3<Real>, tol: Real, angle: Option<Real>) {
        let ((l, v), (lr, vr)) = (symmetric_smallest_eigen(a), reference(a));
        let scale = lr[2].abs().max(lr[0].abs()).max(Real::MIN_POSITIVE);
        for k in 0..3 {
            assert!((l[k] - lr[k]).abs() <= tol * scale, "λ{k}: {l:?} vs {lr:?} for {a}");
        }
        assert!((v.norm() - 1.0).abs() < 1e-12, "{v:?}");
        if let Some(angle) = angle {
            assert!(v.cross(&vr).norm() <= angle, "{v:?} vs {vr:?} for {a} ({l:?})");
        }
        assert!((a * v - l[0] * v).norm() <= 1e-9 * scale, "residual for {a}");
    }

    #[test]
    fn random_symmetric_matrices_match_nalgebra() {
        let mut s = 11;
        for _ in 0..20_000 {
            let e: Vec<Real> =
                (0..6).map(|_| (lcg(&mut s) - 0.5) * 10f64.powi((lcg(&mut s) * 6.0) as i32 - 3)).collect();
            let a = Matrix3::new(e[0], e[1], e[2], e[1], e[3], e[4], e[2], e[4], e[5]);
            let (lr, _) = reference(&a);
            let gap = (lr[1] - lr[0]) / lr[2].abs().max(lr[0].abs());
            check(&a, 1e-13, (gap > 1e-6).then_some(1e-9 / gap));
        }
    }

    #[test]
    fn nearly_planar_and_nearly_collinear_covariances() {
        let mut s = 5;
        for _ in 0..5000 {
            let (a, b) = (1e-4 * (0.2 + lcg(&mut s)), 1e-4 * (0.2 + lcg(&mut s)));
            let flat = 10f64.powf(-2.0 - 12.0 * lcg(&mut s));
            // Planar: two large, one tiny (round or elongated patches).
            check(&with_eigenvalues([a * flat, a, b], &mut s), 1e-13, Some(1e-10));
            check(&with_eigenvalues([a * flat, a, a * (1.0 + 1e-9)], &mut s), 1e-13, Some(1e-10));
            // Collinear: one large, two tiny (the normal is ill-defined; the values must be right).
            let m = with_eigenvalues([b * flat * 0.3, b * flat, b], &mut s);
            check(&m, 1e-13, None);
            let (l, _) = symmetric_smallest_eigen(&m);
            assert!(l[1] <= 2.0 * b * flat + 1e-15 * b, "{l:?}");
        }
    }

    #[test]
    fn exactly_collinear_points_keep_a_zero_middle_eigenvalue() {
        // Covariance of points on a tilted line: rank one up to rounding, as the flag expects.
        let mut s = 3;
        for _ in 0..2000 {
            let d = Vector::new(lcg(&mut s) - 0.5, lcg(&mut s) - 0.5, lcg(&mut s) - 0.5).normalize();
            let a = d * d.transpose() * (1e-4 * lcg(&mut s) + 1e-6);
            let (l, _) = symmetric_smallest_eigen(&a);
            let (lr, _) = reference(&a);
            assert!(l[1] <= l[2] * 1e-10 && lr[1] <= lr[2] * 1e-10, "{l:?} vs {lr:?}");
            assert!((l[2] - lr[2]).abs() <= 1e-13 * lr[2]);
        }
    }

    #[test]
    fn degenerate_matrices() {
        assert_eq!(symmetric_smallest_eigen(&Matrix3::zeros()), ([0.0; 3], Vector::z()));
        let (l, v) = symmetric_smallest_eigen(&(Matrix3::identity() * 2.5e-5));
        assert_eq!((l, v), ([2.5e-5; 3], Vector::z()));
        // Isotropic up to rounding, and a double smallest eigenvalue (any vector in its plane).
        check(&with_eigenvalues([1.0, 1.0 + 1e-14, 1.0 - 1e-14], &mut 1), 1e-13, None);
        let m = with_eigenvalues([0.2, 0.2, 3.0], &mut 2);
        check(&m, 1e-13, None);
        let m = with_eigenvalues([0.0, 0.0, 3.0], &mut 4);
        check(&m, 1e-13, None);
        // Diagonal and negative definite.
        check(&Matrix3::from_diagonal(&Vector::new(3.0, 1.0, 2.0)), 1e-15, Some(1e-12));
        check(&Matrix3::from_diagonal(&Vector::new(-3.0, -1.0, -2.0)), 1e-15, Some(1e-12));
        let (_, v) = symmetric_smallest_eigen(&Matrix3::from_diagonal(&Vector::new(3.0, 1.0, 2.0)));
        assert!((v.y.abs() - 1.0).abs() < 1e-15);
    }
}
