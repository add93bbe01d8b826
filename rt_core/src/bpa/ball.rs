//! Geometry of one ball: where a ball of radius ρ touching three points sits, and the small tests
//! (normal compatibility, coplanarity, segment distance) the pivot and the seed search apply.
//!
//! Paper references are to Bernardini et al. 1999, "The Ball-Pivoting Algorithm for Surface
//! Reconstruction" (IEEE TVCG 5(4)); thresholds follow Open3D's `SurfaceReconstructionBallPivoting`.

use crate::{Point, Real, Vector};

/// Tolerance of the sign tests on normals (Open3D's `-1e-16`): a dot product above `-NORMAL_EPS`
/// counts as "same side".
pub(super) const NORMAL_EPS: Real = 1e-16;

/// Below this triple product four points count as coplanar, and below this distance two segments
/// count as touching (Open3D's `1e-12`; absolute, in m³ and m).
pub(super) const COPLANAR_EPS: Real = 1e-12;

/// Centre of the ρ-ball through `p1, p2, p3` on the side their normals point to (paper Sec. 4,
/// "ball center": the circumcentre lifted by `sqrt(ρ² − r_c²)` along the triangle normal).
///
/// The circumcentre is the barycentric combination with weights `a(b+c−a)`, `b(c+a−b)`,
/// `c(a+b−c)` (a, b, c the squared lengths of the sides opposite p1, p2, p3); their sum is
/// `16·area²`, the squared circumradius is `a·b·c / (16·area²)`, and the cross product of two
/// sides has length `2·area`, which saves normalising it. `None` when the triangle is (nearly)
/// degenerate (`16·area² < 1e-16`, Open3D's threshold) or its circumradius exceeds ρ.
#[inline]
pub(super) fn ball_center(p: [&Point; 3], n: [&Vector; 3], radius: Real) -> Option<Point> {
    let (p1, p2, p3) = (p[0], p[1], p[2]);
    let (e2, e3) = (p2 - p1, p3 - p1);
    let c = e2.norm_squared();
    let b = e3.norm_squared();
    let a = (p3 - p2).norm_squared();
    let beta = b * (a + c - b);
    let gamma = c * (a + b - c);
    let abg = a * (b + c - a) + beta + gamma;
    if abg.is_nan() || abg < 1e-16 {
        return None;
    }
    let inv = 1.0 / abg;
    let height2 = radius * radius - a * b * c * inv;
    if height2.is_nan() || height2 < 0.0 {
        return None;
    }
    let centre = p1 + (beta * inv) * e2 + (gamma * inv) * e3;
    // |e2 × e3| = 2·area = sqrt(abg) / 2.
    let cross = e2.cross(&e3);
    let lift = 2.0 * (height2 * inv).sqrt();
    let pt_n = n[0] + n[1] + n[2];
    // Open3D normalises the summed normal first; the sign of the dot product is the same.
    let lift = if cross.dot(&pt_n) < 0.0 { -lift } else { lift };
    let ball = centre + lift * cross;
    if ball.x.is_finite() && ball.y.is_finite() && ball.z.is_finite() { Some(ball) } else { None }
}

/// Unit normal of `(a, b, c)` by the right-hand rule; zero for a degenerate triangle.
#[inline]
pub(super) fn face_normal(a: &Point, b: &Point, c: &Point) -> Vector {
    let n = (b - a).cross(&(c - a));
    let len = n.norm();
    if len > 0.0 { n / len } else { n }
}

