//! The prepared casts against casting every ray from scratch, bit for bit.

use super::*;
use crate::synth::SplitMix64;

/// Nearest positive hit of the unit ray `d` with a ball, from scratch (the reference).
fn sphere(c: &Vector, r: Real, d: &Vector) -> Option<(Real, Vector)> {
    let b = d.dot(c);
    let h = b * b - (c.norm_squared() - r * r);
    if h < 0.0 {
        return None;
    }
    let t = b - h.sqrt();
    (t > 0.0).then(|| (t, (d * t - c) / r))
}

/// Nearest positive hit with a capsule, from scratch (the reference).
fn capsule(a: &Vector, b: &Vector, r: Real, d: &Vector) -> Option<(Real, Vector)> {
    let ba = b - a;
    let (baba, bard) = (ba.norm_squared(), ba.dot(d));
    let oa = -a;
    let (baoa, rdoa) = (ba.dot(&oa), d.dot(&oa));
    let qa = baba - bard * bard;
    let qb = baba * rdoa - baoa * bard;
    let qc = baba * oa.norm_squared() - baoa * baoa - r * r * baba;
    let h = qb * qb - qa * qc;
    if qa > 1e-12 && h >= 0.0 {
        let t = (-qb - h.sqrt()) / qa;
        let y = baoa + t * bard;
        if t > 0.0 && y > 0.0 && y < baba {
            let p = d * t;
            return Some((t, (p - a - ba * (y / baba)) / r));
        }
    }
    match (sphere(a, r, d), sphere(b, r, d)) {
        (Some(p), Some(q)) => Some(if p.0 <= q.0 { p } else { q }),
        (p, q) => p.or(q),
    }
}

fn bits(h: Option<(Real, Vector)>) -> Option<(u64, [u64; 3])> {
    h.map(|(t, n)| (t.to_bits(), [n.x.to_bits(), n.y.to_bits(), n.z.to_bits()]))
}

#[test]
fn prepared_casts_and_paired_unit_rays_match_from_scratch() {
    let mut g = SplitMix64::new(17);
    let mut hits = 0;
    for _ in 0..2_000 {
        let mut p = || Vector::new(g.range(-0.6, 0.6), g.range(-0.6, 0.6), g.range(-0.3, 2.0));
        let (a, b, c) = (p(), p(), p());
        let r = g.range(0.01, 0.2);
        let (cap, ball) = (Caster::capsule(a, b, r), Caster::ball(c, r));
        for _ in 0..200 {
            let (x, y) = ([g.range(-1.2, 1.2), g.range(-1.2, 1.2)], [g.range(-1.0, 1.0), g.range(-1.0, 1.0)]);
            let units = unit_rays(x, y);
            for k in 0..2 {
                let d = Vector::new(x[k], y[k], 1.0).normalize();
                assert_eq!(units[k].map(Real::to_bits), d.map(Real::to_bits));
                let cast = |c: &Caster| c.hit(&d).map(|(t, part)| (t, c.normal(&d, t, part)));
                assert_eq!(bits(cast(&cap)), bits(capsule(&a, &b, r, &d)));
                assert_eq!(bits(cast(&ball)), bits(sphere(&c, r, &d)));
                hits += cast(&cap).is_some() as u32;
            }
        }
    }
    assert!(hits > 10_000, "{hits}");
}
