//! Ball-on-back contact, standing in for the HSR's wrist force sensor.
//!
//! The nearest surface point to the ball's centre is found by Gauss-Newton on (u, v) (at most
//! [`MAX_ITERATIONS`] steps, started from the centre's position in the body frame); the signed
//! distance is measured along the normal there (beside the patch, to its rim). The force is a linear spring-damper on the
//! penetration, never pulling (foam does not stick).

use rt_core::{Point, Vector};

use super::pose::BodyPose;

/// Bound on the projection's iterations; 3–5 suffice for a ball within a few cm of the back.
pub const MAX_ITERATIONS: usize = 12;

/// The ball + soft tissue as one spring.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SpringModel {
    /// N/m; default 300: a soft foam ball on a clothed back gives ~3 N at 1 cm, the gentle
    /// stroking force range.
    pub stiffness_n_m: f64,
    /// N·s/m on the penetration rate; default 0 (pure spring).
    pub damping_n_s_m: f64,
}

impl Default for SpringModel {
    fn default() -> Self {
        Self { stiffness_n_m: 300.0, damping_n_s_m: 0.0 }
    }
}

/// The result of one contact query, camera frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Contact {
    /// Signed distance from the ball's surface to the back (m); negative = penetrating.
    pub penetration_m: f64,
    /// Force magnitude on the ball (N), 0 when apart.
    pub force_n: f64,
    /// Force on the ball: along the back's outward normal at the nearest point (at the rim, from
    /// the rim toward the centre).
    pub force: Vector,
    /// Nearest point on the back.
    pub nearest: Point,
    /// Its surface parameter (u, v).
    pub uv: [f64; 2],
    /// True when the nearest point is on the patch's boundary (the ball is beside the back, the
    /// distance is then only along the edge's normal).
    pub at_edge: bool,
}

/// Contact of a ball (centre, radius) with the back; `penetration_rate_m_s` is d(penetration)/dt
/// (negative while pressing in), used by the damping term.
pub fn contact(
    pose: &BodyPose,
    centre: &Point,
    radius: f64,
    penetration_rate_m_s: f64,
    spring: &SpringModel,
) -> Contact {
    let shape = pose.shape;
    let ([u0, u1], [v0, v1]) = shape.uv_bounds();
    let local = pose.to_camera().inverse_transform_point(centre);
    let (mut u, mut v) = (local.x.clamp(u0, u1), (local.y + 0.5 * shape.height).clamp(v0, v1));
    let mut s = pose.eval(u, v);
    for _ in 0..MAX_ITERATIONS {
        let d = centre - s.p;
        // Normal equations of min |p(u, v) − c|² for the 2×2 step.
        let (a, b, c) = (s.du.dot(&s.du), s.du.dot(&s.dv), s.dv.dot(&s.dv));
        let (g0, g1) = (s.du.dot(&d), s.dv.dot(&d));
        let det = a * c - b * b;
        if det.abs() < 1e-18 {
            break;
        }
        let (du, dv) = ((c * g0 - b * g1) / det, (a * g1 - b * g0) / det);
        let (nu, nv) = ((u + du).clamp(u0, u1), (v + dv).clamp(v0, v1));
        let moved = (nu - u).abs() + (nv - v).abs();
        (u, v) = (nu, nv);
        s = pose.eval(u, v);
        if moved < 1e-10 {
            break;
        }
    }
    let n = s.normal();
    let eps = 1e-9;
    let at_edge = u <= u0 + eps || u >= u1 - eps || v <= v0 + eps || v >= v1 - eps;
    // Beside the patch the nearest point is on its rim, and the distance along the rim's normal
    // says nothing: a ball far below a bowed back's lower edge lies behind that normal's plane
    // (a spurious "penetration" of 9 cm, 27 N, was seen 68 cm away). The rim is touched only
    // within a radius of it. Nor does the normal distance mean anything from a point more than
    // a diameter away: from a ball 60 cm in front of a twisted back the projection can stop on
    // the back's flank a hair inside the rim, whose normal turns sideways (20 N tripped a
    // retreat); a pressing ball's centre is within its radius of the surface point under it.
    let gap = (centre - s.p).norm();
    let penetration_m =
        if at_edge || gap > 2.0 * radius { gap - radius } else { (centre - s.p).dot(&n) - radius };
    let force_n = if penetration_m < 0.0 {
        (-spring.stiffness_n_m * penetration_m - spring.damping_n_s_m * penetration_rate_m_s).max(0.0)
    } else {
        0.0
    };
    let push = if at_edge { (centre - s.p).try_normalize(1e-12).unwrap_or(n) } else { n };
    Contact { penetration_m, force_n, force: force_n * push, nearest: s.p, uv: [u, v], at_edge }
}
