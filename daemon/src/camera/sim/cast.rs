//! Exact ray casts of the round primitives (balls and capsules) for a whole image: what depends
//! only on the primitive is computed once, and the hits' normals four lanes at a time where some
//! lane hit. The arithmetic, and its order, is that of casting every ray from scratch, so the
//! results are the same to the last bit.

use rt_core::{Real, Vector};
use wide::f64x4;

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

/// Rays cast together by [`Caster::hit_lanes`]: four f64 lanes fill an AVX2 register, and the
/// divisions and square roots of a cast (the divider is the loop's bottleneck) then run four at
/// a time instead of one.
pub const LANES: usize = 4;

/// [`LANES`] unit rays, by component: `d[0]` the x of each lane, `d[1]` y, `d[2]` z.
pub type Rays = [[Real; LANES]; 3];

/// What each lane of a [`Caster::hit_lanes`] hit: the distance and the surface, as
/// [`Caster::hit`] gives them for that lane's ray alone.
#[derive(Debug, Clone, Copy)]
pub struct Hits {
    t: [Real; LANES],
    y: [Real; LANES],
    /// 0, 1: an end ball ([`Part::End`]); 2: the side; 3: no hit.
    kind: [u8; LANES],
}

impl Hits {
    /// Lane `k`'s hit, exactly [`Caster::hit`] of its ray.
    #[inline]
    pub fn get(&self, k: usize) -> Option<(Real, Part)> {
        match self.kind[k] {
            0 | 1 => Some((self.t[k], Part::End(self.kind[k] as usize))),
            2 => Some((self.t[k], Part::Side { y: self.y[k] })),
            _ => None,
        }
    }
}

impl Ball {
    /// [`Ball::hit`] of each lane, branch-free: the distances and the mask of lanes that hit.
    /// (A lane with h < 0 computes a NaN distance, which `t > 0` already rejects, so the scalar
    /// `h < 0` test becomes `h ≥ 0`.)
    #[inline(always)]
    fn hit_lanes(&self, [dx, dy, dz]: [f64x4; 3]) -> (f64x4, f64x4) {
        let b = dx * f64x4::splat(self.c.x) + dy * f64x4::splat(self.c.y) + dz * f64x4::splat(self.c.z);
        let h = b * b - f64x4::splat(self.k);
        let t = b - h.sqrt();
        (t, h.simd_ge(f64x4::ZERO) & t.simd_gt(f64x4::ZERO))
    }
}

impl Caster {
    /// [`Caster::hit`] of [`LANES`] rays at once, in AVX lanes (the `wide` crate: f64x4 with
    /// IEEE division and square root, so each lane gives exactly what the scalar cast of its
    /// ray gives: the same operations in the same order, the branches turned into masks).
    #[inline]
    pub fn hit_lanes(&self, d: &Rays) -> Hits {
        let d = d.map(f64x4::new);
        let c = match self {
            Self::Ball(b) => {
                let (t, ok) = b.hit_lanes(d);
                let hit = ok.to_bitmask();
                let kind = std::array::from_fn(|k| if hit >> k & 1 == 1 { 0 } else { 3 });
                return Hits { t: t.to_array(), y: [0.0; LANES], kind };
            }
            Self::Capsule(c) => c,
        };
        let [dx, dy, dz] = d;
        let v = f64x4::splat;
        let bard = v(c.ba.x) * dx + v(c.ba.y) * dy + v(c.ba.z) * dz;
        let rdoa = dx * v(c.oa.x) + dy * v(c.oa.y) + dz * v(c.oa.z);
        let qa = v(c.baba) - bard * bard;
        let qb = v(c.baba) * rdoa - v(c.baoa) * bard;
        let h = qb * qb - qa * v(c.qc);
        let t = (-qb - h.sqrt()) / qa;
        let y = v(c.baoa) + t * bard;
        let side = qa.simd_gt(v(1e-12))
            & h.simd_ge(f64x4::ZERO)
            & t.simd_gt(f64x4::ZERO)
            & y.simd_gt(f64x4::ZERO)
            & y.simd_lt(v(c.baba));
        if side.all() {
            // Every lane hit the side, which the scalar cast returns before the end balls.
            return Hits { t: t.to_array(), y: y.to_array(), kind: [2; LANES] };
        }
        let (t0, ok0) = c.ends[0].hit_lanes(d);
        let (t1, ok1) = c.ends[1].hit_lanes(d);
        // Not the side: the nearer end ball, the first on a tie (the scalar order).
        let first = ok0 & t0.simd_le(t1);
        let end1 = first.bitselect(f64x4::ZERO, ok1);
        let t = side.bitselect(t, end1.bitselect(t1, t0));
        let (side, end1, end0) = (side.to_bitmask(), end1.to_bitmask(), ok0.to_bitmask());
        let kind = std::array::from_fn(|k| match (side >> k & 1, end1 >> k & 1, end0 >> k & 1) {
            (1, _, _) => 2,
            (_, 1, _) => 1,
            (_, _, 1) => 0,
            _ => 3,
        });
        Hits { t: t.to_array(), y: y.to_array(), kind }
    }
}

impl Hits {
    /// Some lane hit.
    #[inline]
    pub fn any(&self) -> bool {
        self.kind.iter().any(|&k| k != 3)
    }
}

impl Caster {
    /// [`Caster::normal`] of each lane's hit in `hits` (the rays `d`), in lanes: the same
    /// operations in the same order, the surface a lane hit chosen before the division by the
    /// radius, which every surface of a primitive shares. A lane that hit nothing gets a
    /// meaningless value.
    #[inline]
    pub fn normal_lanes(&self, d: &Rays, hits: &Hits) -> Rays {
        let [dx, dy, dz] = d.map(f64x4::new);
        let t = f64x4::new(hits.t);
        let v = f64x4::splat;
        let p = [dx * t, dy * t, dz * t];
        let (n, r) = match self {
            Self::Ball(b) => ([p[0] - v(b.c.x), p[1] - v(b.c.y), p[2] - v(b.c.z)], b.r),
            Self::Capsule(c) => {
                let kind = f64x4::new(hits.kind.map(Real::from));
                let (end1, side) = (kind.simd_eq(v(1.0)), kind.simd_eq(v(2.0)));
                let (e0, e1) = (c.ends[0].c, c.ends[1].c);
                let q = f64x4::new(hits.y) / v(c.baba);
                let at = |k: usize| {
                    let end = p[k] - end1.bitselect(v(e1[k]), v(e0[k]));
                    side.bitselect(p[k] - v(c.a[k]) - v(c.ba[k]) * q, end)
                };
                ([at(0), at(1), at(2)], c.r)
            }
        };
        n.map(|x| (x / v(r)).to_array())
    }
}

/// `Vector::new(x, y, 1.0).normalize()` of [`LANES`] rays: nalgebra's arithmetic ((x² + y²) + 1,
/// its square root, three divisions) in f64x4 lanes, the same to the bit in each lane.
#[inline]
pub fn unit_rays_lanes(x: [Real; LANES], y: [Real; LANES]) -> Rays {
    let (x, y) = (f64x4::new(x), f64x4::new(y));
    let n = (x * x + y * y + f64x4::ONE).sqrt();
    [(x / n).to_array(), (y / n).to_array(), (f64x4::ONE / n).to_array()]
}

#[cfg(test)]
#[path = "cast_tests.rs"]
mod tests;