/// Paper Sec. 4.2 "compatible" triangle: after orienting the face normal toward `n0`, all three
/// vertex normals lie on its positive side (within [`NORMAL_EPS`]).
///
/// Without the normalisation when it cannot matter: for the unnormalised face normal g, a dot
/// product `d = g·n` with `|d| > |g|₁ (1e-12 |n|₁ + 1e-15)` has (with rounding of every step
/// bounded by a few ulp of `|g|₁ |n|₁`) the sign of the normalised one, whose magnitude then exceeds
/// 1e-15 > [`NORMAL_EPS`]; so if all three are that far from zero the signs decide. Otherwise (and
/// for tiny, huge or non-finite input) the test is computed exactly as stated.
#[inline]
pub(super) fn is_compatible(p: [&Point; 3], n: [&Vector; 3]) -> bool {
    let g = (p[1] - p[0]).cross(&(p[2] - p[0]));
    if let (Some(s0), Some(s1), Some(s2)) = (clear_sign(&g, n[0]), clear_sign(&g, n[1]), clear_sign(&g, n[2]))
    {
        // Oriented toward n0, the face normal has a positive dot with n0, and with n1 and n2 iff
        // their signs agree with n0's.
        return s1 == s0 && s2 == s0;
    }
    is_compatible_exact(p, n)
}

/// `Some(g · n > 0)` when that sign is also the sign of `face_normal · n` and that dot product is
/// not within [`NORMAL_EPS`] of zero (see [`is_compatible`]); `None` when it might be.
#[inline]
fn clear_sign(g: &Vector, n: &Vector) -> Option<bool> {
    let g1 = g.x.abs() + g.y.abs() + g.z.abs();
    let d = g.dot(n);
    let bound = g1 * (1e-12 * (n.x.abs() + n.y.abs() + n.z.abs()) + 1e-15);
    (g1 > 1e-100 && d.abs() > bound).then_some(d > 0.0)
}

/// `face_normal(a, b, c) · n > −NORMAL_EPS`, without the normalisation when it cannot matter (as in
/// [`is_compatible`]).
#[inline]
pub(super) fn faces_along(a: &Point, b: &Point, c: &Point, n: &Vector) -> bool {
    match clear_sign(&(b - a).cross(&(c - a)), n) {
        Some(positive) => positive,
        None => face_normal(a, b, c).dot(n) > -NORMAL_EPS,
    }
}

/// [`is_compatible`] by its definition.
#[inline]
fn is_compatible_exact(p: [&Point; 3], n: [&Vector; 3]) -> bool {
    let mut f = face_normal(p[0], p[1], p[2]);
    if f.dot(n[0]) < -NORMAL_EPS {
        f = -f;
    }
    f.dot(n[0]) > -NORMAL_EPS && f.dot(n[1]) > -NORMAL_EPS && f.dot(n[2]) > -NORMAL_EPS
}

/// Open3D's (signed) coplanarity test `(p1 − p0) · ((p2 − p0) × (p3 − p0)) < 1e-12`.
///
/// Signed on purpose, as in Open3D: a negative triple product also counts, so the segment test
/// that follows it decides; it only fires for candidates exactly in the plane of the triangle.
#[inline]
pub(super) fn points_coplanar(p0: &Point, p1: &Point, p2: &Point, p3: &Point) -> bool {
    (p1 - p0).dot(&(p2 - p0).cross(&(p3 - p0))) < COPLANAR_EPS
}

