//! Exact ray casts of the round primitives (balls and capsules) for a whole image: what depends
//! only on the primitive is computed once, and a hit's normal only where the hit wins the depth
//! test. The arithmetic, and its order, is that of casting every ray from scratch, so the
//! results are the same to the last bit.

use rt_core::{Real, Vector};

/// Which surface of a primitive a ray hit, to compute the normal there when it is needed.
#[derive(Debug, Clone, Copy)]
pub enum Part {
    /// A ball, or a capsule's end ball (0 at `a`, 1 at `b`).
    End(usize),
    /// A capsule's cylindrical side, `y` = (hit − a)·(b − a).
    Side {
        /// See [`Part::Side`].
        y: Real,
    },
}

/// A ball of radius `r` about `c` (camera frame), with |c|² − r².
#[derive(Debug, Clone, Copy)]
pub struct Ball {
    c: Vector,
    r: Real,
    k: Real,
}

impl Ball {
    fn new(c: Vector, r: Real) -> Self {
        Self { c, r, k: c.norm_squared() - r * r }
    }

    /// Nearest positive hit of the unit ray `d` from the origin (ray–sphere quadratic).
    #[inline]
    fn hit(&self, d: &Vector) -> Option<Real> {
        let b = d.dot(&self.c);
        let h = b * b - self.k;
        if h < 0.0 {
            return None;
        }
        let t = b - h.sqrt();
        (t > 0.0).then_some(t)
    }

    /// Unit outward normal at the hit `t` along `d`.
    fn normal(&self, d: &Vector, t: Real) -> Vector {
        (d * t - self.c) / self.r
    }
}

/// Per-primitive terms of the ray–capsule intersection (Quílez's capsule: the cylinder's side
/// between the ends, else the nearer end ball).
#[derive(Debug, Clone, Copy)]
pub struct Capsule {
    ends: [Ball; 2],
    a: Vector,
    ba: Vector,
    oa: Vector,
    r: Real,
    baba: Real,
    baoa: Real,
    qc: Real,
}

/// A ball or a capsule, ready to cast many rays.
#[derive(Debug, Clone, Copy)]
pub enum Caster {
    /// See [`Caster::ball`].
    Ball(Ball),
    /// See [`Caster::capsule`].
    Capsule(Capsule),
}

impl Caster {
    /// The ball of radius `r` about `c`.
    pub fn ball(c: Vector, r: Real) -> Self {
        Self::Ball(Ball::new(c, r))
    }

    /// All points within `r` of the segment a–b.
    pub fn capsule(a: Vector, b: Vector, r: Real) -> Self {
        let ba = b - a;
        let baba = ba.norm_squared();
        let oa = -a;
        let baoa = ba.dot(&oa);
        let qc = baba * oa.norm_squared() - baoa * baoa - r * r * baba;
        Self::Capsule(Capsule { ends: [Ball::new(a, r), Ball::new(b, r)], a, ba, oa, r, baba, baoa, qc })
    }

    /// Distance along the unit ray `d` from the camera to the first hit, and what it hit.
    #[inline]
    pub fn hit(&self, d: &Vector) -> Option<(Real, Part)> {
        let c = match self {
            Self::Ball(b) => return b.hit(d).map(|t| (t, Part::End(0))),
            Self::Capsule(c) => c,
        };
        let bard = c.ba.dot(d);
        let rdoa = d.dot(&c.oa);
        let qa = c.baba - bard * bard;
        let qb = c.baba * rdoa - c.baoa * bard;
        let h = qb * qb - qa * c.qc;
        if qa > 1e-12 && h >= 0.0 {
            let t = (-qb - h.sqrt()) / qa;
            let y = c.baoa + t * bard;
            if t > 0.0 && y > 0.0 && y < c.baba {
                return Some((t, Part::Side { y }));
            }
        }
        match (c.ends[0].hit(d), c.ends[1].hit(d)) {
            (Some(p), Some(q)) => Some(if p <= q { (p, Part::End(0)) } else { (q, Part::End(1)) }),
            (Some(p), None) => Some((p, Part::End(0))),
            (None, q) => q.map(|q| (q, Part::End(1))),
        }
    }

    /// Unit outward normal at the hit `t` along `d` on `part`.
    pub fn normal(&self, d: &Vector, t: Real, part: Part) -> Vector {
        match (self, part) {
            (Self::Ball(b), _) => b.normal(d, t),
            (Self::Capsule(c), Part::End(k)) => c.ends[k].normal(d, t),
            (Self::Capsule(c), Part::Side { y }) => (d * t - c.a - c.ba * (y / c.baba)) / c.r,
        }
    }
}

/// `Vector::new(x, y, 1.0).normalize()` of two rays: nalgebra's arithmetic ((x² + y²) + 1, its
/// square root, three divisions), in two lanes that the compiler vectorises.
#[inline]
pub fn unit_rays(x: [Real; 2], y: [Real; 2]) -> [Vector; 2] {
    let n = [0, 1].map(|k| (x[k] * x[k] + y[k] * y[k] + 1.0).sqrt());
    [0, 1].map(|k| Vector::new(x[k] / n[k], y[k] / n[k], 1.0 / n[k]))
}

#[cfg(test)]
#[path = "cast_tests.rs"]
mod tests;