/// Minimum distance between the segments `[p0, p1]` and `[q0, q1]` (closest points by clamped
/// parameters, Ericson, "Real-Time Collision Detection" Sec. 5.1.9).
pub(super) fn segment_distance(p0: &Point, p1: &Point, q0: &Point, q1: &Point) -> Real {
    let d1 = p1 - p0;
    let d2 = q1 - q0;
    let r = p0 - q0;
    let a = d1.norm_squared();
    let e = d2.norm_squared();
    let f = d2.dot(&r);
    let tiny = Real::MIN_POSITIVE;
    let (s, t) = if a <= tiny && e <= tiny {
        (0.0, 0.0)
    } else if a <= tiny {
        (0.0, (f / e).clamp(0.0, 1.0))
    } else {
        let c = d1.dot(&r);
        if e <= tiny {
            ((-c / a).clamp(0.0, 1.0), 0.0)
        } else {
            let b = d1.dot(&d2);
            let denom = a * e - b * b;
            let s = if denom > 0.0 { ((b * f - c * e) / denom).clamp(0.0, 1.0) } else { 0.0 };
            let t = (b * s + f) / e;
            if t < 0.0 {
                ((-c / a).clamp(0.0, 1.0), 0.0)
            } else if t > 1.0 {
                (((b - c) / a).clamp(0.0, 1.0), 1.0)
            } else {
                (s, t)
            }
        }
    };
    ((p0 + d1 * s) - (q0 + d2 * t)).norm()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ball_centre_is_at_radius_from_all_three_points_on_the_normal_side() {
        let p = [Point::new(0.0, 0.0, 1.0), Point::new(0.004, 0.0, 1.0), Point::new(0.0, 0.005, 1.0)];
        let n = Vector::new(0.0, 0.0, -1.0);
        let c = ball_center([&p[0], &p[1], &p[2]], [&n, &n, &n], 0.01).unwrap();
        for q in &p {
            assert!(((c - q).norm() - 0.01).abs() < 1e-12);
        }
        assert!(c.z < 1.0);
        // Too small a ball, collinear and duplicate points have no centre.
        assert!(ball_center([&p[0], &p[1], &p[2]], [&n, &n, &n], 0.001).is_none());
        let l = Point::new(0.008, 0.0, 1.0);
        assert!(ball_center([&p[0], &p[1], &l], [&n, &n, &n], 0.01).is_none());
        assert!(ball_center([&p[0], &p[0], &p[1]], [&n, &n, &n], 0.01).is_none());
    }

    #[test]
    fn sign_shortcuts_agree_with_the_normalised_tests() {
        let mut s = 7u64;
        let mut r = || {
            s = s.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            (s >> 11) as Real / (1u64 << 53) as Real - 0.5
        };
        let mut fast = 0;
        for i in 0..200_000 {
            // Triangles of a few mm, some nearly degenerate, with unit, tiny and (nearly) in-plane
            // normals, so both the shortcut and the fallback are exercised.
            let scale = [1e-2, 1e-3, 1e-9, 1e-40][i % 4];
            let a = Point::new(r(), r(), 1.0 + r());
            let b = a + Vector::new(r(), r(), r()) * scale;
            let c = if i % 7 == 0 { a + (b - a) * 2.0 } else { a + Vector::new(r(), r(), r()) * scale };
            let f = (b - a).cross(&(c - a));
            let mut n = [(); 3].map(|_| Vector::new(r(), r(), r()));
            if i % 5 == 0 {
                // Orthogonal to the face up to rounding.
                n[1] = n[1] - f * (f.dot(&n[1]) / f.norm_squared().max(Real::MIN_POSITIVE));
            }
            if i % 11 == 0 {
                n[2] *= 1e-14;
            }
            for v in &mut n[..] {
                if i % 3 == 0 {
                    *v = v.normalize();
                }
            }
            let (p, nn) = ([&a, &b, &c], [&n[0], &n[1], &n[2]]);
            assert_eq!(is_compatible(p, nn), is_compatible_exact(p, nn), "{p:?} {nn:?}");
            for v in &n {
                assert_eq!(faces_along(&a, &b, &c, v), face_normal(&a, &b, &c).dot(v) > -NORMAL_EPS);
            }
            fast += clear_sign(&f, &n[0]).is_some() as usize;
        }
        assert!(fast > 100_000, "{fast}");
    }

    #[test]
    fn segment_distance_cases() {
        let o = Point::origin();
        let x = Point::new(1.0, 0.0, 0.0);
        let y0 = Point::new(0.5, -1.0, 1.0);
        let y1 = Point::new(0.5, 1.0, 1.0);
        assert!((segment_distance(&o, &x, &y0, &y1) - 1.0).abs() < 1e-12);
        let far = Point::new(3.0, 0.0, 0.0);
        assert!((segment_distance(&o, &x, &far, &Point::new(4.0, 0.0, 0.0)) - 2.0).abs() < 1e-12);
        assert!(segment_distance(&o, &o, &o, &x) < 1e-15);
    }
}
